"""A grid's progress while it trains: what its records files say, the steps left and the time they take.

:class:`GridOnDisk` reads each run's episodes and training steps from the records the workers write;
:func:`steps_left` projects the steps a run has still to take, :func:`finish_seconds` the time runs of one
process each take for them on a shared machine (chapter 16); :class:`ProgressBar` is the bar the drivers of
:mod:`minimm.grid.local` and :mod:`minimm.grid.ray_backend` show, with :func:`progress_postfix` beside it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from minimm.config import Config
from minimm.errors import ResultsError
from minimm.run.records import RunRecords, load_run, run_name


def steps_left(run: RunRecords, episodes: int | None = None, window: int = 100) -> float:
    """Training steps ``run`` has still to take to reach ``episodes`` (its configuration's by default).

    The episodes left times the mean length of its last ``window`` training episodes: a projection as if
    its episodes stayed as long as they are now (a lander that learns to land shortens them).
    """
    episodes = run.config.episodes if episodes is None else episodes
    if run.episodes >= episodes:
        return 0.0
    if run.episodes == 0:
        raise ValueError(f"{run_name(run.config)} has no episodes yet to project its length from")
    return (episodes - run.episodes) * float(np.mean(run.records["train_length"][-window:]))


def finish_seconds(steps: Sequence[float], total_rate: float, rate_alone: float) -> float:
    """Seconds until runs of one process each (``--workers`` at least the number of runs), sharing a machine,
    have taken ``steps`` training steps each.

    While ``n`` runs are left, each trains at ``min(rate_alone, total_rate / n)`` agent-steps/s: the
    machine's ``total_rate`` shared evenly, but no run faster than ``rate_alone``, its rate with a core to
    itself. Runs that finish hand their share to the others, which populations cannot do: a population's
    runs take one step per update, so it finishes with its longest run (``max(steps) / rate``).
    """
    left = np.asarray(steps, dtype=np.float64)
    if left.ndim != 1 or not np.all(np.isfinite(left)) or np.any(left < 0):
        raise ValueError(f"steps must be a list of finite, non-negative numbers, got {steps!r}")
    if not (total_rate > 0 and rate_alone > 0):  # also refuses NaN
        raise ValueError(f"rates must be positive, got total_rate={total_rate!r}, rate_alone={rate_alone!r}")
    going = np.sort(left[left > 0])
    seconds, done = 0.0, 0.0
    for k, target in enumerate(going):  # the k-th shortest finishes while len(going) - k runs are left
        seconds += (target - done) / min(rate_alone, total_rate / (len(going) - k))
        done = target
    return seconds


@dataclass(frozen=True)
class RunProgress:
    """One run's progress on disk; ``steps_left`` is :func:`steps_left`'s projection, None before its first episode."""

    episodes: int
    agent_steps: int
    steps_left: float | None


class GridOnDisk:
    """What the records files of runs ``configs`` in folder ``out`` (a grid's) say now, per run: episodes,
    training steps and steps left.

    The driver asks every few seconds while the workers rewrite the files after each episode. It re-reads
    only the files whose size or modification time changed: parsing all twenty Lunar Lander files (300 kB
    each) twice every two seconds cost the driver 7 % of a core, taken from the workers.
    """

    def __init__(self, configs: Sequence[Config], out: Path) -> None:
        self.configs, self.out = list(configs), Path(out)
        self._seen: dict[str, tuple[tuple[int, int], RunProgress]] = {}

    def runs(self) -> dict[str, RunProgress]:
        """Each run's progress; a run without a records file, or with one caught damaged, counts as not started
        (the worker reports real damage itself)."""
        progress = {}
        for c in self.configs:
            name = run_name(c)
            path = self.out / f"{name}.json"
            try:
                stat = path.stat()
            except FileNotFoundError:
                progress[name] = RunProgress(0, 0, None)
                continue
            key = (stat.st_mtime_ns, stat.st_size)
            seen = self._seen.get(name)
            if seen is None or seen[0] != key:
                try:
                    run = load_run(path)
                    left = steps_left(run, c.episodes) if run.episodes else None
                    seen = key, RunProgress(min(run.episodes, c.episodes), int(sum(run.records["train_length"])), left)
                except ResultsError:
                    seen = key, RunProgress(0, 0, None)
                self._seen[name] = seen
            progress[name] = seen[1]
        return progress

    def episodes(self) -> int:
        return sum(p.episodes for p in self.runs().values())

    def agent_steps(self) -> int:
        return sum(p.agent_steps for p in self.runs().values())


def progress_postfix(progress: dict[str, RunProgress], steps_done: int, seconds: float) -> dict[str, str]:
    """The progress bar's measurements: the agent-steps/s since the command started, the training steps
    left over all runs (:func:`steps_left`) and the hours they take at this rate.

    tqdm's own ETA counts episodes, and their lengths differ up to tenfold (a lander that has learned lands in
    a few hundred steps; one that hovers runs to the time limit). The steps-based one assumes the machine
    stays busy: runs of one process each finish close to it (:func:`finish_seconds`); populations finish
    later, with their longest run.
    """
    rate = steps_done / seconds if seconds > 0 else 0.0
    postfix = {"agent_steps_per_s": f"{rate:.0f}"}
    lefts = [p.steps_left for p in progress.values()]
    if all(left is not None for left in lefts):  # every run has an episode to project from
        total = float(sum(lefts))  # type: ignore[arg-type]
        postfix["steps_left"] = f"{total / 1e6:.2f}M"
        if rate > 0:
            postfix["hours_at_this_rate"] = f"{total / rate / 3600:.1f}"
    return postfix


class ProgressBar:
    """The drivers' tqdm bar over the episodes of the runs ``disk`` reads, with :func:`progress_postfix` beside it: :meth:`refresh`
    it after each poll of the workers, :meth:`close` it when they end."""

    def __init__(self, disk: GridOnDisk, desc: str) -> None:
        from tqdm.std import tqdm  # plain text: a notebook widget would make the HTML load scripts from a CDN

        self.disk, self.start, self.steps_before = disk, time.perf_counter(), disk.agent_steps()
        self.bar = tqdm(
            total=sum(c.episodes for c in disk.configs),
            initial=disk.episodes(),
            unit="ep",
            dynamic_ncols=True,
            desc=desc,
        )

    def refresh(self) -> None:
        progress = self.disk.runs()
        episodes = sum(p.episodes for p in progress.values())
        steps = sum(p.agent_steps for p in progress.values())
        if episodes < self.bar.n:  # a resume dropped the records past each run's last checkpoint: count from there
            self.bar.n = self.bar.last_print_n = episodes
        else:
            self.bar.update(episodes - self.bar.n)
        self.steps_before = min(self.steps_before, steps)
        self.bar.set_postfix(progress_postfix(progress, steps - self.steps_before, time.perf_counter() - self.start))

    def close(self) -> None:
        self.bar.close()
