"""Aggregate metrics from the RL evaluation literature: the interquartile mean (IQM) and the probability of
improvement, with stratified-bootstrap confidence intervals, as ``rliable`` computes them (Agarwal et al.
2021).

Few runs and skewed scores (a run stuck in a crash loop beside runs that land) make the mean fragile and
the median noisy. The IQM is the mean of the middle half of all scores: robust to a stuck run, yet using
half the data. The probability of improvement P(X > Y) asks a different question from a difference of
means: how often does a run of X beat a run of Y? Both are read with a confidence interval from the
stratified bootstrap: resample runs with replacement *within* each task (here: each environment), so every
task keeps its number of runs.

The definitions are rliable 1.2.0's (``rliable.metrics.aggregate_iqm``, ``probability_of_improvement``,
``rliable.library.get_interval_estimates`` with ``method="percentile"``), rewritten in numpy: rliable would
bring arch, statsmodels, pandas and seaborn into a torch-free layer for two functions. Scores are arrays of
shape ``(runs, tasks)``; a 1-D array is one task.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

import numpy as np


@dataclass(frozen=True)
class Interval:
    """A point estimate and its percentile-bootstrap interval ``[low, high]`` at ``confidence``."""

    estimate: float
    low: float
    high: float
    confidence: float


def _scores(scores: Sequence[float] | Sequence[Sequence[float]] | np.ndarray, name: str) -> np.ndarray:
    x = np.asarray(scores, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[0] < 1 or x.shape[1] < 1:
        raise ValueError(f"{name} must be (runs,) or (runs, tasks) with at least one run, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name} holds non-finite values")
    return x


def iqm(scores: Sequence[float] | Sequence[Sequence[float]] | np.ndarray) -> float:
    """The interquartile mean of all scores, runs and tasks pooled: sort the N scores, drop the lowest and
    the highest ``floor(N/4)``, average the rest (``scipy.stats.trim_mean(scores, 0.25, axis=None)``).

    Example: ``[1, 2, 3, 4, 100]`` drops one score at each end (floor(5/4) = 1): (2 + 3 + 4)/3 = 3.
    """
    x = np.sort(_scores(scores, "scores").ravel())
    cut = int(0.25 * len(x))
    return float(x[cut : len(x) - cut].mean())


def probability_of_improvement(
    x: Sequence[float] | Sequence[Sequence[float]] | np.ndarray,
    y: Sequence[float] | Sequence[Sequence[float]] | np.ndarray,
) -> float:
    """P(X > Y): per task, the share of (run of X, run of Y) pairs in which X's score is higher, a tie
    counting half (the Mann–Whitney U statistic over n_x·n_y), averaged over tasks.

    Example: X = [3, 5], Y = [1, 3]: of the 4 pairs, (3, 1), (5, 1), (5, 3) are wins and (3, 3) a tie,
    so P = (3 + 0.5)/4 = 0.875.
    """
    a, b = _scores(x, "x"), _scores(y, "y")
    if a.shape[1] != b.shape[1]:
        raise ValueError(f"x has {a.shape[1]} tasks and y {b.shape[1]}")
    per_task = []
    for task in range(a.shape[1]):
        xa, yb = a[:, task][:, None], b[:, task][None, :]
        per_task.append(float(np.mean((xa > yb) + 0.5 * (xa == yb))))
    return float(np.mean(per_task))


def _resample(x: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    # Stratified: each task's column draws its own runs, with replacement, from that task's runs.
    rows = rng.integers(0, x.shape[0], size=x.shape)
    return np.take_along_axis(x, rows, axis=0)


def stratified_bootstrap(
    statistic: Callable[..., float],
    *samples: Sequence[float] | Sequence[Sequence[float]] | np.ndarray,
    confidence: float = 0.95,
    resamples: int = 10_000,
    seed: int = 0,
) -> Interval:
    """``statistic(*samples)`` with a percentile interval from the stratified bootstrap: each resample
    draws, for each sample independently and within each task, as many runs as it has, with replacement;
    the interval is the ``(1 ± confidence)/2`` percentiles of the statistic over ``resamples`` resamples.
    Seeded: the same call gives the same interval.
    """
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    if resamples < 1:
        raise ValueError(f"resamples must be >= 1, got {resamples}")
    if not samples:
        raise ValueError("stratified_bootstrap needs at least one sample")
    arrays = [_scores(s, f"sample {i}") for i, s in enumerate(samples)]
    rng = np.random.default_rng(seed)
    values = np.array([statistic(*(_resample(x, rng) for x in arrays)) for _ in range(resamples)])
    low, high = np.percentile(values, [50.0 * (1.0 - confidence), 50.0 * (1.0 + confidence)])
    return Interval(float(statistic(*arrays)), float(low), float(high), confidence)


def iqm_interval(
    scores: Sequence[float] | Sequence[Sequence[float]] | np.ndarray,
    confidence: float = 0.95,
    resamples: int = 10_000,
    seed: int = 0,
) -> Interval:
    """The IQM of ``scores`` with its stratified-bootstrap interval."""
    return stratified_bootstrap(iqm, scores, confidence=confidence, resamples=resamples, seed=seed)


def improvement_interval(
    x: Sequence[float] | Sequence[Sequence[float]] | np.ndarray,
    y: Sequence[float] | Sequence[Sequence[float]] | np.ndarray,
    confidence: float = 0.95,
    resamples: int = 10_000,
    seed: int = 0,
) -> Interval:
    """P(X > Y) with its stratified-bootstrap interval, X's and Y's runs resampled independently. An
    interval above 0.5 says X's runs beat Y's more often than not, beyond the resampling's noise."""
    return stratified_bootstrap(probability_of_improvement, x, y, confidence=confidence, resamples=resamples, seed=seed)


