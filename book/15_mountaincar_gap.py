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
# # 15. What Mountain Car's gap is made of
#
# Chapter {doc}`8 <14_mountaincar>` ends with a gap: every agent's Mountain Car score is below the paper's,
# for all four agents alike (section 15.1 gives its size). Two candidate causes are ruled out without a new
# grid. The protocol of the authors' Mountain Car script (24 April – 30 June 2020) matches ours point
# by point: the 999-step limit treated as terminal, one noise-free test episode after each training
# episode, the Ornstein–Uhlenbeck noise reset to μ, actions clipped by the environment only, no reward
# scaling, one update per step once the buffer holds more than 64 transitions. And the update equals an
# agent written the authors' way (`minimm.agent.reference`) to $10^{-10}$. Chance alone is also too
# unlikely (section 15.1). One difference of the environment is left unmeasured: the 2020 gym kept the state
# in float64 where gymnasium rounds it to float32 after every step (section 15.6).
#
# This chapter tests the other explanations the authors' repository suggests, one grid each, and looks at
# what a Mountain Car run's life is made of:
#
# - **H1, the code before 24 April 2020**: 400-300 networks, other episode budgets, and another surprise
#   (the settings appendix lists that era);
# - **H2, a patched environment**: the 2020 scripts call `env.set_state`, which stock Mountain Car lacks;
# - **H3, another statistic, or a subset of the runs**: which selection of our runs looks like the paper's;
# - **H4, minibatches without replacement**, as the code's `random.sample` drew them.
#
# Every grid was trained from the command line; this chapter only reads `book/results/`.
#
# **Learning objectives.** After this chapter you can
#
# - turn a suspicion about a paper's numbers into a hypothesis with a grid that can reject it;
# - describe an RL run by its life (found the goal, kept it, lost it, never found it) and compare agents on
#   that exploration endpoint with a Kaplan–Meier curve, a log-rank test and Fisher's exact test;
# - say how many runs a claim needs before it can be decided.

# %% tags=["hide-input"]
import numpy as np
import matplotlib.pyplot as plt
from IPython.display import Markdown, display
from scipy import stats

from minimm.analysis.claims import claims, format_claims
from minimm.analysis.endpoints import EXPLORATORY_SEEDS, LIVES, compare_first_success, first_success_curve, run_life
from minimm.analysis.scores import run_score
from minimm.analysis.statistics import (bootstrap_ci, holm, margin_against_summaries, welch_against_summary,
                                       welch_interval, welch_t_test)
from minimm.analysis.verdicts import claim_verdict, intersection_union
from minimm.book import compare_hypothesis, endpoint_findings, finished_runs, variant_b_seeds
from minimm.kinds import AGENT_LABELS
from minimm.paper.facts import PAPER_RUNS, PAPER_TABLE_II
from minimm.presets import ERAS, GATED_SURPRISE_HISTORY, format_preset_differences
from minimm.figures import use_column_figures

use_column_figures()  # every figure at the column's width, its text at least 9 pt

ENV = "mountaincar"
PAPER = PAPER_TABLE_II[ENV]
KINDS = ("baseline", "forward_model", "meta_critic", "gated")


finished = finished_runs  # the complete runs of a committed folder, and how many are still training


def by_kind(runs):
    return {k: sorted((r for r in runs if r.config.agent == k), key=lambda r: r.config.seed) for k in KINDS
            if any(r.config.agent == k for r in runs)}


main_runs, main_training = finished(ENV)
grid = by_kind(main_runs)
first_ten = by_kind([r for r in main_runs if r.config.seed < PAPER_RUNS[ENV]])
N = {k: len(v) for k, v in grid.items()}
print(f"{ENV}: {len(main_runs)} finished runs ({', '.join(f'{AGENT_LABELS[k]} {n}' for k, n in N.items())}), "
      f"{main_training} still training")
print(format_preset_differences([r.config for r in main_runs]))
assert all(len(v) == PAPER_RUNS[ENV] for v in first_ten.values()), "the paper's ten seeds 0-9 must all be there"

# %% [markdown]
# ## 15.1 The gap, at ten runs and at all of them
#
# The paper ran ten runs per agent; the main grid holds seeds 0 to 29, so Table II can be read at the
# paper's ten (seeds 0–9, the same files) and at every finished run. Beside each of our means: the paper's,
# and Welch's two-sample test of the two means from the summaries alone (the paper's mean, standard
# deviation and ten runs), because the paper's mean is itself a mean of ten noisy runs, not a known
# constant.

# %%
def gap_rows(groups):
    rows = []
    for k, members in groups.items():
        scores = np.array([run_score(r) for r in members])
        low, high = bootstrap_ci(scores)
        p_mean, p_std = PAPER[k]
        rows.append(dict(kind=k, n=len(scores), mean=scores.mean(), std=scores.std(ddof=1), low=low, high=high,
                         paper=p_mean, paper_std=p_std, p=welch_against_summary(scores, p_mean, p_std, PAPER_RUNS[ENV])))
    return rows


