"""Observables of a simulation from its collision log and gas samples (shared by DSMC and EDMD).

The object's velocity V only changes at object-disk collisions, so the collision log (time,
V_before, V_after, normal, disk, u, object, recollision) over the measured window
``[t_start, t_end]`` plus ``V_start`` determines V(t) exactly; its time averages are exact
integrals of a piecewise-constant function (:mod:`granratchet_md.paths`). The gas is described
by samples (``SAMPLE_DTYPE``) taken every ``run.sample_interval``.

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

The statistics stream (:class:`WindowStatistics`): the run hands over its samples and
collisions chunk by chunk, and what is kept does not grow with the window: the series as block
means (:class:`granratchet_md.statistics.BlockSeries`, at most 4096 blocks per series, fewer
for a window of many series: :func:`window_capacity`), exact totals, and P(V) and W(V|V')
counted on a fine lattice that every bin choice coarsens exactly.
The collision log and the full series are kept only when asked for (``keep_logs``), and then
on disk as the run goes (:class:`granratchet_md.spill.Spill`), handed back memory-mapped. Every sum
runs in an order independent of the chunking, so a window added in chunks gives the numbers of
the window added at once (:func:`measure`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .paths import (COUNTS, COUNTS_ALL, COUNTS_RIGHT, COMP_V, COMP_V2, INT_V, INT_V2, JUMP_KEY_OFFSET, JUMP_KEY_SCALE,
                    M1, M2, M3, N_COUNTS, N_MOMENTS, RECOLLISIONS, RECOLLISIONS_RIGHT, W1, W2, fine_index,
                    integrate_paths, scan_log, tally)
from .geometry import Body
from .layer import N_SERIES as N_LAYER_SERIES
from .layer import interval_series, layer_summary, layer_thickness
from .records import COLLISION_LOG_DTYPE, LOG_TIME, SAMPLE_DTYPE, as_records, gas_samples, log_rows
from .reductions import column_means, mean, total
from .results import Histogram, TransitionRates
from .spill import Spill
from .statistics import BlockSeries, block_average, jackknife
from .timescales import timescales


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


def default_edges(centre: float, std: float, h: float, width: float = 6.0) -> np.ndarray:
    """Lattice bins of step ``h`` (:func:`velocity_lattice`) covering ``centre +- width std``
    (the time-weighted mean and standard deviation of V)."""
    if not std > 0.0:
        std = max(abs(centre), 1.0) * 1e-3
    return lattice_edges(h, centre - width * std, centre + width * std)


#: rows of the gas in the series of :class:`WindowStatistics`: u = sum v_x / N, sum v_y / N,
#: sum |v|^2 / N at the end of each interval, and u^2 (for Var(u))
GAS_VX, GAS_VY, GAS_V2, GAS_VX2 = range(4)
N_GAS = 4
#: bins the fine histogram of V gets beyond the range met so far when it grows
HIST_PAD = 64
#: the most bins the fine histogram may span (an object this fast is a broken run)
HIST_MAX = 1 << 26
#: jump keys kept pending before they are merged into the counts (8 MB), and the most pairs of
#: fine bins counted one by one in a merge (:func:`paths.tally`, 32 MB; a sort beyond)
JUMP_MERGE_ROWS = 1 << 20
TALLY_MAX = 1 << 22
#: the values (blocks x series) a window's block series keep at most, 16 MB: the capacity of
#: BlockSeries (4096 blocks) is halved for windows of many series (more than ~100 DSMC test
#: objects), down to MIN_CAPACITY blocks
WINDOW_VALUES = 1 << 21
MIN_CAPACITY = 256


def window_capacity(series: int) -> int:
    """The block capacity of a window with ``series`` series in all: ``BlockSeries.CAPACITY``,
    halved while capacity x series exceeds WINDOW_VALUES, at least MIN_CAPACITY. Memory first
    touched costs more than the values' arithmetic on a shared machine: 4096 blocks of the 5127
    series of 1024 test objects are 168 MB, written once per block and twice per merge."""
    capacity = BlockSeries.CAPACITY
    while capacity > MIN_CAPACITY and capacity * series > WINDOW_VALUES:
        capacity //= 2
    return capacity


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
    about the run itself: engine, events, wall time ...), P(V), W(V|V'), Var(u) over the window
    (velocity^2) and, when kept, the series and the collision log."""

    summary: dict
    series: dict
    p_V: Histogram | None
    W: TransitionRates | None
    collision_log: np.ndarray | None = None
    mean_vx_variance: float | None = None


