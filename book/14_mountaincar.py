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
# # 14. Replicating Mountain Car
#
# Chapters 1 to 8 built every piece of the paper's four agents and trained them for a few dozen episodes
# (chapters 9 and 10 placed them among their neighbours, and appendix E trains many at once).
# This chapter is the first of three that put them to the paper's own test: Mountain Car at the paper's
# scale, the four agents of Table I, each run 1,000 training episodes, each training episode followed by a
# noise-free test episode: the paper's ten runs per agent (seeds 0–9), and more seeds of every agent beyond
# the paper's protocol (seeds 10 and up). Every 40 runs are up to 80 million environment steps, far too much
# to train inside a chapter: the grid was trained from the command line with
# `minimm replicate mountaincar`, and its results are committed in `book/results/mountaincar/`. Here we
# load them, draw the paper's Fig. 3a, put our Table II beside the paper's, test each of the paper's claims
# about Mountain Car, and look into the runs for what explains the differences.
#
# **Learning objectives.** After this chapter you can
#
# - list every way this replication departs from the paper, and why each choice was made;
# - run the replication command yourself, and stop and resume it;
# - read a learning curve with a band across runs, and a Table II with confidence intervals;
# - say what ten runs per agent can and cannot show about a claim, with a test behind each verdict;
# - take a Table II number apart into what the runs did: how many reached the goal, how early, how often.

# %% tags=["hide-input"]
import json
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import torch
from IPython.display import Markdown, display
from scipy.stats import norm

import minimm
from minimm.analysis.aggregate import markdown_aggregates
from minimm.analysis.claims import claims, format_claims, verdict_in_words
from minimm.analysis.endpoints import first_success
from minimm.analysis.plots import plot_ablation, plot_curves, plot_each_run, plot_scores
from minimm.analysis.scores import (common_episodes, intrinsic_per_step, markdown_curve_points, markdown_table, run_score,
                                   smooth, table)
from minimm.analysis.statistics import (bootstrap_ci, detectable_difference, welch_against_summary, welch_interval,
                                       welch_t_test)
from minimm.analysis.ablations import ablation_sentence, compare_ablation
from minimm.book import (ablation_findings, ablation_results, book_results, budget, endpoint_findings, fast_mode,
                         key_findings, show_committed_run, show_run_video)
from minimm.cli import main as minimm_cli
from minimm.config import identity_differences
from minimm.kinds import AGENT_KINDS
from minimm.presets import CODE_RATES, preset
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

ENV = "mountaincar"
PAPER_EPISODES = paper.PAPER_EPISODES[ENV]  # the authors' run script: the paper's text states no number




RESULTS = book_results(ENV)
CLAMP = book_results("ablations") / "negative-estimate-clamp" / ENV  # the superseded eq. 5 (section 14.10)
print("results:", RESULTS)
runs = [r for r in load_experiment(RESULTS) if r.episodes]
assert runs, f"{RESULTS} holds no run with episodes: the committed Mountain Car results are missing"
clamp_runs = load_experiment(CLAMP)


def paper_welch(scores: np.ndarray, kind: str) -> float:
    """Two-sided Welch p of our runs' mean against the paper's, from the paper's summary (n, mean, std): the
    paper's mean is itself a mean of ten noisy runs, not a known constant."""
    mean, std = PAPER_TABLE_II[ENV][kind]
    return welch_against_summary(scores, mean, std, PAPER_RUNS[ENV])


def findings_notes() -> list[str]:
    notes = []
    scores = np.array([run_score(r) for r in runs if r.config.agent == "baseline" and r.complete])
    if len(scores) > PAPER_RUNS[ENV]:
        low, high = bootstrap_ci(scores)
        where = "inside" if low <= PAPER_TABLE_II[ENV]["baseline"][0] <= high else "outside"
        notes.append(f"**{len(scores)} baseline runs** score {scores.mean():.1f} [{low:.1f}, {high:.1f}]; the "
                     f"paper's 56.4 is {where} that interval (Welch's test against the paper's summary, "
                     f"p = {paper_welch(scores, 'baseline'):.2g}). The baseline follows the authors' code of 24 "
                     "April – 30 June 2020, so a gap this size says the paper's ten runs and ours are not "
                     "samples of one distribution: Table II was computed otherwise, made with other code or "
                     "other budgets, or from a selection of the runs; chapter 15 tests the explanations.")
    # The paper's hypothesis that motivation helps exploration, measured on its own (section 14.8; chapter 15
    # tests it on seeds 20-29, the only ones trained after its tests were written).
    notes += endpoint_findings(runs)
    n = min(min(r.episodes for r in runs), 100)
    for kind in ("meta_critic", "gated"):
        new = [intrinsic_per_step(r, n) for r in runs if r.config.agent == kind]
        old = [intrinsic_per_step(r, n) for r in clamp_runs if r.config.agent == kind]
        if new and old:
            signed = (" (a signed mean: this agent is paid about +1 and about −1 on similar shares of its "
                      "transitions, chapter 7, so a mean near 0 is not a small reward)") if kind == "meta_critic" else ""
            notes.append(f"**{AGENT_LABELS[kind]}, eq. 5 on negative estimates**: over episodes 1–{n} its intrinsic "
                         f"reward averages {np.mean(new):.3f} per step with the authors' formula{signed}, against "
                         f"{np.mean(old):.3f} in the clamp ablation, which changed two settings at once: a maximal "
                         "surprise for a negative estimate *and* the paper's text learning rates (section 14.10).")
    return notes

# %% tags=["remove-input"]
display(Markdown(key_findings(runs, PAPER_EPISODES, notes=findings_notes())))

