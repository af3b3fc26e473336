"""The trainer: determinism, resume after interruption, the results store, the command line."""

import json

import numpy as np
import pytest

from minimm.cli import main, parse_seeds
from minimm.errors import ResultsError
from minimm.presets import preset
from minimm.run.hooks import EachEpisode, TrainerHook
from minimm.run.records import RECORD_FIELDS, load_run
from minimm.run.store import RunStore
from minimm.run.trainer import Trainer, train, training_step

# Short episodes keep these tests fast; everything else is the paper's Mountain Car preset.
FAST = dict(compile=False, max_episode_steps=150)


def configs(seeds=(0, 1), agents=("gated",), episodes=3, **kw):
    return [preset("mountaincar", a, seed=s, episodes=episodes, **{**FAST, **kw}) for a in agents for s in seeds]


def comparable(run):
    return {k: v for k, v in run.records.items() if k != "wall_time"}


def test_records_have_every_field_and_the_protocol_lengths():
    (run,) = train(configs(seeds=(0,), episodes=2))
    assert set(run.records) == set(RECORD_FIELDS) and run.episodes == 2
    assert all(1 <= n <= 150 for n in run.records["train_length"] + run.records["test_length"])
    assert run.records["updates"][0] == run.records["train_length"][0] - 64
    assert run.records["intrinsic_return"][0] > 0  # the gated reward is never negative here


def test_same_seed_same_records_other_seed_other_records():
    a = train(configs(seeds=(0, 1)))
    b = train(configs(seeds=(0, 1)))
    assert comparable(a[0]) == comparable(b[0]) and comparable(a[1]) == comparable(b[1])
    assert comparable(a[0]) != comparable(a[1])


def test_resume_after_interruption_gives_the_uninterrupted_records(tmp_path):
    whole = train(configs(), out=tmp_path / "whole")
    # Interrupted in the middle of the second episode of each run, then started again.
    first = Trainer(configs(), out=tmp_path / "cut")
    first.run(max_agent_steps=2 * 220)
    first.close()
    assert [r.episodes for r in first.runs] == [1, 1]
    resumed = Trainer(configs(), out=tmp_path / "cut")
    assert [r.episodes for r in resumed.runs] == [1, 1]
    again = resumed.run()
    for w, r in zip(whole, again):
        assert comparable(w) == comparable(r)
    on_disk = load_run(tmp_path / "cut" / "mountaincar-gated-seed1.json")
    assert comparable(on_disk) == comparable(whole[1])


def test_training_in_chunks_equals_one_run():
    whole = train(configs(seeds=(0,), episodes=2))
    chunked = Trainer(configs(seeds=(0,), episodes=2))
    for _ in range(10):
        chunked.run(max_agent_steps=37)  # stops mid-episode, then carries on
    runs = chunked.run()
    assert comparable(runs[0]) == comparable(whole[0])
    assert np.all(np.diff(runs[0].records["wall_time"]) >= 0)


def test_resume_drops_records_past_the_last_checkpoint(tmp_path):
    cfg = configs(seeds=(0,), episodes=4, checkpoint_every=2)
    whole = train(cfg, out=tmp_path / "whole")
    partial = Trainer(cfg, out=tmp_path / "cut")
    partial.run(max_agent_steps=3 * 150)  # three episodes of at most 150 steps: records for 3, checkpoint at 2
    partial.close()
    assert partial.runs[0].episodes == 3
    resumed = Trainer(cfg, out=tmp_path / "cut")
    assert resumed.runs[0].episodes == 2
    assert comparable(resumed.run()[0]) == comparable(whole[0])


