"""From per-episode records to the paper's results: Table II with confidence intervals, the smoothed
learning curves of Fig. 3, and a significance test for each of the paper's claims.

The paper reports mean ± std over 10 (Mountain Car) or 5 runs and draws its conclusions by eye. Here every
conclusion it states is a :class:`Claim` with a one-sided test, and the verdicts say what 5-10 runs can and
cannot show. Nothing here needs torch: the functions read :class:`minimm.results.RunRecords`.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np

from minimm.config import AGENT_KINDS, ENV_NAMES
# The paper's facts; the names are re-exported for the chapters and the plots that read them with the analysis.
from minimm.paper import AGENT_LABELS, CLAIMS, ENV_TITLES, PAPER_TABLE_II  # noqa: F401
from minimm.statistics import PermutationResult, TTestResult, bootstrap_ci, holm, permutation_test, welch_t_test

if TYPE_CHECKING:  # only for annotations: importing minimm.results loads torch
    from minimm.results import RunRecords

_AGENT_ORDER = {k: i for i, k in enumerate(AGENT_KINDS)}
_ENV_ORDER = {k: i for i, k in enumerate(ENV_NAMES)}


def _key_order(key: tuple[str, str]) -> tuple[int, int]:
    return _ENV_ORDER.get(key[0], len(_ENV_ORDER)), _AGENT_ORDER.get(key[1], len(_AGENT_ORDER))


def smooth(values: Sequence[float] | np.ndarray, alpha: float = 0.01) -> np.ndarray:
    """The paper's smoothing ``r̃_t = (1 - α) r̃_{t-1} + α r_t`` with ``r̃_0 = 0`` (α = 0.01, §V).

    Starting from 0 pulls the first ~1/α = 100 episodes towards 0 whatever the agent does; we keep it for
    curves comparable with Fig. 3. ``smooth([100, 100])`` → ``[1.0, 1.99]``.
    """
    out = np.empty(len(values))
    acc = 0.0
    for t, v in enumerate(values):
        acc = (1.0 - alpha) * acc + alpha * float(v)
        out[t] = acc
    return out


def run_score(run: RunRecords, episodes: int | None = None) -> float:
    """Table II value of one run: the mean test return over all its episodes (or its first ``episodes``)."""
    if run.episodes == 0:
        raise ValueError(f"run {run.config.agent} seed {run.config.seed} has no episodes")
    returns = run.records["test_return"]
    return float(np.mean(returns if episodes is None else returns[:episodes]))


def _groups(runs: Sequence[RunRecords]) -> dict[tuple[str, str], list[RunRecords]]:
    """Runs with at least one episode, by (environment, agent), in the paper's order."""
    groups: dict[tuple[str, str], list[RunRecords]] = defaultdict(list)
    for run in runs:
        if run.episodes:
            groups[(run.config.env, run.config.agent)].append(run)
    return dict(sorted(groups.items(), key=lambda kv: _key_order(kv[0])))


def common_episodes(runs: Sequence[RunRecords]) -> dict[str, int]:
    """Per environment, the fewest episodes of any of its runs (with at least one episode).

    Runs still training (a grid stopped part-way) are compared on this common prefix: the mean over all
    of a longer run's episodes would favour it whenever returns improve with training.
    """
    out: dict[str, int] = {}
    for (env, _), members in _groups(runs).items():
        out[env] = min(out.get(env, members[0].episodes), *(r.episodes for r in members))
    return out


def common_steps(runs: Sequence[RunRecords]) -> dict[str, int]:
    """Per environment, the fewest training steps (summed ``train_length``) of any of its unfinished runs
    (of any run, once all are finished).

    A finished run has stopped taking steps, often early (a lander that crashes in 70 steps reaches its
    4,000 episodes first): it does not hold the others back, and is scored on all its episodes.
    """
    steps: dict[str, list[int]] = defaultdict(list)
    finished: dict[str, list[int]] = defaultdict(list)
    for (env, _), members in _groups(runs).items():
        for r in members:
            (finished if r.complete else steps)[env].append(int(np.sum(r.records["train_length"])))
    return {env: min(steps[env] or finished[env]) for env in {**finished, **steps}}


def episodes_within(run: RunRecords, steps: int) -> int:
    """How many of ``run``'s episodes ended within its first ``steps`` training steps.

    ``episodes_within(run, 250)`` for training episodes of 100, 100 and 100 steps is 2.
    """
    ends = np.cumsum(run.records["train_length"])
    return int(np.searchsorted(ends, steps, side="right"))


