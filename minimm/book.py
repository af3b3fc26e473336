"""What only the book's chapters need: fast mode, the committed results folder, the "Key findings" box,
and the opening of a chapter's animation section.

Fast mode is one environment variable, ``MINIMM_FAST=1``, that shrinks every training budget in the book.
The test command sets it so that every chapter executes in minutes; without it chapters use the budgets
they state. Chapters call :func:`budget` rather than reading the variable themselves, so the switch has
one meaning everywhere.

The library below never imports this module: it is the chapters' glue, standing on top of every layer.
"""

from __future__ import annotations

import hashlib
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence, TypeVar

import numpy as np

from minimm.analysis.ablations import AblationResult, ablation_sentence, compare_ablation
from minimm.analysis.claims import claims, verdict_in_words
from minimm.analysis.endpoints import (
    EXPLORATORY_SEEDS,
    TIME_LIMITS,
    compare_final_share,
    compare_first_success,
    ends_at_least,
    run_life,
)
from minimm.analysis.scores import run_score, table
from minimm.analysis.statistics import (
    bootstrap_ci,
    detectable_difference,
    holm,
    welch_against_summary,
    welch_t_test,
)
from minimm.analysis.verdicts import INCONCLUSIVE, claim_verdict, comparison_verdict, intersection_union, p_text
from minimm.config import ENV_NAMES, identity_differences
from minimm.kinds import AGENT_LABELS, MOTIVATED_KINDS
from minimm.paper.facts import ENV_TITLES, PAPER_RUNS, PAPER_TABLE_II
from minimm.presets import preset
from minimm.run.records import RunRecords, load_experiment, load_run
from minimm.visual.animation import AnimationData, describe_run, frame_strip, load_animation_data, show

T = TypeVar("T")

FAST_ENV = "MINIMM_FAST"
#: Environments whose return level is not tested against the paper's, and why (the Key findings say so instead):
#: Half Cheetah runs another package's port of the robot, whose dynamics have not been compared with the paper's.
LEVEL_NOT_COMPARED: dict[str, str] = {
    "halfcheetah": "not tested against the paper's: its returns come from pybullet-gym's Half Cheetah and ours "
    "from pybullet-envs-gymnasium's, two ports whose dynamics have not been compared (chapter 17, section 17.1), "
    "so only the ordering of the agents is set beside the paper's",
}


def fast_mode() -> bool:
    """Whether ``MINIMM_FAST`` is set to a true value (1, true, yes)."""
    return os.environ.get(FAST_ENV, "").strip().lower() in {"1", "true", "yes"}


def budget(full: T, fast: T) -> T:
    """``fast`` in fast mode, else ``full`` (e.g. ``episodes = budget(full=300, fast=5)``)."""
    return fast if fast_mode() else full


def book_results(name: str) -> Path:
    """The book's committed results folder ``book/results/NAME`` (e.g. ``"mountaincar"``, or
    ``"ablations"``): relative to the working directory when a chapter runs inside ``book/`` (the book's
    build, nbval), else in the checkout this minimm is installed from. Introduced in chapter 12."""
    here = Path("results") / name
    return here if here.is_dir() else Path(__file__).resolve().parents[1] / "book" / "results" / name


