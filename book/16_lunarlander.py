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
# # 16. Replicating Lunar Lander
#
# The second environment of the paper is a harder exploration problem. The lander pays for every frame an
# engine fires, so, as in Mountain Car, an agent that finds no reward soon can learn to do little; unlike
# Mountain Car, the state has eight dimensions, the action two, and the reward is shaped (closer to the pad,
# slower, upright and on its legs is better), so there is something to learn from every episode. The paper
# trained five runs of each of its four agents and reports that the gated agent was the most effective.
# This chapter loads the replication grid from `book/results/lunarlander/` and puts the paper's Fig. 3b,
# Table II and claim beside ours.
#
# **Learning objectives.** After this chapter you can
#
# - list the ways this replication departs from the paper on Lunar Lander, and why;
# - tell from the files whether a grid is complete, and compare runs whose equal episodes are unequal
#   training (on their common prefix, and at equal training steps), saying what each comparison answers;
# - read a Lunar Lander test return: what a crash, a landing and a hover until the time limit look like;
# - say what five runs per agent can show about "the gated agent was the best", with a test behind it.

# %% tags=["hide-input"]
import itertools
import json
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import torch
from IPython.display import Markdown, display

import minimm
from minimm.analysis.aggregate import markdown_aggregates
from minimm.analysis.claims import claims, format_claims, verdict_in_words
from minimm.analysis.endpoints import compare_final_share, ends_at_least, first_success, first_success_curve
from minimm.analysis.plots import plot_ablation, plot_curves, plot_each_run, plot_scores
from minimm.analysis.scores import (
    common_episodes,
    common_steps,
    curves,
    equal_budget,
    instability,
    intrinsic_per_step,
    markdown_curve_points,
    markdown_table,
    run_score,
    smooth,
)
from minimm.analysis.statistics import detectable_difference, welch_interval, welch_t_test
from minimm.analysis.verdicts import comparison_verdict
from minimm.analysis.ablations import ablation_sentence, changed_settings, compare_ablation
from minimm.book import book_results, budget, endpoint_findings, fast_mode, key_findings, show_committed_run, show_run_video
from minimm.cli import main as minimm_cli
from minimm.config import unused_fields
from minimm.kinds import AGENT_KINDS
from minimm.presets import CODE_RATES, format_preset_differences, preset
from minimm.envs import ENV_IDS, make_population_env
from minimm.grid.local import replicate
from minimm.grid.plan import make_grid
from minimm.paper import facts as paper
from minimm.kinds import AGENT_LABELS
from minimm.paper.facts import PAPER_RUNS, PAPER_TABLE_II, PAPER_TEXT_RATES
from minimm.run.records import load_experiment, load_run
from minimm.figures import use_column_figures

use_column_figures()  # every figure at the column's width, its text at least 9 pt

torch.set_num_threads(1)  # tiny networks: a second thread only adds synchronisation
np.random.seed(0)
print("fast mode:", "on (MINIMM_FAST=1): a tiny live replication" if fast_mode() else "off: the live replication's full budget")

ENV = "lunarlander"
PAPER_EPISODES = paper.PAPER_EPISODES[ENV]  # the authors' run script (the paper's text gives no number)




RESULTS = book_results(ENV)
CLAMP = book_results("ablations") / "negative-estimate-clamp" / ENV  # the superseded eq. 5 (section 16.9)
runs = [r for r in load_experiment(RESULTS) if r.episodes] if RESULTS.is_dir() else []
clamp_runs = load_experiment(CLAMP) if CLAMP.is_dir() else []
HAVE = bool(runs)
print("results:", RESULTS, "" if HAVE else "(none yet)")


def settings_count(preset_runs, ablation_runs) -> str:
    """How many settings an ablation changed, read from the runs' configurations: "3 settings"."""
    n = len(changed_settings(preset_runs, ablation_runs))
    return "1 setting" if n == 1 else f"{n} settings"


def findings_notes() -> list[str]:
    notes = []
    for kind in ("meta_critic", "gated"):
        new = [r for r in runs if r.config.agent == kind]
        old = [r for r in clamp_runs if r.config.agent == kind]
        if new and old:
            n = min(500, min(r.episodes for r in new))
            signed = " (a signed mean, in which its +1s and −1s cancel)" if kind == "meta_critic" else ""
            notes.append(f"**{AGENT_LABELS[kind]}, eq. 5 on negative estimates**: over episodes 1–{n} its intrinsic "
                         f"reward averages {np.mean([intrinsic_per_step(r, n) for r in new]):.3f} per step{signed} "
                         f"with the authors' formula and rates, against {np.mean([intrinsic_per_step(r, n) for r in old]):.3f} "
                         f"in the clamp ablation, which changed {settings_count(new, old)} at once: the policy for a "
                         "negative estimate and the learning rates (section 16.9).")
    notes += endpoint_findings(runs)
    missing = [AGENT_LABELS[k] for k in ("meta_critic", "gated") if not any(r.config.agent == k for r in runs)]
    if missing:
        notes.append(f"The {' and '.join(missing)} runs with the authors' formula are still to be trained: until "
                     "they are, the paper's claim about the gated agent cannot be tested here.")
    return notes


if HAVE:
    display(Markdown(key_findings(runs, PAPER_EPISODES, notes=findings_notes())))

