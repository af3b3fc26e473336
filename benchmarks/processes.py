"""Start benchmark workers together and collect what they report (shared by ``throughput.py`` and ``grid.py``).

Each worker is ``target(*args, barrier, queue)``: it waits at ``barrier`` so that the timed phases of all
workers overlap, then puts one dict on ``queue`` with ``ok`` (and ``error``, a traceback, when not ok).
"""

from __future__ import annotations

import traceback
from typing import Any, Callable, Sequence


def run_together(ctx: Any, target: Callable[..., None], args_per_proc: Sequence[tuple], label: str) -> list[dict]:
    """One process per argument tuple, started together; their reports, or RuntimeError naming ``label``
    with every failed worker's traceback."""
    barrier, queue = ctx.Barrier(len(args_per_proc)), ctx.Queue()
    procs = [ctx.Process(target=target, args=(*a, barrier, queue), daemon=True) for a in args_per_proc]
    for p in procs:
        p.start()
    results = [queue.get() for _ in procs]
    for p in procs:
        p.join()
    errors = [r["error"] for r in results if not r["ok"]]
    if errors:
        raise RuntimeError(f"{label} failed:\n" + "\n".join(errors))
    return results


def report_failure(barrier: Any, queue: Any) -> None:
    """In a worker's ``except`` block: release the workers waiting at ``barrier`` and report the traceback,
    so that the parent never waits for a worker that died."""
    try:
        barrier.abort()
    except Exception:
        pass
    queue.put(dict(ok=False, error=traceback.format_exc()))
