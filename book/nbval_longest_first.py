"""A pytest plugin for the nbval stage of ``make test``: the chapters that take longest run first.

    pytest --nbval build/notebooks -n 2 --dist loadscope -p nbval_longest_first   # (book/ on the path)

xdist hands the notebooks to its workers in collection order, alphabetical by default; a long chapter
near the end (11_scale, with its local and Ray grids) then runs alone while the other worker waits. With
the longest first, the short ones fill in at the end. The order is by the chapters' nbval times in fast
mode; a chapter not named here keeps its place after them.
"""

from __future__ import annotations

import pytest

LONGEST_FIRST = ("11_scale", "07_visual_analysis", "10_halfcheetah", "06_population", "03_forward_model",
                 "09_lunarlander", "05_gating", "04_meta_critic", "08_mountaincar")


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    rank = {stem: i for i, stem in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.stem, len(rank)))  # a stable sort: each chapter's cells keep their order
