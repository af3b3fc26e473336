"""Run the paper's whole grid for one environment: every (agent, seed), as populations in worker processes.

``minimm replicate mountaincar`` trains the paper's 4 agents × 10 seeds with the preset (:mod:`minimm.grid.plan`),
split into one population per worker process (default: one per core, one torch thread each: separate
processes scale better than threads for networks this small). Every run writes its own records and
checkpoints (:mod:`minimm.run.records`, :mod:`minimm.run.trainer`): Ctrl-C or ``kill`` stops the workers after
they have checkpointed every run at its last episode end, ``kill -9`` loses at most the work since each
run's last checkpoint (about a minute), and starting the command again continues every run exactly;
finished runs are skipped: on a folder whose runs are all finished (a committed grid, which
carries no checkpoints) it has nothing to do.

Regrouping. A population takes one step for all of its runs at every update and pays for the runs that
have finished as for the others, so it ends with its longest run, at the speed of the whole population.
:func:`replicate` therefore trains in rounds: a worker stops (checkpointing every run) once half of the
unfinished runs it started with have finished (:func:`~minimm.grid.plan.stop_when_training`), the others are
stopped when a worker is done and could take over part of their work, and the runs still unfinished are
dealt anew (:func:`~minimm.grid.plan.regroup`). A run's records do not change: resuming a run is exact, and a
run's records do not depend on which runs share its population, only on whether it trains alone (P = 1) or
stacked with others, and on whether its population trains motivation modules (a population of baselines
only runs another compiled update); both are kept (:func:`~minimm.grid.plan.run_classes`).
``tests/test_replicate.py`` checks this against populations that never change.

While the workers train, the driver shows a progress bar (:mod:`minimm.grid.progress`); when it ends, it adds
the session to ``experiment.json`` (:mod:`minimm.grid.experiment`): the minimm version, the configuration, the
seeds, the machine, the wall time and the agent-steps/s.

Before any worker starts, the driver checks what would otherwise fail in every worker, or hours later: the
run files and ``experiment.json`` (corrupt or foreign ones stop it), the deal (a resume that would change a
run's records, :func:`~minimm.grid.experiment.check_deal`), the settings, the memory the replay buffers
need, a second ``replicate`` on the same folder (the driver holds ``DIR/.replicate.lock``) or a process
training one of its runs, and whether the folder can be written. A worker that fails anyway reports its
error to the driver, which raises it once as :class:`WorkerError`, saying whether starting again can help.
"""

from __future__ import annotations

import errno
import fcntl
import math
import multiprocessing as mp
import multiprocessing.connection as mp_connection
import os
import signal
import sys
import time
import traceback
from pathlib import Path
from typing import Any, Sequence

from minimm import kernels
from minimm.config import Config
from minimm.errors import ResultsError, TooLargeError, UnresumableError, WorkerError
from minimm.grid.experiment import (
    check_deal,
    check_kernels,
    check_populations,
    code_revision,
    kernels_record,
    read_experiment,
    write_deal,
    write_experiment,
)
from minimm.grid.plan import Grid, episodes_on_disk, populations, regroup, stop_when_training
from minimm.grid.progress import GridOnDisk, ProgressBar
from minimm.run.records import run_name
from minimm.run.store import RunStore, remove_stale_temporaries

#: The driver's lock in the experiment directory: one ``replicate`` per folder at a time.
DRIVER_LOCK = ".replicate.lock"

#: OSError numbers that a worker's retry cannot fix (the folder is read-only or not ours), and those it can
#: once the disk has room again.
_NOT_WRITABLE = {errno.EROFS, errno.EACCES, errno.EPERM}
_FULL = {errno.ENOSPC, errno.EDQUOT}


def describe_failure(err: BaseException) -> dict[str, Any]:
    """What a worker sends its driver about the error that stopped it: ``message`` (one line), ``retry``
    (whether starting again can help) and, for a fault of the code, its ``traceback``."""
    if isinstance(err, ResultsError) and "being trained by another process" in str(err):
        return {"message": f"{err}; start again once it has ended", "retry": True, "traceback": None}
    if isinstance(err, ResultsError):
        return {"message": f"{err}; starting again will not help until the file is dealt with", "retry": False,
                "traceback": None}  # fmt: skip
    if isinstance(err, OSError) and err.errno in _FULL:
        return {"message": f"{err.filename}: {err.strerror}; the runs resume from their last checkpoints once "
                "there is room", "retry": True, "traceback": None}  # fmt: skip
    if isinstance(err, OSError) and err.errno in _NOT_WRITABLE:
        return {"message": f"{err.filename}: {err.strerror}; starting again will not help until the folder is "
                "writable", "retry": False, "traceback": None}  # fmt: skip
    if isinstance(err, (ValueError, TooLargeError)):
        return {"message": f"{err}; starting again will not help with these settings", "retry": False,
                "traceback": None}  # fmt: skip
    detail = "".join(traceback.format_exception(type(err), err, err.__traceback__))
    return {"message": f"{type(err).__name__}: {err}", "retry": False, "traceback": detail}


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


