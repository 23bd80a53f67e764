"""Observables from a collision log are exact integrals of the piecewise-constant V(t)."""

import math

import numpy as np
import pytest

from granratchet_md.observables import Window, logs_by_object, measure
from granratchet_md.records import SAMPLE_DTYPE
from granratchet_md.records import COLLISION_LOG_DTYPE
from granratchet_md.spec import Spec

from .conftest import small_dict


def synthetic(n_jumps=400, seed=0):
    """A random piecewise-constant V(t) on [10, 110] and gas samples every 1.0."""
    rngen = np.random.default_rng(seed)
    times = np.sort(rngen.uniform(10.0, 110.0, n_jumps))
    V = rngen.normal(0.2, 0.5, n_jumps + 1)
    log = np.zeros(n_jumps, COLLISION_LOG_DTYPE)
    log["time"], log["V_before"], log["V_after"] = times, V[:-1], V[1:]
    log["normal_x"] = 1.0
    log["approach_speed"] = rngen.uniform(0.0, 0.5, n_jumps)
    log["recollision"] = rngen.integers(0, 2, n_jumps)
    samples = np.zeros(101, SAMPLE_DTYPE)
    samples["time"] = np.linspace(10.0, 110.0, 101)
    samples["sum_vx"] = rngen.normal(0, 1, 101)
    samples["sum_vy"] = rngen.normal(0, 1, 101)
    samples["sum_v2"] = 100 * 2 * 0.8 + rngen.normal(0, 1, 101)  # N = 100 disks at T ~ 0.8
    samples["n_dd"] = np.arange(101) * 40
    return log, V, times, samples


def test_time_averages_are_exact_integrals():
    spec = Spec.from_dict(small_dict())
    log, V, times, samples = synthetic()
    r = measure(spec, log, samples, Window(10.0, 110.0, V[0]))
    dt = np.diff(np.concatenate([[10.0], times, [110.0]]))
    exact = [np.sum(dt * V ** p) / 100.0 for p in (1, 2, 3)]
    s = r.summary
    assert s["mean_V"] == pytest.approx(exact[0], rel=1e-12)
    M = spec.object.mass
    assert s["T_r"] == pytest.approx(M * (exact[1] - exact[0] ** 2), rel=1e-12)
    assert s["xi"] == pytest.approx(exact[2] - 3 * exact[0] * exact[1] + 2 * exact[0] ** 3, rel=1e-10)
    assert s["collision_rate_all"] == pytest.approx(400 / 100.0)
    cut = spec.run.collision_cut * math.sqrt(spec.bath.temperature / spec.gas.mass)
    kept = log["approach_speed"] > cut
    assert 0 < 400 - kept.sum() and s["collision_rate"] == pytest.approx(kept.sum() / 100.0)
    assert s["collision_cut"] == cut
    assert s["recollision_fraction_all"] == np.mean(log["recollision"])
    assert s["recollision_fraction"] == pytest.approx(np.mean(log["recollision"][kept]), rel=1e-12)
    assert s["disk_collision_rate"] == pytest.approx(2 * 4000 / (100 * 100.0))
    assert s["eta"] == pytest.approx(s["T_r"] / s["T_g"], rel=1e-12)
    assert s["mean_V_err"] > 0 and s["T_r_err"] > 0 and s["eta_err"] > 0
    assert s["regime"] in ("i", "ii", "iii", "bath")
    # P(V) integrates to the fraction of time inside the bins; W reproduces the jump counts
    assert np.sum(r.p_V.density * np.diff(r.p_V.edges)) == pytest.approx(1.0, abs=1e-3)
    assert r.W.counts.sum() == pytest.approx(400, abs=2)
    assert np.sum(r.W.time_at) == pytest.approx(100.0, rel=1e-3)


def test_inconsistent_logs_are_refused():
    spec = Spec.from_dict(small_dict())
    log, V, _, samples = synthetic()
    log["V_before"][5] += 0.1
    with pytest.raises(ValueError, match="inconsistent"):
        measure(spec, log, samples, Window(10.0, 110.0, V[0]))


def test_gas_only_result_has_null_object_keys():
    spec = Spec.from_dict(small_dict(object=None))
    _, _, _, samples = synthetic()
    r = measure(spec, None, samples, Window(10.0, 110.0, 0.0))
    assert "mean_V" not in r.summary and r.summary.get("tau_dr0") is None and r.summary["regime"] is None
    assert r.summary["T_g"] > 0 and r.p_V is None and r.W is None


@pytest.mark.parametrize("objects", [1, 5])
def test_logs_by_object_are_the_rows_of_each_object_in_time_order(objects):
    """One sort instead of K masks: each object's rows, in the log's (time) order."""
    rng = np.random.default_rng(3)
    log = np.zeros(400, dtype=COLLISION_LOG_DTYPE)
    log["time"] = np.sort(rng.uniform(0.0, 10.0, len(log)))
    log["object"] = rng.integers(0, objects, len(log))
    logs = logs_by_object(log, objects)
    assert len(logs) == objects and sum(len(part) for part in logs) == len(log)
    for k, part in enumerate(logs):
        np.testing.assert_array_equal(part, log[log["object"] == k])
