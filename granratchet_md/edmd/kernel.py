"""The event loop: ``@njit`` kernels that run the exact dynamics between two times.

One pending event per disk (the earliest of its candidate disk-disk collision, object
collision and cell crossing, :mod:`.predict`) sits in the heap of :mod:`.calendar`; the object
owns one more heap entry (id N), the update of its region of interest (ROI). Bath kicks follow a
fixed round-robin schedule outside the heap (:func:`_bath_kick`). Disks move on straight lines
between events and carry their own clock (lazy update). Disk-disk candidates are invalidated
lazily: an event stores the partner's collision counter and is discarded when it pops with a
changed counter. Object candidates are re-predicted eagerly for every disk of the ROI whenever
the object's velocity changes.

:func:`advance` pops the earliest event and hands it to one small handler per event type
(disk-disk collision, stale candidate, object collision, cell crossing, ROI update, bath kick).
Every kernel takes the state as one :class:`layout.State` container ``s``. The state at a stop
is never touched (no synchronisation), so chunking a run into several ``advance`` calls gives
the identical trajectory.

Prefetch (``ipar[PREFETCH]``, on from ``PREFETCH_MIN_ENTRIES`` heap entries): above the L2 size
(N >~ 1.4e4 disks) almost every row an event touches is a cache miss, and an event waits on two
chains of them: its disk's rows, then the cell heads, then the neighbours, and the heap's
levels in a sift. The loop prefetches the rows and cell heads of the *next* event's disk (the
heap's second-smallest entry ~99% of the time) while the current event runs, the heap
prefetches the grandchildren of each node it passes, and a bath kick prefetches the next kick's
disk (known exactly from the schedule). A prefetch never faults and never changes a value.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from granratchet_md import rng
from granratchet_md.edmd.calendar import heap_build
from granratchet_md.edmd.cells import cell_insert, cell_remove, region_cells
from granratchet_md.edmd.collision import contact_normal, object_impulse, object_time, surface_alpha
from granratchet_md.edmd.layout import (ALPHA_DD, ALPHA_L, ALPHA_R, BATH_A, BATH_B, BATH_DT, CDIR, CNT,
                                        CROSS, CX, CY, DD, E_BATH, E_DD, E_OBJ, EPS2, EVENTS,
                                        EXT_XMAX, EXT_XMIN, EXT_YMAX, EXT_YMIN, HAS_OBJ, LASTOBJ, NEAR_A, NEAR_B, NEAR_DT, NEAR_MARGIN,
                                        NEARKICK, NNEAR, SUMVX, TNEAR,
                                        INVALID, KICK, KICK_STEP, KNEXT, KROUND, LX, LY, MINUS_X, NCX,
                                        NCY, NEXT, NLOG, NROI, NSAMP, SBASE, OBJC, OT, OV, OX, OXREF, OY, PART,
                                        PCNT, PLUS_X, PLUS_Y, PREFETCH, R_E, ROIEV, SAMPLE_DT, SHIFT,
                                        SHIFTS, SWAP, T, TC, TCACT, TCELL, TDISK, TKICK, TLAST, TOBJ, TOFF,
                                        TSAMP, T_START, V_MIN, V_START, VX, VY, WX, WY, X, Y)
from granratchet_md.edmd.predict import (cell_index, key, move, object_at, predict_all, predict_cell,
                                         predict_disks, predict_object, region_time, scan_cell,
                                         set_region, store_partner, update, wrap)
from granratchet_md.edmd.layer import layer_sums
from granratchet_md.edmd.swap import swap_velocity
from granratchet_md.prefetch import prefetch_row
from granratchet_md.records import (LOG_APPROACH, LOG_DISK, LOG_NX, LOG_NY, LOG_OBJECT, LOG_RECOLLISION,
                                    LOG_TIME, LOG_U, LOG_V_AFTER, LOG_V_BEFORE)
from granratchet_md.stepper import LOG_FULL, NONFINITE, REACHED, SAMPLES_FULL

INF = np.inf
#: a disk-object event whose contact lies further than this in time uses the nearest-point normal
CONTACT_SLACK = 1e-9
#: below this many calendar entries the state (~140 bytes per disk) sits in a typical L2 cache
#: and prefetching only costs instructions (measured: docs/edmd.md)
PREFETCH_MIN_ENTRIES = 8192


# ----------------------------------------------------------------------------- prefetch
@njit(cache=True, _nrt=False, inline="always")
def _prefetch_disk(s, j):
    """Prefetch the rows of disk j and its 3 x 3 cell heads (reads its cell from ``Q``)."""
    prefetch_row(s.P, j)
    prefetch_row(s.Q, j)
    prefetch_row(s.R, j)
    ncx = s.ipar[NCX]
    c = s.Q[j, CX] + ncx * s.Q[j, CY]
    for row in (c - ncx, c, c + ncx):   # rows of the neighbourhood (a periodic wrap just misses)
        prefetch_row(s.head, row - 1)
        prefetch_row(s.head, row + 1)


@njit(cache=True, _nrt=False, inline="always")
def _prefetch_next_event(s):
    """Prefetch the rows and cell heads of the disk of the heap's second-smallest key."""
    hkey = s.hkey
    a = 1 if hkey[1] <= hkey[2] else 2
    b = 3 if hkey[3] <= hkey[4] else 4
    j = s.hid[a] if hkey[a] <= hkey[b] else s.hid[b]
    if j < s.P.shape[0]:   # not the object's region update
        _prefetch_disk(s, j)


