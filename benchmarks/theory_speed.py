"""Speed of the theory engines: a `moments` / `gc` stationary point and a `master` solution.

    python benchmarks/theory_speed.py [--json] [--repeat 7]

Each case is timed `repeat` times after one warm-up call (numba compilation, caches) in this
process; the median wall time is reported (every repeat beside it), with its ratio to the `moments` case measured in the
same process. Targets: moments stationary point <= 20 ms (issue 3); the `master` engine
(solve and result) <= 0.5 s in every case (issue 13): its case of a heavy object (eps^2 = 0.01,
side 10) in an elastic gas with tau_b = 200, and the paper's Figs. 3-4 cases at eps^2 = 0.01
(the largest grids), alpha_2 = 0.3 and 0.9.
Run under `flock /tmp/granratchet-bench.lock` so benchmarks do not overlap.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

from granratchet_md.engines import get_engine
from granratchet_md.spec import load_spec
from theory.collision_integrals import CollisionModel
from theory.gas import stationary_temperature
from theory.master import solve
from theory.moments import MomentEquations
from validation.validate import PRESETS, fig_sweeps


def cases():
    for e2 in (1.0, 0.01, 10.0):
        spec = load_spec("triangle").replace({"object.mass_ratio": e2, "object.restitution_right": 0.3})
        for closure in ("moments", "gc"):
            yield f"{closure} stationary eps2={e2}", spec, (lambda s=spec, c=closure: MomentEquations(s, c).stationary())
        T_g = stationary_temperature(spec)
        yield (f"master tol=2e-5 eps2={e2}", spec,
               lambda s=spec, T=T_g: solve(CollisionModel.from_spec(s, n_theta=16), T))
    master = get_engine("master")
    heavy = load_spec("triangle").replace({"object.mass_ratio": 0.01, "object.side": 10.0,
                                           "bath.relaxation_time": 200.0, "gas.restitution": 1.0})
    yield "master engine, issue 13 case", heavy, lambda: master(heavy)
    figs = fig_sweeps(PRESETS["paper"], ["master"])[0].points
    for alpha in (0.3, 0.9):
        spec = next(p.spec for p in figs if p.spec.object.mass == 100.0 * p.spec.gas.mass and p.spec.object.restitution_right == alpha)
        yield f"master engine, Fig. 3 eps2=0.01 a2={alpha}", spec, lambda s=spec: master(s)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="one JSON object per line per case")
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args(argv)
    rows = []
    for name, spec, func in cases():
        func()                                           # warm-up
        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            func()
            times.append(time.perf_counter() - t0)
        rows.append({"case": name, "n_disks": spec.gas.n_disks, "packing_fraction": spec.gas.packing_fraction,
                     "collisions_per_s": None, "events_per_s": None,
                     "wall_seconds": statistics.median(times), "min_seconds": min(times), "repeat": args.repeat,
                     "repeats_seconds": times})
    base = rows[0]["wall_seconds"]
    for r in rows:
        r["ratio_to_moments"] = r["wall_seconds"] / base
    if args.json:
        for r in rows:
            print(json.dumps(r))
    else:
        print(f"{'case':42s} {'median s':>10s} {'min s':>10s} {'x moments':>10s}  seconds of every repeat")
        for r in rows:
            print(f"{r['case']:42s} {r['wall_seconds']:10.4f} {r['min_seconds']:10.4f} {r['ratio_to_moments']:10.1f}  "
                  + " ".join(f"{t:.4g}" for t in r["repeats_seconds"]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
