"""A replication grid measured whole, beside the per-step rate of the same populations, in one run.

What is measured, for each configuration: the grid's rate, in training agent-steps per second, while
``minimm.grid.local.replicate`` trains it with everything a grid does (two worker processes, test episodes,
records files, checkpoints, the driver polling the disk), against the rate of the bare update loop of the
same two populations (act, environment step, store, update: what ``throughput.py`` times), side by side.

* ``mountaincar-999``: the Mountain Car grid as the paper has it, 4 agents x 10 seeds dealt to 2 workers
  (populations of 20), episodes to the environment's 999 steps: a grid's early life.
* ``mountaincar-150``: the same with episodes capped at 150 steps (``max_episode_steps``), the length a
  solved run reaches: a grid's later life, where every step carries more episode ends, tests, records and
  checkpoints.

For each configuration the bare loop runs first and again last: two processes (the grid's two
populations, one thread each, ``configure_worker_torch`` as in the grid's workers), started together,
warmed up (compilation, the buffer past a batch), then timed for ``--seconds``; the faster of the two runs
is the reference. The grid runs in between, in a fresh directory: it starts, and once every run has
recorded its first episode (compilation over) it trains ``--grid-seconds`` more, then it is stopped as
``kill`` stops it (each worker checkpoints its runs and exits). Its rate is taken from the records, over
the window from the moment each population's last run ended its first episode to its last recorded
episode end (training steps of the episodes that ended in it, divided by its length): the steady rate of
a grid's hours, which a start-up of a few seconds does not disturb. The session's own rate, start-up
included (what ``experiment.json`` records), is printed beside it.

Usage::

    python benchmarks/grid.py                 # both configurations, 7-9 minutes
    python benchmarks/grid.py --quick         # smoke run: 2 seeds per agent, a few seconds each
    python benchmarks/grid.py --profile mountaincar-150   # where one worker's time goes (needs py-spy)
    python benchmarks/grid.py --project DIR --ratio 0.8   # a finished grid's wall time, kept or regrouped

``--project`` measures the bare loop of Mountain Car populations of 2, 4, 10 and 20 (two processes side by
side, as a grid's two workers) and replays the finished grid in ``DIR`` (its runs' training steps) two
ways: populations as first dealt, each trained to its end (a population steps at the rate of its size
until its longest run is done), and in rounds as ``replicate`` regroups them. Rates between the measured
sizes are interpolated and multiplied by ``--ratio`` (the grid/step ratio of a grid.py run); each round
costs ``--restart`` seconds (new processes, compiled kernels from the cache, half an episode of every run
redone) and ``--compile`` more for a population size not seen before. It is a model: it says how much
regrouping saves on that grid's run lengths, not what a new grid will take.

The last line is ``grid/step ratio: X``, the smaller of the configurations' ratios. Ratios are meaningful
only side by side, in one run, on one machine; the load average is printed with every figure.
"""

from __future__ import annotations

import argparse
import collections
import json
import multiprocessing as mp
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from processes import report_failure, run_together  # noqa: E402  (benchmarks/processes.py, beside this script)

BARRIER_TIMEOUT_S = 900.0

#: name -> overrides of the Mountain Car preset
CONFIGURATIONS: dict[str, dict[str, Any]] = {
    "mountaincar-999": dict(max_episode_steps=None),
    "mountaincar-150": dict(max_episode_steps=150),
}

WORKERS = 2


def _load() -> str:
    return f"load {os.getloadavg()[0]:.2f}"


def make_benchmark_grid(name: str, runs: int, out: Path, episodes: int = 1000):
    from minimm.grid.plan import make_grid

    return make_grid("mountaincar", runs=runs, episodes=episodes, out=out, **CONFIGURATIONS[name])


