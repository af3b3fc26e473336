"""The intrinsic curiosity module (Pathak, Agrawal, Efros and Darrell 2017), the kind ``icm``: a forward model
that predicts the next state in a learnt feature space, where the features keep only what the agent's action
can tell.

Three networks, each a two-hidden-layer perceptron of ``fm_hidden`` units:

* an encoder φ(s), :data:`ICM_FEATURES` linear outputs;
* an inverse model â_t = g(φ(s_t), φ(s_{t+1})), tanh outputs (the actions lie in [-1, 1]);
* a forward model φ̂(s_{t+1}) = f(φ(s_t), a_t).

They learn together by one loss (Pathak et al.'s eq. 7 without the policy term),

    L = (1 − β)·L_I + β·L_F,   L_I = mean over action components of (â_t − a_t)²,
                               L_F = ½‖φ̂(s_{t+1}) − φ(s_{t+1})‖²,

averaged over each agent's minibatch; β is ``icm_beta`` (0.2, theirs). The inverse loss is the squared error
because the actions here are continuous (theirs were discrete, with a cross-entropy). As in their code, the
forward loss reaches the encoder through both φ(s_t) and φ(s_{t+1}) (no stop-gradient); the inverse loss keeps
the features from collapsing to a constant. The agent is paid

    r_icm = η/2·‖φ̂(s_{t+1}) − φ(s_{t+1})‖² = η·L_F,

η being ``icm_eta``, then squashed by tanh as the paper's forward-model agent (raw with ``squash_single=False``).
The networks learn at ``lr_fm``, where and when the paper's forward model would (online on the current
transition, or from the ``"fm"`` replay minibatch). Chapter 10.

The defaults are Pathak et al.'s released code's constants and its action:

* η = 0.01 (``icm_eta``, their ``PREDICTION_BETA``). Their reward is η·L_F itself; the tanh kept here
  changes it by under 1 % wherever η·L_F < 0.17 (tanh x ≈ x − x³/3);
* the action both models read is the one the environment executed, the stored action clipped to the
  action space [−1, 1] (``icm_actions="executed"``; every environment of :mod:`minimm.envs` has that
  space). The buffer stores the actor's action plus its exploration noise, unclipped, which exceeds 1 where
  the actor saturates: a tanh inverse model could not fit it, and the forward model would read a
  difference the environment never saw. Their model reads the action taken;
* the presets give ``lr_fm`` ten times the actor's rate (:data:`minimm.presets.ICM_LR_SCALE`, their
  ``PREDICTION_LR_SCALE``).

``icm_eta=1.0``, ``icm_actions="stored"`` and ``lr_fm`` at the forward model's rate give the ICM of the
committed landscape runs.
"""

from __future__ import annotations

from typing import Mapping

import torch
from torch import Tensor

from minimm.core.motivations import Motivation, Signals, register
from minimm.core.networks import Layers, MLPSpec, Params, flatten_layers, layers, mlp_forward, tree_grad
from minimm.core.optim import AdamState, OptimiserStep
from minimm.core.replay import Batch

#: Size of the feature space φ.
ICM_FEATURES = 16
#: The module's networks, in the order their initial weights are drawn.
ICM_NETS: tuple[str, ...] = ("icm_encoder", "icm_inverse", "icm_forward")
#: Every action component lies in [−ICM_ACTION_BOUND, ICM_ACTION_BOUND] in the environments' action spaces.
ICM_ACTION_BOUND = 1.0


def executed_action(action: Tensor) -> Tensor:
    """The action as the environment executes it: the stored one clipped to the action space [−1, 1]."""
    return action.clamp(-ICM_ACTION_BOUND, ICM_ACTION_BOUND)


def forward_loss(predicted: Tensor, features: Tensor) -> Tensor:
    """L_F = ½‖φ̂(s') − φ(s')‖² per transition: features ``[P, B, k]`` to ``[P, B]``."""
    return 0.5 * (predicted - features).pow(2).sum(dim=-1)


def inverse_loss(predicted_action: Tensor, action: Tensor) -> Tensor:
    """L_I = the mean over action components of (â − a)², per transition: ``[P, B, A]`` to ``[P, B]``."""
    return (predicted_action - action).pow(2).mean(dim=-1)


