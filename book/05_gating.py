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
# # 5. Gating
#
# Chapters 3 and 4 built two intrinsic rewards from the same two numbers: the forward model's prediction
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
# - read the per-step error and estimate out of `PopulationAgent.observe` and measure how often predictive
#   surprise drives a training agent;
# - train the four agents of Table I in one population and read a short training run honestly.

# %%
import time

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import ListedColormap, LogNorm
from matplotlib.ticker import MaxNLocator
import torch

from minimm.agents import KIND_CODES, MotivationSettings, PopulationAgent, intrinsic_reward
from minimm.analysis import PAPER_TABLE_II, format_table, smooth
from minimm.config import AGENT_KINDS, preset
from minimm.envs import make_population_env
from minimm.fast import budget, fast_mode
from minimm.motivation import gated_reward, surprise_reward
from minimm.trainer import Trainer

torch.set_num_threads(1)  # tiny networks: a second thread only adds synchronisation
torch.manual_seed(0)
np.random.seed(0)
print("fast mode:", "on (MINIMM_FAST=1): small training budgets" if fast_mode() else "off: the full budgets below")

# %% [markdown]
# ## 5.1 Background: two signals, one reward
#
# The forward model's reward (eq. 3) is its prediction error, $r^{\rm ifm}_t = e_t$. On Mountain Car,
# once the model has seen a few hundred transitions, $e_t$ is of order $10^{-4}$ to $10^{-2}$: a small,
# dense bonus for going where the model is still wrong.
#
# The meta-critic's reward (eq. 5) is *predictive surprise*. It compares the error with its estimate and
# pays only where the two differ by more than a threshold $\sigma$ (the library's default follows the
# paper's text and the authors' code: the gap has to *exceed* $\sigma = 0.01$, see chapter 4):
#
# $$r^{\rm imc}_t = \begin{cases} \dfrac{e_t}{\tilde e_t} + \dfrac{\tilde e_t}{e_t} - 2, & |e_t - \tilde e_t| > \sigma \\[4pt] 0, & \text{otherwise.} \end{cases} \tag{5}$$
#
# The two live on different scales: when $\tilde e_t$ is near zero and $e_t$ is not, eq. 5 is huge. The
# paper observes that "predictive surprise motivation often overwhelms common predictive motivation"
# and so it **gates** them: both are squashed into $(-1, 1)$ by $\tanh$, scaled by a factor $\epsilon$ each,
# and the larger passes,
#
# $$r^{\rm i}_t = \max\left(\tanh(r^{\rm ifm}_t)\cdot\epsilon_{\rm fm},\; \tanh(r^{\rm imc}_t)\cdot\epsilon_{\rm mc}\right). \tag{7}$$
#
# The paper uses $\epsilon_{\rm fm} = \epsilon_{\rm mc} = 1$. Then, because $\tanh$ is increasing, the gate
# simply picks the larger of the raw signals: **surprise wins exactly where $r^{\rm imc}_t > e_t$**, and
# the $\tanh$ only caps what passes at 1. "Without surprise the agent is driven by predictive motivation."

# %% [markdown]
# ## 5.2 The gate by hand
#
# Eq. 7 is one line on top of eq. 3 and eq. 5. We take eq. 5 from the library (chapter 4 built it by hand,
# including its guards against $\tilde e \le 0$ and $e = 0$) and write the gate ourselves.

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
# We check the hand-built gate against `minimm.motivation.gated_reward` (the gate alone, fed the two
# signals) and against `minimm.agents.intrinsic_reward`, which the agents call on every minibatch: there
# the gate is selected by the agent's kind code.

# %%
values = torch.tensor([0.0, 1e-5, 1e-4, 1e-3, 5e-3, 0.01, 0.02, 0.05, 0.2, 1.0, 3.0], dtype=torch.float64)
e_fixed, e_hat_fixed = torch.meshgrid(values, torch.cat([values, torch.tensor([-0.02, -1e-3], dtype=torch.float64)]),
                                      indexing="ij")
e_fixed, e_hat_fixed = e_fixed.reshape(1, -1), e_hat_fixed.reshape(1, -1)  # [P=1, B]: one agent, a "minibatch"

ours = gate_by_hand(e_fixed, e_hat_fixed)
library_gate = gated_reward(e_fixed, surprise_reward(e_fixed, e_hat_fixed, SIGMA))
settings = MotivationSettings.from_config(preset("mountaincar", "gated"))
gated_code = torch.tensor([KIND_CODES["gated"]])
library_agent = intrinsic_reward(gated_code, e_fixed, e_hat_fixed, settings)

