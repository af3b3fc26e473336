"""A pytest plugin for the nbval stage of ``make test``: it keeps what nbval executed.

    pytest --nbval build/notebooks -p nbval_executed --executed-to build/executed   # (book/ on the path)

nbval runs every cell of every chapter and compares, but never saves, the outputs. With
``--executed-to DIR`` this plugin writes each notebook back with the outputs its cells produced, as
``DIR/NAME.ipynb``, so that the executed-book test of ``tests/test_course.py`` can build the *executed*
book to HTML (with execution off, from those outputs) and check every page: a cell's output decides what
a page loads (a notebook widget makes it load require.js and the widget embedder from a CDN), and a build
with execution off sees no outputs. A notebook is written only when none of its cells failed.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import nbformat
import pytest

from minimm import kernels

# The chapters' kernels (nbval starts them from this process) run the portable instruction set, as the
# tests do: their printed numbers are then the same on every x86-64 CPU.
kernels.apply()

#: Per notebook file: its nbval file item and whether each of its cells passed (or was skipped).
_RESULTS = pytest.StashKey[dict]()


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--executed-to", default=None, help="write each fully passing notebook with its outputs here")


def _notebook(item: pytest.Item) -> Any:
    """The nbval file item (``IPyNbFile``) that ``item`` is a cell of, or None for another test."""
    parent = item.parent
    return parent if parent is not None and hasattr(parent, "nb") and hasattr(item, "test_outputs") else None


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo) -> Any:
    outcome = yield
    if call.when != "call" or not item.config.getoption("--executed-to"):
        return
    notebook = _notebook(item)
    if notebook is None:
        return
    report = outcome.get_result()
    cells = item.config.stash.setdefault(_RESULTS, {})
    cells.setdefault(str(notebook.fspath), (notebook, []))[1].append(not report.failed)  # a skipped cell is no failure
    if item.test_outputs is not None:  # type: ignore[attr-defined]
        item.cell.outputs = item.test_outputs  # type: ignore[attr-defined]


def pytest_sessionfinish(session: pytest.Session) -> None:
    out = session.config.getoption("--executed-to")
    if not out:
        return
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    for notebook, passed in session.config.stash.get(_RESULTS, {}).values():
        code_cells = sum(cell.cell_type == "code" for cell in notebook.nb.cells)
        target = folder / Path(str(notebook.fspath)).name
        if passed and all(passed) and len(passed) == code_cells:
            nbformat.write(notebook.nb, target)
        elif target.exists():
            target.unlink()  # an old copy must not stand for a chapter that failed now
