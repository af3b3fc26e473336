"""Random network distillation (Burda, Edwards, Storkey and Klimov 2018), the kind ``rnd``: a predictor f̂ learns
to match a fixed, randomly initialised target network f on the states the agent reaches, and the agent is
paid the predictor's error on the next state,

    e_rnd(s') = ‖f̂(s') − f(s')‖² / k,

the mean over the k outputs (Burda et al.'s code takes the mean; their paper prints the squared norm, the same
reward up to the constant k). The error is high on states like none seen before and falls on familiar ones: a
count of visits in disguise, blind to the action and to how predictable the world is (chapter 10).

Two choices of this library, both documented in chapter 10:

* the reward is ``tanh(e_rnd)`` (raw with ``squash_single=False``), the squash the paper's forward-model agent
  gets. Burda et al. divide the reward by a running standard deviation of the intrinsic return and feed
  f and f̂ observations normalised by running statistics; a squash keeps the update a pure function of the
  networks (no statistics to carry, checkpoint or share between agents) and bounds the reward as for the
  paper's kinds, so the four and these two are paid on one scale;
* f and f̂ are two-hidden-layer perceptrons of ``fm_hidden`` units with :data:`RND_FEATURES` outputs, and
  f̂ learns at ``lr_fm``, where and when the forward model would (online on the current transition, or from
  the ``"fm"`` replay minibatch).
"""

from __future__ import annotations

from torch import Tensor

from minimm.core.motivations import Motivation, Signals, register
from minimm.core.networks import MLPSpec, Params, layerwise_grad, mlp_forward
from minimm.core.optim import AdamState, OptimiserStep
from minimm.core.replay import Batch

#: Outputs of the target and of the predictor.
RND_FEATURES = 16


def rnd_error(predicted: Tensor, target: Tensor) -> Tensor:
    """e_rnd = ‖f̂(s') − f(s')‖² / k for features ``[P, B, k]``: shape ``[P, B]``; the target gets no gradient."""
    return (predicted - target.detach()).pow(2).mean(dim=-1)


def rnd_signal(nets: dict[str, Params], specs: dict[str, MLPSpec], next_obs: Tensor) -> Tensor:
    """e_rnd of the next states ``next_obs [P, B, S]`` under the networks ``rnd_predictor`` and ``rnd_target``."""
    target = mlp_forward(nets["rnd_target"], specs["rnd_target"], next_obs)
    return rnd_error(mlp_forward(nets["rnd_predictor"], specs["rnd_predictor"], next_obs), target)


def rnd_loss(params: Params, spec: MLPSpec, next_obs: Tensor, target: Tensor) -> Tensor:
    """The predictor's loss: e_rnd averaged over each agent's minibatch, summed over agents (so agent i's
    gradient is that of its own mean)."""
    return rnd_error(mlp_forward(params, spec, next_obs), target).mean(dim=1).sum()


@register
class RandomNetworkDistillation(Motivation):
    """RND as an agent kind: the predictor's error on the next state as reward (module docstring)."""

    name = "rnd"

    def networks(self, obs_dim: int, action_dim: int) -> dict[str, tuple[MLPSpec, str | None]]:
        spec = MLPSpec(obs_dim, self.settings.fm_hidden, RND_FEATURES, out_init=0.3)
        # The target is drawn first and never trained (no learning rate: no Adam state, no step).
        return {"rnd_target": (spec, None), "rnd_predictor": (spec, "lr_fm")}

    def signals(
        self, nets: dict[str, Params], specs: dict[str, MLPSpec], obs: Tensor, action: Tensor, next_obs: Tensor
    ) -> Signals:
        error = rnd_signal(nets, specs, next_obs)
        return Signals(error, error.new_zeros(error.shape))  # no estimate: RND has no meta-critic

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
        """One step of the predictor: online on the current transition, or on the forward model's replay
        minibatch (``replay["fm"]``); the :class:`Signals` of the current transition before the step."""
        seen = self.signals(nets, specs, current["obs"], current["action"], current["next_obs"])
        next_obs = current["next_obs"] if replay is None else replay["fm"]["next_obs"]
        target = mlp_forward(nets["rnd_target"], specs["rnd_target"], next_obs).detach()
        grads = layerwise_grad(rnd_loss)(nets["rnd_predictor"], specs["rnd_predictor"], next_obs, target)
        predictor, opt_predictor = step("rnd_predictor", nets["rnd_predictor"], grads, opt["rnd_predictor"], mask)
        return {"rnd_predictor": predictor}, {"rnd_predictor": opt_predictor}, seen

    def reward(self, signals: Signals) -> Tensor:
        return signals.error.tanh() if self.settings.squash_single else signals.error
