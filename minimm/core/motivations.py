"""The agent kinds of Table I behind one small interface: each kind's intrinsic reward, and how its modules
learn (chapters 6-8).

A kind is a :class:`Motivation` subclass registered under its name, the ``agent`` field of a configuration.
The paper's four kinds share their modules, the forward model of chapter 6 and the meta-critic of
chapter 7, and the way those learn; they differ only in :meth:`Motivation.reward`:

=================  ==============================================================
``baseline``       none
``forward_model``  tanh(e)  (raw e with ``squash_single=False``, the paper's text)
``meta_critic``    tanh(eq. 5)  (raw eq. 5 with ``squash_single=False``)
``gated``          eq. 7: max(tanh(e)·ε_fm, tanh(eq. 5)·ε_mc)
=================  ==============================================================

Eq. 5 where the meta-critic's estimate is ≤ 0 follows ``negative_estimate``
(:func:`minimm.paper.formulas.surprise_reward`).

A further kind is one more class and one row of :data:`minimm.kinds.KINDS` (its label and the settings it
reads). Random network distillation (:mod:`minimm.core.rnd`, the kind ``rnd``) pays
the error of a predictor that learns to match a fixed random network: its class overrides
:meth:`~Motivation.networks` (the two networks), :meth:`~Motivation.signals` (the predictor's error),
:meth:`~Motivation.learn` (one step of the predictor, by the optimiser step it is given) and
:meth:`~Motivation.reward`, and is decorated with :func:`register`; then ``preset("mountaincar", "rnd")``
trains it. The intrinsic curiosity module (:mod:`minimm.core.icm`, ``icm``) is another; ``minimm.core``
registers both after the paper's four (chapter 10).

A kind whose modules keep state that is no network (the visit counts of :mod:`minimm.core.count`, the
kind ``count``) declares it as tables (:meth:`Motivation.tables`, :class:`TableSpec`): tensors held and
checkpointed beside the networks, never given an optimiser, changed only by the kind's own ``learn``.

Kinds that read different modules may share a population (:class:`PopulationMotivation`): it holds the
networks of each, trains them all, and pays every agent by its own kind from its own kind's modules.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass
from typing import Any, ClassVar, Literal, NamedTuple, Sequence, TypeVar

import numpy as np
import torch
from torch import Tensor

from minimm.core.forward_model import forward_model_error, forward_model_loss
from minimm.core.meta_critic import estimate_error, meta_critic_loss
from minimm.core.networks import MLPSpec, Params, forward_model_spec, layerwise_grad, meta_critic_spec
from minimm.core.optim import AdamState, OptimiserStep
from minimm.core.replay import Batch
from minimm.kinds import KINDS, KindInfo, add_kind, remove_kind
from minimm.paper.facts import NegativeEstimate, SurpriseForm, Threshold
from minimm.paper.formulas import exp_surprise_reward, gated_reward, surprise_reward


@dataclass(frozen=True, kw_only=True)
class MotivationSettings:
    """How e and ẽ become each kind's intrinsic reward, and the sizes of the modules' networks (chapters 6–8).

    Each field is the configuration's setting of the same name, one of those only some kinds read
    (:data:`minimm.kinds.KINDS`); the agent fills them by name
    (:func:`minimm.agent.settings.motivation_settings`). The modules' learning rates are not among them:
    the update holds every network's rate (:class:`minimm.core.update.UpdateSettings`).
    """

    sigma: float
    threshold: Threshold
    surprise_floor: float
    squash_single: bool
    eps_fm: float
    eps_mc: float
    negative_estimate: NegativeEstimate = "signed"
    surprise: SurpriseForm = "ratio"
    icm_eta: float = 0.01
    icm_beta: float = 0.2
    icm_actions: Literal["executed", "stored"] = "executed"
    rnd_obs_norm: Literal["running", "none"] = "running"
    rnd_reward_norm: Literal["return_std", "squash"] = "return_std"
    count_bits: int = 16
    count_beta: float = 0.1
    count_normalise: bool = True
    fm_hidden: tuple[int, int] = (50, 30)
    mc_hidden: tuple[int, int] = (50, 30)


@dataclass(frozen=True)
class TableSpec:
    """A module's state that is no network: ``size`` numbers per agent, drawn once at the start as ``draw``
    says (``"zeros"``, or ``"normal"``: standard normal), then changed only by its kind's ``learn``.

    The population holds a table beside the networks, under its name in the same dictionary, so that a
    checkpoint carries it and an update returns it as it returns the networks; a table has no optimiser.
    """

    size: int
    draw: Literal["zeros", "normal"]

    def init(self, generators: Sequence[np.random.Generator], dtype: torch.dtype) -> Tensor:
        """The table of each agent, ``[len(generators), size]``, agent i's from ``generators[i]`` (drawn in
        float64, then cast, as :func:`minimm.core.networks.init_mlp` draws weights)."""
        if self.draw == "zeros":
            return torch.zeros(len(generators), self.size, dtype=dtype)
        rows = np.stack([rng.standard_normal(self.size) for rng in generators])
        return torch.as_tensor(rows, dtype=dtype)


class Signals(NamedTuple):
    """What the modules say about transitions, each ``[P, B]``: the forward model's error e (eq. 2) and the
    meta-critic's estimate ẽ of it (eq. 4); chapters 6 and 7."""

    error: Tensor
    estimate: Tensor


