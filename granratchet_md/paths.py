"""The objects' velocity paths integrated over the gas-sample intervals (one compiled kernel).

Each object's V(t) is piecewise constant: it jumps at the object's collisions (the log). The gas's
mean x-velocity u(t) is known at every sample and just before every collision (the log's ``u``;
just after it, u has moved by the disk's share of the impulse, ``reaction (V_after -
V_before)``); between these points it is taken linear. :func:`integrate_paths` integrates, for
every object and every sample interval ``[grid[i], grid[i+1]]``, V, V^2, V^3, W = V - u and W^2
exactly on that path, counts the collisions, and adds the time spent at each V to a histogram.
The interval means go straight into the objects' block series
(:class:`granratchet_md.statistics.BlockSeries`, N_MOMENTS x K series), with no array of
intervals x objects in between (K test objects sampled every interval would otherwise write and
read 5 K values per interval).

A collision belongs to the interval ``grid[i] <= t < grid[i+1]`` (a collision at a sample's time
comes after the sample, as in the engines). The log is read once, in time order (no sort by
object): every sum runs interval by interval, collision by collision inside an interval, then
object by object for the segments that close it, whatever the rows handed over at once, so a
window integrated in chunks gives bit-identical numbers to the window integrated whole. The
objects' running sums are kept moment by moment (N_MOMENTS x K), so that closing an interval is
a few loops over the objects that the compiler vectorises.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .records import (LOG_APPROACH, LOG_NX, LOG_OBJECT, LOG_RECOLLISION, LOG_TIME, LOG_U,
                      LOG_V_AFTER, LOG_V_BEFORE)
from .reductions import neumaier
from .statistics import close_sample, push_value


#: the objects' moments: interval means of V, V^2, V^3, W, W^2; object k's moment q is series
#: ``q K + k`` of their block series
M1, M2, M3, W1, W2 = range(5)
N_MOMENTS = 5
#: rows of ``counts``: collisions above the cut, all collisions, recollisions above the cut, and
#: of them those on the right faces (contact normal n_x >= 0, :data:`records.LAYER_SIDES`)
COUNTS, COUNTS_ALL, RECOLLISIONS, COUNTS_RIGHT, RECOLLISIONS_RIGHT = range(5)
N_COUNTS = 5
#: entries of ``integrals``: the integrals of V and V^2 over the window, summed over the objects
#: (Neumaier sums and their compensations)
INT_V, INT_V2, COMP_V, COMP_V2 = range(4)
#: a jump V_before -> V_after on the fine lattice as one integer:
#: ``(bin(V_before) + JUMP_KEY_OFFSET) * JUMP_KEY_SCALE + bin(V_after) + JUMP_KEY_OFFSET``
JUMP_KEY_OFFSET = np.int64(1 << 30)
JUMP_KEY_SCALE = np.int64(1 << 31)


@njit(cache=True, inline="always")
def jump_key(bin_from, bin_to):
    """The jump between two bins of the fine lattice as one integer (``JUMP_KEY_*``)."""
    return (bin_from + JUMP_KEY_OFFSET) * JUMP_KEY_SCALE + bin_to + JUMP_KEY_OFFSET


@njit(cache=True, _nrt=False)
def scan_log(log, K):
    """One pass over a log's rows (:func:`records.log_rows`): ``(V_min, V_max, outside, recollisions)``,
    the range of V_after, the number of rows naming an object outside 0 ... K - 1, and the
    number of rows marked as recollisions (whatever their approach speed). V_min and V_max
    are NaN when a V_after is not finite; (inf, -inf) for no rows."""
    V_min, V_max = math.inf, -math.inf
    outside = 0
    recollisions = 0
    for j in range(log.shape[0]):
        k = log[j, LOG_OBJECT]
        if not (k >= 0.0 and k < K):            # NaN too
            outside += 1
        V = log[j, LOG_V_AFTER]
        if not math.isfinite(V):
            V_min = V_max = math.nan
        elif V_min == V_min:
            V_min, V_max = min(V_min, V), max(V_max, V)
        recollisions += log[j, LOG_RECOLLISION] == 1.0
    return V_min, V_max, outside, recollisions


@njit(cache=True, inline="always")
def _segment(acc, k, V, a, b, dt):
    """Add the segment of length dt with V constant and W linear from a to b to object k's sums
    (``acc``: N_MOMENTS x K)."""
    acc[M1, k] += dt * V
    acc[M2, k] += dt * V * V
    acc[M3, k] += dt * V * V * V
    acc[W1, k] += dt * 0.5 * (a + b)
    acc[W2, k] += dt * (a * a + a * b + b * b) / 3.0


@njit(cache=True)
def integrate_paths(grid, u_grid, u_variance, log, V_now, reaction, cut, fine_step, hist_lo, hist, series,
                    counts, integrals, V_end, jump_keys):
    """Integrate K objects' paths over the ``n = len(grid) - 1`` intervals of ``grid``.

    ``u_grid``: u at the grid times; ``u_variance``: the variance of u at the grid times not
    resolved by ``u_grid`` (DSMC's undrawn bath noise; its interval mean adds to <W^2>);
    ``log``: the collisions ``grid[0] <= t < grid[n]`` in time order, as rows
    (:func:`records.log_rows`), each naming its object; ``V_now`` (K,): every V
    at ``grid[0]``, left at V at ``grid[n]``. ``reaction``: the disk's share of an impulse on u
    per unit Delta V (-(M/m)/N; 0 for test objects); ``cut``: the approach speed a collision
    must exceed to count in ``COUNTS`` and ``RECOLLISIONS`` (and, on the right faces, contact
    normal n_x >= 0, in ``COUNTS_RIGHT`` and ``RECOLLISIONS_RIGHT``). Appended: n samples of the
    N_MOMENTS x K series ``series`` (:meth:`BlockSeries.arrays`: object k's moment q is series
    ``q K + k``). Written: ``counts`` (n, N_COUNTS), ``V_end`` (n,) (object 0's V at the end of each
    interval), ``jump_keys`` (rows,) (each collision's jump on the fine lattice,
    ``JUMP_KEY_*``); added to: ``hist`` (time at V in the bin ``floor(V / fine_step) -
    hist_lo``) and ``integrals``. Each object's segments are added in time order, the segments
    that close an interval object by object after its collisions.

    Returns the number of rows whose V_before differs from the V before them (an inconsistent log);
    raises ValueError when an array's shape does not fit (the writes are not bounds-checked).
    """
    K = V_now.shape[0]
    n = grid.shape[0] - 1
    rows = log.shape[0]
    if (u_grid.shape[0] != n + 1 or u_variance.shape[0] != n + 1 or counts.shape[0] != n
            or counts.shape[1] != N_COUNTS or V_end.shape[0] != n or jump_keys.shape[0] != rows
            or series[0].shape[1] != N_MOMENTS * K or integrals.shape[0] != 4):
        raise ValueError("integrate_paths: u_grid and u_variance must hold n + 1 values, counts be "
                         "(n, N_COUNTS), V_end (n,), jump_keys one per row, the series N_MOMENTS K")
    t_a = np.full(K, grid[0])      # start of each object's current segment ...
    a = V_now - u_grid[0]          # ... and W there
    dt = np.empty(K)
    bin_now = np.empty(K, np.int64)    # each V's bin on the fine lattice, floor(V / fine_step)
    for k in range(K):
        bin_now[k] = np.int64(math.floor(V_now[k] / fine_step))
    acc = np.zeros((N_MOMENTS, K))
    bad = 0
    j = 0
    sv, cv, sv2, cv2 = integrals[INT_V], integrals[COMP_V], integrals[INT_V2], integrals[COMP_V2]
    for i in range(n):
        g1 = grid[i + 1]
        kept = kept_right = 0
        every = 0
        again = again_right = 0
        while j < rows and log[j, LOG_TIME] < g1:
            time = log[j, LOG_TIME]
            k = np.int64(log[j, LOG_OBJECT])
            V_before, V_after, u = log[j, LOG_V_BEFORE], log[j, LOG_V_AFTER], log[j, LOG_U]
            V = V_now[k]
            _segment(acc, k, V, a[k], V - u, time - t_a[k])
            hist[bin_now[k] - hist_lo] += time - t_a[k]
            if abs(V_before - V) > 1e-9 * (1.0 + abs(V)):
                bad += 1
            bin_before = bin_now[k] if V_before == V else np.int64(math.floor(V_before / fine_step))
            bin_now[k] = np.int64(math.floor(V_after / fine_step))
            jump_keys[j] = jump_key(bin_before, bin_now[k])
            every += 1
            if log[j, LOG_APPROACH] > cut:
                right = log[j, LOG_NX] >= 0.0
                kept += 1
                kept_right += right
                if log[j, LOG_RECOLLISION] == 1.0:
                    again += 1
                    again_right += right
            V_now[k] = V_after
            a[k] = V_after - (u + reaction * (V_after - V_before))
            t_a[k] = time
            j += 1
        # the segments that close the interval, object by object: loops over k that vectorise
        u1 = u_grid[i + 1]
        for k in range(K):
            dt[k] = g1 - t_a[k]
            _segment(acc, k, V_now[k], a[k], V_now[k] - u1, dt[k])
            t_a[k] = g1
            a[k] = V_now[k] - u1
        for k in range(K):
            hist[bin_now[k] - hist_lo] += dt[k]
            sv, cv = neumaier(sv, cv, acc[M1, k])
            sv2, cv2 = neumaier(sv2, cv2, acc[M2, k])
        width = g1 - grid[i]
        for q in (M1, M2, M3, W1):
            for k in range(K):
                push_value(series, q * K + k, acc[q, k] / width)
                acc[q, k] = 0.0
        unresolved = 0.5 * (u_variance[i] + u_variance[i + 1])
        for k in range(K):
            push_value(series, W2 * K + k, acc[W2, k] / width + unresolved)
            acc[W2, k] = 0.0
        close_sample(series)
        V_end[i] = V_now[0]
        counts[i, COUNTS] = kept
        counts[i, COUNTS_ALL] = every
        counts[i, RECOLLISIONS] = again
        counts[i, COUNTS_RIGHT] = kept_right
        counts[i, RECOLLISIONS_RIGHT] = again_right
    integrals[INT_V], integrals[COMP_V], integrals[INT_V2], integrals[COMP_V2] = sv, cv, sv2, cv2
    return bad


@njit(cache=True)
def tally(keys, lo, size):
    """``(distinct, counts)``: the distinct jump keys (:func:`integrate_paths`'s) among ``keys``,
    sorted, and how often each occurs, for keys whose two bins lie in ``[lo, lo + size)``: one
    pass counting every pair of bins (``size^2`` counters) instead of a sort of the keys."""
    dense = np.zeros(size * size, np.int64)
    for key in keys:
        bin_from = key // JUMP_KEY_SCALE - JUMP_KEY_OFFSET - lo
        bin_to = key % JUMP_KEY_SCALE - JUMP_KEY_OFFSET - lo
        dense[bin_from * size + bin_to] += 1
    where = np.flatnonzero(dense)
    return jump_key(where // size + lo, where % size + lo), dense[where]


def fine_index(V, fine_step: float) -> np.ndarray:
    """The bin ``floor(V / fine_step)`` of each V (int64), as :func:`integrate_paths` bins."""
    return np.floor(np.asarray(V, dtype=float) / fine_step).astype(np.int64)
