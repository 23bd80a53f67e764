"""Regime map files: points built at the target ratios, bad files rejected before running."""

import pytest

from granratchet_md.spec import SpecError
from validation.regime_map import load_map, place


def map_def(**changes):
    d = {"name": "m", "base": "triangle", "engines": ["moments", "dsmc"],
         "set": {"object.side": 3.0, "object.mass_ratio": 1.0},
         "axes": {"log10_tau_b_over_tau_dd": [1.0, 2.0], "log10_tau_dr0_over_tau_b": [-0.5, 0.5]}}
    d.update(changes)
    return d


def test_points_sit_at_their_targets_in_the_right_regime():
    sweep, pairs = load_map(map_def())
    assert pairs == [("moments", "dsmc")] and len(sweep.points) == 4
    for p in place(sweep):
        x, y = p["label"]["log10_tau_b_over_tau_dd"], p["label"]["log10_tau_dr0_over_tau_b"]
        assert p["x"] == pytest.approx(x, abs=1e-9)
        assert p["y"] == pytest.approx(y, abs=0.5 / p["n_disks"] / 2.3 + 1e-9)  # N integer: 1/(2N) relative
        assert p["regime"] == ("iii" if y > 0 else "ii")


def test_regime_i_axis():
    d = map_def(set={"object.side": 2.0, "object.mass_ratio": 10.0},
                axes={"log10_tau_b_over_tau_dd": [1.5], "log10_tau_dd_over_tau_dr0": [0.5]})
    sweep, _ = load_map(d)
    assert [p["regime"] for p in place(sweep)] == ["i"]


@pytest.mark.parametrize("changes, field", [
    ({"axes": {"log10_tau_b_over_tau_dd": [1.0]}}, "axes"),
    ({"axes": {"log10_tau_b_over_tau_dd": [1.0], "log10_tau_b": [1.0]}}, "axes"),
    ({"keep": "everything"}, "keep"),
    ({"grid": {}}, "unknown key"),
    ({"set": {"object.restitution_right": 3.0}}, "restitution_right"),
])
def test_bad_map_files_are_spec_errors(changes, field):
    with pytest.raises(SpecError, match=field):
        load_map(map_def(**changes))
