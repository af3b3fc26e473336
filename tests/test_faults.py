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


# ------------------------------------------------------------------ kill -9 during writes
KILLABLE = """
import sys
from minimm.config import preset
from minimm.run.trainer import Trainer
configs = [preset("mountaincar", a, seed=0, episodes=int(sys.argv[2]), compile=False, max_episode_steps=40)
           for a in ("baseline", "gated")]
with Trainer(configs, out=sys.argv[1], checkpoint_seconds=0, records_seconds=0) as trainer:
    print("training", flush=True)
    trainer.run()
"""


def test_kill_9_at_random_moments_during_writes_resumes_to_the_uninterrupted_records(tmp_path):
    """A bounded loop: each cycle starts the trainer (a checkpoint and records file after every episode),
    waits until it is training, kills it with -9 at a random moment (many land inside a write), and
    records what is left. The last start trains to the end: its records are those of one uninterrupted
    run, and no temporary file of a killed write is left."""
    episodes, rng = 12, random.Random(31)
    configs = [preset("mountaincar", a, seed=0, episodes=episodes, **OVERRIDES) for a in ("baseline", "gated")]
    whole = train(configs)
    out = tmp_path / "killed"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    states = []
    for cycle in range(4):
        proc = subprocess.Popen([sys.executable, "-c", KILLABLE, str(out), str(episodes)], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, env=env, cwd=ROOT)
        try:
            assert proc.stdout.readline().strip() == "training", proc.communicate(timeout=60)
            deadline = time.monotonic() + 60
            while not list(out.glob("*.json")) and proc.poll() is None and time.monotonic() < deadline:
                time.sleep(0.01)  # until the first episode's files are written: then writes follow every episode
            time.sleep(rng.uniform(0.0, 1.0))
        finally:
            proc.kill()
            proc.communicate(timeout=60)
        states.append(sorted(p.name for p in out.iterdir() if not p.name.endswith(".lock")))
    assert any(states), states  # the kills came after the first files were written...
    on_disk = [load_run(p).episodes for p in out.glob("*-seed*.json")]
    assert sum(on_disk) < len(configs) * episodes, states  # ... and before the end
    done = subprocess.run([sys.executable, "-c", KILLABLE, str(out), str(episodes)], capture_output=True, text=True,
                          env=env, cwd=ROOT, timeout=300)
    assert done.returncode == 0, done.stderr
    for c, run in zip(configs, whole):
        assert comparable(load_run(out / f"{run_name(c)}.json")) == comparable(run), (run_name(c), states)
    assert not list(out.glob(".*.tmp")), states
    print("after each kill:", states)


def test_a_killed_writers_temporary_files_are_removed_when_the_run_is_claimed(tmp_path):
    with Trainer([config(episodes=1)], out=tmp_path) as trainer:
        trainer.run()
    name = run_name(config())
    stale = [tmp_path / f".{name}.ckpt.x1y2.tmp", tmp_path / f".{name}.json.abcd.tmp"]
    other = tmp_path / f".{name}0.json.abcd.tmp"  # seed 10's, say: not this run's
    for f in stale + [other]:
        f.write_bytes(b"half a file")
    with Trainer([config(episodes=1)], out=tmp_path):
        pass
    assert not any(f.exists() for f in stale) and other.exists()


# ------------------------------------------------------------------ full and read-only filesystems
@pytest.fixture
def small_tmpfs(tmp_path):
    """A 4 MB tmpfs mounted at tmp_path/full (root only), unmounted afterwards."""
    mount = tmp_path / "full"
    mount.mkdir()
    made = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=4m", "tmpfs", str(mount)], capture_output=True,
                          text=True)
    if made.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here ({made.stderr.strip() or 'mount failed'})")
    yield mount
    subprocess.run(["umount", "-l", str(mount)], check=False)


def fill(folder):
    """Fill ``folder``'s filesystem up: a file of every byte left."""
    fd = os.open(folder / "filler", os.O_WRONLY | os.O_CREAT)
    try:
        for block in (65536, 1):
            try:
                while True:
                    os.write(fd, b"\0" * block)
            except OSError:
                pass
    finally:
        os.close(fd)
    assert os.statvfs(folder).f_bavail == 0


def test_a_full_disk_is_one_line_naming_the_file_and_the_run_resumes_after(small_tmpfs, capsys):
    out = small_tmpfs / "runs"
    with Trainer([config(episodes=2)], out=out) as trainer:
        trainer.run()
    (whole,) = train([config(episodes=4)])
    fill(small_tmpfs)
    before = md5s(out)
    argv = ["train", "mountaincar", "--agent", "gated", "--episodes", "4", "--no-compile", "--max-episode-steps",
            str(STEPS), "--out", str(out), "--quiet"]
    code, line = one_line_error(argv, capsys)
    assert code == 2 and "No space left on device" in line and str(out) in line, line
    assert md5s(out) == before and not list(out.glob(".*.tmp"))
    (small_tmpfs / "filler").unlink()
    assert main(argv) == 0
    assert comparable(load_run(out / f"{run_name(config())}.json")) == comparable(whole)


@pytest.fixture
def read_only(tmp_path):
    """tmp_path/src with a run of 2 episodes in it, and tmp_path/ro: the same folder mounted read-only (a
    read-only bind mount: root writes through chmod), unmounted afterwards."""
    src, ro = tmp_path / "src", tmp_path / "ro"
    with Trainer([config(episodes=2)], out=src) as trainer:
        trainer.run()
    ro.mkdir()
    made = subprocess.run(["mount", "--bind", str(src), str(ro)], capture_output=True, text=True)
    if made.returncode != 0:
        pytest.skip(f"cannot bind-mount here ({made.stderr.strip() or 'mount failed'})")
    try:
        subprocess.run(["mount", "-o", "remount,bind,ro", str(ro)], check=True, capture_output=True)
        yield ro
    finally:
        subprocess.run(["umount", "-l", str(ro)], check=False)


@pytest.mark.parametrize("command", ["train", "replicate"])
def test_a_read_only_output_folder_is_one_line(read_only, command, capsys):
    before = md5s(read_only)
    argv = [command, "mountaincar", "--no-compile", "--max-episode-steps", str(STEPS), "--episodes", "4",
            "--out", str(read_only), "--quiet"]
    argv += ["--agent", "gated"] if command == "train" else ["--agents", "gated", "--runs", "1", "--workers", "1"]
    code, line = one_line_error(argv, capsys)
    assert code == 2 and str(read_only) in line and "not writable" in line, line
    assert md5s(read_only) == before


def test_a_read_only_folder_met_by_the_library_names_the_file(read_only):
    with pytest.raises(OSError, match="Read-only file system") as caught:
        Trainer([config(episodes=4)], out=read_only)
    assert str(read_only) in str(caught.value.filename)
