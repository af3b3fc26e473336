"""A toy world for the RL bridge and for exploration: a small gridworld and tabular agents, NumPy only.

Chapter 3 derives value functions, the Bellman equations, TD(0) and Q-learning on it, up to the target of
DDPG (chapter 5). Chapter 4 drives tabular Q-learning agents with the paper's intrinsic rewards (the
prediction error of eq. 2, predictive surprise of eq. 5, the gate of eq. 7) and with two relatives, a
count-based bonus and surprisal, with and without a noisy TV; 50 seeds take seconds.

The paper's formulas are here in NumPy (:func:`prediction_error`, :func:`surprise_reward`,
:func:`gated_reward`), with the same arguments and the same arithmetic as the torch functions of
:mod:`minimm.paper.formulas`; ``tests/test_toy.py`` holds the two equal on fixed inputs.

The world is a grid of cells drawn as text: ``.`` a free cell, ``#`` a wall, ``S`` the start, ``G`` the goal
(reward 1 on arrival, and the episode ends), ``T`` the noisy TV. A state is a cell's index ``row * width +
col``. Five actions: up, right, down, left, stay; a move into a wall or off the grid stays put. What the
agent observes after a step is ``(row, col, screen)``: the TV cell shows a screen value drawn afresh at
every step, uniformly from ``channels`` values in [0, 1], and every other cell shows 0. So the next
observation of a step that ends on the TV can never be predicted, whatever a forward model learns.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from minimm.paper.facts import SURPRISE_FLOOR

#: The moves of the five actions as (row change, column change).
ACTIONS: tuple[tuple[int, int], ...] = ((-1, 0), (0, 1), (1, 0), (0, -1), (0, 0))
#: The actions' names, in the order of :data:`ACTIONS`.
ACTION_NAMES: tuple[str, ...] = ("up", "right", "down", "left", "stay")


# Four rooms joined by four doorways; start top left, goal bottom right.
_FOUR_ROOMS: tuple[str, ...] = (
    "S....#.....",
    ".....#.....",
    "...........",
    ".....#.....",
    ".....#.....",
    "##.#####.##",
    ".....#.....",
    ".....#.....",
    "...........",
    ".....#.....",
    ".....#....G",
)

#: The worlds :func:`make_world` knows, as rows of text (row 0 is the top).
LAYOUTS: dict[str, tuple[str, ...]] = {
    # five cells in a row, the goal at the right end: small enough to solve by hand (chapter 3)
    "corridor": ("S...G",),
    "rooms": _FOUR_ROOMS,
    # the same four rooms with a noisy TV in the first room, four steps from the start
    "rooms_tv": (_FOUR_ROOMS[0], "...T.#.....", *_FOUR_ROOMS[2:]),
}

#: The intrinsic rewards :func:`explore` can pay (chapter 4).
REWARDS: tuple[str, ...] = ("none", "error", "surprise", "gate", "count", "surprisal")


# --- the world ------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class GridWorld:
    """A gridworld built by :func:`make_world` or :func:`world_from_layout`. Introduced in chapter 3.

    Attributes
    ----------
    name, layout
        The world's name and its rows of text.
    channels
        How many screen values the noisy TV shows (used only where the layout has a ``T``).
    start, goal, tv
        Cell indices of the start, the goal and the TV; ``goal`` and ``tv`` are ``-1`` where the layout
        has none.
    free
        ``[n_states]`` bool, the cells that are not walls.
    next_cell
        ``[n_states, n_actions]`` int, the cell each action leads to (the dynamics of the cell are
        deterministic; only the TV's screen is random).
    """

    name: str
    layout: tuple[str, ...]
    channels: int
    start: int
    goal: int
    tv: int
    free: np.ndarray = field(repr=False)
    next_cell: np.ndarray = field(repr=False)

    @property
    def height(self) -> int:
        """Rows of the grid."""
        return len(self.layout)

    @property
    def width(self) -> int:
        """Columns of the grid."""
        return len(self.layout[0])

    @property
    def n_states(self) -> int:
        """Cells of the grid, walls included (a wall cell is never entered)."""
        return self.height * self.width

    @property
    def n_actions(self) -> int:
        """The five actions of :data:`ACTIONS`."""
        return len(ACTIONS)

    @property
    def n_observations(self) -> int:
        """Distinct observations: one per cell, and one per screen value on the TV (see :func:`observation_id`)."""
        return self.n_states + (self.channels if self.tv >= 0 else 0)

    def cell(self, row: int, col: int) -> int:
        """The index of the cell at ``(row, col)``."""
        if not (0 <= row < self.height and 0 <= col < self.width):
            raise ValueError(f"cell ({row}, {col}) is outside the {self.height} x {self.width} world {self.name!r}")
        return row * self.width + col

    def coords(self, cells: np.ndarray | int) -> tuple[np.ndarray, np.ndarray]:
        """``(row, col)`` of each cell index."""
        c = np.asarray(cells)
        return c // self.width, c % self.width


def world_from_layout(layout: Sequence[str], name: str = "custom", channels: int = 8) -> GridWorld:
    """A :class:`GridWorld` from rows of text (``.`` free, ``#`` wall, ``S`` start, ``G`` goal, ``T`` TV).

    Raises ``ValueError`` naming the problem: rows of different lengths, an unknown character, no start
    or more than one start, more than one goal or TV, or fewer than 2 TV channels.
    """
    rows = tuple(layout)
    if not rows or not rows[0]:
        raise ValueError(f"world {name!r}: the layout is empty")
    widths = sorted({len(r) for r in rows})
    if len(widths) > 1:
        raise ValueError(f"world {name!r}: the rows have different lengths {widths}; a grid needs equal rows")
    unknown = sorted(set("".join(rows)) - set(".#SGT"))
    if unknown:
        raise ValueError(f"world {name!r}: unknown characters {unknown} in the layout; use . # S G T")
    if channels < 2:
        raise ValueError(f"world {name!r}: the TV needs at least 2 channels, got {channels}")
    flat = "".join(rows)
    for mark, what, needed in (("S", "start", True), ("G", "goal", False), ("T", "TV", False)):
        n = flat.count(mark)
        if n > 1 or (needed and n == 0):
            raise ValueError(
                f"world {name!r}: the layout has {n} cells marked {mark!r} ({what}); "
                f"it needs {'exactly' if needed else 'at most'} one"
            )
    height, width = len(rows), len(rows[0])
    free = np.array([ch != "#" for ch in flat])
    next_cell = np.empty((height * width, len(ACTIONS)), dtype=np.int64)
    for s in range(height * width):
        row, col = divmod(s, width)
        for a, (dr, dc) in enumerate(ACTIONS):
            r2, c2 = row + dr, col + dc
            inside = 0 <= r2 < height and 0 <= c2 < width
            next_cell[s, a] = r2 * width + c2 if inside and free[r2 * width + c2] and free[s] else s
    return GridWorld(
        name=name,
        layout=rows,
        channels=int(channels),
        start=flat.index("S"),
        goal=flat.find("G"),
        tv=flat.find("T"),
        free=free,
        next_cell=next_cell,
    )


def make_world(name: str, channels: int = 8) -> GridWorld:
    """The world ``name`` of :data:`LAYOUTS`: ``"corridor"``, ``"rooms"`` or ``"rooms_tv"``.

    Raises ``ValueError`` naming the known worlds for any other name.
    """
    if name not in LAYOUTS:
        raise ValueError(f"unknown world {name!r}; known worlds: {', '.join(LAYOUTS)}")
    return world_from_layout(LAYOUTS[name], name, channels)


def _world(world: GridWorld | str) -> GridWorld:
    return make_world(world) if isinstance(world, str) else world


def observe(world: GridWorld, cells: np.ndarray, screens: np.ndarray) -> np.ndarray:
    """The observation ``(row, col, screen)`` of each cell, shape ``cells.shape + (3,)``.

    ``screens`` holds a channel index in ``0 .. channels - 1`` per cell; it shows as ``channel / (channels
    - 1)`` on the TV cell and as 0 everywhere else. Rows and columns are in cell units, so a move changes
    one coordinate by 1. Introduced in chapter 4.
    """
    cells = np.asarray(cells)
    row, col = world.coords(cells)
    on_tv = cells == world.tv
    screen = np.where(on_tv, np.asarray(screens) / (world.channels - 1), 0.0)
    return np.stack([row.astype(float), col.astype(float), screen], axis=-1)


def observation_id(world: GridWorld, cells: np.ndarray, screens: np.ndarray) -> np.ndarray:
    """Each observation as an integer: the cell's index, or ``n_states + channel`` on the TV.

    What a count-based bonus and a tabular transition model count (chapter 4): the TV cell is
    ``channels`` different observations.
    """
    cells = np.asarray(cells)
    return np.where(cells == world.tv, world.n_states + np.asarray(screens), cells)


# --- the paper's formulas, in NumPy ---------------------------------------------------------------------


def _reject_nan(function: str, **arrays: np.ndarray) -> None:
    for name, x in arrays.items():
        if np.isnan(x).any():
            raise ValueError(f"{function}: {name} holds NaN at {np.argwhere(np.isnan(x))[:3].tolist()}")


def prediction_error(predicted: np.ndarray, actual: np.ndarray) -> np.ndarray:
    """Eq. 2, ``e = (1/n) ||s' - ŝ'||²``: the mean over the last axis of the squared difference.

    The NumPy twin of :func:`minimm.paper.formulas.prediction_error`. Raises ``ValueError`` if the shapes
    differ or an input holds NaN.
    """
    p, a = np.asarray(predicted, dtype=float), np.asarray(actual, dtype=float)
    if p.shape != a.shape:
        raise ValueError(
            f"prediction_error: predicted has shape {p.shape} but actual has shape {a.shape}; "
            "they must be equal (... x state dimension)"
        )
    _reject_nan("prediction_error", predicted=p, actual=a)
    return _error(p, a)


def _error(p: np.ndarray, a: np.ndarray) -> np.ndarray:
    return ((p - a) ** 2).mean(axis=-1)


def surprise_reward(
    error: np.ndarray | float,
    estimate: np.ndarray | float,
    sigma: float = 0.01,
    threshold: str = "exceeds",
    floor: float = SURPRISE_FLOOR,
    negative_estimate: str = "signed",
) -> np.ndarray:
    """Predictive surprise, eq. 5: ``e/ẽ + ẽ/e - 2`` where ``|e - ẽ|`` exceeds ``sigma``, else 0.

    The NumPy twin of :func:`minimm.paper.formulas.surprise_reward`, with its arguments and its guards: ``e``
    and ``|ẽ|`` are floored at ``floor``, the bracket is computed as ``(d/e)·(d/ẽ)`` with ``d = |e - ẽ|``,
    each factor is capped at the square root of the largest float, and ``negative_estimate`` ("signed",
    "zero" or "clamp") says what is paid where ``ẽ ≤ 0`` (chapter 7). Raises ``ValueError`` for an unknown
    option, a floor ≤ 0 or a NaN input.
    """
    if threshold not in ("exceeds", "within"):
        raise ValueError(f"surprise_reward: threshold must be 'exceeds' or 'within', got {threshold!r}")
    if negative_estimate not in ("signed", "zero", "clamp"):
        raise ValueError(
            f"surprise_reward: negative_estimate must be 'signed', 'zero' or 'clamp', got {negative_estimate!r}"
        )
    if not floor > 0:
        raise ValueError(f"surprise_reward: floor must be > 0, got {floor}")
    e, e_hat = np.asarray(error, dtype=float), np.asarray(estimate, dtype=float)
    _reject_nan("surprise_reward", error=e, estimate=e_hat)
    return _surprise(e, e_hat, sigma, threshold, floor, negative_estimate)


def _surprise(
    e: np.ndarray,
    e_hat: np.ndarray,
    sigma: float,
    threshold: str = "exceeds",
    floor: float = SURPRISE_FLOOR,
    negative_estimate: str = "signed",
) -> np.ndarray:
    cap = np.finfo(float).max ** 0.5
    e_c = np.maximum(e, floor)
    with np.errstate(over="ignore"):  # |e - ẽ| of huge opposite-signed inputs is inf and compares correctly
        if negative_estimate == "clamp":
            e_hat_c = np.maximum(e_hat, floor)
            d = np.abs(e_c - e_hat_c)
            bracket = np.minimum(d / e_c, cap) * np.minimum(d / e_hat_c, cap)
        else:
            positive = (e_hat > 0) | ((e_hat == 0) & ~np.signbit(e_hat))  # +0.0: from above, as eq. 5
            size = np.maximum(np.abs(e_hat), floor)
            d = np.abs(e_c - size)
            first = np.minimum(np.where(positive, d / e_c, 1.0 + size / e_c), cap)
            second = np.minimum(np.where(positive, d / size, 1.0 + e_c / size), cap)
            bracket = first * second
            bracket = np.where(positive, bracket, -bracket if negative_estimate == "signed" else 0.0)
        gap = np.abs(e - e_hat)
    passes = gap > sigma if threshold == "exceeds" else gap < sigma
    return np.where(passes, bracket, 0.0)


def gated_reward(
    r_fm: np.ndarray | float, r_mc: np.ndarray | float, eps_fm: float = 1.0, eps_mc: float = 1.0
) -> np.ndarray:
    """The gate, eq. 7: ``max(tanh(r_fm)·ε_fm, tanh(r_mc)·ε_mc)``; the twin of :func:`minimm.paper.formulas.gated_reward`.

    Raises ``ValueError`` for a NaN input.
    """
    fm, mc = np.asarray(r_fm, dtype=float), np.asarray(r_mc, dtype=float)
    _reject_nan("gated_reward", r_fm=fm, r_mc=mc)
    return np.maximum(np.tanh(fm) * eps_fm, np.tanh(mc) * eps_mc)


def surprise_passes_gate(
    error: np.ndarray | float,
    estimate: np.ndarray | float,
    sigma: float = 0.01,
    negative_estimate: str = "signed",
) -> np.ndarray:
    """Where the gate of eq. 7 (``ε_fm = ε_mc = 1``) passes predictive surprise rather than the error:
    ``tanh(eq. 5) > tanh(e)``, elementwise, with eq. 5 as :func:`surprise_reward` computes it. A tie
    passes the error. Chapter 4 counts these steps on the gated agent's runs.
    """
    e = np.asarray(error, dtype=float)
    return np.tanh(surprise_reward(e, estimate, sigma, negative_estimate=negative_estimate)) > np.tanh(e)


def count_bonus(counts: np.ndarray | float) -> np.ndarray:
    """The count-based bonus ``1/sqrt(N)`` of an observation seen ``N ≥ 1`` times, this visit included.

    The bonus of MBIE-EB (Strehl and Littman) and, with pseudo-counts, of Bellemare et al. Raises
    ``ValueError`` for a count below 1 or NaN. Chapter 4.
    """
    n = np.asarray(counts, dtype=float)
    _reject_nan("count_bonus", counts=n)
    if (n < 1).any():
        raise ValueError(f"count_bonus: counts must be >= 1 (this visit included), got a minimum of {n.min()}")
    return 1.0 / np.sqrt(n)


def surprisal(
    count_next: np.ndarray | float, count_total: np.ndarray | float, n_outcomes: int, prior: float = 0.1
) -> np.ndarray:
    """Surprisal (Achiam and Sastry), ``-log P̂(s' | s, a)``, under a tabular model with additive smoothing.

    ``P̂(s' | s, a) = (N(s, a, s') + prior) / (N(s, a) + prior · n_outcomes)``, from the counts *before*
    this transition: ``count_next`` is ``N(s, a, s')`` and ``count_total`` is ``N(s, a)``. A never-tried
    pair pays ``log(n_outcomes)``; a deterministic transition's surprisal falls to 0 as it repeats, a
    random one's stays near the entropy of its outcomes. Raises ``ValueError`` for negative counts, a
    ``count_next`` above ``count_total``, ``prior ≤ 0``, ``n_outcomes < 1`` or NaN. Chapter 4.
    """
    c, total = np.asarray(count_next, dtype=float), np.asarray(count_total, dtype=float)
    _reject_nan("surprisal", count_next=c, count_total=total)
    if not prior > 0 or n_outcomes < 1:
        raise ValueError(f"surprisal: prior must be > 0 and n_outcomes >= 1, got {prior} and {n_outcomes}")
    if (c < 0).any() or (c > total).any():
        raise ValueError("surprisal: counts must satisfy 0 <= count_next <= count_total")
    return _surprisal(c, total, n_outcomes, prior)


def _surprisal(c: np.ndarray, total: np.ndarray, n_outcomes: int, prior: float) -> np.ndarray:
    return -np.log((c + prior) / (total + prior * n_outcomes))


# --- exploration ----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ExplorationSettings:
    """What an exploration run of :func:`explore` uses. Introduced in chapter 4.

    Attributes
    ----------
    steps, episode_length
        Steps of the run, and of each episode (the agent returns to the start after each; the target
        bootstraps through that time limit, as the end of an episode by time is no end of the world).
    gamma, learning_rate, epsilon
        Q-learning's discount, step size, and the probability of a uniformly random action.
    fm_rate, mc_rate, mc_init
        The tabular forward model's and meta-critic's step sizes, and the meta-critic's estimate before
        its first update (above 0: a zero estimate is eq. 5's undefined case, chapter 7).
    sigma
        The threshold of eq. 5.
    prior
        The additive smoothing of the surprisal model (:func:`surprisal`).
    optimism
        Every action value before the first update. 0 (the default) values an untried action like a
        familiar one that pays nothing; ``1 / (1 - gamma)``, the return of a reward of 1 at every step,
        is optimistic initialisation: an untried action looks at least as good as most tried ones.
    """

    steps: int = 3000
    episode_length: int = 100
    gamma: float = 0.95
    learning_rate: float = 0.5
    epsilon: float = 0.05
    fm_rate: float = 0.5
    mc_rate: float = 0.5
    mc_init: float = 1e-3
    sigma: float = 0.01
    prior: float = 0.1
    optimism: float = 0.0

    def __post_init__(self) -> None:
        for name in (
            "gamma",
            "learning_rate",
            "epsilon",
            "fm_rate",
            "mc_rate",
            "mc_init",
            "sigma",
            "prior",
            "optimism",
        ):
            if math.isnan(getattr(self, name)):
                raise ValueError(f"ExplorationSettings: {name} is NaN")
        if self.steps < 1 or self.episode_length < 1:
            raise ValueError(
                f"ExplorationSettings: steps and episode_length must be >= 1, got {self.steps} "
                f"and {self.episode_length}"
            )
        if not 0.0 <= self.gamma < 1.0:
            raise ValueError(f"ExplorationSettings: gamma must be in [0, 1), got {self.gamma}")
        for name in ("learning_rate", "fm_rate", "mc_rate"):
            if not 0.0 < getattr(self, name) <= 1.0:
                raise ValueError(f"ExplorationSettings: {name} must be in (0, 1], got {getattr(self, name)}")
        if not 0.0 <= self.epsilon <= 1.0:
            raise ValueError(f"ExplorationSettings: epsilon must be in [0, 1], got {self.epsilon}")
        if self.sigma < 0 or self.prior <= 0:
            raise ValueError(
                f"ExplorationSettings: sigma must be >= 0 and prior > 0, got {self.sigma} and {self.prior}"
            )


class CellVisits:
    """What a record of the cell each step ended in (``cells [seeds, steps]`` in ``world``) says about the TV
    and the goal: read the same way from :class:`ExplorationRun` and :class:`minimm.toy_families.FamilyRun`."""

    world: GridWorld
    cells: np.ndarray

    def tv_share(self) -> np.ndarray:
        """``[seeds]`` the share of steps that ended on the TV (0 in a world without one)."""
        return (self.cells == self.world.tv).mean(axis=1)

    def goal_step(self) -> np.ndarray:
        """``[seeds]`` the first step (counted from 1) that reached the goal cell, ``-1`` where none did."""
        hit = self.cells == self.world.goal
        return np.where(hit.any(axis=1), hit.argmax(axis=1) + 1, -1)


def seed_tuple(seeds: Sequence[int] | int, caller: str) -> tuple[int, ...]:
    """``seeds`` as a tuple (an int n: 0..n-1); ValueError, naming ``caller``, for none or a repeated one."""
    out = tuple(range(seeds)) if isinstance(seeds, int) else tuple(int(s) for s in seeds)
    if not out:
        raise ValueError(f"{caller}: no seeds given")
    if len(set(out)) != len(out):
        raise ValueError(f"{caller}: seeds repeat: {sorted(s for s in set(out) if out.count(s) > 1)}")
    return out


@dataclass(frozen=True, eq=False)
class ExplorationRun(CellVisits):
    """The record of :func:`explore`: one row per seed. Introduced in chapter 4.

    Attributes
    ----------
    world, reward, seeds, settings
        What ran.
    cells
        ``[seeds, steps]`` the cell each step ended in.
    coverage
        ``[seeds, steps]`` the share of the world's free cells visited so far (the start counts) after each step.
    intrinsic
        ``[seeds, steps]`` the intrinsic reward paid for each step.
    error, estimate
        ``[seeds, steps]`` the forward model's error ``e`` (eq. 2) and the meta-critic's estimate ``ẽ``
        before each step's update; NaN for the rewards that train no such model.
    """

    world: GridWorld
    reward: str
    seeds: tuple[int, ...]
    settings: ExplorationSettings
    cells: np.ndarray = field(repr=False)
    coverage: np.ndarray = field(repr=False)
    intrinsic: np.ndarray = field(repr=False)
    error: np.ndarray = field(repr=False)
    estimate: np.ndarray = field(repr=False)


def explore(
    world: GridWorld | str, reward: str, seeds: Sequence[int] | int, settings: ExplorationSettings | None = None
) -> ExplorationRun:
    """Run tabular Q-learning driven by the intrinsic reward ``reward`` alone, one agent per seed.

    ``reward`` is one of :data:`REWARDS`: ``"none"`` (the table stays at 0, so the agent walks at random),
    ``"error"`` (``tanh(e)``, eq. 2-3), ``"surprise"`` (``tanh`` of eq. 5), ``"gate"`` (eq. 7), ``"count"``
    (:func:`count_bonus` of the next observation) or ``"surprisal"`` (:func:`surprisal` of the next
    observation, divided by ``log(n_observations)``, the surprisal of an untried pair, so that an untried
    pair pays 1 as under the count bonus; an outcome that a tried pair has never produced pays more). The forward model is a table of predicted next observations per (cell, action),
    starting at "nothing moves" and moved a share ``fm_rate`` towards each observed outcome; the
    meta-critic is a table of predicted errors, moved a share ``mc_rate`` towards each error. Both are
    read before they learn from the step they pay for. Ties between equally valued actions are broken
    at random. Each seed draws all its random numbers from ``numpy.random.default_rng(seed)`` before
    the run, the same numbers for every world and reward (and every setting), so a seed's run does not depend on the other
    seeds of the call, and two rewards or two worlds meet the same random numbers (paired runs).
    ``seeds`` is a sequence of seeds or a count (``range(seeds)``).

    Raises ``ValueError`` for an unknown world or reward, or no seeds.
    """
    w = _world(world)
    if reward not in REWARDS:
        raise ValueError(f"explore: unknown reward {reward!r}; known rewards: {', '.join(REWARDS)}")
    cfg = settings or ExplorationSettings()
    seed_list = seed_tuple(seeds, "explore")
    n, steps, n_actions = len(seed_list), cfg.steps, w.n_actions
    draws = [np.random.default_rng(s) for s in seed_list]
    u_explore = np.stack([g.random(steps) for g in draws])
    random_action = np.stack([g.integers(0, n_actions, steps) for g in draws])
    tie_break = np.stack([g.random((steps, n_actions)) for g in draws])
    screens = np.stack([g.integers(0, w.channels, steps) for g in draws])

    idx = np.arange(n)
    q = np.full((n, w.n_states, n_actions), cfg.optimism)
    state = np.full(n, w.start)
    visited = np.zeros((n, w.n_states), dtype=bool)
    visited[:, w.start] = True
    covered = np.ones(n)
    n_free = int(w.free.sum())
    cells = np.empty((n, steps), dtype=np.int64)
    coverage = np.empty((n, steps))
    intrinsic = np.zeros((n, steps))
    error = np.full((n, steps), np.nan)
    estimate = np.full((n, steps), np.nan)

    model = reward in ("error", "surprise", "gate")
    if model:
        all_cells = np.arange(w.n_states)
        here = observe(w, all_cells, np.zeros(w.n_states, dtype=np.int64))  # [S, 3] "nothing moves"
        forward = np.broadcast_to(here[None, :, None, :], (n, w.n_states, n_actions, 3)).copy()
        meta = np.full((n, w.n_states, n_actions), cfg.mc_init)
    if reward == "count":
        seen = np.zeros((n, w.n_observations))
    if reward == "surprisal":
        transitions = np.zeros((n, w.n_states, n_actions, w.n_observations), dtype=np.int32)
        tried = np.zeros((n, w.n_states, n_actions))

    for t in range(steps):
        values = q[idx, state]  # [N, A]
        best = values == values.max(axis=1, keepdims=True)
        greedy = np.argmax(np.where(best, tie_break[:, t], -1.0), axis=1)  # a random one of the best
        action = np.where(u_explore[:, t] < cfg.epsilon, random_action[:, t], greedy)
        nxt = w.next_cell[state, action]
        screen = screens[:, t]
        if reward == "none":
            r = np.zeros(n)
        elif model:
            obs = observe(w, nxt, screen)  # [N, 3]
            predicted = forward[idx, state, action]
            e = _error(predicted, obs)  # eq. 2
            e_hat = meta[idx, state, action]  # eq. 4
            forward[idx, state, action] = predicted + cfg.fm_rate * (obs - predicted)
            meta[idx, state, action] = e_hat + cfg.mc_rate * (e - e_hat)  # eq. 6, one step per table entry
            error[:, t], estimate[:, t] = e, e_hat
            if reward == "error":
                r = np.tanh(e)
            else:
                s_mc = _surprise(e, e_hat, cfg.sigma)  # eq. 5
                r = np.tanh(s_mc) if reward == "surprise" else np.maximum(np.tanh(e), np.tanh(s_mc))  # eq. 7
        elif reward == "count":
            o = observation_id(w, nxt, screen)
            seen[idx, o] += 1
            r = 1.0 / np.sqrt(seen[idx, o])
        else:  # surprisal
            o = observation_id(w, nxt, screen)
            r = _surprisal(
                transitions[idx, state, action, o].astype(float), tried[idx, state, action], w.n_observations, cfg.prior
            ) / np.log(w.n_observations)
            transitions[idx, state, action, o] += 1
            tried[idx, state, action] += 1
        target = r + cfg.gamma * q[idx, nxt].max(axis=1)
        q[idx, state, action] += cfg.learning_rate * (target - q[idx, state, action])
        covered += ~visited[idx, nxt]
        visited[idx, nxt] = True
        cells[:, t] = nxt
        coverage[:, t] = covered / n_free
        intrinsic[:, t] = r
        state = np.full(n, w.start) if (t + 1) % cfg.episode_length == 0 else nxt
    return ExplorationRun(
        world=w,
        reward=reward,
        seeds=seed_list,
        settings=cfg,
        cells=cells,
        coverage=coverage,
        intrinsic=intrinsic,
        error=error,
        estimate=estimate,
    )


def coverage_curve(cells: np.ndarray, world: GridWorld) -> np.ndarray:
    """The share of ``world``'s free cells visited after each step of a trajectory ``cells`` (``[..., steps]``).

    The start counts as visited before the first step; :attr:`ExplorationRun.coverage` is this curve.
    """
    c = np.asarray(cells)
    if c.ndim < 1 or c.shape[-1] == 0:
        raise ValueError(f"coverage_curve: cells must have a steps axis, got shape {c.shape}")
    flat = c.reshape(-1, c.shape[-1])
    out = np.empty(flat.shape)
    for i, row in enumerate(flat):
        seen = np.zeros(world.n_states, dtype=bool)
        seen[world.start] = True
        first = np.zeros(len(row), dtype=bool)
        _, where = np.unique(row, return_index=True)
        first[where] = True
        first &= ~seen[row]
        out[i] = (1 + np.cumsum(first)) / world.free.sum()
    return out.reshape(c.shape)


# --- the RL bridge: a known model, exact values, TD(0) and Q-learning ------------------------------------


def transition_model(world: GridWorld | str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The world as a Markov decision process: ``(P, R, done)``. Introduced in chapter 3.

    ``P[s, a, s']`` the probability of ``s'`` after ``a`` in ``s`` (each row one 1, the dynamics of the cell
    are deterministic), ``R[s, a]`` the reward (1 for arriving at the goal, else 0) and ``done[s, a]``
    whether that step ends the episode (it arrives at the goal). The goal and the walls are no states to
    act from: their rows of ``P`` and ``R`` are 0, so every value there is 0. The TV's screen is not part
    of the state (it never changes where the agent goes).
    """
    w = _world(world)
    s_all = np.arange(w.n_states)
    acting = w.free & (s_all != w.goal)
    p = np.zeros((w.n_states, w.n_actions, w.n_states))
    for a in range(w.n_actions):
        p[s_all[acting], a, w.next_cell[acting, a]] = 1.0
    done = acting[:, None] & (w.next_cell == w.goal)
    return p, done.astype(float), done


def _check_gamma(gamma: float, function: str) -> None:
    if not 0.0 <= gamma < 1.0:
        raise ValueError(f"{function}: gamma must be in [0, 1), got {gamma}")


def _check_policy(policy: np.ndarray, p: np.ndarray, function: str) -> np.ndarray:
    pi = np.asarray(policy, dtype=float)
    if pi.shape != p.shape[:2]:
        raise ValueError(f"{function}: policy has shape {pi.shape}, expected (n_states, n_actions) = {p.shape[:2]}")
    _reject_nan(function, policy=pi)
    if (pi < 0).any() or not np.allclose(pi.sum(axis=1), 1.0):
        raise ValueError(f"{function}: each row of the policy must be a probability distribution over actions")
    return pi


def uniform_policy(world: GridWorld | str) -> np.ndarray:
    """``[n_states, n_actions]`` the policy that picks each action with probability 1/5."""
    w = _world(world)
    return np.full((w.n_states, w.n_actions), 1.0 / w.n_actions)


def greedy_policy(q: np.ndarray) -> np.ndarray:
    """``[n_states, n_actions]`` probability 1 on the first action of largest ``q[s, a]`` in each state."""
    qq = np.asarray(q, dtype=float)
    pi = np.zeros_like(qq)
    pi[np.arange(len(qq)), qq.argmax(axis=1)] = 1.0
    return pi


def policy_evaluation(world: GridWorld | str, policy: np.ndarray, gamma: float) -> np.ndarray:
    """``V^π`` exactly: the solution of the Bellman expectation equation ``V = r_π + γ P_π V``.

    ``r_π[s] = Σ_a π(a|s) R[s, a]`` and ``P_π[s, s'] = Σ_a π(a|s) P[s, a, s']``; solved as the linear
    system ``(I - γ P_π) V = r_π``. Returns ``[n_states]``. Raises ``ValueError`` for a policy of the wrong
    shape or not a distribution, or ``gamma`` outside [0, 1). Chapter 3.
    """
    _check_gamma(gamma, "policy_evaluation")
    p, r, _ = transition_model(world)
    pi = _check_policy(policy, p, "policy_evaluation")
    r_pi = (pi * r).sum(axis=1)
    p_pi = np.einsum("sa,sat->st", pi, p)
    return np.linalg.solve(np.eye(len(r_pi)) - gamma * p_pi, r_pi)


def action_values(world: GridWorld | str, v: np.ndarray, gamma: float) -> np.ndarray:
    """``Q[s, a] = R[s, a] + γ Σ_s' P[s, a, s'] V[s']``: the one-step look-ahead from state values. Chapter 3."""
    _check_gamma(gamma, "action_values")
    p, r, _ = transition_model(world)
    vv = np.asarray(v, dtype=float)
    if vv.shape != (p.shape[0],):
        raise ValueError(f"action_values: v has shape {vv.shape}, expected ({p.shape[0]},)")
    return r + gamma * p @ vv


def value_iteration(
    world: GridWorld | str, gamma: float, tol: float = 1e-12, max_sweeps: int = 10_000
) -> tuple[np.ndarray, int]:
    """``(Q*, sweeps)``: the Bellman optimality equation ``Q(s, a) = R + γ Σ P max_a' Q(s', a')`` iterated
    from ``Q = 0`` until no entry moves by more than ``tol``. Chapter 3.

    Raises ``ValueError`` for ``gamma`` outside [0, 1), and ``RuntimeError`` if ``max_sweeps`` do not reach ``tol``.
    """
    _check_gamma(gamma, "value_iteration")
    p, r, _ = transition_model(world)
    q = np.zeros_like(r)
    for sweep in range(1, max_sweeps + 1):
        q_new = r + gamma * p @ q.max(axis=1)
        if np.abs(q_new - q).max() <= tol:
            return q_new, sweep
        q = q_new
    raise RuntimeError(f"value_iteration: no convergence to {tol} in {max_sweeps} sweeps")


def q_learning_target(
    reward: np.ndarray | float, done: np.ndarray | float, next_q: np.ndarray, gamma: float
) -> np.ndarray:
    """The Q-learning target ``y = r + γ (1 - d) max_a' Q(s', a')``; ``next_q`` is ``[..., n_actions]``.

    DDPG's target (chapter 5, D1) is the same with the maximum replaced by the target actor's action,
    ``Q'(s', π'(s'))``. Raises ``ValueError`` for NaN or ``gamma`` outside [0, 1). Chapter 3.
    """
    _check_gamma(gamma, "q_learning_target")
    r, d, nq = (np.asarray(x, dtype=float) for x in (reward, done, next_q))
    _reject_nan("q_learning_target", reward=r, done=d, next_q=nq)
    return r + gamma * (1.0 - d) * nq.max(axis=-1)


def _random_start(w: GridWorld, rng: np.random.Generator) -> int:
    starts = np.flatnonzero(w.free & (np.arange(w.n_states) != w.goal))
    return int(starts[rng.integers(len(starts))])


def td0(
    world: GridWorld | str,
    policy: np.ndarray,
    gamma: float,
    episodes: int,
    learning_rate: float = 0.1,
    seed: int = 0,
    episode_length: int = 100,
) -> np.ndarray:
    """TD(0) estimate of ``V^π``, ``V(s) ← V(s) + α [r + γ (1 - d) V(s') - V(s)]``, from ``V = 0``. Chapter 3.

    Each episode starts at a free cell drawn uniformly (not the goal) and runs until the goal or
    ``episode_length`` steps (a time limit: the last step still bootstraps). Returns ``[n_states]``.
    """
    w = _world(world)
    _check_gamma(gamma, "td0")
    p, r, done = transition_model(w)
    pi = _check_policy(policy, p, "td0")
    rng = np.random.default_rng(seed)
    v = np.zeros(w.n_states)
    for _ in range(episodes):
        s = _random_start(w, rng)
        for _ in range(episode_length):
            a = int(rng.choice(w.n_actions, p=pi[s]))
            s2 = int(w.next_cell[s, a])
            v[s] += learning_rate * (r[s, a] + gamma * (1.0 - done[s, a]) * v[s2] - v[s])
            if done[s, a]:
                break
            s = s2
    return v


def q_learning(
    world: GridWorld | str,
    gamma: float,
    episodes: int,
    learning_rate: float = 0.5,
    epsilon: float = 0.1,
    seed: int = 0,
    episode_length: int = 100,
) -> np.ndarray:
    """Q-learning, ``Q(s, a) ← Q(s, a) + α [y - Q(s, a)]`` with the target of :func:`q_learning_target`.

    ε-greedy on the current table (ties broken at random), random starts as in :func:`td0`, from
    ``Q = 0``. Returns ``[n_states, n_actions]``. Chapter 3.
    """
    w = _world(world)
    _check_gamma(gamma, "q_learning")
    _, r, done = transition_model(w)
    rng = np.random.default_rng(seed)
    q = np.zeros((w.n_states, w.n_actions))
    for _ in range(episodes):
        s = _random_start(w, rng)
        for _ in range(episode_length):
            if rng.random() < epsilon:
                a = int(rng.integers(w.n_actions))
            else:  # a random one of the best actions: with Q = 0 at the start, a random walk
                best = np.flatnonzero(q[s] == q[s].max())
                a = int(best[rng.integers(len(best))])
            s2 = int(w.next_cell[s, a])
            y = r[s, a] + gamma * (1.0 - done[s, a]) * q[s2].max()
            q[s, a] += learning_rate * (y - q[s, a])
            if done[s, a]:
                break
            s = s2
    return q
