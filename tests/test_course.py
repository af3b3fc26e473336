"""The book as a course: its table of contents in parts, the pages a course needs, the student notebooks
without solutions, the exercise convention, grading a student's notebook, the bibliography, and an HTML
build that loads no remote script.

The build test runs Jupyter Book on the real sources with execution off (the chapters are executed by
nbval in `make test`, and in full by `make book`), so it checks what the site loads, not what it computes.
"""

from __future__ import annotations

import base64
import html as html_lib
import math
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import jupytext
import nbformat
import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
BOOK = ROOT / "book"
sys.path.insert(0, str(BOOK))
import grade  # noqa: E402
import make_student  # noqa: E402
from make_notebooks import chapters, toc_entries, toc_files  # noqa: E402

from minimm.analysis.aggregate import iqm, probability_of_improvement  # noqa: E402
from minimm.analysis.statistics import (  # noqa: E402
    bootstrap_ci,
    detectable_difference,
    holm,
    permutation_test,
    welch_interval,
    welch_t_test,
)
from minimm.analysis.verdicts import intersection_union  # noqa: E402


def toc() -> dict:
    return yaml.safe_load((BOOK / "_toc.yml").read_text())


def part(caption: str) -> list[str]:
    for p in toc()["parts"]:
        if p["caption"] == caption:
            return [entry["file"] for entry in p["chapters"]]
    raise AssertionError(f"_toc.yml has no part {caption!r}; parts: {[p['caption'] for p in toc()['parts']]}")


# --- structure -------------------------------------------------------------------------------------------

LANDSCAPE = "The intrinsic-motivation landscape"


def test_toc_is_in_four_parts():
    captions = [p["caption"] for p in toc()["parts"]]
    assert captions == ["Foundations", LANDSCAPE, "The paper's results", "Appendices"], captions
    assert "chapters" not in toc(), "with parts, every chapter belongs to a part"
    assert part("Foundations") == [
        "01_environments",
        "02_bandits",
        "03_rl_bridge",
        "04_toy_exploration",
        "05_ddpg",
        "06_forward_model",
        "07_meta_critic",
        "08_gating",
    ]
    assert part(LANDSCAPE) == ["09_landscape", "10_rnd_icm", "11_related_work"]
    assert part("The paper's results") == [
        "12_visual_analysis",
        "13_compare_agents",
        "14_mountaincar",
        "15_mountaincar_gap",
        "16_lunarlander",
        "17_halfcheetah",
        "18_conclusions",
        "19_findings",
    ]


def test_appendices_are_lettered_in_order():
    entries = next(p for p in toc()["parts"] if p["caption"] == "Appendices")["chapters"]
    letters = [entry.get("title", "")[:3] for entry in entries]
    assert letters == [f"{chr(ord('A') + k)}. " for k in range(len(entries))], (
        f"the sidebar titles of the appendices must read A., B., C., ... in order: {letters}"
    )
    titled = {entry["file"]: entry["title"] for entry in entries}
    for stem, letter in (("appendix_e_population", "E"), ("appendix_f_scale", "F")):
        heading = next(line for line in (BOOK / f"{stem}.py").read_text().splitlines() if line.startswith("# # "))
        assert titled[stem].startswith(f"{letter}. ") and heading.startswith(f"# # {letter}. "), (
            f"appendix {letter}'s page is headed by its letter: {heading}"
        )


def test_appendices_hold_the_course_pages():
    appendices = part("Appendices")
    for page in (
        "appendix_e_population",
        "appendix_f_scale",
        "appendix_settings",
        "notation",
        "references",
        "api",
        "course_map",
        "launch",
    ):
        assert page in appendices, f"{page} is not in the appendices: {appendices}"


def test_every_toc_entry_has_a_source():
    missing = [p.name for p in toc_files() if not p.exists()]
    assert not missing, f"_toc.yml lists pages with no source: {missing}"
    assert len(toc_files()) == len(toc_entries())


def test_only_py_chapters_become_notebooks():
    names = [p.name for p in chapters()]
    assert names[0] == "preface.py" and "18_conclusions.py" in names
    assert all(name.endswith(".py") for name in names)
    assert not {"notation.py", "references.py", "api.py", "course_map.py"} & set(names)
    md_pages = {p.stem for p in toc_files() if p.suffix == ".md"}
    assert {"notation", "references", "api", "course_map", "launch", "13_compare_agents", "11_related_work"} <= md_pages


# --- the exercise convention and `make student` ----------------------------------------------------------

TOY_CHAPTER = """# %% [markdown]
# ## Quiz
#
# 1. What is 3 squared?
# 2. And 4 squared?
# 3. Is squaring linear?

# %% [markdown] tags=["quiz-answers"]
# :::{admonition} Answers
# :class: dropdown
# 1. Nine.
# 2. Sixteen.
# 3. No: (2x)² = 4x².
# :::

# %% [markdown]
# ### Exercise 1: a square [3 points]
#
# Complete `square(x)`.

# %%
def square(x):
    raise NotImplementedError

# %% tags=["solution", "hide-cell"]
def square(x):
    return x * x

# %% tags=["check"]
assert square(3) == 9
### BEGIN HIDDEN TESTS
assert square(-7) == 49, "the answer is -7 * -7"
### END HIDDEN TESTS

# %% [markdown] tags=["solution"]
# A text answer.

# %% [markdown]
# ### Exercise 2 (project): say why [10 points]

# %% [markdown] tags=["solution"]
# Because it is.
"""


def toy() -> "jupytext.NotebookNode":
    return jupytext.reads(TOY_CHAPTER, fmt="py:percent")


def test_student_version_drops_solutions_quiz_answers_and_hidden_tests():
    notebook = toy()
    student = make_student.student_version(notebook, "toy")
    sources = [c.source for c in student.cells]
    assert len(student.cells) == 7, sources  # quiz, heading, stub, check, answer, heading, answer
    assert "raise NotImplementedError" in sources[2]
    assert sources[3] == "assert square(3) == 9\n" + make_student.HIDDEN_NOTE
    text = "\n".join(sources)
    for answer in ("return x * x", "text answer", "Because it is", "Nine.", "Sixteen", "-7 * -7", "HIDDEN TESTS"):
        assert answer not in text, f"{answer!r} is left in the student version"
    assert sources.count(make_student.ANSWER_HERE) == 2, "each text answer becomes an empty answer cell"
    assert len(notebook.cells) == 9, "the original is left as it was"
    assert "square(-7)" in notebook.cells[5].source


