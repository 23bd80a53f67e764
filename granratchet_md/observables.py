"""Observables of a simulation as pure functions of its logs (shared by DSMC and EDMD).

The object's velocity V only changes at object-disk collisions, so the collision log (time,
V_before, V_after, normal) over the measured window ``[t_start, t_end]`` plus ``V_start``
determines V(t) exactly; its time averages are exact integrals of a piecewise-constant function.
The gas is described by samples (``SAMPLE_DTYPE``) taken every ``run.sample_interval``.

Errors are one standard error from correlated samples: the measured window is cut into the
sample intervals, the exact interval averages of V, V^2, V^3 and the gas samples form
correlated series, and :mod:`granratchet_md.statistics` does the rest (blocking for means,
block jackknife for T_r, xi, eta).
"""

from __future__ import annotations

import math

import numpy as np

from .records import COLLISION_LOG_DTYPE, SAMPLE_DTYPE
from .results import Histogram, RunResult, TransitionRates, empty_summary
from .statistics import block_average, jackknife
from .timescales import timescales

def velocity_path(log, t_start: float, t_end: float, V_start: float) -> tuple[np.ndarray, np.ndarray]:
    """V(t) as breakpoints ``b`` (len k+2: t_start, collision times, t_end) and values (len k+1)."""
    breaks = np.concatenate([[t_start], log["time"], [t_end]])
    values = np.concatenate([[V_start], log["V_after"]])
    return breaks, values


def interval_means(breaks, values, grid, power: int) -> np.ndarray:
    """Exact averages of V(t)^power over the intervals ``[grid[k], grid[k+1]]``."""
    seg = values ** power * np.diff(breaks)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    j = np.clip(np.searchsorted(breaks, grid, side="right") - 1, 0, len(values) - 1)
    integral = cum[j] + values[j] ** power * (grid - breaks[j])
    return np.diff(integral) / np.diff(grid)


def velocity_histogram(breaks, values, edges) -> Histogram:
    """Time-weighted density P(V) on ``edges`` (time outside the edges is dropped)."""
    time_at, _ = np.histogram(values, bins=edges, weights=np.diff(breaks))
    total = breaks[-1] - breaks[0]
    return Histogram(np.asarray(edges, dtype=float), time_at / (total * np.diff(edges)))


def transition_rates(log, breaks, values, edges) -> TransitionRates:
    """Measured W(V|V'): jumps V' -> V per unit time spent at V' per unit V (eq. "trate")."""
    time_at, _ = np.histogram(values, bins=edges, weights=np.diff(breaks))
    counts, _, _ = np.histogram2d(log["V_before"], log["V_after"], bins=[edges, edges])
    with np.errstate(invalid="ignore", divide="ignore"):
        rate = counts / (time_at[:, None] * np.diff(edges)[None, :])
    rate[time_at == 0.0, :] = 0.0
    return TransitionRates(np.asarray(edges, float), np.asarray(edges, float), rate, counts, time_at)


def default_edges(values, weights, n_bins: int = 80, width: float = 6.0) -> np.ndarray:
    """Bins covering mean +- ``width`` standard deviations of the time-weighted V."""
    w = weights / weights.sum()
    mean = float(np.sum(w * values))
    std = math.sqrt(max(float(np.sum(w * (values - mean) ** 2)), 0.0))
    if std == 0.0:
        std = max(abs(mean), 1.0) * 1e-3
    return np.linspace(mean - width * std, mean + width * std, n_bins + 1)