class WindowStatistics:
    """The measured window's statistics, accumulated chunk by chunk in memory independent of its
    length (module docstring); ``add`` the gas samples and collisions as the run goes, read
    :meth:`measurement` at any time.

    Kept: the interval series of the gas and of every object as :class:`BlockSeries`, the exact
    totals of the collision counts and of the integrals of V and V^2, the time spent at V on a
    fine lattice of step h/2 (h: :func:`velocity_lattice`; the bins of every coarser lattice
    :func:`lattice_edges` can choose are unions of these) and the jumps V' -> V counted on the
    same lattice. With ``keep_logs`` also the collision log and the full gas series, written to
    disk as they come (:class:`Spill`; memory does not grow with the window either). A
    checkpoint holds :meth:`get_state` (name ``window``).
    """

    name = "window"

    def __init__(self, spec, keep_logs: bool = False):
        self.spec, self.keep_logs = spec, bool(keep_logs)
        self.has_object = spec.object is not None
        self.cut = collision_cut(spec) if self.has_object else 0.0
        self.fine_step = 0.5 * velocity_lattice(spec) if self.has_object else 1.0
        self.objects = 0
        self.layer_h = layer_thickness(spec) or 0.0
        self.layered = False               # the samples carry the contact layer (EDMD), from the first add
        self.body = None                   # the object's Body, where the layer is summarised
        self.series = None                 # BlockSeries of the gas, the collision counts and the layer ...
        self.object_series = None          # ... and of the objects' moments (paths.integrate_paths), from the first add
        self.first = self.last = None      # the window's first and latest gas sample (1 row)
        self.V_start = self.V_now = None
        self.integrals = np.zeros(4)
        self.totals = np.zeros(N_COUNTS + 1, dtype=np.int64)   # the N_COUNTS counts; recollisions, uncut
        self.hist_lo, self.hist = 0, np.zeros(0)
        self.jump_keys, self.jump_counts = np.zeros(0, np.int64), np.zeros(0, np.int64)
        self.pending_jumps, self.pending_rows = [], 0     # jump keys not merged yet (_count_jumps)
        self.kept_log = Spill(COLLISION_LOG_DTYPE, "log") if self.keep_logs else None
        self.kept_samples = Spill(SAMPLE_DTYPE, "samples") if self.keep_logs else None
        self.kept_V = Spill(np.float64, "V") if self.keep_logs else None

    # ------------------------------------------------------------------ streaming
    def take(self, stepper) -> None:
        """Add what ``stepper`` recorded since the last call (:meth:`Stepper.take_measured`)."""
        V_start = stepper.window_start_velocities() if self.first is None else None
        stepper.take_measured(lambda rows, samples: self.add(rows, samples, V_start))

    def add(self, log, samples, V_start=None) -> None:
        """Add the next gas samples (``SAMPLE_DTYPE``, in time order, the first of the window at
        its start) and the collisions before the last of them (``COLLISION_LOG_DTYPE`` records
        or the kernels' rows, :func:`records.log_rows`; in time order); ``V_start``: every
        object's V at the window's start (with the first samples)."""
        samples = np.asarray(samples)
        if samples.dtype.names is None:
            samples = np.asarray(samples, dtype=SAMPLE_DTYPE)
        log = log_rows(np.zeros(0, COLLISION_LOG_DTYPE) if log is None else log)
        if len(samples) == 0:
            if len(log):
                raise ValueError("collisions handed over without a gas sample after them")
            return
        if self.first is None:
            self._start(samples[:1], V_start)
            samples = samples[1:]
        if self.keep_logs:
            self.kept_log.append(as_records(log, COLLISION_LOG_DTYPE))
            self.kept_samples.append(gas_samples(samples))
        if len(samples) == 0:
            if len(log):
                raise ValueError("collisions handed over without a gas sample after them")
            return
        grid = np.concatenate([self.last["time"], samples["time"]])
        if len(log) and not (log[0, LOG_TIME] >= grid[0] and log[-1, LOG_TIME] < grid[-1]):
            raise ValueError(f"collisions outside [{grid[0]}, {grid[-1]}) handed over with these samples")
        N = self.spec.gas.n_disks
        values = np.empty((len(samples), self.series.series))      # one row per interval
        values[:, GAS_VX], values[:, GAS_VY] = samples["sum_vx"] / N, samples["sum_vy"] / N
        values[:, GAS_V2] = samples["sum_v2"] / N
        values[:, GAS_VX2] = values[:, GAS_VX] * values[:, GAS_VX]
        if self.has_object:
            self._integrate(log, np.concatenate([self.last, samples]), values[:, N_GAS: N_GAS + N_COUNTS])
        if self.layered:
            values[:, -N_LAYER_SERIES:] = interval_series(samples, N)
        self.series.add(values)
        self.last = samples[-1:]

    def _start(self, sample, V_start) -> None:
        """The window's first sample: where every series and V(t) start."""
        self.first = self.last = sample.copy()
        if self.has_object:
            self.V_start = np.atleast_1d(np.asarray(V_start, dtype=float)).copy()
            self.V_now = self.V_start.copy()
            self.objects = len(self.V_start)
        self.layered = self.layer_h > 0.0 and "layer_left_inner" in (sample.dtype.names or ())
        self.body = Body.from_spec(self.spec) if self.layered else None
        gas_series = N_GAS + (N_COUNTS if self.has_object else 0) + (N_LAYER_SERIES if self.layered else 0)
        capacity = window_capacity(gas_series + N_MOMENTS * self.objects)     # one block length for both
        self.series = BlockSeries(gas_series, capacity)
        self.object_series = BlockSeries(N_MOMENTS * self.objects, capacity) if self.has_object else None
        if self.keep_logs:
            self.kept_samples.append(gas_samples(sample))

    def _integrate(self, log, grid_samples, rates) -> None:
        """The objects' interval series over the samples ``grid_samples`` (the previous last one
        first): the moments appended to :attr:`object_series`, the collision rates written into
        ``rates`` (one row per interval, N_COUNTS columns)."""
        K, N = self.objects, self.spec.gas.n_disks
        V_min, V_max, outside, recollisions = scan_log(log, K)
        if outside:
            raise ValueError(f"collision log names objects outside 0 ... {K - 1}")
        if V_min != V_min:
            raise FloatingPointError("a non-finite object velocity in the collision log")
        self._cover(np.concatenate([self.V_now, [V_min, V_max]]) if len(log) else self.V_now)
        grid = np.ascontiguousarray(grid_samples["time"])
        n = len(grid) - 1
        counts, V_end = np.empty((n, N_COUNTS)), np.empty(n)
        keys = np.empty(len(log), dtype=np.int64)
        reaction = -(self.spec.object.mass / self.spec.gas.mass) / N if K == 1 else 0.0
        u_variance = grid_samples["var_vx"] / N ** 2      # DSMC's undrawn bath noise adds to <W^2>
        bad = integrate_paths(grid, grid_samples["sum_vx"] / N, u_variance, log, self.V_now, reaction,
                              self.cut, self.fine_step, self.hist_lo, self.hist, self.object_series.arrays(), counts,
                              self.integrals, V_end, keys)
        if bad:
            raise ValueError("collision log is inconsistent: V_before differs from the previous V_after")
        self.totals[:N_COUNTS] += counts.sum(axis=0).astype(np.int64)
        self.totals[N_COUNTS] += recollisions
        self._count_jumps(keys)
        if self.keep_logs:
            self.kept_V.append(V_end)
        rates[:] = counts / np.diff(grid)[:, None]

    def _cover(self, V) -> None:
        """Grow the fine histogram to cover every V in ``V``."""
        lo, hi = (int(i) for i in fine_index(np.array([V.min(), V.max()]), self.fine_step))
        if self.hist.size and self.hist_lo <= lo and hi < self.hist_lo + self.hist.size:
            return
        new_lo = min(lo, self.hist_lo) - HIST_PAD if self.hist.size else lo - HIST_PAD
        new_hi = max(hi, self.hist_lo + self.hist.size) + HIST_PAD
        if new_hi - new_lo > HIST_MAX:
            raise FloatingPointError(f"object velocities span {V.min():.4g} ... {V.max():.4g}: a broken run")
        grown = np.zeros(new_hi - new_lo)
        grown[self.hist_lo - new_lo: self.hist_lo - new_lo + self.hist.size] = self.hist
        self.hist_lo, self.hist = new_lo, grown

    def _count_jumps(self, keys) -> None:
        """Add the jumps ``keys`` (:func:`integrate_paths`'s jump keys) to the counts on the fine
        lattice: kept pending, merged every JUMP_MERGE_ROWS rows and before the counts are read
        (:meth:`_merge_jumps`; the counts are the same for any merging)."""
        if len(keys):
            self.pending_jumps.append(keys)
            self.pending_rows += len(keys)
            if self.pending_rows >= JUMP_MERGE_ROWS:
                self._merge_jumps()

    def _merge_jumps(self) -> None:
        """Merge the pending jumps into ``jump_keys`` (sorted, distinct) and ``jump_counts``."""
        if not self.pending_jumps:
            return
        keys = np.concatenate(self.pending_jumps)   # their bins lie in the histogram's (it only grows)
        self.pending_jumps, self.pending_rows = [], 0
        if self.hist.size ** 2 <= TALLY_MAX:
            keys, counts = tally(keys, self.hist_lo, self.hist.size)
        else:
            keys, counts = np.unique(keys, return_counts=True)
        keys = np.concatenate([self.jump_keys, keys])       # few distinct keys: a small merge
        self.jump_keys, where = np.unique(keys, return_inverse=True)
        self.jump_counts = np.bincount(where, weights=np.concatenate([self.jump_counts, counts]),
                                       minlength=len(self.jump_keys)).astype(np.int64)

    # ------------------------------------------------------------------ reading
    @property
    def duration(self) -> float:
        """The window's length so far (from its first to its latest gas sample)."""
        return 0.0 if self.first is None else float(self.last["time"][0] - self.first["time"][0])

    def measurement(self) -> "Measurement | None":
        """The :class:`Measurement` of the window so far (None before two gas samples)."""
        if self.series is None or self.series.count == 0:
            return None
        spec, N, m = self.spec, self.spec.gas.n_disks, self.spec.gas.mass
        blocks, means = self.series.kept(), self.series.means()     # the gas, the rates, the layer
        summary = {"duration": self.duration}
        T_g, T_g_err = jackknife(lambda a, b, c: 0.5 * m * (c - a * a - b * b), *blocks[:GAS_VX2],
                                 means=means[:GAS_VX2])
        summary.update(T_g=T_g, T_g_err=T_g_err, mean_vx=float(means[GAS_VX]), mean_vy=float(means[GAS_VY]),
                       mean_vx_err=block_average(blocks[GAS_VX])[1], mean_vy_err=block_average(blocks[GAS_VY])[1])
        summary["disk_collision_rate"] = 2.0 * float(self.last["n_dd"][0] - self.first["n_dd"][0]) / (N * self.duration)
        p_V = W = T_r = None
        if self.has_object:
            summary.update(self._object_summary(blocks, means, self.object_series.kept(), self.object_series.means()))
            T_r = summary["T_r"]
            p_V, W = self._distributions()
        if self.layered:
            gas = slice(GAS_VX, GAS_VX2)
            summary.update(layer_summary(spec, self.body, self.layer_h, blocks[-N_LAYER_SERIES:],
                                         means[-N_LAYER_SERIES:], blocks[gas], means[gas]))
        ts = timescales(spec, T_g=T_g, T_r=T_r) if T_g > 0 else None
        if ts is not None:
            summary.update(tau_dd=ts.tau_dd, tau_b=ts.tau_b, tau_rd0=ts.tau_rd0, tau_dr0=ts.tau_dr0,
                           regime=ts.regime)
            if ts.V_th is not None:
                summary["V_th"] = ts.V_th
        return Measurement(summary=summary, series=self._kept_series(), p_V=p_V, W=W,
                           collision_log=self._kept_log(),
                           mean_vx_variance=float(means[GAS_VX2] - means[GAS_VX] * means[GAS_VX]))

    def _object_summary(self, blocks, means, moment_blocks, moment_means) -> dict:
        """Summary values and errors of the K >= 1 objects in one gas (``_err`` beside each), from
        the kept blocks and exact means of the gas series (``blocks``, ``means``: the gas, then the
        collision rates) and of the objects' moments (``moment_*``; both block series have had the
        same samples, so their blocks are the same intervals).

        Each value is the mean over the objects of the object's own value; its error comes from
        blocking (means) or the block jackknife (T_r, xi, eta) of the series of all objects
        together, so fluctuations the objects share (the gas's u and T_g) count in it."""
        K, M = self.objects, self.spec.object.mass
        moment = {name: slice(row * K, (row + 1) * K)
                  for row, name in ((M1, "m1"), (M2, "m2"), (M3, "m3"), (W1, "w1"), (W2, "w2"))}
        rate_row = N_GAS

        def joint(*names):
            return dict(series=[s for name in names for s in moment_blocks[moment[name]]],
                        means=[v for name in names for v in moment_means[moment[name]]])

        def temperature(a, b):
            return M * mean(b - a * a)

        def ratio(a, b, c, d, e):
            return temperature(a, b) / (0.5 * (e - c * c - d * d))

        def split(f, groups):   # f of the K objects' means, the series given as groups of K
            return lambda *values: f(*(np.array(values[g * K:(g + 1) * K]) for g in range(groups)),
                                     *values[groups * K:])

        def jack(f, groups, names, gas=()):
            j = joint(*names)
            return jackknife(split(f, groups), *j["series"], *blocks[list(gas)],
                             means=[*j["means"], *means[list(gas)]])

        gas = (GAS_VX, GAS_VY, GAS_V2)
        stats = {"mean_V": (mean(moment_means[moment["m1"]]),
                            block_average(column_means(moment_blocks[moment["m1"]]))[1]),
                 "mean_V_gas": (mean(moment_means[moment["w1"]]),
                                block_average(column_means(moment_blocks[moment["w1"]]))[1]),
                 "T_r": jack(temperature, 2, ("m1", "m2")),
                 "T_r_gas": jack(temperature, 2, ("w1", "w2")),
                 "xi": jack(lambda a, b, c: mean(c - 3 * a * b + 2 * a * a * a), 3, ("m1", "m2", "m3")),
                 "eta": jack(ratio, 2, ("m1", "m2"), gas),
                 "eta_gas": jack(ratio, 2, ("w1", "w2"), gas)}
        scale = K * self.duration
        for key, row in (("collision_rate", COUNTS), ("collision_rate_all", COUNTS_ALL)):
            stats[key] = (float(self.totals[row]) / scale, block_average(blocks[rate_row + row] / K)[1])
        if self.totals[COUNTS]:
            stats["recollision_fraction"] = jackknife(
                lambda r, c: r / c, blocks[rate_row + RECOLLISIONS], blocks[rate_row + COUNTS],
                means=[float(self.totals[RECOLLISIONS]), float(self.totals[COUNTS])])
        # per side (records.LAYER_SIDES): the right faces' rows, the left faces' the rest
        right = [(blocks[rate_row + row], float(self.totals[row])) for row in (COUNTS_RIGHT, RECOLLISIONS_RIGHT)]
        total = [(blocks[rate_row + row], float(self.totals[row])) for row in (COUNTS, RECOLLISIONS)]
        sides = {"right": right, "left": [(b - b_right, t - t_right) for (b, t), (b_right, t_right) in zip(total, right)]}
        for side, ((count_blocks, count), (again_blocks, again)) in sides.items():
            stats[f"collision_rate_{side}"] = (count / scale, block_average(count_blocks / K)[1])
            if count:
                stats[f"recollision_fraction_{side}"] = jackknife(lambda r, c: r / c, again_blocks, count_blocks,
                                                                  means=[again, count])
        summary = {}
        for key, (value, err) in stats.items():
            summary[key], summary[f"{key}_err"] = value, err
        for key in ("recollision_fraction", "recollision_fraction_left", "recollision_fraction_right"):
            summary.setdefault(key, None)
        every = int(self.totals[COUNTS_ALL])
        summary["recollision_fraction_all"] = int(self.totals[N_COUNTS]) / every if every else None
        summary["collision_cut"] = self.cut
        return summary

    def _distributions(self) -> tuple:
        """P(V) and W(V|V') on the lattice bins covering the time-weighted mean of V +- 6
        standard deviations (:func:`default_edges`), summed from the fine lattice."""
        weight = total(self.hist)
        centre = (self.integrals[INT_V] + self.integrals[COMP_V]) / weight
        second = (self.integrals[INT_V2] + self.integrals[COMP_V2]) / weight
        edges = default_edges(centre, math.sqrt(max(second - centre * centre, 0.0)), 2.0 * self.fine_step)
        bins = len(edges) - 1

        def coarse(fine):      # the coarse bin of each fine bin (-1: outside the edges)
            j = np.searchsorted(edges, (fine + 0.5) * self.fine_step, side="right") - 1
            return np.where((j >= 0) & (j < bins), j, -1)

        j = coarse(self.hist_lo + np.arange(self.hist.size))
        time_at = np.bincount(j[j >= 0], weights=self.hist[j >= 0], minlength=bins).astype(float)
        p_V = Histogram(edges, time_at / (weight * np.diff(edges)))
        self._merge_jumps()
        j_from = coarse(self.jump_keys // JUMP_KEY_SCALE - JUMP_KEY_OFFSET)
        j_to = coarse(self.jump_keys % JUMP_KEY_SCALE - JUMP_KEY_OFFSET)
        inside = (j_from >= 0) & (j_to >= 0)
        counts = np.bincount(j_from[inside] * bins + j_to[inside], weights=self.jump_counts[inside],
                             minlength=bins * bins).astype(float).reshape(bins, bins)
        with np.errstate(invalid="ignore", divide="ignore"):
            rate = counts / (time_at[:, None] * np.diff(edges)[None, :])
        rate[time_at == 0.0, :] = 0.0
        return p_V, TransitionRates(edges, edges.copy(), rate, counts, time_at)

    def _kept_series(self) -> dict:
        """The full series (with ``keep_logs``): time, T_g, mean_vx, mean_vy and object 0's V at
        every sample; empty without."""
        if not self.keep_logs:
            return {}
        samples = self.kept_samples.rows()
        N, m = self.spec.gas.n_disks, self.spec.gas.mass
        series = {"time": samples["time"],
                  "T_g": 0.5 * m * (samples["sum_v2"] / N - (samples["sum_vx"] ** 2 + samples["sum_vy"] ** 2) / N ** 2),
                  "mean_vx": samples["sum_vx"] / N, "mean_vy": samples["sum_vy"] / N}
        if self.has_object:
            series["V"] = np.concatenate([self.V_start[:1], self.kept_V.rows()])
        return series

    def _kept_log(self):
        """The collision log of the window (with ``keep_logs`` and an object), else None."""
        return self.kept_log.rows() if self.keep_logs and self.has_object else None

    # ------------------------------------------------------------------ checkpoint
    def get_state(self) -> dict:
        """Everything a resumed run needs to go on bit-identically (the writer state ``window``)."""
        if self.first is None:
            return {}
        self._merge_jumps()
        state = {f"series.{k}": v for k, v in self.series.get_state().items()}
        if self.object_series is not None:
            state.update({f"object_series.{k}": v for k, v in self.object_series.get_state().items()})
        state.update(first=self.first, last=self.last, integrals=self.integrals, totals=self.totals,
                     hist=self.hist, hist_lo=np.array(self.hist_lo), jump_keys=self.jump_keys,
                     jump_counts=self.jump_counts)
        if self.has_object:
            state.update(V_start=self.V_start, V_now=self.V_now)
        state = {k: np.array(v, copy=True) for k, v in state.items()}
        if self.keep_logs:          # append-only: the maps are snapshots already
            state.update(kept_log=self.kept_log.rows(), kept_samples=self.kept_samples.rows(),
                         kept_V=self.kept_V.rows())
        return state

    def set_state(self, state: dict) -> None:
        """Restore :meth:`get_state` (an empty state: nothing measured yet)."""
        if not state:
            return
        self._start(state["first"], state.get("V_start"))
        self.series.set_state({k[len("series."):]: v for k, v in state.items() if k.startswith("series.")})
        if self.object_series is not None:
            self.object_series.set_state({k[len("object_series."):]: v for k, v in state.items()
                                          if k.startswith("object_series.")})
        self.last, self.integrals, self.totals = state["last"], state["integrals"], state["totals"]
        self.hist, self.hist_lo = state["hist"], int(state["hist_lo"])
        self.jump_keys, self.jump_counts = state["jump_keys"], state["jump_counts"]
        self.pending_jumps, self.pending_rows = [], 0
        if self.has_object:
            self.V_now = state["V_now"]
        if self.keep_logs:
            self.kept_log.reset(state["kept_log"])
            self.kept_samples.reset(state["kept_samples"])
            self.kept_V.reset(state["kept_V"])


def measure(spec, log, samples, window: Window, keep_logs: bool = True) -> Measurement:
    """Summary values with their errors, series, P(V) and W(V|V') of a simulated window at once
    (what :class:`WindowStatistics` gives when the window is added to it in chunks).

    ``log``: object collisions in the window (``COLLISION_LOG_DTYPE``, time-ordered; empty for a
    gas-only spec; those at or after ``window.t_end`` are left out); ``samples``: gas samples
    (``SAMPLE_DTYPE``) at ``t_start + k dt``, ``k = 0..K`` with ``dt = spec.run.sample_interval``
    and the last at ``window.t_end``. Units: those of the spec (velocities in sqrt(T_b/m) for
    the defaults; eqs. "rules", "trate" for W).
    """
    statistics = WindowStatistics(spec, keep_logs=keep_logs)
    log = np.zeros(0, COLLISION_LOG_DTYPE) if log is None else np.asarray(log, dtype=COLLISION_LOG_DTYPE)
    statistics.add(log[log["time"] < window.t_end], samples, window.V_start)
    return statistics.measurement()
