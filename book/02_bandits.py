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
# # 2. Bandits: exploration in a single state
#
# Before an agent can explore a world it has to solve a simpler problem: which of a few actions to try
# when each pays a random reward of unknown mean. This is the **multi-armed bandit**, a world with one
# state, and every exploration method of the book grows from it. Trying an arm teaches something about
# it (exploration); pulling the arm that looks best earns reward (exploitation). A policy's **regret** is
# what the balance costs against always pulling the best arm. Three answers run here on Bernoulli and
# Gaussian bandits over many seeds: ε-greedy, UCB1 {cite:p}`auer2002` and Thompson sampling
# {cite:p}`thompson1933`. One idea links UCB1 to the rest of the book: **optimism in the face of
# uncertainty**. It adds a bonus to what is little known, and the bonus falls as $1/\sqrt{n}$, the
# count-based bonus of chapter {doc}`4 <04_toy_exploration>` and of chapter 9's landscape.
#
# **Learning objectives.** After this chapter you can
#
# - define a bandit, its gaps $\Delta_i$ and the (pseudo-)regret $\sum_t \Delta_{a_t}$;
# - compute UCB1's index and the Beta and normal posteriors of Thompson sampling by hand;
# - measure regret over many seeds with a bootstrap interval, and check UCB1 against Auer et al.'s bound;
# - explain why a fixed ε makes regret grow linearly and optimism makes it grow logarithmically;
# - relate UCB1's bonus $\sqrt{2 \ln n / n_i}$ to the count bonus $1/\sqrt{N}$ and to optimistic initial values.

# %% tags=["hide-input"]
import math

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Markdown, display

from minimm import bandits
from minimm.analysis.statistics import bootstrap_ci
from minimm.book import budget, fast_mode
from minimm.figures import use_column_figures

use_column_figures()  # every figure at the column's width, its text at least 9 pt

print("fast mode:", "on (MINIMM_FAST=1): shorter runs, fewer seeds" if fast_mode() else "off: the full runs below")

# %% [markdown]
# ## 2.1 A bandit and its regret
#
# A $K$-armed bandit has arms $i = 1, \dots, K$ with unknown mean rewards $\mu_i$. At each step $t$ the
# policy pulls an arm $a_t$ and sees its reward, drawn afresh: 1 with probability $\mu_i$ for a
# **Bernoulli** arm, $\mu_i + \text{noise}$ for a **Gaussian** arm. The best mean is
# $\mu^* = \max_i \mu_i$, an arm's gap is $\Delta_i = \mu^* - \mu_i$, and the regret after $n$ pulls
#
# $$R_n = \sum_{t=1}^{n} \Delta_{a_t} = \sum_i \Delta_i\, T_i(n)$$
#
# counts what the choices cost in expectation ($T_i(n)$ is how often arm $i$ was pulled). A policy that
# never stops pulling a worse arm with a fixed probability has regret growing linearly in $n$; the best
# possible grows as $\ln n$ {cite:p}`lai1985`.

# %%
BERNOULLI = bandits.Bandit(np.array([0.3, 0.5, 0.6, 0.7]))
GAUSSIAN = bandits.Bandit(np.array([0.0, 0.3, 0.6, 1.0]), kind="gaussian", noise=1.0)
for name, b in (("Bernoulli", BERNOULLI), ("Gaussian", GAUSSIAN)):
    print(f"{name} arms: means {b.means.tolist()}, gaps {np.round(b.gaps, 2).tolist()}")
np.testing.assert_allclose(BERNOULLI.gaps, [0.4, 0.2, 0.1, 0.0])

# %% [markdown]
# ## 2.2 Three policies, one step each by hand
#
# - **ε-greedy**: pull the arm of best empirical mean $\bar x_i$; with probability ε an arm drawn
#   uniformly instead. It keeps exploring at the same rate for ever.
# - **UCB1** {cite:p}`auer2002`: after one pull of each arm, pull the arm of largest index
#   $\bar x_i + \sqrt{2 \ln n / n_i}$, with $n_i$ the arm's pulls and $n$ all pulls so far. The bonus is
#   large for an arm little tried and shrinks as it is tried: the arm is valued at an optimistic but
#   plausible mean.
# - **Thompson sampling** {cite:p}`thompson1933,russo2018`: keep a posterior over each arm's mean, draw one
#   value from each and pull the arm whose draw is largest. A Bernoulli arm with prior Beta(1, 1) after
#   $s$ successes and $f$ failures has posterior Beta$(1 + s, 1 + f)$; a Gaussian arm of known noise
#   $\sigma$ with prior $N(0, 1)$ after $n$ rewards summing to $S$ has posterior mean
#   $(S/\sigma^2) / (1 + n/\sigma^2)$ and variance $1 / (1 + n/\sigma^2)$.
#
# One moment of a run, worked by hand: after 10 pulls, the four Bernoulli arms have been pulled 2, 3, 2
# and 3 times, and paid 0, 2, 1 and 2.

