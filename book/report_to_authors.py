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
# # I. A report to the authors
#
# A note for the authors' repository (github.com/Iskandor/MotivationModels), as an issue would carry it. Its
# numbers are generated from the committed runs of `book/results/`.

# %% tags=["hide-input"]
import numpy as np
from IPython.display import Markdown, display

from minimm.analysis.scores import run_score
from minimm.analysis.statistics import margin_against_summaries, welch_against_summary
from minimm.book import VARIANT_B_GRID, book_results, compare_hypothesis, variant_b_seeds
from minimm.kinds import AGENT_LABELS
from minimm.paper.facts import PAPER_RUNS, PAPER_TABLE_II
from minimm.run.records import load_experiment
from minimm.figures import use_column_figures

use_column_figures()  # every figure at the column's width, its text at least 9 pt

KINDS = ("baseline", "forward_model", "meta_critic", "gated")
PAPER = PAPER_TABLE_II["mountaincar"]
runs = load_experiment(book_results("mountaincar"))
score = {k: np.array([run_score(r) for r in runs if r.config.agent == k]) for k in KINDS}
n = len(score["baseline"])
gated_runs = [r for r in runs if r.config.agent == "gated"]
h1b = compare_hypothesis(VARIANT_B_GRID, "gated", gated_runs, "variant B", seeds=variant_b_seeds())
h1 = compare_hypothesis("mountaincar-hypotheses/h1-april-2020", "gated", gated_runs, "10 April")
h4 = compare_hypothesis("mountaincar-hypotheses/h4-distinct-minibatches", "baseline",
                        [r for r in runs if r.config.agent == "baseline" and r.config.seed < 20], "distinct minibatches")
best = {k: np.sort(v)[::-1][:PAPER_RUNS["mountaincar"]] for k, v in score.items()}
worst_p = max(welch_against_summary(v, *PAPER[k], PAPER_RUNS["mountaincar"]) for k, v in score.items())
lunar = load_experiment(book_results("lunarlander"))
ll_fm = np.array([run_score(r) for r in lunar if r.config.agent == "forward_model"])
ll_paper = PAPER_TABLE_II["lunarlander"]["forward_model"]


def margins_fit(gated_scores):
    """The agents over which the paper's margin of the gated agent fits ours (|z| < 1.96, chapter 15)."""
    return [k for k in KINDS[:3] if abs(margin_against_summaries(gated_scores, score[k], PAPER["gated"], PAPER[k],
                                                                 PAPER_RUNS["mountaincar"]).z) < 1.96]


def fit_words(fit):
    return f"{len(fit)} of the 3 others" + (f" (the {' and the '.join(AGENT_LABELS[k] for k in fit)})" if fit else "")


fit_a = margins_fit(score["gated"])
only_b = (np.array([run_score(r) for r in load_experiment(book_results(VARIANT_B_GRID))
                    if r.config.agent == "gated" and r.config.seed in variant_b_seeds()]) if h1b.tested else None)
fit_b = margins_fit(only_b) if only_b is not None else None

# %%
ours = "; ".join(f"{AGENT_LABELS[k]} {v.mean():.1f} ± {v.std(ddof=1):.1f} (yours {PAPER[k][0]} ± {PAPER[k][1]})"
                 for k, v in score.items())
ran = [f"{n} runs of 1,000 episodes of each of the four agents at your code's settings"]
if h1.tested:
    ran.append(f"{h1.runs} gated runs with the settings of your script of 10 April 2020 (400-300 networks, its "
               f"surprise), which score {h1.score:.1f}")
if h1b.tested:
    ran.append(f"{h1b.runs} gated runs with that surprise and the 40-30 networks, the agent of your script of "
               f"27–30 June, which score {h1b.score:.1f}")
if h4.tested:
    ran.append(f"{h4.runs} baseline runs drawing minibatches without replacement as `random.sample` does "
               f"({h4.difference:+.1f} against ours of the same seeds, p = {h4.p_value:.2g})".replace("-", "−"))
variant = ("" if fit_b is None else
           f" The surprise of 10 April and 27–30 June (max(tanh e, exp|e − ẽ| − 1)) lifts our gated agent to "
           f"{h1b.score:.1f}, but the margins between your agents' means fit ours with eq. 5 for {fit_words(fit_a)} "
           f"and with that surprise for {fit_words(fit_b)}, so we cannot tell which of the two "
           "produced the table.")
display(Markdown(f"""**Title: Reproducing Table II's Mountain Car row: could you share the run logs or the command lines?**

Dear authors, thank you for publishing your code with the paper; it let us replicate far more than the text
alone would have. We re-implemented the four agents of Table I from the paper and your code of 24 April –
30 June 2020 (`DDPG_MountainCar.py`: 40-30 networks, your learning rates, the Ornstein–Uhlenbeck noise with
μ = 0.4, the time limit as terminal, one noise-free test episode after each training episode), and checked
our update against an agent written your code's way.

**What we ran.** {"; ".join(ran)}.

**What matched.** Every protocol item we could read in the script (noise, reset, reward, time limit, test
protocol, warm-up, batch, τ, γ, initialisation, action bounds). On Lunar Lander our forward-model agent scores
{ll_fm.mean():.1f} over {len(ll_fm)} runs, yours {ll_paper[0]}.

**What did not.** On Mountain Car every agent scores below Table II (Welch's test against your summaries,
p ≤ {worst_p:.1g} for each). Over {n} runs of 1,000 episodes per agent: {ours}.{variant} The best ten of our
{n} runs of each agent come close to your whole row: """ + "; ".join(f"{AGENT_LABELS[k]} {v.mean():.1f} ± {v.std(ddof=1):.1f}"
                                                    for k, v in best.items()) + """.

**What we would need.** Any of: the logs (or the saved returns) of the runs behind Table II's Mountain Car
row; the command lines, with the episodes per run (from 24 May they come from the command line); the code of
the pure meta-critic agent of that row, which no 2020 commit has; and whether the reported runs were all the
runs made, or a selection. Our findings, with every test, are in chapter 15 of this book. Thank you."""))

# %% [markdown]
# ## Exercises
#
# ### Exercise 1: what a log would settle [2 points]
#
# Write `best_k(scores, k)`, the mean and standard deviation (ddof 1) of the `k` highest of `scores`, and
# check it on our gated runs against the report's numbers.

# %%
def best_k(scores, k):
    """Mean and std (ddof 1) of the k highest scores."""
    raise NotImplementedError

# %% tags=["solution", "hide-cell"]
def best_k(scores, k):
    top = np.sort(np.asarray(scores))[::-1][:k]
    return top.mean(), top.std(ddof=1)

# %% tags=["check"]
m, sd = best_k(score["gated"], 10)
assert np.isclose(m, best["gated"].mean()) and np.isclose(sd, best["gated"].std(ddof=1))
print(f"the best ten gated runs: {m:.1f} ± {sd:.1f}")

# %% [markdown]
# ## Quiz
#
# 1. Why does the report ask for the run logs rather than for more code?
# 2. What would it mean if the paper's runs were a selection of the runs made?
# 3. Why does the report say what matched as well as what did not?

# %% [markdown] tags=["quiz-answers"]
# :::{admonition} Answers
# :class: dropdown
#
# 1. Every protocol item of the code matches ours; what is left (a selection of runs, other code, other
#    budgets) is recorded only in the logs and command lines.
# 2. That Table II describes the best runs, not a typical one: our best ten of thirty come close to it.
# 3. So that the authors know what is settled and need answer only what is not.
# :::
