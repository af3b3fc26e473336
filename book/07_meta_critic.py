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
# # 7. The meta-critic and predictive surprise
#
# The forward model of chapter 6 pays the agent where its error is large: it rewards *not knowing*. The
# paper adds a second kind of motivation, taken from the psychology of cognitive dissonance and
# incongruity: being *surprised*, meeting an outcome that differs from what one expected. Expectations
# need a second predictor, the **meta-critic**, which learns how large the forward model's error usually is
# for each state and action: in the paper's words, "how confident the agent is in its predictions". The
# agent is then paid where the error turns out very different from that estimate, both ways: "the states
# that occur but were not expected or do not occur and were expected". The paper's hypothesis is that
# this **predictive surprise** gives, for a short time and mostly early in learning, a much larger
# intrinsic reward than the error itself, and that the burst speeds up learning where the external reward
# is sparse.
#
# Does surprise filter out noise, an input no model can predict? This chapter's exercise 3 asks you to
# find out, with the best meta-critic there is for it.
#
# **Learning objectives.** After this chapter you can
#
# - write down the meta-critic (eq. 4), its regression target, and the joint objective (eq. 6);
# - write down predictive surprise (eq. 5) and read its shape;
# - say which way the threshold σ points — in the printed equation, in the text, in the code — and what
#   each choice pays for;
# - say what eq. 5 pays where the meta-critic's estimate is zero or negative under each of the three
#   policies `minimm` offers, and which one the replication uses and why;
# - say why `minimm`'s eq. 5 can never return NaN or inf, and where the naive formula does;
# - build the meta-critic and one online update step by hand, in the authors' order, and check them
#   against `minimm`;
# - train a meta-critic agent and read its prediction error against the meta-critic's estimate.

# %% tags=["hide-input"]
import math

import matplotlib.pyplot as plt
import numpy as np
import torch
from matplotlib.colors import LogNorm

torch.set_num_threads(1)  # tiny networks: a second thread only costs synchronisation

from minimm.agent.population import PopulationAgent
from minimm.book import budget, fast_mode
from minimm.presets import preset
from minimm.core.forward_model import forward_model_error
from minimm.core.meta_critic import estimate_error, meta_critic_loss
from minimm.core.networks import layers
from minimm.envs import make_population_env
from minimm.paper.facts import SURPRISE_FLOOR
from minimm.paper.formulas import surprise_reward
from minimm.figures import use_column_figures

use_column_figures()  # every figure at the column's width, its text at least 9 pt

print("fast mode:", "on (MINIMM_FAST=1): small budgets" if fast_mode() else "off: the full budgets of this chapter")

# %% [markdown]
# ## 7.1 The meta-critic (eq. 4) and what it learns
#
# The meta-critic has its own parameters $\theta_\text{mc}$, the same input as the forward model — the
# state and the action — and one output, an estimate of the forward model's error (eq. 4):
#
# $$\text{Meta}\Pi(s_t, a_t; \theta_\text{mc}) = \tilde e_t \tag{4}$$
#
# Its **regression target** is the error $e_t$ of eq. 2 on the same transition, and its loss the squared
# miss $(\tilde e_t - e_t)^2$. The two networks together minimise the paper's joint objective (eq. 6):
#
# $$\min_{\theta_\text{fm},\,\theta_\text{mc}} \Big[\tfrac{1}{n}\lVert s_{t+1} - \hat s_{t+1}\rVert^2
#   + \lVert e_t - \tilde e_t\rVert^2\Big] \tag{6}$$
#
# One thing eq. 6 does not say and the code does: $e_t$ depends on $\theta_\text{fm}$, so minimising the
# second term *jointly* would also push the forward model towards errors that are easy to predict. The
# authors' code, and `minimm`, treat $e_t$ in the second term as a constant (it is *detached*): the
# forward model minimises the first term alone, the meta-critic the second alone. Eq. 6 is two
# regressions side by side.
#
# (The paper calls $\tilde e_t$ "the predicted absolute error". It predicts $e_t$ as defined in eq. 2, a
# mean *squared* error.) The meta-critic's output layer is linear, so nothing stops $\tilde e_t$ from
# being zero or negative, although $e_t$ never is. Remember that; it matters below.
#
# ## 7.2 Predictive surprise (eq. 5)
#
# The meta-critic's reward compares the two numbers (eq. 5, with the threshold's sign discussed in the
# next section):
#
# $$r^\text{imc}_t = \begin{cases} \dfrac{e_t}{\tilde e_t} + \dfrac{\tilde e_t}{e_t} - 2, &
#   \text{if } |e_t - \tilde e_t| > \sigma \\ 0, & \text{otherwise} \end{cases} \tag{5}$$
#
# For positive $e$ and $\tilde e$ the bracket is a square in disguise:
#
# $$\frac{e}{\tilde e} + \frac{\tilde e}{e} - 2 = \frac{e^2 + \tilde e^2 - 2e\tilde e}{e\,\tilde e}
#   = \frac{(e - \tilde e)^2}{e\,\tilde e} \;\ge\; 0,$$
#
# zero exactly when the meta-critic was right. Written with the ratio $\rho = e/\tilde e$ it is
# $\rho + 1/\rho - 2$: it depends on the ratio only, and it does not change when $\rho$ is replaced by
# $1/\rho$. An error ten times *larger* than expected ("it happened, and I did not expect it") pays
# exactly what an error ten times *smaller* pays ("I expected it, and it did not happen") — the paper's
# two kinds of surprise.
#
# Left: the bracket as a function of $\rho$ (log axis), and its $\tanh$, the reward the authors' code
# paid. Middle: the bracket over $(e, \tilde e)$, no threshold. Right: what `minimm` pays by default,
# $\tanh$ of eq. 5 with $\sigma = 0.01$. Look at the white corner of the right panel: where both numbers are
# below σ, their difference cannot exceed σ, and no ratio, however wild, is paid.

# %% tags=["hide-input"] mystnb={"image": {"alt": "Predictive surprise: the bracket of eq. 5 and its tanh against the ratio e over the estimate, and two maps of the surprise over the error-estimate plane, with and without the threshold."}}
rho = np.logspace(-3, 3, 401)
bracket = rho + 1 / rho - 2
e_axis = np.logspace(-5, 0, 201)
E_map, Eh_map = np.meshgrid(e_axis, e_axis)  # columns: e, rows: ẽ
raw_map = E_map / Eh_map + Eh_map / E_map - 2
paid_map = torch.tanh(surprise_reward(torch.from_numpy(E_map), torch.from_numpy(Eh_map))).numpy()

fig, axes = plt.subplots(1, 3, figsize=(15, 3.8), constrained_layout=True)
axes[0].semilogx(rho, bracket, label=r"$\rho + 1/\rho - 2$")
axes[0].semilogx(rho, np.tanh(bracket), label=r"$\tanh(\rho + 1/\rho - 2)$")
axes[0].set_ylim(0, 5)
axes[0].set_xlabel(r"$\rho = e / \tilde e$")
axes[0].set_ylabel("surprise")
axes[0].legend()
im = axes[1].pcolormesh(E_map, Eh_map, np.maximum(raw_map, 1e-6), norm=LogNorm(1e-3, 1e3), shading="auto")
fig.colorbar(im, ax=axes[1], label=r"$e/\tilde e + \tilde e/e - 2$")
im = axes[2].pcolormesh(E_map, Eh_map, np.ma.masked_equal(paid_map, 0), vmin=0, vmax=1, shading="auto")
fig.colorbar(im, ax=axes[2], label=r"$\tanh(r^\mathrm{imc})$, $\sigma = 0.01$ (white: 0)")
for ax, title in zip(axes[1:], ["the bracket of eq. 5", "eq. 5 as minimm pays it"]):
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"prediction error $e$")
    ax.set_ylabel(r"meta-critic's estimate $\tilde e$")
    ax.set_title(title)
plt.show()

