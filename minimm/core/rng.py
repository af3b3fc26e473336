"""Per-agent random streams drawn in blocks, so that a population draws without a Python loop per step.

Each agent's numbers come from its own ``numpy.random.Generator`` in fixed-size blocks; a block is
refilled (from that generator only) when the next draw would run past its end. Agent i therefore gets
the same numbers whether it is alone or in a population, and whatever the others draw.
"""

from __future__ import annotations

from typing import Any, Literal, Sequence

import numpy as np


class BlockStream:
    """Uniform [0, 1) or standard-normal numbers for P agents, ``block`` at a time per agent.
    Introduced in chapter 5.
    """

    def __init__(
        self, generators: Sequence[np.random.Generator], kind: Literal["uniform", "normal"], block: int
    ) -> None:
        if kind not in ("uniform", "normal"):
            raise ValueError(f"kind must be 'uniform' or 'normal', got {kind!r}")
        if block < 1:
            raise ValueError(f"block must be >= 1, got {block}")
        self.generators = list(generators)
        self.kind = kind
        self.block = block
        self.buffer = np.zeros((len(self.generators), block))
        self.pos = np.full(len(self.generators), block, dtype=np.int64)  # empty: filled on first use

    def _refill(self, index: int) -> None:
        rng = self.generators[index]
        self.buffer[index] = rng.random(self.block) if self.kind == "uniform" else rng.standard_normal(self.block)
        self.pos[index] = 0

    def draw(self, indices: Sequence[int] | np.ndarray, n: int) -> np.ndarray:
        """The next ``n`` numbers of each agent in ``indices``: ``[len(indices), n]``."""
        if n > self.block:
            raise ValueError(f"cannot draw {n} numbers from blocks of {self.block}")
        idx = np.asarray(indices, dtype=np.int64)
        pos = self.pos[idx]
        # The rest of a block too short for the draw is skipped: with n dividing block, nothing is.
        short = pos + n > self.block
        if short.any():
            for i in idx[short]:
                self._refill(int(i))
            pos = self.pos[idx]
        if len(idx) and (pos == pos[0]).all():  # the usual case: every agent at the same place in its block
            out = self.buffer[idx, pos[0] : pos[0] + n]
        else:
            out = self.buffer[idx[:, None], pos[:, None] + np.arange(n)]
        self.pos[idx] = pos + n
        return out

    def get_state(self, index: int) -> dict[str, Any]:
        """The unused part of agent ``index``'s block (its generator is saved by its owner)."""
        return {"buffer": self.buffer[index].copy(), "pos": int(self.pos[index])}

    def set_state(self, index: int, state: dict[str, Any]) -> None:
        self.buffer[index] = state["buffer"]
        self.pos[index] = state["pos"]


#: Independent random streams of one agent, each derived from its seed alone.
STREAMS: tuple[str, ...] = ("init", "noise", "replay", "fm_replay", "mc_replay")


def agent_generators(seed: int) -> dict[str, np.random.Generator]:
    """One generator per purpose for the agent with this seed (stream k uses spawn key k).
    Introduced in appendix E.
    """
    return {
        name: np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(k,))))
        for k, name in enumerate(STREAMS)
    }


def environment_seeds(seed: int) -> tuple[int, int]:
    """Seeds of the agent's training and test environments, derived from its seed. Introduced in appendix E."""
    train = np.random.SeedSequence(seed, spawn_key=(100,)).generate_state(1)[0]
    test = np.random.SeedSequence(seed, spawn_key=(101,)).generate_state(1)[0]
    return int(train), int(test)
