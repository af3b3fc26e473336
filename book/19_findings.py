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
# # 19. What we found
#
# This page is the replication's findings in one place, each sentence that carries a number generated from
# the committed runs of `book/results/` (nothing is trained here). Chapters {doc}`8 <14_mountaincar>`,
# {doc}`15 <15_mountaincar_gap>`, {doc}`9 <16_lunarlander>`, {doc}`10 <17_halfcheetah>` and
# {doc}`12 <18_conclusions>` show how each number is made; {doc}`13_compare_agents` explains the tests.
#
# Every claim of the paper is tested with one-sided tests on one score per run (each run's mean test return
# over its episodes; Welch and permutation, the larger p-value deciding). Every verdict is one of three
# words: *supported*, *opposite (significant)* or *inconclusive*; a "best of all" claim holds when each of its
# comparisons rejects at α = 0.05 on its raw p-value (the intersection–union test), and a p-value corrected
# for multiplicity is labelled Holm-adjusted. A comparison of two budgets names both; every other comparison
# is over equal budgets.

# %% tags=["hide-input"]
import re

import numpy as np
from IPython.display import Markdown, display

from minimm.analysis.ablations import changes_text, compare_ablation
from minimm.analysis.claims import claims
from minimm.analysis.endpoints import EXPLORATORY_SEEDS, compare_final_share, compare_first_success, first_success
from minimm.analysis.landscape import landscape_findings, landscape_table
from minimm.analysis.scores import instability, run_score, table
from minimm.analysis.statistics import (bootstrap_ci, holm, margin_against_summaries, welch_against_summary,
                                       welch_interval, welch_t_test)
from minimm.analysis.verdicts import claim_verdict, intersection_union, p_text
from minimm.book import VARIANT_B_GRID, book_results, compare_hypothesis, finished_runs, variant_b_seeds
from minimm.kinds import AGENT_LABELS
from minimm.paper.facts import PAPER_RUNS, PAPER_TABLE_II
from minimm.presets import GATED_SURPRISE_HISTORY
from minimm.run.records import load_experiment
from minimm.figures import use_column_figures

use_column_figures()  # every figure at the column's width, its text at least 9 pt

MOTIVATED = ("forward_model", "meta_critic", "gated")
AGENT_WORDS = {"baseline": "baseline", "forward_model": "forward-model agent", "meta_critic": "meta-critic agent",
               "gated": "gated agent"}
KINDS = ("baseline", *MOTIVATED)
PAPER = PAPER_TABLE_II["mountaincar"]


def minus(text):
    """The page's minus sign, before a number only (not in 400-300, one-sided or a date)."""
    return re.sub(r"(?<![\w.])-(?=\d)", "−", text)


def load(folder):
    runs = load_experiment(book_results(folder))
    return {k: [r for r in runs if r.config.agent == k] for k in KINDS if any(r.config.agent == k for r in runs)}


mc, ll, hc = load("mountaincar"), load("lunarlander"), load("halfcheetah")
score = {k: np.array([run_score(r) for r in v]) for k, v in mc.items()}
n = len(mc["baseline"])
assert all(len(v) == n for v in mc.values()), "the sentences below are for equal numbers of runs per agent"
print(f"Mountain Car {n} runs per agent, Lunar Lander {len(ll['baseline'])}, Half Cheetah {len(hc['baseline'])}")

# %% [markdown]
# ## Mountain Car: "the gated agent was the best of all"