# %% [markdown]
# ## 7.3 The threshold σ: which way?
#
# The paper prints eq. 5 with $|e_t - \tilde e_t| < \sigma$: pay the surprise only where the meta-critic
# was *close*. The paragraph under it says the opposite: "To prevent cases where the estimated error and
# prediction error are very small, but still generate some reward, we introduced a threshold σ which has
# to be exceeded." Every version of the authors' code pays only where $|e_t - \tilde e_t| > \sigma$.
#
# The printed "<" cannot be what was meant. It pays *all* pairs of tiny numbers — exactly the case the
# text wants to exclude — and pays nothing for the big misses that the word "surprise" is about. `minimm`
# follows the text and the code: `threshold="exceeds"` is the default; `threshold="within"` gives eq. 5
# as printed, for anyone who wants to see what it does. With σ = 0.01 on a few pairs:

# %%
pairs = torch.tensor([[0.05, 0.005], [0.005, 0.05], [0.002, 0.0005], [1e-4, 1e-6], [0.03, 0.025]], dtype=torch.float64)
e_p, eh_p = pairs[:, 0], pairs[:, 1]
exceeds = surprise_reward(e_p, eh_p, sigma=0.01, threshold="exceeds")
within = surprise_reward(e_p, eh_p, sigma=0.01, threshold="within")
print("     e        ẽ      |e-ẽ|   bracket   exceeds σ   within σ (as printed)")
for e, eh, x, w in zip(e_p, eh_p, exceeds, within):
    print(f"{e:8.4f} {eh:8.6f} {abs(e - eh):8.5f} {e / eh + eh / e - 2:9.3f} {x:11.3f} {w:10.3f}")
assert exceeds[0] == exceeds[1] > 0 and within[0] == within[1] == 0  # big misses: only "exceeds" pays
assert exceeds[3] == 0 and within[3] > 90  # tiny errors: only the printed version pays (and a lot)

# %% [markdown]
# The first two rows are the paper's two surprises, the error ten times larger or smaller than expected:
# the same reward, 8.1, and only under "exceeds". The fourth row is a forward model that is nearly
# perfect ($e = 10^{-4}$) and a meta-critic that expects even less: the printed rule pays it almost 100.
# Below, on data from a trained agent, we will see which of the two cases is common.
#
# ## 7.4 Never NaN, never inf, and a negative estimate
#
# Taken literally, eq. 5 breaks on numbers the networks do produce: $e = 0$ (a perfect prediction, or an
# underflow) and $\tilde e = 0$ divide by zero, and a negative estimate, which a linear output can give,
# turns the bracket into a punishment, $\frac{(e - \tilde e)^2}{e\,\tilde e} \le -4$ wherever the miss
# exceeds σ. The paper does not say what to pay there, and the authors' code had no guard. `minimm`'s
# `surprise_reward` floors $e$ and $|\tilde e|$ at $e_{\min} = 10^{-6}$, computes the bracket as a
# product of two capped factors, so that it is never NaN or inf, and offers three policies for
# $\tilde e \le 0$ (the field `negative_estimate`):
#
# | policy | eq. 5 where $\tilde e \le 0$ and $\lvert e - \tilde e\rvert > \sigma$ | meta-critic agent, $\tanh(r^\text{imc})$ | gated agent, eq. 7 | where it comes from |
# |---|---|---|---|---|
# | `"signed"` (default) | the bracket with $\tilde e$'s own sign, $\le -4$ | $\approx -1$ | $\tanh(e)$ | the authors' July 2020 code, which ran Lunar Lander |
# | `"zero"` | 0 | 0 | $\tanh(e)$ | the authors' April–June 2020 code, which ran Mountain Car: $\max(\tanh(\cdot), 0)$ |
# | `"clamp"` | $\tilde e$ raised to the floor $e_{\min} = 10^{-6}$ first: huge | $\approx +1$, a maximal surprise | $\approx +1$ | no code of the authors: `minimm`'s earlier behaviour, kept for an ablation |
#
# The replication uses `"signed"`, what the authors' code computed where their results came from; for the
# gated agent it pays the same as `"zero"`. The **replication notes** below, folded, give the details: the
# edge cases of the printed formula, maps of each policy over $(e, \tilde e)$, why the default is what it is,
# and the guards rebuilt by hand and compared with the library bit for bit. The rest of the chapter needs
# only the table above.

# %% [markdown]
# :::{admonition} Replication notes: the printed formula on edge cases
# :class: dropdown
#
# Taken literally, eq. 5 breaks on numbers the networks do produce. $e = 0$ happens (a perfect
# prediction, or an underflow); $\tilde e = 0$ and $\tilde e < 0$ happen because the meta-critic's output
# is linear. The authors' code had no guard. Here is the formula as written:
# :::

# %% tags=["hide-cell"]
def naive_surprise(e, e_hat):
    """e/ẽ + ẽ/e - 2, exactly as printed: no guard."""
    return e / e_hat + e_hat / e - 2


edge = torch.tensor([[0.0, 0.02],    # e = 0: ẽ/e = inf
                     [0.02, 0.0],    # ẽ = 0: e/ẽ = inf
                     [0.0, 0.0],     # both 0: 0/0 = NaN
                     [0.02, -0.02],  # ẽ < 0: a negative "surprise", a punishment (next section)
                     [0.02, -1e-9]], dtype=torch.float64)  # ẽ just below 0: a huge punishment
naive = naive_surprise(edge[:, 0], edge[:, 1])
print("naive:", naive.tolist())
assert torch.isinf(naive[0]) and torch.isinf(naive[1]) and torch.isnan(naive[2]) and (naive[3:] < 0).all()

# %% [markdown]
# :::{admonition} Replication notes: where the estimate is zero or negative
# :class: dropdown
#
# The last two rows of the edge cases are not numerical accidents. A meta-critic that outputs $\tilde e \le 0$ says "I
# expect no error at all, or less than none", and eq. 5 was not written for that case. For $\tilde e < 0$
# the identity above still holds and turns negative,
#
# $$\frac{e}{\tilde e} + \frac{\tilde e}{e} - 2 = \frac{(e - \tilde e)^2}{e\,\tilde e}
#   = -\frac{(e + |\tilde e|)^2}{e\,|\tilde e|} \;\le\; -4,$$
#
# a punishment of at least 4 wherever the miss exceeds σ, and $\tilde e = 0$ divides by zero. The paper
# does not say what to pay there. `minimm`'s three policies, in the table above, are the configuration
# field `negative_estimate` (`--negative-estimate` on the command line) and the argument of the same name
# of `surprise_reward`. Where $\tilde e > 0$ the three agree. At $\tilde e = +0$ exactly the code's $e/\tilde e$ is $+\infty$ and its
# $\tanh$ pays $+1$: minimm takes that limit from above under every policy (and $-0$ as negative, the code's
# $-\infty$). The maps below show the reward over $(e, \tilde e)$ with $\tilde e$
# from $-0.02$ to $0.02$, the range a Mountain Car meta-critic visits (the agent run below): the top row
# the meta-critic agent's $\tanh(r^\text{imc})$, the bottom row the gated agent's $r^\text{i}$ (eq. 7,
# chapter 8). The dashed lines are $\tilde e = e \pm \sigma$: between them eq. 5 pays nothing (the gated
# agent still gets $\tanh(e)$, too small to see on this colour scale), and the solid line is $\tilde e = 0$.
# Look at the lower half of each panel, below the solid line.
# :::

# %% tags=["hide-cell"] mystnb={"image": {"alt": "Maps of the intrinsic reward over the error-estimate plane, negative estimates included, for the meta-critic and gated agents under each negative-estimate policy."}}
from minimm.paper.facts import NEGATIVE_ESTIMATE_POLICIES  # noqa: E402
from minimm.paper.formulas import gated_reward  # noqa: E402

