"""The visual analysis tool: state sets, snapshots during training, the t-SNE cache, the animation, the CLI."""

import base64
import io
import json
import shutil

import gymnasium
import numpy as np
import pytest

import minimm.visual.animation as animation_module
import minimm.visual.projection as projection_module
from minimm.cli import main
from minimm.core.networks import layers
from minimm.errors import ResultsError
from minimm.presets import preset
from minimm.run.snapshots import QUANTITIES, load_snapshots, snapshot_path
from minimm.run.statesets import StateSet, load_stateset, mountain_car_grid, mountain_car_next_states
from minimm.run.trainer import Trainer, train
from minimm.visual.animation import (
    describe_run,
    embed_video,
    frame_limits,
    frame_strip,
    load_animation_data,
    panels,
    robust_limits,
    save_animation,
    show,
    strip_columns,
)
from minimm.visual.build import Transitions, cluster_transitions, nearest_transitions, record_transitions
from minimm.visual.projection import TSNE_FILE, project

FAST = dict(compile=False, max_episode_steps=80)


def mc_configs(agents=("baseline", "gated"), episodes=4, **kw):
    return [preset("mountaincar", a, seed=0, episodes=episodes, **{**FAST, "snapshot_every": 2, **kw}) for a in agents]


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """A baseline and a gated agent, 4 short episodes, a snapshot every 2nd episode, on disk."""
    out = tmp_path_factory.mktemp("tiny")
    runs = train(mc_configs(), out=out)
    return out, runs


# ---------------------------------------------------------------------- state sets
def test_mountain_car_grid_covers_the_state_space_position_major():
    s = mountain_car_grid()
    assert s.states.shape == (400, 2) and s.rule == "actor-step" and s.actions is None
    assert s.states[0].tolist() == pytest.approx([-1.2, -0.07]) and s.states[-1].tolist() == pytest.approx([0.6, 0.07])
    assert s.states[1].tolist() == pytest.approx([-1.2, -0.07 + 0.14 / 19])  # velocity varies fastest
    assert mountain_car_grid(3, 4).states.shape == (12, 2)
    with pytest.raises(ValueError, match="at least 2"):
        mountain_car_grid(1, 20)


def test_grid_next_states_are_gymnasiums_exact_steps():
    s = mountain_car_grid(5, 4)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1.3, 1.3, size=(len(s), 1)).astype(np.float32)  # some out of range: the env clips
    ours = mountain_car_next_states(s.states, actions)
    env = gymnasium.make("MountainCarContinuous-v0")
    env.reset(seed=0)
    for k in range(len(s)):
        env.unwrapped.state = s.states[k].astype(np.float32)  # as a step leaves it
        obs, *_ = env.step(actions[k])
        assert np.array_equal(obs, ours[k]), k


def test_nearest_transitions_by_hand():
    points = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [5.0, 5.0]])
    centres = np.array([[0.1, 0.1], [4.0, 4.0], [0.9, 0.2], [0.5, 0.5]])
    # The last centre is equally far from the first three points: the first wins.
    assert nearest_transitions(points, centres).tolist() == [0, 3, 1, 0]
    with pytest.raises(ValueError, match="points"):
        nearest_transitions(points, np.zeros((2, 3)))


def hand_made_transitions():
    """Two well-separated groups of Lunar Lander states that differ along dimension 0 only (and in their
    contact flags), so the state nearest each group's mean is known: index 1 in group A, index 4 in B."""
    base_a, base_b = np.zeros(8), np.full(8, 10.0)
    base_b[6:] = 1.0  # legs touching
    offsets = [-1.0, 0.1, 1.0, -2.0, 0.5, 1.0]
    states = np.array([(base_a if k < 3 else base_b) + np.eye(8)[0] * o for k, o in enumerate(offsets)])
    actions = np.arange(12, dtype=np.float32).reshape(6, 2)
    return Transitions(
        states.astype(np.float32), actions, states.astype(np.float32) + 0.5, np.zeros(6), np.zeros(6, dtype=np.int64)
    )


