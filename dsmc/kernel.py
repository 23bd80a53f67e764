"""Numba kernels of the DSMC engine: one exact-time event loop over a homogeneous gas.

Time is exact by default (no time step). The process is a Markov jump process (disk-disk and
object-disk collisions) on top of independent Ornstein-Uhlenbeck velocities (eq. "bath"). It is
simulated by uniformisation: candidate events form a Poisson process of rate
``R = R_dd + R_obj = sigma N (N-1) chi_dd g_max / A + sum_k W N chi_wall w_k / A``; a disk-disk
candidate (a random pair) is accepted with probability ``|g| / g_max``, an object candidate (a
random disk j and object k, drawn with probability ``w_k / sum w``) with probability
``Phi(w) / (W w_k)``, where
``w = v_j - V x``, ``Phi(w) = C~ int F(theta) max(0, -w.k_perp) dtheta = |w| width(w)`` and W
the body's largest width (:func:`granratchet_md.geometry.impact_flux`); the contact normal of
an accepted candidate is drawn with density ``F(theta) max(0, -w.k_perp)``
(:func:`granratchet_md.geometry.sample_impact`). This gives exactly the pair rate
``(2 sigma / A) |g|`` (impact direction then sampled with density ~ |g.n|) and the object rate
``(C~ / A) F(theta) max(0, -(v_j - V x).k_perp)`` of issue 4 (eq. "trate", "trated"). Testing
the disk against the whole surface at once accepts ``<|w|> <width> / (W w_max)``, about 24 %
for a triangle at k = 5, against ``<max(0, -w.n)> / w_max`` = 8 % for one surface element drawn
from F (docs/dsmc.md, "Test objects").

Bath, exact and lazy: every disk row stores its velocity at the time it was last touched and
``w_i = exp(Gamma (t_i - t_ref))``; whenever a disk takes part in a candidate at time t its
velocity is first advanced with the exact OU transition
``v <- a v + sqrt(T_b/m (1 - a^2)) zeta``, ``a = w_i / W(t)``. Sampling the OU at the candidate
times composes exactly (Markov property), so thinning with state-dependent acceptance stays
exact; a rejected candidate keeps the velocities it sampled (discarding them would resample
from the prior instead of the posterior given the rejection).

Why exact rather than splitting: the exact scheme has no step to choose and no bias to prove in
any regime, at a moderate cost in throughput against a split bath (measured in docs/dsmc.md).

The gas sums are kept as conditional expectations given the lazy state (Rao-Blackwellised):
``S1 = sum w_i v_i``, ``S2 = sum w_i^2 |v_i|^2``, ``S0 = sum w_i^2`` give
``E sum v(t) = S1 / W`` and ``E sum |v(t)|^2 = S2 / W^2 + 2 T_b/m (N - S0 / W^2)`` in O(1), so
samples and the majorants never advance every disk. The majorants follow the gas temperature
``T_est`` from these sums: ``g_max = k sqrt(2 T_est/m)`` and, for object k,
``w_k = c0 + q m_k`` with ``c0 = k sqrt(T_est/m) + |u|`` and ``q m_k > |V_k|`` (the relative
speed of a Maxwellian pair exceeds g_max, and a disk's speed about the mean exceeds
k sqrt(T_est/m), with probability exp(-k^2/2); u = mean gas velocity, and
``|v - V_k x| <= |v - u| + |u| + |V_k|``). An object candidate picks object k with probability
``w_k / sum w``: uniformly with the share ``K c0`` of the rate, by its speed quanta m_k (a
Fenwick tree, :mod:`dsmc.speed_tree`) with the share ``q sum m``, so each object's candidates
follow its own speed, not the fastest object's. The majorants are refreshed every few candidates
and after every collision of an object that acts back on the gas (a test object's collision
moves only its own majorant, by its speed quanta), between candidates, so the thinning stays
exact; a candidate that exceeds its bound is accepted and counted as a violation (reported in the diagnostics). For a Maxwellian gas at the
default k = 5 violations occur at 4e-6 per candidate and cut either rate by at most 2 Q(k) = 6e-7
(Q the normal tail); the measured fraction is in ``RunResult.diagnostics``.

Optional split bath (``[dsmc] bath_step = h``): the lazy OU is switched off and every disk gets
the exact OU(h) at the times (k + 1/2) h (Strang splitting, O(h^2) bias, docs/dsmc.md).

Cost: a disk-disk candidate costs one exponential (its time), two uniforms and, with the bath
on, two normal pairs and two square roots for the OU updates; the acceptance is
<|g|>/g_max = sqrt(pi/2)/k = 25%. An object candidate costs one exponential, three uniforms and
the OU update of one disk (drawn before the object is picked, so that its row loads while the
pick runs: the pick draws nothing); the flux over the faces only when its uniform lies below |w|
(``Phi(w) / W <= |w|``: about a quarter of the candidates at k = 5), the contact normal's draw
(two uniforms) only on acceptance. Ziggurat deviates (:mod:`granratchet_md.rng`), the OU weight
W(t) carried by a cubic Taylor factor, 1/R kept with the majorants and the pairs of the next
PREFETCH_DEPTH candidates drawn ahead (their rows prefetched) keep a candidate cheap
(``benchmarks/dsmc_throughput.py``; the figures in docs/dsmc.md).

:func:`advance` returns a status code of :mod:`granratchet_md.stepper` and keeps the rows in use
of the log and the samples in ``cnt[C_NLOG]`` and ``cnt[C_SAMPLE] - cnt[C_SAMPLE_BASE]``; between events it carries
the scalar state in named registers (:mod:`dsmc.layout`: ``Sums``, ``Bounds``, ``Weight``,
``Counts``) and the run's constants in ``Consts``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from granratchet_md.geometry import impact_flux, sample_impact
from granratchet_md.prefetch import prefetch_row
from granratchet_md.records import (LOG_APPROACH, LOG_DISK, LOG_NX, LOG_NY, LOG_OBJECT, LOG_RECOLLISION,
                                    LOG_TIME, LOG_U, LOG_V_AFTER, LOG_V_BEFORE)
from granratchet_md.rng import exponential, next_uint64, normal, uniform
from granratchet_md.stepper import LOG_FULL, NONFINITE, REACHED, SAMPLES_FULL

from . import speed_tree
from .bath import carried_weight, expected, ou, rebase, unsampled_variance
from .layout import (C_CAND_DD, C_CAND_OBJ, C_COLL_DD, C_COLL_OBJ, C_KICK, C_NLOG, C_REBASES, C_RING, C_RING_HEAD,
                     C_SAMPLE, C_SAMPLE_BASE, C_VIOL_DD, C_VIOL_OBJ, P_ALPHA_DD, P_DT_SAMPLE, P_EPS2, P_GAMMA, P_K,
                     P_AT_REST, P_KICK_A, P_KICK_H, P_KICK_S, P_N, P_N_INTERVALS, P_OBJECTS, P_PREFETCH, P_QUANTUM,
                     P_RATE_DD, P_RATE_OBJ, P_REACTION, P_REBASE, P_T_END, P_T_START, P_TB_M, P_TREE_TOP,
                     PREFETCH_DEPTH, S_G_MAX, S_INV_W, S_S0, S_S1X, S_S1Y, S_S2, S_T_NEXT, S_T_REF, S_T_W, S_TIME,
                     S_W_MAX, S_W_NOW, Bounds, Consts, Counts, Hit, Sums, Weight)

REFRESH_EVERY = 16          # candidates between refreshes of the majorants
RESUM_EVERY = 1 << 24       # candidates between exact recomputations of the gas sums


@njit(cache=True, _nrt=False, inline="always")
def consts(par, n):
    """The constants of a kernel call (:class:`layout.Consts`) from ``par`` and N."""
    inv_rate_obj = 1.0 / par[P_RATE_OBJ] if par[P_RATE_OBJ] != 0.0 else 0.0
    return Consts(par[P_RATE_DD], par[P_RATE_OBJ], inv_rate_obj, par[P_TB_M], 0.5 * (1.0 + par[P_ALPHA_DD]), par[P_EPS2],
                  par[P_GAMMA], par[P_GAMMA] > 0.0, par[P_PREFETCH] != 0.0, np.int64(par[P_OBJECTS]),
                  par[P_REACTION] != 0.0, float(n), par[P_K], par[P_QUANTUM], 1.0 / par[P_QUANTUM],
                  np.int64(par[P_TREE_TOP]))


@njit(cache=True, inline="always")
def _majorants(c, sums, t, t_ref):
    """(g_max, c0) from the current estimate of T_g (kinetic energy about the mean):
    g_max = k sqrt(2 T_est/m), c0 = k sqrt(T_est/m) + |u| (object k's majorant is c0 + q m_k)."""
    sx, sy, sv2 = expected(sums, t, t_ref, c.gamma, c.tb_m, c.n)
    ux, uy = sx / c.n, sy / c.n
    t_m = max(0.5 * (sv2 / c.n - ux * ux - uy * uy), 1e-300)   # T_est / m
    return c.k * math.sqrt(2.0 * t_m), c.k * math.sqrt(t_m) + math.sqrt(ux * ux + uy * uy)


@njit(cache=True, _nrt=False, inline="always")
def _bounds(c, g_max, c0, inv_c0, quanta):
    """:class:`layout.Bounds` from the majorants (``inv_c0 = 1 / c0``) and the objects' speed
    quanta ``quanta = sum m``."""
    rate_obj = c.rate_obj * (c.objects * c0 + c.quantum * quanta)
    return Bounds(g_max, c0, inv_c0, rate_obj, 1.0 / (c.rate_dd * g_max + rate_obj))


@njit(cache=True, _nrt=False, inline="always")
def _rates(c, sums, t, t_ref, quanta):
    """The majorants, R_obj and 1/R (:class:`layout.Bounds`) from the current estimate of the gas."""
    g_max, c0 = _majorants(c, sums, t, t_ref)
    return _bounds(c, g_max, c0, 1.0 / c0, quanta)


@njit(cache=True, _nrt=False)
def refresh_bounds(sc, par, t):
    """Set g_max and c0 from the current estimate of T_g."""
    c = consts(par, par[P_N])
    sums = Sums(sc[S_S1X], sc[S_S1Y], sc[S_S2], sc[S_S0])
    sc[S_G_MAX], sc[S_W_MAX] = _majorants(c, sums, t, sc[S_T_REF])


@njit(cache=True, _nrt=False)
def candidate_rate(sc, par, tree, Vs):
    """R = R_dd + R_obj (1/time) of the state's majorants; fills ``tree`` from ``Vs``."""
    c = consts(par, par[P_N])
    quanta = speed_tree.build(tree, Vs, c.inv_quantum) if c.objects else 0
    return 1.0 / _bounds(c, sc[S_G_MAX], sc[S_W_MAX], 1.0 / sc[S_W_MAX], quanta).inv_rate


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
def _split_kick(gas, rs, kick_a, kick_s, at_rest):
    """Split bath (Strang: C(h/2) OU(h) C(h/2) per step): exact OU(h) of every disk; returns the
    new plain sums (weights are all 1 with the split bath). With ``at_rest`` the noise is
    projected onto zero total momentum (each disk's noise minus the mean noise, a second pass):
    the total momentum only decays, v_i <- a v_i + s (zeta_i - mean zeta)."""
    n = gas.shape[0]
    s1x = s1y = s2 = zx = zy = 0.0
    for i in range(n):
        ex, ey = normal(rs), normal(rs)
        vx = kick_a * gas[i, 0] + kick_s * ex
        vy = kick_a * gas[i, 1] + kick_s * ey
        gas[i, 0] = vx
        gas[i, 1] = vy
        zx += ex
        zy += ey
        s1x += vx
        s1y += vy
        s2 += vx * vx + vy * vy
    if at_rest:
        dx, dy = kick_s * zx / n, kick_s * zy / n
        s1x = s1y = s2 = 0.0
        for i in range(n):
            vx = gas[i, 0] - dx
            vy = gas[i, 1] - dy
            gas[i, 0] = vx
            gas[i, 1] = vy
            s1x += vx
            s1y += vy
            s2 += vx * vx + vy * vy
    return s1x, s1y, s2


@njit(cache=True, _nrt=False, inline="always")
def _disk_candidate(s, c, sums, g_max, weight):
    """Eq. "rulesdd" on the pre-drawn pair at the ring's head (replaced by a fresh pair; the
    head moves on), accepted with probability |g| / g_max; an accepted pair clears both disks'
    rows of the recollision memory (``seen``, empty without object). Returns (sums, accepted,
    violated)."""
    gas, cnt, rs, seen = s.gas, s.cnt, s.rng, s.seen
    head = cnt[C_RING_HEAD]
    slot = C_RING + 2 * head
    i, j = cnt[slot], cnt[slot + 1]
    next_i, next_j = _pair(rs, gas.shape[0])
    cnt[slot], cnt[slot + 1] = next_i, next_j
    cnt[C_RING_HEAD] = (head + 1) % PREFETCH_DEPTH
    if c.prefetch:
        prefetch_row(gas, next_i)
        prefetch_row(gas, next_j)
    s1x, s1y, s2, s0 = sums
    w_now, inv_w = weight
    vix, viy, wi = gas[i, 0], gas[i, 1], gas[i, 2]
    vjx, vjy, wj = gas[j, 0], gas[j, 1], gas[j, 2]
    u = uniform(rs) * g_max
    if c.bath:
        s1x -= wi * vix + wj * vjx
        s1y -= wi * viy + wj * vjy
        s2 -= wi * wi * (vix * vix + viy * viy) + wj * wj * (vjx * vjx + vjy * vjy)
        s0 -= wi * wi + wj * wj
        vix, viy = ou(vix, viy, wi * inv_w, c.tb_m, rs)
        vjx, vjy = ou(vjx, vjy, wj * inv_w, c.tb_m, rs)
    gx, gy = vix - vjx, viy - vjy
    g2 = gx * gx + gy * gy
    violated = g2 > g_max * g_max
    accepted = u * u < g2
    if accepted:
        sin_b = 2.0 * uniform(rs) - 1.0     # sin of the impact angle (uniform b)
        cos_b = math.sqrt(1.0 - sin_b * sin_b)
        f = c.half_1pa * cos_b              # (1+alpha)/2 (g.n) n = f (c g + s g_perp)
        dx = f * (cos_b * gx - sin_b * gy)
        dy = f * (cos_b * gy + sin_b * gx)
        if not c.bath:
            s2 -= vix * vix + viy * viy + vjx * vjx + vjy * vjy
        vix -= dx
        viy -= dy
        vjx += dx
        vjy += dy
        if not c.bath:
            s2 += vix * vix + viy * viy + vjx * vjx + vjy * vjy
            gas[i, 0], gas[i, 1], gas[j, 0], gas[j, 1] = vix, viy, vjx, vjy
        for word in range(seen.shape[1]):
            seen[i, word] = 0
            seen[j, word] = 0
    if c.bath:
        gas[i, 0], gas[i, 1], gas[i, 2] = vix, viy, w_now
        gas[j, 0], gas[j, 1], gas[j, 2] = vjx, vjy, w_now
        s1x += w_now * (vix + vjx)
        s1y += w_now * (viy + vjy)
        s2 += w_now * w_now * (vix * vix + viy * viy + vjx * vjx + vjy * vjy)
        s0 += 2.0 * w_now * w_now
    return Sums(s1x, s1y, s2, s0), accepted, violated


@njit(cache=True, _nrt=False, inline="always")
def _object_candidate(s, c, sums, j, V, w_max, weight):
    """Eq. "rules" between disk j (drawn uniformly) and an object of velocity V, accepted with probability
    Phi(w) / (W w_max) (``w_max``: this object's majorant; :func:`geometry.impact_flux`,
    w = v - V x); the contact normal is then drawn with density F(theta) max(0, -w.k_perp)
    (:func:`geometry.sample_impact`). The disk gets the opposite impulse unless the object is a
    test object (``c.reaction`` False).
    Returns (sums, :class:`layout.Hit`)."""
    gas, rs = s.gas, s.rng
    s1x, s1y, s2, s0 = sums
    w_now, inv_w = weight
    vx, vy, wj = gas[j, 0], gas[j, 1], gas[j, 2]
    u = uniform(rs) * w_max
    s1x -= wj * vx
    s1y -= wj * vy
    s2 -= wj * wj * (vx * vx + vy * vy)
    s0 -= wj * wj
    if c.bath:
        vx, vy = ou(vx, vy, wj * inv_w, c.tb_m, rs)
    wx = vx - V
    flux = impact_flux(s.table, wx, vy) if u * u < wx * wx + vy * vy else 0.0   # Phi(w)/W <= |w| <= u: rejected
    violated = flux > w_max
    accepted = u < flux
    V_after, nx, ny, approach, u_gas = V, 0.0, 0.0, 0.0, 0.0
    if accepted:
        u_gas = (s1x * inv_w + vx) / gas.shape[0]   # E sum v_x of the others, plus this disk's v_x
        nx, ny, alpha = sample_impact(s.table, wx, vy, flux, uniform(rs), uniform(rs))
        approach = -(wx * nx + vy * ny)
        f = (1.0 + alpha) * approach / (1.0 + c.eps2 * nx * nx)
        V_after = V - c.eps2 * nx * f
        if c.reaction:
            vx += nx * f
            vy += ny * f
    gas[j, 0], gas[j, 1], gas[j, 2] = vx, vy, w_now
    s1x += w_now * vx
    s1y += w_now * vy
    s2 += w_now * w_now * (vx * vx + vy * vy)
    s0 += w_now * w_now
    return Sums(s1x, s1y, s2, s0), Hit(V_after, accepted, violated, nx, ny, j, u_gas, approach)


@njit(cache=True, _nrt=False, inline="always")
def _log_collision(s, log, t, obj, V, hit):
    """Row ``cnt[C_NLOG]`` of the collision log: the object ``obj``'s collision ``hit`` at t."""
    k = s.cnt[C_NLOG]
    log[k, LOG_TIME] = t
    log[k, LOG_V_BEFORE] = V
    log[k, LOG_V_AFTER] = hit.V_after
    log[k, LOG_NX] = hit.nx
    log[k, LOG_NY] = hit.ny
    log[k, LOG_DISK] = hit.disk
    log[k, LOG_U] = hit.u
    log[k, LOG_OBJECT] = obj
    log[k, LOG_RECOLLISION] = float((s.seen[hit.disk, obj >> 6] >> np.uint64(obj & 63)) & np.uint64(1))
    log[k, LOG_APPROACH] = hit.approach
    s.cnt[C_NLOG] = k + 1


@njit(cache=True, _nrt=False, inline="always")
def _sample_time(par, k):
    """Time of gas sample k: t_start + k dt for k < K, t_end for k = K."""
    return par[P_T_START] + k * par[P_DT_SAMPLE] if k < int(par[P_N_INTERVALS]) else par[P_T_END]


@njit(cache=True, _nrt=False, inline="always")
def _sample(s, samples, t, moments, coll_dd, var_x):
    """Gas sample ``k = cnt[C_SAMPLE]`` (its row) at time t: E sum v_x, E sum v_y, E sum |v|^2
    (``moments``), the disk-disk collisions so far and Var(sum v_x) given the lazy state (the
    bath noise not yet drawn); the first one also records every V at t_start."""
    k = s.cnt[C_SAMPLE]
    if k == 0:
        for o in range(s.V.shape[0]):
            s.V_start[o] = s.V[o]
    row = k - s.cnt[C_SAMPLE_BASE]
    samples[row, 0] = t
    samples[row, 1] = moments[0]
    samples[row, 2] = moments[1]
    samples[row, 3] = moments[2]
    samples[row, 4] = coll_dd
    samples[row, 5] = var_x
    s.cnt[C_SAMPLE] = k + 1


@njit(cache=True, _nrt=False, inline="always")
def _kick(s, c, t, t_ref, sums, samples, tie, coll_dd, quanta):
    """Split-bath kick at time t, then the next candidate time; with ``tie`` the sample due at t
    is written as the mean of the values just before and after the kick (T_g jumps there).
    Returns (sums, bounds, t_next)."""
    s1x, s1y, s2 = _split_kick(s.gas, s.rng, s.par[P_KICK_A], s.par[P_KICK_S], s.par[P_AT_REST] != 0.0)
    if tie:
        _sample(s, samples, t, (0.5 * (sums.s1x + s1x), 0.5 * (sums.s1y + s1y), 0.5 * (sums.s2 + s2)),
                coll_dd, 0.0)
    sums = Sums(s1x, s1y, s2, sums.s0)
    bounds = _rates(c, sums, t, t_ref, quanta)
    s.cnt[C_KICK] += 1
    return sums, bounds, t + exponential(s.rng) * bounds.inv_rate


@njit(cache=True, _nrt=False, inline="always")
def _rebase(s, t, sums, t_ref):
    """Exact recomputation of the gas sums with the OU reference moved to t (:func:`bath.rebase`).
    Returns the new (sums, t_ref, weight, t_w)."""
    sc = s.sc
    sc[S_S1X], sc[S_S1Y], sc[S_S2], sc[S_S0], sc[S_T_REF] = sums.s1x, sums.s1y, sums.s2, sums.s0, t_ref
    rebase(s.gas, sc, s.par, t)
    s.cnt[C_REBASES] += 1
    return (Sums(sc[S_S1X], sc[S_S1Y], sc[S_S2], sc[S_S0]), sc[S_T_REF], Weight(sc[S_W_NOW], sc[S_INV_W]),
            sc[S_T_W])


@njit(cache=True, _nrt=False, inline="always")
def _pick_object(s, c, x, bounds):
    """The object of an object candidate, its V, its speed quanta m and its majorant c0 + q m,
    from ``x`` uniform in [0, sum w) (units of speed): uniform below ``K c0``, by the speed tree
    above."""
    c0 = bounds.w_max
    if c.objects == 1:
        obj = 0
    elif x < c.objects * c0:
        obj = min(np.int64(x * bounds.inv_w_max), c.objects - 1)
    else:
        obj = speed_tree.find(s.speed_tree, np.int64((x - c.objects * c0) * c.inv_quantum), c.top)
        obj = min(obj, c.objects - 1)
    V = s.V[obj]
    m = speed_tree.quanta(V, c.inv_quantum)
    return obj, V, m, c0 + c.quantum * m


@njit(cache=True, _nrt=False, inline="always")
def _candidate(s, c, t, t_ref, sums, bounds, weight, counts, log, quanta):
    """One candidate at time t: disk-disk with probability R_dd / R, else an object candidate on
    object k with probability ``w_k / sum w`` (logged if accepted in the measured window; the
    speed tree and the majorants follow the new V). Returns the updated (sums, bounds, counts,
    quanta)."""
    rs = s.rng
    r_dd = c.rate_dd * bounds.g_max
    x = uniform(rs) * (r_dd + bounds.rate_obj) if c.rate_obj != 0.0 else 0.0
    if c.rate_obj == 0.0 or x < r_dd:
        sums, accepted, violated = _disk_candidate(s, c, sums, bounds.g_max, weight)
        return sums, bounds, Counts(counts.cand_dd + 1, counts.coll_dd + accepted, counts.cand_obj,
                                    counts.coll_obj, counts.viol_dd + violated, counts.viol_obj), quanta
    j = np.int64(uniform(rs) * s.gas.shape[0])    # the disk first: its row loads during the pick
    if c.prefetch:
        prefetch_row(s.gas, j)
    obj, V, m, w_max = _pick_object(s, c, (x - r_dd) * c.inv_rate_obj, bounds)
    sums, hit = _object_candidate(s, c, sums, j, V, w_max, weight)
    counts = Counts(counts.cand_dd, counts.coll_dd, counts.cand_obj + 1, counts.coll_obj + hit.accepted,
                    counts.viol_dd, counts.viol_obj + hit.violated)
    if hit.accepted:
        par = s.par
        if t >= par[P_T_START] and t <= par[P_T_END]:
            _log_collision(s, log, t, obj, V, hit)
        s.seen[hit.disk, obj >> 6] |= np.uint64(1) << np.uint64(obj & 63)
        s.V[obj] = hit.V_after
        delta = speed_tree.quanta(hit.V_after, c.inv_quantum) - m
        if delta != 0:
            speed_tree.add(s.speed_tree, obj, delta)
            quanta += delta
        if c.reaction:      # the gas took the impulse: the majorants follow it
            bounds = _rates(c, sums, t, t_ref, quanta)
        else:               # test objects: only this object's majorant moved
            bounds = _bounds(c, bounds.g_max, bounds.w_max, bounds.inv_w_max, quanta)
    return sums, bounds, counts, quanta


@njit(cache=True, _nrt=False)
def advance(s, log, samples, t_target):
    """Process every candidate and sample with time <= t_target (or until a buffer is full).

    ``s``: the :class:`layout.State`; ``log``: object collisions in the measured window
    (``records.COLLISION_LOG_DTYPE`` columns), rows from ``cnt[C_NLOG]`` on; ``samples``: the gas
    samples (``records.SAMPLE_DTYPE`` columns), rows from ``cnt[C_SAMPLE] - cnt[C_SAMPLE_BASE]`` on. Returns REACHED,
    LOG_FULL / SAMPLES_FULL (grow the buffer and call again), or NONFINITE (a NaN candidate
    time: a non-finite velocity; it would loop for ever, as no sample, kick or chunk end
    precedes it). The state at the stop is the state after the last processed event: the next
    candidate time is already drawn, so stopping never changes the trajectory.

    Each turn of the loop handles the earliest of: a gas sample, a split-bath kick, the end of
    the chunk, or a candidate (then rebase and majorants when due, the next candidate time).
    """
    gas, sc, cnt, par, rs = s.gas, s.sc, s.cnt, s.par, s.rng
    c = consts(par, gas.shape[0])
    n_intervals, kick_h = int(par[P_N_INTERVALS]), par[P_KICK_H]
    t, t_next, t_ref = sc[S_TIME], sc[S_T_NEXT], sc[S_T_REF]
    sums = Sums(sc[S_S1X], sc[S_S1Y], sc[S_S2], sc[S_S0])
    quanta = speed_tree.build(s.speed_tree, s.V, c.inv_quantum) if c.objects else 0
    bounds = _bounds(c, sc[S_G_MAX], sc[S_W_MAX], 1.0 / sc[S_W_MAX], quanta)
    weight, t_w = Weight(sc[S_W_NOW], sc[S_INV_W]), sc[S_T_W]
    if cnt[C_RING] < 0:
        for k in range(PREFETCH_DEPTH):
            cnt[C_RING + 2 * k], cnt[C_RING + 2 * k + 1] = _pair(rs, gas.shape[0])
    counts = Counts(cnt[C_CAND_DD], cnt[C_COLL_DD], cnt[C_CAND_OBJ], cnt[C_COLL_OBJ], cnt[C_VIOL_DD], cnt[C_VIOL_OBJ])
    t_kick = (cnt[C_KICK] + 0.5) * kick_h if kick_h > 0.0 else math.inf
    t_sample = _sample_time(par, cnt[C_SAMPLE])
    status = REACHED
    while True:
        sampling = cnt[C_SAMPLE] <= n_intervals
        if sampling and t_sample <= t_next and t_sample <= t_target and t_sample < t_kick:
            if cnt[C_SAMPLE] - cnt[C_SAMPLE_BASE] == samples.shape[0]:
                status = SAMPLES_FULL
                break
            moments = expected(sums, t_sample, t_ref, c.gamma, c.tb_m, c.n)
            var_x = unsampled_variance(sums.s0, t_sample, t_ref, c.gamma, c.tb_m, c.n)
            _sample(s, samples, t_sample, moments, counts.coll_dd, var_x)
            t_sample = _sample_time(par, cnt[C_SAMPLE])
            continue
        if t_kick <= t_next and t_kick <= t_target:   # a sample at a kick: grids commensurate with h
            tie = sampling and t_sample == t_kick
            if tie and cnt[C_SAMPLE] - cnt[C_SAMPLE_BASE] == samples.shape[0]:
                status = SAMPLES_FULL
                break
            t = t_kick
            sums, bounds, t_next = _kick(s, c, t, t_ref, sums, samples, tie, counts.coll_dd, quanta)
            if tie:
                t_sample = _sample_time(par, cnt[C_SAMPLE])
            t_kick = (cnt[C_KICK] + 0.5) * kick_h
            continue
        if t_next > t_target:
            t = t_target
            break
        if cnt[C_NLOG] == log.shape[0]:
            status = LOG_FULL
            break
        t = t_next
        if c.bath:
            w_now, inv_w = carried_weight(c.gamma, t, t_w, t_ref, weight.w, weight.inv_w)
            weight, t_w = Weight(w_now, inv_w), t
        sums, bounds, counts, quanta = _candidate(s, c, t, t_ref, sums, bounds, weight, counts, log, quanta)
        candidates = counts.cand_dd + counts.cand_obj
        if candidates % RESUM_EVERY == 0 or c.gamma * (t - t_ref) > par[P_REBASE]:
            sums, t_ref, weight, t_w = _rebase(s, t, sums, t_ref)
        if candidates % REFRESH_EVERY == 0:
            bounds = _rates(c, sums, t, t_ref, quanta)
        t_next = t + exponential(rs) * bounds.inv_rate
        if not t_next >= t:
            status = NONFINITE
            break
    sc[S_TIME], sc[S_T_NEXT], sc[S_G_MAX], sc[S_W_MAX] = t, t_next, bounds.g_max, bounds.w_max
    sc[S_T_REF], sc[S_S1X], sc[S_S1Y], sc[S_S2], sc[S_S0] = t_ref, sums.s1x, sums.s1y, sums.s2, sums.s0
    sc[S_W_NOW], sc[S_T_W], sc[S_INV_W] = weight.w, t_w, weight.inv_w
    cnt[C_CAND_DD], cnt[C_COLL_DD], cnt[C_CAND_OBJ], cnt[C_COLL_OBJ], cnt[C_VIOL_DD], cnt[C_VIOL_OBJ] = counts
    return status
