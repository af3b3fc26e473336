"""A run's files in an experiment directory: its records and the checkpoint it continues from.

:class:`RunStore` claims a run for one process, opens what is on disk (records, checkpoint), and writes
both back. The checkpoint (``…seed3.ckpt``) holds what the run needs to continue (networks, optimisers,
buffers, noise, generators, environment RNG) at its last checkpointed episode boundary; it is a torch file,
so this module, unlike :mod:`minimm.run.records`, imports torch. Checkpoints are large and are not meant to
be committed.

Each checkpoint carries a SHA-256 of its content (:func:`checkpoint_digest`: every tensor's and array's
bytes, dtype and shape, and every other value of the file), checked when it is loaded: ``torch.load`` does
not check the zip's CRCs, so a flipped bit inside a weight would otherwise resume the run silently with
wrong weights. A mismatch raises :class:`ResultsError` naming the file. When a checkpoint replaces an
earlier one, the earlier one is kept beside it as ``…seed3.ckpt.previous`` (one, the latest): the error
offers it, and it is never used unless the user puts it in place. Checkpoints written before the digest
existed (no ``sha256`` field) load as they are, unchecked.

A checkpoint also carries the run's records up to its episode. They stand in for a records file a kill kept
from being written, and a resume checks the records file against them: a records file edited by hand (a
value changed) is refused naming both files, rather than continued and counted.
"""

from __future__ import annotations

import errno
import fcntl
import hashlib
import io
import os
import pickle
from pathlib import Path
from typing import Any

import numpy as np
import torch

from minimm import __version__
from minimm.config import Config, identity_differences
from minimm.errors import ResultsError, UnresumableError
from minimm.run.records import FORMAT, RECORD_FIELDS, RunRecords, atomic_write_bytes, load_run, run_name

#: Where :meth:`RunStore.set_aside_if_unresumable` moves the records of a run that lost its checkpoint.
UNRESUMABLE_DIR = "unresumable"

#: What a run's previous checkpoint is called, after its checkpoint's name (see the module docstring).
PREVIOUS_SUFFIX = ".previous"


def _digest_into(h: Any, value: Any) -> None:
    """Feed ``value`` (a checkpoint's content: dicts, lists, tensors, arrays, scalars) to the hash ``h``, with
    the type and shape of every part, so that two contents hash alike only where they are equal."""
    if isinstance(value, torch.Tensor):
        t = value.detach().cpu().contiguous()
        h.update(f"T{t.dtype}{tuple(t.shape)}:".encode())
        h.update(t.reshape(-1).view(torch.uint8).numpy().tobytes())
    elif isinstance(value, np.ndarray):
        a = np.ascontiguousarray(value)
        if a.dtype.hasobject:
            h.update(b"O" + pickle.dumps(a.tolist(), protocol=4))
        else:
            h.update(f"A{a.dtype.str}{a.shape}:".encode())
            h.update(a.tobytes())
    elif isinstance(value, dict):
        h.update(f"D{len(value)}:".encode())
        for k in sorted(value, key=repr):
            _digest_into(h, k)
            _digest_into(h, value[k])
    elif isinstance(value, (list, tuple)):
        h.update(f"{type(value).__name__[0]}{len(value)}:".encode())
        for v in value:
            _digest_into(h, v)
    elif value is None or isinstance(value, (bool, int, float, str, bytes, np.generic)):
        text = repr(value).encode()
        h.update(f"{type(value).__name__}{len(text)}:".encode() + text)
    else:  # not in a checkpoint minimm writes; pickled so that the digest still covers it
        h.update(b"P" + pickle.dumps(value, protocol=4))


def checkpoint_digest(data: dict[str, Any]) -> str:
    """The SHA-256 (hex) of a checkpoint's content, its ``sha256`` field left out."""
    h = hashlib.sha256()
    _digest_into(h, {k: v for k, v in data.items() if k != "sha256"})
    return h.hexdigest()


def remove_stale_temporaries(directory: Path, stem: str) -> list[Path]:
    """Remove the hidden temporary files ``.STEM.*.tmp`` that a process killed during an atomic write
    (:func:`~minimm.run.records.atomic_write_bytes`) left in ``directory``; returns them. Only for files
    nobody is writing: a run's while its lock is held."""
    stale = sorted(directory.glob(f".{stem}.*.tmp"))
    for f in stale:
        f.unlink(missing_ok=True)
    return stale