# %%
sums, counts, n = np.array([0.0, 2.0, 1.0, 2.0]), np.array([2.0, 3.0, 2.0, 3.0]), 10
by_hand = [sums[i] / counts[i] + math.sqrt(2 * math.log(n) / counts[i]) for i in range(4)]
np.testing.assert_allclose(bandits.ucb1_index(sums, counts, n), by_hand, rtol=1e-15)
a, b = bandits.beta_posterior(sums, counts - sums)
np.testing.assert_array_equal(a, 1 + sums)
np.testing.assert_array_equal(b, 1 + counts - sums)
print("UCB1 indices", np.round(by_hand, 3).tolist(), "-> pulls arm", int(np.argmax(by_hand)))
print("Beta posteriors", [(float(x), float(y)) for x, y in zip(a, b)], "posterior means", np.round(a / (a + b), 3).tolist())
# Gaussian posterior, noise 1, prior N(0, 1): two rewards summing to 1.5 give precision 3, mean 0.5
mean, std = bandits.gaussian_posterior(1.5, 2, noise=1.0)
assert abs(float(mean) - 0.5) < 1e-15 and abs(float(std) - 1 / math.sqrt(3)) < 1e-15

# %% [markdown]
# Arms 1 and 3 (counting from 0, as the code does) have the same mean 2/3 and the same count, so the
# same index; arm 2 has a lower mean, 1/2, but fewer pulls, so a larger bonus: its index is the largest,
# and UCB1 tries it. Its index says "this arm could plausibly be this good", and UCB1 acts as if it were.

# %% [markdown]
# ## 2.3 Regret over many seeds
#
# `minimm.bandits.run_bandit` runs one policy on many seeds at once. Each seed draws every reward of
# every arm before the run, the same numbers for every policy, so the comparisons are paired. Below, the
# mean regret over the seeds with a 95 % percentile-bootstrap interval at 12 points in time, and on the
# Bernoulli bandit Auer et al.'s bound on UCB1's expected regret (their Theorem 1, for rewards in
# $[0, 1]$):
#
# $$\mathbb E[R_n] \le 8 \sum_{i:\,\Delta_i > 0} \frac{\ln n}{\Delta_i} + \Big(1 + \frac{\pi^2}{3}\Big) \sum_i \Delta_i .$$

# %%
SEEDS = budget(full=200, fast=50)
HORIZON = budget(full=5000, fast=2000)
EPSILON = 0.1
runs = {(name, policy): bandits.run_bandit(b, policy, HORIZON, SEEDS, epsilon=EPSILON)
        for name, b in (("Bernoulli", BERNOULLI), ("Gaussian", GAUSSIAN)) for policy in bandits.POLICIES}
regret = {key: run.regret() for key, run in runs.items()}
print(f"{len(runs)} runs x {SEEDS} seeds x {HORIZON} pulls")

# %% tags=["hide-input"] mystnb={"image": {"alt": "Cumulative regret against the number of pulls for epsilon-greedy, UCB1 and Thompson sampling on a Bernoulli and a Gaussian bandit, means over seeds with bootstrap bands, and Auer's bound on UCB1."}}
COLOURS = {"epsilon_greedy": "C1", "ucb1": "C0", "thompson": "C2"}
checkpoints = np.unique(np.geomspace(10, HORIZON, 12).astype(int)) - 1
pulls = np.arange(1, HORIZON + 1)
fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
for ax, name in zip(axes, ("Bernoulli", "Gaussian")):
    for policy in bandits.POLICIES:
        r = regret[name, policy]
        band = np.array([bootstrap_ci(r[:, t], resamples=2000) for t in checkpoints])
        ax.plot(pulls, r.mean(axis=0), color=COLOURS[policy], label=policy)
        ax.fill_between(checkpoints + 1, band[:, 0], band[:, 1], color=COLOURS[policy], alpha=0.3, lw=0)
    if name == "Bernoulli":
        ax.plot(pulls, bandits.ucb1_regret_bound(BERNOULLI.means, pulls), color="0.4", ls="--", label="UCB1 bound")
    ax.set_xscale("log")
    ax.set_xlabel("pulls n")
    ax.set_title(f"{name} bandit, {SEEDS} seeds")
