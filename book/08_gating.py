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
# # 8. Gating
#
# Chapters 6 and 7 built two intrinsic rewards from the same two numbers: the forward model's prediction
# error $e_t$ and the meta-critic's estimate of it, $\tilde e_t$. The first reward is steady and small; the
# second is zero most of the time and very large when the meta-critic is caught out. The paper's last
# agent, *meta-critic gated*, does not add them: at every step it lets **one** of them through, whichever is
# larger. This chapter builds that gate (eq. 7), looks at where in the $(e, \tilde e)$ plane each signal
# wins, measures how often surprise wins while an agent trains, and then trains the four agents of the
# paper's Table I side by side.
#
# **Learning objectives.** After this chapter you can
#
# - write down the gate of eq. 7 and say what $\tanh$ and the factors $\epsilon_{\rm fm}, \epsilon_{\rm mc}$
#   do to the two signals;
# - tell, for a given $e$ and $\tilde e$, which signal passes the gate;
# - draw the agent's four modules and the signals between them;
# - say what the gate passes where the meta-critic's estimate is zero or negative, under each of the three
#   `negative_estimate` policies, and why the replication uses `"signed"`;
# - read the per-step error and estimate out of `PopulationAgent.observe` and measure how often predictive
#   surprise drives a training agent;
# - train the four agents of Table I in one population and read a short training run honestly.

# %% tags=["hide-input"]
import time

import matplotlib.pyplot as plt
import numpy as np
import torch
from matplotlib.colors import ListedColormap, LogNorm
from matplotlib.ticker import MaxNLocator
from IPython.display import Markdown, display

from minimm import toy
from minimm.agent.population import PopulationAgent
from minimm.agent.settings import motivation_settings
from minimm.analysis.scores import format_table, smooth
from minimm.book import budget, fast_mode
from minimm.kinds import AGENT_KINDS
from minimm.presets import preset
from minimm.core.motivations import KIND_CODES, intrinsic_reward
from minimm.envs import make_population_env
from minimm.paper.facts import PAPER_TABLE_II
from minimm.paper.formulas import exp_surprise_reward, gated_reward, surprise_reward
from minimm.run.trainer import Trainer, training_step
from minimm.figures import use_column_figures

use_column_figures()  # every figure at the column's width, its text at least 9 pt

torch.set_num_threads(1)  # tiny networks: a second thread only adds synchronisation
torch.manual_seed(0)
np.random.seed(0)
print("fast mode:", "on (MINIMM_FAST=1): small training budgets" if fast_mode() else "off: the full budgets below")

# %% [markdown]
# ## 8.1 Background: two signals, one reward
#
# The forward model's reward (eq. 3) is its prediction error, $r^{\rm ifm}_t = e_t$. On Mountain Car,
# once the model has seen a few hundred transitions, $e_t$ is of order $10^{-4}$ to $10^{-2}$: a small,
# dense bonus for going where the model is still wrong.
#
# The meta-critic's reward (eq. 5) is *predictive surprise*. It compares the error with its estimate and
# pays only where the two differ by more than a threshold $\sigma$ (the library's default follows the
# paper's text and the authors' code: the gap has to *exceed* $\sigma = 0.01$, see chapter 7):
#
# $$r^{\rm imc}_t = \begin{cases} \dfrac{e_t}{\tilde e_t} + \dfrac{\tilde e_t}{e_t} - 2, & |e_t - \tilde e_t| > \sigma \\[4pt] 0, & \text{otherwise.} \end{cases} \tag{5}$$
#
# The two live on different scales: when $\tilde e_t$ is near zero and $e_t$ is not, eq. 5 is huge. The
# paper observes that "predictive surprise motivation often overwhelms common predictive motivation"
# and so it **gates** them: both are squashed into $(-1, 1)$ by $\tanh$, scaled by a factor each ($\epsilon_{\rm fm}$, $\epsilon_{\rm mc}$),
# and the larger passes,
#
# $$r^{\rm i}_t = \max\left(\tanh(r^{\rm ifm}_t)\cdot\epsilon_{\rm fm},\; \tanh(r^{\rm imc}_t)\cdot\epsilon_{\rm mc}\right). \tag{7}$$
#
# The paper uses $\epsilon_{\rm fm} = \epsilon_{\rm mc} = 1$. Then, because $\tanh$ is increasing, the gate
# simply picks the larger of the raw signals: **surprise wins exactly where $r^{\rm imc}_t > e_t$**, and
# the $\tanh$ only caps what passes at 1. "Without surprise the agent is driven by predictive motivation."

# %% [markdown]
# ### The agent at a glance
#
# Four networks make the gated agent, as in the paper's Fig. 1 and 2. The **actor** picks the action,
# the **critic** rates it and the actor follows the critic's slope (chapter 5); the **forward model**
# predicts the next state and its miss is the prediction error (chapter 6); the **meta-critic** predicts
# that error, and the two numbers make the surprise (chapter 7). The gate passes one of the two intrinsic
# signals, and the critic learns from the external reward plus that one. The dashed red arrows are the
# two predictors' training signals: the error is the forward model's loss and the meta-critic's
# regression target (eq. 6). The other three agents of Table I are the same picture with a piece
# missing: the baseline has no motivation module, the forward-model agent passes $e_t$ alone, the
# meta-critic agent the surprise alone.

# %% mystnb={"image": {"alt": "Diagram of the gated agent: DDPG's actor and critic in blue, the forward model and meta-critic in orange, dashed red arrows for what trains the two predictors."}}
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch  # noqa: E402

from minimm.figures import keep_as_drawn  # noqa: E402


def draw_agent(ax) -> None:
    """The gated agent: four networks, the environment, and the signals between them (the paper's Fig. 1-2)."""
    boxes = {  # name: (x, y, width, height, colour, label)
        "env": (0.0, 4.2, 2.6, 1.1, "0.85", "environment\n(Mountain Car, ...)"),
        "actor": (4.4, 6.3, 2.6, 1.1, "#9ecae1", r"actor $\pi_\phi(s)$"),
        "critic": (4.4, 4.2, 2.6, 1.1, "#9ecae1", r"critic $Q_\theta(s, a)$"),
        "fm": (4.4, 1.9, 2.6, 1.1, "#fdd0a2", "forward model\n" r"$\Pi(s_t, a_t) = \hat s_{t+1}$ (eq. 1)"),
        "mc": (4.4, -0.3, 2.6, 1.1, "#fdd0a2", "meta-critic\n" r"$\mathrm{Meta}\Pi(s_t, a_t) = \tilde e_t$ (eq. 4)"),
        "error": (8.6, 1.9, 2.4, 1.1, "#fee6ce", "prediction error\n" r"$e_t = \frac{1}{n}\|s_{t+1} - \hat s_{t+1}\|^2$ (eq. 2)"),
        "surprise": (8.6, -0.3, 2.4, 1.1, "#fee6ce", "surprise\n" r"$r^{\rm imc}_t$ from $e_t, \tilde e_t$ (eq. 5)"),
        "gate": (12.2, 0.8, 2.2, 1.1, "#fdae6b", "gate (eq. 7)\n" r"$r^{\rm i}_t = \max(\tanh r^{\rm ifm}, \tanh r^{\rm imc})$"),
        "target": (12.2, 4.2, 2.2, 1.1, "#c7e9c0", "critic target (D1)\n" r"$r_t + r^{\rm i}_t$" "\n"
                   r"$+\ \gamma\,(1 - d)\,Q_{\theta'}(s', \pi_{\phi'}(s'))$"),
    }
    for x, y, w, h, colour, label in boxes.values():
        ax.add_patch(FancyBboxPatch((x, y), w, h, boxstyle="round,pad=0.08", fc=colour, ec="k", lw=1))
        ax.text(x + w / 2, y + h / 2, label, ha="center", va="center", fontsize=8)

    def side(name: str, where: str) -> tuple[float, float]:
        x, y, w, h, *_ = boxes[name]
        return {"left": (x, y + h / 2), "right": (x + w, y + h / 2), "top": (x + w / 2, y + h),
                "bottom": (x + w / 2, y)}[where]

    def arrow(start, end, label="", at=None, colour="k", dashed=False, rad=0.0) -> None:
        """An arrow from start to end, its label centred at `at` (default: just above the midpoint)."""
        ax.add_patch(FancyArrowPatch(start, end, arrowstyle="-|>", mutation_scale=12, color=colour, lw=1.2,
                                     ls="--" if dashed else "-", connectionstyle=f"arc3,rad={rad}"))
        if label:
            x, y = at if at else ((start[0] + end[0]) / 2, (start[1] + end[1]) / 2 + 0.15)
            ax.text(x, y, label, fontsize=8, color=colour, ha="center", va="center")

    arrow(side("actor", "left"), (1.9, 5.35), r"action $a_t = \pi_\phi(s_t)$ + noise", at=(2.9, 6.35), rad=0.3)
    arrow((0.7, 5.35), side("actor", "left"), r"state $s_t$", at=(0.5, 6.7), rad=-0.5)
    arrow(side("env", "right"), side("critic", "left"), r"$(s, a, r, s', d)$" "\n" "replay", at=(3.5, 5.2))
    arrow((0.9, 4.2), side("fm", "left"), r"$(s_t, a_t)$", at=(2.1, 2.55), rad=0.2)
    arrow((0.5, 4.2), side("mc", "left"), r"$(s_t, a_t)$", at=(1.2, 0.35), rad=0.3)
    arrow(side("fm", "right"), side("error", "left"), r"$\hat s_{t+1}$")
    arrow((2.6, 4.4), (8.6, 2.8), r"$s_{t+1}$", at=(6.0, 3.75))
    arrow(side("mc", "right"), side("surprise", "left"), r"$\tilde e_t$")
    arrow(side("error", "bottom"), side("surprise", "top"), r"$e_t$", at=(10.05, 1.4))
    arrow(side("error", "right"), (12.2, 1.6), r"$r^{\rm ifm}_t = e_t$ (eq. 3)", at=(12.0, 2.75))
    arrow(side("surprise", "right"), (12.2, 1.0))
    arrow(side("gate", "top"), side("target", "bottom"), r"$r^{\rm i}_t$", at=(13.6, 3.05))
    arrow(side("target", "left"), side("critic", "right"), "regression target (D1)")
    arrow(side("critic", "top"), side("actor", "bottom"), r"$\nabla_a Q$ (D2)", at=(6.4, 5.8))
    # training signals: the error is the forward model's loss and the meta-critic's target
    arrow((9.2, 1.9), (7.0, 2.2), "loss", at=(8.2, 1.55), colour="C3", dashed=True, rad=-0.3)
    arrow((9.0, 1.9), (7.0, 0.45), r"target $e_t$ (eq. 6)", at=(7.55, 1.0), colour="C3", dashed=True, rad=0.2)
    ax.set_xlim(-0.6, 14.8)
    ax.set_ylim(-0.9, 7.9)
    ax.axis("off")


