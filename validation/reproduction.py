"""The reproduction of the paper kept in the repository: a finished ``validate --preset paper``
run distilled to its figures (PNG) and tables (Markdown) under ``docs/reproduction/``.

    python -m validation.reproduction RUN_DIR docs/reproduction --wall SECONDS --command "..."

writes the report's files (:func:`validation.report.write_files`, from one analysis of the run:
``fig2_W.png``, ``fig3_mean_V.png`` (and ``fig3_mean_V_text.png``), ``fig4_eta.png``,
``regime_map.png`` (and ``regime_map_1.png``: the second map), the ladder's figures,
``points.md`` (every simulated point: values, errors, theory, verdict and causes),
``ladder.json`` (every point's ladder of descriptions, :mod:`validation.ladder`)) and
``README.md`` (the command, the commit, the wall time, the worst error per engine and the pair
summary). No run data is copied.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from .analysis import analyse
from .tables import format_pair_summary
from .report import write_files


def worst_errors(records) -> dict:
    """Per (sweep, simulation engine): the target error, the largest gas-frame error of
    <V>/sqrt(T_r/M) and the largest relative error of eta, how many runs met the target, and
    ``u_rms``: the rms over the runs of <u>/err(<u>), the gas's mean x-velocity (exactly 0 in
    the stationary state) in units of its own error: about 1 when the errors are right."""
    out = {}
    for r in records:
        s = r.summary
        if s.get("eta_gas_err") is None or r.spec.object is None:
            continue
        v_err = s["mean_V_gas_err"] / math.sqrt(s["T_r_gas"] / r.spec.object.mass)
        e_err = s["eta_gas_err"] / s["eta_gas"]
        w = out.setdefault((r.sweep, r.engine), {"target": r.spec.run.target_error, "V": 0.0, "eta": 0.0,
                                                 "runs": 0, "met": 0, "u_z2": []})
        w["V"], w["eta"] = max(w["V"], v_err), max(w["eta"], e_err)
        w["runs"] += 1
        w["met"] += bool(s.get("target_reached"))
        if s.get("mean_vx_err"):
            w["u_z2"].append((s["mean_vx"] / s["mean_vx_err"]) ** 2)
    for w in out.values():
        z2 = w.pop("u_z2")
        w["u_rms"] = math.sqrt(sum(z2) / len(z2)) if z2 else math.nan
    return out


def write_reproduction(run_dir, out_dir, *, command: str, commit: str, wall_seconds: float) -> Path:
    """Write the figures, points.md and README.md of a finished paper run into ``out_dir``."""
    run_dir, out_dir = Path(run_dir), Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    analysis = analyse(run_dir)
    records = analysis.records
    for name, path in write_files(analysis, out_dir).items():
        if name == "regime_map_0.png":     # the first map keeps the name the docs link to
            path.replace(out_dir / "regime_map.png")
    worst = worst_errors(records)
    lines = ["# The paper reproduced", "",
             f"`{command}` at commit `{commit}`: {wall_seconds / 60:.0f} min wall on the 2-core machine, "
             f"{len(records)} runs. Figures: Fig. 2 (`fig2_W.png`), Fig. 3 (`fig3_mean_V.png`), "
             "Fig. 4 (`fig4_eta.png`), the regime maps (`regime_map.png` at eps^2 = 10, `regime_map_1.png` "
             "at eps^2 = 1); every simulated point in "
             "`points.md`; the ladder of descriptions in `ladder.json` (per point and observable, each rung's "
             "value and its step to the rung below), `ladder_eta_gas.png`, `ladder_mean_V_gas.png` and "
             "`ladder_map.png` (where on the regime map each step lies within its errors), and EDMD's "
             "contact layer over the right faces in `contact_layer.png`.", "",
             "![Fig. 3](fig3_mean_V.png)", "", "![Fig. 4](fig4_eta.png)", "",
             "![The ladder of eta](ladder_eta_gas.png)", "",
             "| sweep | engine | runs | target error | target met | worst error of <V>/sqrt(T_r/M) "
             "| worst relative error of eta | rms of <u>/err |",
             "|---|---|---|---|---|---|---|---|"]
    for (sweep, engine), w in sorted(worst.items()):
        target = "-" if w["target"] is None else f"{w['target']:g}"
        lines.append(f"| {sweep} | {engine} | {w['runs']} | {target} | {w['met']} | {w['V']:.3f} | {w['eta']:.3f} "
                     f"| {w['u_rms']:.2f} |")
    lines += ["", "Errors in the gas frame (the object's velocity relative to the disks' mean velocity), "
              "one standard error from correlated samples. The last column checks them: the gas's mean "
              "x-velocity u is exactly 0 in the stationary state, so over the runs <u>/err(<u>) has rms 1 "
              "when the errors are right (chance: +-1/sqrt(2 runs)). Its correlation time is tau_b, the "
              "longest in the system; no run stops before 100 of them, where blocking underestimates an "
              "error by about 20 % (tests/test_statistics.py), so an rms near 1/0.8 = 1.25 is that bias.", "", "## Every engine pair", "",
              format_pair_summary(analysis.comparisons), ""]
    (out_dir / "README.md").write_text("\n".join(lines))
    return out_dir


def main(argv=None) -> int:
    """The command line of this module (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir")
    ap.add_argument("out_dir")
    ap.add_argument("--command", required=True, help="the command that produced the run")
    ap.add_argument("--commit", required=True, help="the commit it ran")
    ap.add_argument("--wall", type=float, required=True, help="its wall time in seconds")
    args = ap.parse_args(argv)
    print(write_reproduction(args.run_dir, args.out_dir, command=args.command, commit=args.commit,
                             wall_seconds=args.wall))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
