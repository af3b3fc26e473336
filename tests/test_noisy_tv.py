"""Mountain Car's noisy TV (``noisy_tv``): extra observation components of noise, uniform in [-1, 1], new at
every observation, from a stream of the environment's seed; the first two components are the plain
environment's; the state of the TV's stream is checkpointed; every module's shapes follow the option; and
the option off changes nothing."""

import numpy as np
import pytest

from minimm.agent.population import PopulationAgent
from minimm.config import Config
from minimm.envs import BatchedMountainCar, make_population_env, noisy_tv_generator
from minimm.presets import preset
from minimm.run.trainer import Trainer, train

SHORT = dict(episodes=2, max_episode_steps=80, compile=False)


def comparable(run):
    return {k: v for k, v in run.records.items() if k != "wall_time"}


def play(env, steps, seed=0):
    """Observations, rewards and flags of ``steps`` steps of random actions from a reset of every env."""
    g = np.random.default_rng(seed)
    obs = [np.stack([env.reset(i) for i in range(env.num_envs)])]
    rewards, flags = [], []
    for _ in range(steps):
        o, r, term, trunc = env.step(g.uniform(-1.5, 1.5, (env.num_envs, 1)).astype(np.float32))
        obs.append(o)
        rewards.append(r)
        flags.append((term, trunc))
    return np.stack(obs), np.stack(rewards), flags


# ---------------------------------------------------------------- the environment
def test_the_first_two_components_are_the_plain_cars_and_the_rest_bounded_noise():
    seeds = [0, 5, 11]
    plain, noisy = BatchedMountainCar(seeds, max_episode_steps=50), BatchedMountainCar(seeds, 50, noisy_tv=3)
    assert (plain.observation_dim, noisy.observation_dim) == (2, 5)
    o_plain, r_plain, f_plain = play(plain, 40)
    o_noisy, r_noisy, f_noisy = play(noisy, 40)
    assert o_noisy.dtype == np.float32 and o_noisy.shape == (41, 3, 5)
    np.testing.assert_array_equal(o_noisy[..., :2], o_plain)
    np.testing.assert_array_equal(r_noisy, r_plain)
    assert all((a == b).all() and (c == d).all() for (a, c), (b, d) in zip(f_noisy, f_plain))
    tv = o_noisy[..., 2:]
    assert tv.min() >= -1 and tv.max() <= 1 and tv.min() < -0.9 and tv.max() > 0.9
    assert len(np.unique(tv)) == tv.size  # new at every observation, in every dimension and env
    assert abs(tv.mean()) < 0.1 and abs(tv.var() - 1 / 3) < 0.05  # uniform: mean 0, variance 1/3


def test_the_noise_is_the_seeds_own_stream():
    env = BatchedMountainCar([4, 4, 9], noisy_tv=2)
    obs, _, _ = play(env, 5)
    np.testing.assert_array_equal(obs[:, 0, 2:], obs[:, 1, 2:])  # one seed, one stream (the actions differ)
    assert not np.array_equal(obs[:, 0, 2:], obs[:, 2, 2:])
    expected = noisy_tv_generator(4).uniform(-1.0, 1.0, (6, 2)).astype(np.float32)  # the reset's, then each step's
    np.testing.assert_array_equal(obs[:, 0, 2:], expected)
    again, _, _ = play(BatchedMountainCar([4, 4, 9], noisy_tv=2), 5)
    np.testing.assert_array_equal(again, obs)


def test_a_restored_state_continues_the_noise_and_the_car():
    env = BatchedMountainCar([1, 2], max_episode_steps=30, noisy_tv=2)
    play(env, 30)  # one whole episode each
    states = [env.get_state(i) for i in range(2)]
    assert all(set(s) == {"name", "seed", "has_reset", "rng_state", "tv_rng_state"} for s in states)
    after, _, _ = play(env, 20, seed=1)
    fresh = BatchedMountainCar([7, 8], max_episode_steps=30, noisy_tv=2)
    for i, s in enumerate(states):
        fresh.set_state(i, s)
    again, _, _ = play(fresh, 20, seed=1)
    np.testing.assert_array_equal(again, after)
    never = BatchedMountainCar([3], noisy_tv=1).get_state(0)
    assert never["tv_rng_state"] is None


