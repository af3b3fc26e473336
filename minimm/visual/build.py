"""Building a state set for Lunar Lander and Half Cheetah: k-means over a baseline run, and the real
transition nearest each centre (the rule :mod:`minimm.run.statesets` describes; Mountain Car's grid is
built there).

The transitions (s, a, s') of a short baseline run are recorded (:func:`record_transitions`, the training
episodes ``minimm train ENV --agent baseline`` would play), the states are standardised per dimension, Lunar
Lander's two leg-contact flags are rounded, MiniBatchKMeans clusters them (seeded), and each cluster keeps
the recorded transition nearest its centre (:func:`cluster_transitions`). Recording trains an agent, so this
module stands above the trainer; the snapshots that evaluate agents on a state set need only the set.

The default of :data:`DEFAULT_CLUSTERS` = 500 clusters, not the paper's 2,000: the recorded runs here are a
few dozen episodes (thousands to tens of thousands of states, where the paper had a whole training run; 40
early Lunar Lander baseline episodes are short crashes, 2,723 transitions in the committed set), and 2,000
clusters would keep nearly every recorded state; 500 keeps t-SNE to seconds, the snapshot files and the
animations small, and the scatter plots readable.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from minimm.agent.population import PopulationAgent
from minimm.config import ENV_NAMES, NON_IDENTITY_FIELDS
from minimm.core.rng import environment_seeds
from minimm.envs import make_population_env
from minimm.presets import preset
from minimm.run.statesets import DIMENSIONS, StateSet, mountain_car_grid, standardise
from minimm.run.trainer import training_step

#: Default number of k-means clusters (the paper: 2,000; see the module docstring for why fewer).
DEFAULT_CLUSTERS = 500

#: Default baseline episodes recorded for the k-means state sets.
DEFAULT_EPISODES: dict[str, int] = {"lunarlander": 40, "halfcheetah": 10}

#: Lunar Lander's leg-contact flags (state dimensions 6 and 7), rounded before clustering.
LUNAR_LANDER_CONTACTS: tuple[int, ...] = (6, 7)


@dataclass
class Transitions:
    """Recorded transitions of a training run: ``states``, ``actions``, ``next_states`` (float32), the
    external ``rewards`` and the ``episode`` (0-based) of each."""

    states: np.ndarray
    actions: np.ndarray
    next_states: np.ndarray
    rewards: np.ndarray
    episode: np.ndarray


def record_transitions(
    env: str, episodes: int, seed: int = 0, agent: str = "baseline", progress: bool = False, **overrides: Any
) -> Transitions:
    """The training transitions of ``episodes`` episodes of one agent (default: the baseline) trained
    with the environment's preset, exactly as the trainer's training episodes of that seed play them
    (same environment seed, noise and updates; the test episodes, which change nothing, are skipped).

    ``overrides`` are configuration fields (e.g. ``max_episode_steps``, ``compile``).
    """
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    config = preset(env, agent, seed=seed, episodes=episodes, **overrides)
    limit: dict[str, int] = {"noisy_tv": config.noisy_tv} if config.noisy_tv else {}
    if config.max_episode_steps is not None:
        limit["max_episode_steps"] = config.max_episode_steps
    population_env = make_population_env(env, [environment_seeds(seed)[0]], **limit)
    learner = PopulationAgent([config], population_env.observation_dim, population_env.action_dim)
    idx = np.zeros(1, dtype=np.int64)
    columns: dict[str, list[np.ndarray]] = {k: [] for k in ("states", "actions", "next_states", "rewards", "episode")}
    bar = None
    if progress:
        from tqdm.std import tqdm  # plain text: a notebook widget would make the HTML load scripts from a CDN

        bar = tqdm(total=episodes, desc=f"recording {env} {agent}", unit="ep", dynamic_ncols=True)
    try:
        for episode in range(episodes):
            obs = population_env.reset(0)[None]
            learner.reset_noise(0)
            while True:
                step = training_step(learner, population_env, obs, idx, config.bootstrap_truncation)
                for key, value in (
                    ("states", obs),
                    ("actions", step.action),
                    ("next_states", step.next_obs),
                    ("rewards", step.reward),
                    ("episode", np.array([episode])),
                ):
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
    return Transitions(
        cat["states"].astype(np.float32),
        cat["actions"].astype(np.float32),
        cat["next_states"].astype(np.float32),
        cat["rewards"].astype(np.float64),
        cat["episode"].astype(np.int64),
    )


def nearest_transitions(points: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """For each centre, the index of the nearest point (Euclidean; the first one on a tie), ``[k]``.

    ``points [N, d]``, ``centres [k, d]``.
    """
    points, centres = np.asarray(points, dtype=np.float64), np.asarray(centres, dtype=np.float64)
    if points.ndim != 2 or centres.ndim != 2 or points.shape[1] != centres.shape[1] or len(points) == 0:
        raise ValueError(f"need points [N, d] and centres [k, d] with N >= 1, got {points.shape} and {centres.shape}")
    best = np.empty(len(centres), dtype=np.int64)
    for start in range(0, len(centres), 256):  # blocks of centres keep the distance matrix small
        c = centres[start : start + 256]
        d2 = (c * c).sum(1)[:, None] - 2.0 * c @ points.T + (points * points).sum(1)[None, :]
        best[start : start + 256] = np.argmin(d2, axis=1)
    return best


def cluster_transitions(
    env: str,
    transitions: Transitions,
    clusters: int = DEFAULT_CLUSTERS,
    seed: int = 0,
    provenance: dict[str, Any] | None = None,
) -> StateSet:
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
    info = {
        "rule": "recorded",
        "method": "MiniBatchKMeans over standardised states, nearest recorded transition",
        "clusters": clusters,
        "members": len(keep),
        "recorded_transitions": len(states),
        "seed": seed,
        "rounded_dimensions": list(contacts),
        **(provenance or {}),
    }
    return StateSet(env, transitions.states[keep], transitions.actions[keep], transitions.next_states[keep], info)


def build_stateset(
    env: str,
    clusters: int = DEFAULT_CLUSTERS,
    episodes: int | None = None,
    seed: int = 0,
    grid: tuple[int, int] = (20, 20),
    progress: bool = False,
    **overrides: Any,
) -> StateSet:
    """The state set of ``env``: Mountain Car's grid, or k-means over ``episodes`` baseline episodes
    (default :data:`DEFAULT_EPISODES`) of seed ``seed``. ``overrides`` go to :func:`record_transitions`."""
    if env == "mountaincar":
        return mountain_car_grid(*grid)
    if env not in DIMENSIONS:
        raise ValueError(f"unknown environment {env!r}; expected one of {', '.join(ENV_NAMES)}")
    episodes = DEFAULT_EPISODES[env] if episodes is None else episodes
    transitions = record_transitions(env, episodes, seed=seed, progress=progress, **overrides)
    changed = {k: v for k, v in overrides.items() if k not in NON_IDENTITY_FIELDS}  # what changes the recording
    return cluster_transitions(
        env,
        transitions,
        clusters=clusters,
        seed=seed,
        provenance={"env": env, "recorded_agent": "baseline", "episodes": episodes, "overrides": changed},
    )
