"""One agent of a population as a checkpoint holds it: everything it needs to continue identically, taken
out of the population's arrays and put back into them (:meth:`minimm.run.store.RunStore.save_checkpoint`
writes it; appendix E).

An agent's state is a dict of plain values and cloned tensors (picklable) under these keys, the format of
every checkpoint written so far: ``kind`` and ``seed`` (checked on restore), ``updates``, ``nets`` and
``opt`` (its rows of every network and Adam state), ``noise``, ``generators`` (the states of its random
generators), and its replay buffers and the unused parts of its replay streams' blocks, ``buffer``,
``motivation_buffer`` and ``samplers`` (:meth:`minimm.agent.buffers.Buffers.get_state`).
"""

from __future__ import annotations

from typing import Any, Literal, Protocol

import numpy as np

from minimm.agent.buffers import Buffers
from minimm.core.compiled import AdamClock
from minimm.core.networks import Params
from minimm.core.noise import Noise
from minimm.core.optim import AdamState

#: The parts of an Adam state, each ``[P, …]``.
ADAM_PARTS: tuple[Literal["m", "v", "t"], ...] = ("m", "v", "t")


class Population(Protocol):
    """What of a population an agent's state is read from (:class:`minimm.agent.population.PopulationAgent`)."""

    kinds: list[str]
    seeds: list[int]
    updates: np.ndarray
    nets: dict[str, Params]
    opt: dict[str, AdamState]
    clock: AdamClock
    noise: Noise
    generators: list[dict[str, np.random.Generator]]
    buffers: Buffers


def agent_state(population: Population, index: int) -> dict[str, Any]:
    """Agent ``index``'s state (the module docstring lists its keys)."""
    p = population
    return {
        "kind": p.kinds[index],
        "seed": p.seeds[index],
        "updates": int(p.updates[index]),
        "nets": {name: net[index].clone() for name, net in p.nets.items()},
        "opt": {name: {part: o[part][index].clone() for part in ADAM_PARTS} for name, o in p.opt.items()},
        "noise": p.noise.get_state(index),
        "generators": {name: g.bit_generator.state for name, g in p.generators[index].items()},
        **p.buffers.get_state(index),
    }


def restore_agent(population: Population, index: int, state: dict[str, Any]) -> None:
    """Put :func:`agent_state`'s result back as agent ``index``; raises ValueError for the state of an agent
    of another kind or seed."""
    p = population
    if state["kind"] != p.kinds[index] or state["seed"] != p.seeds[index]:
        raise ValueError(
            f"checkpoint of ({state['kind']}, seed {state['seed']}) cannot restore agent "
            f"{index} ({p.kinds[index]}, seed {p.seeds[index]})"
        )
    for name, net in p.nets.items():
        net[index] = state["nets"][name]
    for name, o in p.opt.items():
        for part in ADAM_PARTS:
            o[part][index] = state["opt"][name][part]
    p.clock.restore(index, p.opt)
    p.buffers.set_state(index, state)
    p.noise.set_state(index, state["noise"])
    for name, g in p.generators[index].items():
        g.bit_generator.state = state["generators"][name]
    p.updates[index] = state["updates"]