def test_a_state_of_the_other_kind_of_car_is_refused():
    noisy, plain = BatchedMountainCar([0], noisy_tv=2), BatchedMountainCar([0])
    noisy.reset(0)
    plain.reset(0)
    with pytest.raises(ValueError, match="state is of a Mountain Car with a noisy TV; this one has noisy_tv=0"):
        plain.set_state(0, noisy.get_state(0))
    with pytest.raises(ValueError, match="state is of a Mountain Car without a noisy TV; this one has noisy_tv=2"):
        noisy.set_state(0, plain.get_state(0))
    with pytest.raises(ValueError, match=r"tv_rng_state'\] must be a dict exactly when"):
        noisy.set_state(0, {**noisy.get_state(0), "tv_rng_state": None})


def test_the_option_off_is_the_plain_environment():
    a, b = BatchedMountainCar([0, 3]), make_population_env("mountaincar", [0, 3], noisy_tv=0)
    np.testing.assert_array_equal(play(a, 60)[0], play(b, 60)[0])
    assert set(b.get_state(0)) == {"name", "seed", "has_reset", "rng_state"}
    assert Config.from_dict({k: v for k, v in preset("mountaincar").to_dict().items() if k != "noisy_tv"}).noisy_tv == 0


@pytest.mark.parametrize(
    "bad,match",
    [
        (dict(noisy_tv=-1), "noisy_tv must be >= 0, got -1"),
        (dict(noisy_tv=1.5), "noisy_tv must be an integer"),
    ],
)
def test_bad_noisy_tv_settings_give_clear_errors(bad, match):
    with pytest.raises(ValueError, match=match):
        preset("mountaincar", "gated", **bad)


def test_the_noisy_tv_is_mountain_cars_only():
    with pytest.raises(ValueError, match="noisy_tv is an option of Mountain Car only; lunarlander has none"):
        preset("lunarlander", "gated", noisy_tv=2)
    with pytest.raises(ValueError, match="noisy_tv is an option of Mountain Car only; lunarlander has none"):
        make_population_env("lunarlander", [0], noisy_tv=2)
    with pytest.raises(ValueError, match="noisy_tv must be a whole number of extra dimensions >= 0"):
        BatchedMountainCar([0], noisy_tv=-2)


# ---------------------------------------------------------------- the agents on it
def test_every_modules_shapes_follow_the_option():
    kinds = ["gated", "forward_model", "rnd", "icm", "count", "baseline"]
    configs = [preset("mountaincar", k, seed=i, noisy_tv=3, **SHORT) for i, k in enumerate(kinds)]
    with Trainer(configs) as trainer:
        runs = trainer.run()
        agent, d = trainer.agent, 2 + 3
        assert (trainer.env.observation_dim, trainer.test_env.observation_dim, agent.obs_dim) == (d, d, d)
        specs = agent.specs
        assert specs["actor"].in_dim == specs["critic"].in_dim == d
        assert (specs["fm"].in_dim, specs["fm"].out_dim, specs["mc"].in_dim) == (d + 1, d, d + 1)
        assert specs["rnd_target"].in_dim == specs["rnd_predictor"].in_dim == specs["icm_encoder"].in_dim == d
        k = configs[0].count_bits
        assert agent.nets["count_hash"].shape == (6, k * d) and agent.nets["count_moments"].shape == (6, 1 + 2 * d)
        assert agent.buffer.transitions(0)["next_obs"].shape[1] == d
    assert all(r.episodes == 2 for r in runs)


def test_a_seed_gives_the_same_run_and_the_tv_changes_it():
    def run(**kw):
        return comparable(train([preset("mountaincar", "forward_model", seed=2, **SHORT, **kw)])[0])

    noisy = run(noisy_tv=2)
    assert noisy == run(noisy_tv=2)
    assert noisy["intrinsic_return"] != run()["intrinsic_return"]
    assert run(noisy_tv=0) == run()


def test_a_resumed_run_with_the_tv_gives_the_uninterrupted_records(tmp_path):
    configs = [
        preset("mountaincar", k, seed=s, episodes=3, max_episode_steps=150, compile=False, noisy_tv=2)
        for k, s in (("count", 0), ("gated", 1))
    ]
    whole = train(configs, out=tmp_path / "whole")
    first = Trainer(configs, out=tmp_path / "cut")
    first.run(max_agent_steps=2 * 220)
    first.close()
    assert [r.episodes for r in first.runs] == [1, 1]
    resumed = Trainer(configs, out=tmp_path / "cut")
    for w, r in zip(whole, resumed.run()):
        assert comparable(w) == comparable(r)
    resumed.close()


def test_an_agent_built_for_the_plain_car_refuses_the_noisy_states():
    agent = PopulationAgent([preset("mountaincar", "gated", compile=False)], 2, 1)
    with pytest.raises(ValueError, match=r"obs has shape \(1, 4\), expected \(1, 2\)"):
        agent.act(np.zeros((1, 4), dtype=np.float32), [0])
