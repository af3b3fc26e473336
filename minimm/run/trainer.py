"""Train a population of agents with the paper's protocol: a training episode, then a noise-free test one.

All P agents step their own training environments together, one batched update per step; each agent
starts its next episode as soon as its last one ends, independently of the others. When an agent ends a
training episode, its test episode is played by a snapshot of its actor at that moment, in its own test
environment, step by step beside the training that goes on: the result is exactly the test episode the
agent alone would have played right then, without pausing the population for it. An episode's record
is complete when its test episode ends.

With an output directory, each run keeps on disk its records and a checkpoint: the state at the end of an
episode (every ``checkpoint_every``-th), from which a new :class:`Trainer` on the same directory continues
the run exactly as if it had not stopped. The state is taken in memory at every such episode end (a copy of
a few MB at most); it is written to disk at the run's first such episode, then whenever
``checkpoint_seconds`` have passed since the run's last checkpoint, at its last episode, and when
:meth:`Trainer.run` returns or is stopped (:meth:`Trainer.request_stop`, Ctrl-C, ``SystemExit``). The
records file is rewritten with each checkpoint and at most every ``records_seconds`` in between. A run
killed with ``kill -9`` therefore redoes, when it resumes, at most the work since its last checkpoint:
about ``checkpoint_seconds`` plus the episode that was under way. A checkpoint after every episode
(``checkpoint_seconds=0``) gives the same records, but once episodes are short its writes take a large part
of a grid's time (benchmarks/README.md).

Hooks (:class:`minimm.run.hooks.TrainerHook`) watch the training from outside the loop: each training step,
each training episode's end (the moment its test actor is copied), each finished record, and a state of
their own carried in every checkpoint. The visual analysis tool's snapshots are such a hook
(:class:`minimm.run.snapshots.SnapshotRecorder`), which a configuration with ``snapshot_every`` = k > 0
gets by default.

:class:`Trainer` keeps the loop; the test episodes (:class:`minimm.run.evaluation.TestEpisodes`), when the
files are written (:class:`minimm.run.schedule.WriteSchedule`), whether the replay buffers fit
(:mod:`minimm.run.memory`) and when to stop (:class:`Stopping`) are small pieces of their own. Use a trainer
as a context manager (``with Trainer(configs) as trainer:``): it closes its environments at the end.
"""

from __future__ import annotations

import collections
import os
import time
from pathlib import Path
from typing import Any, NamedTuple, Sequence

import numpy as np
import torch

from minimm.agent.population import PopulationAgent
from minimm.agent.settings import check_population
from minimm.config import Config
from minimm.core.rng import environment_seeds
from minimm.envs import make_population_env
from minimm.run.evaluation import TestEpisodes
from minimm.run.hooks import TrainerHook
from minimm.run.memory import check_memory, replay_bytes
from minimm.run.records import RunRecords
from minimm.run.schedule import WriteSchedule
from minimm.run.snapshots import SnapshotRecorder
from minimm.run.statesets import StateSet
from minimm.run.store import RunStore

#: Default seconds between two checkpoints of a run (see the module docstring).
CHECKPOINT_SECONDS = 60.0

#: Default seconds between two writes of a run's records file between checkpoints (what a reader of a
#: grid in progress, e.g. its progress bar, sees).
RECORDS_SECONDS = 10.0


class StepResult(NamedTuple):
    """What one training step of agents ``idx`` gives (arrays over ``idx``)."""

    action: np.ndarray
    next_obs: np.ndarray
    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    #: What :meth:`PopulationAgent.observe` returned: ``intrinsic``, ``error``, ``estimate`` per agent.
    info: dict[str, np.ndarray]


