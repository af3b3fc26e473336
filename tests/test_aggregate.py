"""IQM and probability of improvement with stratified-bootstrap intervals, by hand and against the scipy
calls rliable makes (rliable.metrics: ``trim_mean(scores, 0.25, axis=None)`` and ``mannwhitneyu(...) / (n m)``)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from minimm.analysis.aggregate import (
    format_aggregates,
    improvement_interval,
    iqm,
    iqm_interval,
    markdown_aggregates,
    probability_of_improvement,
    stratified_bootstrap,
)


def test_iqm_by_hand_and_as_rliable_computes_it():
    assert iqm([1, 2, 3, 4, 100]) == pytest.approx(3.0)  # floor(5/4) = 1 dropped at each end
    assert iqm([1, 2, 3, 4, 5, 6, 7, 100]) == pytest.approx(4.5)  # 2 dropped at each end: mean of 3..6
    assert iqm([7.0]) == 7.0
    rng = np.random.default_rng(0)
    for shape in ((5, 1), (10, 3), (7, 2)):
        x = rng.normal(size=shape)
        assert iqm(x) == pytest.approx(stats.trim_mean(x, proportiontocut=0.25, axis=None))
    with pytest.raises(ValueError, match="non-finite"):
        iqm([1.0, float("nan")])


def test_probability_of_improvement_by_hand_and_as_rliable_computes_it():
    assert probability_of_improvement([3, 5], [1, 3]) == pytest.approx(3.5 / 4)
    assert probability_of_improvement([1, 1], [1, 1]) == 0.5
    assert probability_of_improvement([0, 0], [1, 2, 3]) == 0.0
    # two tasks: the mean of the tasks' probabilities
    assert probability_of_improvement([[3, 0], [5, 0]], [[1, 1], [3, 1]]) == pytest.approx((0.875 + 0.0) / 2)
    rng = np.random.default_rng(1)
    x, y = rng.integers(0, 5, size=(6, 2)).astype(float), rng.integers(0, 5, size=(4, 2)).astype(float)
    expected = np.mean([stats.mannwhitneyu(x[:, t], y[:, t], alternative="greater").statistic / 24 for t in range(2)])
    assert probability_of_improvement(x, y) == pytest.approx(expected)
    with pytest.raises(ValueError, match="x has 2 tasks and y 1"):
        probability_of_improvement(x, [1.0, 2.0])


def test_the_bootstrap_is_stratified_seeded_and_percentile():
    # task 0 has all runs equal: any resample within it keeps its mean exactly; task 1 does not
    x = np.array([[5.0, 0.0], [5.0, 10.0], [5.0, 20.0]])
    first = stratified_bootstrap(lambda s: float(s[:, 0].mean()), x, resamples=500)
    assert (first.estimate, first.low, first.high) == (5.0, 5.0, 5.0)
    second = stratified_bootstrap(lambda s: float(s[:, 1].mean()), x, resamples=500)
    assert second.low < 10.0 < second.high and 0.0 <= second.low and second.high <= 20.0
    # the percentiles of the statistic over resamples drawn row by row within each column, seeded
    rng = np.random.default_rng(3)
    means = [x[rng.integers(0, 3, size=x.shape), np.arange(2)].mean() for _ in range(200)]
    got = stratified_bootstrap(lambda s: float(s.mean()), x, resamples=200, seed=3, confidence=0.9)
    assert (got.low, got.high) == pytest.approx(tuple(np.percentile(means, [5.0, 95.0])))
    assert iqm_interval([1, 2, 3, 4, 100]) == iqm_interval([1, 2, 3, 4, 100])
    with pytest.raises(ValueError, match="confidence"):
        iqm_interval([1, 2], confidence=95)


def test_improvement_interval_resamples_each_agent_and_says_when_one_wins():
    better, worse = [10, 11, 12, 13, 14], [0, 1, 2, 3, 4]
    p = improvement_interval(better, worse)
    assert (p.estimate, p.low, p.high) == (1.0, 1.0, 1.0)  # every resample: every run above every run
    mixed = improvement_interval([1, 5, 9], [2, 6, 8])
    assert mixed.low < 0.5 < mixed.high
    text = format_aggregates({"baseline": worse, "gated": better}, reference="baseline", resamples=200)
    assert "gated" in text and "P(> baseline) 1.00 [1.00, 1.00]" in text and "IQM     2.00" in text
    with pytest.raises(ValueError, match="reference agent 'nobody'"):
        format_aggregates({"gated": better}, reference="nobody")


@pytest.mark.parametrize(
    "shape_x, shape_y", [((10,), (10,)), ((30,), (20,)), ((7, 3), (5, 3)), ((6, 2), (6, 2)), ((200, 2), (130, 2))]
)
def test_the_vectorized_intervals_equal_the_statistic_applied_resample_by_resample(shape_x, shape_y):
    """iqm_interval and improvement_interval compute every resample at once; the bootstrap of the
    one-resample functions (iqm, probability_of_improvement), one resample after another, gives the same
    bits: same rows drawn, same values, ties included."""
    rng = np.random.default_rng(11)
    x, y = rng.normal(size=shape_x) * 100, rng.integers(0, 4, size=shape_y).astype(float)
    for seed in (0, 5):
        assert iqm_interval(x, resamples=500, seed=seed) == stratified_bootstrap(iqm, x, resamples=500, seed=seed)
        assert improvement_interval(x, y, resamples=500, seed=seed) == stratified_bootstrap(
            probability_of_improvement, x, y, resamples=500, seed=seed
        )
    with pytest.raises(ValueError, match="x has 2 tasks and y 1"):
        improvement_interval(np.ones((4, 2)), np.ones(4), resamples=10)


def test_rliables_published_examples():
    """The score matrices (runs x tasks) and values of rliable's own tests (google-research/rliable,
    tests/rliable/metrics_test.py, ``test_aggregate_metrics``), transcribed: where rliable is not installed,
    its published examples still check ours."""
    x = np.array([[1, 2], [2, 2], [1, 1], [2, 1]])
    y = np.array([[1, 1], [2, 2], [3, 3]])
    assert iqm(x) == 1.5 and iqm(y) == 2
    assert probability_of_improvement(x, y) == pytest.approx(1 / 3)


def test_markdown_aggregates_give_the_text_lines_numbers():
    better, worse = [10, 11, 12, 13, 14], [0, 1, 2, 3, 4]
    scores = {"baseline": worse, "gated": better, "meta_critic": [1, 5, 9, 2, 6]}
    md = markdown_aggregates(scores, "baseline", resamples=200)
    rows = md.split("\n")
    assert rows[:2] == ["| agent | runs | IQM [95 % CI] | P(> baseline) [95 % CI] |", "|---|---:|---:|---:|"]
    assert rows[2].startswith("| baseline | 5 | 2.00 [") and rows[2].endswith("] | – |")  # IQM of 0..4: mean of 1, 2, 3
    assert rows[3].startswith("| gated | 5 | 12.00 [") and rows[3].endswith("] | 1.00 [1.00, 1.00] |")
    assert rows[-1] == "IQM and probability of improvement over baseline: stratified bootstrap, 95 % intervals."
    # every interval the table gives is the text line's, rounded alike
    text = format_aggregates(scores, "baseline", resamples=200)
    for agent, line in zip(scores, text.split("\n")[1:]):
        m = iqm_interval(scores[agent], resamples=200)
        cell = f"{m.estimate:.2f} [{m.low:.2f}, {m.high:.2f}]"
        assert f"IQM {m.estimate:8.2f} [{m.low:.2f}, {m.high:.2f}]" in line and f"| {agent} | 5 | {cell} |" in md
        if agent != "baseline":
            p = improvement_interval(scores[agent], worse, resamples=200)
            assert f"P(> baseline) {p.estimate:.2f} [{p.low:.2f}, {p.high:.2f}]" in line
            assert f"| {p.estimate:.2f} [{p.low:.2f}, {p.high:.2f}] |" in md
    named = markdown_aggregates(scores, "baseline", resamples=200, labels={"baseline": "DDPG", "gated": "gated MC"})
    assert "P(> DDPG)" in named and "| gated MC | 5 |" in named and "| meta_critic | 5 |" in named
    with pytest.raises(ValueError, match="reference agent 'nobody'"):
        markdown_aggregates({"gated": better}, reference="nobody")


def test_against_rliable_where_it_is_installed():
    rly = pytest.importorskip("rliable")
    from rliable import metrics

    rng = np.random.default_rng(5)
    x, y = rng.normal(size=(10, 3)), rng.normal(size=(8, 3))
    assert iqm(x) == pytest.approx(metrics.aggregate_iqm(x))
    assert probability_of_improvement(x, y) == pytest.approx(metrics.probability_of_improvement(x, y))
    assert rly is not None
