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
# # 10. RND and ICM as agent kinds
#
# Chapter {doc}`9 <09_landscape>` walks the paper's §II map on a toy world. Two of the paper's
# neighbours on that map are also agent kinds of `minimm`: random network distillation
# {cite:p}`burda2019`, a novelty signal, and the intrinsic curiosity module {cite:p}`pathak2017`, a
# prediction error in a learnt feature space. This chapter states their rewards as their authors' released
# code computes them, checks RND's reward of a few transitions by hand against the library's, trains both
# beside the paper's agents on Mountain Car, and reads the grid that compares them with the paper's four at
# the paper's budget.
#
# **Learning objectives.** After this chapter you can
#
# - state the rewards of RND and ICM, and how each differs from the paper's forward model (eq. 2): what it
#   predicts, and from what;
# - compute RND's reward of a transition by hand from an agent's networks and running statistics, and match
#   it to the library's;
# - train RND and ICM agents with `minimm` (`preset("mountaincar", "rnd")`) in one population with the
#   paper's kinds, and read their intrinsic returns;
# - read the landscape grid beside the paper's four: Table II's score and the share of runs that ever
#   reach the goal.

# %% tags=["hide-input"]
import matplotlib.pyplot as plt
import numpy as np
import torch
from IPython.display import Markdown, display

from minimm.agent.population import PopulationAgent
from minimm.analysis.landscape import landscape_findings, landscape_table
from minimm.book import book_results, budget, fast_mode
from minimm.presets import format_preset_differences, landscape_grid_settings, preset
from minimm.core.networks import mlp_forward
from minimm.core.rnd import split_stats
from minimm.run.records import load_experiment
from minimm.run.trainer import Trainer
from minimm.figures import use_column_figures

use_column_figures()  # every figure at the column's width, its text at least 9 pt

torch.set_num_threads(1)  # the networks are tiny: a second thread only costs synchronisation
print("fast mode:", "on (MINIMM_FAST=1): shorter runs" if fast_mode() else "off: the full runs below")

# %% [markdown]
# ## 10.1 Two neighbours as kinds of the library
#
# Each of the two is one registered class of chapter 8's interface (`minimm.core.motivations`), and each
# computes by default what its authors' released code computes:
#
# - **`rnd`** (`minimm.core.rnd`): a predictor $\hat f$ regresses onto a fixed random network $f$, both
#   reading the next state *whitened*, $x' = \mathrm{clip}\big((s' - μ_s)/σ_s, -5, 5\big)$ per component, with
#   $μ_s, σ_s$ the running mean and standard deviation of the next states the agent has met. The error is
#   $e = \lVert \hat f(x') - f(x')\rVert^2 / k$ over the $k = 16$ outputs, and the reward is $e / σ_R$,
#   $σ_R$ the running standard deviation of the discounted sum $R \leftarrow 0.99\,R + e$ of the agent's
#   errors {cite:p}`burda2019`. It sees only the next state: novelty, not prediction of the dynamics.
# - **`icm`** (`minimm.core.icm`): an encoder φ, an inverse model predicting $a_t$ from
#   $(φ(s_t), φ(s_{t+1}))$ and a forward model predicting $φ(s_{t+1})$ from $(φ(s_t), a_t)$, trained on
#   $(1-β)L_I + βL_F$ with β = 0.2 at ten times the actor's learning rate; the reward is
#   $\tanh\big(\tfrac{η}{2}\lVert \hatφ(s_{t+1}) - φ(s_{t+1})\rVert^2\big)$ with η = 0.01 {cite:p}`pathak2017`
#   (`icm_eta`; at that scale the tanh changes the reward by under 1 % wherever it is below 0.17). Both of
#   its models read the action the environment executed, the stored one clipped to [−1, 1]: the buffer
#   keeps the actor's action plus its exploration noise, which exceeds 1 where the actor saturates, and
#   the inverse model's tanh outputs could not fit it.
#
# The paper's forward model (chapter 6) predicts the next state itself from $(s_t, a_t)$; ICM predicts
# only the features its inverse model needs to tell the action, and RND predicts no dynamics at all. On
# the map of section 9.1, ICM is a prediction error and RND a novelty signal.
#
# Why RND whitens: Mountain Car's position spans [−1.2, 0.6] and its velocity ±0.07, so a random network
# of the raw state varies across the velocity's range about 0.07 times as much as across the position's
# (the median over 30 of the library's target networks: mean absolute slope times the range; quartiles
# 0.06 and 0.09), and its squared error about 0.005 times: without whitening, RND is nearly a bonus for
# new *positions*. Why it
# divides by $σ_R$: the reward keeps a scale the critic can follow however large the raw errors are,
# without bounding it. RND's statistics are a module state beside its networks (`rnd_stats`), stored and
# checkpointed with them; they start from the agent's first step, where Burda et al.'s start from the steps
# of a random agent, and take in one transition per step (`minimm.core.rnd` gives the order).
#
# **The committed landscape grid computes other versions.** Its runs (`book/results/landscape`, section
# 10.4) pay RND $\tanh(e)$ of the raw state, and ICM with η = 1 on the stored action, at the forward
# model's learning rate: `landscape_grid_settings(env, kind)` gives those settings, and a run file
# written without the new settings reads as them. Beside the defaults, they are an ablation of both kinds'
# normalisations and constants.

