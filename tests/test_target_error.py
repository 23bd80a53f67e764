"""Runs that stop at a target error ([run] target_error): never before the minimum window, at the
first check that meets the target, the maximum duration, resume, and no bias of the mean or of
the error from stopping on the error (one object, and 16 test objects sharing one gas)."""

import math

import numpy as np
import pytest

from granratchet_md.driver import save_checkpoint
from granratchet_md.engines import get_engine
from granratchet_md.observables import Window, measure
from granratchet_md.simulation import TargetError, checkpoint_meta, target_errors
from granratchet_md.spec import load_spec
from dsmc.stepper import Stepper

BASE = {"gas": {"n_disks": 400, "packing_fraction": 0.025, "restitution": 0.9},
        "bath": {"relaxation_time": 100.0},
        "object": {"shape": "triangle", "side": 5.0, "mass_ratio": 1.0, "restitution_right": 0.3},
        "run": {"duration": 1.0e6, "equilibration": 500.0, "sample_interval": 2.0, "seed": 3, "target_error": 0.03}}


def check_windows(spec, chunk_time: float, up_to: float) -> list:
    """The window lengths at which the stop rule looks at the errors: the chunk ends (multiples
    of its chunk time, as the driver cuts them) where it is due, up to ``up_to``."""
    rule = TargetError(spec, chunk_time)
    windows, k = [], 1
    while k * rule.chunk_time - spec.run.equilibration <= up_to + rule.chunk_time:
        window = k * rule.chunk_time - spec.run.equilibration
        if rule._due(window):
            windows.append(window)
        k += 1
    return windows


def test_a_reachable_target_stops_at_the_first_check_that_meets_it_and_not_before_the_minimum():
    spec = load_spec(BASE)
    s = get_engine("dsmc")(spec, progress=False).summary
    assert s["target_reached"] is True and s["duration"] < 0.1 * BASE["run"]["duration"]
    errors = target_errors(spec, s)
    assert max(errors) <= 0.03
    assert s["mean_V_gas_err"] / math.sqrt(s["T_r_gas"] / 1.0) == pytest.approx(errors[0])
    chunk = Stepper(spec, spec.run.seed).chunk_time()
    rule = TargetError(spec, chunk, window=None)
    assert s["duration"] >= rule.minimum                  # never before 100 relaxation times
    windows = check_windows(spec, chunk, s["duration"])
    stop = next(w for w in windows if w >= s["duration"])   # the check it stopped at ...
    assert stop - s["duration"] < spec.run.sample_interval  # ... (the window ends at its last sample)
    before = [w for w in windows if w < stop]
    if before:   # the check before it had not met the target: it stopped within one growth step
        stepper = Stepper(spec, spec.run.seed)
        stepper.advance(spec.run.equilibration + before[-1])
        log, samples, V_start = stepper.measured()
        window = Window(spec.run.equilibration, samples["time"][-1], V_start)
        earlier = target_errors(spec, measure(spec, log, samples, window).summary)
        assert max(earlier) > 0.03, (before[-1], earlier)
        assert stop <= TargetError.GROWTH * before[-1] + rule.chunk_time
    else:        # the first check, at the minimum window, met it
        assert stop < rule.minimum + rule.chunk_time


def test_an_unreachable_target_stops_at_the_duration_and_says_so():
    spec = load_spec(BASE).replace({"run.target_error": 1e-5, "run.duration": 5000.0})
    s = get_engine("dsmc")(spec, progress=False).summary
    assert s["target_reached"] is False and s["duration"] == 5000.0
    assert get_engine("dsmc")(spec.replace("run.target_error", None), progress=False).summary["target_reached"] is None


def test_a_resumed_target_run_stops_where_the_uninterrupted_one_does(tmp_path):
    spec = load_spec(BASE)
    whole = get_engine("dsmc")(spec, progress=False)
    mid = Stepper(spec, spec.run.seed)
    mid.advance(0.5 * (spec.run.equilibration + whole.summary["duration"]))
    path = tmp_path / "ck.npz"
    save_checkpoint(path, mid.get_state(), checkpoint_meta("dsmc", spec, spec.run.seed, Stepper.STATE_LAYOUT))
    resumed = get_engine("dsmc")(spec, progress=False, checkpoint=path)
    assert resumed.diagnostics["resumed"]
    for key in ("duration", "mean_V_gas", "eta_gas", "eta_gas_err", "target_reached"):
        assert resumed.summary[key] == whole.summary[key], key
    again = get_engine("dsmc")(spec, progress=False, checkpoint=path)   # the run had stopped: it stays
    assert again.summary["duration"] == whole.summary["duration"]


@pytest.mark.parametrize("objects, mass_ratio", [(1, 1.0), (16, 10.0)])
def test_stopping_on_the_error_biases_neither_the_mean_nor_the_error(objects, mass_ratio):
    """Everything elastic (eta = 1 and <V> = 0 exactly, up to terms of order M/(N m) in the gas
    frame): 24 seeds stopped at a 4 % target give a mean eta within 3 s.e. of 1, and
    (eta - 1)/eta_err and <V>/err spread as standard normals (chi^2 of 24 values within its 99 %
    range), i.e. the stopped runs' errors are sound: for one object, and for 16 test objects
    sharing one gas, whose errors come from their joint series. The 16 objects' mean resolves
    0.16 %, so they are light (M/(N m) = 2.5e-4): at M/(N m) = 2.5e-3 their eta_gas is
    0.9945 +- 0.0016, a finite-N term of the test objects' gas frame (docs/dsmc.md)."""
    spec = load_spec(BASE).replace({"gas.restitution": 1.0, "object.restitution_right": 1.0,
                                    "object.mass_ratio": mass_ratio, "run.target_error": 0.04,
                                    "dsmc.test_objects": objects})
    z_eta, z_V, eta = [], [], []
    for seed in range(24):
        s = get_engine("dsmc")(spec, seed=100 + seed, progress=False).summary
        assert s["target_reached"]
        eta.append(s["eta_gas"])
        z_eta.append((s["eta_gas"] - 1.0) / s["eta_gas_err"])
        z_V.append(s["mean_V_gas"] / s["mean_V_gas_err"])
    eta = np.array(eta)
    assert abs(eta.mean() - 1.0) < 3 * eta.std(ddof=1) / math.sqrt(len(eta)), eta.mean()
    for z in (np.array(z_eta), np.array(z_V)):
        chi2 = float(np.sum(z ** 2))
        assert 9.9 < chi2 < 45.6, chi2     # chi^2 with 24 degrees of freedom: 0.5 % and 99.5 % points
