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
# # E. Training many agents at once
#
# The paper's Mountain Car table alone needs 40 training runs (four agents, ten seeds), each of 1,000
# episodes of up to 999 steps with one update per step. Run one after the other, each agent spends most of
# its time not computing but *waiting on the framework*: the networks are so small that launching an
# operation costs more than doing it. `minimm` therefore trains a whole population of independent agents
# at once, stacked on a leading axis. This chapter shows what that axis is, shows that it changes nothing
# in what any agent computes, and measures what it buys.
#
# **Learning objectives.** After this chapter you can
#
# - find the population axis $P$ in every network, optimiser, replay buffer, noise process and environment
#   batch of `minimm`, and say what shape each has;
# - explain the three reasons why agent $i$ of a population follows the trajectory of agent $i$ trained
#   alone: its own random generators, masked updates, and batched products that keep rows apart;
# - check that claim numerically in float64, and tell the float32 rounding drift from a real difference;
# - measure agent-steps per second against $P$ on your machine, timing only the steady state.

# %% tags=["hide-input"]
import time

import matplotlib.pyplot as plt
import numpy as np
import torch

from minimm.agent.population import PopulationAgent
from minimm.book import budget, fast_mode
from minimm.kinds import AGENT_KINDS
from minimm.presets import preset
from minimm.core.networks import init_mlp, layers, linear, mlp_forward
from minimm.core.optim import adam_init, adam_step
from minimm.core.rng import STREAMS, agent_generators
from minimm.envs import make_population_env
from minimm.run.hooks import EachEpisode
from minimm.run.trainer import Trainer, training_step
from minimm.figures import use_column_figures

use_column_figures()  # every figure at the column's width, its text at least 9 pt

torch.set_num_threads(1)  # one thread: these networks are too small for a second one to help
torch.manual_seed(0)
np.random.seed(0)
print("fast mode:", "on (MINIMM_FAST=1): small budgets" if fast_mode() else "off: the full budgets below")

# %% [markdown]
# ## E.1 Background: where one agent's time goes
#
# One DDPG update of a Mountain Car agent with a forward model and a meta-critic is a few hundred tensor
# operations (forward passes, gradients, four Adam steps, two soft updates) on matrices of at most
# $64 \times 50$. Each operation costs PyTorch a few microseconds to dispatch, whatever its size; the
# arithmetic inside is a small part of that. Measured on the machine the book's results were made on (2
# cores, Intel Xeon), more than 90 % of a single agent's step is such overhead.
#
# The way out is to make each operation do more work. Give every tensor a leading axis of $P$ agents,
# replace each matrix product $x W + b$ by a *batched* product (one per agent, all in one call), and one
# update of the population costs about as many dispatches as one update of one agent. The agents share
# nothing but the arrays they are stored in.

# %% [markdown]
# ## E.2 The population axis
#
# A population is a list of configurations, one per agent; they may differ in `agent` (the kind of
# Table I), `seed` and `episodes`, and must agree on everything else. Here is a small mixed one: one agent
# of each kind.

# %%
configs = [preset("mountaincar", kind, seed=s, compile=False) for s, kind in enumerate(AGENT_KINDS)]
env = make_population_env("mountaincar", [100 + s for s in range(len(configs))])
agent = PopulationAgent(configs, env.observation_dim, env.action_dim)
P = agent.population
print(f"P = {P} agents: {list(zip(agent.kinds, agent.seeds))}")
for name, params in agent.nets.items():
    spec = agent.specs[name.removesuffix("_target")]
    print(f"nets[{name!r:16s}] {str(list(params.shape)):12s} = [P, n_params], n_params = {spec.n_params}")

# %% [markdown]
# Each network is **one flat tensor** `[P, n_params]`. The layers are views into it:
# `minimm.core.networks.layers` cuts out weights `[P, in, out]` and biases `[P, 1, out]`, without copying. One
# tensor per network keeps the optimiser to a handful of large operations instead of one per layer.

# %%
view = layers(agent.nets["actor"], agent.specs["actor"])
for key, tensor in view.items():
    print(f"actor {key}: {list(tensor.shape)}")
# Views, not copies: they share the flat tensor's memory.
assert all(t.untyped_storage().data_ptr() == agent.nets["actor"].untyped_storage().data_ptr() for t in view.values())

# %% [markdown]
# The same axis runs through everything else an agent owns: the Adam moments and step counters, the
# replay buffer (one ring of `capacity` rows per agent, each row $[s, a, r, s', \text{done}]$), the
# exploration noise's state, and the environments, which take and return one row per agent.

