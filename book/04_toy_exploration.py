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
# # 4. Exploration in a toy world
#
# Chapters 6–8 build the paper's intrinsic rewards and test them through DDPG on Mountain Car. There,
# whatever a reward does to exploration is mixed with DDPG's own instability and with the design of its
# exploration noise, and one run takes minutes. This chapter takes those confounds away. The learner is
# tabular Q-learning (chapter 3) on the four rooms, driven by an intrinsic reward alone, with no
# extrinsic reward at all; fifty seeds of every reward run in seconds, and what we measure is how much of
# the world each reward makes the agent visit, step by step. We compare six rewards: none (a random
# walk), the paper's prediction error (eq. 2–3), predictive surprise (eq. 5) and the gate (eq. 7), and
# two relatives from the literature, a count-based bonus {cite:p}`strehl2008,bellemare2016` and surprisal
# {cite:p}`achiam2017`. Then we put a **noisy TV** in the first room {cite:p}`burda2018`: a cell whose
# next observation is random, so a forward model can never predict it, and measure what it does to
# each reward. A last section gives every agent an optimistic start and runs it all again: in a table,
# what an untried action is worth turns out to matter as much as the reward.
#
# The forward model and the meta-critic here are tables, not networks; chapters 6 and 7 derive the
# formulas for the networks the paper uses, and this chapter only needs the formulas.
#
# **Learning objectives.** After this chapter you can
#
# - compute the prediction error (eq. 2), predictive surprise (eq. 5), the gate (eq. 7), a count bonus and
#   surprisal for one transition of a tabular agent;
# - measure state coverage over time for many seeds and give it with a bootstrap interval;
# - explain the noisy-TV problem and predict, from each reward's formula, whether a random observation
#   keeps paying it;
# - explain why a positive intrinsic reward makes a table that starts at zero repeat what it has tried,
#   and what optimistic initialisation changes;
# - read what the gate does in a world with no DDPG in the way, and say what such a toy can and cannot
#   tell about the paper's agents.

# %% tags=["hide-input"]
import time

import matplotlib.pyplot as plt
import numpy as np
import torch
from IPython.display import Markdown, display

from minimm import toy
from minimm.book import budget, fast_mode
from minimm.paper.formulas import gated_reward, prediction_error, surprise_reward
from minimm.analysis.statistics import bootstrap_ci
from minimm.figures import use_column_figures

use_column_figures()  # every figure at the column's width, its text at least 9 pt

torch.set_num_threads(1)  # the torch formulas below run on a handful of numbers
print("fast mode:", "on (MINIMM_FAST=1): shorter runs, still 50 seeds" if fast_mode() else "off: the full runs below")

# %% [markdown]
# ## 4.1 The world and the noisy TV
#
# The four rooms of chapter 3 (S the start, G a corner far away, here an ordinary cell: there is no
# extrinsic reward) and a copy with a TV, T, four steps from the start. What the agent observes after a
# step is $(\text{row}, \text{column}, \text{screen})$, in cell units, so a move changes one coordinate
# by 1. The screen is 0 everywhere but on the TV, where it shows one of `channels` values in $[0, 1]$,
# drawn afresh at every step. Stepping onto the TV, or staying on it (the fifth action), gives an
# observation no model can predict: the best any predictor can do is the screen's mean, and its squared
# error stays at the screen's variance.

# %% mystnb={"image": {"alt": "The two toy worlds: the four rooms, and the four rooms with a noisy TV cell marked T."}}
rooms, rooms_tv = toy.make_world("rooms"), toy.make_world("rooms_tv")
N_FREE = int(rooms.free.sum())
tv_row, tv_col = (int(x) for x in rooms_tv.coords(rooms_tv.tv))
assert tv_row + tv_col == 4, "the TV is four steps from the start (top left)"
print(f"{N_FREE} free cells; the TV at (row, col) = {tuple(int(x) for x in rooms_tv.coords(rooms_tv.tv))} "
      f"shows {rooms_tv.channels} screen values")
screen_values = np.arange(rooms_tv.channels) / (rooms_tv.channels - 1)
screen_variance = screen_values.var()


def draw_world(ax, w: toy.GridWorld, values: np.ndarray | None = None, title: str = "", label: str = "") -> None:
    """The grid, walls black, S and T marked; ``values`` per cell as colours with a colour bar."""
    shape = (w.height, w.width)
    if values is None:
        ax.imshow(np.where(w.free, 0.92, 0.0).reshape(shape), cmap="gray", vmin=0, vmax=1)
    else:
        image = ax.imshow(np.ma.masked_where(~w.free, values).reshape(shape), cmap="magma", vmin=0, vmax=1)
        ax.figure.colorbar(image, ax=ax, shrink=0.75, label=label)
        ax.imshow(np.ma.masked_where(w.free, np.zeros(w.n_states)).reshape(shape), cmap="gray", vmin=0, vmax=1)
    for cell, mark in ((w.start, "S"), (w.tv, "T")):
        if cell >= 0:
            row, col = w.coords(cell)
            ax.text(col, row, mark, ha="center", va="center", fontsize=11, weight="bold", color="C0")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=9)