def test_kmeans_keeps_the_recorded_transition_nearest_each_centre():
    t = hand_made_transitions()
    s = cluster_transitions("lunarlander", t, clusters=2, seed=0)
    assert s.rule == "recorded" and s.states.shape == (2, 8) and s.actions.shape == (2, 2)
    chosen = sorted(int(np.flatnonzero((t.states == row).all(axis=1))[0]) for row in s.states)
    assert chosen == [1, 4]
    for row, action, nxt in zip(s.states, s.actions, s.next_states):  # the recorded action and real next state
        k = int(np.flatnonzero((t.states == row).all(axis=1))[0])
        assert np.array_equal(action, t.actions[k]) and np.array_equal(nxt, t.next_states[k])
    assert s.provenance["clusters"] == 2 and s.provenance["rounded_dimensions"] == [6, 7]
    again = cluster_transitions("lunarlander", t, clusters=2, seed=0)
    assert np.array_equal(again.states, s.states) and again.digest() == s.digest()
    with pytest.raises(ValueError, match="clusters"):
        cluster_transitions("lunarlander", t, clusters=7)


def test_recorded_transitions_are_the_trainers_training_episodes():
    t = record_transitions("mountaincar", episodes=2, seed=3, **FAST)
    (run,) = train([preset("mountaincar", "baseline", seed=3, episodes=2, **FAST)])
    returns = [t.rewards[t.episode == e].sum() for e in range(2)]
    assert returns == pytest.approx(run.records["train_return"], abs=1e-9)
    assert [int((t.episode == e).sum()) for e in range(2)] == run.records["train_length"]
    same_episode = t.episode[1:] == t.episode[:-1]
    assert np.array_equal(t.next_states[:-1][same_episode], t.states[1:][same_episode])
    again = record_transitions("mountaincar", episodes=2, seed=3, **FAST)
    assert np.array_equal(again.states, t.states) and np.array_equal(again.actions, t.actions)


def test_a_kmeans_state_set_from_a_short_baseline_run_is_deterministic():
    t = record_transitions("mountaincar", episodes=1, seed=0, **FAST)
    a = cluster_transitions("mountaincar", t, clusters=10, seed=1)
    b = cluster_transitions("mountaincar", t, clusters=10, seed=1)
    assert a.states.shape[1] == 2 and 1 <= len(a) <= 10 and np.array_equal(a.states, b.states)
    members = {tuple(r) for r in t.states.tolist()}
    assert all(tuple(r) in members for r in a.states.tolist())  # real recorded states, not centres


def test_state_set_file_round_trip_and_bad_input(tmp_path):
    s = cluster_transitions("lunarlander", hand_made_transitions(), clusters=2, seed=0)
    path = s.save(tmp_path)
    back = load_stateset(path)
    assert back.digest() == s.digest() and back.provenance == s.provenance
    with pytest.raises(ValueError, match=r"states have shape \(4, 3\), expected \(n >= 1, 2\)"):
        StateSet("mountaincar", np.zeros((4, 3)))
    with pytest.raises(ValueError, match="together"):
        StateSet("lunarlander", np.zeros((4, 8)), actions=np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r"actions have shape \(4, 3\)"):
        StateSet("lunarlander", np.zeros((4, 8)), np.zeros((4, 3)), np.zeros((4, 8)))
    with pytest.raises(ValueError, match="no exact simulator"):
        StateSet("lunarlander", np.zeros((4, 8)))
    path.write_bytes(b"not a state set")
    with pytest.raises(ResultsError, match="not a readable minimm state set"):
        load_stateset(path)


@pytest.mark.parametrize("kind", ["state set", "snapshot file"])
def test_a_file_of_another_format_or_version_names_both(tmp_path, kind):
    """State sets and snapshot files share one header check (``results.check_header``)."""
    fmt = {"state set": "minimm.stateset", "snapshot file": "minimm.snapshots"}[kind]
    load = {"state set": load_stateset, "snapshot file": load_snapshots}[kind]
    for meta, message in (
        ({"format": "other"}, f"not a minimm {kind} \\(no format field"),
        ({"format": fmt, "format_version": 99}, f"minimm {kind} of format version 99, this minimm reads 1"),
    ):
        path = tmp_path / "file.npz"
        np.savez(path, meta=np.array(json.dumps(meta)), states=np.zeros((1, 2)))
        with pytest.raises(ResultsError, match=message):
            load(path)


