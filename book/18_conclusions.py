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
# # 18. Conclusions
#
# The paper ends with a short list of conclusions and one of plans. This chapter takes each of them, and
# the claims of its results section, and puts beside it what our replication says, computed from the
# results committed in `book/results/` for the three environments, in whatever state they are when this
# page is built. Nothing is trained here: fast mode changes nothing in this chapter.
#
# **Learning objectives.** After this chapter you can
#
# - state the paper's conclusions and its open questions in its own words;
# - say, for each, what the replication's runs support, where they show the opposite and what they leave
#   inconclusive, with the difference, its interval and the difference the runs could detect;
# - read a summary of three replications at once without mixing up environments, run counts and budgets;
# - name what a stronger test of each conclusion would need, and the blunt explanations an instructor would
#   raise for what did not replicate, with the evidence for and against each.

# %% tags=["hide-input"]
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import torch
from IPython.display import Markdown, display
from scipy.stats import norm

import minimm
from minimm.analysis.aggregate import markdown_aggregates
from minimm.analysis.claims import claims, format_claims, verdict_in_words
from minimm.analysis.endpoints import compare_first_success, first_success
from minimm.analysis.plots import AGENT_COLORS
from minimm.analysis.scores import common_episodes, run_score, table
from minimm.analysis.statistics import (bootstrap_ci, holm, margin_against_summaries, permutation_test,
                                       welch_against_summary, welch_t_test)
from minimm.analysis.verdicts import comparison_verdict, p_text
from minimm.book import (VARIANT_B_GRID, ablation_results, ablation_summary, book_results, endpoint_findings,
                         fast_mode, finished_runs, key_findings, variant_b_seeds)
from minimm.config import ENV_NAMES
from minimm.kinds import AGENT_KINDS, AGENT_LABELS
from minimm.presets import preset
from minimm.paper.facts import (  # episodes and runs per agent of each environment
    ENV_TITLES,
    PAPER_EPISODES,
    PAPER_RUNS,
    PAPER_TABLE_II,
)
from minimm.run.records import load_experiment
from minimm.figures import use_column_figures

use_column_figures()  # every figure at the column's width, its text at least 9 pt

torch.set_num_threads(1)  # nothing is trained here, but keep the book's rule
print("fast mode:", "on (MINIMM_FAST=1): no effect here, nothing is trained" if fast_mode() else "off")

runs_by_env = {}
for env in ENV_NAMES:
    directory = book_results(env)
    runs_by_env[env] = [r for r in load_experiment(directory) if r.episodes] if directory.is_dir() else []
all_runs = [r for env in ENV_NAMES for r in runs_by_env[env]]
N = common_episodes(all_runs)
for env in ENV_NAMES:
    members = runs_by_env[env]
    if not members:
        print(f"{ENV_TITLES[env]:13s} no results yet")
        continue
    kinds = sorted({r.config.agent for r in members}, key=AGENT_KINDS.index)
    print(f"{ENV_TITLES[env]:13s} {len(members)} runs ({', '.join(kinds)}); compared on the first {N[env]} episodes "
          f"of every run, {N[env] / PAPER_EPISODES[env]:.0%} of the paper's {PAPER_EPISODES[env]}; "
          f"paper: {PAPER_RUNS[env]} runs per agent")

# %% tags=["remove-input"]
display(Markdown(key_findings(all_runs, PAPER_EPISODES, notes=[
    *endpoint_findings(all_runs),
    "Where a budget line above says *the first N episodes*, that grid is still training and every verdict "
    "on it may change; chapters 14–17 show each grid's state."])))

# %% [markdown]
# ## 18.1 The summary table
#
# Our Table II beside the paper's, for every environment with results: per agent the number of runs, the
# episodes each run is scored on (the common prefix of its environment), the mean ± std of the run scores,
# the 95 % bootstrap interval of the mean, and the paper's mean ± std. The Half Cheetah numbers come from a
# different implementation of the environment (chapter 17) and are comparable with the paper's only in their
# ordering; a partial grid's scores average its early episodes only.

# %%
stats = table(all_runs) if all_runs else {}
rows = ["| environment | agent | runs | episodes (paper) | ours: mean ± std | 95 % CI of the mean | paper: mean ± std |",
        "|---|---|---:|---:|---:|---:|---:|"]
for env in ENV_NAMES:
    for kind in AGENT_KINDS:
        paper = PAPER_TABLE_II[env].get(kind)
        s = stats.get((env, kind))
        if s is None and paper is None:
            continue
        paper_text = f"{paper[0]:.1f} ± {paper[1]:.1f}" if paper else "–"
        if s is None:
            ours, ci, n_runs, eps = "no runs", "", "0", "–"
        else:
            std = "n/a" if np.isnan(s["std"]) else f"{s['std']:.1f}"
            ours = f"{s['mean']:.1f} ± {std}"
            ci = "n/a" if np.isnan(s["ci_low"]) else f"[{s['ci_low']:.1f}, {s['ci_high']:.1f}]"
            n_runs, eps = str(s["runs"]), f"{s['episodes']} ({PAPER_EPISODES[env]})"
        rows.append(f"| {ENV_TITLES[env]} | {AGENT_LABELS[kind]} | {n_runs} | {eps} | {ours} | {ci} | {paper_text} |")
display(Markdown("\n".join(rows)))

# %% tags=["hide-input"] mystnb={"image": {"alt": "Our scores beside the paper's for Mountain Car, Lunar Lander and Half Cheetah: each agent's mean with its 95 % interval, and the paper's mean and standard deviation."}}
fig, axes = plt.subplots(1, 3, figsize=(15, 4))
for ax, env in zip(axes, ENV_NAMES):
    kinds = [k for k in AGENT_KINDS if PAPER_TABLE_II[env].get(k) is not None]
    for x, kind in enumerate(kinds):
        paper_mean, paper_std = PAPER_TABLE_II[env][kind]
        ax.errorbar(x + 0.15, paper_mean, yerr=paper_std, fmt="s", mfc="white", color="k", capsize=4,
                    label="paper: mean ± std" if x == 0 else None)
        s = stats.get((env, kind))
        if s is not None:
            low, high = (s["mean"], s["mean"]) if np.isnan(s["ci_low"]) else (s["ci_low"], s["ci_high"])
            ax.errorbar(x - 0.15, s["mean"], yerr=[[s["mean"] - low], [high - s["mean"]]], fmt="o",
                        color=AGENT_COLORS[kind], capsize=4, label="ours: mean, 95 % CI" if x == 0 else None)
    ax.set_xticks(range(len(kinds)), [AGENT_LABELS[k] for k in kinds], fontsize=8)
    title = ENV_TITLES[env] + (f" (ours: episodes 1–{N[env]})" if env in N else " (ours: no results yet)")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=7, loc="best")