fig, ax = plt.subplots(figsize=(14, 7))
keep_as_drawn(fig, "a diagram laid out in data coordinates: its labels do not fit its boxes at 7 inches")
draw_agent(ax)
ax.set_title("the gated agent: DDPG (blue) and the motivation module (orange); dashed red: what trains the two predictors")
plt.show()

# %% [markdown]
# ## 8.2 The gate by hand
#
# Eq. 7 is one line on top of eq. 3 and eq. 5. We take eq. 5 from the library (chapter 7 built it by hand,
# with its guards against $\tilde e \le 0$ and $e = 0$ and its three policies for $\tilde e \le 0$) and
# write the gate ourselves.

# %%
SIGMA = 0.01  # the surprise threshold σ of eq. 5 (paper and library default)


def gate_by_hand(error: torch.Tensor, estimate: torch.Tensor, sigma: float = SIGMA,
                 eps_fm: float = 1.0, eps_mc: float = 1.0) -> torch.Tensor:
    """r^i of eq. 7 from the prediction error e and the meta-critic's estimate ẽ."""
    r_ifm = error                                     # eq. 3: the error is the forward model's reward
    r_imc = surprise_reward(error, estimate, sigma)   # eq. 5: zero unless |e - ẽ| > σ
    # eq. 7: squash each signal to (-1, 1), scale it, and let the larger one through
    return torch.maximum(torch.tanh(r_ifm) * eps_fm, torch.tanh(r_imc) * eps_mc)


# %% [markdown]
# Fixed inputs: every pair from a list of errors and estimates that includes the awkward cases, $e = 0$,
# $\tilde e = 0$ and a negative estimate (the meta-critic's output is linear, so it can go below zero).
# We check the hand-built gate against `minimm.paper.formulas.gated_reward` (the gate alone, fed the two
# signals) and against `minimm.core.motivations.intrinsic_reward`, which the agents call on every minibatch: there
# the gate is selected by the agent's kind code.

# %%
values = torch.tensor([0.0, 1e-5, 1e-4, 1e-3, 5e-3, 0.01, 0.02, 0.05, 0.2, 1.0, 3.0], dtype=torch.float64)
e_fixed, e_hat_fixed = torch.meshgrid(values, torch.cat([values, torch.tensor([-0.02, -1e-3], dtype=torch.float64)]),
                                      indexing="ij")
e_fixed, e_hat_fixed = e_fixed.reshape(1, -1), e_hat_fixed.reshape(1, -1)  # [P=1, B]: one agent, a "minibatch"

ours = gate_by_hand(e_fixed, e_hat_fixed)
library_gate = gated_reward(e_fixed, surprise_reward(e_fixed, e_hat_fixed, SIGMA))
settings = motivation_settings([preset("mountaincar", "gated")])
gated_code = torch.tensor([KIND_CODES["gated"]])
library_agent = intrinsic_reward(gated_code, e_fixed, e_hat_fixed, settings)

assert torch.isfinite(ours).all()
assert torch.equal(ours, library_gate), "the hand-built gate differs from minimm.paper.formulas.gated_reward"
assert torch.equal(ours, library_agent), "the hand-built gate differs from minimm.core.motivations.intrinsic_reward"
# The factors ε_fm, ε_mc: scale each branch before the max (here ε_fm = 2, ε_mc = 0.5).
assert torch.equal(gate_by_hand(e_fixed, e_hat_fixed, eps_fm=2.0, eps_mc=0.5),
                   gated_reward(e_fixed, surprise_reward(e_fixed, e_hat_fixed, SIGMA), 2.0, 0.5))
print(f"{e_fixed.numel()} pairs (e, ẽ): hand-built gate == gated_reward == intrinsic_reward(gated)")

# %% [markdown]
# One more identity is worth seeing. The library follows the authors' 2020 code and squashes the single
# signals of the *forward model* and *meta-critic* agents with $\tanh$ too (`squash_single=True`; the
# paper's text leaves them raw). With $\epsilon_{\rm fm} = \epsilon_{\rm mc} = 1$ the gated agent's reward is then
# literally the larger of the other two agents' rewards on the same transition:

# %%
reward_of = {kind: intrinsic_reward(torch.tensor([KIND_CODES[kind]]), e_fixed, e_hat_fixed, settings)
             for kind in AGENT_KINDS}
assert torch.equal(reward_of["gated"], torch.maximum(reward_of["forward_model"], reward_of["meta_critic"]))
assert torch.equal(reward_of["baseline"], torch.zeros_like(e_fixed))
print("r_i(gated) == max(r_i(forward_model), r_i(meta_critic)) on every fixed pair")

# %% [markdown]
# ## 8.3 Where each signal wins
#
# The left panel below is the gate over the plane of its two inputs, $e$ and $r^{\rm imc}$: the colour is
# $r^{\rm i}$, and the dashed diagonal $r^{\rm imc} = e$ is the border between the two signals. The right
# panel maps the same decision back onto what the agent's modules say, the error $e$ and the
# meta-critic's estimate $\tilde e$ (both on log axes). Look for three regions there:
#
# - the **band around the diagonal** $|e - \tilde e| \le \sigma$ (grey): the meta-critic is close enough,
#   eq. 5 gives 0 and the forward model's $\tanh(e)$ passes;
# - **surprise wins** (orange): the estimate misses by more than $\sigma$ and $r^{\rm imc} > e$. For
#   Mountain Car's errors ($e \ll 1$) this is almost the whole region outside the band;
# - **the error wins although surprise passes** (blue): only where $e$ itself is large (of order 0.1 and
#   more) and the miss is barely above $\sigma$.
#
# A negative estimate cannot be drawn on log axes; the next subsection maps it on linear ones.

# %% tags=["hide-input"] mystnb={"image": {"alt": "Left: the gated reward over the plane of prediction error and surprise, the diagonal border where surprise equals the error. Right: where surprise wins, over the plane of error and estimate."}}
grid = np.logspace(-5, 0, 300)
E, H = np.meshgrid(grid, grid, indexing="xy")  # E along x (error), H along y (estimate)
e_t, h_t = torch.tensor(E), torch.tensor(H)
r_imc = surprise_reward(e_t, h_t, SIGMA).numpy()
passes = np.abs(E - H) > SIGMA
surprise_wins = passes & (np.tanh(r_imc) > np.tanh(E))
region = np.where(~passes, 0, np.where(surprise_wins, 2, 1))  # 0 band, 1 error wins, 2 surprise wins

fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 4.4))
r_axis = np.logspace(-5, 1, 300)
EE, RR = np.meshgrid(grid, r_axis, indexing="xy")
gate_value = gated_reward(torch.tensor(EE), torch.tensor(RR)).numpy()
mesh = ax0.pcolormesh(EE, RR, gate_value, shading="auto", cmap="viridis", norm=LogNorm(1e-5, 1))
ax0.plot(grid, grid, "w--", lw=1.5, label=r"border $r^{\rm imc} = e$")
ax0.text(2e-5, 2.0, "surprise passes", color="w")
ax0.text(1.5e-2, 4e-4, "error passes", color="w")
ax0.set(xscale="log", yscale="log", xlabel=r"prediction error $e = r^{\rm ifm}$",
        ylabel=r"surprise $r^{\rm imc}$ (eq. 5)", title=r"gated reward $r^{\rm i}$ (eq. 7)")
ax0.legend(loc="lower right", fontsize=8)
fig.colorbar(mesh, ax=ax0, label=r"$r^{\rm i}$")
cmap = ListedColormap(["0.8", "tab:blue", "tab:orange"])
ax1.pcolormesh(E, H, region, shading="auto", cmap=cmap, vmin=-0.5, vmax=2.5)
ax1.plot(grid, grid, "k:", lw=1)
ax1.text(1.5e-5, 5e-2, "surprise wins", color="k")
ax1.text(1.2e-2, 2e-5, "surprise wins", color="k")
ax1.text(1.5e-5, 1.5e-4, r"band $|e-\tilde e| \leq \sigma$:" "\nerror wins", color="k", fontsize=8)
ax1.text(0.08, 0.2, "error\nwins", color="w", fontsize=8)
ax1.set(xscale="log", yscale="log", xlabel=r"prediction error $e$", ylabel=r"meta-critic estimate $\tilde e$",
        title=rf"which signal passes the gate ($\sigma$ = {SIGMA})")