# %%
(best,) = [c for c in claims([r for v in mc.values() for r in v]) if c.name == "gated best on Mountain Car"]
k = {c.other: c for c in best.comparisons}
fm = k["forward_model"]
gm = score["gated"].mean()
rows = [(kind, bootstrap_ci(score[kind])) for kind in KINDS]
far = max(welch_against_summary(score[kind], *PAPER[kind], PAPER_RUNS["mountaincar"]) for kind in KINDS)
above = sum(PAPER[kind][0] > high for kind, (_, high) in rows)
delta_mc = gm - score["meta_critic"].mean()
pooled = np.sqrt((score["gated"].var(ddof=1) + score["meta_critic"].var(ddof=1)) / 2)
runs_needed = int(np.ceil(2 * (2.4865 * pooled / delta_mc) ** 2))  # z(0.95) + z(0.8) = 1.6449 + 0.8416
gated_best = minus(
    f"*{best.verdict}* at {n} runs per agent. The gated agent scores above the baseline by "
    f"{k['baseline'].difference:.1f} (one-sided p = {k['baseline'].p_value:.2f} raw; {k['baseline'].p_holm:.2f} "
    f"Holm-adjusted over the three comparisons, if read on its own) and about level with the other two motivated "
    f"agents: {fm.difference:.1f} [95 % CI {fm.ci_low:.1f}, {fm.ci_high:.1f}] against the forward model, the "
    f"weakest comparison, where these runs would detect a difference of about {fm.detectable:.0f} at 80 % power. "
    f"The claim needs all three comparisons: at these spreads the one against the meta-critic alone would take "
    f"about {round(runs_needed, -1)} runs per agent, and against the forward model the gated agent is not ahead. "
    f"Every agent scores well below the paper: the paper's mean lies above our 95 % interval for {above} of the "
    f"four agents (Welch's test against the paper's summary, p ≤ {far:.1g}).")
display(Markdown(gated_best))

# %% [markdown]
# ## Mountain Car: what the gap is made of (chapter 15)
#
# Each hypothesis grid is minimm with one setting of the authors' 2020 code, compared with the main grid's
# runs of its agent over the episodes both have, and with the paper's mean over its own episodes.

# %%
def hyp(folder, kind, label, seeds=None, against=None):
    return compare_hypothesis(f"mountaincar-hypotheses/{folder}", kind, against or mc[kind], label, seeds)


h4 = hyp("h4-distinct-minibatches", "baseline", "H4", against=[r for r in mc["baseline"] if r.config.seed < 20])
h1_base = hyp("h1-april-2020", "baseline", "H1 baseline")
h1_gated = hyp("h1-april-2020", "gated", "H1 gated")
b_seeds = variant_b_seeds()  # all thirty once seeds 10-29 are complete, else seeds 0-9
h1b = hyp("h1b-variant-b", "gated", "H1b", seeds=b_seeds)
h1b_more = hyp("h1b-variant-b", "gated", "H1b, seeds 10–29", seeds=range(10, 30))
h1c = hyp("h1c-meta-critic-variant-b", "meta_critic", "H1c, the pure meta-critic on variant B")
h5 = hyp("h5-forward-model-2000", "forward_model", "H5, the forward model over 2,000 episodes")
gap = PAPER["gated"][0] - gm
lines = []
if h4.tested:
    lines.append(minus(
        f"**Minibatches drawn without replacement** (H4), as the authors' code drew them: {h4.runs} baseline runs "
        f"score {h4.score:.1f} [95 % CI {h4.low:.1f}, {h4.high:.1f}], {h4.difference:.1f} against our baselines of "
        f"the same seeds (two-sided p = {h4.p_value:.2f}): " + ("could close the gap." if h4.closes else
                                                               "does not close the gap.")))
lines.append("**The 2020 environment** (H2): no evidence for it; its dynamics and reward are gymnasium's line for "
             "line, and its baseline never calls the patched `set_state`; its float64 state and the patch are "
             "untested.")
if h1_gated.tested:
    lines.append(minus(
        f"**minimm with the settings of the authors' code of 10 April 2020** (H1: 400-300 networks, the surprise "
        f"of variant B, max(tanh e, exp|e − ẽ| − 1)) lifts our gated agent most of the way: {h1_gated.runs} runs score "
        f"{h1_gated.score:.1f} [95 % CI {h1_gated.low:.1f}, {h1_gated.high:.1f}], {h1_gated.difference:+.1f} against "
        f"our {h1_gated.against_runs} gated runs (two-sided p = {h1_gated.p_value:.2g}), "
        f"{h1_gated.difference / gap * 100:.0f} % of the gap, the paper's {PAPER['gated'][0]} still above that "
        f"interval (Welch's test against its summary, p = {h1_gated.paper_p:.2g})."))