def test_a_state_set_of_another_environment_is_refused():
    s = cluster_transitions("lunarlander", hand_made_transitions(), clusters=2, seed=0)
    with pytest.raises(ValueError, match="lunarlander"):
        Trainer(mc_configs(agents=("gated",)), stateset=s)


# ---------------------------------------------------------------------- snapshots
def np_mlp(flat, spec, x, side=None):
    """The network by hand in float64."""
    p = {k: v[0].double().numpy() for k, v in layers(flat[None], spec).items()}
    h = np.maximum(x @ p["w0"] + p["b0"][0], 0)
    if side is not None:
        h = np.concatenate([h, side], axis=1)
    h = np.maximum(h @ p["w1"] + p["b1"][0], 0)
    out = h @ p["w2"] + p["b2"][0]
    return np.tanh(out) if spec.output == "tanh" else out


def test_snapshots_have_their_shapes_and_test_returns(tiny_run):
    out, runs = tiny_run
    for run in runs:
        snaps = load_snapshots(snapshot_path(out, run.config))
        assert snaps.episodes == [2, 4] and snaps.every == 2
        assert snaps.test_return == [run.records["test_return"][1], run.records["test_return"][3]]
        assert snaps.array("action").shape == (2, 400, 1)
        assert all(snaps.array(k).shape == (2, 400) for k in QUANTITIES[1:])
        # Every training state since the previous snapshot was counted once, at its nearest grid state.
        lengths = run.records["train_length"]
        assert snaps.array("visits").sum(axis=1).tolist() == [lengths[0] + lengths[1], lengths[2] + lengths[3]]
    baseline = load_snapshots(snapshot_path(out, runs[0].config))
    assert np.all(baseline.array("intrinsic") == 0)  # the baseline has no intrinsic reward


def test_the_last_snapshot_is_a_direct_evaluation_of_the_checkpointed_networks(tiny_run):
    from minimm.agent.population import PopulationAgent
    from minimm.run.store import RunStore

    out, runs = tiny_run
    config = runs[1].config
    state = RunStore(out, config).load_checkpoint()["state"]["agent"]  # saved when episode 4's training ended
    agent = PopulationAgent([config], 2, 1)
    specs = agent.specs
    nets = state["nets"]
    snaps = load_snapshots(snapshot_path(out, config))
    s = mountain_car_grid().states.astype(np.float64)
    mu = np_mlp(nets["actor"], specs["actor"], s)
    assert snaps.values["action"][-1] == pytest.approx(mu, abs=1e-5)
    q = np_mlp(nets["critic"], specs["critic"], s, side=mu)[:, 0]
    assert snaps.values["q"][-1] == pytest.approx(q, abs=1e-5)
    # The real next states of the snapshot's actions, stepped by gymnasium itself.
    env = gymnasium.make("MountainCarContinuous-v0")
    env.reset(seed=0)
    a = snaps.values["action"][-1]
    nxt = []
    for k in range(len(s)):
        env.unwrapped.state = s[k].astype(np.float32)
        nxt.append(env.step(a[k])[0])
    sa = np.concatenate([s, a.astype(np.float64)], axis=1)
    e = ((np_mlp(nets["fm"], specs["fm"], sa) - np.array(nxt, dtype=np.float64)) ** 2).mean(axis=1)
    e_hat = np_mlp(nets["mc"], specs["mc"], sa)[:, 0]
    assert snaps.values["error"][-1] == pytest.approx(e, rel=1e-4, abs=1e-7)
    assert snaps.values["estimate"][-1] == pytest.approx(e_hat, abs=1e-5)
    # Gated reward (eq. 7 with eq. 5 where |e - ẽ| > σ = 0.01), by hand; skip states on the threshold's edge.
    # Eq. 5 with ẽ's own sign (the default negative_estimate="signed"): e/ẽ + ẽ/e - 2 = (e - ẽ)² / (e ẽ).
    assert config.negative_estimate == "signed"
    ec = np.maximum(e, 1e-6)
    hc = np.where(e_hat > 0, np.maximum(e_hat, 1e-6), np.minimum(e_hat, -1e-6))
    surprise = np.where(np.abs(e - e_hat) > 0.01, (ec - hc) ** 2 / (ec * hc), 0.0)
    gated = np.maximum(np.tanh(e), np.tanh(surprise))
    clear = np.abs(np.abs(e - e_hat) - 0.01) > 1e-4
    assert clear.sum() > 300
    assert snaps.values["intrinsic"][-1][clear] == pytest.approx(gated[clear], rel=1e-4, abs=1e-6)


