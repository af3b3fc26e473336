"""Counts of hashed states (Tang, Houthooft, Foote, Stooke, Chen, Duan, Schulman, De Turck and Abbeel 2017,
"#Exploration"), the kind ``count``: the agent counts the states it reaches, each under a short binary code,
and is paid more for a code it has seen less,

    φ(s) = sgn(A g(s)) ∈ {−1, 1}^k,     r(s') = β / √n(φ(s')),

A a k × D matrix of standard normal entries (D the state's size), drawn once from the agent's init stream and
never changed; g the state as hashed (below); n(φ) the number of the agent's next states so far whose code is
φ; k is ``count_bits`` and β ``count_beta``. SimHash keeps nearby states together: two states at an angle θ
(after g) get the same bit of a random hyperplane with probability 1 − θ/π. Nothing is learnt; the count is
the novelty, blind to the action and to how predictable the world is (as RND's error, :mod:`minimm.core.rnd`,
is a count in disguise).

What this library chooses, each said where it matters:

* **the state hashed**, g(s): with ``count_normalise`` (the default) the state standardised by the running
  mean and standard deviation of every next state the agent has counted, per dimension. Mountain Car's
  velocity spans ±0.07 against its position's 1.8: hashed raw, the hyperplanes through the origin would cut
  almost along the position alone. The statistics are the agent's own (no environment's bounds reach the
  core), so a code's region drifts a little while they settle; a dimension that has not varied yet is
  centred and left unscaled. ``count_normalise=False`` hashes the raw state, as Tang et al. do;
* **what k regions mean in few dimensions**: the k hyperplanes pass through the origin, so in D = 2 they cut
  the plane into at most 2k sectors around the mean state, and the count is one of angles around it;
  extra dimensions (Mountain Car's noisy TV, :mod:`minimm.envs`) give many more codes;
* **the counts** are a dense table of 2^k numbers per agent (so k ≤ :data:`MAX_COUNT_BITS`), in the run's
  floating type: whole numbers, exact in float32 up to 2^24 visits of one code, more than a run's steps;
* **when a state is counted**: when the modules learn (every step with online training, the paper's Mountain
  Car; with replay training once the modules' buffer has filled a minibatch), from the transition of that
  step. The current transition's reward counts its own visit, so n ≥ 1 as in Tang et al.; a state replayed in
  the DDPG minibatch is paid by the counts as they stand before this step's, and n is read as at least 1
  (only the transition just stored can be uncounted yet);
* **the reward** is β / √n unsquashed, in (0, β]: bounded already, so ``squash_single`` does not apply.

The kind's state, three tables (:class:`minimm.core.motivations.TableSpec`) that a checkpoint carries with the
networks: ``count_hash`` (A, k·D numbers), ``count_table`` (n, 2^k) and ``count_moments`` (the number of
states counted, their mean and the sum of squared deviations, 1 + 2D, updated by Welford's rule). Its
:class:`~minimm.core.motivations.Signals` say ``error`` = 1 / √n (the reward is β times it) and ``estimate`` = 0.
"""

from __future__ import annotations

import torch
from torch import Tensor

from minimm.core.motivations import Motivation, Signals, TableSpec, register
from minimm.core.networks import MLPSpec, Params
from minimm.core.optim import AdamState, OptimiserStep
from minimm.core.replay import Batch

#: The most bits a code may have: the dense table holds 2^k counts per agent (4 MiB in float32 at 20).
MAX_COUNT_BITS = 20
#: The kind's tables, in the order they are drawn (only the first draws random numbers).
COUNT_TABLES: tuple[str, ...] = ("count_hash", "count_table", "count_moments")


def check_count_bits(k: int) -> int:
    """``k`` if it is a whole number of bits in [1, :data:`MAX_COUNT_BITS`], else a ValueError naming it."""
    if isinstance(k, bool) or not isinstance(k, int) or not 1 <= k <= MAX_COUNT_BITS:
        raise ValueError(f"count_bits must be an integer in [1, {MAX_COUNT_BITS}] (a table of 2^k counts), got {k!r}")
    return k


def standardise(states: Tensor, moments: Tensor) -> Tensor:
    """g(s) = (s − mean) / std for states ``[P, B, D]`` under each agent's ``moments [P, 1 + 2D]`` (the number
    of states counted, their mean, the sum of their squared deviations); where a dimension's std is 0 (no
    state, or one value so far) it is only centred."""
    d = states.shape[-1]
    n, mean, m2 = moments[:, :1], moments[:, 1 : 1 + d], moments[:, 1 + d :]
    std = (m2 / n.clamp(min=1)).sqrt()
    scale = torch.where(std > 0, std, torch.ones_like(std))
    return (states - mean.unsqueeze(1)) / scale.unsqueeze(1)


