"""CLI commands of the validation layer, plugged into `granratchet` (entry-point group
``granratchet.commands``): ``sweep``, ``regime-map``, ``report``, ``validate``, ``limit``.

Each ``register_*(subparsers)`` adds one subparser whose handler returns the exit status:
0 on success, 1 if some runs failed (they are recorded and listed), 2 for bad input (raised as
SpecError, which the CLI prints as one line), an output directory that cannot be written
included: it is checked before any run starts.
"""

from __future__ import annotations

import dataclasses
import sys

from granratchet_md.engines import ENGINES, available_engines
from granratchet_md.files import writable_dir
from granratchet_md.results import jsonable
from granratchet_md.spec import SpecError, load_spec


def _executor_options(parser) -> None:
    parser.add_argument("-o", "--out", required=True, help="output directory (reruns skip finished runs)")
    parser.add_argument("--workers", type=int, help="local worker processes (default: all cores)")
    parser.add_argument("--scheduler", metavar="ADDRESS", help="run on a Dask cluster, e.g. tcp://host:8786")
    parser.add_argument("--engines", help="comma-separated engines, replacing those of the file")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--keep-logs", action="store_true",
                        help="store every run in full: the object collision log and float64 series (large; the report "
                             "does not need them)")


def usable_engines(requested) -> list:
    """The requested engines that can run here; unknown names are errors, missing ones warnings."""
    unknown = [e for e in requested if e not in ENGINES and ":" not in e]
    if unknown:
        raise SpecError("engines", f"unknown engine(s) {unknown}; engines: {', '.join(ENGINES)}")
    available = set(available_engines())
    usable = [e for e in requested if e in available or ":" in e]
    missing = [e for e in requested if e not in usable]
    if missing:
        print(f"granratchet: engines not available yet, skipped: {', '.join(missing)}", file=sys.stderr)
    if not usable:
        raise SpecError("engines", f"none of {requested} is available; available: {sorted(available) or 'none'}")
    return usable


def _sweep_kwargs(args) -> dict:
    if args.workers is not None and args.workers < 1:
        raise SpecError("--workers", "must be a positive integer")
    return {"workers": args.workers, "scheduler": args.scheduler, "progress": False if args.quiet else None}


def _requested(args, default) -> list:
    return [e.strip() for e in args.engines.split(",") if e.strip()] if args.engines else list(default)


def _finish(outcome, what: str) -> int:
    print(f"{what}: {len(outcome.executed)} runs done, {len(outcome.skipped)} already on disk, "
          f"{len(outcome.failed)} failed -> {outcome.out_dir}", file=sys.stderr)
    return 1 if outcome.failed else 0


def cmd_sweep(args) -> int:
    from .runner import run_sweep
    from .sweep import load_sweep

    sweep = load_sweep(args.sweep)
    writable_dir(args.out, "-o")
    sweep = dataclasses.replace(sweep, engines=tuple(usable_engines(_requested(args, sweep.engines))),
                                keep_logs=sweep.keep_logs or args.keep_logs)
    return _finish(run_sweep(sweep, args.out, **_sweep_kwargs(args)), "sweep")


def cmd_regime_map(args) -> int:
    from .regime_map import load_map, restrict, run_map

    if args.engines:                       # they replace the file's: the map is built for them
        sweep, pairs = load_map(args.map, engines=usable_engines(_requested(args, ())))
    else:
        sweep, pairs = load_map(args.map)
        sweep, pairs = restrict(sweep, pairs, usable_engines(sweep.engines))
    writable_dir(args.out, "-o")
    outcome = run_map(sweep, pairs, args.out, keep_logs=args.keep_logs, **_sweep_kwargs(args))
    print((outcome.out_dir / "regime_map.md").read_text())
    return _finish(outcome, "regime map")


def cmd_report(args) -> int:
    from .report import build_report

    writable_dir(args.out, "-o")
    index = build_report(args.dir, args.out)
    print(index)
    return 0


def cmd_validate(args) -> int:
    from .validate import PRESETS, validate

    preset = PRESETS[args.preset]
    # the preset's own engines unless asked (its maps run more rungs than its figures)
    engines = usable_engines(_requested(args, preset["engines"])) if args.engines else None
    writable_dir(args.out, "-o")
    from .tables import format_pair_summary

    index, outcomes, analysis = validate(args.preset, args.out, engines=engines, keep_logs=args.keep_logs,
                                         **_sweep_kwargs(args))
    print(format_pair_summary(analysis.comparisons))
    print(index)
    failed = sum(len(o.failed) for o in outcomes)
    print(f"validate: report {index}; {failed} failed runs", file=sys.stderr)
    return 1 if failed else 0


def cmd_limit(args) -> int:
    import json

    from .limit import format_limit, limit

    engine = usable_engines([args.engine])[0]
    if args.workers is not None and args.workers < 1:
        raise SpecError("--workers", "must be a positive integer")
    if args.out is not None:
        writable_dir(args.out, "-o")
    result = limit(load_spec(args.spec), engine, args.n_disks, out_dir=args.out, base_seed=args.seed,
                   workers=args.workers, scheduler=args.scheduler, progress=False if args.quiet else None)
    print(json.dumps(jsonable(result), allow_nan=False) if args.json else format_limit(result))
    return 0


def register_limit(subparsers) -> None:
    p = subparsers.add_parser("limit", help="run a spec at several N (fixed density and bath), fit a + b/N")
    p.add_argument("spec", help="TOML file or preset name")
    p.add_argument("--engine", required=True, help=f"one of {', '.join(ENGINES)}")
    p.add_argument("--n-disks", type=int, nargs="+", required=True, metavar="N", help="two or more disk numbers")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--seed", type=int, help="base seed of the N sweep (default: run.seed); each N's seed is "
                   "drawn from it as in every sweep")
    p.add_argument("-o", "--out", metavar="DIR", help="store the runs there as a sweep (a rerun skips those "
                   "stored); default: a temporary directory")
    p.add_argument("--workers", type=int, help="local worker processes (default: all cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on a Dask cluster, e.g. tcp://host:8786")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(handler=cmd_limit)


def register_sweep(subparsers) -> None:
    p = subparsers.add_parser("sweep", help="run a sweep file over spec fields, engines and replicas")
    p.add_argument("sweep", help="sweep TOML file")
    _executor_options(p)
    p.set_defaults(handler=cmd_sweep)


def register_regime_map(subparsers) -> None:
    p = subparsers.add_parser("regime-map", help="run a grid over log time-scale ratios and map the agreement")
    p.add_argument("map", help="regime map TOML file")
    _executor_options(p)
    p.set_defaults(handler=cmd_regime_map)


def register_report(subparsers) -> None:
    p = subparsers.add_parser("report", help="static HTML validation report of a run directory")
    p.add_argument("dir", help="directory with sweeps / regime maps")
    p.add_argument("-o", "--out", required=True, help="report directory (index.html + PNG figures)")
    p.set_defaults(handler=cmd_report)


def register_validate(subparsers) -> None:
    from .validate import PRESETS

    p = subparsers.add_parser("validate", help="the main job: embedded sweeps + regime map + report")
    p.add_argument("--preset", choices=sorted(PRESETS), default="quick", help="quick (minutes) or paper")
    _executor_options(p)
    p.set_defaults(handler=cmd_validate)
