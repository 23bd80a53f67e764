"""Numba kernels of the DSMC engine: one exact-time event loop over a homogeneous gas.

Time is exact by default (no time step). The process is a Markov jump process (disk-disk and
object-disk collisions) on top of independent Ornstein-Uhlenbeck velocities (eq. "bath"). It is
simulated by uniformisation: candidate events form a Poisson process of rate
``R = R_dd + R_obj = sigma N (N-1) chi_dd g_max / A + C~ N chi_wall w_max / A``; a disk-disk
candidate (a random pair) is accepted with probability ``|g| / g_max``, an object candidate (a
random disk j and a surface element theta ~ F(theta)) with probability
``max(0, -(v_j - V x).k_perp) / w_max``. This gives exactly the pair rate
``(2 sigma / A) |g|`` (impact direction then sampled with density ~ |g.n|) and the object rate
``(C~ / A) F(theta) max(0, -(v_j - V x).k_perp)`` of issue 4 (eq. "trate", "trated").

Bath, exact and lazy: every disk row stores its velocity at the time it was last touched and
``w_i = exp(Gamma (t_i - t_ref))``; whenever a disk takes part in a candidate at time t its
velocity is first advanced with the exact OU transition
``v <- a v + sqrt(T_b/m (1 - a^2)) zeta``, ``a = w_i / W(t)``. Sampling the OU at the candidate
times composes exactly (Markov property), so thinning with state-dependent acceptance stays
exact; a rejected candidate keeps the velocities it sampled (discarding them would resample
from the prior instead of the posterior given the rejection).

Why exact rather than splitting (measured in docs/dsmc.md): the exact scheme has no step to
choose and no bias to prove in any regime, at ~0.7x the throughput of a split bath.

The gas sums are kept as conditional expectations given the lazy state (Rao-Blackwellised):
``S1 = sum w_i v_i``, ``S2 = sum w_i^2 |v_i|^2``, ``S0 = sum w_i^2`` give
``E sum v(t) = S1 / W`` and ``E sum |v(t)|^2 = S2 / W^2 + 2 T_b/m (N - S0 / W^2)`` in O(1), so
samples and the majorants never advance every disk. The majorants follow the gas temperature
``T_est`` from these sums: ``g_max = k sqrt(2 T_est/m)`` (the relative velocity of a Maxwellian
pair exceeds it with probability exp(-k^2/2)) and ``w_max = k sqrt(T_est/m) + |u - V x|``
(u = mean gas velocity); they are refreshed every few candidates and after every object
collision, between candidates, so the thinning stays exact; a candidate that exceeds its bound is
accepted and counted as a violation (reported in the diagnostics). For a Maxwellian gas at the
default k = 5 violations occur at 4e-6 per candidate and cut the rate by 2 Q(k) = 6e-7 (Q the
normal tail); the measured fraction is in ``RunResult.diagnostics``.

Optional split bath (``[dsmc] bath_step = h``): the lazy OU is switched off and every disk gets
the exact OU(h) at the times (k + 1/2) h (Strang splitting, O(h^2) bias, docs/dsmc.md).

Cost: a disk-disk candidate costs one exponential (its time), two uniforms and, with the bath
on, two normal pairs and two square roots for the OU updates; the acceptance is
<|g|>/g_max = sqrt(pi/2)/k = 25%. Ziggurat deviates (:mod:`granratchet_md.rng`), the OU weight
W(t) carried by a cubic Taylor factor, 1/R kept with the majorants and the pairs of the next
PREFETCH_DEPTH candidates drawn ahead (their rows prefetched) keep a candidate at ~37 ns
(``benchmarks/dsmc_throughput.py``; docs/dsmc.md).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from granratchet_md.geometry import sample_surface
from granratchet_md.prefetch import prefetch_row
from granratchet_md.rng import exponential, next_uint64, normal, uniform

from .bath import carried_weight, expected, ou, resum, unsampled_variance
from .layout import (C_CAND_DD, C_CAND_OBJ, C_COLL_DD, C_COLL_OBJ, C_KICK, C_REBASES, C_RING, C_RING_HEAD, C_SAMPLE,
                     C_VIOL_DD, C_VIOL_OBJ, P_ALPHA_DD, P_DT_SAMPLE, P_EPS2, P_GAMMA, P_K, P_KICK_A, P_KICK_H,
                     P_KICK_S, P_N, P_N_INTERVALS, P_PREFETCH, P_RATE_DD, P_RATE_OBJ, P_REBASE, P_T_END,
                     P_T_START, P_TB_M, PREFETCH_DEPTH, S_G_MAX, S_INV_W, S_S0, S_S1X, S_S1Y, S_S2, S_T_NEXT,
                     S_T_REF, S_T_W, S_TIME, S_W_MAX, S_W_NOW, P_OBJECTS, P_REACTION)
from granratchet_md.records import (LOG_DISK, LOG_NX, LOG_NY, LOG_OBJECT, LOG_RECOLLISION, LOG_TIME, LOG_U,
                                    LOG_V_AFTER, LOG_V_BEFORE)

REFRESH_EVERY = 16          # candidates between refreshes of the majorants
RESUM_EVERY = 1 << 24       # candidates between exact recomputations of the gas sums


@njit(cache=True, inline="always")
def _bounds(s1x, s1y, s2, s0, t, t_ref, Vs, gamma, tb_m, n, k):
    """(g_max, w_max) from the current estimate of T_g (kinetic energy about the mean); w_max
    bounds every object ``Vs``: k sqrt(T_est/m) + max |u - V x|."""
    sx, sy, sv2 = expected(s1x, s1y, s2, s0, t, t_ref, gamma, tb_m, n)
    ux, uy = sx / n, sy / n
    t_m = max(0.5 * (sv2 / n - ux * ux - uy * uy), 1e-300)   # T_est / m
    d2 = 0.0
    for o in range(Vs.shape[0]):
        du = ux - Vs[o]
        d2 = max(d2, du * du)
    return k * math.sqrt(2.0 * t_m), k * math.sqrt(t_m) + math.sqrt(d2 + uy * uy)


@njit(cache=True, _nrt=False)
def refresh_bounds(sc, par, Vs, t):
    """Set g_max and w_max from the current estimate of T_g and the objects' velocities."""
    sc[S_G_MAX], sc[S_W_MAX] = _bounds(sc[S_S1X], sc[S_S1Y], sc[S_S2], sc[S_S0], t, sc[S_T_REF],
                                       Vs, par[P_GAMMA], par[P_TB_M], par[P_N], par[P_K])


