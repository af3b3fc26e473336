"""Grade a student's notebook of one chapter: each exercise's answer run against the instructor's checks, in
a sandbox, and the points.

    python book/grade.py book/18_conclusions.py SUBMISSION.ipynb [--timeout S] [--total S]
    make grade CHAPTER=18_conclusions SUBMISSION=... [TIMEOUT=S] [TOTAL=S]

``SUBMISSION.ipynb`` is the chapter's notebook from the student edition (``make student``), completed by
the student. What the grader runs is not the submitted notebook but, for each exercise, a program of its
own: the instructor's chapter (its own cells, the other exercises' solutions, the checks with their
hidden tests) in which this exercise's stub is replaced by the submission's answer cells (found by their
nbgrader ``grade_id``), up to the exercise's last check. A submission's cells outside its answer cells
are never run, and of an answer cell only its definitions are (``def``, ``class``, imports and
assignments to names); the rest is ignored, and the report says so.

**How it runs, and what that protects against.** Each exercise runs in a fresh Python process
(``book/grade_harness.py``) in fast mode (``MINIMM_FAST=1``), in a temporary folder that is its working
directory, home and temporary directory, in a process group of its own.

- *Time.* Each cell has a limit (``--timeout``, 900 s by default) and the whole grading another
  (``--total``, 3600 s). A cell over its limit gets SIGINT; if it does not answer in a few seconds
  (a submission that ignores SIGINT), the whole process group gets SIGKILL. The report says which cell
  timed out and after how long, and the checks that did not run.
- *Files.* Where Linux namespaces are available (``unshare``: as root, or with unprivileged user
  namespaces) the process runs with the whole file system read-only but its temporary folder, no network,
  its own process ids and no capabilities, so it cannot change the answer key, ``book/results``, the
  checkout or the instructor's home. Without them it runs with the grader's rights, in a temporary folder
  holding a copy of ``book/results`` (so that a relative path reaches only the copy), and the report says
  that no sandbox was used. Either way the grader compares the chapter's source (md5) and ``git status``
  of the checkout before and after, and a change voids the grade (exit status 3) and is named.
- *Forged passes.* The checks run in the process that loaded the answer, but the submission cannot tell
  the grader that they passed: a check counts only on a line that starts with a random nonce that the
  grader makes for each run and that only the harness holds, written after the check's code returned and
  only if no function or module of numpy, torch, scipy, math, builtins or minimm was replaced meanwhile.
  An error the submission swallows (``get_ipython().set_custom_exc``, which does not even exist there) or
  an assertion it patches (``np.testing.assert_allclose = ...``) earns nothing. Before it runs, each answer
  is screened on its syntax tree: it may import only numerical and standard packages
  (:data:`ALLOWED_IMPORTS`), and may not use ``exec``, ``eval``, ``getattr``, ``open``, ``globals``,
  ``global``, private or frame attributes (``_getframe``, ``f_back``, ``__globals__`` ...), nor assign to
  an attribute of anything but its own objects; an exercise that asks to re-implement a library function
  fails if its answer names that function (``book/exercises.yml``'s ``reimplements``).

**What it does not protect against.** The screen is a list, and Python is dynamic: a determined student
with code in the process can still find a way to read the nonce or patch a check (through an object
that a library hands out, say), and in a process without the sandbox can write any file the grader can
write. A fully trusted grade needs the submission run as another user in a container or VM, which is what
the tools built for this do: nbgrader's ``autograde`` executes the notebook with the grader's rights
(its documentation tells instructors to run it in a sandbox, e.g. Docker, when submissions are not
trusted), and otter-grader grades each submission in a Docker container, and neither, as far as their
documentation says, protects the result against code inside the kernel that patches the tests (otter's
optional hidden tests run in the same kernel). This grader aims at the same level as they do in a
container, and adds the nonce and the screen against the cheap tricks.

**Points.** An exercise's checks carry the points of its declared difficulty (``POINTS.md``); they are
earned when every check passed. A written answer, a project's report and an exercise with no check are
graded by hand: the report lists them as "to grade by hand: N points" with the rubric and counts them in
the total as pending. An error the report quotes can come from a hidden test, whose message may state the
answer: the report is the instructor's.

Bad input (a missing or empty file, not a notebook, another chapter's notebook, a notebook with none of
the chapter's cells) is one line and exit status 2, before anything runs.
"""

