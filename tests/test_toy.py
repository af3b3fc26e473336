"""The toy world (minimm.toy): the grid's dynamics, the paper's formulas in NumPy against hand-computed values
and against the torch functions of minimm.paper.formulas, the count bonus and surprisal, the exploration runs
(shapes, seeds, what the rewards do), and the RL bridge's exact values, TD(0) and Q-learning."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from minimm import toy
from minimm.paper import formulas as motivation
from minimm.toy import (
    ExplorationSettings,
    action_values,
    count_bonus,
    coverage_curve,
    explore,
    gated_reward,
    greedy_policy,
    make_world,
    observation_id,
    observe,
    policy_evaluation,
    prediction_error,
    q_learning,
    q_learning_target,
    surprisal,
    surprise_reward,
    td0,
    transition_model,
    uniform_policy,
    value_iteration,
    world_from_layout,
)

UP, RIGHT, DOWN, LEFT, STAY = range(5)
SHORT = ExplorationSettings(steps=300, episode_length=50)


# --- the world -------------------------------------------------------------------------------------------


def test_rooms_world_has_the_drawn_layout():
    w = make_world("rooms")
    assert (w.height, w.width, w.n_states, w.n_actions) == (11, 11, 121, 5)
    assert int(w.free.sum()) == 121 - 17  # 8 wall cells in column 5 and 9 in row 5
    assert (w.start, w.goal, w.tv) == (0, 120, -1)
    tv = make_world("rooms_tv")
    assert tv.tv == tv.cell(1, 3) and tv.n_observations == 121 + 8
    assert make_world("rooms_tv", channels=3).n_observations == 124


def test_moves_walls_edges_and_stay():
    w = make_world("rooms")
    assert w.next_cell[0, UP] == 0 and w.next_cell[0, LEFT] == 0, "off the grid: stay put"
    assert w.next_cell[0, RIGHT] == 1 and w.next_cell[0, DOWN] == w.cell(1, 0)
    assert w.next_cell[w.cell(0, 4), RIGHT] == w.cell(0, 4), "into a wall: stay put"
    assert w.next_cell[w.cell(2, 4), RIGHT] == w.cell(2, 5), "through the doorway"
    assert (w.next_cell[:, STAY] == np.arange(121)).all()
    assert w.free[w.next_cell[w.free]].all(), "no action leads into a wall"


def test_unknown_world_and_bad_layouts_are_named():
    with pytest.raises(ValueError, match=r"unknown world 'maze'; known worlds: corridor, rooms, rooms_tv"):
        make_world("maze")
    with pytest.raises(ValueError, match="different lengths"):
        world_from_layout(["S..", ".."])
    with pytest.raises(ValueError, match=r"unknown characters \['x'\]"):
        world_from_layout(["S.x"])
    with pytest.raises(ValueError, match="0 cells marked 'S'"):
        world_from_layout(["..."])
    with pytest.raises(ValueError, match="2 cells marked 'G'"):
        world_from_layout(["SGG"])
    with pytest.raises(ValueError, match="at least 2 channels"):
        make_world("rooms_tv", channels=1)
    with pytest.raises(ValueError, match="outside"):
        make_world("corridor").cell(1, 0)


def test_observations_show_the_screen_only_on_the_tv():
    w = make_world("rooms_tv", channels=5)
    cells = np.array([w.tv, w.tv, 0, w.cell(2, 7)])
    screens = np.array([4, 2, 3, 1])
    np.testing.assert_array_equal(observe(w, cells, screens), [[1, 3, 1.0], [1, 3, 0.5], [0, 0, 0], [2, 7, 0]])
    np.testing.assert_array_equal(observation_id(w, cells, screens), [121 + 4, 121 + 2, 0, w.cell(2, 7)])


# --- the paper's formulas in NumPy -----------------------------------------------------------------------


def test_prediction_error_hand_computed_and_checked():
    assert prediction_error([0.0, 0.0, 0.0], [1.0, 2.0, 2.0]) == pytest.approx(3.0)  # (1 + 4 + 4) / 3
    np.testing.assert_allclose(prediction_error(np.zeros((4, 2, 3)), np.ones((4, 2, 3))), np.ones((4, 2)))
    with pytest.raises(ValueError, match=r"predicted has shape \(2, 3\) but actual has shape \(2, 4\)"):
        prediction_error(np.zeros((2, 3)), np.zeros((2, 4)))
    with pytest.raises(ValueError, match="actual holds NaN"):
        prediction_error(np.zeros(3), np.array([0.0, np.nan, 0.0]))


def test_surprise_reward_hand_computed():
    assert surprise_reward(0.3, 0.1) == pytest.approx(3 + 1 / 3 - 2, rel=1e-12)  # |e - ẽ| = 0.2 > σ
    assert surprise_reward(0.105, 0.1) == 0.0  # |e - ẽ| = 0.005 < σ
    assert surprise_reward(0.105, 0.1, threshold="within") == pytest.approx(0.105 / 0.1 + 0.1 / 0.105 - 2)
    # ẽ < 0, "signed": -(e + |ẽ|)² / (e |ẽ|) = -(0.2)² / 0.01 = -4
    assert surprise_reward(0.1, -0.1) == pytest.approx(-4.0, rel=1e-12)
    assert surprise_reward(0.1, -0.1, negative_estimate="zero") == 0.0
    with pytest.raises(ValueError, match="threshold must be"):
        surprise_reward(0.1, 0.2, threshold="below")
    with pytest.raises(ValueError, match="negative_estimate must be"):
        surprise_reward(0.1, 0.2, negative_estimate="abs")
    with pytest.raises(ValueError, match="estimate holds NaN"):
        surprise_reward(0.1, np.nan)


def test_where_surprise_passes_the_gate_hand_computed():
    # e = 0.1, ẽ = 0.4: eq. 5 = 0.25 + 4 - 2 = 2.25, tanh 0.978 > tanh(0.1) = 0.0997: surprise passes
    # e = 0.5, ẽ = 0.45: eq. 5 = 1.1111 + 0.9 - 2 = 0.0111, tanh 0.0111 < tanh(0.5) = 0.462: the error passes
    # e = 0.2, ẽ = 0.205: |e - ẽ| = 0.005 < σ, eq. 5 pays 0: the error passes
    # e = 0.3, ẽ = -0.1: eq. 5 is negative ("signed"): the error passes; e = ẽ = 0: a tie, the error passes
    error, estimate = np.array([0.1, 0.5, 0.2, 0.3, 0.0]), np.array([0.4, 0.45, 0.205, -0.1, 0.0])
    assert toy.surprise_passes_gate(error, estimate).tolist() == [True, False, False, False, False]
    assert toy.surprise_passes_gate(0.1, 0.4, sigma=0.5).tolist() is False  # |e - ẽ| = 0.3 within σ = 0.5
    with pytest.raises(ValueError, match="negative_estimate"):
        toy.surprise_passes_gate(0.1, 0.4, negative_estimate="abs")


def test_gate_and_relatives_hand_computed():
    assert gated_reward(0.5, 2.0, eps_mc=0.5) == pytest.approx(max(math.tanh(0.5), 0.5 * math.tanh(2.0)))
    assert gated_reward(0.5, -3.0) == pytest.approx(math.tanh(0.5)), "a negative surprise never passes a positive e"
    np.testing.assert_allclose(count_bonus([1, 4, 100]), [1.0, 0.5, 0.1])
    with pytest.raises(ValueError, match="counts must be >= 1"):
        count_bonus([0, 1])
    assert surprisal(0, 0, 4, prior=1.0) == pytest.approx(math.log(4))  # untried: log n
    assert surprisal(3, 3, 4, prior=1.0) == pytest.approx(-math.log(4 / 7))  # (3 + 1) / (3 + 4)
    assert surprisal(0, 3, 4, prior=1.0) == pytest.approx(-math.log(1 / 7))
    with pytest.raises(ValueError, match="count_next <= count_total"):
        surprisal(4, 3, 4)
    with pytest.raises(ValueError, match="count_total holds NaN"):
        surprisal(1, np.nan, 4)


VALUES = [0.0, 1e-7, 1e-5, 1e-3, 0.009, 0.01, 0.011, 0.05, 0.3, 1.0, 7.0, 3e38]
ESTIMATES = VALUES + [-1e-7, -0.02, -1.0, -3e38]


@pytest.mark.parametrize("negative_estimate", ["signed", "zero", "clamp"])
@pytest.mark.parametrize("threshold", ["exceeds", "within"])
def test_numpy_formulas_equal_the_torch_ones(threshold, negative_estimate):
    e, e_hat = (x.ravel() for x in np.meshgrid(VALUES, ESTIMATES, indexing="ij"))
    ours = surprise_reward(e, e_hat, 0.01, threshold, toy.SURPRISE_FLOOR, negative_estimate)
    theirs = motivation.surprise_reward(
        torch.from_numpy(e), torch.from_numpy(e_hat), 0.01, threshold, motivation.SURPRISE_FLOOR, negative_estimate
    ).numpy()
    np.testing.assert_array_equal(ours, theirs)
    assert np.isfinite(ours).all()
    # tanh may differ in the last bit between NumPy's and torch's maths libraries
    np.testing.assert_allclose(
        gated_reward(e, ours, 1.0, 0.5),
        motivation.gated_reward(torch.from_numpy(e), torch.from_numpy(ours), 1.0, 0.5).numpy(),
        rtol=1e-15,
        atol=0,
    )
    a = np.random.default_rng(0).normal(size=(6, 5, 3))
    b = a[::-1].copy()
    np.testing.assert_allclose(
        prediction_error(a, b),
        motivation.prediction_error(torch.from_numpy(a), torch.from_numpy(b)).numpy(),
        rtol=1e-15,
        atol=0,
    )
    assert toy.SURPRISE_FLOOR == motivation.SURPRISE_FLOOR


# --- exploration -----------------------------------------------------------------------------------------


def test_explore_shapes_and_ranges():
    run = explore("rooms_tv", "gate", 3, SHORT)
    assert run.seeds == (0, 1, 2)
    for name in ("cells", "coverage", "intrinsic", "error", "estimate"):
        assert getattr(run, name).shape == (3, 300), name
    assert (np.diff(run.coverage, axis=1) >= 0).all() and (run.coverage <= 1).all()
    assert run.coverage[:, 0].min() >= 1 / 104
    assert run.world.free[run.cells].all()
    assert ((run.intrinsic >= -1) & (run.intrinsic <= 1)).all(), "the gate's tanh keeps it in [-1, 1]"
    assert np.isfinite(run.error).all() and np.isfinite(run.estimate).all()
    assert np.isnan(explore("rooms", "count", 2, SHORT).error).all(), "counts train no forward model"
    surprisal_run = explore("rooms_tv", "surprisal", 2, SHORT)
    np.testing.assert_allclose(
        surprisal_run.intrinsic[:, 0], 1.0, err_msg="surprisal is divided by that of an untried pair"
    )
    assert run.tv_share().shape == (3,) and (explore("rooms", "gate", 2, SHORT).tv_share() == 0).all()


def test_coverage_curve_recomputes_the_runs_coverage():
    run = explore("rooms", "count", 4, SHORT)
    np.testing.assert_array_equal(coverage_curve(run.cells, run.world), run.coverage)
    w = make_world("corridor")
    np.testing.assert_allclose(coverage_curve(np.array([0, 1, 1, 0, 2]), w), np.array([1, 2, 2, 2, 3]) / 5)


def test_seeds_give_identical_runs_whatever_else_runs():
    a = explore("rooms_tv", "surprise", [3, 7], SHORT)
    b = explore("rooms_tv", "surprise", [3, 7], SHORT)
    alone = explore("rooms_tv", "surprise", [7], SHORT)
    np.testing.assert_array_equal(a.cells, b.cells)
    np.testing.assert_array_equal(a.intrinsic, b.intrinsic)
    np.testing.assert_array_equal(a.cells[1], alone.cells[0])
    assert not np.array_equal(a.cells[0], a.cells[1]), "two seeds walk differently"


def test_bad_exploration_input_is_named():
    with pytest.raises(ValueError, match=r"unknown reward 'novelty'; known rewards: none, error"):
        explore("rooms", "novelty", 2)
    with pytest.raises(ValueError, match="unknown world 'maze'"):
        explore("maze", "count", 2)
    with pytest.raises(ValueError, match="seeds repeat"):
        explore("rooms", "count", [1, 1])
    with pytest.raises(ValueError, match="gamma must be in"):
        ExplorationSettings(gamma=1.0)
    with pytest.raises(ValueError, match="sigma is NaN"):
        ExplorationSettings(sigma=float("nan"))


def test_no_reward_is_a_random_walk_and_optimism_decides_what_a_bonus_does():
    plain = ExplorationSettings(steps=1000)
    optimistic = ExplorationSettings(steps=1000, optimism=1 / (1 - plain.gamma))
    walk = explore("rooms", "none", 10, plain)
    assert (walk.intrinsic == 0).all()
    # untried actions valued 0: the positive bonus makes the table repeat what it has tried
    assert explore("rooms", "count", 10, plain).coverage[:, -1].mean() < walk.coverage[:, -1].mean() - 0.2
    # untried actions valued above any return: the same bonus covers far more than the random walk
    assert explore("rooms", "count", 10, optimistic).coverage[:, -1].mean() > walk.coverage[:, -1].mean() + 0.2
    # with ε = 1 every reward is the same random walk: the random numbers are shared
    anyway = ExplorationSettings(steps=200, epsilon=1.0)
    np.testing.assert_array_equal(explore("rooms", "error", 3, anyway).cells, explore("rooms", "none", 3, anyway).cells)
    with pytest.raises(ValueError, match="optimism is NaN"):
        ExplorationSettings(optimism=float("nan"))


def test_noisy_tv_never_becomes_predictable():
    run = explore("rooms_tv", "error", 5, ExplorationSettings(steps=1500))
    on_tv = run.cells == run.world.tv
    assert on_tv.sum() > 100
    late = np.zeros_like(on_tv)
    late[:, 750:] = True
    # deterministic steps' errors die out; the TV's error stays near its floor, the screen's variance / 3
    assert run.error[on_tv & late].mean() > 0.02 > 100 * np.median(run.error[~on_tv & late])


# --- the RL bridge ---------------------------------------------------------------------------------------

GAMMA = 0.9


def test_corridor_values_by_hand():
    w = make_world("corridor")
    p, r, done = transition_model(w)
    assert p.shape == (5, 5, 5) and r[3, RIGHT] == 1.0 and done[3, RIGHT] and r.sum() == 1.0
    assert (p[4] == 0).all(), "the goal is terminal: no transition leaves it"
    right = np.zeros((5, 5))
    right[:, RIGHT] = 1.0
    # reward 1 on arriving: V(s) = γ^(steps to the goal - 1)
    np.testing.assert_allclose(policy_evaluation(w, right, GAMMA), [GAMMA**3, GAMMA**2, GAMMA, 1.0, 0.0])
    q_star, sweeps = value_iteration(w, GAMMA)
    np.testing.assert_allclose(q_star.max(axis=1), [GAMMA**3, GAMMA**2, GAMMA, 1.0, 0.0], atol=1e-12)
    assert sweeps < 100
    assert (greedy_policy(q_star)[:4].argmax(axis=1) == RIGHT).all()


def test_uniform_policy_solves_the_bellman_expectation_equation():
    w = make_world("rooms")
    pi = uniform_policy(w)
    v = policy_evaluation(w, pi, GAMMA)
    p, r, _ = transition_model(w)
    np.testing.assert_allclose(v, (pi * r).sum(1) + GAMMA * np.einsum("sa,sat,t->s", pi, p, v), atol=1e-12)
    # corridor, by hand: V(3) = 0.2 (1) + 0.2 γ V(2) + 0.6 γ V(3) holds for the solution
    vc = policy_evaluation("corridor", uniform_policy("corridor"), GAMMA)
    assert vc[3] == pytest.approx(0.2 + 0.2 * GAMMA * vc[2] + 0.6 * GAMMA * vc[3])
    assert vc[0] == pytest.approx(0.2 * GAMMA * vc[1] + 0.8 * GAMMA * vc[0])


def test_value_iteration_satisfies_the_optimality_equation():
    q_star, _ = value_iteration("rooms", GAMMA)
    np.testing.assert_allclose(action_values("rooms", q_star.max(axis=1), GAMMA), q_star, atol=1e-11)
    v_greedy = policy_evaluation("rooms", greedy_policy(q_star), GAMMA)
    np.testing.assert_allclose(v_greedy, q_star.max(axis=1), atol=1e-10)
    w = make_world("rooms")
    assert q_star[w.start].max() == pytest.approx(GAMMA ** (20 - 1)), "the shortest path from S to G has 20 steps"


def test_q_learning_target_hand_computed():
    next_q = np.array([[1.0, 3.0, 2.0], [5.0, 0.0, 0.0]])
    np.testing.assert_allclose(q_learning_target([1.0, 2.0], [0.0, 1.0], next_q, 0.5), [1 + 0.5 * 3, 2.0])
    with pytest.raises(ValueError, match="next_q holds NaN"):
        q_learning_target(1.0, 0.0, np.array([np.nan, 1.0]), 0.5)
    with pytest.raises(ValueError, match="gamma must be in"):
        q_learning_target(1.0, 0.0, np.array([0.0]), 1.5)


def test_bad_policy_is_named():
    with pytest.raises(ValueError, match=r"policy has shape \(5, 4\), expected"):
        policy_evaluation("corridor", np.full((5, 4), 0.25), GAMMA)
    with pytest.raises(ValueError, match="probability distribution"):
        policy_evaluation("corridor", np.full((5, 5), 0.5), GAMMA)
    with pytest.raises(ValueError, match="policy holds NaN"):
        policy_evaluation("corridor", np.full((5, 5), np.nan), GAMMA)


def test_td0_and_q_learning_converge_on_the_corridor_and_repeat():
    w = make_world("corridor")
    pi = uniform_policy(w)
    exact = policy_evaluation(w, pi, GAMMA)
    v = td0(w, pi, GAMMA, episodes=3000, learning_rate=0.02, seed=1)
    assert np.sqrt(((v - exact)[:4] ** 2).mean()) < 0.03
    np.testing.assert_array_equal(v, td0(w, pi, GAMMA, episodes=3000, learning_rate=0.02, seed=1))
    q = q_learning(w, GAMMA, episodes=300, seed=2)
    q_star, _ = value_iteration(w, GAMMA)
    np.testing.assert_allclose(q.max(axis=1), q_star.max(axis=1), atol=1e-3)
    np.testing.assert_array_equal(q, q_learning(w, GAMMA, episodes=300, seed=2))
