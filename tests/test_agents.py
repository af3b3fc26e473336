"""The population agent: intrinsic reward per kind, the modules' losses and update order, population
equivalence, a kind added by one class, bad input."""

import numpy as np
import pytest
import torch

from minimm.agent.population import PopulationAgent
from minimm.core.forward_model import forward_model_error, forward_model_loss
from minimm.core.meta_critic import estimate_error, meta_critic_loss
from minimm.core.motivations import (
    KIND_CODES,
    Motivation,
    MotivationSettings,
    Signals,
    intrinsic_reward,
    register,
    unregister,
)
from minimm.core.networks import MLPSpec, forward_model_spec, layerwise_grad, meta_critic_spec, mlp_forward
from minimm.core.rng import agent_generators, environment_seeds
from minimm.envs import make_population_env
from minimm.paper.formulas import gated_reward, prediction_error, surprise_reward
from minimm.presets import preset
from minimm.run.trainer import Trainer, training_step


def settings(**kw):
    base = dict(sigma=0.01, threshold="exceeds", surprise_floor=1e-6, squash_single=True, eps_fm=1.0, eps_mc=1.0)
    return MotivationSettings(**{**base, **kw})


def test_intrinsic_reward_per_kind():
    kinds = ["baseline", "forward_model", "meta_critic", "gated"]
    codes = torch.tensor([KIND_CODES[k] for k in kinds])
    e = torch.tensor([[0.3, 0.02]] * 4, dtype=torch.float64)
    e_hat = torch.tensor([[0.1, 0.02]] * 4, dtype=torch.float64)
    r = intrinsic_reward(codes, e, e_hat, settings())
    surprise = surprise_reward(e[0], e_hat[0])  # [0.3/0.1 + 0.1/0.3 - 2, 0 (gap below σ)]
    assert surprise[0].item() == pytest.approx(3 + 1 / 3 - 2)
    assert torch.all(r[0] == 0)
    assert torch.allclose(r[1], torch.tanh(e[0]))
    assert torch.allclose(r[2], torch.tanh(surprise))
    assert torch.allclose(r[3], gated_reward(e[0], surprise))
    raw = intrinsic_reward(codes, e, e_hat, settings(squash_single=False))
    assert torch.allclose(raw[1], e[0]) and torch.allclose(raw[2], surprise)


def mixed_configs(**kw):
    kinds = ["baseline", "forward_model", "meta_critic", "gated"]
    return [preset("mountaincar", k, seed=10 + i, dtype="float64", compile=False, **kw) for i, k in enumerate(kinds)]


def test_population_member_follows_the_agent_trained_alone():
    """Agent i of a mixed population equals agent i alone (float64) after a few hundred updates."""
    configs = mixed_configs()
    together = Trainer(configs)
    together.run(max_agent_steps=4 * 400)
    assert together.agent.updates.tolist() == [400 - 64] * 4
    for i, config in enumerate(configs):
        alone = Trainer([config])
        alone.run(max_agent_steps=400)
        a, b = alone.agent.get_agent_state(0), together.agent.get_agent_state(i)
        # A baseline alone trains no forward model or meta-critic (nothing uses them); in a mixed
        # population they are trained but never reach its reward.
        names = ["actor", "critic", "actor_target", "critic_target"] + (
            [] if config.agent == "baseline" else ["fm", "mc"]
        )
        for name in names:
            torch.testing.assert_close(b["nets"][name], a["nets"][name], rtol=1e-10, atol=1e-12)
        torch.testing.assert_close(b["buffer"]["data"], a["buffer"]["data"], rtol=1e-10, atol=1e-12)
        assert a["generators"] == b["generators"]