axes[0].set_ylabel("regret (sum of the gaps of the arms pulled)")
axes[0].legend(fontsize=8)
plt.tight_layout()
plt.show()

# %%
def mean_ci(values: np.ndarray) -> str:
    """'mean [low, high]' of one value per seed, the interval a 95 % percentile bootstrap."""
    low, high = bootstrap_ci(values)
    return f"{values.mean():.1f} [{low:.1f}, {high:.1f}]"


half = HORIZON // 2
lines = [f"| policy | regret at {HORIZON}, Bernoulli | regret in pulls {half + 1}–{HORIZON} | regret at {HORIZON}, Gaussian |",
         "| --- | --- | --- | --- |"]
for policy in bandits.POLICIES:
    rb, rg = regret["Bernoulli", policy], regret["Gaussian", policy]
    lines.append(f"| {policy} | {mean_ci(rb[:, -1])} | {mean_ci(rb[:, -1] - rb[:, half - 1])} | {mean_ci(rg[:, -1])} |")
display(Markdown("\n".join(lines)))

bound = bandits.ucb1_regret_bound(BERNOULLI.means, pulls)
ucb_mean = regret["Bernoulli", "ucb1"].mean(axis=0)
assert (ucb_mean[checkpoints] < bound[checkpoints]).all(), "UCB1's mean regret stays below Auer et al.'s bound"
late = {p: (regret["Bernoulli", p][:, -1] - regret["Bernoulli", p][:, half - 1]).mean() for p in bandits.POLICIES}
early = {p: regret["Bernoulli", p][:, half - 1].mean() for p in bandits.POLICIES}
linear = EPSILON * BERNOULLI.gaps.mean() * (HORIZON - half)
assert late["epsilon_greedy"] > 0.8 * linear, "ε-greedy keeps paying about ε · mean gap per pull: linear growth"
assert late["ucb1"] < early["ucb1"] and late["thompson"] < early["thompson"], "UCB1 and Thompson: less regret per pull later"
assert min(late, key=late.get) == "thompson", "Thompson sampling has the least regret in the second half"
print(f"second half against first half: " + ", ".join(f"{p} {late[p]:.1f} against {early[p]:.1f}" for p in bandits.POLICIES))
print(f"ε-greedy's second half against ε · mean gap · pulls = {linear:.1f}; UCB1's bound at {HORIZON} is "
      f"{bound[-1]:.0f}, its mean regret {ucb_mean[-1]:.1f}")
order = "below" if late["ucb1"] < late["epsilon_greedy"] else "above"
display(Markdown(f"In the second half of the run UCB1's regret is {order} ε-greedy's "
                 f"({late['ucb1']:.1f} against {late['epsilon_greedy']:.1f})."))


# %% [markdown]
# **What to look at.** On the log axis a regret that grows as $\ln n$ is a straight line, one that grows
# linearly bends upwards. ε-greedy bends: once it knows the best arm it still pulls a random one a tenth
# of the time, and its regret in the second half is close to $\varepsilon \cdot \bar\Delta \cdot n/2$
# (the printout). UCB1 and Thompson sampling flatten: each pays less regret per pull in the second half
# than in the first, as they explore an arm less the surer they are that it is worse. UCB1 stays well
# below its bound (the dashed line), which holds for every bandit with these gaps and is loose for any
# one of them. Logarithmic is not small: with gaps of 0.1, UCB1's bonus keeps the two next-best arms in
# play for thousands of pulls, and whether its regret has fallen below ε-greedy's by the end depends on
# the horizon (the sentence above says which it is in this run; fast mode's run is shorter). Thompson
# sampling has the lowest regret of the three here, as in most empirical comparisons {cite:p}`chapelle2011`.

