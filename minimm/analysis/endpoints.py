"""The exploration endpoint: whether, and when, a run first reaches its environment's goal. Chapter 15.

The paper's hypothesis is that intrinsic motivation helps an agent explore: on Mountain Car, escape the
trap of standing still (every push costs reward, and the goal is far). Table II's mean return mixes that
with how well a run drives once it has found the goal. This module measures the exploration part on its
own, from the records every run keeps, one definition for every environment where reaching is defined
(written after some runs were seen: :data:`EXPLORATORY_SEEDS` says which):

* **Mountain Car**: a test episode *reaches the goal* when it ends before its time limit (999 steps, or
  ``max_episode_steps``): the goal is the only way to end it early.
* **Lunar Lander**: a test episode *lands* when its return is at least 200, gymnasium's threshold for a
  solved episode (a crash or a hover never earns it).
* Half Cheetah has no goal: its episodes never end before the time limit; asking is an error.

From that, per run: the episode of its first success (:func:`first_success`, censored at the run's length
when it never succeeds) and what its last episodes do (:func:`run_life`). Across runs: the Kaplan-Meier
curve of the first success (:func:`first_success_curve`) and the log-rank test between two agents
(:func:`compare_first_success`), both from :mod:`scipy.stats` on censored data, and Fisher's exact test on
the share of runs that ever succeed (:func:`compare_success_share`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Sequence

import numpy as np
from scipy import stats

from minimm.run.records import RunRecords, run_name

#: Each environment's time limit, where its episodes can also end at a goal.
TIME_LIMITS: dict[str, int] = {"mountaincar": 999, "lunarlander": 1000}
#: A Lunar Lander test return at or above this is a landing (gymnasium's threshold for a solved episode).
LANDING_RETURN = 200.0
#: What :func:`run_life` calls each kind of run.
LIVES: tuple[str, ...] = ("solved", "unsettled", "collapsed", "never")

Life = Literal["solved", "unsettled", "collapsed", "never"]


def successes(run: RunRecords) -> np.ndarray:
    """Whether each of ``run``'s test episodes reached the goal (Mountain Car) or landed (Lunar Lander).

    Raises ValueError for an environment without a goal (Half Cheetah) or a run without test records.
    """
    env = run.config.env
    if env not in TIME_LIMITS:
        raise ValueError(
            f"{run_name(run.config)}: {env} has no goal to reach; the exploration endpoint is defined for "
            f"{', '.join(TIME_LIMITS)}"
        )
    if "test_length" not in run.records or "test_return" not in run.records:
        raise ValueError(f"{run_name(run.config)}: no test_length/test_return records")
    if env == "mountaincar":
        limit = run.config.max_episode_steps or TIME_LIMITS[env]
        return np.asarray(run.records["test_length"], dtype=np.int64) < limit
    return np.asarray(run.records["test_return"], dtype=np.float64) >= LANDING_RETURN


def first_success(run: RunRecords) -> int | None:
    """The episode (1-based) of ``run``'s first successful test episode, or None if it has none yet."""
    hits = successes(run)
    return int(np.argmax(hits)) + 1 if hits.any() else None


def run_life(run: RunRecords, window: int = 100, high: float = 0.9, low: float = 0.1) -> Life:
    """What ``run``'s test episodes did, in one word:

    * ``"never"``: no test episode succeeded (on Mountain Car: the idle trap, or pushing in vain);
    * ``"solved"``: at least ``high`` of its last ``window`` test episodes succeed;
    * ``"collapsed"``: it succeeded at some point, but at most ``low`` of its last ``window`` episodes do;
    * ``"unsettled"``: in between.

    Raises ValueError for a run shorter than ``window`` episodes (its end is not yet an end).
    """
    hits = successes(run)
    if len(hits) < window:
        raise ValueError(f"{run_name(run.config)}: {len(hits)} episodes, fewer than the window of {window}")
    if not hits.any():
        return "never"
    recent = hits[-window:].mean()
    return "solved" if recent >= high else "collapsed" if recent <= low else "unsettled"


def _first_successes(runs: Sequence[RunRecords]) -> list[int | None]:
    """Each run's first success (:func:`first_success`), read once per comparison or curve."""
    if not runs:
        raise ValueError("no runs")
    return [first_success(r) for r in runs]


def _censored(runs: Sequence[RunRecords], found: Sequence[int | None]) -> stats.CensoredData:
    """First successes as censored data: a run without one is right-censored at its number of episodes."""
    return stats.CensoredData(
        uncensored=[f for f in found if f is not None], right=[r.episodes for r, f in zip(runs, found) if f is None]
    )


def first_success_curve(runs: Sequence[RunRecords]) -> tuple[np.ndarray, np.ndarray]:
    """The Kaplan-Meier estimate of the share of ``runs`` that have not yet succeeded, by episode:
    ``(episodes, share)`` at each episode where some run first succeeds."""
    found = _first_successes(runs)
    curve = stats.ecdf(_censored(runs, found)).sf
    at_success = np.isin(curve.quantiles, [f for f in found if f is not None])  # scipy also lists censoring times
    return np.asarray(curve.quantiles)[at_success], np.asarray(curve.probabilities)[at_success]


