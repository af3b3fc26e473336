"""The exploration endpoint on hand-made records: successes, first success, a run's life, Kaplan-Meier and
the two tests."""

import numpy as np
import pytest

from minimm.analysis.endpoints import (
    compare_final_share,
    compare_first_success,
    compare_success_share,
    ends_at_least,
    first_success,
    first_success_curve,
    run_life,
    share_difference_interval,
    successes,
)
from minimm.presets import preset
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
    # each test the other way round is the reverse comparison's
    assert found.share_p_reverse == reverse.share_p and found.logrank_p_reverse == pytest.approx(reverse.logrank_p)
    assert reverse.share_p_reverse == found.share_p and reverse.logrank_p_reverse == pytest.approx(found.logrank_p)
    assert found.share_difference == 1.0 and found.share_interval == share_difference_interval(8, 8, 0, 8)
    assert compare_success_share(early[:4], early[4:]) == 1.0  # equal shares: no evidence either way


def test_the_share_difference_interval_is_newcombes_method_10():
    """Newcombe (1998), Statistics in Medicine 17:873-890, Table II, method 10 (hybrid score)."""
    for (sa, na, sb, nb), (low, high) in {
        (56, 70, 48, 80): (0.0524, 0.3339),
        (9, 10, 3, 10): (0.1705, 0.8090),
        (0, 10, 0, 20): (-0.1611, 0.2775),
        (10, 10, 0, 20): (0.6791, 1.0),
    }.items():
        got = share_difference_interval(sa, na, sb, nb)
        assert got == pytest.approx((low, high), abs=5e-5), (sa, na, sb, nb)

    def wilson(s, n, z=1.959963984540054):  # the closed form, not scipy's
        p = s / n
        centre, half = p + z * z / (2 * n), z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
        return (centre - half) / (1 + z * z / n), (centre + half) / (1 + z * z / n)

    (la, ua), (lb, ub) = wilson(18, 20), wilson(13, 20)
    d = 0.9 - 0.65
    by_hand = (d - np.hypot(0.9 - la, ub - 0.65), d + np.hypot(ua - 0.9, 0.65 - lb))
    assert share_difference_interval(18, 20, 13, 20) == pytest.approx(by_hand, rel=1e-12)
    with pytest.raises(ValueError, match="11 successes of 10 runs"):
        share_difference_interval(11, 10, 0, 10)


def test_how_a_run_ends_reads_the_mean_of_its_last_tenth():
    # 20 episodes: the last tenth is the last 2; a landing early does not count if the run loses it
    kept = run([300] * 20, env="lunarlander", returns=[-100.0] * 18 + [190.0, 210.0])
    lost = run([300] * 20, env="lunarlander", returns=[250.0] * 18 + [-50.0, 250.0])
    assert ends_at_least(kept) and not ends_at_least(lost)  # (190 + 210)/2 = 200; (−50 + 250)/2 = 100
    assert ends_at_least(lost, fraction=1.0)  # over every episode its mean is 235
    assert ends_at_least(run([300] * 5, env="lunarlander", returns=[0, 0, 0, 0, 200.0]))  # at least one episode
    with pytest.raises(ValueError, match="fraction"):
        ends_at_least(kept, fraction=0.0)
    # 4 of 5 against 1 of 5: Fisher's one-sided p = P(X >= 4) for X hypergeometric(10, 5, 5) = (25 + 1)/252
    landers = [kept] * 4 + [lost]
    crashers = [kept] + [lost] * 4
    share = compare_final_share(landers, crashers)
    assert share.ended == (4, 1) and share.runs == (5, 5)
    assert share.p_value == pytest.approx(26 / 252) and share.p_reverse == pytest.approx(1 - 1 / 252)
