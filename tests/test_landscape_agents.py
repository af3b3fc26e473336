"""The landscape's two kinds, RND and ICM: their formulas against numpy transcriptions of the published ones,
their learning against torch.autograd and torch.optim.Adam, a target that never moves, compiled equal to eager,
seeds, a population mixing them with the paper's kinds, and their settings."""

import numpy as np
import pytest
import torch

from minimm.agent.population import PopulationAgent
from minimm.cli import parse_agents
from minimm.core.icm import ICM_FEATURES, ICM_NETS, forward_loss, icm_losses, inverse_loss
from minimm.core.motivations import KIND_CODES
from minimm.core.networks import layers, mlp_forward
from minimm.core.rnd import RND_FEATURES, rnd_error
from minimm.core.rng import agent_generators
from minimm.kinds import agent_kinds
from minimm.presets import CODE_RATES, landscape_grid_settings, preset
from minimm.run.trainer import Trainer


# ---------------------------------------------------------------- numpy transcriptions of the published formulas
def np_mlp(params, spec, x):
    """The two-hidden-layer perceptron in numpy, from the flat parameters of one agent."""
    p = {k: v[0].numpy() for k, v in layers(params[None], spec).items()}
    h = np.maximum(x @ p["w0"] + p["b0"], 0)
    h = np.maximum(h @ p["w1"] + p["b1"], 0)
    out = h @ p["w2"] + p["b2"]
    return np.tanh(out) if spec.output == "tanh" else out


def test_rnd_error_is_the_mean_squared_distance_to_the_target():
    predicted = torch.tensor([[[1.0, 2.0], [0.0, 0.0]]], dtype=torch.float64)
    target = torch.tensor([[[0.0, 0.0], [0.0, 1.0]]], dtype=torch.float64)
    # ‖f̂ − f‖² / k by hand: (1 + 4) / 2 and (0 + 1) / 2
    assert rnd_error(predicted, target).tolist() == [[2.5, 0.5]]


#: RND as the committed landscape grid computes it: the raw state in, the reward squashed (its paper's version,
#: the default, is tests/test_rnd_icm_papers.py's).
GRID_RND = landscape_grid_settings("mountaincar", "rnd")


def test_rnd_reward_transcribes_burda_et_al():
    agent = PopulationAgent([preset("mountaincar", "rnd", seed=3, dtype="float64", compile=False, **GRID_RND)], 2, 1)
    assert agent.specs["rnd_target"].out_dim == agent.specs["rnd_predictor"].out_dim == RND_FEATURES
    g = np.random.default_rng(0)
    s, a, s2 = g.normal(size=(5, 2)), g.uniform(-1, 1, (5, 1)), g.normal(size=(5, 2))
    out = agent.evaluate(0, s, a, s2)
    f = np_mlp(agent.nets["rnd_target"][0], agent.specs["rnd_target"], s2)
    f_hat = np_mlp(agent.nets["rnd_predictor"][0], agent.specs["rnd_predictor"], s2)
    e = ((f_hat - f) ** 2).mean(axis=-1)
    np.testing.assert_allclose(out["error"], e, rtol=1e-12)
    np.testing.assert_allclose(out["intrinsic"], np.tanh(e), rtol=1e-12)
    np.testing.assert_array_equal(out["estimate"], np.zeros(5))
    raw = PopulationAgent(
        [preset("mountaincar", "rnd", seed=3, dtype="float64", compile=False, squash_single=False, **GRID_RND)], 2, 1
    )
    np.testing.assert_allclose(raw.evaluate(0, s, a, s2)["intrinsic"], e, rtol=1e-12)


def test_icm_losses_and_reward_transcribe_pathak_et_al():
    """L_I = mean (â − a)², L_F = ½‖φ̂(s') − φ(s')‖², loss (1 − β)L_I + βL_F, reward η/2‖φ̂(s') − φ(s')‖²."""
    eta, beta = 0.7, 0.2
    config = preset("mountaincar", "icm", seed=5, dtype="float64", compile=False, icm_eta=eta, icm_beta=beta)
    agent = PopulationAgent([config], 2, 1)
    specs, nets = agent.specs, {n: agent.nets[n][0] for n in ICM_NETS}
    g = np.random.default_rng(1)
    s, a, s2 = g.normal(size=(6, 2)), g.uniform(-1, 1, (6, 1)), g.normal(size=(6, 2))
    phi, phi2 = (
        np_mlp(nets["icm_encoder"], specs["icm_encoder"], s),
        np_mlp(nets["icm_encoder"], specs["icm_encoder"], s2),
    )
    assert phi.shape == (6, ICM_FEATURES)
    a_hat = np_mlp(nets["icm_inverse"], specs["icm_inverse"], np.concatenate([phi, phi2], axis=1))
    phi2_hat = np_mlp(nets["icm_forward"], specs["icm_forward"], np.concatenate([phi, a], axis=1))
    l_i = ((a_hat - a) ** 2).mean(axis=1)
    l_f = 0.5 * ((phi2_hat - phi2) ** 2).sum(axis=1)
    t = [torch.as_tensor(x)[None] for x in (s, a, s2)]
    inverse, forward = icm_losses({n: agent.nets[n] for n in ICM_NETS}, specs, *t)
    np.testing.assert_allclose(inverse[0].numpy(), l_i, rtol=1e-12)
    np.testing.assert_allclose(forward[0].numpy(), l_f, rtol=1e-12)
    out = agent.evaluate(0, s, a, s2)
    np.testing.assert_allclose(out["error"], l_f, rtol=1e-12)
    np.testing.assert_allclose(out["intrinsic"], np.tanh(eta / 2 * ((phi2_hat - phi2) ** 2).sum(axis=1)), rtol=1e-12)
    # the two losses on hand-made tensors
    assert forward_loss(torch.tensor([[[1.0, 2.0]]]), torch.tensor([[[0.0, 0.0]]])).tolist() == [[2.5]]
    assert inverse_loss(torch.tensor([[[0.5, -1.0]]]), torch.tensor([[[0.0, 1.0]]])).tolist() == [[(0.25 + 4) / 2]]


