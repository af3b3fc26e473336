"""The intrinsic-motivation families of the toy world (minimm.toy_families, chapter 9): each family's reward
against values worked by hand, the Dirichlet formulas against their general forms, seeded runs, and errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import digamma, gammaln

from minimm import toy
from minimm import toy_families as tf
from minimm.analysis.statistics import bootstrap_ci

WORLD = toy.make_world("rooms_tv")
SETTINGS = tf.FamilySettings()
# a step onto the TV from its left neighbour, the screen showing channel 5
LEFT_OF_TV, RIGHT = WORLD.tv - 1, toy.ACTION_NAMES.index("right")
# a step right from the start, an ordinary cell
START = WORLD.start


def step(family: tf.Family, cell: int, action: int, screen: int = 0) -> float:
    s, a = np.array([cell]), np.array([action])
    return float(family.pay(s, a, WORLD.next_cell[s, a], np.array([screen]))[0])


def fresh(name: str, seeds=(0,), settings: tf.FamilySettings = SETTINGS) -> tf.Family:
    return tf.make_family(name, WORLD, seeds, settings)


def dirichlet_kl(a: np.ndarray, b: np.ndarray) -> float:
    """KL(Dir(a) ‖ Dir(b)) in its general closed form (chapter 9.3)."""
    a0, b0 = a.sum(), b.sum()
    return float(
        gammaln(a0) - gammaln(a).sum() - gammaln(b0) + gammaln(b).sum() + ((a - b) * (digamma(a) - digamma(a0))).sum()
    )


def test_none_pays_nothing():
    assert step(fresh("none"), START, RIGHT) == 0.0


def test_count_pays_one_over_root_visits_of_the_observation():
    f = fresh("count")
    assert step(f, LEFT_OF_TV, RIGHT, 5) == 1.0
    assert step(f, LEFT_OF_TV, RIGHT, 5) == pytest.approx(1 / math.sqrt(2))
    assert step(f, LEFT_OF_TV, RIGHT, 2) == 1.0, "another screen value is another observation"
    assert step(f, WORLD.tv, toy.ACTION_NAMES.index("stay"), 5) == pytest.approx(1 / math.sqrt(3))


def test_pseudo_count_by_hand():
    f = fresh("pseudo_count")
    p, (h, w, k) = 0.1, (WORLD.height, WORLD.width, WORLD.channels + 1)
    rho = (p / (p * h)) * (p / (p * w)) * (p / (p * k))  # every factor 1/size before any data
    rho2 = (1 + p) / (1 + p * h) * (1 + p) / (1 + p * w) * (1 + p) / (1 + p * k)
    n_hat = rho * (1 - rho2) / (rho2 - rho)
    assert step(f, LEFT_OF_TV, RIGHT, 5) == pytest.approx(1 / math.sqrt(n_hat + 1), rel=1e-12)
    # the same cell's row again, another column: the density model generalises, so the pseudo-count is above 0
    row_tv, col_tv = (int(x) for x in WORLD.coords(WORLD.tv))
    rho = (1 + p) / (1 + p * h) * p / (1 + p * w) * p / (1 + p * k)  # row seen once, column and screen never
    rho2 = (2 + p) / (2 + p * h) * (1 + p) / (2 + p * w) * (1 + p) / (2 + p * k)
    n_hat = rho * (1 - rho2) / (rho2 - rho)
    assert WORLD.coords(WORLD.tv + 1) == (row_tv, col_tv + 1)
    got = step(f, WORLD.tv, RIGHT, 0)  # to the TV's right neighbour: row seen, column and "off" screen new
    assert got == pytest.approx(1 / math.sqrt(n_hat + 1), rel=1e-12)


def test_pseudo_count_formula_and_its_errors():
    assert float(tf.pseudo_count(0.25, 0.5)) == pytest.approx(0.25 * 0.5 / 0.25)
    with pytest.raises(ValueError, match="before < after"):
        tf.pseudo_count(0.5, 0.5)


def test_error_surprise_and_gate_by_hand():
    row, col = (int(x) for x in WORLD.coords(LEFT_OF_TV))
    e = ((np.array([row, col + 1, 5 / 7]) - np.array([row, col, 0.0])) ** 2).mean()  # "nothing moves" predicted
    e_hat = SETTINGS.mc_init
    surprise = e / e_hat + e_hat / e - 2
    assert step(fresh("error"), LEFT_OF_TV, RIGHT, 5) == pytest.approx(math.tanh(e), abs=1e-15)
    assert step(fresh("surprise"), LEFT_OF_TV, RIGHT, 5) == pytest.approx(math.tanh(surprise), abs=1e-12)
    assert step(fresh("gate"), LEFT_OF_TV, RIGHT, 5) == pytest.approx(max(math.tanh(e), math.tanh(surprise)))
    # second visit, screen 5 again: the prediction moved half-way, e' = e / 4; the estimate moved half-way to e
    f = fresh("surprise")
    step(f, LEFT_OF_TV, RIGHT, 5)
    e2, e_hat2 = e / 4, e_hat + 0.5 * (e - e_hat)
    expected = math.tanh(e2 / e_hat2 + e_hat2 / e2 - 2) if abs(e2 - e_hat2) > SETTINGS.sigma else 0.0
    assert step(f, LEFT_OF_TV, RIGHT, 5) == pytest.approx(expected, abs=1e-12)


def test_learning_progress_by_hand():
    f = fresh("learning_progress")
    big = 1 / 3  # a move right from the start against "nothing moves": one coordinate off by 1, of three
    errors = [big / 4**k for k in range(5)]
    paid = [step(f, START, RIGHT) for _ in range(5)]
    assert paid[:3] == [0.0, 0.0, 0.0], "no progress before two windows of two visits"
    assert paid[3] == pytest.approx((errors[0] + errors[1]) / 2 - (errors[2] + errors[3]) / 2, abs=1e-15)
    assert paid[4] == pytest.approx((errors[1] + errors[2]) / 2 - (errors[3] + errors[4]) / 2, abs=1e-15)


def test_surprisal_bayesian_surprise_and_information_gain_pay_one_when_untried():
    for name in ("surprisal", "bayesian_surprise", "information_gain"):
        assert step(fresh(name), LEFT_OF_TV, RIGHT, 5) == pytest.approx(1.0, abs=1e-12), name


def test_bayesian_surprise_and_information_gain_second_visit_by_hand():
    n_obs, p = WORLD.n_observations, SETTINGS.prior
    prior = np.full(n_obs, p)
    o = int(toy.observation_id(WORLD, np.array(WORLD.tv), np.array(5)))
    once = prior.copy()
    once[o] += 1
    untried_kl = dirichlet_kl(once, prior)
    twice = once.copy()
    twice[o] += 1
    f = fresh("bayesian_surprise")
    step(f, LEFT_OF_TV, RIGHT, 5)
    assert step(f, LEFT_OF_TV, RIGHT, 5) == pytest.approx(dirichlet_kl(twice, once) / untried_kl, rel=1e-10)
    # information gain of the second visit, before its outcome: the expected KL under the prediction once / once.sum()
    pred = once / once.sum()
    expected = sum(pred[j] * dirichlet_kl(once + np.eye(n_obs)[j], once) for j in range(n_obs))
    untried = sum((1 / n_obs) * dirichlet_kl(prior + np.eye(n_obs)[j], prior) for j in range(n_obs))
    g = fresh("information_gain")
    step(g, LEFT_OF_TV, RIGHT, 5)
    assert step(g, LEFT_OF_TV, RIGHT, 2) == pytest.approx(expected / untried, rel=1e-10)


def test_dirichlet_formulas_against_their_general_forms():
    rng = np.random.default_rng(0)
    counts = rng.integers(0, 5, 6).astype(float)
    alpha = counts + 0.3
    for o in range(6):
        got = tf.dirichlet_surprise(counts[o], counts.sum(), 6, 0.3)
        assert float(got) == pytest.approx(dirichlet_kl(alpha + np.eye(6)[o], alpha), rel=1e-10)
    p = alpha / alpha.sum()
    entropy_form = -(p * np.log(p)).sum() - (digamma(alpha.sum() + 1) - (p * digamma(alpha + 1)).sum())
    assert float(tf.dirichlet_information_gain(counts, 0.3)) == pytest.approx(entropy_form, rel=1e-10)
    with pytest.raises(ValueError, match="count_next <= count_total"):
        tf.dirichlet_surprise(3.0, 2.0, 6, 0.3)
    with pytest.raises(ValueError, match="prior"):
        tf.dirichlet_information_gain(counts, 0.0)


def test_rnd_by_hand():
    f = fresh("rnd", seeds=(4,))
    o = int(toy.observation_id(WORLD, np.array(WORLD.tv), np.array(5)))
    target = np.random.default_rng([4, 2]).standard_normal((WORLD.n_observations, SETTINGS.rnd_dim))[o]
    assert step(f, LEFT_OF_TV, RIGHT, 5) == pytest.approx((target**2).mean(), abs=1e-15)
    # the predictor moved half-way: the error is a quarter
    assert step(f, LEFT_OF_TV, RIGHT, 5) == pytest.approx((target**2).mean() / 4, abs=1e-15)


def test_icm_first_step_by_hand():
    f = fresh("icm", seeds=(3,))
    w = np.random.default_rng([3, 2]).normal(0.0, 0.5, (SETTINGS.icm_dim, 3))
    row, col = (int(x) for x in WORLD.coords(LEFT_OF_TV))
    x, x2 = np.array([row, col, 0.0]), np.array([row, col + 1, 5 / 7])
    assert step(f, LEFT_OF_TV, RIGHT, 5) == pytest.approx(math.tanh(((w @ x2 - w @ x) ** 2).mean()), abs=1e-12)


def test_icm_encoder_forgets_the_screen():
    """The inverse model gives the encoder no reason to keep the screen: trained on TV steps and moves,
    the encoder's weight on the screen shrinks against its weights on the position."""
    f = fresh("icm", seeds=(0,))
    rng = np.random.default_rng(1)
    start_screen = np.abs(f.encoder[0][:, 2]).sum()
    for _ in range(3000):
        s = int(rng.choice(np.flatnonzero(WORLD.free)))
        step(f, s, int(rng.integers(5)), int(rng.integers(WORLD.channels)))
    w = f.encoder[0]
    assert np.abs(w[:, 2]).sum() < 0.2 * start_screen
    assert np.abs(w[:, 2]).sum() < 0.1 * np.abs(w[:, :2]).sum()


