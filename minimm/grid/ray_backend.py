"""Run the paper's grid on a Ray cluster: ``minimm replicate ENV --backend ray [--address auto|HOST:PORT]``.

Each population of runs becomes one Ray task that declares one CPU (it trains on one torch thread). The
tasks write to the experiment directory exactly as the local worker processes of :mod:`minimm.grid.local`
do, so the directory must be one path that every node sees (a shared filesystem; on one machine any local
folder will do). A task whose worker process or node dies is retried by Ray (``max_retries``), and the
retry continues every run of its population from its last checkpoint, so nothing finished is lost. Runs
already complete on disk are skipped.

How the grid is split. A run cannot be split: each step depends on the update before it. A population of
P runs on one core trains more agent-steps per second than one run does, but each of its runs advances
more slowly. On a cluster cores are usually plentiful, so the default is the split that finishes first:
one population per CPU of the cluster, and at least one run each, i.e. ``min(runs, CPUs)`` populations
(on 15 CPUs or more, each of the Half Cheetah grid's 15 runs gets a CPU of its own; more CPUs do not help
a grid of 15 runs). With fewer CPUs than runs, every CPU gets a population. ``populations=`` overrides
it, e.g. to spend fewer CPU-hours on fewer, larger populations. The split is dealt from the whole grid
(finished runs stay in their population, idle), so a resumed grid trains the populations it started with
and its records do not change: a population's records depend in the last bits of float arithmetic on who
is in it (appendix E).

Ray runs its workers at niceness 15 by default (``RAY_worker_niceness`` in the environment of ``ray start``
changes it): on a machine shared with other programs they give way, as the local backend's do not.

Ray is an optional dependency (``pip install 'minimm[ray]'``); nothing here imports it until it is used.
"""

from __future__ import annotations

import os
import platform
import secrets
import signal
import threading
import time
from pathlib import Path
from typing import Any

from minimm import kernels
from minimm.config import Config
from minimm.errors import RayNotInstalledError, ResultsError, WorkerError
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
from minimm.grid.local import configure_worker_torch, describe_failure, raise_keyboard_interrupt
from minimm.grid.plan import Grid, episodes_on_disk
from minimm.grid.plan import populations as grid_populations
from minimm.grid.progress import GridOnDisk, ProgressBar
from minimm.run.records import run_name
from minimm.run.store import RunStore

#: How to get Ray, said by every error about its absence.
INSTALL_HINT = "pip install 'minimm[ray]'"

#: Retries of a population whose worker process (or node) died; each retry resumes from the checkpoints.
DEFAULT_MAX_RETRIES = 3


def import_ray() -> Any:
    """The ``ray`` module, or :class:`RayNotInstalledError` saying how to install it."""
    try:
        import ray
    except ImportError as err:
        raise RayNotInstalledError(
            f"the Ray backend needs Ray, which is not installed ({err}); install it with: {INSTALL_HINT}"
        ) from err
    return ray


#: Local starts of Ray tried before giving up (see :func:`start_ray`).
START_ATTEMPTS = 3


def start_ray(
    address: str | None = None, num_cpus: int | None = None, temp_dir: str | None = None, attempts: int = START_ATTEMPTS
) -> bool:
    """Connect to the cluster at ``address`` (``"auto"``, ``"HOST:PORT"``; ``None`` with ``RAY_ADDRESS``
    set: that one), or else start a private local instance with ``num_cpus`` CPUs (default: all cores)
    that keeps its sockets and logs in ``temp_dir`` (default: Ray's ``/tmp/ray``). Nothing goes to the
    network: no dashboard, no usage statistics. If Ray is already initialised in this process it is used
    as it is. Returns whether Ray was started here (the caller then shuts it down).

    Ray gives a new local instance 30 seconds to register its node, and takes no setting for it (Ray
    2.60: ``raylet_start_wait_time_s = 30`` in ``ray/_private/node.py``); on a heavily loaded machine that
    can run out ("The current node timed out during startup"), so a local start is tried up to ``attempts``
    times, each after shutting down what the last one started. Any other error, or the timeout on the last
    attempt, is raised: a Ray that cannot start still fails.
    """
    ray = import_ray()
    if ray.is_initialized():
        return False
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    if address is not None or os.environ.get("RAY_ADDRESS"):
        if num_cpus is not None or temp_dir is not None:
            raise ValueError("num_cpus and temp_dir apply to a local Ray instance, not to a cluster one connects to")
        ray.init(address=address, log_to_driver=False)
        return True
    for attempt in range(1, attempts + 1):
        try:
            ray.init(
                address="local", num_cpus=num_cpus, include_dashboard=False, log_to_driver=False, _temp_dir=temp_dir
            )
            return True
        except Exception as err:  # Ray raises a bare Exception for this timeout
            if "timed out during startup" not in str(err) or attempt == attempts:
                raise
            ray.shutdown()
    raise AssertionError("unreachable")


