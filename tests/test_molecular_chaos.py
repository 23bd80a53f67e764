"""Molecular chaos, measured and imposed: DSMC test objects reach the Markov limit, EDMD's swap
control imposes molecular chaos at the object and leaves an elastic equilibrium in place."""

import math

import pytest

from granratchet_md.edmd.stepper import Stepper as EdmdStepper
from granratchet_md.engines import get_engine
from granratchet_md.geometry import Body
from granratchet_md.layer import bulk_density
from granratchet_md.records import LAYER_SIDES
from granratchet_md.spec import load_spec

from .test_edmd_object import wall_contact


def test_dsmc_test_objects_reach_the_master_equation_for_a_heavy_object():
    """32 test objects (eps^2 = 0.01) in an elastic gas without bath: they do not act back, so
    the gas stays Maxwellian and its centre of mass fixed; in the gas frame each object performs
    exactly the Markov process of the master equation (eta is scale-free; <V> scales with
    sqrt(T_g), the gas keeping the temperature of its initial draw). Within 3 s.e. and 1 %."""
    spec = load_spec({"gas": {"n_disks": 2000, "box": [250.0, 250.0], "restitution": 1.0},
                      "bath": {"relaxation_time": "inf"},
                      "object": {"shape": "triangle", "side": 10.0, "mass_ratio": 0.01, "restitution_right": 0.3},
                      "run": {"duration": 6.0e5, "equilibration": 1000.0, "sample_interval": 5.0, "seed": 3},
                      "dsmc": {"test_objects": 32}})
    s = get_engine("dsmc")(spec, progress=False).summary
    m = get_engine("master")(spec).summary
    assert s["eta_gas_err"] < 0.005 * m["eta"]
    assert abs(s["eta_gas"] - m["eta"]) < min(3 * s["eta_gas_err"], 0.01 * m["eta"]), (s["eta_gas"], s["eta_gas_err"], m["eta"])
    scale = math.sqrt(s["T_r_gas"] / spec.object.mass)
    drift = m["mean_V"] * math.sqrt(s["T_g"] / m["T_g"])
    assert abs(s["mean_V_gas"] - drift) < min(3 * s["mean_V_gas_err"], 0.01 * scale), (s["mean_V_gas"], drift)
    assert s["recollision_fraction"] < 0.005      # the molecular-chaos baseline ~ omega_c tau_dd / N


def test_dsmc_test_objects_cost_about_one_object():
    """Test objects share one gas: 16 of them add ~16 x the object candidates (~1 % of all at
    N = 2000) and nothing else, so the candidates per unit time grow by a few percent only."""
    base = {"gas": {"n_disks": 2000, "packing_fraction": 0.025, "restitution": 1.0},
            "bath": {"relaxation_time": 200.0},
            "object": {"shape": "triangle", "side": 10.0, "mass_ratio": 0.01, "restitution_right": 0.3},
            "run": {"duration": 2000.0, "equilibration": 100.0, "sample_interval": 5.0, "seed": 3}}
    events = {}
    for k in (1, 16):
        spec = load_spec(base).replace("dsmc.test_objects", k)
        events[k] = get_engine("dsmc")(spec, progress=False).summary["candidates"]
    assert 1.0 < events[16] / events[1] < 1.25, events


def elastic_object(n_disks, box, *, swap, duration=2.0e4, tau_b="inf", alpha_2=1.0, seed=7):
    return load_spec({"gas": {"n_disks": n_disks, "box": [box, box], "restitution": 1.0},
                      "bath": {"relaxation_time": tau_b},
                      "object": {"shape": "triangle", "side": 10.0, "mass_ratio": 1.0, "restitution_right": alpha_2},
                      "run": {"duration": duration, "equilibration": 500.0, "sample_interval": 2.0, "seed": seed},
                      "edmd": {"molecular_chaos": "swap" if swap else "none"}})


def test_swap_keeps_the_invariants_and_removes_recollisions():
    """With [edmd] molecular_chaos = "swap" the disk that hit the object exchanges its velocity
    with a far disk: positions are untouched (nothing overlaps), energy and x-momentum stay exact,
    every object collision makes one exchange, and no collision is a recollision (the exchanged
    velocity has never met the object), against ~9 % without the control."""
    spec = elastic_object(1000, 200.0, swap=True).replace("edmd.check_overlap", True)
    stepper = EdmdStepper(spec)
    e0, p0 = stepper.kinetic_energy(), stepper.momentum_x()
    stepper.advance(3000.0)                       # check_overlap: raises at any overlap
    assert abs(stepper.kinetic_energy() - e0) < 1e-10 * e0
    assert abs(stepper.momentum_x() - p0) < 1e-11 * spec.gas.n_disks
    c = stepper.counters()
    assert c["object_collisions"] > 1000 and c["swaps"] == c["object_collisions"] and c["swap_failures"] == 0, c
    with_control = get_engine("edmd")(spec.replace("run.duration", 6000.0), progress=False).summary
    without = get_engine("edmd")(spec.replace({"run.duration": 6000.0, "edmd.molecular_chaos": "none"}),
                                 progress=False).summary
    assert with_control["recollision_fraction"] < 0.01 < 0.05 < without["recollision_fraction"]