plt.tight_layout()
plt.show()

# %% [markdown]
# The right panel is the gate as the agent meets it. Below $e \approx \sigma$ the band around the diagonal
# is wide on log axes: an estimate can be off by a factor of 50 (say $e = 10^{-4}$, $\tilde e = 5 \cdot
# 10^{-3}$) and still pay nothing, because the gap is under $\sigma$. So on Mountain Car, where errors are
# small, surprise needs an estimate or an error above about 0.01. Where surprise does pass, it nearly
# always wins, and its reward $\tanh(r^{\rm imc})$ is then usually close to 1, four orders of magnitude more
# than $\tanh(e)$. A few spot checks of that reading:

# %%
def winner(e: float, e_hat: float, negative_estimate: str = "signed") -> str:
    r_fm = np.tanh(e)
    r_mc = np.tanh(surprise_reward(torch.tensor(e, dtype=torch.float64), torch.tensor(e_hat, dtype=torch.float64), SIGMA,
                                   negative_estimate=negative_estimate).item())
    return "surprise" if r_mc > r_fm else "error"


assert winner(1e-4, 5e-3) == "error"      # off by a factor 50, but |e - ẽ| < σ: the band
assert winner(1e-4, 0.05) == "surprise"   # the meta-critic expects a large error that does not come
assert winner(0.05, 1e-4) == "surprise"   # a large error that was not expected
assert winner(0.5, 0.489) == "error"      # a large error, just missed: eq. 5 is small, e is not
assert winner(1e-3, -0.02) == "error"     # a negative estimate: surprise is a punishment and loses ...
assert winner(1e-3, -0.02, "clamp") == "surprise"  # ... unless the estimate is clamped to 1e-6 (next subsection)
print("spot checks agree with the figure")

# %% [markdown]
# ### Where the estimate is zero or negative
#
# The meta-critic's output layer is linear, and early in training its estimate is often zero or negative
# (chapter 7 counts how often). Eq. 5 was not written for $\tilde e \le 0$: its bracket is then $\le -4$,
# and at $\tilde e = 0$ it divides by zero. What the gate passes there depends on the policy chosen with
# `negative_estimate` (chapter 7 explains the three and where each comes from):
#
# - `"signed"` (the default, the authors' July 2020 code): $r^{\rm imc} \le -4$, so $\tanh(r^{\rm imc})
#   \approx -1$, a punishment, and the gate passes the larger signal, $\tanh(e)$;
# - `"zero"` (the April 2020 code): $r^{\rm imc} = 0$, and the gate passes $\tanh(e)$ again;
# - `"clamp"` (`minimm`'s earlier behaviour, kept for an ablation): $\tilde e$ is raised to $e_{\min} = 10^{-6}$, the
#   surprise is enormous, and the gate passes its maximum, about $+1$.
#
# So for the gated agent `"signed"` and `"zero"` are the same rule: a negative estimate never pays more
# than the error does. The maps below are the gate over $(e, \tilde e)$ on linear axes, with $\tilde e$ from
# $-0.02$ to $0.02$ (the range a Mountain Car meta-critic visits), one panel per policy: the colour is
# which signal passes (as in the right panel above, with a fourth colour where surprise is a punishment
# and loses), and the contours are the gated reward $r^{\rm i}$.

# %% mystnb={"image": {"alt": "Maps over the error-estimate plane of which signal the gate passes, one per negative-estimate policy."}}
from minimm.paper.facts import NEGATIVE_ESTIMATE_POLICIES  # noqa: E402

e_lin, eh_lin = np.meshgrid(np.linspace(0.0, 0.04, 241), np.linspace(-0.02, 0.02, 241), indexing="xy")
e_lin_t, eh_lin_t = torch.tensor(e_lin), torch.tensor(eh_lin)
gate_maps = {}
fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), sharey=True, constrained_layout=True)
cmap4 = ListedColormap(["0.8", "tab:blue", "tab:orange", "tab:purple"])
for ax, policy in zip(axes, NEGATIVE_ESTIMATE_POLICIES):
    r_imc_lin = surprise_reward(e_lin_t, eh_lin_t, SIGMA, negative_estimate=policy)
    gate_maps[policy] = gated_reward(e_lin_t, r_imc_lin).numpy()
    passes_lin = np.abs(e_lin - eh_lin) > SIGMA
    wins_lin = torch.tanh(r_imc_lin).numpy() > np.tanh(e_lin)
    # 0: band, 1: surprise passes σ but the error wins, 2: surprise wins, 3: surprise is a punishment (it loses)
    which = np.where(~passes_lin, 0, np.where(wins_lin, 2, np.where(r_imc_lin.numpy() < 0, 3, 1)))
    ax.pcolormesh(e_lin, eh_lin, which, shading="auto", cmap=cmap4, vmin=-0.5, vmax=3.5)
    contours = ax.contour(e_lin, eh_lin, gate_maps[policy], levels=[0.01, 0.02, 0.03, 0.5, 0.99], colors="k",
                          linewidths=0.6)
    ax.clabel(contours, fontsize=7)
    ax.axhline(0, color="k", lw=1)
    ax.set(xlabel=r"prediction error $e$", title=f'negative_estimate="{policy}"')
axes[0].set_ylabel(r"meta-critic's estimate $\tilde e$")
axes[0].text(0.001, -0.017, "surprise is a punishment:\nthe error passes", fontsize=8, color="w")
axes[2].text(0.001, -0.017, "surprise wins", fontsize=8)
axes[0].text(0.009, 0.0135, r"band: $|e - \tilde e| \leq \sigma$", fontsize=8)
plt.show()

negative_lin = np.signbit(eh_lin)  # ẽ < 0 (+0.0 counts as positive, as the code's +inf)
assert np.array_equal(gate_maps["signed"], gate_maps["zero"])  # the same rule for the gated agent
assert np.array_equal(gate_maps["signed"][negative_lin], torch.tanh(e_lin_t).numpy()[negative_lin])
assert np.array_equal(gate_maps["signed"][~negative_lin], gate_maps["clamp"][~negative_lin])  # ẽ > 0: all agree
clamped_wins = negative_lin & (np.abs(e_lin - eh_lin) > SIGMA) & (e_lin > 1e-4)
assert (gate_maps["clamp"][clamped_wins] > 0.99).all()  # clamp: a maximal surprise for a negative estimate
print("gated agent: 'signed' == 'zero' everywhere; tanh(e) wherever ẽ ≤ 0; 'clamp' pays ≈ 1 there instead")

# %% [markdown]
# Under `"signed"` the lower half of the plane is purple outside the band (surprise punishes, the error
# passes), under `"zero"` blue (surprise pays nothing, the error passes): either way, where the estimate is
# negative the agent is paid $\tanh(e)$, whatever the estimate says. Under `"clamp"` most of it is orange:
# every negative estimate that misses by more than σ pays the maximal surprise. The replication uses
# `"signed"`, the authors' code; for the gated agent it is also the April code's `"zero"`. Under `"clamp"`,
# on the minibatches of a Mountain Car gated run, up to two thirds of the transitions of episodes 1 to 100
# were paid about 1 only because $\tilde e \le 0$; the runs trained that way are kept as an ablation
# (`book/results/ablations/negative-estimate-clamp/`), and chapters 14 and 16 compare them with the
# replication.

# %% [markdown]
# ## 8.4 When each signal wins during training
#
# The figure says where surprise *can* win; training decides where the agent *is*. Early on the forward
# model and the meta-critic are both new and disagree; as they learn, the gap $|e - \tilde e|$ shrinks below
# $\sigma$ on familiar states and surprise should fall silent, except when the agent reaches somewhere new.
#
# To watch that we need the error and the estimate of every transition an agent learns from. The
# `Trainer` hides its loop, so we write the loop ourselves around the step chapter 7 wrote by hand, which
# the library has as `minimm.run.trainer.training_step` (the trainer steps with it too): act with exploration
# noise, step the environments, and hand the transitions to `PopulationAgent.observe`, which stores them
# and makes one update. For a population with motivation modules, `observe` returns (in the step's `info`)
# for each agent its current transition's error `error`, the estimate `estimate` and the intrinsic reward
# `intrinsic`, computed with the modules *before* this step's update.
# We train a small population of gated agents (one row per seed) and keep those numbers.

# %%
GATE_SEEDS = [0, 1]
GATE_STEPS = budget(full=15_000, fast=1_000)   # environment steps per agent (episodes are 999 steps)
BLOCK = budget(full=500, fast=100)             # steps per point of the figure below
COMPILE = budget(full=True, fast=False)        # a cold torch.compile costs tens of seconds: worth it only in full mode
print(f"{len(GATE_SEEDS)} gated agents, {GATE_STEPS} steps each, compile={COMPILE}")

# %%
configs = [preset("mountaincar", "gated", seed=s, compile=COMPILE) for s in GATE_SEEDS]
seeds_env = [1000 + s for s in GATE_SEEDS]  # any seeds will do for the training environments
env = make_population_env("mountaincar", seeds_env)
agent = PopulationAgent(configs, env.observation_dim, env.action_dim)
P = agent.population
everyone = np.arange(P)  # every agent steps at every step: one whose episode ends is reset at once

obs = np.stack([env.reset(i) for i in range(P)])
for i in range(P):
    agent.reset_noise(i)
record = {"error": np.zeros((GATE_STEPS, P)), "estimate": np.zeros((GATE_STEPS, P)),
          "intrinsic": np.zeros((GATE_STEPS, P)), "position": np.zeros((GATE_STEPS, P))}
