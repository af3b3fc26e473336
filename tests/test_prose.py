"""The results chapters and the README say what was found: no conditional or "so far" prose on a finished
grid, and no verdict word outside the three (supported, opposite (significant), inconclusive).

A chapter may keep such phrases only while a grid it reads is genuinely partial: the test reads that
grid's records and lifts the exemption the day every run is complete.
"""

from __future__ import annotations

import functools
import os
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
FORBIDDEN = (
    "if the printout",
    "if the grid",
    "so far",
    "contradict",
    "borne out",
    "partial grid",
    "once the grid",
    "until the grid",
)

#: The pages that state results, each with the results folders it reads.
PAGES = {
    "14_mountaincar.py": ("mountaincar",),
    "15_mountaincar_gap.py": ("mountaincar", "mountaincar-hypotheses"),
    "16_lunarlander.py": ("lunarlander",),
    "17_halfcheetah.py": ("halfcheetah",),
    "18_conclusions.py": ("mountaincar", "lunarlander", "halfcheetah"),
    "../README.md": ("mountaincar", "lunarlander", "halfcheetah"),
    "19_findings.py": ("mountaincar", "lunarlander", "halfcheetah"),
}

#: Pages allowed the phrases while one of their grids is partial (Half Cheetah: 1,500 of 6,000 episodes).
MAY_HEDGE = {"17_halfcheetah.py": ("halfcheetah",)}

#: Pages that may call a grid they read "a partial grid" while it is one, every other phrase still forbidden
#: there (chapter 18 says so of Half Cheetah's).
MAY_NAME_PARTIAL = {"18_conclusions.py": ("halfcheetah",)}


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
    for page in ("14_mountaincar.py", "16_lunarlander.py", "17_halfcheetah.py", "18_conclusions.py"):
        assert not re.search(r"\{[a-z_]*seeds\} of", (BOOK / page).read_text()), page


@functools.lru_cache(maxsize=None)
def page_text(name: str) -> str:
    """What a generated page says: its Markdown cells and every Markdown it displays, from executing its
    py:percent source in fast mode (it reads the committed records only), whitespace collapsed."""
    import IPython.display
    import matplotlib

    matplotlib.use("Agg")
    shown: list[str] = []
    real = IPython.display.display
    IPython.display.display = lambda *objs, **kw: shown.extend(str(getattr(o, "data", "")) for o in objs)
    cwd = os.getcwd()
    try:
        os.chdir(BOOK)
        source = (BOOK / name).read_text()
        exec(compile(source, name, "exec"), {"__name__": "__page__"})  # noqa: S102  (the book's own page)
    finally:
        IPython.display.display = real
        os.chdir(cwd)
    prose = "\n".join(line[2:] for line in source.splitlines() if line.startswith("# "))
    return " ".join((prose + "\n" + "\n".join(shown)).split())


def mc_runs() -> dict[str, list]:
    mc = load_experiment(BOOK / "results" / "mountaincar")
    return {k: [r for r in mc if r.config.agent == k] for k in ("baseline", "forward_model", "meta_critic", "gated")}


