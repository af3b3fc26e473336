"""One DDPG update against a step computed by hand (numpy forward, numerical gradients), Adam against
torch.optim.Adam, the soft update and the per-agent masks."""

import numpy as np
import pytest
import torch

from minimm.core.ddpg import DDPGSettings, critic_target, ddpg_update
from minimm.core.networks import actor_spec, critic_spec, init_mlp, layers, mlp_forward
from minimm.core.optim import adam_factors, adam_init, adam_step, soft_update

OBS, ACT, HIDDEN = 2, 1, (3, 2)


def np_mlp(p, x, side=None, tanh=False):
    h = np.maximum(x @ p["w0"] + p["b0"], 0)
    if side is not None:
        h = np.concatenate([h, side], axis=-1)
    h = np.maximum(h @ p["w1"] + p["b1"], 0)
    out = h @ p["w2"] + p["b2"]
    return np.tanh(out) if tanh else out


SPECS = {"actor": actor_spec(OBS, ACT, HIDDEN), "critic": critic_spec(OBS, ACT, HIDDEN)}


def agent_np(params, i, kind):
    """Agent i's weights and biases as numpy arrays (copies)."""
    return {k: v[i].numpy().copy() for k, v in layers(params, SPECS[kind]).items()}


def numerical_grad(f, p, h=1e-6):
    g = {}
    for k, v in p.items():
        gk = np.zeros_like(v)
        for idx in np.ndindex(v.shape):
            old = v[idx]
            v[idx] = old + h
            up = f(p)
            v[idx] = old - h
            down = f(p)
            v[idx] = old
            gk[idx] = (up - down) / (2 * h)
        g[k] = gk
    return g


def adam_first_step(p, g, lr, eps=1e-8):
    # Adam's first step: m̂ = g, v̂ = g², so Δθ = -lr · g / (|g| + eps).
    return {k: p[k] - lr * g[k] / (np.abs(g[k]) + eps) for k in p}


@pytest.fixture
def setup():
    rng = [np.random.default_rng(s) for s in (11, 12)]
    a_spec, c_spec = actor_spec(OBS, ACT, HIDDEN), critic_spec(OBS, ACT, HIDDEN)
    nets = {"actor": init_mlp(a_spec, rng, torch.float64), "critic": init_mlp(c_spec, rng, torch.float64)}
    # Targets differ from the online networks so the target computation is really tested.
    nets["actor_target"] = init_mlp(a_spec, rng, torch.float64)
    nets["critic_target"] = init_mlp(c_spec, rng, torch.float64)
    data = np.random.default_rng(3)
    B = 5
    batch = {
        "obs": torch.tensor(data.normal(size=(2, B, OBS))),
        "action": torch.tensor(data.uniform(-1, 1, size=(2, B, ACT))),
        "reward": torch.tensor(data.normal(size=(2, B))),
        "next_obs": torch.tensor(data.normal(size=(2, B, OBS))),
        "done": torch.tensor([[0, 0, 1, 0, 0], [1, 0, 0, 0, 1]], dtype=torch.float64),
    }
    intrinsic = torch.tensor(data.uniform(0, 1, size=(2, B)))
    return nets, batch, intrinsic, {"actor": a_spec, "critic": c_spec}


def test_critic_target_matches_hand_computation(setup):
    nets, batch, intrinsic, specs = setup
    y = critic_target(
        nets["actor_target"], nets["critic_target"], specs["actor"], specs["critic"], batch, intrinsic, 0.99
    )
    for i in range(2):
        s2 = batch["next_obs"][i].numpy()
        a2 = np_mlp(agent_np(nets["actor_target"], i, "actor"), s2, tanh=True)
        q2 = np_mlp(agent_np(nets["critic_target"], i, "critic"), s2, side=a2)[:, 0]
        expected = batch["reward"][i].numpy() + intrinsic[i].numpy() + 0.99 * (1 - batch["done"][i].numpy()) * q2
        np.testing.assert_allclose(y[i].numpy(), expected, rtol=1e-12)


