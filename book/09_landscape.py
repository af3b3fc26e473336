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
# # 9. The intrinsic-motivation landscape
#
# Chapters 6–8 build one paper's answer to "what should an agent find interesting?": the error of a
# forward model (eq. 2), the surprise at that error (eq. 5), and a gate of the two (eq. 7). The field has
# many other answers, and the paper's §II sorts them. This chapter walks that map. Each family gets a
# worked toy in numpy that runs in seconds, or a precise pointer. The thread through all of it is the
# **noisy TV** {cite:p}`burda2018`: which signals keep paying for an outcome that no model can learn, and
# which stop. Two neighbours of the paper's agents on the map, random network distillation
# {cite:p}`burda2019` and the intrinsic curiosity module {cite:p}`pathak2017`, are agent kinds of
# `minimm`: chapter {doc}`10 <10_rnd_icm>` trains them on Mountain Car beside the paper's.
#
# **Learning objectives.** After this chapter you can
#
# - place an intrinsic reward in the paper's §II taxonomy (knowledge-based: prediction, novelty,
#   information; competence-based; morphological) and say where eq. 2, 5 and 7 sit;
# - compute surprisal, Bayesian surprise, information gain and learning progress for one tabular
#   transition, and predict from each formula whether a noisy TV keeps paying it;
# - compute n-step empowerment in a deterministic gridworld, and say why a noisy TV leaves it unchanged;
# - run every family as an agent of one learner, with and without a noisy TV, and say from the table
#   whose exploration the TV captures and why.

# %% tags=["hide-input"]
import math

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Markdown, display
from scipy.special import digamma, gammaln

from minimm import toy, toy_families
from minimm.analysis.statistics import bootstrap_ci
from minimm.book import budget, fast_mode
from minimm.figures import use_column_figures

use_column_figures()  # every figure at the column's width, its text at least 9 pt

print("fast mode:", "on (MINIMM_FAST=1): shorter runs" if fast_mode() else "off: the full runs below")

# %% [markdown]
# ## 9.1 The paper's map
#
# The paper's §II splits computational intrinsic motivation into three approaches and the first of them
# into three groups {cite:p}`pechac2020`; {doc}`11_related_work` gives the full page with its references.
# The table adds one row of its own, learning progress, which the paper does not list as a group.
#
# | approach | group | what pays | members | in this book |
# | --- | --- | --- | --- | --- |
# | knowledge-based | prediction error | a forward model's error, or its departure from an expected error | eq. 2 (chapter 6), **predictive surprise, eq. 5** (chapter 7), ICM {cite:p}`pathak2017`, curiosity {cite:p}`schmidhuber1991`, disagreement {cite:p}`pathak2019` | chapters 6–8; 9.3; `icm` kind (chapter {doc}`10 <10_rnd_icm>`) |
# | | learning progress (this book's row, not the paper's) | the fall of an error over time | learning progress {cite:p}`oudeyer2007iac,schmidhuber2010` | 9.3 |
# | | novelty | how rarely a state was seen | counts {cite:p}`strehl2008`, pseudo-counts {cite:p}`bellemare2016`, RND {cite:p}`burda2019` | chapter 4; 9.2; `rnd` kind (chapter {doc}`10 <10_rnd_icm>`) |
# | | information | what an outcome tells about a model | surprisal {cite:p}`achiam2017`, Bayesian surprise {cite:p}`itti2009`, information gain (VIME) {cite:p}`houthooft2016` | 9.3 |
# | competence-based | | reaching self-set goals, control | empowerment {cite:p}`klyubin2005,mohamed2015` | 9.4 |
# | morphological | | staying in (un)stable sensory states | synchronicity detection | a pointer: §II of the paper |
#
# The paper places its model among the knowledge-based, predictive methods. Eq. 5 compares each single
# error $e$ with the meta-critic's estimate $\tilde e$ of its expectation, and pays where the two differ
# by more than σ. It can look like a relative of learning progress {cite:p}`oudeyer2007`, which also
# reads an error against what came before, but the two compare different things, and that decides how
# each meets a noise no model can learn. Learning progress compares *windowed means* of the error over
# time: under a stationary noise the mean does not move, so it stops paying. Eq. 5 compares *one error*
# with an expectation: under a stationary noise the single errors scatter around their mean, and a
# squared error scatters widely (the square of a Gaussian error, a $\chi^2_1$ variable, has a standard
# deviation $\sqrt 2$ times its mean), so wherever that spread exceeds σ eq. 5 keeps paying however well
# the meta-critic has learnt the mean. **Eq. 5 is exposed to a noisy TV as surprisal and the prediction
# error are.** That is a finding of this book's measurements, not a claim of the paper: chapter 7's
# exercise 3 (the best constant meta-critic on pure noise), chapter 4's noisy TV (section 4.5), and
# sections 9.2, 9.3 and 9.5 below. Eq. 7 gates eq. 2 and eq. 5, so it inherits the exposure of both.

# %% [markdown]
# ## 9.2 Six rewards on the toy world, with and without a noisy TV
#
# Chapter 4 runs tabular Q-learning on the four rooms, driven by one intrinsic reward alone. Here its
# six rewards run again on 50 seeds, each in the rooms and in the rooms with a noisy TV (a cell whose
# screen shows a random value at every step), from optimistic initial values (section 4.7:
# with a table starting at 0 every reward explores less than a random walk). What to read: the share of
# free cells visited by the end, and the share of steps spent on the TV.

