"""The book's figures at the width of its text column (``minimm.figures``): at most 700 px wide as the
notebook saves them, every text at least 9 points as a reader sees it there, and every chapter showing its
figures that way."""

from __future__ import annotations

import base64
import io
import json
import os
import re
from pathlib import Path
from types import SimpleNamespace

import jupytext
import matplotlib
import pytest
import yaml

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.text import Text  # noqa: E402

from minimm import figures  # noqa: E402
from minimm.figures import MIN_POINTS, RC, fit_to_column, keep_as_drawn, use_column_figures  # noqa: E402

BOOK = Path(__file__).resolve().parent.parent / "book"
COLUMN_PX = 700


def png_width(data: bytes) -> int:
    """The width in pixels of a PNG, from its IHDR chunk."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    return int.from_bytes(data[16:20], "big")


def saved(fig) -> bytes:
    """``fig`` as the notebook shows it: a PNG cropped to its drawing, at the figure's dpi."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", bbox_inches="tight", dpi=fig.dpi)
    return buffer.getvalue()


def smallest_text_in_column(fig) -> tuple[float, int]:
    """The smallest visible text of ``fig`` in points as the 700 px column shows it (the saved PNG shrunk to
    the column if wider, a point counted at 100 dpi), and the PNG's width."""
    width = png_width(saved(fig))
    shown = min(1.0, COLUMN_PX / width) * fig.dpi / 100.0
    sizes = [
        t.get_fontsize() * shown
        for t in fig.findobj(Text)
        if t.get_visible() and t.get_text().strip() and (t.axes is None or t.axes.axison)
    ]
    return min(sizes), width


def wide_figure(dpi: float = 100):
    """A figure drawn as chapters drew theirs before: three panels in 13 inches, small legends and notes."""
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.4), dpi=dpi)
    for k, ax in enumerate(axes):
        ax.plot([0, 1, 2], [k, k + 1, k], label=f"curve {k}")
        ax.set_xlabel("episode")
        ax.set_title(f"panel {k}")
        ax.legend(fontsize=7)
    axes[1].text(0.5, 0.5, "a note", fontsize=6)
    axes[2].tick_params(labelsize=7)
    plt.tight_layout()
    return fig


@pytest.fixture(autouse=True)
def _rc():
    with matplotlib.rc_context():
        yield
    plt.close("all")


def test_a_wide_figure_is_unreadable_in_the_column_before_and_readable_after():
    fig = wide_figure()
    before, width = smallest_text_in_column(fig)
    assert width > 1200 and before < 4, "the measure can fail: 7 pt in a 13-inch figure reads as about 3.6 pt"
    fit_to_column(fig)
    after, width = smallest_text_in_column(fig)
    assert after >= MIN_POINTS, f"{after:.1f} pt in the column"
    assert width <= COLUMN_PX, f"{width} px: wider than the column"
    w, h = fig.get_size_inches()
    assert 6 < w <= 7 and h == pytest.approx(3.4 * (w / 13) ** 0.5, rel=0.02), "height by the ratio's square root"


def test_the_column_is_the_same_at_another_dpi():
    fig = fit_to_column(wide_figure(dpi=200))
    smallest, width = smallest_text_in_column(fig)
    assert smallest >= MIN_POINTS and width <= 2 * COLUMN_PX


def test_a_narrow_figure_keeps_its_size_and_only_its_small_text_grows():
    fig, ax = plt.subplots(figsize=(5, 3))
    ax.plot([0, 1], [0, 1], label="a")
    ax.legend(fontsize=8)
    title = ax.set_title("title", fontsize=12)
    fit_to_column(fig)
    assert tuple(fig.get_size_inches()) == (5, 3)
    assert ax.get_legend().get_texts()[0].get_fontsize() == MIN_POINTS and title.get_fontsize() == 12
    assert min(t.get_fontsize() for t in ax.get_xticklabels()) >= MIN_POINTS


