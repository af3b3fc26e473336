"""Results on disk: one folder per experiment, one small JSON file per run, one checkpoint per run.

A run is identified by (environment, agent, seed): ``DIR/mountaincar-gated-seed3.json`` holds its
configuration and its per-episode records, and is rewritten atomically (write a temporary file, then
``os.replace``) after every episode, so a reader never sees half a file. ``…seed3.ckpt`` holds what the
run needs to continue (networks, optimisers, buffers, noise, generators, environment RNG) at its last
checkpointed episode boundary; checkpoints are large and are not meant to be committed.

Nothing here overwrites a file it cannot read or that belongs to another configuration: such a file
raises :class:`ResultsError` naming the file and the problem.
"""

from __future__ import annotations

import fcntl
import io
import json
import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from minimm import __version__
from minimm.config import Config, identity_differences

FORMAT = "minimm.run"
FORMAT_VERSION = 1

#: Where :meth:`RunStore.set_aside_if_unresumable` moves the records of a run that lost its checkpoint.
UNRESUMABLE_DIR = "unresumable"

#: The per-episode quantities every run records.
RECORD_FIELDS: tuple[str, ...] = (
    "test_return",       # return of the noise-free test episode after this training episode
    "test_length",       # its number of steps
    "train_return",      # external return of the training episode
    "train_length",      # its number of steps
    "intrinsic_return",  # sum of the intrinsic reward over the training episode's transitions
    "updates",           # DDPG updates made so far
    "wall_time",         # seconds of training so far (cumulative over resumptions)
)


class ResultsError(RuntimeError):
    """A results or checkpoint file that cannot be used as asked."""


def run_name(config: Config) -> str:
    """File stem of a run: ``{env}-{agent}-seed{seed}``."""
    return f"{config.env}-{config.agent}-seed{config.seed}"


def book_results(name: str) -> Path:
    """The book's committed results folder ``book/results/NAME`` (e.g. ``"mountaincar"``, or
    ``"ablations"``): relative to the working directory when a chapter runs inside ``book/`` (the book's
    build, nbval), else in the checkout this minimm is installed from. Introduced in chapter 7."""
    here = Path("results") / name
    return here if here.is_dir() else Path(__file__).resolve().parents[1] / "book" / "results" / name


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that the file is either the old one or the new one, never a mix."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)  # mkstemp makes 0600; results are meant to be shared
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


@dataclass
class RunRecords:
    """A run's configuration and its per-episode records (columns of equal length)."""

    config: Config
    records: dict[str, list[float]] = field(default_factory=lambda: {k: [] for k in RECORD_FIELDS})
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def episodes(self) -> int:
        """Number of completed episodes."""
        return len(self.records["test_return"])

    @property
    def complete(self) -> bool:
        return self.episodes >= self.config.episodes

    def append(self, **values: float) -> None:
        missing = set(RECORD_FIELDS) - set(values)
        if missing:
            raise ValueError(f"episode record lacks {sorted(missing)}")
        for k in RECORD_FIELDS:
            self.records[k].append(float(values[k]))

    def truncate(self, episodes: int) -> None:
        """Keep the first ``episodes`` records (resuming from an earlier checkpoint)."""
        for k in RECORD_FIELDS:
            del self.records[k][episodes:]

    def to_json(self) -> str:
        return json.dumps({
            "format": FORMAT, "format_version": FORMAT_VERSION, "minimm_version": __version__,
            "run": run_name(self.config), "config": self.config.to_dict(), "episodes": self.episodes,
            "meta": self.meta, "records": self.records,
        }, separators=(",", ":"), allow_nan=False)


def check_header(path: Path, header: Any, kind: str, fmt: str, version: int) -> dict[str, Any]:
    """The header of one of minimm's files (results, snapshots, state sets: a JSON object with ``format``
    and ``format_version``), checked against the format this minimm writes; ``kind`` names the file in the
    :class:`ResultsError` raised otherwise."""
    if not isinstance(header, dict) or header.get("format") != fmt:
        raise ResultsError(f"{path}: not a {kind} (no format field {fmt!r})")
    if header.get("format_version") != version:
        raise ResultsError(f"{path}: {kind} of format version {header.get('format_version')}, this minimm reads {version}")
    return header


def read_npz(path: Path, kind: str) -> tuple[dict[str, Any], Any]:
    """The arrays of a NumPy ``.npz`` file of minimm's and its header (the JSON in its ``meta`` array,
    not yet checked: :func:`check_header`); an unreadable file raises :class:`ResultsError` naming it."""
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
        return arrays, json.loads(str(arrays.pop("meta")))
    except Exception as err:  # a damaged file raises OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError...
        raise ResultsError(f"{path}: not a readable {kind} ({type(err).__name__}: {err})") from err


