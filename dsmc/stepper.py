"""The DSMC state and its stepper (the protocol of :func:`granratchet_md.driver.drive`).

State: ``gas`` (N, 3) rows ``v_x, v_y, w`` (one row per disk, see :mod:`dsmc.kernel`), the
scalar slots ``sc`` (time, next candidate time, V, majorants, gas sums), the counters ``cnt``,
the xoshiro state ``rng`` and the object collision log and gas samples recorded so far. All of
it is plain numpy arrays, so a checkpoint is exact and a resumed run continues bit-identically.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.lib.recfunctions import unstructured_to_structured

from granratchet_md import rng
from granratchet_md.geometry import Body
from granratchet_md.observables import SAMPLE_DTYPE
from granratchet_md.results import COLLISION_LOG_DTYPE

from . import kernel as K

LOG_BUFFER = 1 << 16
SAMPLE_BUFFER = 1 << 14


def henderson_contact(phi: float) -> float:
    """Henderson's hard-disk contact value g(sigma) = (1 - 7 phi/16) / (1 - phi)^2."""
    return (1.0 - 7.0 * phi / 16.0) / (1.0 - phi) ** 2


def wall_contact(phi: float) -> float:
    """Contact density at a flat hard wall over n: the pressure factor Z = 1 + 2 phi g(sigma)
    (contact theorem), = (1 + phi^2/8) / (1 - phi)^2 with Henderson's g(sigma)."""
    return 1.0 + 2.0 * phi * henderson_contact(phi)


def n_sample_intervals(duration: float, dt: float) -> int:
    """K: samples at t_start + k dt (k < K) and at t_end; the last interval may be shorter."""
    q = duration / dt
    return max(1, int(round(q)) if abs(q - round(q)) < 1e-9 * max(q, 1.0) else int(math.ceil(q)))