def test_a_resumed_run_ends_with_the_snapshots_of_an_uninterrupted_one(tmp_path):
    cfg = mc_configs(agents=("gated",), episodes=5, checkpoint_every=3)
    train(cfg, out=tmp_path / "whole")
    cut = Trainer(cfg, out=tmp_path / "cut")
    cut.run(max_agent_steps=4 * 80)  # four episodes: snapshots 2 and 4 written, checkpoint at 3
    cut.close()
    assert load_snapshots(snapshot_path(tmp_path / "cut", cfg[0])).episodes == [2, 4]
    resumed = Trainer(cfg, out=tmp_path / "cut")
    assert resumed.runs[0].episodes == 3 and resumed.snapshots.runs[0].episodes == [2]  # 4 is dropped
    resumed.run()
    resumed.close()
    a = load_snapshots(snapshot_path(tmp_path / "whole", cfg[0]))
    b = load_snapshots(snapshot_path(tmp_path / "cut", cfg[0]))
    assert a.episodes == b.episodes == [2, 4] and a.test_return == b.test_return
    for k in QUANTITIES + ("visits",):
        assert np.array_equal(a.array(k), b.array(k)), k


def test_in_memory_snapshots_equal_those_on_disk(tiny_run):
    out, runs = tiny_run
    trainer = Trainer(mc_configs())
    trainer.run()
    on_disk = load_snapshots(snapshot_path(out, runs[1].config))
    assert np.array_equal(trainer.snapshots.runs[1].array("error"), on_disk.array("error"))


@pytest.mark.parametrize("damage", ["garbage", "other_run", "other_every"])
def test_a_corrupt_or_foreign_snapshot_file_is_an_error_and_kept(tmp_path, tiny_run, damage):
    out, runs = tiny_run
    work = tmp_path / "run"
    shutil.copytree(out, work)
    path = snapshot_path(work, runs[1].config)
    if damage == "garbage":
        path.write_bytes(b"PK\x03\x04 broken")
    elif damage == "other_run":
        shutil.copy(snapshot_path(work, runs[0].config), path)
    before = path.read_bytes()
    every = 4 if damage == "other_every" else 2
    message = {"garbage": "not a readable", "other_run": "another run", "other_every": "another snapshot_every"}[damage]
    with pytest.raises(ResultsError, match=message):
        Trainer(mc_configs(episodes=6, snapshot_every=every), out=work)
    assert path.read_bytes() == before


def test_a_missing_snapshot_file_cannot_be_resumed(tmp_path, tiny_run):
    out, runs = tiny_run
    work = tmp_path / "run"
    shutil.copytree(out, work)
    snapshot_path(work, runs[1].config).unlink()
    with pytest.raises(ResultsError, match="missing"):
        Trainer(mc_configs(episodes=6), out=work)


