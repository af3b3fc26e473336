"""Multi-armed bandits: ε-greedy, UCB1 and Thompson sampling on Bernoulli and Gaussian arms, NumPy only.

The root of every exploration method in the book (chapter 2): a bandit is a one-state world whose ``K``
actions (arms) pay a random reward with an unknown mean, and a policy's **regret** after ``n`` pulls is
what it lost against always pulling the best arm, ``Σ_t Δ_{a_t}`` with ``Δ_i = μ* − μ_i`` (the pseudo-regret,
the expected loss of the arms it chose). Three policies:

- **ε-greedy**: the arm of best empirical mean, and with probability ε an arm drawn uniformly;
- **UCB1** (Auer, Cesa-Bianchi and Fischer 2002): each arm once, then the arm of largest index
  ``x̄_i + sqrt(2 ln n / n_i)`` (:func:`ucb1_index`), optimism in the face of uncertainty: the bonus falls as
  ``1/sqrt(n_i)``, the count-based bonus of chapter 4;
- **Thompson sampling** (Thompson 1933): a draw from each arm's posterior (Beta for Bernoulli arms,
  :func:`beta_posterior`; normal for Gaussian arms of known noise, :func:`gaussian_posterior`), and the arm
  whose draw is largest.

:func:`run_bandit` runs one policy on many seeds at once, vectorised over the seeds. Each seed draws every
reward of every arm and every exploration coin before the run from ``numpy.random.default_rng(seed)``, the
same numbers for every policy, so two policies meet the same rewards (paired runs) and a seed's run does not
depend on the other seeds of the call. Thompson sampling draws its posterior samples from a second
generator of the seed (``default_rng([seed, 1])``) while it runs. :func:`ucb1_regret_bound` is Auer et al.'s
Theorem 1 bound on UCB1's expected regret.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

#: The policies :func:`run_bandit` knows.
POLICIES: tuple[str, ...] = ("epsilon_greedy", "ucb1", "thompson")
#: The kinds of arm a :class:`Bandit` has.
ARMS: tuple[str, ...] = ("bernoulli", "gaussian")


@dataclass(frozen=True, eq=False)
class Bandit:
    """A stationary K-armed bandit. Introduced in chapter 2.

    Attributes
    ----------
    means
        ``[K]`` each arm's mean reward (for Bernoulli arms a probability in [0, 1]).
    kind
        ``"bernoulli"`` (reward 1 with probability ``means[i]``, else 0) or ``"gaussian"`` (reward
        ``means[i] + noise · z``, ``z`` standard normal).
    noise
        The standard deviation of a Gaussian arm's reward (unused for Bernoulli arms).
    """

    means: np.ndarray = field(repr=True)
    kind: str = "bernoulli"
    noise: float = 1.0

    def __post_init__(self) -> None:
        m = np.asarray(self.means, dtype=float)
        if m.ndim != 1 or len(m) < 2:
            raise ValueError(f"Bandit: means must be a vector of at least 2 arms, got shape {m.shape}")
        if np.isnan(m).any():
            raise ValueError("Bandit: means hold NaN")
        if self.kind not in ARMS:
            raise ValueError(f"Bandit: kind must be one of {', '.join(ARMS)}, got {self.kind!r}")
        if self.kind == "bernoulli" and ((m < 0) | (m > 1)).any():
            raise ValueError(f"Bandit: Bernoulli means must lie in [0, 1], got {m.tolist()}")
        if not (self.noise > 0 and math.isfinite(self.noise)):
            raise ValueError(f"Bandit: noise must be a positive number, got {self.noise}")
        object.__setattr__(self, "means", m)

    @property
    def n_arms(self) -> int:
        """How many arms the bandit has."""
        return len(self.means)

    @property
    def gaps(self) -> np.ndarray:
        """``[K]`` each arm's gap ``Δ_i = max_j μ_j − μ_i`` (0 for a best arm)."""
        return self.means.max() - self.means

    def rewards(self, uniform: np.ndarray, normal: np.ndarray) -> np.ndarray:
        """Every arm's reward from pre-drawn numbers: ``uniform < μ`` for Bernoulli arms, ``μ + noise · normal``
        for Gaussian ones; ``uniform`` and ``normal`` are ``[..., K]``."""
        if self.kind == "bernoulli":
            return (np.asarray(uniform) < self.means).astype(float)
        return self.means + self.noise * np.asarray(normal)


