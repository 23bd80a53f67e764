"""Sums in a fixed order, so that stored and compared values do not depend on the CPU.

numpy's ``sum``, ``mean`` and ``var`` add in an order chosen by the SIMD path it dispatches on
the machine at hand (pairwise blocks of 8, 16 or 32 lanes), and its ``power`` may go through a
vector math library on wide-SIMD CPUs: the last bits of a summary then depend on the CPU. The
functions here add element after element in index order with Neumaier's compensation (a
running correction of the rounding error of each addition, so the result is also more accurate
than a plain loop), compiled without fast-math, so every machine adds the same numbers in the
same order and rounds them the same way. Elementwise arithmetic (``+ - * /``, ``sqrt``) is
exactly rounded by IEEE 754 on every CPU and needs nothing here; integer powers are written as
products (:func:`power`). Compiled loops elsewhere add with :func:`neumaier`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def neumaier(s: float, c: float, v: float) -> tuple:
    """One step of Neumaier's compensated sum: ``(s + v, c + its rounding error)``; the sum is
    ``s + c`` at the end (njit, for the compiled loops that add in a fixed order)."""
    t = s + v
    if abs(s) >= abs(v):
        c += (s - t) + v
    else:
        c += (v - t) + s
    return t, c


@njit(cache=True)
def _total(x) -> float:
    """Neumaier-compensated sum of a contiguous float64 array, in index order."""
    s = 0.0
    c = 0.0
    for v in x:
        s, c = neumaier(s, c, v)
    if not math.isfinite(s):      # inf or nan: the compensation is meaningless
        return s
    return s + c


@njit(cache=True)
def _cumulative(x, out) -> None:
    """``out[i]``: the compensated sum of ``x[:i + 1]`` (index order)."""
    s = 0.0
    c = 0.0
    for i in range(len(x)):
        s, c = neumaier(s, c, x[i])
        out[i] = s + c if math.isfinite(s) else s


@njit(cache=True)
def _row_sums(a, out) -> None:
    """``out[i]``: the sum of row ``i`` of the contiguous 2D float64 array ``a``."""
    for i in range(a.shape[0]):
        out[i] = _total(a[i])


def _flat(x) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=np.float64).reshape(-1)


def total(x) -> float:
    """Sum of all elements of ``x`` (any shape), added in index (C) order."""
    return float(_total(_flat(x)))


def mean(x) -> float:
    """Mean of all elements of ``x`` (NaN for no elements)."""
    x = _flat(x)
    return float(_total(x)) / len(x) if len(x) else math.nan


def variance(x, ddof: int = 0) -> float:
    """``sum((x - mean)^2) / (n - ddof)`` over all elements (two passes, fixed order)."""
    x = _flat(x)
    if len(x) <= ddof:
        return math.nan
    d = x - mean(x)
    return float(_total(d * d)) / (len(x) - ddof)


def cumulative(x) -> np.ndarray:
    """Running sums of the 1D array ``x`` (``numpy.cumsum`` in a fixed order)."""
    x = _flat(x)
    out = np.empty_like(x)
    _cumulative(x, out)
    return out


def row_sums(a) -> np.ndarray:
    """Sum over the last axis of ``a`` (shape ``(..., n)`` -> ``(...)``), each in index order."""
    a = np.asarray(a, dtype=np.float64)
    rows = np.ascontiguousarray(a.reshape(-1, a.shape[-1]))
    out = np.empty(rows.shape[0])
    _row_sums(rows, out)
    return out.reshape(a.shape[:-1])


def row_means(a) -> np.ndarray:
    """Mean over the last axis of ``a`` (``a.mean(axis=-1)`` in a fixed order)."""
    a = np.asarray(a, dtype=np.float64)
    return row_sums(a) / a.shape[-1]


def column_means(a) -> np.ndarray:
    """Mean over the first axis of the 2D array ``a`` (``a.mean(axis=0)`` in a fixed order)."""
    return row_means(np.asarray(a, dtype=np.float64).T)


def power(x, p: int):
    """``x ** p`` for a small integer ``p >= 1`` as the product ``x * x * ...`` (left to right):
    exactly rounded multiplications, where ``numpy.power`` may use a CPU's vector math library."""
    out = x
    for _ in range(p - 1):
        out = out * x
    return out
