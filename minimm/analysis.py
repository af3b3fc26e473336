"""From per-episode records to the paper's figures: Table II and the smoothed curves of Fig. 3."""

from __future__ import annotations

from collections import defaultdict
from typing import Sequence

import numpy as np

from minimm.config import AGENT_KINDS
from minimm.results import RunRecords

#: The paper's Table II (average cumulative reward per episode), mean ± std across runs.
PAPER_TABLE_II: dict[str, dict[str, tuple[float, float] | None]] = {
    "mountaincar": {"baseline": (56.4, 16.6), "forward_model": (64.4, 12.3), "meta_critic": (68.8, 11.5), "gated": (82.9, 6.2)},
    "lunarlander": {"baseline": (70.5, 50.8), "forward_model": (54.8, 63.8), "meta_critic": (79.5, 76.9), "gated": (130.8, 21.7)},
    "halfcheetah": {"baseline": (782.6, 174.2), "forward_model": (523.6, 133.3), "meta_critic": None, "gated": (485.3, 178.3)},
}


def smooth(values: Sequence[float] | np.ndarray, alpha: float = 0.01) -> np.ndarray:
    """The paper's smoothing ``r̃_t = (1 - α) r̃_{t-1} + α r_t`` with ``r̃_0 = 0`` (α = 0.01)."""
    out = np.empty(len(values))
    acc = 0.0
    for t, v in enumerate(values):
        acc = (1.0 - alpha) * acc + alpha * float(v)
        out[t] = acc
    return out


def run_score(run: RunRecords) -> float:
    """Table II value of one run: the mean test return over all its episodes."""
    if run.episodes == 0:
        raise ValueError(f"run {run.config.agent} seed {run.config.seed} has no episodes")
    return float(np.mean(run.records["test_return"]))


def table(runs: Sequence[RunRecords]) -> dict[tuple[str, str], dict[str, float]]:
    """Per (environment, agent): number of runs, mean and std (ddof=1) of the run scores, and the
    episodes per run (minimum over runs)."""
    groups: dict[tuple[str, str], list[RunRecords]] = defaultdict(list)
    for run in runs:
        if run.episodes:
            groups[(run.config.env, run.config.agent)].append(run)
    out = {}
    for key, members in groups.items():
        scores = np.array([run_score(r) for r in members])
        out[key] = {
            "runs": len(scores),
            "mean": float(scores.mean()),
            "std": float(scores.std(ddof=1)) if len(scores) > 1 else float("nan"),
            "episodes": min(r.episodes for r in members),
        }
    return out


def format_table(runs: Sequence[RunRecords]) -> str:
    """Table II as text: each run's score, then mean ± std per agent beside the paper's value."""
    lines = ["run                                   episodes   mean test return"]
    for r in runs:
        if r.episodes:
            lines.append(f"{r.config.env:12s} {r.config.agent:14s} seed {r.config.seed:<4d} {r.episodes:8d}   {run_score(r):10.2f}")
    lines.append("")
    lines.append("environment  agent           runs  episodes   ours (mean ± std)    paper")
    summary = table(runs)
    order = {k: i for i, k in enumerate(AGENT_KINDS)}
    for (env, agent), s in sorted(summary.items(), key=lambda kv: (kv[0][0], order[kv[0][1]])):
        paper = PAPER_TABLE_II.get(env, {}).get(agent)
        paper_text = f"{paper[0]:.1f} ± {paper[1]:.1f}" if paper else "–"
        std = "n/a" if np.isnan(s["std"]) else f"{s['std']:.1f}"
        lines.append(f"{env:12s} {agent:14s} {s['runs']:4d}  {s['episodes']:8d}   {s['mean']:8.1f} ± {std:<8s}  {paper_text}")
    return "\n".join(lines)
