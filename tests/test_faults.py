"""Faults: damaged checkpoints, kills during writes, full and read-only filesystems, two writers, and
resumes with a changed command. Each case stops with one line naming the problem and leaves the files
that were there untouched (their md5 compared), or resumes to the records of an uninterrupted run."""

import errno
import hashlib
import io
import json
import os
import random
import re
import shutil
import signal
import struct
import subprocess
import sys
import time
import zipfile
from pathlib import Path
from typing import Any

import pytest
import torch

import minimm.grid.local as local_module
from minimm.cli import main
from minimm.errors import ResultsError
from minimm.grid.local import replicate
from minimm.grid.plan import make_grid
from minimm.presets import preset
from minimm.run.records import load_run, run_name
from minimm.run.store import RunStore, checkpoint_digest
from minimm.run.trainer import Trainer, train

ROOT = Path(__file__).resolve().parents[1]
STEPS = 40
OVERRIDES: dict[str, Any] = dict(compile=False, max_episode_steps=STEPS)
GRID_ARGS = [
    "mountaincar",
    "--runs",
    "2",
    "--agents",
    "baseline,gated",
    "--no-compile",
    "--max-episode-steps",
    str(STEPS),
    "--quiet",
]


def config(episodes=2, seed=0, agent="gated"):
    return preset("mountaincar", agent, seed=seed, episodes=episodes, **OVERRIDES)


def comparable(run):
    return {k: v for k, v in run.records.items() if k != "wall_time"}


def md5s(folder):
    """md5 of every file below ``folder`` (hidden lock files left out: they hold nothing)."""
    return {
        str(p.relative_to(folder)): hashlib.md5(p.read_bytes()).hexdigest()
        for p in sorted(Path(folder).rglob("*"))
        if p.is_file() and not p.name.endswith(".lock")
    }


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
        code, line = one_line_error(
            [
                "train",
                "mountaincar",
                "--agent",
                "gated",
                "--episodes",
                "5",
                "--no-compile",
                "--max-episode-steps",
                str(STEPS),
                "--out",
                str(damaged),
                "--quiet",
            ],
            capsys,
        )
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
    for changed in (
        {"w": torch.zeros(3, 2), "n": [1, 2.0, "x", None]},
        {"w": torch.zeros(2, 3, dtype=torch.float64), "n": [1, 2.0, "x", None]},
        {"w": torch.zeros(2, 3), "n": [1, 2.5, "x", None]},
        {"w": torch.zeros(2, 3), "n": [1, 2, "x", None]},
    ):
        assert checkpoint_digest({**base, "state": changed}) != digest