def load_run(path: Path | str) -> RunRecords:
    """Read and check one run file; any problem raises :class:`ResultsError` naming it."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ResultsError(f"{path}: not a readable minimm results file ({err})") from err
    check_header(path, data, "minimm results file", FORMAT, FORMAT_VERSION)
    try:
        config = Config.from_dict(data["config"])
        records = {k: [float(x) for x in data["records"][k]] for k in RECORD_FIELDS}
    except (KeyError, TypeError, ValueError) as err:
        raise ResultsError(f"{path}: corrupt results file ({type(err).__name__}: {err})") from err
    lengths = {k: len(v) for k, v in records.items()}
    if len(set(lengths.values())) != 1:
        raise ResultsError(f"{path}: corrupt results file, record columns have different lengths {lengths}")
    bad = [k for k, v in records.items() if any(not math.isfinite(x) for x in v)]
    if bad:
        raise ResultsError(f"{path}: corrupt results file, non-finite values in {bad}")
    return RunRecords(config=config, records=records, meta=dict(data.get("meta", {})))


def load_experiment(directory: Path | str) -> list[RunRecords]:
    """Every run file in ``directory``, sorted by environment, agent and seed."""
    directory = Path(directory)
    if not directory.is_dir():
        raise ResultsError(f"{directory}: no such results directory")
    runs = [load_run(p) for p in sorted(directory.glob("*-seed*.json"))]
    return sorted(runs, key=lambda r: (r.config.env, r.config.agent, r.config.seed))


class RunStore:
    """The files of one run inside an experiment directory."""

    def __init__(self, directory: Path | str, config: Config) -> None:
        self.directory = Path(directory)
        self.config = config
        self.records_path = self.directory / f"{run_name(config)}.json"
        self.checkpoint_path = self.directory / f"{run_name(config)}.ckpt"
        self._lock_file: Any = None

    def lock(self) -> None:
        """Claim the run for this process until it exits (or :meth:`unlock`): two processes writing one
        run would corrupt it. Raises :class:`ResultsError` if another process holds it."""
        self.directory.mkdir(parents=True, exist_ok=True)
        f = open(self.directory / f".{run_name(self.config)}.lock", "w")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.close()
            raise ResultsError(f"{self.records_path} is being trained by another process") from None
        self._lock_file = f

    def unlock(self) -> None:
        if self._lock_file is not None:
            self._lock_file.close()
            self._lock_file = None

    def open(self) -> tuple[RunRecords, dict[str, Any] | None]:
        """The run's records so far and its checkpoint (``None`` for a new run).

        Records past the checkpoint are dropped: the resumed run recomputes them, identically. A run
        that already has its episodes is returned as it is, checkpoint or not (a committed grid carries
        no checkpoints). Fields the run's agent kind never reads may differ from the stored ones
        (:func:`~minimm.config.identity_differences`). Raises :class:`ResultsError` for a corrupt file, a
        file of another configuration, or records that cannot be resumed.
        """
        if not self.records_path.exists():
            if self.checkpoint_path.exists():
                checkpoint = self.load_checkpoint()
                carried = self._records_in_checkpoint(checkpoint)
                if carried is None:
                    raise ResultsError(f"{self.checkpoint_path}: checkpoint without its records file "
                                       f"{self.records_path.name}; remove it to start the run anew")
                return carried, checkpoint  # stopped between the first checkpoint and its records file
            return RunRecords(self.config), None
        stored = load_run(self.records_path)
        diff = identity_differences(stored.config, self.config)
        if diff:
            listed = ", ".join(f"{k}: {a!r} in the file, {b!r} asked" for k, (a, b) in diff.items())
            raise ResultsError(f"{self.records_path} was made with another configuration ({listed}); "
                               "use another output directory or remove the file")
        stored.config = self.config  # e.g. a larger episode budget: continue the same run
        if stored.episodes == 0 or stored.complete:
            return stored, None  # nothing to continue: a finished run needs no checkpoint
        if not self.checkpoint_path.exists():
            if not self._lost_its_checkpoint(stored):
                # Stopped before its first checkpoint was due: nothing to continue from, so the run
                # starts again and recomputes these episodes identically.
                stored.truncate(0)
                return stored, None
            raise ResultsError(f"{self.records_path} holds {stored.episodes} episodes but there is no "
                               f"checkpoint {self.checkpoint_path.name} to continue from; `minimm replicate "
                               f"--restart-unresumable` starts such runs anew, keeping these records in "
                               f"{UNRESUMABLE_DIR}/")
        checkpoint = self.load_checkpoint()
        done = int(checkpoint["episodes"])
        if done > stored.episodes:
            carried = self._records_in_checkpoint(checkpoint)
            if carried is None:
                raise ResultsError(f"{self.checkpoint_path} is at episode {done} but {self.records_path.name} "
                                   f"holds only {stored.episodes}")
            carried.meta = stored.meta  # stopped between a checkpoint and its records file
            return carried, checkpoint
        stored.truncate(done)
        return stored, checkpoint

    def set_aside_if_unresumable(self) -> Path | None:
        """Move the records of an unfinished run that lost its checkpoint to ``UNRESUMABLE_DIR/`` of the
        directory, so that the run starts again from its first episode; returns where they went, or ``None``
        where the run can be opened as it is (new, finished, or resumable).

        A checkpoint can be lost where a results folder reaches another machine without them (they are
        not committed); the records (and the run's other files, such as its snapshots) move rather than
        vanish, so nothing written is lost.
        """
        if not self.records_path.exists():
            return None
        stored = load_run(self.records_path)
        if identity_differences(stored.config, self.config) or not self._lost_its_checkpoint(stored):
            return None  # open() refuses, keeps, restarts or resumes these itself
        aside = self.directory / UNRESUMABLE_DIR
        aside.mkdir(exist_ok=True)
        name = run_name(self.config)
        # The run's other files (e.g. its snapshots, <name>.snapshots.npz) go with its records.
        files = sorted(self.directory.glob(f"{name}.*"))
        n, tag = 1, f"{stored.episodes}-episodes"
        while any((aside / f"{name}.{tag}{f.name[len(name):]}").exists() for f in files):
            n += 1
            tag = f"{stored.episodes}-episodes.{n}"
        for f in files:
            os.replace(f, aside / f"{name}.{tag}{f.name[len(name):]}")
        return aside / f"{name}.{tag}.json"

    def _lost_its_checkpoint(self, stored: RunRecords) -> bool:
        """Whether ``stored``, this run's records, are those of an unfinished run that had a checkpoint
        and has none now: past the episode its first checkpoint was due, short of this configuration's
        episodes, and no checkpoint file beside them. :meth:`open` refuses such a run;
        :meth:`set_aside_if_unresumable` moves it aside."""
        every = self.config.checkpoint_every
        return (0 < stored.episodes < self.config.episodes and not (0 < every and stored.episodes < every)
                and not self.checkpoint_path.exists())

    def _records_in_checkpoint(self, checkpoint: dict[str, Any]) -> RunRecords | None:
        """The records a checkpoint carries (up to its episode), or ``None`` for a checkpoint without them.

        A checkpoint is written just before its records file, so a process killed between the two leaves
        a checkpoint one episode (or one checkpoint) ahead of the records; its own copy fills the gap.
        """
        records, config = checkpoint.get("records"), checkpoint.get("config")
        if records is None or config is None:
            return None
        try:
            diff = identity_differences(Config.from_dict(config), self.config)
            run = RunRecords(self.config, records={k: [float(x) for x in records[k]] for k in RECORD_FIELDS})
        except (KeyError, TypeError, ValueError) as err:
            raise ResultsError(f"{self.checkpoint_path}: corrupt records in the checkpoint "
                               f"({type(err).__name__}: {err})") from err
        if diff:
            listed = ", ".join(f"{k}: {a!r} in the checkpoint, {b!r} asked" for k, (a, b) in diff.items())
            raise ResultsError(f"{self.checkpoint_path} was made with another configuration ({listed}); "
                               "use another output directory or remove the file")
        if {len(v) for v in run.records.values()} != {int(checkpoint["episodes"])}:
            raise ResultsError(f"{self.checkpoint_path}: its records do not hold its {checkpoint['episodes']} episodes")
        return run

    def write_records(self, run: RunRecords) -> None:
        atomic_write_bytes(self.records_path, run.to_json().encode())

    def save_checkpoint(self, episodes: int, state: dict[str, Any], records: RunRecords | None = None) -> None:
        """Write the checkpoint at ``episodes``; with ``records`` (the run's records up to it) it can also
        stand in for a records file that a kill kept from being written."""
        data = {"format": FORMAT + ".checkpoint", "run": run_name(self.config), "episodes": episodes,
                "minimm_version": __version__, "state": state}
        if records is not None:
            data.update(config=self.config.to_dict(), records={k: list(v) for k, v in records.records.items()})
        buffer = io.BytesIO()
        torch.save(data, buffer)
        atomic_write_bytes(self.checkpoint_path, buffer.getvalue())

    def load_checkpoint(self) -> dict[str, Any]:
        try:
            data = torch.load(self.checkpoint_path, weights_only=False)
        except Exception as err:  # torch raises many types for a damaged file
            raise ResultsError(f"{self.checkpoint_path}: unreadable checkpoint ({type(err).__name__}: {err})") from err
        if not isinstance(data, dict) or data.get("run") != run_name(self.config) or "state" not in data:
            raise ResultsError(f"{self.checkpoint_path}: not a checkpoint of run {run_name(self.config)}")
        return data