def test_student_version_carries_nbgrader_metadata_and_points():
    cells = make_student.student_version(toy(), "toy").cells
    meta = [c.metadata.get("nbgrader") for c in cells]
    stub, check, answer, project = meta[2], meta[3], meta[4], meta[6]
    assert stub["solution"] and not stub["grade"] and not stub["locked"], "the stub is where the student answers"
    assert (
        check["grade"] and check["locked"] and not check["solution"] and check["points"] == 3 - make_student.TEXT_POINTS
    ), check
    assert answer["grade"] and answer["solution"] and answer["points"] == make_student.TEXT_POINTS, (
        "a discussion beside a checked exercise is graded by hand and earns points of its own"
    )
    assert project["grade"] and project["solution"] and project["points"] == 10, (
        "a text-only exercise is graded by hand"
    )
    ids = [m["grade_id"] for m in meta if m]
    assert len(ids) == len(set(ids)) == 4, ids


def test_student_version_keeps_demo_outputs_and_drops_check_outputs():
    notebook = toy()
    demo = jupytext.reads("# %%\nprint('demo')\n", fmt="py:percent").cells[0]
    demo.outputs = [nbformat.v4.new_output("stream", name="stdout", text="DEMO OUTPUT")]
    notebook.cells.insert(0, demo)
    notebook.cells[6].outputs = [nbformat.v4.new_output("stream", name="stdout", text="the answer is 9")]
    kept = make_student.student_version(notebook, "toy", keep_outputs=True)
    assert kept.cells[0].outputs[0]["text"] == "DEMO OUTPUT"
    assert all(c.outputs == [] for c in kept.cells if "check" in make_student.tags(c))
    assert make_student.student_version(notebook, "toy").cells[0].outputs == [], (
        "notebooks for students carry no outputs"
    )


def test_survey_counts_and_flags_breaks_of_the_convention():
    good = make_student.survey(toy())
    assert (good.checks, good.solutions, good.problems) == (1, 3, ())
    assert [(ex.number, ex.points, ex.project, ex.checks) for ex in good.exercises] == [
        (1, 3, False, 1),
        (2, 10, True, 0),
    ]
    assert (good.points, good.quiz_questions) == (13, 3)
    # a check with no solution before it, and a cell that is both
    bad = jupytext.reads(
        '# %% tags=["check"]\nassert True\n\n# %% tags=["solution", "check"]\nx = 1\n', fmt="py:percent"
    )
    found = make_student.survey(bad, "bad")
    assert found.checks == 2
    assert any("no 'solution' cell before it" in p for p in found.problems)
    assert any("tagged both" in p for p in found.problems)
    # no points, an unclosed hidden block, a quiz with one answer missing, hidden tests outside a check
    broken = TOY_CHAPTER.replace(" [3 points]", "").replace("### END HIDDEN TESTS\n", "").replace("# 3. No", "# No")
    broken += "\n# %%\n### BEGIN HIDDEN TESTS\n### END HIDDEN TESTS\n"
    problems = make_student.survey(jupytext.reads(broken, fmt="py:percent"), "broken").problems
    for expected in ("states no points", "never closed", "3 quiz questions but 2 answers", "outside a 'check' cell"):
        assert any(expected in p for p in problems), f"no problem says {expected!r}: {problems}"


def test_chapters_follow_the_exercise_convention():
    problems = []
    for source in chapters():
        notebook = jupytext.read(source, fmt="py:percent")
        problems += make_student.survey(notebook, source.name).problems
        for index, cell in enumerate(notebook.cells):
            t = make_student.tags(cell)
            if "solution" in t and cell.cell_type == "code" and "hide-cell" not in t:
                problems.append(
                    f"{source.name} cell {index}: a solution code cell without 'hide-cell' shows in the HTML"
                )
    assert not problems, "\n".join(problems)


def test_every_chapter_has_a_quiz_and_points():
    for source in chapters():
        if source.stem == "preface":
            continue
        found = make_student.survey(jupytext.read(source, fmt="py:percent"), source.name)
        assert 3 <= found.quiz_questions <= 5, f"{source.name}: {found.quiz_questions} quiz questions (3 to 5)"
        assert found.exercises and all(ex.points > 0 for ex in found.exercises), (
            f"{source.name}: exercises without points"
        )


# Strings of the solutions that reviewers found in the student notebooks' checks, intros and summaries
# (book-review §2.2): the formula behind a check, or the answer in the prose.
SPOILERS = {
    "07_meta_critic": ["e_noise.mean()", "forty times", "(3 + math.sqrt(5)) / 2"],
    "06_forward_model": ["(it does not)"],
    "08_gating": [
        "(r_i_run * surprise_won).sum(0)",
        'threshold="within"))',
        "gated_reward(e_run, r_imc_run, 1.0, eps)",
    ],
    "12_visual_analysis": ["seen_so_far"],
    "18_conclusions": ["pooled.mean() - base.mean()"],
    "01_environments": ["(25-50 steps) should bring most cars"],
    "03_rl_bridge": ["0.5 + 0.5 * (1.0 + 0.9 * 0.2 - 0.5)"],
    "04_toy_exploration": [
        "falls towards 0",
        "about log 8",
        "torch.tanh(surprise_reward(err_t, est_t, 0.01)) > torch.tanh(err_t)",
    ],
}


def test_make_student_writes_every_chapter_without_solutions(tmp_path):
    report = make_student.main(tmp_path)
    written = sorted(p.stem for p in tmp_path.glob("*.ipynb"))
    assert written == sorted(p.stem for p in chapters())
    for stem, found in report:
        notebook = jupytext.read(tmp_path / f"{stem}.ipynb")
        tags = [make_student.tags(c) for c in notebook.cells]
        assert not any("solution" in t or "quiz-answers" in t for t in tags), f"{stem}: a solution cell is left"
        assert sum("check" in t for t in tags) == found.checks, f"{stem}: a check cell was lost"
        text = "\n".join(c.source for c in notebook.cells)
        assert make_student.BEGIN_HIDDEN not in text and make_student.END_HIDDEN not in text
        source = jupytext.read(BOOK / f"{stem}.py", fmt="py:percent")
        for cell in source.cells:  # no line of a solution's body is left, unless the stub or the text has it
            if "solution" in make_student.tags(cell) and cell.cell_type == "code":
                body = [line.strip() for line in cell.source.splitlines() if line.strip().startswith("return ")]
                leaked = [line for line in body if len(line) > 24 and line in text]  # short returns recur in demos
                assert not leaked, f"{stem}: solution lines in the student notebook: {leaked}"
        for spoiler in SPOILERS.get(stem, []):
            assert spoiler not in text, f"{stem}: the student notebook gives away {spoiler!r}"
        points = sum(c.metadata.get("nbgrader", {}).get("points", 0) for c in notebook.cells)
        assert math.isclose(points, found.points), f"{stem}: the graded cells carry {points} of {found.points} points"
        for ex in (ex for ex in found.exercises if ex.project and ex.checks):  # the rubric's checked part
            graded = {
                c.metadata["nbgrader"]["grade_id"]: c.metadata["nbgrader"].get("points", 0)
                for c in notebook.cells
                if c.metadata.get("nbgrader", {}).get("grade")
            }
            checked = sum(v for k, v in graded.items() if k.startswith(f"{stem}-ex{ex.number}-check"))
            assert math.isclose(checked, make_student.PROJECT_CHECKED_POINTS), (
                f"{stem} exercise {ex.number}: a project's checks carry {checked} points, the rubric's checked part 2"
            )
    assert "| 07_meta_critic | 1: how wrong must" in (tmp_path / "POINTS.md").read_text()


