"""Exact tests of bcnav_pipeline.evaluation.metrics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy import stats

from bcnav_pipeline.evaluation import metrics


def brute_force_mhd(a: np.ndarray, b: np.ndarray) -> float:
    """Dubuisson & Jain's MHD written out with Python loops."""

    def directed(p: np.ndarray, q: np.ndarray) -> float:
        total = 0.0
        for x in p:
            total += min(math.hypot(x[0] - y[0], x[1] - y[1]) for y in q)
        return total / len(p)

    return max(directed(a, b), directed(b, a))


paths = st.integers(1, 25).flatmap(
    lambda n: arrays(
        np.float64, (n, 2), elements=st.floats(-50, 50, allow_nan=False, allow_infinity=False)
    )
)


@settings(max_examples=200, deadline=None)
@given(paths, paths)
def test_mhd_matches_brute_force(a: np.ndarray, b: np.ndarray) -> None:
    assert metrics.modified_hausdorff_distance_m(a, b) == pytest.approx(brute_force_mhd(a, b), abs=1e-9)


@settings(max_examples=100, deadline=None)
@given(paths, paths)
def test_mhd_is_symmetric_and_zero_on_itself(a: np.ndarray, b: np.ndarray) -> None:
    assert metrics.modified_hausdorff_distance_m(a, b) == pytest.approx(
        metrics.modified_hausdorff_distance_m(b, a), abs=1e-12
    )
    assert metrics.modified_hausdorff_distance_m(a, a) == 0.0


def test_mhd_known_value_uses_mean_not_max() -> None:
    a = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    b = np.array([[0.0, 1.0], [1.0, 1.0], [2.0, 4.0]])
    # d(A,B) = (1 + 1 + sqrt(1 + 9))/3... nearest to (2,0) is (1,1): sqrt(2)
    d_ab = (1.0 + 1.0 + math.sqrt(2.0)) / 3.0
    d_ba = (1.0 + 1.0 + 4.0) / 3.0
    assert metrics.mean_nearest_distance_m(a, b) == pytest.approx(d_ab)
    assert metrics.mean_nearest_distance_m(b, a) == pytest.approx(d_ba)
    assert metrics.modified_hausdorff_distance_m(a, b) == pytest.approx(2.0)


def test_mhd_rejects_bad_shapes() -> None:
    with pytest.raises(ValueError, match=r"expected a non-empty \(N, 2\) array"):
        metrics.modified_hausdorff_distance_m(np.zeros((3, 3)), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="non-finite"):
        metrics.modified_hausdorff_distance_m(np.array([[0.0, np.nan]]), np.zeros((2, 2)))


def test_inverse_mhd() -> None:
    assert metrics.inverse_mhd(0.5) == 2.0
    assert metrics.inverse_mhd(0.0) == 1.0 / metrics.MHD_FLOOR_M
    with pytest.raises(ValueError, match="finite non-negative"):
        metrics.inverse_mhd(-1.0)


def test_resample_by_arc_length_even_spacing() -> None:
    path = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 0.0], [3.0, 1.0]])  # length 4, duplicate pt
    out = metrics.resample_by_arc_length(path, 5)
    np.testing.assert_allclose(out, [[0, 0], [1, 0], [2, 0], [3, 0], [3, 1]], atol=1e-12)
    assert metrics.path_length_m(path) == pytest.approx(4.0)


def test_resample_zero_length_path_repeats_point() -> None:
    out = metrics.resample_by_arc_length(np.array([[1.0, 2.0], [1.0, 2.0]]), 4)
    np.testing.assert_array_equal(out, np.tile([1.0, 2.0], (4, 1)))


def test_average_demonstration_is_pointwise_mean_by_arc_length() -> None:
    # Two straight demos from (0,0) to (4,0) offset by +-1 in y, sampled at different rates.
    d1 = np.stack([np.linspace(0, 4, 9), np.ones(9)], axis=1)
    d2 = np.stack([np.linspace(0, 4, 3), -np.ones(3)], axis=1)
    avg = metrics.average_demonstration([d1, d2], n_points=5)
    np.testing.assert_allclose(avg, np.stack([np.linspace(0, 4, 5), np.zeros(5)], axis=1))
    with pytest.raises(ValueError, match="at least one"):
        metrics.average_demonstration([], n_points=5)


