"""Faults: damaged checkpoints, kills during writes, full and read-only filesystems, two writers, and
resumes with a changed command. Each case stops with one line naming the problem and leaves the files
that were there untouched (their md5 compared), or resumes to the records of an uninterrupted run."""

import hashlib
import io
import json
import os
import random
import shutil
import signal
import struct
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest
import torch

import minimm.grid.local as local_module
from minimm.cli import main
from minimm.config import preset
from minimm.grid.local import replicate
from minimm.grid.plan import make_grid
from minimm.run.records import ResultsError, load_run, run_name
from minimm.run.store import RunStore, checkpoint_digest
from minimm.run.trainer import Trainer, train

ROOT = Path(__file__).resolve().parents[1]
STEPS = 40
OVERRIDES = dict(compile=False, max_episode_steps=STEPS)
GRID_ARGS = ["mountaincar", "--runs", "2", "--agents", "baseline,gated", "--no-compile",
             "--max-episode-steps", str(STEPS), "--quiet"]


def config(episodes=2, seed=0, agent="gated"):
    return preset("mountaincar", agent, seed=seed, episodes=episodes, **OVERRIDES)


def comparable(run):
    return {k: v for k, v in run.records.items() if k != "wall_time"}


def md5s(folder):
    """md5 of every file below ``folder`` (hidden lock files left out: they hold nothing)."""
    return {str(p.relative_to(folder)): hashlib.md5(p.read_bytes()).hexdigest()
            for p in sorted(Path(folder).rglob("*")) if p.is_file() and not p.name.endswith(".lock")}


def one_line_error(argv, capsys):
    """Run the command line; returns (exit status, its stderr), checking that the error is one line."""
    try:
        code = main(argv)
    except SystemExit as stop:
        code = stop.code
    err = capsys.readouterr().err
    assert "Traceback" not in err, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    return code, lines[0]


def tensor_offset(path, entry_suffix="data/0"):
    """Where in the file the bytes of a torch zip entry (a tensor's storage) begin."""
    with zipfile.ZipFile(path) as z:
        info = next(i for i in z.infolist() if i.filename.endswith(entry_suffix))
    with open(path, "rb") as f:
        f.seek(info.header_offset)
        header = f.read(30)
    name_len, extra_len = struct.unpack("<HH", header[26:30])
    return info.header_offset + 30 + name_len + extra_len, info.file_size


# ------------------------------------------------------------------ damaged checkpoints
def test_a_byte_flipped_inside_a_tensor_is_an_error_naming_the_file_and_offers_the_previous(tmp_path, capsys):
    (c,) = [config(episodes=3)]
    with Trainer([c], out=tmp_path, checkpoint_seconds=0) as trainer:
        trainer.run()
    ckpt = tmp_path / f"{run_name(c)}.ckpt"
    previous = tmp_path / f"{run_name(c)}.ckpt.previous"
    assert torch.load(previous, weights_only=False)["episodes"] == 2  # the one before the last
    # Every tensor entry: flipping one bit of its first value breaks the digest (torch.load itself accepts it).
    with zipfile.ZipFile(ckpt) as z:
        entries = [i.filename.split("/", 1)[1] for i in z.infolist() if "/data/" in i.filename]
    assert entries
    for entry in entries[:3]:
        damaged = tmp_path / "damaged"
        shutil.rmtree(damaged, ignore_errors=True)
        shutil.copytree(tmp_path, damaged, ignore=shutil.ignore_patterns("damaged", ".*.lock"))
        offset, size = tensor_offset(damaged / ckpt.name, entry)
        assert size > 0
        with open(damaged / ckpt.name, "r+b") as f:
            f.seek(offset)
            byte = f.read(1)
            f.seek(offset)
            f.write(bytes([byte[0] ^ 0x40]))
        torch.load(damaged / ckpt.name, weights_only=False)  # what the digest is for: torch sees nothing wrong
        before = md5s(damaged)
        code, line = one_line_error(["train", "mountaincar", "--agent", "gated", "--episodes", "5", "--no-compile",
                                     "--max-episode-steps", str(STEPS), "--out", str(damaged), "--quiet"], capsys)
        assert code == 2
        assert f"{damaged / ckpt.name}: damaged checkpoint" in line, line
        assert "previous checkpoint mountaincar-gated-seed0.ckpt.previous (episode 2) is intact" in line, line
        assert md5s(damaged) == before  # nothing written, the previous checkpoint not used


def test_the_previous_checkpoint_resumes_to_the_uninterrupted_records_once_put_in_place(tmp_path):
    (whole,) = train([config(episodes=4)])
    with Trainer([config(episodes=3)], out=tmp_path, checkpoint_seconds=0) as trainer:
        trainer.run()
    name = run_name(config())
    os.replace(tmp_path / f"{name}.ckpt.previous", tmp_path / f"{name}.ckpt")  # as the error says
    with Trainer([config(episodes=4)], out=tmp_path) as trainer:
        assert trainer.runs[0].episodes == 2  # the previous checkpoint's episode; later records recomputed
        (run,) = trainer.run()
    assert comparable(run) == comparable(whole)


def test_a_checkpoint_written_without_a_digest_still_loads(tmp_path):
    """Checkpoints of grids started before the digest existed carry no sha256 field: they load unchecked."""
    (whole,) = train([config(episodes=4)])
    with Trainer([config(episodes=2)], out=tmp_path) as trainer:
        trainer.run()
    ckpt = tmp_path / f"{run_name(config())}.ckpt"
    data = torch.load(ckpt, weights_only=False)
    assert data["sha256"] == checkpoint_digest(data)
    del data["sha256"]
    buffer = io.BytesIO()
    torch.save(data, buffer)
    ckpt.write_bytes(buffer.getvalue())
    (tmp_path / f"{run_name(config())}.ckpt.previous").unlink()
    with Trainer([config(episodes=4)], out=tmp_path) as trainer:
        assert trainer.runs[0].episodes == 2
        (run,) = trainer.run()
    assert comparable(run) == comparable(whole)


def test_the_digest_covers_values_dtypes_and_shapes():
    base = {"run": "r", "episodes": 2, "state": {"w": torch.zeros(2, 3), "n": [1, 2.0, "x", None]}}
    digest = checkpoint_digest(base)
    assert checkpoint_digest({**base, "sha256": "anything"}) == digest  # its own field is left out
    for changed in ({"w": torch.zeros(3, 2), "n": [1, 2.0, "x", None]},
                    {"w": torch.zeros(2, 3, dtype=torch.float64), "n": [1, 2.0, "x", None]},
                    {"w": torch.zeros(2, 3), "n": [1, 2.5, "x", None]},
                    {"w": torch.zeros(2, 3), "n": [1, 2, "x", None]}):
        assert checkpoint_digest({**base, "state": changed}) != digest
