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
# # 1. Reinforcement learning and the three environments
#
# The paper tests its agents on three continuous-control tasks: **Mountain Car**, **Lunar Lander** and
# **Half Cheetah**. This chapter states the problem those agents solve (the paper's §III), shows how
# gymnasium poses it in code, and looks at the three tasks before any learning happens: what the agent
# observes, what it controls, and what acting at random earns. That last question explains the paper. In
# two of the tasks every action costs something and the reward is far away, so an agent that explores at
# random learns mostly that acting costs. Doing nothing is then its best option.
#
# **Learning objectives.** After this chapter you can
#
# - name the parts of a Markov decision process and compute a discounted return;
# - tell a stochastic policy from a deterministic one;
# - run an episode with gymnasium, and say why `terminated` and `truncated` need different critic targets;
# - describe the observations, actions and rewards of the three environments;
# - work out what random exploration costs in Mountain Car and Lunar Lander, and why "do nothing" is a trap;
# - step a whole population of Mountain Cars at once with `minimm.envs.BatchedMountainCar`.

# %% tags=["hide-input"]
import os
import time

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")  # pygame draws gymnasium's frames; keep it quiet
# The frames are drawn off screen: SDL's dummy drivers keep pygame from probing a display (Wayland prints
# "XDG_RUNTIME_DIR is invalid" where there is none) and a sound card (ALSA's errors) it never uses.
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Markdown, display

from minimm.book import budget, fast_mode
from minimm.config import Config
from minimm.presets import preset
from minimm.envs import ENV_IDS, BatchedMountainCar, GymPopulationEnv, make_env
from minimm.figures import use_column_figures

use_column_figures()  # every figure at the column's width, its text at least 9 pt

GAMMA = 0.99  # the paper's discount factor, in all three environments
print("fast mode:", fast_mode())

# %% [markdown]
# ## 1.1 The problem: a Markov decision process
#
# The paper (§III) uses the standard formalism. The environment is a **Markov decision process** (MDP)
# made of
#
# - a state space $\mathcal{S}$ and an action space $\mathcal{A}$. Here both are boxes of real vectors:
#   Mountain Car's state is (position, velocity) and its action is one number in $[-1, 1]$;
# - a transition function $\mathcal{T}(s, a, s') = p(s_{t+1} = s' \mid s_t = s, a_t = a)$, the physics;
# - a reward function $\mathcal{R}$ that gives a number $r_t$ for each step;
# - a discount factor $\gamma \in [0, 1)$. The paper uses $\gamma = 0.99$ everywhere.
#
# "Markov" means that $s_t$ and $a_t$ alone determine the distribution of $s_{t+1}$: the history does not
# matter once you know the present state. The agent's goal is to maximise the expected **return**, the
# discounted sum of the rewards still to come:
#
# $$R_t = \sum_{k=0}^{\infty} \gamma^k r_{t+k} = r_t + \gamma R_{t+1}.$$
#
# The second form is a recursion, and it is how returns are computed in practice: backwards from the end
# of an episode. It is also the root of every critic (chapter 5). Below are both forms, and a check that
# they agree.

# %%
def discounted_return(rewards: np.ndarray, gamma: float = GAMMA) -> float:
    """R_0 = sum_k gamma^k r_k, the return from the first step of an episode."""
    return float(np.sum(gamma ** np.arange(len(rewards)) * rewards))


def returns_to_go(rewards: np.ndarray, gamma: float = GAMMA) -> np.ndarray:
    """R_t for every step t of an episode, by R_t = r_t + gamma R_{t+1} from the last step backwards."""
    out = np.zeros(len(rewards))
    future = 0.0  # nothing follows the episode's last step
    for t in reversed(range(len(rewards))):
        future = rewards[t] + gamma * future
        out[t] = future
    return out


rewards = np.random.default_rng(0).normal(size=50)
assert np.isclose(returns_to_go(rewards)[0], discounted_return(rewards))

for k in (10, 100, 300, 999):
    print(f"a reward {k:3d} steps ahead is weighted by γ^{k} = {GAMMA ** k:.5f}")

# %% [markdown]
# With $\gamma = 0.99$ the agent looks roughly $1/(1-\gamma) = 100$ steps ahead. A reward 100 steps away
# counts for about a third of its face value, and one 999 steps away counts for almost nothing. Keep this
# in mind for Mountain Car: its only positive reward comes at the end of a swing of about a hundred steps.
#
# The tables in this chapter and in the paper report the **undiscounted** sum of an episode's rewards
# (the paper's "cumulative reward per episode"). The agent maximises the discounted one. In this
# chapter's examples the two rank the policies alike, but they are different numbers.
#
# **Policies.** A policy says how the agent picks its action. A *stochastic* policy is a probability for
# each action in each state, $\pi(s, a) = p(a_t = a \mid s_t = s)$, with $\sum_a \pi(s, a) = 1$ (for
# continuous actions, a density that integrates to 1). A *deterministic* policy is a function,
# $\pi(s) = a$. The agents of this book, which are DDPG agents, learn a deterministic policy, the
# *actor*. They explore by adding random noise to its output, which makes the policy they actually run
# stochastic. The optimal policy $\pi^*$ maximises the expected return from every state.
#
# Here are the policies this chapter uses. A policy is a plain function from an observation to an
# action. The two that need the environment (for the shape of its action, or for a seeded sampler) are
# made by a function that takes it.

# %%
def bang_bang(obs: np.ndarray) -> np.ndarray:
    """Deterministic Mountain Car policy: push at full force in the direction the car is moving."""
    return np.array([1.0 if obs[1] >= 0.0 else -1.0], dtype=np.float32)


def full_right(obs: np.ndarray) -> np.ndarray:
    """Deterministic Mountain Car policy: push right at full force, always."""
    return np.ones(1, dtype=np.float32)


def do_nothing(env):
    """Deterministic: the zero action, whatever the state."""
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    return lambda obs: zero


def uniform_random(env, seed: int):
    """Stochastic: uniform over the action box, whatever the state (gymnasium's own sampler, seeded)."""
    env.action_space.seed(seed)
    return lambda obs: env.action_space.sample()


def run_episode(env, policy, seed: int) -> dict:
    """One episode of `policy` from `env.reset(seed=seed)`, the whole trajectory as arrays.

    obs has one row more than action and reward: the state after the last step.
    """
    obs, _ = env.reset(seed=seed)
    observations, actions, rewards = [obs], [], []
    while True:
        action = policy(obs)
        obs, reward, terminated, truncated, _ = env.step(action)
        observations.append(obs)
        actions.append(action)
        rewards.append(reward)
        if terminated or truncated:
            return dict(obs=np.array(observations), action=np.array(actions), reward=np.array(rewards),
                        terminated=terminated, truncated=truncated)


# %% [markdown]
# ## 1.2 Gymnasium's interface, and the two ways an episode ends
#
# [Gymnasium](https://gymnasium.farama.org) is the standard Python interface to reinforcement-learning
# environments. `minimm.envs.make_env` creates the book's three environments by their short names. It is
# `gymnasium.make` with the paper's environment ids, plus two small repairs described in the module's
# docstring. An environment has two methods:
#
# - `obs, info = env.reset(seed=...)` starts an episode and returns the first observation;
# - `obs, reward, terminated, truncated, info = env.step(action)` applies one action.
#
# An episode can end in two ways, and gymnasium reports them separately:
#
# - **`terminated`**: the MDP itself has ended, in a terminal state. The car reached the flag, or the
#   lander crashed or came to rest. Nothing comes after.
# - **`truncated`**: the experiment stopped watching. A `TimeLimit` wrapper ends every episode after a
#   fixed number of steps (999 for Mountain Car), wherever the agent happens to be. The MDP has not ended.
#
# Mountain Car shows both. The car starts at rest near the bottom of a valley, with its position drawn
# uniformly from $[-0.6, -0.4]$. The flag is on the right hilltop, at position 0.45. Each step the
# velocity changes by $0.0015\,a - 0.0025 \cos(3x)$, where $a$ is the action clipped to $[-1, 1]$ and
# $x$ the position. The engine's largest push, 0.0015, is weaker than gravity on the steep parts of the
# slope, which reaches 0.0025, so the car cannot drive straight up. It has to swing back and forth to
# build up speed. The reward is $-0.1\,a^2$ per step, plus 100 on the step that reaches the flag.
#
# Three hand-written deterministic policies make the point: `bang_bang` pushes in the direction of the
# velocity, which pumps energy into the swing; "full right" always pushes right; "do nothing" always
# returns 0.