def test_trajectory_inverse_mhd_independent_of_sampling_rate() -> None:
    ref = np.array([[0.0, 0.0], [10.0, 0.0]])
    dense = np.stack([np.linspace(0, 10, 101), np.full(101, 0.5)], axis=1)
    sparse = dense[::25]
    assert metrics.trajectory_inverse_mhd(dense, ref) == pytest.approx(2.0)
    assert metrics.trajectory_inverse_mhd(sparse, ref) == pytest.approx(2.0)


def test_success_rate_and_standard_error() -> None:
    s = metrics.success_rate([1, 1, 1, 0])
    assert (s.n, s.successes, s.rate) == (4, 3, 0.75)
    assert s.stderr == pytest.approx(np.std([1, 1, 1, 0], ddof=1) / 2.0)
    assert s.stderr == pytest.approx(math.sqrt(0.75 * 0.25 / 3))
    with pytest.raises(ValueError, match="0/1"):
        metrics.success_rate([0.5])


def test_wilson_interval_known_values() -> None:
    # Reference values (statsmodels proportion_confint method="wilson").
    low, high = metrics.wilson_interval(8, 10)
    assert low == pytest.approx(0.4901625, abs=1e-6)
    assert high == pytest.approx(0.9433178, abs=1e-6)
    low, high = metrics.wilson_interval(0, 50)
    assert low == 0.0 and high == pytest.approx(0.0713476, abs=1e-6)
    assert all(math.isnan(v) for v in metrics.wilson_interval(0, 0))
    with pytest.raises(ValueError, match="successes <= n"):
        metrics.wilson_interval(3, 2)


def test_welch_matches_scipy_and_degenerate_cases() -> None:
    a = [0.1, 0.5, 0.9, 0.7, 0.4]
    b = [0.2, 0.3, 0.25, 0.1]
    t, p = metrics.welch_t_test(a, b)
    ref = stats.ttest_ind(a, b, equal_var=False)
    assert (t, p) == pytest.approx((ref.statistic, ref.pvalue))
    # Hand-computed Welch statistic.
    va, vb = np.var(a, ddof=1) / 5, np.var(b, ddof=1) / 4
    assert t == pytest.approx((np.mean(a) - np.mean(b)) / math.sqrt(va + vb))
    assert metrics.welch_t_test([1] * 50, [0] * 50) == (math.inf, 0.0)
    assert metrics.welch_t_test([1] * 5, [1] * 5) == (0.0, 1.0)
    assert all(math.isnan(v) for v in metrics.welch_t_test([1.0], [0.0, 1.0]))


def test_compare_against_reference_bonferroni() -> None:
    rng = np.random.default_rng(0)
    bc = rng.normal(1.0, 0.1, 50)
    others = {"bojarski": rng.normal(0.5, 0.1, 50), "pfeiffer": bc + rng.normal(0, 0.01, 50)}
    out = metrics.compare_against_reference(bc, others, metric="inv_mhd", reference="bc", alpha=0.05)
    assert [c.other for c in out] == ["bojarski", "pfeiffer"]
    assert all(c.alpha_corrected == 0.025 for c in out)
    assert out[0].significant and not out[1].significant
    assert out[0].p_value == pytest.approx(stats.ttest_ind(bc, others["bojarski"],
                                                           equal_var=False).pvalue)
    assert metrics.bonferroni_alpha(0.05, 4) == 0.0125
    with pytest.raises(ValueError, match=">= 1"):
        metrics.bonferroni_alpha(0.05, 0)


def test_compare_nan_p_is_not_significant() -> None:
    out = metrics.compare_against_reference([1.0], {"x": [0.0, 0.0]}, metric="m")
    assert math.isnan(out[0].p_value) and not out[0].significant


def test_bootstrap_over_seeds_is_seeded_and_brackets_mean() -> None:
    vals = [0.8, 0.9, 0.7, 1.0, 0.85]
    a = metrics.bootstrap_over_seeds(vals, n_resamples=500, seed=3)
    b = metrics.bootstrap_over_seeds(vals, n_resamples=500, seed=3)
    assert a == b
    assert a.mean == pytest.approx(np.mean(vals))
    assert min(vals) <= a.ci_low <= a.mean <= a.ci_high <= max(vals)
    one = metrics.bootstrap_over_seeds([0.5])
    assert (one.n_seeds, one.mean, one.ci_low, one.ci_high) == (1, 0.5, 0.5, 0.5)
    assert metrics.bootstrap_over_seeds([math.nan]).n_seeds == 0
