"""The runs of one replication and how they are dealt into populations.

:func:`make_grid` builds the paper's grid for an environment (every agent with every seed, the preset's
settings); :func:`split` deals its runs to the populations the workers train, :func:`populations` keeps the
ones with work left, and :func:`regroup` deals the unfinished runs anew for a round of
:func:`minimm.grid.local.replicate`, each in its class (:func:`run_classes`): in float32 a run's records depend
on whether it trains alone or stacked with others and on whether its population trains motivation modules.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from minimm.config import Config
from minimm.errors import ResultsError
from minimm.grid.progress import GridOnDisk
from minimm.paper.facts import PAPER_AGENTS, PAPER_RUNS
from minimm.presets import preset
from minimm.run.records import run_name


@dataclass
class Grid:
    """The runs of one replication."""

    env: str
    configs: list[Config]
    out: Path

    @property
    def total_episodes(self) -> int:
        return sum(c.episodes for c in self.configs)


def make_grid(
    env: str,
    runs: int | None = None,
    episodes: int | None = None,
    agents: Sequence[str] | None = None,
    out: Path | str | None = None,
    seeds: Sequence[int] | None = None,
    era: str | None = None,
    **overrides: Any,
) -> Grid:
    """The configurations of the paper's grid for ``env``: each agent with seeds 0..runs-1, or with ``seeds``
    (e.g. more runs of one agent in a folder of their own); with ``era``, the settings of that earlier
    version of the authors' code (:data:`minimm.presets.ERAS`). The grid's folder is ``out``, by default
    ``runs/ENV`` in the current directory, as ``minimm train``'s (the book's committed grids are trained with
    ``out=book/results/ENV``)."""
    agents = list(agents) if agents else list(PAPER_AGENTS[env]) if env in PAPER_AGENTS else []
    twice = sorted({a for a in agents if agents.count(a) > 1})
    if twice:
        raise ValueError(f"agents must be distinct, got {', '.join(twice)} more than once")
    if seeds is not None and runs is not None:
        raise ValueError("give runs (seeds 0..runs-1) or seeds, not both")
    if seeds is None:
        runs = PAPER_RUNS.get(env, 0) if runs is None else runs
        if runs < 1:
            raise ValueError(f"runs must be >= 1, got {runs}")
        seeds = range(runs)
    elif not seeds or len(set(seeds)) != len(seeds) or min(seeds) < 0:
        raise ValueError(f"seeds must be distinct non-negative integers, got {list(seeds)}")
    if episodes is not None:
        overrides["episodes"] = episodes
    configs = [preset(env, agent, era=era, seed=seed, **overrides) for agent in agents for seed in seeds]
    return Grid(env, configs, Path(out) if out is not None else Path("runs") / env)


def split(configs: Sequence[Config], workers: int) -> list[list[Config]]:
    """Deal the runs to ``workers`` populations, alternating so each holds a mix of agents and seeds
    (agents of one kind tend to finish their episodes at similar speeds)."""
    groups: list[list[Config]] = [[] for _ in range(max(1, min(workers, len(configs))))]
    for k, c in enumerate(configs):
        groups[k % len(groups)].append(c)
    return groups


def populations(grid: Grid, workers: int) -> list[list[Config]]:
    """The populations of the grid as first dealt: the whole grid dealt to ``workers`` groups
    (:func:`split`), finished runs included, keeping every group that has an unfinished run.

    Trained to the end (``replicate(regroup_runs=False)``, the Ray backend), each run keeps the population it
    started in. A finished run in a population is opened and skipped; it still costs its share of the
    batched update. :func:`regroup` deals the unfinished runs anew instead.
    """
    done = episodes_on_disk(grid)
    return [g for g in split(grid.configs, workers) if any(done[run_name(c)] < c.episodes for c in g)]


def _reads_modules(config: Config) -> bool:
    """Whether a run's agent kind trains motivation modules (a population holding one compiles them in)."""
    from minimm.core.motivations import MOTIVATIONS

    return MOTIVATIONS[config.agent].reads_modules


