"""The population's replay buffers (minimm.agent.buffers): which minibatches share DDPG's buffer and which have
their own, one stream per minibatch drawn from the generator of its name, and an agent's part under the keys
every checkpoint has used."""

import numpy as np
import pytest
import torch

from minimm.agent.buffers import MODULE_MINIBATCHES, REPLAY_STREAMS, Buffers
from minimm.core.rng import STREAMS, agent_generators
from minimm.presets import preset

SEEDS = (3, 5)


def make(**settings):
    config = preset("mountaincar", "gated", **settings)
    return Buffers(config, len(SEEDS), 2, 1, torch.float64, [agent_generators(s) for s in SEEDS])


def fill(buffers, steps, agents=(0, 1)):
    idx = np.array(agents)
    for t in range(steps):
        n = len(idx)
        buffers.add(
            idx, np.full((n, 2), float(t)), np.zeros((n, 1)), np.zeros(n), np.full((n, 2), t + 1.0), np.zeros(n)
        )


@pytest.mark.parametrize(
    "settings, shared",
    [
        (dict(motivation_training="online"), True),
        (dict(motivation_training="online", motivation_buffer_size=300), True),  # online: the modules keep no buffer
        (dict(motivation_training="replay", motivation_buffer_size=10_000), True),  # DDPG's capacity: one storage
        (dict(motivation_training="replay", motivation_buffer_size=300), False),
        (dict(motivation_training="replay"), False),  # the default capacity, 100,000
    ],
)
def test_the_modules_share_ddpgs_buffer_unless_they_replay_from_one_of_another_capacity(settings, shared):
    buffers = make(**settings)
    assert buffers.shared is shared and (buffers.motivation is buffers.ddpg) is shared
    fill(buffers, 5)
    assert buffers.ddpg.size.tolist() == buffers.motivation.size.tolist() == [5, 5]
    if not shared:
        assert buffers.ddpg.capacity == 10_000 and buffers.motivation.capacity == buffers.config.motivation_buffer_size


def test_every_minibatch_has_its_stream_named_by_its_generator():
    assert REPLAY_STREAMS == {"ddpg": "replay", "fm": "fm_replay", "mc": "mc_replay"}
    assert set(REPLAY_STREAMS.values()) <= set(STREAMS) and tuple(REPLAY_STREAMS)[1:] == MODULE_MINIBATCHES


def test_the_rows_come_from_each_agents_own_generator_of_the_minibatchs_name():
    """Transcribed: agent i's rows of minibatch k are ⌊u · size⌋ for the first B numbers of its generator
    REPLAY_STREAMS[k], which only the agents that update draw from."""
    buffers = make(motivation_training="replay", motivation_buffer_size=300, motivation_batch_size=16)
    fill(buffers, 70)
    fill(buffers, 10, agents=(1,))
    stepping = np.array([False, True])
    draw = buffers.draw(stepping, modules_train=True)
    assert draw.ddpg_mask.tolist() == [False, True] and draw.motivation_mask.tolist() == [False, True]
    for name, rows, batch in (("ddpg", draw.rows, 64), *((k, draw.replay_rows[k], 16) for k in MODULE_MINIBATCHES)):
        u = agent_generators(SEEDS[1])[REPLAY_STREAMS[name]].random(64 * batch)[:batch]
        assert rows[1].tolist() == np.floor(u * 80).astype(int).tolist(), name
        assert rows[0].tolist() == [0] * batch  # filler: agent 0 does not step and draws nothing
        assert buffers.streams[name].pos.tolist() == [64 * batch, batch]  # agent 0's block still unfilled


def test_the_modules_draw_only_when_they_learn_from_replay():
    online = make(motivation_training="online")
    fill(online, 70)
    stepping = np.array([True, True])
    draw = online.draw(stepping, modules_train=True)
    assert draw.replay_rows is None and draw.motivation_mask.tolist() == [True, True]
    replay = make(motivation_training="replay", motivation_batch_size=16)
    fill(replay, 10)
    draw = replay.draw(stepping, modules_train=False)  # a population of baselines trains no modules
    assert draw.replay_rows is None and draw.motivation_mask.tolist() == [False, False] and not draw.ddpg_mask.any()
    assert [replay.streams[k].pos.tolist() for k in MODULE_MINIBATCHES] == [[16 * 64] * 2] * 2


@pytest.mark.parametrize("size", [10_000, 300])
def test_an_agents_part_restores_under_a_checkpoints_keys(size):
    buffers = make(motivation_training="replay", motivation_buffer_size=size, motivation_batch_size=16)
    fill(buffers, 70)
    buffers.draw(np.array([True, True]), modules_train=True)
    state = buffers.get_state(1)
    assert set(state) == {"buffer", "motivation_buffer", "samplers"} and set(state["samplers"]) == {
        "replay",
        "fm_replay",
        "mc_replay",
    }
    assert (state["motivation_buffer"] is None) is buffers.shared
    again = make(motivation_training="replay", motivation_buffer_size=size, motivation_batch_size=16)
    again.set_state(1, state)
    for k in REPLAY_STREAMS:
        assert again.streams[k].pos[1] == buffers.streams[k].pos[1]
        np.testing.assert_array_equal(again.streams[k].buffer[1], buffers.streams[k].buffer[1])
    assert torch.equal(again.motivation.data[1], buffers.motivation.data[1]) and again.ddpg.size[1] == 70
