"""From per-episode records to the paper's results: Table II with confidence intervals, the smoothed
learning curves of Fig. 3, and the measures the claims compare (:mod:`minimm.analysis.claims` tests them).

The paper reports mean ± std over 10 (Mountain Car) or 5 runs. Here every score comes with a bootstrap
interval, and runs still training are compared on equal budgets. Nothing here needs torch: the functions
read :class:`minimm.run.records.RunRecords`.
"""

from __future__ import annotations

from collections import defaultdict
from typing import Callable, Sequence

import numpy as np

from minimm.analysis.statistics import bootstrap_ci
from minimm.config import ENV_NAMES
from minimm.kinds import AGENT_KINDS, AGENT_LABELS
from minimm.paper.facts import ENV_TITLES, PAPER_TABLE_II
from minimm.run.records import RunRecords

_AGENT_ORDER = {k: i for i, k in enumerate(AGENT_KINDS)}
_ENV_ORDER = {k: i for i, k in enumerate(ENV_NAMES)}


def _key_order(key: tuple[str, str]) -> tuple[int, int]:
    return _ENV_ORDER.get(key[0], len(_ENV_ORDER)), _AGENT_ORDER.get(key[1], len(_AGENT_ORDER))


def smooth(values: Sequence[float] | np.ndarray, alpha: float = 0.01) -> np.ndarray:
    """The paper's smoothing ``r̃_t = (1 - α) r̃_{t-1} + α r_t`` with ``r̃_0 = 0`` (α = 0.01, §V).

    Starting from 0 pulls the first ~1/α = 100 episodes towards 0 whatever the agent does; we keep it for
    curves comparable with Fig. 3. ``smooth([100, 100])`` → ``[1.0, 1.99]``.
    """
    out = np.empty(len(values))
    acc = 0.0
    for t, v in enumerate(values):
        acc = (1.0 - alpha) * acc + alpha * float(v)
        out[t] = acc
    return out


def run_score(run: RunRecords, episodes: int | None = None) -> float:
    """Table II value of one run: the mean test return over all its episodes (or its first ``episodes``)."""
    if run.episodes == 0:
        raise ValueError(f"run {run.config.agent} seed {run.config.seed} has no episodes")
    returns = run.records["test_return"]
    return float(np.mean(returns if episodes is None else returns[:episodes]))


def by_agent(runs: Sequence[RunRecords]) -> dict[tuple[str, str], list[RunRecords]]:
    """Runs with at least one episode, by (environment, agent), in the paper's order."""
    groups: dict[tuple[str, str], list[RunRecords]] = defaultdict(list)
    for run in runs:
        if run.episodes:
            groups[(run.config.env, run.config.agent)].append(run)
    return dict(sorted(groups.items(), key=lambda kv: _key_order(kv[0])))


def common_episodes(runs: Sequence[RunRecords]) -> dict[str, int]:
    """Per environment, the fewest episodes of any of its runs (with at least one episode).

    Runs still training (a grid stopped part-way) are compared on this common prefix: the mean over all
    of a longer run's episodes would favour it whenever returns improve with training.
    """
    out: dict[str, int] = {}
    for (env, _), members in by_agent(runs).items():
        out[env] = min(out.get(env, members[0].episodes), *(r.episodes for r in members))
    return out


def common_steps(runs: Sequence[RunRecords]) -> dict[str, int]:
    """Per environment, the fewest training steps (summed ``train_length``) of any of its unfinished runs
    (of any run, once all are finished).

    A finished run has stopped taking steps, often early (a lander that crashes in 70 steps reaches its
    4,000 episodes first): it does not hold the others back, and is scored on all its episodes.
    """
    steps: dict[str, list[int]] = defaultdict(list)
    finished: dict[str, list[int]] = defaultdict(list)
    for (env, _), members in by_agent(runs).items():
        for r in members:
            (finished if r.complete else steps)[env].append(int(np.sum(r.records["train_length"])))
    return {env: min(steps[env] or finished[env]) for env in {**finished, **steps}}


