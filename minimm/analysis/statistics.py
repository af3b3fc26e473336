"""Small-sample statistics for comparing agents: Welch's t-test, a permutation test, a bootstrap
confidence interval and Holm's correction.

The paper reports Table II as mean ± std over 10 (Mountain Car) or 5 (Lunar Lander, Half Cheetah) runs
and tests nothing. With so few runs every conclusion needs a test that says how likely the observed
difference is under chance alone; :mod:`minimm.analysis.scores` uses these four tools for that. Each is a few
lines of numpy (and scipy for the t distribution), so a chapter can rebuild it by hand and compare.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Literal, Sequence

import numpy as np

Alternative = Literal["greater", "less", "two-sided"]
_ALTERNATIVES = ("greater", "less", "two-sided")


@dataclass(frozen=True)
class TTestResult:
    """Welch's t-test: the t statistic, the Welch–Satterthwaite degrees of freedom and the p-value."""

    statistic: float
    df: float
    p_value: float


@dataclass(frozen=True)
class PermutationResult:
    """Permutation test on the difference of means.

    ``statistic`` is ``mean(a) - mean(b)``; ``exact`` says whether every arrangement was enumerated
    (``arrangements`` of them) or ``arrangements`` random ones were drawn.
    """

    statistic: float
    p_value: float
    exact: bool
    arrangements: int


def _sample(values: Sequence[float] | np.ndarray, name: str, minimum: int = 1) -> np.ndarray:
    x = np.asarray(values, dtype=float).ravel()
    if len(x) < minimum:
        raise ValueError(f"{name} needs at least {minimum} values, got {len(x)}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name} holds non-finite values")
    return x


def _check_alternative(alternative: str) -> None:
    if alternative not in _ALTERNATIVES:
        raise ValueError(f"alternative must be one of {_ALTERNATIVES}, got {alternative!r}")


def welch_t_test(
    a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray, alternative: Alternative = "greater"
) -> TTestResult:
    """Welch's unequal-variance t-test of ``mean(a)`` against ``mean(b)``.

    ``t = (ā − b̄) / sqrt(s_a²/n_a + s_b²/n_b)`` with sample variances (ddof = 1), and the
    Welch–Satterthwaite degrees of freedom ``ν = (s_a²/n_a + s_b²/n_b)² / ((s_a²/n_a)²/(n_a−1) + (s_b²/n_b)²/(n_b−1))``.
    The same numbers as ``scipy.stats.ttest_ind(a, b, equal_var=False, alternative=...)``.

    Parameters
    ----------
    a, b
        The two samples (here: one value per run), at least 2 each.
    alternative
        ``"greater"``: the hypothesis is mean(a) > mean(b); ``"less"``: mean(a) < mean(b);
        ``"two-sided"``: they differ.

    Returns
    -------
    TTestResult
        If both samples are constant the t statistic is ±inf (p = 0 or 1) when the means differ and
        undefined (nan, p = nan) when they are equal; scipy gives nan in both cases.

    Notes
    -----
    Welch's test assumes roughly normal means; with 5 runs a few outliers (a run stuck in a bad policy)
    can break that, which is why :func:`permutation_test` is reported beside it.
    """
    _check_alternative(alternative)
    x, y = _sample(a, "a", 2), _sample(b, "b", 2)
    va, vb = x.var(ddof=1) / len(x), y.var(ddof=1) / len(y)
    diff = float(x.mean() - y.mean())
    se2 = va + vb
    if se2 == 0.0:
        if diff == 0.0:
            return TTestResult(float("nan"), float("nan"), float("nan"))
        t = math.copysign(math.inf, diff)
        p = {"greater": float(diff < 0), "less": float(diff > 0), "two-sided": 0.0}[alternative]
        return TTestResult(t, float("nan"), p)
    from scipy.stats import t as t_dist  # scipy comes with scikit-learn, a dependency of minimm

    t = diff / math.sqrt(se2)
    df = se2**2 / (va**2 / (len(x) - 1) + vb**2 / (len(y) - 1))
    if alternative == "greater":
        p = float(t_dist.sf(t, df))
    elif alternative == "less":
        p = float(t_dist.cdf(t, df))
    else:
        p = float(min(1.0, 2.0 * t_dist.sf(abs(t), df)))
    return TTestResult(float(t), float(df), p)


