"""Presets hold the settings of the book's settings appendix; every field can be overridden from code and from
the command line."""

import dataclasses

import pytest

from minimm.cli import build_parser, config_overrides
from minimm.config import Config, differences, identity_differences
from minimm.paper.facts import PAPER_TEXT_RATES
from minimm.presets import format_preset_differences, preset


def test_presets_follow_the_replication_settings():
    mc = preset("mountaincar", "gated")
    assert (mc.actor_hidden, mc.critic_hidden, mc.fm_hidden, mc.mc_hidden) == ((40, 30), (40, 30), (50, 30), (50, 30))
    assert (mc.noise, mc.noise_mu, mc.noise_sigma, mc.noise_theta, mc.noise_dt) == ("ou", 0.4, 0.2, 0.15, 0.01)
    assert (mc.buffer_size, mc.episodes, mc.motivation_training) == (10_000, 1000, "online")
    ll = preset("lunarlander", "baseline")
    assert (ll.actor_hidden, ll.fm_hidden, ll.noise, ll.noise_sigma, ll.episodes) == (
        (160, 120),
        (200, 120),
        "gaussian",
        0.2,
        4000,
    )
    hc = preset("halfcheetah", "forward_model")
    assert (hc.actor_hidden, hc.fm_hidden, hc.mc_hidden, hc.lr_fm, hc.lr_mc) == (
        (128, 64),
        (128, 128),
        (128, 64),
        1e-3,
        2e-3,
    )
    assert (hc.motivation_training, hc.buffer_size, hc.motivation_buffer_size, hc.episodes) == (
        "replay",
        100_000,
        100_000,
        6000,
    )
    for c in (mc, ll, hc):
        assert (c.gamma, c.tau, c.batch_size, c.lr_actor, c.lr_critic, c.sigma, c.threshold) == (
            0.99,
            1e-3,
            64,
            1e-4,
            2e-4,
            0.01,
            "exceeds",
        )
        assert c.bootstrap_truncation is False and c.squash_single is True


def test_override_from_code_and_roundtrip():
    c = preset("mountaincar", "meta_critic", seed=4, lr_actor=3e-4, fm_hidden=(8, 8), threshold="within")
    assert (c.seed, c.lr_actor, c.fm_hidden, c.threshold) == (4, 3e-4, (8, 8), "within")
    assert Config.from_dict(c.to_dict()) == c
    assert differences(c, preset("mountaincar", "meta_critic", seed=4)) == {
        "lr_actor": (3e-4, 1e-4),
        "fm_hidden": ([8, 8], [50, 30]),
        "threshold": ("within", "exceeds"),
    }


def test_every_field_has_a_flag_and_help():
    parser = build_parser()
    train = parser._subparsers._group_actions[0].choices["train"]  # noqa: SLF001
    dests = {a.dest for a in train._actions}  # noqa: SLF001
    for f in dataclasses.fields(Config):
        assert {"seed": "seeds"}.get(f.name, f.name) in dests, f.name
        assert f.metadata.get("help"), f"field {f.name} has no description"


def test_override_from_the_command_line():
    args = build_parser().parse_args(
        [
            "train",
            "lunarlander",
            "--lr-actor",
            "0.001",
            "--actor-hidden",
            "64,32",
            "--no-squash-single",
            "--threshold",
            "within",
            "--dtype",
            "float64",
        ]
    )
    over = config_overrides(args)
    assert over == {
        "lr_actor": 0.001,
        "actor_hidden": (64, 32),
        "squash_single": False,
        "threshold": "within",
        "dtype": "float64",
    }
    c = preset("lunarlander", "gated", **over)
    assert c.actor_hidden == (64, 32) and c.critic_hidden == (160, 120)


@pytest.mark.parametrize(
    "bad,match",
    [
        (dict(agent="curious"), "unknown agent 'curious'"),
        (dict(env="pong"), "unknown environment 'pong'"),
        (dict(batch_size=0), "batch_size must be >= 1"),
        (dict(lr_actor=-1.0), "lr_actor must be > 0"),
        (dict(actor_hidden=(3,)), "actor_hidden must be two positive layer sizes"),
        (dict(noise="pink"), "noise must be one of"),
        (dict(negative_estimate="abs"), "negative_estimate must be one of"),
        (dict(gamma=1.5), "gamma"),
        (dict(lr_critic=float("inf")), "lr_critic must be finite, got inf"),
        (dict(sigma=float("nan")), "sigma must be finite, got nan"),
        (dict(eps_fm=float("nan")), "eps_fm must be finite"),
        (dict(noise_sigma=float("nan")), "noise_sigma must be finite"),
        (dict(noise_sigma=-0.1), "noise_sigma must be >= 0"),
        (dict(seed="3"), "seed must be an integer, got '3'"),
        (dict(seed=-1), "seed must be >= 0, got -1"),
        (dict(episodes=1.5), "episodes must be an integer, got 1.5"),
        (dict(episodes=True), "episodes must be an integer"),
        (dict(compile="no"), "compile must be true or false, got 'no'"),
        (dict(max_episode_steps=2.5), "max_episode_steps must be an integer"),
        (dict(lr_actor="fast"), "lr_actor must be a number"),
        (dict(actor_hidden=(40.5, 30)), "actor_hidden must be two integer layer sizes"),
    ],
)
def test_invalid_configuration_is_a_clear_error(bad, match):
    with pytest.raises(ValueError, match=match):
        Config(**bad)


