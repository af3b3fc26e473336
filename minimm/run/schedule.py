"""When a trainer writes each run's checkpoint and records file (:class:`WriteSchedule`).

The state at the end of every ``checkpoint_every``-th episode is kept in memory; it is written at the run's
first such episode, then once ``checkpoint_seconds`` have passed since its last checkpoint, at its last
episode, and when the trainer stops (:mod:`minimm.run.trainer`).
"""

from __future__ import annotations

import time
from typing import Any, Sequence

from minimm.config import Config
from minimm.run.records import RunRecords
from minimm.run.store import RunStore


class WriteSchedule:
    """When a trainer writes each run's files (:mod:`minimm.run.trainer`): the state at the end of every
    ``checkpoint_every``-th episode is kept in memory, and written as the run's checkpoint at its first such
    episode, then once ``checkpoint_seconds`` have passed since its last one, at its last episode, and when
    the trainer stops; the records file is rewritten with each checkpoint and at most every
    ``records_seconds`` in between.
    """

    def __init__(
        self,
        stores: Sequence[RunStore],
        configs: Sequence[Config],
        runs: Sequence[RunRecords],
        checkpoint_seconds: float,
        records_seconds: float,
    ) -> None:
        self.stores, self.configs, self.runs = stores, configs, runs
        self.checkpoint_seconds, self.records_seconds = float(checkpoint_seconds), float(records_seconds)
        # The last episode-end state of each run not yet on disk, as (episodes, state), and when each run's
        # checkpoint and records file were last written (None: no checkpoint written by this trainer yet).
        self._unsaved: dict[int, tuple[int, dict[str, Any]]] = {}
        self._checkpoint_time: list[float | None] = [None] * len(stores)
        self._records_time = [time.perf_counter()] * len(stores)

    def checkpointable(self, i: int, episodes: int) -> bool:
        """Whether the state at the end of run ``i``'s episode ``episodes`` may become its checkpoint."""
        every = self.configs[i].checkpoint_every
        return bool(every) and (episodes % every == 0 or episodes >= self.configs[i].episodes)

    def recorded(self, i: int, state: dict[str, Any] | None) -> None:
        """Run ``i`` recorded an episode; ``state``: the state at its end, if it may become the checkpoint.
        Writes what is due."""
        now = time.perf_counter()
        if state is not None:
            self._unsaved[i] = (self.runs[i].episodes, state)
        if i in self._unsaved and self._checkpoint_due(i, now):
            self._save(i)
        elif now - self._records_time[i] >= self.records_seconds:
            self.write_records(i)

    def _checkpoint_due(self, i: int, now: float) -> bool:
        last = self._checkpoint_time[i]
        return last is None or now - last >= self.checkpoint_seconds or self.runs[i].complete

    def _save(self, i: int) -> None:
        """Write run ``i``'s last episode-end state as its checkpoint (with a copy of the records up to it),
        then its records file."""
        episodes, state = self._unsaved[i]
        run = self.runs[i]
        upto = RunRecords(run.config, records={k: v[:episodes] for k, v in run.records.items()})
        # Checkpoint first, with its records: if we die between the two writes, the checkpoint's copy
        # stands in for the records file that was not written (RunStore.open).
        self.stores[i].save_checkpoint(episodes, state, records=upto)
        del self._unsaved[i]
        self._checkpoint_time[i] = time.perf_counter()
        self.write_records(i)

    def write_records(self, i: int) -> None:
        self.stores[i].write_records(self.runs[i])
        self._records_time[i] = time.perf_counter()

    def save_unsaved(self) -> None:
        """Write every run's last episode-end state not yet on disk (when stopping)."""
        for i in sorted(self._unsaved):
            self._save(i)
