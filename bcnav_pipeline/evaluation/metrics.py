"""The paper's evaluation metrics and tests (paper §4.3, Fig. 4). Pure numpy/scipy, no I/O.

* success rate with its standard error and a Wilson score interval;
* the modified Hausdorff distance (Dubuisson & Jain 1994) between two planar paths, and its
  inverse (the paper's "Hausdorff distance^-1", higher = more similar);
* the average human demonstration of a task: demos resampled by arc length to N points and
  averaged point-wise;
* Welch t-tests of a reference method against others with a Bonferroni-corrected level;
* means and seeded percentile-bootstrap confidence intervals over training seeds.

Example::

    >>> import numpy as np
    >>> a = np.array([[0.0, 0.0], [1.0, 0.0]]); b = a + [0.0, 0.5]
    >>> modified_hausdorff_distance_m(a, b)
    0.5
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats
from scipy.spatial import cKDTree

ArrayLike = Sequence[float] | np.ndarray

#: Distances below this are treated as this when inverted (a rollout identical to the average
#: demonstration would otherwise have an infinite inverse MHD) [m].
MHD_FLOOR_M = 1e-3


# ---------------------------------------------------------------------------------------------
# Rates and standard errors
# ---------------------------------------------------------------------------------------------


def standard_error(values: ArrayLike) -> float:
    """Standard error of the mean: sample std (ddof=1) / sqrt(n); NaN for fewer than 2 values."""
    arr = np.asarray(values, dtype=np.float64)
    if arr.size < 2:
        return math.nan
    return float(arr.std(ddof=1) / math.sqrt(arr.size))


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion ``successes / n``; (NaN, NaN) when n = 0."""
    if n < 0 or not 0 <= successes <= n:
        raise ValueError(f"need 0 <= successes <= n, got successes={successes}, n={n}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence}")
    if n == 0:
        return math.nan, math.nan
    z = float(stats.norm.ppf(1.0 - (1.0 - confidence) / 2.0))
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1.0 - p) / n + z * z / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


@dataclass(frozen=True)
class RateSummary:
    """Success rate of n trials: rate in [0, 1], its standard error and a Wilson interval."""

    n: int
    successes: int
    rate: float
    stderr: float
    wilson_low: float
    wilson_high: float


def success_rate(outcomes: ArrayLike, confidence: float = 0.95) -> RateSummary:
    """Summarise 0/1 (or bool) trial outcomes. The standard error is that of the mean of the
    0/1 outcomes (ddof=1), i.e. ``sqrt(p (1 - p) / (n - 1))``, matching the Welch test."""
    arr = np.asarray(outcomes, dtype=np.float64).reshape(-1)
    if arr.size and not np.all((arr == 0.0) | (arr == 1.0)):
        raise ValueError("success outcomes must be 0/1 or boolean")
    n = int(arr.size)
    k = int(arr.sum())
    low, high = wilson_interval(k, n, confidence)
    return RateSummary(
        n=n,
        successes=k,
        rate=k / n if n else math.nan,
        stderr=standard_error(arr),
        wilson_low=low,
        wilson_high=high,
    )


# ---------------------------------------------------------------------------------------------
# Paths: modified Hausdorff distance, arc-length resampling, average demonstration
# ---------------------------------------------------------------------------------------------


def _as_path(points: np.ndarray, name: str) -> np.ndarray:
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] == 0:
        raise ValueError(f"{name}: expected a non-empty (N, 2) array of xy points, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: contains non-finite coordinates")
    return arr


def mean_nearest_distance_m(a: np.ndarray, b: np.ndarray) -> float:
    """Directed distance d(A, B): the mean over points of A of the distance to the nearest
    point of B [m]."""
    a = _as_path(a, "a")
    b = _as_path(b, "b")
    distances, _ = cKDTree(b).query(a, k=1)
    return float(np.mean(distances))