# %% [markdown]
# ## 2.4 The optimism principle, from bandits to counts
#
# UCB1's bonus $\sqrt{2 \ln n / n_i}$ is, for a fixed total $n$, a constant times $1/\sqrt{n_i}$: the
# count-based bonus $1/\sqrt{N}$ that chapter {doc}`4 <04_toy_exploration>` pays a Q-learner for an
# observation seen $N$ times, and that MBIE-EB adds to a state–action value {cite:p}`strehl2008`. The
# reason is the same: after $N$ samples an average is uncertain by about $\sigma/\sqrt N$, so valuing an
# action at its mean plus a multiple of that uncertainty is optimism of the right size. The $\ln n$ makes
# the bonus of an arm not pulled grow slowly, so no arm is given up for ever. Optimistic initial values
# (section 4.7) are the crudest form of the same principle: every untried action looks good.
# Thompson sampling is optimistic in another way: a little-known arm has a wide posterior, so its draw is
# often high.

# %% tags=["hide-input"] mystnb={"image": {"alt": "UCB1's exploration bonus against an arm's number of pulls for three totals, beside the count bonus one over root N, on log axes."}}
n_i = np.arange(1, 1001)
fig, ax = plt.subplots(figsize=(6, 3.4))
for total, shade in ((100, "C0"), (10_000, "C9"), (1_000_000, "C4")):
    ax.plot(n_i, np.sqrt(2 * np.log(total) / n_i), color=shade, label=f"UCB1 bonus, n = {total:,}")
ax.plot(n_i, 1 / np.sqrt(n_i), color="0.2", ls="--", label="count bonus 1/√N")
ax.set_xscale("log")
ax.set_yscale("log")
ax.set_xlabel("pulls of the arm (visits N)")
ax.set_ylabel("bonus")
ax.legend(fontsize=8)
plt.tight_layout()
plt.show()
ratio = np.sqrt(2 * np.log(10_000) / n_i) / (1 / np.sqrt(n_i))
np.testing.assert_allclose(ratio, math.sqrt(2 * math.log(10_000)))  # parallel lines on log axes

# %% [markdown]
# **What to look at.** The lines are parallel on log axes: each UCB1 bonus is the count bonus times
# $\sqrt{2 \ln n}$, which grows by a factor of only 1.7 from a hundred pulls to a million. What the
# toy world adds (chapters 4 and 9) is many states: a count bonus there pays for reaching rarely seen
# observations, not only for pulling rarely tried arms, and what an observation *is* decides which
# states count as new, which is where a noisy TV enters.

# %% [markdown]
# ```{admonition} Summary
# :class: tip
# - A bandit is a world with one state; a policy's regret $\sum_i \Delta_i T_i(n)$ is what its exploration
#   costs against always pulling the best arm.
# - ε-greedy's regret grows linearly with a fixed ε; UCB1's and Thompson sampling's grow as $\ln n$, and
#   UCB1's mean regret stays below Auer et al.'s bound at every point checked. A logarithmic regret can
#   still be the larger one for a while: UCB1's constant is large when the gaps are small.
# - UCB1 values an arm at its mean plus a bonus proportional to $1/\sqrt{n_i}$: optimism in the face of
#   uncertainty, the root of the count-based bonus of chapter 4 and of optimistic initial values.
# - Thompson sampling explores by drawing from a posterior, and here has the lowest regret.
# ```
#
# ## Exercises
#
# Each exercise gives you a function to complete: its body raises `NotImplementedError` until you write
# it. The solution cell after it is hidden in the book and removed from the student notebooks; the check
# cell below it calls your function by name and tests it against `minimm` or a known answer.

# %% [markdown]
# ### Exercise 1: UCB1's index [2 points]
#
# Complete `ucb_index(sums, counts, n)`: UCB1's index of every arm from the arms' summed rewards, their
# pulls and the total pulls $n$, with `inf` for an arm never pulled. Then say which arm UCB1 pulls after
# the ten pulls of section 2.2 if the next pull of arm 0 pays 1.

# %%
def ucb_index(sums: np.ndarray, counts: np.ndarray, n: int) -> np.ndarray:
    """UCB1's index x̄_i + sqrt(2 ln n / n_i) of each arm; inf where n_i = 0."""
    raise NotImplementedError("Exercise 1: the mean plus the bonus, inf for an untried arm")