start = time.perf_counter()
for t in range(GATE_STEPS):
    # Chapter 7's step (act with noise, step, observe; a time limit is terminal), as the library has it.
    step = training_step(agent, env, obs, everyone)
    for key in ("error", "estimate", "intrinsic"):
        record[key][t] = step.info[key]
    record["position"][t] = step.next_obs[:, 0]
    obs = step.next_obs
    for i in np.flatnonzero(step.terminated | step.truncated):  # a new episode: reset env and noise
        obs[i] = env.reset(int(i))
        agent.reset_noise(int(i))
print(f"{GATE_STEPS * P} agent-steps in {time.perf_counter() - start:.1f} s")

# %% [markdown]
# Now recompute the two signals from $e$ and $\tilde e$ alone. The agents compute in float32, so we redo it
# in float32 and must land on the `intrinsic` reward the agents reported: exactly without `torch.compile`
# (fast mode), up to float32's last bit with it (a compiled graph fuses operations and rounds a little
# differently). Then, for each step,
# surprise **passes** where $|e - \tilde e| > \sigma$, and **wins** where in addition
# $\tanh(r^{\rm imc}) \epsilon_{\rm mc} > \tanh(e)\epsilon_{\rm fm}$.

# %%
e_run = torch.tensor(record["error"], dtype=torch.float32)      # exact: the values came from float32
e_hat_run = torch.tensor(record["estimate"], dtype=torch.float32)
r_imc_run = surprise_reward(e_run, e_hat_run, SIGMA)
r_i_run = gated_reward(e_run, r_imc_run)
reported = torch.tensor(record["intrinsic"])
print(f"recomputed r^i vs observe()'s: max |difference| = {(r_i_run.double() - reported).abs().max():.1e}")
assert torch.allclose(r_i_run.double(), reported, rtol=1e-5, atol=1e-7), "recomputed r^i differs from observe()'s"

surprise_passes = (e_run - e_hat_run).abs() > SIGMA
surprise_won = surprise_passes & (torch.tanh(r_imc_run) > torch.tanh(e_run))
n_blocks = GATE_STEPS // BLOCK
share_pass = surprise_passes[: n_blocks * BLOCK].reshape(n_blocks, BLOCK, P).double().mean(1).numpy()
share_win = surprise_won[: n_blocks * BLOCK].reshape(n_blocks, BLOCK, P).double().mean(1).numpy()
print(f"surprise passed the gate on {surprise_passes.double().mean():.1%} of all steps and won on {surprise_won.double().mean():.1%}")
print(f"(the meta-critic's estimate was negative on {(e_hat_run < 0).double().mean():.1%} of the steps)")

# %% tags=["hide-input"] mystnb={"image": {"alt": "A gated agent in training: the share of steps on which surprise passes and wins the gate, the modules' per-step values, and the part of the valley explored, against the training step."}}
block_steps = (np.arange(n_blocks) + 1) * BLOCK
per_block = lambda x: x[: n_blocks * BLOCK].reshape(n_blocks, BLOCK, P)  # noqa: E731
fig, (ax0, ax1, ax2) = plt.subplots(1, 3, figsize=(15, 4))
for k, s in enumerate(GATE_SEEDS):
    line, = ax0.plot(block_steps, share_win[:, k], marker=".", label=f"seed {s}: surprise wins")
    ax0.plot(block_steps, share_pass[:, k], ls=":", color=line.get_color(), label=f"seed {s}: surprise passes σ")
ax0.set(xlabel="training step", ylabel=f"share of steps (blocks of {BLOCK})", ylim=(-0.03, 1.03),
        title="how often surprise drives the gated agent")
ax0.legend(fontsize=8)
gap = (e_run - e_hat_run).abs().numpy()
for k, s in enumerate(GATE_SEEDS):
    line, = ax1.plot(block_steps, np.median(per_block(record["error"])[:, :, k], axis=1), label=rf"seed {s}: median $e$")
    ax1.plot(block_steps, np.median(per_block(gap)[:, :, k], axis=1), ls="--", color=line.get_color(),
             label=rf"seed {s}: median $|e-\tilde e|$")
ax1.axhline(SIGMA, color="k", lw=1, ls=":", label=r"$\sigma$")
ax1.set(yscale="log", xlabel="training step", ylabel="per-step value (median of each block)",
        title="the two modules' numbers")
ax1.legend(fontsize=8)
# Where the car has been: the leftmost and rightmost positions reached so far.
for k, s in enumerate(GATE_SEEDS):
    position = record["position"][:, k]
    steps_axis = np.arange(1, GATE_STEPS + 1)
    line, = ax2.plot(steps_axis, np.maximum.accumulate(position), label=f"seed {s}: rightmost so far")
    ax2.plot(steps_axis, np.minimum.accumulate(position), ls="--", color=line.get_color(), label=f"seed {s}: leftmost so far")
ax2.set(xlabel="training step", ylabel="car position", title="the part of the valley explored so far")
ax2.legend(fontsize=8)
plt.tight_layout()
plt.show()

# %% [markdown]
# What to look at. The figure comes from the full budget (two gated agents, 15,000 steps each, 15
# episodes) or from fast mode's first 1,000 steps, one episode, which shows only the start.
#
# - **Left.** The dotted line (surprise passes the threshold) lies above the solid one (surprise wins the
#   gate), by about a factor of two in the full run. On Mountain Car's small errors a *positive* surprise
#   that passes σ nearly always wins; the difference is the steps where the estimate was negative and
#   missed by more than σ, which the default policy `"signed"` makes a punishment that loses the gate to
#   $\tanh(e)$. While the forward model and the meta-critic are new, surprise passes on a fair share of
#   the steps. Then it is silent for long stretches, and comes back in **bursts** in which it passes on most
#   steps of a block.
# - **Middle.** The forward model's typical error falls from about $10^{-3}$ in the first blocks to
#   between $10^{-5}$ and $10^{-3}$, and the typical gap $|e - \tilde e|$ stays under $\sigma$: in between
#   bursts the agent is driven by the small error signal. A burst is a stretch where the gap climbs to
#   $\sigma$ and above.
# - **Right.** Compare the bursts with the jumps of these curves. Some bursts come with a new extreme, the
#   car reaching further left or right than ever before: new states, where the forward model is wrong in a
#   way the meta-critic did not expect. That is the mechanism the paper describes in its visual analysis
#   (Fig. 4): very large intrinsic rewards early on, and later "when the agent visits an unusual state which
#   differs from the previous ones for the first time". In the full run many bursts have no new extreme
#   position behind them: a new speed, or the two modules drifting apart, also open the gap.
# - **The printout.** Steps won by surprise are a minority, about one in eight in the full run. What share
#   of the intrinsic reward they carry, and why, is Exercise 3's question.
#
# These shares are from two seeds and a short run: a different seed gives different bursts. Exercise 2 asks
# what happens with eq. 5's threshold read as printed.

# %% [markdown]
# ## 8.5 The four agents of Table I side by side
#
# Table I of the paper lists four agents that differ only in their intrinsic reward: `baseline` (none),
# `forward_model` (eq. 3), `meta_critic` (eq. 5) and `gated` (eq. 7). Appendix E shows that any mix of
# kinds and seeds can share one population without changing what any of them computes, so we train all
# of them at once with one `Trainer`. After every training episode the trainer runs one noise-free test
# episode with the current actor; its return is what the paper's curves (Fig. 3) and Table II report.
#
# The budget is small. In full mode: three seeds per agent, 20 episodes of Mountain Car's full 999 steps.
# In fast mode: two seeds, three episodes, and `max_episode_steps=200` passed to `preset` so that an
# episode is five times shorter than the environment's own. The paper ran 10 seeds for 1,000 episodes.

# %%
SEEDS = budget(full=[0, 1, 2], fast=[0, 1])
EPISODES = budget(full=20, fast=3)
MAX_EPISODE_STEPS = budget(full=None, fast=200)   # None: the environment's own limit (999 steps)
table_configs = [preset("mountaincar", kind, seed=s, episodes=EPISODES, compile=COMPILE,
                        max_episode_steps=MAX_EPISODE_STEPS)
                 for kind in AGENT_KINDS for s in SEEDS]
start = time.perf_counter()
with Trainer(table_configs) as trainer:
    runs = trainer.run()
print(f"{len(runs)} runs × {EPISODES} episodes in {time.perf_counter() - start:.0f} s")

# %% [markdown]
# The paper smooths its curves with $\tilde r_t = 0.99\,\tilde r_{t-1} + 0.01\,r_t$ from $\tilde r_0 = 0$
# (`minimm.analysis.scores.smooth`). Over a few dozen episodes that filter is still climbing out of its zero
# start and would show nothing but the start, so below 200 episodes we draw the raw test returns: the
# mean over seeds as a thick line, each seed as a thin one.

# %% mystnb={"image": {"alt": "The four agents of Table I: raw learning curves and the summed intrinsic reward per training episode (symlog), mean over seeds."}}
def curve(values: np.ndarray) -> np.ndarray:
    return smooth(values) if len(values) >= 200 else np.asarray(values)