def test_one_ddpg_update_matches_hand_computed_step(setup):
    nets, batch, intrinsic, specs = setup
    s = DDPGSettings(gamma=0.99, tau=0.01, lr_actor=1e-3, lr_critic=2e-3)
    opt = {k: adam_init(nets[k]) for k in ("actor", "critic")}
    mask = torch.tensor([True, True])
    new, new_opt, loss = ddpg_update(nets, opt, specs, batch, intrinsic, mask, s)
    for i in range(2):
        obs, act = batch["obs"][i].numpy(), batch["action"][i].numpy()
        s2 = batch["next_obs"][i].numpy()
        a2 = np_mlp(agent_np(nets["actor_target"], i, "actor"), s2, tanh=True)
        q2 = np_mlp(agent_np(nets["critic_target"], i, "critic"), s2, side=a2)[:, 0]
        y = batch["reward"][i].numpy() + intrinsic[i].numpy() + 0.99 * (1 - batch["done"][i].numpy()) * q2

        critic = agent_np(nets["critic"], i, "critic")
        critic_loss = lambda p: np.mean((np_mlp(p, obs, side=act)[:, 0] - y) ** 2)  # noqa: E731
        assert loss[i].item() == pytest.approx(critic_loss(critic), rel=1e-12)
        critic_new = adam_first_step(critic, numerical_grad(critic_loss, critic), s.lr_critic)
        got = agent_np(new["critic"], i, "critic")
        for k in critic_new:
            np.testing.assert_allclose(got[k], critic_new[k], atol=1e-7)

        actor = agent_np(nets["actor"], i, "actor")
        critic_after = agent_np(new["critic"], i, "critic")  # the actor climbs the critic just updated
        actor_loss = lambda p: -np.mean(np_mlp(critic_after, obs, side=np_mlp(p, obs, tanh=True)))  # noqa: E731
        actor_new = adam_first_step(actor, numerical_grad(actor_loss, actor), s.lr_actor)
        got = agent_np(new["actor"], i, "actor")
        for k in actor_new:
            np.testing.assert_allclose(got[k], actor_new[k], atol=1e-7)

        for name, online in (("actor_target", "actor"), ("critic_target", "critic")):
            expected = nets[name][i] + 0.01 * (new[online][i] - nets[name][i])
            torch.testing.assert_close(new[name][i], expected, rtol=1e-12, atol=1e-15)
    assert torch.equal(new_opt["critic"]["t"], torch.tensor([1.0, 1.0], dtype=torch.float64))


def test_masked_agent_is_untouched(setup):
    nets, batch, intrinsic, specs = setup
    s = DDPGSettings(gamma=0.99, tau=0.01, lr_actor=1e-3, lr_critic=2e-3)
    opt = {k: adam_init(nets[k]) for k in ("actor", "critic")}
    new, new_opt, _ = ddpg_update(nets, opt, specs, batch, intrinsic, torch.tensor([False, True]), s)
    for name in nets:
        assert torch.equal(new[name][0], nets[name][0])
        assert not torch.equal(new[name][1], nets[name][1])
    assert new_opt["actor"]["t"].tolist() == [0.0, 1.0]
    assert torch.count_nonzero(new_opt["actor"]["m"][0]) == 0


def test_adam_matches_torch_optim_over_many_masked_steps():
    rng = [np.random.default_rng(s) for s in range(3)]
    spec = critic_spec(OBS, ACT, HIDDEN)
    params = init_mlp(spec, rng, torch.float64)
    references = []
    for i in range(3):
        ps = {k: v[i].clone().requires_grad_(True) for k, v in layers(params, spec).items()}
        references.append((ps, torch.optim.Adam(list(ps.values()), lr=3e-3)))
    state = adam_init(params)
    data = np.random.default_rng(0)
    masks = [data.uniform(size=3) < 0.7 for _ in range(30)]
    for step, mask in enumerate(masks):
        grads = torch.tensor(data.normal(size=params.shape))
        params, state = adam_step(params, grads, state, 3e-3, torch.tensor(mask))
        for i, (ps, opt) in enumerate(references):
            if mask[i]:
                for k, g in layers(grads, spec).items():
                    ps[k].grad = g[i].clone()
                opt.step()
    for i, (ps, _) in enumerate(references):
        for k, p in layers(params, spec).items():
            torch.testing.assert_close(p[i], ps[k].detach(), rtol=1e-13, atol=1e-15)
        assert state["t"][i].item() == sum(m[i] for m in masks)


