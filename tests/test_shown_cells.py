"""What a reader sees of a chapter's code: outside the exercises, no shown cell is only a check (asserts
on the chapter's own numbers, which the book keeps as regression tests, belong in cells whose input is
hidden), and no cell outside the exercises is tagged as an exercise's check."""

from __future__ import annotations

import re
from pathlib import Path

import jupytext
import pytest
import yaml

BOOK = Path(__file__).resolve().parent.parent / "book"
HIDDEN = {"hide-input", "remove-input", "hide-cell", "remove-cell"}


def chapters() -> list[Path]:
    toc = yaml.safe_load((BOOK / "_toc.yml").read_text())
    stems = [entry["file"] for part in toc["parts"] for entry in part["chapters"]]
    return [BOOK / f"{stem}.py" for stem in stems if (BOOK / f"{stem}.py").exists()]


def only_asserts(source: str) -> bool:
    """Whether every top-level statement of ``source`` (comments dropped) is an ``assert``."""
    lines = [line for line in re.sub(r"#.*", "", source).splitlines() if line.strip()]
    statements = [line for line in lines if not line.startswith((" ", "\t", ")", "]", "}"))]
    return bool(statements) and all(s.startswith("assert") for s in statements)


def test_only_asserts_tells_a_check_from_a_computation():
    assert only_asserts('assert x == 1  # the prose says so\nassert (y >\n        2), "why"')
    assert not only_asserts("z = f(x)\nassert z == 1")
    assert not only_asserts("# a comment only\n")


@pytest.mark.parametrize("path", chapters(), ids=lambda p: p.name)
def test_shown_cells_outside_the_exercises_are_not_bare_checks(path):
    in_exercises = False
    for cell in jupytext.read(path, fmt="py:percent").cells:
        if cell.cell_type == "markdown" and re.search(r"^## Exercises", cell.source, re.M):
            in_exercises = True
        if cell.cell_type != "code" or in_exercises:
            continue
        tags = set(cell.metadata.get("tags", []))
        assert "check" not in tags, f"{path.name}: a check outside the exercises: {cell.source[:60]!r}"
        if not tags & HIDDEN:
            assert not only_asserts(cell.source), (
                f"{path.name}: a shown cell of asserts only; hide its input: {cell.source[:60]!r}"
            )
