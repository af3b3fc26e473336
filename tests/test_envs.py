"""Tests of minimm.envs: gymnasium equivalence, episode ends, indices, state, errors."""

from __future__ import annotations

import math
import pickle

import gymnasium
import numpy as np
import pybullet
import pytest

from minimm.envs import (
    ENV_IDS,
    BatchedMountainCar,
    BulletHalfCheetah,
    GymPopulationEnv,
    PopulationEnv,
    make_env,
    make_population_env,
)

KNOWN = r"known names: 'halfcheetah', 'lunarlander', 'mountaincar'"


# ----------------------------------------------------------------------------- make_env
@pytest.mark.parametrize("name", sorted(ENV_IDS))
def test_make_env_constructs_and_steps(name: str) -> None:
    env = make_env(name)
    try:
        assert env.spec is not None and env.spec.id == ENV_IDS[name]
        obs, _ = env.reset(seed=0)
        assert obs.shape == env.observation_space.shape
        obs, reward, terminated, truncated, _ = env.step(np.zeros(env.action_space.shape, np.float32))
        assert obs.shape == env.observation_space.shape and np.isfinite(obs).all()
        assert np.isfinite(float(reward)) and not truncated
    finally:
        env.close()


@pytest.mark.parametrize("factory", [make_env, make_population_env, GymPopulationEnv])
def test_unknown_name_raises_with_known_names(factory) -> None:
    args = ("cartpole",) if factory is make_env else ("cartpole", [0])
    with pytest.raises(ValueError, match=r"unknown environment name 'cartpole'; " + KNOWN):
        factory(*args)


def test_make_population_env_types_and_sizes() -> None:
    mc = make_population_env("mountaincar", [0, 1, 2])
    assert isinstance(mc, BatchedMountainCar) and isinstance(mc, PopulationEnv)
    assert (mc.name, mc.num_envs, mc.observation_dim, mc.action_dim, mc.max_episode_steps) == (
        "mountaincar",
        3,
        2,
        1,
        999,
    )
    ll = make_population_env("lunarlander", [0, 1])
    assert isinstance(ll, GymPopulationEnv)
    assert (ll.num_envs, ll.observation_dim, ll.action_dim, ll.max_episode_steps) == (2, 8, 2, 1000)
    ll.close()
    hc = make_population_env("halfcheetah", [0])
    assert isinstance(hc, BulletHalfCheetah) and isinstance(hc, GymPopulationEnv)
    assert (hc.num_envs, hc.observation_dim, hc.action_dim, hc.max_episode_steps) == (1, 26, 6, 1000)
    hc.close()


@pytest.mark.parametrize("seeds", [[], [0, -1], [0, 1.5], [True]])
def test_bad_seeds_raise(seeds) -> None:
    with pytest.raises(ValueError, match="seed"):
        BatchedMountainCar(seeds)


