"""EDMD throughput: disk-disk collisions/s and events/s on one core.

Cases (issue 5): N = 2000 at phi = 0.05, elastic, no object, no bath ("plain"); the same with
the triangle, the bath and alpha_dd = 0.9 ("triangle_bath"); plain at N = 1e3, 1e4, 1e5
("plain_N*"). Each case is compiled and warmed up first, then timed over a fixed number of
collisions; the median of ``--repeat`` timings is reported.

    flock /tmp/granratchet-bench.lock python benchmarks/edmd_throughput.py [--json] [--cases ...]
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time

from granratchet_md.edmd.engine import Stepper
from granratchet_md.spec import load_spec


def case_spec(case: str, cell_size=None):
    n = {"plain_N1000": 1000, "plain_N10000": 10_000, "plain_N100000": 100_000}.get(case, 2000)
    d = {"gas": {"n_disks": n, "packing_fraction": 0.05, "restitution": 1.0},
         "bath": {"relaxation_time": "inf"}, "run": {"equilibration": 0.0, "duration": 1.0}}
    if case == "triangle_bath":
        d["gas"]["restitution"] = 0.9
        d["bath"]["relaxation_time"] = 137.5
        d["object"] = {"shape": "triangle", "side": 10.0, "mass_ratio": 0.01,
                       "restitution_left": 1.0, "restitution_right": 0.5}
    if cell_size is not None:
        d["edmd"] = {"cell_size": cell_size}
    return load_spec(d)


def measure(case: str, collisions: float, repeat: int, cell_size=None) -> dict:
    spec = case_spec(case, cell_size)
    stepper = Stepper(spec, seed=1)
    rate = spec.gas.n_disks * 2.0 * spec.gas.number_density * math.sqrt(math.pi) / 2.0
    span = collisions / rate      # simulated time for ~`collisions` collisions
    stepper.advance(0.2 * span)   # compile + warm up
    walls, cps, eps = [], [], []
    for _ in range(repeat):
        c0 = stepper.counters()
        t0 = time.perf_counter()
        stepper.advance(stepper.time + span)
        wall = time.perf_counter() - t0
        c1 = stepper.counters()
        walls.append(wall)
        cps.append((c1["collisions"] - c0["collisions"]) / wall)
        eps.append((c1["events"] - c0["events"]) / wall)
    return {"case": case, "n_disks": spec.gas.n_disks,
            "packing_fraction": round(spec.gas.packing_fraction, 6),
            "collisions_per_s": statistics.median(cps), "events_per_s": statistics.median(eps),
            "events_per_collision": statistics.median(eps) / statistics.median(cps),
            "cell_size": stepper.knobs["cell_size"][0], "wall_seconds": statistics.median(walls),
            "object_collisions": stepper.counters()["object_collisions"],
            "bath_kicks": stepper.counters()["bath_kicks"]}


CASES = ["plain", "triangle_bath", "plain_N1000", "plain_N10000", "plain_N100000"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=CASES, choices=CASES)
    ap.add_argument("--collisions", type=float, default=2e6, help="collisions per timing")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cell-size", type=float, nargs="+", default=[None],
                    help="cell side(s) to scan (default: the engine's density-dependent choice)")
    ap.add_argument("--json", action="store_true", help="one JSON object per case per line")
    args = ap.parse_args(argv)
    rows = []
    for case in args.cases:
        for cs in args.cell_size:
            row = measure(case, args.collisions, args.repeat, cs)
            rows.append(row)
            if args.json:
                print(json.dumps(row), flush=True)
    if not args.json:
        print(f"{'case':<15}{'N':>8}{'phi':>7}{'cell':>7}{'coll/s':>12}{'events/s':>12}{'ev/coll':>8}{'wall s':>8}")
        for r in rows:
            print(f"{r['case']:<15}{r['n_disks']:>8}{r['packing_fraction']:>7.3f}{r['cell_size']:>7.3f}"
                  f"{r['collisions_per_s']:>12.4g}{r['events_per_s']:>12.4g}"
                  f"{r['events_per_collision']:>8.2f}{r['wall_seconds']:>8.2f}")


if __name__ == "__main__":
    main()