# ---------------------------------------------------------------------- projection
def test_tsne_is_cached_and_recomputed_for_changed_states(tmp_path, monkeypatch):
    calls = []
    real = projection_module._tsne

    def counting(points, perplexity, seed):
        calls.append(len(points))
        return real(points, perplexity, seed)

    monkeypatch.setattr(projection_module, "_tsne", counting)
    rng = np.random.default_rng(0)
    states = rng.normal(size=(30, 8)).astype(np.float32)
    s = StateSet("lunarlander", states, np.zeros((30, 2)), states + 0.1)
    path = s.save(tmp_path)
    coords, axes = project(s, cache=path)
    assert coords.shape == (30, 2) and axes == ("t-SNE 1", "t-SNE 2") and calls == [30]
    assert (tmp_path / TSNE_FILE).exists()
    again, _ = project(s, cache=tmp_path)
    assert calls == [30] and np.array_equal(again, coords)  # read back, not recomputed
    changed = StateSet("lunarlander", states * 2, np.zeros((30, 2)), states)
    project(changed, cache=tmp_path)
    assert calls == [30, 30]
    raw, raw_axes = project(mountain_car_grid(), cache=tmp_path)  # two dimensions: the raw axes, no t-SNE
    assert (
        raw_axes == ("position", "velocity") and np.array_equal(raw, mountain_car_grid().states) and calls == [30, 30]
    )


# ---------------------------------------------------------------------- animation
def test_robust_limits_by_hand():
    assert robust_limits(np.arange(101.0)) == pytest.approx((1.0, 99.0))
    lo, hi = robust_limits(np.full(10, 3.0))
    assert lo < 3.0 < hi


def test_panels_fix_each_colour_scale_across_frames(tiny_run):
    out, _ = tiny_run
    gated = load_animation_data(out, "gated", 0)
    titles = [p.title for p in panels(gated)]
    assert titles[0].startswith("actor") and titles[-1] == "intrinsic reward" and len(titles) == 5
    q = panels(gated)[1]
    assert q.limits == pytest.approx(robust_limits(gated.snapshots.array("q")))
    error, estimate = panels(gated)[2:4]
    assert error.limits == estimate.limits  # e and ẽ on one scale
    baseline = load_animation_data(out, "baseline", 0)
    assert "intrinsic reward" not in [p.title for p in panels(baseline)]


def test_describe_run_gives_the_budget_snapshots_and_mean_return(tiny_run):
    out, _ = tiny_run
    data = load_animation_data(out, "gated", 0)
    line = describe_run(data, [10.0, 20.0, 60.0], paper_episodes=1000)
    snaps = data.snapshots
    assert line.startswith("gated seed 0 with snapshots, trained alone: 3 episodes (the paper's budget: 1000)")
    assert f"{len(snaps)} snapshots (episodes {snaps.episodes[0]}..{snaps.episodes[-1]})" in line
    assert f"{len(data.stateset)} states; its mean test return 30.0" in line


def test_a_chapters_run_video_is_made_once_and_read_back_until_its_files_change(tiny_run, tmp_path, monkeypatch):
    from minimm.book import show_run_video

    if animation_module.find_ffmpeg() is None:
        pytest.skip("no ffmpeg: the video is a frame strip")
    out, _ = tiny_run
    folder = tmp_path / "animation"
    shutil.copytree(out, folder)
    monkeypatch.delenv("MINIMM_FAST", raising=False)  # the full-mode video, the one a build keeps
    data = load_animation_data(folder, "gated", 0)
    first = show_run_video(data, cache=folder)
    (video,) = folder.glob("mountaincar-gated-seed0.video-*.mp4")
    assert "<video" in first.data and base64.b64encode(video.read_bytes()).decode() in first.data

    def no_encoding(*args, **kwargs):
        raise AssertionError("the video was encoded again although its files did not change")

    monkeypatch.setattr(animation_module, "embed_video", no_encoding)
    assert show_run_video(data, cache=folder).data == first.data
    monkeypatch.undo()
    monkeypatch.delenv("MINIMM_FAST", raising=False)
    with open(folder / "stateset.npz", "ab") as f:  # other files: another key, the old video goes
        f.write(b"\0")
    show_run_video(data, cache=folder)
    (again,) = folder.glob("mountaincar-gated-seed0.video-*.mp4")
    assert again.name != video.name
    monkeypatch.setenv("MINIMM_FAST", "1")  # fast mode neither reads nor writes the kept video
    monkeypatch.setattr(animation_module, "embed_video", no_encoding)
    with pytest.raises(AssertionError, match="encoded again"):
        show_run_video(data, cache=folder)


