# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 12. Watching an agent learn: the visual analysis tool
#
# A learning curve says *how well* an agent does, episode after episode; it does not say *what its modules
# believe*. The paper's authors built a tool for that (§IV, "Visual analysis of agent learning", and Fig. 4):
# at the end of every episode they evaluated the actor, the critic, the forward model and the meta-critic on
# one fixed set of states, drew each as a scatter plot coloured by its output, and played the plots as a
# video. Their reading of those videos is the paper's only evidence for *why* the gated agent helps:
# surprise "mainly occurs at the beginning of the training ... but then it happens when the agent visits an
# unusual state ... for the first time", and "the metacritic started to underestimate the prediction error
# ... when the length of trajectories increased".
#
# This chapter rebuilds the tool (`minimm.run.statesets`, `minimm.run.snapshots`, `minimm.visual.projection`,
# `minimm.visual.animation`), applies it to a Mountain Car and a Lunar Lander gated agent, and measures both
# observations with numbers instead of reading them off a video.
#
# **Learning objectives.** After this chapter you can
#
# - build the fixed state set $\mathcal S_V$ for a low-dimensional state space (a grid) and a high-dimensional one
#   (k-means over a recorded run), and say why each member needs a *real* transition $(s, a, s')$;
# - say exactly when a snapshot is taken and what its five quantities are, and check one snapshot against
#   the networks by hand;
# - read a frame of the animation, on the raw axes of Mountain Car or on a t-SNE map of Lunar Lander;
# - turn the paper's two observations into measurements (surprise on first visits; $\tilde e - e$ on
#   visited and unvisited states) and say what our runs do and do not show.

# %% tags=["hide-input"]
import math
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import torch
from scipy.stats import spearmanr

import minimm
from minimm.book import book_results, budget, fast_mode, show_run_video
from minimm.presets import preset
from minimm.core.forward_model import forward_model_error
from minimm.core.meta_critic import estimate_error
from minimm.core.networks import mlp_forward
from minimm.paper.formulas import gated_reward, surprise_reward
from minimm.run.records import load_run
from minimm.run.snapshots import QUANTITIES
from minimm.run.statesets import load_stateset, mountain_car_grid, mountain_car_next_states, standardise
from minimm.run.trainer import Trainer
from minimm.visual.animation import frame_strip, load_animation_data, save_animation, show
from minimm.visual.build import (
    DEFAULT_CLUSTERS,
    build_stateset,
    cluster_transitions,
    nearest_transitions,
    record_transitions,
)
from minimm.figures import use_column_figures

use_column_figures()  # every figure at the column's width, its text at least 9 pt

torch.set_num_threads(1)  # one thread: these networks are too small for a second one to help
np.random.seed(0)
print("fast mode:", "on (MINIMM_FAST=1): tiny runs trained here" if fast_mode() else "off: the committed runs")




def committed(env: str, agent: str = "gated", seed: int = 0) -> Path | None:
    """book/results/ENV/animation when it holds that run's snapshots and the state set, else None."""
    d = book_results(env) / "animation"
    ok = (d / "stateset.npz").exists() and (d / f"{env}-{agent}-seed{seed}.snapshots.npz").exists()
    return d if ok else None


WORK = tempfile.TemporaryDirectory()  # everything this chapter trains goes here
work = Path(WORK.name)

# %% [markdown]
# ## 12.1 The state set $\mathcal S_V$
#
# Every frame must show the *same* states, or a change of colour could be a change of state rather than a
# change of mind. So the tool first fixes a set $\mathcal S_V$ of states (the paper's $S_n$) that covers
# the part of the state space the agent can reach. Three of the five quantities need only a state: the
# actor's action $\pi_\phi(s)$, the critic's $Q_\theta(s, \pi_\phi(s))$ and (with an action) the
# meta-critic's $\tilde e(s, a)$. The forward model's error (eq. 2), $e = \frac{1}{n}\lVert \Pi(s, a) - s' \rVert^2$, also needs the **next state** $s'$ that really
# follows. The authors patched their environments with a `set_state`; `minimm` needs no patch.
#
# **Mountain Car: a grid, stepped exactly.** The state is two numbers, position in $[-1.2, 0.6]$ and velocity
# in $[-0.07, 0.07]$, so a $20 \times 20$ grid covers it (the paper says a grid; $20 \times 20$ is the
# authors' code's). At each snapshot every grid state is stepped with the actor's *own* noise-free action
# by `minimm.envs.BatchedMountainCar`, which is bit for bit gymnasium's Mountain Car and can be `place()`d
# at any state: $e$ is the error on the next state of the action the agent would take there.

# %%
grid = mountain_car_grid()
print(f"{len(grid)} states, rule {grid.rule!r}, first {grid.states[0]}, last {grid.states[-1]}")
actions = np.random.default_rng(0).uniform(-1, 1, size=(len(grid), 1)).astype(np.float32)
next_states = mountain_car_next_states(grid.states, actions)

# Checked against gymnasium itself on a few grid states: place the car, step, compare every bit.
import gymnasium  # noqa: E402

env = gymnasium.make("MountainCarContinuous-v0")
env.reset(seed=0)
for k in (0, 57, 210, 399):
    env.unwrapped.state = grid.states[k].copy()
    assert np.array_equal(env.step(actions[k])[0], next_states[k])
print("grid steps equal gymnasium's:", next_states[[0, 57, 210, 399]].tolist())

# %% [markdown]
# **Higher dimensions: k-means and the nearest real transition.** Lunar Lander has 8 state dimensions and
# Half Cheetah 26; a grid is out of the question, and most of such a box is never reached. The authors
# recorded the states of one complete baseline training run and kept 2,000 k-means
# {cite:p}`lloyd1982,macqueen1967` centres. A centre is an *average* of states, not a state anything ever
# went through, and it has no next state. `minimm` therefore keeps, for each cluster, the **recorded
# transition nearest its centre**: its state, its recorded action (the noisy one the agent really took) and
# its real next state.
#
# `minimm.visual.build.cluster_transitions` does it in four steps: standardise every dimension (Lunar Lander's
# velocities and its 0/1 leg-contact flags live on different scales), round the two contact flags of Lunar
# Lander, run a seeded `MiniBatchKMeans`, and pick the nearest recorded state of each centre. The picture is
# easiest to see in two dimensions, so here is the rule applied to a short recorded Mountain Car run.

# %% mystnb={"image": {"alt": "The recorded states of a Mountain Car baseline run over position and velocity, the k-means centres, and the kept state set: the recorded state nearest each centre."}}
recorded = record_transitions("mountaincar", episodes=budget(full=3, fast=1), seed=0, compile=False,
                              max_episode_steps=budget(full=None, fast=300))
