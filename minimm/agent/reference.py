"""One agent of the paper in plain PyTorch, to read in one sitting: ``nn.Module`` networks, ``torch.optim.Adam``
and a list for a replay buffer.

It is the agent chapters 5-8 build piece by piece: DDPG (chapter 5), the forward model and its prediction
error (chapter 6), the meta-critic and predictive surprise (chapter 7), and the four kinds' rewards with
the gate (chapter 8). The paper's formulas come from :mod:`minimm.paper.formulas`, as in the library.
:func:`train` is the paper's protocol for it in one plain loop (chapter 8). It stands on the paper's
formulas, the settings, the environments and the library's core only: nothing of the population agent.

:class:`minimm.agent.population.PopulationAgent` computes the same thing for many agents at once, with the speed
machinery of :mod:`minimm.core.compiled`; ``tests/test_reference.py`` runs the two side by side. To make that
possible this agent draws its random numbers as the library does, each from its own stream of the seed
(:func:`minimm.core.rng.agent_generators`): the initial weights from ``init`` (network by network, each
layer's weights then its biases), the exploration noise from ``noise``, and the rows of each minibatch
from ``replay`` (``fm_replay`` and ``mc_replay`` for the modules' minibatches under replay training).

Example
-------
>>> from minimm.config import preset
>>> agent = ReferenceAgent(preset("mountaincar", "gated", dtype="float64"), obs_dim=2, action_dim=1)
>>> action = agent.act(np.zeros(2))
"""

from __future__ import annotations

import copy
import math

import numpy as np
import torch
from torch import Tensor, nn

from minimm.config import Config
from minimm.core.networks import MLPSpec, actor_spec, critic_spec, forward_model_spec, meta_critic_spec
from minimm.core.rng import agent_generators, environment_seeds
from minimm.envs import make_population_env
from minimm.kinds import AGENT_KINDS
from minimm.paper.formulas import exp_surprise_reward, gated_reward, prediction_error, surprise_reward

Batch = dict[str, Tensor]


class MLP(nn.Module):
    """Two hidden ReLU layers; an optional side input joins after the first (the critic's action).
    Introduced in chapter 5.

    The weights follow the authors' code: Xavier-uniform hidden weights, output weights uniform in
    ±``spec.out_init``, biases uniform in ±1/sqrt(fan_in), all drawn from ``rng``.
    """

    def __init__(self, spec: MLPSpec, rng: np.random.Generator, dtype: torch.dtype) -> None:
        super().__init__()
        sizes = spec.layer_shapes()
        linears = [nn.utils.skip_init(nn.Linear, i, o, dtype=dtype) for i, o in sizes]
        self.layers = nn.ModuleList(linears)
        self.squash = spec.output == "tanh"
        with torch.no_grad():
            for k, (layer, (fan_in, fan_out)) in enumerate(zip(linears, sizes)):
                bound = spec.out_init if k == len(sizes) - 1 else math.sqrt(6.0 / (fan_in + fan_out))
                layer.weight.copy_(torch.as_tensor(rng.uniform(-bound, bound, size=(fan_in, fan_out)).T))
                layer.bias.copy_(
                    torch.as_tensor(rng.uniform(-1 / math.sqrt(fan_in), 1 / math.sqrt(fan_in), size=fan_out))
                )

    def forward(self, x: Tensor, side: Tensor | None = None) -> Tensor:
        h = torch.relu(self.layers[0](x))
        if side is not None:
            h = torch.cat([h, side], dim=-1)
        out = self.layers[2](torch.relu(self.layers[1](h)))
        return torch.tanh(out) if self.squash else out


