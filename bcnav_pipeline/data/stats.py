"""``meta/stats.json`` against statistics recomputed from the frames.

Statistics are recomputed exactly as LeRobot computes them while writing: per episode with
``lerobot.datasets.compute_stats.compute_episode_stats`` and merged with ``aggregate_stats``.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np

from .layout import STATS_FILE
from .reader import column_to_numpy, read_episode_records, read_features, read_frame_table

logger = logging.getLogger(__name__)

Stats = dict[str, dict[str, np.ndarray]]

QUANTILE_BINS = 5000  # lerobot.datasets.compute_stats.RunningQuantileStats default


def _is_quantile(name: str) -> bool:
    return name.startswith("q") and name[1:].isdigit()


def recompute_stats(root: Path, write: bool = False) -> Stats:
    """Per-feature statistics of every frame column of the dataset at ``root``.

    With ``write=True`` they replace ``meta/stats.json`` (e.g. after editing frames).
    """
    from lerobot.datasets.compute_stats import aggregate_stats, compute_episode_stats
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
        per_episode.append(compute_episode_stats(episode, numeric))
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


def check_stats(root: Path, rtol: float = 1e-4, atol: float = 1e-5) -> list[str]:
    """Differences between ``meta/stats.json`` and recomputed statistics (empty when they agree).

    Each problem names the feature and the statistic, e.g.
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
        # Quantiles come from 5000-bin histograms: a value hopping a bin edge moves them by a bin.
        value_range = np.asarray(fresh[key].get("max", 0.0), dtype=np.float64) - np.asarray(
            fresh[key].get("min", 0.0), dtype=np.float64
        )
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
            got = got.reshape(expected.shape)
            tolerance = atol + (2.0 * value_range / QUANTILE_BINS if _is_quantile(name) else 0.0)
            if not np.all(np.abs(got - expected) <= tolerance + rtol * np.abs(expected)):
                differing.append(name)
                diff = np.abs(got - expected)
                worst = max(worst, float(np.nanmax(diff)) if np.isfinite(diff).any() else float("inf"))
        if differing:
            problems.append(
                f"stats[{key!r}]: stored {', '.join(differing)} differ from recomputed "
                f"(max |diff| {worst:.3g})"
            )
    return problems