def permutation_test(
    a: Sequence[float] | np.ndarray,
    b: Sequence[float] | np.ndarray,
    alternative: Alternative = "greater",
    max_exact: int = 20_000,
    resamples: int = 20_000,
    seed: int = 0,
) -> PermutationResult:
    """Permutation test on the difference of means ``mean(a) − mean(b)``.

    Under the null hypothesis that both samples come from one distribution, every split of the pooled
    values into groups of sizes ``len(a)`` and ``len(b)`` is equally likely. The p-value is the share
    of splits whose difference is at least as extreme as the observed one. It assumes nothing about the
    shape of the distribution, which matters for run scores where a few runs may be stuck.

    Parameters
    ----------
    a, b
        The two samples, at least 1 value each.
    alternative
        ``"greater"``: the hypothesis is mean(a) > mean(b) (extreme = large differences); ``"less"``:
        mean(a) < mean(b); ``"two-sided"``: extreme = large absolute differences.
    max_exact
        Enumerate all ``C(n_a + n_b, n_a)`` splits when there are at most this many (5 vs 5 runs: 252);
        otherwise draw ``resamples`` random splits (10 vs 10 runs: 184,756 splits).
    resamples, seed
        Random splits for the Monte Carlo version and the seed of their generator.

    Returns
    -------
    PermutationResult
        Exact: ``p = #{splits as extreme as observed} / #splits`` (the observed split is among them).
        Monte Carlo: ``p = (1 + #{as extreme}) / (1 + resamples)``, which never reports p = 0 for a
        finite sample (Phipson & Smyth 2010).

    Examples
    --------
    ``[3, 4]`` against ``[1, 2]``: of the 6 splits of {1, 2, 3, 4} into pairs only the observed one
    has a difference of means ≥ 2, so p = 1/6.
    """
    _check_alternative(alternative)
    x, y = _sample(a, "a"), _sample(b, "b")
    pooled = np.concatenate([x, y])
    n, k = len(pooled), len(x)
    observed = float(x.mean() - y.mean())
    total = pooled.sum()

    def differences(in_a: np.ndarray) -> np.ndarray:
        # in_a: (arrangements, k) indices of the pooled values that form group a
        sum_a = pooled[in_a].sum(axis=1)
        return sum_a / k - (total - sum_a) / (n - k)

    arrangements = math.comb(n, k)
    exact = arrangements <= max_exact
    if exact:
        index = np.array(list(itertools.combinations(range(n), k)), dtype=np.intp).reshape(arrangements, k)
        diffs = differences(index)
    else:
        if resamples < 1:
            raise ValueError(f"resamples must be >= 1, got {resamples}")
        rng = np.random.default_rng(seed)
        index = np.argsort(rng.random((resamples, n)), axis=1)[:, :k]
        diffs = differences(index)
    # The observed split reappears with rounding noise in its sum: compare with a small tolerance so
    # that ties (including the observed split itself) count as "as extreme".
    tol = 1e-9 * max(1.0, float(np.abs(pooled).max()))
    if alternative == "greater":
        hits = int(np.count_nonzero(diffs >= observed - tol))
    elif alternative == "less":
        hits = int(np.count_nonzero(diffs <= observed + tol))
    else:
        hits = int(np.count_nonzero(np.abs(diffs) >= abs(observed) - tol))
    if exact:
        return PermutationResult(observed, hits / arrangements, True, arrangements)
    return PermutationResult(observed, (1 + hits) / (1 + resamples), False, resamples)


