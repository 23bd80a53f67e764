"""Predictions of a disk's next events: its disk-disk partner, its cell crossing, its contact
with the object, and the update time of the object's region of interest (ROI).

``@njit`` helpers of :mod:`granratchet_md.edmd.kernel` on the :class:`layout.State` container
``s``; a disk's candidate times go into its row of ``P`` (``TDISK``, ``TCELL``, ``TOBJ``) and its
heap key is the earliest of them (:func:`key`). Predictions never return a time in the past.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from granratchet_md.edmd.calendar import heap_update
from granratchet_md.edmd.cells import region_cells
from granratchet_md.edmd.collision import disk_disk_time, object_time
from granratchet_md.edmd.layout import (CNT, CDIR, CX, CY, EXT_XMAX, EXT_XMIN, EXT_YMAX, EXT_YMIN, LX,
                                        LY, MARGIN, MINUS_X, MINUS_Y, NCX, NCY, NEXT, NROI, OT, OV, OX,
                                        OXREF, OY, PART, PCNT, PLUS_X, PLUS_Y, PREFETCH, R_E, SIGMA2, T,
                                        TCELL, TDISK, TOBJ, V_MIN, VX, VY, WX, WY, X, Y)

INF = np.inf


@njit(cache=True, _nrt=False, inline="always")
def wrap(d, L):
    """Minimum image of a coordinate difference in (-L, L)."""
    if d > 0.5 * L:
        return d - L
    if d < -0.5 * L:
        return d + L
    return d


@njit(cache=True, _nrt=False, inline="always")
def cell_index(k, nc):
    """Periodic cell index of ``k`` in ``-1 .. nc`` (one step outside at most)."""
    if k < 0:
        return k + nc
    if k >= nc:
        return k - nc
    return k


@njit(cache=True, _nrt=False, inline="always")
def key(P, i):
    """Disk i's heap key: its earliest candidate event (bath kicks are scheduled apart)."""
    return min(min(P[i, TCELL], P[i, TDISK]), P[i, TOBJ])


@njit(cache=True, _nrt=False, inline="always")
def update(s, i, k):
    """Set heap entry ``i`` (a disk, or N for the ROI) to key ``k``."""
    heap_update(s.hkey, s.hid, s.hpos, i, k, s.ipar[PREFETCH] != 0)


@njit(cache=True, _nrt=False, inline="always")
def move(P, i, t):
    """Bring disk ``i`` to time ``t`` along its straight line."""
    dt = t - P[i, T]
    P[i, X] += P[i, VX] * dt
    P[i, Y] += P[i, VY] * dt
    P[i, T] = t


@njit(cache=True, _nrt=False, inline="always")
def object_at(O, t):
    """The object's x at time t."""
    return O[OX] + O[OV] * (t - O[OT])


@njit(cache=True, _nrt=False, inline="always")
def scan_cell(s, i, c, t, best_t, best_k):
    """Earliest collision of disk i (at time t) with the disks of cell c, against a best so far."""
    P, par = s.P, s.par
    xi = P[i, X]
    yi = P[i, Y]
    vxi = P[i, VX]
    vyi = P[i, VY]
    k = s.head[c]
    while k >= 0:
        if k != i:
            dtk = t - P[k, T]
            dx = wrap(P[k, X] + P[k, VX] * dtk - xi, par[LX])
            dy = wrap(P[k, Y] + P[k, VY] * dtk - yi, par[LY])
            tt = t + disk_disk_time(dx, dy, P[k, VX] - vxi, P[k, VY] - vyi, par[SIGMA2], par[V_MIN])
            if tt < best_t:
                best_t = tt
                best_k = k
        k = s.Q[k, NEXT]
    return best_t, best_k


@njit(cache=True, _nrt=False, inline="always")
def store_partner(s, i, best_t, best_k):
    """Disk i's disk-disk candidate: time, partner and the partner's counter now."""
    s.P[i, TDISK] = best_t
    s.Q[i, PART] = best_k
    s.Q[i, PCNT] = s.Q[best_k, CNT] if best_k >= 0 else 0


