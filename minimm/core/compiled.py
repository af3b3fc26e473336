"""What makes the update fast on a CPU, kept apart from the mathematics (:mod:`minimm.core.update`).

Appendix E measures what it buys.

:class:`FastUpdate` wraps the pure update:

* the minibatches are gathered inside the update, at rows drawn on the host, so that ``torch.compile``
  fuses each gather into the first layer that reads it;
* the Adam bias corrections come from the host (:class:`AdamClock`): inside the graph the compiler
  evaluates ``β ** t`` again in its loop over the parameters. The wrapper builds the optimiser step that
  carries them (:func:`~minimm.core.optim.adam_stepper`) and hands it to the update, so that neither DDPG
  nor a kind's ``learn`` knows of them;
* the same graph computes each agent's greedy action in the state it has just reached, with the actor it
  has just produced; :func:`cached_greedy` hands it to the next ``act`` (every step but an episode's first);
* a transition the modules learn online is passed to them twice (see ``FastUpdate._step``), which keeps
  their weight gradients matrix products in the compiled graph;
* subnormal floats are flushed to zero during the update (:func:`flush_subnormals`).

Each of these computes what the plain update computes (``tests/test_agents.py``: compiled equals eager;
``tests/test_records_unchanged.py``: the committed grids' bits). What each one saves:
``benchmarks/README.md``.
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Callable, Iterator, Mapping, Sequence

import numpy as np
import torch
from torch import Tensor

from minimm.core.networks import Params, mlp_forward
from minimm.core.optim import AdamFactors, AdamState, adam_factors, adam_stepper
from minimm.core.replay import Batch, ReplayBuffer
from minimm.core.update import StepData, UpdateSettings, update


@contextmanager
def flush_subnormals() -> Iterator[None]:
    """Flush subnormal floats (``|x| < 1.2e-38`` in float32) to zero inside the block. Introduced in appendix F.

    The Adam moments of weights whose gradient stays zero (dead ReLU units, a meta-critic whose error is
    tiny) decay into that range and stick there, and a CPU computes on subnormals far more slowly.
    What flushing changes in an update is below 1e-30. PyTorch's default is restored afterwards, for
    whatever runs next in this thread.
    """
    torch.set_flush_denormal(True)
    try:
        yield
    finally:
        torch.set_flush_denormal(False)


class AdamClock:
    """Host copies of every optimised network's Adam step counts, ``[N, P]``, and the factors they give.
    Introduced in appendix E.

    Reading the N counter tensors back from the update would cost more than the rest of its work.
    ``rates`` holds every optimised network's learning rate, per agent or one for all, by name (the rows in
    its order): the update's own (:attr:`minimm.core.update.UpdateSettings.rates`).
    """

    def __init__(
        self, opt: dict[str, AdamState], rates: Mapping[str, float | Sequence[float]], dtype: torch.dtype
    ) -> None:
        self.names, self.dtype = tuple(rates), dtype
        self.rates = np.array([np.broadcast_to(rates[name], (len(opt[name]["t"]),)) for name in self.names])
        self.steps = np.stack([opt[name]["t"].numpy().astype(np.float64) for name in self.names])

    def after(self, masks: dict[str, np.ndarray]) -> np.ndarray:
        """The step counts after an update in which network ``n`` steps for the agents of ``masks[n]``."""
        return self.steps + np.stack([masks[name] for name in self.names])

    def factors(self, steps_after: np.ndarray) -> AdamFactors:
        """The Adam bias corrections of an update, one row per network."""
        return adam_factors(steps_after, self.rates, self.dtype)

    def restore(self, index: int, opt: dict[str, AdamState]) -> None:
        """Read agent ``index``'s counts from its Adam states (after a checkpoint is loaded)."""
        for k, name in enumerate(self.names):
            self.steps[k, index] = float(opt[name]["t"][index])


@dataclass(frozen=True)
class NextActions:
    """Greedy actions the last update computed, with its new actor, for the states it ended in.
    Introduced in appendix E.
    """

    position: np.ndarray  # [P]: row of each agent in the arrays below, -1 for agents not in that update
    obs: np.ndarray  # [n, obs_dim]
    action: np.ndarray  # [n, action_dim]
    actor: Tensor  # the actor tensor they come from, and its version counter: any change invalidates them
    version: int

    @classmethod
    def of(cls, position: np.ndarray, obs: np.ndarray, action: np.ndarray, actor: Tensor) -> "NextActions":
        """The cache of ``action`` for ``obs``, computed with ``actor`` as it is now.

        An in-place write to the actor (appendix E's exercise nudges one agent's weights) must invalidate
        the cache, and only the tensor's version counter sees one without reading the weights: PyTorch has
        no public name for it, so this module alone reads ``Tensor._version``.
        """
        return cls(position, obs, action, actor, actor._version)