changes = None
if h1b.tested and h1_gated.tested:
    only_b = np.array([run_score(r) for r in finished_runs(VARIANT_B_GRID, "gated", b_seeds)[0]])
    era = np.array([run_score(r) for r in finished_runs("mountaincar-hypotheses/h1-april-2020", "gated")[0]])
    nets_low, nets_high = welch_interval(era, only_b)
    nets_p = welch_t_test(era, only_b, "two-sided").p_value
    window = [(c, a, b) for c, a, b, v, size in GATED_SURPRISE_HISTORY if v == "exp" and size == (40, 30)]
    lines.append(minus(
        f"**Which change does it** (H1b): variant B with our 40-30 networks, the gated agent the authors' code "
        f"ran from {window[0][1]} to {window[0][2]} (`{window[0][0]}`), scores {h1b.score:.1f} [95 % CI "
        f"{h1b.low:.1f}, {h1b.high:.1f}] over {h1b.runs} runs, {h1b.difference:+.1f} against our gated runs "
        f"(two-sided p = {h1b.p_value:.2g}); the 400-300 networks add {era.mean() - only_b.mean():+.1f} [95 % CI "
        f"{nets_low:.1f}, {nets_high:.1f}] (p = {nets_p:.2f}): "
        + ("no difference these runs can detect." if nets_p >= 0.05 else "a difference these runs detect.")))
    changes = only_b
if h1_base.tested:
    lines.append(minus(
        f"**That code's baseline** does not close its gap: {h1_base.runs} runs of {h1_base.episodes} episodes score "
        f"{h1_base.score:.1f} [95 % CI {h1_base.low:.1f}, {h1_base.high:.1f}], the paper's {PAPER['baseline'][0]} "
        f"outside that interval; over the same {h1_base.budget} episodes our {h1_base.against_runs} baselines score "
        f"{h1_base.against:.1f}, a difference of {h1_base.difference:+.1f} (two-sided p = {h1_base.p_value:.2g}); "
        f"{h1_base.never} of the {h1_base.runs} never reach the goal."
        if not h1_base.lifts else f"**That code's baseline**: {h1_base.verdict}"))
for h in (h1b_more, h1c, h5):
    lines.append(minus(h.verdict))
display(Markdown("\n\n".join(lines)))

# %% [markdown]
# **Which surprise produced the paper's Table II?** Variant B moves our gated agent towards the paper's
# number; whether the paper's number came from it is a separate question. The paper's margins between its
# agents, beside ours with the gated agent on eq. 5 (the main grid) and on variant B (H1b), each with the z of
# our margin against the paper's (`margin_against_summaries`):

# %%
others = {kind: score[kind] for kind in ("baseline", "forward_model", "meta_critic")}
fits = {"eq. 5": {kind: margin_against_summaries(score["gated"], v, PAPER["gated"], PAPER[kind], PAPER_RUNS["mountaincar"])
                  for kind, v in others.items()}}
if changes is not None:
    fits["variant B"] = {kind: margin_against_summaries(changes, v, PAPER["gated"], PAPER[kind], PAPER_RUNS["mountaincar"])
                         for kind, v in others.items()}
table_rows = ["| gated minus | paper | " + " | ".join(f"ours, gated on {v} (z)" for v in fits) + " |",
              "|---|---:|" + "---:|" * len(fits)]
for kind in others:
    table_rows.append(f"| {AGENT_LABELS[kind]} | {fits['eq. 5'][kind].paper:+.1f} | "
                      + " | ".join(f"{m[kind].ours:+.1f} ({m[kind].z:+.2f})" for m in fits.values()) + " |")