def _kurtosis_error(n_values):
    """Standard error of the sample kurtosis of n Gaussian values (24 / n)^(1/2)."""
    return math.sqrt(24.0 / n_values)


@pytest.mark.parametrize("density, duration", [(0.006, 1.6e5), (0.0125, 8e4), (0.025, 6e4), (0.05, 3e4)])
def test_swap_is_neutral_in_an_elastic_equilibrium(density, duration):
    """An elastic object in an elastic gas without bath (N = 1000, eps^2 = 1): the swap control
    leaves the equilibrium in place, where the move-away control gave eta = 1.06, 1.14, 1.22,
    1.36 (+- 0.02) at these densities (docs/validation.md): eta = 1, the object's collision rate
    of the contact theorem (contact density x flux at the measured temperatures), the contact
    layer's density (the contact theorem's) and temperature (T_g) on both sides, and the gas's
    Gaussian kurtosis, each within 3 standard errors; eta's error below 0.015, so that 3 of them
    lie below the smallest of those artefacts."""
    from tests.test_edmd_object import equilibrium_rate

    spec = elastic_object(1000, math.sqrt(1000 / density), swap=True, duration=duration)
    result = get_engine("edmd_swap")(spec, progress=False)
    s = result.summary
    assert s["eta_err"] < 0.015, s["eta_err"]
    assert abs(s["eta"] - 1.0) < 3 * s["eta_err"], (s["eta"], s["eta_err"])
    predicted = equilibrium_rate(spec, s["T_g"], s["T_r"])
    # the prediction's own error from T_g and T_r: the rate goes as sqrt(T) (weights below 1/2 each)
    err = math.hypot(s["collision_rate_err"], 0.5 * predicted * math.hypot(s["T_g_err"] / s["T_g"], s["T_r_err"] / s["T_r"]))
    assert abs(s["collision_rate"] - predicted) < 3 * err, (s["collision_rate"], predicted, err)
    kurtosis = result.diagnostics["checks"]["final_velocity_kurtosis"]
    assert abs(kurtosis - 3.0) < 3 * _kurtosis_error(2 * spec.gas.n_disks), kurtosis
    assert s["recollision_fraction"] < 0.01
    phi = bulk_density(spec, Body.from_spec(spec)) * math.pi * spec.gas.diameter ** 2 / 4
    for side in LAYER_SIDES:     # the contact layer (tests/test_contact_layer.py) of the exact dynamics
        contact, err = s[f"contact_density_{side}"], s[f"contact_density_{side}_err"]
        assert abs(contact - wall_contact(phi)) < 3 * err, (side, contact, err, wall_contact(phi))
        assert abs(s[f"layer_temperature_{side}"] - 1.0) < 3 * s[f"layer_temperature_{side}_err"]


def _rest_spec(mass_ratio, at_rest, n_disks=500, duration=1.0e5):
    """16 test objects (triangle, alpha_2 = 0.6) in an elastic gas with a strong bath (phi =
    0.025, tau_b = 50: the gas's centre of mass moves faster than a heavy object follows), held
    at rest or free."""
    return load_spec({"gas": {"n_disks": n_disks, "packing_fraction": 0.025, "restitution": 1.0},
                      "bath": {"relaxation_time": 50.0},
                      "object": {"shape": "triangle", "side": 10.0, "mass_ratio": mass_ratio, "restitution_right": 0.6},
                      "run": {"duration": duration, "equilibration": 2000.0, "sample_interval": 5.0, "seed": 5},
                      "dsmc": {"test_objects": 16, "gas_at_rest": at_rest}})


def _z_against_master(spec):
    s = get_engine("dsmc")(spec, progress=False).summary
    m = get_engine("master")(spec).summary
    drift = m["mean_V"] * math.sqrt(s["T_g"] / m["T_g"])
    return s, (s["eta_gas"] - m["eta"]) / s["eta_gas_err"], (s["mean_V_gas"] - drift) / s["mean_V_gas_err"]


@pytest.mark.parametrize("mass_ratio", [10.0, 1.0, 0.1, 0.01])
def test_test_objects_in_a_gas_at_rest_meet_the_master_equation(mass_ratio):
    """[dsmc] gas_at_rest: the bath's noise projected onto zero total momentum, so the gas's mean
    velocity stays 0 (to round-off) and test objects in an elastic gas with a bath perform the
    master equation's Markov process: eta_gas and <V>_gas within 3 s.e. of master at every mass
    ratio of the paper (N = 500, M/(N m) up to 0.2)."""
    s, z_eta, z_V = _z_against_master(_rest_spec(mass_ratio, True))
    assert abs(s["mean_vx"]) < 1e-12, s["mean_vx"]
    assert abs(z_eta) < 3 and abs(z_V) < 3, (z_eta, z_V, s["eta_gas"], s["eta_gas_err"])


def test_test_objects_in_the_free_gas_feel_its_centre_of_mass_noise():
    """The control: the same heavy test objects (eps^2 = 0.01) in the free gas, whose centre of
    mass the bath moves, miss master's eta beyond 3 s.e. (the noise a heavy object cannot
    follow: measured eta_gas = 1.053 +- 0.013 against master's 0.904), so the test above can
    fail."""
    s, z_eta, _ = _z_against_master(_rest_spec(0.01, False))
    assert z_eta > 3, (z_eta, s["eta_gas"], s["eta_gas_err"])
