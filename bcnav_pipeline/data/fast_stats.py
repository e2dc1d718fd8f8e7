"""Per-episode statistics bit-for-bit equal to LeRobot's, without LeRobot's histograms.

LeRobot 0.6.1 (``compute_stats.RunningQuantileStats``) estimates an episode's quantiles from a
5,000-bin histogram per feature dimension: ``np.histogram`` over ``np.linspace(min - 1e-10,
max + 1e-10, 5001)``, a ``cumsum`` and a linear interpolation inside the bin where the
cumulative count reaches ``q * count``. For a rollout episode (10 dimensions over 7 columns)
that is ~3 ms, the largest share of writing many short episodes once LeRobot's other
per-episode costs are gone. The histogram is only ever read at the bins around each quantile,
and every count it holds is ``#{values < edge}``, so the same counts come from comparisons
with the sorted column at those few edges, for all columns of an episode in one pass. All
arithmetic that produces a reported value (means, bin edges, the interpolation) is the same
numpy expression on the same dtypes as LeRobot's, so the results are identical, not just
close (``tests/test_data_fast_stats.py`` compares them bit for bit).

Columns this module does not reproduce itself (one-frame episodes, images, strings) go to
:func:`bcnav_pipeline.data.stats.episode_stats`, i.e. to LeRobot.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .stats import QUANTILE_BINS, QUANTILE_EDGE_PADDING, episode_stats

#: LeRobot's default quantiles and their stats keys (``compute_stats.DEFAULT_QUANTILES``).
QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)
QUANTILE_KEYS = tuple(f"q{int(q * 100):02d}" for q in QUANTILES)


def fast_episode_stats(
    episode: dict[str, Any], features: dict[str, dict]
) -> dict[str, dict[str, np.ndarray]]:
    """:func:`bcnav_pipeline.data.stats.episode_stats` of one episode, computed faster.

    ``episode`` maps feature keys to arrays with a leading time axis, as LeRobot's
    ``save_episode`` holds them after stacking (shape-``(1,)`` features as 1-D arrays).
    Returns one stats dict per numeric key, in ``episode``'s key order. Columns with the same
    dtype and number of rows share one quantile pass (the work is per element, not per
    column, so grouping changes no value).
    """
    stats: dict[str, dict[str, np.ndarray]] = {}
    groups: dict[tuple[str, int], list[tuple[str, np.ndarray, int]]] = {}
    for key, data in episode.items():
        dtype = features[key]["dtype"]
        if dtype in ("string", "language"):
            continue
        array = np.asarray(data)
        if dtype in ("image", "video") or array.shape[0] < 2:
            stats[key] = episode_stats({key: data}, {key: features[key]})[key]
            continue
        batch, stats[key] = _moment_stats(array)
        groups.setdefault((batch.dtype.str, batch.shape[0]), []).append((key, batch, array.ndim))
    for members in groups.values():
        batch = np.concatenate([b for _, b, _ in members], axis=1) if len(members) > 1 else members[0][1]
        low = np.concatenate([stats[key]["min"].reshape(-1) for key, _, _ in members])
        high = np.concatenate([stats[key]["max"].reshape(-1) for key, _, _ in members])
        values, is_edge = _quantiles(batch, low, high)
        first = 0
        for key, part, ndim in members:
            last = first + part.shape[1]
            for k, name in enumerate(QUANTILE_KEYS):
                column = _quantile_array(values[first:last, k], is_edge[first:last, k], batch.dtype)
                stats[key][name] = column.reshape(1) if ndim == 1 else column
            first = last
    return {key: stats[key] for key in episode if key in stats}


def _moment_stats(array: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """LeRobot's 2-D batch of ``array`` and its min, max, mean, std and count.

    ``get_feature_stats(array, axis=0, keepdims=array.ndim == 1)`` without the quantiles, for
    two or more frames: ``RunningQuantileStats.update`` on a fresh instance and
    ``get_statistics``, expression for expression (same dtypes, same rounding). 1-D features
    get LeRobot's ``keepdims`` shape ``(1,)``.
    """
    num_frames = int(array.shape[0])
    batch = array.reshape(-1, 1) if array.ndim == 1 else array
    batch = batch.reshape(-1, batch.shape[-1])
    batch = batch.astype(np.result_type(batch.dtype, np.float32), copy=False)
    num_rows = batch.shape[0]
    mean = np.mean(batch, axis=0)
    mean_of_squares = np.mean(batch**2, axis=0)
    low = np.min(batch, axis=0)
    high = np.max(batch, axis=0)
    # update() folds the batch into its fresh state once more (np.mean is deterministic).
    mean += (mean.copy() - mean) * (num_rows / num_rows)
    mean_of_squares += (mean_of_squares.copy() - mean_of_squares) * (num_rows / num_rows)
    variance = mean_of_squares - mean**2
    stats = {
        "min": low.copy(),
        "max": high.copy(),
        "mean": mean.copy(),
        "std": np.sqrt(np.maximum(0, variance)),
        "count": np.array([num_frames]),
    }
    if array.ndim == 1:
        stats = {k: v if k == "count" else v.reshape(1) for k, v in stats.items()}
    return batch, stats


def _quantiles(batch: np.ndarray, low: np.ndarray, high: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """LeRobot's five histogram quantiles of every column of ``batch``, shape ``(D, 5)``.

    With ``below(e) = #{v < e}`` over a column's ``n`` values, ``np.histogram`` (explicit
    edges, last bin closed) gives ``cumsum[j] = below(edges[j + 1])`` for ``j < bins - 1`` and
    ``n`` for the last bin (``edges[0] <= min`` and ``edges[-1] >= max``). LeRobot's bin for
    target ``t = q * n`` is the first ``j`` with ``cumsum[j] >= t``, i.e. ``>= ceil(t)``: the
    bin holding the ``ceil(t)``-th smallest value. Its value is ``edges[0]`` for bin 0, else
    ``edges[j] + (t - cumsum[j-1]) / (cumsum[j] - cumsum[j-1]) * (edges[j+1] - edges[j])``.

    Returns the values as float64 and a mask of those that are a bin edge (no interpolation),
    which LeRobot keeps in the edges' dtype (see :func:`_quantile_array`).
    """
    num_rows, num_bins = batch.shape[0], QUANTILE_BINS
    ordered = np.sort(batch, axis=0)
    edges = _Edges(low - QUANTILE_EDGE_PADDING, high + QUANTILE_EDGE_PADDING, num_bins + 1)
    targets = np.array([q * num_rows for q in QUANTILES])
    ranks = np.array([math.ceil(q * num_rows) for q in QUANTILES])
    reaching = ordered[ranks - 1].T  # (D, Q): the value whose bin reaches each target
    bins = np.clip(edges.last_at_or_below(reaching), 0, num_bins - 1)
    lower = edges.at(bins)
    upper = edges.at(bins + 1)
    count_before = np.count_nonzero(ordered[:, :, None] < lower[None], axis=0).astype(np.float64)
    count_upto = np.where(
        bins == num_bins - 1, num_rows, np.count_nonzero(ordered[:, :, None] < upper[None], axis=0)
    ).astype(np.float64)
    count_in_bin = count_upto - count_before
    with np.errstate(divide="ignore", invalid="ignore"):
        interpolated = lower + (targets - count_before) / count_in_bin * (upper - lower)
    is_edge = (bins == 0) | (count_in_bin == 0)
    edge_value = np.where(bins == 0, edges.at(np.zeros_like(bins)), lower)
    return np.where(is_edge, edge_value, interpolated).astype(np.float64), is_edge


class _Edges:
    """Rows of ``np.linspace(start[d], stop[d], num)``, bit for bit, evaluated only where asked.

    numpy's ``linspace`` computes ``arange(num) * step + start`` (``step = (stop - start) /
    (num - 1)``), or ``arange(num) / (num - 1) * delta + start`` when the step is 0, and sets
    the last value to ``stop``. (A call with array bounds would switch every row to the second
    formula as soon as one row's step is 0, so the rule is picked per row here.)
    """

    #: Corrections tried after the arithmetic guess of a bin before counting all edges.
    MAX_STEPS = 4

    def __init__(self, start: np.ndarray, stop: np.ndarray, num: int) -> None:
        self.start, self.stop, self.num = start, stop, num
        self.div = num - 1
        self.delta = np.subtract(stop, start)
        self.step = self.delta / self.div

    def at(self, index: np.ndarray) -> np.ndarray:
        """``edges[d, index[d, k]]`` for an index array of shape ``(D, K)``."""
        ramp = index.astype(self.delta.dtype)
        step, delta, start = self.step[:, None], self.delta[:, None], self.start[:, None]
        values = np.where(step == 0, (ramp / self.div) * delta, ramp * step) + start
        return np.where(index >= self.div, self.stop[:, None], values)

    def last_at_or_below(self, values: np.ndarray) -> np.ndarray:
        """Per row, the largest edge index ``j`` with ``edges[d, j] <= values[d, k]``, i.e.
        ``count_nonzero(edges[d] <= value) - 1`` (edges are non-decreasing)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            guess = (values.astype(np.float64) - self.start[:, None]) / self.step[:, None]
        guess = np.where(np.isfinite(guess), guess, self.div)
        index = np.clip(np.floor(guess), 0, self.div).astype(np.int64)
        for _ in range(self.MAX_STEPS):
            up = (index < self.div) & (self.at(np.minimum(index + 1, self.div)) <= values)
            down = (index > 0) & (self.at(index) > values)
            if not (up.any() or down.any()):
                return index
            index = index + up - down
        return self._count_all(values)

    def _count_all(self, values: np.ndarray) -> np.ndarray:
        every = self.at(np.broadcast_to(np.arange(self.num), (len(self.start), self.num)))
        return np.count_nonzero(every[:, None, :] <= values[:, :, None], axis=-1) - 1


def _quantile_array(values: np.ndarray, is_edge: np.ndarray, edge_dtype: np.dtype) -> np.ndarray:
    """One quantile of one feature as LeRobot builds it: ``np.array`` of per-dimension
    scalars, i.e. in the edges' dtype when every value is an edge, else float64."""
    if is_edge.all():
        return values.astype(edge_dtype)
    return values.copy()


def fold_episode_stats(
    per_episode: list[dict[str, dict[str, np.ndarray]]],
) -> dict[str, dict[str, np.ndarray]]:
    """The dataset statistics LeRobot's writer ends with, bit for bit.

    ``LeRobotDatasetMetadata.save_episode`` folds every episode into its running statistics
    with ``aggregate_stats([running, episode])``, ~2 ms per episode. Every step of
    ``aggregate_feature_stats`` is elementwise over a feature's dimensions (the count
    broadcasts), so all features are folded at once here as one flat float64 vector per
    statistic, with the same expressions in the same order. Needs the same features and
    statistics in every episode (true for one dataset).
    """
    first = per_episode[0]
    if len(per_episode) == 1:
        return first
    keys = list(first)
    quantile_names = [n for n in first[keys[0]] if n.startswith("q") and n[1:].isdigit()]
    sizes = [first[key]["mean"].size for key in keys]

    def flat(stats: dict[str, dict[str, np.ndarray]], name: str) -> np.ndarray:
        return np.concatenate([np.asarray(stats[key][name], dtype=np.float64).reshape(-1) for key in keys])

    def flat_variance(stats: dict[str, dict[str, np.ndarray]]) -> np.ndarray:
        # std ** 2 in the statistic's own dtype (float32 for float32 features), as LeRobot does
        return np.concatenate([(stats[key]["std"] ** 2).astype(np.float64).reshape(-1) for key in keys])

    def flat_count(stats: dict[str, dict[str, np.ndarray]]) -> np.ndarray:
        return np.repeat(np.concatenate([stats[key]["count"] for key in keys]), sizes)

    running = {name: flat(first, name) for name in ("min", "max", "mean", *quantile_names)}
    running_variance, running_count = flat_variance(first), flat_count(first)
    for stats in per_episode[1:]:
        count = flat_count(stats)
        total = running_count + count
        mean = flat(stats, "mean")
        total_mean = (running["mean"] * running_count + mean * count) / total
        total_variance = (
            (running_variance + (running["mean"] - total_mean) ** 2) * running_count
            + (flat_variance(stats) + (mean - total_mean) ** 2) * count
        ) / total
        running["min"] = np.minimum(running["min"], flat(stats, "min"))
        running["max"] = np.maximum(running["max"], flat(stats, "max"))
        for name in quantile_names:
            running[name] = (running[name] * running_count + flat(stats, name) * count) / total
        running["mean"] = total_mean
        running_variance = np.sqrt(total_variance) ** 2  # LeRobot keeps the std, not the variance
        running_count = total
    std = np.sqrt(total_variance)
    # np.stack in aggregate_stats promotes min/max to the common dtype of every episode's
    # (int64 from a one-frame episode of an integer feature, else float32 or float64)
    extreme_dtypes = {
        key: np.result_type(*{s[key][name].dtype for s in per_episode for name in ("min", "max")})
        for key in keys
    }
    return _unflatten(first, keys, sizes, running, std, running_count, quantile_names, extreme_dtypes)


def _unflatten(
    first: dict[str, dict[str, np.ndarray]],
    keys: list[str],
    sizes: list[int],
    running: dict[str, np.ndarray],
    std: np.ndarray,
    count: np.ndarray,
    quantile_names: list[str],
    extreme_dtypes: dict[str, np.dtype],
) -> dict[str, dict[str, np.ndarray]]:
    """Per-feature arrays in LeRobot's shapes, dtypes and key order (min, max, mean, std,
    count, q..)."""
    out: dict[str, dict[str, np.ndarray]] = {}
    start = 0
    for key, size in zip(keys, sizes, strict=True):
        part = slice(start, start + size)
        shape = first[key]["mean"].shape
        out[key] = {
            "min": running["min"][part].astype(extreme_dtypes[key]).reshape(shape),
            "max": running["max"][part].astype(extreme_dtypes[key]).reshape(shape),
            "mean": running["mean"][part].reshape(shape),
            "std": std[part].reshape(shape),
            "count": count[start : start + 1].copy(),
        }
        for name in quantile_names:
            out[key][name] = running[name][part].reshape(shape)
        start += size
    return out