def key_findings(runs: Sequence[RunRecords], paper_episodes: int | dict[str, int], notes: Sequence[str] = ()) -> str:
    """The "Key findings" box of a replication chapter, as MyST Markdown (display it with
    ``IPython.display.Markdown``): what budget the runs reach, each claim's verdict in words
    (:func:`~minimm.analysis.claims.verdict_in_words`), where the paper's Table II means fall against our 95 %
    intervals (except in the environments of :data:`LEVEL_NOT_COMPARED`, where it says why not), and any
    ``notes`` (one sentence each). Computed from the runs, so it is right for a partial grid too.
    ``paper_episodes``: the paper's episodes per run, one number or one per environment. Introduced in
    chapter 14."""
    present = [r for r in runs if r.episodes]
    if not present:
        raise ValueError("key_findings: no run has an episode yet")
    envs = sorted({r.config.env for r in present}, key=ENV_NAMES.index)
    stats = table(present)
    found = claims(present)
    lines = [":::{admonition} Key findings", ":class: important", ""]
    for env in envs:
        episodes = paper_episodes[env] if isinstance(paper_episodes, dict) else paper_episodes
        cells = {agent: s for (e, agent), s in stats.items() if e == env}
        n = min(s["episodes"] for s in cells.values())
        counts = ", ".join(f"{AGENT_LABELS.get(a, a)} {s['runs']}" for a, s in cells.items())
        complete = "every run complete" if n >= episodes else f"the first {n:,} of the paper's {episodes:,} episodes"
        lines.append(f"- **Budget** ({ENV_TITLES[env]}): runs per agent: {counts}; {complete}.")
        for claim in found:
            if claim.environment == env:
                lines.append(f"- **{claim.name[0].upper() + claim.name[1:]}.** {verdict_in_words(claim, episodes)}")
        if env in LEVEL_NOT_COMPARED:
            lines.append(f"- **Level** ({ENV_TITLES[env]}): {LEVEL_NOT_COMPARED[env]}.")
            continue
        level = []
        for agent, s in cells.items():
            paper = PAPER_TABLE_II.get(env, {}).get(agent)
            if paper is None or math.isnan(s["ci_low"]):
                continue
            where = "below" if paper[0] < s["ci_low"] else "above" if paper[0] > s["ci_high"] else "inside"
            ours = [run_score(r, int(n)) for r in present if r.config.env == env and r.config.agent == agent]
            p = welch_against_summary(ours, paper[0], paper[1], PAPER_RUNS[env])
            level.append(
                f"{AGENT_LABELS.get(agent, agent)} {s['mean']:.1f} [{s['ci_low']:.1f}, {s['ci_high']:.1f}], "
                f"paper {paper[0]:.1f}, {where} our interval (Welch {p_text(p)})"
            )
        if level:
            lines.append(
                f"- **Level** ({ENV_TITLES[env]}). Our mean score with its 95 % interval, beside the paper's "
                "mean, and Welch's two-sided test of equal means from the paper's summary (its mean, standard "
                "deviation and number of runs, a sample of its own): " + "; ".join(level) + "."
            )
    lines += [f"- {note}" for note in notes]
    lines.append(":::")
    return "\n".join(lines)


def _count(n: int, of: int) -> str:
    return f"{'every one' if n == of and of > 2 else n} of {of}"


def _seeds(runs: Sequence[RunRecords]) -> str:
    seeds = sorted(r.config.seed for r in runs)
    return f"seeds {seeds[0]}–{seeds[-1]}" if seeds == list(range(seeds[0], seeds[-1] + 1)) else f"{len(seeds)} seeds"


def _endpoint_sentence(
    by: dict[str, list[RunRecords]], motivated: Sequence[str], alpha: float, words: bool = True
) -> str:
    """The counts, the differences of the shares, both tests, and (``words``) the two verdicts on these runs."""
    base = by["baseline"]
    tests = {k: compare_first_success(by[k], base) for k in motivated}
    ever = ", ".join(f"{AGENT_LABELS[k]} {_count(t.succeeded[0], t.runs[0])}" for k, t in tests.items())
    shares = ", ".join(
        f"{100 * t.share_difference:+.0f} [{100 * t.share_interval[0]:+.0f}, {100 * t.share_interval[1]:+.0f}]"
        for t in tests.values()
    )
    sentence = (
        f"{ever}, against baseline {_count(tests[motivated[0]].succeeded[1], len(base))} (the shares' differences "
        f"{shares} percentage points, 95 % Newcombe intervals; Fisher's one-sided p "
        + ", ".join(f"{t.share_p:.2g}" for t in tests.values())
        + "; sooner, log-rank p "
        + ", ".join(p_text(t.logrank_p).removeprefix("p ").removeprefix("= ") for t in tests.values())
        + ")"
    )
    if not words:
        return sentence
    share_p, logrank_p = [t.share_p for t in tests.values()], [t.logrank_p for t in tests.values()]
    often = claim_verdict(share_p, list(holm([t.share_p_reverse for t in tests.values()])), alpha)
    sooner = claim_verdict(logrank_p, list(holm([t.logrank_p_reverse for t in tests.values()])), alpha)
    return (
        sentence + f'. "Every motivated agent more often": *{often}* (intersection–union, '
        f'{p_text(intersection_union(share_p, alpha)[1])}); "every motivated agent sooner": *{sooner}* '
        f"({p_text(intersection_union(logrank_p, alpha)[1])})"
    )


