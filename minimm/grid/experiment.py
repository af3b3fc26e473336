"""``experiment.json``: the record of a replication beside its runs' records.

Every run of ``minimm replicate`` (a session) adds itself to the file when it ends, trained to the end or
stopped: when it ended, its wall time, its workers, its agent-steps/s, the minimm version and the git commit
it ran (:func:`code_revision`). The file also holds what the sessions share: the environment, the
configuration, the agents, the seeds and the machine. :func:`format_sessions` says it in words, and
:func:`latest_measured_session` gives the rate a projection of cost reads. A session whose workers all
failed before recording anything is not added.

The file also keeps the grid's ``deal``: how many workers (populations) the runs were dealt to, the agents
and seeds, and each run's class (:func:`~minimm.grid.plan.run_classes`: alone or stacked, and whether its
population trains motivation modules). A run's records depend on its class, so :func:`check_deal` refuses a
resume (another ``--workers``, another agent set or seeds) that would move an unfinished run to another
class. A file written before the deal was kept has none: the first resume by this code records its own.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import textwrap
import time
from pathlib import Path
from typing import Any, Iterable, NoReturn

from minimm import __version__, kernels
from minimm.errors import ResultsError
from minimm.grid.plan import Grid
from minimm.kinds import agent_kinds
from minimm.run.records import atomic_write_bytes


def code_revision() -> str | None:
    """The git commit of the minimm being run (``-dirty`` when its package folder has uncommitted changes),
    or None outside a git checkout: ``minimm_version`` alone does not say which code a session ran."""
    package = Path(__file__).resolve().parent
    try:
        commit = subprocess.run(
            ["git", "-C", str(package), "rev-parse", "--short=12", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()
        changes = subprocess.run(
            ["git", "-C", str(package), "status", "--porcelain", "--", "."],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return f"{commit}-dirty" if changes else commit


def _kind_order(agents: Iterable[str]) -> list[str]:
    """``agents`` in the registry's order (:func:`minimm.kinds.agent_kinds`): the paper's four, then the
    kinds added with :func:`minimm.core.motivations.register` in the order they were added; a kind no longer
    registered comes last."""
    kinds = agent_kinds()
    return sorted(agents, key=lambda a: (kinds.index(a) if a in kinds else len(kinds), a))


def read_experiment(path: Path) -> dict[str, Any]:
    """``experiment.json`` at ``path`` as written by :func:`write_experiment` (``{}`` where there is none yet);
    a file that is unreadable or lacks its sessions raises :class:`ResultsError` naming it. Read before any
    training starts, so a damaged file stops the command at once rather than hours later."""
    if not path.exists():
        return {}
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ResultsError(f"{path}: unreadable experiment file ({err}); it is not overwritten") from err
    sessions = data.get("sessions") if isinstance(data, dict) else None
    deal = data.get("deal") if isinstance(data, dict) else None
    if (
        not isinstance(sessions, list)
        or not all(isinstance(s, dict) and isinstance(s.get("wall_time_s"), (int, float)) for s in sessions)
        or not (deal is None or (isinstance(deal, dict) and isinstance(deal.get("classes"), dict)))
    ):
        raise ResultsError(
            f"{path}: not an experiment file minimm replicate wrote (its sessions or deal are missing or "
            "mangled); it is not overwritten"
        )
    if deal is not None:
        _check_deal_fields(path, deal)
    return data


def _check_deal_fields(path: Path, deal: dict[str, Any]) -> None:
    """Refuse (:class:`ResultsError`, naming the file and the field) a deal whose fields are not as
    :func:`check_deal` writes them: each run's class two booleans ``[stacked, motivated]``, the workers a
    whole number, the agents names and the seeds whole numbers. :func:`check_deal` compares the classes and
    quotes the rest in its message; a mangled value would otherwise be a fault in the middle of a resume."""

    def refuse(what: str, value: Any, expected: str) -> NoReturn:
        text = json.dumps(value)
        raise ResultsError(
            f"{path}: not an experiment file minimm replicate wrote (its deal gives {what} "
            f"{text if len(text) <= 40 else text[:40] + '…'}, not {expected}); it is not overwritten"
        )

    for name, key in deal["classes"].items():
        if not (isinstance(key, list) and len(key) == 2 and all(isinstance(x, bool) for x in key)):
            refuse(f"{name} the class", key, "two booleans [stacked, motivated]")
    workers = deal.get("workers")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)):
        refuse("as its workers", workers, "a whole number")
    for field, kind in (("agents", str), ("seeds", int)):
        values = deal.get(field, [])
        if not (isinstance(values, list) and all(isinstance(v, kind) and not isinstance(v, bool) for v in values)):
            refuse(f"as its {field}", values, f"a list of {'names' if kind is str else 'whole numbers'}")


def _describe_class(stacked: bool, motivated: bool) -> str:
    if not stacked:
        return "alone"
    return "stacked, in a population that trains motivation modules" if motivated else "stacked, among baselines only"


def check_deal(grid: Grid, workers: int, previous: dict[str, Any], episodes: dict[str, int]) -> dict[str, Any]:
    """The deal to record for ``grid`` trained with ``workers`` populations (module docstring), given the
    ``previous`` experiment file (:func:`read_experiment`) and each run's ``episodes`` on disk.

    Raises :class:`ResultsError` where a run that has started and is unfinished would train in another
    class than the one it started in, naming the setting and what the file records. Runs new to the grid
    join the deal; the others keep their class.
    """
    from minimm.grid.plan import run_classes
    from minimm.run.records import run_name

    dealt = min(workers, len(grid.configs))
    classes = {name: list(key) for name, key in run_classes(grid.configs, workers).items()}
    stored = previous.get("deal")
    if stored is None:
        kept: dict[str, Any] = {}
    else:
        kept = stored["classes"]
        for c in grid.configs:
            name = run_name(c)
            if name in kept and 0 < episodes.get(name, 0) < c.episodes and list(kept[name]) != classes[name]:
                seeds = stored.get("seeds", [])
                raise ResultsError(
                    f"--workers {workers} with agents {','.join(_kind_order({x.agent for x in grid.configs}))} "
                    f"would train {name} {_describe_class(*classes[name])}, but it started "
                    f"{_describe_class(*kept[name])}, so its records would change; {grid.out / 'experiment.json'} "
                    f"records the grid dealt to {stored.get('workers')} worker(s), agents "
                    f"{','.join(stored.get('agents', []))}, seeds {_seed_text(seeds)}: resume with those, "
                    "or train other runs in another folder"
                )
    # A run that has trained keeps the class it started in (a finished one may be extended later); the
    # others take the class of this deal.
    merged = {**kept, **{k: v for k, v in classes.items() if not (k in kept and episodes.get(k, 0) > 0)}}
    return {
        "workers": dealt,
        "agents": _kind_order({c.agent for c in grid.configs}),
        "seeds": sorted({c.seed for c in grid.configs}),
        "classes": dict(sorted(merged.items())),
    }


#: What a session's ``experiment.json`` entry holds that sets the bits: two sessions whose values differ
#: compute different records from the same checkpoint (:func:`kernels_record`).
BITS_KEYS = ("cpu_capability", "kernels", "MKL_ENABLE_INSTRUCTIONS", "MKL_CBWR", "ONEDNN_MAX_CPU_ISA", "mkl_branch")


def check_kernels(grid: Grid, previous: dict[str, Any], episodes: dict[str, int], now: dict[str, Any]) -> None:
    """Refuse a resume whose kernels (``now``, :func:`kernels_record`) would compute other bits than those
    the grid last trained with (the last entry of ``previous["sessions"]`` that records them), where a run
    has started and is unfinished: its records would change from the episode it resumes at. Entries that
    record no kernels are not compared.

    Raises :class:`ResultsError` naming what differs."""
    sessions = [s for s in previous.get("sessions", []) if "kernels" in s]
    if not sessions:
        return
    last = sessions[-1]
    differs = [k for k in BITS_KEYS if last.get(k) is not None and now.get(k) is not None and last[k] != now[k]]
    from minimm.run.records import run_name

    started = [run_name(c) for c in grid.configs if 0 < episodes.get(run_name(c), 0) < c.episodes]
    if differs and started:
        what = ", ".join(f"{k} {last[k]} then, {now[k]} now" for k in differs)
        raise ResultsError(
            f"{grid.out / 'experiment.json'}: this CPU's kernels compute other bits than those "
            f"the grid last trained with ({what}), so the records of {started[0]}"
            + (f" and {len(started) - 1} other unfinished run(s)" if len(started) > 1 else "")
            + " would change where they resume; resume on a CPU with the same kernels (MKL runs its AVX2 branch "
            "on Intel CPUs only), with the same --native-kernels setting, or train in another folder"
        )


def check_populations(grid: Grid, groups: list[list[Any]]) -> None:
    """Refuse (:class:`ResultsError`, before any worker starts) to train the populations ``groups`` of ``grid``
    where a started, unfinished eager run (``compile=False``) would train beside other runs than those it
    started with (its records file's ``meta.started_in``): the eager update's records depend on them. The
    compiled update's depend only on the class, which :func:`check_deal` checks."""
    from minimm.run.records import load_run, run_name
    from minimm.run.trainer import check_started_in, started_in

    for group in groups:
        here = started_in(group)
        for c in group:
            path = grid.out / f"{run_name(c)}.json"
            if not c.compile and path.exists():
                run = load_run(path)
                run.config = c  # the budget asked: a finished run given more episodes resumes too
                check_started_in(path, run, here)


def _seed_text(seeds: list[int]) -> str:
    """``[0, 1, 2, 5]`` → ``0-2,5``, as ``--seeds`` takes them."""
    spans: list[list[int]] = []
    for s in sorted(seeds):
        if spans and spans[-1][1] == s - 1:
            spans[-1][1] = s
        else:
            spans.append([s, s])
    return ",".join(f"{a}-{b}" if b > a else str(a) for a, b in spans)


def write_deal(grid: Grid, deal: dict[str, Any]) -> None:
    """Record ``deal`` (:func:`check_deal`) in ``experiment.json`` before the workers start, keeping the
    sessions there (and writing nothing where the file already holds this deal)."""
    path = grid.out / "experiment.json"
    previous = read_experiment(path)
    if previous.get("deal") == deal:
        return
    data = {**previous, "deal": deal} if previous else {**_header(grid, []), "deal": deal}
    atomic_write_bytes(path, json.dumps(data, indent=1).encode())


def kernels_record(native: bool = False) -> dict[str, Any]:
    """What set the bits of processes started from here with this setting (:mod:`minimm.kernels`): the
    setting, the capability of ATen's kernels (``AVX2``, ``AVX512``, …; float32 sums round by it), the MKL
    and oneDNN variables, the branch MKL runs (``AVX2`` on an Intel CPU, its own ``AUTO`` elsewhere; ``None``
    where this process is not the workers' setting), and the CPU's best instruction set and vendor. Two
    sessions' records are bit-comparable where the capability, the variables and MKL's branch are the same."""
    import torch  # here, not at the top: reading an experiment.json must not need torch

    env = dict(os.environ)
    kernels.apply(native, env)
    if os.environ.get(kernels.SETTING_VARIABLE) == env[kernels.SETTING_VARIABLE]:
        aten = torch.backends.cpu.get_cpu_capability()  # this process runs the setting: ask torch
        mkl = kernels.mkl_branch()
    else:  # a library caller's process, not pinned itself: what its workers run
        aten = kernels.capability(env)
        mkl = None  # MKL read this process's variables, not the workers'
    return {
        "cpu_capability": aten,
        "kernels": env[kernels.SETTING_VARIABLE],
        **{name: env.get(name) for name in kernels.PORTABLE if name != "ATEN_CPU_CAPABILITY"},
        "mkl_branch": mkl,
        "cpu_best": kernels.capability({}),
        "cpu_vendor": kernels.cpu_vendor(),
    }


def write_experiment(
    grid: Grid,
    wall_time: float,
    steps_per_s: float | None,
    workers: int,
    backend: dict[str, Any] | None = None,
    code: str | None = None,
    rounds: int | None = None,
    native_kernels: bool = False,
) -> None:
    """Add the ending session (one run of the command) to ``experiment.json``; ``backend`` describes a
    non-local backend (e.g. the Ray cluster), ``rounds`` how many rounds of workers :func:`~minimm.grid.local.replicate`
    started (with regrouping)."""
    path = grid.out / "experiment.json"
    previous = read_experiment(path)
    sessions = previous.get("sessions", []) + [
        {
            "finished": time.strftime("%Y-%m-%dT%H:%M:%S"),
            "wall_time_s": round(wall_time, 1),
            "agent_steps_per_s": None if steps_per_s is None else round(steps_per_s, 1),
            "workers": workers,
            "minimm_version": __version__,
            "code": code,
            **kernels_record(native_kernels),
            **({} if rounds is None else {"rounds": rounds}),
            **(backend or {}),
        }
    ]
    data = {**_header(grid, sessions), **({"deal": previous["deal"]} if "deal" in previous else {})}
    atomic_write_bytes(path, json.dumps(data, indent=1).encode())


def _header(grid: Grid, sessions: list[dict[str, Any]]) -> dict[str, Any]:
    """``experiment.json`` without its deal: what the sessions share, and the sessions."""
    first = grid.configs[0].to_dict()
    return {
        "environment": grid.env,
        "minimm_version": __version__,
        "configuration": {k: v for k, v in first.items() if k not in ("agent", "seed")},
        "agents": _kind_order({c.agent for c in grid.configs}),
        "seeds": sorted({c.seed for c in grid.configs}),
        "machine": {
            "cores": os.cpu_count(),
            "platform": platform.platform(),
            "processor": platform.machine(),
            "python": platform.python_version(),
        },
        "wall_time_s": round(sum(s["wall_time_s"] for s in sessions), 1),
        "sessions": sessions,
    }


def format_sessions(experiment: dict[str, Any], width: int = 100) -> str:
    """``experiment.json`` (as read by ``json.loads``) in words: the machine and the total wall time, then one
    line per session (when it ended, how long, how many workers, its agent-steps/s) with its ``note``, if it
    has one, wrapped below it. The notes say where a recorded rate is not the code's (pauses, other work)."""
    try:
        machine, sessions = experiment["machine"], experiment["sessions"]
        lines = [
            f"experiment.json: minimm {experiment['minimm_version']}, {machine['cores']} cores, "
            f"{machine['platform']}, Python {machine['python']}; wall time {experiment['wall_time_s'] / 3600:.2f} h "
            f"over {len(sessions)} session(s)"
        ]
        for s in sessions:
            rate = "n/a" if s["agent_steps_per_s"] is None else f"{s['agent_steps_per_s']:,.0f}"
            lines.append(
                f"  session ending {s['finished']}: {s['wall_time_s'] / 60:.0f} min, {s['workers']} "
                f"worker(s), {rate} agent-steps/s" + (f", {s['cpu_capability']}" if s.get("cpu_capability") else "")
            )
            if s.get("note"):
                lines.append(textwrap.fill(s["note"], width, initial_indent=" " * 6, subsequent_indent=" " * 6))
    except (KeyError, TypeError) as err:
        raise ResultsError(
            f"experiment.json lacks or mangles a field ({err!r}): not one minimm replicate wrote"
        ) from err
    return "\n".join(lines)


def latest_measured_session(experiment: dict[str, Any], workers: int | None = None) -> dict[str, Any] | None:
    """Of the runs of the command recorded in ``experiment`` (``experiment.json`` as read by ``json.loads``),
    the latest entry with a measured rate (a positive ``agent_steps_per_s``), among those with ``workers``
    workers when given; None when there is none. A projection of cost reads its rate here, and its ``note`` says whether that is the code's."""
    try:
        measured = [
            s
            for s in experiment["sessions"]
            if (s["agent_steps_per_s"] or 0) > 0 and (workers is None or s["workers"] == workers)
        ]
    except (KeyError, TypeError) as err:
        raise ResultsError(
            f"experiment.json lacks or mangles a field ({err!r}): not one minimm replicate wrote"
        ) from err
    return measured[-1] if measured else None
