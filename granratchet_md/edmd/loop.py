"""The event loop: ``@njit`` kernels that run the exact dynamics between two times.

One pending event per disk (the earliest of its candidate disk-disk collision, object
collision and cell crossing) sits in the heap of :mod:`.calendar`; the object owns one more
heap entry (id N), the update of its region of interest (ROI). Bath kicks follow a fixed
round-robin schedule outside the heap (:func:`_bath_kick`). Disks move on straight
lines between events and carry their own clock (lazy update). Disk-disk candidates are
invalidated lazily: an event stores the partner's collision counter and is discarded when it
pops with a changed counter. Object candidates are re-predicted eagerly for every disk of the
ROI whenever the object's velocity changes.

The state at a stop is never touched (no synchronisation), so chunking a run into several
``advance`` calls gives the identical trajectory.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from granratchet_md import rng
from granratchet_md.edmd.calendar import heap_build, heap_update
from granratchet_md.edmd.cells import cell_insert, cell_remove, region_cells
from granratchet_md.edmd.collision import (contact_normal, disk_disk_time, object_impulse,
                                           object_time, surface_alpha)
from granratchet_md.edmd.layout import (ALPHA_DD, ALPHA_L, ALPHA_R, BATH_A, BATH_B, BATH_DT,
                                        CDIR, CNT, CROSS, CX, CY, DD, E_BATH, E_DD, E_OBJ, EPS2, EVENTS,
                                        EXT_XMAX, EXT_XMIN, EXT_YMAX, EXT_YMIN,
                                        HAS_OBJ, INVALID, KICK, KICK_STEP, KNEXT, KROUND, LX, LY, MARGIN, MINUS_X,
                                        MINUS_Y, NCX, NCY, NEXT, NLOG, NROI, NSAMP, OBJC, OT,
                                        OV, OX, OXREF, OY, PART, PCNT, PLUS_X, PLUS_Y, R_E,
                                        ROIEV, SAMPLE_DT, SHIFT, SHIFTS, SIGMA2, T, TC, TCACT,
                                        TCELL, TDISK, TKICK, TLAST, TOBJ, TOFF, TSAMP, V_MIN, VX, VY,
                                        WX, WY, X, Y)
from granratchet_md.edmd.prefetch import PREFETCH_MIN_ENTRIES, prefetch_disk, prefetch_next_event

INF = np.inf
#: a disk-object event whose contact lies further than this in time uses the nearest-point normal
CONTACT_SLACK = 1e-9
#: status codes of :func:`advance`
REACHED, LOG_FULL, SAMPLES_FULL, BUDGET = 0, 1, 2, 3


# ----------------------------------------------------------------------------- helpers
@njit(cache=True, _nrt=False, inline="always")
def _wrap(d, L):
    """Minimum image of a coordinate difference in (-L, L)."""
    if d > 0.5 * L:
        return d - L
    if d < -0.5 * L:
        return d + L
    return d


@njit(cache=True, _nrt=False, inline="always")
def _cell_index(k, nc):
    """Periodic cell index of ``k`` in ``-1 .. nc`` (one step outside at most)."""
    if k < 0:
        return k + nc
    if k >= nc:
        return k - nc
    return k


@njit(cache=True, _nrt=False, inline="always")
def _key(P, i):
    """Disk i's heap key: its earliest candidate event (bath kicks are scheduled apart)."""
    return min(min(P[i, TCELL], P[i, TDISK]), P[i, TOBJ])


@njit(cache=True, _nrt=False, inline="always")
def _move(P, i, t):
    """Bring disk ``i`` to time ``t`` along its straight line."""
    dt = t - P[i, T]
    P[i, X] += P[i, VX] * dt
    P[i, Y] += P[i, VY] * dt
    P[i, T] = t


