"""One vocabulary for both simulations: every summary key of the contract, one diagnostics
shape, and counters that mean the same thing in both engines (checked against what they count),
or carry different names (``events`` in EDMD, ``candidates`` in DSMC)."""

import pytest

from granratchet_md.engines import get_engine
from granratchet_md.results import COUNTERS, DIAGNOSTICS_KEYS, SHARED_COUNTERS, SUMMARY_KEYS
from granratchet_md.spec import load_spec

SPEC = {"gas": {"n_disks": 200, "packing_fraction": 0.03, "restitution": 0.9},
        "bath": {"relaxation_time": 30.0},
        "object": {"shape": "triangle", "side": 4.0, "mass_ratio": 0.5, "restitution_right": 0.5},
        "run": {"duration": 600.0, "equilibration": 0.0, "sample_interval": 2.0, "seed": 2},
        "edmd": {"bath_interval": 0.4, "near_interval": "inf"}, "dsmc": {"bath_step": 0.4}}
OWN = {"edmd": "events", "dsmc": "candidates"}


@pytest.fixture(scope="module")
def results():
    spec = load_spec(SPEC)
    return spec, {engine: get_engine(engine)(spec, progress=False, keep_logs=True) for engine in OWN}


@pytest.mark.parametrize("engine", list(OWN))
def test_summary_keys_and_diagnostics_shape_are_the_contract(results, engine):
    _, runs = results
    r = runs[engine]
    assert set(SUMMARY_KEYS) <= set(r.summary)
    other = OWN["dsmc" if engine == "edmd" else "edmd"]
    assert isinstance(r.summary[OWN[engine]], int) and r.summary[OWN[engine]] > 0 and r.summary[other] is None
    assert set(DIAGNOSTICS_KEYS) | {"objects"} == set(r.diagnostics)
    counters = r.diagnostics["counters"]
    assert set(counters) <= set(COUNTERS) and set(SHARED_COUNTERS) <= set(counters)
    assert counters[OWN[engine]] == r.summary[OWN[engine]] and other not in counters


@pytest.mark.parametrize("engine", list(OWN))
def test_shared_counters_count_the_same_things(results, engine):
    """With the window starting at t = 0 the counters equal what the summary measured:
    ``collisions`` the disk-disk collisions (disk_collision_rate N T / 2), ``object_collisions``
    the collision log's rows, and ``bath_kicks`` one kick of one disk per interval 0.4 in both
    engines (EDMD's round-robin kicks, DSMC's split bath)."""
    spec, runs = results
    r = runs[engine]
    c, s, n = r.diagnostics["counters"], r.summary, spec.gas.n_disks
    assert c["collisions"] == pytest.approx(s["disk_collision_rate"] * n * s["duration"] / 2, rel=1e-12)
    assert c["object_collisions"] == len(r.collision_log) > 100
    kicks = n * spec.run.duration / 0.4
    assert abs(c["bath_kicks"] - kicks) <= n, (c["bath_kicks"], kicks)   # within one round
    if engine == "dsmc":
        assert c["bath_kicks"] % n == 0                                   # it kicks the whole gas at once


@pytest.mark.parametrize("engine", list(OWN))
def test_wall_seconds_is_the_whole_run_analysis_included(results, engine):
    """``wall_seconds`` is the whole call of ``run`` and ``diagnostics["seconds"]`` splits it
    into setup, stepping and the analysis of the window after it (issue 20: time that is
    honest); the analysis of a real window takes measurable time."""
    _, runs = results
    r = runs[engine]
    parts = r.diagnostics["seconds"]
    assert set(parts) == {"setup", "stepping", "analysis"}
    assert all(v > 0 for v in parts.values()), parts
    assert r.summary["wall_seconds"] == pytest.approx(sum(parts.values()), rel=1e-9)