# %%
print("Adam state of the critic: m", list(agent.opt["critic"]["m"].shape), " v", list(agent.opt["critic"]["v"].shape),
      " t", list(agent.opt["critic"]["t"].shape), "(one step counter per agent)")
print("replay buffer data:", list(agent.buffer.data.shape), "= [P, capacity, width]; columns",
      {k: (v.start, v.stop) for k, v in agent.buffer.columns.items()})
print("Ornstein-Uhlenbeck noise state:", list(agent.noise.x.shape), "= [P, action_dim]")
print("random generators:", len(agent.generators), "agents ×", list(agent.generators[0]))
obs = np.stack([env.reset(i) for i in range(P)])
action = agent.act(obs, np.arange(P), explore=True)
next_obs, reward, terminated, truncated = env.step(action, np.arange(P))
print("environment batch: obs", obs.shape, " action", action.shape, " reward", reward.shape)
assert agent.buffer.data.shape == (P, configs[0].buffer_size, 2 * 2 + 1 + 1 + 1)

# %% [markdown]
# A forward pass is `minimm.core.networks.mlp_forward`: inputs `[P, B, in]` go through `minimm.core.networks.linear`,
# which computes $b_i + x_i W_i$ for every $i$ in one call (a `torch.bmm` and a bias add; for a first layer
# with only 2 or 3 inputs, a sum of products, which is faster on the CPU). Acting uses $B = 1$ (one state per agent), an update
# uses the minibatch $B = 64$.

# %%
states = torch.as_tensor(obs).unsqueeze(1)                       # [P, 1, 2]: one state per agent
print("actor on one state each:", list(mlp_forward(agent.nets["actor"], agent.specs["actor"], states).shape))
batch = agent.buffer.data.new_zeros(P, 64, 2)                     # [P, B, 2]: a minibatch per agent
print("actor on a minibatch each:", list(mlp_forward(agent.nets["actor"], agent.specs["actor"], batch).shape))

# %% [markdown]
# ## E.3 Why it is exact
#
# "Agent $i$ of a population does what agent $i$ alone does" rests on three things.
#
# **1. Every random number comes from the agent's own generators.** `minimm.core.rng.agent_generators(seed)`
# derives one NumPy generator per purpose (initial weights, exploration noise, replay sampling, ...) from
# the seed alone, with `SeedSequence(seed, spawn_key=(k,))`. Agent $i$'s draws do not depend on how many
# agents sit beside it, or in what order. So a population and a lone agent start from the same weights, bit
# for bit:

# %%
print("streams per agent:", STREAMS)
for i, c in enumerate(configs):
    alone = PopulationAgent([c], env.observation_dim, env.action_dim)
    for name in agent.nets:
        assert torch.equal(agent.nets[name][i], alone.nets[name][0]), (c.agent, name)
# The init stream is drawn in a fixed order whatever the kind: one seed, one starting actor and critic.
by_hand = init_mlp(agent.specs["actor"], [agent_generators(configs[2].seed)["init"]], agent.dtype)
assert torch.equal(by_hand[0], agent.nets["actor"][2])
print("every agent of the population starts exactly as it would alone")

# %% [markdown]
# **2. Batched products keep rows apart.** In $b_i + x_i W_i$ agent $i$'s output reads only agent $i$'s
# input and weights. Change agent 1's weights and no other agent's output moves, not even in the last bit:

# %%
gen = torch.Generator().manual_seed(0)
x = torch.randn(P, 64, 30, generator=gen)
W = torch.randn(P, 30, 20, generator=gen)
b = torch.randn(P, 1, 20, generator=gen)
stacked = linear(x, W, b)
one_by_one = torch.stack([b[i] + x[i] @ W[i] for i in range(P)])
print("stacked vs one by one, max |difference|:", (stacked - one_by_one).abs().max().item())
W_changed = W.clone()
W_changed[1] += 1.0
moved = linear(x, W_changed, b)
assert torch.equal(moved[[0, 2, 3]], stacked[[0, 2, 3]]) and not torch.equal(moved[1], stacked[1])
print("changing agent 1's weights moves agent 1's output only")

