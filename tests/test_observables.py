"""Observables from a collision log are exact integrals of the piecewise-constant V(t)."""

import math

import numpy as np
import pytest

from granratchet_md.observables import Window, WindowStatistics, measure
from granratchet_md.records import COLLISION_LOG_DTYPE, SAMPLE_DTYPE, as_records, log_rows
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


def test_a_window_added_in_chunks_gives_the_numbers_of_the_whole_window():
    """The statistics stream: the window handed over in uneven chunks (each with the collisions
    before its last sample, as records or as the kernels' rows) gives bit-identical summaries,
    P(V), W and kept logs."""
    spec = Spec.from_dict(small_dict())
    log, V, _, samples = synthetic(n_jumps=3000)
    whole = measure(spec, log, samples, Window(10.0, 110.0, V[0]))
    chunked = WindowStatistics(spec, keep_logs=True)
    cuts = [0, 1, 2, 17, 18, 60, 101]
    for a, b in zip(cuts[:-1], cuts[1:]):
        part = samples[a:b]
        lo = -np.inf if a == 0 else samples["time"][a - 1]
        rows = log[(log["time"] >= lo) & (log["time"] < part["time"][-1])]
        if a % 2:                    # the kernels' rows: the records' fields as float64 columns
            rows = log_rows(rows)
            np.testing.assert_array_equal(as_records(rows, COLLISION_LOG_DTYPE), log[(log["time"] >= lo)
                                                                                    & (log["time"] < part["time"][-1])])
        chunked.add(rows, part, V[0] if a == 0 else None)
    r = chunked.measurement()
    assert r.summary == whole.summary
    np.testing.assert_array_equal(r.p_V.density, whole.p_V.density)
    np.testing.assert_array_equal(r.W.counts, whole.W.counts)
    np.testing.assert_array_equal(r.collision_log, log)
    for key in whole.series:
        np.testing.assert_array_equal(r.series[key], whole.series[key])


def test_streaming_keeps_memory_bounded():
    """Without kept logs the state of a window 16x longer than the block capacity holds at most
    the capacity's blocks and no log."""
    spec = Spec.from_dict(small_dict())
    log, V, _, samples = synthetic(n_jumps=400)
    statistics = WindowStatistics(spec)
    statistics.add(log, samples, V[0])
    t, period = samples["time"], samples["time"][-1] - samples["time"][0]
    for k in range(1, 700):          # the same 100 intervals again and again, shifted in time
        shifted_log, shifted = log.copy(), samples[1:].copy()
        shifted_log["time"] += k * period
        shifted["time"] = t[1:] + k * period
        shifted_log["V_before"][0] = statistics.V_now[0]
        statistics.add(shifted_log, shifted)
    state = statistics.get_state()
    assert statistics.series.count == 700 * 100
    capacity = statistics.series.CAPACITY
    assert capacity // 2 <= len(state["series.blocks"]) < capacity and statistics.series.shape[1] == 32
    assert "kept_log" not in state and statistics.measurement().collision_log is None
    assert statistics.measurement().summary["mean_V_err"] > 0


def test_test_objects_read_from_one_log_in_time_order_are_each_object_on_its_own():
    """K = 3 objects whose collisions interleave in one time-ordered log: mean_V, T_r and xi are
    the means over the objects of what each object's log gives alone, and a chunked window gives
    the same numbers."""
    spec = Spec.from_dict(small_dict())
    parts = [synthetic(n_jumps=300 + 50 * k, seed=10 + k) for k in range(3)]
    log = np.concatenate([p[0] for p in parts])
    log["object"] = np.repeat(np.arange(3), [len(p[0]) for p in parts])
    log = log[np.argsort(log["time"], kind="stable")]
    samples, V_start = parts[0][3], np.array([p[1][0] for p in parts])
    together = measure(spec, log, samples, Window(10.0, 110.0, V_start)).summary
    alone = [measure(spec, p[0], samples, Window(10.0, 110.0, p[1][0])).summary for p in parts]
    for key in ("mean_V", "T_r", "xi"):
        assert together[key] == pytest.approx(np.mean([s[key] for s in alone]), rel=1e-12), key
    assert together["collision_rate_all"] == pytest.approx(len(log) / (3 * 100.0))
    chunked = WindowStatistics(spec)
    for a, b in ((0, 40), (40, 41), (41, 101)):
        lo = -np.inf if a == 0 else samples["time"][a - 1]
        rows = log[(log["time"] >= lo) & (log["time"] < samples["time"][b - 1])]
        chunked.add(rows, samples[a:b], V_start if a == 0 else None)
    assert chunked.measurement().summary == together


def test_window_capacity_keeps_the_block_table_small_for_many_test_objects():
    """4096 blocks up to ~100 test objects (every preset's window), then halved so that blocks x
    series stay within WINDOW_VALUES, never below MIN_CAPACITY; a window of 1024 test objects
    keeps both its block series at that capacity, so their blocks stay the same intervals."""
    from granratchet_md.observables import MIN_CAPACITY, WINDOW_VALUES, window_capacity
    from granratchet_md.spec import load_spec
    from granratchet_md.statistics import BlockSeries

    assert window_capacity(4) == window_capacity(5 * 64 + 7) == BlockSeries.CAPACITY
    for series in (5 * 256 + 7, 5 * 1024 + 7, 10 ** 6):
        c = window_capacity(series)
        assert c >= MIN_CAPACITY and (c * series <= WINDOW_VALUES or c == MIN_CAPACITY) and c % 2 == 0
        assert c == MIN_CAPACITY or 2 * c * series > WINDOW_VALUES
    spec = load_spec("triangle").replace({"dsmc.test_objects": 1024})
    window = WindowStatistics(spec)
    window._start(np.zeros(1, dtype=SAMPLE_DTYPE), np.zeros(1024))
    assert window.series.blocks.shape[0] == window.object_series.blocks.shape[0] == 256


def test_tally_counts_the_jump_keys_as_a_sort_does():
    """:func:`paths.tally` (a counter per pair of fine bins) gives the distinct jump keys and
    their counts that numpy.unique gives, for keys whose bins lie in [lo, lo + size)."""
    from granratchet_md.paths import JUMP_KEY_OFFSET, JUMP_KEY_SCALE, tally

    rngen = np.random.default_rng(5)
    lo, size = -40, 90
    bins_from = rngen.integers(lo, lo + size, 20000)
    bins_to = np.clip(bins_from + rngen.integers(-5, 6, 20000), lo, lo + size - 1)
    keys = (bins_from + JUMP_KEY_OFFSET) * JUMP_KEY_SCALE + bins_to + JUMP_KEY_OFFSET
    distinct, counts = tally(keys, lo, size)
    expected = np.unique(keys, return_counts=True)
    np.testing.assert_array_equal(distinct, expected[0])
    np.testing.assert_array_equal(counts, expected[1])
    empty = tally(keys[:0], lo, size)
    assert len(empty[0]) == len(empty[1]) == 0