class Motivation:
    """One agent kind: the modules it reads, how they learn (the paper's, below) and its reward.

    Every method is a pure function of tensors over a population ``[P, …]``, called inside the update
    (:func:`minimm.core.update.update`). Introduced in chapter 6 (forward model), chapter 7 (meta-critic) and
    chapter 8 (the gate and the four kinds side by side).

    Parameters
    ----------
    settings:
        The population's :class:`MotivationSettings`.
    """

    #: The kind's name, the ``agent`` field of a configuration.
    name: ClassVar[str] = ""
    #: Whether the reward reads the modules; a population in which no agent's does trains none.
    reads_modules: ClassVar[bool] = True

    def __init__(self, settings: MotivationSettings) -> None:
        self.settings = settings

    def networks(self, obs_dim: int, action_dim: int) -> dict[str, tuple[MLPSpec, str | None]]:
        """The modules' networks, in the order their initial weights are drawn, each with the configuration
        field of its Adam learning rate (``None``: never trained). Introduced in chapters 6 and 7."""
        s = self.settings
        return {
            "fm": (forward_model_spec(obs_dim, action_dim, s.fm_hidden), "lr_fm"),
            "mc": (meta_critic_spec(obs_dim, action_dim, s.mc_hidden), "lr_mc"),
        }

    def tables(self, obs_dim: int, action_dim: int) -> dict[str, TableSpec]:
        """The modules' state that is no network, in the order it is drawn, after the networks (none for
        the paper's kinds)."""
        return {}

    def signals(
        self, nets: dict[str, Params], specs: dict[str, MLPSpec], obs: Tensor, action: Tensor, next_obs: Tensor
    ) -> Signals:
        """e and ẽ of the transitions ``obs, action, next_obs`` ``[P, B, …]``. Introduced in chapters 6 and 7."""
        return Signals(
            forward_model_error(nets["fm"], specs["fm"], obs, action, next_obs),
            estimate_error(nets["mc"], specs["mc"], obs, action),
        )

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
        """One step of the modules for the agents in ``mask``, each network's by ``step(name, params, grads,
        state, mask)`` (:class:`~minimm.core.optim.OptimiserStep`: the update brings it, fast or plain); returns
        their new networks and Adam states, and the :class:`Signals` of the current transition as the modules
        saw it before this step (shaped like ``current``'s rows; the update reads the first).

        ``current`` is each agent's transition of this step, ``[P, B, …]`` with every row equal: B = 1, or
        B = 2 where the compiled wrapper repeats it (:class:`minimm.core.compiled.FastUpdate`). A mean
        loss over equal rows is the loss of one, so a kind's ``learn`` need not care which.

        * online (``replay`` is ``None``; Mountain Car, Lunar Lander): on the current transition, the
          meta-critic regresses onto the forward model's error *before* the forward model's own step (the
          authors' order; chapter 7);
        * replay (``replay`` holds the minibatches ``"fm"`` and ``"mc"``; Half Cheetah): the forward model
          steps on its minibatch first, then the meta-critic regresses onto the *updated* model's error on
          its own (chapter 17).
        """
        if replay is None:
            obs, action, next_obs = current["obs"], current["action"], current["next_obs"]
            g_fm, error = layerwise_grad(forward_model_loss, has_aux=True)(
                nets["fm"], specs["fm"], obs, action, next_obs
            )
            g_mc, estimate = layerwise_grad(meta_critic_loss, has_aux=True)(nets["mc"], specs["mc"], obs, action, error)
            fm, opt_fm = step("fm", nets["fm"], g_fm, opt["fm"], mask)
            mc, opt_mc = step("mc", nets["mc"], g_mc, opt["mc"], mask)
            return {"fm": fm, "mc": mc}, {"fm": opt_fm, "mc": opt_mc}, Signals(error, estimate)
        seen = self.signals(nets, specs, current["obs"], current["action"], current["next_obs"])
        b = replay["fm"]
        g_fm, _ = layerwise_grad(forward_model_loss, has_aux=True)(
            nets["fm"], specs["fm"], b["obs"], b["action"], b["next_obs"]
        )
        fm, opt_fm = step("fm", nets["fm"], g_fm, opt["fm"], mask)
        b = replay["mc"]
        error = forward_model_error(fm, specs["fm"], b["obs"], b["action"], b["next_obs"]).detach()
        g_mc, _ = layerwise_grad(meta_critic_loss, has_aux=True)(nets["mc"], specs["mc"], b["obs"], b["action"], error)
        mc, opt_mc = step("mc", nets["mc"], g_mc, opt["mc"], mask)
        return {"fm": fm, "mc": mc}, {"fm": opt_fm, "mc": opt_mc}, seen

    def reward(self, signals: Signals) -> Tensor:
        """This kind's intrinsic reward for every agent, shaped like ``signals.error`` (the population keeps
        each agent's own kind's: :meth:`PopulationMotivation.reward`)."""
        raise NotImplementedError

    def surprise(self, signals: Signals) -> Tensor:
        """Predictive surprise, eq. 5, under these settings (chapter 7); with ``surprise="exp"`` the April
        2020 code's ``exp(|e - ẽ|) - 1`` instead (:func:`minimm.paper.formulas.exp_surprise_reward`)."""
        s = self.settings
        if s.surprise == "exp":
            return exp_surprise_reward(signals.error, signals.estimate)
        return surprise_reward(
            signals.error, signals.estimate, s.sigma, s.threshold, s.surprise_floor, s.negative_estimate
        )