def simulation_result(spec, *, engine: str, seed, log, samples, t_start: float, t_end: float,
                      V_start: float, events: int, wall_seconds: float, diagnostics=None,
                      frames=None, edges=None) -> RunResult:
    """Summary, series, P(V) and W(V|V') of a simulated window ``[t_start, t_end]``.

    ``log``: object collisions in the window (``COLLISION_LOG_DTYPE``, time-ordered; empty for a
    gas-only spec); ``samples``: gas samples (``SAMPLE_DTYPE``) at ``t_start + k dt``,
    ``k = 0..K`` with ``dt = spec.run.sample_interval``; ``V_start``: V at ``t_start``.
    """
    log = np.asarray(log, dtype=COLLISION_LOG_DTYPE) if log is not None else np.zeros(0, COLLISION_LOG_DTYPE)
    samples = np.asarray(samples, dtype=SAMPLE_DTYPE)
    gas = spec.gas
    N, m = gas.n_disks, gas.mass
    duration = t_end - t_start
    summary = empty_summary(engine, spec)
    summary.update(duration=duration, events=int(events), wall_seconds=float(wall_seconds))
    diagnostics = dict(diagnostics or {})

    # ---------------------------------------------------------------- gas
    s = samples[1:] if len(samples) > 1 else samples       # sample at the end of each interval
    vx, vy, v2 = s["sum_vx"] / N, s["sum_vy"] / N, s["sum_v2"] / N
    T_g, T_g_err = jackknife(lambda a, b, c: 0.5 * m * (c - a * a - b * b), vx, vy, v2)
    summary.update(T_g=T_g, T_g_err=T_g_err, mean_vx=float(np.mean(vx)), mean_vy=float(np.mean(vy)),
                   mean_vx_err=block_average(vx)[1], mean_vy_err=block_average(vy)[1])
    n_dd = samples["n_dd"][-1] - samples["n_dd"][0]
    summary["disk_collision_rate"] = 2.0 * n_dd / (N * duration)
    series = {"time": samples["time"], "T_g": 0.5 * m * (samples["sum_v2"] / N - (samples["sum_vx"] ** 2 + samples["sum_vy"] ** 2) / N ** 2),
              "mean_vx": samples["sum_vx"] / N, "mean_vy": samples["sum_vy"] / N}

    p_V = W = None
    T_r = None
    if spec.object is not None:
        M = spec.object.mass
        breaks, values = velocity_path(log, t_start, t_end, V_start)
        if len(log) and np.any(np.abs(log["V_before"] - values[:-1]) > 1e-9 * (1.0 + np.abs(values[:-1]))):
            raise ValueError("collision log is inconsistent: V_before differs from the previous V_after")
        grid = samples["time"] if len(samples) > 1 else np.array([t_start, t_end])
        m1, m2, m3 = (interval_means(breaks, values, grid, p) for p in (1, 2, 3))
        mean_V, mean_V_err = block_average(m1)
        T_r, T_r_err = jackknife(lambda a, b: M * (b - a * a), m1, m2)
        xi, xi_err = jackknife(lambda a, b, c: c - 3 * a * b + 2 * a ** 3, m1, m2, m3)
        n_gas = min(len(m1), len(vx))
        eta, eta_err = jackknife(lambda a, b, c, d, e: M * (b - a * a) / (0.5 * m * (e - c * c - d * d)),
                                 m1[:n_gas], m2[:n_gas], vx[:n_gas], vy[:n_gas], v2[:n_gas])
        counts = np.diff(np.searchsorted(log["time"], grid, side="right"))
        _, rate_err = block_average(counts / np.diff(grid))
        summary.update(mean_V=mean_V, mean_V_err=mean_V_err, T_r=T_r, T_r_err=T_r_err, xi=xi,
                       xi_err=xi_err, eta=eta, eta_err=eta_err,
                       collision_rate=len(log) / duration, collision_rate_err=rate_err)
        series["V"] = values[np.searchsorted(log["time"], samples["time"], side="left")]  # V at each sample
        if edges is None:
            edges = default_edges(values, np.diff(breaks))
        p_V = velocity_histogram(breaks, values, edges)
        W = transition_rates(log, breaks, values, edges)
    ts = timescales(spec, T_g=T_g, T_r=T_r) if T_g > 0 else None
    if ts is not None:
        summary.update(tau_dd=ts.tau_dd, tau_b=ts.tau_b, tau_rd0=ts.tau_rd0, tau_dr0=ts.tau_dr0,
                       regime=ts.regime)
        if ts.V_th is not None:
            summary["V_th"] = ts.V_th
    return RunResult(engine=engine, spec=spec, seed=seed, summary=summary, series=series,
                     collision_log=log if spec.object is not None else None, p_V=p_V, W=W,
                     diagnostics=diagnostics, frames=frames)
