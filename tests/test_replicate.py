"""The replication runner (`minimm replicate`): complete results, resume after kill -9, SIGTERM, corrupt files."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
from bits import needs_portable_bits

import minimm
import minimm.grid.local as replicate_module
import minimm.grid.progress as progress_module
from minimm import __version__, kernels
from minimm.cli import main
from minimm.errors import ResultsError
from minimm.grid.experiment import code_revision
from minimm.grid.local import replicate
from minimm.grid.plan import Grid, make_grid, populations, regroup, run_classes, split
from minimm.presets import preset
from minimm.run.records import RECORD_FIELDS, RunRecords, load_run, run_name
from minimm.run.store import RunStore

ROOT = Path(__file__).resolve().parents[1]

# 2 runs × 2 agents of short episodes, on both cores: a few seconds of training.
AGENTS, RUNS, EPISODES, STEPS = ("baseline", "gated"), 2, 5, 40
OVERRIDES = dict(compile=False, max_episode_steps=STEPS)
CLI_ARGS = [
    "mountaincar",
    "--runs",
    str(RUNS),
    "--agents",
    ",".join(AGENTS),
    "--episodes",
    str(EPISODES),
    "--no-compile",
    "--max-episode-steps",
    str(STEPS),
    "--workers",
    "2",
    "--quiet",
]


def tiny_grid(out):
    return make_grid("mountaincar", runs=RUNS, episodes=EPISODES, agents=AGENTS, out=out, **OVERRIDES)


def comparable(run):
    return {k: v for k, v in run.records.items() if k != "wall_time"}


def episodes_on_disk(out):
    counts = {}
    for c in tiny_grid(out).configs:
        path = Path(out) / f"{run_name(c)}.json"
        try:
            counts[run_name(c)] = load_run(path).episodes if path.exists() else 0
        except ResultsError:  # caught mid-write by a reader: not yet
            counts[run_name(c)] = 0
    return counts


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    """The tiny grid trained in one go by the runner, each population to its end: its directory. Not regrouped,
    here and in the resumes compared with it: in eager float32 on AVX2 a regrouped run that trains its last
    episodes beside passengers only gets other last bits
    (test_a_regrouped_grid_gives_the_records_of_populations_that_never_change), and whether a round ends
    early depends on which worker finishes first."""
    out = tmp_path_factory.mktemp("uninterrupted")
    replicate(tiny_grid(out), workers=2, progress=False, poll_s=0.1, regroup_runs=False)
    return out


def start_cli(out):
    """`python -m minimm replicate …` in its own process group (so the workers can be killed with it)."""
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.Popen(
        [sys.executable, "-m", "minimm", "replicate", *CLI_ARGS, "--out", str(out)],
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def wait_for_first_checkpoint(proc, out, timeout=120.0):
    """Poll until some run has a checkpoint while none is finished; returns the episodes on disk then."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if any(Path(out).glob("*.ckpt")):
            return episodes_on_disk(out)
        if proc.poll() is not None:
            raise AssertionError(f"replicate ended before its first checkpoint: {proc.communicate()}")
        time.sleep(0.02)
    raise AssertionError("no checkpoint appeared")