axes[0].set_ylabel("score: mean test return per episode")
plt.tight_layout()
plt.show()

# %% [markdown]
# What to look at: in each panel, whether our dots (with their intervals) reach the paper's squares, and
# whether they come in the paper's order. The panels have their own scales; on Half Cheetah only the order
# means anything.
#
# ## 18.2 The claims, side by side
#
# The four claims of the paper's results section ([Settings and deviations](appendix_settings.md) lists them),
# each tested as in chapters 14–17: one score (or one instability) per run, one-sided Welch and permutation
# tests, the larger p-value of the two. Every verdict is one of three words: *supported* (the test rejects
# chance in the paper's direction), *opposite (significant)* (the reverse test rejects chance) or
# *inconclusive* (neither, whatever the sign of the difference). A claim of "best of all" holds when each of
# its comparisons rejects at α = 0.05, raw p-values: the intersection–union test, whose p-value is the
# largest of them ({doc}`13_compare_agents` explains why that needs no correction). Beside each verdict, the
# comparison that decides it: the difference of means, its 95 % interval, and the smallest difference these
# runs detect at 80 % power.

# %%
found = claims(all_runs) if all_runs else []
tested = {c.name: c for c in found}
rows = ["| claim | the paper says | episodes per run (paper) | our verdict | what decides it |", "|---|---|---:|---|---|"]
for name, env, statement in (
        ("gated best on Mountain Car", "mountaincar", "gated 82.9, the others at most 68.8"),
        ("gated best on Lunar Lander", "lunarlander", "gated 130.8, the others at most 79.5"),
        ("baseline best on Half Cheetah", "halfcheetah", "baseline 782.6, forward model 523.6, gated 485.3"),
        ("motivated agents more stable on Half Cheetah", "halfcheetah", "\"more stable\", no measure given")):
    c = tested.get(name)
    verdict = f"*{c.verdict}* ({p_text(c.p_value)})" if c else "not tested: no results for this environment"
    episodes = f"{c.episodes} ({PAPER_EPISODES[env]})" if c else "–"
    rows.append(f"| {name} | {statement} | {episodes} | {verdict} | {c.detail if c else ''} |")
display(Markdown("\n".join(rows)))

# %% [markdown]
# The same verdicts in words, with what the run counts and budgets behind them allow:

# %%
for c in found:
    print(f"{c.name}: {verdict_in_words(c, PAPER_EPISODES[c.environment])}\n")

# %% [markdown]
# **The comparisons one by one.** Read on its own ("the gated agent beats the baseline"), each comparison
# is one of a family of two or three, and a table of them invites picking the best-looking one. So this
# table gives each comparison's p-value Holm-adjusted over its claim's $m$ comparisons, each way, and the
# word those adjusted values give; its detectable difference is at level $\alpha/m$, the level Holm's first
# step needs ({doc}`13_compare_agents`). The claims' verdicts above do not use these numbers.

# %%
rows = ["| claim | comparison | difference [95 % CI] | detectable at 80 % power, level α/m | raw p | Holm-adjusted p | "
        "Holm-adjusted reverse p | on its own |", "|---|---|---:|---:|---:|---:|---:|---|"]
ALPHA = 0.05
for c in found:
    tested_here = [k for k in c.comparisons if k.welch is not None]
    # the detectable difference scales with z_{1-level} + z_{0.8} at a fixed standard error
    at_holm = (norm.ppf(1 - ALPHA / len(tested_here)) + norm.ppf(0.8)) / (norm.ppf(1 - ALPHA) + norm.ppf(0.8))
    for k in tested_here:
        rows.append(f"| {c.name} | {AGENT_LABELS[k.subject]} vs {AGENT_LABELS[k.other]} | {k.difference:+.1f} "
                    f"[{k.ci_low:.1f}, {k.ci_high:.1f}] | {k.detectable * at_holm:.1f} | {k.p_value:.2g} | "
                    f"{k.p_holm:.2g} | {k.p_reverse_holm:.2g} | *{k.verdict_holm}* |")
display(Markdown("\n".join(rows)))

# %% [markdown]
# The full test reports, comparison by comparison:

# %%
print(format_claims(found))

# %% [markdown]
# **Aggregates that a stuck run moves less.** A mean over five runs, one of them in a crash loop, is fragile;
# the RL evaluation literature {cite:p}`henderson2018,colas2018` recommends reporting more robust aggregates
# with interval estimates {cite:p}`agarwal2021`. Per environment and agent: the interquartile mean of the run
# scores (the middle half), and the probability that a run of the agent beats a run of the baseline, each
# with a 95 % stratified-bootstrap interval ({doc}`13_compare_agents`, `minimm.analysis.aggregate`). An interval
# of $P(X > \text{baseline})$ that lies above 0.5 says the agent's runs beat the baseline's more often than not.

# %%
aggregates = {}
for env in ENV_NAMES:
    scores = {k: [run_score(r, N[env]) for r in runs_by_env[env] if r.config.agent == k] for k in AGENT_KINDS}
    scores = {k: v for k, v in scores.items() if len(v) >= 2}
    if "baseline" in scores and len(scores) > 1:
        aggregates[env] = scores
        display(Markdown(f"**{ENV_TITLES[env]} (episodes 1–{N[env]})**\n\n"
                         + markdown_aggregates(scores, "baseline", labels=AGENT_LABELS)))

# %% [markdown]
# ## 18.3 The paper's conclusions, one by one
#
# **"With the last approach [gating] we obtained the best results for tested environments"** (§VI). This is
# stronger than the paper's own Table II, in which the gated agent is the *lowest* of three on Half
# Cheetah (485.3 against 782.6 and 523.6); the claims of §V are the careful version, and 18.2 tests them.
# Here the plain question: where does the gated agent rank in each of our tables, against its rank in the
# paper's?