def test_unknown_field_is_an_error():
    with pytest.raises(ValueError, match=r"unknown configuration fields \['learning_rate'\]"):
        preset("mountaincar", learning_rate=1.0)
    with pytest.raises(ValueError, match="unknown configuration fields"):
        Config.from_dict({**Config().to_dict(), "extra": 1})


@pytest.mark.parametrize(
    "env,agent,lr_fm,lr_mc",
    [
        ("mountaincar", "forward_model", 2e-4, 2e-4),
        ("mountaincar", "meta_critic", 2e-4, 2e-4),
        ("mountaincar", "gated", 2e-4, 2e-4),
        ("lunarlander", "forward_model", 1e-4, 2e-4),
        ("lunarlander", "meta_critic", 2e-4, 2e-3),
        ("lunarlander", "gated", 2e-4, 2e-3),
        ("halfcheetah", "forward_model", 1e-3, 2e-3),
        ("halfcheetah", "gated", 1e-3, 2e-3),
    ],
)
def test_presets_carry_the_learning_rates_the_authors_code_ran(env, agent, lr_fm, lr_mc):
    c = preset(env, agent)
    assert (c.lr_fm, c.lr_mc, c.negative_estimate) == (lr_fm, lr_mc, "signed")
    # the paper's text values stay one override away
    text = preset(env, agent, lr_fm=PAPER_TEXT_RATES[env][0], lr_mc=PAPER_TEXT_RATES[env][1])
    assert (text.lr_fm, text.lr_mc) == PAPER_TEXT_RATES[env]
    assert PAPER_TEXT_RATES["mountaincar"] == PAPER_TEXT_RATES["lunarlander"] == (1e-4, 2e-4)


def test_negative_estimate_flag():
    args = build_parser().parse_args(["replicate", "mountaincar", "--negative-estimate", "zero"])
    assert config_overrides(args) == {"negative_estimate": "zero"}
    with pytest.raises(SystemExit):
        build_parser().parse_args(["train", "mountaincar", "--negative-estimate", "abs"])


def test_a_file_from_before_the_policy_existed_reads_as_clamp():
    old = preset("mountaincar", "gated").to_dict()
    del old["negative_estimate"]
    assert Config.from_dict(old).negative_estimate == "clamp"
    assert Config.from_dict(preset("mountaincar", "gated").to_dict()).negative_estimate == "signed"


def test_identity_differences_ignore_what_an_agent_kind_never_reads():
    old_rates = dict(lr_fm=1e-4, lr_mc=2e-4, negative_estimate="clamp")
    # a baseline reads no motivation setting; a forward-model agent reads lr_fm but not eq. 5
    assert identity_differences(preset("mountaincar", "baseline", **old_rates), preset("mountaincar", "baseline")) == {}
    assert identity_differences(
        preset("mountaincar", "forward_model", **old_rates), preset("mountaincar", "forward_model")
    ) == {"lr_fm": (1e-4, 2e-4)}
    assert (
        identity_differences(
            preset("lunarlander", "forward_model", lr_mc=2e-3, negative_estimate="clamp"),
            preset("lunarlander", "forward_model"),
        )
        == {}
    )
    assert identity_differences(preset("mountaincar", "gated", **old_rates), preset("mountaincar", "gated")) == {
        "lr_fm": (1e-4, 2e-4),
        "negative_estimate": ("clamp", "signed"),
    }
    assert identity_differences(
        preset("mountaincar", "meta_critic", negative_estimate="zero"), preset("mountaincar", "meta_critic")
    ) == {"negative_estimate": ("zero", "signed")}
    # the run's length and the checkpoint schedule never count (compile does: test_compile_is_part_of_a_runs_identity)
    assert (
        identity_differences(
            preset("mountaincar", "gated", episodes=3, checkpoint_every=4), preset("mountaincar", "gated")
        )
        == {}
    )


def test_format_preset_differences_names_each_changed_field_and_the_policy_of_eq_5():
    grid = [
        preset("mountaincar", agent, seed=s, episodes=7)
        for agent in ("baseline", "forward_model", "gated")
        for s in (0, 1)
    ]
    assert format_preset_differences(grid) == (
        "settings: each of the 6 runs is its environment's preset in every field its agent reads; "
        "eq. 5 on negative estimates: 'signed' in 2 of the 2 runs that read it"
    )
    old = [
        preset("mountaincar", "gated", seed=0, lr_fm=1e-4, negative_estimate="clamp"),
        preset("mountaincar", "gated", seed=1, lr_fm=1e-4),
        preset("mountaincar", "baseline", seed=0, negative_estimate="clamp"),
    ]  # a baseline never reads it
    assert format_preset_differences(old) == (
        "settings differing from the preset (3 runs in all): lr_fm 0.0001 in 2 (the preset: 0.0002); "
        "negative_estimate 'clamp' in 1 (the preset: 'signed'); "
        "eq. 5 on negative estimates: 'clamp' in 1, 'signed' in 1 of the 2 runs that read it"
    )
    assert format_preset_differences([preset("halfcheetah", "baseline", actor_hidden=(8, 8))]) == (
        "settings differing from the preset (1 run in all): actor_hidden (8, 8) in 1 (the preset: (128, 64))"
    )


