"""The paper's claims tested on our runs: a one-sided test for each comparison a claim makes, and the
verdict in words.

The paper reports mean ± std over 10 (Mountain Car) or 5 runs and draws its conclusions by eye. Here every
conclusion it states (:data:`minimm.paper.facts.CLAIMS`) is a :class:`Claim` made of one :class:`Comparison`
per other agent, each tested two ways, and the verdicts say what 5-10 runs can and cannot show. Nothing here
needs torch: the functions read :class:`minimm.run.records.RunRecords`.

The testing: :func:`claims` tests each claim, :func:`compare` its comparisons, :func:`comparison_verdict`
and :func:`claim_verdict` give their verdicts. The words: :func:`verdict_in_words` says a verdict to a
reader, :func:`format_claims` prints them all.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, NamedTuple, Sequence

import numpy as np

from minimm.analysis.scores import by_agent, common_steps, equal_budget, instability, run_score
from minimm.analysis.statistics import PermutationResult, TTestResult, holm, permutation_test, welch_t_test
from minimm.paper.facts import AGENT_LABELS, CLAIMS
from minimm.run.records import RunRecords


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
    return np.array([instability(r.records["test_return"][: used(r)]) for r in runs])


def _contradiction(measure: str, subject: str, other: str) -> str:
    if measure == "score":
        return f"{other} scored higher"
    return f"{subject}'s returns swing less than {other}'s"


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
            verdict = f"cannot be tested: the runs have only {episodes} episode{'s' if episodes > 1 else ''}"
            found.append(
                Claim(name, env, statement, test, float("nan"), float("nan"), verdict, (), episodes, alpha, steps)
            )
            continue
        a = _measure(groups[(env, subject)], measure, used)
        measured = {other: _measure(groups[(env, other)], measure, used) for other in present}
        comparisons = compare(subject, a, measured, measure, alpha, seed=seed, max_exact=max_exact, resamples=resamples)
        verdict, statistic, p_value = claim_verdict(comparisons, alpha)
        found.append(
            Claim(name, env, statement, test, statistic, p_value, verdict, comparisons, episodes, alpha, steps)
        )
    return found


def _test_in_words(measure: str, episodes: int, most: int, steps: int | None, comparisons: int, alpha: float) -> str:
    """The test of a claim, in words: its measure over which episodes, the two tests and the correction."""
    if steps is None:
        which, half = f"episodes 1-{episodes}", f"episodes {int(episodes * 0.5) + 1}-{episodes}"
    else:
        which = f"episodes 1-N, N = {episodes}-{most}: those that ended within the first {steps:,} training steps"
        half = f"the last half of its episodes within the first {steps:,} training steps"
    if measure == "score":
        what = f"run scores (each run's mean test return over {which})"
    else:
        what = f"each run's std of its test returns over {half} (instability)"
    return (
        f"one-sided Welch t-test and one-sided permutation test on the difference of means of {what}; "
        f"p = the larger of the two, each Holm-corrected over {comparisons} comparison"
        f"{'s' if comparisons > 1 else ''}; alpha = {alpha}"
    )


class _Tests(NamedTuple):
    """The raw tests of one comparison, each way (``None``: an agent has fewer than 2 runs)."""

    other: str
    values: np.ndarray
    welch: TTestResult | None
    permutation: PermutationResult | None
    welch_reverse: TTestResult | None
    permutation_reverse: PermutationResult | None


def compare(
    subject: str,
    a: np.ndarray,
    others: dict[str, np.ndarray],
    measure: str,
    alpha: float,
    seed: int = 0,
    max_exact: int = 20_000,
    resamples: int = 20_000,
) -> tuple[Comparison, ...]:
    """The comparisons of one claim: is ``subject``'s measure (``a``, one value per run) greater than each
    other agent's (``others``)? Welch's t-test and a permutation test each way, Holm-corrected over the
    claim's comparisons (see :func:`claims`), each with its verdict (:func:`comparison_verdict`)."""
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
        # A Welch p of nan (both samples constant and equal) is no evidence: count it as 1.
        ps = [getattr(raw[i], test).p_value for i in testable]
        return dict(zip(testable, holm([1.0 if math.isnan(x) else x for x in ps]).tolist()))

    adj_w, adj_p, adj_w_rev, adj_p_rev = (
        adjusted(test) for test in ("welch", "permutation", "welch_reverse", "permutation_reverse")
    )
    comparisons = []
    for i, (other, b, w, p, _, _) in enumerate(raw):
        diff = float(a.mean() - b.mean())
        if w is None:
            short = [ag for ag, n in ((subject, len(a)), (other, len(b))) if n < 2]
            verdict = (
                "cannot be tested: "
                + " and ".join(f"agent {ag}" for ag in short)
                + (" has" if len(short) == 1 else " have")
                + " fewer than 2 runs"
            )
            pw = pp = pv = prev = float("nan")
        else:
            pw, pp = adj_w[i], adj_p[i]
            pv, prev = max(pw, pp), max(adj_w_rev[i], adj_p_rev[i])
            verdict = comparison_verdict(measure, subject, other, diff, pv, prev, alpha)
        comparisons.append(
            Comparison(
                subject, other, len(a), len(b), float(a.mean()), float(b.mean()), diff, w, p, pw, pp, pv, prev, verdict
            )
        )
    return tuple(comparisons)