# %% [markdown]
# ## 14.1 The setup, and every deviation from the paper
#
# The paper gives its learning rates, $\gamma$, the noise type and the number of runs; "more
# hyper-parameters and further details of learning process can be found in our source codes". The
# replication takes those details from the authors' public 2020 code (github.com/Iskandor/MotivationModels);
# the appendix [Settings and deviations](appendix_settings.md) lists every setting with its source. Where the
# paper's text and that code disagree, or where neither says, we had to choose. Every such point, for
# Mountain Car:
#
# | | paper | the authors' 2020 code | this replication |
# |---|---|---|---|
# | environment | OpenAI Gym's Mountain Car (continuous), version not given | gym's `MountainCarContinuous-v0` | gymnasium 1.4's `MountainCarContinuous-v0` (999 steps), re-implemented in NumPy for a population and checked bit for bit against gymnasium's (chapter 1) |
# | threshold of eq. 5 | printed as $\lvert e - \tilde e\rvert < \sigma$, but the text says σ "has to be exceeded" | $\lvert e - \tilde e\rvert > \sigma$ | $>$ (`threshold="exceeds"`), σ = 0.01 |
# | forward-model and meta-critic agents' rewards | raw $e$ (eq. 3) and raw eq. 5 | $\tanh$ of each | $\tanh$ (`squash_single=True`), so the gated reward is the max of the other two (chapter 8) |
# | eq. 5 when $\tilde e \le 0$ | not discussed | the bracket with $\tilde e$'s own sign, negative: the April–June 2020 code (Mountain Car) paid $\max(\tanh(\cdot), 0) = 0$ as surprise and $\tanh(e)$ through the gate; the July 2020 code's pure surprise agent paid $\tanh(\cdot) \approx -1$ | `negative_estimate="signed"`: the July formula, which gives the gated agent exactly the April code's $\tanh(e)$; the pure meta-critic agent has no Mountain Car code (below), so it takes the July agent's $\approx -1$. The earlier clamp ($\tilde e$ raised to $e_{\min} = 10^{-6}$: a maximal surprise) is kept as an ablation, section 14.10 |
# | $e = 0$ or $\tilde e = 0$ exactly | not discussed | a division by zero: inf or NaN | $e$ and $\lvert\tilde e\rvert$ clamped below at $e_{\min} = 10^{-6}$ inside eq. 5 (`surprise_floor`), never NaN; $\tilde e = +0.0$ counts as positive (the code's $+\infty$, $\tanh$ of it $+1$: the limit from above) and $-0.0$ as negative |
# | the pure meta-critic agent | a Table II column | none: the Mountain Car script has baseline, forward-model and gated agents only | the July 2020 'C' formula, as on Lunar Lander |
# | learning rates of forward model / meta-critic | $10^{-4}$ / $2\cdot10^{-4}$ | $2\cdot10^{-4}$ / $2\cdot10^{-4}$ for every motivated agent | the code's (`CODE_RATES`): a replication reproduces what was run; `--lr-fm 1e-4` gives the text's |
# | intrinsic reward | added to the external one | computed at replay time on each minibatch, with the current models | the same |
# | forward model and meta-critic training | online | online, one transition per step; the meta-critic regresses onto the error before the forward model's step | the same |
# | network sizes, buffer, batch, τ | not given | actor and critic 40-30, forward model and meta-critic 50-30, buffer 10,000, batch 64, τ = 0.001, Xavier init | the same |
# | exploration | Ornstein–Uhlenbeck, parameters not given | $\mu = 0.4$, $\sigma_x = 0.2$, $\kappa = 0.15$ (`noise_theta`), $dt = 0.01$, reset to $\mu$ each episode | the same (note $\mu \ne 0$: a steady push to the right) |
# | time limit | not discussed | terminal: no bootstrap at the 999th step | the same (`bootstrap_truncation=False`) |
# | episodes per run | not stated for Mountain Car | 500 (baseline, 10 April), 1,000 (gated agent from 10 April, baseline from 24 April), 2,000 (forward model, 10 and 24 April); from 24 May read from the command line, not recorded | 1,000 for every agent |
# | what a curve point is | "average cumulative external reward for each episode" | a noise-free test episode after every training episode | the same |
# | how Table II was computed | "average cumulative reward per episode", no more | not in the code | each run's mean test return over its episodes, then mean ± std across runs (section 14.6 tries other readings) |
# | seeds | not given | none set | seeds 0–9 for each agent (the paper's ten), more seeds beyond; every run is reproducible |
# | numerics | not given | PyTorch, float32 | PyTorch 2.13 on CPU, float32, the update compiled with `torch.compile` |
#
# The runs count (10 per agent), the actor's and critic's learning rates ($10^{-4}$ and $2\cdot10^{-4}$),
# $\gamma = 0.99$ and $\epsilon_{\rm fm} = \epsilon_{\rm mc} = 1$ are the paper's. The cell below reads the
# configuration the runs were trained with from their files and checks that it is the library's Mountain Car
# preset, `preset("mountaincar", agent)`, in every field that changes what the run's agent computes
# (`identity_differences`: a baseline's file may name a forward-model rate, which a baseline never reads).

# %%
for r in runs:
    changed = identity_differences(r.config, preset(ENV, r.config.agent, seed=r.config.seed))
    assert not changed, f"{r.config.agent} seed {r.config.seed} differs from the preset: {changed}"
assert {r.config.negative_estimate for r in runs if r.config.agent in ("meta_critic", "gated")} <= {"signed"}
print("learning rates lr_fm / lr_mc: the paper's text", PAPER_TEXT_RATES[ENV], "; the code and these runs",
      CODE_RATES[ENV]["gated"])
c = next((r.config for r in runs if r.config.agent == "gated"), runs[0].config)
print(f"every run is preset({ENV!r}, agent) with its seed; environment {ENV_IDS[ENV]}, "
      f"{make_population_env(ENV, [0]).max_episode_steps} steps per episode")
print(f"threshold={c.threshold!r}, sigma={c.sigma}, squash_single={c.squash_single}, surprise_floor={c.surprise_floor}, "
      f"negative_estimate={c.negative_estimate!r}, bootstrap_truncation={c.bootstrap_truncation}, dtype={c.dtype}")
print(f"actor {c.actor_hidden}, critic {c.critic_hidden}, forward model {c.fm_hidden}, meta-critic {c.mc_hidden}; "
      f"lr actor/critic/fm/mc = {c.lr_actor}/{c.lr_critic}/{c.lr_fm}/{c.lr_mc}")
print(f"noise {c.noise}: mu={c.noise_mu}, sigma={c.noise_sigma}, theta={c.noise_theta}, dt={c.noise_dt}; "
      f"buffer {c.buffer_size}, batch {c.batch_size}, tau {c.tau}, gamma {c.gamma}")

# %% [markdown]
# ## 14.2 The command, live and tiny
#
# The whole grid is one command. `minimm replicate mountaincar` builds the 4 × 10 configurations with the
# preset, deals them to one worker process per core (each a population, appendix E), keeps every run's
# records and a checkpoint beside them (written about once a minute; the records every few seconds), deals
# the unfinished runs anew each time half of a worker's runs have finished, and records the machine and the
# wall time in `experiment.json`. Stopped with Ctrl-C or `kill`, the workers first checkpoint every run;
# after a power cut or `kill -9` the same command redoes at most the minute or so since each run's last
# checkpoint, and continues every run exactly. Then `minimm table DIR` prints Table II with the claims tested, and `minimm plot DIR`
# draws Fig. 3.
#
# Below, the same machinery at toy scale in a temporary folder, through the Python API (`make_grid`,
# `replicate`) and the command line's entry point (`minimm table`). In fast mode: two seeds of each
# agent, two episodes of 200 steps. In full mode: two seeds, three episodes of 300 steps. Neither shows
# learning; they show the command.