@dataclass(frozen=True)
class EndpointComparison:
    """An agent's runs against another's on the exploration endpoint, each test in both directions."""

    succeeded: tuple[int, int]  # runs with a first success, of each agent
    runs: tuple[int, int]
    share_p: float  # Fisher's exact test, one-sided: the first agent's share is greater
    logrank_p: float  # log-rank test, one-sided: the first agent succeeds sooner
    share_p_reverse: float  # Fisher's, the other way: the second agent's share is greater
    logrank_p_reverse: float  # log-rank, the other way: the second agent succeeds sooner

    @property
    def share_difference(self) -> float:
        """The first agent's share of runs that ever succeed minus the second's."""
        return self.succeeded[0] / self.runs[0] - self.succeeded[1] / self.runs[1]

    @property
    def share_interval(self) -> tuple[float, float]:
        """The 95 % interval of :attr:`share_difference` by Newcombe's hybrid score method (his method 10,
        from each share's Wilson interval): unlike the normal approximation it stays within [-1, 1] and
        behaves at shares of 0 and 1, which runs that all succeed give."""
        return share_difference_interval(self.succeeded[0], self.runs[0], self.succeeded[1], self.runs[1])


#: Per environment, the seeds below which runs were seen before the endpoint and its tests were fixed; a
#: test of the endpoint rests on the later seeds only (chapter 15). Mountain Car: seeds 0-9 suggested the
#: endpoint (chapter 14 printed how many of their runs never reach the goal), and seeds 10-19 were trained
#: and committed before this module's tests (Fisher's and the log-rank) were written, so seeds 20-29, the
#: only ones trained after both, are the confirmatory set. Lunar Lander: every one of its five runs was seen.
EXPLORATORY_SEEDS: dict[str, int] = {"mountaincar": 20, "lunarlander": 5}


def share_difference_interval(sa: int, na: int, sb: int, nb: int, confidence: float = 0.95) -> tuple[float, float]:
    """Newcombe's hybrid score interval (method 10) of the difference of two shares ``sa/na − sb/nb``.
    Raises ValueError for a count outside ``0..n`` or an empty sample."""
    for s, n in ((sa, na), (sb, nb)):
        if n < 1 or not 0 <= s <= n:
            raise ValueError(f"share_difference_interval: {s} successes of {n} runs")
    la, ua = _wilson(sa, na, confidence)
    lb, ub = _wilson(sb, nb, confidence)
    pa, pb = sa / na, sb / nb
    d = pa - pb
    return d - float(np.hypot(pa - la, ub - pb)), d + float(np.hypot(ua - pa, pb - lb))


def _wilson(s: int, n: int, confidence: float) -> tuple[float, float]:
    ci = stats.binomtest(s, n).proportion_ci(confidence_level=confidence, method="wilson")
    return float(ci.low), float(ci.high)


def _fisher_greater(sa: int, na: int, sb: int, nb: int) -> float:
    """One-sided p of Fisher's exact test that a share sa/na is greater than sb/nb."""
    return float(stats.fisher_exact([[sa, na - sa], [sb, nb - sb]], alternative="greater").pvalue)


def compare_success_share(a: Sequence[RunRecords], b: Sequence[RunRecords]) -> float:
    """One-sided p of Fisher's exact test that more of ``a``'s runs than ``b``'s ever succeed."""
    sa, sb = (sum(f is not None for f in _first_successes(runs)) for runs in (a, b))
    return _fisher_greater(sa, len(a), sb, len(b))


def compare_first_success(a: Sequence[RunRecords], b: Sequence[RunRecords]) -> EndpointComparison:
    """``a`` against ``b``: the share of runs that ever succeed (Fisher) and how soon they first do
    (log-rank, one-sided: ``a`` succeeds sooner, that is, its curve of runs not yet successful lies lower)."""
    found_a, found_b = _first_successes(a), _first_successes(b)
    sa, sb = (sum(f is not None for f in found) for found in (found_a, found_b))
    # "greater": a's rate of first successes (scipy's failure rate) is the greater, so a succeeds sooner.
    censored_a, censored_b = _censored(a, found_a), _censored(b, found_b)
    sooner = stats.logrank(censored_a, censored_b, alternative="greater")
    later = stats.logrank(censored_a, censored_b, alternative="less")
    return EndpointComparison(
        (sa, sb),
        (len(a), len(b)),
        _fisher_greater(sa, len(a), sb, len(b)),
        float(sooner.pvalue),
        _fisher_greater(sb, len(b), sa, len(a)),
        float(later.pvalue),
    )


def ends_at_least(run: RunRecords, threshold: float = LANDING_RETURN, fraction: float = 0.1) -> bool:
    """Whether ``run`` *ends* at or above ``threshold``: its mean test return over the last ``fraction`` of
    its episodes (at least one) is at least that (Lunar Lander's default: 200, a landing policy). Where the
    first success asks whether a run ever found the goal, this asks whether it kept it."""
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"fraction must lie in (0, 1], got {fraction}")
    returns = np.asarray(run.records.get("test_return", []), dtype=np.float64)
    if len(returns) == 0:
        raise ValueError(f"{run_name(run.config)}: no test returns")
    tail = max(1, int(len(returns) * fraction))
    return bool(returns[-tail:].mean() >= threshold)


@dataclass(frozen=True)
class FinalShare:
    """Two agents' runs on how they end: how many of each end at or above the threshold, and Fisher's
    one-sided p that the first agent's share is greater (``p_reverse``: that the second's is)."""

    ended: tuple[int, int]
    runs: tuple[int, int]
    p_value: float
    p_reverse: float


def compare_final_share(
    a: Sequence[RunRecords], b: Sequence[RunRecords], threshold: float = LANDING_RETURN, fraction: float = 0.1
) -> FinalShare:
    """``a`` against ``b`` on :func:`ends_at_least`, with Fisher's exact test each way."""
    if not a or not b:
        raise ValueError("no runs")
    sa, sb = (sum(ends_at_least(r, threshold, fraction) for r in runs) for runs in (a, b))
    return FinalShare(
        (sa, sb), (len(a), len(b)), _fisher_greater(sa, len(a), sb, len(b)), _fisher_greater(sb, len(b), sa, len(a))
    )
