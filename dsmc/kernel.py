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

Why exact rather than splitting: the exact scheme has no step to choose and no bias to prove in
any regime. A Strang-split bath (below) was measured against it: with alpha_dd = 0.7 and tau_b =
137.5 its bias in T_g is -2.2%, -0.56%, -0.15% at h = 2.5, 1.3, 0.6 tau_dd(T_g), so a safe step
h <= tau_dd/2 costs about 5 normal pairs per collision in its sweeps against 8 per collision
here (two per candidate at 25% acceptance); with ziggurat normals the exact bath runs at ~0.7x
the split one (benchmarks/dsmc_throughput.py), and the lazy update costs nothing with the bath
off and touches only the disks a candidate looks at.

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

Optional split bath (``[dsmc] bath_step = h``, off by default): the lazy OU is switched off and
every disk gets the exact OU(h) at the times (k + 1/2) h (Strang splitting C(h/2) OU(h) C(h/2));
a sample falling on a kick takes the mean of the values before and after it. The bias is O(h^2)
and measured against the exact default in ``tests/test_dsmc_splitting.py``; it trades N normal
pairs per step for two per candidate.

Cost: a disk-disk candidate costs one exponential (its time), two uniforms and, with the bath
on, two normal pairs and two square roots for the OU updates; the acceptance is
<|g|>/g_max = sqrt(pi/2)/k = 25%. What keeps a candidate at ~37 ns with the bath (6.8 M
collisions/s): ziggurat deviates (:mod:`granratchet_md.rng`; a logarithm per candidate time
alone cost 1.2x), the OU weight W(t) carried from candidate to candidate by a cubic Taylor
factor instead of an exponential, 1/R kept with the majorants, and the pairs of the next
PREFETCH_DEPTH candidates drawn ahead so their rows are prefetched (at N = 1e6 the gas is
24 MB: 2.8 -> 5.1 M collisions/s).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from granratchet_md.geometry import sample_surface
from granratchet_md.prefetch import prefetch_row
from granratchet_md.rng import exponential, next_uint64, normal, normal_pair, uniform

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
P_KICK_H = 14      # split bath: OU(h) kick of every disk at (k + 1/2) h (0: exact lazy bath)
P_KICK_A = 15      # split bath: exp(-Gamma h)
P_KICK_S = 16      # split bath: sqrt(T_b/m (1 - exp(-2 Gamma h)))
N_PAR = 17

# ------------------------------------------------------------------ scalar state slots (sc)
#: version of the state layout below, stored with every checkpoint (another layout is refused):
#: 2 = 1 / W carried in the state (S_INV_W)
STATE_LAYOUT = 2
S_TIME = 0         # current time (all events before it are done)
S_T_NEXT = 1       # time of the next candidate (drawn, not yet processed)
S_V = 2            # object velocity V
S_V_START = 3      # V at t_start (NaN until then)
S_G_MAX = 4        # disk-disk majorant of |g|
S_W_MAX = 5        # object majorant of the approach speed
S_T_REF = 6        # reference time of the OU weights w_i
S_S1X = 7          # sum_i w_i v_x,i   (gas sums of the lazy state, see the module docstring)
S_S1Y = 8          # sum_i w_i v_y,i
S_S2 = 9           # sum_i w_i^2 |v_i|^2
S_S0 = 10          # sum_i w_i^2
S_W_NOW = 11       # the weight W = exp(Gamma (t_w - t_ref)) of the last candidate ...
S_T_W = 12         # ... at time t_w (exact bath: W is carried from candidate to candidate)
S_INV_W = 13       # 1 / W, carried alongside (part of the state: recomputing it at a chunk
                   # boundary would change the trajectory by round-off)
N_SC = 14

