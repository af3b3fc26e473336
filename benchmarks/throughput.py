"""Throughput of minimm's population agent against stable-baselines3 DDPG on Mountain Car.

What is measured: agent-steps per second of the whole training loop, one update per environment step, so
one agent-step is one action, one environment step, one stored transition and one update of that agent
(for minimm's gated agent the update includes the DDPG update with the intrinsic reward recomputed on the
minibatch, and the online step of the forward model and the meta-critic).

* minimm: ``PopulationAgent`` of P gated agents with the Mountain Car preset (actor/critic 40-30, forward
  model and meta-critic 50-30, batch 64, ``compile=True``) and ``make_population_env("mountaincar")``,
  stepped in a loop: act with noise, ``env.step``, ``agent.observe``, reset the environments that ended.
  Configurations: P = 1, 8, 40 in one process on one thread; P = 40 on both cores as two processes of
  P = 20 with one thread each, started together, their rates summed; and P = 40 in one process on two
  threads, for comparison.
* stable-baselines3: ``DDPG("MlpPolicy")`` on ``MountainCarContinuous-v0`` (net_arch [64, 64], batch 64,
  train_freq 1, gradient_steps 1, learning_starts 100, Gaussian action noise σ = 0.2, one thread, CPU);
  ``model.learn`` is timed over a fixed number of steps after its learning_starts.

Every configuration runs in a fresh process (``spawn``). A warm-up (``torch.compile``, buffers filling past
the batch size) is not timed; a calibration of about a tenth of ``--seconds`` (all processes of a
configuration together) then fixes the number of timed steps so that the timed phase lasts about
``--seconds``.

Usage::

    python benchmarks/throughput.py               # about 15 s timed per configuration
    python benchmarks/throughput.py --seconds 10
    python benchmarks/throughput.py --quick       # smoke check, a few seconds per configuration

The last line printed is ``ratio minimm(P=40)/SB3: <value>x``, where minimm(P=40) is the faster of the two
P = 40 configurations that use both cores. stable-baselines3 runs first and again last, and the faster of
its two rates is the reference: on a shared machine a single slow reference would flatter the ratio.
Ratios are meaningful only side by side, in one run, on one machine.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import platform
import sys
import time
from dataclasses import dataclass
from typing import Any

from processes import report_failure, run_together  # benchmarks/processes.py, beside this script

BARRIER_TIMEOUT_S = 900.0


def _set_threads(threads: int) -> None:
    os.environ["OMP_NUM_THREADS"] = str(threads)
    import torch

    torch.set_num_threads(threads)
    try:
        torch.set_num_interop_threads(1)
    except RuntimeError:  # already set in this process
        pass


def _calibrate(run: Any, chunk: int, seconds: float) -> float:
    """Seconds per step, from chunks of ``chunk`` steps run for about a tenth of ``seconds`` (at least one)."""
    steps, t = 0, time.perf_counter()
    while True:
        run(chunk)
        steps += chunk
        elapsed = time.perf_counter() - t
        if elapsed >= 0.1 * seconds:
            return elapsed / steps


# --------------------------------------------------------------------------------------------- minimm
class _MinimmLoop:
    """P gated agents and their Mountain Car environments, stepped as the trainer steps them."""

    def __init__(self, population: int, first_seed: int) -> None:
        import numpy as np

        from minimm.agent.population import PopulationAgent
        from minimm.envs import make_population_env
        from minimm.presets import preset
        from minimm.run.trainer import training_step

        self.np, self.training_step = np, training_step
        seeds = list(range(first_seed, first_seed + population))
        configs = [preset("mountaincar", "gated", seed=s) for s in seeds]
        assert configs[0].compile and configs[0].batch_size == 64
        self.env = make_population_env("mountaincar", seeds)
        self.agent = PopulationAgent(configs, self.env.observation_dim, self.env.action_dim)
        self.idx = np.arange(population)
        self.obs = np.stack([self.env.reset(i) for i in range(population)])
        for i in range(population):
            self.agent.reset_noise(i)

    def run(self, steps: int) -> None:
        np, env, agent, idx, training_step = self.np, self.env, self.agent, self.idx, self.training_step
        obs = self.obs
        for _ in range(steps):
            step = training_step(agent, env, obs, idx)  # the trainer's step: a time limit is terminal
            obs = step.next_obs
            for i in np.flatnonzero(step.terminated | step.truncated):
                obs[i] = env.reset(int(i))
                agent.reset_noise(int(i))
        self.obs = obs


def _minimm_worker(
    population: int,
    first_seed: int,
    threads: int,
    seconds: float,
    warmup: int,
    calibration: int,
    barrier: Any,
    queue: Any,
) -> None:
    try:
        _set_threads(threads)
        loop = _MinimmLoop(population, first_seed)
        t = time.perf_counter()
        loop.run(warmup)  # compiles the update and the actor; fills the buffer past the batch size
        warmup_s = time.perf_counter() - t
        barrier.wait(BARRIER_TIMEOUT_S)
        per_step = _calibrate(loop.run, calibration, seconds)
        steps = max(calibration, int(round(seconds / per_step)))
        barrier.wait(BARRIER_TIMEOUT_S)
        t0 = time.perf_counter()
        loop.run(steps)
        t1 = time.perf_counter()
        queue.put(
            dict(
                ok=True,
                population=population,
                steps=steps,
                elapsed=t1 - t0,
                start=t0,
                end=t1,
                warmup_s=warmup_s,
                rate=steps * population / (t1 - t0),
            )
        )
    except BaseException:  # noqa: BLE001 - reported to the parent, which must not wait forever
        report_failure(barrier, queue)


# ------------------------------------------------------------------------------------ stable-baselines3
SB3_LEARNING_STARTS = 100


def _sb3_worker(seconds: float, warmup: int, calibration: int, barrier: Any, queue: Any) -> None:
    try:
        _set_threads(1)
        import gymnasium as gym
        import numpy as np
        from stable_baselines3 import DDPG
        from stable_baselines3.common.noise import NormalActionNoise

        env = gym.make("MountainCarContinuous-v0")
        model = DDPG(
            "MlpPolicy",
            env,
            policy_kwargs=dict(net_arch=[64, 64]),
            batch_size=64,
            train_freq=1,
            gradient_steps=1,
            learning_starts=SB3_LEARNING_STARTS,
            device="cpu",
            seed=0,
            verbose=0,
            action_noise=NormalActionNoise(np.zeros(1), 0.2 * np.ones(1)),
        )
        t = time.perf_counter()
        model.learn(total_timesteps=SB3_LEARNING_STARTS + warmup)  # untimed: past learning_starts
        warmup_s = time.perf_counter() - t
        barrier.wait(BARRIER_TIMEOUT_S)
        per_step = _calibrate(lambda n: model.learn(total_timesteps=n, reset_num_timesteps=False), calibration, seconds)
        steps = max(calibration, int(round(seconds / per_step)))
        t0 = time.perf_counter()
        model.learn(total_timesteps=steps, reset_num_timesteps=False)
        t1 = time.perf_counter()
        queue.put(
            dict(
                ok=True,
                population=1,
                steps=steps,
                elapsed=t1 - t0,
                start=t0,
                end=t1,
                warmup_s=warmup_s,
                rate=steps / (t1 - t0),
            )
        )
    except BaseException:  # noqa: BLE001
        report_failure(barrier, queue)


# ------------------------------------------------------------------------------------------- driver
@dataclass
class Result:
    name: str
    agents: int
    processes: int
    threads: int
    rate: float  # agent-steps/s, summed over processes
    steps: int  # timed steps per process
    elapsed: float  # longest timed phase of the processes, s
    overlap: float  # fraction of the longest timed phase during which all processes ran
    warmup_s: float


def _run_group(ctx: Any, name: str, target: Any, args_per_proc: list[tuple], threads: int) -> Result:
    """Start one process per argument tuple together; wait for all; sum their rates."""
    print(f"  running {name} ...", file=sys.stderr, flush=True)
    results = run_together(ctx, target, args_per_proc, name)
    start = max(r["start"] for r in results)
    end = min(r["end"] for r in results)
    longest = max(r["elapsed"] for r in results)
    # perf_counter is CLOCK_MONOTONIC on Linux, shared by processes of one machine.
    overlap = max(0.0, end - start) / longest if len(results) > 1 else 1.0
    return Result(
        name,
        sum(r["population"] for r in results),
        len(results),
        threads,
        sum(r["rate"] for r in results),
        max(r["steps"] for r in results),
        longest,
        overlap,
        max(r["warmup_s"] for r in results),
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seconds", type=float, default=15.0, help="timed seconds per configuration (default 15)")
    parser.add_argument(
        "--warmup",
        type=int,
        default=300,
        help="untimed warm-up steps per process (compile; buffer past the batch size; default 300)",
    )
    parser.add_argument("--quick", action="store_true", help="smoke check: 1 s per configuration, short warm-up")
    args = parser.parse_args(argv)
    seconds, warmup, calibration = args.seconds, args.warmup, 50
    if args.quick:
        seconds, warmup, calibration = 1.0, 120, 20

    import torch

    ctx = mp.get_context("spawn")
    print(
        f"python {platform.python_version()}, torch {torch.__version__}, {os.cpu_count()} cores, "
        f"load average {os.getloadavg()[0]:.2f} at start; {seconds:g} s timed per configuration, "
        f"{warmup} warm-up steps",
        flush=True,
    )

    groups: list[tuple[str, Any, list[tuple], int]] = [
        ("stable-baselines3 DDPG", _sb3_worker, [(seconds, warmup, calibration)], 1)
    ]
    for population in (1, 8, 40):
        groups.append(
            (f"minimm gated P={population}", _minimm_worker, [(population, 0, 1, seconds, warmup, calibration)], 1)
        )
    groups.append(
        (
            "minimm gated P=40 as 2 x P=20",
            _minimm_worker,
            [(20, 0, 1, seconds, warmup, calibration), (20, 20, 1, seconds, warmup, calibration)],
            1,
        )
    )
    groups.append(("minimm gated P=40, 2 threads", _minimm_worker, [(40, 0, 2, seconds, warmup, calibration)], 2))
    groups.append(("stable-baselines3 DDPG, again", _sb3_worker, [(seconds, warmup, calibration)], 1))
    both_core_names = {"minimm gated P=40 as 2 x P=20", "minimm gated P=40, 2 threads"}

    results: list[Result] = []
    failed: list[str] = []
    for name, target, per_proc, threads in groups:
        try:
            results.append(_run_group(ctx, name, target, per_proc, threads))
        except RuntimeError as err:
            print(err, file=sys.stderr, flush=True)
            failed.append(name)
    # The faster of the two reference runs (the conservative choice for the ratio).
    sb3 = max((r.rate for r in results if r.name.startswith("stable-baselines3")), default=float("nan"))

    print(f"reference: stable-baselines3 at {sb3:,.0f} agent-steps/s, the faster of its runs")
    header = f"{'configuration':32s} {'agents':>6s} {'procs':>5s} {'threads':>7s} {'agent-steps/s':>13s} {'vs SB3':>7s}"
    print()
    print(header)
    print("-" * len(header))
    for r in results:
        print(f"{r.name:32s} {r.agents:6d} {r.processes:5d} {r.threads:7d} {r.rate:13,.0f} {r.rate / sb3:6.1f}x")
    for name in failed:
        print(f"{name:32s} failed (see the error above)")
    print()
    for r in results:
        note = f", processes overlapped {100 * r.overlap:.0f} % of the time" if r.processes > 1 else ""
        print(f"  {r.name}: {r.steps} timed steps per process in {r.elapsed:.1f} s, warm-up {r.warmup_s:.1f} s{note}")
    print(f"load average {os.getloadavg()[0]:.2f} at the end")
    both_cores = [r for r in results if r.name in both_core_names]
    if not both_cores or sb3 != sb3:
        print("ratio minimm(P=40)/SB3: n/a (a configuration failed)")
        return 1
    best = max(both_cores, key=lambda r: r.rate)
    print(f"best P=40 configuration on both cores: {best.name}")
    print(f"ratio minimm(P=40)/SB3: {best.rate / sb3:.1f}x")
    return 1 if failed else 0


if __name__ == "__main__":
    from minimm import kernels

    kernels.apply()  # a grid worker's kernels (minimm.kernels), before torch computes; its children inherit them
    sys.exit(main())
