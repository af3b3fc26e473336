"""Figures of the paper drawn from run records: the learning curves of Fig. 3, and Table II as a figure.

Nothing here chooses a matplotlib backend: :func:`plot_curves` draws on the Axes it is given (or pyplot's
current one, so it works inline in a notebook), and :func:`plot_experiment` builds its figure with
matplotlib's object API and renders it with the Agg canvas, so saving a PNG works on a machine without a
display and leaves pyplot's backend as it was.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

from minimm.analysis.scores import curves, equal_budget, run_score, smooth, table
from minimm.config import ENV_NAMES
from minimm.kinds import AGENT_KINDS, AGENT_LABELS
from minimm.paper.facts import ENV_TITLES, PAPER_TABLE_II
from minimm.run.records import RunRecords, load_experiment

if TYPE_CHECKING:
    from matplotlib.axes import Axes

#: One colour per agent, the same in every panel.
AGENT_COLORS: dict[str, str] = dict(zip(AGENT_KINDS, ("tab:blue", "tab:orange", "tab:green", "tab:red")))


def plot_curves(runs: Sequence[RunRecords], ax: Axes | None = None, smoothing: float = 0.01) -> Axes:
    """Fig. 3 for one environment: per agent the mean over runs of the smoothed test return, with a band
    of ± one standard deviation across runs (:func:`minimm.analysis.scores.curves`).

    Parameters
    ----------
    runs
        Runs of one environment (any agents); runs without episodes are ignored.
    ax
        Where to draw; default pyplot's current Axes.
    smoothing
        α of the paper's smoothing ``r̃_t = (1 − α) r̃_{t−1} + α r_t`` (0.01).

    Returns
    -------
    Axes
        ``ax``, with one line per agent (labelled with its Table I name and run count), a legend and the
        environment as title.

    Raises
    ------
    ValueError
        When the runs hold no episodes or come from more than one environment.
    """
    data = curves(runs, smoothing=smoothing)
    envs = sorted({env for env, _ in data})
    if not envs:
        raise ValueError("no run with episodes to plot")
    if len(envs) > 1:
        raise ValueError(
            f"plot_curves draws one environment, got runs of {', '.join(envs)}; "
            "use plot_experiment for one panel per environment"
        )
    if ax is None:
        import matplotlib.pyplot as plt  # only here: a caller that passes ax never touches pyplot

        ax = plt.gca()
    counts: dict[str, int] = {}
    for run in runs:
        if run.episodes:
            counts[run.config.agent] = counts.get(run.config.agent, 0) + 1
    for (env, agent), (episodes, mean, low, high) in data.items():
        color = AGENT_COLORS.get(agent)
        runs_text = f"{counts[agent]} run{'s' if counts[agent] > 1 else ''}"
        ax.plot(episodes, mean, color=color, label=f"{AGENT_LABELS.get(agent, agent)} ({runs_text})")
        ax.fill_between(episodes, low, high, color=color, alpha=0.2, linewidth=0)
    ax.set_title(ENV_TITLES.get(envs[0], envs[0]))
    ax.set_xlabel("episode")
    ax.set_ylabel("smoothed test return")
    ax.legend(loc="best", fontsize="small")
    ax.grid(alpha=0.3)
    return ax


def plot_each_run(
    runs: Sequence[RunRecords],
    axes: Sequence[Axes],
    agents: Sequence[str] = AGENT_KINDS,
    mark_episode: int | None = None,
    target: float | None = None,
    smoothing: float = 0.01,
) -> None:
    """Fig. 3 run by run: one panel per agent of ``agents`` (in that order, on ``axes``), each of its runs'
    test returns smoothed as :func:`plot_curves` smooths them, so that runs that split into groups show.

    ``mark_episode`` draws a dotted line there (e.g. the common prefix that the table uses), ``target`` a
    dashed one at that return (e.g. Lunar Lander's 200 for a solved episode). Axis labels are left to the
    caller, whose layout decides where they go.
    """
    for ax, agent in zip(axes, agents):
        for run in runs:
            if run.config.agent == agent and run.episodes:
                ax.plot(
                    np.arange(1, run.episodes + 1),
                    smooth(run.records["test_return"], alpha=smoothing),
                    color=AGENT_COLORS.get(agent),
                    lw=0.8,
                    alpha=0.7,
                )
        if mark_episode is not None:
            ax.axvline(mark_episode, color="k", lw=0.6, ls=":")
        if target is not None:
            ax.axhline(target, color="k", lw=0.6, ls="--")
        ax.set_title(f"{AGENT_LABELS.get(agent, agent)}: each run", fontsize=9)
        ax.grid(alpha=0.3)


def plot_scores(runs: Sequence[RunRecords], ax: Axes | None = None, budget: str = "episodes") -> Axes:
    """Table II for one environment as a figure: per agent each run's score (dots), our mean with its
    95 % bootstrap interval (:func:`minimm.analysis.scores.table`) and, beside it, the paper's mean ± std.
    ``budget``: what the runs are scored on (:func:`minimm.analysis.scores.equal_budget`)."""
    import matplotlib.pyplot as plt

    stats = table(runs, budget=budget)
    if len({env for env, _ in stats}) != 1:
        raise ValueError(f"plot_scores draws one environment; these runs hold {sorted({e for e, _ in stats})}")
    env = next(iter(stats))[0]
    used = equal_budget(runs, budget)
    ax = ax if ax is not None else plt.gca()
    kinds = [agent for _, agent in stats]
    for k, kind in enumerate(kinds):
        scores = np.array([run_score(r, used(r)) for r in runs if r.config.agent == kind and r.episodes])
        s, color = stats[(env, kind)], AGENT_COLORS.get(kind)
        ax.scatter(
            k - 0.15 + np.linspace(-0.07, 0.07, len(scores)),
            scores,
            s=14,
            color=color,
            alpha=0.5,
            label="ours: one run" if k == 0 else None,
        )
        if np.isnan(s["ci_low"]):
            ax.plot(k - 0.15, s["mean"], "o", color=color)
        else:
            ax.errorbar(
                k - 0.15,
                s["mean"],
                yerr=[[s["mean"] - s["ci_low"]], [s["ci_high"] - s["mean"]]],
                fmt="o",
                color=color,
                capsize=4,
                label="ours: mean, 95 % bootstrap CI" if k == 0 else None,
            )
        paper = PAPER_TABLE_II.get(env, {}).get(kind)
        if paper is not None:
            ax.errorbar(
                k + 0.2,
                paper[0],
                yerr=paper[1],
                fmt="s",
                color="k",
                mfc="white",
                capsize=4,
                label="paper: mean ± std" if k == 0 else None,
            )
    ax.set_xticks(range(len(kinds)), [AGENT_LABELS.get(k, k) for k in kinds])
    first = stats[(env, kinds[0])]
    if budget == "steps":
        ax.set_ylabel(f"score: mean test return, episodes\nwithin the first {int(first['steps']):,} training steps")
    else:
        ax.set_ylabel(f"score: mean test return, episodes 1–{first['episodes']}")
    ax.set_title(f"Table II, {ENV_TITLES.get(env, env)}: ours beside the paper's")
    ax.axhline(0, color="k", lw=0.5)
    ax.grid(alpha=0.3, axis="y")
    return ax


def plot_experiment(directory: Path | str, out_path: Path | str, smoothing: float = 0.01, dpi: int = 120) -> Path:
    """Write a PNG of Fig. 3 for the runs in ``directory``: one panel per environment found, side by side.

    Parameters
    ----------
    directory
        An experiment directory (:func:`minimm.run.records.load_experiment`).
    out_path
        The image file to write (its parent folders are made); the format follows the suffix.
    smoothing, dpi
        α of the paper's smoothing, and the resolution.

    Returns
    -------
    Path
        ``out_path``.

    Raises
    ------
    minimm.errors.ResultsError
        For a missing directory or an unreadable run file.
    ValueError
        When the directory holds no run with episodes.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    runs = [r for r in load_experiment(directory) if r.episodes]
    if not runs:
        raise ValueError(f"{directory}: no run with episodes to plot")
    envs = sorted({r.config.env for r in runs}, key=lambda e: ENV_NAMES.index(e) if e in ENV_NAMES else len(ENV_NAMES))
    fig = Figure(figsize=(5.5 * len(envs), 4.2), layout="constrained")
    FigureCanvasAgg(fig)  # render with Agg without switching pyplot's backend
    axes: Any = fig.subplots(1, len(envs), squeeze=False)[0]
    for ax, env in zip(axes, envs):
        plot_curves([r for r in runs if r.config.env == env], ax=ax, smoothing=smoothing)
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    return out


def plot_ablation(
    runs: Sequence[RunRecords],
    ablation: Sequence[RunRecords],
    axes: Sequence[Axes],
    kinds: Sequence[str] = ("meta_critic", "gated"),
    label: str = "replication",
    ablation_label: str = "ablation",
) -> None:
    """Two versions of the same agents side by side (chapters 14 and 16): on ``axes[0]`` each kind's mean
    smoothed test return, on ``axes[1]`` its mean intrinsic reward per training step (smoothed, log axis of
    episodes), solid for ``runs``, dashed for ``ablation``, each over the episodes all its runs have."""
    for kind in kinds:
        for group, style, name in ((runs, "-", label), (ablation, "--", ablation_label)):
            members = [r for r in group if r.config.agent == kind]
            if not members:
                continue
            n = min(r.episodes for r in members)
            episodes = np.arange(1, n + 1)
            curve = np.mean([smooth(r.records["test_return"][:n]) for r in members], axis=0)
            per_step = np.mean(
                [
                    np.asarray(r.records["intrinsic_return"][:n]) / np.asarray(r.records["train_length"][:n])
                    for r in members
                ],
                axis=0,
            )
            color = AGENT_COLORS.get(kind)
            axes[0].plot(episodes, curve, style, color=color, label=f"{AGENT_LABELS.get(kind, kind)}, {name}")
            axes[1].plot(episodes, smooth(per_step, 0.05), style, color=color)
    axes[0].set(xlabel="episode", ylabel="smoothed test return (mean over runs)", title="learning curves")
    axes[1].set(
        xlabel="episode", ylabel="intrinsic reward per step (smoothed)", title="what the signal paid", xscale="log"
    )
    if axes[0].lines:
        axes[0].legend(fontsize=8)
