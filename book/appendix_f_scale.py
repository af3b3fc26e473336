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
# # F. Replicating at scale
#
# A replication of the paper is a grid of runs, every agent with every seed; on one core of the machine the
# book's results were made on (2 cores, Intel Xeon) the paper's Half Cheetah grid would take days (section
# F.5). The work is easy to share out,
# because the runs are independent, but a single run cannot be shared: each of its steps starts from the
# update before it.
#
# This chapter moves `minimm replicate` from one machine's worker processes to a cluster with
# [Ray](https://docs.ray.io), the Python library for running tasks on many machines. It shows what the
# cluster is given to do, checks that the records do not change, and estimates what more cores buy.
#
# **Learning objectives.** After this chapter you can
#
# - say what the cluster's unit of work is (a population of runs, one Ray task of one CPU), how the grid is
#   split into populations, and why more cores than runs do not help;
# - explain why a worker killed mid-run loses at most about a minute of work: Ray retries its task, and the
#   retry continues every run of the population from its last checkpoint;
# - start a Ray cluster by hand or under SLURM, run the paper-scale Half Cheetah grid on it, and bring the
#   results back into the book;
# - project a grid's wall time from a measured rate per core, and say what that projection assumes.

# %% tags=["hide-input"]
import json
import os
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import torch

from minimm.book import book_results, budget, fast_mode
from minimm.envs import make_population_env
from minimm.errors import ResultsError
from minimm.grid.experiment import latest_measured_session
from minimm.grid.local import replicate
from minimm.grid.plan import make_grid
from minimm.grid.ray_backend import INSTALL_HINT, plan_populations, replicate_ray, start_ray, train_population
from minimm.paper.facts import PAPER_AGENTS
from minimm.run.records import load_experiment, run_name
from minimm.figures import use_column_figures

use_column_figures()  # every figure at the column's width, its text at least 9 pt

torch.set_num_threads(1)  # one thread: these networks are too small for a second one to help
np.random.seed(0)
os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # Ray sends nothing anywhere
print("fast mode:", "on (MINIMM_FAST=1): a tiny grid" if fast_mode() else "off: the full budgets below")

# %% [markdown]
# ## F.1 What the paper's grids cost
#
# A grid is every agent of Table II trained with every seed; one agent-step is one environment step and one
# update of that agent (appendix E). Each training episode is followed by a test episode, so the physics
# runs about twice as many steps again, but the updates are what cost most. The most a grid can take is
# runs × episodes × the environment's time limit:

# %%
cost = {}
for env in ("mountaincar", "lunarlander", "halfcheetah"):
    grid = make_grid(env)
    limit = make_population_env(env, [0]).max_episode_steps
    cost[env] = len(grid.configs) * grid.configs[0].episodes * limit
    print(f"{env:12s} {len(PAPER_AGENTS[env])} agents × {len(grid.configs) // len(PAPER_AGENTS[env])} seeds "
          f"= {len(grid.configs):2d} runs × {grid.configs[0].episodes:,} episodes × up to {limit:,} steps "
          f"= {cost[env] / 1e6:5.1f} M agent-steps at most")
HALFCHEETAH_STEPS = cost["halfcheetah"]
assert HALFCHEETAH_STEPS == 5 * 3 * 6000 * 1000  # 90 M: Half Cheetah's episodes always last 1,000 steps

# %% [markdown]
# Mountain Car and Lunar Lander episodes usually end early once an agent has learnt; Half Cheetah's never
# do, so its 90 million agent-steps are exact.
#
# ## F.2 One population, one Ray task
#
# The local backend (`minimm replicate ENV`) deals the runs into one population per core and trains each
# population in a worker process on one torch thread. The Ray backend (`--backend ray`) makes each
# population a **Ray task** that declares `num_cpus=1`; Ray places the tasks on the cluster's CPUs, and
# each task trains its population with the same `Trainer`, writing the same run files and checkpoints into
# the results folder. With several machines that folder must be a path every machine sees, a shared
# filesystem: each task checks that it sees a marker file the driver wrote there and stops with an error
# if it does not (exercise 3).
#
# **How many populations?** A population of $P$ runs on one core trains more agent-steps per second than
# one run (appendix E), but each of its runs moves $P$ times more slowly than the population's steps. With
# a cluster, cores are the cheap part, so the backend takes the split that finishes first: one population
# per CPU, with at least one run each, that is $\min(\text{runs}, \text{CPUs})$ populations. Past 15 CPUs
# the Half Cheetah grid does not change any more: 15 runs, 15 populations of one run.
#
# **When runs drift apart.** Half Cheetah's episodes all last 1,000 steps, so its runs stay in step. Lunar
# Lander's do not: a lander that has learnt takes a few hundred steps an episode, one that hovers 1,000,
# and at one point the grid's unfinished runs had between 0.14 M and 2.45 M training steps left. A
# population kept to its end would then have needed about 17 more hours, set by its longest run, while its
# finished runs still cost their share of every batched update. The local backend therefore trains in
# **rounds**: a worker stops (checkpointing every run) once half of the runs it started with have finished,
# and the unfinished runs are dealt anew to populations of the workers left (`grid.regroup`; chapter 16
# and benchmarks/README.md). The Ray backend keeps each population to its end: with a CPU per run there is
# nothing to regroup.

