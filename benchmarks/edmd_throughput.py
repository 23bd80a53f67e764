"""EDMD throughput: disk-disk collisions/s and events/s on one core.

Cases (issue 5): N = 2000 at phi = 0.05, elastic, no object, no bath ("plain"); the same with
the triangle, the bath and alpha_dd = 0.9 ("triangle_bath", the default kicks: round-robin plus
near-object kicks); plain at N = 1e3, 1e4, 1e5 ("plain_N*"; any ``plain_N<n>`` is accepted).
``bath_N<n>``: the gas of "triangle_bath" (bath, alpha_dd = 0.9) without the object at N = n.
The bath's cost (issue 19): "triangle_bath_round_robin" (the round-robin kicks alone, the former
default) and "triangle_bath_fine" (every disk kicked at the near-object interval). Each case is
compiled and warmed up first, then timed over a fixed number of collisions; every repeat is
printed with ``--json``, the table shows medians, and the same-run ratios of the targets
(triangle_bath / plain, cost per collision N = 1e5 / 1e3, the bath schemes' cost per unit time).

``--latency`` adds the state size of the case (the arrays every event touches) and the
latency of a dependent memory load in a random working set of that size (pointer chase over
64-byte lines): above the L2 cache the event loop waits on such loads, which sets how the cost
per collision grows with N (docs/edmd.md, Throughput).

    flock /tmp/granratchet-bench.lock python benchmarks/edmd_throughput.py [--json] [--cases ...]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np
from numba import njit

from granratchet_md.edmd.stepper import Stepper, edmd_parameters
from granratchet_md.spec import load_spec

#: the state arrays the event loop touches
HOT_ARRAYS = ("P", "R", "Q", "head", "hkey", "hid", "hpos", "roi_flag")
#: cases with an N suffix
SIZED = ("plain_N", "bath_N")


def _size(case: str) -> int | None:
    for prefix in SIZED:
        if case.startswith(prefix) and case[len(prefix):].isdigit() and int(case[len(prefix):]) > 0:
            return int(case[len(prefix):])
    return None


def case_name(case: str) -> str:
    """Validate a case name (argparse type): one of CASES, ``plain_N<n>`` or ``bath_N<n>``."""
    if case in CASES or _size(case) is not None:
        return case
    raise argparse.ArgumentTypeError(f"unknown case {case!r}: one of {CASES}, plain_N<n> or bath_N<n>")


def case_spec(case: str, cell_size=None, phi=0.05, bath_factor=1.0):
    n = _size(case) or 2000
    d = {"gas": {"n_disks": n, "packing_fraction": phi, "restitution": 1.0},
         "bath": {"relaxation_time": "inf"}, "run": {"equilibration": 0.0, "duration": 1.0}}
    if case.startswith("triangle_bath") or case.startswith("bath_N"):
        d["gas"]["restitution"] = 0.9
        d["bath"]["relaxation_time"] = 137.5
    if case.startswith("triangle_bath"):
        d["object"] = {"shape": "triangle", "side": 10.0, "mass_ratio": 0.01,
                       "restitution_left": 1.0, "restitution_right": 0.5}
    d["edmd"] = {} if cell_size is None else {"cell_size": cell_size}
    if case == "triangle_bath_round_robin":
        d["edmd"]["near_interval"] = "inf"
    elif case == "triangle_bath_fine":
        d["edmd"].update(bath_interval=edmd_parameters(load_spec(d))["near_interval"], near_interval="inf")
    spec = load_spec(d)
    if spec.bath.enabled and bath_factor != 1.0:
        d["edmd"]["bath_interval"] = bath_factor * edmd_parameters(spec)["bath_interval"]
        spec = load_spec(d)
    return spec


@njit(cache=True)
def _chase(nxt, steps):
    k = 0
    for _ in range(steps):
        k = nxt[k]
    return k


def load_latency(nbytes: int, steps: int = 2_000_000) -> float:
    """Nanoseconds per dependent load in a random cyclic walk over ``nbytes`` of 64-byte lines."""
    lines = max(2, nbytes // 64)
    order = np.random.default_rng(0).permutation(lines) * 8
    nxt = np.zeros(lines * 8, dtype=np.int64)
    nxt[order[:-1]] = order[1:]
    nxt[order[-1]] = order[0]
    _chase(nxt, 10)
    t0 = time.perf_counter()
    _chase(nxt, steps)
    return (time.perf_counter() - t0) / steps * 1e9


def measure(case: str, collisions: float, repeat: int, cell_size=None, phi=0.05, latency=False,
            bath_factor=1.0) -> dict:
    spec = case_spec(case, cell_size, phi, bath_factor)
    stepper = Stepper(spec, seed=1)
    rate = spec.gas.n_disks / (2.0 * stepper.knobs["tau_dd"])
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
    row = {"case": case, "n_disks": spec.gas.n_disks, "repeats_collisions_per_s": cps,
            "packing_fraction": round(spec.gas.packing_fraction, 6),
            "collisions_per_s": statistics.median(cps), "events_per_s": statistics.median(eps),
            "events_per_collision": statistics.median(eps) / statistics.median(cps),
            "cell_size": stepper.knobs["cell_size"][0], "wall_seconds": statistics.median(walls),
            "object_collisions": stepper.counters()["object_collisions"],
            "bath_kicks": stepper.counters()["bath_kicks"],
            "kicks_per_collision": stepper.counters()["bath_kicks"] / max(stepper.counters()["collisions"], 1)}
    if latency:
        row["state_bytes"] = sum(getattr(stepper.state, name).nbytes for name in HOT_ARRAYS)
        row["load_latency_ns"] = load_latency(row["state_bytes"])
    return row


CASES = ["plain", "triangle_bath", "triangle_bath_round_robin", "triangle_bath_fine", "plain_N1000",
         "plain_N10000", "plain_N100000"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=CASES, type=case_name, metavar="CASE",
                    help=f"cases to run: {', '.join(CASES)}, plain_N<n> or bath_N<n> (default: all listed)")
    ap.add_argument("--collisions", type=float, default=2e6, help="collisions per timing")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cell-size", type=float, nargs="+", default=[None],
                    help="cell side(s) to scan (default: the engine's density-dependent choice)")
    ap.add_argument("--packing-fraction", type=float, default=0.05, help="phi of every case")
    ap.add_argument("--bath-interval-factor", type=float, default=1.0,
                    help="bath kick interval in units of the engine's default (bath cases)")
    ap.add_argument("--latency", action="store_true",
                    help="also report the state size and the dependent-load latency at that size")
    ap.add_argument("--json", action="store_true", help="one JSON object per case per line")
    args = ap.parse_args(argv)
    rows = []
    for case in args.cases:
        for cs in args.cell_size:
            row = measure(case, args.collisions, args.repeat, cs, args.packing_fraction, args.latency,
                          args.bath_interval_factor)
            rows.append(row)
            if args.json:
                print(json.dumps(row), flush=True)
    if not args.json:
        extra = f"{'state MB':>10}{'load ns':>9}" if args.latency else ""
        print(f"{'case':<26}{'N':>8}{'phi':>7}{'cell':>7}{'coll/s':>12}{'events/s':>12}{'ev/coll':>8}"
              f"{'kick/coll':>10}{'wall s':>8}" + extra + "  coll/s of every repeat")
        for r in rows:
            extra = f"{r['state_bytes'] / 2**20:>10.2f}{r['load_latency_ns']:>9.1f}" if args.latency else ""
            print(f"{r['case']:<26}{r['n_disks']:>8}{r['packing_fraction']:>7.3f}{r['cell_size']:>7.3f}"
                  f"{r['collisions_per_s']:>12.4g}{r['events_per_s']:>12.4g}"
                  f"{r['events_per_collision']:>8.2f}{r['kicks_per_collision']:>10.2f}{r['wall_seconds']:>8.2f}"
                  + extra + "  " + " ".join(f"{c:.4g}" for c in r["repeats_collisions_per_s"]))
        rate = {r["case"]: r["collisions_per_s"] for r in rows if args.cell_size == [None]}
        if "plain" in rate and "triangle_bath" in rate:
            print(f"triangle_bath / plain: {rate['triangle_bath'] / rate['plain']:.3f} "
                  f"(targets 0.8 M and 1.0 M coll/s)")
        for other in ("triangle_bath_round_robin", "triangle_bath_fine"):
            if other in rate and "triangle_bath" in rate:   # same physics: collisions per unit time alike
                print(f"wall time per collision, triangle_bath / {other}: {rate[other] / rate['triangle_bath']:.3f}")
        if "plain_N1000" in rate and "plain_N100000" in rate:
            print(f"cost per collision N = 1e5 / 1e3: {rate['plain_N1000'] / rate['plain_N100000']:.2f}x "
                  f"(target <= 1.25x)")


if __name__ == "__main__":
    main()
