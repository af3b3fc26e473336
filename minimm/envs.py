"""Environments for populations of agents.

Every agent of a population owns one environment. :class:`PopulationEnv` holds the
``P`` environments of one kind behind one interface that steps any subset of them with a
``[n, action_dim]`` action array, so the training loop never touches a single
``gymnasium.Env``.

Three implementations exist:

* :class:`BatchedMountainCar` -- Mountain Car (continuous) rewritten in vectorised NumPy.
  It reproduces gymnasium's ``MountainCarContinuous-v0`` bit for bit, including the
  float32/float64 promotion quirks of gymnasium's scalar code, at a fraction of the cost.
  With ``noisy_tv=d`` its observations carry ``d`` more components of pure noise (a noisy TV).
* :class:`GymPopulationEnv` -- a list of :func:`make_env` environments stepped in a
  Python loop (LunarLander; HalfCheetah and Mountain Car as references).
* :class:`BulletHalfCheetah` -- HalfCheetah's environments reset as gymnasium does and
  stepped by asking pybullet for the same numbers in batched calls, bit for bit.

Randomness. The first reset of env ``i`` seeds it with ``seeds[i]`` exactly as
``env.reset(seed=seeds[i])`` would; later resets continue that env's random stream.
:meth:`PopulationEnv.get_state` captures what is needed to continue env ``i`` from an
episode boundary (its generator state), so a run can be checkpointed and resumed into a
fresh population with identical subsequent episodes.

Findings about the wrapped environments (gymnasium 1.4, pybullet-envs-gymnasium 0.6):

* ``LunarLanderContinuous-v3`` draws everything random from ``env.unwrapped.np_random``:
  the terrain and the initial push in ``reset`` and the engine-particle dispersion in
  every ``step`` (so the stream also advances while stepping). ``reset`` builds a new
  Box2D world, so an episode depends on nothing but that generator. It terminates when
  the hull touches the ground (``game_over``) or the lander leaves the screen
  (``|x| >= 1``), both with reward -100, or when the lander comes to rest (body not
  awake), with reward +100; ``TimeLimit`` truncates at 1000 steps.
* ``HalfCheetahBulletEnv-v0`` draws its reset noise (joint angles uniform in
  [-0.1, 0.1]) from ``robot.np_random``, which is the same ``Generator`` object as
  ``env.unwrapped.np_random`` (``MJCFBaseBulletEnv.seed`` assigns it to both); its
  scene's own generator is unused for this robot. ``step`` draws nothing. Its
  ``_isDone`` is always False: ``terminated`` is True only for a non-finite state
  (which this module reports as a ``FloatingPointError``), so episodes end by
  truncation at 1000 steps. The *first* episode of a fresh HalfCheetah differs from
  later ones with the same generator state (its first reward: the floor is added to the
  robot's parts only after the first reset, which shifts the body centre used by the
  progress potential), so :meth:`GymPopulationEnv.set_state` warms a never-reset
  HalfCheetah up with one reset before loading the generator state.
* pybullet's default ``BulletClient()`` first tries to *attach to a shared-memory
  server* and falls back to DIRECT only when none runs; :func:`make_env` therefore opens
  a DIRECT client itself, so each HalfCheetah owns a private, headless physics server.
"""

from __future__ import annotations

import abc
import contextlib
import copy
import os
import sys
from collections.abc import Iterator, Sequence
from typing import Any

import gymnasium
import numpy as np
from gymnasium.utils import seeding

__all__ = [
    "ENV_IDS",
    "BatchedMountainCar",
    "BulletHalfCheetah",
    "GymPopulationEnv",
    "PopulationEnv",
    "make_env",
    "make_population_env",
]

ENV_IDS: dict[str, str] = {
    "mountaincar": "MountainCarContinuous-v0",
    "lunarlander": "LunarLanderContinuous-v3",
    "halfcheetah": "HalfCheetahBulletEnv-v0",
}

_STATE_KEYS = frozenset({"name", "seed", "has_reset", "rng_state"})


def _check_name(name: str) -> str:
    """Return ``name`` if it is a key of :data:`ENV_IDS`, else raise ``ValueError``."""
    if name not in ENV_IDS:
        known = ", ".join(repr(k) for k in sorted(ENV_IDS))
        raise ValueError(f"unknown environment name {name!r}; known names: {known}")
    return name


def _flush_c_stdio() -> None:
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):
        pass


@contextlib.contextmanager
def _quiet_stdout() -> Iterator[None]:
    """Silence the process's file descriptor 1 (C-level prints that Python cannot capture)."""
    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no usable stdout at all: nothing to silence
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        _flush_c_stdio()  # C's stdout buffer would otherwise empty itself later, into the real stdout
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


def _connect_direct(env: gymnasium.Env) -> None:
    """Give a pybullet env its own DIRECT physics client before its first reset.

    This repeats what ``MJCFBaseBulletEnv.reset`` does on its first call, except that
    the connection is DIRECT instead of "shared memory if a server runs, else DIRECT".
    """
    import pybullet
    from pybullet_utils import bullet_client

    base = env.unwrapped
    if getattr(base, "physicsClientId", 0) >= 0:
        return  # already connected (or not a pybullet env)
    with _quiet_stdout():  # pybullet's C code prints "argv[0]=" on every connection
        client = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
    client.resetSimulation()
    client.setPhysicsEngineParameter(deterministicOverlappingPairs=1)
    client.configureDebugVisualizer(pybullet.COV_ENABLE_GUI, 0)
    base._p = client  # type: ignore[attr-defined]
    base.physicsClientId = client._client  # type: ignore[attr-defined]
    base.ownsPhysicsClient = True  # type: ignore[attr-defined]  # close() disconnects