def gap_table(rows):
    lines = ["| agent | runs | ours | 95 % CI | paper | Welch p (two-sided) |", "|---|---:|---:|---:|---:|---:|"]
    for row in rows:
        lines.append(f"| {AGENT_LABELS[row['kind']]} | {row['n']} | {row['mean']:.1f} ± {row['std']:.1f} | "
                     f"[{row['low']:.1f}, {row['high']:.1f}] | {row['paper']:.1f} ± {row['paper_std']:.1f} | "
                     f"{row['p']:.2g} |")
    return "\n".join(lines)


ten_rows, all_rows = gap_rows(first_ten), gap_rows(grid)
display(Markdown("**Seeds 0–9, the paper's ten runs per agent**\n\n" + gap_table(ten_rows)))
display(Markdown(f"**Every finished run (seeds 0–{max(r.config.seed for r in main_runs)})**\n\n" + gap_table(all_rows)))
below = [row for row in all_rows if row["high"] < row["paper"]]
gaps = [row["paper"] - row["mean"] for row in all_rows]
assert min(gaps) > 0, "the chapter's premise: every agent scores below the paper's mean"

# %% [markdown]
# What to look at: the last column. A small p says our runs and the paper's are unlikely to be samples of
# one distribution of scores. The sentence below is computed from the second table.

# %%
display(Markdown(
    f"With every finished run, the paper's mean lies above our 95 % interval for {len(below)} of the "
    f"{len(all_rows)} agents, and the paper's means are higher than ours by {min(gaps):.0f} to {max(gaps):.0f} "
    "points; Welch's p against the paper's summary is "
    + ", ".join(f"{row['p']:.1g} ({AGENT_LABELS[row['kind']]}, {row['n']} runs)" for row in all_rows) + "."))

# %% [markdown]
# **Chance alone?** If our baseline runs and the paper's came from one distribution, how often would ten of
# ours, drawn at random, average as much as the paper's 56.4? The cell draws 200,000 sets of ten from our
# baseline scores (without replacement).

# %%
rng = np.random.default_rng(0)
base = np.array([run_score(r) for r in grid["baseline"]])
draws = np.array([rng.choice(base, PAPER_RUNS[ENV], replace=False).mean() for _ in range(200_000)])
chance = (draws >= PAPER["baseline"][0]).mean()
best_ten = np.sort(base)[-PAPER_RUNS[ENV]:].mean()
print(f"{len(base)} baseline runs; sets of ten averaging at least {PAPER['baseline'][0]}: "
      f"{chance:.2g} of 200,000; the best ten of all average {best_ten:.1f}")
chance_words = (f"no set of ten of our {len(base)} baseline runs reaches the paper's baseline mean (the best ten "
                f"average {best_ten:.1f})" if best_ten < PAPER["baseline"][0] else
                f"sets of ten of our baseline runs reach the paper's baseline mean {chance:.2g} of the time")

# %% [markdown]
# **A seed fixes the random numbers, not the outcome.** Baseline seeds 10–19 were also trained in a
# population of baselines only (`book/results/mountaincar-baseline-seeds10-19`). Such a population runs
# other compiled kernels (chapter {doc}`6 <appendix_e_population>`), so the same seed's run differs from its twin in
# the main grid only in the last bits of float32 rounding, from the first update on. The cell puts the twins
# side by side.

# %%
twins, _ = finished("mountaincar-baseline-seeds10-19")
twin_of = {r.config.seed: run_score(r) for r in twins}
pairs = [(run_score(r), twin_of[r.config.seed]) for r in grid["baseline"] if r.config.seed in twin_of]
for (here, there), seed in zip(pairs, sorted(twin_of)):
    print(f"seed {seed}: {here:6.1f} in the main grid, {there:6.1f} among baselines only")
if len(pairs) > 2:
    here, there = np.array(pairs).T
    r_twins = np.corrcoef(here, there)[0, 1]
    differ = int(np.sum(np.abs(here - there) > 10))
    display(Markdown(f"Of {len(pairs)} twin runs, {differ} differ by more than 10 points; the correlation of twin "
                     f"scores is {r_twins:.2f}, and the two sets of ten average {here.mean():.1f} and "
                     f"{there.mean():.1f}. Which run of a seed escapes the trap is decided by rounding: a gap of "
                     "tens of points between two sets of ten runs needs no code difference to explain it, but a "
                     "gap of the whole distribution, as section 15.1 measures, does."))

# %% [markdown]
# ## 15.2 A run's life
#
# A Mountain Car test return is mostly a count: an episode that reaches the flag is worth about 100 minus
# the pushing, one that does not is worth 0 (standing still) down to −100 (pushing in vain). So a run's
# score mostly says how early it found the goal and whether it kept finding it. `minimm.analysis.endpoints` calls a
# test episode that ends before its 999th step a **success** (the goal is the only early end), and sorts a
# run by its last 100 test episodes: **solved** (at least 90 % successes), **collapsed** (it succeeded once,
# but at most 10 % of its last episodes do), **unsettled** (in between) or **never** (no success at all:
# the idle trap). One definition serves every grid of the book, so that it cannot be tuned grid by grid.