def endpoint_findings(
    runs: Sequence[RunRecords], alpha: float = 0.05, exploratory: dict[str, int] | None = None
) -> list[str]:
    """The exploration endpoint in sentences, one per environment with a goal (Mountain Car: the goal;
    Lunar Lander: a landing, a test return of 200 or more), each motivated agent against the baseline: how
    many runs ever succeed (the difference of the shares with Newcombe's interval, Fisher's exact test), how
    soon (the log-rank test), both one-sided and each way; "every motivated agent more often" and "sooner"
    by the intersection–union test (:func:`~minimm.analysis.verdicts.claim_verdict`, the reverse tests
    Holm-adjusted). On Lunar Lander also how many runs end at or above 200 (Fisher each way).

    The endpoint and its tests were fixed after some runs were seen (``exploratory``: per environment, the
    seeds below it; default :data:`~minimm.analysis.endpoints.EXPLORATORY_SEEDS`, ``{}`` for none). The words come from the
    later seeds alone, the confirmatory test; all runs are given after it as exploratory numbers, and where
    every run is exploratory the sentence says the endpoint decides nothing on them. Introduced in chapter 18.
    """
    seen = EXPLORATORY_SEEDS if exploratory is None else exploratory
    groups: dict[str, dict[str, list[RunRecords]]] = {}
    for r in runs:
        if r.episodes and r.config.env in TIME_LIMITS:
            groups.setdefault(r.config.env, {}).setdefault(r.config.agent, []).append(r)
    found = []
    for env in sorted(groups, key=ENV_NAMES.index):
        by = groups[env]
        motivated = [k for k in MOTIVATED_KINDS if k in by]
        if "baseline" not in by or not motivated:
            continue
        what = "reach the goal in a test episode" if env == "mountaincar" else "land (a test return of 200 or more)"
        first = seen.get(env, 0)
        fresh = {k: [r for r in v if r.config.seed >= first] for k, v in by.items()}
        head = f"**Exploration endpoint** ({ENV_TITLES[env]}): runs that ever {what}"
        if not first:
            sentence = f"{head}: {_endpoint_sentence(by, motivated, alpha)}."
        elif all(len(fresh[k]) >= 2 for k in ["baseline", *motivated]):
            sentence = (
                f"{head}, tested on the seeds after those seen before its tests were fixed "
                f"({_seeds(fresh['baseline'])}): {_endpoint_sentence(fresh, motivated, alpha)}. All runs, "
                f"{_seeds(by['baseline'])}, the exploratory seeds below {first} included: "
                f"{_endpoint_sentence(by, motivated, alpha, words=False)}."
            )
        else:
            sentence = (
                f"{head} ({_seeds(by['baseline'])}, exploratory): "
                f"{_endpoint_sentence(by, motivated, alpha, words=False)}. As a test of the endpoint: "
                f"*{INCONCLUSIVE}*, every one of these runs having been seen before its tests were fixed."
            )
        found.append(sentence)
        if env == "lunarlander":
            base = by["baseline"]
            ends = {k: compare_final_share(by[k], base) for k in motivated}
            words = {k: comparison_verdict(e.p_value, e.p_reverse, alpha) for k, e in ends.items()}
            n_end = sum(ends_at_least(r) for r in base)
            found.append(
                f"**How the runs end** ({ENV_TITLES[env]}): runs whose last tenth averages 200 or more: "
                + ", ".join(f"{AGENT_LABELS[k]} {_count(e.ended[0], e.runs[0])}" for k, e in ends.items())
                + f", against baseline {_count(n_end, len(base))}; against the baseline, Fisher's one-sided "
                + "; ".join(
                    f"{AGENT_LABELS[k]} p = {e.p_value:.2g} (reverse {e.p_reverse:.2g}): *{words[k]}*"
                    for k, e in ends.items()
                )
                + "."
            )
    return found


