"""The EDMD stepper (state + chunked kernel calls) and the engine entry point ``run``."""

from __future__ import annotations

import math

import numpy as np
from numpy.lib.recfunctions import unstructured_to_structured

from granratchet_md import rng
from granratchet_md.edmd import layout as L
from granratchet_md.edmd.collision import GRAZE
from granratchet_md.edmd.cells import cell_grid, morton_order
from granratchet_md.edmd.loop import BUDGET, LOG_FULL, REACHED, SAMPLES_FULL, advance, initialise
from granratchet_md.edmd.placement import maxwell_scale, maxwellian, object_mask, place_disks
from granratchet_md.driver import RunInterrupted, drive
from granratchet_md.geometry import Body
from granratchet_md.observables import SAMPLE_DTYPE, simulation_result
from granratchet_md.results import COLLISION_LOG_DTYPE
from granratchet_md.spec import SpecError, load_spec
from granratchet_md.timescales import timescales

#: default bath interval dt = min(sqrt(BATH_EPSILON tau_b tau_dd), BATH_CAP tau_b): the bias
#: of the kick scheme, measured as ~0.1 (T_b - T_g) dt^2 / (tau_b tau_dd) (docs/edmd.md), is
#: then ~4e-4 (T_b - T_g)
BATH_EPSILON = 4e-3
BATH_CAP = 0.05
#: default TC-model time t_c in units of tau_dd
TC_FRACTION = 1e-5
#: a gap below -OVERLAP_TOLERANCE * sigma is an overlap (round-off is ~1e-13)
OVERLAP_TOLERANCE = 1e-9
#: a chunk of the driver holds about this many disk-disk collisions
CHUNK_COLLISIONS = 5e5


class OverlapError(RuntimeError):
    """The runtime overlap check (``edmd.check_overlap``) found overlapping bodies."""

_STATE_ARRAYS = ("P", "R", "Q", "head", "O", "cnt", "hkey", "hid", "hpos", "roi_flag", "roi_list",
                 "rng_state")


def edmd_parameters(spec) -> dict:
    """Resolved ``[edmd]`` knobs: bath_interval, tc, cell grid (the "auto" defaults filled in).

    ``bath_interval = min(sqrt(BATH_EPSILON tau_b tau_dd), BATH_CAP tau_b)`` and
    ``tc = TC_FRACTION tau_dd`` with tau_dd at T_g = T_b; the cell side follows the density and
    the kick rate (:func:`cells.cell_grid`, rescan ratio ``1 + tau_dd / bath_interval``).
    """
    ts = timescales(spec, T_g=spec.bath.temperature)
    knobs = spec.edmd
    bath_interval = None
    if spec.bath.enabled:
        tau_b = spec.bath.relaxation_time
        bath_interval = knobs.bath_interval or min(math.sqrt(BATH_EPSILON * tau_b * ts.tau_dd), BATH_CAP * tau_b)
    tc = knobs.tc if knobs.tc is not None else TC_FRACTION * ts.tau_dd
    rescan_ratio = 1.0 if bath_interval is None else 1.0 + ts.tau_dd / bath_interval
    ncx, ncy = cell_grid(spec.gas.box, spec.gas.diameter, spec.gas.number_density, knobs.cell_size,
                         rescan_ratio)
    return {"bath_interval": bath_interval, "tc": tc, "ncx": ncx, "ncy": ncy,
            "cell_size": (spec.gas.box[0] / ncx, spec.gas.box[1] / ncy), "tau_dd": ts.tau_dd}