# %%
lives = {k: [run_life(r) for r in members] for k, members in grid.items()}
lines = ["| agent | runs | " + " | ".join(LIVES) + " | mean score of the solved |", "|---|---:|" + "---:|" * (len(LIVES) + 1)]
for k, members in grid.items():
    solved = [run_score(r) for r, life in zip(members, lives[k]) if life == "solved"]
    lines.append(f"| {AGENT_LABELS[k]} | {len(members)} | " + " | ".join(str(lives[k].count(x)) for x in LIVES)
                 + (f" | {np.mean(solved):.1f} |" if solved else " | – |"))
display(Markdown("\n".join(lines)))

# %% tags=["hide-input"] mystnb={"image": {"alt": "Four example Mountain Car runs, one of each kind of run life, their test return against the episode."}}
fig, axes = plt.subplots(1, 4, figsize=(13, 3), sharey=True)
examples = {}
for k, members in grid.items():
    for r, life in zip(members, lives[k]):
        examples.setdefault(life, (k, r))
for ax, life in zip(axes, LIVES):
    if life in examples:
        k, r = examples[life]
        ax.plot(r.records["test_return"], lw=0.6, color="0.3")
        ax.set_title(f"{life}: {AGENT_LABELS[k]}, seed {r.config.seed}", fontsize=9)
    ax.set_xlabel("episode")
axes[0].set_ylabel("test return")
plt.tight_layout()
plt.show()

# %% [markdown]
# What to look at: one run of each life, its raw test returns. A solved run jumps from about 0 to about 90
# and stays; a collapsed one finds the goal and then settles back on standing still or pushing in vain; a
# run that never succeeds stays near 0 (idle) or below (pushing).
#
# **The exploration endpoint.** The paper's hypothesis is that intrinsic motivation helps the agent escape
# the trap. That is a statement about the first success, not about the mean return, so it gets its own
# test: the share of runs that ever succeed (Fisher's exact test, one-sided) and how soon they first do (a
# Kaplan–Meier curve of the runs not yet successful, and a one-sided log-rank test), each motivated agent
# against the baseline. What was fixed when decides which runs can test it. The endpoint was suggested by
# seeds 0–9: chapter 14 printed how many of their runs never reach the goal. Seeds 10–19 were trained and
# committed next, and only then were its two tests (Fisher's and the log-rank) written into
# `minimm.analysis.endpoints`. Seeds 20–29 are the only runs trained after both, so they alone are the
# confirmatory test (`EXPLORATORY_SEEDS`); seeds 0–19 are exploratory.

# %% tags=["hide-input"] mystnb={"image": {"alt": "Kaplan-Meier curves: the share of runs without a first success in a test episode against the episode, one curve per agent."}}
fig, ax = plt.subplots(figsize=(7, 3.8))
for k, members in grid.items():
    episodes, share = first_success_curve(members)
    ax.step(np.r_[0, episodes, 1000], np.r_[1.0, share, share[-1] if len(share) else 1.0], where="post",
            label=f"{AGENT_LABELS[k]} ({len(members)} runs)")
ax.set_xlabel("episode")
ax.set_ylabel("share of runs without a success yet")
ax.set_title("first success in a test episode (Kaplan–Meier)")
ax.legend(fontsize=8)
plt.tight_layout()
plt.show()


# the words from seeds 20-29 alone, trained after the endpoint and its tests were fixed; every run after them
display(Markdown("\n\n".join(endpoint_findings(main_runs))))

# %% [markdown]
# What to look at: the curves' heights at episode 1,000 (the runs that never found the goal) and how fast
# each falls. The lines under the figure are the tests: their words come from seeds 20–29 alone, and the
# counts over all seeds, the exploratory ones included, follow. The cell below puts the confirmatory verdict
# beside the one seeds 10–29 would give, so that the effect of the choice is in plain view.

# %%
def endpoint_words(first):
    """The two endpoint claims' words and intersection-union p-values on seeds ``first`` and up."""
    fresh = {k: [r for r in v if r.config.seed >= first] for k, v in grid.items()}
    tests = {k: compare_first_success(fresh[k], fresh["baseline"]) for k in KINDS[1:]}
    out = {}
    for claim, attr in (("sooner", "logrank_p"), ("more often", "share_p")):
        ps = [getattr(t, attr) for t in tests.values()]
        reverse = list(holm([getattr(t, attr.replace("_p", "_p_reverse")) for t in tests.values()]))
        out[claim] = (claim_verdict(ps, reverse), intersection_union(ps)[1], ps)
    return out, len(fresh["baseline"])


confirm, n_confirm = endpoint_words(EXPLORATORY_SEEDS[ENV])
wider, n_wider = endpoint_words(10)
for claim in ("sooner", "more often"):
    (word, p, ps), (word10, p10, _) = confirm[claim], wider[claim]
    print(f"every motivated agent {claim}: seeds {EXPLORATORY_SEEDS[ENV]}-29 ({n_confirm} runs per agent) "
          f"{word} (intersection-union p = {p:.2g}; " + ", ".join(f"{AGENT_LABELS[k]} {q:.2g}" for k, q in zip(KINDS[1:], ps))
          + f"); seeds 10-29 ({n_wider} runs) would say {word10} (p = {p10:.2g})")

# %% [markdown]
# ## 15.3 H3: which of our runs look like the paper's?
#
# The paper's gated agent scored 82.9 ± 6.2 over ten runs. The order statistics of our runs say which
# selection of them would look like that: for each agent, the mean and standard deviation of our best $k$
# runs, and the largest $k$ whose mean still reaches the paper's.