e_lin = np.linspace(0.0, 0.04, 241)
eh_lin = np.linspace(-0.02, 0.02, 241)
E_lin, Eh_lin = np.meshgrid(e_lin, eh_lin)  # columns: e, rows: ẽ
E_lin_t, Eh_lin_t = torch.from_numpy(E_lin), torch.from_numpy(Eh_lin)
policy_maps = {}
for policy in NEGATIVE_ESTIMATE_POLICIES:
    r_imc = surprise_reward(E_lin_t, Eh_lin_t, negative_estimate=policy)
    policy_maps[policy] = {"meta-critic agent": torch.tanh(r_imc).numpy(),
                           "gated agent": gated_reward(E_lin_t, r_imc).numpy()}

fig, axes = plt.subplots(2, 3, figsize=(15, 7.4), sharex=True, sharey=True, constrained_layout=True)
for col, policy in enumerate(NEGATIVE_ESTIMATE_POLICIES):
    for row, who in enumerate(("meta-critic agent", "gated agent")):
        ax = axes[row, col]
        im = ax.pcolormesh(E_lin, Eh_lin, policy_maps[policy][who], vmin=-1, vmax=1, cmap="RdBu_r", shading="auto")
        ax.plot(e_lin, e_lin + 0.01, "k--", lw=0.8)
        ax.plot(e_lin, e_lin - 0.01, "k--", lw=0.8)
        ax.axhline(0, color="k", lw=0.8)
        ax.set_ylim(-0.02, 0.02)
        ax.set_title(f'{who}, negative_estimate="{policy}"')
        if row == 1:
            ax.set_xlabel(r"prediction error $e$")
        if col == 0:
            ax.set_ylabel(r"meta-critic's estimate $\tilde e$")
fig.colorbar(im, ax=axes, label="intrinsic reward (σ = 0.01)")
plt.show()

negative, passes = np.signbit(Eh_lin), np.abs(E_lin - Eh_lin) > 0.01  # ẽ < 0 (+0.0 counts as positive)
signed, zero, clamp = (policy_maps[p] for p in ("signed", "zero", "clamp"))
for who in ("meta-critic agent", "gated agent"):  # where ẽ > 0 the policies agree
    assert np.array_equal(signed[who][~negative], zero[who][~negative])
    assert np.array_equal(signed[who][~negative], clamp[who][~negative])
assert (signed["meta-critic agent"][negative & passes] < -0.999).all()  # a punishment
assert (zero["meta-critic agent"][negative] == 0).all()
assert (clamp["meta-critic agent"][negative & passes & (E_lin > 1e-4)] > 0.99).all()  # a maximal surprise
assert np.array_equal(signed["gated agent"], zero["gated agent"])  # the gate passes tanh(e) under both
assert np.array_equal(signed["gated agent"][negative], torch.tanh(E_lin_t).numpy()[negative])
print("where ẽ > 0 the three policies agree; for the gated agent 'signed' and 'zero' agree everywhere")

# %% [markdown]
# :::{admonition} Replication notes: why the default is signed
# :class: dropdown
#
# Under `"signed"` (left) the meta-critic agent is punished, $\approx -1$, wherever its meta-critic dips
# below zero by more than σ, and the gated agent falls back on $\tanh(e)$ there: the gate of eq. 7 lets the
# larger signal through, and a punishment is never the larger. Under `"zero"` (middle) the meta-critic
# agent gets nothing there and the gated agent again $\tanh(e)$: for the gated agent the two policies are
# the same function. Under `"clamp"` (right) both agents are paid the largest surprise there is, $+1$,
# for an estimate that only says "no error expected".
#
# **Which one the replication uses, and why.** `"signed"`, because it is what the authors' code computed
# where their results came from. For the gated agent, the paper's main subject, `"signed"` and `"zero"`
# pay the same, so the default follows both the April code that ran Mountain Car and the July code that
# ran Lunar Lander; for the pure meta-critic agent it follows the July code (its variant "C"). No commit of
# the authors' code has a Mountain Car meta-critic agent at all, so that column of Table II uses the July
# formula too. `"clamp"` is what `minimm` did before it was compared with the authors' code: it read a
# negative estimate as "almost no error expected" and paid a maximal surprise for it. Early in training
# that is not rare. On the minibatches of a Mountain Car gated run trained that way, up to two thirds of
# the transitions of episodes 1 to 100 were paid $\approx 1$ only because $\tilde e \le 0$; the agent run
# below counts how often it happens here. The runs trained with `"clamp"` are kept as an ablation
# (`book/results/ablations/negative-estimate-clamp/`), which chapters 14 and 16 compare with the
# replication.
# :::

# %% [markdown]
# :::{admonition} Replication notes: the library's guards
# :class: dropdown
#
# `minimm.paper.formulas.surprise_reward` is written so that this cannot happen. Its docstring says how:
# :::

# %% tags=["hide-cell"]
print(surprise_reward.__doc__)

# %% [markdown]
# :::{admonition} Replication notes: the guards, one by one
# :class: dropdown
#
# Three guards, in order:
#
# 1. **A floor.** $e$ and $|\tilde e|$ are clamped below at $e_{\min}$ = `SURPRISE_FLOOR` $= 10^{-6}$, small
#    next to Mountain Car's errors, so that no division is by zero. (Under `"clamp"` it is $\tilde e$ itself that
#    is raised to $e_{\min}$, which is how a negative estimate turns into "almost no error expected".)
# 2. **The square form.** For $\tilde e > 0$, with $\Delta = |e - \tilde e|$ (`d` below) the bracket is
#    $(\Delta/e)\cdot(\Delta/\tilde e)$, the identity above. Subtracting 2 from a sum near 2 throws digits away; the
#    product of two non-negative factors never does, and is $\ge 0$ by construction. For $\tilde e \le 0$
#    it is $-(1 + |\tilde e|/e)\cdot(1 + e/|\tilde e|)$, the same identity with $\tilde e$'s sign, which
#    never forms the sum $e + |\tilde e|$ (that sum could overflow).
# 3. **A cap.** Each factor is capped at $\sqrt{\text{largest float}}$, so their product cannot
#    overflow to inf.
#
# The threshold is tested on the *unclamped* numbers. We rebuild it by hand, with the three policies,
# and compare with the library on the edge cases, on a few thousand random pairs (a quarter of them with
# a negative estimate), and in float32, where the cap is needed first
# ($\sqrt{3.4\cdot10^{38}} \approx 1.8\cdot10^{19}$):
# :::

# %% tags=["hide-cell"]
def surprise_by_hand(e, e_hat, sigma=0.01, threshold="exceeds", floor=SURPRISE_FLOOR, negative_estimate="signed"):
    """Eq. 5 with minimm's three guards, and its three policies where ẽ is negative (ẽ = +0.0 counts as
    positive: the code's e/ẽ is +inf there, the limit from above; -0.0 as negative)."""
    cap = torch.finfo(e.dtype).max ** 0.5
    e_c = e.clamp(min=floor)  # 1. the floor, on e ...
    if negative_estimate == "clamp":
        eh_c = e_hat.clamp(min=floor)  # ... and on ẽ itself: a negative estimate reads as 1e-6
        d = (e_c - eh_c).abs()
        bracket = (d / e_c).clamp(max=cap) * (d / eh_c).clamp(max=cap)  # 2. the square form, 3. the cap
    else:
        size = e_hat.abs().clamp(min=floor)  # ... and on |ẽ|
        d = (e_c - size).abs()
        square = (d / e_c).clamp(max=cap) * (d / size).clamp(max=cap)  # ẽ > 0: (e - ẽ)² / (e ẽ)
        below = -(1 + size / e_c).clamp(max=cap) * (1 + e_c / size).clamp(max=cap)  # ẽ <= 0: -(e + |ẽ|)² / (e |ẽ|)
        positive = ~torch.signbit(e_hat)  # ẽ > 0, or +0.0
        bracket = torch.where(positive, square, below if negative_estimate == "signed" else torch.zeros_like(below))
    gap = (e - e_hat).abs()  # the threshold sees the unclamped numbers
    passes = gap > sigma if threshold == "exceeds" else gap < sigma
    return torch.where(passes, bracket, torch.zeros_like(bracket))