#: Every registered kind by name, in the order of their codes (:data:`KIND_CODES`).
MOTIVATIONS: dict[str, type[Motivation]] = {}
#: Each registered kind's integer code, its position in :data:`MOTIVATIONS`.
KIND_CODES: dict[str, int] = {}

M = TypeVar("M", bound=type[Motivation])


def register(cls: M) -> M:
    """Class decorator: make ``cls`` the kind named ``cls.name`` (a configuration may then name it;
    ``tests/test_kinds.py`` registers a toy kind). The kind's row in :data:`minimm.kinds.KINDS` (its label
    and the settings it reads) is added first with :func:`minimm.kinds.add_kind`; without one, the kind
    gets a row that reads every setting."""
    if not cls.name or cls.name in MOTIVATIONS:
        raise ValueError(f"a kind needs a new name; {cls.name!r} is {'taken' if cls.name else 'empty'}")
    if cls.name not in KINDS:
        add_kind(KindInfo(cls.name, cls.name, paper=False, reads=None))
    KIND_CODES[cls.name] = max(KIND_CODES.values(), default=-1) + 1
    MOTIVATIONS[cls.name] = cls
    return cls


def unregister(name: str) -> None:
    """Remove the kind ``name`` added by :func:`register` (the others keep their codes)."""
    del MOTIVATIONS[name], KIND_CODES[name]
    remove_kind(name)


@register
class Baseline(Motivation):
    """DDPG alone (chapter 5): no intrinsic reward."""

    name = "baseline"
    reads_modules = False

    def reward(self, signals: Signals) -> Tensor:
        return torch.zeros_like(signals.error)


@register
class ForwardModel(Motivation):
    """The forward model's error as reward, eqs. 2-3 (chapter 6)."""

    name = "forward_model"

    def reward(self, signals: Signals) -> Tensor:
        return torch.tanh(signals.error) if self.settings.squash_single else signals.error


