"""The gas terms of the moment equations: bath and disk-disk cooling (avequations4-6, corrected).

For the bath of eq. "bath" (friction Gamma = 1/tau_b, temperature T_b) and 2D inelastic hard
disks with a Maxwellian velocity distribution (collision frequency
omega = 1/tau_dd = 2 n sigma sqrt(pi T_g/m), see docs/derivations.md):

    d<v>/dt |_gas  = -Gamma <v>                     (disk-disk collisions conserve momentum)
    dT_g/dt |_gas  = 2 Gamma (T_b - T_g) - (1 - alpha_dd^2) T_g / (2 tau_dd)

with T_g = m <|v - <v>|^2> / 2. The printed avequations6 writes these as
-(v_th^2 / (2 tau_dd)) (1 - alpha_dd^2) - 2 Gamma v_th^2 + 4 Q, which is d(v_th^2)/dt =
(2/m) dT_g/dt: a factor m/2 too large relative to the object-collision terms of the same
equation (docs/errata.md, E11).
"""

from __future__ import annotations

import time

from granratchet_md.results import RunResult, empty_summary
from granratchet_md.spec import SpecError
from granratchet_md.timescales import (disk_collision_frequency, gas_heating_rate, stationary_gas_temperature,
                                       timescales)


class NoStationaryGas(SpecError):
    """The driven gas has no stationary temperature (inelastic gas with the bath off)."""

    def __init__(self, message: str):
        super().__init__("bath.relaxation_time", message)


def gas_rates(spec, T_g: float, mean_vx: float, mean_vy: float) -> tuple[float, float, float]:
    """Bath + disk-disk parts of (d<v_x>/dt, d<v_y>/dt, dT_g/dt), per disk (dilute gas)."""
    gamma = spec.bath.gamma
    return -gamma * mean_vx, -gamma * mean_vy, gas_heating_rate(spec, T_g)


def stationary_temperature(spec) -> float:
    """Stationary T_g of the driven gas alone (no object): root of :func:`gas_rates`
    (:func:`granratchet_md.timescales.stationary_gas_temperature`).

    Raises :class:`NoStationaryGas` when the gas is inelastic and the bath is off (it cools
    forever, Haff's law). Elastic gas without bath: any T_g is stationary; returns T_b.
    """
    T_g = stationary_gas_temperature(spec)
    if T_g is None:
        raise NoStationaryGas("the bath is off and alpha_dd < 1: the gas cools forever, "
                              "there is no stationary T_g")
    return T_g


def gas_only_result(spec, engine: str) -> RunResult:
    """Result of a theory engine for a spec without object: the stationary driven gas."""
    start = time.perf_counter()
    T_g = stationary_temperature(spec)
    ts = timescales(spec, T_g=T_g)
    summary = empty_summary(engine, spec)
    summary.update(T_g=T_g, mean_vx=0.0, mean_vy=0.0, disk_collision_rate=disk_collision_frequency(spec, T_g),
                   tau_dd=ts.tau_dd, tau_b=ts.tau_b, wall_seconds=time.perf_counter() - start)
    return RunResult(engine, spec, None, summary, diagnostics={"gas_only": True})