class DsmcStepper:
    """DSMC of ``spec`` with ``seed``: homogeneous gas of N velocities plus the object velocity V."""

    def __init__(self, spec, seed: int):
        gas, bath, run = spec.gas, spec.bath, spec.run
        n = gas.n_disks
        if n < 2:
            raise ValueError("DSMC needs at least two disks")
        self.spec, self.seed = spec, int(seed)
        body = Body.from_spec(spec)
        self.body = body
        phi = gas.packing_fraction
        self.chi_dd = henderson_contact(phi) if spec.dsmc.enskog else 1.0
        self.chi_wall = wall_contact(phi) if spec.dsmc.enskog else 1.0
        self.t_start = run.equilibration
        self.t_end = run.equilibration + run.duration
        self.sc, self.cnt, self.par = K.new_arrays()
        p = self.par
        p[K.P_N] = n
        p[K.P_MASS] = gas.mass
        p[K.P_ALPHA_DD] = gas.restitution
        p[K.P_TB_M] = bath.temperature / gas.mass
        self.bath_step = spec.dsmc.bath_step if bath.enabled else None
        if self.bath_step is None:
            p[K.P_GAMMA] = bath.gamma          # exact lazy OU (0: bath off)
        else:                                  # Strang splitting: OU(h) kicks of every disk
            h = self.bath_step
            p[K.P_KICK_H] = h
            p[K.P_KICK_A] = math.exp(-bath.gamma * h)
            p[K.P_KICK_S] = math.sqrt(p[K.P_TB_M] * -math.expm1(-2.0 * bath.gamma * h))
        p[K.P_EPS2] = spec.mass_ratio if body is not None else 0.0
        p[K.P_RATE_DD] = gas.diameter * n * (n - 1) * self.chi_dd / gas.area
        p[K.P_RATE_OBJ] = body.perimeter * n * self.chi_wall / gas.area if body is not None else 0.0
        p[K.P_K] = spec.dsmc.majorant_factor
        p[K.P_T_START] = self.t_start
        p[K.P_T_END] = self.t_end
        p[K.P_DT_SAMPLE] = run.sample_interval
        p[K.P_REBASE] = 20.0
        p[K.P_N_INTERVALS] = n_sample_intervals(run.duration, run.sample_interval)
        self.table = body.surface_table if body is not None else np.array([1.0, 0.0, 1.0, 1.0, 1.0, 0.0, 1.0])
        self._log_buf = np.zeros((LOG_BUFFER, 5))
        self._sample_buf = np.zeros((SAMPLE_BUFFER, 5))
        self._initial_state()

    def _initial_state(self):
        """Maxwellian gas at T_b (and V Maxwellian at T_b / M), first candidate time drawn."""
        spec, n = self.spec, int(self.par[K.P_N])
        init = rng.seed_state(self.seed, rng.STREAM_INIT)
        self.gas = np.empty((n, 3))
        K.fill_maxwellian(self.gas, init, math.sqrt(self.par[K.P_TB_M]))
        self.sc[:] = 0.0
        self.sc[K.S_V] = rng.normal(init) * math.sqrt(spec.bath.temperature / spec.object.mass) \
            if self.body is not None else 0.0
        self.sc[K.S_V_START] = math.nan
        self.cnt[:] = 0
        self.cnt[K.C_RING:] = -1
        self.rng = rng.seed_state(self.seed, rng.STREAM_DYNAMICS)
        K.resum(self.gas, self.sc, self.par, 0.0)
        K.refresh_bounds(self.sc, self.par, 0.0)
        self.sc[K.S_T_NEXT] = rng.exponential(self.rng) / self.total_rate()
        self._logs, self._samples = [], []

    # ------------------------------------------------------------------ driver protocol
    @property
    def time(self) -> float:
        return float(self.sc[K.S_TIME])

    def total_rate(self) -> float:
        """Current candidate rate R = R_dd + R_obj (1/time)."""
        return float(self.par[K.P_RATE_DD] * self.sc[K.S_G_MAX] + self.par[K.P_RATE_OBJ] * self.sc[K.S_W_MAX])

    def advance(self, t_target: float) -> None:
        """Run the kernel until simulation time ``t_target`` (chunking never changes the trajectory)."""
        while True:
            n_log, n_samples, done = K.advance(self.gas, self.sc, self.cnt, self.par, self.rng,
                                               self.table, float(t_target), self._log_buf, self._sample_buf)
            if n_log:
                self._logs.append(self._log_buf[:n_log].copy())
            if n_samples:
                self._samples.append(self._sample_buf[:n_samples].copy())
            if done:
                return

    def counters(self) -> dict:
        c = self.cnt
        return {"events": int(c[K.C_CAND_DD] + c[K.C_CAND_OBJ]),
                "collisions": int(c[K.C_COLL_DD] + c[K.C_COLL_OBJ]),
                "disk_collisions": int(c[K.C_COLL_DD]), "object_collisions": int(c[K.C_COLL_OBJ]),
                "disk_candidates": int(c[K.C_CAND_DD]), "object_candidates": int(c[K.C_CAND_OBJ]),
                "disk_violations": int(c[K.C_VIOL_DD]), "object_violations": int(c[K.C_VIOL_OBJ]),
                "resums": int(c[K.C_REBASES]), "bath_kicks": int(c[K.C_KICK])}

    def get_state(self) -> dict:
        return {"gas": self.gas.copy(), "sc": self.sc.copy(), "cnt": self.cnt.copy(),
                "rng": self.rng.copy(), "log": self._raw(self._logs), "samples": self._raw(self._samples)}

    def set_state(self, state: dict) -> None:
        if state["gas"].shape != self.gas.shape:
            raise ValueError("checkpoint has a different number of disks")
        self.gas = np.array(state["gas"], dtype=float)
        self.sc = np.array(state["sc"], dtype=float)
        self.cnt = np.array(state["cnt"], dtype=np.int64)
        self.rng = np.array(state["rng"], dtype=np.uint64)
        self._logs = [np.array(state["log"], dtype=float).reshape(-1, 5)]
        self._samples = [np.array(state["samples"], dtype=float).reshape(-1, 5)]

    # ------------------------------------------------------------------ outputs
    @staticmethod
    def _raw(chunks) -> np.ndarray:
        return np.concatenate(chunks) if chunks else np.zeros((0, 5))

    @property
    def log(self) -> np.ndarray:
        """Object collision log of the measured window (``COLLISION_LOG_DTYPE``)."""
        return unstructured_to_structured(self._raw(self._logs), COLLISION_LOG_DTYPE, copy=True)

    @property
    def samples(self) -> np.ndarray:
        """Gas samples of the measured window (``SAMPLE_DTYPE``; sums are conditional expectations)."""
        return unstructured_to_structured(self._raw(self._samples), SAMPLE_DTYPE, copy=True)

    @property
    def V(self) -> float:
        return float(self.sc[K.S_V])

    @property
    def V_start(self) -> float:
        return float(self.sc[K.S_V_START])

    def velocities(self) -> np.ndarray:
        """(N, 2) disk velocities at the current time: advances every disk (consumes RNG)."""
        K.synchronise(self.gas, self.sc, self.par, self.rng)
        return self.gas[:, :2].copy()

    def expected_temperature(self) -> float:
        """E[T_g] at the current time from the gas sums (no RNG)."""
        sx, sy, s2 = K.expected_sums(self.sc, self.par, self.time)
        n = self.par[K.P_N]
        return 0.5 * self.par[K.P_MASS] * (s2 / n - (sx * sx + sy * sy) / n ** 2)
