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


def test_everything_elastic_gives_no_drift_and_equipartition():
    result = dsmc.run(elastic_triangle(), progress=False)
    s = result.summary
    assert abs(s["mean_V"]) < 3 * s["mean_V_err"]
    assert abs(s["eta"] - 1.0) < 3 * s["eta_err"] and s["eta_err"] < 0.01
    assert abs(s["T_g"] - 1.0) < 3 * s["T_g_err"]
    assert s["collision_rate"] > 0.5
    assert result.diagnostics["object_violations"] <= 1e-4 * result.diagnostics["object_candidates"]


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
    (the normal relative velocity is Gaussian); chi_wall = (1 + phi^2/8)/(1 - phi)^2 with enskog."""
    from granratchet_md.geometry import Body
    from dsmc.stepper import wall_contact

    spec = elastic_triangle(**{"dsmc.enskog": enskog, "run.duration": 3e4})
    s = dsmc.run(spec, progress=False).summary
    body = Body.from_spec(spec)
    theta, weight, _ = body.quadrature(64)
    M, m = spec.object.mass, spec.gas.mass
    flux = np.sum(weight * np.sqrt((s["T_g"] / m + np.sin(theta) ** 2 * s["T_r"] / M) / (2 * np.pi)))
    chi = wall_contact(spec.gas.packing_fraction) if enskog else 1.0
    predicted = chi * spec.gas.number_density * body.perimeter * flux
    rel_err = math.hypot(s["collision_rate_err"] / s["collision_rate"],
                         0.5 * math.hypot(s["T_g_err"] / s["T_g"], s["T_r_err"] / s["T_r"]))
    assert rel_err < 0.01
    assert abs(s["collision_rate"] / predicted - 1.0) < 3 * rel_err
