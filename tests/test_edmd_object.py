"""EDMD's object against independent predictions: the equilibrium collision rate (contact density
x flux, docs/derivations.md) and the heavy flat piston's temperature ratio (and where EDMD,
which is not molecular chaos, leaves it)."""

import math

import numpy as np
import pytest

from granratchet_md.edmd import run
from granratchet_md.geometry import Body
from granratchet_md.spec import load_spec


def _summary(engine, spec):
    from granratchet_md.engines import get_engine

    return get_engine(engine)(spec, progress=False).summary


def henderson_contact(phi):
    """Henderson's contact value of the 2D hard-disk pair correlation, g(sigma)."""
    return (1.0 - 7.0 * phi / 16.0) / (1.0 - phi) ** 2


def wall_contact(phi):
    """Contact density at a hard wall over the bulk density: 1 + 2 phi g(sigma) (contact theorem)."""
    return 1.0 + 2.0 * phi * henderson_contact(phi)


def equilibrium_rate(spec, T_g, T_r):
    """omega_c = n chi_wall C~ int F(theta) sqrt((T_g/m + sin^2 theta T_r/M) / (2 pi)) dtheta.

    n is the bulk density N / (A - excluded area) (the disks fill the box less the object; the
    correction is 0.6 % here), chi_wall from the bulk packing fraction."""
    body = Body.from_spec(spec)
    theta, weight, _ = body.quadrature(64)
    m, M = spec.gas.mass, spec.object.mass
    free = spec.gas.area - body.excluded_area
    n = spec.gas.n_disks / free
    phi = n * math.pi * spec.gas.diameter ** 2 / 4.0
    flux = np.sum(weight * np.sqrt((T_g / m + np.sin(theta) ** 2 * T_r / M) / (2.0 * math.pi)))
    return n * wall_contact(phi) * body.perimeter * flux


def elastic_triangle(eps2, tau_b, duration):
    return load_spec({
        "gas": {"n_disks": 250, "packing_fraction": 0.02, "restitution": 1.0},
        "bath": {"relaxation_time": tau_b},
        "object": {"shape": "triangle", "side": 10.0, "mass_ratio": eps2,
                   "restitution_left": 1.0, "restitution_right": 1.0},
        "run": {"duration": duration, "equilibration": 200.0, "sample_interval": 2.0, "seed": 8}})


@pytest.mark.parametrize("eps2, tau_b, duration", [(0.1, 1000.0, 4.0e5), (1.0, "inf", 3.0e5)],
                         ids=["heavy-weak-bath", "light-no-bath"])
def test_elastic_collision_rate_is_contact_density_times_flux(eps2, tau_b, duration):
    """Everything elastic (equilibrium): the object's collision rate equals the contact-density x
    flux value at the measured T_g and T_r, to 1 % with a standard error below 1/3 %.

    phi = 0.02 (chi_wall = 1.04) keeps the curvature corrections to the contact density at the
    vertex arcs negligible; ~1.1e5 object collisions. The error combines the rate's (block
    averaged) error with those of T_g and T_r propagated through the prediction.
    """
    spec = elastic_triangle(eps2, tau_b, duration)
    s = run(spec, progress=False).summary
    T_g, T_r = s["T_g"], s["T_r"]
    predicted = equilibrium_rate(spec, T_g, T_r)
    # logarithmic sensitivities of the prediction to T_g and T_r (by central differences)
    d = 1e-4
    k_g = (math.log(equilibrium_rate(spec, T_g * (1 + d), T_r)) - math.log(equilibrium_rate(spec, T_g * (1 - d), T_r))) / (2 * d)
    k_r = (math.log(equilibrium_rate(spec, T_g, T_r * (1 + d))) - math.log(equilibrium_rate(spec, T_g, T_r * (1 - d)))) / (2 * d)
    assert 0.25 < k_g + k_r < 0.75 and k_g > 0 and k_r > 0     # rate ~ sqrt(T)
    rel_err = math.hypot(s["collision_rate_err"] / s["collision_rate"],
                         math.hypot(k_g * s["T_g_err"] / T_g, k_r * s["T_r_err"] / T_r))
    deviation = s["collision_rate"] / predicted - 1.0
    print(f"eps2 = {eps2}: omega_c / prediction - 1 = {deviation:+.4f} +- {rel_err:.4f}")
    assert rel_err < 0.01 / 3, rel_err
    assert abs(deviation) < 0.01, (deviation, rel_err)
    # equilibrium itself (the prediction assumes it): equipartition within 3 standard errors
    assert abs(s["eta"] - 1.0) < 3 * s["eta_err"] and s["eta_err"] < 0.02


