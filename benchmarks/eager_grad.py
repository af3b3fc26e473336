"""The eager update (compile off) with its gradients from torch.autograd.grad and from torch.func.grad.

    OMP_NUM_THREADS=1 python benchmarks/eager_grad.py              # 6 blocks of 200 steps each way
    OMP_NUM_THREADS=1 python benchmarks/eager_grad.py --blocks 3

Outside compilation ``minimm.core.networks.layerwise_grad`` (and ``tree_grad``) takes one
``torch.autograd.grad`` call; the compiled update traces ``torch.func.grad`` (the same values:
``tests/test_networks.py``). The tests and the chapters in fast mode train with compile off. This script
builds two identical populations (a baseline, a forward-model and a gated agent on Mountain Car), steps
both past the replay warm-up, then times them in alternating blocks, one with each way of taking the
gradient, and prints the time per population step of each and their ratio.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
import torch

import minimm.core.networks as networks
from minimm.agent.population import PopulationAgent
from minimm.envs import make_population_env
from minimm.presets import preset


def functional_grad(fn, tree, has_aux):
    """What layerwise_grad computes while compiling: torch.func.grad with respect to the layers."""
    return networks.grad(fn, has_aux=has_aux)(tree)


class Population:
    def __init__(self) -> None:
        kinds = ["baseline", "forward_model", "gated"]
        configs = [preset("mountaincar", k, seed=s, compile=False) for s, k in enumerate(kinds)]
        self.agent = PopulationAgent(configs, 2, 1)
        self.env = make_population_env("mountaincar", list(range(len(kinds))))
        self.idx = np.arange(len(kinds))
        self.obs = np.stack([self.env.reset(int(i)) for i in self.idx])

    def run(self, steps: int) -> None:
        for _ in range(steps):
            action = self.agent.act(self.obs, self.idx)
            next_obs, reward, terminated, truncated = self.env.step(action, self.idx)
            done = terminated | truncated
            self.agent.observe(self.idx, self.obs, action, reward, next_obs, done.astype(np.float64))
            self.obs = next_obs
            for i in np.flatnonzero(done):
                self.obs[i] = self.env.reset(int(i))
                self.agent.reset_noise(int(i))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--blocks", type=int, default=6, help="alternating blocks each way (default 6)")
    parser.add_argument("--steps", type=int, default=200, help="population steps per block (default 200)")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    ways = {"torch.func.grad": functional_grad, "torch.autograd.grad": networks._eager_grad}
    populations = {name: Population() for name in ways}
    seconds = dict.fromkeys(ways, 0.0)
    try:
        for name, way in ways.items():
            networks._eager_grad = way
            populations[name].run(100)  # past the 64 transitions before the first update
        for _ in range(args.blocks):
            for name, way in ways.items():
                networks._eager_grad = way
                start = time.perf_counter()
                populations[name].run(args.steps)
                seconds[name] += time.perf_counter() - start
    finally:
        networks._eager_grad = ways["torch.autograd.grad"]
    steps = args.blocks * args.steps
    print(f"eager update, 3 agents, {steps} population steps each way (load average {os.getloadavg()[0]:.2f}):")
    for name, s in seconds.items():
        print(f"  {name:20s} {s / steps * 1e3:6.2f} ms per population step")
    print(f"  ratio {seconds['torch.func.grad'] / seconds['torch.autograd.grad']:.2f}x")


if __name__ == "__main__":
    from minimm import kernels

    kernels.apply()  # a grid worker's kernels (minimm.kernels), before torch computes; its children inherit them
    main()