demo_set = cluster_transitions("mountaincar", recorded, clusters=25, seed=0)
print(f"recorded {len(recorded.states)} transitions in {recorded.episode.max() + 1} baseline episode(s); "
      f"kept {len(demo_set)} of 25 clusters")

# The library's choice, redone by hand: standardise, then the nearest recorded state of each k-means centre.
from sklearn.cluster import MiniBatchKMeans  # noqa: E402

z = standardise(recorded.states)
centres = MiniBatchKMeans(n_clusters=25, random_state=0, n_init=3, batch_size=4096).fit(z).cluster_centers_
by_hand = np.argmin(((z[None, :, :] - centres[:, None, :]) ** 2).sum(-1), axis=1)
assert np.array_equal(by_hand, nearest_transitions(z, centres))
assert {tuple(r) for r in recorded.states[by_hand].tolist()} == {tuple(r) for r in demo_set.states.tolist()}
# Every member is a real transition: its next state is the one the environment returned.
k = int(np.flatnonzero((recorded.states == demo_set.states[0]).all(axis=1))[0])
assert np.array_equal(demo_set.next_states[0], recorded.next_states[k])

mean, std = recorded.states.mean(0), recorded.states.std(0)
fig, ax = plt.subplots(figsize=(6.5, 4))
ax.plot(recorded.states[:, 0], recorded.states[:, 1], ".", color="0.8", ms=2, label="recorded states")
ax.plot(centres[:, 0] * std[0] + mean[0], centres[:, 1] * std[1] + mean[1], "x", color="C3", label="k-means centres")
ax.plot(demo_set.states[:, 0], demo_set.states[:, 1], "o", mfc="none", color="C0", label="kept: nearest real state")
ax.set_xlabel("position")
ax.set_ylabel("velocity")
ax.set_title("k-means state set on a recorded baseline run")
ax.legend(fontsize=8)
plt.show()

# %% [markdown]
# Each red cross is a centre; the blue circle next to it is the recorded state that represents it in $\mathcal S_V$.
# The circles lie on the trajectories, the crosses sometimes between them. (Mountain Car itself uses the
# grid; this is only the rule made visible.)
#
# How many clusters? The paper does not say; the authors' code ran k-means with 2,000 over a whole
# training run (4,000 episodes of Lunar Lander). Our state sets come from a few dozen baseline episodes,
# thousands of states (the cell below prints how many), where 2,000 clusters would keep nearly every
# recorded state; `minimm` defaults to `DEFAULT_CLUSTERS` = 500,
# which also keeps t-SNE to seconds and the snapshot files and animations small. The price: a short baseline
# run covers only what an *early* agent does (on Lunar Lander, mostly falling and crashing), so states that
# a later agent reaches, such as hovering or resting on the pad, are represented only by their nearest early
# neighbours. The committed sets were made by `minimm stateset ENV --out DIR`; each records how it was made:

# %%
for env_name in ("lunarlander", "halfcheetah"):
    d = committed(env_name)
    if d is None:
        print(f"{env_name}: no committed state set yet")
        continue
    s = load_stateset(d)
    p = s.provenance
    print(f"{env_name}: {len(s)} members (rule {s.rule!r}) from {p['recorded_transitions']} transitions of "
          f"{p['episodes']} baseline episodes (seed {p['seed']}), {p['clusters']} clusters, rounded dims {p['rounded_dimensions']}")
print("default clusters:", DEFAULT_CLUSTERS)

# %% [markdown]
# ## 12.2 Snapshots: what is recorded, and when
#
# A snapshot evaluates, for one agent, on every member of $\mathcal S_V$:
#
# | quantity | what it is |
# |---|---|
# | `action` | the actor's action $\pi_\phi(s)$ |
# | `q` | the critic's $Q_\theta(s, \pi_\phi(s))$ |
# | `error` | the forward model's error $e$ on the member's transition (eq. 2) |
# | `estimate` | the meta-critic's estimate $\tilde e(s, a)$ of that error (eq. 4) |
# | `intrinsic` | the agent's own intrinsic reward from $e$ and $\tilde e$: none for the baseline, $\tanh(e)$, $\tanh$(eq. 5), or the gate of eq. 7 |
#
# through `PopulationAgent.evaluate`, which computes the intrinsic reward with `minimm.core.motivations.intrinsic_reward`,
# the same function the updates use. Beside them each snapshot stores `visits`: how many states of the
# training episodes since the previous snapshot lay nearest each member (in standardised coordinates). Those
# counts let us tell visited states from unvisited ones below.
#
# **When.** Set `snapshot_every = k` (a `Config` field, so `minimm train ... --snapshot-every 10`) and every
# $k$-th episode is snapshotted at the moment its training episode ends: the same moment the trainer copies
# the actor that plays the noise-free test episode. The recorder is a trainer hook,
# `minimm.run.snapshots.SnapshotRecorder` (a `minimm.run.hooks.TrainerHook`; a population with `snapshot_every > 0`
# gets one by default, or pass `hooks=[SnapshotRecorder(stateset)]`): the trainer calls its `on_step` after
# every training step (to count visits), its `on_episode_end` at that moment, and its `on_record` once the
# test episode is over. Taken only when the record is complete, the snapshot would come too late: by then the
# population has trained on. So the snapshot of episode $k$ shows exactly the networks whose test return is
# point $k$ of the learning curve, and it is stored with that return.
#
# **On disk and on resume.** Each run writes `<run>.snapshots.npz` beside its records, atomically, before
# the episode's checkpoint. A stopped run therefore holds every snapshot up to its checkpoint, and a resumed
# run drops those past it, as it drops records, so it ends with exactly the snapshots of an uninterrupted run
# (the visit counts since the last snapshot are part of the checkpoint). A corrupt or foreign file is an
# error, never overwritten.
#
# Here is a tiny run in memory, and its last snapshot recomputed by hand from the networks: after its last
# training episode an agent trains no more, so `trainer.agent.nets` are the networks of that snapshot.

# %%
cfg = preset("mountaincar", "gated", seed=1, episodes=2, compile=False, max_episode_steps=150, snapshot_every=1)
with Trainer([cfg]) as tiny:
    tiny.run()
snap = tiny.snapshots.runs[0]
print(f"{snap.run}: snapshots of episodes {snap.episodes}, test returns {np.round(snap.test_return, 2).tolist()}")
print({k: snap.array(k).shape for k in QUANTITIES + ("visits",)})

