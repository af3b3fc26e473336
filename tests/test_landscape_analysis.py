"""New agent kinds beside the paper's, on hand-made records: the two-sided comparison, the table, the endpoint."""

import math

import numpy as np
import pytest
from scipy import stats

from minimm.analysis.ablations import HIGHER, INCONCLUSIVE, LOWER
from minimm.analysis.landscape import compare_kinds, landscape_findings, landscape_table
from minimm.analysis.verdicts import p_text
from minimm.presets import preset
from minimm.run.records import RECORD_FIELDS, RunRecords


def run(agent, seed, score, first_goal=None, episodes=4, env="mountaincar"):
    """A run whose every test return is ``score`` and whose test episodes reach the goal (end before 999
    steps) from episode ``first_goal`` on (never if None)."""
    records = {k: [0.0] * episodes for k in RECORD_FIELDS}
    records["test_return"] = [float(score)] * episodes
    records["test_length"] = [200.0 if first_goal and e + 1 >= first_goal else 999.0 for e in range(episodes)]
    return RunRecords(preset(env, agent, seed=seed, episodes=episodes), records)


def kind(agent, scores, goals=None):
    goals = goals if goals is not None else [None] * len(scores)
    return [run(agent, seed, s, g) for seed, (s, g) in enumerate(zip(scores, goals))]


def test_the_comparison_is_welch_two_sided_by_hand_in_both_directions():
    runs = kind("rnd", [20.0, 23.0, 26.0, 29.0]) + kind("gated", [10.0, 12.0, 14.0, 16.0])
    c = compare_kinds(runs, "rnd", "gated")
    se = math.sqrt(15 / 4 + (20 / 3) / 4)  # variances 15 and 20/3, four runs each
    t = 11.5 / se
    df = se**4 / ((15 / 4) ** 2 / 3 + ((20 / 3) / 4) ** 2 / 3)
    assert c.test.difference == pytest.approx(11.5) and c.episodes == 4
    assert c.test.p_value == pytest.approx(2 * stats.t.sf(t, df), rel=1e-9)
    low, high = c.test.interval
    assert (low + high) / 2 == pytest.approx(11.5) and high - low == pytest.approx(2 * stats.t.ppf(0.975, df) * se)
    assert c.test.verdict == HIGHER and compare_kinds(runs, "gated", "rnd").test.verdict == LOWER
    near = kind("rnd", [10.0, 13.0, 16.0, 19.0]) + kind("gated", [10.0, 12.0, 14.0, 16.0])
    assert compare_kinds(near, "rnd", "gated").test.verdict == INCONCLUSIVE


def test_the_table_counts_runs_that_reach_the_goal_and_their_median_first_success():
    runs = kind("rnd", [1.0, 2.0, 3.0], goals=[2, None, 4]) + kind("icm", [5.0, 5.0, 5.0], goals=[1, 1, 3])
    lines = landscape_table(runs, ["icm", "rnd"]).splitlines()
    assert lines[0].startswith("| agent | runs | score (mean ± std) | 95 % CI | reach the goal |")
    assert lines[2].startswith("| ICM | 3 | 5.0 ± 0.0 | [5.0, 5.0] | 3 of 3 | 1 |")
    assert lines[3].startswith("| RND | 3 | 2.0 ± 1.0 |") and lines[3].endswith("| 2 of 3 | 3 |")
    # an even count of first successes: the median between two episodes, never truncated to the lower one
    (row,) = landscape_table(kind("rnd", [1.0, 2.0], goals=[2, 3]), ["rnd"]).splitlines()[2:]
    assert row.endswith("| 2 of 2 | 2.5 |"), row
    with pytest.raises(ValueError, match="no gated runs"):
        landscape_table(runs, ["gated"])


def test_the_endpoint_is_fisher_one_sided_against_the_baseline():
    rnd = kind("rnd", [45.0] * 5 + [55.0] * 5, goals=[3] * 10)
    baseline = kind("baseline", [-5.0] * 5 + [5.0] * 5, goals=[4] * 3 + [None] * 7)
    runs = rnd + baseline + kind("gated", [40.0] * 5 + [60.0] * 5, goals=[2] * 10)
    (sentence,) = landscape_findings(runs, ["rnd"])
    fisher = stats.fisher_exact([[10, 0], [3, 7]], alternative="greater").pvalue
    assert f"10 of 10 against the baseline's 3 of 10 (Fisher's one-sided {p_text(fisher)};" in sentence
    assert "more often than the baseline, *supported*" in sentence
    assert sentence.startswith("**RND** (10 runs, 50.0 ± 5.3 over episodes 1–4): against the baseline (0.0) +50.0")
    assert "against the meta-critic gated (50.0) +0.0" in sentence and "*inconclusive* (detectable" in sentence
    (fewer,) = landscape_findings(
        kind("rnd", [45.0] * 5 + [55.0] * 5, goals=[3] * 4 + [None] * 6) + baseline, ["rnd"], against=("baseline",)
    )
    assert "4 of 10 against the baseline's 3 of 10" in fewer and "more often than the baseline, *inconclusive*" in fewer


def test_runs_of_two_environments_or_too_few_runs_are_refused():
    mixed = kind("rnd", [1.0, 2.0]) + [run("gated", 0, 1.0, env="lunarlander"), run("gated", 1, 2.0, env="lunarlander")]
    with pytest.raises(ValueError, match="one environment"):
        compare_kinds(mixed, "rnd", "gated")
    with pytest.raises(ValueError, match="1 rnd and 2 gated runs"):
        compare_kinds(kind("rnd", [1.0]) + kind("gated", [1.0, 2.0]), "rnd", "gated")
    with pytest.raises(ValueError, match="5 episodes asked"):
        compare_kinds(kind("rnd", [1.0, 2.0]) + kind("gated", [1.0, 2.0]), "rnd", "gated", episodes=5)
    no_baseline = kind("rnd", [1.0, 2.0]) + kind("gated", [1.0, 3.0])
    with pytest.raises(ValueError, match="0 baseline runs"):
        landscape_findings(no_baseline, ["rnd"], against=("gated",))
    assert np.isfinite(compare_kinds(no_baseline, "rnd", "gated").test.p_value)
    unequal = kind("rnd", [1.0, 2.0]) + [run("baseline", 0, 1.0, episodes=6), run("baseline", 1, 2.0, episodes=6)]
    for show in (landscape_table, landscape_findings):
        with pytest.raises(ValueError, match="4 to 6 episodes: compare runs of one budget"):
            show(unequal, ["rnd"])
