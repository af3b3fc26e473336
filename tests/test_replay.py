"""The population replay buffer: ring order, per-agent sampling, state round trip."""

import numpy as np
import pytest
import torch

from minimm.replay import ReplayBuffer
from minimm.rng import BlockStream


def streams(*seeds):
    return BlockStream([np.random.default_rng(s) for s in seeds], "uniform", 64)


def add(buf, indices, value):
    n = len(indices)
    buf.add(np.asarray(indices), torch.full((n, 2), float(value)), torch.full((n, 1), float(value)),
            torch.full((n,), float(value)), torch.full((n, 2), float(value) + 0.5), torch.zeros(n))


def test_ring_buffer_overwrites_oldest_per_agent():
    buf = ReplayBuffer(2, capacity=3, obs_dim=2, action_dim=1, dtype=torch.float64)
    for v in range(5):
        add(buf, [0], v)
    add(buf, [1], 10)
    assert buf.size.tolist() == [3, 1]
    assert sorted(buf.transitions(0)["reward"].tolist()) == [2.0, 3.0, 4.0]
    assert buf.transitions(1)["next_obs"].tolist() == [[10.5, 10.5]]


def test_sampling_only_draws_for_masked_agents():
    buf = ReplayBuffer(2, capacity=10, obs_dim=2, action_dim=1, dtype=torch.float64)
    for v in range(10):
        add(buf, [0, 1], v)
    stream = streams(0, 1)
    untouched = stream.generators[1].bit_generator.state
    batch = buf.sample(4, stream, np.array([True, False]))
    assert batch["obs"].shape == (2, 4, 2) and batch["reward"].shape == (2, 4) and batch["done"].shape == (2, 4)
    assert stream.generators[1].bit_generator.state == untouched and stream.pos[1] == 64
    # Agent 0's rows are whole transitions: s' = s + 0.5 and a = r = s.
    assert torch.equal(batch["next_obs"][0], batch["obs"][0] + 0.5)
    assert torch.equal(batch["action"][0, :, 0], batch["reward"][0])


def test_sampling_matches_agent_alone():
    alone = ReplayBuffer(1, 20, 2, 1, torch.float64)
    pop = ReplayBuffer(3, 20, 2, 1, torch.float64)
    for v in range(15):
        add(alone, [0], v)
        add(pop, [0, 1, 2], v)
    a = alone.sample(8, streams(7), np.array([True]))
    p = pop.sample(8, streams(1, 7, 2), np.ones(3, bool))
    assert torch.equal(a["obs"][0], p["obs"][1])


def test_state_roundtrip_and_errors():
    buf = ReplayBuffer(2, 5, 2, 1, torch.float32)
    for v in range(7):
        add(buf, [0, 1], v)
    state = buf.get_state(1)
    other = ReplayBuffer(2, 5, 2, 1, torch.float32)
    other.set_state(0, state)
    assert torch.equal(other.data[0], buf.data[1]) and other.pointer[0] == buf.pointer[1]
    small = ReplayBuffer(1, 3, 2, 1, torch.float32)
    with pytest.raises(ValueError, match="capacity"):
        small.set_state(0, state)
    empty = ReplayBuffer(1, 3, 2, 1, torch.float32)
    with pytest.raises(RuntimeError, match="empty"):
        empty.sample(2, streams(0), np.array([True]))


def test_rows_are_uniform_over_the_filled_part():
    buf = ReplayBuffer(1, 100, 2, 1, torch.float64)
    for v in range(10):
        add(buf, [0], v)
    stream = BlockStream([np.random.default_rng(0)], "uniform", 640)
    rewards = torch.cat([buf.sample(64, stream, np.array([True]))["reward"][0] for _ in range(100)])
    counts = np.bincount(rewards.numpy().astype(int), minlength=10)
    assert counts.sum() == 6400 and counts.min() > 500 and counts.max() < 780  # 640 expected each