# %%
with tempfile.TemporaryDirectory() as tmp:
    grid = make_grid("halfcheetah", out=tmp)  # nothing on disk: every run is still to do
    plans = {cpus: plan_populations(grid, cpus) for cpus in (1, 2, 4, 8, 16, 64, 256)}
for cpus, groups in plans.items():
    sizes = sorted({len(g) for g in groups})
    print(f"{cpus:3d} CPUs: {len(groups):2d} populations of {' or '.join(map(str, sizes))} run(s), "
          f"{min(cpus, len(groups))} CPUs busy")
assert [len(plans[c]) for c in (1, 8, 16, 256)] == [1, 8, 15, 15]

# %% [markdown]
# **Nothing finished is lost.** When a worker process dies (killed, out of memory, its machine gone), Ray
# starts the task again, up to `max_retries` times (3 by default). The new attempt opens the run files,
# loads each run's last checkpoint (written about once a minute, and whenever a worker is stopped with
# Ctrl-C or `kill`) and continues: the records after the checkpoint are recomputed, identically. Runs
# already complete on disk are skipped when the command is started again. The populations are dealt from
# the whole grid, finished runs included (they sit idle in their population), so a grid started again on a
# cluster of the same size trains the populations it began with. In float32 a run's records depend, in the
# last bits, on whether it trains alone or stacked with others, and on whether its population trains
# motivation modules (the compiled kernels differ; appendix E), not on which other runs share it: a grid
# resumed with the same worker count keeps every run in its class, on Ray as with regrouping.
#
# **The same bits on every machine.** A cluster's nodes, or the machines a long grid is resumed on, are
# rarely one kind of CPU, and PyTorch, MKL and oneDNN each pick their kernels for the CPU they find: an
# AVX-512 kernel adds the terms of a sum in another order than an AVX2 one, and the runs part ways within
# their first episode. `minimm replicate` and `minimm train` therefore pin every worker, Ray's included
# (through the tasks' `runtime_env`), to AVX2 kernels before its torch computes; importing `minimm` as a
# library changes nothing in the caller's process. `--native-kernels` leaves the libraries their own choice,
# where no bits are compared (on the CPUs measured it is no faster: `benchmarks/README.md`). The pin gives one set of bits on every
# Intel CPU with AVX2; MKL honours its AVX2 branch on Intel CPUs only, so on an AMD CPU the matmuls run MKL's
# own branch and their last bits differ. Each session records in `experiment.json` what set its bits, MKL's
# branch included, and a grid refuses to resume unfinished runs on kernels that would change their records.

# %%
from minimm import kernels  # noqa: E402

print("the pin, set before torch computes in each worker:", kernels.PORTABLE)
print("this process:", kernels.capability(), "kernels of ATen; MKL's branch:", kernels.mkl_branch(),
      "on", kernels.cpu_vendor() or "this CPU")

# %% [markdown]
# The library's tests (`tests/test_ray_backend.py`) kill a Ray worker with `SIGKILL` in the middle of its
# task and check that the grid still ends complete and with the same records as the local backend.
#
# ## F.3 The same records on Ray
#
# A tiny grid on both backends: the local one with two worker processes, then Ray on a local instance of
# two CPUs (`ray.init(num_cpus=2)`, no dashboard). Both split it into the same two populations, so the
# records must be identical, except the clock (`wall_time`). The grid is 2 agents × 2 seeds × 3 episodes
# of at most 50 steps in fast mode, and all 4 agents × 2 seeds × 10 episodes of at most 200 steps with the
# full budget; neither learns anything, the point is the identity of the records.

# %%
TINY = budget(full=dict(runs=2, agents=("baseline", "forward_model", "meta_critic", "gated"), episodes=10, steps=200),
              fast=dict(runs=2, agents=("baseline", "gated"), episodes=3, steps=50))
print("tiny grid:", TINY)


def tiny_grid(out):
    return make_grid("mountaincar", runs=TINY["runs"], agents=TINY["agents"], episodes=TINY["episodes"], out=out,
                     compile=False, max_episode_steps=TINY["steps"])


workdir = tempfile.TemporaryDirectory()
local_dir, ray_dir = Path(workdir.name) / "local", Path(workdir.name) / "ray"
replicate(tiny_grid(local_dir), workers=2, progress=False, poll_s=0.2)

import ray  # noqa: E402  (the optional extra: pip install 'minimm[ray]')

# ray.init(num_cpus=2) with no dashboard and no usage statistics; Ray's sockets and logs in the temporary folder
start_ray(num_cpus=2, temp_dir=str(Path(workdir.name) / "ray-session"))
reports = replicate_ray(tiny_grid(ray_dir), progress=False, poll_s=0.2)  # uses the Ray started above
ray.shutdown()
for r in reports:
    print(f"Ray task ran {', '.join(r['runs'])}: {r['agent_steps']:,} agent-steps in {r['seconds']:.1f} s")

# %%
local_runs, ray_runs = load_experiment(local_dir), load_experiment(ray_dir)
print(f"{'run':30s} {'test returns, local backend':>32s}   {'Ray backend':>24s}")
for a, b in zip(local_runs, ray_runs):
    assert run_name(a.config) == run_name(b.config)
    print(f"{run_name(a.config):30s} {str(np.round(a.records['test_return'][-3:], 2)):>32s}   "
          f"{str(np.round(b.records['test_return'][-3:], 2)):>24s}")
    for field in a.records:
        if field != "wall_time":
            assert a.records[field] == b.records[field], (run_name(a.config), field)
