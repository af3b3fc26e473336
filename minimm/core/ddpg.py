"""DDPG (Lillicrap et al.), the learner under all four agents, as pure functions over a population.

Chapter 5 builds it by hand and checks it against this module.

One update, for every agent whose mask is set:

1. critic target ``y = r + r_i + γ (1 - done) Q'(s', π'(s'))`` with the target networks, where ``r_i`` is the
   intrinsic reward recomputed on this minibatch (never stored in the buffer);
2. one Adam step on the critic's mean squared error ``(Q(s, a) - y)²``;
3. one Adam step on the actor, maximising ``Q(s, π(s))`` under the critic just updated;
4. soft update of both target networks with τ.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from minimm.core.networks import MLPSpec, Params, layerwise_grad, mlp_forward
from minimm.core.optim import AdamState, OptimiserStep, adam_stepper, soft_update
from minimm.core.replay import Batch


@dataclass(frozen=True)
class DDPGSettings:
    """The hyperparameters one update needs; a learning rate is one for every agent or one per agent.
    Introduced in chapter 5.
    """

    gamma: float
    tau: float
    lr_actor: float | tuple[float, ...]
    lr_critic: float | tuple[float, ...]


def q_value(critic: Params, spec: MLPSpec, obs: Tensor, action: Tensor) -> Tensor:
    """Q(s, a), shape ``[P, B]``. Introduced in chapter 5."""
    return mlp_forward(critic, spec, obs, side=action).squeeze(-1)


def critic_target(
    actor_target: Params,
    critic_target_params: Params,
    actor_spec: MLPSpec,
    critic_spec: MLPSpec,
    batch: Batch,
    intrinsic: Tensor | float,
    gamma: float,
) -> Tensor:
    """``y = r + r_i + γ (1 - done) Q'(s', π'(s'))``, shape ``[P, B]``, without gradient. Introduced in chapter 5."""
    with torch.no_grad():
        next_action = mlp_forward(actor_target, actor_spec, batch["next_obs"])
        next_q = q_value(critic_target_params, critic_spec, batch["next_obs"], next_action)
        return batch["reward"] + intrinsic + gamma * (1.0 - batch["done"]) * next_q


def critic_loss(critic: Params, spec: MLPSpec, obs: Tensor, action: Tensor, target: Tensor) -> tuple[Tensor, Tensor]:
    """Mean squared TD error per agent, summed over agents (so each agent gets its own gradient).
    Introduced in chapter 5.

    Returns the sum and, as an auxiliary output, the per-agent losses ``[P]`` (detached).
    """
    per_agent = (q_value(critic, spec, obs, action) - target).pow(2).mean(dim=1)
    return per_agent.sum(), per_agent.detach()


def actor_loss(actor: Params, actor_spec: MLPSpec, critic: Params, critic_spec: MLPSpec, obs: Tensor) -> Tensor:
    """``-Q(s, π(s))`` averaged per agent, summed over agents; only the actor's parameters get a gradient.
    Introduced in chapter 5.
    """
    return -q_value(critic, critic_spec, obs, mlp_forward(actor, actor_spec, obs)).mean(dim=1).sum()


def ddpg_update(
    nets: dict[str, Params],
    opt: dict[str, AdamState],
    specs: dict[str, MLPSpec],
    batch: Batch,
    intrinsic: Tensor | float,
    mask: Tensor,
    settings: DDPGSettings,
    step: OptimiserStep | None = None,
) -> tuple[dict[str, Params], dict[str, AdamState], Tensor]:
    """One DDPG update (steps 1-4 above) for the agents in ``mask``. Introduced in chapter 5.

    ``nets`` holds ``actor``, ``critic``, ``actor_target``, ``critic_target``; ``opt`` the Adam states of
    ``actor`` and ``critic``; ``step`` makes their optimiser steps (:class:`~minimm.core.optim.OptimiserStep`;
    by default Adam at the settings' learning rates, :func:`~minimm.core.optim.adam_stepper`). Returns the
    new networks, the new optimiser states and each agent's critic loss before the step (``[P]``).
    """
    if step is None:
        step = adam_stepper({"actor": settings.lr_actor, "critic": settings.lr_critic})
    a_spec, c_spec = specs["actor"], specs["critic"]
    y = critic_target(nets["actor_target"], nets["critic_target"], a_spec, c_spec, batch, intrinsic, settings.gamma)
    g_critic, loss = layerwise_grad(critic_loss, has_aux=True)(nets["critic"], c_spec, batch["obs"], batch["action"], y)
    critic, opt_critic = step("critic", nets["critic"], g_critic, opt["critic"], mask)
    g_actor = layerwise_grad(actor_loss)(nets["actor"], a_spec, critic, c_spec, batch["obs"])
    actor, opt_actor = step("actor", nets["actor"], g_actor, opt["actor"], mask)
    new_nets = {
        "actor": actor,
        "critic": critic,
        "actor_target": soft_update(nets["actor_target"], actor, settings.tau, mask),
        "critic_target": soft_update(nets["critic_target"], critic, settings.tau, mask),
    }
    return new_nets, {"actor": opt_actor, "critic": opt_critic}, loss