PNG_1X1 = base64.b64decode(
    "iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mNk+M9QDwADhgGAWjR9awAAAABJRU5ErkJggg=="
)


def test_student_html_holds_no_solution_and_no_check_output(tmp_path):
    """The student HTML of one real chapter, built from a stand-in for the instructor's executed notebook
    (the real execution is too slow for a test): demo outputs stay, figures carry their cells' alt text
    (myst-nb's ``mystnb.image.alt``), check outputs, solutions and quiz answers go."""
    stem = "07_meta_critic"
    executed = tmp_path / "executed"
    executed.mkdir()
    notebook = make_student.read_chapter(BOOK / f"{stem}.py")
    png = base64.b64encode(PNG_1X1).decode()
    alts = []
    for cell in notebook.cells:
        if cell.cell_type == "code":
            t = make_student.tags(cell)
            text = "CHECK SAYS rho = 2.618033988749895" if "check" in t else "DEMO OUTPUT STAYS"
            cell.outputs = [nbformat.v4.new_output("stream", name="stdout", text=text)]
            if "alt" in cell.metadata.get("mystnb", {}).get("image", {}):  # a figure: its PNG and alt text
                cell.outputs.append(nbformat.v4.new_output("display_data", data={"image/png": png}))
                alts.append(cell.metadata["mystnb"]["image"]["alt"])
    nbformat.write(notebook, executed / f"{stem}.ipynb")
    toc = {"format": "jb-book", "root": "preface", "chapters": [{"file": stem}]}
    source = make_student.student_book(tmp_path / "book", executed, [BOOK / "preface.py", BOOK / f"{stem}.py"], toc)
    html = make_student.build_html(source, tmp_path / "out")
    page = (html / f"{stem}.html").read_text()
    assert "DEMO OUTPUT STAYS" in page, "the demo cells' outputs are kept"
    assert "2.618033988749895" not in page, "a check's output is left"
    for answer in ("(3 + math.sqrt(5)) / 2", "the square of the golden ratio", "BEGIN HIDDEN", "e_noise.mean()"):
        assert answer not in page, f"the student HTML gives away {answer!r}"
    assert "student edition" in (html / "index.html").read_text() or "student edition" in page
    shown = [html_lib.unescape(a) for a in re.findall(r'<img[^>]*\balt="([^"]*)"', page)]
    assert alts and all(alt in shown for alt in alts), f"the figures' alt texts {alts} are not the images' {shown}"


def test_makefile_has_a_student_target():
    makefile = (ROOT / "Makefile").read_text()
    assert re.search(r"^student:", makefile, re.M), "no `make student` target"
    assert "book/make_student.py" in makefile
    assert re.search(r"^grade:", makefile, re.M) and "book/grade.py" in makefile, "no `make grade` target"


# --- instructor-only material of the pages, and their quizzes ---------------------------------------------


def test_student_page_drops_instructor_only_blocks():
    text = (
        "# A page\n\nFor everyone.\n\n"
        + make_student.BEGIN_INSTRUCTOR
        + "\n## Answers\n\nThe key.\n"
        + make_student.END_INSTRUCTOR
        + "\n\nFor everyone too.\n"
    )
    kept, problems = make_student.student_page(text)
    assert problems == [] and "For everyone." in kept and "For everyone too." in kept
    assert "The key" not in kept and "Answers" not in kept and "INSTRUCTOR" not in kept
    assert kept.endswith("\n")
    unclosed = make_student.page_survey(text.replace(make_student.END_INSTRUCTOR, ""), "unclosed").problems
    assert any("never closed" in p for p in unclosed), unclosed


def test_page_quizzes_keep_their_answers_for_the_instructor():
    quiz = "## Quiz\n\n1. One?\n2. Two?\n3. Three?\n\n"
    answers = make_student.BEGIN_INSTRUCTOR + "\n:::{admonition} Answers\n:class: dropdown\n1. A.\n2. B.\n3. C.\n:::\n"
    good = make_student.page_survey(quiz + answers + make_student.END_INSTRUCTOR + "\n", "good")
    assert (good.quiz_questions, good.problems) == (3, ())
    assert any("no instructor-only block" in p for p in make_student.page_survey(quiz, "bare").problems)
    short = make_student.page_survey(quiz + answers.replace("3. C.\n", "") + make_student.END_INSTRUCTOR, "short")
    assert any("3 quiz questions but 2 answers" in p for p in short.problems), short.problems
    for page in sorted(BOOK.glob("*.md")):
        found = make_student.page_survey(page.read_text(), page.name)
        assert not found.problems, found.problems
    assert 3 <= make_student.page_survey((BOOK / "13_compare_agents.md").read_text()).quiz_questions <= 5, (
        "the statistics page, a meeting's reading (course_map.md, meeting 10), has a quiz of 3 to 5 questions"
    )