# %%
env = make_env("mountaincar")
print(env.spec.id, "| observation:", env.observation_space, "| action:", env.action_space,
      "| time limit:", env.spec.max_episode_steps)

mc_runs = {name: run_episode(env, policy, seed=0)
           for name, policy in [("bang-bang", bang_bang), ("full right", full_right), ("do nothing", do_nothing(env))]}

rows = ["| policy | steps | terminated | truncated | return | discounted return $R_0$ |", "|---|---|---|---|---|---|"]
for name, ep in mc_runs.items():
    rows.append(f"| {name} | {len(ep['reward'])} | {ep['terminated']} | {ep['truncated']} | "
                f"{ep['reward'].sum():.1f} | {discounted_return(ep['reward']):.1f} |")
display(Markdown("\n".join(rows)))

bb, right, idle = mc_runs["bang-bang"], mc_runs["full right"], mc_runs["do nothing"]
assert bb["terminated"] and not bb["truncated"] and len(bb["reward"]) < 200 and bb["reward"][-1] > 99
assert idle["truncated"] and not idle["terminated"] and len(idle["reward"]) == 999 and idle["reward"].sum() == 0
assert right["truncated"] and np.isclose(right["reward"].sum(), -0.1 * 999)  # full effort, no plan: the worst

# %% [markdown]
# Bang-bang reaches the flag in about a hundred steps. It pays 0.1 per step for its full-force pushes and
# collects the 100 at the end: the episode is *terminated*. Pushing right all the time gets stuck on the
# slope and pays the most, $-0.1 \times 999$. Doing nothing costs nothing and earns nothing. Both of those
# episodes are *truncated* at step 999. The discount shrinks bang-bang's goal reward a lot:
# $100 \cdot 0.99^{\approx 105} \approx 35$ seen from the start.

# %% tags=["hide-input"] mystnb={"image": {"alt": "Three panels of one Mountain Car episode: the car's position and velocity against the step, and the phase plane of velocity against position."}}
fig, axes = plt.subplots(1, 3, figsize=(13, 3.4))
for name, ep in mc_runs.items():
    axes[0].plot(ep["obs"][:, 0], label=name)
    axes[1].plot(ep["obs"][:, 1], label=name)
    axes[2].plot(ep["obs"][:, 0], ep["obs"][:, 1], label=name)
axes[0].axhline(0.45, color="k", ls=":", lw=1, label="flag")
axes[2].axvline(0.45, color="k", ls=":", lw=1)
axes[0].set(xlabel="step", ylabel="position", title="position")
axes[1].set(xlabel="step", ylabel="velocity", title="velocity")
axes[2].set(xlabel="position", ylabel="velocity", title="phase plane")
axes[0].legend(fontsize=8)
fig.tight_layout()
plt.show()

# %% [markdown]
# In the phase plane (right), bang-bang spirals outwards. Each swing adds energy: the car first rolls back
# to the left wall (which stops it dead), then runs up past the flag's position. Full right climbs part of
# the way, falls back, and rocks there for the rest of the episode, because gravity on the slope is stronger
# than the engine. Doing nothing leaves the car rocking gently around the bottom.
#
# ### Why the difference matters: bootstrapping
#
# The critic of chapter 5 learns from the target
#
# $$y_t = r_t + \gamma\,(1 - d_t)\,Q(s_{t+1}, \pi(s_{t+1})),$$
#
# where $d_t = 1$ means "there is no future after $s_{t+1}$". At a **termination** that is true, and
# $d_t = 1$ is correct. At a **truncation** it is false. When the clock runs out, the car is somewhere in
# the valley in a perfectly ordinary state, and the MDP would go on from there. Setting $d_t = 1$ tells the
# critic that its last action, taken in an ordinary state, was worth $r_t$ and nothing more. The clock is
# not part of the state (position, velocity), so the critic sees the same kind of state with very
# different targets, depending on how much time was left. It can only average them, and the time limit
# becomes noise in its targets. The correct target bootstraps at a truncation: $d_t$ = `terminated`.
#
# The random policy makes this concrete. The car never reaches the flag and pays
# $0.1\,\mathbb{E}[a^2] = 0.1/3$ per step on average ($a$ uniform in $[-1, 1]$). The value of any state
# under this policy, with no time limit, is therefore about $-\frac{0.1/3}{1-\gamma} \approx -3.3$. The
# returns that a time-limited episode actually produces tell a different story near the end:

# %% mystnb={"image": {"alt": "A random policy on Mountain Car: the position stays in the valley over the episode, and the return-to-go R_t against the step."}}
random_ep = run_episode(env, uniform_random(env, seed=0), seed=0)
g = returns_to_go(random_ep["reward"])
steps = np.arange(len(g))
cost = 0.1 / 3  # expected cost per step of a uniform action in [-1, 1]
T = len(g)

fig, axes = plt.subplots(2, 1, figsize=(9, 4.6), sharex=True)
axes[0].plot(random_ep["obs"][:-1, 0], lw=0.8)
axes[0].set(ylabel="position", title="a random policy on Mountain Car: the states look alike throughout")
axes[1].plot(steps, g, lw=0.8, label="return-to-go $R_t$ of this episode (time limit = terminal)")
axes[1].plot(steps, -cost * (1 - GAMMA ** (T - steps)) / (1 - GAMMA), "C1--",
             label="its expectation with a time limit")
axes[1].axhline(-cost / (1 - GAMMA), color="C2", ls=":", label=r"value without a time limit, $-0.1/3/(1-\gamma)$")
axes[1].set(xlabel="step t", ylabel="$R_t$")
axes[1].legend(fontsize=8, loc="upper left")
fig.tight_layout()
plt.show()

assert random_ep["truncated"] and not random_ep["terminated"]
print(f"R_t at step 100: {g[100]:.2f}, at step {T - 10}: {g[T - 10]:.2f} (states alike, targets not)")

# %% [markdown]
# Over the last few hundred steps the return drifts from $-3.3$ towards 0, although the car is doing
# nothing different. A critic that treats the time limit as terminal is asked to fit exactly these
# clock-dependent numbers.
#
# **What the authors' code did.** Their 2020 code was written for the old gym API, whose single
# `done` flag covered both cases, and it treated a time limit as terminal. minimm does the same by default,
# because the replication is about *their* results. The switch is `Config.bootstrap_truncation`
# (`--bootstrap-truncation` on the command line):

# %%
print("bootstrap_truncation in the Mountain Car preset:", preset("mountaincar", "gated").bootstrap_truncation)
print("  help:", Config.__dataclass_fields__["bootstrap_truncation"].metadata["help"])
env.close()

# %% [markdown]
# ## 1.3 The three environments
#
# | short name | gymnasium id | notes |
# |---|---|---|
# | `mountaincar` | `MountainCarContinuous-v0` | as in the paper |
# | `lunarlander` | `LunarLanderContinuous-v3` | the paper used v2, which gymnasium 1.x no longer has |
# | `halfcheetah` | `HalfCheetahBulletEnv-v0` (`pybullet-envs-gymnasium`) | the paper's `HalfCheetahPyBulletEnv-v0` came from pybullet-gym, which is not on PyPI; a similar robot, but its returns are not directly comparable |
#
# Their sizes, read from the environments themselves:

# %%
rows = ["| name | observation dim | action dim | action range | time limit |", "|---|---|---|---|---|"]
for name in ENV_IDS:
    e = make_env(name)
    lo, hi = e.action_space.low, e.action_space.high
    rows.append(f"| {name} | {e.observation_space.shape[0]} | {e.action_space.shape[0]} | "
                f"[{lo.min():g}, {hi.max():g}] | {e.spec.max_episode_steps} |")
    e.close()
display(Markdown("\n".join(rows)))