# %% [markdown]
# The losses are per agent too. Each module's loss is *summed* over agents, $L = \sum_i L_i(\psi_i)$, with
# $\psi_i$ agent $i$'s parameters of that module, so that one gradient call serves the population; since
# $L_j$ does not depend on $\psi_i$ for $j \ne i$,
# $\partial L / \partial \psi_i = \partial L_i / \partial \psi_i$: every agent gets exactly its own
# gradient. (A *mean* over agents would scale every gradient by $1/P$: Adam would mostly undo that, but
# not exactly, through its $\epsilon_{\rm Adam}$. The sum needs no such luck.)
#
# **3. Updates are masked per agent.** Not every agent updates at every step: a buffer that holds no more
# than one minibatch does not update, and an agent that has finished its episodes while others train has
# to stay as it is. `minimm.core.optim.adam_step` takes a boolean mask `[P]` and leaves the parameters, moments
# and step counter of masked agents untouched:

# %%
params = agent.nets["critic"].clone()
state = adam_init(params)
grads = torch.randn(params.shape, generator=gen)
mask = torch.tensor([True, False, True, True])
new_params, new_state = adam_step(params, grads, state, lr=1e-3, mask=mask)
assert torch.equal(new_params[1], params[1]) and torch.equal(new_state["m"][1], state["m"][1])
assert not torch.equal(new_params[0], params[0])
print("step counters after one masked step:", new_state["t"].tolist())

# %% [markdown]
# ### The proof: a population against each agent alone
#
# Now the whole thing, end to end. We train the mixed population for a few hundred steps and, separately,
# each of its agents alone with its own seed, all in **float64** and without `torch.compile` (so the
# arithmetic is as close to exact as it gets). `Trainer.run(max_agent_steps=n)` stops after `n` agent-steps
# in total, so the population gets $P \cdot n$. We pass `max_episode_steps=50` to `preset` so that episodes
# end often, and a hook (`EachEpisode(function)` calls `function(trainer, agent_index, run)` after every
# episode) keeps a copy of the agent's networks at each episode's end.
#
# One thing to know before comparing. A population that has any motivated agent trains a forward model and
# a meta-critic for *every* agent, its baselines included (it is one batched update; the baseline's
# intrinsic reward is masked to 0, so those modules never reach its critic). A baseline alone trains none.
# So for the baseline we compare the actor and critic (and their targets) only.

# %%
EXACT_STEPS = budget(full=1000, fast=150)   # environment steps per agent; updates start after 64
EPISODE_STEPS = 50


def snapshots_into(store: dict):
    """A function for `EachEpisode` that copies the agent's networks at the end of each of its episodes."""
    def copy_nets(trainer: Trainer, i: int, run) -> None:
        nets = {name: p[i].clone() for name, p in trainer.agent.nets.items()}
        store[(run.config.agent, run.episodes)] = (int(trainer.agent.updates[i]), nets, run.records["test_return"][-1])
    return copy_nets


def population_and_alone(dtype: str) -> tuple[dict, dict]:
    """Train the mixed population, then every agent alone; return both sets of snapshots."""
    cfgs = [preset("mountaincar", kind, seed=s, dtype=dtype, compile=False, max_episode_steps=EPISODE_STEPS)
            for s, kind in enumerate(AGENT_KINDS)]
    together: dict = {}
    alone: dict = {}
    with Trainer(cfgs, hooks=[EachEpisode(snapshots_into(together))]) as trainer:
        trainer.run(max_agent_steps=len(cfgs) * EXACT_STEPS)
    for c in cfgs:
        with Trainer([c], hooks=[EachEpisode(snapshots_into(alone))]) as trainer:
            trainer.run(max_agent_steps=EXACT_STEPS)
    return together, alone


def compared_nets(kind: str) -> list[str]:
    ddpg = ["actor", "critic", "actor_target", "critic_target"]
    return ddpg if kind == "baseline" else ddpg + ["fm", "mc"]


def max_difference(a: dict, b: dict, kind: str, episode: int) -> float:
    return max((a[(kind, episode)][1][n] - b[(kind, episode)][1][n]).abs().max().item() for n in compared_nets(kind))


start = time.perf_counter()
together64, alone64 = population_and_alone("float64")
print(f"float64: population and {len(AGENT_KINDS)} lone agents, {EXACT_STEPS} steps each, "
      f"in {time.perf_counter() - start:.1f} s")
