"""EDMD engine invariants: no overlap ever, exact conservation, restart and seed determinism."""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from granratchet_md.driver import CheckpointMismatch, load_checkpoint, save_checkpoint
from granratchet_md.edmd import Stepper, run
from granratchet_md.edmd.layout import STATE_LAYOUT
from granratchet_md.edmd.cells import CELL_SIDE_FACTOR
from granratchet_md.edmd.stepper import OverlapError, bath_epsilon, edmd_parameters
from granratchet_md.spec import load_spec

REPO = Path(__file__).resolve().parents[1]


def spec_dict(n=300, phi=0.08, alpha_dd=1.0, tau_b="inf", obj=None, duration=200.0, **edmd):
    d = {"gas": {"n_disks": n, "packing_fraction": phi, "restitution": alpha_dd},
         "bath": {"relaxation_time": tau_b},
         "run": {"duration": duration, "equilibration": 0.0, "sample_interval": 1.0, "seed": 11}}
    if obj is not None:
        d["object"] = obj
    if edmd:
        d["edmd"] = edmd
    return d


TRIANGLE = {"shape": "triangle", "side": 6.0, "mass_ratio": 0.1,
            "restitution_left": 1.0, "restitution_right": 0.3}
PISTON = {"shape": "piston", "side": 5.0, "mass_ratio": 0.5,
          "restitution_left": 0.7, "restitution_right": 0.3}
POLYGON = {"shape": "polygon", "vertices": [[-2.1, -1.5], [1.8, -2.4], [3.0, 0.4], [0.6, 2.8], [-1.9, 1.6]],
           "vertex_radius": 0.4, "mass_ratio": 0.05, "restitution_left": 0.6, "restitution_right": 0.3}


def assert_no_overlap(stepper):
    gap_dd, gap_obj = stepper.min_gaps()
    sigma = stepper.spec.gas.diameter
    assert gap_dd >= -1e-9 * sigma, f"disk-disk overlap {gap_dd} at t = {stepper.time}"
    assert gap_obj >= -1e-9 * sigma, f"disk-object overlap {gap_obj} at t = {stepper.time}"


CASES = {
    "dense_gas_elastic": spec_dict(n=400, phi=0.3),
    "triangle_inelastic_bath": spec_dict(obj=TRIANGLE, alpha_dd=0.5, tau_b=20.0),
    "piston_inelastic_bath": spec_dict(obj=PISTON, alpha_dd=0.5, tau_b=20.0),
    # alpha_2 = 0: disks stop dead on the right faces and slide (round-off grazing contacts)
    "triangle_sticky": spec_dict(obj=dict(TRIANGLE, restitution_right=0.0, mass_ratio=0.5),
                                 alpha_dd=0.0, tau_b=20.0),
    "rounded_polygon_dense": spec_dict(n=400, phi=0.25, obj=POLYGON, alpha_dd=0.5, tau_b=20.0),
    # strong bath: ~50 kicks per collision, cells shrunk to sigma by the kick-rate rule
    "polygon_strong_bath": spec_dict(n=400, phi=0.1, obj=POLYGON, alpha_dd=0.3, tau_b=1.0),
}


@pytest.mark.parametrize("name", list(CASES))
def test_no_overlap_after_every_chunk(name):
    """Exact periodic check of disks and object after every chunk (incl. alpha_2 = 0.3, alpha_dd = 0.5).

    The object starts straddling the periodic corner, so its images are exercised.
    """
    spec = load_spec(CASES[name])
    Lx, Ly = spec.gas.box
    stepper = Stepper(spec, object_position=(Lx - 1.0, Ly - 0.5))
    assert_no_overlap(stepper)
    for k in range(1, 41):
        stepper.advance(10.0 * k)
        assert_no_overlap(stepper)
    c = stepper.counters()
    assert c["collisions"] > 5000
    if spec.object is not None:
        assert c["object_collisions"] > 100 and c["region_updates"] > 0