display(Markdown(minus("\n".join(table_rows))))
best_ten = {kind: np.sort(v)[::-1][:PAPER_RUNS["mountaincar"]] for kind, v in score.items()}
low_gaps = [PAPER[kind][0] - score[kind].mean() for kind in KINDS]
fit_words = []
for name, m in fits.items():
    fit = [AGENT_LABELS[kind] for kind, x in m.items() if abs(x.z) < 1.96]
    miss = [f"the {AGENT_LABELS[kind]} ({x.ours:+.1f} against {x.paper:+.1f})" for kind, x in m.items() if abs(x.z) >= 1.96]
    fit_words.append(f"with the gated agent on {name}, its margins over the " + (" and the ".join(fit) or "none")
                     + " fit ours" + ("" if not miss else ", those over " + " and ".join(miss) + " do not"))
history = [f"{'variant B' if v == 'exp' else 'eq. 5'} from {a} (`{c}`, {size[0]}-{size[1]})"
           for c, a, b, v, size in GATED_SURPRISE_HISTORY]
verdict_b = minus(
    "The verdict on which variant produced Table II is *undetermined*. What we measured: "
    + (f"variant B lifts our gated agent by {h1b.difference:+.1f} (p = {h1b.p_value:.2g}). " if h1b.tested else "")
    + "What the code's history says: the authors' gated agent computed " + ", then ".join(history)
    + ", and the paper's text gives eq. 5. What the paper's margins say: " + "; ".join(fit_words) + ". "
    + f"Every agent of ours is {min(low_gaps):.0f} to {max(low_gaps):.0f} points below the paper, so a cause common "
    f"to all four is needed anyway, and the best ten of our {n} eq.-5 gated runs score "
    f"{best_ten['gated'].mean():.1f} ± {best_ten['gated'].std(ddof=1):.1f} (the paper's {PAPER['gated'][0]} ± "
    f"{PAPER['gated'][1]}).")
display(Markdown(verdict_b))

# %% [markdown]
# **What is left**, most plausible first (chapter 15, section 15.8, with each item's evidence): (1) the reported
# runs are a subset or a better batch of more runs; (2) the row came from code not in the authors' repository
# (its pure meta-critic column has no code there); (3) longer budgets, the forward model's 2,000 episodes being
# the one budget the code wrote down; (4) the 2020 environment's float64 state. The first needs no grid:

# %%
display(Markdown(
    f"The best ten of our {n} runs of each agent reproduce the paper's whole row, level and spread: " + "; ".join(
        f"{AGENT_LABELS[kind]} {v.mean():.1f} ± {v.std(ddof=1):.1f} (paper {PAPER[kind][0]} ± {PAPER[kind][1]})"
        for kind, v in best_ten.items())
    + ". Only the authors' run logs could tell whether Table II was made that way (appendix "
    "{doc}`I <report_to_authors>`)."))

# %% [markdown]
# ## Mountain Car: motivation helps the agent escape the trap of standing still
#
# The exploration endpoint: how many runs ever reach the goal, and how soon. It was suggested by seeds 0–9
# (chapter 14 printed how many of their runs never reach the goal); seeds 10–19 were trained before its two
# tests (Fisher's and the log-rank) were written; so only seeds 20–29 test it.

# %%
first = EXPLORATORY_SEEDS["mountaincar"]
fresh = {kind: [r for r in v if r.config.seed >= first] for kind, v in mc.items()}
ends = {kind: compare_first_success(fresh[kind], fresh["baseline"]) for kind in MOTIVATED}
words = {}
for claim, attr in (("sooner", "logrank_p"), ("more often", "share_p")):
    ps = [getattr(e, attr) for e in ends.values()]
    reverse = list(holm([getattr(e, attr.replace("_p", "_p_reverse")) for e in ends.values()]))
    words[claim] = (claim_verdict(ps, reverse), intersection_union(ps)[1])
f_, m_, g_ = (e.succeeded[0] for e in ends.values())
n_fresh = len(fresh["baseline"])
everything = {kind: compare_first_success(mc[kind], mc["baseline"]) for kind in MOTIVATED}
fa, ma, ga = (e.succeeded[0] for e in everything.values())
wider = {kind: compare_first_success([r for r in v if r.config.seed >= 10], [r for r in mc["baseline"] if r.config.seed >= 10])
         for kind, v in mc.items() if kind != "baseline"}
