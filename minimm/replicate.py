"""Run the paper's whole grid for one environment: every (agent, seed), as populations in worker processes.

``minimm replicate mountaincar`` trains the paper's 4 agents × 10 seeds with the preset,
split into one population per worker process (default: one per core, one torch thread each: separate
processes scale better than threads for networks this small). Every run writes its own records and
checkpoints (:mod:`minimm.results`, :mod:`minimm.trainer`): Ctrl-C or ``kill`` stops the workers after
they have checkpointed every run at its last episode end, ``kill -9`` loses at most the work since each
run's last checkpoint (about a minute), and starting the command again continues every run exactly;
finished runs are skipped: on a folder whose runs are all finished (a committed grid, which
carries no checkpoints) it has nothing to do.

Regrouping. A population takes one step for all of its runs at every update and pays for the runs that
have finished as for the others, so it ends with its longest run, at the speed of the whole population.
:func:`replicate` therefore trains in rounds: a worker stops (checkpointing every run) once half of the
unfinished runs it started with have finished, the others are stopped when a worker is done and could take
over part of their work, and the runs still unfinished are dealt anew (:func:`regroup`). A run's records do
not change: resuming a run is exact, and a run's records do not depend on which runs share its population,
only on whether it trains alone (P = 1) or stacked with others, and on whether its population trains
motivation modules (a population of baselines only runs another compiled update); both are kept
(:func:`run_classes`). ``tests/test_replicate.py`` checks this against populations that never change.

The experiment directory also gets ``experiment.json``: the minimm version, the configuration, the seeds,
the machine, the wall time and the agent-steps/s.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import multiprocessing.connection as mp_connection
import os
import platform
import signal
import subprocess
import textwrap
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from minimm import __version__
from minimm.config import AGENT_KINDS, Config, preset
from minimm.paper import PAPER_AGENTS, PAPER_RUNS
from minimm.results import ResultsError, RunRecords, RunStore, atomic_write_bytes, load_run, run_name


@dataclass
class Grid:
    """The runs of one replication."""

    env: str
    configs: list[Config]
    out: Path

    @property
    def total_episodes(self) -> int:
        return sum(c.episodes for c in self.configs)


def make_grid(env: str, runs: int | None = None, episodes: int | None = None, agents: Sequence[str] | None = None,
              out: Path | str | None = None, seeds: Sequence[int] | None = None, **overrides: Any) -> Grid:
    """The configurations of the paper's grid for ``env``: each agent with seeds 0..runs-1, or with ``seeds``
    (e.g. more runs of one agent in a folder of their own)."""
    agents = list(agents) if agents else list(PAPER_AGENTS[env]) if env in PAPER_AGENTS else []
    if seeds is not None and runs is not None:
        raise ValueError("give runs (seeds 0..runs-1) or seeds, not both")
    if seeds is None:
        runs = PAPER_RUNS.get(env, 0) if runs is None else runs
        if runs < 1:
            raise ValueError(f"runs must be >= 1, got {runs}")
        seeds = range(runs)
    elif not seeds or len(set(seeds)) != len(seeds) or min(seeds) < 0:
        raise ValueError(f"seeds must be distinct non-negative integers, got {list(seeds)}")
    if episodes is not None:
        overrides["episodes"] = episodes
    configs = [preset(env, agent, seed=seed, **overrides) for agent in agents for seed in seeds]
    return Grid(env, configs, Path(out) if out is not None else Path("book") / "results" / env)


def split(configs: Sequence[Config], workers: int) -> list[list[Config]]:
    """Deal the runs to ``workers`` populations, alternating so each holds a mix of agents and seeds
    (agents of one kind tend to finish their episodes at similar speeds)."""
    groups: list[list[Config]] = [[] for _ in range(max(1, min(workers, len(configs))))]
    for k, c in enumerate(configs):
        groups[k % len(groups)].append(c)
    return groups


def populations(grid: Grid, workers: int) -> list[list[Config]]:
    """The populations of the grid as first dealt: the whole grid dealt to ``workers`` groups
    (:func:`split`), finished runs included, keeping every group that has an unfinished run.

    Trained to the end (``replicate(regroup_runs=False)``, the Ray backend), each run keeps the population it
    started in. A finished run in a population is opened and skipped; it still costs its share of the
    batched update. :func:`regroup` deals the unfinished runs anew instead.
    """
    done = _episodes_on_disk(grid)
    return [g for g in split(grid.configs, workers) if any(done[run_name(c)] < c.episodes for c in g)]


def _reads_modules(config: Config) -> bool:
    """Whether a run's agent kind trains motivation modules (a population holding one compiles them in)."""
    from minimm.motivations import MOTIVATIONS

    return MOTIVATIONS[config.agent].reads_modules