@njit(cache=True, inline="always")
def _pair(rs, n):
    """Two distinct uniform indices in [0, n) from one 64-bit draw (multiply-shift)."""
    r = next_uint64(rs)
    i = np.int64(((r >> np.uint64(32)) * np.uint64(n)) >> np.uint64(32))
    j = np.int64(((r & np.uint64(0xFFFFFFFF)) * np.uint64(n - 1)) >> np.uint64(32))
    if j >= i:
        j += 1
    return i, j


@njit(cache=True, _nrt=False, inline="always")
def _write_sample(samples, k, t, sx, sy, sv2, coll_dd, var_x):
    """Row k of the gas samples: time, E sum v_x, E sum v_y, E sum |v|^2, disk collisions so far,
    Var(sum v_x) given the lazy state (the bath noise not yet drawn)."""
    samples[k, 0] = t
    samples[k, 1] = sx
    samples[k, 2] = sy
    samples[k, 3] = sv2
    samples[k, 4] = coll_dd
    samples[k, 5] = var_x


@njit(cache=True, _nrt=False, inline="always")
def _split_kick(gas, rs, kick_a, kick_s):
    """Split bath (Strang: C(h/2) OU(h) C(h/2) per step): exact OU(h) of every disk; returns the
    new plain sums (weights are all 1 with the split bath)."""
    s1x = s1y = s2 = 0.0
    for i in range(gas.shape[0]):
        vx = kick_a * gas[i, 0] + kick_s * normal(rs)
        vy = kick_a * gas[i, 1] + kick_s * normal(rs)
        gas[i, 0] = vx
        gas[i, 1] = vy
        s1x += vx
        s1y += vy
        s2 += vx * vx + vy * vy
    return s1x, s1y, s2