def format_aggregates(
    scores: dict[str, Sequence[float]], reference: str, seed: int = 0, resamples: int = 10_000
) -> str:
    """One line per agent: its IQM [95 % interval] and P(agent > ``reference``) [95 % interval], from one
    score per run (``scores``: agent → run scores, one task)."""
    lines = [f"IQM and probability of improvement over {reference} (stratified bootstrap, 95 %)"]
    for agent, values, m, p in _aggregates(scores, reference, seed, resamples):
        line = f"  {agent:14s} runs {len(values):2d}  IQM {m.estimate:8.2f} [{m.low:.2f}, {m.high:.2f}]"
        if p is not None:
            line += f"   P(> {reference}) {p.estimate:.2f} [{p.low:.2f}, {p.high:.2f}]"
        lines.append(line)
    return "\n".join(lines)


def markdown_aggregates(
    scores: dict[str, Sequence[float]],
    reference: str,
    seed: int = 0,
    resamples: int = 10_000,
    labels: Mapping[str, str] | None = None,
) -> str:
    """:func:`format_aggregates` as a Markdown table, rounded alike: one row per agent, its runs, IQM [95 %
    interval] and P(agent > ``reference``) [95 % interval] ("–" for the reference itself). ``labels`` names
    the agents in the table (default: the keys of ``scores``)."""
    name = dict(labels or {})
    ref = name.get(reference, reference)
    rows = [
        f"| agent | runs | IQM [95 % CI] | P(> {ref}) [95 % CI] |",
        "|---|---:|---:|---:|",
    ]
    for agent, values, m, p in _aggregates(scores, reference, seed, resamples):
        improvement = "–" if p is None else f"{p.estimate:.2f} [{p.low:.2f}, {p.high:.2f}]"
        rows.append(
            f"| {name.get(agent, agent)} | {len(values)} | {m.estimate:.2f} [{m.low:.2f}, {m.high:.2f}] | {improvement} |"
        )
    rows.append("")
    rows.append(f"IQM and probability of improvement over {ref}: stratified bootstrap, 95 % intervals.")
    return "\n".join(rows)


def _aggregates(
    scores: dict[str, Sequence[float]], reference: str, seed: int, resamples: int
) -> list[tuple[str, Sequence[float], Interval, Interval | None]]:
    """Per agent: its scores, IQM interval and (but for ``reference``) improvement interval over ``reference``."""
    if reference not in scores:
        raise ValueError(f"reference agent {reference!r} is not among {sorted(scores)}")
    return [
        (
            agent,
            values,
            iqm_interval(values, seed=seed, resamples=resamples),
            None
            if agent == reference
            else improvement_interval(values, scores[reference], seed=seed, resamples=resamples),
        )
        for agent, values in scores.items()
    ]