# %%
h3 = []
for k, members in grid.items():
    scores = np.sort([run_score(r) for r in members])[::-1]
    top = [scores[:j].mean() for j in range(1, len(scores) + 1)]
    reach = max((j for j in range(1, len(scores) + 1) if top[j - 1] >= PAPER[k][0]), default=0)
    spread = scores[:reach].std(ddof=1) if reach > 1 else float("nan")
    h3.append((k, len(scores), reach, spread))
    print(f"{AGENT_LABELS[k]:18s} the best {reach} of {len(scores)} runs average at least the paper's {PAPER[k][0]}"
          + (f" (their std {spread:.1f}, the paper's {PAPER[k][1]})" if reach > 1 else ""))

# the paper's ten runs per agent beside the best ten of ours: level and spread
best_ten = {}
for k, members in grid.items():
    top = np.sort([run_score(r) for r in members])[::-1][:PAPER_RUNS[ENV]]
    best_ten[k] = (top.mean(), top.std(ddof=1), len(members))
display(Markdown("| agent | our best ten of | mean ± std | the paper's ten |\n|---|---:|---:|---:|\n" + "\n".join(
    f"| {AGENT_LABELS[k]} | {n} | {m:.1f} ± {sd:.1f} | {PAPER[k][0]} ± {PAPER[k][1]} |"
    for k, (m, sd, n) in best_ten.items())))

# %% [markdown]
# What to look at: the table's last two columns. The best ten of our runs of each agent have the paper's
# level and its spread, for all four agents at once. Other readings of all the runs (training returns, the
# last tenth, the smoothed curve) are in chapter 14, section 14.6: none reaches the paper's level. That is a
# description, not an accusation: the paper says nothing about discarding runs, and its
# §IV says network sizes were varied, so Table II may come from runs of several settings (H1 tests the one
# other setting the repository records).

# %% [markdown]
# ## 15.4 H4: minibatches without replacement
#
# The code drew each minibatch with Python's `random.sample`, 64 distinct transitions; minimm draws with
# replacement (`replay_sampling="replacement"`). With 10,000 transitions about one minibatch in five holds a
# repeated row, so a large effect is not expected, but the grid settles it: 20 baseline runs with
# `--replay-sampling distinct`, against the 20 baseline runs of seeds 0–19 of the main grid.

# %%
def compare_grid(folder, kind, against, label, seeds=None):
    """``minimm.book.compare_hypothesis``: the grid's runs against ours over the episodes both have, and
    against the paper's mean over the grid's own episodes; "not trained" or "verdict pending" until every
    run is finished."""
    return compare_hypothesis(f"mountaincar-hypotheses/{folder}", kind, against, label, seeds)


baselines_0_19 = [r for r in grid["baseline"] if r.config.seed < 20]
h4 = compare_grid("h4-distinct-minibatches", "baseline", baselines_0_19, "H4, distinct minibatches")
display(Markdown(h4.sentence))

# %% [markdown]
# ## 15.5 H1: the code of 10 April 2020
#
# Until commit `8184426` the script's actor and critic had 400 and 300 units, its baseline ran 500
# episodes (seven trials), and its gated agent 1,000 episodes (nine trials) on another surprise,
# $\max(\tanh e, \exp\lvert e - \tilde e\rvert - 1)$, with no threshold. `preset(env, agent,
# era="2020-04-10")` holds those settings; the grid trains ten runs of the baseline and of the gated
# agent with them, with minimm's minibatches (drawn with replacement) and gymnasium's float32 state: minimm
# with that code's settings, not the code itself. Each grid is compared with the main grid's runs of its
# agent over the episodes both have (the era's 500 baseline episodes against the first 500 of ours), and
# with the paper's mean over its own episodes.
#
# For the gated agent the script differs from the preset in two ways at once: the networks and the surprise
# (variant B, which has no threshold). The grid says whether that code's gated agent scores like the
# paper's; the next grid says which of the two changes makes the difference. Below the two sentences, how
# each of the era's runs ends (section 15.2's four words) beside the main grid's runs of its agent: look at
# how many solve and keep it.

# %%
print({agent: settings for agent, settings in ERAS["2020-04-10"][ENV].items()})
h1 = [compare_grid("h1-april-2020", "baseline", grid["baseline"], "H1, baseline at 400-300"),
      compare_grid("h1-april-2020", "gated", grid["gated"], "H1, gated at 400-300 (variant B)")]
display(Markdown("\n".join(h.sentence for h in h1)))

# how the era's runs end (section 15.2's words), beside the main grid's runs of the same agent
for kind in ("baseline", "gated"):
    era, training = finished("mountaincar-hypotheses/h1-april-2020", kind)
    if era and not training:
        for name, runs in (("10 April 2020", era), ("main grid", grid[kind])):
            ends = [run_life(r) for r in runs]
            print(f"{AGENT_LABELS[kind]}, {name}: " + ", ".join(f"{ends.count(x)} {x}" for x in LIVES)
                  + f" of {len(runs)}")

