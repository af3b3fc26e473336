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
"""

from __future__ import annotations

import multiprocessing as mp
import multiprocessing.connection as mp_connection
import os
import signal
import time
from typing import Any, Sequence

from minimm.config import Config
from minimm.grid.experiment import code_revision, write_experiment
from minimm.grid.plan import Grid, episodes_on_disk, populations, regroup, stop_when_training
from minimm.grid.progress import GridOnDisk, ProgressBar
from minimm.run.records import run_name
from minimm.run.store import RunStore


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
    configs: list[Config], out: str, parent: int, stop_at: int = 0, checkpoint_seconds: float | None = None
) -> None:
    """Train one population until at most ``stop_at`` of its runs are still training (0: to the end).

    SIGTERM and SIGINT (Ctrl-C reaches the whole process group) stop it after it has checkpointed every
    run at its last episode end; it exits when the parent process is gone (e.g. killed with -9).
    """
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
) -> None:
    """Train every run of ``grid`` that is not finished, ``workers`` populations in parallel.

    With ``regroup_runs`` (the default) in rounds whose populations :func:`~minimm.grid.plan.regroup` deals;
    without, each population of :func:`~minimm.grid.plan.populations` trains to its end. ``checkpoint_seconds``:
    the workers' trainers' (default :data:`minimm.run.trainer.CHECKPOINT_SECONDS`). With ``restart_unresumable``,
    an unfinished run whose checkpoint is lost starts again from its first episode, its records moved aside
    (:meth:`~minimm.run.store.RunStore.set_aside_if_unresumable`); without, such a run is an error.
    """
    grid.out.mkdir(parents=True, exist_ok=True)
    for c in grid.configs:  # refuse a corrupt or foreign file now, before any worker starts
        store = RunStore(grid.out, c)
        if restart_unresumable:
            moved = store.set_aside_if_unresumable()
            if moved is not None:
                print(
                    f"{store.records_path.name}: no checkpoint to continue from; starting anew, "
                    f"the records so far kept in {moved}"
                )
        store.open()
    workers = workers or os.cpu_count() or 1
    groups = regroup(grid, workers) if regroup_runs else populations(grid, workers)
    if not groups:
        print(f"{grid.out}: every run of the grid ({len(grid.configs)}) has its episodes; nothing left to do")
        return
    code = code_revision()  # now: the files may change while the session runs
    start = time.perf_counter()
    disk = GridOnDisk(grid.configs, grid.out)
    steps_before = disk.agent_steps()
    bar = (
        ProgressBar(disk, f"replicate {grid.env} ({len(grid.configs)} runs, {len(groups)} workers)")
        if progress
        else None
    )
    # `kill` (SIGTERM) stops the grid like Ctrl-C: workers end, experiment.json records the session.
    previous_handler = signal.signal(signal.SIGTERM, raise_keyboard_interrupt)
    ctx = mp.get_context("spawn")
    procs: list[Any] = []
    most, rounds = 0, 0
    try:
        while groups:
            rounds += 1
            done = episodes_on_disk(grid)
            before = sum(done.values())
            stops = [stop_when_training(g, done) if regroup_runs else 0 for g in groups]
            procs = [
                ctx.Process(target=_worker, args=(g, str(grid.out), os.getpid(), s, checkpoint_seconds), daemon=True)
                for g, s in zip(groups, stops)
            ]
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
            failed = [
                p.exitcode
                for k, p in enumerate(procs)
                if p.exitcode != 0 and not (k in stopped and p.exitcode == -signal.SIGTERM)
            ]
            if failed:
                raise RuntimeError(
                    f"{len(failed)} worker(s) failed (exit codes {failed}); their runs resume on the next start"
                )
            if not regroup_runs:
                break
            if sum(episodes_on_disk(grid).values()) <= before:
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
        write_experiment(
            grid,
            elapsed,
            steps / elapsed if elapsed > 0 else None,
            most,
            code=code,
            rounds=rounds if regroup_runs else None,
        )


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


def raise_keyboard_interrupt(signum: int, frame: Any) -> None:
    """The drivers' SIGTERM handler: ``kill`` stops a grid as Ctrl-C does (the workers checkpoint and end,
    ``experiment.json`` records the session)."""
    raise KeyboardInterrupt
