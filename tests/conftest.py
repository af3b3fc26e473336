from typing import Callable, Sequence

from minimm import kernels

# The portable kernels, before torch computes anything (and for every process a test starts, nbval's
# kernels and grid workers included): the committed bits are theirs, on any x86-64 CPU.
kernels.apply()

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import torch  # noqa: E402

# One thread: the networks are tiny, and a second spinning thread on a shared 2-core machine slows
# everything down many times over.
torch.set_num_threads(1)

#: The test files that take longest (``make test`` prints the slowest tests), collected first: xdist hands
#: the files out in collection order, so with these first the two workers end together, instead of one
#: running the last long file alone while the other waits.
LONGEST_FIRST = (
    "test_trainer.py",
    "test_replicate.py",
    "test_reference.py",
    "test_faults.py",
    "test_ray_backend.py",
    "test_visual.py",
    "test_course.py",
    "test_agents.py",
    "test_kept_runs.py",
    "test_landscape_agents.py",
)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # a stable sort: each file keeps its order


@pytest.fixture
def compiled_equals_eager() -> Callable[[Sequence[str]], list[dict]]:
    """A check that a population of these kinds (one seed each, float64, two short Mountain Car episodes)
    records the same compiled and eager; returns the eager records."""
    from minimm.presets import preset
    from minimm.run.trainer import Trainer

    def check(kinds: Sequence[str]) -> list[dict]:
        records = {}
        for compiled in (False, True):
            configs = [
                preset("mountaincar", kind, seed=s, episodes=2, max_episode_steps=80, dtype="float64", compile=compiled)
                for s, kind in enumerate(kinds)
            ]
            with Trainer(configs) as trainer:
                records[compiled] = [run.records for run in trainer.run()]
        torch._dynamo.reset()  # each population compiles its own graph: leave the recompile limit to the tests after
        for eager, fast in zip(records[False], records[True]):
            for key in ("test_return", "train_return", "intrinsic_return", "updates"):
                np.testing.assert_allclose(fast[key], eager[key], rtol=1e-9, atol=1e-9, err_msg=key)
        return records[False]

    return check