class RingBuffer:
    """The last ``capacity`` transitions in a list; a new one overwrites the oldest. Introduced in chapter 5."""

    def __init__(self, capacity: int) -> None:
        self.capacity, self.next = capacity, 0
        self.items: list[tuple[Tensor, ...]] = []

    def __len__(self) -> int:
        return len(self.items)

    def add(self, transition: tuple[Tensor, ...]) -> None:
        if len(self.items) < self.capacity:
            self.items.append(transition)
        else:
            self.items[self.next] = transition
        self.next = (self.next + 1) % self.capacity

    def sample(self, batch_size: int, rng: np.random.Generator, distinct: bool = False) -> Batch:
        """A minibatch drawn uniformly: with replacement, the rows ⌊u · size⌋ of uniform numbers u; with
        ``distinct``, without replacement (as Python's ``random.sample`` in the authors' code) by a partial
        Fisher-Yates shuffle of the row numbers on the same numbers u: step j swaps position j with
        position j + ⌊u_j · (size - j)⌋ and takes what lands at j."""
        u = rng.random(batch_size)
        if not distinct:
            rows = (u * len(self.items)).astype(np.int64)
        else:
            if batch_size > len(self.items):
                raise ValueError(f"cannot draw {batch_size} distinct rows from {len(self.items)} transitions")
            moved: dict[int, int] = {}  # position -> row number now there, where the shuffle changed it
            rows = np.empty(batch_size, dtype=np.int64)
            for j in range(batch_size):
                k = j + int(u[j] * (len(self.items) - j))
                rows[j] = moved.get(k, k)
                moved[k] = moved.get(j, j)
        columns = zip(*(self.items[i] for i in rows))
        return dict(zip(("obs", "action", "reward", "next_obs", "done"), map(torch.stack, columns)))


