"""The visual analysis tool's frames and animation (paper §IV, Fig. 4).

One frame per snapshot (:mod:`minimm.run.snapshots`), one scatter panel per quantity: the actor's action (one
panel per action dimension), the critic's Q, the forward model's error e, the meta-critic's estimate ẽ and
the intrinsic reward (left out for the baseline, whose reward has none). Each point is a member of the state
set, placed by :func:`minimm.visual.projection.project` (Mountain Car: position and velocity; otherwise t-SNE),
its colour the value. Every panel's colour scale is fixed across frames, from the 1st to the 99th
percentile of its values over all frames (e and ẽ share one scale, so they can be compared; the action's is
symmetric about 0), so a colour means the same value in every frame and a rare spike saturates instead of
washing out the rest. The title gives the episode and its test return.

Output: an mp4 (ffmpeg, from ``imageio-ffmpeg`` or the system) or a gif (Pillow); in a notebook
:func:`show` embeds an HTML5 ``<video>`` within a size budget (2 MB by default: fewer frames and a lower
resolution until it fits), or, without ffmpeg, a static strip of frames.
"""

from __future__ import annotations

import base64
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from minimm.errors import ResultsError
from minimm.kinds import agent_kinds
from minimm.run.snapshots import Snapshots, load_snapshots
from minimm.run.statesets import StateSet, load_stateset
from minimm.visual.projection import project

#: Default size budget of an embedded video, in bytes of HTML.
MAX_HTML_BYTES = 2 * 1024 * 1024
#: The book's text column: 700 px, drawn as 7 inches at 100 dpi, so that a font's points are its size there.
COLUMN_INCHES, COLUMN_DPI = 7.0, 100.0
#: The smallest text of a frame strip, in points at the column's width (ticks, labels, colour bars).
STRIP_FONT = 9.0

_LABELS = {
    "action": "actor π(s)",
    "q": "critic Q(s, π(s))",
    "error": "forward-model error e",
    "estimate": "meta-critic estimate ẽ",
    "intrinsic": "intrinsic reward",
}
_CMAPS = {"action": "coolwarm", "q": "viridis", "error": "magma", "estimate": "magma", "intrinsic": "inferno"}


@dataclass
class AnimationData:
    """What the frames of one run are drawn from: its snapshots, the 2-D position of every state and the
    axis labels."""

    snapshots: Snapshots
    stateset: StateSet
    coords: np.ndarray
    axes: tuple[str, str]
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if len(self.snapshots) == 0:
            raise ValueError(f"{self.snapshots.run} has no snapshots to draw")
        if self.coords.shape != (len(self.stateset), 2):
            raise ValueError(f"coords have shape {self.coords.shape}, expected ({len(self.stateset)}, 2)")
        if self.snapshots.array("q").shape[1] != len(self.stateset):
            raise ValueError(
                f"the snapshots hold {self.snapshots.array('q').shape[1]} states, the state set {len(self.stateset)}"
            )


def animation_data(snapshots: Snapshots, stateset: StateSet, cache: Path | str | None = None) -> AnimationData:
    """Pair a run's snapshots with their state set (checked by its digest) and project the states."""
    if snapshots.stateset_digest != stateset.digest():
        raise ResultsError(f"the snapshots of {snapshots.run} were taken on another state set")
    coords, axes = project(stateset, cache=cache)
    return AnimationData(snapshots, stateset, coords, axes)


def load_animation_data(directory: Path | str, agent: str = "gated", seed: int = 0) -> AnimationData:
    """The snapshots of run (``agent``, ``seed``) in an experiment directory, with its state set.

    Raises ValueError for an unknown agent kind or a run without snapshots there (naming those that have
    them), :class:`ResultsError` for a missing or damaged file.
    """
    directory = Path(directory)
    if agent not in agent_kinds():  # the paper's four and any kind added with minimm.core.motivations.register
        raise ValueError(f"unknown agent {agent!r}; expected one of {', '.join(agent_kinds())}")
    if not directory.is_dir():
        raise ResultsError(f"{directory}: no such results directory")
    files = sorted(directory.glob("*.snapshots.npz"))
    if not files:
        raise ResultsError(f"{directory}: no snapshot files (*.snapshots.npz); train with --snapshot-every K")
    wanted = [p for p in files if p.name.endswith(f"-{agent}-seed{seed}.snapshots.npz")]
    if not wanted:
        have = ", ".join(p.name.removesuffix(".snapshots.npz") for p in files)
        raise ValueError(f"{directory}: no snapshots of agent {agent!r} with seed {seed}; there are: {have}")
    return animation_data(load_snapshots(wanted[0]), load_stateset(directory), cache=directory)


