"""Random streams: reproducible, independent per stream, correct distributions."""

import numpy as np
import pytest
from numba import njit

from granratchet_md import rng


@njit(cache=True)
def draw(state, n):
    out = np.empty((n, 3))
    for i in range(n):
        out[i, 0] = rng.uniform(state)
        out[i, 1] = rng.normal(state)
        out[i, 2] = rng.exponential(state)
    return out


def test_same_seed_same_numbers_and_streams_differ():
    a, b = draw(rng.seed_state(3), 1000), draw(rng.seed_state(3), 1000)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, draw(rng.seed_state(3, stream=1), 1000))
    assert not np.array_equal(a, draw(rng.seed_state(4), 1000))


def test_state_copy_continues_the_stream():
    s = rng.seed_state(9)
    draw(s, 10)
    saved = s.copy()
    assert np.array_equal(draw(s, 100), draw(saved, 100))


def test_distributions():
    n = 400_000
    x = draw(rng.seed_state(1), n)
    u, z, e = x[:, 0], x[:, 1], x[:, 2]
    assert u.min() >= 0 and u.max() < 1
    for sample, mean, var in ((u, 0.5, 1 / 12), (z, 0.0, 1.0), (e, 1.0, 1.0)):
        assert abs(sample.mean() - mean) < 4 * np.sqrt(var / n)
    assert np.mean(z ** 4) == pytest.approx(3.0, abs=4 * np.sqrt(96 / n))  # var of z^4 is 105 - 9
    assert np.mean(z ** 3) == pytest.approx(0.0, abs=4 * np.sqrt(15 / n))


@njit(cache=True, _nrt=False)
def fill_normal(state, out):
    for i in range(out.shape[0]):
        out[i] = rng.normal(state)


@njit(cache=True, _nrt=False)
def fill_exponential(state, out):
    for i in range(out.shape[0]):
        out[i] = rng.exponential(state)


def _chi2_against_layers(z, edges, cdf):
    counts = np.histogram(z, edges)[0]
    expected = np.diff(cdf(edges)) * z.size
    return np.sum((counts - expected) ** 2 / expected), counts.size - 1


@pytest.mark.parametrize("law", ["normal", "exponential"])
def test_ziggurats_are_exact_in_every_layer_and_in_the_tail(law):
    """Counts between the ziggurat's own layer edges (where a wrong table or wedge test shows)
    and beyond R (the tail algorithm) against the exact probabilities: chi^2 within 4 standard
    deviations sqrt(2 dof) of its dof, the tail count within 4 Poisson errors."""
    from scipy.stats import expon, norm
    z = np.empty(4_000_000)
    if law == "normal":
        fill_normal(rng.seed_state(11), z)
        x, R, dist = rng.ZIGGURAT_X[1:], rng.ZIGGURAT_R, norm     # R = x_1 > ... > x_256 = 0
        edges = np.concatenate([[-np.inf], -x, x[::-1][1:], [np.inf]])
        tail, expected_tail = np.count_nonzero(np.abs(z) > R), 2 * norm.sf(R) * z.size
    else:
        fill_exponential(rng.seed_state(12), z)
        x, R, dist = rng.ZIGGURAT_EXP_X[1:], rng.ZIGGURAT_EXP_R, expon
        edges = np.concatenate([x[::-1], [np.inf]])
        tail, expected_tail = np.count_nonzero(z > R), expon.sf(R) * z.size
    chi2, dof = _chi2_against_layers(z, edges, dist.cdf)
    assert abs(chi2 - dof) < 4 * np.sqrt(2 * dof)
    assert abs(tail - expected_tail) < 4 * np.sqrt(expected_tail)
    assert x[-2] > 0 and np.all(np.diff(x) < 0)
