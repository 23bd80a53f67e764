"""Numba kernels of the DSMC engine: one exact-time event loop over a homogeneous gas.

Time is exact (no splitting). The process is a Markov jump process (disk-disk and object-disk
collisions) on top of independent Ornstein-Uhlenbeck velocities (eq. "bath"). It is simulated by
uniformisation: candidate events form a Poisson process of rate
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
exact. Why not splitting: with the paper's parameters (alpha_dd = 0.9, tau_b/tau_dd = 137.5) the
gas cools on a few tau_dd, so a bath step must be << tau_dd to keep the splitting bias below 1%,
which would cost several normal deviates per collision for every disk at every step, plus a
convergence study; the lazy exact update costs nothing when the bath is off and touches only the
disks that are looked at.

The gas sums are kept as conditional expectations given the lazy state (Rao-Blackwellised):
``S1 = sum w_i v_i``, ``S2 = sum w_i^2 |v_i|^2``, ``S0 = sum w_i^2`` give
``E sum v(t) = S1 / W`` and ``E sum |v(t)|^2 = S2 / W^2 + 2 T_b/m (N - S0 / W^2)`` in O(1), so
samples and the majorants never advance every disk. The majorants follow the gas temperature
``T_est`` from these sums: ``g_max = k sqrt(2 T_est/m)`` (the relative velocity of a Maxwellian
pair exceeds it with probability exp(-k^2/2)) and ``w_max = k sqrt(T_est/m) + |u - V x|``
(u = mean gas velocity); they are refreshed every few candidates and after every object
collision, between candidates, so the thinning stays exact; a candidate that exceeds its bound is
accepted and counted as a violation (reported in the diagnostics).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from granratchet_md.geometry import sample_surface
from granratchet_md.rng import exponential, normal_pair, uniform

# ------------------------------------------------------------------ parameter slots (par)
P_N = 0            # number of disks
P_MASS = 1         # m
P_ALPHA_DD = 2     # alpha_dd (eq. "rulesdd")
P_TB_M = 3         # T_b / m
P_GAMMA = 4        # Gamma = 1 / tau_b (0: bath off)
P_EPS2 = 5         # eps^2 = m / M
P_RATE_DD = 6      # sigma N (N-1) chi_dd / A: R_dd = P_RATE_DD * g_max
P_RATE_OBJ = 7     # C~ N chi_wall / A: R_obj = P_RATE_OBJ * w_max (0 without object)
P_K = 8            # majorant factor k
P_T_START = 9      # start of the measured window
P_T_END = 10       # end of the measured window
P_DT_SAMPLE = 11   # sample interval
P_REBASE = 12      # rebase the OU weights when Gamma (t - t_ref) exceeds this
P_N_INTERVALS = 13 # K: samples at t_start + k dt for k < K and at t_end for k = K
N_PAR = 14

# ------------------------------------------------------------------ scalar state slots (sc)
S_TIME = 0         # current time (all events before it are done)
S_T_NEXT = 1       # time of the next candidate (drawn, not yet processed)
S_V = 2            # object velocity V
S_V_START = 3      # V at t_start (NaN until then)
S_G_MAX = 4        # disk-disk majorant of |g|
S_W_MAX = 5        # object majorant of the approach speed
S_T_REF = 6        # reference time of the OU weights w_i
S_S1X = 7
S_S1Y = 8
S_S2 = 9
S_S0 = 10
N_SC = 11

# ------------------------------------------------------------------ counters (cnt)
C_CAND_DD = 0      # disk-disk candidates
C_COLL_DD = 1      # accepted disk-disk collisions
C_CAND_OBJ = 2     # object candidates
C_COLL_OBJ = 3     # object-disk collisions
C_VIOL_DD = 4      # disk-disk candidates above g_max
C_VIOL_OBJ = 5     # object candidates above w_max
C_SAMPLE = 6       # index k of the next sample (time t_start + k dt)
C_REBASES = 7      # recomputations of the gas sums
N_CNT = 8

REFRESH_EVERY = 16          # candidates between refreshes of the majorants
RESUM_EVERY = 1 << 24       # candidates between exact recomputations of the gas sums


@njit(cache=True)
def expected_sums(sc, par, t):
    """E[sum v_x], E[sum v_y], E[sum |v|^2] at time t given the lazy state."""
    gamma = par[P_GAMMA]
    if gamma == 0.0:
        return sc[S_S1X], sc[S_S1Y], sc[S_S2]
    inv_w = math.exp(-gamma * (t - sc[S_T_REF]))
    inv_w2 = inv_w * inv_w
    noise = 2.0 * par[P_TB_M] * (par[P_N] - sc[S_S0] * inv_w2)
    return sc[S_S1X] * inv_w, sc[S_S1Y] * inv_w, sc[S_S2] * inv_w2 + noise


@njit(cache=True)
def refresh_bounds(sc, par, t):
    """Set g_max and w_max from the current estimate of T_g (kinetic energy about the mean)."""
    n = par[P_N]
    sx, sy, s2 = expected_sums(sc, par, t)
    ux, uy = sx / n, sy / n
    t_m = max(0.5 * (s2 / n - ux * ux - uy * uy), 1e-300)   # T_est / m
    k = par[P_K]
    sc[S_G_MAX] = k * math.sqrt(2.0 * t_m)
    du = ux - sc[S_V]
    sc[S_W_MAX] = k * math.sqrt(t_m) + math.sqrt(du * du + uy * uy)


@njit(cache=True)
def resum(gas, sc, par, t):
    """Move the OU reference time to t and recompute the gas sums exactly (O(N), no RNG)."""
    gamma = par[P_GAMMA]
    scale = math.exp(-gamma * (t - sc[S_T_REF])) if gamma > 0.0 else 1.0
    s1x = s1y = s2 = s0 = 0.0
    for i in range(gas.shape[0]):
        w = gas[i, 2] * scale
        gas[i, 2] = w
        vx, vy = gas[i, 0], gas[i, 1]
        s1x += w * vx
        s1y += w * vy
        s2 += w * w * (vx * vx + vy * vy)
        s0 += w * w
    sc[S_S1X], sc[S_S1Y], sc[S_S2], sc[S_S0] = s1x, s1y, s2, s0
    if gamma > 0.0:
        sc[S_T_REF] = t


@njit(cache=True)
def _touch(gas, i, w_now, tb_m, rs, sc):
    """Advance disk i to the current time (exact OU, eq. "bath") and take it out of the sums.

    Returns its current velocity; the caller puts it back with :func:`_put`.
    """
    w = gas[i, 2]
    vx, vy = gas[i, 0], gas[i, 1]
    w2 = w * w
    sc[S_S1X] -= w * vx
    sc[S_S1Y] -= w * vy
    sc[S_S2] -= w2 * (vx * vx + vy * vy)
    sc[S_S0] -= w2
    if w != w_now:
        a = w / w_now
        s = math.sqrt(tb_m * (1.0 - a * a))
        z1, z2 = normal_pair(rs)
        vx = a * vx + s * z1
        vy = a * vy + s * z2
    return vx, vy


@njit(cache=True)
def _put(gas, i, vx, vy, w_now, sc):
    """Store disk i's velocity at the current time and add it to the sums."""
    gas[i, 0] = vx
    gas[i, 1] = vy
    gas[i, 2] = w_now
    sc[S_S1X] += w_now * vx
    sc[S_S1Y] += w_now * vy
    sc[S_S2] += w_now * w_now * (vx * vx + vy * vy)
    sc[S_S0] += w_now * w_now