@njit(cache=True, _nrt=False, inline="always")
def predict_disks(s, i, t):
    """Full disk-disk prediction of disk i (at time t) over its 3 x 3 cell neighbourhood."""
    ncx = s.ipar[NCX]
    ncy = s.ipar[NCY]
    cx = s.Q[i, CX]
    cy = s.Q[i, CY]
    best_t = INF
    best_k = -1
    for a in range(-1, 2):
        yy = cell_index(cy + a, ncy)
        for b in range(-1, 2):
            xx = cell_index(cx + b, ncx)
            best_t, best_k = scan_cell(s, i, xx + ncx * yy, t, best_t, best_k)
    store_partner(s, i, best_t, best_k)


@njit(cache=True, _nrt=False, inline="always")
def predict_cell(s, i, t):
    """Time and direction of disk i's next cell crossing (never in the past)."""
    P, Q, par = s.P, s.Q, s.par
    vx = P[i, VX]
    vy = P[i, VY]
    tx = INF
    ty = INF
    dx = PLUS_X
    dy = PLUS_Y
    if vx > 0.0:
        tx = ((Q[i, CX] + 1) * par[WX] - P[i, X]) / vx
    elif vx < 0.0:
        tx = (Q[i, CX] * par[WX] - P[i, X]) / vx
        dx = MINUS_X
    if vy > 0.0:
        ty = ((Q[i, CY] + 1) * par[WY] - P[i, Y]) / vy
    elif vy < 0.0:
        ty = (Q[i, CY] * par[WY] - P[i, Y]) / vy
        dy = MINUS_Y
    if tx <= ty:
        P[i, TCELL] = t + max(tx, 0.0)
        Q[i, CDIR] = dx
    else:
        P[i, TCELL] = t + max(ty, 0.0)
        Q[i, CDIR] = dy


@njit(cache=True, _nrt=False, inline="always")
def predict_object(s, i, t):
    """Time of disk i's next contact with the object (nearest periodic image), from time t."""
    P, O, par = s.P, s.O, s.par
    dtk = t - P[i, T]
    rx = wrap(P[i, X] + P[i, VX] * dtk - object_at(O, t), par[LX])
    ry = wrap(P[i, Y] + P[i, VY] * dtk - O[OY], par[LY])
    dt, _, _ = object_time(rx, ry, P[i, VX] - O[OV], P[i, VY], s.verts, s.normals, s.lengths, par[R_E],
                           par[V_MIN])
    return t + dt


@njit(cache=True, _nrt=False, inline="always")
def predict_all(s, i, t):
    """Every candidate event of disk i (which must be at time t)."""
    predict_disks(s, i, t)
    predict_cell(s, i, t)
    if s.roi_flag[s.Q[i, CX] + s.ipar[NCX] * s.Q[i, CY]]:
        s.P[i, TOBJ] = predict_object(s, i, t)
    else:
        s.P[i, TOBJ] = INF


@njit(cache=True, _nrt=False)
def region_time(O, t, par):
    """Time at which the object has moved MARGIN away from the ROI reference position."""
    v = O[OV]
    dx = object_at(O, t) - O[OXREF]
    if v > 0.0:
        return t + max((par[MARGIN] - dx) / v, 0.0)
    if v < 0.0:
        return t + max((-par[MARGIN] - dx) / v, 0.0)
    return INF


@njit(cache=True, _nrt=False)
def set_region(s):
    """Recompute the ROI cells around O[OXREF]; returns (cells now, cells that left).

    Flags after the call: 1 = in the ROI; cells that entered are flagged 2 (and the caller
    re-flags them 1 after predicting their disks), cells that left are listed in ``scratch``
    after the new ones.
    """
    O, par, ipar, cnt = s.O, s.par, s.ipar, s.cnt
    roi_flag, roi_list, scratch = s.roi_flag, s.roi_list, s.scratch
    n_old = cnt[NROI]
    n_new = region_cells(O[OXREF] + par[EXT_XMIN] - par[MARGIN], O[OXREF] + par[EXT_XMAX] + par[MARGIN],
                         O[OY] + par[EXT_YMIN] - par[MARGIN], O[OY] + par[EXT_YMAX] + par[MARGIN],
                         par[WX], par[WY], ipar[NCX], ipar[NCY], scratch)
    for a in range(n_new):
        c = scratch[a]
        roi_flag[c] = 2 if roi_flag[c] == 0 else 3
    n_left = 0
    for a in range(n_old):
        c = roi_list[a]
        if roi_flag[c] == 1:
            roi_flag[c] = 0
            scratch[n_new + n_left] = c
            n_left += 1
    for a in range(n_new):
        roi_list[a] = scratch[a]
    cnt[NROI] = n_new
    return n_new, n_left
