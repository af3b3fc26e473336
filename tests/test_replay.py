"""The population replay buffer: ring order, per-agent sampling, state round trip."""

import numpy as np
import pytest
import torch

from minimm.core.replay import ReplayBuffer
from minimm.core.rng import BlockStream


def streams(*seeds):
    return BlockStream([np.random.default_rng(s) for s in seeds], "uniform", 64)


def add(buf, indices, value):
    n = len(indices)
    buf.add(
        np.asarray(indices),
        torch.full((n, 2), float(value)),
        torch.full((n, 1), float(value)),
        torch.full((n,), float(value)),
        torch.full((n, 2), float(value) + 0.5),
        torch.zeros(n),
    )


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


# ---------------------------------------------------------------- minibatches without replacement
from minimm.agent.reference import RingBuffer  # noqa: E402
from minimm.core.replay import distinct_rows  # noqa: E402


def test_distinct_rows_are_distinct_and_start_as_with_replacement():
    rng = np.random.default_rng(7)
    u = rng.random((5, 64))
    sizes = np.array([65, 100, 1_000, 10_000, 64])
    rows = distinct_rows(u, sizes)
    for a in range(5):
        assert len(set(rows[a].tolist())) == 64
        assert rows[a].min() >= 0 and rows[a].max() < sizes[a]
    assert rows[:, 0].tolist() == (u[:, 0] * sizes).astype(np.int64).tolist()
    # A buffer of exactly B rows gives a permutation of them.
    assert sorted(rows[4].tolist()) == list(range(64))


def test_distinct_rows_equal_the_plain_loop_of_the_reference():
    """The vectorised shuffle of the library and the reference's dictionary loop, on the same numbers."""
    sizes = [65, 70, 300]
    vectorised = distinct_rows(np.stack([np.random.default_rng(s).random(64) for s in range(3)]), np.array(sizes))
    for s, size in enumerate(sizes):
        ring = RingBuffer(size)
        for k in range(size):
            ring.add((torch.tensor([float(k)]),) * 5)
        batch = ring.sample(64, np.random.default_rng(s), distinct=True)
        assert batch["obs"][:, 0].long().tolist() == vectorised[s].tolist()


def test_distinct_rows_are_uniform():
    """Each row of 10 is drawn with probability B/n = 3/10, and each ordered pair of first two rows with
    probability 1/90 (chi-square against those counts, 20,000 draws)."""
    from scipy import stats

    u = np.random.default_rng(0).random((20_000, 3))
    rows = distinct_rows(u, np.full(20_000, 10))
    counts = np.bincount(rows.ravel(), minlength=10)
    assert stats.chisquare(counts).pvalue > 1e-3
    pairs = np.bincount(rows[:, 0] * 10 + rows[:, 1], minlength=100)
    off_diagonal = np.delete(pairs, np.arange(10) * 11)
    assert pairs[np.arange(10) * 11].sum() == 0
    assert stats.chisquare(off_diagonal).pvalue > 1e-3


def test_distinct_rows_need_enough_transitions():
    with pytest.raises(ValueError, match="cannot draw 64 distinct rows from buffers of 63"):
        distinct_rows(np.zeros((2, 64)), np.array([100, 63]))


def test_buffer_draws_distinct_rows_when_asked():
    buf = ReplayBuffer(2, capacity=80, obs_dim=2, action_dim=1, dtype=torch.float64)
    for v in range(70):
        add(buf, [0, 1], v)
    with_replacement = buf.draw_rows(64, streams(3, 4), np.array([True, True]))
    distinct = buf.draw_rows(64, streams(3, 4), np.array([True, True]), distinct=True)
    assert all(len(set(r.tolist())) == 64 for r in distinct)
    assert any(len(set(r.tolist())) < 64 for r in with_replacement)  # 64 of 70 with replacement repeat
    assert distinct[:, 0].tolist() == with_replacement[:, 0].tolist()
