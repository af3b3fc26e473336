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
# # 4. The meta-critic and predictive surprise
#
# The forward model of chapter 3 pays the agent where its error is large. But a large error can mean
# three things: the state is new, the state is hard, or the state is noisy. Only the first is worth a
# visit. The paper's answer is a second predictor, the **meta-critic**, that learns how large the forward
# model's error usually *is* for each state and action. What it expects no longer surprises; the agent is
# paid when the error turns out very different from what the meta-critic expected.
#
# **Learning objectives.** After this chapter you can
#
# - write down the meta-critic (eq. 4), its regression target, and the joint objective (eq. 6);
# - write down predictive surprise (eq. 5) and read its shape;
# - say which way the threshold σ points — in the printed equation, in the text, in the code — and what
#   each choice pays for;
# - say why `minimm`'s eq. 5 can never return NaN or inf, and where the naive formula does;
# - build the meta-critic and one online update step by hand, in the authors' order, and check them
#   against `minimm`;
# - train a meta-critic agent and read its prediction error against the meta-critic's estimate.

# %%
import math

import matplotlib.pyplot as plt
import numpy as np
import torch
from matplotlib.colors import LogNorm

torch.set_num_threads(1)  # tiny networks: a second thread only costs synchronisation

from minimm.agents import PopulationAgent
from minimm.config import preset
from minimm.envs import make_population_env
from minimm.fast import budget, fast_mode
from minimm.forward_model import forward_model_error
from minimm.meta_critic import estimate_error, meta_critic_loss
from minimm.motivation import SURPRISE_FLOOR, surprise_reward
from minimm.networks import layers

print("fast mode:", "on (MINIMM_FAST=1): small budgets" if fast_mode() else "off: the full budgets of this chapter")

# %% [markdown]
# ## The meta-critic (eq. 4) and what it learns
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
# ## Predictive surprise (eq. 5)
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

# %%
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
# ## The threshold σ: which way?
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
# ## Never NaN, never inf
#
# Taken literally, eq. 5 breaks on numbers the networks do produce. $e = 0$ happens (a perfect
# prediction, or an underflow); $\tilde e = 0$ and $\tilde e < 0$ happen because the meta-critic's output
# is linear. The authors' code had no guard. Here is the formula as written:

# %%
def naive_surprise(e, e_hat):
    """e/ẽ + ẽ/e - 2, exactly as printed: no guard."""
    return e / e_hat + e_hat / e - 2


edge = torch.tensor([[0.0, 0.02],    # e = 0: ẽ/e = inf
                     [0.02, 0.0],    # ẽ = 0: e/ẽ = inf
                     [0.0, 0.0],     # both 0: 0/0 = NaN
                     [0.02, -0.02],  # ẽ < 0: a negative "surprise" (a punishment)
                     [0.02, -1e-9]], dtype=torch.float64)  # ẽ just below 0: a huge punishment
naive = naive_surprise(edge[:, 0], edge[:, 1])
print("naive:", naive.tolist())
assert torch.isinf(naive[0]) and torch.isinf(naive[1]) and torch.isnan(naive[2]) and (naive[3:] < 0).all()

# %% [markdown]
# `minimm.motivation.surprise_reward` is written so that this cannot happen. Its docstring says how:

# %%
print(surprise_reward.__doc__)

# %% [markdown]
# Three guards, in order:
#
# 1. **A floor.** $e$ and $\tilde e$ are clamped below at `SURPRISE_FLOOR` $= 10^{-6}$, small next to
#    Mountain Car's errors. A negative estimate becomes "expected almost no error", which is what a
#    meta-critic saying $\tilde e \le 0$ means, and the reward is then large where $e$ is not tiny.
# 2. **The square form.** With $d = |e - \tilde e|$ the bracket is $(d/e)\cdot(d/\tilde e)$, the
#    identity above. Subtracting 2 from a sum near 2 throws digits away; the product of two
#    non-negative factors never does, and is $\ge 0$ by construction.
# 3. **A cap.** Each factor is capped at $\sqrt{\text{largest float}}$, so their product cannot
#    overflow to inf.
#
# The threshold is tested on the *unclamped* numbers. We rebuild it by hand and compare with the library
# on the edge cases, on a few thousand random pairs, and in float32, where the cap is needed first
# ($\sqrt{3.4\cdot10^{38}} \approx 1.8\cdot10^{19}$):

