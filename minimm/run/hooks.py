"""Hooks: how code outside the training loop watches it, and what of the trainer it sees.

A hook (:class:`TrainerHook`) is told of each training step, each training episode's end (the moment its
test actor is copied), each finished record and each written one, and keeps a state of its own in every checkpoint. The visual
analysis tool's snapshots are such a hook (:class:`minimm.run.snapshots.SnapshotRecorder`).

A hook reads the trainer through :class:`TrainerView`, the few attributes every trainer has, so that this
module, and a hook written against it, need not import the trainer itself.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Protocol

import numpy as np

from minimm.agent.population import PopulationAgent
from minimm.config import Config
from minimm.envs import PopulationEnv
from minimm.run.records import RunRecords


class TrainerView(Protocol):
    """What a hook reads of the trainer it watches (:class:`minimm.run.trainer.Trainer` is one)."""

    #: The population's shared configuration (its first run's) and each run's own.
    config: Config
    configs: list[Config]
    #: The experiment directory (``None``: everything in memory).
    out: Path | None
    #: Each run's records so far.
    runs: list[RunRecords]
    #: The population's training environments.
    env: PopulationEnv
    #: The population's agents.
    agent: PopulationAgent


class TrainerHook:
    """Watches a trainer train (e.g. :class:`minimm.run.snapshots.SnapshotRecorder`); every method does
    nothing unless overridden.

    The trainer calls :meth:`on_open` once its runs are opened, :meth:`on_step` after each training step,
    :meth:`on_episode_end` when a run's training episode ends, :meth:`on_record` when that episode's
    record is complete (its test episode over), before the episode's checkpoint may be written, and
    :meth:`on_written` once it is written. A hook with a ``key`` keeps :meth:`state` under that key in every
    checkpoint, and gets it back in :meth:`on_open`.
    """

    #: The name of the hook's per-run state in a checkpoint (``None``: it keeps none).
    key: str | None = None

    def on_open(self, trainer: TrainerView, states: list[Any]) -> None:
        """The runs are open; ``states[i]``: run ``i``'s state from its checkpoint (``None`` if none)."""

    def on_step(self, trainer: TrainerView, idx: np.ndarray, obs: np.ndarray) -> None:
        """Agents ``idx`` took a training step from states ``obs``."""

    def on_episode_end(self, trainer: TrainerView, i: int, episode: int) -> Any:
        """Run ``i``'s training episode ``episode`` (1-based) ended now; what this returns is passed to
        :meth:`on_record`."""
        return None

    def on_record(self, trainer: TrainerView, i: int, run: RunRecords, value: Any) -> None:
        """The record of run ``i``'s episode ``run.episodes`` is complete; ``value``: what
        :meth:`on_episode_end` returned for it."""

    def on_written(self, trainer: TrainerView, i: int, run: RunRecords) -> None:
        """Run ``i``'s episode ``run.episodes`` is recorded and written as far as it is due (its checkpoint,
        if one was due, is on disk): the moment to stop the trainer (:meth:`~minimm.run.trainer.Trainer.request_stop`)
        or to look at the agents once their episode is over."""

    def state(self, i: int) -> Any:
        """Run ``i``'s state as of now, for its checkpoint."""
        return None


class EachEpisode(TrainerHook):
    """A hook that calls ``function(trainer, i, run)`` whenever run ``i`` has written an episode
    (:meth:`TrainerHook.on_written`): ``Trainer(configs, hooks=[EachEpisode(record)])``."""

    def __init__(self, function: Callable[[Any, int, RunRecords], None]) -> None:
        self.function = function

    def on_written(self, trainer: TrainerView, i: int, run: RunRecords) -> None:
        self.function(trainer, i, run)
