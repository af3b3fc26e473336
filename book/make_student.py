"""The student edition: the chapters as notebooks and as an HTML book, without solutions, quiz answers,
hidden tests or check outputs, with the points of every exercise.

    python book/make_student.py [OUT_DIR] [--no-html]   # default build/student (`make student`)

``OUT_DIR`` receives one notebook per chapter (no outputs: the students run them), ``POINTS.md`` (every
exercise and its points, for the gradebook) and, unless ``--no-html``, the student HTML book in
``OUT_DIR/html`` (its sources in ``OUT_DIR/book``). The HTML is built with execution off from the
instructor build's executed notebooks (``book/_build/jupyter_execute``, written by ``make book``): each
page keeps the outputs of its demo cells and loses those of its checks, which print the answers. Without
an instructor build the pages have no outputs at all (the script says so).

**The exercise convention of every chapter** (``tests/test_course.py`` holds the chapters to it):

1. **Heading and points.** A Markdown cell ``### Exercise k: title [N points]`` (a project:
   ``### Exercise k (project): title [N points]``) states the task.
2. **Stub.** A code cell that the student completes: a function whose body is ``raise NotImplementedError``
   (or ``...``), with a docstring saying what it must return. It is not tagged.
3. **Solution.** The next cell, tagged ``solution`` and ``hide-cell``, redefines the same function with a
   working body (``hide-cell`` folds it away in the instructor's HTML). A text answer is a Markdown cell
   tagged ``solution`` (a MyST dropdown inside it keeps it folded). In jupytext py:percent::

       # %% tags=["solution", "hide-cell"]
       # %% [markdown] tags=["solution"]

4. **Check.** A code cell tagged ``check`` that calls the function and asserts its result against the
   library or a known answer, never against the solution's own variables::

       # %% tags=["check"]

   A check must not give the answer away: the lines that hold the solution's formula, or whose message
   states the answer, go between ``### BEGIN HIDDEN TESTS`` and ``### END HIDDEN TESTS`` inside the check;
   the student's copy loses them (and keeps the rest of the check, which the student runs).

Order: stub, solution, check. CI (``make test``) runs the chapters *with* their solutions and their hidden
tests, so every check runs against a solution; the student notebooks drop the solution cells, so in them
the check runs against the student's own function. A check cell is never also a solution, and every check
has a solution cell between it and the previous check.

**Quiz.** Every chapter has a Markdown cell ``## Quiz`` with 3 to 5 numbered questions (``1.``, ``2.``,
...), followed by a Markdown cell tagged ``quiz-answers`` with as many numbered answers (in a MyST
dropdown, folded in the instructor's HTML). The student edition drops the answers.

**Pages.** A Markdown page (``book/*.md``) has no cells to tag: what only the instructor may read lies
between the lines ``<!-- BEGIN INSTRUCTOR ONLY -->`` and ``<!-- END INSTRUCTOR ONLY -->`` (HTML comments,
so the instructor's HTML shows the block and not the markers), and the student book drops the block with
its markers. A page's quiz is a section ``## Quiz`` with 3 to 5 numbered questions, its answers in such
a block right after the questions, in a MyST dropdown. course_map.md's reference outcomes and
13_compare_agents.md's quiz answers are held this way.

**Grading, and why not nbgrader.** ``make student`` does what ``nbgrader generate_assignment`` does: it
removes the solutions and the ``### BEGIN HIDDEN TESTS`` blocks (nbgrader's own markers) and gives each
student notebook nbgrader's cell metadata (schema 3: the stub an answer cell, each check a locked,
autograded cell with its exercise's points, each text answer a manually graded cell, worth the
exercise's points if it has no check, else 0; a project's checks carry the rubric's checked part, 2
points, and its text answer, or a report cell added after its checks, the rest), which nbgrader's
validator (0.9.6, ``CheckCellMetadata``) accepts. ``book/grade.py`` (``make grade``) does what ``nbgrader autograde`` does: it puts the
instructor's checks, hidden tests included, back into a submitted notebook by their ``grade_id``, runs
it, and gives each exercise its points when its checks pass (a project's checks its checked part, the
rest of a project, and an exercise with no check, being graded by hand). nbgrader itself is not a dependency and no test runs it: ``generate_assignment``
cannot take the chapters as its source, because a solution here is a whole cell (so that the
instructor's notebook, which CI runs, checks the solution), not code between ``### BEGIN SOLUTION``
markers; and its database, exchange folder and course layout are more than a course of twelve notebooks
needs. The two scripts keep the convention in one place, the chapters, and need no package that the book
does not already install.

The notebooks are build products, written outside book/ and never committed. Run them from a checkout
with ``minimm`` installed (``make`` does it), anywhere: the chapters find ``book/results/`` through the
installed package.
"""

