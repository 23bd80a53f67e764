"""The EDMD stepper: a spec's initial state as a :class:`layout.State`, advanced by the kernel in
chunks (the contract of :mod:`granratchet_md.stepper`)."""

from __future__ import annotations

import math

import numpy as np

from granratchet_md import rng
from granratchet_md.edmd import layout as L
from granratchet_md.edmd.cells import cell_grid, morton_order
from granratchet_md.edmd.collision import GRAZE
from granratchet_md.edmd.kernel import PREFETCH_MIN_ENTRIES, advance, initialise
from granratchet_md.edmd.placement import maxwell_scale, maxwellian, object_mask, place_disks
from granratchet_md.geometry import Body
from granratchet_md.layer import layer_thickness
from granratchet_md.records import LAYER_SAMPLE_DTYPE
from granratchet_md.reductions import total
from granratchet_md.spec import RunSpec, SpecError
from granratchet_md.stepper import Stepper as BaseStepper
from granratchet_md.timescales import stationary_gas_temperature, timescales

#: default bath interval dt = min(sqrt(epsilon tau_b tau_dd), BATH_CAP tau_b), with epsilon set by
#: the bias rule: the kicks bias T_g by ~BIAS_COEFFICIENT epsilon (T_b - T_g) (measured in the
#: benchmark's bath case: 4e-4 at epsilon = 1.6e-2, docs/edmd.md; none in an elastic gas), so
#: epsilon = min(BATH_EPSILON, BATH_BIAS T_g / (BIAS_COEFFICIENT (T_b - T_g))) keeps the bias of
#: T_g at most BATH_BIAS of it (T_g: the dilute balance's prediction)
BATH_BIAS = 1e-3
BIAS_COEFFICIENT = 0.05
BATH_EPSILON = 1.6e-2
BATH_CAP = 0.05
#: default size of a near-object kick in units of the collision cut: a kick over dt changes a
#: velocity by delta = sqrt(2 dt/tau_b) sqrt(T_b/m), and the kicks' size decides the count of the
#: collisions approaching at speeds ~delta; with delta half the cut those lie below it, and the
#: near interval is dt = (NEAR_KICK_OVER_CUT cut)^2 tau_b / 2 = 3.1e-4 tau_b at the default cut
#: 0.05 (docs/edmd.md, "The bath near the object": halving both intervals then moves no object
#: observable of the heavy and equal-mass triangles beyond its errors)
NEAR_KICK_OVER_CUT = 0.5
#: default reach of the near-object region beyond the object's contact extent, in sigma (a disk
#: slowed by a face and leaving it at ~0.3 sqrt(T_b/m) stays under the near kicks for ~15 tau
#: of its flight, longer than the bath takes to turn it back: docs/edmd.md)
NEAR_MARGIN = 5.0
#: the swap control's partners lie beyond the object's reach plus this many mean free paths
#: (they meet other disks before the object), ...
SWAP_FREE_PATHS = 2.0
#: ... but at most this fraction of the shorter box side from the object (pi 0.4^2 = half the box)
SWAP_BOX_FRACTION = 0.4
#: default TC-model time t_c in units of tau_dd
TC_FRACTION = 1e-5
#: a gap below -OVERLAP_TOLERANCE * sigma is an overlap (round-off is ~1e-13)
OVERLAP_TOLERANCE = 1e-9
#: a chunk of the driver (the unit of progress reports, Ctrl-C and checkpoints) holds about this
#: many disk-disk collisions
CHUNK_COLLISIONS = 5e5


class OverlapError(RuntimeError):
    """The runtime overlap check (``edmd.check_overlap``) found overlapping bodies."""