def test_runtime_overlap_check_flags_an_overlap():
    spec = load_spec(spec_dict(check_overlap=True))
    stepper = Stepper(spec)
    stepper.advance(1.0)                 # clean run passes the check
    stepper.state.P[1, :5] = stepper.state.P[0, :5]  # force an overlap: same position, velocity and clock
    with pytest.raises(OverlapError):
        stepper.advance(1.0)


def test_elastic_no_bath_conserves_energy_and_momentum():
    """1e6 disk-disk collisions (N = 2000, phi = 0.05) with an elastic triangle of eps^2 = 0.1:
    kinetic energy to 1e-10 relative, x-momentum of disks + object to round-off."""
    obj = dict(TRIANGLE, restitution_right=1.0, side=10.0)
    spec = load_spec(spec_dict(n=2000, phi=0.05, obj=obj))
    stepper = Stepper(spec)
    e0, p0 = stepper.kinetic_energy(), stepper.momentum_x()
    p_scale = spec.gas.mass * np.sum(np.abs(stepper.state.P[:, 2]))
    rate = 2000 / (2 * stepper.knobs["tau_dd"])
    t_end = 1.02e6 / rate
    for k in range(1, 11):
        stepper.advance(t_end * k / 10)
        assert abs(stepper.kinetic_energy() - e0) <= 1e-10 * e0
        assert abs(stepper.momentum_x() - p0) <= 1e-12 * p_scale
    c = stepper.counters()
    assert c["collisions"] >= 1e6 and c["object_collisions"] > 1000
    assert c["tc_activations"] == 0
    assert_no_overlap(stepper)


def test_energy_ledger_balances():
    """Bath input + collisional changes (disk-disk, disk-object) = change of kinetic energy."""
    spec = load_spec(spec_dict(obj=TRIANGLE, alpha_dd=0.6, tau_b=10.0))
    stepper = Stepper(spec)
    e0 = stepper.kinetic_energy()
    stepper.advance(150.0)
    ledger = stepper.energy_ledger()
    turnover = sum(abs(v) for v in ledger.values())
    assert ledger["disk_collisions"] < 0 and ledger["object_collisions"] < 0 and ledger["bath"] > 0
    assert stepper.kinetic_energy() - e0 == pytest.approx(sum(ledger.values()), abs=1e-11 * turnover)


def _bath_object_spec():
    return load_spec(spec_dict(obj=TRIANGLE, alpha_dd=0.7, tau_b=10.0, duration=60.0,
                               bath_interval=0.5, frame_interval=7.0))


def test_chunking_and_restart_are_bit_identical():
    spec = _bath_object_spec()
    one = Stepper(spec)
    one.advance(60.0)
    chunked = Stepper(spec)
    for t in np.linspace(0.37, 60.0, 23):
        chunked.advance(t)
    first = Stepper(spec)
    first.advance(23.3)
    saved = {k: v.copy() for k, v in first.get_state().items()}
    resumed = Stepper(spec)
    resumed.set_state(saved)
    resumed.advance(60.0)
    ref = one.get_state()
    for other in (chunked, resumed):
        state = other.get_state()
        assert set(state) == set(ref)
        for key in ref:
            np.testing.assert_array_equal(state[key], ref[key], err_msg=key)
    assert one.counters()["bath_kicks"] > 0 and one.counters()["object_collisions"] > 0


def test_bath_kicks_every_disk_once_per_interval():
    """Disk i is kicked at (k + (i + 1/2) / N) dt: after time t, #kicks = #{m >= 0: (m + 1/2) dt/N < t}
    (the round-robin schedule alone: no near-object kicks)."""
    spec = _bath_object_spec().replace("edmd.near_interval", "inf")
    stepper = Stepper(spec)
    step = stepper.knobs["bath_interval"] / spec.gas.n_disks
    for t in (0.3, 1.2345, 7.77, 20.0):
        stepper.advance(t)
        assert stepper.counters()["bath_kicks"] == math.ceil(t / step - 0.5)