@njit(cache=True, _nrt=False, inline="always")
def _disk_candidate(gas, cnt, rs, slot, sums, g_max, w_now, inv_w, tb_m, half_1pa, bath, prefetch, last):
    """Eq. "rulesdd" on the pre-drawn pair of ring ``slot`` (replaced by a fresh pair), accepted
    with probability |g| / g_max; an accepted pair's recollision flags are cleared (``last``,
    empty without object). Returns (gas sums, accepted, violated)."""
    s1x, s1y, s2, s0 = sums
    i, j = cnt[slot], cnt[slot + 1]
    next_i, next_j = _pair(rs, gas.shape[0])
    cnt[slot], cnt[slot + 1] = next_i, next_j
    if prefetch:
        prefetch_row(gas, next_i)
        prefetch_row(gas, next_j)
    vix, viy, wi = gas[i, 0], gas[i, 1], gas[i, 2]
    vjx, vjy, wj = gas[j, 0], gas[j, 1], gas[j, 2]
    u = uniform(rs) * g_max
    if bath:
        s1x -= wi * vix + wj * vjx
        s1y -= wi * viy + wj * vjy
        s2 -= wi * wi * (vix * vix + viy * viy) + wj * wj * (vjx * vjx + vjy * vjy)
        s0 -= wi * wi + wj * wj
        vix, viy = ou(vix, viy, wi * inv_w, tb_m, rs)
        vjx, vjy = ou(vjx, vjy, wj * inv_w, tb_m, rs)
    gx, gy = vix - vjx, viy - vjy
    g2 = gx * gx + gy * gy
    violated = g2 > g_max * g_max
    accepted = u * u < g2
    if accepted:
        s = 2.0 * uniform(rs) - 1.0          # sin of the impact angle (uniform b)
        c = math.sqrt(1.0 - s * s)
        f = half_1pa * c                    # (1+alpha)/2 (g.n) n = f (c g + s g_perp)
        dx = f * (c * gx - s * gy)
        dy = f * (c * gy + s * gx)
        if not bath:
            s2 -= vix * vix + viy * viy + vjx * vjx + vjy * vjy
        vix -= dx
        viy -= dy
        vjx += dx
        vjy += dy
        if not bath:
            s2 += vix * vix + viy * viy + vjx * vjx + vjy * vjy
            gas[i, 0], gas[i, 1], gas[j, 0], gas[j, 1] = vix, viy, vjx, vjy
        if last.shape[0]:
            last[i] = 0
            last[j] = 0
    if bath:
        gas[i, 0], gas[i, 1], gas[i, 2] = vix, viy, w_now
        gas[j, 0], gas[j, 1], gas[j, 2] = vjx, vjy, w_now
        s1x += w_now * (vix + vjx)
        s1y += w_now * (viy + vjy)
        s2 += w_now * w_now * (vix * vix + viy * viy + vjx * vjx + vjy * vjy)
        s0 += 2.0 * w_now * w_now
    return (s1x, s1y, s2, s0), accepted, violated


@njit(cache=True, _nrt=False, inline="always")
def _object_candidate(gas, rs, table, sums, V, w_max, w_now, inv_w, tb_m, eps2, bath, reaction):
    """Eq. "rules" between a random disk and a surface element theta ~ F(theta), accepted with
    probability max(0, -(v - V x).k_perp) / w_max; the disk gets the opposite impulse unless the
    object is a test object (``reaction`` False). Returns (gas sums, V after, accepted, violated,
    n_x, n_y, disk, u) with n the contact normal and u the disks' mean x-velocity just before."""
    s1x, s1y, s2, s0 = sums
    j = np.int64(uniform(rs) * gas.shape[0])
    theta, alpha = sample_surface(table, uniform(rs), uniform(rs))
    sin_t, cos_t = math.sin(theta), math.cos(theta)
    vx, vy, wj = gas[j, 0], gas[j, 1], gas[j, 2]
    u = uniform(rs) * w_max
    s1x -= wj * vx
    s1y -= wj * vy
    s2 -= wj * wj * (vx * vx + vy * vy)
    s0 -= wj * wj
    if bath:
        vx, vy = ou(vx, vy, wj * inv_w, tb_m, rs)
    w = (vx - V) * sin_t - vy * cos_t        # (v - V x) . k_perp, < 0 when approaching
    violated = -w > w_max
    accepted = u < -w
    V_after = V
    u_gas = (s1x * inv_w + vx) / gas.shape[0]   # E sum v_x of the others, plus this disk's v_x
    if accepted:
        f = (1.0 + alpha) * w / (1.0 + eps2 * sin_t * sin_t)
        V_after = V + eps2 * sin_t * f
        if reaction:
            vx -= sin_t * f
            vy += cos_t * f
    gas[j, 0], gas[j, 1], gas[j, 2] = vx, vy, w_now
    s1x += w_now * vx
    s1y += w_now * vy
    s2 += w_now * w_now * (vx * vx + vy * vy)
    s0 += w_now * w_now
    return (s1x, s1y, s2, s0), V_after, accepted, violated, sin_t, -cos_t, j, u_gas