from __future__ import annotations

import ast
import hashlib
import json
import os
import secrets
import select
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import nbformat
from nbformat import NotebookNode

sys.path.insert(0, str(Path(__file__).resolve().parent))
from make_notebooks import read_chapter  # noqa: E402
from make_student import (  # noqa: E402
    CHECK,
    EXERCISE,
    SOLUTION,
    Declared,
    _grade_id,
    declarations,
    rubric,
    split_points,
    survey,
    tags,
)

BOOK = Path(__file__).resolve().parent
ROOT = BOOK.parent
HARNESS = BOOK / "grade_harness.py"
#: The seconds a cell has to answer SIGINT before its process group is killed.
GRACE = 3.0
#: The packages an answer may import (and their submodules).
ALLOWED_IMPORTS = frozenset({"__future__", "bisect", "cmath", "collections", "dataclasses", "fractions",
                             "functools", "gymnasium", "heapq", "itertools", "math", "matplotlib", "minimm",
                             "numpy", "random", "scipy", "statistics", "torch", "typing"})
#: Names an answer may not use: they run code from text, reach any object or file, or the notebook.
FORBIDDEN_NAMES = frozenset({"__builtins__", "__import__", "__loader__", "__spec__", "breakpoint", "compile",
                             "delattr", "eval", "exec", "exit", "get_ipython", "getattr", "globals", "input",
                             "locals", "open", "quit", "setattr", "vars"})
#: Attributes an answer may not use (besides any starting with "_" on an object not its own).
FORBIDDEN_ATTRS = frozenset({"ag_frame", "cr_frame", "f_back", "f_builtins", "f_code", "f_globals",
                             "f_locals", "gi_code", "gi_frame", "tb_frame", "tb_next", "abort", "execv",
                             "execve", "fork", "kill", "killpg", "modules", "popen", "setprofile", "setsid",
                             "settrace", "system"})
#: Top-level statements of an answer cell that are run: the definitions.
DEFINITIONS = (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Import, ast.ImportFrom, ast.Pass)


class BadInput(Exception):
    """A submission or chapter the grader refuses before running anything (one line, exit status 2)."""


@dataclass(frozen=True)
class Score:
    """One exercise's grade: ``earned`` of the ``graded`` points its checks carry, of ``points`` in all;
    the rest (:attr:`by_hand`) is graded by hand, against :attr:`rubrics`."""

    number: int
    title: str
    points: int
    earned: int
    graded: int
    failed: tuple[str, ...] = ()  # why each of its checks that failed did: the error, a timeout, or that it did not run
    rubrics: tuple[str, ...] = ()  # what earns the points graded by hand
    notes: tuple[str, ...] = ()  # what of the answer was not run

    @property
    def by_hand(self) -> int:
        """The points the instructor grades: written answers, a project's report, an exercise with no check."""
        return self.points - self.graded


