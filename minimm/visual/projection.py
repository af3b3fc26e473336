"""Where each member of a state set is drawn: the raw axes, or a t-SNE map (paper §IV, Fig. 4).

Mountain Car's states are two-dimensional, so its frames use position and velocity themselves. Lunar
Lander's 8 and Half Cheetah's 26 dimensions are mapped to 2D once per state set by t-SNE (scikit-learn,
seeded, on the standardised states) and the map is cached beside the set as ``stateset.tsne.npz``. The cache
is keyed by a SHA-256 of the states and the t-SNE settings: a changed set (or perplexity, or seed) is
recomputed, an unchanged one is read back. The cache is derived data, so an unreadable or stale one is
simply recomputed and replaced.
"""

from __future__ import annotations

import hashlib
import io
from pathlib import Path

import numpy as np

from minimm.run.records import atomic_write_bytes
from minimm.run.statesets import RAW_AXES, STATESET_FILE, StateSet, standardise

#: File name of the t-SNE cache beside ``stateset.npz``.
TSNE_FILE = "stateset.tsne.npz"

#: Axis labels of a t-SNE map.
TSNE_AXES: tuple[str, str] = ("t-SNE 1", "t-SNE 2")


def projection_key(states: np.ndarray, perplexity: float, seed: int) -> str:
    """SHA-256 of the states (float32 bytes and shape) and the t-SNE settings."""
    states = np.ascontiguousarray(states, dtype=np.float32)
    h = hashlib.sha256(repr((states.shape, float(perplexity), int(seed))).encode())
    h.update(states.tobytes())
    return h.hexdigest()


def _tsne(points: np.ndarray, perplexity: float, seed: int) -> np.ndarray:
    """2-D t-SNE embedding of ``points [n, d]`` (n >= 4)."""
    from sklearn.manifold import TSNE

    perplexity = min(perplexity, (len(points) - 1) / 3.0)  # scikit-learn needs perplexity < n
    return (
        TSNE(n_components=2, perplexity=perplexity, init="pca", learning_rate="auto", random_state=seed)
        .fit_transform(points)
        .astype(np.float64)
    )


def _cache_path(cache: Path | str) -> Path:
    cache = Path(cache)
    if cache.is_dir():
        return cache / TSNE_FILE
    if cache.name == STATESET_FILE:
        return cache.with_name(TSNE_FILE)
    return cache


def project(
    stateset: StateSet, cache: Path | str | None = None, perplexity: float = 30.0, seed: int = 0
) -> tuple[np.ndarray, tuple[str, str]]:
    """2-D coordinates ``[n, 2]`` of the set's states and the axis labels.

    Two-dimensional states are their own coordinates. Others are mapped by t-SNE, cached in ``cache`` (a
    directory, the state set file, or the cache file itself) when given.
    """
    states = stateset.states
    if states.shape[1] == 2:
        return states.astype(np.float64), RAW_AXES.get(stateset.env, ("state 0", "state 1"))
    if len(states) < 4:
        raise ValueError(f"t-SNE needs at least 4 states, the set has {len(states)}")
    key = projection_key(states, perplexity, seed)
    path = _cache_path(cache) if cache is not None else None
    if path is not None and path.exists():
        try:
            with np.load(path, allow_pickle=False) as data:
                if str(data["key"]) == key and data["coords"].shape == (len(states), 2):
                    return data["coords"].astype(np.float64), TSNE_AXES
        except Exception:  # noqa: BLE001 - a damaged cache is recomputed below
            pass
    coords = _tsne(standardise(states), perplexity, seed)
    if path is not None:
        buffer = io.BytesIO()
        np.savez_compressed(buffer, key=np.array(key), coords=coords)
        atomic_write_bytes(path, buffer.getvalue())
    return coords, TSNE_AXES