# %%
LIVE_RUNS = 2
LIVE_EPISODES = budget(full=3, fast=2)
LIVE_STEPS = budget(full=300, fast=200)  # episodes cut short: the demonstration is of the command
with tempfile.TemporaryDirectory() as tmp:
    grid = make_grid(ENV, runs=LIVE_RUNS, episodes=LIVE_EPISODES, agents=list(AGENT_KINDS), out=tmp,
                     compile=False, max_episode_steps=LIVE_STEPS)
    print(f"{len(grid.configs)} runs, {grid.total_episodes} episodes in all")
    replicate(grid, workers=1, progress=False)
    first = {r.config.agent + str(r.config.seed): r.records for r in load_experiment(tmp)}
    replicate(grid, workers=1, progress=False)  # again: every run is finished, so nothing is trained
    again = {r.config.agent + str(r.config.seed): r.records for r in load_experiment(tmp)}
    assert again == first, "a second replicate of a finished grid must not change any record"
    sessions = json.loads((Path(tmp) / "experiment.json").read_text())["sessions"]
    assert len(sessions) == 1, "a replicate with nothing to do records no session"
    print(f"experiment.json: {len(sessions)} session, {sessions[0]['wall_time_s']:.0f} s")
    assert minimm_cli(["table", tmp]) == 0  # `minimm table DIR`: Table II and the claims

# %% [markdown]
# With two runs per agent and a few episodes each, the table and the claims show the command at work, not
# the agents: whatever the verdicts print, runs this short are no evidence of which agent is better. The
# rest of the chapter reads the real grid.
#
# ## 14.3 What is on disk
#
# The grid was trained on the machine all of the book's results were made on: 2 cores (Intel Xeon), Linux,
# Python 3.11, torch 2.13 on CPU, as `experiment.json` records. Below: the runs of each agent and their
# episodes. `experiment.json` also holds the wall time and speed of each run of
# the command (a *session*), with a note where other work shared the cores; the appendix
# [Settings and deviations](appendix_settings.md) says how to print them
# (`minimm.grid.experiment.format_sessions`).

# %%
by_agent = {k: [r for r in runs if r.config.agent == k] for k in AGENT_KINDS if any(r.config.agent == k for r in runs)}
N = common_episodes(runs)[ENV]
for kind, members in by_agent.items():
    eps = [r.episodes for r in members]
    print(f"{AGENT_LABELS[kind]:18s} {len(members):2d} runs (paper {PAPER_RUNS[ENV]}), episodes {min(eps)}–{max(eps)} "
          f"of {members[0].config.episodes}")
done = sum(r.episodes for r in runs)
target = sum(r.config.episodes for r in runs)
complete = all(r.episodes >= PAPER_EPISODES for r in runs)
print(f"{done:,} of {target:,} episodes on disk; "
      + ("the grid is complete." if complete else
         f"the grid is NOT complete: every comparison below uses the first {N} episodes of every run "
         f"(the common prefix), of the paper's {PAPER_EPISODES}."))
train_steps = sum(int(np.sum(r.records["train_length"])) for r in runs)
test_steps = sum(int(np.sum(r.records["test_length"])) for r in runs)
print(f"agent-steps trained (one update each): {train_steps:,}; test steps (no update): {test_steps:,}")
experiment_file = RESULTS / "experiment.json"
sessions = json.loads(experiment_file.read_text())["sessions"]
print(f"experiment.json: {len(sessions)} sessions of the command, {sum(x['wall_time_s'] for x in sessions) / 3600:.1f} h "
      "of wall time in all")

# %% [markdown]
# ## 14.4 The learning curves (Fig. 3a)
#
# As in the paper, each run's test returns are smoothed with $\tilde r_t = (1-\lambda)\,\tilde r_{t-1} + \lambda\,r_t$,
# $\lambda = 0.01$, from $\tilde r_0 = 0$; the line is the mean over the runs of an agent and the band one standard deviation
# across runs on either side (`minimm.analysis.plots.plot_curves`). The zero start drags the first hundred or so
# episodes towards 0 whatever the agent does (exercise 2). The right panels show each run alone, smoothed
# the same way: a mean curve can hide that runs split into groups.

# %% tags=["hide-input"] mystnb={"image": {"alt": "Mountain Car learning curves, Fig. 3a: the smoothed test return of each agent's mean against the episode, and each run alone in four small panels."}}
fig = plt.figure(figsize=(14, 5.2), layout="constrained")
left, right = fig.subfigures(1, 2, width_ratios=[1.1, 1])
plot_curves(runs, ax=left.subplots())
small = right.subplots(2, 2, sharex=True, sharey=True)
plot_each_run(runs, small.ravel(), AGENT_KINDS, mark_episode=N)
for ax in small[1]:
    ax.set_xlabel("episode")
for ax in small[:, 0]:
    ax.set_ylabel("smoothed test return")
plt.show()

# %% [markdown]
# What to look at. On the left, where each agent's mean curve ends up and how wide its band is: a wide band
# means runs of one agent behaved very differently. On the right, whether the runs of an agent climb
# together or split into runs that climb to near 90 (they reach the goal in almost every test episode)
# and runs that stay near 0 (the "do nothing" trap of chapter 1) or dive towards −100 (pushing hard for the
# whole episode without reaching the goal). The dotted line marks the common prefix that the table and the
# tests use. The paper describes the gated agent's curve as a "steep ascent of an external reward between
# episodes 200 and 400 after which it stabilized"; the table below gives each mean curve at those episodes.

# %%
display(Markdown(markdown_curve_points(runs, (200, 400))))

# %% [markdown]
# ## 14.5 What the gated agent believes
#
# Chapter 12's visual analysis tool on one gated agent: its actor, critic, forward model, meta-critic and
# gated reward on the 20 × 20 grid of Mountain Car's state plane, episode after episode (the panels are
# read as in chapter 12). The snapshots come from a separate run of gated seed 0 with `--snapshot-every 10`,
# committed in `book/results/mountaincar/animation/`: trained alone rather than in the grid's population,
# its float32 trajectory differs in detail from the grid's gated seed 0 (appendix E), so its return is
# printed beside it. The printout also names any setting in which it differs from the grid's preset: a
# snapshot run made with the clamp of section 14.10 shows that ablation's agent, not the grid's. Early,
# middle and late frames, then the whole run.

# %% tags=["hide-input"] mystnb={"image": {"alt": "Snapshot frames of the committed gated Mountain Car run: maps of actor, critic, error, estimate and intrinsic reward over the state grid, early, middle and late."}}
ANIMATION = RESULTS / "animation"  # its README.md has the command that made it
anim = show_committed_run(ANIMATION, ENV, "gated", 0, PAPER_EPISODES)

# %% tags=["nbval-ignore-output"]
# The whole run as a video within 2 MB.
show_run_video(anim, cache=ANIMATION)  # encoded once, kept beside the run

# %% [markdown]
# ## 14.6 Table II
#
# Each run's score is its mean test return over the first $N$ episodes, $N$ being the common prefix (every
# run's 1,000 on this complete grid, as 14.3 prints); per agent, the mean ± standard deviation of the scores across runs, as
# the paper reports, and a 95 % bootstrap interval of the mean, which the paper does not give. The paper's
# values are printed beside ours.