def test_embedded_video_is_an_mp4_within_its_budget(tiny_run):
    out, _ = tiny_run
    data = load_animation_data(out, "gated", 0)
    video = embed_video(data, fps=2, dpi=40)
    assert "<video" in video.html and len(video.html) <= 2 * 1024 * 1024
    mp4 = base64.b64decode(video.html.split("base64,")[1].split('"')[0])
    assert mp4[4:8] == b"ftyp" and mp4 == video.mp4
    # A budget that the full version misses: fewer frames or a lower resolution, still a video.
    small = embed_video(data, max_bytes=len(video.html) - 1, fps=2, dpi=40)
    assert len(small.html) < len(video.html) and (len(small.frames) < 2 or small.dpi < 40)
    with pytest.raises(ValueError, match="fits"):
        embed_video(data, max_bytes=100, fps=2, dpi=30, frames=[0])


def test_gif_and_mp4_files(tiny_run, tmp_path):
    from PIL import Image

    out, _ = tiny_run
    data = load_animation_data(out, "gated", 0)
    gif = save_animation(data, tmp_path / "a.gif", fps=2, dpi=30)
    assert gif.read_bytes()[:6] == b"GIF89a"
    with Image.open(gif) as im:
        assert im.n_frames == 2
    mp4 = save_animation(data, tmp_path / "a.mp4", fps=2, dpi=30, frames=[1])
    assert mp4.read_bytes()[4:8] == b"ftyp"
    with pytest.raises(ValueError, match=r"\.mp4 or \.gif"):
        save_animation(data, tmp_path / "a.avi")


def test_without_ffmpeg_a_strip_of_frames_is_shown(tiny_run, tmp_path, monkeypatch):
    import matplotlib.figure

    out, _ = tiny_run
    data = load_animation_data(out, "gated", 0)
    monkeypatch.setattr(animation_module, "find_ffmpeg", lambda: None)
    fig = show(data)
    assert isinstance(fig, matplotlib.figure.Figure) and len(fig.axes) >= 2 * 5
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    assert buffer.getvalue()[:4] == b"\x89PNG"
    with pytest.raises(ValueError, match="imageio-ffmpeg"):
        save_animation(data, tmp_path / "a.mp4")
    assert len(frame_strip(data, [0]).axes) >= 5


def test_animation_data_errors(tiny_run, tmp_path):
    out, _ = tiny_run
    with pytest.raises(ValueError, match="unknown agent 'nope'"):
        load_animation_data(out, "nope", 0)
    with pytest.raises(
        ValueError, match=r"no snapshots of agent 'gated' with seed 7; there are: mountaincar-baseline-seed0"
    ):
        load_animation_data(out, "gated", 7)
    with pytest.raises(ResultsError, match="no snapshot files"):
        load_animation_data(tmp_path, "gated", 0)
    work = tmp_path / "other_set"
    shutil.copytree(out, work)
    mountain_car_grid(5, 5).save(work)
    with pytest.raises(ResultsError, match="another state set"):
        load_animation_data(work, "gated", 0)