class Stepper:
    """Exact event-driven dynamics of a spec, advanced in chunks (driver protocol).

    ``time`` is the simulation time reached; ``advance(t)`` runs every event before ``t``.
    The state (``get_state``) holds every array including the heap, the RNG and the logs, so a
    restored stepper continues bit-identically.
    """

    def __init__(self, spec, seed: int | None = None, object_position=None):
        """``object_position``: initial (X, Y) of the object (default: the box centre)."""
        self.spec = spec
        self.seed = spec.run.seed if seed is None else int(seed)
        gas, bath = spec.gas, spec.bath
        n = gas.n_disks
        Lx, Ly = gas.box
        self.body = Body.from_spec(spec)
        self.knobs = edmd_parameters(spec)
        k = self.knobs
        init = rng.seed_state(self.seed, rng.STREAM_INIT)

        par = np.zeros(L.PAR_LEN)
        ipar = np.zeros(L.IPAR_LEN, dtype=np.int64)
        par[L.LX], par[L.LY] = Lx, Ly
        par[L.WX], par[L.WY] = k["cell_size"]
        par[L.SIGMA2] = gas.diameter ** 2
        par[L.ALPHA_DD] = gas.restitution
        par[L.TC] = k["tc"]
        par[L.SAMPLE_DT] = spec.run.sample_interval
        par[L.V_MIN] = GRAZE * maxwell_scale(bath.temperature, gas.mass)
        par[L.MARGIN] = max(k["cell_size"])
        ipar[L.NCX], ipar[L.NCY] = k["ncx"], k["ncy"]
        O = np.zeros(L.O_LEN)
        O[L.OX], O[L.OY] = (0.5 * Lx, 0.5 * Ly) if object_position is None else object_position
        outside = None
        if self.body is not None:
            b = self.body
            xmin, xmax, ymin, ymax = b.contact_extent
            if (xmax - xmin) + 2 * par[L.MARGIN] + 2 * par[L.WX] > Lx or \
                    (ymax - ymin) + 2 * par[L.MARGIN] + 2 * par[L.WY] > Ly:
                raise SpecError("object", "too large for the box: EDMD needs its contact surface "
                                "plus two cells on each side within one period")
            ipar[L.HAS_OBJ] = 1
            par[L.EPS2] = spec.mass_ratio
            par[L.R_E] = b.r_e
            par[L.ALPHA_L], par[L.ALPHA_R] = b.alpha_left, b.alpha_right
            par[L.EXT_XMIN], par[L.EXT_XMAX], par[L.EXT_YMIN], par[L.EXT_YMAX] = xmin, xmax, ymin, ymax
            outside = object_mask(b, (O[L.OX], O[L.OY]), (Lx, Ly))
            self.verts = np.ascontiguousarray(b.vertices)
            self.normals = np.ascontiguousarray(b.normals)
            self.lengths = np.ascontiguousarray(b.edge_lengths)
        else:
            self.verts = np.zeros((2, 2))
            self.normals = np.zeros((2, 2))
            self.lengths = np.zeros(2)
        pos = place_disks(n, (Lx, Ly), gas.diameter, init, outside)
        pos = pos[morton_order(pos, (Lx, Ly), max(k["cell_size"]))]
        vel = maxwellian(init, n, maxwell_scale(bath.temperature, gas.mass))
        if self.body is not None:
            O[L.OV] = maxwell_scale(bath.temperature, spec.object.mass) * rng.normal(init)

        P = _aligned_zeros((n, L.P_COLS))
        P[:, L.X], P[:, L.Y] = pos[:, 0], pos[:, 1]
        P[:, L.VX], P[:, L.VY] = vel[:, 0], vel[:, 1]
        R = np.zeros((n, L.R_COLS))
        R[:, L.TLAST] = -np.inf
        O[L.TKICK] = np.inf
        if k["bath_interval"] is not None:
            dt = k["bath_interval"]
            ipar[L.HAS_BATH] = 1
            par[L.BATH_DT] = dt
            par[L.BATH_A] = math.exp(-dt / bath.relaxation_time)
            par[L.BATH_B] = math.sqrt(bath.temperature / gas.mass * -math.expm1(-2.0 * dt / bath.relaxation_time))
            par[L.KICK_STEP] = dt / n   # staggered phases: disk i at (k + (i + 1/2) / n) dt
            O[L.TKICK] = 0.5 * par[L.KICK_STEP]
        self.par, self.ipar, self.P, self.R, self.O = par, ipar, P, R, O
        self.Q = np.zeros((n, L.Q_COLS), dtype=np.int32)
        ncells = k["ncx"] * k["ncy"]
        self.head = np.full(ncells, -1, dtype=np.int32)
        self.roi_flag = np.zeros(ncells, dtype=np.int8)
        self.roi_list = np.zeros(ncells, dtype=np.int64)
        self._scratch = np.zeros(2 * ncells, dtype=np.int64)
        self.cnt = np.zeros(L.CNT_LEN, dtype=np.int64)
        self.hkey = np.empty(n + 1)
        self.hid = np.empty(n + 1, dtype=np.int32)
        self.hpos = np.empty(n + 1, dtype=np.int32)
        self.rng_state = rng.seed_state(self.seed, rng.STREAM_DYNAMICS)
        self.log = np.zeros((1024, 5))
        self.samples = np.zeros((1024, 5))
        self.V0 = float(O[L.OV])
        self.time = 0.0
        O[L.TSAMP] = spec.run.equilibration      # samples at t_start + k * sample_interval
        self.check_overlap = bool(spec.edmd.check_overlap)
        self.frame_interval = spec.edmd.frame_interval
        self.frames = {"time": [], "disks": [], "object": []}
        self.next_frame = 0.0
        initialise(self.P, self.R, self.Q, self.head, self.O, self.par, self.ipar, self.cnt, self.hkey,
                   self.hid, self.hpos, self.roi_flag, self.roi_list, self._scratch,
                   self.verts, self.normals, self.lengths, 0.0)

    # ------------------------------------------------------------------ driver protocol
    def advance(self, t_target: float) -> None:
        """Run every event before simulation time ``t_target`` (state at the stop untouched).

        Position frames (``edmd.frame_interval``) are taken by stopping at their times, which
        leaves the trajectory unchanged; with ``edmd.check_overlap`` the exact overlap check
        runs at the end and raises :class:`OverlapError`.
        """
        t_target = float(t_target)
        while self.frame_interval is not None and self.next_frame <= t_target:
            self._run_kernel(self.next_frame)
            self.time = max(self.time, self.next_frame)
            self._take_frame()
            self.next_frame += self.frame_interval
        self._run_kernel(t_target)
        self.time = max(self.time, t_target)
        if self.check_overlap:
            gap_dd, gap_obj = self.min_gaps()
            if min(gap_dd, gap_obj) < -OVERLAP_TOLERANCE * self.spec.gas.diameter:
                raise OverlapError(f"overlap at t = {self.time}: min disk-disk gap {gap_dd:.3g}, "
                                   f"min disk-object gap {gap_obj:.3g}")

    def _run_kernel(self, t_target: float, max_events: int = 2 ** 62) -> int:
        """Kernel calls until ``t_target`` (or the event budget) is reached; returns the status."""
        while True:
            status = advance(self.P, self.R, self.Q, self.head, self.O, self.par, self.ipar, self.cnt,
                             self.hkey, self.hid, self.hpos, self.roi_flag, self.roi_list,
                             self._scratch, self.verts, self.normals, self.lengths,
                             self.rng_state, self.log, self.samples, t_target, max_events)
            if status == REACHED or status == BUDGET:
                return status
            if status == LOG_FULL:
                self.log = _grown(self.log)
            elif status == SAMPLES_FULL:
                self.samples = _grown(self.samples)

    def _take_frame(self) -> None:
        self.frames["time"].append(self.time)
        self.frames["disks"].append(self.positions())
        X, Y, _ = self.object_state()
        self.frames["object"].append((X, Y))

    def counters(self) -> dict:
        """Event counts: events, collisions (disk-disk), object_collisions, ... (layout.COUNTER_NAMES)."""
        return {name: int(self.cnt[i]) for i, name in enumerate(L.COUNTER_NAMES)}

    def get_state(self) -> dict:
        """Exact copy of the full state (numpy arrays), incl. heap, RNG, logs and frames."""
        state = {name: getattr(self, name).copy() for name in _STATE_ARRAYS}
        state["log"] = self.log[: self.cnt[L.NLOG]].copy()
        state["samples"] = self.samples[: self.cnt[L.NSAMP]].copy()
        state["time"] = np.array(self.time)
        state["next_frame"] = np.array(self.next_frame)
        n = self.spec.gas.n_disks
        state["frames_time"] = np.array(self.frames["time"], dtype=float)
        state["frames_disks"] = np.array(self.frames["disks"], dtype=float).reshape(-1, n, 2)
        state["frames_object"] = np.array(self.frames["object"], dtype=float).reshape(-1, 2)
        return state

    def set_state(self, state: dict) -> None:
        """Restore a state from :meth:`get_state` (same spec and seed)."""
        for name in _STATE_ARRAYS:
            getattr(self, name)[...] = state[name]
        self.log = _with_room(np.asarray(state["log"], dtype=float).reshape(-1, 5))
        self.samples = _with_room(np.asarray(state["samples"], dtype=float).reshape(-1, 5))
        self.time = float(state["time"])
        self.next_frame = float(state["next_frame"])
        self.frames = {"time": list(state["frames_time"]), "disks": list(state["frames_disks"]),
                       "object": [tuple(p) for p in state["frames_object"]]}

    # ------------------------------------------------------------------ views
    def collision_log(self) -> np.ndarray:
        """Object collisions so far (``COLLISION_LOG_DTYPE``: time, V_before, V_after, normal)."""
        return unstructured_to_structured(self.log[: self.cnt[L.NLOG]], COLLISION_LOG_DTYPE, copy=True)

    def gas_samples(self) -> np.ndarray:
        """Gas samples so far (``SAMPLE_DTYPE``: time, sum_vx, sum_vy, sum_v2, n_dd)."""
        return unstructured_to_structured(self.samples[: self.cnt[L.NSAMP]], SAMPLE_DTYPE, copy=True)

    def kinetic_energy(self) -> float:
        """Kinetic energy of disks and object (units of T_b)."""
        v2 = float(np.sum(self.P[:, L.VX] ** 2 + self.P[:, L.VY] ** 2))
        e = 0.5 * self.spec.gas.mass * v2
        if self.body is not None:
            e += 0.5 * self.spec.object.mass * self.O[L.OV] ** 2
        return e

    def energy_ledger(self) -> dict:
        """Kinetic energy changes so far by disk-disk collisions, object collisions, bath kicks."""
        half_m = 0.5 * self.spec.gas.mass
        return {"disk_collisions": half_m * float(self.O[L.E_DD]),
                "object_collisions": half_m * float(self.O[L.E_OBJ]),
                "bath": half_m * float(self.O[L.E_BATH])}

    def momentum_x(self) -> float:
        """x-momentum of disks plus object."""
        p = self.spec.gas.mass * float(np.sum(self.P[:, L.VX]))
        if self.body is not None:
            p += self.spec.object.mass * self.O[L.OV]
        return p

    def positions(self) -> np.ndarray:
        """(N, 2) disk centres at ``time`` in [0, L) (computed, the state is not changed)."""
        t = self.time - self.O[L.TOFF]
        pos = self.P[:, [L.X, L.Y]] + self.P[:, [L.VX, L.VY]] * (t - self.P[:, [L.T]])
        return np.mod(pos, np.asarray(self.spec.gas.box))

    def velocities(self) -> np.ndarray:
        """(N, 2) disk velocities (constant between events)."""
        return self.P[:, [L.VX, L.VY]].copy()

    def object_state(self) -> tuple[float, float, float]:
        """Object (X in [0, Lx), Y, V) at ``time``."""
        t = self.time - self.O[L.TOFF]
        x = self.O[L.OX] + self.O[L.OV] * (t - self.O[L.OT])
        return float(np.mod(x, self.spec.gas.box[0])), float(self.O[L.OY]), float(self.O[L.OV])

    def min_gaps(self) -> tuple[float, float]:
        """Exact periodic overlap check at ``time``: (min disk-disk gap, min disk-object gap).

        Gaps are centre distances minus sigma (disks) and signed distances to the contact
        surface (object, inf without one); negative means overlap.
        """
        from scipy.spatial import cKDTree

        box = np.asarray(self.spec.gas.box, dtype=float)
        pos = self.positions()
        pos = np.where(pos >= box, pos - box, pos)   # np.mod can return L for tiny negatives
        sigma = self.spec.gas.diameter
        tree = cKDTree(pos, boxsize=box)
        pairs = tree.query_pairs(1.5 * sigma, output_type="ndarray")
        gap_dd = math.inf
        if len(pairs):
            d = pos[pairs[:, 0]] - pos[pairs[:, 1]]
            d -= box * np.round(d / box)
            gap_dd = float(np.min(np.hypot(d[:, 0], d[:, 1]))) - sigma
        gap_obj = math.inf
        if self.body is not None:
            X, Y, _ = self.object_state()
            rel = pos - np.array([X, Y])
            rel -= box * np.round(rel / box)
            gap_obj = float(np.min(self.body.signed_distance(rel)))
        return gap_dd, gap_obj