def test_a_run_stopped_before_its_first_checkpoint_starts_again(tmp_path):
    cfg = configs(seeds=(0,), episodes=3, checkpoint_every=3)
    whole = train(cfg, out=tmp_path / "whole")
    partial = Trainer(cfg, out=tmp_path / "cut")
    partial.run(max_agent_steps=2 * 150)
    partial.close()
    assert partial.runs[0].episodes == 2 and not (tmp_path / "cut" / "mountaincar-gated-seed0.ckpt").exists()
    resumed = Trainer(cfg, out=tmp_path / "cut")
    assert resumed.runs[0].episodes == 0
    assert comparable(resumed.run()[0]) == comparable(whole[0])
    resumed.close()
    # Past the first checkpoint's episode, a missing checkpoint is an error for a run still to continue, not
    # a silent restart; a finished run needs none (a committed grid carries no checkpoints).
    (tmp_path / "cut" / "mountaincar-gated-seed0.ckpt").unlink()
    Trainer(cfg, out=tmp_path / "cut").close()
    with pytest.raises(ResultsError, match="holds 3 episodes but there is no checkpoint"):
        Trainer(configs(seeds=(0,), episodes=5, checkpoint_every=3), out=tmp_path / "cut")


def test_a_finished_run_is_skipped_and_can_be_extended(tmp_path):
    train(configs(seeds=(0,), episodes=2), out=tmp_path)
    again = Trainer(configs(seeds=(0,), episodes=2), out=tmp_path)
    again.run()
    again.close()
    assert again.agent_steps == 0
    longer = train(configs(seeds=(0,), episodes=3), out=tmp_path)
    assert longer[0].episodes == 3
    assert comparable(longer[0]) == comparable(train(configs(seeds=(0,), episodes=3))[0])


def test_other_configuration_is_refused_and_nothing_is_overwritten(tmp_path):
    train(configs(seeds=(0,), episodes=1), out=tmp_path)
    path = tmp_path / "mountaincar-gated-seed0.json"
    before = path.read_bytes()
    with pytest.raises(ResultsError, match=r"another configuration \(lr_actor"):
        Trainer(configs(seeds=(0,), episodes=1, lr_actor=1e-3), out=tmp_path)
    assert path.read_bytes() == before


