"""What a population agent is given, checked before it is stored or acted on: the shape of every array, and
no NaN or inf, each error naming the agents at fault (a diverging environment or agent stops at once, not
thousands of updates later)."""

from __future__ import annotations

import numpy as np


def check_finite(name: str, value: np.ndarray, indices: np.ndarray) -> None:
    """Raise FloatingPointError naming the agents (``indices``, one per row) whose rows of ``value`` hold
    NaN or inf."""
    value = np.asarray(value)
    if np.isfinite(value.sum()):  # one reduction on the hot path; locate the culprits only on failure
        return
    rows = ~np.isfinite(value.reshape(len(indices), -1)).all(axis=1)
    if rows.any():
        raise FloatingPointError(
            f"{name} of agent(s) {indices[rows].tolist()} contains NaN or inf: {value[rows].tolist()}"
        )


def check_transitions(
    indices: np.ndarray,
    obs: np.ndarray,
    action: np.ndarray,
    reward: np.ndarray,
    next_obs: np.ndarray,
    done: np.ndarray,
    obs_dim: int,
    action_dim: int,
) -> None:
    """Raise ValueError for arrays not shaped as one transition per agent in ``indices``, FloatingPointError
    for NaN or inf in any but ``done``."""
    n = len(indices)
    for name, value, width in (("obs", obs, obs_dim), ("action", action, action_dim), ("next_obs", next_obs, obs_dim)):
        if np.shape(value) != (n, width):
            raise ValueError(f"{name} has shape {np.shape(value)}, expected ({n}, {width})")
    if np.shape(reward) != (n,) or np.shape(done) != (n,):
        raise ValueError(f"reward and done must have shape ({n},), got {np.shape(reward)} and {np.shape(done)}")
    for name, value in (("obs", obs), ("action", action), ("reward", reward), ("next_obs", next_obs)):
        check_finite(name, value, indices)