g = torch.Generator().manual_seed(0)
random_pairs = torch.cat([edge, torch.rand(4000, 2, generator=g, dtype=torch.float64) * 0.2 - 0.05])
e_r, eh_r = random_pairs[:, 0], random_pairs[:, 1]
assert (eh_r <= 0).double().mean() > 0.2  # negative estimates are well represented
for policy in NEGATIVE_ESTIMATE_POLICIES:
    for threshold in ("exceeds", "within"):
        ours = surprise_by_hand(e_r, eh_r, threshold=threshold, negative_estimate=policy)
        theirs = surprise_reward(e_r, eh_r, threshold=threshold, negative_estimate=policy)
        torch.testing.assert_close(ours, theirs, rtol=0, atol=0)
        assert torch.isfinite(theirs).all()
# the default is "signed": ≥ 0 where ẽ > 0, ≤ -4 where ẽ ≤ 0 and the threshold passes
default = surprise_reward(e_r, eh_r)
torch.testing.assert_close(default, surprise_by_hand(e_r, eh_r), rtol=0, atol=0)
passed = (e_r - eh_r).abs() > 0.01
assert (default[~torch.signbit(eh_r)] >= 0).all() and (default[torch.signbit(eh_r) & passed] <= -4 + 1e-9).all()
for policy in NEGATIVE_ESTIMATE_POLICIES:
    print(f"library on the edge cases, {policy:6s}:",
          [f"{v:.4g}" for v in surprise_reward(edge[:, 0], edge[:, 1], negative_estimate=policy).tolist()])

# float32, an absurd error against a zero estimate: the factor e/|ẽ| overflows without its cap
big_e, zero_estimate = torch.tensor([1e35]), torch.tensor([0.0])
uncapped = 1 + big_e / SURPRISE_FLOOR
capped = {p: surprise_reward(big_e, zero_estimate, negative_estimate=p) for p in NEGATIVE_ESTIMATE_POLICIES}
print("float32, e = 1e35, ẽ = 0: uncapped factor", uncapped.item(), "| library:",
      {p: f"{v.item():.3g}" for p, v in capped.items()})
assert torch.isinf(uncapped).all() and all(torch.isfinite(v).all() for v in capped.values())

# %% [markdown]
# :::{admonition} Replication notes: accuracy where e and ẽ are close
# :class: dropdown
#
# The square form also buys accuracy where the two numbers are close. In float32, $e = 0.3$ and
# $\tilde e = 0.3001$ or $0.2999$: the true bracket is $1.1\cdot10^{-7}$ either way, the naive form
# gives 0 for one and twice the truth for the other. (These values are far below σ and are never paid;
# the point is that the library's number is the right one wherever it is used.)
# :::

# %% tags=["hide-cell"]
e32 = torch.tensor([0.3, 0.3])
eh32 = torch.tensor([0.3001, 0.2999])
truth = ((e32.double() - eh32.double()) ** 2 / (e32.double() * eh32.double()))
print("naive:", naive_surprise(e32, eh32).tolist())
print("minimm (σ = 0):", surprise_reward(e32, eh32, sigma=0.0).tolist())
print("exact:", truth.tolist())
torch.testing.assert_close(surprise_reward(e32, eh32, sigma=0.0).double(), truth, rtol=1e-3, atol=0)

# %% [markdown]
# ## 7.5 The meta-critic by hand, and one online step
#
# The meta-critic has the forward model's shape — two hidden ReLU layers (50 and 30 units on Mountain
# Car), input $[s, a]$, linear output — with one output instead of $n$. One class serves both.
#
# In Mountain Car both networks learn **online**, from the transition just made, and the authors' code
# did it in a particular order: the meta-critic regresses onto the forward model's
# error *before* the forward model takes its own step on that transition. The easy-to-miss step is to
# compute $e_t$ once, use it as the forward model's loss and (detached) as the meta-critic's target,
# and only then step both.
#
# To check our step against `minimm` we make a `PopulationAgent` with one meta-critic agent in float64,
# copy its initial forward model and meta-critic into our hand-made networks through the views of
# `minimm.core.networks.layers`, and let both take one step on the same transition.

# %%
class HandMLP:
    """Two hidden ReLU layers, linear output, each layer x @ W + b; weights taken from minimm's layout."""

    def __init__(self, flat, spec, lr):
        views = layers(flat, spec)  # weights [1, in, out] and biases [1, 1, out], views into `flat`
        self.params = []
        for k in range(3):
            self.params += [views[f"w{k}"][0].clone().requires_grad_(), views[f"b{k}"][0, 0].clone().requires_grad_()]
        self.opt = torch.optim.Adam(self.params, lr=lr)

    def __call__(self, s, a):
        W0, b0, W1, b1, W2, b2 = self.params
        h = torch.relu(torch.cat([s, a], dim=-1) @ W0 + b0)
        h = torch.relu(h @ W1 + b1)
        return h @ W2 + b2

    def flat(self, spec):
        """Our weights in minimm's flat [1, n_params] layout, to compare."""
        out = torch.zeros(1, spec.n_params, dtype=self.params[0].dtype)
        views = layers(out, spec)
        for k in range(3):
            views[f"w{k}"][0] = self.params[2 * k].detach()
            views[f"b{k}"][0, 0] = self.params[2 * k + 1].detach()
        return out


config = preset("mountaincar", "meta_critic", seed=0, dtype="float64", compile=False)
agent = PopulationAgent([config], obs_dim=2, action_dim=1)
fm = HandMLP(agent.nets["fm"], agent.specs["fm"], lr=config.lr_fm)  # α_fm = 2e-4, the authors' code (text: 1e-4)
mc = HandMLP(agent.nets["mc"], agent.specs["mc"], lr=config.lr_mc)  # α_mc = 2e-4

# one real transition of Mountain Car, from a reset, with a push to the right
env = make_population_env("mountaincar", [0])
obs = env.reset(0)[None].astype(np.float64)
action = np.array([[0.7]])
next_obs, reward, terminated, truncated = env.step(action, np.array([0]))
s, a, s2 = (torch.as_tensor(np.asarray(x, dtype=np.float64)) for x in (obs, action, next_obs))

# %% [markdown]
# First the forward pass of the meta-critic and its loss, against `estimate_error` and
# `meta_critic_loss` (which take `[P, B, …]` tensors: one agent, here a batch of one):

# %%
e = ((s2 - fm(s, a)) ** 2).mean(dim=-1)  # eq. 2, with the graph to θ_fm
e_hat = mc(s, a).squeeze(-1)  # eq. 4
mc_loss = ((e_hat - e.detach()) ** 2).mean()  # the second term of eq. 6, e detached

lib_e = forward_model_error(agent.nets["fm"], agent.specs["fm"], s[None], a[None], s2[None])[0]
lib_e_hat = estimate_error(agent.nets["mc"], agent.specs["mc"], s[None], a[None])[0]
lib_loss, lib_estimate = meta_critic_loss(agent.nets["mc"], agent.specs["mc"], s[None], a[None], lib_e[None])
torch.testing.assert_close(lib_e, e.detach(), rtol=1e-12, atol=0)
torch.testing.assert_close(lib_e_hat, e_hat.detach(), rtol=1e-12, atol=0)
torch.testing.assert_close(lib_estimate[0], e_hat.detach(), rtol=1e-12, atol=0)
torch.testing.assert_close(lib_loss, mc_loss.detach(), rtol=1e-12, atol=0)
print(f"e = {e.item():.6f}, ẽ = {e_hat.item():.6f}, meta-critic loss = {mc_loss.item():.3e}")

# %% [markdown]
# Now the step, by hand, in the authors' order — then the library's, through one `observe` call. The
# agent's replay buffer then holds a single transition, fewer than the 64 DDPG needs, so in this call
# only the forward model and the meta-critic learn. `observe` returns the error and estimate of the
# current transition, computed before the step.

