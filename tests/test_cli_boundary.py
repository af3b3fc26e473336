"""The command line refuses unusable values before any work, in one line, and `minimm train` stops
cleanly on SIGTERM with every run checkpointed."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from minimm.cli import main


@pytest.mark.parametrize(
    "argv, message",
    [
        (["train", "mountaincar", "--threads", "0"], "--threads: must be at least 1, got 0"),
        (["replicate", "mountaincar", "--workers", "0"], "--workers: must be at least 1, got 0"),
        (["replicate", "mountaincar", "--workers", "-2"], "--workers: must be at least 1, got -2"),
        (["train", "mountaincar", "--episodes", "1.5"], "--episodes: expected a whole number, got '1.5'"),
        (["train", "mountaincar", "--out", ""], "--out: the output folder is empty"),
        (["train", "mountaincar", "--sigma", "nan"], "sigma must be finite, got nan"),
        (["train", "mountaincar", "--lr-critic", "inf"], "lr_critic must be finite, got inf"),
        (["stateset", "mountaincar", "--out", "x", "--clusters", "0"], "--clusters: must be at least 1, got 0"),
    ],
)
def test_bad_values_are_one_line_errors(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    try:
        code = main(argv)
    except SystemExit as stop:  # argparse's own errors
        code = stop.code
    err = capsys.readouterr().err
    assert code == 2 and message in err, err
    assert "Traceback" not in err
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_an_output_path_that_is_a_file_is_refused(tmp_path, capsys):
    target = tmp_path / "results.txt"
    target.write_text("keep me")
    with pytest.raises(SystemExit) as stop:
        main(["train", "mountaincar", "--out", str(target)])
    assert stop.value.code == 2 and "is a file, not a folder" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["train", "mountaincar", "--out", str(target / "below")])
    assert "is a file, so" in capsys.readouterr().err
    assert target.read_text() == "keep me"


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write into a read-only folder")
def test_a_read_only_output_folder_is_refused(tmp_path, capsys):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        with pytest.raises(SystemExit):
            main(["train", "mountaincar", "--out", str(locked / "runs")])
        assert "is not writable" in capsys.readouterr().err
    finally:
        locked.chmod(0o700)


def test_train_checkpoints_and_exits_on_sigterm(tmp_path):
    out = tmp_path / "runs"
    command = [
        sys.executable,
        "-m",
        "minimm",
        "train",
        "mountaincar",
        "--agent",
        "gated",
        "--episodes",
        "200",
        "--no-compile",
        "--max-episode-steps",
        "50",
        "--out",
        str(out),
        "--quiet",
    ]
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    records = out / "mountaincar-gated-seed0.json"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if records.exists() and json.loads(records.read_text())["episodes"] >= 2:
            break
        time.sleep(0.2)
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert "stopped by SIGTERM" in err and "Traceback" not in err
    stopped_at = json.loads(records.read_text())["episodes"]
    assert 2 <= stopped_at < 200
    assert (out / "mountaincar-gated-seed0.ckpt").exists()
    # The same command resumes from the checkpoint: the records go on from where they stopped.
    resumed = subprocess.run(
        command[:8] + [str(stopped_at + 3)] + command[9:], capture_output=True, text=True, timeout=300
    )
    assert resumed.returncode == 0, resumed.stderr
    assert json.loads(records.read_text())["episodes"] == stopped_at + 3


def test_train_runs_on_the_threads_it_is_given(tmp_path, capsys):
    import torch

    from minimm.run.records import load_run

    before = torch.get_num_threads()
    out = tmp_path / "runs"
    code = main(
        [
            "train",
            "mountaincar",
            "--agent",
            "baseline",
            "--episodes",
            "1",
            "--no-compile",
            "--max-episode-steps",
            "5",
            "--threads",
            "2",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert code == 0, capsys.readouterr().err
    assert load_run(out / "mountaincar-baseline-seed0.json").meta["torch_threads"] == 2
    assert torch.get_num_threads() == before  # restored after the run