# %% [markdown]
# All three action spaces are boxes in $[-1, 1]$. That is why the actor can end in a `tanh`. Here is one
# frame of each, drawn by the environments (`render_mode="rgb_array"`). Each frame is taken a few dozen
# steps into an episode: Mountain Car under bang-bang, Lunar Lander under gymnasium's hand-written landing
# controller (below), Half Cheetah under random actions.

# %% mystnb={"image": {"alt": "One rendered frame of each environment: Mountain Car, Lunar Lander and Half Cheetah."}}
from gymnasium.envs.box2d.lunar_lander import heuristic  # noqa: E402  # gymnasium's hand-written lander


def frame(name: str, policy_for, steps: int, seed: int = 0) -> np.ndarray:
    """The rendered image after `steps` steps of `policy_for(env)` in a fresh `name` environment."""
    e = make_env(name, render_mode="rgb_array")
    obs, _ = e.reset(seed=seed)
    policy = policy_for(e)
    for _ in range(steps):
        obs, *_ = e.step(policy(obs))
    image = e.render()
    e.close()
    return image


def lander_policy(e):
    """gymnasium's heuristic Lunar Lander controller as a policy."""
    return lambda obs: heuristic(e, obs)


frames = {"Mountain Car": frame("mountaincar", lambda e: bang_bang, 70),
          "Lunar Lander": frame("lunarlander", lander_policy, 80),
          "Half Cheetah": frame("halfcheetah", lambda e: uniform_random(e, seed=0), 40)}
fig, axes = plt.subplots(1, 3, figsize=(13, 3.2))
for ax, (title, image) in zip(axes, frames.items()):
    ax.imshow(image)
    ax.set_title(title)
    ax.axis("off")
fig.tight_layout()
plt.show()

# %% [markdown]
# ### Lunar Lander
#
# The lander starts at the top of the screen with a random push. It must land on the pad between the flags
# (at the origin) and come to rest. It observes 8 numbers: position $(x, y)$, velocity $(v_x, v_y)$, angle,
# angular velocity, and one contact flag per leg. Its 2 actions are the main engine (which fires when
# $a_0 > 0$, at a throttle of 50 to 100 %) and the side engines (which fire when $|a_1| > 0.5$; the sign
# picks the side).
#
# The reward is a *shaping* potential that grows as the lander gets closer to the pad, slower and more
# level, with 10 points per leg on the ground. Each step earns the change in that potential, minus the
# fuel: up to 0.3 per frame for the main engine and up to 0.03 per frame for a side engine, in proportion
# to the throttle. The episode
# **terminates** at a crash or when the lander leaves the screen (the last reward is then $-100$), or when
# it comes to rest ($+100$). A time limit **truncates** it after 1000 steps.
#
# The functions below write that reward out. The assert checks, on every episode we run, that shaping,
# engine cost and the final reward add up to the environment's own return.

# %% mystnb={"image": {"alt": "Lunar Lander trajectories in the x-y plane for several policies, the landing pad drawn as a black bar."}}
def lunar_shaping(obs: np.ndarray) -> np.ndarray:
    """Lunar Lander's shaping potential of an observation (closer, slower, level, legs down: higher)."""
    return (-100 * np.hypot(obs[..., 0], obs[..., 1]) - 100 * np.hypot(obs[..., 2], obs[..., 3])
            - 100 * np.abs(obs[..., 4]) + 10 * obs[..., 6] + 10 * obs[..., 7])


def lunar_engine_cost(action: np.ndarray) -> np.ndarray:
    """Fuel paid per step: 0.3 x main throttle (0.5-1 when a0 > 0) + 0.03 x side throttle (0.5-1 when |a1| > 0.5)."""
    main = np.where(action[..., 0] > 0, (np.clip(action[..., 0], 0, 1) + 1) / 2, 0.0)
    side = np.where(np.abs(action[..., 1]) > 0.5, np.clip(np.abs(action[..., 1]), 0.5, 1), 0.0)
    return 0.3 * main + 0.03 * side


def lunar_decomposition(ep: dict) -> dict:
    """Split a Lunar Lander return into the change of shaping, the engine cost and the final ±100."""
    # The terminal step's reward is *replaced* by -100 or +100, so its shaping and fuel never count.
    n = len(ep["reward"]) - 1 if ep["terminated"] else len(ep["reward"])
    parts = dict(shaping=float(lunar_shaping(ep["obs"][n]) - lunar_shaping(ep["obs"][0])),
                 engines=-float(lunar_engine_cost(ep["action"][:n]).sum()),
                 outcome=float(ep["reward"][-1]) if ep["terminated"] else 0.0)
    assert np.isclose(sum(parts.values()), ep["reward"].sum(), atol=1e-2), (parts, ep["reward"].sum())
    return parts


lunar = make_env("lunarlander")
lunar_policies = {"heuristic": lambda seed: lander_policy(lunar),
                  "do nothing": lambda seed: do_nothing(lunar),
                  "random": lambda seed: uniform_random(lunar, seed)}
lunar_runs = {name: [run_episode(lunar, make(seed), seed) for seed in range(3)]
              for name, make in lunar_policies.items()}

rows = ["| policy | seed | steps | ends | return | shaping | engines | final |", "|---|---|---|---|---|---|---|---|"]
for name, eps in lunar_runs.items():
    for seed, ep in enumerate(eps):
        p = lunar_decomposition(ep)
        end = "terminated" if ep["terminated"] else "truncated"
        rows.append(f"| {name} | {seed} | {len(ep['reward'])} | {end} | {ep['reward'].sum():.1f} | "
                    f"{p['shaping']:.1f} | {p['engines']:.1f} | {p['outcome']:+.0f} |")
display(Markdown("\n".join(rows)))

fig, axes = plt.subplots(1, 3, figsize=(13, 3.4), sharex=True, sharey=True)
for ax, (name, eps) in zip(axes, lunar_runs.items()):
    for seed, ep in enumerate(eps):
        ax.plot(ep["obs"][:, 0], ep["obs"][:, 1], label=f"seed {seed}")
    ax.plot([-0.2, 0.2], [0, 0], "k", lw=3)  # the landing pad
    ax.set(title=name, xlabel="x")
axes[0].set_ylabel("y")
axes[0].legend(fontsize=8)
fig.suptitle("Lunar Lander trajectories (the black bar is the pad)")
fig.tight_layout()
plt.show()

# %% [markdown]
# The heuristic lands with a few dozen points of fuel spent and collects the $+100$. Doing nothing drifts
# down under the initial push and crashes, but pays no fuel. The random policy fires its engines at random. That costs
# fuel, tilts and pushes the lander off course, and the episode ends in a crash or off the screen.
#
# ### Half Cheetah
#
# A planar two-legged robot (pybullet physics) that should run forward. It observes 26 numbers: 8 about the
# torso (height relative to the start, the direction to a far-away target as a sine and cosine, velocity
# scaled by 0.3, roll and pitch), a position and a speed for each of its 6 joints (12), and 6 ground-contact
# flags, one per foot, shin and thigh. Its 6 actions are the joints' torques. Every step pays a reward
# made of five terms, which the environment keeps in `env.unwrapped.rewards`:
#
# - *alive*: $+1$, or $-1$ while the body is pitched too far or a shin or thigh touches the ground;
# - *progress*: the speed towards the target (the distance covered in the step, divided by its duration);
# - *electricity*: a cost for torque times joint speed, and for torque alone;
# - *joints at limit*: $-0.1$ for every joint at its limit;
# - *feet collision*: disabled in this version (always 0).
#
# Nothing in Half Cheetah terminates (only a non-finite state would), so every episode is truncated at
# 1000 steps. Its steps are slow, around half a millisecond each on an idle core (the cell below measures
# it), so this chapter keeps Half Cheetah's episodes few, and short in fast mode.

# %% mystnb={"image": {"alt": "Half Cheetah under a random policy: torso height and pitch, torso forward velocity, and the six joint positions against the step."}}
HC_STEPS = budget(full=1000, fast=200)
cheetah = make_env("halfcheetah", max_episode_steps=HC_STEPS)
COMPONENTS = ["alive", "progress", "electricity", "joints at limit", "feet collision"]