colors = dict(zip(AGENT_KINDS, ["tab:gray", "tab:blue", "tab:green", "tab:red"]))
episodes_axis = np.arange(1, EPISODES + 1)
fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 4))
for kind in AGENT_KINDS:
    mine = [r for r in runs if r.config.agent == kind]
    test = np.array([curve(r.records["test_return"]) for r in mine])
    intrinsic = np.array([r.records["intrinsic_return"] for r in mine])
    for row in test:
        ax0.plot(episodes_axis, row, color=colors[kind], lw=0.6, alpha=0.4)
    ax0.plot(episodes_axis, test.mean(0), color=colors[kind], lw=2, marker=".", label=kind)
    if kind != "baseline":  # the baseline's intrinsic reward is 0 by definition
        ax1.plot(episodes_axis, intrinsic.mean(0), color=colors[kind], lw=2, marker=".", label=kind)
ax0.set(xlabel="episode", ylabel="test return (noise-free episode)", title="learning curves (raw)")
ax0.xaxis.set_major_locator(MaxNLocator(integer=True))
ax1.xaxis.set_major_locator(MaxNLocator(integer=True))
ax0.legend(fontsize=8)
ax1.set_yscale("symlog", linthresh=0.1)  # the meta-critic agent's sum can be negative: "signed" punishes ẽ ≤ 0
ax1.axhline(0, color="k", lw=0.5)
ax1.set(xlabel="episode", ylabel="summed intrinsic reward per training episode",
        title="intrinsic reward (mean over seeds, symlog)")
ax1.legend(fontsize=8)
plt.tight_layout()
plt.show()

# %% [markdown]
# How to read a Mountain Car return: each step costs $0.1\,a^2$, so pushing at full force for a whole episode
# of $T$ steps costs $0.1\,T$ (about $-100$ for $T = 999$, $-20$ for fast mode's $T = 200$), and reaching the
# goal pays $+100$. A test return just below 0 means the actor barely pushes; a strongly negative one means it
# pushes a lot without reaching the goal; a positive one means it reached the goal.
#
# **Left** (full budget). The baseline and the forward-model agent settle within a few episodes just below 0:
# they have learned that pushing costs and that nothing pays for it, the "do nothing" trap of chapter 1. The
# forward model's error bonus is far too small to pull the agent out of it. The two agents driven by surprise
# keep pushing: their test returns swing between a few units and $-100$, most of the time near $-100$, the
# cost of pushing at full force for a whole episode. That is exploration, and its price. In the book's full
# run no test episode of any agent reached the goal yet (the count under the table); whether the explorers
# find it, and when, is what the long runs decide. In fast mode the three short episodes show only the
# first steps of this.
#
# **Right** (symlog scale, so that negative sums show; the baseline's intrinsic reward is 0 by definition
# and is left out). The forward-model agent's intrinsic reward, the sum of $\tanh(e)$ over an episode,
# starts at a few units and falls by more than an order of magnitude as its model learns. The gated agent
# collects far more, tens to hundreds per episode, from the few steps where surprise passes (section 8.4),
# and its sums jump from episode to episode with the bursts. The meta-critic agent's sums take both signs:
# under the default policy `"signed"` a surprise pays about $+1$, but a negative estimate that misses by
# more than σ costs about $-1$ (chapter 7), and the two nearly cancel, leaving sums that swing between
# about $-80$ and $+90$ in the full run. Its critic learns from a large reward of either sign, the gated
# agent's from a large positive one.
#
# And the table, each run's score (its mean test return over all its episodes, the quantity of Table II)
# and the mean ± std over seeds beside the paper's values:

# %%
print(format_table(runs))
print()
for kind in AGENT_KINDS:
    reached = sum(int(np.sum(np.array(r.records["test_return"]) > 0)) for r in runs if r.config.agent == kind)
    print(f"{kind:14s} test episodes that reached the goal: {reached} of {len(SEEDS) * EPISODES}")
print("paper, Table II (Mountain car):",
      ", ".join(f"{kind} {m:.1f} ± {s:.1f}" for kind, (m, s) in PAPER_TABLE_II["mountaincar"].items()))

# %% [markdown]
# **This budget cannot reproduce Table II, and it does not try.** The paper's numbers are means over
# 1,000 episodes and 10 runs; the gated agent's "steep ascent of an external reward between episodes 200
# and 400" happens long after our last episode. With 20 (or, in fast mode, 3) episodes every agent is still
# deciding whether pushing is worth it, the spread between seeds is as large as any difference between
# kinds, and no ordering of the four agents can be read from this table. The replication chapters train at
# the paper's scale from the command line (`minimm replicate mountaincar`) and load the stored results;
# this chapter only shows the machinery working and what the intrinsic rewards look like early on.

# %% [markdown]
# ## 8.6 The whole agent in plain PyTorch
#
# Everything above runs through the population machinery: P agents in one tensor, one compiled update.
# `minimm.agent.reference` is the same agent written for one agent at a time, with `nn.Module` networks,
# `torch.optim.Adam` and a list for its replay buffer, and its `train(config)` is the paper's protocol in
# a plain loop: a training episode with exploration noise, learning at every step, then a noise-free test
# episode of the actor as it is then. It imports only the paper's formulas, the settings, the environments and
# the library's core, so it can be read in one sitting. It draws its random numbers as the library does, so in float64 it records
# what the trainer records (`tests/test_reference.py` checks every parameter to $10^{-10}$).

# %%
from minimm.agent.reference import train as train_one  # noqa: E402

plain_config = preset("mountaincar", "gated", seed=0, episodes=2, dtype="float64", compile=False,
                      max_episode_steps=budget(full=300, fast=100))
plain = train_one(plain_config)
with Trainer([plain_config]) as trainer:
    (population_run,) = trainer.run()
for key in ("train_return", "test_return"):
    assert np.allclose(plain[key], population_run.records[key], rtol=0, atol=1e-8), key
print("plain loop test returns:", np.round(plain["test_return"], 3).tolist(), "(the trainer's: the same)")

# %% [markdown]
# ## 8.7 Variant B beside eq. 7: what the largest lift of chapter 15 pays
#
# Chapter {doc}`15 <15_mountaincar_gap>` finds that the largest single lift of the gated agent on
# Mountain Car comes from an earlier form of its reward, the one the authors' Mountain Car script of
# 10 April 2020 paid ("variant B", `surprise="exp"` in `minimm`):
#
# $$r^{\rm i}_B = \max\big(\tanh(e),\ \exp(|e - \tilde e|) - 1\big).$$
#
# Against eq. 7 with eq. 5 it drops three things: the threshold σ, the ratio $e/\tilde e + \tilde e/e - 2$
# (and with it the sign of $\tilde e$), and the $\tanh$ of the surprise. Since $\exp(x) - 1 \approx x$ for
# small $x$, its surprise is about the meta-critic's miss $|e - \tilde e|$ itself. The two maps below put
# both rewards on the plane of the error and the estimate, on one colour scale; the printout reads them at
# Mountain Car's scales, where chapter 7 finds errors of about $10^{-4}$ and estimates swinging by about
# $\pm 10^{-2}$.

# %% tags=["hide-input"] mystnb={"image": {"alt": "Two maps over the plane of prediction error and meta-critic estimate, on log axes and one colour scale: the gated reward of eq. 7 with eq. 5, and variant B's reward, which grows smoothly with the gap between error and estimate."}}
def variant_b(e: np.ndarray, e_hat: np.ndarray) -> np.ndarray:
    """Variant B's gated reward, max(tanh(e), exp(|e - ẽ|) - 1), with the library's exp_surprise_reward."""
    return np.maximum(np.tanh(e), exp_surprise_reward(torch.tensor(e), torch.tensor(e_hat)).numpy())


def eq7(e: np.ndarray, e_hat: np.ndarray) -> np.ndarray:
    """The gated reward of eq. 7 with eq. 5 as the replication runs it (negative_estimate="signed")."""
    return gated_reward(torch.tensor(e), surprise_reward(torch.tensor(e), torch.tensor(e_hat), SIGMA)).numpy()


plane = np.logspace(-6, 0, 240)
PE, PH = np.meshgrid(plane, plane, indexing="xy")  # error along x, estimate along y
maps = {"eq. 7 with eq. 5": eq7(PE, PH), "variant B": variant_b(PE, PH)}
fig, axes = plt.subplots(1, 2, figsize=(7, 3.4), layout="constrained")
for ax, (title, values) in zip(axes, maps.items()):
    mesh = ax.pcolormesh(PE, PH, np.maximum(values, 1e-6), shading="auto", cmap="viridis", norm=LogNorm(1e-6, 1.7))
    ax.plot(plane, plane, "w:", lw=1)
    ax.set(xscale="log", yscale="log", xlabel=r"error $e$", title=title)
    ax.tick_params(labelsize=9)
axes[0].set_ylabel(r"estimate $\tilde e$")
fig.colorbar(mesh, ax=axes, label=r"$r^{\rm i}$")
plt.show()

spots = [(1e-4, h) for h in (2e-4, 5e-3, 2e-2, -5e-3, -2e-2)]
rows = ["| e | ẽ | eq. 7 with eq. 5 | variant B |", "| ---: | ---: | ---: | ---: |"]
for e, h in spots:
    rows.append(f"| {e:.0e} | {h:+.0e} | {eq7(np.array(e), np.array(h)):.2e} | {variant_b(np.array(e), np.array(h)):.2e} |")
display(Markdown("\n".join(rows)))
small = PE <= 1e-3  # Mountain Car's errors
passes = np.abs(PE - PH) > SIGMA
b_wins = (variant_b(PE, PH) > np.tanh(PE))[small].mean()
eq7_wins = (maps["eq. 7 with eq. 5"] > np.tanh(PE))[small].mean()
print(f"where e <= 1e-3: variant B's surprise beats tanh(e) on {b_wins:.0%} of the plane, eq. 5's on {eq7_wins:.0%}; "
      f"where eq. 5 passes σ, eq. 7 pays {np.median(maps['eq. 7 with eq. 5'][small & passes]):.2f} (median) and "
      f"variant B {np.median(maps['variant B'][small & passes]):.3f}")

