"""Every setting of a run in one typed dataclass (the book's settings appendix lists them with their sources).

Each field carries a one-line description (the command line's ``--help``: the flags are generated from the
fields) and its roles: whether it may differ between the agents of one population, whether it changes what
a run computes, and whether only some kinds read it (:mod:`minimm.kinds` says which). The paper's presets
are in :mod:`minimm.presets`.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import typing
from dataclasses import dataclass, field, fields
from typing import Any, Literal

from minimm.kinds import KINDS, agent_kinds
from minimm.paper.facts import SURPRISE_FLOOR, NegativeEstimate, SurpriseForm, Threshold

ENV_NAMES: tuple[str, ...] = ("mountaincar", "lunarlander", "halfcheetah")


#: ``absent`` of a field whose absence from a stored configuration means its default.
_DEFAULT = object()


def _doc(
    text: str,
    *,
    per_agent: bool = False,
    identity: bool = True,
    kind_setting: bool = False,
    absent: Any = _DEFAULT,
    **kwargs: Any,
) -> Any:
    """A dataclass field with a one-line description (shown by ``--help``) and its roles: ``per_agent``, it
    may differ between the agents of one population (:data:`PER_AGENT_FIELDS`); ``identity=False``, it
    does not change what a run computes (:data:`NON_IDENTITY_FIELDS`); ``kind_setting``, only the kinds whose
    row in :data:`minimm.kinds.KINDS` names it read it (:func:`unused_fields`); ``absent``, the value a
    stored configuration without the field read as (:data:`ABSENT_MEANS`): what the runs written before the
    field existed computed, where that is not its default."""
    roles = {"per_agent": per_agent, "identity": identity, "kind_setting": kind_setting}
    if absent is not _DEFAULT:
        roles["absent"] = absent
    return field(metadata={"help": text, **roles}, **kwargs)


def _setting(text: str, **kwargs: Any) -> Any:
    """A field that only the kinds naming it in their row read (a motivation setting)."""
    return _doc(text, kind_setting=True, **kwargs)


@dataclass
class Config:
    """All settings of one run (one environment, one agent kind, one seed)."""

    env: str = _doc("environment: mountaincar, lunarlander or halfcheetah", default="mountaincar")
    agent: str = _doc(
        "agent kind: "
        + ", ".join(k.name for k in KINDS.values() if k.paper)
        + " (Table I), "
        + ", ".join(k.name for k in KINDS.values() if not k.paper)
        + " (beyond the paper)",
        default="gated",
        per_agent=True,
    )
    seed: int = _doc("seed of every random source of the run", default=0, per_agent=True)
    episodes: int = _doc(
        "training episodes (each followed by a noise-free test episode)", default=1000, per_agent=True, identity=False
    )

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
    lr_actor: float = _doc("actor Adam learning rate", default=1e-4, per_agent=True)
    lr_critic: float = _doc("critic Adam learning rate", default=2e-4, per_agent=True)

    # Motivation (paper §IV, eq. 1-7)
    fm_hidden: tuple[int, int] = _setting(
        "forward model hidden layer sizes (and those of RND's and ICM's networks)", default=(50, 30)
    )
    mc_hidden: tuple[int, int] = _setting("meta-critic hidden layer sizes", default=(50, 30))
    lr_fm: float = _setting(
        "forward model Adam learning rate (and that of RND's predictor and ICM's networks; ICM's preset: 10x "
        "the actor's)",
        default=1e-4,
        per_agent=True,
    )
    lr_mc: float = _setting("meta-critic Adam learning rate", default=2e-4, per_agent=True)
    motivation_training: Literal["online", "replay"] = _setting(
        "online: forward model and meta-critic learn from the current transition every step; "
        "replay: each from its own replay buffer",
        default="online",
    )
    motivation_buffer_size: int = _setting("capacity of the motivation buffers (replay training)", default=100_000)
    motivation_batch_size: int = _setting("minibatch of the motivation buffers (replay training)", default=64)
    sigma: float = _setting("surprise threshold σ of eq. 5", default=0.01)
    threshold: Threshold = _setting(
        "surprise where |e - ẽ| exceeds σ (text and code) or is within σ (eq. 5 as printed)", default="exceeds"
    )
    surprise_floor: float = _setting(
        "e and |ẽ| are clamped below at this value inside eq. 5 (no NaN/inf)", default=SURPRISE_FLOOR
    )
    surprise: SurpriseForm = _setting(
        "the surprise signal: ratio (eq. 5, e/ẽ + ẽ/e - 2 where |e - ẽ| passes σ) or exp (exp(|e - ẽ|) - 1, no "
        "threshold and unsquashed in the gate: the April 2020 code's variant B)",
        default="ratio",
    )
    negative_estimate: NegativeEstimate = _setting(
        "eq. 5 where the meta-critic's estimate ẽ <= 0: signed (the bracket with ẽ's sign, the July 2020 code: "
        "tanh pays about -1, the gate passes tanh(e)), zero (pays 0, the April 2020 code) or clamp (ẽ raised "
        "to the floor: a maximal surprise, an ablation)",
        default="signed",
        absent="clamp",  # before the field, eq. 5 always clamped ẽ
    )
    squash_single: bool = _setting(
        "tanh on the forward-model and meta-critic agents' rewards (the 2020 code); false: raw e and eq. 5 "
        "as in the paper's text",
        default=True,
    )
    eps_fm: float = _setting("gate scale ε_fm of eq. 7", default=1.0)
    eps_mc: float = _setting("gate scale ε_mc of eq. 7", default=1.0)
    icm_eta: float = _setting(
        "ICM reward scale η: the reward is η/2 ‖φ̂(s') - φ(s')‖² (0.01, Pathak et al.'s PREDICTION_BETA)",
        default=0.01,
    )
    icm_beta: float = _setting(
        "ICM loss weight β: (1 - β) inverse loss + β forward loss (Pathak et al. 2017)", default=0.2
    )
    icm_actions: Literal["executed", "stored"] = _setting(
        "the action ICM's inverse model predicts and its forward model reads: executed (the stored action "
        "clipped to the action space [-1, 1], as the environment ran it) or stored (actor + noise, unclipped)",
        default="executed",
        absent="stored",  # before the field, ICM read the stored action
    )
    rnd_obs_norm: Literal["running", "none"] = _setting(
        "RND's input: running (the next state whitened by the running mean and std of the states seen, "
        "clipped to ±5, Burda et al. 2018) or none (the state as it is)",
        default="running",
        absent="none",  # before the field, RND read the state as it is
    )
    rnd_reward_norm: Literal["return_std", "squash"] = _setting(
        "RND's reward: return_std (the error over the running std of its discounted sum, Burda et al. 2018) "
        "or squash (tanh of the error, the raw error with squash_single false)",
        default="return_std",
        absent="squash",  # before the field, RND's reward was squashed
    )
    count_bits: int = _setting(
        "count kind: bits k of the SimHash code sgn(A g(s)), A a k × D Gaussian matrix (Tang et al. 2017); "
        "the counts are a table of 2^k per agent",
        default=16,
    )
    count_beta: float = _setting("count kind: reward scale β of β / sqrt(n(φ(s'))) (Tang et al. 2017)", default=0.1)
    count_normalise: bool = _setting(
        "count kind: hash the state standardised by the running mean and std of the states counted (Mountain "
        "Car's velocity spans ±0.07 against its position's 1.8); false: the raw state",
        default=True,
    )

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
    noisy_tv: int = _doc(
        "Mountain Car only: this many extra observation dimensions, each uniform in [-1, 1] at every step, "
        "from a stream of the environment's seed (a noisy TV; 0: none)",
        default=0,
    )
    bootstrap_truncation: bool = _doc(
        "bootstrap the critic's target at a time limit (false: a time limit is terminal, as the 2020 code)",
        default=False,
    )
    dtype: Literal["float32", "float64"] = _doc("floating point type of networks and buffers", default="float32")
    compile: bool = _doc("compile the update with torch.compile (faster after a few seconds' warm-up)", default=True)
    checkpoint_every: int = _doc(
        "write a resumable checkpoint every this many episodes (0: never)", default=1, identity=False
    )
    snapshot_every: int = _doc(
        "every this many episodes, snapshot actor, critic, forward model, meta-critic and intrinsic reward on "
        "the state set (visual analysis tool; 0: never)",
        default=0,
        identity=False,
    )

    def __post_init__(self) -> None:
        self._check_types()
        if self.env not in ENV_NAMES:
            raise ValueError(f"unknown environment {self.env!r}; expected one of {', '.join(ENV_NAMES)}")
        if self.agent not in agent_kinds():
            raise ValueError(f"unknown agent {self.agent!r}; expected one of {', '.join(agent_kinds())}")
        self._check_ranges()
        for name in ("actor_hidden", "critic_hidden", "fm_hidden", "mc_hidden"):
            value = tuple(getattr(self, name))
            if len(value) != 2 or min(value) < 1:
                raise ValueError(f"{name} must be two positive layer sizes, got {value}")
            setattr(self, name, value)

    def _check_ranges(self) -> None:
        """Every number in the range its meaning allows."""
        for name in (
            "episodes",
            "batch_size",
            "buffer_size",
            "motivation_buffer_size",
            "motivation_batch_size",
            "count_bits",
        ):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        for name in ("lr_actor", "lr_critic", "lr_fm", "lr_mc", "surprise_floor", "noise_dt", "icm_eta", "count_beta"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if not 0 <= self.icm_beta <= 1:
            raise ValueError(f"icm_beta must be in [0, 1], got {self.icm_beta}")
        if not 0 <= self.gamma <= 1 or not 0 < self.tau <= 1:
            raise ValueError(f"need 0 <= gamma <= 1 and 0 < tau <= 1, got gamma={self.gamma}, tau={self.tau}")
        if self.max_episode_steps is not None and self.max_episode_steps < 1:
            raise ValueError(f"max_episode_steps must be >= 1, got {self.max_episode_steps}")
        for name in ("checkpoint_every", "snapshot_every", "seed", "sigma", "noise_sigma", "noise_theta", "noisy_tv"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.noisy_tv and self.env != "mountaincar":
            raise ValueError(f"noisy_tv is an option of Mountain Car only; {self.env} has none (got {self.noisy_tv})")

    def _check_types(self) -> None:
        """Every field of the type it is declared with, every number finite and every choice one of its type's:
        the same errors from Python as from the command line, before any work (a NaN rate would otherwise
        train an episode, then fail to write its records)."""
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
            elif f.name in CHOICES and value not in CHOICES[f.name]:
                raise ValueError(f"{f.name} must be one of {CHOICES[f.name]}, got {value!r}")

    def replace(self, **changes: Any) -> "Config":
        """A copy with some fields changed (validated)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "Config":
        """Inverse of :meth:`to_dict`; unknown keys are an error (a file from another version).

        A field missing from ``data`` was added after the configuration was written: it reads as what that
        run computed, :data:`ABSENT_MEANS` where that is not the field's default (``negative_estimate``:
        eq. 5 clamping ẽ; RND's and ICM's settings: the kinds as the committed landscape grid computed them,
        :data:`minimm.presets.LANDSCAPE_GRID_SETTINGS`), else the default.
        """
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"unknown configuration fields {unknown}; known fields are {sorted(known)}")
        return cls(**{**ABSENT_MEANS, **data})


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
    return "other"  # strings: checked against their choices