# %%
for env in ENV_NAMES:
    paper = {k: v[0] for k, v in PAPER_TABLE_II[env].items() if v is not None}
    paper_rank = sorted(paper, key=paper.get, reverse=True).index("gated") + 1
    ours = {k: stats[(env, k)]["mean"] for k in paper if (env, k) in stats}
    if "gated" not in ours:
        print(f"{ENV_TITLES[env]:13s} paper: gated ranks {paper_rank} of {len(paper)}; ours: no gated runs yet")
        continue
    our_rank = sorted(ours, key=ours.get, reverse=True).index("gated") + 1
    print(f"{ENV_TITLES[env]:13s} paper: gated ranks {paper_rank} of {len(paper)}; ours: {our_rank} of {len(ours)} "
          f"(episodes 1–{N[env]})")

# %% [markdown]
# **"The agents using some kind of intrinsic motivation overcame the baseline agent in the first two
# environments"** (Fig. 3 caption). Each motivated agent against the baseline, on Mountain Car and Lunar
# Lander: a one-sided test that its run scores are higher, with the same two tests. Read as three separate
# statements, one per agent, the p-values are Holm-adjusted over the three motivated agents of an
# environment, each way; "motivation helps" as a claim about all three at once would be an
# intersection–union test on the raw p-values, which the Mountain Car line of exercise 2 complements.