# %% [markdown]
# **What to look at.** Eq. 7 (left) is a plateau of nearly 1 outside the band $|e - \tilde e| \le \sigma$,
# and $\tanh(e)$, about $e$, inside it: at Mountain Car's scales it pays either about $10^{-4}$ or about
# 1, and which one depends on whether one error misses its estimate by more than σ. Variant B (right) has
# no band and no plateau: it grows smoothly with the miss, so an estimate off by $2 \cdot 10^{-2}$ pays
# about $2 \cdot 10^{-2}$ (the table's third row), two hundred times the error's reward and a fiftieth of
# eq. 5's, and a negative estimate pays its size (the rows with $\tilde e < 0$: eq. 7 passes $\tanh(e)$ there). So variant B is a *dense* reward of
# the meta-critic's miss, paid on almost every step in small amounts, where eq. 5 is a *sparse* one, paid in
# saturated bursts. Chapter 15 measures that the dense one lifts the gated agent on Mountain Car; these maps
# say only how differently the two pay, not why the dense one helps.
#
# The same comparison on chapter 4's toy world, on the transitions of the gated agent of eq. 7 (50 seeds,
# the rooms with a noisy TV): what each reward pays on those transitions. Variant B's column is what it
# *would* pay on the same steps, not a run driven by it, which would visit other cells.

# %%
toy_run = toy.explore("rooms_tv", "gate", 50, toy.ExplorationSettings(steps=budget(full=3000, fast=1500)))
e_toy, h_toy = toy_run.error, toy_run.estimate
paid = {"eq. 7 with eq. 5": toy_run.intrinsic,
        "variant B": np.maximum(np.tanh(e_toy), np.expm1(np.abs(e_toy - h_toy)))}
on_tv = toy_run.cells == toy_run.world.tv
rows = ["| reward | surprise beats tanh(e) | mean paid on the TV | mean paid elsewhere | share of the pay from steps paid > 0.5 |",
        "| --- | ---: | ---: | ---: | ---: |"]
for name, r in paid.items():
    rows.append(f"| {name} | {(r > np.tanh(e_toy)).mean():.1%} | {r[on_tv].mean():.3f} | {r[~on_tv].mean():.4f} | "
                f"{r[r > 0.5].sum() / r.sum():.0%} |")
display(Markdown("\n".join(rows)))
assert np.allclose(paid["eq. 7 with eq. 5"], toy.gated_reward(e_toy, toy.surprise_reward(e_toy, h_toy))), "eq. 7 as recorded"
tv_ratio = {name: r[on_tv].mean() / r[~on_tv].mean() for name, r in paid.items()}
display(Markdown(
    "The toy world's errors are larger than Mountain Car's (a move changes a coordinate by a whole cell), so "
    f"both rewards pay sizeable amounts here. Variant B's surprise beats $\\tanh(e)$ on "
    f"{(paid['variant B'] > np.tanh(e_toy)).mean():.0%} of the steps, eq. 5's on "
    f"{(paid['eq. 7 with eq. 5'] > np.tanh(e_toy)).mean():.0%}; "
    f"{paid['eq. 7 with eq. 5'][paid['eq. 7 with eq. 5'] > 0.5].sum() / paid['eq. 7 with eq. 5'].sum():.0%} of eq. 7's "
    f"pay comes in payments above 0.5, against {paid['variant B'][paid['variant B'] > 0.5].sum() / paid['variant B'].sum():.0%} "
    "of variant B's: the sparse bursts and the dense trickle of the maps above. On the noisy TV each pays "
    f"{tv_ratio['eq. 7 with eq. 5']:.1f} (eq. 7) and {tv_ratio['variant B']:.1f} (variant B) times what it pays "
    "elsewhere: both compare a single error with an expected one, so the scatter of the screen's errors pays "
    "both, but variant B pays about the size of the miss where eq. 5's ratio saturates near 1."))

# %% [markdown]
# ```{admonition} Summary
# :class: tip
# - The gated agent is four networks: actor and critic (DDPG), forward model and meta-critic (the
#   motivation module). The critic learns from the external reward plus one intrinsic signal.
# - The gate (eq. 7) squashes the error reward (eq. 3) and the surprise reward (eq. 5) with $\tanh$, scales
#   each by its factor ($\epsilon_{\rm fm}$, $\epsilon_{\rm mc}$), and passes the larger. With the paper's $\epsilon_{\rm fm} = \epsilon_{\rm mc} = 1$,
#   surprise wins exactly where $r^{\rm imc} > e$.
# - Where the meta-critic's estimate is $\le 0$, the gate passes $\tanh(e)$ under the default policy
#   `"signed"` and under `"zero"` (the authors' two codes agree on this for the gated agent); `"clamp"`,
#   the ablation, pays a maximal surprise there instead.
# - On Mountain Car's small errors, a positive surprise that exceeds $\sigma$ nearly always wins. It passes
#   on many steps while the modules are new, then in bursts (the share of the intrinsic reward those steps
#   carry is Exercise 3's).
# - All four agents of Table I train together in one `Trainer`; a few dozen episodes show the machinery,
#   not the paper's result.
# - `minimm.agent.reference.train` is the same agent and protocol as a plain loop, one agent at a time.
# - Variant B, the reward of chapter 15's largest lift, pays about the meta-critic's miss $|e - \tilde e|$
#   on nearly every step, with no threshold: a dense signal, where eq. 7 pays $\tanh(e)$ or a burst near 1.
# ```

# %% [markdown]
# ## Exercises
#
# Each exercise gives you a function to complete: its body raises `NotImplementedError` until you write
# it. The solution cell after it is hidden in the book and removed from the student notebooks; the check
# cell below it calls your function by name and tests it against `minimm` or a known answer. Exercises 4
# and 5 are projects: a small checked part, and an open part to train and report on.
#
# ### Exercise 1: a smaller $\epsilon_{\rm mc}$ [2 points]
#
# With $\epsilon_{\rm mc} = 0.5$ surprise can never pass more than 0.5. (a) Complete `error_always_wins(eps_mc)`:
# the error $e^*$ above which the forward model wins the gate whatever the meta-critic says. (b) Complete
# `surprise_win_share(e, e_hat, eps_mc)`: on steps with errors `e` and estimates `e_hat`, the share on which
# surprise wins the gate (its branch is strictly larger than $\tanh(e)\,\epsilon_{\rm fm}$, with
# $\epsilon_{\rm fm} = 1$). The check tests (a) with `gated_reward` and (b) on the steps recorded in
# section 8.4 against what the library's gate pays.

# %%
def error_always_wins(eps_mc: float) -> float:
    """The e* above which tanh(e) beats eps_mc·tanh(r_imc) for every surprise r_imc (0 < eps_mc < 1)."""
    raise NotImplementedError("Exercise 1a: the error above which surprise cannot win")


def surprise_win_share(e: torch.Tensor, e_hat: torch.Tensor, eps_mc: float) -> float:
    """Share of the steps on which eps_mc·tanh(eq. 5) > tanh(e), with the default eq. 5."""
    raise NotImplementedError("Exercise 1b: how often surprise wins with this ε_mc")


# %% tags=["solution", "hide-cell"]
def error_always_wins(eps_mc: float) -> float:
    """The e* above which tanh(e) beats eps_mc·tanh(r_imc) for every surprise r_imc (0 < eps_mc < 1)."""
    return float(np.arctanh(eps_mc))  # tanh(r_imc) < 1, so eps_mc·tanh(r_imc) < eps_mc <= tanh(e)


def surprise_win_share(e: torch.Tensor, e_hat: torch.Tensor, eps_mc: float) -> float:
    """Share of the steps on which eps_mc·tanh(eq. 5) > tanh(e), with the default eq. 5."""
    return (eps_mc * torch.tanh(surprise_reward(e, e_hat, SIGMA)) > torch.tanh(e)).double().mean().item()


# %% tags=["check"]
huge_surprise = torch.tensor([1e6], dtype=torch.float64)
for eps in (0.5, 0.2, 0.9):
    e_star = error_always_wins(eps)
    above, below = torch.tensor([e_star + 1e-3], dtype=torch.float64), torch.tensor([e_star - 1e-2], dtype=torch.float64)
    assert torch.equal(gated_reward(above, huge_surprise, 1.0, eps), torch.tanh(above)), \
        f"ε_mc = {eps}: above e* = {e_star:.3f} the error must win even against a huge surprise"
    assert gated_reward(below, huge_surprise, 1.0, eps).item() == eps, \
        f"ε_mc = {eps}: just below e* = {e_star:.3f} a huge surprise must still win"
for eps in (1.0, 0.5):
    assert 0.0 <= surprise_win_share(e_run, e_hat_run, eps) <= 1.0, "a share lies in [0, 1]"
    # the reference is the gate's own comparison, the answer to (b): hidden from the student's copy
    ### BEGIN HIDDEN TESTS
    library_wins = (gated_reward(e_run, r_imc_run, 1.0, eps) > torch.tanh(e_run)).double().mean().item()
    assert abs(surprise_win_share(e_run, e_hat_run, eps) - library_wins) < 1e-12, \
        f"ε_mc = {eps}: surprise_win_share differs from the steps on which the library's gate pays more than tanh(e)"
    ### END HIDDEN TESTS