def test_the_endpoint_is_tested_on_the_seeds_trained_after_its_tests():
    """Mountain Car's seeds 0-9 suggested the endpoint, seeds 10-19 were committed (35c2c53) before its tests
    were written (b6c3361): only seeds 20-29 are confirmatory, and the findings give their verdict, computed."""
    from minimm.analysis.endpoints import EXPLORATORY_SEEDS, compare_first_success
    from minimm.analysis.verdicts import intersection_union, p_text

    assert EXPLORATORY_SEEDS["mountaincar"] == 20
    by = mc_runs()
    n = len(by["baseline"])
    text = page_text("19_findings.py")
    fresh = {k: [r for r in v if r.config.seed >= 20] for k, v in by.items()}
    ends = {k: compare_first_success(fresh[k], fresh["baseline"]) for k in ("forward_model", "meta_critic", "gated")}
    sooner = intersection_union([e.logrank_p for e in ends.values()])[1]
    often = intersection_union([e.share_p for e in ends.values()])[1]
    word = {True: "*supported*", False: "*inconclusive*"}
    assert f"Tested on seeds 20–{n - 1} alone ({len(fresh['baseline'])} runs per agent)" in text
    assert (
        f"sooner than the baseline: {word[sooner < 0.05]} (log-rank one-sided "
        + ", ".join(p_text(e.logrank_p) for e in ends.values())
        in text
    )
    assert f"intersection–union p = {sooner:.2g})" in text
    assert f"more often: {word[often < 0.05]}: " in text and f"intersection–union p = {often:.2g})" in text
    f, m, g = (e.succeeded[0] for e in ends.values())
    assert f"{f}, {m} and {g} of {len(fresh['baseline'])} runs against {ends['gated'].succeeded[1]} of" in text
    for page in (
        "19_findings.py",
        "15_mountaincar_gap.py",
        "18_conclusions.py",
        "13_compare_agents.md",
        "../README.md",
    ):
        source = " ".join((BOOK / page).read_text().split())
        assert "tested on seeds 10–29" not in source and "Seeds 10–29 are a fresh test" not in source, page
        assert "fresh seeds (10 and up)" not in source and "seeds 10 and up)" not in source, page
    readme = " ".join((ROOT / "README.md").read_text().split())
    assert (
        f"finds the goal sooner: {word[sooner < 0.05]} (log-rank intersection–union p = {sooner:.2g}, seeds 20–"
        f"{n - 1}: seeds 0–9 suggested the endpoint and seeds 10–19 were trained before its tests were written)"
        in readme
    )
    assert (
        f"reaches the goal more often: {word[often < 0.05]} (Fisher intersection–union p = {often:.2g}, seeds 20–"
        in readme
    )


