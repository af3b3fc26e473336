"""The results chapters and the README say what was found: no conditional or "so far" prose on a finished
grid, and no verdict word outside the three (supported, opposite (significant), inconclusive).

A chapter may keep such phrases only while a grid it reads is genuinely partial: the test reads that
grid's records and lifts the exemption the day every run is complete.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from minimm.paper.facts import PAPER_EPISODES
from minimm.run.records import load_experiment

ROOT = Path(__file__).resolve().parents[1]
BOOK = ROOT / "book"

#: Phrases that hedge on a grid's state or use a verdict word of old: "If the printout shows…" (the
#: chapter should say what it shows), "If the grid is partial…", "so far", "contradicted" (a wrong sign at
#: p = 1 is not a contradiction), "not borne out".
FORBIDDEN = ("if the printout", "if the grid", "so far", "contradict", "borne out")

#: The pages that state results, each with the environments whose grids it reads.
PAGES = {
    "08_mountaincar.py": ("mountaincar",),
    "09_lunarlander.py": ("lunarlander",),
    "10_halfcheetah.py": ("halfcheetah",),
    "12_conclusions.py": ("mountaincar", "lunarlander", "halfcheetah"),
    "../README.md": ("mountaincar", "lunarlander", "halfcheetah"),
}

#: Pages allowed the phrases while one of their grids is partial (Half Cheetah: 1,500 of 6,000 episodes).
MAY_HEDGE = {"10_halfcheetah.py": ("halfcheetah",)}


def partial(env: str) -> bool:
    """Whether the committed grid of an environment has a run short of the paper's episodes."""
    runs = load_experiment(BOOK / "results" / env)
    return not runs or any(r.episodes < PAPER_EPISODES[env] for r in runs)


def hits(text: str) -> list[str]:
    found = []
    for n, line in enumerate(text.splitlines(), 1):
        for phrase in FORBIDDEN:
            if phrase in line.lower():
                found.append(f"line {n}: {phrase!r} in {line.strip()[:100]}")
    return found


@pytest.mark.parametrize("page", sorted(PAGES))
def test_results_pages_say_what_was_found(page):
    text = (BOOK / page).read_text()
    exempt = any(partial(env) for env in MAY_HEDGE.get(page, ()))
    if exempt:
        pytest.skip(f"{page} reads a grid still training: {MAY_HEDGE[page]}")
    assert not hits(text), f"{page} hedges on a finished grid or uses an old verdict word:\n" + "\n".join(hits(text))


def test_the_exemption_is_for_a_partial_grid_only():
    # Half Cheetah is partial as committed; the day it is complete chapter 10 loses its exemption.
    assert partial("halfcheetah")
    assert not partial("mountaincar") and not partial("lunarlander")
    assert hits("the runs so far") and hits("If the printout shows it") and not hits("the sofa")


def test_a_list_of_seeds_never_prints_like_a_count():
    # "crash loops [4] of 5 runs": a seed list formatted where a number belongs
    for page in ("08_mountaincar.py", "09_lunarlander.py", "10_halfcheetah.py", "12_conclusions.py"):
        assert not re.search(r"\{[a-z_]*seeds\} of", (BOOK / page).read_text()), page
