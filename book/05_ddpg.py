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
# # 5. DDPG from scratch
#
# All four agents of the paper are DDPG agents; they differ only in the reward the critic learns from. This
# chapter builds DDPG by hand, one piece at a time, checks every piece against `minimm`, and then trains
# the paper's **baseline** (DDPG with no intrinsic reward) on Mountain Car to see the problem the rest of the
# book tries to solve: the baseline learns to do nothing.
#
# **Learning objectives.** After this chapter you can
#
# - write down the DDPG update: the critic's target, its mean squared error, the deterministic policy
#   gradient of the actor, and the soft update of the target networks with rate $\tau$;
# - build the actor, the critic (whose action joins after the first layer), the replay buffer and the two
#   exploration noises in plain PyTorch and NumPy, and show that they compute what `minimm` computes;
# - explain why the Ornstein–Uhlenbeck noise of the Mountain Car preset ($\mu = 0.4$, a value from the
#   authors' code) is a steady push to the right, and why that push alone never reaches the goal;
# - say what the deterministic policy gradient asks of the critic, and what TD3 changes;
# - train the baseline on Mountain Car with `minimm`'s `Trainer`, count how many seeds settle on
#   "do nothing", and say what a small budget can and cannot show.

# %% tags=["hide-input"]
import copy
import math
import time

import gymnasium
import matplotlib.pyplot as plt
import numpy as np
import torch
from IPython.display import Markdown, display
from matplotlib.ticker import MaxNLocator
from torch import nn

import minimm.core.ddpg
import minimm.core.noise
import minimm.core.replay
from minimm.agent.population import PopulationAgent
from minimm.book import budget, fast_mode
from minimm.presets import preset
from minimm.core.networks import actor_spec, critic_spec, init_mlp, layers, mlp_forward
from minimm.core.optim import adam_init, soft_update
from minimm.core.rng import BlockStream, agent_generators, environment_seeds
from minimm.envs import make_population_env
from minimm.run.hooks import EachEpisode
from minimm.run.trainer import Trainer
from minimm.figures import use_column_figures

use_column_figures()  # every figure at the column's width, its text at least 9 pt

torch.set_num_threads(1)  # tiny networks: a second thread only costs synchronisation
print("fast mode:", "on (MINIMM_FAST=1): tiny training budget" if fast_mode() else "off: the full budget of this chapter")

# %% [markdown]
# ## 5.1 Background: what DDPG learns
#
# Mountain Car's action is a real number, a force $a \in [-1, 1]$. Q-learning ({doc}`03_rl_bridge`,
# sections 3.6 and 3.7, derives it and its target) picks the action with $\max_a Q(s, a)$, which is easy
# over a handful of discrete actions and hard over a continuum. DDPG
# {cite:p}`lillicrap2016` sidesteps the maximisation: it learns two networks.
#
# - An **actor** $\pi_\phi(s)$, a deterministic policy ($\pi(s) = a$ in the paper's §III), trained to output
#   the action the critic rates highest.
# - A **critic** $Q_\theta(s, a)$, trained to predict the return $R_t = \sum_k \gamma^k r_{t+k}$ of taking $a$
#   in $s$ and following the actor afterwards.
#
# The paper does not number DDPG's equations (its eq. 1–7 are the motivation model); we label them D1–D4.
# The critic regresses onto a one-step Bellman target computed with slowly moving copies $\pi_{\phi'}$,
# $Q_{\theta'}$ of both networks, the **target networks**:
#
# $$y = r + r^{\rm i} + \gamma\,(1 - d)\,Q_{\theta'}\big(s', \pi_{\phi'}(s')\big), \qquad
#   L(\theta) = \frac{1}{B}\sum_{b=1}^{B} \big(Q_\theta(s_b, a_b) - y_b\big)^2 \tag{D1}$$
#
# where $d$ is the done flag the target uses: $d = 1$ when the episode ended at $s'$ (nothing to bootstrap
# from), at the goal and, as the authors' 2020 code and the replication run it, also at the time limit
# (`bootstrap_truncation=False`, exercise 3); $r^{\rm i}$ is the intrinsic
# reward — eq. 3, 5 or 7 in the chapters to come, $0$ for the baseline of this chapter. The actor climbs the
# critic: its loss $L_\pi(\phi)$ is minus the critic's value of its own action,
#
# $$L_\pi(\phi) = -\frac{1}{B}\sum_{b} Q_\theta\big(s_b, \pi_\phi(s_b)\big), \qquad
#   \nabla_\phi L_\pi = -\frac{1}{B}\sum_b \nabla_a Q_\theta(s_b, a)\big|_{a=\pi_\phi(s_b)}\,\nabla_\phi \pi_\phi(s_b)
#   \tag{D2}$$
#
# the *deterministic policy gradient*: move the action in the direction that raises $Q$.
#
# **Why that is the right gradient.** The actor's true objective is the return it earns from the episode's
# start, $J(\phi) = \mathbb E_{s_0 \sim p_0}\big[V^\pi(s_0)\big]$, where $p_0$ is the distribution of the
# first state and $V^\pi(s) = Q^\pi(s, \pi_\phi(s))$ is the true value of following the actor from $s$.
# Changing $\phi$ changes the actions, and through them which states are visited. The *deterministic
# policy gradient theorem* {cite:p}`silver2014` says that the second effect does not have to be
# differentiated:
#
# $$\nabla_\phi J = \mathbb E_{s \sim \rho^\pi}\Big[\nabla_a Q^\pi(s, a)\big|_{a = \pi_\phi(s)}\,
#   \nabla_\phi \pi_\phi(s)\Big],$$
#
# where $\rho^\pi$ is the discounted distribution of the states the actor visits from $p_0$
# ($\rho^\pi(s) = \sum_t \gamma^t\, p(s_t = s)$, not normalised). The gradient of (D2) estimates minus
# this expression, up to a positive factor, with two substitutions: the critic $Q_\theta$ for the unknown
# $Q^\pi$, and the states of a minibatch for $s \sim \rho^\pi$. Those
# states come from the replay buffer (below), which holds what earlier actors with their noise visited:
# **DDPG replaces $\rho^\pi$ by the buffer's distribution, an approximation.** For the critic's target (D1)
# any transition is as good as another. For the actor it is not: averaged over states from another
# distribution $\rho^\beta$, the expression is the gradient of the off-policy objective
# $\mathbb E_{s \sim \rho^\beta}[Q^\pi(s, \pi_\phi(s))]$ with one term left out, the change of $Q^\pi$ itself
# with $\phi$; the off-policy form of the theorem drops it {cite:p}`silver2014`.
#
# Read the gradient in two steps. At each state the critic is a local map of how the return changes with the
# action; $\nabla_a Q$ is its slope at the action the actor takes now, "a little more force here would be
# worth this much"; the chain rule through $\pi_\phi$ turns that wish into a change of the actor's weights.
# Nothing is sampled over actions, as a stochastic policy gradient must do, because the policy puts all
# its mass on one action: what the actor learns is the slope of the critic at its own action, nothing else.
# Two consequences run through this book. A fresh critic is nearly flat in $a$ (its output weights are
# tiny, below), so the actor's first steps are small. And a critic whose slope points towards $a = 0$
# everywhere, because every action seen so far has only cost, drives every action to zero: the
# "do nothing" optimum at the end of this chapter. Exercise 4 computes the gradient both ways.
#
# **TD3.** The actor climbs the critic's errors as well as its truths, so DDPG tends to *overestimate*
# $Q$, and its learning can be unstable. TD3 {cite:p}`fujimoto2018`, the usual successor of DDPG, keeps its
# structure and adds three fixes: two critics and the smaller of their two targets in (D1) ("clipped
# double Q"), an actor and target update only every second critic update, and a little clipped noise on
# the target action $\pi_{\phi'}(s')$, so that the critic cannot exploit a narrow peak. The paper and this book
# use plain DDPG, as the authors did.
#
# The target networks trail the online ones by Polyak averaging after every update,
#
# $$\theta' \leftarrow \theta' + \tau(\theta - \theta'), \qquad \phi' \leftarrow \phi' + \tau(\phi - \phi'),
#   \qquad \tau = 10^{-3}. \tag{D3}$$
#
# The paper gives no $\tau$; $10^{-3}$ is the authors' code's. The minibatches come from a **replay buffer** of past transitions $(s, a, r, s', d)$, and exploration comes
# from **noise** added to the actor's output, $a_t = \pi_\phi(s_t) + x_t$ (D4, the section on noise). One step
# of the algorithm, as the authors' 2020 code ran it:
#
# ```text
# a = π(s) + x                  # x: exploration noise, not clipped (the environment clips)
# s', r, d = env.step(a)
# buffer.add(s, a, r, s', d)    # d = 1 at the goal AND at the time limit (the authors' code)
# if len(buffer) > 64:          # no random warm-up: learning starts after 64 transitions
#     batch = buffer.sample(64)
#     critic step on (D1), then actor step on (D2) with the critic just updated, then (D3)
# ```
#
# Each piece below is built by hand and then compared with `minimm` on the same inputs.

