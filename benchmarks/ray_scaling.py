"""Grid throughput on Ray with 1 and 2 CPUs, and Half Cheetah's rate per core (the book's appendix F).

What is measured, side by side in one run:

* **Ray, 1 vs 2 workers.** One small Mountain Car grid (4 agents × 2 seeds, ``--episodes`` episodes of at
  most 200 steps, ``compile=False``) split into the same 2 populations, trained by
  :func:`minimm.grid.ray_backend.replicate_ray` on a local Ray instance of 1 CPU (the two tasks run one after
  the other) and then of 2 CPUs (side by side), its workers at niceness 0 (Ray's default is 15). The
  rate is the grid's training steps (the records' ``train_length`` summed) over the wall time of
  ``replicate_ray``; Ray's start and its workers' imports are not timed (a warm-up task on every worker
  imports minimm first).
* **Half Cheetah per core.** ``Trainer`` with the Half Cheetah preset (``compile=True``, as the paper-scale
  grid runs) for P = 1 (one gated run) and P = 15 (the whole grid: 3 agents × 5 seeds) in this process on
  one thread, set up as a grid's worker (:func:`minimm.grid.local.configure_worker_torch`), 3 episodes of at
  most 300 steps per run. The first 150 steps per run (compilation, the buffers filling past a batch) are
  not timed; the next 600 per run are, with the test episodes that run beside them, one test step per
  training step as in the real protocol.

``--pause PATTERN`` stops (SIGSTOP) every other process whose command line contains PATTERN, and its
children, during each timed section only, and continues them (SIGCONT) right after, also on an error.

Usage::

    python benchmarks/ray_scaling.py                          # about 2 minutes on a 2-core machine
    python benchmarks/ray_scaling.py --pause "minimm replicate" --json ray_scaling.json
    python benchmarks/ray_scaling.py --parts ray --repeat 2    # the Ray pair twice, alternating 1 and 2 CPUs
"""

from __future__ import annotations

import argparse
import atexit
import json
import os
import platform
import signal
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
# Ray runs its workers at niceness 15 by default; timed beside other (niced) programs they would lose the
# cores to them, so the workers here run at the priority of the local backend's processes.
os.environ.setdefault("RAY_worker_niceness", "0")

import torch  # noqa: E402

torch.set_num_threads(1)

_STOPPED: set[int] = set()


def _continue_stopped() -> None:
    for pid in sorted(_STOPPED):
        try:
            os.kill(pid, signal.SIGCONT)
        except ProcessLookupError:
            pass
    _STOPPED.clear()


atexit.register(_continue_stopped)


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


def _parent(pid: int) -> int:
    try:
        return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
    except (OSError, IndexError, ValueError):
        return 0


def others_matching(pattern: str) -> list[int]:
    """Processes whose command line holds ``pattern``, and their descendants, not this process's family."""
    pids = [int(p.name) for p in Path("/proc").iterdir() if p.name.isdigit()]
    parent = {pid: _parent(pid) for pid in pids}
    mine, p = set(), os.getpid()
    while p > 1:  # this process and its ancestors (the shell that started it holds the pattern too)
        mine.add(p)
        p = parent.get(p, 0)

    def under(pid: int, roots: set[int]) -> bool:
        while pid > 1:
            if pid in roots:
                return True
            pid = parent.get(pid, 0)
        return False

    roots = {pid for pid in pids if pid not in mine and pattern in _cmdline(pid)}
    return sorted(pid for pid in pids if pid not in mine and under(pid, roots) and not under(pid, {os.getpid()}))


@contextmanager
def paused(pattern: str | None) -> Iterator[list[int]]:
    """Stop the processes matching ``pattern`` (see :func:`others_matching`) for the ``with`` block."""
    pids = others_matching(pattern) if pattern else []
    try:
        for pid in pids:
            try:
                os.kill(pid, signal.SIGSTOP)
                _STOPPED.add(pid)
            except ProcessLookupError:
                pass
        yield pids
    finally:
        _continue_stopped()


def ray_grid_rate(cpus: int, episodes: int, pause: str | None) -> dict[str, Any]:
    """Agent-steps/s of the small Mountain Car grid on a local Ray instance of ``cpus`` CPUs."""
    import ray

    from minimm.grid.plan import make_grid
    from minimm.grid.ray_backend import replicate_ray, start_ray
    from minimm.run.records import load_experiment

    start_ray(num_cpus=cpus)
    try:
        warm = ray.remote(num_cpus=1)(_warm_worker)
        ray.get([warm.remote() for _ in range(cpus)])
        with tempfile.TemporaryDirectory() as tmp:
            grid = make_grid("mountaincar", runs=2, episodes=episodes, out=tmp, compile=False, max_episode_steps=200)
            with paused(pause) as stopped:
                t = time.perf_counter()
                reports = replicate_ray(grid, populations=2, progress=False, poll_s=0.2)
                elapsed = time.perf_counter() - t
            steps = sum(sum(r.records["train_length"]) for r in load_experiment(tmp))
    finally:
        ray.shutdown()
    return dict(
        cpus=cpus,
        populations=len(reports),
        runs=len(grid.configs),
        agent_steps=int(steps),
        seconds=round(elapsed, 2),
        agent_steps_per_s=round(steps / elapsed, 1),
        paused=len(stopped),
    )


