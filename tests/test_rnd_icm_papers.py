"""RND and ICM as their papers' released code computes them, the kinds' defaults: each formula against a numpy
transcription of that code, each update against torch.autograd and torch.optim.Adam; and the committed
landscape grid, made with the kinds' earlier settings, still read as what it computed.

The transcriptions are of the code itself, fetched from GitHub:

* openai/random-network-distillation: ``RunningMeanStd`` (``mpi_util.py``, its non-MPI ``update``),
  ``RewardForwardFilter`` (``ppo_agent.py``), the whitening ``tf.clip_by_value((x - ph_mean) / ph_std, -5.0,
  5.0)`` with ``ph_std = ob_rms.var ** 0.5`` and the reward ``reduce_mean(square(X_r - X_r_hat), -1)``
  divided by ``np.sqrt(rff_rms_int.var)`` (``policies/cnn_policy_param_matched.py``, ``ppo_agent.py``);
* pathak22/noreward-rl: ``StateActionPredictor.pred_bonus`` (``src/model.py``: ``0.5 * reduce_mean(square(f -
  phi2)) * lenFeatures``, times ``PREDICTION_BETA`` = 0.01) and the loss ``(1 - FORWARD_LOSS_WT) * invloss +
  FORWARD_LOSS_WT * forwardloss`` (``src/a3c.py``, ``src/constants.py``).

Where the library adapts their schedule (one transition per step instead of one rollout per update, the
statistics from the agent's first step instead of a random agent's), the transcription follows the
library's order, stated in :mod:`minimm.core.rnd`.
"""

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from minimm import kernels
from minimm.agent.population import PopulationAgent
from minimm.config import ABSENT_MEANS, Config, differences, identity_differences
from minimm.core.icm import ICM_FEATURES, ICM_NETS, executed_action
from minimm.core.networks import StateSpec, init_mlp, layers, mlp_forward
from minimm.core.rnd import RND_CLIP, RND_PRIOR_COUNT, RND_RETURN_GAMMA, initial_stats, split_stats
from minimm.core.rng import agent_generators
from minimm.presets import (
    CODE_RATES,
    ICM_LR_SCALE,
    LANDSCAPE_GRID_SETTINGS,
    format_preset_differences,
    landscape_grid_settings,
    preset,
)
from minimm.run.records import RunRecords, load_experiment, load_run
from minimm.run.trainer import Trainer

LANDSCAPE = Path(__file__).parent.parent / "book" / "results" / "landscape"
DATA = Path(__file__).parent / "data" / "landscape_grid_records.json"


# ---------------------------------------------------------------- the released code, transcribed
class RunningMeanStd:
    """openai/random-network-distillation, mpi_util.py (the non-MPI update)."""

    def __init__(self, epsilon=1e-4, shape=()):
        self.mean = np.zeros(shape, "float64")
        self.var = np.ones(shape, "float64")
        self.count = epsilon

    def update(self, x):
        batch_mean, batch_std, batch_count = np.mean(x, axis=0), np.std(x, axis=0), x.shape[0]
        batch_var = np.square(batch_std)
        self.update_from_moments(batch_mean, batch_var, batch_count)

    def update_from_moments(self, batch_mean, batch_var, batch_count):
        delta = batch_mean - self.mean
        tot_count = self.count + batch_count

        new_mean = self.mean + delta * batch_count / tot_count
        m_a = self.var * (self.count)
        m_b = batch_var * (batch_count)
        M2 = m_a + m_b + np.square(delta) * self.count * batch_count / (self.count + batch_count)  # noqa: N806
        new_var = M2 / (self.count + batch_count)

        new_count = batch_count + self.count

        self.mean = new_mean
        self.var = new_var
        self.count = new_count


class RewardForwardFilter:
    """openai/random-network-distillation, ppo_agent.py."""

    def __init__(self, gamma):
        self.rewems = None
        self.gamma = gamma

    def update(self, rews):
        if self.rewems is None:
            self.rewems = rews
        else:
            self.rewems = self.rewems * self.gamma + rews
        return self.rewems


def whitened(x, ob_rms):
    """cnn_policy_param_matched.py: ``tf.clip_by_value((xr - ph_mean) / ph_std, -5.0, 5.0)``, fed
    ``ph_std = ob_rms.var ** 0.5``."""
    return np.clip((x - ob_rms.mean) / ob_rms.var**0.5, -5.0, 5.0)


