"""The noise-free test episodes of a population, played beside its training (:class:`TestEpisodes`).

When an agent ends a training episode, its test episode is played by a snapshot of its actor at that moment,
in its own test environment, step by step beside the training that goes on (:mod:`minimm.run.trainer`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from minimm.agent.population import PopulationAgent
from minimm.envs import PopulationEnv


class TestEpisodes:
    """The noise-free test episodes of a population: each is played by a copy of its agent's actor taken
    when the agent's training episode ended, in the agent's own test environment, one step at a time beside
    the training that goes on (:mod:`minimm.run.trainer`).

    :meth:`start` begins agent ``i``'s test; :attr:`pending` keeps, until it ends, what the trainer hands it
    (the episode's training record); :meth:`step` plays one step of every running test.
    """

    def __init__(self, agent: PopulationAgent, env: PopulationEnv) -> None:
        self.agent, self.env = agent, env
        P = agent.population
        self.running = np.zeros(P, dtype=bool)
        self.actor = agent.nets["actor"].clone()
        self.obs = np.zeros((P, env.observation_dim), dtype=np.float32)
        self.returns = np.zeros(P)
        self.lengths = np.zeros(P, dtype=np.int64)
        self.pending: dict[int, Any] = {}

    def start(self, i: int) -> None:
        """Begin agent ``i``'s test episode on its actor as it is now (a test of ``i`` still running must
        have been played to its end first)."""
        self.actor[i] = self.agent.nets["actor"][i]
        self.obs[i] = self.env.reset(i)
        self.returns[i] = 0.0
        self.lengths[i] = 0
        self.running[i] = True

    def step(self, only: int | None = None) -> list[tuple[int, float, int, Any]]:
        """One step of every running test (or, with ``only``, agent ``only``'s test to its end). Returns, for
        each test that ended, in order: the agent, its test return, its length and what was pending for it."""
        ended: list[tuple[int, float, int, Any]] = []
        while True:
            idx = (
                np.flatnonzero(self.running)
                if only is None
                else np.array([only] if self.running[only] else [], dtype=np.int64)
            )
            if len(idx) == 0:
                return ended
            action = self.agent.greedy_actions(self.actor, self.obs[idx], idx)
            next_obs, reward, terminated, truncated = self.env.step(action, idx)
            self.returns[idx] += reward
            self.lengths[idx] += 1
            self.obs[idx] = next_obs
            for i in idx[terminated | truncated]:
                i = int(i)
                self.running[i] = False
                ended.append((i, self.returns[i], self.lengths[i], self.pending.pop(i)))
            if only is None:
                return ended
