"""The book's table of contents and sources agree, and no generated notebook is committed."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BOOK = ROOT / "book"
sys.path.insert(0, str(BOOK))
from make_notebooks import chapters  # noqa: E402

NOT_CHAPTERS = {
    "make_notebooks.py",
    "make_student.py",
    "nbval_executed.py",
    "nbval_longest_first.py",
    "grade.py",
    "grade_harness.py",
}  # the book's tools


def test_every_chapter_in_the_toc_exists():
    missing = [p.name for p in chapters() if not p.exists()]
    assert not missing, f"_toc.yml lists chapters with no source: {missing}"


def test_every_source_is_in_the_toc():
    listed = {p.name for p in chapters()}
    sources = {p.name for p in BOOK.glob("*.py")} - NOT_CHAPTERS
    assert sources <= listed, f"chapter sources missing from _toc.yml: {sorted(sources - listed)}"


def test_sources_are_py_percent_notebooks():
    for p in chapters():
        if p.exists():
            head = p.read_text().splitlines()[:12]
            assert any("format_name: percent" in line for line in head), f"{p.name} has no jupytext percent header"


def test_no_generated_notebook_is_committed():
    try:
        tracked = subprocess.run(
            ["git", "ls-files", "*.ipynb"], cwd=ROOT, capture_output=True, text=True, check=True
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    assert tracked.strip() == "", f"generated notebooks are committed: {tracked.split()}"
