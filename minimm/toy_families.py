"""Every intrinsic-motivation family as an agent of the toy world (chapter 9), NumPy only.

:func:`minimm.toy.explore` drives tabular Q-learning with the paper's rewards; there, with values starting
at 0 every reward explores less than a random walk, and with optimistic values worth ``1/(1 - γ)`` no TV
effect survives (chapter 4). The agents here share one base learner that is sound in the sense the
literature's agents are: it maximises the discounted intrinsic return it expects, under what it has
learnt. It is a small model-based learner (Dyna-like value iteration on a learnt model):

- its **model of the world** is the cell each tried (cell, action) led to (the cells' dynamics are
  deterministic);
- its **model of the reward** ``r̂(s, a)`` is the first intrinsic reward that pair paid, then moved a share
  ``reward_rate`` towards each later one;
- an **untried pair** is valued at ``untried`` (6: the return of a reward of 0.3 at every step with
  γ = 0.95), with nothing known after it: optimism between one step's reward (about 1, the most a
  family pays on a first visit) and chapter 4.7's ``1/(1 - γ) = 20``, which outweighs anything a TV
  pays;
- its values ``Q(s, a) = r̂(s, a) + γ V(s')`` (tried pairs) are refreshed by ``sweeps`` sweeps of value
  iteration after each step, warm-started from the last ones; it acts greedily on them (ties at random),
  with a random action with probability ``epsilon``.

So an agent goes where its family's reward model says the reward is: to the frontier of what it knows, or
to a cell that keeps paying. A noisy TV that keeps paying more than the nearest untried pair holds it.

The families (:data:`FAMILIES`), each a class with a ``pay`` method that returns the reward of one step
for every seed (tests hold each against hand values):

- ``none``: 0, the learner's optimism about untried pairs alone;
- ``count``: ``1/sqrt(N(o'))`` of the next observation (:func:`minimm.toy.count_bonus`);
- ``pseudo_count``: ``1/sqrt(N̂ + 1)``, Bellemare et al.'s (2016) pseudo-count from a factored density;
- ``rnd``: a predictor table's squared error on a fixed random target of the observation;
- ``error``: ``tanh(e)``, eq. 2, a forward-model table as in :func:`minimm.toy.explore`;
- ``icm``: the forward error in the features of a linear encoder trained by an inverse model;
- ``surprisal``: ``-log P̂(o' | s, a) / log |O|`` (:func:`minimm.toy.surprisal`);
- ``surprise``: ``tanh`` of eq. 5 (the paper's predictive surprise); ``gate``: eq. 7;
- ``bayesian_surprise``: KL(posterior ‖ prior) of a Dirichlet transition model, over its untried value;
- ``information_gain``: the expectation of that KL under the model's prediction (VIME's reward);
- ``learning_progress``: the fall of the forward model's windowed mean error of the pair;
- ``empowerment``: the next cell's n-step empowerment (log2 of the cells reachable), over its maximum.

:func:`explore_family` runs one family on many seeds, vectorised over them; each seed draws its random
numbers from ``numpy.random.default_rng(seed)`` before the run, the same for every family and both worlds
(paired runs), and the families with random parts (RND's target, ICM's encoder) draw them from
``default_rng([seed, 2])``. :func:`family_table` is the side-by-side table of chapter 9. The module stands in the toy layer: NumPy
and SciPy, no torch, nothing of minimm but :mod:`minimm.toy`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.special import digamma

from minimm.toy import (
    CellVisits,
    GridWorld,
    _error,
    _surprisal,
    _surprise,
    make_world,
    observation_id,
    observe,
    seed_tuple,
)

#: The families :func:`explore_family` knows, in the order of chapter 9's table.
FAMILIES: tuple[str, ...] = (
    "none",
    "count",
    "pseudo_count",
    "rnd",
    "error",
    "icm",
    "surprisal",
    "surprise",
    "gate",
    "bayesian_surprise",
    "information_gain",
    "learning_progress",
    "empowerment",
)


@dataclass(frozen=True)
class FamilySettings:
    """What :func:`explore_family` uses. Introduced in chapter 9.

    Attributes
    ----------
    steps, episode_length
        Steps of the run, and of each episode (the agent returns to the start after each).
    gamma, epsilon
        The discount of the intrinsic return, and the probability of a uniformly random action.
    reward_rate, untried, sweeps
        The reward model's step size, the value of an untried (cell, action), and the sweeps of value
        iteration after each step.
    fm_rate, mc_rate, mc_init, sigma
        The forward model's and meta-critic's step sizes, the meta-critic's first estimate and eq. 5's
        threshold, as in :class:`minimm.toy.ExplorationSettings`.
    prior
        The additive smoothing of the surprisal model, the Dirichlet prior of each outcome, and the
        pseudo-count's density model.
    window
        Learning progress's window: it pays the mean error of the pair's previous ``window`` visits minus
        that of its last ``window`` (0 before ``2 · window`` visits).
    rnd_dim, rnd_rate
        RND's target dimension and its predictor's step size.
    icm_dim, icm_rate, icm_decay
        ICM's feature dimension, its encoder's and inverse model's learning rate, and their weight decay.
    empowerment_steps
        The horizon n of the empowerment reward.
    """

    steps: int = 3000
    episode_length: int = 100
    gamma: float = 0.95
    epsilon: float = 0.05
    reward_rate: float = 0.5
    untried: float = 6.0
    sweeps: int = 1
    fm_rate: float = 0.5
    mc_rate: float = 0.5
    mc_init: float = 1e-3
    sigma: float = 0.01
    prior: float = 0.1
    window: int = 2
    rnd_dim: int = 4
    rnd_rate: float = 0.5
    icm_dim: int = 2
    icm_rate: float = 0.1
    icm_decay: float = 0.01
    empowerment_steps: int = 3

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            if isinstance(value, float) and math.isnan(value):
                raise ValueError(f"FamilySettings: {name} is NaN")
        for name in ("steps", "episode_length", "sweeps", "window", "rnd_dim", "icm_dim", "empowerment_steps"):
            if getattr(self, name) < 1:
                raise ValueError(f"FamilySettings: {name} must be >= 1, got {getattr(self, name)}")
        if not 0.0 <= self.gamma < 1.0:
            raise ValueError(f"FamilySettings: gamma must be in [0, 1), got {self.gamma}")
        for name in ("reward_rate", "fm_rate", "mc_rate", "rnd_rate", "icm_rate"):
            if not 0.0 < getattr(self, name) <= 1.0:
                raise ValueError(f"FamilySettings: {name} must be in (0, 1], got {getattr(self, name)}")
        if not 0.0 <= self.epsilon <= 1.0:
            raise ValueError(f"FamilySettings: epsilon must be in [0, 1], got {self.epsilon}")
        if self.prior <= 0 or self.sigma < 0 or self.icm_decay < 0:
            raise ValueError("FamilySettings: prior must be > 0, sigma and icm_decay >= 0")


# --- the families' rewards ---------------------------------------------------------------------------------


def dirichlet_surprise(count_next: np.ndarray, count_total: np.ndarray, n_outcomes: int, prior: float) -> np.ndarray:
    """Bayesian surprise ``KL(Dir(α + 1_o) ‖ Dir(α))`` of outcome ``o`` under ``α = prior + counts``, closed form.

    With ``α_0 = Σ α_j``, the KL of one added count is ``ln(α_0 / α_o) + ψ(α_o + 1) − ψ(α_0 + 1)``
    (ψ the digamma function); ``count_next`` is ``N(s, a, o)`` and ``count_total`` is ``N(s, a)``, before
    the update. Raises ``ValueError`` for counts with ``0 <= count_next <= count_total`` broken or ``prior <= 0``.
    """
    c, total = np.asarray(count_next, dtype=float), np.asarray(count_total, dtype=float)
    if not prior > 0 or n_outcomes < 1:
        raise ValueError(f"dirichlet_surprise: prior must be > 0 and n_outcomes >= 1, got {prior} and {n_outcomes}")
    if (c < 0).any() or (c > total).any():
        raise ValueError("dirichlet_surprise: counts must satisfy 0 <= count_next <= count_total")
    a_o, a_0 = c + prior, total + prior * n_outcomes
    return np.log(a_0 / a_o) + digamma(a_o + 1) - digamma(a_0 + 1)


def dirichlet_information_gain(counts: np.ndarray, prior: float) -> np.ndarray:
    """Information gain of the next outcome, the expectation of :func:`dirichlet_surprise` under the model's
    prediction ``α / α_0``: ``Σ_j (α_j/α_0) [ln(α_0/α_j) + ψ(α_j + 1) − ψ(α_0 + 1)]``.

    ``counts`` is ``[..., n_outcomes]``, the outcomes' counts of one (cell, action). Raises ``ValueError``
    for negative counts or ``prior <= 0``.
    """
    c = np.asarray(counts, dtype=float)
    if not prior > 0 or (c < 0).any():
        raise ValueError("dirichlet_information_gain: counts must be >= 0 and prior > 0")
    a = c + prior
    a_0 = a.sum(axis=-1, keepdims=True)
    p = a / a_0
    return (p * (np.log(a_0 / a) + digamma(a + 1) - digamma(a_0 + 1))).sum(axis=-1)


def pseudo_count(before: np.ndarray | float, after: np.ndarray | float) -> np.ndarray:
    """Bellemare et al.'s (2016) pseudo-count ``N̂ = ρ (1 − ρ') / (ρ' − ρ)`` from a density model's
    probability of an observation before (``ρ``) and after (``ρ'``, the recoding probability) it learns
    from that observation. Raises ``ValueError`` unless ``0 < ρ < ρ' <= 1``.
    """
    rho, rho2 = np.asarray(before, dtype=float), np.asarray(after, dtype=float)
    if (rho <= 0).any() or (rho2 <= rho).any() or (rho2 > 1).any():
        raise ValueError("pseudo_count: needs 0 < before < after <= 1 (a model that learns from the observation)")
    return rho * (1.0 - rho2) / (rho2 - rho)


def empowerment_map(world: GridWorld, n: int) -> np.ndarray:
    """``[n_states]`` n-step empowerment in bits of every cell of a deterministic world: log2 of the number
    of distinct cells reachable in exactly ``n`` steps (chapter 9.4); walls get 0."""
    if n < 1:
        raise ValueError(f"empowerment_map: n must be >= 1, got {n}")
    step = np.zeros((world.n_states, world.n_states), dtype=np.int64)
    step[np.repeat(np.arange(world.n_states), world.n_actions), world.next_cell.ravel()] = 1
    reach = np.eye(world.n_states, dtype=np.int64)
    for _ in range(n):
        reach = ((reach @ step) > 0).astype(np.int64)
    return np.where(world.free, np.log2(np.maximum(reach.sum(axis=1), 1)), 0.0)


class Family:
    """One family's reward for ``n`` agents at once: :meth:`pay` gets the step's ``(state, action, next cell,
    screen)`` of every agent (each ``[n]``), returns its rewards ``[n]`` and updates the family's models."""

    def __init__(self, world: GridWorld, n: int, settings: FamilySettings, seeds: Sequence[int]) -> None:
        self.world, self.n, self.settings, self.idx = world, n, settings, np.arange(n)

    def pay(self, state: np.ndarray, action: np.ndarray, nxt: np.ndarray, screen: np.ndarray) -> np.ndarray:
        """The reward of this step, for every agent."""
        return np.zeros(self.n)


class Count(Family):
    """``1/sqrt(N(o'))``, ``N`` the visits of the next observation, this one included."""

    def __init__(self, world: GridWorld, n: int, settings: FamilySettings, seeds: Sequence[int]) -> None:
        super().__init__(world, n, settings, seeds)
        self.seen = np.zeros((n, world.n_observations))

    def pay(self, state: np.ndarray, action: np.ndarray, nxt: np.ndarray, screen: np.ndarray) -> np.ndarray:
        o = observation_id(self.world, nxt, screen)
        self.seen[self.idx, o] += 1
        return 1.0 / np.sqrt(self.seen[self.idx, o])


class PseudoCount(Family):
    """``1/sqrt(N̂ + 1)`` with :func:`pseudo_count` from a factored density model: the product of smoothed
    frequencies of the observation's row, its column and its screen (a channel on the TV, "off" elsewhere).

    A cell never visited whose row and column are familiar has a pseudo-count above 0: the density model
    generalises, which a count of observations cannot.
    """

    def __init__(self, world: GridWorld, n: int, settings: FamilySettings, seeds: Sequence[int]) -> None:
        super().__init__(world, n, settings, seeds)
        self.sizes = (world.height, world.width, world.channels + 1)
        self.tables = [np.zeros((n, k)) for k in self.sizes]
        self.total = 0.0

    def features(self, nxt: np.ndarray, screen: np.ndarray) -> list[np.ndarray]:
        """The observation's row, column and screen index (``channels`` off the TV)."""
        row, col = self.world.coords(nxt)
        return [row, col, np.where(nxt == self.world.tv, screen, self.world.channels)]

    def density(self, feats: list[np.ndarray], extra: float) -> np.ndarray:
        """The model's probability of the observation, with ``extra`` (0 or 1) counts of it added."""
        p = self.settings.prior
        rho = np.ones(self.n)
        for table, f, k in zip(self.tables, feats, self.sizes):
            rho *= (table[self.idx, f] + extra + p) / (self.total + extra + p * k)
        return rho

    def pay(self, state: np.ndarray, action: np.ndarray, nxt: np.ndarray, screen: np.ndarray) -> np.ndarray:
        feats = self.features(nxt, screen)
        n_hat = pseudo_count(self.density(feats, 0.0), self.density(feats, 1.0))
        for table, f in zip(self.tables, feats):
            table[self.idx, f] += 1
        self.total += 1
        return 1.0 / np.sqrt(n_hat + 1.0)


class ForwardModel(Family):
    """A forward-model table of predicted next observations per (cell, action), starting at "nothing moves"
    and moved a share ``fm_rate`` to each outcome, and a meta-critic table of predicted errors (eq. 4, 6),
    as in :func:`minimm.toy.explore`. Pays ``tanh(e)`` (eq. 2-3); the subclasses pay eq. 5 and eq. 7."""

    def __init__(self, world: GridWorld, n: int, settings: FamilySettings, seeds: Sequence[int]) -> None:
        super().__init__(world, n, settings, seeds)
        here = observe(world, np.arange(world.n_states), np.zeros(world.n_states, dtype=np.int64))
        self.forward = np.broadcast_to(here[None, :, None, :], (n, world.n_states, world.n_actions, 3)).copy()
        self.meta = np.full((n, world.n_states, world.n_actions), settings.mc_init)

    def errors(self, state: np.ndarray, action: np.ndarray, nxt: np.ndarray, screen: np.ndarray) -> tuple:
        """``(e, ẽ)`` of this step, read before the tables learn from it; then both tables learn."""
        obs = observe(self.world, nxt, screen)
        predicted = self.forward[self.idx, state, action]
        e = _error(predicted, obs)
        e_hat = self.meta[self.idx, state, action]
        self.forward[self.idx, state, action] = predicted + self.settings.fm_rate * (obs - predicted)
        self.meta[self.idx, state, action] = e_hat + self.settings.mc_rate * (e - e_hat)
        return e, e_hat

    def pay(self, state: np.ndarray, action: np.ndarray, nxt: np.ndarray, screen: np.ndarray) -> np.ndarray:
        e, _ = self.errors(state, action, nxt, screen)
        return np.tanh(e)


class Surprise(ForwardModel):
    """``tanh`` of predictive surprise, eq. 5, from the forward model's error and the meta-critic's estimate."""

    def pay(self, state: np.ndarray, action: np.ndarray, nxt: np.ndarray, screen: np.ndarray) -> np.ndarray:
        e, e_hat = self.errors(state, action, nxt, screen)
        return np.tanh(_surprise(e, e_hat, self.settings.sigma))


class Gate(ForwardModel):
    """The gate of eq. 7, ``max(tanh e, tanh eq. 5)``."""

    def pay(self, state: np.ndarray, action: np.ndarray, nxt: np.ndarray, screen: np.ndarray) -> np.ndarray:
        e, e_hat = self.errors(state, action, nxt, screen)
        return np.maximum(np.tanh(e), np.tanh(_surprise(e, e_hat, self.settings.sigma)))


class LearningProgress(ForwardModel):
    """The fall of the pair's forward-model error: the mean of its previous ``window`` errors minus the mean
    of its last ``window`` (this one included); 0 until the pair has ``2 · window`` errors."""

    def __init__(self, world: GridWorld, n: int, settings: FamilySettings, seeds: Sequence[int]) -> None:
        super().__init__(world, n, settings, seeds)
        self.history = np.zeros((n, world.n_states, world.n_actions, 2 * settings.window))
        self.visits = np.zeros((n, world.n_states, world.n_actions), dtype=np.int64)

    def pay(self, state: np.ndarray, action: np.ndarray, nxt: np.ndarray, screen: np.ndarray) -> np.ndarray:
        e, _ = self.errors(state, action, nxt, screen)
        w = self.settings.window
        past = np.roll(self.history[self.idx, state, action], -1, axis=1)  # oldest first, this error last
        past[:, -1] = e
        self.history[self.idx, state, action] = past
        self.visits[self.idx, state, action] += 1
        progress = past[:, :w].mean(axis=1) - past[:, w:].mean(axis=1)
        return np.where(self.visits[self.idx, state, action] >= 2 * w, progress, 0.0)


class Transitions(Family):
    """Counts of each observation per (cell, action): the tabular transition model of surprisal and of the
    Dirichlet families (prior ``prior`` per outcome)."""

    def __init__(self, world: GridWorld, n: int, settings: FamilySettings, seeds: Sequence[int]) -> None:
        super().__init__(world, n, settings, seeds)
        self.counts = np.zeros((n, world.n_states, world.n_actions, world.n_observations))
        self.n_obs = world.n_observations

    def count(self, state: np.ndarray, action: np.ndarray, nxt: np.ndarray, screen: np.ndarray) -> tuple:
        """``(o, N(s, a, o), N(s, a))`` before this step; then the step is counted."""
        o = observation_id(self.world, nxt, screen)
        row = self.counts[self.idx, state, action]
        c, total = row[self.idx, o], row.sum(axis=1)
        self.counts[self.idx, state, action, o] += 1
        return o, c, total


class Surprisal(Transitions):
    """``-log P̂(o' | s, a) / log |O|``, so that an untried pair pays 1 (as :func:`minimm.toy.explore`)."""

    def pay(self, state: np.ndarray, action: np.ndarray, nxt: np.ndarray, screen: np.ndarray) -> np.ndarray:
        _, c, total = self.count(state, action, nxt, screen)
        return _surprisal(c, total, self.n_obs, self.settings.prior) / np.log(self.n_obs)


class BayesianSurprise(Transitions):
    """:func:`dirichlet_surprise` of the outcome, divided by that of an untried pair's outcome (so it pays 1)."""

    def pay(self, state: np.ndarray, action: np.ndarray, nxt: np.ndarray, screen: np.ndarray) -> np.ndarray:
        _, c, total = self.count(state, action, nxt, screen)
        p = self.settings.prior
        first = dirichlet_surprise(np.zeros(1), np.zeros(1), self.n_obs, p)
        return dirichlet_surprise(c, total, self.n_obs, p) / first


class InformationGain(Transitions):
    """:func:`dirichlet_information_gain` of the pair before the step (what the agent expects to learn, not
    what the outcome taught), divided by an untried pair's."""

    def pay(self, state: np.ndarray, action: np.ndarray, nxt: np.ndarray, screen: np.ndarray) -> np.ndarray:
        gain = dirichlet_information_gain(self.counts[self.idx, state, action], self.settings.prior)
        self.count(state, action, nxt, screen)
        return gain / dirichlet_information_gain(np.zeros(self.n_obs), self.settings.prior)


class RND(Family):
    """Random network distillation in tabular form: a fixed random target ``f(o) ~ N(0, I_k)`` per observation,
    a predictor table ``g(o)`` starting at 0 and moved a share ``rnd_rate`` towards ``f(o)`` at each visit; the
    reward is the mean squared error ``mean((f(o') − g(o'))²)`` before the update (about 1 on a first visit)."""

    def __init__(self, world: GridWorld, n: int, settings: FamilySettings, seeds: Sequence[int]) -> None:
        super().__init__(world, n, settings, seeds)
        shape = (world.n_observations, settings.rnd_dim)
        self.target = np.stack([np.random.default_rng([s, 2]).standard_normal(shape) for s in seeds])
        self.predictor = np.zeros_like(self.target)

    def pay(self, state: np.ndarray, action: np.ndarray, nxt: np.ndarray, screen: np.ndarray) -> np.ndarray:
        o = observation_id(self.world, nxt, screen)
        f, g = self.target[self.idx, o], self.predictor[self.idx, o]
        self.predictor[self.idx, o] = g + self.settings.rnd_rate * (f - g)
        return _error(g, f)


class ICM(Family):
    """The intrinsic curiosity module in small form. A linear encoder ``φ(o) = W x(o)`` of the observation
    ``x = (row, col, screen)`` is trained only through an inverse model, a softmax over the five actions of
    ``U (φ(o') − φ(o)) + c``, by one step of gradient descent on its cross-entropy per transition, with weight
    decay; a forward-model table per (cell, action) predicts ``φ(o')`` and moves a share ``fm_rate`` to it.
    The reward is ``tanh`` of the mean squared forward error in feature space, read before either learns.
    The screen does not tell the action, so the encoder has no reason to keep it, and the decay removes it.
    """

    def __init__(self, world: GridWorld, n: int, settings: FamilySettings, seeds: Sequence[int]) -> None:
        super().__init__(world, n, settings, seeds)
        d = settings.icm_dim
        rngs = [np.random.default_rng([s, 2]) for s in seeds]
        self.encoder = np.stack([g.normal(0.0, 0.5, (d, 3)) for g in rngs])  # W [n, d, 3]
        self.inverse = np.stack([g.normal(0.0, 0.5, (world.n_actions, d)) for g in rngs])  # U [n, A, d]
        self.bias = np.zeros((n, world.n_actions))
        self.forward = np.zeros((n, world.n_states, world.n_actions, d))
        self.tried = np.zeros((n, world.n_states, world.n_actions), dtype=bool)
        self.last_screen = np.zeros(n)  # the screen the agent saw on arriving where it stands

    def features(self, x: np.ndarray) -> np.ndarray:
        """``φ = W x`` for every agent, ``x`` ``[n, 3]``."""
        return np.einsum("ndk,nk->nd", self.encoder, x)

    def pay(self, state: np.ndarray, action: np.ndarray, nxt: np.ndarray, screen: np.ndarray) -> np.ndarray:
        cfg = self.settings
        x = observe(self.world, state, np.zeros(self.n, dtype=np.int64))  # a step starts off the screen's noise
        if self.world.tv >= 0:
            x[:, 2] = np.where(state == self.world.tv, self.last_screen, 0.0)
        x2 = observe(self.world, nxt, screen)
        phi, phi2 = self.features(x), self.features(x2)
        # a pair's first prediction is "nothing moves" in feature space, as the forward model of eq. 2
        fresh = ~self.tried[self.idx, state, action]
        predicted = np.where(fresh[:, None], phi, self.forward[self.idx, state, action])
        r = np.tanh(_error(predicted, phi2))
        self.forward[self.idx, state, action] = predicted + cfg.fm_rate * (phi2 - predicted)
        self.tried[self.idx, state, action] = True
        # the inverse model and the encoder: one step on the cross-entropy of the action taken
        delta, dx = phi2 - phi, x2 - x
        logits = np.einsum("nad,nd->na", self.inverse, delta) + self.bias
        p = np.exp(logits - logits.max(axis=1, keepdims=True))
        p /= p.sum(axis=1, keepdims=True)
        g = p
        g[self.idx, action] -= 1.0  # dL/dlogits
        grad_u = np.einsum("na,nd->nad", g, delta)
        grad_w = np.einsum("nd,nk->ndk", np.einsum("nad,na->nd", self.inverse, g), dx)
        self.inverse -= cfg.icm_rate * (grad_u + cfg.icm_decay * self.inverse)
        self.encoder -= cfg.icm_rate * (grad_w + cfg.icm_decay * self.encoder)
        self.bias -= cfg.icm_rate * g
        self.last_screen = x2[:, 2]
        return r


class Empowerment(Family):
    """The next cell's :func:`empowerment_map` (``empowerment_steps`` steps), divided by its largest value."""

    def __init__(self, world: GridWorld, n: int, settings: FamilySettings, seeds: Sequence[int]) -> None:
        super().__init__(world, n, settings, seeds)
        emp = empowerment_map(world, settings.empowerment_steps)
        self.value = emp / emp.max()

    def pay(self, state: np.ndarray, action: np.ndarray, nxt: np.ndarray, screen: np.ndarray) -> np.ndarray:
        return self.value[nxt]


_CLASSES: dict[str, type[Family]] = {
    "none": Family,
    "count": Count,
    "pseudo_count": PseudoCount,
    "rnd": RND,
    "error": ForwardModel,
    "icm": ICM,
    "surprisal": Surprisal,
    "surprise": Surprise,
    "gate": Gate,
    "bayesian_surprise": BayesianSurprise,
    "information_gain": InformationGain,
    "learning_progress": LearningProgress,
    "empowerment": Empowerment,
}


def make_family(
    name: str | type[Family], world: GridWorld, seeds: Sequence[int], settings: FamilySettings | None = None
) -> Family:
    """The reward of family ``name`` (one of :data:`FAMILIES`, or a subclass of :class:`Family` of one's own)
    for one agent per seed, its models fresh.

    Raises ``ValueError`` naming the known families for any other name.
    """
    if isinstance(name, type) and issubclass(name, Family):
        cls = name
    elif isinstance(name, str) and name in _CLASSES:
        cls = _CLASSES[name]
    else:
        raise ValueError(f"unknown family {name!r}; known families: {', '.join(FAMILIES)}, or a Family subclass")
    seed_list = tuple(seeds)
    return cls(world, len(seed_list), settings or FamilySettings(), seed_list)


# --- the base learner ---------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class FamilyRun(CellVisits):
    """The record of :func:`explore_family`: one row per seed.

    Attributes
    ----------
    world, family, seeds, settings
        What ran.
    cells
        ``[seeds, steps]`` the cell each step ended in.
    coverage
        ``[seeds, steps]`` the share of the free cells visited so far (the start counts) after each step.
    intrinsic
        ``[seeds, steps]`` the reward paid for each step.
    """

    world: GridWorld
    family: str
    seeds: tuple[int, ...]
    settings: FamilySettings
    cells: np.ndarray = field(repr=False)
    coverage: np.ndarray = field(repr=False)
    intrinsic: np.ndarray = field(repr=False)


def explore_family(
    world: GridWorld | str,
    family: str | type[Family],
    seeds: Sequence[int] | int,
    settings: FamilySettings | None = None,
) -> FamilyRun:
    """Run the model-based learner of this module driven by ``family``'s reward alone, one agent per seed.

    ``world`` is a :class:`minimm.toy.GridWorld` or a name of :func:`minimm.toy.make_world`; ``family`` a
    name of :data:`FAMILIES` or a :class:`Family` subclass; ``seeds`` a sequence of seeds or a count. Raises ``ValueError`` for an unknown world or family, or no seeds.
    """
    w = make_world(world) if isinstance(world, str) else world
    cfg = settings or FamilySettings()
    seed_list = seed_tuple(seeds, "explore_family")
    pay = make_family(family, w, seed_list, cfg)
    n, steps, n_actions = len(seed_list), cfg.steps, w.n_actions
    draws = [np.random.default_rng(s) for s in seed_list]
    u_explore = np.stack([g.random(steps) for g in draws])
    random_action = np.stack([g.integers(0, n_actions, steps) for g in draws])
    tie_break = np.stack([g.random((steps, n_actions)) for g in draws])
    screens = np.stack([g.integers(0, w.channels, steps) for g in draws])

    idx = np.arange(n)
    # the planner's tables are [seeds, actions, cells], so that the maximum over actions is over a middle axis
    r_hat = np.zeros((n, n_actions, w.n_states))
    tried = np.zeros((n, n_actions, w.n_states), dtype=bool)
    successor = np.ascontiguousarray(w.next_cell.T)  # [A, S]
    v = np.zeros((n, w.n_states))
    state = np.full(n, w.start)
    visited = np.zeros((n, w.n_states), dtype=bool)
    visited[:, w.start] = True
    covered = np.ones(n)
    n_free = int(w.free.sum())
    cells = np.empty((n, steps), dtype=np.int64)
    coverage = np.empty((n, steps))
    intrinsic = np.empty((n, steps))
    for t in range(steps):
        here = (idx[:, None], np.arange(n_actions)[None, :], state[:, None])
        values = np.where(tried[here], r_hat[here] + cfg.gamma * v[idx[:, None], w.next_cell[state]], cfg.untried)
        best = values == values.max(axis=1, keepdims=True)
        greedy = np.argmax(np.where(best, tie_break[:, t], -1.0), axis=1)
        action = np.where(u_explore[:, t] < cfg.epsilon, random_action[:, t], greedy)
        nxt = w.next_cell[state, action]
        r = pay.pay(state, action, nxt, screens[:, t])
        old = r_hat[idx, action, state]
        first = ~tried[idx, action, state]
        r_hat[idx, action, state] = np.where(first, r, old + cfg.reward_rate * (r - old))
        tried[idx, action, state] = True
        for _ in range(cfg.sweeps):
            v = np.where(tried, r_hat + cfg.gamma * v[:, successor], cfg.untried).max(axis=1)
        covered += ~visited[idx, nxt]
        visited[idx, nxt] = True
        cells[:, t], coverage[:, t], intrinsic[:, t] = nxt, covered / n_free, r
        state = np.full(n, w.start) if (t + 1) % cfg.episode_length == 0 else nxt
    name = family if isinstance(family, str) else family.__name__
    return FamilyRun(
        world=w, family=name, seeds=seed_list, settings=cfg, cells=cells, coverage=coverage, intrinsic=intrinsic
    )


# --- the side-by-side table ------------------------------------------------------------------------------


#: An interval of the mean of one value per seed: ``values -> (low, high)``.
Interval = Callable[[np.ndarray], tuple[float, float]]


def _mean_ci(values: np.ndarray, digits: int, interval: Interval) -> str:
    low, high = interval(values)
    return f"{values.mean():.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]"


def family_summary(plain: FamilyRun, tv: FamilyRun) -> dict[str, np.ndarray]:
    """One family's per-seed measures, without and with the TV (paired by seed): ``coverage`` and
    ``coverage_tv`` at the last step, ``goal`` and ``goal_tv`` the first step at the goal (the run's length
    where it never got there, so their means are lower bounds), and ``tv_share``."""
    if plain.family != tv.family or plain.seeds != tv.seeds:
        raise ValueError("family_summary: the two runs must be of one family on the same seeds")

    def goal(run: FamilyRun) -> np.ndarray:
        step = run.goal_step()
        return np.where(step > 0, step, run.settings.steps).astype(float)

    return {
        "coverage": plain.coverage[:, -1],
        "coverage_tv": tv.coverage[:, -1],
        "goal": goal(plain),
        "goal_tv": goal(tv),
        "tv_share": tv.tv_share(),
    }


def family_table(runs: dict[tuple[str, str], FamilyRun], interval: Interval, families: Sequence[str] = FAMILIES) -> str:
    """Chapter 9's table: for each family, coverage and time to the goal without and with the TV, the
    paired change of coverage, and the share of steps on the TV; each a mean over seeds with its
    ``interval`` (chapter 9 passes :func:`minimm.analysis.statistics.bootstrap_ci`, the 95 % percentile
    bootstrap; the toy layer does not import the analysis). ``runs`` maps ``(world, family)`` to a run,
    the worlds ``"rooms"`` and ``"rooms_tv"``."""
    steps = runs["rooms", families[0]].settings.steps
    lines = [
        f"| family | coverage at step {steps} | with the TV | change from the TV | steps to the goal | "
        "with the TV | share of steps on the TV |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name in families:
        m = family_summary(runs["rooms", name], runs["rooms_tv", name])
        lines.append(
            f"| {name} | {_mean_ci(m['coverage'], 2, interval)} | {_mean_ci(m['coverage_tv'], 2, interval)} | "
            f"{_mean_ci(m['coverage_tv'] - m['coverage'], 2, interval)} | {_mean_ci(m['goal'], 0, interval)} | "
            f"{_mean_ci(m['goal_tv'], 0, interval)} | {_mean_ci(m['tv_share'], 3, interval)} |"
        )
    return "\n".join(lines)
