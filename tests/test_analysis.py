"""Table II, Fig. 3 and the claims' tests, on synthetic run records with hand-computed answers."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy import stats

from minimm.analysis.claims import Claim, claims, format_claims, verdict_in_words
from minimm.analysis.scores import (
    common_episodes,
    common_steps,
    curves,
    episodes_within,
    equal_budget,
    format_curve_points,
    format_table,
    instability,
    markdown_curve_points,
    markdown_table,
    run_score,
    smooth,
    table,
)
from minimm.analysis.statistics import (
    bootstrap_ci,
    detectable_difference,
    holm,
    permutation_test,
    welch_against_summary,
    welch_t_test,
)
from minimm.cli import main
from minimm.presets import preset
from minimm.run.records import RECORD_FIELDS, RunRecords
from minimm.run.store import RunStore


def make_run(
    env: str, agent: str, seed: int, test_returns, train_lengths=None, target: int | None = None
) -> RunRecords:
    """A run whose every record field is filled; only test_return (and, for a steps budget, train_length)
    matters to the analysis."""
    n = len(test_returns)
    records = {
        "test_return": [float(x) for x in test_returns],
        "test_length": [999.0] * n,
        "train_return": [float(x) - 1.0 for x in test_returns],
        "train_length": [999.0] * n if train_lengths is None else [float(x) for x in train_lengths],
        "intrinsic_return": [0.0 if agent == "baseline" else 0.5] * n,
        "updates": [999.0 * (i + 1) for i in range(n)],
        "wall_time": [0.1 * (i + 1) for i in range(n)],
    }
    assert set(records) == set(RECORD_FIELDS)
    return RunRecords(config=preset(env, agent, seed=seed, episodes=target or max(n, 1)), records=records)


def population(env: str, scores: dict[str, list[float]], episodes: int = 4) -> list[RunRecords]:
    """Runs whose constant test return is the given score: run_score = that score."""
    return [
        make_run(env, agent, seed, [s] * episodes) for agent, values in scores.items() for seed, s in enumerate(values)
    ]


# --- Table II ---------------------------------------------------------------------------------------


def test_smooth_is_the_papers_exponential_decay_from_zero():
    np.testing.assert_allclose(smooth([100, 100]), [1.0, 1.99])
    np.testing.assert_allclose(smooth([100, 0, 50]), [1.0, 0.99, 0.99 * 0.99 + 0.5])
    np.testing.assert_allclose(smooth([10, 10], alpha=0.5), [5.0, 7.5])
    assert smooth([]).shape == (0,)


def test_run_score_and_table_by_hand():
    runs = [
        make_run("mountaincar", "gated", 0, [1, 2, 3]),
        make_run("mountaincar", "gated", 1, [4, 5, 6, 7]),
        make_run("mountaincar", "baseline", 0, [10, 20]),
        make_run("mountaincar", "baseline", 1, []),
    ]
    assert run_score(runs[0]) == 2.0 and run_score(runs[1]) == 5.5 and run_score(runs[1], episodes=3) == 5.0
    with pytest.raises(ValueError, match="no episodes"):
        run_score(runs[3])
    assert common_episodes(runs) == {"mountaincar": 2}  # the empty run is ignored
    t = table(runs)  # every run scored on its environment's common 2 episodes
    gated = t[("mountaincar", "gated")]
    assert gated["runs"] == 2 and gated["episodes"] == 2
    assert gated["mean"] == pytest.approx(3.0)  # (1.5 + 4.5) / 2
    assert gated["std"] == pytest.approx(math.sqrt((1.5**2 + 1.5**2) / 1))  # ddof = 1
    assert gated["ci_low"] <= gated["mean"] <= gated["ci_high"]
    baseline = t[("mountaincar", "baseline")]
    assert baseline["runs"] == 1 and baseline["mean"] == 15.0 and math.isnan(baseline["std"])
    assert math.isnan(baseline["ci_low"])
    text = format_table(runs)
    assert "82.9 ± 6.2" in text and "56.4 ± 16.6" in text and "3.0 ± 2.1" in text
    # Once every run has all its episodes, they are all used; other environments keep their own N.
    done = runs[:1] + [make_run("mountaincar", "gated", 1, [4, 5, 6]), make_run("lunarlander", "gated", 0, [7])]
    assert common_episodes(done) == {"mountaincar": 3, "lunarlander": 1}
    assert table(done)[("mountaincar", "gated")]["mean"] == pytest.approx(3.5)  # (2 + 5) / 2
    assert f"[{gated['ci_low']:.1f}, {gated['ci_high']:.1f}]" in text


def test_equal_steps_budget_by_hand():
    # Run a crashes fast (100-step episodes), run b hovers (1,000 steps): after about the same experience
    # a has ten times the episodes. The steps budget compares them at the fewest training steps, 2,100.
    a = make_run(
        "lunarlander", "gated", 0, [-100] * 10 + [50] * 11 + [200] * 4, train_lengths=[100] * 25
    )  # 2,500 steps
    b = make_run("lunarlander", "baseline", 0, [-20, -10, 40], train_lengths=[1000, 1000, 100])  # 2,100 steps
    c = make_run("lunarlander", "baseline", 1, [0] * 3, train_lengths=[900, 900, 900])  # 2,700 steps
    runs = [a, b, c]
    assert common_steps(runs) == {"lunarlander": 2100}
    assert common_episodes(runs) == {"lunarlander": 3}
    assert episodes_within(a, 2100) == 21 and episodes_within(a, 2099) == 20 and episodes_within(c, 2100) == 2
    assert episodes_within(b, 2100) == 3 and episodes_within(b, 999) == 0
    used = equal_budget(runs, "steps")
    assert [used(r) for r in runs] == [21, 3, 2]
    assert [equal_budget(runs)(r) for r in runs] == [3, 3, 3]
    t = table(runs, budget="steps")
    assert t[("lunarlander", "gated")]["mean"] == pytest.approx((10 * -100 + 11 * 50) / 21)
    base = t[("lunarlander", "baseline")]
    assert base["mean"] == pytest.approx((10 / 3 + 0) / 2) and base["episodes"] == 2 and base["episodes_max"] == 3
    assert base["steps"] == 2100 and math.isnan(table(runs)[("lunarlander", "baseline")]["steps"])
    assert t[("lunarlander", "gated")]["episodes"] == t[("lunarlander", "gated")]["episodes_max"] == 21
    # the episodes budget keeps the paper's unit: a's first 3 episodes only
    assert table(runs)[("lunarlander", "gated")]["mean"] == -100
    text = format_table(runs, budget="steps")
    assert "lunarlander: S = 2,100" in text and "(N = 21)" in text and " 2-3 " in text
    # A finished run stops taking steps: it does not hold the unfinished ones back, and gives all its episodes.
    crasher = make_run(
        "lunarlander", "gated", 1, [-100] * 5 + [-50] * 10, train_lengths=[100] * 15
    )  # 1,500 steps, done
    b4, c4 = (
        make_run(
            "lunarlander", "baseline", r.config.seed, r.records["test_return"], r.records["train_length"], target=4000
        )
        for r in (b, c)
    )
    assert not b4.complete and crasher.complete
    mixed = [crasher, b4, c4]
    assert common_steps(mixed) == {"lunarlander": 2100}
    assert [equal_budget(mixed, "steps")(r) for r in mixed] == [15, 3, 2]
    assert table(mixed, budget="steps")[("lunarlander", "gated")]["mean"] == pytest.approx(-1000 / 15)
    assert common_steps([crasher]) == {"lunarlander": 1500}  # all finished: the fewest of all
    with pytest.raises(ValueError, match="unknown budget 'hours'"):
        equal_budget(runs, "hours")
    # A run none of whose episodes ended within the common steps cannot be scored: say which.
    short = make_run("lunarlander", "gated", 1, [5], train_lengths=[50])
    with pytest.raises(ValueError, match="lunarlander baseline seed 0 has no episode"):
        equal_budget([short, b], "steps")(b)


def test_claims_on_an_equal_steps_budget():
    # gated runs crash early then land; the baseline hovers. On the common 2 episodes the gated agent
    # looks worst; at equal experience (the steps budget) it is ahead.
    runs = [
        make_run("lunarlander", "gated", s, [-300, -300] + [150 + s] * 18, train_lengths=[100] * 20) for s in range(3)
    ] + [make_run("lunarlander", "baseline", s, [-50 - s, -60], train_lengths=[1000, 1000]) for s in range(3)]
    by_episodes = _claim(claims(runs), "gated best on Lunar Lander")
    assert by_episodes.episodes == 2 and by_episodes.steps is None and by_episodes.comparisons[0].difference < 0
    # 3 runs against 3: 20 splits, so the exact permutation p is at least 1/20 = alpha; nothing rejects
    assert by_episodes.comparisons[0].p_reverse == pytest.approx(1 / 20) and by_episodes.verdict == "inconclusive"
    by_steps = _claim(claims(runs, budget="steps"), "gated best on Lunar Lander")
    assert by_steps.steps == 2000 and by_steps.episodes == 2  # the baseline's runs have 2 episodes each
    k = by_steps.comparisons[0]
    assert k.mean_subject == pytest.approx(np.mean([(-600 + 18 * (150 + s)) / 20 for s in range(3)]))
    assert k.difference > 0 and by_steps.verdict != "opposite (significant)"
    assert "first 2,000 training steps" in by_steps.test
    assert "within the first 2,000 training steps, at least 2 per run" in format_claims([by_steps])
    assert "within the first 2,000 training steps" in verdict_in_words(by_steps, 4000)


# --- statistics ---------------------------------------------------------------------------------------


def test_bootstrap_ci_contains_the_mean_is_seeded_and_is_the_percentiles_of_resampled_means():
    scores = np.array([56.0, 70.0, 61.0, 90.0, 48.0])
    low, high = bootstrap_ci(scores)
    assert low < scores.mean() < high
    assert bootstrap_ci(scores) == (low, high)
    assert bootstrap_ci(scores, seed=1) != (low, high)
    rng = np.random.default_rng(7)
    means = scores[rng.integers(0, 5, size=(2000, 5))].mean(axis=1)
    expected = tuple(np.percentile(means, [5.0, 95.0]))
    assert bootstrap_ci(scores, confidence=0.9, resamples=2000, seed=7) == pytest.approx(expected)
    assert bootstrap_ci([3.0, 3.0]) == (3.0, 3.0)
    assert all(math.isnan(x) for x in bootstrap_ci([3.0]))
    with pytest.raises(ValueError, match="confidence"):
        bootstrap_ci(scores, confidence=95)


@pytest.mark.parametrize("alternative", ["greater", "less", "two-sided"])
def test_welch_t_test_equals_scipy(alternative):
    examples = [
        ([82.0, 85.0, 79.0, 90.0, 84.0], [56.0, 70.0, 61.0, 40.0, 48.0]),
        ([1.0, 2.0, 3.0], [1.5, 2.5, 2.0, 9.0, 0.5, 3.0]),
        ([0.1, 0.2], [0.3, 0.1, 0.2]),
    ]
    for a, b in examples:
        ours = welch_t_test(a, b, alternative=alternative)
        theirs = stats.ttest_ind(a, b, equal_var=False, alternative=alternative)
        assert ours.statistic == pytest.approx(theirs.statistic, rel=1e-12)
        assert ours.p_value == pytest.approx(theirs.pvalue, rel=1e-9)
        assert ours.df == pytest.approx(theirs.df, rel=1e-12)


def test_welch_t_test_degenerate_cases():
    assert welch_t_test([2.0, 2.0], [1.0, 1.0]).p_value == 0.0
    assert welch_t_test([1.0, 1.0], [2.0, 2.0]).p_value == 1.0
    assert math.isnan(welch_t_test([1.0, 1.0], [1.0, 1.0]).p_value)
    with pytest.raises(ValueError, match="at least 2"):
        welch_t_test([1.0], [1.0, 2.0])


def test_exact_permutation_test_by_enumeration():
    # The 6 splits of {1, 2, 3, 4} into pairs: only {3, 4} vs {1, 2} has a difference of means >= 2.
    r = permutation_test([3, 4], [1, 2], alternative="greater")
    assert r.exact and r.arrangements == 6 and r.statistic == 2.0 and r.p_value == pytest.approx(1 / 6)
    assert permutation_test([1, 2], [3, 4], alternative="less").p_value == pytest.approx(1 / 6)
    assert permutation_test([1, 2], [3, 4], alternative="greater").p_value == pytest.approx(1.0)
    assert permutation_test([1, 2], [3, 4], alternative="two-sided").p_value == pytest.approx(2 / 6)
    # ties count as extreme: equal samples give p = 1
    assert permutation_test([5, 5], [5, 5]).p_value == 1.0


def test_monte_carlo_permutation_test_is_seeded_and_near_the_exact_one():
    a, b = [5.1, 6.3, 4.8, 7.0, 6.1], [4.9, 5.0, 4.2, 6.2, 3.9]
    exact = permutation_test(a, b)
    assert exact.exact and exact.arrangements == 252
    # brute force over all 252 splits
    pooled = np.array(a + b)
    diffs = [pooled[list(s)].mean() - np.delete(pooled, list(s)).mean() for s in itertools.combinations(range(10), 5)]
    assert exact.p_value == pytest.approx(np.mean(np.array(diffs) >= exact.statistic - 1e-12))
    mc = permutation_test(a, b, max_exact=100, resamples=20_000, seed=3)
    assert not mc.exact and mc.arrangements == 20_000
    assert mc.p_value == permutation_test(a, b, max_exact=100, resamples=20_000, seed=3).p_value
    assert mc.p_value == pytest.approx(exact.p_value, abs=0.01)


def test_holm_by_hand():
    # sorted 0.01, 0.03, 0.04 → 0.03, 0.06, max(0.04, 0.06)
    np.testing.assert_allclose(holm([0.01, 0.04, 0.03]), [0.03, 0.06, 0.06])
    np.testing.assert_allclose(holm([0.5, 0.01]), [0.5, 0.02])
    np.testing.assert_allclose(holm([0.6, 0.7]), [1.0, 1.0])  # 0.6·2 capped at 1
    assert holm([]).shape == (0,)
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        holm([0.5, 1.5])


# --- Fig. 3 -------------------------------------------------------------------------------------------


def test_curves_smooth_each_run_then_average_over_the_common_prefix():
    runs = [
        make_run("mountaincar", "gated", 0, [100, 100, 100]),
        make_run("mountaincar", "gated", 1, [0, 0]),
        make_run("mountaincar", "baseline", 0, [50, 50]),
    ]
    c = curves(runs)
    episodes, mean, low, high = c[("mountaincar", "gated")]
    np.testing.assert_array_equal(episodes, [1, 2])
    np.testing.assert_allclose(mean, [0.5, 0.995])
    std = np.array([1.0, 1.99]) / math.sqrt(2)  # std (ddof = 1) of {x, 0} is x / sqrt(2)
    np.testing.assert_allclose(low, mean - std)
    np.testing.assert_allclose(high, mean + std)
    _, mean_b, low_b, high_b = c[("mountaincar", "baseline")]
    np.testing.assert_allclose(mean_b, [0.5, 0.995])
    np.testing.assert_array_equal(low_b, mean_b)  # one run: no band
    np.testing.assert_array_equal(high_b, mean_b)


# --- the claims -----------------------------------------------------------------------------------------


def test_instability_is_the_std_over_the_last_half():
    assert instability([1000, -1000, 0, 10, 0, 10]) == pytest.approx(np.std([10, 0, 10], ddof=1))
    assert instability([0, 0, 0, 10, 0, 10, 0, 10]) == pytest.approx(np.std([0, 10, 0, 10], ddof=1))
    assert instability([5, 5, 5, 5]) == 0.0
    ramp = [0, 0, 1, 2, 3, 4]
    assert instability(ramp) > 0 and instability(ramp, detrend=True) == pytest.approx(0.0, abs=1e-9)
    assert instability(list(range(10)), fraction=0.2) == pytest.approx(np.std([8, 9], ddof=1))
    with pytest.raises(ValueError, match="at least 2 episodes"):
        instability([1.0, 2.0])


def _claim(found: list[Claim], name: str) -> Claim:
    (c,) = [c for c in found if c.name == name]
    return c


def test_claim_gated_best_supported_opposite_and_inconclusive():
    others = {
        "baseline": [50, 55, 60, 52, 58],
        "forward_model": [62, 66, 60, 64, 65],
        "meta_critic": [70, 65, 68, 72, 66],
    }
    best = claims(population("mountaincar", {**others, "gated": [90, 95, 88, 92, 94]}))
    assert [c.name for c in best] == ["gated best on Mountain Car"]  # nothing else is present
    c = best[0]
    # 5 vs 5, every gated run above every other: exact permutation p = 1/252 per comparison, above each
    # Welch p; the intersection-union p is the largest raw p, 1/252; Holm × 3 (then monotone) → 3/252
    assert c.verdict == "supported" and c.p_value == pytest.approx(1 / 252)
    assert all(k.welch.p_value < 1 / 252 and k.p_value == pytest.approx(1 / 252) for k in c.comparisons)
    assert all(k.p_holm == pytest.approx(3 / 252) for k in c.comparisons)
    assert len(c.comparisons) == 3 and all(k.permutation.exact for k in c.comparisons)
    assert all(k.verdict == "supported" and k.verdict_holm == "supported" for k in c.comparisons)
    assert c.statistic > 0 and "Welch" in c.test and "intersection-union" in c.test
    # the difference's interval is Welch's, as scipy computes it
    k = c.comparisons[2]
    ci = stats.ttest_ind([90, 95, 88, 92, 94], others["meta_critic"], equal_var=False).confidence_interval(0.95)
    assert (k.ci_low, k.ci_high) == pytest.approx((ci.low, ci.high)) and k.difference == pytest.approx(91.8 - 68.2)
    assert k.detectable == pytest.approx(detectable_difference([90, 95, 88, 92, 94], others["meta_critic"]))

    worse = _claim(
        claims(population("mountaincar", {**others, "gated": [40, 42, 45, 38, 41]})), "gated best on Mountain Car"
    )
    assert worse.verdict == "opposite (significant)" and "against baseline: baseline scored higher" in worse.detail
    assert all(k.p_reverse == pytest.approx(1 / 252) for k in worse.comparisons)
    assert all(k.p_reverse_holm == pytest.approx(3 / 252) for k in worse.comparisons)
    assert "Holm-adjusted reverse p = 0.012" in worse.detail

    # a hair below meta_critic: the wrong sign, and the reverse could be chance as well
    hair = _claim(
        claims(population("mountaincar", {**others, "gated": [69.5, 64.5, 67.5, 71.5, 65.5]})),
        "gated best on Mountain Car",
    )
    assert hair.verdict == "inconclusive" and hair.detail.startswith("against meta_critic: difference -0.5")
    assert hair.comparisons[2].verdict == "inconclusive" and hair.comparisons[2].p_reverse > 0.05

    # gated a hair above meta_critic: inconclusive, and the detail names the weak comparison
    tie = _claim(
        claims(population("mountaincar", {**others, "gated": [70.5, 65.5, 68.5, 72.5, 66.5]})),
        "gated best on Mountain Car",
    )
    assert tie.verdict == "inconclusive" and tie.detail.startswith("against meta_critic: difference +0.5")
    assert tie.p_value > 0.05


def test_verdict_in_words_follows_the_verdict_and_flags_a_partial_grid():
    others = {
        "baseline": [50, 55, 60, 52, 58],
        "forward_model": [62, 66, 60, 64, 65],
        "meta_critic": [70, 65, 68, 72, 66],
    }
    name = "gated best on Mountain Car"
    best = _claim(claims(population("mountaincar", {**others, "gated": [90, 95, 88, 92, 94]})), name)
    assert verdict_in_words(best, paper_episodes=4).startswith(
        "*Supported*: every comparison rejects chance (intersection–union test, p = 0.004); the weakest comparison"
    )
    assert "(on the first 4 of the paper's 1,000 episodes" in verdict_in_words(best, paper_episodes=1000)
    worse = _claim(claims(population("mountaincar", {**others, "gated": [40, 42, 45, 38, 41]})), name)
    text = verdict_in_words(worse, paper_episodes=4)
    assert text.startswith("*Opposite (significant)*: against baseline and forward model and meta-critic the ordering")
    assert "the reverse is itself unlikely to be chance" in text
    tie = _claim(claims(population("mountaincar", {**others, "gated": [70.5, 65.5, 68.5, 72.5, 66.5]})), name)
    text = verdict_in_words(tie, paper_episodes=4)
    assert text.startswith(
        "*Inconclusive*: the weakest comparison, against meta-critic, gives difference +0.5 [95 % CI"
    )
    assert "detectable at 80 % power" in text and "the sign is the paper's" in text


def test_detectable_difference_by_hand():
    a, b = np.array([1.0, 3.0]), np.array([2.0, 4.0, 6.0])  # variances 2 and 4
    se = math.sqrt(2 / 2 + 4 / 3)
    assert detectable_difference(a, b, alpha=0.05, power=0.8) == pytest.approx((1.6448536 + 0.8416212) * se)
    assert detectable_difference(a, b, alpha=0.01) > detectable_difference(a, b, alpha=0.05)
    with pytest.raises(ValueError):
        detectable_difference([1.0], b)
    with pytest.raises(ValueError, match="alpha and power"):
        detectable_difference(a, b, power=1.0)


def test_claims_need_two_runs_and_skip_what_is_absent():
    one = claims(population("lunarlander", {"baseline": [10, 20, 30], "gated": [100]}))
    assert [c.name for c in one] == ["gated best on Lunar Lander"]
    assert one[0].verdict == "inconclusive" and math.isnan(one[0].p_value)
    assert one[0].detail == "cannot be tested: agent gated has fewer than 2 runs"
    assert (
        verdict_in_words(one[0], 4)
        == "*Inconclusive*: the claim cannot be tested on these runs: agent gated has fewer than 2 runs."
    )
    assert claims(population("lunarlander", {"gated": [1, 2, 3]})) == []  # no other agent
    assert claims(population("mountaincar", {"baseline": [1, 2, 3], "forward_model": [1, 2]})) == []  # no gated
    assert "none can be tested" in format_claims([])


def test_half_cheetah_baseline_best_and_stability():
    rng = np.random.default_rng(0)
    runs = []
    for seed in range(5):
        # baseline: high but swinging returns; motivated: lower, steadier
        runs.append(make_run("halfcheetah", "baseline", seed, 800 + 200 * np.tile([1, -1], 10) + rng.normal(0, 5, 20)))
        runs.append(make_run("halfcheetah", "forward_model", seed, 500 + rng.normal(0, 10, 20)))
        runs.append(make_run("halfcheetah", "gated", seed, 480 + rng.normal(0, 10, 20)))
    found = claims(runs)
    assert [c.name for c in found] == ["baseline best on Half Cheetah", "motivated agents more stable on Half Cheetah"]
    best, stable = found
    assert best.verdict == "supported" and stable.verdict == "supported"
    assert [k.other for k in stable.comparisons] == ["forward_model", "gated"]
    assert stable.comparisons[0].mean_subject == pytest.approx(
        np.mean([instability(r.records["test_return"]) for r in runs if r.config.agent == "baseline"])
    )
    assert "episodes 11-20" in stable.test

    # the other way round: the baseline is the steady one
    steady = [make_run("halfcheetah", "baseline", s, 800 + rng.normal(0, 1, 20)) for s in range(3)] + [
        make_run("halfcheetah", "gated", s, 500 + 100 * np.tile([1, -1], 10)) for s in range(3)
    ]
    stable = _claim(claims(steady), "motivated agents more stable on Half Cheetah")
    # 3 runs against 3: every gated run swings more, yet the exact p of 20 splits cannot go below 1/20
    assert stable.comparisons[0].p_reverse == pytest.approx(1 / 20) and stable.verdict == "inconclusive"
    assert stable.detail.startswith("against gated: difference -")
    five = [make_run("halfcheetah", "baseline", s, 800 + rng.normal(0, 1, 20)) for s in range(5)] + [
        make_run("halfcheetah", "gated", s, 500 + 100 * np.tile([1, -1], 10)) for s in range(5)
    ]
    stable = _claim(claims(five), "motivated agents more stable on Half Cheetah")
    assert stable.verdict == "opposite (significant)" and stable.comparisons[0].p_reverse == pytest.approx(1 / 252)
    assert stable.detail.startswith(
        "against gated: baseline's returns swing less than gated's, Holm-adjusted reverse p"
    )
    text = format_claims(claims(steady))
    assert "Both agents with motivation modules were more stable" in text and "permutation (exact, 20 splits)" in text


def test_claims_compare_runs_on_their_common_episodes():
    # gated's extra episodes (still improving) must not count against the baseline's shorter runs
    runs = [make_run("lunarlander", "gated", s, [10, 10] + [1000] * 8) for s in range(3)] + [
        make_run("lunarlander", "baseline", s, [20 + s, 20 + s]) for s in range(3)
    ]
    c = _claim(claims(runs), "gated best on Lunar Lander")
    assert c.episodes == 2 and c.comparisons[0].difference == pytest.approx(10 - 21)
    assert c.comparisons[0].p_reverse == pytest.approx(1 / 20) and c.verdict == "inconclusive"  # 20 splits: p >= 1/20


# --- figures and command line ---------------------------------------------------------------------------


def test_plot_curves_draws_one_line_per_agent():
    from matplotlib.figure import Figure

    from minimm.analysis.plots import plot_curves

    ax = Figure().subplots()
    runs = population("lunarlander", {"baseline": [1, 2], "gated": [3, 4, 5]}, episodes=30)
    assert plot_curves(runs, ax=ax) is ax
    assert len(ax.get_lines()) == 2 and ax.get_title() == "Lunar lander"
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["baseline (2 runs)", "meta-critic gated (3 runs)"]
    with pytest.raises(ValueError, match="one environment"):
        plot_curves(runs + population("mountaincar", {"gated": [1]}), ax=ax)


def test_plot_scores_draws_each_run_our_interval_and_the_papers_values():
    from matplotlib.figure import Figure

    from minimm.analysis.plots import plot_scores

    ax = Figure().subplots()
    runs = population("mountaincar", {"baseline": [50, 55, 60], "gated": [80, 85, 90]})
    assert plot_scores(runs, ax=ax) is ax
    dots = [c for c in ax.collections if len(c.get_offsets()) == 3]  # one scatter of 3 runs per agent
    assert [sorted(c.get_offsets()[:, 1].tolist()) for c in dots] == [[50.0, 55.0, 60.0], [80.0, 85.0, 90.0]]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["baseline", "meta-critic gated"]
    assert ax.get_title() == "Table II, Mountain car: ours beside the paper's"
    with pytest.raises(ValueError, match="one environment"):
        plot_scores(runs + population("lunarlander", {"gated": [1]}), ax=ax)
    # On a steps budget each run is scored on its own episodes within the common steps.
    ax = Figure().subplots()
    fast = make_run("lunarlander", "gated", 0, [-100, -100, 100, 100], train_lengths=[100] * 4)
    slow = make_run("lunarlander", "baseline", 0, [-50, 10], train_lengths=[200, 200])
    plot_scores([fast, slow], ax=ax, budget="steps")
    dots = sorted(float(c.get_offsets()[0, 1]) for c in ax.collections if type(c).__name__ == "PathCollection")
    assert dots == [-20.0, 0.0] and "within the first 400 training steps" in ax.get_ylabel()


def test_plot_each_run_draws_every_run_of_each_agent_smoothed_with_the_marks():
    from matplotlib.figure import Figure

    from minimm.analysis.plots import plot_each_run

    axes = Figure().subplots(1, 2)
    runs = population("mountaincar", {"baseline": [50, 60], "gated": [80]})
    plot_each_run(runs, axes, ["gated", "baseline"], mark_episode=3, target=90.0)
    gated, baseline = axes
    assert [ax.get_title() for ax in axes] == ["meta-critic gated: each run", "baseline: each run"]
    curves_of = lambda ax: [line.get_ydata() for line in ax.lines if len(line.get_xdata()) == 4]  # noqa: E731
    np.testing.assert_allclose(
        curves_of(gated)[0],
        [0.8, 0.8 * 0.99 + 0.8, (0.8 * 0.99 + 0.8) * 0.99 + 0.8, ((0.8 * 0.99 + 0.8) * 0.99 + 0.8) * 0.99 + 0.8],
    )
    assert len(curves_of(baseline)) == 2
    marks = [line for line in gated.lines if len(line.get_xdata()) == 2]  # axvline and axhline
    assert sorted((tuple(m.get_xdata()), tuple(m.get_ydata())) for m in marks) == [
        ((0, 1), (90.0, 90.0)),
        ((3, 3), (0, 1)),
    ]


def write_experiment(directory, runs) -> None:
    for run in runs:
        RunStore(directory, run.config).write_records(run)


def test_plot_experiment_writes_a_png(tmp_path):
    from minimm.analysis.plots import plot_experiment

    write_experiment(
        tmp_path,
        population("mountaincar", {"baseline": [1, 2], "gated": [3, 4]}, episodes=50)
        + population("halfcheetah", {"baseline": [700, 800]}, episodes=40),
    )
    out = plot_experiment(tmp_path, tmp_path / "figs" / "fig3.png")
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 1000


def test_cli_table_and_plot(tmp_path, capsys):
    write_experiment(
        tmp_path, population("mountaincar", {"baseline": [50, 55, 60], "gated": [90, 95, 88]}, episodes=20)
    )
    assert main(["table", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "82.9 ± 6.2" in text and "95 % CI" in text
    assert "gated best on Mountain Car" in text and "verdict:" in text
    assert main(["table", str(tmp_path), "--budget", "steps"]) == 0
    text = capsys.readouterr().out
    assert "mountaincar: S = 19,980" in text and "first 19,980 training steps" in text
    assert main(["plot", str(tmp_path)]) == 0
    assert capsys.readouterr().out.strip() == str(tmp_path / "curves.png")
    assert (tmp_path / "curves.png").stat().st_size > 1000
    out = tmp_path / "other.png"
    assert main(["plot", str(tmp_path), "--out", str(out)]) == 0 and out.exists()


def test_cli_plot_errors(tmp_path, capsys):
    assert main(["plot", str(tmp_path / "missing")]) == 2
    assert "no such results directory" in capsys.readouterr().err
    assert main(["plot", str(tmp_path)]) == 1
    assert "no run files" in capsys.readouterr().err
    assert main(["table", str(tmp_path)]) == 1


def test_key_findings_state_the_budget_the_verdicts_and_the_level():
    from minimm.book import key_findings

    gated = [make_run("mountaincar", "gated", s, [80.0 + s] * 4) for s in range(5)]
    base = [make_run("mountaincar", "baseline", s, [10.0 + s] * 4) for s in range(5)]
    text = key_findings(gated + base, paper_episodes=1000, notes=["One more thing."])
    assert text.startswith(":::{admonition} Key findings") and text.endswith(":::")
    assert "runs per agent: baseline 5, meta-critic gated 5; the first 4 of the paper's 1,000 episodes" in text
    assert "**Gated best on Mountain Car.** *Supported* (on the first 4 of the paper's 1,000 episodes" in text
    assert "chance is rejected (p = 0.004); the comparison with baseline: difference +70 [95 % CI" in text
    # the paper's baseline 56.4 is above our interval around 12; its gated 82.9 inside the one around 82
    low, high = bootstrap_ci([10.0, 11.0, 12.0, 13.0, 14.0])
    assert f"baseline 12.0 [{low:.1f}, {high:.1f}], paper 56.4, above our interval" in text
    assert "meta-critic gated 82.0 [" in text and "paper 82.9, inside our interval" in text
    # the paper's mean is a sample too: Welch from its summary (56.4 ± 16.6 over 10 runs), not a constant
    welch = stats.ttest_ind_from_stats(12.0, np.std([10, 11, 12, 13, 14], ddof=1), 5, 56.4, 16.6, 10, equal_var=False)
    assert welch.pvalue < 0.001 and "paper 56.4, above our interval (Welch p < 0.001)" in text
    assert "- One more thing." in text
    assert "**Level** (Mountain car)." in text
    with pytest.raises(ValueError, match="no run has an episode"):
        key_findings([], 1000)


def test_key_findings_do_not_test_the_half_cheetah_level_and_say_why():
    from minimm.book import key_findings

    runs = [make_run("halfcheetah", kind, s, [900.0 + 10 * s] * 4) for kind in ("baseline", "gated") for s in range(5)]
    text = key_findings(runs, paper_episodes=6000)
    level = [line for line in text.splitlines() if line.startswith("- **Level**")]
    assert level == [level[0]] and level[0].startswith("- **Level** (Half cheetah): not tested against the paper's")
    assert "two ports whose dynamics have not been compared" in level[0]
    assert "Welch" not in level[0] and "our interval" not in text, "no test of a level that is not comparable"


def test_intrinsic_per_step_divides_the_summed_reward_by_the_steps():
    from minimm.analysis.scores import intrinsic_per_step

    run = make_run("mountaincar", "gated", 0, [0.0] * 3, train_lengths=[100, 200, 700])
    run.records["intrinsic_return"] = [10.0, 0.0, 70.0]
    assert intrinsic_per_step(run) == pytest.approx(80.0 / 1000.0)
    assert intrinsic_per_step(run, 2) == pytest.approx(10.0 / 300.0)
    with pytest.raises(ValueError, match="no training step"):
        intrinsic_per_step(run, 0)


def test_plot_ablation_draws_each_version_of_each_kind():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from minimm.analysis.plots import plot_ablation

    new = [make_run("mountaincar", "gated", s, [1.0] * 5) for s in range(2)]
    old = [make_run("mountaincar", "gated", s, [2.0] * 8) for s in range(2)]
    fig, axes = plt.subplots(1, 2)
    plot_ablation(new, old, axes, kinds=("meta_critic", "gated"))
    assert [len(ax.lines) for ax in axes] == [2, 2]  # no meta-critic runs: only gated, in two versions
    assert [len(line.get_xdata()) for line in axes[0].lines] == [5, 8]
    assert axes[0].lines[1].get_linestyle() == "--" and axes[1].get_xscale() == "log"
    plt.close(fig)


def test_format_curve_points_reads_the_mean_smoothed_curve_where_it_reaches():
    # Two runs of constant returns 100 and 300: the smoothed mean is 200 (1 - 0.99^t) at episode t.
    runs = [make_run("mountaincar", "gated", s, [v] * 8) for s, v in ((0, 100.0), (1, 300.0))]
    text = format_curve_points(runs, (2, 50))
    want = {t: 200 * (1 - 0.99**t) for t in (2, 8)}
    assert text == f"meta-critic gated  mean smoothed test return at 2: {want[2]:7.1f}, at 8: {want[8]:7.1f}"
    # By default a quarter, a half and the end of the curve.
    assert [part.split(":")[0] for part in format_curve_points(runs).split("return ")[1].split(", ")] == [
        "at 2",
        "at 4",
        "at 8",
    ]


def markdown_tables(text: str) -> list[list[list[str]]]:
    """The Markdown tables in ``text``, each a list of rows of cells (the separator row left out); every row
    of a table has as many cells as its header."""
    tables: list[list[list[str]]] = []
    previous = ""
    for line in text.split("\n") + [""]:
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if not previous.startswith("|"):
                tables.append([])
            if not all(set(c) <= set("-:") and c for c in cells):
                tables[-1].append(cells)
            assert len(cells) == len(tables[-1][0]), f"a row of {len(cells)} cells under {tables[-1][0]}"
        previous = line
    return tables


def test_markdown_table_gives_the_text_tables_numbers_by_hand():
    runs = [
        make_run("mountaincar", "gated", 0, [1, 2, 3]),
        make_run("mountaincar", "gated", 1, [4, 5, 6, 7]),
        make_run("mountaincar", "baseline", 0, [10, 20]),
        make_run("mountaincar", "baseline", 1, []),
    ]
    text, md = format_table(runs), markdown_table(runs)
    gated = table(runs)[("mountaincar", "gated")]
    ci = f"[{gated['ci_low']:.1f}, {gated['ci_high']:.1f}]"
    summary, each = markdown_tables(md)
    assert summary == [
        ["agent", "runs", "N episodes", "ours: mean ± std", "95 % CI of the mean", "paper: mean ± std"],
        ["baseline", "1", "2", "15.0 ± n/a", "n/a", "56.4 ± 16.6"],  # the empty seed 1 is left out
        ["meta-critic gated", "2", "2", "3.0 ± 2.1", ci, "82.9 ± 6.2"],
    ]
    assert "3.0 ± 2.1" in text and ci in text and "15.0 ± n/a" in text  # the text table's numbers
    # each run's score over the common N = 2 episodes, as the text table gives it (two decimals)
    assert each == [
        ["seed", "baseline", "meta-critic gated"],
        ["0", "15.00", "1.50 (N = 2 of 3)"],
        ["1", "–", "4.50 (N = 2 of 4)"],
    ]
    assert "1.50   (N = 2)" in text and "4.50   (N = 2)" in text and "15.00   (N = 2)" in text
    assert md.index("**Each run's score**") < md.index("| seed |")
    assert md.endswith(
        "over the first N episodes. 95 % CI: percentile bootstrap of the mean of the run scores, "
        "10,000 resamples; with as few as 5 runs a percentile bootstrap covers nearer 85 % than 95 %."
    )
    # Runs of several environments: an environment column, and one table of run scores per environment.
    both = markdown_table(runs + [make_run("lunarlander", "gated", 3, [7, 9])])
    summary, mc, ll = markdown_tables(both)
    assert summary[0][0] == "environment" and [row[0] for row in summary[1:]] == ["Mountain car"] * 2 + ["Lunar lander"]
    assert summary[-1][1:] == ["meta-critic gated", "1", "2", "8.0 ± n/a", "n/a", "130.8 ± 21.7"]
    assert mc == each and ll == [["seed", "meta-critic gated"], ["3", "8.00"]]
    assert "**Mountain car: each run's score**" in both and "**Lunar lander: each run's score**" in both
    assert markdown_table(runs[3:]) == markdown_table([]) == "No run has an episode yet."


def test_markdown_table_at_equal_steps_by_hand():
    a = make_run("lunarlander", "gated", 0, [-100] * 10 + [50] * 11 + [200] * 4, train_lengths=[100] * 25)
    b = make_run("lunarlander", "baseline", 0, [-20, -10, 40], train_lengths=[1000, 1000, 100])
    c = make_run("lunarlander", "baseline", 1, [0] * 3, train_lengths=[900, 900, 900])
    md = markdown_table([a, b, c], budget="steps")
    summary, each = markdown_tables(md)
    assert [row[:4] for row in summary[1:]] == [
        ["baseline", "2", "2-3", "1.7 ± 2.4"],
        ["meta-critic gated", "1", "21", "-21.4 ± n/a"],
    ]
    assert each == [
        ["seed", "baseline", "meta-critic gated"],
        ["0", "3.33", f"{-450 / 21:.2f} (N = 21 of 25)"],
        ["1", "0.00 (N = 2 of 3)", "–"],
    ]
    assert "within the first S training steps (Lunar lander: S = 2,100)" in md


def test_markdown_curve_points_read_the_same_points():
    runs = [make_run("mountaincar", "gated", s, [v] * 8) for s, v in ((0, 100.0), (1, 300.0))]
    want = {t: 200 * (1 - 0.99**t) for t in (2, 8)}
    assert markdown_curve_points(runs, (2, 50)) == (
        "| agent | episode 2 | episode 8 |\n| --- | ---: | ---: |\n"
        f"| meta-critic gated | {want[2]:.1f} | {want[8]:.1f} |\n\n"
        "Each agent's mean smoothed test return (its learning curve) at these episodes."
    )
    # A curve that ends earlier has no value at the later episodes; the numbers are the text's.
    runs.append(make_run("mountaincar", "baseline", 0, [50.0] * 4))
    (table_rows,) = markdown_tables(markdown_curve_points(runs, (2, 6)))
    assert table_rows == [
        ["agent", "episode 2", "episode 4", "episode 6", "episode 8"],
        ["baseline", f"{50 * (1 - 0.99**2):.1f}", f"{50 * (1 - 0.99**4):.1f}", "–", "–"],
        ["meta-critic gated", f"{want[2]:.1f}", "–", f"{200 * (1 - 0.99**6):.1f}", f"{want[8]:.1f}"],
    ]
    text = format_curve_points(runs, (2, 6))
    for row in table_rows[1:]:
        assert [f"{float(v):7.1f}" for v in row[1:] if v != "–"] == [
            part.split(": ")[1] for part in text.split("\n")[table_rows.index(row) - 1].split("return ")[1].split(", ")
        ]
    assert markdown_curve_points([]) == "No run has an episode yet."


def test_welch_against_a_summary_equals_welch_against_the_sample_behind_it():
    """A sample known only by (n, mean, std) gives the two-sided Welch p of the sample itself."""
    ours = np.array([18.8, -0.1, 62.5, 19.1, -0.4, 69.7, 18.2, -0.2, 15.4, 17.8])
    theirs = np.array([40.0, 55.0, 70.0, 61.0, 48.0, 80.0, 52.0, 66.0, 44.0, 48.0])
    p = welch_against_summary(ours, theirs.mean(), theirs.std(ddof=1), len(theirs))
    assert p == pytest.approx(stats.ttest_ind(ours, theirs, equal_var=False).pvalue, rel=1e-12)
    assert 0 < p < 0.05
    with pytest.raises(ValueError, match="n >= 2 and std >= 0"):
        welch_against_summary(ours, 56.4, 16.6, 1)
    with pytest.raises(ValueError, match="n >= 2 and std >= 0"):
        welch_against_summary(ours, 56.4, float("nan"), 10)


def test_a_margin_against_the_papers_margin_by_hand():
    """Our difference of two agents' means beside the paper's, with the four variances of the means."""
    from minimm.analysis.statistics import margin_against_summaries

    a, b = np.array([70.0, 74.0, 78.0]), np.array([20.0, 22.0, 24.0, 26.0])  # variances 16 and 20/3
    m = margin_against_summaries(a, b, (82.0, 6.0), (56.0, 8.0), 10)
    se = math.sqrt(16 / 3 + (20 / 3) / 4 + 36 / 10 + 64 / 10)  # 4.0552
    assert m.ours == pytest.approx(74.0 - 23.0) and m.paper == pytest.approx(26.0)
    assert m.z == pytest.approx(25.0 / se) and m.p_value == pytest.approx(2 * stats.norm.sf(25.0 / se))
    assert margin_against_summaries(b, a, (56.0, 8.0), (82.0, 6.0), 10).z == pytest.approx(-m.z)  # the sign follows
    with pytest.raises(ValueError, match="n >= 2 and std >= 0"):
        margin_against_summaries(a, b, (82.0, 6.0), (56.0, float("nan")), 10)


def test_endpoint_findings_say_the_counts_tests_and_words():
    from minimm.analysis.endpoints import compare_final_share, compare_first_success
    from minimm.book import endpoint_findings

    def mc(agent, seed, lengths):
        r = make_run("mountaincar", agent, seed, [0.0] * len(lengths))
        r.records["test_length"] = [float(x) for x in lengths]
        return r

    # every gated run reaches the goal (episode 2); two of five baseline runs never do
    gated = [mc("gated", s, [999, 300, 300]) for s in range(5)]
    base = [mc("baseline", s, [999, 999, 200 if s < 3 else 999]) for s in range(5)]
    (sentence,) = endpoint_findings(gated + base, exploratory={})  # no seed seen before the endpoint was fixed
    e = compare_first_success(gated, base)
    assert e.succeeded == (5, 3) and e.share_p == pytest.approx(stats.fisher_exact([[5, 0], [3, 2]], "greater").pvalue)
    assert sentence.startswith(
        "**Exploration endpoint** (Mountain car): runs that ever reach the goal in a test "
        "episode: meta-critic gated every one of 5, against baseline 3 of 5 (the shares' "
        "differences +40 ["
    )
    assert f"Fisher's one-sided p {e.share_p:.2g}; sooner, log-rank p" in sentence
    assert f"*inconclusive* (intersection–union, p = {e.share_p:.2g})" in sentence  # 5/5 against 3/5: p = 0.22
    # By default Mountain Car's seeds 0-19 were seen before the endpoint's tests were fixed: these decide nothing
    (seen,) = endpoint_findings(gated + base)
    assert "(seeds 0–4, exploratory)" in seen and "As a test of the endpoint: *inconclusive*, every one" in seen
    assert "intersection–union" not in seen
    (seen,) = endpoint_findings(
        [
            mc("gated", 19, [999, 300]),
            mc("gated", 18, [300, 300]),
            mc("baseline", 19, [999, 999]),
            mc("baseline", 18, [999, 999]),
        ]
    )
    assert "(seeds 18–19, exploratory)" in seen, "seeds 10-19 ran before the tests were written: exploratory"
    # Later seeds decide: the words come from seeds 20-24 alone, where the baseline never reaches the goal
    later_gated = [mc("gated", 20 + s, [999, 300, 300]) for s in range(5)]
    later_base = [mc("baseline", 20 + s, [999, 999, 999]) for s in range(5)]
    (tested,) = endpoint_findings(gated + base + later_gated + later_base)
    fresh = compare_first_success(later_gated, later_base)
    assert fresh.succeeded == (5, 0) and fresh.share_p == pytest.approx(1 / 252)
    assert (
        "tested on the seeds after those seen before its tests were fixed (seeds 20–24): meta-critic gated "
        "every one of 5, against baseline 0 of 5" in tested
    )
    assert f'"Every motivated agent more often": *supported* (intersection–union, p = {fresh.share_p:.2g})' in tested
    # Newcombe by hand: Wilson 10/10 = [0.7225, 1], 3/10 = [0.1078, 0.6032]; 0.7 - hypot(0.2775, 0.3032) = 0.289,
    # 0.7 + hypot(0, 0.1922) = 0.892
    assert tested.endswith(
        "All runs, 10 seeds, the exploratory seeds below 20 included: meta-critic gated every "
        f"one of 10, against baseline 3 of 10 (the shares' differences +70 [+29, +89] percentage "
        f"points, 95 % Newcombe intervals; Fisher's one-sided p "
        f"{compare_first_success(gated + later_gated, base + later_base).share_p:.2g}; sooner, "
        f"log-rank p < 0.001)."
    )
    # The reverse direction: a baseline that reaches the goal while the motivated agent never does
    (reverse,) = endpoint_findings(
        later_base
        + [mc("baseline", s, [999, 300, 300]) for s in range(5)]
        + [mc("gated", s, [999, 999, 999]) for s in range(10)],
        exploratory={},
    )
    assert '"Every motivated agent more often": *opposite (significant)*' in reverse
    # Lunar Lander: landings, and how the runs end (the mean of their last tenth at least 200)
    landers = [make_run("lunarlander", "gated", s, [-100.0] * 9 + [250.0]) for s in range(5)]
    crashers = [make_run("lunarlander", "baseline", s, [250.0] * 9 + [-100.0]) for s in range(5)]
    ever, end = endpoint_findings(landers + crashers)
    assert "meta-critic gated every one of 5, against baseline every one of 5" in ever
    share = compare_final_share(landers, crashers)
    assert share.ended == (5, 0) and share.p_value == pytest.approx(1 / 252)
    assert end.startswith(
        "**How the runs end** (Lunar lander): runs whose last tenth averages 200 or more: "
        "meta-critic gated every one of 5, against baseline 0 of 5"
    )
    assert "meta-critic gated p = 0.004 (reverse 1): *supported*" in end
    assert endpoint_findings([make_run("halfcheetah", "gated", 0, [1.0, 2.0])]) == []  # no goal to reach


def test_claims_at_an_earlier_budget_read_the_first_episodes_of_every_run():
    from minimm.analysis.claims import budget_changes, claims, claims_by_budget

    # the baseline starts level with the motivated agents and pulls ahead later: "baseline best" changes
    def hc(agent, seed):
        late = 500.0 + 10 * seed if agent == "baseline" else 100.0 + 10 * seed
        return make_run("halfcheetah", agent, seed, [100.0 + 10 * seed + (seed % 2)] * 4 + [late] * 12)

    runs = [hc(a, s) for a in ("baseline", "forward_model", "gated") for s in range(5)]
    by = claims_by_budget(runs, [4, 16])
    early, late = ({c.name: c for c in by[n]} for n in (4, 16))
    assert (
        early["baseline best on Half Cheetah"].verdict == "inconclusive"
        and early["baseline best on Half Cheetah"].episodes == 4
    )
    assert late["baseline best on Half Cheetah"].verdict == "supported"
    assert [c.verdict for c in by[16]] == [c.verdict for c in claims(runs)]  # the whole budget is the claims' own
    lines = budget_changes(by)
    assert "Baseline best on Half Cheetah: *inconclusive* at 4 episodes, *supported* at 16 episodes: changed" in lines
    assert runs[0].episodes == 16 and runs[0].first(4).records["test_return"] == runs[0].records["test_return"][:4]
    with pytest.raises(ValueError, match="fewer than 20"):
        claims_by_budget(runs, [20])
    with pytest.raises(ValueError, match="has 16 episodes, not 17"):
        runs[0].first(17)


def test_variant_b_seeds_are_thirty_only_once_seeds_10_to_29_are_all_complete(tmp_path, monkeypatch):
    """The book reads variant B's ten first runs until all twenty of seeds 10-29 are finished: a folder with
    19 of them, or with one still training, is read on seeds 0-9."""
    from minimm.book import variant_b_seeds

    monkeypatch.chdir(tmp_path)  # book_results("x") is results/x where that folder exists
    folder = tmp_path / "results" / "h1b"
    folder.mkdir(parents=True)

    def write(seed: int, episodes: int = 3, target: int = 3) -> None:
        run = make_run("mountaincar", "gated", seed, [1.0] * episodes, target=target)
        RunStore(folder, run.config).write_records(run)

    for seed in range(10):
        write(seed)
    assert variant_b_seeds("h1b") == range(10)
    for seed in range(10, 29):
        write(seed)
    assert variant_b_seeds("h1b") == range(10)  # 19 of the 20
    write(29, episodes=2)  # still training: 2 of its 3 episodes
    assert variant_b_seeds("h1b") == range(10)
    write(29)
    assert variant_b_seeds("h1b") == range(30)
    assert variant_b_seeds("h1b", kind="meta_critic") == range(10)  # no runs of that kind