def field_types() -> dict[str, Any]:
    """Resolved type of every field (used to build the command line)."""
    return typing.get_type_hints(Config)


_FIELD_KINDS: dict[str, str] = {name: _field_kind(kind) for name, kind in field_types().items()}

#: The allowed values of every field typed with a ``Literal``, read from its type.
CHOICES: dict[str, tuple[Any, ...]] = {
    name: typing.get_args(kind) for name, kind in field_types().items() if typing.get_origin(kind) is Literal
}


def _with_role(role: str, value: bool) -> frozenset[str]:
    return frozenset(f.name for f in fields(Config) if f.metadata[role] == value)


#: Fields that do not change what a run computes: a stored run may be continued with other values. ``compile``
#: is not one of them: the compiled update rounds float32 differently from the eager one (the same algorithm,
#: other last bits), so a run resumed with the other value would go on from other bits than it started on.
NON_IDENTITY_FIELDS: frozenset[str] = _with_role("identity", False)

#: Fields that may differ between the agents of one population (everything else is shared). The learning
#: rates are per agent because the authors' code ran different ones for the agents of one environment.
PER_AGENT_FIELDS: frozenset[str] = _with_role("per_agent", True)

#: Fields that only some kinds read: those of the modules and the intrinsic rewards.
KIND_SETTINGS: frozenset[str] = _with_role("kind_setting", True)