def run_classes(configs: Sequence[Config], workers: int) -> dict[str, tuple[bool, bool]]:
    """Each run's class, ``(stacked, motivated)``, from the populations :func:`split` first deals it to:
    whether its population holds more than one run, and whether any of them trains motivation modules.

    In float32 a run's records depend, in the last bits, on its class and on nothing else about its
    population: measured bit for bit on every environment, populations of 2 to 20 runs in any order give
    the same records, but one run alone (P = 1) gets other compiled kernels, and so does a population of
    baselines only (no forward model or meta-critic). :func:`regroup` keeps every run in its class. The
    classes come from ``workers``: a grid resumed with another count than it started with may move runs
    between them (as :func:`populations` would deal it differently).
    """
    classes = {}
    for group in split(configs, workers):
        key = (len(group) > 1, any(_reads_modules(c) for c in group))
        for c in group:
            classes[run_name(c)] = key
    return classes


def _shares(workers: int, sizes: Sequence[int]) -> list[int]:
    """``workers`` shared among groups of runs of these sizes: at least one each, at most one per run,
    the rest one at a time to the group with the most runs per worker."""
    shares = [1] * len(sizes)
    for _ in range(workers - len(sizes)):
        open_ = [k for k in range(len(sizes)) if shares[k] < sizes[k]]
        if not open_:
            break
        k = max(open_, key=lambda k: (sizes[k] / shares[k], -k))
        shares[k] += 1
    return shares


def _deal_class(runs: list[Config], groups: int, motivated: bool, finished: list[Config]) -> list[list[Config]] | None:
    """``runs`` (unfinished, of one stacked class) dealt to ``groups`` populations of at least two runs,
    each with a motivated run if the class is motivated: as :func:`split` deals them where that holds, else
    with the motivated runs dealt first, finished runs of the class filling in as passengers. None where
    there are not enough passengers."""
    dealt = split(runs, groups)
    if all(len(g) >= 2 and (not motivated or any(_reads_modules(c) for c in g)) for g in dealt):
        return dealt
    dealt = split(sorted(runs, key=lambda c: not _reads_modules(c)) if motivated else runs, groups)
    spare = list(finished)
    for group in dealt:
        if motivated and not any(_reads_modules(c) for c in group):
            passenger = next((c for c in spare if _reads_modules(c)), None)
            if passenger is None:
                return None
            spare.remove(passenger)
            group.append(passenger)
        if len(group) < 2:
            if not spare:
                return None
            group.append(spare.pop(0))
    return dealt


def regroup(grid: Grid, workers: int) -> list[list[Config]]:
    """The populations of a round of :func:`replicate`: the grid's unfinished runs dealt anew, each kept in
    its class (:func:`run_classes`).

    A run that :func:`split` deals alone trains alone. The others are dealt class by class to the workers
    left (shared in proportion to the unfinished runs), to populations of at least two runs with, in a
    motivated class, at least one run that trains motivation modules; finished runs of the class join as
    passengers where needed (opened and skipped, as in :func:`populations`).
    """
    done = _episodes_on_disk(grid)
    classes = run_classes(grid.configs, workers)
    unfinished = [c for c in grid.configs if done[run_name(c)] < c.episodes]
    finished = [c for c in grid.configs if done[run_name(c)] >= c.episodes]
    groups = [[c] for c in unfinished if not classes[run_name(c)][0]]
    stacked: dict[tuple[bool, bool], list[Config]] = {}
    for c in unfinished:
        if classes[run_name(c)][0]:
            stacked.setdefault(classes[run_name(c)], []).append(c)
    shares = _shares(max(len(stacked), workers - len(groups)), [len(v) for v in stacked.values()])
    for (key, runs), share in zip(stacked.items(), shares):
        passengers = [c for c in finished if classes[run_name(c)] == key]
        for count in range(min(share, len(runs)), 0, -1):
            dealt = _deal_class(runs, count, key[1], passengers)
            if dealt is not None:
                groups.extend(dealt)
                break
        else:  # unreachable for a class dealt by split(): a stacked class always has its passengers
            raise ResultsError(f"cannot regroup {[run_name(c) for c in runs]}: no finished run of their class to join them")
    return groups