@register
class MetaCritic(Motivation):
    """Predictive surprise as reward, eq. 5 (chapter 7)."""

    name = "meta_critic"

    def reward(self, signals: Signals) -> Tensor:
        surprise = self.surprise(signals)
        return torch.tanh(surprise) if self.settings.squash_single else surprise


@register
class Gated(Motivation):
    """The gate of eq. 7 between the two signals (chapter 8)."""

    name = "gated"

    def reward(self, signals: Signals) -> Tensor:
        s = self.settings
        if s.surprise == "exp":  # the April 2020 code: max(tanh(e), exp(|e - ẽ|) - 1), the surprise unsquashed
            return torch.maximum(torch.tanh(signals.error) * s.eps_fm, self.surprise(signals) * s.eps_mc)
        return gated_reward(signals.error, self.surprise(signals), s.eps_fm, s.eps_mc)


def _modules_of(cls: type[Motivation]) -> tuple[Any, ...]:
    """What decides a kind's modules: the definitions of its networks, tables, signals and learning."""
    return tuple(inspect.getattr_static(cls, name) for name in ("networks", "tables", "signals", "learn"))


class PopulationMotivation:
    """The kinds of one population: their modules, and each agent's reward by its own kind.

    Kinds that inherit ``networks``, ``signals`` and ``learn`` from one class read the same modules (the
    paper's four). Where the population holds kinds that read different ones (the paper's and ``rnd``, say),
    it holds the networks of each set (:class:`ModuleSet`), trains them all, and pays every agent by its kind
    from its own kind's modules; a baseline joins any population. Introduced in appendix E; chapter 10 mixes
    the paper's kinds with RND and ICM.
    """

    def __init__(self, kinds: Sequence[str], settings: MotivationSettings) -> None:
        unknown = sorted(set(kinds) - set(MOTIVATIONS))
        if unknown:
            raise ValueError(f"unknown agent kind(s) {unknown}; registered: {', '.join(MOTIVATIONS)}")
        present = [MOTIVATIONS[k] for k in dict.fromkeys(kinds)]
        readers = [cls for cls in present if cls.reads_modules]
        owners: list[type[Motivation]] = []  # one class per set of modules, in the order the kinds first appear
        for cls in readers:
            if all(_modules_of(cls) != _modules_of(o) for o in owners):
                owners.append(cls)
        owners = owners or [present[0]]
        #: Each agent's set of modules, an index into the owners (a kind reading none of them: the first).
        self.owner_of = [
            next((j for j, o in enumerate(owners) if _modules_of(o) == _modules_of(MOTIVATIONS[k])), 0) for k in kinds
        ]
        #: The modules' networks, signals and learning: one kind's, or a :class:`ModuleSet` of several.
        self.modules: Motivation | ModuleSet = (
            owners[0](settings) if len(owners) == 1 else ModuleSet([o(settings) for o in owners], self.owner_of)
        )
        #: Whether the population trains its modules (a population of baselines does not).
        self.trains = bool(readers)
        self.kind_codes = torch.tensor([KIND_CODES[k] for k in kinds], dtype=torch.long)
        self._rewarders = [r for o in owners for r in _rewarders(o, settings)]

    def networks(self, obs_dim: int, action_dim: int) -> dict[str, tuple[MLPSpec, str | None]]:
        return self.modules.networks(obs_dim, action_dim)

    def tables(self, obs_dim: int, action_dim: int) -> dict[str, TableSpec]:
        return self.modules.tables(obs_dim, action_dim)

    def draw_orders(self, obs_dim: int, action_dim: int) -> list[tuple[list[str], list[str]]]:
        """Each agent's module networks and tables as two lists: those of its own kind's modules, in the
        order their initial values are drawn from its init stream (so that it starts, and its stream goes on,
        as alone), and those of the population's other sets of modules, which it never reads."""
        parts = self.modules.parts if isinstance(self.modules, ModuleSet) else [self.modules]
        groups = [[*m.networks(obs_dim, action_dim), *m.tables(obs_dim, action_dim)] for m in parts]
        return [(groups[k], [n for j, g in enumerate(groups) if j != k for n in g]) for k in self.owner_of]

    def agent_modules(self, index: int) -> Motivation:
        """The modules agent ``index`` reads (its networks, signals and learning), for one agent's questions."""
        if isinstance(self.modules, ModuleSet):
            return self.modules.parts[self.owner_of[index]]
        return self.modules

    def reward(self, kind_codes: Tensor, signals: Signals) -> Tensor:
        """Each agent's intrinsic reward by its kind (``kind_codes`` ``[P]``, :data:`KIND_CODES`)."""
        return _select(self._rewarders, kind_codes, signals)


