"""An ablation against the preset: which settings it changed, and what that did to the score, in one line.

An ablation is a grid of runs that differ from the replication's runs in a setting or a few. Its verdict
compares, agent kind by agent kind, one score per run (:func:`~minimm.analysis.scores.run_score`, the mean
test return over a common budget of episodes) with the preset's runs of the same kind, by a two-sided
Welch test: there is no claimed direction, so both directions count. The words are

- *higher (significant)* or *lower (significant)*: the two-sided test rejects equal means at level α;
- *inconclusive*: it does not. With the detectable difference beside it, this says how large a change
  could have gone unseen, not that the setting does nothing.

The settings that differ are read from the runs' own configurations (:func:`changed_settings`), so an
ablation that changed two settings at once says so in its verdict, whatever its folder is called. Where
the environment has a goal, the verdict also counts the runs that ever reach it
(:mod:`minimm.analysis.endpoints`), with Fisher's two-sided exact test.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
from scipy import stats

from minimm.analysis.endpoints import TIME_LIMITS, first_success
from minimm.analysis.scores import run_score
from minimm.analysis.statistics import detectable_difference, welch_interval, welch_t_test
from minimm.analysis.verdicts import INCONCLUSIVE, p_text
from minimm.config import NON_IDENTITY_FIELDS, unused_fields
from minimm.run.records import RunRecords

HIGHER = "higher (significant)"
LOWER = "lower (significant)"
#: Every word an ablation's verdict can have.
ABLATION_VERDICTS = (HIGHER, LOWER, INCONCLUSIVE)
#: Configuration fields that tell runs of a grid apart rather than settings, or change none of their numbers
#: beyond rounding (``compile``): never an ablation's change.
_RUN_FIELDS = frozenset({"agent", "seed", "compile"}) | NON_IDENTITY_FIELDS


def changed_settings(preset: Sequence[RunRecords], ablation: Sequence[RunRecords]) -> dict[str, tuple[Any, Any]]:
    """The settings in which the ``ablation`` runs differ from the ``preset`` runs: ``{field: (preset value,
    ablation value)}``, over the fields of :class:`~minimm.config.Config` that are settings (not the agent,
    seed, episode budget or bookkeeping) and that the runs' agent kinds read (:func:`~minimm.config.unused_fields`).

    Raises ValueError when either side is empty or a side's runs disagree among themselves on a setting
    (then it is not one ablation), or when the two sides are runs of different environments.
    """
    for name, runs in (("preset", preset), ("ablation", ablation)):
        if not runs:
            raise ValueError(f"no {name} runs")
    kinds = {r.config.agent for r in [*preset, *ablation]}
    # settings no kind here reads are no difference, between the sides or among one side's runs
    skip = _RUN_FIELDS | frozenset.intersection(*(unused_fields(k) for k in kinds))
    sides = {}
    for name, runs in (("preset", preset), ("ablation", ablation)):
        configs = [r.config.to_dict() for r in runs]
        first = configs[0]
        for c in configs[1:]:
            differ = sorted(k for k in first if k not in skip and c.get(k) != first[k])
            if differ:
                raise ValueError(f"the {name} runs disagree among themselves on {', '.join(differ)}")
        sides[name] = first
    a, b = sides["preset"], sides["ablation"]
    if a["env"] != b["env"]:
        raise ValueError(f"preset runs are {a['env']}, ablation runs {b['env']}: not one environment")
    return {k: (a.get(k), b.get(k)) for k in sorted(set(a) | set(b)) if k not in skip and a.get(k) != b.get(k)}


@dataclass(frozen=True)
class TwoSided:
    """Two samples of run scores compared with no claimed direction: Welch's two-sided test and its words."""

    difference: float  # mean of the first − mean of the second
    interval: tuple[float, float]  # its two-sided 95 % Welch interval
    p_value: float  # two-sided Welch
    detectable: float  # the difference a two-sided test at α would detect with 80 % power
    verdict: str  # one of ABLATION_VERDICTS


def two_sided(x: np.ndarray, y: np.ndarray, alpha: float = 0.05) -> TwoSided:
    """``x`` against ``y`` by Welch's two-sided test: *higher* or *lower (significant)* where it rejects equal
    means at ``alpha``, else *inconclusive*, with the interval of the difference and the detectable
    difference (at α/2 a side, as the test). Raises ValueError for fewer than two scores on a side."""
    p = float(welch_t_test(x, y, alternative="two-sided").p_value)
    difference = float(np.mean(x) - np.mean(y))
    verdict = (HIGHER if difference > 0 else LOWER) if p < alpha else INCONCLUSIVE
    return TwoSided(difference, welch_interval(x, y), p, detectable_difference(x, y, alpha=alpha / 2), verdict)