from __future__ import annotations

import copy
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import jupytext
import nbformat
import yaml
from nbformat import NotebookNode

sys.path.insert(0, str(Path(__file__).resolve().parent))
from make_notebooks import BOOK, chapters, read_chapter  # noqa: E402

SOLUTION = "solution"
CHECK = "check"
QUIZ_ANSWERS = "quiz-answers"
BEGIN_HIDDEN = "### BEGIN HIDDEN TESTS"
END_HIDDEN = "### END HIDDEN TESTS"
#: What the student's check holds where its hidden tests were.
HIDDEN_NOTE = "# (hidden tests: the instructor's copy checks more here when it grades)"
#: The cell that replaces a text answer in the student's notebook.
ANSWER_HERE = "*Your answer here.*"
#: The lines around instructor-only material in a Markdown page (HTML comments: nothing shows in the HTML).
BEGIN_INSTRUCTOR = "<!-- BEGIN INSTRUCTOR ONLY -->"
END_INSTRUCTOR = "<!-- END INSTRUCTOR ONLY -->"

EXERCISE = re.compile(r"^### Exercise (\d+)( \(project\))?: (.+?)(?: \[(\d+) points?\])?\s*$", re.M)
QUIZ = re.compile(r"^## Quiz\s*$", re.M)
NUMBERED = re.compile(r"^\s*(?:[-*] )?(\d+)\. ", re.M)


def tags(cell: NotebookNode) -> list[str]:
    """The cell's tags (none: an empty list)."""
    return list(cell.get("metadata", {}).get("tags", []))


@dataclass(frozen=True)
class Exercise:
    """One exercise: its number, title, points, whether it is a project, and its check cells' count."""

    number: int
    title: str
    points: int
    project: bool
    checks: int
    texts: int = 0  # its written answers (Markdown ``solution`` cells)


@dataclass(frozen=True)
class Exercises:
    """How a chapter's exercises follow the convention: counts, and what breaks it."""

    checks: int
    solutions: int
    problems: tuple[str, ...]
    exercises: tuple[Exercise, ...] = ()
    quiz_questions: int = 0

    @property
    def points(self) -> int:
        return sum(ex.points for ex in self.exercises)


def drop_blocks(source: str, begin: str, end: str, note: str | None = None) -> tuple[str, list[str]]:
    """``source`` without the blocks between the lines ``begin`` and ``end`` (markers included; each block
    replaced by the line ``note``, indented as its marker, if one is given), and a list of the breaks of
    the markers (an unclosed or unopened block)."""
    kept: list[str] = []
    problems: list[str] = []
    inside = False
    for line in source.splitlines():
        marker = line.strip()
        if marker == begin:
            if inside:
                problems.append(f"{begin!r} inside a block it opens")
            inside = True
            if note is not None:
                kept.append(line[: len(line) - len(line.lstrip())] + note)
        elif marker == end:
            if not inside:
                problems.append(f"{end!r} with no {begin!r} before it")
            inside = False
        elif not inside:
            kept.append(line)
    if inside:
        problems.append(f"{begin!r} never closed")
    return "\n".join(kept), problems


def hidden_blocks(source: str) -> tuple[str, list[str]]:
    """``source`` without its hidden-test blocks (each replaced by :data:`HIDDEN_NOTE`), and a list of the
    breaks of the markers (an unclosed or unopened block)."""
    return drop_blocks(source, BEGIN_HIDDEN, END_HIDDEN, HIDDEN_NOTE)


def student_page(text: str) -> tuple[str, list[str]]:
    """A Markdown page for students: ``text`` without its instructor-only blocks, and the breaks of their
    markers."""
    kept, problems = drop_blocks(text, BEGIN_INSTRUCTOR, END_INSTRUCTOR)
    return kept + ("\n" if text.endswith("\n") else ""), problems


