"""EDMD bath-kick bias in the throughput benchmark's bath case: observables against the interval.

Runs the "triangle_bath" case of ``edmd_throughput.py`` (N = 2000, phi = 0.05, alpha_dd = 0.9,
tau_b = 137.5, triangle of side 10, eps^2 = 0.01) with the bath interval at several multiples
of the engine's default, and prints T_g, <V>, eta and T_r with their standard errors (block
averages, docs/units.md). The bias of the kick scheme is O(dt^2) (docs/edmd.md, "Bath
interval: measured bias"); this prints what a coarser interval would cost in this case, the one
whose throughput target (issue 5) needs ~6x the default.

    python benchmarks/edmd_bath_bias.py --duration 2e5 --factors 0.5 1 2 4 6 8 --workers 2
"""

from __future__ import annotations

import argparse
import dataclasses
from concurrent.futures import ProcessPoolExecutor

from edmd_throughput import case_spec
from granratchet_md.edmd import Stepper, run

OBSERVABLES = ("T_g", "mean_V", "eta", "T_r")


def measure(factor: float, duration: float, equilibration: float, seed: int) -> dict:
    """Summary observables of the bath case with the bath interval at ``factor`` x default."""
    spec = case_spec("triangle_bath", bath_factor=factor)
    spec = dataclasses.replace(spec, run=dataclasses.replace(
        spec.run, equilibration=equilibration, duration=duration, sample_interval=5.0))
    res = run(spec, seed=seed, progress=False)
    row = {"factor": factor, "bath_interval": res.diagnostics["knobs"]["bath_interval"]}
    for key in OBSERVABLES:
        row[key], row[key + "_err"] = res.summary[key], res.summary[key + "_err"]
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--factors", type=float, nargs="+", default=[0.5, 1.0, 2.0, 4.0, 6.0, 8.0],
                    help="bath intervals in units of the engine's default")
    ap.add_argument("--duration", type=float, default=2e5, help="measured time per run")
    ap.add_argument("--equilibration", type=float, default=2000.0)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--workers", type=int, default=1)
    args = ap.parse_args(argv)
    Stepper(case_spec("triangle_bath")).advance(1.0)   # compile in the parent (numba cache)
    jobs = [(f, args.duration, args.equilibration, args.seed) for f in args.factors]
    print(f"{'dt/default':>10}{'dt':>8}" + "".join(f"{k:>23}" for k in OBSERVABLES))
    with ProcessPoolExecutor(args.workers) as pool:
        for row in pool.map(measure, *zip(*jobs)):
            cells = "".join(f"{row[k]:>12.5f} +- {row[k + '_err']:<7.5f}" for k in OBSERVABLES)
            print(f"{row['factor']:>10g}{row['bath_interval']:>8.3f}{cells}", flush=True)


if __name__ == "__main__":
    main()