def steps_of(agent, configs, steps, limit=60):
    """``agent`` after ``steps`` training steps of each of its agents in Mountain Car (episodes of ``limit``)."""
    env = make_population_env("mountaincar", [environment_seeds(c.seed)[0] for c in configs], max_episode_steps=limit)
    idx = np.arange(len(configs))
    obs = np.stack([env.reset(int(i)) for i in idx])
    for _ in range(steps):
        step = training_step(agent, env, obs, idx)
        obs = step.next_obs.copy()
        for i in np.flatnonzero(step.terminated | step.truncated):
            obs[i] = env.reset(int(i))
            agent.reset_noise(int(i))
    return agent


@pytest.mark.parametrize("training", ["online", "replay"])
def test_compiled_update_equals_the_eager_update(training):
    """The compiled update (Adam factors from the host, gathers inside the graph) computes what eager code
    does with each Adam step computing its own factors from its own learning rate."""
    kw = dict(
        dtype="float64",
        max_episode_steps=60,
        motivation_training=training,
        motivation_batch_size=16,
        motivation_buffer_size=500,
    )
    kinds = ["gated", "meta_critic", "baseline"]
    runs = {}
    for compiled in (False, True):
        configs = [preset("mountaincar", k, seed=i, compile=compiled, **kw) for i, k in enumerate(kinds)]
        runs[compiled] = steps_of(PopulationAgent(configs, 2, 1, host_adam_factors=compiled), configs, 200)
    assert runs[True].updates.tolist() == runs[False].updates.tolist() == [200 - 64] * 3
    for name in runs[False].nets:
        torch.testing.assert_close(runs[True].nets[name], runs[False].nets[name], rtol=1e-9, atol=1e-11)
    for name in runs[False].opt:
        assert torch.equal(runs[True].opt[name]["t"], runs[False].opt[name]["t"])


def test_act_reuses_the_actions_of_the_last_update_and_notices_changed_weights():
    agent = PopulationAgent(
        [preset("mountaincar", "gated", seed=s, dtype="float64", compile=False) for s in (0, 1, 2)], 2, 1
    )
    g = np.random.default_rng(0)
    idx = np.arange(3)
    obs = g.uniform(-1, 0.5, size=(3, 2))
    for _ in range(70):  # past the batch size, so the actor is updated
        action = agent.act(obs, idx)
        next_obs = g.uniform(-1, 0.5, size=(3, 2))
        agent.observe(idx, obs, action, -0.1 * np.ones(3), next_obs, np.zeros(3))
        obs = next_obs
    greedy = agent.greedy_actions(agent.nets["actor"], obs, idx)
    np.testing.assert_allclose(agent.act(obs, idx, explore=False), greedy, rtol=1e-12, atol=1e-14)
    # One agent's episode starts again: its new state is not one the update saw; the others reuse theirs.
    fresh = obs.copy()
    fresh[1] = [-0.5, 0.0]
    np.testing.assert_allclose(
        agent.act(fresh, idx, explore=False),
        agent.greedy_actions(agent.nets["actor"], fresh, idx),
        rtol=1e-12,
        atol=1e-14,
    )
    np.testing.assert_allclose(agent.act(obs[[2, 0]], [2, 0], explore=False), greedy[[2, 0]], rtol=1e-12, atol=1e-14)
    # Weights changed in place after the update: the reused actions are stale and must not be used.
    agent.nets["actor"][1] += 0.1
    changed = agent.act(obs, idx, explore=False)
    assert changed[1] != pytest.approx(greedy[1]) and changed[[0, 2]] == pytest.approx(greedy[[0, 2]])
    np.testing.assert_array_equal(changed, agent.greedy_actions(agent.nets["actor"], obs, idx))
    with pytest.raises(FloatingPointError, match="state"):
        agent.act(np.full((3, 2), np.nan), idx)


def _subnormal_survives() -> bool:
    """Whether float32 arithmetic in this thread keeps a subnormal result (False: flushed to zero)."""
    return bool((torch.tensor([1e-30], dtype=torch.float32) * 1e-10).item() != 0.0)