def page_survey(text: str, name: str = "page") -> Exercises:
    """A Markdown page's quiz and the breaks of the pages' convention: instructor-only markers out of
    place, and a quiz whose answers are not in the instructor-only block right after its questions, or
    are not as many as its questions. (A page has no exercises.)"""
    problems = [f"{name}: {p}" for p in student_page(text)[1]]
    found = QUIZ.search(text)
    if found is None:
        return Exercises(0, 0, tuple(problems))
    after = text[found.end():]
    heading = re.search(r"^#", after, re.M)
    section = after[: heading.start()] if heading else after  # the quiz, up to the next heading
    begin = section.find(BEGIN_INSTRUCTOR)
    questions = section if begin < 0 else section[:begin]
    if begin < 0:
        problems.append(f"{name}: a quiz with no instructor-only block of answers right after its questions")
    else:
        answers = section[begin: section.find(END_INSTRUCTOR, begin)]
        if quiz_count(answers) != quiz_count(questions):
            problems.append(f"{name}: {quiz_count(questions)} quiz questions but {quiz_count(answers)} answers")
    return Exercises(0, 0, tuple(problems), quiz_questions=quiz_count(questions))


def quiz_count(source: str) -> int:
    """The number of numbered items (``1.``, ``2.``, ...) in a Markdown source, a MyST fence's lines too."""
    return len(NUMBERED.findall(source))


def survey(notebook: NotebookNode, name: str = "notebook") -> Exercises:
    """Count a notebook's check and solution cells and list every break of the convention: a check cell
    that is Markdown or also a solution, a check with no solution since the previous check, hidden-test
    markers out of place, an exercise heading without points, and a quiz without its answers."""
    problems = []
    checks = solutions = 0
    solution_since_check = False
    exercises: list[dict] = []
    quiz_questions = 0
    cells = notebook.cells
    for index, cell in enumerate(cells):
        t = tags(cell)
        where = f"{name} cell {index}"
        if cell.cell_type == "markdown":
            for found in EXERCISE.finditer(cell.source):
                number, project, title, points = found.groups()
                if points is None:
                    problems.append(f"{where}: exercise {number} ({title!r}) states no points: end its heading "
                                    "with '[N points]'")
                exercises.append(dict(number=int(number), title=title, points=int(points or 0),
                                      project=bool(project), checks=0, texts=0))
            if QUIZ.search(cell.source):
                quiz_questions = quiz_count(cell.source)
                following = cells[index + 1] if index + 1 < len(cells) else None
                if following is None or QUIZ_ANSWERS not in tags(following):
                    problems.append(f"{where}: a quiz with no {QUIZ_ANSWERS!r} cell right after it")
                elif quiz_count(following.source) != quiz_questions:
                    problems.append(f"{where}: {quiz_questions} quiz questions but "
                                    f"{quiz_count(following.source)} answers")
        if cell.cell_type == "markdown" and (BEGIN_INSTRUCTOR in cell.source or END_INSTRUCTOR in cell.source):
            problems += [f"{where}: {p}" for p in drop_blocks(cell.source, BEGIN_INSTRUCTOR, END_INSTRUCTOR)[1]]
        if (BEGIN_HIDDEN in cell.source or END_HIDDEN in cell.source) and CHECK not in t:
            problems.append(f"{where}: hidden tests outside a {CHECK!r} cell")
        if CHECK in t:
            checks += 1
            if exercises:
                exercises[-1]["checks"] += 1
            if cell.cell_type != "code":
                problems.append(f"{where}: a check must be a code cell, found {cell.cell_type}")
            if SOLUTION in t:
                problems.append(f"{where}: tagged both {SOLUTION!r} and {CHECK!r}; the student version would lose the check")
            if not solution_since_check:
                problems.append(f"{where}: a check with no {SOLUTION!r} cell before it (since the previous check), "
                                "so CI would not run it against a solution")
            problems += [f"{where}: {p}" for p in hidden_blocks(cell.source)[1]]
            solution_since_check = False
        elif SOLUTION in t:
            solutions += 1
            solution_since_check = True
            if cell.cell_type == "markdown" and exercises:
                exercises[-1]["texts"] += 1
        if QUIZ_ANSWERS in t and cell.cell_type != "markdown":
            problems.append(f"{where}: quiz answers must be a Markdown cell")
    return Exercises(checks, solutions, tuple(problems), tuple(Exercise(**ex) for ex in exercises), quiz_questions)


