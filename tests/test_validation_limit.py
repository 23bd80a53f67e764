"""The N -> infinity limit: the 1/N fit, the derived leading terms, and the heavy object."""

import json
import math

import numpy as np
import pytest

from granratchet_md.cli import main
from granratchet_md.engines import get_engine
from granratchet_md.spec import load_spec
from validation.limit import fit_inverse_n, limit, spec_at


def test_fit_recovers_a_line_in_inverse_n_with_its_errors():
    n = np.array([100, 200, 400, 800])
    y = 0.8 + 7.5 / n
    fit = fit_inverse_n(n, y, [0.01] * 4)
    assert fit["a"] == pytest.approx(0.8) and fit["b"] == pytest.approx(7.5) and fit["chi2"] < 1e-20
    # errors: the standard formulas of the weighted straight line
    x, w = 1.0 / n, np.full(4, 1e4)
    det = w.sum() * (w * x * x).sum() - (w * x).sum() ** 2
    assert fit["a_err"] == pytest.approx(math.sqrt((w * x * x).sum() / det))
    assert fit["b_err"] == pytest.approx(math.sqrt(w.sum() / det))
    assert fit["dof"] == 2
    unweighted = fit_inverse_n(n[:2], y[:2], [None, None])
    assert unweighted["a"] == pytest.approx(0.8) and unweighted["a_err"] is None


def test_spec_at_keeps_the_density_and_everything_else():
    spec = load_spec("triangle")
    other = spec_at(spec, 500)
    assert other.gas.n_disks == 500
    assert other.gas.packing_fraction == pytest.approx(spec.gas.packing_fraction, rel=1e-12)
    assert other.bath == spec.bath and other.object == spec.object and other.run == spec.run


def test_the_fit_finds_the_exact_equilibrium_terms():
    """Everything elastic, bath on: T_r_gas = T_b (1 + (M/m)/N) exactly (docs/derivations.md),
    so the fit must give a = T_b and b = M/m; the lab T_r = T_b has no 1/N term."""
    spec = load_spec({"gas": {"n_disks": 50, "packing_fraction": 0.02, "restitution": 1.0},
                      "bath": {"relaxation_time": 20.0},
                      "object": {"shape": "triangle", "side": 4.0, "mass_ratio": 0.1, "restitution_right": 1.0},
                      "run": {"duration": 2.0e5, "equilibration": 500.0, "sample_interval": 2.0, "seed": 4}})
    out = limit(spec, "dsmc", [25, 50, 100], workers=2, progress=False)
    lim, slope = out["limit"], out["slope"]
    assert lim["T_r_gas_err"] < 0.03 and slope["T_r_gas_err"] < 2.0
    assert abs(lim["T_r_gas"] - 1.0) < 3 * lim["T_r_gas_err"], (lim["T_r_gas"], lim["T_r_gas_err"])
    assert abs(slope["T_r_gas"] - 10.0) < 3 * slope["T_r_gas_err"], (slope["T_r_gas"], slope["T_r_gas_err"])
    assert abs(slope["T_r"]) < 3 * slope["T_r_err"]
    assert out["dof"]["T_r_gas"] == 1 and out["chi2"]["T_r_gas"] < 9.0


HEAVY = {"gas": {"n_disks": 100, "packing_fraction": 0.025, "restitution": 1.0},
         "bath": {"relaxation_time": 20.0},
         "object": {"shape": "triangle", "side": 10.0, "mass_ratio": 0.1, "restitution_right": 0.3},
         "run": {"duration": 1.0e6, "equilibration": 2000.0, "sample_interval": 5.0, "seed": 5}}