def cluster_cpus() -> int:
    """CPUs the connected Ray cluster declares (at least 1)."""
    return max(1, int(import_ray().cluster_resources().get("CPU", 1)))


def plan_populations(grid: Grid, cpus: int, populations: int | None = None) -> list[list[Config]]:
    """The populations to train: the whole grid dealt into ``populations`` groups (default
    ``min(runs, cpus)``: one per CPU, at least one run each), keeping the groups with an unfinished run."""
    if populations is not None and populations < 1:
        raise ValueError(f"populations must be >= 1, got {populations}")
    if cpus < 1:
        raise ValueError(f"cpus must be >= 1, got {cpus}")
    count = populations if populations is not None else min(len(grid.configs), cpus)
    return grid_populations(grid, count)


def train_population(configs: list[Config], out: str, marker: str, marker_wait_s: float = 10.0) -> dict[str, Any]:
    """Ray task: train one population to completion in ``out``; report where it ran.

    ``marker`` is a file the driver wrote into ``out``: a node that cannot see it within ``marker_wait_s``
    seconds (a network filesystem may show a new file late) is not looking at the driver's folder (no
    shared filesystem), and the task stops before it writes anything.
    """
    from minimm.run.trainer import Trainer

    deadline = time.monotonic() + marker_wait_s
    while not (Path(out) / marker).exists() and time.monotonic() < deadline:
        time.sleep(0.5)
    if not (Path(out) / marker).exists():
        raise ResultsError(
            f"{out} on node {platform.node()} is not the driver's results folder: on several "
            "nodes, --out must be a path on a filesystem that every node shares"
        )
    configure_worker_torch()  # one thread: Ray gave this task one CPU
    start = time.perf_counter()
    with Trainer(configs, out=out) as trainer:
        trainer.run()
    return {
        "runs": [run_name(c) for c in configs],
        "pid": os.getpid(),
        "node": platform.node(),
        "agent_steps": trainer.agent_steps,
        "seconds": round(time.perf_counter() - start, 3),
    }


