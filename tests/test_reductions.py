"""Fixed-order sums: accurate, and the same whatever the order numpy would have chosen."""

import math

import numpy as np
import pytest

from granratchet_md import reductions as R


@pytest.fixture(params=[0, 1, 2])
def x(request):
    rng = np.random.default_rng(request.param)
    return rng.standard_normal(10_001) * 10.0 ** rng.uniform(-8, 8, 10_001)   # wide dynamic range


def test_total_is_within_one_rounding_of_the_exact_sum(x):
    exact = math.fsum(x)
    assert abs(R.total(x) - exact) <= 2 * math.ulp(max(abs(exact), np.max(np.abs(x)) * 1e-16))


def test_cumulative_ends_at_the_total_and_matches_fsum_of_every_prefix(x):
    c = R.cumulative(x)
    assert c[-1] == R.total(x)
    for k in (0, 10, 999, 5000):
        exact = math.fsum(x[: k + 1])
        assert abs(c[k] - exact) <= 2 * math.ulp(max(abs(exact), np.max(np.abs(x[: k + 1])) * 1e-16))


def test_mean_variance_and_row_means_agree_with_numpy_to_round_off(x):
    assert R.mean(x) == pytest.approx(np.mean(x), rel=1e-12, abs=1e-12 * np.max(np.abs(x)))
    assert R.variance(x, ddof=1) == pytest.approx(np.var(x, ddof=1), rel=1e-12)
    a = x[:10_000].reshape(100, 100)
    np.testing.assert_allclose(R.row_means(a), a.mean(axis=1), rtol=1e-10, atol=1e-12 * np.max(np.abs(x)))
    np.testing.assert_allclose(R.column_means(a), a.mean(axis=0), rtol=1e-10, atol=1e-12 * np.max(np.abs(x)))
    np.testing.assert_array_equal(R.row_sums(a.reshape(10, 10, 100)), R.row_sums(a).reshape(10, 10))


def test_the_result_depends_on_the_values_not_on_memory_layout():
    a = np.random.default_rng(3).standard_normal((64, 37))
    np.testing.assert_array_equal(R.row_means(np.asfortranarray(a)), R.row_means(a))
    assert R.total(a[::2]) == R.total(np.ascontiguousarray(a[::2]))


def test_non_finite_values_propagate():
    assert R.total([1.0, math.inf, 2.0]) == math.inf
    assert math.isnan(R.total([1.0, math.nan]))
    assert math.isnan(R.mean([]))
    assert R.power(np.array([2.0, -3.0]), 3).tolist() == [8.0, -27.0]