def wait_until_group_gone(pgid, timeout=60.0):
    """The process group is empty: the runner and all its workers have exited."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.05)
    raise AssertionError(f"processes of group {pgid} still alive after {timeout} s")


def test_split_deals_runs_alternately():
    configs = [preset("mountaincar", a, seed=s) for a in AGENTS for s in range(RUNS)]
    names = lambda groups: [[(c.agent, c.seed) for c in g] for g in groups]  # noqa: E731
    assert names(split(configs, 2)) == [[("baseline", 0), ("gated", 0)], [("baseline", 1), ("gated", 1)]]
    assert names(split(configs, 3)) == [[("baseline", 0), ("gated", 1)], [("baseline", 1)], [("gated", 0)]]
    assert len(split(configs, 10)) == 4 and len(split(configs, 0)) == 1


def test_a_resumed_grid_keeps_its_populations_finished_runs_included(uninterrupted, tmp_path):
    """Resuming re-deals the whole grid, so every unfinished run shares the population it started in."""
    names = lambda groups: [[(c.agent, c.seed) for c in g] for g in groups]  # noqa: E731
    for p in uninterrupted.glob("mountaincar-gated-*"):  # the gated runs finished, the baselines not started
        (tmp_path / p.name).write_bytes(p.read_bytes())
    grid = tiny_grid(tmp_path)
    assert names(populations(grid, 2)) == names(split(grid.configs, 2))
    assert names(populations(grid, 2)) == [[("baseline", 0), ("gated", 0)], [("baseline", 1), ("gated", 1)]]
    assert names(populations(grid, 4)) == [[("baseline", 0)], [("baseline", 1)]]  # all-finished groups dropped
    assert populations(tiny_grid(uninterrupted), 2) == []


def test_grid_completes_with_every_file_and_the_experiment_record(uninterrupted):
    grid = tiny_grid(uninterrupted)
    runs = {run_name(c): load_run(uninterrupted / f"{run_name(c)}.json") for c in grid.configs}
    assert sorted(runs) == [
        "mountaincar-baseline-seed0",
        "mountaincar-baseline-seed1",
        "mountaincar-gated-seed0",
        "mountaincar-gated-seed1",
    ]
    for run in runs.values():
        assert run.episodes == EPISODES and all(len(v) == EPISODES for v in run.records.values())
        assert all(1 <= n <= STEPS for n in run.records["train_length"] + run.records["test_length"])
        assert (uninterrupted / f"{run_name(run.config)}.ckpt").exists()
    experiment = json.loads((uninterrupted / "experiment.json").read_text())
    assert experiment["environment"] == "mountaincar" and experiment["minimm_version"] == __version__
    assert (
        experiment["configuration"]["max_episode_steps"] == STEPS
        and experiment["configuration"]["episodes"] == EPISODES
    )
    assert "agent" not in experiment["configuration"] and "seed" not in experiment["configuration"]
    assert experiment["agents"] == list(AGENTS) and experiment["seeds"] == list(range(RUNS))
    assert experiment["machine"]["cores"] == os.cpu_count()
    (session,) = experiment["sessions"]
    assert session["workers"] == 2 and "backend" not in session
    assert session["code"] == code_revision()
    assert session["cpu_capability"] == torch.backends.cpu.get_cpu_capability()  # whose float32 rounding
    assert session["kernels"] == kernels.PORTABLE_NAME and session["cpu_best"] in ("AVX512", "AVX2", "DEFAULT")
    assert session["MKL_CBWR"] == session["MKL_ENABLE_INSTRUCTIONS"] == session["ONEDNN_MAX_CPU_ISA"] == "AVX2"
    assert session["mkl_branch"] == kernels.mkl_branch() and session["cpu_vendor"] == kernels.cpu_vendor()
    assert experiment["wall_time_s"] == session["wall_time_s"] > 0
    # agent-steps/s is the training steps the records hold over the session's wall time
    steps = sum(sum(r.records["train_length"]) for r in runs.values())
    assert session["agent_steps_per_s"] == pytest.approx(steps / session["wall_time_s"], rel=0.05)


def test_a_session_records_the_code_it_started_with(tmp_path, monkeypatch):
    revisions = iter(["started-with", "changed-meanwhile"])
    monkeypatch.setattr(replicate_module, "code_revision", lambda: next(revisions))
    grid = make_grid("mountaincar", runs=1, episodes=1, agents=["baseline"], out=tmp_path, **OVERRIDES)
    replicate(grid, workers=1, progress=False, poll_s=0.1)
    (session,) = json.loads((tmp_path / "experiment.json").read_text())["sessions"]
    assert session["code"] == "started-with"


def test_code_revision_names_the_checkout_or_nothing(tmp_path, monkeypatch):
    revision = code_revision()
    if (Path(minimm.__file__).resolve().parent.parent / ".git").exists():
        assert revision is not None and len(revision.split("-")[0]) == 12
    monkeypatch.setattr(subprocess, "run", lambda *a, **k: (_ for _ in ()).throw(OSError("no git")))
    assert code_revision() is None


def test_each_population_trains_as_split_says(uninterrupted):
    """The worker processes change nothing: a population trained here gives the runner's records."""
    from minimm.run.trainer import train

    population = split(tiny_grid(None).configs, 2)[1]
    for run in train(population):
        assert comparable(run) == comparable(load_run(uninterrupted / f"{run_name(run.config)}.json"))