@njit(cache=True, _nrt=False, inline="always")
def _sample_time(par, k):
    """Time of gas sample k: t_start + k dt for k < K, t_end for k = K."""
    return par[P_T_START] + k * par[P_DT_SAMPLE] if k < int(par[P_N_INTERVALS]) else par[P_T_END]


@njit(cache=True, _nrt=False, inline="always")
def _rates(par, sums, t, t_ref, Vs, nf):
    """(g_max, w_max, 1/R) from the current estimate of the gas (:func:`_bounds`)."""
    g_max, w_max = _bounds(sums[0], sums[1], sums[2], sums[3], t, t_ref, Vs, par[P_GAMMA], par[P_TB_M], nf,
                           par[P_K])
    return g_max, w_max, 1.0 / (par[P_RATE_DD] * g_max + par[P_RATE_OBJ] * w_max)


@njit(cache=True, _nrt=False, inline="always")
def _sample(s, samples, n_samples, k, t, sx, sy, sv2, coll_dd, var_x):
    """Gas sample k (row n_samples) at time t; the first one also records V at t_start."""
    if k == 0:
        for o in range(s.V.shape[0]):
            s.V_start[o] = s.V[o]
    _write_sample(samples, n_samples, t, sx, sy, sv2, coll_dd, var_x)


@njit(cache=True, _nrt=False, inline="always")
def _kick(s, t, sums, t_ref, nf, tie, samples, n_samples, k_sample, coll_dd):
    """Split-bath kick at time t, then the next candidate time; with ``tie`` the sample due at t
    is written as the mean of the values just before and after the kick (T_g jumps there).
    Returns (sums, bounds, t_next)."""
    s1x, s1y, s2 = _split_kick(s.gas, s.rng, s.par[P_KICK_A], s.par[P_KICK_S])
    if tie:
        _sample(s, samples, n_samples, k_sample, t, 0.5 * (sums[0] + s1x), 0.5 * (sums[1] + s1y),
                0.5 * (sums[2] + s2), coll_dd, 0.0)
    sums = (s1x, s1y, s2, sums[3])
    bounds = _rates(s.par, sums, t, t_ref, s.V, nf)
    s.cnt[C_KICK] += 1
    return sums, bounds, t + exponential(s.rng) * bounds[2]


@njit(cache=True, _nrt=False, inline="always")
def _rebase(s, t, sums, t_ref):
    """Exact recomputation of the gas sums with the OU reference moved to t (:func:`resum`).
    Returns the new (sums, t_ref, weight, t_w)."""
    sc = s.sc
    sc[S_S1X], sc[S_S1Y], sc[S_S2], sc[S_S0], sc[S_T_REF] = sums[0], sums[1], sums[2], sums[3], t_ref
    resum(s.gas, sc, s.par, t)
    s.cnt[C_REBASES] += 1
    return (sc[S_S1X], sc[S_S1Y], sc[S_S2], sc[S_S0]), sc[S_T_REF], (sc[S_W_NOW], sc[S_INV_W]), sc[S_T_W]


