"""Command line: ``minimm train …``, ``minimm replicate …``, ``minimm table …``, ``minimm plot …``,
``minimm stateset …``, ``minimm animate …`` (also ``python -m minimm``).

Every configuration field is a flag of ``train`` (``--lr-actor 3e-4``, ``--actor-hidden 64,64``,
``--no-compile``), generated from :class:`minimm.config.Config` with its description as help.
"""

from __future__ import annotations

import argparse
import dataclasses
import errno
import math
import os
import signal
import sys
import typing
from pathlib import Path
from typing import Any, Sequence

from minimm import kernels
from minimm.analysis.scores import BUDGETS
from minimm.config import ENV_NAMES, Config, field_types
from minimm.errors import RayNotInstalledError, ResultsError, TooLargeError, UsageError, WorkerError
from minimm.kinds import AGENT_KINDS, agent_kinds
from minimm.presets import ERAS, preset


def user_input(function: Any, *args: Any, **kwargs: Any) -> Any:
    """``function(*args, **kwargs)`` on what the user asked for (:func:`~minimm.presets.preset`,
    :func:`~minimm.grid.plan.make_grid`, :func:`~minimm.visual.animation.load_animation_data`), with the
    ValueError by which it refuses the arguments as a :class:`UsageError`. It must not train or compute: a
    ValueError from there would be a fault, and is raised with its traceback."""
    try:
        return function(*args, **kwargs)
    except ValueError as err:
        raise UsageError(str(err)) from err


#: Fields set by dedicated arguments of ``train`` rather than generated flags.
_DEDICATED = {"env", "agent", "seed", "episodes"}


#: The most seeds one command takes: every seed is a run of every agent, all in memory at once (a
#: population, or a grid's workers); more is a typing slip far more often than a plan.
MAX_SEEDS = 1000


def parse_seeds(text: str) -> list[int]:
    """``"0-9"`` → 0..9, ``"1,3,5"`` → [1, 3, 5], ``"0-2,7"`` → [0, 1, 2, 7]; at most :data:`MAX_SEEDS`."""
    seeds: list[int] = []
    try:
        for part in text.split(","):
            part = part.strip()
            if "-" in part:
                lo, hi = part.split("-")
                if int(hi) < int(lo):
                    raise ValueError
                if len(seeds) + int(hi) - int(lo) + 1 > MAX_SEEDS:  # counted before the list is built
                    raise argparse.ArgumentTypeError(
                        f"at most {MAX_SEEDS} seeds in one command, got {text!r}; split the runs over folders"
                    )
                seeds.extend(range(int(lo), int(hi) + 1))
            else:
                seeds.append(int(part))
    except ValueError:
        raise argparse.ArgumentTypeError(f"seeds must look like 0-9 or 1,3,5; got {text!r}") from None
    if len(seeds) > MAX_SEEDS:
        raise argparse.ArgumentTypeError(f"at most {MAX_SEEDS} seeds in one command, got {len(seeds)}")
    if len(set(seeds)) != len(seeds) or min(seeds) < 0:
        raise argparse.ArgumentTypeError(f"seeds must be distinct non-negative integers; got {text!r}")
    return seeds


def parse_agents(text: str) -> list[str]:
    """Comma-separated agent kinds; ``all`` is the four of Table I."""
    agents = list(AGENT_KINDS) if text == "all" else [a.strip() for a in text.split(",")]
    unknown = [a for a in agents if a not in agent_kinds()]
    if unknown:
        raise argparse.ArgumentTypeError(
            f"unknown agent {unknown[0]!r}; expected one of {', '.join(agent_kinds())} or all"
        )
    twice = [a for k, a in enumerate(agents) if a in agents[:k]]
    if twice:
        raise argparse.ArgumentTypeError(f"agent {twice[0]!r} given twice in {text!r}")
    return agents


def positive_int(text: str) -> int:
    """An integer of at least 1 (workers, threads, runs, episodes, clusters)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def seconds(text: str) -> float:
    """A finite number of seconds, 0 or more (``--checkpoint-seconds``)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text}")
    return value


