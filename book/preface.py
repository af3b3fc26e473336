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
# # Preface
#
# This book rebuilds, one piece at a time, the paper *Intrinsic Motivation Based on Predictive Surprise
# Model* by Pecháč, Chovanec and Farkaš {cite:p}`pechac2020`. An agent that only chases the environment's
# reward can settle for doing nothing when every action costs and the reward is far away. The paper gives
# such an agent a curiosity of its own: a **forward model** whose prediction error is a reward, a
# **meta-critic** that predicts that error and rewards the *surprise* when its prediction is wrong, and a
# **gate** that lets the stronger of the two signals through.
#
# **Learning objectives.** After the book you can
#
# - state the reinforcement-learning problem and train a DDPG agent on a continuous-control task;
# - write down the paper's three intrinsic rewards (eq. 3, 5 and 7) and say what each one rewards;
# - train the four agents of the paper's Table I and read their learning curves honestly;
# - train many independent agents at once and know why that changes nothing but the speed.
#
# **Who it is for.** Students and teachers of a reinforcement-learning course who know Python, NumPy and
# a little PyTorch. Every chapter is a notebook you can execute from top to bottom; every piece of code
# the chapters build by hand is checked against the tested library `minimm`, which you can import in
# your own work.
#
# ## Running the book
#
# Two commands, on a fresh machine with Python 3.11 (they create `.venv` themselves):
#
# ```bash
# make book   # install, execute every chapter, build the HTML book into book/_build/html
# make test   # install, run the library's tests and every chapter under nbval
# ```
#
# **Fast mode.** Training is the slow part of every chapter. With the environment variable
# `MINIMM_FAST=1` (the test command sets it) every chapter shrinks its training budgets so the whole book
# executes in minutes; the figures then show less learning, and the text says where that matters. Without
# it, each chapter uses the budgets it states, still minutes rather than hours. The paper-scale
# replications are never run inside a chapter: they come from the command line
# (`minimm replicate mountaincar`), and the chapters that discuss them load their stored results.

# %%
import platform

import torch

import minimm
from minimm.book import fast_mode

print(f"minimm {minimm.__version__}, torch {torch.__version__}, Python {platform.python_version()}")
print("fast mode:", "on (MINIMM_FAST=1): small training budgets" if fast_mode() else "off: the budgets each chapter states")

# %% [markdown]
# ## The chapters
#
# The book has three parts, as its table of contents shows, numbered 1 to 19 in reading order, and the
# appendices A to I: the course's pages, and the engineering that is not the paper's (E and F).
#
# **Foundations.**
#
# - **1. Reinforcement learning and the three environments**: MDPs, returns, policies; gymnasium's API;
#   Mountain Car, Lunar Lander and Half Cheetah, and why two of them punish exploration.
# - **2. Bandits**: exploration in a single state; ε-greedy, UCB1 and Thompson sampling, their regret
#   over many seeds against Auer et al.'s bound, and the optimism that links UCB1 to count bonuses.
# - **3. The RL bridge**: value functions, the Bellman equations, TD(0) and Q-learning on a small
#   gridworld, up to DDPG's critic target.
# - **4. Exploration in a toy world**: tabular agents driven by the paper's intrinsic rewards, a count bonus
#   and surprisal, with and without a noisy TV, 50 seeds in seconds.
# - **5. DDPG from scratch**: actor, critic, replay, target networks, exploration noise — built by hand,
#   then checked against `minimm`.
# - **6. Prediction error as a reward**: the forward model (eq. 1–3).
# - **7. The meta-critic and predictive surprise** (eq. 4–6).
# - **8. Gating** (eq. 7) and the four agents side by side.
#
# **The intrinsic-motivation landscape.**
#
# - **9. The intrinsic-motivation landscape**: the paper's map of the field, and its neighbours computed on
#   the toy world: surprisal, Bayesian surprise, information gain, learning progress, empowerment.
# - **10. RND and ICM as agent kinds** of the library, on Mountain Car.
# - **11. Related work**: where the paper stands, and what came after it.
#
# **The paper's results.**
#
# - **12. Watching an agent learn**: the paper's visual analysis tool (Fig. 4): what actor, critic, forward
#   model and meta-critic believe about a fixed set of states, animated; t-SNE for Lunar Lander.
# - **13. How we compare agents**: the statistics every results chapter uses.
# - **14. Replicating Mountain Car**, **16. Lunar Lander**, **17. Half Cheetah**: the paper's grids from the
#   command line, every deviation listed, Fig. 3 and Table II beside the paper's, each claim tested;
#   **15** takes Mountain Car's gap to the paper apart, hypothesis by hypothesis.
# - **18. Conclusions**: the paper's conclusions and open questions, and what the replication says of each.
#
# **Appendices.**
#
# - **A. Course map** and **B. Running the chapters**: the book as a twelve-meeting course, its student
#   edition and projects; how to launch the chapters.
# - **C. Notation** and **D. Settings and deviations** of the replication.
# - **E. Training many agents at once**: the population axis, why it is exact, how fast it is.
#   Chapters 5, 6 and 8 train their agents as populations and refer to it.
# - **F. Replicating at scale**: the same grid on a Ray cluster (by hand or on SLURM), and what
#   a grid costs in hours and cores.
# - **G. The API of `minimm`** and **H. References**.