fig, axes = plt.subplots(1, 2, figsize=(6, 3))
draw_world(axes[0], rooms, title="rooms")
draw_world(axes[1], rooms_tv, title="rooms with a noisy TV (T)")
plt.show()

# %% [markdown]
# ## 4.2 Six rewards for one learner
#
# Every agent is the Q-learner of chapter 3 with target $y = r^{\rm i} + \gamma \max_{a'} Q(s', a')$,
# $\gamma = 0.95$, step $\alpha = 0.5$, a random action with probability $\varepsilon = 0.05$, ties
# between equally valued actions broken at random, and $Q = 0$ at the start. Episodes last 100 steps and
# then the agent returns to S; the target bootstraps through that time limit (chapter 1), since the world
# does not end there. Only the intrinsic reward $r^{\rm i}$ differs:
#
# | reward | $r^{\rm i}_t$ | what it learns |
# | --- | --- | --- |
# | none | 0 | nothing: with $Q = 0$ and random ties, a random walk |
# | error | $\tanh(e_t)$, $e_t = \frac{1}{n}\lVert o_{t+1} - \hat o_{t+1}\rVert^2$ (eq. 2–3) | a table of predicted next observations per (cell, action), moved half-way to each outcome, starting at "nothing moves" |
# | surprise | $\tanh(r^{\rm imc}_t)$ (eq. 5, $\sigma = 0.01$) | also a table of predicted errors $\tilde e$ per (cell, action), moved half-way to each error (eq. 6), starting at $10^{-3}$ |
# | gate | $\max(\tanh e_t, \tanh r^{\rm imc}_t)$ (eq. 7) | both tables |
# | count | $1/\sqrt{N(o_{t+1})}$ | how often each observation was seen, this one included |
# | surprisal | $-\log \hat P(o_{t+1} \mid s_t, a_t) / \log\lvert O\rvert$ | counts of each outcome per (cell, action), smoothed: $\hat P = (N(s,a,o') + 0.1)/(N(s,a) + 0.1\,\lvert O\rvert)$ |
#
# $\tanh$ on the paper's signals follows the library's agents (chapter 6). Surprisal is divided by
# $\log \lvert O \rvert$, what an untried (cell, action) pays ($\lvert O \rvert$ is the number of distinct
# observations), so that an untried pair pays 1 under the count bonus and under surprisal alike. With
# $Q = 0$ at the start the rewards' scales do not matter at all: multiplying every reward by a constant
# $c > 0$ multiplies every $Q$ by $c$ and leaves every greedy choice as it was. The count and surprisal
# both count *observations*, so on the TV they see `channels` different outcomes.
#
# One transition by hand: the agent stands on the TV cell's left neighbour, steps right onto the TV, and
# the screen shows channel 5. Its tables are fresh.

# %%
SETTINGS = toy.ExplorationSettings(steps=budget(full=4000, fast=2000))
assert (SETTINGS.gamma, SETTINGS.learning_rate, SETTINGS.epsilon, SETTINGS.episode_length) == (0.95, 0.5, 0.05, 100)
assert (SETTINGS.fm_rate, SETTINGS.mc_rate, SETTINGS.mc_init, SETTINGS.sigma, SETTINGS.prior) == (0.5, 0.5, 1e-3, 0.01, 0.1)

w = rooms_tv
s, a, channel = w.tv - 1, toy.ACTION_NAMES.index("right"), 5
s_next = int(w.next_cell[s, a])
assert s_next == w.tv
row, col = w.coords(s)
predicted = np.array([row, col, 0.0])                       # "nothing moves": the table's first guess
observed = np.array([row, col + 1, channel / (w.channels - 1)])
np.testing.assert_array_equal(observed, toy.observe(w, np.array(s_next), np.array(channel)))

e = ((observed - predicted) ** 2).mean()                                      # eq. 2
e_hat = SETTINGS.mc_init                                                      # the meta-critic's first guess
r_mc = e / e_hat + e_hat / e - 2 if abs(e - e_hat) > SETTINGS.sigma else 0.0  # eq. 5
r_gate = max(np.tanh(e), np.tanh(r_mc))                                       # eq. 7
r_count = 1 / np.sqrt(1)                                                      # first sight of this observation
r_surprisal = -np.log((0 + 0.1) / (0 + 0.1 * w.n_observations)) / np.log(w.n_observations)  # untried: 1

# the same numbers from minimm.toy (NumPy) and from minimm.paper.formulas (torch, the library's agents)
# (the library computes eq. 5 as (d/e)(d/ẽ) with d = |e - ẽ|, equal to the hand form up to rounding)
assert abs(e - toy.prediction_error(predicted, observed)) < 1e-15
assert abs(e - prediction_error(torch.tensor(predicted), torch.tensor(observed)).item()) < 1e-15
assert abs(r_mc - toy.surprise_reward(e, e_hat)) < 1e-12 * r_mc
assert toy.surprise_reward(e, e_hat) == surprise_reward(torch.tensor(e), torch.tensor(e_hat, dtype=torch.float64)).item()
assert abs(r_gate - toy.gated_reward(e, r_mc)) < 1e-15
assert abs(r_gate - gated_reward(torch.tensor(e), torch.tensor(r_mc)).item()) < 1e-15
assert r_count == toy.count_bonus(1)
assert abs(r_surprisal * np.log(w.n_observations) - toy.surprisal(0, 0, w.n_observations, SETTINGS.prior)) < 1e-14
print(f"e = {e:.4f}, surprise = {r_mc:.1f}, gate = {r_gate:.4f}, count = {r_count:.2f}, surprisal = {r_surprisal:.2f}")