class ReferenceAgent:
    """One agent of kind ``config.agent``, one of the paper's four (baseline, forward_model, meta_critic,
    gated); any other kind is a ValueError.
    Introduced in chapters 5-8.

    Parameters
    ----------
    config:
        The agent's settings (:func:`minimm.presets.preset`).
    obs_dim, action_dim:
        Sizes of the environment's state and action.
    """

    def __init__(self, config: Config, obs_dim: int, action_dim: int) -> None:
        c = self.config = config
        if c.agent not in AGENT_KINDS:  # a kind added with minimm.core.motivations.register has no rule here
            raise ValueError(f"the reference agent knows the paper's kinds {', '.join(AGENT_KINDS)}, not {c.agent!r}")
        self.dtype = torch.float64 if c.dtype == "float64" else torch.float32
        self.rng = agent_generators(c.seed)
        init = self.rng["init"]  # one stream, drawn network by network in this order
        self.actor = MLP(actor_spec(obs_dim, action_dim, c.actor_hidden), init, self.dtype)
        self.critic = MLP(critic_spec(obs_dim, action_dim, c.critic_hidden), init, self.dtype)
        self.fm = MLP(forward_model_spec(obs_dim, action_dim, c.fm_hidden), init, self.dtype)
        self.mc = MLP(meta_critic_spec(obs_dim, action_dim, c.mc_hidden), init, self.dtype)
        self.actor_target, self.critic_target = copy.deepcopy(self.actor), copy.deepcopy(self.critic)
        self.optimizers = {
            name: torch.optim.Adam(getattr(self, name).parameters(), lr=getattr(c, f"lr_{name}"))
            for name in ("actor", "critic", "fm", "mc")
        }
        self.buffer = RingBuffer(c.buffer_size)
        # Replay training with buffers of the same capacity: one list, sampled by separate streams.
        replay = c.motivation_training == "replay"
        self.motivation_buffer = (
            RingBuffer(c.motivation_buffer_size)
            if replay and c.motivation_buffer_size != c.buffer_size
            else self.buffer
        )
        self.action_dim = action_dim
        self.distinct = c.replay_sampling == "distinct"
        self.reset_noise()

    # -------------------------------------------------------------- acting (chapter 5)
    def reset_noise(self) -> None:
        """Start an episode: the Ornstein-Uhlenbeck state returns to μ."""
        self.noise_state = np.full(self.action_dim, self.config.noise_mu)

    def noise(self) -> np.ndarray:
        """The next exploration noise: an Ornstein-Uhlenbeck step, or Gaussian."""
        c, shock = self.config, self.rng["noise"].standard_normal(self.action_dim)
        if c.noise == "gaussian":
            return c.noise_sigma * shock
        x = self.noise_state
        self.noise_state = (
            x + c.noise_theta * (c.noise_mu - x) * c.noise_dt + c.noise_sigma * np.sqrt(c.noise_dt) * shock
        )
        return self.noise_state.copy()

    def act(self, obs: np.ndarray, explore: bool = True) -> np.ndarray:
        """π(s), plus the exploration noise with ``explore``; not clipped (the environment clips)."""
        with torch.no_grad():
            action = self.actor(torch.as_tensor(obs, dtype=self.dtype)).numpy().astype(np.float64)
        return action + self.noise() if explore else action

    # -------------------------------------------------------------- the modules (chapters 6-8)
    def error(self, obs: Tensor, action: Tensor, next_obs: Tensor) -> Tensor:
        """The forward model's prediction error e, eq. 2 (chapter 6)."""
        return prediction_error(self.fm(torch.cat([obs, action], dim=-1)), next_obs)

    def estimate(self, obs: Tensor, action: Tensor) -> Tensor:
        """The meta-critic's estimate ẽ of that error, eq. 4 (chapter 7)."""
        return self.mc(torch.cat([obs, action], dim=-1)).squeeze(-1)

    def intrinsic_reward(self, obs: Tensor, action: Tensor, next_obs: Tensor) -> Tensor:
        """This kind's reward (chapter 8): none, tanh(e), tanh(eq. 5) or the gate of eq. 7."""
        c = self.config
        e = self.error(obs, action, next_obs)
        if c.agent == "baseline":
            return torch.zeros_like(e)
        if c.agent == "forward_model":
            return torch.tanh(e) if c.squash_single else e
        if c.surprise == "exp":  # the April 2020 code's variant B, unsquashed inside the gate
            surprise = exp_surprise_reward(e, self.estimate(obs, action))
        else:
            surprise = surprise_reward(
                e, self.estimate(obs, action), c.sigma, c.threshold, c.surprise_floor, c.negative_estimate
            )
        if c.agent == "meta_critic":
            return torch.tanh(surprise) if c.squash_single else surprise
        if c.surprise == "exp":
            return torch.maximum(torch.tanh(e) * c.eps_fm, surprise * c.eps_mc)
        return gated_reward(e, surprise, c.eps_fm, c.eps_mc)

    def step(self, name: str, loss: Tensor) -> None:
        """One Adam step of network ``name`` on ``loss``."""
        self.optimizers[name].zero_grad()
        loss.backward()
        self.optimizers[name].step()

    def learn_modules(self, current: Batch) -> None:
        """Online: on the current transition, the meta-critic regresses onto the forward model's error before
        the model's own step. Replay: the forward model steps on its minibatch, then the meta-critic regresses
        onto the updated model's error on its own minibatch (chapter 7)."""
        c = self.config
        if c.motivation_training == "online":
            e = self.error(current["obs"], current["action"], current["next_obs"])
            mc_loss = (self.estimate(current["obs"], current["action"]) - e.detach()).pow(2).mean()
            self.step("fm", e.mean())
            self.step("mc", mc_loss)
        elif len(self.motivation_buffer) > c.motivation_batch_size:
            fm_batch = self.motivation_buffer.sample(c.motivation_batch_size, self.rng["fm_replay"], self.distinct)
            mc_batch = self.motivation_buffer.sample(c.motivation_batch_size, self.rng["mc_replay"], self.distinct)
            self.step("fm", self.error(fm_batch["obs"], fm_batch["action"], fm_batch["next_obs"]).mean())
            with torch.no_grad():
                e = self.error(mc_batch["obs"], mc_batch["action"], mc_batch["next_obs"])
            self.step("mc", (self.estimate(mc_batch["obs"], mc_batch["action"]) - e).pow(2).mean())

    # -------------------------------------------------------------- learning (chapter 5)
    def ddpg_update(self, b: Batch) -> None:
        """Critic onto r + r_i + γ(1 - done)Q'(s', π'(s')), then the actor under the updated critic, then the
        soft target updates. r_i is recomputed by the current modules, never stored."""
        c = self.config
        with torch.no_grad():
            r_i = self.intrinsic_reward(b["obs"], b["action"], b["next_obs"])
            next_q = self.critic_target(b["next_obs"], self.actor_target(b["next_obs"])).squeeze(-1)
            y = b["reward"] + r_i + c.gamma * (1.0 - b["done"]) * next_q
        self.step("critic", (self.critic(b["obs"], b["action"]).squeeze(-1) - y).pow(2).mean())
        self.step("actor", -self.critic(b["obs"], self.actor(b["obs"])).mean())
        with torch.no_grad():
            for target, online in ((self.actor_target, self.actor), (self.critic_target, self.critic)):
                for p_target, p in zip(target.parameters(), online.parameters()):
                    p_target.lerp_(p, c.tau)

    def observe(self, obs: np.ndarray, action: np.ndarray, reward: float, next_obs: np.ndarray, done: bool) -> float:
        """Store one transition and learn from it: DDPG (once the buffer holds more than a minibatch), then
        the modules. Returns the transition's intrinsic reward, by the modules before this step."""
        row = [
            torch.tensor(np.asarray(x, dtype=np.float64), dtype=self.dtype)  # a copy: the caller may reuse x
            for x in (obs, action, reward, next_obs, float(done))
        ]
        self.buffer.add(tuple(row))
        if self.motivation_buffer is not self.buffer:
            self.motivation_buffer.add(tuple(row))
        current = {name: x.unsqueeze(0) for name, x in zip(("obs", "action", "next_obs"), (row[0], row[1], row[3]))}
        with torch.no_grad():
            r_i = float(self.intrinsic_reward(current["obs"], current["action"], current["next_obs"])[0])
        if len(self.buffer) > self.config.batch_size:
            self.ddpg_update(self.buffer.sample(self.config.batch_size, self.rng["replay"], self.distinct))
        if self.config.agent != "baseline":  # a baseline reads no module: it trains none
            self.learn_modules(current)
        return r_i


