"""Learning smoke tests: on Mountain Car the agents learn what their rewards ask for, in most of ten seeds.

Reaching the goal early is the exception for every kind (the committed 1,000-episode runs reach it first
after tens to hundreds of episodes), so a test on reaching it would rest on a few seeds known to be lucky.
What every run shows within a few short episodes is what its reward teaches before the goal is ever found:
the baseline's only reward is the action cost ``-0.1·Σa²``, and its noise-free actor learns to stand still;
the gated agent's intrinsic reward pays for new transitions, and its actor learns to push. Each test asks
this of a fraction of seeds 0-9, not of chosen ones. Both kinds are trained as one population (float32,
eager, episodes of 300 steps).
"""

import numpy as np
import pytest

from minimm.presets import preset
from minimm.run.trainer import train

SEEDS = range(10)
EPISODES, LIMIT = 4, 300


@pytest.fixture(scope="module")
def last_test_rms_action():
    """Per kind, the RMS action of each seed's last noise-free test episode, from its return (without the
    goal the return is the action cost alone); ``inf`` where that episode reached the goal."""
    runs = train(
        [
            preset("mountaincar", kind, seed=s, episodes=EPISODES, max_episode_steps=LIMIT, compile=False)
            for kind in ("baseline", "gated")
            for s in SEEDS
        ]
    )
    out: dict[str, list[float]] = {"baseline": [], "gated": []}
    for run in runs:
        length, ret = run.records["test_length"][-1], run.records["test_return"][-1]
        out[run.config.agent].append(float(np.sqrt(-ret / (0.1 * length))) if length == LIMIT else np.inf)
    return out


def test_the_baseline_learns_to_stop_paying_the_action_cost(last_test_rms_action):
    still = [rms < 0.1 for rms in last_test_rms_action["baseline"]]
    assert sum(still) >= 7, f"RMS actions of the baselines' last tests: {last_test_rms_action['baseline']}"


def test_the_gated_agent_learns_to_push_for_its_intrinsic_reward(last_test_rms_action):
    pushing = [rms > 0.5 for rms in last_test_rms_action["gated"]]
    assert sum(pushing) >= 7, f"RMS actions of the gated agents' last tests: {last_test_rms_action['gated']}"