# ----------------------------------------------------------------------------- set-up
@njit(cache=True)
def initialise(s, t):
    """Cells, ROI, every disk's events and the heap, for disks whose clocks all read ``t``."""
    P, Q, par, ipar = s.P, s.Q, s.par, s.ipar
    n = P.shape[0]
    s.head[:] = -1
    for i in range(n):
        Q[i, CX] = min(int(P[i, X] / par[WX]), ipar[NCX] - 1)
        Q[i, CY] = min(int(P[i, Y] / par[WY]), ipar[NCY] - 1)
        cell_insert(s.head, Q, i, Q[i, CX] + ipar[NCX] * Q[i, CY])
    s.roi_flag[:] = 0
    s.cnt[NROI] = 0
    if ipar[HAS_OBJ]:
        s.O[OXREF] = object_at(s.O, t)
        set_region(s)
        for a in range(s.cnt[NROI]):
            s.roi_flag[s.roi_list[a]] = 1
        _near_region(s)
    keys = np.empty(n + 1)
    for i in range(n):
        predict_all(s, i, t)
        keys[i] = key(P, i)
    keys[n] = region_time(s.O, t, par) if ipar[HAS_OBJ] else INF
    heap_build(s.hkey, s.hid, s.hpos, keys)
    s.O[SUMVX] = np.sum(P[:, VX])


# ----------------------------------------------------------------------------- events
@njit(cache=True, _nrt=False, inline="always")
def _disk_collision(s, i, j, t):
    """Eq. "rulesdd" between disks i and j at time t, with the TC guard."""
    P, R, Q, par, cnt = s.P, s.R, s.Q, s.par, s.cnt
    move(P, i, t)
    move(P, j, t)
    dx = wrap(P[j, X] - P[i, X], par[LX])
    dy = wrap(P[j, Y] - P[i, Y], par[LY])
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
    s.O[E_DD] += P[i, VX] ** 2 + P[i, VY] ** 2 + P[j, VX] ** 2 + P[j, VY] ** 2 - e0
    R[i, TLAST] = t
    R[j, TLAST] = t
    R[i, LASTOBJ] = 0.0
    R[j, LASTOBJ] = 0.0
    Q[i, CNT] += 1
    Q[j, CNT] += 1
    cnt[DD] += 1
    predict_all(s, i, t)
    update(s, i, key(P, i))
    predict_all(s, j, t)
    update(s, j, key(P, j))