def test_a_finished_grid_is_skipped(uninterrupted, tmp_path):
    out = tmp_path / "again"
    out.mkdir()
    for p in uninterrupted.glob("mountaincar-*"):
        (out / p.name).write_bytes(p.read_bytes())
    before = {p.name: p.read_bytes() for p in out.glob("mountaincar-*")}
    replicate(tiny_grid(out), workers=2, progress=False, poll_s=0.05)
    assert {p.name: p.read_bytes() for p in out.glob("mountaincar-*")} == before
    assert not (out / "experiment.json").exists()  # nothing was run: no session to record


def test_killed_mid_way_then_resumed_gives_the_uninterrupted_records(uninterrupted, tmp_path):
    out = tmp_path / "killed"
    proc = start_cli(out)
    try:
        at_kill = wait_for_first_checkpoint(proc, out)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the runner and its workers, all at once
        proc.communicate()
    wait_until_group_gone(proc.pid)
    assert proc.returncode == -signal.SIGKILL
    # Killed mid-way: no run was finished (so the resumed grid splits into the same populations).
    assert max(at_kill.values()) < EPISODES
    assert sum(episodes_on_disk(out).values()) < len(at_kill) * EPISODES
    replicate(tiny_grid(out), workers=2, progress=False, poll_s=0.1, regroup_runs=False)
    for c in tiny_grid(out).configs:
        resumed, whole = (load_run(d / f"{run_name(c)}.json") for d in (out, uninterrupted))
        assert resumed.episodes == EPISODES
        assert comparable(resumed) == comparable(whole), run_name(c)
    sessions = json.loads((out / "experiment.json").read_text())["sessions"]
    assert len(sessions) == 1  # the killed session could not record itself; the resumed one did


def test_sigterm_stops_the_runner_cleanly_and_records_the_session(tmp_path):
    out = tmp_path / "terminated"
    proc = start_cli(out)
    try:
        wait_for_first_checkpoint(proc, out)
        proc.send_signal(signal.SIGTERM)  # `kill PID`: the runner alone, as a user or a scheduler would
        _, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, stderr
    assert "interrupted; run the same command again to resume" in stderr
    wait_until_group_gone(proc.pid, timeout=30)  # the workers were stopped too
    (session,) = json.loads((out / "experiment.json").read_text())["sessions"]
    assert session["workers"] == 2 and session["wall_time_s"] > 0
    done = episodes_on_disk(out)
    assert sum(done.values()) < len(done) * EPISODES  # stopped before the end, every file still readable
    for c in tiny_grid(out).configs:  # each worker checkpointed its runs at their last recorded episode
        if done[run_name(c)]:
            assert int(RunStore(out, c).load_checkpoint()["episodes"]) == done[run_name(c)], run_name(c)


