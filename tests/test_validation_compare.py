"""The comparison rule: combined errors, systematic allowance of theory engines, calibration."""

import math

import numpy as np
import pytest

from granratchet_md.engines import systematic
from validation.compare import OBSERVABLES, Z_MAX, combine, compare, engine_pairs


def summary(**values):
    out = dict.fromkeys([k for o in OBSERVABLES for k in (o, f"{o}_err")])
    out.update(values)
    return out


def test_simulations_are_judged_on_combined_standard_errors():
    a = [summary(T_r=1.00, T_r_err=0.03)]
    b = [summary(T_r=1.10, T_r_err=0.04)]
    c = compare(a, b, "dsmc", "edmd")
    (row,) = c.rows
    assert row.sigma == pytest.approx(0.05)
    assert row.z == pytest.approx(-2.0) and row.passed and c.passed
    b_far = [summary(T_r=1.20, T_r_err=0.04)]
    assert not compare(a, b_far, "dsmc", "edmd").passed  # 4 sigma


def test_theory_gets_only_its_stated_allowance():
    sim = [summary(eta=0.80, eta_err=0.01)]
    close = compare([summary(eta=0.83)], sim, "moments", "dsmc")
    (row,) = close.rows
    assert row.a.err == 0.0
    assert row.sigma == pytest.approx(math.hypot(0.01, systematic("moments") * 0.80))
    assert close.passed
    far = compare([summary(eta=0.80 + 1.01 * Z_MAX * row.sigma)], sim, "moments", "dsmc")
    assert not far.passed


def test_mean_V_is_scaled_by_the_thermal_velocity():
    M = 4.0
    sim = [summary(mean_V=0.001, mean_V_err=0.002, T_r=1.0, T_r_err=0.01)]
    theory = [summary(mean_V=0.003, T_r=1.0)]
    c = compare(theory, sim, "master", "dsmc", object_mass=M)
    row = next(r for r in c.rows if r.observable == "mean_V_gas")   # runs without gas keys: the lab ones
    assert row.relative == pytest.approx(0.002 / math.sqrt(1.0 / M))  # not 200 %
    assert row.sigma == pytest.approx(math.hypot(0.002, systematic("master") * 0.5))


def test_replicas_combine_as_independent_means():
    est = combine([summary(T_g=1.0, T_g_err=0.3), summary(T_g=2.0, T_g_err=0.4)], "T_g", "dsmc")
    assert est.value == pytest.approx(1.5) and est.err == pytest.approx(0.25) and est.replicas == 2
    assert combine([summary(T_g=1.0)], "T_g", "dsmc") is None  # a simulation without error is not judged


def test_pass_rate_of_true_agreement_is_the_stated_one():
    """Independent Gaussian estimates of equal truths pass at 0.9973^k for k observables."""
    rng = np.random.default_rng(5)
    keys = ("T_r", "T_g", "eta", "collision_rate")
    trials, passed = 4000, 0
    for _ in range(trials):
        a, b = {}, {}
        for k in keys:
            ea, eb = rng.uniform(0.01, 0.1, size=2)
            a |= {k: 1.0 + ea * rng.normal(), f"{k}_err": ea}
            b |= {k: 1.0 + eb * rng.normal(), f"{k}_err": eb}
        passed += compare([summary(**a)], [summary(**b)], "dsmc", "edmd").passed
    expected = 0.9973 ** len(keys)
    assert passed / trials == pytest.approx(expected, abs=3 * math.sqrt(expected * (1 - expected) / trials))


def test_pairs_follow_engine_order():
    assert engine_pairs(["edmd", "moments", "dsmc"]) == [("moments", "dsmc"), ("moments", "edmd"), ("dsmc", "edmd")]


def test_the_gas_frame_is_compared_where_the_runs_have_it():
    sim = [summary(eta=0.70, eta_err=0.01, eta_gas=0.80, eta_gas_err=0.01)]
    theory = [summary(eta=0.80, eta_gas=0.80)]
    (row,) = compare(theory, sim, "master", "dsmc").rows
    assert row.observable == "eta_gas" and row.b.value == 0.80 and row.passed


