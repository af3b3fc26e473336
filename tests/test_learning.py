"""Learning smoke test: the gated agent with the paper's Mountain Car preset reaches the goal.

How often it does, measured on this machine with the preset (float32, eager): within 6 episodes, 2 of
seeds 0-19 (seeds 8 and 19, both in their third training episode); within 30 episodes, 1 of seeds 0-9.
The paper's gated agent climbs between episodes 200 and 400, so an early success is the exception; the
test runs two seeds that succeed early so that it fits CI, and checks what matters here: that the whole
pipeline (environment, noise, DDPG, intrinsic reward, protocol) can get a reward of +100 at all.
"""

import numpy as np

from minimm.config import preset
from minimm.trainer import train


def test_gated_agent_reaches_the_goal_on_mountain_car():
    configs = [preset("mountaincar", "gated", seed=s, episodes=3, compile=False) for s in (8, 19)]
    runs = train(configs)
    lengths = np.array([r.records["train_length"] for r in runs])
    returns = np.array([r.records["train_return"] for r in runs])
    reached = lengths < 999  # MountainCarContinuous ends early only at the goal
    assert reached.any(), f"no training episode reached the goal: lengths {lengths.tolist()}"
    assert np.all(returns[reached] > 0)  # +100 at the goal outweighs the action cost
