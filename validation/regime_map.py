"""The regime map: specs placed on a grid of log time-scale ratios, run by several engines.

A map file (TOML or dict)::

    name = "map"
    base = "triangle"                       # preset | spec TOML path | inline table
    engines = ["moments", "master", "dsmc"]
    replicas = 1
    base_seed = 1
    keep = "packing_fraction"               # what stays fixed: packing_fraction | box | tau_b
    T_r_over_T_g = 1.0                      # eta estimate used to place the points
    pairs = [["master", "dsmc"]]            # optional; default every pair of the engines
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

import itertools
import json
import math
from pathlib import Path

from granratchet_md.engines import is_simulation
from granratchet_md.spec import SpecError

from .compare import compare_records, engine_pairs, thresholds_text
from .regimes import KEEP, RATIOS, predict, ratios, spec_for_ratios
from .runner import run_sweep
from .store import load_runs, write_json
from .sweep import Point, Sweep, apply_overrides, load_base, physics_key, read_definition

MAP_KEYS = ("name", "base", "set", "axes", "engines", "replicas", "base_seed", "keep", "T_r_over_T_g", "pairs")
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
                  base_seed=int(definition.get("base_seed", 0)), definition=sweep_def)
    pairs = [tuple(p) for p in definition.get("pairs", [])] or engine_pairs(engine_list)
    pairs = [p for p in pairs if p[0] in engine_list and p[1] in engine_list]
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


def run_map(source, out_dir, *, engines=None, **sweep_options):
    """Build, run (validation.sweep.run_sweep options) and store a regime map; returns the outcome."""
    sweep, pairs = load_map(source, engines=engines)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    eta = sweep.definition.get("T_r_over_T_g", 1.0)
    write_json(out_dir / MAP_FILE, {"name": sweep.name, "pairs": [list(p) for p in pairs],
                                     "points": place(sweep, eta)})
    outcome = run_sweep(sweep, out_dir, **sweep_options)
    write_outputs(out_dir)
    return outcome


def _measured(summary):
    """(x, y, regime) from the time scales an engine reports at its measured temperatures."""
    tau_dd, tau_b, tau_dr0 = (summary.get(k) for k in ("tau_dd", "tau_b", "tau_dr0"))
    if not (tau_dd and tau_b and tau_dr0) or not math.isfinite(tau_b):
        return None
    return [math.log10(tau_b / tau_dd), math.log10(tau_dr0 / tau_b), summary.get("regime")]


def map_data(out_dir) -> tuple:
    """(points, pairs, comparisons) of the regime map stored in `out_dir`.

    Each point gains "measured": simulation engine -> [x, y, regime] at the temperatures the
    run measured (replica 0), to check the placement predicted before the run.
    """
    stored = json.loads((Path(out_dir) / MAP_FILE).read_text())
    records, _, _ = load_runs(out_dir)
    comparisons = compare_records(records, [tuple(p) for p in stored["pairs"]])
    points = stored["points"]
    for p in points:
        p["measured"] = {r.engine: m for r in records
                         if r.physics_key == p["physics_key"] and r.replica == 0 and is_simulation(r.engine)
                         and (m := _measured(r.summary)) is not None}
    return points, [tuple(p) for p in stored["pairs"]], comparisons


def find_maps(root) -> list:
    """Directories under `root` holding a regime map."""
    return sorted(p.parent for p in Path(root).rglob(MAP_FILE))


def plot_map(points, pairs, comparisons, path) -> Path:
    """PNG: one panel per engine pair, regime boundaries drawn, points coloured by the verdict."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    verdict = {(c.point, c.pair): c for c in comparisons}
    n = max(1, len(pairs))
    cols = min(n, 3)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.8 * rows), squeeze=False)
    xs = [p["x"] for p in points] or [0.0]
    ys = [p["y"] for p in points] or [0.0]
    pad = 0.5
    xlim = (min(min(xs), 0.0) - pad, max(xs) + pad)
    ylim = (min(min(ys), -max(xs)) - pad, max(max(ys), 0.0) + pad)
    for ax, pair in zip(axes.flat, pairs or [("", "")]):
        name = f"{pair[0]} vs {pair[1]}"
        ax.axvline(0.0, color="k", lw=1)
        ax.plot([0.0, xlim[1]], [0.0, 0.0], color="k", lw=1)
        ax.plot([0.0, xlim[1]], [0.0, -xlim[1]], color="k", lw=1)
        ax.text(xlim[1] - 0.1, ylim[1] - 0.1, "(iii)", ha="right", va="top")
        ax.text(xlim[1] - 0.1, -0.1, "(ii)", ha="right", va="top")
        ax.text(0.1, ylim[0] + 0.1, "(i)", ha="left", va="bottom")
        ax.text(xlim[0] + 0.1, ylim[1] - 0.1, "tau_b < tau_dd", ha="left", va="top", fontsize=8)
        for p in points:
            c = verdict.get((p["physics_key"], name))
            colour = "0.6" if c is None or not c.rows else ("tab:green" if c.passed else "tab:red")
            ax.scatter(p["x"], p["y"], s=70, color=colour, edgecolor="k", zorder=3)
            for engine in pair:
                if engine in p.get("measured", {}):
                    mx, my, _ = p["measured"][engine]
                    ax.scatter(mx, my, s=18, marker="x", color="k", zorder=4)
            if c is not None and c.worst is not None:
                ax.annotate(f"{c.worst.z:+.1f}", (p["x"], p["y"]), textcoords="offset points",
                            xytext=(6, 4), fontsize=7)
        ax.set_xlim(*xlim)
        ax.set_ylim(*ylim)
        ax.set_xlabel("log10(tau_b / tau_dd)")
        ax.set_ylabel("log10(tau_dr0 / tau_b)")
        ax.set_title(name.replace(" vs ", "\nvs "), fontsize=9)
    for ax in list(axes.flat)[len(pairs or [1]):]:
        ax.set_visible(False)
    fig.suptitle("Regime map: green pass, red fail, grey not run; label = worst z\n"
                 "circles at the predicted ratios (T_r = T_g estimate), x at those measured by the simulations",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def map_table(points, pairs, comparisons) -> list:
    """Rows (dicts) of the map table: position, regime, size and the verdict of every pair."""
    verdict = {(c.point, c.pair): c for c in comparisons}
    rows = []
    for p in points:
        row = {"log10 tau_b/tau_dd": p["x"], "log10 tau_dr0/tau_b": p["y"], "regime": p["regime"],
               "measured (x, y, regime)": "; ".join(f"{e} {m[0]:.2f}, {m[1]:.2f}, {m[2]}"
                                                    for e, m in p.get("measured", {}).items()) or "-",
               "N": p["n_disks"], "tau_b": p["tau_b"]}
        for a, b in pairs:
            c = verdict.get((p["physics_key"], f"{a} vs {b}"))
            if c is None or c.worst is None:
                row[f"{a} vs {b}"] = "not run"
            else:
                row[f"{a} vs {b}"] = (f"{'PASS' if c.passed else 'FAIL'} ({c.worst.observable} "
                                      f"z={c.worst.z:+.1f}, {c.worst.relative:+.1%})")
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
    """DIR/regime_map.png and DIR/regime_map.md from the stored map and runs."""
    out_dir = Path(out_dir)
    points, pairs, comparisons = map_data(out_dir)
    png = plot_map(points, pairs, comparisons, out_dir / "regime_map.png")
    md = out_dir / "regime_map.md"
    md.write_text(markdown(map_table(points, pairs, comparisons)) + "\n" + thresholds_text() + "\n")
    return png, md
