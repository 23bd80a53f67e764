"""EDMD's object against independent predictions: the equilibrium collision rate (contact density
x flux, docs/derivations.md) and the heavy flat piston's temperature ratio (and where EDMD,
which is not molecular chaos, leaves it)."""

import math

import numpy as np
import pytest

from granratchet_md.edmd import run
from granratchet_md.geometry import Body
from granratchet_md.spec import load_spec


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