def _grade_id(stem: str, number: int, what: str, k: int = 0) -> str:
    return f"{stem}-ex{number}-{what}" + (f"-{k}" if k else "")


def _nbgrader(cell: NotebookNode, grade_id: str, *, solution: bool, grade: bool, points: float = 0) -> None:
    meta = {"grade": grade, "grade_id": grade_id, "locked": not solution, "schema_version": 3,
            "solution": solution, "task": False}
    if grade:
        meta["points"] = points
    cell.metadata["nbgrader"] = meta


def student_version(notebook: NotebookNode, stem: str = "chapter", keep_outputs: bool = False) -> NotebookNode:
    """A copy of ``notebook`` for students: no ``solution`` or ``quiz-answers`` cells, no hidden tests, no
    outputs of checks (with ``keep_outputs=False``, the default, no outputs at all), and nbgrader's cell
    metadata on every stub, check and text answer.

    A text answer (a Markdown ``solution`` cell) becomes an empty answer cell, graded by hand: worth the
    exercise's points if the exercise has no check, :data:`TEXT_POINTS` beside checks, which share the
    rest. A Markdown cell loses what lies between ``<!-- BEGIN INSTRUCTOR ONLY -->`` and ``<!-- END
    INSTRUCTOR ONLY -->`` (prose that answers an exercise), and a cell tagged ``answer-output`` its
    outputs (a demo whose printout answers one)."""
    out = copy.deepcopy(notebook)
    cells: list[NotebookNode] = []
    exercise: dict | None = None
    for cell in out.cells:
        t = tags(cell)
        if cell.cell_type == "markdown" and (found := EXERCISE.search(cell.source)):
            exercise = dict(number=int(found.group(1)), checks=0, answers=0)
        if QUIZ_ANSWERS in t:
            continue
        if SOLUTION in t:
            if exercise is not None and cell.cell_type == "code":
                stub = cells[-1] if cells else None  # the convention: the stub comes right before
                if stub is not None and stub.cell_type == "code" and CHECK not in tags(stub) and "nbgrader" not in stub.metadata:
                    _nbgrader(stub, _grade_id(stem, exercise["number"], "answer", exercise["answers"]),
                              solution=True, grade=False)
                    exercise["answers"] += 1
            elif exercise is not None and cell.cell_type == "markdown":
                answer = nbformat.v4.new_markdown_cell(ANSWER_HERE)
                answer.metadata["exercise"] = exercise["number"]
                # nbgrader grades every Markdown answer by hand: 0 points beside a checked exercise
                _nbgrader(answer, _grade_id(stem, exercise["number"], "text", exercise["answers"]),
                          solution=True, grade=True, points=0)
                exercise["answers"] += 1
                cells.append(answer)
            continue
        if CHECK in t:
            cell.source = hidden_blocks(cell.source)[0]
            if exercise is not None:
                exercise["checks"] += 1
                _nbgrader(cell, _grade_id(stem, exercise["number"], "check", exercise["checks"] - 1),
                          solution=False, grade=True)
                cell.metadata["exercise"] = exercise["number"]
        if cell.cell_type == "markdown" and BEGIN_INSTRUCTOR in cell.source:
            cell.source = drop_blocks(cell.source, BEGIN_INSTRUCTOR, END_INSTRUCTOR)[0]
        if cell.cell_type == "code" and (CHECK in t or ANSWER_OUTPUT in t or not keep_outputs):
            cell.outputs = []
            cell.execution_count = None
        cells.append(cell)
    out.cells = cells
    _share_points(out, survey(notebook, stem), stem)
    for cell in out.cells:
        cell.metadata.pop("exercise", None)
    return out


#: A project's points its checks carry: the rubric's "the checked part" (course_map.md); its text answer,
#: graded by hand, carries the rest.
PROJECT_CHECKED_POINTS = 2
#: A project's points, whatever its difficulty (course_map.md's rubric).
PROJECT_POINTS = 10
#: Where every exercise's difficulty is declared, and the library names a re-implementation must not call.
DECLARED = BOOK / "exercises.yml"
#: The points of an exercise's checks by its declared difficulty (exercises.yml says what each level means).
CHECK_POINTS = {"easy": 1, "medium": 2, "hard": 3}
#: The points of a written answer (a Markdown ``solution`` cell), graded by hand; beside checks they are
#: added to the checks' points, and an exercise with no check is worth its level's points plus these.
TEXT_POINTS = 1
#: A demo cell whose output answers an exercise: the student edition (its HTML too) drops the output.
ANSWER_OUTPUT = "answer-output"


