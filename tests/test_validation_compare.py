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
    row = next(r for r in c.rows if r.observable == "mean_V")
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
