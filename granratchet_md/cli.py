"""The ``granratchet`` command.

Core commands: ``run SPEC --engine NAME [--json] [--out FILE] [--seed N]``, ``check SPEC``,
``presets [NAME]``. ``SPEC`` is a TOML path or a preset name. Further commands (sweep,
regime-map, report, validate) are plugged in by other packages through the entry-point group
``granratchet.commands``: each entry point is a function ``register(subparsers)`` that adds a
subparser and sets ``handler=fn`` with ``fn(args) -> int``.

Bad input of any kind prints one line ``granratchet: error: ...`` on stderr and exits with
status 2; outputs (``--out``, ``--checkpoint``, ``-o``) that cannot be written are refused the
same way before any work starts. stdout carries only results (with ``--json``: exactly one JSON
object); warnings (e.g. a run too short for its object statistics to converge) are one line
``granratchet: warning: ...`` on stderr. A run stopped by Ctrl-C still prints and writes its partial result, then exits with
status 130; a closed stdout (``| head``) ends the command quietly with status 141.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import warnings
from importlib.metadata import entry_points

from . import __version__
from .engines import ENGINES, EngineNotAvailable, get_engine, is_simulation
from .files import writable_file
from .spec import SpecError, load_spec, preset_description, preset_names, preset_text

EXIT_BAD_INPUT = 2
#: Ctrl-C: a partial result was still printed and written
EXIT_INTERRUPTED = 130
#: stdout was closed by its reader (128 + SIGPIPE, as a killed C tool would report)
EXIT_BROKEN_PIPE = 141


class UsageError(ValueError):
    """Bad command-line input (exit status 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(message)


def _fmt(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.6g}" if math.isfinite(value) else str(value)
    return str(value)


def cmd_run(args) -> int:
    """``granratchet run``: one engine on one spec; summary table or JSON on stdout."""
    spec = load_spec(args.spec)
    run = get_engine(args.engine)
    if args.out:
        writable_file(args.out, "--out")
    if args.checkpoint:
        writable_file(args.checkpoint, "--checkpoint")
    progress = False if args.quiet else None
    # the file holds the collision log and the full series (memory then grows with the run)
    keep = {"keep_logs": True} if args.out and is_simulation(args.engine) else {}
    result = run(spec, seed=args.seed, progress=progress, checkpoint=args.checkpoint, **keep)
    if args.out:
        result.write_h5md(args.out)
        print(f"wrote {args.out}", file=sys.stderr)
    if args.json:
        print(result.to_json())
    else:
        summary = result.summary_dict()
        for key, value in summary.items():
            if key != "diagnostics":
                print(f"{key:>20}  {_fmt(value)}")
        for key, value in summary["diagnostics"].items():
            if not isinstance(value, (list, dict)):
                print(f"{key:>20}  {_fmt(value)}")
    if result.diagnostics.get("interrupted"):
        print(f"granratchet: interrupted: partial result over t = {result.summary['duration']:.6g}",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    return 0


def cmd_check(args) -> int:
    """``granratchet check``: the resolved spec, the body and the predicted time scales."""
    from .geometry import Body
    from .timescales import stationary_gas_temperature, timescales

    spec = load_spec(args.spec)
    print(f"# spec_hash = {spec.spec_hash}")
    print(spec.to_toml())
    T_g = stationary_gas_temperature(spec)
    if spec.object is not None:
        body = Body.from_spec(spec)
        print(f"# object: {body.n_vertices} vertices, C~ = {body.perimeter:.6g}, r_e = {body.r_e:.6g}, "
              f"eps^2 = {spec.mass_ratio:.6g}")
        for theta, w, a in zip(body.face_theta, body.face_weight, body.face_alpha):
            print(f"#   face theta = {math.degrees(theta):8.3f} deg  weight L/C~ = {w:.6g}  alpha = {a:g}")
        print(f"#   arcs: density r_e/C~ = {body.arc_density:.6g} per rad")
    if T_g is None:
        print("# predicted time scales: none (inelastic gas without bath has no stationary state)")
        return 0
    ts = timescales(spec, T_g=T_g)
    print(f"# predicted time scales at the stationary gas temperature T_g = {T_g:.6g} "
          f"(dilute kinetic balance, no object; T_r = T_g assumed):")
    for key in ("tau_dd", "tau_b", "tau_rd0", "tau_dr0", "regime"):
        print(f"#   {key:8s} = {_fmt(getattr(ts, key))}")
    return 0


def cmd_presets(args) -> int:
    """``granratchet presets [NAME]``: list the presets, or print one."""
    if args.name:
        print(preset_text(args.name), end="")
        return 0
    for name in preset_names():
        print(f"{name:10s} {preset_description(name)}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with the core commands and the plugged-in ones."""
    parser = _Parser(prog="granratchet", description="Cross-validation suite for granular Brownian ratchets.")
    parser.add_argument("--version", action="version", version=f"granratchet {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    p = sub.add_parser("run", help="run one engine on a spec")
    p.add_argument("spec", help="TOML file or preset name")
    p.add_argument("--engine", required=True, help=f"one of {', '.join(ENGINES)}")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object on stdout")
    p.add_argument("--out", help="write the result as an H5MD file (with the collision log and full series)")
    p.add_argument("--seed", type=int, help="override run.seed")
    p.add_argument("--checkpoint", help="checkpoint file (resumed if it exists)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(handler=cmd_run)
    p = sub.add_parser("check", help="validate a spec, print it resolved with predicted time scales")
    p.add_argument("spec", help="TOML file or preset name")
    p.set_defaults(handler=cmd_check)
    p = sub.add_parser("presets", help="list embedded presets, or print one")
    p.add_argument("name", nargs="?")
    p.set_defaults(handler=cmd_presets)
    for ep in entry_points(group="granratchet.commands"):
        ep.load()(sub)
    return parser


def _show_warning(message, category, filename, lineno, file=None, line=None):
    print(f"granratchet: warning: {message}", file=sys.stderr)


def main(argv=None) -> int:
    """Entry point of the console script; returns the exit status."""
    try:
        args = build_parser().parse_args(argv)
        if getattr(args, "seed", None) is not None and args.seed < 0:
            raise UsageError("--seed must be a non-negative integer")
        with warnings.catch_warnings():   # warnings a user needs, one line each, no source line
            warnings.showwarning = _show_warning
            return args.handler(args)
    except (SpecError, EngineNotAvailable, UsageError) as exc:
        print(f"granratchet: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # the reader of stdout left (e.g. `| head`): stop quietly
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())   # the interpreter's final flush must not fail again
        return EXIT_BROKEN_PIPE
    except OSError as exc:
        print(f"granratchet: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt as exc:  # includes driver.RunInterrupted
        print(f"granratchet: interrupted{': ' + str(exc) if str(exc) else ''}", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