def pred_bonus(forward_features, phi2, len_features, prediction_beta=0.01):
    """pathak22/noreward-rl, model.py, for one transition: ``0.5 * reduce_mean(square(f - phi2)) * 288`` (the
    features' length, factored out), times ``PREDICTION_BETA``."""
    forwardloss = 0.5 * np.mean(np.square(forward_features - phi2)) * len_features
    return forwardloss * prediction_beta


def np_mlp(params, spec, x):
    """The two-hidden-layer perceptron in numpy, from the flat parameters of one agent."""
    p = {k: v[0].numpy() for k, v in layers(params[None], spec).items()}
    h = np.maximum(x @ p["w0"] + p["b0"], 0)
    h = np.maximum(h @ p["w1"] + p["b1"], 0)
    out = h @ p["w2"] + p["b2"]
    return np.tanh(out) if spec.output == "tanh" else out


def _transitions(n, seed=0, action_range=1.0):
    g = np.random.default_rng(seed)
    obs = np.column_stack([g.uniform(-1.2, 0.6, n), g.uniform(-0.07, 0.07, n)])
    return obs, g.uniform(-action_range, action_range, (n, 1)), obs + g.normal(0, 0.01, obs.shape)


# ---------------------------------------------------------------- RND
def test_the_defaults_are_the_papers_and_the_statistics_start_as_theirs():
    rnd, icm = preset("mountaincar", "rnd"), preset("mountaincar", "icm")
    assert (rnd.rnd_obs_norm, rnd.rnd_reward_norm) == ("running", "return_std")
    assert (icm.icm_eta, icm.icm_beta, icm.icm_actions) == (0.01, 0.2, "executed")
    assert (Config().icm_eta, Config().rnd_obs_norm, Config().icm_actions) == (0.01, "running", "executed")
    assert RND_CLIP == 5.0 and RND_PRIOR_COUNT == 1e-4 and RND_RETURN_GAMMA == 0.99
    ob_rms, rff_rms = RunningMeanStd(shape=(2,)), RunningMeanStd()
    theirs = [*ob_rms.mean, *ob_rms.var, ob_rms.count, rff_rms.mean, rff_rms.var, rff_rms.count, 0.0]
    assert initial_stats(2) == tuple(theirs)
    # a module state draws nothing: the init stream goes on as without it
    g, h = agent_generators(0)["init"], agent_generators(0)["init"]
    start = init_mlp(StateSpec(initial=initial_stats(2)), [g], torch.float32)
    assert start.dtype == torch.float64 and start.tolist() == [list(theirs)]
    assert g.random() == h.random()


def _rnd_by_hand(agent, obs, action, next_obs, seed):
    """The rewards RND pays and its statistics and predictor after these transitions, by the transcription
    above, torch.autograd and torch.optim.Adam, in the library's order: each transition's reward from the
    statistics before it; then (where the module steps) its next state into the state statistics, its raw
    error into the discounted return and the return's statistics; then the predictor's step on its states
    whitened by the updated statistics (online: the current one; replay: rows of the replay stream)."""
    specs, c = agent.specs, agent.config
    predictor = agent.nets["rnd_predictor"].clone().requires_grad_()
    target = agent.nets["rnd_target"]
    adam = torch.optim.Adam([predictor], lr=c.lr_fm)
    stream = agent_generators(seed)["fm_replay"]
    ob_rms, rff, rff_rms = RunningMeanStd(shape=(2,)), RewardForwardFilter(RND_RETURN_GAMMA), RunningMeanStd()

    def error(x):  # int_rew = reduce_mean(square(X_r - X_r_hat), -1)
        x = torch.as_tensor(x)[None]
        with torch.no_grad():
            f, f_hat = mlp_forward(target, specs["rnd_target"], x), mlp_forward(predictor, specs["rnd_predictor"], x)
        return ((f - f_hat) ** 2).mean(dim=-1)[0].numpy()

    rewards = []
    for t in range(len(obs)):
        e = error(whitened(next_obs[t : t + 1], ob_rms))[0]
        rewards.append(e / np.sqrt(rff_rms.var))
        if c.motivation_training == "online":
            rows = None
        elif t + 1 > c.motivation_batch_size:
            rows = (stream.random(c.motivation_batch_size) * (t + 1)).astype(np.int64)
        else:
            continue
        ob_rms.update(next_obs[t : t + 1])
        rff_rms.update(np.array([rff.update(e)]))
        states = next_obs[t : t + 1] if rows is None else next_obs[: t + 1][rows]
        x = torch.as_tensor(whitened(states, ob_rms))[None]
        f = mlp_forward(target, specs["rnd_target"], x)
        loss = ((mlp_forward(predictor, specs["rnd_predictor"], x) - f) ** 2).mean()
        adam.zero_grad()
        loss.backward()
        adam.step()
    stats = [*ob_rms.mean, *ob_rms.var, ob_rms.count, rff_rms.mean, rff_rms.var, rff_rms.count, rff.rewems or 0.0]
    return np.array(rewards), np.array(stats), predictor.detach()