def test_empowerment_reward_and_map():
    f = fresh("empowerment")
    emp = tf.empowerment_map(WORLD, 3)
    assert emp[WORLD.start] == math.log2(10), "three steps from the corner reach the 10 cells with row + col <= 3"
    down = toy.ACTION_NAMES.index("down")
    assert step(f, START, down) == pytest.approx(emp[WORLD.next_cell[START, down]] / emp.max())
    np.testing.assert_array_equal(emp, tf.empowerment_map(toy.make_world("rooms"), 3))
    with pytest.raises(ValueError, match="n must be"):
        tf.empowerment_map(WORLD, 0)


def test_families_are_vectorised_without_cross_talk():
    for name in tf.FAMILIES:
        both = tf.make_family(name, WORLD, (0, 1))
        one = tf.make_family(name, WORLD, (1,))
        s, a = np.array([LEFT_OF_TV, START]), np.array([RIGHT, RIGHT])
        for screen in (5, 5, 3):
            paired = both.pay(s, a, WORLD.next_cell[s, a], np.array([screen, screen]))
            alone = one.pay(s[1:], a[1:], WORLD.next_cell[s[1:], a[1:]], np.array([screen]))
            assert paired[1] == pytest.approx(alone[0], abs=1e-15), name


def test_runs_are_seeded_and_paired():
    cfg = tf.FamilySettings(steps=150)
    for name in ("surprise", "rnd", "icm"):
        one = tf.explore_family("rooms_tv", name, [0, 1, 2], cfg)
        two = tf.explore_family("rooms_tv", name, [0, 1, 2], cfg)
        alone = tf.explore_family("rooms_tv", name, [2], cfg)
        np.testing.assert_array_equal(one.cells, two.cells)
        np.testing.assert_array_equal(one.intrinsic, two.intrinsic)
        np.testing.assert_array_equal(one.cells[2], alone.cells[0])
    for name in ("none", "empowerment"):  # rewards blind to the screen walk the same steps in both worlds
        np.testing.assert_array_equal(
            tf.explore_family("rooms", name, 5, cfg).cells, tf.explore_family("rooms_tv", name, 5, cfg).cells
        )


