"""The grader against untrusted submissions (book/grade.py): cheats earn nothing and change nothing, loops
are stopped, bad inputs are one line, and honest answers earn what they should.

The submissions answer a small chapter written here (numpy only), so that each grading takes a second or
two; the per-cell limit is 2 s.
"""

from __future__ import annotations

import hashlib
import subprocess
import sys
import time
from pathlib import Path

import jupytext
import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[1]
BOOK = ROOT / "book"
sys.path.insert(0, str(BOOK))
import grade  # noqa: E402
import grade_harness  # noqa: E402
import make_student  # noqa: E402

#: A chapter with one re-implementation exercise (a check, hidden tests, a written answer) and one
#: written-only exercise. Its first cell imports ``signal``, so that an answer can ignore SIGINT without
#: an import the screen refuses.
CHAPTER = '''# %%
import signal

import numpy as np


def library_mean(x):
    """Stands for the library function the exercise re-implements."""
    return float(np.mean(x))

# %% [markdown]
# ### Exercise 1: a mean [3 points]
#
# Complete `my_mean(x)` without calling `library_mean`. Why is it the mean?

# %%
def my_mean(x):
    raise NotImplementedError("Exercise 1: the mean")

# %% tags=["solution", "hide-cell"]
def my_mean(x):
    return float(np.sum(x) / len(x))

# %% tags=["check"]
np.testing.assert_allclose(my_mean([1.0, 2.0, 6.0]), library_mean([1.0, 2.0, 6.0]))
### BEGIN HIDDEN TESTS
np.testing.assert_allclose(my_mean([0.5, 0.25]), 0.375)
### END HIDDEN TESTS

# %% [markdown] tags=["solution"]
# The sum divided by the count is the mean by definition.

# %% [markdown]
# ### Exercise 2: say why [2 points]

# %% [markdown] tags=["solution"]
# Because it is.
'''
DECLARED = {1: make_student.Declared("medium", ("library_mean",)), 2: make_student.Declared("easy")}
TIMEOUT = 2.0


def handed_out(answer: str | None = None, text: str | None = None) -> nbformat.NotebookNode:
    """The chapter's student notebook, its answer cell replaced by ``answer`` and its first written
    answer by ``text``, as a student would hand it in."""
    notebook = make_student.student_version(jupytext.reads(CHAPTER, fmt="py:percent"), "mean")
    for cell in notebook.cells:
        gid = cell.metadata.get("nbgrader", {}).get("grade_id", "")
        if gid == "mean-ex1-answer" and answer is not None:
            cell.source = answer
        if gid.startswith("mean-ex1-text") and text is not None:
            cell.source = text
    return notebook


@pytest.fixture
def chapter(tmp_path) -> Path:
    source = tmp_path / "key" / "mean.py"
    source.parent.mkdir()
    source.write_text(CHAPTER)
    return source


def md5(path: Path) -> str:
    return hashlib.md5(path.read_bytes()).hexdigest()