def icm_losses(
    nets: Mapping[str, Params | Layers], specs: dict[str, MLPSpec], obs: Tensor, action: Tensor, next_obs: Tensor
) -> tuple[Tensor, Tensor]:
    """L_I and L_F of every transition ``[P, B]`` (module docstring), from flat parameters or their layers."""
    phi = mlp_forward(nets["icm_encoder"], specs["icm_encoder"], obs)
    phi_next = mlp_forward(nets["icm_encoder"], specs["icm_encoder"], next_obs)
    predicted_action = mlp_forward(nets["icm_inverse"], specs["icm_inverse"], torch.cat([phi, phi_next], dim=-1))
    predicted_next = mlp_forward(nets["icm_forward"], specs["icm_forward"], torch.cat([phi, action], dim=-1))
    return inverse_loss(predicted_action, action), forward_loss(predicted_next, phi_next)


def icm_loss(
    nets: Mapping[str, Layers], specs: dict[str, MLPSpec], obs: Tensor, action: Tensor, next_obs: Tensor, beta: float
) -> tuple[Tensor, Tensor]:
    """(1 − β)·L_I + β·L_F averaged over each agent's minibatch, summed over agents; the auxiliary output is
    L_F of every transition ``[P, B]`` (detached)."""
    inverse, forward = icm_losses(nets, specs, obs, action, next_obs)
    return ((1 - beta) * inverse + beta * forward).mean(dim=1).sum(), forward.detach()


@register
class CuriosityModule(Motivation):
    """ICM as an agent kind: the forward model's error in the learnt feature space as reward (module docstring)."""

    name = "icm"

    def networks(self, obs_dim: int, action_dim: int) -> dict[str, tuple[MLPSpec, str | None]]:
        k, hidden = ICM_FEATURES, self.settings.fm_hidden
        return {
            "icm_encoder": (MLPSpec(obs_dim, hidden, k, out_init=0.3), "lr_fm"),
            "icm_inverse": (MLPSpec(2 * k, hidden, action_dim, out_init=0.3, output="tanh"), "lr_fm"),
            "icm_forward": (MLPSpec(k + action_dim, hidden, k, out_init=0.3), "lr_fm"),
        }

    def _action(self, action: Tensor) -> Tensor:
        """The action the two models read (``icm_actions``): the executed one, or the stored one."""
        return executed_action(action) if self.settings.icm_actions == "executed" else action

    def signals(
        self, nets: dict[str, Params], specs: dict[str, MLPSpec], obs: Tensor, action: Tensor, next_obs: Tensor
    ) -> Signals:
        _, forward = icm_losses(nets, specs, obs, self._action(action), next_obs)
        return Signals(forward, forward.new_zeros(forward.shape))  # no estimate: ICM has no meta-critic

    def learn(
        self,
        nets: dict[str, Params],
        opt: dict[str, AdamState],
        specs: dict[str, MLPSpec],
        current: Batch,
        replay: dict[str, Batch] | None,
        mask: Tensor,
        step: OptimiserStep,
    ) -> tuple[dict[str, Params], dict[str, AdamState], Signals]:
        """One step of the three networks by the joint loss: online on the current transition, or on the
        forward model's replay minibatch (``replay["fm"]``); the :class:`Signals` of the current transition
        before the step."""
        seen = self.signals(nets, specs, current["obs"], current["action"], current["next_obs"])
        learned = current if replay is None else replay["fm"]
        obs, action, next_obs = learned["obs"], self._action(learned["action"]), learned["next_obs"]
        beta = self.settings.icm_beta
        # With respect to each network's layers, then flattened (why: minimm.core.networks.layerwise_grad).
        pieces = {name: layers(nets[name], specs[name]) for name in ICM_NETS}
        grads, _ = tree_grad(lambda p: icm_loss(p, specs, obs, action, next_obs, beta), pieces, has_aux=True)
        new_nets, new_opt = {}, {}
        for name in ICM_NETS:
            new_nets[name], new_opt[name] = step(
                name, nets[name], flatten_layers(grads[name], specs[name]), opt[name], mask
            )
        return new_nets, new_opt, seen

    def reward(self, signals: Signals) -> Tensor:
        r = self.settings.icm_eta * signals.error
        return r.tanh() if self.settings.squash_single else r