# ------------------------------------------------------------- Mountain Car bit-exactness
def _uniform_policy(obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(-2.0, 2.0, size=(len(obs), 1))  # half the actions out of [-1, 1]


def _bang_bang_policy(obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    # push along the velocity: reaches the goal; magnitudes in and out of range
    sign = np.where(obs[:, 1] >= 0.0, 1.0, -1.0)
    return (sign * rng.uniform(0.5, 1.5, size=len(obs)))[:, None]


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("policy", [_uniform_policy, _bang_bang_policy])
def test_batched_mountain_car_equals_gymnasium(policy, dtype) -> None:
    seeds = [0, 1, 2, 12345]
    batched = BatchedMountainCar(seeds)
    gym_envs = [make_env("mountaincar") for _ in seeds]
    rng = np.random.default_rng(7)
    obs = np.stack([batched.reset(i) for i in range(len(seeds))])
    ref = np.stack([env.reset(seed=s)[0] for env, s in zip(gym_envs, seeds, strict=True)])
    assert obs.dtype == np.float32 and np.array_equal(obs, ref)
    resets = terminations = truncations = out_of_range = 0
    for t in range(3000):
        actions = policy(obs, rng).astype(dtype)
        out_of_range += int((np.abs(actions) > 1.0).sum())
        obs, reward, terminated, truncated = batched.step(actions)
        results = [env.step(a) for env, a in zip(gym_envs, actions, strict=True)]
        assert obs.dtype == np.float32 and reward.dtype == np.float64
        assert np.array_equal(obs, np.stack([r[0] for r in results])), t
        assert np.array_equal(reward, np.array([r[1] for r in results])), t
        assert np.array_equal(terminated, np.array([r[2] for r in results])), t
        assert np.array_equal(truncated, np.array([r[3] for r in results])), t
        terminations += int(terminated.sum())
        truncations += int(truncated.sum())
        obs = obs.copy()
        for i in np.flatnonzero(terminated | truncated):
            obs[i] = batched.reset(int(i))
            assert np.array_equal(obs[i], gym_envs[i].reset()[0])  # continued RNG stream
            resets += 1
    assert resets >= 10 and out_of_range > 1000
    if policy is _bang_bang_policy:
        assert terminations >= 10
    else:
        assert truncations >= 8  # random actions never reach the goal


def _gym_step(ref, pos: float, vel: float, action: np.ndarray, fresh: bool):
    """One step of gymnasium's Mountain Car from a given state (float64 when fresh)."""
    ref.state = np.array([pos, 0]) if fresh else np.array([pos, vel], dtype=np.float32)
    return ref.step(action)[:3]


_F32_TARGETS = {  # float32 constants that a float32 result can land on exactly
    "velocity +max": np.float32(0.07),
    "velocity -max": np.float32(-0.07),
    "position goal": np.float32(0.45),
    "position wall": np.float32(-1.2),
    "position max": np.float32(0.6),
}


def _f32_velocity_change(pos: np.float32, a: float) -> np.float32:
    """force * power - 0.0025 * cos(3 * position) as it meets a float32 velocity."""
    cos_term = 0.0025 * math.cos(float(np.float32(3) * pos))
    if -1.0 <= a <= 1.0:  # a float32 action
        return np.float32(np.float32(a) * np.float32(0.0015) - np.float32(cos_term))
    return np.float32((0.0015 if a > 0 else -0.0015) - cos_term)  # Python-float force


def _landing_state(rng: np.random.Generator, dtype, target: str):
    """A non-fresh (position, velocity, action) whose step lands exactly on a target.

    Exercises the float32-versus-double comparisons with the limits, which random
    states practically never hit. The action is float32-typed in gymnasium's code:
    any float32 action, or an out-of-range float64 one (force is then a Python float).
    Returns None when the construction misses (the caller then keeps a random state).
    """
    goal = _F32_TARGETS[target]
    a = rng.uniform(-1, 1) if dtype == np.float32 else rng.choice([-1, 1]) * rng.uniform(1.01, 2)
    a = float(np.array(a, dtype=dtype))
    if target.startswith("velocity"):
        pos = np.float32(rng.uniform(-1.0, 0.3))
        vel = goal - _f32_velocity_change(pos, a)
        ok = abs(vel) <= np.float32(0.07) and vel + _f32_velocity_change(pos, a) == goal
    else:
        vel = np.float32(rng.uniform(0.005, 0.05) * (-1 if target == "position wall" else 1))
        pos = goal - vel
        for _ in range(4):  # the velocity change depends weakly on the position: iterate
            pos = goal - (vel + _f32_velocity_change(pos, a))
        ok = -1.2 <= pos <= 0.6 and pos + (vel + _f32_velocity_change(pos, a)) == goal
    return (float(pos), float(vel), np.array([a], dtype=dtype)) if ok else None


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_batched_mountain_car_single_steps_from_edge_states(dtype) -> None:
    """One step from states at and around the limits, fresh or not, batched as a mix.

    Writes the state into both implementations (private attributes) to reach branches a
    rollout rarely visits: velocity clipping, the left wall, the goal line, and results
    that land exactly on the float32 rounding of a limit.
    """
    rng = np.random.default_rng(3)
    n = 8
    batched = BatchedMountainCar(range(n))
    ref = make_env("mountaincar").unwrapped
    ref.reset(seed=0)
    edges_p = np.array([-1.2, -1.19999, -1.1, 0.44999, 0.45, 0.5999, 0.6])
    edges_v = np.array([-0.07, -0.0699, -0.069, 0.0, 0.069, 0.0699, 0.07])
    edges_a = np.array([-3.0, -1.0000001, -1.0, -0.5, 0.0, 0.5, 1.0, 1.0000001, 3.0])
    landings = [f"{t} {p}" for t in _F32_TARGETS for p in ("fast", "mixed")]
    seen = dict.fromkeys(["clip_v", "wall", "goal", *landings], 0)
    for it in range(400):
        # every other batch has no fresh env: float32 actions then take the fast path
        fresh = rng.random(n) < (0.3 if it % 2 else 0.0)
        pos = np.where(rng.random(n) < 0.5, rng.choice(edges_p, n), rng.uniform(-1.2, 0.6, n))
        vel = np.where(rng.random(n) < 0.5, rng.choice(edges_v, n), rng.uniform(-0.07, 0.07, n))
        vel[fresh] = 0.0  # a reset state has zero velocity
        actions = np.where(rng.random(n) < 0.5, rng.choice(edges_a, n), rng.uniform(-2, 2, n))
        actions = actions.astype(dtype)[:, None]
        landing = {}
        for i in np.flatnonzero(~fresh & (rng.random(n) < 0.5)).tolist():
            target = rng.choice(list(_F32_TARGETS))
            found = _landing_state(rng, dtype, target)
            if found is not None:
                pos[i], vel[i], actions[i] = found
                landing[i] = target
        pos32 = pos.astype(np.float32)
        batched._state[:] = np.stack([pos32, vel.astype(np.float32)], axis=1)
        batched._start_pos[:] = pos
        batched._fresh[:] = fresh
        batched._active[:] = True
        batched._elapsed[:] = 0
        obs, reward, terminated, _ = batched.step(actions)
        path = "mixed" if fresh.any() or dtype == np.float64 else "fast"
        for i in range(n):
            o, r, te = _gym_step(ref, pos[i] if fresh[i] else pos32[i], vel[i], actions[i], fresh[i])
            assert np.array_equal(obs[i], o), (i, pos[i], vel[i], actions[i], fresh[i])
            assert reward[i] == r and terminated[i] == te
            seen["clip_v"] += abs(float(o[1])) == np.float32(0.07)
            seen["wall"] += float(o[0]) == np.float32(-1.2)
            seen["goal"] += bool(te)
            if i in landing:
                seen[f"{landing[i]} {path}"] += 1
    if dtype == np.float64:  # float64 actions never take the fast path
        seen = {k: v for k, v in seen.items() if not k.endswith("fast")}
    assert all(v >= 10 for v in seen.values()), seen


# ------------------------------------------------------------ terminated versus truncated
def test_mountain_car_goal_terminates_with_bonus() -> None:
    env = BatchedMountainCar([5])
    obs = env.reset(0)
    for _ in range(999):
        a = np.array([[1.0 if obs[1] >= 0 else -1.0]], dtype=np.float32)
        o, reward, terminated, truncated = env.step(a)
        obs = o[0]
        if terminated[0] or truncated[0]:
            break
    assert terminated[0] and not truncated[0]
    assert obs[0] >= 0.45
    assert reward[0] == 100.0 - 0.1  # +100 at the goal minus 0.1 * 1.0 ** 2


def test_mountain_car_zero_action_truncates_at_999() -> None:
    env = BatchedMountainCar([0, 1])
    env.reset(0)
    env.reset(1)
    zero = np.zeros((2, 1), dtype=np.float32)
    for t in range(1, 1000):
        _, _, terminated, truncated = env.step(zero)
        assert not terminated.any()
        assert truncated.all() == (t == 999) and truncated.any() == (t == 999), t
    with pytest.raises(RuntimeError, match=r"cannot step env 0: it is done.*reset\(0\)"):
        env.step(zero)


def test_termination_on_last_step_sets_both_flags_like_gymnasium() -> None:
    batched = BatchedMountainCar([0])
    ref = make_env("mountaincar")
    batched.reset(0)
    ref.reset(seed=0)
    zero = np.zeros((1, 1), dtype=np.float32)
    for _ in range(998):
        batched.step(zero)
        ref.step(zero[0])
    near_goal = np.array([0.449, 0.05], dtype=np.float32)
    batched._state[0] = near_goal  # drive both to the goal exactly at step 999
    ref.unwrapped.state = near_goal.copy()  # type: ignore[attr-defined]  # gymnasium's MountainCarEnv
    _, reward, terminated, truncated = batched.step(zero + 1.0)
    _, r, te, tr, _ = ref.step(zero[0] + 1.0)
    assert (terminated[0], truncated[0], reward[0]) == (te, tr, r) == (True, True, 100.0 - 0.1)


@pytest.mark.parametrize("name", ["mountaincar", "lunarlander"])
def test_max_episode_steps_overrides_the_time_limit(name: str) -> None:
    env = make_population_env(name, [0, 1], max_episode_steps=7)
    # the gymnasium-backed twin made with gymnasium.make(..., max_episode_steps=7)
    twin = GymPopulationEnv(name, [0, 1], max_episode_steps=7)
    try:
        assert env.max_episode_steps == twin.max_episode_steps == 7
        for i in range(2):
            assert np.array_equal(env.reset(i), twin.reset(i))
        actions = np.full((2, env.action_dim), 0.25)
        for t in range(1, 8):
            got, want = env.step(actions), twin.step(actions)
            for g, w in zip(got, want, strict=True):
                assert np.array_equal(g, w)
            assert got[3].all() == (t == 7) and got[3].any() == (t == 7)
    finally:
        env.close()
        twin.close()
    with pytest.raises(ValueError, match="max_episode_steps is 0, expected >= 1"):
        make_population_env(name, [0], max_episode_steps=0)


def test_lunar_lander_zero_action_crashes() -> None:
    env = GymPopulationEnv("lunarlander", [0, 1])
    try:
        for i in range(2):
            env.reset(i)
        for i in range(2):
            for t in range(1, 1001):
                _, reward, terminated, truncated = env.step(np.zeros((1, 2)), np.array([i]))
                if terminated[0] or truncated[0]:
                    break
            # free fall without engines hits the ground with the hull long before 1000 steps
            assert terminated[0] and not truncated[0] and t < 200
            assert reward[0] == -100.0
    finally:
        env.close()


@pytest.mark.parametrize("population", [GymPopulationEnv, BulletHalfCheetah])
def test_half_cheetah_never_terminates_and_truncates_at_1000(population) -> None:
    env = GymPopulationEnv("halfcheetah", [0]) if population is GymPopulationEnv else BulletHalfCheetah([0])
    try:
        env.reset(0)
        action = np.full((1, 6), 0.5, dtype=np.float32)
        for t in range(1, 1001):
            _, reward, terminated, truncated = env.step(action)
            assert np.isfinite(reward[0])
            assert not terminated[0]  # HalfCheetahBulletEnv._isDone() is always False
            assert truncated[0] == (t == 1000), t
        with pytest.raises(RuntimeError, match="is done"):
            env.step(action)
    finally:
        env.close()


def test_bullet_half_cheetah_equals_the_stock_environment_bit_for_bit() -> None:
    """Whole episodes with random actions, in range and beyond it, float32 and float64, on all
    environments or a subset: observations, rewards and flags equal to pybullet_envs' own step,
    with every foot both touching the floor and not, and joints at their limits."""
    seeds = [3, 4]
    stock, ours = GymPopulationEnv("halfcheetah", seeds), BulletHalfCheetah(seeds)
    rng = np.random.default_rng(0)
    touching = np.zeros((2, 6), dtype=int)  # steps with each foot on the floor, per env
    at_limit = 0
    try:
        for episode, (scale, dtype) in enumerate([(0.5, np.float32), (2.0, np.float64)]):
            for i in range(2):
                assert np.array_equal(stock.reset(i), ours.reset(i)), (episode, i)
            steps = np.zeros(2, dtype=int)
            while (steps < 1000).any():  # a random subset of the unfinished envs at each step
                indices = np.flatnonzero((steps < 1000) & (rng.random(2) < 0.8))
                if not len(indices):
                    continue
                actions = (scale * rng.standard_normal((len(indices), 6))).astype(dtype)
                want, got = stock.step(actions, indices), ours.step(actions, indices)
                for name, w, g in zip(("obs", "reward", "terminated", "truncated"), want, got, strict=True):
                    assert w.dtype == g.dtype and np.array_equal(w, g), (episode, steps, name, w, g)
                steps[indices] += 1
                assert np.array_equal(want[3], steps[indices] == 1000)
                touching[indices] += want[0][:, -6:] == 1.0
                at_limit += int((np.abs(want[0][:, 8:20:2]) > 0.99).any())
        assert ((touching > 0) & (touching < 2000)).all(), touching
        assert at_limit > 0
    finally:
        stock.close()
        ours.close()


# -------------------------------------------------------------------------------- pybullet
def test_half_cheetahs_have_private_direct_clients_released_by_close() -> None:
    env = GymPopulationEnv("halfcheetah", [0, 1, 2])
    for i in range(3):
        env.reset(i)
    clients = [e.unwrapped.physicsClientId for e in env._envs]  # type: ignore[attr-defined]  # pybullet_envs
    assert len(set(clients)) == 3 and min(clients) >= 0
    for c in clients:
        info = pybullet.getConnectionInfo(physicsClientId=c)
        assert info["isConnected"] == 1 and info["connectionMethod"] == pybullet.DIRECT
    env.step(np.zeros((3, 6)))
    env.close()
    for c in clients:
        assert pybullet.getConnectionInfo(physicsClientId=c)["isConnected"] == 0
    with pytest.raises(RuntimeError, match="closed"):
        env.reset(0)


def test_half_cheetah_direct_client_behaves_like_plain_gymnasium_make() -> None:
    import pybullet_envs_gymnasium  # noqa: F401

    ours = make_env("halfcheetah")
    plain = gymnasium.make("HalfCheetahBulletEnv-v0")
    rng = np.random.default_rng(0)
    try:
        for seed in (4, None):  # the first episode and a later one
            assert np.array_equal(ours.reset(seed=seed)[0], plain.reset(seed=seed)[0])
            for _ in range(40):
                a = rng.uniform(-1, 1, 6).astype(np.float32)
                o1, r1, *_ = ours.step(a)
                o2, r2, *_ = plain.step(a)
                assert np.array_equal(o1, o2) and r1 == r2
    finally:
        ours.close()
        plain.close()


# --------------------------------------------------------------------------------- indices
@pytest.mark.parametrize("name", ["mountaincar", "lunarlander"])
def test_stepping_a_subset_leaves_the_others_untouched(name: str) -> None:
    seeds = [10, 11, 12, 13]
    subset = make_population_env(name, seeds)
    reference = make_population_env(name, seeds)
    rng = np.random.default_rng(1)
    try:
        for i in range(4):
            subset.reset(i)
            reference.reset(i)
        idx = np.array([2, 0])
        for _ in range(5):
            actions = rng.uniform(-1, 1, (2, subset.action_dim))
            got = subset.step(actions, idx)
            # the same actions, one env at a time: rows come back in the order of idx
            for k, i in enumerate(idx):
                want = reference.step(actions[k : k + 1], np.array([i]))
                for g, w in zip(got, want, strict=True):
                    assert np.array_equal(g[k], w[0])
        # envs 1 and 3 never moved: their first step equals a fresh population's
        fresh = make_population_env(name, seeds)
        for i in range(4):
            fresh.reset(i)
        actions = rng.uniform(-1, 1, (2, subset.action_dim))
        got = subset.step(actions, np.array([1, 3]))
        want = fresh.step(actions, np.array([1, 3]))
        for g, w in zip(got, want, strict=True):
            assert np.array_equal(g, w)
        fresh.close()
    finally:
        subset.close()
        reference.close()


# ---------------------------------------------------------------------- get_state/set_state
def _episode(env: PopulationEnv, index: int, max_steps: int, rng: np.random.Generator):
    """Reset env ``index`` and run until done or ``max_steps``; return obs and rewards."""
    observations = [env.reset(index)]
    rewards = []
    for _ in range(max_steps):
        action = rng.uniform(-1, 1, (1, env.action_dim)).astype(np.float32)
        obs, reward, terminated, truncated = env.step(action, np.array([index]))
        observations.append(obs[0])
        rewards.append(reward[0])
        if terminated[0] or truncated[0]:
            break
    return np.array(observations), np.array(rewards)


@pytest.mark.parametrize(
    ("name", "max_steps", "episodes"),
    [("mountaincar", 300, 3), ("lunarlander", 120, 2), ("halfcheetah", 30, 2)],
)
def test_state_restored_into_fresh_population_gives_identical_episodes(
    name: str, max_steps: int, episodes: int
) -> None:
    seeds = [21, 22]
    original = make_population_env(name, seeds)
    restored = make_population_env(name, [0, 0])  # other seeds, never reset
    try:
        for i in range(2):  # run a while; episodes cut at max_steps end by a reset
            for _ in range(2):
                _episode(original, i, max_steps, np.random.default_rng(i))
        states = pickle.loads(pickle.dumps([original.get_state(i) for i in range(2)]))
        for i in range(2):
            restored.set_state(i, states[i])
        for i in range(2):
            for e in range(episodes):
                want = _episode(original, i, max_steps, np.random.default_rng([i, e]))
                got = _episode(restored, i, max_steps, np.random.default_rng([i, e]))
                assert np.array_equal(want[0], got[0]) and np.array_equal(want[1], got[1]), (i, e)
    finally:
        original.close()
        restored.close()


@pytest.mark.parametrize("name", ["mountaincar", "halfcheetah"])
def test_state_before_first_reset_restores_first_episode_into_used_env(name: str) -> None:
    original = make_population_env(name, [5])
    used = make_population_env(name, [6])
    try:
        state = original.get_state(0)
        assert state["has_reset"] is False and state["rng_state"] is None and state["seed"] == 5
        _episode(used, 0, 20, np.random.default_rng(0))
        used.set_state(0, state)
        with pytest.raises(RuntimeError, match="cannot step env 0"):
            used.step(np.zeros((1, used.action_dim)))  # set_state leaves it at a boundary
        want = _episode(original, 0, 20, np.random.default_rng(1))
        got = _episode(used, 0, 20, np.random.default_rng(1))
        assert np.array_equal(want[0], got[0]) and np.array_equal(want[1], got[1])
    finally:
        original.close()
        used.close()


def test_set_state_rejects_foreign_or_malformed_state() -> None:
    mc = BatchedMountainCar([0])
    mc.reset(0)
    state = mc.get_state(0)
    assert set(state) == {"name", "seed", "has_reset", "rng_state"}
    with pytest.raises(ValueError, match=r"state is for env 'lunarlander', expected 'mountaincar'"):
        mc.set_state(0, {**state, "name": "lunarlander"})
    with pytest.raises(ValueError, match="state has keys"):
        mc.set_state(0, {"seed": 0})
    with pytest.raises(ValueError, match="rng_state"):
        mc.set_state(0, {**state, "rng_state": None})
    with pytest.raises(IndexError, match=r"index 1 out of range"):
        mc.get_state(1)


# ------------------------------------------------------------------------------- bad input
@pytest.fixture
def car() -> BatchedMountainCar:
    env = BatchedMountainCar([0, 1, 2, 3])
    for i in range(4):
        env.reset(i)
    return env


def test_wrong_actions_shape(car: BatchedMountainCar) -> None:
    with pytest.raises(ValueError, match=r"actions has shape \(4,\), expected \(4, 1\)"):
        car.step(np.zeros(4))
    with pytest.raises(ValueError, match=r"actions has shape \(4, 1\), expected \(2, 1\)"):
        car.step(np.zeros((4, 1)), np.array([0, 1]))


def test_wrong_actions_dtype(car: BatchedMountainCar) -> None:
    with pytest.raises(TypeError, match="expected float32 or float64"):
        car.step(np.zeros((4, 1), dtype=np.int64))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_action_names_the_env(car: BatchedMountainCar, bad: float) -> None:
    actions = np.zeros((2, 1), dtype=np.float32)
    actions[1, 0] = bad
    with pytest.raises(ValueError, match=r"actions\[1\] for env 3 is not finite"):
        car.step(actions, np.array([0, 3]))
    car.step(np.zeros((4, 1)))  # nothing was stepped by the failed call


@pytest.mark.parametrize(
    ("indices", "match"),
    [([0, 0], "duplicates"), ([4], "out of range"), ([-1], "out of range"), ([[0]], "1-D"), ([0.0], "dtype")],
)
def test_bad_indices(car: BatchedMountainCar, indices, match: str) -> None:
    n = np.asarray(indices).size
    with pytest.raises(ValueError, match=match):
        car.step(np.zeros((n, 1)), np.asarray(indices))


def test_step_before_reset() -> None:
    env = BatchedMountainCar([0, 1])
    env.reset(0)
    with pytest.raises(RuntimeError, match=r"cannot step env 1: it was never reset"):
        env.step(np.zeros((2, 1)))


def test_nan_observation_raises_floating_point_error() -> None:
    class NaNAtStep3(gymnasium.Wrapper):
        def reset(self, **kwargs):
            self.t = 0
            return self.env.reset(**kwargs)

        def step(self, action):
            obs, *rest = self.env.step(action)
            self.t += 1
            return (obs * np.nan if self.t == 3 else obs), *rest

    env = GymPopulationEnv("mountaincar", [0, 1])
    env._envs[1] = NaNAtStep3(env._envs[1])
    for i in range(2):
        env.reset(i)
    for _ in range(2):
        env.step(np.zeros((2, 1)))
    with pytest.raises(FloatingPointError, match=r"env 1 returned an observation with NaN at step 3"):
        env.step(np.zeros((2, 1)))
    with pytest.raises(RuntimeError, match="cannot step env 1"):
        env.step(np.zeros((1, 1)), np.array([1]))
    env.step(np.zeros((1, 1)), np.array([0]))  # the healthy env goes on
    env.close()


def test_place_puts_cars_at_chosen_states_like_gymnasium():
    import gymnasium

    from minimm.envs import BatchedMountainCar

    states = np.array([[-0.5, 0.01], [0.3, -0.02], [-1.1, -0.06]], dtype=np.float32)
    env = BatchedMountainCar(seeds=[0, 1, 2])
    for i in range(3):
        env.reset(i)
    env.place(states)
    actions = np.array([[0.3], [-1.5], [0.0]], dtype=np.float32)
    obs, reward, _, _ = env.step(actions)
    for i in range(3):
        ref = gymnasium.make("MountainCarContinuous-v0")
        ref.reset(seed=i)
        ref.unwrapped.state = states[i].copy()
        ref_obs, ref_reward, *_ = ref.step(actions[i])
        assert np.array_equal(obs[i], ref_obs) and reward[i] == ref_reward
    with pytest.raises(ValueError, match=r"states has shape \(2, 2\)"):
        env.place(states[:2])
    with pytest.raises(RuntimeError, match="never reset"):
        BatchedMountainCar(seeds=[0]).place(states[:1])