def edmd_parameters(spec) -> dict:
    """Resolved ``[edmd]`` knobs: bath_interval, tc, cell grid (the "auto" defaults filled in),
    the contact layer's thickness (length; None without an object).

    ``bath_interval = min(sqrt(epsilon tau_b tau_dd), BATH_CAP tau_b)`` with epsilon from the
    bias rule (:func:`bath_epsilon`); ``near_interval = (NEAR_KICK_OVER_CUT c)^2 tau_b / 2`` (c the
    collision cut, or its default if the cut is 0) within ``near_margin = NEAR_MARGIN`` sigma of an
    object with an inelastic face (none for an elastic
    object: it leaves no slowed disks, and elastic stationary states are exact for any kicks);
    ``tc = TC_FRACTION tau_dd``, tau_dd at T_g = T_b; the
    cell side follows the density and the kick rate (:func:`cells.cell_grid`, rescan ratio
    ``1 + tau_dd / bath_interval``).
    """
    ts = timescales(spec, T_g=spec.bath.temperature)
    knobs = spec.edmd
    bath_interval = near_interval = None
    if spec.bath.enabled:
        tau_b = spec.bath.relaxation_time
        bath_interval = knobs.bath_interval or min(math.sqrt(bath_epsilon(spec) * tau_b * ts.tau_dd), BATH_CAP * tau_b)
        inelastic = spec.object is not None and min(spec.object.restitution_left, spec.object.restitution_right) < 1.0
        if spec.object is not None and (knobs.near_interval or inelastic):
            near_interval = knobs.near_interval or near_kick_interval(spec)
            near_interval = None if near_interval >= bath_interval else near_interval
    near_margin = knobs.near_margin or NEAR_MARGIN
    tc = knobs.tc if knobs.tc is not None else TC_FRACTION * ts.tau_dd
    rescan_ratio = 1.0 if bath_interval is None else 1.0 + ts.tau_dd / bath_interval
    ncx, ncy = cell_grid(spec.gas.box, spec.gas.diameter, spec.gas.number_density, knobs.cell_size,
                         rescan_ratio)
    return {"bath_interval": bath_interval, "near_interval": near_interval, "near_margin": near_margin,
            "tc": tc, "ncx": ncx, "ncy": ncy, "swap_distance": swap_distance(spec),
            "contact_layer": layer_thickness(spec),
            "cell_size": (spec.gas.box[0] / ncx, spec.gas.box[1] / ncy), "tau_dd": ts.tau_dd}


def near_kick_interval(spec) -> float:
    """The default near-object kick interval (time units): a kick of NEAR_KICK_OVER_CUT times the
    collision cut, ``(NEAR_KICK_OVER_CUT c)^2 tau_b / 2`` with c in units of sqrt(T_b/m)."""
    cut = spec.run.collision_cut or RunSpec.collision_cut
    return 0.5 * (NEAR_KICK_OVER_CUT * cut) ** 2 * spec.bath.relaxation_time


def swap_distance(spec) -> float | None:
    """The partners' distance of the swap control (length; None without it): ``[edmd]
    swap_distance``, or the object's reach (farthest contact point from its reference point) plus
    SWAP_FREE_PATHS mean free paths ``1 / (2 sqrt(2) n sigma)``, at most SWAP_BOX_FRACTION of the
    shorter box side (so that half the box holds partners)."""
    if not spec.edmd.molecular_chaos:
        return None
    if spec.edmd.swap_distance is not None:
        return spec.edmd.swap_distance
    body = Body.from_spec(spec)
    reach = float(np.hypot(body.vertices[:, 0], body.vertices[:, 1]).max()) + body.r_e
    free_path = 1.0 / (2.0 * math.sqrt(2.0) * spec.gas.number_density * spec.gas.diameter)
    return min(reach + SWAP_FREE_PATHS * free_path, SWAP_BOX_FRACTION * min(spec.gas.box))


def bath_epsilon(spec) -> float:
    """epsilon of the default bath interval: the T_g bias of the kicks at most BATH_BIAS."""
    T_b = spec.bath.temperature
    T_g = stationary_gas_temperature(spec) or T_b
    if T_g >= T_b:
        return BATH_EPSILON
    return min(BATH_EPSILON, BATH_BIAS * T_g / (BIAS_COEFFICIENT * (T_b - T_g)))


