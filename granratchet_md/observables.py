"""Observables of a simulation as pure functions of its logs (shared by DSMC and EDMD).

The object's velocity V only changes at object-disk collisions, so the collision log (time,
V_before, V_after, normal, disk, u, object, recollision) over the measured window
``[t_start, t_end]`` plus ``V_start`` determines V(t) exactly; its time averages are exact
integrals of a piecewise-constant function. The gas is described by samples (``SAMPLE_DTYPE``)
taken every ``run.sample_interval``.

Gas frame: u(t), the disks' mean x-velocity, is known at every sample and just before every
object collision (the log's ``u``; just after it, u has moved by the disk's share of the
impulse, -(M/m) Delta V / N, unless the object is a test object). The gas-frame keys
(``mean_V_gas``, ``T_r_gas``, ``eta_gas``) are those of W(t) = V(t) - u(t), with u taken
linear between these points (it changes by bath kicks on the time scale tau_b, much longer than
the gaps between points), so the time averages of W and W^2 are exact on that path. DSMC's u
is the conditional expectation given its lazily drawn bath noise; the noise not yet drawn
(the samples' ``var_vx``) is added to <W^2>, so its gas-frame keys are those of the exact u.

Errors are one standard error from correlated samples: the measured window is cut into the
sample intervals, the exact interval averages of V, V^2, V^3, W, W^2 and the gas samples form
correlated series, and :mod:`granratchet_md.statistics` does the rest (blocking for means,
block jackknife for T_r, xi, eta). With K >= 2 test objects (DSMC) the object statistics are
the means over the objects, their errors from the series of all objects together (the
objects share one gas, so their values are not independent).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .records import COLLISION_LOG_DTYPE, SAMPLE_DTYPE
from .reductions import column_means, cumulative, mean, power, total
from .results import Histogram, TransitionRates
from .statistics import block_average, jackknife
from .timescales import timescales

def velocity_path(log, t_start: float, t_end: float, V_start: float) -> tuple[np.ndarray, np.ndarray]:
    """V(t) as breakpoints ``b`` (len k+2: t_start, collision times, t_end) and values (len k+1)."""
    breaks = np.concatenate([[t_start], log["time"], [t_end]])
    values = np.concatenate([[V_start], log["V_after"]])
    return breaks, values


def interval_means(breaks, values, grid, exponent: int) -> np.ndarray:
    """Exact averages of V(t)^exponent over the intervals ``[grid[k], grid[k+1]]``."""
    values_p = power(values, exponent)
    cum = np.concatenate([[0.0], cumulative(values_p * np.diff(breaks))])
    j = np.clip(np.searchsorted(breaks, grid, side="right") - 1, 0, len(values) - 1)
    integral = cum[j] + values_p[j] * (grid - breaks[j])
    return np.diff(integral) / np.diff(grid)


def time_at(values, weights, edges) -> np.ndarray:
    """Time spent in each bin ``[edges[k], edges[k+1])`` by the values V held for the times
    ``weights`` (time outside the edges is dropped), added in the log's order."""
    j = np.searchsorted(edges, values, side="right") - 1
    inside = (j >= 0) & (j < len(edges) - 1)
    return np.bincount(j[inside], weights=weights[inside], minlength=len(edges) - 1).astype(float)


def pooled_histogram(values, weights, edges) -> Histogram:
    """Time-weighted density P(V) on ``edges`` of the values V held for the times ``weights``
    (time outside the edges is dropped)."""
    time_at_V = time_at(values, weights, edges)
    return Histogram(np.asarray(edges, dtype=float), time_at_V / (total(weights) * np.diff(edges)))


def transition_rates(log, values, weights, edges) -> TransitionRates:
    """Measured W(V|V'): jumps V' -> V per unit time spent at V' per unit V (eq. "trate");
    ``values`` held for the times ``weights``."""
    time_at_V = time_at(values, weights, edges)
    counts, _, _ = np.histogram2d(log["V_before"], log["V_after"], bins=[edges, edges])
    with np.errstate(invalid="ignore", divide="ignore"):
        rate = counts / (time_at_V[:, None] * np.diff(edges)[None, :])
    rate[time_at_V == 0.0, :] = 0.0
    return TransitionRates(np.asarray(edges, float), np.asarray(edges, float), rate, counts, time_at_V)


