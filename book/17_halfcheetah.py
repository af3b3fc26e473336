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
# # 17. Replicating Half Cheetah
#
# The paper's third environment is the odd one out. Half Cheetah is a two-legged planar runner in the
# PyBullet physics engine; its reward is dense (forward progress at every step, minus the cost of the
# torques), so an agent never lacks a signal and exploration is not the problem. The paper chose it "to
# verify our hypothesis of increasing stability of the agent by motivation modules", and reports the
# opposite of its other two environments: the baseline scored highest, the motivated agents were "more
# stable". This chapter loads the replication's runs from `book/results/halfcheetah/`, at the budget they
# reached on the machine the book's results were made on (2 cores, Intel Xeon), and tests both claims, with
# the stability measure defined.
#
# **Learning objectives.** After this chapter you can
#
# - list the ways this replication departs from the paper on Half Cheetah, the environment itself first;
# - say how far a reduced budget is from the paper's 6,000 episodes, and what it would cost to go all the way;
# - define a stability measure for a learning curve, say why it is defined so, and where it misleads;
# - test "the baseline scores higher" and "the motivated agents are more stable" on five runs per agent.

# %% tags=["hide-input"]
import json
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import torch
from IPython.display import Markdown, display

import minimm
from minimm.analysis.aggregate import markdown_aggregates
from minimm.analysis.claims import budget_changes, claims, claims_by_budget, format_claims, verdict_in_words
from minimm.analysis.plots import AGENT_COLORS, plot_curves, plot_each_run
from minimm.analysis.scores import (
    common_episodes,
    curves,
    instability,
    markdown_curve_points,
    markdown_table,
    run_score,
    table,
)
from minimm.analysis.statistics import holm, permutation_test, welch_t_test
from minimm.analysis.verdicts import claim_verdict
from minimm.book import book_results, budget, fast_mode, key_findings, show_committed_run, show_run_video
from minimm.cli import main as minimm_cli
from minimm.presets import format_preset_differences, preset
from minimm.envs import ENV_IDS, make_population_env
from minimm.grid.experiment import latest_measured_session
from minimm.grid.local import replicate
from minimm.grid.plan import make_grid
from minimm.paper import facts as paper
from minimm.kinds import AGENT_LABELS
from minimm.paper.facts import PAPER_AGENTS, PAPER_RUNS, PAPER_TABLE_II
from minimm.run.records import load_experiment, load_run
from minimm.figures import use_column_figures

use_column_figures()  # every figure at the column's width, its text at least 9 pt

torch.set_num_threads(1)  # tiny networks: a second thread only adds synchronisation
np.random.seed(0)
print("fast mode:", "on (MINIMM_FAST=1): a tiny live replication" if fast_mode() else "off: the live replication's full budget")

ENV = "halfcheetah"
PAPER_EPISODES = paper.PAPER_EPISODES[ENV]  # "5 training runs of each agent ... during 6000 episodes" (§V)
AGENTS = PAPER_AGENTS[ENV]  # baseline, forward model, gated: the paper ran no meta-critic-only agent here




RESULTS = book_results(ENV)
runs = [r for r in load_experiment(RESULTS) if r.episodes] if RESULTS.is_dir() else []
HAVE = bool(runs)
print("results:", RESULTS, "" if HAVE else "(none yet)")