last = EXACT_STEPS // EPISODE_STEPS
for kind in AGENT_KINDS:
    updates = together64[(kind, last)][0]
    print(f"{kind:14s} {updates} updates, max |ψ_population − ψ_alone| = {max_difference(together64, alone64, kind, last):.1e}"
          f" over {', '.join(compared_nets(kind))}")
    assert max_difference(together64, alone64, kind, last) < 1e-10
    assert abs(together64[(kind, last)][2] - alone64[(kind, last)][2]) < 1e-8  # the same test return

# %% [markdown]
# Every agent agrees with its lone self to the rounding of float64, $10^{-16}$ to $10^{-15}$ in the printout
# (fast mode: 150 steps per agent, 86 updates; full mode: 1,000 steps, 936 updates). Why not exactly 0?
# The matrix-product kernels choose how to block and sum by the shapes and memory layout they are given, so
# a stack of four agents may add the same terms in another order than a stack of one. The mathematics is the same; the
# last bit is not always.
#
# The baseline's forward model shows the caveat above: in the population it has been trained, alone it is
# still its initial self.

# %%
fm_pop, fm_alone = together64[("baseline", last)][1]["fm"], alone64[("baseline", last)][1]["fm"]
fm_init = PopulationAgent([preset("mountaincar", "baseline", seed=0, dtype="float64", compile=False)], 2, 1).nets["fm"][0]
assert torch.equal(fm_alone, fm_init) and not torch.equal(fm_pop, fm_init)
print(f"baseline's forward model: alone = its initial weights; in the population it moved by up to "
      f"{(fm_pop - fm_init).abs().max():.1e} (and never reached its critic)")

# %% [markdown]
# ### Float32 rounding drifts
#
# The library trains in float32 by default. There the same comparison does not give $10^{-16}$ but the
# rounding of float32, about $10^{-7}$ relative, and it can grow: Adam divides each step by the square root of
# a running mean of squared gradients, so a parameter whose gradient is tiny takes a full-sized step whose
# direction depends on that tiny gradient's last bits. Rounding differences are amplified, fed back through
# the next actions and the next states, and accumulate. Let us measure how much, for the population against
# the lone agents, and, for scale, for float32 against float64 of the same lone agent.

# %%
start = time.perf_counter()
together32, alone32 = population_and_alone("float32")
print(f"float32 runs in {time.perf_counter() - start:.1f} s")
episodes = np.arange(1, last + 1)
updates_axis = np.array([together64[("gated", k)][0] for k in episodes])
drift = {
    "float64: population vs alone": [max(max_difference(together64, alone64, kind, k) for kind in AGENT_KINDS) for k in episodes],
    "float32: population vs alone": [max(max_difference(together32, alone32, kind, k) for kind in AGENT_KINDS) for k in episodes],
    "float32 vs float64, alone": [max((alone32[(kind, k)][1][n].double() - alone64[(kind, k)][1][n]).abs().max().item()
                                      for kind in AGENT_KINDS for n in compared_nets(kind)) for k in episodes],
}
for label, values in drift.items():
    print(f"{label:30s} after {updates_axis[-1]} updates: {values[-1]:.1e}")
pop32, precision = np.array(drift["float32: population vs alone"]), np.array(drift["float32 vs float64, alone"])
# What holds on every processor: stacking's float32 drift is a last-bit difference amplified by training,
# as float32's own rounding is, so it stays within a factor of two of how far float32 differs from float64
# for the same agent. Where the kernels' last bits make the two trajectories part, both curves reach the
# same size and cross each other; the factor 2 leaves room for that crossing. (An absolute bound would only
# say how soon the kernels of one processor let the trajectories part.)
assert pop32.max() <= 2 * precision.max(), \
    f"float32 stacking drifts by {pop32.max():.1e}, more than twice float32 vs float64 ({precision.max():.1e})"

# %% tags=["hide-input"] mystnb={"image": {"alt": "The largest parameter difference against the number of updates, log scale: population against lone agents in float64 and in float32, and float32 against float64 for lone agents."}}
FLOOR = 1e-18  # a difference of exactly 0 is drawn here (before the first update nothing can differ)
fig, ax = plt.subplots(figsize=(7, 4))
for (label, values), style in zip(drift.items(), ["o-", "s-", "^--"]):
    ax.plot(updates_axis, np.maximum(values, FLOOR), style, label=label)
ax.set(yscale="log", xlabel="updates per agent", ylabel="max |ψ − ψ'| over all agents and networks",
       title="population against lone agents")
ax.legend(fontsize=8)
plt.show()

# %%
from IPython.display import Markdown, display  # noqa: E402