@pytest.mark.parametrize("training", ["online", "replay"])
def test_rnd_transcribes_burda_et_al_and_learns_as_autograd_and_adam(training):
    seed = 4
    config = preset(
        "mountaincar",
        "rnd",
        seed=seed,
        dtype="float64",
        compile=False,
        motivation_training=training,
        motivation_batch_size=4,
        motivation_buffer_size=40,
    )
    agent = PopulationAgent([config], 2, 1)
    assert set(agent.nets) >= {"rnd_target", "rnd_predictor", "rnd_stats"} and "rnd_stats" not in agent.opt
    target = agent.nets["rnd_target"].clone()
    obs, action, next_obs = _transitions(30)  # fewer than a DDPG minibatch: only the modules learn
    rewards, stats, predictor = _rnd_by_hand(agent, obs, action, next_obs, seed)
    for t in range(len(obs)):
        out = agent.observe([0], obs[t : t + 1], action[t : t + 1], np.zeros(1), next_obs[t : t + 1], np.zeros(1))
        np.testing.assert_allclose(out["intrinsic"], rewards[t : t + 1], rtol=1e-10, err_msg=f"step {t}")
    assert agent.updates[0] == 0
    np.testing.assert_allclose(agent.nets["rnd_stats"][0].numpy(), stats, rtol=1e-12, atol=1e-15)
    torch.testing.assert_close(agent.nets["rnd_predictor"], predictor, rtol=0, atol=1e-12)
    assert torch.equal(agent.nets["rnd_target"], target)
    # any transition's reward, from the agent's statistics and networks, by the transcription
    pieces = {k: v[0].numpy() for k, v in split_stats(agent.nets["rnd_stats"], 2).items()}
    ob_rms, rff_rms = RunningMeanStd(shape=(2,)), RunningMeanStd()
    ob_rms.mean, ob_rms.var, rff_rms.var = pieces["obs_mean"], pieces["obs_var"], pieces["ret_var"][0]
    g = np.random.default_rng(2)
    s, a = g.normal(size=(5, 2)), g.uniform(-1, 1, (5, 1))
    s2 = np.vstack([g.normal(size=(4, 2)) * [0.5, 0.05], [[3.0, 0.5]]])  # the last far beyond the states seen
    x = whitened(s2, ob_rms)
    assert np.abs(x[-1]).tolist() == [5.0, 5.0] and np.abs(x[:-1]).max() < 5
    f = np_mlp(agent.nets["rnd_target"][0], agent.specs["rnd_target"], x)
    f_hat = np_mlp(agent.nets["rnd_predictor"][0], agent.specs["rnd_predictor"], x)
    expected = ((f - f_hat) ** 2).mean(axis=-1) / np.sqrt(rff_rms.var)
    np.testing.assert_allclose(agent.evaluate(0, s, a, s2)["intrinsic"], expected, rtol=1e-10)


def test_whitening_makes_both_of_mountain_cars_components_count():
    """Without it the random target varies along the velocity far less than along the position; whitened, the
    two components of the states seen span the same range."""
    obs, action, next_obs = _transitions(200, seed=1)
    runs = {}
    for norm in ("none", "running"):
        agent = PopulationAgent(
            [preset("mountaincar", "rnd", seed=0, dtype="float64", compile=False, rnd_obs_norm=norm)], 2, 1
        )
        for t in range(len(obs)):
            agent.observe([0], obs[t : t + 1], action[t : t + 1], np.zeros(1), next_obs[t : t + 1], np.zeros(1))
        runs[norm] = agent
    pieces = split_stats(runs["running"].nets["rnd_stats"], 2)
    np.testing.assert_allclose(pieces["obs_mean"][0].numpy(), next_obs.mean(axis=0), rtol=1e-3, atol=1e-6)
    np.testing.assert_allclose(pieces["obs_var"][0].numpy(), next_obs.var(axis=0), rtol=1e-3)
    assert torch.equal(split_stats(runs["none"].nets["rnd_stats"], 2)["obs_var"], torch.ones(1, 2, dtype=torch.float64))
    # the spread of f over the states seen, along each component: moving one component across its range
    agent = runs["running"]
    spec, net = agent.specs["rnd_target"], agent.nets["rnd_target"][0]
    lo, hi = next_obs.min(axis=0), next_obs.max(axis=0)
    centre = next_obs.mean(axis=0)
    spread = {}
    for name, x_of in (("raw", lambda s: s), ("whitened", lambda s: whitened(s, _rms_of(pieces)))):
        along = []
        for k in range(2):
            line = np.repeat(centre[None], 50, axis=0)
            line[:, k] = np.linspace(lo[k], hi[k], 50)
            along.append(np.abs(np.diff(np_mlp(net, spec, x_of(line)), axis=0)).sum())
        spread[name] = along[1] / along[0]
    assert spread["raw"] < 0.1 < 0.3 < spread["whitened"] < 3