# ----------------------------------------------------------------------------------------- bare loop
def _step_worker(configs: list, seconds: float, warmup: int, barrier: Any, queue: Any) -> None:
    """The bare update loop of one population (the trainer's loop without tests, records or checkpoints)."""
    try:
        from minimm.grid.local import configure_worker_torch

        configure_worker_torch()
        import numpy as np

        from minimm.agent.population import PopulationAgent
        from minimm.core.rng import environment_seeds
        from minimm.envs import make_population_env
        from minimm.run.trainer import training_step

        c = configs[0]
        limit = {} if c.max_episode_steps is None else {"max_episode_steps": c.max_episode_steps}
        env = make_population_env(c.env, [environment_seeds(x.seed)[0] for x in configs], **limit)
        agent = PopulationAgent(configs, env.observation_dim, env.action_dim)
        P = len(configs)
        idx = np.arange(P)
        obs = np.stack([env.reset(i) for i in range(P)])
        for i in range(P):
            agent.reset_noise(i)

        def run(steps: int) -> None:
            nonlocal obs
            for _ in range(steps):
                step = training_step(agent, env, obs, idx, c.bootstrap_truncation)
                obs = step.next_obs
                for i in np.flatnonzero(step.terminated | step.truncated):
                    obs[i] = env.reset(int(i))
                    agent.reset_noise(int(i))

        t = time.perf_counter()
        run(warmup)
        warmup_s = time.perf_counter() - t
        barrier.wait(BARRIER_TIMEOUT_S)
        steps, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            run(25)
            steps += 25
        t1 = time.perf_counter()
        queue.put(dict(ok=True, rate=steps * P / (t1 - t0), start=t0, end=t1, warmup_s=warmup_s))
    except BaseException:  # noqa: BLE001 - reported to the parent, which must not wait forever
        report_failure(barrier, queue)


def step_rate(ctx: Any, groups: list[list], seconds: float, warmup: int) -> dict[str, float]:
    """Agent-steps/s of the bare loop of ``groups``, one process each, summed."""
    results = run_together(ctx, _step_worker, [(g, seconds, warmup) for g in groups], "bare loop")
    overlap = max(0.0, min(r["end"] for r in results) - max(r["start"] for r in results)) / max(
        r["end"] - r["start"] for r in results
    )
    return dict(rate=sum(r["rate"] for r in results), overlap=overlap, warmup_s=max(r["warmup_s"] for r in results))


# ---------------------------------------------------------------------------------------------- grid
def _grid_driver(name: str, runs: int, out: str) -> None:
    from minimm.grid.local import replicate

    try:
        replicate(make_benchmark_grid(name, runs, Path(out)), workers=WORKERS, progress=False, poll_s=1.0)
    except KeyboardInterrupt:  # stopped by the benchmark (SIGTERM), as `kill` stops a grid
        pass


def _records(out: Path, grid: Any) -> list:
    from minimm.run.records import load_run, run_name

    return [load_run(out / f"{run_name(c)}.json") for c in grid.configs if (out / f"{run_name(c)}.json").exists()]


def windowed_rate(runs_by_group: list[list]) -> tuple[float, float]:
    """(agent-steps/s, window seconds) of populations from their runs' records: per population, the
    training steps of the episodes that ended after its last run's first episode end, up to its last
    episode end, over that window's length; rates summed over the populations."""
    total, windows = 0.0, []
    for runs in runs_by_group:
        ends = [r.records["wall_time"] for r in runs]
        t1 = max(w[0] for w in ends)
        t2 = max(w[-1] for w in ends)
        steps = sum(n for r in runs for w, n in zip(r.records["wall_time"], r.records["train_length"]) if t1 < w <= t2)
        total += steps / (t2 - t1)
        windows.append(t2 - t1)
    return total, min(windows)


def grid_rate(ctx: Any, name: str, runs: int, seconds: float, base: Path) -> dict[str, Any]:
    """Train the grid until every run has an episode, then ``seconds`` more; stop it as `kill` does."""
    from minimm.grid.plan import split
    from minimm.run.records import run_name

    out = Path(tempfile.mkdtemp(prefix=f"grid-{name}-", dir=base))
    grid = make_benchmark_grid(name, runs, out)
    load_start = os.getloadavg()[0]
    driver = ctx.Process(target=_grid_driver, args=(name, runs, str(out)))
    t0 = time.perf_counter()
    driver.start()
    try:
        while len(_records(out, grid)) < len(grid.configs) or min(r.episodes for r in _safe(out, grid)) < 1:
            if not driver.is_alive():
                raise RuntimeError(f"the grid's driver ended early (exit code {driver.exitcode})")
            time.sleep(0.5)
        started = time.perf_counter() - t0
        time.sleep(seconds)
    finally:
        if driver.is_alive():
            driver.terminate()
        driver.join()
    records = {run_name(r.config): r for r in _records(out, grid)}
    groups = [[records[run_name(c)] for c in g] for g in split(grid.configs, WORKERS)]
    rate, window = windowed_rate(groups)
    experiment = json.loads((out / "experiment.json").read_text())
    (session,) = experiment["sessions"]
    episodes = sum(r.episodes for r in records.values())
    checkpoints = sum(1 for _ in out.glob("*.ckpt"))
    shutil.rmtree(out, ignore_errors=True)
    return dict(
        rate=rate,
        window=window,
        session_rate=session["agent_steps_per_s"],
        session_s=session["wall_time_s"],
        started_s=started,
        episodes=episodes,
        checkpoints=checkpoints,
        load_start=load_start,
        load_end=os.getloadavg()[0],
    )