# %% [markdown]
# ### Which of the two changes (H1b)
#
# The grid `h1b-variant-b` trains ten gated runs (seeds 0–9) with the preset's 40-30 networks and variant B
# (`--surprise exp`), so each pair of grids differs in one setting: against the main grid's gated runs it
# measures variant B alone, and H1's gated runs against it measure the 400-300 networks alone (both with
# variant B). This agent is not only a hybrid of two grids: it is the gated agent the authors' script ran
# from 27 to 30 June 2020 (the table below, from the repository's history). The two differences below, each
# with its two-sided Welch p and 95 % interval, say which change lifts the gated agent, and the last line how
# its runs end. Ten runs of one seed range are not enough for a claim this large, so the grid goes on to
# seeds 10–29 (`--seeds 10-29`, the same command): once all twenty are committed and complete
# (`minimm.book.variant_b_seeds`), every variant-B number of this chapter is computed on the thirty runs,
# like the main grid's; the line after the two differences says whether they are.

# %%
display(Markdown("| commit | from | until | the gated agent's surprise | actor, critic |\n|---|---|---|---|---|\n"
                 + "\n".join(f"| `{c}` | {a} | {b} | {'variant B' if v == 'exp' else 'eq. 5 (variant A)'} | "
                              f"{h[0]}-{h[1]} |" for c, a, b, v, h in GATED_SURPRISE_HISTORY)))
b_seeds = variant_b_seeds()  # seeds 0-29 once 10-29 are all complete, else 0-9
h1b = compare_grid("h1b-variant-b", "gated", grid["gated"], "H1b, gated at 40-30 (variant B)", seeds=b_seeds)
display(Markdown(h1b.sentence))
variant_b, b_training = finished("mountaincar-hypotheses/h1b-variant-b", "gated", b_seeds)
era_gated, era_training = finished("mountaincar-hypotheses/h1-april-2020", "gated")
changes = None  # (change, difference, p, interval) for each of the two changes, once both grids are finished
if len(variant_b) >= 2 and not b_training and len(era_gated) >= 2 and not era_training:
    main_b, only_b, both = (np.array([run_score(r) for r in runs]) for runs in (grid["gated"], variant_b, era_gated))
    changes = [("variant B at 40-30 against the preset", only_b.mean() - main_b.mean(),
                welch_t_test(only_b, main_b, "two-sided").p_value, welch_interval(only_b, main_b)),
               ("400-300 networks against 40-30, both with variant B", both.mean() - only_b.mean(),
                welch_t_test(both, only_b, "two-sided").p_value, welch_interval(both, only_b))]
    for change, difference, p, (low, high) in changes:
        print(f"{change}: {difference:+.1f} [95 % CI {low:.1f}, {high:.1f}] (p = {p:.2g})")
    ends = [run_life(r) for r in variant_b]
    print("H1b's runs: " + ", ".join(f"{ends.count(x)} {x}" for x in LIVES) + f" of {len(variant_b)}")
h1b_more = compare_grid("h1b-variant-b", "gated", grid["gated"], "H1b, seeds 10–29", seeds=range(10, 30))
print(h1b_more.sentence.removeprefix("- "))
print(f"variant B's numbers in this chapter: seeds {b_seeds[0]}-{b_seeds[-1]}, {len(variant_b)} runs")

# %% [markdown]
# ### Variant B for the pure meta-critic (H1c)
#
# Had the paper's Mountain Car row been made with variant B, its pure meta-critic column would have paid
# variant B's surprise too. No script of 2020 has that agent; the grid `h1c-meta-critic-variant-b` trains ten
# pure meta-critic runs with `--surprise exp`, so that the paper's margin of the gated agent over the
# meta-critic can be read with both agents on variant B (the next section).

# %%
h1c = compare_grid("h1c-meta-critic-variant-b", "meta_critic", grid["meta_critic"], "H1c, meta-critic (variant B)")
display(Markdown(h1c.sentence))

# %% [markdown]
# ### Which surprise produced Table II?
#
# Variant B lifts *our* gated agent. Whether the paper's 82.9 came from it is another question, and three
# things bear on it. **The code's history** (the table above): the gated agent computed variant B in the
# commits of 10 April and of 27 June, eq. 5's form from 24 April to 27 June, and the paper's text gives
# eq. 5. **The levels**: every agent of ours is below the paper, the three that variant B cannot touch
# included (section 15.1), so a cause common to all four is needed anyway. **The margins**: a version of an
# agent can be told by the paper's differences between its agents as well as by its level. The cell sets
# the paper's margins of the gated agent over each other agent beside ours with the gated agent on eq. 5
# (the main grid) and on variant B (H1b), each with the normal-approximation z of our margin against the
# paper's (`margin_against_summaries`: the four means independent; the paper's ten runs each).

# %%
def margins(gated_scores, others):
    return {k: margin_against_summaries(gated_scores, others[k], PAPER["gated"], PAPER[k], PAPER_RUNS[ENV])
            for k in others}


