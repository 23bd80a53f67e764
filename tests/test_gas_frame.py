"""Gas-frame observables and measured molecular chaos: u(t) exact, W = V - u integrated
exactly, the equilibrium law T_r_gas = T_b (1 + M/(N m)), recollision flags exact."""

import numpy as np
import pytest

from granratchet_md.edmd import layout as L
from granratchet_md.edmd.stepper import Stepper as EdmdStepper
from dsmc.stepper import Stepper as DsmcStepper
from granratchet_md.engines import get_engine
from granratchet_md.paths import N_COUNTS, W1, W2, integrate_paths
from granratchet_md.records import log_rows
from granratchet_md.records import COLLISION_LOG_DTYPE
from granratchet_md.spec import load_spec
from granratchet_md.statistics import BlockSeries


def test_gas_frame_means_integrate_the_piecewise_path_exactly():
    """W = V - u with V piecewise constant and u linear between samples and collisions (jumping
    at a collision by the disk's share of the impulse): the interval means of W and W^2 against
    a fine Riemann sum of the same path."""
    grid = np.array([0.0, 1.0, 2.0, 3.0])
    u_at = np.array([0.1, -0.2, 0.3, 0.05])
    log = np.zeros(3, COLLISION_LOG_DTYPE)
    log["time"] = [0.4, 1.0, 2.5]                 # one collision exactly at a sample time
    log["V_before"] = [0.5, -0.3, 0.7]
    log["V_after"] = [-0.3, 0.7, 0.2]
    reaction = -0.25
    # u is linear between known points; at a collision it is log["u"] just before, and jumps
    log["u"] = [0.1 + 0.4 * (-0.3), -0.2, -0.2 + 0.5 * 0.5]
    series, counts, V_end = BlockSeries(5, capacity=4), np.empty((3, N_COUNTS)), np.empty(3)   # blocks of 1 interval
    bad = integrate_paths(grid, u_at, np.zeros(4), log_rows(log), np.array([0.5]), reaction, 0.0, 0.01, -100,
                          np.zeros(200), series.arrays(), counts, np.zeros(4), V_end,
                          np.empty(len(log), dtype=np.int64))
    assert series.count == 3 and series.kept().shape == (5, 3)
    with pytest.raises(ValueError, match="counts"):      # a counts array one column short: refused, not overrun
        integrate_paths(grid, u_at, np.zeros(4), log_rows(log), np.array([0.5]), reaction, 0.0, 0.01, -100,
                        np.zeros(200), BlockSeries(5, capacity=4).arrays(), np.empty((3, N_COUNTS - 1)), np.zeros(4),
                        np.empty(3), np.empty(len(log), dtype=np.int64))
    w1, w2 = series.kept()[W1], series.kept()[W2]
    assert bad == 0 and list(counts[:, 1]) == [1, 1, 1] and list(V_end) == [-0.3, 0.7, 0.2]
    t = np.linspace(0.0, 3.0, 3_000_001)[:-1] + 0.5e-6

    def path(t):
        V = np.select([t < 0.4, t < 1.0, t < 2.5], [0.5, -0.3, 0.7], 0.2)
        u = np.empty_like(t)
        pts = [(0.0, 0.1, 0.1), (0.4, log["u"][0], log["u"][0] + reaction * -0.8), (1.0, -0.2, -0.2),
               (1.0, -0.2, -0.2 + reaction * 1.0), (2.0, 0.3, 0.3), (2.5, log["u"][2], log["u"][2] + reaction * -0.5),
               (3.0, 0.05, 0.05)]
        for (a, _, ua), (b, ub, _) in zip(pts[:-1], pts[1:]):
            sel = (t >= a) & (t < b)
            u[sel] = ua + (ub - ua) * (t[sel] - a) / (b - a) if b > a else ua
        return V - u

    W = path(t)
    for k in range(3):
        sel = (t >= grid[k]) & (t < grid[k + 1])
        assert w1[k] == pytest.approx(W[sel].mean(), abs=1e-6)
        assert w2[k] == pytest.approx((W[sel] ** 2).mean(), abs=1e-6)