# %% [markdown]
# ## 10.2 RND's reward by hand
#
# An RND agent that has met twenty transitions near the valley's floor, and its reward of three more computed
# by hand from its two networks and its statistics, against the library's; then the same for the grid's
# version, $\tanh(e)$ of the raw state, after the same twenty transitions:

# %%
probe = preset("mountaincar", "rnd", seed=0, compile=False, dtype="float64")
agent = PopulationAgent([probe], 2, 1)
grid_probe = PopulationAgent([probe.replace(**landscape_grid_settings("mountaincar", "rnd"))], 2, 1)
rng = np.random.default_rng(0)
for _ in range(20):  # the same twenty transitions near the valley's floor for both; the statistics take in each
    s0 = np.column_stack([rng.uniform(-0.6, -0.4, 1), rng.uniform(-0.01, 0.01, 1)])
    a0 = rng.uniform(-1, 1, (1, 1))
    for learner in (agent, grid_probe):
        learner.observe([0], s0, a0, np.zeros(1), s0 + [0.002, 0.0005], np.zeros(1))
s = np.array([[-0.5, 0.0], [-1.1, 0.05], [0.4, -0.02]])
a, s2 = np.zeros((3, 1)), s + np.array([0.01, 0.001])
stats = {k: v[0] for k, v in split_stats(agent.nets["rnd_stats"], 2).items()}
x = ((torch.as_tensor(s2) - stats["obs_mean"]) / stats["obs_var"].sqrt()).clamp(-5, 5)[None]
e = (mlp_forward(agent.nets["rnd_predictor"], agent.specs["rnd_predictor"], x)
     - mlp_forward(agent.nets["rnd_target"], agent.specs["rnd_target"], x)).pow(2).mean(-1)[0]
by_hand = e / stats["ret_var"].sqrt()
np.testing.assert_allclose(agent.evaluate(0, s, a, s2)["intrinsic"], by_hand.numpy(), rtol=1e-12)
print("whitened next states:", np.round(x[0].numpy(), 2).tolist())
print("RND reward by hand:", np.round(by_hand.numpy(), 4), "= the library's")

raw = torch.as_tensor(s2)[None]
grid_by_hand = (mlp_forward(grid_probe.nets["rnd_predictor"], grid_probe.specs["rnd_predictor"], raw)
                - mlp_forward(grid_probe.nets["rnd_target"], grid_probe.specs["rnd_target"], raw)).pow(2).mean(-1).tanh()[0]
np.testing.assert_allclose(grid_probe.evaluate(0, s, a, s2)["intrinsic"], grid_by_hand.numpy(), rtol=1e-12)
print("the grid's RND reward by hand:", np.round(grid_by_hand.numpy(), 4), "= the library's")

# %% [markdown]
# The first of the three states lies among the twenty the agent has met and whitens to components near 0;
# the other two lie more than five of the seen states' standard deviations away, in position and (the
# second) in velocity, and are clipped at ±5: to RND they are as new as a state can be along those
# components, and they pay about 14 and 7 times the first's reward. The grid's version, on the raw
# state, pays the three within a quarter of each other: its error barely tells the far states from the
# familiar one.

# %% [markdown]
# ## 10.3 A small population on Mountain Car
#
# The baseline, the forward-model agent and the two new kinds on Mountain Car, trained together (kinds
# that read different modules share a population; each agent trains as it would alone,
# `tests/test_landscape_agents.py`).

# %%
EPISODES = budget(full=6, fast=2)
STEPS = budget(full=300, fast=200)  # episodes cut short: the signals' shapes show within a few hundred steps
KINDS = ("baseline", "forward_model", "rnd", "icm")
demo_seeds = range(budget(full=2, fast=1))
# Eager: at this size a cold compile would cost more than it saves.
configs = [preset("mountaincar", k, seed=seed, episodes=EPISODES, max_episode_steps=STEPS, compile=False,
                  checkpoint_every=0) for k in KINDS for seed in demo_seeds]
with Trainer(configs) as trainer:
    demo = trainer.run()
