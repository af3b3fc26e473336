"""The update computes the same bits as the library that trained the committed grids.

A stopped grid is resumed with whatever code is in the tree, and its runs go on from their checkpoints: so
every record of a short grid (float32, compiled and eager, online and replay training, every agent kind
and eq. 5 policy) and a digest of every agent's final networks and Adam moments must equal, to the last
bit, what ``tests/data/short_grid_records.json`` holds. That file is written by this module's ``main``
(``python tests/test_records_unchanged.py --write``) with the library the committed grids were trained with.

The bits are those of the portable kernels (:mod:`minimm.kernels`): PyTorch's kernels differ by instruction
set (AVX2 and AVX-512 round float32 sums differently, eager and compiled alike), and every process whose
bits the project commits runs AVX2's, on any x86-64 CPU. The file holds that one set. On a CPU without
AVX2 the test is skipped and says why.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path
from typing import Any

import pytest
from bits import needs_portable_bits

DATA = Path(__file__).parent / "data" / "short_grid_records.json"

#: name: (environment, agent kinds, settings shared by the population). Each agent k has seed k.
GRIDS: dict[str, tuple[str, tuple[str, ...], dict[str, Any]]] = {
    "mountaincar-mixed-compiled": (
        "mountaincar",
        ("baseline", "forward_model", "meta_critic", "gated"),
        dict(compile=True, max_episode_steps=150),
    ),
    "mountaincar-baseline-compiled": (
        "mountaincar",
        ("baseline", "baseline"),
        dict(compile=True, max_episode_steps=150),
    ),
    "mountaincar-mixed-eager": (
        "mountaincar",
        ("baseline", "forward_model", "meta_critic", "gated"),
        dict(compile=False, max_episode_steps=150),
    ),
    "mountaincar-baseline-eager": ("mountaincar", ("baseline",), dict(compile=False, max_episode_steps=150)),
    "mountaincar-zero-eager": (
        "mountaincar",
        ("meta_critic", "gated"),
        dict(compile=False, max_episode_steps=150, negative_estimate="zero"),
    ),
    "mountaincar-clamp-eager": (
        "mountaincar",
        ("meta_critic", "gated"),
        dict(compile=False, max_episode_steps=150, negative_estimate="clamp"),
    ),
    "mountaincar-replay-eager": (
        "mountaincar",
        ("forward_model", "meta_critic", "gated"),
        dict(
            compile=False,
            max_episode_steps=120,
            motivation_training="replay",
            motivation_batch_size=16,
            motivation_buffer_size=300,
        ),
    ),
    "lunarlander-mixed-eager": ("lunarlander", ("forward_model", "gated"), dict(compile=False, max_episode_steps=100)),
    # the Half Cheetah preset (replay-trained modules) as its grid trains it, on a prefix of 2 short episodes
    "halfcheetah-mixed-compiled": (
        "halfcheetah",
        ("baseline", "forward_model", "gated"),
        dict(compile=True, max_episode_steps=100),
    ),
}


def digest(state: dict[str, Any]) -> str:
    """sha256 of one agent's networks and Adam states (:meth:`PopulationAgent.get_agent_state`)."""
    h = hashlib.sha256()
    for group in ("nets", "opt"):
        for name in sorted(state[group]):
            value = state[group][name]
            for part in [None] if group == "nets" else ["m", "v", "t"]:
                tensor = value if part is None else value[part]
                h.update(f"{group}/{name}/{part}".encode())
                h.update(tensor.contiguous().numpy().tobytes())
    return h.hexdigest()


def run_grid(name: str) -> list[dict[str, Any]]:
    """Each run of grid ``name``: its records (but wall time) and the digest of its final state."""
    from minimm.presets import preset
    from minimm.run.trainer import Trainer

    env, kinds, settings = GRIDS[name]
    trainer = Trainer([preset(env, kind, seed=k, episodes=2, **settings) for k, kind in enumerate(kinds)])
    runs = trainer.run()
    out = []
    for i, run in enumerate(runs):
        records = {k: [float(x) for x in v] for k, v in run.records.items() if k != "wall_time"}
        out.append(
            {
                "agent": run.config.agent,
                "seed": run.config.seed,
                "records": records,
                "state": digest(trainer.agent.get_agent_state(i)),
            }
        )
    trainer.close()
    return out


def read_committed() -> dict[str, Any]:
    """The committed bits by grid; a file of another setting (or of the one-set-per-CPU format) is an error."""
    from minimm import kernels

    committed = json.loads(DATA.read_text())
    if committed.get("kernels") != kernels.PORTABLE_NAME:
        raise AssertionError(
            f"{DATA}: not the {kernels.PORTABLE_NAME} kernels' bits (kernels: {committed.get('kernels')!r})"
        )
    return committed["grids"]


@needs_portable_bits
@pytest.mark.parametrize("name", list(GRIDS))
def test_a_short_grid_computes_the_committed_bits(name):
    expected = read_committed()[name]
    got = run_grid(name)
    for want, have in zip(expected, got):
        assert (have["agent"], have["seed"]) == (want["agent"], want["seed"])
        assert have["records"] == want["records"], f"{name}: records of {want['agent']} seed {want['seed']} differ"
        assert have["state"] == want["state"], f"{name}: final state of {want['agent']} seed {want['seed']} differs"
    assert len(got) == len(expected)


def main(argv: list[str]) -> None:
    if argv[:1] != ["--write"] or any(name not in GRIDS for name in argv[1:]):
        raise SystemExit(
            f"usage: python tests/test_records_unchanged.py --write [NAME ...], NAME among {', '.join(GRIDS)}"
        )
    from minimm import kernels

    kernels.apply()  # before torch computes: the portable kernels' bits, whatever this CPU's best
    import torch

    if torch.backends.cpu.get_cpu_capability() != "AVX2":
        raise SystemExit(f"this CPU cannot run the portable AVX2 kernels ({torch.backends.cpu.get_cpu_capability()})")
    torch.set_num_threads(1)
    grids: dict[str, Any] = read_committed() if DATA.exists() else {}
    committed = {"kernels": kernels.PORTABLE_NAME, "grids": grids}
    names = argv[1:] or list(GRIDS)  # --write NAME ... replaces those grids' bits only
    grids.update({name: run_grid(name) for name in names})
    DATA.parent.mkdir(exist_ok=True)
    DATA.write_text(json.dumps(committed, indent=1) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
