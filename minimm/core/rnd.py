"""Random network distillation (Burda, Edwards, Storkey and Klimov 2018), the kind ``rnd``: a predictor f̂ learns
to match a fixed, randomly initialised target network f on the states the agent reaches, and the agent is
paid the predictor's error on the next state,

    e_rnd(s') = ‖f̂(x') − f(x')‖² / k,

the mean over the k outputs (Burda et al.'s code takes the mean; their paper prints the squared norm, the same
reward up to the constant k), x' being the next state as the two networks see it. The error is high on
states like none seen before and falls on familiar ones: a count of visits in disguise, blind to the action
and to how predictable the world is (chapter 10).

By default (``rnd_obs_norm="running"``, ``rnd_reward_norm="return_std"``) the kind is Burda et al.'s, as
their released code computes it:

* **whitened input**: x' = clip((s' − μ_s) / σ_s, −5, 5), per component, μ_s and σ_s² the running mean and
  variance of the next states the agent has met. Without it, a state whose components span unequal ranges
  is novel along its widest one only: Mountain Car's velocity spans ±0.07 and its position [−1.2, 0.6], and
  f of the raw state varies along the velocity about 0.008 times as much;
* **reward over a running scale**: the reward is e_rnd(s') / σ_R, σ_R² the running variance of the
  discounted sum R ← γ_I·R + e_rnd (γ_I = :data:`RND_RETURN_GAMMA`) of the agent's errors, carried across
  episodes as in their code (the intrinsic return is not episodic). The reward keeps a scale the critic
  can follow however large the raw errors, without bounding it.

Both statistics are their code's ``RunningMeanStd`` (the parallel-variance merge, from a prior of mean 0,
variance 1 and weight 10⁻⁴, :data:`RND_PRIOR_COUNT`), kept in float64, one set per agent. What differs
from their code: their state statistics start from 128 × 50 steps of a random agent before training; here
they start from the agent's own steps, from its first (the prior's weight is negligible after one state),
and take in one transition per step rather than one rollout per update. They are a module state
(``rnd_stats``, :class:`~minimm.core.networks.StateSpec`) beside the two networks: stored, checkpointed and
handed to :meth:`RandomNetworkDistillation.learn`, which updates them. Each step, in this order:

1. the reward of every transition the update reads (the DDPG minibatch, the current transition) comes from
   the statistics as the previous step left them;
2. ``learn`` merges the current next state into μ_s, σ_s, and the current transition's e_rnd, computed
   before the step, into R and σ_R (where the agent's modules step: every step online; with replay, once the
   motivation buffer holds a minibatch);
3. the predictor steps on its states whitened by the updated statistics, as theirs trains after the update
   of the statistics.

``rnd_obs_norm="none"`` and ``rnd_reward_norm="squash"`` give the kind of the committed landscape runs: the
raw state in, and the reward ``tanh(e_rnd)`` (raw with ``squash_single=False``), the squash the paper's
forward-model agent gets. Either alone is an ablation of one half. f and f̂ are two-hidden-layer
perceptrons of ``fm_hidden`` units with :data:`RND_FEATURES` outputs, and f̂ learns at ``lr_fm``, where and
when the forward model would (online on the current transition, or from the ``"fm"`` replay minibatch).
"""

from __future__ import annotations

import torch
from torch import Tensor

from minimm.core.motivations import Motivation, Signals, register
from minimm.core.networks import MLPSpec, Params, StateSpec, layerwise_grad, mlp_forward
from minimm.core.optim import AdamState, OptimiserStep
from minimm.core.replay import Batch

#: Outputs of the target and of the predictor.
RND_FEATURES = 16
#: The whitened state is clipped to ±this (Burda et al.'s code: ``tf.clip_by_value(…, -5.0, 5.0)``).
RND_CLIP = 5.0
#: The weight of the running statistics' prior, mean 0 and variance 1 (their ``RunningMeanStd(epsilon=1e-4)``).
RND_PRIOR_COUNT = 1e-4
#: The discount of the running intrinsic return whose std scales the reward (their γ_I, 0.99; the presets'
#: γ is the same).
RND_RETURN_GAMMA = 0.99


def rnd_error(predicted: Tensor, target: Tensor) -> Tensor:
    """e_rnd = ‖f̂(s') − f(s')‖² / k for features ``[P, B, k]``: shape ``[P, B]``; the target gets no gradient."""
    return (predicted - target.detach()).pow(2).mean(dim=-1)