print(f"budget: {len(configs)} runs x {EPISODES} episodes of at most {STEPS} steps")
first = {run.config.agent: run.records["intrinsic_return"][0] for run in demo}
assert first["baseline"] == 0 and all(first[k] > 0 for k in ("forward_model", "rnd", "icm"))

# %% tags=["hide-input"] mystnb={"image": {"alt": "Mountain Car demo: intrinsic return of each training episode and noise-free test return per episode for the baseline, forward-model, RND and ICM agents."}}
fig, axes = plt.subplots(1, 2, figsize=(11, 3.4))
for run in demo:
    r, kind = run.records, run.config.agent
    colour, episode = f"C{KINDS.index(kind)}", np.arange(1, len(run.records["test_return"]) + 1)
    axes[0].plot(episode, r["intrinsic_return"], color=colour, marker="o", ms=3, label=kind)
    axes[1].plot(episode, r["test_return"], color=colour, marker="o", ms=3, label=kind)
axes[0].set_ylabel("intrinsic return of the training episode")
axes[1].set_ylabel("test return (no noise, no intrinsic reward)")
for ax in axes:
    ax.set_xlabel("episode")
handles, labels = axes[0].get_legend_handles_labels()
axes[0].legend(dict(zip(labels, handles)).values(), dict(zip(labels, handles)).keys(), fontsize=8)
plt.tight_layout()
plt.show()

# %% [markdown]
# **What to look at.** Left, each kind's intrinsic return per training episode: the baseline's is 0, the
# others' positive, each on its own scale: the forward model's and ICM's are squashed errors (ICM's a
# hundredth of its error's size, η = 0.01), RND's are errors in units of its own running scale $σ_R$.
# Right, the test returns. With this budget the demo shows that the
# kinds train and how their signals behave, not which explores best: that takes the grid of section
# 10.4. Its episodes are cut short, so a run rarely reaches the goal here; in fast mode there are two
# per run.

# %% [markdown]
# ## 10.4 The full comparison
#
# Thirty seeds of each new kind at the paper's Mountain Car preset, to set beside the committed runs of
# the paper's four (chapter 14). The committed grid, `book/results/landscape`, is the two kinds at the
# grid's settings of section 10.1 (RND's reward $\tanh(e)$ of the raw state; ICM's η = 1 on the stored
# action, at the forward model's rate):
#
# ```bash
# minimm replicate mountaincar --agents rnd,icm --seeds 0-29 --out book/results/landscape \
#     --rnd-obs-norm none --rnd-reward-norm squash --icm-eta 1 --icm-actions stored --lr-fm 2e-4
# ```
#
# The same grid at the kinds' defaults, their papers' versions, is the command without the five settings
# and with another `--out`; `book/results/landscape/README.md` gives both commands and their measured cost.
# The cell below sets the committed runs beside the paper's four agents of the same seeds (chapter 14's
# grid), after a line that says where their settings differ from the presets: Table II with the runs that
# ever reach the goal, then each new kind against the baseline and the gated agent on the score (Welch's
# two-sided test: the paper claims nothing about these kinds, so both directions count) and on the
# exploration endpoint against the baseline (Fisher's one-sided test, as for the paper's agents in
# chapter 14).

# %%
LANDSCAPE = book_results("landscape")
NEW_KINDS = ("rnd", "icm")
landscape = load_experiment(LANDSCAPE)
if landscape and all(r.complete for r in landscape):
    print(format_preset_differences([r.config for r in landscape]))
    seeds = {r.config.seed for r in landscape}
    beside = [r for r in load_experiment(book_results("mountaincar")) if r.config.seed in seeds] + landscape
    display(Markdown(landscape_table(beside, ("baseline", "forward_model", "meta_critic", "gated", *NEW_KINDS))))
    display(Markdown("\n".join(f"- {line}" for line in landscape_findings(beside, NEW_KINDS))))
else:
    print(f"{LANDSCAPE}: {sum(r.complete for r in landscape)} of 60 runs complete; the table and the "
          "comparisons appear here once every run has its 1,000 episodes")

# %% [markdown]
# What to look at: the line above the table, then the column of runs that ever reach the goal. The line
# names the settings in which these runs are not the kinds' defaults: the rows RND and ICM are the grid's
# versions, not their papers'. The paper's hypothesis is that an intrinsic reward helps the agent escape
# the trap of standing still; compare the two new kinds' count with the baseline's and with the paper's
# three motivated agents', then read the findings under the table for whether a difference is decided at
# these thirty runs. Each kind runs at one setting of its reward, untuned for Mountain Car, so a kind that
# escapes less often here says how that setting behaves, not how the method would with a scale chosen for
# this task, nor how its paper's version does.

