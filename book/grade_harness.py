"""The process in which ``book/grade.py`` runs one exercise of a submission: never run it by hand.

It reads a program from its standard input (JSON: a nonce and a list of cells, each the chapter's own
code, a submission's answer or a check), runs the cells in order in one namespace, and reports on the file
descriptor named on its command line, one line per event, each line starting with the nonce. The cells' own output goes to the
log file named on the command line, not to the report. A check counts as passed only on the line
``<nonce> {"check": ..., "passed": true}``, which this harness writes after the check's code returned and
no function or module of numpy, torch, scipy, math, builtins or minimm was replaced while it ran; the
nonce reaches this process on its standard input, is read before any cell runs and is kept only in a
closure, out of the cells' names (``grade.py`` screens the answers for the ways to reach it).
"""

from __future__ import annotations

import importlib
import json
import os
import sys
import traceback
import types

#: The packages whose functions a check relies on: a check fails if a submission replaced any of them.
WATCHED = ("builtins", "math", "numpy", "scipy", "torch", "minimm")


def first_line(error: BaseException) -> str:
    """The error's type and the first non-empty line of its message (numpy's assertions start with one)."""
    lines = [line.strip() for line in str(error).splitlines() if line.strip()]
    return f"{type(error).__name__}: {lines[0] if lines else ''}".rstrip(": ")[:300]


def snapshot() -> dict[str, tuple[types.ModuleType, dict]]:
    """The watched packages' modules and their names, the testing modules that numpy and torch load
    lazily imported first (a module loaded after the snapshot would not be watched)."""
    for package in ("numpy", "torch"):
        if package in sys.modules:
            importlib.import_module(f"{package}.testing")
    return {name: (module, dict(vars(module))) for name, module in list(sys.modules.items())
            if module is not None and name.split(".")[0] in WATCHED}


def replaced(before: dict[str, tuple[types.ModuleType, dict]]) -> str | None:
    """The first function, class or module of the watched packages that was replaced or deleted since
    ``before`` (new names are not counted: importing adds them)."""
    for name, (module, names) in before.items():
        now = vars(module)
        for key, old in names.items():
            new = now.get(key, replaced)
            if new is not old and (callable(old) or isinstance(old, types.ModuleType)):
                return f"{name}.{key}"
    return None


def main() -> None:
    program = json.loads(sys.stdin.read())
    sys.stdin.close()
    report = os.fdopen(int(sys.argv[2]), "w", buffering=1)
    nonce = program.pop("nonce")

    def send(event: dict) -> None:
        report.write(f"{nonce} {json.dumps(event)}\n")
        report.flush()

    log = os.open(sys.argv[1], os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o600)
    os.dup2(log, 1)
    os.dup2(log, 2)
    namespace: dict = {"__name__": "__main__"}
    for index, cell in enumerate(program.pop("cells")):
        send({"cell": index, "start": True})
        before = snapshot() if cell["kind"] == "check" else {}
        try:
            exec(compile(cell["source"], f"<{cell['id']}>", "exec"), namespace)
            patched = replaced(before) if before else None
        except BaseException as error:  # a cell's failure is reported, and the next cell runs
            traceback.print_exc()
            send({"cell": index, "error": first_line(error), "interrupted": isinstance(error, KeyboardInterrupt)})
            continue
        if patched:
            send({"cell": index, "error": f"the submission replaced {patched} while the check ran"})
        elif cell["kind"] == "check":
            send({"cell": index, "check": cell["id"], "passed": True})
        else:
            send({"cell": index, "ok": True})
    send({"done": True})


if __name__ == "__main__":
    main()
