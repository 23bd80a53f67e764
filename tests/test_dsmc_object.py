"""DSMC with the object: equipartition, the piston's temperature ratio, exact invariants."""

import math

import numpy as np
import pytest

from granratchet_md.spec import load_spec
import dsmc
from dsmc.stepper import Stepper


def elastic_triangle(**extra):
    spec = (load_spec("triangle").replace("gas.n_disks", 200).replace("gas.box", [60.0, 60.0])
            .replace("gas.restitution", 1.0).replace("object.mass", 1.0)
            .replace("object.restitution_left", 1.0).replace("object.restitution_right", 1.0)
            .replace("bath.relaxation_time", 20.0).replace("run.duration", 1e5)
            .replace("run.equilibration", 100.0).replace("run.sample_interval", 5.0))
    for key, value in extra.items():
        spec = spec.replace(key, value)
    return spec


def henderson_contact(phi):
    """Henderson's g(sigma) = (1 - 7 phi/16) / (1 - phi)^2, written out (not taken from the engine)."""
    return (1.0 - 7.0 * phi / 16.0) / (1.0 - phi) ** 2


def wall_contact(phi):
    """Contact density at a flat hard wall over n: 1 + 2 phi g(sigma) (contact theorem)."""
    return 1.0 + 2.0 * phi * henderson_contact(phi)


def equilibrium_rate(spec, s, chi=1.0):
    """omega_c = chi n C~ int F sqrt((T_g/m + sin^2 T_r/M)/2pi) at the summary's T_g, T_r, and its
    relative error: the rate's, and T_g's and T_r's carried through the prediction (logarithmic
    sensitivities by central differences)."""
    from granratchet_md.geometry import Body

    body = Body.from_spec(spec)
    theta, weight, _ = body.quadrature(64)
    M, m = spec.object.mass, spec.gas.mass

    def rate(T_g, T_r):
        flux = np.sum(weight * np.sqrt((T_g / m + np.sin(theta) ** 2 * T_r / M) / (2 * np.pi)))
        return chi * spec.gas.number_density * body.perimeter * flux

    T_g, T_r, d = s["T_g"], s["T_r"], 1e-4
    k_g = math.log(rate(T_g * (1 + d), T_r) / rate(T_g * (1 - d), T_r)) / (2 * d)
    k_r = math.log(rate(T_g, T_r * (1 + d)) / rate(T_g, T_r * (1 - d))) / (2 * d)
    assert abs(k_g + k_r - 0.5) < 1e-6            # omega_c ~ sqrt(T) when T_g and T_r scale together
    rel_err = math.hypot(s["collision_rate_err"] / s["collision_rate"],
                         math.hypot(k_g * s["T_g_err"] / T_g, k_r * s["T_r_err"] / T_r))
    return rate(T_g, T_r), rel_err


def test_everything_elastic_gives_no_drift_and_equipartition():
    spec = elastic_triangle(**{"run.duration": 2e5})
    result = dsmc.run(spec, progress=False)
    s = result.summary
    assert abs(s["mean_V"]) < 3 * s["mean_V_err"]
    assert abs(s["eta"] - 1.0) < 3 * s["eta_err"] and s["eta_err"] < 0.01
    assert abs(s["T_g"] - 1.0) < 3 * s["T_g_err"]
    # the collision rate is the molecular-chaos flux (n = N/A, chi = 1 without enskog)
    predicted, rel_err = equilibrium_rate(spec, s)
    assert rel_err < 0.01 / 3
    assert abs(s["collision_rate"] / predicted - 1.0) < 3 * rel_err, (s["collision_rate"], predicted, rel_err)
    assert result.diagnostics["counters"]["object_violations"] <= 1e-4 * result.diagnostics["counters"]["object_candidates"]


