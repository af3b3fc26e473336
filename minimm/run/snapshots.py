"""Snapshots of what an agent's modules say on a fixed state set during training (paper §IV, Fig. 4).

Every ``snapshot_every``-th episode, for every agent of the population, five quantities are evaluated on
the state set S_n (:mod:`minimm.run.statesets`):

=============  ===================================================================================
``action``     the actor's action π(s), ``[n, action_dim]``
``q``          the critic's Q(s, π(s))
``error``      the forward model's error e on the set's transitions (eq. 2)
``estimate``   the meta-critic's estimate ẽ(s, a) of that error (eq. 4)
``intrinsic``  the agent's own intrinsic reward from e and ẽ (Table I; zero for the baseline), computed
               by :meth:`minimm.core.motivations.PopulationMotivation.reward`, as the updates compute it
=============  ===================================================================================

all through :meth:`minimm.agent.population.PopulationAgent.evaluate`. Beside them each snapshot keeps ``visits``:
for every member of the set, how many states of the training episodes since the previous snapshot lay
nearer to it than to any other member (in the set's standardised coordinates), to tell the states the agent
visited from those it did not. :class:`SnapshotRecorder` is a trainer hook
(:class:`minimm.run.hooks.TrainerHook`): it takes the snapshot at the moment a training episode ends, when
the trainer also copies the actor that plays the test episode, so snapshot k shows exactly the networks
whose test return is the k-th point of the learning curve; it is stored, with that test return, when the
test episode ends.

On disk each run has ``<run_name>.snapshots.npz`` beside its records, rewritten atomically at each
snapshot, *before* the episode's checkpoint: a run stopped at any moment holds at least the snapshots up to
its checkpoint, and a resumed run drops those past it (as :meth:`minimm.run.store.RunStore.open` drops
records), so it ends with exactly the snapshots of an uninterrupted run. Values are float32 (visit counts
int32): a Mountain Car run of 1,000 episodes at ``snapshot_every=10`` holds 100 snapshots × 400 states ×
(5 values + 1 count), 0.96 MB of arrays, 0.57 MB on disk (compressed; measured on the committed run).
A file that is corrupt, of another run, another state set or another ``snapshot_every`` raises
:class:`minimm.errors.ResultsError` and is never overwritten.
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from minimm.agent.population import PopulationAgent
from minimm.config import Config
from minimm.errors import ResultsError
from minimm.run.hooks import TrainerHook, TrainerView
from minimm.run.records import RunRecords, atomic_write_bytes, check_header, read_npz, run_name
from minimm.run.statesets import StateSet, default_stateset, mountain_car_next_states, standardise

FORMAT = "minimm.snapshots"
FORMAT_VERSION = 1

#: The quantities of one snapshot, in the order the animation draws them.
QUANTITIES: tuple[str, ...] = ("action", "q", "error", "estimate", "intrinsic")

#: Everything a snapshot holds: the quantities and the visit counts of the training episodes behind it.
RECORDED: tuple[str, ...] = QUANTITIES + ("visits",)


def snapshot_path(directory: Path | str, config: Config) -> Path:
    """``DIR/<run_name>.snapshots.npz``."""
    return Path(directory) / f"{run_name(config)}.snapshots.npz"


def evaluate_on_stateset(agent: PopulationAgent, index: int, stateset: StateSet) -> dict[str, np.ndarray]:
    """The five quantities of agent ``index`` on ``stateset`` now, float32: ``action [n, action_dim]``,
    the others ``[n]``.

    A set without recorded transitions (the Mountain Car grid) is stepped with the actor's own noise-free
    action by the exact simulator, so e is the error on a real next state.
    """
    stateset.check(agent.obs_dim, agent.action_dim)
    if stateset.actions is None or stateset.next_states is None:
        actions = agent.evaluate(index, stateset.states)["action"].astype(np.float32)  # exact: float32 values
        next_states = mountain_car_next_states(stateset.states, actions)
    else:
        actions, next_states = stateset.actions, stateset.next_states
    out = agent.evaluate(index, stateset.states, actions, next_states)
    return {k: out[k].astype(np.float32) for k in QUANTITIES}


@dataclass
class Snapshots:
    """The snapshots of one run: per snapshot its episode (1-based), test return and the five quantities."""

    run: str
    agent: str
    seed: int
    every: int
    stateset_digest: str
    episodes: list[int] = field(default_factory=list)
    test_return: list[float] = field(default_factory=list)
    values: dict[str, list[np.ndarray]] = field(default_factory=lambda: {k: [] for k in RECORDED})

    def __len__(self) -> int:
        return len(self.episodes)

    def append(self, episode: int, test_return: float, values: dict[str, np.ndarray]) -> None:
        if self.episodes and episode <= self.episodes[-1]:
            raise ValueError(f"snapshot of episode {episode} after one of episode {self.episodes[-1]}")
        missing = set(RECORDED) - set(values)
        if missing:
            raise ValueError(f"snapshot lacks {sorted(missing)}")
        self.episodes.append(int(episode))
        self.test_return.append(float(test_return))
        for k in RECORDED:
            self.values[k].append(np.asarray(values[k], dtype=np.int64 if k == "visits" else np.float32))

    def truncate(self, episodes: int) -> None:
        """Keep the snapshots of episodes ``<= episodes`` (resuming from a checkpoint)."""
        keep = sum(1 for e in self.episodes if e <= episodes)
        del self.episodes[keep:], self.test_return[keep:]
        for k in RECORDED:
            del self.values[k][keep:]

    def array(self, name: str) -> np.ndarray:
        """Quantity ``name`` over all snapshots: ``[m, n]`` (``action``: ``[m, n, action_dim]``)."""
        if name not in RECORDED:
            raise ValueError(f"unknown quantity {name!r}; expected one of {', '.join(RECORDED)}")
        if not self.values[name]:
            raise ValueError(f"{self.run} has no snapshots yet")
        return np.stack(self.values[name])

    def to_bytes(self) -> bytes:
        meta = {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "run": self.run,
            "agent": self.agent,
            "seed": self.seed,
            "every": self.every,
            "stateset_digest": self.stateset_digest,
        }
        arrays: dict[str, Any] = {
            "meta": np.array(json.dumps(meta)),
            "episodes": np.array(self.episodes, dtype=np.int64),
            "test_return": np.array(self.test_return, dtype=np.float64),
        }
        if self.episodes:
            arrays.update({k: self.array(k) for k in QUANTITIES})
            arrays["visits"] = self.array("visits").astype(np.int32)
        buffer = io.BytesIO()
        np.savez_compressed(buffer, **arrays)
        return buffer.getvalue()


def load_snapshots(path: Path | str) -> Snapshots:
    """Read and check a snapshot file; any problem raises :class:`minimm.errors.ResultsError` naming it."""
    path = Path(path)
    arrays, meta = read_npz(path, "minimm snapshot file")
    check_header(path, meta, "minimm snapshot file", FORMAT, FORMAT_VERSION)
    try:
        snaps = Snapshots(
            str(meta["run"]), str(meta["agent"]), int(meta["seed"]), int(meta["every"]), str(meta["stateset_digest"])
        )
        episodes, returns = arrays["episodes"], arrays["test_return"]
        m = len(episodes)
        if returns.shape != (m,) or (m and not np.all(np.diff(episodes) > 0)):
            raise ValueError("episodes and test returns do not match")
        stacked = {k: arrays[k] for k in RECORDED} if m else {}
        n = {v.shape[1] for v in stacked.values() if v.ndim >= 2}
        if m and (
            any(len(v) != m for v in stacked.values())
            or len(n) != 1
            or stacked["action"].ndim != 3
            or any(stacked[k].ndim != 2 for k in RECORDED[1:])
        ):
            raise ValueError(f"arrays of inconsistent shapes { ({k: v.shape for k, v in stacked.items()}) }")
        for j in range(m):
            snaps.append(int(episodes[j]), float(returns[j]), {k: v[j] for k, v in stacked.items()})
    except (KeyError, TypeError, ValueError) as err:
        raise ResultsError(f"{path}: corrupt snapshot file ({type(err).__name__}: {err})") from err
    return snaps


class SnapshotStore:
    """The snapshot file of one run inside an experiment directory."""

    def __init__(self, directory: Path | str, config: Config, stateset: StateSet) -> None:
        self.config = config
        self.path = snapshot_path(directory, config)
        self.digest = stateset.digest()

    def new(self) -> Snapshots:
        c = self.config
        return Snapshots(run_name(c), c.agent, c.seed, c.snapshot_every, self.digest)

    def open(self, episodes: int) -> Snapshots:
        """The run's snapshots up to episode ``episodes`` (where its records resume), later ones dropped.

        Raises :class:`ResultsError` for a corrupt file, one of another run, state set or
        ``snapshot_every``, or one that lacks snapshots before ``episodes``.
        """
        every = self.config.snapshot_every
        expected = list(range(every, episodes + 1, every))
        if not self.path.exists():
            if expected:
                raise ResultsError(
                    f"{self.path.name} is missing but the run resumes at episode {episodes}, after "
                    f"snapshot episodes {expected[0]}..{expected[-1]}; use another output directory "
                    "or remove the run's files to start it anew"
                )
            return self.new()
        stored = load_snapshots(self.path)
        mine = self.new()
        for what, a, b in (
            ("run", stored.run, mine.run),
            ("snapshot_every", stored.every, mine.every),
            ("state set", stored.stateset_digest, mine.stateset_digest),
        ):
            if a != b:
                raise ResultsError(
                    f"{self.path} was made with another {what} ({a!r} in the file, {b!r} asked); "
                    "use another output directory or remove the file"
                )
        stored.truncate(episodes)
        if stored.episodes != expected:
            raise ResultsError(
                f"{self.path} holds snapshots of episodes {stored.episodes[:5]}..., expected "
                f"{expected[:5]}... up to episode {episodes}"
            )
        return stored

    def write(self, snapshots: Snapshots) -> None:
        atomic_write_bytes(self.path, snapshots.to_bytes())


class SnapshotRecorder(TrainerHook):
    """Takes and keeps the snapshots of every run of a trainer's population (see the module docstring):
    ``Trainer(configs, hooks=[SnapshotRecorder(stateset)])``, which a population with ``snapshot_every`` > 0
    gets by default (:func:`minimm.run.trainer.default_hooks`).

    ``stateset``: the fixed states; default the experiment directory's ``stateset.npz``, or for Mountain
    Car the 20 × 20 grid (:func:`minimm.run.statesets.default_stateset`). The snapshots go to
    ``out/<run>.snapshots.npz`` (in memory only for a trainer without ``out``) and are in :attr:`runs`.
    """

    key = "snapshot_visits"  # the visit counts since the last snapshot, kept in each checkpoint

    def __init__(self, stateset: StateSet | None = None) -> None:
        self._chosen = stateset

    # ------------------------------------------------------------------ the trainer's hook
    def on_open(self, trainer: TrainerView, states: list[Any]) -> None:
        stateset = self._chosen if self._chosen is not None else default_stateset(trainer.config.env, trainer.out)
        stateset.check(trainer.env.observation_dim, trainer.env.action_dim)
        self.start(trainer.configs, stateset, trainer.out, [r.episodes for r in trainer.runs])
        for i, visits in enumerate(states):
            if visits is not None:
                self.set_visits(i, visits)

    def on_step(self, trainer: TrainerView, idx: np.ndarray, obs: np.ndarray) -> None:
        self.visit(idx, obs)

    def on_episode_end(self, trainer: TrainerView, i: int, episode: int) -> dict[str, np.ndarray] | None:
        return self.capture(trainer.agent, i, episode)

    def on_record(self, trainer: TrainerView, i: int, run: RunRecords, value: Any) -> None:
        if value is not None:
            self.record(i, run.episodes, run.records["test_return"][-1], value)

    def state(self, i: int) -> np.ndarray:
        return self.visits(i)

    # ------------------------------------------------------------------ recording
    def start(
        self, configs: Sequence[Config], stateset: StateSet, directory: Path | str | None, episodes: Sequence[int]
    ) -> None:
        """Begin recording ``configs`` (their ``snapshot_every`` must be > 0) on ``stateset``, into
        ``directory`` (``None``: in memory only), each run resuming after its ``episodes``."""
        from scipy.spatial import cKDTree

        self.every = configs[0].snapshot_every
        if self.every < 1:
            raise ValueError(f"snapshot_every must be >= 1 to record snapshots, got {self.every}")
        if stateset.env != configs[0].env:
            raise ValueError(f"the state set is of {stateset.env}, the runs are of {configs[0].env}")
        self.stateset = stateset
        self.stores = [SnapshotStore(directory, c, stateset) for c in configs] if directory is not None else None
        if self.stores is not None:
            self.runs = [store.open(n) for store, n in zip(self.stores, episodes)]
        else:
            self.runs = [Snapshots(run_name(c), c.agent, c.seed, c.snapshot_every, stateset.digest()) for c in configs]
        # Visits: nearest member in the set's standardised coordinates, counted since the last snapshot.
        reference = stateset.states.astype(np.float64)
        self._mean, std = reference.mean(axis=0), reference.std(axis=0)
        self._scale = np.where(std > 0, std, 1.0)
        self._tree = cKDTree(standardise(reference))
        self._visits = np.zeros((len(configs), len(stateset)), dtype=np.int64)

    def due(self, episode: int) -> bool:
        """Whether episode ``episode`` (1-based) is snapshotted."""
        return episode % self.every == 0

    def visit(self, indices: np.ndarray, states: np.ndarray) -> None:
        """Count one training state of each agent in ``indices`` (``states [n, obs_dim]``)."""
        _, nearest = self._tree.query((np.asarray(states, dtype=np.float64) - self._mean) / self._scale)
        np.add.at(self._visits, (np.asarray(indices), nearest), 1)

    def visits(self, index: int) -> np.ndarray:
        """Agent ``index``'s visit counts since its last snapshot (a copy; part of its checkpoint)."""
        return self._visits[index].copy()

    def set_visits(self, index: int, visits: np.ndarray) -> None:
        """Restore :meth:`visits` from a checkpoint."""
        visits = np.asarray(visits)
        if visits.shape != self._visits[index].shape:
            raise ResultsError(
                f"checkpoint of {self.runs[index].run} holds visit counts for {visits.shape} states, "
                f"the state set has {len(self.stateset)}"
            )
        self._visits[index] = visits

    def capture(self, agent: PopulationAgent, index: int, episode: int) -> dict[str, np.ndarray] | None:
        """The snapshot of agent ``index`` now if episode ``episode`` is due (its visit counts restart),
        else ``None``."""
        if not self.due(episode):
            return None
        values = evaluate_on_stateset(agent, index, self.stateset)
        values["visits"] = self.visits(index)
        self._visits[index] = 0
        return values

    def record(self, index: int, episode: int, test_return: float, values: dict[str, np.ndarray]) -> None:
        """Keep a captured snapshot with its test return, and write the run's file."""
        self.runs[index].append(episode, test_return, values)
        if self.stores is not None:
            self.stores[index].write(self.runs[index])
