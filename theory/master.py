"""Exact master equation of the object (eqs. "boleq", "trate") with a Maxwellian gas; engine ``master``.

With the gas fixed at a Maxwellian of temperature T_g and zero drift (the Markov limit,
regime iii), a collision on the element theta changes V by a(theta) g, where g < 0 is the
normal relative velocity, g | V' ~ N(-V' sin theta, T_g/m), a = (1+alpha) eps^2 sin/(1+eps^2 sin^2).
Hence (eq. "trate", generalising eqs. tr-rate, gm, gm1, gm2 to any body)

    W(V|V') = n C~ sum_theta F(theta) (1/|a|) (-g) phi(g; -V' sin, T_g/m) Theta(-g),  g = (V-V')/a.

The stationary P(V) of eq. "boleq" is solved by finite volumes on a uniform V grid: the rate
from cell j (at its centre V'_j) into cell i is the exact integral of W over cell i, a closed
form in erfc and exp (kicks smaller than a cell stay in their cell, so grazing elements are
handled exactly). The generator conserves probability; its null vector is P. The
discretisation error is O(h^2); two nested grids and Richardson extrapolation give <V>, T_r,
xi, omega_c to O(h^4), and a third grid estimates the remaining error.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numba import njit

from granratchet_md.results import Histogram, RunResult, TransitionRates, empty_summary
from granratchet_md.timescales import disk_collision_frequency, timescales

from .collision_integrals import CollisionModel, half_moments
from .gas import stationary_temperature

SQRT2 = math.sqrt(2.0)
SQRT2PI = math.sqrt(2.0 * math.pi)


def transition_rate(model: CollisionModel, T_g: float, V, V_prime) -> np.ndarray:
    """Pointwise W(V|V') (1/(time velocity)) of eq. "trate", Maxwellian gas at rest at T_g."""
    V, Vp = np.broadcast_arrays(np.asarray(V, float), np.asarray(V_prime, float))
    sigma = math.sqrt(T_g / model.m)
    a = model.object_kick
    keep = np.abs(a) > 1e-14
    a, s, w = a[keep], model.sin[keep], model.weight[keep]
    g = (V[..., None] - Vp[..., None]) / a
    mu = -Vp[..., None] * s
    dens = np.exp(-0.5 * ((g - mu) / sigma) ** 2) / (sigma * SQRT2PI)
    out = np.where(g < 0.0, -g * dens / np.abs(a), 0.0)
    return model.density * model.perimeter * np.sum(w * out, axis=-1)


@njit(cache=True)
def _antiderivative(g, mu, sigma):
    """G(g) with dG/dg = (-g) phi(g; mu, sigma)."""
    t = (g - mu) / sigma
    return sigma * math.exp(-0.5 * t * t) / SQRT2PI - mu * 0.5 * math.erfc(-t / SQRT2)


@njit(cache=True)
def _cell_rates(edges, kick, sin, weight, sigma, prefactor):
    """Q[i, j]: rate (1/time) of jumps from the centre of cell j into cell i (i may equal j).

    Only edges where the relative velocity g = (V - V'_j)/a lies in [mu - 12 sigma, 0] are
    evaluated: outside, G(g) is constant to 1e-30 and the cells receive nothing.
    """
    n = edges.size - 1
    Q = np.zeros((n, n))
    for k in range(kick.size):
        a = kick[k]
        if abs(a) < 1e-14 or weight[k] == 0.0:
            continue
        wk = prefactor * weight[k]
        for j in range(n):
            Vp = 0.5 * (edges[j] + edges[j + 1])
            mu = -Vp * sin[k]
            g_lo = mu - 12.0 * sigma
            g_hi = min(mu + 12.0 * sigma, 0.0)
            if g_hi <= g_lo:
                continue
            V_a, V_b = Vp + a * g_lo, Vp + a * g_hi
            i0 = max(np.searchsorted(edges, min(V_a, V_b)) - 1, 0)
            i1 = min(np.searchsorted(edges, max(V_a, V_b)) + 1, n)
            G_prev = _antiderivative(min((edges[i0] - Vp) / a, 0.0), mu, sigma)
            for i in range(i0, i1):
                G_next = _antiderivative(min((edges[i + 1] - Vp) / a, 0.0), mu, sigma)
                Q[i, j] += wk * abs(G_next - G_prev)
                G_prev = G_next
    return Q


def cell_rates(model: CollisionModel, T_g: float, edges) -> np.ndarray:
    """Cell-integrated transition rates Q[i, j] (from cell j to cell i) on ``edges``."""
    return _cell_rates(np.asarray(edges, float), model.object_kick, model.sin, model.weight,
                       math.sqrt(T_g / model.m), model.density * model.perimeter)


def escape_rate(model: CollisionModel, T_g: float, V) -> np.ndarray:
    """omega(V) = int W(V'|V) dV': collision frequency of an object at velocity V (eq. "coll")."""
    mu = -np.asarray(V, float)[:, None] * model.sin[None, :]
    H0 = half_moments(mu, math.sqrt(T_g / model.m), 0)[..., 0]
    return model.density * model.perimeter * np.sum(model.weight * H0, axis=1)


def stationary_cells(model: CollisionModel, T_g: float, edges):
    """Stationary cell probabilities p (sum 1) of the discretised eq. "boleq", and Q."""
    Q = cell_rates(model, T_g, edges)
    L = Q - np.diag(Q.sum(axis=0))
    L[-1, :] = 1.0
    rhs = np.zeros(len(L))
    rhs[-1] = 1.0
    return np.linalg.solve(L, rhs), Q


def _observables(model, T_g, edges, p):
    c = 0.5 * (edges[1:] + edges[:-1])
    mean = float(np.sum(c * p))
    d = c - mean
    T_r = model.M * float(np.sum(d * d * p))
    return np.array([mean, T_r, float(np.sum(d ** 3 * p)), float(np.sum(escape_rate(model, T_g, c) * p))])


def _richardson(model, T_g, lo, hi, n_cells):
    levels, grids = [], []
    for k in (1, 2, 4):
        edges = np.linspace(lo, hi, k * n_cells + 1)
        p, Q = stationary_cells(model, T_g, edges)
        levels.append(_observables(model, T_g, edges, p))
        grids.append((edges, p, Q))
    r1 = (4.0 * levels[1] - levels[0]) / 3.0
    r2 = (4.0 * levels[2] - levels[1]) / 3.0
    return r2, np.abs(r2 - r1) / 15.0 + 1e-15 * np.abs(r2), grids[-1], np.array(levels)


def solve(model: CollisionModel, T_g: float, *, tol: float = 1e-5, n_cells: int = 48,
          width: float = 10.0, max_cells: int = 1024) -> dict:
    """Stationary P(V) of the master equation, extrapolated to zero cell size.

    A coarse pass fixes the window <V> +- ``width`` std. Grids of n, 2n and 4n cells give two
    O(h^4) Richardson extrapolations, from (n, 2n) and (2n, 4n); the latter is returned and
    their difference (/15) is the error estimate. n doubles until the estimated errors of
    <V>/V_th and eta are below ``tol``. Returns ``mean_V``, ``T_r``, ``xi``, ``omega_c``
    (each with ``*_err``), ``eta``, ``edges``/``p``/``Q`` of the finest grid, ``tail_mass``.
    """
    scale = math.sqrt(T_g / model.M)
    lo, hi = -12.0 * scale, 12.0 * scale
    for _ in range(2):                                  # locate the window
        edges = np.linspace(lo, hi, n_cells + 1)
        p, _ = stationary_cells(model, T_g, edges)
        mean, T_r = _observables(model, T_g, edges, p)[:2]
        std = math.sqrt(T_r / model.M)
        lo, hi = mean - width * std, mean + width * std
    while True:
        value, err, (edges, p, Q), levels = _richardson(model, T_g, lo, hi, n_cells)
        V_th = math.sqrt(2.0 * value[1] / model.M)
        converged = err[0] / V_th < tol and err[1] / T_g < tol
        if converged or 8 * n_cells > max_cells:
            break
        n_cells *= 2
    names = ("mean_V", "T_r", "xi", "omega_c")
    out = {n: float(v) for n, v in zip(names, value)}
    out.update({n + "_err": float(e) for n, e in zip(names, err)})
    out["eta"] = out["T_r"] / T_g
    out["eta_err"] = out["T_r_err"] / T_g
    out.update(edges=edges, p=p, Q=Q, tail_mass=float(p[0] + p[-1]), levels=levels,
               converged=bool(converged))
    return out


def run(spec, *, seed=None, progress=None, checkpoint=None) -> RunResult:
    """Engine ``master``: exact stationary state of the object in the Markov limit (regime iii).

    The gas is Maxwellian at the stationary T_g of :func:`theory.gas.stationary_temperature`,
    at rest. Errors are null (a deterministic solution); the discretisation error estimates
    are in ``diagnostics``.
    """
    start = time.perf_counter()
    T_g = stationary_temperature(spec)
    model = CollisionModel.from_spec(spec, n_theta=16)
    sol = solve(model, T_g)
    edges, p, Q = sol["edges"], sol["p"], sol["Q"]
    h = np.diff(edges)
    ts = timescales(spec, T_g=T_g, T_r=sol["T_r"])
    summary = empty_summary("master", spec)
    summary.update(mean_V=sol["mean_V"], T_r=sol["T_r"], xi=sol["xi"], T_g=T_g, mean_vx=0.0,
                   mean_vy=0.0, eta=sol["eta"], collision_rate=sol["omega_c"],
                   disk_collision_rate=disk_collision_frequency(spec, T_g), tau_dd=ts.tau_dd,
                   tau_b=ts.tau_b, tau_rd0=ts.tau_rd0, tau_dr0=ts.tau_dr0, regime=ts.regime,
                   wall_seconds=time.perf_counter() - start)
    diagnostics = {k: sol[k] for k in ("mean_V_err", "T_r_err", "xi_err", "omega_c_err", "eta_err",
                                       "tail_mass", "converged")}
    V_th = math.sqrt(2.0 * sol["T_r"] / model.M)
    diagnostics.update(mean_V_over_V_th=sol["mean_V"] / V_th, n_cells=len(p))
    return RunResult("master", spec, None, summary, p_V=Histogram(edges, p / h),
                     W=TransitionRates(edges, edges, (Q / h[:, None]).T), diagnostics=diagnostics)