def test_a_differing_point_gives_the_sizes_of_its_pairs_causes_and_judges_nothing_by_them():
    """master vs dsmc differs by 10 % of T_r: "differs" whatever the measured causes (M/(N m) =
    0.25 or 0.01 is context, largest first), "agrees" when it passes."""
    from validation.causes import AGREES, DIFFERS

    sim = [summary(T_r_gas=1.10, T_r_gas_err=0.01, T_g=1.0, T_g_err=0.001, tau_dr0=1e4)]
    theory = [summary(T_r_gas=1.00, T_g=1.0, tau_dr0=1e4)]
    context = {"M": 100.0, "m": 1.0, "N": 400, "phi": 0.02, "tau_b": 100.0}
    c = compare(theory, sim, "master", "dsmc", context=context)
    assert not c.passed and c.verdict == DIFFERS and c.causes[0] == ("finite N", 0.25)
    c = compare(theory, sim, "master", "dsmc", context={**context, "N": 10000})
    assert c.verdict == DIFFERS and dict(c.causes)["finite N"] == 0.01
    close = compare(theory, [summary(T_r_gas=1.0, T_r_gas_err=0.01)], "master", "dsmc", context=context)
    assert close.verdict == AGREES


def test_a_step_onto_a_rung_whose_ingredient_is_absent_is_unexplained_only_beyond_its_errors():
    """In an elastic gas dsmc_rest's ingredient (the gas's own velocity distribution) is absent:
    its step from master must vanish, so beyond 3 errors it is unexplained and the findings say
    so with its numbers; within them, or onto a rung whose ingredient is present, it is not."""
    from validation.ladder import ABSENT, rungs_of, unexplained_sentence

    why = {"dsmc_rest": ABSENT["dsmc_rest"][0]}
    master = [summary(eta_gas=0.90)]
    off = {"master": master, "dsmc_rest": [summary(eta_gas=0.95, eta_gas_err=0.01)],
           "dsmc_test": [summary(eta_gas=1.00, eta_gas_err=0.01)]}
    rungs = rungs_of(off, "eta_gas", 1.0, why)
    assert [r["unexplained"] for r in rungs] == [None, True, False]
    assert [r["unexplained"] for r in rungs_of(off, "eta_gas", 1.0)] == [None, False, False]
    near = {"master": master, "dsmc_rest": [summary(eta_gas=0.92, eta_gas_err=0.01)]}
    assert rungs_of(near, "eta_gas", 1.0, why)[1]["unexplained"] is False
    skipped = {"master": master, "dsmc_test": [summary(eta_gas=0.95, eta_gas_err=0.01)]}
    assert rungs_of(skipped, "eta_gas", 1.0, {"dsmc_test": "no bath"})[1]["unexplained"] is False
    point = {"label": {"object.restitution_right": 0.5}, "absent": why,
             "observables": {"eta_gas": rungs}}
    sentence = unexplained_sentence([point], ("eta_gas",))
    assert sentence.startswith("Unexplained (") and "master -> dsmc_rest in eta_gas +0.05" in sentence
    point["observables"] = {"eta_gas": rungs_of(near, "eta_gas", 1.0, why)}
    assert unexplained_sentence([point], ("eta_gas",)).startswith("Unexplained: none (of 1 steps")




@pytest.mark.parametrize("side", ["left", "right"])
def test_the_contact_layer_context_is_each_quantity_over_its_equilibrium_value_minus_one(side):
    """The layer's sizes (validation.causes.measure) vanish in an elastic equilibrium: contact
    density at Enskog's flat-wall value, layer temperature T_g, half the layer leaving; each
    departure is signed, and a quantity no run reports is None."""
    from granratchet_md.layer import wall_contact
    from validation.causes import measure

    phi = 0.05
    at_rest = {f"contact_density_{side}": wall_contact(phi), f"layer_temperature_{side}": 1.0,
               f"layer_leaving_fraction_{side}": 0.5}
    names = (f"contact density {side}", f"layer temperature {side}", f"leaving share {side}")
    assert [measure(n, {"a": [at_rest], "b": [], "phi": phi}) for n in names] == [0.0, 0.0, 0.0]
    shuttle = {f"contact_density_{side}": 3.0 * wall_contact(phi), f"layer_temperature_{side}": 0.5,
               f"layer_leaving_fraction_{side}": 0.625}
    got = [measure(n, {"a": [shuttle], "b": [], "phi": phi}) for n in names]
    assert got == pytest.approx([2.0, -0.5, 0.25], rel=1e-12)
    assert all(measure(n, {"a": [{}], "b": [], "phi": phi}) is None for n in names)
