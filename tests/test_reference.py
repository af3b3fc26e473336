"""The plain agent of minimm.reference beside PopulationAgent: same seed, same states, same numbers.

Both see the same Mountain Car episodes (float64, not compiled): at every step each agent of the population
and its reference agent choose their own actions in the same state, the environment steps with the
population's, and each agent stores the transition with its own action. The reference draws every random
number from its seed as the library does, so nothing is handed over but the states and rewards: the
actions, the intrinsic rewards and in the end every parameter must agree to 1e-10.
"""

import numpy as np
import pytest
import torch

from minimm.agents import PopulationAgent, environment_seeds
from minimm.config import preset
from minimm.envs import make_population_env
from minimm.networks import layers
from minimm.reference import ReferenceAgent

STEPS = 1_000
LIMIT = 250  # episodes of 250 steps: four noise resets and terminal transitions in STEPS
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
        pieces = layers(population.nets[name][i:i + 1], population.specs[name.removesuffix("_target")])
        module = getattr(ref, name)
        for k, layer in enumerate(module.layers):
            torch.testing.assert_close(layer.weight.detach(), pieces[f"w{k}"][0].T, rtol=0, atol=TOL)
            torch.testing.assert_close(layer.bias.detach(), pieces[f"b{k}"][0, 0], rtol=0, atol=TOL)


DDPG = ("actor", "critic", "actor_target", "critic_target")
FAST = dict(dtype="float64", compile=False, max_episode_steps=LIMIT)


@pytest.mark.parametrize("kind, policy", [("baseline", "signed"), ("gated", "clamp"), ("meta_critic", "zero"),
                                          ("meta_critic", "clamp")])
def test_one_agent_alone(kind, policy):
    """Alone, under each policy of eq. 5 for a negative estimate (the pure meta-critic agent tells all three
    apart; a lone baseline trains no module)."""
    population, (ref,) = run_side_by_side([preset("mountaincar", kind, seed=3, negative_estimate=policy, **FAST)])
    assert population.updates[0] == STEPS - 64
    assert_same_parameters(population, 0, ref, DDPG if kind == "baseline" else DDPG + ("fm", "mc"))


@pytest.mark.parametrize("kind, overrides", [("baseline", dict(replay_sampling="distinct")),
                                             ("gated", dict(era="2020-04-10", actor_hidden=(40, 30), critic_hidden=(40, 30),
                                                            replay_sampling="distinct"))])
def test_minibatches_without_replacement_and_the_april_2020_gate(kind, overrides):
    """Minibatches of distinct rows (the reference's plain loop against the vectorised shuffle), and the April
    2020 gate max(tanh(e), exp(|e - ẽ|) - 1) (its networks made small to keep the test short)."""
    population, (ref,) = run_side_by_side([preset("mountaincar", kind, seed=5, **FAST, **overrides)])
    assert_same_parameters(population, 0, ref, DDPG if kind == "baseline" else DDPG + ("fm", "mc"))


def test_three_agents_of_a_population():
    """Each agent of a mixed population is the reference agent of its kind and seed."""
    configs = [preset("mountaincar", kind, seed=s, **FAST) for s, kind in enumerate(["forward_model", "meta_critic", "gated"])]
    population, references = run_side_by_side(configs)
    for i, ref in enumerate(references):
        assert_same_parameters(population, i, ref, DDPG + ("fm", "mc"))


def test_replay_training_with_its_own_buffer():
    """Half Cheetah's schedule: the modules learn from minibatches of a buffer of their own."""
    kw = dict(FAST, motivation_training="replay", motivation_buffer_size=300, motivation_batch_size=32)
    configs = [preset("mountaincar", kind, seed=s, **kw) for s, kind in enumerate(["forward_model", "meta_critic", "gated"])]
    population, references = run_side_by_side(configs)
    assert len(references[0].motivation_buffer) == 300 and references[0].motivation_buffer is not references[0].buffer
    for i, ref in enumerate(references):
        assert_same_parameters(population, i, ref, DDPG + ("fm", "mc"))
