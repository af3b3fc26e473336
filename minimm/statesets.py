"""The fixed set of states S_n on which the visual analysis tool evaluates an agent (paper §IV, Fig. 4).

Each member of a state set is a state *and a transition*: the forward-model error e (eq. 2) needs a next
state and an action. Two rules give them, both exact, never an invented next state:

* **Mountain Car: a grid and the actor's own step.** The states are a grid over position [-1.2, 0.6] ×
  velocity [-0.07, 0.07] (20 × 20 by default, as the paper). At snapshot time each grid state is stepped
  with the actor's own noise-free action by the bit-exact :class:`minimm.envs.BatchedMountainCar` (placed
  at the state with ``place()``), so e is the forward model's error on the real next state of the action
  the agent would take there. The file holds states only (``actions`` and ``next_states`` are ``None``).
* **Lunar Lander, Half Cheetah: k-means over a baseline run, and the real transition nearest each centre.**
  The authors ran k-means (2,000 clusters) over the states of a baseline training run. Here the
  transitions (s, a, s') of a short baseline run are recorded (:func:`record_transitions`, the training
  episodes ``minimm train ENV --agent baseline`` would play), the states are standardised per dimension
  (so no dimension dominates the distance by its units alone), Lunar Lander's two leg-contact flags are
  rounded, MiniBatchKMeans clusters them (seeded), and each cluster keeps the recorded transition nearest
  its centre: its state, its recorded (noisy, unclipped) action and its real next state. A transition
  nearest to two centres is kept once, so a set may have a few members fewer than clusters.

The default of :data:`DEFAULT_CLUSTERS` = 500 clusters, not the paper's 2,000: the recorded runs here are a
few dozen episodes (thousands to tens of thousands of states, where the paper had a whole training run; 40
early Lunar Lander baseline episodes are short crashes, 2,723 transitions in the committed set), and 2,000
clusters would keep nearly every recorded state; 500 keeps t-SNE to seconds, the snapshot files and the
animations small, and the scatter plots readable.

A state set is saved as ``stateset.npz`` (atomically) with its provenance: environment, rule, seed,
episodes, clusters.
"""

from __future__ import annotations

import hashlib
import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from minimm.config import ENV_NAMES, NON_IDENTITY_FIELDS, preset
from minimm.results import ResultsError, atomic_write_bytes, check_header, read_npz

FORMAT = "minimm.stateset"
FORMAT_VERSION = 1

#: File name of an experiment directory's state set (the trainer and ``minimm animate`` look for it).
STATESET_FILE = "stateset.npz"

#: Default number of k-means clusters (the paper: 2,000; see the module docstring for why fewer).
DEFAULT_CLUSTERS = 500

#: Default baseline episodes recorded for the k-means state sets.
DEFAULT_EPISODES: dict[str, int] = {"lunarlander": 40, "halfcheetah": 10}

#: Mountain Car's state space, as gymnasium bounds it.
MOUNTAIN_CAR_BOUNDS: tuple[tuple[float, float], tuple[float, float]] = ((-1.2, 0.6), (-0.07, 0.07))

#: Lunar Lander's leg-contact flags (state dimensions 6 and 7), rounded before clustering.
LUNAR_LANDER_CONTACTS: tuple[int, ...] = (6, 7)

#: Size of each environment's state and action.
DIMENSIONS: dict[str, tuple[int, int]] = {"mountaincar": (2, 1), "lunarlander": (8, 2), "halfcheetah": (26, 6)}

#: Names of the state dimensions that serve as raw axes (only Mountain Car is drawn on its own axes).
RAW_AXES: dict[str, tuple[str, str]] = {"mountaincar": ("position", "velocity")}