@njit(cache=True, _nrt=False, inline="always")
def _candidate(s, consts, t, sums, bounds, weight, t_ref, counts, ring_head, log, n_log, nf):
    """One candidate at time t: disk-disk with probability R_dd / R, else an object candidate on
    one of the K objects (logged if accepted in the measured window; the majorants follow the
    new V). ``consts`` = (R_dd / g_max, R_obj / w_max, T_b/m, (1 + alpha_dd)/2, eps^2, bath on,
    prefetch on, K, reaction), ``bounds`` = (g_max, w_max, 1/R), ``weight`` = (W, 1/W),
    ``counts`` = candidates, collisions and violations (disk-disk, object; kept in registers,
    cnt holds them between calls). Returns the updated (sums, bounds, counts, ring_head, n_log)."""
    cand_dd, coll_dd, cand_obj, coll_obj, viol_dd, viol_obj = counts
    gas, rs = s.gas, s.rng
    rate_dd, rate_obj, tb_m, half_1pa, eps2, bath, prefetch, n_objects, reaction = consts
    g_max, w_max, _ = bounds
    w_now, inv_w = weight
    r_dd = rate_dd * g_max
    if rate_obj == 0.0 or uniform(rs) * (r_dd + rate_obj * w_max) < r_dd:
        sums, accepted, violated = _disk_candidate(gas, s.cnt, rs, C_RING + 2 * ring_head, sums, g_max, w_now,
                                                   inv_w, tb_m, half_1pa, bath, prefetch, s.last)
        counts = (cand_dd + 1, coll_dd + accepted, cand_obj, coll_obj, viol_dd + violated, viol_obj)
        return sums, bounds, counts, (ring_head + 1) % PREFETCH_DEPTH, n_log
    obj = 0 if n_objects == 1 else np.int64(uniform(rs) * n_objects)
    V = s.V[obj]
    sums, V_after, accepted, violated, nx, ny, j, u_gas = _object_candidate(
        gas, rs, s.table, sums, V, w_max, w_now, inv_w, tb_m, eps2, bath, reaction)
    counts = (cand_dd, coll_dd, cand_obj + 1, coll_obj + accepted, viol_dd, viol_obj + violated)
    if accepted:
        par = s.par
        if t >= par[P_T_START] and t <= par[P_T_END]:
            log[n_log, LOG_TIME] = t
            log[n_log, LOG_V_BEFORE] = V
            log[n_log, LOG_V_AFTER] = V_after
            log[n_log, LOG_NX] = nx
            log[n_log, LOG_NY] = ny
            log[n_log, LOG_DISK] = j
            log[n_log, LOG_U] = u_gas
            log[n_log, LOG_OBJECT] = obj
            log[n_log, LOG_RECOLLISION] = 1.0 if s.last[j] == obj + 1 else 0.0
            n_log += 1
        s.last[j] = obj + 1
        s.V[obj] = V_after
        bounds = _rates(par, sums, t, t_ref, s.V, nf)
    return sums, bounds, counts, ring_head, n_log