def _rms_of(pieces):
    rms = RunningMeanStd(shape=(2,))
    rms.mean, rms.var = pieces["obs_mean"][0].numpy(), pieces["obs_var"][0].numpy()
    return rms


def test_rnd_halves_are_each_an_ablation_and_squash_single_reads_only_the_squash():
    obs, action, next_obs = _transitions(20, seed=3)
    paid = {}
    for obs_norm in ("running", "none"):
        for reward_norm in ("return_std", "squash"):
            for squash in (True, False):
                config = preset(
                    "mountaincar",
                    "rnd",
                    seed=1,
                    dtype="float64",
                    compile=False,
                    rnd_obs_norm=obs_norm,
                    rnd_reward_norm=reward_norm,
                    squash_single=squash,
                )
                agent = PopulationAgent([config], 2, 1)
                paid[obs_norm, reward_norm, squash] = [
                    agent.observe(
                        [0], obs[t : t + 1], action[t : t + 1], np.zeros(1), next_obs[t : t + 1], np.zeros(1)
                    )["intrinsic"][0]
                    for t in range(len(obs))
                ]
                if (obs_norm, reward_norm) == ("none", "squash"):
                    assert "rnd_stats" not in agent.nets  # the networks of the committed grid, no more
    for obs_norm in ("running", "none"):
        assert paid[obs_norm, "return_std", True] == paid[obs_norm, "return_std", False]
        assert paid[obs_norm, "squash", True] != paid[obs_norm, "squash", False]
        np.testing.assert_allclose(np.tanh(paid[obs_norm, "squash", False]), paid[obs_norm, "squash", True], rtol=1e-12)
    assert len({tuple(v) for v in paid.values()}) == 6


def test_bad_rnd_and_icm_settings_give_clear_errors():
    with pytest.raises(ValueError, match=r"rnd_obs_norm must be one of \('running', 'none'\), got 'whiten'"):
        preset("mountaincar", "rnd", rnd_obs_norm="whiten")
    with pytest.raises(ValueError, match="rnd_reward_norm must be one of"):
        preset("mountaincar", "rnd", rnd_reward_norm="tanh")
    with pytest.raises(ValueError, match="icm_actions must be one of"):
        preset("mountaincar", "icm", icm_actions="clipped")
    with pytest.raises(ValueError, match="the landscape grid has rnd and icm agents, not 'gated'"):
        landscape_grid_settings("mountaincar", "gated")


# ---------------------------------------------------------------- ICM
def _icm_by_hand(agent, obs, action, next_obs, seed, executed):
    """ICM's networks after these transitions, by torch.autograd and torch.optim.Adam on (1 − β)L_I + βL_F,
    both models reading the executed action (clipped to [−1, 1]) or the stored one."""
    specs, c = agent.specs, agent.config
    p = {n: agent.nets[n].clone().requires_grad_() for n in ICM_NETS}
    adam = {n: torch.optim.Adam([p[n]], lr=c.lr_fm) for n in ICM_NETS}
    stream = agent_generators(seed)["fm_replay"]
    data = [torch.as_tensor(x)[None] for x in (obs, np.clip(action, -1, 1) if executed else action, next_obs)]
    for t in range(len(obs)):
        if c.motivation_training == "online":
            s, a, s2 = (x[:, t : t + 1] for x in data)
        elif t + 1 > c.motivation_batch_size:
            rows = (stream.random(c.motivation_batch_size) * (t + 1)).astype(np.int64)
            s, a, s2 = (x[:, rows] for x in data)
        else:
            continue
        phi, phi2 = (mlp_forward(p["icm_encoder"], specs["icm_encoder"], x) for x in (s, s2))
        a_hat = mlp_forward(p["icm_inverse"], specs["icm_inverse"], torch.cat([phi, phi2], dim=-1))
        phi2_hat = mlp_forward(p["icm_forward"], specs["icm_forward"], torch.cat([phi, a], dim=-1))
        loss = (
            (1 - c.icm_beta) * ((a_hat - a) ** 2).mean(dim=-1) + c.icm_beta * 0.5 * ((phi2_hat - phi2) ** 2).sum(dim=-1)
        ).mean()
        for o in adam.values():
            o.zero_grad()
        loss.backward()
        for o in adam.values():
            o.step()
    return {n: v.detach() for n, v in p.items()}