# ------------------------------------------------------------------ kill -9 during writes
KILLABLE = """
import sys
from minimm.presets import preset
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
        proc = subprocess.Popen(
            [sys.executable, "-c", KILLABLE, str(out), str(episodes)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
            cwd=ROOT,
        )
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
    done = subprocess.run(
        [sys.executable, "-c", KILLABLE, str(out), str(episodes)],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        timeout=300,
    )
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
    made = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=4m", "tmpfs", str(mount)], capture_output=True, text=True
    )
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
    argv = [
        "train",
        "mountaincar",
        "--agent",
        "gated",
        "--episodes",
        "4",
        "--no-compile",
        "--max-episode-steps",
        str(STEPS),
        "--out",
        str(out),
        "--quiet",
    ]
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
    argv = [
        command,
        "mountaincar",
        "--no-compile",
        "--max-episode-steps",
        str(STEPS),
        "--episodes",
        "4",
        "--out",
        str(read_only),
        "--quiet",
    ]
    argv += ["--agent", "gated"] if command == "train" else ["--agents", "gated", "--runs", "1", "--workers", "1"]
    code, line = one_line_error(argv, capsys)
    assert code == 2 and str(read_only) in line and "not writable" in line, line
    assert md5s(read_only) == before


def test_a_read_only_folder_met_by_the_library_names_the_file(read_only):
    with pytest.raises(OSError, match="Read-only file system") as caught:
        Trainer([config(episodes=4)], out=read_only)
    assert str(read_only) in str(caught.value.filename)


# ------------------------------------------------------------------ two writers
def test_a_second_replicate_on_the_same_folder_is_one_line_before_any_worker(tmp_path, monkeypatch, capsys):
    import fcntl

    monkeypatch.setattr(local_module.mp, "get_context", lambda *a: pytest.fail("a worker was started"))
    with open(tmp_path / ".replicate.lock", "w") as held:  # what a first replicate's driver holds
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        code, line = one_line_error(["replicate", *GRID_ARGS, "--episodes", "1", "--out", str(tmp_path)], capsys)
    assert code == 2 and f"{tmp_path} is being replicated by another process" in line, line
    assert not (tmp_path / "experiment.json").exists()


def test_a_run_trained_elsewhere_stops_replicate_before_any_worker(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(local_module.mp, "get_context", lambda *a: pytest.fail("a worker was started"))
    with Trainer([config(episodes=1, agent="baseline", seed=1)], out=tmp_path):  # holds that run's lock
        code, line = one_line_error(["replicate", *GRID_ARGS, "--episodes", "1", "--out", str(tmp_path)], capsys)
    assert code == 2 and "mountaincar-baseline-seed1.json is being trained by another process" in line, line
    assert not (tmp_path / "experiment.json").exists()  # no session for a start that trained nothing


# ------------------------------------------------------------------ changed commands between resumes
@pytest.fixture(scope="module")
def two_episode_grid(tmp_path_factory):
    """The tiny grid (2 agents × 2 seeds) replicated to 2 episodes on 2 workers."""
    out = tmp_path_factory.mktemp("grid")
    replicate(
        make_grid("mountaincar", runs=2, episodes=2, agents=["baseline", "gated"], out=out, **OVERRIDES),
        workers=2,
        progress=False,
        poll_s=0.1,
    )
    return out


@pytest.mark.parametrize(
    "change, message",
    [
        (
            ["--workers", "4"],
            "--workers 4 with agents baseline,gated would train mountaincar-baseline-seed0 alone, "
            "but it started stacked, in a population that trains motivation modules",
        ),
        (
            ["--workers", "2", "--agents", "gated"],
            "--workers 2 with agents gated would train mountaincar-gated-seed0 alone, but it started stacked",
        ),
        (
            ["--workers", "2", "--runs", "1"],
            "--workers 2 with agents baseline,gated would train mountaincar-baseline-seed0 alone",
        ),
    ],
)
def test_a_resume_that_would_change_records_is_refused_naming_the_stored_deal(
    two_episode_grid, change, message, tmp_path, monkeypatch, capsys
):
    out = tmp_path / "copy"
    shutil.copytree(two_episode_grid, out)
    before = md5s(out)
    monkeypatch.setattr(local_module.mp, "get_context", lambda *a: pytest.fail("a worker was started"))
    argv = ["replicate", *GRID_ARGS, "--episodes", "3", "--out", str(out), *change]
    if "--runs" in change:
        argv.remove("--runs"), argv.remove("2")  # GRID_ARGS' own --runs 2
    code, line = one_line_error(argv, capsys)
    assert code == 2 and message in line, line
    assert "experiment.json records the grid dealt to 2 worker(s), agents baseline,gated, seeds 0-1" in line, line
    assert md5s(out) == before


def test_a_resume_of_some_seeds_in_their_classes_trains_them_as_the_whole_grid_would(two_episode_grid, tmp_path):
    """The README's way to train a grid a few seeds at a time: seed 1's two runs alone, one population as
    the whole grid dealt them ([b1 g1]), get the records the whole grid's resume gives them, seed 0 is left
    as it was, and the deal keeps every run's class, so the whole grid's command resumes after it."""
    whole, subset = tmp_path / "whole", tmp_path / "subset"
    shutil.copytree(two_episode_grid, whole)
    shutil.copytree(two_episode_grid, subset)
    assert main(["replicate", *GRID_ARGS, "--episodes", "3", "--workers", "2", "--out", str(whole)]) in (0, None)
    seed0_before = {p.name: p.read_bytes() for p in subset.glob("mountaincar-*-seed0.*")}
    argv = [a for a in GRID_ARGS if a not in ("--runs", "2")]
    assert main(["replicate", *argv, "--seeds", "1", "--episodes", "3", "--workers", "1", "--out", str(subset)]) in (
        0,
        None,
    )
    for agent in ("baseline", "gated"):
        name = f"mountaincar-{agent}-seed1.json"
        ours, theirs = load_run(subset / name), load_run(whole / name)
        assert ours.episodes == 3 and comparable(ours) == comparable(theirs), name
    assert {p.name: p.read_bytes() for p in subset.glob("mountaincar-*-seed0.*")} == seed0_before
    deal = json.loads((subset / "experiment.json").read_text())["deal"]
    assert deal["classes"] == json.loads((two_episode_grid / "experiment.json").read_text())["deal"]["classes"]
    assert main(["replicate", *GRID_ARGS, "--episodes", "3", "--workers", "2", "--out", str(subset)]) in (0, None)
    assert load_run(subset / "mountaincar-gated-seed0.json").episodes == 3


TRAIN_ARGS = ["train", "mountaincar", "--no-compile", "--max-episode-steps", str(STEPS), "--quiet"]


@pytest.fixture(scope="module")
def two_episode_population(tmp_path_factory):
    """One population of 4 (gated and baseline, seeds 0 and 1) trained by ``train`` to 2 of 3 episodes."""
    out = tmp_path_factory.mktemp("population")
    assert main([*TRAIN_ARGS, "--agent", "gated,baseline", "--seeds", "0-1", "--episodes", "2", "--out", str(out)]) == 0
    for path in out.glob("*-seed*.json"):
        data = json.loads(path.read_text())
        data["config"]["episodes"] = 3  # unfinished: the resumes below continue them
        path.write_text(json.dumps(data))
    return out


def test_a_run_records_the_population_it_starts_in(two_episode_population):
    meta = load_run(two_episode_population / "mountaincar-baseline-seed1.json").meta
    names = [f"mountaincar-{a}-seed{s}" for a in ("gated", "baseline") for s in (0, 1)]
    assert meta["started_in"] == {"stacked": True, "motivated": True, "population": names}
    assert meta["population"] == 4


@pytest.mark.parametrize(
    "change, message",
    [
        (
            ["--agent", "gated", "--seeds", "0"],
            "this command would train mountaincar-gated-seed0 alone, but it started "
            "stacked, in a population that trains motivation modules",
        ),
        (
            ["--agent", "baseline", "--seeds", "0-1"],
            "this command would train mountaincar-baseline-seed0 stacked, among "
            "baselines only, but it started stacked, in a population that trains",
        ),
        (
            ["--agent", "gated,baseline", "--seeds", "1,7"],
            "mountaincar-gated-seed1 is an eager run (--no-compile), whose "
            "records depend on every run of its population",
        ),
        (
            ["--agent", "baseline,gated", "--seeds", "0-1"],
            "it started in [mountaincar-gated-seed0, mountaincar-gated-seed1, "
            "mountaincar-baseline-seed0, mountaincar-baseline-seed1], this "
            "command would train it in [mountaincar-baseline-seed0",
        ),
    ],
)
def test_train_refuses_a_resume_in_another_population_and_keeps_the_files(
    two_episode_population, change, message, tmp_path, capsys
):
    """``train`` refuses, as ``replicate`` does, to resume a started run in another class (B4: compiled or eager),
    and an eager run beside other runs (B5: same size, other seeds; or the same runs in another order), before
    anything is written: ``meta.population`` and every record stay as they were."""
    out = tmp_path / "copy"
    shutil.copytree(two_episode_population, out)
    before = md5s(out)
    code, line = one_line_error([*TRAIN_ARGS, "--episodes", "3", "--out", str(out), *change], capsys)
    assert code == 2 and message in line and "resume it with the runs it started with" in line, line
    assert md5s(out) == before


def test_an_eager_grid_resumed_with_other_workers_is_refused_before_any_worker(
    two_episode_grid, tmp_path, monkeypatch, capsys
):
    """B5: with 1 worker instead of 2 every run keeps its class (stacked, motivated), so the deal accepts it,
    but an eager run's records depend on who shares its population: refused, nothing changed."""
    out = tmp_path / "copy"
    shutil.copytree(two_episode_grid, out)
    before = md5s(out)
    monkeypatch.setattr(local_module.mp, "get_context", lambda *a: pytest.fail("a worker was started"))
    argv = ["replicate", *GRID_ARGS, "--episodes", "3", "--workers", "1", "--out", str(out)]
    code, line = one_line_error(argv, capsys)
    assert code == 2 and "is an eager run (--no-compile)" in line and "this command would train it in [" in line, line
    assert md5s(out) == before