def _constants(spec, knobs: dict, body) -> tuple[np.ndarray, np.ndarray]:
    """``par`` and ``ipar``: the box, cells, restitutions, bath kicks and the body's extent."""
    gas, bath = spec.gas, spec.bath
    par = np.zeros(L.PAR_LEN)
    ipar = np.zeros(L.IPAR_LEN, dtype=np.int64)
    par[L.LX], par[L.LY] = gas.box
    par[L.WX], par[L.WY] = knobs["cell_size"]
    par[L.SIGMA2] = gas.diameter ** 2
    par[L.ALPHA_DD] = gas.restitution
    par[L.TC] = knobs["tc"]
    par[L.SAMPLE_DT] = spec.run.sample_interval
    par[L.T_START] = spec.run.equilibration
    par[L.V_MIN] = GRAZE * maxwell_scale(bath.temperature, gas.mass)
    par[L.MARGIN] = max(knobs["cell_size"])
    ipar[L.NCX], ipar[L.NCY] = knobs["ncx"], knobs["ncy"]
    ipar[L.PREFETCH] = gas.n_disks + 1 >= PREFETCH_MIN_ENTRIES
    if knobs["swap_distance"] is not None:
        ipar[L.SWAP] = 1
        par[L.SWAP_R2] = knobs["swap_distance"] ** 2
    if body is not None:
        xmin, xmax, ymin, ymax = body.contact_extent
        if (xmax - xmin) + 2 * par[L.MARGIN] + 2 * par[L.WX] > par[L.LX] or \
                (ymax - ymin) + 2 * par[L.MARGIN] + 2 * par[L.WY] > par[L.LY]:
            raise SpecError("object", "too large for the box: EDMD needs its contact surface "
                            "plus two cells on each side within one period")
        ipar[L.HAS_OBJ] = 1
        par[L.EPS2] = spec.mass_ratio
        par[L.R_E] = body.r_e
        par[L.ALPHA_L], par[L.ALPHA_R] = body.alpha_left, body.alpha_right
        par[L.EXT_XMIN], par[L.EXT_XMAX], par[L.EXT_YMIN], par[L.EXT_YMAX] = xmin, xmax, ymin, ymax
        par[L.LAYER_H] = knobs["contact_layer"]
    if knobs["bath_interval"] is not None:
        dt = knobs["bath_interval"]
        ipar[L.HAS_BATH] = 1
        par[L.BATH_DT] = dt
        par[L.BATH_A] = math.exp(-dt / bath.relaxation_time)
        par[L.BATH_B] = math.sqrt(bath.temperature / gas.mass * -math.expm1(-2.0 * dt / bath.relaxation_time))
        par[L.KICK_STEP] = dt / gas.n_disks   # staggered phases: disk i at (k + (i + 1/2) / n) dt
        near = knobs["near_interval"]
        if near is not None and body is not None:
            par[L.NEAR_DT] = near
            par[L.NEAR_A] = math.exp(-near / bath.relaxation_time)
            par[L.NEAR_B] = math.sqrt(bath.temperature / gas.mass * -math.expm1(-2.0 * near / bath.relaxation_time))
            par[L.NEAR_MARGIN] = knobs["near_margin"] * gas.diameter
    return par, ipar


def _initial_disks(spec, knobs: dict, body, O, init) -> tuple[np.ndarray, np.ndarray]:
    """``P`` (positions in Morton order, Maxwellian velocities at T_b) and ``R``."""
    gas = spec.gas
    n, box = gas.n_disks, gas.box
    outside = object_mask(body, (O[L.OX], O[L.OY]), box) if body is not None else None
    pos = place_disks(n, box, gas.diameter, init, outside)
    pos = pos[morton_order(pos, box, max(knobs["cell_size"]))]
    vel = maxwellian(init, n, maxwell_scale(spec.bath.temperature, gas.mass))
    P = _aligned_zeros((n, L.P_COLS))
    P[:, L.X], P[:, L.Y] = pos[:, 0], pos[:, 1]
    P[:, L.VX], P[:, L.VY] = vel[:, 0], vel[:, 1]
    R = np.zeros((n, L.R_COLS))
    R[:, L.TLAST] = -np.inf
    return P, R


