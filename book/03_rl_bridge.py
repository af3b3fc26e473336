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
# # 3. The RL bridge: from values to DDPG's target
#
# Chapter 1 defined a Markov decision process, the return and a policy. Chapter 5 trains a critic by
# regressing it onto
#
# $$y = r + \gamma\,(1 - d)\,Q_{\theta'}\big(s', \pi_{\phi'}(s')\big), \tag{D1}$$
#
# and this chapter derives that target from the definitions, one step at a time: the value of a policy,
# the two Bellman equations, the two sample-based rules that solve them (TD(0) and Q-learning), and
# the three changes that turn Q-learning's target into DDPG's. Everything runs on a gridworld small enough
# to solve exactly, so each learning rule can be checked against the true answer; chapter 4 explores the
# same world with the paper's intrinsic rewards. The material is the core of Sutton and Barto's
# chapters 3–6 {cite:p}`sutton2018`, which a reader who wants the longer story should read.
#
# **Learning objectives.** After this chapter you can
#
# - define $V^\pi$ and $Q^\pi$ and compute them for a small world by solving a linear system;
# - derive the Bellman expectation equation from the recursion of the return, and the Bellman
#   optimality equation from it, and solve the second by value iteration;
# - write TD(0) and Q-learning as sampled versions of the two equations, and say which of them learns
#   about a policy other than the one it follows;
# - say what the factor $(1 - d)$ does and when a step is terminal;
# - explain the three changes from Q-learning's target to DDPG's: a critic network, target networks with
#   a replay buffer, and an actor that stands in for the maximum over a continuum of actions.

# %% tags=["hide-input"]
import time

import matplotlib.pyplot as plt
from matplotlib.colors import LogNorm
import numpy as np
import torch

import minimm.core.ddpg
from minimm import toy
from minimm.book import budget, fast_mode
from minimm.core.networks import actor_spec, critic_spec, init_mlp, mlp_forward
from minimm.figures import use_column_figures

use_column_figures()  # every figure at the column's width, its text at least 9 pt

torch.set_num_threads(1)  # tiny networks: a second thread only costs synchronisation
print("fast mode:", "on (MINIMM_FAST=1): fewer learning episodes" if fast_mode() else "off: the budgets below")

# %% [markdown]
# ## 3.1 The world
#
# A grid of four rooms joined by four doorways. The agent starts in the top-left corner (S); arriving at
# the bottom-right corner (G) pays a reward of 1 and ends the episode; every other step pays 0. Five
# actions: up, right, down, left and stay; a move into a wall or off the grid stays put. With a discount
# $\gamma < 1$ the best an agent can do is to reach G on the shortest path. The state is the cell, and
# the dynamics are deterministic: action $a$ in cell $s$ always leads to the same cell.

# %% mystnb={"image": {"alt": "The four-rooms gridworld, with the start cell S and the goal cell G."}}
world = toy.make_world("rooms")
corridor = toy.make_world("corridor")
GAMMA = 0.9


def draw_world(ax, w: toy.GridWorld, values: np.ndarray | None = None, title: str = "",
               log: bool = False, arrows: np.ndarray | None = None) -> None:
    """The grid with walls in black, S and G marked; ``values`` per cell as colours (walls masked)."""
    shape = (w.height, w.width)
    if values is None:
        ax.imshow(np.where(w.free, 0.92, 0.0).reshape(shape), cmap="gray", vmin=0, vmax=1)
    else:
        shown = np.ma.masked_where(~w.free | (np.arange(w.n_states) == w.goal), values).reshape(shape)
        norm = LogNorm(vmin=max(shown.min(), 1e-12), vmax=shown.max()) if log else None
        image = ax.imshow(shown, cmap="viridis", norm=norm)
        ax.figure.colorbar(image, ax=ax, shrink=0.8)
        ax.imshow(np.ma.masked_where(w.free, np.zeros(w.n_states)).reshape(shape), cmap="gray", vmin=0, vmax=1)
    for cell, mark in ((w.start, "S"), (w.goal, "G"), (w.tv, "T")):
        if cell >= 0:
            row, col = w.coords(cell)
            ax.text(col, row, mark, ha="center", va="center", fontsize=11, weight="bold", color="C3")
    if arrows is not None:  # one action per cell
        rows, cols = w.coords(np.arange(w.n_states))
        moves = np.array(toy.ACTIONS)[arrows]
        keep = w.free & (np.arange(w.n_states) != w.goal) & (moves != 0).any(axis=1)
        ax.quiver(cols[keep], rows[keep], moves[keep, 1], -moves[keep, 0], scale=30, width=0.004, color="w")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=9)


fig, ax = plt.subplots(figsize=(3.2, 3.2))
draw_world(ax, world, title="the four rooms: start S, goal G")
plt.show()

