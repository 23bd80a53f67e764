"""Molecular chaos, measured and imposed: DSMC test objects reach the Markov limit, EDMD's
decorrelation control removes recollisions (and, at finite density, not only them)."""

import math


from granratchet_md.edmd.stepper import Stepper as EdmdStepper
from granratchet_md.engines import get_engine
from granratchet_md.spec import load_spec


def test_dsmc_test_objects_reach_the_master_equation_for_a_heavy_object():
    """16 test objects (eps^2 = 0.01) in an elastic gas without bath: they do not act back, so
    the gas stays Maxwellian and its centre of mass fixed; in the gas frame each object performs
    exactly the Markov process of the master equation (eta is scale-free; <V> scales with
    sqrt(T_g), the gas keeping the temperature of its initial draw). Within 3 s.e. and 1 %."""
    spec = load_spec({"gas": {"n_disks": 2000, "box": [250.0, 250.0], "restitution": 1.0},
                      "bath": {"relaxation_time": "inf"},
                      "object": {"shape": "triangle", "side": 10.0, "mass_ratio": 0.01, "restitution_right": 0.3},
                      "run": {"duration": 6.0e5, "equilibration": 1000.0, "sample_interval": 5.0, "seed": 3},
                      "dsmc": {"test_objects": 16}})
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


def elastic_object(n_disks, box, *, decorrelate, duration=2.0e4, tau_b="inf", alpha_2=1.0, seed=7):
    return load_spec({"gas": {"n_disks": n_disks, "box": [box, box], "restitution": 1.0},
                      "bath": {"relaxation_time": tau_b},
                      "object": {"shape": "triangle", "side": 10.0, "mass_ratio": 1.0, "restitution_right": alpha_2},
                      "run": {"duration": duration, "equilibration": 500.0, "sample_interval": 2.0, "seed": seed},
                      "edmd": {"decorrelate": decorrelate}})


def test_decorrelation_removes_recollisions_and_keeps_the_invariants():
    """With [edmd] decorrelate the disk that hit the object is moved to a free place outside the
    object's region: nothing overlaps, energy and x-momentum stay exact, and recollisions fall
    from ~9 % to below 1 % (the rest: moved disks that reach the object again unscattered)."""
    spec = elastic_object(1000, 200.0, decorrelate=True).replace("edmd.check_overlap", True)
    stepper = EdmdStepper(spec)
    e0, p0 = stepper.kinetic_energy(), stepper.momentum_x()
    stepper.advance(3000.0)                       # check_overlap: raises at any overlap
    assert abs(stepper.kinetic_energy() - e0) < 1e-10 * e0
    assert abs(stepper.momentum_x() - p0) < 1e-11 * spec.gas.n_disks
    assert stepper.counters()["object_collisions"] > 1000
    with_control = get_engine("edmd")(spec.replace("run.duration", 6000.0), progress=False).summary
    without = get_engine("edmd")(spec.replace({"run.duration": 6000.0, "edmd.decorrelate": False}),
                                 progress=False).summary
    assert with_control["recollision_fraction"] < 0.01 < 0.05 < without["recollision_fraction"]


def test_decorrelation_is_not_neutral_at_finite_density():
    """The control experiment of removing recollisions is itself not equilibrium dynamics: with an
    elastic object in an elastic gas (n = 0.025, where the real dynamics gives eta = 1), moving
    every hit disk away empties the object's surroundings of outgoing disks, so incoming disks
    reach it less scattered and the object runs hotter than the gas (measured eta = 1.22 +- 0.02;
    the excess grows with the density and vanishes as n -> 0: docs/validation.md)."""
    real = get_engine("edmd")(elastic_object(1000, 200.0, decorrelate=False), progress=False).summary
    moved = get_engine("edmd")(elastic_object(1000, 200.0, decorrelate=True), progress=False).summary
    assert real["eta_err"] < 0.03 and moved["eta_err"] < 0.03
    assert abs(real["eta"] - 1.0) < 3 * real["eta_err"]
    assert moved["eta"] - 1.0 > 5 * moved["eta_err"], (moved["eta"], moved["eta_err"])
