"""A population's replay buffers and the random streams that draw their minibatches (chapters 5 and 17).

DDPG learns from minibatches of every transition stored (chapter 5). The modules learn either online, on
each step's transition, or, with ``motivation_training="replay"`` (Half Cheetah, chapter 17), from
minibatches of their own, one per module name of :data:`MODULE_MINIBATCHES`: ``"fm"`` and ``"mc"``, the
names under which every kind's :meth:`~minimm.core.motivations.Motivation.learn` reads them (RND's predictor
and ICM's networks step on ``"fm"``'s). The modules draw from DDPG's buffer where the two capacities agree
(one storage sampled by separate streams equals two equal buffers), else from a buffer of their own
(:class:`Buffers` owns which). Every minibatch has its own per-agent stream (:data:`REPLAY_STREAMS`), drawn
only by the agents that update, so that an agent consumes random numbers as it would alone (appendix E).
"""

from __future__ import annotations

from typing import Any, NamedTuple, Sequence

import numpy as np
import torch
from torch import Tensor

from minimm.config import Config
from minimm.core.replay import ReplayBuffer
from minimm.core.rng import BlockStream

#: The modules' minibatches under replay training, by the name their ``learn`` reads.
MODULE_MINIBATCHES: tuple[str, ...] = ("fm", "mc")

#: Each minibatch by name (DDPG's, then the modules'), with the agent's generator its rows are drawn from
#: (:data:`minimm.core.rng.STREAMS`); a checkpoint names each stream's state by the generator's name.
REPLAY_STREAMS: dict[str, str] = {"ddpg": "replay", **{name: f"{name}_replay" for name in MODULE_MINIBATCHES}}


class Draw(NamedTuple):
    """One step's minibatch rows: the agents whose DDPG learner updates (``ddpg_mask [P]``) and the rows
    ``[P, B]`` of its minibatch; the agents whose modules learn (``motivation_mask [P]``) and, under replay
    training with modules to train, the rows of their minibatches by name (else ``None``)."""

    ddpg_mask: np.ndarray
    rows: Tensor
    motivation_mask: np.ndarray
    replay_rows: dict[str, Tensor] | None


class Buffers:
    """The replay buffers of P agents: :attr:`ddpg`, DDPG's, and :attr:`motivation`, the modules' (the same
    buffer unless they train on replay from one of another capacity), with one stream per minibatch.

    ``generators[i]`` are agent i's generators (:func:`minimm.core.rng.agent_generators`).
    """

    def __init__(
        self,
        config: Config,
        population: int,
        obs_dim: int,
        action_dim: int,
        dtype: torch.dtype,
        generators: Sequence[dict[str, np.random.Generator]],
    ) -> None:
        c = self.config = config
        self.ddpg = self.motivation = ReplayBuffer(population, c.buffer_size, obs_dim, action_dim, dtype)
        if c.motivation_training == "replay" and c.motivation_buffer_size != c.buffer_size:
            self.motivation = ReplayBuffer(population, c.motivation_buffer_size, obs_dim, action_dim, dtype)
        sizes = {"ddpg": c.batch_size, **dict.fromkeys(MODULE_MINIBATCHES, c.motivation_batch_size)}
        self.streams = {
            name: BlockStream([g[REPLAY_STREAMS[name]] for g in generators], "uniform", 64 * sizes[name])
            for name in REPLAY_STREAMS
        }

    @property
    def shared(self) -> bool:
        """Whether DDPG and the modules draw from one buffer."""
        return self.motivation is self.ddpg

    def add(self, indices: np.ndarray, *transition: np.ndarray) -> None:
        """Store one transition ``(obs, action, reward, next_obs, done)`` per agent in ``indices``
        (:meth:`~minimm.core.replay.ReplayBuffer.add`) in every buffer."""
        self.ddpg.add(indices, *transition)
        if not self.shared:
            self.motivation.add(indices, *transition)

    def draw(self, stepping: np.ndarray, modules_train: bool) -> Draw:
        """The rows of this step's minibatches for the agents in ``stepping [P]`` (bool): DDPG's for those
        whose buffer holds more than a minibatch, and, under replay training, the modules' likewise
        (``modules_train``: whether the population has modules to train)."""
        c, distinct = self.config, self.config.replay_sampling == "distinct"
        ddpg_mask = stepping & (self.ddpg.size > c.batch_size)
        rows = self.ddpg.draw_rows(c.batch_size, self.streams["ddpg"], ddpg_mask, distinct)
        if c.motivation_training != "replay":
            return Draw(ddpg_mask, rows, stepping, None)
        mask = stepping & (self.motivation.size > c.motivation_batch_size)
        replay_rows = None
        if modules_train:
            size = c.motivation_batch_size
            replay_rows = {
                k: self.motivation.draw_rows(size, self.streams[k], mask, distinct) for k in MODULE_MINIBATCHES
            }
        return Draw(ddpg_mask, rows, mask, replay_rows)

    def get_state(self, index: int) -> dict[str, Any]:
        """Agent ``index``'s transitions and the unused part of its streams' blocks, under a checkpoint's
        keys: ``buffer``, ``motivation_buffer`` (``None`` where shared) and ``samplers``."""
        return {
            "buffer": self.ddpg.get_state(index),
            "motivation_buffer": None if self.shared else self.motivation.get_state(index),
            "samplers": {REPLAY_STREAMS[name]: s.get_state(index) for name, s in self.streams.items()},
        }

    def set_state(self, index: int, state: dict[str, Any]) -> None:
        """Restore agent ``index`` from :meth:`get_state`'s keys (of a checkpoint's agent state)."""
        self.ddpg.set_state(index, state["buffer"])
        if not self.shared:
            self.motivation.set_state(index, state["motivation_buffer"])
        for name, stream in self.streams.items():
            stream.set_state(index, state["samplers"][REPLAY_STREAMS[name]])