def cheetah_episode(policy, seed: int) -> tuple[dict, np.ndarray]:
    """A Half Cheetah episode and its reward split into the five terms above (summed over the episode)."""
    obs, _ = cheetah.reset(seed=seed)
    observations, parts, rewards = [obs], np.zeros(len(COMPONENTS)), []
    while True:
        obs, reward, terminated, truncated, _ = cheetah.step(policy(obs))
        parts += cheetah.unwrapped.rewards
        observations.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            break
    assert np.isclose(parts.sum(), sum(rewards))
    return dict(obs=np.array(observations), reward=np.array(rewards), truncated=truncated), parts


t0 = time.perf_counter()
hc_random, hc_random_parts = cheetah_episode(uniform_random(cheetah, seed=0), seed=0)
hc_idle, hc_idle_parts = cheetah_episode(do_nothing(cheetah), seed=0)
print(f"{2 * HC_STEPS} Half Cheetah steps: {(time.perf_counter() - t0) / (2 * HC_STEPS) * 1e3:.2f} ms per step")
assert hc_random["truncated"] and len(hc_random["reward"]) == HC_STEPS

rows = ["| policy | return | " + " | ".join(COMPONENTS) + " |", "|---" * (len(COMPONENTS) + 2) + "|"]
for name, parts in [("random", hc_random_parts), ("do nothing", hc_idle_parts)]:
    rows.append(f"| {name} | {parts.sum():.1f} | " + " | ".join(f"{v:.1f}" for v in parts) + " |")
display(Markdown(f"Half Cheetah, one episode of {HC_STEPS} steps:\n\n" + "\n".join(rows)))

fig, axes = plt.subplots(1, 3, figsize=(13, 3.4), sharex=True)
for name, ep, style in [("random", hc_random, "-"), ("do nothing", hc_idle, "--")]:
    axes[0].plot(ep["obs"][:, 0], style, label=f"height, {name}")
    axes[0].plot(ep["obs"][:, 7], style, label=f"pitch, {name}")
    axes[1].plot(ep["obs"][:, 3] / 0.3, style, label=name)
axes[2].plot(hc_random["obs"][:, 8:20:2], lw=0.8)
axes[0].set(xlabel="step", title="torso: height and pitch")
axes[1].set(xlabel="step", title="torso: forward velocity")
axes[2].set(xlabel="step", title="the 6 joint positions, random policy")
axes[0].legend(fontsize=8)
axes[1].legend(fontsize=8)
fig.tight_layout()
plt.show()

# %% [markdown]
# The idle cheetah sinks onto its legs and lies there, losing the *alive* point on most steps. The random
# one twitches on the spot: its forward velocity averages about zero, and it pays for electricity on top.
# Unlike the other two tasks, Half Cheetah's reward is **dense**: every step says something about
# progress. The paper chose it to test a different claim, that intrinsic motivation makes learning more
# stable.
#
# ## 1.4 What a random policy earns
#
# Before any learning, here are the returns of uniform random actions next to doing nothing, over a few
# seeded episodes per environment. The Half Cheetah episodes are cut to the step budget above.

# %% tags=["hide-input"] mystnb={"image": {"alt": "Returns of a random policy and of doing nothing, one dot per episode, in each of the three environments."}}
EPISODES = {"mountaincar": budget(full=20, fast=5), "lunarlander": budget(full=20, fast=5),
            "halfcheetah": budget(full=3, fast=2)}
envs = {"mountaincar": make_env("mountaincar"), "lunarlander": lunar, "halfcheetah": cheetah}
untrained = {}  # (environment, policy) -> its episodes
for name, e in envs.items():
    for policy_name in ("random", "do nothing"):
        untrained[name, policy_name] = [
            run_episode(e, uniform_random(e, seed) if policy_name == "random" else do_nothing(e), seed)
            for seed in range(EPISODES[name])]
returns = {key: np.array([ep["reward"].sum() for ep in eps]) for key, eps in untrained.items()}

rows = ["| environment | policy | episodes | return, mean ± std | steps, mean | terminated |",
        "|---|---|---|---|---|---|"]
for (name, policy_name), eps in untrained.items():
    ret = returns[name, policy_name]
    rows.append(f"| {name} | {policy_name} | {len(eps)} | {ret.mean():.1f} ± {ret.std():.1f} | "
                f"{np.mean([len(ep['reward']) for ep in eps]):.0f} | {sum(ep['terminated'] for ep in eps)} |")
display(Markdown("\n".join(rows)))

fig, axes = plt.subplots(1, 3, figsize=(13, 3.2))
for ax, name in zip(axes, envs):
    for x, policy_name in enumerate(("random", "do nothing")):
        ret = returns[name, policy_name]
        ax.scatter(np.full(len(ret), x) + np.linspace(-0.1, 0.1, len(ret)), ret, s=14)
    ax.set(title=name, xticks=[0, 1], xticklabels=["random", "do nothing"], xlim=(-0.5, 1.5), ylabel="return")
fig.tight_layout()
plt.show()

for name in ("mountaincar", "lunarlander"):
    assert returns[name, "random"].mean() < returns[name, "do nothing"].mean(), name

# %% [markdown]
# In Mountain Car and Lunar Lander, random actions earn clearly *less* than doing nothing. In Half Cheetah
# the two come out about level. Both lose somewhat more than a point per step: the idle cheetah mostly to
# lying down (*alive*, *joints at limit*), the random one to electricity as well.
#
# ## 1.5 Why Mountain Car and Lunar Lander punish exploration
#
# **Mountain Car.** Every step costs $0.1\,a^2$, and the cost is computed on the action *before* it is
# clipped to $[-1, 1]$. A uniform random action has $\mathbb{E}[a^2] = 1/3$, so 999 steps of random
# exploration cost about $999 \times 0.1/3 \approx 33$. The goal pays $+100$ once. A random walk of pushes
# almost never builds up the coordinated swing that reaches it (see the "terminated" column of the table
# above; §1.6 counts it over hundreds of cars). So this is what the agent sees in its first episodes:
# acting costs about 33 per episode, doing nothing costs 0, and the $+100$ is out of sight. The critic
# learns that smaller actions are better everywhere, and the actor follows. Its noisy actions around zero
# then get nowhere near the flag. This is the **"do nothing" local optimum**.
# An agent escapes it only by finding the flag before its policy has gone quiet, and that is what the
# paper's intrinsic rewards are for.

# %%
mc = envs["mountaincar"]
random_cost = 999 * 0.1 * (1 / 3)
measured = returns["mountaincar", "random"].mean()
print(f"expected cost of 999 random steps: {random_cost:.1f}; measured mean return: {measured:.1f}; goal: +100")
print(f"the swing of bang-bang costs {-bb['reward'][:-1].sum():.1f} and earns {bb['reward'].sum():.1f} in all")

mc.reset(seed=0)
_, overshoot_reward, *_ = mc.step(np.array([2.0], dtype=np.float32))  # clipped to 1 by the physics...
assert np.isclose(overshoot_reward, -0.1 * 2.0 ** 2)  # ...but paid as 2: noise beyond ±1 costs and does nothing
print(f"reward of the action 2.0: {overshoot_reward:.2f} (it pushes no harder than 1.0, which costs 0.10)")

# %% [markdown]
# The last point matters for exploration noise. An agent whose noisy actions often land outside $[-1, 1]$
# pays for the overshoot and gets no extra push for it.
#
# **Lunar Lander.** The engines are the cost. A uniform random action fires the main engine half of the
# time at an average throttle of 75 %, and a side engine half of the time at 75 %. That is
# $0.5 \cdot 0.75 \cdot 0.3 + 0.5 \cdot 0.75 \cdot 0.03 \approx 0.124$ per frame. The landing bonus needs a
# controlled descent, which random firing does not produce; random firing mostly tilts and drifts the
# lander before it crashes. Doing nothing also crashes, but cheaper, so once again the first lesson of
# random exploration is "fire less". Avoiding the crash costs fuel too, and what sets the price is
# gravity, not the engine's throttle range. In gymnasium's code the main engine's push and its fuel bill
# are both proportional to the throttle: 0.3 per frame at full throttle, for a fixed impulse. So fuel buys
# impulse at one price, however the engine is fired. To hover, the engine must cancel the lander's weight
# on average, and a steady 57 % throttle costs exactly what full-throttle pulses on 57 % of the frames
# cost. (The 50 % floor of the throttle does not bind: a controller can fire on some frames and not on
# others.) The cell below computes the price from the lander's mass and the engine's power: about 0.17 per
# frame, so over a 1000-step episode hovering's fuel alone comes to about $-170$, more than the $-100$ of a
# crash. (The shaping reward for coming down and slowing pays part of that back: whether hovering ends up
# better or worse than crashing overall is Exercise 4's question.)