def episodes_within(run: RunRecords, steps: int) -> int:
    """How many of ``run``'s episodes ended within its first ``steps`` training steps.

    ``episodes_within(run, 250)`` for training episodes of 100, 100 and 100 steps is 2.
    """
    ends = np.cumsum(run.records["train_length"])
    return int(np.searchsorted(ends, steps, side="right"))


#: The ways to give every run of an environment the same budget before comparing them (:func:`equal_budget`).
BUDGETS: tuple[str, ...] = ("episodes", "steps")


def equal_budget(runs: Sequence[RunRecords], budget: str = "episodes") -> Callable[[RunRecords], int]:
    """How many leading episodes of each run a comparison of ``runs`` uses, so every run of an environment
    gets the same budget.

    ``"episodes"``: the first N episodes, N the fewest any run of the environment has
    (:func:`common_episodes`): the paper's unit, and all episodes of a finished grid.
    ``"steps"``: the episodes that ended within the first S training steps, S the fewest any unfinished run
    has (:func:`common_steps`; a finished run with fewer steps gives all its episodes). The runs of one
    population take their steps together, so S is nearly every run's whole record: in a partial grid whose
    runs have drifted apart in episodes (short crashes against 1,000-step hovers), this compares the runs
    at equal experience and leaves out almost nothing, where the common prefix may keep a tenth of a fast
    run's episodes.
    """
    if budget == "episodes":
        common = common_episodes(runs)
        return lambda run: common[run.config.env]
    if budget == "steps":
        steps = common_steps(runs)

        def within(run: RunRecords) -> int:
            n = episodes_within(run, steps[run.config.env])
            if n == 0:
                raise ValueError(
                    f"run {_label(run)} has no episode that ended within the first "
                    f"{steps[run.config.env]} training steps"
                )
            return n

        return within
    raise ValueError(f"unknown budget {budget!r}: expected one of {', '.join(BUDGETS)}")


def _label(run: RunRecords) -> str:
    return f"{run.config.env} {run.config.agent} seed {run.config.seed}"


def table(
    runs: Sequence[RunRecords], confidence: float = 0.95, seed: int = 0, budget: str = "episodes"
) -> dict[tuple[str, str], dict[str, float]]:
    """Table II per (environment, agent).

    Every run is scored (:func:`run_score`) on the same budget (:func:`equal_budget`): by default the
    fewest episodes any run of its environment has (:func:`common_episodes`), which for a finished grid
    is all of them; with ``budget="steps"``, the episodes within the fewest training steps.

    Returns
    -------
    dict
        ``runs``; ``mean`` and ``std`` (ddof = 1; nan for one run) of the run scores;
        ``ci_low`` and ``ci_high``, the percentile bootstrap interval of the mean
        (:func:`minimm.analysis.statistics.bootstrap_ci`, 10,000 resamples, seeded; nan for one run);
        ``episodes`` and ``episodes_max``, the fewest and most episodes a run was scored on; and
        ``steps``, the common training steps (``budget="steps"``; else nan).
    """
    out = {}
    used = equal_budget(runs, budget)
    steps = common_steps(runs) if budget == "steps" else {}
    for key, members in by_agent(runs).items():
        counts = [used(r) for r in members]
        scores = np.array([run_score(r, n) for r, n in zip(members, counts)])
        low, high = bootstrap_ci(scores, confidence=confidence, seed=seed)
        out[key] = {
            "runs": len(scores),
            "mean": float(scores.mean()),
            "std": float(scores.std(ddof=1)) if len(scores) > 1 else float("nan"),
            "ci_low": low,
            "ci_high": high,
            "episodes": min(counts),
            "episodes_max": max(counts),
            "steps": float(steps[key[0]]) if key[0] in steps else float("nan"),
        }
    return out