# %%
SEEDS = 50
SETTINGS = toy.ExplorationSettings(steps=budget(full=3000, fast=1500), optimism=1 / (1 - 0.95))
runs = {(w, r): toy.explore(w, r, SEEDS, SETTINGS) for w in ("rooms", "rooms_tv") for r in toy.REWARDS}


def mean_ci(values: np.ndarray) -> str:
    """'mean [low, high]', the interval a 95 % percentile bootstrap over seeds."""
    low, high = bootstrap_ci(values)
    return f"{values.mean():.2f} [{low:.2f}, {high:.2f}]"


lines = [f"| reward | coverage at step {SETTINGS.steps}, rooms | with a TV | share of steps on the TV |",
         "| --- | --- | --- | --- |"]
for reward in toy.REWARDS:
    plain, tv = runs["rooms", reward], runs["rooms_tv", reward]
    lines.append(f"| {reward} | {mean_ci(plain.coverage[:, -1])} | {mean_ci(tv.coverage[:, -1])} | "
                 f"{mean_ci(tv.tv_share())} |")
display(Markdown("\n".join(lines)))
tv_share = {r: runs["rooms_tv", r].tv_share().mean() for r in toy.REWARDS}
assert tv_share["surprisal"] > tv_share["count"], "surprisal keeps paying on the TV; the count bonus decays"

# %% tags=["hide-input"] mystnb={"image": {"alt": "Bar chart: the share of steps each of the six toy-world rewards spends on the noisy-TV cell, 50 seeds, with 95 % bootstrap intervals, beside the random walk's share as a dashed line."}}
fig, ax = plt.subplots(figsize=(7, 3.2))
x = np.arange(len(toy.REWARDS))
tv_ci = {r: bootstrap_ci(runs["rooms_tv", r].tv_share()) for r in toy.REWARDS}
errors = np.array([[tv_share[r] - tv_ci[r][0], tv_ci[r][1] - tv_share[r]] for r in toy.REWARDS]).T
ax.bar(x, [tv_share[r] for r in toy.REWARDS], color="C3", yerr=errors, capsize=3)
ax.axhline(tv_share["none"], color="0.4", lw=1, ls="--", label="random walk")
ax.set_xticks(x, toy.REWARDS)
ax.set_ylabel("share of steps on the TV")
ax.set_title(f"rooms with a noisy TV, {SEEDS} seeds, {SETTINGS.steps} steps")
ax.legend(fontsize=8)
plt.tight_layout()
plt.show()

# %% [markdown]
# **What to look at.** The bars: how strongly each reward pulls the agent onto the TV, against the
# random walk's dashed line (the error bars are 95 % bootstrap intervals over the seeds). Surprisal,
# $-\log \hat P(o' \mid s, a)$, is the information-theoretic twin of the prediction error: it stays at
# about the log of the number of screen values on the TV however often the agent watches, so its agent
# keeps coming back, while the count bonus's payment falls as $1/\sqrt{n}$ however random the screen.
# The sentence below reads the bars for the paper's three signals.

# %% tags=["hide-input"]
def share_text(reward: str) -> str:
    low, high = tv_ci[reward]
    return f"{tv_share[reward]:.3f} [{low:.3f}, {high:.3f}]"


def beside_surprisal(reward: str) -> str:
    """How a reward's TV share stands against surprisal's: tied (intervals overlap), above or below."""
    low, high = tv_ci[reward]
    if low <= tv_ci["surprisal"][1] and high >= tv_ci["surprisal"][0]:
        return "as many as surprisal's agent (the intervals overlap)"
    return "more than surprisal's agent" if low > tv_ci["surprisal"][1] else "fewer than surprisal's agent"


walk = tv_share["none"]
display(Markdown(
    f"Surprisal's agent spends a share {share_text('surprisal')} of its steps on the TV, "
    f"{tv_share['surprisal'] / walk:.1f} times the random walk's {walk:.3f}. Eq. 5's surprise agent spends "
    f"{share_text('surprise')}, {beside_surprisal('surprise')}, and the gate of eq. 7 {share_text('gate')}, "
    f"{beside_surprisal('gate')}. The forward model's error (eq. 2) spends {share_text('error')}, "
    f"{tv_share['error'] / walk:.2f} times the random walk, and the count bonus {share_text('count')}. "
    "The error on the TV is large for a table (the screen's variance over three coordinates), but its "
    "tanh is small beside the optimistic values the agent starts from; eq. 5 pays nearly 1 on many visits "
    "to the TV, because each single error there departs from the meta-critic's estimate of the mean by "
    "more than σ (section 9.3 measures it on one transition). Optimistic values keep these shares small: "
    "section 4.7, shows that with them every effect of the TV on coverage is small, so the bars "
    "measure the pull of each reward, not the harm it does; section 9.5 gives every family a learner for "
    "which the TV matters."))