def test_student_book_drops_reference_outcomes_and_quiz_answers(tmp_path):
    toc = {"format": "jb-book", "root": "preface", "chapters": [{"file": "course_map"}, {"file": "13_compare_agents"}]}
    out = make_student.student_book(tmp_path / "book", None, [BOOK / "preface.py"], toc)
    for page, secret, kept in (
        ("course_map.md", "What the instructor can expect", "### Rubric (10 points)"),
        ("course_map.md", "resting_point(0)", "## Meetings"),
        ("13_compare_agents.md", "count one run's luck many times over", "## Quiz"),
    ):
        instructor, student = (BOOK / page).read_text(), (out / page).read_text()
        assert secret in instructor, f"the instructor's {page} no longer says {secret!r}: update this test"
        assert secret not in student, f"the student edition's {page} gives away {secret!r}"
        assert kept in student, f"the student edition's {page} lost {kept!r}"
        assert "INSTRUCTOR ONLY" not in student
    assert "### Reference outcomes" not in (out / "course_map.md").read_text()
    assert (out / "course_map.md").read_text() == (BOOK / "course_map.md").read_text().split(
        make_student.BEGIN_INSTRUCTOR
    )[0], "the student's course map is the instructor's up to the reference outcomes"


# --- grading a submission (book/grade.py) ----------------------------------------------------------------


def test_grade_runs_the_instructors_checks_and_the_students_answer():
    instructor = toy()
    student = make_student.student_version(instructor, "toy")
    [check] = [c for c in student.cells if "check" in make_student.tags(c)]
    assert "square(-7)" not in check.source
    check.source = "pass  # a student who empties the check"
    [stub] = [c for c in student.cells if c.metadata.get("nbgrader", {}).get("grade_id") == "toy-ex1-answer"]
    stub.source = "def square(x):\n    return x ** 2\n"
    part = grade.parts(instructor, "toy")[1]
    cells = grade.program(instructor, part, grade.answers(student, "toy", 1)[0], part.checks[-1][0])
    assert [c["kind"] for c in cells] == ["answer", "check"], cells
    assert cells[0]["source"] == stub.source and "raise NotImplementedError" not in str(cells)
    assert "assert square(3) == 9" in cells[1]["source"] and "square(-7)" in cells[1]["source"]
    assert "return x * x" not in str(cells), "the solution is left out"


GRADED = "18_conclusions"
#: Two wrong answers to chapter 18's exercises: 1's leaves the p-values uncorrected, which its check
#: catches; 2's passes the check the student sees and fails only its hidden tests.
WRONG = {
    "holm_adjust": "def holm_adjust(p_values):\n    return np.asarray(p_values, dtype=float)\n",
    "pooled_vs_baseline": "def pooled_vs_baseline(runs, n):\n    return 0.0, 0.5, 0.5\n",
}


def fill_in_solutions(instructor: nbformat.NotebookNode) -> None:
    """Give each exercise's stub the source of the solution cell right after it, as a student who solved
    every exercise would hand it in (the student edition then drops the solution cells)."""
    for before, cell in zip(instructor.cells, instructor.cells[1:]):
        if "solution" in make_student.tags(cell) and cell.cell_type == "code":
            before.source = cell.source


def submission(solved: bool, wrong: dict[str, str] | None = None) -> nbformat.NotebookNode:
    """Chapter 18's student notebook as handed out, or with the instructor's solutions in its answer cells
    (``solved``); ``wrong`` replaces the answer cell that defines a function (its name) by a source."""
    instructor = make_student.read_chapter(BOOK / f"{GRADED}.py")
    if solved:
        fill_in_solutions(instructor)
    student = make_student.student_version(instructor, GRADED)
    for name, source in (wrong or {}).items():
        [cell] = [
            c
            for c in student.cells
            if c.metadata.get("nbgrader", {}).get("solution") and c.cell_type == "code" and f"def {name}(" in c.source
        ]
        cell.source = source
    return student


@pytest.mark.parametrize("case, earned", [("handed out", [0, 0, 0]), ("solved", [2, 2, 3]), ("two wrong", [0, 0, 3])])
def test_grade_scores_each_exercise(tmp_path, case, earned):
    """The student edition as handed out scores nothing, the instructor's solutions score every point, and
    a wrong answer loses its exercise's points, not the others', also where only the hidden tests catch it."""
    notebook = submission(solved=case != "handed out", wrong=WRONG if case == "two wrong" else None)
    path = tmp_path / f"{GRADED}.ipynb"
    nbformat.write(notebook, path)
    result = grade.grade(BOOK / f"{GRADED}.py", path)
    assert [s.earned for s in result.scores] == earned, result.report()
    assert (result.total, result.possible, result.pending) == (sum(earned), 7, 3), result.report()
    assert result.report().endswith(
        f"{GRADED}: {sum(earned)} of 7 points checked, 3 to grade by hand (pending), of 10 in all"
    ), result.report()
    if case == "handed out":
        assert all("NotImplementedError" in s.failed[0] for s in result.scores), result.report()
    if case == "two wrong":
        assert "AssertionError" in result.scores[1].failed[0], "exercise 2's hidden tests did not run"


#: A chapter with a checked exercise, a project with a check, and a text-only exercise.
PROJECT_CHAPTER = (
    TOY_CHAPTER.split("# %% [markdown]\n# ### Exercise 2")[0]
    + """# %% [markdown]
# ### Exercise 2 (project): cubes [10 points]

# %%
def cube(x):
    raise NotImplementedError

# %% tags=["solution", "hide-cell"]
def cube(x):
    return x ** 3

# %% tags=["check"]
assert cube(2) == 8

# %% [markdown]
# ### Exercise 3: say why [2 points]

# %% [markdown] tags=["solution"]
# Because it is.
"""
)


@pytest.mark.parametrize("solved", [False, True])
def test_grade_gives_a_project_its_checked_part(tmp_path, solved):
    """A project's passing check earns the rubric's checked part and leaves the rest to the instructor; an
    exercise with no check is wholly graded by hand."""
    source = tmp_path / "toy.py"
    source.write_text(PROJECT_CHAPTER)
    instructor = make_student.read_chapter(source)
    if solved:
        fill_in_solutions(instructor)
    result = grade.grade(source, make_student.student_version(instructor, "toy"), timeout=120)
    checked, text = make_student.PROJECT_CHECKED_POINTS, make_student.TEXT_POINTS
    assert [(s.points, s.graded, s.by_hand) for s in result.scores] == [
        (3, 3 - text, text),
        (10, checked, 10 - checked),
        (2, 0, 2),
    ]
    assert [s.earned for s in result.scores] == ([3 - text, checked, 0] if solved else [0, 0, 0]), result.report()
    assert (result.possible, result.pending) == (3 - text + checked, text + 10 - checked + 2)
    lines = [line for line in result.report().splitlines() if line.startswith("toy exercise")]
    assert lines[1] == (
        f"toy exercise 2: cubes: {checked if solved else 0} of {checked} checked; "
        f"to grade by hand: {10 - checked} points"
    )
    assert lines[2] == "toy exercise 3: say why: to grade by hand: 2 points"
    assert (result.scores[1].failed == ()) == solved, result.report()
    assert solved or "NotImplementedError" in result.scores[1].failed[0], result.report()


