"""Exploration noise: OU reverts to μ and resets to it; Gaussian has its std; agents are independent."""

import numpy as np
import pytest

from minimm.core.noise import GaussianNoise, OrnsteinUhlenbeckNoise


def gens(n, base=0):
    return [np.random.default_rng(base + i) for i in range(n)]


def test_gaussian_noise_has_its_std_and_zero_mean():
    noise = GaussianNoise(gens(2), action_dim=3, sigma=0.2)
    x = np.concatenate([noise.sample([0, 1]) for _ in range(20000)])
    assert x.shape == (40000, 3)
    assert abs(x.mean()) < 0.005
    assert x.std() == pytest.approx(0.2, rel=0.02)


def test_ou_starts_at_mu_and_reverts_to_it():
    mu = 0.4
    noise = OrnsteinUhlenbeckNoise(gens(1), 1, mu=mu, sigma=0.0, theta=0.15, dt=0.01)
    noise.x[0] = 2.0
    x = [noise.sample([0])[0, 0] for _ in range(5000)]
    # Without diffusion the deviation decays exactly as (1 - θ dt)^t.
    assert x[0] == pytest.approx(mu + (2.0 - mu) * (1 - 0.15 * 0.01))
    assert x[-1] == pytest.approx(mu + (2.0 - mu) * (1 - 0.15 * 0.01) ** 5000)
    noise.reset(0)
    assert noise.x[0, 0] == mu


def test_ou_stationary_statistics():
    theta, sigma, dt, mu = 0.15, 0.2, 0.01, 0.4
    noise = OrnsteinUhlenbeckNoise(gens(64), 1, mu=mu, sigma=sigma, theta=theta, dt=dt)
    idx = list(range(64))
    for _ in range(3000):  # about 4.5 relaxation times 1/(θ dt) = 667 steps
        noise.sample(idx)
    samples = []
    for _ in range(2000):
        samples.append(noise.sample(idx))
    s = np.concatenate(samples)
    # Stationary std of the discrete process: σ √dt / √(1 - (1 - θ dt)²)
    a = 1 - theta * dt
    expected_std = sigma * np.sqrt(dt) / np.sqrt(1 - a * a)
    assert s.mean() == pytest.approx(mu, abs=0.03)
    assert s.std() == pytest.approx(expected_std, rel=0.15)


def test_agent_noise_independent_of_population():
    alone = OrnsteinUhlenbeckNoise(gens(1, base=5), 2, mu=0.4)
    together = OrnsteinUhlenbeckNoise([np.random.default_rng(99), np.random.default_rng(5)], 2, mu=0.4)
    for _ in range(50):
        np.testing.assert_array_equal(alone.sample([0])[0], together.sample([0, 1])[1])


def test_noise_state_roundtrip():
    a = GaussianNoise(gens(1), 2)
    a.sample([0])
    state = a.get_state(0)
    first = a.sample([0])
    a.set_state(0, state)
    np.testing.assert_array_equal(a.sample([0]), first)


def test_bad_noise_parameters():
    with pytest.raises(ValueError, match="sigma"):
        GaussianNoise(gens(1), 1, sigma=-1)
    with pytest.raises(ValueError, match="action_dim"):
        OrnsteinUhlenbeckNoise(gens(1), 0)