nets, specs = tiny.agent.nets, tiny.agent.specs
with torch.no_grad():
    s = torch.as_tensor(grid.states).unsqueeze(0)                         # [P=1, n, 2]
    mu = mlp_forward(nets["actor"], specs["actor"], s)                     # the actor's own action
    s_next = torch.as_tensor(mountain_car_next_states(grid.states, mu[0].numpy())).unsqueeze(0)
    e = forward_model_error(nets["fm"], specs["fm"], s, mu, s_next)       # eq. 2 on the real next state
    e_hat = estimate_error(nets["mc"], specs["mc"], s, mu)                 # eq. 4
    r = gated_reward(e, surprise_reward(e, e_hat, cfg.sigma, cfg.threshold, cfg.surprise_floor,  # eq. 5, 7
                                        cfg.negative_estimate))
for name, mine in (("action", mu[0]), ("error", e[0]), ("estimate", e_hat[0]), ("intrinsic", r[0])):
    assert np.allclose(snap.values[name][-1], mine.numpy(), rtol=1e-5, atol=1e-7), name
assert snap.array("visits")[-1].sum() == tiny.runs[0].records["train_length"][-1]  # every training state counted once
print("the last snapshot equals the networks evaluated by hand")

# %% [markdown]
# ## 12.3 Where each state is drawn
#
# Mountain Car's frames use its own axes: position across, velocity up. For Lunar Lander and Half Cheetah
# the members are mapped to the plane once by t-SNE {cite:p}`vandermaaten2008` (the paper's choice: it
# keeps states that are close in the full space close on the map, at the price of distances between
# far-apart groups meaning little).
# `minimm.visual.projection.project` runs scikit-learn's t-SNE, seeded, on the standardised states and caches the
# map beside the state set as `stateset.tsne.npz`, keyed by a hash of the states, so a changed set is
# recomputed and an unchanged one is read back.
#
# Each frame then has one panel per quantity (two for Lunar Lander's two-dimensional action). In a video every
# panel's colour scale is **fixed across frames**, from the 1st to the 99th percentile of its values over the
# whole run, so a colour means the same number in every frame. In the static strips of early, middle and late
# frames each panel is **scaled to its own frame**, with its own colour bar: late errors and rewards are
# orders of magnitude below the early ones and would be one flat colour on the run's scale, so compare
# frames by their colour bars there. In both, $e$ and $\tilde e$ share one scale so that they can be compared
# at a glance (where $\tilde e$ is darker than $e$, the meta-critic underestimates); the actor keeps the
# run's range. A frame's panels wrap into rows of at most four, spread evenly (six panels: 3 + 3).
#
# ## 12.4 Mountain Car: the gated agent
#
# The committed run is `minimm train mountaincar --agent gated --seeds 0 --snapshot-every 10` into
# `book/results/mountaincar/animation/` (its `README.md` there gives the exact commands and the budget). In
# fast mode, or if that directory is missing, the chapter trains a short run itself and says so.

# %%
MC_DIR = None if fast_mode() else committed("mountaincar")
if MC_DIR is not None:
    mc = load_animation_data(MC_DIR, "gated", 0)
    mc_records = load_run(MC_DIR / "mountaincar-gated-seed0.json").records
    print(f"showing the committed run in {MC_DIR}")
else:
    mc_cfg = preset("mountaincar", "gated", seed=0, compile=False, episodes=budget(full=40, fast=6),
                    max_episode_steps=budget(full=None, fast=200), snapshot_every=budget(full=2, fast=1))
    with Trainer([mc_cfg], out=work / "mountaincar") as mc_trainer:
        mc_trainer.run()
    mc = load_animation_data(work / "mountaincar", "gated", 0)
    mc_records = mc_trainer.runs[0].records
    print(f"showing a short run trained here: {mc_cfg.episodes} episodes (not the committed data)")
mc_snaps = mc.snapshots
print(f"{len(mc_records['test_return'])} episodes, {len(mc_snaps)} snapshots (episodes {mc_snaps.episodes[0]}.."
      f"{mc_snaps.episodes[-1]} every {mc_snaps.every}), {len(mc.stateset)} grid states")
reached = np.flatnonzero(np.asarray(mc_records["test_length"]) < 999)  # a test episode that ends early reached the flag
print(f"mean test return {np.mean(mc_records['test_return']):.1f}; first test episode at the flag: "
      f"{reached[0] + 1 if len(reached) else 'none'}")

# %% [markdown]
# Three frames, early, middle and late. Read each row left to right: where the actor pushes (red: right,
# blue: left), what the critic expects, the forward model's error and the meta-critic's estimate of it on
# one colour scale, and the gated reward the agent would get for each state.

# %% tags=["hide-input"] mystnb={"image": {"alt": "Three snapshot frames of the gated Mountain Car run, early, middle and late, each a row of maps over the state grid: actor, critic, forward-model error, meta-critic estimate and intrinsic reward."}}
fig = frame_strip(mc)
plt.show()

# %% [markdown]
# The whole run as a video (one frame per snapshot, within a 2 MB budget: fewer frames or a lower resolution
# if needed). Without ffmpeg (`imageio-ffmpeg`) the cell shows a strip of frames instead.

# %% tags=["nbval-ignore-output"]
show_run_video(mc, cache=MC_DIR)  # the committed run's video is encoded once and kept beside it (chapter 14's)

# %% [markdown]
# ## 12.5 The paper's observations, measured
#
# **(a) "Large values of an intrinsic signal ... mainly ... at the beginning of the training ... then when the
# agent visits an unusual state ... for the first time."** Two measurements. The first is the intrinsic reward
# the agent really received, per training step, episode by episode (the records' `intrinsic_return` over
# `train_length`). The second uses the visit counts. Take the snapshot *before* a window of $k$ episodes; among
# the grid states the agent reaches in that window, some are reached **for the first time** in the run. If
# surprise rewards first visits, the reward the agent's modules assign to those states just before it gets
# there should be higher than on states it has visited before.

# %% mystnb={"image": {"alt": "The gated agent's intrinsic reward on the state set against the episode, and the reward just before a first visit against the reward of states visited before."}}
def first_visit_table(snaps):
    """Per window j: mean intrinsic reward at snapshot j-1 on states first visited in window j, and on
    states visited before; also the count of first visits."""
    visits = snaps.array("visits") > 0
    seen = np.cumsum(visits, axis=0) > 0          # visited at least once up to snapshot j
    r = snaps.array("intrinsic")
    rows = []
    for j in range(1, len(visits)):
        new = visits[j] & ~seen[j - 1]
        old = seen[j - 1]
        if new.any() and old.any():
            rows.append((snaps.episodes[j], new.sum(), r[j - 1][new].mean(), r[j - 1][old].mean()))
    return np.array(rows).reshape(-1, 4)