@pytest.mark.parametrize("eps2", [0.1])
def test_flat_piston_temperature_ratio(eps2):
    """Uniform alpha on a flat piston: eta = (1 + alpha) / (2 + eps^2 (1 - alpha)) ([epl]).

    L = 100 makes the end arcs 1.5% of C~ (their correction to eta is O(1e-4)); a strong bath
    keeps the gas Maxwellian; the eps^2 term (2.5% at eps^2 = 0.1) is resolved. The error is
    the spread of 8 independent replicas (it does not rely on the blocking estimate).
    """
    alpha = 0.5
    base = (load_spec("piston").replace("gas.n_disks", 200).replace("gas.box", [150.0, 150.0])
            .replace("gas.restitution", 1.0).replace("object.side", 100.0).replace("object.mass", 1.0 / eps2)
            .replace("object.restitution_left", alpha).replace("object.restitution_right", alpha)
            .replace("bath.relaxation_time", 10.0).replace("run.duration", 1e5)
            .replace("run.equilibration", 500.0).replace("run.sample_interval", 10.0))
    runs = [dsmc.run(base, seed=seed, progress=False).summary for seed in range(8)]
    etas = np.array([s["eta"] for s in runs])
    mean_V = np.array([s["mean_V"] for s in runs])
    eta, eta_err = etas.mean(), etas.std(ddof=1) / math.sqrt(len(etas))
    assert abs(eta - (1 + alpha) / (2 + eps2 * (1 - alpha))) < 3 * eta_err
    assert abs(eta - (1 + alpha) / 2) > 3 * eta_err
    assert abs(mean_V.mean()) < 3 * mean_V.std(ddof=1) / math.sqrt(len(mean_V))   # no drift


@pytest.mark.parametrize("alpha_dd, alpha_2", [(1.0, 1.0), (0.8, 0.3)])
def test_momentum_exact_and_energy_bookkeeping_without_bath(alpha_dd, alpha_2):
    """Bath off: M V + m sum v_x conserved to round-off (eq. "conditions1"; v_y is not: the
    object is held in y); energy never grows and is conserved when everything is elastic."""
    spec = (elastic_triangle(**{"gas.restitution": alpha_dd, "object.restitution_right": alpha_2})
            .replace("bath.relaxation_time", "inf").replace("run.duration", 200.0))
    stepper = Stepper(spec, 5)
    M, m = spec.object.mass, spec.gas.mass

    def invariants():
        v = stepper.state.gas[:, :2]
        return M * stepper.V + m * v[:, 0].sum(), 0.5 * M * stepper.V ** 2 + 0.5 * m * np.sum(v * v)

    px0, e0 = invariants()
    energies = []
    for t in np.linspace(20.0, 300.0, 15):
        stepper.advance(t)
        px, e = invariants()
        assert abs(px - px0) < 1e-10 * (1 + abs(px0)) * math.sqrt(len(stepper.state.gas))
        energies.append(e)
    assert stepper.counters()["object_collisions"] > 50
    if alpha_dd == 1.0 and alpha_2 == 1.0:
        assert np.allclose(energies, e0, rtol=1e-11)
    else:
        assert np.all(np.diff([e0] + energies) <= 1e-9 * e0) and energies[-1] < 0.5 * e0


@pytest.mark.parametrize("enskog", [False, True])
def test_object_collision_rate_in_equilibrium(enskog):
    """Elastic equilibrium: omega_c = chi_wall n C~ int F(theta) sqrt((T_g/m + sin^2 T_r/M)/2pi)
    (the normal relative velocity is Gaussian); chi_wall = 1 + 2 phi g(sigma) = (1 + phi^2/8)/(1 - phi)^2
    with enskog (Henderson's g(sigma), written out in this file)."""
    spec = elastic_triangle(**{"dsmc.enskog": enskog, "run.duration": 3e4})
    s = dsmc.run(spec, progress=False).summary
    phi = spec.gas.packing_fraction
    assert wall_contact(phi) == pytest.approx((1 + phi ** 2 / 8) / (1 - phi) ** 2, rel=1e-14)
    predicted, rel_err = equilibrium_rate(spec, s, wall_contact(phi) if enskog else 1.0)
    assert rel_err < 0.01
    assert abs(s["collision_rate"] / predicted - 1.0) < 3 * rel_err