def modified_hausdorff_distance_m(a: np.ndarray, b: np.ndarray) -> float:
    """Modified Hausdorff distance (Dubuisson & Jain 1994, their d_22 / "MHD"):
    ``max(d(A, B), d(B, A))`` with ``d`` = :func:`mean_nearest_distance_m` [m]."""
    return max(mean_nearest_distance_m(a, b), mean_nearest_distance_m(b, a))


def inverse_mhd(mhd_m: float, floor_m: float = MHD_FLOOR_M) -> float:
    """The paper's similarity score ``1 / MHD`` [1/m]; distances below ``floor_m`` count as
    ``floor_m`` so the score stays finite."""
    if mhd_m < 0 or not math.isfinite(mhd_m):
        raise ValueError(f"MHD must be a finite non-negative distance, got {mhd_m}")
    return 1.0 / max(float(mhd_m), floor_m)


def path_length_m(points: np.ndarray) -> float:
    """Length of the polyline through ``points`` [m]."""
    pts = _as_path(points, "points")
    return float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))


def resample_by_arc_length(points: np.ndarray, n_points: int) -> np.ndarray:
    """``n_points`` points evenly spaced by arc length along the polyline ``points``, first
    and last points kept, shape (n_points, 2). A path of zero length repeats its point."""
    if n_points < 2:
        raise ValueError(f"n_points must be >= 2, got {n_points}")
    pts = _as_path(points, "points")
    steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    keep = np.concatenate([[True], steps > 0.0])
    pts = pts[keep]
    if len(pts) == 1:
        return np.repeat(pts, n_points, axis=0)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    targets = np.linspace(0.0, s[-1], n_points)
    return np.stack([np.interp(targets, s, pts[:, 0]), np.interp(targets, s, pts[:, 1])], axis=1)


def average_demonstration(demos: Sequence[np.ndarray], n_points: int = 200) -> np.ndarray:
    """The average human demonstration of one task: each demo (start -> goal, (T_i, 2))
    resampled to ``n_points`` by arc length, then averaged point-wise; shape (n_points, 2)."""
    if len(demos) == 0:
        raise ValueError("average_demonstration needs at least one demonstration")
    resampled = [resample_by_arc_length(d, n_points) for d in demos]
    return np.mean(np.stack(resampled), axis=0)


def trajectory_inverse_mhd(
    trajectory_xy_m: np.ndarray, reference_xy_m: np.ndarray, n_points: int = 200
) -> float:
    """Inverse MHD between a rollout and a reference path, both resampled by arc length to
    ``n_points`` first so that neither the control rate nor the speed biases the score."""
    a = resample_by_arc_length(trajectory_xy_m, n_points)
    b = resample_by_arc_length(reference_xy_m, n_points)
    return inverse_mhd(modified_hausdorff_distance_m(a, b))


# ---------------------------------------------------------------------------------------------
# Significance: Welch t-tests with Bonferroni correction
# ---------------------------------------------------------------------------------------------


def bonferroni_alpha(alpha: float, num_comparisons: int) -> float:
    """The per-test level ``alpha / num_comparisons`` (paper: 0.05 / 2 = 0.025)."""
    if num_comparisons < 1:
        raise ValueError(f"num_comparisons must be >= 1, got {num_comparisons}")
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha must lie in (0, 1), got {alpha}")
    return alpha / num_comparisons


def welch_t_test(a: ArrayLike, b: ArrayLike) -> tuple[float, float]:
    """Two-sided Welch t-test (unequal variances) of mean(a) vs mean(b): (t, p).

    NaN values are dropped. Fewer than 2 values in either sample gives (NaN, NaN). When both
    samples have zero variance (e.g. 50/50 successes vs 0/50), the test is degenerate: p = 0
    (t = +-inf) if the means differ, p = 1 (t = 0) if they are equal.
    """
    x = np.asarray(a, dtype=np.float64).reshape(-1)
    y = np.asarray(b, dtype=np.float64).reshape(-1)
    x = x[~np.isnan(x)]
    y = y[~np.isnan(y)]
    if x.size < 2 or y.size < 2:
        return math.nan, math.nan
    if np.ptp(x) == 0.0 and np.ptp(y) == 0.0:
        diff = float(x[0] - y[0])
        if diff == 0.0:
            return 0.0, 1.0
        return math.copysign(math.inf, diff), 0.0
    with warnings.catch_warnings():  # one constant sample is fine for Welch's test
        warnings.simplefilter("ignore", RuntimeWarning)
        result = stats.ttest_ind(x, y, equal_var=False)
    return float(result.statistic), float(result.pvalue)