#: The ways to give every run of an environment the same budget before comparing them (:func:`equal_budget`).
BUDGETS: tuple[str, ...] = ("episodes", "steps")


def equal_budget(runs: Sequence[RunRecords], budget: str = "episodes") -> Callable[[RunRecords], int]:
    """How many leading episodes of each run a comparison of ``runs`` uses, so every run of an environment
    gets the same budget.

    ``"episodes"``: the first N episodes, N the fewest any run of the environment has
    (:func:`common_episodes`): the paper's unit, and all episodes of a finished grid.
    ``"steps"``: the episodes that ended within the first S training steps, S the fewest any unfinished run
    has (:func:`common_steps`; a finished run with fewer steps gives all its episodes). The runs of one
    population take their steps together, so S is nearly every run's whole record: in a partial grid whose
    runs have drifted apart in episodes (short crashes against 1,000-step hovers), this compares the runs
    at equal experience and leaves out almost nothing, where the common prefix may keep a tenth of a fast
    run's episodes.
    """
    if budget == "episodes":
        common = common_episodes(runs)
        return lambda run: common[run.config.env]
    if budget == "steps":
        steps = common_steps(runs)

        def within(run: RunRecords) -> int:
            n = episodes_within(run, steps[run.config.env])
            if n == 0:
                raise ValueError(f"run {_label(run)} has no episode that ended within the first "
                                 f"{steps[run.config.env]} training steps")
            return n
        return within
    raise ValueError(f"unknown budget {budget!r}: expected one of {', '.join(BUDGETS)}")


def _label(run: RunRecords) -> str:
    return f"{run.config.env} {run.config.agent} seed {run.config.seed}"


def table(runs: Sequence[RunRecords], confidence: float = 0.95, seed: int = 0,
          budget: str = "episodes") -> dict[tuple[str, str], dict[str, float]]:
    """Table II per (environment, agent).

    Every run is scored (:func:`run_score`) on the same budget (:func:`equal_budget`): by default the
    fewest episodes any run of its environment has (:func:`common_episodes`), which for a finished grid
    is all of them; with ``budget="steps"``, the episodes within the fewest training steps.

    Returns
    -------
    dict
        ``runs``; ``mean`` and ``std`` (ddof = 1; nan for one run) of the run scores;
        ``ci_low`` and ``ci_high``, the percentile bootstrap interval of the mean
        (:func:`minimm.statistics.bootstrap_ci`, 10,000 resamples, seeded; nan for one run);
        ``episodes`` and ``episodes_max``, the fewest and most episodes a run was scored on; and
        ``steps``, the common training steps (``budget="steps"``; else nan).
    """
    out = {}
    used = equal_budget(runs, budget)
    steps = common_steps(runs) if budget == "steps" else {}
    for key, members in _groups(runs).items():
        counts = [used(r) for r in members]
        scores = np.array([run_score(r, n) for r, n in zip(members, counts)])
        low, high = bootstrap_ci(scores, confidence=confidence, seed=seed)
        out[key] = {
            "runs": len(scores),
            "mean": float(scores.mean()),
            "std": float(scores.std(ddof=1)) if len(scores) > 1 else float("nan"),
            "ci_low": low,
            "ci_high": high,
            "episodes": min(counts),
            "episodes_max": max(counts),
            "steps": float(steps[key[0]]) if key[0] in steps else float("nan"),
        }
    return out


