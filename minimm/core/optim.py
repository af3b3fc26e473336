"""Adam written as tensor operations over a population, so one update can be compiled as a single graph.

Appendix E checks it against ``torch.optim.Adam``.

It computes exactly what ``torch.optim.Adam`` computes (same order of operations), for P agents at once.
Each agent has its own step counter, and a boolean ``mask`` says which agents take a step now: the others
keep their parameters and moments bit for bit. That is how agents that have finished, or whose replay
buffer is still too small, share one batched update without being changed by it.
"""

from __future__ import annotations

from typing import Mapping, NamedTuple, Protocol, Sequence, TypedDict

import numpy as np
import torch
from torch import Tensor

from minimm.core.networks import Params


class AdamState(TypedDict):
    """First and second moments (shaped like the parameters) and the step count per agent ``[P]``.
    Introduced in chapter 5.
    """

    m: Tensor
    v: Tensor
    # Kept as a [P] tensor, not a 0-dim one: under torch.compile an in-place 0-dim counter lost its
    # update; we never update it in place anyway.
    t: Tensor


class AdamFactors(NamedTuple):
    """The per-agent scalars of one Adam step ``[P]``: ``step_size`` = lr / (1 − β₁ᵗ) and
    ``bias2_sqrt`` = √(1 − β₂ᵗ), with t the agent's step count after this step. Introduced in appendix E."""

    step_size: Tensor
    bias2_sqrt: Tensor


def adam_factors(
    steps_after: np.ndarray | Tensor,
    lr: float | Sequence[float] | np.ndarray,
    dtype: torch.dtype,
    betas: tuple[float, float] = (0.9, 0.999),
) -> AdamFactors:
    """Adam's bias corrections for step counts ``steps_after`` ``[P]``, computed in float64 as
    ``torch.optim.Adam`` computes them (Python floats), then cast to ``dtype``. Any shape works, with
    ``lr`` broadcast against it (several networks at once: ``[N, P]`` counts, ``[N, 1]`` rates).
    Introduced in appendix E.

    Agents at t = 0 (never stepped, masked now) get t = 1: their step is discarded anyway.

    Why a separate function: computed inside the compiled update, ``β ** t`` was evaluated again for every
    16 parameters (the compiler inlined it into the loop over parameters).
    :class:`minimm.core.compiled.AdamClock` computes these on the host from its copies of the step counters,
    and the update takes them in (benchmarks/README.md).
    """
    t = np.maximum(np.asarray(steps_after, dtype=np.float64), 1.0)
    beta1, beta2 = betas
    step_size = np.asarray(lr, dtype=np.float64) / (1.0 - beta1**t)
    bias2_sqrt = np.sqrt(1.0 - beta2**t)
    return AdamFactors(torch.as_tensor(step_size, dtype=dtype), torch.as_tensor(bias2_sqrt, dtype=dtype))


def adam_init(params: Params) -> AdamState:
    """Zero moments and zero steps for every agent. Introduced in chapter 5."""
    return AdamState(
        m=torch.zeros_like(params), v=torch.zeros_like(params), t=torch.zeros(params.shape[0], dtype=params.dtype)
    )


def _per_agent(x: Tensor, like: Tensor) -> Tensor:
    """Reshape a ``[P]`` tensor to broadcast against a ``[P, ...]`` parameter."""
    return x.reshape((-1,) + (1,) * (like.dim() - 1))


def adam_step(
    params: Params,
    grads: Tensor,
    state: AdamState,
    lr: float | Sequence[float],
    mask: Tensor,
    betas: tuple[float, float] = (0.9, 0.999),
    eps: float = 1e-8,
    factors: AdamFactors | None = None,
) -> tuple[Params, AdamState]:
    """One Adam step for the agents where ``mask`` (bool ``[P]``) is true; returns new params and state.
    Introduced in chapter 5.

    ``lr`` is one rate for every agent or one per agent.

    ``factors`` are :func:`adam_factors` of the step counts after this step; without them they are
    computed here from ``state["t"]`` (on the host: ``state["t"]`` must then be a concrete tensor, not
    one inside a compiled graph).
    """
    beta1, beta2 = betas
    t = state["t"] + mask.to(state["t"].dtype)
    if factors is None:
        factors = adam_factors(t.detach().cpu().numpy(), lr, params.dtype, betas)
    step_size = _per_agent(factors.step_size, params)
    bias2_sqrt = _per_agent(factors.bias2_sqrt, params)
    keep = _per_agent(mask, params)
    m = torch.lerp(state["m"], grads, 1.0 - beta1)
    v = state["v"] * beta2 + (1.0 - beta2) * grads * grads
    denom = v.sqrt() / bias2_sqrt + eps
    stepped = params - step_size * (m / denom)
    return torch.where(keep, stepped, params), AdamState(
        m=torch.where(keep, m, state["m"]), v=torch.where(keep, v, state["v"]), t=t
    )


def soft_update(target: Params, online: Params, tau: float, mask: Tensor) -> Params:
    """Polyak averaging of target networks, θ' ← θ' + τ(θ − θ'), for the agents in ``mask``.
    Introduced in chapter 5.
    """
    return torch.where(_per_agent(mask, target), torch.lerp(target, online, tau), target)


class OptimiserStep(Protocol):
    """One optimiser step of the network ``name`` for the agents in ``mask``: new parameters and state from
    the old ones and the gradients. The update hands one to every piece that learns (the DDPG update, a
    kind's :meth:`~minimm.core.motivations.Motivation.learn`), so that none of them needs to know how the
    step is made fast. Introduced in appendix E."""

    def __call__(
        self, name: str, params: Params, grads: Tensor, state: AdamState, mask: Tensor
    ) -> tuple[Params, AdamState]: ...


def adam_stepper(
    rates: Mapping[str, float | Sequence[float]], factors: Mapping[str, AdamFactors] | None = None
) -> OptimiserStep:
    """Adam steps (:func:`adam_step`) of networks by name, each at its learning rate ``rates[name]``.

    With ``factors``, each network's bias corrections (:func:`adam_factors`): the compiled update passes
    them (:class:`minimm.core.compiled.FastUpdate`), since inside the graph the step cannot compute them.
    A network without factors has its step compute its own from its state's count (eager code only).
    Introduced in appendix E.
    """
    given = dict(factors or {})

    def step(name: str, params: Params, grads: Tensor, state: AdamState, mask: Tensor) -> tuple[Params, AdamState]:
        return adam_step(params, grads, state, rates[name], mask, factors=given.get(name))

    return step
