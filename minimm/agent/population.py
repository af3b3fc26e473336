"""The four agents of Table I as one population: P DDPG agents, each with a forward model and a meta-critic.

The agents differ only in the intrinsic reward added to the external one (:mod:`minimm.core.motivations`,
chapters 6-8). A population may mix kinds and seeds; its agents share nothing but the arrays they are
stored in. Each agent draws every random number from generators derived from its own seed only, and every
update is masked per agent, so agent i of a population follows the trajectory of agent i trained alone
(appendix E). The agents of a population may have different learning rates: the authors' code ran different
ones for the agents of one environment.

One environment step of the whole population is :meth:`PopulationAgent.observe`: store the transitions,
draw the minibatch rows, then one update (:func:`minimm.core.update.update`, wrapped for speed by
:class:`minimm.core.compiled.FastUpdate`). :mod:`minimm.agent.reference` is the same agent, one at a time, in plain
PyTorch.
"""

from __future__ import annotations

import copy
import dataclasses
from typing import Any, Sequence

import numpy as np
import torch
from torch import Tensor

from minimm.config import PER_AGENT_FIELDS, Config, differences
from minimm.core.compiled import AdamClock, FastUpdate, NextActions, cached_greedy
from minimm.core.ddpg import DDPGSettings, q_value
from minimm.core.motivations import MotivationSettings, PopulationMotivation
from minimm.core.networks import MLPSpec, Params, actor_spec, critic_spec, init_mlp, mlp_forward
from minimm.core.noise import GaussianNoise, Noise, OrnsteinUhlenbeckNoise
from minimm.core.optim import AdamState, adam_init
from minimm.core.replay import ReplayBuffer
from minimm.core.rng import BlockStream, agent_generators
from minimm.core.update import DDPG_OPTIMISED, UpdateSettings


def check_population(configs: Sequence[Config]) -> Config:
    """Check that the configurations can share one population (they may differ only in the fields of
    :data:`~minimm.config.PER_AGENT_FIELDS`: agent, seed, episodes and learning rates) and return the first.
    Introduced in appendix E.
    """
    if not configs:
        raise ValueError("a population needs at least one configuration")
    first = configs[0]
    for i, c in enumerate(configs[1:], start=1):
        diff = differences(first, c, ignore=PER_AGENT_FIELDS)
        if diff:
            raise ValueError(f"configurations 0 and {i} cannot share a population; they differ in {diff}")
    return first


def motivation_settings(configs: Sequence[Config]) -> MotivationSettings:
    """The :class:`~minimm.core.motivations.MotivationSettings` of a population: each of its fields from the
    configuration's setting of the same name (shared by the population's configurations,
    :func:`check_population`)."""
    return MotivationSettings(**{f.name: getattr(configs[0], f.name) for f in dataclasses.fields(MotivationSettings)})