def _aligned_zeros(shape, align: int = 64) -> np.ndarray:
    """Float64 zeros whose rows start on ``align``-byte boundaries (a P row is one cache line)."""
    nbytes = int(np.prod(shape)) * 8
    buf = np.zeros(nbytes + align, dtype=np.uint8)
    offset = (-buf.ctypes.data) % align
    return buf[offset: offset + nbytes].view(np.float64).reshape(shape)


def _grown(buf: np.ndarray) -> np.ndarray:
    out = np.zeros((2 * len(buf), buf.shape[1]))
    out[: len(buf)] = buf
    return out


def _with_room(rows: np.ndarray) -> np.ndarray:
    out = np.zeros((max(1024, 2 * len(rows)), 5))
    out[: len(rows)] = rows
    return out


def checkpoint_meta(spec, seed: int) -> dict:
    """What identifies an EDMD run's checkpoint: spec hash, engine, seed and state layout."""
    return {"spec_hash": spec.spec_hash, "engine": "edmd", "seed": int(seed), "state_layout": L.STATE_LAYOUT}


def run(spec, *, seed: int | None = None, progress=None, checkpoint=None):
    """Run the EDMD engine on ``spec`` (Spec, preset name, TOML path or dict) -> RunResult.

    Equilibrates for ``run.equilibration``, measures over ``run.duration``; object
    observables come exactly from the collision log (eqs. "rules", "trate"), gas
    observables from samples every ``run.sample_interval``. ``progress``, ``checkpoint``: see
    :func:`granratchet_md.driver.drive`; an interrupted run returns the partial window.
    """
    spec = load_spec(spec)
    stepper = Stepper(spec, seed)
    t_start = spec.run.equilibration
    t_end = t_start + spec.run.duration
    k = stepper.knobs
    rate = spec.gas.n_disks / (2.0 * k["tau_dd"])
    chunk_time = max(spec.run.sample_interval, CHUNK_COLLISIONS / rate)
    outcome = drive(stepper, t_end, chunk_time=chunk_time, progress=progress,
                    checkpoint=checkpoint, meta=checkpoint_meta(spec, stepper.seed), label="edmd")
    t_stop = min(stepper.time, t_end)
    if t_stop <= t_start:
        raise RunInterrupted(f"interrupted at t = {t_stop:.6g}, before the measurement started (t = {t_start:.6g})")
    samples = stepper.gas_samples()
    samples = samples[(samples["time"] >= t_start) & (samples["time"] <= t_stop)]
    if len(samples) < 2:
        if outcome.interrupted:
            raise RunInterrupted(f"interrupted at t = {t_stop:.6g}, before the measured window had two samples")
        raise RuntimeError("EDMD run stopped before the measured window had two samples")
    t_stop = float(samples["time"][-1])   # an interrupted run ends at its last sample
    log = stepper.collision_log()
    before = log["time"] < t_start
    V_start = float(log["V_after"][before][-1]) if before.any() else stepper.V0
    log = log[~before & (log["time"] <= t_stop)]
    counters = stepper.counters()
    gap_dd, gap_obj = stepper.min_gaps()
    diagnostics = {"counters": counters, "bath_interval": k["bath_interval"], "tc": k["tc"],
                   "cell_size": list(k["cell_size"]), "min_gap_disks": gap_dd,
                   "min_gap_object": gap_obj if math.isfinite(gap_obj) else None,
                   "interrupted": outcome.interrupted, "resumed": outcome.resumed,
                   "kinetic_energy": stepper.kinetic_energy(), "energy_ledger": stepper.energy_ledger()}
    frames = None
    if stepper.frames["time"]:
        frames = {"time": np.array(stepper.frames["time"]), "disks": np.array(stepper.frames["disks"]),
                  "object": np.array(stepper.frames["object"]) if stepper.body is not None else None}
    return simulation_result(spec, engine="edmd", seed=stepper.seed, log=log, samples=samples,
                             t_start=t_start, t_end=t_stop, V_start=V_start,
                             events=counters["events"], wall_seconds=outcome.wall_seconds,
                             diagnostics=diagnostics, frames=frames)