# --- bibliography ----------------------------------------------------------------------------------------

REQUIRED_KEYS = {
    "pechac2020",
    "silver2014",
    "lillicrap2016",
    "fujimoto2018",
    "uhlenbeck1930",
    "pathak2017",
    "burda2019",
    "schmidhuber1991",
    "vandermaaten2008",
    "lloyd1982",
    "macqueen1967",
    # the landscape (chapters 9 and 10, 11_related_work.md)
    "burda2018",
    "achiam2017",
    "itti2009",
    "schmidhuber2010",
    "oudeyer2007",
    "oudeyer2007iac",
    "houthooft2016",
    "klyubin2005",
    "mohamed2015",
    "bellemare2016",
    "strehl2008",
    "pathak2019",
    # beyond the paper's map (11_related_work.md), the statistics (13_compare_agents.md)
    "badia2020ngu",
    "badia2020agent57",
    "ecoffet2021",
    "newcombe1998",
}


def bib_keys() -> set[str]:
    return set(re.findall(r"^@\w+\{([^,\s]+),", (BOOK / "references.bib").read_text(), re.M))


def test_bibliography_holds_the_works_the_book_builds_on():
    assert REQUIRED_KEYS <= bib_keys(), f"missing from references.bib: {sorted(REQUIRED_KEYS - bib_keys())}"
    assert "{bibliography}" in (BOOK / "references.md").read_text()
    config = yaml.safe_load((BOOK / "_config.yml").read_text())
    assert config["bibtex_bibfiles"] == ["references.bib"]


def test_every_citation_names_an_entry():
    cited = set()
    for page in toc_files():
        for roles in re.findall(r"\{cite(?::[a-z]+)?\}`([^`]+)`", page.read_text()):
            cited |= {key.strip() for key in roles.split(",")}
    assert cited, "the book cites nothing"
    assert cited <= bib_keys(), f"cited but not in references.bib: {sorted(cited - bib_keys())}"


# --- "How we compare agents" states what the library computes ---------------------------------------------


def test_compare_agents_worked_example_matches_the_library():
    # transcribed from book/13_compare_agents.md, "A worked example"
    a, b = np.array([82, 90, 75, 88, 85.0]), np.array([60, 72, 55, 80, 63.0])
    text = (BOOK / "13_compare_agents.md").read_text()
    assert "(82, 90, 75, 88, 85)" in text and "(60, 72, 55, 80, 63)" in text
    assert (a.mean(), b.mean(), a.var(ddof=1), b.var(ddof=1)) == (84.0, 66.0, 34.5, 99.5)
    assert math.isclose(math.sqrt(34.5 / 5 + 99.5 / 5), 5.177, abs_tol=5e-4)
    welch = welch_t_test(a, b)
    assert (round(welch.statistic, 3), round(welch.df, 2), round(welch.p_value, 4)) == (3.477, 6.48, 0.0058)
    perm = permutation_test(a, b)
    assert perm.exact and perm.arrangements == 252 and math.isclose(perm.p_value, 2 / 252)
    assert tuple(round(x, 1) for x in bootstrap_ci(a)) == (79.0, 88.2)
    assert tuple(round(x, 1) for x in bootstrap_ci(b)) == (58.6, 73.4)
    assert round(detectable_difference(a, b), 1) == 12.9
    np.testing.assert_allclose(holm([0.01, 0.04, 0.03]), [0.03, 0.06, 0.06])
    assert intersection_union([0.01, 0.04, 0.03]) == (True, 0.04)
    assert math.comb(20, 10) == 184_756
    assert tuple(round(x, 1) for x in welch_interval(a, b)) == (5.6, 30.4) and "[5.6, 30.4]" in text
    assert (iqm(a), iqm(b)) == (85.0, 65.0) and "IQMs 85.0 and 65.0" in text
    assert probability_of_improvement(a, b) == 24 / 25 and "$P(a > b) = 0.96$" in text


# --- the HTML build --------------------------------------------------------------------------------------


def jupyter_book() -> str:
    beside = Path(sys.executable).parent / "jupyter-book"
    found = str(beside) if beside.exists() else shutil.which("jupyter-book")
    assert found, "jupyter-book is not installed (requirements.txt installs it)"
    return found


#: Where ``make test``'s nbval stage leaves each chapter executed (book/nbval_executed.py); set by the stage after it.
EXECUTED = "MINIMM_EXECUTED"