# %%
display(Markdown(markdown_table(runs)))

# %% tags=["hide-input"] mystnb={"image": {"alt": "Table II for Mountain Car as a plot: each run's score, each agent's mean with its 95 % bootstrap interval, and the paper's mean and standard deviation."}}
stats = table(runs)  # also read by the cells below
fig, ax = plt.subplots(figsize=(8, 4.2))
plot_scores(runs, ax=ax)
ax.legend(fontsize=8, loc="lower right")
plt.show()

# %% [markdown]
# What to look at: the open squares are the paper's means with their ± one standard deviation; the filled
# dots our means with a 95 % interval *of the mean*, and the faint dots our single runs. Compare two things:
# the level (are our scores as high as the paper's?) and the spread of the single runs (the paper's
# standard deviations, 6.2 to 16.6, say its ten runs of an agent scored within a few tens of points of each
# other).
#
# **How was Table II computed?** The paper says "average cumulative reward per episode" and nothing more.
# Our reading (the mean test return over all episodes) is the most likely, but not the only one. The cell
# below computes three others on the same runs: the mean *training* return (episodes with exploration
# noise), the mean test return over the last tenth of the episodes (the level reached), and the mean of the
# smoothed curve. A reading under which our ordering of the agents changes would be a warning that the
# comparison hinges on the definition.