@pytest.mark.parametrize(
    "change, field",
    [
        (["--lr-actor", "0.001"], "lr_actor: 0.0001 in the file, 0.001 asked"),
        (["--compile"], "compile: False in the file, True asked"),
        (["--dtype", "float64"], "dtype: 'float32' in the file, 'float64' asked"),
        (["--max-episode-steps", "30"], "max_episode_steps: 40 in the file, 30 asked"),
    ],
)
def test_a_resume_with_another_setting_is_refused_naming_it(two_episode_grid, change, field, tmp_path, capsys):
    out = tmp_path / "copy"
    shutil.copytree(two_episode_grid, out)
    before = md5s(out)
    argv = [
        "train",
        "mountaincar",
        "--agent",
        "gated",
        "--seeds",
        "0-1",
        "--episodes",
        "3",
        "--no-compile",
        "--max-episode-steps",
        str(STEPS),
        "--out",
        str(out),
        "--quiet",
        *change,
    ]
    code, line = one_line_error(argv, capsys)
    assert code == 2 and field in line and "was made with another configuration" in line, line
    assert md5s(out) == before


def test_a_corrupt_experiment_file_stops_replicate_before_any_training(two_episode_grid, tmp_path, monkeypatch, capsys):
    out = tmp_path / "copy"
    shutil.copytree(two_episode_grid, out)
    (out / "experiment.json").write_bytes((out / "experiment.json").read_bytes()[:300])
    before = md5s(out)
    monkeypatch.setattr(local_module.mp, "get_context", lambda *a: pytest.fail("a worker was started"))
    code, line = one_line_error(
        ["replicate", *GRID_ARGS, "--episodes", "3", "--workers", "2", "--out", str(out)], capsys
    )
    assert code == 2 and f"{out / 'experiment.json'}: unreadable experiment file" in line, line
    assert md5s(out) == before


@pytest.mark.parametrize("command", ["train", "replicate"])
def test_a_lost_checkpoint_names_only_the_flags_of_the_command(two_episode_grid, command, tmp_path, capsys):
    out = tmp_path / "copy"
    shutil.copytree(two_episode_grid, out, ignore=shutil.ignore_patterns("mountaincar-gated-seed0.ckpt*"))
    before = md5s(out)
    argv = [
        command,
        *GRID_ARGS[:1],
        "--no-compile",
        "--max-episode-steps",
        str(STEPS),
        "--episodes",
        "3",
        "--out",
        str(out),
        "--quiet",
    ]
    argv += (
        ["--agent", "gated"] if command == "train" else ["--agents", "baseline,gated", "--runs", "2", "--workers", "2"]
    )
    code, line = one_line_error(argv, capsys)
    assert code == 2 and "mountaincar-gated-seed0.json holds 2 episodes but there is no checkpoint" in line, line
    assert ("--restart-unresumable" in line) == (command == "replicate"), line
    assert md5s(out) == before


# ------------------------------------------------------------------ a results folder counts each run once
def _copied(folder, name):
    shutil.copy(folder / "mountaincar-gated-seed0.json", folder / name)


def _relabelled(field, value):
    def edit(folder, _):
        path = folder / "mountaincar-gated-seed0.json"
        data = json.loads(path.read_text())
        data["config"][field] = value
        path.write_text(json.dumps(data))

    return edit