# %% [markdown]
# ## 16.1 The setup, and every deviation from the paper
#
# The paper gives the learning rates, $\gamma$, the noise type and the number of runs; the rest comes from
# the authors' 2020 code (the appendix [Settings and deviations](appendix_settings.md) gives every setting with
# its source). For Lunar Lander:
#
# | | paper | the authors' 2020 code | this replication |
# |---|---|---|---|
# | environment | OpenAI Gym's Lunar Lander (continuous), version not given | gym's `LunarLanderContinuous-v2` | gymnasium 1.4's `LunarLanderContinuous-v3`: v2 is gone from gymnasium 1.x. v3 resets the wind at every reset (wind is off by default, as here), destroys the Box2D world fully (v2 could be non-deterministic) and widens the observation bounds; the dynamics and the reward are v2's. 1,000 steps per episode |
# | episodes | not given in the text | 4,000 in the authors' run script | 4,000 |
# | forward model and meta-critic learning rates | $10^{-4}$ and $2\cdot10^{-4}$ | $10^{-4}$ for the forward-model agent; $2\cdot10^{-4}$ and $2\cdot10^{-3}$ for the meta-critic and gated agents | the code's (`CODE_RATES`), per agent: a replication reproduces what was run; `--lr-fm 1e-4 --lr-mc 2e-4` gives the text's |
# | threshold of eq. 5 | printed as $\lvert e - \tilde e\rvert < \sigma$, the text says "has to be exceeded" | $>$ | $>$ (`threshold="exceeds"`), σ = 0.01 |
# | forward-model and meta-critic agents' rewards | raw $e$ and raw eq. 5 | $\tanh$ of each | $\tanh$ (`squash_single=True`) |
# | eq. 5 when $\tilde e \le 0$ | not discussed | the bracket with $\tilde e$'s sign: the pure surprise agent (variant 'C') is paid $\tanh(\cdot) \approx -1$, the gated one (variant 'A') $\tanh(e)$ | the same (`negative_estimate="signed"`); the earlier clamp, a maximal surprise, is kept as an ablation (section 16.9) |
# | $e = 0$ or $\tilde e = 0$ exactly | not discussed | a division by zero: inf or NaN | $e$ and $\lvert\tilde e\rvert$ clamped below at $e_{\min} = 10^{-6}$ (`surprise_floor`), never NaN; $\tilde e = +0.0$ counts as positive (the code's $+\infty$, $\tanh$ of it $+1$: the limit from above) and $-0.0$ as negative |
# | intrinsic reward, module training | added to the external reward; online | at replay time on each minibatch; online, one transition per step, the meta-critic before the forward model | the same |
# | network sizes, buffer, batch, τ | not given | actor and critic 160-120, forward model and meta-critic 200-120, buffer 10,000, batch 64, τ = 0.001 | the same |
# | exploration | Gaussian noise, scale not given | $\mathcal N(0, 0.2^2)$, no decay | the same |
# | time limit, test episodes | not discussed | a time limit is terminal; a noise-free test episode after each training episode | the same |
# | how Table II was computed | "average cumulative reward per episode" | not in the code | each run's mean test return over its episodes, then mean ± std across runs |
# | seeds | not given | none set | seeds 0–4 for each agent, reproducible |
#
# The cell below reads the configuration of the runs on disk and lists every field in which they differ
# from the library's Lunar Lander preset (fields that do not change what a run's agent computes, such as the
# episode target, `compile`, or a meta-critic rate in a forward-model agent's file, are left out).

# %%
if HAVE:
    print(format_preset_differences([r.config for r in runs]))
    c = runs[0].config
    print(f"environment {ENV_IDS[ENV]}, {c.max_episode_steps or make_population_env(ENV, [0]).max_episode_steps} steps "
          f"per episode; threshold={c.threshold!r}, sigma={c.sigma}, squash_single={c.squash_single}")
    print(f"actor {c.actor_hidden}, critic {c.critic_hidden}, forward model {c.fm_hidden}, meta-critic {c.mc_hidden}; "
          f"noise {c.noise} σₓ = {c.noise_sigma}")
    for kind in sorted({r.config.agent for r in runs}, key=AGENT_KINDS.index):
        k = next(r.config for r in runs if r.config.agent == kind)
        # negative_estimate is printed only for the kinds with a meta-critic, the only ones that read it
        policy = f"negative_estimate={k.negative_estimate!r} " if "negative_estimate" not in unused_fields(kind) else ""
        print(f"  {kind:14s} lr actor/critic/fm/mc = {k.lr_actor}/{k.lr_critic}/{k.lr_fm}/{k.lr_mc}, "
              f"{policy}(code's lr_fm/lr_mc {CODE_RATES[ENV][kind]}, the paper's text {PAPER_TEXT_RATES[ENV]})")
else:
    c = preset(ENV, "gated")
    print(f"no runs on disk; the preset they will use: lr fm/mc = {c.lr_fm}/{c.lr_mc}, noise {c.noise} σₓ = {c.noise_sigma}")

# %% [markdown]
# ## 16.2 The command, live and tiny
#
# `minimm replicate lunarlander` trains the paper's 4 agents × 5 seeds × 4,000 episodes, resumably (chapter
# 8 shows the mechanics). The cell below runs the same machinery at toy scale in a temporary folder: two
# seeds of each agent, two episodes, cut at 100 steps in fast mode and at the environment's 1,000 in full
# mode. Then `minimm table` on that folder.

# %%
LIVE_EPISODES = 2
LIVE_STEPS = budget(full=None, fast=100)  # None: the environment's own 1,000 steps
with tempfile.TemporaryDirectory() as tmp:
    grid = make_grid(ENV, runs=2, episodes=LIVE_EPISODES, agents=list(AGENT_KINDS), out=tmp, compile=False,
                     max_episode_steps=LIVE_STEPS)
    print(f"{len(grid.configs)} runs, {grid.total_episodes} episodes in all")
    replicate(grid, workers=1, progress=False)
    live = load_experiment(tmp)
    assert len(live) == len(grid.configs) and all(r.episodes == LIVE_EPISODES for r in live)
    assert minimm_cli(["table", tmp]) == 0  # `minimm table DIR`: Table II and the claims

# %% [markdown]
# ## 16.3 What is on disk
#
# The runs of each agent and their episodes; the cell asserts that the grid is complete. Every table, curve
# and test below compares the runs on their **common prefix**: the first $N$ episodes, $N$ being the fewest
# any run has, here every run's 4,000 (the printout). On a grid still training the prefix matters: a mean
# over all of a longer run's episodes would favour it whenever returns improve with training.
#
# Equal episodes are not equal experience. The runs of one population step together, every unfinished agent
# once per step, and a lander that crashes at once ends episodes many times faster than one that hovers to
# the 1,000-step limit, so the runs drift apart in episodes while they train and reach their 4,000 after very
# different numbers of training steps (the printout gives the range per run). Holding the fast runs back
# would not help the slow ones: the batched update costs the same whether an agent steps or is masked, so a
# waiting run only gives up work it would have had for free. Section 16.6 therefore also compares the runs at
# equal training steps.

# %%
by_agent = {k: [r for r in runs if r.config.agent == k] for k in AGENT_KINDS if any(r.config.agent == k for r in runs)}
N = common_episodes(runs)[ENV] if HAVE else 0
if not HAVE:
    print(f"No Lunar Lander results in {RESULTS} yet: the replication has not written a run. Everything below "
          f"this point waits for them; the live replication above is all this page can show. To make them: "
          f"minimm replicate {ENV}")