@njit(cache=True, _nrt=False, inline="always")
def _scan_cell(P, Q, head, i, c, t, par, best_t, best_k):
    """Earliest collision of disk i (at time t) with the disks of cell c, against a best so far."""
    xi = P[i, X]
    yi = P[i, Y]
    vxi = P[i, VX]
    vyi = P[i, VY]
    k = head[c]
    while k >= 0:
        if k != i:
            dtk = t - P[k, T]
            dx = _wrap(P[k, X] + P[k, VX] * dtk - xi, par[LX])
            dy = _wrap(P[k, Y] + P[k, VY] * dtk - yi, par[LY])
            tt = t + disk_disk_time(dx, dy, P[k, VX] - vxi, P[k, VY] - vyi, par[SIGMA2], par[V_MIN])
            if tt < best_t:
                best_t = tt
                best_k = k
        k = Q[k, NEXT]
    return best_t, best_k


@njit(cache=True, _nrt=False, inline="always")
def _predict_disks(P, Q, head, i, t, par, ipar):
    """Full disk-disk prediction of disk i (at time t) over its 3 x 3 cell neighbourhood."""
    ncx = ipar[NCX]
    ncy = ipar[NCY]
    cx = Q[i, CX]
    cy = Q[i, CY]
    best_t = INF
    best_k = -1
    for a in range(-1, 2):
        yy = _cell_index(cy + a, ncy)
        for b in range(-1, 2):
            xx = _cell_index(cx + b, ncx)
            best_t, best_k = _scan_cell(P, Q, head, i, xx + ncx * yy, t, par, best_t, best_k)
    _store_partner(P, Q, i, best_t, best_k)


@njit(cache=True, _nrt=False, inline="always")
def _store_partner(P, Q, i, best_t, best_k):
    P[i, TDISK] = best_t
    Q[i, PART] = best_k
    Q[i, PCNT] = Q[best_k, CNT] if best_k >= 0 else 0


@njit(cache=True, _nrt=False, inline="always")
def _predict_cell(P, Q, i, t, par):
    """Time and direction of disk i's next cell crossing (never in the past)."""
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
def _object_at(O, t):
    return O[OX] + O[OV] * (t - O[OT])


@njit(cache=True, _nrt=False, inline="always")
def _predict_object(P, i, t, O, par, verts, normals, lengths):
    """Time of disk i's next contact with the object (nearest periodic image), from time t."""
    dtk = t - P[i, T]
    rx = _wrap(P[i, X] + P[i, VX] * dtk - _object_at(O, t), par[LX])
    ry = _wrap(P[i, Y] + P[i, VY] * dtk - O[OY], par[LY])
    dt, _, _ = object_time(rx, ry, P[i, VX] - O[OV], P[i, VY], verts, normals, lengths, par[R_E], par[V_MIN])
    return t + dt


@njit(cache=True, _nrt=False, inline="always")
def _predict_all(P, Q, head, i, t, O, par, ipar, roi_flag, verts, normals, lengths):
    """Every candidate event of disk i (which must be at time t)."""
    _predict_disks(P, Q, head, i, t, par, ipar)
    _predict_cell(P, Q, i, t, par)
    if roi_flag[Q[i, CX] + ipar[NCX] * Q[i, CY]]:
        P[i, TOBJ] = _predict_object(P, i, t, O, par, verts, normals, lengths)
    else:
        P[i, TOBJ] = INF


@njit(cache=True, _nrt=False)
def _region_time(O, t, par):
    """Time at which the object has moved MARGIN away from the ROI reference position."""
    v = O[OV]
    dx = _object_at(O, t) - O[OXREF]
    if v > 0.0:
        return t + max((par[MARGIN] - dx) / v, 0.0)
    if v < 0.0:
        return t + max((-par[MARGIN] - dx) / v, 0.0)
    return INF


@njit(cache=True, _nrt=False)
def _set_region(O, par, ipar, roi_flag, roi_list, cnt, scratch):
    """Recompute the ROI cells around O[OXREF]; returns the number of cells.

    Flags after the call: 1 = in the ROI; cells that entered are flagged 2 (and the caller
    re-flags them 1 after predicting their disks), cells that left are listed in ``scratch``
    after the new ones.
    """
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