# ---------------------------------------------------------------------- panels and colour scales
@dataclass
class Panel:
    """One scatter panel: its title, its values ``[m, n]`` over all frames, colour map and fixed limits."""

    title: str
    values: np.ndarray
    cmap: str
    limits: tuple[float, float]


def robust_limits(values: np.ndarray, low: float = 1.0, high: float = 99.0) -> tuple[float, float]:
    """The ``low``-th and ``high``-th percentiles of all finite values (widened if they coincide)."""
    finite = np.asarray(values, dtype=np.float64)
    finite = finite[np.isfinite(finite)]
    if finite.size == 0:
        return 0.0, 1.0
    lo, hi = (float(x) for x in np.percentile(finite, [low, high]))
    if hi <= lo:
        pad = max(abs(lo) * 0.01, 1e-12)
        lo, hi = lo - pad, hi + pad
    return lo, hi


def describe_run(data: AnimationData, test_returns: Sequence[float], paper_episodes: int) -> str:
    """One line on a snapshot run: its episodes beside the paper's budget, its snapshots and states, and its
    mean test return (``test_returns``: the run's records), as chapters 14–17 print it."""
    snaps = data.snapshots
    return (
        f"{snaps.agent} seed {snaps.seed} with snapshots, trained alone: {len(test_returns)} episodes (the paper's budget: "
        f"{paper_episodes}), {len(snaps)} snapshots (episodes {snaps.episodes[0]}..{snaps.episodes[-1]}), "
        f"{len(data.stateset)} states; its mean test return {np.mean(test_returns):.1f}"
    )


def panels(data: AnimationData) -> list[Panel]:
    """The panels of a run's frames, in drawing order (see the module docstring)."""
    s = data.snapshots
    out: list[Panel] = []
    action = s.array("action")
    for k in range(action.shape[2]):
        lo, hi = robust_limits(action[:, :, k])
        bound = max(abs(lo), abs(hi))
        title = _LABELS["action"] + (f"[{k}]" if action.shape[2] > 1 else "")
        out.append(Panel(title, action[:, :, k], _CMAPS["action"], (-bound, bound)))
    out.append(Panel(_LABELS["q"], s.array("q"), _CMAPS["q"], robust_limits(s.array("q"))))
    both = np.concatenate([s.array("error"), s.array("estimate")])
    shared = robust_limits(both)
    for name in ("error", "estimate"):
        out.append(Panel(_LABELS[name], s.array(name), _CMAPS[name], shared))
    if s.agent != "baseline":
        out.append(
            Panel(_LABELS["intrinsic"], s.array("intrinsic"), _CMAPS["intrinsic"], robust_limits(s.array("intrinsic")))
        )
    return out


def frame_title(data: AnimationData, j: int) -> str:
    s = data.snapshots
    return f"{s.run}: episode {s.episodes[j]}, test return {s.test_return[j]:.1f}"


# ---------------------------------------------------------------------- drawing
def _scatter_size(n: int) -> float:
    return float(np.clip(16000.0 / n, 3.0, 40.0))


def _figure(data: AnimationData, dpi: float) -> tuple[Any, Callable[[int], None]]:
    """A figure with one panel per quantity, and a function that draws frame j into it."""
    import matplotlib.pyplot as plt

    ps = panels(data)
    fig, axes = plt.subplots(1, len(ps), figsize=(2.9 * len(ps), 3.1), dpi=dpi, squeeze=False, layout="constrained")
    marker = "s" if data.stateset.env == "mountaincar" else "o"
    scatters = []
    for ax, p in zip(axes[0], ps):
        sc = ax.scatter(
            data.coords[:, 0],
            data.coords[:, 1],
            c=p.values[0],
            cmap=p.cmap,
            vmin=p.limits[0],
            vmax=p.limits[1],
            s=_scatter_size(len(data.coords)),
            marker=marker,
            linewidths=0,
        )
        fig.colorbar(sc, ax=ax, shrink=0.85)
        ax.set_title(p.title, fontsize=9)
        ax.set_xlabel(data.axes[0], fontsize=8)
        ax.set_ylabel(data.axes[1], fontsize=8)
        ax.tick_params(labelsize=7)
        scatters.append(sc)
    title = fig.suptitle(frame_title(data, 0), fontsize=10)
    # Lay the figure out once and freeze it: the constrained layout is most of a frame's drawing time, and
    # the frames differ only in colours and title.
    fig.canvas.draw()
    fig.set_layout_engine("none")

    def draw(j: int) -> None:
        for sc, p in zip(scatters, ps):
            sc.set_array(p.values[j])
        title.set_text(frame_title(data, j))

    return fig, draw