@njit(cache=True, _nrt=False, inline="always")
def _stale_candidate(s, i, t):
    """Disk i's partner collided since the prediction: rescan its neighbourhood."""
    s.cnt[INVALID] += 1
    move(s.P, i, t)
    predict_disks(s, i, t)
    update(s, i, key(s.P, i))


@njit(cache=True, _nrt=False)
def _repredict_region(s, skip, t):
    """New object candidates for every disk of the ROI but ``skip`` (object velocity changed)."""
    for a in range(s.cnt[NROI]):
        k = s.head[s.roi_list[a]]
        while k >= 0:
            if k != skip:
                s.P[k, TOBJ] = predict_object(s, k, t)
                update(s, k, key(s.P, k))
            k = s.Q[k, NEXT]


@njit(cache=True, _nrt=False)
def _object_collision(s, i, t, log):
    """Eq. "rules" between disk i and the object at time t: exact x-impulse on the object."""
    P, R, O, par, cnt = s.P, s.R, s.O, s.par, s.cnt
    n = P.shape[0]
    move(P, i, t)
    O[OX] = object_at(O, t)
    O[OT] = t
    rx = wrap(P[i, X] - O[OX], par[LX])
    ry = wrap(P[i, Y] - O[OY], par[LY])
    v_before = O[OV]
    # the normal of the feature the prediction found (so an approaching contact always
    # collides); the nearest-point normal if round-off left the disk short of the surface
    dt, nx, ny = object_time(rx, ry, P[i, VX] - v_before, P[i, VY], s.verts, s.normals, s.lengths,
                             par[R_E], par[V_MIN])
    if dt > CONTACT_SLACK:
        nx, ny = contact_normal(rx, ry, s.verts)
    alpha = surface_alpha(nx, par[ALPHA_L], par[ALPHA_R])
    g = object_impulse(P[i, VX] - v_before, P[i, VY], nx, ny, 1.0, par[EPS2])
    if g < 0.0:  # approaching (a grazing contact that round-off turned receding is skipped)
        if alpha < 1.0 and t - R[i, TLAST] < par[TC]:
            alpha = 1.0
            cnt[TCACT] += 1
        g *= 0.5 * (1.0 + alpha)
        e0 = P[i, VX] ** 2 + P[i, VY] ** 2 + v_before ** 2 / par[EPS2]
        vx_before = P[i, VX]
        approach = -((vx_before - v_before) * nx + P[i, VY] * ny)
        P[i, VX] -= g * nx
        P[i, VY] -= g * ny
        O[OV] = v_before + par[EPS2] * g * nx
        O[E_OBJ] += P[i, VX] ** 2 + P[i, VY] ** 2 + O[OV] ** 2 / par[EPS2] - e0
        if t + O[TOFF] >= par[T_START]:   # the measured window
            k = cnt[NLOG]
            log[k, LOG_TIME] = t + O[TOFF]
            log[k, LOG_V_BEFORE] = v_before
            log[k, LOG_V_AFTER] = O[OV]
            log[k, LOG_NX] = nx
            log[k, LOG_NY] = ny
            log[k, LOG_DISK] = i
            log[k, LOG_U] = O[SUMVX] / n
            log[k, LOG_OBJECT] = 0.0
            log[k, LOG_RECOLLISION] = R[i, LASTOBJ]
            log[k, LOG_APPROACH] = approach
            cnt[NLOG] = k + 1
        O[SUMVX] += P[i, VX] - vx_before
        cnt[OBJC] += 1
        R[i, TLAST] = t
        R[i, LASTOBJ] = 1.0
        if s.ipar[SWAP]:
            swap_velocity(s, i, t, nx, ny)
        _repredict_region(s, i, t)
        update(s, n, region_time(O, t, par))
    s.Q[i, CNT] += 1
    predict_all(s, i, t)
    update(s, i, key(P, i))