def per_step_intrinsic(records):
    return np.asarray(records["intrinsic_return"]) / np.asarray(records["train_length"])


mc_step_r = per_step_intrinsic(mc_records)
mc_first = first_visit_table(mc_snaps)
tenth = max(1, len(mc_step_r) // 10)
print(f"intrinsic reward per training step: first {tenth} episodes {mc_step_r[:tenth].mean():.3g}, "
      f"the rest {mc_step_r[tenth:].mean():.3g}")
if len(mc_first):
    better = (mc_first[:, 2] > mc_first[:, 3]).mean()
    print(f"{len(mc_first)} windows with first visits ({int(mc_first[:, 1].sum())} states in all); the reward "
          f"just before was higher on first-visited states than on visited ones in {better:.0%} of them "
          f"(means {mc_first[:, 2].mean():.3f} vs {mc_first[:, 3].mean():.3f})")

fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 3.6))
episodes = np.arange(1, len(mc_step_r) + 1)
ax1.plot(episodes, mc_step_r, lw=0.8, label="received, per training step")
ax1.plot(mc_snaps.episodes, mc_snaps.array("intrinsic").mean(axis=1), "o-", ms=3, label="mean over the grid (snapshots)")
ax1.set_xlabel("episode")
ax1.set_ylabel("gated intrinsic reward")
ax1.legend(fontsize=8)
ax1.set_title("intrinsic reward over training")
if len(mc_first):
    ax2.plot(mc_first[:, 0], mc_first[:, 2], "o-", ms=3, label="states first visited in the next window")
    ax2.plot(mc_first[:, 0], mc_first[:, 3], "s-", ms=3, label="states visited before")
ax2.set_xlabel("episode (end of the window)")
ax2.set_ylabel("reward at the snapshot before")
ax2.legend(fontsize=8)
ax2.set_title("surprise ahead of first visits")
plt.tight_layout()
plt.show()

# %% [markdown]
# Look at the left panel's first episodes and at whether the circles in the right panel lie above the
# squares. (An honest caveat: the gated reward saturates at 1 wherever the meta-critic's estimate is positive
# and $\lvert e - \tilde e\rvert$ is large against it, so the comparison is mostly about *where* it is
# saturated.)

# %% [markdown]
# Is the early reward surprise, or $\tanh(e)$ of a forward model that is still poor everywhere? The records
# keep one sum per episode and cannot say; the snapshots can, on the grid. At each snapshot a grid state's
# gated reward was won by surprise where it exceeds $\tanh(e)$, what the gate passes otherwise. Weighting
# each state by how often the agent visited it since the previous snapshot gives the share of the reward on
# visited states that surprise paid, the share chapter 8 measures step by step on its own runs.

# %%
def surprise_share(snaps, until: int) -> float:
    """Of the gated reward on the grid states the agent visited, over the snapshots up to episode ``until``
    and weighted by the visits, the share paid where eq. 5's surprise won the gate (more than tanh(e))."""
    r, e, visits = snaps.array("intrinsic"), snaps.array("error"), snaps.array("visits")
    won = r > np.tanh(e.astype(np.float64)) * (1 + 1e-5) + 1e-9  # float32 values: room for the last bit
    early = np.asarray(snaps.episodes) <= until
    paid = (visits * r)[early]
    return float((paid * won[early]).sum() / paid.sum()) if paid.sum() > 0 else float("nan")


early_share = surprise_share(mc_snaps, tenth)
first_ten = min(10, tenth)
in_first_ten = mc_step_r[:first_ten].sum() / mc_step_r[:tenth].sum()
print(f"of the reward received in the first {tenth} episodes, {in_first_ten:.0%} came in the first {first_ten}; "
      f"snapshots up to episode {tenth} (the first at episode {mc_snaps.episodes[0]}): surprise paid "
      f"{early_share:.1%} of the gated reward on visited grid states")

# %% tags=["remove-input"]
if MC_DIR is not None:  # the numbers the text below gives for the committed run
    assert f"{mc_step_r[:tenth].mean():.3g} {mc_step_r[tenth:].mean():.3g}" == "0.0273 4.46e-05"
    assert (tenth, mc_snaps.episodes[0], f"{in_first_ten:.0%}", f"{early_share:.1%}") == (100, 10, "60%", "99.8%")
    assert f"{(mc_snaps.array('estimate')[-1] <= 0).mean():.0%}" == "98%" and reached[0] + 1 == 134

# %% [markdown]
# **(b) "The metacritic started to underestimate the prediction error ... when the length of trajectories
# increased."** Underestimation is $\tilde e - e < 0$. We split the grid at each snapshot into the states the
# agent has visited so far and those it has never visited, and set the gap beside the training episodes'
# length.

# %% mystnb={"image": {"alt": "Mountain Car: the meta-critic's mean miss, estimate minus error, against the episode, beside the steps per training episode."}}
def gap_table(snaps, records):
    """Per snapshot: mean ẽ - e on visited-so-far and never-visited states, and the mean training length of
    the episodes since the previous snapshot."""
    seen = np.cumsum(snaps.array("visits") > 0, axis=0) > 0
    gap = snaps.array("estimate") - snaps.array("error")
    lengths = np.asarray(records["train_length"])
    rows = []
    for j, ep in enumerate(snaps.episodes):
        window = lengths[max(0, ep - snaps.every):ep]
        rows.append((ep, gap[j][seen[j]].mean() if seen[j].any() else np.nan,
                     gap[j][~seen[j]].mean() if (~seen[j]).any() else np.nan, window.mean(), seen[j].mean()))
    return np.array(rows)


mc_gap = gap_table(mc_snaps, mc_records)
ok = np.isfinite(mc_gap[:, 1])
print(f"ẽ - e on visited states: mean {np.nanmean(mc_gap[:, 1]):.4f}, negative in {(mc_gap[ok, 1] < 0).mean():.0%} of snapshots; "
      f"on never-visited states: mean {np.nanmean(mc_gap[:, 2]):.4f}")
print(f"visited fraction of the grid at the last snapshot: {mc_gap[-1, 4]:.0%}")
mc_estimate = mc_snaps.array("estimate")
print(f"the meta-critic's estimate is not positive on {(mc_estimate[0] <= 0).mean():.0%} of the grid at the first snapshot, "
      f"{(mc_estimate[-1] <= 0).mean():.0%} at the last")