def rnd_loss(params: Params, spec: MLPSpec, next_obs: Tensor, target: Tensor) -> Tensor:
    """The predictor's loss: e_rnd averaged over each agent's minibatch, summed over agents (so agent i's
    gradient is that of its own mean)."""
    return rnd_error(mlp_forward(params, spec, next_obs), target).mean(dim=1).sum()


# ---------------------------------------------------------------- the running statistics
def initial_stats(obs_dim: int) -> tuple[float, ...]:
    """One agent's statistics before any step: the states' mean (0) and variance (1) per component and their
    weight, the intrinsic return's mean (0), variance (1) and weight, and the discounted sum R (0); the
    layout :func:`split_stats` reads."""
    state = (0.0,) * obs_dim + (1.0,) * obs_dim + (RND_PRIOR_COUNT,)
    return state + (0.0, 1.0, RND_PRIOR_COUNT, 0.0)


def split_stats(stats: Tensor, obs_dim: int) -> dict[str, Tensor]:
    """The pieces of ``stats [P, 2·obs_dim + 5]`` (:func:`initial_stats`): ``obs_mean``, ``obs_var``
    ``[P, obs_dim]``, ``obs_count``, ``ret_mean``, ``ret_var``, ``ret_count`` and ``ret`` ``[P, 1]``."""
    s = obs_dim
    if stats.dim() != 2 or stats.shape[1] != 2 * s + 5:
        raise ValueError(f"RND statistics have shape {tuple(stats.shape)}, expected (P, {2 * s + 5}) for {s} states")
    names = ("ret_mean", "ret_var", "ret_count", "ret")
    return {
        "obs_mean": stats[:, :s],
        "obs_var": stats[:, s : 2 * s],
        "obs_count": stats[:, 2 * s : 2 * s + 1],
        **{name: stats[:, 2 * s + 1 + k : 2 * s + 2 + k] for k, name in enumerate(names)},
    }


def merge_moments(
    mean: Tensor, var: Tensor, count: Tensor, batch_mean: Tensor, batch_var: Tensor, batch_count: float
) -> tuple[Tensor, Tensor, Tensor]:
    """Mean, variance and weight of the union of two samples given each one's (the parallel algorithm; Burda
    et al.'s ``RunningMeanStd.update_from_moments`` term for term)."""
    delta = batch_mean - mean
    total = count + batch_count
    new_mean = mean + delta * batch_count / total
    m2 = var * count + batch_var * batch_count + delta.square() * count * batch_count / total
    return new_mean, m2 / total, total


def whiten(obs: Tensor, stats: Tensor) -> Tensor:
    """clip((s − μ_s) / σ_s, −5, 5) of states ``[P, B, S]`` under each agent's statistics, in the states' type
    (their code feeds the mean and ``var ** 0.5`` to the network's type)."""
    pieces = split_stats(stats, obs.shape[-1])
    mean = pieces["obs_mean"].unsqueeze(1).to(obs.dtype)
    std = pieces["obs_var"].sqrt().unsqueeze(1).to(obs.dtype)
    return ((obs - mean) / std).clamp(-RND_CLIP, RND_CLIP)


