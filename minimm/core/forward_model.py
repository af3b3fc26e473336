"""The forward model Π(s, a; θ_fm) = ŝ' (eq. 1) and its training objective (first term of eq. 6).

Chapter 6 introduces it.
"""

from __future__ import annotations

import torch
from torch import Tensor

from minimm.core.networks import MLPSpec, Params, mlp_forward
from minimm.paper.formulas import prediction_error


def predict_next_state(params: Params, spec: MLPSpec, obs: Tensor, action: Tensor) -> Tensor:
    """ŝ' for ``obs [P, B, S]`` and ``action [P, B, A]``: the model sees ``[s, a]`` at its input.
    Introduced in chapter 6.
    """
    return mlp_forward(params, spec, torch.cat([obs, action], dim=-1))


def forward_model_error(params: Params, spec: MLPSpec, obs: Tensor, action: Tensor, next_obs: Tensor) -> Tensor:
    """The prediction error e_t of eq. 2, ``[P, B]``. Introduced in chapter 6."""
    return prediction_error(predict_next_state(params, spec, obs, action), next_obs)


def forward_model_loss(
    params: Params, spec: MLPSpec, obs: Tensor, action: Tensor, next_obs: Tensor
) -> tuple[Tensor, Tensor]:
    """Mean prediction error over each agent's minibatch, summed over agents. Introduced in chapter 6.

    Summing over agents keeps them independent: agent i's gradient is that of its own mean loss. The
    auxiliary output is the error of every transition ``[P, B]`` (detached), which the meta-critic and
    the intrinsic reward reuse.
    """
    error = forward_model_error(params, spec, obs, action, next_obs)
    return error.mean(dim=1).sum(), error.detach()