endpoint = (
    f"Tested on seeds {first}–{n - 1} alone ({n_fresh} runs per agent). Every motivated agent finds the goal "
    f"sooner than the baseline: *{words['sooner'][0]}* (log-rank one-sided "
    + ", ".join(p_text(e.logrank_p) for e in ends.values())
    + f" for the forward-model, meta-critic and gated agents; intersection–union p = {words['sooner'][1]:.2g}). "
    f"Every motivated agent reaches it more often: *{words['more often'][0]}*: {f_}, {m_} and {g_} of {n_fresh} runs "
    f"against {ends['gated'].succeeded[1]} of {n_fresh} baseline runs (Fisher's one-sided p = "
    + ", ".join(f"{e.share_p:.2g}" for e in ends.values())
    + f"; intersection–union p = {words['more often'][1]:.2g}). Over all {n} seeds, the exploratory ones included, "
    f"{fa}, {ma} and {ga} of {n} runs reach the goal against {everything['gated'].succeeded[1]} of {n}; on seeds "
    f"10–{n - 1}, two thirds of them seen before the tests were written, the log-rank intersection–union p would be "
    f"{max(e.logrank_p for e in wider.values()):.2g}.")
display(Markdown(endpoint))

# %% [markdown]
# ## Lunar Lander and Half Cheetah

# %%
ll_scores = np.array([run_score(r) for r in ll["meta_critic"]])
ll_p = welch_against_summary(ll_scores, *PAPER_TABLE_II["lunarlander"]["meta_critic"], PAPER_RUNS["lunarlander"])
(ll_best,) = [c for c in claims([r for v in ll.values() for r in v]) if c.name == "gated best on Lunar Lander"]
share = compare_final_share(ll["baseline"], ll["gated"])
landed = {kind: compare_first_success(ll[kind], ll["baseline"]) for kind in MOTIVATED}
crash = min(ll["gated"], key=run_score)
fl, ml, gl = (e.succeeded[0] for e in landed.values())
lunar = minus(
    f"**Lunar Lander, the gated agent best**: *{ll_best.verdict}* (chapter 16). The meta-critic agent scores highest, "
    f"its interval above the paper's {PAPER_TABLE_II['lunarlander']['meta_critic'][0]} (Welch's two-sided test from "
    f"the paper's summary p = {ll_p:.2g}, so the paper's own spread leaves that within chance). The gated agent's "
    f"mean is pulled down by one of its five runs, stuck in a crash loop (seed {crash.config.seed}, episodes of about "
    f"{np.mean(crash.records['test_length']):.0f} steps). Against the paper's reading of Fig. 3b (the gated agent "
    f"stable, several baseline runs sub-optimal), {share.ended[0]} of 5 baseline runs end with a last-tenth mean of "
    f"200 or more against {share.ended[1]} of 5 gated runs (Fisher's one-sided p = {share.p_value:.2f}: "
    f"*{'inconclusive' if share.p_value >= 0.05 else 'opposite (significant)'}* at five runs each). Landing at least "
    f"once, the exploration endpoint here: {fl}, {ml} and {gl} of 5 forward-model, meta-critic and gated runs against "
    f"{landed['gated'].succeeded[1]} of 5 baseline runs, on runs seen before the endpoint was chosen: *inconclusive*.")
assert max(r.config.seed for v in ll.values() for r in v) < EXPLORATORY_SEEDS["lunarlander"]

hc_runs = [r for v in hc.values() for r in v]
hc_n = min(r.episodes for r in hc_runs)
hc_claims = {c.name: c for c in claims(hc_runs)}