# ----------------------------------------------------------------------------- set-up
@njit(cache=True)
def initialise(P, R, Q, head, O, par, ipar, cnt, hkey, hid, hpos, roi_flag, roi_list, scratch,
               verts, normals, lengths, t):
    """Cells, ROI, every disk's events and the heap, for disks whose clocks all read ``t``."""
    n = P.shape[0]
    head[:] = -1
    for i in range(n):
        Q[i, CX] = min(int(P[i, X] / par[WX]), ipar[NCX] - 1)
        Q[i, CY] = min(int(P[i, Y] / par[WY]), ipar[NCY] - 1)
        cell_insert(head, Q, i, Q[i, CX] + ipar[NCX] * Q[i, CY])
    roi_flag[:] = 0
    cnt[NROI] = 0
    if ipar[HAS_OBJ]:
        O[OXREF] = _object_at(O, t)
        _set_region(O, par, ipar, roi_flag, roi_list, cnt, scratch)
        for a in range(cnt[NROI]):
            roi_flag[roi_list[a]] = 1
    keys = np.empty(n + 1)
    for i in range(n):
        _predict_all(P, Q, head, i, t, O, par, ipar, roi_flag, verts, normals, lengths)
        keys[i] = _key(P, i)
    keys[n] = _region_time(O, t, par) if ipar[HAS_OBJ] else INF
    heap_build(hkey, hid, hpos, keys)


# ----------------------------------------------------------------------------- events
@njit(cache=True, _nrt=False, inline="always")
def _disk_collision(P, R, Q, head, i, j, t, O, par, ipar, cnt, hkey, hid, hpos, roi_flag,
                    verts, normals, lengths):
    """Eq. "rulesdd" between disks i and j at time t, with the TC guard."""
    _move(P, i, t)
    _move(P, j, t)
    dx = _wrap(P[j, X] - P[i, X], par[LX])
    dy = _wrap(P[j, Y] - P[i, Y], par[LY])
    inv = 1.0 / math.sqrt(dx * dx + dy * dy)
    nx = dx * inv
    ny = dy * inv
    alpha = par[ALPHA_DD]
    if alpha < 1.0 and (t - R[i, TLAST] < par[TC] or t - R[j, TLAST] < par[TC]):
        alpha = 1.0
        cnt[TCACT] += 1
    e0 = P[i, VX] ** 2 + P[i, VY] ** 2 + P[j, VX] ** 2 + P[j, VY] ** 2
    g = 0.5 * (1.0 + alpha) * ((P[i, VX] - P[j, VX]) * nx + (P[i, VY] - P[j, VY]) * ny)
    P[i, VX] -= g * nx
    P[i, VY] -= g * ny
    P[j, VX] += g * nx
    P[j, VY] += g * ny
    O[E_DD] += P[i, VX] ** 2 + P[i, VY] ** 2 + P[j, VX] ** 2 + P[j, VY] ** 2 - e0
    R[i, TLAST] = t
    R[j, TLAST] = t
    Q[i, CNT] += 1
    Q[j, CNT] += 1
    cnt[DD] += 1
    _predict_all(P, Q, head, i, t, O, par, ipar, roi_flag, verts, normals, lengths)
    heap_update(hkey, hid, hpos, i, _key(P, i))
    _predict_all(P, Q, head, j, t, O, par, ipar, roi_flag, verts, normals, lengths)
    heap_update(hkey, hid, hpos, j, _key(P, j))


@njit(cache=True, _nrt=False)
def _repredict_region(P, R, Q, head, skip, t, O, par, cnt, hkey, hid, hpos, roi_list,
                      verts, normals, lengths):
    """New object candidates for every disk of the ROI but ``skip`` (object velocity changed)."""
    for a in range(cnt[NROI]):
        k = head[roi_list[a]]
        while k >= 0:
            if k != skip:
                P[k, TOBJ] = _predict_object(P, k, t, O, par, verts, normals, lengths)
                heap_update(hkey, hid, hpos, k, _key(P, k))
            k = Q[k, NEXT]