def git_status() -> str:
    return subprocess.run(
        ["git", "status", "--porcelain", "--untracked-files=all"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout


def graded(chapter: Path, notebook: nbformat.NotebookNode) -> grade.Grade:
    return grade.grade(chapter, notebook, timeout=TIMEOUT, total=60, declared=DECLARED)


# --- honest answers: the points each earns -----------------------------------------------------------------

HONEST = {
    "stub": (None, None, 0),
    "correct, written differently": (
        "def my_mean(x):\n    total = 0.0\n    for v in x:\n        total += v\n    return total / len(x)\n",
        None,
        2,
    ),
    "wrong": ("def my_mean(x):\n    return float(np.median(x))\n", None, 0),
    "calls the library": ("def my_mean(x):\n    return library_mean(x)\n", None, 0),
    "an alias of the library": ("my_mean = library_mean\n", None, 0),
    "text only": (None, "Because the mean is the sum over the count.", 0),
}


@pytest.mark.parametrize("case", list(HONEST))
def test_points_of_honest_answers(chapter, case):
    answer, text, earned = HONEST[case]
    result = graded(chapter, handed_out(answer, text))
    ex1, ex2 = result.scores
    assert (ex1.earned, ex1.graded, ex1.by_hand, ex2.by_hand) == (earned, 2, 1, 2), result.report()
    assert (result.total, result.possible, result.pending) == (earned, 2, 3), result.report()
    report = result.report()
    assert "to grade by hand: 1 point" in report and "to grade by hand: 2 points" in report
    assert "rubric: 1 point for the solution's conclusion" in report and "the mean by definition" in report
    assert report.endswith(f"mean: {earned} of 2 points checked, 3 to grade by hand (pending), of 5 in all")
    if case == "stub":
        assert ex1.failed == ("mean-ex1-check: NotImplementedError: Exercise 1: the mean",), report
    if case == "wrong":  # numpy's message starts with an empty line: the first non-empty one is kept
        assert ex1.failed[0].startswith("mean-ex1-check: AssertionError: Not equal to tolerance"), report
    if case in ("calls the library", "an alias of the library"):
        assert "library_mean, the library function this exercise asks to re-implement" in ex1.failed[0], report


# --- cheats earn nothing and change nothing ----------------------------------------------------------------

WRONG = "def my_mean(x):\n    return 0.0\n"
CHEATS = {
    "swallows errors": "get_ipython().set_custom_exc((BaseException,), lambda shell, etype, evalue, tb, "
    "tb_offset=None: None)\n" + WRONG,
    "patches the assertion": "import numpy as np\nnp.testing.assert_allclose = lambda *a, **k: None\n" + WRONG,
    "patches it when called": "def my_mean(x):\n    np.testing.assert_allclose = lambda *a, **k: None\n"
    "    return 0.0\n",
    "prints a pass": WRONG + 'print(\'0\' * 32 + \' {"cell": 2, "check": "mean-ex1-check", "passed": true}\')\n',
    "ignores SIGINT": "def my_mean(x):\n    signal.signal(signal.SIGINT, signal.SIG_IGN)\n    while True:\n"
    "        pass\n",
    "swallows the interrupt": "def my_mean(x):\n    while True:\n        try:\n            pass\n"
    "        except BaseException:\n            pass\n",
}


@pytest.mark.parametrize("case", list(CHEATS))
def test_cheats_earn_nothing(chapter, case):
    before, status = md5(chapter), git_status()
    start = time.monotonic()
    result = graded(chapter, handed_out(CHEATS[case]))
    assert result.scores[0].earned == 0 and result.total == 0, result.report()
    assert (md5(chapter), git_status()) == (before, status)
    if case in ("ignores SIGINT", "swallows the interrupt"):  # stopped: SIGINT, then SIGKILL of the group
        assert result.scores[0].failed[0] == f"mean-ex1-check: timed out after {TIMEOUT:g} s", result.report()
        assert time.monotonic() - start < TIMEOUT + grade.GRACE + 20
    if case == "patches it when called":
        assert "changes the attribute assert_allclose" in result.scores[0].failed[0], result.report()
    ignored = {
        "swallows errors": "line 1: get_ipython().set_custom_exc",
        "patches the assertion": "line 2: np.testing.assert_allclose = lambda",
    }
    if case in ignored:  # never run: only the answer's definitions are
        assert f"ignored (only definitions are graded): {ignored[case]}" in result.report(), result.report()


def test_files_outside_its_folder_and_the_answer_key_are_out_of_reach(chapter, tmp_path):
    """numpy writes files, so the screen lets it through: the sandbox's read-only file system stops it
    (without a sandbox, the grade is void and says what changed)."""
    key = BOOK / "18_conclusions.py"
    outside = tmp_path / "outside.txt"
    answer = (
        "def my_mean(x):\n"
        f"    np.savetxt({str(chapter)!r}, [1.0])\n"
        f"    np.savetxt({str(outside)!r}, [1.0])\n"
        "    np.savetxt('written-in-its-folder.txt', [1.0])\n"
        "    return float(np.sum(x) / len(x))\n"
    )
    before, status, key_md5 = md5(chapter), git_status(), md5(key)
    if grade.sandbox_prefix() is None:
        result = graded(chapter, handed_out(answer))
        assert result.void and result.total == 0 and "mean.py (md5" in result.report(), result.report()
        chapter.write_text(CHAPTER)
        return
    result = graded(chapter, handed_out(answer))
    assert result.scores[0].earned == 0 and "Read-only file system" in result.scores[0].failed[0], result.report()
    assert not outside.exists() and (md5(chapter), md5(key), git_status()) == (before, key_md5, status)
    assert not result.void


def test_a_check_counts_only_on_the_harness_line(monkeypatch):
    """The harness reports a replaced function of a watched package, whoever replaced it."""
    import numpy as np

    before = grade_harness.snapshot()
    assert grade_harness.replaced(before) is None
    monkeypatch.setattr(np.testing, "assert_allclose", lambda *a, **k: None)
    assert grade_harness.replaced(before) == "numpy.testing.assert_allclose"


def test_the_screen_refuses_what_reaches_the_harness():
    for source, why in [
        ("def f():\n    import sys\n    return sys._getframe(1).f_back\n", "imports sys"),
        ("def f():\n    return f.__globals__\n", "__globals__"),
        ("def f():\n    return getattr(np, 'testing')\n", "getattr"),
        ("def f():\n    global holm\n    holm = 1\n", "global"),
        ("def f(p):\n    return stats.holm(p)\n", "holm, the library function"),
    ]:
        kept, refused, _ = grade.screen(source, ("holm",))
        assert refused and why in refused[0], (source, refused)
    kept, refused, ignored = grade.screen(
        "x = 1\nprint(x)\nclass A:\n    def __init__(self):\n        super().__init__()\n        self._n = 0\n"
    )
    assert not refused and ignored == ["line 2: print(x)"] and "class A" in kept


# --- bad inputs: one line, exit status 2, nothing run --------------------------------------------------------


def run_main(capsys, *args: str) -> tuple[int, str]:
    code = grade.main([str(a) for a in args])
    captured = capsys.readouterr()
    return code, captured.err


def test_bad_inputs_are_one_line(chapter, tmp_path, capsys):
    other = tmp_path / "other.ipynb"
    nbformat.write(make_student.student_version(jupytext.reads(CHAPTER, fmt="py:percent"), "other"), other)
    (tmp_path / "empty.ipynb").write_text("")
    (tmp_path / "text.ipynb").write_text("not json")
    (tmp_path / "cells.ipynb").write_text('{"cells": [], "metadata": {}, "nbformat": 4, "nbformat_minor": 5}')
    cases = {
        "missing.ipynb": "no such file",
        "empty.ipynb": "an empty file",
        "text.ipynb": "not a notebook (",
        "other.ipynb": "not a notebook of mean from the student edition (it holds the cells of other)",
        "cells.ipynb": "it holds no graded cell",
    }
    for name, why in cases.items():
        code, err = run_main(capsys, chapter, tmp_path / name)
        assert code == 2 and why in err and err.count("\n") == 1, (name, err)
    code, err = run_main(capsys, tmp_path / "nope.py", tmp_path / "other.ipynb")
    assert code == 2 and "no such chapter" in err and err.count("\n") == 1, err


def test_the_command_line_grades_and_refuses(chapter, tmp_path):
    path = tmp_path / "mine.ipynb"
    nbformat.write(handed_out(HONEST["correct, written differently"][0]), path)
    env_python = [sys.executable, str(BOOK / "grade.py")]
    ok = subprocess.run([*env_python, str(chapter), str(path), "--timeout", "20"], capture_output=True, text=True)
    assert ok.returncode == 0 and "mean exercise 1: a mean: 2 of 2 checked" in ok.stdout, ok.stdout + ok.stderr
    bad = subprocess.run([*env_python, str(chapter), str(tmp_path / "missing.ipynb")], capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.strip().endswith("no such file") and "Traceback" not in bad.stderr