def initial_state(spec, seed: int, knobs: dict, body, object_position=None) -> L.State:
    """The state at t = 0 for ``seed`` (stream ``rng.STREAM_INIT`` places the disks and draws the
    velocities; ``rng.STREAM_DYNAMICS`` drives the bath), events predicted and in the heap."""
    n = spec.gas.n_disks
    par, ipar = _constants(spec, knobs, body)
    O = np.zeros(L.O_LEN)
    O[L.OX], O[L.OY] = (0.5 * par[L.LX], 0.5 * par[L.LY]) if object_position is None else object_position
    init = rng.seed_state(seed, rng.STREAM_INIT)
    P, R = _initial_disks(spec, knobs, body, O, init)
    if body is not None:
        O[L.OV] = maxwell_scale(spec.bath.temperature, spec.object.mass) * rng.normal(init)
    O[L.TKICK] = 0.5 * par[L.KICK_STEP] if ipar[L.HAS_BATH] else np.inf
    O[L.TNEAR] = 0.5 * par[L.NEAR_DT] if par[L.NEAR_DT] > 0.0 else np.inf
    O[L.TSAMP] = spec.run.equilibration      # samples at t_start + k * sample_interval
    ncells = knobs["ncx"] * knobs["ncy"]
    s = L.State(P=P, R=R, Q=np.zeros((n, L.Q_COLS), dtype=np.int32), head=np.full(ncells, -1, dtype=np.int32),
                O=O, par=par, ipar=ipar, cnt=np.zeros(L.CNT_LEN, dtype=np.int64), hkey=np.empty(n + 1),
                hid=np.empty(n + 1, dtype=np.int32), hpos=np.empty(n + 1, dtype=np.int32),
                roi_flag=np.zeros(ncells, dtype=np.int8), roi_list=np.zeros(ncells, dtype=np.int64),
                scratch=np.zeros(2 * ncells, dtype=np.int64), near_flag=np.zeros(ncells, dtype=np.int8),
                near_list=np.zeros(ncells, dtype=np.int64),
                verts=np.ascontiguousarray(body.vertices) if body is not None else np.zeros((2, 2)),
                normals=np.ascontiguousarray(body.normals) if body is not None else np.zeros((2, 2)),
                lengths=np.ascontiguousarray(body.edge_lengths) if body is not None else np.zeros(2),
                rng_state=rng.seed_state(seed, rng.STREAM_DYNAMICS))
    initialise(s, 0.0)
    return s


