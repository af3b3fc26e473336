"""Where a Half Cheetah grid worker's time goes, per agent-step, with the stock environments and with
minimm's own step: the environments, acting, the update, the test episodes' actor, and the rest (the
trainer's own loop, records and checkpoints).

One ``Trainer`` with the Half Cheetah preset (3 agents × 5 seeds, one population of 15, as one worker of
the grid holds it; ``compile=True`` unless ``--no-compile``), in a fresh process on one thread, set up as a
grid's worker (:func:`minimm.grid.local.configure_worker_torch`), episodes cut at ``--max-episode-steps``
(300) so that test episodes run beside the timed training steps. The first ``--warmup`` agent-steps
(compilation, the buffers filling past a batch) are not timed; the next ``--steps`` agent-steps are, with
the test episodes that run beside them (one test step per training step, as in the protocol). Each part is
timed by wrapping the method that does it; the wrappers cost well under a microsecond per call.

Three such processes run one after another: with ``GymPopulationEnv`` (pybullet_envs' own ``step``,
through gymnasium's wrappers), with ``BulletHalfCheetah`` (what :func:`minimm.envs.make_population_env`
gives: the same numbers, bit for bit, asked of pybullet in batched calls), and with ``GymPopulationEnv``
again. The faster of the two stock runs is the reference of the last line,
``minimm's step / pybullet_envs' step: X``.

Usage::

    python benchmarks/halfcheetah_profile.py                    # about 3 minutes, compilation included
    python benchmarks/halfcheetah_profile.py --runs 3 --no-compile --warmup 300 --steps 1500   # a quick look

Measure with nothing else running (stop or pause a grid first: ``kill -STOP``, then ``kill -CONT``).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import tempfile
import time
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor
from typing import Any, Callable

os.environ.setdefault("OMP_NUM_THREADS", "1")

import torch  # noqa: E402

from minimm.agent.population import PopulationAgent  # noqa: E402
from minimm.envs import PopulationEnv  # noqa: E402
from minimm.grid.local import configure_worker_torch  # noqa: E402
from minimm.presets import preset  # noqa: E402
from minimm.run.trainer import Trainer  # noqa: E402

PARTS = {
    "environments (train and test)": (PopulationEnv, "step"),
    "environment resets": (PopulationEnv, "reset"),
    "acting (exploration)": (PopulationAgent, "act"),
    "update (observe)": (PopulationAgent, "observe"),
    "test episodes' actor": (PopulationAgent, "greedy_actions"),
}


def _timed(seconds: dict[str, float], stack: list[float], name: str, method: Callable[..., Any]) -> Callable[..., Any]:
    """``method`` timed exclusively: the time of timed calls inside it (``act`` computing greedy actions)
    counts for them, not twice."""

    def wrapper(*args: Any, **kwargs: Any) -> Any:
        stack.append(0.0)
        started = time.perf_counter()
        try:
            return method(*args, **kwargs)
        finally:
            total = time.perf_counter() - started
            inner = stack.pop()
            seconds[name] += total - inner
            if stack:
                stack[-1] += total

    return wrapper


ENVIRONMENTS = {
    "pybullet_envs' step": "GymPopulationEnv",  # the stock environments, through gymnasium's wrappers
    "minimm's step": "BulletHalfCheetah",  # what make_population_env gives and the grid trains with
}


def measure(environment: str, args: argparse.Namespace) -> dict[str, Any]:
    """One population trained as a grid's worker with ``environment`` (a value of ENVIRONMENTS); its parts."""
    import minimm.run.trainer
    from minimm import envs

    configure_worker_torch()
    if environment == "GymPopulationEnv":
        minimm.run.trainer.make_population_env = lambda name, seeds, **kw: envs.GymPopulationEnv(name, seeds, **kw)
    configs = [
        preset(
            "halfcheetah",
            agent,
            seed=seed,
            compile=not args.no_compile,
            episodes=100,
            max_episode_steps=args.max_episode_steps,
        )
        for agent in args.agents.split(",")
        for seed in range(args.runs)
    ]
    seconds: dict[str, float] = defaultdict(float)
    stack: list[float] = []
    originals = {name: getattr(cls, attr) for name, (cls, attr) in PARTS.items()}
    with tempfile.TemporaryDirectory() as tmp, Trainer(configs, out=tmp) as trainer:
        assert type(trainer.env).__name__ == environment, type(trainer.env).__name__
        trainer.run(max_agent_steps=args.warmup)
        for name, (cls, attr) in PARTS.items():
            setattr(cls, attr, _timed(seconds, stack, name, originals[name]))
        try:
            before = trainer.agent_steps
            started = time.perf_counter()
            trainer.run(max_agent_steps=args.steps)
            wall = time.perf_counter() - started
            steps = trainer.agent_steps - before
        finally:
            for name, (cls, attr) in PARTS.items():
                setattr(cls, attr, originals[name])
    parts = {name: seconds[name] for name in PARTS}
    parts["the rest (trainer loop, records, checkpoints)"] = wall - sum(parts.values())
    return {"runs": len(configs), "agent_steps": steps, "wall_s": wall, "parts_s": parts}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=5, help="seeds per agent (the grid: 5)")
    parser.add_argument("--agents", default="baseline,forward_model,gated", help="agent kinds (the grid's three)")
    parser.add_argument("--environments", default="stock,minimm,stock", help="which steps, in order")
    parser.add_argument("--warmup", type=int, default=150 * 15, help="agent-steps not timed")
    parser.add_argument("--steps", type=int, default=600 * 15, help="agent-steps timed")
    parser.add_argument("--max-episode-steps", type=int, default=300, help="episodes cut here, so tests run beside")
    parser.add_argument("--no-compile", action="store_true", help="the eager update")
    parser.add_argument("--json", help="write the numbers to this file")
    args = parser.parse_args()
    # each in a fresh process; the stock environments first and last, the faster of the two is the reference
    names = {"stock": "pybullet_envs' step", "minimm": "minimm's step"}
    order = [names[e] for e in args.environments.split(",")]
    results: list[tuple[str, dict[str, Any]]] = []
    for label in order:
        with ProcessPoolExecutor(max_workers=1, mp_context=mp.get_context("spawn")) as pool:
            results.append((label, pool.submit(measure, ENVIRONMENTS[label], args).result()))
    print(
        f"Half Cheetah, {results[0][1]['runs']} runs in one population, compile={not args.no_compile}, torch "
        f"{torch.__version__}, {torch.backends.cpu.get_cpu_capability()}, load average before "
        f"{os.getloadavg()[0]:.2f}"
    )
    for label, result in results:
        steps, wall = result["agent_steps"], result["wall_s"]
        print(f"{label}: {steps:,} agent-steps in {wall:.1f} s, {steps / wall:,.0f} agent-steps/s")
        for name, value in result["parts_s"].items():
            print(f"  {name:48s} {1e6 * value / steps:8.1f} µs per agent-step  ({100 * value / wall:4.1f} %)")
    rate = {label: r["agent_steps"] / r["wall_s"] for label, r in results}  # per label (a repeated one: its last)
    if set(rate) == set(names.values()):
        stock = max(r["agent_steps"] / r["wall_s"] for label, r in results if label == names["stock"])
        print(f"minimm's step / pybullet_envs' step: {rate[names['minimm']] / stock:.2f}x")
    if args.json:
        with open(args.json, "w") as f:
            json.dump([{"environment": label, **result} for label, result in results], f, indent=1)


if __name__ == "__main__":
    from minimm import kernels

    kernels.apply()  # a grid worker's kernels (minimm.kernels), before torch computes; its children inherit them
    main()
