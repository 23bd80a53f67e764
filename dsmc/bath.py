"""The lazy exact Ornstein-Uhlenbeck bath of the DSMC gas (eq. "bath"): weights, gas sums,
synchronisation.

Every disk row holds its velocity at the time it was last touched and
``w_i = exp(Gamma (t_i - t_ref))``; a disk touched at time t is first advanced with the exact OU
transition ``v <- a v + sqrt(T_b/m (1 - a^2)) zeta``, ``a = w_i / W(t)`` (:func:`ou`). The gas
sums ``S1 = sum w_i v_i``, ``S2 = sum w_i^2 |v_i|^2``, ``S0 = sum w_i^2`` give the conditional
expectations of the gas's moments in O(1) (:func:`expected`) and the variance of the undrawn
noise (:func:`unsampled_variance`); :func:`rebase` moves the reference time and recomputes them
exactly.
"""

from __future__ import annotations

import math

from numba import njit

from granratchet_md.rng import normal_pair

from .layout import P_GAMMA, P_TB_M, S_INV_W, S_S0, S_S1X, S_S1Y, S_S2, S_T_REF, S_T_W, S_TIME, S_W_NOW

#: below this Gamma dt the weight is carried by the cubic Taylor factor (error x^4/24 < 1e-17)
TAYLOR_MAX = 1e-4


@njit(cache=True, inline="always")
def expected(sums, t, t_ref, gamma, tb_m, n):
    """E[sum v_x], E[sum v_y], E[sum |v|^2] at time t from the lazy sums (:class:`layout.Sums`)."""
    if gamma == 0.0:
        return sums.s1x, sums.s1y, sums.s2
    inv_w = math.exp(-gamma * (t - t_ref))
    inv_w2 = inv_w * inv_w
    return sums.s1x * inv_w, sums.s1y * inv_w, sums.s2 * inv_w2 + 2.0 * tb_m * (n - sums.s0 * inv_w2)


@njit(cache=True, inline="always")
def unsampled_variance(s0, t, t_ref, gamma, tb_m, n):
    """Var(sum v_x(t)) given the lazy state: T_b/m (N - S0 / W^2), the OU noise of every disk
    since it was last touched (0 without the exact bath)."""
    if gamma == 0.0:
        return 0.0
    inv_w = math.exp(-gamma * (t - t_ref))
    return tb_m * (n - s0 * inv_w * inv_w)


@njit(cache=True, _nrt=False)
def rebase(gas, sc, par, t):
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
def ou(vx, vy, a, tb_m, rs):
    """Exact OU transition (eq. "bath") over a time with decay a = exp(-Gamma dt) = w / W.

    The carried W and 1/W drift apart by round-off (~1e-13 between rebases), so a disk touched
    twice within that much Gamma dt has w / W just above 1: such an ``a`` is the identity."""
    a = min(a, 1.0)
    s = math.sqrt(tb_m * (1.0 - a * a))
    z1, z2 = normal_pair(rs)
    return a * vx + s * z1, a * vy + s * z2


@njit(cache=True, _nrt=False, inline="always")
def carried_weight(gamma, t, t_w, t_ref, w_now, inv_w):
    """(W, 1/W) at time t from their values at t_w: W(t) = W(t_w) exp(Gamma (t - t_w)).
    Candidates are dense, so the factor is nearly always a cubic Taylor polynomial (exact to
    round-off) instead of an exponential."""
    x = gamma * (t - t_w)
    if x < TAYLOR_MAX:
        return (w_now * (1.0 + x * (1.0 + x * (0.5 + x * (1.0 / 6.0)))),
                inv_w * (1.0 - x * (1.0 - x * (0.5 - x * (1.0 / 6.0)))))
    w = math.exp(gamma * (t - t_ref))
    return w, 1.0 / w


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
            gas[i, 0], gas[i, 1] = ou(gas[i, 0], gas[i, 1], gas[i, 2] / w_now, par[P_TB_M], rs)
            gas[i, 2] = w_now
    rebase(gas, sc, par, sc[S_T_REF])


@njit(cache=True, _nrt=False)
def fill_maxwellian(gas, rs, scale):
    """Disk rows with Gaussian velocities of standard deviation ``scale`` per component, w = 1."""
    for i in range(gas.shape[0]):
        z1, z2 = normal_pair(rs)
        gas[i, 0] = scale * z1
        gas[i, 1] = scale * z2
        gas[i, 2] = 1.0