def test_a_figure_kept_as_drawn_is_left_alone_and_needs_a_reason():
    fig = keep_as_drawn(wide_figure(), "a diagram")
    fit_to_column(fig)
    assert tuple(fig.get_size_inches()) == (13, 3.4) and smallest_text_in_column(fig)[0] < 4
    with pytest.raises(ValueError, match="give the reason"):
        keep_as_drawn(wide_figure(), " ")


def test_fit_to_column_rejects_a_size_that_is_not_positive():
    fig, _ = plt.subplots()
    for width, points in ((0, 9), (7, -1), (float("nan"), 9)):
        with pytest.raises(ValueError, match="must be positive"):
            fit_to_column(fig, width=width, min_points=points)


def test_use_column_figures_sets_the_rc_and_shows_figures_through_fit_to_column(monkeypatch):
    registered = {}
    formatter = SimpleNamespace(for_type=lambda cls, func: registered.setdefault(cls, func))
    shell = SimpleNamespace(display_formatter=SimpleNamespace(formatters={"image/png": formatter}))
    monkeypatch.setattr("IPython.get_ipython", lambda: shell)
    use_column_figures()
    assert all(matplotlib.rcParams[k] == v for k, v in RC.items())
    assert matplotlib.rcParams["xtick.labelsize"] >= MIN_POINTS and matplotlib.rcParams["legend.fontsize"] >= 9
    [(cls, show)] = registered.items()
    assert cls is matplotlib.figure.Figure
    png = base64.b64decode(show(wide_figure()))
    assert png_width(png) <= COLUMN_PX


def test_use_column_figures_outside_ipython_only_sets_the_rc(monkeypatch):
    monkeypatch.setattr("IPython.get_ipython", lambda: None)
    use_column_figures()
    assert matplotlib.rcParams["figure.dpi"] == RC["figure.dpi"] == 100
    assert figures.COLUMN_INCHES * RC["figure.dpi"] == COLUMN_PX


def chapters() -> list[Path]:
    toc = yaml.safe_load((BOOK / "_toc.yml").read_text())
    stems = [entry["file"] for part in toc["parts"] for entry in part["chapters"]]
    return [BOOK / f"{stem}.py" for stem in stems if (BOOK / f"{stem}.py").exists()]


def test_every_chapter_shows_its_figures_at_the_columns_width():
    found = chapters()
    assert len(found) >= 17
    for path in found:
        setup = next(c for c in jupytext.read(path, fmt="py:percent").cells if c.cell_type == "code")
        assert re.search(r"^use_column_figures\(\)", setup.source, re.M), (
            f"{path.name}: its setup cell does not call use_column_figures()"
        )


EXECUTED = os.environ.get("MINIMM_EXECUTED")
#: The figures shown wider than the column, each kept by `keep_as_drawn` with its reason: (notebook, a line
#: of the cell that draws it).
AS_DRAWN = {("08_gating.ipynb", "keep_as_drawn(fig, "): "the agent's diagram, laid out in data coordinates"}


def test_every_figure_kept_as_drawn_is_listed():
    kept = {(f"{p.stem}.ipynb", "keep_as_drawn(fig, ") for p in chapters() if "keep_as_drawn(fig, " in p.read_text()}
    assert kept == set(AS_DRAWN), "a figure kept wider than the column must be listed in AS_DRAWN"


@pytest.mark.skipif(not EXECUTED, reason="needs the executed chapters of `make test` (MINIMM_EXECUTED)")
def test_the_executed_chapters_figures_fit_the_column():
    notebooks = sorted(Path(EXECUTED).glob("*.ipynb"))
    assert notebooks, f"no executed notebook in {EXECUTED}"
    wide = []
    for path in notebooks:
        for n, cell in enumerate(json.loads(path.read_text())["cells"]):
            for output in cell.get("outputs", []):
                data = output.get("data", {}).get("image/png")
                source = "".join(cell["source"])
                if any(path.name == name and line in source for name, line in AS_DRAWN):
                    continue
                if data and png_width(base64.b64decode(data)) > COLUMN_PX:
                    wide.append(f"{path.name} cell {n}: {png_width(base64.b64decode(data))} px")
    assert not wide, "figures wider than the 700 px column:\n" + "\n".join(wide)