def swing(agent, relative):
    values = [instability(r.records["test_return"][:hc_n]) / (abs(np.mean(r.records["test_return"][hc_n // 2:hc_n]))
              if relative else 1.0) for r in hc[agent]]
    return float(np.mean(values))


hc_score = {kind: np.array([run_score(r, hc_n) for r in v]) for kind, v in hc.items()}
hc_diff = [hc_score[kind].mean() - hc_score["baseline"].mean() for kind in ("forward_model", "gated")]
baseline_best = hc_claims["baseline best on Half Cheetah"]
stable = hc_claims["motivated agents more stable on Half Cheetah"]
cheetah = (
    f"**Half Cheetah, the baseline beats both motivated agents**: *{baseline_best.verdict}* over the first {hc_n:,} "
    f"of 6,000 episodes (chapter 17). Both motivated agents score above the baseline (by {hc_diff[0]:.0f} and "
    f"{hc_diff[1]:.0f}), the reverse of the paper's ordering, which could be chance (one-sided p = "
    f"{max(c.p_value for c in baseline_best.comparisons):.2f} for the weakest comparison). Most runs of every agent "
    "are still climbing at that point, so the verdict may change as the grid goes on; Half Cheetah's level is not "
    "comparable with the paper's (another implementation of the robot). "
    f"**The motivated agents \"more stable\"**: *{stable.verdict}*, and the picture depends on the measure. On the "
    f"raw measure (the spread of the test returns over the second half) the forward-model agent swings less than the "
    f"baseline ({swing('forward_model', False):.0f} against {swing('baseline', False):.0f}) and the gated agent as "
    f"much ({swing('gated', False):.0f}); relative to each run's level both motivated agents swing less "
    f"({swing('forward_model', True):.2f} and {swing('gated', True):.2f} against {swing('baseline', True):.2f}), in "
    "the paper's direction.")
display(Markdown(lunar + "\n\n" + cheetah))

# %% [markdown]
# ## Ablations
#
# Each folder of `book/results/ablations/` changes the settings in brackets from the Mountain Car preset,
# 10 runs × 1,000 episodes, compared with the preset's runs of the same agent by Welch's two-sided test.

# %%
def ablation_line(name, result):
    x, (low, high) = result.ablation_scores, result.interval
    return minus(f"- `{name}`, {AGENT_LABELS[result.agent]} ({changes_text(result.changed)}): {x.mean():.1f} ± "
                 f"{x.std(ddof=1):.1f}, difference {result.difference:+.1f} [95 % CI {low:.1f}, {high:.1f}], two-sided "
                 f"p = {result.p_value:.2g}: *{result.verdict}*") + (
        f" (detectable ≈ {result.detectable:.0f})" if result.verdict == "inconclusive" else "") + (
        f"; reached the goal in {result.reached[0]} of {len(x)} runs." if result.reached is not None else ".")


preset_runs = [r for v in mc.values() for r in v if r.complete]
results = []
for folder in sorted(book_results("ablations").glob("*/mountaincar")):
    runs = load_experiment(folder)
    if runs and all(r.complete for r in runs):
        results += [(folder.parent.name, compare_ablation(preset_runs, runs, kind))
                    for kind in sorted({r.config.agent for r in runs}, key=KINDS.index)]
significant = [(name, r) for name, r in results if r.verdict != "inconclusive"]
mu0 = load_experiment(book_results("ablations") / "noise-mu-0" / "mountaincar")
within = compare_first_success([r for r in mu0 if r.config.agent == "gated"], [r for r in mu0 if r.config.agent == "baseline"])
name, largest = max(((nm, r) for nm, r in results if r.verdict == "inconclusive"), key=lambda nr: abs(nr[1].difference))
display(Markdown(
    f"{'One changes' if len(significant) == 1 else f'{len(significant)} change'} a score detectably: without the "
    "exploration noise's steady push to the right (`noise-mu-0`, OU mean μ = 0) the baseline never reaches the goal, "
    f"while the gated agent still does in {within.succeeded[0]} of {within.runs[0]} runs (Fisher's one-sided "
    f"p = {within.share_p:.1g} within that grid; the grid was planned to tell a motivation effect from a noise "
    "effect, its test was chosen with its result): the intrinsic reward escapes the idle trap where the noise alone "
    "does not, and the preset baseline's successes are the noise's. Every other ablation is inconclusive at ten runs. "
    f"The largest of those differences is the {AGENT_WORDS[largest.agent]}'s (`{name}`, {largest.difference:+.1f}), "
    "within chance.\n\n"
    + "\n".join(ablation_line(nm, r) for nm, r in results)))

# %% [markdown]
# ## Beyond the paper's agents: RND and ICM (chapter 10)

# %%
landscape = load_experiment(book_results("landscape"))
seeds = {r.config.seed for r in landscape}
beside = [r for v in mc.values() for r in v if r.config.seed in seeds] + landscape
reached = {kind: sum(first_success(r) is not None for r in landscape if r.config.agent == kind) for kind in ("rnd", "icm")}
display(Markdown(
    f"Random network distillation and the intrinsic curiosity module run as two more agent kinds at the Mountain "
    f"Car preset, on the same seeds as the paper's four. RND and ICM escape the idle trap in {reached['rnd']} and "
    f"{reached['icm']} of {len(seeds)} runs, each at one untuned setting of its reward, squashed by tanh as the "
    "forward model's: the grid's versions of the two kinds, not their papers' (the kinds' defaults, chapter 10).\n\n"
    + landscape_table(beside, ("baseline", "forward_model", "meta_critic", "gated", "rnd", "icm")) + "\n\n"
    + "\n".join(f"- {line}" for line in landscape_findings(beside, ("rnd", "icm")))))

# %% [markdown]
# ## Summary
#
# - On Mountain Car the paper's orderings are *inconclusive* at thirty runs per agent, and every agent scores
#   below the paper; the best ten of our thirty runs of each agent have the paper's level and spread.
# - Variant B of the authors' code lifts our gated agent; which surprise produced Table II is undetermined.
# - The exploration endpoint is tested only on runs trained after it and its tests were fixed.
#
# ## Exercises
#
# ### Exercise 1: the margin by hand [2 points]
#
# Write `margin_z(a, b, paper_a, paper_b, n=10)`: our margin `mean(a) − mean(b)` minus the paper's, divided by
# the standard error of that difference (the four means independent), and check it against
# `minimm.analysis.statistics.margin_against_summaries` on the gated and baseline runs.

# %%
def margin_z(a, b, paper_a, paper_b, n=10):
    """(our margin − the paper's) / its standard error."""
    raise NotImplementedError

# %% tags=["solution", "hide-cell"]
def margin_z(a, b, paper_a, paper_b, n=10):
    a, b = np.asarray(a), np.asarray(b)
    se = np.sqrt(a.var(ddof=1) / len(a) + b.var(ddof=1) / len(b) + (paper_a[1] ** 2 + paper_b[1] ** 2) / n)
    return (a.mean() - b.mean() - (paper_a[0] - paper_b[0])) / se

# %% tags=["check"]
z = margin_z(score["gated"], score["baseline"], PAPER["gated"], PAPER["baseline"])
assert np.isclose(z, fits["eq. 5"]["baseline"].z), z
print(f"gated minus baseline, z = {z:+.2f}")

# %% [markdown]
# ## Quiz
#
# 1. Why is the exploration endpoint tested on seeds 20–29 alone?
# 2. Variant B lifts our gated agent by about 30 points. Why does that not show that the paper ran it?
# 3. Why must a comparison of two grids use equal budgets?

# %% [markdown] tags=["quiz-answers"]
# :::{admonition} Answers
# :class: dropdown
#
# 1. Seeds 0–9 suggested the endpoint and seeds 10–19 were trained before its tests were written; only runs
#    trained after both give a p-value that means what it says.
# 2. A lift of our agent says what variant B does to our runs, not what the paper ran: the paper's margins
#    between its agents are other evidence and do not single out variant B (the table above), every agent is
#    below the paper (a common cause is needed anyway), and no run log says what ran.
# 3. A Mountain Car run still climbs: its mean over 1,000 episodes is higher than over its first 500, so a
#    difference of budgets would be read as a difference of settings.
# :::
