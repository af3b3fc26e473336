"""The exploration endpoint on hand-made records: successes, first success, a run's life, Kaplan-Meier and
the two tests."""

import numpy as np
import pytest

from minimm.config import preset
from minimm.analysis.endpoints import (compare_first_success, compare_success_share, first_success, first_success_curve,
                              run_life, successes)
from minimm.run.records import RECORD_FIELDS, RunRecords


def run(lengths, env="mountaincar", returns=None, seed=0, **settings):
    """A run whose test episodes have these lengths (and returns)."""
    records = {k: [0.0] * len(lengths) for k in RECORD_FIELDS}
    records["test_length"] = [float(x) for x in lengths]
    if returns is not None:
        records["test_return"] = [float(x) for x in returns]
    return RunRecords(preset(env, "gated", seed=seed, episodes=len(lengths), **settings), records)


def test_a_mountain_car_success_is_an_episode_that_ends_before_its_limit():
    r = run([999, 999, 400, 999, 120])
    assert successes(r).tolist() == [False, False, True, False, True]
    assert first_success(r) == 3
    assert first_success(run([999] * 4)) is None
    assert successes(run([150, 100], max_episode_steps=150)).tolist() == [False, True]


def test_a_lunar_lander_success_is_a_landing_worth_200():
    r = run([300, 400, 500], env="lunarlander", returns=[-120.0, 199.9, 230.0])
    assert successes(r).tolist() == [False, False, True] and first_success(r) == 3
    with pytest.raises(ValueError, match="halfcheetah has no goal to reach"):
        successes(run([1000], env="halfcheetah"))


def test_a_runs_life_reads_its_last_window():
    assert run_life(run([999] * 10), window=5) == "never"
    assert run_life(run([999] * 5 + [200] * 5), window=5) == "solved"
    assert run_life(run([200] * 5 + [999] * 5), window=5) == "collapsed"
    assert run_life(run([200] * 5 + [999, 200, 999, 200, 999]), window=5) == "unsettled"
    with pytest.raises(ValueError, match="fewer than the window of 100"):
        run_life(run([200] * 10))


def test_the_first_success_curve_is_kaplan_meier_by_hand():
    """First successes at 2, 4, 4 and two runs that never succeed in 6 episodes: S(2) = 4/5, S(4) = 4/5 ·
    (1 - 2/4) = 2/5; the censored runs keep it there."""
    runs = [run([999] * (t - 1) + [100] + [999] * (6 - t)) for t in (2, 4, 4)] + [run([999] * 6)] * 2
    episodes, share = first_success_curve(runs)
    assert episodes.tolist() == [2, 4]
    np.testing.assert_allclose(share, [0.8, 0.4])


def test_the_tests_tell_an_agent_that_finds_the_goal_from_one_that_does_not():
    early = [run([999] * k + [100] * (30 - k), seed=k) for k in range(1, 9)]
    never = [run([999] * 30, seed=s) for s in range(8)]
    found = compare_first_success(early, never)
    assert found.succeeded == (8, 0) and found.runs == (8, 8)
    # Fisher, one-sided, 8 of 8 against 0 of 8: 1 / C(16, 8).
    assert found.share_p == pytest.approx(1 / 12870)
    assert found.logrank_p < 1e-3
    reverse = compare_first_success(never, early)
    assert reverse.share_p == 1.0 and reverse.logrank_p > 0.99
    assert compare_success_share(early[:4], early[4:]) == 1.0  # equal shares: no evidence either way
