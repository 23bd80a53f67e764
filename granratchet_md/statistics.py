"""Standard errors from correlated samples (shared by every simulation engine and validation).

:func:`block_average` is the blocking method of Flyvbjerg & Petersen (J. Chem. Phys. 91, 461
(1989)): the series is repeatedly halved by averaging neighbours; the naive standard error grows
with the block length until blocks are longer than the correlation time, then stays on a
plateau. The plateau is detected as the first level whose estimate, within its own statistical
error, is not exceeded by any later level. :func:`jackknife` propagates errors to nonlinear
functions of several means (T_r, xi, eta) by delete-one-block jackknife, with blocks at least as
long as the plateau block of every series.

:class:`BlockSeries` keeps many series in memory independent of their length: the block means of
a block length that doubles whenever ``capacity`` blocks are full (so between capacity/2 and
capacity blocks are kept), and the exact totals. Blocking levels below the kept block length are
lost; the estimate on the plateau is not, as long as the plateau is longer than one block.
"""

from __future__ import annotations

import math

import numpy as np

from numba import njit

from .reductions import _total, mean, neumaier, row_means, row_sums, variance

#: blocking stops when fewer blocks than this are left
MIN_BLOCKS = 16


@njit(cache=True)
def _levels(x, lengths, sems, errs) -> int:
    """The blocking levels of the contiguous series ``x`` into the arrays ``lengths``, ``sems``,
    ``errs`` (each at least 64 long: one level per halving); returns how many. The sums are :func:`reductions._total`'s, in the order
    :func:`reductions.variance` adds them."""
    levels = 0
    block = 1
    while x.shape[0] >= MIN_BLOCKS:
        n = x.shape[0]
        centred = x - _total(x) / n
        sem = math.sqrt(_total(centred * centred) / (n - 1) / n)
        lengths[levels], sems[levels], errs[levels] = block, sem, sem / math.sqrt(2.0 * (n - 1))
        levels += 1
        x = 0.5 * (x[0:n - 1:2] + x[1:n:2])
        block *= 2
    return levels


@njit(cache=True)
def _plateau_level(sems, errs) -> int:
    """The first level whose estimate, within twice its error, no later level exceeds (else the
    largest)."""
    for k in range(sems.shape[0]):
        top = sems[k] + 2.0 * errs[k]
        if np.all(sems[k:] <= top):
            return k
    return int(np.argmax(sems))


@njit(cache=True)
def _largest_plateau_block(data) -> int:
    """The largest plateau block length (:func:`correlation_block`) over the rows of ``data``."""
    lengths, sems, errs = np.empty(64, np.int64), np.empty(64), np.empty(64)
    largest = 1
    for r in range(data.shape[0]):
        levels = _levels(np.ascontiguousarray(data[r]), lengths, sems, errs)
        if levels:
            largest = max(largest, lengths[_plateau_level(sems[:levels], errs[:levels])])
    return largest