def test_the_findings_are_the_records():
    """The findings page's Mountain Car sentences, recomputed from the committed records: its prose cannot
    drift from them, and a comparison of two grids is over equal budgets."""
    from minimm.analysis.claims import claims
    from minimm.analysis.endpoints import run_life
    from minimm.analysis.scores import run_score
    from minimm.analysis.statistics import bootstrap_ci, welch_against_summary, welch_interval, welch_t_test
    from minimm.paper.facts import PAPER_RUNS, PAPER_TABLE_II

    text = page_text("19_findings.py")
    by = mc_runs()
    n = len(by["baseline"])
    assert all(len(runs) == n for runs in by.values()), "the sentences are for equal numbers of runs"
    (gated_best,) = [c for c in claims([r for v in by.values() for r in v]) if c.name == "gated best on Mountain Car"]
    k = {c.other: c for c in gated_best.comparisons}
    assert gated_best.verdict == "inconclusive" and f"*inconclusive* at {n} runs per agent" in text
    assert (
        f"baseline by {k['baseline'].difference:.1f} (one-sided p = {k['baseline'].p_value:.2f} raw; "
        f"{k['baseline'].p_holm:.2f} Holm-adjusted" in text
    )
    fm = k["forward_model"]
    assert f"{fm.difference:.1f} [95 % CI {fm.ci_low:.1f}, {fm.ci_high:.1f}]".replace("-", "−") in text
    assert f"about {fm.detectable:.0f} at 80 % power" in text

    hyp = BOOK / "results" / "mountaincar-hypotheses"
    paper = PAPER_TABLE_II["mountaincar"]
    # H4, distinct minibatches, against the main grid's baselines of the same seeds
    h4 = [run_score(r) for r in load_experiment(hyp / "h4-distinct-minibatches")]
    ours = [run_score(r) for r in by["baseline"] if r.config.seed < len(h4)]
    low, high = bootstrap_ci(np.array(h4))
    assert (
        f"{len(h4)} baseline runs score {np.mean(h4):.1f} [95 % CI {low:.1f}, {high:.1f}], "
        f"{np.mean(h4) - np.mean(ours):.1f} against our baselines of the same seeds".replace("-", "−")
        in text
    )
    assert f"(two-sided p = {welch_t_test(h4, ours, 'two-sided').p_value:.2f}): does not close the gap" in text
    assert not low <= paper["baseline"][0] <= high
    # H2 was never trained: no evidence for it, and untested; never "rejected"
    assert (
        "**The 2020 environment** (H2): no evidence for it" in text
        and "float64 state and the patch are untested" in text
    )
    chapter = " ".join((BOOK / "15_mountaincar_gap.py").read_text().split())
    assert "H2 is rejected" not in chapter and "rejected as a cause" not in chapter
    assert "H2: no evidence for it" in chapter and "the float64 state and the patch are untested" in chapter
    # H1: minimm with the 10 April code's settings (not that code), its gated agent
    h1 = load_experiment(hyp / "h1-april-2020")
    h1_by = {kind: [r for r in h1 if r.config.agent == kind] for kind in ("baseline", "gated")}
    assert all(r.complete for r in h1) and len(h1_by["gated"]) == 10
    era = np.array([run_score(r) for r in h1_by["gated"]])
    ours = [run_score(r) for r in by["gated"]]
    low, high = bootstrap_ci(era)
    gain, gap = era.mean() - np.mean(ours), paper["gated"][0] - np.mean(ours)
    assert "**minimm with the settings of the authors' code of 10 April 2020**" in text
    assert (
        f"{len(era)} runs score {era.mean():.1f} [95 % CI {low:.1f}, {high:.1f}], {gain:+.1f} against our "
        f"{len(ours)} gated runs (two-sided p = {welch_t_test(era, ours, 'two-sided').p_value:.2g}), "
        f"{gain / gap * 100:.0f} % of the gap, the paper's {paper['gated'][0]} still above that interval" in text
    )
    assert f"(Welch's test against its summary, p = {welch_against_summary(era, *paper['gated'], 10):.2g})" in text
    # H1b: variant B at 40-30, the gated agent of 27-30 June; the networks' effect with its interval, in the
    # words its p-value allows
    from minimm.book import variant_b_seeds

    # on seeds 0-9 until all of 10-29 are complete, then on the thirty
    seeds = variant_b_seeds()
    h1b = [r for r in load_experiment(hyp / "h1b-variant-b") if r.config.seed in seeds]
    assert all(r.complete for r in h1b) and len(h1b) == len(seeds) and {r.config.surprise for r in h1b} == {"exp"}
    only_b = np.array([run_score(r) for r in h1b])
    low, high = bootstrap_ci(only_b)
    surprise = welch_t_test(only_b, ours, "two-sided").p_value
    assert "the gated agent the authors' code ran from 2020-06-27 to 2020-06-30 (`c501cfe`)" in text
    assert (
        f"scores {only_b.mean():.1f} [95 % CI {low:.1f}, {high:.1f}] over {len(only_b)} runs, "
        f"{only_b.mean() - np.mean(ours):+.1f} against our gated runs (two-sided p = {surprise:.2g})" in text
    )
    networks = welch_t_test(era, only_b, "two-sided").p_value
    n_low, n_high = welch_interval(era, only_b)
    words = "no difference these runs can detect" if networks >= 0.05 else "a difference these runs detect"
    assert (
        f"the 400-300 networks add {era.mean() - only_b.mean():+.1f} [95 % CI {n_low:.1f}, {n_high:.1f}] "
        f"(p = {networks:.2f}): {words}.".replace("[95 % CI -", "[95 % CI −")
        in text
    )
    # H1's baseline: 500 episodes, so compared with our baselines' first 500 episodes, never with our 1,000
    assert len(h1_by["baseline"]) == 10 and {r.config.episodes for r in h1_by["baseline"]} == {500}
    base = np.array([run_score(r) for r in h1_by["baseline"]])
    equal = np.array([run_score(r, 500) for r in by["baseline"]])
    mixed = base.mean() - np.mean([run_score(r) for r in by["baseline"]])
    low, high = bootstrap_ci(base)
    p = welch_t_test(base, equal, "two-sided").p_value
    never = sum(run_life(r) == "never" for r in h1_by["baseline"])
    expect = (
        f"{len(base)} runs of 500 episodes score {base.mean():.1f} [95 % CI {low:.1f}, {high:.1f}], the paper's "
        f"56.4 outside that interval; over the same 500 episodes our {len(equal)} baselines score {equal.mean():.1f}, "
        f"a difference of {base.mean() - equal.mean():+.1f} (two-sided p = {p:.2g}); {never} of the {len(base)} "
        "never reach the goal."
    )
    assert expect.replace("[95 % CI -", "[95 % CI −").replace("of -", "of −") in text
    assert not low <= paper["baseline"][0] <= high
    for page in ("19_findings.py", "18_conclusions.py", "../README.md"):
        body = page_text(page) if page.endswith(".py") else (BOOK / page).read_text()
        assert f"{mixed:.1f}".replace("-", "−") not in body and f"{mixed:.1f}" not in body, (
            f"{page}: H1's 500-episode baseline against our 1,000-episode baselines, a budget comparison of unequal budgets"
        )
    assert "for ours over the same 500 episodes" in page_text("18_conclusions.py")

    # Variant B and the paper's number: what it does to our runs, what the code's history says, the margins,
    # and "undetermined"
    def z(a, b, pa, pb):
        se = np.sqrt(a.var(ddof=1) / len(a) + b.var(ddof=1) / len(b) + (pa[1] ** 2 + pb[1] ** 2) / 10)
        return (a.mean() - b.mean() - (pa[0] - pb[0])) / se

    score = {kind: np.array([run_score(r) for r in v]) for kind, v in by.items()}
    for gated, name in ((score["gated"], "eq. 5"), (only_b, "variant B")):
        for other in ("baseline", "forward_model", "meta_critic"):
            margin = gated.mean() - score[other].mean()
            row = f"{margin:+.1f} ({z(gated, score[other], paper['gated'], paper[other]):+.2f})".replace("-", "−")
            assert row in text, f"the margin of the gated agent on {name} over the {other}: {row}"
            if abs(z(gated, score[other], paper["gated"], paper[other])) >= 1.96:
                assert f"({margin:+.1f} against {paper['gated'][0] - paper[other][0]:+.1f})".replace("-", "−") in text
    assert "The verdict on which variant produced Table II is *undetermined*." in text
    assert (
        "computed variant B from 2020-04-10 (`8184426`, 400-300), then eq. 5 from 2020-04-24 (`aa2f856`, 40-30), "
        "then variant B from 2020-06-27 (`c501cfe`, 40-30)" in text
    )
    twelve = " ".join((BOOK / "18_conclusions.py").read_text().split())
    assert "in place of eq. 5" not in twelve and "accounts for" not in twelve
    assert "Whether the paper's number came from it is undetermined" in twelve
    assert "The authors' code of 10 April 2020 (400-300" not in twelve, "minimm runs with that code's settings"
    assert "minimm with the settings of the authors' code of 10 April 2020" in twelve
    # how many of the three margins fit each variant, in chapter 18, the README and the report
    fit = {
        name: [
            o
            for o in ("baseline", "forward_model", "meta_critic")
            if abs(z(g, score[o], paper["gated"], paper[o])) < 1.96
        ]
        for g, name in ((score["gated"], "eq. 5"), (only_b, "variant B"))
    }
    label = {"baseline": "baseline", "forward_model": "forward model", "meta_critic": "meta-critic"}
    named = {name: " and the ".join(label[o] for o in v) for name, v in fit.items()}
    generated = page_text("18_conclusions.py")
    for name in fit:
        assert f"for {len(fit[name])} of 3 agents with the gated agent on {name} (the {named[name]})" in generated, name
    readme = " ".join((ROOT / "README.md").read_text().split())
    assert "The surprise does it" not in readme and "not the networks" not in readme
    assert (
        "which surprise produced Table II (variant B or eq. 5): *undetermined* (variant B lifts our gated agent "
        f"by {only_b.mean() - np.mean(ours):+.1f}, p = {surprise:.2g}, but the paper's margins between its agents "
        f"fit eq. 5 for {len(fit['eq. 5'])} of 3 agents, variant B for {len(fit['variant B'])} of 3; no run log "
        "says which ran)" in readme
    )
    report = page_text("report_to_authors.py")
    assert (
        f"fit ours with eq. 5 for {len(fit['eq. 5'])} of the 3 others (the {named['eq. 5']}) and with that "
        f"surprise for {len(fit['variant B'])} of the 3 others (the {named['variant B']})" in report
    )
    assert f"lifts our gated agent to {only_b.mean():.1f}" in report
    # what is left: the best ten of our runs of each agent, level and spread
    for kind, v in score.items():
        top = np.sort(v)[::-1][: PAPER_RUNS["mountaincar"]]
        assert f"{top.mean():.1f} ± {top.std(ddof=1):.1f} (paper {paper[kind][0]} ± {paper[kind][1]})" in text, kind
    assert f"{np.sort(score['gated'])[::-1][:10].mean():.1f} ± " in " ".join(page_text("15_mountaincar_gap.py").split())


