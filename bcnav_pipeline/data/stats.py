"""``meta/stats.json`` against statistics recomputed from the frames.

Statistics are computed exactly as LeRobot computes them while writing: per episode with
``lerobot.datasets.compute_stats.compute_episode_stats`` (through :func:`episode_stats`, which
fixes the shape LeRobot 0.6.1 gives a one-frame episode) and merged with ``aggregate_stats``.

Shapes follow LeRobot's multi-frame convention: a feature of frame shape ``(D,)`` has stats of
shape ``(D,)``; a feature of frame shape ``(R, D)`` (e.g. ``observation.lidar_stack``, (2, 72))
has stats of shape ``(D,)``, pooled over its ``R`` rows, with ``count`` = number of frames.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .layout import STATS_FILE
from .reader import column_to_numpy, read_episode_records, read_features, read_frame_table

logger = logging.getLogger(__name__)

Stats = dict[str, dict[str, np.ndarray]]

#: Histogram bins of LeRobot's quantile estimate (``RunningQuantileStats`` default).
QUANTILE_BINS = 5000
#: Padding LeRobot puts on either side of an episode's histogram range [feature unit].
QUANTILE_EDGE_PADDING = 1e-10
#: Relative tolerance (of the feature's magnitude) for min, max, mean and std: a few float32
#: ulps, i.e. exact at the precision LeRobot computes float32 statistics in. It absorbs only
#: rounding (merging episode statistics one at a time or all at once; statistics computed from
#: the values before their float32 rounding, as LeRobot's own ``add_frame`` does for timestamps).
EXACT_RTOL = 1e-6
#: Quantiles may differ by this many histogram bin widths: rounding can move a value into the
#: neighbouring bin, which moves the interpolated quantile by at most about two bin widths.
QUANTILE_TOLERANCE_BINS = 2.0


def is_quantile(name: str) -> bool:
    """True for LeRobot's quantile statistics (``q01``, ``q10``, ``q50``, ...)."""
    return name.startswith("q") and name[1:].isdigit()


def episode_stats(episode: dict[str, Any], features: dict[str, dict]) -> dict[str, dict[str, np.ndarray]]:
    """``compute_episode_stats`` of one episode, in the same shapes for any episode length.

    LeRobot 0.6.1 reduces a feature of frame shape ``(R, D)`` over frames *and* rows
    (stats shape ``(D,)``) when an episode has two or more frames, but over frames only (shape
    ``(R, D)``) for a one-frame episode; merging the two then fails (``ValueError`` in
    ``aggregate_stats``, ``ArrowInvalid`` in the episode table). Here the one-frame case is
    reduced like the multi-frame one: over its ``R`` rows, with ``count`` 1.

    Example::

        >>> import numpy as np
        >>> ft = {"x": {"dtype": "float32", "shape": (2, 3), "names": None}}
        >>> stats = episode_stats({"x": np.arange(6, dtype=np.float32).reshape(1, 2, 3)}, ft)
        >>> stats["x"]["mean"].tolist(), stats["x"]["count"].tolist()
        ([1.5, 2.5, 3.5], [1])
    """
    from lerobot.datasets.compute_stats import compute_episode_stats, get_feature_stats

    stats = compute_episode_stats(episode, features)
    for key, values in episode.items():
        if key not in stats or features[key]["dtype"] in ("image", "video"):
            continue
        array = np.asarray(values)
        if array.ndim >= 3 and len(array) == 1:
            rows = array.reshape(-1, array.shape[-1])
            fixed = get_feature_stats(rows, axis=0, keepdims=False)
            fixed["count"] = np.array([len(array)])
            stats[key] = fixed
    return stats


def recompute_stats(root: Path, write: bool = False) -> Stats:
    """Per-feature statistics of every frame column of the dataset at ``root``.

    With ``write=True`` they replace ``meta/stats.json`` (e.g. after editing frames).
    """
    from lerobot.datasets.compute_stats import aggregate_stats
    from lerobot.datasets.io_utils import write_stats

    root = Path(root)
    features = read_features(root, include_defaults=True)
    numeric = {k: v for k, v in features.items() if v["dtype"] not in ("string", "language")}
    table = read_frame_table(root, columns=list(numeric))
    arrays = {}
    for key, ft in numeric.items():
        values = column_to_numpy(table.column(key), ft["shape"])
        arrays[key] = values.reshape(len(values)) if tuple(ft["shape"]) == (1,) else values
    index = arrays["index"]
    per_episode = []
    for record in read_episode_records(root):
        lo = int(np.searchsorted(index, record.dataset_from_index))
        hi = int(np.searchsorted(index, record.dataset_to_index))
        if hi <= lo:
            continue
        episode = {key: values[lo:hi] for key, values in arrays.items()}
        per_episode.append(episode_stats(episode, numeric))
    if not per_episode:
        raise ValueError(f"{root}: no frames to compute statistics from")
    stats = aggregate_stats(per_episode)
    if write:
        write_stats(stats, root)
        logger.info("rewrote %s", root / STATS_FILE)
    return stats