def _worker(
    configs: list[Config],
    out: str,
    parent: int,
    stop_at: int = 0,
    checkpoint_seconds: float | None = None,
    report: Any = None,
) -> None:
    """Train one population until at most ``stop_at`` of its runs are still training (0: to the end).

    SIGTERM and SIGINT (Ctrl-C reaches the whole process group) stop it after it has checkpointed every
    run at its last episode end; it exits when the parent process is gone (e.g. killed with -9). An error
    goes, described (:func:`describe_failure`), to the ``report`` connection, and the worker exits with
    status 1 without printing it: the driver reports it once.
    """
    try:
        _train_population(configs, out, parent, stop_at, checkpoint_seconds)
    except Exception as err:
        if report is None:
            raise
        report.send(describe_failure(err))
        report.close()
        sys.exit(1)


def _train_population(
    configs: list[Config], out: str, parent: int, stop_at: int, checkpoint_seconds: float | None
) -> None:
    from minimm.run.hooks import EachEpisode
    from minimm.run.trainer import CHECKPOINT_SECONDS, Trainer, default_hooks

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

    with Trainer(
        configs,
        out=out,
        hooks=[*default_hooks(configs), EachEpisode(orphan_check), EachEpisode(round_over)],
        checkpoint_seconds=CHECKPOINT_SECONDS if checkpoint_seconds is None else checkpoint_seconds,
        exact_population=False,  # the driver checked the session's first populations (check_populations)
    ) as trainer:
        stop.insert(0, trainer)
        if len(stop) > 1:  # signalled while the trainer was being built
            trainer.request_stop()
        trainer.run()


def replicate(
    grid: Grid,
    workers: int | None = None,
    progress: bool = True,
    poll_s: float = 5.0,
    regroup_runs: bool = True,
    checkpoint_seconds: float | None = None,
    restart_unresumable: bool = False,
    native_kernels: bool = False,
) -> None:
    """Train every run of ``grid`` that is not finished, ``workers`` populations in parallel.

    The workers run the portable kernels (:mod:`minimm.kernels`), so that a grid resumed on another CPU
    keeps its bits; ``native_kernels`` leaves the libraries their own choice for this session.

    With ``regroup_runs`` (the default) in rounds whose populations :func:`~minimm.grid.plan.regroup` deals;
    without, each population of :func:`~minimm.grid.plan.populations` trains to its end. ``checkpoint_seconds``:
    the workers' trainers' (default :data:`minimm.run.trainer.CHECKPOINT_SECONDS`). With ``restart_unresumable``,
    an unfinished run whose checkpoint is lost starts again from its first episode, its records moved aside
    (:meth:`~minimm.run.store.RunStore.set_aside_if_unresumable`); without, such a run is an error.

    Raises, before any worker starts (module docstring): ValueError for settings out of range,
    :class:`ResultsError` for an unusable file, a resume that would change records or a folder in use,
    :class:`~minimm.errors.TooLargeError` for buffers that cannot fit in memory, OSError for a folder
    that cannot be written; :class:`WorkerError` for a worker that failed.
    """
    if checkpoint_seconds is not None and not (math.isfinite(checkpoint_seconds) and checkpoint_seconds >= 0):
        raise ValueError(f"checkpoint_seconds must be a finite number >= 0, got {checkpoint_seconds!r}")
    if workers is not None and workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    names = [run_name(c) for c in grid.configs]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"the grid holds {', '.join(twice)} more than once")
    created = not grid.out.exists()
    grid.out.mkdir(parents=True, exist_ok=True)
    unresumable: list[RunStore] = []
    for c in grid.configs:  # refuse a corrupt or foreign file now, before any worker starts
        store = RunStore(grid.out, c)
        try:
            store.open()
        except UnresumableError as err:
            if not restart_unresumable:
                raise UnresumableError(
                    f"{err}; `minimm replicate --restart-unresumable` starts such runs anew, keeping their "
                    f"records in {grid.out / 'unresumable'}/"
                ) from err
            unresumable.append(store)
    experiment_path = grid.out / "experiment.json"
    previous = read_experiment(experiment_path)
    workers = workers or os.cpu_count() or 1
    with _driver_lock(grid.out, created):
        for store in unresumable:
            if store.held_elsewhere():
                raise ResultsError(f"{store.records_path} is being trained by another process")
            moved = store.set_aside_if_unresumable()
            if moved is not None:
                print(
                    f"{store.records_path.name}: no checkpoint to continue from; starting anew, "
                    f"the records so far kept in {moved}"
                )
            store.open()
        groups = regroup(grid, workers) if regroup_runs else populations(grid, workers)
        if regroup_runs and groups and not grid.configs[0].compile:
            # An eager run's records depend on every run beside it: where the populations first dealt give
            # each started run the population it started in, the session starts with them.
            first = populations(grid, workers)
            try:
                check_populations(grid, first)
                groups = first
            except ResultsError:
                pass  # refused below, naming a run
        if not groups:
            print(f"{grid.out}: every run of the grid ({len(grid.configs)}) has its episodes; nothing left to do")
            return
        busy = [RunStore(grid.out, c) for g in groups for c in g]
        busy = [store for store in busy if store.held_elsewhere()]
        if busy:
            raise ResultsError(f"{busy[0].records_path} is being trained by another process; wait for it to end")
        _check_grid_memory(grid, groups)
        check_kernels(grid, previous, episodes_on_disk(grid), kernels_record(native_kernels))
        deal = check_deal(grid, workers, previous, episodes_on_disk(grid))
        check_populations(grid, groups)
        remove_stale_temporaries(grid.out, "experiment.json")
        write_deal(grid, deal)  # before training: a driver killed with -9 still leaves it for the next start
        _train_rounds(grid, groups, workers, progress, poll_s, regroup_runs, checkpoint_seconds, native_kernels)