pop64 = np.array(drift["float64: population vs alone"])
n_updates = int(updates_axis[-1])
ratio = precision[-1] / max(pop32[-1], FLOOR)
if ratio >= 2:
    float32_story = (
        f"In this run stacking costs {'far ' if ratio >= 10 else ''}less than float32 itself: after {n_updates} "
        f"updates the population and the lone agents differ by {pop32[-1]:.1e} (squares), float32 and float64 of "
        f"the same agent by {precision[-1]:.1e} (triangles), "
        + (f"{ratio:.0f} times more." if ratio < 100 else f"over {10 ** int(np.log10(ratio)):,} times more."))
else:
    float32_story = (
        f"In this run the two float32 curves meet: after {n_updates} updates the population and the lone agents "
        f"differ by {pop32[-1]:.1e} (squares), as much as float32 and float64 of the same agent "
        f"({precision[-1]:.1e}, triangles). A last-bit difference of the stacked products has been amplified "
        f"into another trajectory, the same divergence that float32 rounding causes on its own.")
display(Markdown(
    f"Read the figure from the bottom. In float64 (circles) the population and the lone agents stay at the "
    f"rounding floor, at most {pop64.max():.1e}. In float32 (squares) they differ by {pop32[0]:.1e} after the "
    f"first episode and by at most {pop32.max():.1e} over the run. The "
    f"triangles compare float32 with float64 for the *same* lone agent: they start at the rounding of the "
    f"initial weights (drawn in float64, then cast) and reach {precision.max():.1e}. " + float32_story +
    "\n\nWhether the two float32 curves stay apart or meet depends on the processor: how its matrix-product "
    "kernels block their sums decides whether and when a stacked product differs from a lone one in the last "
    "bit, and training amplifies any difference that appears, as it amplifies the rounding of float32 itself. "
    "On some processors the curves stay apart over the full budget; on others the population's drift grows to "
    "the size of float32 against float64 and the curves meet. What holds on every processor is "
    "what the cells assert: in float64 stacking is exact up to rounding, and in float32 its drift stays within "
    "a factor of two of how far float32 differs from float64. So over a long float32 run \"the same\" agent "
    "alone and in a population may take different paths, just as it would on another machine or with another "
    "BLAS library. Statistics across seeds, which is all a paper like this one reports, are not affected."))

# %% [markdown]
# ## E.4 How fast
#
# Now the payoff. We time the training loop of a population of $P$ gated agents (the most expensive kind:
# DDPG plus forward model plus meta-critic at every step), as the trainer runs it (`training_step`): act
# with noise, step the environments, `observe` (store and one batched update). One agent-step is one action, one environment
# step, one stored transition and one update of that agent, so the rate is $P \cdot$ steps / second.
#
# Only the **steady state** is timed. The warm-up (the first 64 steps do no update at all, because the
# buffer must hold more than a minibatch, and `torch.compile`, where it is on, compiles at the first call)
# runs first and is not counted. Then each measurement is short: under a second per $P$ in fast mode, three
# seconds in full mode.
#
# **On timings.** The numbers you see are measured on your machine when the chapter runs. The numbers in
# the text come from the book's machine, whose cores other work shared, so the same measurement varied by
# tens of per cent from one run to the next: read the shape of the curve, not its third digit.

# %%
POPULATIONS = [1, 2, 4, 8, 16, 32]
SECONDS = budget(full=3.0, fast=0.75)   # timed steady state per measurement
WARMUP = 70                            # untimed: > 64 steps, so updates have begun
COMPILE_MODES = budget(full=[False, True], fast=[False])
# A cold torch.compile of each new P costs tens of seconds: the compiled curve gets fewer points.
POPULATIONS_OF = {False: POPULATIONS, True: [1, 2, 8, 32]}
print(f"P = {POPULATIONS}, about {SECONDS} s timed each, compile in {COMPILE_MODES}")


def agent_steps_per_second(population: int, compile: bool, seconds: float) -> float:
    """Steady-state agent-steps/s of P gated Mountain Car agents trained together."""
    cfgs = [preset("mountaincar", "gated", seed=s, compile=compile) for s in range(population)]
    envs = make_population_env("mountaincar", list(range(population)))
    pop = PopulationAgent(cfgs, envs.observation_dim, envs.action_dim)
    everyone = np.arange(population)
    obs = np.stack([envs.reset(i) for i in everyone])

    def steps(n: int) -> None:
        nonlocal obs
        for _ in range(n):
            step = training_step(pop, envs, obs, everyone)
            obs = step.next_obs
            for i in np.flatnonzero(step.terminated | step.truncated):
                obs[i] = envs.reset(int(i))
                pop.reset_noise(int(i))

    steps(WARMUP)                                  # not timed
    n, start = 0, time.perf_counter()
    while True:
        steps(10)
        n += 10
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            return population * n / elapsed