@pytest.mark.parametrize("training", ["online", "replay"])
@pytest.mark.parametrize("actions", ["executed", "stored"])
def test_icm_learns_as_autograd_and_adam_on_the_action_it_reads(training, actions):
    seed = 6
    config = preset(
        "mountaincar",
        "icm",
        seed=seed,
        dtype="float64",
        compile=False,
        motivation_training=training,
        motivation_batch_size=4,
        motivation_buffer_size=40,
        icm_actions=actions,
    )
    assert config.lr_fm == ICM_LR_SCALE * config.lr_actor == 1e-3
    agent = PopulationAgent([config], 2, 1)
    obs, action, next_obs = _transitions(30, seed=5, action_range=1.6)  # actor + noise: beyond ±1 at times
    assert (np.abs(action) > 1).mean() > 0.2
    expected = _icm_by_hand(agent, obs, action, next_obs, seed, executed=actions == "executed")
    for t in range(len(obs)):
        agent.observe([0], obs[t : t + 1], action[t : t + 1], np.zeros(1), next_obs[t : t + 1], np.zeros(1))
    for name, value in expected.items():
        torch.testing.assert_close(agent.nets[name], value, rtol=0, atol=1e-12, msg=name)


def test_icm_reward_transcribes_pathak_et_al_on_the_executed_action():
    config = preset("mountaincar", "icm", seed=5, dtype="float64", compile=False)
    agent = PopulationAgent([config], 2, 1)
    specs, nets = agent.specs, {n: agent.nets[n][0] for n in ICM_NETS}
    g = np.random.default_rng(1)
    s, a, s2 = g.normal(size=(6, 2)), g.uniform(-1.6, 1.6, (6, 1)), g.normal(size=(6, 2))
    phi, phi2 = (np_mlp(nets["icm_encoder"], specs["icm_encoder"], x) for x in (s, s2))
    executed = np.clip(a, -1, 1)
    forward = np_mlp(nets["icm_forward"], specs["icm_forward"], np.concatenate([phi, executed], axis=1))
    bonus = np.array([pred_bonus(forward[i], phi2[i], ICM_FEATURES) for i in range(len(s))])
    np.testing.assert_allclose(agent.evaluate(0, s, a, s2)["intrinsic"], np.tanh(bonus), rtol=1e-12)
    raw = PopulationAgent([config.replace(squash_single=False)], 2, 1)
    np.testing.assert_allclose(raw.evaluate(0, s, a, s2)["intrinsic"], bonus, rtol=1e-12)
    assert executed_action(torch.tensor([[[1.4], [-0.3], [-2.0]]])).flatten().tolist() == pytest.approx(
        [1.0, -0.3, -1.0]
    )


def test_icm_learns_at_ten_times_the_actors_rate_in_every_preset():
    for env, rates in CODE_RATES.items():
        c = preset(env, "icm")
        assert c.lr_fm == pytest.approx(10 * c.lr_actor) and rates["icm"][0] == c.lr_fm
        assert preset(env, "rnd").lr_fm == rates["forward_model"][0]
        assert preset(env, "icm", **landscape_grid_settings(env, "icm")).lr_fm == rates["forward_model"][0]


# ---------------------------------------------------------------- the committed grid, read as what it computed
def test_a_stored_configuration_without_the_new_fields_reads_as_the_grids_settings(tmp_path):
    assert ABSENT_MEANS == {
        "negative_estimate": "clamp",
        "icm_actions": "stored",
        "rnd_obs_norm": "none",
        "rnd_reward_norm": "squash",
    }
    new_fields = {"rnd_obs_norm", "rnd_reward_norm", "icm_actions"}  # icm_eta is older than the grid
    assert new_fields < set(LANDSCAPE_GRID_SETTINGS)
    for kind in ("rnd", "icm"):
        config = preset("mountaincar", kind, seed=3)
        data = json.loads(RunRecords(config).to_json())
        for name in new_fields:
            del data["config"][name]
        (tmp_path / f"mountaincar-{kind}-seed3.json").write_text(json.dumps(data))
        old = load_run(tmp_path / f"mountaincar-{kind}-seed3.json").config
        for name in new_fields:
            assert getattr(old, name) == LANDSCAPE_GRID_SETTINGS[name] != getattr(config, name), name
        assert differences(old, config) == {
            name: (LANDSCAPE_GRID_SETTINGS[name], getattr(config, name)) for name in new_fields
        }