def welford(moments: Tensor, x: Tensor, mask: Tensor) -> Tensor:
    """The moments after counting one more state ``x [P, D]`` for the agents of ``mask [P]`` (Welford's
    update: n += 1, δ = x − mean, mean += δ/n, M2 += δ·(x − new mean)); the others' unchanged."""
    d = x.shape[-1]
    n, mean, m2 = moments[:, :1], moments[:, 1 : 1 + d], moments[:, 1 + d :]
    m = mask.to(moments.dtype).unsqueeze(-1)
    n_new = n + m
    delta = x - mean
    mean_new = mean + m * delta / n_new.clamp(min=1)
    m2_new = m2 + m * delta * (x - mean_new)
    return torch.cat([n_new, mean_new, m2_new], dim=-1)


def simhash(projection: Tensor, states: Tensor) -> Tensor:
    """The code of every state, an integer in [0, 2^k): bit j is 1 where (A g(s))_j ≥ 0 (sgn taken as +1 at
    0), for ``projection`` A ``[P, k, D]`` and hashed states g(s) ``[P, B, D]``; shape ``[P, B]``."""
    k = projection.shape[1]
    z = torch.bmm(states, projection.transpose(1, 2))  # [P, B, k]
    weights = 2 ** torch.arange(k, dtype=torch.long, device=states.device)
    return ((z >= 0).long() * weights).sum(dim=-1)


def novelty(counts: Tensor) -> Tensor:
    """1 / √n, n read as at least 1 (the reward is β times it)."""
    return counts.clamp(min=1).rsqrt()


@register
class SimHashCount(Motivation):
    """SimHash counts as an agent kind: β / √n(φ(s')) as reward (module docstring)."""

    name = "count"

    def networks(self, obs_dim: int, action_dim: int) -> dict[str, tuple[MLPSpec, str | None]]:
        return {}  # nothing is learnt by a gradient

    def tables(self, obs_dim: int, action_dim: int) -> dict[str, TableSpec]:
        k = check_count_bits(self.settings.count_bits)
        return {
            "count_hash": TableSpec(k * obs_dim, "normal"),
            "count_table": TableSpec(2**k, "zeros"),
            "count_moments": TableSpec(1 + 2 * obs_dim, "zeros"),
        }

    def codes(self, nets: dict[str, Params], states: Tensor) -> Tensor:
        """φ of states ``[P, B, D]`` as integers ``[P, B]``, under each agent's A and (with
        ``count_normalise``) its running statistics."""
        k, d = self.settings.count_bits, states.shape[-1]
        projection = nets["count_hash"].view(-1, k, d)
        hashed = standardise(states, nets["count_moments"]) if self.settings.count_normalise else states
        return simhash(projection, hashed)

    def signals(
        self, nets: dict[str, Params], specs: dict[str, MLPSpec], obs: Tensor, action: Tensor, next_obs: Tensor
    ) -> Signals:
        counts = nets["count_table"].gather(1, self.codes(nets, next_obs))
        error = novelty(counts)
        return Signals(error, error.new_zeros(error.shape))  # no estimate: counts have no meta-critic

    def learn(
        self,
        nets: dict[str, Params],
        opt: dict[str, AdamState],
        specs: dict[str, MLPSpec],
        current: Batch,
        replay: dict[str, Batch] | None,
        mask: Tensor,
        step: OptimiserStep,
    ) -> tuple[dict[str, Params], dict[str, AdamState], Signals]:
        """Count each masked agent's next state of this step (its rows of ``current`` are one transition):
        first the running statistics, then the code's count; the :class:`Signals` of the current transition
        with its own visit counted. ``replay`` is not read: a count is of the states reached, once each."""
        x = current["next_obs"][:, 0]
        moments = welford(nets["count_moments"], x, mask)
        counted = {**nets, "count_moments": moments}
        code = self.codes(counted, x.unsqueeze(1))  # [P, 1]
        table = nets["count_table"].scatter_add(1, code, mask.to(nets["count_table"].dtype).unsqueeze(-1))
        new = {"count_moments": moments, "count_table": table}
        seen = self.signals({**counted, **new}, specs, current["obs"], current["action"], current["next_obs"])
        return new, {}, seen

    def reward(self, signals: Signals) -> Tensor:
        return self.settings.count_beta * signals.error