def executed_book(tmp: Path) -> Path:
    """A copy of the book whose chapters are the notebooks nbval executed in fast mode, with their outputs,
    in the sources' place, configured to build from those outputs (execution off)."""
    executed = Path(os.environ[EXECUTED])
    sources = [p for p in toc_files() if p.suffix == ".py"]
    missing = [p.stem for p in sources if not (executed / f"{p.stem}.ipynb").exists()]
    assert not missing, f"{executed} lacks the executed notebook of {missing}: did nbval pass every chapter?"
    book = tmp / "book"
    shutil.copytree(BOOK, book, ignore=shutil.ignore_patterns("_build", "__pycache__"))
    for p in sources:
        (book / p.name).unlink()
        shutil.copy(executed / f"{p.stem}.ipynb", book / f"{p.stem}.ipynb")
    config = yaml.safe_load((book / "_config.yml").read_text())
    config["execute"]["execute_notebooks"] = "off"
    config["exclude_patterns"] = [p for p in config["exclude_patterns"] if p != "*.ipynb"]  # the sources now
    (book / "_config.yml").write_text(yaml.safe_dump(config))
    return book


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> tuple[Path, str]:
    """The real book built to HTML: (html folder, build log). Where ``make test``, after nbval, sets
    MINIMM_EXECUTED, the book as a reader gets it, from the chapters nbval executed (:func:`executed_book`);
    elsewhere the sources with execution off. Either way every test below reads the one build."""
    tmp = tmp_path_factory.mktemp("book")
    if os.environ.get(EXECUTED):
        book, args = executed_book(tmp), []
    else:
        config = yaml.safe_load((BOOK / "_config.yml").read_text())
        config["execute"]["execute_notebooks"] = "off"
        (tmp / "_config.yml").write_text(yaml.safe_dump(config))
        book, args = BOOK, ["--config", str(tmp / "_config.yml")]
    result = subprocess.run(
        [jupyter_book(), "build", str(book), *args, "--path-output", str(tmp / "out"), "--builder", "html"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=900,
    )
    log = result.stdout + result.stderr
    assert result.returncode == 0, f"jupyter-book build failed:\n{log[-5000:]}"
    return tmp / "out" / "_build" / "html", log


REMOTE = re.compile(r"""<(script|link|img|iframe)\b[^>]*\b(src|href)\s*=\s*["']?(https?:)?//""", re.I)


def remote_loads(pages: list[Path]) -> dict[str, list[str]]:
    """Each page's first tags that load a script, stylesheet, image or frame from the network (a plain
    ``<link>`` to another site is a hyperlink, not a load)."""
    remote = {}
    for page in pages:
        hits = [
            m.group(0)
            for m in REMOTE.finditer(page.read_text())
            if m.group(1).lower() != "link" or "stylesheet" in m.group(0).lower() or "preload" in m.group(0).lower()
        ]
        if hits:
            remote[page.name] = hits[:3]
    return remote


@pytest.mark.book_build
def test_built_html_loads_no_remote_script(built):
    html, _ = built
    pages = sorted(html.glob("*.html"))
    missing = {p.stem for p in toc_files()} - {p.stem for p in pages}
    assert not missing, f"no HTML page for {sorted(missing)}"
    remote = remote_loads(pages)
    assert not remote, f"pages that load from the network: {remote}"


@pytest.mark.book_build
def test_built_pages_load_the_layout_css_and_letter_the_appendices(built):
    html, _ = built
    page = (html / "14_mountaincar.html").read_text()
    assert re.search(r"""<link[^>]+href=["']_static/minimm\.css""", page), (
        "the page does not load book/_static/minimm.css"
    )
    assert "white-space: pre-wrap" in (html / "_static" / "minimm.css").read_text()
    sidebar = [
        re.sub(r"<[^>]+>", "", m).strip() for m in re.findall(r'<a class="reference internal"[^>]*>(.*?)</a>', page)
    ]
    lettered = [t for t in sidebar if re.match(r"[A-H]\. ", t)]
    assert [t[0] for t in lettered[:8]] == list("ABCDEFGH"), (
        f"the sidebar does not letter the appendices in order: {lettered}"
    )


@pytest.mark.book_build
def test_equations_render_with_the_bundled_mathjax(built):
    html, _ = built
    assert (html / "_static" / "mathjax" / "tex-chtml.js").is_file(), "MathJax was not copied into the build"
    page = (html / "notation.html").read_text()
    assert re.search(r"""<script[^>]+src=["']_static/mathjax/tex-chtml\.js""", page), (
        "notation.html does not load the bundled MathJax"
    )
    assert not (html / "_static" / "mathjax" / "tex-chtml.js").read_text().startswith("<"), "not a script"


@pytest.mark.book_build
def test_api_and_bibliography_are_generated(built):
    html, _ = built
    api = (html / "api.html").read_text()
    for name in (
        "minimm.paper.formulas.surprise_reward",
        "minimm.analysis.statistics.welch_t_test",
        "minimm.config.Config",
    ):
        assert f'id="{name}"' in api, f"api.html documents no {name}"
    references = (html / "references.html").read_text()
    for author in ("Lillicrap", "Uhlenbeck", "Pathak", "Burda", "Schmidhuber", "Maaten", "Lloyd", "MacQueen"):
        assert author in references, f"references.html lists no work by {author}"


@pytest.mark.book_build
def test_the_book_builds_without_warnings(built):
    # `make book` builds with warnings as errors; this catches the same warnings in CI, on the one build
    # (of the executed chapters in `make test`, of the sources with execution off elsewhere).
    _, log = built
    plain = re.sub(r"\x1b\[[0-9;]*m", "", log)  # Sphinx colours its messages
    warnings = [line for line in plain.splitlines() if re.search(r"\b(WARNING|ERROR|CRITICAL)\b", line)]
    assert not warnings, "the build warns:\n" + "\n".join(warnings[:20])


def test_course_map_plans_every_chapter_and_times_its_demo():
    text = (BOOK / "course_map.md").read_text()
    plan = text[text.index("## Meetings") : text.index("## Projects")]
    sessions = re.findall(r"^\| (\d+) \| (.+)$", plan, re.M)
    assert len(sessions) == 12 and [n for n, _ in sessions] == [str(i + 1) for i in range(12)], sessions
    for source in chapters():
        if source.stem != "preface":
            assert f"{{doc}}`{source.stem}`" in text, f"course_map.md does not mention {source.stem}"
    timed = re.findall(r"^\| \{doc\}`(\w+)` \|([^|]+)\|([^|]+)\|([^|]*)\|$", text, re.M)
    assert {row[0] for row in timed} == {p.stem for p in chapters()} - {"preface"}, "a chapter has no demo time"
    for stem, fast, *_ in timed:
        assert re.fullmatch(r"\s*\d+ s\s*", fast), (
            f"{stem}: the fast-mode time must be a measured wall time in s, got {fast!r}"
        )
    assert "wall time" in text and "shared" in text, "the times must say they are wall times on a shared machine"

    # chapter 1 over two meetings, the statistics alone in one, the appendices outside the meetings
    def meetings(stem: str) -> list[str]:
        return [n for n, row in sessions if f"{{doc}}`{stem}`" in row.split("|")[0]]

    assert len(meetings("01_environments")) == 2, "chapter 1 takes two meetings"
    [stats] = meetings("13_compare_agents")
    assert re.findall(r"\{doc\}`(\w+)`", sessions[int(stats) - 1][1].split("|")[0]) == ["13_compare_agents"], (
        "the statistics have a meeting of their own"
    )
    for appendix in ("appendix_e_population", "appendix_f_scale"):
        assert not meetings(appendix), f"{appendix} is an appendix, outside the RL track's meetings"
    budgets = [row.rstrip(" |").rsplit("|", 1)[-1] for _, row in sessions]
    assert all(b.strip() for b in budgets), "every meeting states its full-mode budget"


def test_projects_have_a_rubric_and_reference_outcomes():
    text = (BOOK / "course_map.md").read_text()
    rubric = text[text.index("### Rubric") : text.index("### Reference outcomes")]
    points = [int(p) for p in re.findall(r"^\| (\d+) \|", rubric, re.M)]
    assert sum(points) == 10 and len(points) >= 4, points
    outcomes = text[text.index("### Reference outcomes") :]
    projects = []
    for source in chapters():
        found = make_student.survey(jupytext.read(source, fmt="py:percent"), source.name)
        projects += [(source.stem, ex) for ex in found.exercises if ex.project]
    assert projects, "the book has no project"
    for stem, ex in projects:
        assert ex.points == 10, f"{stem} exercise {ex.number}: a project is worth the rubric's 10 points"
        chapter = stem.split("_")[0].lstrip("0")
        assert re.search(rf"\*\*{chapter}, exercise {ex.number} ", outcomes), (
            f"no reference outcome for chapter {chapter}'s exercise {ex.number} ({ex.title})"
        )


# --- presentation ------------------------------------------------------------------------------------------

FIGURE = re.compile(r"plt\.show\(\)|frame_strip\(|show_committed_run\(")


def test_every_figure_has_alt_text():
    """Every cell that draws a figure names it for a screen reader (myst-nb's cell metadata
    ``mystnb.image.alt``), instead of the hash file name the HTML would otherwise carry."""
    missing = []
    for source in chapters():
        for index, cell in enumerate(jupytext.read(source, fmt="py:percent").cells):
            if cell.cell_type == "code" and FIGURE.search(cell.source):
                alt = cell.metadata.get("mystnb", {}).get("image", {}).get("alt", "")
                if len(alt.split()) < 6 or re.search(r"[0-9a-f]{16}|\.png", alt):
                    missing.append(f"{source.name} cell {index}: {alt!r}")
    assert not missing, "figures without real alt text:\n" + "\n".join(missing)


#: The tags that keep a cell's code out of the reader's way in the HTML.
HIDDEN = {"hide-input", "remove-input", "hide-cell", "remove-cell"}

#: Cells of chapters 12-18 that draw a figure and still show their code: (chapter, how the cell begins) and
#: why its code is the lesson.
FIGURE_CELLS_SHOWN = {
    (
        "12_visual_analysis.py",
        "recorded = record_transitions(",
    ): "redoes the library's k-means state set by hand, the rule section 12.2 teaches",
    (
        "12_visual_analysis.py",
        "def first_visit_table(snaps):",
    ): "defines the first-visit measurement that 7.5 (a) explains",
    (
        "12_visual_analysis.py",
        "def gap_table(snaps, records):",
    ): "defines the estimate-minus-error measurement that 7.5 (b) explains",
}


def test_setup_cells_hide_their_input():
    """A chapter's setup cell, and in the results chapters (12-19) every cell that draws a figure (the cells
    ``FIGURE`` finds), hide their code, so the findings and the "What to look at" paragraphs lead; a figure
    cell whose code is the lesson is named in ``FIGURE_CELLS_SHOWN`` with its reason."""
    shown = set()
    for source in chapters():
        if source.stem == "preface":
            continue
        cells = [c for c in jupytext.read(source, fmt="py:percent").cells if c.cell_type == "code"]
        assert HIDDEN & set(make_student.tags(cells[0])), (
            f"{source.name}: the setup cell shows its code above the chapter's first findings"
        )
        if not re.match(r"1[2-9]_|appendix_f_", source.name):
            continue
        for cell in cells[1:]:
            if FIGURE.search(cell.source) and not HIDDEN & set(make_student.tags(cell)):
                allowed = [k for k in FIGURE_CELLS_SHOWN if k[0] == source.name and cell.source.startswith(k[1])]
                assert allowed, (
                    f"{source.name}: the figure cell {cell.source[:60]!r}... shows its code; tag it hide-input"
                )
                shown.update(allowed)
    assert shown == set(FIGURE_CELLS_SHOWN), f"no longer a visible figure cell: {set(FIGURE_CELLS_SHOWN) - shown}"


WIDGET_MIME = "application/vnd.jupyter.widget-view+json"
WIDGET_IMPORT = re.compile(r"\b(tqdm\.auto|tqdm\.notebook|tqdm\.autonotebook|ipywidgets)\b")


@pytest.mark.book_build
def test_the_executed_book_loads_no_remote_script(built):
    """The book as a reader gets it, every chapter executed: the notebooks nbval ran in fast mode, with the
    outputs their cells produced, built to HTML (the ``built`` fixture) and every page scanned for a
    script, stylesheet, image or frame from the network (a widget output, such as tqdm's notebook bar,
    makes a page load require.js and the widget embedder from a CDN). Runs in ``make test`` after nbval,
    which sets MINIMM_EXECUTED; elsewhere it is skipped."""
    if not os.environ.get(EXECUTED):
        pytest.skip(f"{EXECUTED} is not set: `make test` sets it after nbval has executed every chapter")
    html, _ = built
    sources = [p for p in toc_files() if p.suffix == ".py"]
    pages = sorted(html.glob("*.html"))
    assert {p.stem for p in sources} <= {p.stem for p in pages}, "a chapter has no HTML page"
    with_outputs = [p.name for p in pages if 'class="cell_output' in p.read_text()]
    assert len(with_outputs) >= len(sources) // 2, f"only {with_outputs} show outputs: not an executed build"
    remote = remote_loads(pages)
    assert not remote, f"pages of the executed book that load from the network: {remote}"


def test_no_notebook_widget_that_loads_remote_scripts():
    """An ipywidgets output (tqdm's notebook bar) makes the HTML page load require.js and the widget
    embedder from a CDN. The executed build runs only in ``make test``, after nbval
    (test_the_executed_book_loads_no_remote_script), so this checks what can be checked without it: no
    module of minimm and no chapter imports a widget (progress bars are ``tqdm.std``, plain text on stderr);
    and, only where ``make book`` has left them, that no executed notebook in ``book/_build/jupyter_execute``
    holds a widget output and no page of ``book/_build/html`` loads a remote script. Without a build, those
    last two checks do not run."""
    sources = list((ROOT / "minimm").rglob("*.py")) + chapters()
    importing = [str(p.relative_to(ROOT)) for p in sources if WIDGET_IMPORT.search(p.read_text())]
    assert not importing, f"these import a notebook widget: {importing}"
    executed = BOOK / "_build" / "jupyter_execute"
    with_widgets = (
        [p.name for p in executed.rglob("*.ipynb") if WIDGET_MIME in p.read_text()] if executed.is_dir() else []
    )
    assert not with_widgets, f"executed notebooks with widget outputs: {with_widgets}"
    html = BOOK / "_build" / "html"
    remote = (
        [p.name for p in html.rglob("*.html") if re.search(r"<script[^>]+src=[\"']?(https?:)?//", p.read_text())]
        if html.is_dir()
        else []
    )
    assert not remote, f"pages of book/_build/html that load a remote script: {remote}"


def test_the_trainers_progress_bar_is_plain_text(tmp_path, capfd):
    """The bar is text on stderr, which the HTML build removes. Here, outside a notebook, tqdm.auto would
    give text too: that the bar stays text inside a notebook rests on the import of tqdm.std, which
    test_no_notebook_widget_that_loads_remote_scripts checks."""
    from minimm.presets import preset
    from minimm.run.trainer import Trainer

    config = preset("mountaincar", "baseline", seed=0, episodes=1, compile=False, max_episode_steps=20)
    Trainer([config], out=tmp_path, progress=True).run()
    err = capfd.readouterr().err
    assert "1/1" in err and "ep" in err, f"no text progress bar on stderr: {err!r}"


# --- the student edition gives no answer away (N19) ------------------------------------------------------

#: A number an answer states: digits with an optional decimal part (thousands separators removed first).
ANSWER_NUMBER = re.compile(r"(?<![\w.])\d+(?:\.\d+)?(?![\w])")


def _code_lines(source: str) -> set[str]:
    """The statements of a code cell worth hiding, whitespace-normalised: at least 25 characters, not a
    comment, a docstring, a signature, an import or a decorator."""
    kept = set()
    for line in source.splitlines():
        text = " ".join(line.split())
        if (
            len(text) >= 25
            and not text.startswith(("#", "def ", '"""', "import ", "from ", "@", "class "))
            and not text.endswith('"""')
        ):
            kept.add(text)
    return kept


def _numbers(text: str) -> set[str]:
    """The numbers of three or more significant digits that ``text`` states (``6,000`` read as 6000)."""
    return {
        n
        for n in ANSWER_NUMBER.findall(re.sub(r"(?<=\d),(?=\d{3})", "", text))
        if len(n.replace(".", "").lstrip("0")) >= 3
    }


def answers_of(instructor: nbformat.NotebookNode) -> tuple[set[str], set[str]]:
    """What a chapter's solutions give away, generated from them: (the statements of its code solutions and
    hidden tests that no demo cell or stub shares, the numbers its written solutions and quiz answers state
    that neither the exercises' and quiz's statements nor the lesson's prose before the first exercise give:
    the environment's constants and the lesson's results are the student's to use)."""
    code, shared, numbers, given = set(), set(), set(), set()
    exercises = False
    for cell in instructor.cells:
        t = make_student.tags(cell)
        exercises = exercises or bool(cell.cell_type == "markdown" and make_student.EXERCISE.search(cell.source))
        if cell.cell_type == "code" and make_student.SOLUTION in t:
            code |= _code_lines(cell.source)
        elif cell.cell_type == "code" and make_student.CHECK in t:
            hidden = re.findall(
                re.escape(make_student.BEGIN_HIDDEN) + "(.*?)" + re.escape(make_student.END_HIDDEN), cell.source, re.S
            )
            code |= set().union(*map(_code_lines, hidden))
        elif cell.cell_type == "code":
            shared |= _code_lines(cell.source)  # demo cells and stubs: what the student is meant to see
        elif make_student.SOLUTION in t or make_student.QUIZ_ANSWERS in t:
            numbers |= _numbers(cell.source)
        elif make_student.EXERCISE.search(cell.source) or make_student.QUIZ.search(cell.source) or not exercises:
            given |= _numbers(cell.source)  # what the question states, or what the lesson taught before it
    return code - shared, numbers - given


def student_text(student: nbformat.NotebookNode) -> tuple[set[str], str]:
    """The student notebook's code lines (whitespace-normalised) and all its text: every cell's source and
    the text of the outputs it keeps (the student HTML shows those)."""
    lines, parts = set(), []
    for cell in student.cells:
        lines |= {" ".join(line.split()) for line in cell.source.splitlines()}
        parts.append(cell.source)
        for output in cell.get("outputs", []):
            parts.append(str(output.get("text", "")))
            parts.append(str(output.get("data", {}).get("text/plain", "")))
    return lines, re.sub(r"(?<=\d),(?=\d{3})", "", "\n".join(parts))


@pytest.mark.parametrize("source", chapters(), ids=lambda p: p.stem)
def test_the_student_edition_contains_none_of_the_answers(source):
    """Generated from each chapter's solutions, not a list kept by hand: no statement of a code solution or
    of a hidden test (that a demo cell or a stub does not share) is in the student notebook, and no number of
    three or more significant digits that a written solution or a quiz answer states, and that the
    exercises' statements do not give, is in its cells or in the outputs the student HTML keeps (those of
    the instructor build's executed notebook, where ``make book`` left one in book/_build/jupyter_execute or
    ``make test`` in MINIMM_EXECUTED; elsewhere the notebook without outputs)."""
    instructor = make_student.read_chapter(source)
    code, numbers = answers_of(instructor)
    where = [Path(os.environ[EXECUTED])] if os.environ.get(EXECUTED) else []
    executed = make_student.executed_notebook(source.stem, next(iter(where), BOOK / "_build" / "jupyter_execute"))
    student = make_student.student_version(executed or instructor, source.stem, keep_outputs=executed is not None)
    lines, text = student_text(student)
    assert not code & lines, f"{source.name}: the student edition holds solution lines {sorted(code & lines)}"
    shown = sorted(n for n in numbers if re.search(rf"(?<![\w.]){re.escape(n)}(?![\w])", text))
    assert not shown, f"{source.name}: the student edition states the answers' numbers {shown}"


def test_the_answer_finder_finds_a_check_that_gives_the_answer():
    """The generator above on a chapter of one exercise whose check states the solution's number and
    repeats its formula: both are found (so a pass above means something)."""
    instructor = toy()
    [solution] = [
        c for c in instructor.cells if make_student.SOLUTION in make_student.tags(c) and c.cell_type == "code"
    ][:1]
    solution.source += "\n\ndef cube_total(n):\n    total = sum(k ** 3 for k in range(1, n + 1))\n    return total\n"
    [check] = [c for c in instructor.cells if make_student.CHECK in make_student.tags(c)][:1]
    check.source += "\nn = 10\ntotal = sum(k ** 3 for k in range(1, n + 1))\nassert total == 3025\n"
    instructor.cells.append(
        nbformat.v4.new_markdown_cell("Solution: the total is 3025.", metadata={"tags": [make_student.SOLUTION]})
    )
    code, numbers = answers_of(instructor)
    lines, text = student_text(make_student.student_version(instructor, "toy"))
    assert code & lines == {"total = sum(k ** 3 for k in range(1, n + 1))"}, (code, lines)
    assert "3025" in numbers and "3025" in text
