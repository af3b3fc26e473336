"""Exploration noise added to the actor's output, one independent process per agent of a population.

Chapter 5 introduces it.

Each agent draws from its own ``numpy.random.Generator`` (in blocks, :class:`minimm.core.rng.BlockStream`), so
agent i's noise is the same whether it is trained alone or in a population of any size.
"""

from __future__ import annotations

import abc
from typing import Any, Sequence

import numpy as np

from minimm.core.rng import BlockStream

#: Steps of noise drawn at a time per agent.
NOISE_BLOCK = 256


class Noise(abc.ABC):
    """Noise for P agents with ``action_dim`` actions each. Introduced in chapter 5."""

    def __init__(self, generators: Sequence[np.random.Generator], action_dim: int) -> None:
        if action_dim < 1:
            raise ValueError(f"action_dim must be >= 1, got {action_dim}")
        self.generators = list(generators)
        self.action_dim = action_dim
        self.normals = BlockStream(self.generators, "normal", NOISE_BLOCK * action_dim)

    @property
    def population(self) -> int:
        return len(self.generators)

    @abc.abstractmethod
    def sample(self, indices: Sequence[int] | np.ndarray) -> np.ndarray:
        """The next noise for the agents in ``indices``: float64 ``[len(indices), action_dim]``."""

    @abc.abstractmethod
    def reset(self, index: int) -> None:
        """Start a new episode for agent ``index``."""

    def get_state(self, index: int) -> dict[str, Any]:
        """What is needed to continue agent ``index``'s noise identically (picklable)."""
        return {"rng": self.generators[index].bit_generator.state, "normals": self.normals.get_state(index)}

    def set_state(self, index: int, state: dict[str, Any]) -> None:
        self.generators[index].bit_generator.state = state["rng"]
        self.normals.set_state(index, state["normals"])


class GaussianNoise(Noise):
    """Independent N(0, σ²) per action and step (Lunar Lander and Half Cheetah: σ = 0.2, no decay).
    Introduced in chapter 5.
    """

    def __init__(self, generators: Sequence[np.random.Generator], action_dim: int, sigma: float = 0.2) -> None:
        super().__init__(generators, action_dim)
        if sigma < 0:
            raise ValueError(f"sigma must be >= 0, got {sigma}")
        self.sigma = sigma

    def sample(self, indices: Sequence[int] | np.ndarray) -> np.ndarray:
        return self.sigma * self.normals.draw(indices, self.action_dim)

    def reset(self, index: int) -> None:
        """Gaussian noise has no state besides its generator."""


class OrnsteinUhlenbeckNoise(Noise):
    """Ornstein–Uhlenbeck process ``x ← x + θ(μ − x)dt + σ√dt·N(0, 1)``, reset to μ at each episode.
    Introduced in chapter 5.

    Mountain Car uses μ = 0.4, σ = 0.2, θ = 0.15, dt = 0.01 (the authors' code): with μ ≠ 0 the noise is a
    steady push to the right, which matters for how often a plain DDPG agent finds the goal.
    """

    def __init__(
        self,
        generators: Sequence[np.random.Generator],
        action_dim: int,
        mu: float = 0.0,
        sigma: float = 0.2,
        theta: float = 0.15,
        dt: float = 0.01,
    ) -> None:
        super().__init__(generators, action_dim)
        if sigma < 0 or theta < 0 or dt <= 0:
            raise ValueError(f"need sigma >= 0, theta >= 0, dt > 0; got sigma={sigma}, theta={theta}, dt={dt}")
        self.mu, self.sigma, self.theta, self.dt = mu, sigma, theta, dt
        self.x = np.full((self.population, action_dim), mu, dtype=np.float64)

    def sample(self, indices: Sequence[int] | np.ndarray) -> np.ndarray:
        idx = np.asarray(indices, dtype=np.int64)
        shocks = self.normals.draw(idx, self.action_dim)
        x = self.x[idx]
        x = x + self.theta * (self.mu - x) * self.dt + self.sigma * np.sqrt(self.dt) * shocks
        self.x[idx] = x
        return x.copy()

    def reset(self, index: int) -> None:
        self.x[index] = self.mu

    def get_state(self, index: int) -> dict[str, Any]:
        return {**super().get_state(index), "x": self.x[index].copy()}

    def set_state(self, index: int, state: dict[str, Any]) -> None:
        super().set_state(index, state)
        self.x[index] = state["x"]
