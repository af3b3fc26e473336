"""A grid folder may hold finished runs that are kept (a committed grid carries no checkpoints) beside runs
still to train; fields an agent kind never reads may differ from the preset; anything else is an error."""

import json
from pathlib import Path
from typing import Any

import pytest

from minimm.cli import main
from minimm.errors import ResultsError
from minimm.grid.local import replicate
from minimm.grid.plan import make_grid
from minimm.presets import preset
from minimm.run.records import load_run, run_name
from minimm.run.trainer import Trainer

ROOT = Path(__file__).resolve().parents[1]
OVERRIDES: dict[str, Any] = dict(compile=False, max_episode_steps=30)
CLI = ["--runs", "1", "--episodes", "2", "--no-compile", "--max-episode-steps", "30", "--workers", "1", "--quiet"]


def comparable(run):
    return {k: v for k, v in run.records.items() if k != "wall_time"}


def finished_folder(out: Path, agents=("baseline", "gated")) -> Path:
    """A tiny grid trained to the end, with its checkpoints (and the previous ones) removed, as a clone of
    the repository has it."""
    replicate(
        make_grid("mountaincar", runs=1, episodes=2, agents=agents, out=out, **OVERRIDES),
        workers=1,
        progress=False,
        poll_s=0.05,
    )
    for ckpt in [*out.glob("*.ckpt"), *out.glob("*.ckpt.previous")]:
        ckpt.unlink()
    (out / "experiment.json").unlink()
    return out


