"""The objects' velocity paths integrated over the gas-sample intervals (one compiled kernel).

Each object's V(t) is piecewise constant: it jumps at the object's collisions (the log). The gas's
mean x-velocity u(t) is known at every sample and just before every collision (the log's ``u``;
just after it, u has moved by the disk's share of the impulse, ``reaction (V_after -
V_before)``); between these points it is taken linear. :func:`integrate_paths` integrates, for
every object and every sample interval ``[grid[i], grid[i+1]]``, V, V^2, V^3, W = V - u and W^2
exactly on that path, counts the collisions, and adds the time spent at each V to a histogram.

A collision belongs to the interval ``grid[i] <= t < grid[i+1]`` (a collision at a sample's time
comes after the sample, as in the engines). The log is read once, in time order (no sort by
object): every sum runs interval by interval, collision by collision inside an interval, then
object by object for the segments that close it, whatever the rows handed over at once, so a
window integrated in chunks gives bit-identical numbers to the window integrated whole.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .reductions import neumaier

#: rows of ``moments``: interval means of V, V^2, V^3, W, W^2
M1, M2, M3, W1, W2 = range(5)
N_MOMENTS = 5
#: rows of ``counts``: collisions above the cut, all collisions, recollisions above the cut
COUNTS, COUNTS_ALL, RECOLLISIONS = range(3)
N_COUNTS = 3
#: entries of ``integrals``: the integrals of V and V^2 over the window, summed over the objects
#: (Neumaier sums and their compensations)
INT_V, INT_V2, COMP_V, COMP_V2 = range(4)


@njit(cache=True, inline="always")
def _segment(acc, k, V, a, b, dt):
    """Add the segment of length dt with V constant and W linear from a to b to object k's sums."""
    acc[k, M1] += dt * V
    acc[k, M2] += dt * V * V
    acc[k, M3] += dt * V * V * V
    acc[k, W1] += dt * 0.5 * (a + b)
    acc[k, W2] += dt * (a * a + a * b + b * b) / 3.0


@njit(cache=True)
def integrate_paths(grid, u_grid, time, obj, V_before, V_after, u, approach, recollision, V_now,
                    reaction, cut, fine_step, hist_lo, hist, moments, counts, integrals, V_end):
    """Integrate K objects' paths over the ``n = len(grid) - 1`` intervals of ``grid``.

    ``u_grid``: u at the grid times; the log columns (``time`` ... ``recollision``) hold the
    collisions ``grid[0] <= t < grid[n]`` in time order, ``obj`` naming each one's object;
    ``V_now`` (K,): every V at ``grid[0]``, left at V at ``grid[n]``. ``reaction``: the disk's
    share of an impulse on u per unit Delta V (-(M/m)/N; 0 for test objects); ``cut``: the
    approach speed a collision must exceed to count in ``COUNTS`` and ``RECOLLISIONS``. Written:
    ``moments`` (n, N_MOMENTS, K), ``counts`` (n, N_COUNTS), ``V_end`` (n,) (object 0's V at the
    end of each interval); added to: ``hist`` (time at V in the bin ``floor(V / fine_step) -
    hist_lo``) and ``integrals``. Each object's segments are added in time order, the segments
    that close an interval object by object after its collisions.

    Returns the number of rows whose V_before differs from the V before them (an inconsistent log).
    """
    K = V_now.shape[0]
    n = grid.shape[0] - 1
    rows = time.shape[0]
    t_a = np.empty(K)              # start of each object's current segment ...
    a = np.empty(K)                # ... and W there
    acc = np.zeros((K, N_MOMENTS))
    bad = 0
    j = 0
    sv, cv, sv2, cv2 = integrals[INT_V], integrals[COMP_V], integrals[INT_V2], integrals[COMP_V2]
    for i in range(n):
        g0 = grid[i]
        g1 = grid[i + 1]
        for k in range(K):
            t_a[k] = g0
            a[k] = V_now[k] - u_grid[i]
            for q in range(N_MOMENTS):
                acc[k, q] = 0.0
        kept = 0
        every = 0
        again = 0
        while j < rows and time[j] < g1:
            k = obj[j]
            V = V_now[k]
            dt = time[j] - t_a[k]
            _segment(acc, k, V, a[k], V - u[j], dt)
            hist[int(math.floor(V / fine_step)) - hist_lo] += dt
            if abs(V_before[j] - V) > 1e-9 * (1.0 + abs(V)):
                bad += 1
            every += 1
            if approach[j] > cut:
                kept += 1
                if recollision[j] == 1:
                    again += 1
            V_now[k] = V_after[j]
            a[k] = V_after[j] - (u[j] + reaction * (V_after[j] - V_before[j]))
            t_a[k] = time[j]
            j += 1
        width = g1 - g0
        for k in range(K):
            V = V_now[k]
            dt = g1 - t_a[k]
            _segment(acc, k, V, a[k], V - u_grid[i + 1], dt)
            hist[int(math.floor(V / fine_step)) - hist_lo] += dt
            for q in range(N_MOMENTS):
                moments[i, q, k] = acc[k, q] / width
            sv, cv = neumaier(sv, cv, acc[k, M1])
            sv2, cv2 = neumaier(sv2, cv2, acc[k, M2])
        V_end[i] = V_now[0]
        counts[i, COUNTS] = kept
        counts[i, COUNTS_ALL] = every
        counts[i, RECOLLISIONS] = again
    integrals[INT_V], integrals[COMP_V], integrals[INT_V2], integrals[COMP_V2] = sv, cv, sv2, cv2
    return bad


def fine_index(V, fine_step: float) -> np.ndarray:
    """The bin ``floor(V / fine_step)`` of each V (int64), as :func:`integrate_paths` bins."""
    return np.floor(np.asarray(V, dtype=float) / fine_step).astype(np.int64)