def test_the_april_2020_era_is_the_script_of_commit_8184426():
    """DDPG_MountainCar.py at 8184426: actor and critic Linear(2, 400), Linear(400 [+ 1], 300), Linear(300, ·)
    with output weights U(±0.3) and U(±3e-3); forward model and meta-critic 50-30; 500 baseline episodes,
    2,000 forward-model and 1,000 gated ones, the gated agent on exp(|e - ẽ|) - 1."""
    from minimm.core.networks import actor_spec, critic_spec, forward_model_spec, meta_critic_spec
    from minimm.presets import ERA_TRIALS, era_settings

    episodes = {"baseline": 500, "forward_model": 2000, "gated": 1000}
    for agent, n in episodes.items():
        c = preset("mountaincar", agent, era="2020-04-10", seed=2)
        assert actor_spec(2, 1, c.actor_hidden).layer_shapes() == [(2, 400), (400, 300), (300, 1)]
        assert critic_spec(2, 1, c.critic_hidden).layer_shapes() == [(2, 400), (401, 300), (300, 1)]
        assert actor_spec(2, 1, c.actor_hidden).out_init == 0.3 and critic_spec(2, 1, c.critic_hidden).out_init == 3e-3
        assert forward_model_spec(2, 1, c.fm_hidden).layer_shapes() == [(3, 50), (50, 30), (30, 2)]
        assert meta_critic_spec(2, 1, c.mc_hidden).layer_shapes() == [(3, 50), (50, 30), (30, 1)]
        assert (c.episodes, c.seed, c.lr_actor, c.lr_critic, c.lr_fm, c.lr_mc) == (n, 2, 1e-4, 2e-4, 2e-4, 2e-4)
        assert (c.noise, c.noise_mu, c.noise_sigma, c.buffer_size, c.batch_size) == ("ou", 0.4, 0.2, 10_000, 64)
        assert c.surprise == "exp"  # read by the gated agent only, carried by all so they share populations
    from minimm.agent.settings import check_population
    from minimm.grid.plan import split

    era_grid = [preset("mountaincar", a, era="2020-04-10", seed=s) for a in episodes for s in range(4)]
    for group in split(era_grid, 2):  # a grid of the era's agents deals into populations that can be built
        check_population(group)
    assert ERA_TRIALS["2020-04-10"]["mountaincar"] == {"baseline": 7, "forward_model": 3, "gated": 9}
    assert preset("mountaincar", "gated", era="2020-04-10", episodes=30).episodes == 30  # overrides come last
    with pytest.raises(ValueError, match="has no meta_critic agent for mountaincar"):
        era_settings("2020-04-10", "mountaincar", "meta_critic")
    with pytest.raises(ValueError, match="unknown era '2019'"):
        preset("mountaincar", "gated", era="2019")


def test_hypothesis_settings_default_to_the_preset_and_have_flags():
    c = preset("mountaincar", "baseline")
    assert (c.replay_sampling, c.surprise) == ("replacement", "ratio")
    old = c.to_dict()
    del old["replay_sampling"], old["surprise"]  # a run file written before the fields existed
    assert Config.from_dict(old) == c
    args = build_parser().parse_args(
        ["replicate", "mountaincar", "--replay-sampling", "distinct", "--era", "2020-04-10"]
    )
    assert config_overrides(args) == {"replay_sampling": "distinct"} and args.era == "2020-04-10"
    for bad, message in (
        (dict(replay_sampling="random"), "replay_sampling must be one of"),
        (dict(surprise="log"), "surprise must be one of"),
    ):
        with pytest.raises(ValueError, match=message):
            preset("mountaincar", "gated", **bad)
    # The baseline and the forward-model agent never read the surprise's form.
    assert (
        identity_differences(
            preset("mountaincar", "forward_model", surprise="exp"), preset("mountaincar", "forward_model")
        )
        == {}
    )
    assert identity_differences(preset("mountaincar", "gated", surprise="exp"), preset("mountaincar", "gated")) == {
        "surprise": ("exp", "ratio")
    }


def test_compile_is_part_of_a_runs_identity():
    """The compiled and the eager update differ in float32's last bits: resuming with the other is refused."""
    assert identity_differences(preset("mountaincar", "gated", compile=False), preset("mountaincar", "gated")) == {
        "compile": (False, True)
    }
    assert (
        identity_differences(
            preset("mountaincar", "gated", episodes=5, checkpoint_every=3), preset("mountaincar", "gated")
        )
        == {}
    )