def test_same_seed_same_numbers_and_seed_matters():
    spec = _bath_object_spec()
    a, b, c = (run(spec, progress=False, keep_logs=True), run(spec, progress=False, keep_logs=True),
               run(spec, seed=12, progress=False))
    for key in ("mean_V", "T_r", "T_g", "eta", "events", "collision_rate"):
        assert a.summary[key] == b.summary[key]
    np.testing.assert_array_equal(a.collision_log, b.collision_log)
    assert a.summary["T_g"] != c.summary["T_g"]
    assert a.frames is not None and a.frames["disks"].shape[1:] == (spec.gas.n_disks, 2)
    np.testing.assert_array_equal(a.frames["time"], 7.0 * np.arange(9))   # 0, 7, ..., 56
    plain = run(spec.replace("edmd.frame_interval", None), progress=False, keep_logs=True)   # frames change nothing
    assert plain.frames is None and plain.summary["T_g"] == a.summary["T_g"]
    np.testing.assert_array_equal(plain.collision_log, a.collision_log)


def test_checkpoint_resume_gives_the_same_result(tmp_path):
    spec = _bath_object_spec()
    path = tmp_path / "edmd.npz"
    first = run(spec, progress=False, checkpoint=path, keep_logs=True)
    assert path.exists()
    again = run(spec, progress=False, checkpoint=path, keep_logs=True)   # resumes at the end: nothing left to do
    assert again.diagnostics["resumed"] and again.summary["T_g"] == first.summary["T_g"]
    np.testing.assert_array_equal(again.collision_log, first.collision_log)


def test_checkpoint_of_another_state_layout_is_refused(tmp_path):
    """A checkpoint written by another state layout (e.g. before the kick schedule) is refused."""
    spec = _bath_object_spec()
    path = tmp_path / "edmd.npz"
    run(spec, progress=False, checkpoint=path)
    state, meta = load_checkpoint(path)
    assert meta["state_layout"] == STATE_LAYOUT
    save_checkpoint(path, state, dict(meta, state_layout=STATE_LAYOUT - 1))
    with pytest.raises(CheckpointMismatch, match="state_layout"):
        run(spec, progress=False, checkpoint=path)


def test_run_summary_is_consistent():
    """The summary against independent predictions (inelastic gas, triangle, bath; 8000 time units, ~2 s):

    * T_g solves the Enskog energy balance 2 Gamma (T_b - T) = (1 - alpha^2) omega_E(T) T / 2 + p_obj,
      omega_E = 2 n sigma sqrt(pi T/m) g(sigma) (Henderson), n = N / (A - excluded area), p_obj the
      measured power per disk lost in object collisions (the energy ledger), within 3 standard
      errors of at most 1/3 %;
    * the disk-disk collision rate is omega_E(T_g) within 3 Poisson errors (~1.3 %).
    """
    from scipy.optimize import brentq

    from tests.test_edmd_gas import henderson_contact

    spec = load_spec(spec_dict(obj=TRIANGLE, alpha_dd=0.9, tau_b=10.0, duration=8000.0)).replace(
        "run.equilibration", 50.0)
    res = run(spec, progress=False, keep_logs=True)
    s = res.summary
    assert s["engine"] == "edmd" and s["duration"] == 8000.0
    assert len(res.collision_log) > 1000 and np.all(res.collision_log["time"] >= 50.0)
    from granratchet_md.geometry import Body

    gas = spec.gas
    n = gas.n_disks / (gas.area - Body.from_spec(spec).excluded_area)   # the object takes 0.9 %
    g = henderson_contact(n * math.pi * gas.diameter ** 2 / 4)

    def omega(T):
        return 2.0 * n * gas.diameter * math.sqrt(math.pi * T / gas.mass) * g

    d = {**res.diagnostics["knobs"], **res.diagnostics["checks"]}
    p_obj = -d["energy_ledger"]["object_collisions"] / (8050.0 * gas.n_disks)   # > 0: a sink
    assert p_obj > 0
    gamma, a = spec.bath.gamma, gas.restitution
    T_pred = brentq(lambda T: 2 * gamma * (1.0 - T) - 0.5 * (1 - a * a) * omega(T) * T - p_obj, 1e-6, 1.0)
    assert 3 * s["T_g_err"] < 0.01 * T_pred
    assert abs(s["T_g"] - T_pred) < 3 * s["T_g_err"], (s["T_g"], s["T_g_err"], T_pred)
    n_coll = s["disk_collision_rate"] * gas.n_disks * s["duration"] / 2
    assert abs(s["disk_collision_rate"] / omega(s["T_g"]) - 1.0) < 3 / math.sqrt(n_coll), \
        (s["disk_collision_rate"], omega(s["T_g"]))
    tau_dd = d["tc"] / 1e-5
    assert d["bath_interval"] == pytest.approx(min(math.sqrt(bath_epsilon(spec) * 10.0 * tau_dd), 0.05 * 10.0))
    assert d["min_gap_disks"] >= -1e-9 and d["min_gap_object"] >= -1e-9