class _driver_lock:
    """Hold ``DIR/.replicate.lock`` (:data:`DRIVER_LOCK`) for a ``replicate`` session: a second one on the
    same folder is refused at once, with one line, instead of failing in every worker. With ``created`` (the
    session made the folder), a session refused before it wrote anything (e.g. buffers too large for the
    memory) removes the lock and the folder again: a refused command leaves the disk as it was."""

    def __init__(self, out: Path, created: bool = False) -> None:
        self.path = out / DRIVER_LOCK
        self.created = created
        self.file: Any = None

    def __enter__(self) -> None:
        self.file = open(self.path, "w")
        try:
            fcntl.flock(self.file, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self.file.close()
            raise ResultsError(
                f"{self.path.parent} is being replicated by another process (it holds {DRIVER_LOCK}); "
                "wait for it to end or use another --out"
            ) from None

    def __exit__(self, kind: object, *exc: object) -> None:
        self.file.close()
        if kind is not None and self.created and os.listdir(self.path.parent) == [DRIVER_LOCK]:
            self.path.unlink(missing_ok=True)
            try:
                self.path.parent.rmdir()
            except OSError:  # something appeared in it meanwhile: it stays
                pass


def _check_grid_memory(grid: Grid, groups: Sequence[Sequence[Config]]) -> None:
    """Refuse (:class:`~minimm.errors.TooLargeError`) populations whose replay buffers, all trained at
    once, cannot fit in the memory available."""
    from minimm.envs import make_population_env
    from minimm.run.memory import check_memory, replay_bytes

    env = make_population_env(grid.env, [0], noisy_tv=grid.configs[0].noisy_tv)
    try:
        dims = env.observation_dim, env.action_dim
    finally:
        env.close()
    needed = sum(replay_bytes(g, *dims) for g in groups)
    runs = sum(len(g) for g in groups)
    check_memory(needed, f"{len(groups)} population(s) of {runs} run(s) of buffer_size {grid.configs[0].buffer_size:,}")


def _train_rounds(
    grid: Grid,
    groups: list[list[Config]],
    workers: int,
    progress: bool,
    poll_s: float,
    regroup_runs: bool,
    checkpoint_seconds: float | None,
    native_kernels: bool = False,
) -> None:
    """The rounds of workers of :func:`replicate`, and the session's entry in ``experiment.json``."""
    code = code_revision()  # now: the files may change while the session runs
    start = time.perf_counter()
    disk = GridOnDisk(grid.configs, grid.out)
    steps_before = disk.agent_steps()
    bar = (
        ProgressBar(disk, f"replicate {grid.env} ({len(grid.configs)} runs, {len(groups)} workers)")
        if progress
        else None
    )
    # `kill` (SIGTERM) stops the grid like Ctrl-C: workers end, experiment.json records the session. The
    # first of them stops it; later ones are ignored until the session is recorded (StopOnce).
    stop_once = StopOnce()
    previous_handlers = {
        signum: signal.signal(signum, stop_once)
        for signum in (signal.SIGTERM, signal.SIGINT)
        if signum != signal.SIGINT or signal.getsignal(signum) is signal.default_int_handler  # an ignored one stays so
    }
    ctx = mp.get_context("spawn")
    procs: list[Any] = []
    most, rounds = 0, 0
    error: BaseException | None = None
    try:
        while groups:
            rounds += 1
            done = episodes_on_disk(grid)
            before = sum(done.values())
            stops = [stop_when_training(g, done) if regroup_runs else 0 for g in groups]
            pipes = [ctx.Pipe(duplex=False) for _ in groups]
            procs = [
                ctx.Process(
                    target=_worker, args=(g, str(grid.out), os.getpid(), s, checkpoint_seconds, send), daemon=True
                )
                for g, s, (_, send) in zip(groups, stops, pipes)
            ]
            with kernels.use(native_kernels):
                for p in procs:
                    p.start()
            for _, send in pipes:
                send.close()  # the worker holds its end; a worker gone without a word then reads as EOF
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
            failed = [
                k
                for k, p in enumerate(procs)
                if p.exitcode != 0 and not (k in stopped and p.exitcode == -signal.SIGTERM)
            ]
            if failed:
                raise _failure(groups, procs, pipes, failed)
            for receive, _ in pipes:
                receive.close()
            if not regroup_runs:
                break
            if sum(episodes_on_disk(grid).values()) <= before:
                raise RuntimeError("a round of workers ended without recording an episode")
            groups = regroup(grid, workers)
    except BaseException as err:
        error = err
        raise
    finally:
        stop_once.signalled = True  # stopping now: a signal from here on would only cut the stop short
        try:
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
            elapsed = time.perf_counter() - start
            steps = disk.agent_steps() - steps_before
            # A session that failed without training a step is no session: nothing to record (its wall time
            # would only add to the grid's). A stopped one (Ctrl-C, SIGTERM) is recorded.
            if error is None or isinstance(error, KeyboardInterrupt) or steps > 0:
                try:
                    write_experiment(
                        grid,
                        elapsed,
                        steps / elapsed if elapsed > 0 else None,
                        most,
                        code=code,
                        rounds=rounds if regroup_runs else None,
                        native_kernels=native_kernels,
                    )
                except (OSError, ResultsError):
                    if error is None:
                        raise
                    # The error in flight (e.g. a full disk, which also keeps this file from being written)
                    # is the one to report.
        finally:
            for signum, handler in previous_handlers.items():
                signal.signal(signum, handler)


def _failure(
    groups: Sequence[Sequence[Config]], procs: Sequence[Any], pipes: Sequence[Any], failed: list[int]
) -> WorkerError:
    """One :class:`WorkerError` for the workers ``failed`` of a round: their reports, each distinct message
    once."""
    reports = []
    for k in failed:
        receive = pipes[k][0]
        try:
            report = receive.recv() if receive.poll() else None
        except (EOFError, OSError):
            report = None
        if report is None:  # killed (e.g. -9, out of memory) before it could say anything
            code = procs[k].exitcode
            how = f"was killed by {signal.Signals(-code).name}" if code < 0 else f"exited with status {code}"
            report = {"message": f"a worker {how}; its runs resume from their last checkpoints on the next start",
                      "retry": True, "traceback": None}  # fmt: skip
        reports.append(report)
    messages = list(dict.fromkeys(r["message"] for r in reports))
    runs = [run_name(c) for k in failed for c in groups[k]]
    head = f"{len(failed)} of {len(procs)} worker(s) failed ({', '.join(runs)})"
    detail = next((r["traceback"] for r in reports if r["traceback"]), None)
    return WorkerError(f"{head}: {' | '.join(messages)}", retry=all(r["retry"] for r in reports), detail=detail)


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


class StopOnce:
    """The driver's handler of SIGINT and SIGTERM while its workers train: the first signal stops the grid
    as Ctrl-C does (:class:`KeyboardInterrupt`: the workers checkpoint and end, ``experiment.json`` records
    the session); every later one is ignored. A second Ctrl-C, pressed while the driver waits for its
    workers' stop-time checkpoints, would otherwise interrupt that wait and keep the session out of
    ``experiment.json`` (the workers, which get Ctrl-C too, only ask their trainers to stop again)."""

    def __init__(self) -> None:
        self.signalled = False

    def __call__(self, signum: int, frame: Any) -> None:
        if not self.signalled:
            self.signalled = True
            raise KeyboardInterrupt


def raise_keyboard_interrupt(signum: int, frame: Any) -> None:
    """The drivers' SIGTERM handler: ``kill`` stops a grid as Ctrl-C does (the workers checkpoint and end,
    ``experiment.json`` records the session)."""
    raise KeyboardInterrupt