if ok.sum() >= 3 and np.ptp(mc_gap[ok, 3]) > 0:  # a correlation needs episode lengths that vary
    rho = spearmanr(mc_gap[ok, 3], mc_gap[ok, 1]).statistic
    print(f"Spearman correlation of the visited states' gap with the episodes' length: {rho:+.2f} over {ok.sum()} snapshots")

fig, ax = plt.subplots(figsize=(8, 3.6))
ax.axhline(0, color="0.6", lw=0.8)
ax.plot(mc_gap[:, 0], mc_gap[:, 1], "o-", ms=3, label="ẽ − e, visited states")
ax.plot(mc_gap[:, 0], mc_gap[:, 2], "s-", ms=3, label="ẽ − e, never-visited states")
ax.set_xlabel("episode")
ax.set_ylabel("ẽ − e (mean over states)")
twin = ax.twinx()
twin.plot(mc_gap[:, 0], mc_gap[:, 3], color="0.5", lw=1, label="training episode length")
twin.set_ylabel("steps per training episode", color="0.4")
ax.legend(fontsize=8, loc="upper left")
ax.set_title("Mountain Car: does the meta-critic underestimate e as episodes lengthen?")
plt.tight_layout()
plt.show()

# %% [markdown]
# Below zero means the meta-critic underestimates; the grey line is how long the agent's training episodes
# were. Mountain Car's episodes *shorten* as the agent learns to reach the flag (999 steps until it does),
# so here the paper's condition, lengthening trajectories, is the reverse of what training brings.
#
# **What the committed Mountain Car run shows.** The numbers are those the cells above print from the
# committed run (1,000 episodes, one seed; fast mode prints numbers from six short episodes, which mean
# nothing).
#
# - *Early surprise: yes, and it is surprise.* The gated reward the agent received averages 0.0273 per
#   training step over the first 100 episodes and 4.46e-05 over the other 900; 60 % of the first 100
#   episodes' reward came in the first 10. Weighted by the agent's visits, surprise paid 99.8 % of the gated
#   reward on the grid states it visited, in the snapshots up to episode 100. The first snapshot is taken
#   at episode 10, so this share covers the later 40 % of that early reward, not the first 60 %; for the
#   very first episodes chapter 8's step-by-step share on its own runs is the evidence. The grid panels say
#   why the reward stops: once the forward model is accurate everywhere the agent goes, $e$ is of order
#   $10^{-4}$. Where the meta-critic's estimate is positive, $\lvert e - \tilde e\rvert$ then stays below $\sigma = 0.01$ and eq. 5 gives 0;
#   where it is not (98 % of the grid at the last snapshot), the gate passes $\tanh(e)$. Either way what is
#   left is $\tanh(e) \approx e$. On the whole grid, which includes states the agent never goes to, the
#   reward lasts longer (the orange curve), until the models agree there too. In this run the intrinsic
#   reward is an early-training phenomenon; the agent first reaches the flag in a test episode at episode
#   134.
# - *Surprise ahead of first visits: not shown.* In the 20 windows in which the agent reached grid states
#   for the first time, those states carried more reward just before than the states it had already
#   visited in only 30 % of the windows, although their mean over the windows is higher (0.027 against
#   0.007): a few windows with a large reward on new states carry the mean. One seed and 20 windows give
#   no evidence for the paper's description, nor against it.
# - *Underestimation as trajectories lengthen: in direction, but confounded.* On visited states the
#   meta-critic underestimates in 96 % of the snapshots, by about $7 \cdot 10^{-4}$ on average, and the gap
#   is more negative when the episodes are longer (Spearman $-0.27$). In Mountain Car, though, the long
#   episodes are the *early* ones, when both models are also at their worst: this correlation cannot tell
#   "longer trajectories" from "earlier in training". Lunar Lander, whose episodes lengthen as an agent
#   learns, is the better test.
#
# ## 12.6 Lunar Lander through t-SNE
#
# The committed Lunar Lander data are a state set from a short baseline run (`minimm stateset lunarlander`)
# and a gated run with a snapshot every 5th episode (`book/results/lunarlander/animation/README.md` gives the
# commands and the budget, far below the paper's 4,000 episodes). In fast mode the chapter builds a tiny set
# and run itself.

# %%
LL_DIR = None if fast_mode() else committed("lunarlander")
if LL_DIR is not None:
    ll = load_animation_data(LL_DIR, "gated", 0)
    ll_records = load_run(LL_DIR / "lunarlander-gated-seed0.json").records
    print(f"showing the committed run in {LL_DIR}")
else:
    small = dict(compile=False, max_episode_steps=budget(full=300, fast=100))
    ll_set = build_stateset("lunarlander", clusters=budget(full=200, fast=40), episodes=budget(full=10, fast=2), **small)
    ll_set.save(work / "lunarlander")
    ll_cfg = preset("lunarlander", "gated", seed=0, episodes=budget(full=20, fast=4), snapshot_every=1, **small)
    with Trainer([ll_cfg], out=work / "lunarlander") as ll_trainer:
        ll_trainer.run()
    ll = load_animation_data(work / "lunarlander", "gated", 0)
    ll_records = ll_trainer.runs[0].records
    print(f"showing a short run trained here: {ll_cfg.episodes} episodes (not the committed data)")
ll_snaps = ll.snapshots
print(f"{len(ll_records['test_return'])} episodes, {len(ll_snaps)} snapshots, {len(ll.stateset)} states on a t-SNE map")

# %% [markdown]
# First the map itself, coloured by what the states are: height above the pad and whether a leg touches the
# ground. Groups on a t-SNE map are groups of similar states; the distance between two groups means little.

# %% tags=["hide-input"] mystnb={"image": {"alt": "The Lunar Lander state set on its t-SNE map, coloured by height and by the legs touching the ground."}}
fig, axes = plt.subplots(1, 2, figsize=(10, 4))
st = ll.stateset.states
sc = axes[0].scatter(ll.coords[:, 0], ll.coords[:, 1], c=st[:, 1], cmap="viridis", s=10)
fig.colorbar(sc, ax=axes[0], label="height y")
axes[1].scatter(ll.coords[:, 0], ll.coords[:, 1], c=st[:, 6] + st[:, 7], cmap="coolwarm", s=10, vmin=0, vmax=2)
axes[1].set_title("legs touching: blue none, red both")
axes[0].set_title("Lunar Lander state set on its t-SNE map")
for ax in axes:
    ax.set_xlabel(ll.axes[0])
    ax.set_ylabel(ll.axes[1])
plt.tight_layout()
plt.show()

# %% tags=["hide-input"] mystnb={"image": {"alt": "Three snapshot frames of the gated Lunar Lander run on the t-SNE map, each a row of panels: actions, critic, error, estimate and intrinsic reward."}}
fig = frame_strip(ll)
plt.show()