# %% tags=["remove-input"]
if HAVE:
    clamped = [f"{r.config.agent} seed {r.config.seed}" for r in runs
               if r.config.agent == "gated" and r.config.negative_estimate != "signed"]
    notes = [f"**The gated runs on disk predate the authors' eq. 5 on negative estimates** ({', '.join(clamped)}: "
             "`negative_estimate='clamp'`, a maximal surprise where the meta-critic's estimate is not positive); "
             "their cell of Table II is the earlier setting's."] if clamped else []
    n_common = common_episodes(runs)[ENV]
    if n_common >= 4:
        def swing(kind: str, relative: bool) -> float:
            values = [instability(r.records["test_return"][:n_common])
                      / (abs(np.mean(r.records["test_return"][n_common // 2:n_common])) if relative else 1.0)
                      for r in runs if r.config.agent == kind]
            return float(np.mean(values))
        kinds = [k for k in AGENTS if any(r.config.agent == k for r in runs)]
        raw, rel = ({k: swing(k, relative) for k in kinds} for relative in (False, True))
        notes.append("**Stability depends on the measure** (section 17.7): the spread of the test returns over the "
                     "second half is " + ", ".join(f"{AGENT_LABELS[k]} {raw[k]:.0f}" for k in kinds)
                     + "; divided by each run's level, " + ", ".join(f"{AGENT_LABELS[k]} {rel[k]:.2f}" for k in kinds)
                     + ". The claim's test uses the first.")
    display(Markdown(key_findings(runs, PAPER_EPISODES, notes=notes)))

# %% [markdown]
# ## 17.1 The setup, and every deviation from the paper
#
# The appendix [Settings and deviations](appendix_settings.md) gives every setting of the three environments
# with its source. For Half Cheetah:
#
# | | paper | the authors' 2020 code | this replication |
# |---|---|---|---|
# | environment | "Half cheetah from PyBullet Gym": pybullet-gym's `HalfCheetahPyBulletEnv-v0` | the same | `HalfCheetahBulletEnv-v0` from PyPI's `pybullet-envs-gymnasium` 0.6 (pybullet 3.2.7), 1,000 steps per episode: pybullet-gym is not on PyPI. Both are ports of Roboschool's Half Cheetah and their sources define the same robot (26-dimensional state, 6 torques, the same joint powers and alive bonus), but they are separate packages of different ages on different pybullet versions, and we have not compared their dynamics: **returns are not directly comparable with the paper's**, only the ordering of the agents is |
# | episodes | 6,000 | 6,000 | a reduced budget, the largest reachable on that 2-core machine (section 17.3 says how many) |
# | agents | baseline, forward model, gated (no meta-critic-only run: "–" in Table II) | the same | the same |
# | forward model and meta-critic | learnt from replay buffers, learning rates $10^{-3}$ and $2\cdot10^{-3}$ | buffers of 100,000, minibatch 64, one step of each per environment step; the forward model steps first and the meta-critic regresses onto the *updated* model's error on its own minibatch | the same (`motivation_training="replay"`) |
# | threshold of eq. 5 | printed as $\lvert e - \tilde e\rvert < \sigma$, the text says "has to be exceeded" | $>$ | $>$ (`threshold="exceeds"`), σ = 0.01 |
# | forward-model agent's reward | raw $e$ (eq. 3) | $\tanh(e)$ | $\tanh(e)$ (`squash_single=True`) |
# | eq. 5 when $\tilde e \le 0$ | not discussed | the bracket with $\tilde e$'s own sign: the gate passes $\tanh(e)$ | the same (`negative_estimate="signed"`); runs made before it with the clamp (a maximal surprise) say `negative_estimate='clamp'` in their files, and the cell below lists them |
# | $e = 0$ or $\tilde e = 0$ exactly | not discussed | a division by zero: inf or NaN | $e$ and $\lvert\tilde e\rvert$ clamped below at $e_{\min} = 10^{-6}$ (`surprise_floor`), never NaN |
# | network sizes, DDPG buffer, batch, τ | not given | actor and critic 128-64, forward model 128-128, meta-critic 128-64; buffer 100,000, batch 64, τ = 0.001 | the same |
# | exploration | Gaussian noise | $\mathcal N(0, 0.2^2)$, no decay | the same |
# | time limit, test episodes | not discussed | a time limit is terminal; a noise-free test episode after each training episode | the same; this Half Cheetah never terminates before the limit (its `_isDone` is always false), so every episode is 1,000 steps |
# | how Table II was computed | "average cumulative reward per episode" | not in the code | each run's mean test return over its episodes, then mean ± std across runs |
# | "more stable" | not defined | not in the code | the standard deviation of a run's test returns over the second half of its episodes (section 17.7) |
# | seeds | not given | none set | seeds 0–4 for each agent, reproducible |
#
# The cell below lists every field in which the runs on disk differ from the library's Half Cheetah preset
# (fields that change nothing a run's agent computes, such as the episode target, are left out), and the
# settings that matter most.

# %%
if HAVE:
    print(format_preset_differences([r.config for r in runs]))
    c = runs[0].config
else:
    c = preset(ENV, "gated")
    print("no runs on disk; the preset they will use:")
env_probe = make_population_env(ENV, [0])
LIMIT = env_probe.max_episode_steps  # the environment's own time limit, the paper's episode length
print(f"environment {ENV_IDS[ENV]}: state {env_probe.observation_dim}, action {env_probe.action_dim}, "
      f"{LIMIT} steps per episode" + (f" (the runs cut them at {c.max_episode_steps})" if c.max_episode_steps else ""))
env_probe.close()
print(f"motivation_training={c.motivation_training!r} (buffers {c.motivation_buffer_size}, batch {c.motivation_batch_size}); "
      f"lr fm/mc = {c.lr_fm}/{c.lr_mc}; actor {c.actor_hidden}, critic {c.critic_hidden}, fm {c.fm_hidden}, "
      f"mc {c.mc_hidden}; noise {c.noise} σₓ = {c.noise_sigma}; threshold={c.threshold!r}")
# The summary's learning rates: ten times the paper's text rates of the other two environments, and Lunar
# Lander's code rates for its surprise agents already at Half Cheetah's lr_mc.
rates = {env: (preset(env, "gated").lr_fm, preset(env, "gated").lr_mc) for env in ("lunarlander", ENV)}
assert rates[ENV] == paper.PAPER_TEXT_RATES[ENV] == (1e-3, 2e-3)
assert all(np.isclose(hc, 10 * text) for env in ("mountaincar", "lunarlander")
           for hc, text in zip(rates[ENV], paper.PAPER_TEXT_RATES[env]))
assert rates["lunarlander"] == (2e-4, 2e-3) and preset("lunarlander", "meta_critic").lr_mc == rates[ENV][1]

# %% [markdown]
# ## 17.2 The command, live and tiny
#
# The paper's grid is `minimm replicate halfcheetah`: with its defaults, 3 agents × 5 seeds × 6,000 episodes,
# resumable and in parallel (chapter 14 shows the mechanics). Here it runs at toy scale in a temporary folder:
# two seeds of each agent, two episodes, cut at 50 steps in fast mode and at 200 in full mode. The physics
# is the slow part: a Half Cheetah step costs much more than a Mountain Car one.

# %%
LIVE_STEPS = budget(full=200, fast=50)  # episodes cut short: the demonstration is of the command
with tempfile.TemporaryDirectory() as tmp:
    grid = make_grid(ENV, runs=2, episodes=2, out=tmp, compile=False, max_episode_steps=LIVE_STEPS)
    print(f"{len(grid.configs)} runs ({', '.join(sorted({c.agent for c in grid.configs}))}), {grid.total_episodes} episodes")
    replicate(grid, workers=1, progress=False)
    live = load_experiment(tmp)
    assert sorted({r.config.agent for r in live}) == sorted(AGENTS) and all(r.episodes == 2 for r in live)
    assert minimm_cli(["table", tmp]) == 0  # `minimm table DIR`: Table II and the claims

# %% [markdown]
# ## 17.3 What is on disk, and what the paper's budget would cost
#
# The Half Cheetah grid could not reach the paper's 6,000 episodes on that machine: one Half Cheetah run of
# 6,000 episodes is 6 million updates and 12 million physics steps, and the grid has fifteen. The cell below
# says how many episodes every run has, compares them with the paper's, and estimates from the measured
# speed what the rest would take.

# %%
by_agent = {k: [r for r in runs if r.config.agent == k] for k in AGENTS if any(r.config.agent == k for r in runs)}
N = common_episodes(runs)[ENV] if HAVE else 0
if not HAVE:
    print(f"No Half Cheetah results in {RESULTS} yet: everything below waits for them, and the live replication "
          f"above is all this page can show. To make them: minimm replicate {ENV}")
else:
    for kind, members in by_agent.items():
        eps = [r.episodes for r in members]
        print(f"{AGENT_LABELS[kind]:18s} {len(members)} runs (paper {PAPER_RUNS[ENV]}), episodes {min(eps)}–{max(eps)} "
              f"of the paper's {PAPER_EPISODES} ({min(eps) / PAPER_EPISODES:.1%}–{max(eps) / PAPER_EPISODES:.1%})")
    print(f"every comparison below uses the first N = {N} episodes of every run (the common prefix), "
          f"{N / PAPER_EPISODES:.1%} of the paper's {PAPER_EPISODES}")
    train_steps = sum(int(np.sum(r.records["train_length"])) for r in runs)
    experiment_file = RESULTS / "experiment.json"
    rate, rate_processes = None, 1
    if experiment_file.exists():
        experiment = json.loads(experiment_file.read_text())
        print(f"experiment.json: {len(experiment['sessions'])} sessions of the command (the appendix on settings "
              "says how to print them)")
        last = latest_measured_session(experiment)
        if last is not None:
            rate, rate_processes = float(last["agent_steps_per_s"]), int(last["workers"])
    if rate is None:  # no finished session yet: the runs' own clocks, assuming they shared one process
        longest = max(r.records["wall_time"][-1] for r in runs)
        rate, rate_processes = (train_steps / longest if longest > 0 else None), 1
        print(f"no finished session in experiment.json yet; the runs' clocks show {longest / 3600:.2f} h of training "
              f"(assumed: one process)")
    needed = len(runs) * PAPER_EPISODES * LIMIT - train_steps
    print(f"agent-steps trained: {train_steps:,}; the paper's budget for these {len(runs)} runs needs "
          f"{needed:,} more")
    if rate:
        print(f"at the measured {rate:,.0f} agent-steps/s (with the test episodes' physics on top) that is about "
              f"{needed / rate / 3600:,.0f} more hours on the machine that trained them")

# %% [markdown]
# **To run the paper's budget**, on a machine with more cores (the command resumes the runs on disk and
# stops at 6,000 episodes each):
#
# ```bash
# minimm replicate halfcheetah --out book/results/halfcheetah   # 3 agents × 5 seeds × 6,000 episodes, one worker per core
# minimm table book/results/halfcheetah
# minimm plot book/results/halfcheetah
# ```
#
# On a cluster, appendix F ("Replicating at scale") describes a Ray backend that spreads the runs over many
# machines.
#
# ## 17.4 The learning curves (Fig. 3c)
#
# The paper's smoothing, the mean over runs and a band of one standard deviation across runs; on the right
# each run alone. The paper reads its Fig. 3c as: the baseline "outperformed both agents with motivation,
# but did not reach stable policy. Both agents with motivation modules were more stable but the intrinsic
# signals prevented them from finding a closer-to-optimal policy." At a reduced budget we see only the
# first part of that picture; the table below gives the mean curves at a few episodes.

# %% tags=["hide-input"] mystnb={"image": {"alt": "Half Cheetah learning curves, Fig. 3c: the smoothed test return of each agent's mean against the episode, and each run alone."}}
if HAVE:
    fig = plt.figure(figsize=(14, 4.6), layout="constrained")
    left, right = fig.subfigures(1, 2, width_ratios=[1.1, 1])
    plot_curves(runs, ax=left.subplots())
    small = right.subplots(1, len(AGENTS), sharey=True)
    plot_each_run(runs, small, AGENTS, mark_episode=N)
    for ax in small:
        ax.set_xlabel("episode")
    small[0].set_ylabel("smoothed test return")
    plt.show()
    display(Markdown(markdown_curve_points(runs)))
else:
    print("no results to draw yet")

# %% [markdown]
# What to look at: whether the baseline's mean curve lies above the other two, and, for the stability claim,
# how ragged the single runs are once they have risen. A smoothed curve hides most of the episode-to-episode
# swing that "stable" is about: with $\lambda = 0.01$ it averages about a hundred episodes. Section 17.7 measures
# the swing on the raw test returns.
#
# ## 17.5 What the gated agent believes
#
# Chapter 12's visual analysis tool on one gated agent: its actor (first joint), critic, forward model,
# meta-critic and gated reward on a fixed set of Half Cheetah states (the recorded transitions nearest
# k-means centres of a baseline run, on their t-SNE map). The snapshots come from a separate run of gated
# seed 0 with a snapshot every 5 episodes, committed in `book/results/halfcheetah/animation/`, with the
# authors' eq. 5 on negative estimates; its budget, printed below, is a small part of the paper's 6,000
# episodes, so these frames show the first phase of learning.

# %% tags=["hide-input"] mystnb={"image": {"alt": "Snapshot frames of the committed gated Half Cheetah run on the t-SNE map of its state set, early, middle and late."}}
ANIMATION = RESULTS / "animation"  # its README.md has the command that made it
anim = show_committed_run(ANIMATION, ENV, "gated", 0, PAPER_EPISODES)

# %% tags=["nbval-ignore-output"]
# The whole run as a video within 2 MB.
show_run_video(anim, cache=ANIMATION)  # encoded once, kept beside the run

# %% [markdown]
# ## 17.6 Table II
#
# Each run's score is its mean test return over the common prefix, then mean ± std over the five runs, the
# 95 % bootstrap interval of the mean, and the paper's values. The paper's returns come from another
# implementation of Half Cheetah and from 6,000 episodes: compare the *ordering* of the agents, not the
# numbers.

# %% tags=["hide-input"] mystnb={"image": {"alt": "Half Cheetah scores: each run's mean test return with each agent's mean and 95 % interval, beside the paper's means and standard deviations."}}
if HAVE:
    display(Markdown(markdown_table(runs)))
    # Aggregates a stuck run moves less (13_compare_agents): the interquartile mean, and P(a run beats a baseline run)
    if "baseline" in by_agent:
        display(Markdown(markdown_aggregates({k: [run_score(r, N) for r in members] for k, members in by_agent.items()},
                                             "baseline", labels=AGENT_LABELS)))
    stats = table(runs)
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 4))
    for k, kind in enumerate(by_agent):
        scores = np.array([run_score(r, N) for r in by_agent[kind]])
        s = stats[(ENV, kind)]
        ax0.scatter(k + np.linspace(-0.07, 0.07, len(scores)), scores, s=14, color=AGENT_COLORS[kind], alpha=0.5,
                    label="one run" if k == 0 else None)
        if np.isnan(s["ci_low"]):
            ax0.plot(k, s["mean"], "o", color=AGENT_COLORS[kind])
        else:
            ax0.errorbar(k, s["mean"], yerr=[[s["mean"] - s["ci_low"]], [s["ci_high"] - s["mean"]]], fmt="o",
                         color=AGENT_COLORS[kind], capsize=4, label="mean, 95 % bootstrap CI" if k == 0 else None)
        paper_mean, paper_std = PAPER_TABLE_II[ENV][kind]
        ax1.errorbar(k, paper_mean, yerr=paper_std, fmt="s", color=AGENT_COLORS[kind], mfc="white", capsize=4)
    for ax, title in ((ax0, f"ours ({ENV_IDS[ENV]}, episodes 1–{N})"),
                      (ax1, f"paper (HalfCheetahPyBulletEnv-v0, {PAPER_EPISODES} episodes): mean ± std")):
        ax.set_xticks(range(len(by_agent)), [AGENT_LABELS[k] for k in by_agent])
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3, axis="y")
    ax0.set_ylabel("score: mean test return")
    ax0.legend(fontsize=8)
    plt.tight_layout()
    plt.show()
else:
    print("no results yet; the paper's Table II for Half Cheetah:",
          ", ".join(f"{AGENT_LABELS[k]} {v[0]:.1f} ± {v[1]:.1f}" for k, v in PAPER_TABLE_II[ENV].items() if v))

# %% [markdown]
# What to look at: the two panels have their own scales on purpose, because the environments differ. Is the
# baseline the highest in both? Is the forward-model agent ahead of the gated one, as in the paper?

# %% [markdown]
# ## 17.7 The two claims: higher, and more stable
#
# **The stability measure.** The paper never defines "stable". We measure, per run, the **standard
# deviation of its test returns over the second half of its episodes** (`minimm.analysis.scores.instability`;
# smaller is more stable), because:
#
# - the test episodes are noise-free, so their episode-to-episode spread is the *policy* changing from one
#   episode to the next (or being fragile to the start state), not exploration noise;
# - the first half is left out because there every agent's return moves a lot simply because it is
#   learning; what the paper calls a stable or unstable policy is what happens after that;
# - one number per run gives a sample per agent that can be tested like the Table II scores.
#
# Two caveats, which the cell after the claims checks. A run whose return is *still climbing* steadily in
# its second half gets a larger value for that trend, although a steady climb is not what anyone means by
# unstable (`detrend=True` measures the spread around a fitted line instead). And the measure scales with
# the return: an agent with twice the returns may swing twice as much in absolute terms.
#
# Both claims are tested as before: one-sided Welch and permutation tests, the larger p-value deciding; a
# claim holds when both of its comparisons (baseline against forward model and against gated) reject at
# α = 0.05 on their raw p-values (the intersection–union test), and the verdict is *supported*, *opposite
# (significant)* or *inconclusive*.

# %%


found = [c for c in claims(runs) if c.environment == ENV] if HAVE else []
print(format_claims(found))
print()
for claim in found:
    print(f"Verdict on '{claim.name}': {verdict_in_words(claim, PAPER_EPISODES)}")

# %% [markdown]
# The figure shows each run's instability against its level over the same second half, and the test returns
# of that half run by run. Then the caveats: the same comparison with `detrend=True`, and with the
# instability divided by the run's mean second-half return (a relative swing; meaningful only where those
# means are clearly positive, which the printout checks).

# %% tags=["hide-input"] mystnb={"image": {"alt": "Half Cheetah stability: each run's instability against its level in the second half, and box plots of each run's test returns there."}}
if HAVE and N >= 4:
    half = N // 2
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(14, 4.2), gridspec_kw={"width_ratios": [1, 2]})
    position, ticks, labels = 0, [], []
    for kind in by_agent:
        tails = [np.asarray(r.records["test_return"][half:N]) for r in by_agent[kind]]
        ax0.scatter([t.mean() for t in tails], [instability(r.records["test_return"][:N]) for r in by_agent[kind]],
                    color=AGENT_COLORS[kind], label=AGENT_LABELS[kind])
        places = position + np.arange(len(tails))
        box = ax1.boxplot(tails, positions=places, widths=0.6, patch_artist=True, showfliers=True,
                          flierprops={"markersize": 2}, medianprops={"color": "k"})
        for patch in box["boxes"]:
            patch.set_facecolor(AGENT_COLORS[kind])
            patch.set_alpha(0.5)
        ticks.append(places.mean())
        labels.append(AGENT_LABELS[kind])
        position += len(tails) + 1
    ax0.set(xlabel=f"mean test return, episodes {half + 1}–{N}", ylabel="instability: std of those test returns",
            title="each run: level and swing in the second half")
    ax0.legend(fontsize=8)
    ax0.grid(alpha=0.3)
    ax1.set_xticks(ticks, labels)
    ax1.set_ylabel("test return")
    ax1.set_title(f"test returns of episodes {half + 1}–{N}, one box per run (seeds in order)")
    ax1.grid(alpha=0.3, axis="y")
    plt.tight_layout()
    plt.show()

    def measure(kind: str, how: str) -> np.ndarray:
        values = []
        for r in by_agent[kind]:
            ret = r.records["test_return"][:N]
            if how == "detrended":
                values.append(instability(ret, detrend=True) if N - half >= 3 else float("nan"))
            elif how == "relative":
                values.append(instability(ret) / abs(np.mean(ret[half:])))
            else:
                values.append(instability(ret))
        return np.array(values)

    others = [k for k in ("forward_model", "gated") if k in by_agent]
    tail_means = {k: np.array([np.mean(r.records["test_return"][half:N]) for r in by_agent[k]]) for k in by_agent}
    by_measure = {}
    for how in ("raw", "detrended", "relative"):
        if "baseline" not in by_agent or not others or how == "detrended" and N - half < 3:
            continue
        base = measure("baseline", how)
        tests = [(o, measure(o, how)) for o in others if len(by_agent[o]) >= 2 and len(base) >= 2]
        if not tests:
            continue
        # raw one-sided p each way, the larger of Welch and permutation (as minimm.analysis.claims does)
        p_more = [max(welch_t_test(base, v).p_value, permutation_test(base, v).p_value) for _, v in tests]
        p_less = [max(welch_t_test(v, base).p_value, permutation_test(v, base).p_value) for _, v in tests]
        word = claim_verdict(p_more, holm(p_less).tolist())
        by_measure[how] = (base.mean(), {o: v.mean() for o, v in tests}, word, max(p_more))
        line = "; ".join(f"baseline {base.mean():.3g} vs {AGENT_LABELS[o]} {v.mean():.3g}: "
                         f"p(baseline swings more) = {pm:.2g}" for (o, v), pm in zip(tests, p_more))
        print(f"instability ({how}): {line} → {word}")
    positive = all((v > 0).all() for v in tail_means.values())
    print("second-half means all positive: the relative swing is meaningful" if positive else
          "some second-half means are 0 or negative: read the relative swing with care (it divides by them)")
    if {"raw", "relative"} <= set(by_measure):
        def said(how: str) -> str:
            base_mean, means, word, p = by_measure[how]
            fewer = [AGENT_LABELS[o] for o, m in means.items() if m < base_mean]
            return (f"on the {how} measure the baseline's {base_mean:.3g} against "
                    + ", ".join(f"{AGENT_LABELS[o]} {m:.3g}" for o, m in means.items())
                    + (f" ({' and '.join(fewer)} swinging less)" if fewer else " (no motivated agent swinging less)")
                    + f", *{word}* (p = {p:.2g})")
        agree = by_measure["raw"][2] == by_measure["relative"][2] and \
            ({o for o, m in by_measure["raw"][1].items() if m < by_measure["raw"][0]}
             == {o for o, m in by_measure["relative"][1].items() if m < by_measure["relative"][0]})
        display(Markdown(
            f"Over episodes {half + 1}–{N}: {said('raw')}; {said('relative')}. "
            + ("The two measures tell the same story." if agree else
               "Which agents look more stable depends on the measure, so a verdict on \"more stable\" depends "
               "on it too; the claim's test above uses the raw measure, the paper's words read literally.")))
