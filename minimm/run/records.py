"""Results on disk: one folder per experiment, one small JSON file per run; no torch (the analysis reads them).

A run is identified by (environment, agent, seed): ``DIR/mountaincar-gated-seed3.json`` holds its
configuration and its per-episode records, and is rewritten atomically (write a temporary file, then
``os.replace``) after every episode, so a reader never sees half a file. The run's checkpoint beside it
(``…seed3.ckpt``, a torch file) is :mod:`minimm.run.store`'s.

Nothing here overwrites a file it cannot read or that belongs to another configuration: such a file
raises :class:`ResultsError` naming the file and the problem.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from minimm import __version__
from minimm.config import Config
from minimm.errors import ResultsError

FORMAT = "minimm.run"
FORMAT_VERSION = 1

#: The per-episode quantities every run records.
RECORD_FIELDS: tuple[str, ...] = (
    "test_return",  # return of the noise-free test episode after this training episode
    "test_length",  # its number of steps
    "train_return",  # external return of the training episode
    "train_length",  # its number of steps
    "intrinsic_return",  # sum of the intrinsic reward over the training episode's transitions
    "updates",  # DDPG updates made so far
    "wall_time",  # seconds of training so far (cumulative over resumptions)
)


def run_name(config: Config) -> str:
    """File stem of a run: ``{env}-{agent}-seed{seed}``."""
    return f"{config.env}-{config.agent}-seed{config.seed}"


def atomic_write_bytes(path: Path, data: bytes, before_replace: Callable[[], None] | None = None) -> None:
    """Write ``data`` to ``path`` so that the file is either the old one or the new one, never a mix.
    ``before_replace`` runs once the new content is safely on disk, just before it takes the old one's
    place (e.g. to keep the old one: :meth:`minimm.run.store.RunStore.save_checkpoint`)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)  # mkstemp makes 0600; results are meant to be shared
        if before_replace is not None:
            before_replace()
        os.replace(tmp, path)
    except BaseException as err:
        if os.path.exists(tmp):
            os.unlink(tmp)
        # A failed write names no file, a refused replace (an immutable file) the hidden temporary one:
        # name the file the user knows.
        if isinstance(err, OSError) and err.filename in (None, tmp):
            raise OSError(err.errno, err.strerror, str(path)) from err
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

    def first(self, episodes: int) -> RunRecords:
        """A copy of the run as it stood after its first ``episodes`` episodes (the same configuration):
        to read a verdict at an earlier budget. Raises ValueError for a number outside ``0..episodes``."""
        if not 0 <= episodes <= self.episodes:
            raise ValueError(f"{run_name(self.config)} has {self.episodes} episodes, not {episodes}")
        return RunRecords(self.config, {k: list(v[:episodes]) for k, v in self.records.items()}, dict(self.meta))

    def to_json(self) -> str:
        return json.dumps(
            {
                "format": FORMAT,
                "format_version": FORMAT_VERSION,
                "minimm_version": __version__,
                "run": run_name(self.config),
                "config": self.config.to_dict(),
                "episodes": self.episodes,
                "meta": self.meta,
                "records": self.records,
            },
            separators=(",", ":"),
            allow_nan=False,
        )


def check_header(path: Path, header: Any, kind: str, fmt: str, version: int) -> dict[str, Any]:
    """The header of one of minimm's files (results, snapshots, state sets: a JSON object with ``format``
    and ``format_version``), checked against the format this minimm writes; ``kind`` names the file in the
    :class:`ResultsError` raised otherwise."""
    if not isinstance(header, dict) or header.get("format") != fmt:
        raise ResultsError(f"{path}: not a {kind} (no format field {fmt!r})")
    if header.get("format_version") != version:
        raise ResultsError(
            f"{path}: {kind} of format version {header.get('format_version')}, this minimm reads {version}"
        )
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
    except (KeyError, TypeError, ValueError) as err:
        raise ResultsError(f"{path}: corrupt results file ({type(err).__name__}: {err})") from err
    records = _record_columns(path, data.get("records"))
    lengths = {k: len(v) for k, v in records.items()}
    if len(set(lengths.values())) != 1:
        raise ResultsError(f"{path}: corrupt results file, record columns have different lengths {lengths}")
    meta = data.get("meta", {})
    if not isinstance(meta, dict):
        raise ResultsError(f"{path}: corrupt results file, its 'meta' is {_json_text(meta)}, not an object")
    check_identity(path, config, data.get("run"))
    return RunRecords(config=config, records=records, meta=dict(meta))


def _json_text(value: Any, keep: int = 40) -> str:
    """``value`` as JSON writes it, shortened to one readable piece of an error line."""
    text = json.dumps(value, allow_nan=True)
    return text if len(text) <= keep else f"{text[:keep]}…"


