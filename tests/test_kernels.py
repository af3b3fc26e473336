"""The portable kernels (minimm.kernels): set where minimm starts a process, in effect inside a grid's worker,
off with --native-kernels, and never sharing compiled code with the native setting."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import minimm.grid.local as local
from minimm import kernels
from minimm.grid.plan import Grid
from minimm.presets import preset

PIN = tuple(kernels.PORTABLE)
ROOT = Path(__file__).resolve().parents[1]


def test_apply_sets_the_pin_its_cache_and_its_name_and_is_idempotent(tmp_path):
    env = {"TORCHINDUCTOR_CACHE_DIR": str(tmp_path)}
    assert kernels.apply(environ=env) == "portable-avx2"
    assert {k: env[k] for k in PIN} == {
        "ATEN_CPU_CAPABILITY": "avx2",
        "MKL_ENABLE_INSTRUCTIONS": "AVX2",
        "MKL_CBWR": "AVX2",
        "ONEDNN_MAX_CPU_ISA": "AVX2",
    }
    assert env["TORCHINDUCTOR_CACHE_DIR"] == str(tmp_path / "minimm-portable-avx2")
    assert env[kernels.SETTING_VARIABLE] == "portable-avx2"
    again = dict(env)
    kernels.apply(environ=again)
    assert again == env  # a process started by a pinned one: nothing changes, no nested cache folder


def test_native_leaves_the_libraries_their_choice_and_compiles_into_a_sibling_cache(tmp_path):
    env = {"TORCHINDUCTOR_CACHE_DIR": str(tmp_path)}
    kernels.apply(environ=env)
    kernels.apply(native=True, environ=env)  # a native process started from a pinned one
    assert not any(k in env for k in PIN)
    assert env["TORCHINDUCTOR_CACHE_DIR"] == str(tmp_path / "minimm-native")
    assert env[kernels.SETTING_VARIABLE] == "native"
    users = {"ATEN_CPU_CAPABILITY": "default", "TORCHINDUCTOR_CACHE_DIR": str(tmp_path)}
    kernels.apply(native=True, environ=users)
    assert users["ATEN_CPU_CAPABILITY"] == "default"  # the user's own setting, not minimm's: kept


def test_the_default_cache_is_inductors_default_folder_per_setting(monkeypatch):
    import tempfile

    monkeypatch.setattr(kernels.getpass, "getuser", lambda: "ada")
    want = os.path.join(tempfile.gettempdir(), "torchinductor_ada", "minimm-portable-avx2")
    assert kernels.cache_dir(native=False, environ={}) == want


@pytest.mark.parametrize(
    "flags, variable, want",
    [
        ({"avx2", "fma", "avx512f", "avx512bw", "avx512vl", "avx512dq"}, None, "AVX512"),
        ({"avx2", "fma", "avx512f", "avx512bw", "avx512vl", "avx512dq"}, "avx2", "AVX2"),
        ({"avx2", "fma"}, None, "AVX2"),
        ({"avx2", "fma"}, "avx512", "AVX2"),  # a variable asks at most for what the CPU has
        ({"sse4_2"}, "avx2", "DEFAULT"),
        (set(), "default", "DEFAULT"),
    ],
)
def test_capability_is_the_cpus_best_capped_by_the_variable(monkeypatch, flags, variable, want):
    monkeypatch.setattr(kernels, "cpu_flags", lambda: flags)
    assert kernels.capability({} if variable is None else {"ATEN_CPU_CAPABILITY": variable}) == want


def test_use_restores_the_environment_after_the_block(monkeypatch):
    before = dict(os.environ)
    with kernels.use(native=True):
        assert os.environ[kernels.SETTING_VARIABLE] == "native"
    assert dict(os.environ) == before


def probe(configs, out, parent, stop_at=0, checkpoint_seconds=None, report=None):
    """Stands in for a grid worker (spawned as ``replicate`` spawns one): writes what sets its bits."""
    import torch

    name = Path(out) / f"probe-{os.getpid()}.json"
    name.write_text(
        json.dumps(
            {
                "aten": torch.backends.cpu.get_cpu_capability(),
                "mkl": kernels.mkl_branch(),
                **{k: os.environ.get(k) for k in (*PIN, kernels.SETTING_VARIABLE, "TORCHINDUCTOR_CACHE_DIR")},
            }
        )
    )


def unpinned(monkeypatch, tmp_path):
    """This process's environment as a library user's who never pinned anything."""
    for name in (*PIN, kernels.SETTING_VARIABLE):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("TORCHINDUCTOR_CACHE_DIR", str(tmp_path / "inductor"))


def probed_workers(tmp_path, native):
    grid = Grid(
        "mountaincar", [preset("mountaincar", "baseline", seed=s, episodes=1) for s in range(2)], tmp_path / "grid"
    )
    with pytest.raises(RuntimeError, match="without recording an episode"):  # the probes train nothing
        local.replicate(grid, workers=2, progress=False, poll_s=0.1, native_kernels=native)
    found = [json.loads(p.read_text()) for p in sorted((tmp_path / "grid").glob("probe-*.json"))]
    assert len(found) == 2
    return found


@pytest.mark.skipif(not kernels.supports_portable(), reason="this CPU has no AVX2: ATen cannot run the pin")
def test_a_grid_worker_runs_the_portable_kernels_though_its_driver_does_not(monkeypatch, tmp_path):
    unpinned(monkeypatch, tmp_path)
    monkeypatch.setattr(local, "_worker", probe)
    for worker in probed_workers(tmp_path, native=False):
        assert worker["aten"] == "AVX2"
        assert {k: worker[k] for k in PIN} == kernels.PORTABLE
        assert worker["mkl"] == ("AVX2" if kernels.cpu_vendor() == "GenuineIntel" else "AUTO")
        assert worker["TORCHINDUCTOR_CACHE_DIR"] == str(tmp_path / "inductor" / "minimm-portable-avx2")
    assert kernels.SETTING_VARIABLE not in os.environ  # the driver's own process is as it was


def test_a_native_grid_worker_runs_the_cpus_own_kernels(monkeypatch, tmp_path):
    unpinned(monkeypatch, tmp_path)
    monkeypatch.setattr(local, "_worker", probe)
    for worker in probed_workers(tmp_path, native=True):
        assert worker["aten"] == kernels.capability({})
        assert all(worker[k] is None for k in PIN)
        assert worker["TORCHINDUCTOR_CACHE_DIR"] == str(tmp_path / "inductor" / "minimm-native")


COMPILE = """
import sys
from minimm import kernels
kernels.apply(native=sys.argv[1] == "native")
import torch
from torch._inductor.runtime.cache_dir_utils import cache_dir
f = torch.compile(lambda x: (x * 2.0).sin().sum())
f(torch.arange(64, dtype=torch.float32))
print(cache_dir())
"""


def test_a_pinned_and_a_native_compile_never_share_inductors_cache(tmp_path):
    """Inductor's cache key does not hold the vector instruction set it compiled for: the settings must
    not meet in one folder, whatever the user's TORCHINDUCTOR_CACHE_DIR."""
    env = {k: v for k, v in os.environ.items() if k not in (*PIN, kernels.SETTING_VARIABLE)}
    env.update(TORCHINDUCTOR_CACHE_DIR=str(tmp_path), PYTHONPATH=str(ROOT))
    folders = {}
    for setting in ("portable", "native"):
        done = subprocess.run([sys.executable, "-c", COMPILE, setting], env=env, capture_output=True, text=True)
        assert done.returncode == 0, done.stderr[-2000:]
        folders[setting] = Path(done.stdout.strip().splitlines()[-1])
    assert folders == {"portable": tmp_path / "minimm-portable-avx2", "native": tmp_path / "minimm-native"}
    for folder in folders.values():
        assert any(folder.rglob("*.py")) or any(folder.rglob("*.so"))  # each compiled into its own folder
    assert not [p for p in tmp_path.iterdir() if p.name not in {"minimm-portable-avx2", "minimm-native"}]