def make_env(name: str, **kwargs: Any) -> gymnasium.Env:
    """Create one gymnasium environment by its short name.

    Parameters
    ----------
    name : str
        A key of :data:`ENV_IDS`: ``"mountaincar"``, ``"lunarlander"`` or ``"halfcheetah"``.
    **kwargs
        Passed to ``gymnasium.make`` (e.g. ``render_mode``, ``max_episode_steps``).

    Returns
    -------
    gymnasium.Env
        ``gymnasium.make(ENV_IDS[name], **kwargs)``, wrapped by gymnasium's usual
        ``TimeLimit``/``OrderEnforcing``/``PassiveEnvChecker``. A HalfCheetah that does
        not render to a window already owns a DIRECT pybullet client.

    Raises
    ------
    ValueError
        If ``name`` is unknown; the message lists the known names.
    """
    env_id = ENV_IDS[_check_name(name)]
    if name == "halfcheetah":
        with _quiet_stdout():  # pybullet prints its build time when first imported
            import pybullet_envs_gymnasium  # noqa: F401  # registers HalfCheetahBulletEnv-v0
    env = gymnasium.make(env_id, **kwargs)
    if name == "halfcheetah" and kwargs.get("render_mode") != "human":
        _connect_direct(env)
    return env


def _check_seeds(seeds: Sequence[int]) -> list[int]:
    """Validate a sequence of non-negative integer seeds and return it as a list."""
    out = []
    for i, seed in enumerate(seeds):
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise ValueError(f"seeds[{i}] = {seed!r}, expected a non-negative int")
        out.append(int(seed))
    if not out:
        raise ValueError("seeds is empty, expected one seed per environment")
    return out


def _check_limit(max_episode_steps: int) -> int:
    """Validate a time limit (a positive int)."""
    if isinstance(max_episode_steps, bool) or not isinstance(max_episode_steps, int | np.integer):
        raise TypeError(f"max_episode_steps must be an int, got {type(max_episode_steps).__name__}")
    if max_episode_steps < 1:
        raise ValueError(f"max_episode_steps is {max_episode_steps}, expected >= 1")
    return int(max_episode_steps)