def train(config: Config) -> dict[str, list[float]]:
    """Train one agent by the paper's protocol and return its per-episode returns: each training episode
    (with exploration noise, learning at every step) is followed by a noise-free test episode of the actor
    as it is then, in an environment of its own. Chapter 8 runs it.

    The environments are seeded from the agent's seed (:func:`minimm.core.rng.environment_seeds`) as the
    trainer seeds them, and a time limit ends an episode as a terminal state unless
    ``config.bootstrap_truncation``: the returns are those :class:`minimm.run.trainer.Trainer` records for the
    same configuration (to rounding; ``tests/test_reference.py``).
    """
    train_seed, test_seed = environment_seeds(config.seed)
    env = make_population_env(config.env, [train_seed], config.max_episode_steps, config.noisy_tv)
    test_env = make_population_env(config.env, [test_seed], config.max_episode_steps, config.noisy_tv)
    agent = ReferenceAgent(config, env.observation_dim, env.action_dim)
    only = np.zeros(1, dtype=np.int64)  # the one environment of each population of one
    returns: dict[str, list[float]] = {"train_return": [], "intrinsic_return": [], "test_return": []}
    try:
        for _ in range(config.episodes):
            obs, agent_reward, intrinsic, over = env.reset(0), 0.0, 0.0, False
            agent.reset_noise()
            while not over:  # the training episode
                action = agent.act(obs)
                next_obs, reward, terminated, truncated = env.step(action[None], only)
                done = bool(terminated[0] or (truncated[0] and not config.bootstrap_truncation))
                intrinsic += agent.observe(obs, action, float(reward[0]), next_obs[0], done)
                agent_reward += float(reward[0])
                obs, over = next_obs[0], bool(terminated[0] or truncated[0])
            test_return, obs, over = 0.0, test_env.reset(0), False
            while not over:  # the test episode, without noise and without learning
                next_obs, reward, terminated, truncated = test_env.step(agent.act(obs, explore=False)[None], only)
                test_return += float(reward[0])
                obs, over = next_obs[0], bool(terminated[0] or truncated[0])
            for key, value in (
                ("train_return", agent_reward),
                ("intrinsic_return", intrinsic),
                ("test_return", test_return),
            ):
                returns[key].append(value)
    finally:
        env.close()
        test_env.close()
    return returns
