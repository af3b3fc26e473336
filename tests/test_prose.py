"""The results chapters and the README say what was found: no conditional or "so far" prose on a finished
grid, and no verdict word outside the three (supported, opposite (significant), inconclusive).

A chapter may keep such phrases only while a grid it reads is genuinely partial: the test reads that
grid's records and lifts the exemption the day every run is complete.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from minimm.paper.facts import PAPER_EPISODES
from minimm.run.records import load_experiment

ROOT = Path(__file__).resolve().parents[1]
BOOK = ROOT / "book"

#: Phrases that hedge on a grid's state or use a verdict word of old: "If the printout shows…" (the
#: chapter should say what it shows), "If the grid is partial…", "so far", "contradicted" (a wrong sign at
#: p = 1 is not a contradiction), "not borne out", and a grid's state told as a plan: "in a partial grid",
#: "once the grid is finished", "until the grid is complete".
FORBIDDEN = ("if the printout", "if the grid", "so far", "contradict", "borne out", "partial grid", "once the grid",
             "until the grid")

#: The pages that state results, each with the results folders it reads.
PAGES = {
    "08_mountaincar.py": ("mountaincar",),
    "08b_mountaincar_gap.py": ("mountaincar", "mountaincar-hypotheses"),
    "09_lunarlander.py": ("lunarlander",),
    "10_halfcheetah.py": ("halfcheetah",),
    "12_conclusions.py": ("mountaincar", "lunarlander", "halfcheetah"),
    "../README.md": ("mountaincar", "lunarlander", "halfcheetah"),
}

#: Pages allowed the phrases while one of their grids is partial (Half Cheetah: 1,500 of 6,000 episodes).
MAY_HEDGE = {"10_halfcheetah.py": ("halfcheetah",)}

#: Pages that may call a grid they read "a partial grid" while it is one, every other phrase still forbidden
#: there (chapter 12 says so of Half Cheetah's).
MAY_NAME_PARTIAL = {"12_conclusions.py": ("halfcheetah",)}


def partial(folder: str) -> bool:
    """Whether a committed results folder has a run short of the paper's episodes for its environment."""
    runs = load_experiment(BOOK / "results" / folder)
    return not runs or any(r.episodes < PAPER_EPISODES[r.config.env] for r in runs)


def hits(text: str, allowed: tuple[str, ...] = ()) -> list[str]:
    found = []
    for n, line in enumerate(text.splitlines(), 1):
        for phrase in (p for p in FORBIDDEN if p not in allowed):
            if phrase in line.lower():
                found.append(f"line {n}: {phrase!r} in {line.strip()[:100]}")
    return found


@pytest.mark.parametrize("page", sorted(PAGES))
def test_results_pages_say_what_was_found(page):
    text = (BOOK / page).read_text()
    exempt = any(partial(folder) for folder in MAY_HEDGE.get(page, ()))
    if exempt:
        pytest.skip(f"{page} reads a grid still training: {MAY_HEDGE[page]}")
    allowed = ("partial grid",) if any(partial(folder) for folder in MAY_NAME_PARTIAL.get(page, ())) else ()
    found = hits(text, allowed)
    assert not found, f"{page} hedges on a finished grid or uses an old verdict word:\n" + "\n".join(found)


def test_the_exemption_is_for_a_partial_grid_only():
    # Half Cheetah is partial as committed; the day it is complete, its chapter loses the exemption.
    assert partial("halfcheetah")
    assert not partial("mountaincar") and not partial("lunarlander")
    assert hits("the runs so far") and hits("If the printout shows it") and not hits("the sofa")
    assert hits("in a partial grid") and hits("Once the grid is finished") and hits("until the grid is complete")
    assert not hits("a partial grid", allowed=("partial grid",)) and hits("so far", allowed=("partial grid",))


def test_a_list_of_seeds_never_prints_like_a_count():
    # "crash loops [4] of 5 runs": a seed list formatted where a number belongs
    for page in ("08_mountaincar.py", "09_lunarlander.py", "10_halfcheetah.py", "12_conclusions.py"):
        assert not re.search(r"\{[a-z_]*seeds\} of", (BOOK / page).read_text()), page