# %%
def surprise_by_hand(e, e_hat, sigma=0.01, threshold="exceeds", floor=SURPRISE_FLOOR):
    cap = torch.finfo(e.dtype).max ** 0.5
    e_c, eh_c = e.clamp(min=floor), e_hat.clamp(min=floor)  # 1. the floor
    d = (e_c - eh_c).abs()
    bracket = (d / e_c).clamp(max=cap) * (d / eh_c).clamp(max=cap)  # 2. the square form, 3. the cap
    gap = (e - e_hat).abs()  # the threshold sees the unclamped numbers
    passes = gap > sigma if threshold == "exceeds" else gap < sigma
    return torch.where(passes, bracket, torch.zeros_like(bracket))


g = torch.Generator().manual_seed(0)
random_pairs = torch.cat([edge, torch.rand(4000, 2, generator=g, dtype=torch.float64) * 0.2 - 0.05])
for threshold in ("exceeds", "within"):
    ours = surprise_by_hand(random_pairs[:, 0], random_pairs[:, 1], threshold=threshold)
    theirs = surprise_reward(random_pairs[:, 0], random_pairs[:, 1], threshold=threshold)
    torch.testing.assert_close(ours, theirs, rtol=0, atol=0)
    assert torch.isfinite(theirs).all() and (theirs >= 0).all()
print("library on the edge cases:", surprise_reward(edge[:, 0], edge[:, 1]).tolist())

# float32, an absurd error against a zero estimate: the unguarded square form overflows, the cap does not
big = torch.tensor([1e35]), torch.tensor([0.0])
d = (big[0] - SURPRISE_FLOOR).abs()
print("float32 uncapped:", ((d / big[0]) * (d / SURPRISE_FLOOR)).item(), " capped:", surprise_reward(*big).item())
assert torch.isinf((d / big[0]) * (d / SURPRISE_FLOOR)) and torch.isfinite(surprise_reward(*big)).all()

# %% [markdown]
# The square form also buys accuracy where the two numbers are close. In float32, $e = 0.3$ and
# $\tilde e = 0.3001$ or $0.2999$: the true bracket is $1.1\cdot10^{-7}$ either way, the naive form
# gives 0 for one and twice the truth for the other. (These values are far below σ and are never paid;
# the point is that the library's number is the right one wherever it is used.)

# %%
e32 = torch.tensor([0.3, 0.3])
eh32 = torch.tensor([0.3001, 0.2999])
truth = ((e32.double() - eh32.double()) ** 2 / (e32.double() * eh32.double()))
print("naive:", naive_surprise(e32, eh32).tolist())
print("minimm (σ = 0):", surprise_reward(e32, eh32, sigma=0.0).tolist())
print("exact:", truth.tolist())
torch.testing.assert_close(surprise_reward(e32, eh32, sigma=0.0).double(), truth, rtol=1e-3, atol=0)