def test_train_and_replicate_take_native_kernels():
    from minimm.cli import build_parser

    assert build_parser().parse_args(["train", "mountaincar", "--native-kernels"]).native_kernels
    assert not build_parser().parse_args(["replicate", "mountaincar"]).native_kernels


def kernels_session(**changes):
    """A session entry as ``experiment.json`` holds it (kernels_record's keys), with ``changes``."""
    base = {
        "cpu_capability": "AVX2",
        "kernels": "portable-avx2",
        "MKL_ENABLE_INSTRUCTIONS": "AVX2",
        "MKL_CBWR": "AVX2",
        "ONEDNN_MAX_CPU_ISA": "AVX2",
        "mkl_branch": "AVX2",
        "cpu_best": "AVX512",
        "cpu_vendor": "GenuineIntel",
    }
    return {**base, **changes}


def test_a_resume_on_kernels_that_compute_other_bits_is_refused(tmp_path):
    from minimm.errors import ResultsError
    from minimm.grid.experiment import check_kernels
    from minimm.run.records import run_name

    configs = [preset("mountaincar", "baseline", seed=s, episodes=10) for s in range(2)]
    grid = Grid("mountaincar", configs, tmp_path)
    names = [run_name(c) for c in configs]
    previous = {"sessions": [kernels_session()]}
    started = {names[0]: 4, names[1]: 0}
    # the same kernels on another CPU (an AVX-512 Intel: cpu_best differs) resume
    check_kernels(grid, previous, started, kernels_session(cpu_best="AVX2"))
    # MKL's AUTO branch (an AMD CPU) would change run 0's records from its 5th episode
    with pytest.raises(ResultsError, match=r"mkl_branch AVX2 then, AUTO now.*mountaincar-baseline-seed0"):
        check_kernels(grid, previous, started, kernels_session(mkl_branch="AUTO", cpu_vendor="AuthenticAMD"))
    with pytest.raises(ResultsError, match="kernels portable-avx2 then, native now"):
        check_kernels(grid, previous, started, kernels_session(kernels="native", MKL_CBWR=None))
    # nothing started and unfinished, or no session that recorded its kernels: nothing to keep
    check_kernels(grid, previous, {names[0]: 10, names[1]: 0}, kernels_session(mkl_branch="AUTO"))
    check_kernels(grid, {"sessions": [{"cpu_capability": "AVX512"}]}, started, kernels_session())


def test_mkl_reports_the_branch_it_runs():
    branch = kernels.mkl_branch()
    if branch is None:
        pytest.skip("this PyTorch carries no MKL whose branch can be read")
    if os.environ.get("MKL_CBWR") == "AVX2" and kernels.supports_portable():
        assert branch == ("AVX2" if kernels.cpu_vendor() == "GenuineIntel" else "AUTO")
    script = "from minimm import kernels; print(kernels.mkl_branch())"
    env = {**os.environ, "MKL_CBWR": "COMPATIBLE"}
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "COMPATIBLE"  # the one branch MKL runs alike on every vendor's CPU