def output_dir(text: str) -> Path:
    """A folder results can be written to: not empty, not an existing file, and writable (itself or, where
    it does not exist yet, its nearest existing parent). Checked here, before any work starts."""
    if not text.strip():
        raise argparse.ArgumentTypeError("the output folder is empty; name a folder")
    path = Path(text)
    try:
        if path.exists() and not path.is_dir():
            raise argparse.ArgumentTypeError(f"{text} is a file, not a folder")
        existing = path
        while not existing.exists():
            existing = existing.parent
    except OSError as err:  # a name too long for the file system (ENAMETOOLONG), a loop of links
        raise argparse.ArgumentTypeError(f"{_shortened(text)}: {err.strerror}") from None
    if not existing.is_dir():
        raise argparse.ArgumentTypeError(f"{existing} is a file, so {text} cannot be a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"{existing} is not writable")
    return path


def _shortened(text: str, keep: int = 60) -> str:
    """``text`` as it can be read in one line of an error: its first and last characters around an ellipsis."""
    return text if len(text) <= 2 * keep else f"{text[:keep]}…{text[-keep:]}"


def _pair(text: str) -> tuple[int, int]:
    try:
        a, b = (int(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected two layer sizes like 40,30; got {text!r}") from None
    return a, b


def add_kernels_flag(parser: argparse.ArgumentParser) -> None:
    """``--native-kernels``: the libraries' own kernels instead of the portable ones (:mod:`minimm.kernels`)."""
    parser.add_argument(
        "--native-kernels",
        action="store_true",
        help="let PyTorch, MKL and oneDNN pick their kernels for this CPU (records are then not bit-comparable "
        "with other CPUs'; benchmarks/kernels.py measures whether it is faster); default: portable AVX2 kernels",
    )


def grid_size(text: str) -> tuple[int, int]:
    """``--grid P,V`` of ``stateset``: two whole numbers of at least 2 (a grid needs two points per axis)."""
    try:
        a, b = (int(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected two whole numbers like 20,20; got {text!r}") from None
    if min(a, b) < 2:
        raise argparse.ArgumentTypeError(f"the grid needs at least 2 × 2 points, got {a} × {b}")
    return a, b


def add_config_flags(parser: argparse.ArgumentParser) -> None:
    """One ``--flag`` per configuration field (default: the preset's value)."""
    types = field_types()
    group = parser.add_argument_group("configuration (defaults: the paper's preset for ENV)")
    for f in dataclasses.fields(Config):
        if f.name in _DEDICATED:
            continue
        flag = "--" + f.name.replace("_", "-")
        kind = types[f.name]
        help_text = f.metadata.get("help", "")
        if kind is bool:
            group.add_argument(flag, dest=f.name, action=argparse.BooleanOptionalAction, default=None, help=help_text)
        elif typing.get_origin(kind) is typing.Literal:
            group.add_argument(flag, dest=f.name, choices=typing.get_args(kind), default=None, help=help_text)
        elif kind == (int | None):
            group.add_argument(flag, dest=f.name, type=int, default=None, help=help_text)
        elif kind == tuple[int, int]:
            group.add_argument(flag, dest=f.name, type=_pair, default=None, metavar="A,B", help=help_text)
        else:
            group.add_argument(flag, dest=f.name, type=kind, default=None, help=help_text)


def config_overrides(args: argparse.Namespace) -> dict[str, Any]:
    """The configuration fields given on the command line."""
    names = {f.name for f in dataclasses.fields(Config)} - _DEDICATED
    return {k: v for k, v in vars(args).items() if k in names and v is not None}


class _Parser(argparse.ArgumentParser):
    """argparse's parser, whose errors are one line: the problem and where the help is (the usage block
    argparse prints above it hides the line that matters among thirty)."""

    def error(self, message: str) -> typing.NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="minimm", description="Intrinsic motivation by predictive surprise: train agents and read results."
    )
    sub = parser.add_subparsers(dest="command", required=True)

    tr = sub.add_parser("train", help="train a population of runs (seeds × agents) with the paper's preset")
    tr.add_argument("env", choices=ENV_NAMES, help="environment")
    tr.add_argument(
        "--agent", type=parse_agents, default=["gated"], help="agent kind(s), comma-separated, or all (default gated)"
    )
    tr.add_argument("--seeds", type=parse_seeds, default=[0], help="seeds, e.g. 0-9 or 1,3,5 (default 0)")
    tr.add_argument(
        "--episodes", type=positive_int, default=None, help="training episodes per run (default: the preset's)"
    )
    tr.add_argument("--out", type=output_dir, default=None, help="experiment directory (default runs/ENV)")
    tr.add_argument(
        "--threads", type=positive_int, default=1, help="torch threads (default 1: one core per process is fastest)"
    )
    tr.add_argument(
        "--era",
        choices=tuple(ERAS),
        default=None,
        help="the settings of an earlier version of the authors' code (e.g. 2020-04-10: 400-300 networks)",
    )
    tr.add_argument("--quiet", action="store_true", help="no progress bar")
    add_kernels_flag(tr)
    add_config_flags(tr)

    rp = sub.add_parser(
        "replicate", help="run the paper's grid (agents × seeds) for ENV in parallel, resuming what DIR holds"
    )
    rp.add_argument("env", choices=ENV_NAMES, help="environment")
    rp.add_argument("--runs", type=positive_int, default=None, help="seeds per agent (default: the paper's 10, 5, 5)")
    rp.add_argument(
        "--seeds",
        type=parse_seeds,
        default=None,
        help="the seeds of every agent instead of 0..RUNS-1, e.g. 10-19 (more runs in a folder of their own)",
    )
    rp.add_argument(
        "--episodes", type=positive_int, default=None, help="training episodes per run (default: the paper's)"
    )
    rp.add_argument(
        "--agents", type=parse_agents, default=None, help="agent kinds, comma-separated (default: the paper's)"
    )
    rp.add_argument(
        "--era",
        choices=tuple(ERAS),
        default=None,
        help="the settings of an earlier version of the authors' code (e.g. 2020-04-10: 400-300 networks, "
        "its episodes per agent, the gated agent's exp surprise)",
    )
    rp.add_argument(
        "--workers",
        type=positive_int,
        default=None,
        help="worker processes, or with --backend ray populations (default: one per core; "
        "with Ray one per CPU of the cluster, at most one run each). Once the runs' "
        "episode lengths drift apart, as many as there are runs finishes sooner: "
        "a population waits for its longest run",
    )
    rp.add_argument(
        "--backend",
        choices=("local", "ray"),
        default="local",
        help="local: worker processes on this machine (default); ray: one Ray task per population "
        "(needs pip install 'minimm[ray]')",
    )
    rp.add_argument(
        "--address",
        default=None,
        help="with --backend ray: the cluster to join, auto or HOST:PORT (default: RAY_ADDRESS, "
        "else a Ray instance on this machine)",
    )
    rp.add_argument(
        "--no-regroup",
        action="store_true",
        help="train each population as first dealt to its end, instead of in rounds that deal the "
        "unfinished runs anew as runs finish (same records; the Ray backend never regroups)",
    )
    rp.add_argument(
        "--checkpoint-seconds",
        type=seconds,
        default=None,
        help="seconds between two checkpoints of a run (default 60; 0: after every episode); "
        "a kill -9 loses at most about this much work",
    )
    rp.add_argument(
        "--restart-unresumable",
        action="store_true",
        help="start again an unfinished run whose checkpoint is lost (its records moved to "
        "DIR/unresumable/), instead of stopping with an error",
    )
    rp.add_argument(
        "--out",
        type=output_dir,
        default=None,
        help="experiment directory (default runs/ENV; the book's grids: book/results/ENV)",
    )
    rp.add_argument("--quiet", action="store_true", help="no progress bar")
    add_kernels_flag(rp)
    add_config_flags(rp)

    tb = sub.add_parser(
        "table", help="print the Table II figure for the runs in a directory, and test the paper's claims"
    )
    tb.add_argument("directory", type=Path)
    tb.add_argument(
        "--budget",
        choices=BUDGETS,
        default="episodes",
        help="what every run of an environment is compared on: its first N episodes, N the fewest "
        "any run has (default, the paper's unit), or the episodes within the fewest training "
        "steps any run has (equal experience: for a partial grid whose runs drifted apart)",
    )

    pl = sub.add_parser("plot", help="draw the learning curves (Fig. 3) of the runs in a directory to a PNG")
    pl.add_argument("directory", type=Path)
    pl.add_argument("--out", type=Path, default=None, help="image file to write (default DIRECTORY/curves.png)")

    st = sub.add_parser(
        "stateset",
        help="build the visual analysis tool's state set of ENV into DIR/stateset.npz "
        "(Mountain Car: a grid; others: k-means over a recorded baseline run, and its t-SNE)",
    )
    st.add_argument("env", choices=ENV_NAMES, help="environment")
    st.add_argument("--out", type=output_dir, required=True, help="experiment directory that will hold stateset.npz")
    st.add_argument(
        "--clusters", type=positive_int, default=None, help="k-means clusters (default 500; the paper used 2000)"
    )
    st.add_argument(
        "--episodes",
        type=int,
        default=None,
        help="baseline training episodes to record (default 40 for lunarlander, 10 for halfcheetah)",
    )
    st.add_argument("--seed", type=int, default=0, help="seed of the recorded baseline run and of k-means (default 0)")
    st.add_argument("--grid", type=grid_size, default=(20, 20), metavar="P,V", help="Mountain Car grid (default 20,20)")
    st.add_argument("--max-episode-steps", type=int, default=None, help="time limit of the recorded episodes")
    st.add_argument(
        "--compile",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="compile the recorded agent's update (default; --no-compile for a short recording)",
    )
    st.add_argument("--quiet", action="store_true", help="no progress bar")

    an = sub.add_parser("animate", help="render one run's snapshots (train with --snapshot-every K) as an mp4 or gif")
    an.add_argument("directory", type=Path, help="experiment directory with stateset.npz and *.snapshots.npz")
    an.add_argument("--agent", default="gated", help="agent kind of the run (default gated)")
    an.add_argument("--seed", type=int, default=0, help="seed of the run (default 0)")
    an.add_argument("--out", type=Path, default=None, help="file to write, .mp4 or .gif (default DIRECTORY/RUN.mp4)")
    an.add_argument("--fps", type=float, default=5.0, help="frames per second (default 5)")
    an.add_argument("--dpi", type=int, default=80, help="resolution (default 80)")
    an.add_argument("--every", type=int, default=1, help="draw every n-th snapshot (default 1: all)")
    return parser


def cmd_train(args: argparse.Namespace) -> int:
    from minimm.analysis.scores import format_table
    from minimm.run.trainer import Trainer

    overrides = config_overrides(args)
    if args.episodes is not None:
        overrides["episodes"] = args.episodes
    configs = [
        user_input(preset, args.env, agent, era=args.era, seed=seed, **overrides)
        for agent in args.agent
        for seed in args.seeds
    ]
    out = args.out if args.out is not None else Path("runs") / args.env
    stopped: list[int] = []
    with Trainer(configs, out=out, progress=not args.quiet, threads=args.threads) as trainer:

        def on_signal(signum: int, frame: Any) -> None:
            # Ctrl-C, `kill`, `timeout`: the trainer stops at the step under way and checkpoints every run
            # at its last episode end. A second Ctrl-C only asks again: it cannot cut those writes short.
            stopped.append(signum)
            trainer.request_stop()

        handled = [signal.SIGTERM]
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:  # an ignored Ctrl-C stays ignored
            handled.append(signal.SIGINT)
        previous = {signum: signal.signal(signum, on_signal) for signum in handled}
        try:
            runs = trainer.run()
        finally:
            # Once a stop is asked, later signals stay ignored until the command ends: a second Ctrl-C that
            # lands just after the stop has finished must not turn the clean exit into an interrupt.
            for signum, handler in previous.items():
                signal.signal(signum, signal.SIG_IGN if stopped else handler)
    print(f"results in {out}")
    if stopped:
        how = "interrupted" if stopped[0] == signal.SIGINT else "stopped by SIGTERM"
        print(
            f"minimm: {how}; every run is checkpointed at its last episode end: run the same command again to resume",
            file=sys.stderr,
        )
        return 128 + stopped[0]
    print(format_table(runs))
    return 0


def cmd_replicate(args: argparse.Namespace) -> int:
    from minimm.analysis.scores import format_table
    from minimm.grid.local import replicate
    from minimm.grid.plan import make_grid
    from minimm.run.records import load_runs, run_name

    grid = user_input(
        make_grid,
        args.env,
        runs=args.runs,
        episodes=args.episodes,
        agents=args.agents,
        out=args.out,
        seeds=args.seeds,
        era=args.era,
        **config_overrides(args),
    )
    if args.backend == "ray":
        from minimm.grid.ray_backend import replicate_ray

        local_only = [
            f
            for f, on in (
                ("--no-regroup", args.no_regroup),
                ("--restart-unresumable", args.restart_unresumable),
                ("--checkpoint-seconds", args.checkpoint_seconds is not None),
            )
            if on
        ]
        if local_only:
            raise UsageError(f"{', '.join(local_only)}: only with the local backend (--backend local)")

        replicate_ray(
            grid,
            address=args.address,
            populations=args.workers,
            progress=not args.quiet,
            native_kernels=args.native_kernels,
        )
    elif args.address is not None:
        raise UsageError("--address is the Ray cluster's address: it needs --backend ray")
    else:
        replicate(
            grid,
            workers=args.workers,
            progress=not args.quiet,
            regroup_runs=not args.no_regroup,
            checkpoint_seconds=args.checkpoint_seconds,
            restart_unresumable=args.restart_unresumable,
            native_kernels=args.native_kernels,
        )
    print(f"results in {grid.out}")
    print(format_table(load_runs(grid.out, [run_name(c) for c in grid.configs])))  # the grid's own runs
    return 0


def cmd_table(args: argparse.Namespace) -> int:
    from minimm.analysis.claims import claims, format_claims
    from minimm.analysis.scores import format_table
    from minimm.presets import format_preset_differences
    from minimm.run.records import left_out, load_experiment

    runs = load_experiment(args.directory)
    counted = [r for r in runs if r.episodes]
    note = _left_out_note(left_out(args.directory, runs))
    if not counted:
        what = "no run files with episodes" if runs else "no run files"
        print(f"{args.directory}: {what} (*-seed*.json), nothing counted{note}", file=sys.stderr)
        return 1
    try:
        print(format_table(counted, budget=args.budget))
        try:
            print(format_preset_differences([r.config for r in counted]))
        except ValueError as err:  # an environment registered without a preset
            print(f"settings: not compared with a preset ({err})")
        print()
        print(format_claims(claims(counted, budget=args.budget)))
        sys.stdout.flush()  # here, where a closed pipe can be answered, not at the interpreter's exit
    except BrokenPipeError:
        return _reader_gone()
    if note:
        print(f"minimm: table of {len(counted)} run file(s){note}", file=sys.stderr)
    return 0


def _left_out_note(entries: list[str], show: int = 4) -> str:
    """``; left out N file(s): …`` for what a table does not count (:func:`~minimm.run.records.left_out`),
    the first ``show`` named; ``""`` for nothing."""
    if not entries:
        return ""
    named = ", ".join(entries[:show]) + (f" and {len(entries) - show} more" if len(entries) > show else "")
    return f"; left out {len(entries)} file(s): {named}"


def _reader_gone() -> int:
    """The reader of stdout has closed it (``minimm table DIR | head -1``): the rest of the output goes
    nowhere, quietly (stdout now writes to the null device, so that Python's own flush at exit raises
    nothing), and the status is that of a process a closed pipe ends, 128 + SIGPIPE. Nothing is printed:
    the reader asked for no more."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):  # a stdout without a file descriptor (captured): nothing to redirect
        pass
    return 128 + signal.SIGPIPE


def cmd_plot(args: argparse.Namespace) -> int:
    from minimm.analysis.plots import plot_experiment
    from minimm.run.records import load_experiment

    runs = load_experiment(args.directory)
    if not any(r.episodes for r in runs):
        print(f"{args.directory}: no run files with episodes (*-seed*.json)", file=sys.stderr)
        return 1
    out = args.out if args.out is not None else args.directory / "curves.png"
    try:
        print(plot_experiment(args.directory, out))
        sys.stdout.flush()
    except BrokenPipeError:
        return _reader_gone()
    return 0


def cmd_stateset(args: argparse.Namespace) -> int:
    from minimm.run.statesets import STATESET_FILE
    from minimm.visual.build import DEFAULT_CLUSTERS, build_stateset
    from minimm.visual.projection import project

    path = args.out / STATESET_FILE
    if path.exists():
        raise ResultsError(
            f"{path} exists (snapshots made on it would no longer match); remove it or use another --out"
        )
    for flag, value in (("--clusters", args.clusters), ("--episodes", args.episodes)):
        if value is not None and value < 1:
            raise UsageError(f"{flag} must be >= 1, got {value}")
    overrides: dict[str, Any] = {"compile": args.compile}
    if args.max_episode_steps is not None:
        overrides["max_episode_steps"] = args.max_episode_steps
    stateset = build_stateset(
        args.env,
        clusters=args.clusters or DEFAULT_CLUSTERS,
        episodes=args.episodes,
        seed=args.seed,
        grid=args.grid,
        progress=not args.quiet,
        **overrides,
    )
    stateset.save(path)
    print(f"{path}: {len(stateset)} states of {args.env} ({stateset.rule}), {stateset.provenance}")
    if stateset.states.shape[1] > 2:
        project(stateset, cache=args.out)
        print(f"t-SNE projection cached in {args.out}")
    return 0


def cmd_animate(args: argparse.Namespace) -> int:
    from minimm.visual.animation import load_animation_data, save_animation

    data = user_input(load_animation_data, args.directory, agent=args.agent, seed=args.seed)
    out = args.out if args.out is not None else args.directory / f"{data.snapshots.run}.mp4"
    frames = list(range(0, len(data.snapshots), max(1, args.every)))
    print(save_animation(data, out, fps=args.fps, dpi=args.dpi, frames=frames))
    return 0


#: OSError numbers that are the machine's state, not a fault of minimm: one line naming the path.
OS_ERRORS = {
    errno.ENOSPC,
    errno.EDQUOT,
    errno.EROFS,
    errno.EACCES,
    errno.EPERM,
    errno.ENOTDIR,
    errno.EEXIST,
    errno.ENAMETOOLONG,
}


def _user_error(err: Exception) -> int | None:
    """The exit status for an exception that is the user's or the machine's doing, after printing it as
    one line (a grid worker's fault: its traceback first, status 1); None for a fault, to be raised."""
    if isinstance(err, WorkerError):
        if err.detail:
            print(err.detail, file=sys.stderr, end="")
        print(f"minimm: error: {err}", file=sys.stderr)
        return 1 if err.detail else 2
    if isinstance(err, (ResultsError, UsageError, TooLargeError, RayNotInstalledError)):
        print(f"minimm: error: {err}", file=sys.stderr)
        return 2
    if isinstance(err, OSError) and err.errno in OS_ERRORS:
        where = f"{err.filename}: " if err.filename else ""
        print(f"minimm: error: {where}{err.strerror}", file=sys.stderr)
        return 2
    return None


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command. A user's error (:class:`UsageError`, an unusable results file, Ray asked for but
    not installed, buffers too large for the memory, a folder that cannot be written or a full disk, a
    grid worker's error that is not a fault) is one line on stderr and exit status 2; anything else is a
    fault, raised with its traceback (a grid worker's fault: its traceback, then one line, status 1)."""
    args = build_parser().parse_args(argv)
    try:
        commands = {
            "train": cmd_train,
            "replicate": cmd_replicate,
            "table": cmd_table,
            "plot": cmd_plot,
            "stateset": cmd_stateset,
            "animate": cmd_animate,
        }
        if args.command in ("train", "replicate"):  # the bits it trains are compared: portable kernels
            with kernels.use(native=args.native_kernels):
                return commands[args.command](args)
        return commands[args.command](args)
    except KeyboardInterrupt:
        print("\nminimm: interrupted; run the same command again to resume from the last checkpoints", file=sys.stderr)
        return 130
    except Exception as err:
        code = _user_error(err)
        if code is None:
            raise
        return code


if __name__ == "__main__":
    sys.exit(main())