# ------------------------------------------------------------------ counters (cnt)
C_CAND_DD = 0      # disk-disk candidates
C_COLL_DD = 1      # accepted disk-disk collisions
C_CAND_OBJ = 2     # object candidates
C_COLL_OBJ = 3     # object-disk collisions
C_VIOL_DD = 4      # disk-disk candidates above g_max
C_VIOL_OBJ = 5     # object candidates above w_max
C_SAMPLE = 6       # index k of the next sample (time t_start + k dt)
C_REBASES = 7      # recomputations of the gas sums
C_KICK = 8         # index k of the next split-bath kick (time (k + 1/2) h)
C_RING_HEAD = 9    # the pairs of the next PREFETCH_DEPTH disk-disk candidates are drawn early,
C_RING = 10        # so their rows can be prefetched: a ring of (i, j) from C_RING (-1: not drawn)
PREFETCH_DEPTH = 4
#: prefetch only from this many disks on (24 B each: below, the gas sits in the L1/L2 cache and
#: the prefetches only cost instructions, -8% at N = 2000; +20% at N = 1e5, measured)
PREFETCH_MIN_DISKS = 8192
N_CNT = C_RING + 2 * PREFETCH_DEPTH

REFRESH_EVERY = 16          # candidates between refreshes of the majorants
#: below this Gamma dt the weight is carried by the cubic Taylor factor (error x^4/24 < 1e-17)
TAYLOR_MAX = 1e-4
RESUM_EVERY = 1 << 24       # candidates between exact recomputations of the gas sums


@njit(cache=True, inline="always")
def _expected(s1x, s1y, s2, s0, t, t_ref, gamma, tb_m, n):
    """E[sum v_x], E[sum v_y], E[sum |v|^2] at time t from the lazy sums."""
    if gamma == 0.0:
        return s1x, s1y, s2
    inv_w = math.exp(-gamma * (t - t_ref))
    inv_w2 = inv_w * inv_w
    return s1x * inv_w, s1y * inv_w, s2 * inv_w2 + 2.0 * tb_m * (n - s0 * inv_w2)


@njit(cache=True, inline="always")
def _bounds(s1x, s1y, s2, s0, t, t_ref, V, gamma, tb_m, n, k):
    """(g_max, w_max) from the current estimate of T_g (kinetic energy about the mean)."""
    sx, sy, sv2 = _expected(s1x, s1y, s2, s0, t, t_ref, gamma, tb_m, n)
    ux, uy = sx / n, sy / n
    t_m = max(0.5 * (sv2 / n - ux * ux - uy * uy), 1e-300)   # T_est / m
    du = ux - V
    return k * math.sqrt(2.0 * t_m), k * math.sqrt(t_m) + math.sqrt(du * du + uy * uy)


@njit(cache=True, _nrt=False)
def expected_sums(sc, par, t):
    """E[sum v_x], E[sum v_y], E[sum |v|^2] at time t given the lazy state."""
    return _expected(sc[S_S1X], sc[S_S1Y], sc[S_S2], sc[S_S0], t, sc[S_T_REF], par[P_GAMMA],
                     par[P_TB_M], par[P_N])


@njit(cache=True, _nrt=False)
def refresh_bounds(sc, par, t):
    """Set g_max and w_max from the current estimate of T_g."""
    sc[S_G_MAX], sc[S_W_MAX] = _bounds(sc[S_S1X], sc[S_S1Y], sc[S_S2], sc[S_S0], t, sc[S_T_REF],
                                       sc[S_V], par[P_GAMMA], par[P_TB_M], par[P_N], par[P_K])


@njit(cache=True, _nrt=False)
def resum(gas, sc, par, t):
    """Move the OU reference time to t (W(t) = 1) and recompute the gas sums exactly (O(N), no RNG)."""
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
    sc[S_W_NOW], sc[S_T_W], sc[S_INV_W] = 1.0, t, 1.0


@njit(cache=True, inline="always")
def _ou(vx, vy, a, tb_m, rs):
    """Exact OU transition (eq. "bath") over a time with decay a = exp(-Gamma dt) = w / W."""
    s = math.sqrt(tb_m * (1.0 - a * a))
    z1, z2 = normal_pair(rs)
    return a * vx + s * z1, a * vy + s * z2


@njit(cache=True, inline="always")
def _pair(rs, n):
    """Two distinct uniform indices in [0, n) from one 64-bit draw (multiply-shift)."""
    r = next_uint64(rs)
    i = np.int64(((r >> np.uint64(32)) * np.uint64(n)) >> np.uint64(32))
    j = np.int64(((r & np.uint64(0xFFFFFFFF)) * np.uint64(n - 1)) >> np.uint64(32))
    if j >= i:
        j += 1
    return i, j