def frame_figure(data: AnimationData, j: int, dpi: float = 100) -> Any:
    """One frame (snapshot ``j``) as a static matplotlib figure."""
    if not -len(data.snapshots) <= j < len(data.snapshots):
        raise IndexError(f"snapshot {j} out of range: the run has {len(data.snapshots)}")
    fig, draw = _figure(data, dpi)
    draw(j % len(data.snapshots))
    return fig


def default_frames(data: AnimationData, count: int = 3) -> list[int]:
    """``count`` snapshots spread from the first to the last (early, middle, late)."""
    m = len(data.snapshots)
    return sorted({int(round(x)) for x in np.linspace(0, m - 1, min(count, m))})


def frame_limits(data: AnimationData, j: int) -> list[tuple[float, float]]:
    """Each panel's colour limits fitted to frame ``j`` alone (the forward model's error and the
    meta-critic's estimate still share theirs): late frames, whose values are orders of magnitude smaller
    than the run's early ones, keep their contrast. Actions keep the fixed [-1, 1]-like range of the run."""
    ps = panels(data)
    names = [p.title for p in ps]
    pair = [k for k, title in enumerate(names) if title in (_LABELS["error"], _LABELS["estimate"])]
    joint = robust_limits(np.concatenate([ps[k].values[j] for k in pair])) if pair else None
    out = []
    for k, p in enumerate(ps):
        if k in pair and joint is not None:
            out.append(joint)
        elif p.title.startswith(_LABELS["action"]):
            out.append(p.limits)
        else:
            out.append(robust_limits(p.values[j]))
    return out


