"""Whether a population's replay buffers fit in memory, checked before anything is allocated (no torch).

:class:`minimm.run.trainer.Trainer` checks its population, :func:`minimm.grid.local.replicate` a grid's
populations together.
"""

from __future__ import annotations

import os
from typing import Sequence

from minimm.config import Config
from minimm.errors import TooLargeError


def replay_bytes(configs: Sequence[Config], obs_dim: int, action_dim: int) -> int:
    """The bytes of a population's replay buffers (:class:`minimm.core.replay.ReplayBuffer`, as
    :class:`~minimm.agent.population.PopulationAgent` makes them): one row ``[s, a, r, s', done]`` per
    transition, ``buffer_size`` rows per run, and ``motivation_buffer_size`` more where the motivation
    modules train on replay from a buffer of another size, in the configuration's dtype. The networks
    beside them are small (well under 1 MB per run)."""
    c = configs[0]
    rows = int(c.buffer_size)
    if c.motivation_training == "replay" and c.motivation_buffer_size != c.buffer_size:
        rows += int(c.motivation_buffer_size)
    itemsize = 8 if c.dtype == "float64" else 4
    return len(configs) * rows * (2 * obs_dim + action_dim + 2) * itemsize


def available_memory() -> int | None:
    """Bytes of memory available to new allocations now (``MemAvailable`` of ``/proc/meminfo``), or None
    where the system does not say."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, AttributeError):
        return None


def check_memory(needed: int, what: str) -> None:
    """Raise :class:`TooLargeError` where ``needed`` bytes (for ``what``) exceed the memory available."""
    free = available_memory()
    if free is not None and needed > free:
        raise TooLargeError(
            f"{what} need {needed / 2**30:,.1f} GiB of replay buffers, more than the "
            f"{free / 2**30:,.1f} GiB of memory available; use a smaller --buffer-size or fewer runs"
        )