print(f"e* = {error_always_wins(0.5):.3f}; surprise wins on {surprise_win_share(e_run, e_hat_run, 0.5):.1%} of the "
      f"steps with ε_mc = 0.5 (with ε_mc = 1: {surprise_win_share(e_run, e_hat_run, 1.0):.1%})")

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# (a) The forward model wins for every surprise once $\tanh(e) \ge 0.5$, that is $e \ge \operatorname{atanh}(0.5)
# \approx 0.549$; below that a large enough surprise still passes, capped at 0.5. (b) Almost nothing changes
# on Mountain Car: surprise that passes is typically $\gg 1$, so $0.5\tanh(r^{\rm imc}) \approx 0.5$ still
# beats $\tanh(e) \approx 10^{-4}$. What $\epsilon_{\rm mc}$ changes is *how much* surprise pays, not how often
# it wins: it halves the surprise agent's bonus relative to the external reward.
# :::

# %% [markdown]
# ### Exercise 2: eq. 5 as printed [3 points]
#
# Eq. 5 as printed rewards surprise where $|e - \tilde e| < \sigma$, the opposite of the text and the
# code (`threshold="within"` in the library). Complete `wins_within(e, e_hat)`: a boolean tensor, true on
# the steps where surprise would win the gate ($\tanh$ of eq. 5 larger than $\tanh(e)$) with that reading.
# The check compares it with the library's gate on the recorded steps. How often would surprise win, and
# which steps can win under both readings?

# %%
def wins_within(e: torch.Tensor, e_hat: torch.Tensor) -> torch.Tensor:
    """True where tanh(eq. 5 with threshold="within") > tanh(e)."""
    raise NotImplementedError("Exercise 2: where surprise wins with the printed threshold")


# %% tags=["solution", "hide-cell"]
def wins_within(e: torch.Tensor, e_hat: torch.Tensor) -> torch.Tensor:
    """True where tanh(eq. 5 with threshold="within") > tanh(e)."""
    return torch.tanh(surprise_reward(e, e_hat, SIGMA, threshold="within")) > torch.tanh(e)


# %% tags=["check"]
won_within = wins_within(e_run, e_hat_run)
assert won_within.dtype == torch.bool and won_within.shape == e_run.shape, "one boolean per recorded step"
### BEGIN HIDDEN TESTS
r_i_within = gated_reward(e_run, surprise_reward(e_run, e_hat_run, SIGMA, threshold="within"))
assert torch.equal(won_within, r_i_within > torch.tanh(e_run)), "differs from where the library's gate pays more than tanh(e)"
assert not (won_within & surprise_won).any()
### END HIDDEN TESTS
print(f"surprise wins on {won_within.double().mean():.1%} of the steps with 'within', "
      f"{surprise_won.double().mean():.1%} with 'exceeds'")

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# No step can win under both: one reading needs $|e - \tilde e| > \sigma$, the other $< \sigma$. With
# "within", surprise is paid on the many steps where error and estimate are both small and close in
# absolute terms but far apart in ratio ($e/\tilde e + \tilde e/e - 2$ is large when one is ten times the
# other), so it wins on most steps of a trained agent whose estimate is positive and never falls silent.
# The paper's sentence about a threshold "which has to be exceeded" is there to avoid exactly that, which
# is why the library defaults to "exceeds".
# :::

# %% [markdown]
# ### Exercise 3: who pays for the gated agent [3 points]
#
# Complete `reward_split(e, e_hat)`: for recorded steps `[T, P]` of $P$ gated agents, return per agent
# the share of the steps won by surprise and the share of the agent's total intrinsic reward paid on those
# steps. The check compares with the library's gate. Compare the two shares.

# %%
def reward_split(e: torch.Tensor, e_hat: torch.Tensor) -> tuple[np.ndarray, np.ndarray]:
    """(share of steps won by surprise, share of the intrinsic reward paid on them), one value per agent."""
    raise NotImplementedError("Exercise 3: split each agent's intrinsic reward by the signal that paid it")


# %% tags=["solution", "hide-cell"]
def reward_split(e: torch.Tensor, e_hat: torch.Tensor) -> tuple[np.ndarray, np.ndarray]:
    """(share of steps won by surprise, share of the intrinsic reward paid on them), one value per agent."""
    r_imc = surprise_reward(e, e_hat, SIGMA)
    won = torch.tanh(r_imc) > torch.tanh(e)
    r_i = torch.maximum(torch.tanh(e), torch.tanh(r_imc))
    return won.double().mean(0).numpy(), ((r_i * won).sum(0) / r_i.sum(0)).double().numpy()


# %% tags=["check"]
steps_won, paid_share = reward_split(e_run, e_hat_run)
assert np.shape(steps_won) == np.shape(paid_share) == (P,), "one value per agent"
assert ((0.0 <= paid_share) & (paid_share <= 1.0)).all() and ((0.0 <= steps_won) & (steps_won <= 1.0)).all(), \
    "shares lie in [0, 1]"
# the references are the solution's formulas: hidden from the student's copy
### BEGIN HIDDEN TESTS
np.testing.assert_allclose(steps_won, surprise_won.double().mean(0).numpy(), rtol=0, atol=1e-12,
                           err_msg="the share of steps won differs from the library's gate")
np.testing.assert_allclose(paid_share, ((r_i_run * surprise_won).sum(0) / r_i_run.sum(0)).double().numpy(),
                           rtol=1e-5, atol=1e-7, err_msg="the share of the reward differs from the library's gate")
for k in range(P):
    if steps_won[k] > 0:  # a step won by surprise pays more than any step paid by the error here
        assert paid_share[k] >= steps_won[k]
### END HIDDEN TESTS
for k, s in enumerate(GATE_SEEDS):
    print(f"seed {s}: surprise won {steps_won[k]:.1%} of the steps and paid {paid_share[k]:.1%} of the reward")

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# The reward share of surprise is far larger than its share of steps: a step won by surprise pays
# $\tanh(r^{\rm imc})$, usually close to 1, while a step paid by the error pays $\tanh(e) \approx e$, of
# order $10^{-4}$ to $10^{-2}$. So the critic of a gated agent sees, in its target $r + r^{\rm i} + \gamma Q'$,
# a small dense error bonus and rare large surprise spikes; the spikes are what the paper credits with
# pushing the agent "to further explore the revealed subspace of state space".
# :::

# %% [markdown]
# ### Exercise 4 (project): random network distillation against white noise [10 points]
#
# Chapter 6 named two answers to the white-noise problem, ICM and RND. RND (random network distillation)
# pays the error of a *predictor* network trained to match a fixed, randomly initialised *target* network
# on the next state: $r^{\rm rnd}_t = \frac1k \lVert f_{\rm pred}(s_{t+1}) - f_{\rm target}(s_{t+1})\rVert^2$
# with $k$ outputs. The target is a deterministic function of what is observed, so the error falls wherever
# the agent has been, noise or not.
#
# **(a)** Complete `rnd_error(predictor, target, obs)`: the RND error of each state in `obs` `[B, 2]`, after
# scaling Mountain Car's state with `rnd_input` (below) so that both dimensions count. The check tests it on
# identical networks, against a hand computation, and as a novelty signal: after the predictor has trained
# on states a random policy visits, the error there must have fallen, and stay higher on the part of the
# valley the random policy never reaches (positions above 0.1).
#
# **(b)** The open part. RND is also a kind of the library, `rnd` (`minimm.core.rnd`, chapter
# {doc}`10 <10_rnd_icm>`): the same error as yours on the predictor's and target's features (the check
# asserts it), trained on the current transition as the paper's forward model is, its input whitened by
# running statistics and its reward divided by a running scale (chapter 10 gives both).
# Train `minimm train mountaincar --agent rnd,forward_model,gated` for 5 to 10 seeds and
# 100 to 300 episodes and compare them at that budget: the share of seeds that reach the flag, the first
# episode that does, the test returns. Then append a white-noise dimension to the state, as in chapter 6,
# with your own loop built from the library's functional pieces as chapter 5's is (`minimm.core.networks`,
# `minimm.core.replay.ReplayBuffer`, `minimm.core.noise.OrnsteinUhlenbeckNoise`, `minimm.core.optim.adam_init`
# and `minimm.core.ddpg.ddpg_update`, whose argument `intrinsic` takes the intrinsic reward of each minibatch
# transition, `[P, B]`), for both your RND and a forward model:
# which intrinsic reward keeps paying for the noise?

# %%
RND_LOW, RND_HIGH = torch.tensor([-1.2, -0.07], dtype=torch.float64), torch.tensor([0.6, 0.07], dtype=torch.float64)


def rnd_input(obs: torch.Tensor) -> torch.Tensor:
    """Mountain Car's state scaled to [-1, 1] in both dimensions."""
    return 2 * (obs - RND_LOW) / (RND_HIGH - RND_LOW) - 1


def rnd_network(seed: int, outputs: int = 8) -> torch.nn.Sequential:
    """A small random MLP on Mountain Car's scaled state (the same shape serves as target and predictor)."""
    torch.manual_seed(seed)
    return torch.nn.Sequential(torch.nn.Linear(2, 64), torch.nn.ReLU(), torch.nn.Linear(64, 64), torch.nn.ReLU(),
                               torch.nn.Linear(64, outputs)).double()


def rnd_error(predictor: torch.nn.Module, target: torch.nn.Module, obs: torch.Tensor) -> torch.Tensor:
    """(1/k) ||f_pred(x) - f_target(x)||² for each state of obs [B, 2], x = rnd_input(obs); the target is fixed."""
    raise NotImplementedError("Exercise 4a: the RND error of each state")