@dataclass(frozen=True)
class Grade:
    chapter: str
    scores: tuple[Score, ...]
    warnings: tuple[str, ...] = ()  # the sandbox used, and any change the submission made to the checkout
    void: bool = False  # the submission changed the checkout: no point counts

    @property
    def total(self) -> int:
        return 0 if self.void else sum(s.earned for s in self.scores)

    @property
    def possible(self) -> int:
        """The points graded here: every exercise's checked points."""
        return sum(s.graded for s in self.scores)

    @property
    def pending(self) -> int:
        """The points to grade by hand."""
        return sum(s.by_hand for s in self.scores)

    def report(self) -> str:
        lines = list(self.warnings)
        for s in self.scores:
            parts = [] if not s.graded else [f"{s.earned} of {s.graded} checked"]
            if s.by_hand:
                parts.append(f"to grade by hand: {s.by_hand} point{'s' if s.by_hand != 1 else ''}")
            details = [*s.failed, *s.notes, *(f"rubric: {r}" for r in s.rubrics)]
            lines.append(f"{self.chapter} exercise {s.number}: {s.title}: {'; '.join(parts)}"
                         + "".join(f"\n    {d}" for d in details))
        lines.append(f"{self.chapter}: {self.total} of {self.possible} points checked"
                     + (f", {self.pending} to grade by hand (pending), of {self.possible + self.pending} in all"
                        if self.pending else "") + (" (void: the submission changed the checkout)" if self.void else ""))
        return "\n".join(lines)


# --- the inputs --------------------------------------------------------------------------------------------

def load_submission(path: Path | NotebookNode, stem: str) -> NotebookNode:
    """The submitted notebook, refused (:class:`BadInput`) if it is missing, empty, not a notebook, another
    chapter's or none of this chapter's cells."""
    if isinstance(path, Path):
        if not path.is_file():
            raise BadInput(f"{path}: no such file")
        if path.stat().st_size == 0:
            raise BadInput(f"{path}: an empty file, not a notebook")
        try:
            notebook = nbformat.read(path, as_version=4)
        except Exception as error:  # nbformat raises several types for a file that is not a notebook
            first = next((line for line in str(error).splitlines() if line.strip()), type(error).__name__)
            raise BadInput(f"{path}: not a notebook ({first[:120]})") from None
    else:
        notebook, path = path, Path("the submission")
    cells = notebook.get("cells")
    if not isinstance(cells, list):
        raise BadInput(f"{path}: not a notebook (no list of cells)")
    ids = {str(c.get("metadata", {}).get("nbgrader", {}).get("grade_id", "")) for c in cells}
    chapters = {i.split("-ex")[0] for i in ids if "-ex" in i}
    if stem not in chapters:
        other = f"it holds the cells of {', '.join(sorted(chapters))}" if chapters else "it holds no graded cell"
        raise BadInput(f"{path}: not a notebook of {stem} from the student edition ({other})")
    return notebook


def chapter_source(path: Path) -> NotebookNode:
    if not path.is_file():
        raise BadInput(f"{path}: no such chapter")
    return read_chapter(path)


@dataclass
class Part:
    """One exercise of the instructor's chapter: its stubs' and solutions' cells, its checks, its rubric."""

    number: int
    stubs: list[int] = field(default_factory=list)
    solutions: list[int] = field(default_factory=list)
    checks: list[tuple[int, str]] = field(default_factory=list)  # (cell index, grade id)
    texts: list[str] = field(default_factory=list)


def parts(instructor: NotebookNode, stem: str) -> dict[int, Part]:
    """Each exercise's cells in the instructor's chapter (the convention of make_student.py)."""
    found: dict[int, Part] = {}
    current: Part | None = None
    for index, cell in enumerate(instructor.cells):
        t = tags(cell)
        if cell.cell_type == "markdown" and (heading := EXERCISE.search(cell.source)):
            current = found.setdefault(int(heading.group(1)), Part(int(heading.group(1))))
        if current is None:
            continue
        if SOLUTION in t and cell.cell_type == "markdown":
            current.texts.append(cell.source)
        elif SOLUTION in t:
            current.solutions.append(index)
            before = instructor.cells[index - 1] if index else None
            if before is not None and before.cell_type == "code" and not ({CHECK, SOLUTION} & set(tags(before))):
                current.stubs.append(index - 1)
        elif CHECK in t:
            current.checks.append((index, _grade_id(stem, current.number, "check", len(current.checks))))
    return found


