"""The kinds' table (minimm.kinds): one row per kind, from which the labels, the lists, the resume rules and
the ablations' verdicts are derived; a kind's records do not depend on a setting its row does not name; and a
new kind is one class and one row."""

import dataclasses

import pytest
import torch

from minimm.analysis.ablations import changed_settings
from minimm.config import KIND_SETTINGS, identity_differences, unused_fields
from minimm.kinds import AGENT_KINDS, AGENT_LABELS, KINDS, MOTIVATED_KINDS, KindInfo, add_kind, agent_kinds
from minimm.paper.facts import PAPER_TEXT_RATES
from minimm.presets import CODE_RATES, preset
from minimm.run.records import RunRecords

#: A value other than every preset's for each setting only some kinds read.
OTHER = dict(
    fm_hidden=(20, 10),
    mc_hidden=(20, 10),
    lr_fm=1e-3,
    lr_mc=1e-3,
    motivation_training="replay",
    motivation_buffer_size=500,
    motivation_batch_size=32,
    sigma=0.05,
    threshold="within",
    surprise_floor=1e-3,
    surprise="exp",
    negative_estimate="clamp",
    squash_single=False,
    eps_fm=0.5,
    eps_mc=2.0,
    icm_eta=0.5,
    icm_beta=0.5,
    icm_actions="stored",
    rnd_obs_norm="none",
    rnd_reward_norm="squash",
    count_bits=8,
    count_beta=0.5,
    count_normalise=False,
)
SHORT = dict(max_episode_steps=60, episodes=3, compile=False)


def test_every_setting_a_row_names_is_a_kinds_setting_and_each_is_read_by_some_kind():
    assert set(OTHER) == KIND_SETTINGS
    for kind in KINDS.values():
        assert set(kind.reads) <= KIND_SETTINGS, kind.name
    assert set().union(*(k.reads for k in KINDS.values())) == KIND_SETTINGS


def test_the_lists_and_labels_come_from_the_rows():
    assert AGENT_KINDS == ("baseline", "forward_model", "meta_critic", "gated")
    assert MOTIVATED_KINDS == ("forward_model", "meta_critic", "gated")
    assert agent_kinds() == (*AGENT_KINDS, "rnd", "icm", "count")
    assert AGENT_LABELS == {
        "baseline": "baseline",
        "forward_model": "forward model",
        "meta_critic": "meta-critic",
        "gated": "meta-critic gated",
        "rnd": "RND",
        "icm": "ICM",
        "count": "SimHash counts",
    }


def test_what_each_kind_never_reads():
    """Transcribed from the classes: the gate squashes both signals whatever squash_single says; the pure
    meta-critic agent reads no gate scale; no kind but ICM reads ICM's settings, none but RND RND's, and none
    but the count kind its own; the forward-model agent, RND and ICM read nothing of the meta-critic or of eq. 5
    and 7; the count kind reads no network's setting and no squash, only when the modules learn."""
    icm = {"icm_eta", "icm_beta", "icm_actions"}
    rnd = {"rnd_obs_norm", "rnd_reward_norm"}
    count = {"count_bits", "count_beta", "count_normalise"}
    eq5 = {"sigma", "threshold", "surprise_floor", "surprise", "negative_estimate"}
    assert unused_fields("baseline") == KIND_SETTINGS
    assert unused_fields("gated") == icm | rnd | count | {"squash_single"}
    assert unused_fields("meta_critic") == icm | rnd | count | {"eps_fm", "eps_mc"}
    assert unused_fields("forward_model") == icm | rnd | count | eq5 | {"mc_hidden", "lr_mc", "eps_fm", "eps_mc"}
    assert unused_fields("rnd") == icm | count | eq5 | {"mc_hidden", "lr_mc", "eps_fm", "eps_mc"}
    assert unused_fields("icm") == rnd | count | eq5 | {"mc_hidden", "lr_mc", "eps_fm", "eps_mc"}
    assert unused_fields("count") == icm | rnd | eq5 | {
        "fm_hidden",
        "mc_hidden",
        "lr_fm",
        "lr_mc",
        "squash_single",
        "eps_fm",
        "eps_mc",
    }


def test_the_modules_settings_are_the_configurations_kind_settings_by_name():
    """MotivationSettings holds kinds' settings only, each under its configuration field's name, and the agent
    fills every one of them from the configuration (no learning rate: the update holds those)."""
    from minimm.agent.settings import motivation_settings
    from minimm.core.motivations import MotivationSettings

    names = {f.name for f in dataclasses.fields(MotivationSettings)}
    assert names <= KIND_SETTINGS and not names & {"lr_fm", "lr_mc"}
    config = preset("mountaincar", "gated", **{k: v for k, v in OTHER.items() if k in names})
    settings = motivation_settings([config])
    assert {name: getattr(settings, name) for name in names} == {name: OTHER[name] for name in names}


