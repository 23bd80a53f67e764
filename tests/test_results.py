"""Results: the contract keys, strict JSON, and an exact H5MD round trip read by pyh5md too."""

import json
import math

import h5py
import numpy as np
import pyh5md
import pytest

from granratchet_md.records import COLLISION_LOG_DTYPE

from .conftest import small_dict
from granratchet_md.results import (SUMMARY_KEYS, Histogram, RunResult,
                                    TransitionRates, empty_summary)


def make_result(spec, with_frames=True):
    rngen = np.random.default_rng(2)
    log = np.zeros(50, COLLISION_LOG_DTYPE)
    log["time"] = np.sort(rngen.uniform(0, 10, 50))
    log["V_after"] = rngen.normal(size=50)
    log["V_before"] = np.concatenate([[0.0], log["V_after"][:-1]])
    log["normal_x"], log["normal_y"] = 1.0, 0.0
    summary = empty_summary("dsmc", spec)
    summary.update(mean_V=0.1, mean_V_err=0.01, T_r=0.5, eta=math.nan, regime="iii", events=12)
    edges = np.linspace(-3, 3, 7)
    frames = None
    if with_frames:
        frames = {"time": np.array([0.0, 1.0]), "disks": rngen.uniform(size=(2, spec.gas.n_disks, 2)),
                  "object": rngen.uniform(size=(2, 2))}
    return RunResult(
        engine="dsmc", spec=spec, seed=7, summary=summary,
        series={"time": np.arange(11.0), "T_g": rngen.uniform(size=11), "V": rngen.uniform(size=11)},
        collision_log=log, p_V=Histogram(edges, rngen.uniform(size=6)),
        W=TransitionRates(edges, edges, rngen.uniform(size=(6, 6)), rngen.integers(0, 5, (6, 6)).astype(float),
                          rngen.uniform(size=6)),
        diagnostics={"majorant_exceeded": 0, "note": "x"}, frames=frames)


def test_summary_has_every_contract_key_and_is_strict_json(triangle_spec):
    result = make_result(triangle_spec)
    data = json.loads(result.to_json())
    assert set(SUMMARY_KEYS) <= set(data)
    assert data["eta"] is None  # NaN becomes null
    assert data["spec_hash"] == triangle_spec.spec_hash and data["seed"] == 7
    with pytest.raises(ValueError, match="lacks the keys"):
        RunResult(engine="x", spec=triangle_spec, seed=None, summary={"engine": "x"})


def test_h5md_round_trip_is_exact(tmp_path, triangle_spec):
    result = make_result(triangle_spec)
    path = result.write_h5md(tmp_path / "run.h5")
    back = RunResult.read_h5md(path)
    assert back.engine == result.engine and back.seed == result.seed and back.spec == result.spec
    assert back.diagnostics == result.diagnostics
    for key in SUMMARY_KEYS:
        a, b = result.summary[key], back.summary[key]
        assert a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b)), key
    assert set(back.series) == set(result.series)
    for key in result.series:
        assert np.array_equal(back.series[key], result.series[key])
    assert np.array_equal(back.collision_log, result.collision_log)
    assert np.array_equal(back.p_V.edges, result.p_V.edges) and np.array_equal(back.p_V.density, result.p_V.density)
    for name in ("edges_from", "edges_to", "rate", "counts", "time_at"):
        assert np.array_equal(getattr(back.W, name), getattr(result.W, name))
    for key in ("time", "disks", "object"):
        assert np.array_equal(back.frames[key], result.frames[key])


def test_a_file_written_before_a_summary_key_existed_reads_with_it_none(tmp_path, triangle_spec):
    """Stored runs outlive the summary contract: a file whose summary lacks a key added since
    (e.g. collision_rate_right) reads back with that key None and every other value kept."""
    import h5py

    result = make_result(triangle_spec)
    path = result.write_h5md(tmp_path / "run.h5")
    with h5py.File(path, "r+") as f:
        summary = json.loads(f["granratchet"].attrs["summary"])
        del summary["collision_rate_right"], summary["collision_rate_right_err"]
        f["granratchet"].attrs["summary"] = json.dumps(summary)
    back = RunResult.read_h5md(path)
    assert back.summary["collision_rate_right"] is None and back.summary["collision_rate_right_err"] is None
    assert back.summary["mean_V"] == result.summary["mean_V"] == 0.1