def test_replicate_on_a_folder_of_finished_runs_has_nothing_to_do(tmp_path, capsys):
    out = finished_folder(tmp_path / "grid")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert main(["replicate", "mountaincar", "--agents", "baseline,gated", *CLI, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "nothing left to do" in printed and "baseline" in printed  # and the table of what is there
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # not a byte written


def test_kept_finished_runs_stay_as_written_while_new_runs_train_beside_them(tmp_path):
    out = finished_folder(tmp_path / "grid", agents=("baseline",))
    kept = (out / "mountaincar-baseline-seed0.json").read_bytes()
    assert main(["replicate", "mountaincar", "--agents", "baseline,forward_model", *CLI, "--out", str(out)]) == 0
    assert (out / "mountaincar-baseline-seed0.json").read_bytes() == kept
    assert load_run(out / "mountaincar-forward_model-seed0.json").episodes == 2


def test_a_kept_run_of_another_configuration_is_an_error_naming_the_file_and_fields(tmp_path, capsys):
    out = finished_folder(tmp_path / "grid")
    path = out / "mountaincar-gated-seed0.json"
    data = json.loads(path.read_text())
    data["config"]["lr_fm"] = 1e-4  # the paper's text, not the preset's
    data["config"]["negative_estimate"] = "clamp"
    path.write_text(json.dumps(data))
    assert main(["replicate", "mountaincar", "--agents", "baseline,gated", *CLI, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "mountaincar-gated-seed0.json was made with another configuration" in err
    assert "lr_fm: 0.0001 in the file, 0.0002 asked" in err and "negative_estimate: 'clamp' in the file" in err
    # the same values on a baseline are settings it never reads: kept
    base = out / "mountaincar-baseline-seed0.json"
    data = json.loads(base.read_text())
    data["config"].update(lr_fm=1e-4, negative_estimate="clamp")
    base.write_text(json.dumps(data))
    assert main(["replicate", "mountaincar", "--agents", "baseline", *CLI, "--out", str(out)]) == 0


def test_fields_an_agent_never_reads_do_not_change_its_records():
    """The rule behind keeping such runs: a baseline's and a forward-model agent's records are the same
    whatever the settings they do not read (changed here together, in one float32 population)."""
    kw = dict(max_episode_steps=60, episodes=3, compile=False)
    plain = [preset("mountaincar", "baseline", seed=0, **kw), preset("mountaincar", "forward_model", seed=1, **kw)]
    unread = dict(
        sigma=0.05, threshold="within", negative_estimate="clamp", surprise_floor=1e-3, eps_fm=0.5, eps_mc=2.0
    )
    changed = [
        preset("mountaincar", "baseline", seed=0, lr_fm=1e-3, lr_mc=1e-3, **unread, **kw),
        preset("mountaincar", "forward_model", seed=1, lr_mc=1e-2, **unread, **kw),
    ]
    a, b = Trainer(plain).run(), Trainer(changed).run()
    for x, y in zip(a, b):
        assert comparable(x) == comparable(y), run_name(x.config)
    # and a field it does read does change them: the test can tell
    read = [plain[0], preset("mountaincar", "forward_model", seed=1, lr_fm=1e-2, **kw)]
    assert comparable(Trainer(read).run()[1]) != comparable(a[1])


@pytest.mark.parametrize("env", ["mountaincar", "lunarlander", "halfcheetah"])
def test_every_committed_run_names_its_negative_estimate_policy(env):
    folders = [ROOT / "book" / "results" / env, *sorted((ROOT / "book" / "results" / "ablations").glob(f"*/{env}"))]
    files = [p for folder in folders for p in sorted(folder.glob("*-seed*.json"))]
    assert files, f"no committed runs of {env}"
    for path in files:
        config = json.loads(path.read_text())["config"]
        assert config.get("negative_estimate") in ("signed", "zero", "clamp"), path
        if "negative-estimate-clamp" in str(path):
            assert config["negative_estimate"] == "clamp", path


def test_the_committed_baselines_are_kept_under_the_new_presets():
    from minimm.run.store import RunStore

    for env in ("mountaincar", "lunarlander"):
        for path in sorted((ROOT / "book" / "results" / env).glob(f"{env}-baseline-seed*.json")):
            stored = load_run(path)
            try:
                run, checkpoint = RunStore(path.parent, preset(env, "baseline", seed=stored.config.seed)).open()
            except ResultsError as err:  # pragma: no cover - the message is the point
                pytest.fail(str(err))
            assert run.complete and checkpoint is None


def test_a_grid_of_other_seeds_in_a_folder_of_its_own(tmp_path):
    grid = make_grid("mountaincar", agents=["baseline"], seeds=[10, 11], out=tmp_path)
    assert [c.seed for c in grid.configs] == [10, 11] and grid.configs[0].episodes == 1000
    with pytest.raises(ValueError, match="runs .* or seeds, not both"):
        make_grid("mountaincar", runs=2, seeds=[10, 11])
    with pytest.raises(ValueError, match="seeds must be distinct"):
        make_grid("mountaincar", seeds=[3, 3])
    from minimm.cli import build_parser

    args = build_parser().parse_args(["replicate", "mountaincar", "--agents", "baseline", "--seeds", "10-19"])
    assert args.seeds == list(range(10, 20))


def test_a_run_that_lost_its_checkpoint_is_an_error_or_starts_anew_keeping_its_records(tmp_path, capsys):
    out = finished_folder(tmp_path / "grid", agents=("gated",))  # 2 episodes, checkpoints removed
    two = (out / "mountaincar-gated-seed0.json").read_bytes()
    longer = ["replicate", "mountaincar", "--agents", "gated", *CLI, "--out", str(out)]
    longer[longer.index("--episodes") + 1] = "4"
    assert main(longer) == 2
    assert "no checkpoint" in (err := capsys.readouterr().err) and "--restart-unresumable" in err
    assert (out / "mountaincar-gated-seed0.json").read_bytes() == two  # nothing touched
    assert main([*longer, "--restart-unresumable"]) == 0
    assert "starting anew" in capsys.readouterr().out
    assert (out / "unresumable" / "mountaincar-gated-seed0.2-episodes.json").read_bytes() == two
    fresh = Trainer([preset("mountaincar", "gated", seed=0, episodes=4, **OVERRIDES)])
    assert comparable(load_run(out / "mountaincar-gated-seed0.json")) == comparable(fresh.run()[0])
    fresh.close()
    # Nothing left to restart: the flag is a no-op on a folder of finished runs.
    assert main([*longer, "--restart-unresumable"]) == 0
    assert sorted(p.name for p in (out / "unresumable").iterdir()) == ["mountaincar-gated-seed0.2-episodes.json"]


def test_local_only_flags_are_refused_with_ray(tmp_path, capsys):
    assert main(["replicate", "mountaincar", *CLI, "--out", str(tmp_path), "--backend", "ray", "--no-regroup"]) == 2
    assert "--no-regroup: only with the local backend" in capsys.readouterr().err


def test_a_results_file_of_another_format_version_is_refused_by_name(tmp_path):
    out = finished_folder(tmp_path / "grid", agents=("baseline",))
    path = out / "mountaincar-baseline-seed0.json"
    data = json.loads(path.read_text())
    data["format_version"] = 99
    path.write_text(json.dumps(data))
    with pytest.raises(ResultsError, match=f"{path}: minimm results file of format version 99, this minimm reads 1"):
        load_run(path)