@pytest.mark.parametrize("compile_", [False, True])
def test_the_update_flushes_subnormal_adam_moments_and_then_restores_the_default(compile_):
    from minimm.core.networks import layers

    agent = PopulationAgent([preset("mountaincar", "baseline", seed=0, compile=compile_)], 2, 1)
    g = np.random.default_rng(0)
    idx = np.arange(1)
    obs = g.uniform(-1, 0.5, size=(1, 2)).astype(np.float32)
    for _ in range(70):  # past the batch size, so the actor is updated
        next_obs = g.uniform(-1, 0.5, size=(1, 2)).astype(np.float32)
        agent.observe(idx, obs, agent.act(obs, idx), -0.1 * np.ones(1), next_obs, np.zeros(1))
        obs = next_obs
    assert _subnormal_survives()
    # A dead first hidden unit of the actor: its outgoing weights get a gradient of exactly zero, so their
    # Adam first moment only decays (m <- 0.9 m). Start it at a subnormal value.
    spec = agent.specs["actor"]
    layers(agent.nets["actor"], spec)["b0"][0, 0, 0] = -1e6
    m = layers(agent.opt["actor"]["m"], spec)
    m["w1"][0, 0, :] = 1e-44
    agent.observe(idx, obs, agent.act(obs, idx), -0.1 * np.ones(1), obs, np.zeros(1))
    after = layers(agent.opt["actor"]["m"], spec)
    assert torch.all(after["w1"][0, 0, :] == 0.0)  # flushed: without it, 0.9 * 1e-44 is still subnormal
    assert torch.any(after["w1"][0, 1:, :] != 0.0)  # live units learn as before
    assert _subnormal_survives()  # the thread is back to PyTorch's default after the update


def test_agents_with_one_seed_start_alike_whatever_their_kind():
    configs = [preset("mountaincar", k, seed=3, compile=False) for k in ("baseline", "gated")]
    agent = PopulationAgent(configs, 2, 1)
    for name in ("actor", "critic"):
        assert torch.equal(agent.nets[name][0], agent.nets[name][1])


def test_population_rejects_incompatible_configs():
    with pytest.raises(ValueError, match="cannot share a population; they differ in {'gamma'"):
        PopulationAgent([preset("mountaincar", seed=0), preset("mountaincar", seed=1, gamma=0.9)], 2, 1)


def test_bad_input_gives_clear_errors():
    agent = PopulationAgent([preset("mountaincar", "gated", compile=False)], 2, 1)
    with pytest.raises(ValueError, match=r"obs has shape \(1, 3\), expected \(1, 2\)"):
        agent.act(np.zeros((1, 3), np.float32), [0])
    with pytest.raises(FloatingPointError, match=r"agent\(s\) \[0\].*NaN"):
        agent.act(np.array([[np.nan, 0.0]], np.float32), [0])
    ok = np.zeros((1, 2), np.float32)
    with pytest.raises(ValueError, match="action has shape"):
        agent.observe([0], ok, np.zeros((1, 2)), np.zeros(1), ok, np.zeros(1))
    with pytest.raises(FloatingPointError, match="next_obs of agent"):
        agent.observe([0], ok, np.zeros((1, 1)), np.zeros(1), np.array([[0.0, np.inf]]), np.zeros(1))
    with pytest.raises(ValueError, match="unknown agent 'curious'"):
        preset("mountaincar", "curious")
    with pytest.raises(ValueError, match="unknown environment 'pong'"):
        preset("pong")