@njit(cache=True, _nrt=False)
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
    nf = float(n)
    gamma, tb_m, k_major = par[P_GAMMA], par[P_TB_M], par[P_K]
    half_1pa = 0.5 * (1.0 + par[P_ALPHA_DD])
    eps2 = par[P_EPS2]
    rate_dd, rate_obj = par[P_RATE_DD], par[P_RATE_OBJ]
    t_start, t_end, dt_sample = par[P_T_START], par[P_T_END], par[P_DT_SAMPLE]
    n_intervals = int(par[P_N_INTERVALS])
    bath = gamma > 0.0
    # hot state in locals, written back at the end
    t_next, V, g_max, w_max, t_ref = sc[S_T_NEXT], sc[S_V], sc[S_G_MAX], sc[S_W_MAX], sc[S_T_REF]
    s1x, s1y, s2, s0 = sc[S_S1X], sc[S_S1Y], sc[S_S2], sc[S_S0]
    cand_dd, coll_dd, cand_obj, coll_obj = cnt[C_CAND_DD], cnt[C_COLL_DD], cnt[C_CAND_OBJ], cnt[C_COLL_OBJ]
    viol_dd, viol_obj, k_sample = cnt[C_VIOL_DD], cnt[C_VIOL_OBJ], cnt[C_SAMPLE]
    kick_h, kick_a, kick_s = par[P_KICK_H], par[P_KICK_A], par[P_KICK_S]
    t_kick = (cnt[C_KICK] + 0.5) * kick_h if kick_h > 0.0 else math.inf
    w_now, t_w, inv_w = sc[S_W_NOW], sc[S_T_W], sc[S_INV_W]
    inv_rate = 1.0 / (rate_dd * g_max + rate_obj * w_max)   # 1 / R, the candidate rate
    if cnt[C_RING] < 0:
        for k in range(PREFETCH_DEPTH):
            cnt[C_RING + 2 * k], cnt[C_RING + 2 * k + 1] = _pair(rs, n)
    ring_head = cnt[C_RING_HEAD]
    prefetch = n >= PREFETCH_MIN_DISKS
    t = sc[S_TIME]
    n_log = 0
    n_samples = 0
    done = False
    t_sample = t_start + k_sample * dt_sample if k_sample < n_intervals else t_end
    while True:
        if k_sample <= n_intervals and t_sample <= t_next and t_sample <= t_target and t_sample < t_kick:
            if n_samples == samples.shape[0]:
                break
            if k_sample == 0:
                sc[S_V_START] = V
            sx, sy, sv2 = _expected(s1x, s1y, s2, s0, t_sample, t_ref, gamma, tb_m, nf)
            samples[n_samples, 0] = t_sample
            samples[n_samples, 1] = sx
            samples[n_samples, 2] = sy
            samples[n_samples, 3] = sv2
            samples[n_samples, 4] = coll_dd
            n_samples += 1
            k_sample += 1
            t_sample = t_start + k_sample * dt_sample if k_sample < n_intervals else t_end
            continue
        if t_kick <= t_next and t_kick <= t_target:
            # split bath (Strang: C(h/2) OU(h) C(h/2) per step): exact OU(h) for every disk.
            # A sample at the kick time takes the mean of the values just before and after it
            # (T_g jumps there), so grids commensurate with h stay symmetric.
            tie = k_sample <= n_intervals and t_sample == t_kick
            if tie and n_samples == samples.shape[0]:
                break
            t = t_kick
            sx0, sy0, sv20 = s1x, s1y, s2
            s1x = s1y = s2 = 0.0                     # weights are all 1: the sums are plain
            for i in range(n):
                vx = kick_a * gas[i, 0] + kick_s * normal(rs)
                vy = kick_a * gas[i, 1] + kick_s * normal(rs)
                gas[i, 0] = vx
                gas[i, 1] = vy
                s1x += vx
                s1y += vy
                s2 += vx * vx + vy * vy
            g_max, w_max = _bounds(s1x, s1y, s2, s0, t, t_ref, V, gamma, tb_m, nf, k_major)
            inv_rate = 1.0 / (rate_dd * g_max + rate_obj * w_max)
            t_next = t + exponential(rs) * inv_rate
            if tie:
                if k_sample == 0:
                    sc[S_V_START] = V
                samples[n_samples, 0] = t
                samples[n_samples, 1] = 0.5 * (sx0 + s1x)
                samples[n_samples, 2] = 0.5 * (sy0 + s1y)
                samples[n_samples, 3] = 0.5 * (sv20 + s2)
                samples[n_samples, 4] = coll_dd
                n_samples += 1
                k_sample += 1
                t_sample = t_start + k_sample * dt_sample if k_sample < n_intervals else t_end
            cnt[C_KICK] += 1
            t_kick = (cnt[C_KICK] + 0.5) * kick_h
            continue
        if t_next > t_target:
            t = t_target
            done = True
            break
        if n_log == log.shape[0]:
            break
        t = t_next
        if bath:
            # W(t) = W(t_w) exp(Gamma (t - t_w)); candidates are dense, so the factor is
            # nearly always a cubic Taylor polynomial (exact to round-off) instead of exp
            x = gamma * (t - t_w)
            if x < TAYLOR_MAX:
                w_now *= 1.0 + x * (1.0 + x * (0.5 + x * (1.0 / 6.0)))
                inv_w *= 1.0 - x * (1.0 - x * (0.5 - x * (1.0 / 6.0)))
            else:
                w_now = math.exp(gamma * (t - t_ref))
                inv_w = 1.0 / w_now
            t_w = t
        r_dd = rate_dd * g_max
        if rate_obj == 0.0 or uniform(rs) * (r_dd + rate_obj * w_max) < r_dd:
            # ------------------------------------------------ disk-disk candidate, eq. "rulesdd"
            cand_dd += 1
            slot = C_RING + 2 * ring_head
            i, j = cnt[slot], cnt[slot + 1]
            next_i, next_j = _pair(rs, n)
            cnt[slot], cnt[slot + 1] = next_i, next_j
            if prefetch:
                prefetch_row(gas, next_i)
                prefetch_row(gas, next_j)
            ring_head = (ring_head + 1) % PREFETCH_DEPTH
            vix, viy, wi = gas[i, 0], gas[i, 1], gas[i, 2]
            vjx, vjy, wj = gas[j, 0], gas[j, 1], gas[j, 2]
            u = uniform(rs) * g_max
            if bath:
                s1x -= wi * vix + wj * vjx
                s1y -= wi * viy + wj * vjy
                s2 -= wi * wi * (vix * vix + viy * viy) + wj * wj * (vjx * vjx + vjy * vjy)
                s0 -= wi * wi + wj * wj
                vix, viy = _ou(vix, viy, wi * inv_w, tb_m, rs)
                vjx, vjy = _ou(vjx, vjy, wj * inv_w, tb_m, rs)
            gx, gy = vix - vjx, viy - vjy
            g2 = gx * gx + gy * gy
            if g2 > g_max * g_max:
                viol_dd += 1
            if u * u < g2:
                coll_dd += 1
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
            if bath:
                gas[i, 0], gas[i, 1], gas[i, 2] = vix, viy, w_now
                gas[j, 0], gas[j, 1], gas[j, 2] = vjx, vjy, w_now
                s1x += w_now * (vix + vjx)
                s1y += w_now * (viy + vjy)
                s2 += w_now * w_now * (vix * vix + viy * viy + vjx * vjx + vjy * vjy)
                s0 += 2.0 * w_now * w_now
        else:
            # ------------------------------------------------ object candidate, eq. "rules"
            cand_obj += 1
            j = np.int64(uniform(rs) * n)
            theta, alpha = sample_surface(table, uniform(rs), uniform(rs))
            sin_t, cos_t = math.sin(theta), math.cos(theta)
            vx, vy, wj = gas[j, 0], gas[j, 1], gas[j, 2]
            u = uniform(rs) * w_max
            s1x -= wj * vx
            s1y -= wj * vy
            s2 -= wj * wj * (vx * vx + vy * vy)
            s0 -= wj * wj
            if bath:
                vx, vy = _ou(vx, vy, wj * inv_w, tb_m, rs)
            w = (vx - V) * sin_t - vy * cos_t        # (v - V x) . k_perp, < 0 when approaching
            if -w > w_max:
                viol_obj += 1
            if u < -w:
                coll_obj += 1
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
                V = V_after
                g_max, w_max = _bounds(s1x + w_now * vx, s1y + w_now * vy,
                                       s2 + w_now * w_now * (vx * vx + vy * vy), s0 + w_now * w_now,
                                       t, t_ref, V, gamma, tb_m, nf, k_major)
                inv_rate = 1.0 / (rate_dd * g_max + rate_obj * w_max)
            gas[j, 0], gas[j, 1], gas[j, 2] = vx, vy, w_now
            s1x += w_now * vx
            s1y += w_now * vy
            s2 += w_now * w_now * (vx * vx + vy * vy)
            s0 += w_now * w_now
        candidates = cand_dd + cand_obj
        if candidates % RESUM_EVERY == 0 or gamma * (t - t_ref) > par[P_REBASE]:
            sc[S_S1X], sc[S_S1Y], sc[S_S2], sc[S_S0], sc[S_T_REF] = s1x, s1y, s2, s0, t_ref
            resum(gas, sc, par, t)
            s1x, s1y, s2, s0, t_ref = sc[S_S1X], sc[S_S1Y], sc[S_S2], sc[S_S0], sc[S_T_REF]
            w_now, t_w = sc[S_W_NOW], sc[S_T_W]
            inv_w = 1.0
            cnt[C_REBASES] += 1
        if candidates % REFRESH_EVERY == 0:
            g_max, w_max = _bounds(s1x, s1y, s2, s0, t, t_ref, V, gamma, tb_m, nf, k_major)
            inv_rate = 1.0 / (rate_dd * g_max + rate_obj * w_max)
        t_next = t + exponential(rs) * inv_rate
    sc[S_TIME], sc[S_T_NEXT], sc[S_V], sc[S_G_MAX], sc[S_W_MAX] = t, t_next, V, g_max, w_max
    sc[S_T_REF], sc[S_S1X], sc[S_S1Y], sc[S_S2], sc[S_S0] = t_ref, s1x, s1y, s2, s0
    sc[S_W_NOW], sc[S_T_W], sc[S_INV_W] = w_now, t_w, inv_w
    cnt[C_RING_HEAD] = ring_head
    cnt[C_CAND_DD], cnt[C_COLL_DD], cnt[C_CAND_OBJ], cnt[C_COLL_OBJ] = cand_dd, coll_dd, cand_obj, coll_obj
    cnt[C_VIOL_DD], cnt[C_VIOL_OBJ], cnt[C_SAMPLE] = viol_dd, viol_obj, k_sample
    return n_log, n_samples, done