# %% tags=["solution", "hide-cell"]
def ucb_index(sums: np.ndarray, counts: np.ndarray, n: int) -> np.ndarray:
    """UCB1's index x̄_i + sqrt(2 ln n / n_i) of each arm; inf where n_i = 0."""
    out = np.full(len(counts), np.inf)
    tried = counts > 0
    out[tried] = sums[tried] / counts[tried] + np.sqrt(2 * np.log(n) / counts[tried])
    return out


# %% tags=["check"]
np.testing.assert_allclose(ucb_index(sums, counts, 10), bandits.ucb1_index(sums, counts, 10), rtol=1e-14)
assert ucb_index(np.array([1.0, 0.0]), np.array([1.0, 0.0]), 1)[1] == np.inf, "an untried arm first"
ex_rng = np.random.default_rng(1)
for _ in range(5):
    c = ex_rng.integers(0, 20, 5).astype(float)
    s = ex_rng.random(5) * c
    np.testing.assert_allclose(ucb_index(s, c, int(c.sum()) + 1), bandits.ucb1_index(s, c, int(c.sum()) + 1))
print("ucb_index passes")

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# After the eleventh pull arm 0 has mean 1/3 over 3 pulls, and $n = 11$: the indices are
# $1/3 + \sqrt{2 \ln 11 / 3} \approx 1.60$, $2/3 + \sqrt{2 \ln 11/3} \approx 1.93$ (arms 1 and 3) and
# $1/2 + \sqrt{2 \ln 11 / 2} \approx 2.05$ (arm 2): UCB1 still pulls arm 2, the least tried of the promising arms.
# :::

# %% [markdown]
# ### Exercise 2: the posterior of a Bernoulli arm [2 points]
#
# Complete `beta_after(rewards)`: the parameters $(a, b)$ of the Beta posterior of one Bernoulli arm,
# prior Beta(1, 1), after the 0/1 rewards it paid. What is the posterior mean after no reward at all,
# and why does Thompson sampling still pull such an arm sometimes?

# %%
def beta_after(rewards: np.ndarray) -> tuple[float, float]:
    """(a, b) of the Beta posterior after these 0/1 rewards, from the prior Beta(1, 1)."""
    raise NotImplementedError("Exercise 2: one plus the successes, one plus the failures")


# %% tags=["solution", "hide-cell"]
def beta_after(rewards: np.ndarray) -> tuple[float, float]:
    """(a, b) of the Beta posterior after these 0/1 rewards, from the prior Beta(1, 1)."""
    r = np.asarray(rewards, dtype=float)
    return 1.0 + r.sum(), 1.0 + len(r) - r.sum()


# %% tags=["check"]
assert beta_after(np.array([])) == (1.0, 1.0), "no data: the uniform prior"
run = runs["Bernoulli", "thompson"]
for arm in range(BERNOULLI.n_arms):
    paid = run.rewards[0][run.arms[0] == arm]
    a_lib, b_lib = bandits.beta_posterior(paid.sum(), len(paid) - paid.sum())
    assert beta_after(paid) == (float(a_lib), float(b_lib)), f"arm {arm}: the posterior of seed 0's run"
print("beta_after passes")

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# With no reward the posterior is the prior Beta(1, 1), of mean 1/2. A draw from a Beta posterior is
# spread about its mean by about $\sqrt{\mu(1-\mu)/(a + b)}$: an arm pulled rarely keeps a wide
# posterior, so now and then its draw beats the best arm's, and Thompson sampling pulls it. It pulls a
# bad arm ever more rarely as its posterior narrows below the best arm's.
# :::

# %% [markdown]
# ### Exercise 3: regret from the pulls [2 points]
#
# Complete `regret_from_pulls(pulls, means)`: the regret $\sum_i \Delta_i T_i(n)$ from how often each arm
# was pulled. The check compares it with the regret of the chapter's runs.

# %%
def regret_from_pulls(pulls: np.ndarray, means: np.ndarray) -> float:
    """Sum over arms of (best mean - the arm's mean) times its pulls."""
    raise NotImplementedError("Exercise 3: the gaps weighted by the pulls")


# %% tags=["solution", "hide-cell"]
def regret_from_pulls(pulls: np.ndarray, means: np.ndarray) -> float:
    """Sum over arms of (best mean - the arm's mean) times its pulls."""
    means = np.asarray(means, dtype=float)
    return float(((means.max() - means) * np.asarray(pulls)).sum())