# %% tags=["nbval-ignore-output"]
show_run_video(ll, cache=LL_DIR)  # as above: chapter 16's video of the same committed run

# %% [markdown]
# The same two measurements on Lunar Lander's set (visits are counted at the nearest member in standardised
# coordinates). Unlike Mountain Car, Lunar Lander's episodes *lengthen* as the agent learns to hover
# instead of crashing, which is the paper's condition for the meta-critic's underestimation.

# %% tags=["hide-input"] mystnb={"image": {"alt": "Lunar Lander: the gated reward per training step against the episode, and the meta-critic's miss beside the episode length."}}
ll_step_r = per_step_intrinsic(ll_records)
ll_first = first_visit_table(ll_snaps)
ll_gap = gap_table(ll_snaps, ll_records)
tenth = max(1, len(ll_step_r) // 10)
print(f"intrinsic reward per training step: first {tenth} episodes {ll_step_r[:tenth].mean():.3g}, the rest {ll_step_r[tenth:].mean():.3g}")
print(f"test returns from {min(ll_records['test_return']):.0f} to {max(ll_records['test_return']):.0f}; training episodes of "
      f"{min(ll_records['train_length']):.0f} to {max(ll_records['train_length']):.0f} steps")
ll_lengths = np.asarray(ll_records["train_length"], dtype=float)
print(f"per tenth of the run ({tenth} episodes): reward per step "
      f"{np.round([ll_step_r[i:i + tenth].mean() for i in range(0, len(ll_step_r), tenth)], 2).tolist()}, "
      f"steps per training episode {np.round([ll_lengths[i:i + tenth].mean() for i in range(0, len(ll_lengths), tenth)]).astype(int).tolist()}")
ll_estimate = ll_snaps.array("estimate")
print(f"the meta-critic's estimate is not positive on {(ll_estimate[0] <= 0).mean():.0%} of the set at the first snapshot, "
      f"{(ll_estimate[-1] <= 0).mean():.0%} at the last")
if len(ll_first):
    print(f"{len(ll_first)} windows with first visits; reward just before higher on first-visited states in "
          f"{(ll_first[:, 2] > ll_first[:, 3]).mean():.0%} of them (means {ll_first[:, 2].mean():.3f} vs {ll_first[:, 3].mean():.3f})")
ok = np.isfinite(ll_gap[:, 1])
print(f"ẽ - e on visited states: mean {np.nanmean(ll_gap[:, 1]):.4f}, negative in {(ll_gap[ok, 1] < 0).mean():.0%} of snapshots; "
      f"never visited: mean {np.nanmean(ll_gap[:, 2]):.4f}")
if ok.sum() >= 3 and np.ptp(ll_gap[ok, 3]) > 0:
    print(f"Spearman correlation of the visited states' gap with the episodes' length: "
          f"{spearmanr(ll_gap[ok, 3], ll_gap[ok, 1]).statistic:+.2f} over {ok.sum()} snapshots")

fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 3.6))
ax1.plot(np.arange(1, len(ll_step_r) + 1), ll_step_r, lw=0.8)
ax1.set_xlabel("episode")
ax1.set_ylabel("gated reward per training step")
ax1.set_title("Lunar Lander: intrinsic reward received")
ax2.axhline(0, color="0.6", lw=0.8)
ax2.plot(ll_gap[:, 0], ll_gap[:, 1], "o-", ms=3, label="ẽ − e, visited")
ax2.plot(ll_gap[:, 0], ll_gap[:, 2], "s-", ms=3, label="ẽ − e, never visited")
ax2.set_xlabel("episode")
ax2.set_ylabel("ẽ − e")
twin = ax2.twinx()
twin.plot(ll_gap[:, 0], ll_gap[:, 3], color="0.5", lw=1)
twin.set_ylabel("steps per training episode", color="0.4")
ax2.legend(fontsize=8)
ax2.set_title("gap and episode length")
plt.tight_layout()
plt.show()

# %% [markdown]
# **What the committed Lunar Lander run shows** (300 episodes of the paper's 4,000, one seed; the numbers
# are those printed above).
#
# - *Early reward, then a fall as the agent starts to hover.* The gated reward averages 0.494 per step over
#   the first 30 episodes and 0.294 over the rest. For most of the run the agent crashes within about 70
#   steps (test returns from −1278 to 17); in the last two tenths its training episodes lengthen to 231 and
#   359 steps on average, and the reward per step falls to about 0.05. Where the meta-critic's estimate is
#   not positive (76 % of the set at the first snapshot, 4 % at the last), the gate passes $\tanh(e)$, not a
#   maximal surprise, so the reward is far from saturated.
# - *Surprise ahead of first visits: not seen here.* In 21 windows with first visits, the first-visited
#   states carried less reward just before than the states visited already (higher in 43 % of the windows,
#   means 0.314 against 0.377).
# - *Underestimation as trajectories lengthen: in direction, but confounded.* On visited states the
#   meta-critic underestimates in 90 % of the snapshots (mean $\tilde e - e$ of −0.10), and the gap is more
#   negative when the episodes are longer (Spearman $-0.36$ over 60 snapshots). The episodes lengthen only
#   in the last 60 episodes, so here too the long episodes are also the late ones; one seed of 300 episodes
#   is an observation, not a test.
#
# ## 12.7 Half Cheetah
#
# Half Cheetah's committed data (`book/results/halfcheetah/animation/`) are a 26-dimensional state set from a
# short baseline run and a gated run with a snapshot every 5 episodes (its episodes are printed below); the
# frames below are read from there when present (this section trains nothing).

# %% tags=["hide-input"] mystnb={"image": {"alt": "Three snapshot frames of the gated Half Cheetah run on the t-SNE map: the six action dimensions, critic, error, estimate and intrinsic reward."}}
HC_DIR = committed("halfcheetah")
if HC_DIR is None:
    print("no committed Half Cheetah snapshots")