def run_classes(configs: Sequence[Config], workers: int) -> dict[str, tuple[bool, bool]]:
    """Each run's class, ``(stacked, motivated)``, from the populations :func:`split` first deals it to:
    whether its population holds more than one run, and whether any of them trains motivation modules.

    In float32 a run's records depend, in the last bits, on its class and on nothing else about its
    population: measured bit for bit on every environment, populations of 2 to 20 runs in any order give
    the same records, but one run alone (P = 1) gets other compiled kernels, and so does a population of
    baselines only (no forward model or meta-critic). :func:`regroup` keeps every run in its class. The
    classes come from ``workers``: a grid resumed with another count than it started with may move runs
    between them (as :func:`populations` would deal it differently).
    """
    classes = {}
    for group in split(configs, workers):
        key = (len(group) > 1, any(_reads_modules(c) for c in group))
        for c in group:
            classes[run_name(c)] = key
    return classes


def _shares(workers: int, sizes: Sequence[int]) -> list[int]:
    """``workers`` shared among groups of runs of these sizes: at least one each, at most one per run,
    the rest one at a time to the group with the most runs per worker."""
    shares = [1] * len(sizes)
    for _ in range(workers - len(sizes)):
        open_ = [k for k in range(len(sizes)) if shares[k] < sizes[k]]
        if not open_:
            break
        k = max(open_, key=lambda k: (sizes[k] / shares[k], -k))
        shares[k] += 1
    return shares


def _deal_class(runs: list[Config], groups: int, motivated: bool, finished: list[Config]) -> list[list[Config]] | None:
    """``runs`` (unfinished, of one stacked class) dealt to ``groups`` populations of at least two runs,
    each with a motivated run if the class is motivated: as :func:`split` deals them where that holds, else
    with the motivated runs dealt first, finished runs of the class filling in as passengers. None where
    there are not enough passengers."""
    dealt = split(runs, groups)
    if all(len(g) >= 2 and (not motivated or any(_reads_modules(c) for c in g)) for g in dealt):
        return dealt
    dealt = split(sorted(runs, key=lambda c: not _reads_modules(c)) if motivated else runs, groups)
    spare = list(finished)
    for group in dealt:
        if motivated and not any(_reads_modules(c) for c in group):
            passenger = next((c for c in spare if _reads_modules(c)), None)
            if passenger is None:
                return None
            spare.remove(passenger)
            group.append(passenger)
        if len(group) < 2:
            if not spare:
                return None
            group.append(spare.pop(0))
    return dealt


def regroup(grid: Grid, workers: int) -> list[list[Config]]:
    """The populations of a round of :func:`replicate`: the grid's unfinished runs dealt anew, each kept in
    its class (:func:`run_classes`).

    A run that :func:`split` deals alone trains alone. The others are dealt class by class to the workers
    left (shared in proportion to the unfinished runs), to populations of at least two runs with, in a
    motivated class, at least one run that trains motivation modules; finished runs of the class join as
    passengers where needed (opened and skipped, as in :func:`populations`).
    """
    done = episodes_on_disk(grid)
    classes = run_classes(grid.configs, workers)
    unfinished = [c for c in grid.configs if done[run_name(c)] < c.episodes]
    finished = [c for c in grid.configs if done[run_name(c)] >= c.episodes]
    groups = [[c] for c in unfinished if not classes[run_name(c)][0]]
    stacked: dict[tuple[bool, bool], list[Config]] = {}
    for c in unfinished:
        if classes[run_name(c)][0]:
            stacked.setdefault(classes[run_name(c)], []).append(c)
    shares = _shares(max(len(stacked), workers - len(groups)), [len(v) for v in stacked.values()])
    for (key, runs), share in zip(stacked.items(), shares):
        passengers = [c for c in finished if classes[run_name(c)] == key]
        for count in range(min(share, len(runs)), 0, -1):
            dealt = _deal_class(runs, count, key[1], passengers)
            if dealt is not None:
                groups.extend(dealt)
                break
        else:  # unreachable for a class dealt by split(): a stacked class always has its passengers
            raise ResultsError(
                f"cannot regroup {[run_name(c) for c in runs]}: no finished run of their class to join them"
            )
    return groups


def stop_when_training(group: Sequence[Config], done: dict[str, int]) -> int:
    """A round's worker stops once at most this many of its runs are still training: half of the unfinished
    runs it starts with, from four on (0: it trains its runs to the end)."""
    unfinished = sum(done[run_name(c)] < c.episodes for c in group)
    return unfinished // 2 if unfinished >= 4 else 0


def episodes_on_disk(grid: Grid) -> dict[str, int]:
    """Each run's episodes in its records file now, as :meth:`minimm.grid.progress.GridOnDisk.runs` reads them (0
    for a run without a records file or with one caught damaged)."""
    return {name: p.episodes for name, p in GridOnDisk(grid.configs, grid.out).runs().items()}
