"""Every setting of a run in one typed dataclass, and the paper's presets (the book's settings appendix).

``preset(env, agent)`` gives the configuration the replication uses for that pair; any field can be
overridden from code (``preset("mountaincar", "gated", lr_actor=3e-4)``) or from the command line
(``--lr-actor 3e-4``; the flags are generated from the fields below, with their descriptions as help).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import typing
from collections import Counter
from dataclasses import dataclass, field, fields
from typing import Any, Literal, Sequence

from minimm.paper.facts import PAPER_TEXT_RATES

AGENT_KINDS: tuple[str, ...] = ("baseline", "forward_model", "meta_critic", "gated")
"""The four agents of the paper's Table I."""

LANDSCAPE_KINDS: tuple[str, ...] = ("rnd", "icm")
"""Two kinds of the paper's neighbours, registered by :mod:`minimm.core.rnd` and :mod:`minimm.core.icm`: random
network distillation (Burda et al. 2018) and the intrinsic curiosity module (Pathak et al. 2017)."""


#: The one list of the kinds a configuration may name: the paper's four, the two of the landscape, then any kind
#: a class adds with
#: :func:`minimm.core.motivations.register`, which enters its name here (and its class in the registry beside
#: it). The names live in this torch-free module so that a configuration is checked, and a results file read,
#: without loading the kinds' classes.
_KINDS: list[str] = list(AGENT_KINDS + LANDSCAPE_KINDS)


def agent_kinds() -> tuple[str, ...]:
    """Every kind a configuration may name: the paper's four, ``rnd`` and ``icm``, and any added with
    :func:`minimm.core.motivations.register`."""
    return tuple(_KINDS)


def enter_kind(name: str) -> None:
    """Let configurations name the kind ``name`` (:func:`minimm.core.motivations.register` calls it)."""
    if name not in _KINDS:
        _KINDS.append(name)


def drop_kind(name: str) -> None:
    """No longer let configurations name ``name`` (:func:`minimm.core.motivations.unregister` calls it)."""
    _KINDS.remove(name)


ENV_NAMES: tuple[str, ...] = ("mountaincar", "lunarlander", "halfcheetah")


def _doc(text: str, **kwargs: Any) -> Any:
    """A dataclass field with a one-line description (shown by ``--help``)."""
    return field(metadata={"help": text}, **kwargs)


