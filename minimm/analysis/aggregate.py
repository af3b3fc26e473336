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


def _iqm_of_each(resampled: np.ndarray) -> np.ndarray:
    """:func:`iqm` of each resample at once: ``resampled`` is (resamples, runs, tasks)."""
    x = np.sort(resampled.reshape(len(resampled), -1), axis=1)
    cut = int(0.25 * x.shape[1])
    return x[:, cut : x.shape[1] - cut].mean(axis=1)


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


def _improvement_of_each(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """:func:`probability_of_improvement` of each resample at once: ``x`` (resamples, runs of X, tasks), ``y``
    (resamples, runs of Y, tasks). Wins and ties are counted, not averaged: sums of halves are exact, so each
    value equals the one-resample function's bit for bit."""
    if x.shape[2] != y.shape[2]:
        raise ValueError(f"x has {x.shape[2]} tasks and y {y.shape[2]}")
    xa, yb = x[:, :, None, :], y[:, None, :, :]
    wins = (xa > yb).sum(axis=(1, 2)) + 0.5 * (xa == yb).sum(axis=(1, 2))  # (resamples, tasks)
    return (wins / (x.shape[1] * y.shape[1])).mean(axis=1)


def _draw_rows(arrays: list[np.ndarray], seed: int, resamples: int) -> list[np.ndarray]:
    """The rows each resample takes, one (resamples, runs, tasks) array per sample: resample after
    resample, sample after sample, each task's column drawing its own runs with replacement from that
    task's runs. A generator's integers come out the same whether drawn in one call or many, so samples
    of one shape are drawn in a single call."""
    rng = np.random.default_rng(seed)
    shapes = {x.shape for x in arrays}
    if len(shapes) == 1:
        [(runs, tasks)] = shapes
        rows = rng.integers(0, runs, size=(resamples, len(arrays), runs, tasks))
        return [rows[:, k] for k in range(len(arrays))]
    draws = [[rng.integers(0, x.shape[0], size=x.shape) for x in arrays] for _ in range(resamples)]
    return [np.stack(column) for column in zip(*draws)]


def stratified_bootstrap(
    statistic: Callable[..., float] | Callable[..., np.ndarray],
    *samples: Sequence[float] | Sequence[Sequence[float]] | np.ndarray,
    confidence: float = 0.95,
    resamples: int = 10_000,
    seed: int = 0,
    vectorized: bool = False,
) -> Interval:
    """``statistic(*samples)`` with a percentile interval from the stratified bootstrap: each resample
    draws, for each sample independently and within each task, as many runs as it has, with replacement;
    the interval is the ``(1 ± confidence)/2`` percentiles of the statistic over ``resamples`` resamples.
    Seeded: the same call gives the same interval.

    ``vectorized``: ``statistic`` takes every resample at once, each sample stacked to an array of shape
    (resamples, runs, tasks), and returns one value per resample. The draws are the same either way (one
    resample after another, sample after sample), so both give the same interval for the same statistic.
    """
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    if resamples < 1:
        raise ValueError(f"resamples must be >= 1, got {resamples}")
    if not samples:
        raise ValueError("stratified_bootstrap needs at least one sample")
    arrays = [_scores(s, f"sample {i}") for i, s in enumerate(samples)]
    resampled = [
        np.take_along_axis(x[None], rows, axis=1) for x, rows in zip(arrays, _draw_rows(arrays, seed, resamples))
    ]
    if vectorized:
        values = np.asarray(statistic(*resampled), dtype=float)
        estimate = float(np.asarray(statistic(*(x[None] for x in arrays)))[0])
    else:
        values = np.array([statistic(*(r[i] for r in resampled)) for i in range(resamples)])
        estimate = float(statistic(*arrays))
    low, high = np.percentile(values, [50.0 * (1.0 - confidence), 50.0 * (1.0 + confidence)])
    return Interval(estimate, float(low), float(high), confidence)


def iqm_interval(
    scores: Sequence[float] | Sequence[Sequence[float]] | np.ndarray,
    confidence: float = 0.95,
    resamples: int = 10_000,
    seed: int = 0,
) -> Interval:
    """The IQM of ``scores`` with its stratified-bootstrap interval."""
    return stratified_bootstrap(
        _iqm_of_each, scores, confidence=confidence, resamples=resamples, seed=seed, vectorized=True
    )


def improvement_interval(
    x: Sequence[float] | Sequence[Sequence[float]] | np.ndarray,
    y: Sequence[float] | Sequence[Sequence[float]] | np.ndarray,
    confidence: float = 0.95,
    resamples: int = 10_000,
    seed: int = 0,
) -> Interval:
    """P(X > Y) with its stratified-bootstrap interval, X's and Y's runs resampled independently. An
    interval above 0.5 says X's runs beat Y's more often than not, beyond the resampling's noise."""
    return stratified_bootstrap(
        _improvement_of_each, x, y, confidence=confidence, resamples=resamples, seed=seed, vectorized=True
    )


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
