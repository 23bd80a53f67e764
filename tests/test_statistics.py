"""Standard errors of correlated series: blocking and block jackknife against exact AR(1) values."""

import math

import numpy as np
import pytest
from scipy.signal import lfilter

from granratchet_md.statistics import BlockSeries, block_average, jackknife


def ar1(a, n, rngen):
    e = rngen.normal(size=n)
    x = np.empty(n)
    x[0] = e[0] / math.sqrt(1 - a * a)
    for i in range(1, n):
        x[i] = a * x[i - 1] + e[i]
    return x


@pytest.mark.parametrize("a", [0.0, 0.8, 0.95])
def test_blocking_error_matches_the_exact_error_of_an_ar1_mean(a):
    rngen = np.random.default_rng(42)
    n, reps = 2 ** 13, 60
    exact = 1.0 / (1.0 - a) / math.sqrt(n)  # asymptotic sem of an AR(1) mean with unit noise
    sems = [block_average(ar1(a, n, rngen))[1] for _ in range(reps)]
    # tolerance: 3 standard errors of the estimator (its scatter over replicas) plus 10% for the
    # known O(tau/n) low bias of blocking on a finite series
    assert abs(np.mean(sems) - exact) < 3 * np.std(sems) / math.sqrt(reps) + 0.1 * exact


def test_naive_error_would_be_too_small_for_correlated_data():
    x = ar1(0.95, 2 ** 13, np.random.default_rng(1))
    assert block_average(x)[1] > 3 * x.std(ddof=1) / math.sqrt(len(x))


def blocking_over_exact(windows: int, reps: int = 200, seed: int = 7) -> tuple[float, float]:
    """Mean (and its standard error) over ``reps`` AR(1) series of correlation time 10 samples
    and length ``windows`` correlation times of the blocking error over the exact finite-n one."""
    a, n = math.exp(-0.1), 10 * windows
    exact = math.sqrt(((1 + a) / (1 - a) - 2 * a * (1 - a ** n) / (n * (1 - a) ** 2)) / (n * (1 - a * a)))
    rngen = np.random.default_rng(seed)
    ratios = []
    for _ in range(reps):
        e = rngen.normal(size=n)
        e[0] /= math.sqrt(1 - a * a)                 # a stationary start
        ratios.append(block_average(lfilter([1.0], [1.0, -a], e))[1] / exact)
    return float(np.mean(ratios)), float(np.std(ratios) / math.sqrt(reps))


def test_blocking_needs_about_a_hundred_correlation_times():
    """The low bias of blocking (at least 16 blocks) that sets CONVERGED_RELAXATIONS = 100: on an
    exponentially correlated series the error comes out about half the exact one at 10
    correlation times, within 25 % at 100 and closer still at 400 (3 standard errors each)."""
    short, short_se = blocking_over_exact(10)
    hundred, hundred_se = blocking_over_exact(100)
    long, long_se = blocking_over_exact(400)
    assert short + 3 * short_se < 0.5
    assert hundred - 3 * hundred_se > 0.75
    assert long - hundred > 3 * math.hypot(long_se, hundred_se) and long < 1.0 + 3 * long_se


def test_jackknife_of_a_linear_function_equals_blocking_and_handles_ratios():
    rngen = np.random.default_rng(3)
    x = ar1(0.5, 2 ** 12, rngen) + 5.0
    y = ar1(0.5, 2 ** 12, rngen) + 2.0
    # two estimators of one error from ~2^12 correlated samples: each scatters by ~1/sqrt(2 n_blocks)
    # (10-20% here), so they must agree within 35% (about 2.5 combined standard deviations)
    v, e = jackknife(lambda a: a, x)
    assert v == pytest.approx(x.mean())
    assert e == pytest.approx(block_average(x)[1], rel=0.35)
    ratio, err = jackknife(lambda a, b: a / b, x, y)
    assert ratio == pytest.approx(x.mean() / y.mean())
    # delta method with independent x and y
    delta = ratio * math.hypot(block_average(x)[1] / x.mean(), block_average(y)[1] / y.mean())
    assert err == pytest.approx(delta, rel=0.35)


def test_short_series_have_no_error_estimate():
    assert math.isnan(block_average([1.0, 2.0, 3.0])[1])


def test_bias_exponent_recovers_a_known_power():
    """The exponent fit of the convergence tests (tests/fitting.py): exact h^2 data give p = 2;
    with noise, the pulls (p - p_true) / p_err have mean ~0 and spread ~1."""
    from tests.fitting import bias_exponent

    h = np.array([5.0, 7.0, 10.0, 14.0, 20.0])
    p, p_err, c = bias_exponent(h, 1.0 - 1e-4 * h ** 2, np.full(5, 1e-6), 1.0, 1e-6)
    assert abs(p - 2.0) < 1e-6 and abs(c - 1e-4) < 1e-9 and p_err < 0.01
    rng = np.random.default_rng(1)
    pulls = []
    for _ in range(400):
        e, e0 = 1e-4 * np.ones(5), 1e-4
        ref = 1.0 + rng.normal() * e0
        p, p_err, _ = bias_exponent(h, 1.0 - 1e-4 * h ** 1.5 + rng.normal(size=5) * e, e, ref, e0)
        pulls.append((p - 1.5) / p_err)
    assert abs(np.mean(pulls)) < 0.2 and 0.8 < np.std(pulls) < 1.25


@pytest.mark.parametrize("capacity", [BlockSeries.CAPACITY, BlockSeries.CAPACITY // 2])
def test_kept_blocks_give_the_errors_of_the_full_series(capacity):
    """2^17 samples of an AR(1) series with a correlation time of ~100 samples, kept as 1024-4096
    blocks (the default capacity and half of it): the mean is exact and the blocking and
    jackknife errors are those of the full series, whose plateau lies beyond one kept block."""
    x = ar1(0.99, 2 ** 17, np.random.default_rng(7))
    kept = BlockSeries(2, capacity)
    kept.add(np.column_stack([x, x * x]))
    blocks, means = kept.kept(), kept.means()
    assert capacity // 2 <= blocks.shape[1] <= capacity and means[0] == pytest.approx(np.mean(x), rel=1e-12)
    full_mean, full_err = block_average(x)
    assert block_average(blocks[0])[1] == pytest.approx(full_err, rel=1e-9)
    variance = lambda a, b: b - a * a
    full = jackknife(variance, x, x * x)
    assert jackknife(variance, *blocks, means=means) == pytest.approx(full, rel=1e-9)