# %%
random_fuel_per_frame = 0.5 * 0.75 * 0.3 + 0.5 * 0.75 * 0.03
lunar_actions = np.concatenate([ep["action"] for ep in untrained["lunarlander", "random"]])
print(f"engine cost per frame of a random action: expected {random_fuel_per_frame:.4f}, "
      f"measured {lunar_engine_cost(lunar_actions).mean():.4f}")
parts = [lunar_decomposition(ep) for ep in untrained["lunarlander", "random"]]
print("random policy, mean over episodes:", {k: round(float(np.mean([p[k] for p in parts])), 1) for k in parts[0]})

# Hovering: the main engine's impulse per frame must, on average, cancel what gravity adds in one frame.
from gymnasium.envs.box2d import lunar_lander as box2d_lander  # noqa: E402  # the engine's constants

body = lunar.unwrapped  # the Box2D world of the last episode: the lander's body and its two legs
mass = body.lander.mass + sum(leg.mass for leg in body.legs)
gravity_impulse = mass * abs(body.gravity) / box2d_lander.FPS  # what gravity adds to the momentum per frame
full_thrust = box2d_lander.MAIN_ENGINE_POWER * box2d_lander.MAIN_ENGINE_Y_LOCATION / box2d_lander.SCALE
HOVER_THROTTLE = gravity_impulse / full_thrust  # mean throttle (0..1) that holds the lander up
HOVER_FUEL = 0.3 * HOVER_THROTTLE  # fuel per frame: 0.3 at full throttle, in proportion below it
assert 0.5 < HOVER_THROTTLE < 0.65
print(f"hovering needs {HOVER_THROTTLE:.0%} of full thrust on average: {HOVER_FUEL:.3f} fuel per frame, "
      f"{1000 * HOVER_FUEL:.0f} over 1000 frames; a crash costs 100")

# %% [markdown]
# **Half Cheetah** charges for actions too (its *electricity* term), but it does not punish exploration in
# the same way. The *progress* term rewards every bit of forward motion on the step it happens, so a
# random twitch that moves the body forward is noticed at once. No single distant reward has to be found
# first.
#
# ## 1.6 Many cars at once: `BatchedMountainCar`
#
# The book trains *populations* of independent agents together (appendix E), and each agent needs its own
# environment. `minimm.envs.BatchedMountainCar` is Mountain Car rewritten in vectorised NumPy: one
# `step` call advances any subset of $P$ cars, with actions of shape `[n, 1]`. It is written to equal
# gymnasium's `MountainCarContinuous-v0` *bit for bit*, including gymnasium's float32/float64 rounding.
#
# The check below runs 16 cars on a fixed action sequence of 999 steps. The first 8 cars get uniform
# actions in $[-1.5, 1.5]$, some of them beyond the action bounds on purpose. The other 8 get an open-loop
# swing of 1.2: 50 steps left, 50 steps right, repeated, which reaches the flag. Each car is stepped next to
# a gymnasium environment with the same seed, and every observation, reward and flag must be *equal*
# (`==`, not approximately). A car whose episode has ended is left out of later steps through `indices`.