# %% [markdown]
# A finite MDP is three arrays: $P[s, a, s']$, the probability of landing in $s'$ after action $a$ in $s$;
# $r(s, a)$ (the array `R`), the expected reward of that step; and $d[s, a]$, whether the step ends the episode. We build
# them from the map by hand and compare with `minimm.toy.transition_model`. The goal is terminal: no
# transition leaves it, so every value there is 0 (the walls are not states at all and get zero rows too).

# %%
def mdp_by_hand(w: toy.GridWorld) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """P, R, done of the grid, read off the layout."""
    n = w.n_states
    p, r, done = np.zeros((n, 5, n)), np.zeros((n, 5)), np.zeros((n, 5), dtype=bool)
    for s in range(n):
        row, col = divmod(s, w.width)
        if w.layout[row][col] in "#G":       # a wall is no state, and the goal ends the episode
            continue
        for a, (dr, dc) in enumerate(toy.ACTIONS):
            r2, c2 = row + dr, col + dc
            blocked = not (0 <= r2 < w.height and 0 <= c2 < w.width) or w.layout[r2][c2] == "#"
            s2 = s if blocked else r2 * w.width + c2
            p[s, a, s2] = 1.0
            done[s, a] = w.layout[s2 // w.width][s2 % w.width] == "G"
            r[s, a] = float(done[s, a])      # 1 for arriving at the goal, else 0
    return p, r, done


P, R, DONE = mdp_by_hand(world)
for mine, library in zip((P, R, DONE), toy.transition_model(world)):
    np.testing.assert_array_equal(mine, library)
print(f"P {P.shape}, R {R.shape}, done {DONE.shape}: equal to minimm.toy.transition_model; "
      f"{int(DONE.sum())} (state, action) pairs reach the goal")

# %% [markdown]
# ## 3.2 The value of a policy
#
# A policy $\pi(a \mid s)$ gives each action's probability in each state. Its **state value** is the
# expected return from $s$ on,
#
# $$V^\pi(s) = \mathbb E_\pi\big[R_t \mid s_t = s\big], \qquad R_t = \sum_{k \ge 0} \gamma^k r_{t+k},$$
#
# and its **action value** is the same with the first action fixed, then $\pi$:
#
# $$Q^\pi(s, a) = \mathbb E_\pi\big[R_t \mid s_t = s, a_t = a\big], \qquad
#   V^\pi(s) = \sum_a \pi(a \mid s)\, Q^\pi(s, a).$$
#
# On the corridor `S...G` (five cells) the policy "always right" reaches the goal from cell $s$ in
# $4 - s$ steps and is paid 1 on the last of them, so $V(s) = \gamma^{3 - s}$: $\gamma^3, \gamma^2,
# \gamma, 1$ and 0 at the goal. One roll-out per cell computes it, since nothing is random.

# %%
def rollout_return(w: toy.GridWorld, s: int, action: int, gamma: float, limit: int = 1000) -> float:
    """The discounted return of repeating one action from cell s until the goal (or the limit)."""
    p, r, done = toy.transition_model(w)
    ret, discount = 0.0, 1.0
    for _ in range(limit):
        if s == w.goal:
            break
        ret += discount * r[s, action]
        discount *= gamma
        s = int(w.next_cell[s, action])
    return ret


RIGHT = toy.ACTION_NAMES.index("right")
by_rollout = np.array([rollout_return(corridor, s, RIGHT, GAMMA) for s in range(5)])
np.testing.assert_allclose(by_rollout, [GAMMA**3, GAMMA**2, GAMMA, 1.0, 0.0], rtol=1e-14)
print("corridor, always right: V =", by_rollout.round(4))

# %% [markdown]
# ## 3.3 The Bellman expectation equation
#
# The return has a recursion, $R_t = r_t + \gamma R_{t+1}$: what you get from now on is this step's
# reward plus, discounted, what you get from the next state on. Take the expectation under $\pi$, given
# $s_t = s$; the next state's expected return is its value, unless the step ended the episode:
#
# $$V^\pi(s) = \sum_a \pi(a \mid s)\Big[r(s, a) + \gamma\,\big(1 - d(s, a)\big) \sum_{s'} P(s' \mid s, a)\,
#   V^\pi(s')\Big]. \tag{B1}$$
#
# (With the goal's value 0, the factor $1 - d$ changes nothing here; it matters when the values come from
# a table or a network that knows nothing of terminal states, as in TD(0) and DDPG below.) For a finite
# world (B1) is a linear system: with $r_\pi(s) = \sum_a \pi(a|s) r(s, a)$ and $P_\pi(s, s') = \sum_a
# \pi(a|s) P(s'|s,a)$,
#
# $$V^\pi = r_\pi + \gamma P_\pi V^\pi \quad\Longleftrightarrow\quad (I - \gamma P_\pi)\,V^\pi = r_\pi,$$
#
# which has one solution for $\gamma < 1$. For the uniformly random policy:

# %%
pi_uniform = np.full((world.n_states, 5), 0.2)
r_pi = (pi_uniform * R).sum(axis=1)
P_pi = np.einsum("sa,sat->st", pi_uniform, P)
v_uniform = np.linalg.solve(np.eye(world.n_states) - GAMMA * P_pi, r_pi)

np.testing.assert_allclose(v_uniform, toy.policy_evaluation(world, pi_uniform, GAMMA), rtol=1e-12, atol=1e-15)
np.testing.assert_allclose(v_uniform, r_pi + GAMMA * P_pi @ v_uniform, atol=1e-14)  # it solves (B1)
assert world.next_cell[v_uniform.argmax()].tolist().count(world.goal) == 1, "the largest value is next to the goal"
q_uniform = R + GAMMA * P @ v_uniform                                             # Q^π from V^π
np.testing.assert_allclose((pi_uniform * q_uniform).sum(axis=1), v_uniform, atol=1e-14)
print(f"random policy: V(S) = {v_uniform[world.start]:.2e}, largest V = {v_uniform.max():.3f} "
      "(next to the goal); equal to minimm.toy.policy_evaluation")

# %% [markdown]
# The same equation can be solved without a matrix inverse: start from $V_0 = 0$ and apply the right-hand
# side again and again, $V_{k+1} = r_\pi + \gamma P_\pi V_k$ (iterative policy evaluation). Each sweep
# shrinks the largest error by at least the factor $\gamma$, since $\|V_{k+1} - V^\pi\|_\infty = \gamma
# \|P_\pi (V_k - V^\pi)\|_\infty \le \gamma \|V_k - V^\pi\|_\infty$ (each row of $P_\pi$ sums to 1 or 0).

# %%
v_k, gaps = np.zeros(world.n_states), []
for _ in range(60):
    v_k = r_pi + GAMMA * P_pi @ v_k
    gaps.append(np.abs(v_k - v_uniform).max())
gaps = np.array(gaps)
assert (gaps[1:] <= GAMMA * gaps[:-1] + 1e-15).all(), "each sweep shrinks the error by the factor γ"
print(f"largest error after 1, 10, 60 sweeps: {gaps[0]:.1e}, {gaps[9]:.1e}, {gaps[59]:.1e}")

# %% [markdown]
# ## 3.4 The Bellman optimality equation
#
# A policy is better than another if its value is at least as large in every state. The optimal values
# $V^*(s) = \max_\pi V^\pi(s)$ and $Q^*(s, a) = \max_\pi Q^\pi(s, a)$ satisfy (B1) for the policy that
# picks the best action, so the average over $\pi$ becomes a maximum:
#
# $$Q^*(s, a) = r(s, a) + \gamma\,\big(1 - d(s, a)\big) \sum_{s'} P(s' \mid s, a)\, \max_{a'} Q^*(s', a'),
#   \qquad V^*(s) = \max_a Q^*(s, a). \tag{B2}$$
#
# The maximum makes (B2) non-linear, but the same fixed-point iteration solves it (**value iteration**),
# again shrinking the error by $\gamma$ per sweep. Acting greedily on $Q^*$, $\pi^*(s) = \arg\max_a
# Q^*(s, a)$, is optimal. On the rooms the shortest path from S to G has 20 steps (the Manhattan distance:
# 10 down and 10 right, through two doorways), so $V^*(S) = \gamma^{19}$.

# %% mystnb={"image": {"alt": "Two maps of the four rooms: the random policy's values V^pi on a log colour scale, and the optimal values V* with the greedy action as arrows."}}
q_star = np.zeros((world.n_states, 5))
for sweep in range(1, 10_000):
    q_next = R + GAMMA * (1.0 - DONE) * (P @ q_star.max(axis=1))
    if np.abs(q_next - q_star).max() <= 1e-12:
        break
    q_star = q_next
q_star = q_next
v_star = q_star.max(axis=1)

q_lib, sweeps_lib = toy.value_iteration(world, GAMMA)
np.testing.assert_allclose(q_star, q_lib, atol=1e-12)
assert sweep == sweeps_lib
assert abs(v_star[world.start] - GAMMA**19) < 1e-12, "20 steps to the goal: V*(S) = γ^19"
pi_star = toy.greedy_policy(q_star)
np.testing.assert_allclose(toy.policy_evaluation(world, pi_star, GAMMA), v_star, atol=1e-10)
assert (v_star >= v_uniform - 1e-12).all(), "no policy beats the optimal one anywhere"
print(f"value iteration: {sweep} sweeps; V*(S) = γ^19 = {v_star[world.start]:.4f} against "
      f"{v_uniform[world.start]:.1e} for the random policy")

fig, axes = plt.subplots(1, 2, figsize=(7.5, 3.2))
draw_world(axes[0], world, v_uniform, r"$V^\pi$, random policy (log scale)", log=True)
draw_world(axes[1], world, v_star, r"$V^*$ and the greedy action", arrows=q_star.argmax(axis=1))
plt.tight_layout()
plt.show()

# %% [markdown]
# **What to look at.** The random policy's value (left, a log scale) falls by orders of magnitude per
# room away from the goal: a random walk rarely finds G from S. The optimal value (right) falls by the
# factor $\gamma$ per step of the shortest path, and the arrows, the greedy actions on $Q^*$, follow
# such a path from every cell.

# %% [markdown]
# ## 3.5 TD(0): the expectation equation from samples
#
# Everything so far used $P$ and $R$. An agent does not have them; it has transitions $(s, a, r, s', d)$
# as it acts. **TD(0)** replaces the expectation in (B1) by the one sample it just saw, and moves its
# estimate a step $\alpha$ towards it:
#
# $$V(s) \leftarrow V(s) + \alpha\,\big[\underbrace{r + \gamma (1 - d) V(s')}_{\text{TD target}} - V(s)\big].$$
#
# The TD target is a sample of (B1)'s right-hand side, with the current estimate $V(s')$ in place of the
# true $V^\pi(s')$ (*bootstrapping*). Here $(1 - d)$ is needed: the table holds some value at the goal
# only if a learning rule put it there, and the factor makes sure nothing is bootstrapped from a
# terminal state. With a small enough $\alpha$, TD(0) approaches $V^\pi$; a constant $\alpha$ leaves a
# noise floor that shrinks with $\alpha$. We run it on the corridor for the random policy, each episode
# from a random cell, and record the error against the exact $V^\pi$ after every episode.

# %% mystnb={"image": {"alt": "TD(0) on the corridor under a random policy: the root-mean-square error of the value estimates against the episode, for step sizes 0.2 and 0.02."}}
TD_EPISODES = budget(full=2000, fast=1000)


def td0_by_hand(w: toy.GridWorld, policy: np.ndarray, gamma: float, episodes: int, alpha: float,
                seed: int, exact: np.ndarray, episode_length: int = 100) -> tuple[np.ndarray, np.ndarray]:
    """TD(0) from V = 0, random starts; returns V and the RMS error to `exact` after each episode."""
    p, r, done = toy.transition_model(w)
    starts = np.flatnonzero(w.free & (np.arange(w.n_states) != w.goal))
    acting = starts  # the states whose error we measure
    rng = np.random.default_rng(seed)
    v, rms = np.zeros(w.n_states), np.empty(episodes)
    for episode in range(episodes):
        s = int(starts[rng.integers(len(starts))])
        for _ in range(episode_length):
            a = int(rng.choice(w.n_actions, p=policy[s]))
            s2 = int(w.next_cell[s, a])
            v[s] += alpha * (r[s, a] + gamma * (1.0 - done[s, a]) * v[s2] - v[s])
            if done[s, a]:
                break
            s = s2
        rms[episode] = np.sqrt(((v - exact)[acting] ** 2).mean())
    return v, rms


pi_corridor = toy.uniform_policy(corridor)
v_corridor = toy.policy_evaluation(corridor, pi_corridor, GAMMA)
curves = {}
started = time.perf_counter()
for alpha in (0.2, 0.02):
    v_td, curves[alpha] = td0_by_hand(corridor, pi_corridor, GAMMA, TD_EPISODES, alpha, seed=0, exact=v_corridor)
    np.testing.assert_array_equal(v_td, toy.td0(corridor, pi_corridor, GAMMA, TD_EPISODES, alpha, seed=0))
print(f"TD(0) by hand equals minimm.toy.td0 (same seed); {TD_EPISODES} episodes for two step sizes in "
      f"{time.perf_counter() - started:.1f} s")
late = slice(TD_EPISODES // 2, None)
print("RMS error over the last half of the episodes: "
      + ", ".join(f"α = {a}: {curves[a][late].mean():.4f}" for a in curves))
assert curves[0.02][late].mean() < curves[0.2][late].mean(), "the smaller step leaves the smaller noise floor"

fig, ax = plt.subplots(figsize=(6, 3))
for alpha, rms in curves.items():
    ax.plot(np.arange(1, TD_EPISODES + 1), rms, label=f"α = {alpha}")
ax.set_xscale("log")
ax.set_yscale("log")
ax.set_xlabel("episode")
ax.set_ylabel(r"RMS error of $V$ against $V^\pi$")
ax.set_title("TD(0) on the corridor, random policy")
ax.legend()
plt.show()

# %% [markdown]
# **What to look at.** The large step learns fast and then jitters at a high floor: every sample moves
# the estimate by a fifth of its TD error. The small step starts slowly and ends lower. Chapter 5's
# critic has the same trade-off in its learning rate.

# %% [markdown]
# ## 3.6 Q-learning: the optimality equation from samples
#
# Sampling (B2) instead of (B1) gives **Q-learning** {cite:p}`watkins1992`:
#
# $$Q(s, a) \leftarrow Q(s, a) + \alpha\,\big[y - Q(s, a)\big], \qquad
#   y = r + \gamma\,(1 - d) \max_{a'} Q(s', a'). \tag{QL}$$
#
# The target does not depend on the action the agent takes next: it asks what the *best* next action is
# worth. So Q-learning learns $Q^*$ while it behaves otherwise — here $\varepsilon$-greedy, a random
# action with probability $\varepsilon = 0.3$ and otherwise the greedy one (ties broken at random, so that
# a table of zeros walks at random). It is **off-policy**, and that is
# what allows a replay buffer: transitions from any old behaviour are valid data for (QL). TD(0), which
# learns the value of the policy that produced the data, is on-policy.

# %% mystnb={"image": {"alt": "Q-learning on the four rooms: the share of cells where the greedy policy is optimal against the episode."}}
QL_EPISODES = budget(full=3000, fast=1000)


def q_learning_by_hand(w: toy.GridWorld, gamma: float, episodes: int, alpha: float = 0.5,
                       epsilon: float = 0.1, seed: int = 0, episode_length: int = 100,
                       every: int = 100) -> tuple[np.ndarray, list[tuple[int, float]]]:
    """Q-learning from Q = 0 with random starts; also the greedy policy's share of optimal states, every `every` episodes."""
    p, r, done = toy.transition_model(w)
    starts = np.flatnonzero(w.free & (np.arange(w.n_states) != w.goal))
    rng = np.random.default_rng(seed)
    q, progress = np.zeros((w.n_states, w.n_actions)), []
    for episode in range(1, episodes + 1):
        s = int(starts[rng.integers(len(starts))])
        for _ in range(episode_length):
            if rng.random() < epsilon:
                a = int(rng.integers(w.n_actions))
            else:                                                   # a random one of the best actions
                best = np.flatnonzero(q[s] == q[s].max())
                a = int(best[rng.integers(len(best))])
            s2 = int(w.next_cell[s, a])
            y = r[s, a] + gamma * (1.0 - done[s, a]) * q[s2].max()     # (QL)
            q[s, a] += alpha * (y - q[s, a])
            if done[s, a]:
                break
            s = s2
        if episode % every == 0:
            v_greedy = toy.policy_evaluation(w, toy.greedy_policy(q), gamma)
            progress.append((episode, float((v_greedy[starts] >= v_star[starts] - 1e-9).mean())))
    return q, progress


started = time.perf_counter()
EPSILON = 0.3
q_learned, progress = q_learning_by_hand(world, GAMMA, QL_EPISODES, epsilon=EPSILON)
np.testing.assert_array_equal(q_learned, toy.q_learning(world, GAMMA, QL_EPISODES, epsilon=EPSILON))
optimal_share = progress[-1][1]
print(f"Q-learning by hand equals minimm.toy.q_learning; {QL_EPISODES} episodes in "
      f"{time.perf_counter() - started:.1f} s; its greedy policy is optimal from {optimal_share:.0%} of the cells")
assert progress[-1][1] > progress[0][1], "the greedy policy improves as Q-learning goes on"

fig, ax = plt.subplots(figsize=(6, 3))
ax.plot(*zip(*progress), marker=".")
ax.set_xlabel("episode")
ax.set_ylabel("share of cells where\nthe greedy policy is optimal")
ax.set_ylim(0, 1.02)
ax.set_title(r"Q-learning on the rooms ($\varepsilon = 0.3$, $\alpha = 0.5$)")
plt.show()

# %% [markdown]
# **What to look at.** The share rises as (QL) carries the goal's reward back, one step per update,
# along the paths the agent happens to take: the reward is found only by steps that reach G, and far from
# the goal an $\varepsilon$-greedy agent finds G only by luck; this is the sparse-reward problem that the
# paper's intrinsic rewards address, and chapter 4 measures how well each of them explores this world.

# %% [markdown]
# ## 3.7 From Q-learning to DDPG's target
#
# Three changes turn (QL) into DDPG's critic target (D1).
#
# 1. **A critic network.** Mountain Car's state is continuous, so no table can hold $Q$. A network
#    $Q_\theta(s, a)$ takes its place, and the update becomes a regression: minimise $(Q_\theta(s, a) -
#    y)^2$ with $y$ held fixed (a *semi-gradient*: no gradient flows through the target).
# 2. **Target networks and a replay buffer.** A network's update moves its values everywhere, the target
#    included, and consecutive transitions are strongly correlated. DDPG computes $y$ with slowly moving
#    copies $Q_{\theta'}, \pi_{\phi'}$ (chapter 5's D3) and trains on random minibatches of old
#    transitions; being off-policy, as Q-learning is, is what makes old transitions valid data.
# 3. **An actor in place of the maximum.** With a continuous action, $\max_{a'} Q(s', a')$ is an
#    optimisation problem at every step. DDPG learns a deterministic policy $\pi_\phi(s)$, the **actor**,
#    trained to climb $Q_\theta$ (D2), and uses it as the argmax: $\max_{a'} Q_{\theta'}(s', a') \approx
#    Q_{\theta'}(s', \pi_{\phi'}(s'))$. (Lillicrap et al. write the actor $\mu$; this book keeps $\mu$ for
#    the noise's mean.)
#
# Together: $y = r + \gamma (1 - d)\, Q_{\theta'}(s', \pi_{\phi'}(s'))$, (D1). Where the actor is the
# exact argmax of the critic, this *is* Q-learning's target. We check that on the table: a "greedy actor"
# that returns $\arg\max_a Q(s', a)$ turns DDPG's form of the target into (QL).

# %%
rng = np.random.default_rng(5)
batch_s = rng.choice(np.flatnonzero(world.free & (np.arange(world.n_states) != world.goal)), size=64)
batch_a = rng.integers(0, 5, size=64)
batch_s[:4], batch_a[:4] = world.cell(10, 9), RIGHT       # four steps that arrive at the goal: d = 1
batch_s2, batch_r, batch_d = world.next_cell[batch_s, batch_a], R[batch_s, batch_a], DONE[batch_s, batch_a]
q_target_table = q_learned                                 # Q' of the table: the learned one


def greedy_actor(q_table: np.ndarray, states: np.ndarray) -> np.ndarray:
    """π'(s): the action the table rates highest."""
    return q_table[states].argmax(axis=1)


y_ddpg_form = batch_r + GAMMA * (1.0 - batch_d) * q_target_table[batch_s2, greedy_actor(q_target_table, batch_s2)]
y_q_learning = toy.q_learning_target(batch_r, batch_d, q_target_table[batch_s2], GAMMA)
np.testing.assert_array_equal(y_ddpg_form, y_q_learning)
assert (y_ddpg_form[:4] == 1.0).all(), "a terminal step's target is its reward alone"
print("with a greedy actor, y = r + γ(1-d) Q'(s', π'(s')) is Q-learning's target on all 64 transitions")

# %% [markdown]
# And the same formula is what `minimm`'s DDPG computes. We give it a small actor and critic (untrained,
# random weights) over the grid's coordinates, with a one-dimensional action in $[-1, 1]$, and compare
# the target built from the formula with `minimm.core.ddpg.critic_target`. An untrained actor is far from the
# critic's argmax; a grid search over actions shows by how much, the gap that the actor's training (D2)
# exists to close.

# %%
DTYPE = torch.float64
a_spec, c_spec = actor_spec(2, 1, (16, 16)), critic_spec(2, 1, (16, 16))
actor_t = init_mlp(a_spec, [np.random.default_rng(1)], DTYPE)    # the target actor π_φ'
critic_t = init_mlp(c_spec, [np.random.default_rng(2)], DTYPE)   # the target critic Q_θ'
rows, cols = world.coords(batch_s2)
next_obs = torch.tensor(np.stack([rows, cols], axis=1) / 10.0, dtype=DTYPE)[None]   # [P=1, B, 2]
batch = {"reward": torch.tensor(batch_r, dtype=DTYPE)[None], "done": torch.tensor(batch_d, dtype=DTYPE)[None],
         "next_obs": next_obs}

with torch.no_grad():
    next_action = mlp_forward(actor_t, a_spec, next_obs)                           # π_φ'(s')
    y_formula = batch["reward"] + GAMMA * (1.0 - batch["done"]) * minimm.core.ddpg.q_value(critic_t, c_spec, next_obs, next_action)
    y_library = minimm.core.ddpg.critic_target(actor_t, critic_t, a_spec, c_spec, batch, 0.0, GAMMA)
    actions = torch.linspace(-1, 1, 201, dtype=DTYPE)
    q_grid = torch.stack([minimm.core.ddpg.q_value(critic_t, c_spec, next_obs, a.expand(1, 64, 1)) for a in actions])
torch.testing.assert_close(y_formula, y_library, rtol=0, atol=1e-15)
gap = (q_grid.max(dim=0).values - minimm.core.ddpg.q_value(critic_t, c_spec, next_obs, next_action)).squeeze(0)
print(f"(D1) by the formula equals minimm.core.ddpg.critic_target; the untrained actor's action is worth "
      f"{gap.mean().item():.1e} less than the best of 201 actions, on average over the batch")

# %% [markdown]
# ```{admonition} Summary
# :class: tip
# - $V^\pi(s)$ and $Q^\pi(s, a)$ are expected returns; the recursion $R_t = r_t + \gamma R_{t+1}$ gives
#   the Bellman expectation equation (B1), a linear system for a finite world.
# - The best values satisfy the Bellman optimality equation (B2), with a maximum in place of the
#   average over the policy; value iteration solves it, and the greedy policy on $Q^*$ is optimal.
# - TD(0) and Q-learning are (B1) and (B2) with the expectation replaced by one sampled transition and a
#   step $\alpha$; $(1 - d)$ stops the bootstrap at a terminal step. Q-learning is off-policy.
# - DDPG's target (D1) is Q-learning's with a critic network, target networks and replay, and an actor
#   in place of the maximum over actions; with an exact argmax actor the two targets are equal.
# - On the rooms, Q-learning's greedy policy becomes optimal from more and more cells as the goal's
#   reward is carried back; where the agent finds that reward depends on how it explores, the question
#   chapter 4 takes up.
# ```
#
# ## Exercises
#
# Each exercise gives you a function to complete: its body raises `NotImplementedError` until you write
# it. The solution cell after it is hidden in the book and removed from the student notebooks; the check
# cell below it calls your function by name and tests it against `minimm` or a known answer.

# %% [markdown]
# ### Exercise 1: evaluation by sweeps [3 points]
#
# Complete `evaluate_by_sweeps(p, r, policy, gamma, sweeps)`: iterative policy evaluation from $V_0 = 0$,
# `sweeps` applications of $V \leftarrow r_\pi + \gamma P_\pi V$. The check compares it with the exact
# solution and with the bound $\|V_k - V^\pi\|_\infty \le \gamma^k \|V^\pi\|_\infty$. Why does that
# bound hold when you start from zero?

# %%
def evaluate_by_sweeps(p: np.ndarray, r: np.ndarray, policy: np.ndarray, gamma: float, sweeps: int) -> np.ndarray:
    """V after `sweeps` sweeps of V <- r_pi + gamma P_pi V from V = 0; shape [n_states]."""
    raise NotImplementedError("Exercise 1: iterate the Bellman expectation equation")


# %% tags=["solution", "hide-cell"]
def evaluate_by_sweeps(p: np.ndarray, r: np.ndarray, policy: np.ndarray, gamma: float, sweeps: int) -> np.ndarray:
    """V after `sweeps` sweeps of V <- r_pi + gamma P_pi V from V = 0; shape [n_states]."""
    r_pi = (policy * r).sum(axis=1)
    p_pi = np.einsum("sa,sat->st", policy, p)
    v = np.zeros(len(r_pi))
    for _ in range(sweeps):
        v = r_pi + gamma * p_pi @ v
    return v


# %% tags=["check"]
p_c, r_c, _ = toy.transition_model(corridor)
exact_c = toy.policy_evaluation(corridor, pi_corridor, GAMMA)
one = evaluate_by_sweeps(p_c, r_c, pi_corridor, GAMMA, 1)
assert one.shape == (5,), f"one value per state, got shape {one.shape}"
np.testing.assert_allclose(one, (pi_corridor * r_c).sum(axis=1), err_msg="one sweep from V = 0 gives r_π")
for k in (2, 5, 20):
    error = np.abs(evaluate_by_sweeps(p_c, r_c, pi_corridor, GAMMA, k) - exact_c).max()
    assert error <= GAMMA**k * np.abs(exact_c).max() + 1e-15, f"after {k} sweeps the error {error:.2e} breaks the bound"
np.testing.assert_allclose(evaluate_by_sweeps(P, R, pi_uniform, GAMMA, 400), v_uniform, atol=1e-13)
print("evaluate_by_sweeps passes")

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# $V_k - V^\pi = \gamma P_\pi (V_{k-1} - V^\pi)$, so $\|V_k - V^\pi\|_\infty \le \gamma^k \|V_0 -
# V^\pi\|_\infty$, and with $V_0 = 0$ the last norm is $\|V^\pi\|_\infty$. The rooms need many sweeps
# because $\gamma^k$ must fall below the accuracy wanted relative to the largest value.
# :::

# %% [markdown]
# ### Exercise 2: the target, with and without an end [1 points]
#
# Complete `q_target(reward, done, next_q, gamma)`: Q-learning's target (QL) for a batch, where `next_q`
# is `[batch, n_actions]` and `done` is 1 where the step ended the episode. The check compares it with
# `minimm.toy.q_learning_target` on a batch with terminal steps in it.

# %%
def q_target(reward: np.ndarray, done: np.ndarray, next_q: np.ndarray, gamma: float) -> np.ndarray:
    """y = r + γ (1 - d) max_a' Q(s', a'), one value per transition."""
    raise NotImplementedError("Exercise 2: Q-learning's target")


# %% tags=["solution", "hide-cell"]
def q_target(reward: np.ndarray, done: np.ndarray, next_q: np.ndarray, gamma: float) -> np.ndarray:
    """y = r + γ (1 - d) max_a' Q(s', a'), one value per transition."""
    return reward + gamma * (1.0 - done) * next_q.max(axis=1)


# %% tags=["check"]
check_rng = np.random.default_rng(11)
r_b, q_b = check_rng.normal(size=32), check_rng.normal(size=(32, 5))
d_b = (np.arange(32) % 4 == 0).astype(float)
y_b = np.asarray(q_target(r_b, d_b, q_b, 0.9))
assert y_b.shape == (32,), f"one target per transition, got shape {y_b.shape}"
np.testing.assert_allclose(y_b[d_b == 1], r_b[d_b == 1], err_msg="a terminal step bootstraps nothing: y = r")
np.testing.assert_allclose(y_b, toy.q_learning_target(r_b, d_b, q_b, 0.9),
                           err_msg="the target of a non-terminal step uses the best next action's value")
print("q_target passes")

# %% [markdown]
# ### Exercise 3: one TD(0) step [1 points]
#
# Complete `td0_step(v, s, r, s_next, done, alpha, gamma)`: the value table after one TD(0) update, as a
# new array (leave `v` unchanged). The check tests it on a step computed by hand, and then feeds it the
# corridor's random-policy transitions to see it approach $V^\pi$.

# %%
def td0_step(v: np.ndarray, s: int, r: float, s_next: int, done: bool, alpha: float, gamma: float) -> np.ndarray:
    """A copy of v with V(s) moved a step alpha towards r + gamma (1 - done) V(s_next)."""
    raise NotImplementedError("Exercise 3: one TD(0) update")


# %% tags=["solution", "hide-cell"]
def td0_step(v: np.ndarray, s: int, r: float, s_next: int, done: bool, alpha: float, gamma: float) -> np.ndarray:
    """A copy of v with V(s) moved a step alpha towards r + gamma (1 - done) V(s_next)."""
    out = v.copy()
    out[s] += alpha * (r + gamma * (1.0 - float(done)) * v[s_next] - v[s])
    return out


# %% tags=["check"]
v0 = np.array([0.5, 0.2, 0.0])
v1 = td0_step(v0, 0, 1.0, 1, False, 0.5, 0.9)
np.testing.assert_allclose(v0, [0.5, 0.2, 0.0], err_msg="td0_step must not change its input")
np.testing.assert_allclose(v1, [0.84, 0.2, 0.0],
                           err_msg="a step worked by hand: V(0) moves from 0.5 to 0.84, the rest stays")
### BEGIN HIDDEN TESTS
np.testing.assert_allclose(v1, [0.5 + 0.5 * (1.0 + 0.9 * 0.2 - 0.5), 0.2, 0.0],
                           err_msg="V(s) += α (r + γ V(s') - V(s))")
### END HIDDEN TESTS
np.testing.assert_allclose(td0_step(v0, 0, 1.0, 1, True, 0.5, 0.9), [0.75, 0.2, 0.0],
                           err_msg="a terminal step moves V(s) towards r alone")
walk = np.random.default_rng(3)
p_c, r_c, d_c = toy.transition_model(corridor)
v_walk = np.zeros(5)
for _ in range(budget(full=20_000, fast=5_000)):
    s = int(walk.integers(4))
    a = int(walk.integers(5))
    s2 = int(corridor.next_cell[s, a])
    v_walk = td0_step(v_walk, s, r_c[s, a], s2, bool(d_c[s, a]), 0.02, GAMMA)
assert np.abs(v_walk - exact_c).max() < 0.1, "TD(0) steps on random transitions approach V^π"
print("td0_step passes")

# %% [markdown]
# ### Exercise 4: why not a maximum over actions? [3 points]
#
# Mountain Car's action is a force in $[-1, 1]$. Say what computing Q-learning's $\max_{a'} Q_{\theta'}(s',
# a')$ for a minibatch of 64 transitions would cost, and what DDPG's actor trades for avoiding it.

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# The maximum of a network over a continuous input has no closed form: each of the 64 next states needs
# its own optimisation (a grid search, as in the last cell of 3.7, or gradient ascent on $a'$), at every
# update. The actor amortises that search: one forward pass gives an action for every state, and (D2)
# trains it to follow the critic's slope. The price is that the actor is only an approximate argmax: the
# target then uses a value below the maximum (and a wrong actor can also be exploited by an
# over-optimistic critic, which TD3's fixes address, chapter 5).
# :::

# %% [markdown]
# ## Quiz
#
# Questions to answer without running code (the answers are in the instructor's edition).
#
# 1. State the Bellman expectation equation (B1) for $V^\pi$. Why is it a linear system in a finite world?
# 2. How does Q-learning's target differ from TD(0)'s, and why is Q-learning off-policy?
# 3. What takes the place of the maximum over actions in DDPG's target, and when are the two targets equal?

# %% [markdown] tags=["quiz-answers"]
# :::{admonition} Answers
# :class: dropdown
#
# 1. $V^\pi(s) = \sum_a \pi(a\mid s)\,[r(s,a) + \gamma \sum_{s'} p(s'\mid s,a)\,V^\pi(s')]$. The unknown
#    values appear only linearly: $(I - \gamma P_\pi)V^\pi = r_\pi$.
# 2. It uses the maximum over next actions, $r + \gamma(1-d)\max_{a'} Q(s', a')$: a sample of (B2), not of
#    (B1). The target does not depend on the action the behaving policy takes next, so Q-learning learns $Q^*$
#    from transitions of any exploring policy.
# 3. The target actor's action $\pi_{\phi'}(s')$. The two targets are equal when the actor is an exact argmax
#    of the critic.
# :::