def bootstrap_ci(
    scores: Sequence[float] | np.ndarray, confidence: float = 0.95, resamples: int = 10_000, seed: int = 0
) -> tuple[float, float]:
    """Percentile bootstrap confidence interval of the mean of ``scores``.

    Draw ``resamples`` samples of ``len(scores)`` values with replacement, take each one's mean, and
    return the ``(1 − confidence)/2`` and ``(1 + confidence)/2`` percentiles of those means (numpy's
    default linear interpolation). Seeded: the same call gives the same interval.

    Parameters
    ----------
    scores
        One value per run (Table II: each run's mean test return).
    confidence
        Coverage aimed at, in (0, 1).
    resamples, seed
        Bootstrap samples and the seed of their generator.

    Returns
    -------
    (low, high)
        ``(nan, nan)`` for fewer than 2 scores: one run says nothing about the spread.

    Notes
    -----
    With 5 runs the percentile interval is too narrow: the bootstrap spread of the mean is the sample
    std × sqrt((n − 1)/n) / sqrt(n), and the percentiles of a normal replace Student's t with 4 degrees
    of freedom, so the true coverage is nearer 85 % than 95 %. Read the intervals of Table II as a rough
    guide and the tests in :func:`minimm.analysis.claims.claims` as the evidence.
    """
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    if resamples < 1:
        raise ValueError(f"resamples must be >= 1, got {resamples}")
    x = _sample(scores, "scores")
    if len(x) < 2:
        return float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, len(x), size=(resamples, len(x)))].mean(axis=1)
    low, high = np.percentile(means, [50.0 * (1.0 - confidence), 50.0 * (1.0 + confidence)])
    return float(low), float(high)


def holm(p_values: Sequence[float] | np.ndarray) -> np.ndarray:
    """Holm–Bonferroni adjusted p-values, in the order given.

    Sort the m p-values ascending, multiply the i-th smallest (i = 1..m) by m − i + 1, carry the running
    maximum so adjusted values keep their order, and cap at 1. Rejecting every hypothesis whose adjusted
    p-value is below α keeps the chance of any false rejection among the m below α, whatever their
    dependence (Holm 1979).

    Examples
    --------
    ``holm([0.01, 0.04, 0.03])`` → ``[0.03, 0.06, 0.06]``: 0.01·3, then max(0.03·2, 0.03) for the 0.03,
    then max(0.04·1, 0.06) for the 0.04.
    """
    p = np.asarray(p_values, dtype=float).ravel()
    if p.size == 0:
        return p.copy()
    if np.any(np.isnan(p)) or np.any((p < 0) | (p > 1)):
        raise ValueError(f"p-values must lie in [0, 1], got {p.tolist()}")
    m = len(p)
    order = np.argsort(p, kind="stable")
    scaled = p[order] * (m - np.arange(m))
    adjusted = np.minimum(1.0, np.maximum.accumulate(scaled))
    out = np.empty(m)
    out[order] = adjusted
    return out


def welch_against_summary(scores: Sequence[float] | np.ndarray, mean: float, std: float, n: int) -> float:
    """Two-sided Welch p of ``scores``' mean against another sample known only by its summary: ``n`` runs
    with this ``mean`` and standard deviation ``std`` (ddof = 1), as a paper reports them. A paper's mean is
    itself a mean of noisy runs, not a known constant, so a one-sample test against it would be too sure.
    The same number as ``scipy.stats.ttest_ind_from_stats(..., equal_var=False)``.
    """
    from scipy.stats import ttest_ind_from_stats

    x = _sample(scores, "scores", minimum=2)
    if n < 2 or not std >= 0:
        raise ValueError(f"the summary needs n >= 2 and std >= 0, got n = {n}, std = {std}")
    return float(ttest_ind_from_stats(x.mean(), x.std(ddof=1), len(x), mean, std, n, equal_var=False).pvalue)


