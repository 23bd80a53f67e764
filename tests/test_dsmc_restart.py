"""DSMC reproducibility: same seed = same numbers, chunking and checkpoints change nothing."""

import numpy as np
import pytest

from granratchet_md.driver import save_checkpoint
from granratchet_md.spec import load_spec
import dsmc
from granratchet_md.simulation import checkpoint_meta
from dsmc.stepper import Stepper


@pytest.fixture
def spec():
    return (load_spec("triangle").replace("gas.n_disks", 300).replace("gas.box", [80.0, 80.0])
            .replace("object.mass", 2.0).replace("bath.relaxation_time", 30.0)
            .replace("run.duration", 2000.0).replace("run.equilibration", 100.0))


def assert_same_state(a: dict, b: dict):
    assert a.keys() == b.keys()
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_same_seed_same_numbers_and_other_seed_differs(spec):
    r1, r2 = dsmc.run(spec, progress=False, keep_logs=True), dsmc.run(spec, progress=False, keep_logs=True)
    r3 = dsmc.run(spec, seed=spec.run.seed + 1, progress=False)
    keys = ["mean_V", "T_r", "xi", "eta", "T_g", "collision_rate", "disk_collision_rate", "events"]
    assert [r1.summary[k] for k in keys] == [r2.summary[k] for k in keys]
    np.testing.assert_array_equal(r1.collision_log, r2.collision_log)
    assert r1.summary["mean_V"] != r3.summary["mean_V"]
    lean = dsmc.run(spec, progress=False)           # the statistics do not depend on kept logs
    assert lean.collision_log is None and lean.series == {}
    assert {k: v for k, v in lean.summary.items() if k != "wall_seconds"} == \
        {k: v for k, v in r1.summary.items() if k != "wall_seconds"}


def test_chunking_does_not_change_the_trajectory(spec):
    one = Stepper(spec, 9)
    one.advance(1500.0)
    many = Stepper(spec, 9)
    for t in np.linspace(0.0, 1500.0, 77)[1:]:
        many.advance(t)
    assert_same_state(one.get_state(), many.get_state())


def test_checkpoint_resume_is_bit_identical(spec, tmp_path):
    full = dsmc.run(spec, progress=False, keep_logs=True)
    half = Stepper(spec, spec.run.seed)
    half.advance(1234.5)
    restored = Stepper(spec, spec.run.seed)
    restored.set_state(half.get_state())
    half.advance(2100.0)
    restored.advance(2100.0)
    assert_same_state(half.get_state(), restored.get_state())
    # through the engine: a checkpoint written mid-run is picked up by dsmc.run
    path = tmp_path / "run.ckpt.npz"
    mid = Stepper(spec, spec.run.seed)
    mid.advance(777.0)
    meta = checkpoint_meta("dsmc", spec, spec.run.seed, Stepper.STATE_LAYOUT, keep_logs=True)
    save_checkpoint(path, mid.get_state(), meta)
    resumed = dsmc.run(spec, progress=False, checkpoint=path, keep_logs=True)
    assert resumed.diagnostics["resumed"]
    for key in ["mean_V", "T_r", "eta", "T_g", "collision_rate", "events"]:
        assert resumed.summary[key] == full.summary[key], key
    np.testing.assert_array_equal(resumed.collision_log, full.collision_log)


def test_interrupted_run_returns_the_partial_window(spec, monkeypatch):
    """Ctrl-C (simulated: the driver stops mid-run) gives a result up to the last gas sample."""
    from granratchet_md import simulation
    from granratchet_md.driver import DriveOutcome

    def stopped_drive(stepper, t_end, window, **kwargs):
        stepper.advance(1000.3)
        window.take(stepper)
        return DriveOutcome(interrupted=True, wall_seconds=0.1, resumed=False)

    monkeypatch.setattr(simulation, "drive", stopped_drive)
    result = dsmc.run(spec, progress=False, keep_logs=True)
    assert result.diagnostics["interrupted"]
    assert result.summary["duration"] == 1000.0 - spec.run.equilibration
    assert np.all(result.collision_log["time"] <= 1000.0)
    assert result.summary["T_g"] > 0


@pytest.mark.parametrize("stop_at, partial", [(1000.3, True), (5.0, False)])
def test_cli_reports_an_interrupted_run_with_status_130(spec, monkeypatch, tmp_path, capsys, stop_at, partial):
    """Ctrl-C in the measured window: the partial JSON is printed, the file written, exit 130;
    Ctrl-C during equilibration: one line, exit 130, nothing printed on stdout."""
    import json

    from granratchet_md import simulation
    from granratchet_md.cli import main
    from granratchet_md.driver import DriveOutcome

    def stopped_drive(stepper, t_end, window, **kwargs):
        stepper.advance(stop_at)
        window.take(stepper)
        return DriveOutcome(interrupted=True, wall_seconds=0.1, resumed=False)

    monkeypatch.setattr(simulation, "drive", stopped_drive)
    path = tmp_path / "spec.toml"
    path.write_text(spec.to_toml())
    out = tmp_path / "run.h5"
    assert main(["run", str(path), "--engine", "dsmc", "--json", "--quiet", "--out", str(out)]) == 130
    captured = capsys.readouterr()
    assert captured.err.strip().splitlines()[-1].startswith("granratchet: interrupted")
    if partial:
        assert json.loads(captured.out)["diagnostics"]["interrupted"] and out.exists()
    else:
        assert captured.out == "" and not out.exists()


def test_carried_ou_weight_agrees_with_its_exponential():
    """The exact bath carries W = exp(Gamma (t - t_ref)) from candidate to candidate by a cubic
    Taylor factor; after ~1e6 candidates and across a rebase it must still equal the directly
    computed exponential to round-off."""
    from dsmc import layout as K
    spec = load_spec({"gas": {"n_disks": 1000, "packing_fraction": 0.1, "restitution": 0.8},
                      "bath": {"relaxation_time": 50.0}, "run": {"duration": 1500.0, "equilibration": 0.0}})
    stepper = Stepper(spec, 2)
    for t in (100.0, 650.0, 1500.0):
        stepper.advance(t)
        sc, gamma = stepper.state.sc, stepper.state.par[K.P_GAMMA]
        direct = np.exp(gamma * (sc[K.S_T_W] - sc[K.S_T_REF]))
        assert abs(sc[K.S_W_NOW] / direct - 1.0) < 1e-12
    assert stepper.counters()["rebases"] >= 1 and stepper.counters()["candidates"] > 8e5