def collision_cut(spec) -> float:
    """The approach speed below which an object collision is left out of ``collision_rate`` and
    ``recollision_fraction``: ``run.collision_cut sqrt(T_b/m)`` (velocity units). A disk resting
    on a strongly inelastic face under random forcing collapses onto it with ever smaller
    collisions, whose count has no limit as the bath's kicks get finer (docs/edmd.md)."""
    return spec.run.collision_cut * math.sqrt(spec.bath.temperature / spec.gas.mass)


#: the velocity bin is at most these fractions of sqrt(T_b/M) and of one collision's kick
THERMAL_FRACTION = 0.15
KICK_FRACTION = 0.25
#: the most bins one axis of W(V|V') gets (the lattice step grows beyond it)
MAX_BINS = 400


def velocity_lattice(spec) -> float:
    """Step h of the velocity bins of P(V) and W(V|V') (velocity units), from the spec alone, so
    that every engine bins on one lattice: bins centred on the multiples of h, one on V = 0
    (:func:`lattice_edges`).

    ``h = sqrt(T_b/M) min(0.15, 0.5 eps / (1 + eps^2))``: 0.15 of the object's thermal velocity,
    and at most a quarter of the velocity a collision gives the object,
    ``2 eps^2 / (1 + eps^2) sqrt(T_b/m)``, so a heavy object's W (as wide as that kick) is
    resolved (eps^2 = 0.01: h = 0.05 sqrt(T_b/M))."""
    eps2 = spec.mass_ratio
    kick = 2.0 * eps2 / (1.0 + eps2) * math.sqrt(spec.bath.temperature / spec.gas.mass)
    thermal = math.sqrt(spec.bath.temperature / spec.object.mass)
    return min(THERMAL_FRACTION * thermal, KICK_FRACTION * kick)


def lattice_edges(h: float, lo: float, hi: float) -> np.ndarray:
    """Edges ``(k + 1/2) h`` covering [lo, hi] (one bin centred on V = 0), the step doubled
    until at most MAX_BINS bins remain (every engine then still shares the lattice of 2^j h)."""
    while True:
        k_lo, k_hi = math.floor(lo / h - 0.5), math.ceil(hi / h - 0.5)
        if k_hi - k_lo <= MAX_BINS:
            return (np.arange(k_lo, k_hi + 1) + 0.5) * h
        h *= 2.0


def default_edges(values, weights, h: float, width: float = 6.0) -> np.ndarray:
    """Lattice bins of step ``h`` (:func:`velocity_lattice`) covering mean +- ``width`` standard
    deviations of the time-weighted V."""
    w = weights / total(weights)
    centre = total(w * values)
    std = math.sqrt(max(total(w * (values - centre) * (values - centre)), 0.0))
    if std == 0.0:
        std = max(abs(centre), 1.0) * 1e-3
    return lattice_edges(h, centre - width * std, centre + width * std)