def stop_when_training(group: Sequence[Config], done: dict[str, int]) -> int:
    """A round's worker stops once at most this many of its runs are still training: half of the unfinished
    runs it starts with, from four on (0: it trains its runs to the end)."""
    unfinished = sum(done[run_name(c)] < c.episodes for c in group)
    return unfinished // 2 if unfinished >= 4 else 0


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


def configure_worker_torch() -> None:
    """Set up PyTorch in a process that trains a grid's population: one thread, and inductor's C++ launcher.

    ``cpp_wrapper`` calls the compiled kernels from generated C++ instead of Python, which saves the Python
    launch cost of every kernel, with records bit-identical (the kernels are the same; benchmarks/README.md
    has the measurement). Its cold compile is longer, once per machine (inductor caches it): nothing beside a
    grid's hours, but every chapter and test would pay it, so only the grid's workers set it.
    """
    import torch
    import torch._inductor.config as inductor_config

    torch.set_num_threads(1)
    inductor_config.cpp_wrapper = True


def _worker(configs: list[Config], out: str, parent: int, stop_at: int = 0,
            checkpoint_seconds: float | None = None) -> None:
    """Train one population until at most ``stop_at`` of its runs are still training (0: to the end).

    SIGTERM and SIGINT (Ctrl-C reaches the whole process group) stop it after it has checkpointed every
    run at its last episode end; it exits when the parent process is gone (e.g. killed with -9).
    """
    from minimm.trainer import CHECKPOINT_SECONDS, Trainer

    stop: list[Any] = []  # the trainer, once built; a signal before that stops it as soon as it exists

    def on_signal(signum: int, frame: Any) -> None:
        stop.append(None)
        if isinstance(stop[0], Trainer):
            stop[0].request_stop()

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    configure_worker_torch()

    def orphan_check(trainer: Trainer, index: int, run: Any) -> None:
        if os.getppid() != parent:
            raise SystemExit("minimm replicate: parent process gone, stopping after the checkpoint")

    def round_over(trainer: Trainer, index: int, run: Any) -> None:
        if trainer.training <= stop_at:
            trainer.request_stop()

    trainer = Trainer(configs, out=out, callbacks=[orphan_check, round_over],
                      checkpoint_seconds=CHECKPOINT_SECONDS if checkpoint_seconds is None else checkpoint_seconds)
    try:
        stop.insert(0, trainer)
        if len(stop) > 1:  # signalled while the trainer was being built
            trainer.request_stop()
        trainer.run()
    finally:
        trainer.close()


@dataclass(frozen=True)
class RunProgress:
    """One run's progress on disk; ``steps_left`` is :func:`steps_left`'s projection, None before its first episode."""

    episodes: int
    agent_steps: int
    steps_left: float | None


class GridOnDisk:
    """What a grid's records files say now, per run: episodes, training steps and steps left.

    The driver asks every few seconds while the workers rewrite the files after each episode. It re-reads
    only the files whose size or modification time changed: parsing all twenty Lunar Lander files (300 kB
    each) twice every two seconds cost the driver 7 % of a core, taken from the workers.
    """

    def __init__(self, grid: Grid) -> None:
        self.grid = grid
        self._seen: dict[str, tuple[tuple[int, int], RunProgress]] = {}

    def runs(self) -> dict[str, RunProgress]:
        """Each run's progress; a run without a records file, or with one caught damaged, counts as not started
        (the worker reports real damage itself)."""
        progress = {}
        for c in self.grid.configs:
            name = run_name(c)
            path = self.grid.out / f"{name}.json"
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


class _ProgressBar:
    """The drivers' tqdm bar over a grid's episodes, with :func:`progress_postfix` beside it."""

    def __init__(self, grid: Grid, disk: GridOnDisk, desc: str) -> None:
        from tqdm.auto import tqdm

        self.disk, self.start, self.steps_before = disk, time.perf_counter(), disk.agent_steps()
        self.bar = tqdm(total=grid.total_episodes, initial=disk.episodes(), unit="ep", dynamic_ncols=True, desc=desc)

    def refresh(self) -> None:
        progress = self.disk.runs()
        self.bar.update(sum(p.episodes for p in progress.values()) - self.bar.n)
        steps = sum(p.agent_steps for p in progress.values()) - self.steps_before
        self.bar.set_postfix(progress_postfix(progress, steps, time.perf_counter() - self.start))

    def close(self) -> None:
        self.bar.close()


def _episodes_on_disk(grid: Grid) -> dict[str, int]:
    return {name: p.episodes for name, p in GridOnDisk(grid).runs().items()}