def _safe(out: Path, grid: Any) -> list:
    from minimm.errors import ResultsError

    try:
        return _records(out, grid)
    except ResultsError:  # caught mid-write
        return []


# ------------------------------------------------------------------------------------------- profile
def _profile_target(name: str, runs: int, out: str, warmup_steps: int, ready: Any) -> None:
    """One worker's population of the grid, trained as a worker trains it (records, tests, checkpoints)."""
    from minimm.grid.local import configure_worker_torch
    from minimm.grid.plan import split
    from minimm.run.trainer import Trainer

    configure_worker_torch()
    grid = make_benchmark_grid(name, runs, Path(out))
    trainer = Trainer(split(grid.configs, WORKERS)[0], out=out)
    trainer.run(max_agent_steps=warmup_steps)
    ready.set()
    trainer.run()


def summarize_profile(path: Path, top: int = 18) -> str:
    """The heaviest frames of a py-spy raw profile: minimm's functions by inclusive share, and all by own share."""
    own: collections.Counter = collections.Counter()
    inclusive: collections.Counter = collections.Counter()
    total = 0
    for line in path.read_text().splitlines():
        if not line.strip():
            continue
        stack, count = line.rsplit(" ", 1)
        n = int(count)
        total += n
        frames = [re.sub(r":\d+\)$", ")", f) for f in stack.split(";")]
        own[frames[-1]] += n
        for f in set(frames):
            inclusive[f] += n
    lines = [f"{total} samples", "inclusive (minimm):"]
    lines += [f"  {100 * n / total:5.1f} %  {f}" for f, n in inclusive.most_common() if "minimm/" in f][:top]
    lines.append("own:")
    lines += [f"  {100 * n / total:5.1f} %  {f}" for f, n in own.most_common(top)]
    return "\n".join(lines)


def profile(ctx: Any, name: str, runs: int, seconds: float, base: Path) -> int:
    spy = shutil.which("py-spy") or str(Path(sys.executable).with_name("py-spy"))
    if not Path(spy).exists():
        print("py-spy not found: pip install py-spy", file=sys.stderr)
        return 2
    out = Path(tempfile.mkdtemp(prefix=f"profile-{name}-", dir=base))
    ready = ctx.Event()
    target = ctx.Process(target=_profile_target, args=(name, runs, str(out), 400 * 2 * runs, ready), daemon=True)
    target.start()
    try:
        ready.wait(BARRIER_TIMEOUT_S)
        raw = out / "profile.txt"
        print(f"profiling {name}, one worker's population of {2 * runs} runs, {seconds:g} s, {_load()}", flush=True)
        subprocess.run(
            [
                spy,
                "record",
                "--pid",
                str(target.pid),
                "--duration",
                str(int(seconds)),
                "--rate",
                "200",
                "--format",
                "raw",
                "--nonblocking",
                "-o",
                str(raw),
            ],
            check=True,
            capture_output=True,
        )
        print(summarize_profile(raw))
        print(_load())
    finally:
        target.kill()
        target.join()
        shutil.rmtree(out, ignore_errors=True)
    return 0


# -------------------------------------------------------------------------------------------- project
def _deal(runs: list, workers: int) -> list[list]:
    groups: list[list] = [[] for _ in range(max(1, min(workers, len(runs))))]
    for k, r in enumerate(runs):
        groups[k % len(groups)].append(r)
    return groups


def kept_seconds(steps: list[float], rate: Any, workers: int) -> float:
    """Populations as first dealt, each to its longest run, at ``rate(P)`` agent-steps/s per population."""
    return max(max(steps[k] for k in g) * len(g) / rate(len(g)) for g in _deal(list(range(len(steps))), workers))


