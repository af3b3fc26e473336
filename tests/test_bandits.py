"""The bandits of chapter 2: UCB1's index and the posteriors against hand-computed values, seeded runs,
clear errors, and UCB1's regret below Auer et al.'s (2002) bound."""

from __future__ import annotations

import math

import numpy as np
import pytest

from minimm import bandits
from minimm.bandits import Bandit, beta_posterior, gaussian_posterior, run_bandit, ucb1_index, ucb1_regret_bound


def test_ucb1_index_by_hand():
    # arm 0: 3 pulls summing to 2; arm 1: 1 pull paying 0; arm 2: never pulled; n = 4
    index = ucb1_index(np.array([2.0, 0.0, 0.0]), np.array([3.0, 1.0, 0.0]), 4)
    assert index[0] == pytest.approx(2 / 3 + math.sqrt(2 * math.log(4) / 3), abs=1e-15)
    assert index[1] == pytest.approx(0 + math.sqrt(2 * math.log(4)), abs=1e-15)
    assert index[2] == math.inf, "an arm never pulled is pulled first"


def test_ucb1_first_pulls_each_arm_once_then_follows_the_index():
    bandit = Bandit(np.array([0.2, 0.8, 0.5]))
    run = run_bandit(bandit, "ucb1", 12, [3])
    assert sorted(run.arms[0, :3].tolist()) == [0, 1, 2], "the first three pulls try every arm"
    sums, counts = np.zeros(3), np.zeros(3)
    for t in range(12):
        arm = int(run.arms[0, t])
        if t >= 3:
            index = ucb1_index(sums, counts, t)
            assert index[arm] == index.max(), f"step {t}: arm {arm} is not of the largest index {index}"
        sums[arm] += run.rewards[0, t]
        counts[arm] += 1


def test_beta_posterior_updates_by_hand():
    a, b = beta_posterior(0, 0)
    assert (a, b) == (1.0, 1.0), "the uniform prior"
    # rewards 1, 0, 1, 1 on one arm: Beta(1 + 3, 1 + 1), mean 4/6
    a, b = beta_posterior(3, 1)
    assert (float(a), float(b)) == (4.0, 2.0) and a / (a + b) == pytest.approx(2 / 3)
    a, b = beta_posterior(np.array([2, 0]), np.array([0, 5]), prior_a=0.5, prior_b=2.0)
    np.testing.assert_array_equal(a, [2.5, 0.5])
    np.testing.assert_array_equal(b, [2.0, 7.0])


def test_gaussian_posterior_updates_by_hand():
    mean, std = gaussian_posterior(0.0, 0)
    assert (float(mean), float(std)) == (0.0, 1.0), "no data: the prior N(0, 1)"
    # two rewards 1.0 and 2.0, noise 1, prior N(0, 1): precision 3, mean 3/3 = 1, std 1/sqrt(3)
    mean, std = gaussian_posterior(3.0, 2)
    assert float(mean) == pytest.approx(1.0) and float(std) == pytest.approx(1 / math.sqrt(3))
    # one reward 0.5, noise 0.5 (precision 4), prior N(1, 2^2) (precision 1/4): mean (1/4 + 2) / (17/4) = 9/17
    mean, std = gaussian_posterior(0.5, 1, noise=0.5, prior_mean=1.0, prior_std=2.0)
    assert float(mean) == pytest.approx(9 / 17) and float(std) == pytest.approx(math.sqrt(4 / 17))


def test_thompson_bernoulli_posterior_is_the_counts():
    """A Thompson run's pulls and rewards give the Beta posterior its draws come from: re-deriving the
    draws from the sampler seed reproduces every arm choice."""
    bandit = Bandit(np.array([0.3, 0.6]))
    run = run_bandit(bandit, "thompson", 20, [5])
    sampler = np.random.default_rng([5, 1])
    tie = np.random.default_rng(5)
    tie.random((20, 2)), tie.standard_normal((20, 2)), tie.random(20), tie.integers(0, 2, 20)
    sums, counts = np.zeros(2), np.zeros(2)
    for t in range(20):
        a, b = beta_posterior(sums, counts - sums)
        draw = sampler.beta(a, b)
        assert int(run.arms[0, t]) == int(np.argmax(draw)), f"step {t}: the arm of the largest posterior draw"
        arm = int(run.arms[0, t])
        sums[arm] += run.rewards[0, t]
        counts[arm] += 1


def test_epsilon_zero_is_greedy_on_empirical_means():
    bandit = Bandit(np.array([0.0, 1.0, 0.5]), kind="gaussian", noise=0.1)
    run = run_bandit(bandit, "epsilon_greedy", 50, 4, epsilon=0.0)
    assert (np.sort(run.arms[:, :3], axis=1) == [0, 1, 2]).all(), "each arm once first"
    assert (run.arms[:, 3:] == 1).all(), "with gaps of 10 noise units, greedy keeps the best arm"


