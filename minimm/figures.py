"""The book's figures at the width of its text column, with text a reader can read there.

The HTML book shows a figure at most :data:`~minimm.visual.animation.COLUMN_INCHES` inches wide at
:data:`~minimm.visual.animation.COLUMN_DPI` dots per inch, 700 px: a wider figure is shrunk to the column,
and its text with it (a 13-inch figure's 10-point ticks read as about 5 points). :func:`fit_to_column`
draws a figure at the column's width instead, with every text at least :data:`MIN_POINTS`;
:func:`use_column_figures`, called once at the top of a chapter, does it to every figure the chapter
shows. Introduced in chapter 1.
"""

from __future__ import annotations

import warnings
import weakref
from typing import Any

import matplotlib
from matplotlib.figure import Figure
from matplotlib.text import Text

from minimm.visual.animation import COLUMN_DPI, COLUMN_INCHES

#: The smallest text of a figure, in points at the column's width.
MIN_POINTS = 9.0

#: The matplotlib settings of the book's figures: the column's resolution, and text of at least
#: :data:`MIN_POINTS` (ticks and legends included).
RC: dict[str, Any] = {
    "figure.dpi": COLUMN_DPI,
    "savefig.dpi": "figure",
    "font.size": 10.0,
    "axes.titlesize": 10.0,
    "axes.labelsize": 10.0,
    "xtick.labelsize": MIN_POINTS,
    "ytick.labelsize": MIN_POINTS,
    "legend.fontsize": MIN_POINTS,
    "legend.title_fontsize": MIN_POINTS,
    "figure.titlesize": 11.0,
}


#: The figures :func:`keep_as_drawn` exempts, with the reason each gives.
_AS_DRAWN: weakref.WeakKeyDictionary[Figure, str] = weakref.WeakKeyDictionary()


def keep_as_drawn(fig: Figure, reason: str) -> Figure:
    """Exempt ``fig`` from :func:`fit_to_column` (a diagram laid out in data coordinates, whose labels do not
    fit its boxes at the column's width); ``reason`` says why, and is required. Returns ``fig``."""
    if not reason.strip():
        raise ValueError("keep_as_drawn: give the reason the figure cannot be drawn at the column's width")
    _AS_DRAWN[fig] = reason
    return fig


def fit_to_column(fig: Figure, width: float = COLUMN_INCHES, min_points: float = MIN_POINTS) -> Figure:
    """``fig`` drawn at most ``width`` inches wide, every visible text at least ``min_points``, laid out
    again; returned (changed in place).

    A wider figure is narrowed until its PNG, cropped to the drawing as a notebook saves it, is at most
    ``width`` wide, and its height multiplied by the square root of the same ratio, so that a row of panels
    keeps some height. The layout is redone: by the figure's own layout engine where it has one, else by
    ``tight_layout``. A figure given to :func:`keep_as_drawn` is returned unchanged. Raises ``ValueError`` for a width or a size that is
    not positive.
    """
    if not (width > 0 and min_points > 0):
        raise ValueError(f"fit_to_column: width and min_points must be positive, got {width} and {min_points}")
    if fig in _AS_DRAWN:
        return fig
    pad = float(matplotlib.rcParams["savefig.pad_inches"])
    w, h = fig.get_size_inches()
    if w > width:
        fig.set_size_inches(width - 2 * pad, h * ((width - 2 * pad) / w) ** 0.5)
    fig.canvas.draw()  # creates the tick labels, so that they can be measured
    for ax in fig.axes:
        for name, axis in (("x", ax.xaxis), ("y", ax.yaxis)):
            sizes = [float(t.get_fontsize()) for t in axis.get_ticklabels(which="both") if t.get_text()]
            if sizes and min(sizes) < min_points:
                ax.tick_params(axis=name, which="both", labelsize=min_points)  # type: ignore[arg-type]
    for text in fig.findobj(Text):
        if (
            isinstance(text, Text)
            and text.get_visible()
            and text.get_text().strip()
            and float(text.get_fontsize()) < min_points
        ):
            text.set_fontsize(min_points)
    for _ in range(3):  # the saved PNG is cropped to the drawing plus its pad: narrow until that fits
        if fig.get_layout_engine() is None:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # "not compatible with tight_layout": the layout stays as it was
                fig.tight_layout()
        fig.canvas.draw()
        drawn = fig.get_tightbbox(fig.canvas.get_renderer()).width + 2 * pad  # type: ignore[attr-defined]
        if drawn <= width:
            break
        w, h = fig.get_size_inches()
        fig.set_size_inches(w * width / drawn * 0.99, h * (width / drawn) ** 0.5)
    return fig


def use_column_figures() -> None:
    """Set :data:`RC`, and in an IPython kernel show every figure through :func:`fit_to_column` (as the
    inline backend does, as a PNG cropped to its drawing). Outside IPython it only sets :data:`RC`."""
    matplotlib.rcParams.update(RC)  # type: ignore[arg-type]
    try:
        from IPython import get_ipython
        from IPython.core.pylabtools import print_figure
    except ImportError:  # pragma: no cover - IPython comes with the book's requirements
        return
    shell = get_ipython()
    if shell is None:
        return
    if "inline" in matplotlib.get_backend():
        # the inline backend registers its own PNG formatter when it loads: load it first, then replace that
        import matplotlib_inline.backend_inline  # noqa: F401

    def png(fig: Figure) -> Any:
        return print_figure(fit_to_column(fig), "png", bbox_inches="tight", base64=True)

    shell.display_formatter.formatters["image/png"].for_type(Figure, png)