def test_the_findings_on_lunar_lander_and_half_cheetah_are_the_records():
    from minimm.analysis.endpoints import EXPLORATORY_SEEDS, compare_final_share, compare_first_success
    from minimm.analysis.scores import instability, run_score
    from minimm.analysis.statistics import welch_against_summary
    from minimm.paper.facts import PAPER_RUNS, PAPER_TABLE_II

    text = page_text("19_findings.py")
    motivated = ("forward_model", "meta_critic", "gated")
    ll = load_experiment(BOOK / "results" / "lunarlander")
    ll_by = {k: [r for r in ll if r.config.agent == k] for k in ("baseline", *motivated)}
    share = compare_final_share(ll_by["baseline"], ll_by["gated"])
    word = "*inconclusive*" if share.p_value >= 0.05 else "*opposite (significant)*"
    assert (
        f"{share.ended[0]} of 5 baseline runs end with a last-tenth mean of 200 or more against {share.ended[1]} of 5 "
        f"gated runs (Fisher's one-sided p = {share.p_value:.2f}: {word}" in text
    )
    landed = {k: compare_first_success(ll_by[k], ll_by["baseline"]) for k in motivated}
    f, m, g = (e.succeeded[0] for e in landed.values())
    assert (
        f"{f}, {m} and {g} of 5 forward-model, meta-critic and gated runs against "
        f"{landed['gated'].succeeded[1]} of 5 baseline runs, on runs seen before the endpoint was chosen" in text
    )
    assert max(r.config.seed for r in ll) < EXPLORATORY_SEEDS["lunarlander"]
    scores = [run_score(r) for r in ll_by["meta_critic"]]
    p = welch_against_summary(scores, *PAPER_TABLE_II["lunarlander"]["meta_critic"], PAPER_RUNS["lunarlander"])
    assert f"summary p = {p:.2g}, so the paper's own spread leaves that within chance" in text and p >= 0.05
    # chapter 16's summary gives the direction of an inconclusive test only with its verdict
    nine = " ".join((BOOK / "16_lunarlander.py").read_text().split())
    if share.p_value >= 0.05:
        assert (
            "the baseline ends better than the gated agent, the reverse of the paper's reading of Fig. 3b, at five "
            "runs each." not in nine
        )
        assert "but at five runs each the test is inconclusive" in nine

    hc = load_experiment(BOOK / "results" / "halfcheetah")
    n = min(r.episodes for r in hc)

    def swing(agent: str, relative: bool) -> float:
        values = [
            instability(r.records["test_return"][:n])
            / (abs(np.mean(r.records["test_return"][n // 2 : n])) if relative else 1.0)
            for r in hc
            if r.config.agent == agent
        ]
        return float(np.mean(values))

    raw = [f"{swing(a, False):.0f}" for a in ("forward_model", "baseline", "gated")]
    rel = [f"{swing(a, True):.2f}" for a in ("forward_model", "gated", "baseline")]
    assert f"({raw[0]} against {raw[1]}) and the gated agent as much ({raw[2]})" in text
    assert f"({rel[0]} and {rel[1]} against {rel[2]})" in text


def test_the_readme_is_a_newcomers_page():
    """At most 12 KB; its first lines the two commands; one line per claim of the paper with its verdict word
    and the p-value that decides it, recomputed; and a link to the findings in full."""
    from minimm.analysis.claims import claims

    raw = (ROOT / "README.md").read_bytes()
    assert len(raw) <= 12 * 1024, f"README.md is {len(raw)} bytes, more than 12 KB"
    text = raw.decode()
    commands = text[text.index("```bash") :].splitlines()[1:3]
    assert commands[0].startswith("make book ") and commands[1].startswith("make test "), commands
    assert "[What we found](book/19_findings.py)" in text
    flat = " ".join(text.split())
    for env, title in (
        ("mountaincar", "Mountain Car"),
        ("lunarlander", "Lunar Lander"),
        ("halfcheetah", "Half Cheetah"),
    ):
        for c in claims(load_experiment(BOOK / "results" / env)):
            what = {
                "gated best": "the gated agent best of all",
                "baseline best": "the baseline beats both motivated agents",
                "motivated agents more stable": "the motivated agents more stable",
            }[c.name.split(" on ")[0]]
            assert f"- {title}, {what}: *{c.verdict}* (intersection–union p = {c.p_value:.2g}" in flat, c.name
    assert "planned in advance" not in flat


def test_the_findings_say_when_each_test_was_fixed():
    # the noise-mu-0 grid was planned before it ran; its within-grid Fisher test first appears with its result
    text = page_text("19_findings.py")
    assert "planned in advance" not in text and "its test was chosen with its result" in text
    assert "planned in advance" not in (BOOK / "18_conclusions.py").read_text()


def test_chapter_8_gives_the_codes_budgets():
    """Chapter 14's table of deviations gives each episode budget the authors' code wrote down (the era of 10
    April and the preset's), not one number; and its note on the gap names other code and a selection of runs."""
    from minimm.presets import ERAS, preset

    source = (BOOK / "14_mountaincar.py").read_text()
    (row,) = [line for line in source.splitlines() if line.startswith("# | episodes per run |")]
    budgets = {settings["episodes"] for settings in ERAS["2020-04-10"]["mountaincar"].values()}
    budgets.add(preset("mountaincar", "baseline").episodes)
    code = row.split("|")[3]
    for episodes in budgets:
        assert f"{episodes:,}" in code, f"chapter 14 omits the code's budget of {episodes:,} episodes: {code}"
    assert "command line" in code
    flat = " ".join(source.split())
    assert "made with other code" in flat and "a selection of the runs" in flat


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
            want = (
                f"| {label[agent]} | {number(s['mean'])} ± {number(s['std'])} | "
                f"[{number(s['ci_low'])}, {number(s['ci_high'])}] |"
            )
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
    return (
        f"- `{name}`, {AGENT_LABELS[result.agent]} ({changes_text(result.changed)}): {number(x.mean())} ± "
        f"{number(x.std(ddof=1))}, difference {sign}{abs(result.difference):.1f} [95 % CI {number(low)}, "
        f"{number(high)}], two-sided p = {result.p_value:.2g}: *{result.verdict}*"
    )


def test_the_findings_give_every_finished_mountain_car_ablation_its_verdict():
    """One line per agent of every complete folder of ``book/results/ablations/*/mountaincar``, recomputed
    against the preset's runs: the findings page says what each finished folder found."""
    from minimm.analysis.ablations import compare_ablation
    from minimm.analysis.endpoints import compare_first_success

    text = page_text("19_findings.py")
    preset = [r for r in load_experiment(BOOK / "results" / "mountaincar") if r.complete]
    results = []
    for folder in sorted((BOOK / "results" / "ablations").glob("*/mountaincar")):
        runs = load_experiment(folder)
        if not runs or not all(r.complete for r in runs):
            continue
        for kind in sorted({r.config.agent for r in runs}):
            result = compare_ablation(preset, runs, kind)
            want = ablation_line(folder.parent.name, result)
            assert want in text, f"the findings lack {want!r}"
            results.append((folder.parent.name, result))
    assert len(results) >= 6  # the clamp folders (2 agents each), the text's rates, the zero policy
    significant = [(name, r) for name, r in results if r.verdict != "inconclusive"]
    assert [name for name, _ in significant] == ["noise-mu-0"] and "One changes a score detectably" in text
    ((_, base),) = significant
    assert base.agent == "baseline" and base.reached[0] == 0 and "the baseline never reaches the goal" in text
    mu0 = load_experiment(BOOK / "results" / "ablations" / "noise-mu-0" / "mountaincar")
    e = compare_first_success(
        [r for r in mu0 if r.config.agent == "gated"], [r for r in mu0 if r.config.agent == "baseline"]
    )
    assert (
        e.succeeded == (9, 0) and f"still does in 9 of 10 runs (Fisher's one-sided p = {e.share_p:.1g} within" in text
    )
    name, largest = max(
        ((n, r) for n, r in results if r.verdict == "inconclusive"), key=lambda nr: abs(nr[1].difference)
    )
    sentence = text.split("The largest of those differences is ")[1].split(".")[0]
    assert f"(`{name}`," in sentence and AGENT_WORDS[largest.agent] in sentence, sentence


#: How the README's prose names an agent kind.
AGENT_WORDS = {
    "baseline": "baseline",
    "forward_model": "forward-model agent",
    "meta_critic": "meta-critic agent",
    "gated": "gated agent",
}


def test_the_findings_set_the_landscape_grid_beside_the_papers_agents():
    """Once every run of ``book/results/landscape`` is complete, the findings carry chapter 10's table of the
    six kinds on the same seeds and one finding per new kind, recomputed here."""
    from minimm.analysis.endpoints import first_success
    from minimm.analysis.landscape import landscape_findings, landscape_table

    text = page_text("19_findings.py").replace("−", "-")
    landscape = load_experiment(BOOK / "results" / "landscape")
    assert landscape and all(r.complete for r in landscape), "book/results/landscape is not complete"
    seeds = {r.config.seed for r in landscape}
    beside = [r for r in load_experiment(BOOK / "results" / "mountaincar") if r.config.seed in seeds] + landscape
    kinds = ("baseline", "forward_model", "meta_critic", "gated", "rnd", "icm")
    for row in landscape_table(beside, kinds).splitlines():
        assert row in text, f"the findings lack the landscape table's row {row!r}"
    baseline_firsts = [first_success(r) for r in beside if r.config.agent == "baseline"]
    median = np.median([f for f in baseline_firsts if f is not None])
    assert f"| 20 of 30 | {median:g} |" in text if len(baseline_firsts) == 30 else True  # 196.5, never truncated
    for line in landscape_findings(beside, ("rnd", "icm")):
        assert " ".join(line.split()) in text, f"the findings lack {line!r}"
    reached = {
        kind: sum(first_success(r) is not None for r in landscape if r.config.agent == kind) for kind in ("rnd", "icm")
    }
    flat = " ".join(text.split())
    assert f"RND and ICM escape the idle trap in {reached['rnd']} and {reached['icm']} of 30 runs" in flat