def code_revision() -> str | None:
    """The git commit of the minimm being run (``-dirty`` when its package folder has uncommitted changes),
    or None outside a git checkout: ``minimm_version`` alone does not say which code a session ran."""
    package = Path(__file__).resolve().parent
    try:
        commit = subprocess.run(["git", "-C", str(package), "rev-parse", "--short=12", "HEAD"], capture_output=True,
                                text=True, timeout=10, check=True).stdout.strip()
        changes = subprocess.run(["git", "-C", str(package), "status", "--porcelain", "--", "."], capture_output=True,
                                 text=True, timeout=10, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return f"{commit}-dirty" if changes else commit


def _write_experiment(grid: Grid, wall_time: float, steps_per_s: float | None, workers: int,
                      backend: dict[str, Any] | None = None, code: str | None = None, rounds: int | None = None) -> None:
    """Add the ending session (one run of the command) to ``experiment.json``; ``backend`` describes a
    non-local backend (e.g. the Ray cluster), ``rounds`` how many rounds of workers :func:`replicate` started
    (with regrouping)."""
    path = grid.out / "experiment.json"
    previous: dict[str, Any] = {}
    if path.exists():
        try:
            previous = json.loads(path.read_text())
        except json.JSONDecodeError as err:
            raise ResultsError(f"{path}: unreadable experiment file ({err}); it is not overwritten") from err
    first = grid.configs[0].to_dict()
    shared = {k: v for k, v in first.items() if k not in ("agent", "seed")}
    sessions = previous.get("sessions", []) + [{
        "finished": time.strftime("%Y-%m-%dT%H:%M:%S"), "wall_time_s": round(wall_time, 1),
        "agent_steps_per_s": None if steps_per_s is None else round(steps_per_s, 1), "workers": workers,
        "minimm_version": __version__, "code": code, **({} if rounds is None else {"rounds": rounds}), **(backend or {}),
    }]
    data = {
        "environment": grid.env,
        "minimm_version": __version__,
        "configuration": shared,
        "agents": sorted({c.agent for c in grid.configs}, key=AGENT_KINDS.index),
        "seeds": sorted({c.seed for c in grid.configs}),
        "machine": {"cores": os.cpu_count(), "platform": platform.platform(), "processor": platform.machine(),
                    "python": platform.python_version()},
        "wall_time_s": round(sum(s["wall_time_s"] for s in sessions), 1),
        "sessions": sessions,
    }
    atomic_write_bytes(path, json.dumps(data, indent=1).encode())


def format_sessions(experiment: dict[str, Any], width: int = 100) -> str:
    """``experiment.json`` (as read by ``json.loads``) in words: the machine and the total wall time, then one
    line per session (when it ended, how long, how many workers, its agent-steps/s) with its ``note``, if it
    has one, wrapped below it. The notes say where a recorded rate is not the code's (pauses, other work)."""
    try:
        machine, sessions = experiment["machine"], experiment["sessions"]
        lines = [f"experiment.json: minimm {experiment['minimm_version']}, {machine['cores']} cores, "
                 f"{machine['platform']}, Python {machine['python']}; wall time {experiment['wall_time_s'] / 3600:.2f} h "
                 f"over {len(sessions)} session(s)"]
        for s in sessions:
            rate = "n/a" if s["agent_steps_per_s"] is None else f"{s['agent_steps_per_s']:,.0f}"
            lines.append(f"  session ending {s['finished']}: {s['wall_time_s'] / 60:.0f} min, {s['workers']} "
                         f"worker(s), {rate} agent-steps/s")
            if s.get("note"):
                lines.append(textwrap.fill(s["note"], width, initial_indent=" " * 6, subsequent_indent=" " * 6))
    except (KeyError, TypeError) as err:
        raise ResultsError(f"experiment.json lacks or mangles a field ({err!r}): not one minimm replicate wrote") from err
    return "\n".join(lines)


def replicate(grid: Grid, workers: int | None = None, progress: bool = True, poll_s: float = 5.0,
              regroup_runs: bool = True, checkpoint_seconds: float | None = None,
              restart_unresumable: bool = False) -> None:
    """Train every run of ``grid`` that is not finished, ``workers`` populations in parallel.

    With ``regroup_runs`` (the default) in rounds whose populations :func:`regroup` deals; without, each
    population of :func:`populations` trains to its end. ``checkpoint_seconds``: the workers' trainers'
    (default :data:`minimm.trainer.CHECKPOINT_SECONDS`). With ``restart_unresumable``, an unfinished run
    whose checkpoint is lost starts again from its first episode, its records moved aside
    (:meth:`~minimm.results.RunStore.set_aside_if_unresumable`); without, such a run is an error.
    """
    grid.out.mkdir(parents=True, exist_ok=True)
    for c in grid.configs:  # refuse a corrupt or foreign file now, before any worker starts
        store = RunStore(grid.out, c)
        if restart_unresumable:
            moved = store.set_aside_if_unresumable()
            if moved is not None:
                print(f"{store.records_path.name}: no checkpoint to continue from; starting anew, "
                      f"the records so far kept in {moved}")
        store.open()
    workers = workers or os.cpu_count() or 1
    groups = regroup(grid, workers) if regroup_runs else populations(grid, workers)
    if not groups:
        print(f"{grid.out}: every run of the grid ({len(grid.configs)}) has its episodes; nothing left to do")
        return
    code = code_revision()  # now: the files may change while the session runs
    start = time.perf_counter()
    disk = GridOnDisk(grid)
    steps_before = disk.agent_steps()
    bar = _ProgressBar(grid, disk, f"replicate {grid.env} ({len(grid.configs)} runs, {len(groups)} workers)") \
        if progress else None
    # `kill` (SIGTERM) stops the grid like Ctrl-C: workers end, experiment.json records the session.
    previous_handler = signal.signal(signal.SIGTERM, _raise_keyboard_interrupt)
    ctx = mp.get_context("spawn")
    procs: list[Any] = []
    most, rounds = 0, 0
    try:
        while groups:
            rounds += 1
            done = _episodes_on_disk(grid)
            before = sum(done.values())
            stops = [stop_when_training(g, done) if regroup_runs else 0 for g in groups]
            procs = [ctx.Process(target=_worker, args=(g, str(grid.out), os.getpid(), s, checkpoint_seconds), daemon=True)
                     for g, s in zip(groups, stops)]
            for p in procs:
                p.start()
            most = max(most, len(procs))
            stopped: set[int] = set()
            while any(p.is_alive() for p in procs):
                mp_connection.wait([p.sentinel for p in procs if p.is_alive()], timeout=poll_s)
                if bar is not None:
                    bar.refresh()
                if regroup_runs and not stopped and _round_over(disk, groups, procs):
                    for k, p in enumerate(procs):
                        if p.is_alive():
                            stopped.add(k)
                            p.terminate()  # the worker checkpoints its runs and exits
            for p in procs:
                p.join()
            # A worker stopped before its handler was installed (still starting) ends by the signal, having
            # written nothing: not a failure.
            failed = [p.exitcode for k, p in enumerate(procs)
                      if p.exitcode != 0 and not (k in stopped and p.exitcode == -signal.SIGTERM)]
            if failed:
                raise RuntimeError(f"{len(failed)} worker(s) failed (exit codes {failed}); their runs resume on the next start")
            if not regroup_runs:
                break
            if sum(_episodes_on_disk(grid).values()) <= before:
                raise RuntimeError("a round of workers ended without recording an episode")
            groups = regroup(grid, workers)
    finally:
        procs = [p for p in procs if p.pid is not None]  # started
        for p in procs:
            if p.is_alive():
                p.terminate()
        for p in procs:
            p.join(timeout=300)
            if p.is_alive():  # not stopping (e.g. stuck): what it checkpointed stays
                p.kill()
                p.join()
        if bar is not None:
            bar.close()
        signal.signal(signal.SIGTERM, previous_handler)
        elapsed = time.perf_counter() - start
        steps = disk.agent_steps() - steps_before
        _write_experiment(grid, elapsed, steps / elapsed if elapsed > 0 else None, most, code=code,
                          rounds=rounds if regroup_runs else None)


def _round_over(disk: GridOnDisk, groups: Sequence[Sequence[Config]], procs: Sequence[Any]) -> bool:
    """Whether to stop a round's workers and deal the runs anew: a worker has exited, and either left
    unfinished runs (it stopped at half) or its core could take over part of a population still training
    (one with two unfinished runs or more). Not after a failed worker: the others finish their runs."""
    ended = [k for k, p in enumerate(procs) if not p.is_alive()]
    if not ended or any(procs[k].exitcode != 0 for k in ended):
        return False
    done = disk.runs()
    unfinished = [sum(done[run_name(c)].episodes < c.episodes for c in g) for g in groups]
    if any(unfinished[k] for k in ended):
        return True
    return any(unfinished[k] >= 2 for k, p in enumerate(procs) if p.is_alive())


def _raise_keyboard_interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt
