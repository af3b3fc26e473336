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
# # 6. Prediction error as a reward
#
# Mountain Car punishes every push and pays only at the flag. An agent that has never seen the flag
# learns that the cheapest thing to do is nothing. One of the oldest cures is curiosity
# {cite:p}`schmidhuber1991`: give the agent a model of the world, and pay it where the model is wrong. Where
# the model is wrong is, at first, where the agent has not been.
#
# **Learning objectives.** After this chapter you can
#
# - write down the forward model (eq. 1), its prediction error (eq. 2) and the reward built from it (eq. 3);
# - build a forward model by hand in PyTorch, train it online, and check it against `minimm`;
# - read a map of the prediction error over Mountain Car's states and say why it is a *novelty* signal;
# - show the white-noise problem on a toy state and say what ICM and RND do about it;
# - train the paper's forward-model agent and watch its intrinsic reward die out.

# %% tags=["hide-input"]
import math

import matplotlib.pyplot as plt
import numpy as np
import torch

torch.set_num_threads(1)  # tiny networks: a second thread only costs synchronisation

from minimm.book import budget, fast_mode
from minimm.presets import preset
from minimm.core.forward_model import forward_model_error, predict_next_state
from minimm.core.motivations import KIND_CODES, MotivationSettings, intrinsic_reward
from minimm.core.networks import forward_model_spec, layers
from minimm.envs import BatchedMountainCar, make_env
from minimm.paper.formulas import prediction_error
from minimm.run.hooks import EachEpisode
from minimm.run.trainer import Trainer
from minimm.figures import use_column_figures

use_column_figures()  # every figure at the column's width, its text at least 9 pt

print("fast mode:", "on (MINIMM_FAST=1): small budgets" if fast_mode() else "off: the full budgets of this chapter")

# %% [markdown]
# ## 6.1 The forward model and its error
#
# A **forward model** with parameters $\theta_\text{fm}$ takes the state and the action and predicts the
# next state (eq. 1):
#
# $$\Pi(s_t, a_t; \theta_\text{fm}) = \hat s_{t+1} \tag{1}$$
#
# Its **prediction error** is the squared distance to the next state that really came, divided by the
# state's dimension $n$ (eq. 2):
#
# $$e_t = \frac{1}{n}\,\lVert s_{t+1} - \hat s_{t+1}\rVert^2 \tag{2}$$
#
# and the paper's first intrinsic reward is that error itself (eq. 3):
#
# $$r^\text{ifm}_t = e_t \tag{3}$$
#
# The model learns by making $e_t$ small on the transitions it sees (the first term of eq. 6, which
# chapter 7 completes). So the same number is the model's loss and the agent's reward: the model works
# to kill the reward, and the agent works to find the transitions where it is still alive.
#
# Two details that are easy to miss. The model predicts the next state *itself*, not the change
# $s_{t+1} - s_t$ (the authors' code did so; in Mountain Car the change is tiny next to the state).
# And $e_t$ is one number per transition: the mean over the $n$ state dimensions.
#
# We build the network by hand: two hidden ReLU layers of 50 and 30 units (the authors' code's Mountain
# Car sizes; the paper gives none), the input is $[s, a]$ concatenated, the output is linear. The
# initialisation follows the authors' code: Xavier-uniform hidden weights, output weights uniform in
# $\pm 0.3$, biases uniform in $\pm 1/\sqrt{\text{fan-in}}$.

# %%
class HandForwardModel:
    """Π(s, a) = ŝ' (eq. 1): a two-hidden-layer perceptron on [s, a], each layer x @ W + b."""

    def __init__(self, obs_dim, action_dim, hidden=(50, 30), seed=0, lr=1e-4, dtype=torch.float32):
        g = torch.Generator().manual_seed(seed)
        sizes = [obs_dim + action_dim, *hidden, obs_dim]
        self.params = []
        for k, (fan_in, fan_out) in enumerate(zip(sizes[:-1], sizes[1:])):
            last = k == len(sizes) - 2
            w_bound = 0.3 if last else math.sqrt(6.0 / (fan_in + fan_out))  # Xavier-uniform, or ±0.3 at the output
            b_bound = 1.0 / math.sqrt(fan_in)
            W = (torch.rand(fan_in, fan_out, generator=g, dtype=dtype) * 2 - 1) * w_bound
            b = (torch.rand(fan_out, generator=g, dtype=dtype) * 2 - 1) * b_bound
            self.params += [W.requires_grad_(), b.requires_grad_()]
        self.opt = torch.optim.Adam(self.params, lr=lr)

    def predict(self, s, a):
        W0, b0, W1, b1, W2, b2 = self.params
        x = torch.cat([s, a], dim=-1)
        h = torch.relu(x @ W0 + b0)
        h = torch.relu(h @ W1 + b1)
        return h @ W2 + b2  # linear output: the next state is not bounded to (-1, 1)

    def error(self, s, a, s_next):
        """e of eq. 2, one number per transition: (1/n) ||s' - ŝ'||²."""
        n = s_next.shape[-1]
        return ((s_next - self.predict(s, a)) ** 2).sum(dim=-1) / n

    def step(self, s, a, s_next):
        """One Adam step on the mean error of the given transitions; returns their error before it."""
        e = self.error(s, a, s_next)
        self.opt.zero_grad()
        e.mean().backward()
        self.opt.step()
        return e.detach()


# %% [markdown]
# ### Checking it against `minimm`
#
# `minimm` stores all parameters of a network in one flat tensor `[P, n_params]` (a leading population
# axis, appendix E); `minimm.core.networks.layers(params, spec)` returns *views* into it: weights `[P, in, out]`
# used as `x @ W + b`, biases `[P, 1, out]`. Writing our weights into those views fills the flat tensor,
# and then the library's forward model must compute exactly our error. We check in float64 on random
# inputs, with the library's `prediction_error` (eq. 2) on our prediction and its `forward_model_error`
# (eq. 1 and 2) on our weights.

# %%
def to_minimm(model, spec):
    """Copy a hand-made model's weights into minimm's flat [1, n_params] layout."""
    params = torch.zeros(1, spec.n_params, dtype=model.params[0].dtype)
    views = layers(params, spec)  # views: writing into them writes into `params`
    for k in range(3):
        views[f"w{k}"][0] = model.params[2 * k].detach()
        views[f"b{k}"][0, 0] = model.params[2 * k + 1].detach()
    return params


check = HandForwardModel(obs_dim=2, action_dim=1, seed=1, dtype=torch.float64)
spec = forward_model_spec(obs_dim=2, action_dim=1, hidden=(50, 30))
g = torch.Generator().manual_seed(2)
low, span = torch.tensor([-1.2, -0.07], dtype=torch.float64), torch.tensor([1.8, 0.14], dtype=torch.float64)
s = low + span * torch.rand(8, 2, generator=g, dtype=torch.float64)  # states inside Mountain Car's box
a = torch.rand(8, 1, generator=g, dtype=torch.float64) * 2 - 1
s_next = s + 0.01 * torch.randn(8, 2, generator=g, dtype=torch.float64)

with torch.no_grad():
    ours = check.error(s, a, s_next)
    theirs_eq2 = prediction_error(check.predict(s, a), s_next)
    params = to_minimm(check, spec)
    # minimm's functions take [P, B, ...]: one agent, a batch of 8 transitions
    theirs_fm = forward_model_error(params, spec, s[None], a[None], s_next[None])[0]
    prediction = predict_next_state(params, spec, s[None], a[None])[0]

torch.testing.assert_close(prediction, check.predict(s, a).detach(), rtol=1e-12, atol=1e-14)
torch.testing.assert_close(theirs_eq2, ours, rtol=1e-12, atol=1e-15)
torch.testing.assert_close(theirs_fm, ours, rtol=1e-12, atol=1e-15)
print("our e:   ", ours.numpy().round(5))
print("minimm e:", theirs_fm.numpy().round(5))

# %% [markdown]
# ## 6.2 Where is the error high?
#
# To see what the model knows we need the true next state of many states, not only of the states an
# agent happens to visit. Mountain Car's state is two numbers, position in $[-1.2, 0.6]$ and velocity in
# $[-0.07, 0.07]$, so a $20\times 20$ grid covers it (the paper's visual tool covers it by a grid too, and
# the authors' code's is $20 \times 20$, chapter 12). For each grid state we take a fixed action, $a = 0$
# (no push), and ask `BatchedMountainCar` — the library's bit-exact copy of gymnasium's
# `MountainCarContinuous-v0` — for the next state.
#
# Environments start where their reset puts them; `BatchedMountainCar.place` puts every car at a chosen
# state instead, as if a step had brought it there. We then check a few grid states against gymnasium's
# own environment, whose `unwrapped.state` attribute can be set.

# %%
def true_next_states(states, action):
    """Next states of Mountain Car from `states [N, 2]` under one fixed action (the real physics)."""
    env = BatchedMountainCar(seeds=list(range(len(states))))
    for i in range(len(states)):
        env.reset(i)
    env.place(states)
    next_states, _, _, _ = env.step(np.full((len(states), 1), action, dtype=np.float32))
    return next_states


positions = np.linspace(-1.2, 0.6, 20)
velocities = np.linspace(-0.07, 0.07, 20)
P_grid, V_grid = np.meshgrid(positions, velocities)  # rows: velocity, columns: position
grid = np.stack([P_grid.ravel(), V_grid.ravel()], axis=1).astype(np.float32)
GRID_ACTION = 0.0
grid_next = true_next_states(grid, GRID_ACTION)

reference = make_env("mountaincar")
reference.reset(seed=0)
for k in (0, 137, 399):
    reference.unwrapped.state = grid[k].copy()
    expected, *_ = reference.step(np.array([GRID_ACTION], dtype=np.float32))
    assert np.array_equal(expected, grid_next[k]), (k, expected, grid_next[k])
print("grid:", grid.shape, "next states agree with gymnasium's MountainCarContinuous-v0")

# %% [markdown]
# ## 6.3 Training it online on a random policy
#
# We let a random policy (actions uniform in $[-1, 1]$, one per step) drive the car and record its
# transitions. Then the model learns **online**, as in the paper's Mountain Car runs: one Adam step on
# each transition as it comes, with the paper's learning rate $\alpha_\text{fm} = 10^{-4}$ (the authors'
# code, and so the Mountain Car preset, run $2\cdot10^{-4}$). At a few points
# of training we take a snapshot of the error on the grid: in full mode 20,000 updates with snapshots
# after 0, 1,000, 5,000 and 20,000; in fast mode 5,000 updates with snapshots after 0, 500, 2,000 and
# 5,000. The figures below come from whichever budget is running (printed at the top).

# %%
N_UPDATES = budget(full=20_000, fast=5_000)
SNAPSHOTS = budget(full=[0, 1_000, 5_000, 20_000], fast=[0, 500, 2_000, 5_000])


def random_policy_transitions(n, seed=0):
    """n transitions (s, a, s') of Mountain Car under uniformly random actions, resets at episode ends."""
    rng = np.random.default_rng(seed)
    env = BatchedMountainCar(seeds=[seed])
    obs = env.reset(0)
    S, A, S2 = (np.zeros((n, d), np.float32) for d in (2, 1, 2))
    for t in range(n):
        action = rng.uniform(-1, 1, size=(1, 1)).astype(np.float32)
        next_obs, _, terminated, truncated = env.step(action)
        S[t], A[t], S2[t] = obs, action[0], next_obs[0]
        obs = env.reset(0) if terminated[0] or truncated[0] else next_obs[0]
    return torch.from_numpy(S), torch.from_numpy(A), torch.from_numpy(S2)


S, A, S2 = random_policy_transitions(N_UPDATES)
grid_s, grid_s2 = torch.from_numpy(grid), torch.from_numpy(grid_next)
grid_a = torch.full((len(grid), 1), GRID_ACTION)

model = HandForwardModel(obs_dim=2, action_dim=1, seed=0)
snapshots, online_error = {}, np.zeros(N_UPDATES)
for t in range(N_UPDATES + 1):
    if t in SNAPSHOTS:
        with torch.no_grad():
            snapshots[t] = model.error(grid_s, grid_a, grid_s2).numpy()
    if t == N_UPDATES:
        break
    # online: a "minibatch" of one, the current transition; its error is what the agent would be paid
    online_error[t] = model.step(S[t:t + 1], A[t:t + 1], S2[t:t + 1]).item()
print(f"{N_UPDATES} online updates; median error on the grid: "
      + ", ".join(f"{t}: {np.median(v):.1e}" for t, v in snapshots.items()))

# %% [markdown]
# The figure shows $\log_{10} e$ on the grid (one colour scale for all panels), with the states the random
# policy had visited by then as white dots. Look at how the dark region — small error, no reward — grows
# out of the visited cloud, while the states the car never reached (the right half, near the flag at
# position 0.45, and the fast corners) stay bright.

# %% tags=["hide-input"] mystnb={"image": {"alt": "Maps of the forward model's error over Mountain Car's position and velocity after increasing numbers of updates, on a log colour scale."}}
vmin = np.log10(min(v.min() for v in snapshots.values()))
vmax = np.log10(max(v.max() for v in snapshots.values()))
fig, axes = plt.subplots(1, len(snapshots), figsize=(15, 3.4), sharey=True, constrained_layout=True)
for ax, (t, err) in zip(axes, snapshots.items()):
    im = ax.imshow(np.log10(err).reshape(20, 20), origin="lower", aspect="auto", vmin=vmin, vmax=vmax,
                   extent=[-1.2, 0.6, -0.07, 0.07], cmap="viridis")
    seen = S[:t:max(1, t // 400)]
    ax.scatter(seen[:, 0], seen[:, 1], s=1, c="white", alpha=0.6)
    ax.set_title(f"after {t:,} updates")
    ax.set_xlabel("position")
axes[0].set_ylabel("velocity")
fig.colorbar(im, ax=axes, label=r"$\log_{10} e$ (action $a = 0$)")
plt.show()

# %% [markdown]
# **Why the error is a novelty signal.** Gradient descent lowers the error on the transitions it is
# shown, and only there; elsewhere the error changes only as far as the network *generalises* from the
# visited states. So after training, $e(s, a)$ is small where the agent has often been and large where it
# has not: a learned, continuous cousin of a visit count. Paid as a reward (eq. 3), it pulls the agent
# towards the parts of the state space it knows least — here, up the slopes at both ends of the valley,
# and one of them has the flag. And the pull is temporary by design: once the agent has been somewhere
# often enough, the reward there is gone.
#
# (Before any training, panel one, the error is small only in a stripe: the untrained network's output
# happens to be close to the true next position there. That is luck, not knowledge — and an untrained
# model can just as well be wrong everywhere.)
#
# One thing to keep in mind: the state's two numbers are of very different sizes (position ~1, velocity
# ~0.05), so $e$ is almost all position error (exercise 3).

# %% [markdown]
# ## 6.4 The white-noise problem
#
# Novelty is not the only thing that keeps a prediction error high. Randomness does too. Suppose part of
# what the agent observes is pure noise — a TV showing static, leaves in the wind. No model can predict
# it, so the error there never falls, so the reward there never dies, and a curious agent stays in front
# of the TV forever. This is the **white-noise problem** (the paper's §II, ref. [15]).
#
# We show it by appending a third dimension to Mountain Car's state: a fresh draw
# $\xi \sim \mathcal N(0, 0.2^2)$ at every step, nothing to do with the car. The best any model can do
# for that dimension is predict its mean, 0, and then its squared error is $0.2^2$ on average; divided by
# $n = 3$ (eq. 2), the error of the whole state cannot fall below $0.04/3 \approx 1.3\cdot10^{-2}$.
# We train a second hand-made model on the same transitions with the noise appended.

# %%
NOISE_STD = 0.2
g = torch.Generator().manual_seed(3)
noise = NOISE_STD * torch.randn(N_UPDATES + 1, 1, generator=g)
S_noisy = torch.cat([S, noise[:-1]], dim=1)  # ξ_t joins s_t ...
S2_noisy = torch.cat([S2, noise[1:]], dim=1)  # ... and ξ_{t+1} joins s_{t+1}: a new, unpredictable draw

noisy_model = HandForwardModel(obs_dim=3, action_dim=1, seed=0)
noisy_error = np.zeros(N_UPDATES)
for t in range(N_UPDATES):
    noisy_error[t] = noisy_model.step(S_noisy[t:t + 1], A[t:t + 1], S2_noisy[t:t + 1]).item()

floor = NOISE_STD**2 / 3
late = slice(-N_UPDATES // 5, None)
print(f"last fifth of training: mean e without noise {online_error[late].mean():.1e}, "
      f"with noise {noisy_error[late].mean():.1e} (floor {floor:.1e})")
assert noisy_error[late].mean() > 0.7 * floor  # the noise keeps the error (and the reward) up
assert noisy_error[late].mean() > 5 * np.median(online_error[late])

# %% [markdown]
# The figure shows the online error — the reward an agent would be paid on the transition just made —
# of both models. The clean model's error falls, with a bump each time the random car swings into states
# it has not met before; the noisy model's error flattens at the floor $\sigma_\xi^2/n$ (dashed) and stays
# there however long it trains. An agent paid by eq. 3 would be paid forever for watching the noise.

# %% mystnb={"image": {"alt": "The forward model's error, a moving average of 200 transitions, against the online update, on the plain state and with a noise dimension, and the noise floor as a dashed line."}}
def moving_average(x, window=200):
    return np.convolve(x, np.ones(window) / window, mode="valid")


fig, ax = plt.subplots(figsize=(7, 3.2))
x = np.arange(len(moving_average(online_error))) + 200
ax.semilogy(x, moving_average(online_error), label="state (position, velocity)")
ax.semilogy(x, moving_average(noisy_error), label="state + a noise dimension")
ax.axhline(floor, color="gray", ls="--", label=r"floor $\sigma_\xi^2 / n$")
ax.set_xlabel("online update (= transition)")
ax.set_ylabel("e, moving average of 200")
ax.legend()
plt.show()

# %% [markdown]
# **What others do about it** (the paper's §II, briefly). The cure is to stop predicting what cannot be
# predicted.
#
# - **ICM** {cite:p}`pathak2017` (the paper's ref. [16]) predicts not the raw next state but features
#   $\phi(s_{t+1})$, and learns $\phi$ with an *inverse model* that guesses the action $a_t$ from
#   $\phi(s_t)$ and $\phi(s_{t+1})$. Features learned that way keep what the agent's actions change and
#   drop what they cannot change, such as our $\xi$.
# - **RND** {cite:p}`burda2019` (ref. [25]) predicts the output of a fixed, randomly initialised network
#   of the state. Its target is a deterministic function of what is observed, never a random future, so
#   there is no irreducible error: the error falls wherever the agent has been, as a pseudo-count.
#
# The paper's own model does not change the forward model, and the paper does not offer it as a cure for
# noise: chapter 7 adds a second network that learns *how large* the error usually is, and pays where the
# error turns out far from that expectation. Whether that helps against noise is an exercise there.

# %% [markdown]
# ## 6.5 The forward-model agent
#
# Now the paper's second agent of Table I: DDPG with the forward model's error added to the external
# reward. `minimm` computes the intrinsic reward at replay time, on each minibatch, with the current
# forward model, and the forward model learns online from each new transition, as in the authors' code
# (the settings appendix, {doc}`appendix_settings`, lists every setting and where it comes from).
#
# One difference from the paper's text: the authors' code paid $\tanh(e)$, not $e$ (eq. 3). The library
# follows the code by default; `squash_single=False` gives the text's raw $e$. On Mountain Car the two are
# the same number to many digits, because $e \ll 1$ and $\tanh(e) = e - e^3/3 + \dots$:

# %%
codes = torch.tensor([KIND_CODES["forward_model"]])
errors = torch.tensor([[1e-4, 1e-3, 1e-2, 0.1, 1.0]], dtype=torch.float64)
mot = dict(sigma=0.01, threshold="exceeds", surprise_floor=1e-6, eps_fm=1.0, eps_mc=1.0)
code_reward = intrinsic_reward(codes, errors, errors, MotivationSettings(squash_single=True, **mot))
text_reward = intrinsic_reward(codes, errors, errors, MotivationSettings(squash_single=False, **mot))
for e, rc, rt in zip(errors[0], code_reward[0], text_reward[0]):
    print(f"e = {e:.0e}:  tanh(e) = {rc:.6f}   e = {rt:.6f}")
assert torch.equal(text_reward, errors) and torch.allclose(code_reward, torch.tanh(errors))

# %% [markdown]
# We train three forward-model agents (seeds 0, 1, 2) as one population — `Trainer` steps them together
# and they share nothing (appendix E) — because one seed is an anecdote. After every episode a `Trainer`
# hook, `EachEpisode(function)`, calls `function(trainer, agent_index, run_records)`, which asks the agent's forward model for
# its error on our grid through `PopulationAgent.evaluate(index, states, actions, next_states)`.
#
# The budget: in full mode 30 episodes of Mountain Car's own 999 steps; in fast mode 6 episodes cut to
# 200 steps each (`max_episode_steps=200` in `preset`), with the eager, uncompiled update.

# %%
EPISODES = budget(full=30, fast=6)
SEEDS = [0, 1, 2]
configs = [preset("mountaincar", "forward_model", seed=seed, episodes=EPISODES,
                  max_episode_steps=budget(full=None, fast=200), compile=not fast_mode()) for seed in SEEDS]
grid_errors = {i: [] for i in range(len(SEEDS))}  # agent index -> one grid map per episode


def snapshot_grid(trainer, agent_index, run):
    actions = np.full((len(grid), 1), GRID_ACTION, np.float32)
    out = trainer.agent.evaluate(agent_index, grid, actions, grid_next)
    grid_errors[agent_index].append(out["error"])


with Trainer(configs, hooks=[EachEpisode(snapshot_grid)]) as trainer:
    runs = trainer.run()
intrinsic = np.array([run.records["intrinsic_return"] for run in runs])  # [seeds, episodes]
grid_median = np.array([[np.median(m) for m in grid_errors[i]] for i in range(len(SEEDS))])
print("steps per episode:", runs[0].records["train_length"][0])
print("intrinsic return per episode (rows: seeds):")
print(intrinsic.round(3))

# %% [markdown]
# Left: the summed intrinsic reward of each training episode, `records["intrinsic_return"]`, on a log
# scale, one thin line per seed and their mean in black. Look at the trend: it falls as the forward model
# learns the transitions the agent keeps making, with bumps when an episode takes the car (or its
# actions) somewhere new. Right: two errors of the same forward models, averaged over the seeds — the
# mean error per step on the agent's *own* transitions (the intrinsic return divided by the episode's
# length; $\tanh(e) \approx e$ here) and the median error over the whole grid. The first is far below the
# second: the model is good where the agent goes and poor elsewhere, which is what makes its error a
# novelty signal.
#
# The paragraph under the figure puts this run's numbers on it.

# %% mystnb={"image": {"alt": "Forward-model agents: the intrinsic return of each seed against the training episode, and the model's error where the agent goes and everywhere."}}
episodes = np.arange(1, EPISODES + 1)
own_error = intrinsic / np.array([run.records["train_length"] for run in runs])
fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(12, 3.6), constrained_layout=True)
for k, seed in enumerate(SEEDS):
    ax0.semilogy(episodes, intrinsic[k], lw=0.8, alpha=0.6, label=f"seed {seed}")
ax0.semilogy(episodes, intrinsic.mean(axis=0), "k-o", ms=3, label="mean")
ax0.set_xlabel("training episode")
ax0.set_ylabel(r"$\sum_t \tanh(e_t)$ over the episode")
ax0.set_title("intrinsic return of the forward-model agents")
ax0.legend(fontsize=8)
ax1.semilogy(episodes, own_error.mean(axis=0), "-o", ms=3, label="per step, on the agent's own transitions")
ax1.semilogy(episodes, grid_median.mean(axis=0), "-o", ms=3, label="median over the grid (a = 0)")
ax1.set_xlabel("training episode")
ax1.set_ylabel("forward-model error e")
ax1.set_title("where the agent goes, and everywhere (mean of the seeds)")
ax1.legend(fontsize=8)
plt.show()

quarter = max(1, EPISODES // 4)
first, last = intrinsic[:, :quarter].mean(), intrinsic[:, -quarter:].mean()
print(f"mean intrinsic return, first quarter of episodes: {first:.3f}, last quarter: {last:.3f}")
print(f"last episode: error per step on own transitions {own_error[:, -1].mean():.1e}, "
      f"median over the grid {grid_median[:, -1].mean():.1e}")
assert last < first / 2  # the reward dies out where the agent has been
assert own_error[:, -1].mean() < grid_median[:, -1].mean() / 5  # ... and stays where it has not

# %%
from IPython.display import Markdown, display  # noqa: E402

mean_return, mean_grid = intrinsic.mean(axis=0), grid_median.mean(axis=0)
k = min(10, EPISODES)  # the first ten episodes (all of them in fast mode)
fall, grid_fall = mean_return[0] / mean_return[k - 1], mean_grid[0] / mean_grid[k - 1]
low = int(np.argmin(mean_grid[:k]))  # the grid error's lowest point in those episodes
regrowth = mean_grid[low:].max() / mean_grid[low]
text = (f"In this run ({EPISODES} episodes of {int(runs[0].records['train_length'][0])} steps) the mean of the "
        f"seeds' intrinsic returns goes from {mean_return[0]:.2f} in the first episode to {mean_return[k - 1]:.2f} "
        f"in episode {k}, {fall:.1f} times less. It is noisy: single episodes of single seeds dip as low as "
        f"{intrinsic.min():.3f}"
        + (f", and after episode {k} some still reach {intrinsic[:, k:].max():.2f}" if EPISODES > k else "")
        + f". The grid error falls from "
        f"{mean_grid[0]:.3f} to {mean_grid[k - 1]:.3f} by episode {k}, by a factor of {grid_fall:.1f}, "
        + ("less" if grid_fall < fall else "more") + " than the intrinsic return. ")
if regrowth > 1.5:
    text += (f"Later it grows again, from {mean_grid[low]:.4f} in episode {low + 1} to {mean_grid[low:].max():.4f} "
             f"in episode {low + 1 + int(np.argmax(mean_grid[low:]))}: trained only on what the agent does now, the "
             f"model is free to drift everywhere else (including on the action $a = 0$ of our grid, which the "
             f"agent need not take).")
else:
    text += "It does not grow again within these episodes."
display(Markdown(text))

# %% [markdown]
# A reward that dies out is the point: it is an exploration bonus, not a goal. Whether it lasts long
# enough to carry the car to the flag is the question chapter 8 answers with the full learning curves.
# But the error is not a clean visit count either. It falls where the agent practises and can grow again
# elsewhere, once the model drifts on states the agent no longer visits;
# and where the outcome is random it never falls at all (the white-noise section). So eq. 3 cannot tell a
# state that is new from one that is merely hard or noisy. Chapter 7 does not fix that. It adds a second
# network that learns how large the error usually is, and pays for *surprise*: an error far from what was
# expected, larger or smaller. That is a different signal; whether it filters noise is chapter 7's exercise 3.
#
# ```{admonition} Summary
# :class: tip
# - The forward model predicts the next state (eq. 1); its error $e_t$ is the mean squared miss over the
#   state's dimensions (eq. 2), and the forward-model agent is paid $e_t$ (eq. 3; the authors' code and
#   `minimm` pay $\tanh(e_t)$, the same number on Mountain Car's small errors).
# - The model learns only on the transitions it is shown, so its error is small where the agent has been
#   and large where it has not: a novelty signal, and one that dies out as the agent practises.
# - It is not a pure novelty signal: it can grow again where the model drifts, it is almost all position
#   error on Mountain Car (the state's scales differ), and on an unpredictable input it stays at a floor
#   $\sigma_\xi^2/n$ forever, the white-noise problem that ICM and RND were designed against.
# - Trained as an agent, the forward model's intrinsic return falls within a few episodes while its error
#   away from the agent's path stays far higher.
# ```
#
# ## Exercises
#
# Each exercise gives you a function to complete: its body raises `NotImplementedError` until you write
# it. The solution cell after it is hidden in the book and removed from the student notebooks; the check
# cell below it calls your function by name and tests it against `minimm` or a known answer.

# %% [markdown]
# ### Exercise 1: when does tanh matter? [2 points]
#
# The code's reward $\tanh(e)$ and the text's $e$ (eq. 3) differ by less than $e^3/3$. Complete
# `tanh_shortfall(shortfall)`: the error $e^{*}$ at which $\tanh(e)$ falls short of $e$ by the given
# fraction (1 % for `shortfall=0.01`). Compare $e^*$ with the errors on the grid of the untrained and of
# the trained hand-made model.

# %%
def tanh_shortfall(shortfall: float = 0.01) -> float:
    """The e > 0 with tanh(e) = (1 - shortfall)·e."""
    raise NotImplementedError("Exercise 1: solve tanh(e) / e = 1 - shortfall for e")


# %% tags=["solution", "hide-cell"]
from scipy.optimize import brentq  # noqa: E402


def tanh_shortfall(shortfall: float = 0.01) -> float:
    """The e > 0 with tanh(e) = (1 - shortfall)·e."""
    return brentq(lambda e: math.tanh(e) / e - (1 - shortfall), 1e-6, 10.0, xtol=1e-14)


# %% tags=["check"]
for shortfall in (0.01, 0.05, 0.2):
    e_star = tanh_shortfall(shortfall)
    assert abs(math.tanh(e_star) / e_star - (1 - shortfall)) < 1e-9, \
        f"tanh_shortfall({shortfall}) = {e_star}: tanh(e)/e there is {math.tanh(e_star) / e_star}, not {1 - shortfall}"
e_star = tanh_shortfall(0.01)
assert abs(e_star - math.sqrt(3 * 0.01)) < 0.01, "for small shortfalls e* ≈ sqrt(3 · shortfall), from tanh(e) ≈ e - e³/3"
largest = max(v.max() for v in snapshots.values())
trained = np.median(snapshots[SNAPSHOTS[-1]])
print(f"tanh(e) is 1% below e at e* = {e_star:.3f}; largest grid error (untrained model): {largest:.3f}, "
      f"median grid error of the trained model: {trained:.1e}")

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# From $\tanh(e) = e - e^3/3 + \dots$, the shortfall is about $e^2/3$, so $e^* \approx \sqrt{0.03} \approx
# 0.17$ (more precisely 0.174). Only an untrained model, far from its data, makes errors of that size;
# a trained one is orders of magnitude below, where $\tanh(e)$ and $e$ are the same number to many digits.
# :::

# %% [markdown]
# ### Exercise 2: the noise floor [3 points]
#
# Show that no prediction $c$ of $\xi \sim \mathcal N(0, \sigma_\xi^2)$ has a smaller mean squared error
# than $c = 0$, whose error is $\sigma_\xi^2$. Then complete `per_dimension_error(model, s, a, s_next)`:
# the mean squared error of each state dimension over a batch of transitions, one number per dimension
# (eq. 2 is their mean). The check applies it to the trained noisy model on its last 2,000 transitions and
# compares it with the error of `minimm`'s forward model given the same weights; the noise dimension's
# share should sit at $\sigma_\xi^2$.

# %%
def per_dimension_error(model: HandForwardModel, s: torch.Tensor, a: torch.Tensor,
                        s_next: torch.Tensor) -> torch.Tensor:
    """Mean over the batch of (s' - ŝ')², one value per state dimension: shape [n]."""
    raise NotImplementedError("Exercise 2: the squared prediction error of each state dimension")


# %% tags=["solution", "hide-cell"]
def per_dimension_error(model: HandForwardModel, s: torch.Tensor, a: torch.Tensor,
                        s_next: torch.Tensor) -> torch.Tensor:
    """Mean over the batch of (s' - ŝ')², one value per state dimension: shape [n]."""
    with torch.no_grad():
        return ((s_next - model.predict(s, a)) ** 2).mean(dim=0)


# %% tags=["check"]
last = slice(-2_000, None)
per_dim = per_dimension_error(noisy_model, S_noisy[last], A[last], S2_noisy[last])
noisy_spec = forward_model_spec(obs_dim=3, action_dim=1, hidden=(50, 30))
with torch.no_grad():
    lib_e = forward_model_error(to_minimm(noisy_model, noisy_spec), noisy_spec, S_noisy[last][None],
                                A[last][None], S2_noisy[last][None])[0]
assert per_dim.shape == (3,), f"one value per state dimension, got shape {tuple(per_dim.shape)}"
torch.testing.assert_close(per_dim.mean(), lib_e.mean(), rtol=1e-5, atol=0,
                           msg="the mean over dimensions must be the mean of minimm's eq. 2 error")
print("mean squared error per dimension (position, velocity, noise):", per_dim.numpy())
assert 0.7 * NOISE_STD**2 < per_dim[2] < 1.3 * NOISE_STD**2, "the noise dimension's error sits at σ_ξ²"
assert per_dim[2] > 10 * per_dim[:2].max(), "the noise dimension dominates the error"

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# $\mathbb E[(\xi - c)^2] = \mathbb E[\xi^2] - 2c\,\mathbb E[\xi] + c^2 = \sigma_\xi^2 + c^2$, smallest at
# $c = 0$. Averaged over the $n = 3$ dimensions (eq. 2) this gives the floor $\sigma_\xi^2 / 3$ for the
# whole error, whatever the model does with position and velocity. The trained model's noise dimension
# sits at $\sigma_\xi^2 = 0.04$, ten times and more above the other two.
# :::

# %% [markdown]
# ### Exercise 3: whose error is it? [3 points]
#
# Position spans 1.8 and velocity 0.14, so eq. 2 weighs a velocity mistake as almost nothing. Complete
# `position_share(model, s, a, s_next)`, the share of the summed squared error of a batch that comes from
# the position dimension. The check applies it to the model trained on the random policy, on the grid,
# and compares with `minimm`'s prediction for the same weights. Then say what dividing each dimension by
# its range before training would change.

# %%
def position_share(model: HandForwardModel, s: torch.Tensor, a: torch.Tensor, s_next: torch.Tensor) -> float:
    """Σ (position error)² / Σ (all squared errors) over the batch."""
    raise NotImplementedError("Exercise 3: the position dimension's share of the squared error")


# %% tags=["solution", "hide-cell"]
def position_share(model: HandForwardModel, s: torch.Tensor, a: torch.Tensor, s_next: torch.Tensor) -> float:
    """Σ (position error)² / Σ (all squared errors) over the batch."""
    with torch.no_grad():
        sq = (s_next - model.predict(s, a)) ** 2  # [batch, 2]
    return (sq[:, 0].sum() / sq.sum()).item()


# %% tags=["check"]
share = position_share(model, grid_s, grid_a, grid_s2)
with torch.no_grad():
    lib_sq = (grid_s2 - predict_next_state(to_minimm(model, spec), spec, grid_s[None], grid_a[None])[0]) ** 2
expected = (lib_sq[:, 0].sum() / lib_sq.sum()).item()
assert abs(share - expected) < 1e-5, f"position_share gives {share:.6f}, minimm's prediction gives {expected:.6f}"
print(f"share of the grid's error from position: {share:.3f}")
assert share > 0.8

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# Almost all of $e$ is position error, so the reward of eq. 3 is, in effect, a position-novelty bonus:
# two states that differ only in velocity look alike to it. Scaling both dimensions to a range of 1 would
# make a velocity mistake count as much as a position mistake, and the error map would also light up
# along the velocity axis. The paper (and `minimm`) use no state normalisation.
# :::

# %% [markdown]
# ## Quiz
#
# Questions to answer without running code (the answers are in the instructor's edition).
#
# 1. What is the forward model's error $e_t$ (eq. 2), and what is the forward-model agent paid?
# 2. Why is the error a novelty signal, and why does it die out?
# 3. What is the white-noise problem?

# %% [markdown] tags=["quiz-answers"]
# :::{admonition} Answers
# :class: dropdown
#
# 1. The mean squared miss, over the state's dimensions, between the predicted and the actual next state. The
#    paper pays $e_t$ (eq. 3); the authors' code and `minimm` pay $\tanh(e_t)$, the same number on Mountain
#    Car's small errors.
# 2. The model learns only on the transitions it is shown, so its error is small where the agent has been and
#    large where it has not. As the agent practises, the places it visits become predictable.
# 3. On an input no model can predict, the error stays at a floor $\sigma_\xi^2/n$ forever, so the agent keeps
#    being paid for it. ICM and RND were designed against it.
# :::