def format_table(runs: Sequence[RunRecords], budget: str = "episodes") -> str:
    """Table II as text: each run's score, then per agent mean ± std, the 95 % bootstrap interval of the
    mean, and the paper's mean ± std. ``budget``: see :func:`equal_budget`."""
    used = equal_budget(runs, budget)
    if budget == "steps":
        per_env = "; ".join(f"{env}: S = {s:,}" for env, s in common_steps(runs).items())
        over = f"the episodes that ended within the first S training steps)   [{per_env}]"
    else:
        over = "the first N episodes)"
    lines = [f"run                                   episodes   mean test return (over {over}"]
    for r in runs:
        if r.episodes:
            n = used(r)
            lines.append(f"{r.config.env:12s} {r.config.agent:14s} seed {r.config.seed:<4d} {r.episodes:8d}   "
                         f"{run_score(r, n):10.2f}   (N = {n})")
    lines.append("")
    lines.append("environment  agent           runs  N episodes ours (mean ± std)    95 % CI of the mean    paper")
    for (env, agent), s in table(runs, budget=budget).items():
        paper = PAPER_TABLE_II.get(env, {}).get(agent)
        paper_text = f"{paper[0]:.1f} ± {paper[1]:.1f}" if paper else "–"
        std = "n/a" if np.isnan(s["std"]) else f"{s['std']:.1f}"
        ci = "n/a" if np.isnan(s["ci_low"]) else f"[{s['ci_low']:.1f}, {s['ci_high']:.1f}]"
        n_text = f"{s['episodes']}" if s["episodes"] == s["episodes_max"] else f"{s['episodes']}-{s['episodes_max']}"
        lines.append(f"{env:12s} {agent:14s} {s['runs']:4d}  {n_text:>8s}   "
                     f"{s['mean']:8.1f} ± {std:<8s}  {ci:<21s}  {paper_text}")
    lines.append("(95 % CI: percentile bootstrap of the mean of the run scores, 10,000 resamples; with as few "
                 "as 5 runs a percentile bootstrap covers nearer 85 % than 95 %)")
    return "\n".join(lines)