def gas_frame_means(log, grid, u_samples, V_start: float, reaction: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact averages of W = V - u and W^2 over the intervals of ``grid`` (the sample times).

    ``u_samples``: u at the grid times; ``reaction``: the disk's share of each impulse on u per
    unit Delta V (-(M/m)/N; 0 for test objects). Samples come before collisions at the same
    time, as in the engines.
    """
    n_s, n_c = len(grid), len(log)
    times = np.concatenate([grid, log["time"]])
    order = np.lexsort((np.concatenate([np.zeros(n_s), np.ones(n_c)]), times))
    times = times[order]
    u_left = np.concatenate([u_samples, log["u"]])[order]
    u_right = u_left + np.concatenate([np.zeros(n_s), reaction * (log["V_after"] - log["V_before"])])[order]
    is_collision = order >= n_s
    last = np.maximum.accumulate(np.where(is_collision, np.arange(len(order)), -1))
    V_after = np.concatenate([np.zeros(n_s), log["V_after"]])[order]
    V = np.where(last >= 0, V_after[np.maximum(last, 0)], V_start)
    dt = np.diff(times)
    a, b = V[:-1] - u_right[:-1], V[:-1] - u_left[1:]
    cum1 = np.concatenate([[0.0], cumulative(dt * 0.5 * (a + b))])
    cum2 = np.concatenate([[0.0], cumulative(dt * (a * a + a * b + b * b) / 3.0)])
    at = np.flatnonzero(~is_collision)            # the grid points, in grid order
    width = np.diff(grid)
    return np.diff(cum1[at]) / width, np.diff(cum2[at]) / width


def logs_by_object(log, objects: int) -> list:
    """The collision log of each of ``objects`` objects, each in time order: one stable sort by
    the object column and K slices (masking the log once per object costs K passes over it)."""
    if objects == 1:
        return [log]
    by_object = log[np.argsort(log["object"], kind="stable")]
    ends = np.searchsorted(by_object["object"], np.arange(objects + 1), side="left")
    return [by_object[ends[k]:ends[k + 1]] for k in range(objects)]


def _object_series(log, grid, t_start, t_end, V_start, u_samples, u_variance, reaction, cut):
    """The interval series of one object: means of V, V^2, V^3, W, W^2 and collision counts
    (``counts``: approach speed above ``cut``; ``counts_all``: every collision).

    ``u_variance``: Var(u) given the engine's state at the grid times (DSMC's u is the
    conditional expectation given its lazy bath; the undrawn noise adds to <W^2>)."""
    breaks, values = velocity_path(log, t_start, t_end, V_start)
    if len(log) and np.any(np.abs(log["V_before"] - values[:-1]) > 1e-9 * (1.0 + np.abs(values[:-1]))):
        raise ValueError("collision log is inconsistent: V_before differs from the previous V_after")
    m1, m2, m3 = (interval_means(breaks, values, grid, p) for p in (1, 2, 3))
    w1, w2 = gas_frame_means(log, grid, u_samples, V_start, reaction)
    w2 = w2 + 0.5 * (u_variance[:-1] + u_variance[1:])
    counts_all = np.diff(np.searchsorted(log["time"], grid, side="right"))
    kept = log["approach_speed"] > cut
    counts = np.diff(np.searchsorted(log["time"][kept], grid, side="right"))
    recollisions = np.diff(np.searchsorted(log["time"][kept & (log["recollision"] == 1)], grid, side="right"))
    return {"m1": m1, "m2": m2, "m3": m3, "w1": w1, "w2": w2, "counts": counts, "counts_all": counts_all,
            "recollisions": recollisions, "breaks": breaks,
            "values": values}


def _object_stats(objects: list, M: float, width, gas_series) -> dict:
    """Summary values and errors of K >= 1 objects in one gas from their interval series.

    Each value is the mean over the objects of the object's own value; its error comes from
    blocking (means) or the block jackknife (T_r, xi, eta) of the series of all objects
    together, so fluctuations the objects share (the gas's u and T_g) count in it."""
    vx, vy, v2 = gas_series
    n = min(len(objects[0]["m1"]), len(vx))
    k = len(objects)

    def joint(*names):
        return [o[name][:n] for name in names for o in objects]

    def temperature(a, b):
        return M * mean(b - a * a)

    def ratio(a, b, c, d, e):
        return temperature(a, b) / (0.5 * (e - c * c - d * d))

    def split(f, groups):   # f of the K objects' means, the series given as groups of K
        return lambda *means: f(*(np.array(means[g * k:(g + 1) * k]) for g in range(groups)),
                                *means[groups * k:])

    out = {"mean_V": block_average(column_means(joint("m1"))),
           "mean_V_gas": block_average(column_means(joint("w1"))),
           "T_r": jackknife(split(temperature, 2), *joint("m1", "m2")),
           "T_r_gas": jackknife(split(temperature, 2), *joint("w1", "w2")),
           "xi": jackknife(split(lambda a, b, c: mean(c - 3 * a * b + 2 * a * a * a), 3), *joint("m1", "m2", "m3"))}
    for key, (s1, s2) in (("eta", ("m1", "m2")), ("eta_gas", ("w1", "w2"))):
        out[key] = jackknife(split(ratio, 2), *joint(s1, s2), vx[:n], vy[:n], v2[:n])
    summed = {name: np.sum([o[name] for o in objects], axis=0) for name in ("counts", "counts_all", "recollisions")}
    for key, name in (("collision_rate", "counts"), ("collision_rate_all", "counts_all")):
        counts = summed[name]
        out[key] = (float(np.sum(counts)) / (k * total(width)), block_average(counts / (k * width))[1])
    if summed["counts"].sum():
        out["recollision_fraction"] = jackknife(lambda r, c: r / c, summed["recollisions"], summed["counts"])
    return out


@dataclass(frozen=True)
class Window:
    """The measured window ``[t_start, t_end]`` and every object's V at ``t_start`` (one value
    per object: K >= 2 are DSMC test objects, which do not act back on the gas)."""

    t_start: float
    t_end: float
    V_start: np.ndarray

    @property
    def duration(self) -> float:
        return self.t_end - self.t_start


@dataclass
class Measurement:
    """What a simulated window gives: the summary's observables (``SUMMARY_KEYS`` that are not
    about the run itself: engine, events, wall time ...), the series, P(V) and W(V|V')."""

    summary: dict
    series: dict
    p_V: Histogram | None
    W: TransitionRates | None


def measure(spec, log, samples, window: Window) -> Measurement:
    """Summary values with their errors, series, P(V) and W(V|V') of a simulated window.

    ``log``: object collisions in the window (``COLLISION_LOG_DTYPE``, time-ordered; empty for a
    gas-only spec); ``samples``: gas samples (``SAMPLE_DTYPE``) at ``t_start + k dt``,
    ``k = 0..K`` with ``dt = spec.run.sample_interval``. Units: those of the spec (velocities in
    sqrt(T_b/m) for the defaults; eqs. "rules", "trate" for W).
    """
    log = np.asarray(log, dtype=COLLISION_LOG_DTYPE) if log is not None else np.zeros(0, COLLISION_LOG_DTYPE)
    samples = np.asarray(samples, dtype=SAMPLE_DTYPE)
    gas = spec.gas
    N, m = gas.n_disks, gas.mass
    t_start, t_end = window.t_start, window.t_end
    summary = {"duration": window.duration}

    # ---------------------------------------------------------------- gas
    s = samples[1:] if len(samples) > 1 else samples       # sample at the end of each interval
    vx, vy, v2 = s["sum_vx"] / N, s["sum_vy"] / N, s["sum_v2"] / N
    T_g, T_g_err = jackknife(lambda a, b, c: 0.5 * m * (c - a * a - b * b), vx, vy, v2)
    summary.update(T_g=T_g, T_g_err=T_g_err, mean_vx=mean(vx), mean_vy=mean(vy),
                   mean_vx_err=block_average(vx)[1], mean_vy_err=block_average(vy)[1])
    n_dd = samples["n_dd"][-1] - samples["n_dd"][0]
    summary["disk_collision_rate"] = 2.0 * n_dd / (N * window.duration)
    series = {"time": samples["time"], "T_g": 0.5 * m * (samples["sum_v2"] / N - (samples["sum_vx"] ** 2 + samples["sum_vy"] ** 2) / N ** 2),
              "mean_vx": samples["sum_vx"] / N, "mean_vy": samples["sum_vy"] / N}

    p_V = W = None
    T_r = None
    if spec.object is not None:
        M = spec.object.mass
        V_starts = np.atleast_1d(np.asarray(window.V_start, dtype=float))
        reaction = -(M / m) / N if len(V_starts) == 1 else 0.0
        grid = samples["time"] if len(samples) > 1 else np.array([t_start, t_end])
        u_samples = samples["sum_vx"] / N if len(samples) > 1 else np.zeros(2)
        u_variance = samples["var_vx"] / N ** 2 if len(samples) > 1 else np.zeros(2)
        cut = collision_cut(spec)
        logs = logs_by_object(log, len(V_starts))
        objects = [_object_series(logs[k], grid, t_start, t_end, V_starts[k], u_samples, u_variance, reaction, cut)
                   for k in range(len(V_starts))]
        for key, (value, err) in _object_stats(objects, M, np.diff(grid), (vx, vy, v2)).items():
            summary[key], summary[f"{key}_err"] = value, err
        T_r = summary["T_r"]
        summary.setdefault("recollision_fraction", None)
        summary["recollision_fraction_all"] = mean(log["recollision"]) if len(log) else None
        summary["collision_cut"] = cut
        series["V"] = objects[0]["values"][np.searchsorted(logs[0]["time"], samples["time"],
                                                           side="left")]  # V at each sample
        breaks = [o["breaks"] for o in objects]
        values = np.concatenate([o["values"] for o in objects])
        weights = np.concatenate([np.diff(b) for b in breaks])
        edges = default_edges(values, weights, velocity_lattice(spec))
        p_V = pooled_histogram(values, weights, edges)
        W = transition_rates(log, values, weights, edges)
    ts = timescales(spec, T_g=T_g, T_r=T_r) if T_g > 0 else None
    if ts is not None:
        summary.update(tau_dd=ts.tau_dd, tau_b=ts.tau_b, tau_rd0=ts.tau_rd0, tau_dr0=ts.tau_dr0,
                       regime=ts.regime)
        if ts.V_th is not None:
            summary["V_th"] = ts.V_th
    return Measurement(summary=summary, series=series, p_V=p_V, W=W)
