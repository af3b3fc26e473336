"""Block streams: per-agent numbers independent of the population and of block boundaries."""

import numpy as np
import pytest

from minimm.core.rng import BlockStream


def test_draws_equal_the_generator_sequence():
    stream = BlockStream([np.random.default_rng(3)], "normal", block=8)
    got = np.concatenate([stream.draw([0], 4)[0] for _ in range(5)])
    rng = np.random.default_rng(3)
    expected = np.concatenate([rng.standard_normal(8) for _ in range(3)])[:20]
    np.testing.assert_array_equal(got, expected)


def test_agent_alone_equals_agent_in_population():
    alone = BlockStream([np.random.default_rng(5)], "uniform", 16)
    pop = BlockStream([np.random.default_rng(1), np.random.default_rng(5)], "uniform", 16)
    for k in range(20):
        a = alone.draw([0], 4)
        p = pop.draw([1] if k % 3 else [0, 1], 4)  # agent 0 draws only sometimes
        np.testing.assert_array_equal(a[0], p[-1])


def test_state_roundtrip_and_errors():
    s = BlockStream([np.random.default_rng(0)], "uniform", 10)
    s.draw([0], 3)
    state, rng_state = s.get_state(0), s.generators[0].bit_generator.state
    first = s.draw([0], 9)
    s.set_state(0, state)
    s.generators[0].bit_generator.state = rng_state
    np.testing.assert_array_equal(s.draw([0], 9), first)
    with pytest.raises(ValueError, match="cannot draw 11"):
        s.draw([0], 11)
    with pytest.raises(ValueError, match="kind"):
        BlockStream([np.random.default_rng(0)], "poisson", 4)