rates: dict[bool, dict[int, float]] = {}
for compiled in COMPILE_MODES:
    rates[compiled] = {}
    for p in POPULATIONS_OF[compiled]:
        rates[compiled][p] = agent_steps_per_second(p, compiled, SECONDS)
        print(f"compile={compiled!s:5s} P={p:2d}: {rates[compiled][p]:7.0f} agent-steps/s")

# %% tags=["hide-input"] mystnb={"image": {"alt": "Throughput in agent-steps per second, and the milliseconds per population step, against the population size P."}}
fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 4))
for compiled, by_p in rates.items():
    ps = np.array(list(by_p))
    r = np.array(list(by_p.values()))
    label = "compiled (torch.compile)" if compiled else "eager (compile=False)"
    line, = ax0.plot(ps, r, "o-", label=label)
    ax0.plot(ps, r[0] * ps, ":", color=line.get_color(), label=f"{label}: P × rate at P = 1")
    ax1.plot(ps, 1e3 * ps / r, "o-", color=line.get_color(), label=label)
ax0.set(xscale="log", yscale="log", xlabel="agents in the population P", ylabel="agent-steps / s",
        title="throughput of the whole training loop")
ax1.set(xscale="log", xlabel="agents in the population P", ylabel="ms per step of the whole population",
        title="cost of one population step")
for ax in (ax0, ax1):
    ax.set_xticks(POPULATIONS, [str(p) for p in POPULATIONS])
    ax.legend(fontsize=8)
ax1.set_ylim(bottom=0)
plt.tight_layout()
plt.show()
eager = rates[False]
print(f"eager: P=32 gives {eager[32] / eager[1]:.1f}× the agent-steps/s of P=1")
if True in rates:
    print("compiled / eager:", ", ".join(f"P={p}: {rates[True][p] / eager[p]:.1f}×" for p in rates[True]))

# %% [markdown]
# What to look at. **Right:** one step of the whole population costs about the same for 1, 2 or 4 agents:
# that flat start is the framework's overhead, paid once per step whatever $P$. From about 8 agents on
# the arithmetic itself begins to show and the cost per step grows. **Left:** accordingly, agent-steps per
# second first follow the dotted line "$P$ times the lone agent", then fall behind it; by $P = 32$ a
# population trains about an order of magnitude more agent-steps per second than one agent, on one
# thread, with results that are the same up to rounding.
#
# The eager loop (`compile=False`) is all that fast mode measures. Compiling the update as one graph with
# `torch.compile` (`compile=True`, the library's default) removes much of the remaining overhead: on the
# book's machine, compiled steps were three to seven times faster than eager ones, depending on $P$ and the load, after a
# warm-up of tens of seconds per new $P$. The full budget of this chapter adds that curve (at four values
# of $P$, to keep the compile time down); the benchmark `benchmarks/throughput.py` (`make bench`) measures
# it properly, with fresh processes, longer timed phases, both cores and stable-baselines3 for reference.
# The replication runs use compiled populations.

# %% [markdown]
# ## Summary
#
# - Every tensor an agent owns has a leading axis of $P$ agents: networks `[P, n_params]` with layer views
#   `[P, in, out]`, Adam states, the replay buffer `[P, capacity, width]`, the noise state, the environment
#   batch.
# - Agent $i$ of a population does what agent $i$ alone does: its own generators, per-agent losses summed so
#   each gets its own gradient, masked updates, batched products that keep rows apart. In float64 the two
#   agree to the rounding of float64; in float32 they may drift apart, within a factor of two of how far
#   float32 differs from float64.
# - Stacking turns per-operation overhead into useful work: agent-steps per second grow nearly in
#   proportion to $P$ at first.

# %% [markdown]
# ## Exercises
#
# Each exercise gives you a function to complete: its body raises `NotImplementedError` until you write
# it. The solution cell after it is hidden in the book and removed from the student notebooks; the check
# cell below it calls your function by name and tests it against `minimm` or a known answer.
#
# ### Exercise 1: one agent's weights, everyone's actions [2 points]
#
# Complete `changed_by_nudge(agent, states, who, delta)`: add `delta` to every actor parameter of agent
# `who` of the population `agent` (section E.2), compute noise-free actions for all agents on `states`
# (one state per agent), put the population back as it was, and return the indices of the agents whose
# action changed. The check nudges several agents in turn: only the nudged one may move.

