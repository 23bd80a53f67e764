"""The six moment equations avequations1-6 with corrected coefficients; engines ``moments``, ``gc``.

State ``X = (mean_V, T_r, xi, mean_vx, mean_vy, T_g)`` (:data:`theory.collision_integrals.STATE`).

* closure ``"moments"`` (the paper's): the object-disk collision terms linearised in
  <V> - <v_x>, <v_y>, xi (with the xi-products the paper keeps), coefficients from
  :mod:`theory.coefficients` (corrected), prefactors of avequations1-6 with the corrected V_th
  powers (b4 xi / V_th, e4 xi / (2 V_th)) - :func:`linearised_rates`;
* closure ``"gc"``: the same Gram-Charlier / Maxwellian ansatz with the exact, non-linearised
  collision integrals of :func:`theory.collision_integrals.rates`.

Both add the gas terms of :mod:`theory.gas` and the term the paper's c-coefficients leave out:
d xi/dt = int (V-<V>)^3 dP/dt dV - 3 (T_r/M) d<V>/dt (it vanishes at a fixed point but not in
the dynamics or the Jacobian). The stationary point is a root solve; the Jacobian there gives
eigenvalues and relaxation times (linear stability).
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import root

from granratchet_md.results import Histogram, RunResult, empty_summary, gas_at_rest
from granratchet_md.spec import SpecError
from granratchet_md.timescales import disk_collision_frequency, timescales

from .coefficients import coefficients
from .collision_integrals import STATE, CollisionModel, rates
from .gas import gas_only_result, gas_rates, stationary_temperature

SQRT_PI = math.sqrt(math.pi)
CLOSURES = ("moments", "gc")


class NoStationaryState(SpecError):
    """The moment equations have no physical fixed point for this spec (a SpecError so the CLI
    reports it as one clear message, exit status 2)."""

    def __init__(self, message: str):
        super().__init__("object", message)


def linearised_rates(model: CollisionModel, state, integrands: dict | None = None) -> dict:
    """Object-disk collision rates of the paper's linearised closure (eq. "collf", avequations1-6).

    Same keys and units as :func:`theory.collision_integrals.rates`. ``integrands`` overrides
    the coefficient integrands (tests of the printed forms).
    """
    mean_V, T_r, xi, ux, uy, T_g = (float(v) for v in state)
    M, m, e2, N = model.M, model.m, model.eps2, model.n_disks
    V_th = math.sqrt(2.0 * T_r / M)
    k = coefficients(model, T_g * M / (T_r * m), integrands)
    inv_tau = model.density * model.perimeter * V_th          # 1 / tau_rd0
    dm = mean_V - ux
    g3 = 3.0 * SQRT_PI * V_th ** 2
    drive = (V_th * k["a1"] / 4 + (k["a2"] * dm + k["a3"] * uy) / SQRT_PI + k["a4"] * xi / g3)
    return {
        "omega_c": inv_tau / SQRT_PI * (k["u1"] / 2 - (k["u2"] * dm + k["u3"] * uy) * xi / (3 * V_th ** 4)),
        "dV": -e2 * inv_tau * drive,
        "dT_r": 0.5 * M * inv_tau * (V_th ** 2 * k["b1"] / SQRT_PI + V_th * (k["b2"] * dm + k["b3"] * uy) / 2
                                     + k["b4"] * xi / V_th + (k["b5"] * dm + k["b6"] * uy) * xi / g3),
        "dxi_central": -0.5 * inv_tau * (0.75 * V_th ** 3 * k["c1"]
                                         + V_th ** 2 / (2 * SQRT_PI) * (k["c2"] * mean_V - k["c5"] * ux + k["c6"] * uy)
                                         - k["c3"] * xi / (2 * SQRT_PI)
                                         - (k["c4"] * mean_V - k["c7"] * ux + k["c8"] * uy) * xi / V_th),
        "dvx": inv_tau / N * drive,
        "dvy": -inv_tau / N * (V_th * k["d1"] / 4 + (k["a3"] * dm + k["d2"] * uy) / SQRT_PI + k["d3"] * xi / g3),
        "dT_g": 0.5 * m * inv_tau / N * (V_th ** 2 * k["e1"] / (2 * SQRT_PI) + V_th * (k["e2"] * dm + k["e3"] * uy) / 4
                                         + k["e4"] * xi / (2 * V_th) + (k["e5"] * dm + k["e6"] * uy) * xi / g3),
    }


class MomentEquations:
    """dX/dt of avequations1-6 for a spec, with closure ``"moments"`` or ``"gc"``."""

    def __init__(self, spec, closure: str = "moments", *, n_theta: int = 16, n_V: int = 64,
                 integrands: dict | None = None):
        if closure not in CLOSURES:
            raise ValueError(f"closure must be one of {CLOSURES}, not {closure!r}")
        self.spec, self.closure, self.n_V, self.integrands = spec, closure, n_V, integrands
        self.model = CollisionModel.from_spec(spec, n_theta=n_theta)

    def collision(self, X) -> dict:
        """Object-disk collision rates at X for this closure."""
        if self.closure == "gc":
            return rates(self.model, X, n_V=self.n_V)
        return linearised_rates(self.model, X, self.integrands)

    def rhs(self, X) -> np.ndarray:
        """dX/dt (order STATE)."""
        r = self.collision(X)
        gx, gy, gT = gas_rates(self.spec, X[5], X[3], X[4])
        return np.array([r["dV"], r["dT_r"], r["dxi_central"] - 3.0 * X[1] / self.model.M * r["dV"],
                         r["dvx"] + gx, r["dvy"] + gy, r["dT_g"] + gT])

    def scales(self, T_g: float) -> np.ndarray:
        """Natural size of each state variable at gas temperature T_g (for steps and tolerances)."""
        Vs, vs = math.sqrt(T_g / self.model.M), math.sqrt(T_g / self.model.m)
        return np.array([Vs, T_g, Vs ** 3, vs, vs, T_g])

    def jacobian(self, X) -> np.ndarray:
        """d(dX/dt)/dX by central differences (1/time)."""
        X = np.asarray(X, dtype=float)
        steps = 1e-5 * self.scales(X[5])
        J = np.empty((6, 6))
        for j in range(6):
            dx = np.zeros(6)
            dx[j] = steps[j]
            J[:, j] = (self.rhs(X + dx) - self.rhs(X - dx)) / (2.0 * steps[j])
        return J

    def stationary(self, guess=None) -> np.ndarray:
        """Fixed point X* (root of dX/dt = 0) or :class:`NoStationaryState`.

        Solved in scaled variables (log T_r, log T_g) with residuals divided by the diagonal of
        the Jacobian at the guess. Physical: T_r, T_g > 0 and a positive collision frequency.
        """
        if guess is None:
            T_g0 = stationary_temperature(self.spec)
            guess = np.array([0.0, T_g0, 0.0, 0.0, 0.0, T_g0])
        guess = np.asarray(guess, dtype=float)
        sc = self.scales(guess[5])

        def to_x(y):
            return np.array([y[0] * sc[0], guess[1] * math.exp(y[1]), y[2] * sc[2], y[3] * sc[3],
                             y[4] * sc[4], guess[5] * math.exp(y[5])])

        y0 = np.array([guess[0] / sc[0], 0.0, guess[2] / sc[2], guess[3] / sc[3], guess[4] / sc[4], 0.0])
        dXdy = np.array([sc[0], guess[1], sc[2], sc[3], sc[4], guess[5]])
        f0, steps = self.rhs(guess), 1e-5 * sc
        diag = np.abs([(self.rhs(guess + steps[i] * np.eye(6)[i])[i] - f0[i]) / steps[i] for i in range(6)]) * dXdy
        diag[diag == 0.0] = 1.0
        weight = 1.0 / diag

        def residual(y):
            with np.errstate(all="ignore"):
                try:
                    f = self.rhs(to_x(y))
                except (ValueError, OverflowError, ZeroDivisionError):
                    return np.full(6, 1e10)
            return np.where(np.isfinite(f), f * weight, 1e10)

        with np.errstate(all="ignore"):
            sol = root(residual, y0, method="hybr", options={"xtol": 1e-12})
        X = to_x(sol.x)
        res = np.max(np.abs(residual(sol.x)))
        if not (res < 1e-8 and np.all(np.abs(sol.x[[1, 5]]) < 50)):        # the residual decides
            raise NoStationaryState(
                f"{self.closure}: no physical stationary state found ({sol.message.strip()}; "
                f"scaled residual {res:.2e}, T_r={X[1]:.4g}, T_g={X[5]:.4g})")
        if self.collision(X)["omega_c"] <= 0.0:
            raise NoStationaryState(f"{self.closure}: fixed point with non-positive collision "
                                    "frequency (xi too large for eq. 'collf')")
        return X

    def integrate(self, X0, t_end: float, n_out: int = 201):
        """Solve the six equations from X0 over [0, t_end] (scipy solve_ivp, BDF: stiff, rtol 1e-6)."""
        sc = self.scales(X0[5])
        t_eval = np.linspace(0.0, t_end, n_out)
        sol = solve_ivp(lambda t, X: self.rhs(X), (0.0, t_end), np.asarray(X0, float),
                        method="BDF", t_eval=t_eval, rtol=1e-6, atol=1e-8 * sc)
        if not sol.success:
            raise RuntimeError(f"moment equations: integration failed: {sol.message}")
        return sol.t, sol.y


def stability(J: np.ndarray) -> dict:
    """Eigenvalues of the Jacobian, relaxation times -1/Re(lambda), and stability."""
    lam = np.linalg.eigvals(J)
    lam = lam[np.argsort(-lam.real)]
    with np.errstate(divide="ignore"):
        times = np.where(lam.real < 0, -1.0 / lam.real, np.inf)
    return {"eigenvalues_real": lam.real.tolist(), "eigenvalues_imag": lam.imag.tolist(),
            "relaxation_times": times.tolist(), "stable": bool(np.all(lam.real < 0))}


def gram_charlier_density(mean_V: float, T_r: float, xi: float, M: float, edges) -> np.ndarray:
    """P(V) of eq. "pdfnogauss" at the bin centres of ``edges``."""
    s = math.sqrt(T_r / M)
    x = (0.5 * (edges[1:] + edges[:-1]) - mean_V) / s
    return np.exp(-0.5 * x * x) / (s * math.sqrt(2 * math.pi)) * (1 + xi * (x ** 3 - 3 * x) / (6 * s ** 3))


def _run(spec, closure: str) -> RunResult:
    if spec.object is None:
        return gas_only_result(spec, closure)
    start = time.perf_counter()
    eqs = MomentEquations(spec, closure)
    X = eqs.stationary()
    J = eqs.jacobian(X)
    diag = {"closure": closure, "state": dict(zip(STATE, X.tolist())),
            "z": X[5] * eqs.model.M / (X[1] * eqs.model.m), **stability(J)}
    t_end = min(spec.run.duration, 5.0 * max(t for t in diag["relaxation_times"] if math.isfinite(t))
                if any(math.isfinite(t) for t in diag["relaxation_times"]) else spec.run.duration)
    T_g0 = stationary_temperature(spec)
    t, Y = eqs.integrate(np.array([0.0, T_g0, 0.0, 0.0, 0.0, T_g0]), t_end)
    series = {"time": t, **{name: Y[i] for i, name in enumerate(STATE)}}
    s = math.sqrt(X[1] / eqs.model.M)
    edges = X[0] + s * np.linspace(-6.0, 6.0, 121)
    ts = timescales(spec, T_g=X[5], T_r=X[1])
    summary = empty_summary(closure, spec)
    summary.update(mean_V=X[0], T_r=X[1], xi=X[2], mean_vx=X[3], mean_vy=X[4], T_g=X[5],
                   eta=X[1] / X[5], collision_rate=eqs.collision(X)["omega_c"],
                   disk_collision_rate=disk_collision_frequency(spec, X[5]),
                   tau_dd=ts.tau_dd, tau_b=ts.tau_b, tau_rd0=ts.tau_rd0, tau_dr0=ts.tau_dr0,
                   regime=ts.regime, wall_seconds=time.perf_counter() - start)
    return RunResult(closure, spec, None, gas_at_rest(summary), series=series,
                     p_V=Histogram(edges, gram_charlier_density(X[0], X[1], X[2], eqs.model.M, edges)),
                     diagnostics=diag)


def run_moments(spec, *, seed=None, progress=None, checkpoint=None) -> RunResult:
    """Engine ``moments``: stationary state of the paper's linearised closure (corrected)."""
    return _run(spec, "moments")


def run_gc(spec, *, seed=None, progress=None, checkpoint=None) -> RunResult:
    """Engine ``gc``: stationary state of the Gram-Charlier closure with exact integrals."""
    return _run(spec, "gc")
