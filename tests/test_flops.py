"""The update's FLOPs as benchmarks/flops.py counts them (torch.utils.flop_counter.FlopCounterMode), against
the formulas by hand: a linear layer of in × out on a batch of B rows costs 2·B·in·out forward, and its
backward twice that (the gradient of the weights and that of the input, one product each)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from torch.utils.flop_counter import FlopCounterMode

from minimm.core.networks import linear

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("flops_benchmark", ROOT / "benchmarks" / "flops.py")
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
    assert counted(lambda: torch.autograd.grad(out["y"].sum(), [x, w, b])) == population * 2 * (2 * B * fan_in * fan_out)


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
    assert counts["modules' step"] == (fwd(FM, rows=1) + fwd(MC, rows=1) + 2 * fwd(FM) + fwd(FM[1:]) + fwd(FM)
                                       + 2 * fwd(MC) + fwd(MC[1:]))
    assert counts["update"] == 34_617_216


def test_the_replayed_products_are_those_of_the_update():
    agent, call = halfcheetah("gated", 2)
    calls = flops.matmul_calls(lambda: agent.fast(*call))
    assert {c["op"] for c in calls} == {"bmm"}
    assert sum(flops.bmm_flops(*c["shapes"]) for c in calls) == flops.count_parts(agent, call)["update"]
    assert 2 * 34_617_216 == flops.count_parts(agent, call)["update"]  # P agents, P times one agent's work
