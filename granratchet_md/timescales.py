"""The three time scales of the paper (section 3) and the regime they define.

* ``tau_dd = (sqrt(2 pi) n sigma v_th)^-1`` with ``v_th = sqrt(2 T_g / m)``: mean time between
  collisions of one disk in a dilute gas (= 1 / (2 n sigma sqrt(pi T_g/m))).
* ``tau_rd0 = (n C~ V_th)^-1`` with ``V_th = sqrt(2 T_r / M)``; ``tau_dr0 = N tau_rd0``: the time
  between collisions of one given disk with the object.
* ``tau_b = 1 / Gamma``.

Regimes: (i) ``tau_dr0 < tau_dd < tau_b``, (ii) ``tau_dd < tau_dr0 < tau_b``,
(iii) ``tau_dd < tau_b < tau_dr0``; ``"bath"`` when ``tau_b < tau_dd`` (the bath outruns the
collisions, outside the paper's classification); ``None`` without an object.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from scipy.optimize import brentq


@dataclass(frozen=True)
class TimeScales:
    """Time scales (units of sigma sqrt(m/T_b)) at given temperatures."""

    T_g: float
    T_r: float | None
    v_th: float
    V_th: float | None
    tau_dd: float
    tau_b: float
    tau_rd0: float | None
    tau_dr0: float | None
    regime: str | None

    def to_dict(self) -> dict:
        """The time scales as a plain dict."""
        return asdict(self)


def regime(tau_dd: float, tau_b: float, tau_dr0: float | None) -> str | None:
    """Regime label "i", "ii", "iii" (paper section 3), "bath" or None (no object)."""
    if tau_dr0 is None:
        return None
    if tau_b < tau_dd:
        return "bath"
    if tau_dr0 < tau_dd:
        return "i"
    if tau_dr0 < tau_b:
        return "ii"
    return "iii"


def timescales(spec, T_g: float, T_r: float | None = None) -> TimeScales:
    """Time scales of ``spec`` at gas temperature ``T_g`` and object temperature ``T_r``.

    ``T_r`` defaults to ``T_g`` (eta = 1) when the object's temperature is not known.
    """
    gas = spec.gas
    n = gas.number_density
    v_th = math.sqrt(2.0 * T_g / gas.mass)
    tau_dd = 1.0 / (math.sqrt(2.0 * math.pi) * n * gas.diameter * v_th)
    tau_b = spec.bath.relaxation_time
    V_th = tau_rd0 = tau_dr0 = None
    if spec.object is not None:
        from .geometry import Body

        T_r = T_g if T_r is None else T_r
        V_th = math.sqrt(2.0 * T_r / spec.object.mass)
        tau_rd0 = 1.0 / (n * Body.from_spec(spec).perimeter * V_th)
        tau_dr0 = gas.n_disks * tau_rd0
    else:
        T_r = None
    return TimeScales(T_g, T_r, v_th, V_th, tau_dd, tau_b, tau_rd0, tau_dr0,
                      regime(tau_dd, tau_b, tau_dr0))


def object_relaxation_time(spec, *, tau_rd0: float, eta: float = 1.0) -> float:
    """Time over which the object's statistics decorrelate: ``max(tau_V, tau_b)``.

    ``tau_V = (1 + M/m) / omega_0`` is the relaxation time of the object's velocity (each
    collision changes V by ~eps^2 of the relative velocity, so ~M/m collisions relax it; a light
    object forgets its velocity in one), with ``omega_0 = n C~ sqrt(T_g / (2 pi m))`` the rate of
    collisions on an object at rest, i.e. ``1/omega_0 = 2 sqrt(pi) eps sqrt(eta) tau_rd0``. The
    lab-frame V also rides on the gas's mean velocity u, which collisions conserve and only the
    bath moves, with correlation time tau_b (without a bath u is constant). Derivation:
    docs/derivations.md.
    """
    eps = math.sqrt(spec.mass_ratio)
    tau_V = 2.0 * math.sqrt(math.pi) * eps * math.sqrt(eta) * tau_rd0 * (1.0 + 1.0 / eps ** 2)
    return max(tau_V, spec.bath.relaxation_time if spec.bath.enabled else 0.0)


def disk_collision_frequency(spec, T_g: float, g_contact: float = 1.0) -> float:
    """Collision frequency of one disk, 2 n sigma sqrt(pi T_g/m) g(sigma) (Enskog; 1/tau_dd at g = 1)."""
    gas = spec.gas
    return 2.0 * gas.number_density * gas.diameter * math.sqrt(math.pi * T_g / gas.mass) * g_contact


def gas_heating_rate(spec, T: float) -> float:
    """dT_g/dt of the driven gas alone at temperature T (dilute, Maxwellian closure): the bath's
    heating 2 Gamma (T_b - T) minus the collisional cooling (1 - alpha_dd^2) omega(T) T / 2 of 2D
    hard disks, omega = 2 n sigma sqrt(pi T/m) (docs/derivations.md)."""
    cooling = 0.5 * (1.0 - spec.gas.restitution ** 2) * disk_collision_frequency(spec, T) * T
    return 2.0 * spec.bath.gamma * (spec.bath.temperature - T) - cooling


def stationary_gas_temperature(spec) -> float | None:
    """Stationary T_g of the driven gas without the object: the root of :func:`gas_heating_rate`.

    ``None`` when there is no stationary state (inelastic gas with the bath off); an elastic
    gas keeps T_b. The one source of this temperature for every engine and for ``check``.
    """
    T_b, gamma = spec.bath.temperature, spec.bath.gamma
    if spec.gas.restitution == 1.0:
        return T_b
    if gamma == 0.0:
        return None
    return brentq(lambda T: gas_heating_rate(spec, T), 1e-300, T_b, xtol=1e-15 * T_b, rtol=1e-15)