# %% [markdown]
# ## 9.3 Surprisal, Bayesian surprise, information gain, learning progress and eq. 5 on one transition
#
# One (cell, action) of the toy world, visited over and over. Its outcome is either **deterministic**
# (an ordinary cell) or one of $k = 8$ screen values at random (the TV). The agent's model of the
# outcome is a Dirichlet distribution with counts $\alpha$ (prior $\alpha_0 = 0.1$ for each of the
# $k$ outcomes, as chapter 4's smoothing). Five signals for the $n$-th visit with outcome $o$:
#
# - **surprisal** {cite:p}`achiam2017`: $-\log \hat P(o)$, $\hat P(o) = \alpha_o / \sum_j \alpha_j$ before the update;
# - **Bayesian surprise** {cite:p}`itti2009`: $\mathrm{KL}\big(\mathrm{Dir}(\alpha + \mathbb 1_o)\,\|\,\mathrm{Dir}(\alpha)\big)$,
#   how far the outcome moves the belief about the model;
# - **information gain** {cite:p}`houthooft2016`: its expectation over outcomes drawn from $\hat P$,
#   the mutual information between the next outcome and the model (VIME pays it for a network's
#   weights);
# - **learning progress** {cite:p}`oudeyer2007iac`: the fall of a predictor's mean squared error
#   from the previous window of $w = 3$ visits to the last (0 before the first two windows) (here the tabular forward model of chapter 4,
#   moved half-way to each outcome);
# - **predictive surprise**, eq. 5, as chapter 4's agents are paid it: $\tanh$ of eq. 5 of the same
#   error $e$ against the estimate $\tilde e$ of chapter 4's tabular meta-critic (moved a share
#   `mc_rate` towards each error, starting at `mc_init`, with chapter 4's σ), read before it learns
#   from the visit.

# %%
K, PRIOR, VISITS, WINDOW = 8, 0.1, 200, 3


def dirichlet_kl(a: np.ndarray, b: np.ndarray) -> float:
    """KL(Dir(a) ‖ Dir(b)), closed form."""
    a0, b0 = a.sum(), b.sum()
    return float(gammaln(a0) - gammaln(a).sum() - gammaln(b0) + gammaln(b).sum()
                 + ((a - b) * (digamma(a) - digamma(a0))).sum())


TABLE = toy.ExplorationSettings()  # chapter 4's meta-critic: its rate, its first estimate and σ


def signals_of(outcomes: np.ndarray, values: np.ndarray) -> dict[str, np.ndarray]:
    """The five signals (and the prediction error) of each visit with these outcomes, screen values ``values``."""
    alpha, prediction, expected = np.full(K, PRIOR), 0.0, TABLE.mc_init
    out = {name: np.empty(len(outcomes)) for name in ("surprisal", "bayesian", "info_gain", "error", "estimate")}
    for n, o in enumerate(outcomes):
        p = alpha / alpha.sum()
        out["surprisal"][n] = -np.log(p[o])
        out["bayesian"][n] = dirichlet_kl(alpha + np.eye(K)[o], alpha)
        out["info_gain"][n] = sum(p[j] * dirichlet_kl(alpha + np.eye(K)[j], alpha) for j in range(K))
        out["error"][n] = (values[o] - prediction) ** 2
        out["estimate"][n] = expected  # the meta-critic's estimate of this visit's error, before it learns
        alpha[o] += 1
        prediction += 0.5 * (values[o] - prediction)
        expected += TABLE.mc_rate * (out["error"][n] - expected)
    err = out["error"]
    out["surprise"] = np.tanh(toy.surprise_reward(err, out["estimate"], TABLE.sigma))  # eq. 5, as 4 pays it
    windows = np.convolve(err, np.ones(WINDOW) / WINDOW, mode="valid")  # mean over the last w visits
    out["progress"] = np.concatenate([np.zeros(2 * WINDOW - 1), windows[:-WINDOW] - windows[WINDOW:]])
    return out


screen = np.arange(K) / (K - 1)  # the TV's screen values in [0, 1], as toy.make_world("rooms_tv")
outcome_rng = np.random.default_rng(0)
fixed = signals_of(np.full(VISITS, 3), screen)  # one outcome, always: an ordinary cell
noisy = signals_of(outcome_rng.integers(0, K, VISITS), screen)  # the TV

