"""The DSMC stepper: a spec's initial state as a :class:`layout.State`, advanced by the kernel in
chunks (the contract of :mod:`granratchet_md.stepper`)."""

from __future__ import annotations

import math

import numpy as np

from granratchet_md import rng
from granratchet_md.layer import henderson_contact, wall_contact
from granratchet_md.reductions import column_means
from granratchet_md.stepper import Stepper as BaseStepper
from granratchet_md.timescales import timescales

from . import bath as B
from . import kernel as K
from . import layout as L
from . import speed_tree

#: logged object collisions between two takes of the window statistics inside a chunk
#: (:meth:`Stepper.take_time`): 65536 rows are 5 MB, a log buffer that stays in the L3 cache
#: (at K = 1024 the kernel takes 11-21 % less time than with takes per chunk, 80-100 MB; takes
#: of 4096 or 16384 rows are slower again: the statistics between them evict the kernel's
#: arrays; ``benchmarks/dsmc_test_objects.py --objects 1024 --duration 2e4 --repeat 4
#: --take-rows 4096 16384 65536 1e12``)
TAKE_ROWS = 65536
#: candidates per chunk (a chunk is the unit of progress reports, Ctrl-C and checkpoints)
CANDIDATES_PER_CHUNK = 2.0e7
#: and at most this many object candidates: ~1e6 logged collisions, whose buffer (80 MB) stays
#: in memory until the chunk ends (with 1024 test objects 2e7 candidates held 2e6 of them)
OBJECT_CANDIDATES_PER_CHUNK = 5.0e6
#: the speed quantum q of the objects' majorants (:mod:`dsmc.speed_tree`), in units of
#: sqrt(T_b/m), rounded down to a power of two (so that |V| / q is a product): each object's
#: majorant exceeds c0 + |V_k| by less than q
SPEED_QUANTUM = 2.0 ** -20
#: the impact table of a gas without object (never sampled: its candidate rate is 0)
NO_BODY_TABLE = np.array([1.0, 0.0, 1.0, 1.0, 1.0, 0.0, 0.0, 1.0])


def n_sample_intervals(duration: float, dt: float) -> int:
    """K: samples at t_start + k dt (k < K) and at t_end; the last interval may be shorter."""
    q = duration / dt
    return max(1, int(round(q)) if abs(q - round(q)) < 1e-9 * max(q, 1.0) else int(math.ceil(q)))


#: the default split step of a gas held at rest, in units of tau_dd(T_b)
REST_STEP_FRACTION = 0.5


def split_step(spec) -> float | None:
    """The split bath's step h (None: the exact lazy bath, or no bath): ``[dsmc] bath_step``; a
    gas held at rest (``gas_at_rest``) needs the split bath, by default at h = tau_dd(T_b)/2
    (T_g bias below 0.1 %: docs/dsmc.md)."""
    if not spec.bath.enabled:
        return None
    if spec.dsmc.bath_step is None and spec.dsmc.gas_at_rest:
        return REST_STEP_FRACTION * timescales(spec, T_g=spec.bath.temperature).tau_dd
    return spec.dsmc.bath_step


def constants(spec, body, chi_dd: float, chi_wall: float) -> np.ndarray:
    """``par``: the gas, the bath (exact lazy OU, or the split step), the rates and the window."""
    gas, bath, run = spec.gas, spec.bath, spec.run
    n = gas.n_disks
    p = np.zeros(L.N_PAR)
    p[L.P_N] = n
    p[L.P_MASS] = gas.mass
    p[L.P_ALPHA_DD] = gas.restitution
    p[L.P_TB_M] = bath.temperature / gas.mass
    bath_step = split_step(spec)
    p[L.P_AT_REST] = bool(spec.dsmc.gas_at_rest)
    if bath_step is None:
        p[L.P_GAMMA] = bath.gamma          # exact lazy OU (0: bath off)
    else:                                  # Strang splitting: OU(h) kicks of every disk
        p[L.P_KICK_H] = bath_step
        p[L.P_KICK_A] = math.exp(-bath.gamma * bath_step)
        p[L.P_KICK_S] = math.sqrt(p[L.P_TB_M] * -math.expm1(-2.0 * bath.gamma * bath_step))
    objects = spec.dsmc.test_objects if body is not None else 0
    p[L.P_EPS2] = spec.mass_ratio if body is not None else 0.0
    p[L.P_RATE_DD] = gas.diameter * n * (n - 1) * chi_dd / gas.area
    p[L.P_RATE_OBJ] = body.impact_width * n * chi_wall / gas.area if body is not None else 0.0
    p[L.P_OBJECTS] = objects
    p[L.P_QUANTUM] = 2.0 ** math.floor(math.log2(SPEED_QUANTUM * math.sqrt(p[L.P_TB_M])))
    p[L.P_TREE_TOP] = speed_tree.top_power(max(objects, 1))
    p[L.P_REACTION] = objects == 1
    p[L.P_K] = spec.dsmc.majorant_factor
    p[L.P_T_START] = run.equilibration
    p[L.P_T_END] = run.equilibration + run.duration
    p[L.P_DT_SAMPLE] = run.sample_interval
    p[L.P_REBASE] = 20.0
    p[L.P_N_INTERVALS] = n_sample_intervals(run.duration, run.sample_interval)
    p[L.P_PREFETCH] = n >= L.PREFETCH_MIN_DISKS
    return p