else:
    for kind, members in by_agent.items():
        eps = [r.episodes for r in members]
        print(f"{AGENT_LABELS[kind]:18s} {len(members)} runs (paper {PAPER_RUNS[ENV]}), episodes {min(eps)}–{max(eps)} "
              f"(target {members[0].config.episodes}, paper {PAPER_EPISODES})")
    done, target = sum(r.episodes for r in runs), len(runs) * PAPER_EPISODES
    complete = all(r.episodes >= PAPER_EPISODES for r in runs) and len(by_agent) == 4 and \
        all(len(m) >= PAPER_RUNS[ENV] for m in by_agent.values())
    print(f"{done:,} episodes on disk, {done / target:.1%} of the paper's grid of this many runs; "
          + ("the grid is complete." if complete else
             f"the grid is NOT complete: every comparison below uses the first {N} episodes of every run, "
             f"{N / PAPER_EPISODES:.1%} of the paper's {PAPER_EPISODES}."))
    assert complete and N == PAPER_EPISODES, "the prose of this chapter is for the complete grid"
    per_run_steps = [int(np.sum(r.records["train_length"])) for r in runs]
    train_steps = sum(per_run_steps)
    print(f"agent-steps trained (one update each): {train_steps:,}; per run {min(per_run_steps):,}–{max(per_run_steps):,}")
    sessions = json.loads((RESULTS / "experiment.json").read_text())["sessions"]
    print(f"experiment.json: {len(sessions)} sessions of the command, "
          f"{sum(x['wall_time_s'] for x in sessions) / 3600:.1f} h of wall time in all (the appendix on settings "
          "says how to print them)")

# %% [markdown]
# How the grid was trained is recorded, not told: `experiment.json` holds each run of the command (a
# *session*) with its worker count, wall time and speed, and a note where other work shared the cores or the
# grid was paused; `minimm.grid.experiment.format_sessions` prints them (the appendix
# [Settings and deviations](appendix_settings.md) shows how). What the scheduling can change in the records is
# small and known. Because a masked run costs as much as a stepping one, a population whose runs have
# mostly finished pays for all of them; `--workers 2`, the default, therefore regroups in rounds: a worker
# stops once half of the runs it started with have finished, and the unfinished runs are dealt anew.
# Regrouping keeps every run stacked with others, so it changes nothing. A single run's records do not
# depend on how the processes are scheduled, and its resumes are exact; a run re-dealt from a population to
# a process of its own differs from a continuation in its population in the last bits of float32. On a
# cluster (appendix F), `minimm replicate lunarlander --backend ray --address auto --out
# /shared/path/minimm/lunarlander` deals the runs one per CPU in the same way, and a grid run there from the
# start lasts as long as its longest run alone.

# %% [markdown]
# ## 16.4 The learning curves (Fig. 3b)
#
# The paper's smoothing ($\tilde r_t = (1-\lambda)\,\tilde r_{t-1} + \lambda\,r_t$, $\lambda = 0.01$, from $\tilde r_0 = 0$), the mean over
# an agent's runs and a band of one standard deviation across them; on the right each run alone. Below
# a few hundred episodes the smoothing is still climbing out of its zero start (chapter 14, exercise 2) and
# the curves say more about that start than about the agents.

# %% tags=["hide-input"] mystnb={"image": {"alt": "Lunar Lander learning curves, Fig. 3b: the smoothed test return of each agent's mean against the episode, with the solved line at 200, and each run alone in four small panels."}}
if HAVE:
    fig = plt.figure(figsize=(14, 5.2), layout="constrained")
    left, right = fig.subfigures(1, 2, width_ratios=[1.1, 1])
    plot_curves(runs, ax=left.subplots())
    small = right.subplots(2, 2, sharex=True, sharey=True)
    plot_each_run(runs, small.ravel(), AGENT_KINDS, mark_episode=N, target=200)
    for ax in small[1]:
        ax.set_xlabel("episode")
    for ax in small[:, 0]:
        ax.set_ylabel("smoothed test return")
    plt.show()
    display(Markdown(markdown_curve_points(runs, (500, 1500, 2500))))
else:
    print("no results to draw yet")

# %% [markdown]
# What to look at. The dashed line at 200 is gymnasium's threshold for a solved episode ("an episode is
# considered a solution if it scores at least 200 points"). The paper reads its Fig. 3b as: the gated agent
# "found optimal policy after 1500 episodes but then exhibited stable behavior compared to the baseline where
# several runs ended in a sub-optimal policy", and the forward-model and meta-critic agents "performed
# similarly". So look at the gated runs after episode 1,500: do they all sit near
# or above 200 and stay there? And at the baseline's runs: do some of them level off lower? The printout
# gives each mean curve at episodes 500, 1,500 and 2,500 and at its end.
#
# ## 16.5 What the gated agent believes
#
# Chapter 12's visual analysis tool on one gated agent: its actor (main engine), critic, forward model,
# meta-critic and gated reward on a fixed set of Lunar Lander states (the recorded transitions nearest
# k-means centres of a baseline run, drawn on their t-SNE map, as in the paper's Fig. 4). The snapshots
# come from a separate, shorter run of gated seed 0 with `--snapshot-every 5`, committed in
# `book/results/lunarlander/animation/` (its budget is printed below: far from the paper's 4,000 episodes,
# so these frames show early learning only). The printout also names any setting in which it differs from
# the grid's preset: a snapshot run made with the clamp of section 16.9 shows that ablation's agent, not the
# grid's. Early, middle and late frames, then the whole run.

# %% tags=["hide-input"] mystnb={"image": {"alt": "Snapshot frames of the committed gated Lunar Lander run on the t-SNE map of its state set, early, middle and late."}}
ANIMATION = RESULTS / "animation"  # its README.md has the command that made it
anim = show_committed_run(ANIMATION, ENV, "gated", 0, PAPER_EPISODES)

# %% tags=["nbval-ignore-output"]
# The whole run as a video within 2 MB.
show_run_video(anim, cache=ANIMATION)  # encoded once, kept beside the run

# %% [markdown]
# ## 16.6 Table II
#
# Each run's score is its mean test return over the common prefix; per agent, the mean ± standard deviation
# of the five scores as the paper reports, the 95 % bootstrap interval of the mean (with five runs it covers
# nearer 85 % than 95 %), and the paper's values.

# %% tags=["hide-input"] mystnb={"image": {"alt": "Table II for Lunar Lander as a plot, equal episodes: each run's score, each agent's mean with its 95 % bootstrap interval, and the paper's mean and standard deviation."}}
if HAVE:
    display(Markdown(markdown_table(runs)))
    fig, ax = plt.subplots(figsize=(8, 4.2))
    plot_scores(runs, ax=ax)
    ax.legend(fontsize=8, loc="best")
    plt.show()
else:
    print("no results yet; the paper's Table II for Lunar Lander:",
          ", ".join(f"{AGENT_LABELS[k]} {m:.1f} ± {s:.1f}" for k, (m, s) in PAPER_TABLE_II[ENV].items()))