# %%
P, T = 16, 999
rng = np.random.default_rng(1)
swing = np.where((np.arange(T)[:, None] // 50) % 2 == 0, -1.2, 1.2)  # [T, 1]
actions = np.where(np.arange(P) < P // 2, rng.uniform(-1.5, 1.5, size=(T, P)), swing)
actions = actions[..., None].astype(np.float32)  # [T, P, 1], the whole sequence fixed in advance

cars = BatchedMountainCar(seeds=range(P))
references = [make_env("mountaincar") for _ in range(P)]
first = np.stack([cars.reset(i) for i in range(P)])
assert np.array_equal(first, np.stack([e.reset(seed=i)[0] for i, e in enumerate(references)]))

running = np.arange(P)  # cars whose episode is still going
ends = {}
for t in range(T):
    obs, reward, terminated, truncated = cars.step(actions[t, running], running)
    for k, i in enumerate(running):
        o, r, te, tr, _ = references[i].step(actions[t, i])
        assert np.array_equal(o, obs[k]) and r == reward[k] and te == terminated[k] and tr == truncated[k], (t, i)
        if te or tr:
            ends[int(i)] = (t + 1, "terminated" if te else "truncated")
    running = running[~(terminated | truncated)]
    if len(running) == 0:
        break
for e in references:
    e.close()

assert not len(running) and {why for _, why in ends.values()} == {"terminated", "truncated"}
print("every observation, reward and flag identical to gymnasium's for all", P, "cars")
print("episode ends (car: steps, how):", dict(sorted(ends.items())))

# %% [markdown]
# The point of the batched version is speed. Here are the same steps through `GymPopulationEnv`, which
# holds $P$ gymnasium environments behind the same interface and steps them in a Python loop, and through
# `BatchedMountainCar`:

# %%
def steps_per_second(population, steps: int, seed: int = 0) -> float:
    """Environment steps per second of `steps` steps of uniform random actions on every env of `population`."""
    for i in range(population.num_envs):
        population.reset(i)
    acts = np.random.default_rng(seed).uniform(-1, 1, size=(steps, population.num_envs, 1)).astype(np.float32)
    start = time.perf_counter()
    for t in range(steps):
        population.step(acts[t])
    return steps * population.num_envs / (time.perf_counter() - start)


P_SPEED, STEPS_SPEED = budget(full=500, fast=100), 100  # fewer than 999 steps: no car needs a reset
with GymPopulationEnv("mountaincar", seeds=range(P_SPEED)) as looped_cars:
    looped = steps_per_second(looped_cars, STEPS_SPEED)
batched = steps_per_second(BatchedMountainCar(seeds=range(P_SPEED)), STEPS_SPEED)
print(f"{P_SPEED} cars: gymnasium in a loop {looped:,.0f} steps/s, BatchedMountainCar {batched:,.0f} steps/s "
      f"({batched / looped:.0f}x)")

# %% [markdown]
# Speed makes questions cheap to ask. How does the return of random exploration depend on its size? Below,
# the actions are uniform in $[-w, w]$ for seven values of the half-width $w$, with many cars per value, all
# in one population that runs 999 steps. The analytic cost is $999 \times 0.1\,w^2/3$.

# %% mystnb={"image": {"alt": "Mountain Car with actions uniform in [-w, w]: mean return against the exploration size w, with the cost line and bars for the share of cars that reach the flag."}}
scales = np.array([0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0])
per_scale = budget(full=200, fast=50)
sigma = np.repeat(scales, per_scale)  # the exploration size of every car
cars = BatchedMountainCar(seeds=range(len(sigma)))
for i in range(cars.num_envs):
    cars.reset(i)
rng = np.random.default_rng(2)
total = np.zeros(cars.num_envs)
reached = np.zeros(cars.num_envs, dtype=bool)
running = np.arange(cars.num_envs)
while len(running):
    a = rng.uniform(-1, 1, size=(len(running), 1)) * sigma[running, None]
    _, reward, terminated, truncated = cars.step(a, running)
    total[running] += reward
    reached[running] |= terminated
    running = running[~(terminated | truncated)]

mean_return = total.reshape(len(scales), per_scale).mean(axis=1)
success = reached.reshape(len(scales), per_scale).mean(axis=1)
fig, ax = plt.subplots(figsize=(7, 3.6))
ax.plot(scales, mean_return, "o-", label="mean return (measured)")
ax.plot(scales, -999 * 0.1 * scales ** 2 / 3, "k--", lw=1, label=r"$-999 \cdot 0.1\,w^2/3$")
ax.set(xlabel=r"exploration size $w$ (actions uniform in $[-w, w]$)", ylabel="return")
ax2 = ax.twinx()
ax2.bar(scales, success, width=0.08, color="C1", alpha=0.5, label="share of cars that reach the flag")
ax2.set(ylabel="reached the flag", ylim=(0, 1))
fig.legend(loc="lower left", bbox_to_anchor=(0.12, 0.18), fontsize=8)
fig.tight_layout()
plt.show()

assert np.all(np.diff(mean_return) < 0)  # every increase of exploration lowers the return
print(f"{cars.num_envs} cars; reached the flag per w:", dict(zip(scales.tolist(), success.round(3).tolist())))

# %% [markdown]
# The return falls with every increase of $w$, right along the analytic cost. (A car that reaches
# the flag stops paying early, which lifts the mean a little above the curve.) Hardly any car reaches
# the flag. With a couple of hundred cars per $w$, a few per cent do, and only at the largest sizes:
# there clipping turns many actions into full-force pushes, and there the cost is highest. From what
# random exploration shows it, an agent can only conclude: explore less. The paper's DDPG agents explore
# Mountain Car with temporally correlated Ornstein–Uhlenbeck noise, and the authors' code gives that noise
# a mean of 0.4, a steady push to the right (chapter 5; the paper itself does not state the mean). Still,
# whether an agent finds the flag before its policy goes quiet is a race, and the intrinsic rewards of
# chapters 6 to 8 are meant to tip it.
#
# ```{admonition} Summary
# :class: tip
# - An MDP is $(\mathcal{S}, \mathcal{A}, \mathcal{T}, \mathcal{R}, \gamma)$. The agent maximises the
#   return $R_t = \sum_k \gamma^k r_{t+k} = r_t + \gamma R_{t+1}$. With $\gamma = 0.99$ it looks about
#   100 steps ahead.
# - A deterministic policy maps a state to an action. A stochastic one gives a distribution over actions.
#   DDPG learns the first and explores by adding noise to it.
# - Gymnasium separates `terminated` (the MDP ended) from `truncated` (the time limit). Only a
#   termination justifies dropping the bootstrap term. The authors' code treated time limits as terminal,
#   and minimm does too by default (`Config.bootstrap_truncation = False`) for the replication.
# - Mountain Car and Lunar Lander charge for every action and hide their reward behind coordinated
#   behaviour. Random exploration earns less than doing nothing, and "do nothing" is the local optimum a
#   learner slides into. Hovering is a second one in Lunar Lander: its fuel is set by gravity, about 0.17
#   per frame. Half Cheetah's reward is dense.
# - `BatchedMountainCar` steps a whole population at once and equals gymnasium bit for bit.
# ```

# %% [markdown]
# ## Exercises
#
# Each exercise gives you a function to complete: its body raises `NotImplementedError` until you write
# it. The cell after it (hidden in the book, removed from the student notebooks) holds a solution, and
# the *check* cell below that calls your function by name and tests it against an independent answer.
# The numbers quoted in the solutions come from the full budgets.

# %% [markdown]
# ### Exercise 1: bang-bang's discounted return by hand [2 points]
#
# Bang-bang's episode in §1.2 lasts $n$ steps: $n - 1$ steps of reward $-0.1$ and a last step of
# $100 - 0.1$. Complete `swing_return(n)`, its discounted return $R_0$ in closed form (the costs are a
# geometric sum), and `first_losing_swing()`, the shortest episode length $n$ at which a full-force swing
# that ends at the flag has $R_0 < 0$, so that the discounted goal reward no longer covers the discounted
# cost. At which length does the *undiscounted* return turn negative?

# %%
def swing_return(n: int, gamma: float = GAMMA) -> float:
    """R_0 of an n-step episode that pays 0.1 every step and reaches the flag on the last one."""
    raise NotImplementedError("Exercise 1: write R_0 of an n-step full-force swing in closed form")


def first_losing_swing(gamma: float = GAMMA) -> int:
    """The shortest episode length n with swing_return(n, gamma) < 0."""
    raise NotImplementedError("Exercise 1: find the shortest swing whose discounted return is negative")


# %% tags=["solution", "hide-cell"]
def swing_return(n: int, gamma: float = GAMMA) -> float:
    """R_0 of an n-step episode that pays 0.1 every step and reaches the flag on the last one."""
    return -0.1 * (1 - gamma ** n) / (1 - gamma) + 100 * gamma ** (n - 1)


def first_losing_swing(gamma: float = GAMMA) -> int:
    """The shortest episode length n with swing_return(n, gamma) < 0."""
    # R_0 < 0  <=>  100 γ^(n-1) < 10 (1 - γ^n)  <=>  n - 1 > ln(10 / (100 + 10γ)) / ln γ
    return int(np.ceil(1 + np.log(10 / (100 + 10 * gamma)) / np.log(gamma)))


# %% tags=["check"]
n = len(bb["reward"])
assert np.all(bb["reward"][:-1] == -0.1) and bb["reward"][-1] == 100 - 0.1  # full force, then the flag
assert abs(swing_return(n) - discounted_return(bb["reward"])) < 1e-9, \
    f"swing_return({n}) = {swing_return(n)}, but bang-bang's rewards give R_0 = {discounted_return(bb['reward'])}"


def swing_rewards(length: int) -> np.ndarray:
    return np.r_[np.full(length - 1, -0.1), 100 - 0.1]


for length in (1, 2, 50, 300, 999):
    assert abs(swing_return(length) - discounted_return(swing_rewards(length))) < 1e-9, \
        f"swing_return({length}) differs from the discounted sum of its rewards"
by_brute_force = next(k for k in range(1, 1000) if discounted_return(swing_rewards(k)) < 0)
assert first_losing_swing() == by_brute_force, \
    f"first_losing_swing() = {first_losing_swing()}, but the first negative R_0 comes at n = {by_brute_force}"
print(f"bang-bang: n = {n}, R_0 = {swing_return(n):.6f}; the first losing swing has {first_losing_swing()} steps")

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# The costs form a geometric sum and the goal reward comes on step $n - 1$:
#
# $$R_0 = -0.1 \sum_{k=0}^{n-1} \gamma^k + 100\,\gamma^{n-1} = -0.1\,\frac{1-\gamma^n}{1-\gamma} + 100\,\gamma^{n-1}.$$
#
# For bang-bang's 106 steps this gives $R_0 \approx 28.3$, the table's value to rounding error. $R_0$
# falls as $n$ grows and crosses zero where $\gamma^{n-1}(100 + 10\gamma) = 10$, at $n \approx 239.5$. A
# swing of 240 steps or more has a negative discounted return, although it reaches the flag.
# Undiscounted, $100 - 0.1\,n$ is positive for every $n < 1000$, so every swing that ends within the
# 999-step limit pays. The discount makes the goal much less attractive than the table's "return" column
# suggests: a slow, hesitant swing is worth less to the agent than doing nothing ($R_0 = 0$).
# :::

# %% [markdown]
# ### Exercise 2: exploration noise that holds its action [3 points]
#
# Replace the uniform exploration of §1.6 by noise that draws an action uniform in $[-1, 1]$ and keeps it
# for $k$ steps before drawing the next. Complete `held_noise(holds, per_hold, seed)`: it runs
# `BatchedMountainCar` with `per_hold` cars for each $k$ in `holds`, for one episode, and returns for each
# $k$ the mean return, the share of cars that reach the flag, and the mean cost per step (what the actions
# cost, without the goal's $+100$). The check runs it for $k \in \{1, 5, 10, 25, 50, 100, 250, 999\}$
# with 200 cars per $k$ (fast mode: 50). How do the return and the share of cars at the flag change with
# $k$, and why? Does the cost per step depend on $k$?

# %%
HOLDS = np.array([1, 5, 10, 25, 50, 100, 250, 999])


def held_noise(holds: np.ndarray, per_hold: int, seed: int = 3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(mean return, share at the flag, mean cost per step) for each hold length k, one value per k."""
    raise NotImplementedError("Exercise 2: drive per_hold cars per k with uniform actions held for k steps")


# %% tags=["solution", "hide-cell"]
def held_noise(holds: np.ndarray, per_hold: int, seed: int = 3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(mean return, share at the flag, mean cost per step) for each hold length k, one value per k."""
    hold = np.repeat(holds, per_hold)  # the k of every car
    cars = BatchedMountainCar(seeds=range(len(hold)))
    for i in range(cars.num_envs):
        cars.reset(i)
    draws = np.random.default_rng(seed).uniform(-1, 1, size=(999, cars.num_envs))  # car i: draws[t // k_i, i]
    total, length = np.zeros(cars.num_envs), np.zeros(cars.num_envs)
    reached = np.zeros(cars.num_envs, dtype=bool)
    running = np.arange(cars.num_envs)
    t = 0
    while len(running):
        _, reward, terminated, truncated = cars.step(draws[t // hold[running], running][:, None], running)
        total[running] += reward
        reached[running] |= terminated
        length[running] += 1
        running = running[~(terminated | truncated)]
        t += 1
    cost_per_step = -(total - 100 * reached) / length  # what the actions cost, without the goal's +100
    per_k = lambda x: x.reshape(len(holds), per_hold).mean(axis=1)  # noqa: E731
    return per_k(total), per_k(reached.astype(float)), per_k(cost_per_step)


# %% tags=["check"]
hold_return, hold_success, hold_cost = held_noise(HOLDS, budget(full=200, fast=50))
for row in zip(HOLDS, hold_return, hold_success, hold_cost):
    print("k = {:3d}: mean return {:6.1f}, reached the flag {:.2f}, cost per step {:.4f}".format(*row))
assert len(hold_return) == len(hold_success) == len(hold_cost) == len(HOLDS), "one value per hold length k"
assert np.allclose(hold_cost, 0.1 / 3, rtol=0.2), \
    f"the cost per step of a uniform action is 0.1/3 ≈ 0.033 whatever k; got {hold_cost.round(4)}"
# the measured shape of the answer (which holds reach the flag) is the discussion's: hidden from the student's copy
### BEGIN HIDDEN TESTS
assert hold_success[0] == 0 and hold_success[-1] == 0, "single-step noise and one constant push never reach the flag"
assert HOLDS[np.argmax(hold_success)] in (25, 50) and hold_success.max() > 0.5, \
    "holding an action for about half a swing (25-50 steps) should bring most cars to the flag"
matched = np.isin(HOLDS, (10, 25, 50))  # the holds whose time scale matches the swing
assert hold_success[matched].min() > 0.6 > hold_success[~matched].max(), \
    f"holds of 10 to 50 steps should bring most cars to the flag and no other hold should; got {hold_success.round(2)}"
assert hold_success[HOLDS == 25][0] > 0.8 and hold_success[HOLDS == 250][0] < 0.2, \
    "with k = 25 about nine cars in ten should reach the flag, with k = 250 about one in ten at most"
assert np.isclose(hold_return[0], -999 * 0.1 / 3, rtol=0.05) and hold_return[HOLDS == 25][0] > 0, \
    "k = 1 never reaches the flag and pays 999 steps of 0.1/3 (about -33); k = 25 reaches it and ends positive"
rising, falling = HOLDS <= 25, HOLDS >= 50
for measure in (hold_return, hold_success):
    assert np.all(np.diff(measure[rising]) > 0) and np.all(np.diff(measure[falling]) < 0), \
        "return and success should rise with k up to 25 and fall beyond 50"
### END HIDDEN TESTS

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# Both rise with $k$ up to $k \approx 25$ and fall again beyond $k \approx 50$. With $k = 1$ no car
# reaches the flag (as in §1.6) and the mean return is about $-33$: 999 steps at a cost of $0.1/3$ each.
# With $k = 25$ about nine cars in ten do, and the mean return turns positive: the flag's +100 outweighs the
# cost. With $k = 999$ (one constant push per episode) none does.
#
# The cost per step is about $0.1/3$ for every $k$: each action is still uniform in $[-1, 1]$, and holding
# it changes only how the actions are correlated in time, not how large they are. What changes is whether
# the pushes add up. Near the bottom of the valley the car is a pendulum: $\Delta v \approx -0.0075\,(x -
# x_0)$, which swings with a period of $2\pi/\sqrt{0.0075} \approx 73$ steps. Single-step pushes
# ($k = 1$) average out long before they move the car. A push held for 25 to 50 steps, about half a swing,
# stays with the motion for much of each half swing and pumps energy into it, much as bang-bang does. A
# push held for hundreds of steps is a constant force. Like "full right" in §1.2, it only shifts where the
# car rocks.
#
# So correlated exploration helps when its time scale matches the swing: holds of about 10 to 50 steps
# here, which bring most cars to the flag. Longer holds fail again: with $k = 250$ at most about one car in
# ten reaches it, with $k = 999$ none.
# Correlation alone is no cure. DDPG's Ornstein–Uhlenbeck noise (chapter 5) is temporally correlated too,
# but the Mountain Car preset's keeps a deviation for about $1/(\kappa\,dt) \approx 667$ steps, two thirds of
# an episode: on this scale it is a slowly drifting push, like the holds of hundreds of steps, and chapter 5
# shows that it alone does not bring the car to the flag.
# :::

# %% [markdown]
# ### Exercise 3: a shorter time limit [2 points]
#
# Under a time limit of $T$ steps, the random policy's expected return-to-go $\mathbb{E}[R_t]$ falls
# short of the value without a limit, $-0.1/3/(1-\gamma)$, near the end of the episode. Complete
# `expected_return_to_go(limit)`, $\mathbb{E}[R_t]$ for $t = 0, \dots, T-1$, and `clock_share(limit)`,
# the share of the steps whose target is *clock-dependent*: $\mathbb{E}[R_t]$ more than 10 % off the value
# without a limit. The check compares the first with 50 seeded episodes (fast mode: 20) under
# `make_env("mountaincar", max_episode_steps=200)`. What share of the steps is clock-dependent with the
# 200-step limit, and what share with the default 999 steps?

# %%
STEP_COST, NO_LIMIT = 0.1 / 3, -0.1 / 3 / (1 - GAMMA)  # a uniform action's mean cost; the value without a limit

short = make_env("mountaincar", max_episode_steps=200)
assert short.spec.max_episode_steps == 200
short_eps = [run_episode(short, uniform_random(short, seed), seed) for seed in range(budget(full=50, fast=20))]
short.close()
assert all(ep["truncated"] and not ep["terminated"] and len(ep["reward"]) == 200 for ep in short_eps)
g_short = np.array([returns_to_go(ep["reward"]) for ep in short_eps])  # [episodes, 200]


def expected_return_to_go(limit: int) -> np.ndarray:
    """E[R_t] of the random policy for t = 0 .. limit-1, when the time limit ends the episode."""
    raise NotImplementedError("Exercise 3: the expected return-to-go of the random policy under a time limit")


def clock_share(limit: int) -> float:
    """Share of the steps whose expected return-to-go is more than 10 % off the value without a limit."""
    raise NotImplementedError("Exercise 3: count the clock-dependent steps")


# %% tags=["solution", "hide-cell"]
def expected_return_to_go(limit: int) -> np.ndarray:
    """E[R_t] of the random policy for t = 0 .. limit-1, when the time limit ends the episode."""
    left = limit - np.arange(limit)  # steps left, this one included
    return -STEP_COST * (1 - GAMMA ** left) / (1 - GAMMA)


def clock_share(limit: int) -> float:
    """Share of the steps whose expected return-to-go is more than 10 % off the value without a limit."""
    return float(np.mean(np.abs(expected_return_to_go(limit) - NO_LIMIT) > 0.1 * abs(NO_LIMIT)))


# %% tags=["check"] mystnb={"image": {"alt": "Return-to-go of a random policy on Mountain Car against the step: one episode, the mean of many with a 200-step limit, the expectations for 200 and 999 steps, and the value without a limit."}}
assert np.shape(expected_return_to_go(200)) == (200,), "one expected return per step of the episode"
assert np.abs(g_short.mean(axis=0) - expected_return_to_go(200)).max() < 0.3, \
    "expected_return_to_go(200) should follow the mean return-to-go of the measured 200-step episodes"
assert abs(expected_return_to_go(100_000)[0] - NO_LIMIT) < 1e-9, "a very long limit gives the value without one"
### BEGIN HIDDEN TESTS
# γ^(steps left) > 0.1 for the last ⌊ln 0.1 / ln γ⌋ = 229 steps of an episode
assert clock_share(999) == 229 / 999 and clock_share(200) == 1.0, \
    f"clock_share(999) = {clock_share(999)} (expected 229/999), clock_share(200) = {clock_share(200)} (expected 1)"
### END HIDDEN TESTS
print(f"clock-dependent steps: {clock_share(200):.0%} with a 200-step limit, {clock_share(999):.0%} with 999 steps")
print(f"E[R_0] with 200 steps: {expected_return_to_go(200)[0]:.2f}; without a limit: {NO_LIMIT:.2f}")

fig, ax = plt.subplots(figsize=(9, 3.4))
ax.plot(g_short[0], lw=0.8, color="C0", alpha=0.5, label="$R_t$ of one episode, 200-step limit")
ax.plot(g_short.mean(axis=0), color="C0", label=f"mean of {len(short_eps)} episodes, 200-step limit")
ax.plot(expected_return_to_go(200), "C1--", label="expectation, 200-step limit")
ax.plot(expected_return_to_go(999), "C3--", lw=1, label="expectation, 999-step limit")
ax.axhline(NO_LIMIT, color="C2", ls=":", label="value without a time limit")
ax.axhspan(1.1 * NO_LIMIT, 0.9 * NO_LIMIT, color="C2", alpha=0.15, label="within 10 % of it")
ax.set(xlabel="step t", ylabel="$R_t$", title="random policy on Mountain Car: return-to-go and the time limit")
ax.legend(fontsize=8, loc="upper center")
fig.tight_layout()
plt.show()

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# Under the limit, $\mathbb{E}[R_t] = -\frac{0.1/3}{1-\gamma}\,(1 - \gamma^{T-t})$, so it is off the
# value without a limit by the fraction $\gamma^{T-t}$. That fraction exceeds 10 % for the last
# $\ln 0.1/\ln 0.99 \approx 229$ steps of an episode. With 999 steps that is about 23 % of the
# episode. With 200 steps it is every step. Even $R_0$ starts at about $-2.9$ instead of $-3.3$, because
# $\gamma^{200} \approx 0.13$. In the figure, the orange curve never enters the green band, while the
# 999-step curve stays in it until about step 770. A critic that treats this time limit as terminal
# sees clock-dependent targets everywhere, not only at the end, so bootstrapping at truncation matters
# more the shorter the limit is relative to the horizon $1/(1-\gamma) = 100$.
# :::

# %% [markdown]
# ### Exercise 4: hovering [4 points]
#
# Complete `hover(height)`, a Lunar Lander policy that hovers: it keeps the lander level and its height
# $y$ roughly constant until the 1000-step time limit. The check runs it on seeds 0, 1 and 2 and uses
# `lunar_decomposition` to test the claim of §1.5 that hovering until the time limit costs more in fuel
# than the 100 points of a crash, about `HOVER_FUEL` per frame. It also compares your hover's whole return,
# undiscounted and discounted, with that of doing nothing (which crashes) on the same seeds. Does the
# claim make hovering the worse choice? (Hint: gymnasium's `heuristic` controller, imported in §1.3, holds
# a target angle and a target height with two proportional-derivative terms.)

# %%
def hover(height: float):
    """A policy (obs -> action) that holds y near `height` and the lander level until the time limit."""
    raise NotImplementedError("Exercise 4: write a hovering controller for Lunar Lander")


# %% tags=["solution", "hide-cell"]
def hover(height: float):
    """Hold y near `height` with the main engine and the lander level with the side engines (PD control)."""
    def policy(obs: np.ndarray) -> np.ndarray:
        x, y, vx, vy, angle, spin = obs[:6]
        angle_target = np.clip(0.5 * x + 1.0 * vx, -0.4, 0.4)  # lean against horizontal drift, as the heuristic
        angle_todo = (angle_target - angle) * 0.5 - spin * 1.0
        hover_todo = (height - y) * 0.5 - vy * 0.5
        return np.clip([hover_todo * 20 - 1, -angle_todo * 20], -1, 1).astype(np.float32)
    return policy


# %% tags=["check"]
rows = ["| seed | policy | steps | engines | shaping | final | return | discounted $R_0$ |",
        "|---|---|---|---|---|---|---|---|"]
for seed in range(3):
    hovering, idle_lander = run_episode(lunar, hover(1.0), seed), lunar_runs["do nothing"][seed]
    assert hovering["truncated"] and not hovering["terminated"] and len(hovering["reward"]) == 1000, \
        f"seed {seed}: a hover lasts until the 1000-step limit (this one ended after {len(hovering['reward'])} steps)"
    assert hovering["obs"][500:, 1].std() < 0.02, f"seed {seed}: y should stay roughly constant over the second half"
    hp, ip = lunar_decomposition(hovering), lunar_decomposition(idle_lander)
    assert -hp["engines"] > 100 and -hp["engines"] / 1000 > 0.9 * HOVER_FUEL, \
        f"seed {seed}: the fuel bill ({-hp['engines']:.0f}) should beat the crash penalty and be set by gravity"
    assert idle_lander["terminated"] and ip["outcome"] == -100
    for name, ep, p in [("hover", hovering, hp), ("do nothing", idle_lander, ip)]:
        rows.append(f"| {seed} | {name} | {len(ep['reward'])} | {p['engines']:.1f} | {p['shaping']:.1f} | "
                    f"{p['outcome']:+.0f} | {ep['reward'].sum():.1f} | {discounted_return(ep['reward']):.1f} |")
display(Markdown("\n".join(rows)))

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# The policy is gymnasium's heuristic with a fixed target height. It settles at $y \approx 0.88$ (with no
# integral term, the controller settles short of its target) and stays there until the limit. Its
# engines cost about 170 points, about 0.17 per frame, the price of holding the lander against gravity
# computed in §1.5. So the claim holds for the *fuel*: hovering until the limit pays more than the 100 of
# a crash.
#
# It does not follow that hovering is the worse choice. The shaping term pays the hovering lander for
# coming down from the start and stopping, and the crash pays $-100$ on top of its own shaping. On these
# seeds hovering's return is 10 to 70 points higher. Discounted, the difference is larger still:
# the fuel is spread over 1000 steps, so it weighs only about $0.17/(1-\gamma) \approx 17$ from the
# start, while the crash's $-100$ comes within a hundred steps and weighs about half its face value. So
# an agent can learn to hover rather than crash, and then it stays in the air: hovering is another
# local optimum, with the landing bonus still out of reach.
# :::

# %% [markdown]
# ## Quiz
#
# Questions to answer without running code (the answers are in the instructor's edition).
#
# 1. Write the return $R_t$ as a recursion. With $\gamma = 0.99$, about how many steps ahead does the agent
#    look?
# 2. What separates `terminated` from `truncated`, and which of the two justifies dropping the bootstrap term?
# 3. Why does a random policy on Mountain Car earn less than doing nothing?
# 4. What sets the fuel bill of a hovering Lunar Lander?

# %% [markdown] tags=["quiz-answers"]
# :::{admonition} Answers
# :class: dropdown
#
# 1. $R_t = r_t + \gamma R_{t+1}$. The horizon is about $1/(1-\gamma) = 100$ steps.
# 2. `terminated`: the MDP itself ended (a goal, a crash). `truncated`: the time limit stopped the episode.
#    Only a termination justifies it. The authors' code, and `minimm` by default
#    (`bootstrap_truncation=False`), also treat the time limit as terminal.
# 3. Every action costs $0.1\,a^2$ per step, and the +100 waits behind a coordinated swing that random actions
#    almost never make. A random policy pays the cost without the reward, so "do nothing" (return 0) is the
#    local optimum a learner slides into.
# 4. Gravity. Holding the lander up takes a fixed thrust on average, about 0.17 of reward per frame, however
#    the engine is pulsed.
# :::