def test_the_readmes_findings_are_the_records():
    """The README's findings, recomputed from the committed records: its prose cannot drift from them."""
    from minimm.analysis.claims import claims
    from minimm.analysis.endpoints import EXPLORATORY_SEEDS, compare_final_share, compare_first_success, run_life
    from minimm.analysis.scores import instability, run_score
    from minimm.analysis.statistics import bootstrap_ci, welch_against_summary, welch_t_test
    from minimm.analysis.verdicts import p_text
    from minimm.paper.facts import PAPER_RUNS, PAPER_TABLE_II

    text = " ".join((ROOT / "README.md").read_text().split())
    mc = load_experiment(BOOK / "results" / "mountaincar")
    by = {k: [r for r in mc if r.config.agent == k] for k in ("baseline", "forward_model", "meta_critic", "gated")}
    n = len(by["baseline"])
    assert all(len(runs) == n for runs in by.values()), "the README's sentences are for equal numbers of runs"
    # the endpoint's test: the seeds after those that suggested it
    first = EXPLORATORY_SEEDS["mountaincar"]
    fresh = {k: [r for r in v if r.config.seed >= first] for k, v in by.items()}
    motivated = ("forward_model", "meta_critic", "gated")
    ends = {k: compare_first_success(fresh[k], fresh["baseline"]) for k in motivated}
    assert f"so tested on seeds {first}–{n - 1} alone" in text
    bare = [p_text(e.logrank_p).removeprefix("p = ").removeprefix("p ") for e in ends.values()]
    assert f"log-rank one-sided p = {bare[0]}, {bare[1]} and {bare[2]} for the forward-model" in text
    assert max(e.logrank_p for e in ends.values()) < 0.05
    assert "sooner than the baseline: *supported* (log-rank" in text
    assert f"intersection–union p = {max(e.logrank_p for e in ends.values()):.2g})" in text
    f, m, g = (e.succeeded[0] for e in ends.values())
    fresh_n = len(fresh["baseline"])
    assert f"{f}, {m} and {g} of {fresh_n} runs against {ends['gated'].succeeded[1]} of {fresh_n}" in text
    assert "Fisher's one-sided p = " + ", ".join(f"{e.share_p:.2g}" for e in ends.values()) in text
    often = max(e.share_p for e in ends.values())
    assert often >= 0.05 and "more often: *inconclusive*" in text and f"intersection–union p = {often:.2g})" in text
    everything = {k: compare_first_success(by[k], by["baseline"]) for k in motivated}
    f, m, g = (e.succeeded[0] for e in everything.values())
    assert f"Over all {n} seeds, the exploratory ones included, {f}, {m} and {g} of {n} runs reach the goal " \
           f"against {everything['gated'].succeeded[1]} of {n}" in text
    (gated_best,) = [c for c in claims(mc) if c.name == "gated best on Mountain Car"]
    k = {c.other: c for c in gated_best.comparisons}
    assert gated_best.verdict == "inconclusive" and f"*inconclusive* at {n} runs per agent" in text
    assert f"baseline by {k['baseline'].difference:.1f} (one-sided p = {k['baseline'].p_value:.2f} raw; " \
           f"{k['baseline'].p_holm:.2f} Holm-adjusted" in text
    fm = k["forward_model"]
    assert f"{fm.difference:.1f} [95 % CI {fm.ci_low:.1f}, {fm.ci_high:.1f}]".replace("-", "−") in text
    assert f"about {fm.detectable:.0f} at 80 % power" in text

    # H4, distinct minibatches, against the main grid's baselines of the same seeds (chapter 8b, section 8b.4)
    h4 = [run_score(r) for r in load_experiment(BOOK / "results" / "mountaincar-hypotheses" / "h4-distinct-minibatches")]
    ours = [run_score(r) for r in by["baseline"] if r.config.seed < len(h4)]
    low, high = bootstrap_ci(np.array(h4))
    assert f"{len(h4)} baseline runs score {np.mean(h4):.1f} [95 % CI {low:.1f}, {high:.1f}], " \
           f"{np.mean(h4) - np.mean(ours):.1f} against our baselines of the same seeds".replace("-", "−") in text
    assert f"two-sided p = {welch_t_test(h4, ours, 'two-sided').p_value:.2f}), and the 2020 environment" in text
    assert not low <= PAPER_TABLE_II["mountaincar"]["baseline"][0] <= high, "H4 closes the gap: the README says it does not"
    # H1, the code of 10 April 2020: the gated agent's numbers against the main grid's gated runs and the
    # paper's (chapter 8b, section 8b.5)
    h1 = load_experiment(BOOK / "results" / "mountaincar-hypotheses" / "h1-april-2020")
    h1_by = {k: [r for r in h1 if r.config.agent == k] for k in ("baseline", "gated")}
    assert all(r.complete for r in h1_by["gated"]) and len(h1_by["gated"]) == 10
    era = np.array([run_score(r) for r in h1_by["gated"]])
    ours = [run_score(r) for r in by["gated"]]
    low, high = bootstrap_ci(era)
    paper = PAPER_TABLE_II["mountaincar"]["gated"]
    gain, gap = era.mean() - np.mean(ours), paper[0] - np.mean(ours)
    assert f"{len(era)} runs score {era.mean():.1f} [95 % CI {low:.1f}, {high:.1f}], {gain:+.1f} against our " \
           f"{len(ours)} gated runs (two-sided p = {welch_t_test(era, ours, 'two-sided').p_value:.2g}), " \
           f"{gain / gap * 100:.0f} % of the gap, the paper's {paper[0]} still above that interval" in text
    assert high < paper[0] and gain > 0
    assert f"(Welch's test against its summary, p = {welch_against_summary(era, *paper, PAPER_RUNS['mountaincar']):.2g})" in text
    # H1b: variant B with the preset's networks, which tells H1's two changes apart
    h1b = load_experiment(BOOK / "results" / "mountaincar-hypotheses" / "h1b-variant-b")
    assert all(r.complete for r in h1b) and len(h1b) == 10 and {r.config.surprise for r in h1b} == {"exp"}
    only_b = np.array([run_score(r) for r in h1b])
    low, high = bootstrap_ci(only_b)
    surprise = welch_t_test(only_b, ours, "two-sided").p_value
    assert f"variant B with our 40-30 networks scores {only_b.mean():.1f} [95 % CI {low:.1f}, {high:.1f}] over " \
           f"{len(only_b)} runs, {only_b.mean() - np.mean(ours):+.1f} against our gated runs (two-sided p = " \
           f"{surprise:.2g})" in text
    networks = welch_t_test(era, only_b, "two-sided").p_value
    assert f"the 400-300 networks add {era.mean() - only_b.mean():+.1f} (p = {networks:.2f})" in text
    assert networks >= 0.05 and surprise < 0.05, "the README says the surprise does it"
    # H1's baseline, the era's 500 episodes at 400-300, against our baselines, read as chapter 8b's section 8b.8
    # reads it: its gap is not closed (the paper's mean outside its interval) nor narrowed (not significantly above)
    assert len(h1_by["baseline"]) == 10 and all(r.complete for r in h1_by["baseline"])
    assert {r.config.episodes for r in h1_by["baseline"]} == {500}
    base = np.array([run_score(r) for r in h1_by["baseline"]])
    ours_base = [run_score(r) for r in by["baseline"]]
    low, high = bootstrap_ci(base)
    p = welch_t_test(base, ours_base, "two-sided").p_value
    never = sum(run_life(r) == "never" for r in h1_by["baseline"])
    numbers = f"{base.mean():.1f} [95 % CI {low:.1f}, {high:.1f}], {base.mean() - np.mean(ours_base):+.1f}".replace("-", "−")
    assert f"That code's baseline does not close its gap: {len(base)} runs of 500 episodes score {numbers} against our " \
           f"{len(ours_base)} baselines (two-sided p = {p:.2g}), the paper's 56.4 outside that interval; {never} of the " \
           f"{len(base)} never reach the goal." in text
    assert not low <= PAPER_TABLE_II["mountaincar"]["baseline"][0] <= high
    assert base.mean() <= np.mean(ours_base) or p >= 0.05, "the README says it does not narrow the gap either"

    ll = load_experiment(BOOK / "results" / "lunarlander")
    ll_by = {k: [r for r in ll if r.config.agent == k] for k in ("baseline", *motivated)}
    share = compare_final_share(ll_by["baseline"], ll_by["gated"])
    assert f"{share.ended[0]} of 5 baseline runs end with a last-tenth mean of 200 or more against {share.ended[1]} of 5 " \
           f"gated runs (Fisher's one-sided p = {share.p_value:.2f}" in text
    landed = {k: compare_first_success(ll_by[k], ll_by["baseline"]) for k in motivated}
    f, m, g = (e.succeeded[0] for e in landed.values())
    assert f"{f}, {m} and {g} of 5 forward-model, meta-critic and gated runs against " \
           f"{landed['gated'].succeeded[1]} of 5 baseline runs, on runs seen before the endpoint was chosen" in text
    assert max(r.config.seed for r in ll) < EXPLORATORY_SEEDS["lunarlander"]
    scores = [run_score(r) for r in ll_by["meta_critic"]]
    p = welch_against_summary(scores, *PAPER_TABLE_II["lunarlander"]["meta_critic"], PAPER_RUNS["lunarlander"])
    assert f"summary p = {p:.2g}, so the paper's own spread leaves that within chance" in text and p >= 0.05

    hc = load_experiment(BOOK / "results" / "halfcheetah")
    n = min(r.episodes for r in hc)

    def swing(agent: str, relative: bool) -> float:
        values = [instability(r.records["test_return"][:n]) / (abs(np.mean(r.records["test_return"][n // 2:n]))
                  if relative else 1.0) for r in hc if r.config.agent == agent]
        return float(np.mean(values))

    raw = [f"{swing(a, False):.0f}" for a in ("forward_model", "baseline", "gated")]
    rel = [f"{swing(a, True):.2f}" for a in ("forward_model", "gated", "baseline")]
    assert f"({raw[0]} against {raw[1]}) and the gated agent as much ({raw[2]})" in text
    assert f"({rel[0]} and {rel[1]} against {rel[2]})" in text


def test_the_readmes_table_ii_is_the_records():
    """Every row of the README's Table II, recomputed with ``minimm.analysis.scores.table`` from the committed
    records (Half Cheetah on the episodes every run has): mean ± std, the bootstrap interval, the runs."""
    from minimm.analysis.scores import table

    label = {"baseline": "baseline", "forward_model": "forward model", "meta_critic": "meta-critic", "gated": "gated"}
    number = lambda x: f"{x:,.1f}".replace("-", "−")  # noqa: E731  (the README's minus sign)
    lines = (ROOT / "README.md").read_text().splitlines()
    rows = [line for line in lines if line.startswith("| ") and " ± " in line]
    env_of_row, env = {}, ""
    for line in rows:
        first = line.split("|")[1].strip()
        env = first or env
        env_of_row[line] = env
    names = {"Mountain Car": "mountaincar", "Lunar Lander": "lunarlander", "Half Cheetah": "halfcheetah"}
    checked = 0
    for name, folder in names.items():
        stats = table(load_experiment(BOOK / "results" / folder))
        runs = {stats[key]["runs"] for key in stats}
        assert len(runs) == 1, f"{folder}: agents with different numbers of runs {runs}"
        mine = [line for line in rows if env_of_row[line].startswith(name)]
        assert f"{name} ({runs.pop()} runs" in env_of_row[mine[0]], f"{name}: the row's run count is not the records'"
        for (_, agent), s in stats.items():
            want = (f"| {label[agent]} | {number(s['mean'])} ± {number(s['std'])} | "
                    f"[{number(s['ci_low'])}, {number(s['ci_high'])}] |")
            assert any(want in line for line in mine), f"{name} {agent}: README lacks {want!r}"
            checked += 1
    assert checked == 11


def ablation_line(name: str, result) -> str:
    """The README's line for one agent of one finished Mountain Car ablation (the README's minus sign)."""
    from minimm.analysis.ablations import changes_text
    from minimm.kinds import AGENT_LABELS

    number = lambda x: f"{x:.1f}".replace("-", "−")  # noqa: E731
    x = result.ablation_scores
    low, high = result.interval
    sign = "+" if result.difference >= 0 else "−"
    return (f"- `{name}`, {AGENT_LABELS[result.agent]} ({changes_text(result.changed)}): {number(x.mean())} ± "
            f"{number(x.std(ddof=1))}, difference {sign}{abs(result.difference):.1f} [95 % CI {number(low)}, "
            f"{number(high)}], two-sided p = {result.p_value:.2g}: *{result.verdict}*")


def test_the_readme_gives_every_finished_mountain_car_ablation_its_verdict():
    """One line per agent of every complete folder of ``book/results/ablations/*/mountaincar``, recomputed
    against the preset's runs: a folder that finishes training fails this test until the README says what it
    found."""
    from minimm.analysis.ablations import compare_ablation
    from minimm.analysis.endpoints import compare_first_success

    lines = [line.strip() for line in (ROOT / "README.md").read_text().splitlines()]
    preset = [r for r in load_experiment(BOOK / "results" / "mountaincar") if r.complete]
    results = []
    for folder in sorted((BOOK / "results" / "ablations").glob("*/mountaincar")):
        runs = load_experiment(folder)
        if not runs or not all(r.complete for r in runs):
            continue
        for kind in sorted({r.config.agent for r in runs}):
            result = compare_ablation(preset, runs, kind)
            want = ablation_line(folder.parent.name, result)
            assert any(line.startswith(want) for line in lines), f"README lacks {want!r}"
            results.append((folder.parent.name, result))
    assert len(results) >= 6  # the clamp folders (2 agents each), the text's rates, the zero policy
    text = " ".join(lines)
    significant = [(name, r) for name, r in results if r.verdict != "inconclusive"]
    assert [name for name, _ in significant] == ["noise-mu-0"] and "One changes a score detectably" in text
    (_, base), = significant
    assert base.agent == "baseline" and base.reached[0] == 0 and "the baseline never reaches the goal" in text
    mu0 = load_experiment(BOOK / "results" / "ablations" / "noise-mu-0" / "mountaincar")
    e = compare_first_success([r for r in mu0 if r.config.agent == "gated"], [r for r in mu0 if r.config.agent == "baseline"])
    assert e.succeeded == (9, 0) and f"still does in 9 of 10 runs (Fisher's one-sided p = {e.share_p:.1g} within" in text
    name, largest = max(((n, r) for n, r in results if r.verdict == "inconclusive"), key=lambda nr: abs(nr[1].difference))
    sentence = text.split("The largest of those differences is ")[1].split(".")[0]
    assert f"(`{name}`," in sentence and AGENT_WORDS[largest.agent] in sentence, sentence


#: How the README's prose names an agent kind.
AGENT_WORDS = {"baseline": "baseline", "forward_model": "forward-model agent", "meta_critic": "meta-critic agent",
               "gated": "gated agent"}


#: What the README says while the landscape grid is still training.
LANDSCAPE_TRAINING = "The landscape grid (RND and ICM, 30 seeds each, `book/results/landscape`) is still training"


def test_the_readme_sets_the_landscape_grid_beside_the_papers_agents():
    """Once every run of ``book/results/landscape`` is complete, the README carries chapter 5c's table of the
    six kinds on the same seeds and one finding per new kind, recomputed here (so the grid's finishing fails
    this test until the README says what it found); before that, it says the grid is training."""
    from minimm.analysis.endpoints import first_success
    from minimm.analysis.landscape import landscape_findings, landscape_table

    text = (ROOT / "README.md").read_text().replace("−", "-")
    landscape = load_experiment(BOOK / "results" / "landscape")
    assert landscape, "book/results/landscape holds no runs"
    if not all(r.complete for r in landscape):
        assert LANDSCAPE_TRAINING in text
        return
    assert LANDSCAPE_TRAINING not in text, "the landscape grid is complete: say what it found"
    seeds = {r.config.seed for r in landscape}
    beside = [r for r in load_experiment(BOOK / "results" / "mountaincar") if r.config.seed in seeds] + landscape
    kinds = ("baseline", "forward_model", "meta_critic", "gated", "rnd", "icm")
    for row in landscape_table(beside, kinds).splitlines():
        assert row in text, f"README lacks the landscape table's row {row!r}"
    for line in landscape_findings(beside, ("rnd", "icm")):
        assert line in text, f"README lacks {line!r}"
    reached = {kind: sum(first_success(r) is not None for r in landscape if r.config.agent == kind)
               for kind in ("rnd", "icm")}
    flat = " ".join(text.split())
    assert f"RND and ICM escape the idle trap in {reached['rnd']} and {reached['icm']} of 30 runs" in flat