def strip_columns(n_panels: int, max_columns: int) -> int:
    """The columns of a frame of ``n_panels`` panels in rows of at most ``max_columns``, balanced: as few
    rows as ``max_columns`` allows, and the panels spread evenly over them, so that no row holds a lone
    panel under full ones (six panels in rows of at most four: 3 + 3, not 4 + 2 or 5 + 1)."""
    if n_panels < 1 or max_columns < 1:
        raise ValueError(f"strip_columns needs n_panels >= 1 and max_columns >= 1, got {n_panels}, {max_columns}")
    rows = -(-n_panels // max_columns)
    return -(-n_panels // rows)


def frame_strip(
    data: AnimationData,
    frames: Sequence[int] | None = None,
    dpi: float = COLUMN_DPI,
    max_columns: int = 4,
    scale: str = "frame",
) -> Any:
    """Several frames as rows of one static figure (default: early, middle and late); the fallback when
    no ffmpeg is found, and the book's printed view of an animation.

    The figure is the text column's width (:data:`COLUMN_INCHES`), its smallest text :data:`STRIP_FONT`
    points there; ``dpi`` sets only the resolution. A frame's panels wrap after ``max_columns`` columns,
    spread evenly over the rows (:func:`strip_columns`), so a run with many panels (Half Cheetah's six
    actions) stays legible. ``scale="frame"`` (default) fits each panel's colours to its
    frame, with a colour bar per panel, so that late frames are not flattened by the run's early values;
    ``scale="run"`` uses the run-wide limits of the animation, one colour bar per column."""
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    if scale not in ("frame", "run"):
        raise ValueError(f"scale must be 'frame' or 'run', got {scale!r}")
    if max_columns < 1:
        raise ValueError(f"max_columns must be at least 1, got {max_columns}")
    frames = default_frames(data) if frames is None else list(frames)
    if not frames:
        raise ValueError("frame_strip needs at least one frame")
    ps = panels(data)
    columns = strip_columns(len(ps), max_columns)
    rows_per_frame = -(-len(ps) // columns)
    panel = COLUMN_INCHES / columns
    fig, axes = plt.subplots(
        len(frames) * rows_per_frame,
        columns,
        # a little under the column: the saved tight box takes in what overhangs the edge (colour bar ticks)
        figsize=(COLUMN_INCHES - 0.2, (0.8 * panel + 0.5) * len(frames) * rows_per_frame + 0.4),
        dpi=dpi,
        squeeze=False,
        layout="constrained",
    )
    small = STRIP_FONT
    marker = "s" if data.stateset.env == "mountaincar" else "o"
    s = data.snapshots
    for f, j in enumerate(frames):
        limits = frame_limits(data, j) if scale == "frame" else [p.limits for p in ps]
        for k, p in enumerate(ps):
            r, c = f * rows_per_frame + k // columns, k % columns
            ax = axes[r, c]
            sc = ax.scatter(
                data.coords[:, 0],
                data.coords[:, 1],
                c=p.values[j],
                cmap=p.cmap,
                vmin=limits[k][0],
                vmax=limits[k][1],
                s=_scatter_size(len(data.coords)) * 0.8,
                marker=marker,
                linewidths=0,
            )
            ax.set_title(p.title if f == 0 or scale == "frame" else "", fontsize=small)
            if scale == "frame":
                bar = fig.colorbar(sc, ax=ax, shrink=0.8)
            elif f == len(frames) - 1:  # one colour bar under the panel's column, for all frames
                bar = fig.colorbar(sc, ax=axes[k // columns :: rows_per_frame, c], shrink=0.6, location="bottom")
            if scale == "frame" or f == len(frames) - 1:
                bar.ax.tick_params(labelsize=small)
                bar.locator = MaxNLocator(3)  # three ticks fit a narrow bar at a legible size
                bar.update_ticks()
                bar.ax.yaxis.get_offset_text().set_fontsize(small)
                bar.ax.xaxis.get_offset_text().set_fontsize(small)
            ax.set_xlabel(data.axes[0], fontsize=small)
            if c == 0:
                ax.set_ylabel(f"ep {s.episodes[j]} (test {s.test_return[j]:.0f})\n{data.axes[1]}", fontsize=small)
            ax.tick_params(labelsize=small)
            ax.xaxis.set_major_locator(MaxNLocator(3))
            ax.yaxis.set_major_locator(MaxNLocator(3))
        for k in range(len(ps), rows_per_frame * columns):  # the empty places of a frame's last row
            axes[f * rows_per_frame + k // columns, k % columns].set_axis_off()
    fig.suptitle(f"{s.run}: snapshots of episodes {[s.episodes[j] for j in frames]}", fontsize=small + 1)
    return fig


def _animation(data: AnimationData, frames: Sequence[int] | None, fps: float, dpi: float) -> tuple[Any, Any]:
    from matplotlib.animation import FuncAnimation

    frames = list(range(len(data.snapshots))) if frames is None else list(frames)
    if not frames:
        raise ValueError("an animation needs at least one frame")
    if min(frames) < 0 or max(frames) >= len(data.snapshots):
        raise IndexError(
            f"frames {min(frames)}..{max(frames)} out of range: the run has {len(data.snapshots)} snapshots"
        )
    fig, draw = _figure(data, dpi)
    return FuncAnimation(fig, draw, frames=frames, interval=1000.0 / fps, blit=False, repeat=True), fig


def animation(data: AnimationData, frames: Sequence[int] | None = None, fps: float = 5.0, dpi: float = 80) -> Any:
    """A matplotlib ``FuncAnimation`` of the snapshots ``frames`` (default all)."""
    return _animation(data, frames, fps, dpi)[0]


def find_ffmpeg() -> str | None:
    """Path of an ffmpeg executable: imageio-ffmpeg's, else one on PATH, else ``None``."""
    try:
        import imageio_ffmpeg

        return imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError):
        return shutil.which("ffmpeg")


def save_animation(
    data: AnimationData, path: Path | str, fps: float = 5.0, dpi: float = 80, frames: Sequence[int] | None = None
) -> Path:
    """Write the animation to ``path``: ``.mp4`` (H.264, needs ffmpeg) or ``.gif`` (Pillow)."""
    import matplotlib
    import matplotlib.pyplot as plt
    from matplotlib.animation import FFMpegWriter, PillowWriter

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".mp4", ".gif"):
        raise ValueError(f"{path}: the animation is written as .mp4 or .gif, not {path.suffix or 'no suffix'!r}")
    if fps <= 0 or dpi <= 0:
        raise ValueError(f"fps and dpi must be > 0, got {fps} and {dpi}")
    writer: Any
    if suffix == ".mp4":
        ffmpeg = find_ffmpeg()
        if ffmpeg is None:
            raise ValueError("writing an mp4 needs ffmpeg: pip install imageio-ffmpeg (or write a .gif)")
        matplotlib.rcParams["animation.ffmpeg_path"] = ffmpeg
        # codec "h264": matplotlib then rounds the frame to even pixel sizes, which yuv420p (the pixel format
        # every browser plays) needs; -movflags faststart lets a browser start before the end.
        writer = FFMpegWriter(
            fps=fps,  # type: ignore[arg-type]  # any rate works; the stubs say int
            codec="h264",
            extra_args=["-pix_fmt", "yuv420p", "-movflags", "+faststart"],
        )
    else:
        writer = PillowWriter(fps=fps)  # type: ignore[arg-type]
    path.parent.mkdir(parents=True, exist_ok=True)
    anim, fig = _animation(data, frames, fps, dpi)
    try:
        anim.save(str(path), writer=writer, dpi=dpi)
    finally:
        plt.close(fig)
    return path


@dataclass
class EmbeddedVideo:
    """An mp4 embedded in HTML, with the settings that made it fit its budget."""

    html: str
    mp4: bytes
    frames: list[int]
    fps: float
    dpi: float

    def _repr_html_(self) -> str:
        return self.html


def video_html(mp4: bytes) -> str:
    """An HTML5 ``<video>`` holding the ``mp4`` bytes (base64), looping, muted, as wide as its page allows."""
    b64 = base64.b64encode(mp4).decode("ascii")
    return (
        f'<video controls loop autoplay muted playsinline style="max-width:100%">'
        f'<source type="video/mp4" src="data:video/mp4;base64,{b64}"></video>'
    )


def embed_video(
    data: AnimationData,
    max_bytes: int = MAX_HTML_BYTES,
    fps: float = 5.0,
    dpi: float = 72,
    frames: Sequence[int] | None = None,
) -> EmbeddedVideo:
    """An HTML5 ``<video>`` of the animation, at most ``max_bytes`` of HTML: first every frame at ``dpi``;
    if that is too large, every 2nd, 4th, ... frame (each still shown 1/fps s; the size grows about
    linearly with the frames, so the stride jumps to where it should fit), then 3/4 and 1/2 of ``dpi``.

    Raises ValueError without ffmpeg, or if not even one frame at half the resolution fits.
    """
    frames = list(range(len(data.snapshots))) if frames is None else list(frames)
    tried: list[tuple[int, float, int]] = []
    stride = 1
    with tempfile.TemporaryDirectory() as tmp:
        for scale in (1.0, 0.75, 0.5):
            stride = max(1, stride // 2)  # a lower resolution may afford more frames again
            while True:
                chosen = frames[::stride]
                path = save_animation(data, Path(tmp) / "frames.mp4", fps=fps, dpi=dpi * scale, frames=chosen)
                raw = path.read_bytes()
                html = video_html(raw)
                tried.append((len(chosen), dpi * scale, len(html)))
                if len(html) <= max_bytes:
                    return EmbeddedVideo(html, raw, chosen, fps, dpi * scale)
                if len(chosen) == 1:
                    break
                stride = max(2 * stride, int(np.ceil(1.1 * stride * len(html) / max_bytes)))
    raise ValueError(f"no version of the video fits in {max_bytes} bytes; tried (frames, dpi, bytes) {tried}")


def show(
    data: AnimationData,
    max_bytes: int = MAX_HTML_BYTES,
    fps: float = 5.0,
    dpi: float = 72,
    frames: Sequence[int] | None = None,
) -> Any:
    """For a notebook: the animation as an ``IPython.display.HTML`` video within ``max_bytes``, or, when no
    ffmpeg is found, a static strip of early, middle and late frames (a matplotlib figure)."""
    if find_ffmpeg() is None:
        return frame_strip(data)
    from IPython.display import HTML

    return HTML(embed_video(data, max_bytes=max_bytes, fps=fps, dpi=dpi, frames=frames).html)


__all__ = [
    "AnimationData",
    "Panel",
    "EmbeddedVideo",
    "animation",
    "animation_data",
    "default_frames",
    "embed_video",
    "find_ffmpeg",
    "frame_figure",
    "frame_limits",
    "frame_strip",
    "load_animation_data",
    "panels",
    "robust_limits",
    "save_animation",
    "show",
    "video_html",
]