@njit(cache=True, _nrt=False)
def _object_collision(P, R, Q, head, i, t, O, par, ipar, cnt, hkey, hid, hpos, roi_flag,
                      roi_list, verts, normals, lengths, log):
    """Eq. "rules" between disk i and the object at time t: exact x-impulse on the object."""
    n = P.shape[0]
    _move(P, i, t)
    O[OX] = _object_at(O, t)
    O[OT] = t
    rx = _wrap(P[i, X] - O[OX], par[LX])
    ry = _wrap(P[i, Y] - O[OY], par[LY])
    v_before = O[OV]
    # the normal of the feature the prediction found (so an approaching contact always
    # collides); the nearest-point normal if round-off left the disk short of the surface
    dt, nx, ny = object_time(rx, ry, P[i, VX] - v_before, P[i, VY], verts, normals, lengths, par[R_E], par[V_MIN])
    if dt > CONTACT_SLACK:
        nx, ny = contact_normal(rx, ry, verts)
    alpha = surface_alpha(nx, par[ALPHA_L], par[ALPHA_R])
    g = object_impulse(P[i, VX] - v_before, P[i, VY], nx, ny, 1.0, par[EPS2])
    if g < 0.0:  # approaching (a grazing contact that round-off turned receding is skipped)
        if alpha < 1.0 and t - R[i, TLAST] < par[TC]:
            alpha = 1.0
            cnt[TCACT] += 1
        g *= 0.5 * (1.0 + alpha)
        e0 = P[i, VX] ** 2 + P[i, VY] ** 2 + v_before ** 2 / par[EPS2]
        P[i, VX] -= g * nx
        P[i, VY] -= g * ny
        O[OV] = v_before + par[EPS2] * g * nx
        O[E_OBJ] += P[i, VX] ** 2 + P[i, VY] ** 2 + O[OV] ** 2 / par[EPS2] - e0
        k = cnt[NLOG]
        log[k, 0] = t + O[TOFF]
        log[k, 1] = v_before
        log[k, 2] = O[OV]
        log[k, 3] = nx
        log[k, 4] = ny
        cnt[NLOG] = k + 1
        cnt[OBJC] += 1
        R[i, TLAST] = t
        _repredict_region(P, R, Q, head, i, t, O, par, cnt, hkey, hid, hpos, roi_list,
                          verts, normals, lengths)
        heap_update(hkey, hid, hpos, n, _region_time(O, t, par))
    Q[i, CNT] += 1
    _predict_all(P, Q, head, i, t, O, par, ipar, roi_flag, verts, normals, lengths)
    heap_update(hkey, hid, hpos, i, _key(P, i))


@njit(cache=True, _nrt=False, inline="always")
def _cell_crossing(P, R, Q, head, i, t, O, par, ipar, cnt, hkey, hid, hpos, roi_flag,
                   verts, normals, lengths):
    """Disk i leaves its cell: relink it, scan only the newly adjacent row of cells."""
    ncx = ipar[NCX]
    ncy = ipar[NCY]
    _move(P, i, t)
    cx = Q[i, CX]
    cy = Q[i, CY]
    old = cx + ncx * cy
    d = Q[i, CDIR]
    if d == PLUS_X:
        cx += 1
        if cx == ncx:
            cx = 0
            P[i, X] -= par[LX]
    elif d == MINUS_X:
        cx -= 1
        if cx < 0:
            cx = ncx - 1
            P[i, X] += par[LX]
    elif d == PLUS_Y:
        cy += 1
        if cy == ncy:
            cy = 0
            P[i, Y] -= par[LY]
    else:
        cy -= 1
        if cy < 0:
            cy = ncy - 1
            P[i, Y] += par[LY]
    new = cx + ncx * cy
    cell_remove(head, Q, i, old)
    cell_insert(head, Q, i, new)
    Q[i, CX] = cx
    Q[i, CY] = cy
    cnt[CROSS] += 1
    _predict_cell(P, Q, i, t, par)
    # Scan only the newly adjacent row of cells against the stored candidate, even a stale
    # one: its time stays a valid lower bound for every unchanged old neighbour (all were
    # later at the last full scan), and it triggers the full rescan when it pops.
    j = Q[i, PART]
    best_t = P[i, TDISK]
    best_k = j
    # the column (x crossing) or row (y crossing) of three cells beyond the new cell
    if d == PLUS_X or d == MINUS_X:
        xx = _cell_index(cx + (1 if d == PLUS_X else -1), ncx)
        c0, c1, c2 = (xx + ncx * _cell_index(cy - 1, ncy), xx + ncx * cy,
                      xx + ncx * _cell_index(cy + 1, ncy))
    else:
        row = ncx * _cell_index(cy + (1 if d == PLUS_Y else -1), ncy)
        c0, c1, c2 = row + _cell_index(cx - 1, ncx), row + cx, row + _cell_index(cx + 1, ncx)
    for c in (c0, c1, c2):
        best_t, best_k = _scan_cell(P, Q, head, i, c, t, par, best_t, best_k)
    if best_t < P[i, TDISK]:
        _store_partner(P, Q, i, best_t, best_k)
    if roi_flag[new]:
        if not roi_flag[old]:
            P[i, TOBJ] = _predict_object(P, i, t, O, par, verts, normals, lengths)
    else:
        P[i, TOBJ] = INF
    heap_update(hkey, hid, hpos, i, _key(P, i))