@dataclass(frozen=True)
class Comparison:
    """One Welch t-test of ``reference`` against ``other`` on ``metric``."""

    metric: str
    reference: str
    other: str
    n_reference: int
    n_other: int
    mean_reference: float
    mean_other: float
    t_statistic: float
    p_value: float
    alpha_corrected: float
    significant: bool

    @property
    def direction(self) -> int:
        """+1 when the reference's mean is the larger, -1 when the other's is, 0 otherwise."""
        diff = self.mean_reference - self.mean_other
        return 0 if math.isnan(diff) or diff == 0.0 else (1 if diff > 0 else -1)


def compare_against_reference(
    reference_values: ArrayLike,
    other_values: Mapping[str, ArrayLike],
    *,
    metric: str,
    reference: str = "bc",
    alpha: float = 0.05,
) -> list[Comparison]:
    """Welch t-tests of the reference method against each method in ``other_values`` (one
    family: Bonferroni level ``alpha / len(other_values)``). A test is significant when its
    p-value is below the corrected level; a NaN p-value is never significant."""
    if not other_values:
        return []
    level = bonferroni_alpha(alpha, len(other_values))
    ref = np.asarray(reference_values, dtype=np.float64).reshape(-1)
    ref = ref[~np.isnan(ref)]
    out = []
    for name, values in other_values.items():
        oth = np.asarray(values, dtype=np.float64).reshape(-1)
        oth = oth[~np.isnan(oth)]
        t, p = welch_t_test(ref, oth)
        out.append(
            Comparison(
                metric=metric,
                reference=reference,
                other=name,
                n_reference=int(ref.size),
                n_other=int(oth.size),
                mean_reference=float(ref.mean()) if ref.size else math.nan,
                mean_other=float(oth.mean()) if oth.size else math.nan,
                t_statistic=t,
                p_value=p,
                alpha_corrected=level,
                significant=bool(p < level) if not math.isnan(p) else False,
            )
        )
    return out


# ---------------------------------------------------------------------------------------------
# Several seeds: mean and bootstrap CI over seeds
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SeedSummary:
    """Mean of one value per seed and its percentile-bootstrap interval over seeds."""

    n_seeds: int
    mean: float
    ci_low: float
    ci_high: float


def bootstrap_over_seeds(
    per_seed_values: ArrayLike,
    *,
    n_resamples: int = 2000,
    confidence: float = 0.95,
    seed: int = 0,
) -> SeedSummary:
    """Mean over seeds and a percentile bootstrap CI (seeds resampled with replacement, with
    ``numpy.random.default_rng(seed)``, so the interval is reproducible). One seed gives a
    zero-width interval; NaN values (e.g. a seed with no successful trial) are dropped."""
    arr = np.asarray(per_seed_values, dtype=np.float64).reshape(-1)
    arr = arr[~np.isnan(arr)]
    if arr.size == 0:
        return SeedSummary(0, math.nan, math.nan, math.nan)
    mean = float(arr.mean())
    if arr.size == 1:
        return SeedSummary(1, mean, mean, mean)
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, arr.size, size=(n_resamples, arr.size))
    means = arr[idx].mean(axis=1)
    tail = (1.0 - confidence) / 2.0
    low, high = np.quantile(means, [tail, 1.0 - tail])
    return SeedSummary(int(arr.size), mean, float(low), float(high))
