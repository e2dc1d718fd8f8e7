"""Per-episode statistics bit-for-bit equal to LeRobot's ``compute_episode_stats``, faster.

LeRobot 0.6.1 (``compute_stats.RunningQuantileStats``) estimates an episode's quantiles from a
5,000-bin histogram per feature *dimension*, in a Python loop: ``np.linspace(min - 1e-10,
max + 1e-10, 5001)``, ``np.histogram``, and per quantile a ``cumsum`` and a linear
interpolation inside the bin where the cumulative count reaches ``t = q * count``. A bcnav
training sample has 178 such dimensions (72-beam lidar and semantic vectors), so this loop
dominates writing a dataset (``bcnav bench data`` times it beside the whole write). Here
all dimensions of an episode go through one vectorised pass, and the result is the same, not
just close, because:

* min, max, mean, mean of squares and std are the expressions ``update`` and
  ``get_statistics`` evaluate on a fresh instance, on the same array, in the same dtypes;
* the edges are ``np.linspace``'s own arithmetic per row (:class:`LinspaceRows`), from bounds
  rounded as LeRobot rounds them (numpy 2 promotion: a float32 minimum stays float32);
* with explicit edges ``np.histogram`` counts by ``searchsorted``, so ``cumsum[j]`` is
  ``#{v < edges[j + 1]}`` (all ``n`` values for the last, closed bin), and the first bin with
  ``cumsum[j] >= t`` is the bin holding the ``ceil(t)``-th smallest value: it is found from
  the sorted column, and its two counts by comparing the column with its two edges;
* the interpolation is LeRobot's expression on the same dtypes (float32 edges, float64
  counts), and the quantile array gets the dtype ``np.array`` gives LeRobot's list of scalars.

The argument holds for numpy 2.0-2.2, which lerobot 0.6.1 requires, and the writer runs only
with the lerobot it was tested with (:data:`bcnav_pipeline.data.writer.TESTED_LEROBOT_VERSIONS`);
``tests/test_data_fast_stats.py`` compares the two bit for bit on awkward columns (constant,
ties, signed zeros, large offsets, integers, stacks, 1 to 4,001 frames). One-frame episodes,
images and strings go to :func:`bcnav_pipeline.data.stats.episode_stats`, i.e. to LeRobot.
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
    edges = LinspaceRows(low - QUANTILE_EDGE_PADDING, high + QUANTILE_EDGE_PADDING, num_bins + 1)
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


class LinspaceRows:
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