def test_regret_is_the_sum_of_gaps_of_the_arms_pulled():
    bandit = Bandit(np.array([0.1, 0.5, 0.9]))
    run = run_bandit(bandit, "epsilon_greedy", 30, [0, 1])
    for s in range(2):
        by_hand = sum(0.9 - bandit.means[a] for a in run.arms[s])
        assert run.regret()[s, -1] == pytest.approx(by_hand)
        assert (run.pulls()[s] * bandit.gaps).sum() == pytest.approx(by_hand)


@pytest.mark.parametrize("policy", bandits.POLICIES)
@pytest.mark.parametrize("kind", bandits.ARMS)
def test_seeds_reproduce_and_do_not_depend_on_each_other(policy, kind):
    bandit = Bandit(np.array([0.2, 0.5, 0.7]), kind=kind)
    one = run_bandit(bandit, policy, 60, [0, 1, 2])
    two = run_bandit(bandit, policy, 60, [0, 1, 2])
    alone = run_bandit(bandit, policy, 60, [2])
    np.testing.assert_array_equal(one.arms, two.arms)
    np.testing.assert_array_equal(one.rewards, two.rewards)
    np.testing.assert_array_equal(one.arms[2], alone.arms[0])
    assert not np.array_equal(one.arms[0], one.arms[1]), "two seeds draw different runs"


def test_policies_meet_the_same_rewards():
    bandit = Bandit(np.array([0.4, 0.6]))
    ucb, greedy = run_bandit(bandit, "ucb1", 40, [7]), run_bandit(bandit, "epsilon_greedy", 40, [7])
    uniform = np.random.default_rng(7).random((40, 2))
    for run in (ucb, greedy):
        np.testing.assert_array_equal(run.rewards[0], (uniform[np.arange(40), run.arms[0]] < bandit.means[run.arms[0]]))


def test_regret_bound_by_hand():
    means = [0.9, 0.6, 0.5]
    bound = ucb1_regret_bound(means, 1000)
    assert float(bound) == pytest.approx(8 * math.log(1000) * (1 / 0.3 + 1 / 0.4) + (1 + math.pi**2 / 3) * 0.7)


def test_ucb1_regret_stays_below_auers_bound():
    """Theorem 1 of Auer et al. (2002) on a small instance, over 200 seeds; a uniform policy's regret, far above
    the bound, shows that the bound can fail."""
    bandit = Bandit(np.array([0.9, 0.5, 0.2]))
    horizon = 3000
    run = run_bandit(bandit, "ucb1", horizon, 200)
    mean_regret = run.regret().mean(axis=0)
    steps = np.array([100, 300, 1000, 3000])
    bound = ucb1_regret_bound(bandit.means, steps)
    assert (mean_regret[steps - 1] < bound).all(), f"UCB1's mean regret {mean_regret[steps - 1]} against {bound}"
    uniform_regret = horizon * bandit.gaps.mean()
    assert uniform_regret > 4 * bound[-1], "the instance is one where the bound says something"


def test_thompson_and_ucb_beat_uniform_on_gaussian_arms():
    bandit = Bandit(np.array([1.0, 0.0, -0.5]), kind="gaussian")
    for policy in ("ucb1", "thompson"):
        regret = run_bandit(bandit, policy, 500, 50).regret()[:, -1].mean()
        assert regret < 0.2 * 500 * bandit.gaps.mean(), f"{policy}: regret {regret}"


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: Bandit(np.array([0.5])), "at least 2 arms"),
        (lambda: Bandit(np.array([0.5, 1.5])), "in \\[0, 1\\]"),
        (lambda: Bandit(np.array([0.5, np.nan])), "NaN"),
        (lambda: Bandit(np.array([0.5, 0.1]), kind="poisson"), "kind must be"),
        (lambda: Bandit(np.array([0.5, 0.1]), kind="gaussian", noise=0.0), "noise must be"),
        (lambda: run_bandit(Bandit(np.array([0.5, 0.1])), "softmax", 10, 2), "unknown policy"),
        (lambda: run_bandit(Bandit(np.array([0.5, 0.1])), "ucb1", 0, 2), "horizon"),
        (lambda: run_bandit(Bandit(np.array([0.5, 0.1])), "epsilon_greedy", 10, 2, epsilon=1.5), "epsilon"),
        (lambda: run_bandit(Bandit(np.array([0.5, 0.1])), "ucb1", 10, []), "no seeds"),
        (lambda: run_bandit(Bandit(np.array([0.5, 0.1])), "ucb1", 10, [1, 1]), "seeds repeat"),
        (lambda: ucb1_index(np.zeros(2), np.array([1.0, -1.0]), 2), "counts must"),
        (lambda: ucb1_index(np.zeros(2), np.zeros(3), 2), "shape"),
        (lambda: beta_posterior(-1, 0), ">= 0"),
        (lambda: beta_posterior(1, 0, prior_a=0.0), "prior"),
        (lambda: gaussian_posterior(0.0, 1, noise=-1.0), "noise"),
        (lambda: ucb1_regret_bound([0.5, 0.5], 10), "gap"),
        (lambda: ucb1_regret_bound([0.5, 0.1], 0), "pulls"),
    ],
)
def test_bad_input_is_refused_with_a_clear_error(make, message):
    with pytest.raises(ValueError, match=message):
        make()