def test_a_corrupt_run_file_stops_the_runner_before_any_worker_starts(tmp_path, monkeypatch, capsys):
    out = tmp_path / "corrupt"
    out.mkdir()
    bad = out / "mountaincar-gated-seed1.json"
    bad.write_text('{"format": "minimm.run", "format_version": 1, "config": {"env": "mount')

    def no_workers(*args, **kwargs):
        raise AssertionError("a worker was started")

    monkeypatch.setattr(replicate_module.mp, "get_context", no_workers)
    assert main(["replicate", *CLI_ARGS, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "mountaincar-gated-seed1.json" in err and "not a readable minimm results file" in err
    assert bad.read_text() == '{"format": "minimm.run", "format_version": 1, "config": {"env": "mount'
    assert sorted(p.name for p in out.iterdir()) == [bad.name]  # nothing else written, no experiment.json


@pytest.mark.parametrize("records_file", ["one episode behind", "never written"])
def test_killed_between_a_checkpoint_and_its_records_file_resumes_identically(tmp_path, records_file):
    """A checkpoint is written just before its records file; a kill -9 between the two must not lose the run."""
    from minimm.run.records import RunRecords
    from minimm.run.store import RunStore
    from minimm.run.trainer import Trainer, train

    (config,) = [preset("mountaincar", "gated", seed=3, episodes=4, **OVERRIDES)]
    (whole,) = train([config])
    first = Trainer([config], out=tmp_path)
    first.run(max_agent_steps=2 * STEPS)  # two episodes, each with its checkpoint
    first.close()
    path = tmp_path / f"{run_name(config)}.json"
    assert load_run(path).episodes == 2 and (tmp_path / f"{run_name(config)}.ckpt").exists()
    if records_file == "never written":
        path.unlink()
    else:
        behind = RunRecords(config, records={k: v[:1] for k, v in load_run(path).records.items()})
        RunStore(tmp_path, config).write_records(behind)
    resumed = Trainer([config], out=tmp_path)
    assert resumed.runs[0].episodes == 2  # the checkpoint's own copy of the records
    (run,) = resumed.run()
    resumed.close()
    assert comparable(run) == comparable(whole) == comparable(load_run(path))


# Trains one compiled run in a fresh process, set up as a grid's worker or as PyTorch's default, and prints
# its records: inductor's settings are process-wide, so each variant needs a process of its own.
TRAIN_ONE = """
import json, sys
import torch
import torch._inductor.config as inductor_config
from minimm.presets import preset
from minimm.grid.local import configure_worker_torch
from minimm.run.trainer import train
if sys.argv[1] == "worker":
    configure_worker_torch()
else:
    torch.set_num_threads(1)
(run,) = train(preset("mountaincar", "gated", seed=3, episodes=3, max_episode_steps=60, compile=True))
records = {k: [float(x) for x in v] for k, v in run.records.items() if k != "wall_time"}
print(json.dumps({"cpp_wrapper": inductor_config.cpp_wrapper, "threads": torch.get_num_threads(), "records": records}))
"""


def test_the_grid_workers_use_inductors_cpp_wrapper_and_train_bit_identical_runs():
    """The runner's workers launch the compiled kernels from C++ (faster for long runs); the records stay the same."""
    results = {}
    for variant in ("worker", "default"):
        done = subprocess.run(
            [sys.executable, "-c", TRAIN_ONE, variant],
            cwd=ROOT,
            capture_output=True,
            text=True,
            env={**os.environ, "OMP_NUM_THREADS": "1"},
            timeout=600,
        )
        assert done.returncode == 0, done.stderr[-2000:]
        results[variant] = json.loads(done.stdout.strip().splitlines()[-1])
    assert results["worker"]["cpp_wrapper"] is True and results["default"]["cpp_wrapper"] is False
    assert results["worker"]["threads"] == 1
    assert results["worker"]["records"] == results["default"]["records"]
    assert len(results["worker"]["records"]["train_return"]) == 3


def run_of_lengths(lengths, episodes):
    from minimm.run.records import RECORD_FIELDS, RunRecords

    run = RunRecords(preset("lunarlander", "baseline", episodes=episodes))
    for n in lengths:
        run.append(**{**{k: 0.0 for k in RECORD_FIELDS}, "train_length": n})
    return run


def test_steps_left_projects_the_remaining_episodes_at_the_recent_length():
    from minimm.grid.progress import steps_left

    assert steps_left(run_of_lengths([1000, 10, 30], episodes=5), window=2) == 2 * 20
    assert steps_left(run_of_lengths([1000, 10, 30], episodes=5)) == pytest.approx(2 * 1040 / 3)  # all in the window
    assert steps_left(run_of_lengths([1000, 10, 30], episodes=5), episodes=4, window=1) == 30
    assert steps_left(run_of_lengths([70, 70], episodes=2)) == 0
    with pytest.raises(ValueError, match="no episodes yet"):
        steps_left(run_of_lengths([], episodes=2))


def test_finish_seconds_shares_the_machine_and_hands_a_finished_runs_share_on():
    from minimm.grid.progress import finish_seconds

    # Two runs share 100 steps/s (50 each) until the first has its 100 steps (2 s); the other then trains
    # alone, at its own 60 steps/s, for its 200 left.
    assert finish_seconds([300, 100], total_rate=100, rate_alone=60) == pytest.approx(2 + 200 / 60)
    assert finish_seconds([100, 100, 100], total_rate=150, rate_alone=100) == pytest.approx(2)
    assert finish_seconds([120], total_rate=1000, rate_alone=60) == pytest.approx(2)  # one run: one core
    assert finish_seconds([0, 300, 0], total_rate=100, rate_alone=60) == pytest.approx(
        5
    )  # finished runs wait for nothing
    assert finish_seconds([], total_rate=100, rate_alone=60) == 0
    for steps, total, alone in (([-1, 5], 100, 60), ([float("nan")], 100, 60), ([[1, 2]], 100, 60)):
        with pytest.raises(ValueError, match="finite, non-negative"):
            finish_seconds(steps, total, alone)
    for total, alone in ((0, 60), (100, float("nan")), (-5, 60)):
        with pytest.raises(ValueError, match="rates must be positive"):
            finish_seconds([10], total, alone)


def test_format_sessions_lists_every_session_with_its_note(uninterrupted):
    from minimm.grid.experiment import format_sessions

    experiment = json.loads((uninterrupted / "experiment.json").read_text())
    experiment["sessions"] = [
        {
            **experiment["sessions"][0],
            "finished": "2026-01-01T10:00:00",
            "wall_time_s": 600.0,
            "agent_steps_per_s": 1234.4,
            "workers": 2,
        },
        {
            **experiment["sessions"][0],
            "finished": "2026-01-01T12:00:00",
            "wall_time_s": 90.0,
            "agent_steps_per_s": None,
            "workers": 17,
            "note": "paused for a measurement " * 8,
        },
    ]
    del experiment["sessions"][1]["cpu_capability"]  # sessions before it was recorded
    experiment["wall_time_s"] = 690.0
    lines = format_sessions(experiment, width=60).splitlines()
    assert lines[0].startswith(f"experiment.json: minimm {__version__}, {os.cpu_count()} cores, ")
    assert lines[0].endswith("wall time 0.19 h over 2 session(s)")
    capability = torch.backends.cpu.get_cpu_capability()
    assert lines[1] == f"  session ending 2026-01-01T10:00:00: 10 min, 2 worker(s), 1,234 agent-steps/s, {capability}"
    assert lines[2] == "  session ending 2026-01-01T12:00:00: 2 min, 17 worker(s), n/a agent-steps/s"
    note = lines[3:]
    assert len(note) > 1 and all(len(line) <= 60 and line.startswith(" " * 6) for line in note)
    assert " ".join(line.strip() for line in note) == ("paused for a measurement " * 8).strip()
    del experiment["sessions"][0]["workers"]
    with pytest.raises(ResultsError, match="experiment.json lacks or mangles a field.*workers"):
        format_sessions(experiment)


def test_grid_on_disk_reads_what_load_run_reads_and_only_the_files_that_changed(uninterrupted, tmp_path, monkeypatch):
    import shutil

    from minimm.grid.progress import GridOnDisk, RunProgress, steps_left

    out = tmp_path / "grid"
    shutil.copytree(uninterrupted, out)
    grid = tiny_grid(out)
    first, second = (out / f"{run_name(c)}.json" for c in grid.configs[:2])
    first.unlink()
    second.write_text("{ not json")
    reads = []
    monkeypatch.setattr(progress_module, "load_run", lambda path: reads.append(Path(path).name) or load_run(path))

    disk = GridOnDisk(grid.configs, grid.out)
    progress = disk.runs()
    # missing and damaged files count as not started; the others as load_run says
    assert progress[first.stem] == progress[second.stem] == RunProgress(0, 0, None)
    for c in grid.configs[2:]:
        run = load_run(out / f"{run_name(c)}.json")
        assert progress[run_name(c)] == RunProgress(EPISODES, int(sum(run.records["train_length"])), 0.0)
    assert disk.episodes() == EPISODES * (len(grid.configs) - 2)
    assert len(reads) == len(grid.configs) - 1  # the damaged file tried, the missing one not; then no re-reads

    shutil.copy(uninterrupted / first.name, first)  # a worker writes two runs' records
    run = load_run(uninterrupted / second.name)
    run.records = {k: v[:3] for k, v in run.records.items()}
    second.write_text(json.dumps({**json.loads((uninterrupted / second.name).read_text()), "records": run.records}))
    reads.clear()
    progress = disk.runs()
    assert sorted(reads) == sorted([first.name, second.name])
    shortened = load_run(second)
    assert shortened.episodes == 3
    assert progress[second.stem] == RunProgress(
        3, int(sum(run.records["train_length"])), steps_left(shortened, EPISODES)
    )
    assert progress[second.stem].steps_left == pytest.approx(2 * sum(run.records["train_length"]) / 3)


def test_progress_postfix_projects_the_steps_left_at_this_sessions_rate():
    from minimm.grid.progress import RunProgress, progress_postfix

    runs = {"a": RunProgress(10, 5000, 1.5e6), "b": RunProgress(40, 9000, 0.5e6), "c": RunProgress(4000, 1, 0.0)}
    # 1.8 M steps in an hour: 500 agent-steps/s; 2 M steps left take 2e6 / 500 s = 1.11 h
    assert progress_postfix(runs, 1_800_000, 3600) == {
        "agent_steps_per_s": "500",
        "steps_left": "2.00M",
        "hours_at_this_rate": "1.1",
    }
    assert progress_postfix(runs, 0, 0) == {"agent_steps_per_s": "0", "steps_left": "2.00M"}  # no rate yet
    runs["d"] = RunProgress(0, 0, None)  # a run not started: nothing to project its length from
    assert progress_postfix(runs, 1_800_000, 3600) == {"agent_steps_per_s": "500"}


def test_the_progress_bar_counts_from_the_checkpoints_when_a_resume_drops_records(tmp_path, capsys):
    """A resumed run first truncates its records to its last checkpoint: the bar must count from there,
    never show a negative rate."""
    from minimm.grid.progress import GridOnDisk, ProgressBar
    from minimm.run.records import RECORD_FIELDS, RunRecords, run_name

    config = preset("mountaincar", "baseline", seed=0, episodes=10, compile=False)

    def write(episodes):
        records = {k: [100.0] * episodes for k in RECORD_FIELDS}
        (tmp_path / f"{run_name(config)}.json").write_text(RunRecords(config, records).to_json())

    write(6)  # what the records said when the command started
    bar = ProgressBar(GridOnDisk([config], tmp_path), "test")
    write(4)  # the worker resumed from its checkpoint at episode 4
    bar.refresh()
    assert bar.bar.n == 4 and bar.steps_before == 400
    write(5)  # one more episode of 100 training steps
    bar.refresh()
    assert bar.bar.n == 5 and bar.bar.postfix.startswith("agent_steps_per_s=")
    assert int(bar.bar.postfix.split(",")[0].split("=")[1]) > 0
    bar.close()


def runs_of_different_lengths(out, agents, count, **kw):
    """``count`` runs cycling through ``agents`` (seeds counting up), run k with 2 + k episodes: they finish one
    after the other, so a grid of them is regrouped as it goes."""
    configs = [
        preset("mountaincar", agents[k % len(agents)], seed=k // len(agents), episodes=2 + k, **{**OVERRIDES, **kw})
        for k in range(count)
    ]
    return Grid("mountaincar", configs, Path(out))


def write_episodes(out, config, episodes):
    run = RunRecords(config)
    for _ in range(episodes):
        run.append(**{k: 1.0 for k in RECORD_FIELDS})
    RunStore(out, config).write_records(run)


def test_run_classes_say_alone_or_stacked_and_whether_the_population_trains_motivation():
    configs = [preset("mountaincar", a, seed=s) for a in ("baseline", "gated") for s in range(3)]  # b0 b1 b2 g0 g1 g2
    assert set(run_classes(configs, 2).values()) == {(True, True)}  # [b0 b2 g1] [b1 g0 g2]
    classes = run_classes(configs, 4)  # [b0 g1] [b1 g2] [b2] [g0]
    assert classes == {
        "mountaincar-baseline-seed0": (True, True),
        "mountaincar-gated-seed1": (True, True),
        "mountaincar-baseline-seed1": (True, True),
        "mountaincar-gated-seed2": (True, True),
        "mountaincar-baseline-seed2": (False, False),
        "mountaincar-gated-seed0": (False, True),
    }
    assert set(run_classes(configs[:3], 1).values()) == {(True, False)}  # baselines only


def test_a_grid_without_a_folder_goes_to_runs_env_in_the_current_directory(tmp_path):
    grid = make_grid("lunarlander", runs=1, agents=["baseline"])
    assert grid.out == Path("runs") / "lunarlander"
    assert make_grid("lunarlander", runs=1, agents=["baseline"], out=tmp_path).out == tmp_path


def test_regroup_deals_the_unfinished_runs_anew_each_in_its_class(tmp_path):
    names = lambda groups: [[(c.agent, c.seed) for c in g] for g in groups]  # noqa: E731
    grid = make_grid("mountaincar", runs=4, episodes=3, agents=["baseline", "gated"], out=tmp_path)
    assert names(regroup(grid, 2)) == names(split(grid.configs, 2))  # nothing on disk yet: as first dealt
    for c in grid.configs:  # finished: baselines 0-2 and gated 0; half-way: baseline 3
        write_episodes(tmp_path, c, {"baseline": 3 if c.seed < 3 else 1, "gated": 3 if c.seed == 0 else 0}[c.agent])
    assert names(regroup(grid, 2)) == [[("baseline", 3), ("gated", 2)], [("gated", 1), ("gated", 3)]]
    # on four workers, one run each: finished runs join as passengers, a motivated one beside the baseline
    assert names(regroup(grid, 4)) == [
        [("gated", 1), ("baseline", 0)],
        [("gated", 2), ("baseline", 1)],
        [("gated", 3), ("baseline", 2)],
        [("baseline", 3), ("gated", 0)],
    ]
    for c in grid.configs:
        write_episodes(tmp_path, c, 3 if (c.agent, c.seed) != ("baseline", 3) else 2)
    # one unfinished baseline: a finished gated run joins it, as a passenger, so that it is not a baselines-only
    # population (other compiled kernels) nor alone (P = 1)
    assert names(regroup(grid, 2)) == [[("baseline", 3), ("gated", 0)]]
    write_episodes(tmp_path, grid.configs[3], 3)
    assert regroup(grid, 2) == []


def test_regroup_keeps_runs_that_split_deals_alone_alone(tmp_path):
    grid = make_grid("mountaincar", runs=2, episodes=3, agents=["baseline", "gated"], out=tmp_path)
    assert [len(g) for g in regroup(grid, 4)] == [1, 1, 1, 1]
    grid3 = make_grid("mountaincar", runs=3, episodes=3, agents=["baseline"], out=tmp_path / "b")
    assert [[c.seed for c in g] for g in split(grid3.configs, 2)] == [[0, 2], [1]]
    write_episodes(grid3.out, grid3.configs[2], 3)
    # seed 0 is stacked, its population baselines only: it keeps a (finished) baseline beside it; seed 1 stays alone
    assert [[c.seed for c in g] for g in regroup(grid3, 2)] == [[1], [0, 2]]


@needs_portable_bits
@pytest.mark.xfail(
    strict=True,
    reason="measured: with the portable AVX2 kernels the eager update's float32 records of a run depend "
    "on its population's size, so regrouping changes their last bits (the compiled update's do "
    "not: test_compiled_records_do_not_depend_on_who_else_is_in_the_population)",
)
def test_a_regrouped_grid_gives_the_records_of_populations_that_never_change(tmp_path):
    """Rounds change who shares a population and its size, not a run's records."""
    from minimm.run.trainer import train

    grid = runs_of_different_lengths(tmp_path, ["baseline", "forward_model", "meta_critic", "gated"], 12)
    replicate(grid, workers=2, progress=False, poll_s=0.1)
    (session,) = json.loads((tmp_path / "experiment.json").read_text())["sessions"]
    assert session["rounds"] >= 2 and session["workers"] == 2
    for population in split(grid.configs, 2):  # as first dealt, trained to the end, nothing on disk
        for run in train(population):
            assert comparable(load_run(tmp_path / f"{run_name(run.config)}.json")) == comparable(run), run_name(
                run.config
            )


@needs_portable_bits
def test_a_regrouped_grid_of_baselines_gives_the_records_of_the_code_before_regrouping(tmp_path):
    """A golden: the digest of these records as minimm computed them before checkpoints by time and regrouping
    (populations trained to the end, a checkpoint after every episode). A baselines-only grid, so that the
    motivation's settings, which change separately, do not enter it."""
    import hashlib

    grid = runs_of_different_lengths(tmp_path, ["baseline"], 8)
    replicate(grid, workers=2, progress=False, poll_s=0.1)
    assert json.loads((tmp_path / "experiment.json").read_text())["sessions"][0]["rounds"] >= 2
    records = {run_name(c): comparable(load_run(tmp_path / f"{run_name(c)}.json")) for c in grid.configs}
    # The portable kernels' golden (tests/test_records_unchanged.py), computed by the code before regrouping.
    last, expected = -0.0039519193206768895, "a9c922e0d6bc14b89fc30e365f0f23fc83fcff2e96b525df9cef85f35e44f110"
    assert records["mountaincar-baseline-seed3"]["test_return"][-1] == last
    digest = hashlib.sha256(json.dumps(records, sort_keys=True).encode()).hexdigest()
    assert digest == expected


def test_compiled_records_do_not_depend_on_who_else_is_in_the_population():
    """What regrouping rests on, with the compiled update: a run stacked with others gets the same records in a
    population of three and in one of two, in another slot, beside other runs."""
    from minimm.run.trainer import train

    def config(agent, seed):
        return preset("mountaincar", agent, seed=seed, episodes=2, max_episode_steps=100, compile=True)

    three = train([config("baseline", 1), config("forward_model", 0), config("gated", 0)])
    two = train([config("gated", 0), config("meta_critic", 2)])
    assert comparable(three[2]) == comparable(two[0])
    assert len(two[0].records["test_return"]) == 2


def test_latest_measured_session_skips_sessions_without_a_rate_and_filters_by_workers():
    from minimm.grid.experiment import latest_measured_session

    sessions = [
        {"finished": "a", "agent_steps_per_s": 1100.0, "workers": 2},
        {"finished": "b", "agent_steps_per_s": 640.0, "workers": 1},
        {"finished": "c", "agent_steps_per_s": None, "workers": 2},
        {"finished": "d", "agent_steps_per_s": 0.0, "workers": 2},
    ]
    experiment = {"sessions": sessions}
    assert latest_measured_session(experiment)["finished"] == "b"
    assert latest_measured_session(experiment, workers=2)["finished"] == "a"
    assert latest_measured_session(experiment, workers=16) is None
    assert latest_measured_session({"sessions": []}) is None
    with pytest.raises(ResultsError, match="experiment.json lacks or mangles a field.*sessions"):
        latest_measured_session({})
    with pytest.raises(ResultsError, match="experiment.json lacks or mangles a field.*workers"):
        latest_measured_session({"sessions": [{"agent_steps_per_s": 5.0}]}, workers=2)