@dataclass
class StateSet:
    """A fixed set of n states of one environment, with their transitions where they are recorded.

    Attributes
    ----------
    env: the environment (a key of :data:`DIMENSIONS`).
    states: ``[n, obs_dim]`` float32.
    actions, next_states: ``[n, action_dim]`` and ``[n, obs_dim]`` float32 for recorded transitions, or both
        ``None``: each state is stepped with the actor's own action at snapshot time (Mountain Car only).
    provenance: how the set was made (rule, seed, episodes, clusters, ...), saved with it.
    """

    env: str
    states: np.ndarray
    actions: np.ndarray | None = None
    next_states: np.ndarray | None = None
    provenance: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.env not in DIMENSIONS:
            raise ValueError(f"state set: unknown environment {self.env!r}; expected one of {', '.join(ENV_NAMES)}")
        obs_dim, action_dim = DIMENSIONS[self.env]
        self.states = np.asarray(self.states, dtype=np.float32)
        if self.states.ndim != 2 or self.states.shape[1] != obs_dim or len(self.states) == 0:
            raise ValueError(f"state set: states have shape {self.states.shape}, expected (n >= 1, {obs_dim}) for {self.env}")
        n = len(self.states)
        if (self.actions is None) != (self.next_states is None):
            raise ValueError("state set: actions and next_states must be given together (or both None)")
        if self.actions is None:
            if self.env != "mountaincar":
                raise ValueError(f"state set: {self.env} has no exact simulator to step a state with the actor's "
                                 "action; give recorded actions and next_states")
        else:
            self.actions = np.asarray(self.actions, dtype=np.float32)
            self.next_states = np.asarray(self.next_states, dtype=np.float32)
            if self.actions.shape != (n, action_dim):
                raise ValueError(f"state set: actions have shape {self.actions.shape}, expected ({n}, {action_dim})")
            if self.next_states.shape != (n, obs_dim):
                raise ValueError(f"state set: next_states have shape {self.next_states.shape}, expected ({n}, {obs_dim})")
        for name in ("states", "actions", "next_states"):
            value = getattr(self, name)
            if value is not None and not np.isfinite(value).all():
                raise ValueError(f"state set: {name} contain NaN or inf")

    def __len__(self) -> int:
        return len(self.states)

    @property
    def rule(self) -> str:
        """``"actor-step"`` (next states from the actor's action at snapshot time) or ``"recorded"``."""
        return "actor-step" if self.actions is None else "recorded"

    def digest(self) -> str:
        """SHA-256 of the environment, states and transitions: the identity of the set."""
        h = hashlib.sha256(self.env.encode())
        for value in (self.states, self.actions, self.next_states):
            h.update(b"-" if value is None else np.ascontiguousarray(value).tobytes())
        return h.hexdigest()

    def check(self, obs_dim: int, action_dim: int) -> None:
        """Raise ValueError unless the set fits an environment with these state and action sizes."""
        if self.states.shape[1] != obs_dim or (self.actions is not None and self.actions.shape[1] != action_dim):
            got = (self.states.shape[1], None if self.actions is None else self.actions.shape[1])
            raise ValueError(f"state set of {self.env} has (state, action) sizes {got}, the environment "
                             f"has ({obs_dim}, {action_dim})")

    def to_bytes(self) -> bytes:
        meta = {"format": FORMAT, "format_version": FORMAT_VERSION, "env": self.env, "rule": self.rule,
                "provenance": self.provenance}
        arrays: dict[str, np.ndarray] = {"meta": np.array(json.dumps(meta)), "states": self.states}
        if self.actions is not None and self.next_states is not None:
            arrays.update(actions=self.actions, next_states=self.next_states)
        buffer = io.BytesIO()
        np.savez_compressed(buffer, **arrays)
        return buffer.getvalue()

    def save(self, path: Path | str) -> Path:
        """Write the set to ``path`` (a file, or a directory to hold :data:`STATESET_FILE`) atomically."""
        path = Path(path)
        if path.is_dir() or not path.suffix:
            path = path / STATESET_FILE
        atomic_write_bytes(path, self.to_bytes())
        return path


def load_stateset(path: Path | str) -> StateSet:
    """Read a state set (a file, or a directory holding :data:`STATESET_FILE`); any problem raises
    :class:`minimm.results.ResultsError` naming the file."""
    path = Path(path)
    if path.is_dir():
        path = path / STATESET_FILE
    arrays, meta = read_npz(path, "minimm state set")
    check_header(path, meta, "minimm state set", FORMAT, FORMAT_VERSION)
    try:
        return StateSet(meta["env"], arrays["states"], arrays.get("actions"), arrays.get("next_states"),
                        dict(meta.get("provenance", {})))
    except (KeyError, ValueError) as err:
        raise ResultsError(f"{path}: corrupt state set ({err})") from err


# ---------------------------------------------------------------------- Mountain Car: the grid
def mountain_car_grid(positions: int = 20, velocities: int = 20) -> StateSet:
    """A ``positions × velocities`` grid over Mountain Car's whole state space (paper: 20 × 20), ordered
    position-major (state ``k`` is position ``k // velocities``, velocity ``k % velocities``)."""
    if positions < 2 or velocities < 2:
        raise ValueError(f"the grid needs at least 2 × 2 points, got {positions} × {velocities}")
    (p_lo, p_hi), (v_lo, v_hi) = MOUNTAIN_CAR_BOUNDS
    p, v = np.meshgrid(np.linspace(p_lo, p_hi, positions), np.linspace(v_lo, v_hi, velocities), indexing="ij")
    states = np.stack([p.ravel(), v.ravel()], axis=1)
    return StateSet("mountaincar", states, provenance={
        "rule": "actor-step", "grid": [positions, velocities], "bounds": [list(b) for b in MOUNTAIN_CAR_BOUNDS]})