@dataclass(frozen=True)
class Declared:
    """One exercise's declaration in :data:`DECLARED`: its difficulty (a key of :data:`CHECK_POINTS`, or
    ``project``) and the library names that its answer must not call, because it re-implements them."""

    difficulty: str
    reimplements: tuple[str, ...] = ()


def declarations(path: Path = DECLARED) -> dict[str, dict[int, Declared]]:
    """Every chapter's declared exercises, by chapter stem and exercise number.

    Raises ``ValueError`` naming the entry if a difficulty is not one of the levels."""
    raw = yaml.safe_load(path.read_text()) or {}
    out: dict[str, dict[int, Declared]] = {}
    for stem, exercises in raw.items():
        for number, entry in (exercises or {}).items():
            entry = entry if isinstance(entry, dict) else {"difficulty": entry}
            declared = Declared(str(entry.get("difficulty")), tuple(entry.get("reimplements", ())))
            if declared.difficulty not in (*CHECK_POINTS, "project"):
                raise ValueError(f"{path.name}: {stem} exercise {number}: difficulty {declared.difficulty!r} is not "
                                 f"one of {', '.join((*CHECK_POINTS, 'project'))}")
            out.setdefault(str(stem), {})[int(number)] = declared
    return out


def planned_points(ex: Exercise, declared: Declared) -> tuple[int, int]:
    """(the points its checks carry, the points graded by hand) of an exercise of this declaration: a
    project's checks carry the rubric's checked part and its report the rest; an exercise's checks carry
    its level's points and a written answer :data:`TEXT_POINTS` more; with no check, the written answer
    carries both."""
    if declared.difficulty == "project":
        checked = PROJECT_CHECKED_POINTS if ex.checks else 0
        return checked, PROJECT_POINTS - checked
    level = CHECK_POINTS[declared.difficulty]
    if not ex.checks:
        return 0, level + TEXT_POINTS
    return level, TEXT_POINTS if ex.texts else 0


def split_points(ex: Exercise) -> tuple[float, float]:
    """(the points its checks carry, the points graded by hand) of an exercise, from its heading's points:
    what :func:`student_version` puts on its cells (for a declared exercise, :func:`planned_points`)."""
    if not ex.checks:
        return 0, ex.points
    if ex.project:
        return PROJECT_CHECKED_POINTS, ex.points - PROJECT_CHECKED_POINTS
    return (ex.points - TEXT_POINTS, TEXT_POINTS) if ex.texts else (ex.points, 0)


def declaration_problems(found: Exercises, stem: str, declared: dict[str, dict[int, Declared]]) -> list[str]:
    """The breaks between a chapter's exercises and :data:`DECLARED`: an exercise with no declared
    difficulty, a declared one the chapter lacks, a project declared otherwise (or the reverse), and a
    heading whose ``[N points]`` is not what the difficulty gives."""
    mine = declared.get(stem, {})
    problems = [f"{stem}: exercise {n} is declared in {DECLARED.name} but not in the chapter"
                for n in sorted(set(mine) - {ex.number for ex in found.exercises})]
    for ex in found.exercises:
        d = mine.get(ex.number)
        if d is None:
            problems.append(f"{stem}: exercise {ex.number} ({ex.title!r}) has no difficulty in {DECLARED.name}")
        elif (d.difficulty == "project") != ex.project:
            problems.append(f"{stem}: exercise {ex.number} is {'a' if ex.project else 'not a'} project, "
                            f"{DECLARED.name} says {d.difficulty!r}")
        elif sum(planned_points(ex, d)) != ex.points:
            checked, by_hand = planned_points(ex, d)
            problems.append(f"{stem}: exercise {ex.number}'s heading says [{ex.points} points], its difficulty "
                            f"({d.difficulty}) gives {checked + by_hand} ({checked} checked, {by_hand} by hand)")
    return problems