def finished_runs(
    folder: str, kind: str | None = None, seeds: Sequence[int] | None = None
) -> tuple[list[RunRecords], int]:
    """The complete runs of the committed results folder ``book/results/FOLDER`` (none where it is absent),
    of agent ``kind`` and among ``seeds`` if given, and how many such runs are still training. Introduced in
    chapter 15."""
    path = book_results(folder)
    runs = load_experiment(path) if path.is_dir() else []
    runs = [r for r in runs if (kind is None or r.config.agent == kind) and (seeds is None or r.config.seed in seeds)]
    done = [r for r in runs if r.complete]
    return done, len(runs) - len(done)


#: Variant B's grid of gated runs (chapter 15, H1b): seeds 0-9 first, seeds 10-29 so that its claim rests on
#: thirty runs like the main grid's.
VARIANT_B_GRID = "mountaincar-hypotheses/h1b-variant-b"


def variant_b_seeds(folder: str = VARIANT_B_GRID, kind: str = "gated") -> range:
    """The seeds of variant B's grid that the book's variant-B sentences read: all thirty (0-29) once every
    run of seeds 10-29 is committed and complete, else the ten of seeds 0-9 (while any of 10-29 is training,
    the runs that finish first are a selected sample, so they are left out whole). Introduced in chapter 15."""
    more, training = finished_runs(folder, kind, range(10, 30))
    return range(30) if len(more) == 20 and not training else range(10)


@dataclass(frozen=True)
class HypothesisResult:
    """One hypothesis grid's runs of one agent against the main grid's runs of that agent and against the
    paper's mean (:func:`compare_hypothesis`). ``tested`` is False while the grid is absent or training, and
    then only ``label``, ``status``, ``sentence`` and ``verdict`` mean anything."""

    label: str
    tested: bool
    status: str  # "not trained", "N of M runs finished, verdict pending", or "" once tested
    sentence: str
    verdict: str
    runs: int = 0
    episodes: int = 0  # each of the grid's runs' episodes
    budget: int = 0  # the episodes both sides of the comparison with our runs have: equal budgets
    score: float = math.nan  # the grid's mean over its runs' own episodes, against the paper
    low: float = math.nan
    high: float = math.nan
    paper: float = math.nan
    paper_p: float = math.nan
    at_budget: float = math.nan  # the grid's mean over the first ``budget`` episodes
    against: float = math.nan  # our runs' mean over the first ``budget`` episodes
    against_runs: int = 0
    difference: float = math.nan
    p_value: float = math.nan
    detectable: float = math.nan
    never: int = 0
    closes: bool = False
    narrows: bool = False

    @property
    def lifts(self) -> bool:
        return self.closes or self.narrows


