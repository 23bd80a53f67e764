"""A/B of the DSMC stepping: this checkout's ``dsmc`` against another commit's, in one process.

The machine is shared and its speed drifts by 20-40 % within an hour, so two runs an hour (or a
minute) apart do not resolve a change of a few per cent. Here the other commit's ``dsmc/``
package is imported under the name ``dsmc_base`` (from ``git archive``, into a temporary
directory; it uses this checkout's ``granratchet_md``), both steppers run the same spec, and
they advance chunk by chunk in turn (the order swapped every round), so that both meet the same
machine. Each round starts fresh steppers (seeds 1, 2, ...); the window's rows are dropped
after every chunk (the kernels only). Printed: every round's seconds and counters, and the
median ratio this / base.

    python benchmarks/dsmc_ab.py BASE_COMMIT [--objects 1024] [--duration 1e4] [--rounds 4]
        [--chunk 155]

``--chunk``: the simulation time of one chunk (155 at K = 1024 is ~65536 logged collisions,
the window's take, ``dsmc.stepper.TAKE_ROWS``).
"""

from __future__ import annotations

import argparse
import importlib
import io
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def import_base(commit: str, into: Path):
    """The ``dsmc`` package of ``commit`` as the module ``dsmc_base`` (its stepper)."""
    archive = subprocess.run(["git", "-C", str(REPO), "archive", commit, "dsmc"], check=True,
                             capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(into, filter="data")
    (into / "dsmc").rename(into / "dsmc_base")
    sys.path.insert(0, str(into))
    return importlib.import_module("dsmc_base.stepper")


def rounds(this, base, spec_for, objects: int, duration: float, n_rounds: int, chunk: float):
    """Yield ``(seconds, counters)`` per round, each a dict over ``this`` and ``base``."""
    modules = {"this": this, "base": base}
    for r in range(n_rounds):
        steppers = {}
        for name, module in modules.items():
            spec = spec_for(objects, duration, seed=r + 1)
            steppers[name] = module.Stepper(spec)
            steppers[name].advance(min(50.0, spec.run.equilibration))      # compiled, warm
        t_end = spec.run.equilibration + spec.run.duration
        seconds = dict.fromkeys(modules, 0.0)
        order = list(modules) if r % 2 == 0 else list(modules)[::-1]
        while steppers["this"].time < t_end:
            for name in order:
                stepper = steppers[name]
                start = time.perf_counter()
                stepper.advance(min(t_end, stepper.time + chunk))
                seconds[name] += time.perf_counter() - start
                stepper.take_measured(lambda rows, samples: None)
        yield seconds, {name: s.counters() for name, s in steppers.items()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("base", help="the commit to compare against (its dsmc/ package)")
    ap.add_argument("--objects", type=int, default=1024)
    ap.add_argument("--duration", type=float, default=1e4)
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--chunk", type=float, default=155.0)
    args = ap.parse_args(argv)
    sys.path.insert(0, str(REPO / "benchmarks"))
    from dsmc_test_objects import spec_for

    import dsmc.stepper as this
    ratios = []
    with tempfile.TemporaryDirectory() as tmp:
        base = import_base(args.base, Path(tmp))
        for r, (seconds, counters) in enumerate(rounds(this, base, spec_for, args.objects, args.duration,
                                                       args.rounds, args.chunk)):
            ratios.append(seconds["this"] / seconds["base"])
            same = "same counters" if counters["this"] == counters["base"] else "counters differ"
            print(f"round {r}: this {seconds['this']:.3f} s, base {seconds['base']:.3f} s, "
                  f"this / base {ratios[-1]:.3f} ({same}; object candidates "
                  f"{counters['this']['object_candidates']})", flush=True)
    print(f"median this / base over {len(ratios)} rounds: {statistics.median(ratios):.3f} "
          f"(K = {args.objects}, duration {args.duration:g}, chunks of {args.chunk:g})")


if __name__ == "__main__":
    main()