@dataclass
class Config:
    """All settings of one run (one environment, one agent kind, one seed)."""

    env: str = _doc("environment: mountaincar, lunarlander or halfcheetah", default="mountaincar")
    agent: str = _doc(
        "agent kind: baseline, forward_model, meta_critic or gated (Table I), rnd or icm (the landscape)",
        default="gated",
    )
    seed: int = _doc("seed of every random source of the run", default=0)
    episodes: int = _doc("training episodes (each followed by a noise-free test episode)", default=1000)

    # DDPG
    gamma: float = _doc("discount factor γ", default=0.99)
    tau: float = _doc("soft target update rate τ, applied after every update", default=1e-3)
    batch_size: int = _doc("DDPG minibatch; updates start once the buffer holds more than this", default=64)
    replay_sampling: Literal["replacement", "distinct"] = _doc(
        "minibatch rows drawn with replacement, or distinct (without replacement, the 2020 code's random.sample); "
        "every minibatch of the run",
        default="replacement",
    )
    buffer_size: int = _doc("DDPG replay buffer capacity", default=10_000)
    actor_hidden: tuple[int, int] = _doc("actor hidden layer sizes", default=(40, 30))
    critic_hidden: tuple[int, int] = _doc(
        "critic hidden layer sizes (the action joins after the first)", default=(40, 30)
    )
    lr_actor: float = _doc("actor Adam learning rate", default=1e-4)
    lr_critic: float = _doc("critic Adam learning rate", default=2e-4)

    # Motivation (paper §IV, eq. 1-7)
    fm_hidden: tuple[int, int] = _doc(
        "forward model hidden layer sizes (and those of RND's and ICM's networks)", default=(50, 30)
    )
    mc_hidden: tuple[int, int] = _doc("meta-critic hidden layer sizes", default=(50, 30))
    lr_fm: float = _doc(
        "forward model Adam learning rate (and that of RND's predictor and ICM's networks)", default=1e-4
    )
    lr_mc: float = _doc("meta-critic Adam learning rate", default=2e-4)
    motivation_training: Literal["online", "replay"] = _doc(
        "online: forward model and meta-critic learn from the current transition every step; "
        "replay: each from its own replay buffer",
        default="online",
    )
    motivation_buffer_size: int = _doc("capacity of the motivation buffers (replay training)", default=100_000)
    motivation_batch_size: int = _doc("minibatch of the motivation buffers (replay training)", default=64)
    sigma: float = _doc("surprise threshold σ of eq. 5", default=0.01)
    threshold: Literal["exceeds", "within"] = _doc(
        "surprise where |e - ẽ| exceeds σ (text and code) or is within σ (eq. 5 as printed)", default="exceeds"
    )
    surprise_floor: float = _doc("e and |ẽ| are clamped below at this value inside eq. 5 (no NaN/inf)", default=1e-6)
    surprise: Literal["ratio", "exp"] = _doc(
        "the surprise signal: ratio (eq. 5, e/ẽ + ẽ/e - 2 where |e - ẽ| passes σ) or exp (exp(|e - ẽ|) - 1, no "
        "threshold and unsquashed in the gate: the April 2020 code's variant B)",
        default="ratio",
    )
    negative_estimate: Literal["signed", "zero", "clamp"] = _doc(
        "eq. 5 where the meta-critic's estimate ẽ <= 0: signed (the bracket with ẽ's sign, the July 2020 code: "
        "tanh pays about -1, the gate passes tanh(e)), zero (pays 0, the April 2020 code) or clamp (ẽ raised "
        "to the floor: a maximal surprise, an ablation)",
        default="signed",
    )
    squash_single: bool = _doc(
        "tanh on the forward-model and meta-critic agents' rewards (the 2020 code); false: raw e and eq. 5 "
        "as in the paper's text",
        default=True,
    )
    eps_fm: float = _doc("gate scale ε_fm of eq. 7", default=1.0)
    eps_mc: float = _doc("gate scale ε_mc of eq. 7", default=1.0)
    icm_eta: float = _doc("ICM reward scale η: the reward is η/2 ‖φ̂(s') - φ(s')‖² (Pathak et al. 2017)", default=1.0)
    icm_beta: float = _doc("ICM loss weight β: (1 - β) inverse loss + β forward loss (Pathak et al. 2017)", default=0.2)

    # Exploration
    noise: Literal["ou", "gaussian"] = _doc("exploration noise: Ornstein-Uhlenbeck or Gaussian", default="ou")
    noise_mu: float = _doc("OU mean μ (the state is reset to μ each episode)", default=0.4)
    noise_sigma: float = _doc("noise scale σ (OU diffusion, or Gaussian std)", default=0.2)
    noise_theta: float = _doc("OU mean reversion θ", default=0.15)
    noise_dt: float = _doc("OU time step dt", default=0.01)

    # Protocol and numerics
    max_episode_steps: int | None = _doc(
        "time limit of an episode (default: the environment's own, 999 or 1000 steps)", default=None
    )
    bootstrap_truncation: bool = _doc(
        "bootstrap the critic's target at a time limit (false: a time limit is terminal, as the 2020 code)",
        default=False,
    )
    dtype: Literal["float32", "float64"] = _doc("floating point type of networks and buffers", default="float32")
    compile: bool = _doc("compile the update with torch.compile (faster after a few seconds' warm-up)", default=True)
    checkpoint_every: int = _doc("write a resumable checkpoint every this many episodes (0: never)", default=1)
    snapshot_every: int = _doc(
        "every this many episodes, snapshot actor, critic, forward model, meta-critic and intrinsic reward on "
        "the state set (visual analysis tool; 0: never)",
        default=0,
    )

    def __post_init__(self) -> None:
        self._check_types()
        if self.env not in ENV_NAMES:
            raise ValueError(f"unknown environment {self.env!r}; expected one of {', '.join(ENV_NAMES)}")
        if self.agent not in agent_kinds():
            raise ValueError(f"unknown agent {self.agent!r}; expected one of {', '.join(agent_kinds())}")
        for name in ("episodes", "batch_size", "buffer_size", "motivation_buffer_size", "motivation_batch_size"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        for name in ("lr_actor", "lr_critic", "lr_fm", "lr_mc", "surprise_floor", "noise_dt", "icm_eta"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if not 0 <= self.icm_beta <= 1:
            raise ValueError(f"icm_beta must be in [0, 1], got {self.icm_beta}")
        if not 0 <= self.gamma <= 1 or not 0 < self.tau <= 1:
            raise ValueError(f"need 0 <= gamma <= 1 and 0 < tau <= 1, got gamma={self.gamma}, tau={self.tau}")
        for name in ("actor_hidden", "critic_hidden", "fm_hidden", "mc_hidden"):
            value = tuple(getattr(self, name))
            if len(value) != 2 or min(value) < 1:
                raise ValueError(f"{name} must be two positive layer sizes, got {value}")
            setattr(self, name, value)
        for name, allowed in (
            ("motivation_training", ("online", "replay")),
            ("threshold", ("exceeds", "within")),
            ("negative_estimate", ("signed", "zero", "clamp")),
            ("surprise", ("ratio", "exp")),
            ("replay_sampling", ("replacement", "distinct")),
            ("noise", ("ou", "gaussian")),
            ("dtype", ("float32", "float64")),
        ):
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name} must be one of {allowed}, got {getattr(self, name)!r}")
        if self.max_episode_steps is not None and self.max_episode_steps < 1:
            raise ValueError(f"max_episode_steps must be >= 1, got {self.max_episode_steps}")
        if self.checkpoint_every < 0:
            raise ValueError(f"checkpoint_every must be >= 0, got {self.checkpoint_every}")
        if self.snapshot_every < 0:
            raise ValueError(f"snapshot_every must be >= 0, got {self.snapshot_every}")
        if self.seed < 0:
            raise ValueError(f"seed must be >= 0, got {self.seed}")
        for name in ("sigma", "noise_sigma", "noise_theta"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")

    def _check_types(self) -> None:
        """Every field of the type it is declared with, and every number finite: the same errors from Python
        as from the command line, before any work (a NaN rate would otherwise train an episode, then fail
        to write its records)."""
        for f in fields(self):
            value, kind = getattr(self, f.name), _FIELD_KINDS[f.name]
            if kind == "int" or (kind == "int?" and value is not None):
                if isinstance(value, bool) or not isinstance(value, numbers.Integral):
                    raise ValueError(f"{f.name} must be an integer, got {value!r}")
                setattr(self, f.name, int(value))  # a numpy integer, say, as the int its JSON needs
            elif kind == "float":
                if isinstance(value, bool) or not isinstance(value, numbers.Real):
                    raise ValueError(f"{f.name} must be a number, got {value!r}")
                if not math.isfinite(value):
                    raise ValueError(f"{f.name} must be finite, got {value!r}")
            elif kind == "bool" and not isinstance(value, bool):
                raise ValueError(f"{f.name} must be true or false, got {value!r}")
            elif kind == "pair":
                if not isinstance(value, (tuple, list)) or any(
                    isinstance(x, bool) or not isinstance(x, int) for x in value
                ):
                    raise ValueError(f"{f.name} must be two integer layer sizes, got {value!r}")

    def replace(self, **changes: Any) -> "Config":
        """A copy with some fields changed (validated)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "Config":
        """Inverse of :meth:`to_dict`; unknown keys are an error (a file from another version).

        A configuration without ``negative_estimate`` was written before the field existed, when eq. 5
        always clamped ẽ: it reads as ``"clamp"``, what that run computed.
        """
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"unknown configuration fields {unknown}; known fields are {sorted(known)}")
        return cls(**{"negative_estimate": "clamp", **data})


def _field_kind(annotation: Any) -> str:
    """How :meth:`Config._check_types` checks a field of this (resolved) type."""
    if annotation is bool:
        return "bool"
    if annotation is int:
        return "int"
    if annotation == (int | None):
        return "int?"
    if annotation is float:
        return "float"
    if annotation == tuple[int, int]:
        return "pair"
    return "other"  # strings: checked against their choices in __post_init__


_FIELD_KINDS: dict[str, str] = {name: _field_kind(kind) for name, kind in typing.get_type_hints(Config).items()}

#: Fields that do not change what a run computes: a stored run may be continued with other values. ``compile``
#: is not one of them: the compiled update rounds float32 differently from the eager one (the same algorithm,
#: other last bits), so a run resumed with the other value would go on from other bits than it started on.
NON_IDENTITY_FIELDS: frozenset[str] = frozenset({"episodes", "checkpoint_every", "snapshot_every"})

#: Fields that may differ between the agents of one population (everything else is shared). The learning
#: rates are per agent because the authors' code ran different ones for the agents of one environment.
PER_AGENT_FIELDS: frozenset[str] = frozenset({"agent", "seed", "episodes", "lr_actor", "lr_critic", "lr_fm", "lr_mc"})

_SURPRISE_FIELDS = frozenset(
    {"sigma", "threshold", "surprise_floor", "negative_estimate", "surprise", "eps_fm", "eps_mc"}
)
_ICM_FIELDS = frozenset({"icm_eta", "icm_beta"})
_MOTIVATION_FIELDS = (
    _SURPRISE_FIELDS
    | _ICM_FIELDS
    | {
        "fm_hidden",
        "mc_hidden",
        "lr_fm",
        "lr_mc",
        "squash_single",
        "motivation_training",
        "motivation_buffer_size",
        "motivation_batch_size",
    }
)

#: Fields an agent kind never reads: its records are the same whatever their values (tested), so a stored run
#: of that kind may be continued, or kept, under other values. A baseline reads no motivation setting; the
#: forward-model agent nothing of the meta-critic or of eq. 5 and 7; the pure meta-critic agent no gate scale;
#: the gate squashes both signals whatever ``squash_single`` says. No paper kind reads ICM's settings; RND and
#: ICM read no meta-critic, nothing of eq. 5 and 7, and RND none of ICM's settings.
UNUSED_FIELDS: dict[str, frozenset[str]] = {
    "baseline": _MOTIVATION_FIELDS,
    "forward_model": _SURPRISE_FIELDS | _ICM_FIELDS | {"mc_hidden", "lr_mc"},
    "meta_critic": _ICM_FIELDS | {"eps_fm", "eps_mc"},
    "gated": _ICM_FIELDS | {"squash_single"},
    "rnd": _SURPRISE_FIELDS | _ICM_FIELDS | {"mc_hidden", "lr_mc"},
    "icm": _SURPRISE_FIELDS | {"mc_hidden", "lr_mc"},
}

_PRESETS: dict[str, dict[str, Any]] = {
    "mountaincar": dict(
        actor_hidden=(40, 30),
        critic_hidden=(40, 30),
        fm_hidden=(50, 30),
        mc_hidden=(50, 30),
        motivation_training="online",
        buffer_size=10_000,
        noise="ou",
        noise_mu=0.4,
        noise_sigma=0.2,
        noise_theta=0.15,
        noise_dt=0.01,
        episodes=1000,
        checkpoint_every=1,
    ),
    "lunarlander": dict(
        actor_hidden=(160, 120),
        critic_hidden=(160, 120),
        fm_hidden=(200, 120),
        mc_hidden=(200, 120),
        motivation_training="online",
        buffer_size=10_000,
        noise="gaussian",
        noise_mu=0.0,
        noise_sigma=0.2,
        episodes=4000,
        checkpoint_every=1,
    ),
    "halfcheetah": dict(
        actor_hidden=(128, 64),
        critic_hidden=(128, 64),
        fm_hidden=(128, 128),
        mc_hidden=(128, 64),
        motivation_training="replay",
        buffer_size=100_000,
        motivation_buffer_size=100_000,
        motivation_batch_size=64,
        noise="gaussian",
        noise_mu=0.0,
        noise_sigma=0.2,
        episodes=6000,
        checkpoint_every=10,
    ),
}

#: The rates (lr_fm, lr_mc) the authors' 2020 code ran, per environment and agent: the presets' defaults,
#: because a replication reproduces what was run. Mountain Car's script ran 2e-4 / 2e-4 for every motivated
#: agent; Lunar Lander's 1e-4 for the forward-model agent but 2e-4 / 2e-3 for the meta-critic and gated
#: agents. A baseline reads neither; it is given its environment's forward-model agent's.
CODE_RATES: dict[str, dict[str, tuple[float, float]]] = {
    "mountaincar": dict.fromkeys(AGENT_KINDS, (2e-4, 2e-4)),
    "lunarlander": {
        "baseline": (1e-4, 2e-4),
        "forward_model": (1e-4, 2e-4),
        "meta_critic": (2e-4, 2e-3),
        "gated": (2e-4, 2e-3),
    },
    "halfcheetah": dict.fromkeys(AGENT_KINDS, (1e-3, 2e-3)),
}
# RND's predictor and ICM's three networks learn where the forward model does, at its rate: each pays the error
# of a model as the forward-model agent does, so a comparison changes the model and not its step size.
for _rates in CODE_RATES.values():
    _rates.update(dict.fromkeys(LANDSCAPE_KINDS, _rates["forward_model"]))


#: Earlier versions of the authors' code, as the settings in which each differs from the preset, per
#: environment and agent. ``"2020-04-10"`` is the Mountain Car script of commit 8184426 (10 April 2020,
#: ``DDPG_MountainCar.py``), the last before the 40-30 networks: actor and critic 400-300 (forward model and
#: meta-critic 50-30, rates and noise as the preset), its baseline run for 500 episodes, its forward-model agent
#: for 2,000 and its gated agent for 1,000 with the surprise ``exp(|e - ẽ|) - 1`` (variant B). That script has
#: no pure meta-critic agent. Its trials per agent were 7, 3 and 9 (:data:`ERA_TRIALS`).
ERAS: dict[str, dict[str, dict[str, dict[str, Any]]]] = {
    "2020-04-10": {
        "mountaincar": {
            # surprise is read by the gated agent alone; the others carry it so that they share its populations
            "baseline": dict(actor_hidden=(400, 300), critic_hidden=(400, 300), surprise="exp", episodes=500),
            "forward_model": dict(actor_hidden=(400, 300), critic_hidden=(400, 300), surprise="exp", episodes=2000),
            "gated": dict(actor_hidden=(400, 300), critic_hidden=(400, 300), surprise="exp", episodes=1000),
        }
    },
}

#: How many trials of each agent the era's script ran (``for i in range(…)``).
ERA_TRIALS: dict[str, dict[str, dict[str, int]]] = {
    "2020-04-10": {"mountaincar": {"baseline": 7, "forward_model": 3, "gated": 9}},
}


#: The surprise the gated agent of the authors' Mountain Car script computed, commit by commit (their
#: repository's history, 2020): ``(commit, first day, day the next of these commits replaced it, surprise,
#: actor and critic hidden sizes)``. ``"exp"`` is variant B, ``max(tanh e, exp|e − ẽ| − 1)`` (``surprise="exp"``);
#: ``"eq5"`` is eq. 5's form inside the gate, ``max(tanh(e/ẽ + ẽ/e − 2)·[|e − ẽ| > σ], 0)`` (the preset). From
#: ``4c655e4`` (30 June) the committed script cannot run its motivated agents until November, and no script
#: of 2020 has a pure meta-critic agent; no run log says which of these produced Table II.
GATED_SURPRISE_HISTORY: tuple[tuple[str, str, str, str, tuple[int, int]], ...] = (
    ("8184426", "2020-04-10", "2020-04-24", "exp", (400, 300)),
    ("aa2f856", "2020-04-24", "2020-06-27", "eq5", (40, 30)),
    ("c501cfe", "2020-06-27", "2020-06-30", "exp", (40, 30)),
)


def era_settings(era: str, env: str, agent: str) -> dict[str, Any]:
    """The settings in which the authors' code of ``era`` (a key of :data:`ERAS`) differs from the preset
    for ``env`` and ``agent``. Raises ValueError where that code had no such environment or agent."""
    if era not in ERAS:
        raise ValueError(f"unknown era {era!r}; known: {', '.join(ERAS)}")
    if env not in ERAS[era] or agent not in ERAS[era][env]:
        have = ", ".join(f"{e} ({', '.join(kinds)})" for e, kinds in ERAS[era].items())
        raise ValueError(f"the code of {era} has no {agent} agent for {env}; it has: {have}")
    return dict(ERAS[era][env][agent])


def preset(env: str, agent: str = "gated", era: str | None = None, **overrides: Any) -> Config:
    """The paper's configuration for ``env`` and ``agent``, with ``overrides`` applied; with ``era``, the
    settings of that earlier version of the authors' code first (:data:`ERAS`).

    Raises ValueError for an unknown environment, agent, era or field.
    """
    if env not in _PRESETS:
        raise ValueError(f"unknown environment {env!r}; expected one of {', '.join(ENV_NAMES)}")
    known = {f.name for f in fields(Config)}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ValueError(f"unknown configuration fields {unknown}; known fields are {sorted(known)}")
    if agent not in agent_kinds():
        raise ValueError(f"unknown agent {agent!r}; expected one of {', '.join(agent_kinds())}")
    lr_fm, lr_mc = CODE_RATES[env].get(agent, PAPER_TEXT_RATES[env])  # a kind the paper has not: its text's rates
    past = era_settings(era, env, agent) if era is not None else {}
    return Config(**{**_PRESETS[env], "lr_fm": lr_fm, "lr_mc": lr_mc, "env": env, "agent": agent, **past, **overrides})


def differences(a: Config, b: Config, ignore: frozenset[str] = frozenset()) -> dict[str, tuple[Any, Any]]:
    """Fields whose values differ between two configurations, as ``{name: (a_value, b_value)}``."""
    da, db = a.to_dict(), b.to_dict()
    return {k: (da[k], db[k]) for k in da if k not in ignore and da[k] != db[k]}


def identity_differences(stored: Config, asked: Config) -> dict[str, tuple[Any, Any]]:
    """The differences that make ``stored`` another run than ``asked``: every field but those that do not
    change what a run computes (:data:`NON_IDENTITY_FIELDS`) and those its agent kind never reads
    (:data:`UNUSED_FIELDS`)."""
    ignore = NON_IDENTITY_FIELDS
    if stored.agent == asked.agent:
        ignore = ignore | UNUSED_FIELDS.get(asked.agent, frozenset())
    return differences(stored, asked, ignore=ignore)


def format_preset_differences(configs: Sequence[Config]) -> str:
    """One line for a reader: whether ``configs`` (a grid's runs) are each their environment's and agent's
    preset in every field their agent reads (:func:`identity_differences`), else every field that differs
    with its values, the preset's and in how many runs; then the policy of eq. 5 on negative estimates
    (``negative_estimate``) of the runs that read it. ``minimm table`` and chapters 9 and 10 print it.

    Raises ValueError for a configuration of an environment without a preset.
    """
    changed: Counter[tuple[str, Any, Any]] = Counter()  # (field, ours, the preset's) -> runs
    for c in configs:
        for name, values in identity_differences(c, preset(c.env, c.agent, seed=c.seed)).items():
            ours, theirs = (tuple(v) if isinstance(v, list) else v for v in values)
            changed[(name, ours, theirs)] += 1
    total = len(configs)
    if not changed:
        runs = "the run is" if total == 1 else f"each of the {total} runs is"
        line = f"settings: {runs} its environment's preset in every field its agent reads"
    else:
        line = f"settings differing from the preset ({total} {'run' if total == 1 else 'runs'} in all): " + "; ".join(
            f"{name} {ours!r} in {count} (the preset: {theirs!r})" for (name, ours, theirs), count in changed.items()
        )
    readers = [c for c in configs if "negative_estimate" not in UNUSED_FIELDS.get(c.agent, frozenset())]
    if readers:
        policies = Counter(c.negative_estimate for c in readers)
        line += (
            "; eq. 5 on negative estimates: "
            + ", ".join(f"{p!r} in {count}" for p, count in policies.items())
            + f" of the {len(readers)} runs that read it"
        )
    return line


def field_types() -> dict[str, Any]:
    """Resolved type of every field (used to build the command line)."""
    return typing.get_type_hints(Config)