@pytest.mark.parametrize("command", ["table", "plot"])
@pytest.mark.parametrize(
    "edit, name, message",
    [
        (
            _copied,
            "mountaincar-gated-seed0 (copy).json",
            "mountaincar-gated-seed0 (copy).json: holds the run mountaincar-gated-seed0, whose file is "
            "mountaincar-gated-seed0.json (a copy or a renamed file would count that run twice)",
        ),
        (
            _copied,
            "old-mountaincar-gated-seed1.json",
            "old-mountaincar-gated-seed1.json: holds the run "
            "mountaincar-gated-seed0, whose file is mountaincar-gated-seed0.json",
        ),
        (
            _relabelled("agent", "baseline"),
            None,
            "mountaincar-gated-seed0.json: its configuration is the run "
            "mountaincar-baseline-seed0, its 'run' field says 'mountaincar-gated-seed0'",
        ),
        (
            _relabelled("seed", 1),
            None,
            "its configuration is the run mountaincar-gated-seed1, its 'run' field says 'mountaincar-gated-seed0'",
        ),
    ],
)
def test_a_copied_or_relabelled_run_file_is_refused_naming_it(
    two_episode_grid, command, edit, name, message, tmp_path, capsys
):
    """Each run counts once: a copy of a run file, or a file whose configuration names another run, is
    refused by ``table`` and ``plot`` before anything is counted (the grid has 2 gated runs, never 4)."""
    out = tmp_path / "copy"
    shutil.copytree(two_episode_grid, out)
    edit(out, name)
    before = md5s(out)
    code, line = one_line_error([command, str(out)], capsys)
    assert code == 2 and message in line and "move it out of the folder" in line, line
    assert md5s(out) == before


def test_a_resume_next_to_a_relabelled_file_is_refused_and_changes_nothing(two_episode_grid, tmp_path, capsys):
    out = tmp_path / "copy"
    shutil.copytree(two_episode_grid, out)
    _relabelled("seed", 1)(out, None)
    before = md5s(out)
    argv = [
        "train",
        "mountaincar",
        "--agent",
        "gated",
        "--seeds",
        "0",
        "--episodes",
        "3",
        "--no-compile",
        "--max-episode-steps",
        str(STEPS),
        "--out",
        str(out),
        "--quiet",
    ]
    code, line = one_line_error(argv, capsys)
    assert code == 2 and "its configuration is the run mountaincar-gated-seed1" in line, line
    assert md5s(out) == before


def test_two_files_of_one_run_are_refused_naming_both(two_episode_grid, tmp_path, capsys):
    out = tmp_path / "copy"
    shutil.copytree(two_episode_grid, out)
    _copied(out, "mountaincar-gated-seed0 (copy).json")
    before = md5s(out)
    code, line = one_line_error(["table", str(out)], capsys)
    assert code == 2, line
    assert f"{out / 'mountaincar-gated-seed0 (copy).json'}: holds the run mountaincar-gated-seed0" in line, line
    assert f"{out / 'mountaincar-gated-seed0.json'} holds that run too; move it out of the folder" in line, line
    assert md5s(out) == before


def _record_edited(folder, field, episode, raw):
    """Write ``raw`` (JSON text) as ``field`` of ``episode`` (counted from 1) in gated seed 0's run file."""
    path = folder / "mountaincar-gated-seed0.json"
    data = json.loads(path.read_text())
    data["records"][field][episode - 1] = "@@"
    path.write_text(json.dumps(data).replace('"@@"', raw))


@pytest.mark.parametrize("command", ["table", "train"])
@pytest.mark.parametrize(
    "field, raw, words",
    [
        ("test_return", '"1.5"', 'test_return of episode 2 is "1.5", not a number'),
        ("updates", "null", "updates of episode 2 is null, not a number"),
        ("train_length", "true", "train_length of episode 2 is true, not a number"),
        ("wall_time", "[1.0]", "wall_time of episode 2 is [1.0], not a number"),
        (
            "test_return",
            "NaN",
            "non-finite values in ['test_return'] (test_return of episode 2 is NaN; the format "
            "holds finite numbers only)",
        ),
        (
            "intrinsic_return",
            "-Infinity",
            "intrinsic_return of episode 2 is -Infinity; the format holds finite numbers",
        ),
        ("test_return", "1e400", "test_return of episode 2 is Infinity; the format holds finite numbers only"),
    ],
)
def test_a_value_that_is_no_finite_number_is_refused_naming_the_file_and_the_field(
    two_episode_population, command, field, raw, words, tmp_path, capsys
):
    """The format holds finite JSON numbers only (minimm writes every value as a float, with
    ``allow_nan=False``): a string, a boolean, null, a list, NaN or an infinity is an edited file, which
    neither a table counts nor a resume rewrites (``float("1.5")`` and ``float(True)`` would pass)."""
    out = tmp_path / "copy"
    shutil.copytree(two_episode_population, out)
    _record_edited(out, field, 2, raw)
    before = md5s(out)
    argv = (
        ["table", str(out)]
        if command == "table"
        else [*TRAIN_ARGS, "--agent", "gated,baseline", "--seeds", "0-1", "--episodes", "3", "--out", str(out)]
    )
    code, line = one_line_error(argv, capsys)
    assert code == 2 and f"{out / 'mountaincar-gated-seed0.json'}: corrupt results file, " in line, line
    assert words in line, line
    assert md5s(out) == before


