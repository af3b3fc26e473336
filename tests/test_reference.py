"""The plain agent of minimm.agent.reference beside PopulationAgent: same seed, same states, same numbers.

Both see the same Mountain Car episodes (float64, not compiled): at every step each agent of the population
and its reference agent choose their own actions in the same state, the environment steps with the
population's, and each agent stores the transition with its own action. The reference draws every random
number from its seed as the library does, so nothing is handed over but the states and rewards: the
actions, the intrinsic rewards and in the end every parameter must agree to 1e-10.
"""

import numpy as np
import pytest
import torch

from minimm.agent.population import PopulationAgent
from minimm.agent.reference import ReferenceAgent
from minimm.core.networks import layers
from minimm.core.rng import environment_seeds
from minimm.envs import make_population_env
from minimm.presets import preset

# Every path of the update is taken within 500 steps: four episode ends (noise resets, terminal transitions),
# 436 updates, and a modules' buffer of 300 (test_replay_training_with_its_own_buffer) that wraps around.
STEPS = 500
LIMIT = 125  # episodes of 125 steps: four noise resets and terminal transitions in STEPS
TOL = 1e-10


def run_side_by_side(configs, steps=STEPS):
    population = PopulationAgent(configs, 2, 1)
    references = [ReferenceAgent(c, 2, 1) for c in configs]
    env = make_population_env("mountaincar", [environment_seeds(c.seed)[0] for c in configs], max_episode_steps=LIMIT)
    idx = np.arange(len(configs))
    obs = np.stack([env.reset(int(i)) for i in idx]).astype(np.float64)
    ends = 0
    for _ in range(steps):
        action = population.act(obs, idx)
        next_obs, reward, terminated, truncated = env.step(action, idx)
        next_obs = next_obs.astype(np.float64)
        done = terminated | truncated
        info = population.observe(idx, obs, action, reward, next_obs, done.astype(np.float64))
        for i, ref in enumerate(references):
            own = ref.act(obs[i])
            np.testing.assert_allclose(own, action[i], rtol=0, atol=TOL)
            r_i = ref.observe(obs[i], own, float(reward[i]), next_obs[i], bool(done[i]))
            assert r_i == pytest.approx(info["intrinsic"][i], rel=0, abs=TOL)
        obs = next_obs
        for i in np.flatnonzero(done):
            obs[i] = env.reset(int(i))
            population.reset_noise(int(i))
            references[i].reset_noise()
            ends += 1
    assert ends >= steps // LIMIT
    return population, references


def assert_same_parameters(population, i, ref, names):
    for name in names:
        pieces = layers(population.nets[name][i : i + 1], population.specs[name.removesuffix("_target")])
        module = getattr(ref, name)
        for k, layer in enumerate(module.layers):
            torch.testing.assert_close(layer.weight.detach(), pieces[f"w{k}"][0].T, rtol=0, atol=TOL)
            torch.testing.assert_close(layer.bias.detach(), pieces[f"b{k}"][0, 0], rtol=0, atol=TOL)


DDPG = ("actor", "critic", "actor_target", "critic_target")
FAST = dict(dtype="float64", compile=False, max_episode_steps=LIMIT)


@pytest.mark.parametrize(
    "kind, policy", [("baseline", "signed"), ("gated", "clamp"), ("meta_critic", "zero"), ("meta_critic", "clamp")]
)
def test_one_agent_alone(kind, policy):
    """Alone, under each policy of eq. 5 for a negative estimate (the pure meta-critic agent tells all three
    apart; a lone baseline trains no module)."""
    population, (ref,) = run_side_by_side([preset("mountaincar", kind, seed=3, negative_estimate=policy, **FAST)])
    assert population.updates[0] == STEPS - 64
    assert_same_parameters(population, 0, ref, DDPG if kind == "baseline" else DDPG + ("fm", "mc"))


@pytest.mark.parametrize(
    "kind, overrides",
    [
        ("baseline", dict(replay_sampling="distinct")),
        ("gated", dict(era="2020-04-10", actor_hidden=(40, 30), critic_hidden=(40, 30), replay_sampling="distinct")),
    ],
)
def test_minibatches_without_replacement_and_the_april_2020_gate(kind, overrides):
    """Minibatches of distinct rows (the reference's plain loop against the vectorised shuffle), and the April
    2020 gate max(tanh(e), exp(|e - ẽ|) - 1) (its networks made small to keep the test short)."""
    population, (ref,) = run_side_by_side([preset("mountaincar", kind, seed=5, **FAST, **overrides)])
    assert_same_parameters(population, 0, ref, DDPG if kind == "baseline" else DDPG + ("fm", "mc"))