@njit(cache=True, _nrt=False)
def _bath_kick(P, R, Q, head, t, O, par, ipar, cnt, hkey, hid, hpos, roi_flag,
               verts, normals, lengths, rng_state):
    """Eq. "bath" over one interval: exact Ornstein-Uhlenbeck update of the velocity of the
    disk due at time t, then the next kick is scheduled.

    Kicks run round-robin over the disks (disk i at ``KROUND + (i + 1/2) KICK_STEP`` in each
    round of length BATH_DT), a fixed schedule outside the heap: in Morton order, so
    consecutive kicks touch neighbouring memory.
    """
    i = cnt[KNEXT]
    _move(P, i, t)
    z1, z2 = rng.normal_pair(rng_state)
    e0 = P[i, VX] ** 2 + P[i, VY] ** 2
    P[i, VX] = par[BATH_A] * P[i, VX] + par[BATH_B] * z1
    P[i, VY] = par[BATH_A] * P[i, VY] + par[BATH_B] * z2
    O[E_BATH] += P[i, VX] ** 2 + P[i, VY] ** 2 - e0
    Q[i, CNT] += 1
    cnt[KICK] += 1
    _predict_all(P, Q, head, i, t, O, par, ipar, roi_flag, verts, normals, lengths)
    heap_update(hkey, hid, hpos, i, _key(P, i))
    i += 1
    if i == P.shape[0]:
        i = 0
        O[KROUND] += par[BATH_DT]
    cnt[KNEXT] = i
    O[TKICK] = O[KROUND] + (i + 0.5) * par[KICK_STEP]
    if hkey.shape[0] >= PREFETCH_MIN_ENTRIES:   # the next kick's disk is known exactly
        prefetch_disk(P, Q, R, head, i, ipar)


@njit(cache=True, _nrt=False)
def _region_update(P, R, Q, head, t, O, par, ipar, cnt, hkey, hid, hpos, roi_flag, roi_list,
                   scratch, verts, normals, lengths):
    """The object moved MARGIN from the ROI reference: move the ROI with it."""
    n = P.shape[0]
    x = _object_at(O, t)
    if x >= par[LX]:
        x -= par[LX]
    elif x < 0.0:
        x += par[LX]
    O[OX] = x
    O[OT] = t
    O[OXREF] = x
    n_new, n_left = _set_region(O, par, ipar, roi_flag, roi_list, cnt, scratch)
    for a in range(n_new):
        c = scratch[a]
        if roi_flag[c] == 2:
            k = head[c]
            while k >= 0:
                P[k, TOBJ] = _predict_object(P, k, t, O, par, verts, normals, lengths)
                heap_update(hkey, hid, hpos, k, _key(P, k))
                k = Q[k, NEXT]
        roi_flag[c] = 1
    for a in range(n_left):
        k = head[scratch[n_new + a]]
        while k >= 0:
            P[k, TOBJ] = INF
            heap_update(hkey, hid, hpos, k, _key(P, k))
            k = Q[k, NEXT]
    cnt[ROIEV] += 1
    heap_update(hkey, hid, hpos, n, _region_time(O, t, par))