late = slice(VISITS // 2, None)
rows = [("surprisal", "−log P̂(o)"), ("bayesian", "KL(posterior ‖ prior)"), ("info_gain", "E_o KL"),
        ("progress", "fall of the windowed error"), ("surprise", "tanh(eq. 5), tabular meta-critic"),
        ("error", "eq. 2 (squared error)")]
lines = ["| signal | formula | ordinary cell, visits 101–200 | TV, visits 101–200 |", "| --- | --- | --- | --- |"]
for key, formula in rows:
    lines.append(f"| {key} | {formula} | {fixed[key][late].mean():.4f} | {noisy[key][late].mean():.4f} |")
display(Markdown("\n".join(lines)))
assert noisy["surprisal"][late].mean() > 0.8 * math.log(K), "surprisal on the TV stays near log k"
assert noisy["error"][late].mean() > 0.5 * screen.var(), "the prediction error on the TV stays near its floor"
for key in ("bayesian", "info_gain"):
    for outcome in (fixed, noisy):
        assert outcome[key][late].mean() < 0.1 * outcome[key][:10].mean(), f"{key} fades on both cells"
assert fixed["progress"].max() > 0, "the ordinary cell's error falls early: progress"
assert abs(noisy["progress"][late].mean()) < 0.1 * noisy["error"][late].mean(), "no progress on noise"
assert noisy["surprise"][late].mean() > 0.3 and fixed["surprise"][late].max() == 0, "eq. 5 pays on the TV alone"
spread = noisy["error"][late].std() / noisy["error"][late].mean()
print(f"on the TV, visits 101-200: the error's standard deviation is {spread:.2f} times its mean, "
      f"{noisy['error'][late].std() / TABLE.sigma:.0f} times σ = {TABLE.sigma}; eq. 5 pays on "
      f"{(noisy['surprise'][late] > 0).mean():.0%} of the visits, learning progress averages "
      f"{noisy['progress'][late].mean():+.4f}")

# %% tags=["hide-input"] mystnb={"image": {"alt": "Five panels (two rows) against the visit number on a log scale: surprisal, Bayesian surprise, information gain, learning progress and tanh of eq. 5, each on the noisy TV and on an ordinary cell."}}
fig, axes = plt.subplots(2, 3, figsize=(7, 4.6), layout="constrained")
for ax, key in zip(axes.flat, ("surprisal", "bayesian", "info_gain", "progress", "surprise")):
    ax.plot(np.arange(1, VISITS + 1), noisy[key], color="C3", lw=1, label="TV")
    ax.plot(np.arange(1, VISITS + 1), fixed[key], color="C0", lw=1, label="ordinary cell")
    ax.set_title(key)
    ax.set_xlabel("visit")
    ax.set_xscale("log")
axes.flat[5].axis("off")  # five signals: the sixth place holds the legend
axes.flat[5].legend(*axes.flat[0].get_legend_handles_labels(), loc="center")
plt.show()

# %% [markdown]
# **What to look at.** The red curves, the TV. Surprisal (top left) stays at about $\log 8$: it measures
# how unlikely the outcome is, and a fair die stays unlikely. Bayesian surprise and information gain
# fall on the TV as on the ordinary cell: each visit moves a belief that has already seen many visits
# less and less, so a noise the agent has learnt to be noise stops paying. Learning progress on the TV
# hovers around 0: the error is high, but its windowed mean does not fall. These are the answers to the
# noisy TV that the literature gives {cite:p}`schmidhuber2010,burda2018`. Predictive surprise (right) is
# not one of them: on the ordinary cell it pays for the first few visits and then, once $e$ and
# $\tilde e$ are both within σ of 0, nothing; on the TV it keeps paying, because the meta-critic learns
# the *mean* error and each single error still departs from that mean by more than σ (the printout: the
# error's spread against its mean and against σ). Eq. 5 meets the TV as surprisal does, for a different
# reason: surprisal pays because the outcome is unlikely, eq. 5 because the error is unlike its mean.
# Section 9.5 shows its agent held by the TV.

# %% [markdown]
# ## 9.4 Empowerment: what the agent can do, not what it knows
#
# Competence-based signals ask how much the agent controls. **Empowerment** {cite:p}`klyubin2005` is
# the channel capacity from a sequence of $n$ actions to the state they lead to,
# $\max_{p(a_{1..n})} I(A_{1..n}; S_{t+n} \mid s_t)$. In a deterministic world the capacity is the log of
# the number of distinct states reachable in exactly $n$ steps (a uniform choice among the action
# sequences that reach them is optimal), which a few lines compute for every cell of the four rooms.
# {cite:t}`mohamed2015` estimate the same quantity with variational bounds where it cannot be counted.

# %%
def empowerment(world: toy.GridWorld, n: int) -> np.ndarray:
    """n-step empowerment (bits) of every cell of a deterministic grid world: log2 of the cells reachable
    in exactly n steps; walls get 0."""
    step = np.zeros((world.n_states, world.n_states), dtype=bool)  # step[s, s']: one action leads s to s'
    for a in range(world.n_actions):
        step[np.arange(world.n_states), world.next_cell[:, a]] = True
    reach = np.eye(world.n_states, dtype=bool)
    for _ in range(n):
        reach = (reach.astype(np.int64) @ step.astype(np.int64)) > 0
    return np.where(world.free, np.log2(reach.sum(axis=1)), 0.0)


def observed_information(world: toy.GridWorld, n: int) -> tuple[np.ndarray, np.ndarray]:
    """I(A; O) in bits of every free cell, O the observation (cell, screen) after n steps, under the
    capacity-achieving choice for the cells (one action sequence per reachable cell, uniformly), and the
    entropy H(O) of that observation. A step ending on the TV shows one of ``world.channels`` screen
    values at random, so it adds log2(channels) to H(O) and the same to H(O | A): I = H(O) - H(O | A)."""
    step = np.zeros((world.n_states, world.n_states), dtype=bool)
    for a in range(world.n_actions):
        step[np.arange(world.n_states), world.next_cell[:, a]] = True
    reach = np.eye(world.n_states, dtype=bool)
    for _ in range(n):
        reach = (reach.astype(np.int64) @ step.astype(np.int64)) > 0
    info, entropy = np.zeros(world.n_states), np.zeros(world.n_states)
    screen_bits = np.log2(world.channels)
    for cell in np.flatnonzero(world.free):
        ends = np.flatnonzero(reach[cell])
        p_end = 1.0 / len(ends)  # each reachable cell, equally likely
        tv = world.tv >= 0 and bool(np.isin(world.tv, ends))
        # H(O): each ordinary end one outcome of mass p_end, the TV `channels` outcomes of mass p_end / channels
        h_o = -(len(ends) - tv) * p_end * np.log2(p_end)
        if tv:
            h_o -= world.channels * (p_end / world.channels) * np.log2(p_end / world.channels)
        h_o_given_a = p_end * screen_bits if tv else 0.0  # only the sequence that ends on the TV is uncertain
        info[cell], entropy[cell] = h_o - h_o_given_a, h_o
    return info, entropy


rooms, rooms_tv = toy.make_world("rooms"), toy.make_world("rooms_tv")
emp = empowerment(rooms, 3)
assert emp[rooms.start] == np.log2(10), "from the corner, three steps reach the 10 cells with row + col <= 3"
info_tv, seen_tv = observed_information(rooms_tv, 3)
near_tv = rooms_tv.free & (seen_tv > emp + 1e-9)  # cells from which three steps can end on the TV
np.testing.assert_allclose(info_tv, emp, atol=1e-12)  # the screen's bits cancel: no control gained
print(f"from {int(near_tv.sum())} cells three steps can end on the TV: the screen adds up to "
      f"{(seen_tv - emp)[near_tv].max():.2f} bits to the entropy of what the agent sees there, and exactly as "
      f"much to its entropy given the actions, so I(A; O) equals the empowerment of the rooms without a TV")
best = int(np.argmax(emp))
print(f"3-step empowerment: {emp[rooms.start]:.2f} bits at the start (a corner), "
      f"{emp[best]:.2f} bits at the most empowered cell {tuple(int(v) for v in rooms.coords(best))}")

# %% tags=["hide-input"] mystnb={"image": {"alt": "Map of the four rooms coloured by n-step empowerment in bits: where the agent can reach the most distinct cells and so has most control."}}
fig, ax = plt.subplots(figsize=(4.2, 3.6))
image = ax.imshow(np.ma.masked_where(~rooms.free, emp).reshape(rooms.height, rooms.width), cmap="magma")
fig.colorbar(image, ax=ax, shrink=0.8, label="3-step empowerment (bits)")
ax.set_xticks([])
ax.set_yticks([])
ax.set_title("four rooms: where the agent has most control", fontsize=9)
plt.show()

# %% [markdown]
# **What to look at.** The colours: open room centres are bright, corners and cells beside walls
# darker, and doorways sit between. The TV changes nothing (the assertion, on the observation with its
# screen): the screen makes what the agent sees after a sequence that ends on the TV less predictable,
# which raises $H(O)$, but it raises $H(O \mid A)$ by as much, because the actions do not choose the
# screen; their difference, the information the actions carry, is the empowerment of the rooms without a
# TV. Empowerment counts only what the actions decide. That makes empowerment immune
# to the noisy TV by construction, and blind to what the agent has yet to learn about the world.

# %% [markdown]
# ## 9.5 Every family as an agent, with and without the TV
#
# Sections 9.3 and 9.4 pay one transition. Here every family drives an agent of the four rooms, and
# the question is the literature's {cite:p}`burda2018`: whose exploration does a noisy TV capture? For
# the answer to mean something the learner must be sound, and exploration must matter. Section 9.2's
# Q-learner is neither here: from values of 0 every reward explores less than a random walk (chapter
# 4.4), and with values of $1/(1 - \gamma) = 20$ an untried action outweighs anything a TV pays, so no
# TV effect survives (4.7). `minimm.toy_families` gives every family one **model-based learner**
# instead. It remembers where each tried (cell, action) led and the reward it paid (the first reward,
# then moved half-way to each later one), values an untried pair at 6 (the return of a reward of 0.3 at
# every step), and acts greedily on the values of one sweep of value iteration per step, with a random
# action 5 % of the time. It goes where its family's reward model says the return is: to the frontier of
# what it knows, or to a cell that keeps paying more than the frontier is worth.
#
# | family | reward of a step | group of 9.1 |
# | --- | --- | --- |
# | none | 0: the learner's optimism alone | |
# | count | $1/\sqrt{N(o')}$ | novelty |
# | pseudo_count | $1/\sqrt{\hat N + 1}$, $\hat N = \rho(1-\rho')/(\rho'-\rho)$ from a density over row, column and screen {cite:p}`bellemare2016` | novelty |
# | rnd | a predictor table's error on a fixed random target of $o'$ {cite:p}`burda2019` | novelty |
# | error | $\tanh e$, eq. 2 | prediction error |
# | icm | the forward error in features trained by an inverse model {cite:p}`pathak2017` | prediction error |
# | surprisal | $-\log \hat P(o' \mid s, a) / \log \lvert O\rvert$ | information |
# | surprise, gate | $\tanh$ of eq. 5; eq. 7 | the paper's |
# | bayesian_surprise | $\mathrm{KL}(\mathrm{Dir}(\alpha + 1_{o'}) \,\|\, \mathrm{Dir}(\alpha))$, over its untried value | information |
# | information_gain | its expectation under $\hat P$, paid before the outcome {cite:p}`houthooft2016` | information |
# | learning_progress | the fall of the pair's mean error from its previous 2 visits to its last 2 | learning progress |
# | empowerment | the next cell's 3-step empowerment over its maximum (9.4) | competence |
#
# What to read in the table: coverage at the end, the steps until the agent first stands on the goal
# corner G (never reaching it counts as the run's length, so those means are lower bounds), and the share
# of steps spent on the TV; each with and without the TV, on the same 50 seeds.

# %%
FAMILY_SETTINGS = toy_families.FamilySettings(steps=budget(full=3000, fast=400))
family_runs = {(w, f): toy_families.explore_family(w, f, SEEDS, FAMILY_SETTINGS)
               for w in ("rooms", "rooms_tv") for f in toy_families.FAMILIES}
display(Markdown(toy_families.family_table(family_runs, lambda v: bootstrap_ci(v, resamples=2000))))
measures = {f: toy_families.family_summary(family_runs["rooms", f], family_runs["rooms_tv", f])
            for f in toy_families.FAMILIES}
for blind in ("none", "empowerment"):  # rewards that do not see the screen walk the same steps in both worlds
    np.testing.assert_array_equal(family_runs["rooms", blind].cells, family_runs["rooms_tv", blind].cells)
tv_mean = {f: m["tv_share"].mean() for f, m in measures.items()}
assert tv_mean["surprisal"] > 2 * tv_mean["learning_progress"], "the TV holds surprisal more than learning progress"
assert tv_mean["surprise"] > 2 * tv_mean["rnd"], "the TV holds eq. 5 more than RND"

# %% tags=["hide-input"] mystnb={"image": {"alt": "Bar chart with 95 percent intervals: the share of steps each of thirteen intrinsic-motivation families spends on the noisy TV, on the model-based learner, 50 seeds, beside the learner with no reward."}}
fig, ax = plt.subplots(figsize=(9, 3.2))
names = list(toy_families.FAMILIES)
cis = np.array([bootstrap_ci(measures[f]["tv_share"], resamples=2000) for f in names])
means = np.array([tv_mean[f] for f in names])
ax.bar(np.arange(len(names)), means, yerr=[means - cis[:, 0], cis[:, 1] - means], color="C3", capsize=2)
ax.axhline(tv_mean["none"], color="0.4", lw=1, ls="--", label="no reward (optimism alone)")
ax.set_xticks(np.arange(len(names)), names, rotation=40, ha="right", fontsize=8)
ax.set_ylabel("share of steps on the TV")
ax.set_title(f"rooms with a noisy TV, {SEEDS} seeds, {FAMILY_SETTINGS.steps} steps, model-based learner", fontsize=9)
ax.legend(fontsize=8)
plt.tight_layout()
plt.show()

# %%
def tv_in_words(family: str) -> str:
    """What the TV does to one family's agent, from the paired intervals of coverage and time to the goal."""
    m = measures[family]
    parts = []
    for key, what, digits in (("coverage", "coverage", 2), ("goal", "steps to the goal", 0)):
        diff = m[f"{key}_tv"] - m[key]
        low, high = bootstrap_ci(diff)
        if low > 0 or high < 0:
            parts.append(f"{what} {'+' if diff.mean() > 0 else '−'}{abs(diff.mean()):.{digits}f} "
                         f"[{low:.{digits}f}, {high:.{digits}f}]")
    share = f"{tv_mean[family]:.1%} of its steps on the TV (no reward: {tv_mean['none']:.1%})"
    return f"**{family}**: " + (", ".join(parts) + "; " if parts else "no change of coverage or time to the goal "
                                "beyond its interval; ") + share


display(Markdown("\n".join(f"- {tv_in_words(f)}" for f in toy_families.FAMILIES)))

# %%
held = ("surprisal", "surprise", "gate")
assert all(tv_mean[f] > 3 * tv_mean["none"] for f in held), "the TV holds surprisal, eq. 5 and the gate"
assert all(tv_mean[f] < 0.05 for f in ("learning_progress", "empowerment")), "rewards the screen cannot reach"
if not fast_mode():  # fast mode's run ends before most agents have left the first room
    assert FAMILY_SETTINGS.steps == 3000
    assert tv_mean["icm"] < 0.05, "ICM's encoder drops the screen"
    assert all(tv_mean[f] < min(tv_mean[g] for g in held) for f in ("count", "rnd", "bayesian_surprise", "information_gain"))
    assert tv_mean["pseudo_count"] > tv_mean["count"], "the factored density sees the screen as a feature of its own"
    assert tv_mean["none"] < tv_mean["error"] < min(tv_mean[g] for g in held), "eq. 2 is held a little"
    assert all(measures[f]["coverage"].mean() < measures["none"]["coverage"].mean() for f in ("count", "information_gain"))

# %% [markdown]
# **What to look at.** The list says, family by family, what the TV changed beyond the 95 % interval of
# the paired difference, and how long each agent watched it; the cell above asserts the groups below in
# full mode (3,000 steps). Fast mode's 400 steps end before most agents have left the first room, and
# there the groups blur.
#
# - **Held by the TV**: surprisal, eq. 5 and the gate spend several times the share of steps on the TV
#   that the learner with no reward does. Each keeps paying for an outcome no model can learn: surprisal
#   stays near $\log 8$ there (9.3), and eq. 5 compares each single error with an expectation, which a
#   screen's errors miss by more than σ at most steps (chapter 7's exercise 3). The paper's signal is
#   exposed to a noisy TV like surprisal, not protected like learning progress.
# - **Paid for a while**: the count, RND's predictor and the Dirichlet families (Bayesian surprise,
#   information gain) pay the TV's eight screen values until each is familiar, and are held less than
#   the first group. The pseudo-count is held longer than the count: its density model treats the
#   screen as a feature of its own, and a rarely seen screen value keeps the pseudo-count low.
# - The error of eq. 2 is held a little more than the learner with no reward: its error on the TV, about
#   0.05 (chapter 4.5), is small beside what a first move pays (1/3), so its agent explores the rest first.
# - **Not reached by the screen**: learning progress (the error on the TV does not fall), ICM (its encoder
#   learns to drop what does not tell the action) and empowerment (the screen is no control) spend under
#   5 % of their steps there; empowerment's agent walks the same steps in both worlds.
#
# Two limits. The learner's value of an untried pair, 6, is this section's choice. Valued at 20, chapter
# 4.7's optimism (`toy_families.FamilySettings(untried=20)`), an untried pair outweighs any stream of
# TV rewards while untried pairs are near: the agents of surprisal, eq. 5, the gate and the error then
# explore the whole of the rooms first, the TV changes none of their coverage or time to the goal, and
# surprisal's agent watches the TV only once the rooms are explored. Valued at 1, the dense rewards, the count and information gain, keep their
# agents among familiar cells, in a small part of the rooms. And the count and information gain explore less than the learner
# with no reward, even without a TV: they go on paying for familiar cells, and a table does not
# generalise from one cell to the next.

# %% [markdown]
# ## Summary
#
# - The paper's §II sorts intrinsic motivation into knowledge-based (prediction error, novelty,
#   information), competence-based and morphological approaches; eq. 2 is a prediction error, eq. 5 a
#   signal about that error (one error against the meta-critic's expectation of it), and eq. 7 gates the two.
# - On a noisy TV, signals of how unlikely an outcome is (prediction error, surprisal) keep paying, and
#   so does eq. 5: it compares each single error with an expected one, and the errors of a stationary
#   noise scatter around their mean by more than σ. Signals of how much the agent learns (Bayesian
#   surprise, information gain, and learning progress, which compares windowed means over time) fade;
#   novelty counts fade as $1/\sqrt{n}$; empowerment never sees the noise.
# - Empowerment, the competence-based signal, is the log of the number of states the agent's actions can
#   reach in a deterministic world: it pays for control, not for knowledge.
# - Run as agents of one sound model-based learner (9.5), surprisal, eq. 5 and the gate are held by a
#   noisy TV; counts, RND and the Dirichlet families are held for a while; learning progress, ICM and
#   empowerment are not reached by it.
# - Two members of the map, RND (novelty) and ICM (prediction error), are agent kinds of `minimm`:
#   chapter {doc}`10 <10_rnd_icm>` trains them.

# %% [markdown]
# ## Exercises
#
# Each exercise gives you a function to complete: its body raises `NotImplementedError` until you write
# it. The solution cell after it is hidden in the book and removed from the student notebooks; the check
# cell below it calls your function by name and tests it against `minimm` or a known answer.

# %% [markdown]
# ### Exercise 1: information gain from entropies [2 points]
#
# The information gain of section 9.3 is the mutual information between the next outcome and the
# model, which also equals $H\big[\hat P\big] - \mathbb E_{p \sim \mathrm{Dir}(\alpha)} H[p]$: the
# entropy of the predicted outcome minus the expected entropy of the model. Complete
# `information_gain(alpha)` with that second formula; for a Dirichlet,
# $\mathbb E\, H[p] = \psi(\alpha_0 + 1) - \sum_j \tfrac{\alpha_j}{\alpha_0}\, \psi(\alpha_j + 1)$, with ψ the digamma
# function (`scipy.special.digamma`) and $\alpha_0 = \sum_j \alpha_j$.

# %%
def information_gain(alpha: np.ndarray) -> float:
    """I(next outcome; model) under Dir(alpha), from the entropy of the prediction and the expected entropy."""
    raise NotImplementedError("Exercise 1: H[alpha / alpha.sum()] minus the expected entropy of the model")


# %% tags=["solution", "hide-cell"]
def information_gain(alpha: np.ndarray) -> float:
    """I(next outcome; model) under Dir(alpha), from the entropy of the prediction and the expected entropy."""
    alpha = np.asarray(alpha, dtype=float)
    a0, p = alpha.sum(), alpha / alpha.sum()
    predicted_entropy = -(p * np.log(p)).sum()
    expected_entropy = digamma(a0 + 1) - (p * digamma(alpha + 1)).sum()
    return float(predicted_entropy - expected_entropy)


# %% tags=["check"]
for alpha in (np.full(8, 0.1), np.array([5.0, 0.1, 0.1, 2.0]), np.full(8, 30.0)):
    p = alpha / alpha.sum()
    expected_kl = sum(p[j] * dirichlet_kl(alpha + np.eye(len(alpha))[j], alpha) for j in range(len(alpha)))
    assert abs(information_gain(alpha) - expected_kl) < 1e-10, f"the two formulas agree for alpha = {alpha}"
assert information_gain(np.full(8, 1000.0)) < information_gain(np.full(8, 1.0)), "a firm belief gains less"
print("information_gain passes")

# %% [markdown]
# ### Exercise 2: one-step empowerment by hand [4 points]
#
# Complete `one_step_empowerment(world, cell)`: the log2 of the number of distinct cells the five
# actions lead to from `cell` (a move into a wall stays put). Then say why the start, a corner, has
# $\log_2 3$ bits.

# %%
def one_step_empowerment(world: toy.GridWorld, cell: int) -> float:
    """log2 of the number of distinct next cells of the five actions from ``cell``."""
    raise NotImplementedError("Exercise 2: count the distinct cells of world.next_cell[cell]")


# %% tags=["solution", "hide-cell"]
def one_step_empowerment(world: toy.GridWorld, cell: int) -> float:
    """log2 of the number of distinct next cells of the five actions from ``cell``."""
    return float(np.log2(len(set(world.next_cell[cell].tolist()))))


# %% tags=["check"]
assert one_step_empowerment(rooms, rooms.start) == np.log2(3)
one = empowerment(rooms, 1)
for cell in np.flatnonzero(rooms.free):
    assert one_step_empowerment(rooms, int(cell)) == one[cell], f"cell {cell}: the 1-step empowerment of 9.4"
print("one_step_empowerment passes")

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# From the top-left corner, up and left run into the edge and stay put, as does "stay": three of the five
# actions lead to the same cell, right and down to two others, so three distinct outcomes, $\log_2 3$
# bits. In an open cell the five actions reach five cells, $\log_2 5$ bits.
# :::

# %% [markdown]
# ### Exercise 3 (project): count pairs, not observations [10 points]
#
# MBIE-EB {cite:p}`strehl2008` counts (state, action) pairs, not observations: to it the TV's eight
# screen values are one outcome of one pair. Complete `pair_count_reward(cells, actions, n_states,
# n_actions)`: for one agent's sequence of (cell, action) steps, the bonus $1/\sqrt{N(s, a)}$ of each
# step, $N$ counting this visit. Then write a `toy_families.Family` subclass that pays it (its `pay`
# gets arrays of one entry per seed), run it with `toy_families.explore_family(world, YourFamily, 50,
# FAMILY_SETTINGS)` in both worlds, and report its row of the table of 9.5 beside the count's, with
# intervals. Predict from the formula, before running, whether the TV holds it more or less than the
# count of observations; then say what the runs show, and name one world in which counting pairs
# would miss what counting observations sees.

# %%
def pair_count_reward(cells: np.ndarray, actions: np.ndarray, n_states: int, n_actions: int) -> np.ndarray:
    """1/sqrt(N(s, a)) of each step of one agent's sequence, N the visits of that pair so far, this one included."""
    raise NotImplementedError("Exercise 3: count each (cell, action) pair as it comes")


# %% tags=["solution", "hide-cell"]
def pair_count_reward(cells: np.ndarray, actions: np.ndarray, n_states: int, n_actions: int) -> np.ndarray:
    """1/sqrt(N(s, a)) of each step of one agent's sequence, N the visits of that pair so far, this one included."""
    seen = np.zeros((n_states, n_actions))
    out = np.empty(len(cells))
    for t, (c, a) in enumerate(zip(cells, actions)):
        seen[c, a] += 1
        out[t] = 1 / np.sqrt(seen[c, a])
    return out


# %% tags=["check"]
paid = pair_count_reward(np.array([3, 3, 4, 3, 3]), np.array([1, 1, 1, 2, 1]), rooms.n_states, 5)
np.testing.assert_allclose(paid, [1, 1 / np.sqrt(2), 1, 1, 1 / np.sqrt(3)], err_msg="worked by hand")
ex_rng = np.random.default_rng(3)
cells_seq, actions_seq = ex_rng.integers(0, 6, 300), ex_rng.integers(0, 5, 300)
paid = pair_count_reward(cells_seq, actions_seq, rooms.n_states, 5)
assert np.shape(paid) == (300,) and (np.diff(paid[(cells_seq == 2) & (actions_seq == 4)]) < 0).all()
### BEGIN HIDDEN TESTS
pair = cells_seq * 5 + actions_seq
visits = np.array([(pair[: t + 1] == pair[t]).sum() for t in range(300)])
np.testing.assert_allclose(paid, toy.count_bonus(visits))
### END HIDDEN TESTS
print("pair_count_reward passes")

# %% [markdown]
# ## Quiz
#
# Questions to answer without running code (the answers are in the instructor's edition).
#
# 1. In the paper's §II map, which family do the forward model's error, predictive surprise and
#    empowerment each belong to?
# 2. Why does a noisy TV keep paying surprisal but not the count bonus?
# 3. Why does the noisy TV leave every cell's empowerment unchanged, and what is empowerment blind to
#    for the same reason?
# 4. In section 9.5, why does the learner's value of an untried pair decide whether a TV effect can show?
# 5. Learning progress and eq. 5 both read the error against what came before. Why does only learning
#    progress stop paying on the noisy TV?

# %% [markdown] tags=["quiz-answers"]
# :::{admonition} Answers
# :class: dropdown
#
# 1. The forward model's error and predictive surprise are knowledge-based (prediction) signals;
#    empowerment is competence-based (control).
# 2. The count bonus pays $1/\sqrt{N}$ of an observation's $N$ visits: with $k$ screen values each
#    observation's count grows $k$ times more slowly, but it grows, so the bonus still falls towards 0.
#    Surprisal pays $-\log \hat P$ of the outcome, which tends to $\log k$ for $k$ equally likely screen
#    values and stays there.
# 3. Empowerment counts the distinct states the agent's action sequences can lead to. The screen's value
#    is drawn at random, not chosen by the actions, so it adds no state the agent can steer to (the
#    assertion of section 9.4: the 3-step empowerment of the two worlds is equal). For the same reason
#    empowerment does not see what the agent has yet to learn about the world: it pays for control, not
#    for knowledge, and does not draw the agent to dynamics it cannot yet predict.
# 4. The agent compares what the TV keeps paying, discounted over the steps it could stay, with what the
#    nearest untried pair is worth. Valued at $1/(1-\gamma)$, an untried pair beats any stream of rewards
#    of at most 1, so the agent explores everything before the TV can hold it; valued low, the TV's
#    stream wins whenever the frontier is a few steps away, for the rewards that keep paying there.
# 5. Learning progress compares the mean error of one window of visits with the next: a stationary noise
#    leaves the mean where it is, so the difference hovers around 0. Eq. 5 compares each single error with
#    the meta-critic's estimate of the mean: the errors of a noise scatter around that mean (a squared
#    Gaussian error's standard deviation is $\sqrt 2$ times its mean), and wherever the scatter exceeds σ
#    most single errors pass the threshold and pay, however well the mean is learnt.
# :::