# %% [markdown]
# What to look at: the paper's open squares against our filled dots and their intervals, and the faint
# single runs: with five runs per agent, one run that crashes for a thousand episodes moves an agent's mean
# by a fifth of its own score.
#
# **At equal experience.** The common prefix is the paper's unit, but its 4,000 episodes are unequal
# experience: a run that crashes in under a hundred steps trains a fraction of the steps of one that hovers
# for 1,000 (16.3 prints the range of training steps per run). So the same table once more, with every run
# scored on the episodes that ended within its first $S$ training steps, $S$ the fewest steps of any run
# (`minimm table DIR --budget steps`, `minimm.analysis.scores.equal_budget`; while a grid trains, $S$ is the
# fewest of the unfinished runs, and a finished run gives all its episodes). Here $S$ is set by the run with
# the shortest episodes, one that crashes almost at once episode after episode (the cell prints it, its
# steps per episode and its score). The table therefore compares every agent's first few hundred thousand
# steps, its learning phase, and leaves out most of each landing run's episodes (the column $N$). It answers
# "who learns faster at equal experience", which is the paper's hypothesis (§IV: "significant improvement
# in the training speed"): this table is the test of speed, the first the test of the level reached per
# episode.

# %% tags=["hide-input"] mystnb={"image": {"alt": "The same scores at equal training steps instead of equal episodes."}}
if HAVE:
    S = common_steps(runs)[ENV]
    setter = runs[per_run_steps.index(S)]  # S is one run's own step count (16.3's per-run sums)
    print(f"S = {S:,} training steps, set by {AGENT_LABELS[setter.config.agent]} seed {setter.config.seed} "
          f"({setter.episodes:,} episodes, {'finished' if setter.complete else 'still training'}; "
          f"{S / setter.episodes:.0f} steps per episode, score {run_score(setter, N):.1f})")
    assert S / setter.episodes < 100 and run_score(setter, N) < 0, "the prose: S is set by a run that crashes at once"
    display(Markdown(markdown_table(runs, budget="steps")))
    fig, ax = plt.subplots(figsize=(8, 4.2))
    plot_scores(runs, ax=ax, budget="steps")
    ax.legend(fontsize=8, loc="best")
    plt.show()
    within = equal_budget(runs, "steps")  # a run's episodes within the first S steps
    mean_at = {"episodes": {k: np.mean([run_score(r, N) for r in m]) for k, m in by_agent.items()},
               "steps": {k: np.mean([run_score(r, within(r)) for r in m]) for k, m in by_agent.items()}}
    order_episodes, order_budget = (sorted(by_agent, key=lambda k: -mean_at[b][k]) for b in ("episodes", "steps"))
    names = lambda order: ", ".join(AGENT_LABELS[k] for k in order)  # noqa: E731
    display(Markdown(
        f"Ordered by the mean score, highest first: on equal episodes {names(order_episodes)}; at equal "
        f"experience {names(order_budget)}" + (" (the same order)." if order_episodes == order_budget else
                                               " (another order).")))
else:
    print("no results yet")

# %% [markdown]
# What to look at: how far each agent's mean moves between the two tables, and the two orderings above.
# Where an agent's mean falls far at equal experience, its runs learned late, in steps the fast-crashing
# run never took; the ordering at equal experience ranks how the agents start, the first table how they do
# over the paper's budget.

# %% [markdown]
# ## 16.7 The paper's claim
#
# "The most effective was the agent with a gated meta-critic module" (Fig. 3 caption; Table II: 130.8
# against at most 79.5). As for Mountain Car, each comparison is one-sided, Welch's t-test and a permutation
# test on the run scores (with 5 against 5 runs the permutation test is exact: 252 splits), the larger
# p-value deciding; the claim needs all three, each at α = 0.05 on its raw p-value (the intersection–union
# test, {doc}`13_compare_agents`). The verdict is *supported*, *opposite (significant)* or *inconclusive*. First on the common prefix, then, more briefly,
# at equal experience (the steps budget of 16.6).

# %%
found = [c for c in claims(runs) if c.environment == ENV] if HAVE else []
print(format_claims(found))
found_steps = [c for c in claims(runs, budget="steps") if c.environment == ENV] if HAVE else []
groups = {k: np.array([run_score(r, N) for r in members]) for k, members in by_agent.items()}
for claim in found:
    print()
    for k in claim.comparisons:
        if k.welch is not None:
            assert np.isclose(k.detectable, detectable_difference(groups[k.subject], groups[k.other], claim.alpha))
            print(f"{k.subject} vs {k.other}: difference {k.difference:+.1f} [95 % CI {k.ci_low:.1f}, {k.ci_high:.1f}]; "
                  f"detectable (80 % power) from about {k.detectable:.0f} points → {k.verdict}")
    print(f"Verdict on '{claim.name}': {verdict_in_words(claim, PAPER_EPISODES)}")
if HAVE:
    display(Markdown(markdown_aggregates(groups, "baseline", labels=AGENT_LABELS)))
for claim in found_steps:
    print(f"\nAt equal experience: {claim.verdict}")
    for k in claim.comparisons:
        print(f"  {k.subject} vs {k.other}: means {k.mean_subject:.1f} vs {k.mean_other:.1f} → {k.verdict}")
    print(f"Verdict at equal experience: {verdict_in_words(claim, PAPER_EPISODES)}")

# %% [markdown]
# ## 16.8 What is behind the numbers
#
# The records hold each test episode's return and length, not how it ended, but on Lunar Lander the two
# together say a lot. An episode that runs the full 1,000 steps ended by the **time limit**: the lander
# hovered or drifted without touching down for good. A shorter episode ended by one of the environment's
# terminations (chapter 1): a crash or leaving the screen (−100), or coming to rest (+100). We sort every
# test episode into four kinds:
#
# - **solved**: a return of 200 or more, gymnasium's threshold;
# - **ended, positive**: ended before the limit with a return between 0 and 200 (most likely a landing
#   that was slow, off the pad or fuel-hungry);
# - **ended, negative**: ended before the limit with a return of 0 or less (most likely a crash);
# - **time limit**: ran all 1,000 steps without reaching 200.
#
# The figure shows the share of each kind in every run, over the first $N$ test episodes and, separately,
# over the last tenth of them: where each run *ended up*, which is what the paper's "stable" and
# "sub-optimal policy" are about.