# %%
def readings(run, n: int) -> dict[str, float]:
    test = np.asarray(run.records["test_return"][:n])
    train = np.asarray(run.records["train_return"][:n])
    return {"test, all episodes (ours)": test.mean(), "training returns": train.mean(),
            "test, last tenth": test[-max(1, n // 10):].mean(), "smoothed curve": smooth(test).mean()}


names = list(readings(runs[0], N))
rows = [f"| reading (episodes 1-{N}) | " + " | ".join(AGENT_LABELS[k] for k in by_agent) + " |",
        "|---|" + "---:|" * len(by_agent)]
for name in names:
    cells = []
    for kind in by_agent:
        values = np.array([readings(r, N)[name] for r in by_agent[kind]])
        cells.append(f"{values.mean():.1f} ± {values.std(ddof=1) if len(values) > 1 else float('nan'):.1f}")
    rows.append(f"| {name} | " + " | ".join(cells) + " |")
rows.append("| paper (Table II) | " + " | ".join(f"{PAPER_TABLE_II[ENV][k][0]:.1f} ± {PAPER_TABLE_II[ENV][k][1]:.1f}"
                                              for k in by_agent) + " |")
display(Markdown("\n".join(rows)))
for name in names:
    means = {k: np.mean([readings(r, N)[name] for r in by_agent[k]]) for k in by_agent}
    print(f"highest mean under '{name}': {AGENT_LABELS[max(means, key=means.get)]}")

# %% [markdown]
# ## 14.7 The paper's claims
#
# The paper's one claim about Mountain Car is that the gated agent "was the best of all". Each comparison
# (gated against each other agent) is a one-sided test on the run scores: Welch's t-test and a permutation
# test, the larger p-value deciding (`minimm.analysis.claims.claims`, built on `minimm.analysis.statistics`,
# whose docstrings give each test's formula). The claim holds only if all three comparisons do, each at
# α = 0.05 on its raw p-value: an intersection–union test, which needs no correction for the three
# ({doc}`13_compare_agents`). The verdict is one of three words: *supported*, *opposite (significant)* or
# *inconclusive*. The Holm-adjusted p-values printed beside are for reading one comparison on its own.

# %%
found = [c for c in claims(runs) if c.environment == ENV]
print(format_claims(found))

# %% [markdown]
# A test that does not reject says only that the difference could be chance *at this many runs*. How large a
# difference could these runs have detected? With the spreads measured here, the cell below gives, for each
# comparison, the difference with its 95 % interval and the smallest true difference that a one-sided test
# at α = 0.05 would detect four times out of five (normal approximation, so a little optimistic), then
# says in words what the runs show, and the two aggregates of the RL evaluation literature: the
# interquartile mean and the probability that a run beats a baseline run ({doc}`13_compare_agents`).

# %%
groups = {k: np.array([run_score(r, N) for r in members]) for k, members in by_agent.items()}
for claim in found:
    for k in claim.comparisons:
        if k.welch is not None:
            assert np.isclose(k.detectable, detectable_difference(groups[k.subject], groups[k.other], claim.alpha))
            print(f"{k.subject} vs {k.other}: difference {k.difference:+.1f} [95 % CI {k.ci_low:.1f}, {k.ci_high:.1f}]; "
                  f"detectable (80 % power) from about {k.detectable:.0f} points → {k.verdict}")
    print()
    print(f"Verdict on '{claim.name}': {verdict_in_words(claim, PAPER_EPISODES)}")
display(Markdown(markdown_aggregates({k: v for k, v in groups.items()}, "baseline", labels=AGENT_LABELS)))

# %% [markdown]
# ## 14.8 What is behind the numbers
#
# A Mountain Car test return is easy to take apart. Every step costs $0.1\,a^2$ and reaching the flag pays
# 100 and ends the episode, so a test episode that ends before the 999th step reached the goal. Any
# other episode's return is $-0.1 \sum_t a_t^2$, from which we get the actor's mean squared action. We sort
# every test episode into three kinds: **goal**; **idle**, no goal and a mean squared action under 0.1 (the
# actor barely pushes: the "do nothing" trap); **pushing**, no goal although the actor pushes (mean squared
# action of 0.1 or more). The figure shows, for every run, the share of its first $N$ test episodes of each
# kind.

# %% tags=["hide-input"] mystnb={"image": {"alt": "Every Mountain Car run's test episodes by outcome, one stacked bar per run, seeds in order, grouped by agent."}}
LIMIT = make_population_env(ENV, [0]).max_episode_steps  # 999: an episode shorter than this reached the goal


def kinds_of(run, n: int) -> dict[str, np.ndarray]:
    returns = np.asarray(run.records["test_return"][:n])
    lengths = np.asarray(run.records["test_length"][:n])
    goal = lengths < (run.config.max_episode_steps or LIMIT)
    mean_sq_action = -returns / (0.1 * lengths)
    return {"goal": goal, "idle": ~goal & (mean_sq_action < 0.1), "pushing": ~goal & (mean_sq_action >= 0.1)}


kind_colors = {"goal": "tab:green", "idle": "0.75", "pushing": "tab:red"}
fig, ax = plt.subplots(figsize=(13, 3.8))
x, ticks, labels = 0, [], []
for kind in by_agent:
    start = x
    for r in by_agent[kind]:
        bottom = 0.0
        for name, mask in kinds_of(r, N).items():
            ax.bar(x, mask.mean(), bottom=bottom, color=kind_colors[name], width=0.8,
                   label=name if x == 0 else None)
            bottom += mask.mean()
        x += 1
    ticks.append((start + x - 1) / 2)
    labels.append(AGENT_LABELS[kind])
    x += 1  # a gap between agents
ax.set_xticks(ticks, labels)
ax.set_ylabel(f"share of test episodes 1–{N}")
ax.set_title("every run's test episodes by outcome (one bar per run, seeds in order)")
ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
plt.tight_layout()
plt.show()

# %% [markdown]
# What to look at: how many bars of each agent are mostly green, and how many have no green at all. A run's
# score is almost a count of its green episodes: a goal episode is worth 100 minus its pushing (the
# printout gives the mean), an idle one about 0, a pushing one down to −100. The printout counts, per agent, the runs that ever reached the goal, when they first
# did, the share of goal episodes, and how closely the share of goal episodes alone predicts a run's score.

# %%
shares, scores_all = [], []
for kind in by_agent:
    members = by_agent[kind]
    table_kinds = [kinds_of(r, N) for r in members]
    reached = [t["goal"].any() for t in table_kinds]
    first = [int(np.argmax(t["goal"])) + 1 for t in table_kinds if t["goal"].any()]
    late_goal = [t["goal"][-max(1, N // 10):].mean() for t in table_kinds]
    share = {name: np.mean([t[name].mean() for t in table_kinds]) for name in kind_colors}
    print(f"{AGENT_LABELS[kind]:18s} reached the goal in {sum(reached)} of {len(members)} runs"
          + (f", first at episode {min(first)}–{max(first)} (median {int(np.median(first))})" if first else "")
          + f"; goal in {share['goal']:.0%} of test episodes, idle {share['idle']:.0%}, pushing {share['pushing']:.0%}; "
          f"runs reaching the goal in most of their last {max(1, N // 10)} episodes: {sum(g > 0.5 for g in late_goal)}")
    goal_returns = np.concatenate([np.asarray(r.records["test_return"][:N])[t["goal"]] for r, t in zip(members, table_kinds)])
    if len(goal_returns):
        print(f"{'':18s} mean return of its goal episodes {goal_returns.mean():.1f}")
    shares += [t["goal"].mean() for t in table_kinds]
    scores_all += [run_score(r, N) for r in members]
r_corr = np.corrcoef(shares, scores_all)[0, 1] if np.std(shares) > 0 else float("nan")
print(f"\ncorrelation across all {len(shares)} runs between a run's share of goal episodes and its score: {r_corr:.2f}")
never = {k: sum(not kinds_of(r, N)["goal"].any() for r in members) for k, members in by_agent.items()}
paper_best = max(PAPER_TABLE_II[ENV], key=lambda k: PAPER_TABLE_II[ENV][k][0])
our_best = max(by_agent, key=lambda k: stats[(ENV, k)]["mean"])
print("runs that never reached the goal in episodes 1-" + str(N) + ": "
      + ", ".join(f"{AGENT_LABELS[k]} {v}" for k, v in never.items()))
print(f"highest Table II mean: ours {AGENT_LABELS[our_best]}, the paper's {AGENT_LABELS[paper_best]}")

# %% [markdown]
# **What we think explains the differences.** We read them from the printout above, not the other way round;
# the cell writes them out.

# %%
paper_sd = [PAPER_TABLE_II[ENV][k][1] for k in by_agent]
best_by_reading = {name: max(by_agent, key=lambda k: np.mean([readings(r, N)[name] for r in by_agent[k]]))
                   for name in names}
reached_late = {k: [r for r in members if kinds_of(r, N)["goal"].any()] for k, members in by_agent.items()}
first_goal = {k: [int(np.argmax(kinds_of(r, N)["goal"])) + 1 for r in v] for k, v in reached_late.items()}
explained = [
    f"- *The level.* The paper's standard deviations ({min(paper_sd)} to {max(paper_sd)}) leave little room for "
    "runs that never reach the goal: a run stuck at 0 for 1,000 episodes would add a score of about 0 to a "
    f"mean of {min(PAPER_TABLE_II[ENV][k][0] for k in by_agent):.0f}–{max(PAPER_TABLE_II[ENV][k][0] for k in by_agent):.0f} "
    "and blow up the spread. Our runs that never reached the goal: "
    + ", ".join(f"{AGENT_LABELS[k]} {v} of {len(by_agent[k])}" for k, v in never.items())
    + "; those that did first reached it at a median episode of "
    + ", ".join(f"{int(np.median(first_goal[k]))} ({AGENT_LABELS[k]})" for k in by_agent if first_goal[k])
    + f". Across all {len(shares)} runs a run's share of goal episodes and its score correlate at {r_corr:.2f}: "
    "a Mountain Car score is mostly a count of goal episodes.",
    *(f"- {sentence}" for sentence in endpoint_findings(runs)),
    "- *The ordering.* Whether an agent wins Table II here is decided by how many of its runs escape the "
    "\"do nothing\" trap and how early. Intrinsic motivation makes the actor keep pushing (the **pushing** "
    "share), the price of exploration, which a mean over all episodes charges in full. Under the four readings "
    "of section 14.6 the highest mean goes to "
    + ("the same agent every time, the " + AGENT_LABELS[next(iter(best_by_reading.values()))]
       if len(set(best_by_reading.values())) == 1 else
       ", ".join(f"the {AGENT_LABELS[k]} ({name})" for name, k in best_by_reading.items()))
    + f"; the paper's highest is the {AGENT_LABELS[paper_best]}.",
    "- *What we cannot check.* The 2020 code set no seeds, ran on an older gym, and the paper does not say how "
    "Table II was computed. The paper's ten unseeded runs and ours are two samples; with spreads as wide as "
    "ours, two samples of ten can differ a lot. Section 14.9 asks that question with the later seeds.",
]
display(Markdown("\n".join(explained)))

# %% [markdown]
# ## 14.9 The paper's ten seeds, and the seeds after them
#
# The paper ran ten runs per agent; the grid holds more seeds of every agent (seeds 10 and up), trained
# with the same command and the same code. If seeds 10 and up scored like seeds 0–9, the gap to the paper
# is not a bad draw of ten seeds. The cell compares the two sets of each agent (two-sided Welch test) and
# sets the paper's mean beside the interval of all of them, with Welch's test from the paper's summary.

# %%
for kind, members in by_agent.items():
    done = [r for r in members if r.complete]
    first = np.array([run_score(r) for r in done if r.config.seed < PAPER_RUNS[ENV]])
    later = np.array([run_score(r) for r in done if r.config.seed >= PAPER_RUNS[ENV]])
    line = f"{AGENT_LABELS[kind]:18s} seeds 0-9: {first.mean():5.1f} ± {first.std(ddof=1):4.1f}"
    if len(later) >= 2:
        same = welch_t_test(first, later, alternative="two-sided")
        every = np.concatenate([first, later])
        low, high = bootstrap_ci(every)
        line += (f"; seeds 10+: {later.mean():5.1f} ± {later.std(ddof=1):4.1f} ({len(later)} runs; the two sets, "
                 f"Welch p = {same.p_value:.2f}); all {len(every)}: [{low:.1f}, {high:.1f}], the paper's "
                 f"{PAPER_TABLE_II[ENV][kind][0]}: Welch p = {paper_welch(every, kind):.2g}")
    print(line)

# %% [markdown]
# What to look at: the first Welch p-value says whether the later seeds could come from the same
# distribution as the first ten (a large p: nothing tells them apart); the last whether the paper's mean is
# a plausible mean for runs like ours. Chapter {doc}`15 <15_mountaincar_gap>` takes the gap apart: the
# hypotheses the authors' repository suggests, each tested with a grid, and what a run's life is made of.
#
# ## 14.10 The ablation: a maximal surprise for a negative estimate, and other learning rates
#
# An earlier version of this replication raised a negative estimate $\tilde e$ to $e_{\min} = 10^{-6}$ inside eq. 5
# (`negative_estimate="clamp"`), which pays a maximal surprise, $\tanh \approx +1$, exactly where the authors'
# code paid the gated agent $\tanh(e)$ and its pure surprise agent $-1$ (chapter 7). Its meta-critic and gated
# runs, ten of each, are kept in `book/results/ablations/negative-estimate-clamp/mountaincar/`. They also ran
# the paper's text learning rates ($10^{-4}$ / $2\cdot10^{-4}$ for forward model and meta-critic, the code's
# being $2\cdot10^{-4}$ / $2\cdot10^{-4}$). The ablation changes **two settings at once**, the policy for a
# negative estimate *and* the learning rates, so what differs below is the effect of both together and
# cannot be credited to either alone. It shows how much such settings can change the signal and the score.

# %% tags=["hide-input"] mystnb={"image": {"alt": "The clamp ablation on Mountain Car: learning curves and scores of the authors' formula beside the clamp."}}
n_abl = min([r.episodes for r in runs if r.config.agent in ("meta_critic", "gated")] + [1000])
early = min(n_abl, 100)
fig, axes = plt.subplots(1, 2, figsize=(13, 4.2), layout="constrained")
plot_ablation(runs, clamp_runs, axes, label="authors' formula (signed)", ablation_label="clamp (ablation)")
plt.show()
for kind in ("meta_critic", "gated"):
    new = [r for r in runs if r.config.agent == kind]
    old = [r for r in clamp_runs if r.config.agent == kind]
    if new and old:
        print(f"{AGENT_LABELS[kind]:18s} intrinsic reward per step, episodes 1-{early}: signed "
              f"{np.mean([intrinsic_per_step(r, early) for r in new]):.3f}, clamp {np.mean([intrinsic_per_step(r, early) for r in old]):.3f}; "
              f"score over episodes 1-{n_abl}: signed {np.mean([run_score(r, n_abl) for r in new]):.1f} "
              f"({len(new)} runs), clamp {np.mean([run_score(r, n_abl) for r in old]):.1f} ({len(old)} runs)")
display(Markdown(markdown_table([r for r in clamp_runs])))

ablation = [ablation_sentence(compare_ablation([r for r in runs if r.complete], clamp_runs, kind, episodes=n_abl),
                               label=AGENT_LABELS[kind])
            for kind in ("meta_critic", "gated")]
display(Markdown("\n".join(f"- {line}" for line in ablation) + "\n\nThe ablation changes the policy for a negative "
                 "estimate and the learning rates together: which of the two, or both, makes a difference is not "
                 "measured here; section 14.11 changes one setting at a time."))

# %% [markdown]
# What to look at: on the right, how much intrinsic reward each version paid per step in the first hundred
# episodes (log axis): the clamp's maximal surprise on every negative estimate pays far more than the
# authors' formula, which pays the gated agent only $\tanh(e)$ there (and the pure agent a negative reward).
# On the left, whether that extra signal bought or cost external return, at the budget both versions
# reach. The table is the ablation's own Table II over its full 1,000 episodes.

# %% [markdown]
# ## 14.11 Ablations one setting at a time
#
# Each folder of `book/results/ablations/` whose name is not the clamp's changes the Mountain Car preset
# in a single setting and keeps every other, the code's learning rates included, ten seeds × 1,000
# episodes (the commands are in that folder's `README.md`): the clamp policy alone, the pure surprise the
# Mountain Car code computes (0 where the estimate is not positive), the threshold σ of eq. 5, and the OU
# mean μ = 0 instead of 0.4. The cell compares each committed, finished folder's runs with the preset's
# runs of the same agent (all seeds) on the score of Table II, by a two-sided Welch test: there is no
# claimed direction. Each line names the settings it changed, read from the runs' own configurations, so a
# folder that changed more than one says so.

# %%
for line in ablation_findings(runs, ENV, skip=("negative-estimate-clamp",)):
    display(Markdown(f"- {line}"))
CLAMP_ALONE = book_results("ablations") / "clamp-code-rates" / ENV
alone = [r for r in load_experiment(CLAMP_ALONE) if r.complete] if CLAMP_ALONE.is_dir() else []
spreads = []
for kind in ("meta_critic", "gated"):
    groups = {"the preset": [r for r in runs if r.complete and r.config.agent == kind],
              "the clamp alone": [r for r in alone if r.config.agent == kind],
              "the clamp with the text rates (section 14.10)": [r for r in clamp_runs if r.config.agent == kind]}
    if all(len(g) >= 2 for g in groups.values()):
        spreads.append(f"{AGENT_LABELS[kind]}: " + ", ".join(
            f"{name} {np.std([run_score(r) for r in g], ddof=1):.1f} ({len(g)} runs)" for name, g in groups.items()))
if spreads:
    display(Markdown("Which of the two settings of section 14.10 goes with the spread: the standard deviation of "
                     "the run scores, " + "; ".join(spreads) + "."))

# %% [markdown]
# What to look at: the word, then the interval. *Inconclusive* says only that a change smaller than the
# detectable difference the line prints could not be seen with the runs it compares; a Mountain Car
# score is mostly whether a run found the goal, and the last clause of each line counts those runs.

# %% [markdown]
# ## Summary
#
# - The replication runs what the authors' 2020 code ran, and the paper's values where the code is silent;
#   the table of section 14.1 lists every choice: the threshold direction of eq. 5, the $\tanh$ on the single
#   signals, eq. 5 on negative estimates and the code's learning rates first among them.
# - `minimm replicate mountaincar` trains the grid resumably; `minimm table` and `minimm plot` give Table II
#   with intervals, the claims tested and Fig. 3.
# - Each claim gets a one-sided test on one score per run and one of three words: *supported*, *opposite
#   (significant)*, *inconclusive*. Only differences of the size printed in section 14.7 can be detected.
# - A Mountain Car score is mostly the share of test episodes that reach the goal; the runs of one agent
#   split into those that find it and those that do not, and that split explains the spread.
# - More seeds of every agent say whether our low scores are a draw of seeds (section 14.9; chapter 15 takes
#   the gap apart); the clamp ablation shows what paying a maximal surprise for a negative estimate *and*
#   running the paper's text learning rates do together (section 14.10): two settings at once. Section 14.11
#   gives each committed one-setting ablation its verdict against the preset, the settings read from the runs.
# - The exploration endpoint, the share of runs that ever reach the goal and how soon, is the paper's own
#   hypothesis measured on its own; the Key findings box at the top states it with its tests.

# %% tags=["remove-input"]
(gated_best,) = [c for c in claims(runs) if c.environment == ENV]
levels = {agent: s for (env, agent), s in table(runs).items() if env == ENV}
above = sum(PAPER_TABLE_II[ENV][agent][0] > s["ci_high"] for agent, s in levels.items())
one_setting = ablation_results(runs, ENV, skip=("negative-estimate-clamp",))
words = {w: sum(r.verdict == w for _, r in one_setting) for w in dict.fromkeys(r.verdict for _, r in one_setting)}
display(Markdown("\n".join([
    "**What the chapter finds.**",
    "",
    f"- *{gated_best.name[0].upper() + gated_best.name[1:]}*: *{gated_best.verdict}* (intersection–union "
    f"p = {gated_best.p_value:.2g}, section 14.7).",
    f"- *The level*: the paper's Table II mean lies above our 95 % interval for {above} of {len(levels)} agents.",
    *(f"- {sentence}" for sentence in endpoint_findings(runs)),
    f"- *One setting at a time* (section 14.11): " + ", ".join(f"{n} *{w}*" for w, n in words.items())
    + f" of {len(one_setting)} comparisons with the preset.",
])))

# %% [markdown]
# ## Exercises
#
# Each exercise gives you a function to complete: its body raises `NotImplementedError` until you write
# it. The solution cell after it is hidden in the book and removed from the student notebooks; the check
# cell below it calls your function by name and tests it against `minimm` or a known answer. The checks
# use the first $N$ episodes of every run (the common prefix), so they hold on any grid, finished or not.
#
# ### Exercise 1: Table II by hand [3 points]
#
# Complete `mean_and_std(members, n)`: from the records alone (`run.records["test_return"]`), each run's
# score over its first `n` episodes, then the mean and the standard deviation of those scores. The check
# compares it, agent by agent, with `minimm.analysis.scores.table`.

# %%
def mean_and_std(members: list, n: int) -> tuple[float, float]:
    """(mean, sample standard deviation) over runs of the runs' mean test return over episodes 1..n."""
    raise NotImplementedError("Exercise 1: one agent's row of Table II from the records")


# %% tags=["solution", "hide-cell"]
def mean_and_std(members: list, n: int) -> tuple[float, float]:
    """(mean, sample standard deviation) over runs of the runs' mean test return over episodes 1..n."""
    scores = [float(np.mean(r.records["test_return"][:n])) for r in members]
    mean = sum(scores) / len(scores)
    std = (sum((s - mean) ** 2 for s in scores) / (len(scores) - 1)) ** 0.5
    return mean, std


# %% tags=["check"]
for kind, members in by_agent.items():
    mean, std = mean_and_std(members, N)
    print(f"{AGENT_LABELS[kind]:18s} {mean:7.2f} ± {std:.2f}  (table: {stats[(ENV, kind)]['mean']:7.2f} ± "
          f"{stats[(ENV, kind)]['std']:.2f})")
    assert np.isclose(mean, stats[(ENV, kind)]["mean"]), f"{kind}: the mean differs from minimm.analysis.scores.table"
    assert np.isclose(std, stats[(ENV, kind)]["std"]), f"{kind}: the spread differs from minimm.analysis.scores.table"

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# A score is the plain mean of a run's test returns over the common prefix, and the table's spread is the
# sample standard deviation (ddof = 1) of the runs' scores, as the paper's ± most likely is. Nothing is
# smoothed: the smoothing of Fig. 3 is for the curves only.
# :::

# %% [markdown]
# ### Exercise 2: the cost of starting the smoothing at zero [3 points]
#
# The paper smooths from $\tilde r_0 = 0$. For a run that scores a constant $c$ from the first episode,
# $\tilde r_t = c\,(1 - (1-\lambda)^t)$. The functions of this exercise call $\lambda$ `alpha`, because the
# library's `minimm.analysis.scores.smooth(values, alpha)`, which the checks compare with, names it so; in the text
# $\alpha$ alone is the level of a test, as in Exercise 3. (a) Complete `episodes_to_within(fraction, alpha)`: the first
# episode $t$ at which that curve is within `fraction` of $c$. (b) Complete `smooth_from_first(returns,
# alpha)`: the same filter started at $\tilde r_0 = r_1$ instead of 0. The checks compare (a) with
# `minimm.analysis.scores.smooth` on constant runs and (b) with the filter's recursion; then they compare both
# starts on the gated runs at episode 100 (or $N$, if fewer are on disk).

# %%
def episodes_to_within(fraction: float, alpha: float = 0.01) -> int:
    """The first t >= 1 with c·(1 - (1 - alpha)^t) >= (1 - fraction)·c."""
    raise NotImplementedError("Exercise 2a: how long the zero start is felt")


def smooth_from_first(returns, alpha: float = 0.01) -> np.ndarray:
    """r̃_t = (1 - alpha)·r̃_{t-1} + alpha·r_t for t = 1..T, started at r̃_0 = r_1."""
    raise NotImplementedError("Exercise 2b: the paper's filter started at the first return")


# %% tags=["solution", "hide-cell"]
def episodes_to_within(fraction: float, alpha: float = 0.01) -> int:
    """The first t >= 1 with c·(1 - (1 - alpha)^t) >= (1 - fraction)·c."""
    return max(1, int(np.ceil(np.log(fraction) / np.log(1 - alpha) - 1e-12)))  # (1 - alpha)^t <= fraction


def smooth_from_first(returns, alpha: float = 0.01) -> np.ndarray:
    """r̃_t = (1 - alpha)·r̃_{t-1} + alpha·r_t for t = 1..T, started at r̃_0 = r_1."""
    r = np.asarray(returns, dtype=float)
    return r[0] + smooth(r - r[0], alpha)  # the filter is linear


# %% tags=["check"]
for fraction, alpha in ((0.05, 0.01), (0.5, 0.01), (0.05, 0.05), (0.01, 0.1)):
    constant = smooth(np.full(2000, 90.0), alpha)
    expected = int(np.argmax(constant >= (1 - fraction) * 90.0 - 1e-9)) + 1
    got = episodes_to_within(fraction, alpha)
    assert got == expected, f"fraction {fraction}, alpha {alpha}: smooth() first gets within it at episode {expected}, not {got}"
print(f"within 5 % of c after {episodes_to_within(0.05)} episodes")
made_up = np.random.default_rng(0).normal(50, 30, 300)
from_first = np.asarray(smooth_from_first(made_up))
assert from_first.shape == made_up.shape
assert np.isclose(from_first[0], 0.99 * made_up[0] + 0.01 * made_up[0]), "r̃_1 = 0.99·r_1 + 0.01·r_1 from r̃_0 = r_1"
assert np.allclose(from_first[1:], 0.99 * from_first[:-1] + 0.01 * made_up[1:]), "not the recursion r̃_t = 0.99 r̃_(t-1) + 0.01 r_t"
assert np.allclose(smooth_from_first(np.full(50, 90.0)), 90.0), "from the first return a constant run stays constant"
at = min(100, N)
for r in by_agent.get("gated", [])[:3]:
    ret = np.asarray(r.records["test_return"][:at])
    print(f"gated seed {r.config.seed}: at episode {at} from 0: {smooth(ret)[-1]:6.1f}, "
          f"from r_1: {smooth_from_first(ret)[-1]:6.1f}")

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# $(1 - \lambda)^t \le$ `fraction` gives $t \ge \ln(\text{fraction}) / \ln(1 - \lambda)$: with $\lambda = 0.01$ the
# filter needs 299 episodes to come within 5 % of a constant. In the first few hundred episodes of Fig. 3
# the curves are therefore lower than the returns were; started from the first return (by linearity, $r_1$
# plus the zero-started filter of $r_t - r_1$) the early curve follows the returns instead. The paper's
# curves and ours share the zero start, so they compare like with like.
# :::

# %% [markdown]
# ### Exercise 3: how many runs? [4 points]
#
# Complete `runs_needed(sd_a, sd_b, difference, alpha, power)`: the smallest number of runs per agent at
# which a one-sided test at level `alpha` detects `difference` with probability `power`, for two agents
# whose runs spread as `sd_a` and `sd_b` (the normal approximation of `minimm.analysis.statistics.detectable_difference`).
# The check tests it against `detectable_difference`, then applies it to the Mountain Car comparison with
# the smallest observed difference in favour of the gated agent (or the largest against it), at the
# claim's level α (each comparison of an intersection–union test is tested at α), for the *paper's*
# difference between those two agents.

# %%
def runs_needed(sd_a: float, sd_b: float, difference: float, alpha: float, power: float = 0.8) -> int:
    """The least n with (z_(1-alpha) + z_power)·sqrt((sd_a² + sd_b²) / n) <= |difference|."""
    raise NotImplementedError("Exercise 3: runs per agent for a given power")


# %% tags=["solution", "hide-cell"]
def runs_needed(sd_a: float, sd_b: float, difference: float, alpha: float, power: float = 0.8) -> int:
    """The least n with (z_(1-alpha) + z_power)·sqrt((sd_a² + sd_b²) / n) <= |difference|."""
    z = norm.ppf(1 - alpha) + norm.ppf(power)
    return int(np.ceil(z**2 * (sd_a**2 + sd_b**2) / difference**2 - 1e-9))


# %% tags=["check"]
def spread_exactly(n: int, sd: float, seed: int) -> np.ndarray:
    """n made-up scores whose sample standard deviation is exactly sd."""
    x = np.random.default_rng(seed).normal(size=n)
    return (x - x.mean()) / x.std(ddof=1) * sd


for sd_a, sd_b, gap, alpha in ((20.0, 30.0, 15.0, 0.05 / 3), (5.0, 5.0, 4.0, 0.05), (40.0, 10.0, -25.0, 0.01)):
    n = runs_needed(sd_a, sd_b, gap, alpha)
    assert detectable_difference(spread_exactly(n, sd_a, 0), spread_exactly(n, sd_b, 1), alpha) <= abs(gap) + 1e-9, \
        f"with runs_needed = {n} runs the detectable difference must be at most {abs(gap)}"
    if n > 2:
        assert detectable_difference(spread_exactly(n - 1, sd_a, 0), spread_exactly(n - 1, sd_b, 1), alpha) > abs(gap), \
            f"{n - 1} runs already detect {abs(gap)}: runs_needed must be the smallest such number"
if found and found[0].comparisons:
    claim = found[0]
    worst = min(claim.comparisons, key=lambda k: k.difference)
    if worst.subject in groups and worst.other in groups and min(len(groups[worst.subject]), len(groups[worst.other])) >= 2:
        a, b = groups[worst.subject], groups[worst.other]
        paper_gap = PAPER_TABLE_II[ENV][worst.subject][0] - PAPER_TABLE_II[ENV][worst.other][0]
        n_needed = runs_needed(a.std(ddof=1), b.std(ddof=1), paper_gap, claim.alpha)
        print(f"{worst.subject} vs {worst.other}: paper's difference {paper_gap:.1f}, our spreads {a.std(ddof=1):.1f} "
              f"and {b.std(ddof=1):.1f} (episodes 1-{N}) → about {n_needed} runs per agent")
        for other in ("baseline", "forward_model", "meta_critic"):
            sd_g, sd_o = PAPER_TABLE_II[ENV]["gated"][1], PAPER_TABLE_II[ENV][other][1]
            gap = PAPER_TABLE_II[ENV]["gated"][0] - PAPER_TABLE_II[ENV][other][0]
            print(f"paper's spreads, gated vs {other}: {runs_needed(sd_g, sd_o, gap, claim.alpha)} runs detect "
                  f"the paper's difference of {gap:.1f} (the paper ran {PAPER_RUNS[ENV]})")

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# The runs needed grow with the square of the spread over the difference: $n_a = n_b \approx (z_{1-\alpha} +
# z_{0.8})^2 (s_a^2 + s_b^2) / \delta^2$, for a difference $\delta$ at level $\alpha$. The paper's differences between the gated agent and the others are
# 14 to 27 points (Table II); the printout says how many runs our spreads would need for one of them, and
# how many the paper's own spreads would need. The paper's small standard deviations are what made its ten
# runs look decisive; whether runs of these agents really are that alike is what a replication with wider
# spreads calls into question.
# :::

# %% [markdown]
# ## Quiz
#
# Questions to answer without running code (the answers are in the instructor's edition).
#
# 1. Why does each claim get one score per run, not one per episode?
# 2. What is a Mountain Car score mostly made of?
# 3. What does the detectable difference printed beside a comparison tell you?

# %% [markdown] tags=["quiz-answers"]
# :::{admonition} Answers
# :class: dropdown
#
# 1. The episodes of one run are not independent draws: they share the run's networks and history. The run
#    (its seed) is the unit that is repeated.
# 2. The share of test episodes that reach the goal. The runs of one agent split into those that find it and
#    those that do not, and that split makes the spread.
# 3. The smallest true difference of means that these runs would detect at the test's level with power 0.8. A
#    real difference smaller than it is likely to go undetected.
# :::
