"""Adam written as tensor operations over a population, so one update can be compiled as a single graph.

It computes exactly what ``torch.optim.Adam`` computes (same order of operations), for P agents at once.
Each agent has its own step counter, and a boolean ``mask`` says which agents take a step now: the others
keep their parameters and moments bit for bit. That is how agents that have finished, or whose replay
buffer is still too small, share one batched update without being changed by it.
"""

from __future__ import annotations

from typing import TypedDict

import torch
from torch import Tensor

from minimm.networks import Params


class AdamState(TypedDict):
    """First and second moments (shaped like the parameters) and the step count per agent ``[P]``."""

    m: Tensor
    v: Tensor
    # Kept as a [P] tensor, not a 0-dim one: under torch.compile an in-place 0-dim counter lost its
    # update (PERFORMANCE.md); we never update it in place anyway.
    t: Tensor


def adam_init(params: Params) -> AdamState:
    """Zero moments and zero steps for every agent."""
    return AdamState(m=torch.zeros_like(params), v=torch.zeros_like(params),
                     t=torch.zeros(params.shape[0], dtype=params.dtype))


def _per_agent(x: Tensor, like: Tensor) -> Tensor:
    """Reshape a ``[P]`` tensor to broadcast against a ``[P, ...]`` parameter."""
    return x.reshape((-1,) + (1,) * (like.dim() - 1))


def adam_step(
    params: Params,
    grads: Tensor,
    state: AdamState,
    lr: float,
    mask: Tensor,
    betas: tuple[float, float] = (0.9, 0.999),
    eps: float = 1e-8,
) -> tuple[Params, AdamState]:
    """One Adam step for the agents where ``mask`` (bool ``[P]``) is true; returns new params and state."""
    beta1, beta2 = betas
    t = state["t"] + mask.to(state["t"].dtype)
    # Agents at t = 0 (never stepped, masked now) would divide by zero: their result is discarded anyway.
    t_safe = t.clamp(min=1.0)
    bias1 = _per_agent(1.0 - beta1**t_safe, params)
    bias2_sqrt = _per_agent((1.0 - beta2**t_safe).sqrt(), params)
    keep = _per_agent(mask, params)
    m = torch.lerp(state["m"], grads, 1.0 - beta1)
    v = state["v"] * beta2 + (1.0 - beta2) * grads * grads
    denom = v.sqrt() / bias2_sqrt + eps
    stepped = params - (lr / bias1) * (m / denom)
    return torch.where(keep, stepped, params), AdamState(
        m=torch.where(keep, m, state["m"]), v=torch.where(keep, v, state["v"]), t=t)


def soft_update(target: Params, online: Params, tau: float, mask: Tensor) -> Params:
    """Polyak averaging of target networks, θ' ← θ' + τ(θ − θ'), for the agents in ``mask``."""
    return torch.where(_per_agent(mask, target), torch.lerp(target, online, tau), target)
