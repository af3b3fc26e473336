"""One update of a population of agents, as a pure function: new tensors from old ones, nothing changed in place.

Per agent whose mask is set, in this order (chapter 8 assembles it; :mod:`minimm.agent.reference` is the same
step for one agent in plain PyTorch):

1. the intrinsic reward r_i of every transition of the DDPG minibatch, recomputed by the modules as they
   are now (:meth:`~minimm.core.motivations.PopulationMotivation.reward`; never stored in the buffer);
2. the DDPG update with the reward r + r_i (chapter 5, :func:`minimm.core.ddpg.ddpg_update`);
3. the modules' own step (:meth:`~minimm.core.motivations.Motivation.learn`: online or from replay).

What makes it fast (the gathers inside one compiled graph, the Adam factors from the host inside the
optimiser step, the action reused by the next step) wraps this function in :mod:`minimm.core.compiled`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

from torch import Tensor

from minimm.core.ddpg import DDPGSettings, ddpg_update
from minimm.core.motivations import PopulationMotivation, Signals
from minimm.core.networks import MLPSpec, Params
from minimm.core.optim import AdamState, OptimiserStep, adam_stepper
from minimm.core.replay import Batch

#: The DDPG learner's networks, and those of them with an Adam state.
DDPG_NETS: tuple[str, ...] = ("actor", "critic", "actor_target", "critic_target")
DDPG_OPTIMISED: tuple[str, ...] = ("actor", "critic")


@dataclass(frozen=True)
class UpdateSettings:
    """What an update needs besides tensors: the networks' shapes, DDPG's settings and the population's kinds
    (chapter 5 and appendix E). The actor's and critic's learning rates are DDPG's settings'; ``module_rates`` holds
    those of the modules' optimised networks by name, one per agent; :attr:`rates` reads both."""

    specs: dict[str, MLPSpec]
    ddpg: DDPGSettings
    motivation: PopulationMotivation
    module_rates: dict[str, tuple[float, ...]]

    @property
    def rates(self) -> dict[str, float | tuple[float, ...]]:
        """The learning rate of every optimised network by name (actor and critic first), one per agent or
        one for all."""
        return {"actor": self.ddpg.lr_actor, "critic": self.ddpg.lr_critic, **self.module_rates}


class StepData(NamedTuple):
    """The tensors one update reads besides the networks and their Adam states (chapter 5 and appendix E)."""

    batch: Batch  # the DDPG minibatch of every agent, [P, B, …]
    current: Batch  # each agent's transition of this step, [P, B, …]: B equal rows (1, or 2 when compiled)
    replay: dict[str, Batch] | None  # the modules' minibatches "fm" and "mc" (replay training), else None
    kind_codes: Tensor  # [P], minimm.core.motivations.KIND_CODES
    ddpg_mask: Tensor  # [P] bool: agents whose DDPG learner steps now
    motivation_mask: Tensor  # [P] bool: agents whose modules step now


def update(
    s: UpdateSettings,
    nets: dict[str, Params],
    opt: dict[str, AdamState],
    data: StepData,
    step: OptimiserStep | None = None,
) -> tuple[dict[str, Params], dict[str, AdamState], dict[str, Tensor]]:
    """One update of every agent (steps 1-3 above). Introduced in chapter 8.

    ``step`` makes every optimiser step (:class:`~minimm.core.optim.OptimiserStep`); by default Adam at
    ``s.rates``, each step computing its own bias corrections (eager code only; the compiled wrapper passes
    one built from the host's, :class:`minimm.core.compiled.FastUpdate`). Returns the new networks,
    the new Adam states and, per agent, the critic's loss (``critic_loss``) and, where the population trains
    modules, the current transition's intrinsic reward (``intrinsic``), error and estimate.
    """
    if step is None:
        step = adam_stepper(s.rates)
    motivation, batch = s.motivation, data.batch
    info: dict[str, Tensor] = {}
    r_i: Tensor | float = 0.0
    if motivation.trains:
        signals = motivation.modules.signals(nets, s.specs, batch["obs"], batch["action"], batch["next_obs"])
        r_i = motivation.reward(data.kind_codes, signals)
    new_nets, new_opt, info["critic_loss"] = ddpg_update(
        {k: nets[k] for k in DDPG_NETS},
        {k: opt[k] for k in DDPG_OPTIMISED},
        s.specs,
        batch,
        r_i,
        data.ddpg_mask,
        s.ddpg,
        step,
    )
    if not motivation.trains:
        return {**nets, **new_nets}, {**opt, **new_opt}, info
    modules, modules_opt, seen = motivation.modules.learn(
        nets, opt, s.specs, data.current, data.replay, data.motivation_mask, step
    )
    seen = Signals(seen.error[:, :1], seen.estimate[:, :1])  # the rows of data.current are one transition
    info["intrinsic"] = motivation.reward(data.kind_codes, seen)[:, 0]
    info["error"], info["estimate"] = seen.error[:, 0], seen.estimate[:, 0]
    return {**nets, **new_nets, **modules}, {**opt, **new_opt, **modules_opt}, info
