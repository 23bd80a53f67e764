"""DSMC disk-disk collision throughput (one core) for N = 2000, 1e5, 1e6.

Gas only at packing fraction 0.05, three cases: the paper's bath (alpha_dd = 0.9,
tau_b = 137.5) with the default exact lazy OU updates of every disk touched by a candidate
("bath"), the same with the optional Strang-split bath at h = tau_dd(T_b)/2 ("split"), and the
bath off (elastic, so the gas does not freeze during a long timing; the kernel's cost does not
depend on alpha_dd). Every case is timed ``--repeats`` times on a fresh stepper after a compilation
warm-up; the median is reported, with every repeat and the ratio to a plain numba no-time-counter
kernel (``baseline``: fixed-majorant NTC over a time step, no bath) timed in the same process.
Rates are per CPU second of the (single-threaded) process, which equals wall time on an idle
core and is robust when the shared machine is loaded; ``wall_seconds`` is reported as well.

    flock /tmp/granratchet-bench.lock python benchmarks/dsmc_throughput.py [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import statistics
import time

import numpy as np
from numba import njit

from granratchet_md import rng
from granratchet_md.spec import load_spec
from dsmc.stepper import Stepper

SIZES = (2000, 100_000, 1_000_000)
PHI = 0.05


@njit(cache=True)
def ntc_baseline(v, rs, n_candidates, g_max, alpha):
    """Plain NTC reference: random pairs, accept |g|/g_max, eq. "rulesdd" (no bath)."""
    n = v.shape[0]
    hits = 0
    for _ in range(n_candidates):
        i = int(rng.uniform(rs) * n)
        j = int(rng.uniform(rs) * (n - 1))
        if j >= i:
            j += 1
        gx, gy = v[i, 0] - v[j, 0], v[i, 1] - v[j, 1]
        g = math.sqrt(gx * gx + gy * gy)
        if rng.uniform(rs) * g_max < g:
            hits += 1
            phi = 2.0 * math.pi * rng.uniform(rs)
            nx, ny = math.cos(phi), math.sin(phi)
            gn = 0.5 * (1.0 + alpha) * (gx * nx + gy * ny)
            v[i, 0] -= gn * nx
            v[i, 1] -= gn * ny
            v[j, 0] += gn * nx
            v[j, 1] += gn * ny
    return hits


#: case -> (bath on, [dsmc] bath_step); tau_dd(T_b) = 4.43 at phi = 0.05
CASES = {"bath": (True, "auto"), "split": (True, 2.2), "nobath": (False, "auto")}


def spec_for(n: int, case: str):
    bath, step = CASES[case]
    return load_spec({"gas": {"n_disks": n, "packing_fraction": PHI, "restitution": 0.9 if bath else 1.0},
                      "bath": {"relaxation_time": 137.5 if bath else "inf"}, "dsmc": {"bath_step": step},
                      "run": {"duration": 1e9, "equilibration": 0.0, "sample_interval": 1e8}})


def time_dsmc(n: int, case: str, collisions: float) -> tuple[float, float, int]:
    """(collisions per second, wall seconds, state bytes) of one timed stretch on a fresh stepper."""
    stepper = Stepper(spec_for(n, case), seed=1)
    t_span = collisions / (0.5 * n * 2 * 0.05 * 4 / math.pi * math.sqrt(math.pi))  # ~ at T = T_b
    c0 = stepper.counters()["collisions"]
    t0, c0_cpu = time.perf_counter(), time.process_time()
    stepper.advance(t_span)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0_cpu
    state_bytes = sum(a.nbytes for a in stepper.get_state().values())
    return (stepper.counters()["collisions"] - c0) / cpu, wall, state_bytes


def time_baseline(n: int, collisions: float) -> float:
    rs = rng.seed_state(7, 0)
    v = np.random.default_rng(7).normal(size=(n, 2))
    g_max = 5.0 * math.sqrt(2.0)
    k = int(collisions * g_max / math.sqrt(math.pi))
    t0 = time.process_time()
    hits = ntc_baseline(v, rs, k, g_max, 1.0)  # elastic: the gas must not cool
    return hits / (time.process_time() - t0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="one JSON object per line per case")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--collisions", type=float, default=5e6, help="disk-disk collisions per timing")
    args = ap.parse_args(argv)
    for case in CASES:                                   # compile
        time_dsmc(2000, case, 1e4)
    time_baseline(2000, 1e4)
    rows = []
    for n in SIZES:
        base = statistics.median(time_baseline(n, args.collisions) for _ in range(args.repeats))
        for case in CASES:
            runs = [time_dsmc(n, case, args.collisions) for _ in range(args.repeats)]
            rate = statistics.median(r[0] for r in runs)
            rows.append({"case": f"gas_{case}_N{n}", "n_disks": n, "packing_fraction": PHI,
                         "bath": CASES[case][0], "bath_step": CASES[case][1], "collisions_per_s": rate,
                         "repeats_collisions_per_s": [r[0] for r in runs],
                         "wall_seconds": statistics.median(r[1] for r in runs),
                         "baseline_ntc_collisions_per_s": base, "ratio_to_baseline": rate / base,
                         "state_bytes_per_disk": runs[0][2] / n,
                         "max_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024})
    if args.json:
        for row in rows:
            print(json.dumps(row))
        return
    print(f"{'case':<22}{'N':>9}{'coll/s':>12}{'NTC ref/s':>12}{'ratio':>7}{'wall s':>8}{'B/disk':>8}{'RSS MB':>8}"
          "  coll/s of every repeat")
    for r in rows:
        print(f"{r['case']:<22}{r['n_disks']:>9}{r['collisions_per_s']:>12.3e}"
              f"{r['baseline_ntc_collisions_per_s']:>12.3e}{r['ratio_to_baseline']:>7.2f}"
              f"{r['wall_seconds']:>8.2f}{r['state_bytes_per_disk']:>8.1f}{r['max_rss_mb']:>8.0f}  "
              + " ".join(f"{c:.4g}" for c in r["repeats_collisions_per_s"]))


if __name__ == "__main__":
    main()
