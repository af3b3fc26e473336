"""What the portable kernels cost: a grid worker's rate with them and with the CPU's native kernels, side by
side in one run.

Every process whose bits minimm commits runs PyTorch, MKL and oneDNN pinned to AVX2 (:mod:`minimm.kernels`);
``--native-kernels`` lets them pick their own. This script trains the same population both ways, each in a
fresh process set up as a grid's worker (one thread, :func:`minimm.grid.local.configure_worker_torch`, the
setting applied before torch loads, each setting with its own inductor cache), alternating the settings
(``--rounds`` pairs, native first in odd pairs), and takes each setting's rate over every episode after the
first (compilation over): training agent-steps of those episodes over the wall time between their ends, as
the records hold them. The last line is ``portable / native: X`` (the medians' ratio); on a CPU whose best
kernels are AVX2 the two settings run the same kernels and X is 1 within noise.

Usage::

    python benchmarks/kernels.py                               # Mountain Car, gated and baseline, P = 20
    python benchmarks/kernels.py --env halfcheetah --runs 5 --episodes 3 --max-episode-steps 300
    python benchmarks/kernels.py --json benchmarks/results/kernels.json

Measure with nothing else running (pause a grid with ``kill -STOP``); the load average is printed.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]


def child(args: argparse.Namespace) -> None:
    """One measurement, in this (fresh) process: the setting first, then torch."""
    from minimm import kernels

    kernels.apply(native=args.child == "native")
    import torch

    from minimm.grid.local import configure_worker_torch
    from minimm.presets import preset
    from minimm.run.trainer import Trainer

    configure_worker_torch()
    configs = [
        preset(args.env, agent, seed=seed, episodes=args.episodes, max_episode_steps=args.max_episode_steps)
        for agent in args.agents.split(",")
        for seed in range(args.runs)
    ]
    with tempfile.TemporaryDirectory() as out, Trainer(configs, out=out) as trainer:
        runs = trainer.run()
    # Episodes end together in a population (a fixed length), so the first run's clock is the population's.
    wall = runs[0].records["wall_time"]
    steps = sum(sum(run.records["train_length"][1:]) for run in runs)
    print(
        json.dumps(
            {
                "setting": args.child,
                "aten": torch.backends.cpu.get_cpu_capability(),
                "mkl": kernels.mkl_branch(),
                "agent_steps_per_s": steps / (wall[-1] - wall[0]),
            }
        )
    )


def machine() -> dict[str, Any]:
    """The CPU the numbers come from: its model name, vendor, best capability and core count."""
    from minimm import kernels

    model = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.partition(":")[2].strip()
                break
    except OSError:
        pass
    return {"cpu": model, "vendor": kernels.cpu_vendor(), "best": kernels.capability({}), "cores": os.cpu_count()}


def measure(setting: str, args: argparse.Namespace) -> dict[str, Any]:
    """One fresh process of ``setting``; its JSON line."""
    command = [sys.executable, __file__, "--child", setting, "--env", args.env, "--agents", args.agents]
    command += ["--runs", str(args.runs), "--episodes", str(args.episodes)]
    command += ["--max-episode-steps", str(args.max_episode_steps)]
    from minimm import kernels

    env = dict(os.environ)
    if kernels.SETTING_VARIABLE in env:  # started pinned (e.g. from the tests): each child sets its own up
        for name in (kernels.SETTING_VARIABLE, "TORCHINDUCTOR_CACHE_DIR", *kernels.PORTABLE):
            env.pop(name, None)
    env["PYTHONPATH"] = str(ROOT)
    done = subprocess.run(command, env=env, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", default="mountaincar")
    parser.add_argument("--agents", default="gated,baseline")
    parser.add_argument("--runs", type=int, default=10, help="seeds per agent (population: agents × runs)")
    parser.add_argument("--episodes", type=int, default=4, help="episodes per run; the first is not timed")
    parser.add_argument("--max-episode-steps", type=int, default=999)
    parser.add_argument("--rounds", type=int, default=2, help="pairs of measurements (one of each setting)")
    parser.add_argument("--json", help="write the numbers to this file")
    parser.add_argument("--child", choices=("portable-avx2", "native"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args)
        return
    print(f"load average before: {os.getloadavg()[0]:.2f}", flush=True)
    results: dict[str, list[float]] = {"portable-avx2": [], "native": []}
    capability: dict[str, str] = {}
    mkl: dict[str, str | None] = {}
    load_before = os.getloadavg()[0]
    for k in range(args.rounds):
        order = ("native", "portable-avx2") if k % 2 == 0 else ("portable-avx2", "native")
        for setting in order:
            got = measure(setting, args)
            results[setting].append(got["agent_steps_per_s"])
            capability[setting], mkl[setting] = got["aten"], got["mkl"]
            print(
                f"{setting:14s} (ATen {got['aten']}, MKL {got['mkl']}): {got['agent_steps_per_s']:8.1f} agent-steps/s",
                flush=True,
            )
    median = {s: statistics.median(v) for s, v in results.items()}
    ratio = median["portable-avx2"] / median["native"]
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    print(f"portable / native: {ratio:.3f}")
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(
            json.dumps(
                {
                    "settings": vars(args) | {"json": None},
                    "machine": machine(),
                    "load_average": [load_before, os.getloadavg()[0]],
                    "rates": results,
                    "aten": capability,
                    "mkl": mkl,
                    "ratio": ratio,
                },
                indent=1,
            )
            + "\n"
        )


if __name__ == "__main__":
    main()