@pytest.mark.parametrize("damage", ["truncate", "garbage", "nan", "columns"])
def test_corrupt_results_file_is_a_clear_error(tmp_path, damage):
    train(configs(seeds=(0,), episodes=1), out=tmp_path)
    path = tmp_path / "mountaincar-gated-seed0.json"
    text = path.read_text()
    data = json.loads(text)
    if damage == "truncate":
        text = text[: len(text) // 2]
    elif damage == "garbage":
        text = "not json at all"
    elif damage == "nan":
        text = text.replace('"test_return":[', '"test_return":[NaN,', 1)
    else:
        data["records"]["train_length"].append(5)
        text = json.dumps(data)
    path.write_text(text)
    with pytest.raises(ResultsError, match="mountaincar-gated-seed0.json"):
        Trainer(configs(seeds=(0,), episodes=1), out=tmp_path)
    assert path.read_text() == text


def test_a_run_being_trained_cannot_be_opened_twice(tmp_path):
    first = Trainer(configs(seeds=(0,), episodes=1), out=tmp_path)
    with pytest.raises(ResultsError, match="being trained by another process"):
        Trainer(configs(seeds=(0,), episodes=1), out=tmp_path)
    first.close()
    Trainer(configs(seeds=(0,), episodes=1), out=tmp_path).close()


def test_corrupt_checkpoint_is_a_clear_error(tmp_path):
    train(configs(seeds=(0,), episodes=1), out=tmp_path)
    (tmp_path / "mountaincar-gated-seed0.ckpt").write_bytes(b"\x00broken")
    with pytest.raises(ResultsError, match="unreadable checkpoint"):
        RunStore(tmp_path, configs(seeds=(0,), episodes=2)[0]).open()


def test_population_rejects_duplicates_and_bad_names():
    with pytest.raises(ValueError, match="same \\(agent, seed\\) twice"):
        Trainer(configs(seeds=(0, 0)))
    with pytest.raises(ValueError, match="unknown environment 'cartpole'"):
        preset("cartpole", "gated")


def test_cli_train_and_table(tmp_path, capsys):
    out = tmp_path / "cli"
    code = main(
        [
            "train",
            "mountaincar",
            "--agent",
            "baseline,gated",
            "--seeds",
            "0-1",
            "--episodes",
            "1",
            "--out",
            str(out),
            "--no-compile",
            "--max-episode-steps",
            "100",
            "--quiet",
        ]
    )
    assert code == 0
    assert sorted(p.name for p in out.glob("*.json")) == [
        "mountaincar-baseline-seed0.json",
        "mountaincar-baseline-seed1.json",
        "mountaincar-gated-seed0.json",
        "mountaincar-gated-seed1.json",
    ]
    capsys.readouterr()
    assert main(["table", str(out)]) == 0
    text = capsys.readouterr().out
    assert "gated" in text and "82.9 ± 6.2" in text  # the paper's value beside ours
    # the settings line: the time limit and the eager update are the fields that change what these runs compute
    assert (
        "settings differing from the preset (4 runs in all): max_episode_steps 100 in 4 (the preset: None); "
        "compile False in 4 (the preset: True); eq. 5 on negative estimates: 'signed' in 2 of the 2 runs that read it"
    ) in text


def test_cli_errors(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["train", "pong"])
    assert "invalid choice: 'pong'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["train", "mountaincar", "--agent", "curious"])
    assert "unknown agent 'curious'" in capsys.readouterr().err
    assert main(["table", str(tmp_path / "missing")]) == 2
    assert "no such results directory" in capsys.readouterr().err


def test_parse_seeds():
    assert (
        parse_seeds("0-3") == [0, 1, 2, 3] and parse_seeds("1,5,7") == [1, 5, 7] and parse_seeds("0-1,4") == [0, 1, 4]
    )
    for bad in ("3-1", "a", "1,1"):
        with pytest.raises(Exception, match="seeds"):
            parse_seeds(bad)


def test_agent_steps_per_second_is_recorded(tmp_path):
    (run,) = train(configs(seeds=(0,), episodes=1), out=tmp_path)
    meta = load_run(tmp_path / "mountaincar-gated-seed0.json").meta
    assert meta["agent_steps_per_s"] > 0 and meta["population"] == 1 and np.isfinite(run.meta["agent_steps_per_s"])


def checkpoint_writes(monkeypatch):
    """The episodes at which RunStore.save_checkpoint is called, per run, from now on."""
    writes: dict = {}
    original = RunStore.save_checkpoint

    def counting(self, episodes, state, records=None):
        writes.setdefault(self.records_path.stem, []).append(episodes)
        assert records is not None and records.episodes == episodes  # the checkpoint carries its own records
        return original(self, episodes, state, records=records)

    monkeypatch.setattr(RunStore, "save_checkpoint", counting)
    return writes


def test_checkpoints_follow_the_clock_and_the_records_do_not_change(tmp_path, monkeypatch):
    every = train(configs(episodes=4), out=tmp_path / "every", checkpoint_seconds=0)
    writes = checkpoint_writes(monkeypatch)
    timed = train(configs(episodes=4), out=tmp_path / "timed", checkpoint_seconds=3600)
    # A run's first episode end in a trainer, then (an hour later) its last: nothing in between.
    assert writes == {"mountaincar-gated-seed0": [1, 4], "mountaincar-gated-seed1": [1, 4]}
    for a, b in zip(every, timed):
        assert comparable(a) == comparable(b)
        assert comparable(
            load_run(tmp_path / "timed" / f"{a.config.env}-gated-seed{a.config.seed}.json")
        ) == comparable(a)
    writes.clear()
    train(configs(episodes=4), out=tmp_path / "each", checkpoint_seconds=0)
    assert writes == {"mountaincar-gated-seed0": [1, 2, 3, 4], "mountaincar-gated-seed1": [1, 2, 3, 4]}


def test_checkpoint_every_still_chooses_the_episodes_a_checkpoint_may_be_taken_at(tmp_path, monkeypatch):
    writes = checkpoint_writes(monkeypatch)
    train(configs(seeds=(0,), episodes=5, checkpoint_every=2), out=tmp_path, checkpoint_seconds=0)
    assert writes == {"mountaincar-gated-seed0": [2, 4, 5]}  # and the last episode, whatever its number


def test_a_stopped_trainer_checkpoints_every_run_at_its_last_episode_end(tmp_path):
    whole = train(configs(episodes=4))
    stopper = lambda trainer, index, run: trainer.request_stop() if run.episodes == 2 else None  # noqa: E731
    first = Trainer(configs(episodes=4), out=tmp_path, hooks=[EachEpisode(stopper)], checkpoint_seconds=3600)
    first.run()
    first.close()
    stopped_at = [r.episodes for r in first.runs]
    # stopped at the end of a second episode, after the tests under way (a later training episode may have ended)
    assert min(stopped_at) >= 2 and max(stopped_at) < 4
    for run in first.runs:  # nothing recorded is lost: each run's checkpoint is at its last recorded episode
        store = RunStore(tmp_path, run.config)
        assert int(store.load_checkpoint()["episodes"]) == run.episodes == load_run(store.records_path).episodes
    resumed = Trainer(configs(episodes=4), out=tmp_path, checkpoint_seconds=3600)
    assert [r.episodes for r in resumed.runs] == stopped_at
    for w, r in zip(whole, resumed.run()):
        assert comparable(w) == comparable(r)
    resumed.close()


def test_the_files_at_any_episode_end_resume_to_the_uninterrupted_records(tmp_path):
    """What kill -9 leaves: the files as they are at some moment. Checkpoints an hour apart (so only the first
    episode's), records written after every episode: each copy resumes to the same records."""
    import shutil

    out = tmp_path / "live"
    copies = []

    def copy_files(trainer, index, run):
        copies.append(shutil.copytree(out, tmp_path / f"copy{len(copies)}"))

    whole = train(
        configs(episodes=4), out=out, hooks=[EachEpisode(copy_files)], checkpoint_seconds=3600, records_seconds=0
    )
    assert len(copies) == 8
    for copy in (
        copies[2],
        copies[5],
        copies[6],
    ):  # after episodes 2 and 3 of both runs; one run finished, not the other
        for lock in copy.glob(".*.lock"):
            lock.unlink()
        again = Trainer(configs(episodes=4), out=copy, checkpoint_seconds=3600)
        assert all(r.episodes in (1, 4) for r in again.runs)  # records past the checkpoint are dropped
        for w, r in zip(whole, again.run()):
            assert comparable(w) == comparable(r), copy.name
        again.close()


def test_checkpoint_and_records_intervals_must_not_be_negative():
    for bad in (dict(checkpoint_seconds=-1), dict(records_seconds=float("nan"))):
        with pytest.raises(ValueError, match="must be >= 0"):
            Trainer(configs(seeds=(0,), episodes=1), **bad)


def test_a_finished_run_sharing_a_population_keeps_its_file_as_it_is(tmp_path):
    train(configs(seeds=(0,), episodes=2), out=tmp_path)
    path = tmp_path / "mountaincar-gated-seed0.json"
    before = path.read_bytes()
    both = train(configs(seeds=(0, 1), episodes=2), out=tmp_path)
    assert path.read_bytes() == before and both[1].episodes == 2


class CountingHook(TrainerHook):
    """A hook that counts each run's training steps and keeps the count in its checkpoints."""

    key = "steps_seen"

    def __init__(self):
        self.log, self.steps = [], None

    def on_open(self, trainer, states):
        self.steps = [0 if s is None else s for s in states]
        self.log.append(("open", list(self.steps)))

    def on_step(self, trainer, idx, obs):
        assert obs.shape == (len(idx), trainer.env.observation_dim)
        for i in idx:
            self.steps[i] += 1

    def on_episode_end(self, trainer, i, episode):
        return (episode, self.steps[i])

    def on_record(self, trainer, i, run, value):
        episode, steps = value
        assert episode == run.episodes  # the record of the episode that ended then
        self.log.append(("record", i, episode, steps))

    def state(self, i):
        return self.steps[i]


def test_hooks_see_every_step_and_episode_and_keep_their_state_through_a_resume(tmp_path):
    cfg = configs(seeds=(0, 1), episodes=3, checkpoint_every=1)
    whole_hook = CountingHook()
    whole = train(cfg, hooks=[whole_hook])
    recorded = {(i, ep): steps for _, i, ep, steps in (e for e in whole_hook.log if e[0] == "record")}
    for i, run in enumerate(whole):  # the count at an episode's end is the training steps up to it
        assert [recorded[i, ep] for ep in (1, 2, 3)] == list(np.cumsum(run.records["train_length"]))
    # Stopped after 2 episodes of run 0 and resumed: the count comes back from the checkpoint.
    first = Trainer(cfg, out=tmp_path, hooks=[CountingHook()], checkpoint_seconds=0)
    first.run(max_agent_steps=2 * int(sum(whole[0].records["train_length"][:2])))
    first.close()
    again_hook = CountingHook()
    again = Trainer(cfg, out=tmp_path, hooks=[again_hook])
    assert 0 < again.runs[0].episodes < 3  # resumed in the middle
    assert again_hook.log[0] == ("open", [int(sum(r.records["train_length"])) for r in again.runs])
    again.run()
    again.close()
    assert again_hook.steps == whole_hook.steps
    assert [comparable(r) for r in again.runs] == [comparable(r) for r in whole]


def test_the_snapshot_recorder_is_a_default_hook_only_where_snapshots_are_asked_for():
    assert Trainer(configs(seeds=(0,))).hooks == [] and Trainer(configs(seeds=(0,))).snapshots is None
    with_snapshots = Trainer(configs(seeds=(0,), snapshot_every=1))
    assert [type(h).__name__ for h in with_snapshots.hooks] == ["SnapshotRecorder"]
    assert with_snapshots.snapshots is with_snapshots.hooks[0]


def test_training_step_is_the_trainers_step():
    """Two steps by hand with training_step equal the trainer's records of the same two steps."""
    from minimm.agent.population import PopulationAgent
    from minimm.core.rng import environment_seeds
    from minimm.envs import make_population_env

    (cfg,) = configs(seeds=(0,), episodes=1, max_episode_steps=2)
    env = make_population_env("mountaincar", [environment_seeds(0)[0]], max_episode_steps=2)
    agent = PopulationAgent([cfg], env.observation_dim, env.action_dim)
    obs, idx, total, intrinsic = env.reset(0)[None], np.zeros(1, dtype=np.int64), 0.0, 0.0
    agent.reset_noise(0)
    for _ in range(2):
        step = training_step(agent, env, obs, idx)
        total, intrinsic, obs = total + step.reward[0], intrinsic + step.info["intrinsic"][0], step.next_obs
    assert step.truncated[0] and not step.terminated[0]
    (run,) = train([cfg])
    assert run.records["train_return"] == [total] and run.records["intrinsic_return"] == [intrinsic]


def test_a_trainer_closes_its_environments_when_its_block_ends():
    with Trainer(configs(seeds=(0,), episodes=1)) as trainer:
        trainer.run()
        assert not trainer.env.closed and not trainer.test_env.closed
    assert trainer.env.closed and trainer.test_env.closed
    assert trainer.runs[0].episodes == 1  # the records stay readable
    trainer.close()  # a second close does nothing more


def test_each_episode_hooks_run_after_the_record_is_written(tmp_path):
    seen = []

    def look(trainer, index, run):
        seen.append(
            (index, run.episodes, load_run(tmp_path / f"mountaincar-gated-seed{run.config.seed}.json").episodes)
        )

    train(configs(episodes=2), out=tmp_path, hooks=[EachEpisode(look)], checkpoint_seconds=0)
    assert sorted(seen) == [(0, 1, 1), (0, 2, 2), (1, 1, 1), (1, 2, 2)]


def test_bootstrapping_at_the_time_limit_is_what_the_reference_loop_does():
    """With ``bootstrap_truncation=True`` a time limit is not terminal: the trainer records what the
    reference's plain loop records under that setting, and other numbers than with a terminal time limit."""
    from minimm.agent.reference import train as reference_train

    kw = dict(seeds=(1,), agents=("gated",), episodes=3, dtype="float64", max_episode_steps=120)
    (bootstrapped,) = train(configs(**kw, bootstrap_truncation=True))
    (terminal,) = train(configs(**kw, bootstrap_truncation=False))
    ours = reference_train(configs(**kw, bootstrap_truncation=True)[0])
    assert set(bootstrapped.records["train_length"]) == {120}  # every episode ends at the time limit
    for key in ("train_return", "intrinsic_return", "test_return"):
        np.testing.assert_allclose(ours[key], bootstrapped.records[key], rtol=0, atol=1e-8, err_msg=key)
    assert bootstrapped.records["test_return"] != terminal.records["test_return"]