# %% [markdown]
# ## The meta-critic by hand, and one online step
#
# The meta-critic has the forward model's shape — two hidden ReLU layers (50 and 30 units on Mountain
# Car), input $[s, a]$, linear output — with one output instead of $n$. One class serves both.
#
# In Mountain Car both networks learn **online**, from the transition just made, and the authors' code
# did it in a particular order (REPLICATION §1): the meta-critic regresses onto the forward model's
# error *before* the forward model takes its own step on that transition. The easy-to-miss step is to
# compute $e_t$ once, use it as the forward model's loss and (detached) as the meta-critic's target,
# and only then step both.
#
# To check our step against `minimm` we make a `PopulationAgent` with one meta-critic agent in float64,
# copy its initial forward model and meta-critic into our hand-made networks through the views of
# `minimm.networks.layers`, and let both take one step on the same transition.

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
fm = HandMLP(agent.nets["fm"], agent.specs["fm"], lr=config.lr_fm)  # the paper's α_fm = 1e-4
mc = HandMLP(agent.nets["mc"], agent.specs["mc"], lr=config.lr_mc)  # the paper's α_mc = 2e-4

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
# ## A meta-critic agent
#
# Now the paper's third agent of Table I: DDPG plus the reward of eq. 5 (in the code's form,
# $\tanh(r^\text{imc})$; `squash_single=False` gives the raw value). To see $e_t$ and $\tilde e_t$ on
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
# $\tanh(r^\text{imc}_t)$. Look at three things.
#
# - At the start the estimate (about 0.3 from the initial weights, far above the error) comes down onto
#   the error within a few dozen steps; the first burst of reward is the two networks getting acquainted.
# - Then the estimate follows the error up and down the car's swings, one update behind — and where the
#   error dips, the estimate overshoots below zero. A linear output regressed on one transition at a time
#   is a rough guess, not a calibrated error bar.
# - As the error falls (to about $10^{-5}$ in the full run) the estimate does not settle with it: it keeps
#   swinging by $10^{-3}$ and more on both sides of zero. Reward comes wherever $|e - \tilde e|$ exceeds
#   σ, so in bursts wherever those swings grow past σ.
#
# In fast mode the run is 2,000 steps, about two episodes: it shows the first burst and the estimate
# following the error, which has only come down to about $10^{-3}$. The full budget shows the error
# falling to $10^{-5}$ while the estimate keeps swinging, and the later bursts.

# %%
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
# ## The threshold on real data
#
# Now the two readings of σ on the pairs $(e_t, \tilde e_t)$ this agent actually met. Each panel shows
# every transition of the run at its error and estimate (the estimate on a symlog axis again, to show the
# negative ones), coloured by the reward it would get: $\tanh$ of eq. 5 with "exceeds" (left, the default)
# and with "within" (right, the equation as printed). Grey points get nothing. The dashed lines are
# $\tilde e = e \pm \sigma$.

# %%
# float32, as inside the agent: the same numbers, the same comparisons with σ
E_t, Eh_t = torch.from_numpy(E.astype(np.float32)), torch.from_numpy(Eh.astype(np.float32))
rules = {rule: torch.tanh(surprise_reward(E_t, Eh_t, sigma=0.01, threshold=rule)).numpy() for rule in ("exceeds", "within")}
fig, axes = plt.subplots(1, 2, figsize=(13, 4.6), sharey=True, constrained_layout=True)
line = np.logspace(-9, 0, 200)
for ax, (rule, r) in zip(axes, rules.items()):
    paid = r > 0
    ax.scatter(E[~paid], Eh[~paid], s=2, c="lightgray")
    sc = ax.scatter(E[paid], Eh[paid], s=2, c=r[paid], vmin=0, vmax=1, cmap="viridis")
    ax.plot(line, line + 0.01, "k--", lw=0.8)
    ax.plot(line, line - 0.01, "k--", lw=0.8)
    ax.set_xscale("log")
    ax.set_yscale("symlog", linthresh=1e-5)
    ax.set_xlim(max(E.min(), 1e-9), 1)
    ax.set_xlabel(r"prediction error $e$")
    ax.set_title(f'threshold="{rule}"\npaid on {paid.mean():.0%} of transitions, mean reward {r.mean():.2f}')
axes[0].set_ylabel(r"meta-critic's estimate $\tilde e$")
fig.colorbar(sc, ax=axes, label=r"$\tanh(r^\mathrm{imc})$")
plt.show()

# %% [markdown]
# Under "within" the reward goes to almost everything: the mass of small errors near the origin, where
# an estimate swinging around a small error makes the *ratio* $e/\tilde e$ enormous, and a negative
# estimate (clamped to the floor) makes it larger still. That is the meta-critic's noise paid as
# surprise, the very case the paper's text says σ exists to prevent. We use "exceeds".
#
# "Exceeds" is the right reading, but not a cure-all. Look at the yellow bands at $|\tilde e| > \sigma$ in
# the left panel: transitions with a *small* error where the meta-critic was off by more than σ. By the
# paper's definition the upper band is a surprise too — a large error expected and not met — but the
# expectation there is the meta-critic's swing, not something learned about the world; and the lower
# band "expects" a negative error, which no world can produce. The cell below counts the transitions
# paid with an error below σ/10: late in the full run they are nearly all of what "exceeds" pays, about
# half of them with a negative estimate. The paper saw something like it (§V): a meta-critic that
# misjudged the error "led to constant generation of an intrinsic reward which fed the critic with a
# noisy signal".