def test_a_records_file_edited_after_its_checkpoint_is_refused_on_resume_naming_both(
    two_episode_population, tmp_path, capsys
):
    """A valid number changed by hand (which would move a table's mean without a word) differs from the copy
    of the records the checkpoint carries: the resume is refused, naming both files, and nothing is written."""
    out = tmp_path / "copy"
    shutil.copytree(two_episode_population, out)
    original = load_run(out / "mountaincar-gated-seed0.json").records["test_return"][0]
    _record_edited(out, "test_return", 1, "1234.5")
    before = md5s(out)
    code, line = one_line_error(
        [*TRAIN_ARGS, "--agent", "gated,baseline", "--seeds", "0-1", "--episodes", "3", "--out", str(out)], capsys
    )
    assert code == 2, line
    assert (
        f"{out / 'mountaincar-gated-seed0.json'}: its records differ from the copy its checkpoint "
        f"mountaincar-gated-seed0.ckpt carries (test_return of episode 1: 1234.5 in the file, {original!r} "
        "in the checkpoint), so the file was edited"
    ) in line, line
    assert md5s(out) == before


def _emptied(folder, *names):
    for name in names:
        path = folder / f"{name}.json"
        data = json.loads(path.read_text())
        data["records"] = {k: [] for k in data["records"]}
        data["episodes"] = 0
        path.write_text(json.dumps(data))


def test_table_says_which_files_it_left_out(two_episode_grid, tmp_path, capsys):
    """A run file without episodes is not counted, and the table says so in one line on stderr."""
    out = tmp_path / "copy"
    shutil.copytree(two_episode_grid, out)
    _emptied(out, "mountaincar-baseline-seed1")
    before = md5s(out)
    assert main(["table", str(out)]) == 0
    captured = capsys.readouterr()
    assert captured.err.splitlines() == [
        "minimm: table of 3 run file(s); left out 1 file(s): mountaincar-baseline-seed1.json (no episodes yet)"
    ], captured.err
    assert re.search(r"mountaincar\s+baseline\s+seed 0 ", captured.out), captured.out
    assert not re.search(r"mountaincar\s+baseline\s+seed 1 ", captured.out), captured.out  # not counted
    assert md5s(out) == before


def test_table_that_counts_nothing_says_why_and_returns_1(two_episode_grid, tmp_path, capsys):
    out = tmp_path / "copy"
    shutil.copytree(two_episode_grid, out)
    _emptied(out, *(f"mountaincar-{a}-seed{s}" for a in ("baseline", "gated") for s in (0, 1)))
    before = md5s(out)
    code, line = one_line_error(["table", str(out)], capsys)
    assert code == 1 and capsys.readouterr().out == "", line
    assert line == (
        f"{out}: no run files with episodes (*-seed*.json), nothing counted; left out 4 file(s): "
        "mountaincar-baseline-seed0.json (no episodes yet), mountaincar-baseline-seed1.json (no episodes "
        "yet), mountaincar-gated-seed0.json (no episodes yet), mountaincar-gated-seed1.json (no episodes "
        "yet)"
    ), line
    assert md5s(out) == before


# ------------------------------------------------------------------ the other cases of the review, one line each
def test_stray_files_in_a_results_folder_are_one_line_and_not_counted(two_episode_grid, tmp_path, capsys):
    """``notes.txt`` holds no results and is not mentioned; a ``foo.json`` could be results under another
    name: the table counts the 4 runs and names it in one line."""
    out = tmp_path / "copy"
    shutil.copytree(two_episode_grid, out)
    (out / "notes.txt").write_text("seed 1 was slow\n")
    (out / "foo.json").write_text('{"a": 1}')
    before = md5s(out)
    assert main(["table", str(out)]) == 0
    captured = capsys.readouterr()
    assert captured.err.splitlines() == [
        "minimm: table of 4 run file(s); left out 1 file(s): foo.json (not a run "
        "file: its name is not ENV-AGENT-seedN.json)"
    ], captured.err
    assert "Traceback" not in captured.err and "baseline" in captured.out
    assert md5s(out) == before