def test_edmd_u_is_the_exact_mean_x_velocity():
    """EDMD keeps the disks' x-velocity sum through kicks and object collisions: at any stop it
    equals the sum of the disks' velocities to round-off."""
    spec = load_spec({"gas": {"n_disks": 300, "packing_fraction": 0.03, "restitution": 0.8},
                      "bath": {"relaxation_time": 10.0},
                      "object": {"shape": "triangle", "side": 4.0, "mass_ratio": 0.3, "restitution_right": 0.3},
                      "run": {"duration": 500.0, "equilibration": 0.0, "sample_interval": 7.3, "seed": 2}})
    stepper = EdmdStepper(spec)
    for t in np.linspace(1.0, 300.0, 13):
        stepper.advance(t)
        exact = float(np.sum(stepper.state.P[:, L.VX]))
        assert abs(stepper.state.O[L.SUMVX] - exact) < 1e-11 * spec.gas.n_disks
    assert stepper.counters()["object_collisions"] > 50 and stepper.counters()["bath_kicks"] > 1000


@pytest.mark.parametrize("engine, duration", [("dsmc", 2e6), ("edmd", 5e5)])
def test_equilibrium_gas_frame_temperature_carries_the_centre_of_mass_noise(engine, duration):
    """Everything elastic, bath on: the stationary state is canonical, so V and u are independent
    Maxwellians and T_r = T_b in the lab while T_r_gas = M Var(V - u) = T_b (1 + M/(N m)) (here
    1.5: a 1/N effect of the gas's centre-of-mass motion, docs/derivations.md). For DSMC this
    holds only because the undrawn bath noise of its lazily updated disks is added (0.108 here:
    the run is long enough for that to be 7 errors, 0.0156; at 1.2e6 the error of three seeds
    was 0.0155-0.0199, too close to 6 errors for the check of the test's power to be robust)."""
    spec = load_spec({"gas": {"n_disks": 100, "packing_fraction": 0.02, "restitution": 1.0},
                      "bath": {"relaxation_time": 20.0},
                      "object": {"shape": "triangle", "side": 4.0, "mass_ratio": 0.02, "restitution_right": 1.0},
                      "run": {"duration": duration, "equilibration": 500.0, "sample_interval": 2.0, "seed": 4}})
    s = get_engine(engine)(spec, progress=False).summary
    expected = 1.0 + spec.object.mass / (spec.gas.n_disks * spec.gas.mass)
    assert s["T_r_gas_err"] < 0.035 * expected and s["T_r_err"] < 0.035
    assert abs(s["T_r_gas"] - expected) < 3 * s["T_r_gas_err"], (s["T_r_gas"], s["T_r_gas_err"])
    assert abs(s["T_r"] - 1.0) < 3 * s["T_r_err"], (s["T_r"], s["T_r_err"])
    assert abs(s["mean_V_gas"]) < 3 * s["mean_V_gas_err"]
    if engine == "dsmc":   # the undrawn noise's share of T_r_gas is resolved: without it, >= 6 errors low
        stepper = DsmcStepper(spec, spec.run.seed)
        stepper.advance(spec.run.equilibration + spec.run.duration)
        undrawn = spec.object.mass * np.mean(stepper.measured()[1]["var_vx"]) / spec.gas.n_disks ** 2
        assert undrawn > 6 * s["T_r_gas_err"], (undrawn, s["T_r_gas_err"])