else:
    hc = load_animation_data(HC_DIR, "gated", 0)
    hc_records = load_run(HC_DIR / "halfcheetah-gated-seed0.json").records
    hc_gap = gap_table(hc.snapshots, hc_records)
    print(f"{len(hc.snapshots)} snapshots of episodes {hc.snapshots.episodes[0]}..{hc.snapshots.episodes[-1]}, "
          f"{len(hc.stateset)} states; test return {hc_records['test_return'][0]:.0f} -> {hc_records['test_return'][-1]:.0f}")
    hc_step_r = per_step_intrinsic(hc_records)
    hc_e = hc.snapshots.array("error").mean(axis=1).astype(float)
    tenth = max(1, len(hc_step_r) // 10)
    blocks = [hc_step_r[i:i + tenth] for i in range(0, len(hc_step_r), tenth)]
    print(f"intrinsic reward per training step, mean of each tenth of the run ({tenth} episodes):",
          np.round([b.mean() for b in blocks], 3).tolist())
    print(f"  episode to episode it ranges {hc_step_r.min():.2f}-{hc_step_r.max():.2f}; the mean absolute change "
          f"between consecutive episodes is {np.abs(np.diff(hc_step_r)).mean():.3f}")
    under = hc_gap[:, 1] < 0
    print(f"ẽ - e on visited states: negative (the meta-critic underestimates) in {under.mean():.0%} of "
          f"{len(under)} snapshots; mean gap {np.nanmean(hc_gap[:, 1]):+.3f} where the mean e over the set is "
          f"{hc_e.mean():.3f} (first snapshot {hc_e[0]:.3f}, last {hc_e[-1]:.3f})")
    fig = frame_strip(hc, frames=[0, len(hc.snapshots) // 2, len(hc.snapshots) - 1])
    plt.show()

# %% [markdown]
# The printout gives the two things the paper reports for Half Cheetah: an intrinsic signal that oscillates
# (how much the reward per step changes from one episode to the next) and an underestimating meta-critic
# (how often $\tilde e - e$ is negative on the states visited so far, and by how much, beside the size of $e$).
# Half Cheetah's episodes always last 1,000 steps, so lengthening trajectories cannot be the cause here.
# The run is a small part of the paper's 6,000 episodes, and one seed: what it shows is an observation,
# not a test.
#
# ```{admonition} Summary
# :class: tip
# - The visual analysis tool evaluates the actor, the critic, the forward model's error, the meta-critic's
#   estimate and the intrinsic reward on one fixed state set $\mathcal S_V$, at the end of every $k$-th training
#   episode, exactly on the networks whose test return is that point of the learning curve.
# - $\mathcal S_V$ is a grid for Mountain Car, stepped exactly; for higher dimensions it is the recorded transition
#   nearest each k-means centre, so that every member has a real next state. t-SNE draws it in the plane.
# - The paper's two observations become measurements. On the committed Mountain Car run the intrinsic
#   reward is an early-training phenomenon, and on the grid states the agent visits it is almost all paid
#   by surprise; whether first-visited states carry more reward just before the
#   visit, one seed cannot say (more on average, less in most windows). The meta-critic underestimates on
#   visited states, but in Mountain Car that cannot be told apart from "early in training".
# - The committed Lunar Lander and Half Cheetah runs are far shorter than the paper's. On Lunar Lander the
#   gated reward falls once the agent starts to hover, and the meta-critic underestimates more where the
#   episodes are longer, as the paper observed, though long episodes are also late ones; on Half Cheetah the
#   printout measures how often the meta-critic underestimates and how much the signal oscillates. They are
#   observations, not tests.
# ```
#
# ## Exercises
#
# Each exercise gives you a function to complete: its body raises `NotImplementedError` until you write
# it. The solution cell after it is hidden in the book and removed from the student notebooks; the check
# cell below it calls your function by name and tests it against the library or a known answer.
#
# ### Exercise 1: where is the surprise? [3 points]
#
# Complete `top_surprise(snaps, states, j)`: at snapshot `j`, the member of the state set with the
# largest intrinsic reward, as its state and the meta-critic's miss $\tilde e - e$ there. The check applies
# it to the first and the last snapshot of the Mountain Car run. Is the meta-critic over- or
# underestimating the error where the reward is largest, and does that change over the run?

# %%
def top_surprise(snaps, states: np.ndarray, j: int) -> tuple[np.ndarray, float]:
    """(the state with the largest intrinsic reward at snapshot j, ẽ - e at that state)."""
    raise NotImplementedError("Exercise 1: find the state with the largest reward in snapshot j")


# %% tags=["solution", "hide-cell"]
def top_surprise(snaps, states: np.ndarray, j: int) -> tuple[np.ndarray, float]:
    """(the state with the largest intrinsic reward at snapshot j, ẽ - e at that state)."""
    k = int(np.argmax(snaps.array("intrinsic")[j]))
    return states[k], float(snaps.array("estimate")[j, k] - snaps.array("error")[j, k])


# %% tags=["check"]
for j in (0, len(mc_snaps) - 1):
    state, gap_top = top_surprise(mc_snaps, mc.stateset.states, j)
    members = np.flatnonzero((mc.stateset.states == state).all(axis=1))
    assert len(members) == 1, "top_surprise must return a member of the state set"
    r_j = mc_snaps.array("intrinsic")[j]
    assert r_j[members[0]] == r_j.max(), f"snapshot {j}: that member does not carry the largest reward"
    assert np.isclose(gap_top, mc_snaps.array("estimate")[j, members[0]] - mc_snaps.array("error")[j, members[0]]), \
        "the miss must be ẽ - e at that member"
    print(f"snapshot {j} (episode {mc_snaps.episodes[j]}): largest reward {r_j.max():.3f} at position {state[0]:.2f}, "
          f"velocity {state[1]:.3f}; ẽ - e = {gap_top:+.4f} ({'under' if gap_top < 0 else 'over'}estimate)")

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# The largest reward sits where the meta-critic misses by the most relative to the error, and the gate
# passes $\tanh$(eq. 5), which saturates near 1. Which way the miss goes depends on the snapshot: early
# on, the meta-critic's estimate is still settling from its initial weights; later, the states with the
# largest reward are where the forward model's error has jumped and the estimate has not followed. Read
# the sign from the printout of your run.
# :::

# %% [markdown]
# ### Exercise 2: why not the centres? [3 points]
#
# `cluster_transitions` keeps the recorded transition nearest each k-means centre instead of the centre
# itself. Complete `nearest_distance(points, states)`: for each point, the Euclidean distance to the nearest
# of the recorded states. The check compares it with scikit-learn's `NearestNeighbors`, then uses it to show
# on `demo_set` that the centres are not states the car ever occupied, while the kept members are. Say why
# the forward model's error could not be computed on a centre.

# %%
def nearest_distance(points: np.ndarray, states: np.ndarray) -> np.ndarray:
    """For each row of points [m, d], the distance to the nearest row of states [n, d]: shape [m]."""
    raise NotImplementedError("Exercise 2: the distance from each point to its nearest recorded state")


# %% tags=["solution", "hide-cell"]
def nearest_distance(points: np.ndarray, states: np.ndarray) -> np.ndarray:
    """For each row of points [m, d], the distance to the nearest row of states [n, d]: shape [m]."""
    return np.sqrt(((points[:, None, :] - states[None, :, :]) ** 2).sum(-1)).min(axis=1)


# %% tags=["check"]
from sklearn.neighbors import NearestNeighbors  # noqa: E402

raw_centres = centres * std + mean
by_sklearn = NearestNeighbors(n_neighbors=1).fit(recorded.states).kneighbors(raw_centres)[0][:, 0]
distance = nearest_distance(raw_centres, recorded.states)
assert distance.shape == (len(raw_centres),), "one distance per point"
np.testing.assert_allclose(distance, by_sklearn, rtol=1e-6, atol=1e-9,
                           err_msg="nearest_distance differs from sklearn's NearestNeighbors")
assert (nearest_distance(demo_set.states, recorded.states) == 0).all(), "every kept member is a recorded state"
print(f"distance from each centre to the nearest recorded state: min {distance.min():.2e}, "
      f"median {np.median(distance):.2e}")
assert (distance > 0).all()

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# A centre is an average of states. No episode passed through it, so there is no next state $s'$ that the
# environment returned from it, and eq. 2 needs one; Lunar Lander's and Half Cheetah's simulators cannot be
# placed at an arbitrary state without patching them. Averages can also be impossible states (a leg contact of
# 0.5). The nearest recorded transition is a real state with its real next state.
# :::

# %% [markdown]
# ### Exercise 3: coverage [2 points]
#
# Complete `coverage(visits)`: from the visit counts `[snapshots, n]`, the fraction of the state set that
# the agent has visited at least once up to each snapshot. The check compares it with a running set of
# visited members, snapshot by snapshot. Why must it never decrease, and what does its final value say
# about exploration?

# %%
def coverage(visits: np.ndarray) -> np.ndarray:
    """Fraction of members visited at least once up to each snapshot: shape [snapshots]."""
    raise NotImplementedError("Exercise 3: the fraction of the state set visited so far")


# %% tags=["solution", "hide-cell"]
def coverage(visits: np.ndarray) -> np.ndarray:
    """Fraction of members visited at least once up to each snapshot: shape [snapshots]."""
    return (np.cumsum(visits > 0, axis=0) > 0).mean(axis=1)


# %% tags=["check"]
visits = mc_snaps.array("visits")
covered = coverage(visits)
assert np.shape(covered) == (len(visits),), "one fraction per snapshot"
# the reference is a running set, the answer itself: hidden from the student's copy
### BEGIN HIDDEN TESTS
seen_so_far: set[int] = set()
for j, row in enumerate(visits):
    seen_so_far |= set(np.flatnonzero(row > 0).tolist())
    assert np.isclose(covered[j], len(seen_so_far) / visits.shape[1]), f"snapshot {j}: coverage differs"
### END HIDDEN TESTS
print("coverage at the snapshots:", np.round(covered[:: max(1, len(covered) // 8)], 2).tolist(), "... final",
      round(float(covered[-1]), 2))
assert np.all(np.diff(covered) >= 0) and 0 < covered[-1] <= 1

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# It is the fraction of grid states visited at least once so far: a running union, so it can only grow. Grid
# states that are never visited are either unreachable (high speed far from the valley floor) or not yet
# explored; the final value bounds how much of the reachable space the agent has seen.
# :::

# %% [markdown]
# ### Exercise 4 (project): surprise ahead of first visits, across seeds [10 points]
#
# §12.5 measured it on one seed: the share of windows in which grid states carried more reward just before
# their first visit than states already visited, and their mean over the windows, printed there. One seed
# cannot decide it either way. **(a)** Complete
# `sign_test(wins, trials)`, the one-sided p-value of seeing at least `wins` successes in `trials` fair
# coin flips (a sign test of "first-visited states carry more reward"); the check compares it with
# `scipy.stats.binomtest`. **(b)** The open part: train five or more gated Mountain Car seeds with
# snapshots, e.g. `minimm train mountaincar --agent gated --seeds 0-4 --episodes 200 --snapshot-every 5
# --out runs/firstvisit`, load each with `load_animation_data`, apply `first_visit_table` to each, and pool
# the windows. Does the sign test reject at 5 %? Do the windows of one seed count as independent trials,
# and if not, what would you test instead (one number per seed)? Repeat for the forward-model agent
# (`intrinsic` is then $\tanh(e)$): is the effect a property of surprise or of novelty?

# %%
def sign_test(wins: int, trials: int) -> float:
    """P(X >= wins) for X ~ Binomial(trials, 1/2): the one-sided sign test."""
    raise NotImplementedError("Exercise 4a: the one-sided p-value of a sign test")


# %% tags=["solution", "hide-cell"]
def sign_test(wins: int, trials: int) -> float:
    """P(X >= wins) for X ~ Binomial(trials, 1/2): the one-sided sign test."""
    return sum(math.comb(trials, k) for k in range(wins, trials + 1)) / 2**trials


# %% tags=["check"]
from scipy.stats import binomtest  # noqa: E402

for wins, trials in ((11, 18), (15, 18), (0, 5), (5, 5), (30, 40)):
    expected = binomtest(wins, trials, 0.5, alternative="greater").pvalue
    assert abs(sign_test(wins, trials) - expected) < 1e-12, \
        f"sign_test({wins}, {trials}) = {sign_test(wins, trials)}, scipy gives {expected}"
if len(mc_first):
    wins = int((mc_first[:, 2] > mc_first[:, 3]).sum())
    print(f"this run: {wins} of {len(mc_first)} windows favour first visits, one-sided p = {sign_test(wins, len(mc_first)):.2f}")

# %% [markdown]
# ## Quiz
#
# Questions to answer without running code (the answers are in the instructor's edition).
#
# 1. What does the visual analysis tool evaluate on the state set $\mathcal S_V$, and when?
# 2. For higher-dimensional states, why is a member of $\mathcal S_V$ the recorded transition nearest a
#    k-means centre rather than the centre itself?
# 3. Why are the Lunar Lander and Half Cheetah findings of this chapter observations rather than tests?

# %% [markdown] tags=["quiz-answers"]
# :::{admonition} Answers
# :class: dropdown
#
# 1. The actor, the critic, the forward model's error, the meta-critic's estimate and the intrinsic reward, at
#    the end of every $k$-th training episode, on the networks whose test return is that point of the learning
#    curve.
# 2. The forward model's error needs a real next state, and only a recorded transition has one.
# 3. Each rests on one committed run, far shorter than the paper's: there is no second seed to test them
#    against.
# :::