def test_limit_of_a_heavy_object_reaches_the_master_equation(tmp_path, capsys):
    """DSMC of an inelastic heavy object (eps^2 = 0.1) in an elastic gas at N = 100, 200, 400
    (`granratchet limit ... --json`): the smallest N alone is far from the master equation (the
    object's share of the gas's momentum and energy), the N -> infinity limit within 3 s.e."""
    path = tmp_path / "heavy.toml"
    path.write_text(load_spec(HEAVY).to_toml())
    assert main(["limit", str(path), "--engine", "dsmc", "--n-disks", "100", "200", "400", "--json",
                 "--workers", "2", "--quiet"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["n_disks"] == [100, 200, 400] and len(out["runs"]) == 3
    master = get_engine("master")(load_spec(HEAVY)).summary
    for key, theory in (("eta_gas", master["eta"]), ("T_r_gas", master["T_r"]), ("T_g", master["T_g"]),
                        ("collision_rate", master["collision_rate"])):
        a, err = out["limit"][key], out["limit"][f"{key}_err"]
        assert err < 0.01 * abs(theory), (key, err)
        assert abs(a - theory) < 3 * err, (key, a, err, theory)
    smallest = out["runs"][0]
    for key, theory in (("eta_gas", master["eta"]), ("T_r_gas", master["T_r"])):
        assert abs(smallest[key] - theory) > 3 * smallest[f"{key}_err"] + 0.05 * theory, key
    assert set(out["chi2"]) >= {"mean_V_gas", "T_r_gas", "eta_gas", "T_g", "collision_rate"}
    # the three N lie on a line in 1/N (chi^2 of 1 dof below its 99.7 % point) ...
    for key, chi2 in out["chi2"].items():
        assert chi2 is not None and chi2 < 9.0, (key, chi2)
    # ... whose slopes have the signs of their finite-N terms: the object's energy sink, shared
    # by N disks, cools the gas (T_g below T_b by ~1/N); the gas's centre-of-mass noise, of
    # variance T_g/(N m), adds to the object's gas-frame temperature
    slope = {k: (out["slope"][k], out["slope"][f"{k}_err"]) for k in ("T_g", "T_r_gas", "eta_gas")}
    assert slope["T_g"][0] < -3 * slope["T_g"][1], slope
    assert slope["T_r_gas"][0] > 3 * slope["T_r_gas"][1] and slope["eta_gas"][0] > 3 * slope["eta_gas"][1], slope


def test_only_systems_an_n_sweep_ran_are_fitted():
    """Records of one system at several N form a limit only when an N sweep (label gas.n_disks)
    ran it; a regime map's column (the same system at several N, across regimes) is not fitted,
    and another system (mass ratio) never joins the group."""
    from validation.limit import limits_from_records
    from validation.store import RunRecord

    base = load_spec("triangle")

    def record(spec, label, value):
        summary = {"mean_V_gas": value, "mean_V_gas_err": 0.01, "eta_gas": 1.0, "eta_gas_err": 0.01}
        return RunRecord("s", spec.spec_hash, spec.spec_hash, spec.object.mass, spec, label, "dsmc", 0, 1,
                         summary, 1.0, None)

    column = [record(spec_at(base, n), {"y": n}, 0.1 + 1.0 / n) for n in (100, 200)]
    assert limits_from_records(column) == []
    swept = [record(spec_at(base, 100), {"gas.n_disks": 100}, 0.1 + 1.0 / 100), column[1],
             record(spec_at(base.replace({"object.mass_ratio": 0.5}), 100), {"gas.n_disks": 100}, 5.0)]
    (lim,) = limits_from_records(swept)
    assert lim["n_disks"] == [100, 200] and lim["limit"]["mean_V_gas"] == pytest.approx(0.1)
    assert lim["records"] == [column[1]]


def test_limit_is_an_n_sweep_stored_like_any_other(tmp_path, capsys):
    """`granratchet limit ... -o DIR` stores its runs as a sweep (one point per N, labelled
    gas.n_disks, seeded as every sweep is), a rerun finds them stored and runs nothing, and the
    stored runs give the same fit as validate's limits (validation.limit.limits_from_records)."""
    from validation.limit import limit_sweep, limits_from_records
    from validation.store import load_runs
    from validation.sweep import run_seed

    spec = load_spec(HEAVY).replace({"run.duration": 2.0e4})
    path = tmp_path / "heavy.toml"
    path.write_text(spec.to_toml())
    args = ["limit", str(path), "--engine", "dsmc", "--n-disks", "100", "200", "--json", "--workers", "2",
            "--quiet", "-o", str(tmp_path / "runs")]
    assert main(args) == 0
    first = json.loads(capsys.readouterr().out)
    records, errors, manifests = load_runs(tmp_path / "runs")
    assert not errors and [m["name"] for m in manifests] == ["limit"]
    sweep = limit_sweep(spec, "dsmc", [200, 100])
    assert sorted(r.label["gas.n_disks"] for r in records) == [100, 200]
    assert {r.seed for r in records} == {run_seed(spec.run.seed, p.key, 0) for p in sweep.points}
    assert len({r.seed for r in records}) == 2          # each N its own stream
    stamps = sorted(p.stat().st_mtime_ns for p in (tmp_path / "runs").rglob("r0.json"))
    assert main(args) == 0                               # everything stored: nothing runs again
    assert json.loads(capsys.readouterr().out) == first
    assert sorted(p.stat().st_mtime_ns for p in (tmp_path / "runs").rglob("r0.json")) == stamps
    (fitted,) = limits_from_records(records)
    assert fitted["limit"]["eta_gas"] == pytest.approx(first["limit"]["eta_gas"], rel=1e-12)
