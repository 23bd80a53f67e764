"""The regime map: specs placed on a grid of log time-scale ratios, run by several engines.

A map file (TOML or dict)::

    name = "map"
    base = "triangle"                       # preset | spec TOML path | inline table
    engines = ["moments", "master", "dsmc"]
    replicas = 1
    base_seed = 1
    keep = "packing_fraction"               # what stays fixed: packing_fraction | box | tau_b
    T_r_over_T_g = 1.0                      # eta estimate used to place the points
    pairs = [["master", "dsmc"]]            # optional; default the pairs of validation.causes.PAIRS
    [disk_range]                            # optional: an engine runs only where N is in [lo, hi]
    edmd = [24, 400]
    [set]                                   # dotted overrides of the base (e.g. run.duration)
    [axes]                                  # exactly two of the three:
    log10_tau_b_over_tau_dd = [1.0, 2.0]
    log10_tau_dr0_over_tau_b = [-0.5, 0.5]
    # log10_tau_dd_over_tau_dr0 = [...]     (reaches regime (i))

Every grid point becomes a spec through `validation.regimes.spec_for_ratios`; the points run
through `validation.sweep.run_sweep` (same executors, seeds, storage and rerun rules), and the
map is drawn in the plane x = log10(tau_b/tau_dd), y = log10(tau_dr0/tau_b) with the paper's
boundaries: x = 0 (tau_b = tau_dd), y = 0 (tau_dr0 = tau_b, (ii)|(iii)) and x + y = 0
(tau_dr0 = tau_dd, (i)|(ii)).
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
from pathlib import Path

from granratchet_md.engines import is_simulation
from granratchet_md.spec import SpecError

from .compare import compare_records, default_pairs
from .figures import regime_map_figure
from .identity import physics_key
from .regimes import KEEP, RATIOS, predict, ratios, spec_for_ratios
from .runner import run_sweep
from .store import load_runs, write_json
from .sweep import Point, Sweep, apply_overrides, load_base, read_definition
from .tables import map_table, markdown, thresholds_text

MAP_KEYS = ("name", "base", "set", "axes", "engines", "replicas", "base_seed", "keep", "T_r_over_T_g", "pairs",
            "disk_range", "keep_logs")
MAP_FILE = "regime_map.json"


def load_map(source, *, engines=None) -> tuple:
    """(Sweep of the map's points, pairs) from a map TOML path or dict (module docstring)."""
    definition, base_dir, where = read_definition(source, "map")
    unknown = sorted(set(definition) - set(MAP_KEYS))
    if unknown:
        raise SpecError(where, f"unknown key(s) {unknown}; allowed: {list(MAP_KEYS)}")
    for key in ("base", "axes", "engines"):
        if key not in definition:
            raise SpecError(f"{where}.{key}", "missing")
    axes = definition["axes"]
    allowed = [f"log10_{r}" for r in RATIOS]
    if not isinstance(axes, dict) or len(axes) != 2 or not set(axes) <= set(allowed):
        raise SpecError(f"{where}.axes", f"must give exactly two of {allowed}")
    for name, values in axes.items():
        if not isinstance(values, list) or not values or not all(isinstance(v, (int, float)) for v in values):
            raise SpecError(f"{where}.axes.{name}", "must be a non-empty list of numbers")
    keep = definition.get("keep", "packing_fraction")
    if keep not in KEEP:
        raise SpecError(f"{where}.keep", f"must be one of {', '.join(KEEP)}")
    eta = definition.get("T_r_over_T_g", 1.0)
    base = apply_overrides(load_base(definition["base"], base_dir), definition.get("set", {}))
    names = list(axes)
    points = []
    for values in itertools.product(*(axes[n] for n in names)):
        label = dict(zip(names, (float(v) for v in values)))
        targets = {n[len("log10_"):]: 10.0 ** v for n, v in label.items()}
        try:
            spec = spec_for_ratios(base, keep=keep, T_r_over_T_g=eta, **targets)
        except SpecError as exc:
            raise SpecError(f"{where}.axes", f"point {label} cannot be built: {exc}") from None
        points.append(Point(label=label, spec=spec))
    # a map point is defined by its ratios: the sweep machinery only needs the resolved specs
    sweep_def = {k: v for k, v in definition.items() if k != "pairs"}
    engine_list = list(engines) if engines else definition["engines"]
    sweep = Sweep(name=str(definition.get("name", "regime_map")), points=tuple(points),
                  engines=tuple(engine_list), replicas=int(definition.get("replicas", 1)),
                  base_seed=int(definition.get("base_seed", 0)), definition=sweep_def,
                  keep_logs=bool(definition.get("keep_logs", False)))
    pairs = [tuple(p) for p in definition.get("pairs", [])] or default_pairs(engine_list)
    pairs = [p for p in pairs if p[0] in engine_list and p[1] in engine_list]
    ranges = definition.get("disk_range", {})
    if not isinstance(ranges, dict) or not all(isinstance(r, list) and len(r) == 2 and all(isinstance(v, int) for v in r)
                                               for r in ranges.values()):
        raise SpecError(f"{where}.disk_range", "must be a table of engine = [smallest N, largest N]")
    return sweep, pairs


def place(sweep: Sweep, eta: float = 1.0) -> list:
    """Predicted position, regime and size of every map point (before running)."""
    out = []
    for point in sweep.points:
        T_g = predict(point.spec).T_g
        ts = predict(point.spec, T_g=T_g, T_r=eta * T_g)
        r = ratios(ts)
        out.append({
            "spec_hash": point.key, "physics_key": physics_key(point.spec), "label": point.label,
            "x": math.log10(r["tau_b_over_tau_dd"]), "y": math.log10(r["tau_dr0_over_tau_b"]),
            "regime": ts.regime, "n_disks": point.spec.gas.n_disks, "box": list(point.spec.gas.box),
            "tau_b": ts.tau_b, "tau_dd": ts.tau_dd, "tau_dr0": ts.tau_dr0, "T_g": ts.T_g,
        })
    return out


def engine_sweeps(sweep: Sweep) -> list:
    """The sweeps of a map: every engine on every point, but an engine of ``disk_range`` only on
    the points whose N lies in its range (EDMD on a subset of a large map)."""
    limits = sweep.definition.get("disk_range", {})
    full = tuple(e for e in sweep.engines if e not in limits)
    out = [dataclasses.replace(sweep, engines=full)] if full else []
    for engine in (e for e in sweep.engines if e in limits):
        lo, hi = limits[engine]
        points = tuple(p for p in sweep.points if lo <= p.spec.gas.n_disks <= hi)
        if points:
            out.append(dataclasses.replace(sweep, points=points, engines=(engine,)))
    return out


def restrict(sweep: Sweep, pairs, engines) -> tuple:
    """A loaded map (:func:`load_map`) run by ``engines`` only (a subset of its own): the sweep and
    the pairs among them."""
    engines = tuple(e for e in sweep.engines if e in set(engines))
    return dataclasses.replace(sweep, engines=engines), [p for p in pairs if p[0] in engines and p[1] in engines]


def run_map(sweep: Sweep, pairs, out_dir, *, keep_logs: bool = False, **sweep_options):
    """Run (validation.runner.run_sweep options) and store a loaded regime map (:func:`load_map`:
    its sweep and pairs); returns the outcome (of all its sweeps together). ``keep_logs``: store
    the collision logs too."""
    sweep = dataclasses.replace(sweep, keep_logs=sweep.keep_logs or keep_logs)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    eta = sweep.definition.get("T_r_over_T_g", 1.0)
    write_json(out_dir / MAP_FILE, {"name": sweep.name, "pairs": [list(p) for p in pairs],
                                     "points": place(sweep, eta)})
    outcome = None
    for part in engine_sweeps(sweep):
        result = run_sweep(part, out_dir, **sweep_options)
        if outcome is None:
            outcome = result
        else:
            outcome.executed += result.executed
            outcome.skipped += result.skipped
            outcome.failed += result.failed
    write_outputs(out_dir)
    return outcome


def _measured(summary):
    """(x, y, regime) from the time scales an engine reports at its measured temperatures."""
    tau_dd, tau_b, tau_dr0 = (summary.get(k) for k in ("tau_dd", "tau_b", "tau_dr0"))
    if not (tau_dd and tau_b and tau_dr0) or not math.isfinite(tau_b):
        return None
    return [math.log10(tau_b / tau_dd), math.log10(tau_dr0 / tau_b), summary.get("regime")]


def map_data(out_dir, records=None) -> tuple:
    """(points, pairs, comparisons) of the regime map stored in `out_dir` (``records``: its
    stored runs when already loaded, :func:`validation.store.load_runs` of `out_dir`).

    Each point gains "measured": simulation engine -> [x, y, regime] at the temperatures the
    run measured (replica 0), to check the placement predicted before the run, and
    "recollision_fraction" (EDMD's, where it ran).
    """
    stored = json.loads((Path(out_dir) / MAP_FILE).read_text())
    if records is None:
        records, _, _ = load_runs(out_dir)
    comparisons = compare_records(records, [tuple(p) for p in stored["pairs"]])
    points = stored["points"]
    for p in points:
        mine = [r for r in records if r.physics_key == p["physics_key"] and r.replica == 0]
        p["measured"] = {r.engine: m for r in mine
                         if is_simulation(r.engine) and (m := _measured(r.summary)) is not None}
        edmd = [r.summary.get("recollision_fraction") for r in mine if r.engine == "edmd"]
        p["recollision_fraction"] = edmd[0] if edmd else None
    return points, [tuple(p) for p in stored["pairs"]], comparisons


def find_maps(root) -> list:
    """Directories under `root` holding a regime map."""
    return sorted(p.parent for p in Path(root).rglob(MAP_FILE))


def write_outputs(out_dir) -> tuple:
    """DIR/regime_map.png, DIR/regime_map.md and the results in DIR/regime_map.json (contract:
    per point ``ratios`` (the three log10 ratios), ``regime`` and per engine pair ``pass`` and
    ``relative``)."""
    out_dir = Path(out_dir)
    points, pairs, comparisons = map_data(out_dir)
    png = regime_map_figure(points, pairs, comparisons, out_dir / "regime_map.png")
    md = out_dir / "regime_map.md"
    md.write_text(markdown(map_table(points, pairs, comparisons)) + "\n" + thresholds_text() + "\n")
    verdict = {(c.point, c.pair): c for c in comparisons}
    for p in points:
        p["ratios"] = {"log10_tau_b_over_tau_dd": p["x"], "log10_tau_dr0_over_tau_b": p["y"],
                       "log10_tau_dd_over_tau_dr0": -(p["x"] + p["y"])}
        p["pairs"] = {}
        for a, b in pairs:
            c = verdict.get((p["physics_key"], f"{a} vs {b}"))
            if c is not None and c.worst is not None:
                p["pairs"][f"{a} vs {b}"] = {"pass": c.passed, "relative": c.worst.relative,
                                             "observable": c.worst.observable, "z": c.worst.z, "verdict": c.verdict,
                                             "causes": dict(c.causes)}
    stored = json.loads((out_dir / MAP_FILE).read_text())
    write_json(out_dir / MAP_FILE, {**stored, "points": points})
    return png, md