def load_stored_stats(root: Path) -> Stats:
    """``meta/stats.json`` as numpy arrays; ``ValueError`` if missing or unreadable."""
    path = Path(root) / STATS_FILE
    if not path.is_file():
        raise ValueError(f"{path}: missing")
    try:
        raw = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON: {exc}") from None
    return {key: {name: np.asarray(value) for name, value in fields.items()} for key, fields in raw.items()}


def check_stats(
    root: Path, rtol: float = EXACT_RTOL, quantile_bins: float = QUANTILE_TOLERANCE_BINS
) -> list[str]:
    """Differences between ``meta/stats.json`` and recomputed statistics (empty when they agree).

    ``count`` must match exactly; ``min``, ``max``, ``mean`` and ``std`` within
    ``rtol * scale`` (``scale`` = the larger of ``|min|`` and ``|max|`` of that dimension), i.e.
    exactly up to float rounding; quantiles, which LeRobot estimates from per-episode
    histograms of :data:`QUANTILE_BINS` bins, additionally within ``quantile_bins`` bin widths
    of the feature's range (``(max - min) / QUANTILE_BINS``). A freshly written dataset passes
    with the defaults. Each problem names the feature and the statistic, e.g.
    ``"stats['observation.lidar']: stored max, mean differ from recomputed (max |diff| 0.31)"``.
    """
    root = Path(root)
    try:
        stored = load_stored_stats(root)
    except ValueError as exc:
        return [str(exc)]
    fresh = recompute_stats(root)
    problems = []
    for key in sorted(set(fresh) - set(stored)):
        problems.append(f"stats[{key!r}]: missing from {STATS_FILE}")
    for key in sorted(set(stored) - set(fresh)):
        problems.append(f"stats[{key!r}]: in {STATS_FILE} but not a numeric column of the data")
    for key in sorted(set(fresh) & set(stored)):
        differing, worst = [], 0.0
        tolerances = _tolerances(fresh[key], rtol, quantile_bins)
        for name in sorted(fresh[key]):
            expected = np.asarray(fresh[key][name], dtype=np.float64)
            if name not in stored[key]:
                problems.append(f"stats[{key!r}][{name!r}]: missing from {STATS_FILE}")
                continue
            got = np.asarray(stored[key][name], dtype=np.float64)
            if got.size != expected.size:
                problems.append(
                    f"stats[{key!r}][{name!r}]: stored shape {got.shape}, recomputed {expected.shape}"
                )
                continue
            diff = np.abs(got.reshape(expected.shape) - expected)
            if not np.all(diff <= tolerances(name)):  # NaN never agrees
                differing.append(name)
                worst = max(worst, float(np.nanmax(diff)) if np.isfinite(diff).any() else float("inf"))
        if differing:
            problems.append(
                f"stats[{key!r}]: stored {', '.join(differing)} differ from recomputed "
                f"(max |diff| {worst:.3g})"
            )
    return problems


def _tolerances(
    fresh: dict[str, np.ndarray], rtol: float, quantile_bins: float
) -> Callable[[str], np.ndarray | float]:
    """``name -> allowed |stored - recomputed|`` per dimension for one feature's statistics."""
    low = np.asarray(fresh.get("min", 0.0), dtype=np.float64)
    high = np.asarray(fresh.get("max", 0.0), dtype=np.float64)
    scale = np.maximum(np.abs(low), np.abs(high))
    bin_width = (high - low + 2 * QUANTILE_EDGE_PADDING) / QUANTILE_BINS

    def tolerance(name: str) -> np.ndarray | float:
        if name == "count":
            return 0.0
        if is_quantile(name):
            return rtol * scale + quantile_bins * bin_width
        return rtol * scale

    return tolerance
