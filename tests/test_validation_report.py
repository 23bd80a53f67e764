"""Report and CLI: the HTML references every figure, every figure is a valid PNG, exit codes."""

import json
import re
import struct
import zlib
from pathlib import Path

import pytest

from granratchet_md.cli import main
from granratchet_md.engines import available_engines
from validation.validate import PRESETS, validate

FAST = ("moments", "master", "dsmc")  # gc, the slowest, runs in `granratchet validate`


def tiny_preset():
    quick = PRESETS["quick"]
    preset = dict(quick, theory_alphas=[0.3, 0.9], sim_alphas=[0.3, 0.9], mass_ratios=[1.0, 0.01])
    preset["set"] = dict(quick["set"], **{"gas.n_disks": 100, "gas.box": [55.9, 55.9], "run.duration": 1.0e3,
                                          "run.equilibration": 2.0e2})
    preset["limit"] = {"engines": ["dsmc"], "mass_ratios": [0.01], "n_disks": [50]}   # and the sweep's 100
    one_point = dict(quick["maps"][0], axes={"log10_tau_b_over_tau_dd": [1.0], "log10_tau_dr0_over_tau_b": [0.5]})
    heavier = dict(one_point, name="regime_map_eps2_1", set=dict(one_point["set"], **{"object.mass_ratio": 1.0}))
    preset["maps"] = [one_point, heavier]        # two maps, as the paper preset runs
    return preset


def engines_for_tests():
    """The fast engines (all landed; the test fails loudly if one disappears)."""
    missing = [e for e in FAST if e not in available_engines()]
    assert not missing, f"engines not available: {missing}"
    return list(FAST)


def png_ok(path: Path) -> bool:
    """A PNG signature, an IHDR chunk first, every chunk CRC correct, IEND last."""
    data = path.read_bytes()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        return False
    pos, names = 8, []
    while pos < len(data):
        length, name = struct.unpack(">I4s", data[pos:pos + 8])
        chunk = data[pos + 4:pos + 8 + length]
        (crc,) = struct.unpack(">I", data[pos + 8 + length:pos + 12 + length])
        if zlib.crc32(chunk) != crc:
            return False
        names.append(name)
        pos += 12 + length
    return names[0] == b"IHDR" and names[-1] == b"IEND" and b"IDAT" in names


#: what the validated fixture saw: its analysis, and the directories the analysis loaded
VALIDATED = {}


@pytest.fixture(scope="module")
def validated(tmp_path_factory):
    """The tiny preset validated once; the analysis and how often the run directory was loaded."""
    import validation.analysis
    from validation.store import load_runs

    out = tmp_path_factory.mktemp("validate")
    loads = []

    def counted(root):
        loads.append(root)
        return load_runs(root)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(validation.analysis, "load_runs", counted)
        index, outcomes, analysis = validate(tiny_preset(), out, engines=engines_for_tests(), workers=2,
                                             progress=False)
    VALIDATED.update(analysis=analysis, loads=loads)
    return out, index, outcomes


def test_validate_analyses_its_runs_once(validated):
    """The report and the printed table read one analysis: the run directory is loaded once."""
    out, _, _ = validated
    analysis = VALIDATED["analysis"]
    assert VALIDATED["loads"] == [out]
    assert analysis.records and analysis.comparisons and len(analysis.maps) == 2


def test_the_regime_maps_pass_values_are_recomputed_from_the_stored_runs(validated):
    """regime_map.json (written as the map finished) against comparisons recomputed here from
    the map's stored runs: every point's pair has the same pass, worst observable and
    relative deviation; the analysis's map comparisons are the same ones."""
    from validation.compare import compare_records
    from validation.store import load_runs

    assert validated
    for m in VALIDATED["analysis"].maps:
        stored = json.loads((m.directory / "regime_map.json").read_text())
        pairs = [tuple(p) for p in stored["pairs"]]
        again = {(c.point, c.pair): c for c in compare_records(load_runs(m.directory)[0], pairs)}
        assert {(c.point, c.pair) for c in m.comparisons} == set(again)
        checked = 0
        for point in stored["points"]:
            for pair, verdict in point["pairs"].items():
                c = again[(point["physics_key"], pair)]
                assert verdict["pass"] == c.passed and verdict["observable"] == c.worst.observable
                assert verdict["relative"] == c.worst.relative
                checked += 1
        assert checked > 0