def test_the_learner_goes_to_untried_pairs():
    """With no reward the learner's optimism alone explores systematically: it visits every free cell of the
    rooms long before a random walk would."""
    run = tf.explore_family("rooms", "none", 5, tf.FamilySettings(steps=1500))
    assert (run.coverage[:, -1] == 1.0).all()
    walk = toy.explore("rooms", "none", 5, toy.ExplorationSettings(steps=1500))
    assert walk.coverage[:, -1].mean() < 0.9


def test_family_table_has_a_row_per_family():
    cfg = tf.FamilySettings(steps=60)
    names = ("none", "count")
    runs = {(w, n): tf.explore_family(w, n, 4, cfg) for w in ("rooms", "rooms_tv") for n in names}
    table = tf.family_table(runs, bootstrap_ci, names)
    lines = table.splitlines()
    assert len(lines) == 2 + len(names) and lines[2].startswith("| none |") and lines[3].startswith("| count |")
    assert all(line.count("|") == 8 for line in lines)
    summary = tf.family_summary(runs["rooms", "count"], runs["rooms_tv", "count"])
    assert summary["goal"].max() <= 60, "a run that never reaches the goal counts as the run's length"
    with pytest.raises(ValueError, match="one family"):
        tf.family_summary(runs["rooms", "none"], runs["rooms_tv", "count"])


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: tf.make_family("novelty", WORLD, (0,)), "unknown family"),
        (lambda: tf.explore_family("rooms", "count", []), "no seeds"),
        (lambda: tf.explore_family("rooms", "count", [1, 1]), "seeds repeat"),
        (lambda: tf.explore_family("hall", "count", 2), "unknown world"),
        (lambda: tf.FamilySettings(gamma=1.0), "gamma"),
        (lambda: tf.FamilySettings(window=0), "window"),
        (lambda: tf.FamilySettings(reward_rate=0.0), "reward_rate"),
        (lambda: tf.FamilySettings(epsilon=float("nan")), "NaN"),
        (lambda: tf.FamilySettings(prior=0.0), "prior"),
    ],
)
def test_bad_input_is_refused_with_a_clear_error(make, message):
    with pytest.raises(ValueError, match=message):
        make()