assert torch.isfinite(ours).all()
assert torch.equal(ours, library_gate), "the hand-built gate differs from minimm.motivation.gated_reward"
assert torch.equal(ours, library_agent), "the hand-built gate differs from minimm.agents.intrinsic_reward"
# The factors ε: scale each branch before the max (here ε_fm = 2, ε_mc = 0.5).
assert torch.equal(gate_by_hand(e_fixed, e_hat_fixed, eps_fm=2.0, eps_mc=0.5),
                   gated_reward(e_fixed, surprise_reward(e_fixed, e_hat_fixed, SIGMA), 2.0, 0.5))
print(f"{e_fixed.numel()} pairs (e, ẽ): hand-built gate == gated_reward == intrinsic_reward(gated)")

# %% [markdown]
# One more identity is worth seeing. The library follows the authors' 2020 code and squashes the single
# signals of the *forward model* and *meta-critic* agents with $\tanh$ too (`squash_single=True`; the
# paper's text leaves them raw). With $\epsilon = 1$ the gated agent's reward is then literally the larger of the other
# two agents' rewards on the same transition:

# %%
reward_of = {kind: intrinsic_reward(torch.tensor([KIND_CODES[kind]]), e_fixed, e_hat_fixed, settings)
             for kind in AGENT_KINDS}
assert torch.equal(reward_of["gated"], torch.maximum(reward_of["forward_model"], reward_of["meta_critic"]))
assert torch.equal(reward_of["baseline"], torch.zeros_like(e_fixed))
print("r_i(gated) == max(r_i(forward_model), r_i(meta_critic)) on every fixed pair")

# %% [markdown]
# ## 5.3 Where each signal wins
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
# A negative estimate cannot be drawn on log axes; eq. 5 then uses the floor $10^{-6}$ for $\tilde e$, so
# wherever such an estimate misses by more than $\sigma$, surprise is enormous and wins.

# %%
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
# is wide on log axes: an estimate can be off by a factor of 100 (say $e = 10^{-4}$, $\tilde e = 5 \cdot
# 10^{-3}$) and still pay nothing, because the gap is under $\sigma$. So on Mountain Car, where errors are
# small, surprise needs an estimate or an error above about 0.01. Where surprise does pass, it nearly
# always wins, and its reward $\tanh(r^{\rm imc})$ is then usually close to 1, four orders of magnitude more
# than $\tanh(e)$. A few spot checks of that reading:

# %%
def winner(e: float, e_hat: float) -> str:
    r_fm = np.tanh(e)
    r_mc = np.tanh(surprise_reward(torch.tensor(e, dtype=torch.float64), torch.tensor(e_hat, dtype=torch.float64), SIGMA).item())
    return "surprise" if r_mc > r_fm else "error"


assert winner(1e-4, 5e-3) == "error"      # off by a factor 50, but |e - ẽ| < σ: the band
assert winner(1e-4, 0.05) == "surprise"   # the meta-critic expects a large error that does not come
assert winner(0.05, 1e-4) == "surprise"   # a large error that was not expected
assert winner(0.5, 0.489) == "error"      # a large error, just missed: eq. 5 is small, e is not
assert winner(1e-3, -0.02) == "surprise"  # a negative estimate that misses by more than σ
print("spot checks agree with the figure")

# %% [markdown]
# ## 5.4 When each signal wins during training
#
# The figure says where surprise *can* win; training decides where the agent *is*. Early on the forward
# model and the meta-critic are both new and disagree; as they learn, the gap $|e - \tilde e|$ shrinks below
# $\sigma$ on familiar states and surprise should fall silent, except when the agent reaches somewhere new.
#
# To watch that we need the error and the estimate of every transition an agent learns from. The
# `Trainer` hides its loop, so we write the loop ourselves, as `minimm/trainer.py` does it:
# act with exploration noise, step the environments, and hand the transitions to
# `PopulationAgent.observe`, which stores them and makes one update. For a population with motivation
# modules, `observe` returns for each agent its current transition's error `error`, the estimate
# `estimate` and the intrinsic reward `intrinsic`, computed with the modules *before* this step's update.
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
    action = agent.act(obs, everyone, explore=True)            # actor + noise, not clipped (the env clips)
    next_obs, reward, terminated, truncated = env.step(action, everyone)
    done = (terminated | truncated).astype(np.float64)         # the 2020 code: a time limit is terminal too
    info = agent.observe(everyone, obs, action, reward, next_obs, done)
    for key in ("error", "estimate", "intrinsic"):
        record[key][t] = info[key]
    record["position"][t] = next_obs[:, 0]
    obs = next_obs
    for i in np.flatnonzero(terminated | truncated):           # a new episode: reset env and noise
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
from_surprise = (r_i_run * surprise_won).sum() / r_i_run.sum()
print(f"surprise passed the gate on {surprise_passes.double().mean():.1%} of all steps and won on {surprise_won.double().mean():.1%};")
print(f"those steps carry {from_surprise:.1%} of the gated agents' total intrinsic reward")
print(f"(the meta-critic's estimate was negative on {(e_hat_run < 0).double().mean():.1%} of the steps)")

