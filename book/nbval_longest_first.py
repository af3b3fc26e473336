"""A pytest plugin for the nbval stage of ``make test``: the chapters that take longest run first.

    pytest --nbval build/notebooks -n 2 --dist loadscope -p nbval_longest_first   # (book/ on the path)

xdist hands the notebooks to its workers in collection order, alphabetical by default; a long chapter
near the end (appendix_f_scale, with its local and Ray grids) then runs alone while the other worker waits. With
the longest first, the short ones fill in at the end. The order is by the chapters' nbval times in fast
mode; a chapter not named here keeps its place after them.
"""

from __future__ import annotations

import pytest

LONGEST_FIRST = ("appendix_f_scale", "12_visual_analysis", "17_halfcheetah", "appendix_e_population", "06_forward_model",
                 "16_lunarlander", "08_gating", "07_meta_critic", "14_mountaincar")


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    rank = {stem: i for i, stem in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.stem, len(rank)))  # a stable sort: each chapter's cells keep their order