def format_table(runs: Sequence[RunRecords], budget: str = "episodes") -> str:
    """Table II as text: each run's score, then per agent mean ± std, the 95 % bootstrap interval of the
    mean, and the paper's mean ± std. ``budget``: see :func:`equal_budget`."""
    used = equal_budget(runs, budget)
    if budget == "steps":
        per_env = "; ".join(f"{env}: S = {s:,}" for env, s in common_steps(runs).items())
        over = f"the episodes that ended within the first S training steps)   [{per_env}]"
    else:
        over = "the first N episodes)"
    lines = [f"run                                   episodes   mean test return (over {over}"]
    for r in runs:
        if r.episodes:
            n = used(r)
            lines.append(
                f"{r.config.env:12s} {r.config.agent:14s} seed {r.config.seed:<4d} {r.episodes:8d}   "
                f"{run_score(r, n):10.2f}   (N = {n})"
            )
    lines.append("")
    lines.append("environment  agent           runs  N episodes ours (mean ± std)    95 % CI of the mean    paper")
    for (env, agent), s in table(runs, budget=budget).items():
        lines.append(
            f"{env:12s} {agent:14s} {s['runs']:4d}  {_episodes_text(s):>8s}   "
            f"{s['mean']:8.1f} ± {_std_text(s):<8s}  {_ci_text(s):<21s}  {_paper_text(env, agent)}"
        )
    lines.append(f"({_CI_NOTE})")
    return "\n".join(lines)


_CI_NOTE = (
    "95 % CI: percentile bootstrap of the mean of the run scores, 10,000 resamples; with as few "
    "as 5 runs a percentile bootstrap covers nearer 85 % than 95 %"
)


def _std_text(s: dict[str, float]) -> str:
    return "n/a" if np.isnan(s["std"]) else f"{s['std']:.1f}"


def _ci_text(s: dict[str, float]) -> str:
    return "n/a" if np.isnan(s["ci_low"]) else f"[{s['ci_low']:.1f}, {s['ci_high']:.1f}]"


def _episodes_text(s: dict[str, float]) -> str:
    return f"{s['episodes']}" if s["episodes"] == s["episodes_max"] else f"{s['episodes']}-{s['episodes_max']}"


def _paper_text(env: str, agent: str) -> str:
    paper = PAPER_TABLE_II.get(env, {}).get(agent)
    return f"{paper[0]:.1f} ± {paper[1]:.1f}" if paper else "–"


