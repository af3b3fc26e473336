"""The Ray backend of `minimm replicate`: same records as the local backend, a killed worker retried and resumed."""

import json
import os
import signal
import sys
import threading
import time
from pathlib import Path

import pytest

from minimm.cli import main
from minimm.errors import RayNotInstalledError, ResultsError
from minimm.grid.local import replicate
from minimm.grid.plan import make_grid
from minimm.grid.ray_backend import INSTALL_HINT, plan_populations
from minimm.run.records import load_run, run_name

# 2 runs × 2 agents of short episodes: the same grid on both backends.
AGENTS, RUNS, EPISODES, STEPS = ("baseline", "gated"), 2, 6, 40


def tiny_grid(out):
    return make_grid(
        "mountaincar", runs=RUNS, episodes=EPISODES, agents=AGENTS, out=out, compile=False, max_episode_steps=STEPS
    )


def comparable(run):
    return {k: v for k, v in run.records.items() if k != "wall_time"}


def assert_same_records(a, b):
    for c in tiny_grid(a).configs:
        ra, rb = (load_run(Path(d) / f"{run_name(c)}.json") for d in (a, b))
        assert ra.episodes == rb.episodes == EPISODES, run_name(c)
        assert comparable(ra) == comparable(rb), run_name(c)


@pytest.fixture(scope="module")
def ray(tmp_path_factory):
    ray = pytest.importorskip("ray")  # CI installs it (the `test` extra); this only spares people without it
    from minimm.grid.ray_backend import start_ray

    # ray.init(num_cpus=2), offline (no dashboard, no usage statistics), its sockets and logs in a temporary folder
    assert start_ray(num_cpus=2, temp_dir=str(tmp_path_factory.mktemp("ray")))
    yield ray
    ray.shutdown()


@pytest.fixture(scope="module")
def local_results(tmp_path_factory):
    """The grid on the local backend with 2 workers: the same 2 populations Ray makes on 2 CPUs, each trained
    to its end as Ray trains it. Not regrouped: a round that ends while the other population still trains
    deals its runs anew, and in eager float32 on AVX2 a run that trains beside only passengers for its last
    episodes gets other last bits (test_replicate's regrouping xfail), so which records came out would
    depend on which worker finished first."""
    out = tmp_path_factory.mktemp("local")
    replicate(tiny_grid(out), workers=2, progress=False, poll_s=0.1, regroup_runs=False)
    return out


def ray_workers_running_minimm():
    """{pid: population number} of the Ray workers whose process title says they train a minimm population
    (the backend names each task ``minimm ENV population K/N``; Ray shows it as ``ray::NAME``)."""
    workers = {}
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            title = cmdline.read_bytes().split(b"\0")[0].decode()
        except (OSError, UnicodeDecodeError):
            continue
        if title.startswith("ray::minimm mountaincar population "):
            workers[int(cmdline.parent.name)] = int(title.rsplit(" ", 1)[1].split("/")[0])
    return workers


def episodes_on_disk(out):
    counts = {}
    for p in Path(out).glob("*-seed*.json"):
        try:
            counts[p.stem] = load_run(p).episodes
        except ResultsError:  # caught mid-write: not yet
            pass
    return counts