print("every record of every run is identical on both backends (wall_time aside)")

# %% [markdown]
# ## F.4 What two workers buy here, and one core of Half Cheetah
#
# Two measurements, taken on that 2-vCPU machine (Intel Xeon, torch 2.13.0, Ray 2.60.0) with
# `benchmarks/ray_scaling.py`:
#
# - **Ray with 1 and 2 CPUs**, side by side: one Mountain Car grid of 8 runs (4 agents × 2 seeds, 10
#   episodes of at most 200 steps, `compile=False`), split into the same 2 populations, on a local Ray
#   instance of 1 CPU (the two tasks one after the other) and then of 2 CPUs (side by side). The rate is
#   the grid's training steps over the wall time of `replicate_ray`, Ray's start and the workers' imports
#   not included.
# - **Half Cheetah on one core**, with the preset (`compile=True`), PyTorch set up as in a grid's worker,
#   and 3 episodes of at most 300 steps per run: P = 1 (one gated run) and P = 15 (the whole grid as one
#   population), timed after the first 150 steps per run, for 600 steps per run with the test episodes
#   beside them.
#
# The Ray measurements shared the cores with other programs, so neither set is the rate of two free cores.
# Set A ran with the background replications paused (`--pause "minimm replicate"`), but another program
# took part of a core during its 2-CPU grid. Set B (`--parts ray --repeat 2`, 1 and 2 CPUs alternating) ran
# with nothing paused, both vCPUs busy with other work throughout. The Half Cheetah rates (set C, `--parts
# halfcheetah --pause "minimm replicate"`, twice) were timed with the Half Cheetah grid paused and nothing
# else running. The numbers they printed:

# %%
MEASURED = {  # printed by benchmarks/ray_scaling.py on the 2-vCPU machine of the book's results (see above)
    "ray": [  # (set, agent-steps/s with 1 CPU, with 2 CPUs) of the same Mountain Car grid
        ("A", 444.6, 298.7),
        ("B", 241.6, 285.4),
        ("B", 266.7, 291.6),
    ],
    "halfcheetah_p1": (398.1, 416.0),   # set C: agent-steps/s of one Half Cheetah run alone on one core
    "halfcheetah_p15": (647.5, 602.0),  # set C: the 15 runs of the grid as one population on one core
}
for label, one, two in MEASURED["ray"]:
    print(f"set {label}: Ray with 1 CPU {one:5.0f} agent-steps/s, with 2 CPUs {two:5.0f}: {two / one:.2f}×")
HALFCHEETAH_P1, HALFCHEETAH_P15 = (float(np.mean(MEASURED[k])) for k in ("halfcheetah_p1", "halfcheetah_p15"))
print(f"Half Cheetah on one core (set C, the mean of two): one run {HALFCHEETAH_P1:,.0f} agent-steps/s, fifteen as "
      f"one population {HALFCHEETAH_P15:,.0f} ({HALFCHEETAH_P15 / HALFCHEETAH_P1:.1f}×)")

# %% [markdown]
# On that machine the second Ray worker bought between 0.67× (a slowdown: the second vCPU was busy with
# another program) and 1.18× the rate of one, never the 2× of two free cores. The two tasks share nothing
# but the results folder, so this says more about the machine than about Ray: the throughput benchmark
# (`benchmarks/README.md`) finds the same for local worker processes (there the second vCPU adds much less
# than a core even with nothing else running), and here other programs ran too. How the backend scales
# over real, idle cores is not something that machine can measure: measure it on yours with
# `python benchmarks/ray_scaling.py` (about 2 minutes). What the projection below needs is Half Cheetah's
# rate per core: the whole grid as one population trains about one and a half times the agent-steps per
# second of one run on the same core (the updates are batched over the population, the physics, one
# PyBullet step per agent and per test episode, is not), but each of its 15 runs then advances at a
# fifteenth of that.
#
# ## F.5 The paper-scale Half Cheetah grid: a projection
#
# With those rates, on paper. On $C$ cores the backend makes $\min(15, C)$ populations. On one core the
# whole grid is one population of 15 runs at the P = 15 rate: $9 \cdot 10^7$ agent-steps at that rate. From
# 15 cores on, each run has a core of its own and the grid lasts as long as one run alone: $6 \cdot 10^6$
# agent-steps at the P = 1 rate. Between the two, populations of 2 to 8 runs, which were not measured. The
# projection assumes every core is as fast as one of that machine's and that cores do not slow each other
# down (section F.4 shows that its two vCPUs do); it leaves out the minutes Ray takes to start
# workers and the time to write checkpoints. The rates come from runs of 3 episodes. In long runs Adam's
# moments decay into subnormal floats, which the CPU computes on many times slower: before the update
# flushed them to zero (benchmarks/README.md) they had slowed the committed Half Cheetah
# grid by 15 % at episode 70 and the Lunar Lander grid 2.4 times. With the flush, that no longer pulls a
# long run below the short runs' rates; other slowdowns of long runs were not measured.