class ModuleSet:
    """The modules of kinds that read different ones, in one population: every set's networks, each trained
    as its kind trains them, and :class:`Signals` whose row i is what agent i's own kind's modules say.

    ``owner_of[i]`` is the index in ``parts`` of agent i's modules. Every agent's row of every network is
    trained (as a baseline's forward model is in a mixed population of the paper's kinds); what an agent is
    paid reads only its own set, so it trains as it would alone.
    """

    def __init__(self, parts: Sequence[Motivation], owner_of: Sequence[int]) -> None:
        self.parts = list(parts)
        self._rows = [torch.tensor([o == k for o in owner_of]).unsqueeze(-1) for k in range(len(self.parts))]

    def networks(self, obs_dim: int, action_dim: int) -> dict[str, tuple[MLPSpec, str | None]]:
        merged: dict[str, tuple[MLPSpec, str | None]] = {}
        owner: dict[str, str] = {}
        for m in self.parts:
            for name, value in m.networks(obs_dim, action_dim).items():
                if name in merged:
                    raise ValueError(f"kinds {owner[name]} and {m.name} both name a network {name!r}: rename one")
                merged[name], owner[name] = value, m.name
        return merged

    def tables(self, obs_dim: int, action_dim: int) -> dict[str, TableSpec]:
        merged: dict[str, TableSpec] = {}
        taken = set(self.networks(obs_dim, action_dim))
        for m in self.parts:
            for name, table in m.tables(obs_dim, action_dim).items():
                if name in merged or name in taken:
                    raise ValueError(f"two of the kinds' modules name a network or table {name!r}: rename one")
                merged[name] = table
        return merged

    def _merge(self, signals: Sequence[Signals]) -> Signals:
        error, estimate = signals[0]
        for rows, s in zip(self._rows[1:], signals[1:]):
            error, estimate = torch.where(rows, s.error, error), torch.where(rows, s.estimate, estimate)
        return Signals(error, estimate)

    def signals(
        self, nets: dict[str, Params], specs: dict[str, MLPSpec], obs: Tensor, action: Tensor, next_obs: Tensor
    ) -> Signals:
        return self._merge([m.signals(nets, specs, obs, action, next_obs) for m in self.parts])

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
        new_nets: dict[str, Params] = {}
        new_opt: dict[str, AdamState] = {}
        seen = []
        for m in self.parts:
            part_nets, part_opt, part_seen = m.learn(nets, opt, specs, current, replay, mask, step)
            new_nets.update(part_nets)
            new_opt.update(part_opt)
            seen.append(part_seen)
        return new_nets, new_opt, self._merge(seen)


def _rewarders(owner: type[Motivation], settings: MotivationSettings) -> list[tuple[int, Motivation]]:
    """Every registered kind that reads ``owner``'s modules, with its code."""
    return [
        (KIND_CODES[name], cls(settings))
        for name, cls in MOTIVATIONS.items()
        if cls.reads_modules and _modules_of(cls) == _modules_of(owner)
    ]


def _select(rewarders: list[tuple[int, Motivation]], kind_codes: Tensor, signals: Signals) -> Tensor:
    """Row i of the result is the reward of agent i's kind (zero for a kind that reads no modules)."""
    code = kind_codes.unsqueeze(-1)
    reward = torch.zeros_like(signals.error)
    for k, motivation in rewarders:
        reward = torch.where(code == k, motivation.reward(signals), reward)
    return reward


def intrinsic_reward(kind_codes: Tensor, error: Tensor, estimate: Tensor, s: MotivationSettings) -> Tensor:
    """Each agent's intrinsic reward (table above) from the prediction error and its estimate, ``[P, B]``.

    ``kind_codes`` is ``[P]`` with :data:`KIND_CODES` values of the paper's kinds. Introduced in chapters 6-8.
    """
    return _select(_rewarders(Motivation, s), kind_codes, Signals(error, estimate))
