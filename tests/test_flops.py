"""The update's FLOPs as benchmarks/flops.py counts them (torch.utils.flop_counter.FlopCounterMode), against
the formulas by hand: a linear layer of in × out on a batch of B rows costs 2·B·in·out forward, and its
backward twice that (the gradient of the weights and that of the input, one product each)."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from torch.utils.flop_counter import FlopCounterMode

from minimm.core.networks import linear

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("flops_benchmark", ROOT / "benchmarks" / "flops.py")
assert _spec is not None and _spec.loader is not None
flops = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = flops  # dataclasses look their module up there
_spec.loader.exec_module(flops)

B = 64
HALFCHEETAH = (26, 6)  # the state and action sizes of HalfCheetahBulletEnv


def fwd(shapes, rows=B):
    """FLOPs of a forward pass through layers of these (in, out) shapes on ``rows`` rows."""
    return sum(2 * rows * i * o for i, o in shapes)


def counted(fn):
    with FlopCounterMode(display=False) as counter:
        fn()
    return counter.get_total_flops()


@pytest.mark.parametrize("population", [1, 5])
def test_one_linear_layer_forward_and_backward_count_as_by_hand(population):
    fan_in, fan_out = 26, 128
    x = torch.randn(population, B, fan_in, requires_grad=True)
    w = torch.randn(population, fan_in, fan_out, requires_grad=True)
    b = torch.randn(population, 1, fan_out, requires_grad=True)
    out = {}
    with FlopCounterMode(display=False) as forward:
        out["y"] = linear(x, w, b)
    assert forward.get_total_flops() == population * 2 * B * fan_in * fan_out
    assert counted(lambda: torch.autograd.grad(out["y"].sum(), [x, w, b])) == population * 2 * (
        2 * B * fan_in * fan_out
    )


def test_a_first_layer_of_few_inputs_is_counted_only_as_a_product():
    # Mountain Car's first layers are broadcast products, which FlopCounterMode does not see
    x, w, b = torch.randn(3, B, 2), torch.randn(3, 2, 40), torch.randn(3, 1, 40)
    assert counted(lambda: linear(x, w, b)) == 0
    with flops.first_layers_as_products():
        assert counted(lambda: linear(x, w, b)) == 3 * 2 * B * 2 * 40
    assert counted(lambda: linear(x, w, b)) == 0  # and restored


def halfcheetah(kind, population):
    case = flops.Case("halfcheetah", kind, population)
    agent = flops.make_agent(case, HALFCHEETAH, compile=False)
    return agent, flops.update_call(agent, np.random.default_rng(0), HALFCHEETAH)


# the Half Cheetah preset's layers (in, out): actor 128-64, critic 128-64 with the action joining its second
# layer, forward model 128-128 and meta-critic 128-64 on [s, a]
ACTOR = [(26, 128), (128, 64), (64, 6)]
CRITIC = [(26, 128), (134, 64), (64, 1)]
FM = [(32, 128), (128, 128), (128, 26)]
MC = [(32, 128), (128, 64), (64, 1)]


def test_the_halfcheetah_updates_count_as_by_hand():
    agent, call = halfcheetah("baseline", 1)
    counts = flops.count_parts(agent, call)
    # the target: target actor and target critic forward; the fit: critic forward, its weights' gradients,
    # and the gradients of the inputs of its second and third layers (the first one's input is the state)
    assert counts["critic"] == fwd(ACTOR) + fwd(CRITIC) + 2 * fwd(CRITIC) + fwd(CRITIC[1:])
    # actor and critic forward; back through the critic to the action (its third and second layers' inputs),
    # then the actor's weights' gradients and the inputs of its second and third layers
    assert counts["actor"] == fwd(ACTOR) + fwd(CRITIC) + fwd(CRITIC[1:]) + fwd(ACTOR) + fwd(ACTOR[1:])
    assert counts["acting"] == fwd(ACTOR, rows=1)  # the next action, one state per agent
    assert "intrinsic reward" not in counts and "modules' step" not in counts  # baselines train no modules
    assert counts["update"] == 14_032_128 == counts["critic"] + counts["actor"] + counts["acting"]

    agent, call = halfcheetah("gated", 1)
    counts = flops.count_parts(agent, call)
    assert counts["intrinsic reward"] == fwd(FM) + fwd(MC)  # the modules on the DDPG minibatch
    # what the modules say of the current transition (one row); the forward model's step on its minibatch;
    # the updated model's error on the meta-critic's minibatch; the meta-critic's step
    assert counts["modules' step"] == (
        fwd(FM, rows=1) + fwd(MC, rows=1) + 2 * fwd(FM) + fwd(FM[1:]) + fwd(FM) + 2 * fwd(MC) + fwd(MC[1:])
    )
    assert counts["update"] == 34_617_216


def test_the_replayed_products_are_those_of_the_update():
    agent, call = halfcheetah("gated", 2)
    calls = flops.matmul_calls(lambda: agent.fast(*call))
    assert {c["op"] for c in calls} == {"bmm"}
    assert sum(flops.bmm_flops(*c["shapes"]) for c in calls) == flops.count_parts(agent, call)["update"]
    assert 2 * 34_617_216 == flops.count_parts(agent, call)["update"]  # P agents, P times one agent's work


def test_adam_and_soft_updates_are_estimated_on_the_networks_the_update_trains():
    actor = 26 * 128 + 128 + 128 * 64 + 64 + 64 * 6 + 6  # weights and biases
    critic = 26 * 128 + 128 + 134 * 64 + 64 + 64 + 1
    fm = 32 * 128 + 128 + 128 * 128 + 128 + 128 * 26 + 26
    mc = 32 * 128 + 128 + 128 * 64 + 64 + 64 + 1
    soft = flops.SOFT_UPDATE_FLOPS_PER_PARAM * (actor + critic)
    agent, _ = halfcheetah("baseline", 2)  # a population of baselines carries the modules but trains none
    assert flops.elementwise_estimate(agent) == 2 * (flops.ADAM_FLOPS_PER_PARAM * (actor + critic) + soft)
    agent, _ = halfcheetah("gated", 2)
    assert flops.elementwise_estimate(agent) == 2 * (flops.ADAM_FLOPS_PER_PARAM * (actor + critic + fm + mc) + soft)


def test_the_dispatched_operators_of_a_layer_are_its_product_and_its_bias():
    x, w, b = torch.randn(3, B, 26), torch.randn(3, 26, 128), torch.randn(3, 1, 128)
    assert flops.dispatched_ops(lambda: linear(x, w, b)) == {"bmm": 1, "add": 1}
    agent, call = halfcheetah("baseline", 1)
    ops = flops.dispatched_ops(lambda: agent.fast(*call))
    assert ops["bmm"] == len(flops.matmul_calls(lambda: agent.fast(*call)))


def test_the_bound_is_the_updates_flops_at_its_replayed_products_rate():
    # one update of 15 agents: 15 GFLOP of products, replayed in 1 s on one thread and 0.6 s on two; the
    # compiled update takes 3 s and the eager one 5 s, its 100 kernels costing 1 µs each to dispatch
    info = {"cases": {"halfcheetah gated P=15": dict(matmul_flops=15 * 10**9, matmuls=60, eager_kernels=100)}}
    counts = {"halfcheetah gated P=15": {"flops": {"update": 15 * 10**9}}}
    rounds = [
        {
            "halfcheetah gated P=15": {
                "peak": 2 * 1024**3 / 20e9,
                "peak, 2 threads": 2 * 1024**3 / 40e9,
                "replay": r,
                "replay, 2 threads": 0.6,
                "dispatch": 1e-6,
                "update compiled": 3.0,
                "update eager": 5.0,
            }
        }
        for r in (0.9, 1.0, 1.2)
    ]
    c = flops.summarise(info, rounds, counts, {"halfcheetah gated P=15": 15})["halfcheetah gated P=15"]
    assert c["peak_gflops"] == pytest.approx(20) and c["peak_2t_gflops"] == pytest.approx(40)
    assert c["replay_gflops"] == pytest.approx(15) and c["replay_2t_gflops"] == pytest.approx(25)
    assert c["bound_us_per_agent_step"] == pytest.approx(
        {"1 thread": 1e6 / 15, "2 threads": 0.6e6 / 15, "2 workers of 1 thread": 0.5e6 / 15}
    )
    assert c["update_compiled_us_per_agent_step"] == pytest.approx(3e6 / 15)
    assert c["update_compiled_vs_replay"] == pytest.approx(1 / 3)  # the median of 0.9/3, 1/3, 1.2/3
    assert c["compiled_beyond_products_us_per_update"] == pytest.approx(2e6)
    assert c["eager_beyond_products_us_per_kernel"] == pytest.approx(4e6 / 100)
    assert c["dispatch_us"] == pytest.approx(1)


def test_the_quick_eager_run_writes_its_counts_and_tables(tmp_path):
    out = tmp_path / "flops.json"
    done = subprocess.run(
        [
            sys.executable,
            str(ROOT / "benchmarks" / "flops.py"),
            "--quick",
            "--no-compile",
            "--seconds",
            "0.01",
            "--json",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    result = json.loads(out.read_text())
    counts = result["counts"]["halfcheetah gated P=1"]
    assert counts["flops"]["update"] == 34_617_216 and counts["matmuls"] == 61
    case = result["workers"]["avx2"]["cases"]["halfcheetah gated P=1"]
    assert "update_compiled_gflops" not in case and case["update_eager_gflops"] > 0
    assert set(case["bound_us_per_agent_step"]) == {"1 thread", "2 threads", "2 workers of 1 thread"}
    assert "| halfcheetah gated P=1 | 34.62 |" in done.stdout  # the table of the update against its products