def test_replicate_reports_its_own_runs_whatever_else_lies_in_its_folder(two_episode_grid, tmp_path, capsys):
    """A stray ``notes-seed1.json`` (a name like a run file's, no run inside) is no run of the grid: the table
    ``replicate`` ends with is of the grid's own runs, so a successful session ends with status 0."""
    out = tmp_path / "copy"
    shutil.copytree(two_episode_grid, out)
    (out / "notes-seed1.json").write_text("[1, 2]")
    (out / "notes.txt").write_text("hello\n")
    before = md5s(out)
    assert main(["replicate", *GRID_ARGS, "--episodes", "2", "--workers", "2", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert captured.err == "", captured.err
    assert "every run of the grid (4) has its episodes; nothing left to do" in captured.out
    assert md5s(out) == before


@pytest.mark.parametrize(
    "edit, words",
    [
        (
            lambda deal: deal["classes"].update({"mountaincar-gated-seed0": "x"}),
            'its deal gives mountaincar-gated-seed0 the class "x", not two booleans [stacked, motivated]',
        ),
        (
            lambda deal: deal["classes"].update({"mountaincar-gated-seed0": [True]}),
            "its deal gives mountaincar-gated-seed0 the class [true], not two booleans [stacked, motivated]",
        ),
        (lambda deal: deal.update(seeds="0-1"), 'its deal gives as its seeds "0-1", not a list of whole numbers'),
        (lambda deal: deal.update(workers=None, agents=[1]), "its deal gives as its agents [1], not a list of names"),
    ],
)
def test_a_mangled_deal_is_one_line_before_any_worker(two_episode_grid, edit, words, tmp_path, monkeypatch, capsys):
    """A class replaced by ``"x"`` in ``experiment.json`` (or other mangled fields of the deal) is refused
    naming the field, before the deal is read for a resume."""
    out = tmp_path / "copy"
    shutil.copytree(two_episode_grid, out)
    data = json.loads((out / "experiment.json").read_text())
    edit(data["deal"])
    (out / "experiment.json").write_text(json.dumps(data, indent=1))
    before = md5s(out)
    monkeypatch.setattr(local_module.mp, "get_context", lambda *a: pytest.fail("a worker was started"))
    code, line = one_line_error(
        ["replicate", *GRID_ARGS, "--episodes", "3", "--workers", "2", "--out", str(out)], capsys
    )
    assert code == 2 and f"{out / 'experiment.json'}: not an experiment file minimm replicate wrote" in line, line
    assert words in line and "it is not overwritten" in line, line
    assert md5s(out) == before


@pytest.mark.parametrize("command", ["table", "plot"])
def test_a_closed_pipe_ends_quietly(two_episode_grid, command, tmp_path):
    """``minimm table DIR | head -1``: the reader here is gone before anything is written (so every write
    meets the closed pipe): no traceback, nothing on stderr, the status of a process a closed pipe ends
    (128 + SIGPIPE), files as they were."""
    out = tmp_path / "copy"
    shutil.copytree(two_episode_grid, out)
    argv = [command, str(out)] + (["--out", str(tmp_path / "curves.png")] if command == "plot" else [])
    before = md5s(out)
    read, write = os.pipe()
    os.close(read)
    try:
        done = subprocess.run(
            [sys.executable, "-m", "minimm", *argv],
            stdout=write,
            stderr=subprocess.PIPE,
            text=True,
            cwd=ROOT,
            timeout=300,
            env={**os.environ, "OMP_NUM_THREADS": "1"},
        )
    finally:
        os.close(write)
    assert done.returncode == 128 + signal.SIGPIPE and done.stderr == "", done.stderr
    assert md5s(out) == before


def test_a_refused_replace_names_the_file_not_its_temporary(tmp_path, monkeypatch):
    """An immutable records file (``chattr +i``) refuses the rename that would rewrite it: the error (the
    command's one line, ``FILE: Operation not permitted``) names that file, not the hidden temporary one, and
    no temporary is left."""
    from minimm.run.records import atomic_write_bytes

    path = tmp_path / "mountaincar-gated-seed0.json"
    path.write_bytes(b"old")

    def refused(src, dst):
        raise PermissionError(errno.EPERM, "Operation not permitted", src, dst)

    monkeypatch.setattr(os, "replace", refused)
    with pytest.raises(PermissionError) as caught:
        atomic_write_bytes(path, b"new")
    monkeypatch.undo()
    assert caught.value.filename == str(path) and caught.value.strerror == "Operation not permitted"
    assert path.read_bytes() == b"old" and list(tmp_path.iterdir()) == [path]


CTRL_C = (
    "import runpy, signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
    "sys.argv = ['minimm', *sys.argv[1:]]; runpy.run_module('minimm', run_name='__main__')"
)


def start_minimm(argv):
    """``python -m minimm ARGV`` in a process group of its own, with Ctrl-C's default handler whatever the
    test runner's (a background job's ignores it)."""
    return subprocess.Popen(
        [sys.executable, "-c", CTRL_C, *argv],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        env={**os.environ, "OMP_NUM_THREADS": "1"},
    )


def wait_for_runs(proc, out, names, timeout=180.0):
    deadline = time.monotonic() + timeout
    while not all((out / f"{n}.json").exists() for n in names):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no run files appeared"
        time.sleep(0.05)


def ctrl_c_twice(proc, gap):
    os.killpg(proc.pid, signal.SIGINT)  # a terminal's Ctrl-C reaches the whole process group
    time.sleep(gap)
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
    try:
        return proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)


def checkpointed_at_the_stop(out, configs, together=True):
    """Each run's checkpoint holds the episodes its records file holds, past the first checkpoint (episode 1):
    the stop-time checkpoints were written. ``together``: one population, whose 40-step episodes end
    together, so every run stopped at the same episode."""
    at = {}
    for c in configs:
        records = load_run(out / f"{run_name(c)}.json").episodes
        checkpoint = int(RunStore(out, c).load_checkpoint()["episodes"])
        assert records == checkpoint, (run_name(c), records, checkpoint)
        at[run_name(c)] = records
    assert min(at.values()) >= 2 and (len(set(at.values())) == 1 or not together), at
    return at


POPULATION = [
    preset("mountaincar", a, seed=s, episodes=400, **OVERRIDES) for a in ("gated", "baseline") for s in (0, 1)
]


@pytest.mark.parametrize("gap", [0.02, 0.2])
def test_a_second_ctrl_c_on_train_cannot_cut_the_stop_time_checkpoints_short(gap, tmp_path):
    """Ctrl-C asks the trainer to stop, and a second one only asks again: it cannot interrupt the stop-time
    checkpoints, which every run gets."""
    out = tmp_path / "train"
    proc = start_minimm(
        [
            *TRAIN_ARGS[:2],
            "--agent",
            "gated,baseline",
            "--seeds",
            "0-1",
            "--episodes",
            "400",
            *TRAIN_ARGS[2:],
            "--out",
            str(out),
        ]
    )
    wait_for_runs(proc, out, [run_name(c) for c in POPULATION])
    time.sleep(2.0)  # some episodes after the first checkpoint (episode 1); the next is due at the stop
    _, stderr = ctrl_c_twice(proc, gap)
    assert proc.returncode == 130, stderr
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert lines == [
        "minimm: interrupted; every run is checkpointed at its last episode end: run the same command again to resume"
    ], stderr
    checkpointed_at_the_stop(out, POPULATION)


def test_a_second_ctrl_c_on_replicate_still_records_the_sitting(tmp_path):
    """The driver ignores every signal after the first until the session is recorded: a second Ctrl-C cannot
    interrupt its wait for the workers' checkpoints, nor keep the sitting out of ``experiment.json``."""
    out = tmp_path / "grid"
    proc = start_minimm(["replicate", *GRID_ARGS, "--episodes", "400", "--workers", "2", "--out", str(out)])
    wait_for_runs(proc, out, [run_name(c) for c in POPULATION])
    time.sleep(2.0)
    _, stderr = ctrl_c_twice(proc, 0.2)
    assert proc.returncode == 130, stderr
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert lines == ["minimm: interrupted; run the same command again to resume from the last checkpoints"], stderr
    (session,) = json.loads((out / "experiment.json").read_text())["sessions"]
    assert session["wall_time_s"] > 0 and session["agent_steps_per_s"] > 0
    checkpointed_at_the_stop(out, POPULATION, together=False)  # two populations of 2


# ------------------------------------------------------------------ workers that fail
def test_a_workers_error_is_reported_once_and_a_failed_start_records_no_session(tmp_path, capsys):
    """A damaged state set is read only by the workers (snapshots): their error comes back as one line that
    says retrying will not help, and the start that trained nothing adds no session."""
    (tmp_path / "stateset.npz").write_bytes(b"not an npz")
    before = md5s(tmp_path)
    code, line = one_line_error(
        [
            "replicate",
            *GRID_ARGS,
            "--episodes",
            "1",
            "--workers",
            "1",
            "--agents",
            "gated",
            "--runs",
            "1",
            "--snapshot-every",
            "1",
            "--out",
            str(tmp_path),
        ],
        capsys,
    )
    assert code == 2, line
    assert "1 of 1 worker(s) failed (mountaincar-gated-seed0)" in line and "stateset.npz" in line, line
    assert "starting again will not help until the file is dealt with" in line, line
    assert "resume on the next start" not in line
    assert md5s(tmp_path)["stateset.npz"] == before["stateset.npz"]
    assert json.loads((tmp_path / "experiment.json").read_text())["sessions"] == []


@pytest.mark.parametrize(
    "error, retry, words",
    [
        (
            OSError(28, "No space left on device", "/x/run.ckpt"),
            True,
            "/x/run.ckpt: No space left on device; the runs resume from their last checkpoints once there is room",
        ),
        (OSError(30, "Read-only file system", "/x/.run.lock"), False, "starting again will not help until the folder"),
        (ResultsError("/x/run.json is being trained by another process"), True, "start again once it has ended"),
        (ValueError("checkpoint_seconds must be >= 0"), False, "will not help with these settings"),
        (KeyError("a bug"), False, "KeyError: 'a bug'"),
    ],
)
def test_a_worker_reports_its_error_and_whether_retrying_helps(error, retry, words, monkeypatch):
    import multiprocessing

    def fails(*args):
        raise error

    monkeypatch.setattr(local_module, "_train_population", fails)
    receive, send = multiprocessing.Pipe(duplex=False)
    with pytest.raises(SystemExit) as stop:
        local_module._worker([config()], "unused", os.getpid(), report=send)
    assert stop.value.code == 1
    report = receive.recv()
    assert report["retry"] is retry and words in report["message"], report
    assert (report["traceback"] is not None) == isinstance(error, KeyError)  # a fault keeps its traceback

    class Exited:
        exitcode = 1

    failure = local_module._failure([[config()]], [Exited()], [(FakeConnection(report), None)], [0])
    assert failure.retry is retry and words in str(failure) and "\n" not in str(failure)


class FakeConnection:
    def __init__(self, report):
        self.report = report

    def poll(self):
        return self.report is not None

    def recv(self):
        return self.report


def test_a_killed_worker_says_its_runs_resume():
    class Killed:
        exitcode = -signal.SIGKILL

    failure = local_module._failure([[config()]], [Killed()], [(FakeConnection(None), None)], [0])
    assert failure.retry and "a worker was killed by SIGKILL; its runs resume from their last checkpoints" in str(
        failure
    )


# ------------------------------------------------------------------ sizes
def test_buffers_that_cannot_fit_in_memory_are_one_line_before_anything_is_allocated(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(local_module.mp, "get_context", lambda *a: pytest.fail("a worker was started"))
    for command, extra in (("train", ["--agent", "gated"]), ("replicate", ["--agents", "gated", "--runs", "2"])):
        code, line = one_line_error(
            [
                command,
                "mountaincar",
                *extra,
                "--buffer-size",
                "100000000000",
                "--episodes",
                "1",
                "--no-compile",
                "--out",
                str(tmp_path / command),
                "--quiet",
            ],
            capsys,
        )
        assert code == 2 and "GiB of replay buffers, more than the" in line and "--buffer-size" in line, line
        assert not list((tmp_path / command).glob("*.json")) if (tmp_path / command).exists() else True


def test_a_replicate_refused_for_memory_leaves_no_folder_it_made(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(local_module.mp, "get_context", lambda *a: pytest.fail("a worker was started"))
    out = tmp_path / "new" / "grid"
    code, line = one_line_error(
        [
            "replicate",
            "mountaincar",
            "--agents",
            "gated",
            "--runs",
            "2",
            "--buffer-size",
            "100000000000",
            "--episodes",
            "1",
            "--no-compile",
            "--out",
            str(out),
            "--quiet",
        ],
        capsys,
    )
    assert code == 2 and "GiB of replay buffers, more than the" in line, line
    assert not out.exists() and list((tmp_path / "new").iterdir()) == []
    existing = tmp_path / "existing"  # a folder that was there stays, and so does its lock file
    existing.mkdir()
    code, line = one_line_error(
        [
            "replicate",
            "mountaincar",
            "--agents",
            "gated",
            "--runs",
            "2",
            "--buffer-size",
            "100000000000",
            "--episodes",
            "1",
            "--no-compile",
            "--out",
            str(existing),
            "--quiet",
        ],
        capsys,
    )
    assert code == 2 and existing.is_dir()


def test_the_replay_estimate_is_the_buffers_size():
    import dataclasses

    from minimm.agent.population import PopulationAgent
    from minimm.run.memory import replay_bytes

    for c in (
        config(),
        preset(
            "mountaincar",
            "gated",
            buffer_size=500,
            motivation_buffer_size=300,
            motivation_training="replay",
            dtype="float64",
            compile=False,
        ),
    ):
        population = [c, dataclasses.replace(c, seed=1)]
        agent = PopulationAgent(population, 2, 1)
        buffers = {id(agent.buffer): agent.buffer, id(agent.motivation_buffer): agent.motivation_buffer}
        held = sum(b.data.numel() * b.data.element_size() for b in buffers.values())
        assert replay_bytes(population, 2, 1) == held


@pytest.mark.parametrize(
    "argv, message",
    [
        (["train", "mountaincar", "--seeds", "0-99999"], "at most 1000 seeds in one command"),
        (["train", "mountaincar", "--seeds", "0-99999999999999"], "at most 1000 seeds in one command"),
        (["replicate", "mountaincar", "--seeds", "0-1000"], "at most 1000 seeds in one command"),
        (
            ["replicate", "mountaincar", "--checkpoint-seconds", "-1"],
            "--checkpoint-seconds: must be a finite number >= 0",
        ),
        (["replicate", "mountaincar", "--checkpoint-seconds", "nan"], "--checkpoint-seconds: must be a finite number"),
        (["replicate", "mountaincar", "--agents", "gated,gated"], "agent 'gated' given twice"),
        (["train", "mountaincar", "--agent", "gated,gated"], "agent 'gated' given twice"),
        (["train", "mountaincar", "--noise-sigma", "nan"], "noise_sigma must be finite, got nan"),
        (["train", "mountaincar", "--eps-fm", "nan"], "eps_fm must be finite, got nan"),
        (["train", "mountaincar", "--out", ""], "--out: the output folder is empty"),
        (["train", "mountaincar", "--out", "x" * 300], f"--out: {'x' * 60}…{'x' * 60}: File name too long"),
        (["replicate", "mountaincar", "--out", "/".join(["y" * 200] * 25)], "File name too long"),
        (["stateset", "mountaincar", "--out", "s", "--grid", "0,0"], "the grid needs at least 2 × 2 points, got 0 × 0"),
        (["stateset", "mountaincar", "--out", "s", "--grid", "1,5"], "the grid needs at least 2 × 2 points, got 1 × 5"),
        (["stateset", "mountaincar", "--out", "s", "--grid=-5,3"], "the grid needs at least 2 × 2 points, got -5 × 3"),
        (["stateset", "mountaincar", "--out", "s", "--grid", "a,b"], "--grid: expected two whole numbers like 20,20"),
    ],
)
def test_bad_values_are_one_line_and_write_nothing(argv, message, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code, line = one_line_error(argv, capsys)
    assert code == 2 and message in line, line
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------ Ray's start under load
def test_a_local_ray_start_that_times_out_is_tried_again_and_other_errors_are_raised(monkeypatch):
    import minimm.grid.ray_backend as ray_backend

    class FakeRay:
        def __init__(self, errors):
            self.errors, self.inits, self.shutdowns = list(errors), 0, 0

        def is_initialized(self):
            return False

        def init(self, **kwargs):
            self.inits += 1
            if self.errors:
                raise self.errors.pop(0)

        def shutdown(self):
            self.shutdowns += 1

    timeout = Exception("The current node timed out during startup. This could happen because ...")
    fake = FakeRay([timeout, timeout])
    monkeypatch.setattr(ray_backend, "import_ray", lambda: fake)
    assert ray_backend.start_ray(num_cpus=1) and fake.inits == 3 and fake.shutdowns == 2
    fake = FakeRay([timeout] * ray_backend.START_ATTEMPTS)
    monkeypatch.setattr(ray_backend, "import_ray", lambda: fake)
    with pytest.raises(Exception, match="timed out during startup"):
        ray_backend.start_ray(num_cpus=1)
    fake = FakeRay([RuntimeError("no raylet binary")])
    monkeypatch.setattr(ray_backend, "import_ray", lambda: fake)
    with pytest.raises(RuntimeError, match="no raylet binary"):
        ray_backend.start_ray(num_cpus=1)
    assert fake.inits == 1  # not retried