# %%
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
# - **Left.** The dotted and solid lines nearly coincide: on Mountain Car, a surprise that passes the
#   threshold wins the gate. While the forward model and the meta-critic are new, surprise passes on a
#   fair share of the steps. Then it is silent for long stretches, and comes back in **bursts** in which it
#   wins most steps of a block.
# - **Middle.** The forward model's typical error falls from $10^{-3}$–$10^{-2}$ in the first blocks to
#   around $10^{-4}$, and the typical gap $|e - \tilde e|$ stays under $\sigma$: in between bursts the agent
#   is driven by the small error signal. A burst is a stretch where the gap climbs to $\sigma$ and above.
# - **Right.** Compare the bursts with the jumps of these curves. In the full run most bursts begin when the
#   car reaches further left or right than ever before: new states, where the forward model is wrong in a
#   way the meta-critic did not expect. That is the mechanism the paper describes in its visual analysis
#   (Fig. 4): very large intrinsic rewards early on, and later "when the agent visits an unusual state which
#   differs from the previous ones for the first time". Not every burst has a new extreme position behind
#   it (a new speed, or the modules drifting apart, also open the gap).
# - **The printout.** Steps won by surprise are a minority, yet they carry nearly all of the intrinsic
#   reward, because each pays up to 1 against $\tanh(e) \approx 10^{-4}$: in reward, the gated agent is
#   mostly a surprise agent, which the error keeps gently busy in between.
#
# These shares are from two seeds and a short run: a different seed gives different bursts. Exercise 2 asks
# what happens with eq. 5's threshold read as printed.

# %% [markdown]
# ## 5.5 The four agents of Table I side by side
#
# Table I of the paper lists four agents that differ only in their intrinsic reward: `baseline` (none),
# `forward_model` (eq. 3), `meta_critic` (eq. 5) and `gated` (eq. 7). Chapter 6 shows that any mix of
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
runs = Trainer(table_configs).run()
print(f"{len(runs)} runs × {EPISODES} episodes in {time.perf_counter() - start:.0f} s")

# %% [markdown]
# The paper smooths its curves with $\tilde r_t = 0.99\,\tilde r_{t-1} + 0.01\,r_t$ from $\tilde r_0 = 0$
# (`minimm.analysis.smooth`). Over a few dozen episodes that filter is still climbing out of its zero
# start and would show nothing but the start, so below 200 episodes we draw the raw test returns: the
# mean over seeds as a thick line, each seed as a thin one.

# %%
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
ax1.set(yscale="log", xlabel="episode", ylabel="summed intrinsic reward per training episode",
        title="intrinsic reward (mean over seeds)")
ax1.set_ylim(bottom=1e-2)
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
# keep pushing: their test returns swing between a few units and $-100$, and their intrinsic reward, tens to
# hundreds per episode, pays for the effort. That is exploration, and its price. In the book's full run no
# test episode of any agent reached the goal yet (the count under the table); whether the explorers find
# it, and when, is what the long runs decide. In fast mode the three short episodes show only the first
# steps of this.
#
# **Right** (log scale; the baseline's intrinsic reward is 0 by definition and is left out). The
# forward-model agent's intrinsic reward, the sum of $\tanh(e)$ over an episode, starts at a few units and
# falls by more than an order of magnitude as its model learns. The two surprise agents collect far more,
# from the few steps where surprise passes (section 5.4), and their sums jump from episode to episode with
# the bursts. A point on the lower edge is an episode without a single surprise.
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
# ## Summary
#
# - The gate (eq. 7) squashes the error reward (eq. 3) and the surprise reward (eq. 5) with $\tanh$, scales
#   each by its $\epsilon$, and passes the larger. With the paper's $\epsilon_{\rm fm} = \epsilon_{\rm mc} = 1$,
#   surprise wins exactly where $r^{\rm imc} > e$.
# - On Mountain Car's small errors, a surprise that exceeds $\sigma$ nearly always wins. It passes on many
#   steps while the modules are new, then in bursts; those few steps carry most of the intrinsic reward.
# - All four agents of Table I train together in one `Trainer`; a few dozen episodes show the machinery,
#   not the paper's result.

# %% [markdown]
# ## Exercises
#
# ### Exercise 1: a smaller ε_mc
#
# With $\epsilon_{\rm mc} = 0.5$ surprise can never pass more than 0.5. (a) Above which error does the
# forward model win whatever the meta-critic says? Check your answer with `gated_reward`. (b) On the
# steps recorded in section 5.4, on what share of them would surprise still win?