def rubric(solution: str, points: float) -> str:
    """What earns a written answer's ``points``, for the instructor: the solution's conclusion, quoted."""
    text = " ".join(line for line in solution.splitlines() if not line.strip().startswith((":::", ":class:")))
    text = re.sub(r"\s+", " ", text).strip()
    quoted = text if len(text) <= 240 else text[:240].rsplit(" ", 1)[0] + " …"
    return (f"{points:g} point{'s' if points != 1 else ''} for the solution's conclusion with its reason, "
            f"half for the conclusion alone, none without it. The solution: «{quoted}»")


def _share_points(notebook: NotebookNode, found: Exercises, stem: str) -> None:
    """Put each exercise's points on its checks (shared equally) and :data:`TEXT_POINTS` on its first text
    answer, or all on its text answer if it has no check; a project's checks share the rubric's checked
    part (:data:`PROJECT_CHECKED_POINTS`) and its text answer, or a report cell added after its checks,
    carries the rest."""
    for ex in found.exercises:
        checks = [c for c in notebook.cells if c.metadata.get("exercise") == ex.number and c.cell_type == "code"]
        texts = [c for c in notebook.cells if c.metadata.get("exercise") == ex.number and c.cell_type == "markdown"]
        shares = [(checks or texts[:1], ex.points)]
        if checks and texts and not ex.project:  # the written answer beside the checks: graded by hand
            shares = [(checks, ex.points - TEXT_POINTS), (texts[:1], TEXT_POINTS)]
        if ex.project and checks:
            if not texts:  # the report, graded by hand, gets an answer cell of its own after the last check
                report = nbformat.v4.new_markdown_cell(ANSWER_HERE)
                _nbgrader(report, _grade_id(stem, ex.number, "report"), solution=True, grade=True)
                notebook.cells.insert(notebook.cells.index(checks[-1]) + 1, report)
                texts = [report]
            shares = [(checks, PROJECT_CHECKED_POINTS), (texts[:1], ex.points - PROJECT_CHECKED_POINTS)]
        for graded, total in shares:
            for cell in graded:
                cell.metadata["nbgrader"]["grade"] = True
                cell.metadata["nbgrader"]["points"] = total / len(graded)


def executed_notebook(stem: str, executed: Path | None) -> NotebookNode | None:
    """The instructor build's executed notebook of a chapter, if ``executed`` holds one."""
    if executed is None or not (executed / f"{stem}.ipynb").exists():
        return None
    return nbformat.read(executed / f"{stem}.ipynb", as_version=4)


def points_table(report: list[tuple[str, Exercises]], declared: dict[str, dict[int, Declared]] | None = None) -> str:
    """The gradebook: every chapter's exercises, their declared difficulty and their points (those the
    checks carry, graded by ``book/grade.py``, and those graded by hand), Markdown, with the reasoning."""
    declared = declarations() if declared is None else declared
    lines = ["# Points of the exercises", "",
             "Each exercise's points follow from its difficulty, declared in `book/exercises.yml`: its checks "
             f"carry {', '.join(f'{v} for {k}' for k, v in CHECK_POINTS.items())} (a one-line formula is not "
             "worth what a controller or a derivation is), and a written answer beside them "
             f"{TEXT_POINTS} more, graded by hand (the reasoning is part of the exercise). An exercise with no "
             "check is all written: its level's points plus the written answer's. A project is worth "
             f"{PROJECT_POINTS}: {PROJECT_CHECKED_POINTS} for its checked part, the rest for its report "
             "(course_map.md's rubric). `book/grade.py` grades the checked points and lists the others as "
             "to grade by hand, with a rubric.", "",
             "| chapter | exercise | difficulty | checked | by hand | points |", "|---|---|---|---:|---:|---:|"]
    for stem, found in report:
        for ex in found.exercises:
            kind = " (project)" if ex.project else ""
            d = declared.get(stem, {}).get(ex.number)
            checked, by_hand = planned_points(ex, d) if d else (0, ex.points)
            lines.append(f"| {stem} | {ex.number}{kind}: {ex.title} | {d.difficulty if d else '?'} | {checked} | "
                         f"{by_hand} | {ex.points} |")
    total = sum(found.points for _, found in report)
    lines += ["", f"Total: {total} points in {sum(len(f.exercises) for _, f in report)} exercises.", ""]
    return "\n".join(lines)