score_of = {k: np.array([run_score(r) for r in members]) for k, members in grid.items()}
others = {k: score_of[k] for k in ("baseline", "forward_model", "meta_critic")}
fits = {"eq. 5": margins(score_of["gated"], others)}
if h1b.tested:
    fits["variant B"] = margins(np.array([run_score(r) for r in variant_b]), others)
    if h1c.tested:  # the meta-critic on variant B too
        h1c_runs, _ = finished("mountaincar-hypotheses/h1c-meta-critic-variant-b", "meta_critic")
        fits["variant B, meta-critic on B"] = margins(np.array([run_score(r) for r in variant_b]),
                                                      {"meta_critic": np.array([run_score(r) for r in h1c_runs])})
lines = ["| gated minus | paper | " + " | ".join(f"ours, gated on {v} (z)" for v in fits) + " |",
         "|---|---:|" + "---:|" * len(fits)]
for k in others:
    lines.append(f"| {AGENT_LABELS[k]} | {fits['eq. 5'][k].paper:+.1f} | " + " | ".join(
        f"{m[k].ours:+.1f} ({m[k].z:+.2f})" if k in m else "–" for m in fits.values()) + " |")
display(Markdown("\n".join(lines)))


def fitting(m):
    """The agents whose margin under one variant is within chance of the paper's (|z| < 1.96)."""
    return [k for k, x in m.items() if abs(x.z) < 1.96]


# %% [markdown]
# What to look at: the z columns. A margin within about two of the paper's (|z| < 1.96) fits it. The
# sentence below is computed from the table; the verdict on which variant produced Table II stays
# *undetermined* whatever it says, because the margins are indirect evidence and no run log of the paper's
# runs is in the authors' repository.

# %%
def margin_words(name, m):
    fit, miss = fitting(m), [k for k in m if k not in fitting(m)]
    return (f"With the gated agent on {name}, the paper's margins over the "
            + (" and the ".join(AGENT_LABELS[k] for k in fit) if fit else "none of the agents") + " fit ours"
            + ("" if not miss else ", and those over the " + " and the ".join(
                f"{AGENT_LABELS[k]} ({m[k].ours:+.1f} against {m[k].paper:+.1f}, z = {m[k].z:+.2f})" for k in miss)
               + " do not"))


history = {v: [(c, a, b) for c, a, b, x, _ in GATED_SURPRISE_HISTORY if x == v] for v in ("exp", "eq5")}
which_variant = (
    "**Which surprise produced Table II: undetermined.** "
    + (f"Variant B lifts our gated agent by {changes[0][1]:+.1f} (p = {changes[0][2]:.2g}). " if changes else "")
    + "The authors' gated agent computed variant B in the commits of "
    + " and ".join(f"{a} (`{c}`)" for c, a, _ in history["exp"]) + ", eq. 5's form from "
    + " to ".join(x for c, a, b in history["eq5"] for x in (a, b)) + "; the paper's text gives eq. 5. "
    + ". ".join(margin_words(name, m) for name, m in fits.items()) + ". "
    + f"Every agent is below the paper (by {min(gaps):.0f} to {max(gaps):.0f} points), the three that variant B "
    "cannot touch included, so a common cause is needed anyway; and the best ten of our thirty eq.-5 gated runs "
    f"score {best_ten['gated'][0]:.1f} ± {best_ten['gated'][1]:.1f}, the paper's {PAPER['gated'][0]} ± "
    f"{PAPER['gated'][1]}.")
display(Markdown(which_variant))

# %% [markdown]
# ### A longer budget for the forward model (H5)
#
# The one budget the authors' code wrote down and no grid here has tried is the forward-model agent's 2,000
# episodes (10 and 24 April; from 24 May the budgets came from the command line and are not recorded). Our
# forward-model runs still climb over their 1,000 episodes, so a longer run scores more on average. The grid
# `h5-forward-model-2000` trains ten forward-model runs of 2,000 episodes; they are compared with ours over
# their first 1,000 episodes (equal budgets), and with the paper's 64.4 over all 2,000.

# %%
h5 = compare_grid("h5-forward-model-2000", "forward_model", grid["forward_model"], "H5, forward model, 2,000 episodes")
display(Markdown(h5.sentence))
quarters = np.array([[np.mean(q) for q in np.array_split(r.records["test_return"], 4)] for r in grid["forward_model"]])
print("our forward-model runs by quarter of their 1,000 episodes: "
      + ", ".join(f"{q:.1f}" for q in quarters.mean(axis=0)))

# %% [markdown]
# ## 15.6 H2: a patched environment
#
# The visualisers of the 2020 Mountain Car script, and from 24 April its gated agent's training loop
# (`visualize_metalearner_model`, called after every test episode), call `env.set_state(s)`. Reading the
# 2020 gym release (gym 0.17.3, `gym/envs/classic_control/continuous_mountain_car.py`) settles two
# questions:
#
# - **`set_state` does not exist there**, nor in `gym.Env` or the `TimeLimit` wrapper (only the MuJoCo
#   environments define one). The gated script as committed would stop with an `AttributeError` after its
#   first test episode, so its runs were made with a patched environment or with the visualiser switched
#   off; the repository holds neither.
# - **The dynamics and the reward are gymnasium 1.4's, line for line**: the same force, gravity term,
#   clipping of speed and position, goal test ($x \ge 0.45$, $v \ge 0$), +100 at the goal, $-0.1\,a^2$ on the
#   unclipped action, start in $[-0.6, -0.4]$ at rest, 999-step limit. The one difference is that gym 0.17.3
#   keeps the state in float64 where gymnasium rounds it to float32 after every step. No committed grid
#   trains with a float64 state, so what that rounding changes is not measured here.
#
# What `set_state` could change is limited by where it is called: after the test episode and before the
# next training episode's `env.reset()`, which sets the state and the time limit's counter afresh. Whatever
# the patch set, the next episode started from `reset`. **H2: no evidence for it**: the dynamics and the
# reward are identical, and the baseline's loop never calls `set_state`; but no grid tested it, so two things
# stay untested: the float64 state, and whatever else the unknown patch changed.