# ---------------------------------------------------------------- learning, by hand
def _transitions(n, seed=0):
    g = np.random.default_rng(seed)
    obs = np.column_stack([g.uniform(-1.2, 0.6, n), g.uniform(-0.07, 0.07, n)])
    return obs, g.uniform(-1, 1, (n, 1)), obs + g.normal(0, 0.01, obs.shape)


def _by_hand(agent, kind, obs, action, next_obs, seed):
    """The kind's trained networks after these transitions, by torch.autograd and torch.optim.Adam: RND's
    predictor on the MSE to the target, ICM's three networks on (1 − β)L_I + βL_F; online on each transition,
    or (replay) on rows drawn from the forward model's replay stream."""
    specs, c = agent.specs, agent.config
    names = ["rnd_predictor"] if kind == "rnd" else list(ICM_NETS)
    p = {n: agent.nets[n].clone().requires_grad_() for n in names}
    target = agent.nets.get("rnd_target")
    adam = {n: torch.optim.Adam([p[n]], lr=c.lr_fm) for n in names}
    stream = agent_generators(seed)["fm_replay"]
    data = [torch.as_tensor(x)[None] for x in (obs, action, next_obs)]
    for t in range(len(obs)):
        if c.motivation_training == "online":
            s, a, s2 = (x[:, t : t + 1] for x in data)
        elif t + 1 > c.motivation_batch_size:
            rows = (stream.random(c.motivation_batch_size) * (t + 1)).astype(np.int64)
            s, a, s2 = (x[:, rows] for x in data)
        else:
            continue
        if kind == "rnd":
            f = mlp_forward(target, specs["rnd_target"], s2)
            loss = ((mlp_forward(p["rnd_predictor"], specs["rnd_predictor"], s2) - f) ** 2).mean()
        else:
            phi, phi2 = (mlp_forward(p["icm_encoder"], specs["icm_encoder"], x) for x in (s, s2))
            a_hat = mlp_forward(p["icm_inverse"], specs["icm_inverse"], torch.cat([phi, phi2], dim=-1))
            phi2_hat = mlp_forward(p["icm_forward"], specs["icm_forward"], torch.cat([phi, a], dim=-1))
            l_i = ((a_hat - a) ** 2).mean(dim=-1)
            l_f = 0.5 * ((phi2_hat - phi2) ** 2).sum(dim=-1)
            loss = ((1 - c.icm_beta) * l_i + c.icm_beta * l_f).mean()
        for o in adam.values():
            o.zero_grad()
        loss.backward()
        for o in adam.values():
            o.step()
    return {n: v.detach() for n, v in p.items()}


@pytest.mark.parametrize("kind", ["rnd", "icm"])
@pytest.mark.parametrize("training", ["online", "replay"])
def test_the_modules_learn_as_autograd_and_adam_on_the_published_loss(kind, training):
    seed = 4
    config = preset(
        "mountaincar",
        kind,
        seed=seed,
        dtype="float64",
        compile=False,
        motivation_training=training,
        motivation_batch_size=4,
        motivation_buffer_size=40,
        icm_beta=0.3,
        **(GRID_RND if kind == "rnd" else {}),
    )
    agent = PopulationAgent([config], 2, 1)
    start = {n: v.clone() for n, v in agent.nets.items()}
    obs, action, next_obs = _transitions(30)  # fewer than a DDPG minibatch: only the modules learn
    expected = _by_hand(agent, kind, obs, action, next_obs, seed)
    for t in range(len(obs)):
        before = agent.evaluate(0, obs[t : t + 1], action[t : t + 1], next_obs[t : t + 1])
        out = agent.observe([0], obs[t : t + 1], action[t : t + 1], np.zeros(1), next_obs[t : t + 1], np.zeros(1))
        # the current transition's reward is the modules' before their step
        np.testing.assert_allclose(out["intrinsic"], before["intrinsic"], rtol=1e-12)
    assert agent.updates[0] == 0
    for name, value in expected.items():
        torch.testing.assert_close(agent.nets[name], value, rtol=0, atol=1e-12)
        assert not torch.equal(agent.nets[name], start[name])
    if kind == "rnd":  # the target network never changes, and has no optimiser
        assert torch.equal(agent.nets["rnd_target"], start["rnd_target"]) and "rnd_target" not in agent.opt