def detectable_difference(
    a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray, alpha: float = 0.05, power: float = 0.8
) -> float:
    """The smallest difference of means a one-sided test at level ``alpha`` detects with probability
    ``power``, for samples as spread as ``a`` and ``b``: ``(z_{1-α} + z_{power}) · sqrt(s_a²/n_a + s_b²/n_b)``.

    A normal approximation, so optimistic at five runs (the t distribution has heavier tails). It says
    what a "not supported" verdict can mean: differences below it would often go unseen.
    """
    from scipy.stats import norm

    x, y = _sample(a, "a", minimum=2), _sample(b, "b", minimum=2)
    if not (0.0 < alpha < 1.0 and 0.0 < power < 1.0):
        raise ValueError(f"alpha and power must lie in (0, 1), got {alpha} and {power}")
    se = math.sqrt(x.var(ddof=1) / len(x) + y.var(ddof=1) / len(y))
    return float((norm.ppf(1.0 - alpha) + norm.ppf(power)) * se)


def welch_interval(
    a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray, confidence: float = 0.95
) -> tuple[float, float]:
    """Two-sided Welch confidence interval of ``mean(a) − mean(b)``: the difference ± the t quantile at the
    Welch–Satterthwaite degrees of freedom times the standard error (the interval scipy's
    ``ttest_ind(a, b, equal_var=False).confidence_interval(confidence)`` gives). Two constant samples give
    the point (difference, difference).
    """
    from scipy.stats import t as t_dist

    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    x, y = _sample(a, "a", 2), _sample(b, "b", 2)
    va, vb = x.var(ddof=1) / len(x), y.var(ddof=1) / len(y)
    diff = float(x.mean() - y.mean())
    se2 = va + vb
    if se2 == 0.0:
        return diff, diff
    df = se2**2 / (va**2 / (len(x) - 1) + vb**2 / (len(y) - 1))
    half = float(t_dist.ppf(0.5 + confidence / 2, df)) * math.sqrt(se2)
    return diff - half, diff + half


@dataclass(frozen=True)
class MarginResult:
    """A difference of two of our agents' means beside the same difference in a paper's summaries."""

    ours: float  # mean of a minus mean of b
    paper: float  # the paper's mean of a minus its mean of b
    z: float  # (ours - paper) / its standard error
    p_value: float  # two-sided, normal approximation


def margin_against_summaries(
    a: Sequence[float] | np.ndarray,
    b: Sequence[float] | np.ndarray,
    paper_a: tuple[float, float],
    paper_b: tuple[float, float],
    n: int,
) -> MarginResult:
    """Whether the margin between two agents, ``mean(a) − mean(b)``, is the paper's margin between them,
    ``paper_a[0] − paper_b[0]`` (each paper summary a ``(mean, std)`` over ``n`` runs). The four means are
    independent, so the standard error of the two margins' difference is
    ``sqrt(s_a²/n_a + s_b²/n_b + σ_a²/n + σ_b²/n)``; the p-value is two-sided, by the normal approximation
    (a t with Welch's degrees of freedom would be a little wider at ten runs). A margin can fit a paper whose
    levels do not: it asks which of two versions of an agent the paper's orderings resemble.
    """
    from scipy.stats import norm

    x, y = _sample(a, "a", minimum=2), _sample(b, "b", minimum=2)
    if n < 2 or not (paper_a[1] >= 0 and paper_b[1] >= 0):
        raise ValueError(f"the summaries need n >= 2 and std >= 0, got n = {n}, stds {paper_a[1]}, {paper_b[1]}")
    ours, paper = float(x.mean() - y.mean()), float(paper_a[0] - paper_b[0])
    se = math.sqrt(x.var(ddof=1) / len(x) + y.var(ddof=1) / len(y) + (paper_a[1] ** 2 + paper_b[1] ** 2) / n)
    z = (ours - paper) / se
    return MarginResult(ours, paper, float(z), float(2 * norm.sf(abs(z))))