def test_cell_side_shrinks_with_the_kick_rate_and_is_capped():
    """Default cell side: 0.55 n^-1/2 without a bath, smaller with kicks, never below half of it."""
    sides = {}
    for tau_b in ("inf", 137.5, 0.5):
        spec = load_spec(spec_dict(n=2000, phi=0.01, tau_b=tau_b))
        sides[tau_b] = edmd_parameters(spec)["cell_size"][0]
    nominal = CELL_SIDE_FACTOR / math.sqrt(spec.gas.number_density)
    assert nominal <= sides["inf"] < 1.1 * nominal
    assert sides[137.5] < 0.8 * sides["inf"]            # rescan ratio ~ 7: side / ~1.9
    assert 0.5 * nominal <= sides[0.5] < 0.55 * nominal  # ratio ~ 1e3, capped at 8: side / 2


def test_engine_specific_limits_are_spec_errors():
    from granratchet_md.spec import SpecError
    with pytest.raises(SpecError, match="edmd.cell_size"):
        Stepper(load_spec(spec_dict(cell_size=0.5)))
    big = dict(TRIANGLE, side=50.0)
    with pytest.raises(SpecError, match="object"):
        Stepper(load_spec(spec_dict(n=100, phi=0.02, obj=big)))


@pytest.mark.parametrize("who", ["disk", "object"])
def test_a_non_finite_velocity_stops_the_run_with_an_error(who):
    """A NaN velocity gives NaN event times, which never come: without the check the run would
    go on with NaN positions; an infinite object velocity would make the ROI update recur at
    the same time for ever. It raises at the end of the chunk (or at that update), naming the
    disk or the object. Run in a child process with a timeout, so a regression fails instead of
    hanging the suite."""
    bad = "s.state.P[5, L.VX] = np.nan" if who == "disk" else "s.state.O[L.OV] = np.inf"
    code = ("import numpy as np\nfrom granratchet_md.edmd import Stepper, layout as L\n"
            "from granratchet_md.spec import load_spec\n"
            "spec = load_spec('triangle').replace({'gas.n_disks': 300, 'gas.box': [70.0, 70.0], 'object.side': 4.0})\n"
            f"s = Stepper(spec, seed=1)\ns.advance(10.0)\n{bad}\n"
            "try:\n    s.advance(20.0)\nexcept FloatingPointError as e:\n    print('raised:', e)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=REPO)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.startswith("raised: EDMD: a non-finite velocity"), out.stdout
    assert ("disk 5" if who == "disk" else "the object") in out.stdout