def _record_columns(path: Path, records: Any) -> dict[str, list[float]]:
    """The record columns of the run file at ``path`` (its ``records`` object), each value checked.

    The format holds finite JSON numbers only: :meth:`RunRecords.to_json` writes every value as a float
    and refuses NaN and infinities (``allow_nan=False``), so a string, ``true``/``false``, ``null``, a
    list, ``NaN``, ``Infinity`` or a number too large for a float (``1e400``) is an edited or foreign file.
    Python's JSON reader would accept most of them (``float("1.5")``, ``float(True)``, NaN); each raises
    :class:`ResultsError` naming the file, the field and the episode instead. An integer (a file written by
    hand) is read as the float it equals."""
    if not isinstance(records, dict):
        raise ResultsError(f"{path}: corrupt results file, its 'records' is {_json_text(records)}, not an object")
    columns: dict[str, list[float]] = {}
    for k in RECORD_FIELDS:
        column = records.get(k)
        if not isinstance(column, list):
            what = "missing" if k not in records else f"{_json_text(column)}, not a list"
            raise ResultsError(f"{path}: corrupt results file, its records field {k!r} is {what}")
        values: list[float] = []
        for n, x in enumerate(column):
            if isinstance(x, bool) or not isinstance(x, (int, float)):
                raise ResultsError(
                    f"{path}: corrupt results file, {k} of episode {n + 1} is {_json_text(x)}, not a number"
                )
            try:
                value = float(x)
            except OverflowError:  # an integer beyond any float
                value = math.inf
            if not math.isfinite(value):
                raise ResultsError(
                    f"{path}: corrupt results file, non-finite values in [{k!r}] ({k} of episode {n + 1} is "
                    f"{_json_text(x)}; the format holds finite numbers only)"
                )
            values.append(value)
        columns[k] = values
    return columns


def check_identity(path: Path, config: Config, labelled: Any) -> None:
    """A run file holds the run its configuration names, ``{env}-{agent}-seed{seed}``, under that name:
    its ``run`` field and its file name both. A copy (``… (copy).json``), a renamed file or a configuration
    edited to another agent or seed would otherwise count one run twice in a folder's tables and tests;
    each raises :class:`ResultsError` naming the file and the run it holds. The identity read is the one
    inside the file (its configuration), so two files of one run can never both be read from one folder."""
    name = run_name(config)
    if labelled is not None and labelled != name:  # a file written by hand may leave the field out
        raise ResultsError(
            f"{path}: its configuration is the run {name}, its 'run' field says {labelled!r}; "
            "an edited results file: restore it or move it out of the folder"
        )
    if path.stem != name:
        own = path.parent / f"{name}.json"
        also = f": {own} holds that run too" if own.exists() else ""
        raise ResultsError(
            f"{path}: holds the run {name}, whose file is {name}.json (a copy or a renamed file would count "
            f"that run twice){also}; move it out of the folder"
        )


#: The files of a results folder read as run files (:func:`load_experiment`).
RUN_FILES = "*-seed*.json"

#: The JSON file of a results folder that is no run file and belongs there: the grid's record
#: (:mod:`minimm.grid.experiment`).
EXPERIMENT_FILE = "experiment.json"


def load_experiment(directory: Path | str) -> list[RunRecords]:
    """Every run file in ``directory`` (:data:`RUN_FILES`), sorted by environment, agent and seed. Each is
    checked by :func:`load_run`, which also makes every run count once (:func:`check_identity`)."""
    directory = Path(directory)
    if not directory.is_dir():
        raise ResultsError(f"{directory}: no such results directory")
    runs = [load_run(p) for p in sorted(directory.glob(RUN_FILES))]
    return sorted(runs, key=lambda r: (r.config.env, r.config.agent, r.config.seed))


def load_runs(directory: Path | str, names: list[str]) -> list[RunRecords]:
    """The run files of the runs ``names`` (:func:`run_name`) that exist in ``directory``, and no other:
    what a grid's command reports on, whatever else lies in its folder."""
    paths = [Path(directory) / f"{name}.json" for name in names]
    runs = [load_run(p) for p in paths if p.exists()]
    return sorted(runs, key=lambda r: (r.config.env, r.config.agent, r.config.seed))


def left_out(directory: Path | str, runs: list[RunRecords]) -> list[str]:
    """What a table of ``runs`` (:func:`load_experiment` of ``directory``) does not count, one entry per
    file with the reason: a run file without episodes yet (a run stopped before its first record), and a
    JSON file that is neither a run file nor :data:`EXPERIMENT_FILE` (results written under another name
    would otherwise vanish from a table without a word). Other files (checkpoints, images, notes) hold no
    results and are not listed."""
    directory = Path(directory)
    empty = [f"{run_name(r.config)}.json (no episodes yet)" for r in runs if not r.episodes]
    named = {p.name for p in directory.glob(RUN_FILES)} | {EXPERIMENT_FILE}
    stray = [
        f"{p.name} (not a run file: its name is not ENV-AGENT-seedN.json)"
        for p in sorted(directory.glob("*.json"))
        if p.name not in named and p.is_file()
    ]
    return empty + stray