class Stepper(BaseStepper):
    """Exact event-driven dynamics of a spec, advanced in chunks (the contract of
    :mod:`granratchet_md.stepper`).

    The checkpoint holds every array of the dynamics, the heap and the RNG included, so a
    restored stepper continues bit-identically.
    """

    STATE_LAYOUT = L.STATE_LAYOUT
    CHECKPOINT_ARRAYS = ("P", "R", "Q", "head", "O", "cnt", "hkey", "hid", "hpos", "roi_flag", "roi_list",
                         "near_flag", "near_list", "rng_state")
    LOG_FILL, SAMPLE_FILL, SAMPLE_BASE = L.NLOG, L.NSAMP, L.SBASE
    SAMPLE_DTYPE = LAYER_SAMPLE_DTYPE
    HAS_POSITIONS = True

    def __init__(self, spec, seed: int | None = None, object_position=None):
        """``seed``: of every random stream (None: ``run.seed``); ``object_position``: initial
        (X, Y) of the object (default: the box centre)."""
        self.object_position = object_position
        self.knobs = edmd_parameters(spec)
        super().__init__(spec, seed)

    def initial_state(self) -> L.State:
        return initial_state(self.spec, self.seed, self.knobs, self.body, self.object_position)

    def run_kernel(self, t_target: float) -> int:
        return advance(self.state, self.log.array, self.samples.array, t_target)

    def window_start_velocities(self) -> np.ndarray:
        return self.state.O[L.V_START: L.V_START + 1].copy()

    def chunk_time(self) -> float:
        """About CHUNK_COLLISIONS disk-disk collisions (at least one sample interval)."""
        rate = self.spec.gas.n_disks / (2.0 * self.knobs["tau_dd"])
        return max(self.spec.run.sample_interval, CHUNK_COLLISIONS / rate)

    def check(self) -> None:
        """A non-finite velocity (of a disk or the object) raises FloatingPointError: events
        with NaN times never happen, so the run would go on with garbage instead of stopping;
        with ``edmd.check_overlap`` the exact overlap check raises :class:`OverlapError`."""
        cause = self._nonfinite()
        if cause:
            raise FloatingPointError(cause)
        if self.spec.edmd.check_overlap:
            gap_dd, gap_obj = self.min_gaps()
            if min(gap_dd, gap_obj) < -OVERLAP_TOLERANCE * self.spec.gas.diameter:
                raise OverlapError(f"overlap at t = {self.time}: min disk-disk gap {gap_dd:.3g}, "
                                   f"min disk-object gap {gap_obj:.3g}")

    def nonfinite_cause(self) -> str:
        return self._nonfinite() or f"EDMD: a non-finite velocity at t = {self.time}"

    def _nonfinite(self) -> str:
        """The error naming the first disk (or the object) whose velocity is not finite; ''."""
        P, O = self.state.P, self.state.O
        bad = np.flatnonzero(~np.isfinite(P[:, L.VX]) | ~np.isfinite(P[:, L.VY]))
        if len(bad) or not math.isfinite(O[L.OV]):
            who = f"disk {bad[0]}" if len(bad) else "the object"
            return f"EDMD: a non-finite velocity ({who}) at t = {self.time}"
        return ""

    def counters(self) -> dict:
        """Event counts (layout.COUNTER_SLOTS): events (popped from the calendar), collisions
        (disk-disk), object_collisions, bath_kicks (of single disks, near_kicks among them), ..."""
        return {name: int(self.state.cnt[slot]) for name, slot in L.COUNTER_SLOTS.items()}

    def diagnostics(self) -> dict:
        """Counters, the resolved knobs, and the checks: the exact overlap check and the energy ledger."""
        gap_dd, gap_obj = self.min_gaps()
        k = self.knobs
        return {"counters": self.counters(),
                "knobs": {"bath_interval": k["bath_interval"], "near_interval": k["near_interval"],
                          "near_margin": k["near_margin"] if k["near_interval"] else None, "tc": k["tc"],
                          "cell_size": list(k["cell_size"]), "swap_distance": k["swap_distance"],
                          "contact_layer": k["contact_layer"]},
                "checks": {"min_gap_disks": gap_dd, "min_gap_object": gap_obj if math.isfinite(gap_obj) else None,
                           "kinetic_energy": self.kinetic_energy(), "energy_ledger": self.energy_ledger(),
                           "final_velocity_kurtosis": self.velocity_kurtosis()}}

    def frame(self) -> dict:
        """Disk centres and the object's (X, Y) now (``RunResult.frames``)."""
        X, Y, _ = self.object_state()
        return {"disks": self.positions(), "object": (X, Y) if self.body is not None else None}

    # ------------------------------------------------------------------ views (no state change)
    def kinetic_energy(self) -> float:
        """Kinetic energy of disks and object (units of T_b)."""
        P, O = self.state.P, self.state.O
        e = 0.5 * self.spec.gas.mass * total(P[:, L.VX] * P[:, L.VX] + P[:, L.VY] * P[:, L.VY])
        if self.body is not None:
            e += 0.5 * self.spec.object.mass * O[L.OV] ** 2
        return e

    def energy_ledger(self) -> dict:
        """Kinetic energy changes so far by disk-disk collisions, object collisions, bath kicks."""
        half_m, O = 0.5 * self.spec.gas.mass, self.state.O
        return {"disk_collisions": half_m * float(O[L.E_DD]), "object_collisions": half_m * float(O[L.E_OBJ]),
                "bath": half_m * float(O[L.E_BATH])}

    def momentum_x(self) -> float:
        """x-momentum of disks plus object."""
        p = self.spec.gas.mass * total(self.state.P[:, L.VX])
        if self.body is not None:
            p += self.spec.object.mass * self.state.O[L.OV]
        return p

    def positions(self) -> np.ndarray:
        """(N, 2) disk centres at ``time`` in [0, L) (computed, the state is not changed)."""
        P, O = self.state.P, self.state.O
        t = self.time - O[L.TOFF]
        pos = P[:, [L.X, L.Y]] + P[:, [L.VX, L.VY]] * (t - P[:, [L.T]])
        return np.mod(pos, np.asarray(self.spec.gas.box))

    def velocities(self) -> np.ndarray:
        """(N, 2) disk velocities (constant between events)."""
        return self.state.P[:, [L.VX, L.VY]].copy()

    def object_state(self) -> tuple[float, float, float]:
        """Object (X in [0, Lx), Y, V) at ``time``."""
        O = self.state.O
        x = O[L.OX] + O[L.OV] * (self.time - O[L.TOFF] - O[L.OT])
        return float(np.mod(x, self.spec.gas.box[0])), float(O[L.OY]), float(O[L.OV])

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
        pairs = cKDTree(pos, boxsize=box).query_pairs(1.5 * sigma, output_type="ndarray")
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
