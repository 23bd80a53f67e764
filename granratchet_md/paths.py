"""The objects' velocity paths integrated over the gas-sample intervals (one compiled kernel).

Each object's V(t) is piecewise constant: it jumps at the object's collisions (the log). The gas's
mean x-velocity u(t) is known at every sample and just before every collision (the log's ``u``;
just after it, u has moved by the disk's share of the impulse, ``reaction (V_after -
V_before)``); between these points it is taken linear. :func:`integrate_paths` integrates, for
every object and every sample interval ``[grid[i], grid[i+1]]``, V, V^2, V^3, W = V - u and W^2
exactly on that path, counts the collisions, and adds the time spent at each V to a histogram.

A collision belongs to the interval ``grid[i] <= t < grid[i+1]`` (a collision at a sample's time
comes after the sample, as in the engines). Every sum runs interval by interval, object by object
inside an interval, and collision by collision, whatever the rows handed over at once, so a
window integrated in chunks gives bit-identical numbers to the window integrated whole.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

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
def _neumaier(s, c, v):
    t = s + v
    if abs(s) >= abs(v):
        c += (s - t) + v
    else:
        c += (v - t) + s
    return t, c


@njit(cache=True)
def integrate_paths(grid, u_grid, time, V_before, V_after, u, approach, recollision, starts, V_now,
                    reaction, cut, fine_step, hist_lo, hist, moments, counts, integrals, V_end):
    """Integrate K objects' paths over the ``n = len(grid) - 1`` intervals of ``grid``.

    ``u_grid``: u at the grid times; the log columns (``time`` ... ``recollision``) hold the
    collisions ``grid[0] <= t < grid[n]`` sorted by object, then time, object k's rows from
    ``starts[k]`` to ``starts[k + 1]``; ``V_now`` (K,): every V at ``grid[0]``, left at V at
    ``grid[n]``. ``reaction``: the disk's share of an impulse on u per unit Delta V (-(M/m)/N;
    0 for test objects); ``cut``: the approach speed a collision must exceed to count in
    ``COUNTS`` and ``RECOLLISIONS``. Written: ``moments`` (N_MOMENTS, K, n), ``counts``
    (N_COUNTS, n), ``V_end`` (n,) (object 0's V at the end of each interval); added to:
    ``hist`` (time at V in the bin ``floor(V / fine_step) - hist_lo``) and ``integrals``.

    Returns the number of rows whose V_before differs from the V before them (an inconsistent log).
    """
    K = V_now.shape[0]
    n = grid.shape[0] - 1
    pos = starts[:K].copy()
    bad = 0
    sv, cv, sv2, cv2 = integrals[INT_V], integrals[COMP_V], integrals[INT_V2], integrals[COMP_V2]
    for i in range(n):
        g0 = grid[i]
        g1 = grid[i + 1]
        kept = 0
        every = 0
        again = 0
        for k in range(K):
            V = V_now[k]
            t_a = g0
            a = V - u_grid[i]
            s1 = 0.0
            s2 = 0.0
            s3 = 0.0
            w1 = 0.0
            w2 = 0.0
            j = pos[k]
            end = starts[k + 1]
            while True:
                last = not (j < end and time[j] < g1)
                t_b = g1 if last else time[j]
                b = V - (u_grid[i + 1] if last else u[j])
                dt = t_b - t_a
                s1 += dt * V
                s2 += dt * V * V
                s3 += dt * V * V * V
                w1 += dt * 0.5 * (a + b)
                w2 += dt * (a * a + a * b + b * b) / 3.0
                hist[int(math.floor(V / fine_step)) - hist_lo] += dt
                if last:
                    break
                if abs(V_before[j] - V) > 1e-9 * (1.0 + abs(V)):
                    bad += 1
                every += 1
                if approach[j] > cut:
                    kept += 1
                    if recollision[j] == 1:
                        again += 1
                V = V_after[j]
                a = V - (u[j] + reaction * (V_after[j] - V_before[j]))
                t_a = t_b
                j += 1
            pos[k] = j
            V_now[k] = V
            if k == 0:
                V_end[i] = V
            width = g1 - g0
            moments[M1, k, i] = s1 / width
            moments[M2, k, i] = s2 / width
            moments[M3, k, i] = s3 / width
            moments[W1, k, i] = w1 / width
            moments[W2, k, i] = w2 / width
            sv, cv = _neumaier(sv, cv, s1)
            sv2, cv2 = _neumaier(sv2, cv2, s2)
        counts[COUNTS, i] = kept
        counts[COUNTS_ALL, i] = every
        counts[RECOLLISIONS, i] = again
    integrals[INT_V], integrals[COMP_V], integrals[INT_V2], integrals[COMP_V2] = sv, cv, sv2, cv2
    return bad


def fine_index(V, fine_step: float) -> np.ndarray:
    """The bin ``floor(V / fine_step)`` of each V (int64), as :func:`integrate_paths` bins."""
    return np.floor(np.asarray(V, dtype=float) / fine_step).astype(np.int64)
