"""The errors by which minimm refuses what it was asked, in one torch-free module that imports nothing of minimm.

Each is raised where the problem is found (a results file, the memory, a grid's workers, Ray, the command
line) and caught by class in :mod:`minimm.cli`, which prints it as one line instead of a traceback: they are
the user's or the machine's doing, not faults of the code. Any layer may import them, the torch-free ones
(the analysis, ``minimm table``) included.
"""

from __future__ import annotations


class UsageError(Exception):
    """A command asked for something it cannot do as given (a setting out of range, flags that do not go
    together): printed as one line, without a traceback. Any other exception is a fault and shows its
    traceback."""


class ResultsError(RuntimeError):
    """A results or checkpoint file that cannot be used as asked (:mod:`minimm.run.records`,
    :mod:`minimm.run.store`)."""


class UnresumableError(ResultsError):
    """An unfinished run's records without the checkpoint to continue them from (:mod:`minimm.run.store`)."""


class TooLargeError(MemoryError):
    """A population (or a grid's populations together) whose replay buffers cannot fit in the memory
    available: refused before anything is allocated (:func:`minimm.run.memory.check_memory`)."""


class WorkerError(RuntimeError):
    """A worker process of :func:`minimm.grid.local.replicate` failed: its error in one line (:attr:`retry`
    says whether starting the command again can help), with the worker's traceback as :attr:`detail` where
    the failure is a fault of the code rather than of the files, the disk or the settings."""

    def __init__(self, message: str, retry: bool, detail: str | None = None) -> None:
        super().__init__(message)
        self.retry, self.detail = retry, detail


class RayNotInstalledError(ImportError):
    """The Ray backend was asked for, but Ray cannot be imported (:func:`minimm.grid.ray_backend.import_ray`)."""