def answers(submission: NotebookNode, stem: str, number: int) -> list[str]:
    """The sources of the submission's answer cells of an exercise, in order."""
    prefix = _grade_id(stem, number, "answer")
    return [c.source for c in submission.cells if c.get("cell_type") == "code"
            and str(c.get("metadata", {}).get("nbgrader", {}).get("grade_id", "")).startswith(prefix)]


# --- the screen of an answer ---------------------------------------------------------------------------------

def _locals(function: ast.AST) -> set[str]:
    """The names a function binds itself: its parameters and what it assigns."""
    names = {a.arg for a in ast.walk(function) if isinstance(a, ast.arg)}
    names |= {n.id for n in ast.walk(function) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)}
    return names | {"self", "cls"}


def screen(source: str, reimplements: tuple[str, ...] = ()) -> tuple[str, list[str], list[str]]:
    """An answer cell's definitions, what in them the grader refuses (any refusal fails the exercise), and
    what it ignores: ``(kept source, refusals, ignored)``."""
    try:
        tree = ast.parse(source)
    except SyntaxError as error:
        return "", [f"the answer does not parse: {error.msg} (line {error.lineno})"], []
    kept, ignored = [], []
    for node in tree.body:
        plain = isinstance(node, (ast.Assign, ast.AnnAssign)) and all(
            isinstance(t, ast.Name) for t in (node.targets if isinstance(node, ast.Assign) else [node.target]))
        docstring = isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant)
        if isinstance(node, DEFINITIONS) or plain or docstring:
            kept.append(node)
        else:
            ignored.append(f"line {node.lineno}: {ast.get_source_segment(source, node).splitlines()[0][:70]}")
    refused: list[str] = []

    def refuse(node: ast.AST, why: str) -> None:
        refused.append(f"line {getattr(node, 'lineno', '?')}: {why}")

    scopes = [(f, _locals(f)) for f in ast.walk(ast.Module(body=kept, type_ignores=[]))
              if isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))]
    for top in kept:
        for node in ast.walk(top):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                modules = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
                for module in modules:
                    if module.split(".")[0] not in ALLOWED_IMPORTS or (isinstance(node, ast.ImportFrom) and node.level):
                        refuse(node, f"imports {module or 'a relative module'}, which a graded answer may not")
                if isinstance(node, ast.ImportFrom):
                    for alias in node.names:
                        if alias.name in reimplements:
                            refuse(node, f"imports {alias.name}, the library function this exercise asks to re-implement")
            elif isinstance(node, (ast.Global, ast.Nonlocal)):
                refuse(node, f"declares {'global' if isinstance(node, ast.Global) else 'nonlocal'} names")
            elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Load):
                if node.id in FORBIDDEN_NAMES:
                    refuse(node, f"uses {node.id}, which a graded answer may not")
                elif node.id in reimplements:
                    refuse(node, f"calls {node.id}, the library function this exercise asks to re-implement")
            elif isinstance(node, ast.Attribute):
                root = node.value
                while isinstance(root, ast.Attribute):
                    root = root.value
                own = isinstance(root, ast.Name) and root.id in {"self", "cls"}
                if node.attr in reimplements:
                    refuse(node, f"calls {node.attr}, the library function this exercise asks to re-implement")
                elif node.attr in FORBIDDEN_ATTRS or (node.attr.startswith("_") and node.attr != "__init__" and not own):
                    refuse(node, f"uses the attribute {node.attr}, which a graded answer may not")
                elif isinstance(node.ctx, (ast.Store, ast.Del)):
                    inside = [names for f, names in scopes if any(n is node for n in ast.walk(f))]
                    if not (isinstance(root, ast.Name) and inside and root.id in inside[-1]):
                        refuse(node, f"changes the attribute {node.attr} of an object it did not make")
    return ast.unparse(ast.Module(body=kept, type_ignores=[])), refused, ignored


# --- the sandbox -------------------------------------------------------------------------------------------