# %% [markdown]
# ## 5.2 The actor
#
# Two hidden layers of 40 and 30 ReLU units for Mountain Car (the paper's §V says "two-layer neural
# networks"; the sizes are those of the authors' code), and a $\tanh$ output, since every action space of
# the paper is $[-1, 1]$:
#
# $$\pi_\phi(s) = \tanh\!\Big(W_2\,\mathrm{relu}\big(W_1\,\mathrm{relu}(W_0 s + b_0) + b_1\big) + b_2\Big).$$
#
# We write it as an ordinary `nn.Module`. All of this chapter's checks run in float64, so that a difference
# between two implementations is a bug, not rounding.

# %%
DTYPE = torch.float64
OBS_DIM, ACTION_DIM = 2, 1        # Mountain Car: (position, velocity) -> force
HIDDEN = (40, 30)                 # the authors' code's sizes for actor and critic (the paper gives none)


class Actor(nn.Module):
    """π(s): state -> action in [-1, 1]."""

    def __init__(self, obs_dim: int, action_dim: int, hidden: tuple[int, int]) -> None:
        super().__init__()
        self.l0 = nn.Linear(obs_dim, hidden[0], dtype=DTYPE)
        self.l1 = nn.Linear(hidden[0], hidden[1], dtype=DTYPE)
        self.l2 = nn.Linear(hidden[1], action_dim, dtype=DTYPE)

    def forward(self, s: torch.Tensor) -> torch.Tensor:
        h = torch.relu(self.l0(s))
        h = torch.relu(self.l1(h))
        return torch.tanh(self.l2(h))

    def linears(self) -> list[nn.Linear]:
        return [self.l0, self.l1, self.l2]


# %% [markdown]
# `minimm` keeps the parameters of a whole *population* of networks in one flat tensor of shape
# `[P, n_params]` (appendix E says why). `minimm.core.networks.layers(params, spec)` returns views into it:
# weights `[P, in, out]`, used as `x @ W + b`, and biases `[P, 1, out]`. An `nn.Linear` stores its weight the
# other way round, `[out, in]`, and computes `x @ W.T + b`: the easy-to-miss step in copying is the
# transpose.

# %%
def load_from_minimm(module: nn.Module, params: torch.Tensor, spec, index: int = 0) -> None:
    """Copy agent ``index``'s weights from minimm's stacked parameters into ``module``."""
    views = layers(params, spec)
    with torch.no_grad():
        for k, linear in enumerate(module.linears()):
            linear.weight.copy_(views[f"w{k}"][index].T)   # [in, out] -> [out, in]
            linear.bias.copy_(views[f"b{k}"][index, 0])    # [1, out] -> [out]


def assert_same_weights(module: nn.Module, params: torch.Tensor, spec, index: int = 0, **tol) -> None:
    """The module's weights equal agent ``index``'s row of minimm's parameters."""
    views = layers(params, spec)
    for k, linear in enumerate(module.linears()):
        torch.testing.assert_close(linear.weight, views[f"w{k}"][index].T, **tol)
        torch.testing.assert_close(linear.bias, views[f"b{k}"][index, 0], **tol)


# %% [markdown]
# Now a population of two actors drawn by `minimm` (each from its own generator, with the authors'
# initialisation: Xavier-uniform hidden weights, output weights in $\pm 0.3$), copied into two modules. On the
# same states, each module must give exactly its row of `minimm`'s batched forward pass.

# %%
a_spec = actor_spec(OBS_DIM, ACTION_DIM, HIDDEN)
c_spec = critic_spec(OBS_DIM, ACTION_DIM, HIDDEN)
gens = [np.random.default_rng(s) for s in (10, 11)]
actor_params = init_mlp(a_spec, gens, DTYPE)            # [2, n_params]: a population of two actors
print("actor parameters per agent:", a_spec.n_params, "| stacked:", tuple(actor_params.shape))

rng = np.random.default_rng(0)
states = torch.as_tensor(np.stack([rng.uniform(-1.2, 0.6, 16), rng.uniform(-0.07, 0.07, 16)], 1))
lib_actions = mlp_forward(actor_params, a_spec, states.expand(2, -1, -1))   # [P, B, 1]
for i in range(2):
    mine = Actor(OBS_DIM, ACTION_DIM, HIDDEN)
    load_from_minimm(mine, actor_params, a_spec, index=i)
    torch.testing.assert_close(mine(states), lib_actions[i], rtol=0, atol=1e-15)
print("actor: both modules match minimm's rows; actions of agent 0:", lib_actions[0, :4, 0].numpy().round(3))

# %% [markdown]
# ## 5.3 The critic: the action joins after the first layer
#
# The critic does not read $[s, a]$ at its input. As in the DDPG paper and the authors' code, the state
# passes the first hidden layer alone, and the action is concatenated to that layer's output:
#
# $$Q_\theta(s, a) = W_2\,\mathrm{relu}\Big(W_1\big[\mathrm{relu}(W_0 s + b_0),\ a\big] + b_1\Big) + b_2.$$
#
# So $W_1$ has $40 + 1$ input rows, and the output is linear (a return can be any real number). Its output
# weights start tiny, in $\pm 3\cdot 10^{-3}$: a fresh critic is nearly a constant (its output bias) in both
# $s$ and $a$, so the actor's first gradients $\nabla_a Q$ are small.