def test_evaluate_reports_every_module():
    agent = PopulationAgent([preset("mountaincar", "gated", compile=False)], 2, 1)
    s = np.random.default_rng(0).uniform(-1, 0.5, (7, 2))
    out = agent.evaluate(0, s, np.zeros((7, 1)), s + 0.01)
    assert set(out) == {"action", "q", "error", "estimate", "intrinsic"}
    assert out["action"].shape == (7, 1) and out["q"].shape == (7,) and out["intrinsic"].shape == (7,)
    s, a, s2 = (torch.as_tensor(x, dtype=torch.float32)[None] for x in (s, np.zeros((7, 1)), s + 0.01))
    e = forward_model_error(agent.nets["fm"], agent.specs["fm"], s, a, s2)[0]
    e_hat = estimate_error(agent.nets["mc"], agent.specs["mc"], s, a)[0]
    assert torch.equal(torch.as_tensor(out["error"], dtype=torch.float32), e)
    assert torch.equal(torch.as_tensor(out["estimate"], dtype=torch.float32), e_hat)
    assert torch.equal(
        torch.as_tensor(out["intrinsic"], dtype=torch.float32), gated_reward(e, surprise_reward(e, e_hat))
    )
    mu = agent.nets["actor"]
    assert torch.equal(torch.as_tensor(out["action"], dtype=torch.float32), mlp_forward(mu, agent.specs["actor"], s)[0])


def test_agents_of_one_population_may_have_their_own_learning_rates():
    """The authors' Lunar Lander code ran lr_fm 1e-4 for the forward-model agent and 2e-4 / 2e-3 for the
    gated one: in one population each follows its own rates, as if trained alone (float64)."""
    kw = dict(dtype="float64", compile=False, max_episode_steps=50)
    configs = [
        preset("mountaincar", "gated", seed=0, lr_fm=2e-4, lr_mc=2e-3, lr_actor=3e-4, **kw),
        preset("mountaincar", "forward_model", seed=1, lr_fm=1e-4, lr_mc=2e-4, **kw),
    ]
    together = Trainer(configs)
    together.run(max_agent_steps=2 * 150)
    for i, config in enumerate(configs):
        alone = Trainer([config])
        alone.run(max_agent_steps=150)
        for name in ("actor", "critic", "fm", "mc"):
            torch.testing.assert_close(together.agent.nets[name][i], alone.agent.nets[name][0], rtol=1e-10, atol=1e-12)
    # the rates are the agents' own: with the first agent's rates for both, the second would differ
    shared = Trainer([configs[0], configs[1].replace(lr_fm=2e-4, lr_mc=2e-3, lr_actor=3e-4)])
    shared.run(max_agent_steps=2 * 150)
    assert not torch.allclose(shared.agent.nets["fm"][1], together.agent.nets["fm"][1])


# ---------------------------------------------------------------- the modules' losses and their update order
def test_forward_model_loss_is_each_agents_mean_prediction_error_summed_over_agents():
    g = torch.Generator().manual_seed(0)
    spec = forward_model_spec(2, 1, (5, 4))
    params = torch.randn(2, spec.n_params, generator=g, dtype=torch.float64) * 0.3
    obs, action, next_obs = (torch.randn(2, 3, d, generator=g, dtype=torch.float64) for d in (2, 1, 2))
    loss, error = forward_model_loss(params, spec, obs, action, next_obs)
    predicted = mlp_forward(params, spec, torch.cat([obs, action], dim=-1))
    by_hand = ((predicted - next_obs) ** 2).mean(dim=-1)  # eq. 2 for each transition, [P, B]
    torch.testing.assert_close(error, by_hand, rtol=1e-14, atol=0)
    torch.testing.assert_close(loss, by_hand.mean(dim=1).sum(), rtol=1e-14, atol=0)
    torch.testing.assert_close(error, prediction_error(predicted, next_obs), rtol=0, atol=0)
    # Summed over agents: agent 0's gradient is that of its own mean loss, whatever agent 1's data.
    other = next_obs.clone()
    other[1] += 5.0
    grads = [
        torch.autograd.grad(forward_model_loss(params.requires_grad_(), spec, obs, action, y)[0], params)[0]
        for y in (next_obs, other)
    ]
    torch.testing.assert_close(grads[0][0], grads[1][0], rtol=0, atol=0)
    assert not torch.allclose(grads[0][1], grads[1][1])


