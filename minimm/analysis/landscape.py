"""Agent kinds beyond the paper's four, set beside its agents on one environment (chapter 10).

The paper makes no claim about random network distillation (``rnd``) or the intrinsic curiosity module
(``icm``), so a new kind's runs are compared with a paper agent's runs as an ablation is with the preset
(:func:`~minimm.analysis.ablations.two_sided`): on the score of Table II over the episodes both have, by
Welch's two-sided test, in the words *higher (significant)*, *lower (significant)* or *inconclusive*.

The paper's hypothesis on exploration is about any intrinsic reward: it helps the agent escape the trap of
standing still. So on an environment with a goal each new kind is tested against the baseline as the
paper's motivated agents are (:func:`~minimm.analysis.endpoints.compare_first_success`): Fisher's one-sided
test on the runs that ever succeed, the log-rank test on how soon, *supported* where Fisher's rejects.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from minimm.analysis.ablations import INCONCLUSIVE, TwoSided, scores_on_one_budget, two_sided
from minimm.analysis.endpoints import TIME_LIMITS, compare_first_success, first_success
from minimm.analysis.scores import table
from minimm.analysis.verdicts import SUPPORTED, p_text
from minimm.kinds import AGENT_LABELS
from minimm.run.records import RunRecords


@dataclass(frozen=True)
class KindComparison:
    """The runs of one agent kind against those of another, on one environment and budget."""

    env: str
    kind: str
    other: str
    episodes: int
    scores: np.ndarray
    other_scores: np.ndarray
    test: TwoSided


def _one_environment(runs: Sequence[RunRecords]) -> str:
    envs = sorted({r.config.env for r in runs})
    if len(envs) != 1:
        raise ValueError(f"runs of one environment are compared, got {envs or 'none'}")
    return envs[0]


def _one_budget(runs: Sequence[RunRecords]) -> None:
    """The endpoint counts a run's every episode: runs of unequal length would not be counted alike."""
    lengths = {r.episodes for r in runs}
    if len(lengths) > 1:
        raise ValueError(f"the runs have {min(lengths):,} to {max(lengths):,} episodes: compare runs of one budget")


def compare_kinds(
    runs: Sequence[RunRecords], kind: str, other: str, episodes: int | None = None, alpha: float = 0.05
) -> KindComparison:
    """The ``kind`` runs of ``runs`` against its ``other`` runs on the mean test return over their first
    ``episodes`` episodes (default: the fewest any of those runs has), by Welch's two-sided test.

    Raises ValueError for runs of several environments, fewer than two runs of either kind, or a budget
    some run lacks.
    """
    env = _one_environment(runs)
    a = [r for r in runs if r.config.agent == kind]
    b = [r for r in runs if r.config.agent == other]
    if len(a) < 2 or len(b) < 2:
        raise ValueError(f"{len(a)} {kind} and {len(b)} {other} runs, need at least 2 of each")
    budget, x, y = scores_on_one_budget(a, b, episodes)
    return KindComparison(env, kind, other, budget, x, y, two_sided(x, y, alpha))


def landscape_table(runs: Sequence[RunRecords], kinds: Sequence[str]) -> str:
    """Table II for ``kinds`` (in that order) as a Markdown table: runs, mean ± std of the run scores, the 95 %
    bootstrap interval, and where the environment has a goal, the runs that ever reach it and the median
    episode of the first success among those that do. Raises ValueError for runs of several environments or
    of unequal numbers of episodes, or a kind without runs."""
    env = _one_environment(runs)
    _one_budget(runs)
    stats = table(runs)
    goal = env in TIME_LIMITS
    head = "| agent | runs | score (mean ± std) | 95 % CI |" + (
        " reach the goal | first success (median episode) |" if goal else ""
    )
    rows = [head, "|---|---:|---:|---:|" + ("---:|---:|" if goal else "")]
    for kind in kinds:
        if (env, kind) not in stats:
            raise ValueError(f"no {kind} runs among the runs")
        s = stats[(env, kind)]
        row = (
            f"| {AGENT_LABELS.get(kind, kind)} | {s['runs']} | {s['mean']:.1f} ± {s['std']:.1f} | "
            f"[{s['ci_low']:.1f}, {s['ci_high']:.1f}] |"
        )
        if goal:
            found = [first_success(r) for r in runs if r.config.agent == kind]
            hit = [f for f in found if f is not None]
            # the median of an even count can fall between two episodes (196.5): printed as it is, not truncated
            row += f" {len(hit)} of {len(found)} | {f'{np.median(hit):g}' if hit else '–'} |"
        rows.append(row)
    return "\n".join(rows)


def _against(c: KindComparison) -> str:
    low, high = c.test.interval
    line = (
        f"against the {AGENT_LABELS.get(c.other, c.other)} ({c.other_scores.mean():.1f}) "
        f"{c.test.difference:+.1f} [95 % CI {low:.1f}, {high:.1f}], two-sided Welch {p_text(c.test.p_value)}: "
        f"*{c.test.verdict}*"
    )
    if c.test.verdict == INCONCLUSIVE:
        line += f" (detectable ≈ {c.test.detectable:.0f})"
    return line


def landscape_findings(
    runs: Sequence[RunRecords],
    kinds: Sequence[str],
    against: Sequence[str] = ("baseline", "gated"),
    alpha: float = 0.05,
) -> list[str]:
    """One sentence per kind of ``kinds``: its score against each kind of ``against``
    (:func:`compare_kinds`) and, where the environment has a goal, the exploration endpoint against the
    baseline (the module docstring). Raises ValueError as :func:`compare_kinds` does, and for runs of
    unequal numbers of episodes."""
    env = _one_environment(runs)
    _one_budget(runs)
    found = []
    for kind in kinds:
        comparisons = [compare_kinds(runs, kind, other, alpha=alpha) for other in against]
        first = comparisons[0]
        sentence = (
            f"**{AGENT_LABELS.get(kind, kind)}** ({len(first.scores)} runs, {first.scores.mean():.1f} ± "
            f"{first.scores.std(ddof=1):.1f} over episodes 1–{first.episodes}): "
            + "; ".join(_against(c) for c in comparisons)
        )
        if env in TIME_LIMITS:
            own = [r for r in runs if r.config.agent == kind]
            base = [r for r in runs if r.config.agent == "baseline"]
            if len(base) < 2:
                raise ValueError(f"{len(base)} baseline runs: the endpoint needs at least 2")
            e = compare_first_success(own, base)
            what = "reach the goal" if env == "mountaincar" else "land"
            word = SUPPORTED if e.share_p < alpha else INCONCLUSIVE
            sentence += (
                f". Runs that ever {what}: {e.succeeded[0]} of {e.runs[0]} against the baseline's {e.succeeded[1]} "
                f"of {e.runs[1]} (Fisher's one-sided {p_text(e.share_p)}; sooner, log-rank {p_text(e.logrank_p)}): "
                f"more often than the baseline, *{word}*"
            )
        found.append(sentence + ".")
    return found