# %%
def changed_by_nudge(agent: PopulationAgent, states: np.ndarray, who: int, delta: float) -> list[int]:
    """Indices of the agents whose noise-free action changes when agent ``who``'s actor moves by ``delta``;
    the population's weights are left exactly as they were."""
    raise NotImplementedError("Exercise 1: nudge one agent's actor and compare everyone's actions")


# %% tags=["solution", "hide-cell"]
def changed_by_nudge(agent: PopulationAgent, states: np.ndarray, who: int, delta: float) -> list[int]:
    """Indices of the agents whose noise-free action changes when agent ``who``'s actor moves by ``delta``;
    the population's weights are left exactly as they were."""
    everyone = np.arange(agent.population)
    before = agent.act(states, everyone, explore=False)
    saved = agent.nets["actor"].clone()
    agent.nets["actor"][who] += delta
    after = agent.act(states, everyone, explore=False)
    agent.nets["actor"] = saved  # put the population back as it was
    return np.flatnonzero((before != after).any(axis=1)).tolist()


# %% tags=["check"]
states_np = np.stack([env.reset(i) for i in range(P)])
actor_before = agent.nets["actor"].clone()
for who in (2, 0, P - 1):
    changed = changed_by_nudge(agent, states_np, who, 0.1)
    assert list(changed) == [who], f"nudging agent {who} changed the actions of agents {list(changed)}"
    assert torch.equal(agent.nets["actor"], actor_before), "changed_by_nudge must put the population back as it was"
assert list(changed_by_nudge(agent, states_np, 1, 0.0)) == [], "a nudge of 0 changes nothing"
print("nudging one agent's actor changes that agent's action only:", [changed_by_nudge(agent, states_np, w, 0.1)
                                                                    for w in range(P)])

# %% [markdown]
# ### Exercise 2: masks and step counters [3 points]
#
# Complete `masked_counters(params, masks, seed)`: starting from `adam_init(params)`, make one Adam step per
# mask in `masks` (1 = this agent steps) with random gradients, and return each agent's step counter
# afterwards and the agents whose parameters are still exactly their initial values. The check runs it on
# the population's critics with the masks `[1, 1, 0, 0]`, `[1, 0, 1, 0]`, `[0, 0, 0, 0]`. Why does each
# agent need its own counter?

# %%
def masked_counters(params: torch.Tensor, masks: list[list[int]], seed: int = 0) -> tuple[list[int], list[int]]:
    """(each agent's Adam step counter after one masked step per mask, the agents whose parameters never moved)."""
    raise NotImplementedError("Exercise 2: masked Adam steps with minimm.core.optim.adam_step")


# %% tags=["solution", "hide-cell"]
def masked_counters(params: torch.Tensor, masks: list[list[int]], seed: int = 0) -> tuple[list[int], list[int]]:
    """(each agent's Adam step counter after one masked step per mask, the agents whose parameters never moved)."""
    rng = torch.Generator().manual_seed(seed)
    p, s = params, adam_init(params)
    for m in masks:
        g = torch.randn(p.shape, generator=rng, dtype=p.dtype)
        p, s = adam_step(p, g, s, lr=1e-3, mask=torch.tensor(m, dtype=torch.bool))
    untouched = [i for i in range(len(params)) if torch.equal(p[i], params[i])]
    return [int(t) for t in s["t"].tolist()], untouched


# %% tags=["check"]
critics = agent.nets["critic"].clone()
counters, untouched = masked_counters(critics, [[1, 1, 0, 0], [1, 0, 1, 0], [0, 0, 0, 0]])
print("step counters:", list(counters), " agents never stepped:", list(untouched))
assert list(counters) == [2, 1, 1, 0], f"each agent counts its own steps: expected [2, 1, 1, 0], got {list(counters)}"
assert list(untouched) == [3], f"only agent 3 was never stepped, got {list(untouched)}"
assert masked_counters(critics, [[0, 1, 1, 1], [0, 0, 0, 1]], seed=5) == ([0, 1, 1, 2], [0])
assert torch.equal(critics, agent.nets["critic"]), "masked_counters must not change the parameters it was given"

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# The counters are `[2, 1, 1, 0]`: each agent counts only its own steps, and only agent 3, never stepped,
# keeps its initial parameters. Adam's bias correction divides by $1 - \beta^t$ with the agent's *own*
# $t$: an agent whose first update comes late (its buffer filled later, say) must still see $t = 1$ at its
# first step, or its first steps would be far too small. A shared counter would make an agent's update
# depend on its neighbours.
# :::