def regrouped_seconds(
    steps: list[float], redo: list[float], rate: Any, workers: int, restart: float, compile_s: float
) -> tuple[float, int]:
    """Rounds as :func:`minimm.grid.local.replicate` runs them (one stacked, motivated class): the unfinished
    runs dealt anew, a population of at least two; a worker stops once half of the (four or more) runs it
    started with are done; the round ends when a worker stops, or is done while another holds two unfinished
    runs or more. Each round costs ``restart`` seconds plus ``redo`` steps of every run it continues."""
    left = [float(x) for x in steps]
    seconds, rounds, sizes_seen = 0.0, 0, set()
    while any(x > 0 for x in left):
        groups = _deal([k for k, x in enumerate(left) if x > 0], workers)
        rounds += 1
        sizes = [max(2, len(g)) for g in groups]
        seconds += restart + (compile_s if set(sizes) - sizes_seen else 0.0)
        sizes_seen |= set(sizes)
        for g in groups:
            for k in g:
                left[k] += redo[k] if rounds > 1 else 0.0
        speed = [rate(n) / n for n in sizes]  # steps per second of each run in the population
        stop_at = [len(g) // 2 if len(g) >= 4 else 0 for g in groups]
        running = list(range(len(groups)))
        while running:
            active = {j: [k for k in groups[j] if left[k] > 0] for j in running}
            dt = min(min(left[k] for k in a) / speed[j] for j, a in active.items() if a)
            for j, a in active.items():
                for k in a:
                    left[k] = max(0.0, left[k] - dt * speed[j]) if left[k] - dt * speed[j] > 1e-6 else 0.0
            seconds += dt
            active = {j: [k for k in groups[j] if left[k] > 0] for j in running}
            ended = [j for j, a in active.items() if not a or (stop_at[j] and len(a) <= stop_at[j])]
            if not ended:
                continue
            if any(active[j] for j in ended) or any(len(active[j]) >= 2 for j in running if j not in ended):
                break  # a new round
            running = [j for j in running if j not in ended]
    return seconds, rounds


def project(ctx: Any, directory: Path, ratio: float, seconds: float, restart: float, compile_s: float) -> int:
    import numpy as np

    from minimm.kinds import AGENT_KINDS
    from minimm.presets import preset
    from minimm.run.records import load_experiment

    # in the order make_grid deals them: agent by agent, seed by seed
    runs = sorted(load_experiment(directory), key=lambda r: (AGENT_KINDS.index(r.config.agent), r.config.seed))
    steps = [float(sum(r.records["train_length"])) for r in runs]
    redo = [0.5 * float(np.mean(r.records["train_length"][-100:])) for r in runs]
    kinds = ["baseline", "forward_model", "meta_critic", "gated"]
    sizes, rates = [2, 4, 10, 20], []
    print(
        f"{directory}: {len(runs)} runs, {sum(steps) / 1e6:.2f} M training steps, the longest {max(steps) / 1e6:.2f} M; "
        f"{_load()}",
        flush=True,
    )
    for P in sizes:
        groups = [[preset("mountaincar", kinds[k % 4], seed=100 * w + k) for k in range(P)] for w in range(WORKERS)]
        r = step_rate(ctx, groups, seconds, 300)
        rates.append(r["rate"] / WORKERS)
        print(f"  bare loop, {WORKERS} populations of {P}: {r['rate']:,.0f} agent-steps/s ({_load()})", flush=True)

    def rate(P: int) -> float:
        return ratio * float(np.interp(P, sizes, rates))

    kept = kept_seconds(steps, rate, WORKERS)
    regrouped, rounds = regrouped_seconds(steps, redo, rate, WORKERS, restart, compile_s)
    print(
        f"projected at {ratio:g} x the bare loop's rates: populations kept to their end {kept / 3600:.2f} h; "
        f"regrouped {regrouped / 3600:.2f} h in {rounds} rounds"
    )
    return 0


# -------------------------------------------------------------------------------------------- driver
def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seconds", type=float, default=15.0, help="timed seconds of each bare-loop run (default 15)")
    parser.add_argument(
        "--grid-seconds",
        type=float,
        default=75.0,
        help="seconds the grid trains after every run's first episode (default 75)",
    )
    parser.add_argument("--runs", type=int, default=10, help="seeds per agent (default 10: populations of 20)")
    parser.add_argument(
        "--configurations", default=",".join(CONFIGURATIONS), help=f"comma-separated, of {', '.join(CONFIGURATIONS)}"
    )
    parser.add_argument("--quick", action="store_true", help="smoke run: 2 seeds per agent, a few seconds each")
    parser.add_argument(
        "--profile",
        choices=CONFIGURATIONS,
        default=None,
        help="instead: profile one worker of this configuration with py-spy for --grid-seconds",
    )
    parser.add_argument(
        "--dir", type=Path, default=None, help="where the grids are written (default: a temporary folder)"
    )
    parser.add_argument(
        "--project",
        type=Path,
        default=None,
        metavar="DIR",
        help="instead: project the wall time of the finished grid in DIR, kept or regrouped",
    )
    parser.add_argument("--ratio", type=float, default=1.0, help="with --project: the grid/step ratio (default 1)")
    parser.add_argument("--restart", type=float, default=20.0, help="with --project: seconds per round (default 20)")
    parser.add_argument(
        "--compile",
        type=float,
        default=60.0,
        help="with --project: seconds more for a population size not yet compiled (default 60)",
    )
    args = parser.parse_args(argv)
    if args.quick:
        args.seconds, args.grid_seconds, args.runs = 3.0, 12.0, 2
    warmup = 300
    ctx = mp.get_context("spawn")
    base = args.dir or Path(tempfile.mkdtemp(prefix="minimm-grid-bench-"))
    base.mkdir(parents=True, exist_ok=True)
    if args.profile:
        return profile(ctx, args.profile, args.runs, args.grid_seconds, base)
    if args.project:
        return project(ctx, args.project, args.ratio, args.seconds, args.restart, args.compile)

    import torch

    from minimm.grid.plan import split

    names = [n.strip() for n in args.configurations.split(",") if n.strip()]
    print(
        f"python {sys.version.split()[0]}, torch {torch.__version__}, {os.cpu_count()} cores, {_load()} at start; "
        f"{4 * args.runs} runs on {WORKERS} workers, bare loop {args.seconds:g} s x 2, grid {args.grid_seconds:g} s",
        flush=True,
    )
    rows = []
    for name in names:
        groups = split(make_benchmark_grid(name, args.runs, base).configs, WORKERS)
        print(f"  {name}: bare loop ({_load()}) ...", file=sys.stderr, flush=True)
        first = step_rate(ctx, groups, args.seconds, warmup)
        print(f"  {name}: grid ({_load()}) ...", file=sys.stderr, flush=True)
        grid = grid_rate(ctx, name, args.runs, args.grid_seconds, base)
        print(f"  {name}: bare loop again ({_load()}) ...", file=sys.stderr, flush=True)
        last = step_rate(ctx, groups, args.seconds, warmup)
        step = max(first["rate"], last["rate"])
        rows.append((name, step, first, last, grid))
    if args.dir is None:
        shutil.rmtree(base, ignore_errors=True)

    print()
    header = f"{'configuration':18s} {'bare loop':>11s} {'grid':>9s} {'ratio':>6s} {'grid session':>13s}"
    print(header)
    print("-" * len(header))
    for name, step, first, last, grid in rows:
        print(f"{name:18s} {step:11,.0f} {grid['rate']:9,.0f} {grid['rate'] / step:6.2f} {grid['session_rate']:13,.0f}")
    print(
        "(agent-steps/s; bare loop: the faster of its two runs; grid: its steady window; grid session: the whole\n"
        " session from start to stop, start-up included)"
    )
    print()
    for name, step, first, last, grid in rows:
        print(
            f"  {name}: bare loop {first['rate']:,.0f} then {last['rate']:,.0f} (processes overlapped "
            f"{100 * min(first['overlap'], last['overlap']):.0f} %); grid window {grid['window']:.0f} s, "
            f"{grid['episodes']} episodes, first episodes after {grid['started_s']:.0f} s, session "
            f"{grid['session_s']:.0f} s; load {grid['load_start']:.2f} -> {grid['load_end']:.2f}"
        )
    print(f"{_load()} at the end")
    ratio = min(grid["rate"] / step for _, step, _, _, grid in rows)
    print(f"grid/step ratio: {ratio:.2f}")
    return 0


if __name__ == "__main__":
    from minimm import kernels

    kernels.apply()  # a grid worker's kernels (minimm.kernels), before torch computes; its children inherit them
    sys.exit(main())