else:
    print("not enough episodes for the stability measure yet" if HAVE else "no results yet")

# %% [markdown]
# What to look at. Left: a run up and to the right swings more *and* scores higher; if the baseline's runs
# sit there, its larger instability may be partly the scale caveat, and the relative line of the printout
# says whether the difference survives dividing by the level. Right: the boxes are the raw material of the
# measure; a tall box or long whiskers is a run whose noise-free returns jump from episode to episode. The
# printout repeats the stability comparison three ways (raw p-values, the larger of the Welch and
# permutation p-values, the intersection–union verdict over both comparisons), and the sentence under it
# compares the raw and the relative measure: a verdict that holds on one but not the other rests on trend
# or scale rather than on swing.
#
# **Intrinsic reward in a dense-reward task.** The paper's explanation for the motivated agents' lower
# returns is that "motivation signals could introduce noise into the critic" where the external reward is
# already dense. The records hold, per training episode, the summed intrinsic reward and the external
# return, so we can see how large the intrinsic part of the critic's reward is.

# %%
if HAVE:
    for kind in by_agent:
        intr = np.array([r.records["intrinsic_return"][:N] for r in by_agent[kind]])
        ext = np.array([r.records["train_return"][:N] for r in by_agent[kind]])
        tenth = max(1, N // 10)
        print(f"{AGENT_LABELS[kind]:18s} per training episode: intrinsic {intr[:, :tenth].mean():8.2f} (first tenth) → "
              f"{intr[:, -tenth:].mean():8.2f} (last tenth); external {ext[:, :tenth].mean():8.1f} → {ext[:, -tenth:].mean():8.1f}")
else:
    print("no results yet")

# %% [markdown]
# An intrinsic reward of $\tanh(\cdot) \le 1$ per step can add at most 1,000 to a 1,000-step episode; the
# printout says how much of that the agents collect, early and late, next to the external return. A
# gated agent whose intrinsic reward stays high late in training is the paper's "constant generation of an
# intrinsic reward which fed the critic with a noisy signal".

# %% [markdown]
# ## 17.8 What this budget can and cannot show
#
# The paper's Half Cheetah numbers describe 6,000 episodes; ours stop at the $N$ printed in section 17.3.
# Three facts decide what such a prefix can say about the paper's claims, and the cell below measures them:
# how large a share of the paper's budget it is; whether the agents come in the same order by the
# Table II score (all $N$ episodes) as by their most recent episodes (the last tenth), since a score over a
# prefix still carries the climb from the first episodes; and whether the runs are still climbing at $N$
# (the mean test return of the last quarter of episodes against the quarter before it), since a run that
# still climbs is measured, by the stability measure, partly on its learning.

# %%
if HAVE and N >= 8:
    tenth, quarter = max(1, N // 10), N // 4
    score = {k: np.mean([run_score(r, N) for r in by_agent[k]]) for k in by_agent}
    recent = {k: np.mean([np.mean(r.records["test_return"][N - tenth:N]) for r in by_agent[k]]) for k in by_agent}
    paper_order = sorted((k for k in by_agent if PAPER_TABLE_II[ENV].get(k)), key=lambda k: -PAPER_TABLE_II[ENV][k][0])

    def order(values: dict) -> str:
        return " > ".join(AGENT_LABELS[k] for k in sorted(values, key=lambda k: -values[k]))

    print(f"budget: the first {N:,} of the paper's {PAPER_EPISODES:,} episodes per run ({N / PAPER_EPISODES:.1%})")
    print(f"order by the Table II score (episodes 1-{N}):     {order(score)}")
    print(f"order by the last tenth (episodes {N - tenth + 1}-{N}): {order(recent)}")
    print(f"order in the paper's Table II ({PAPER_EPISODES:,} episodes): " + " > ".join(AGENT_LABELS[k] for k in paper_order))
    climbing = {}
    for kind, members in by_agent.items():
        rises = np.array([np.mean(r.records["test_return"][N - quarter:N]) - np.mean(r.records["test_return"][N - 2 * quarter:N - quarter])
                          for r in members])
        climbing[kind] = int(np.sum(rises > 0))
        print(f"{AGENT_LABELS[kind]:18s} last quarter against the quarter before: {np.mean(rises):+8.1f} on average, "
              f"{climbing[kind]} of {len(members)} runs higher")
    ours = sorted(score, key=lambda k: -score[k])
    same = ours == sorted(recent, key=lambda k: -recent[k])
    against_paper = ("the paper's order" if ours == paper_order else "the reverse of the paper's"
                     if ours == paper_order[::-1] else "neither the paper's order nor its reverse")
    display(Markdown(
        f"On the first {N:,} episodes, {N / PAPER_EPISODES:.0%} of the paper's budget, the order by the Table II "
        f"score ({order(score)}) is {'the' if same else 'not the'} order by the last tenth"
        + ("" if same else f" ({order(recent)})") + f", and {against_paper}. Still climbing at episode {N:,} (a "
        "higher mean test return in the last quarter of these episodes than in the quarter before): "
        + ", ".join(f"{climbing[k]} of {len(m)} {AGENT_LABELS[k]} runs" for k, m in by_agent.items()) + "."))
else:
    print("not enough episodes on disk for this section yet" if HAVE else "no results yet")

# %% [markdown]
# **What it can show.** Whether the agents, trained with the paper's settings on this Half Cheetah, come
# in the paper's order over the same first $N$ episodes, and whether the motivated agents' test returns
# swing less than the baseline's over the second half of those episodes. Both are tested above on five runs
# per agent, and the verdicts carry the budget in their wording; a claim this prefix supports, or shows the
# opposite of, is a statement about the first $N$ episodes. The printout also says how large the intrinsic
# reward is against the dense external one, the paper's explanation for the motivated agents' lower scores.
#
# **What it cannot show.**
#
# - *The paper's numbers at the same episode.* The paper gives its curves only as the plot of Fig. 3c, and
#   its text names no value on them, so this book has no paper value at episode $N$ to put beside ours.
#   Its Table II values are means over all 6,000 episodes, most of them long after the climb; ours are
#   means over the first $N$, which a run still climbing has not finished. And the level is not comparable
#   in any case (section 17.1).
# - *The long-run ordering.* Where the order by the last tenth differs from the order by the score, the
#   ranking is still moving, and the paper's 6,000 episodes may rank the agents differently again.
# - *Stability at a learnt policy.* The paper's reading is that the baseline "did not reach stable policy"
#   while the motivated agents settled. Where most runs are still climbing at $N$, their second half is still
#   learning, and the instability measured on it says how ragged the climb is, not how stable the policy
#   the agent converges to is. The detrended variant of section 17.7 removes a steady climb, not a change
#   of regime.

# %% [markdown]
# ## 17.9 How the verdicts move with the budget
#
# A verdict on a prefix is a statement about that prefix. The cell below tests both claims again on the
# first 500, 1,000, 1,500, 3,000 and 4,500 episodes of every run, as far as the runs reach, and on all $N$
# (`minimm.analysis.claims.claims_by_budget`): a conclusion that holds at every budget is one the shorter
# grid already gave; one that changes says the shorter grid could not have decided it.

# %%
if HAVE and N >= 500:
    budgets = sorted({b for b in (500, 1000, 1500, 3000, 4500) if b <= N} | {N})
    by_budget = claims_by_budget(runs, budgets)
    by_budget = {n: [c for c in found_n if c.environment == ENV] for n, found_n in by_budget.items()}
    display(Markdown("\n".join(f"- {line}" for line in budget_changes(by_budget))))
else:
    print("fewer than 500 episodes on disk: no budgets to compare yet" if HAVE else "no results yet")

# %% [markdown]
# What to look at: the word of each claim along the row of budgets. A word that flips between *inconclusive*
# and a decision near the end of the row is one more budget could still change.

# %% [markdown]
# ## Summary
#
# - The environment itself is replaced (pybullet-envs-gymnasium's `HalfCheetahBulletEnv-v0` for pybullet-gym's
#   `HalfCheetahPyBulletEnv-v0`), so only the ordering of the agents can be compared with the paper; the
#   budget is reduced, and section 17.3 says by how much and what the rest would cost.
# - The forward model and the meta-critic learn from their own replay buffers here, at learning rates
#   $10^{-3}$ and $2\cdot10^{-3}$: ten times those the paper's text gives for Mountain Car and Lunar Lander.
#   The authors' code narrows the step: its Lunar Lander meta-critic and gated agents already run the same
#   $\alpha_{\rm mc} = 2\cdot10^{-3}$ (and $\alpha_{\rm fm} = 2\cdot10^{-4}$), as the settings appendix lists.
# - Stability is measured as the spread of a run's noise-free test returns over its second half, one number
#   per run; its two caveats (trend, scale) are checked by a detrended and a relative variant.
# - Both claims are tested on five runs per agent; the verdicts say what such a test can show, and
#   section 17.8 what a prefix of the paper's 6,000 episodes can show: the order over the same episodes,
#   not the paper's numbers at that episode (its text gives none), nor stability at a learnt policy.
# - Section 17.9 tests both claims again on shorter prefixes of the same runs, so a verdict comes with the
#   budgets at which it already held.

# %% [markdown]
# ## Exercises
#
# Each exercise gives you a function to complete: its body raises `NotImplementedError` until you write
# it. The solution cell after it is hidden in the book and removed from the student notebooks; the check
# cell below it calls your function by name and tests it against `minimm` or a known answer. The checks
# use the first $N$ episodes of every run, so they hold on a grid still training. The cores the paper's
# budget would take are exercise 5 of {doc}`appendix_f_scale`.
#
# ### Exercise 1: the measure on made-up curves [3 points]
#
# Complete `my_instability(returns, fraction, detrend)`: the sample standard deviation of the test returns
# over the last `fraction` of the episodes, or, if `detrend`, that of their residuals from a least-squares
# line (with ddof = 2, since the line has two fitted parameters). The
# check compares it with `minimm.analysis.scores.instability` on three made-up "runs" of 200 episodes: a flat
# return of 1,000 with Gaussian noise of std 50; the same noise on a line climbing from 500 to 1,500; and a
# flat 1,000 that jumps between 700 and 1,300 every ten episodes. Explain the ranking it prints.

# %%
rng = np.random.default_rng(0)
t = np.arange(200)
noise = rng.normal(0, 50, 200)
made_up = {"flat + noise": 1000 + noise, "climbing + noise": 500 + 5 * t + noise,
           "jumping": 1000 + 300 * np.where((t // 10) % 2 == 0, -1, 1)}


def my_instability(returns, fraction: float = 0.5, detrend: bool = False) -> float:
    """Std (ddof = 1) of the last ``fraction`` of ``returns``; if ``detrend``, std (ddof = 2) of its residuals from a line."""
    raise NotImplementedError("Exercise 1: the instability measure of section 17.6")


# %% tags=["solution", "hide-cell"]
def my_instability(returns, fraction: float = 0.5, detrend: bool = False) -> float:
    """Std (ddof = 1) of the last ``fraction`` of ``returns``; if ``detrend``, std (ddof = 2) of its residuals from a line."""
    r = np.asarray(returns, dtype=float)
    tail = r[int(len(r) * (1.0 - fraction)):]
    if detrend:
        x = np.arange(len(tail))
        return float(np.std(tail - np.polyval(np.polyfit(x, tail, 1), x), ddof=2))  # two fitted parameters
    return float(np.std(tail, ddof=1))


# %% tags=["check"]
for name, ret in made_up.items():
    for fraction in (0.5, 0.25, 1.0):
        for detrend in (False, True):
            ours, library = my_instability(ret, fraction, detrend), instability(ret, fraction, detrend)
            assert np.isclose(ours, library, rtol=1e-9), \
                f"{name}, fraction {fraction}, detrend {detrend}: {ours:.3f}, the library says {library:.3f}"
    print(f"{name:18s} instability {my_instability(ret):7.1f}, detrended {my_instability(ret, detrend=True):7.1f}")
assert my_instability(made_up["climbing + noise"]) > 2 * my_instability(made_up["flat + noise"])  # trend inflates it
assert abs(my_instability(made_up["climbing + noise"], detrend=True) - my_instability(made_up["flat + noise"], detrend=True)) < 10
assert my_instability(made_up["jumping"], detrend=True) > 5 * my_instability(made_up["flat + noise"], detrend=True)

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# The climbing run has the same noise as the flat one, yet its raw instability is several times larger:
# over its second half the line alone spans 500 points. Detrending removes the line, and the two become
# equal (about the noise's 50). The jumping run is unstable in the sense the paper means, a policy that
# switches between two behaviours, and stays so under both measures. A measure should be chosen for
# what it has to detect; here the raw one is the paper's claim read literally, the detrended one guards
# against reading a still-learning run as an unstable one.
# :::

# %% [markdown]
# ### Exercise 2: how the window changes the verdict [3 points]
#
# `instability` measures the last half by default (`fraction=0.5`). Complete `window_differences(a, b,
# fractions)`: for two lists of runs' test returns, the difference of the mean instability of `a` minus that
# of `b`, for each window in `fractions`. The check tests it against `instability` on the made-up runs of
# exercise 1 and then compares the baseline against the gated agent over episodes 1 to $N$ with the last
# quarter, half and three quarters. Does the sign of the difference change?

# %%
def window_differences(a: list, b: list, fractions: tuple[float, ...]) -> dict[float, float]:
    """{fraction: mean instability of the runs in a - mean instability of the runs in b}."""
    raise NotImplementedError("Exercise 2: the stability comparison for several windows")


# %% tags=["solution", "hide-cell"]
def window_differences(a: list, b: list, fractions: tuple[float, ...]) -> dict[float, float]:
    """{fraction: mean instability of the runs in a - mean instability of the runs in b}."""
    return {f: float(np.mean([instability(r, fraction=f) for r in a]) - np.mean([instability(r, fraction=f) for r in b]))
            for f in fractions}


# %% tags=["check"]
WINDOWS = (0.25, 0.5, 0.75)
made_up_diff = window_differences([made_up["jumping"], made_up["climbing + noise"]], [made_up["flat + noise"]], WINDOWS)
assert sorted(made_up_diff) == sorted(WINDOWS), "one difference per window"
for f in WINDOWS:
    expected = (instability(made_up["jumping"], f) + instability(made_up["climbing + noise"], f)) / 2 - \
        instability(made_up["flat + noise"], f)
    assert np.isclose(made_up_diff[f], expected), f"window {f}: {made_up_diff[f]:.2f}, expected {expected:.2f}"
if HAVE and N >= 8 and "baseline" in by_agent and "gated" in by_agent:
    per_window = window_differences([r.records["test_return"][:N] for r in by_agent["baseline"]],
                                    [r.records["test_return"][:N] for r in by_agent["gated"]], WINDOWS)
    for f, d in per_window.items():
        print(f"last {f:.0%} of episodes 1-{N}: baseline minus gated instability {d:+8.1f}")
else:
    print("not enough results yet; on the made-up runs:", {f: round(d, 1) for f, d in made_up_diff.items()})

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# A shorter window looks at the most recent behaviour only and is noisier (fewer episodes); a longer one
# reaches back into the learning phase and so grows with the climb that every agent makes. If the sign of
# the difference flips between windows, the claim depends on an arbitrary choice and should not be made
# from these runs; the window should be fixed before the data are seen, as `claims` fixes it at one half.
# :::

# %% [markdown]
# ## Quiz
#
# Questions to answer without running code (the answers are in the instructor's edition).
#
# 1. Why can only the ordering of the agents be compared with the paper on Half Cheetah?
# 2. How is stability measured, and what are its two caveats?
# 3. What can a prefix of the paper's 6,000 episodes show, and what not?

# %% [markdown] tags=["quiz-answers"]
# :::{admonition} Answers
# :class: dropdown
#
# 1. The environment is another implementation of the robot (pybullet-envs-gymnasium's
#    `HalfCheetahBulletEnv-v0`), so its levels of return differ from the paper's.
# 2. The spread of a run's noise-free test returns over its second half, one number per run. A trend inflates
#    it (a climbing run looks unstable) and so does scale (a run at higher returns swings more in absolute
#    terms); the detrended and the relative variants check both.
# 3. The order of the agents over the same episodes; not the paper's numbers at that episode (its text gives
#    none), nor stability at a learnt policy.
# :::