# %% [markdown]
# ### Exercise 3: overhead and marginal cost [2 points]
#
# Model the cost of one population step as $t(P) = a + bP$: $a$ is the overhead paid once per step, $b$ the
# cost of one more agent. Complete `fit_overhead(populations, rates)`: from agent-steps/s measured at each
# $P$, fit $a$ and $b$ by least squares on the seconds per population step $P / \text{rate}$. The check
# tests it on rates made from a known $a$ and $b$ and then fits the eager measurements of section E.4. How
# large is the overhead compared with the cost of one agent, and what rate does the model predict as $P$
# grows without bound?

# %%
def fit_overhead(populations: list[int], rates: list[float]) -> tuple[float, float]:
    """(a, b) in seconds: the least-squares line through P / rate(P) = a + b·P."""
    raise NotImplementedError("Exercise 3: fit the overhead a and the per-agent cost b")


# %% tags=["solution", "hide-cell"]
def fit_overhead(populations: list[int], rates: list[float]) -> tuple[float, float]:
    """(a, b) in seconds: the least-squares line through P / rate(P) = a + b·P."""
    ps = np.asarray(populations, dtype=float)
    b_fit, a_fit = np.polyfit(ps, ps / np.asarray(rates, dtype=float), 1)
    return float(a_fit), float(b_fit)


# %% tags=["check"]
made_up_rates = [p / (2e-3 + 1e-4 * p) for p in POPULATIONS]  # a = 2 ms per step, b = 0.1 ms per agent
a_known, b_known = fit_overhead(POPULATIONS, made_up_rates)
assert np.isclose(a_known, 2e-3, rtol=1e-6) and np.isclose(b_known, 1e-4, rtol=1e-6), \
    f"rates made from a = 2e-3, b = 1e-4 must give them back, got a = {a_known:.3g}, b = {b_known:.3g}"
noisy = [r * f for r, f in zip(made_up_rates, (1.1, 0.9, 1.05, 0.95, 1.0, 1.02))]
a_noisy, b_noisy = fit_overhead(POPULATIONS, noisy)
ps = np.array(POPULATIONS, dtype=float)
assert np.allclose([b_noisy, a_noisy], np.polyfit(ps, ps / np.array(noisy), 1)), "not the least-squares line"
a_fit, b_fit = fit_overhead(list(eager), list(eager.values()))
print(f"a = {1e3 * a_fit:.2f} ms per step (overhead), b = {1e3 * b_fit:.3f} ms per agent")
print(f"overhead / one agent's share = {a_fit / b_fit:.1f}; limit of the rate 1/b = {1 / b_fit:.0f} agent-steps/s")

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# On the book's machine the overhead $a$ was worth ten or more agents' marginal cost $b$: with $P = 1$
# nearly all of a step is overhead, which is why stacking pays. The rate $P/(a + bP)$ tends to $1/b$ as $P$ grows:
# once the arithmetic dominates, more agents cost proportionally more time and the rate stops growing
# (measured rates at large $P$ may even dip a little, as the arrays leave the processor's caches). The
# numbers are noisy on a shared machine; the fit can be off by tens of per cent, its shape cannot.
# :::

# %% [markdown]
# ## Quiz
#
# Questions to answer without running code (the answers are in the instructor's edition).
#
# 1. What is the population axis?
# 2. Why does agent $i$ of a population do what agent $i$ alone does?
# 3. Why do agent-steps per second grow nearly in proportion to $P$ at first?

# %% [markdown] tags=["quiz-answers"]
# :::{admonition} Answers
# :class: dropdown
#
# 1. A leading axis of $P$ agents on every tensor an agent owns: networks, Adam states, replay buffer, noise
#    state, environment batch.
# 2. It has its own generators; the per-agent losses are summed, so each agent gets its own gradient; updates
#    are masked per agent; batched products keep the rows apart. In float64 the two agree to float64's
#    rounding.
# 3. A step costs a fixed overhead per operation plus a share per agent. While the overhead dominates, adding
#    agents turns it into useful work almost for free.
# :::
