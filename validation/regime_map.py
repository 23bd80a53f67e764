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

import numpy as np

from granratchet_md.engines import is_simulation
from granratchet_md.spec import SpecError

from .causes import AGREES, DIFFERS, classify, format_causes
from .compare import compare_records, default_pairs, thresholds_text
from .figures import save_figure
from .identity import physics_key
from .regimes import KEEP, RATIOS, predict, ratios, spec_for_ratios
from .runner import run_sweep
from .store import load_runs, write_json
from .sweep import Point, Sweep, apply_overrides, load_base, read_definition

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


def run_map(source, out_dir, *, engines=None, keep_logs: bool = False, **sweep_options):
    """Build, run (validation.runner.run_sweep options) and store a regime map; returns the outcome
    (of all its sweeps together). ``keep_logs``: store the collision logs too."""
    sweep, pairs = load_map(source, engines=engines)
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


_MARKERS = {AGREES: ("o", "agrees"), DIFFERS: ("X", "differs")}


def _boundaries(ax, xlim, ylim):
    """The paper's regime boundaries in the (x, y) plane, and the regime names inside the axes."""
    ax.axvline(0.0, color="k", lw=1)
    ax.plot([0.0, xlim[1]], [0.0, 0.0], color="k", lw=1)
    ax.plot([0.0, xlim[1]], [0.0, -xlim[1]], color="k", lw=1)
    for text, xy in (("(iii)", (0.97, 0.97)), ("(ii)", (0.97, 0.5)), ("(i)", (0.97, 0.03))):
        ax.text(*xy, text, transform=ax.transAxes, ha="right", va="center", fontsize=9)
    ax.text(0.02, 0.97, "tau_b < tau_dd", transform=ax.transAxes, ha="left", va="top", fontsize=7)


def _field(ax, x, y, values, cmap, vmin, vmax):
    """A coloured field of ``values`` over the points (triangulated), or nothing if too few."""
    import matplotlib.tri as mtri

    keep = np.isfinite(values)
    if keep.sum() >= 3:
        try:
            tri = mtri.Triangulation(x[keep], y[keep])
            return ax.tripcolor(tri, values[keep], shading="gouraud", cmap=cmap, vmin=vmin, vmax=vmax)
        except (ValueError, RuntimeError):   # collinear points
            pass
    return ax.scatter(x[keep], y[keep], c=values[keep], cmap=cmap, vmin=vmin, vmax=vmax, s=220, marker="s")