# %%
fm.opt.zero_grad()
e.mean().backward()  # the forward model: the first term of eq. 6
fm.opt.step()
mc.opt.zero_grad()
mc_loss.backward()  # the meta-critic: its target was the error *before* the forward model's step
mc.opt.step()

info = agent.observe([0], obs, action, reward, next_obs, np.zeros(1))
assert agent.updates[0] == 0  # no DDPG update yet
np.testing.assert_allclose([info["error"][0], info["estimate"][0]], [e.item(), e_hat.item()], rtol=1e-12)
for name, hand in (("fm", fm), ("mc", mc)):
    torch.testing.assert_close(agent.nets[name], hand.flat(agent.specs[name]), rtol=1e-12, atol=1e-15)
moved = {name: (agent.nets[name] - hand.flat(agent.specs[name])).abs().max().item() for name, hand in (("fm", fm), ("mc", mc))}
print("largest difference, library vs hand, after the step:", moved)
print("intrinsic reward of this transition: tanh(eq. 5) =", info["intrinsic"][0])

# %% [markdown]
# ## 7.6 A meta-critic agent
#
# Now the paper's third agent of Table I: DDPG plus the reward of eq. 5 (in the code's form,
# $\tanh(r^\text{imc})$; `squash_single=False` gives the raw value), with the default policy
# `negative_estimate="signed"`. To see $e_t$ and $\tilde e_t$ on
# every transition the agent makes we write the training loop ourselves — the loop of `Trainer`
# without its test episodes — and keep what `observe` returns.
#
# The budget: in full mode 20,000 steps (about 20 episodes of 999 steps); in fast mode 2,000 steps, with
# the eager, uncompiled update.

# %%
STEPS = budget(full=20_000, fast=2_000)
config = preset("mountaincar", "meta_critic", seed=0, compile=not fast_mode())
env = make_population_env("mountaincar", [0])
agent = PopulationAgent([config], env.observation_dim, env.action_dim)
log = {k: np.zeros(STEPS) for k in ("error", "estimate", "intrinsic", "position")}
obs = env.reset(0)[None]
agent.reset_noise(0)
for t in range(STEPS):
    action = agent.act(obs, [0])
    next_obs, reward, terminated, truncated = env.step(action, np.array([0]))
    done = terminated | truncated  # a time limit is terminal, as in the authors' code
    info = agent.observe([0], obs, action, reward, next_obs, done.astype(np.float64))
    for k in ("error", "estimate", "intrinsic"):
        log[k][t] = info[k][0]
    log["position"][t] = obs[0, 0]
    obs = next_obs
    if done[0]:
        obs = env.reset(0)[None]
        agent.reset_noise(0)
E, Eh = log["error"], log["estimate"]
print(f"{STEPS} steps; ẽ ≤ 0 on {np.mean(Eh <= 0):.0%} of them; |e − ẽ| > σ on {np.mean(np.abs(E - Eh) > 0.01):.1%}")

# %% [markdown]
# Top: $e_t$ and $\tilde e_t$ on every transition, on a "symlog" axis (logarithmic away from 0, linear
# near it, so that negative estimates show below the line). Bottom: the reward paid on each transition,
# $\tanh(r^\text{imc}_t)$, with the default policy `"signed"`. Look at three things.
#
# - At the start the estimate (about 0.3 from the initial weights, far above the error) comes down onto
#   the error over the first hundred or so steps. While it is more than σ above the error, each
#   transition is paid the surprise "a large error expected and not met", close to $+1$.
# - Then the estimate follows the error up and down the car's swings, one update behind, and where the
#   error dips it overshoots below zero: in the full run $\tilde e \le 0$ on almost half of the
#   transitions. A linear output regressed on one transition at a time is a rough guess, not a
#   calibrated error bar.
# - The estimate's swings reach $10^{-2}$ on both sides of zero while the error itself is $10^{-4}$ to
#   $10^{-3}$. Where a swing passes σ the reward comes in bursts of both signs: $\approx +1$ where the
#   estimate swings above the error, $\approx -1$ where it swings below zero. In the full run such bursts
#   fill much of the first half of the run and come back later, with long silences in between.
#
# In fast mode the run is 2,000 steps, about two episodes: it shows the estimate coming down, following
# the error, and the first bursts. The full budget shows the error falling to $10^{-5}$–$10^{-4}$ while
# the estimate keeps swinging, and the later bursts.

# %% mystnb={"image": {"alt": "The forward model's error and the meta-critic's estimate against the environment step, during one online run."}}
steps = np.arange(STEPS)
fig, (ax0, ax1) = plt.subplots(2, 1, figsize=(12, 6), sharex=True, constrained_layout=True)
ax0.plot(steps, Eh, lw=0.5, color="tab:orange", label=r"estimate $\tilde e_t$ (meta-critic)")
ax0.plot(steps, E, lw=0.5, color="tab:blue", label=r"error $e_t$ (forward model)")
ax0.set_yscale("symlog", linthresh=1e-5)
ax0.axhline(0, color="gray", lw=0.5)
ax0.set_ylabel("error, estimate")
ax0.legend(loc="upper right")
ax1.plot(steps, log["intrinsic"], lw=0.5, color="tab:green")
ax1.set_ylabel(r"$\tanh(r^\mathrm{imc}_t)$")
ax1.set_xlabel("environment step (each one online update)")
plt.show()