# %% tags=["hide-cell"]
# (a) tanh(e) > 0.5 · tanh(r_imc) for every r_imc iff tanh(e) >= 0.5, i.e. e >= atanh(0.5) ≈ 0.549.
e_star = float(np.arctanh(0.5))
huge_surprise = torch.tensor([1e6])
assert torch.equal(gated_reward(torch.tensor([e_star + 1e-3]), huge_surprise, 1.0, 0.5), torch.tanh(torch.tensor([e_star + 1e-3])))
assert gated_reward(torch.tensor([e_star - 1e-2]), huge_surprise, 1.0, 0.5).item() == 0.5
# (b) Recount the wins with ε_mc = 0.5 on the recorded (e, ẽ).
won_half = surprise_passes & (0.5 * torch.tanh(r_imc_run) > torch.tanh(e_run))
print(f"e* = {e_star:.3f}; surprise wins on {won_half.double().mean():.1%} of the steps with ε_mc = 0.5 "
      f"(with ε_mc = 1: {surprise_won.double().mean():.1%})")
assert won_half.double().mean() <= surprise_won.double().mean()

# %% [markdown]
# :::{admonition} Solution
# :class: dropdown
# (a) The forward model wins for every surprise once $\tanh(e) \ge 0.5$, that is $e \ge \operatorname{atanh}(0.5)
# \approx 0.549$; below that a large enough surprise still passes, capped at 0.5. (b) Almost nothing changes
# on Mountain Car: surprise that passes is typically $\gg 1$, so $0.5\tanh(r^{\rm imc}) \approx 0.5$ still
# beats $\tanh(e) \approx 10^{-4}$. What $\epsilon_{\rm mc}$ changes is *how much* surprise pays, not how often
# it wins: it halves the surprise agent's bonus relative to the external reward.
# :::

# %% [markdown]
# ### Exercise 2: eq. 5 as printed
#
# Eq. 5 as printed rewards surprise where $|e - \tilde e| < \sigma$, the opposite of the text and the
# code (`threshold="within"` in the library). On the recorded steps, how often would surprise win the gate
# with that reading? Which steps can win under both readings?

# %% tags=["hide-cell"]
r_imc_within = surprise_reward(e_run, e_hat_run, SIGMA, threshold="within")
won_within = (e_run - e_hat_run).abs() < SIGMA
won_within &= torch.tanh(r_imc_within) > torch.tanh(e_run)
print(f"surprise wins on {won_within.double().mean():.1%} of the steps with 'within', "
      f"{surprise_won.double().mean():.1%} with 'exceeds'")
assert not (won_within & surprise_won).any(), "the two readings reward disjoint sets of steps"

# %% [markdown]
# :::{admonition} Solution
# :class: dropdown
# No step can win under both: one reading needs $|e - \tilde e| > \sigma$, the other $< \sigma$. With
# "within", surprise is paid on the many steps where error and estimate are both small and close in
# absolute terms but far apart in ratio ($e/\tilde e + \tilde e/e - 2$ is large when one is ten times the
# other), so it wins on most steps of a trained agent and never falls silent. The paper's sentence about a
# threshold "which has to be exceeded" is there to avoid exactly that, which is why the library defaults
# to "exceeds".
# :::

# %% [markdown]
# ### Exercise 3: who pays for the gated agent
#
# Over the run of section 5.4, split each gated agent's total intrinsic reward into the part paid on steps
# won by surprise and the part paid by the error. Compare the split with the share of steps surprise won.

# %% tags=["hide-cell"]
for k, s in enumerate(GATE_SEEDS):
    total = r_i_run[:, k].sum()
    by_surprise = (r_i_run[:, k] * surprise_won[:, k]).sum() / total
    steps_won = surprise_won[:, k].double().mean()
    print(f"seed {s}: surprise won {steps_won:.1%} of the steps and paid {by_surprise:.1%} of the reward")
    assert 0.0 <= by_surprise <= 1.0
    if steps_won > 0:  # a step won by surprise pays more than any step paid by the error here
        assert by_surprise >= steps_won

# %% [markdown]
# :::{admonition} Solution
# :class: dropdown
# The reward share of surprise is far larger than its share of steps: a step won by surprise pays
# $\tanh(r^{\rm imc})$, usually close to 1, while a step paid by the error pays $\tanh(e) \approx e$, of
# order $10^{-4}$ to $10^{-2}$. So the critic of a gated agent sees, in its target $r + r^{\rm i} + \gamma Q'$,
# a small dense error bonus and rare large surprise spikes; the spikes are what the paper credits with
# pushing the agent "to further explore the revealed subspace of state space".
# :::