# %%
RUN_STEPS = HALFCHEETAH_STEPS // 15  # one run: 6,000 episodes × 1,000 steps


def projected_hours(cores: int, runs: int = 15) -> float | None:
    """Wall time in hours of the paper's Half Cheetah grid (``runs`` runs of RUN_STEPS) on ``cores`` cores,
    at the measured rates; None where the population size was not measured (2 to runs - 1 runs each)."""
    if cores == 1 and runs == 15:
        return runs * RUN_STEPS / HALFCHEETAH_P15 / 3600  # one population of all 15
    if cores >= runs:
        return RUN_STEPS / HALFCHEETAH_P1 / 3600  # one run per core: the grid lasts one run
    return None


CORES = (1, 16, 64, 256)
print(f"{'cores':>6s} {'populations':>12s} {'runs each':>10s} {'idle cores':>11s} {'wall time':>22s}")
for c in CORES:
    hours = projected_hours(c)
    print(f"{c:6d} {min(15, c):12d} {-(-15 // c):10d} {max(0, c - 15):11d} {hours:10,.0f} h = {hours / 24:4.1f} days")
assert projected_hours(16) == projected_hours(64) == projected_hours(256)  # past 15 cores nothing changes

# A measured point in between: the committed Half Cheetah grid's own sessions on the 2 vCPUs of that machine.
GRID_RATE = None
experiment_file = book_results("halfcheetah") / "experiment.json"
if experiment_file.exists():
    two_workers = latest_measured_session(json.loads(experiment_file.read_text()), workers=2)
    if two_workers is not None:
        GRID_RATE = float(two_workers["agent_steps_per_s"])
        note = two_workers.get("note")
        print(f"the committed Half Cheetah grid, 2 worker processes on 2 vCPUs, its latest session: "
              f"{GRID_RATE:,.0f} agent-steps/s ({GRID_RATE / 2:,.0f} per vCPU); the paper's grid at that rate: "
              f"{HALFCHEETAH_STEPS / GRID_RATE / 3600:,.0f} h" + (f"\n  (experiment.json: {note})" if note else ""))
if GRID_RATE is None:
    print("no session of the Half Cheetah grid with 2 workers in its experiment.json yet")