# %%
tiny = E < 0.01 / 10
share_tiny = rules["within"][tiny].sum() / rules["within"].sum()
print(f"'within' pays {np.mean(rules['within'] > 0):.0%} of transitions, 'exceeds' {np.mean(rules['exceeds'] > 0):.0%}; "
      f"{share_tiny:.0%} of the 'within' reward goes to errors below σ/10")
for name, part in (("first", slice(0, STEPS // 2)), ("second", slice(STEPS // 2, None))):
    paid = rules["exceeds"][part] > 0
    print(f"{name} half: 'exceeds' pays {paid.mean():.0%} of transitions; of those, {np.mean(tiny[part][paid]):.0%} "
          f"have an error below σ/10 and {np.mean(Eh[part][paid] < 0):.0%} a negative estimate")
assert np.mean(rules["within"] > 0) > np.mean(rules["exceeds"] > 0)
assert share_tiny > 0.5
np.testing.assert_allclose(rules["exceeds"], log["intrinsic"], rtol=1e-5, atol=1e-6)  # what the agent was paid

# %% [markdown]
# The last line checks that the "exceeds" colours are exactly what the agent was paid during training.
#
# Chapter 5 puts the two signals together: the gate of eq. 7 passes whichever of $\tanh(e)$ and
# $\tanh(r^\text{imc})$ is larger, so that an agent is driven by novelty when nothing surprises it, and
# by surprise when something does.
#
# ## Exercises

# %% [markdown]
# ### Exercise 1: how wrong must the meta-critic be to pay 1?
#
# Find the ratio $\rho = e/\tilde e > 1$ at which the bracket of eq. 5 equals 1, in closed form, and
# check with `surprise_reward` (σ = 0) that it pays 1 for an error $\rho$ times larger *and* $\rho$
# times smaller than the estimate, at any scale.

# %% [markdown]
# :::{admonition} Solution
# :class: dropdown
# $\rho + 1/\rho - 2 = 1$ gives $\rho^2 - 3\rho + 1 = 0$, so $\rho = (3 + \sqrt 5)/2 \approx 2.618$, the
# square of the golden ratio. By the symmetry $\rho \leftrightarrow 1/\rho$ the other root, $1/\rho$, is
# the "smaller than expected" case. Without the threshold the reward depends only on the ratio, so the
# scale does not matter; with σ it does, since σ is an absolute difference.
# :::

# %% tags=["hide-cell"]
rho_1 = (3 + math.sqrt(5)) / 2
assert abs(rho_1 - ((1 + math.sqrt(5)) / 2) ** 2) < 1e-12
scales = torch.tensor([1e-4, 1e-2, 1.0, 50.0], dtype=torch.float64)
larger = surprise_reward(rho_1 * scales, scales, sigma=0.0)
smaller = surprise_reward(scales, rho_1 * scales, sigma=0.0)
print("ρ =", rho_1, "pays", larger.tolist(), smaller.tolist())
torch.testing.assert_close(larger, torch.ones_like(scales))
torch.testing.assert_close(smaller, torch.ones_like(scales))

# %% [markdown]
# ### Exercise 2: the other order
#
# With replay buffers (Half Cheetah) the authors' code ran the other order: the forward model steps
# first, and the meta-critic regresses onto the *updated* model's error. Redo the hand-made online step
# from the same starting weights in that order, and check that the library's online `observe` agrees
# with the authors' order and not with this one. How large is the difference after one step?

# %% tags=["hide-cell"]
config64 = preset("mountaincar", "meta_critic", seed=0, dtype="float64", compile=False)
fresh = PopulationAgent([config64], obs_dim=2, action_dim=1)
fm2 = HandMLP(fresh.nets["fm"], fresh.specs["fm"], lr=config64.lr_fm)
mc2 = HandMLP(fresh.nets["mc"], fresh.specs["mc"], lr=config64.lr_mc)
e_before = ((s2 - fm2(s, a)) ** 2).mean(dim=-1)
fm2.opt.zero_grad()
e_before.mean().backward()
fm2.opt.step()  # the forward model first ...
with torch.no_grad():
    e_after = ((s2 - fm2(s, a)) ** 2).mean(dim=-1)  # ... then its new error is the target
mc2.opt.zero_grad()
((mc2(s, a).squeeze(-1) - e_after) ** 2).mean().backward()
mc2.opt.step()

fresh.observe([0], s.numpy(), a.numpy(), np.zeros(1), s2.numpy(), np.zeros(1))
other_order = (fresh.nets["mc"] - mc2.flat(fresh.specs["mc"])).abs().max().item()
authors_order = (fresh.nets["mc"] - mc.flat(fresh.specs["mc"])).abs().max().item()
print(f"target before the step {e_before.item():.6f}, after {e_after.item():.6f}")
print(f"meta-critic, library vs other order: {other_order:.2e}; vs authors' order: {authors_order:.2e}")
assert authors_order < 1e-14 < other_order

# %% [markdown]
# :::{admonition} Solution
# :class: dropdown
# After one step the two orders differ only in the last digits: Adam's first step is
# $\alpha\,g/(|g| + \epsilon)$, about $\pm\alpha$ for every weight whatever the size of the gradient
# $g$, and the two targets give gradients of the same sign; only Adam's small $\epsilon$ lets the
# difference through. The library agrees with the authors' order to rounding and not with the other.
# From the second step on Adam's moments remember the gradients and the two orders become two slightly
# different learning rules; an exact replication needs the authors' order.
# :::

# %% [markdown]
# ### Exercise 3: does the meta-critic cure the white-noise problem?
#
# Chapter 3 ended with a noise dimension $\xi \sim \mathcal N(0, 0.2^2)$ that keeps the forward model's
# error at a floor forever. Take a forward model that is perfect on position and velocity, so that the
# error of a transition is $e_t = \xi_{t+1}^2 / 3$, and the best meta-critic there is for it: the one
# that predicts the mean error, $\tilde e_t = 0.2^2/3$, for every transition (it minimises the squared
# miss). On 100,000 transitions, how often does eq. 5 (default "exceeds", σ = 0.01) pay, and how much on
# average, compared with the forward-model reward $\tanh(e_t)$?

# %% tags=["hide-cell"]
rng = np.random.default_rng(0)
xi = 0.2 * rng.standard_normal(100_000)
e_noise = torch.from_numpy(xi**2 / 3)
e_hat_noise = torch.full_like(e_noise, 0.2**2 / 3)
assert abs(((e_noise - e_hat_noise) ** 2).mean() - ((e_noise - e_noise.mean()) ** 2).mean()) < 1e-6  # the best constant
surprise_paid = torch.tanh(surprise_reward(e_noise, e_hat_noise))
fm_paid = torch.tanh(e_noise)
print(f"eq. 5 pays on {(surprise_paid > 0).double().mean():.0%} of transitions, mean {surprise_paid.mean():.3f}; "
      f"tanh(e) pays on all of them, mean {fm_paid.mean():.4f}")
assert (surprise_paid > 0).double().mean() > 0.5
assert surprise_paid.mean() > 10 * fm_paid.mean()

# %% [markdown]
# :::{admonition} Solution
# :class: dropdown
# No — it makes it worse. The meta-critic can learn the *mean* error of the noisy transitions, but eq. 5
# compares each transition's error with that mean, and a squared Gaussian scatters around its mean by
# more than its mean ($e_t$ is a scaled $\chi^2_1$: its standard deviation is $\sqrt 2$ times its mean).
# So $|e_t - \tilde e_t|$ exceeds σ on about half the transitions, and $e/\tilde e$ is far from 1
# whenever $\xi$ is large *or* near 0: the noise pays a reward of about 0.5 per step, some forty times
# what $\tanh(e)$ pays. Predictive surprise, transition by transition, is not a cure for white noise;
# only a model that stops predicting the unpredictable is (ICM, RND, chapter 3).
# :::
