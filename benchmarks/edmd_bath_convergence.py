"""EDMD bath discretisation: the object's observables against the kick intervals.

The system of the independent check of issue 19: N = 200 elastic disks in a periodic box of side
60, tau_b = 100, the paper's triangle (side 10, sharp vertices, alpha_1 = 1), in four cases
(elastic control; eps^2 = 10, alpha_2 = 0.1; eps^2 = 1 and 0.1, alpha_2 = 0.3), and the paper's
system (the ``triangle`` preset: N = 2000, packing fraction 0.025, alpha_dd = 0.9, tau_b = 137.5
tau_dd) at eps^2 = 1 and 0.1, alpha_2 = 0.3 (``paper_eq_0.3``, ``paper_heavy_0.3``). Each scheme is a
pair (bath_interval, near_interval) of ``[edmd]`` knobs ("auto" = the default rule, "inf" = no
near-object kicks); every run is one process of ``granratchet_md.edmd.run`` with fixed seeds, and
the table prints eta_gas, <V>_gas / sqrt(T_r/M), the object's collision rate and recollision
fraction (above the collision cut, and every collision), with one standard error, and the wall
time. Runs go two at a time (``--workers``).

    python benchmarks/edmd_bath_convergence.py [--duration 1e5] [--cases ...] [--schemes ...] [--json]

A scheme is written ``BATH:NEAR[:MARGIN]`` (e.g. ``auto:auto`` the default, ``auto:inf`` the
round-robin kicks alone, ``0.1:inf`` a fine interval everywhere, ``auto:auto:20`` the default
with the near-object region 20 sigma wide, ``half`` the default with both intervals halved).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from concurrent.futures import ProcessPoolExecutor

CASES = {"elastic": (0.01, 1.0), "light_0.1": (10.0, 0.1), "eq_0.3": (1.0, 0.3), "heavy_0.3": (0.1, 0.3),
         "paper_eq_0.3": (1.0, 0.3), "paper_heavy_0.3": (0.1, 0.3)}
KEYS = ("eta_gas", "collision_rate", "recollision_fraction", "collision_rate_all", "recollision_fraction_all")


def case_spec(case: str, duration: float, seed: int):
    from granratchet_md.spec import load_spec

    mass_ratio, alpha_2 = CASES[case]
    run = {"duration": duration, "equilibration": 1000.0, "sample_interval": 1.0, "seed": seed}
    if case.startswith("paper_"):
        from validation.regimes import spec_with_tau_b_over_tau_dd

        spec = load_spec("triangle").replace({"object.mass_ratio": mass_ratio, "object.restitution_right": alpha_2,
                                              **{f"run.{k}": v for k, v in run.items()}})
        return spec_with_tau_b_over_tau_dd(spec, 137.5)
    return load_spec({"gas": {"n_disks": 200, "box": [60.0, 60.0], "restitution": 1.0},
                      "bath": {"relaxation_time": 100.0},
                      "object": {"shape": "triangle", "side": 10.0, "mass_ratio": mass_ratio,
                                 "restitution_left": 1.0, "restitution_right": alpha_2},
                      "run": run})


def scheme_knobs(spec, scheme: str) -> dict:
    """``{"edmd.bath_interval": ..., "edmd.near_interval": ...}`` of a scheme name."""
    from granratchet_md.edmd.stepper import edmd_parameters

    if scheme == "half":
        k = edmd_parameters(spec)
        near = k["near_interval"]
        return {"edmd.bath_interval": 0.5 * k["bath_interval"], "edmd.near_interval": 0.5 * near if near else "inf"}
    bath, near, *margin = scheme.split(":")
    knobs = {"edmd.bath_interval": None if bath == "auto" else float(bath),
             "edmd.near_interval": None if near == "auto" else near if near == "inf" else float(near)}
    if margin:
        knobs["edmd.near_margin"] = float(margin[0])
    return knobs


def measure(case: str, scheme: str, duration: float, seed: int) -> dict:
    from granratchet_md.edmd import run

    spec = case_spec(case, duration, seed)
    spec = spec.replace(scheme_knobs(spec, scheme))
    start = time.perf_counter()
    result = run(spec, progress=False)
    s, knobs = result.summary, result.diagnostics["knobs"]
    row = {"case": case, "scheme": scheme, "bath_interval": knobs["bath_interval"],
           "near_interval": knobs["near_interval"], "near_margin": knobs["near_margin"],
           "wall_seconds": time.perf_counter() - start,
           "near_kicks_per_collision": result.diagnostics["counters"]["near_kicks"]
           / max(result.diagnostics["counters"]["collisions"], 1)}
    for key in KEYS:
        row[key], row[f"{key}_err"] = s[key], s.get(f"{key}_err")
    scale = math.sqrt(s["T_r_gas"] / spec.object.mass)
    row["V_gas"], row["V_gas_err"] = s["mean_V_gas"] / scale, s["mean_V_gas_err"] / scale
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--schemes", nargs="+", default=["auto:inf", "auto:auto", "half"])
    ap.add_argument("--duration", type=float, default=1e5)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", action="store_true", help="one JSON object per run per line")
    args = ap.parse_args(argv)
    from granratchet_md.edmd import run

    run(case_spec("eq_0.3", 50.0, 1).replace("run.equilibration", 10.0), progress=False)   # compile once
    jobs = [(c, sch) for c in args.cases for sch in args.schemes]
    with ProcessPoolExecutor(args.workers) as pool:
        futures = [pool.submit(measure, c, sch, args.duration, args.seed) for c, sch in jobs]
        rows = []
        for f in futures:
            rows.append(f.result())
            if args.json:
                print(json.dumps(rows[-1]), flush=True)
    if args.json:
        return
    print(f"{'case':<10}{'scheme':<10}{'dt':>7}{'dt_near':>8}{'eta_gas':>17}{'V_gas/sqrt(T/M)':>19}"
          f"{'coll rate':>17}{'recoll':>8}{'rate (all)':>17}{'recoll(all)':>12}{'near/coll':>10}{'wall s':>8}")
    for r in rows:
        near = "-" if r["near_interval"] is None else f"{r['near_interval']:.3g}"
        print(f"{r['case']:<10}{r['scheme']:<10}{r['bath_interval']:>7.3g}{near:>8}"
              f"{r['eta_gas']:>10.4f}+-{r['eta_gas_err']:<5.4f}{r['V_gas']:>12.4f}+-{r['V_gas_err']:<5.4f}"
              f"{r['collision_rate']:>10.4f}+-{r['collision_rate_err']:<5.4f}{r['recollision_fraction']:>8.4f}"
              f"{r['collision_rate_all']:>10.4f}+-{r['collision_rate_all_err']:<5.4f}"
              f"{r['recollision_fraction_all']:>12.4f}{r['near_kicks_per_collision']:>10.2f}{r['wall_seconds']:>8.1f}")


if __name__ == "__main__":
    main()
