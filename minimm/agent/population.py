"""The four agents of Table I as one population: P DDPG agents, each with a forward model and a meta-critic.

The agents differ only in the intrinsic reward added to the external one (:mod:`minimm.core.motivations`,
chapters 6-8). A population may mix kinds and seeds; its agents share nothing but the arrays they are
stored in. Each agent draws every random number from generators derived from its own seed only, and every
update is masked per agent, so agent i of a population follows the trajectory of agent i trained alone
(appendix E). The agents of a population may have different learning rates: the authors' code ran different
ones for the agents of one environment.

One environment step of the whole population is :meth:`PopulationAgent.observe`: store the transitions and
draw the minibatch rows (:mod:`minimm.agent.buffers`), then one update (:func:`minimm.core.update.update`,
wrapped for speed by :class:`minimm.core.compiled.FastUpdate`). The core's settings come from the
configurations in :mod:`minimm.agent.settings`, the first weights from :mod:`minimm.agent.weights`, and one
agent's checkpoint state is :mod:`minimm.agent.checkpoint`'s. :mod:`minimm.agent.reference` is the same
agent, one at a time, in plain PyTorch.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
import torch
from torch import Tensor

from minimm.agent.buffers import Buffers
from minimm.agent.checkpoint import agent_state, restore_agent
from minimm.agent.inputs import check_finite, check_transitions
from minimm.agent.settings import check_population, exploration_noise, motivation_settings, update_settings
from minimm.agent.weights import initial_networks
from minimm.config import Config
from minimm.core.compiled import AdamClock, FastUpdate, NextActions, cached_greedy
from minimm.core.ddpg import q_value
from minimm.core.motivations import PopulationMotivation
from minimm.core.networks import MLPSpec, Params, actor_spec, critic_spec, mlp_forward
from minimm.core.optim import AdamState, adam_init
from minimm.core.rng import agent_generators
from minimm.core.update import DDPG_OPTIMISED


class PopulationAgent:
    """P agents (any mix of kinds and seeds) stacked on a leading axis. Introduced in chapter 8 and appendix E.

    Parameters
    ----------
    configs:
        One configuration per agent; they may differ only in ``agent``, ``seed``, ``episodes`` and the
        learning rates.
    obs_dim, action_dim:
        Sizes of the environment's state and action.
    host_adam_factors:
        Give the update the Adam bias corrections computed on the host (:class:`~minimm.core.compiled.AdamClock`;
        the compiled update needs them). ``False``, eager only: each Adam step computes its own, as plain code
        does (``tests/test_agents.py`` checks the two agree).
    """

    def __init__(
        self, configs: Sequence[Config], obs_dim: int, action_dim: int, host_adam_factors: bool = True
    ) -> None:
        self.config = c = check_population(configs)
        self.kinds, self.seeds = [x.agent for x in configs], [x.seed for x in configs]
        self.obs_dim, self.action_dim = obs_dim, action_dim
        self.dtype = torch.float64 if c.dtype == "float64" else torch.float32
        self.np_dtype: type[np.floating[Any]] = np.float64 if c.dtype == "float64" else np.float32
        self.motivation = PopulationMotivation(self.kinds, motivation_settings(configs))
        self.kind_codes = self.motivation.kind_codes
        modules = self.motivation.networks(obs_dim, action_dim)
        self.specs: dict[str, MLPSpec] = {
            "actor": actor_spec(obs_dim, action_dim, c.actor_hidden),
            "critic": critic_spec(obs_dim, action_dim, c.critic_hidden),
            **{name: spec for name, (spec, _) in modules.items()},
        }
        self.generators = [agent_generators(seed) for seed in self.seeds]
        draw_orders = self.motivation.draw_orders(obs_dim, action_dim)
        tables = self.motivation.tables(obs_dim, action_dim)
        self.nets: dict[str, Params] = initial_networks(self.specs, self.generators, draw_orders, self.dtype, tables)
        settings = update_settings(configs, self.specs, self.motivation, modules)
        optimised = list(settings.rates)
        self.opt: dict[str, AdamState] = {name: adam_init(self.nets[name]) for name in optimised}
        self.clock = AdamClock(self.opt, settings.rates, self.dtype)
        self.buffers = Buffers(c, self.population, obs_dim, action_dim, self.dtype, self.generators)
        #: DDPG's replay buffer and the modules' (the same one unless :class:`Buffers` gives them their own).
        self.buffer, self.motivation_buffer = self.buffers.ddpg, self.buffers.motivation
        self.noise = exploration_noise(c, [g["noise"] for g in self.generators], action_dim)
        self.updates = np.zeros(self.population, dtype=np.int64)
        self.fast = FastUpdate(settings, self.buffer, self.motivation_buffer, optimised, c.compile, host_adam_factors)
        self._next_actions: NextActions | None = None

    @property
    def population(self) -> int:
        return len(self.kinds)

    def _padded(self, values: np.ndarray, indices: np.ndarray, width: int) -> Tensor:
        """Rows of ``values`` placed at ``indices`` of a zero ``[P, 1, width]`` tensor."""
        full = np.zeros((self.population, 1, width), dtype=self.np_dtype)
        full[indices, 0] = values
        return torch.from_numpy(full)

    def act(self, obs: np.ndarray, indices: Sequence[int] | np.ndarray, explore: bool = True) -> np.ndarray:
        """Actions for the agents in ``indices`` given their states ``obs [n, obs_dim]``.
        Introduced in chapter 5.

        With ``explore`` the agent's noise is added; the result is not clipped (the environment clips, and
        the buffer stores the noisy action, as the authors' code did).
        """
        idx = np.asarray(indices, dtype=np.int64)
        action = cached_greedy(self._next_actions, self.nets["actor"], np.asarray(obs), idx, self.greedy_actions)
        if explore:
            action = (action.astype(np.float64) + self.noise.sample(idx)).astype(self.np_dtype)
        return action

    def greedy_actions(self, actor: Params, obs: np.ndarray, indices: Sequence[int] | np.ndarray) -> np.ndarray:
        """Noise-free actions of the agents in ``indices`` under ``actor`` (e.g. a snapshot taken when an
        episode ended: the trainer's test episodes run on such snapshots while training goes on)."""
        idx = np.asarray(indices, dtype=np.int64)
        obs = np.asarray(obs)
        if obs.shape != (len(idx), self.obs_dim):
            raise ValueError(f"obs has shape {obs.shape}, expected ({len(idx)}, {self.obs_dim})")
        check_finite("state", obs, idx)
        with torch.no_grad():
            out = self.fast.act(actor, self._padded(obs, idx, self.obs_dim))
        return out[idx, 0].numpy().astype(self.np_dtype)

    def reset_noise(self, index: int) -> None:
        """Start a new episode of agent ``index``'s exploration noise."""
        self.noise.reset(index)

    def observe(
        self,
        indices: Sequence[int] | np.ndarray,
        obs: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        next_obs: np.ndarray,
        done: np.ndarray,
    ) -> dict[str, np.ndarray]:
        """Store one transition per agent in ``indices`` and run one update of the population.
        Introduced in chapter 8.

        ``done`` marks transitions after which the critic does not bootstrap. Returns, for the agents in
        ``indices``, the intrinsic reward of their current transition (``intrinsic``), and where the
        population has motivation modules the error ``error`` and estimate ``estimate`` behind it.
        """
        idx = np.asarray(indices, dtype=np.int64)
        check_transitions(idx, obs, action, reward, next_obs, done, self.obs_dim, self.action_dim)
        self.buffers.add(idx, obs, action, reward, next_obs, done)
        stepping = np.zeros(self.population, dtype=bool)
        stepping[idx] = True
        ddpg_mask, rows, motivation_mask, replay_rows = self.buffers.draw(stepping, self.motivation.trains)
        widths = {"obs": self.obs_dim, "action": self.action_dim, "next_obs": self.obs_dim}
        given = {"obs": obs, "action": action, "next_obs": next_obs}
        current = {k: self._padded(np.asarray(given[k]), idx, w) for k, w in widths.items()}
        masks = {name: ddpg_mask if name in DDPG_OPTIMISED else motivation_mask for name in self.opt}
        steps_after = self.clock.after(masks)
        factors = self.clock.factors(steps_after)
        self.nets, self.opt, info = self.fast(
            self.nets, self.opt, rows, replay_rows, current, self.kind_codes, ddpg_mask, motivation_mask, factors
        )
        self.clock.steps = steps_after
        self.updates += ddpg_mask
        position = np.full(self.population, -1, dtype=np.int64)
        position[idx] = np.arange(len(idx))
        next_action = info.pop("next_action").detach().numpy()[idx].astype(self.np_dtype)
        self._next_actions = NextActions.of(
            position, np.array(next_obs, dtype=self.np_dtype), next_action, self.nets["actor"]
        )
        out = {k: v.detach().numpy()[idx].astype(np.float64) for k, v in info.items()}
        if "intrinsic" not in out:
            out["intrinsic"] = np.zeros(len(idx))
        return out

    def evaluate(
        self, index: int, obs: np.ndarray, action: np.ndarray | None = None, next_obs: np.ndarray | None = None
    ) -> dict[str, np.ndarray]:
        """What agent ``index``'s modules say on a set of states ``obs [n, obs_dim]``. Introduced in chapter 12.

        Returns the actor's action and the critic's Q at that action; with ``action`` and ``next_obs`` also
        the modules' error and estimate and the agent's intrinsic reward on those transitions.
        """
        with torch.no_grad():
            s = torch.as_tensor(np.asarray(obs, dtype=self.np_dtype)).unsqueeze(0)
            one = {name: p[index : index + 1] for name, p in self.nets.items()}
            mu = mlp_forward(one["actor"], self.specs["actor"], s)
            out = {"action": mu[0].numpy(), "q": q_value(one["critic"], self.specs["critic"], s, mu)[0].numpy()}
            if action is not None and next_obs is not None:
                a = torch.as_tensor(np.asarray(action, dtype=self.np_dtype)).unsqueeze(0)
                s2 = torch.as_tensor(np.asarray(next_obs, dtype=self.np_dtype)).unsqueeze(0)
                seen = self.motivation.agent_modules(index).signals(one, self.specs, s, a, s2)
                r = self.motivation.reward(self.kind_codes[index : index + 1], seen)
                out.update(error=seen.error[0].numpy(), estimate=seen.estimate[0].numpy(), intrinsic=r[0].numpy())
        return {k: v.astype(np.float64) for k, v in out.items()}

    def get_agent_state(self, index: int) -> dict[str, Any]:
        """Everything agent ``index`` needs to continue identically: networks, optimisers, buffers, noise
        and the state of its generators (:func:`minimm.agent.checkpoint.agent_state`)."""
        return agent_state(self, index)

    def set_agent_state(self, index: int, state: dict[str, Any]) -> None:
        """Restore agent ``index`` from :meth:`get_agent_state`'s result."""
        restore_agent(self, index, state)
