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
  transitions (s, a, s') of a short baseline run are recorded (:func:`minimm.visual.build.record_transitions`,
  the training episodes ``minimm train ENV --agent baseline`` would play), the states are standardised per dimension
  (so no dimension dominates the distance by its units alone), Lunar Lander's two leg-contact flags are
  rounded, MiniBatchKMeans clusters them (seeded), and each cluster keeps the recorded transition nearest
  its centre: its state, its recorded (noisy, unclipped) action and its real next state. A transition
  nearest to two centres is kept once, so a set may have a few members fewer than clusters.

Building a k-means set trains an agent: that is :mod:`minimm.visual.build`'s (500 clusters by default, and
why). This module holds what a run needs of a set, with no training: the set, its file, Mountain Car's grid.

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

from minimm.config import ENV_NAMES
from minimm.errors import ResultsError
from minimm.run.records import atomic_write_bytes, check_header, read_npz

FORMAT = "minimm.stateset"
FORMAT_VERSION = 1

#: File name of an experiment directory's state set (the trainer and ``minimm animate`` look for it).
STATESET_FILE = "stateset.npz"

#: Mountain Car's state space, as gymnasium bounds it.
MOUNTAIN_CAR_BOUNDS: tuple[tuple[float, float], tuple[float, float]] = ((-1.2, 0.6), (-0.07, 0.07))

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
            raise ValueError(
                f"state set: states have shape {self.states.shape}, expected (n >= 1, {obs_dim}) for {self.env}"
            )
        n = len(self.states)
        if (self.actions is None) != (self.next_states is None):
            raise ValueError("state set: actions and next_states must be given together (or both None)")
        if self.actions is None:
            if self.env != "mountaincar":
                raise ValueError(
                    f"state set: {self.env} has no exact simulator to step a state with the actor's "
                    "action; give recorded actions and next_states"
                )
        else:
            self.actions = np.asarray(self.actions, dtype=np.float32)
            self.next_states = np.asarray(self.next_states, dtype=np.float32)
            if self.actions.shape != (n, action_dim):
                raise ValueError(f"state set: actions have shape {self.actions.shape}, expected ({n}, {action_dim})")
            if self.next_states.shape != (n, obs_dim):
                raise ValueError(
                    f"state set: next_states have shape {self.next_states.shape}, expected ({n}, {obs_dim})"
                )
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
            raise ValueError(
                f"state set of {self.env} has (state, action) sizes {got}, the environment "
                f"has ({obs_dim}, {action_dim})"
            )

    def to_bytes(self) -> bytes:
        meta = {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "env": self.env,
            "rule": self.rule,
            "provenance": self.provenance,
        }
        arrays: dict[str, Any] = {"meta": np.array(json.dumps(meta)), "states": self.states}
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
    :class:`minimm.errors.ResultsError` naming the file."""
    path = Path(path)
    if path.is_dir():
        path = path / STATESET_FILE
    arrays, meta = read_npz(path, "minimm state set")
    check_header(path, meta, "minimm state set", FORMAT, FORMAT_VERSION)
    try:
        return StateSet(
            meta["env"],
            arrays["states"],
            arrays.get("actions"),
            arrays.get("next_states"),
            dict(meta.get("provenance", {})),
        )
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
    return StateSet(
        "mountaincar",
        states,
        provenance={
            "rule": "actor-step",
            "grid": [positions, velocities],
            "bounds": [list(b) for b in MOUNTAIN_CAR_BOUNDS],
        },
    )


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


def standardise(states: np.ndarray, reference: np.ndarray | None = None) -> np.ndarray:
    """Each dimension shifted and scaled to mean 0, std 1 over ``reference`` (default: ``states``);
    constant dimensions are only shifted."""
    ref = np.asarray(states if reference is None else reference, dtype=np.float64)
    std = ref.std(axis=0)
    return (np.asarray(states, dtype=np.float64) - ref.mean(axis=0)) / np.where(std > 0, std, 1.0)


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
        raise ValueError(
            f"snapshots of {env} need a state set{where}: make one first with "
            f"`minimm stateset {env} --out {directory or 'DIR'}`"
        )
    stateset = mountain_car_grid()
    if path is not None:
        stateset.save(path)
    return stateset