def scores_on_one_budget(
    a: Sequence[RunRecords], b: Sequence[RunRecords], episodes: int | None = None, context: str = ""
) -> tuple[int, np.ndarray, np.ndarray]:
    """``(N, scores of a, scores of b)``: every run's score over its first N episodes, N = ``episodes`` or, by
    default, the fewest any of the runs has. Raises ValueError (its message after ``context``) for an N some
    run has not reached."""
    most = min(r.episodes for r in [*a, *b])
    budget = most if episodes is None else episodes
    if not 1 <= budget <= most:
        raise ValueError(f"{context}{budget} episodes asked, but a run has only {most}")
    return budget, np.array([run_score(r, budget) for r in a]), np.array([run_score(r, budget) for r in b])


@dataclass(frozen=True)
class AblationResult:
    """One agent kind's runs with an ablation's settings against the preset's runs of that kind."""

    env: str
    agent: str
    changed: dict[str, tuple[Any, Any]]
    episodes: int
    preset_scores: np.ndarray
    ablation_scores: np.ndarray
    difference: float  # ablation mean − preset mean
    interval: tuple[float, float]  # its two-sided 95 % Welch interval
    p_value: float  # two-sided Welch
    detectable: float  # the difference a two-sided test at α would detect with 80 % power
    verdict: str  # one of ABLATION_VERDICTS
    reached: tuple[int, int] | None  # (ablation runs that ever reach the goal or land, preset runs), where defined
    reached_p: float | None  # Fisher's two-sided exact test of those shares


def compare_ablation(
    preset: Sequence[RunRecords],
    ablation: Sequence[RunRecords],
    agent: str,
    episodes: int | None = None,
    alpha: float = 0.05,
) -> AblationResult:
    """The ``agent`` runs of ``ablation`` against those of ``preset``, on the mean test return over their
    first ``episodes`` episodes (default: the fewest that every one of those runs has).

    Raises ValueError when either side has fewer than two runs of ``agent`` or a run has fewer episodes than
    ``episodes``, and as :func:`changed_settings` does.
    """
    a = [r for r in preset if r.config.agent == agent]
    b = [r for r in ablation if r.config.agent == agent]
    if len(a) < 2 or len(b) < 2:
        raise ValueError(f"{agent}: {len(a)} preset and {len(b)} ablation runs, need at least 2 of each")
    budget, x, y = scores_on_one_budget(b, a, episodes, f"{agent}: ")
    changed = changed_settings(a, b)
    test = two_sided(x, y, alpha)
    reached: tuple[int, int] | None = None
    reached_p: float | None = None
    if a[0].config.env in TIME_LIMITS:
        hits_b = sum(first_success(r) is not None for r in b)
        hits_a = sum(first_success(r) is not None for r in a)
        reached = (hits_b, hits_a)
        table = [[hits_b, len(b) - hits_b], [hits_a, len(a) - hits_a]]
        reached_p = float(stats.fisher_exact(table, alternative="two-sided").pvalue)
    return AblationResult(
        env=a[0].config.env,
        agent=agent,
        changed=changed,
        episodes=budget,
        preset_scores=y,
        ablation_scores=x,
        difference=test.difference,
        interval=test.interval,
        p_value=test.p_value,
        detectable=test.detectable,
        verdict=test.verdict,
        reached=reached,
        reached_p=reached_p,
    )


def _value(v: Any) -> str:
    return "unset" if v is None else str(v)


def changes_text(changed: dict[str, tuple[Any, Any]]) -> str:
    """``{"sigma": (0.01, 0.1)}`` as ``sigma 0.01 → 0.1``; several joined by commas; none as ``nothing``."""
    if not changed:
        return "nothing"
    return ", ".join(f"{k} {_value(a)} → {_value(b)}" for k, (a, b) in changed.items())


def ablation_sentence(result: AblationResult, label: str | None = None) -> str:
    """The verdict in one line: what changed, the two scores, the difference with its interval and p, the
    word, the detectable difference and (where defined) how many runs ever reached the goal."""
    x, y = result.ablation_scores, result.preset_scores
    low, high = result.interval
    what = changes_text(result.changed)
    settings = "one setting" if len(result.changed) == 1 else f"{len(result.changed)} settings at once"
    line = (
        f"{label or result.agent} ({settings}: {what}): {x.mean():.1f} ± {x.std(ddof=1):.1f} over {len(x)} runs "
        f"against the preset's {y.mean():.1f} ± {y.std(ddof=1):.1f} over {len(y)}, episodes 1–{result.episodes}; "
        f"difference {result.difference:+.1f} [95 % CI {low:.1f}, {high:.1f}], two-sided Welch "
        f"{p_text(result.p_value)}: **{result.verdict}**"
    )
    if result.verdict == INCONCLUSIVE:
        line += f" (a difference of about {result.detectable:.0f} would be detected with 80 % power)"
    if result.reached is not None and result.reached_p is not None:
        what = "reached the goal" if result.env == "mountaincar" else "landed (a test return of 200 or more)"
        line += (
            f"; {what} in {result.reached[0]} of {len(x)} runs against {result.reached[1]} of {len(y)} "
            f"(Fisher two-sided {p_text(result.reached_p)})"
        )
    return line + "."
