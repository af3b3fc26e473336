"""Grade a student's notebook of one chapter: the instructor's checks put back, the notebook run, the points.

    python book/grade.py book/12_conclusions.py SUBMISSION.ipynb   # or: make grade CHAPTER=12_conclusions SUBMISSION=...

``SUBMISSION.ipynb`` is the chapter's notebook from the student edition (``make student``), completed by
the student. Every check cell in it, found by its nbgrader ``grade_id``, gets the instructor's source
back: the hidden tests in place, and the check as written if the student edited it. The notebook then
runs top to bottom with nbclient in fast mode (``MINIMM_FAST=1``), from ``book/``, a failing cell not
stopping the cells after it. An exercise earns its ``[N points]`` when every one of its checks runs
without an error. A project's checks are the rubric's "checked part" (course_map.md) and earn its
``PROJECT_CHECKED_POINTS`` here, the rest of the project being graded by hand against the rubric, as is
an exercise with no check. The script prints one line per exercise, the error of each check that failed,
and the total of the points graded here. The report is the instructor's: an error it quotes can come from
a hidden test, whose message may state the answer.
"""

from __future__ import annotations

import copy
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import nbformat
from nbclient import NotebookClient
from nbclient.exceptions import DeadKernelError
from nbformat import NotebookNode

sys.path.insert(0, str(Path(__file__).resolve().parent))
from make_notebooks import read_chapter  # noqa: E402
from make_student import CHECK, EXERCISE, PROJECT_CHECKED_POINTS, _grade_id, survey, tags  # noqa: E402


@dataclass(frozen=True)
class Score:
    """One exercise's grade: ``earned`` of the ``graded`` points this script grades, of ``points`` in all;
    the rest (:attr:`by_hand`) is graded by hand."""

    number: int
    title: str
    points: int
    earned: int
    graded: int
    failed: tuple[str, ...] = ()  # why each of its checks that failed did: the error, or that it did not run

    @property
    def by_hand(self) -> int:
        """The points the instructor grades: a project's open part, or all of an exercise with no check."""
        return self.points - self.graded


@dataclass(frozen=True)
class Grade:
    chapter: str
    scores: tuple[Score, ...]

    @property
    def total(self) -> int:
        return sum(s.earned for s in self.scores)

    @property
    def possible(self) -> int:
        """The points graded here: every exercise's but those graded by hand."""
        return sum(s.graded for s in self.scores)

    def report(self) -> str:
        lines = []
        for s in self.scores:
            result = ("graded by hand" if not s.graded else f"{s.earned} of {s.points}" if not s.by_hand
                      else f"{s.earned} of {s.graded} for the checked part, {s.by_hand} graded by hand")
            failing = "".join(f"\n    {why}" for why in s.failed)
            lines.append(f"{self.chapter} exercise {s.number}: {s.title}: {result}{failing}")
        lines.append(f"{self.chapter}: {self.total} of {self.possible} points")
        return "\n".join(lines)


def instructor_checks(notebook: NotebookNode, stem: str) -> dict[str, tuple[int, str]]:
    """Each check cell's grade id, as the student edition names it, and its exercise and full source."""
    checks: dict[str, tuple[int, str]] = {}
    exercise, count = None, 0
    for cell in notebook.cells:
        if cell.cell_type == "markdown" and (found := EXERCISE.search(cell.source)):
            exercise, count = int(found.group(1)), 0
        if CHECK in tags(cell) and exercise is not None:
            checks[_grade_id(stem, exercise, "check", count)] = (exercise, cell.source)
            count += 1
    return checks


def restore_checks(submission: NotebookNode, checks: dict[str, tuple[int, str]]) -> NotebookNode:
    """A copy of ``submission`` whose check cells hold the instructor's sources, and no outputs anywhere."""
    out = copy.deepcopy(submission)
    for cell in out.cells:
        grade_id = cell.get("metadata", {}).get("nbgrader", {}).get("grade_id")
        if grade_id in checks:
            cell.source = checks[grade_id][1]
        if cell.cell_type == "code":
            cell.outputs, cell.execution_count = [], None
    return out


def execute(notebook: NotebookNode, cwd: Path, timeout: int = 900) -> NotebookNode:
    """Run ``notebook`` in place in fast mode from ``cwd``; a failing cell does not stop the others."""
    env = {**os.environ, "MINIMM_FAST": "1"}
    env.setdefault("OMP_NUM_THREADS", "1")
    client = NotebookClient(notebook, timeout=timeout, allow_errors=True, interrupt_on_timeout=True,
                            kernel_name="python3", resources={"metadata": {"path": str(cwd)}})
    try:
        client.execute(env=env)
    except DeadKernelError:  # the cells after the crash did not run, and count as failed
        pass
    return notebook


def failure(cell: NotebookNode | None) -> str | None:
    """Why a check cell failed (its error, or that it did not run); None if it ran without an error."""
    if cell is None or cell.execution_count is None:
        return "did not run" if cell is not None else "missing from the submission"
    errors = [o for o in cell.outputs if o.output_type == "error"]
    return f"{errors[0].ename}: {errors[0].evalue}".splitlines()[0][:200] if errors else None


def grade(source: Path, submission: Path | NotebookNode, timeout: int = 900) -> Grade:
    """Grade ``submission`` (a path or a notebook) against the instructor's chapter ``source``."""
    instructor = read_chapter(source)
    checks = instructor_checks(instructor, source.stem)
    notebook = nbformat.read(submission, as_version=4) if isinstance(submission, Path) else submission
    ran = execute(restore_checks(notebook, checks), source.parent, timeout)
    cells = {c.get("metadata", {}).get("nbgrader", {}).get("grade_id"): c for c in ran.cells}
    scores = []
    for ex in survey(instructor, source.name).exercises:
        mine = [grade_id for grade_id, (number, _) in checks.items() if number == ex.number]
        failed = tuple(f"{grade_id}: {why}" for grade_id in mine if (why := failure(cells.get(grade_id))))
        graded = 0 if not mine else PROJECT_CHECKED_POINTS if ex.project else ex.points
        scores.append(Score(ex.number, ex.title, ex.points, 0 if failed else graded, graded, failed))
    return Grade(source.stem, tuple(scores))


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__.split("\n\n")[1])
    print(grade(Path(sys.argv[1]).resolve(), Path(sys.argv[2])).report())