def _check_finite(name: str, value: np.ndarray, indices: np.ndarray) -> None:
    """Raise FloatingPointError naming the agents whose rows of ``value`` hold NaN or inf."""
    value = np.asarray(value)
    if np.isfinite(value.sum()):  # one reduction on the hot path; locate the culprits only on failure
        return
    rows = ~np.isfinite(value.reshape(len(indices), -1)).all(axis=1)
    if rows.any():
        raise FloatingPointError(
            f"{name} of agent(s) {indices[rows].tolist()} contains NaN or inf: {value[rows].tolist()}"
        )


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
        self.motivation_settings = motivation_settings(configs)
        self.motivation = PopulationMotivation(self.kinds, self.motivation_settings)
        self.kind_codes = self.motivation.kind_codes
        modules = self.motivation.networks(obs_dim, action_dim)
        self.specs: dict[str, MLPSpec] = {
            "actor": actor_spec(obs_dim, action_dim, c.actor_hidden),
            "critic": critic_spec(obs_dim, action_dim, c.critic_hidden),
            **{name: spec for name, (spec, _) in modules.items()},
        }
        self.generators = [agent_generators(seed) for seed in self.seeds]
        # Every agent draws its networks from its own init stream, actor and critic first whatever its kind
        # (agents of every kind with one seed start from the same actor and critic), then its own kind's
        # modules: it starts as it would alone. Networks of other kinds' modules in the population, which it
        # never reads, come from a copy of the stream, which goes on as it would alone.
        # A kind's tables (state that is no network, minimm.core.motivations.TableSpec) are drawn the same way.
        tables = self.motivation.tables(obs_dim, action_dim)
        rows: dict[str, list[Params]] = {name: [] for name in (*self.specs, *tables)}

        def draw(name: str, rng: np.random.Generator) -> Params:
            spec = tables.get(name)
            return init_mlp(self.specs[name], [rng], self.dtype) if spec is None else spec.init([rng], self.dtype)

        for g, (own, foreign) in zip(self.generators, self.motivation.draw_orders(obs_dim, action_dim)):
            for name in ("actor", "critic", *own):
                rows[name].append(draw(name, g["init"]))
            spare = copy.deepcopy(g["init"])
            for name in foreign:
                rows[name].append(draw(name, spare))
        init = {name: torch.cat(r) for name, r in rows.items()}
        self.nets: dict[str, Params] = {
            "actor": init["actor"],
            "critic": init["critic"],
            "actor_target": init["actor"].clone(),
            "critic_target": init["critic"].clone(),
            **{name: init[name] for name in (*modules, *tables)},
        }
        # Each learning rate, one per agent, has one holder: DDPG's settings the actor's and critic's, the
        # update's settings those of the modules' optimised networks (each names its configuration field).
        ddpg = DDPGSettings(
            gamma=c.gamma,
            tau=c.tau,
            lr_actor=tuple(x.lr_actor for x in configs),
            lr_critic=tuple(x.lr_critic for x in configs),
        )
        module_rates = {n: tuple(getattr(x, f) for x in configs) for n, (_, f) in modules.items() if f is not None}
        settings = UpdateSettings(specs=self.specs, ddpg=ddpg, motivation=self.motivation, module_rates=module_rates)
        optimised = list(settings.rates)
        self.opt: dict[str, AdamState] = {name: adam_init(self.nets[name]) for name in optimised}
        self.clock = AdamClock(self.opt, settings.rates, self.dtype)
        # One storage where the capacities agree: sampled by separate generators, it equals separate buffers.
        self.buffer = self.motivation_buffer = ReplayBuffer(
            self.population, c.buffer_size, obs_dim, action_dim, self.dtype
        )
        if c.motivation_training == "replay" and c.motivation_buffer_size != c.buffer_size:
            self.motivation_buffer = ReplayBuffer(
                self.population, c.motivation_buffer_size, obs_dim, action_dim, self.dtype
            )
        noise_rngs = [g["noise"] for g in self.generators]
        self.noise: Noise = (
            OrnsteinUhlenbeckNoise(noise_rngs, action_dim, c.noise_mu, c.noise_sigma, c.noise_theta, c.noise_dt)
            if c.noise == "ou"
            else GaussianNoise(noise_rngs, action_dim, c.noise_sigma)
        )
        # Minibatch rows come from per-agent uniform streams, one per purpose.
        self.samplers = {
            name: BlockStream([g[name] for g in self.generators], "uniform", 64 * batch)
            for name, batch in (
                ("replay", c.batch_size),
                ("fm_replay", c.motivation_batch_size),
                ("mc_replay", c.motivation_batch_size),
            )
        }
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
        _check_finite("state", obs, idx)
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
        n, c = len(idx), self.config
        for name, value, width in (
            ("obs", obs, self.obs_dim),
            ("action", action, self.action_dim),
            ("next_obs", next_obs, self.obs_dim),
        ):
            if np.shape(value) != (n, width):
                raise ValueError(f"{name} has shape {np.shape(value)}, expected ({n}, {width})")
        if np.shape(reward) != (n,) or np.shape(done) != (n,):
            raise ValueError(f"reward and done must have shape ({n},), got {np.shape(reward)} and {np.shape(done)}")
        for name, value in (("obs", obs), ("action", action), ("reward", reward), ("next_obs", next_obs)):
            _check_finite(name, value, idx)
        self.buffer.add(idx, obs, action, reward, next_obs, done)
        if self.motivation_buffer is not self.buffer:
            self.motivation_buffer.add(idx, obs, action, reward, next_obs, done)
        stepping = np.zeros(self.population, dtype=bool)
        stepping[idx] = True
        ddpg_mask = stepping & (self.buffer.size > c.batch_size)
        distinct = c.replay_sampling == "distinct"
        rows = self.buffer.draw_rows(c.batch_size, self.samplers["replay"], ddpg_mask, distinct)
        current = {
            k: self._padded(np.asarray(v), idx, w)
            for k, v, w in (
                ("obs", obs, self.obs_dim),
                ("action", action, self.action_dim),
                ("next_obs", next_obs, self.obs_dim),
            )
        }
        replay_rows = None
        motivation_mask = stepping
        if c.motivation_training == "replay":
            motivation_mask = stepping & (self.motivation_buffer.size > c.motivation_batch_size)
            if self.motivation.trains:
                replay_rows = {
                    k: self.motivation_buffer.draw_rows(
                        c.motivation_batch_size, self.samplers[f"{k}_replay"], motivation_mask, distinct
                    )
                    for k in ("fm", "mc")
                }
        masks = {name: ddpg_mask if name in DDPG_OPTIMISED else motivation_mask for name in self.opt}
        steps_after = self.clock.after(masks)
        self.nets, self.opt, info = self.fast(
            self.nets,
            self.opt,
            rows,
            replay_rows,
            current,
            self.kind_codes,
            ddpg_mask,
            motivation_mask,
            self.clock.factors(steps_after),
        )
        self.clock.steps = steps_after
        self.updates += ddpg_mask
        position = np.full(self.population, -1, dtype=np.int64)
        position[idx] = np.arange(n)
        self._next_actions = NextActions.of(
            position,
            np.array(next_obs, dtype=self.np_dtype),
            info.pop("next_action").detach().numpy()[idx].astype(self.np_dtype),
            self.nets["actor"],
        )
        out = {k: v.detach().numpy()[idx].astype(np.float64) for k, v in info.items()}
        if "intrinsic" not in out:
            out["intrinsic"] = np.zeros(n)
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
        and the state of its generators (tensors cloned, picklable)."""
        return {
            "kind": self.kinds[index],
            "seed": self.seeds[index],
            "updates": int(self.updates[index]),
            "nets": {name: p[index].clone() for name, p in self.nets.items()},
            "opt": {name: {part: o[part][index].clone() for part in ("m", "v", "t")} for name, o in self.opt.items()},
            "buffer": self.buffer.get_state(index),
            "motivation_buffer": None
            if self.motivation_buffer is self.buffer
            else self.motivation_buffer.get_state(index),
            "noise": self.noise.get_state(index),
            "generators": {name: g.bit_generator.state for name, g in self.generators[index].items()},
            "samplers": {name: stream.get_state(index) for name, stream in self.samplers.items()},
        }

    def set_agent_state(self, index: int, state: dict[str, Any]) -> None:
        """Restore agent ``index`` from :meth:`get_agent_state`'s result."""
        if state["kind"] != self.kinds[index] or state["seed"] != self.seeds[index]:
            raise ValueError(
                f"checkpoint of ({state['kind']}, seed {state['seed']}) cannot restore agent "
                f"{index} ({self.kinds[index]}, seed {self.seeds[index]})"
            )
        for name, p in self.nets.items():
            p[index] = state["nets"][name]
        for name, o in self.opt.items():
            for part in ("m", "v", "t"):
                o[part][index] = state["opt"][name][part]
        self.clock.restore(index, self.opt)
        self.buffer.set_state(index, state["buffer"])
        if self.motivation_buffer is not self.buffer:
            self.motivation_buffer.set_state(index, state["motivation_buffer"])
        self.noise.set_state(index, state["noise"])
        for name, g in self.generators[index].items():
            g.bit_generator.state = state["generators"][name]
        for name, stream in self.samplers.items():
            stream.set_state(index, state["samplers"][name])
        self.updates[index] = state["updates"]
