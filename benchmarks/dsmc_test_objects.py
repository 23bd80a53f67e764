"""DSMC test objects: precision per CPU-second against K, and what a test-object collision costs.

The spec of issue 20: the ``triangle`` preset with ``mass_ratio = 1``, ``restitution_right = 0.3``,
``[dsmc] test_objects = K``. Each K runs in a fresh process (one core; its peak memory is that
process's), ``--repeat`` times with the seeds 1, 2, ... (an error estimate scatters by 10-20 %
from seed to seed: the merit averages err^2 over the repeats); the table prints every repeat's
wall time (``wall_seconds``, the whole run with its analysis), the process's, the counters, the
rms error of eta_gas over the repeats and

* the figure of merit ``1 / (<err(eta_gas)^2> wall)`` relative to the first K of the list, at the
  same duration (wall: the median);
* the object candidates' acceptance (object collisions / object candidates);
* the cost of one object collision relative to one disk-disk collision,
  ``[(wall_K - wall_1) / (obj_K - obj_1)] / [wall_1 / dd_1]`` (the stepping time of
  ``diagnostics["seconds"]``; the first K's run costs mostly disk-disk collisions), and below the
  table the same from a straight-line fit of the stepping time against the object collisions
  over every K (:func:`object_cost_fit`).

With ``--split`` the first and the last K also run ``--repeat`` times more each, alternating in
one fresh process (their ratio against a baseline run beside it, not an hour apart; the first K
for a duration that many times longer that both take about the same wall time), driven chunk by
chunk so that the stepping time splits into the kernel's and the window statistics'
(:func:`split_times`); the object collision's cost is then given for each part from the
medians, solving ``time = a (disk-disk collisions) + b (object collisions)`` for the two runs.

With ``--take-rows ROWS ...`` only the last K runs, once per value of ``dsmc.stepper.TAKE_ROWS``
in turn in one process (:func:`take_rows_times`).

    python benchmarks/dsmc_test_objects.py [--objects 1 16 64 256 1024] [--duration 4e4] [--repeat 1]
        [--keep-logs] [--json] [--split] [--take-rows ROWS ...]
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import time


def spec_for(objects: int, duration: float, seed: int = 1):
    from granratchet_md.spec import load_spec

    return load_spec("triangle").replace({"object.mass_ratio": 1.0, "object.restitution_right": 0.3,
                                          "dsmc.test_objects": objects, "run.duration": duration,
                                          "run.seed": seed})


def measure(objects: int, duration: float, keep_logs: bool = False, seed: int = 1) -> dict:
    """One run in this process: wall times, counters, eta_gas and its error, peak memory (with
    ``keep_logs`` also the kept log's size on disk)."""
    from granratchet_md.engines import get_engine

    start = time.perf_counter()
    result = get_engine("dsmc")(spec_for(objects, duration, seed), progress=False, keep_logs=keep_logs)
    counters, s = result.diagnostics["counters"], result.summary
    return {"objects": objects, "duration": duration, "process_seconds": time.perf_counter() - start,
            "wall_seconds": s["wall_seconds"], **result.diagnostics["seconds"],
            "collisions": counters["collisions"], "object_collisions": counters["object_collisions"],
            "object_candidates": counters["object_candidates"],
            "eta_gas": s["eta_gas"], "eta_gas_err": s["eta_gas_err"],
            "log_gb": result.collision_log.nbytes / 2 ** 30 if keep_logs else 0.0,
            "max_rss_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2 ** 20}


def split_times(objects: int, duration: float, seed: int = 1) -> dict:
    """One run driven chunk by chunk, taken in the stepper's steps, in this process (as
    :func:`granratchet_md.driver.drive` does, without writers): the seconds in the kernel (``Stepper.advance``) and in the window
    statistics (``WindowStatistics.take``), the final measurement's and the counters."""
    from dsmc.stepper import Stepper
    from granratchet_md.driver import take_targets
    from granratchet_md.observables import WindowStatistics

    spec = spec_for(objects, duration, seed)
    stepper, window = Stepper(spec), WindowStatistics(spec)
    t_end = spec.run.equilibration + spec.run.duration
    kernel = statistics_s = 0.0
    while stepper.time < t_end:
        for target in take_targets(stepper, min(t_end, stepper.time + stepper.chunk_time())):
            start = time.perf_counter()
            stepper.advance(target)
            middle = time.perf_counter()
            if stepper.time >= spec.run.equilibration:
                window.take(stepper)
            kernel, statistics_s = kernel + middle - start, statistics_s + time.perf_counter() - middle
    start = time.perf_counter()
    window.measurement()
    counters = stepper.counters()
    return {"objects": objects, "kernel": kernel, "statistics": statistics_s,
            "measurement": time.perf_counter() - start, "collisions": counters["collisions"],
            "object_collisions": counters["object_collisions"]}


def split_pair(first: int, last: int, duration: float, repeat: int) -> list:
    """:func:`split_times` of K = ``first`` and ``last``, alternating, ``repeat`` times each, in
    this process (compiled once, before). The first K runs ``scale`` times longer, about as long
    in wall time as the last (``scale`` guessed from the collision counts of two short runs,
    an object collision at 1.5 disk-disk collisions), so that both meet the machine's drifts alike."""
    short = {k: split_times(k, 200.0) for k in (first, last)}
    scale = max(1, round(1.0 + 1.5 * short[last]["object_collisions"] / short[first]["collisions"]))
    return [split_times(k, duration * (scale if k == first else 1)) for _ in range(repeat) for k in (first, last)]


def take_rows_times(objects: int, duration: float, take_rows, repeat: int) -> str:
    """The stepping of K = ``objects`` split as :func:`split_times` for each window take of
    ``take_rows`` logged collisions (``dsmc.stepper.TAKE_ROWS``; 1e12: once per chunk),
    alternating in this process, ``repeat`` rounds (the order reversed every other); medians."""
    import dsmc.stepper

    split_times(objects, 50.0)
    runs = {rows: [] for rows in take_rows}
    for r in range(repeat):
        for rows in take_rows if r % 2 == 0 else take_rows[::-1]:
            dsmc.stepper.TAKE_ROWS = rows
            runs[rows].append(split_times(objects, duration))
    return "\n".join(f"take every {rows:g} rows: kernel {statistics.median(x['kernel'] for x in rs):.2f} s, "
                     f"statistics {statistics.median(x['statistics'] for x in rs):.2f} s (medians of {len(rs)})"
                     for rows, rs in runs.items())


def split_report(runs: list) -> str:
    """The object collision's cost in each part, from the medians of :func:`split_pair`'s runs
    (every run's seconds printed)."""
    by_k = {}
    for r in runs:
        by_k.setdefault(r["objects"], []).append(r)
    (k1, rs1), (k2, rs2) = by_k.items()
    med = {(k, part): statistics.median(r[part] for r in rs) for k, rs in by_k.items()
           for part in ("kernel", "statistics", "measurement")}
    (dd1, ob1), (dd2, ob2) = ((rs[0]["collisions"], rs[0]["object_collisions"]) for rs in (rs1, rs2))
    ratio = dd2 / dd1           # time = a dd + b ob for either K: solved for b, then a

    def per_object(part):
        return (med[k2, part] - ratio * med[k1, part]) / (ob2 - ratio * ob1)

    kernel, stats = per_object("kernel"), per_object("statistics")
    per_dd = (med[k1, "kernel"] - kernel * ob1) / dd1

    def seconds(rs, part):
        return " ".join(f"{r[part]:.2f}" for r in rs)

    every = "; ".join(f"K = {k}: kernel {seconds(rs, 'kernel')} s, statistics {seconds(rs, 'statistics')} s"
                      for k, rs in by_k.items())
    return (f"split K = {k1} -> {k2} ({len(rs1)} runs each, alternating in one process, K = {k1} "
            f"{dd1 / dd2:.0f}x longer; {every}): medians "
            f"kernel {med[k1, 'kernel']:.2f} -> {med[k2, 'kernel']:.2f} s, window statistics "
            f"{med[k1, 'statistics']:.2f} -> {med[k2, 'statistics']:.2f} s, final measurement "
            f"{med[k2, 'measurement']:.2f} s; per object collision: kernel {kernel * 1e9:.0f} ns "
            f"({kernel / per_dd:.2f} disk-disk collisions of {per_dd * 1e9:.0f} ns), statistics {stats * 1e9:.0f} ns "
            f"({stats / per_dd:.2f}), together {(kernel + stats) / per_dd:.2f}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", type=int, nargs="+", default=[1, 16, 64, 256, 1024])
    ap.add_argument("--duration", type=float, default=4e4)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--json", action="store_true", help="one JSON object per run per line")
    ap.add_argument("--keep-logs", action="store_true", help="keep the collision log and series (on disk)")
    ap.add_argument("--split", action="store_true", help="split the stepping time into kernel and statistics")
    ap.add_argument("--take-rows", type=float, nargs="+", metavar="ROWS",
                    help="only this: the last K's stepping for each window take (logged rows; 1e12: per chunk)")
    ap.add_argument("--split-pair", type=int, nargs=2, help=argparse.SUPPRESS)   # the child of --split
    ap.add_argument("--one", type=int, help=argparse.SUPPRESS)   # the child: one run of K objects
    ap.add_argument("--seed", type=int, default=1, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one is not None:
        print(json.dumps(measure(args.one, args.duration, args.keep_logs, args.seed)))
        return
    if args.take_rows:
        print(take_rows_times(args.objects[-1], args.duration, args.take_rows, args.repeat))
        return
    if args.split_pair is not None:
        print(json.dumps(split_pair(*args.split_pair, args.duration, args.repeat)))
        return
    measure(1, 200.0)                                            # compile once, in the parent
    rows = {}
    for k in args.objects:
        for seed in range(1, args.repeat + 1):
            out = subprocess.run([sys.executable, __file__, "--one", str(k), "--duration", str(args.duration),
                                  "--seed", str(seed)]
                                 + (["--keep-logs"] if args.keep_logs else []),
                                 capture_output=True, text=True, check=True)
            row = json.loads(out.stdout.strip().splitlines()[-1])
            rows.setdefault(k, []).append(row)
            if args.json:
                print(json.dumps(row), flush=True)
    if args.json:
        return
    base = rows[args.objects[0]]
    wall_1 = statistics.median(r["stepping"] for r in base)
    dd_1, obj_1 = base[0]["collisions"], base[0]["object_collisions"]
    def err2(rs):
        return statistics.fmean(r["eta_gas_err"] ** 2 for r in rs)

    fom_1 = 1.0 / (err2(base) * statistics.median(r["wall_seconds"] for r in base))
    print(f"{'K':>5}{'wall s (every repeat)':>28}{'process s':>11}{'analysis s':>11}{'obj/dd coll':>12}"
          f"{'eta_gas err':>12}{'merit':>8}{'obj coll cost':>14}{'obj accept':>11}{'peak GB':>9}{'log GB':>8}")
    for k, rs in rows.items():
        wall = statistics.median(r["wall_seconds"] for r in rs)
        stepping = statistics.median(r["stepping"] for r in rs)
        r0 = rs[0]
        merit = 1.0 / (err2(rs) * wall) / fom_1
        extra = r0["object_collisions"] - obj_1
        cost = (stepping - wall_1) / extra / (wall_1 / dd_1) if extra > 0 else float("nan")
        walls = " ".join(f"{r['wall_seconds']:.1f}" for r in rs)
        print(f"{k:>5}{walls:>28}{statistics.median(r['process_seconds'] for r in rs):>11.1f}"
              f"{statistics.median(r['analysis'] for r in rs):>11.1f}"
              f"{r0['object_collisions'] / r0['collisions']:>12.4f}{err2(rs) ** 0.5:>12.5f}{merit:>8.2f}"
              f"{cost:>14.2f}{r0['object_collisions'] / max(r0['object_candidates'], 1):>11.3f}"
              f"{max(r['max_rss_gb'] for r in rs):>9.2f}{r0['log_gb']:>8.2f}")
    if len(rows) >= 3:
        print(object_cost_fit(rows))
    if args.split and len(args.objects) >= 2:
        out = subprocess.run([sys.executable, __file__, "--split-pair", str(args.objects[0]), str(args.objects[-1]),
                              "--duration", str(args.duration), "--repeat", str(args.repeat)],
                             capture_output=True, text=True, check=True)
        print(split_report(json.loads(out.stdout.strip().splitlines()[-1])))


def object_cost_fit(rows) -> str:
    """The object collision's cost from all K at once: the median stepping time of each K fitted
    as ``a + b * object_collisions`` (least squares), ``b / (a / disk-disk collisions)``; less
    exposed to one K's noise than the column, which divides by the first K's time alone."""
    x = [rs[0]["object_collisions"] for rs in rows.values()]
    y = [statistics.median(r["stepping"] for r in rs) for rs in rows.values()]
    dd = statistics.fmean(rs[0]["collisions"] for rs in rows.values())
    slope, intercept = statistics.linear_regression(x, y)
    return (f"object collision cost from the fit over K = {', '.join(map(str, rows))}: "
            f"{slope / (intercept / dd):.2f} disk-disk collisions "
            f"({slope * 1e9:.0f} ns per object collision, {intercept / dd * 1e9:.0f} ns per disk-disk collision)")


if __name__ == "__main__":
    main()