# %% tags=["solution", "hide-cell"]
def rnd_error(predictor: torch.nn.Module, target: torch.nn.Module, obs: torch.Tensor) -> torch.Tensor:
    """(1/k) ||f_pred(x) - f_target(x)||² for each state of obs [B, 2], x = rnd_input(obs); the target is fixed."""
    x = rnd_input(obs)
    with torch.no_grad():  # the target is never trained
        goal = target(x)
    return ((predictor(x) - goal) ** 2).mean(dim=-1)


# %% tags=["check"]
import copy  # noqa: E402

from minimm.core.rnd import rnd_error as minimm_rnd_error  # noqa: E402

rnd_target, rnd_predictor = rnd_network(seed=1), rnd_network(seed=2)
probe = torch.tensor([[-0.5, 0.0], [0.3, 0.05]], dtype=torch.float64)
assert torch.equal(rnd_error(copy.deepcopy(rnd_target), rnd_target, probe), torch.zeros(2, dtype=torch.float64)), \
    "a predictor equal to the target has no error"
with torch.no_grad():
    by_hand = ((rnd_predictor(rnd_input(probe)) - rnd_target(rnd_input(probe))) ** 2).mean(-1)
torch.testing.assert_close(rnd_error(rnd_predictor, rnd_target, probe).detach(), by_hand,
                           msg="rnd_error differs from (1/k)||f_pred - f_target||² on the scaled state")
with torch.no_grad():  # the library's rnd kind computes the same error from the two networks' features
    library = minimm_rnd_error(rnd_predictor(rnd_input(probe))[None], rnd_target(rnd_input(probe))[None])[0]
torch.testing.assert_close(rnd_error(rnd_predictor, rnd_target, probe).detach(), library,
                           msg="rnd_error differs from minimm.core.rnd.rnd_error on the same features")

# states of a random policy: 50 cars, 100 steps each, from their resets
cars = make_population_env("mountaincar", list(range(50)))
car_obs = np.stack([cars.reset(i) for i in range(50)])
visited = []
for _ in range(100):
    car_obs, _, _, _ = cars.step(np.random.default_rng(len(visited)).uniform(-1, 1, (50, 1)), np.arange(50))
    visited.append(car_obs.copy())
visited = torch.tensor(np.concatenate(visited), dtype=torch.float64)
positions, velocities = np.meshgrid(np.linspace(-1.2, 0.6, 20), np.linspace(-0.07, 0.07, 20))
far = torch.tensor(np.stack([positions.ravel(), velocities.ravel()], 1))[positions.ravel() > 0.1]
assert visited[:, 0].max() < 0.1, "the random cars stay in the valley"

before = rnd_error(rnd_predictor, rnd_target, visited).mean().item()
rnd_opt = torch.optim.Adam(rnd_predictor.parameters(), lr=1e-3)
rows = torch.Generator().manual_seed(0)
for _ in range(budget(full=2_000, fast=800)):
    loss = rnd_error(rnd_predictor, rnd_target, visited[torch.randint(len(visited), (64,), generator=rows)]).mean()
    rnd_opt.zero_grad()
    loss.backward()
    rnd_opt.step()
after = rnd_error(rnd_predictor, rnd_target, visited).mean().item()
unvisited = rnd_error(rnd_predictor, rnd_target, far).mean().item()
print(f"RND error on the visited states: {before:.2e} before training, {after:.2e} after; "
      f"on the unvisited right of the valley: {unvisited:.2e}")
assert after < before / 10, "training the predictor must lower the error where it was trained"
assert unvisited > 2 * after, "the error must stay higher where the agent has not been: a novelty signal"

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# (a) is a line of `torch.no_grad()` around the target and a mean over its outputs; the scaling matters,
# since without it the velocity (about 0.05) would hardly move the networks' outputs and RND, like eq. 2,
# would be a position-novelty bonus. The check shows the two properties an exploration bonus needs: it
# falls where the predictor has trained, and it stays higher elsewhere. For (b), expect RND to behave
# like the forward-model agent on the clean state, a bonus that fades as the valley is explored; on a
# noisy state it keeps fading, because $f_{\rm target}(s_{t+1})$ is a function of the state the predictor
# also sees, while the forward model's error stays at the noise floor $\sigma_\xi^2/n$ and the
# forward-model agent is paid for the noise forever. Whether RND reaches the flag more often than the
# gated agent is an empirical question: report the share of seeds with its confidence interval
# (`minimm.analysis.statistics.bootstrap_ci`), not a single run.
# :::

# %% [markdown]
# ### Exercise 5 (project): design a new gate [10 points]
#
# Eq. 7 passes the larger of two squashed signals, so on Mountain Car the gated agent is, in reward, almost
# a pure surprise agent (exercise 3). Design another way to combine $e$ and $\tilde e$ into one intrinsic
# reward. Ideas: a soft gate that weighs the two signals instead of picking one; surprise paid only where the
# estimate is positive and above some floor; a reward that decays with the number of times a region has
# paid surprise; a weighted sum with weights that sum to 1.
#
# **(a)** Complete `my_gate(e, e_hat)` with your design. The check holds it to the contract every intrinsic
# reward of this library keeps: the shape of its inputs, finite values for every finite input (including
# $e = 0$, $\tilde e = 0$, $\tilde e < 0$ and huge numbers), values in $[-1, 1]$, and $\tanh(e)$ when the
# meta-critic is exactly right. It then prints, on the steps recorded in section 8.4, what your gate pays
# beside eq. 7. **(b)** The open part: train it. As in exercise 4, write the loop with
# `minimm.core.ddpg.ddpg_update` and pass your gate's reward as `intrinsic`, with the forward model and
# meta-critic trained as the library trains them (`minimm.core.forward_model.forward_model_loss`,
# `minimm.core.meta_critic.meta_critic_loss`, the authors' order of chapter 7). Compare it with the gated agent
# on Mountain Car at equal budgets, and say in a paragraph what your gate was meant to change and whether
# the runs show it.

# %%
def my_gate(e: torch.Tensor, e_hat: torch.Tensor) -> torch.Tensor:
    """Your intrinsic reward from the prediction error e and the meta-critic's estimate ẽ."""
    raise NotImplementedError("Exercise 5: design a gate")


# %% tags=["solution", "hide-cell"]
def my_gate(e: torch.Tensor, e_hat: torch.Tensor) -> torch.Tensor:
    """One possible design, a soft gate: tanh(e) plus surprise weighted by how confident the meta-critic was.

    Surprise counts only where ẽ > 0, and in proportion to ẽ / (ẽ + σ): an estimate near 0, where eq. 5 is
    mostly the meta-critic's own noise, adds little.
    """
    surprise = torch.tanh(surprise_reward(e, e_hat, SIGMA, negative_estimate="zero"))
    confidence = e_hat.clamp(min=0) / (e_hat.clamp(min=0) + SIGMA)
    return torch.clamp(torch.tanh(e) + confidence * surprise, max=1.0)


# %% tags=["check"]
edge_e = torch.tensor([0.0, 0.0, 0.02, 0.02, 1e-4, 3.0, 1e30, 0.05, 1e-3], dtype=torch.float64)
edge_e_hat = torch.tensor([0.0, 0.02, 0.0, -0.02, 1e-6, 1e-3, -1e30, 0.05, 1e-3], dtype=torch.float64)
for shape in ((9,), (3, 3)):
    out = my_gate(edge_e.reshape(shape), edge_e_hat.reshape(shape))
    assert out.shape == shape, f"my_gate must keep the shape of its inputs, {shape}; got {tuple(out.shape)}"
    assert torch.isfinite(out).all(), "my_gate must be finite for every finite input"
    assert ((out >= -1) & (out <= 1)).all(), "my_gate must lie in [-1, 1], the range of the paper's rewards"
exact = torch.tensor([1e-4, 0.01, 0.3], dtype=torch.float64)
torch.testing.assert_close(my_gate(exact, exact), torch.tanh(exact),
                           msg="where the meta-critic is exactly right there is no surprise: my_gate must pay tanh(e)")
mine_run = my_gate(e_run.double(), e_hat_run.double())
print(f"on the recorded steps: my_gate pays {mine_run.mean():.4f} per step, eq. 7 {r_i_run.mean():.4f}; "
      f"share paid above tanh(e): {(mine_run > torch.tanh(e_run.double()) + 1e-12).double().mean():.1%} "
      f"(eq. 7: {surprise_won.double().mean():.1%})")

# %% [markdown]
# ## Quiz
#
# Questions to answer without running code (the answers are in the instructor's edition).
#
# 1. Write the gate of eq. 7.
# 2. With $\epsilon_{\rm fm} = \epsilon_{\rm mc} = 1$, where does surprise win the gate?
# 3. What does the gate pass where the meta-critic's estimate is $\le 0$?
# 4. How many networks does the gated agent train, and which reward does its critic learn from?

# %% [markdown] tags=["quiz-answers"]
# :::{admonition} Answers
# :class: dropdown
#
# 1. $r^{\rm i} = \max(\epsilon_{\rm fm}\tanh(e),\ \epsilon_{\rm mc}\tanh(r^{\rm imc}))$, with $r^{\rm imc}$
#    the surprise of eq. 5.
# 2. Exactly where $r^{\rm imc} > e$ ($\tanh$ is increasing).
# 3. $\tanh(e)$ under the default `"signed"` and under `"zero"` (the authors' two codes agree for the gated
#    agent); the `"clamp"` ablation pays a maximal surprise there instead.
# 4. Four: actor, critic, forward model and meta-critic. The critic learns from the external reward plus the
#    one intrinsic signal the gate passes.
# :::