class RunStore:
    """The files of one run inside an experiment directory."""

    def __init__(self, directory: Path | str, config: Config) -> None:
        self.directory = Path(directory)
        self.config = config
        self.records_path = self.directory / f"{run_name(config)}.json"
        self.checkpoint_path = self.directory / f"{run_name(config)}.ckpt"
        self.previous_checkpoint_path = self.directory / f"{run_name(config)}.ckpt{PREVIOUS_SUFFIX}"
        self._lock_file: Any = None

    def lock(self) -> None:
        """Claim the run for this process until it exits (or :meth:`unlock`): two processes writing one
        run would corrupt it. Raises :class:`ResultsError` if another process holds it. Once claimed, the
        temporary files a killed writer of this run left behind are removed (:func:`remove_stale_temporaries`)."""
        self.directory.mkdir(parents=True, exist_ok=True)
        f = open(self.directory / f".{run_name(self.config)}.lock", "w")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.close()
            raise ResultsError(f"{self.records_path} is being trained by another process") from None
        self._lock_file = f
        remove_stale_temporaries(self.directory, run_name(self.config))

    def held_elsewhere(self) -> bool:
        """Whether another process holds the run's lock now (a probe: the lock is not kept)."""
        path = self.directory / f".{run_name(self.config)}.lock"
        if not path.exists():
            return False
        with open(path) as f:
            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                return True
            fcntl.flock(f, fcntl.LOCK_UN)
        return False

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
                    raise ResultsError(
                        f"{self.checkpoint_path}: checkpoint without its records file "
                        f"{self.records_path.name}; remove it to start the run anew"
                    )
                return carried, checkpoint  # stopped between the first checkpoint and its records file
            return RunRecords(self.config), None
        stored = load_run(self.records_path)
        diff = identity_differences(stored.config, self.config)
        if diff:
            listed = ", ".join(f"{k}: {a!r} in the file, {b!r} asked" for k, (a, b) in diff.items())
            raise ResultsError(
                f"{self.records_path} was made with another configuration ({listed}); "
                "use another output directory or remove the file"
            )
        stored.config = self.config  # e.g. a larger episode budget: continue the same run
        if stored.episodes == 0 or stored.complete:
            return stored, None  # nothing to continue: a finished run needs no checkpoint
        if not self.checkpoint_path.exists():
            if not self._lost_its_checkpoint(stored):
                # Stopped before its first checkpoint was due: nothing to continue from, so the run
                # starts again and recomputes these episodes identically.
                stored.truncate(0)
                return stored, None
            kept = (
                f" (its previous checkpoint {self.previous_checkpoint_path.name} is kept: move it to "
                f"{self.checkpoint_path.name} to resume from it)"
                if self.previous_checkpoint_path.exists()
                else ""
            )
            raise UnresumableError(
                f"{self.records_path} holds {stored.episodes} episodes but there is no "
                f"checkpoint {self.checkpoint_path.name} to continue from{kept}; move the run's files "
                f"({run_name(self.config)}.*) aside to start it anew"
            )
        checkpoint = self.load_checkpoint()
        done = int(checkpoint["episodes"])
        carried = self._records_in_checkpoint(checkpoint)
        if carried is not None:
            self._check_against_checkpoint(stored, carried, min(done, stored.episodes))
        if done > stored.episodes:
            if carried is None:
                raise ResultsError(
                    f"{self.checkpoint_path} is at episode {done} but {self.records_path.name} "
                    f"holds only {stored.episodes}"
                )
            carried.meta = stored.meta  # stopped between a checkpoint and its records file
            return carried, checkpoint
        stored.truncate(done)
        return stored, checkpoint

    def _check_against_checkpoint(self, stored: RunRecords, carried: RunRecords, episodes: int) -> None:
        """Refuse (:class:`ResultsError`, naming both files) records whose first ``episodes`` differ from the
        copy the checkpoint carries (:meth:`save_checkpoint`): both are written from the same values, and a
        JSON float reads back bit for bit, so a difference is an edit of the records file after it was
        written. Resumed, the run would keep the edited values, and a table would count them."""
        for k in RECORD_FIELDS:
            ours, theirs = stored.records[k][:episodes], carried.records[k][:episodes]
            if ours != theirs:
                n = next(j for j, (a, b) in enumerate(zip(ours, theirs)) if a != b)
                raise ResultsError(
                    f"{self.records_path}: its records differ from the copy its checkpoint "
                    f"{self.checkpoint_path.name} carries ({k} of episode {n + 1}: {ours[n]!r} in the file, "
                    f"{theirs[n]!r} in the checkpoint), so the file was edited; restore it, or move the run's "
                    f"files ({run_name(self.config)}.*) aside to start it anew"
                )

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
        while any((aside / f"{name}.{tag}{f.name[len(name) :]}").exists() for f in files):
            n += 1
            tag = f"{stored.episodes}-episodes.{n}"
        for f in files:
            os.replace(f, aside / f"{name}.{tag}{f.name[len(name) :]}")
        return aside / f"{name}.{tag}.json"

    def _lost_its_checkpoint(self, stored: RunRecords) -> bool:
        """Whether ``stored``, this run's records, are those of an unfinished run that had a checkpoint
        and has none now: past the episode its first checkpoint was due, short of this configuration's
        episodes, and no checkpoint file beside them. :meth:`open` refuses such a run;
        :meth:`set_aside_if_unresumable` moves it aside."""
        every = self.config.checkpoint_every
        return (
            0 < stored.episodes < self.config.episodes
            and not (0 < every and stored.episodes < every)
            and not self.checkpoint_path.exists()
        )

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
            raise ResultsError(
                f"{self.checkpoint_path}: corrupt records in the checkpoint ({type(err).__name__}: {err})"
            ) from err
        if diff:
            listed = ", ".join(f"{k}: {a!r} in the checkpoint, {b!r} asked" for k, (a, b) in diff.items())
            raise ResultsError(
                f"{self.checkpoint_path} was made with another configuration ({listed}); "
                "use another output directory or remove the file"
            )
        if {len(v) for v in run.records.values()} != {int(checkpoint["episodes"])}:
            raise ResultsError(f"{self.checkpoint_path}: its records do not hold its {checkpoint['episodes']} episodes")
        return run

    def write_records(self, run: RunRecords) -> None:
        atomic_write_bytes(self.records_path, run.to_json().encode())

    def save_checkpoint(self, episodes: int, state: dict[str, Any], records: RunRecords | None = None) -> None:
        """Write the checkpoint at ``episodes``, with its digest (:func:`checkpoint_digest`); with ``records``
        (the run's records up to it) it can also stand in for a records file that a kill kept from being
        written. The checkpoint it replaces becomes the previous one (module docstring): a hard link made
        once the new file is written and before it replaces the old one, so that at every moment the run
        has a complete checkpoint."""
        data = {
            "format": FORMAT + ".checkpoint",
            "run": run_name(self.config),
            "episodes": episodes,
            "minimm_version": __version__,
            "state": state,
        }
        if records is not None:
            data.update(config=self.config.to_dict(), records={k: list(v) for k, v in records.records.items()})
        data["sha256"] = checkpoint_digest(data)
        buffer = io.BytesIO()
        torch.save(data, buffer)
        # The current checkpoint becomes the previous one only once the new one is written in full: a
        # failed write (a full disk) leaves both as they were.
        atomic_write_bytes(self.checkpoint_path, buffer.getvalue(), before_replace=self._keep_as_previous)

    def _keep_as_previous(self) -> None:
        """Make the current checkpoint the previous one: linked under a temporary name, then renamed over
        the old previous one (a kill at any point leaves the checkpoint itself in place)."""
        if not self.checkpoint_path.exists():
            return
        tmp = self.directory / f".{run_name(self.config)}.previous-link.tmp"
        tmp.unlink(missing_ok=True)
        try:
            os.link(self.checkpoint_path, tmp)
        except OSError as err:
            if err.errno not in (errno.EPERM, errno.EXDEV, errno.EMLINK, errno.ENOTSUP, errno.EOPNOTSUPP):
                raise
            return  # a filesystem without hard links: no previous checkpoint is kept
        os.replace(tmp, self.previous_checkpoint_path)

    def load_checkpoint(self) -> dict[str, Any]:
        """The run's checkpoint, its digest checked (a checkpoint written without one, by minimm before the
        digest existed, loads unchecked). Raises :class:`ResultsError` naming the file if it is unreadable,
        not this run's, or damaged; the latter offers the previous checkpoint where a good one is kept."""
        try:
            return self._read_checkpoint(self.checkpoint_path)
        except ResultsError as err:
            offer = ""
            if self.previous_checkpoint_path.exists():
                try:
                    previous = self._read_checkpoint(self.previous_checkpoint_path)
                    offer = (
                        f"; the previous checkpoint {self.previous_checkpoint_path.name} (episode "
                        f"{previous['episodes']}) is intact: to resume from it, move it to {self.checkpoint_path.name}"
                    )
                except ResultsError:
                    offer = f"; the previous checkpoint {self.previous_checkpoint_path.name} is damaged too"
            raise ResultsError(f"{err}{offer}") from err

    def _read_checkpoint(self, path: Path) -> dict[str, Any]:
        try:
            data = torch.load(path, weights_only=False)
        except Exception as err:  # torch raises many types for a damaged file
            raise ResultsError(f"{path}: unreadable checkpoint ({type(err).__name__}: {err})") from err
        if not isinstance(data, dict) or data.get("run") != run_name(self.config) or "state" not in data:
            raise ResultsError(f"{path}: not a checkpoint of run {run_name(self.config)}")
        if "sha256" in data and data["sha256"] != checkpoint_digest(data):
            raise ResultsError(f"{path}: damaged checkpoint (its content does not match its SHA-256)")
        return data