# %% [markdown]
# ## Summary
#
# - RND pays for the novelty of the next state, the error of a predictor of a fixed random network; ICM
#   pays for a forward model's error in a feature space that an inverse model shapes. The paper's
#   forward model predicts the next state itself.
# - Both are agent kinds of `minimm` (`rnd`, `icm`), one class each, by default as their authors' code
#   computes them: RND on whitened states, its reward over the running std of its discounted sum; ICM
#   with η = 0.01, on the executed action, at ten times the actor's rate. They share populations with the
#   paper's kinds and train with `minimm train --agent rnd` or `minimm replicate --agents rnd,icm`.
# - The committed landscape grid runs other settings of both (RND's reward squashed on raw states, ICM's
#   η = 1 on the stored action): an ablation of the defaults, named by `landscape_grid_settings`.
# - RND's reward by hand equals the library's. Which kind explores best takes a 30-seed grid, read by
#   Table II's score and the share of runs that ever reach the goal.

# %% [markdown]
# ## Exercises
#
# The exercise gives you a function to complete: its body raises `NotImplementedError` until you write
# it. The solution cell after it is hidden in the book and removed from the student notebooks; the check
# cell below it calls your function by name and tests it against a known answer. The project's open part
# is graded by hand against the rubric of the course map.

# %% [markdown]
# ### Exercise 1 (project): RND and ICM at scale [10 points]
#
# Run the grid of section 10.4 (or a part of it, `--seeds 0-9`), then compare the new kinds with the
# paper's four with the tools of {doc}`13_compare_agents`: Table II's score, and the exploration endpoint of
# {doc}`15_mountaincar_gap` (runs that never reach the goal). Complete `fraction_that_reach(first_success)`
# for the endpoint: given each run's first test episode that reached the goal (`-1` for none), the share
# of runs that did.

# %%
def fraction_that_reach(first_success: np.ndarray) -> float:
    """The share of runs whose first success is an episode (not -1)."""
    raise NotImplementedError("Exercise 1: the share of entries that are not -1")


# %% tags=["solution", "hide-cell"]
def fraction_that_reach(first_success: np.ndarray) -> float:
    """The share of runs whose first success is an episode (not -1)."""
    return float((np.asarray(first_success) >= 0).mean())


# %% tags=["check"]
assert fraction_that_reach(np.array([3, -1, 40, -1])) == 0.5
assert fraction_that_reach(np.array([-1, -1])) == 0.0
print("fraction_that_reach passes")

# %% [markdown]
# ## Quiz
#
# Questions to answer without running code (the answers are in the instructor's edition).
#
# 1. What does RND's predictor learn to match, and why does its error fall on a next state seen often,
#    however random the transition that led there?
# 2. Which of ICM's losses trains its encoder, and what would go wrong if the forward loss alone did?
# 3. The committed landscape grid squashes RND's error with tanh, on the raw state. What does the kind's
#    default do instead, and what does each of its two changes buy on Mountain Car?
# 4. Mountain Car has no noisy TV. What can the landscape grid of section 10.4 show about RND and ICM,
#    and what can it not?

# %% [markdown] tags=["quiz-answers"]
# :::{admonition} Answers
# :class: dropdown
#
# 1. A fixed, randomly initialised network of the next state. Its target is a deterministic function of
#    that state, so the error measures how new the state is, not how unpredictable the transition was:
#    once a state has been seen often, its error is low whatever led there.
# 2. The inverse loss, weighted $1-\beta$ (here, as in Pathak et al.'s code, the forward loss too, weighted
#    $\beta$). Trained by the forward loss alone, the encoder could map every state to one point and make
#    the error vanish; the inverse loss keeps the features the action changes.
# 3. It whitens the next state by the running mean and standard deviation of the states seen (clipped to
#    ±5) and divides the error by the running standard deviation of its discounted sum, as Burda et al.'s
#    code does. Whitening makes the velocity count: its range is a small fraction of the position's, so on
#    the raw state a random network hardly varies along it. Dividing by $σ_R$ keeps the reward on a scale
#    the critic can follow without bounding it. The tanh is a fixed function that needs no statistics
#    carried from step to step and keeps the reward in $[0, 1)$, on the forward-model agent's scale, but
#    it saturates where errors are large.
# 4. Mountain Car's dynamics are deterministic and its state is observed whole, so every model's error
#    falls where the agent has been. The grid shows how each signal drives exploration at the paper's
#    budget (Table II's score, the share of runs that reach the goal); it cannot show either kind's
#    defence against a noisy TV, which needs an unpredictable input added, such as chapter 6's
#    white-noise dimension.
# :::