# %%
def one_sided(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Raw one-sided p-values (Welch, permutation) of mean(a) > mean(b)."""
    return welch_t_test(a, b).p_value, permutation_test(a, b).p_value


for env in ("mountaincar", "lunarlander"):
    members = runs_by_env[env]
    score = {k: np.array([run_score(r, N[env]) for r in members if r.config.agent == k]) for k in AGENT_KINDS} \
        if members else {}
    motivated = [k for k in ("forward_model", "meta_critic", "gated") if len(score.get(k, [])) >= 2]
    if len(score.get("baseline", [])) < 2 or not motivated:
        print(f"{ENV_TITLES[env]}: not testable yet (needs at least 2 runs of the baseline and of a motivated agent)")
        continue
    raw = [one_sided(score[k], score["baseline"]) for k in motivated]
    reverse = [one_sided(score["baseline"], score[k]) for k in motivated]
    p = np.maximum(holm([w for w, _ in raw]), holm([q for _, q in raw]))
    p_rev = np.maximum(holm([w for w, _ in reverse]), holm([q for _, q in reverse]))
    for k, pk, pr in zip(motivated, p, p_rev):
        diff = score[k].mean() - score["baseline"].mean()
        print(f"{ENV_TITLES[env]:13s} {AGENT_LABELS[k]:18s} vs baseline: difference {diff:+7.1f}, Holm-adjusted "
              f"p = {pk:.2g}, reverse {pr:.2g} → {comparison_verdict(pk, pr)}")

# %% [markdown]
# **"Such large intrinsic rewards seemed to have positive effect and pushed the agent to further explore the
# revealed subspace of state space"** (§V, visual analysis). Exploration is measurable where success is a
# rare event: the exploration endpoint of `minimm.analysis.endpoints`, fixed for every environment with a
# goal. On Mountain Car a test episode that ends before the time limit reached the flag; on Lunar Lander a
# test return of 200 or more is a landing, gymnasium's "solved". Per agent against the baseline: how many
# runs ever get there (Fisher's exact test), how soon (the log-rank test on the episode of first success,
# runs that never succeed counted as censored), and, on Lunar Lander, how many *end* there (the mean of the
# last tenth of their test episodes at least 200). The Mountain Car endpoint was suggested by seeds 0–9 and
# its tests written after seeds 10–19 were trained, so its words below come from seeds 20–29 alone, and the
# counts over every seed follow as exploratory numbers; every Lunar Lander run was seen before it was chosen, so there the endpoint
# decides nothing yet.

# %%
endpoints = endpoint_findings(all_runs)
display(Markdown("\n\n".join(endpoints) if endpoints else "No Mountain Car or Lunar Lander runs on disk."))

# %% [markdown]
# **"The metacritic started to underestimate the prediction error ... It led to constant generation of an
# intrinsic reward which fed the critic with a noisy signal and degraded the agent's performance"**, which
# the paper observed on Half Cheetah and "partially" on Lunar Lander, where trajectories are long and states
# have more dimensions. The records hold the intrinsic reward summed over each training episode; divided by
# the episode's length it is the mean intrinsic reward per step: between 0 and 1 for the forward-model and
# gated agents, between −1 and 1 for the meta-critic agent, whose surprise pays about −1 where its estimate
# is not positive (exercise 3). Does it die out as the models learn, or stay? A mean answers that only for a
# reward that is never negative, where the mean is the mean size: the forward-model and gated agents. The
# meta-critic agent's reward is signed, and its +1s and −1s cancel in a mean (chapter 7 finds it paid about
# +1 on some of its transitions and about −1 on nearly as many), so a mean near 0 says nothing about how
# much it is paid. The records keep only the signed sum per episode, not its size, so for that agent the
# table gives the signed means and no ratio.

# %%
rows = ["| environment | agent | intrinsic reward per step, first tenth | last tenth | ratio last / first |",
        "|---|---|---:|---:|---:|"]
ratios = {}
for env in ENV_NAMES:
    for kind in ("forward_model", "meta_critic", "gated"):
        mine = [r for r in runs_by_env[env] if r.config.agent == kind]
        if not mine:
            continue
        n = N[env]
        tenth = max(1, n // 10)
        per_step = np.array([np.asarray(r.records["intrinsic_return"][:n]) / np.asarray(r.records["train_length"][:n])
                             for r in mine])
        first, last = per_step[:, :tenth].mean(), per_step[:, -tenth:].mean()
        signed = kind == "meta_critic"  # +1s and -1s cancel: its mean is not its size
        ratio = "n/a (signed)" if signed else f"{last / first:.2f}" if first > 0 else "n/a"
        if first > 0 and not signed:
            ratios[(env, kind)] = last / first
        rows.append(f"| {ENV_TITLES[env]} | {AGENT_LABELS[kind]} | {first:.2e} | {last:.2e} | {ratio} |")
display(Markdown("\n".join(rows) if len(rows) > 2 else "No motivated runs on disk yet."))

# %% [markdown]
# Read the ratio: well below 1, the intrinsic reward fades as the forward model and the meta-critic learn
# what the agent sees; near or above 1, it keeps flowing into the critic's target, which is the paper's
# "constant generation". For the meta-critic agent the signed means tell only which sign dominates (a
# negative mean: its estimate is mostly not positive), not whether it fades. Compare it across environments: the paper's account predicts the most persistent
# intrinsic reward on Half Cheetah, the least on Mountain Car, and predicts that a persistent reward costs
# score. The cell says, per environment, which agent keeps the most of its reward and where it ranks.

# %%
persistence = []
for env in ENV_NAMES:
    kept = {k: r for (e, k), r in ratios.items() if e == env}
    if not kept or (env, "baseline") not in stats:
        continue
    keeper = max(kept, key=kept.get)
    ranked = sorted((k for (e, k) in stats if e == env), key=lambda k: stats[(env, k)]["mean"], reverse=True)
    if kept[keeper] < 0.9:
        persistence.append(f"On {ENV_TITLES[env]} the intrinsic reward of every agent whose reward is never negative "
                           f"fades: the last tenth is at most {kept[keeper]:.2f} times the first "
                           f"({AGENT_LABELS[keeper]}).")
        continue
    persistence.append(
        f"On {ENV_TITLES[env]} the {AGENT_LABELS[keeper]} agent keeps its intrinsic reward (last tenth "
        f"{kept[keeper]:.2f} times the first) and ranks {ranked.index(keeper) + 1} of {len(ranked)} by mean score"
        + (", the highest: a persistent intrinsic reward goes with the best score here, against the paper's account "
           "that it degrades performance." if ranked[0] == keeper else "."))
display(Markdown(" ".join(persistence) if persistence else "No motivated runs on disk."))

# %% [markdown]
# **"We chose the last Half-cheetah environment to verify our hypothesis of increasing stability of the agent
# by motivation modules"** (§V). The fourth claim of 18.2 tests it, with the measure of chapter 17. The paper
# is of two minds here: its Fig. 3 caption says "both agents with motivation modules were more stable", its
# text that the forward-model agent "was able to stabilize it's policy" while the gated agent's "stability
# was very similar" to the baseline's. The claim's two comparisons, printed in 18.2, answer both readings.
#
# **The open questions** (§VI): "to elaborate the gating mechanism in a more detail and perform tests on
# challenging environments with very sparse reward and high-dimensional state space". The replication does
# not answer them, but the library is built to ask them: the gate's scales `eps_fm` and `eps_mc` (eq. 7), the
# threshold `sigma` and its direction `threshold` (eq. 5), and the raw or squashed single signals
# (`squash_single`) are command-line flags (`minimm replicate mountaincar --eps-mc 0.5 --out runs/eps-mc`), and
# a new environment needs one entry in `minimm/envs.py` and a preset in `minimm/presets.py`.

# %% [markdown]
# ## 18.4 What replicated and what did not
#
# The paragraphs below are computed from the same runs. First what held and what did not, then three blunt
# explanations an instructor would raise for what did not, each stated as a possibility, with what our data
# say for and against it, and the verdict of each committed one-setting ablation that tests it
# (`book/results/ablations/README.md` lists the commands; chapter 14, section 14.11, all of them).

# %%
def word_of(name: str) -> str:
    c = tested.get(name)
    return f"*{c.verdict}* ({c.detail})" if c else "not tested"


mc, ll = runs_by_env["mountaincar"], runs_by_env["lunarlander"]
scores = {env: {k: np.array([run_score(r, N[env]) for r in runs_by_env[env] if r.config.agent == k])
                for k in AGENT_KINDS if any(r.config.agent == k for r in runs_by_env[env])} for env in ENV_NAMES}
above = [k for k, v in scores["mountaincar"].items() if len(v) >= 2 and PAPER_TABLE_II["mountaincar"][k][0] > bootstrap_ci(v)[1]]
paper_p = {k: welch_against_summary(v, *PAPER_TABLE_II["mountaincar"][k], PAPER_RUNS["mountaincar"])
           for k, v in scores["mountaincar"].items() if len(v) >= 2}
held = [
    (f"**What held.** {endpoints[0]}" if "*supported*" in endpoints[0] else
     f"**The exploration endpoint, on the runs that can test it.** {endpoints[0]}")
    if endpoints else "**What held.** No exploration endpoint could be tested.",
    "**What did not.** The orderings of Table II: gated best on Mountain Car, " + word_of("gated best on Mountain Car")
    + "; gated best on Lunar Lander, " + word_of("gated best on Lunar Lander") + "; on Half Cheetah (a partial grid, "
    "another implementation of the robot) the baseline best, " + word_of("baseline best on Half Cheetah") + ". "
    f"And the level: on Mountain Car the paper's mean lies above our 95 % interval for {len(above)} of "
    f"{len(scores['mountaincar'])} agents (Welch's test against the paper's summary, p ≤ {max(paper_p.values()):.2g}).",
]
if len(endpoints) > 2:
    held.append(f"**Against the paper's reading of Fig. 3b.** {endpoints[2]}")
display(Markdown("\n\n".join(held)))

# %%
# 1. Selective reporting, or another code version, behind the paper's small spreads.
MC_PRESET = preset("mountaincar", "gated")
ratio = {env: {k: v.std(ddof=1) / PAPER_TABLE_II[env][k][1] for k, v in scores[env].items()
               if len(v) >= 2 and PAPER_TABLE_II[env].get(k)} for env in ("mountaincar", "lunarlander")}
mc_low = {k: int(np.sum(v < PAPER_TABLE_II["mountaincar"][k][0] - 3 * PAPER_TABLE_II["mountaincar"][k][1]))
          for k, v in scores["mountaincar"].items()}
first_ten = {k: np.array([run_score(r, N["mountaincar"]) for r in mc if r.config.agent == k and r.config.seed < 10])
             for k in scores["mountaincar"]}
later = {k: np.array([run_score(r, N["mountaincar"]) for r in mc if r.config.agent == k and r.config.seed >= 10])
         for k in scores["mountaincar"]}
rng = np.random.default_rng(0)
as_tight = {k: float(np.mean(v[rng.integers(0, len(v), size=(10_000, PAPER_RUNS["mountaincar"]))].std(axis=1, ddof=1)
                             <= PAPER_TABLE_II["mountaincar"][k][1]))
            for k, v in scores["mountaincar"].items() if len(v) >= 2}
same = {k: welch_t_test(first_ten[k], later[k], alternative="two-sided").p_value
        for k in first_ten if len(first_ten[k]) >= 2 and len(later[k]) >= 2}
mc_ratio, ll_ratio = ratio["mountaincar"], ratio["lunarlander"]
# the authors' code of 10 April 2020 (chapter 15, section 15.5): its gated agent, once all its runs are finished
era_dir = book_results("mountaincar-hypotheses/h1-april-2020")
era_gated = [r for r in load_experiment(era_dir) if r.config.agent == "gated"] if era_dir.is_dir() else []
era = np.array([run_score(r) for r in era_gated]) if era_gated and all(r.complete for r in era_gated) else None
# and variant B alone, with the preset's networks
b_gated, b_training = finished_runs(VARIANT_B_GRID, "gated", variant_b_seeds())  # 30 runs once seeds 10-29 are in
only_b = np.array([run_score(r) for r in b_gated]) if len(b_gated) >= 2 and not b_training else None
ours_gated, paper_gated = scores["mountaincar"].get("gated"), PAPER_TABLE_II["mountaincar"]["gated"]
# and that code's baseline, which speaks against the other version explaining the whole table
era_base = [r for r in load_experiment(era_dir) if r.config.agent == "baseline"] if era_dir.is_dir() else []
base = np.array([run_score(r) for r in era_base]) if era_base and all(r.complete for r in era_base) else None
ours_base, paper_base = scores["mountaincar"].get("baseline"), PAPER_TABLE_II["mountaincar"]["baseline"]


def lifted(runs, ours, paper_mean):
    """As chapter 15 reads a grid: the paper's mean inside the runs' interval, or the runs significantly above
    ours (two-sided Welch at 0.05)."""
    low, high = bootstrap_ci(runs)
    above = runs.mean() > ours.mean() and welch_t_test(runs, ours, "two-sided").p_value < 0.05
    return low <= paper_mean <= high or above


def margins_fit(gated_scores, name):
    """Over which of the other three agents the paper's margin of its gated agent fits ours with the gated
    agent's scores ``gated_scores`` (|z| < 1.96 by ``margin_against_summaries``, as chapter 15 reads it), in
    words: "for 2 of 3 agents with the gated agent on eq. 5 (the baseline and the meta-critic)"."""
    others = ("baseline", "forward_model", "meta_critic")
    fit = [k for k in others if abs(margin_against_summaries(
        gated_scores, scores["mountaincar"][k], paper_gated, PAPER_TABLE_II["mountaincar"][k],
        PAPER_RUNS["mountaincar"]).z) < 1.96]
    return (f"for {len(fit)} of {len(others)} agents with the gated agent on {name}"
            + (f" (the {' and the '.join(AGENT_LABELS[k] for k in fit)})" if fit else ""))


# at equal budgets: the era's baseline ran 500 episodes, so ours are read over their first 500
era_budget = None if base is None else min(r.episodes for r in era_base)
ours_base_at = None if base is None else np.array(
    [run_score(r, era_budget) for r in mc if r.config.agent == "baseline"])
base_lifted = base is not None and ours_base_at is not None and lifted(base, ours_base_at, paper_base[0])
era_against = "" if base is None or ours_base_at is None else (
    f" The same code's baseline scores {base.mean():.1f} over {len(base)} runs of {era_budget:,} episodes, "
    f"against {ours_base_at.mean():.1f} for ours over the same {era_budget:,} episodes, and the paper's "
    f"{paper_base[0]}: " + ("that version of the code lifts the baseline too." if base_lifted else
                            "that version of the code does not lift the baseline."))
era_words = "" if era is None or ours_gated is None else (
    f" minimm with the settings of the authors' code of 10 April 2020 (400-300 networks, the surprise of variant B) "
    f"lifts the gated agent from "
    f"{ours_gated.mean():.1f} to {era.mean():.1f} over {len(era)} runs (chapter 15, section 15.5), with a spread "
    f"{era.std(ddof=1) / paper_gated[1]:.1f} times the paper's"
    + ("." if only_b is None else f"; variant B with our networks scores {only_b.mean():.1f}, so in our runs that "
       "surprise, which the code computed on 10 April and from 27 to 30 June (eq. 5's form from 24 April to 27 "
       "June), moves our gated agent "
       f"{(only_b.mean() - ours_gated.mean()) / (paper_gated[0] - ours_gated.mean()) * 100:.0f} % "
       "of the way to the paper's mean. Whether the paper's number came from it is undetermined: the paper's "
       "margins of its gated agent over the other three fit ours (|z| < 1.96) " + margins_fit(ours_gated, "eq. 5")
       + " and " + margins_fit(only_b, "variant B") + ", and no run log says which ran (chapter 15, section "
       "15.5)."))
reporting = (
    "**1. Selective reporting or another code version behind the paper's small spreads.** "
    f"Our Mountain Car runs spread {min(mc_ratio.values()):.1f} to {max(mc_ratio.values()):.1f} times as widely as "
    f"the paper's (standard deviation of the run scores, agent by agent); on Lunar Lander "
    f"{min(ll_ratio.values()):.1f} to {max(ll_ratio.values()):.1f} times. *For*: runs scoring more than three of the "
    f"paper's standard deviations below its mean would be {norm.cdf(-3):.2%} of runs under normal spreads like its "
    "own; we have "
    + ", ".join(f"{mc_low[k]} of {len(scores['mountaincar'][k])} {AGENT_LABELS[k]}" for k in mc_low)
    + f" such runs. Of 10,000 draws of {PAPER_RUNS['mountaincar']} of our runs (with replacement), the share whose "
    "spread is at most the paper's is " + ", ".join(f"{as_tight[k]:.1%} for the {AGENT_LABELS[k]}" for k in as_tight)
    + ". A few runs left out, or another version of the code, would give such spreads." + era_words + " *Against*: nothing in the paper says runs were left out; "
    "its runs were unseeded, on an older gym, with a Table II whose formula it does not give (chapter 15 tests "
    "the explanations its repository suggests). Our own first ten seeds and the later ones agree "
    f"(two-sided Welch p {min(same.values()):.2g} to {max(same.values()):.2g} by agent), so ours are not an unlucky "
    "draw of ten." + era_against) if same and mc_ratio and ll_ratio else "**1.** Not enough runs to compare spreads."

# 2. DDPG with a fixed threshold σ = 0.01 (and a fixed exploration noise) being fragile.
policy = ablation_results(mc, "mountaincar", only=["negative-estimate-clamp", "clamp-code-rates", "zero"])
sweep = ablation_results(mc, "mountaincar", only=[f"sigma-{s}" for s in ("0.003", "0.03", "0.1")])
stuck = {k: int(np.sum(v < 10)) for k, v in scores["mountaincar"].items()}
good = {k: int(np.sum(v > 60)) for k, v in scores["mountaincar"].items()}
fragile = (
    f"**2. DDPG with a fixed σ = {MC_PRESET.sigma} threshold and fixed noise being fragile.** *For*: the runs of one agent "
    "split, not spread: on Mountain Car the runs scoring below 10 and above 60 are "
    + ", ".join(f"{AGENT_LABELS[k]} {stuck[k]} and {good[k]} of {len(scores['mountaincar'][k])}" for k in stuck)
    + "; on Lunar Lander the runs scoring below 0 are "
    + ", ".join(f"{AGENT_LABELS[k]} {int(np.sum(v < 0))} of {len(v)}" for k, v in scores["lunarlander"].items())
    + ", some stuck in a crash loop (chapter 16). How eq. 5 treats a negative estimate (`negative-estimate-clamp` "
    "changed the learning rates too; chapter 14, sections 14.10 and 14.11), each ablation's score against the "
    "preset's runs of its agent: " + (ablation_summary(policy) + "." if policy else "no ablation on disk.")
    + " If the result hinges "
    "on such settings, that sensitivity is itself a finding. *Against*: one split into runs that find the "
    "goal and runs that do not is what a sparse reward does to any agent. "
    + ("The σ sweep, one setting at a time: " + ablation_summary(sweep) + "." if sweep else
       "The σ sweep that would measure the sensitivity to the threshold alone is not committed."))

# 3. The baseline's deficit as a noise-design artefact.
reached = {k: [run_score(r, N["mountaincar"]) for r in mc if r.config.agent == k and first_success(r) is not None]
           for k in scores["mountaincar"]}
motivated_reached = [x for k in ("forward_model", "meta_critic", "gated") for x in reached.get(k, [])]
push = ablation_results(mc, "mountaincar", only=["noise-mu-0"])
within = ""
if push:  # the grid without the push holds both agents (so planned); the test between them came with its result
    mu0 = load_experiment(book_results("ablations") / "noise-mu-0" / "mountaincar")
    e = compare_first_success([r for r in mu0 if r.config.agent == "gated"], [r for r in mu0 if r.config.agent == "baseline"])
    within = (f" Within that grid, runs that ever reach the goal: gated {e.succeeded[0]} of {e.runs[0]}, baseline "
              f"{e.succeeded[1]} of {e.runs[1]} (Fisher's one-sided {p_text(e.share_p)})"
              + (": without the push the baseline never finds the goal, so its successes in the preset are the "
                 "noise's, while the intrinsic reward still finds it." if e.succeeded[1] == 0 and e.share_p < 0.05 else "."))
noise = (
    "**3. The baseline's deficit as a noise-design artefact.** The Mountain Car preset explores with "
    f"Ornstein–Uhlenbeck noise of mean {MC_PRESET.noise_mu}, a steady push to the right, and σ = "
    f"{MC_PRESET.noise_sigma}. *For*: the baseline's "
    "deficit is a deficit of discovery: its runs that ever reach the goal score "
    f"{np.mean(reached['baseline']):.1f} on average, the motivated runs that do {np.mean(motivated_reached):.1f}, "
    f"against {scores['mountaincar']['baseline'].mean():.1f} for all baseline runs; how often a run discovers the "
    "goal is what the exploration noise decides, and chapter 1's exercise 2 shows that noise held for about "
    "half a swing (10–50 steps) finds the flag far more often, while holds of 250 steps or more do not. *Against*: all four agents share that noise, and the motivated agents "
    "find the goal more often with it, which is the paper's point. "
    + ("Without the push, OU mean μ = 0, one setting changed: " + ablation_summary(push) + "." + within if push else
       "A grid with OU mean μ = 0, which would tell a motivation effect from a noise effect, is not committed.")
    ) if reached.get("baseline") and motivated_reached else "**3.** Not enough runs that reach the goal."
display(Markdown("\n\n".join([reporting, fragile, noise])))

# %% [markdown]
# ## 18.5 What this replication can and cannot say
#
# - **Run counts.** Five or ten runs per agent detect only large differences (each verdict above prints the
#   difference its runs detect at 80 % power). An *inconclusive* claim is not refuted; a wrong sign alone is
#   no evidence against a claim, and a claim is *opposite (significant)* only where the reverse test rejects.
# - **Budgets.** A grid that is not complete is compared on its common prefix; the early episodes weigh more
#   in such a score than in the paper's. The budget line of each claim above says which grids are complete
#   at the paper's episodes and which are compared on fewer; `minimm replicate ENV` continues any grid from
#   what is committed (and its checkpoints, where they survive), and appendix F describes how to spread Half
#   Cheetah's 6,000 episodes over a cluster. Lunar
#   Lander's runs drifted far apart in episodes (a crash ends an episode in 70 steps, a hover lasts 1,000),
#   so chapter 16 also compares them at equal training steps (`minimm table DIR --budget steps`).
# - **Environments.** Lunar Lander is gymnasium's v3 (the paper's v2 is gone); Half Cheetah is another
#   package's port of the same robot, so its returns are not comparable in level.
# - **What the paper leaves open.** How Table II was computed, the direction of eq. 5's threshold, the
#   squashing of the single signals, the guard of eq. 5 against $\tilde e \le 0$: each is a choice listed in
#   chapters 14–17 and a flag of the library, so each can be tried the other way.
# - **What the signal is exposed to.** Eq. 5 pays where one error departs from the meta-critic's expectation
#   of it by more than σ. The single errors of a stationary noise scatter around their mean (a squared
#   Gaussian error's standard deviation is $\sqrt 2$ times its mean), so wherever that scatter exceeds σ
#   eq. 5 keeps paying, however well the meta-critic has learnt the mean: a noisy TV pays it as it pays
#   surprisal. The book measures this on pure noise (chapter 7, exercise 3), on the toy world's noisy TV
#   (chapter 4, section 4.5) and on one transition beside learning progress, which stops paying there
#   (chapter 9, section 9.3). It is the book's finding, not the paper's: none of the paper's three
#   environments has an input no model can learn, so its results say nothing about the exposure either way.
#
# ```{admonition} Summary
# :class: tip
# - The summary table and the claims table above put our results for every environment beside the paper's,
#   with the episodes and runs they rest on.
# - Every verdict is one of three words, *supported*, *opposite (significant)* or *inconclusive*, with the
#   difference that decides it, its 95 % interval and the difference the runs could detect; "best of all"
#   claims are intersection–union tests, and Holm-adjusted p-values are for comparisons read one by one.
# - Each of the paper's conclusions maps to a measurement on the runs: the gated agent's rank, motivated
#   against baseline, the exploration endpoint (how many runs find the rare success, how soon, how many keep
#   it), whether the intrinsic reward fades, and the stability measure; IQM and probability of improvement
#   give aggregates that one stuck run moves less.
# - Section 18.4 says what replicated and what did not, and weighs three blunt explanations against the data.
# - Eq. 5 compares each single error with an expected one, so a stationary noise larger than σ keeps
#   paying it, unlike learning progress; the paper's environments do not test this.
# - The paper's open questions remain open; the library's flags are where to start.
# ```

# %% [markdown]
# ## Exercises
#
# Each exercise gives you a function to complete: its body raises `NotImplementedError` until you write
# it. The solution cell after it is hidden in the book and removed from the student notebooks; the check
# cell below it calls your function by name and tests it against `minimm` or a known answer.
#
# ### Exercise 1: Holm's correction, and a stricter α [3 points]
#
# Every claim compares one agent with two or three others. The claim itself needs no correction (the
# intersection–union test of 18.2), but the table of comparisons read one by one corrects their p-values with
# Holm's method. Complete `holm_adjust(p_values)`: sort the $m$ p-values,
# $p_{(1)} \le \dots \le p_{(m)}$; the $k$-th smallest is multiplied by $m - k + 1$; then each adjusted value is
# raised to the largest adjusted value before it in that order (so that the order is kept) and capped at 1;
# return them in the order given. The check compares it with `minimm.analysis.statistics.holm`. Then test the claims
# again with $\alpha = 0.01$ (the solution does it). Which verdicts change? Can a claim supported at 0.01 be
# inconclusive at 0.05?

# %%
def holm_adjust(p_values: np.ndarray) -> np.ndarray:
    """Holm–Bonferroni adjusted p-values, in the order given."""
    raise NotImplementedError("Exercise 1: Holm's step-down correction")


# %% tags=["solution", "hide-cell"]
def holm_adjust(p_values: np.ndarray) -> np.ndarray:
    """Holm–Bonferroni adjusted p-values, in the order given."""
    p = np.asarray(p_values, dtype=float)
    order = np.argsort(p)
    stepped = np.maximum.accumulate(p[order] * (len(p) - np.arange(len(p))))
    adjusted = np.empty_like(p)
    adjusted[order] = np.minimum(stepped, 1.0)
    return adjusted


strict = {c.name: c for c in claims(all_runs, alpha=0.01)} if all_runs else {}
for name, c in tested.items():
    print(f"{name}: α = 0.05 → {c.verdict};  α = 0.01 → {strict[name].verdict}")

# %% tags=["check"]
rng_holm = np.random.default_rng(0)
for trial in range(200):
    p = rng_holm.uniform(0, 0.2, size=int(rng_holm.integers(1, 6)))
    np.testing.assert_allclose(holm_adjust(p), holm(p), rtol=0, atol=1e-15,
                               err_msg=f"holm_adjust differs from minimm.analysis.statistics.holm on {p}")
### BEGIN HIDDEN TESTS
np.testing.assert_allclose(holm_adjust([0.01, 0.04, 0.03]), [0.03, 0.06, 0.06], atol=1e-15)  # by hand
strict_check = {c.name: c for c in claims(all_runs, alpha=0.01)} if all_runs else {}
for name, c in tested.items():  # α moves the line, not the p-values
    assert np.isclose(c.p_value, strict_check[name].p_value, equal_nan=True), "α changes the verdict, not the p-value"
    if strict_check[name].verdict in ("supported", "opposite (significant)"):
        assert c.verdict == strict_check[name].verdict, "a verdict reached at 0.01 must be reached at 0.05"
### END HIDDEN TESTS

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# The p-values do not depend on α; only the line drawn through them does. A claim supported at 0.01 has
# p < 0.01 < 0.05 and is supported at 0.05 too; the converse fails for p between 0.01 and 0.05. The same
# holds for *opposite (significant)*, whose line is drawn through the reverse p-values: at 0.01 fewer
# claims earn either word, more are *inconclusive*. Holm's method is uniformly
# more powerful than Bonferroni's (which multiplies every p-value by $m$) and, like it, keeps the chance of
# any false "supported" among the $m$ comparisons below α.
# :::

# %% [markdown]
# ### Exercise 2: one test for "motivation helps" [3 points]
#
# Section 18.3 tests each motivated agent against the baseline separately. Complete
# `pooled_vs_baseline(runs, n)`: pool the run scores (over the first `n` episodes, `run_score`) of every
# motivated agent in `runs` into one group and test it once against the baseline's, one-sided; return the
# difference of the means and the raw Welch and permutation p-values. The check applies it to Mountain Car
# and compares with `minimm.analysis.statistics`. Why is that a different question, and when is it the better one?

# %%
def pooled_vs_baseline(runs, n: int) -> tuple[float, float, float]:
    """(mean(motivated) - mean(baseline), Welch p, permutation p), one-sided 'motivated > baseline'."""
    raise NotImplementedError("Exercise 2: pool the motivated runs and test them against the baseline")


# %% tags=["solution", "hide-cell"]
def pooled_vs_baseline(runs, n: int) -> tuple[float, float, float]:
    """(mean(motivated) - mean(baseline), Welch p, permutation p), one-sided 'motivated > baseline'."""
    base = np.array([run_score(r, n) for r in runs if r.config.agent == "baseline"])
    pooled = np.array([run_score(r, n) for r in runs if r.config.agent != "baseline"])
    w, q = one_sided(pooled, base)
    return float(pooled.mean() - base.mean()), w, q


# %% tags=["check"]
mc = runs_by_env["mountaincar"]
n_base = sum(r.config.agent == "baseline" for r in mc)
if n_base >= 2 and len(mc) - n_base >= 2:
    n = N["mountaincar"]
    difference, welch_p, permutation_p = pooled_vs_baseline(mc, n)
    assert 0 <= welch_p <= 1 and 0 <= permutation_p <= 1, "p-values lie in [0, 1]"
    # the pooled groups are the answer itself: hidden from the student's copy
    ### BEGIN HIDDEN TESTS
    base = np.array([run_score(r, n) for r in mc if r.config.agent == "baseline"])
    pooled = np.array([run_score(r, n) for r in mc if r.config.agent != "baseline"])
    assert np.isclose(difference, pooled.mean() - base.mean()), "the difference of the means differs"
    assert np.isclose(welch_p, welch_t_test(pooled, base).p_value), "Welch's one-sided p-value differs"
    assert np.isclose(permutation_p, permutation_test(pooled, base).p_value), "the permutation p-value differs"
    ### END HIDDEN TESTS
    print(f"motivated runs pooled vs {n_base} baseline runs: difference {difference:+.1f}, "
          f"Welch p = {welch_p:.2g}, permutation p = {permutation_p:.2g}")
else:
    print("Mountain Car needs at least two baseline and two motivated runs for this exercise; it has",
          n_base, "and", len(mc) - n_base)

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# Pooled, the test asks whether *some* intrinsic motivation, of the paper's three kinds, helps on average;
# separately, whether *each* does. The pooled test has more runs on one side and needs no correction, so it
# detects a smaller common effect, but a strong agent can carry a weak or harmful one with it. It is the
# better question when the claim is about motivation in general, as the Fig. 3 caption's is.
# :::

# %% [markdown]
# ### Exercise 3: bounds on the recorded intrinsic reward [4 points]
#
# Every intrinsic reward here is a $\tanh$: of $e \ge 0$ for the forward-model agent, of eq. 5 for the
# meta-critic agent, and the larger of the two for the gated agent. Eq. 5 is $\ge 0$ where $\tilde e > 0$
# (since $x + 1/x \ge 2$ for $x > 0$), but what it pays where $\tilde e \le 0$ depends on the run's
# `negative_estimate` policy (chapter 7). Complete `intrinsic_bounds(kind, negative_estimate)`: the
# smallest interval $[\text{low}, \text{high}]$ that holds every per-step intrinsic reward of that agent
# kind under that policy. The check compares your bounds with `minimm.core.motivations.intrinsic_reward` on random
# $(e, \tilde e)$, negative estimates included, and then with the records: each run's intrinsic reward per
# step must lie within the bounds of its kind and policy.

# %%
def intrinsic_bounds(kind: str, negative_estimate: str) -> tuple[float, float]:
    """(low, high): every per-step intrinsic reward of this agent kind under this policy lies within."""
    raise NotImplementedError("Exercise 3: the range of each agent's intrinsic reward")


# %% tags=["solution", "hide-cell"]
def intrinsic_bounds(kind: str, negative_estimate: str) -> tuple[float, float]:
    """(low, high): every per-step intrinsic reward of this agent kind under this policy lies within."""
    if kind == "baseline":
        return 0.0, 0.0
    if kind == "meta_critic" and negative_estimate == "signed":
        return -1.0, 1.0  # tanh of a bracket ≤ -4 where ẽ ≤ 0
    return 0.0, 1.0  # tanh(e) ≥ 0; eq. 5 ≥ 0 elsewhere; the gate is at least tanh(e)


# %% tags=["check"]
from minimm.agent.settings import motivation_settings  # noqa: E402
from minimm.core.motivations import KIND_CODES, intrinsic_reward  # noqa: E402
from minimm.paper.facts import NEGATIVE_ESTIMATE_POLICIES  # noqa: E402

g = torch.Generator().manual_seed(0)
e_random = torch.rand(1, 50_000, generator=g, dtype=torch.float64) ** 3 * 5  # errors from 0 to 5, most small
e_hat_random = torch.rand(1, 50_000, generator=g, dtype=torch.float64) * 0.2 - 0.08  # ẽ < 0 on two in five
for policy in NEGATIVE_ESTIMATE_POLICIES:
    for kind in AGENT_KINDS:
        low, high = intrinsic_bounds(kind, policy)
        settings = motivation_settings([preset("mountaincar", kind, negative_estimate=policy)])
        r = intrinsic_reward(torch.tensor([KIND_CODES[kind]]), e_random, e_hat_random, settings)
        assert low <= r.min().item() and r.max().item() <= high, \
            f"{kind}, {policy}: minimm pays from {r.min().item():.3f} to {r.max().item():.3f}, outside [{low}, {high}]"
        assert r.min().item() < low + 0.01 and r.max().item() > high - 0.01, \
            f"{kind}, {policy}: [{low}, {high}] is wider than what minimm pays ({r.min().item():.3f} to {r.max().item():.3f})"
checked = 0
for r in all_runs:
    per_step = np.asarray(r.records["intrinsic_return"]) / np.asarray(r.records["train_length"])
    low, high = intrinsic_bounds(r.config.agent, r.config.negative_estimate)
    assert np.all((per_step >= low) & (per_step <= high)), \
        f"{r.config.env} {r.config.agent} seed {r.config.seed}: per-step reward outside [{low}, {high}]"
    checked += r.episodes
print(f"checked {checked:,} training episodes of {len(all_runs)} runs")

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# For $x = e/\tilde e > 0$, $x + 1/x - 2 = (\sqrt x - 1/\sqrt x)^2 \ge 0$, and $\tanh$ maps $[0, \infty)$
# into $[0, 1)$. Where $\tilde e \le 0$, `"signed"` pays $\tanh$ of a bracket $\le -4$, about $-1$, so
# the meta-critic agent's range is $[-1, 1]$; `"zero"` pays 0 and `"clamp"` about $+1$, both within
# $[0, 1]$. The gated agent takes the larger of $\tanh(e) \ge 0$ and the surprise, so it is never negative
# under any policy, and the forward-model agent's $\tanh(e)$ never is either. Per step the reward is at
# most 1, so per episode it is at most the episode's length: a gated agent on a 1,000-step Half Cheetah
# episode can collect up to 1,000, the order of the external return itself. That is the scale at which
# the paper's worry about a "noisy signal" in the critic becomes plausible.
# :::

# %% [markdown]
# ## Quiz
#
# Questions to answer without running code (the answers are in the instructor's edition).
#
# 1. Which measurement on the runs answers "the intrinsic reward fades"?
# 2. What does Holm's method do to a list of p-values, and why is it used for the comparison table?
# 3. Why do five to ten runs per agent decide so few of the paper's claims here?

# %% [markdown] tags=["quiz-answers"]
# :::{admonition} Answers
# :class: dropdown
#
# 1. The intrinsic reward per step late in each run against early in it (the last tenth against the first).
# 2. It multiplies the sorted p-values by $m, m-1, \ldots, 1$ and makes them non-decreasing, so that the
#    chance of any false "yes" among the $m$ comparisons stays at most α.
# 3. The runs are spread widely compared with the differences between agents, so only large differences can be
#    told from chance at that many runs.
# :::