def test_the_rnd_target_never_changes_and_the_predictor_learns_the_states_seen():
    configs = [
        preset("mountaincar", "rnd", seed=s, episodes=2, max_episode_steps=100, compile=False, **GRID_RND)
        for s in (0, 1)
    ]
    trainer = Trainer(configs)
    trainer.run()
    fresh = PopulationAgent(configs, 2, 1)
    assert torch.equal(trainer.agent.nets["rnd_target"], fresh.nets["rnd_target"])
    assert set(trainer.agent.opt) == {"actor", "critic", "rnd_predictor"}
    seen = trainer.agent.buffer.transitions(0)["next_obs"]
    errors = [p.evaluate(0, seen, np.zeros((len(seen), 1)), seen)["error"].mean() for p in (fresh, trainer.agent)]
    assert errors[1] < errors[0] / 2


# ---------------------------------------------------------------- runs: compiled, seeds, mixed populations
def test_the_landscape_kinds_record_the_same_compiled_and_eager(compiled_equals_eager):
    """One population of rnd, icm and a baseline (two sets of modules), float64: compiled equals eager."""
    eager = compiled_equals_eager(["rnd", "icm", "baseline"])
    assert all(r["intrinsic_return"][0] > 0 for r in eager[:2])


@pytest.mark.parametrize("kind", ["rnd", "icm"])
def test_a_seed_gives_the_same_run(kind):
    def run(seed):
        config = preset("mountaincar", kind, seed=seed, episodes=2, max_episode_steps=80, compile=False)
        records = Trainer([config]).run()[0].records
        return {k: v for k, v in records.items() if k != "wall_time"}  # the clock is not the run

    a, b, other = run(7), run(7), run(8)
    assert a == b
    assert a["intrinsic_return"] != other["intrinsic_return"]


def test_a_population_member_of_any_kind_follows_the_agent_trained_alone():
    """rnd and icm beside the paper's kinds (three sets of modules in one population): each agent equals
    itself trained alone (float64), in every network it reads."""
    kinds = ["baseline", "rnd", "forward_model", "icm", "gated"]
    configs = [preset("mountaincar", k, seed=20 + i, dtype="float64", compile=False) for i, k in enumerate(kinds)]
    together = Trainer(configs)
    together.run(max_agent_steps=len(kinds) * 300)
    reads = {
        "baseline": [],
        "rnd": ["rnd_target", "rnd_predictor", "rnd_stats"],
        "icm": list(ICM_NETS),
        "forward_model": ["fm", "mc"],
        "gated": ["fm", "mc"],
    }
    for i, config in enumerate(configs):
        alone = Trainer([config])
        alone.run(max_agent_steps=300)
        a, b = alone.agent.get_agent_state(0), together.agent.get_agent_state(i)
        for name in ["actor", "critic", "actor_target", "critic_target"] + reads[config.agent]:
            torch.testing.assert_close(
                b["nets"][name], a["nets"][name], rtol=1e-10, atol=1e-12, msg=f"{config.agent} {name}"
            )
        torch.testing.assert_close(b["buffer"]["data"], a["buffer"]["data"], rtol=1e-10, atol=1e-12)
        assert a["generators"] == b["generators"]


# ---------------------------------------------------------------- settings and names
def test_the_kinds_are_named_everywhere_and_learn_at_the_forward_models_rate():
    """RND at the forward model's rate; ICM at it with the grid's settings (its preset's: ten times the
    actor's, tests/test_rnd_icm_papers.py)."""
    assert agent_kinds()[4:6] == ("rnd", "icm") and list(KIND_CODES)[4:6] == ["rnd", "icm"]
    assert parse_agents("rnd,icm") == ["rnd", "icm"]
    for env, rates in CODE_RATES.items():
        for kind in ("rnd", "icm"):
            assert preset(env, kind, **landscape_grid_settings(env, kind)).lr_fm == rates["forward_model"][0]
    c = preset("mountaincar", "icm", **landscape_grid_settings("mountaincar", "icm"))
    assert (c.icm_eta, c.icm_beta) == (1.0, 0.2)


def test_bad_icm_settings_give_clear_errors():
    with pytest.raises(ValueError, match=r"icm_beta must be in \[0, 1\], got 1.5"):
        preset("mountaincar", "icm", icm_beta=1.5)
    with pytest.raises(ValueError, match="icm_eta must be > 0, got 0"):
        preset("mountaincar", "icm", icm_eta=0.0)
    with pytest.raises(ValueError, match="icm_eta must be finite"):
        preset("mountaincar", "icm", icm_eta=float("nan"))