def blocking_levels(x) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Blocking analysis: ``(block_length, sem, sem_error)`` at each halving level."""
    lengths, sems, errs = np.empty(64, np.int64), np.empty(64), np.empty(64)
    levels = _levels(np.ascontiguousarray(x, dtype=float).reshape(-1), lengths, sems, errs)
    return lengths[:levels], sems[:levels], errs[:levels]


def _plateau(sems: np.ndarray, errs: np.ndarray) -> int:
    return int(_plateau_level(np.asarray(sems, dtype=float), np.asarray(errs, dtype=float)))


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


def jackknife(f, *series, block: int | None = None, means=None) -> tuple[float, float]:
    """``f(mean(s1), mean(s2), ...)`` and its delete-one-block jackknife standard error.

    ``series`` are equal-length correlated series sampled at the same times. ``block`` (in
    samples) defaults to twice the largest plateau block of the series, capped so that at least
    ``MIN_BLOCKS`` blocks remain. ``means``: the series' exact means when the series are block
    means of longer ones (:class:`BlockSeries`); the value is then ``f(*means)``. Returns
    ``(value, sem)``.
    """
    data = np.array([np.asarray(s, dtype=float) for s in series])
    n = data.shape[1]
    value = float(f(*(row_means(data) if means is None else np.asarray(means, dtype=float))))
    if n < MIN_BLOCKS:
        return value, math.nan
    if block is None:
        block = 2 * int(_largest_plateau_block(data))
    block = max(1, min(block, n // MIN_BLOCKS))
    n_blocks = n // block
    blocks = row_means(data[:, : n_blocks * block].reshape(len(data), n_blocks, block))
    total = row_sums(blocks)
    leave_out = (total[:, None] - blocks) / (n_blocks - 1)
    values = np.array([f(*leave_out[:, i]) for i in range(n_blocks)], dtype=float)
    sem = math.sqrt((n_blocks - 1) * variance(values))
    return value, sem


@njit(cache=True, _nrt=False, inline="always")
def push_value(arrays, r, v) -> None:
    """Series r's value ``v`` of the sample being appended to the :meth:`BlockSeries.arrays`
    ``arrays``: its Neumaier total and the pending block's sum (close the sample with
    :func:`close_sample` once every series has its value)."""
    _, pending, totals, compensations, _ = arrays
    totals[r], compensations[r] = neumaier(totals[r], compensations[r], v)
    pending[r] += v


@njit(cache=True, _nrt=False, inline="always")
def close_sample(arrays) -> None:
    """End the sample whose values :func:`push_value` added: a block mean whenever the pending
    block is full, neighbours merged when ``blocks`` (capacity x series) is. ``shape``: [blocks
    in use, block length, samples in the pending block, samples in all]."""
    blocks, pending, _, _, shape = arrays
    capacity, series = blocks.shape
    shape[2] += 1
    shape[3] += 1
    if shape[2] == shape[1]:
        b = shape[0]
        for r in range(series):
            blocks[b, r] = pending[r] / shape[1]
            pending[r] = 0.0
        shape[0] = b + 1
        shape[2] = 0
        if shape[0] == capacity:
            half = capacity // 2
            for k in range(half):
                for r in range(series):
                    blocks[k, r] = 0.5 * (blocks[2 * k, r] + blocks[2 * k + 1, r])
            shape[0] = half
            shape[1] *= 2


@njit(cache=True, _nrt=False)
def _add_samples(values, arrays) -> None:
    """Append the rows of ``values`` (n x series) in order to :meth:`BlockSeries.arrays`."""
    for c in range(values.shape[0]):
        for r in range(values.shape[1]):
            push_value(arrays, r, values[c, r])
        close_sample(arrays)


class BlockSeries:
    """Many correlated series sampled together, appended sample by sample, kept as block means
    (module docstring) and exact totals; bit-identical whatever the samples handed over at once."""

    #: at most this many blocks are kept (even): a run of any length keeps 2048-4096 of them,
    #: enough for the blocking plateau's estimate to be good to ~2 % (sem / sqrt(2 blocks))
    CAPACITY = 4096

    def __init__(self, series: int, capacity: int = CAPACITY):
        self.blocks = np.zeros((capacity, series))
        self.pending = np.zeros(series)
        self.totals = np.zeros(series)
        self.compensations = np.zeros(series)
        self.shape = np.array([0, 1, 0, 0], dtype=np.int64)

    def add(self, values) -> None:
        """Append the rows of ``values`` (n x series): n more samples of every series."""
        values = np.ascontiguousarray(values, dtype=float)
        _add_samples(values, self.arrays())

    def arrays(self) -> tuple:
        """``(blocks, pending, totals, compensations, shape)``: what a kernel appends samples to
        in place, value by value (:func:`push_value`, :func:`close_sample`)."""
        return self.blocks, self.pending, self.totals, self.compensations, self.shape

    @property
    def series(self) -> int:
        """The number of series."""
        return self.blocks.shape[1]

    @property
    def count(self) -> int:
        """Samples appended so far."""
        return int(self.shape[3])

    def means(self) -> np.ndarray:
        """The exact mean of every series (Neumaier totals over the count)."""
        return (self.totals + self.compensations) / max(self.count, 1)

    def kept(self) -> np.ndarray:
        """The complete blocks' means, (series x blocks): the series a blocking analysis reads."""
        return np.ascontiguousarray(self.blocks[: self.shape[0]].T)

    def get_state(self) -> dict:
        """The arrays an exact checkpoint keeps (the blocks in use only)."""
        return {"blocks": self.blocks[: self.shape[0]].copy(), "pending": self.pending.copy(),
                "totals": self.totals.copy(), "compensations": self.compensations.copy(),
                "shape": self.shape.copy()}

    def set_state(self, state: dict) -> None:
        """Restore :meth:`get_state`."""
        kept = np.asarray(state["blocks"], dtype=float)
        self.blocks = np.zeros((self.blocks.shape[0], kept.shape[1]))
        self.blocks[: len(kept)] = kept
        self.pending, self.totals = state["pending"].copy(), state["totals"].copy()
        self.compensations, self.shape = state["compensations"].copy(), state["shape"].astype(np.int64)
