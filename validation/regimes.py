"""Predicted time scales of a spec before it runs, and specs built to hit target ratios.

Forward: ``predict(spec)`` evaluates ``granratchet_md.timescales.timescales`` at the gas
temperature of the theory's stationary gas state (``theory.gas.stationary_temperature``) and
at T_r = eta T_g with the estimate eta = 1 unless T_r is given (tau_dr0 depends on it only as
sqrt(eta)).

Inverse: ``spec_for_ratios`` solves for N and one of (box, tau_b) so that the predicted ratios
``tau_b/tau_dd`` and ``tau_dr0/tau_b`` (or any two of the three ratios, the third being
``tau_dd/tau_dr0 = 1 / (product of the other two)``) take target values. It uses the scalings
of the paper's definitions at fixed temperatures,

    tau_dd = (sqrt(2 pi) n sigma v_th)^-1  ~  A / N,      tau_dr0 = N (n C~ V_th)^-1  ~  A,

so ``tau_dr0/tau_dd ~ N`` fixes N, and ``tau_b/tau_dd`` then fixes tau_b (at fixed density or
fixed box) or the box (at fixed tau_b); the temperatures, which move with the density and
tau_b, are updated by iteration until the targets are met.
"""

from __future__ import annotations

import math

from granratchet_md.spec import Spec, SpecError
from granratchet_md.timescales import TimeScales, timescales
from theory.gas import NoStationaryGas, stationary_temperature

RATIOS = ("tau_b_over_tau_dd", "tau_dr0_over_tau_b", "tau_dd_over_tau_dr0")
KEEP = ("packing_fraction", "box", "tau_b")


def gas_temperature(spec: Spec) -> float:
    """Predicted stationary gas temperature T_g of `spec` (units of T_b) before a run.

    The theory's stationary gas state (theory.gas.stationary_temperature: bath heating against
    the dilute collisional cooling, without the object).
    """
    try:
        return float(stationary_temperature(spec))
    except NoStationaryGas as exc:
        raise SpecError("bath.relaxation_time", str(exc)) from None


def predict(spec: Spec, *, T_g: float | None = None, T_r: float | None = None) -> TimeScales:
    """tau_dd, tau_b, tau_rd0, tau_dr0 and the regime of `spec` predicted before it runs."""
    T_g = gas_temperature(spec) if T_g is None else T_g
    return timescales(spec, T_g=T_g, T_r=T_r)


def ratios(ts: TimeScales) -> dict:
    """The three ratios of a TimeScales (None without object)."""
    if ts.tau_dr0 is None:
        return dict.fromkeys(RATIOS)
    return {
        "tau_b_over_tau_dd": ts.tau_b / ts.tau_dd,
        "tau_dr0_over_tau_b": ts.tau_dr0 / ts.tau_b,
        "tau_dd_over_tau_dr0": ts.tau_dd / ts.tau_dr0,
    }


def _targets(given: dict) -> tuple:
    """(tau_dr0/tau_dd, tau_b/tau_dd) from any two of the three ratios."""
    chosen = {k: v for k, v in given.items() if v is not None}
    if len(chosen) != 2:
        raise SpecError("regime", f"give exactly two of {', '.join(RATIOS)}; got {sorted(chosen) or 'none'}")
    for key, value in chosen.items():
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise SpecError(f"regime.{key}", f"must be a positive finite number, got {value!r}")
    r_bd = chosen.get("tau_b_over_tau_dd")
    r_rb = chosen.get("tau_dr0_over_tau_b")
    r_dr = chosen.get("tau_dd_over_tau_dr0")
    if r_bd is None:
        r_bd = 1.0 / (r_rb * r_dr)
    product = 1.0 / r_dr if r_dr is not None else r_bd * r_rb
    return product, r_bd


def spec_with_tau_b_over_tau_dd(base: Spec, ratio: float, *, max_iterations: int = 60) -> Spec:
    """`base` with tau_b set so that the predicted tau_b/tau_dd equals `ratio` (N and box kept).

    T_g depends on tau_b, so tau_b = ratio * tau_dd(T_g(tau_b)) is iterated to a fixed point.
    """
    if not (isinstance(ratio, (int, float)) and math.isfinite(ratio) and ratio > 0):
        raise SpecError("regime.tau_b_over_tau_dd", f"must be a positive finite number, got {ratio!r}")
    spec = base if base.bath.enabled else base.replace("bath.relaxation_time", 1.0)
    for _ in range(max_iterations):
        tau_b = ratio * predict(spec).tau_dd
        if math.isclose(tau_b, spec.bath.relaxation_time, rel_tol=1e-12):
            return spec
        spec = spec.replace("bath.relaxation_time", tau_b)
    raise SpecError("regime.tau_b_over_tau_dd", f"not reached in {max_iterations} iterations")


def spec_for_ratios(base: Spec, *, tau_b_over_tau_dd: float | None = None,
                    tau_dr0_over_tau_b: float | None = None, tau_dd_over_tau_dr0: float | None = None,
                    keep: str = "packing_fraction", T_r_over_T_g: float = 1.0,
                    max_iterations: int = 60) -> Spec:
    """A spec like `base` whose predicted time-scale ratios hit two given targets.

    Solves for N (from tau_dr0/tau_dd, rounded to an integer, so the second ratio is met to
    ~1/(2N)) and, with `keep` = "packing_fraction" (N and A scale together) or "box", for
    tau_b; with `keep` = "tau_b" for the box (scaled isotropically). The object temperature
    is T_r = `T_r_over_T_g` T_g (eta estimate). Raises SpecError if the result is invalid
    (e.g. the object no longer fits in the box).
    """
    if base.object is None:
        raise SpecError("object", "the regime of a spec needs an object (tau_dr0)")
    if keep not in KEEP:
        raise SpecError("regime.keep", f"must be one of {', '.join(KEEP)}, got {keep!r}")
    if not base.bath.enabled:
        raise SpecError("bath.relaxation_time", "must be finite to set tau_b/tau_dd")
    product, r_bd = _targets({"tau_b_over_tau_dd": tau_b_over_tau_dd, "tau_dr0_over_tau_b": tau_dr0_over_tau_b,
                              "tau_dd_over_tau_dr0": tau_dd_over_tau_dr0})
    spec = base
    for _ in range(max_iterations):
        T_g = gas_temperature(spec)
        ts = timescales(spec, T_g=T_g, T_r=T_r_over_T_g * T_g)
        n_disks = max(1, round(spec.gas.n_disks * product / (ts.tau_dr0 / ts.tau_dd)))
        growth = n_disks / spec.gas.n_disks
        changes = {"gas.n_disks": n_disks}
        if keep == "packing_fraction":
            area_factor, tau_dd = growth, ts.tau_dd
        elif keep == "box":
            area_factor, tau_dd = 1.0, ts.tau_dd / growth
        else:
            tau_dd = ts.tau_b / r_bd
            area_factor = tau_dd / ts.tau_dd * growth
        if area_factor != 1.0:
            side = math.sqrt(area_factor)
            changes["gas.box"] = [spec.gas.box[0] * side, spec.gas.box[1] * side]
        if keep != "tau_b":
            changes["bath.relaxation_time"] = r_bd * tau_dd
        new = spec.replace(changes)
        done = (new.gas.n_disks == spec.gas.n_disks
                and math.isclose(new.bath.relaxation_time, spec.bath.relaxation_time, rel_tol=1e-10)
                and math.isclose(new.gas.area, spec.gas.area, rel_tol=1e-10))
        spec = new
        if done:
            return spec
    raise SpecError("regime", f"the targets were not reached in {max_iterations} iterations")