def initial_state(spec, seed: int, body, par) -> L.State:
    """Maxwellian gas at T_b and each object's V Maxwellian at T_b / M (stream
    ``rng.STREAM_INIT``), the first candidate time drawn from the dynamics' stream
    ``rng.STREAM_DYNAMICS``."""
    init = rng.seed_state(seed, rng.STREAM_INIT)
    sc, cnt, _ = L.new_arrays()
    objects = int(par[L.P_OBJECTS])
    s = L.State(gas=np.empty((spec.gas.n_disks, 3)), sc=sc, cnt=cnt, par=par,
                rng=rng.seed_state(seed, rng.STREAM_DYNAMICS),
                table=body.impact_table if body is not None else NO_BODY_TABLE,
                V=np.zeros(max(objects, 1)), V_start=np.full(max(objects, 1), math.nan),
                seen=np.zeros((spec.gas.n_disks if objects else 0, (objects + 63) // 64), dtype=np.uint64),
                speed_tree=np.zeros(max(objects, 1) + 1, dtype=np.int64))
    B.fill_maxwellian(s.gas, init, math.sqrt(par[L.P_TB_M]))
    if par[L.P_AT_REST]:
        s.gas[:, :2] -= column_means(s.gas[:, :2])
    for k in range(objects):
        s.V[k] = rng.normal(init) * math.sqrt(spec.bath.temperature / spec.object.mass)
    cnt[L.C_RING: L.C_RING + 2 * L.PREFETCH_DEPTH] = -1
    B.rebase(s.gas, sc, par, 0.0)
    K.refresh_bounds(sc, par, 0.0)
    sc[L.S_T_NEXT] = rng.exponential(s.rng) / total_rate(s)
    return s


def total_rate(s: L.State) -> float:
    """Current candidate rate R = R_dd + R_obj (1/time)."""
    return float(K.candidate_rate(s.sc, s.par, s.speed_tree, s.V))


class Stepper(BaseStepper):
    """DSMC of ``spec`` with ``seed``: a homogeneous gas of N velocities plus the velocities V of
    K objects (the contract of :mod:`granratchet_md.stepper`)."""

    STATE_LAYOUT = L.STATE_LAYOUT
    CHECKPOINT_ARRAYS = ("gas", "sc", "cnt", "rng", "V", "V_start", "seen")
    LOG_FILL, SAMPLE_FILL, SAMPLE_BASE = L.C_NLOG, L.C_SAMPLE, L.C_SAMPLE_BASE
    LOG_ROWS, SAMPLE_ROWS = 1 << 16, 1 << 14

    def __init__(self, spec, seed: int | None = None):
        """``seed``: of every random stream (None: ``run.seed``)."""
        if spec.gas.n_disks < 2:
            raise ValueError("DSMC needs at least two disks")
        phi = spec.gas.packing_fraction
        self.chi_dd = henderson_contact(phi) if spec.dsmc.enskog else 1.0
        self.chi_wall = wall_contact(phi) if spec.dsmc.enskog else 1.0
        self.bath_step = split_step(spec)
        super().__init__(spec, seed)

    def initial_state(self) -> L.State:
        return initial_state(self.spec, self.seed, self.body, constants(self.spec, self.body, self.chi_dd,
                                                                         self.chi_wall))

    def run_kernel(self, t_target: float) -> int:
        return K.advance(self.state, self.log.array, self.samples.array, t_target)

    def window_start_velocities(self) -> np.ndarray:
        return self.state.V_start.copy()

    def chunk_time(self) -> float:
        """About CANDIDATES_PER_CHUNK candidates, of them at most OBJECT_CANDIDATES_PER_CHUNK
        object candidates (at most the whole run)."""
        t_end = self.spec.run.equilibration + self.spec.run.duration
        s = self.state
        rate = total_rate(s)
        object_rate = rate - float(s.par[L.P_RATE_DD] * s.sc[L.S_G_MAX])
        by_objects = OBJECT_CANDIDATES_PER_CHUNK / object_rate if object_rate > 0.0 else math.inf
        return min(t_end, CANDIDATES_PER_CHUNK / rate, by_objects)

    def take_time(self) -> float:
        """About TAKE_ROWS logged object collisions, from the object candidates' rate and their
        acceptance so far (1/4 before any candidate): their rows (80 bytes each) stay in cache
        until the window takes them (a log buffer that outgrows the caches slows every object
        candidate that writes into it); inf without objects."""
        s = self.state
        object_rate = total_rate(s) - float(s.par[L.P_RATE_DD] * s.sc[L.S_G_MAX])
        if object_rate <= 0.0:
            return math.inf
        candidates, collisions = int(s.cnt[L.C_CAND_OBJ]), int(s.cnt[L.C_COLL_OBJ])
        acceptance = collisions / candidates if candidates else 0.25
        return TAKE_ROWS / (object_rate * max(acceptance, 1e-3))

    def nonfinite_cause(self) -> str:
        """Names the first disk (or object) whose velocity is not finite."""
        gas, V = self.state.gas, self.state.V
        bad = np.flatnonzero(~np.isfinite(gas[:, 0]) | ~np.isfinite(gas[:, 1]))
        bad_V = np.flatnonzero(~np.isfinite(V))
        who = f"disk {bad[0]}" if len(bad) else f"object {bad_V[0]}" if len(bad_V) else "a velocity"
        return (f"DSMC: a non-finite velocity ({who}) made the next candidate time NaN at "
                f"t = {self.state.sc[L.S_TIME]}")

    def counters(self) -> dict:
        """Event counts: collisions (disk-disk), object_collisions, bath_kicks (of single disks:
        N per split-bath kick; 0 with the exact lazy bath, which has none), candidates and
        bound violations (disk-disk and object), rebases of the lazy bath's sums."""
        c, n = self.state.cnt, self.spec.gas.n_disks
        return {"collisions": int(c[L.C_COLL_DD]), "object_collisions": int(c[L.C_COLL_OBJ]),
                "bath_kicks": n * int(c[L.C_KICK]),
                "candidates": int(c[L.C_CAND_DD] + c[L.C_CAND_OBJ]),
                "disk_candidates": int(c[L.C_CAND_DD]), "object_candidates": int(c[L.C_CAND_OBJ]),
                "disk_violations": int(c[L.C_VIOL_DD]), "object_violations": int(c[L.C_VIOL_OBJ]),
                "rebases": int(c[L.C_REBASES])}

    def diagnostics(self) -> dict:
        """Counters, the knobs (time scheme, Enskog factors) and the checks: acceptance, bound
        violations and the final velocity kurtosis."""
        c = self.counters()
        cand_dd, cand_obj = max(c["disk_candidates"], 1), max(c["object_candidates"], 1)
        scheme = ("exact: uniformisation + lazy exact Ornstein-Uhlenbeck bath" if self.bath_step is None
                  else f"Strang splitting of the bath, step {self.bath_step}")
        return {"counters": c,
                "knobs": {"time_scheme": scheme, "enskog_chi_dd": self.chi_dd, "enskog_chi_wall": self.chi_wall,
                          "majorant_factor": self.spec.dsmc.majorant_factor},
                "checks": {"disk_acceptance": c["collisions"] / cand_dd,
                           "object_acceptance": c["object_collisions"] / cand_obj,
                           "disk_violation_fraction": c["disk_violations"] / cand_dd,
                           "object_violation_fraction": c["object_violations"] / cand_obj,
                           "final_velocity_kurtosis": self.velocity_kurtosis()}}

    # ------------------------------------------------------------------ views (no state change)
    @property
    def V(self) -> float:
        """The (first) object's velocity now."""
        return float(self.state.V[0])

    def velocities(self) -> np.ndarray:
        """(N, 2) disk velocities at the current time: a draw of the lazily updated disks from a
        copy of the state (the same draw every call; the stepper's state is not touched)."""
        s = self.state
        gas, sc = s.gas.copy(), s.sc.copy()
        B.synchronise(gas, sc, s.par, s.rng.copy())
        return gas[:, :2]