# %% [markdown]
# ## 15.7 The claim "gated best", at every finished run
#
# The paper's claim is that the gated agent is the best of the four. With every finished run per agent:

# %%
found = [c for c in claims(main_runs) if c.environment == ENV]
print(format_claims(found))


# The words are the library's (minimm.analysis.verdicts): each comparison's from its raw p-values, the
# claim's by the intersection-union test over them.
verdicts = {c.other: c.verdict for c in found[0].comparisons} if found else {}
claim_word = found[0].verdict if found else "inconclusive"
print("in three words, comparison by comparison:", {AGENT_LABELS[k]: v for k, v in verdicts.items()})
gated = np.array([run_score(r) for r in grid["gated"]])
needed, ahead = {}, {}
for k in ("baseline", "forward_model", "meta_critic"):
    other = np.array([run_score(r) for r in grid[k]])
    delta = ahead[k] = gated.mean() - other.mean()
    pooled = np.sqrt((gated.var(ddof=1) + other.var(ddof=1)) / 2)
    # runs per agent for a one-sided test at 5 % to see this difference with probability 0.8 (normal approx.)
    needed[k] = int(np.ceil(2 * ((stats.norm.ppf(0.95) + stats.norm.ppf(0.8)) * pooled / delta) ** 2)) if delta > 0 else None
    print(f"gated - {AGENT_LABELS[k]}: {delta:+.1f}; "
          + (f"runs per agent to detect it with power 0.8: {needed[k]}" if delta > 0 else "the gated agent is not ahead"))

# %% [markdown]
# ## 15.8 What we now know, and what is left
#
# The summary below is generated from the cells above.

# %%
def which_change(changes):
    """In words, what each of H1's two changes does to the gated agent, read at α = 0.05 two-sided."""
    (_, d_b, p_b, _), (_, d_n, p_n, _) = changes
    words = []
    for name, verb, d, p in (("variant B", "s", d_b, p_b), ("the 400-300 networks", "", d_n, p_n)):
        effect = ("lift" if d > 0 else "lower") + verb + " it" if p < 0.05 else "make" + verb + " no difference these runs can detect"
        words.append(f"{name} {effect}")
    return "; ".join(words)


def summary():
    worst = max(all_rows, key=lambda row: row["p"])
    never_base = lives["baseline"].count("never")
    never_mot = sum(lives[k].count("never") for k in grid if k != "baseline")
    n_mot = sum(N[k] for k in grid if k != "baseline")
    undecided = {k: v for k, v in needed.items() if v and verdicts.get(k) != "supported"}
    sooner, often = confirm["sooner"], confirm["more often"]
    lines = [
        f"- **The gap is real.** With {min(N.values())}–{max(N.values())} runs per agent, the largest Welch p "
        f"against the paper's summaries is {worst['p']:.2g} ({AGENT_LABELS[worst['kind']]}); {chance_words}.",
        f"- **Escaping the trap.** {never_base} of {N['baseline']} baseline runs never reach the goal, against "
        f"{never_mot} of {n_mot} motivated runs (all seeds, exploratory). On the confirmatory seeds "
        f"{EXPLORATORY_SEEDS[ENV]}–29 ({n_confirm} runs per agent), every motivated agent sooner: *{sooner[0]}* "
        f"(intersection–union p = {sooner[1]:.2g}); more often: *{often[0]}* (p = {often[1]:.2g}) (section 15.2).",
        f"- {h4.verdict}",
        *(f"- {h.verdict}" for h in h1),
        f"- {h1b.verdict}",
        *([] if changes is None else ["- **Which change lifts the gated agent**: " + "; ".join(
            f"{change}, {difference:+.1f} [95 % CI {low:.1f}, {high:.1f}] (p = {p:.2g})"
            for change, difference, p, (low, high) in changes) + ": " + which_change(changes) + "."]),
        f"- {h1b_more.verdict}",
        f"- {h1c.verdict}",
        "- **Which surprise produced Table II**: undetermined (section 15.5, the margins and the code's history).",
        f"- {h5.verdict}",
        "- **H2.** No evidence for it: the 2020 environment's dynamics and reward are gymnasium's, and every "
        "episode starts from `reset` whatever `set_state` did; the float64 state and the patch are untested "
        "(section 15.6).",
        f"- **The gated agent** scores {score_of['gated'].mean():.1f}; the claim that it is best is "
        f"**{claim_word}** (" + ", ".join(f"against the {AGENT_LABELS[k]}: {v}" for k, v in verdicts.items()) + ")."
        + ("" if not undecided else " Deciding the rest at the observed differences would take about "
           + ", ".join(f"{v} runs per agent against the {AGENT_LABELS[k]}" for k, v in undecided.items()) + ".")
        + "".join(f" Against the {AGENT_LABELS[k]} the gated agent is behind ({ahead[k]:+.1f}): at that difference "
                  "no number of runs would support the claim." for k, v in needed.items() if v is None),
    ]
    return "\n".join(lines)


