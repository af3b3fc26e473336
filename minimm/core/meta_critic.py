"""The meta-critic MetaΠ(s, a; θ_mc) = ẽ (eq. 4): it learns to predict the forward model's error.

Chapter 7 introduces it.

Its output is linear (so ẽ can be negative: :func:`minimm.paper.formulas.surprise_reward` guards that), and it is
regressed by mean squared error onto the detached error e (second term of eq. 6).
"""

from __future__ import annotations

import torch
from torch import Tensor

from minimm.core.networks import MLPSpec, Params, mlp_forward


def estimate_error(params: Params, spec: MLPSpec, obs: Tensor, action: Tensor) -> Tensor:
    """ẽ for ``obs [P, B, S]`` and ``action [P, B, A]``, shape ``[P, B]``. Introduced in chapter 7."""
    return mlp_forward(params, spec, torch.cat([obs, action], dim=-1)).squeeze(-1)


def meta_critic_loss(
    params: Params, spec: MLPSpec, obs: Tensor, action: Tensor, error: Tensor
) -> tuple[Tensor, Tensor]:
    """``(ẽ - e)²`` averaged over each agent's minibatch, summed over agents; ``error`` is detached.
    Introduced in chapter 7.

    The auxiliary output is the estimate ẽ ``[P, B]`` (detached).
    """
    estimate = estimate_error(params, spec, obs, action)
    return (estimate - error.detach()).pow(2).mean(dim=1).sum(), estimate.detach()