def ucb1_index(sums: np.ndarray, counts: np.ndarray, total: np.ndarray | int) -> np.ndarray:
    """UCB1's index ``x̄_i + sqrt(2 ln n / n_i)`` of every arm (Auer et al. 2002, Fig. 1).

    ``sums`` and ``counts`` are ``[..., K]``: each arm's summed reward and its pulls ``n_i``; ``total`` is
    ``n``, the pulls so far (``[...]`` or a number). An arm never pulled has index ``+inf``, so UCB1 pulls
    every arm once first. Raises ``ValueError`` for negative counts or a total below one of them.
    """
    s, c = np.asarray(sums, dtype=float), np.asarray(counts, dtype=float)
    n = np.asarray(total, dtype=float)[..., None]
    if s.shape != c.shape:
        raise ValueError(f"ucb1_index: sums have shape {s.shape} but counts {c.shape}; they must be equal")
    if (c < 0).any() or (c > n).any():
        raise ValueError("ucb1_index: counts must satisfy 0 <= counts <= total")
    with np.errstate(divide="ignore", invalid="ignore"):
        index = s / c + np.sqrt(2.0 * np.log(np.maximum(n, 1.0)) / c)
    return np.where(c > 0, index, np.inf)


def beta_posterior(
    successes: np.ndarray | float, failures: np.ndarray | float, prior_a: float = 1.0, prior_b: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """The Beta posterior ``(a, b)`` of a Bernoulli arm's mean: ``(prior_a + successes, prior_b + failures)``.

    The uniform prior Beta(1, 1) is the default. Its mean ``a / (a + b)`` is the posterior mean. Raises
    ``ValueError`` for negative counts or a prior parameter ≤ 0.
    """
    s, f = np.asarray(successes, dtype=float), np.asarray(failures, dtype=float)
    if not (prior_a > 0 and prior_b > 0):
        raise ValueError(f"beta_posterior: prior parameters must be > 0, got {prior_a} and {prior_b}")
    if (s < 0).any() or (f < 0).any():
        raise ValueError("beta_posterior: successes and failures must be >= 0")
    return prior_a + s, prior_b + f


def gaussian_posterior(
    sums: np.ndarray | float,
    counts: np.ndarray | float,
    noise: float = 1.0,
    prior_mean: float = 0.0,
    prior_std: float = 1.0,
) -> tuple[np.ndarray, np.ndarray]:
    """The normal posterior ``(mean, std)`` of a Gaussian arm's mean, with known reward noise ``noise``.

    Prior ``N(prior_mean, prior_std²)``; after ``n`` rewards summing to ``S`` the precision is
    ``1/prior_std² + n/noise²`` and the mean ``(prior_mean/prior_std² + S/noise²) / precision``. Raises
    ``ValueError`` for negative counts or a standard deviation ≤ 0.
    """
    s, c = np.asarray(sums, dtype=float), np.asarray(counts, dtype=float)
    if not (noise > 0 and prior_std > 0):
        raise ValueError(f"gaussian_posterior: noise and prior_std must be > 0, got {noise} and {prior_std}")
    if (c < 0).any():
        raise ValueError("gaussian_posterior: counts must be >= 0")
    precision = 1.0 / prior_std**2 + c / noise**2
    mean = (prior_mean / prior_std**2 + s / noise**2) / precision
    return mean, 1.0 / np.sqrt(precision)


def ucb1_regret_bound(means: Sequence[float] | np.ndarray, pulls: np.ndarray | int) -> np.ndarray:
    """Auer et al. (2002), Theorem 1: UCB1's expected regret after ``n`` pulls is at most
    ``8 Σ_{i: Δ_i > 0} ln n / Δ_i + (1 + π²/3) Σ_i Δ_i``, for rewards in [0, 1].

    Returns the bound for each ``n`` of ``pulls``. Raises ``ValueError`` if every arm is best (no gap) or
    ``n < 1``.
    """
    m = np.asarray(means, dtype=float)
    gaps = m.max() - m
    positive = gaps[gaps > 0]
    if len(positive) == 0:
        raise ValueError("ucb1_regret_bound: every arm has the best mean; the bound needs a gap")
    n = np.asarray(pulls, dtype=float)
    if (n < 1).any():
        raise ValueError("ucb1_regret_bound: pulls must be >= 1")
    return 8.0 * np.log(n) * (1.0 / positive).sum() + (1.0 + math.pi**2 / 3.0) * gaps.sum()


@dataclass(frozen=True, eq=False)
class BanditRun:
    """The record of :func:`run_bandit`: one row per seed. Introduced in chapter 2.

    Attributes
    ----------
    bandit, policy, seeds, horizon
        What ran.
    arms
        ``[seeds, horizon]`` the arm pulled at each step.
    rewards
        ``[seeds, horizon]`` the reward it paid.
    """

    bandit: Bandit
    policy: str
    seeds: tuple[int, ...]
    horizon: int
    arms: np.ndarray = field(repr=False)
    rewards: np.ndarray = field(repr=False)

    def regret(self) -> np.ndarray:
        """``[seeds, horizon]`` the cumulative pseudo-regret ``Σ_{s ≤ t} Δ_{a_s}`` after each step."""
        return np.cumsum(self.bandit.gaps[self.arms], axis=1)

    def pulls(self) -> np.ndarray:
        """``[seeds, K]`` how often each arm was pulled in the whole run."""
        return np.stack([np.bincount(row, minlength=self.bandit.n_arms) for row in self.arms])


def _seeds(seeds: Sequence[int] | int) -> tuple[int, ...]:
    out = tuple(range(seeds)) if isinstance(seeds, int) else tuple(int(s) for s in seeds)
    if not out:
        raise ValueError("run_bandit: no seeds given")
    if len(set(out)) != len(out):
        raise ValueError(f"run_bandit: seeds repeat: {sorted(s for s in set(out) if out.count(s) > 1)}")
    return out


def run_bandit(
    bandit: Bandit,
    policy: str,
    horizon: int,
    seeds: Sequence[int] | int,
    epsilon: float = 0.1,
    prior_std: float = 1.0,
) -> BanditRun:
    """Run ``policy`` (one of :data:`POLICIES`) for ``horizon`` pulls on ``bandit``, one run per seed.

    - ``"epsilon_greedy"``: with probability ``epsilon`` an arm drawn uniformly, else the arm of largest
      empirical mean; an arm never pulled counts as best, so each arm is pulled once first.
    - ``"ucb1"``: the arm of largest :func:`ucb1_index` (each arm once first).
    - ``"thompson"``: the arm of largest posterior draw, Beta(1, 1) priors for Bernoulli arms and
      ``N(0, prior_std²)`` priors with the bandit's known noise for Gaussian arms.

    Ties are broken at random. ``seeds`` is a sequence of seeds or a count (``range(seeds)``). Raises
    ``ValueError`` for an unknown policy, ``horizon < 1``, ``epsilon`` outside [0, 1], or no seeds.
    """
    if policy not in POLICIES:
        raise ValueError(f"run_bandit: unknown policy {policy!r}; known policies: {', '.join(POLICIES)}")
    if horizon < 1:
        raise ValueError(f"run_bandit: horizon must be >= 1, got {horizon}")
    if not 0.0 <= epsilon <= 1.0:
        raise ValueError(f"run_bandit: epsilon must be in [0, 1], got {epsilon}")
    seed_list = _seeds(seeds)
    n, k = len(seed_list), bandit.n_arms
    draws = [np.random.default_rng(s) for s in seed_list]
    uniform = np.stack([g.random((horizon, k)) for g in draws])
    normal = np.stack([g.standard_normal((horizon, k)) for g in draws])
    coin = np.stack([g.random(horizon) for g in draws])
    random_arm = np.stack([g.integers(0, k, horizon) for g in draws])
    tie_break = np.stack([g.random((horizon, k)) for g in draws])
    samplers = [np.random.default_rng([s, 1]) for s in seed_list] if policy == "thompson" else []
    payoff = bandit.rewards(uniform, normal)  # [N, T, K] what each arm would pay at each step

    idx = np.arange(n)
    sums, counts = np.zeros((n, k)), np.zeros((n, k))
    arms = np.empty((n, horizon), dtype=np.int64)
    rewards = np.empty((n, horizon))
    for t in range(horizon):
        if policy == "ucb1":
            score = ucb1_index(sums, counts, t)
        elif policy == "epsilon_greedy":
            with np.errstate(divide="ignore", invalid="ignore"):
                score = np.where(counts > 0, sums / counts, np.inf)
        elif bandit.kind == "bernoulli":
            a, b = beta_posterior(sums, counts - sums)
            score = np.stack([g.beta(a[i], b[i]) for i, g in enumerate(samplers)])
        else:
            mean, std = gaussian_posterior(sums, counts, bandit.noise, 0.0, prior_std)
            score = np.stack([g.normal(mean[i], std[i]) for i, g in enumerate(samplers)])
        best = score == score.max(axis=1, keepdims=True)
        arm = np.argmax(np.where(best, tie_break[:, t], -1.0), axis=1)
        if policy == "epsilon_greedy":
            arm = np.where(coin[:, t] < epsilon, random_arm[:, t], arm)
        r = payoff[idx, t, arm]
        sums[idx, arm] += r
        counts[idx, arm] += 1
        arms[:, t], rewards[:, t] = arm, r
    return BanditRun(bandit=bandit, policy=policy, seeds=seed_list, horizon=horizon, arms=arms, rewards=rewards)