def _warm_worker() -> int:
    import minimm.run.trainer  # noqa: F401 - the import (torch, gymnasium) is not part of the timing

    time.sleep(1.0)  # hold this worker so the next warm-up task lands on another
    return os.getpid()


def halfcheetah_rate(
    population: int, pause: str | None, warm_steps: int = 150, timed_steps: int = 600
) -> dict[str, Any]:
    """Agent-steps/s of P Half Cheetah runs in one process on one thread (P = 1: one gated run; 15: the grid),
    with PyTorch set up as in a grid's worker."""
    from minimm.grid.local import configure_worker_torch
    from minimm.grid.plan import make_grid
    from minimm.presets import preset
    from minimm.run.trainer import Trainer

    configure_worker_torch()

    if population == 15:
        configs = make_grid("halfcheetah", episodes=3, max_episode_steps=300).configs
    else:
        configs = [preset("halfcheetah", "gated", seed=s, episodes=3, max_episode_steps=300) for s in range(population)]
    trainer = Trainer(configs)
    t = time.perf_counter()
    trainer.run(max_agent_steps=warm_steps * population)  # compiles; the buffers fill past a batch
    warm_s = time.perf_counter() - t
    before = trainer.agent_steps
    with paused(pause) as stopped:
        t = time.perf_counter()
        trainer.run(max_agent_steps=timed_steps * population)
        elapsed = time.perf_counter() - t
    steps = trainer.agent_steps - before
    return dict(
        population=population,
        compile=configs[0].compile,
        agent_steps=steps,
        seconds=round(elapsed, 2),
        agent_steps_per_s=round(steps / elapsed, 1),
        warmup_s=round(warm_s, 1),
        paused=len(stopped),
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--episodes", type=int, default=10, help="episodes per run of the Ray grid (default 10)")
    parser.add_argument("--pause", default=None, help="stop processes whose command line holds this while timing")
    parser.add_argument("--json", type=Path, default=None, help="also write the results to this file")
    parser.add_argument("--parts", default="ray,halfcheetah", help="what to measure: ray, halfcheetah or both")
    parser.add_argument("--repeat", type=int, default=1, help="measure the Ray pair (1 CPU, 2 CPUs) this many times")
    args = parser.parse_args(argv)
    parts = set(args.parts.split(","))
    if not parts or parts - {"ray", "halfcheetah"}:
        parser.error(f"--parts takes ray, halfcheetah or ray,halfcheetah; got {args.parts!r}")
    result: dict[str, Any] = dict(
        started=time.strftime("%Y-%m-%dT%H:%M:%S"),
        machine=dict(
            cores=os.cpu_count(),
            platform=platform.platform(),
            python=platform.python_version(),
            torch=torch.__version__,
        ),
        load_average_before=os.getloadavg(),
    )
    if "ray" in parts:
        import ray

        result["ray"] = ray.__version__
        result["ray_grid"] = [
            ray_grid_rate(cpus, args.episodes, args.pause) for _ in range(args.repeat) for cpus in (1, 2)
        ]
        rate = {
            c: sum(r["agent_steps_per_s"] for r in result["ray_grid"] if r["cpus"] == c) / args.repeat for c in (1, 2)
        }
        result["ray_2_vs_1"] = round(rate[2] / rate[1], 2)
    if "halfcheetah" in parts:
        result["halfcheetah"] = [halfcheetah_rate(p, args.pause) for p in (1, 15)]
    result["load_average_after"] = os.getloadavg()
    text = json.dumps(result, indent=1)
    print(text)
    if args.json is not None:
        args.json.write_text(text + "\n")
    for r in result.get("ray_grid", []):
        print(
            f"Ray, {r['cpus']} CPU(s), {r['populations']} populations of {r['runs'] // r['populations']} runs: "
            f"{r['agent_steps_per_s']:.0f} agent-steps/s"
        )
    for r in result.get("halfcheetah", []):
        print(f"Half Cheetah, P = {r['population']} on one core: {r['agent_steps_per_s']:.0f} agent-steps/s")
    if "ray_2_vs_1" in result:
        print(f"ratio Ray 2 CPUs / 1 CPU: {result['ray_2_vs_1']}x")
    return 0


if __name__ == "__main__":
    from minimm import kernels

    kernels.apply()  # a grid worker's kernels (minimm.kernels), before torch computes; its children inherit them
    sys.exit(main())