def curves(runs: Sequence[RunRecords], smoothing: float = 0.01) -> dict[tuple[str, str], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """Learning curves as in Fig. 3: smoothed test returns, averaged over runs.

    Each run's test returns are smoothed with the paper's ``r̃_t = 0.99 r̃_{t−1} + 0.01 r_t``, ``r̃_0 = 0``
    (:func:`smooth`, ``smoothing`` = α); then, per episode, the mean over runs and a band of **mean ± one
    standard deviation across runs** (ddof = 1). The band shows how much runs differ from each other, not
    the uncertainty of the mean (that would be narrower by √runs). Runs of unequal length (some still
    training) are cut to their common prefix, so every point averages the same runs.

    Returns
    -------
    dict
        ``(env, agent)`` → ``(episodes, mean, low, high)``; ``episodes`` counts from 1. With a single run
        the band is empty (``low = high = mean``).
    """
    out = {}
    for key, members in _groups(runs).items():
        n = min(r.episodes for r in members)
        smoothed = np.array([smooth(r.records["test_return"][:n], alpha=smoothing) for r in members])
        mean = smoothed.mean(axis=0)
        std = smoothed.std(axis=0, ddof=1) if len(members) > 1 else np.zeros(n)
        out[key] = (np.arange(1, n + 1), mean, mean - std, mean + std)
    return out


def format_curve_points(runs: Sequence[RunRecords], episodes: Sequence[int] | None = None) -> str:
    """Each agent's mean smoothed test return (:func:`curves`) at ``episodes`` that its curve reaches and
    at its end, one line per (environment, agent); default a quarter, half and the whole of each curve.
    Chapters 9 and 10 print it under Fig. 3."""
    lines = []
    for (env, agent), (_, mean, _, _) in curves(runs).items():
        n = len(mean)
        wanted = [max(1, n // 4), max(1, n // 2)] if episodes is None else list(episodes)
        at = sorted({e for e in wanted if 1 <= e <= n} | {n})
        label = AGENT_LABELS.get(agent, agent)
        lines.append(f"{label:18s} mean smoothed test return " + ", ".join(f"at {e}: {mean[e - 1]:7.1f}" for e in at))
    return "\n".join(lines)


def instability(returns: Sequence[float] | np.ndarray, fraction: float = 0.5, detrend: bool = False) -> float:
    """How much a run's test return swings once learning has settled: the standard deviation (ddof = 1)
    of its test returns over the last ``fraction`` of its episodes. Smaller = more stable.

    Why this measure: the paper's Half Cheetah claim (Fig. 3c) is that the baseline "did not reach stable
    policy" while the motivated agents "were more stable". The test episodes are noise-free, so the
    episode-to-episode spread of their return is the policy changing (or being fragile), not exploration
    noise. The first half of training is left out because there every agent's return moves a lot as it
    learns; what the paper calls stability is the second half. It is measured per run, so the runs of an
    agent give a sample that can be tested like the Table II scores.

    Caveats, said in the book: an agent whose return is still climbing steadily in the second half gets
    a larger value for that trend (``detrend=True`` takes the residuals of a least-squares line instead),
    and the value scales with the return, so an agent with higher returns may swing more in absolute terms.

    Parameters
    ----------
    returns
        One run's test returns, episode by episode.
    fraction
        Share of the episodes, counted from the end, that is measured (0.5: the last half).
    detrend
        Subtract the least-squares line through the measured episodes first.
    """
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"fraction must be in (0, 1], got {fraction}")
    r = np.asarray(returns, dtype=float)
    tail = r[int(len(r) * (1.0 - fraction)):]
    needed = 3 if detrend else 2
    if len(tail) < needed:
        raise ValueError(f"instability needs at least {needed} episodes in the measured part, got {len(tail)} "
                         f"of {len(r)} episodes")
    if detrend:
        x = np.arange(len(tail), dtype=float)
        slope, intercept = np.polyfit(x, tail, 1)
        return float(np.std(tail - (slope * x + intercept), ddof=2))  # two parameters fitted
    return float(np.std(tail, ddof=1))


@dataclass(frozen=True)
class Comparison:
    """One one-sided comparison inside a :class:`Claim`: is ``subject``'s measure greater than ``other``'s?

    ``difference`` is mean(subject) − mean(other); ``welch`` and ``permutation`` are the raw tests (None
    when an agent has fewer than 2 runs); ``p_welch`` and ``p_permutation`` are Holm-adjusted over the
    claim's comparisons; ``p_value`` is the larger of those two. ``p_reverse`` is the same for the
    opposite hypothesis (other's measure greater): it says whether a contradiction is more than chance.
    """

    subject: str
    other: str
    n_subject: int
    n_other: int
    mean_subject: float
    mean_other: float
    difference: float
    welch: TTestResult | None
    permutation: PermutationResult | None
    p_welch: float
    p_permutation: float
    p_value: float
    p_reverse: float
    verdict: str


@dataclass(frozen=True)
class Claim:
    """One of the paper's claims and the verdict of these runs on it.

    Attributes
    ----------
    name, environment
        E.g. "gated best on Mountain Car", "mountaincar".
    statement
        What the paper says, quoted, with where.
    test
        The test used, in words: measure, tests, correction.
    statistic
        Welch's t of the comparison that decides the verdict (the one with the largest adjusted p-value);
        nan when nothing could be tested.
    p_value
        That comparison's adjusted p-value: the larger of the Holm-corrected Welch and permutation
        p-values. The claim holds only if every comparison holds, so this is the claim's p-value.
    verdict
        "supported (p = …)", "not supported at these run counts (…)", "contradicted: …" or
        "cannot be tested: …".
    comparisons
        Each comparison with its own tests.
    episodes, alpha
        Episodes per run used (the common prefix of the environment's runs; with a steps budget, the
        fewest any run contributed) and the significance level.
    steps
        With a steps budget, the training steps every run was compared on; else None.
    """

    name: str
    environment: str
    statement: str
    test: str
    statistic: float
    p_value: float
    verdict: str
    comparisons: tuple[Comparison, ...]
    episodes: int
    alpha: float
    steps: int | None = None


def _p_text(p: float) -> str:
    if math.isnan(p):
        return "p = n/a"
    return "p < 0.001" if p < 0.001 else f"p = {p:.2g}"


def _measure(runs: list[RunRecords], measure: str, used: Callable[[RunRecords], int]) -> np.ndarray:
    if measure == "score":
        return np.array([run_score(r, used(r)) for r in runs])
    return np.array([instability(r.records["test_return"][:used(r)]) for r in runs])


def _contradiction(measure: str, subject: str, other: str) -> str:
    if measure == "score":
        return f"{other} scored higher"
    return f"{subject}'s returns swing less than {other}'s"


def claims(runs: Sequence[RunRecords], alpha: float = 0.05, seed: int = 0, max_exact: int = 20_000,
           resamples: int = 20_000, budget: str = "episodes") -> list[Claim]:
    """Test the paper's claims on these runs.

    The claims (the book's settings appendix lists them): the gated agent is best on Mountain Car and on
    Lunar Lander (gated against each other agent present); the baseline is best on Half Cheetah (against
    forward_model and gated); the motivated agents are more stable on Half Cheetah (the baseline's
    :func:`instability` is greater than forward_model's and gated's). A claim whose environment, subject
    agent or all of whose other agents are absent is skipped.

    Each comparison is one-sided, on one value per run: the run score (mean test return, Table II) or
    the instability, both over the first N episodes, N being the fewest episodes of any run of that
    environment, so that runs still training are compared on equal terms (``budget="steps"``: over the
    episodes within the fewest training steps of any run instead, :func:`equal_budget`). Two tests: Welch's t-test
    (scipy's ``ttest_ind(equal_var=False, alternative="greater")``) and a permutation test on the
    difference of means (exact up to ``max_exact`` arrangements, else ``resamples`` seeded random ones).
    Each test's p-values are Holm-corrected over the claim's comparisons, and a comparison's p-value is
    the larger of the two, so a verdict needs both tests. (The claim needs every comparison to hold; for
    such an intersection–union claim Holm is conservative, which at 5-10 runs we prefer.)

    Verdicts: "cannot be tested: agent X has fewer than 2 runs"; "contradicted: …" when the observed
    difference has the wrong sign, with the p-value of the reverse hypothesis (same tests, same
    correction) and "which could be chance" when that is not below ``alpha`` either; "supported (p = …)"
    when p < ``alpha``; otherwise "not supported at these run counts (p = …): the difference could be
    chance". Not supported is not evidence against the claim: 5 runs detect only large differences.
    """
    groups = _groups(runs)
    found: list[Claim] = []
    for name, env, subject, others, measure, statement in CLAIMS:
        present = [o for o in others if (env, o) in groups]
        if (env, subject) not in groups or not present:
            continue
        env_runs = [r for (e, _), members in groups.items() if e == env for r in members]
        used = equal_budget(env_runs, budget)
        episodes = min(used(r) for r in env_runs)
        steps = common_steps(env_runs)[env] if budget == "steps" else None
        if steps is None:
            which, half = f"episodes 1-{episodes}", f"episodes {int(episodes * 0.5) + 1}-{episodes}"
        else:
            which = (f"episodes 1-N, N = {episodes}-{max(used(r) for r in env_runs)}: those that ended within the "
                     f"first {steps:,} training steps")
            half = f"the last half of its episodes within the first {steps:,} training steps"
        if measure == "score":
            what = f"run scores (each run's mean test return over {which})"
        else:
            what = f"each run's std of its test returns over {half} (instability)"
        test = (f"one-sided Welch t-test and one-sided permutation test on the difference of means of {what}; "
                f"p = the larger of the two, each Holm-corrected over {len(present)} comparison"
                f"{'s' if len(present) > 1 else ''}; alpha = {alpha}")
        if measure == "instability" and episodes < 3:
            verdict = f"cannot be tested: the runs have only {episodes} episode{'s' if episodes > 1 else ''}"
            found.append(Claim(name, env, statement, test, float("nan"), float("nan"), verdict, (), episodes, alpha, steps))
            continue

        raw = []  # (other, values of other, welch, permutation, reverse welch, reverse permutation)
        a = _measure(groups[(env, subject)], measure, used)
        for other in present:
            b = _measure(groups[(env, other)], measure, used)
            if len(a) >= 2 and len(b) >= 2:
                tests = [welch_t_test(a, b, alternative=alt) for alt in ("greater", "less")]
                tests += [permutation_test(a, b, alternative=alt, max_exact=max_exact, resamples=resamples, seed=seed)
                          for alt in ("greater", "less")]
                raw.append((other, b, tests[0], tests[2], tests[1], tests[3]))
            else:
                raw.append((other, b, None, None, None, None))
        testable = [i for i, r in enumerate(raw) if r[2] is not None]

        def adjusted(column: int) -> dict[int, float]:
            # A Welch p of nan (both samples constant and equal) is no evidence: count it as 1.
            ps = [raw[i][column].p_value for i in testable]
            return dict(zip(testable, holm([1.0 if math.isnan(x) else x for x in ps]).tolist()))

        adj_w, adj_p, adj_w_rev, adj_p_rev = (adjusted(col) for col in (2, 3, 4, 5))

        comparisons = []
        for i, (other, b, w, p, _, _) in enumerate(raw):
            diff = float(a.mean() - b.mean())
            if w is None:
                short = [ag for ag, n in ((subject, len(a)), (other, len(b))) if n < 2]
                verdict = "cannot be tested: " + " and ".join(f"agent {ag}" for ag in short) + \
                          (" has" if len(short) == 1 else " have") + " fewer than 2 runs"
                pw = pp = pv = prev = float("nan")
            else:
                pw, pp = adj_w[i], adj_p[i]
                pv, prev = max(pw, pp), max(adj_w_rev[i], adj_p_rev[i])
                if diff < 0:
                    # The wrong sign is a contradiction of the claim as stated; whether the reverse is more
                    # than chance is a separate question, answered by the reverse test.
                    chance = ", which could be chance" if prev >= alpha else ""
                    verdict = (f"contradicted: {_contradiction(measure, subject, other)} "
                               f"(difference {diff:+.3g}; reverse {_p_text(prev)}{chance})")
                elif pv < alpha:
                    verdict = f"supported ({_p_text(pv)})"
                else:
                    verdict = f"not supported at these run counts ({_p_text(pv)}): the difference could be chance"
            comparisons.append(Comparison(subject, other, len(a), len(b), float(a.mean()), float(b.mean()), diff,
                                          w, p, pw, pp, pv, prev, verdict))

        contradicted = [c for c in comparisons if c.verdict.startswith("contradicted")]
        untestable = [c for c in comparisons if c.welch is None]
        tested = [c for c in comparisons if c.welch is not None]
        decider = max(tested, key=lambda c: c.p_value) if tested else None
        if contradicted:
            verdict = "contradicted: " + "; ".join(c.verdict.removeprefix("contradicted: ") for c in contradicted)
        elif untestable:
            verdict = "; ".join(c.verdict for c in untestable)
        elif all(c.p_value < alpha for c in tested):
            verdict = f"supported ({_p_text(decider.p_value)})"
        else:
            against = f"against {decider.other}: " if len(tested) > 1 else ""
            verdict = f"not supported at these run counts ({against}{_p_text(decider.p_value)}): the difference could be chance"
        statistic = decider.welch.statistic if decider else float("nan")
        p_value = decider.p_value if decider else float("nan")
        found.append(Claim(name, env, statement, test, statistic, p_value, verdict, tuple(comparisons), episodes, alpha,
                           steps))
    return found


def verdict_in_words(claim: Claim, paper_episodes: int) -> str:
    """A claim's verdict as a sentence for a reader, saying what its run counts and episodes allow
    (``paper_episodes``: the paper's budget, to flag a grid compared before it is complete)."""
    if claim.episodes >= paper_episodes:
        partial = ""
    elif claim.steps is not None:
        partial = (f" (on the episodes within the first {claim.steps:,} training steps, at least {claim.episodes} per "
                   f"run, of the paper's {paper_episodes:,}: it may change with more episodes)")
    else:
        partial = f" (on the first {claim.episodes:,} of the paper's {paper_episodes:,} episodes: it may change with more episodes)"
    if claim.verdict.startswith("supported"):
        return (f"These runs support the claim{partial}: every comparison is unlikely under chance alone "
                f"{claim.verdict.removeprefix('supported ')}. That is evidence from one grid of seeds, not proof.")
    if claim.verdict.startswith("contradicted"):
        against = [k for k in claim.comparisons if k.verdict.startswith("contradicted")]
        strong = any(k.p_reverse < claim.alpha for k in against)
        which = " and ".join(AGENT_LABELS.get(k.other, k.other) for k in against)
        return (f"These runs do not bear the claim out{partial}: against {which} the ordering is the reverse of "
                f"the paper's, and " + ("the reverse ordering is itself unlikely to be chance."
                                        if strong else "that reverse ordering could itself be chance."))
    if claim.verdict.startswith("cannot"):
        return f"The claim cannot be tested on these runs: {claim.verdict.removeprefix('cannot be tested: ')}."
    return (f"These runs agree with the paper's ordering but do not confirm it{partial}: differences this "
            f"size could be chance with these run counts. Not confirmed is not refuted.")


def format_claims(found: Sequence[Claim]) -> str:
    """The claims as text: per claim the paper's words, the test, the verdict, then each comparison."""
    if not found:
        return ("Claims of the paper: none can be tested on these runs (they need gated and another agent on "
                "Mountain Car or Lunar Lander, or baseline and forward_model or gated on Half Cheetah).")
    lines = ["Claims of the paper, tested on these runs",
             "(one-sided tests; p: the larger of Welch's t-test and a permutation test, Holm-corrected "
             "over the claim's comparisons)"]
    for c in found:
        per_run = (f"the episodes within the first {c.steps:,} training steps, at least {c.episodes} per run"
                   if c.steps is not None else f"{c.episodes} episodes per run")
        lines += ["", f"{c.name}  [{c.environment}, {per_run}]",
                  f"  paper:   {c.statement}", f"  test:    {c.test}", f"  verdict: {c.verdict}"]
        for k in c.comparisons:
            head = f"    {k.subject} vs {k.other:14s} runs {k.n_subject} vs {k.n_other}   " \
                   f"means {k.mean_subject:.2f} vs {k.mean_other:.2f} (difference {k.difference:+.2f})"
            lines.append(head)
            if k.welch is not None and k.permutation is not None:
                kind = "exact" if k.permutation.exact else "Monte Carlo"
                lines.append(f"      Welch t = {k.welch.statistic:.2f} (df {k.welch.df:.1f}), p = {k.welch.p_value:.3g}, "
                             f"Holm {k.p_welch:.3g};  permutation ({kind}, {k.permutation.arrangements} splits) "
                             f"p = {k.permutation.p_value:.3g}, Holm {k.p_permutation:.3g}")
            lines.append(f"      → {k.verdict}")
    return "\n".join(lines)


def key_findings(runs: Sequence[RunRecords], paper_episodes: int | dict[str, int], notes: Sequence[str] = ()) -> str:
    """The "Key findings" box of a replication chapter, as MyST Markdown (display it with
    ``IPython.display.Markdown``): what budget the runs reach, each claim's verdict in words
    (:func:`verdict_in_words`), where the paper's Table II means fall against our 95 % intervals, and any
    ``notes`` (one sentence each). Computed from the runs, so it is right for a partial grid too.
    ``paper_episodes``: the paper's episodes per run, one number or one per environment. Introduced in
    chapter 8."""
    present = [r for r in runs if r.episodes]
    if not present:
        raise ValueError("key_findings: no run has an episode yet")
    envs = sorted({r.config.env for r in present}, key=_ENV_ORDER.get)
    stats = table(present)
    found = claims(present)
    lines = [":::{admonition} Key findings", ":class: important", ""]
    for env in envs:
        episodes = paper_episodes[env] if isinstance(paper_episodes, dict) else paper_episodes
        cells = {agent: s for (e, agent), s in stats.items() if e == env}
        n = min(s["episodes"] for s in cells.values())
        counts = ", ".join(f"{AGENT_LABELS.get(a, a)} {s['runs']}" for a, s in cells.items())
        complete = "every run complete" if n >= episodes else f"the first {n:,} of the paper's {episodes:,} episodes"
        lines.append(f"- **Budget** ({ENV_TITLES[env]}): runs per agent: {counts}; {complete}.")
        for claim in found:
            if claim.environment == env:
                lines.append(f"- **{claim.name[0].upper() + claim.name[1:]}.** {verdict_in_words(claim, episodes)}")
        level = []
        for agent, s in cells.items():
            paper = PAPER_TABLE_II.get(env, {}).get(agent)
            if paper is None or math.isnan(s["ci_low"]):
                continue
            where = ("below" if paper[0] < s["ci_low"] else "above" if paper[0] > s["ci_high"] else "inside")
            level.append(f"{AGENT_LABELS.get(agent, agent)} {s['mean']:.1f} [{s['ci_low']:.1f}, {s['ci_high']:.1f}], "
                         f"paper {paper[0]:.1f}, {where} our interval")
        if level:
            lines.append(f"- **Level** ({ENV_TITLES[env]}). Our mean score with its 95 % interval, beside the paper's "
                         "mean: " + "; ".join(level) + ".")
    lines += [f"- {note}" for note in notes]
    lines.append(":::")
    return "\n".join(lines)


def intrinsic_per_step(run: RunRecords, episodes: int | None = None) -> float:
    """A run's intrinsic reward per training step over its first ``episodes`` episodes (all by default):
    what its motivation paid on average, comparable across episode lengths. Introduced in chapter 8."""
    n = run.episodes if episodes is None else episodes
    steps = float(np.sum(run.records["train_length"][:n]))
    if steps == 0:
        raise ValueError(f"intrinsic_per_step: {_label(run)} has no training step in its first {n} episodes")
    return float(np.sum(run.records["intrinsic_return"][:n])) / steps