@njit(cache=True, _nrt=False, inline="always")
def _cell_crossing(s, i, t):
    """Disk i leaves its cell: relink it, scan only the newly adjacent row of cells."""
    P, Q, par, ipar = s.P, s.Q, s.par, s.ipar
    ncx = ipar[NCX]
    ncy = ipar[NCY]
    move(P, i, t)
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
    cell_remove(s.head, Q, i, old)
    cell_insert(s.head, Q, i, new)
    Q[i, CX] = cx
    Q[i, CY] = cy
    s.cnt[CROSS] += 1
    predict_cell(s, i, t)
    # Scan only the newly adjacent row of cells against the stored candidate, even a stale
    # one: its time stays a valid lower bound for every unchanged old neighbour (all were
    # later at the last full scan), and it triggers the full rescan when it pops.
    best_t = P[i, TDISK]
    best_k = Q[i, PART]
    # the column (x crossing) or row (y crossing) of three cells beyond the new cell
    if d == PLUS_X or d == MINUS_X:
        xx = cell_index(cx + (1 if d == PLUS_X else -1), ncx)
        c0, c1, c2 = (xx + ncx * cell_index(cy - 1, ncy), xx + ncx * cy,
                      xx + ncx * cell_index(cy + 1, ncy))
    else:
        row = ncx * cell_index(cy + (1 if d == PLUS_Y else -1), ncy)
        c0, c1, c2 = row + cell_index(cx - 1, ncx), row + cx, row + cell_index(cx + 1, ncx)
    for c in (c0, c1, c2):
        best_t, best_k = scan_cell(s, i, c, t, best_t, best_k)
    if best_t < P[i, TDISK]:
        store_partner(s, i, best_t, best_k)
    if s.roi_flag[new]:
        if not s.roi_flag[old]:
            P[i, TOBJ] = predict_object(s, i, t)
    else:
        P[i, TOBJ] = INF
    update(s, i, key(P, i))


@njit(cache=True, _nrt=False, inline="always")
def _kick_disk(s, i, t, a, b):
    """Eq. "bath": the exact Ornstein-Uhlenbeck transition v <- a v + b zeta of disk i at time t
    (a = exp(-Gamma dt), b = sqrt(T_b/m (1 - a^2)) for the schedule's fixed interval dt: BATH_DT
    or NEAR_DT), then its events are predicted anew."""
    P, O = s.P, s.O
    move(P, i, t)
    z1, z2 = rng.normal_pair(s.rng_state)
    e0 = P[i, VX] ** 2 + P[i, VY] ** 2
    vx_before = P[i, VX]
    P[i, VX] = a * P[i, VX] + b * z1
    P[i, VY] = a * P[i, VY] + b * z2
    O[E_BATH] += P[i, VX] ** 2 + P[i, VY] ** 2 - e0
    O[SUMVX] += P[i, VX] - vx_before
    s.Q[i, CNT] += 1
    s.cnt[KICK] += 1
    predict_all(s, i, t)
    update(s, i, key(P, i))


@njit(cache=True, _nrt=False)
def _bath_kick(s, t):
    """Eq. "bath" over one interval: exact Ornstein-Uhlenbeck update of the velocity of the
    disk due at time t, then the next kick is scheduled.

    Kicks run round-robin over the disks (disk i at ``KROUND + (i + 1/2) KICK_STEP`` in each
    round of length BATH_DT), a fixed schedule outside the heap: in Morton order, so
    consecutive kicks touch neighbouring memory. A disk that is in the near-object region at its
    time is left to the region's sweeps (:func:`_near_sweep`).
    """
    P, O, par, cnt = s.P, s.O, s.par, s.cnt
    i = cnt[KNEXT]
    if not s.near_flag[s.Q[i, CX] + s.ipar[NCX] * s.Q[i, CY]]:
        _kick_disk(s, i, t, par[BATH_A], par[BATH_B])
    i += 1
    if i == P.shape[0]:
        i = 0
        O[KROUND] += par[BATH_DT]
    cnt[KNEXT] = i
    O[TKICK] = O[KROUND] + (i + 0.5) * par[KICK_STEP]
    if s.ipar[PREFETCH]:   # the next kick's disk is known exactly
        _prefetch_disk(s, i)