#: What a stored configuration without a field read as, for the fields whose absence is not their default:
#: the value the runs written before the field existed computed with (:meth:`Config.from_dict`).
ABSENT_MEANS: dict[str, Any] = {f.name: f.metadata["absent"] for f in fields(Config) if "absent" in f.metadata}


def unused_fields(kind: str) -> frozenset[str]:
    """The fields agent kind ``kind`` never reads (:data:`KIND_SETTINGS` its row in
    :data:`minimm.kinds.KINDS` does not name): its records are the same whatever their values (tested), so a
    stored run of that kind may be continued, or kept, under other values, and an ablation that changes
    only them changes nothing for its runs. An unknown kind, or one that reads every setting: none."""
    row = KINDS.get(kind)
    if row is None or row.reads is None:
        return frozenset()
    return KIND_SETTINGS - set(row.reads)


def differences(a: Config, b: Config, ignore: frozenset[str] = frozenset()) -> dict[str, tuple[Any, Any]]:
    """Fields whose values differ between two configurations, as ``{name: (a_value, b_value)}``."""
    da, db = a.to_dict(), b.to_dict()
    return {k: (da[k], db[k]) for k in da if k not in ignore and da[k] != db[k]}


def identity_differences(stored: Config, asked: Config) -> dict[str, tuple[Any, Any]]:
    """The differences that make ``stored`` another run than ``asked``: every field but those that do not
    change what a run computes (:data:`NON_IDENTITY_FIELDS`) and those its agent kind never reads
    (:func:`unused_fields`)."""
    ignore = NON_IDENTITY_FIELDS
    if stored.agent == asked.agent:
        ignore = ignore | unused_fields(asked.agent)
    return differences(stored, asked, ignore=ignore)