# %% tags=["hide-input"] mystnb={"image": {"alt": "Lunar Lander test episodes by kind (solved, landed, crashed, hovering), stacked shares per agent, over all episodes and over the last tenth."}}
KIND_COLORS = {"solved": "tab:green", "ended, positive": "yellowgreen", "ended, negative": "tab:red",
               "time limit": "0.7"}


def kinds_of(run, n: int, limit: int) -> dict[str, np.ndarray]:
    returns = np.asarray(run.records["test_return"][:n])
    lengths = np.asarray(run.records["test_length"][:n])
    solved = returns >= 200
    ended = (lengths < limit) & ~solved
    return {"solved": solved, "ended, positive": ended & (returns > 0), "ended, negative": ended & (returns <= 0),
            "time limit": (lengths >= limit) & ~solved}


if HAVE:
    LIMIT = runs[0].config.max_episode_steps or make_population_env(ENV, [0]).max_episode_steps
    TAIL = max(1, N // 10)
    fig, axes = plt.subplots(1, 2, figsize=(14, 3.8), sharey=True)
    for ax, (title, lo) in zip(axes, ((f"test episodes 1–{N}", 0), (f"the last tenth: episodes {N - TAIL + 1}–{N}", N - TAIL))):
        x, ticks, labels = 0, [], []
        for kind in by_agent:
            start = x
            for r in by_agent[kind]:
                bottom = 0.0
                for name, mask in kinds_of(r, N, LIMIT).items():
                    share = mask[lo:].mean()
                    ax.bar(x, share, bottom=bottom, color=KIND_COLORS[name], width=0.8, label=name if x == 0 else None)
                    bottom += share
                x += 1
            ticks.append((start + x - 1) / 2)
            labels.append(AGENT_LABELS[kind])
            x += 1
        ax.set_xticks(ticks, labels, fontsize=8)
        ax.set_title(title, fontsize=10)
    axes[0].set_ylabel("share of test episodes")
    axes[1].legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
    plt.tight_layout()
    plt.show()
else:
    print("no results yet")

# %% [markdown]
# What to look at: the colour mix per agent on the left (over everything) and on the right (the end). A run
# whose right bar is mostly green has settled on a landing policy; one that is mostly red still crashes;
# grey means hovering to the time limit, the Lunar Lander version of "doing little". The printout gives, per
# agent, the runs that ever solved an episode and when they first did, each run's mean return over the last
# tenth, and the spread of the test returns there (`minimm.analysis.scores.instability`: the standard deviation of a
# run's test returns over a window; the paper's "stable behavior").

# %%
if HAVE:
    for kind in by_agent:
        members = by_agent[kind]
        kinds = [kinds_of(r, N, LIMIT) for r in members]
        firsts = [int(np.argmax(k["solved"])) + 1 for k in kinds if k["solved"].any()]
        tail_means = [float(np.mean(r.records["test_return"][N - TAIL:N])) for r in members]
        swings = [instability(r.records["test_return"][N - TAIL:N], fraction=1.0) if TAIL >= 2 else float("nan")
                  for r in members]
        share = {name: np.mean([k[name].mean() for k in kinds]) for name in KIND_COLORS}
        print(f"{AGENT_LABELS[kind]}: solved an episode in {len(firsts)} of {len(members)} runs"
              + (f" (first at episode {min(firsts)}–{max(firsts)})" if firsts else "")
              + "; shares over episodes 1-" + str(N) + ": " + ", ".join(f"{n} {v:.0%}" for n, v in share.items()))
        print(f"    last {TAIL} episodes, per run: mean return " + ", ".join(f"{m:6.1f}" for m in tail_means)
              + ";  std " + ", ".join(f"{s:5.1f}" for s in swings))
    tail_all = {k: np.array([np.mean(r.records["test_return"][N - TAIL:N]) for r in m]) for k, m in by_agent.items()}
    best_end = max(tail_all, key=lambda k: tail_all[k].mean())
    print(f"\nhighest mean over the last {TAIL} episodes: {AGENT_LABELS[best_end]}; runs whose last-tenth mean is "
          f"at least 200: " + ", ".join(f"{AGENT_LABELS[k]} {int((v >= 200).sum())} of {len(v)}" for k, v in tail_all.items()))
else:
    print("no results yet")

# %% [markdown]
# **The exploration endpoint on Lunar Lander.** A landing, a test return of 200 or more, is Lunar Lander's
# rare success, as the goal is Mountain Car's (`minimm.analysis.endpoints`). The figure is the Kaplan–Meier
# curve of the first landing: per agent, the share of runs that have not yet landed in a test episode, by
# episode (a run that never lands counts as censored at its last episode). Below it, in sentences: how many
# runs ever land, how soon (log-rank), and how many *end* landing (the mean of their last tenth at least
# 200), each motivated agent against the baseline.

# %% tags=["hide-input"] mystnb={"image": {"alt": "Kaplan-Meier curves of the first landing: per agent, the share of Lunar Lander runs that have not yet landed in a test episode, against the episode on a symlog axis."}}
if HAVE:
    fig, ax = plt.subplots(figsize=(8, 3.8))
    for kind, members in by_agent.items():
        episodes_km, share_km = first_success_curve(members)
        ax.step(np.concatenate([[0], episodes_km]), np.concatenate([[1.0], share_km]), where="post",
                label=f"{AGENT_LABELS[kind]} ({sum(first_success(r) is not None for r in members)} of {len(members)} land)")
    ax.set(xscale="symlog", xlabel="episode", ylabel="share of runs not yet landed",
           title="first landing (test return ≥ 200), Kaplan–Meier")
    ax.legend(fontsize=8)
    plt.show()
    display(Markdown("\n\n".join(endpoint_findings(runs))))
else:
    print("no results yet")

# %% [markdown]
# A stuck crash policy can be so stuck that two runs become one. Agents of different kinds with the same
# seed start from the same actor and critic, draw the same exploration noise and meet the same
# environments. If both actors saturate (tanh rounds to exactly ±1 in float32), they choose the same
# actions, the same noise is added to them, and the two runs follow the same trajectories from then on,
# whatever their intrinsic rewards: their records coincide. The cell looks for such pairs: runs of one seed whose last 100 training returns are equal.

# %%
if HAVE:
    identical = 0
    for a, b in itertools.combinations(runs, 2):
        if a.config.seed != b.config.seed:
            continue
        ra, rb = np.asarray(a.records["train_return"]), np.asarray(b.records["train_return"])
        n = min(len(ra), len(rb))
        same = ra[:n] == rb[:n]
        if n >= 100 and same[-100:].all():
            identical += 1
            since = int(np.flatnonzero(~same).max()) + 2 if not same.all() else 1
            print(f"seed {a.config.seed}: {AGENT_LABELS[a.config.agent]} and {AGENT_LABELS[b.config.agent]} have "
                  f"the same training returns from episode {since:,} to {n:,} (mean test return there "
                  f"{np.mean(a.records['test_return'][since - 1:n]):.0f})")
    print(f"{identical} pair(s) of runs that became identical")
else:
    print("no results yet")

# %% [markdown]
# **What we think explains the differences.** As in chapter 14 we read the explanation off the printout; the
# cell writes it out.

# %%
if HAVE:
    end_share = {k: sum(ends_at_least(r) for r in m) for k, m in by_agent.items()}
    reverse = compare_final_share(by_agent["baseline"], by_agent["gated"]) if {"baseline", "gated"} <= set(by_agent) else None
    early_crash = {k: np.mean([kinds_of(r, N, LIMIT)["ended, negative"][:TAIL].mean() for r in m]) for k, m in by_agent.items()}
    explained = [
        "- *The level.* A Lunar Lander score averages every test episode from the first, and the first tenth is "
        "mostly crashes (the share of \"ended, negative\" episodes there: "
        + ", ".join(f"{AGENT_LABELS[k]} {v:.0%}" for k, v in early_crash.items())
        + f"). The last-tenth means say where each agent ended; the highest is the {AGENT_LABELS[best_end]}'s.",
    ]
    if reverse is not None:
        explained.append(
            "- *The paper's reading of Fig. 3b*, that the gated agent was stable where \"several runs\" of the "
            f"baseline \"ended in a sub-optimal policy\", is the reverse of ours: {reverse.ended[0]} of "
            f"{reverse.runs[0]} baseline runs end with a last-tenth mean of 200 or more, against {reverse.ended[1]} "
            f"of {reverse.runs[1]} gated runs (Fisher's one-sided p = {reverse.p_value:.2g} for the baseline's share "
            f"being greater: *{comparison_verdict(reverse.p_value, reverse.p_reverse)}* at five runs each). Of all "
            "agents: " + ", ".join(f"{AGENT_LABELS[k]} {v} of {len(by_agent[k])}" for k, v in end_share.items()) + ".")
    explained.append(
        "- *The pure meta-critic agent* scores highest in Table II and keeps paying its intrinsic reward to the end "
        "(chapter 18 compares the first and last tenth), against the paper's account that a persistent intrinsic "
        "reward feeds the critic a noisy signal and degrades performance."
        if max(by_agent, key=lambda k: groups[k].mean()) == "meta_critic" else
        f"- *The highest Table II mean* is the {AGENT_LABELS[max(by_agent, key=lambda k: groups[k].mean())]}'s.")
    explained.append(
        "- *What we cannot check.* The paper's v2 environment with an older Box2D, unseeded runs, and how Table "
        "II was computed. With five runs per agent, one or two runs stuck in a crash or hover policy decide the "
        "ordering of the means, which is why the tests above need large differences.")
    display(Markdown("\n".join(explained)))

# %% [markdown]
# ## 16.9 The ablation: a maximal surprise for a negative estimate, and other learning rates
#
# The earlier Lunar Lander grid raised a negative estimate $\tilde e$ to $e_{\min} = 10^{-6}$ inside eq. 5
# (`negative_estimate="clamp"`), paying a maximal surprise ($\tanh \approx +1$) where the authors' code paid
# the gated agent $\tanh(e)$ and the pure surprise agent about $-1$, and it ran the paper's text learning
# rates ($10^{-4}$ / $2\cdot10^{-4}$, the code's being $2\cdot10^{-4}$ / $2\cdot10^{-3}$ for these two agents). Its
# meta-critic and gated runs, 5 × 4,000 episodes each, are kept in
# `book/results/ablations/negative-estimate-clamp/lunarlander/`. The ablation changes **three settings at
# once**, the policy and the forward model's and meta-critic's learning rates (the verdicts below list them,
# read from the runs), so what differs below is the effect of all together, credited to none alone. A *crash loop* here is a run whose test episodes over its last 400 episodes last fewer
# than 100 steps on average and return less than 0: it crashes at once, every episode.

# %% tags=["hide-input"] mystnb={"image": {"alt": "The clamp ablation on Lunar Lander: learning curves and scores of the authors' formula and rates beside the clamp."}}
fig, axes = plt.subplots(1, 2, figsize=(13, 4.2), layout="constrained")
plot_ablation(runs, clamp_runs, axes, label="authors' formula and rates", ablation_label="clamp (ablation)")
plt.show()


def crash_loop(run) -> bool:
    last = {k: float(np.mean(run.records[k][-400:])) for k in ("test_return", "test_length")}
    return run.episodes >= 400 and last["test_length"] < 100 and last["test_return"] < 0


def crash_loops(group) -> str:
    """How many runs of ``group`` are in a crash loop, and which seeds: "1 of 5 runs (seed 4)"."""
    seeds = [r.config.seed for r in group if crash_loop(r)]
    named = f" (seed{'s' if len(seeds) > 1 else ''} {', '.join(map(str, seeds))})" if seeds else ""
    finished = all(r.episodes >= r.config.episodes for r in group)
    lengths = sorted({r.episodes for r in group})
    span = f"{lengths[0]:,}" if len(lengths) == 1 else f"{lengths[0]:,}-{lengths[-1]:,}"
    return f"{len(seeds)} of {len(group)} runs{named}" + ("" if finished else f" (still training, at {span} episodes)")


for kind in ("meta_critic", "gated"):
    new = [r for r in runs if r.config.agent == kind]
    old = [r for r in clamp_runs if r.config.agent == kind]
    if old:
        early = min([500] + [r.episodes for r in new])
        line = (f"{AGENT_LABELS[kind]:18s} clamp: intrinsic reward per step over episodes 1-{early} "
                f"{np.mean([intrinsic_per_step(r, early) for r in old]):.3f}, crash loops: {crash_loops(old)}")
        if new:
            line += (f"; authors' formula: {np.mean([intrinsic_per_step(r, early) for r in new]):.3f}, "
                     f"crash loops: {crash_loops(new)}")
        print(line)
if clamp_runs:
    display(Markdown(markdown_table(clamp_runs)))

effects = [
    ablation_sentence(compare_ablation(runs, clamp_runs, kind), label=f"{AGENT_LABELS[kind]}, crash loops "
                      f"{crash_loops([r for r in clamp_runs if r.config.agent == kind])} against "
                      f"{crash_loops([r for r in runs if r.config.agent == kind])}")
    for kind in ("meta_critic", "gated")
    if sum(r.config.agent == kind for r in runs) >= 2 and sum(r.config.agent == kind for r in clamp_runs) >= 2
]
if effects:
    display(Markdown("\n".join(f"- {line}" for line in effects) + "\n\nThe ablation changes the policy for a negative "
                     "estimate and the learning rates together (the settings each line lists, read from the runs), "
                     "so no difference can be credited to one of them alone."))

# %% [markdown]
# What to look at: on the right, the intrinsic reward each version paid per step, on a log axis of episodes:
# the printout gives its mean over the first episodes for each version (how much of it was paid for
# negative estimates the records do not say). On the left, whether that signal, with the other learning
# rates, bought or cost external return. The printout names the runs stuck in a crash loop in each version
# (runs of one seed in a crash loop can coincide, section 16.8); five runs per agent cannot say whether one
# version makes them rarer.

# %% [markdown]
# ## Summary
#
# - The Lunar Lander replication uses gymnasium's `LunarLanderContinuous-v3` (v2 is gone) and what the
#   authors' 2020 code ran: its per-agent learning rates and its eq. 5 on negative estimates; section 16.1
#   lists every setting.
# - Runs are compared on their common prefix, the paper's 4,000 episodes, and, because equal episodes of
#   Lunar Lander are very unequal numbers of training steps, also at equal training steps.
# - The paper's claim that the gated agent was the most effective is tested per comparison; with five runs
#   per agent only large differences can be told from chance, and the verdict says which case this is.
# - Return and length of a test episode sort it into solved, landed, crashed and hovering; the end of each
#   run shows which runs settled on a landing policy.
# - The exploration endpoint: how many runs ever land, how soon (Kaplan–Meier, log-rank), and how many end
#   landing; on the last, more baseline runs than gated runs end landing, the reverse of the paper's reading
#   of Fig. 3b, but at five runs each the test is inconclusive.
# - The clamp ablation (section 16.9) changes three settings at once, the policy for a negative estimate and the
#   forward model's and meta-critic's learning rates: its effect is that of all three together.

# %% [markdown]
# ## Exercises
#
# Each exercise gives you a function to complete: its body raises `NotImplementedError` until you write
# it. The solution cell after it is hidden in the book and removed from the student notebooks; the check
# cell below it calls your function by name and tests it against `minimm` or a known answer. The checks
# use the first $N$ episodes of every run and skip an agent with no runs on disk. Projecting this grid's hours on your own machine is exercise 4 of {doc}`appendix_f_scale`.
#
# ### Exercise 1: the permutation test by hand [4 points]
#
# With five runs against five, the permutation test enumerates all $\binom{10}{5} = 252$ ways to split the
# ten scores into two groups. Complete `permutation_by_hand(a, b)`, the one-sided p-value of "`a` scores
# higher than `b`": the share of the splits whose difference of means is at least the observed one. The
# check compares it with `minimm.analysis.statistics.permutation_test` on made-up samples and on the gated and
# baseline scores. What is the smallest p-value five against five can ever give?

# %%
import math

from minimm.analysis.statistics import permutation_test


def permutation_by_hand(a: np.ndarray, b: np.ndarray) -> float:
    """Share of the splits of a ∪ b into groups of len(a) and len(b) with mean difference >= mean(a) - mean(b)."""
    raise NotImplementedError("Exercise 1: enumerate every split of the pooled scores")


# %% tags=["solution", "hide-cell"]
def permutation_by_hand(a: np.ndarray, b: np.ndarray) -> float:
    """Share of the splits of a ∪ b into groups of len(a) and len(b) with mean difference >= mean(a) - mean(b)."""
    pooled = np.concatenate([a, b])
    observed = np.mean(a) - np.mean(b)
    splits = list(itertools.combinations(range(len(pooled)), len(a)))
    hits = 0
    for idx in splits:
        mask = np.zeros(len(pooled), bool)
        mask[list(idx)] = True
        hits += pooled[mask].mean() - pooled[~mask].mean() >= observed - 1e-9
    return hits / len(splits)


# %% tags=["check"]
made_up_a, made_up_b = np.array([120.0, 140.0, 90.0, 150.0, 110.0]), np.array([60.0, 100.0, -20.0, 80.0, 40.0])
samples = [(made_up_a, made_up_b), (made_up_b, made_up_a), (made_up_a[:4], made_up_b[:3])]
if "gated" in groups and "baseline" in groups:
    samples.append((groups["gated"], groups["baseline"]))
for a, b in samples:
    p_hand = permutation_by_hand(a, b)
    p_lib = permutation_test(a, b, alternative="greater").p_value
    assert np.isclose(p_hand, p_lib), f"p by hand {p_hand:.4f}, library {p_lib:.4f} ({len(a)} vs {len(b)} scores)"
### BEGIN HIDDEN TESTS
splits = math.comb(10, 5)
assert np.isclose(permutation_by_hand(made_up_a + 1000, made_up_b), 1 / splits), \
    "when every score of a is above every score of b only the observed split is as extreme"
### END HIDDEN TESTS
if "gated" in groups and "baseline" in groups:
    print(f"gated vs baseline (episodes 1-{N}): p = {permutation_by_hand(groups['gated'], groups['baseline']):.4f}")

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# The p-value is the share of the 252 splits whose difference of means is at least the observed one; the
# observed split is one of them, so p ≥ 1/252 ≈ 0.004 whatever the data. The claim "best of all" is read
# with the intersection–union test, whose p-value is the largest of the three raw ones, so its floor is
# also 1/252; Holm's correction, for reading each comparison on its own, raises that floor to 3/252 ≈ 0.012.
# Either way five runs per agent *can* support a claim at α = 0.05, but only when the gated agent's five
# runs all score above every run of the other agent, or nearly.
# :::

# %% [markdown]
# ### Exercise 2: a threshold for "sub-optimal" [3 points]
#
# The paper says several baseline runs "ended in a sub-optimal policy" without saying what sub-optimal
# means. Complete `suboptimal_order(tail_means, threshold)`: given each agent's per-run last-tenth means,
# return the agents ordered from the smallest share of runs below `threshold` to the largest (ties in the
# order given). The check tests it on made-up numbers, then prints the order for the thresholds 200, 100
# and 0 on section 16.7's runs. Does the ordering of the agents depend on the threshold you pick?

# %%
def suboptimal_order(tail_means: dict[str, np.ndarray], threshold: float) -> list[str]:
    """Agents by their share of runs whose last-tenth mean is below threshold, smallest share first."""
    raise NotImplementedError("Exercise 2: rank the agents by their share of sub-optimal runs")


# %% tags=["solution", "hide-cell"]
def suboptimal_order(tail_means: dict[str, np.ndarray], threshold: float) -> list[str]:
    """Agents by their share of runs whose last-tenth mean is below threshold, smallest share first."""
    share = {k: float(np.mean(np.asarray(v) < threshold)) for k, v in tail_means.items()}
    return sorted(tail_means, key=lambda k: share[k])  # sorted is stable: ties keep the order given


# %% tags=["check"]
made_up_tails = {"baseline": np.array([190.0, 195.0, 180.0, 250.0, 260.0]),   # many runs just under 200
                 "gated": np.array([230.0, 240.0, 50.0, -20.0, 210.0]),      # a few runs far below
                 "forward_model": np.array([205.0, 150.0, 120.0])}
assert suboptimal_order(made_up_tails, 200) == ["gated", "baseline", "forward_model"]
assert suboptimal_order(made_up_tails, 100) == ["baseline", "forward_model", "gated"]
assert suboptimal_order(made_up_tails, -100) == ["baseline", "gated", "forward_model"], "ties keep the order given"
if HAVE:
    for t in (200, 100, 0):
        order = suboptimal_order(tail_all, t)
        assert sorted(order) == sorted(tail_all), "every agent once"
        print(f"last-tenth mean (episodes {N - TAIL + 1}-{N}) below {t:3d}, fewest first: "
              + ", ".join(f"{AGENT_LABELS[k]} {int((tail_all[k] < t).sum())} of {len(tail_all[k])}" for k in order))

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# The counts can only shrink as the threshold falls; whether the agents' *ordering* changes depends on
# where their runs sit. An agent with many runs just under 200 looks bad at 200 and good at 100, as the
# made-up baseline does. A replication should fix such a threshold before looking at the data, or report
# the counts for several, as here.
# :::

# %% [markdown]
# ### Exercise 3: the paper's text against the code's learning rates [2 points]
#
# The 2020 code trained the forward model and the meta-critic of Lunar Lander's gated agent with learning
# rates $2\cdot10^{-4}$ and $2\cdot10^{-3}$ (the preset's defaults), where the paper's text says $10^{-4}$ and
# $2\cdot10^{-4}$ (`minimm.paper.facts.PAPER_TEXT_RATES`). How much faster does each network move? Adam's first
# step does not depend on the gradient's size: complete `adam_first_step(grad, lr)`, the change of the
# parameters after one Adam step from a fresh state ($\beta_1 = 0.9$, $\beta_2 = 0.999$, $\epsilon_{\rm Adam} = 10^{-8}$). The check compares
# it with `minimm.core.optim.adam_step` and then prints the first step of each network under both settings.
# Which signal would you expect to change most, and how could you measure it in a short run?

# %%
def adam_first_step(grad: torch.Tensor, lr: float, eps: float = 1e-8) -> torch.Tensor:
    """θ_1 - θ_0 for one Adam step from a fresh state on the gradient ``grad`` (bias-corrected)."""
    raise NotImplementedError("Exercise 3: Adam's first step, from its bias-corrected moments")


# %% tags=["solution", "hide-cell"]
def adam_first_step(grad: torch.Tensor, lr: float, eps: float = 1e-8) -> torch.Tensor:
    """θ_1 - θ_0 for one Adam step from a fresh state on the gradient ``grad`` (bias-corrected)."""
    m_hat, v_hat = grad, grad**2  # (1 - β₁) g / (1 - β₁) and (1 - β₂) g² / (1 - β₂)
    return -lr * m_hat / (v_hat.sqrt() + eps)


# %% tags=["check"]
from minimm.core.optim import adam_init, adam_step  # noqa: E402

grads = torch.tensor([[3.0, -2e-3, 0.5, 1e-7, 0.0]], dtype=torch.float64)
theta = torch.zeros_like(grads)
for lr in (1e-4, 2e-3):
    moved, _ = adam_step(theta, grads, adam_init(theta), lr=lr, mask=torch.tensor([True]))
    torch.testing.assert_close(adam_first_step(grads, lr), moved - theta, rtol=1e-6, atol=1e-15,
                               msg=f"lr = {lr}: adam_first_step differs from minimm.core.optim.adam_step")
text_fm, text_mc = PAPER_TEXT_RATES[ENV]
code = preset(ENV, "gated")
big, small = torch.tensor([1.0], dtype=torch.float64), torch.tensor([1e-3], dtype=torch.float64)
for name, text, ours in (("forward model", text_fm, code.lr_fm), ("meta-critic", text_mc, code.lr_mc)):
    print(f"{name:13s}: first step {adam_first_step(big, ours).abs().item():.1e} per parameter with the code's rate, "
          f"{adam_first_step(big, text).abs().item():.1e} with the text's ({ours / text:.0f}×), for a gradient of 1 "
          f"or of 1e-3 alike ({adam_first_step(small, ours).abs().item():.1e})")

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# After one step $\hat m = g$ and $\hat v = g^2$, so the step is $-\mathrm{lr}\cdot g / (|g| + \epsilon_{\rm Adam})
# \approx -\mathrm{lr}\cdot\operatorname{sign}(g)$: Adam moves each parameter by about its learning rate,
# whatever the gradient's scale. The code's rates make the forward model twice and the meta-critic ten times
# as fast as the text's. A meta-critic that learns ten times faster tracks the error more closely, so
# $\lvert e - \tilde e\rvert$ falls below σ sooner and surprise (eq. 5) passes the gate less often. To measure
# it, train two small populations of gated agents (chapter 8's loop) with the two settings and compare the
# share of steps on which surprise passes, and the summed intrinsic reward per episode (`intrinsic_return`
# in the records). On the full grid:
# `minimm replicate lunarlander --agents meta_critic,gated --lr-fm 1e-4 --lr-mc 2e-4 --out runs/lunarlander-text-rates`.
# :::

# %% [markdown]
# ## Quiz
#
# Questions to answer without running code (the answers are in the instructor's edition).
#
# 1. Why is the Lunar Lander grid also compared at equal training steps?
# 2. Into which four kinds does the return and length of a test episode sort it?
# 3. With five runs of each of two agents, what is the smallest one-sided p-value an exact permutation test
#    can give?

# %% [markdown] tags=["quiz-answers"]
# :::{admonition} Answers
# :class: dropdown
#
# 1. A crashing run's episodes are short, a hovering run's long, so equal episodes are unequal amounts of
#    training.
# 2. Solved, landed, crashed and hovering (a hover lasts until the time limit).
# 3. $1/\binom{10}{5} = 1/252 \approx 0.004$: only the observed split is as extreme.
# :::