# %% [markdown]
# The first visit pays every reward. What separates them is what happens on later visits, and here the
# TV differs from every other cell: the forward model's error of a step onto the TV never falls below
# the screen's variance divided by $n = 3$ (and a table that keeps moving half-way to each outcome sits
# a third above that floor, chapter 6's exercise 2 gives the floor), while the surprisal model's
# probability of any one screen value never rises above about $1/\text{channels}$.

# %%
floor = screen_variance / 3
print(f"screen variance {screen_variance:.4f}: the forward model's error on the TV cannot fall below {floor:.4f}; "
      f"surprisal there stays near log({w.channels}) = {np.log(w.channels):.2f}")

# %% [markdown]
# ## 4.3 Fifty seeds of every reward
#
# `minimm.toy.explore` runs all seeds of one reward in one world at once, vectorised over the seeds. Each
# seed draws all its random numbers before the run, the same ones in both worlds and for every reward:
# the comparisons below are **paired**, seed by seed.

# %%
SEEDS = range(50)
assert len(SEEDS) == 50
WORLDS = {"rooms": rooms, "rooms_tv": rooms_tv}
started = time.perf_counter()
runs = {(world, reward): toy.explore(w, reward, SEEDS, SETTINGS) for world, w in WORLDS.items() for reward in toy.REWARDS}
elapsed = time.perf_counter() - started
print(f"{len(runs)} runs x {len(SEEDS)} seeds x {SETTINGS.steps} steps in {elapsed:.1f} s")

# %% [markdown]
# ## 4.4 Coverage over time
#
# The coverage of a run after $t$ steps is the share of the world's free cells it has visited. Below, the
# mean over the 50 seeds, with a 95 % percentile-bootstrap interval of that mean (`minimm.analysis.statistics.bootstrap_ci`,
# {doc}`13_compare_agents`) at 20 points in time.

# %% mystnb={"image": {"alt": "State coverage against the step for six intrinsic rewards on the rooms, the mean of 50 seeds with bootstrap bands."}}
COLOURS = dict(zip(toy.REWARDS, ["0.5", "C0", "C1", "C3", "C2", "C4"]))
checkpoints = np.unique(np.geomspace(10, SETTINGS.steps, 20).astype(int)) - 1
assert len(checkpoints) == 20

fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), sharey=True)
for ax, world in zip(axes, WORLDS):
    for reward in toy.REWARDS:
        cov = runs[world, reward].coverage
        band = np.array([bootstrap_ci(cov[:, t], resamples=2000) for t in checkpoints])
        ax.plot(np.arange(1, SETTINGS.steps + 1), cov.mean(axis=0), color=COLOURS[reward], label=reward)
        ax.fill_between(checkpoints + 1, band[:, 0], band[:, 1], color=COLOURS[reward], alpha=0.25, lw=0)
    ax.set_xscale("log")
    ax.set_xlabel("step")
    ax.set_title("rooms" if world == "rooms" else "rooms with a noisy TV")
axes[0].set_ylabel("coverage (share of free cells visited)")
axes[1].legend(fontsize=8, loc="upper left")
plt.tight_layout()
plt.show()

# %% [markdown]
# **What to look at.** The grey line is the random walk. Every intrinsic reward covers *less* of the rooms
# than walking at random (the cell below asserts it for the end of the run). The reason is the table, not
# the rewards: an action tried once has been paid something positive, so its value is above 0, while an
# untried action's value is still exactly 0. The greedy choice then prefers any tried action, however
# dull, to an untried one, and the agent goes round what it knows, leaving only through the random
# actions and the restarts. Section 4.7 changes what an untried action is worth. The table gives the
# end points and the share of steps spent on the TV.

# %%
def mean_ci(values: np.ndarray) -> str:
    """'mean [low, high]' of one value per seed, the interval a 95 % percentile bootstrap."""
    low, high = bootstrap_ci(values)
    return f"{values.mean():.2f} [{low:.2f}, {high:.2f}]"


def coverage_table(found: dict, settings: toy.ExplorationSettings) -> tuple[dict, str]:
    """Per reward: coverage at a quarter of the run and at its end, with and without the TV, and the TV share."""
    quarter = settings.steps // 4
    out = {}
    lines = [f"| reward | coverage at step {quarter}, rooms | at step {settings.steps}, rooms | "
             f"at step {settings.steps}, with TV | share of steps on the TV |", "| --- | --- | --- | --- | --- |"]
    for reward in toy.REWARDS:
        plain, tv = found["rooms", reward], found["rooms_tv", reward]
        out[reward] = {"quarter": plain.coverage[:, quarter - 1], "end": plain.coverage[:, -1],
                       "end_tv": tv.coverage[:, -1], "tv_share": tv.tv_share()}
        lines.append(f"| {reward} | {mean_ci(out[reward]['quarter'])} | {mean_ci(out[reward]['end'])} | "
                     f"{mean_ci(out[reward]['end_tv'])} | {mean_ci(out[reward]['tv_share'])} |")
    return out, "\n".join(lines)