def test_meta_critic_loss_regresses_the_estimate_onto_the_detached_error():
    g = torch.Generator().manual_seed(1)
    spec = meta_critic_spec(2, 1, (5, 4))
    params = (torch.randn(2, spec.n_params, generator=g, dtype=torch.float64) * 0.3).requires_grad_()
    obs, action = (
        torch.randn(2, 3, 2, generator=g, dtype=torch.float64),
        torch.randn(2, 3, 1, generator=g, dtype=torch.float64),
    )
    error = torch.rand(2, 3, generator=g, dtype=torch.float64).requires_grad_()
    loss, estimate = meta_critic_loss(params, spec, obs, action, error)
    by_hand = mlp_forward(params, spec, torch.cat([obs, action], dim=-1)).squeeze(-1)
    torch.testing.assert_close(estimate, by_hand.detach(), rtol=0, atol=0)
    torch.testing.assert_close(loss, ((by_hand - error) ** 2).mean(dim=1).sum(), rtol=1e-14, atol=0)
    grad_params, grad_error = torch.autograd.grad(loss, [params, error], allow_unused=True)
    assert grad_error is None  # the target e gets no gradient: only the meta-critic learns
    torch.testing.assert_close(
        grad_params, torch.autograd.grad(((by_hand - error.detach()) ** 2).mean(dim=1).sum(), params)[0]
    )


def _transitions(n, seed=0):
    g = np.random.default_rng(seed)
    obs = np.column_stack([g.uniform(-1.2, 0.6, n), g.uniform(-0.07, 0.07, n)])
    action = g.uniform(-1, 1, (n, 1))
    return obs, action, obs + g.normal(0, 0.01, obs.shape)


def _modules_by_hand(agent, obs, action, next_obs, schedule, seed):
    """The forward model and meta-critic trained on these transitions by torch.autograd and torch.optim.Adam,
    in the order ``schedule`` names: "online" (the meta-critic regresses onto the model's error before its
    step), "online-after" (after it), "replay" (onto the updated model's error) or "replay-before"."""
    specs, c = agent.specs, agent.config
    fm = agent.nets["fm"].clone().requires_grad_()
    mc = agent.nets["mc"].clone().requires_grad_()
    opt_fm, opt_mc = torch.optim.Adam([fm], lr=c.lr_fm), torch.optim.Adam([mc], lr=c.lr_mc)
    error = lambda p, x, y: ((mlp_forward(p, specs["fm"], x) - y) ** 2).mean(dim=-1)  # noqa: E731
    estimate = lambda p, x: mlp_forward(p, specs["mc"], x).squeeze(-1)  # noqa: E731
    streams = agent_generators(seed)
    x_all = torch.as_tensor(np.concatenate([obs, action], axis=1))[None]
    y_all = torch.as_tensor(next_obs)[None]
    for t in range(len(obs)):
        if schedule.startswith("online"):
            x_fm = x_mc = x_all[:, t : t + 1]
            y_fm = y_mc = y_all[:, t : t + 1]
        elif t + 1 > c.motivation_batch_size:
            rows_fm, rows_mc = (
                (streams[k].random(c.motivation_batch_size) * (t + 1)).astype(np.int64)
                for k in ("fm_replay", "mc_replay")
            )
            x_fm, y_fm, x_mc, y_mc = x_all[:, rows_fm], y_all[:, rows_fm], x_all[:, rows_mc], y_all[:, rows_mc]
        else:
            continue
        with torch.no_grad():
            before = error(fm, x_mc, y_mc)
        opt_fm.zero_grad()
        error(fm, x_fm, y_fm).mean().backward()
        opt_fm.step()
        with torch.no_grad():
            target = before if schedule in ("online", "replay-before") else error(fm, x_mc, y_mc)
        opt_mc.zero_grad()
        ((estimate(mc, x_mc) - target) ** 2).mean().backward()
        opt_mc.step()
    return fm.detach(), mc.detach()