def plot_map(points, pairs, comparisons, path) -> Path:
    """PNG: per engine pair a coloured field of the relative deviation (the worst observable's
    (a - b)/scale) with the verdict of each point as its marker, the regime boundaries and the
    measured positions; a last panel shows EDMD's recollision fraction."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    verdict = {(c.point, c.pair): c for c in comparisons}
    panels = list(pairs) + [("recollisions", "")]
    cols = min(len(panels), 3)
    rows = math.ceil(len(panels) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols, 4.0 * rows), squeeze=False)
    x = np.array([p["x"] for p in points] or [0.0])
    y = np.array([p["y"] for p in points] or [0.0])
    xlim = (min(x.min(), 0.0) - 0.4, x.max() + 0.4)
    ylim = (min(y.min(), -x.max()) - 0.4, max(y.max(), 0.0) + 0.4)
    for ax, pair in zip(axes.flat, panels):
        _boundaries(ax, xlim, ylim)
        if pair[0] == "recollisions":
            values = np.array([np.nan if p.get("recollision_fraction") is None else p["recollision_fraction"]
                               for p in points])
            mappable = _field(ax, x, y, values, "viridis", 0.0, max(np.nanmax(values) if np.isfinite(values).any()
                                                                     else 0.1, 1e-3))
            fig.colorbar(mappable, ax=ax, label="EDMD recollision fraction")
            ax.scatter(x, y, s=10, color="k", zorder=4)
            ax.set_title("EDMD: object collisions whose disk hit the object last", fontsize=9)
        else:
            name = f"{pair[0]} vs {pair[1]}"
            cs = [verdict.get((p["physics_key"], name)) for p in points]
            rel = np.array([np.nan if c is None or c.worst is None else c.worst.relative for c in cs])
            mappable = _field(ax, x, y, np.clip(rel, -0.3, 0.3), "RdBu_r", -0.3, 0.3)
            fig.colorbar(mappable, ax=ax, label="relative deviation (a - b)/scale, clipped at 30 %")
            for xi, yi, c in zip(x, y, cs):
                if c is None or c.worst is None:
                    ax.scatter(xi, yi, s=12, color="0.6", zorder=3)
                    continue
                v, _ = classify(c)
                marker, _ = _MARKERS[v]
                ax.scatter(xi, yi, s=60, marker=marker, facecolor="white", edgecolor="k", zorder=4)
            ax.set_title(name, fontsize=9)
        for p in points:   # measured positions, on top
            for mx, my, _ in p.get("measured", {}).values():
                ax.scatter(mx, my, s=25, marker="+", color="k", zorder=5, linewidths=0.8)
        ax.set_xlim(*xlim)
        ax.set_ylim(*ylim)
        ax.set_xlabel("log10(tau_b / tau_dd)")
        ax.set_ylabel("log10(tau_dr0 / tau_b)")
    for ax in list(axes.flat)[len(panels):]:
        ax.set_visible(False)
    handles = [plt.Line2D([], [], marker=m, ls="", mfc="white", mec="k", label=label) for m, label in _MARKERS.values()]
    handles.append(plt.Line2D([], [], marker="+", ls="", color="k", label="position measured by a simulation"))
    fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=8, frameon=False)
    return save_figure(fig, path, "Regime map: circles (agrees) and crosses (differs) at the predicted ratios "
                       "(T_r = T_g estimate)", bottom=0.05, top=0.96, fontsize=10)


def map_table(points, pairs, comparisons) -> list:
    """Rows (dicts) of the map table: position, regime, size and the verdict of every pair."""
    verdict = {(c.point, c.pair): c for c in comparisons}
    rows = []
    for p in points:
        row = {"log10 tau_b/tau_dd": p["x"], "log10 tau_dr0/tau_b": p["y"], "regime": p["regime"],
               "measured (x, y, regime)": "; ".join(f"{e} {m[0]:.2f}, {m[1]:.2f}, {m[2]}"
                                                    for e, m in p.get("measured", {}).items()) or "-",
               "N": p["n_disks"], "tau_b": p["tau_b"],
               "EDMD recollisions": "-" if p.get("recollision_fraction") is None else f"{p['recollision_fraction']:.3f}"}
        for a, b in pairs:
            c = verdict.get((p["physics_key"], f"{a} vs {b}"))
            if c is None or c.worst is None:
                row[f"{a} vs {b}"] = "not run"
                continue
            v, causes = classify(c)
            text = f"{v} ({c.worst.observable} z={c.worst.z:+.1f}, {c.worst.relative:+.1%})"
            row[f"{a} vs {b}"] = text if v == AGREES else f"{text}; {format_causes(causes, 2)}"
        rows.append(row)
    return rows


def markdown(rows) -> str:
    """A list of dict rows as a Markdown table."""
    if not rows:
        return "(no points)\n"
    keys = list(rows[0])
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    for row in rows:
        cells = [f"{v:.3g}" if isinstance(v, float) else str(v) for v in row.values()]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_outputs(out_dir) -> tuple:
    """DIR/regime_map.png, DIR/regime_map.md and the results in DIR/regime_map.json (contract:
    per point ``ratios`` (the three log10 ratios), ``regime`` and per engine pair ``pass`` and
    ``relative``)."""
    out_dir = Path(out_dir)
    points, pairs, comparisons = map_data(out_dir)
    png = plot_map(points, pairs, comparisons, out_dir / "regime_map.png")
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
                v, causes = classify(c)
                p["pairs"][f"{a} vs {b}"] = {"pass": c.passed, "relative": c.worst.relative,
                                             "observable": c.worst.observable, "z": c.worst.z, "verdict": v,
                                             "causes": dict(causes)}
    stored = json.loads((out_dir / MAP_FILE).read_text())
    write_json(out_dir / MAP_FILE, {**stored, "points": points})
    return png, md


def plot_ladder_map(points, path) -> Path | None:
    """PNG: the ladder on the regime map(s), one panel per step (a rung and the rung below it
    that ran) and mass ratio (one row each, a map per mass ratio): at each map point a green
    circle where the step lies within 3 errors in every ladder observable, a red cross where it
    does not (:mod:`validation.ladder`), with the regime boundaries. None when no ladder point
    lies on a map."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .ladder import RUNGS

    # the three log10 ratios add up to 0: any two of them place a point
    names = ("log10_tau_b_over_tau_dd", "log10_tau_dd_over_tau_dr0", "log10_tau_dr0_over_tau_b")
    steps = {}                                     # (mass ratio, below, engine) -> [(x, y, within)]
    for p in points:
        given = {k: p["label"][k] for k in names if k in p["label"]}
        if len(given) < 2:
            continue
        third = -sum(given.values())
        x = given.get(names[0], third)
        y = given.get(names[2], third)             # log10(tau_dr0/tau_b)
        verdicts = {}
        for rungs in p["observables"].values():
            for r in rungs:
                if r["step"] is not None:
                    key = (p["spec"]["mass_ratio"], r["below"], r["engine"])
                    verdicts[key] = verdicts.get(key, True) and bool(r["within"])
        for key, within in verdicts.items():
            steps.setdefault(key, []).append((x, y, within))
    if not steps:
        return None
    ratios = sorted({k[0] for k in steps}, reverse=True)
    columns = sorted({k[1:] for k in steps}, key=lambda k: (RUNGS.index(k[1]), RUNGS.index(k[0])))
    fig, axes = plt.subplots(len(ratios), len(columns), figsize=(4.0 * len(columns), 3.6 * len(ratios)),
                             squeeze=False)
    xs = [x for found in steps.values() for x, _, _ in found]
    ys = [y for found in steps.values() for _, y, _ in found]
    xlim = (min(min(xs), 0.0) - 0.4, max(xs) + 0.4)
    ylim = (min(min(ys), -max(xs)) - 0.4, max(max(ys), 0.0) + 0.4)
    for row, ratio in zip(axes, ratios):
        for ax, (below, engine) in zip(row, columns):
            found = steps.get((ratio, below, engine))
            if not found:
                ax.set_visible(False)
                continue
            _boundaries(ax, xlim, ylim)
            for x, y, within in found:
                ax.plot([x], [y], "o" if within else "X", color="tab:green" if within else "tab:red", ms=8)
            beyond = sum(not w for _, _, w in found)
            ax.set_title(f"eps^2 = {ratio:g}: {below} -> {engine}\nbeyond 3 errors at {beyond} of {len(found)}",
                         fontsize=8)
            ax.set_xlim(*xlim)
            ax.set_ylim(*ylim)
            ax.set_xlabel("log10(tau_b / tau_dd)", fontsize=8)
            ax.set_ylabel("log10(tau_dr0 / tau_b)", fontsize=8)
    return save_figure(fig, path, "Where each step of the ladder holds: green, within 3 errors in eta_gas, "
                       "<V>_gas and the collision rate; red, not", dpi=100)