def replicate_ray(
    grid: Grid,
    address: str | None = None,
    populations: int | None = None,
    progress: bool = True,
    poll_s: float = 5.0,
    max_retries: int = DEFAULT_MAX_RETRIES,
    native_kernels: bool = False,
) -> list[dict[str, Any]]:
    """Train every unfinished run of ``grid`` as Ray tasks, one per population (:func:`plan_populations`),
    and add the session to ``experiment.json`` as :func:`minimm.grid.local.replicate` does. The tasks run
    the portable kernels (their ``runtime_env``), or with ``native_kernels`` the libraries' own choice.

    Returns what each population's task reported (runs, pid, node, agent-steps, seconds). Raises
    :class:`ResultsError` for a corrupt or foreign run file before Ray starts, and
    :class:`~minimm.errors.WorkerError` if a population failed other than by its worker dying (a dead
    worker's task is retried), its error once, saying whether starting again can help.
    """
    ray = import_ray()
    grid.out.mkdir(parents=True, exist_ok=True)
    for c in grid.configs:  # refuse a corrupt or foreign file now, before any task starts
        RunStore(grid.out, c).open()
    previous = read_experiment(grid.out / "experiment.json")  # a damaged one stops the grid now, not at its end
    out = grid.out.resolve()  # the tasks may run in another working directory, or on another node
    started = start_ray(address)
    try:
        cpus, nodes = cluster_cpus(), sum(1 for n in ray.nodes() if n.get("Alive"))
        groups = plan_populations(grid, cpus, populations)
        count = populations if populations is not None else min(len(grid.configs), cpus)
        if groups:  # a resume that would move a run to another class is refused (experiment.check_deal)
            check_kernels(grid, previous, episodes_on_disk(grid), kernels_record(native_kernels))
            deal = check_deal(grid, count, previous, episodes_on_disk(grid))
            check_populations(grid, groups)
            write_deal(grid, deal)
    except BaseException:
        if started:
            ray.shutdown()
        raise
    marker = out / f".ray-{secrets.token_hex(8)}"
    names: dict[Any, str] = {}
    pending: list[Any] = []
    reports: list[dict[str, Any]] = []
    failures: list[tuple[str, dict[str, Any]]] = []
    bar = None
    # ray.init replaces the SIGTERM handler, so ours goes in afterwards: `kill` stops the grid like Ctrl-C.
    in_main = threading.current_thread() is threading.main_thread()
    previous_handler = signal.signal(signal.SIGTERM, raise_keyboard_interrupt) if in_main else None
    code = code_revision()
    start = time.perf_counter()
    disk = GridOnDisk(grid.configs, grid.out)
    steps_before = disk.agent_steps()
    error: BaseException | None = None
    try:
        if progress:
            bar = ProgressBar(
                disk, f"replicate {grid.env} on Ray ({len(grid.configs)} runs, {len(groups)} populations, {cpus} CPUs)"
            )
        marker.write_text(f"written by the minimm replicate driver on {platform.node()}, pid {os.getpid()}\n")
        runtime_env = {"env_vars": kernels.variables(native_kernels)}  # set before the task's torch computes
        task = ray.remote(num_cpus=1, max_retries=max_retries, runtime_env=runtime_env)(train_population)
        for k, g in enumerate(groups):
            name = f"minimm {grid.env} population {k + 1}/{len(groups)}"  # also the worker's process title
            ref = task.options(name=name).remote(g, str(out), marker.name)
            names[ref] = name
            pending.append(ref)
        while pending:
            ready, pending = ray.wait(pending, num_returns=len(pending), timeout=poll_s)
            for ref in ready:
                try:
                    reports.append(ray.get(ref))
                except Exception as err:  # the task's own error, re-raised here: report it, let the others finish
                    # Ray wraps the task's exception; its cause is what the task raised.
                    failures.append((names[ref], describe_failure(getattr(err, "cause", None) or err)))
            if bar is not None:
                bar.refresh()
        if failures:
            messages = list(dict.fromkeys(report["message"] for _, report in failures))
            raise WorkerError(
                f"{len(failures)} of {len(groups)} population(s) failed ({', '.join(n for n, _ in failures)}): "
                + " | ".join(messages),
                retry=all(report["retry"] for _, report in failures),
                detail=next((report["traceback"] for _, report in failures if report["traceback"]), None),
            )
    except BaseException as err:
        error = err
        raise
    finally:
        for ref in pending:  # stopped early (Ctrl-C, SIGTERM): end the tasks still running
            ray.cancel(ref, force=True)
        if bar is not None:
            bar.close()
        if in_main and previous_handler is not None:
            signal.signal(signal.SIGTERM, previous_handler)
        marker.unlink(missing_ok=True)
        elapsed = time.perf_counter() - start
        steps = disk.agent_steps() - steps_before
        try:
            # As the local backend: a session that failed without a step is not recorded.
            if error is None or isinstance(error, KeyboardInterrupt) or steps > 0:
                write_experiment(
                    grid,
                    elapsed,
                    steps / elapsed if elapsed > 0 else None,
                    len(groups),
                    backend={"backend": "ray", "cluster_cpus": cpus, "cluster_nodes": nodes},
                    code=code,
                    native_kernels=native_kernels,
                )
        except (OSError, ResultsError):
            if error is None:
                raise
        finally:
            if started:
                ray.shutdown()
    return reports


__all__ = [
    "INSTALL_HINT",
    "DEFAULT_MAX_RETRIES",
    "START_ATTEMPTS",
    "import_ray",
    "start_ray",
    "cluster_cpus",
    "plan_populations",
    "train_population",
    "replicate_ray",
]
