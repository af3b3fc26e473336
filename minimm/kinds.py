"""Every agent kind in one table: its name, its label, whether it is one of the paper's, and the settings it
reads (torch-free).

One row per kind, in the order of their codes (:data:`minimm.core.motivations.KIND_CODES`). Everything that
names kinds reads them from here: the kinds a configuration may name (:func:`agent_kinds`), the paper's four
(:data:`AGENT_KINDS`, the command line's ``all``), the motivated ones (:data:`MOTIVATED_KINDS`), the labels
(:data:`AGENT_LABELS`), and which settings each kind never reads (:func:`minimm.config.unused_fields`, which
the resume rules and the ablations' verdicts share). A kind's class lives in :mod:`minimm.core`; its row here,
so that a configuration is checked, and a results file read, without loading torch.

A new kind is its class (decorated with :func:`minimm.core.motivations.register`) and one row
(:func:`add_kind`); its own settings, if it has any, are :class:`~minimm.config.Config` fields marked as
kinds' settings. A class registered without a row gets one that reads every setting (``reads=None``), so
that no rule ever ignores a setting it might read.
"""

from __future__ import annotations

from dataclasses import dataclass

#: The settings of the paper's modules: the forward model's (chapter 6), and how every kind's modules learn.
_FORWARD_MODEL = (
    "fm_hidden",
    "lr_fm",
    "motivation_training",
    "motivation_buffer_size",
    "motivation_batch_size",
)
#: The meta-critic's networks and eq. 5 (chapter 7).
_META_CRITIC = ("mc_hidden", "lr_mc", "sigma", "threshold", "surprise_floor", "negative_estimate", "surprise")


@dataclass(frozen=True)
class KindInfo:
    """One agent kind: ``name`` (a configuration's ``agent``), ``label`` (how tables and plots name it),
    ``paper`` (one of Table I's four) and ``reads`` (the configuration fields of the modules and the reward
    that its records depend on, in the order the paper introduces them; every other such field it never
    reads; ``None``: every one)."""

    name: str
    label: str
    paper: bool
    reads: tuple[str, ...] | None

    @property
    def motivated(self) -> bool:
        """Whether the kind has an intrinsic reward (reads any module's setting)."""
        return self.reads is None or bool(self.reads)


#: Every kind by name, in the order of their codes.
KINDS: dict[str, KindInfo] = {
    k.name: k
    for k in (
        KindInfo("baseline", "baseline", True, ()),
        KindInfo("forward_model", "forward model", True, (*_FORWARD_MODEL, "squash_single")),
        KindInfo("meta_critic", "meta-critic", True, (*_FORWARD_MODEL, *_META_CRITIC, "squash_single")),
        KindInfo("gated", "meta-critic gated", True, (*_FORWARD_MODEL, *_META_CRITIC, "eps_fm", "eps_mc")),
        # random network distillation (Burda et al. 2018): a predictor and a fixed random network of the
        # forward model's sizes, at its rate; squash_single only with rnd_reward_norm="squash"
        KindInfo("rnd", "RND", False, (*_FORWARD_MODEL, "squash_single", "rnd_obs_norm", "rnd_reward_norm")),
        # the intrinsic curiosity module (Pathak et al. 2017): three networks of the forward model's sizes
        KindInfo("icm", "ICM", False, (*_FORWARD_MODEL, "squash_single", "icm_eta", "icm_beta", "icm_actions")),
        # SimHash counts (Tang et al. 2017): no network; a state is counted when the modules would learn (the
        # forward model's settings but its sizes and rate)
        KindInfo(
            "count", "SimHash counts", False, (*_FORWARD_MODEL[2:], "count_bits", "count_beta", "count_normalise")
        ),
    )
}

#: The four agents of the paper's Table I, in its order (the command line's ``all``).
AGENT_KINDS: tuple[str, ...] = tuple(k.name for k in KINDS.values() if k.paper)
#: The paper's kinds with an intrinsic reward.
MOTIVATED_KINDS: tuple[str, ...] = tuple(k.name for k in KINDS.values() if k.paper and k.motivated)
#: Every kind's label (kept equal to :data:`KINDS` by :func:`add_kind` and :func:`remove_kind`).
AGENT_LABELS: dict[str, str] = {k.name: k.label for k in KINDS.values()}


def agent_kinds() -> tuple[str, ...]:
    """Every kind a configuration may name, in the order of their codes."""
    return tuple(KINDS)


def add_kind(kind: KindInfo) -> None:
    """Let configurations name ``kind.name``; raises ValueError for a name already taken."""
    if kind.name in KINDS:
        raise ValueError(f"a kind needs a new name; {kind.name!r} is taken")
    KINDS[kind.name] = kind
    AGENT_LABELS[kind.name] = kind.label


def remove_kind(name: str) -> None:
    """No longer let configurations name ``name`` (:func:`minimm.core.motivations.unregister` calls it)."""
    del KINDS[name], AGENT_LABELS[name]