@pytest.mark.parametrize("engine", ["edmd", "dsmc"])
def test_logged_approach_speed_is_the_one_the_impulse_used(engine):
    """The log's approach speed w (the cut's quantity) against the object's jump, computed
    independently from the other columns: for an elastic object eq. "rules" gives
    |Delta V| = eps^2 |n_x| 2 w / (1 + eps^2 n_x^2), so w = |Delta V| (1 + eps^2 n_x^2) / (2 eps^2 |n_x|)."""
    spec = load_spec({"gas": {"n_disks": 200, "packing_fraction": 0.03, "restitution": 1.0},
                      "bath": {"relaxation_time": 30.0},
                      "object": {"shape": "triangle", "side": 4.0, "mass_ratio": 0.5,
                                 "restitution_left": 1.0, "restitution_right": 1.0},
                      "run": {"duration": 3000.0, "equilibration": 0.0, "sample_interval": 2.0, "seed": 4}})
    log = get_engine(engine)(spec, progress=False, keep_logs=True).collision_log
    eps2, nx = spec.gas.mass / spec.object.mass, log["normal_x"]
    use = np.abs(nx) > 0.1                 # the left face and the two right faces (|n_x| = 1, 1/2)
    w = np.abs(log["V_after"] - log["V_before"])[use] * (1.0 + eps2 * nx[use] ** 2) / (2.0 * eps2 * np.abs(nx[use]))
    assert use.sum() > 500 and np.all(log["approach_speed"] > 0.0)
    np.testing.assert_allclose(log["approach_speed"][use], w, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("objects", [1, 300])
def test_dsmc_recollision_flags_are_exact_without_disk_collisions(objects):
    """With disks of negligible diameter no disk-disk collision happens, so an object collision
    is a recollision exactly when its disk has collided with the same object before (the log
    starts at t = 0): a test object's memory is interrupted by disk-disk collisions only, not by
    the other test objects, which are not part of its system. With 300 test objects the flags of
    the objects past 126 and 255 are checked too (an int8 flag missed the former and took objects
    256 apart for one another)."""
    spec = load_spec({"gas": {"n_disks": 30, "box": [40.0, 40.0], "diameter": 1e-9, "restitution": 1.0},
                      "bath": {"relaxation_time": 5.0},
                      "object": {"shape": "triangle", "side": 4.0, "mass_ratio": 0.5, "restitution_right": 0.5},
                      "run": {"duration": 3000.0 if objects == 1 else 4000.0, "equilibration": 0.0,
                              "sample_interval": 1.0, "seed": 6},
                      "dsmc": {"test_objects": objects}})
    result = get_engine("dsmc")(spec, progress=False, keep_logs=True)
    log = result.collision_log
    seen, expected = set(), []
    for disk, obj in zip(log["disk"].tolist(), log["object"].tolist()):
        expected.append(int((disk, obj) in seen))
        seen.add((disk, obj))
    expected = np.array(expected)
    assert len(log) > 200 and len({disk for disk, _ in seen}) == 30 and 0 < expected.mean() < 1
    np.testing.assert_array_equal(log["recollision"], expected)
    assert result.summary["recollision_fraction_all"] == pytest.approx(np.mean(expected))
    if objects > 1:
        for lo, hi in ((0, 127), (127, 256), (256, objects)):
            in_range = (log["object"] >= lo) & (log["object"] < hi)
            assert expected[in_range].sum() > 20, (lo, hi, expected[in_range].sum())


def test_edmd_single_disk_recollides_every_time():
    """One disk and the object in a periodic box without bath: after its first hit every object
    collision of the disk is a recollision."""
    spec = load_spec({"gas": {"n_disks": 1, "box": [24.0, 24.0], "restitution": 1.0},
                      "bath": {"relaxation_time": "inf"},
                      "object": {"shape": "triangle", "side": 3.0, "mass_ratio": 0.5, "restitution_right": 1.0},
                      "run": {"duration": 3000.0, "equilibration": 0.0, "sample_interval": 1.0, "seed": 2},
                      "edmd": {"cell_size": 3.0}})
    result = get_engine("edmd")(spec, progress=False, keep_logs=True)
    rec = result.collision_log["recollision"]
    assert len(rec) > 20 and rec[0] == 0 and np.all(rec[1:] == 1) and np.all(result.collision_log["disk"] == 0)


def _scripted_piston(with_partner: bool):
    """A heavy piston (its left face at x = 19.5 for disk centres) and disk A at x = 16.5 moving
    at +1: A hits the piston at t = 3 and bounces back at -1. With the partner B (x = 8, moving at
    +0.5) A meets B head-on at t = 9 (x = 13.5) and takes B's +0.5, so it hits the piston again
    at t = 21, its previous collision being with B. Alone, A wraps round the periodic box and
    hits the piston's right face at t = 42, its previous collision being with the piston."""
    from granratchet_md.edmd.kernel import initialise

    spec = load_spec({"gas": {"n_disks": 2 if with_partner else 1, "box": [40.0, 40.0], "restitution": 1.0},
                      "bath": {"relaxation_time": "inf"},
                      "object": {"shape": "piston", "side": 4.0, "mass_ratio": 1e-6},
                      "run": {"duration": 30.0 if with_partner else 50.0, "equilibration": 0.0,
                              "sample_interval": 1.0},
                      "edmd": {"cell_size": 4.0}})
    stepper = EdmdStepper(spec, 1, object_position=(20.0, 20.0))
    P, O = stepper.state.P, stepper.state.O
    P[:, :] = 0.0
    P[0, [L.X, L.Y, L.VX, L.VY]] = 16.5, 20.0, 1.0, 0.0
    if with_partner:
        P[1, [L.X, L.Y, L.VX, L.VY]] = 8.0, 20.0, 0.5, 0.0
    stepper.state.R[:, L.TLAST] = -np.inf
    O[L.OV] = 0.0
    initialise(stepper.state, 0.0)
    return stepper


@pytest.mark.parametrize("with_partner", [False, True])
def test_edmd_a_disk_disk_collision_clears_the_recollision_flag(with_partner):
    stepper = _scripted_piston(with_partner)
    stepper.advance(stepper.spec.run.duration)
    log = stepper.measured()[0]
    assert np.all(log["disk"] == 0)
    if with_partner:
        assert stepper.counters()["collisions"] == 1
        np.testing.assert_allclose(log["time"], [3.0, 21.0], atol=1e-3)   # the piston creeps at ~2e-6
        assert log["recollision"].tolist() == [0, 0]      # A's previous collision was with B
    else:
        np.testing.assert_allclose(log["time"], [3.0, 42.0], atol=1e-3)
        assert log["recollision"].tolist() == [0, 1]      # A's previous collision was the piston


def test_dsmc_a_disk_disk_collision_clears_the_recollision_flag():
    """Two disks and an object, everything elastic: any disk-disk collision involves both disks,
    and the gas samples (every 0.5) count them. For each object collision whose disk hit the
    object before, the samples around the two collisions tell whether a disk-disk collision came
    in between (then it is not a recollision) or none did (then it is); undecided pairs (a
    disk-disk collision within a sample interval of either end) are skipped."""
    spec = load_spec({"gas": {"n_disks": 2, "box": [20.0, 20.0], "restitution": 1.0},
                      "bath": {"relaxation_time": "inf"},
                      "object": {"shape": "triangle", "side": 4.0, "mass_ratio": 0.5},
                      "run": {"duration": 2.0e4, "equilibration": 0.0, "sample_interval": 0.5, "seed": 3}})
    stepper = DsmcStepper(spec, 3)
    stepper.advance(spec.run.duration)
    log, samples, _ = stepper.measured()
    t_s, n_dd = samples["time"], samples["n_dd"]
    checked = {0: 0, 1: 0}
    for k in range(len(log)):
        earlier = np.flatnonzero(log["disk"][:k] == log["disk"][k])
        if not len(earlier):
            assert log["recollision"][k] == 0      # the disk's first object collision
            continue
        t0, t1 = log["time"][earlier[-1]], log["time"][k]
        outer = n_dd[np.searchsorted(t_s, t1, side="left")] - n_dd[np.searchsorted(t_s, t0, side="right") - 1]
        inner = n_dd[np.searchsorted(t_s, t1, side="right") - 1] - n_dd[np.searchsorted(t_s, t0, side="left")]
        if outer == 0 or inner > 0:
            expected = int(outer == 0)
            assert log["recollision"][k] == expected, (k, t0, t1, outer, inner)
            checked[expected] += 1
    assert checked[0] > 30 and checked[1] > 30, checked