def test_file_is_h5md_conformant_for_pyh5md(tmp_path, triangle_spec):
    path = make_result(triangle_spec).write_h5md(tmp_path / "run.h5")
    with pyh5md.File(str(path), "r") as f:  # asserts version, author and creator
        assert list(f["h5md"].attrs["version"]) == [1, 1]
        assert f["h5md/creator"].attrs["name"] == "granratchet"
        log = pyh5md.element(f["observables"], "collision_log")
        assert log.value.shape == (50, 9)   # every log column but the time, named in "columns"
        T_g = pyh5md.element(f["observables"], "T_g")
        assert T_g.value.shape == (11,) and np.array_equal(T_g.time[()], np.arange(11.0))
        V = pyh5md.element(f["observables"], "V")
        assert np.array_equal(V.time[()], np.arange(11.0)) and np.array_equal(V.step[()], np.arange(11))
    with h5py.File(path, "r") as f:   # the series share one step and one time dataset (hard links)
        obs = f["observables"]
        assert obs["V/time"] == obs["T_g/time"] == obs["sample_time"] and obs["V/step"] == obs["T_g/step"]
        assert obs["collision_log/time"] != obs["V/time"]
        pos = pyh5md.element(f["particles/gas"], "position")
        assert pos.value.shape == (2, triangle_spec.gas.n_disks, 2)
        assert f["particles/gas/box"].attrs["dimension"] == 2
        assert "dsmc" == f["parameters"].attrs["engine"]


def test_writing_is_atomic(tmp_path, triangle_spec):
    path = tmp_path / "run.h5"
    make_result(triangle_spec, with_frames=False).write_h5md(path)
    assert [p.name for p in tmp_path.iterdir()] == ["run.h5"]


def test_every_series_shares_its_sample_times(tmp_path):
    """V, T_g, <v_x>, <v_y> of a real run have one value per sample time, in memory and on disk;
    V is the object's velocity at the sample time (the value after every earlier collision)."""
    import h5py

    from granratchet_md.edmd import run

    spec = {"gas": {"n_disks": 200, "packing_fraction": 0.03, "restitution": 0.9},
            "bath": {"relaxation_time": 30.0},
            "object": {"shape": "triangle", "side": 3.0, "mass_ratio": 0.5, "restitution_right": 0.5},
            "run": {"duration": 40.0, "equilibration": 5.0, "sample_interval": 2.0, "seed": 2}}
    result = run(spec, progress=False, keep_logs=True)
    times = result.series["time"]
    assert len(times) == 21
    for name in ("V", "T_g", "mean_vx", "mean_vy"):
        assert len(result.series[name]) == len(times), name
    log = result.collision_log
    k = 7
    before = log["time"] < times[k]
    assert before.any() and result.series["V"][k] == log["V_after"][before][-1]
    path = result.write_h5md(tmp_path / "r.h5")
    with h5py.File(path) as f:
        for name in ("V", "T_g", "mean_vx", "mean_vy"):
            np.testing.assert_array_equal(f[f"observables/{name}/time"][()], times)


def test_files_are_compressed_and_lean_files_keep_what_the_report_needs(tmp_path, triangle_spec):
    import h5py

    result = make_result(triangle_spec)
    without = RunResult.read_h5md(result.write_h5md(tmp_path / "a.h5", lean=True))
    assert without.collision_log is None and without.summary["mean_V"] == result.summary["mean_V"]
    assert np.array_equal(without.W.counts, result.W.counts)
    for name, values in result.series.items():   # float32 values, read back as float64
        assert without.series[name].dtype == np.float64
        assert np.array_equal(without.series[name], values.astype(np.float32))
        assert name == "time" or not np.array_equal(without.series[name], values)
    with h5py.File(result.write_h5md(tmp_path / "b.h5"), "r") as f:
        assert f["particles/gas/position/value"].compression == "gzip"


def test_sweeps_keep_collision_logs_only_when_asked(tmp_path):
    from concurrent.futures import ThreadPoolExecutor

    from validation.runner import run_sweep
    from validation.store import load_runs
    from validation.sweep import load_sweep

    definition = {"name": "s", "base": small_dict(**{"run.duration": 200.0}), "engines": ["dsmc"],
                  "grid": {"object.restitution_right": [0.5]}}
    for keep, out in ((False, tmp_path / "lean"), (True, tmp_path / "full")):
        sweep = load_sweep({**definition, "keep_logs": keep})
        with ThreadPoolExecutor(1) as pool:
            run_sweep(sweep, out, executor=pool, progress=False, warm=False)
        (record,) = load_runs(out)[0]
        log = record.load_result().collision_log
        assert (log is not None and len(log) > 0) if keep else log is None