def test_three_agents_of_a_population():
    """Each agent of a mixed population is the reference agent of its kind and seed."""
    configs = [
        preset("mountaincar", kind, seed=s, **FAST) for s, kind in enumerate(["forward_model", "meta_critic", "gated"])
    ]
    population, references = run_side_by_side(configs)
    for i, ref in enumerate(references):
        assert_same_parameters(population, i, ref, DDPG + ("fm", "mc"))


def test_replay_training_with_its_own_buffer():
    """Half Cheetah's schedule: the modules learn from minibatches of a buffer of their own."""
    kw = dict(FAST, motivation_training="replay", motivation_buffer_size=300, motivation_batch_size=32)
    configs = [
        preset("mountaincar", kind, seed=s, **kw) for s, kind in enumerate(["forward_model", "meta_critic", "gated"])
    ]
    population, references = run_side_by_side(configs)
    assert len(references[0].motivation_buffer) == 300 and references[0].motivation_buffer is not references[0].buffer
    for i, ref in enumerate(references):
        assert_same_parameters(population, i, ref, DDPG + ("fm", "mc"))


def test_gated_under_zero_for_a_negative_estimate():
    """The gate with eq. 5 paying 0 where ẽ <= 0 (the April 2020 code's policy)."""
    population, (ref,) = run_side_by_side([preset("mountaincar", "gated", seed=4, negative_estimate="zero", **FAST)])
    assert_same_parameters(population, 0, ref, DDPG + ("fm", "mc"))


def test_lunar_lander_with_gaussian_noise():
    """Lunar Lander's preset: Gaussian noise, 8-dimensional states, 2 actions, its larger networks (made
    small to keep the test short); the environment steps with the population's actions, as above."""
    config = preset(
        "lunarlander",
        "gated",
        seed=2,
        dtype="float64",
        compile=False,
        max_episode_steps=100,
        actor_hidden=(16, 12),
        critic_hidden=(16, 12),
        fm_hidden=(16, 12),
        mc_hidden=(16, 12),
    )
    assert config.noise == "gaussian"
    population, ref = PopulationAgent([config], 8, 2), ReferenceAgent(config, 8, 2)
    env = make_population_env("lunarlander", [environment_seeds(config.seed)[0]], max_episode_steps=100)
    idx = np.zeros(1, dtype=np.int64)
    obs = env.reset(0)[None].astype(np.float64)
    for _ in range(300):
        action = population.act(obs, idx)
        next_obs, reward, terminated, truncated = env.step(action, idx)
        next_obs = next_obs.astype(np.float64)
        done = terminated | truncated
        info = population.observe(idx, obs, action, reward, next_obs, done.astype(np.float64))
        own = ref.act(obs[0])
        np.testing.assert_allclose(own, action[0], rtol=0, atol=TOL)
        assert ref.observe(obs[0], own, float(reward[0]), next_obs[0], bool(done[0])) == pytest.approx(
            info["intrinsic"][0], rel=0, abs=TOL
        )
        obs = next_obs
        if done[0]:
            obs[0] = env.reset(0)
            population.reset_noise(0)
            ref.reset_noise()
    env.close()
    assert population.updates[0] == 300 - 64
    assert_same_parameters(population, 0, ref, DDPG + ("fm", "mc"))


@pytest.mark.parametrize("kind", ["baseline", "gated"])
def test_the_reference_protocol_records_what_the_trainer_records(kind):
    """``train(config)``, the reference's plain loop of training and test episodes, gives the returns the
    trainer records for the same configuration."""
    from minimm.agent.reference import train
    from minimm.run.trainer import Trainer

    config = preset("mountaincar", kind, seed=1, episodes=3, **{**FAST, "max_episode_steps": 120})
    ours = train(config)
    with Trainer([config]) as trainer:
        (run,) = trainer.run()
    for key in ("train_return", "intrinsic_return", "test_return"):
        np.testing.assert_allclose(ours[key], run.records[key], rtol=0, atol=1e-8, err_msg=key)


def test_an_unknown_kind_is_an_error():
    from minimm.core.motivations import Gated, register, unregister

    @register
    class Renamed(Gated):
        name = "renamed_gate"

    try:
        with pytest.raises(ValueError, match="renamed_gate"):
            ReferenceAgent(preset("mountaincar", "renamed_gate", **FAST), 2, 1)
    finally:
        unregister("renamed_gate")