@pytest.mark.parametrize("schedule, wrong", [("online", "online-after"), ("replay", "replay-before")])
def test_the_meta_critic_learns_the_forward_models_error_in_the_authors_order(schedule, wrong):
    """Online (Mountain Car, Lunar Lander): the meta-critic regresses onto the forward model's error *before*
    the model's step on the same transition. Replay (Half Cheetah): the model steps on its minibatch first,
    and the meta-critic regresses onto the *updated* model's error on its own minibatch."""
    seed = 4
    config = preset(
        "mountaincar",
        "meta_critic",
        seed=seed,
        dtype="float64",
        compile=False,
        motivation_training=schedule,
        motivation_batch_size=4,
        motivation_buffer_size=40,
    )
    agent = PopulationAgent([config], 2, 1)
    obs, action, next_obs = _transitions(30)  # fewer than a DDPG minibatch: only the modules learn
    fm, mc = _modules_by_hand(agent, obs, action, next_obs, schedule, seed)
    fm_wrong, mc_wrong = _modules_by_hand(agent, obs, action, next_obs, wrong, seed)
    for t in range(len(obs)):
        agent.observe([0], obs[t : t + 1], action[t : t + 1], np.zeros(1), next_obs[t : t + 1], np.zeros(1))
    assert agent.updates[0] == 0
    torch.testing.assert_close(agent.nets["fm"], fm, rtol=0, atol=1e-13)
    torch.testing.assert_close(agent.nets["mc"], mc, rtol=0, atol=1e-13)
    assert torch.equal(fm_wrong, fm) and (mc_wrong - mc).abs().max() > 1e-9  # the order shows in the meta-critic


def test_the_current_transitions_error_and_estimate_are_the_modules_before_their_step():
    config = preset("mountaincar", "gated", seed=2, dtype="float64", compile=False)
    agent = PopulationAgent([config], 2, 1)
    obs, action, next_obs = _transitions(1, seed=3)
    x = torch.as_tensor(np.concatenate([obs, action], axis=1))[None]
    e = ((mlp_forward(agent.nets["fm"], agent.specs["fm"], x) - torch.as_tensor(next_obs)[None]) ** 2).mean(dim=-1)
    e_hat = mlp_forward(agent.nets["mc"], agent.specs["mc"], x).squeeze(-1)
    out = agent.observe([0], obs, action, np.zeros(1), next_obs, np.zeros(1))
    np.testing.assert_allclose(out["error"], e[0].numpy(), rtol=1e-14)
    np.testing.assert_allclose(out["estimate"], e_hat[0].numpy(), rtol=1e-14)
    np.testing.assert_allclose(out["intrinsic"], gated_reward(e, surprise_reward(e, e_hat))[0].numpy(), rtol=1e-14)


# ---------------------------------------------------------------- a further kind is one class
class RandomNetworkDistillation(Motivation):
    """A small RND (Burda et al.; the library's own is minimm.core.rnd): the reward is the error of a
    predictor trained to match a fixed random network."""

    name = "distill"

    def networks(self, obs_dim, action_dim):
        spec = MLPSpec(obs_dim, self.settings.fm_hidden, 4, out_init=0.3)
        return {"rnd_target": (spec, None), "rnd": (spec, "lr_fm")}  # the target is never trained

    def signals(self, nets, specs, obs, action, next_obs):
        target = mlp_forward(nets["rnd_target"], specs["rnd_target"], next_obs)
        error = (mlp_forward(nets["rnd"], specs["rnd"], next_obs) - target).pow(2).mean(dim=-1)
        return Signals(error, torch.zeros_like(error))

    def learn(self, nets, opt, specs, current, replay, mask, step):
        seen = self.signals(nets, specs, current["obs"], current["action"], current["next_obs"])
        target = mlp_forward(nets["rnd_target"], specs["rnd_target"], current["next_obs"])
        loss = lambda p, spec, s2: (mlp_forward(p, spec, s2) - target).pow(2).mean(dim=-1).mean(dim=1).sum()  # noqa: E731
        grads = layerwise_grad(loss)(nets["rnd"], specs["rnd"], current["next_obs"])
        rnd, opt_rnd = step("rnd", nets["rnd"], grads, opt["rnd"], mask)
        return {"rnd": rnd}, {"rnd": opt_rnd}, seen

    def reward(self, signals):
        return torch.tanh(signals.error)