def training_step(
    agent: PopulationAgent, env: Any, obs: np.ndarray, idx: np.ndarray, bootstrap_truncation: bool = False
) -> StepResult:
    """One training step of the agents ``idx`` of a population in their environments (chapter 8): act with
    exploration noise in states ``obs [len(idx), obs_dim]``, step the environments, store the transitions
    and update (:meth:`PopulationAgent.observe`).

    A time limit ends the episode as a terminal state (the authors' code) unless ``bootstrap_truncation``.
    The trainer, the state-set recorder and the benchmarks all step with this function.
    """
    action = agent.act(obs, idx, explore=True)
    next_obs, reward, terminated, truncated = env.step(action, idx)
    no_bootstrap = terminated | (truncated & (not bootstrap_truncation))
    info = agent.observe(idx, obs, action, reward, next_obs, no_bootstrap.astype(np.float64))
    return StepResult(action, next_obs, reward, terminated, truncated, info)


def default_hooks(configs: Sequence[Config], stateset: StateSet | None = None) -> list[TrainerHook]:
    """The hooks a population's configuration asks for: the snapshot recorder if ``snapshot_every`` > 0."""
    if not configs[0].snapshot_every:
        return []
    return [SnapshotRecorder(stateset)]


class Stopping:
    """When :meth:`Trainer.run` returns before every run has its episodes: once asked to
    (:meth:`Trainer.request_stop`), or once it has taken ``max_agent_steps`` training steps."""

    def __init__(self) -> None:
        self.requested = False

    def due(self, steps_taken: int, max_agent_steps: int | None) -> bool:
        return self.requested or (max_agent_steps is not None and steps_taken >= max_agent_steps)


def started_in(configs: Sequence[Config]) -> dict[str, Any]:
    """The population a run trains in, as its records file keeps it from its first episode: whether it is
    stacked with others, whether the population trains motivation modules (its class: with the compiled
    update a run's records depend on nothing else, :func:`minimm.grid.plan.run_classes`), and the runs, in
    their order (the eager update's records depend on them too)."""
    from minimm.core.motivations import MOTIVATIONS
    from minimm.run.records import run_name

    return {
        "stacked": len(configs) > 1,
        "motivated": any(MOTIVATIONS[c.agent].reads_modules for c in configs),
        "population": [run_name(c) for c in configs],
    }


def _describe(where: dict[str, Any]) -> str:
    if not where["stacked"]:
        return "alone"
    return (
        "stacked, in a population that trains motivation modules"
        if where["motivated"]
        else ("stacked, among baselines only")
    )


def check_started_in(path: Path, run: RunRecords, here: dict[str, Any], exact_population: bool = True) -> None:
    """Refuse (:class:`~minimm.errors.ResultsError` naming ``path``) to train a started, unfinished
    ``run`` in population ``here`` (:func:`started_in`) where its records would change: another class than
    the one it started in, or, for an eager run (``compile=False``) with ``exact_population``, other runs
    beside it or another order. A run recorded before the population was kept is not checked."""
    from minimm.errors import ResultsError
    from minimm.run.records import run_name

    stored = run.meta.get("started_in")
    if not (0 < run.episodes < run.config.episodes) or not isinstance(stored, dict):
        return
    name = run_name(run.config)
    first = ", ".join(stored.get("population", []))
    if (stored.get("stacked"), stored.get("motivated")) != (here["stacked"], here["motivated"]):
        raise ResultsError(
            f"{path}: this command would train {name} {_describe(here)}, but it started {_describe(stored)} "
            f"(beside {first}), so its records would change; resume it with the runs it started with, "
            "or train these runs in another folder"
        )
    if exact_population and not run.config.compile and stored.get("population") != here["population"]:
        raise ResultsError(
            f"{path}: {name} is an eager run (--no-compile), whose records depend on every run of its "
            f"population; it started in [{first}], this command would train it in [{', '.join(here['population'])}]; "
            "resume it with the runs it started with, in that order, or train these runs in another folder"
        )