class PopulationEnv(abc.ABC):
    """P independent environments of one kind, one per agent of a population.

    Subclasses implement the physics in ``_reset_env`` and ``_step_envs``; this base class
    owns the bookkeeping (which env may be stepped, episode lengths, seeds) and the input
    validation shared by all of them.

    Attributes
    ----------
    name : str
        Short name of the environment kind (a key of :data:`ENV_IDS`).
    num_envs : int
        Number of environments ``P``.
    observation_dim, action_dim : int
        Sizes of one observation and one action.
    max_episode_steps : int
        Episode length at which ``truncated`` becomes True (gymnasium's ``TimeLimit``).
    """

    name: str
    num_envs: int
    observation_dim: int
    action_dim: int
    max_episode_steps: int

    def __init__(
        self, name: str, seeds: Sequence[int], observation_dim: int, action_dim: int, max_episode_steps: int
    ) -> None:
        self.name = _check_name(name)
        self._seeds = _check_seeds(seeds)
        self.num_envs = len(self._seeds)
        self.observation_dim = int(observation_dim)
        self.action_dim = int(action_dim)
        self.max_episode_steps = int(max_episode_steps)
        self._all = np.arange(self.num_envs)
        self._has_reset = np.zeros(self.num_envs, dtype=bool)
        self._active = np.zeros(self.num_envs, dtype=bool)  # reset and not done
        self._elapsed = np.zeros(self.num_envs, dtype=np.int64)  # steps in current episode
        self._closed = False

    # ----------------------------------------------------------------- subclass hooks
    @abc.abstractmethod
    def _reset_env(self, index: int, seed: int | None) -> np.ndarray:
        """Reset env ``index`` (reseeding it when ``seed`` is given); return its obs."""

    @abc.abstractmethod
    def _step_envs(
        self, actions: np.ndarray, sel: slice | np.ndarray, env_ids: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Step envs ``env_ids`` (also given as ``sel``, a slice or index array).

        Called after validation and after ``self._elapsed[sel]`` was incremented.
        """

    @abc.abstractmethod
    def _rng_state(self, index: int) -> dict:
        """Return a copy of env ``index``'s ``bit_generator.state`` (it has been reset)."""

    @abc.abstractmethod
    def _load_state(self, index: int, state: dict) -> None:
        """Make env ``index`` continue from ``state`` (already validated) at its next reset."""

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` has been called."""
        return self._closed

    @abc.abstractmethod
    def close(self) -> None:
        """Release the environments' resources; the population is unusable afterwards."""

    # ----------------------------------------------------------------- public API
    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError(f"{type(self).__name__}({self.name!r}) is closed")

    def _check_index(self, index: int) -> int:
        if isinstance(index, bool) or not isinstance(index, int | np.integer):
            raise TypeError(f"index must be an int, got {type(index).__name__}")
        if not 0 <= index < self.num_envs:
            raise IndexError(f"index {index} out of range, expected 0 <= index < {self.num_envs}")
        return int(index)

    def reset(self, index: int) -> np.ndarray:
        """Start a new episode in env ``index`` (abandoning any episode in progress).

        The first reset seeds the env with its seed, as ``env.reset(seed=seed)``; later
        resets continue its random stream, as ``env.reset()``.

        Parameters
        ----------
        index : int
            Which environment, ``0 <= index < num_envs``.

        Returns
        -------
        np.ndarray
            The first observation, float32, shape ``[observation_dim]``.
        """
        self._check_open()
        i = self._check_index(index)
        seed = None if self._has_reset[i] else self._seeds[i]  # seed once, then continue the stream
        obs = self._reset_env(i, seed)
        self._has_reset[i] = True
        self._active[i] = True
        self._elapsed[i] = 0
        return obs

    def step(
        self, actions: np.ndarray, indices: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Advance the envs ``indices`` by one step each.

        Parameters
        ----------
        actions : np.ndarray
            Shape ``[len(indices), action_dim]``, dtype float32 or float64; row ``k``
            is the action of env ``indices[k]``.
        indices : np.ndarray or None
            Distinct env indices (int array); default: all envs in order.

        Returns
        -------
        obs : np.ndarray
            float32, ``[n, observation_dim]``.
        reward : np.ndarray
            float64, ``[n]``.
        terminated : np.ndarray
            bool, ``[n]``: the episode ended inside the MDP (goal, crash).
        truncated : np.ndarray
            bool, ``[n]``: the episode reached ``max_episode_steps``. As in gymnasium's
            ``TimeLimit`` this is set at that step whatever ``terminated`` is, so both
            can be True when an episode terminates on its very last step.

        Raises
        ------
        ValueError
            Bad ``indices``, bad ``actions`` shape, or NaN/inf in ``actions``.
        TypeError
            ``actions`` is not float32 or float64.
        RuntimeError
            An env in ``indices`` was never reset or is done and not reset since.
        FloatingPointError
            An env returned an observation containing NaN.
        """
        self._check_open()
        if indices is None:
            sel: slice | np.ndarray = slice(None)  # a slice is cheaper than fancy indexing
            env_ids = self._all
        else:
            env_ids = self._check_indices(indices)
            sel = env_ids
        n = len(env_ids)
        actions = np.asarray(actions)
        if actions.shape != (n, self.action_dim):
            raise ValueError(f"actions has shape {actions.shape}, expected ({n}, {self.action_dim})")
        if actions.dtype != np.float32 and actions.dtype != np.float64:
            raise TypeError(f"actions has dtype {actions.dtype}, expected float32 or float64")
        # one cheap reduction first; the element-wise test only if it fails (or overflowed)
        if not np.isfinite(actions.sum()) and not np.isfinite(actions).all():
            k = int(np.flatnonzero(~np.isfinite(actions).all(axis=1))[0])
            raise ValueError(f"actions[{k}] for env {env_ids[k]} is not finite: {actions[k]}")
        if not self._active[sel].all():
            i = int(env_ids[np.flatnonzero(~self._active[sel])[0]])
            why = "is done (terminated or truncated)" if self._has_reset[i] else "was never reset"
            raise RuntimeError(f"cannot step env {i}: it {why}; call reset({i}) first")
        self._elapsed[sel] += 1
        obs, reward, terminated, truncated = self._step_envs(actions, sel, env_ids)
        self._active[sel] = ~(terminated | truncated)
        if np.isnan(obs.sum()) and np.isnan(obs).any():  # cheap reduction first
            k = int(np.flatnonzero(np.isnan(obs).any(axis=1))[0])
            i = int(env_ids[k])
            self._active[i] = False  # its physics is broken: force a reset
            raise FloatingPointError(
                f"env {i} returned an observation with NaN at step {self._elapsed[i]} of its episode: {obs[k]}"
            )
        return obs, reward, terminated, truncated

    def _check_indices(self, indices: np.ndarray) -> np.ndarray:
        idx = np.asarray(indices)
        if idx.ndim != 1:
            raise ValueError(f"indices has shape {idx.shape}, expected a 1-D int array")
        if idx.size and not np.issubdtype(idx.dtype, np.integer):
            raise ValueError(f"indices has dtype {idx.dtype}, expected an integer dtype")
        idx = idx.astype(np.intp, copy=False)
        if idx.size and (idx.min() < 0 or idx.max() >= self.num_envs):
            raise ValueError(f"indices {idx} out of range, expected values in [0, {self.num_envs})")
        if np.unique(idx).size != idx.size:
            raise ValueError(f"indices {idx} contain duplicates, expected distinct env indices")
        return idx

    def get_state(self, index: int) -> dict:
        """Return what is needed to continue env ``index`` from an episode boundary.

        Parameters
        ----------
        index : int
            Which environment.

        Returns
        -------
        dict
            Picklable: ``name``, ``seed`` (its first-reset seed), ``has_reset`` and
            ``rng_state`` (a copy of its ``bit_generator.state``; None before the first
            reset). Loading it with :meth:`set_state` makes the env's next reset, and
            the episodes after it, identical to those of the saved env. Called
            mid-episode, the episode in progress is not saved: the restored env starts
            with a reset from the generator as it was at the time of the call.
        """
        self._check_open()
        i = self._check_index(index)
        has_reset = bool(self._has_reset[i])
        return {
            "name": self.name,
            "seed": self._seeds[i],
            "has_reset": has_reset,
            "rng_state": self._rng_state(i) if has_reset else None,
        }

    def set_state(self, index: int, state: dict) -> None:
        """Load a :meth:`get_state` dict into env ``index``; it then needs a reset.

        Parameters
        ----------
        index : int
            Which environment.
        state : dict
            As returned by :meth:`get_state` of a population of the same ``name``.

        Raises
        ------
        ValueError
            ``state`` has other keys, another env name, or an inconsistent content.
        """
        self._check_open()
        i = self._check_index(index)
        if not isinstance(state, dict) or set(state) != _STATE_KEYS:
            got = sorted(state) if isinstance(state, dict) else type(state).__name__
            raise ValueError(f"state has keys {got}, expected {sorted(_STATE_KEYS)}")
        if state["name"] != self.name:
            raise ValueError(f"state is for env {state['name']!r}, expected {self.name!r}")
        seed = _check_seeds([state["seed"]])[0]
        if bool(state["has_reset"]) != (state["rng_state"] is not None):
            raise ValueError("state['rng_state'] must be a dict exactly when state['has_reset'] is True")
        self._load_state(i, {**state, "seed": seed, "has_reset": bool(state["has_reset"])})
        self._seeds[i] = seed
        self._has_reset[i] = state["has_reset"]
        self._active[i] = False  # restored at an episode boundary: next call is reset
        self._elapsed[i] = 0

    def __enter__(self) -> PopulationEnv:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r}, num_envs={self.num_envs})"


# Mountain Car constants as gymnasium compares/combines them with float32 numbers: under
# NumPy 2 (NEP 50) a Python float meeting a np.float32 is first rounded to float32.
_F32 = np.float32
_POWER_F32 = _F32(0.0015)
_MAX_SPEED_F32 = float(_F32(0.07))
_MAX_POS_F32 = float(_F32(0.6))
_MIN_POS_F32 = float(_F32(-1.2))
_GOAL_F32 = float(_F32(0.45))


def _r32(x: np.ndarray) -> np.ndarray:
    """Round float64 values to float32 precision, keeping float64 storage.

    One +, -, * of float32 operands done in float64 and rounded to float32 equals the
    float32 operation exactly (float64 has more than 2 * 24 + 2 bits), so float32
    arithmetic can be emulated element-wise where a np.where picks the float32 path.
    """
    return x.astype(np.float32).astype(np.float64)


#: Spawn key of a Mountain Car's noisy-TV stream, derived from the environment's seed.
NOISY_TV_STREAM = 0x7456


def noisy_tv_generator(seed: int) -> np.random.Generator:
    """The noisy TV's own random stream for the environment seeded ``seed``: apart from the car's (gymnasium's
    ``np_random``), so that the car's start states, and so its episodes, are those of the plain environment."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(NOISY_TV_STREAM,))))


class BatchedMountainCar(PopulationEnv):
    """``MountainCarContinuous-v0`` for a population, vectorised in NumPy, bit-exact.

    Gymnasium's scalar ``step`` mixes float32, float64 and Python floats in ways that
    change the rounding of every result; this class follows each element's path with
    ``np.where`` (see ``_step_envs``). Observations, rewards and flags are identical to
    ``gymnasium.make("MountainCarContinuous-v0")`` seeded the same way, for float32 and
    float64 actions, in range or not. Episodes are truncated after 999 steps.

    With ``noisy_tv=d > 0`` every observation (a reset's and a step's) is the car's
    ``[position, velocity]`` followed by ``d`` numbers uniform in [-1, 1], new at every
    observation, independent of the car and of the action: a noisy TV that is always on. They
    come from a stream of their own per environment (:func:`noisy_tv_generator`), so the
    first two components, the rewards and the flags are the plain environment's, and the
    TV's stream is part of :meth:`get_state`. With ``d = 0`` nothing is drawn.

    Parameters
    ----------
    seeds : Sequence[int]
        One non-negative seed per environment.
    max_episode_steps : int or None
        Time limit; default 999, gymnasium's (another value is what
        ``gymnasium.make(..., max_episode_steps=...)`` gives).
    noisy_tv : int
        Extra observation components of noise (default 0: the plain environment).
    """

    def __init__(self, seeds: Sequence[int], max_episode_steps: int | None = None, noisy_tv: int = 0) -> None:
        limit = 999 if max_episode_steps is None else _check_limit(max_episode_steps)
        if isinstance(noisy_tv, bool) or not isinstance(noisy_tv, int | np.integer) or noisy_tv < 0:
            raise ValueError(f"noisy_tv must be a whole number of extra dimensions >= 0, got {noisy_tv!r}")
        self.noisy_tv = int(noisy_tv)
        super().__init__("mountaincar", seeds, observation_dim=2 + self.noisy_tv, action_dim=1, max_episode_steps=limit)
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._tv_rngs: list[np.random.Generator | None] = [None] * self.num_envs
        # gymnasium's self.state: a float32 [position, velocity] after a step, but the
        # float64 array [uniform(...), 0] right after a reset, whose position is kept
        # unrounded in _start_pos while _fresh is set.
        self._state = np.zeros((self.num_envs, 2), dtype=np.float32)
        self._start_pos = np.zeros(self.num_envs)
        self._fresh = np.zeros(self.num_envs, dtype=bool)

    def _reset_env(self, index: int, seed: int | None) -> np.ndarray:
        if seed is not None:
            self._rngs[index], _ = seeding.np_random(seed)
        rng = self._rngs[index]
        assert rng is not None
        self._start_pos[index] = rng.uniform(low=-0.6, high=-0.4)
        self._state[index] = (self._start_pos[index], 0.0)
        self._fresh[index] = True
        if not self.noisy_tv:
            return self._state[index].copy()
        if seed is not None:
            self._tv_rngs[index] = noisy_tv_generator(seed)
        return self._with_tv(self._state[index : index + 1], np.array([index]))[0]

    def _with_tv(self, car: np.ndarray, env_ids: np.ndarray) -> np.ndarray:
        """The observations ``[n, 2 + noisy_tv]``: the cars' states ``car [n, 2]``, then each env's next
        ``noisy_tv`` numbers uniform in [-1, 1] from its TV's stream (float32, as the car's)."""
        obs = np.empty((len(env_ids), 2 + self.noisy_tv), dtype=np.float32)
        obs[:, :2] = car
        for row, i in enumerate(env_ids):
            tv = self._tv_rngs[i]
            assert tv is not None
            obs[row, 2:] = tv.uniform(-1.0, 1.0, self.noisy_tv)
        return obs

    def place(self, states: np.ndarray) -> None:
        """Put every car at a given ``[position, velocity]`` (``[num_envs, 2]``), as if a step had taken it
        there: the next :meth:`step` moves on from exactly these states (float32, as gymnasium stores them).

        Used to evaluate what happens from chosen states, e.g. a grid for the visual analysis tool. Each
        env must have been reset once (so it is in an episode).
        """
        states = np.asarray(states)
        if states.shape != (self.num_envs, 2):
            raise ValueError(f"states has shape {states.shape}, expected ({self.num_envs}, 2)")
        if not np.isfinite(states).all():
            raise ValueError("states contain NaN or inf")
        never = [i for i in range(self.num_envs) if self._rngs[i] is None]
        if never:
            raise RuntimeError(f"env(s) {never} were never reset; reset them before placing them")
        self._state[:] = states.astype(np.float32)
        self._fresh[:] = False

    def _step_envs(
        self, actions: np.ndarray, sel: slice | np.ndarray, env_ids: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        a = actions[:, 0]
        fresh = self._fresh[sel]
        if actions.dtype == np.float32 and not fresh.any():
            pos, vel, terminated = self._dynamics_f32(a, self._state[sel, 0], self._state[sel, 1])
        else:
            pos, vel, terminated = self._dynamics_mixed(a, fresh, sel)
        # reward: math.pow on the unclipped action, in double. np.float_power calls the
        # same libm pow; a * a differs from pow(a, 2) in the last bit for ~0.1% of float64 a.
        reward = terminated * 100.0 - np.float_power(a, 2.0) * 0.1
        obs = np.empty((len(env_ids), 2), dtype=np.float32)
        obs[:, 0] = pos  # self.state = np.array([position, velocity], dtype=np.float32)
        obs[:, 1] = vel
        self._state[sel] = obs
        self._fresh[sel] = False
        truncated = self._elapsed[sel] >= self.max_episode_steps
        if self.noisy_tv:
            obs = self._with_tv(obs, env_ids)
        return obs, reward, terminated, truncated

    @staticmethod
    def _dynamics_f32(a: np.ndarray, pos: np.ndarray, vel: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One step when every operand is float32 (float32 actions, no env just reset).

        The common case, kept short for speed; _dynamics_mixed handles the rest.
        """
        # velocity += force * power - 0.0025 * math.cos(3 * position)
        cos_term = 0.0025 * np.cos(pos * _F32(3), dtype=np.float64)  # py
        push = a * _POWER_F32 - cos_term.astype(np.float32)
        out = np.abs(a) > 1.0
        if out.any():
            # force is the py bound: force * power - cos_term in double, then rounded
            # to float32 when added to the float32 velocity
            py_push = (np.where(a > 0.0, 0.0015, -0.0015) - cos_term).astype(np.float32)
            push = np.where(out, py_push, push)
        vel = vel + push
        # Clipping to the py bounds and clipping to their float32 roundings agree here:
        # the comparisons are done in float32 and a py result is rounded when stored or
        # added to the float32 position.
        vel = np.minimum(np.maximum(vel, -_F32(0.07)), _F32(0.07))
        pos = pos + vel
        pos = np.minimum(np.maximum(pos, _F32(-1.2)), _F32(0.6))
        vel = np.where((pos == _F32(-1.2)) & (vel < 0.0), _F32(0.0), vel)  # inelastic left wall
        terminated = (pos >= _F32(0.45)) & (vel >= 0.0)
        return pos, vel, terminated

    def _dynamics_mixed(
        self, a: np.ndarray, fresh: np.ndarray, sel: slice | np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One step in the general case, following each element's type in float64 storage.

        Comments name the type a quantity has in gymnasium's scalar code: "f32"
        np.float32, "f64" np.float64, "py" Python float (a double, but weak: NumPy 2
        rounds it to float32 when it meets an f32, in arithmetic and comparisons).
        """
        a_is_f64 = a.dtype == np.float64
        pos = np.where(fresh, self._start_pos[sel], self._state[sel, 0])  # f64 if fresh, else f32
        vel = self._state[sel, 1].astype(np.float64)  # 0.0 when fresh

        # math.cos(3 * position): 3 * position in the position's type, cos in double
        arg = 3.0 * pos
        arg = np.where(fresh, arg, _r32(arg))
        cos_term = 0.0025 * np.cos(arg)  # py

        # force = min(max(a, -1.0), 1.0) is the py bound when a is out of range, else a itself
        out = (a < -1.0) | (a > 1.0)
        if a_is_f64:
            push = a * 0.0015 - cos_term  # f64
        else:
            push = (a * _POWER_F32 - cos_term.astype(np.float32)).astype(np.float64)  # f32
        push = np.where(out, np.where(a > 0.0, 0.0015, -0.0015) - cos_term, push)  # py if out

        # velocity += push: f64 if velocity is f64 (fresh) or push is f64, else f32
        vel_f64 = fresh | (~out if a_is_f64 else False)
        push = np.where(vel_f64, push, _r32(push))  # a py push is rounded to meet an f32 velocity
        vel = vel + push
        vel = np.where(vel_f64, vel, _r32(vel))
        limit = np.where(vel_f64, 0.07, _MAX_SPEED_F32)  # max_speed as seen by the comparison
        too_fast = vel > limit
        too_slow = vel < -limit
        vel = np.where(too_fast, 0.07, np.where(too_slow, -0.07, vel))  # py after clipping
        vel_f64 &= ~(too_fast | too_slow)

        # position += velocity: f64 if position (fresh) or velocity is f64, else f32
        pos_f64 = fresh | vel_f64
        pos = pos + np.where(pos_f64, vel, _r32(vel))
        pos = np.where(pos_f64, pos, _r32(pos))
        pos_high = pos > np.where(pos_f64, 0.6, _MAX_POS_F32)
        pos_low = pos < np.where(pos_f64, -1.2, _MIN_POS_F32)
        pos = np.where(pos_high, 0.6, np.where(pos_low, -1.2, pos))  # py after clipping
        pos_exact = pos_f64 | pos_high | pos_low  # compared to the constants in double
        at_wall = (pos == np.where(pos_exact, -1.2, _MIN_POS_F32)) & (vel < 0.0)
        vel = np.where(at_wall, 0.0, vel)
        terminated = (pos >= np.where(pos_exact, 0.45, _GOAL_F32)) & (vel >= 0.0)
        return pos, vel, terminated

    def _rng_state(self, index: int) -> dict:
        rng = self._rngs[index]
        assert rng is not None
        return copy.deepcopy(dict(rng.bit_generator.state))

    def _load_state(self, index: int, state: dict) -> None:
        if state["has_reset"]:
            rng, _ = seeding.np_random(state["seed"])  # same bit generator type as gymnasium's
            rng.bit_generator.state = copy.deepcopy(state["rng_state"])
            self._rngs[index] = rng
        else:
            self._rngs[index] = None

    def get_state(self, index: int) -> dict:
        """:meth:`PopulationEnv.get_state`, and with a noisy TV its stream's state too (``tv_rng_state``,
        None before the first reset)."""
        state = super().get_state(index)
        if self.noisy_tv:
            tv = self._tv_rngs[self._check_index(index)]
            state["tv_rng_state"] = None if tv is None else copy.deepcopy(dict(tv.bit_generator.state))
        return state

    def set_state(self, index: int, state: dict) -> None:
        """:meth:`PopulationEnv.set_state`; with a noisy TV, ``state`` must hold its stream's state
        (``tv_rng_state``, from an environment with a noisy TV), and without one it must not."""
        if not isinstance(state, dict):
            super().set_state(index, state)  # its error
        if ("tv_rng_state" in state) != bool(self.noisy_tv):
            has = "with" if "tv_rng_state" in state else "without"
            raise ValueError(f"state is of a Mountain Car {has} a noisy TV; this one has noisy_tv={self.noisy_tv}")
        if self.noisy_tv and (state["tv_rng_state"] is None) == bool(state.get("has_reset")):
            raise ValueError("state['tv_rng_state'] must be a dict exactly when state['has_reset'] is True")
        super().set_state(index, {k: v for k, v in state.items() if k != "tv_rng_state"})
        if self.noisy_tv:
            tv = None
            if state["tv_rng_state"] is not None:
                tv = noisy_tv_generator(self._seeds[index])
                tv.bit_generator.state = copy.deepcopy(state["tv_rng_state"])
            self._tv_rngs[index] = tv

    def close(self) -> None:
        """Nothing to release; marks the population closed."""
        self._closed = True


class GymPopulationEnv(PopulationEnv):
    """A population of :func:`make_env` environments stepped one after another.

    Parameters
    ----------
    name : str
        A key of :data:`ENV_IDS` (used for ``"lunarlander"`` and ``"halfcheetah"``;
        ``"mountaincar"`` works too and serves as the reference for
        :class:`BatchedMountainCar`).
    seeds : Sequence[int]
        One non-negative seed per environment.
    max_episode_steps : int or None
        Time limit passed to ``gymnasium.make``; default: the registered one (1000 for
        LunarLander and HalfCheetah, 999 for Mountain Car).
    """

    def __init__(self, name: str, seeds: Sequence[int], max_episode_steps: int | None = None) -> None:
        _check_name(name)
        seeds = _check_seeds(seeds)
        self._make_kwargs: dict[str, Any] = {}
        if max_episode_steps is not None:
            self._make_kwargs["max_episode_steps"] = _check_limit(max_episode_steps)
        self._envs: list[gymnasium.Env] = []
        try:
            for _ in seeds:
                self._envs.append(make_env(name, **self._make_kwargs))
        except BaseException:
            for env in self._envs:
                env.close()
            raise
        first = self._envs[0]
        assert first.observation_space.shape is not None and first.action_space.shape is not None  # Box spaces
        super().__init__(
            name,
            seeds,
            observation_dim=first.observation_space.shape[0],
            action_dim=first.action_space.shape[0],
            max_episode_steps=first.get_wrapper_attr("_max_episode_steps"),  # TimeLimit's
        )

    def _generator(self, index: int) -> np.random.Generator:
        """The generator that env ``index``'s resets draw from."""
        base = self._envs[index].unwrapped
        rng = base.np_random
        robot = getattr(base, "robot", None)
        # pybullet envs draw reset noise from robot.np_random; state it is the same object
        if robot is not None and getattr(robot, "np_random", rng) is not rng:
            raise RuntimeError(f"env {index}: robot.np_random is not env.np_random; cannot save its RNG")
        return rng

    def _reset_env(self, index: int, seed: int | None) -> np.ndarray:
        obs, _ = self._envs[index].reset(seed=seed)
        return np.asarray(obs, dtype=np.float32)

    def _step_envs(
        self, actions: np.ndarray, sel: slice | np.ndarray, env_ids: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        n = len(env_ids)
        obs = np.empty((n, self.observation_dim), dtype=np.float32)
        reward = np.empty(n, dtype=np.float64)
        terminated = np.empty(n, dtype=bool)
        truncated = np.empty(n, dtype=bool)
        for k, i in enumerate(env_ids.tolist()):
            o, r, te, tr, _ = self._envs[i].step(actions[k])
            obs[k] = o
            reward[k] = r
            terminated[k] = te
            truncated[k] = tr
        return obs, reward, terminated, truncated

    def _rng_state(self, index: int) -> dict:
        return copy.deepcopy(dict(self._generator(index).bit_generator.state))

    def _load_state(self, index: int, state: dict) -> None:
        if not state["has_reset"]:
            if self._has_reset[index]:
                # A used HalfCheetah cannot replay a fresh env's first episode: start anew.
                self._envs[index].close()
                self._envs[index] = make_env(self.name, **self._make_kwargs)
            return
        if not self._has_reset[index]:
            # Build the physics first: a never-reset HalfCheetah's first episode differs
            # from later ones (see the module docstring). The seed is irrelevant.
            self._envs[index].reset(seed=state["seed"])
        # In place, so every holder of the generator (env and robot) sees the new state.
        self._generator(index).bit_generator.state = copy.deepcopy(state["rng_state"])

    def close(self) -> None:
        """Close every environment (for HalfCheetah: disconnect its physics client)."""
        for env in self._envs:
            env.close()
        self._closed = True


class _CheetahLayout:
    """Where a HalfCheetah's numbers are in pybullet: its bodies, joints, links, feet and limits.

    Read from the stock environment after its first reset (which adds the floor to its parts); the
    same for every HalfCheetah, whatever its physics client.
    """

    def __init__(self, env: gymnasium.Env) -> None:
        base: Any = env.unwrapped
        robot = base.robot
        body = robot.robot_body.bodies[robot.robot_body.bodyIndex]
        joints = robot.ordered_joints
        feet = robot.feet
        if any(part.bodies[part.bodyIndex] != body for part in [*joints, *feet]):
            raise RuntimeError("HalfCheetah's joints and feet are expected on the robot's own body")
        self.body: int = body
        self.joints: list[int] = [j.jointIndex for j in joints]
        self.lower = np.array([j.lowerLimit for j in joints], dtype=np.float64)
        self.upper = np.array([j.upperLimit for j in joints], dtype=np.float64)
        self.power = np.array([robot.power * j.power_coef for j in joints], dtype=np.float64)
        # a part's position is its link's, or for a base (the floor) the base's: the links are asked
        # for in one call and the bases after them; ``order`` puts the rows back in the parts' order
        parts = list(base.parts.values())
        on_body = [p.bodies[p.bodyIndex] == body and p.bodyPartIndex >= 0 for p in parts]
        self.links: list[int] = [p.bodyPartIndex for p, own in zip(parts, on_body, strict=True) if own]
        self.bases: list[int] = [p.bodies[p.bodyIndex] for p, own in zip(parts, on_body, strict=True) if not own]
        rank_link, rank_base = iter(range(len(self.links))), iter(range(len(self.links), len(parts)))
        self.order = np.array([next(rank_link) if own else next(rank_base) for own in on_body])
        torso = robot.robot_body.bodyPartIndex
        if torso < 0:
            raise RuntimeError("HalfCheetah's torso is expected to be a link, not the base")
        self.torso: int = self.links.index(torso)
        if len(base.ground_ids) != 1:
            raise RuntimeError(f"HalfCheetah is expected to have one ground object, not {sorted(base.ground_ids)}")
        ((self.floor, self.floor_link),) = base.ground_ids
        self.feet: list[int] = [f.bodyPartIndex for f in feet]
        self.dt: float = base.scene.dt
        self.walk_target = (robot.walk_target_x, robot.walk_target_y)
        self.costs = (base.electricity_cost, base.stall_torque_cost, base.joints_at_limit_cost)

    def key(self) -> tuple:
        """What two layouts must share for one population to step both."""
        arrays = (self.lower, self.upper, self.power, self.order)
        return (
            self.body,
            tuple(self.joints),
            tuple(self.links),
            tuple(self.bases),
            self.torso,
            self.floor,
            self.floor_link,
            tuple(self.feet),
            self.dt,
            self.walk_target,
            self.costs,
            *(a.tobytes() for a in arrays),
        )


class BulletHalfCheetah(GymPopulationEnv):
    """``HalfCheetahBulletEnv-v0`` for a population, stepped without pybullet_envs' Python, bit-exact.

    Resets, seeding and the random streams are the stock environment's (:class:`GymPopulationEnv`).
    A step asks each environment's physics server for the numbers ``HalfCheetahBulletEnv.step``
    reads, in six calls instead of about thirty (``getJointStates``, ``getLinkStates`` and one
    ``getContactPoints`` against the floor, where the stock robot asks joint by joint, part by part
    and foot by foot through ``BulletClient``), and then computes the observations and rewards of
    all the stepped environments at once, operation for operation as the stock ``step`` does
    (the same dtypes, the same order of floating-point operations; the two reductions whose
    rounding depends on the library, the 2-vector norm and the 3 × 3 rotation, stay ``np.dot``
    per environment). Observations, rewards and flags are equal to ``GymPopulationEnv("halfcheetah",
    ...)`` seeded the same way, bit for bit (``tests/test_envs.py`` compares whole episodes, feet
    contacts and joint limits included).

    What the stock step also writes on the environment objects (its ``potential``, ``reward``, the
    robot's ``feet_contact``, ``body_xyz``, ...) is kept here instead, so the wrapped environments
    are only reset, never stepped, by this class.

    Parameters
    ----------
    seeds : Sequence[int]
        One non-negative seed per environment.
    max_episode_steps : int or None
        Time limit; default 1000, the registered one.
    """

    def __init__(self, seeds: Sequence[int], max_episode_steps: int | None = None) -> None:
        import pybullet

        super().__init__("halfcheetah", seeds, max_episode_steps)
        self._pb = pybullet
        self._layout: _CheetahLayout | None = None
        self._potential = np.zeros(self.num_envs)  # the env's potential (progress is its change)
        self._initial_z = np.zeros(self.num_envs)  # the torso's height after the reset
        self._feet_contact = np.zeros((self.num_envs, 6), dtype=np.float32)  # as of the last step
        self._clients = [-1] * self.num_envs  # each environment's physics client

    def _reset_env(self, index: int, seed: int | None) -> np.ndarray:
        obs = super()._reset_env(index, seed)
        env: Any = self._envs[index].unwrapped
        layout = _CheetahLayout(self._envs[index])
        if self._layout is None:
            self._layout = layout
        elif layout.key() != self._layout.key():
            raise RuntimeError(f"env {index}: its HalfCheetah is laid out unlike env 0's")
        self._clients[index] = env.physicsClientId
        self._potential[index] = env.potential
        self._initial_z[index] = env.robot.initial_z
        self._feet_contact[index] = env.robot.feet_contact
        return obs

    def _step_envs(
        self, actions: np.ndarray, sel: slice | np.ndarray, env_ids: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        pb, lay = self._pb, self._layout
        assert lay is not None  # PopulationEnv.step refuses an env that was never reset
        n, body = len(env_ids), lay.body
        # robot.apply_action: power * power_coef * float(np.clip(a[n], -1, +1)), then scene.global_step
        torques = (lay.power * np.minimum(np.maximum(actions, -1), +1)).tolist()  # np.clip, without its wrapper
        joint_states, positions, torso_orientation, torso_velocity, touching = [], [], [], [], []
        clients = self._clients
        for k, i in enumerate(env_ids.tolist()):
            client = clients[i]
            pb.setJointMotorControlArray(body, lay.joints, pb.TORQUE_CONTROL, forces=torques[k], physicsClientId=client)
            pb.stepSimulation(physicsClientId=client)
            joint_states.append([s[:2] for s in pb.getJointStates(body, lay.joints, physicsClientId=client)])
            links = pb.getLinkStates(body, lay.links, computeLinkVelocity=1, physicsClientId=client)
            positions.append([s[0] for s in links])
            positions[-1] += [pb.getBasePositionAndOrientation(b, physicsClientId=client)[0] for b in lay.bases]
            torso_orientation.append(links[lay.torso][1])
            torso_velocity.append(links[lay.torso][6])
            contacts = pb.getContactPoints(body, lay.floor, physicsClientId=client)
            touching.append({c[3] for c in contacts if c[4] == lay.floor_link})
        joints = np.array(joint_states)  # [n, joints, (position, velocity)]
        xyz = np.array(positions)  # every part's position, links first
        # robot.calc_state: joints scaled to [-1, 1] between their limits, speeds by 0.1
        scaled = np.empty_like(joints)
        scaled[:, :, 0] = 2 * (joints[:, :, 0] - lay.lower) / (lay.upper - lay.lower) - 1.0
        scaled[:, :, 1] = 0.1 * joints[:, :, 1]
        j = scaled.reshape(n, -1).astype(np.float32)
        joint_speeds = j[:, 1::2]
        joints_at_limit = np.count_nonzero(np.abs(j[:, 0::2]) > 0.99, axis=1)
        parts = np.ascontiguousarray(xyz[:, lay.order].transpose(0, 2, 1))  # [n, xyz, parts]
        x = np.add.reduce(parts[:, 0], axis=1) / parts.shape[2]  # each row as ndarray.mean reduces it
        y = np.add.reduce(parts[:, 1], axis=1) / parts.shape[2]
        z = xyz[:, lay.torso, 2]  # the torso's height, not the parts' mean
        rpy = np.array([pb.getEulerFromQuaternion(q) for q in torso_orientation])
        r, p, yaw = rpy[:, 0], rpy[:, 1], rpy[:, 2]
        to_target = np.stack([lay.walk_target[1] - y, lay.walk_target[0] - x], axis=1)
        theta = np.arctan2(to_target[:, 0], to_target[:, 1])
        distance = np.array([np.sqrt(v.dot(v)) for v in to_target])  # np.linalg.norm's steps, row by row
        angle_to_target = theta - yaw
        cos, sin = np.cos(-yaw), np.sin(-yaw)
        rotation = np.zeros((n, 3, 3))
        rotation[:, 0, 0], rotation[:, 0, 1], rotation[:, 1, 0], rotation[:, 1, 1] = cos, -sin, sin, cos
        rotation[:, 2, 2] = 1
        velocity = np.array(torso_velocity)
        v = np.array([np.dot(rotation[k], velocity[k]) for k in range(n)])  # speed in the body's frame
        initial_z = self._initial_z[sel]
        more = np.stack(
            [
                z - initial_z,
                np.sin(angle_to_target),
                np.cos(angle_to_target),
                0.3 * v[:, 0],
                0.3 * v[:, 1],
                0.3 * v[:, 2],
                r,
                p,
            ],
            axis=1,
        ).astype(np.float32)
        feet_contact = self._feet_contact[sel]  # the last step's: the stock step updates it after the state
        state = np.concatenate([more, j, feet_contact], axis=1)
        np.minimum(np.maximum(state, -5, out=state), +5, out=state)  # np.clip(state, -5, +5)
        # the rest of WalkerBaseBulletEnv.step, HalfCheetah.alive_bonus and HalfCheetah._isDone (False)
        upright = (np.abs(p) < 1.0) & (feet_contact[:, [1, 2, 4, 5]] == 0).all(axis=1)
        alive = np.where(upright, 1.0, -1.0)
        terminated = ~np.isfinite(state).all(axis=1)
        potential = -distance / lay.dt
        progress = potential - self._potential[sel]
        self._potential[sel] = potential
        for k, link_set in enumerate(touching):
            feet_contact[k] = [1.0 if link in link_set else 0.0 for link in lay.feet]
        self._feet_contact[sel] = feet_contact
        electricity, stall, at_limit = lay.costs
        # float(x.mean()) of the stock step: the sum in the actions' dtype, divided in it, then a float
        joints_n = actions.shape[1]
        electricity_cost = electricity * (np.add.reduce(np.abs(actions * joint_speeds), axis=1) / joints_n).astype(
            float
        )
        electricity_cost += stall * (np.add.reduce(np.square(actions), axis=1) / joints_n).astype(float)
        joints_at_limit_cost = at_limit * joints_at_limit
        reward = alive + progress + electricity_cost + joints_at_limit_cost + 0.0  # sum(self.rewards)
        truncated = self._elapsed[sel] >= self.max_episode_steps  # gymnasium's TimeLimit
        return state, reward, terminated, truncated


def make_population_env(
    name: str, seeds: Sequence[int], max_episode_steps: int | None = None, noisy_tv: int = 0
) -> PopulationEnv:
    """Create the population of environments ``name``, one per seed.

    Parameters
    ----------
    name : str
        A key of :data:`ENV_IDS`.
    seeds : Sequence[int]
        One non-negative seed per agent.
    max_episode_steps : int or None
        Time limit of an episode; default: the environment's own (999 for Mountain Car,
        1000 for LunarLander and HalfCheetah).
    noisy_tv : int
        Mountain Car only: extra observation components of noise (:class:`BatchedMountainCar`).

    Returns
    -------
    PopulationEnv
        :class:`BatchedMountainCar` for ``"mountaincar"``, :class:`BulletHalfCheetah` for
        ``"halfcheetah"``, else :class:`GymPopulationEnv`.

    Raises
    ------
    ValueError
        If ``name`` is unknown; the message lists the known names.
    """
    if _check_name(name) == "mountaincar":
        return BatchedMountainCar(seeds, max_episode_steps, noisy_tv)
    if noisy_tv:
        raise ValueError(f"noisy_tv is an option of Mountain Car only; {name} has none (got {noisy_tv})")
    if name == "halfcheetah":
        return BulletHalfCheetah(seeds, max_episode_steps)
    return GymPopulationEnv(name, seeds, max_episode_steps)