# %%
class Critic(nn.Module):
    """Q(s, a): the state passes layer 0, the action joins its output."""

    def __init__(self, obs_dim: int, action_dim: int, hidden: tuple[int, int]) -> None:
        super().__init__()
        self.l0 = nn.Linear(obs_dim, hidden[0], dtype=DTYPE)
        self.l1 = nn.Linear(hidden[0] + action_dim, hidden[1], dtype=DTYPE)   # + action_dim inputs
        self.l2 = nn.Linear(hidden[1], 1, dtype=DTYPE)

    def forward(self, s: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        h = torch.relu(self.l0(s))
        h = torch.cat([h, a], dim=-1)          # the action enters here, not at the input
        h = torch.relu(self.l1(h))
        return self.l2(h).squeeze(-1)          # [B]

    def linears(self) -> list[nn.Linear]:
        return [self.l0, self.l1, self.l2]


critic_params = init_mlp(c_spec, [np.random.default_rng(12)], DTYPE)
print("critic layer shapes (fan_in, fan_out):", c_spec.layer_shapes())
actions = torch.as_tensor(rng.uniform(-1, 1, (16, 1)))
mine_critic = Critic(OBS_DIM, ACTION_DIM, HIDDEN)
load_from_minimm(mine_critic, critic_params, c_spec)
lib_q = minimm.core.ddpg.q_value(critic_params, c_spec, states[None], actions[None])[0]
torch.testing.assert_close(mine_critic(states, actions), lib_q, rtol=0, atol=1e-15)
print("critic matches minimm.core.ddpg.q_value; Q of a fresh critic:", lib_q[:4].numpy().round(4))

# %% [markdown]
# ## 5.4 The replay buffer
#
# DDPG is *off-policy*: any transition, from any earlier version of the actor, is a valid sample of the
# environment's dynamics for (D1); for the actor's step (D2) the buffer's states stand in for the states the
# current actor would visit, the approximation of the section above. A ring buffer keeps the last `capacity` transitions (10,000 for Mountain
# Car, about ten episodes) and a minibatch is 64 indices drawn uniformly **with replacement**. Sampling from
# the whole buffer breaks the correlation of consecutive steps, which would otherwise make the critic chase
# the last few seconds of the episode.

# %%
class ReplayBuffer:
    """A ring of the last ``capacity`` transitions (s, a, r, s', d), one agent."""

    def __init__(self, capacity: int, obs_dim: int, action_dim: int, rng: np.random.Generator) -> None:
        self.capacity, self.rng = capacity, rng
        self.obs = np.zeros((capacity, obs_dim))
        self.action = np.zeros((capacity, action_dim))
        self.reward = np.zeros(capacity)
        self.next_obs = np.zeros((capacity, obs_dim))
        self.done = np.zeros(capacity)
        self.size = 0      # how many slots hold a transition
        self.pointer = 0   # where the next one goes (overwriting the oldest once full)

    def add(self, s, a, r, s2, d) -> None:
        i = self.pointer
        self.obs[i], self.action[i], self.reward[i], self.next_obs[i], self.done[i] = s, a, r, s2, d
        self.pointer = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def __len__(self) -> int:
        return self.size

    def sample(self, batch_size: int) -> dict[str, torch.Tensor]:
        u = self.rng.random(batch_size)                  # uniform in [0, 1)
        idx = (u * self.size).astype(np.int64)           # row ⌊u · size⌋: uniform, with replacement
        return {name: torch.as_tensor(getattr(self, name)[idx], dtype=DTYPE)
                for name in ("obs", "action", "reward", "next_obs", "done")}


# %% [markdown]
# To have realistic transitions to test with, we drive gymnasium's `MountainCarContinuous-v0` with random
# forces for 150 steps and store them in a small buffer of capacity 100, so the ring wraps around and
# overwrites its 50 oldest entries. `minimm.core.replay.ReplayBuffer` (a population of one agent here) gets the
# same transitions; with two generators seeded alike, both must return the same minibatches.

# %%
env = gymnasium.make("MountainCarContinuous-v0")
s, _ = env.reset(seed=3)
transitions = []
for t in range(150):
    a = rng.uniform(-1, 1, ACTION_DIM)
    s2, r, terminated, truncated, _ = env.step(a)
    transitions.append((s, a, r, s2, float(terminated or truncated)))
    s = s2
env.close()

mine_buffer = ReplayBuffer(100, OBS_DIM, ACTION_DIM, np.random.default_rng(42))
lib_buffer = minimm.core.replay.ReplayBuffer(1, 100, OBS_DIM, ACTION_DIM, DTYPE)
# minimm draws its uniform numbers in blocks (4,096 at a time per agent), the same sequence as ours.
lib_stream = BlockStream([np.random.default_rng(42)], "uniform", 64 * 64)
for s, a, r, s2, d in transitions:
    mine_buffer.add(s, a, r, s2, d)
    as_row = lambda x: torch.as_tensor(np.asarray(x, dtype=np.float64)).reshape(1, -1)  # noqa: E731
    lib_buffer.add(np.array([0]), as_row(s), as_row(a), torch.tensor([r], dtype=DTYPE), as_row(s2), torch.tensor([d], dtype=DTYPE))

assert len(mine_buffer) == lib_buffer.size[0] == 100 and mine_buffer.pointer == lib_buffer.pointer[0] == 50
for _ in range(3):
    mine_batch = mine_buffer.sample(64)
    lib_batch = lib_buffer.sample(64, lib_stream, mask=np.array([True]))
    for name in mine_batch:
        torch.testing.assert_close(mine_batch[name], lib_batch[name][0], rtol=0, atol=0)
print("replay: same minibatches as minimm.core.replay.ReplayBuffer after the ring wrapped around")

# %% [markdown]
# ## 5.5 The critic's target (D1)
#
# Three details make or break the target. It is computed with the **target** networks; it is a constant for
# the critic's gradient (`torch.no_grad()`: we regress onto $y$, we do not move $y$ towards $Q$); and the
# factor $(1 - d)$ cuts the bootstrap where the episode ended. The authors' 2020 code sets $d = 1$ also when
# the 999-step time limit ends an episode, as if the world stopped there (the paper does not say); that is
# not true of the MDP (the proper treatment bootstraps at a time limit, exercise 3), but it is what the
# replication does.
#
# We give the target networks weights different from the online ones, so that a target computed with the
# wrong networks would fail the check.

# %%
GAMMA, TAU, LR_ACTOR, LR_CRITIC = 0.99, 1e-3, 1e-4, 2e-4   # γ and the learning rates: the paper's §V; τ: the authors' code


def critic_target(actor_t: Actor, critic_t: Critic, batch: dict[str, torch.Tensor], gamma: float) -> torch.Tensor:
    """y = r + γ (1 - d) Q'(s', π'(s'))  (D1, with r_i = 0 for the baseline)."""
    with torch.no_grad():   # y is a regression target: no gradient flows into it
        next_q = critic_t(batch["next_obs"], actor_t(batch["next_obs"]))
        return batch["reward"] + gamma * (1.0 - batch["done"]) * next_q


nets0 = {
    "actor": init_mlp(a_spec, [np.random.default_rng(1)], DTYPE),
    "critic": init_mlp(c_spec, [np.random.default_rng(2)], DTYPE),
    "actor_target": init_mlp(a_spec, [np.random.default_rng(3)], DTYPE),
    "critic_target": init_mlp(c_spec, [np.random.default_rng(4)], DTYPE),
}
actor_t, critic_t = Actor(OBS_DIM, ACTION_DIM, HIDDEN), Critic(OBS_DIM, ACTION_DIM, HIDDEN)
load_from_minimm(actor_t, nets0["actor_target"], a_spec)
load_from_minimm(critic_t, nets0["critic_target"], c_spec)

batch = mine_buffer.sample(64)
batch["done"][:8] = 1.0      # mark a few transitions terminal so that (1 - d) is exercised
y_mine = critic_target(actor_t, critic_t, batch, GAMMA)
y_lib = minimm.core.ddpg.critic_target(nets0["actor_target"], nets0["critic_target"], a_spec, c_spec,
                                  {k: v[None] for k, v in batch.items()}, 0.0, GAMMA)[0]
torch.testing.assert_close(y_mine, y_lib, rtol=0, atol=1e-14)
torch.testing.assert_close(y_mine[:8], batch["reward"][:8])   # terminal: y = r, no bootstrap
print("critic target matches minimm.core.ddpg.critic_target; y[:4] =", y_mine[:4].numpy().round(4))

# %% [markdown]
# ## 5.6 One update: critic, then actor, then the targets
#
# The order matters and is easy to get wrong:
#
# 1. the target $y$ (D1) from the target networks;
# 2. one Adam step on the critic's mean squared error;
# 3. one Adam step on the actor's loss (D2), **with the critic just updated** in step 2;
# 4. the soft update (D3) of both target networks, towards the networks just updated.
#
# In step 3, `backward()` also writes gradients into the critic's parameters (the actor's loss passes
# through the critic). Only the actor's optimiser steps, and the critic's stray gradients are cleared by
# `zero_grad()` before its next step: without that, they would leak into the next critic update.

# %%
def soft_update_(target: nn.Module, online: nn.Module, tau: float) -> None:
    """θ' ← θ' + τ (θ − θ')  (D3), in place."""
    with torch.no_grad():
        for p_target, p in zip(target.parameters(), online.parameters()):
            p_target.add_(tau * (p - p_target))


class DDPG:
    """One DDPG agent built from the pieces above."""

    def __init__(self, actor: Actor, critic: Critic, gamma=GAMMA, tau=TAU, lr_actor=LR_ACTOR, lr_critic=LR_CRITIC):
        self.actor, self.critic = actor, critic
        self.actor_target, self.critic_target = copy.deepcopy(actor), copy.deepcopy(critic)
        self.gamma, self.tau = gamma, tau
        self.actor_opt = torch.optim.Adam(actor.parameters(), lr=lr_actor)
        self.critic_opt = torch.optim.Adam(critic.parameters(), lr=lr_critic)

    def update(self, batch: dict[str, torch.Tensor]) -> float:
        y = critic_target(self.actor_target, self.critic_target, batch, self.gamma)     # 1.
        critic_loss = (self.critic(batch["obs"], batch["action"]) - y).pow(2).mean()
        self.critic_opt.zero_grad()                                                     # 2.
        critic_loss.backward()
        self.critic_opt.step()
        actor_loss = -self.critic(batch["obs"], self.actor(batch["obs"])).mean()        # 3. the NEW critic
        self.actor_opt.zero_grad()
        actor_loss.backward()                  # also fills critic grads: cleared by the next zero_grad
        self.actor_opt.step()
        soft_update_(self.actor_target, self.actor, self.tau)                           # 4.
        soft_update_(self.critic_target, self.critic, self.tau)
        return critic_loss.item()


# %% [markdown]
# `minimm.core.ddpg.ddpg_update` does the same four steps as pure functions on the stacked parameters, with its
# own Adam (`minimm.core.optim.adam_step`, written to compute what `torch.optim.Adam` computes, for a whole
# population at once). Both start from the same four networks; after each of three updates on three
# minibatches, all four networks must agree. That also checks Adam's moments and step counts, which carry
# over from one update to the next.

# %%
agent = DDPG(Actor(OBS_DIM, ACTION_DIM, HIDDEN), Critic(OBS_DIM, ACTION_DIM, HIDDEN))
for name, spec in (("actor", a_spec), ("critic", c_spec)):
    load_from_minimm(getattr(agent, name), nets0[name], spec)
    load_from_minimm(getattr(agent, name + "_target"), nets0[name + "_target"], spec)

specs = {"actor": a_spec, "critic": c_spec}
settings = minimm.core.ddpg.DDPGSettings(gamma=GAMMA, tau=TAU, lr_actor=LR_ACTOR, lr_critic=LR_CRITIC)
lib_nets, lib_opt = dict(nets0), {"actor": adam_init(nets0["actor"]), "critic": adam_init(nets0["critic"])}
everyone = torch.ones(1, dtype=torch.bool)      # the mask: the one agent of this population updates

for step in range(3):
    batch = mine_buffer.sample(64)
    loss_mine = agent.update(batch)
    lib_nets, lib_opt, loss_lib = minimm.core.ddpg.ddpg_update(
        lib_nets, lib_opt, specs, {k: v[None] for k, v in batch.items()}, 0.0, everyone, settings)
    assert math.isclose(loss_mine, loss_lib.item(), rel_tol=1e-12)
    for name in ("actor", "critic", "actor_target", "critic_target"):
        assert_same_weights(getattr(agent, name), lib_nets[name], specs[name.split("_")[0]], rtol=1e-10, atol=1e-13)
    print(f"update {step + 1}: critic loss {loss_mine:.6f}, all four networks equal minimm's")

# %% [markdown]
# The soft update is a slow average: with $\tau = 10^{-3}$ a target network moves a thousandth of the way to
# its online network per update. `minimm.core.optim.soft_update` is the same line; here it is checked on its own.

# %%
online, target = nets0["critic"], nets0["critic_target"]
lib_soft = soft_update(target, online, TAU, mask=everyone)
mine_soft = Critic(OBS_DIM, ACTION_DIM, HIDDEN)
online_module = Critic(OBS_DIM, ACTION_DIM, HIDDEN)
load_from_minimm(mine_soft, target, c_spec)
load_from_minimm(online_module, online, c_spec)
soft_update_(mine_soft, online_module, TAU)
assert_same_weights(mine_soft, lib_soft, c_spec, rtol=0, atol=1e-15)
print("soft update matches; the target moved", float((lib_soft - target).norm() / (online - target).norm()),
      "of the distance (τ =", TAU, ")")

# %% [markdown]
# ## 5.7 Exploration noise
#
# A deterministic actor never tries anything new, so during training DDPG acts with $a_t = \pi_\phi(s_t) + x_t$
# (D4). The action stored in the buffer is this noisy one, unclipped; the environment clips the force it
# applies to $[-1, 1]$ but charges the action cost $0.1\,a_t^2$ on the unclipped value. The paper uses two
# kinds of $x_t$.
#
# **Gaussian noise** (Lunar Lander, Half Cheetah): $x_t \sim \mathcal N(0, 0.2^2)$, independent at every step.
#
# **Ornstein–Uhlenbeck noise** (Mountain Car) {cite:p}`uhlenbeck1930`: a mean-reverting random walk,
# discretised with step $dt$,
#
# $$x_{t+1} = x_t + \kappa(\mu - x_t)\,dt + \sigma_x\sqrt{dt}\,z_t, \qquad z_t \sim \mathcal N(0, 1),
#   \qquad x_0 = \mu,$$
#
# reset to $x_0 = \mu$ at the start of every episode. The paper names the process but not its
# parameters; the Mountain Car preset takes them from the authors' code: $\mu = 0.4$, $\sigma_x = 0.2$,
# $\kappa = 0.15$, $dt = 0.01$ (the settings `noise_mu`, `noise_sigma`, `noise_theta` and `noise_dt`; the
# field of $\kappa$ keeps the name $\theta$ that the literature gives it). Two numbers describe it. Its
# mean stays at $\mathbb E[x_t] = \mu = 0.4$ for all $t$, because it starts at $\mu$ and is pulled back to $\mu$.
# And each step removes only a fraction $\kappa\,dt = 0.0015$ of the distance to $\mu$: a deviation lasts about
# $1/(\kappa\,dt) \approx 667$ steps, two thirds of an episode. So the noise is not a jitter, it is a slow
# drift around a constant push of $0.4$ to the right. Its variance grows from $0$ at the reset:
#
# $$\mathrm{Var}[x_t] = \sigma_x^2 dt\,\frac{1 - (1 - \kappa dt)^{2t}}{1 - (1 - \kappa dt)^2}
#   \ \xrightarrow{t\to\infty}\ \approx \frac{\sigma_x^2}{2\kappa} = 0.365^2.$$

# %%
class OrnsteinUhlenbeck:
    """x ← x + κ(μ − x)dt + σₓ√dt·z, reset to μ at each episode (κ is the argument theta)."""

    def __init__(self, rng: np.random.Generator, action_dim: int, mu=0.4, sigma=0.2, theta=0.15, dt=0.01) -> None:
        self.rng, self.action_dim = rng, action_dim
        self.mu, self.sigma, self.theta, self.dt = mu, sigma, theta, dt
        self.reset()

    def reset(self) -> None:
        self.x = np.full(self.action_dim, self.mu)   # start at the mean, not at 0

    def sample(self) -> np.ndarray:
        shock = self.rng.standard_normal(self.action_dim)
        self.x = self.x + self.theta * (self.mu - self.x) * self.dt + self.sigma * np.sqrt(self.dt) * shock
        return self.x.copy()


class Gaussian:
    """x ~ N(0, σₓ²), independent at every step."""

    def __init__(self, rng: np.random.Generator, action_dim: int, sigma=0.2) -> None:
        self.rng, self.action_dim, self.sigma = rng, action_dim, sigma

    def reset(self) -> None:
        pass

    def sample(self) -> np.ndarray:
        return self.rng.normal(0.0, self.sigma, size=self.action_dim)


# %% [markdown]
# Three episodes of 999 steps, with a reset before each, from generators seeded alike: the hand-built
# processes and `minimm.core.noise`'s must produce the same numbers.

# %%
EPISODE = 999
mine_ou = OrnsteinUhlenbeck(np.random.default_rng(7), ACTION_DIM)
lib_ou = minimm.core.noise.OrnsteinUhlenbeckNoise([np.random.default_rng(7)], ACTION_DIM, mu=0.4, sigma=0.2, theta=0.15, dt=0.01)
mine_gauss = Gaussian(np.random.default_rng(8), ACTION_DIM)
lib_gauss = minimm.core.noise.GaussianNoise([np.random.default_rng(8)], ACTION_DIM, sigma=0.2)
for episode in range(3):
    for noise in (mine_ou, mine_gauss):
        noise.reset()
    lib_ou.reset(0)
    lib_gauss.reset(0)
    for t in range(EPISODE):
        np.testing.assert_array_equal(mine_ou.sample(), lib_ou.sample([0])[0])
        np.testing.assert_array_equal(mine_gauss.sample(), lib_gauss.sample([0])[0])
print("OU and Gaussian noise match minimm.core.noise over 3 episodes with resets")

# %% [markdown]
# The mean and variance formulas, checked on 5,000 independent OU paths (the same recursion, vectorised over
# paths):

# %%
def ou_paths(rng: np.random.Generator, n_paths: int, steps: int, mu=0.4, sigma=0.2, theta=0.15, dt=0.01) -> np.ndarray:
    """[steps, n_paths] OU values, every path starting at μ."""
    x = np.full(n_paths, mu)
    out = np.empty((steps, n_paths))
    for t in range(steps):
        x = x + theta * (mu - x) * dt + sigma * np.sqrt(dt) * rng.standard_normal(n_paths)
        out[t] = x
    return out


def ou_std(t: np.ndarray, sigma=0.2, theta=0.15, dt=0.01) -> np.ndarray:
    """Standard deviation of x_t after t steps from x_0 = μ."""
    k = 1.0 - theta * dt
    return np.sqrt(sigma**2 * dt * (1.0 - k ** (2 * t)) / (1.0 - k**2))


paths = ou_paths(np.random.default_rng(9), 5000, EPISODE)
steps = np.arange(1, EPISODE + 1)
print(f"at step 999: mean {paths[-1].mean():.3f} (theory 0.4), std {paths[-1].std():.3f} (theory {ou_std(999):.3f}); "
      f"stationary std {0.2 / math.sqrt(2 * 0.15):.3f}")
assert abs(paths[-1].mean() - 0.4) < 0.02 and abs(paths[-1].std() / ou_std(999) - 1) < 0.08
assert abs(paths[99].std() / ou_std(100) - 1) < 0.08

# %% [markdown]
# ### The steady push to the right
#
# What does this noise do to the car? Mountain Car's physics (gymnasium's `MountainCarContinuous-v0`) is
#
# $$v_{t+1} = v_t + 0.0015\,\mathrm{clip}(a_t, -1, 1) - 0.0025\cos(3x_t), \qquad x_{t+1} = x_t + v_{t+1},$$
#
# with reward $-0.1\,a_t^2$ per step and $+100$ on reaching $x \ge 0.45$. Two facts follow.
#
# - **No constant force can climb the hill.** The engine's largest push, $0.0015$, is weaker than gravity's
#   largest pull, $0.0025$. A constant force $f$ only moves the resting point from the valley floor
#   $x = -\pi/6 \approx -0.524$ to where $0.0015 f = 0.0025\cos(3x)$: for the noise's mean $f = 0.4$, to
#   $x^* = -\arccos(0.24)/3 \approx -0.443$. To reach the goal the car must **swing**, pushing with its velocity.
# - **The OU noise is too slow to swing.** Near the valley floor the car oscillates with angular frequency
#   $\sqrt{3 \cdot 0.0025} \approx 0.087$ per step, a period of about 73 steps, while the noise keeps its
#   sign for hundreds of steps. Gaussian noise flips sign every few steps instead, and averages out within a
#   swing.
#
# So we expect noise alone (an actor that outputs $0$) to leave the car rocking near $-0.44$ (OU with
# $\mu = 0.4$) or near $-0.52$ (zero-mean noises), and to reach the goal rarely if ever. We try it on 50
# episodes per noise with `minimm`'s batched Mountain Car.

# %%
def noise_only_episodes(make_noise, n: int = 50, steps: int = EPISODE) -> tuple[np.ndarray, np.ndarray]:
    """Drive n Mountain Cars with noise alone (actor ≡ 0); returns positions [steps, n] and goal flags [n]."""
    cars = make_population_env("mountaincar", list(range(n)))
    noises = [make_noise(np.random.default_rng(100 + i)) for i in range(n)]
    obs = np.stack([cars.reset(i) for i in range(n)])
    running, goal = np.ones(n, dtype=bool), np.zeros(n, dtype=bool)
    positions = np.full((steps, n), np.nan)
    for t in range(steps):
        idx = np.flatnonzero(running)
        if len(idx) == 0:
            break
        action = np.stack([noises[i].sample() for i in idx])
        next_obs, _, terminated, truncated = cars.step(action, idx)
        obs[idx] = next_obs
        positions[t, idx] = next_obs[:, 0]
        goal[idx[terminated]] = True
        running[idx[terminated | truncated]] = False
    return positions, goal


drives = {
    "OU, μ = 0.4 (Mountain Car preset)": lambda g: OrnsteinUhlenbeck(g, 1, mu=0.4),
    "OU, μ = 0": lambda g: OrnsteinUhlenbeck(g, 1, mu=0.0),
    "Gaussian, σₓ = 0.2": lambda g: Gaussian(g, 1),
}
rollouts = {name: noise_only_episodes(make) for name, make in drives.items()}
for name, (pos, goal) in rollouts.items():
    print(f"{name:36s} goal reached in {goal.sum():2d}/50 episodes; mean position over the last 300 steps "
          f"{np.nanmean(pos[-300:]):+.3f}; highest position {np.nanmax(pos):+.3f}")
x_rest = -math.acos(0.4 * 0.0015 / 0.0025) / 3
print(f"predicted resting point under a constant push of 0.4: {x_rest:+.3f}")

# %% [markdown]
# The figure puts both views side by side. On the left, look at the shape of the noise: five OU paths
# (coloured) wander slowly inside the band $\mu \pm 2\,\mathrm{std}$ predicted above, always on the positive
# side on average, while the Gaussian noise (grey) is a fast jitter around $0$. On the right, look at where
# the car ends up: under the OU push the mean position settles near the predicted resting point (dotted
# line), to the right of where the zero-mean noises leave it, and far below the goal (dashed line). The mean
# curves keep rocking with the car's own period of about 73 steps: every car starts at rest, so their
# swings stay in step, and no noise pumps them up.

# %% tags=["hide-input"] mystnb={"image": {"alt": "Left: Ornstein-Uhlenbeck noise with mean 0.4 against Gaussian noise over an episode. Right: the positions of Mountain Car cars driven by the noise alone."}}
fig, (ax_noise, ax_car) = plt.subplots(1, 2, figsize=(12, 4))
gauss_path = np.random.default_rng(5).normal(0, 0.2, EPISODE)
ax_noise.plot(steps, gauss_path, color="0.6", lw=0.5, label="Gaussian N(0, 0.2²)")
ax_noise.plot(steps, paths[:, :5], lw=1.2)
ax_noise.fill_between(steps, 0.4 - 2 * ou_std(steps), 0.4 + 2 * ou_std(steps), color="C0", alpha=0.15,
                      label="OU: μ ± 2 std (theory)")
ax_noise.axhline(0.4, color="k", lw=0.8, ls=":", label="OU mean μ = 0.4")
ax_noise.set(xlabel="step of the episode", ylabel="noise $x_t$ added to the action",
             title="OU noise (μ = 0.4, κ = 0.15, dt = 0.01) vs Gaussian")
ax_noise.legend(loc="lower left", fontsize=8)
for k, (name, (pos, goal)) in enumerate(rollouts.items()):
    ax_car.plot(np.arange(1, EPISODE + 1), np.nanmean(pos, axis=1), color=f"C{k}", label=f"{name}: mean of 50")
    ax_car.plot(np.arange(1, EPISODE + 1), pos[:, 0], color=f"C{k}", lw=0.5, alpha=0.5)
ax_car.axhline(0.45, color="k", ls="--", lw=0.8, label="goal x = 0.45")
ax_car.axhline(x_rest, color="C0", ls=":", lw=0.8, label="resting point under a push of 0.4")
ax_car.set(xlabel="step of the episode", ylabel="car position x", ylim=(-1.25, 0.6),
           title="Mountain Car driven by noise alone (actor ≡ 0)")
ax_car.legend(loc="upper right", fontsize=8)
plt.tight_layout()
plt.show()

# %%
for name, (pos, goal) in rollouts.items():
    assert goal.sum() <= 2, f"{name}: noise alone reached the goal {goal.sum()} times"
pos_ou = np.nanmean(rollouts["OU, μ = 0.4 (Mountain Car preset)"][0][-300:])
assert abs(pos_ou - x_rest) < 0.05 and pos_ou > np.nanmean(rollouts["OU, μ = 0"][0][-300:])

# %% [markdown]
# ## 5.8 The whole agent, step by step, against minimm's
#
# Every piece agrees on fixed inputs; does the assembled agent also *behave* like `minimm`'s? We run our
# hand-built DDPG on gymnasium's own Mountain Car and `minimm.agent.population.PopulationAgent` (float64, not compiled)
# on `minimm`'s batched copy of it for 300 steps of the first episode: 64 steps of pure collection, then an
# update after every step. To use the same random numbers we take `minimm`'s per-agent generators
# (`agent_generators(seed)`: one stream for the initial weights, one for the noise, one for replay sampling)
# and its environment seed. If any piece differed — the noise, the buffer, the update order, the `done`
# convention — the two agents would drift apart.

# %%
SEED, STEPS = 5, 300
lib_agent = PopulationAgent([preset("mountaincar", "baseline", seed=SEED, dtype="float64", compile=False)], OBS_DIM, ACTION_DIM)
streams = agent_generators(SEED)                   # fresh copies of the agent's generators
train_env_seed, _ = environment_seeds(SEED)

mine_agent = DDPG(Actor(OBS_DIM, ACTION_DIM, HIDDEN), Critic(OBS_DIM, ACTION_DIM, HIDDEN))
for name, spec in (("actor", a_spec), ("critic", c_spec), ("actor_target", a_spec), ("critic_target", c_spec)):
    load_from_minimm(getattr(mine_agent, name), lib_agent.nets[name], spec)   # targets start as copies
mine_noise = OrnsteinUhlenbeck(streams["noise"], ACTION_DIM, mu=0.4)
mine_replay = ReplayBuffer(10_000, OBS_DIM, ACTION_DIM, streams["replay"])

car = gymnasium.make("MountainCarContinuous-v0")
s, _ = car.reset(seed=train_env_seed)
lib_car = make_population_env("mountaincar", [train_env_seed])
s_lib = lib_car.reset(0)
lib_agent.reset_noise(0)
started = time.perf_counter()
for t in range(STEPS):
    with torch.no_grad():
        a = mine_agent.actor(torch.as_tensor(s, dtype=DTYPE)).numpy() + mine_noise.sample()   # (D4), unclipped
    s2, r, terminated, truncated, _ = car.step(a)
    mine_replay.add(s, a, r, s2, float(terminated or truncated))   # the paper: a time limit is terminal too
    if len(mine_replay) > 64:
        mine_agent.update(mine_replay.sample(64))
    s = s2

    a_lib = lib_agent.act(s_lib[None], [0], explore=True)
    s2_lib, r_lib, term_lib, trunc_lib = lib_car.step(a_lib, np.array([0]))
    lib_agent.observe([0], s_lib[None], a_lib, r_lib, s2_lib, (term_lib | trunc_lib).astype(np.float64))
    s_lib = s2_lib[0]
    np.testing.assert_allclose(a, a_lib[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(s2, s_lib, rtol=0, atol=1e-6)
car.close()
for name, spec in (("actor", a_spec), ("critic", c_spec), ("actor_target", a_spec), ("critic_target", c_spec)):
    assert_same_weights(getattr(mine_agent, name), lib_agent.nets[name], spec, rtol=1e-9, atol=1e-12)
print(f"{STEPS} steps, {lib_agent.updates[0]} updates: same actions, states and weights as minimm's agent "
      f"({time.perf_counter() - started:.1f} s)")

# %% [markdown]
# ## 5.9 Training the baseline on Mountain Car
#
# Now the real thing, with `minimm`'s `Trainer`: the paper's protocol is one training episode (with noise and
# updates), then one noise-free **test** episode with the current actor, whose return is the learning curve.
# The agents are the paper's baseline, `preset("mountaincar", "baseline", seed=s)`, several seeds trained
# together as one population (appendix E shows that this changes only the speed: each agent follows the
# trajectory it would follow alone).
#
# **Budgets.** The full budget trains 10 seeds (the paper's number of runs) for 30 episodes each, compiled:
# about 300,000 agent-steps, a few minutes on the machine the book's results were made on (2 cores, Intel
# Xeon). That is 3 % of the paper's 1,000 episodes. The fast budget
# (`MINIMM_FAST=1`) trains 3 seeds for 3 episodes of only 300 steps (`max_episode_steps=300`, instead
# of 999), without `torch.compile`: enough to see the first collapse of the actor, not enough to say anything
# about how often it recovers.
#
# After each episode a hook (`EachEpisode`, the trainer's way to let code watch it) asks every agent's actor for its action on a fixed $20 \times 20$ grid of
# states covering the whole state space (the grid of the paper's visual analysis tool): the mean of
# $|\pi_\phi(s)|$ over the grid says how hard the actor pushes anywhere, not just where its test episode went.

# %%
seeds = list(range(budget(full=10, fast=3)))
episodes = budget(full=30, fast=3)
limit = budget(full=None, fast=300)          # None: the environment's 999 steps
configs = [preset("mountaincar", "baseline", seed=s, episodes=episodes, max_episode_steps=limit,
                  compile=not fast_mode()) for s in seeds]
max_steps = limit or 999

position, velocity = np.meshgrid(np.linspace(-1.2, 0.6, 20), np.linspace(-0.07, 0.07, 20))
grid = np.stack([position.ravel(), velocity.ravel()], axis=1).astype(np.float32)
push_on_grid = {i: [] for i in range(len(seeds))}


def record_push(trainer: Trainer, i: int, run) -> None:
    """After each episode of agent i: mean |π(s)| over the state grid."""
    push_on_grid[i].append(float(np.abs(trainer.agent.evaluate(i, grid)["action"]).mean()))


started = time.perf_counter()
with Trainer(configs, progress=True, hooks=[EachEpisode(record_push)]) as trainer:
    runs = trainer.run()
elapsed = time.perf_counter() - started
print(f"{len(seeds)} seeds × {episodes} episodes of at most {max_steps} steps: "
      f"{trainer.agent_steps} agent-steps in {elapsed:.0f} s")

# %% [markdown]
# Reading the records. An episode that does not reach the goal is cut at the time limit, so
# `train_length < max_steps` means the goal was reached. Without the goal the return is only the action cost,
# $R = -0.1\sum_t a_t^2$, so a test episode of $T$ steps that misses the goal tells us the root-mean-square
# action of the noise-free actor along its path, $\sqrt{-R/(0.1\,T)}$. We call an agent **settled on doing
# nothing** when its last test episode misses the goal and that RMS action is below $0.1$: half the noise's
# $\sigma_x$, a push that cannot move the car far from the valley floor.

# %%
rows = []
for i, run in enumerate(runs):
    rec = {k: np.array(v) for k, v in run.records.items()}
    train_goals = int((rec["train_length"] < max_steps).sum())
    test_goals = int((rec["test_length"] < max_steps).sum())
    last_goal = rec["test_length"][-1] < max_steps
    rms_last = math.sqrt(max(-rec["test_return"][-1], 0.0) / (0.1 * rec["test_length"][-1]))
    rows.append(dict(seed=run.config.seed, train_goals=train_goals, test_goals=test_goals,
                     first_test=rec["test_return"][0], last_test=rec["test_return"][-1],
                     mean_test=rec["test_return"].mean(), rms_last=rms_last, push=push_on_grid[i][-1],
                     nothing=(not last_goal) and rms_last < 0.1))

print(f"budget: {'fast' if fast_mode() else 'full'}, {episodes} episodes of at most {max_steps} steps per seed")
# a Markdown table: its columns stay aligned however narrow the page
table = ["| seed | train episodes at goal | test episodes at goal | first test R | last test R | mean test R | "
         "RMS action (last test) | mean \\|π(s)\\| on grid | settled on doing nothing |",
         "| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- |"]
for r in rows:
    table.append(f"| {r['seed']} | {r['train_goals']}/{episodes} | {r['test_goals']}/{episodes} | "
                 f"{r['first_test']:.1f} | {r['last_test']:.2f} | {r['mean_test']:.2f} | {r['rms_last']:.3f} | "
                 f"{r['push']:.3f} | {'yes' if r['nothing'] else 'no'} |")
display(Markdown("\n".join(table)))
n_nothing = sum(r["nothing"] for r in rows)
n_goal = sum(r["train_goals"] + r["test_goals"] > 0 for r in rows)
print(f"\n{n_nothing} of {len(rows)} seeds settled on doing nothing; "
      f"{n_goal} of {len(rows)} reached the goal in any training or test episode.")

# %% [markdown]
# The figure shows the same story over time. On the left, each seed's test returns: on a symmetric-log
# axis, because the interesting values span $-100$ to $-0.01$. Look for two groups in the first episode —
# actors whose random initial weights push hard (return near $-90$: a cost of $0.1\,a^2$ for 999 steps at
# $|a| \approx 1$; in fast mode, with 300 steps, about $-30$) and actors that push little — and then for
# curves collapsing towards $0$, the
# return of doing nothing. A seed that found the goal would jump to about $+90$ (dashed line). On the
# right, the mean push $|\pi_\phi(s)|$ of each actor over the whole state grid drops to about $0.1$ or less.

# %% tags=["hide-input"] mystnb={"image": {"alt": "Baseline DDPG on Mountain Car: the test return of each seed against the training episode, and how hard the noise-free actor pushes, falling towards zero."}}
fig, (ax_ret, ax_push) = plt.subplots(1, 2, figsize=(12, 4))
for i, run in enumerate(runs):
    ep = np.arange(1, run.episodes + 1)
    ax_ret.plot(ep, run.records["test_return"], marker=".", lw=1, label=f"seed {run.config.seed}")
    ax_push.plot(ep, push_on_grid[i], marker=".", lw=1)
ax_ret.axhline(90, color="k", ls="--", lw=0.8, label="reaching the goal (≈ +90)")
ax_ret.axhline(0, color="k", lw=0.5)
ax_ret.set_yscale("symlog", linthresh=1.0)
ax_ret.set(xlabel="training episode", ylabel="test return (symlog)",
           title=f"Baseline DDPG on Mountain Car, {'fast' if fast_mode() else 'full'} budget")
ax_ret.legend(fontsize=7, ncol=3, loc="upper left")
ax_push.set(xlabel="training episode", ylabel="mean |π(s)| over a 20 × 20 state grid",
            title="How hard the noise-free actor pushes", ylim=(0, 1))
for ax in (ax_ret, ax_push):
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
plt.tight_layout()
plt.show()

# %% [markdown]
# ### What happened, and why
#
# The paper warns about exactly this (§V): in Mountain Car and Lunar Lander "the agent receives a negative
# reward according to the size of its action, and if it does not find a positive reward fast enough, the
# policy will converge into the agent's inactivity in the extreme case." Every transition the baseline has seen so far carries the reward $-0.1\,a^2$ and nothing else. The
# critic learns exactly that — actions cost, in every state — and its gradient with respect to the action
# points to $a = 0$; the actor follows (D2). The noise cannot rescue it: as the previous section showed,
# the OU push only shifts the car's resting point, and with the actor near $0$ the training episodes are
# almost exactly the noise-alone episodes, which reached the goal in none of our 50 tries. The agent is in a
# local optimum. The global one is far better: a policy that pushes with its velocity reaches the goal in
# about 100 steps and earns about $+90$ (exercise 1).
#
# How honest is this? The paragraph below is written by the cell from the table above and from the
# committed Mountain Car grid of chapter 14, so its numbers are those of the run you are reading.

# %%
from IPython.display import Markdown, display  # noqa: E402
from minimm.book import book_results  # noqa: E402
from minimm.run.records import load_experiment  # noqa: E402

rms = np.array([r["rms_last"] for r in rows])
near_below = int(sum(r["nothing"] and r["rms_last"] > 0.08 for r in rows))  # counted, just under the threshold
near_above = int(sum(not r["nothing"] and 0.1 <= r["rms_last"] < 0.12 for r in rows))  # not counted, just over
FULL_EPISODES = 30  # the full budget's episodes, whichever budget runs here
grid_runs = {kind: [r for r in load_experiment(book_results("mountaincar"))
               if r.config.agent == kind and r.episodes >= FULL_EPISODES] for kind in ("baseline", "gated")}


def reached_in(run, key: str) -> int:
    """1 if one of the run's first FULL_EPISODES episodes of `key` (train_length or test_length) ended at the goal."""
    return int(np.any(np.asarray(run.records[key][:FULL_EPISODES]) < EPISODE))


reached = {(kind, key): sum(reached_in(r, key) for r in grid_runs[kind])
           for kind in grid_runs for key in ("train_length", "test_length")}
text = (f"In this run ({'fast' if fast_mode() else 'full'} budget) **{n_nothing} of {len(rows)} seeds settled on "
        f"doing nothing, and {n_goal} of {len(rows)} reached the goal** in any of their {2 * episodes} episodes "
        f"({episodes} training, {episodes} test). The RMS action of the last test episodes lies between "
        f"{rms.min():.3f} and {rms.max():.3f}. "
        + (f"Near the threshold of 0.1 lie {near_below} of the seeds counted as doing nothing (between 0.08 and "
           f"0.1) and {near_above} of the others (between 0.1 and 0.12), so the count depends on where the "
           f"threshold is drawn. " if near_below + near_above else
           "No seed lies between 0.08 and 0.12, near the threshold of 0.1. ")
        + "The last test returns in the table are the same measure without a threshold.")
if all(grid_runs.values()):
    text += (f"\n\nThe committed Mountain Car grid of chapter 14 shows the start of its runs over the full budget's "
             f"{FULL_EPISODES} episodes: {reached['baseline', 'train_length']} of {len(grid_runs['baseline'])} baseline "
             f"runs and {reached['gated', 'train_length']} of {len(grid_runs['gated'])} gated runs reached the goal in a "
             f"training episode, with the noise, and "
             + (f"{reached['baseline', 'test_length']} and {reached['gated', 'test_length']}"
                if reached["baseline", "test_length"] + reached["gated", "test_length"] else "none")
             + " in a noise-free test episode. "
             + (f"Within {FULL_EPISODES} episodes the intrinsic reward has not yet taught the gated actor to reach "
                "the goal either" if reached["gated", "test_length"] == 0 else
                f"Within {FULL_EPISODES} episodes the intrinsic reward has taught few gated actors to reach the goal")
             + f", so this chapter's budget shows the trap every agent starts in; that is why the full budget is "
             f"{FULL_EPISODES} episodes.")
display(Markdown(text))

# %% [markdown]
# The paper's baseline averages **56.4** over 1,000 episodes (Table II), so its runs did escape, later. If a
# run scored about $0$ until episode $k$ and about $+90$ from then on, its mean would be $90(1 - k/1000)$; $56.4$ puts
# $k$ near 370 on average — more than ten times our budget. A 30-episode run **cannot** tell us how often,
# or how late, the baseline escapes: only that it starts in the do-nothing optimum and does not leave it
# quickly. The paper-scale runs come from `minimm replicate mountaincar`, not from this chapter.
#
# **What fast mode cannot show.** With 3 episodes of 300 steps, the tables and curves above show at most the
# first collapse of the actor (and, for some seeds, not even that: 900 updates may not be enough). The counts
# of "doing nothing" in fast mode say nothing about the baseline's long-run behaviour, and a 300-step episode
# is a third of the paper's, so its returns are not comparable to the paper's.
#
# The next chapters add the intrinsic reward $r^{\rm i}$ of (D1), which is exactly what the critic is
# missing here: a reason, other than the distant $+100$, to value states the agent has not been to.

# %% tags=["remove-input"]
if not fast_mode():
    # The full budget's finding, checked: most seeds do nothing within 30 episodes.
    assert n_nothing >= len(rows) // 2, f"only {n_nothing} of {len(rows)} seeds settled on doing nothing"
assert all(np.isfinite(r["last_test"]) for r in rows)

# %% [markdown]
# ```{admonition} Summary
# :class: tip
# - DDPG learns a deterministic actor $\pi_\phi$ and a critic $Q_\theta$. The critic regresses onto
#   $y = r + r^{\rm i} + \gamma(1-d)\,Q_{\theta'}(s', \pi_{\phi'}(s'))$ computed with slowly moving target
#   networks (D1, D3);
#   the actor follows the critic's slope $\nabla_a Q$ at its own action, through $\pi_\phi$ (D2): the
#   deterministic policy gradient. TD3 adds two critics, delayed actor updates and target smoothing
#   against the overestimation this invites.
# - One step: act with noise (unclipped), store the transition, then critic step, actor step on the critic
#   just updated, soft update with $\tau = 10^{-3}$. Every piece built here equals `minimm`'s.
# - The Mountain Car preset's Ornstein–Uhlenbeck noise ($\mu = 0.4$, from the authors' code) is a slow
#   drift around a steady push to the right. A constant push only moves the car's resting point, and the
#   noise changes sign far too slowly to swing the car: noise alone does not reach the flag.
# - Every reward the baseline sees says that acting costs, so its critic's slope points to $a = 0$ and
#   the actor follows: in the full budget most seeds settle on doing nothing within 30 episodes. That is
#   the local optimum the intrinsic rewards of chapters 6 to 8 are meant to break.
# ```

# %% [markdown]
# ## Exercises
#
# Each exercise gives you a function to complete: its body raises `NotImplementedError` until you write
# it. The solution cell after it is hidden in the book and removed from the student notebooks; the check
# cell below it calls your function by name and tests it against `minimm` or a known answer.
#
# ### Exercise 1: what the baseline is missing [2 points]
#
# Complete `energy_pumping(obs)`, the policy $a = \mathrm{sign}(v)$ for a batch of Mountain Car
# observations `[n, 2]` (push in the direction of motion; push right when $v = 0$), returning actions
# `[n, 1]`. The check runs it noise-free for 10 episodes on `make_population_env("mountaincar", ...)`. How
# many steps does it need to reach the goal, and what return does it earn? Compare with the return of doing
# nothing.

# %%
def energy_pumping(obs: np.ndarray) -> np.ndarray:
    """a = sign(v) for each row (position, velocity) of obs [n, 2], +1 where v = 0; actions [n, 1]."""
    raise NotImplementedError("Exercise 1: push in the direction of the velocity")


# %% tags=["solution", "hide-cell"]
def energy_pumping(obs: np.ndarray) -> np.ndarray:
    """a = sign(v) for each row (position, velocity) of obs [n, 2], +1 where v = 0; actions [n, 1]."""
    return np.where(obs[:, 1:] >= 0, 1.0, -1.0)


# %% tags=["check"]
probe = np.array([[-0.5, 0.01], [-0.5, -0.01], [0.2, 0.0]])
assert np.array_equal(energy_pumping(probe), [[1.0], [-1.0], [1.0]]), \
    "energy_pumping must return [[+1], [-1], [+1]] for velocities +0.01, -0.01 and 0"
cars = make_population_env("mountaincar", list(range(10)))
obs = np.stack([cars.reset(i) for i in range(10)])
returns, lengths = np.zeros(10), np.zeros(10, dtype=int)
running = np.ones(10, dtype=bool)
while running.any():
    idx = np.flatnonzero(running)
    next_obs, reward, terminated, truncated = cars.step(energy_pumping(obs[idx]), idx)
    returns[idx] += reward
    lengths[idx] += 1
    obs[idx] = next_obs
    running[idx[terminated | truncated]] = False
print("steps to the goal:", lengths, "\nreturns:", returns.round(1))
assert (lengths < 999).all() and returns.mean() > 80, "pumping energy reaches the goal in about 100 steps"

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# Every car reaches the flag in about 100 steps and earns $100 - 0.1\,T \approx 90$: the global optimum
# beats doing nothing (return 0) by far. The baseline never sees the $+100$, so its critic cannot know.
# :::

# %% [markdown]
# ### Exercise 2: how slow is a target network? [2 points]
#
# With $\tau = 10^{-3}$, after how many soft updates (D3) has a target network closed half of the gap to a
# *fixed* online network? Derive it, and complete `half_gap_updates(tau)`, the smallest number of updates
# after which at least half the gap is closed. The check counts the updates by looping
# `minimm.core.optim.soft_update`.

# %%
def half_gap_updates(tau: float) -> int:
    """Smallest n with (1 - tau)^n <= 1/2: soft updates to close half the gap to a fixed network."""
    raise NotImplementedError("Exercise 2: derive the number of soft updates that close half the gap")


# %% tags=["solution", "hide-cell"]
def half_gap_updates(tau: float) -> int:
    """Smallest n with (1 - tau)^n <= 1/2: soft updates to close half the gap to a fixed network."""
    return math.ceil(math.log(2) / -math.log(1 - tau))


# %% tags=["check"]
for rate in (TAU, 1e-2, 0.1):
    target, online = torch.zeros(1, 5, dtype=DTYPE), torch.ones(1, 5, dtype=DTYPE)
    counted = 0
    while target[0, 0] < 0.5:
        target = soft_update(target, online, rate, mask=everyone)
        counted += 1
    assert half_gap_updates(rate) == counted, f"τ = {rate}: half_gap_updates gives {half_gap_updates(rate)}, " \
                                              f"minimm.core.optim.soft_update needs {counted} updates"
print(f"τ = {TAU}: {half_gap_updates(TAU)} updates close half the gap")

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# Each update multiplies the gap $\theta - \theta'$ by $(1 - \tau)$, so after $n$ updates it is
# $(1 - \tau)^n$ of the original. Half the gap is closed when $(1-\tau)^n = 1/2$, that is
# $n = \ln 2 / (-\ln(1 - \tau)) \approx \ln 2/\tau \approx 693$ updates: about 0.7 episode of Mountain Car.
# The target the critic regresses onto thus lags the critic by hundreds of updates, which keeps (D1) from
# chasing its own tail.
# :::

# %% [markdown]
# ### Exercise 3: bootstrapping at the time limit [3 points]
#
# The authors' 2020 code sets $d = 1$ when the 999-step limit ends an episode, although the car's world goes
# on; the paper does not discuss the time limit, so this is the code's convention, not the paper's.
# Complete `bootstrapped_target(actor_t, critic_t, batch, terminated, gamma)`, the critic target that
# bootstraps at a time limit: it stops the bootstrap only where `terminated` is 1 (the goal), whatever
# `batch["done"]` says. The check compares it with `minimm.core.ddpg.critic_target` given the right `done`
# flags. By how much does the code's convention change $y$ on a truncated transition?

# %%
def bootstrapped_target(actor_t: Actor, critic_t: Critic, batch: dict[str, torch.Tensor],
                        terminated: torch.Tensor, gamma: float) -> torch.Tensor:
    """y = r + γ (1 - terminated) Q'(s', π'(s')): a time limit does not stop the bootstrap."""
    raise NotImplementedError("Exercise 3: the critic target that bootstraps at a time limit")


# %% tags=["solution", "hide-cell"]
def bootstrapped_target(actor_t: Actor, critic_t: Critic, batch: dict[str, torch.Tensor],
                        terminated: torch.Tensor, gamma: float) -> torch.Tensor:
    """y = r + γ (1 - terminated) Q'(s', π'(s')): a time limit does not stop the bootstrap."""
    with torch.no_grad():
        next_q = critic_t(batch["next_obs"], actor_t(batch["next_obs"]))
        return batch["reward"] + gamma * (1.0 - terminated) * next_q


# %% tags=["check"]
batch = mine_buffer.sample(64)
terminated_flag = torch.zeros(64, dtype=DTYPE)
terminated_flag[10:13] = 1.0  # pretend these reached the goal
truncated_flag = torch.zeros(64, dtype=DTYPE)
truncated_flag[:10] = 1.0     # and the time limit ended these
code_done = torch.maximum(terminated_flag, truncated_flag)
y_bootstrap = bootstrapped_target(actor_t, critic_t, {**batch, "done": code_done}, terminated_flag, GAMMA)
y_lib = minimm.core.ddpg.critic_target(nets0["actor_target"], nets0["critic_target"], a_spec, c_spec,
                                  {**{k: v[None] for k, v in batch.items()}, "done": terminated_flag[None]}, 0.0, GAMMA)[0]
torch.testing.assert_close(y_bootstrap, y_lib, rtol=0, atol=1e-14,
                           msg="bootstrapped_target differs from minimm.core.ddpg.critic_target with done = terminated")
y_code = critic_target(actor_t, critic_t, {**batch, "done": code_done}, GAMMA)
print("y (bootstrapped) - y (the code's convention) on the first truncated transitions:",
      (y_bootstrap[:3] - y_code[:3]).numpy().round(3))
### BEGIN HIDDEN TESTS
with torch.no_grad():
    next_q = critic_t(batch["next_obs"], actor_t(batch["next_obs"]))
torch.testing.assert_close(y_bootstrap[:10] - y_code[:10], GAMMA * next_q[:10])   # the lost bootstrap
torch.testing.assert_close(y_bootstrap[10:], y_code[10:])
### END HIDDEN TESTS

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# On a truncated transition the code's convention drops exactly $\gamma\,Q_{\theta'}(s', \pi_{\phi'}(s'))$
# from the target; everywhere else the two targets agree. In `minimm` the correct target is the option
# `preset(..., bootstrap_truncation=True)`.
# :::

# %% [markdown]
# ### Exercise 4: the deterministic policy gradient, by the chain rule [4 points]
#
# (D2) says the actor's gradient is $-\frac1B \sum_b \nabla_a Q(s_b, a)|_{a = \pi_\phi(s_b)}\,
# \nabla_\phi \pi_\phi(s_b)$. Complete `actor_gradient_chain_rule(actor, critic, states)`: compute the
# critic's slope $\nabla_a Q$ at the actor's actions *first*, as a plain tensor (detach the actions), and
# then push it back through the actor alone (`torch.autograd.grad` with `grad_outputs`). Return one
# gradient per actor parameter, in the order of `actor.parameters()`. The check compares your gradients
# with those that `backward()` puts into the actor when it differentiates the actor's loss in one go, as
# `DDPG.update` does.

# %%
def actor_gradient_chain_rule(actor: Actor, critic: Critic, states: torch.Tensor) -> list[torch.Tensor]:
    """∇_φ L_π of (D2) as (critic's slope at the actor's action) × (the actor's Jacobian), one per parameter."""
    raise NotImplementedError("Exercise 4: the actor's gradient through ∇_a Q and the actor alone")


# %% tags=["solution", "hide-cell"]
def actor_gradient_chain_rule(actor: Actor, critic: Critic, states: torch.Tensor) -> list[torch.Tensor]:
    """∇_φ L_π of (D2) as (critic's slope at the actor's action) × (the actor's Jacobian), one per parameter."""
    actions = actor(states)
    probe_actions = actions.detach().requires_grad_()
    slope, = torch.autograd.grad(critic(states, probe_actions).sum(), probe_actions)  # ∇_a Q, [B, action_dim]
    return list(torch.autograd.grad(actions, list(actor.parameters()), grad_outputs=-slope / len(states)))


# %% tags=["check"]
dpg_actor, dpg_critic = Actor(OBS_DIM, ACTION_DIM, HIDDEN), Critic(OBS_DIM, ACTION_DIM, HIDDEN)
load_from_minimm(dpg_actor, nets0["actor"], a_spec)
load_from_minimm(dpg_critic, nets0["critic"], c_spec)
dpg_states = mine_buffer.sample(64)["obs"]
mine_grads = actor_gradient_chain_rule(dpg_actor, dpg_critic, dpg_states)
dpg_actor.zero_grad()
(-dpg_critic(dpg_states, dpg_actor(dpg_states)).mean()).backward()  # the actor's loss (D2), in one go
assert len(mine_grads) == len(list(dpg_actor.parameters())), "one gradient per actor parameter"
for k, (mine, p) in enumerate(zip(mine_grads, dpg_actor.parameters())):
    torch.testing.assert_close(mine, p.grad, rtol=1e-10, atol=1e-15,
                               msg=f"parameter {k}: the chain rule differs from backward() on the actor's loss")
print("the chain rule through ∇_a Q equals the gradient of the actor's loss, for all",
      len(mine_grads), "parameter tensors")

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# The two computations are the same chain rule in a different order: `backward()` on
# $-\frac1B\sum_b Q(s_b, \pi_\phi(s_b))$ passes through the critic into the action and on into the actor;
# the exercise stops at the action, keeps $\nabla_a Q$, and passes it on. Splitting it shows what the
# actor learns from: only the slope of the critic at the actor's own actions. A critic that has seen
# nothing but action costs has a slope pointing to $a = 0$ in every state, and the actor follows.
# :::

# %% [markdown]
# ### Exercise 5 (project): no push, $\mu = 0$ [10 points]
#
# The Mountain Car preset's OU noise has mean $\mu = 0.4$, a number from the authors' code, not from the
# paper. **(a)** Complete `resting_point(push)`, the position where the car comes to rest under a constant
# force $f$ (where $0.0015 f = 0.0025\cos(3x)$, on the slope that leads to the flag); the check compares it with the
# noise-alone rollouts of the section on noise, for $\mu = 0.4$ and $\mu = 0$. **(b)** The open part:
# train the baseline and the gated agent with $\mu = 0$ beside the preset's $\mu = 0.4$, for example
# `minimm train mountaincar --agent baseline,gated --seeds 0-9 --episodes 100 --noise-mu 0 --out runs/mu0`
# and the same without `--noise-mu 0` into `runs/mu04` (each about a million agent-steps), or
# `preset("mountaincar", kind, seed=s, noise_mu=0.0)` with `Trainer`. Compare how far right the first ten
# training episodes reach, how many seeds reach the flag in a training episode and in which episode, and
# the test returns. Explain what changes with the resting point of (a) and the swing period of the section
# on noise: does the push help the agent find the flag, or only move where it rocks? Would you expect the
# paper's Table II to change?

# %%
def resting_point(push: float) -> float:
    """The x in [-π/6, 0] where 0.0015·push = 0.0025·cos(3x): engine and gravity balance (0 <= push <= 1)."""
    raise NotImplementedError("Exercise 5a: where a constant push leaves the car at rest")


# %% tags=["solution", "hide-cell"]
def resting_point(push: float) -> float:
    """The x in [-π/6, 0] where 0.0015·push = 0.0025·cos(3x): engine and gravity balance (0 <= push <= 1)."""
    return -math.acos(0.0015 * push / 0.0025) / 3


# %% tags=["check"]
assert abs(resting_point(0.0) + math.pi / 6) < 1e-12, "with no push the car rests on the valley floor, x = -π/6"
for push in (0.2, 0.4, 0.9):
    x = resting_point(push)
    assert abs(0.0015 * push - 0.0025 * math.cos(3 * x)) < 1e-12 and -math.pi / 6 < x < 0, \
        f"resting_point({push}) = {x}: engine and gravity must balance there, between the floor and x = 0"
for name, push in (("OU, μ = 0.4 (Mountain Car preset)", 0.4), ("OU, μ = 0", 0.0)):
    measured = np.nanmean(rollouts[name][0][-300:])
    assert abs(measured - resting_point(push)) < 0.05, \
        f"{name}: the cars rock around {measured:+.3f}, resting_point({push}) = {resting_point(push):+.3f}"
    print(f"{name}: resting point {resting_point(push):+.3f}, mean position of the noise-driven cars {measured:+.3f}")

# %% [markdown]
# ## Quiz
#
# Questions to answer without running code (the answers are in the instructor's edition).
#
# 1. Write DDPG's critic target (D1). What are the target networks for?
# 2. What does the actor follow in (D2)?
# 3. Name TD3's three changes to DDPG.
# 4. Why does the baseline settle on doing nothing on Mountain Car, and why does the preset's
#    Ornstein–Uhlenbeck noise not rescue it?

# %% [markdown] tags=["quiz-answers"]
# :::{admonition} Answers
# :class: dropdown
#
# 1. $y = r + r^{\rm i} + \gamma(1-d)\,Q_{\theta'}(s', \pi_{\phi'}(s'))$. The target networks are slowly
#    moving copies (soft update with $\tau = 10^{-3}$), so the regression target does not move with every step
#    of the critic.
# 2. The critic's slope $\nabla_a Q_\theta(s, a)$ at its own action $a = \pi_\phi(s)$, taken through
#    $\pi_\phi$ by the chain rule: the deterministic policy gradient.
# 3. Two critics (the target takes the smaller), delayed actor updates, and smoothing noise on the target
#    action.
# 4. Every reward it sees says that acting costs, so the critic's slope points to $a = 0$ and the actor
#    follows. The noise ($\mu = 0.4$) is a slow drift around a steady push: it moves the car's resting point
#    but changes sign far too slowly to swing the car to the flag.
# :::