def compare_hypothesis(
    folder: str, kind: str, against: Sequence[RunRecords], label: str, seeds: Sequence[int] | None = None
) -> HypothesisResult:
    """The complete runs of ``folder`` (agent ``kind``, among ``seeds``) against ``against``, the main grid's
    runs of that agent, and against the paper's Mountain Car mean of ``kind``, in a sentence for chapter 15's
    section and a one-line verdict for its conclusion.

    The comparison with our runs is over the episodes both have (a 500-episode grid against our runs' first
    500, a 2,000-episode grid's first 1,000 against our 1,000), so that a grid's setting and its budget are
    never mixed in one difference; the comparison with the paper is over the grid's own episodes. The gap is
    *closed* where the paper's mean lies inside the grid's 95 % interval, and *narrowed* where the grid
    scores significantly above our runs (two-sided Welch at 0.05) without reaching it. While any run of the
    grid is training nothing is compared: the runs that finish first are those whose episodes got short, a
    selected sample. Introduced in chapter 15."""
    ours, training = finished_runs(folder, kind, seeds)
    if len(ours) < 2 or training:
        status = (
            f"{len(ours)} of {len(ours) + training} runs finished, verdict pending"
            if ours or training
            else f"not trained (no {kind} runs{'' if seeds is None else ' of these seeds'} in `book/results/{folder}`)"
        )
        return HypothesisResult(label, False, status, f"- {label}: {status}.", f"**{label}**: {status}.")
    episodes = min(r.episodes for r in ours)
    budget = min(episodes, *(r.episodes for r in against))
    full = np.array([run_score(r) for r in ours])
    a = np.array([run_score(r, budget) for r in ours])
    b = np.array([run_score(r, budget) for r in against])
    low, high = bootstrap_ci(full)
    two_sided = welch_t_test(a, b, "two-sided").p_value
    paper = PAPER_TABLE_II["mountaincar"][kind]
    if paper is None:
        raise ValueError(f"the paper's Mountain Car row has no {kind} agent")
    to_paper = welch_against_summary(full, paper[0], paper[1], PAPER_RUNS["mountaincar"])
    never = sum(run_life(r) == "never" for r in ours)
    closes = bool(low <= paper[0] <= high)
    gap, gain = paper[0] - b.mean(), a.mean() - b.mean()
    narrows = bool(not closes and gap > 0 and gain > 0 and two_sided < 0.05)
    where = "inside" if closes else "outside"
    same = "the same" if budget == episodes else "their first"
    sentence = (
        f"- {label}: {len(full)} runs of {episodes:,} episodes score {full.mean():.1f} ± {full.std(ddof=1):.1f} "
        f"[{low:.1f}, {high:.1f}]; the paper's {paper[0]} is {where} that interval (Welch p = {to_paper:.2g}). "
        f"Over {same} {budget:,} episodes they score {a.mean():.1f} against {b.mean():.1f} for the {len(b)} runs "
        f"they are compared with over those episodes (difference {gain:+.1f}, Welch p = {two_sided:.2g} two-sided, "
        f"detectable difference {detectable_difference(a, b):.0f}); {never} of its runs never succeed."
    )
    effect = (
        "could close the gap"
        if closes
        else f"narrows the gap by {gain:.1f} of its {gap:.1f} points ({gain / gap * 100:.0f} %) but does not close it"
        if narrows
        else "does not close the gap"
    )
    verdict = (
        f"**{label}**: {effect}: {full.mean():.1f} [{low:.1f}, {high:.1f}] over {len(full)} runs of {episodes:,} "
        f"episodes, the paper's {paper[0]} {where} that interval; against our runs over the same {budget:,} "
        f"episodes {gain:+.1f} (p = {two_sided:.2g})."
    )
    return HypothesisResult(
        label, True, "", sentence, verdict, len(full), episodes, budget, float(full.mean()), low, high, paper[0],
        to_paper, float(a.mean()), float(b.mean()), len(b), float(gain), two_sided,
        detectable_difference(a, b), never, closes, narrows,
    )  # fmt: skip


def ablation_results(
    preset_runs: Sequence[RunRecords], env: str, skip: Sequence[str] = (), only: Sequence[str] | None = None
) -> list[tuple[str, AblationResult]]:
    """``(NAME, result)`` per agent kind of every committed ablation of ``env``: each folder
    ``book/results/ablations/NAME/ENV`` whose runs are all complete (an unfinished grid is left out),
    in name order but those in ``skip`` (and only those in ``only``, if given), against the same kind's
    complete runs in ``preset_runs``, over the budget both reach
    (:func:`~minimm.analysis.ablations.compare_ablation`). Introduced in chapter 14."""
    preset_done = [r for r in preset_runs if r.complete]
    found = []
    root = book_results("ablations")
    for folder in sorted(p for p in root.glob(f"*/{env}") if p.is_dir()):
        name = folder.parent.name
        if name in skip or (only is not None and name not in only):
            continue
        runs = load_experiment(folder)
        if not runs or not all(r.complete for r in runs):
            continue
        for kind in sorted({r.config.agent for r in runs}, key=list(AGENT_LABELS).index):
            found.append((name, compare_ablation(preset_done, runs, kind)))
    return found


def ablation_findings(
    preset_runs: Sequence[RunRecords], env: str, skip: Sequence[str] = (), only: Sequence[str] | None = None
) -> list[str]:
    """One line per result of :func:`ablation_results` (:func:`~minimm.analysis.ablations.ablation_sentence`:
    the settings it changed, read from the runs, and the two-sided verdict). Introduced in chapter 14."""
    return [
        ablation_sentence(result, label=f"`{name}`, {AGENT_LABELS[result.agent]}")
        for name, result in ablation_results(preset_runs, env, skip, only)
    ]