@pytest.fixture
def rnd():
    register(RandomNetworkDistillation)
    yield "distill"
    unregister("distill")


def test_a_fifth_kind_is_one_registered_class(rnd):
    """Random network distillation, written above as one class and registered, trains compiled (the
    preset's default) beside a baseline, checkpoints and learns."""
    configs = [
        preset("mountaincar", kind, seed=s, episodes=2, max_episode_steps=100)
        for s, kind in enumerate([rnd, "baseline"])
    ]
    trainer = Trainer(configs)
    (run, _) = trainer.run()
    agent = trainer.agent
    assert set(agent.nets) == {"actor", "critic", "actor_target", "critic_target", "rnd_target", "rnd"}
    assert set(agent.opt) == {"actor", "critic", "rnd"} and agent.opt["rnd"]["t"].tolist() == [200, 200]
    assert run.records["intrinsic_return"][0] > 0 and run.records["updates"] == [100 - 64, 200 - 64]
    state = agent.get_agent_state(0)
    again = PopulationAgent(configs, 2, 1)
    again.set_agent_state(0, state)
    assert torch.equal(again.nets["rnd"][0], agent.nets["rnd"][0])
    # The predictor learnt to match the target on the states it saw; the target did not move.
    fresh = PopulationAgent(configs, 2, 1)
    assert torch.equal(fresh.nets["rnd_target"], agent.nets["rnd_target"])
    seen = agent.buffer.transitions(0)["next_obs"][None]
    errors = [
        agent.motivation.modules.signals({k: v[:1] for k, v in p.nets.items()}, p.specs, seen, seen, seen).error.mean()
        for p in (fresh, agent)
    ]
    assert errors[1] < errors[0]


def test_kinds_whose_modules_name_one_network_cannot_share_a_population(rnd):
    """Kinds that read different modules share a population (tests/test_landscape_agents.py), each set of
    networks under its own names: two sets naming one network is an error that says which."""
    with pytest.raises(ValueError, match="kinds rnd and distill both name a network 'rnd_target': rename one"):
        PopulationAgent([preset("mountaincar", "rnd", seed=0), preset("mountaincar", rnd, seed=1)], 2, 1)
    with pytest.raises(ValueError, match="a kind needs a new name; 'distill' is taken"):
        register(RandomNetworkDistillation)


def test_the_grid_tools_know_a_fifth_kind_by_its_name(rnd, tmp_path):
    """experiment.json lists a registered kind after the paper's, in the registry's order, and the
    animation tool looks for its runs' snapshots (rather than calling the kind unknown)."""
    import json

    from minimm.grid.experiment import write_experiment
    from minimm.grid.plan import make_grid
    from minimm.visual.animation import load_animation_data

    grid = make_grid("mountaincar", runs=1, agents=[rnd, "gated", "baseline"], out=tmp_path)
    write_experiment(grid, 1.0, None, 1)
    assert json.loads((tmp_path / "experiment.json").read_text())["agents"] == ["baseline", "gated", "distill"]
    (tmp_path / "mountaincar-baseline-seed0.snapshots.npz").touch()
    with pytest.raises(
        ValueError, match="no snapshots of agent 'distill' with seed 0; there are: mountaincar-baseline-seed0$"
    ):
        load_animation_data(tmp_path, rnd, 0)


def test_an_unregistered_kind_is_unknown():
    with pytest.raises(ValueError, match="unknown agent 'distill'"):
        preset("mountaincar", "distill")
    assert list(KIND_CODES) == ["baseline", "forward_model", "meta_critic", "gated", "rnd", "icm", "count"]


def test_a_fifth_kind_records_the_same_compiled_and_eager(rnd, compiled_equals_eager):
    """Written against the optimiser step it is given, a new kind cannot miss what the compiled path needs:
    its records compiled equal its records eager (float64)."""
    compiled_equals_eager([rnd, "baseline"])