@lru_cache(maxsize=1)
def sandbox_prefix() -> tuple[str, ...] | None:
    """The command that runs a program in new mount, network and pid namespaces with no capabilities (the
    read-only mounts are added per run), or None where the system does not allow it."""
    unshare, setpriv = shutil.which("unshare"), shutil.which("setpriv")
    if not (unshare and setpriv and sys.platform.startswith("linux")):
        return None
    user = () if os.geteuid() == 0 else ("--user", "--map-root-user")
    prefix = (unshare, *user, "--mount", "--net", "--pid", "--fork", "--mount-proc", "--propagation", "private")
    probe = subprocess.run([*prefix, "sh", "-c", "mount --rbind / / && mount -o remount,bind,ro / && "
                            f"exec {setpriv} --bounding-set=-all --inh-caps=-all --no-new-privs true"],
                           capture_output=True, timeout=30)
    return prefix if probe.returncode == 0 else None


def sandboxed(command: list[str], workdir: Path, readonly: list[Path]) -> list[str]:
    """``command`` in the sandbox: everything read-only but ``workdir`` (None if there is no sandbox)."""
    prefix = sandbox_prefix()
    assert prefix is not None
    paths = ["/", *dict.fromkeys(str(p) for p in readonly if p.exists())]
    mounts = [f"mount --bind {_q(workdir)} {_q(workdir)}"]
    mounts += [f"mount --rbind {_q(p)} {_q(p)} && mount -o remount,bind,ro {_q(p)}" for p in paths]
    setpriv = shutil.which("setpriv")
    script = " && ".join(mounts) + f' && exec {setpriv} --bounding-set=-all --inh-caps=-all --no-new-privs "$@"'
    return [*prefix, "sh", "-c", script, "sh", *command]


def _q(path: Path | str) -> str:
    return "'" + str(path).replace("'", "'\\''") + "'"


def fingerprint(source: Path) -> tuple[str, str]:
    """The md5 of the chapter's source and ``git status`` of the checkout holding it (empty outside git)."""
    md5 = hashlib.md5(source.read_bytes()).hexdigest()
    status = subprocess.run(["git", "status", "--porcelain", "--untracked-files=all"], cwd=source.parent,
                            capture_output=True, text=True)
    return md5, status.stdout if status.returncode == 0 else ""


# --- running one exercise ------------------------------------------------------------------------------------

@dataclass
class Outcome:
    """What became of each check of one exercise's program: None passed, else why not."""

    checks: dict[str, str | None]
    context_errors: list[str]


def program(instructor: NotebookNode, part: Part, answer: str, last: int) -> list[dict]:
    """The cells one exercise runs: the instructor's code up to its last check, its stubs replaced by the
    answer's definitions and its solutions left out."""
    cells: list[dict] = []
    skip = set(part.solutions) | set(part.stubs)
    anchor = (part.stubs or part.solutions or [part.checks[0][0]])[0]
    checks = dict(part.checks)
    for index, cell in enumerate(instructor.cells[: last + 1]):
        if index == anchor:
            cells.append({"kind": "answer", "id": f"answer of exercise {part.number}", "source": answer})
        if cell.cell_type != "code" or index in skip:
            continue
        if index in checks:
            cells.append({"kind": "check", "id": checks[index], "source": cell.source})
        else:
            cells.append({"kind": "context", "id": f"chapter cell {index}", "source": cell.source})
    return cells