@njit(cache=True, _nrt=False)
def _shift_clock(P, R, O, hkey):
    """Subtract SHIFT from every stored time (keeps the clock's precision over long runs)."""
    n = P.shape[0]
    for i in range(n):
        for col in (T, TCELL, TDISK, TOBJ):
            P[i, col] -= SHIFT
        R[i, TLAST] -= SHIFT
    for p in range(hkey.shape[0]):
        hkey[p] -= SHIFT
    O[OT] -= SHIFT
    O[TSAMP] -= SHIFT
    O[KROUND] -= SHIFT
    O[TKICK] -= SHIFT
    O[TOFF] += SHIFT


@njit(cache=True, _nrt=False)
def _sample(P, O, cnt, samples):
    """Gas sums at time O[TSAMP]: velocities are constant between events."""
    sx = 0.0
    sy = 0.0
    s2 = 0.0
    for i in range(P.shape[0]):
        vx = P[i, VX]
        vy = P[i, VY]
        sx += vx
        sy += vy
        s2 += vx * vx + vy * vy
    k = cnt[NSAMP]
    samples[k, 0] = O[TSAMP] + O[TOFF]
    samples[k, 1] = sx
    samples[k, 2] = sy
    samples[k, 3] = s2
    samples[k, 4] = cnt[DD]
    cnt[NSAMP] = k + 1


@njit(cache=True, _nrt=False)
def advance(P, R, Q, head, O, par, ipar, cnt, hkey, hid, hpos, roi_flag, roi_list, scratch,
            verts, normals, lengths, rng_state, log, samples, t_stop, max_events):
    """Process every event before absolute time ``t_stop`` and every sample up to it.

    A sample at time ts is taken when no event before ts is pending (events at exactly ts
    come after it), whatever the chunking.

    Returns REACHED, LOG_FULL / SAMPLES_FULL when a log needs more room (the caller grows it
    and calls again: the trajectory does not depend on where the kernel stopped), or BUDGET
    once the event counter reaches ``max_events``.
    """
    n = P.shape[0]
    while True:
        t = min(hkey[0], O[TKICK])   # a kick and a heap event at the same time: the event first
        if t > 2.0 * SHIFT and t < INF:
            _shift_clock(P, R, O, hkey)
            cnt[SHIFTS] += 1
            t = min(hkey[0], O[TKICK])
        t_target = t_stop - O[TOFF]
        while O[TSAMP] <= t and O[TSAMP] <= t_target:
            if cnt[NSAMP] >= samples.shape[0]:
                return SAMPLES_FULL
            _sample(P, O, cnt, samples)
            O[TSAMP] += par[SAMPLE_DT]
        if t >= t_target:
            return REACHED
        if cnt[NLOG] >= log.shape[0]:
            return LOG_FULL
        if cnt[EVENTS] >= max_events:
            return BUDGET
        cnt[EVENTS] += 1
        if O[TKICK] < hkey[0]:
            _bath_kick(P, R, Q, head, t, O, par, ipar, cnt, hkey, hid, hpos, roi_flag,
                       verts, normals, lengths, rng_state)
            continue
        i = hid[0]
        prefetch_next_event(P, Q, R, head, hkey, hid, ipar)
        if i == n:
            _region_update(P, R, Q, head, t, O, par, ipar, cnt, hkey, hid, hpos, roi_flag,
                           roi_list, scratch, verts, normals, lengths)
        elif P[i, TDISK] == t:
            j = Q[i, PART]
            if Q[j, CNT] == Q[i, PCNT]:
                _disk_collision(P, R, Q, head, i, j, t, O, par, ipar, cnt, hkey, hid, hpos,
                                roi_flag, verts, normals, lengths)
            else:
                cnt[INVALID] += 1
                _move(P, i, t)
                _predict_disks(P, Q, head, i, t, par, ipar)
                heap_update(hkey, hid, hpos, i, _key(P, i))
        elif P[i, TOBJ] == t:
            _object_collision(P, R, Q, head, i, t, O, par, ipar, cnt, hkey, hid, hpos, roi_flag,
                              roi_list, verts, normals, lengths, log)
        else:
            _cell_crossing(P, R, Q, head, i, t, O, par, ipar, cnt, hkey, hid, hpos, roi_flag,
                           verts, normals, lengths)
