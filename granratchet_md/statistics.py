"""Standard errors from correlated samples (shared by every simulation engine and validation).

:func:`block_average` is the blocking method of Flyvbjerg & Petersen (J. Chem. Phys. 91, 461
(1989)): the series is repeatedly halved by averaging neighbours; the naive standard error grows
with the block length until blocks are longer than the correlation time, then stays on a
plateau. The plateau is detected as the first level whose estimate, within its own statistical
error, is not exceeded by any later level. :func:`jackknife` propagates errors to nonlinear
functions of several means (T_r, xi, eta) by delete-one-block jackknife, with blocks at least as
long as the plateau block of every series.
"""

from __future__ import annotations

import math

import numpy as np

from .reductions import mean, row_means, row_sums, variance

#: blocking stops when fewer blocks than this are left
MIN_BLOCKS = 16


def blocking_levels(x) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Blocking analysis: ``(block_length, sem, sem_error)`` at each halving level."""
    x = np.asarray(x, dtype=float)
    lengths, sems, errs = [], [], []
    block = 1
    while len(x) >= MIN_BLOCKS:
        n = len(x)
        sem = math.sqrt(variance(x, ddof=1) / n)
        lengths.append(block)
        sems.append(sem)
        errs.append(sem / math.sqrt(2.0 * (n - 1)))
        if n % 2:
            x = x[:-1]
        x = 0.5 * (x[0::2] + x[1::2])
        block *= 2
    return np.array(lengths), np.array(sems), np.array(errs)


def _plateau(sems: np.ndarray, errs: np.ndarray) -> int:
    for k in range(len(sems)):
        if np.all(sems[k:] <= sems[k] + 2.0 * errs[k]):
            return k
    return int(np.argmax(sems))


def block_average(x) -> tuple[float, float]:
    """Mean of a correlated series and its standard error from the blocking plateau.

    Returns ``(mean, sem)``; ``sem`` is NaN when fewer than ``MIN_BLOCKS`` samples exist.
    """
    x = np.asarray(x, dtype=float)
    if len(x) < MIN_BLOCKS:
        return mean(x), math.nan
    _, sems, errs = blocking_levels(x)
    return mean(x), float(sems[_plateau(sems, errs)])


def correlation_block(x) -> int:
    """Block length (in samples) at which the blocking estimate of ``x`` reaches its plateau."""
    lengths, sems, errs = blocking_levels(x)
    if len(lengths) == 0:
        return 1
    return int(lengths[_plateau(sems, errs)])


def jackknife(f, *series, block: int | None = None) -> tuple[float, float]:
    """``f(mean(s1), mean(s2), ...)`` and its delete-one-block jackknife standard error.

    ``series`` are equal-length correlated series sampled at the same times. ``block`` (in
    samples) defaults to twice the largest plateau block of the series, capped so that at least
    ``MIN_BLOCKS`` blocks remain. Returns ``(value, sem)``.
    """
    data = np.array([np.asarray(s, dtype=float) for s in series])
    n = data.shape[1]
    value = float(f(*row_means(data)))
    if n < MIN_BLOCKS:
        return value, math.nan
    if block is None:
        block = 2 * max(correlation_block(s) for s in data)
    block = max(1, min(block, n // MIN_BLOCKS))
    n_blocks = n // block
    blocks = row_means(data[:, : n_blocks * block].reshape(len(data), n_blocks, block))
    total = row_sums(blocks)
    leave_out = (total[:, None] - blocks) / (n_blocks - 1)
    values = np.array([f(*leave_out[:, i]) for i in range(n_blocks)], dtype=float)
    sem = math.sqrt((n_blocks - 1) * variance(values))
    return value, sem