def test_the_committed_landscape_runs_read_as_the_grids_settings():
    raw = json.loads((LANDSCAPE / "mountaincar-rnd-seed0.json").read_text())["config"]
    assert not {"rnd_obs_norm", "rnd_reward_norm", "icm_actions"} & set(raw)  # written before the fields
    runs = load_experiment(LANDSCAPE)
    assert sorted({(r.config.agent, r.config.seed) for r in runs}) == [
        (k, s) for k in ("icm", "rnd") for s in range(30)
    ]
    for r in runs:  # each run is the preset at the grid's settings in every field that changes what it computes
        c = r.config
        grid = preset(c.env, c.agent, seed=c.seed, episodes=c.episodes, **landscape_grid_settings(c.env, c.agent))
        assert differences(c, grid) == {}
    rnd = [r.config for r in runs if r.config.agent == "rnd"]
    icm = [r.config for r in runs if r.config.agent == "icm"]
    assert identity_differences(rnd[0], preset("mountaincar", "rnd", seed=0)) == {
        "rnd_obs_norm": ("none", "running"),
        "rnd_reward_norm": ("squash", "return_std"),
    }
    assert identity_differences(icm[0], preset("mountaincar", "icm", seed=0)) == {
        "lr_fm": (2e-4, 1e-3),
        "icm_eta": (1.0, 0.01),
        "icm_actions": ("stored", "executed"),
    }
    line = format_preset_differences(rnd + icm)
    for part in (
        "rnd_obs_norm 'none' in 30 (the preset: 'running')",
        "rnd_reward_norm 'squash' in 30",
        "icm_eta 1.0 in 30 (the preset: 0.01)",
        "icm_actions 'stored' in 30",
        "lr_fm 0.0002 in 30",
    ):
        assert part in line, line


def run_grid_kinds(settings_of) -> list[dict]:
    """A short population of the two kinds at the grid's settings (``settings_of(env, kind)``, the overrides),
    eager, float32, two episodes of 150 steps: each run's records (but wall time) and final state's digest."""
    from test_records_unchanged import digest

    configs = [
        preset(
            "mountaincar",
            kind,
            seed=k,
            episodes=2,
            max_episode_steps=150,
            compile=False,
            **settings_of("mountaincar", kind),
        )
        for k, kind in enumerate(("rnd", "icm"))
    ]
    trainer = Trainer(configs)
    out = []
    for i, run in enumerate(trainer.run()):
        records = {k: [float(x) for x in v] for k, v in run.records.items() if k != "wall_time"}
        out.append({"agent": run.config.agent, "records": records, "state": digest(trainer.agent.get_agent_state(i))})
    trainer.close()
    return out


def _this_machine() -> dict:
    import os

    return {
        "capability": torch.backends.cpu.get_cpu_capability(),
        "mkl_branch": kernels.mkl_branch(),
        "vendor": kernels.cpu_vendor(),
        "kernels": os.environ.get(kernels.SETTING_VARIABLE),
    }


_BITS_MACHINE = json.loads(DATA.read_text())["machine"]


@pytest.mark.skipif(
    _this_machine() != _BITS_MACHINE,
    reason=f"{DATA.name} holds the bits of a machine of "
    f"{_BITS_MACHINE}, which this process is not ({_this_machine()}): float32 sums round otherwise",
)
def test_the_grids_settings_compute_the_bits_the_grids_library_computed():
    """``tests/data/landscape_grid_records.json`` holds what the library that trained the committed landscape
    grid (commit 046885d) computed for this short population at its presets, where they were the grid's
    settings (the body of :func:`run_grid_kinds` with no overrides, on the machine the file names): the grid's
    settings on today's library compute the same bits, networks and Adam moments included. Run where the
    file's machine is (its ATen capability, MKL branch, CPU vendor and kernels), else skipped."""
    committed = json.loads(DATA.read_text())
    assert run_grid_kinds(landscape_grid_settings) == committed["runs"]