more_seeds = {c: c // 3 for c in CORES[1:]}  # seeds per agent that c cores train in the same time, one run each
print("in the same wall time, one run per core:", ", ".join(f"{c} cores train {3 * s} runs ({s} seeds per agent)"
                                                          for c, s in more_seeds.items()))

# %% tags=["hide-input"] mystnb={"image": {"alt": "Projected wall time in hours of the paper's Half Cheetah grid against the cores of a cluster, flat from 15 cores on."}}
fig, ax = plt.subplots(figsize=(7, 3.8))
cores = np.array(CORES)
hours = np.array([projected_hours(c) for c in CORES])
ax.plot(cores[:2], hours[:2], ":", color="grey", label="2 to 14 cores: populations of 2 to 8 runs, not benchmarked")
if GRID_RATE:
    ax.plot(2, HALFCHEETAH_STEPS / GRID_RATE / 3600, "D", color="C2", label="the committed grid's own rate, 2 vCPUs")
ax.plot(cores[1:], hours[1:], "-", color="C0")
ax.plot(cores, hours, "o", color="C0", label="the paper's grid, 15 runs, at the measured rates per core")
ax.axvline(15, color="C3", ls="--", lw=1, label="15 cores: one run per core")
for c, h in zip(cores, hours):
    ax.annotate(f"{h:.0f} h", (c, h), textcoords="offset points", xytext=(4, 6), fontsize=8)
ax.set(xscale="log", xlabel="cores of the cluster", ylabel="projected wall time (hours)", xlim=(0.8, 420),
       ylim=(0, 1.15 * hours.max()),
       title="Half Cheetah, 5 seeds × 3 agents × 6,000 episodes")
ax.set_xticks(cores, [str(c) for c in cores])
ax.legend(fontsize=8)
plt.tight_layout()
plt.show()

# %% [markdown]
# What to look at: the wall time falls from 1 core to 16 and is flat after that. In between, the one measured
# point is the grid's own rate on 2 vCPUs, where they exist: two vCPUs of that machine are less than two
# free cores (section F.4), so that point need not be half of one core's time. Sixteen, 64 and 256 cores finish the paper's grid in the same time, the time of one run
# alone, because a grid of 15 runs can use at most 15 cores. Beyond that, more cores pay only for more runs:
# more seeds per agent (tighter confidence intervals in Table II) at no extra wall time, or the other
# environments' grids at once. A single run gets faster only on a faster core, or with several environments
# per agent, which would change the paper's protocol of one environment step per update.
#
# ## F.6 Running it on a cluster
#
# Install the package with the Ray extra in the same environment (same Python, same paths) on every node:
#
# ```bash
# pip install 'minimm[ray]'            # from a clone: pip install -e '.[ray]'
# ```
#
# **By hand.** Start the head node, then every other node, then the grid from the head node. The results
# folder (`--out`) must be on a filesystem that all nodes share, at the same path. Ray 2.60, the version
# pinned here, authenticates with a token: `ray get-auth-token --generate` writes one to
# `~/.ray/auth_token` (a home directory the nodes share gives every node the same file; otherwise copy it
# or set `RAY_AUTH_TOKEN`), and `RAY_AUTH_MODE=token` makes every `ray` command and the driver use it
# (without it, `ray status` is refused).
#
# ```bash
# # on every node
# export RAY_USAGE_STATS_ENABLED=0 RAY_AUTH_MODE=token
# # on the head node
# ray get-auth-token --generate > /dev/null       # once: writes ~/.ray/auth_token
# ray start --head --port=6379 --include-dashboard=false --num-cpus=$(nproc)
# # on every other node (HEAD = the head node's address)
# ray start --address=HEAD:6379 --num-cpus=$(nproc)
# # on any node: the nodes and CPUs Ray sees
# ray status
# # on the head node: the paper-scale Half Cheetah grid (5 seeds × 3 agents × 6,000 episodes)
# minimm replicate halfcheetah --backend ray --address auto --out /shared/path/minimm/halfcheetah
# # on every node, at the end
# ray stop
# ```
#
# The `replicate` line is the paper's grid as it stands: the Half Cheetah preset, its 5 seeds and 3
# agents (the paper ran no meta-critic-only agent there) and 6,000 episodes, as `make_grid("halfcheetah")`
# builds it in section F.1. The same commands with `--num-cpus=2` and a tiny grid start Ray on one machine,
# train on it and stop it again: a first test of the setup.
#
# **On SLURM**, one job holds the nodes, starts Ray on them and runs the grid from the first node, where
# the batch script itself runs:
#
# ```bash
# #!/bin/bash
# #SBATCH --job-name=minimm-halfcheetah
# #SBATCH --nodes=2                      # 2 × 8 = 16 CPUs: one per run, and one spare
# #SBATCH --ntasks-per-node=1
# #SBATCH --cpus-per-task=8
# #SBATCH --time=2-00:00:00              # more than section F.5's projection; resubmitting resumes
# set -euo pipefail
# source ~/venvs/minimm/bin/activate     # the environment with pip install 'minimm[ray]', on every node
# export RAY_USAGE_STATS_ENABLED=0 RAY_AUTH_MODE=token
# ray get-auth-token --generate > /dev/null    # ~/.ray/auth_token, seen by every node through the shared home
# nodes=($(scontrol show hostnames "$SLURM_JOB_NODELIST"))
# head=${nodes[0]}
# head_ip=$(srun --nodes=1 --ntasks=1 -w "$head" hostname --ip-address | awk '{print $1}')
# port=6379
# srun --nodes=1 --ntasks=1 -w "$head" ray start --head --node-ip-address="$head_ip" --port=$port \
#      --num-cpus="$SLURM_CPUS_PER_TASK" --include-dashboard=false --block &
# sleep 30
# for node in "${nodes[@]:1}"; do
#   srun --nodes=1 --ntasks=1 -w "$node" ray start --address="$head_ip:$port" \
#        --num-cpus="$SLURM_CPUS_PER_TASK" --block &
# done
# sleep 30
# minimm replicate halfcheetah --backend ray --address auto --out /shared/path/minimm/halfcheetah --quiet
# ```
#
# If the job ends before the grid does (its time limit, a failed node), submit it again: finished runs are
# skipped and every other run continues from its last checkpoint. `experiment.json` gets one session per
# job, with the cluster's CPUs and nodes.
#
# **Back into the book.** The book reads the run files and `experiment.json`. The checkpoints (`*.ckpt`:
# every run's networks, optimisers and replay buffers) stay on the cluster and are never committed:
#
# ```bash
# rsync -av --include='*-seed*.json' --include='experiment.json' --exclude='*' \
#       cluster:/shared/path/minimm/halfcheetah/ book/results/halfcheetah/
# minimm table book/results/halfcheetah    # Table II and the paper's claims
# minimm plot book/results/halfcheetah     # Fig. 3c
# ```
#
# To continue the runs that `book/results/halfcheetah` already holds instead of starting anew, copy that
# folder to the shared path first, with its checkpoints (they exist only where the runs were trained)
# and its `experiment.json` (so its sessions are kept), and start the grid on it.
#
# ## Summary
#
# - `minimm replicate ENV --backend ray [--address auto|HOST:PORT]` trains each population as one Ray task of
#   one CPU, into a results folder every node shares; without `--address` it starts Ray on this machine.
# - The grid is split into $\min(\text{runs}, \text{CPUs})$ populations: one per CPU, at least one run
#   each, dealt from the whole grid so that a resumed grid keeps its populations.
# - A dead worker's task is retried and resumes from its checkpoints; complete runs are skipped; the
#   records are those of the local backend.
# - A run cannot be split, so a grid is never shorter than its longest run: the paper's Half Cheetah grid
#   stops speeding up at 15 cores.

# %% [markdown]
# ## Exercises
#
# Each exercise gives you a function to complete: its body raises `NotImplementedError` until you write
# it. The solution cell after it is hidden in the book and removed from the student notebooks; the check
# cell below it calls your function by name and tests it against `minimm` or a known answer.
#
# ### Exercise 1: Lunar Lander on a cluster [2 points]
#
# The paper's Lunar Lander grid has 4 agents × 5 seeds. The Ray backend deals a grid's runs in turn into
# one population per CPU, at least one run each. Complete `population_sizes(runs, cpus)`: the sizes of the
# populations, largest first, and the number of busy CPUs. The check compares it with
# `minimm.grid.ray_backend.plan_populations` on the Lunar Lander grid. How is the grid split on 8 CPUs, and how
# many CPUs are busy on 32?

# %%
def population_sizes(runs: int, cpus: int) -> tuple[list[int], int]:
    """(sizes of the populations, largest first, when ``runs`` runs are dealt onto ``cpus`` CPUs; CPUs busy)."""
    raise NotImplementedError("Exercise 1: deal the runs into populations")


# %% tags=["solution", "hide-cell"]
def population_sizes(runs: int, cpus: int) -> tuple[list[int], int]:
    """(sizes of the populations, largest first, when ``runs`` runs are dealt onto ``cpus`` CPUs; CPUs busy)."""
    groups = min(runs, cpus)
    return [runs // groups + (1 if k < runs % groups else 0) for k in range(groups)], groups


# %% tags=["check"]
with tempfile.TemporaryDirectory() as tmp:
    lunar = make_grid("lunarlander", out=tmp)
    assert len(lunar.configs) == 20
    for cpus in (1, 3, 8, 19, 32):
        sizes, busy = population_sizes(len(lunar.configs), cpus)
        planned = plan_populations(lunar, cpus=cpus)
        assert list(sizes) == sorted((len(g) for g in planned), reverse=True), \
            f"{cpus} CPUs: the backend plans populations of {sorted((len(g) for g in planned), reverse=True)}"
        assert busy == len(planned), f"{cpus} CPUs: {len(planned)} are busy, not {busy}"
for cpus in (8, 32):
    sizes, busy = population_sizes(20, cpus)
    print(f"{cpus} CPUs: {len(sizes)} populations of {sorted(set(sizes))} runs, {busy} CPUs busy, {cpus - busy} idle")

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# On 8 CPUs, 8 populations: the 20 runs dealt in turn give four populations of 3 runs and four of 2. The
# grid lasts as long as a population of 3. On 32 CPUs, 20 populations of one run each: 20 CPUs busy, 12 idle.
# :::

# %% [markdown]
# ### Exercise 2: what 256 cores are good for [2 points]
#
# The paper ran 5 seeds per agent. Complete `seeds_in_the_same_time(cores, agents, seeds)`: with one run
# per core, how many seeds per agent fit on `cores` cores in the time of one run, and by what factor the
# 95 % confidence interval of a mean over that many runs is narrower than over `seeds`, if it shrinks like
# $1/\sqrt{n}$. The check tests it against section F.5's projection (`projected_hours`) and a simulation.

# %%
def seeds_in_the_same_time(cores: int, agents: int = 3, seeds: int = 5) -> tuple[int, float]:
    """(seeds per agent that fit on ``cores`` cores at one run per core, CI width over ``seeds`` / over that many)."""
    raise NotImplementedError("Exercise 2: seeds per agent, and the narrower interval")


# %% tags=["solution", "hide-cell"]
def seeds_in_the_same_time(cores: int, agents: int = 3, seeds: int = 5) -> tuple[int, float]:
    """(seeds per agent that fit on ``cores`` cores at one run per core, CI width over ``seeds`` / over that many)."""
    n = cores // agents
    return n, float(np.sqrt(n / seeds))


# %% tags=["check"]
seeds_256, ratio = seeds_in_the_same_time(256)
assert projected_hours(256, runs=3 * seeds_256) == projected_hours(16), "one run per core: the same wall time"
assert 3 * (seeds_256 + 1) > 256, "one more seed per agent does not fit on 256 cores"
seeds_64, ratio_64 = seeds_in_the_same_time(64, agents=4)
assert seeds_64 == 16 and np.isclose(ratio_64, np.sqrt(16 / 5)), "64 cores, 4 agents: 16 seeds, sqrt(16 / 5) narrower"
assert seeds_in_the_same_time(15) == (5, 1.0), "15 cores hold the paper's grid and nothing more"
spread = np.random.default_rng(0).normal(size=(20_000, seeds_256))  # many grids of runs with unit spread
simulated = spread[:, :5].mean(1).std() / spread.mean(1).std()
assert abs(ratio - simulated) < 0.1, f"the interval of a mean over 5 runs is {simulated:.2f}× as wide by simulation"
print(f"{seeds_256} seeds per agent ({3 * seeds_256} runs) in {projected_hours(256, runs=3 * seeds_256):.0f} hours; "
      f"the interval over 5 runs is {ratio:.1f}× wider (simulated: {simulated:.2f}×)")

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# $\lfloor 256 / 3 \rfloor = 85$ seeds per agent, 255 runs, each on its own core: the wall time is still that
# of one run. The interval narrows by $\sqrt{85 / 5} \approx 4.1$. Whether the paper's differences between
# agents survive at that precision is exactly what five seeds cannot say (chapters 14 to 17).
# :::

# %% [markdown]
# ### Exercise 3: a node without the shared folder [3 points]
#
# A Ray task (`train_population`) refuses to train when it cannot see the marker file the driver wrote
# into the results folder. Complete `task_without_marker(configs, out)`: call `train_population` as a node
# would that does not see the driver's folder (a marker name that is not in `out`, and no time to wait for
# it, `marker_wait_s=0`), and return the message of the error it raises. The check looks at the message
# and at what was written. What happens, and why is that the right thing?

# %%
def task_without_marker(configs: list, out: str) -> str:
    """The message of the error train_population raises when ``out`` holds no marker it can see."""
    raise NotImplementedError("Exercise 3: call train_population without the driver's marker")


# %% tags=["solution", "hide-cell"]
def task_without_marker(configs: list, out: str) -> str:
    """The message of the error train_population raises when ``out`` holds no marker it can see."""
    try:
        train_population(configs, out, ".ray-0123456789abcdef", marker_wait_s=0)
    except ResultsError as err:
        return str(err)
    raise AssertionError("a task that cannot see the driver's folder must not train")


# %% tags=["check"]
with tempfile.TemporaryDirectory() as tmp:
    message = task_without_marker(tiny_grid(tmp).configs[:1], tmp)
    print("ResultsError:", message)
    assert tmp in message and "shares" in message, "the error names the folder and says it must be shared"
    assert list(Path(tmp).iterdir()) == [], "nothing may be written"
print("without the shared folder the task refuses to start; Ray does not retry it (it is the task's own error)")
print("and without Ray installed, the backend's error says:", INSTALL_HINT)
assert INSTALL_HINT == "pip install 'minimm[ray]'"

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# It raises `ResultsError` before it opens any run: the folder it was given is not the one the driver
# wrote its marker into, so it is a different disk (a local `/tmp`, say, rather than the shared path) and
# any result written there would be lost to the driver, and to you. The driver reports the failed
# population; Ray retries only tasks whose worker died, not tasks that raise. Without Ray installed, the
# backend says how to get it: `pip install 'minimm[ray]'`.
# :::

# %%
workdir.cleanup()  # the folders of section F.2's two backends

# %% [markdown]
# ### Exercise 4: the Lunar Lander grid on your machine [3 points]
#
# Section 16.3 projects the Lunar Lander grid with rates measured on a 2-core machine. (a) Complete `finish_hours(steps,
# total_rate, rate_alone)`: the hours until runs of one process each, sharing a machine, have taken `steps`
# training steps each, when the machine trains `total_rate` agent-steps/s in all and no run goes faster
# than `rate_alone` (while $n$ runs are left, each trains at the smaller of `rate_alone` and `total_rate` / $n$;
# a run that finishes hands its share to the others). The check compares it with
# `minimm.grid.progress.finish_seconds` on given numbers. (b) The cell below it measures your machine: one gated
# Lunar Lander run alone for a few episodes gives `rate_alone`, and `rate_alone` times your number of cores
# an optimistic total rate. The check then projects the whole grid from the start on your machine, if every
# run took as many training steps as it did here (16.3's per-run sums), and a cluster of one CPU per run.

# %%
import time  # noqa: E402

from minimm.presets import preset  # noqa: E402
from minimm.grid.progress import finish_seconds  # noqa: E402
from minimm.run.trainer import Trainer  # noqa: E402

ENV = "lunarlander"
lunar_runs = [r for r in load_experiment(book_results(ENV)) if r.episodes] if book_results(ENV).is_dir() else []
HAVE = bool(lunar_runs)
per_run_steps = [int(np.sum(r.records["train_length"])) for r in lunar_runs]  # 9.3's per-run sums
probe = preset(ENV, "gated", seed=0, episodes=budget(full=3, fast=1), compile=False,
               max_episode_steps=budget(full=None, fast=200))
with tempfile.TemporaryDirectory() as tmp:
    started = time.perf_counter()
    with Trainer([probe], out=tmp) as trainer:
        [probe_run] = trainer.run()
    probe_seconds = time.perf_counter() - started
rate_alone = float(np.sum(probe_run.records["train_length"])) / probe_seconds
cores = os.cpu_count() or 1
print(f"one run alone: {rate_alone:,.0f} agent-steps/s (eager, test episodes included); {cores} core(s)")


def finish_hours(steps: list[float], total_rate: float, rate_alone: float) -> float:
    """Hours until every run of one process each has taken its steps, sharing total_rate, each at most rate_alone."""
    raise NotImplementedError("Exercise 4: project a grid of one process per run")


# %% tags=["solution", "hide-cell"]
def finish_hours(steps: list[float], total_rate: float, rate_alone: float) -> float:
    """Hours until every run of one process each has taken its steps, sharing total_rate, each at most rate_alone."""
    left = sorted(s for s in steps if s > 0)
    seconds, done = 0.0, 0.0
    for k, target in enumerate(left):  # the k-th shortest run finishes while len(left) - k runs are going
        seconds += (target - done) / min(rate_alone, total_rate / (len(left) - k))
        done = target
    return seconds / 3600


# %% tags=["check"]
given = [([1e6] * 4, 500.0, 400.0), ([3e5, 1e6, 2e6], 300.0, 250.0), ([5e5, 0.0, 5e5], 2000.0, 420.0),
         ([1.2e6, 8e5, 1.3e6, 9e5, 1.1e6], 510.0, 420.0)]
for steps, total, alone in given:
    assert np.isclose(finish_hours(steps, total, alone), finish_seconds(steps, total, alone) / 3600, rtol=1e-9), \
        f"steps {steps}, rates {total}/{alone}: finish_hours differs from minimm.grid.progress.finish_seconds"
assert np.isclose(finish_hours([3600 * 100.0] * 2, 100.0, 100.0), 2.0), "two runs share one run's rate: twice as long"
grid_steps = per_run_steps if HAVE else [1.3e6] * 20  # no results: twenty runs of a typical length
one_process_each = finish_hours(grid_steps, rate_alone * cores, rate_alone)
one_cpu_each = max(grid_steps) / rate_alone / 3600
print(f"the grid from the start: one process per run about {one_process_each:,.1f} h, "
      f"a cluster of one CPU per run about {one_cpu_each:,.1f} h")
assert one_process_each >= one_cpu_each * (1 - 1e-9), "never faster than a CPU for every run"

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# With fewer cores than runs, the projection is the total steps over the total rate until runs start to
# finish, then the longest runs alone: it can never beat a CPU per run, which lasts as long as the longest
# run (the last `assert`). Three things make it optimistic: cores rarely add up (on the machine of the
# book's results the second core added much less than the first), the probe is short (the first 64 steps do
# no update), and episodes change length as the landers learn. One thing makes it pessimistic: the probe
# runs eager, while `minimm replicate` compiles the update, which is several times faster per step once
# compiled.
# :::

# %% [markdown]
# ### Exercise 5: the price of the paper's budget [2 points]
#
# A run cannot be split over processes, so with `cores` cores and one process per core the runs are dealt
# out, $\lceil \text{runs} / \text{cores} \rceil$ to a core, and the grid lasts as long as that many runs in a
# row. Complete `cores_for(runs, run_steps, rate_per_core, hours)`: the fewest cores that finish `runs` runs
# of `run_steps` updates each within `hours`, at `rate_per_core` agent-steps/s per core, or `None` if even
# one run per core is too slow. The check tests it on hand-computed cases, then asks it for the paper's 15
# Half Cheetah runs of 6,000 episodes within a day at the rate of one run alone on one core (section F.4).

# %%
def cores_for(runs: int, run_steps: float, rate_per_core: float, hours: float) -> int | None:
    """The fewest cores c with ceil(runs / c) · run_steps / rate_per_core <= hours · 3600; None if c = runs is too slow."""
    raise NotImplementedError("Exercise 5: cores for a deadline, one run per process")


# %% tags=["solution", "hide-cell"]
def cores_for(runs: int, run_steps: float, rate_per_core: float, hours: float) -> int | None:
    """The fewest cores c with ceil(runs / c) · run_steps / rate_per_core <= hours · 3600; None if c = runs is too slow."""
    one_run = run_steps / rate_per_core
    in_a_row = int(hours * 3600 // one_run)  # runs one core can finish in the time
    if in_a_row < 1:
        return None
    return int(np.ceil(runs / in_a_row))


# %% tags=["check"]
assert cores_for(15, 6e6, 1000.0, 24) == 2, "a run lasts 1.67 h: one core needs 25 h, two need 13.3 h"
assert cores_for(15, 6e6, 1000.0, 1.7) == 15, "one run per core: the grid lasts one run"
assert cores_for(15, 6e6, 50.0, 24) is None, "a run alone lasts 33 h: no number of cores finishes in a day"
assert cores_for(10, 3600.0, 1.0, 3) == 4, "3 runs fit in a row: 4 cores take 3 hours"
for c in (cores_for(15, 6e6, 300.0, 24), cores_for(7, 1e6, 123.0, 10)):
    assert c is None or c >= 1
paper_cores = cores_for(15, RUN_STEPS, HALFCHEETAH_P1, 24)
print(f"one run of {RUN_STEPS:,} updates at {HALFCHEETAH_P1:,.0f} agent-steps/s per core lasts "
      f"{RUN_STEPS / HALFCHEETAH_P1 / 3600:,.0f} h; the paper's 15 runs within a day: "
      + (f"{paper_cores} cores" if paper_cores else "impossible with one run per process, whatever the cores"))

# %% [markdown] tags=["solution"]
# :::{admonition} Solution
# :class: dropdown
# The grid is $15 \times 6000 \times 1000 = 9\cdot10^7$ updates, plus as many test steps of physics. A core
# finishes $\lfloor 24\,\text{h} / t_{\rm run} \rfloor$ runs in a day, so the grid needs 15 over that many cores;
# but if a single run of 6 million updates lasts more than a day at one core's rate, no number of cores
# helps: the grid's length is at least one run's. A population of several runs per process (appendix E)
# raises the rate per core; more machines (appendix F) raise the number of cores only up to one per run.
# :::

# %% [markdown]
# ## Quiz
#
# Questions to answer without running code (the answers are in the instructor's edition).
#
# 1. Into how many populations does the Ray backend split a grid?
# 2. What happens when a worker dies?
# 3. Why does the paper's Half Cheetah grid stop speeding up at 15 cores?

# %% [markdown] tags=["quiz-answers"]
# :::{admonition} Answers
# :class: dropdown
#
# 1. $\min(\text{runs}, \text{CPUs})$: one per CPU, at least one run each.
# 2. Its task is retried and resumes from its checkpoints; complete runs are skipped, and the records are
#    those of the local backend.
# 3. A run cannot be split, so a grid is never shorter than its longest run; 15 runs on 15 cores already run
#    one per core.
# :::