# ---------------------------------------------------------------------- command line
def test_cli_train_with_snapshots_stateset_and_animate(tmp_path, capsys):
    out = tmp_path / "exp"
    assert main(["stateset", "mountaincar", "--out", str(out), "--grid", "6,5"]) == 0
    assert main(["stateset", "mountaincar", "--out", str(out)]) == 2  # never overwrites a state set
    assert "exists" in capsys.readouterr().err
    assert (
        main(
            [
                "train",
                "mountaincar",
                "--agent",
                "gated",
                "--seeds",
                "0",
                "--episodes",
                "2",
                "--no-compile",
                "--max-episode-steps",
                "40",
                "--snapshot-every",
                "1",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    snaps = load_snapshots(out / "mountaincar-gated-seed0.snapshots.npz")
    assert snaps.episodes == [1, 2] and snaps.array("q").shape == (2, 30)  # the 6 × 5 grid of the directory
    assert main(["animate", str(out), "--out", str(tmp_path / "a.gif"), "--dpi", "30"]) == 0
    assert (tmp_path / "a.gif").read_bytes()[:6] == b"GIF89a"
    capsys.readouterr()
    assert main(["animate", str(out), "--agent", "baseline"]) == 2
    assert "no snapshots of agent 'baseline' with seed 0" in capsys.readouterr().err
    assert main(["animate", str(out), "--seed", "3"]) == 2
    assert main(["animate", str(out), "--agent", "nope"]) == 2
    assert "unknown agent 'nope'" in capsys.readouterr().err


def test_cli_stateset_for_lunar_lander_clusters_a_recorded_run_and_caches_its_tsne(tmp_path):
    assert (
        main(
            [
                "stateset",
                "lunarlander",
                "--out",
                str(tmp_path),
                "--episodes",
                "1",
                "--clusters",
                "8",
                "--max-episode-steps",
                "40",
                "--no-compile",
                "--quiet",
            ]
        )
        == 0
    )
    s = load_stateset(tmp_path)
    assert s.env == "lunarlander" and s.rule == "recorded" and s.states.shape[1] == 8 and 1 <= len(s) <= 8
    assert s.provenance["episodes"] == 1 and s.provenance["clusters"] == 8
    assert (tmp_path / TSNE_FILE).exists()


def test_train_without_a_state_set_for_lunar_lander_says_how_to_make_one(tmp_path):
    cfg = [preset("lunarlander", "gated", seed=0, episodes=1, compile=False, max_episode_steps=20, snapshot_every=1)]
    with pytest.raises(ValueError, match="minimm stateset lunarlander"):
        Trainer(cfg, out=tmp_path)


def test_a_snapshot_run_set_aside_takes_its_snapshots_along(tmp_path):
    from minimm.run.store import RunStore

    train(mc_configs(agents=("gated",), episodes=2), out=tmp_path)
    for checkpoint in tmp_path.glob("mountaincar-gated-seed0.ckpt*"):  # lost: the checkpoint and the one before it
        checkpoint.unlink()
    longer = mc_configs(agents=("gated",), episodes=4)[0]
    moved = RunStore(tmp_path, longer).set_aside_if_unresumable()
    assert moved == tmp_path / "unresumable" / "mountaincar-gated-seed0.2-episodes.json"
    assert sorted(p.name for p in moved.parent.iterdir()) == [
        "mountaincar-gated-seed0.2-episodes.json",
        "mountaincar-gated-seed0.2-episodes.snapshots.npz",
    ]
    assert not list(tmp_path.glob("mountaincar-gated-seed0.*"))
    run = Trainer([longer], out=tmp_path).run()[0]  # starts anew, snapshots and all
    assert run.episodes == 4 and load_snapshots(snapshot_path(tmp_path, longer)).episodes == [2, 4]


def test_show_committed_run_names_the_settings_that_differ_from_the_preset(tmp_path, capsys):
    import matplotlib

    matplotlib.use("Agg")
    from minimm.book import show_committed_run

    train(mc_configs(agents=("gated",), episodes=2, negative_estimate="clamp"), out=tmp_path)
    data = show_committed_run(tmp_path, "mountaincar", "gated", 0, paper_episodes=1000)
    printed = capsys.readouterr().out
    assert len(data.snapshots) == 1 and "2 episodes (the paper's budget: 1000)" in printed
    assert "negative_estimate 'clamp' (the preset: 'signed')" in printed and "max_episode_steps 80" in printed


def test_strip_columns_spread_the_panels_evenly_over_the_rows():
    # Mountain Car 5, Lunar Lander 6, Half Cheetah 10 panels, in rows of at most four
    assert [strip_columns(n, 4) for n in (5, 6, 10)] == [3, 3, 4]
    assert strip_columns(6, 5) == 3, "six panels: 3 + 3, not 5 + 1"
    assert strip_columns(4, 4) == 4 and strip_columns(1, 4) == 1 and strip_columns(5, 2) == 2
    for n in range(1, 13):
        for most in (2, 3, 4, 5):
            c = strip_columns(n, most)
            rows = -(-n // c)
            assert c <= most and rows == -(-n // most), f"{n} panels, at most {most}: as few rows as allowed"
            assert n - (rows - 1) * c >= c - (rows - 1), f"{n} panels, at most {most}: the last row is not left short"
    with pytest.raises(ValueError, match="n_panels >= 1 and max_columns >= 1"):
        strip_columns(0, 4)


def _smallest_text_in_column(fig, column_px=700):
    """The smallest visible text of ``fig``, in points as a reader sees it in the book's 700 px column: the
    figure is saved as the notebook shows it (PNG, tight box, its own dpi), shrunk to the column if wider,
    and a point counted at 100 dpi. Returns (that size, the PNG's width in pixels)."""
    import matplotlib.image
    from matplotlib.text import Text

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", bbox_inches="tight", dpi=fig.dpi)
    buffer.seek(0)
    width = matplotlib.image.imread(buffer).shape[1]
    shown = min(1.0, column_px / width) * fig.dpi / 100.0
    sizes = [
        t.get_fontsize() * shown
        for t in fig.findobj(Text)
        if t.get_visible() and t.get_text().strip() and (t.axes is None or t.axes.axison)
    ]
    return min(sizes), width


def test_frame_strip_text_is_at_least_9_points_in_the_books_column(tiny_run):
    import matplotlib.pyplot as plt

    out, _ = tiny_run
    data = load_animation_data(out, "gated", 0)
    for dpi in (100, 200):  # dpi changes the resolution, not what the column shows
        fig = frame_strip(data, dpi=dpi)
        smallest, width = _smallest_text_in_column(fig)
        assert smallest >= 9, f"dpi {dpi}: a text of {smallest:.1f} pt in the 700 px column"
        assert width <= 1.05 * 7 * dpi, f"dpi {dpi}: the strip is {width} px wide, wider than the column"
        grid = fig.axes[0].get_gridspec()
        assert grid.ncols == 3, "five panels: 3 + 2"
        plt.close(fig)
    wide, ax = plt.subplots(figsize=(14, 3), dpi=100)  # the measure can fail: 9 pt in twice the column's width
    ax.tick_params(labelsize=9)
    ax.set_title("title", fontsize=12)
    assert _smallest_text_in_column(wide)[0] < 6, "shrunk to the column, 9 pt ticks read as about 5 pt"
    plt.close(wide)


def test_frame_strip_wraps_its_panels_and_fits_each_frame(tiny_run):
    import matplotlib.pyplot as plt

    out, _ = tiny_run
    data = load_animation_data(out, "gated", 0)
    ps = panels(data)
    assert len(ps) == 5  # Mountain Car: actor, critic, error, estimate, intrinsic
    last = len(data.snapshots) - 1
    fig = frame_strip(data, [0, last], max_columns=2)
    scatters = [ax for ax in fig.axes if ax.collections and ax.get_label() != "<colorbar>"]
    assert len(scatters) == 2 * 5, "one scatter per panel and frame"
    assert sum(not ax.axison for ax in fig.axes) == 2, "each frame's third row has one empty place, switched off"
    grid = fig.axes[0].get_gridspec()
    assert (grid.nrows, grid.ncols) == (2 * 3, 2), "five panels in rows of two: three rows per frame"
    plt.close(fig)
    for j in (0, last):
        limits = frame_limits(data, j)
        titles = [p.title for p in ps]
        q, e, e_hat = (
            titles.index(t) for t in ("critic Q(s, π(s))", "forward-model error e", "meta-critic estimate ẽ")
        )
        assert limits[q] == pytest.approx(robust_limits(ps[q].values[j])), "the critic's colours fit its frame"
        joint = robust_limits(np.concatenate([ps[e].values[j], ps[e_hat].values[j]]))
        assert limits[e] == limits[e_hat] == pytest.approx(joint), "error and estimate share their frame's scale"
        assert limits[0] == ps[0].limits, "the actor keeps the run's range"
    run_wide = frame_strip(data, [0, last], scale="run")
    assert len([ax for ax in run_wide.axes if ax.collections and ax.get_label() != "<colorbar>"]) == 2 * 5
    plt.close(run_wide)
    with pytest.raises(ValueError, match="scale must be 'frame' or 'run'"):
        frame_strip(data, scale="log")
    with pytest.raises(ValueError, match="max_columns must be at least 1"):
        frame_strip(data, max_columns=0)