@njit(cache=True, _nrt=False)
def synchronise(gas, sc, par, rs):
    """Advance every disk to the current time with the exact OU transition (consumes RNG)."""
    gamma = par[P_GAMMA]
    if gamma == 0.0:
        return
    t = sc[S_TIME]
    w_now = math.exp(gamma * (t - sc[S_T_REF]))
    for i in range(gas.shape[0]):
        if gas[i, 2] != w_now:
            gas[i, 0], gas[i, 1] = _ou(gas[i, 0], gas[i, 1], gas[i, 2] / w_now, par[P_TB_M], rs)
            gas[i, 2] = w_now
    resum(gas, sc, par, sc[S_T_REF])


@njit(cache=True, _nrt=False)
def fill_maxwellian(gas, rs, scale):
    """Disk rows with Gaussian velocities of standard deviation ``scale`` per component, w = 1."""
    for i in range(gas.shape[0]):
        z1, z2 = normal_pair(rs)
        gas[i, 0] = scale * z1
        gas[i, 1] = scale * z2
        gas[i, 2] = 1.0


def new_arrays():
    """Zeroed ``sc``, ``cnt`` and ``par`` arrays (numpy) of the slot layouts above."""
    return np.zeros(N_SC), np.zeros(N_CNT, dtype=np.int64), np.zeros(N_PAR)