display(Markdown(summary()))

# %% [markdown]
# **What is left.** Once every cause that a grid can test has been tested, the gap's explanations that
# remain, most plausible first, each with its evidence, are below (generated from the cells above). One thing
# would decide between them: the authors' run logs, or the script and command lines that made Table II's
# Mountain Car row. Appendix {doc}`I <report_to_authors>` asks for them.

# %%
fm_gap = PAPER["forward_model"][0] - score_of["forward_model"].mean()
late = quarters.mean(axis=0)[-1]  # the forward model's last-quarter level, held for 1,000 more episodes
fm_2000 = (score_of["forward_model"].mean() + late) / 2
left = [
    "1. **The reported runs are a subset, or a better batch, of more runs.** Our best ten of thirty reproduce the "
    "paper's whole row, level and spread, for all four agents: " + "; ".join(
        f"{AGENT_LABELS[k]} {m:.1f} ± {sd:.1f} (paper {PAPER[k][0]} ± {PAPER[k][1]})" for k, (m, sd, _) in best_ten.items())
    + ". The code ran its trials in batches whose counts changed (7, 3 and 9; then 5; then from the command line), "
    "and no log is committed. Nothing in the paper says runs were left out.",
    "2. **The row came from code not in the repository.** Its pure meta-critic column has no code in any 2020 "
    "commit; after 30 June the committed Mountain Car script cannot run its motivated agents; the paper's other "
    "rows use code of July and August. Such code could explain any level.",
    "3. **Longer budgets.** The forward model's 2,000 episodes are the one budget the code wrote down; "
    + (h5.verdict.split(": ", 1)[1] if h5.tested else
       f"{h5.status}. If our forward model held its last-quarter level ({late:.1f}) for 1,000 more episodes it "
       f"would average about {fm_2000:.0f} over 2,000, {(fm_2000 - score_of['forward_model'].mean()) / fm_gap * 100:.0f} % "
       f"of its {fm_gap:.1f}-point gap to the paper's {PAPER['forward_model'][0]}"),
    "4. **The 2020 environment's float64 state** (H2, low plausibility): the dynamics are identical and the "
    "baseline never calls `set_state`; no grid has trained on a float64 state.",
]
display(Markdown("\n".join(left)))

# %% [markdown]
# ## Summary
#
# - A gap to a paper is a list of hypotheses, each with a grid that can reject it; this chapter's are the
#   2020 code's earlier networks and reward (H1, H1b, H1c), its environment (H2), a selection of runs (H3),
#   its minibatches (H4) and its longer budgets (H5).
# - A Mountain Car run is mostly its first success and whether it keeps it; the exploration endpoint
#   measures that directly, and its confirmatory test rests on the runs trained after it was fixed.
# - Whether one agent is "best" needs far more runs than the paper's ten when runs are as spread as ours.
# - A change that moves our agent towards the paper's number is not thereby the paper's setting: section
#   15.5 sets the paper's margins between agents beside ours to ask which surprise it ran, and leaves the
#   answer undetermined.
#
# ## Exercises
#
# ### Exercise 1: the idle trap by hand [1 points]
#
# Write `never_reached(lengths, limit=999)`, which returns True when none of a run's test episode lengths
# is below the limit (the run never reached the goal), and check it against `minimm.analysis.endpoints.run_life` on
# every baseline run of the grid.

# %%
def never_reached(lengths, limit=999):
    """True when no test episode length is below ``limit``: the run never reached the goal."""
    raise NotImplementedError

# %% tags=["solution", "hide-cell"]
def never_reached(lengths, limit=999):
    return not any(length < limit for length in lengths)

# %% tags=["check"]
for r in grid["baseline"]:
    assert never_reached(r.records["test_length"]) == (run_life(r) == "never"), f"seed {r.config.seed}"
assert never_reached([999, 999]) and not never_reached([999, 400])
print("never_reached agrees with run_life on every baseline run")

# %% [markdown]
# ## Quiz
#
# Questions to answer without running code (the answers are in the instructor's edition).
#
# 1. Name the hypotheses this chapter tests for the gap to the paper.
# 2. Why was the exploration endpoint tested on seeds other than the ones that suggested it?
# 3. Why does deciding which agent is best need far more runs than the paper's ten here?

# %% [markdown] tags=["quiz-answers"]
# :::{admonition} Answers
# :class: dropdown
#
# 1. H1, the 2020 code's earlier networks and reward (H1b and H1c take its surprise alone); H2, its
#    environment; H3, a selection of runs; H4, its minibatches (drawn without replacement); H5, the forward
#    model's longer budget.
# 2. An endpoint, or a test of it, chosen after looking at runs would be tested on the data that chose it;
#    only runs trained after both were fixed (seeds 20–29) give a test whose p-value means what it says.
# 3. The runs are widely spread compared with the differences between agents, and the runs needed grow with
#    the square of spread over difference.
# :::