def comparable(run):
    return {k: v for k, v in run.records.items() if k != "wall_time"}


@pytest.mark.parametrize("kind", list(KINDS))
def test_a_setting_its_row_does_not_name_does_not_change_a_kinds_records(kind):
    """The rule behind the resume rules and the ablations' verdicts, for every kind: its records are the same
    whatever the settings it never reads (all changed together); a setting it reads does change them (the
    forward model's rate, or for a kind without networks its first own setting)."""
    from minimm.run.trainer import Trainer

    plain = preset("mountaincar", kind, seed=0, **SHORT)
    changed = plain.replace(**{name: OTHER[name] for name in unused_fields(kind)})
    (a,), (b,) = Trainer([plain]).run(), Trainer([changed]).run()
    assert comparable(a) == comparable(b)
    reads = KINDS[kind].reads
    if reads:
        read = {"lr_fm": 1e-2} if "lr_fm" in reads else {n: OTHER[n] for n in reads if n.startswith(kind)}
        (c,) = Trainer([plain.replace(**read)]).run()
        assert comparable(c) != comparable(a)


def test_resume_rules_and_ablation_verdicts_agree_on_what_a_kind_reads():
    def runs(**kw):
        return [RunRecords(preset("mountaincar", kind, seed=0, **kw), {}, {}) for kind in ("gated", "meta_critic")]

    gated, meta = preset("mountaincar", "gated"), preset("mountaincar", "meta_critic")
    assert identity_differences(gated, gated.replace(squash_single=False)) == {}
    assert identity_differences(meta, meta.replace(eps_fm=0.5)) == {}
    # neither kind reads ICM's settings; each reads the other's unread setting, so together they change it
    assert changed_settings(runs(), runs(icm_eta=0.5)) == {}
    assert changed_settings(runs(), runs(squash_single=False)) == {"squash_single": (True, False)}
    gated_only = [runs()[0]], [runs(squash_single=False, eps_mc=2.0)[0]]
    assert changed_settings(*gated_only) == {"eps_mc": (1.0, 2.0)}


def test_a_new_kind_is_one_class_and_one_row():
    """A toy kind (the forward model's error, doubled) is a class and a row: then configurations name it,
    tables label it, the resume rules ignore what it never reads, and it trains beside the paper's kinds."""
    from minimm.core.motivations import KIND_CODES, ForwardModel, register, unregister
    from minimm.run.trainer import Trainer

    add_kind(
        KindInfo(
            "doubled",
            "doubled error",
            paper=False,
            reads=("fm_hidden", "lr_fm", "motivation_training", "motivation_buffer_size", "motivation_batch_size"),
        )
    )

    @register
    class Doubled(ForwardModel):
        name = "doubled"

        def reward(self, signals):
            return 2 * torch.tanh(signals.error)

    try:
        config = preset("mountaincar", "doubled", seed=0, **SHORT)
        assert "doubled" not in CODE_RATES["mountaincar"] and config.lr_fm == PAPER_TEXT_RATES["mountaincar"][0]
        assert AGENT_LABELS["doubled"] == "doubled error" and list(KIND_CODES)[-1] == "doubled"
        assert "squash_single" in unused_fields("doubled")
        assert identity_differences(config, config.replace(squash_single=False, sigma=0.5)) == {}
        forward_model = preset("mountaincar", "forward_model", seed=0, lr_fm=config.lr_fm, **SHORT)
        doubled, forward = Trainer([config, forward_model]).run()
        assert doubled.records["intrinsic_return"][0] == pytest.approx(2 * forward.records["intrinsic_return"][0])
    finally:
        unregister("doubled")
    assert "doubled" not in agent_kinds() and "doubled" not in AGENT_LABELS
    with pytest.raises(ValueError, match="unknown agent 'doubled'"):
        preset("mountaincar", "doubled")


def test_a_class_registered_without_a_row_reads_every_setting():
    from minimm.core.motivations import Gated, register, unregister

    @register
    class Renamed(Gated):
        name = "renamed_gate"

    try:
        assert KINDS["renamed_gate"].reads is None and unused_fields("renamed_gate") == frozenset()
        config = preset("mountaincar", "renamed_gate")
        assert identity_differences(config, config.replace(icm_eta=0.5)) == {"icm_eta": (config.icm_eta, 0.5)}
    finally:
        unregister("renamed_gate")