# %% tags=["check"]
for (name, policy), run in runs.items():
    for seed in (0, 7):
        mine = regret_from_pulls(run.pulls()[seed], run.bandit.means)
        assert abs(mine - regret[name, policy][seed, -1]) < 1e-8, f"{name}, {policy}, seed {seed}"
print("regret_from_pulls passes")

# %% [markdown]
# ### Exercise 4 (project): how much optimism? [10 points]
#
# UCB1's bonus is $\sqrt{c \ln n / n_i}$ with $c = 2$. Complete `ucb_regret(c, horizon, seeds)`: your own
# loop of UCB with bonus scale `c` on the chapter's Bernoulli bandit (each arm once first, rewards drawn
# with `np.random.default_rng(seed)`), returning each seed's regret at `horizon`. Then run it for
# $c \in \{0.1, 0.5, 1, 2, 4\}$ on at least 100 seeds and report the mean regret with intervals. Which
# $c$ is best here, why can a $c$ below 2 win on one bandit though the bound needs $c = 2$, and what does
# too little optimism risk on a bandit you did not tune it on?

# %%
def ucb_regret(c: float, horizon: int, seeds: range) -> np.ndarray:
    """Each seed's regret at ``horizon`` of UCB with index mean + sqrt(c ln n / n_i) on BERNOULLI."""
    raise NotImplementedError("Exercise 4: your own UCB loop with a bonus scale c")


# %% tags=["solution", "hide-cell"]
def ucb_regret(c: float, horizon: int, seeds: range) -> np.ndarray:
    """Each seed's regret at ``horizon`` of UCB with index mean + sqrt(c ln n / n_i) on BERNOULLI."""
    out = []
    for seed in seeds:
        rng = np.random.default_rng(seed)
        sums, counts, regret_sum = np.zeros(BERNOULLI.n_arms), np.zeros(BERNOULLI.n_arms), 0.0
        for t in range(horizon):
            if t < BERNOULLI.n_arms:
                arm = t
            else:
                arm = int(np.argmax(sums / counts + np.sqrt(c * np.log(t) / counts)))
            sums[arm] += float(rng.random() < BERNOULLI.means[arm])
            counts[arm] += 1
            regret_sum += BERNOULLI.gaps[arm]
        out.append(regret_sum)
    return np.array(out)


# %% tags=["check"]
check_seeds = range(100)
mine = ucb_regret(2.0, 1000, check_seeds)
assert np.shape(mine) == (100,), "one regret per seed"
library = bandits.run_bandit(BERNOULLI, "ucb1", 1000, check_seeds).regret()[:, -1]
assert abs(mine.mean() - library.mean()) < 0.15 * library.mean(), \
    f"c = 2 is UCB1: your mean regret {mine.mean():.1f} against the library's {library.mean():.1f}"
print({c: round(float(ucb_regret(c, 1000, range(budget(full=100, fast=20))).mean()), 1) for c in (0.1, 0.5, 2.0)})

# %% [markdown]
# ## Quiz
#
# Questions to answer without running code (the answers are in the instructor's edition).
#
# 1. Why does ε-greedy with a fixed ε have regret that grows linearly in the number of pulls?
# 2. Which arm does UCB1 pull first, and why can it not give up an arm for ever?
# 3. How is UCB1's bonus related to the count-based bonus $1/\sqrt{N}$ of chapter 4?
# 4. An arm has paid 3 successes in 4 pulls. What is its posterior under the prior Beta(1, 1), and its mean?

# %% [markdown] tags=["quiz-answers"]
# :::{admonition} Answers
# :class: dropdown
#
# 1. With probability ε it pulls an arm uniformly at random at every step, so a share ε(K − 1)/K of the
#    pulls go to worse arms however well it knows them: the regret grows by about $\varepsilon \bar\Delta$ per pull.
# 2. Every arm once first (an untried arm's index is infinite). The bonus of an arm not pulled grows as
#    $\sqrt{\ln n}$ with the total pulls $n$, so its index eventually exceeds every other arm's.
# 3. For a fixed total $n$ it is $\sqrt{2 \ln n}$ times $1/\sqrt{n_i}$: both pay for being little tried,
#    in proportion to the uncertainty $\sigma/\sqrt{N}$ of an average of $N$ samples.
# 4. Beta(1 + 3, 1 + 1) = Beta(4, 2), of mean 4/6 = 2/3.
# :::