def piston_spec(alpha, eps2=0.1, duration=1.0e5):
    """The flat piston of tests/test_dsmc_object.py: L = 100 (end arcs 1.5 % of C~), strong bath."""
    return (load_spec("piston").replace("gas.n_disks", 200).replace("gas.box", [150.0, 150.0])
            .replace("gas.restitution", 1.0).replace("object.side", 100.0).replace("object.mass", 1.0 / eps2)
            .replace("object.restitution_left", alpha).replace("object.restitution_right", alpha)
            .replace("bath.relaxation_time", 10.0).replace("run.duration", duration)
            .replace("run.equilibration", 500.0).replace("run.sample_interval", 10.0))


def piston_eta(alpha, eps2):
    """Molecular chaos, heavy flat piston with uniform alpha: eta = (1 + alpha) / (2 + eps^2 (1 - alpha))."""
    return (1 + alpha) / (2 + eps2 * (1 - alpha))


def test_elastic_piston_has_the_molecular_chaos_eta():
    """alpha = 1: eta = 1, the formula's elastic case (equilibrium), within 3 standard errors of
    at most 1/3 of 5 %; no drift."""
    s = run(piston_spec(1.0, duration=5.0e4), progress=False).summary
    assert 3 * s["eta_err"] < 0.05 * piston_eta(1.0, 0.1)
    assert abs(s["eta"] - piston_eta(1.0, 0.1)) < 3 * s["eta_err"], (s["eta"], s["eta_err"])
    assert abs(s["mean_V"]) < 3 * s["mean_V_err"]


def test_inelastic_piston_departs_from_molecular_chaos():
    """alpha = 0.5, eps^2 = 0.1, tau_b = 10: DSMC gives eta = (1 + alpha)/(2 + eps^2 (1 - alpha))
    (tests/test_dsmc_object.py), EDMD does not: measured -4.0 % (-5.8 standard errors, 3e5 time
    units, seed 2; the same with the near-object kick interval halved), and -8.0 % at
    tau_b = 100 (1e5, seed 1). The round-robin kicks alone (``near_interval = "inf"``) overstate
    it: -5.2 % and -8.8 %.

    EDMD has positions: a disk that leaves the piston slowly (alpha = 0.5) stays near it and comes
    back, before any disk-disk collision, in ~50 % of all collisions (30 % when elastic, counted
    disk by disk), so the collision rate is ~65 % above the molecular-chaos rate and the incoming
    disks are correlated with the piston. Asserted: the departure is resolved (EDMD's error below
    1/3 of 5 %) while DSMC, on the same spec, meets the formula; EDMD's collision rate exceeds
    DSMC's beyond 3 combined standard errors.

    The near-object kicks run every 1e-3 tau_b within 3 sigma: along this long piston at
    tau_b = 10 the default's (every 3.1e-4 tau_b within 5 sigma) cost 3.3x the test's time, and
    every assertion here holds at the default too (checked when the default changed).
    """
    from concurrent.futures import ProcessPoolExecutor

    spec = piston_spec(0.5, duration=2.0e5).replace({"edmd.near_interval": 1e-3 * 10.0, "edmd.near_margin": 3.0})
    target = piston_eta(0.5, 0.1)
    with ProcessPoolExecutor(2) as pool:                  # the two engines side by side
        e, d = (future.result() for future in [pool.submit(_summary, engine, spec) for engine in ("edmd", "dsmc")])
    print(f"EDMD eta = {e['eta']:.4f} +- {e['eta_err']:.4f}, DSMC {d['eta']:.4f} +- {d['eta_err']:.4f}, "
          f"formula {target:.4f}; rates {e['collision_rate']:.4f} vs {d['collision_rate']:.4f}")
    for s in (e, d):
        assert 3 * s["eta_err"] < 0.05 * target, s["eta_err"]
        assert abs(s["mean_V"]) < 3 * s["mean_V_err"]                 # symmetric piston: no drift
    assert abs(d["eta"] - target) < 3 * d["eta_err"], (d["eta"], d["eta_err"], target)
    assert e["eta"] < target - 3 * e["eta_err"], (e["eta"], e["eta_err"], target)
    assert e["collision_rate"] > d["collision_rate"] + 3 * math.hypot(e["collision_rate_err"], d["collision_rate_err"])