def mountain_car_next_states(states: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """One exact Mountain Car step from each state with its action (gymnasium's dynamics, float32).

    ``states [n, 2]``, ``actions [n, 1]`` (float32 as the agent acts; the environment clips); returns
    ``[n, 2]`` float32.
    """
    from minimm.envs import BatchedMountainCar

    states = np.asarray(states, dtype=np.float32)
    actions = np.asarray(actions)
    if states.ndim != 2 or states.shape[1] != 2 or actions.shape != (len(states), 1):
        raise ValueError(f"need states [n, 2] and actions [n, 1], got {states.shape} and {actions.shape}")
    env = BatchedMountainCar(list(range(len(states))))
    for i in range(len(states)):
        env.reset(i)  # place() needs every car in an episode; the start state is then overwritten
    env.place(states)
    next_states, _, _, _ = env.step(actions)
    env.close()
    return next_states


# ---------------------------------------------------------------------- k-means over a baseline run
@dataclass
class Transitions:
    """Recorded transitions of a training run: ``states``, ``actions``, ``next_states`` (float32), the
    external ``rewards`` and the ``episode`` (0-based) of each."""

    states: np.ndarray
    actions: np.ndarray
    next_states: np.ndarray
    rewards: np.ndarray
    episode: np.ndarray


def record_transitions(env: str, episodes: int, seed: int = 0, agent: str = "baseline",
                       progress: bool = False, **overrides: Any) -> Transitions:
    """The training transitions of ``episodes`` episodes of one agent (default: the baseline) trained
    with the environment's preset, exactly as the trainer's training episodes of that seed play them
    (same environment seed, noise and updates; the test episodes, which change nothing, are skipped).

    ``overrides`` are configuration fields (e.g. ``max_episode_steps``, ``compile``).
    """
    from minimm.agents import PopulationAgent, environment_seeds
    from minimm.envs import make_population_env
    from minimm.trainer import training_step

    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    config = preset(env, agent, seed=seed, episodes=episodes, **overrides)
    limit = {} if config.max_episode_steps is None else {"max_episode_steps": config.max_episode_steps}
    population_env = make_population_env(env, [environment_seeds(seed)[0]], **limit)
    learner = PopulationAgent([config], population_env.observation_dim, population_env.action_dim)
    idx = np.zeros(1, dtype=np.int64)
    columns: dict[str, list[np.ndarray]] = {k: [] for k in ("states", "actions", "next_states", "rewards", "episode")}
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=episodes, desc=f"recording {env} {agent}", unit="ep", dynamic_ncols=True)
    try:
        for episode in range(episodes):
            obs = population_env.reset(0)[None]
            learner.reset_noise(0)
            while True:
                step = training_step(learner, population_env, obs, idx, config.bootstrap_truncation)
                for key, value in (("states", obs), ("actions", step.action), ("next_states", step.next_obs),
                                   ("rewards", step.reward), ("episode", np.array([episode]))):
                    columns[key].append(np.asarray(value))
                obs = step.next_obs
                if step.terminated[0] or step.truncated[0]:
                    break
            if bar is not None:
                bar.update(1)
    finally:
        population_env.close()
        if bar is not None:
            bar.close()
    cat = {k: np.concatenate(v) for k, v in columns.items()}
    return Transitions(cat["states"].astype(np.float32), cat["actions"].astype(np.float32),
                       cat["next_states"].astype(np.float32), cat["rewards"].astype(np.float64),
                       cat["episode"].astype(np.int64))