def _md_row(cells: Sequence[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def markdown_table(runs: Sequence[RunRecords], budget: str = "episodes") -> str:
    """Table II as Markdown (display it with ``IPython.display.Markdown``): the numbers of
    :func:`format_table`, rounded alike, the per-agent summary first.

    One row per (environment, agent): runs, the episodes N each run is scored on, our mean ± std, the 95 %
    bootstrap interval of the mean and the paper's mean ± std. Then each run's score (two decimals), one row
    per seed and one column per agent; a cell adds "N = n of m" where the run is scored on n of its m
    episodes. An environment column, and one table of run scores per environment, appear only for runs of
    several environments. ``budget``: see :func:`equal_budget`.
    """
    used = equal_budget(runs, budget)
    stats = table(runs, budget=budget)
    if not stats:
        return "No run has an episode yet."
    envs = list(dict.fromkeys(env for env, _ in stats))
    several = len(envs) > 1
    head = ["agent", "runs", "N episodes", "ours: mean ± std", "95 % CI of the mean", "paper: mean ± std"]
    align = ["---", "---:", "---:", "---:", "---:", "---:"]
    rows = [_md_row((["environment"] if several else []) + head), _md_row((["---"] if several else []) + align)]
    for (env, agent), s in stats.items():
        cells = [
            AGENT_LABELS.get(agent, agent),
            f"{s['runs']}",
            _episodes_text(s),
            f"{s['mean']:.1f} ± {_std_text(s)}",
            _ci_text(s),
            _paper_text(env, agent),
        ]
        rows.append(_md_row(([ENV_TITLES.get(env, env)] if several else []) + cells))
    parts = ["\n".join(rows)]
    groups = by_agent(runs)
    for env in envs:
        agents = [agent for e, agent in groups if e == env]
        scores: dict[tuple[int, str], list[str]] = defaultdict(list)
        for agent in agents:
            for r in groups[(env, agent)]:
                n = used(r)
                note = "" if n == r.episodes else f" (N = {n} of {r.episodes})"
                scores[(r.config.seed, agent)].append(f"{run_score(r, n):.2f}{note}")
        seeds = sorted({seed for seed, _ in scores})
        runs_rows = [
            _md_row(["seed"] + [AGENT_LABELS.get(a, a) for a in agents]),
            _md_row(["---:"] * (len(agents) + 1)),
        ]
        runs_rows += [
            _md_row([str(seed)] + ["; ".join(scores.get((seed, a), ["–"])) for a in agents]) for seed in seeds
        ]
        title = f"**{ENV_TITLES.get(env, env)}: each run's score**" if several else "**Each run's score**"
        parts.append(title + "\n\n" + "\n".join(runs_rows))
    if budget == "steps":
        per_env = "; ".join(f"{ENV_TITLES.get(env, env)}: S = {steps:,}" for env, steps in common_steps(runs).items())
        over = f"the episodes that ended within the first S training steps ({per_env})"
    else:
        over = "the first N episodes"
    parts.append(f"A run's score is its mean test return over {over}. {_CI_NOTE}.")
    return "\n\n".join(parts)


def curves(
    runs: Sequence[RunRecords], smoothing: float = 0.01
) -> dict[tuple[str, str], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """Learning curves as in Fig. 3: smoothed test returns, averaged over runs.

    Each run's test returns are smoothed with the paper's ``r̃_t = 0.99 r̃_{t−1} + 0.01 r_t``, ``r̃_0 = 0``
    (:func:`smooth`, ``smoothing`` = α); then, per episode, the mean over runs and a band of **mean ± one
    standard deviation across runs** (ddof = 1). The band shows how much runs differ from each other, not
    the uncertainty of the mean (that would be narrower by √runs). Runs of unequal length (some still
    training) are cut to their common prefix, so every point averages the same runs.

    Returns
    -------
    dict
        ``(env, agent)`` → ``(episodes, mean, low, high)``; ``episodes`` counts from 1. With a single run
        the band is empty (``low = high = mean``).
    """
    out = {}
    for key, members in by_agent(runs).items():
        n = min(r.episodes for r in members)
        smoothed = np.array([smooth(r.records["test_return"][:n], alpha=smoothing) for r in members])
        mean = smoothed.mean(axis=0)
        std = smoothed.std(axis=0, ddof=1) if len(members) > 1 else np.zeros(n)
        out[key] = (np.arange(1, n + 1), mean, mean - std, mean + std)
    return out


def format_curve_points(runs: Sequence[RunRecords], episodes: Sequence[int] | None = None) -> str:
    """Each agent's mean smoothed test return (:func:`curves`) at ``episodes`` that its curve reaches and
    at its end, one line per (environment, agent); default a quarter, half and the whole of each curve.
    Chapters 16 and 17 print it under Fig. 3."""
    lines = []
    for (env, agent), at in _curve_points(runs, episodes).items():
        label = AGENT_LABELS.get(agent, agent)
        lines.append(f"{label:18s} mean smoothed test return " + ", ".join(f"at {e}: {v:7.1f}" for e, v in at.items()))
    return "\n".join(lines)


def _curve_points(
    runs: Sequence[RunRecords], episodes: Sequence[int] | None
) -> dict[tuple[str, str], dict[int, float]]:
    """Per (environment, agent), episode → mean smoothed test return, at the episodes of
    :func:`format_curve_points`."""
    out = {}
    for key, (_, mean, _, _) in curves(runs).items():
        n = len(mean)
        wanted = [max(1, n // 4), max(1, n // 2)] if episodes is None else list(episodes)
        out[key] = {e: float(mean[e - 1]) for e in sorted({e for e in wanted if 1 <= e <= n} | {n})}
    return out


def markdown_curve_points(runs: Sequence[RunRecords], episodes: Sequence[int] | None = None) -> str:
    """:func:`format_curve_points` as a Markdown table, rounded alike: one row per (environment, agent), one
    column per episode that some curve is read at ("–" where an agent's curve is not: it ends before, or the
    column is another curve's end), then a line saying what the numbers are. An environment column appears only for runs of several environments."""
    points = _curve_points(runs, episodes)
    if not points:
        return "No run has an episode yet."
    columns = sorted({e for at in points.values() for e in at})
    several = len({env for env, _ in points}) > 1
    rows = [
        _md_row((["environment"] if several else []) + ["agent"] + [f"episode {e}" for e in columns]),
        _md_row((["---"] if several else []) + ["---"] + ["---:"] * len(columns)),
    ]
    for (env, agent), at in points.items():
        cells = [f"{at[e]:.1f}" if e in at else "–" for e in columns]
        rows.append(_md_row(([ENV_TITLES.get(env, env)] if several else []) + [AGENT_LABELS.get(agent, agent)] + cells))
    return "\n".join(rows) + "\n\nEach agent's mean smoothed test return (its learning curve) at these episodes."


def instability(returns: Sequence[float] | np.ndarray, fraction: float = 0.5, detrend: bool = False) -> float:
    """How much a run's test return swings once learning has settled: the standard deviation (ddof = 1)
    of its test returns over the last ``fraction`` of its episodes. Smaller = more stable.

    Why this measure: the paper's Half Cheetah claim (Fig. 3c) is that the baseline "did not reach stable
    policy" while the motivated agents "were more stable". The test episodes are noise-free, so the
    episode-to-episode spread of their return is the policy changing (or being fragile), not exploration
    noise. The first half of training is left out because there every agent's return moves a lot as it
    learns; what the paper calls stability is the second half. It is measured per run, so the runs of an
    agent give a sample that can be tested like the Table II scores.

    Caveats, said in the book: an agent whose return is still climbing steadily in the second half gets
    a larger value for that trend (``detrend=True`` takes the residuals of a least-squares line instead),
    and the value scales with the return, so an agent with higher returns may swing more in absolute terms.

    Parameters
    ----------
    returns
        One run's test returns, episode by episode.
    fraction
        Share of the episodes, counted from the end, that is measured (0.5: the last half).
    detrend
        Subtract the least-squares line through the measured episodes first.
    """
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"fraction must be in (0, 1], got {fraction}")
    r = np.asarray(returns, dtype=float)
    tail = r[int(len(r) * (1.0 - fraction)) :]
    needed = 3 if detrend else 2
    if len(tail) < needed:
        raise ValueError(
            f"instability needs at least {needed} episodes in the measured part, got {len(tail)} of {len(r)} episodes"
        )
    if detrend:
        x = np.arange(len(tail), dtype=float)
        slope, intercept = np.polyfit(x, tail, 1)
        return float(np.std(tail - (slope * x + intercept), ddof=2))  # two parameters fitted
    return float(np.std(tail, ddof=1))


def intrinsic_per_step(run: RunRecords, episodes: int | None = None) -> float:
    """A run's intrinsic reward per training step over its first ``episodes`` episodes (all by default):
    what its motivation paid on average, comparable across episode lengths. Introduced in chapter 14."""
    n = run.episodes if episodes is None else episodes
    steps = float(np.sum(run.records["train_length"][:n]))
    if steps == 0:
        raise ValueError(f"intrinsic_per_step: {_label(run)} has no training step in its first {n} episodes")
    return float(np.sum(run.records["intrinsic_return"][:n])) / steps
