"""Fast mode: one environment variable, ``MINIMM_FAST=1``, shrinks every training budget in the book.

The test command sets it so that every chapter executes in minutes; without it chapters use the budgets
they state. Chapters call :func:`budget` rather than reading the variable themselves, so the switch has
one meaning everywhere.
"""

from __future__ import annotations

import os
from typing import TypeVar

T = TypeVar("T")

FAST_ENV = "MINIMM_FAST"


def fast_mode() -> bool:
    """Whether ``MINIMM_FAST`` is set to a true value (1, true, yes)."""
    return os.environ.get(FAST_ENV, "").strip().lower() in {"1", "true", "yes"}


def budget(full: T, fast: T) -> T:
    """``fast`` in fast mode, else ``full`` (e.g. ``episodes = budget(full=300, fast=5)``)."""
    return fast if fast_mode() else full
