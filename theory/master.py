"""Exact master equation of the object (eqs. "boleq", "trate") with a Maxwellian gas; engine ``master``.

With the gas fixed at a Maxwellian of temperature T_g and zero drift (the Markov limit,
regime iii), a collision on the element theta changes V by a(theta) g, where g < 0 is the
normal relative velocity, g | V' ~ N(-V' sin theta, T_g/m), a = (1+alpha) eps^2 sin/(1+eps^2 sin^2).
Hence (eq. "trate", generalising eqs. tr-rate, gm, gm1, gm2 to any body)

    W(V|V') = n C~ sum_theta F(theta) (1/|a|) (-g) phi(g; -V' sin, T_g/m) Theta(-g),  g = (V-V')/a.

The stationary P(V) of eq. "boleq" is solved on a uniform grid of V points c_k: a jump from
c_j lands at x with density W(x|c_j) and is shared linearly between the two grid points
around x ("cloud in cell"), using the exact mass and first moment of W between grid points
(closed forms in erfc and exp). The discrete drift is then exact for any kick size, including
grazing kicks smaller than a cell, and the error is O(h^2) with a clean expansion. The
generator conserves probability; its null vector is P (sparse LU). Three grids (n, 2n, 3n cells)
and Richardson extrapolation give <V>, T_r, xi, omega_c to O(h^4) with an error estimate.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numba import njit
from scipy import sparse
from scipy.sparse.linalg import spsolve
from scipy.special import erfc

from granratchet_md.observables import collision_cut, lattice_edges, velocity_lattice
from granratchet_md.results import Histogram, RunResult, TransitionRates, empty_summary, gas_at_rest
from granratchet_md.timescales import disk_collision_frequency, timescales

from .collision_integrals import CollisionModel
from .gas import gas_only_result, stationary_temperature

SQRT2 = math.sqrt(2.0)
SQRT2PI = math.sqrt(2.0 * math.pi)


def transition_rate(model: CollisionModel, T_g: float, V, V_prime) -> np.ndarray:
    """Pointwise W(V|V') (1/(time velocity)) of eq. "trate", Maxwellian gas at rest at T_g.

    Near V = V' the arcs' grazing elements (sin -> 0) make the theta integrand sharp: for
    |V - V'| ~ 0.05 sqrt(T_g/m), 24 nodes per arc piece are 6% off and 384 give 1e-9
    (``CollisionModel.from_body(..., n_theta=...)``). Moments and the cell rates of the
    master equation are insensitive to it.
    """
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
def _antiderivatives(g, mu, sigma):
    """(G, K) with dG/dg = (-g) phi(g; mu, sigma) and dK/dg = g (-g) phi(g; mu, sigma)."""
    t = (g - mu) / sigma
    pdf = math.exp(-0.5 * t * t) / SQRT2PI
    cdf = 0.5 * math.erfc(-t / SQRT2)
    return sigma * pdf - mu * cdf, (2.0 * mu * sigma + sigma * sigma * t) * pdf - (mu * mu + sigma * sigma) * cdf


@njit(cache=True, inline="always")
def _landing_range(Vp, a, s_k, sigma, centres, h):
    """(g_lo, g_hi, i0, i1) of a jump from V' with kick a and sin s_k: g = (x - V')/a in
    [mu - 9 sigma, min(mu + 9 sigma, 0)] (G, K constant to 1e-17 outside) lands between the
    grid points i0 ... i1 (i1 <= i0: nowhere)."""
    n = centres.size
    mu = -Vp * s_k
    g_lo = mu - 9.0 * sigma
    g_hi = min(mu + 9.0 * sigma, 0.0)
    if g_hi <= g_lo:
        return g_lo, g_hi, 0, -1
    x_a, x_b = Vp + a * g_lo, Vp + a * g_hi
    i0 = max(int(math.floor((min(x_a, x_b) - centres[0]) / h)) - 1, 0)
    i1 = min(int(math.ceil((max(x_a, x_b) - centres[0]) / h)) + 1, n - 1)
    return g_lo, g_hi, i0, i1


@njit(cache=True)
def _cell_rates(centres, kick, sin, weight, sigma, prefactor):
    """Rates (1/time) of jumps from grid point j to grid point i, as a CSC matrix
    (indptr, indices, data): column j holds the rows of one contiguous range that includes j.

    A jump from V'_j lands at x with density W(x|V'_j) (eq. "trate"); landing between the
    grid points c_k and c_{k+1} it is shared linearly between them (cloud in cell), using the
    exact mass and first moment of W over [c_k, c_{k+1}] (closed forms G, K). The discrete
    drift is then exact for any kick size (grazing kicks smaller than a cell included) and
    the second moment is off by O(h^2). The first sweep finds each column's row range, the
    second adds every node's jumps into it.
    """
    n = centres.size
    h = centres[1] - centres[0]
    first = np.arange(n)
    last = np.arange(n)
    for j in range(n):
        for k in range(kick.size):
            if abs(kick[k]) < 1e-14 or weight[k] == 0.0:
                continue
            _, _, i0, i1 = _landing_range(centres[j], kick[k], sin[k], sigma, centres, h)
            if i1 > i0:
                first[j] = min(first[j], i0)
                last[j] = max(last[j], i1)
    indptr = np.zeros(n + 1, np.int64)
    for j in range(n):
        indptr[j + 1] = indptr[j] + last[j] - first[j] + 1
    indices = np.empty(indptr[n], np.int64)
    data = np.zeros(indptr[n])
    for j in range(n):
        Vp, base = centres[j], indptr[j] - first[j]
        for i in range(first[j], last[j] + 1):
            indices[base + i] = i
        for k in range(kick.size):
            a = kick[k]
            if abs(a) < 1e-14 or weight[k] == 0.0:
                continue
            g_lo, g_hi, i0, i1 = _landing_range(Vp, a, sin[k], sigma, centres, h)
            if i1 <= i0:
                continue
            wk = prefactor * weight[k]
            sgn = 1.0 if a > 0.0 else -1.0
            mu = -Vp * sin[k]
            G1, K1 = _antiderivatives(min((centres[i0] - Vp) / a, 0.0), mu, sigma)
            for i in range(i0, i1):
                G2, K2 = _antiderivatives(min((centres[i + 1] - Vp) / a, 0.0), mu, sigma)
                mass = sgn * (G2 - G1)
                moment = sgn * ((Vp - centres[i]) * (G2 - G1) + a * (K2 - K1))
                data[base + i] += wk * (mass - moment / h)
                data[base + i + 1] += wk * moment / h
                G1, K1 = G2, K2
    return indptr, indices, data


def _merged_nodes(model: CollisionModel):
    """(kick, sin, weight) with the nodes of equal (sin, alpha) merged: with the gas at rest W
    depends on theta only through them (halves the work for bodies symmetric under y -> -y)."""
    key = np.round(np.column_stack([model.sin, model.alpha]), 12)
    uniq, inverse = np.unique(key, axis=0, return_inverse=True)
    weight = np.bincount(inverse.ravel(), weights=model.weight)
    e2 = model.eps2
    kick = (1.0 + uniq[:, 1]) * e2 * uniq[:, 0] / (1.0 + e2 * uniq[:, 0] ** 2)
    return kick, np.ascontiguousarray(uniq[:, 0]), weight


def cell_rates(model: CollisionModel, T_g: float, edges) -> sparse.csc_matrix:
    """Transition rates Q[i, j] (1/time) between the cells (centres) of a uniform grid, sparse."""
    edges = np.asarray(edges, float)
    centres = 0.5 * (edges[1:] + edges[:-1])
    kick, sin, weight = _merged_nodes(model)
    indptr, indices, data = _cell_rates(centres, kick, sin, weight, math.sqrt(T_g / model.m),
                                        model.density * model.perimeter)
    n = len(centres)
    return sparse.csc_matrix((data, indices, indptr), shape=(n, n))


def _flux_antiderivative(g, mu, sigma):
    """G(g) = int_-inf^g (-x) phi(x; mu, sigma) dx for arrays (the first of :func:`_antiderivatives`)."""
    t = (g - mu) / sigma
    return sigma * np.exp(-0.5 * t * t) / SQRT2PI - mu * 0.5 * erfc(-t / SQRT2)


def landing_rates(model: CollisionModel, T_g: float, V_prime, edges) -> np.ndarray:
    """Rates (1/time) of the jumps from each V' that land in each cell [edges[j], edges[j+1]]:
    eq. "trate" integrated over V in closed form (the antiderivative G of ``_cell_rates``), so
    exact for kicks of any size, the grazing ones far narrower than a cell included (where
    quadrature of :func:`transition_rate` over V misses them). Shape ``V_prime.shape + (cells,)``."""
    Vp = np.asarray(V_prime, float)[..., None, None]
    edges = np.asarray(edges, float)[:, None]
    kick, sin, weight = _merged_nodes(model)
    keep = np.abs(kick) > 1e-14
    kick, sin, weight = kick[keep], sin[keep], weight[keep]
    G = _flux_antiderivative(np.minimum((edges - Vp) / kick, 0.0), -Vp * sin, math.sqrt(T_g / model.m))
    mass = np.sign(kick) * np.diff(G, axis=-2)                 # (..., cells, nodes)
    return model.density * model.perimeter * np.sum(weight * mass, axis=-1)


def escape_rate(model: CollisionModel, T_g: float, V, cut: float = 0.0) -> np.ndarray:
    """omega(V) = int W(V'|V) dV' (1/time): collision frequency of an object at velocity V
    (eq. "coll"); with ``cut`` > 0 (velocity units) only the collisions whose approach speed -g
    exceeds it, ``n C~ sum F (G(-cut) - G(-inf))`` with G the antiderivative of (-g) phi(g)
    (the simulations' ``collision_rate`` counts those: :func:`granratchet_md.observables.collision_cut`)."""
    mu = -np.asarray(V, float)[:, None] * model.sin[None, :]
    G = _flux_antiderivative(-cut, mu, math.sqrt(T_g / model.m))
    return model.density * model.perimeter * np.sum(model.weight * G, axis=1)


def stationary_cells(model: CollisionModel, T_g: float, edges):
    """Stationary cell probabilities p (sum 1) of the discretised eq. "boleq", and Q.

    The generator L = Q - diag(sum_i Q[i, j]) conserves probability; p solves L p = 0 with
    equation k (the middle cell) replaced by p_k = 1, then normalised. L is Q's own CSC
    arrays (each column a contiguous row range holding its diagonal) with the diagonal and
    row k rewritten.
    """
    Q = cell_rates(model, T_g, edges)
    n = Q.shape[0]
    start, first = Q.indptr[:-1], Q.indices[Q.indptr[:-1]]
    diagonal = start + np.arange(n) - first
    data = Q.data.copy()
    data[diagonal] -= np.add.reduceat(Q.data, start)
    k = n // 2
    holds_k = (first <= k) & (Q.indices[Q.indptr[1:] - 1] >= k)
    data[(start + k - first)[holds_k]] = 0.0
    data[diagonal[k]] = 1.0
    rhs = np.zeros(n)
    rhs[k] = 1.0
    p = spsolve(sparse.csc_matrix((data, Q.indices, Q.indptr), shape=(n, n)), rhs)
    return p / p.sum(), Q


def _observables(model, T_g, edges, p, cut):
    c = 0.5 * (edges[1:] + edges[:-1])
    mean = float(np.sum(c * p))
    d = c - mean
    T_r = model.M * float(np.sum(d * d * p))
    return np.array([mean, T_r, float(np.sum(d ** 3 * p)), float(np.sum(escape_rate(model, T_g, c) * p)),
                     float(np.sum(escape_rate(model, T_g, c, cut) * p))])


LEVELS = (2, 4, 6)      #: grids of n, 2n, 3n cells (in units of n/2)


def _richardson(model, T_g, lo, hi, n_cells, cut):
    """Two h^2-Richardson extrapolations, from grids (n, 2n) and (2n, 3n).

    With X(h) = X + a h^2 + b h^4, the extrapolation from (h_c, h_f) has the error
    -b h_c^2 h_f^2, so the difference of the two estimates measures b and hence the error
    of the finer one.
    """
    levels, grids = [], []
    for k in LEVELS:
        edges = np.linspace(lo, hi, k * n_cells // 2 + 1)
        p, _ = stationary_cells(model, T_g, edges)
        levels.append(_observables(model, T_g, edges, p, cut))
        grids.append((edges, p))
    h = [1.0 / k for k in LEVELS]
    ext, prod = [], []
    for (hc, Xc), (hf, Xf) in zip(zip(h, levels), zip(h[1:], levels[1:])):
        r2 = (hc / hf) ** 2
        ext.append((r2 * Xf - Xc) / (r2 - 1.0))
        prod.append((hc * hf) ** 2)
    err = np.abs(ext[1] - ext[0]) * prod[1] / (prod[0] - prod[1]) + 1e-15 * np.abs(ext[1])
    return ext[1], err, grids[-1], np.array(levels)


def solve(model: CollisionModel, T_g: float, *, cut: float = 0.0, tol: float = 2e-5, n_cells: int = 48,
          width: float = 10.0, cells_per_kick: float = 0.5, max_cells: int = 8192) -> dict:
    """Stationary P(V) of the master equation, extrapolated to zero cell size.

    A coarse pass fixes the window <V> +- ``width`` std. The cells must resolve the kicks
    (a heavy object moves by ~ a sigma_g per collision, much less than its spread): n is at
    least ``cells_per_kick`` cells per rms kick. Grids of n, 2n and 3n cells give two
    O(h^4) Richardson extrapolations, from (n, 2n) and (2n, 3n); the latter is returned, with
    an error estimate from their difference (:func:`_richardson`). n doubles until the
    estimated errors of <V>/V_th and eta are below ``tol``. Returns ``mean_V``, ``T_r``, ``xi``,
    ``omega_c``, ``omega_cut`` (the collisions with approach speed above ``cut``, velocity units;
    each with ``*_err``), ``eta``, ``edges``/``p`` of the finest grid, ``tail_mass``.
    """
    scale = math.sqrt(T_g / model.M)
    kick = math.sqrt(float(np.sum(model.weight * model.object_kick ** 2)) * T_g / model.m)

    def cells(lo, hi, factor):
        return max(n_cells, math.ceil(factor * (hi - lo) / kick))

    lo, hi = -12.0 * scale, 12.0 * scale
    for _ in range(2):                                  # locate the window
        edges = np.linspace(lo, hi, cells(lo, hi, 1.0) + 1)
        p, _ = stationary_cells(model, T_g, edges)
        mean, T_r = _observables(model, T_g, edges, p, cut)[:2]
        std = math.sqrt(T_r / model.M)
        lo, hi = mean - width * std, mean + width * std
    n_cells = cells(lo, hi, cells_per_kick)
    while True:
        value, err, (edges, p), levels = _richardson(model, T_g, lo, hi, n_cells, cut)
        V_th = math.sqrt(2.0 * value[1] / model.M)
        converged = err[0] / V_th < tol and err[1] / T_g < tol
        if converged or 6 * n_cells > max_cells:
            break
        n_cells *= 2
    names = ("mean_V", "T_r", "xi", "omega_c", "omega_cut")
    out = {n: float(v) for n, v in zip(names, value)}
    out.update({n + "_err": float(e) for n, e in zip(names, err)})
    out["eta"] = out["T_r"] / T_g
    out["eta_err"] = out["T_r_err"] / T_g
    out.update(edges=edges, p=p, tail_mass=float(p[0] + p[-1]), levels=levels,
               converged=bool(converged))
    return out


def run(spec, *, seed=None, progress=None, checkpoint=None) -> RunResult:
    """Engine ``master``: exact stationary state of the object in the Markov limit (regime iii).

    The gas is Maxwellian at the stationary T_g of :func:`theory.gas.stationary_temperature`,
    at rest. Errors are null (a deterministic solution); the discretisation error estimates
    are in ``diagnostics``.
    """
    if spec.object is None:
        return gas_only_result(spec, "master")
    start = time.perf_counter()
    T_g = stationary_temperature(spec)
    model = CollisionModel.from_spec(spec, n_theta=16)
    sol = solve(model, T_g, cut=collision_cut(spec))
    edges, p = sol["edges"], sol["p"]
    h = np.diff(edges)
    ts = timescales(spec, T_g=T_g, T_r=sol["T_r"])
    summary = empty_summary("master", spec)
    summary.update(mean_V=sol["mean_V"], T_r=sol["T_r"], xi=sol["xi"], T_g=T_g, mean_vx=0.0,
                   mean_vy=0.0, eta=sol["eta"], collision_rate=sol["omega_cut"],
                   collision_rate_all=sol["omega_c"],
                   disk_collision_rate=disk_collision_frequency(spec, T_g), tau_dd=ts.tau_dd,
                   tau_b=ts.tau_b, tau_rd0=ts.tau_rd0, tau_dr0=ts.tau_dr0, regime=ts.regime,
                   wall_seconds=time.perf_counter() - start)
    diagnostics = {k: sol[k] for k in ("mean_V_err", "T_r_err", "xi_err", "omega_c_err", "omega_cut_err", "eta_err",
                                       "tail_mass", "converged")}
    V_th = math.sqrt(2.0 * sol["T_r"] / model.M)
    diagnostics.update(mean_V_over_V_th=sol["mean_V"] / V_th, n_cells=len(p))
    return RunResult("master", spec, None, gas_at_rest(summary), p_V=Histogram(edges, p / h),
                     W=lattice_rates(model, T_g, spec, sol["mean_V"], sol["T_r"]),
                     diagnostics=diagnostics)


def lattice_rates(model: CollisionModel, T_g: float, spec, mean_V: float, T_r: float) -> TransitionRates:
    """W(V|V') (1/(time velocity)) on the simulations' velocity lattice
    (:func:`granratchet_md.observables.velocity_lattice`) over mean_V +- 6 sqrt(T_r/M): the cell
    rates from the centre of each bin V' into each bin V, per unit V, so that a section of W is
    binned as the simulations bin theirs (Fig. 2)."""
    width = 6.0 * math.sqrt(T_r / model.M)
    edges = lattice_edges(velocity_lattice(spec), mean_V - width, mean_V + width)
    Q = cell_rates(model, T_g, edges).toarray()          # jumps j -> i
    return TransitionRates(edges, edges, (Q / np.diff(edges)[:, None]).T)
