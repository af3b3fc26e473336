"""The paper's claims tested on our runs: a one-sided test for each comparison a claim makes, a dataclass
per comparison and per claim, and the verdicts in words.

The paper reports mean ± std over 10 (Mountain Car) or 5 runs and draws its conclusions by eye. Here every
conclusion it states (:data:`minimm.paper.facts.CLAIMS`) is a :class:`Claim` made of one :class:`Comparison`
per other agent, each tested two ways, and the verdicts say what 5-20 runs can and cannot show. Nothing here
needs torch: the functions read :class:`minimm.run.records.RunRecords`.

The testing: :func:`claims` tests each claim, :func:`compare` its comparisons. The words come from
:mod:`minimm.analysis.verdicts` (*supported*, *opposite (significant)*, *inconclusive*);
:func:`verdict_in_words` says a claim's verdict to a reader, :func:`format_claims` prints them all.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, NamedTuple, Sequence

import numpy as np

from minimm.analysis.scores import by_agent, common_steps, equal_budget, instability, run_score
from minimm.analysis.statistics import (
    PermutationResult,
    TTestResult,
    detectable_difference,
    holm,
    permutation_test,
    welch_interval,
    welch_t_test,
)
from minimm.analysis.verdicts import (
    INCONCLUSIVE,
    OPPOSITE,
    SUPPORTED,
    claim_verdict,
    comparison_verdict,
    intersection_union,
    p_text,
)
from minimm.kinds import AGENT_LABELS
from minimm.paper.facts import CLAIMS
from minimm.run.records import RunRecords, run_name


@dataclass(frozen=True, kw_only=True)
class Comparison:
    """One one-sided comparison inside a :class:`Claim`: is ``subject``'s measure greater than ``other``'s?

    ``difference`` is mean(subject) − mean(other), ``ci_low``/``ci_high`` its two-sided 95 % Welch
    interval, ``detectable`` the smallest true difference a one-sided test at the claim's α detects with
    80 % power at these spreads and run counts (:func:`~minimm.analysis.statistics.detectable_difference`).
    ``welch`` and ``permutation`` are the tests (None when an agent has fewer than 2 runs); ``p_welch`` and
    ``p_permutation`` their raw p-values; ``p_value`` the larger of the two, so a verdict needs both.
    ``p_reverse`` is the same for the opposite hypothesis (other's measure greater). ``p_holm`` and
    ``p_reverse_holm`` are those Holm-adjusted over the claim's comparisons, for reading each comparison
    as a claim of its own. ``verdict`` is the word of the raw p-values (this comparison's part in the
    claim's intersection–union test); ``verdict_holm`` the word of the Holm-adjusted ones.
    """

    subject: str
    other: str
    n_subject: int
    n_other: int
    mean_subject: float
    mean_other: float
    difference: float
    ci_low: float
    ci_high: float
    detectable: float
    welch: TTestResult | None
    permutation: PermutationResult | None
    p_welch: float
    p_permutation: float
    p_value: float
    p_reverse: float
    p_holm: float
    p_reverse_holm: float
    verdict: str
    verdict_holm: str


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
        The test used, in words: measure, tests, how the comparisons combine.
    statistic
        Welch's t of the comparison that decides the verdict (the one with the largest raw p-value); nan
        when nothing could be tested.
    p_value
        The intersection–union p-value: the largest raw p-value of the comparisons (nan if none tested).
    verdict
        One of *supported*, *opposite (significant)*, *inconclusive* (:mod:`minimm.analysis.verdicts`).
    detail
        What decided it, in one line: the deciding comparisons with their difference, 95 % interval and
        detectable difference, or why the claim cannot be tested ("cannot be tested: …").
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
    detail: str
    comparisons: tuple[Comparison, ...]
    episodes: int
    alpha: float
    steps: int | None = None


def _measure(runs: list[RunRecords], measure: str, used: Callable[[RunRecords], int]) -> np.ndarray:
    if measure == "score":
        return np.array([run_score(r, used(r)) for r in runs])
    return np.array([instability(r.records["test_return"][: used(r)]) for r in runs])


def claims(
    runs: Sequence[RunRecords],
    alpha: float = 0.05,
    seed: int = 0,
    max_exact: int = 20_000,
    resamples: int = 20_000,
    budget: str = "episodes",
) -> list[Claim]:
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
    difference of means (exact up to ``max_exact`` arrangements, else ``resamples`` seeded random ones);
    a comparison's p-value is the larger of the two, so a verdict needs both.

    The verdict (:func:`~minimm.analysis.verdicts.claim_verdict`): *supported* when every comparison's raw
    p-value is below ``alpha`` (the intersection–union test: a claim of "best of all" is a conjunction,
    and needs no correction); *opposite (significant)* when the reverse test of some comparison rejects
    after Holm's correction over the claim's comparisons (a union: "some other agent is better");
    otherwise *inconclusive*, also when an agent has fewer than 2 runs. Inconclusive is not evidence
    against the claim: 5 runs detect only large differences, and each comparison says how large.
    """
    groups = by_agent(runs)
    found: list[Claim] = []
    for name, env, subject, others, measure, statement in CLAIMS:
        present = [o for o in others if (env, o) in groups]
        if (env, subject) not in groups or not present:
            continue
        env_runs = [r for (e, _), members in groups.items() if e == env for r in members]
        used = equal_budget(env_runs, budget)
        episodes = min(used(r) for r in env_runs)
        steps = common_steps(env_runs)[env] if budget == "steps" else None
        test = _test_in_words(measure, episodes, max(used(r) for r in env_runs), steps, len(present), alpha)
        if measure == "instability" and episodes < 3:
            detail = f"cannot be tested: the runs have only {episodes} episode{'s' if episodes > 1 else ''}"
            found.append(
                Claim(name, env, statement, test, math.nan, math.nan, INCONCLUSIVE, detail, (), episodes, alpha, steps)
            )
            continue
        a = _measure(groups[(env, subject)], measure, used)
        measured = {other: _measure(groups[(env, other)], measure, used) for other in present}
        comparisons = compare(subject, a, measured, alpha, seed=seed, max_exact=max_exact, resamples=resamples)
        verdict, detail, statistic, p_value = _decide(comparisons, measure, alpha)
        found.append(
            Claim(name, env, statement, test, statistic, p_value, verdict, detail, comparisons, episodes, alpha, steps)
        )
    return found


def _test_in_words(measure: str, episodes: int, most: int, steps: int | None, comparisons: int, alpha: float) -> str:
    """The test of a claim, in words: its measure over which episodes, the two tests and how they combine."""
    if steps is None:
        which, half = f"episodes 1-{episodes}", f"episodes {int(episodes * 0.5) + 1}-{episodes}"
    else:
        which = f"episodes 1-N, N = {episodes}-{most}: those that ended within the first {steps:,} training steps"
        half = f"the last half of its episodes within the first {steps:,} training steps"
    if measure == "score":
        what = f"run scores (each run's mean test return over {which})"
    else:
        what = f"each run's std of its test returns over {half} (instability)"
    combine = (
        f"the claim holds if each of the {comparisons} comparisons has raw p < alpha (intersection-union test)"
        if comparisons > 1
        else "the claim holds if p < alpha"
    )
    return (
        f"one-sided Welch t-test and one-sided permutation test on the difference of means of {what}; "
        f"p = the larger of the two; {combine}; alpha = {alpha}"
    )


class _Tests(NamedTuple):
    """The raw tests of one comparison, each way (``None``: an agent has fewer than 2 runs)."""

    other: str
    values: np.ndarray
    welch: TTestResult | None
    permutation: PermutationResult | None
    welch_reverse: TTestResult | None
    permutation_reverse: PermutationResult | None


def _p(result: TTestResult | PermutationResult | None) -> float:
    # A Welch p of nan (both samples constant and equal) is no evidence: count it as 1.
    if result is None:
        return math.nan
    return 1.0 if math.isnan(result.p_value) else result.p_value


def compare(
    subject: str,
    a: np.ndarray,
    others: dict[str, np.ndarray],
    alpha: float,
    seed: int = 0,
    max_exact: int = 20_000,
    resamples: int = 20_000,
) -> tuple[Comparison, ...]:
    """The comparisons of one claim: is ``subject``'s measure (``a``, one value per run) greater than each
    other agent's (``others``)? Welch's t-test and a permutation test each way, raw and Holm-adjusted over
    the claim's comparisons, each comparison with its difference, 95 % interval, detectable difference
    and words (see :func:`claims`)."""
    raw: list[_Tests] = []
    for other, b in others.items():
        if len(a) >= 2 and len(b) >= 2:
            welch, welch_reverse = (welch_t_test(a, b, alternative=alt) for alt in ("greater", "less"))
            permutation, permutation_reverse = (
                permutation_test(a, b, alternative=alt, max_exact=max_exact, resamples=resamples, seed=seed)
                for alt in ("greater", "less")
            )
            raw.append(_Tests(other, b, welch, permutation, welch_reverse, permutation_reverse))
        else:
            raw.append(_Tests(other, b, None, None, None, None))
    testable = [i for i, r in enumerate(raw) if r.welch is not None]

    def adjusted(test: str) -> dict[int, float]:
        ps = [_p(getattr(raw[i], test)) for i in testable]
        return dict(zip(testable, holm(ps).tolist()))

    adj_w, adj_p, adj_w_rev, adj_p_rev = (
        adjusted(test) for test in ("welch", "permutation", "welch_reverse", "permutation_reverse")
    )
    comparisons = []
    for i, (other, b, w, p, w_rev, p_rev) in enumerate(raw):
        diff = float(a.mean() - b.mean())
        if w is None:
            nan = math.nan
            low = high = detectable = pw = pp = pv = prev = ph = prevh = nan
            verdict = verdict_holm = INCONCLUSIVE
        else:
            low, high = welch_interval(a, b)
            detectable = detectable_difference(a, b, alpha=alpha)
            pw, pp = _p(w), _p(p)
            pv, prev = max(pw, pp), max(_p(w_rev), _p(p_rev))
            ph, prevh = max(adj_w[i], adj_p[i]), max(adj_w_rev[i], adj_p_rev[i])
            verdict = comparison_verdict(pv, prev, alpha)
            verdict_holm = comparison_verdict(ph, prevh, alpha)
        comparisons.append(
            Comparison(
                subject=subject,
                other=other,
                n_subject=len(a),
                n_other=len(b),
                mean_subject=float(a.mean()),
                mean_other=float(b.mean()),
                difference=diff,
                ci_low=low,
                ci_high=high,
                detectable=detectable,
                welch=w,
                permutation=p,
                p_welch=pw,
                p_permutation=pp,
                p_value=pv,
                p_reverse=prev,
                p_holm=ph,
                p_reverse_holm=prevh,
                verdict=verdict,
                verdict_holm=verdict_holm,
            )
        )
    return tuple(comparisons)


def difference_text(k: Comparison) -> str:
    """A comparison's numbers in one phrase: the difference, its 95 % interval, the raw p and the
    difference detectable at 80 % power, e.g. "difference +15.1 [95 % CI −6.2, 36.4], p = 0.11;
    detectable at 80 % power: 22.6"."""
    if k.welch is None:
        return f"difference {k.difference:+.3g}, untested"
    return (
        f"difference {k.difference:+.3g} [95 % CI {k.ci_low:.3g}, {k.ci_high:.3g}], {p_text(k.p_value)}; "
        f"detectable at 80 % power: {k.detectable:.3g}"
    )


def _untestable(comparisons: Sequence[Comparison]) -> str:
    short: list[str] = []
    for k in comparisons:
        if k.welch is None:
            short += [ag for ag, n in ((k.subject, k.n_subject), (k.other, k.n_other)) if n < 2 and ag not in short]
    return (
        "cannot be tested: "
        + " and ".join(f"agent {ag}" for ag in short)
        + (" has" if len(short) == 1 else " have")
        + " fewer than 2 runs"
    )


def _decide(comparisons: Sequence[Comparison], measure: str, alpha: float) -> tuple[str, str, float, float]:
    """A claim's verdict, its detail line, and the Welch statistic and intersection–union p-value of the
    comparison that decides it (the tested one with the largest raw p)."""
    tested = [k for k in comparisons if k.welch is not None]
    if len(tested) < len(comparisons):
        return INCONCLUSIVE, _untestable(comparisons), math.nan, math.nan
    verdict = claim_verdict([k.p_value for k in tested], [k.p_reverse_holm for k in tested], alpha)
    _, p_value = intersection_union([k.p_value for k in tested], alpha)
    decider = max(tested, key=lambda k: k.p_value)
    if verdict == OPPOSITE:
        against = [k for k in tested if k.p_reverse_holm < alpha]
        detail = "; ".join(
            f"against {k.other}: {_reverse(measure, k)}, Holm-adjusted reverse {p_text(k.p_reverse_holm)} "
            f"({difference_text(k)})"
            for k in against
        )
    else:
        if verdict == INCONCLUSIVE:
            which = f"against {decider.other}"
        elif len(tested) == 1:
            which = f"comparison with {decider.other}"
        else:
            which = f"weakest comparison, against {decider.other}"
        detail = f"{which}: {difference_text(decider)}"
    statistic = decider.welch.statistic if decider.welch else math.nan
    return verdict, detail, statistic, p_value


def _reverse(measure: str, k: Comparison) -> str:
    if measure == "score":
        return f"{k.other} scored higher"
    return f"{k.subject}'s returns swing less than {k.other}'s"


def verdict_in_words(claim: Claim, paper_episodes: int) -> str:
    """A claim's verdict as a sentence for a reader: the word, the numbers that decided it and what its
    run counts and episodes allow (``paper_episodes``: the paper's budget, to flag a grid compared before
    it is complete)."""
    if claim.episodes >= paper_episodes:
        partial = ""
    elif claim.steps is not None:
        partial = (
            f" (on the episodes within the first {claim.steps:,} training steps, at least {claim.episodes} per "
            f"run of the paper's {paper_episodes:,}: a budget of equal experience, not the paper's)"
        )
    else:
        partial = f" (on the first {claim.episodes:,} of the paper's {paper_episodes:,} episodes: it may change with more episodes)"
    if claim.detail.startswith("cannot be tested"):
        return (
            f"*Inconclusive*: the claim {claim.detail.replace('cannot be tested', 'cannot be tested on these runs')}."
        )
    several = len(claim.comparisons) > 1
    if claim.verdict == SUPPORTED:
        every = "every comparison rejects chance (intersection–union test, " if several else "chance is rejected ("
        return (
            f"*Supported*{partial}: {every}{p_text(claim.p_value)}); the {claim.detail}. That is evidence from one "
            "grid of seeds, not proof."
        )
    if claim.verdict == OPPOSITE:
        against = [k for k in claim.comparisons if k.p_reverse_holm < claim.alpha]
        which = " and ".join(AGENT_LABELS.get(k.other, k.other) for k in against)
        return (
            f"*Opposite (significant)*{partial}: against {which} the ordering is the reverse of the paper's, "
            f"and the reverse is itself unlikely to be chance ({claim.detail})."
        )
    decider = max(claim.comparisons, key=lambda k: k.p_value)
    label = AGENT_LABELS.get(decider.other, decider.other)
    which = f"the weakest comparison, against {label}," if several else f"the comparison with {label}"
    sign = (
        "the sign is the paper's, but the difference could be chance"
        if decider.difference > 0
        else "the sign is the reverse of the paper's, and that could be chance too"
    )
    return (
        f"*Inconclusive*{partial}: {which} gives {difference_text(decider)}; {sign}. "
        "Inconclusive is not refuted: a true difference smaller than the detectable one would often go unseen."
    )


def format_claims(found: Sequence[Claim]) -> str:
    """The claims as text: per claim the paper's words, the test, the verdict, then each comparison with
    its raw and Holm-adjusted p-values."""
    if not found:
        return (
            "Claims of the paper: none can be tested on these runs (they need gated and another agent on "
            "Mountain Car or Lunar Lander, or baseline and forward_model or gated on Half Cheetah)."
        )
    lines = [
        "Claims of the paper, tested on these runs",
        "(one-sided tests; p: the larger of Welch's t-test and a permutation test, raw; a claim of several "
        "comparisons holds if each has p < alpha, the intersection-union test; Holm-adjusted p-values are "
        "for reading a comparison on its own)",
    ]
    for c in found:
        per_run = (
            f"the episodes within the first {c.steps:,} training steps, at least {c.episodes} per run"
            if c.steps is not None
            else f"{c.episodes} episodes per run"
        )
        lines += [
            "",
            f"{c.name}  [{c.environment}, {per_run}]",
            f"  paper:   {c.statement}",
            f"  test:    {c.test}",
            f"  verdict: {c.verdict} ({p_text(c.p_value)}); {c.detail}",
        ]
        for k in c.comparisons:
            head = (
                f"    {k.subject} vs {k.other:14s} runs {k.n_subject} vs {k.n_other}   "
                f"means {k.mean_subject:.2f} vs {k.mean_other:.2f}; {difference_text(k)}"
            )
            lines.append(head)
            if k.welch is not None and k.permutation is not None:
                kind = "exact" if k.permutation.exact else "Monte Carlo"
                lines.append(
                    f"      Welch t = {k.welch.statistic:.2f} (df {k.welch.df:.1f}), p = {k.p_welch:.3g};  "
                    f"permutation ({kind}, {k.permutation.arrangements} splits) p = {k.p_permutation:.3g};  "
                    f"reverse p = {k.p_reverse:.3g};  Holm-adjusted p = {k.p_holm:.3g}, reverse {k.p_reverse_holm:.3g}"
                )
            lines.append(f"      → {k.verdict} (alone, Holm-adjusted: {k.verdict_holm})")
    return "\n".join(lines)


def claims_by_budget(runs: Sequence[RunRecords], budgets: Sequence[int], **options: Any) -> dict[int, list[Claim]]:
    """The claims (:func:`claims`, with ``options``) on the first ``N`` episodes of every run, for each ``N`` of
    ``budgets``: which conclusions an earlier budget already gave. Raises ValueError for a budget that some
    run has not reached."""
    out = {}
    for n in budgets:
        short = [r for r in runs if r.episodes < n]
        if short:
            raise ValueError(f"{run_name(short[0].config)} has {short[0].episodes} episodes, fewer than {n}")
        out[n] = claims([r.first(n) for r in runs], **options)
    return out


def budget_changes(by_budget: dict[int, list[Claim]]) -> list[str]:
    """One line per claim of :func:`claims_by_budget`: its word at each budget, then whether it held from the
    first budget to the last ("the same at every budget" or "changed")."""
    budgets = sorted(by_budget)
    names = [c.name for c in by_budget[budgets[0]]]
    lines = []
    for name in names:
        words = [next(c.verdict for c in by_budget[n] if c.name == name) for n in budgets]
        said = ", ".join(f"*{w}* at {n:,} episodes" for w, n in zip(words, budgets))
        lines.append(
            f"{name[0].upper() + name[1:]}: {said}: "
            + ("the same at every budget" if len(set(words)) == 1 else "changed")
        )
    return lines