def main(out: Path, sources: list[Path] | None = None) -> list[tuple[str, Exercises]]:
    """Write every chapter's student notebook (no outputs) and ``POINTS.md`` into ``out``; return each
    chapter's exercise survey.

    Raises ``ValueError`` if a chapter breaks the convention (the message lists each break)."""
    out.mkdir(parents=True, exist_ok=True)
    report = []
    problems: list[str] = []
    declared = declarations()
    for source in sources or chapters():
        notebook = read_chapter(source)
        found = survey(notebook, source.name)
        problems += [*found.problems, *declaration_problems(found, source.stem, declared)]
        jupytext.write(student_version(notebook, source.stem), out / f"{source.stem}.ipynb")
        report.append((source.stem, found))
    if problems:
        raise ValueError("exercise convention broken (see book/make_student.py):\n  " + "\n  ".join(problems))
    (out / "POINTS.md").write_text(points_table(report, declared))
    return report


def student_book(out: Path, executed: Path | None = None, sources: list[Path] | None = None,
                 toc: dict | None = None) -> Path:
    """Write the student book's sources into ``out``: every page of ``book/`` without its instructor-only
    blocks, but the chapters, which become student notebooks keeping the outputs of the instructor build
    (``executed``) but those of their checks; a ``_config.yml`` with execution off. Returns ``out``.

    Raises ``ValueError`` if a page breaks the pages' convention (the message lists each break)."""
    if out.exists():
        shutil.rmtree(out)
    ignore = shutil.ignore_patterns("_build", "*.py", "*.ipynb", "results", "__pycache__")
    shutil.copytree(BOOK, out, ignore=ignore)
    problems: list[str] = []
    for page in sorted(out.rglob("*.md")):
        text = page.read_text()
        problems += page_survey(text, page.name).problems
        page.write_text(student_page(text)[0])
    if problems:
        raise ValueError("page convention broken (see book/make_student.py):\n  " + "\n  ".join(problems))
    for source in sources or chapters():
        notebook = executed_notebook(source.stem, executed) or read_chapter(source)
        nbformat.write(student_version(notebook, source.stem, keep_outputs=True), out / f"{source.stem}.ipynb")
    config = yaml.safe_load((BOOK / "_config.yml").read_text())
    config["title"] = f"{config['title']} (student edition)"
    config["execute"]["execute_notebooks"] = "off"
    config["exclude_patterns"] = [p for p in config["exclude_patterns"] if p != "*.ipynb"]
    config["only_build_toc_files"] = True
    (out / "_config.yml").write_text(yaml.safe_dump(config, sort_keys=False, allow_unicode=True))
    if toc is not None:
        (out / "_toc.yml").write_text(yaml.safe_dump(toc, sort_keys=False))
    return out


def build_html(source: Path, html_out: Path) -> Path:
    """Build the student book in ``source`` to HTML under ``html_out``; return the folder of its pages."""
    beside = Path(sys.executable).parent / "jupyter-book"
    jb = str(beside) if beside.exists() else shutil.which("jupyter-book")
    if jb is None:
        raise RuntimeError("jupyter-book is not installed (requirements.txt installs it)")
    result = subprocess.run([jb, "build", str(source), "--path-output", str(html_out), "--builder", "html"],
                            capture_output=True, text=True)
    if result.returncode != 0:
        raise RuntimeError(f"jupyter-book build of the student edition failed:\n{(result.stdout + result.stderr)[-4000:]}")
    return html_out / "_build" / "html"


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    target = Path(args[0]) if args else BOOK.parent / "build" / "student"
    found = main(target)
    for stem, ex in found:
        print(f"{stem:22s} {ex.checks:2d} checks, {len(ex.exercises):2d} exercises ({ex.points:3d} points), "
              f"{ex.quiz_questions} quiz questions, {ex.solutions:2d} solution cells removed")
    print(f"{sum(ex.checks for _, ex in found)} checks, {sum(ex.points for _, ex in found)} points in "
          f"{len(found)} notebooks -> {target} (points: {target / 'POINTS.md'})")
    if "--no-html" not in sys.argv:
        executed = BOOK / "_build" / "jupyter_execute"
        if not executed.is_dir():
            print("no instructor build (book/_build/jupyter_execute; `make book` writes it): the student HTML "
                  "has no outputs")
            executed = None
        html = build_html(student_book(target / "book", executed), target / "html")
        print(f"student HTML -> {html / 'index.html'}")