@njit(cache=True)
def _record_sample(samples, n_samples, t, sc, par, cnt):
    sx, sy, s2 = expected_sums(sc, par, t)
    samples[n_samples, 0] = t
    samples[n_samples, 1] = sx
    samples[n_samples, 2] = sy
    samples[n_samples, 3] = s2
    samples[n_samples, 4] = cnt[C_COLL_DD]


@njit(cache=True)
def advance(gas, sc, cnt, par, rs, table, t_target, log, samples):
    """Process every candidate and sample with time <= t_target (or until a buffer is full).

    ``gas`` (N, 3): v_x, v_y, w per disk; ``sc``, ``cnt``, ``par``: slots above; ``rs``: rng
    state; ``table``: :attr:`Body.surface_table`; ``log`` (L, 5): object collisions (time,
    V_before, V_after, n_x, n_y) in the measured window; ``samples`` (S, 5): time, E sum v_x,
    E sum v_y, E sum |v|^2, disk-disk collisions so far. Returns (n_log, n_samples, done).
    The state at the stop is the state after the last processed event: the next candidate time
    is already drawn, so stopping never changes the trajectory.
    """
    n = gas.shape[0]
    gamma = par[P_GAMMA]
    tb_m = par[P_TB_M]
    half_1pa = 0.5 * (1.0 + par[P_ALPHA_DD])
    eps2 = par[P_EPS2]
    rate_dd, rate_obj = par[P_RATE_DD], par[P_RATE_OBJ]
    t_start, t_end, dt_sample = par[P_T_START], par[P_T_END], par[P_DT_SAMPLE]
    n_intervals = int(par[P_N_INTERVALS])
    n_log = 0
    n_samples = 0
    while True:
        t_next = sc[S_T_NEXT]
        k = cnt[C_SAMPLE]
        t_sample = t_start + k * dt_sample if k < n_intervals else t_end
        if k <= n_intervals and t_sample <= t_next and t_sample <= t_target:
            if n_samples == samples.shape[0]:
                return n_log, n_samples, False
            if k == 0:
                sc[S_V_START] = sc[S_V]
            _record_sample(samples, n_samples, t_sample, sc, par, cnt)
            n_samples += 1
            cnt[C_SAMPLE] += 1
            continue
        if t_next > t_target:
            sc[S_TIME] = t_target
            return n_log, n_samples, True
        if n_log == log.shape[0]:
            return n_log, n_samples, False
        t = t_next
        sc[S_TIME] = t
        w_now = math.exp(gamma * (t - sc[S_T_REF])) if gamma > 0.0 else 1.0
        g_max, w_max = sc[S_G_MAX], sc[S_W_MAX]
        r_dd = rate_dd * g_max
        r_total = r_dd + rate_obj * w_max
        candidates = cnt[C_CAND_DD] + cnt[C_CAND_OBJ]
        if uniform(rs) * r_total < r_dd:
            # ------------------------------------------------ disk-disk candidate, eq. "rulesdd"
            cnt[C_CAND_DD] += 1
            i = int(uniform(rs) * n)
            j = int(uniform(rs) * (n - 1))
            if j >= i:
                j += 1
            if gamma > 0.0:
                vix, viy = _touch(gas, i, w_now, tb_m, rs, sc)
                vjx, vjy = _touch(gas, j, w_now, tb_m, rs, sc)
            else:
                vix, viy, vjx, vjy = gas[i, 0], gas[i, 1], gas[j, 0], gas[j, 1]
            gx, gy = vix - vjx, viy - vjy
            g2 = gx * gx + gy * gy
            if g2 > g_max * g_max:
                cnt[C_VIOL_DD] += 1
            u = uniform(rs) * g_max
            if u * u < g2:
                cnt[C_COLL_DD] += 1
                s = 2.0 * uniform(rs) - 1.0          # sin of the impact angle (uniform b)
                c = math.sqrt(1.0 - s * s)
                f = half_1pa * c                    # (1+alpha)/2 (g.n) n = f (c g + s g_perp)
                dx = f * (c * gx - s * gy)
                dy = f * (c * gy + s * gx)
                vix -= dx
                viy -= dy
                vjx += dx
                vjy += dy
                if gamma == 0.0:
                    sc[S_S2] += vix * vix + viy * viy + vjx * vjx + vjy * vjy \
                        - gas[i, 0] ** 2 - gas[i, 1] ** 2 - gas[j, 0] ** 2 - gas[j, 1] ** 2
                    gas[i, 0], gas[i, 1], gas[j, 0], gas[j, 1] = vix, viy, vjx, vjy
            if gamma > 0.0:
                _put(gas, i, vix, viy, w_now, sc)
                _put(gas, j, vjx, vjy, w_now, sc)
        else:
            # ------------------------------------------------ object candidate, eq. "rules"
            cnt[C_CAND_OBJ] += 1
            j = int(uniform(rs) * n)
            theta, alpha = sample_surface(table, uniform(rs), uniform(rs))
            if gamma > 0.0:
                vx, vy = _touch(gas, j, w_now, tb_m, rs, sc)
            else:
                vx, vy = gas[j, 0], gas[j, 1]
                sc[S_S1X] -= vx
                sc[S_S1Y] -= vy
                sc[S_S2] -= vx * vx + vy * vy
                sc[S_S0] -= 1.0
            sin_t, cos_t = math.sin(theta), math.cos(theta)
            V = sc[S_V]
            w = (vx - V) * sin_t - vy * cos_t        # (v - V x) . k_perp, < 0 when approaching
            if -w > w_max:
                cnt[C_VIOL_OBJ] += 1
            if uniform(rs) * w_max < -w:
                cnt[C_COLL_OBJ] += 1
                f = (1.0 + alpha) * w / (1.0 + eps2 * sin_t * sin_t)
                V_after = V + eps2 * sin_t * f
                vx -= sin_t * f
                vy += cos_t * f
                if t >= t_start and t <= t_end:
                    log[n_log, 0] = t
                    log[n_log, 1] = V
                    log[n_log, 2] = V_after
                    log[n_log, 3] = sin_t
                    log[n_log, 4] = -cos_t
                    n_log += 1
                sc[S_V] = V_after
                refresh_bounds(sc, par, t)
            _put(gas, j, vx, vy, w_now, sc)
        candidates += 1
        if candidates % RESUM_EVERY == 0 or gamma * (t - sc[S_T_REF]) > par[P_REBASE]:
            resum(gas, sc, par, t)
            cnt[C_REBASES] += 1
        if candidates % REFRESH_EVERY == 0:
            refresh_bounds(sc, par, t)
        r_total = rate_dd * sc[S_G_MAX] + rate_obj * sc[S_W_MAX]
        sc[S_T_NEXT] = t + exponential(rs) / r_total


@njit(cache=True)
def synchronise(gas, sc, par, rs):
    """Advance every disk to the current time with the exact OU transition (consumes RNG)."""
    gamma = par[P_GAMMA]
    if gamma == 0.0:
        return
    t = sc[S_TIME]
    w_now = math.exp(gamma * (t - sc[S_T_REF]))
    for i in range(gas.shape[0]):
        vx, vy = _touch(gas, i, w_now, par[P_TB_M], rs, sc)
        _put(gas, i, vx, vy, w_now, sc)


def new_arrays(n: int):
    """Zeroed ``sc``, ``cnt`` and ``par`` arrays (numpy) of the slot layouts above."""
    return np.zeros(N_SC), np.zeros(N_CNT, dtype=np.int64), np.zeros(N_PAR)