def comparison_verdict(
    measure: str, subject: str, other: str, difference: float, p_value: float, p_reverse: float, alpha: float
) -> str:
    """The verdict of one tested comparison, in words: "contradicted: …" when the difference has the wrong
    sign, "supported (p = …)" when ``p_value`` < ``alpha``, else "not supported at these run counts"."""
    if difference < 0:
        # The wrong sign is a contradiction of the claim as stated; whether the reverse is more than chance
        # is a separate question, answered by the reverse test.
        chance = ", which could be chance" if p_reverse >= alpha else ""
        return (
            f"contradicted: {_contradiction(measure, subject, other)} "
            f"(difference {difference:+.3g}; reverse {_p_text(p_reverse)}{chance})"
        )
    if p_value < alpha:
        return f"supported ({_p_text(p_value)})"
    return f"not supported at these run counts ({_p_text(p_value)}): the difference could be chance"


def claim_verdict(comparisons: Sequence[Comparison], alpha: float) -> tuple[str, float, float]:
    """A claim's verdict from its comparisons (it holds only if every one holds), with the Welch statistic
    and the adjusted p-value of the comparison that decides it (the tested one with the largest p)."""
    contradicted = [c for c in comparisons if c.verdict.startswith("contradicted")]
    untestable = [c for c in comparisons if c.welch is None]
    tested = [c for c in comparisons if c.welch is not None]
    decider = max(tested, key=lambda c: c.p_value) if tested else None
    if contradicted:
        verdict = "contradicted: " + "; ".join(c.verdict.removeprefix("contradicted: ") for c in contradicted)
    elif untestable:
        verdict = "; ".join(c.verdict for c in untestable)
    elif decider is not None and all(c.p_value < alpha for c in tested):
        verdict = f"supported ({_p_text(decider.p_value)})"
    else:
        assert decider is not None  # a claim has at least one comparison, each tested or untestable
        against = f"against {decider.other}: " if len(tested) > 1 else ""
        verdict = (
            f"not supported at these run counts ({against}{_p_text(decider.p_value)}): the difference could be chance"
        )
    statistic = decider.welch.statistic if decider and decider.welch else float("nan")
    p_value = decider.p_value if decider else float("nan")
    return verdict, statistic, p_value


def verdict_in_words(claim: Claim, paper_episodes: int) -> str:
    """A claim's verdict as a sentence for a reader, saying what its run counts and episodes allow
    (``paper_episodes``: the paper's budget, to flag a grid compared before it is complete)."""
    if claim.episodes >= paper_episodes:
        partial = ""
    elif claim.steps is not None:
        partial = (
            f" (on the episodes within the first {claim.steps:,} training steps, at least {claim.episodes} per "
            f"run, of the paper's {paper_episodes:,}: it may change with more episodes)"
        )
    else:
        partial = f" (on the first {claim.episodes:,} of the paper's {paper_episodes:,} episodes: it may change with more episodes)"
    if claim.verdict.startswith("supported"):
        return (
            f"These runs support the claim{partial}: every comparison is unlikely under chance alone "
            f"{claim.verdict.removeprefix('supported ')}. That is evidence from one grid of seeds, not proof."
        )
    if claim.verdict.startswith("contradicted"):
        against = [k for k in claim.comparisons if k.verdict.startswith("contradicted")]
        strong = any(k.p_reverse < claim.alpha for k in against)
        which = " and ".join(AGENT_LABELS.get(k.other, k.other) for k in against)
        return (
            f"These runs do not bear the claim out{partial}: against {which} the ordering is the reverse of "
            f"the paper's, and "
            + (
                "the reverse ordering is itself unlikely to be chance."
                if strong
                else "that reverse ordering could itself be chance."
            )
        )
    if claim.verdict.startswith("cannot"):
        return f"The claim cannot be tested on these runs: {claim.verdict.removeprefix('cannot be tested: ')}."
    return (
        f"These runs agree with the paper's ordering but do not confirm it{partial}: differences this "
        f"size could be chance with these run counts. Not confirmed is not refuted."
    )


def format_claims(found: Sequence[Claim]) -> str:
    """The claims as text: per claim the paper's words, the test, the verdict, then each comparison."""
    if not found:
        return (
            "Claims of the paper: none can be tested on these runs (they need gated and another agent on "
            "Mountain Car or Lunar Lander, or baseline and forward_model or gated on Half Cheetah)."
        )
    lines = [
        "Claims of the paper, tested on these runs",
        "(one-sided tests; p: the larger of Welch's t-test and a permutation test, Holm-corrected "
        "over the claim's comparisons)",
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
            f"  verdict: {c.verdict}",
        ]
        for k in c.comparisons:
            head = (
                f"    {k.subject} vs {k.other:14s} runs {k.n_subject} vs {k.n_other}   "
                f"means {k.mean_subject:.2f} vs {k.mean_other:.2f} (difference {k.difference:+.2f})"
            )
            lines.append(head)
            if k.welch is not None and k.permutation is not None:
                kind = "exact" if k.permutation.exact else "Monte Carlo"
                lines.append(
                    f"      Welch t = {k.welch.statistic:.2f} (df {k.welch.df:.1f}), p = {k.welch.p_value:.3g}, "
                    f"Holm {k.p_welch:.3g};  permutation ({kind}, {k.permutation.arrangements} splits) "
                    f"p = {k.permutation.p_value:.3g}, Holm {k.p_permutation:.3g}"
                )
            lines.append(f"      → {k.verdict}")
    return "\n".join(lines)