def nearest_transitions(points: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """For each centre, the index of the nearest point (Euclidean; the first one on a tie), ``[k]``.

    ``points [N, d]``, ``centres [k, d]``.
    """
    points, centres = np.asarray(points, dtype=np.float64), np.asarray(centres, dtype=np.float64)
    if points.ndim != 2 or centres.ndim != 2 or points.shape[1] != centres.shape[1] or len(points) == 0:
        raise ValueError(f"need points [N, d] and centres [k, d] with N >= 1, got {points.shape} and {centres.shape}")
    best = np.empty(len(centres), dtype=np.int64)
    for start in range(0, len(centres), 256):  # blocks of centres keep the distance matrix small
        c = centres[start:start + 256]
        d2 = (c * c).sum(1)[:, None] - 2.0 * c @ points.T + (points * points).sum(1)[None, :]
        best[start:start + 256] = np.argmin(d2, axis=1)
    return best


def standardise(states: np.ndarray, reference: np.ndarray | None = None) -> np.ndarray:
    """Each dimension shifted and scaled to mean 0, std 1 over ``reference`` (default: ``states``);
    constant dimensions are only shifted."""
    ref = np.asarray(states if reference is None else reference, dtype=np.float64)
    std = ref.std(axis=0)
    return (np.asarray(states, dtype=np.float64) - ref.mean(axis=0)) / np.where(std > 0, std, 1.0)


def cluster_transitions(env: str, transitions: Transitions, clusters: int = DEFAULT_CLUSTERS, seed: int = 0,
                        provenance: dict[str, Any] | None = None) -> StateSet:
    """The k-means state set of ``transitions`` (see the module docstring): one real transition per
    cluster, the one nearest its centre, in the order of the centres; duplicates are kept once."""
    from sklearn.cluster import MiniBatchKMeans

    states = np.array(transitions.states, dtype=np.float64)
    if clusters < 1 or clusters > len(states):
        raise ValueError(f"clusters must be in [1, {len(states)}] (the recorded states), got {clusters}")
    contacts = LUNAR_LANDER_CONTACTS if env == "lunarlander" else ()
    for d in contacts:
        states[:, d] = np.round(states[:, d])
    z = standardise(states)
    kmeans = MiniBatchKMeans(n_clusters=clusters, random_state=seed, n_init=3, batch_size=4096)
    kmeans.fit(z)
    # Back in state units, the flags of each centre rounded, then standardised again for the search.
    centres = kmeans.cluster_centers_ * np.where(states.std(0) > 0, states.std(0), 1.0) + states.mean(0)
    for d in contacts:
        centres[:, d] = np.round(centres[:, d])
    nearest = nearest_transitions(z, standardise(centres, reference=states))
    _, first = np.unique(nearest, return_index=True)
    keep = nearest[np.sort(first)]
    info = {"rule": "recorded", "method": "MiniBatchKMeans over standardised states, nearest recorded transition",
            "clusters": clusters, "members": len(keep), "recorded_transitions": len(states), "seed": seed,
            "rounded_dimensions": list(contacts), **(provenance or {})}
    return StateSet(env, transitions.states[keep], transitions.actions[keep], transitions.next_states[keep], info)


def build_stateset(env: str, clusters: int = DEFAULT_CLUSTERS, episodes: int | None = None, seed: int = 0,
                   grid: tuple[int, int] = (20, 20), progress: bool = False, **overrides: Any) -> StateSet:
    """The state set of ``env``: Mountain Car's grid, or k-means over ``episodes`` baseline episodes
    (default :data:`DEFAULT_EPISODES`) of seed ``seed``. ``overrides`` go to :func:`record_transitions`."""
    if env == "mountaincar":
        return mountain_car_grid(*grid)
    if env not in DIMENSIONS:
        raise ValueError(f"unknown environment {env!r}; expected one of {', '.join(ENV_NAMES)}")
    episodes = DEFAULT_EPISODES[env] if episodes is None else episodes
    transitions = record_transitions(env, episodes, seed=seed, progress=progress, **overrides)
    changed = {k: v for k, v in overrides.items() if k not in NON_IDENTITY_FIELDS}  # what changes the recording
    return cluster_transitions(env, transitions, clusters=clusters, seed=seed, provenance={
        "env": env, "recorded_agent": "baseline", "episodes": episodes, "overrides": changed})


def default_stateset(env: str, directory: Path | str | None) -> StateSet:
    """The state set an experiment directory's snapshots use: ``DIR/stateset.npz`` if it exists, else
    (Mountain Car only) the default grid, saved there so that ``minimm animate`` finds it.

    Raises ValueError for Lunar Lander and Half Cheetah without a state set file.
    """
    path = Path(directory) / STATESET_FILE if directory is not None else None
    if path is not None and path.exists():
        stateset = load_stateset(path)
        if stateset.env != env:
            raise ResultsError(f"{path} is a state set of {stateset.env}, not of {env}")
        return stateset
    if env != "mountaincar":
        where = f" in {directory}" if directory is not None else ""
        raise ValueError(f"snapshots of {env} need a state set{where}: make one first with "
                         f"`minimm stateset {env} --out {directory or 'DIR'}`")
    stateset = mountain_car_grid()
    if path is not None:
        stateset.save(path)
    return stateset