@njit(cache=True, _nrt=False)
def advance(s, t_target, log, n_log, samples, n_samples):
    """Process every candidate and sample with time <= t_target (or until a buffer is full).

    ``s``: the :class:`layout.State`; ``log`` (L, 5): object collisions (time, V_before,
    V_after, n_x, n_y) in the measured window, rows from ``n_log`` on; ``samples`` (S, 5):
    time, E sum v_x, E sum v_y, E sum |v|^2, disk-disk collisions so far, rows from
    ``n_samples`` on. Returns (n_log, n_samples, done): the rows now in use, and whether
    t_target was reached (False: a buffer is full; grow it and call again). The state at the
    stop is the state after the last processed event: the next candidate time is already
    drawn, so stopping never changes the trajectory.

    Each turn of the loop handles the earliest of: a gas sample, a split-bath kick, the end of
    the chunk, or a candidate (then rebase and majorants when due, the next candidate time).
    """
    gas, sc, cnt, par, rs = s.gas, s.sc, s.cnt, s.par, s.rng
    nf = float(gas.shape[0])
    gamma, n_intervals, kick_h = par[P_GAMMA], int(par[P_N_INTERVALS]), par[P_KICK_H]
    consts = (par[P_RATE_DD], par[P_RATE_OBJ], par[P_TB_M], 0.5 * (1.0 + par[P_ALPHA_DD]), par[P_EPS2], gamma > 0.0,
              par[P_PREFETCH] != 0.0, np.int64(par[P_OBJECTS]), par[P_REACTION] != 0.0)
    t, t_next, t_ref = sc[S_TIME], sc[S_T_NEXT], sc[S_T_REF]
    sums = (sc[S_S1X], sc[S_S1Y], sc[S_S2], sc[S_S0])
    bounds = (sc[S_G_MAX], sc[S_W_MAX], 1.0 / (par[P_RATE_DD] * sc[S_G_MAX] + par[P_RATE_OBJ] * sc[S_W_MAX]))
    weight, t_w = (sc[S_W_NOW], sc[S_INV_W]), sc[S_T_W]
    if cnt[C_RING] < 0:
        for k in range(PREFETCH_DEPTH):
            cnt[C_RING + 2 * k], cnt[C_RING + 2 * k + 1] = _pair(rs, gas.shape[0])
    ring_head = cnt[C_RING_HEAD]
    counts = (cnt[C_CAND_DD], cnt[C_COLL_DD], cnt[C_CAND_OBJ], cnt[C_COLL_OBJ], cnt[C_VIOL_DD], cnt[C_VIOL_OBJ])
    t_kick = (cnt[C_KICK] + 0.5) * kick_h if kick_h > 0.0 else math.inf
    k_sample = cnt[C_SAMPLE]
    t_sample = _sample_time(par, k_sample)
    done = False
    while True:
        sampling = k_sample <= n_intervals
        if sampling and t_sample <= t_next and t_sample <= t_target and t_sample < t_kick:
            if n_samples == samples.shape[0]:
                break
            sx, sy, sv2 = expected(sums[0], sums[1], sums[2], sums[3], t_sample, t_ref, gamma, par[P_TB_M], nf)
            var_x = unsampled_variance(sums[3], t_sample, t_ref, gamma, par[P_TB_M], nf)
            _sample(s, samples, n_samples, k_sample, t_sample, sx, sy, sv2, counts[1], var_x)
            n_samples, k_sample = n_samples + 1, k_sample + 1
            t_sample = _sample_time(par, k_sample)
            continue
        if t_kick <= t_next and t_kick <= t_target:   # a sample at a kick: grids commensurate with h
            tie = sampling and t_sample == t_kick
            if tie and n_samples == samples.shape[0]:
                break
            t = t_kick
            sums, bounds, t_next = _kick(s, t, sums, t_ref, nf, tie, samples, n_samples, k_sample, counts[1])
            if tie:
                n_samples, k_sample = n_samples + 1, k_sample + 1
                t_sample = _sample_time(par, k_sample)
            t_kick = (cnt[C_KICK] + 0.5) * kick_h
            continue
        if t_next > t_target:
            t = t_target
            done = True
            break
        if n_log == log.shape[0]:
            break
        t = t_next
        if gamma > 0.0:
            weight = carried_weight(gamma, t, t_w, t_ref, weight[0], weight[1])
            t_w = t
        sums, bounds, counts, ring_head, n_log = _candidate(s, consts, t, sums, bounds, weight, t_ref, counts,
                                                            ring_head, log, n_log, nf)
        candidates = counts[0] + counts[2]
        if candidates % RESUM_EVERY == 0 or gamma * (t - t_ref) > par[P_REBASE]:
            sums, t_ref, weight, t_w = _rebase(s, t, sums, t_ref)
        if candidates % REFRESH_EVERY == 0:
            bounds = _rates(par, sums, t, t_ref, s.V, nf)
        t_next = t + exponential(rs) * bounds[2]
        if not t_next >= t:   # a NaN would loop for ever: no sample, kick or chunk end precedes it
            raise FloatingPointError("DSMC: the next candidate time is NaN (a non-finite velocity)")
    sc[S_TIME], sc[S_T_NEXT], sc[S_G_MAX], sc[S_W_MAX] = t, t_next, bounds[0], bounds[1]
    sc[S_T_REF], sc[S_S1X], sc[S_S1Y], sc[S_S2], sc[S_S0] = t_ref, sums[0], sums[1], sums[2], sums[3]
    sc[S_W_NOW], sc[S_T_W], sc[S_INV_W] = weight[0], t_w, weight[1]
    cnt[C_RING_HEAD], cnt[C_SAMPLE] = ring_head, k_sample
    cnt[C_CAND_DD], cnt[C_COLL_DD], cnt[C_CAND_OBJ], cnt[C_COLL_OBJ], cnt[C_VIOL_DD], cnt[C_VIOL_OBJ] = counts
    return n_log, n_samples, done