class Trainer:
    """A population of runs (one per configuration) trained together.

    Parameters
    ----------
    configs:
        One per run; they may differ only in the fields that may differ between the agents of one population
        (:data:`minimm.config.PER_AGENT_FIELDS`: ``agent``, ``seed``, ``episodes`` and the learning rates).
    out:
        Experiment directory for records and checkpoints, or ``None`` to keep everything in memory.
    progress:
        Show a tqdm progress bar (episodes, recent test return, agent-steps/s).
    threads:
        torch threads while :meth:`run` trains (restored afterwards); ``None`` leaves torch's setting. One
        is fastest for networks this small: a second thread costs more in synchronisation than it saves,
        and on a busy machine spinning threads can slow a run down many times.
    stateset:
        With the default hooks and ``snapshot_every`` > 0, the states of the visual analysis tool's
        snapshots (:class:`minimm.run.snapshots.SnapshotRecorder`).
    hooks:
        The :class:`~minimm.run.hooks.TrainerHook` objects; default :func:`default_hooks`. The snapshot recorder
        among them is also :attr:`snapshots`.
    checkpoint_seconds, records_seconds:
        With ``out``: at least this long between two checkpoints of a run, and between two writes of its
        records file (module docstring). 0 writes both after every episode.
    exact_population:
        Refuse to resume an eager run (``compile=False``) in another population than the one it started in
        (:func:`check_started_in`); ``replicate``'s workers, whose regrouping rounds move runs between
        populations of their class, pass False and check the populations of a session's start themselves.

    Notes
    -----
    A run records at its first episode the population it starts in (:func:`started_in`, ``meta.started_in``).
    A started, unfinished run that this trainer would train in another class (alone or stacked, and whether
    its population trains motivation modules), or an eager run in another population, is refused with a
    :class:`~minimm.errors.ResultsError` before anything is written: its records would change.
    """

    def __init__(
        self,
        configs: Sequence[Config],
        out: Path | str | None = None,
        progress: bool = False,
        threads: int | None = 1,
        stateset: StateSet | None = None,
        checkpoint_seconds: float = CHECKPOINT_SECONDS,
        records_seconds: float = RECORDS_SECONDS,
        hooks: Sequence[TrainerHook] | None = None,
        exact_population: bool = True,
    ) -> None:
        if not (checkpoint_seconds >= 0 and records_seconds >= 0):  # also refuses NaN
            raise ValueError(
                f"checkpoint_seconds and records_seconds must be >= 0, got {checkpoint_seconds!r} "
                f"and {records_seconds!r}"
            )
        self.config = check_population(configs)
        self.configs = list(configs)
        names = [(c.agent, c.seed) for c in self.configs]
        if len(set(names)) != len(names):
            raise ValueError(f"a population cannot hold the same (agent, seed) twice: {names}")
        self.out = Path(out) if out is not None else None
        self.progress = progress
        self.threads = threads
        seeds = [environment_seeds(c.seed) for c in self.configs]
        limit: dict[str, int] = {"noisy_tv": self.config.noisy_tv} if self.config.noisy_tv else {}
        if self.config.max_episode_steps is not None:
            limit["max_episode_steps"] = self.config.max_episode_steps
        self.env = make_population_env(self.config.env, [s[0] for s in seeds], **limit)
        self.test_env = make_population_env(self.config.env, [s[1] for s in seeds], **limit)
        try:
            needed = replay_bytes(self.configs, self.env.observation_dim, self.env.action_dim)
            check_memory(needed, f"{len(self.configs)} run(s) of buffer_size {self.config.buffer_size:,}")
        except BaseException:
            self.env.close()
            self.test_env.close()
            raise
        self.agent = PopulationAgent(self.configs, self.env.observation_dim, self.env.action_dim)
        self.stores = [RunStore(self.out, c) for c in self.configs] if self.out is not None else None
        self.runs: list[RunRecords] = []
        self.hooks = list(default_hooks(self.configs, stateset) if hooks is None else hooks)
        states: list[dict[str, Any] | None] = []
        try:
            for store in self.stores or []:
                store.lock()
            for i, c in enumerate(self.configs):
                run, checkpoint = self.stores[i].open() if self.stores else (RunRecords(c), None)
                if checkpoint is not None:
                    self._restore(i, checkpoint["state"])
                states.append(None if checkpoint is None else checkpoint["state"])
                self.runs.append(run)
            for hook in self.hooks:
                hook.on_open(self, [None if st is None or hook.key is None else st.get(hook.key) for st in states])
        except BaseException:
            self.close()
            raise
        self._started_in = started_in(self.configs)
        for store, run in zip(self.stores or [], self.runs):
            try:
                check_started_in(store.records_path, run, self._started_in, exact_population)
            except BaseException:
                self.close()
                raise
        self._finished_when_opened = [r.complete for r in self.runs]
        #: When each run's files are written (``None`` for a trainer without ``out``).
        self.schedule = (
            WriteSchedule(self.stores, self.configs, self.runs, checkpoint_seconds, records_seconds)
            if self.stores is not None
            else None
        )
        self._trained_here = [False] * len(self.configs)  # runs that recorded an episode in this trainer
        self._stopping = Stopping()
        self.agent_steps = 0
        self._recent_tests: collections.deque[float] = collections.deque(maxlen=20)
        # Wall time is cumulative per run: what a resumed run had recorded, plus the time spent in run().
        self._wall_offset = [r.records["wall_time"][-1] if r.episodes else 0.0 for r in self.runs]
        self._time_in_run = 0.0
        self._obs: np.ndarray | None = None  # episode state, set by the first run()

    @property
    def population(self) -> int:
        return len(self.configs)

    @property
    def snapshots(self) -> Any:
        """The visual analysis tool's snapshot recorder among the hooks (``None`` if there is none)."""
        return next((h for h in self.hooks if h.key == "snapshot_visits"), None)

    # ------------------------------------------------------------------ checkpoints
    def _restore(self, i: int, state: dict[str, Any]) -> None:
        self.agent.set_agent_state(i, state["agent"])
        self.env.set_state(i, state["env"])
        self.test_env.set_state(i, state["test_env"])

    def _save_unsaved(self) -> None:
        if self.schedule is not None:
            self.schedule.save_unsaved()

    def _episode_done(
        self, i: int, record: dict[str, float], state: dict[str, Any] | None, hook_values: list[Any]
    ) -> None:
        """Record a finished episode (training and test); ``state`` is the state at the end of its training
        episode (and of its test), if it may become the checkpoint, and ``hook_values`` what each hook's
        ``on_episode_end`` returned when its training episode ended."""
        run = self.runs[i]
        if run.episodes == 0:
            run.meta["started_in"] = self._started_in
        run.append(**record)
        self._trained_here[i] = True
        for hook, value in zip(self.hooks, hook_values):
            # Before the checkpoint: a resumed run must find every hook's output up to its checkpoint.
            hook.on_record(self, i, run, value)
        if self.schedule is not None:
            self.schedule.recorded(i, state)
        for hook in self.hooks:
            hook.on_written(self, i, run)

    def request_stop(self) -> None:
        """Make :meth:`run` return soon (e.g. from a signal handler): it finishes the test episodes under way,
        writes every run's last episode-end state as its checkpoint, and returns."""
        self._stopping.requested = True

    @property
    def training(self) -> int:
        """How many runs are still training (their last training episode has not ended)."""
        if self._obs is None:
            return sum(not r.complete for r in self.runs)
        return int(np.count_nonzero(self._active))

    # ------------------------------------------------------------------ episodes
    def _start_test(self, i: int, record: dict[str, float]) -> None:
        """Begin agent ``i``'s test episode on a snapshot of its actor, keeping the training record (and,
        where it may become the checkpoint, the agent's state as of now) until the test ends."""
        if self._tests.running[i]:
            self._record_tests(self._tests.step(only=i))  # the previous test is still running: finish it first
        self._tests.start(i)
        # The hooks see the same networks as the test actor (e.g. the visual analysis snapshot).
        hook_values = [hook.on_episode_end(self, i, self.runs[i].episodes + 1) for hook in self.hooks]
        keep = self.schedule is not None and self.schedule.checkpointable(i, self.runs[i].episodes + 1)
        state = {"agent": self.agent.get_agent_state(i), "env": self.env.get_state(i)} if keep else None
        if state is not None:
            state.update({hook.key: hook.state(i) for hook in self.hooks if hook.key is not None})
        self._tests.pending[i] = (record, state, hook_values)

    def _record_tests(self, ended: list[tuple[int, float, int, Any]]) -> list[int]:
        """Record the episodes whose test ended (what :meth:`~minimm.run.evaluation.TestEpisodes.step` returns); returns their agents."""
        for i, test_return, test_length, (record, state, hook_values) in ended:
            record.update(test_return=test_return, test_length=test_length)
            if state is not None:
                state["test_env"] = self.test_env.get_state(i)
            self._episode_done(i, record, state, hook_values)
            self._recent_tests.append(float(test_return))
        return [i for i, *_ in ended]

    def run(self, max_agent_steps: int | None = None) -> list[RunRecords]:
        """Train until every run has its episodes (or ``max_agent_steps`` training steps were taken).

        Returns the records of every run.
        """
        threads_before = torch.get_num_threads()
        if self.threads is not None:
            torch.set_num_threads(self.threads)
        try:
            return self._run(max_agent_steps)
        finally:
            torch.set_num_threads(threads_before)

    def _start_episodes(self) -> None:
        """Reset every unfinished run's environment and noise: the state a stopped run continues from."""
        P = self.population
        self._obs = np.zeros((P, self.env.observation_dim), dtype=np.float32)
        self._active = np.array([not r.complete for r in self.runs])
        for i in np.flatnonzero(self._active):
            self._obs[i] = self.env.reset(int(i))
            self.agent.reset_noise(int(i))
        self._ep_return = np.zeros(P)
        self._ep_intrinsic = np.zeros(P)
        self._ep_length = np.zeros(P, dtype=np.int64)
        self._trained = np.array([r.episodes for r in self.runs])  # training episodes ended, tested or not
        self._tests = TestEpisodes(self.agent, self.test_env)

    def _run(self, max_agent_steps: int | None) -> list[RunRecords]:
        start = time.perf_counter()
        agent_steps_at_start = self.agent_steps
        P = self.population
        if self._obs is None:
            self._start_episodes()
        # Episode state lives on the trainer, so run(max_agent_steps=…) in chunks equals one long run.
        obs, active = self._obs, self._active
        assert obs is not None
        ep_return, ep_intrinsic, ep_length = self._ep_return, self._ep_intrinsic, self._ep_length
        bar = None
        if self.progress:
            from tqdm.std import tqdm  # plain text: a notebook widget would make the HTML load scripts from a CDN

            bar = tqdm(
                total=sum(c.episodes for c in self.configs),
                initial=sum(min(r.episodes, r.config.episodes) for r in self.runs),
                desc=f"{self.config.env} ×{P}",
                unit="ep",
                dynamic_ncols=True,
            )
        bootstrap = self.config.bootstrap_truncation
        try:
            while active.any() or self._tests.running.any():
                if self._stopping.due(self.agent_steps - agent_steps_at_start, max_agent_steps):
                    # Stopping: finish the test episodes under way (they change no agent), so every
                    # training episode that ended has its record, as if its test had run at once.
                    while self._tests.running.any():
                        self._record_tests(self._tests.step())
                    break
                idx = np.flatnonzero(active)
                if len(idx):
                    _, next_obs, reward, terminated, truncated, info = training_step(
                        self.agent, self.env, obs[idx], idx, bootstrap
                    )
                    for hook in self.hooks:
                        hook.on_step(self, idx, obs[idx])
                    self.agent_steps += len(idx)
                    ep_return[idx] += reward
                    ep_intrinsic[idx] += info["intrinsic"]
                    ep_length[idx] += 1
                    obs[idx] = next_obs
                    ended = idx[terminated | truncated]
                else:  # only test episodes are left to finish
                    ended = idx
                recorded = self._record_tests(self._tests.step())
                wall = self._time_in_run + time.perf_counter() - start
                for i in ended:
                    i = int(i)
                    self._start_test(
                        i,
                        dict(
                            train_return=ep_return[i],
                            train_length=ep_length[i],
                            intrinsic_return=ep_intrinsic[i],
                            updates=self.agent.updates[i],
                            wall_time=self._wall_offset[i] + wall,
                        ),
                    )
                    self._trained[i] += 1
                    ep_return[i] = ep_intrinsic[i] = ep_length[i] = 0
                    if self._trained[i] >= self.configs[i].episodes:
                        active[i] = False
                    else:
                        obs[i] = self.env.reset(i)
                        self.agent.reset_noise(i)
                if bar is not None and recorded:
                    bar.update(len(recorded))
                    rate = (self.agent_steps - agent_steps_at_start) / max(time.perf_counter() - start, 1e-9)
                    bar.set_postfix(test=f"{np.mean(self._recent_tests):.1f}", steps_per_s=f"{rate:.0f}")
        except (KeyboardInterrupt, SystemExit):
            # Stopped from outside (Ctrl-C, a worker whose parent is gone): keep what the last episode ends hold.
            self._save_unsaved()
            raise
        finally:
            self._stopping.requested = False
            if bar is not None:
                bar.close()
        self._save_unsaved()
        elapsed = time.perf_counter() - start
        self._time_in_run += elapsed
        rate = (self.agent_steps - agent_steps_at_start) / max(elapsed, 1e-9)
        for i, run in enumerate(self.runs):
            if self._finished_when_opened[i] or not self._trained_here[i]:
                continue  # a kept run (e.g. a committed one, or a finished one sharing the population) is left as written
            first = run.meta.get("population", P)  # the population's size of the run's first sitting, kept
            run.meta.update(
                agent_steps_per_s=rate, population=first, cores=os.cpu_count(), torch_threads=torch.get_num_threads()
            )
            if P != first:  # a compiled run resumed in a population of another size (and of its class)
                run.meta["resumed_in_population"] = P
            if self.schedule is not None:
                self.schedule.write_records(i)
        return self.runs

    def close(self) -> None:
        """Release the claim on the runs' files (also released when the process exits) and close the
        environments (Half Cheetah's physics clients disconnect). The records stay readable in :attr:`runs`;
        the trainer trains no more. Closing twice does nothing more."""
        for store in self.stores or []:
            store.unlock()
        for env in (self.env, self.test_env):
            if not env.closed:
                env.close()

    def __enter__(self) -> Trainer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def train(
    configs: Config | Sequence[Config],
    out: Path | str | None = None,
    progress: bool = False,
    threads: int | None = 1,
    stateset: StateSet | None = None,
    checkpoint_seconds: float = CHECKPOINT_SECONDS,
    records_seconds: float = RECORDS_SECONDS,
    hooks: Sequence[TrainerHook] | None = None,
) -> list[RunRecords]:
    """Train one run or a population of runs to completion and return their records."""
    if isinstance(configs, Config):
        configs = [configs]
    with Trainer(
        configs,
        out=out,
        progress=progress,
        threads=threads,
        stateset=stateset,
        checkpoint_seconds=checkpoint_seconds,
        records_seconds=records_seconds,
        hooks=hooks,
    ) as trainer:
        return trainer.run()


__all__ = [
    "CHECKPOINT_SECONDS",
    "RECORDS_SECONDS",
    "StepResult",
    "Stopping",
    "Trainer",
    "default_hooks",
    "train",
    "training_step",
]