@njit(cache=True, _nrt=False)
def _near_sweep(s, t):
    """Eq. "bath" over NEAR_DT for every disk of the near-object region (``[edmd]
    near_interval``, ``near_margin``): the disks the object has just slowed feel the bath in small
    steps, the rest of the gas keeps the round-robin interval, and a disk's round-robin kick is
    skipped while it is in the region. Which disks are kicked, and with which transition,
    depends only on positions and the clock, never on velocities: every kick preserves the
    Maxwellian at T_b, so an elastic equilibrium stays exactly canonical."""
    cnt = s.cnt
    for a_cell in range(cnt[NNEAR]):
        k = s.head[s.near_list[a_cell]]
        while k >= 0:
            following = s.Q[k, NEXT]      # kicks never move a disk to another cell
            _kick_disk(s, k, t, s.par[NEAR_A], s.par[NEAR_B])
            cnt[NEARKICK] += 1
            k = following
    s.O[TNEAR] += s.par[NEAR_DT]


@njit(cache=True, _nrt=False)
def _near_region(s):
    """The cells meeting the object's contact extent widened by NEAR_MARGIN around O[OXREF]
    (with the ROI): ``near_list``, ``near_flag``, ``cnt[NNEAR]``."""
    O, par, ipar, cnt = s.O, s.par, s.ipar, s.cnt
    for a in range(cnt[NNEAR]):
        s.near_flag[s.near_list[a]] = 0
    if par[NEAR_DT] <= 0.0:
        cnt[NNEAR] = 0
        return
    d = par[NEAR_MARGIN]
    cnt[NNEAR] = region_cells(O[OXREF] + par[EXT_XMIN] - d, O[OXREF] + par[EXT_XMAX] + d,
                              O[OY] + par[EXT_YMIN] - d, O[OY] + par[EXT_YMAX] + d,
                              par[WX], par[WY], ipar[NCX], ipar[NCY], s.near_list)
    for a in range(cnt[NNEAR]):
        s.near_flag[s.near_list[a]] = 1


@njit(cache=True, _nrt=False)
def _region_update(s, t):
    """The object moved MARGIN from the ROI reference: move the ROI with it."""
    P, O, par = s.P, s.O, s.par
    n = P.shape[0]
    x = object_at(O, t)
    if x >= par[LX]:
        x -= par[LX]
    elif x < 0.0:
        x += par[LX]
    O[OX] = x
    O[OT] = t
    O[OXREF] = x
    n_new, n_left = set_region(s)
    for a in range(n_new):
        c = s.scratch[a]
        if s.roi_flag[c] == 2:
            k = s.head[c]
            while k >= 0:
                P[k, TOBJ] = predict_object(s, k, t)
                update(s, k, key(P, k))
                k = s.Q[k, NEXT]
        s.roi_flag[c] = 1
    for a in range(n_left):
        k = s.head[s.scratch[n_new + a]]
        while k >= 0:
            P[k, TOBJ] = INF
            update(s, k, key(P, k))
            k = s.Q[k, NEXT]
    s.cnt[ROIEV] += 1
    _near_region(s)
    update(s, n, region_time(O, t, par))