def run(cells: list[dict], workdir: Path, timeout: float, deadline: float, source: Path) -> Outcome:
    """Run one exercise's program in a harness process, with the limits; its checks' outcomes."""
    nonce = secrets.token_hex(16)
    env = {k: v for k, v in os.environ.items() if k in ("PATH", "LANG", "LC_ALL", "OMP_NUM_THREADS") or
           k.startswith(("ATEN_", "MKL_", "ONEDNN_"))}
    env.update(PYTHONPATH=os.pathsep.join([str(ROOT), str(BOOK), str(source.parent)]), HOME=str(workdir),
               TMPDIR=str(workdir), MPLBACKEND="Agg", MPLCONFIGDIR=str(workdir), MINIMM_FAST="1",
               TORCHINDUCTOR_CACHE_DIR=str(workdir / "inductor"), PYTHONDONTWRITEBYTECODE="1")
    env.setdefault("OMP_NUM_THREADS", "1")
    read_end, write_end = os.pipe()
    command = [sys.executable, str(HARNESS), str(workdir / "output.log"), str(write_end)]
    if sandbox_prefix() is not None:
        command = sandboxed(command, workdir, [ROOT, source.parent, Path.home(), Path(sys.prefix), Path(sys.base_prefix)])
    else:  # no sandbox: the chapters find book/results in their working directory first (minimm.book)
        if (BOOK / "results").is_dir():
            shutil.copytree(BOOK / "results", workdir / "results")
    with open(os.devnull, "wb") as null:
        process = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=null, stderr=null, cwd=workdir, env=env,
                                   start_new_session=True, pass_fds=(write_end,))
    os.close(write_end)
    try:
        process.stdin.write(json.dumps({"nonce": nonce, "cells": cells}).encode())
        process.stdin.close()
    except BrokenPipeError:  # it died before reading its program: every check "did not run"
        pass
    outcome = Outcome({c["id"]: "did not run" for c in cells if c["kind"] == "check"}, [])
    buffer, current, started, interrupted = b"", None, 0.0, 0.0
    reader = os.fdopen(read_end, "rb", buffering=0)
    try:
        while True:
            now = time.monotonic()
            if interrupted:
                limit = interrupted + GRACE
            else:
                limit = min(deadline, started + timeout) if current is not None else deadline
            ready, _, _ = select.select([reader], [], [], max(0.0, limit - now))
            if not ready:  # a limit is reached
                if interrupted:
                    break  # no answer to SIGINT within the grace: the group is killed below
                out_of_time = time.monotonic() >= deadline
                over = "stopped: the grader's total limit was reached" if out_of_time else f"timed out after {timeout:g} s"
                name = current["id"] if current is not None else "the harness"
                if current is not None and current["kind"] == "check":
                    outcome.checks[current["id"]] = f"{over}"
                elif current is not None:
                    outcome.context_errors.append(f"{name} {over}")
                for c in cells[cells.index(current) + 1 if current is not None else 0:]:
                    if c["kind"] == "check" and outcome.checks[c["id"]] == "did not run":
                        outcome.checks[c["id"]] = f"did not run: {name} {over}"
                if out_of_time:
                    break
                os.killpg(process.pid, signal.SIGINT)
                interrupted = time.monotonic()
                continue
            chunk = reader.read(65536)
            if not chunk:
                break
            buffer += chunk
            *lines, buffer = buffer.split(b"\n")
            for line in lines:
                head, _, body = line.decode(errors="replace").partition(" ")
                if head != nonce:
                    continue  # not the harness's: nothing the submission writes counts
                event = json.loads(body)
                if event.get("done"):
                    return outcome
                cell = cells[event["cell"]]
                if event.get("start"):
                    current, started, interrupted = cell, time.monotonic(), 0.0
                    continue
                if interrupted and event.get("interrupted"):  # it answered SIGINT: the timeout stands, go on
                    current, interrupted = None, 0.0
                    continue
                if cell["kind"] == "check":
                    outcome.checks[cell["id"]] = None if event.get("passed") else event.get("error", "failed")
                elif "error" in event:
                    outcome.context_errors.append(f"{cell['id']}: {event['error']}")
        return outcome
    finally:
        reader.close()
        try:
            os.killpg(process.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        process.wait()


# --- grading ---------------------------------------------------------------------------------------------------

def grade(source: Path, submission: Path | NotebookNode, timeout: float = 900, total: float = 3600,
          declared: dict[int, Declared] | None = None) -> Grade:
    """Grade ``submission`` (a path or a notebook) against the instructor's chapter ``source``: each cell
    under ``timeout`` seconds, the whole under ``total``; ``declared``, the chapter's exercises as
    declared (by default its entries of ``book/exercises.yml``), says what each answer must not call.

    Raises :class:`BadInput` for a submission or chapter refused before anything runs."""
    source = source.resolve()
    instructor = chapter_source(source)
    notebook = load_submission(submission, source.stem)
    declared = declarations().get(source.stem, {}) if declared is None else declared
    found = survey(instructor, source.name)
    by_number = parts(instructor, source.stem)
    deadline = time.monotonic() + total
    before = fingerprint(source)
    warnings = [] if sandbox_prefix() is not None else [
        "warning: no sandbox (Linux namespaces are not available): the submission ran with your rights; "
        "run the grader in a container to grade submissions you do not trust"]
    scores = []
    for ex in found.exercises:
        part = by_number.get(ex.number, Part(ex.number))
        plan = declared.get(ex.number, Declared("project" if ex.project else "medium"))
        graded, by_hand = split_points(ex)
        texts = part.texts or ([""] if by_hand else [])
        rubrics = tuple(rubric(t, by_hand / len(texts)) if t else f"{by_hand} points: the project's report, "
                        "against course_map.md's rubric" for t in texts) if by_hand else ()
        failed: list[str] = []
        notes: list[str] = []
        if part.checks:
            kept, refused, ignored = [], [], []
            for text in answers(notebook, source.stem, ex.number):
                k, r, i = screen(text, plan.reimplements)
                kept.append(k), refused.extend(r), ignored.extend(i)
            notes += [f"ignored (only definitions are graded): {i}" for i in ignored]
            if refused:
                failed = [f"{part.checks[0][1]}: not run: the answer {r}" for r in refused]
            elif not any(k.strip() for k in kept):
                failed = [f"{gid}: missing from the submission" for _, gid in part.checks]
            elif time.monotonic() >= deadline:
                failed = [f"{gid}: did not run: the total limit of {total:g} s was reached" for _, gid in part.checks]
            else:
                with tempfile.TemporaryDirectory(prefix=f"grade-{source.stem}-ex{ex.number}-") as work:
                    os.chmod(work, 0o700)
                    cells = program(instructor, part, "\n\n".join(kept), part.checks[-1][0])
                    outcome = run(cells, Path(work), timeout, deadline, source)
                failed = [f"{gid}: {why}" for gid, why in outcome.checks.items() if why]
                if failed:
                    failed += [f"(before it: {e})" for e in outcome.context_errors[:2]]
        scores.append(Score(ex.number, ex.title, ex.points, 0 if failed else graded, graded, tuple(failed),
                            rubrics, tuple(notes)))
    after = fingerprint(source)
    void = after != before
    if void:
        changed = [f"the chapter's source {source.name} (md5 {before[0]} -> {after[0]})"] if after[0] != before[0] else []
        if after[1] != before[1]:
            changed.append("git status: " + "; ".join(sorted(set(after[1].splitlines()) ^ set(before[1].splitlines()))))
        warnings.append("the submission changed the checkout, the grade is void: " + ", ".join(changed))
    return Grade(source.stem, tuple(scores), tuple(warnings), void)


def main(argv: list[str]) -> int:
    import argparse

    parser = argparse.ArgumentParser(prog="grade.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("chapter", type=Path, help="the instructor's chapter, e.g. book/18_conclusions.py")
    parser.add_argument("submission", type=Path, help="the student's notebook of that chapter")
    parser.add_argument("--timeout", type=float, default=900, help="seconds per cell (default 900)")
    parser.add_argument("--total", type=float, default=3600, help="seconds for the whole grading (default 3600)")
    args = parser.parse_args(argv)
    if args.timeout <= 0 or args.total <= 0:
        print("grade.py: --timeout and --total must be positive", file=sys.stderr)
        return 2
    try:
        result = grade(args.chapter, args.submission, args.timeout, args.total)
    except BadInput as error:
        print(error, file=sys.stderr)
        return 2
    print(result.report())
    return 3 if result.void else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