summary, table = coverage_table(runs, SETTINGS)
display(Markdown(table))
assert all(summary[r]["end"].mean() < summary["none"]["end"].mean() for r in toy.REWARDS[1:]), \
    "with Q = 0 at the start every intrinsic reward covers less than the random walk"
np.testing.assert_array_equal(runs["rooms", "none"].cells, runs["rooms_tv", "none"].cells)  # the TV moves nobody

# %% [markdown]
# ## 4.5 What the noisy TV does to each reward
#
# Each seed meets the same random numbers in both worlds (the random walk takes the very same steps in
# both), so the TV's effect on a reward is measured seed by seed: the coverage with the TV minus the
# coverage without it, at the end of the run, averaged over the 50 seeds with a bootstrap interval.
# Beside it, what each reward pays per step on the TV and elsewhere in the second half of the run, when
# the rest of the world has become familiar.

# %%
half = slice(SETTINGS.steps // 2, None)
effect = {}
lines = ["| reward | coverage change from the TV | reward per step on the TV, 2nd half | elsewhere, 2nd half |",
         "| --- | --- | --- | --- |"]
for reward in toy.REWARDS[1:]:
    run = runs["rooms_tv", reward]
    diff = summary[reward]["end_tv"] - summary[reward]["end"]
    on_tv = run.cells[:, half] == rooms_tv.tv
    paid = run.intrinsic[:, half]
    effect[reward] = {"diff": diff, "ci": bootstrap_ci(diff), "on_tv": paid[on_tv].mean(), "elsewhere": paid[~on_tv].mean()}
    lines.append(f"| {reward} | {mean_ci(diff)} | {effect[reward]['on_tv']:.3f} | {effect[reward]['elsewhere']:.3f} |")
display(Markdown("\n".join(lines)))
assert all(effect[r]["on_tv"] > effect[r]["elsewhere"] for r in effect), "every reward pays more on the TV"

tv_steps = runs["rooms_tv", "error"].cells[:, half] == rooms_tv.tv
tv_error = runs["rooms_tv", "error"].error[:, half][tv_steps].mean()
print(f"the error agent's forward-model error on TV steps, 2nd half: {tv_error:.4f}, against the floor "
      f"{floor:.4f} and 4/3 of it, {4 / 3 * floor:.4f}, for a table moved half-way to each outcome")
assert abs(tv_error / (4 / 3 * floor) - 1) < 0.1


def verdict(reward: str) -> str:
    """The TV's effect on a reward's coverage in words, from the interval of the paired difference."""
    low, high = effect[reward]["ci"]
    if high < 0:
        return f"lowers the coverage of {reward} (by {-effect[reward]['diff'].mean():.2f}, interval [{-high:.2f}, {-low:.2f}])"
    if low > 0:
        return f"raises the coverage of {reward} (by {effect[reward]['diff'].mean():.2f})"
    return f"leaves the coverage of {reward} unchanged within the interval [{low:.2f}, {high:.2f}]"


for reward in toy.REWARDS[1:]:
    print("the TV", verdict(reward) + f"; {summary[reward]['tv_share'].mean():.0%} of its steps end on the TV")
assert effect["error"]["ci"][1] < 0, "the TV holds back the error agent"

# %% [markdown]
# **What to look at.** Every reward pays more on the TV than on the familiar rest of the world, as the
# formulas predict for the four that measure how unpredictable the outcome is. The prediction error stays
# at 4/3 of its floor there, the value for a table moved half-way to each outcome (the printout checks
# it), and the error agent, the one the noisy TV was devised against, loses coverage. The count bonus
# also pays more on the TV, because it counts
# the screen's values as observations, but only until each has been seen often; surprisal's payment
# does not fall, since each screen value keeps a probability near $1/\text{channels}$ (exercise 1).
# Whether a larger pull becomes a loss of coverage depends on how much the agent explores at all, and in
# this regime, with untried actions worth 0, little.

# %% [markdown]
# ## 4.6 The gate without DDPG
#
# The gate passes whichever signal is larger. In these runs, how often does surprise win it? Below, the
# share of steps on which $\tanh r^{\rm imc}_t > \tanh e_t$, in windows of 100 steps, with and without
# the TV, and how often the gated agent's path is the surprise agent's (same seed, same random numbers).

# %% mystnb={"image": {"alt": "The gated toy agent: the share of steps won by surprise against the step."}}
fig, ax = plt.subplots(figsize=(6.5, 3))
wins = {}
for world in WORLDS:
    gate_run = runs[world, "gate"]
    # [seeds, steps]: whether predictive surprise passed the gate of eq. 7 at each step
    wins[world] = toy.surprise_passes_gate(gate_run.error, gate_run.estimate, gate_run.settings.sigma)
    windows = wins[world].reshape(len(SEEDS), -1, 100).mean(axis=(0, 2))
    ax.plot(np.arange(len(windows)) * 100 + 50, windows, marker=".", label=world)
ax.set_xlabel("step")
ax.set_ylabel("share of steps won\nby surprise")
ax.set_ylim(0, 1)
ax.legend()
ax.set_title("gated agent: who passes the gate")
plt.show()
same_path, gate_gap = {}, {}
for world in WORLDS:
    same_path[world] = (runs[world, "gate"].cells == runs[world, "surprise"].cells).all(axis=1).mean()
    column = "end" if world == "rooms" else "end_tv"
    gate_gap[world] = summary["gate"][column] - summary["surprise"][column]
    print(f"{world}: surprise wins the gate on {wins[world].mean():.0%} of all steps; the gated agent walks the "
          f"surprise agent's path in {same_path[world]:.0%} of the seeds; coverage gate - surprise {mean_ci(gate_gap[world])}")
assert wins["rooms_tv"].mean() > wins["rooms"].mean(), "the TV makes surprise win the gate more often"
assert max(wins[w].mean() for w in WORLDS) < 0.5, "surprise wins a minority of the steps"
assert all(abs(gate_gap[w].mean()) < 0.02 for w in WORLDS), "the gated agent covers what the surprise agent covers"

# %% [markdown]
# **What to look at.** Surprise wins the gate on a minority of steps, more often with the TV, whose
# random errors keep missing the meta-critic's estimate. Yet the gated agent and the surprise agent
# explore alike: where surprise loses the gate, both signals are small and the greedy choice rarely
# changes. In this world, eq. 7 makes the agent a surprise agent, not an error agent; chapter 8 asks the
# same question of the DDPG agents, where the answer depends on the networks' errors and estimates.

# %% [markdown]
# ## 4.7 Optimism: what an untried action is worth
#
# Section 4.4 found every reward below the random walk, because an untried action was worth 0. The
# classical remedy in a table is **optimistic initialisation** (Sutton and Barto's section 2.6
# {cite:p}`sutton2018`): start every value at $1/(1 - \gamma)$, the return of a reward of 1 at every
# step, so that an untried action looks at least as good as anything the agent has been paid. The
# rewards then do not start the exploration; they steer it. The same 50 seeds, both worlds, all six
# rewards, with only that changed ("none" is now optimism alone):

# %%
OPTIMISTIC = toy.ExplorationSettings(steps=SETTINGS.steps, optimism=1 / (1 - SETTINGS.gamma))
started = time.perf_counter()
runs_opt = {(world, reward): toy.explore(w, reward, SEEDS, OPTIMISTIC) for world, w in WORLDS.items()
            for reward in toy.REWARDS}
print(f"{len(runs_opt)} more runs in {time.perf_counter() - started:.1f} s; every value starts at {OPTIMISTIC.optimism:.0f}")
summary_opt, table_opt = coverage_table(runs_opt, OPTIMISTIC)
display(Markdown(table_opt))
walk_end = summary["none"]["end"].mean()
assert all(summary_opt[r]["end"].mean() > walk_end for r in toy.REWARDS), "with optimism every agent beats the random walk"
ranked = sorted(toy.REWARDS, key=lambda r: -summary_opt[r]["quarter"].mean())
print("coverage at a quarter of the run, highest first:", ", ".join(ranked))
effect_opt = {r: bootstrap_ci(summary_opt[r]["end_tv"] - summary_opt[r]["end"]) for r in toy.REWARDS[1:]}
print("TV's effect on the end coverage, 95 % intervals:", "; ".join(f"{r} [{lo:.3f}, {hi:.3f}]" for r, (lo, hi) in effect_opt.items()))
largest_tv_effect = max(max(abs(lo), abs(hi)) for lo, hi in effect_opt.values())
if not fast_mode():  # the full run is long enough for optimism to reach everything; fast mode's is not
    assert SETTINGS.steps == 4000 and largest_tv_effect < 0.05, "with optimism the TV barely moves any end coverage"

# %% [markdown]
# **What to look at.** With optimism, every agent, optimism alone included, covers more than the random
# walk (asserted above). The columns at a quarter of the run show which rewards speed the exploration up
# and which slow it down against optimism alone. By the end of the full run (4,000 steps) the TV no
# longer holds anyone back, as the intervals printed above show (the cell asserts it in full mode): an
# untried action, worth $1/(1 - \gamma)$, outweighs anything the TV pays, for as long as untried actions
# are left. Fast mode's run of 2,000 steps ends before optimism has reached every cell, and there the
# intervals can still show a cost of the TV for some rewards. A longer run, in which optimism wears off,
# could let the TV pull again.

# %% [markdown]
# ## 4.8 What these runs show, and what they cannot
#
# The cell below states the measured findings; the text after it says how far they carry.

# %%
findings = [
    f"With every value starting at 0, every intrinsic reward covers less of the rooms by step {SETTINGS.steps} "
    f"than the random walk ({mean_ci(summary['none']['end'])}); the best of them is "
    f"{max(toy.REWARDS[1:], key=lambda k: summary[k]['end'].mean())}.",
    *[f"With values starting at 0, the TV {verdict(r)}." for r in toy.REWARDS[1:]],
    f"Surprise wins the gate on {wins['rooms'].mean():.0%} of the steps without the TV and {wins['rooms_tv'].mean():.0%} with it; "
    f"the gated agent walks the surprise agent's path in {same_path['rooms']:.0%} of the seeds without the TV, and its end "
    f"coverage minus the surprise agent's is {mean_ci(gate_gap['rooms'])} without and {mean_ci(gate_gap['rooms_tv'])} with the TV.",
    f"With optimistic values, every agent covers more than the random walk; at step {OPTIMISTIC.steps // 4} the "
    f"order is {', '.join(ranked)} (optimism alone is 'none'); the TV changes no agent's end coverage by more than "
    f"{largest_tv_effect:.3f} (the widest bound of the 95 % intervals).",
]
display(Markdown("\n".join(f"- {line}" for line in findings)))

# %% [markdown]
# How far this carries. The toy takes DDPG, the OU noise and the networks' generalisation out, so a
# difference here is a difference between the rewards' formulas acting on a table. It cannot say how a
# network's forward model generalises between states (a table never does: every (cell, action) is learnt
# on its own, which is exactly why an untried action's value matters so much here), and it says nothing
# about rewards added to an extrinsic one, as the paper's agents have. Its settings ($\alpha$, the tables'
# step sizes, $\tilde e_0$, $\sigma$, the optimism, the number of TV channels) are choices of this
# chapter, not the paper's; exercise 4 varies one of them.

# %% [markdown]
# ```{admonition} Summary
# :class: tip
# - On a gridworld with tabular Q-learning, 50 seeds of six intrinsic rewards run in seconds, and state
#   coverage over time, with a bootstrap interval over the seeds, measures each reward's exploration
#   without DDPG's confounds.
# - In a table whose values start at 0, a positive intrinsic reward makes tried actions look better than
#   untried ones, and every reward explores less than a random walk; with optimistic initial values every
#   agent explores more than the random walk, and the rewards steer rather than start the exploration.
# - A noisy TV, a cell whose next observation is random, pays every reward more than the familiar rest of
#   the world; the prediction error stays at the screen's variance there, and the error agent loses
#   coverage to it. The tables of 4.5 and 4.7 give each reward's measured change.
# - The gate of eq. 7 passes surprise on a minority of the steps, yet in this world the gated agent
#   explores like the surprise agent, not like the error agent.
# - With optimistic initial values the TV no longer holds any agent back by the end of the full run:
#   untried actions outweigh it.
# ```
#
# ## Exercises
#
# Each exercise gives you a function to complete: its body raises `NotImplementedError` until you write
# it. The solution cell after it is hidden in the book and removed from the student notebooks; the check
# cell below it calls your function by name and tests it against `minimm` or a known answer.

# %% [markdown]
# ### Exercise 1: surprisal by counting [2 points]
#
# Complete `surprisal_from_counts(outcomes, n_outcomes, prior)`: given the sequence of outcomes (integers
# in `0 .. n_outcomes - 1`) that one (cell, action) produced, in order, return the surprisal paid for each
# of them, $-\log \hat P$ from the counts *before* it, with additive smoothing `prior`. Then say what it
# tends to for a deterministic outcome and for an outcome drawn uniformly from $k$ values.

# %%
def surprisal_from_counts(outcomes: np.ndarray, n_outcomes: int, prior: float) -> np.ndarray:
    """Surprisal of each outcome under the smoothed counts of the outcomes before it; shape [len(outcomes)]."""
    raise NotImplementedError("Exercise 1: -log of the smoothed frequency, before counting the outcome")


# %% tags=["solution", "hide-cell"]
def surprisal_from_counts(outcomes: np.ndarray, n_outcomes: int, prior: float) -> np.ndarray:
    """Surprisal of each outcome under the smoothed counts of the outcomes before it; shape [len(outcomes)]."""
    counts, out = np.zeros(n_outcomes), np.empty(len(outcomes))
    for i, o in enumerate(outcomes):
        out[i] = -np.log((counts[o] + prior) / (i + prior * n_outcomes))
        counts[o] += 1
    return out


# %% tags=["check"]
ex_rng = np.random.default_rng(4)
random_outcomes = ex_rng.integers(0, 8, size=400)
paid = surprisal_from_counts(random_outcomes, 129, 0.1)
assert np.shape(paid) == (400,), f"one surprisal per outcome, got shape {np.shape(paid)}"
seen_before = np.array([(random_outcomes[:i] == o).sum() for i, o in enumerate(random_outcomes)])
np.testing.assert_allclose(paid, toy.surprisal(seen_before, np.arange(400), 129, 0.1),
                           err_msg="each outcome's surprisal comes from the counts before it")
same = surprisal_from_counts(np.zeros(200, dtype=int), 129, 0.1)
np.testing.assert_allclose(same, toy.surprisal(np.arange(200), np.arange(200), 129, 0.1),
                           err_msg="an outcome that always repeats: its surprisal comes from the counts before it")
### BEGIN HIDDEN TESTS
assert (np.diff(same) < 0).all() and same[-1] < 0.1, "a deterministic outcome's surprisal falls towards 0"
assert abs(paid[-100:].mean() - np.log(8)) < 0.2, "eight equally likely outcomes keep paying about log 8"
### END HIDDEN TESTS
print("surprisal_from_counts passes")

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# A deterministic outcome's smoothed probability $(n + 0.1)/(n + 0.1\,\lvert O \rvert)$ tends to 1, so its
# surprisal tends to 0. An outcome drawn uniformly from $k$ values has probability about $1/k$ once
# counted often, so the surprisal tends to $\log k$, the entropy of the outcome, and never to 0:
# surprisal rewards randomness it cannot reduce, which is the noisy-TV problem in one line.
# :::

# %% [markdown]
# ### Exercise 2: coverage from a trajectory [1 points]
#
# Complete `coverage_from_cells(cells, world)`: for a trajectory of cells `[steps]` (the cell each step
# ended in), the share of the world's free cells visited after each step, the start counting as visited
# before the first step. The check compares it with the coverage `minimm.toy.explore` recorded.

# %%
def coverage_from_cells(cells: np.ndarray, world: toy.GridWorld) -> np.ndarray:
    """Share of free cells visited (the start included) after each step; shape [steps]."""
    raise NotImplementedError("Exercise 2: count first visits")


# %% tags=["solution", "hide-cell"]
def coverage_from_cells(cells: np.ndarray, world: toy.GridWorld) -> np.ndarray:
    """Share of free cells visited (the start included) after each step; shape [steps]."""
    seen = {world.start}
    out = np.empty(len(cells))
    for t, c in enumerate(cells):
        seen.add(int(c))
        out[t] = len(seen) / world.free.sum()
    return out


# %% tags=["check"]
for reward in ("none", "gate"):
    run = runs["rooms_tv", reward]
    for seed in (0, 17):
        mine = coverage_from_cells(run.cells[seed], rooms_tv)
        np.testing.assert_allclose(mine, run.coverage[seed], err_msg=f"{reward}, seed {seed}: coverage differs")
print("coverage_from_cells passes")

# %% [markdown]
# ### Exercise 3: who passes the gate [3 points]
#
# Complete `surprise_share(error, estimate, sigma)`: the share of steps on which the surprise signal
# passes the gate of eq. 7 (strictly larger after $\tanh$), from arrays of errors and estimates. The check
# compares it with the share that 4.6 counts on the gated agent's run with the TV, and with five steps
# worked by hand. Where in the run are those steps (4.6), and why does surprise, not the error, win so
# often on the TV?

# %%
def surprise_share(error: np.ndarray, estimate: np.ndarray, sigma: float) -> float:
    """Share of entries where tanh(eq. 5) > tanh(e)."""
    raise NotImplementedError("Exercise 3: compare the two signals of eq. 7")


# %% tags=["solution", "hide-cell"]
def surprise_share(error: np.ndarray, estimate: np.ndarray, sigma: float) -> float:
    """Share of entries where tanh(eq. 5) > tanh(e)."""
    return float((np.tanh(toy.surprise_reward(error, estimate, sigma)) > np.tanh(error)).mean())


# %% tags=["check"]
gate_run = runs["rooms_tv", "gate"]
share = surprise_share(gate_run.error, gate_run.estimate, 0.01)
assert abs(share - wins["rooms_tv"].mean()) < 1e-12, \
    f"surprise_share gives {share}; 4.6 counts {wins['rooms_tv'].mean():.4f} of the gated run's steps won by surprise"
assert surprise_share(np.array([0.5]), np.array([0.5]), 0.01) == 0.0, "a correct estimate pays no surprise"
by_hand = surprise_share(np.array([0.5, 0.5, 0.5, 0.05, 0.005]), np.array([0.5, 0.45, 0.1, 0.5, 0.001]), 0.01)
assert abs(by_hand - 0.4) < 1e-12, f"two of these five steps pass the gate (eq. 5, then eq. 7, by hand), not {by_hand}"
### BEGIN HIDDEN TESTS
err_t, est_t = torch.tensor(gate_run.error), torch.tensor(gate_run.estimate)
expected = (torch.tanh(surprise_reward(err_t, est_t, 0.01)) > torch.tanh(err_t)).double().mean().item()
assert abs(share - expected) < 1e-12, f"surprise_share gives {share:.4f}, the library's formulas {expected:.4f}"
### END HIDDEN TESTS
print("surprise_share passes")

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# Surprise pays where the estimate misses the error by more than $\sigma$. Away from the TV that happens
# during the first visits of each (cell, action), while the error falls faster than its estimate (the
# table's error drops by a factor 4 per visit, its estimate only by 2), so $\tilde e / e$ grows until the
# gap falls below $\sigma$. On the TV the error is random from step to step, an estimate of its mean
# misses most single errors by more than $\sigma$, and an error near 0 against an estimate near the
# mean makes eq. 5 large: the TV keeps surprise winning the gate.
# :::

# %% [markdown]
# ### Exercise 4 (project): a bigger screen [10 points]
#
# The count bonus sees the TV as `channels` observations. Complete `tv_effect(reward, channels, seeds)`:
# the mean over seeds of the paired coverage change (with the TV minus without) at the end of a run with
# this chapter's settings, for a TV with `channels` screen values. Run it for the count bonus and
# surprisal with 8, 64 and 512 channels on 50 seeds (the check prints each change with its 95 % bootstrap
# interval), say what the runs show, and set it against what the two formulas suggest. Where the runs
# and the formulas disagree, say why. What would a continuous screen do to each?

# %%
def tv_effect(reward: str, channels: int, seeds: range) -> float:
    """Mean over seeds of coverage(rooms_tv with `channels`) - coverage(rooms) at the last step."""
    raise NotImplementedError("Exercise 4: two explore runs and a paired difference")


# %% tags=["solution", "hide-cell"]
def tv_effect(reward: str, channels: int, seeds: range) -> float:
    """Mean over seeds of coverage(rooms_tv with `channels`) - coverage(rooms) at the last step."""
    with_tv = toy.explore(toy.make_world("rooms_tv", channels), reward, seeds, SETTINGS).coverage[:, -1]
    without = toy.explore("rooms", reward, seeds, SETTINGS).coverage[:, -1]
    return float((with_tv - without).mean())


# %% tags=["check"]
assert abs(tv_effect("count", 8, range(50)) - effect["count"]["diff"].mean()) < 1e-12, \
    "with 8 channels and 50 seeds this is the count bonus's change in the table of 4.5"
plain_end = {r: toy.explore("rooms", r, 50, SETTINGS).coverage[:, -1] for r in ("count", "surprisal")}
for reward in ("count", "surprisal"):
    changes = []
    for k in (8, 64, 512):
        paired = toy.explore(toy.make_world("rooms_tv", k), reward, 50, SETTINGS).coverage[:, -1] - plain_end[reward]
        assert abs(tv_effect(reward, k, range(50)) - paired.mean()) < 1e-12, f"{reward}, {k} channels: the paired mean"
        low, high = bootstrap_ci(paired)
        changes.append(f"{k}: {paired.mean():+.3f} [{low:+.3f}, {high:+.3f}]")
    print(f"{reward}, coverage change with the TV, 50 seeds: " + "; ".join(changes))

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# **What the formulas suggest.** A count bonus pays $1/\sqrt{N}$ per observation, so a screen with $k$
# values keeps paying until each value has been seen often: the TV's pull grows with $k$ but is finite for
# any finite $k$. Surprisal tends to $\log k$ on the TV whatever the counts, so more channels should make
# the TV pay more, for ever.
#
# **What the runs show.** Not that. Every change is a few hundredths of the coverage at most, and most
# intervals include 0; the count bonus's loss grows a little with $k$, and surprisal's does not grow
# steadily (its largest loss is not at 512 channels). Three reasons the formulas' prediction does not
# carry over to these runs: (1) the table starts at 0, so any positive reward makes the agent repeat what
# it has tried (section 4.4), and the TV, one cell of the rooms, is reached in few runs often enough to
# matter; (2) the TV is visited a few dozen to a few hundred times in a run, so with 64 or 512 channels
# almost every screen value is new on every visit: the count bonus pays about 1 there in both cases, and
# the difference between $k$ values cannot show; (3) surprisal's smoothing adds a prior of 0.1 to each of
# the $|O|$ outcomes of every (cell, action), a mass of $0.1\,|O|$ that grows with $k$, so with many
# channels *every* pair's observed outcome looks unlikely for its first visits, not only the TV's, and the
# reward is divided by $\log |O|$, which grows with $k$ too. The formulas describe the limit of many
# visits; these runs are far from it. A continuous screen never repeats an observation: the count bonus then pays 1 on every TV step for ever,
# and the counting model assigns each screen value probability near 0, so both are captured, which is
# why counts in large or continuous spaces need a notion of similar observations (pseudo-counts,
# {cite:p}`bellemare2016`) or features that ignore what the agent cannot control (ICM, chapter 6).
# :::

# %% [markdown]
# ## Quiz
#
# Questions to answer without running code (the answers are in the instructor's edition).
#
# 1. In a Q-table that starts at zero, why does a positive intrinsic reward explore less than a random walk?
# 2. What is a noisy TV, and why does it hold back the prediction-error agent?
# 3. What do optimistic initial values change?

# %% [markdown] tags=["quiz-answers"]
# :::{admonition} Answers
# :class: dropdown
#
# 1. A rewarded action gets a positive value. Untried actions stay at 0 and look worse, so the greedy agent
#    keeps repeating what it has tried.
# 2. A cell whose next observation is random. No model can predict it, so the error there stays at the
#    screen's variance and keeps paying; the error agent loses coverage to it.
# 3. Untried actions are worth more than tried ones, so every agent explores more than the random walk. The
#    intrinsic rewards then steer the exploration instead of starting it, and by the end of the full run the
#    TV no longer holds any agent back.
# :::