@njit(cache=True, _nrt=False)
def _shift_clock(s):
    """Subtract SHIFT from every stored time (keeps the clock's precision over long runs)."""
    P, R, O, hkey = s.P, s.R, s.O, s.hkey
    for i in range(P.shape[0]):
        for col in (T, TCELL, TDISK, TOBJ):
            P[i, col] -= SHIFT
        R[i, TLAST] -= SHIFT
    for p in range(hkey.shape[0]):
        hkey[p] -= SHIFT
    O[OT] -= SHIFT
    O[TSAMP] -= SHIFT
    O[KROUND] -= SHIFT
    O[TKICK] -= SHIFT
    O[TNEAR] -= SHIFT
    O[TOFF] += SHIFT


@njit(cache=True, _nrt=False)
def _sample(s, samples):
    """Gas sums at time O[TSAMP]: velocities are constant between events; the first sample
    (the window's start) also records the object's velocity; then the contact layer
    (:func:`layer.layer_sums`)."""
    P, cnt = s.P, s.cnt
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
    if k == 0:
        s.O[V_START] = s.O[OV]
    row = k - cnt[SBASE]
    samples[row, 0] = s.O[TSAMP] + s.O[TOFF]
    samples[row, 1] = sx
    samples[row, 2] = sy
    samples[row, 3] = s2
    samples[row, 4] = cnt[DD]
    samples[row, 5] = 0.0      # every velocity is known exactly
    layer_sums(s, s.O[TSAMP], samples, row)
    cnt[NSAMP] = k + 1
    s.O[SUMVX] = sx   # the running sum set exactly (u does not act on the dynamics)


@njit(cache=True, _nrt=False)
def advance(s, log, samples, t_stop):
    """Process every event before absolute time ``t_stop`` and every sample up to it.

    A sample at time ts is taken when no event before ts is pending (events at exactly ts
    come after it), whatever the chunking. Object collisions are logged from ``par[T_START]`` on.

    Returns a status of :mod:`granratchet_md.stepper`: REACHED, LOG_FULL / SAMPLES_FULL when a
    buffer needs more room (the caller grows it and calls again: the trajectory does not depend
    on where the kernel stopped; the rows in use are ``cnt[NLOG]``, ``cnt[NSAMP] - cnt[SBASE]``), or
    NONFINITE at an ROI update with a non-finite object velocity.
    """
    O, cnt, hkey = s.O, s.cnt, s.hkey
    n = s.P.shape[0]
    while True:
        t_bath = min(O[TKICK], O[TNEAR])
        t = min(hkey[0], t_bath)   # a kick and a heap event at the same time: the event first
        if t > 2.0 * SHIFT and t < INF:
            _shift_clock(s)
            cnt[SHIFTS] += 1
            t_bath = min(O[TKICK], O[TNEAR])
            t = min(hkey[0], t_bath)
        t_target = t_stop - O[TOFF]
        while O[TSAMP] <= t and O[TSAMP] <= t_target:
            if cnt[NSAMP] - cnt[SBASE] >= samples.shape[0]:
                return SAMPLES_FULL
            _sample(s, samples)
            O[TSAMP] += s.par[SAMPLE_DT]
        if t >= t_target:
            return REACHED
        if cnt[NLOG] >= log.shape[0]:
            return LOG_FULL
        cnt[EVENTS] += 1
        if t_bath < hkey[0]:
            if O[TNEAR] < O[TKICK]:
                _near_sweep(s, t)
            else:
                _bath_kick(s, t)
            continue
        i = s.hid[0]
        if s.ipar[PREFETCH]:
            _prefetch_next_event(s)
        if i == n:
            if not abs(O[OV]) < INF:   # NaN or infinite: the ROI update would recur at t for ever
                return NONFINITE
            _region_update(s, t)
        elif s.P[i, TDISK] == t:
            j = s.Q[i, PART]
            if s.Q[j, CNT] == s.Q[i, PCNT]:
                _disk_collision(s, i, j, t)
            else:
                _stale_candidate(s, i, t)
        elif s.P[i, TOBJ] == t:
            _object_collision(s, i, t, log)
        else:
            _cell_crossing(s, i, t)