def test_report_references_every_figure_and_each_is_a_valid_png(validated):
    out, index, outcomes = validated
    assert all(o.ok for o in outcomes)
    page = index.read_text()
    referenced = set(re.findall(r'<img src="([^"]+)"', page))
    on_disk = {p.name for p in index.parent.glob("*.png")}
    assert referenced == on_disk
    assert {"fig2_W.png", "fig3_mean_V.png", "fig4_eta.png", "regime_map_0.png", "regime_map_1.png"} <= referenced
    for name in referenced:
        assert png_ok(index.parent / name), name
    for figure in ("Fig. 2", "Fig. 3", "Fig. 4", "Regime map"):
        assert figure in page
    assert "sqrt(T_r/M)" in page and "sqrt(2 T_r/M)" in page  # the V_th of each figure is stated
    assert "Pass/fail per engine pair" in page and "Provenance" in page and "seed" in page


def test_the_heavy_objects_limit_is_fitted_drawn_and_compared(validated):
    from validation.limit import limit_comparisons, limits_from_records
    from validation.store import load_runs

    out, index, _ = validated
    records = load_runs(out)[0]
    limits = [lim for lim in limits_from_records(records) if lim["engine"] == "dsmc"]
    assert len(limits) == 2 and all(lim["n_disks"] == [50, 100] for lim in limits)   # alpha_2 = 0.3, 0.9
    for lim in limits:   # two points: the line through them, a = (N2 v2 - N1 v1) / (N2 - N1)
        spec = lim["records"][0].spec
        assert spec.mass_ratio == pytest.approx(0.01) and spec.gas.n_disks == 100
        at = {r.spec.gas.n_disks: r.summary for r in records if r.engine == "dsmc"
              and r.spec.mass_ratio == spec.mass_ratio
              and r.spec.object.restitution_right == spec.object.restitution_right}
        for key in ("mean_V_gas", "eta_gas", "T_g"):
            assert lim["limit"][key] == pytest.approx((100 * at[100][key] - 50 * at[50][key]) / 50, rel=1e-9)
    compared = limit_comparisons(records)
    assert {c.engine_b for c in compared} == {"dsmc N->inf"} and len(compared) == 2
    assert all(c.engine_a == "master" and {r.observable for r in c.rows} >= {"mean_V_gas", "eta_gas"} for c in compared)
    points = (index.parent / "points.md").read_text()
    limit_rows = [line.split(" | ") for line in points.splitlines() if "| dsmc N->inf | inf |" in line]
    assert len(limit_rows) == 2 and "| dsmc | 50 |" in points
    assert all(row[10] != "-" and row[11] != "-" for row in limit_rows)   # master's <V>/V_th and eta beside them
    page = index.read_text()
    assert "master vs dsmc N-&gt;inf" in page   # the pair table (HTML-escaped)


def test_the_reproduction_keeps_figures_and_tables_and_no_run_data(validated, tmp_path):
    from validation.reproduction import write_reproduction

    out, _, _ = validated
    repro = write_reproduction(out, tmp_path / "repro", command="granratchet validate --preset tiny",
                               commit="abc1234", wall_seconds=90.0)
    assert {p.name for p in repro.iterdir()} == {"README.md", "points.md", "fig2_W.png", "fig3_mean_V.png",
                                                 "fig3_mean_V_text.png", "contact_layer.png",
                                                 "fig4_eta.png", "regime_map.png", "regime_map_1.png", "ladder.json",
                                                 "ladder_eta_gas.png", "ladder_mean_V_gas.png", "ladder_map.png"}
    assert all(png_ok(p) for p in repro.glob("*.png"))
    readme = (repro / "README.md").read_text()
    assert "`granratchet validate --preset tiny` at commit `abc1234`: 2 min wall" in readme
    rows = [line for line in readme.splitlines() if line.startswith("| fig_dsmc | dsmc |")]
    assert len(rows) == 1 and "master vs dsmc N->inf" in readme   # worst errors per sweep; the limit's pair
    # the row's worst errors, recomputed from the stored runs of that sweep
    import math

    from validation.store import load_runs

    runs = [r for r in load_runs(out)[0] if r.sweep == "fig_dsmc" and r.engine == "dsmc"]
    worst_V = max(r.summary["mean_V_gas_err"] / math.sqrt(r.summary["T_r_gas"] / r.spec.object.mass) for r in runs)
    worst_eta = max(r.summary["eta_gas_err"] / r.summary["eta_gas"] for r in runs)
    cells = [c.strip() for c in rows[0].strip("|").split("|")]
    assert int(cells[2]) == len(runs) and cells[5] == f"{worst_V:.3f}" and cells[6] == f"{worst_eta:.3f}"