def test_adam_factors_by_hand():
    """t = 1: lr / (1 - 0.9) and sqrt(1 - 0.999); t = 0 counts as 1; t = 2: lr / 0.19 and sqrt(1 - 0.999²)."""
    f = adam_factors(np.array([[0.0, 1.0, 2.0], [1.0, 1.0, 1.0]]), np.array([[1e-3], [2e-3]]), torch.float64)
    torch.testing.assert_close(
        f.step_size, torch.tensor([[1e-2, 1e-2, 1e-3 / 0.19], [2e-2, 2e-2, 2e-2]], dtype=torch.float64)
    )
    torch.testing.assert_close(f.bias2_sqrt[0], torch.tensor([0.001, 0.001, 1 - 0.999**2], dtype=torch.float64).sqrt())
    assert adam_factors(np.array([3.0]), 1e-3, torch.float32).step_size.dtype == torch.float32


def test_adam_step_with_given_factors_equals_adam_step_without():
    params = torch.tensor(np.random.default_rng(0).normal(size=(3, 5)))
    state = adam_init(params)
    state["t"] = torch.tensor([0.0, 4.0, 9.0], dtype=torch.float64)
    grads, mask = torch.ones_like(params), torch.tensor([True, True, False])
    plain = adam_step(params, grads, state, 1e-3, mask)
    given = adam_step(params, grads, state, 1e-3, mask, factors=adam_factors(state["t"] + mask, 1e-3, torch.float64))
    assert torch.equal(plain[0], given[0]) and torch.equal(plain[1]["t"], given[1]["t"])


def test_soft_update_is_polyak_average():
    target, online = torch.zeros(2, 9), torch.ones(2, 9)
    new = soft_update(target, online, 0.25, torch.tensor([True, False]))
    assert torch.all(new[0] == 0.25) and torch.all(new[1] == 0)


def test_mlp_forward_equals_numpy_and_keeps_agents_apart():
    rng = [np.random.default_rng(s) for s in range(4)]
    spec = actor_spec(OBS, ACT, HIDDEN)
    params = init_mlp(spec, rng, torch.float64)
    x = torch.tensor(np.random.default_rng(9).normal(size=(4, 6, OBS)))
    out = mlp_forward(params, spec, x)
    assert out.shape == (4, 6, ACT)
    for i in range(4):
        np.testing.assert_allclose(
            out[i].numpy(), np_mlp(agent_np(params, i, "actor"), x[i].numpy(), tanh=True), rtol=1e-12
        )


def test_initialisation_follows_the_authors_code():
    rng = [np.random.default_rng(0)]
    spec = critic_spec(26, 6, (128, 64))
    p = layers(init_mlp(spec, rng, torch.float32), spec)
    assert p["w0"].shape == (1, 26, 128) and p["w1"].shape == (1, 128 + 6, 64) and p["w2"].shape == (1, 64, 1)
    assert p["w0"].abs().max() <= (6 / (26 + 128)) ** 0.5  # Xavier uniform
    assert p["w2"].abs().max() <= 3e-3  # critic output
    assert p["b0"].abs().max() <= 1 / 26**0.5  # PyTorch's default bias
    a_spec = actor_spec(2, 1, (40, 30))
    actor = layers(init_mlp(a_spec, [np.random.default_rng(0)], torch.float32), a_spec)
    assert 0.1 < actor["w2"].abs().max() <= 0.3