def update_stats(stats: Tensor, next_obs: Tensor | None = None, error: Tensor | None = None) -> Tensor:
    """The statistics after one transition per agent: its next state ``next_obs [P, S]`` merged into μ_s,
    σ_s²; R ← γ_I·R + e for its e_rnd ``error [P]``, and R merged into the return's moments. Each as one
    sample of weight 1 and variance 0; a part given ``None`` is left as it is."""
    p = split_stats(stats, (stats.shape[1] - 5) // 2)
    obs_mean, obs_var, obs_count = p["obs_mean"], p["obs_var"], p["obs_count"]
    ret, ret_mean, ret_var, ret_count = p["ret"], p["ret_mean"], p["ret_var"], p["ret_count"]
    if next_obs is not None:
        x = next_obs.to(stats.dtype)
        obs_mean, obs_var, obs_count = merge_moments(obs_mean, obs_var, obs_count, x, torch.zeros_like(x), 1.0)
    if error is not None:
        ret = RND_RETURN_GAMMA * ret + error.to(stats.dtype).unsqueeze(-1)
        ret_mean, ret_var, ret_count = merge_moments(ret_mean, ret_var, ret_count, ret, torch.zeros_like(ret), 1.0)
    return torch.cat([obs_mean, obs_var, obs_count, ret_mean, ret_var, ret_count, ret], dim=1)


def return_std(stats: Tensor, obs_dim: int) -> Tensor:
    """σ_R of each agent, ``[P, 1]``: the running std of its discounted intrinsic return."""
    return split_stats(stats, obs_dim)["ret_var"].sqrt()


@register
class RandomNetworkDistillation(Motivation):
    """RND as an agent kind: the predictor's error on the next state as reward (module docstring)."""

    name = "rnd"

    @property
    def _whitens(self) -> bool:
        return self.settings.rnd_obs_norm == "running"

    @property
    def _scales(self) -> bool:
        return self.settings.rnd_reward_norm == "return_std"

    def networks(self, obs_dim: int, action_dim: int) -> dict[str, tuple[MLPSpec, str | None]]:
        spec = MLPSpec(obs_dim, self.settings.fm_hidden, RND_FEATURES, out_init=0.3)
        # The target is drawn first and never trained (no learning rate: no Adam state, no step).
        nets: dict[str, tuple[MLPSpec, str | None]] = {"rnd_target": (spec, None), "rnd_predictor": (spec, "lr_fm")}
        if self._whitens or self._scales:  # the statistics draw nothing: the networks start as without them
            nets["rnd_stats"] = (StateSpec(initial=initial_stats(obs_dim)), None)
        return nets

    def error(self, nets: dict[str, Params], specs: dict[str, MLPSpec], next_obs: Tensor) -> Tensor:
        """e_rnd of the next states ``next_obs [P, B, S]`` (whitened first under ``rnd_obs_norm="running"``)."""
        x = whiten(next_obs, nets["rnd_stats"]) if self._whitens else next_obs
        target = mlp_forward(nets["rnd_target"], specs["rnd_target"], x)
        return rnd_error(mlp_forward(nets["rnd_predictor"], specs["rnd_predictor"], x), target)

    def _paid(self, error: Tensor, nets: dict[str, Params], obs_dim: int) -> Signals:
        """The signals of errors ``[P, B]``: the error as the agent is paid it, e_rnd, or e_rnd / σ_R under
        ``rnd_reward_norm="return_std"`` (the reward reads only the signals, so the scale is applied here);
        no estimate (RND has no meta-critic)."""
        if self._scales:
            error = error / return_std(nets["rnd_stats"], obs_dim).to(error.dtype)
        return Signals(error, error.new_zeros(error.shape))

    def signals(
        self, nets: dict[str, Params], specs: dict[str, MLPSpec], obs: Tensor, action: Tensor, next_obs: Tensor
    ) -> Signals:
        return self._paid(self.error(nets, specs, next_obs), nets, next_obs.shape[-1])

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
        """One step of the statistics (for the agents in ``mask``), then of the predictor: online on the
        current transition, or on the forward model's replay minibatch (``replay["fm"]``); the
        :class:`Signals` of the current transition before the step (module docstring, steps 1-3)."""
        raw = self.error(nets, specs, current["next_obs"])
        seen = self._paid(raw, nets, current["next_obs"].shape[-1])
        new: dict[str, Params] = {}
        if self._whitens or self._scales:
            stats = nets["rnd_stats"]
            updated = update_stats(  # the rows of current are one transition: its first
                stats,
                current["next_obs"][:, 0] if self._whitens else None,
                raw[:, 0] if self._scales else None,
            )
            new["rnd_stats"] = torch.where(mask.unsqueeze(-1), updated, stats)
        next_obs = current["next_obs"] if replay is None else replay["fm"]["next_obs"]
        x = whiten(next_obs, new["rnd_stats"]) if self._whitens else next_obs
        target = mlp_forward(nets["rnd_target"], specs["rnd_target"], x).detach()
        grads = layerwise_grad(rnd_loss)(nets["rnd_predictor"], specs["rnd_predictor"], x, target)
        predictor, opt_predictor = step("rnd_predictor", nets["rnd_predictor"], grads, opt["rnd_predictor"], mask)
        return {"rnd_predictor": predictor, **new}, {"rnd_predictor": opt_predictor}, seen

    def reward(self, signals: Signals) -> Tensor:
        if self._scales:
            return signals.error  # e_rnd / σ_R, unbounded as theirs
        return signals.error.tanh() if self.settings.squash_single else signals.error