def test_report_command_and_bad_input_exit_codes(validated, tmp_path, capsys):
    out, _, _ = validated
    assert main(["report", str(out), "-o", str(tmp_path / "r")]) == 0
    assert (tmp_path / "r" / "index.html").is_file()
    assert main(["report", str(tmp_path / "nothing"), "-o", str(tmp_path / "r2")]) == 2
    bad = tmp_path / "bad.toml"
    bad.write_text('base = "triangle"\nengines = ["moments"]\n[grid]\n"object.restitution_right" = [2.0]\n')
    assert main(["sweep", str(bad), "-o", str(tmp_path / "s")]) == 2
    bad.write_text('base = "triangle"\nengines = ["nonsense"]\n')
    assert main(["sweep", str(bad), "-o", str(tmp_path / "s")]) == 2
    err = capsys.readouterr().err
    assert "restitution_right" in err and "unknown engine" in err and "Traceback" not in err


def test_sweep_and_regime_map_commands(tmp_path, capsys):
    (tmp_path / "s.toml").write_text('name = "cli"\nbase = "triangle"\nengines = ["moments"]\n'
                                     '[grid]\n"object.restitution_right" = [0.4, 0.8]\n')
    assert main(["sweep", str(tmp_path / "s.toml"), "-o", str(tmp_path / "s"), "--workers", "1", "--quiet"]) == 0
    assert main(["sweep", str(tmp_path / "s.toml"), "-o", str(tmp_path / "s"), "--quiet"]) == 0
    assert "0 runs done, 2 already on disk, 0 failed" in capsys.readouterr().err
    (tmp_path / "m.toml").write_text('name = "m"\nbase = "triangle"\nengines = ["gc", "master"]\n'
                                     '[set]\n"object.side" = 3.0\n"object.mass_ratio" = 1.0\n'
                                     '[axes]\nlog10_tau_b_over_tau_dd = [1.0]\nlog10_tau_dr0_over_tau_b = [0.5]\n')
    assert main(["regime-map", str(tmp_path / "m.toml"), "-o", str(tmp_path / "m"), "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert "gc vs master" in out and "iii" in out
    stored = json.loads((tmp_path / "m" / "regime_map.json").read_text())   # the contract
    (point,) = stored["points"]
    assert set(point["ratios"]) == {"log10_tau_b_over_tau_dd", "log10_tau_dr0_over_tau_b", "log10_tau_dd_over_tau_dr0"}
    assert point["ratios"]["log10_tau_dr0_over_tau_b"] == pytest.approx(0.5, abs=0.05) and point["regime"] == "iii"
    verdict = point["pairs"]["gc vs master"]
    assert isinstance(verdict["pass"], bool) and isinstance(verdict["relative"], float)
    assert png_ok(tmp_path / "m" / "regime_map.png")


def test_pooled_W_sums_counts_and_time_of_replicas():
    import numpy as np

    from granratchet_md.results import TransitionRates
    from validation.figures import pooled_W

    edges = np.array([-1.0, 0.0, 1.0])
    a = TransitionRates(edges, edges, np.zeros((2, 2)), np.array([[4.0, 0.0], [1.0, 2.0]]), np.array([2.0, 1.0]))
    b = TransitionRates(edges, edges, np.zeros((2, 2)), np.array([[0.0, 0.0], [3.0, 2.0]]), np.array([2.0, 3.0]))
    W = pooled_W([a, b])
    assert np.allclose(W.counts, [[4, 0], [4, 4]]) and np.allclose(W.time_at, [4, 4])
    assert np.allclose(W.rate, [[1.0, 0.0], [1.0, 1.0]])  # counts / (time_at * width 1)


def test_a_variant_takes_its_base_engines_run_and_then_its_own():
    """``sim_run``: dsmc_test runs dsmc's [run] overrides updated by its own (the paper preset's
    test objects stop at 0.5 %, DSMC at the preset's 2 %; the quick preset's run a quarter of
    DSMC's duration); a variant without an entry of its own (edmd_swap) runs its base's."""
    from validation.validate import fig_sweeps, sim_run

    paper, quick = PRESETS["paper"], PRESETS["quick"]
    assert sim_run(paper, "dsmc_test") == {"run.target_error": 0.005}
    assert sim_run(quick, "dsmc_test") == {"run.duration": 2.5e5, "run.sample_interval": 50.0}
    assert sim_run(quick, "edmd_swap") == sim_run(quick, "edmd") == {"run.duration": 1.0e5}
    sweeps = {s.engines[0]: s for s in fig_sweeps(paper, ["dsmc", "dsmc_test"])}
    assert {p.spec.run.target_error for p in sweeps["dsmc_test"].points} == {0.005}
    assert {p.spec.run.target_error for p in sweeps["dsmc"].points} == {0.02}


def test_the_ladder_json_is_recomputed_from_the_stored_runs(validated):
    """ladder.json beside the report: every point run by master and DSMC has both rungs, in the
    ladder's order, with the runs' own values and errors; each step is the value minus the rung
    below, its error the two combined, ``within`` is |step| <= 3 errors, and the steps add up to
    the last rung minus the first; the point's context sizes the DSMC rung's ingredient. Each
    system with an N -> infinity limit has its ladder of the limits too: master, then the fitted
    limit with the fit's error."""
    import math

    from validation.ladder import LIMIT_RUNGS, OBSERVABLES, RUNGS
    from validation.limit import limits_from_records
    from validation.store import load_runs

    out, index, _ = validated
    every = json.loads((index.parent / "ladder.json").read_text())
    records = load_runs(out)[0]
    by_key = {}
    for r in records:
        by_key.setdefault(r.physics_key, {})[r.engine] = r.summary
    assert every and all(set(p["observables"]) == set(OBSERVABLES) for p in every)
    points, limit_points = [p for p in every if not p["limit"]], [p for p in every if p["limit"]]
    fits = {lim["records"][0].physics_key: lim["limit"] for lim in limits_from_records(records)}
    assert len(limit_points) == len(fits) == 2
    for p in limit_points:
        key = p["point"].removesuffix(" N->inf")
        for obs in ("eta_gas", "collision_rate"):
            rungs = p["observables"][obs]
            assert [r["engine"] for r in rungs] == [e for e in LIMIT_RUNGS if e in ("master", "dsmc N->inf")]
            assert rungs[0]["value"] == by_key[key]["master"][obs]
            assert (rungs[1]["value"], rungs[1]["error"]) == (fits[key][obs], fits[key][f"{obs}_err"])
            assert rungs[1]["step"] == rungs[1]["value"] - rungs[0]["value"]
    for p in points:
        runs = by_key[p["point"]]
        rungs = p["observables"]["eta_gas"]
        assert [r["engine"] for r in rungs] == [e for e in RUNGS if e in runs]
        dsmc = next(r for r in rungs if r["engine"] == "dsmc")
        assert dsmc["value"] == runs["dsmc"]["eta_gas"] and dsmc["error"] == runs["dsmc"]["eta_gas_err"]
        # the context of the feedback rung: M/(N m) = 1/(eps^2 N); a theory rung has none
        assert set(p["context"]) == {"dsmc"}
        assert math.isclose(p["context"]["dsmc"]["finite N"], 1.0 / (p["spec"]["mass_ratio"] * p["spec"]["n_disks"]),
                            rel_tol=1e-12)
        for key, obs in p["observables"].items():
            assert obs[0]["step"] is None
            for below, rung in zip(obs, obs[1:]):
                assert rung["below"] == below["engine"] and rung["step"] == rung["value"] - below["value"]
                assert rung["step_error"] == math.hypot(rung["error"], below["error"])
                assert rung["within"] == (abs(rung["step"]) <= 3 * rung["step_error"])
            assert math.isclose(sum(r["step"] for r in obs[1:]), obs[-1]["value"] - obs[0]["value"],
                                rel_tol=1e-12, abs_tol=1e-12)
    from validation.ladder import findings

    sentences = findings(points)
    assert len(sentences) > 1 and all(s.startswith("master -> dsmc (adds ") for s in sentences[:-1]), sentences
    limits = [s for s in findings(every) if s not in sentences]     # one per observable, after its own steps
    assert len(limits) == 2 and all(s.startswith("N -> infinity: master -> dsmc N->inf (adds ") for s in limits), limits
    assert sentences[-1].startswith("Unexplained: none can be named here")   # an inelastic gas, a bath
    page = index.read_text()
    assert page.index("<h2>Findings</h2>") < page.index("<h2>The paper's figures</h2>") < page.index("Pass/fail")