late = slice(STEPS // 2, None)
print(f"second half of the run: median e = {np.median(E[late]):.1e}, median |e − ẽ| = {np.median(np.abs(E - Eh)[late]):.1e}")
assert np.median(np.abs(E - Eh)[late]) > np.median(E[late])  # the estimate misses by more than the error itself

# %% [markdown]
# ### What each policy pays on this run
#
# The three policies differ only on the transitions where $\tilde e \le 0$ and the miss exceeds σ. The
# agent was trained with `"signed"`, but eq. 5 is a function of $(e, \tilde e)$ alone, so we can pay the
# same transitions under the other two policies. (An agent trained under another policy would have
# learned differently and met other transitions; this shows what each rule makes of the same numbers.)

# %%
# float32, as inside the agent: the same numbers, the same comparisons with σ
E_t, Eh_t = torch.from_numpy(E.astype(np.float32)), torch.from_numpy(Eh.astype(np.float32))
paid_by = {p: torch.tanh(surprise_reward(E_t, Eh_t, negative_estimate=p)).numpy() for p in NEGATIVE_ESTIMATE_POLICIES}
differ = (Eh <= 0) & (np.abs(E - Eh) > 0.01)
block = STEPS // 20
worst = differ[: 20 * block].reshape(20, block).mean(axis=1).max()
for policy, r in paid_by.items():
    print(f"{policy:6s}: mean reward per transition {r.mean():+.3f}; about +1 on {np.mean(r > 0.5):5.1%} "
          f"of the transitions, about -1 on {np.mean(r < -0.5):5.1%}")
print(f"the policies differ on {differ.mean():.1%} of the transitions (ẽ ≤ 0 and |e − ẽ| > σ), "
      f"on {worst:.0%} in the worst block of {block} steps")
np.testing.assert_allclose(paid_by["signed"], log["intrinsic"], rtol=1e-5, atol=1e-6)  # what the agent was paid
assert np.array_equal(paid_by["signed"][~differ], paid_by["clamp"][~differ])
assert np.array_equal(paid_by["zero"][~differ], paid_by["clamp"][~differ])
assert (paid_by["signed"][differ] < -0.99).all() and (paid_by["zero"][differ] == 0).all()
assert (paid_by["clamp"][differ & (E > 1e-4)] > 0.99).all()

# %%
from IPython.display import Markdown, display  # noqa: E402

mean_paid = {policy: float(r.mean()) for policy, r in paid_by.items()}
signed_up, signed_down = np.mean(paid_by["signed"] > 0.5), np.mean(paid_by["signed"] < -0.5)
display(Markdown(
    f"Where the policies differ, `\"clamp\"` pays the largest surprise there is and `\"signed\"` the largest "
    f"punishment: the same transitions count as the best and the worst thing that can happen to the agent. "
    f"In this run ({STEPS:,} steps) they are {differ.mean():.1%} of the transitions, about one in "
    f"{round(1 / max(differ.mean(), 1 / STEPS))}, and {worst:.0%} in the busiest block of {block:,} steps. Under "
    f"`\"clamp\"` the mean reward per transition is {mean_paid['clamp']:+.3f}, "
    f"{mean_paid['clamp'] / mean_paid['zero']:.1f} times the {mean_paid['zero']:+.3f} that `\"zero\"` pays. "
    f"`\"signed\"` pays {mean_paid['signed']:+.3f} on balance: its rewards (about +1 on {signed_up:.1%} of the "
    f"transitions) and punishments (about −1 on {signed_down:.1%}) "
    + ("nearly cancel." if abs(mean_paid["signed"]) < 0.2 * mean_paid["zero"] else "partly cancel.")))

# %% [markdown]
# ## 7.7 The threshold on real data
#
# Now the two readings of σ on the pairs $(e_t, \tilde e_t)$ this agent actually met. Each panel shows
# every transition of the run at its error and estimate (the estimate on a symlog axis again, to show the
# negative ones), coloured by the reward it would get under the default policy: $\tanh$ of eq. 5 with
# "exceeds" (left, the default) and with "within" (right, the equation as printed). Red is a reward, blue a
# punishment, grey points get nothing. The dashed lines are $\tilde e = e \pm \sigma$.

# %% tags=["hide-input"] mystnb={"image": {"alt": "The reward of eq. 5 on the recorded transitions, error against estimate, under the thresholds 'within' and 'exceeds', grey where nothing is paid."}}
rules = {rule: torch.tanh(surprise_reward(E_t, Eh_t, sigma=0.01, threshold=rule)).numpy() for rule in ("exceeds", "within")}
fig, axes = plt.subplots(1, 2, figsize=(13, 4.6), sharey=True, constrained_layout=True)
line = np.logspace(-9, 0, 200)
for ax, (rule, r) in zip(axes, rules.items()):
    paid = r != 0
    ax.scatter(E[~paid], Eh[~paid], s=2, c="lightgray")
    sc = ax.scatter(E[paid], Eh[paid], s=2, c=r[paid], vmin=-1, vmax=1, cmap="RdBu_r")
    ax.plot(line, line + 0.01, "k--", lw=0.8)
    ax.plot(line, line - 0.01, "k--", lw=0.8)
    ax.set_xscale("log")
    ax.set_yscale("symlog", linthresh=1e-5)
    ax.set_xlim(max(E.min(), 1e-9), 1)
    ax.set_xlabel(r"prediction error $e$")
    ax.set_title(f'threshold="{rule}"\npaid on {paid.mean():.0%} of transitions, mean |reward| {np.abs(r).mean():.2f}')
axes[0].set_ylabel(r"meta-critic's estimate $\tilde e$")
fig.colorbar(sc, ax=axes, label=r"$\tanh(r^\mathrm{imc})$")
plt.show()

# %% [markdown]
# Under "within" the reward goes to most transitions, late in the full run to almost all of them: the
# mass of small errors near the origin, where an estimate swinging around a small error makes the
# *ratio* $e/\tilde e$ enormous, and a negative estimate makes the bracket as large with the opposite
# sign. That is the meta-critic's noise paid as surprise, the very case the paper's text says σ exists to
# prevent. We use "exceeds".
#
# "Exceeds" is the right reading, but not a cure-all. Look at the two bands at $|\tilde e| > \sigma$ in
# the left panel: transitions with a *small* error where the meta-critic was off by more than σ. By the
# paper's definition the upper band (red) is a surprise — a large error expected and not met — but the
# expectation there is the meta-critic's swing, not something learned about the world. The lower band
# (blue) "expects" a negative error, which no world can produce; the default policy punishes it. The cell
# below counts the transitions paid with an error below σ/10: late in the full run they are about four in
# five of those "exceeds" pays, about half of them in the lower band. The paper saw something like it
# (§V): a meta-critic that misjudged the error "led to constant generation of an intrinsic reward which
# fed the critic with a noisy signal".

# %%
tiny = E < 0.01 / 10
share_tiny = np.abs(rules["within"])[tiny].sum() / np.abs(rules["within"]).sum()
print(f"'within' pays {np.mean(rules['within'] != 0):.0%} of transitions, 'exceeds' {np.mean(rules['exceeds'] != 0):.0%}; "
      f"{share_tiny:.0%} of the 'within' reward (in size) goes to errors below σ/10")
for name, part in (("first", slice(0, STEPS // 2)), ("second", slice(STEPS // 2, None))):
    paid = rules["exceeds"][part] != 0
    print(f"{name} half: 'exceeds' pays {paid.mean():.0%} of transitions; of those, {np.mean(tiny[part][paid]):.0%} "
          f"have an error below σ/10 and {np.mean(Eh[part][paid] < 0):.0%} a negative estimate")
assert np.mean(rules["within"] != 0) > np.mean(rules["exceeds"] != 0)
if not fast_mode():  # the full run's finding; fast mode's errors have not come down that far yet
    assert share_tiny > 0.5, f"only {share_tiny:.0%} of the 'within' reward goes to errors below σ/10"
np.testing.assert_allclose(rules["exceeds"], log["intrinsic"], rtol=1e-5, atol=1e-6)  # what the agent was paid

# %% [markdown]
# The last line checks that the "exceeds" colours are exactly what the agent was paid during training.
#
# Chapter 8 puts the two signals together: the gate of eq. 7 passes whichever of $\tanh(e)$ and
# $\tanh(r^\text{imc})$ is larger, so that an agent is driven by novelty when nothing surprises it, and
# by surprise when something does. A punishment never passes the gate, so under the default policy the
# gated agent is never punished for a negative estimate.
#
# ```{admonition} Summary
# :class: tip
# - The meta-critic (eq. 4) learns to predict the forward model's error $e_t$ from $(s_t, a_t)$; eq. 6 is
#   two regressions side by side, the error detached in the second. Online, the meta-critic steps on the
#   error *before* the forward model's step on the same transition.
# - Predictive surprise (eq. 5) pays where the error is far from its estimate, larger or smaller:
#   $(e - \tilde e)^2/(e\,\tilde e)$, a function of the ratio $e/\tilde e$, with σ a threshold that
#   $|e - \tilde e|$ must *exceed* (the text and the code; the printed "<" pays the meta-critic's noise).
# - It is the paper's second kind of motivation, surprise rather than ignorance, meant to give a short,
#   large burst of reward early in learning. What it pays for white noise is exercise 3.
# - The meta-critic's linear output is often $\le 0$. `negative_estimate` says what eq. 5 pays there:
#   `"signed"` (default, the authors' July 2020 code: a punishment of about $-1$ for the meta-critic agent,
#   $\tanh(e)$ through the gate), `"zero"` (the April 2020 code: 0, $\tanh(e)$ through the gate) or
#   `"clamp"` (a maximal surprise of about $+1$; `minimm`'s earlier behaviour, kept as an ablation).
# - `minimm`'s eq. 5 never returns NaN or inf: a floor, the square form and a cap.
# ```
#
# ## Exercises

# %% [markdown]
# Each exercise gives you a function to complete: its body raises `NotImplementedError` until you write
# it. The solution cell after it is hidden in the book and removed from the student notebooks; the check
# cell below it calls your function by name and tests it against `minimm` or a known answer.

# %% [markdown]
# ### Exercise 1: how wrong must the meta-critic be to pay 1? [3 points]
#
# Find the ratio $\rho = e/\tilde e > 1$ at which the bracket of eq. 5 equals 1, in closed form, and
# complete `unit_surprise_ratio()` to return it. The check asks `surprise_reward` (σ = 0) whether it pays 1
# for an error $\rho$ times larger *and* $\rho$ times smaller than the estimate, at any scale.

# %%
def unit_surprise_ratio() -> float:
    """The ratio ρ = e/ẽ > 1 at which e/ẽ + ẽ/e - 2 = 1."""
    raise NotImplementedError("Exercise 1: solve ρ + 1/ρ - 2 = 1 for ρ > 1")


# %% tags=["solution", "hide-cell"]
def unit_surprise_ratio() -> float:
    """The ratio ρ = e/ẽ > 1 at which e/ẽ + ẽ/e - 2 = 1."""
    return (3 + math.sqrt(5)) / 2  # the larger root of ρ² - 3ρ + 1 = 0


# %% tags=["check"]
rho_1 = unit_surprise_ratio()
assert rho_1 > 1, f"unit_surprise_ratio() = {rho_1}; the question asks for the root above 1"
scales = torch.tensor([1e-4, 1e-2, 1.0, 50.0], dtype=torch.float64)
larger = surprise_reward(rho_1 * scales, scales, sigma=0.0)
smaller = surprise_reward(scales, rho_1 * scales, sigma=0.0)
print("ρ =", rho_1, "pays", larger.tolist(), smaller.tolist())
torch.testing.assert_close(larger, torch.ones_like(scales), msg="an error ρ times larger than expected must pay 1")
torch.testing.assert_close(smaller, torch.ones_like(scales), msg="an error ρ times smaller than expected must pay 1")

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# $\rho + 1/\rho - 2 = 1$ gives $\rho^2 - 3\rho + 1 = 0$, so $\rho = (3 + \sqrt 5)/2 \approx 2.618$, the
# square of the golden ratio. By the symmetry $\rho \leftrightarrow 1/\rho$ the other root, $1/\rho$, is
# the "smaller than expected" case. Without the threshold the reward depends only on the ratio, so the
# scale does not matter; with σ it does, since σ is an absolute difference.
# :::

# %% [markdown]
# ### Exercise 2: the other order [3 points]
#
# With replay buffers (Half Cheetah) the authors' code ran the other order: the forward model steps
# first, and the meta-critic regresses onto the *updated* model's error. Complete
# `other_order_step(fm, mc, s, a, s2)`: one online step of two `HandMLP`s in that order, returning the
# error before and after the forward model's step. The check starts from the same weights as the hand-made
# step above and tests that your forward model steps exactly as the library's, that your target is the
# error of the library's updated forward model, and that the library's online `observe` agrees with the
# authors' order and not with yours. How large is the difference after one step?

# %%
def other_order_step(fm: HandMLP, mc: HandMLP, s: torch.Tensor, a: torch.Tensor,
                     s2: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Step fm on its error, then mc on fm's *new* error; return (error before, error after) fm's step."""
    raise NotImplementedError("Exercise 2: the forward model first, then the meta-critic on the new error")


# %% tags=["solution", "hide-cell"]
def other_order_step(fm: HandMLP, mc: HandMLP, s: torch.Tensor, a: torch.Tensor,
                     s2: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Step fm on its error, then mc on fm's *new* error; return (error before, error after) fm's step."""
    e_before = ((s2 - fm(s, a)) ** 2).mean(dim=-1)
    fm.opt.zero_grad()
    e_before.mean().backward()
    fm.opt.step()  # the forward model first ...
    with torch.no_grad():
        e_after = ((s2 - fm(s, a)) ** 2).mean(dim=-1)  # ... then its new error is the target
    mc.opt.zero_grad()
    ((mc(s, a).squeeze(-1) - e_after) ** 2).mean().backward()
    mc.opt.step()
    return e_before.detach(), e_after


# %% tags=["check"]
config64 = preset("mountaincar", "meta_critic", seed=0, dtype="float64", compile=False)
fresh = PopulationAgent([config64], obs_dim=2, action_dim=1)
mc_start = fresh.nets["mc"].clone()
fm2 = HandMLP(fresh.nets["fm"], fresh.specs["fm"], lr=config64.lr_fm)
mc2 = HandMLP(fresh.nets["mc"], fresh.specs["mc"], lr=config64.lr_mc)
e_before, e_after = other_order_step(fm2, mc2, s, a, s2)

fresh.observe([0], s.numpy(), a.numpy(), np.zeros(1), s2.numpy(), np.zeros(1))  # the authors' online order
torch.testing.assert_close(fm2.flat(fresh.specs["fm"]), fresh.nets["fm"], rtol=1e-12, atol=1e-15,
                           msg="the forward model's step is the same in both orders; yours differs from the library's")
lib_after = forward_model_error(fresh.nets["fm"], fresh.specs["fm"], s[None], a[None], s2[None])[0]
torch.testing.assert_close(e_after, lib_after, rtol=1e-12, atol=0,
                           msg="the target must be the error of the forward model after its step")
assert (mc2.flat(fresh.specs["mc"]) - mc_start).abs().max() > 0.5 * config64.lr_mc, "the meta-critic did not step"
other_order = (fresh.nets["mc"] - mc2.flat(fresh.specs["mc"])).abs().max().item()
authors_order = (fresh.nets["mc"] - mc.flat(fresh.specs["mc"])).abs().max().item()
print(f"target before the step {e_before.item():.6f}, after {e_after.item():.6f}")
print(f"meta-critic, library vs other order: {other_order:.2e}; vs authors' order: {authors_order:.2e}")
assert authors_order < 1e-14 < other_order, "the library follows the authors' order, not the other one"

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# After one step the two orders differ only in the last digits: Adam's first step is
# $\alpha_{\rm mc}\,g/(|g| + \epsilon_{\rm Adam})$, about $\pm\alpha_{\rm mc}$ for every weight whatever the
# size of the gradient $g$, and the two targets give gradients of the same sign; only Adam's small
# $\epsilon_{\rm Adam}$ lets the difference through. The library agrees with the authors' order to rounding
# and not with the other.
# From the second step on Adam's moments remember the gradients and the two orders become two slightly
# different learning rules; an exact replication needs the authors' order.
# :::

# %% [markdown]
# ### Exercise 3: does the meta-critic cure the white-noise problem? [3 points]
#
# Chapter 6 ended with a noise dimension $\xi \sim \mathcal N(0, 0.2^2)$ that keeps the forward model's
# error at a floor forever. Take a forward model that is perfect on position and velocity, so that the
# error of a transition is $e_t = \xi_{t+1}^2 / 3$, and the best meta-critic there is for it: the one
# that predicts the mean error of the transitions, the same $\tilde e$ for every one (it minimises the
# squared miss). Complete `noise_rewards(xi)`: for draws `xi` of $\xi$, the meta-critic agent's reward
# $\tanh$(eq. 5) (default "exceeds", σ = 0.01) and the forward-model reward $\tanh(e_t)$, one per draw.
# The check runs it on 100,000 draws: how often does eq. 5 pay, and how much on average, compared with
# $\tanh(e_t)$?

# %%
def noise_rewards(xi: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(tanh of eq. 5 with the best constant meta-critic, tanh(e)) for e = ξ²/3, one value per draw."""
    raise NotImplementedError("Exercise 3: pay pure noise by eq. 5 and by eq. 3")


# %% tags=["solution", "hide-cell"]
def noise_rewards(xi: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(tanh of eq. 5 with the best constant meta-critic, tanh(e)) for e = ξ²/3, one value per draw."""
    e_noise = xi**2 / 3
    e_hat_noise = torch.full_like(e_noise, e_noise.mean().item())  # the best constant estimate: the mean
    return torch.tanh(surprise_reward(e_noise, e_hat_noise)), torch.tanh(e_noise)


# %% tags=["check"]
xi = torch.from_numpy(0.2 * np.random.default_rng(0).standard_normal(100_000))
surprise_paid, fm_paid = noise_rewards(xi)
assert surprise_paid.shape == fm_paid.shape == xi.shape, "one reward of each kind per draw"
assert ((surprise_paid >= -1) & (surprise_paid <= 1)).all() and ((fm_paid >= 0) & (fm_paid < 1)).all(), \
    "tanh of a reward lies in [-1, 1], tanh(e) of an error in [0, 1)"
# the reference values hold the solution's formula: hidden from the student's copy
### BEGIN HIDDEN TESTS
e_noise = xi**2 / 3
torch.testing.assert_close(fm_paid, torch.tanh(e_noise), msg="the forward-model reward differs")
best = e_noise.mean()  # the constant that minimises the mean squared miss
torch.testing.assert_close(surprise_paid, torch.tanh(surprise_reward(e_noise, torch.full_like(e_noise, best.item()))),
                           msg="eq. 5 against the best constant meta-critic differs")
assert (surprise_paid > 0).double().mean() > 0.5
assert surprise_paid.mean() > 10 * fm_paid.mean()
### END HIDDEN TESTS
print(f"eq. 5 pays on {(surprise_paid > 0).double().mean():.0%} of transitions, mean {surprise_paid.mean():.3f}; "
      f"tanh(e) pays on all of them, mean {fm_paid.mean():.4f}")

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# No — it makes it worse. The meta-critic can learn the *mean* error of the noisy transitions, but eq. 5
# compares each transition's error with that mean, and a squared Gaussian scatters around its mean by
# more than its mean ($e_t$ is a scaled $\chi^2_1$: its standard deviation is $\sqrt 2$ times its mean).
# So $|e_t - \tilde e_t|$ exceeds σ on about half the transitions, and $e/\tilde e$ is far from 1
# whenever $\xi$ is large *or* near 0: the noise pays a reward of about 0.5 per step, some forty times
# what $\tanh(e)$ pays. Predictive surprise, transition by transition, is not a cure for white noise, and
# the paper does not offer it as one; only a model that stops predicting the unpredictable is (ICM, RND,
# chapter 6).
# :::

# %% [markdown]
# ### Exercise 4: the authors' formulas, transcribed [4 points]
#
# The policies of this chapter come from two versions of the authors' code, which computed eq. 5 with no
# guard at all. Transcribe them as the code wrote them (the plain formula $e/\tilde e + \tilde e/e - 2$,
# and the threshold "exceeds"):
#
# - `july_meta_critic(e, e_hat)`: the July 2020 pure-surprise agent, $\tanh(e/\tilde e + \tilde e/e - 2)$
#   where $|e - \tilde e| > \sigma$, else 0;
# - `april_gated(e, e_hat)`: the April 2020 gated agent, $\max\big(\tanh(e),\, s\big)$ with the surprise
#   $s = \max(\tanh(e/\tilde e + \tilde e/e - 2), 0)$ where $|e - \tilde e| > \sigma$, else 0.
#
# The check compares them, wherever your transcription is finite, with `minimm`'s intrinsic reward of the
# meta-critic agent under `"signed"` and of the gated agent under `"zero"`, on random pairs that include
# negative and zero estimates.

# %%
def july_meta_critic(e: torch.Tensor, e_hat: torch.Tensor, sigma: float = 0.01) -> torch.Tensor:
    """The July 2020 code's pure-surprise reward, no guard."""
    raise NotImplementedError("Exercise 4: transcribe the July 2020 meta-critic reward")


def april_gated(e: torch.Tensor, e_hat: torch.Tensor, sigma: float = 0.01) -> torch.Tensor:
    """The April 2020 code's gated reward, no guard."""
    raise NotImplementedError("Exercise 4: transcribe the April 2020 gated reward")


# %% tags=["solution", "hide-cell"]
def july_meta_critic(e: torch.Tensor, e_hat: torch.Tensor, sigma: float = 0.01) -> torch.Tensor:
    """The July 2020 code's pure-surprise reward, no guard."""
    bracket = torch.tanh(e / e_hat + e_hat / e - 2)
    return torch.where((e - e_hat).abs() > sigma, bracket, torch.zeros_like(bracket))


def april_gated(e: torch.Tensor, e_hat: torch.Tensor, sigma: float = 0.01) -> torch.Tensor:
    """The April 2020 code's gated reward, no guard."""
    surprise = torch.clamp(torch.tanh(e / e_hat + e_hat / e - 2), min=0)
    surprise = torch.where((e - e_hat).abs() > sigma, surprise, torch.zeros_like(surprise))
    return torch.maximum(torch.tanh(e), surprise)


# %% tags=["check"]
from minimm.agent.settings import motivation_settings  # noqa: E402
from minimm.core.motivations import KIND_CODES, intrinsic_reward  # noqa: E402

g = torch.Generator().manual_seed(4)
e_pairs = torch.rand(1, 20_000, generator=g, dtype=torch.float64) * 0.05
e_hat_pairs = torch.rand(1, 20_000, generator=g, dtype=torch.float64) * 0.08 - 0.03  # ẽ < 0 on three in eight
e_pairs[0, :50], e_hat_pairs[0, 50:100] = 0.0, 0.0  # exact zeros, where the code divided by zero
july, april = july_meta_critic(e_pairs, e_hat_pairs), april_gated(e_pairs, e_hat_pairs)
# where the code divided by zero its bracket was inf or NaN (tanh then gives ±1 or NaN): no result to compare
finite = torch.isfinite(e_pairs / e_hat_pairs + e_hat_pairs / e_pairs)
assert finite.double().mean() > 0.99 and not finite[0, :100].any()
for kind, policy, theirs in (("meta_critic", "signed", july), ("gated", "zero", april)):
    settings = motivation_settings([preset("mountaincar", kind, negative_estimate=policy)])
    ours = intrinsic_reward(torch.tensor([KIND_CODES[kind]]), e_pairs, e_hat_pairs, settings)
    torch.testing.assert_close(ours[finite], theirs[finite], rtol=1e-9, atol=1e-9,
                               msg=f"the {kind} agent under '{policy}' differs from your transcription")
    assert torch.isfinite(ours).all()
print(f"minimm agrees with both transcriptions on the {finite.double().mean():.1%} of the pairs where they are "
      "finite, and is finite on the rest")

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# Each is one line of `torch.where` around the plain formula. Where $\tilde e < 0$ the July bracket is
# negative and its $\tanh$ is about $-1$: that is `"signed"`. The April code's $\max(\cdot, 0)$ turns it
# into 0, and its gate then passes $\tanh(e)$: that is `"zero"`, and for the gated agent also what
# `"signed"` gives. Where $e = 0$ or $\tilde e = 0$ the transcriptions divide by zero (inf or NaN), which is
# where `minimm`'s guards take over.
# :::

# %% [markdown]
# ## Quiz
#
# Questions to answer without running code (the answers are in the instructor's edition).
#
# 1. What does the meta-critic predict, and from which input (eq. 4)?
# 2. Through what quantity does the bracket of eq. 5 depend on $e$ and $\tilde e$? When is it zero?
# 3. Which way does σ point in the text and the code, and what would the printed "<" pay for?
# 4. Name the three `negative_estimate` policies and say which one the replication uses.

# %% [markdown] tags=["quiz-answers"]
# :::{admonition} Answers
# :class: dropdown
#
# 1. The forward model's error $e_t$, from the state and action $(s_t, a_t)$.
# 2. Through the ratio $e/\tilde e$ only: $(e-\tilde e)^2/(e\,\tilde e) = e/\tilde e + \tilde e/e - 2$. It is
#    zero when $e = \tilde e$.
# 3. $|e - \tilde e|$ must exceed σ. The printed reading pays where error and estimate are close in absolute
#    terms, that is the meta-critic's noise around small errors.
# 4. `"signed"` (the default, the authors' July 2020 code: about $-1$ for the meta-critic agent), `"zero"`
#    (the April 2020 code: 0) and `"clamp"` (a maximal surprise of about $+1$, kept as an ablation). The
#    replication uses `"signed"`.
# :::