def cached_greedy(
    cache: NextActions | None,
    actor: Params,
    obs: np.ndarray,
    idx: np.ndarray,
    compute: Callable[[Params, np.ndarray, np.ndarray], np.ndarray],
) -> np.ndarray:
    """Greedy actions of ``actor`` for the agents ``idx`` in states ``obs``: from ``cache`` where an agent's
    state is the one its last update ended in and the actor is unchanged, else by ``compute(actor, obs, idx)``.
    Introduced in appendix E.
    """
    if (
        cache is None
        or cache.actor is not actor
        or actor._version != cache.version
        or obs.shape != (len(idx),) + cache.obs.shape[1:]
    ):
        return compute(actor, obs, idx)
    pos = cache.position[idx]
    hit = pos >= 0
    hit[hit] = (cache.obs[pos[hit]] == obs[hit]).all(axis=1)  # a NaN never matches: compute() checks it
    if hit.all():
        return cache.action[pos]
    out = np.empty((len(idx),) + cache.action.shape[1:], dtype=cache.action.dtype)
    out[hit] = cache.action[pos[hit]]
    out[~hit] = compute(actor, obs[~hit], idx[~hit])
    return out


class FastUpdate:
    """The population's update and actor, compiled as one graph each where ``compile`` is set.
    Introduced in appendix E.

    ``settings`` are the update's; ``buffer`` and ``motivation_buffer`` the population's replay buffers
    (their :attr:`~minimm.core.replay.ReplayBuffer.data` is passed to each call); ``optimised`` the networks
    with an Adam state, in the order of the rows of the factors passed to each call. ``host_factors=False``
    drops those factors, so that each Adam step computes its own from its own learning rate, as plain code
    does: eager only, to test that the host's give the same numbers.
    """

    def __init__(
        self,
        settings: UpdateSettings,
        buffer: ReplayBuffer,
        motivation_buffer: ReplayBuffer,
        optimised: Sequence[str],
        compile: bool,
        host_factors: bool = True,
    ) -> None:
        if compile and not host_factors:
            raise ValueError("the compiled update needs the Adam factors from the host (host_factors=True)")
        self.settings, self.buffer, self.motivation_buffer = settings, buffer, motivation_buffer
        self.optimised, self.host_factors = tuple(optimised), host_factors
        step: Callable[..., Any] = self._step
        act: Callable[..., Tensor] = self._act
        if compile:
            step = torch.compile(step, fullgraph=True, dynamic=False)
            act = torch.compile(act, fullgraph=True, dynamic=False)
        self._step_fn, self.act = step, act

    def _act(self, actor: Params, obs: Tensor) -> Tensor:
        return mlp_forward(actor, self.settings.specs["actor"], obs)

    def _step(
        self,
        nets: dict[str, Params],
        opt: dict[str, AdamState],
        rows: Tensor,
        data: Tensor,
        replay_rows: dict[str, Tensor] | None,
        replay_data: Tensor,
        current: Batch,
        kind_codes: Tensor,
        ddpg_mask: Tensor,
        motivation_mask: Tensor,
        adam: AdamFactors | None,
    ) -> tuple[dict[str, Params], dict[str, AdamState], dict[str, Tensor]]:
        factors: dict[str, AdamFactors] = {}
        if adam is not None:
            factors = {
                name: AdamFactors(adam.step_size[k], adam.bias2_sqrt[k]) for k, name in enumerate(self.optimised)
            }
        batch = self.buffer.gather(data, rows)
        replay = None
        if replay_rows is not None:
            replay = {k: self.motivation_buffer.gather(replay_data, r) for k, r in replay_rows.items()}
        learned = current
        if replay is None:
            # Modules that learn online see the transition twice: the mean over two equal rows is the same
            # loss and gradient, and the compiler then keeps each weight gradient a matrix product instead of
            # a loop fused with Adam. The eager update (compile off) does the same, so the two stay equal.
            learned = {k: v.expand(-1, 2, -1) for k, v in current.items()}
        step = StepData(batch, learned, replay, kind_codes, ddpg_mask, motivation_mask)
        nets, opt, info = update(self.settings, nets, opt, step, adam_stepper(self.settings.rates, factors))
        # The next action of each agent, by the actor just updated (reused by act(), see cached_greedy).
        info["next_action"] = mlp_forward(nets["actor"], self.settings.specs["actor"], current["next_obs"])[:, 0]
        return nets, opt, info

    def __call__(
        self,
        nets: dict[str, Params],
        opt: dict[str, AdamState],
        rows: Tensor,
        replay_rows: dict[str, Tensor] | None,
        current: Batch,
        kind_codes: Tensor,
        ddpg_mask: np.ndarray,
        motivation_mask: np.ndarray,
        adam: AdamFactors | None,
    ) -> tuple[dict[str, Params], dict[str, AdamState], dict[str, Tensor]]:
        """One update of the population; ``adam`` holds the Adam factors, one row per optimised network."""
        with flush_subnormals():
            return self._step_fn(
                nets,
                opt,
                rows,
                self.buffer.data,
                replay_rows,
                self.motivation_buffer.data,
                current,
                kind_codes,
                torch.from_numpy(ddpg_mask),
                torch.from_numpy(motivation_mask),
                adam if self.host_factors else None,
            )