def test_without_ray_the_error_says_how_to_install_it(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` now fails as if it were not installed
    args = ["replicate", "mountaincar", "--runs", "1", "--episodes", "1", "--backend", "ray", "--out", str(tmp_path)]
    assert main(args) == 2
    assert INSTALL_HINT in capsys.readouterr().err and INSTALL_HINT == "pip install 'minimm[ray]'"
    with pytest.raises(RayNotInstalledError, match=r"minimm\[ray\]"):
        from minimm.grid.ray_backend import replicate_ray

        replicate_ray(tiny_grid(tmp_path))
    assert list(tmp_path.iterdir()) == []


def test_address_needs_the_ray_backend(tmp_path, capsys):
    assert main(["replicate", "mountaincar", "--address", "auto", "--out", str(tmp_path)]) == 2
    assert "needs --backend ray" in capsys.readouterr().err


def test_plan_one_population_per_cpu_at_least_one_run_each(tmp_path):
    grid = tiny_grid(tmp_path)
    names = lambda groups: [[run_name(c) for c in g] for g in groups]  # noqa: E731
    assert names(plan_populations(grid, cpus=2)) == [
        ["mountaincar-baseline-seed0", "mountaincar-gated-seed0"],
        ["mountaincar-baseline-seed1", "mountaincar-gated-seed1"],
    ]
    assert [len(g) for g in plan_populations(grid, cpus=64)] == [1, 1, 1, 1]
    assert [len(g) for g in plan_populations(grid, cpus=64, populations=1)] == [4]
    with pytest.raises(ValueError, match="populations must be >= 1"):
        plan_populations(grid, cpus=2, populations=0)


def test_plan_keeps_a_population_whole_while_one_of_its_runs_is_unfinished(local_results, tmp_path):
    for p in local_results.glob("mountaincar-*-seed0.*"):  # baseline and gated seed 0 finished, seed 1 not started
        (tmp_path / p.name).write_bytes(p.read_bytes())
    grid = tiny_grid(tmp_path)
    assert [[run_name(c) for c in g] for g in plan_populations(grid, cpus=2)] == [
        ["mountaincar-baseline-seed1", "mountaincar-gated-seed1"]
    ]
    # dealt from the whole grid: the finished run stays beside the unfinished one, so the population is unchanged
    assert [[run_name(c) for c in g] for g in plan_populations(grid, cpus=1)] == [[run_name(c) for c in grid.configs]]


def test_a_tiny_grid_on_ray_gives_the_local_backends_records(ray, local_results, tmp_path):
    from minimm.grid.ray_backend import replicate_ray

    out = tmp_path / "ray"
    reports = replicate_ray(tiny_grid(out), progress=False, poll_s=0.1)
    assert sorted(r["runs"] for r in reports) == [
        ["mountaincar-baseline-seed0", "mountaincar-gated-seed0"],
        ["mountaincar-baseline-seed1", "mountaincar-gated-seed1"],
    ]
    assert_same_records(out, local_results)
    (session,) = json.loads((out / "experiment.json").read_text())["sessions"]
    assert session["backend"] == "ray" and session["cluster_cpus"] == 2 and session["workers"] == 2
    assert not list(out.glob(".ray-*"))  # the shared-folder marker is gone
    # run again: everything is finished, no task is started and no file changes
    before = {p.name: p.read_bytes() for p in out.glob("mountaincar-*")}
    assert replicate_ray(tiny_grid(out), progress=False, poll_s=0.1) == []
    assert {p.name: p.read_bytes() for p in out.glob("mountaincar-*")} == before


def test_a_killed_ray_worker_is_retried_and_the_grid_ends_complete_and_identical(ray, local_results, tmp_path):
    from minimm.grid.ray_backend import replicate_ray

    out = tmp_path / "ray-killed"
    groups = plan_populations(tiny_grid(out), cpus=2)  # population K of the task titles is groups[K - 1]
    killed: dict = {}

    def kill_a_worker_mid_task():
        """SIGKILL the first worker found training a population that has a checkpoint and 2+ episodes to go."""
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not killed:
            done = episodes_on_disk(out)
            for pid, k in ray_workers_running_minimm().items():
                runs = [run_name(c) for c in groups[k - 1]]
                started = any((out / f"{r}.ckpt").exists() for r in runs)
                if started and max(done.get(r, 0) for r in runs) <= EPISODES - 2:
                    os.kill(pid, signal.SIGKILL)
                    killed.update(pid=pid, population=k, episodes={r: done.get(r, 0) for r in runs})
                    break
            time.sleep(0.01)

    killer = threading.Thread(target=kill_a_worker_mid_task)
    killer.start()
    try:
        reports = replicate_ray(tiny_grid(out), progress=False, poll_s=0.1)
    finally:
        killer.join()
    assert killed, "no Ray worker was found training"
    retried = [r for r in reports if r["runs"] == [run_name(c) for c in groups[killed["population"] - 1]]]
    assert len(reports) == 2 and len(retried) == 1, (killed, reports)
    assert retried[0]["pid"] != killed["pid"], (killed, reports)  # a new worker finished the killed task
    assert_same_records(out, local_results)


def test_a_corrupt_run_file_is_refused_before_ray_starts(ray, tmp_path):
    from minimm.grid.ray_backend import replicate_ray

    bad = tmp_path / "mountaincar-baseline-seed0.json"
    bad.write_text("garbage")
    with pytest.raises(ResultsError, match="mountaincar-baseline-seed0.json"):
        replicate_ray(tiny_grid(tmp_path), progress=False)
    assert bad.read_text() == "garbage" and sorted(p.name for p in tmp_path.iterdir()) == [bad.name]


def test_a_task_that_cannot_see_the_drivers_folder_refuses_to_train(tmp_path):
    from minimm.grid.ray_backend import train_population

    configs = tiny_grid(tmp_path).configs[:1]
    start = time.monotonic()
    with pytest.raises(ResultsError, match="filesystem that every node shares"):
        train_population(configs, str(tmp_path), ".ray-not-written-by-any-driver", marker_wait_s=0.2)
    assert 0.2 <= time.monotonic() - start < 5  # it waited for the marker, briefly
    assert list(tmp_path.iterdir()) == []
    (tmp_path / ".ray-written").write_text("driver\n")
    report = train_population(configs, str(tmp_path), ".ray-written", marker_wait_s=0)
    assert report["runs"] == ["mountaincar-baseline-seed0"] and report["pid"] == os.getpid()
    assert load_run(tmp_path / "mountaincar-baseline-seed0.json").episodes == EPISODES


def test_a_failed_population_is_reported_once_and_a_failed_start_records_no_session(ray, tmp_path):
    from minimm.errors import WorkerError
    from minimm.grid.ray_backend import replicate_ray

    (tmp_path / "stateset.npz").write_bytes(b"not an npz")  # read only by the task (snapshots)
    grid = make_grid(
        "mountaincar",
        runs=1,
        episodes=1,
        agents=["gated"],
        out=tmp_path,
        compile=False,
        max_episode_steps=STEPS,
        snapshot_every=1,
    )
    with pytest.raises(WorkerError) as caught:
        replicate_ray(grid, progress=False, poll_s=0.1)
    message = str(caught.value)
    assert (
        message.startswith("1 of 1 population(s) failed (minimm mountaincar population 1/1): ") and "\n" not in message
    )
    assert "stateset.npz" in message and "starting again will not help" in message and not caught.value.retry
    assert json.loads((tmp_path / "experiment.json").read_text())["sessions"] == []