def ablation_summary(results: Sequence[tuple[str, AblationResult]]) -> str:
    """:func:`ablation_results` in one clause each, for a synthesis: ``NAME`` (agent): the difference from
    the preset with its 95 % interval, the two-sided p and the word. Introduced in chapter 18."""
    return "; ".join(
        f"`{name}` ({AGENT_LABELS[r.agent]}) {r.difference:+.1f} [{r.interval[0]:.1f}, {r.interval[1]:.1f}], "
        f"{p_text(r.p_value)}, *{r.verdict}*"
        for name, r in results
    )


def show_committed_run(
    directory: Path | str, env: str, agent: str, seed: int, paper_episodes: int, dpi: float = 72
) -> AnimationData:
    """Load a committed snapshot run (``directory/<env>-<agent>-seed<seed>``), print
    :func:`~minimm.visual.animation.describe_run` and any setting in which the run differs from the
    environment's preset, and draw its early, middle and late frames
    (:func:`~minimm.visual.animation.frame_strip`); chapters 14–17 open their animations with it. Returns the
    run's :class:`~minimm.visual.animation.AnimationData` for the video (:func:`show_run_video`)."""
    import matplotlib.pyplot as plt  # here: a chapter that never draws a run need not load pyplot

    directory = Path(directory)
    data = load_animation_data(directory, agent, seed)
    run = load_run(directory / f"{env}-{agent}-seed{seed}.json")
    print(describe_run(data, run.records["test_return"], paper_episodes))
    # A snapshot run made before a change of the preset shows another agent than the grid's: say so.
    diff = identity_differences(run.config, preset(env, agent, seed=seed))
    if diff:
        print(
            "its settings differ from the preset the grid uses: "
            + ", ".join(f"{k} {a!r} (the preset: {b!r})" for k, (a, b) in diff.items())
        )
    frame_strip(data, dpi=dpi)
    plt.show()
    return data


def show_run_video(data: AnimationData, cache: Path | str | None = None) -> Any:
    """A whole snapshot run as a notebook video within 2 MB (:func:`~minimm.visual.animation.show`): every
    snapshot at 8 frames/s, or in fast mode about eight of them, small, to keep the encoding short.
    Chapters 14–17 end their animation sections with it.

    With ``cache`` (the run's committed results folder), the full-mode video is read from
    ``cache/RUN.video-KEY.mp4`` where one was made from the same files (``KEY``: a digest of the run's
    snapshots, its state set and the video's settings), and made and written there otherwise, so a
    chapter shows the whole run without encoding it on every execution (a minute on two cores). Fast mode
    neither reads nor writes it.
    """
    from IPython.display import HTML

    from minimm.visual.animation import embed_video, find_ffmpeg, video_html

    stride = budget(full=1, fast=max(1, len(data.snapshots) // 8))
    frames = range(0, len(data.snapshots), stride)
    fps, dpi = budget(full=8, fast=3), budget(full=64, fast=48)
    if cache is None or fast_mode():
        return show(data, fps=fps, dpi=dpi, frames=frames)
    folder = Path(cache)
    sources = [folder / f"{data.snapshots.run}.snapshots.npz", *sorted(folder.glob("stateset*.npz"))]
    digest = hashlib.sha256(f"fps={fps} dpi={dpi} frames={list(frames)}".encode())
    for source in sources:
        digest.update(source.name.encode())
        digest.update(source.read_bytes())
    video = folder / f"{data.snapshots.run}.video-{digest.hexdigest()[:16]}.mp4"
    if video.exists():
        return HTML(video_html(video.read_bytes()))
    if find_ffmpeg() is None:
        return frame_strip(data)
    made = embed_video(data, fps=fps, dpi=dpi, frames=frames)
    try:  # a read-only checkout shows the video without keeping it
        for old in folder.glob(f"{data.snapshots.run}.video-*.mp4"):
            old.unlink()  # made from other files or settings: never shown again
        video.write_bytes(made.mp4)
    except OSError:
        pass
    return HTML(made.html)
