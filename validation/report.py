"""The validation report: one static HTML page with PNG figures that a browser opens offline.

``build_report(DIR, REPORT)`` reads every sweep and regime map stored under DIR and writes
REPORT/index.html: findings read off the ladder of descriptions first, then the paper's Figs. 2-4,
the ladder (its figures, its table and REPORT/ladder.json),
the regime map(s), the pass/fail table per
engine pair with the worst deviations named, the failed runs, and the provenance (specs,
seeds, versions, run times). Figures are files next to the page, referenced relatively.
"""

from __future__ import annotations

import html
import math
import json
import time
from pathlib import Path

from granratchet_md.engines import available_engines, display_rank, is_simulation

from . import figures, ladder
from .analysis import analyse
from .causes import AGREES, format_causes
from .compare import format_label, pair_summary
from .tables import estimate_text, format_table, map_table, thresholds_text
from .identity import size_free_key

STYLE = """
body { font-family: sans-serif; max-width: 72em; margin: 1em auto; padding: 0 1em; }
table { border-collapse: collapse; font-size: 0.85em; margin: 0.5em 0; display: block; overflow-x: auto; max-width: 100%; }
td, th { border: 1px solid #bbb; padding: 2px 6px; text-align: left; }
.pass { background: #d8f0d8; } .fail { background: #f6d0d0; }
img { max-width: 100%; border: 1px solid #ddd; }
pre { background: #f4f4f4; padding: 0.5em; overflow-x: auto; font-size: 0.8em; }
"""


def _e(x) -> str:
    return html.escape(str(x))


def _num(x) -> str:
    if isinstance(x, float):
        return f"{x:.4g}"
    return _e(x)


def _table(header, rows, classes=None) -> str:
    out = ["<table><tr>" + "".join(f"<th>{_e(h)}</th>" for h in header) + "</tr>"]
    for i, row in enumerate(rows):
        cls = f' class="{classes[i]}"' if classes and classes[i] else ""
        out.append(f"<tr{cls}>" + "".join(f"<td>{_num(c)}</td>" for c in row) + "</tr>")
    out.append("</table>")
    return "\n".join(out)


def _figure(name, path, caption) -> str:
    return (f'<figure id="{_e(Path(path).stem)}"><img src="{_e(Path(path).name)}" alt="{_e(name)}">'
            f"<figcaption><b>{_e(name)}.</b> {_e(caption)}</figcaption></figure>")


def verdict_section(comparisons) -> str:
    """Per engine pair: the assumption it tests, the points that agree and differ and the worst
    deviation; then every point that differs, with the measured sizes of its pair's causes
    (green: every point agrees, red: not)."""
    rows, classes = [], []
    for p in pair_summary(comparisons):
        cells = [p.pair, p.assumption, p.points, p.agrees, p.differs]
        w, c = p.worst_row, p.worst
        if w is None:
            rows.append(cells + ["no common observable", "", "", "", ""])
        else:
            rows.append(cells + [w.observable, format_label(c.label),
                                 f"{estimate_text(w.a, c.engine_a)} vs {estimate_text(w.b, c.engine_b)}",
                                 f"{w.z:+.2f}", f"{w.relative:+.2%}"])
        classes.append(p.status)
    if not rows:
        return "<p>No spec was run by two engines: nothing to compare.</p>"
    table = _table(["engine pair", "tests the assumption", "points", "agrees", "differs",
                    "worst observable", "at point", "a vs b", "z", "relative"], rows, classes)
    differing = []
    for c in comparisons:
        if c.verdict == AGREES or c.worst is None:
            continue
        w = c.worst
        differing.append([c.pair, format_label(c.label), c.verdict, w.observable,
                          f"{estimate_text(w.a, c.engine_a)} vs {estimate_text(w.b, c.engine_b)}",
                          f"{w.z:+.2f}", f"{w.relative:+.2%}", format_causes(c.causes)])
    details = [[c.pair, format_label(c.label), r.observable, estimate_text(r.a, c.engine_a),
                estimate_text(r.b, c.engine_b), f"{r.z:+.2f}", f"{r.relative:+.2%}", "pass" if r.passed else "FAIL"]
               for c in comparisons for r in c.rows]
    return (table + f"<p>{_e(thresholds_text())}</p>"
            + ("<h3>Points that differ, with the measured sizes of their pair's causes</h3>"
               + _table(["pair", "point", "verdict", "worst observable", "a vs b", "z", "relative",
                         "causes' sizes there (largest first)"], differing, ["fail"] * len(differing))
               if differing else "")
            + "<details><summary>every comparison, every observable</summary>"
            + _table(["pair", "point", "observable", "a", "b", "z", "relative", ""], details)
            + "</details>")


COM_NOTE = ("Disk-disk collisions conserve momentum, so the bath alone sets the gas's mean velocity "
            "<v_x>(t): Var(<v_x>) = T_b/(N m) in a bath-driven gas. The theory takes the gas at rest; "
            "an object slower than <v_x>(t) follows it, which adds up to M Var(<v_x>) to its lab-frame T_r.")


def centre_of_mass_section(records) -> str:
    """Finite-N diagnostic: the gas centre-of-mass velocity noise a heavy object follows (COM_NOTE)."""
    rows = []
    for r in records:
        if not is_simulation(r.engine) or r.object_mass is None:
            continue
        result = r.load_result()
        var = result.diagnostics.get("mean_vx_variance")
        if var is None or r.summary.get("T_r") is None:
            continue
        n, m = result.spec.gas.n_disks, result.spec.gas.mass
        rows.append([r.sweep, format_label(r.label), r.engine, n, f"{r.object_mass:.4g}", f"{r.summary['T_r']:.4g}",
                     f"{n * m * var / result.spec.bath.temperature:.3g}", f"{r.object_mass * var:.3g}",
                     f"{r.object_mass * var / r.summary['T_r']:.2f}"])
    if not rows:
        return ""
    return ("<h2>Finite-N diagnostic: gas centre-of-mass motion</h2><p>"
            + _e(COM_NOTE) + "</p>" + _table(["sweep", "point", "engine", "N", "M", "T_r", "N m Var(<v_x>) / T_b",
                               "M Var(<v_x>)", "M Var(<v_x>) / T_r"], rows))


def provenance_section(records, errors, manifests) -> str:
    """Specs, grids, seeds, versions and run times of every sweep."""
    parts = []
    for m in manifests:
        runs = [r for r in records if r.sweep == m["name"]]
        total = sum(r.wall_seconds for r in runs)
        parts.append(f"<h3>sweep {_e(m['name'])} ({_e(m['path'])})</h3>")
        parts.append(f"<p>engines {_e(', '.join(m['engines']))}; replicas {m['replicas']}; base_seed "
                     f"{m['base_seed']}; {len(m['points'])} points; {len(runs)} runs finished, "
                     f"total run time {total:.1f} s.</p>")
        parts.append("<p>versions: " + _e(", ".join(f"{k} {v}" for k, v in m["versions"].items())) + "</p>")
        parts.append("<details><summary>sweep definition</summary><pre>"
                     + _e(json.dumps(m["definition"], indent=1, default=str)) + "</pre></details>")
        rows = [[r.spec_hash[:12], format_label(r.label), r.engine, r.replica, r.seed, f"{r.wall_seconds:.2f}"]
                for r in runs]
        parts.append("<details><summary>runs: seeds and run times</summary>"
                     + _table(["spec_hash", "point", "engine", "replica", "seed", "wall s"], rows)
                     + "</details>")
        specs = "".join(f"<h4>{_e(p['spec_hash'][:12])}: {_e(format_label(p['label']))}</h4><pre>"
                        + _e(json.dumps(p["spec"], indent=1)) + "</pre>" for p in m["points"])
        parts.append(f"<details><summary>resolved specs</summary>{specs}</details>")
    if errors:
        rows = [[e["sweep"], e["spec_hash"][:12], format_label(e["label"]), e["engine"], e["replica"], e["error"]]
                for e in errors]
        parts.insert(0, "<h3>failed runs</h3>" + _table(["sweep", "spec_hash", "point", "engine", "replica",
                                                         "error"], rows))
    return "\n".join(parts)


def _value(summary, key, digits=4):
    v, e = summary.get(key), summary.get(f"{key}_err")
    if v is None:
        return "-"
    return f"{v:.{digits}g} ± {e:.2g}" if e is not None else f"{v:.{digits}g}"


def points_markdown(records, comparisons) -> str:
    """Every simulated point of the Figs. 2-4 sweeps (and of their N -> infinity sweeps) as a
    Markdown table: per engine and N its gas-frame and lab <V>/sqrt(T_r/M) and eta with errors,
    the window and whether the target error was met, the theory's values (master, moments) and
    the verdict of the engine against master with the measured causes; each N -> infinity
    limit (N = inf) with its verdict against master."""
    by_point = {}
    for r in records:
        if "object.restitution_right" in r.label:
            by_point.setdefault(r.physics_key, {}).setdefault(r.engine, r)
    verdicts = {(c.point, c.engine_a, c.engine_b): c for c in comparisons}
    head = ["eps^2", "alpha_2", "engine", "N", "<V>/V_th gas", "<V>/V_th lab", "eta gas", "eta lab", "window",
            "target", "master <V>/V_th", "master eta", "moments eta", "vs master: verdict (causes)"]
    limits = {(c.point, c.engine_b): c for c in comparisons if c.engine_b.endswith(" N->inf")}
    theory_at = {}   # the theory of a system at any N (it does not depend on N)
    for engines in by_point.values():
        r = next(iter(engines.values()))
        theory_at.setdefault(size_free_key(r.spec), {}).update(
            {e: engines[e].summary for e in ("master", "moments") if e in engines})
    rows = []

    def verdict_of(c):
        if c is None:
            return "-"
        return c.verdict if c.verdict == AGREES else f"{c.verdict} ({format_causes(c.causes, 2)})"

    def theory_cells(spec):
        theory = theory_at.get(size_free_key(spec), {})
        return [_ratio(theory["master"], "", spec.object.mass) if "master" in theory else "-",
                _value(theory["master"], "eta") if "master" in theory else "-",
                _value(theory["moments"], "eta") if "moments" in theory else "-"]

    for point, engines in by_point.items():
        for engine, r in engines.items():
            if not is_simulation(engine):
                continue
            s, spec = r.summary, r.spec
            c = verdicts.get((point, "master", engine)) or verdicts.get((point, engine, "master"))
            target = {True: "met", False: "not met", None: "-"}[s.get("target_reached")]
            rows.append([f"{spec.mass_ratio:g}", f"{spec.object.restitution_right:g}", engine, str(spec.gas.n_disks),
                         _ratio(s, "_gas", spec.object.mass), _ratio(s, "", spec.object.mass), _value(s, "eta_gas"),
                         _value(s, "eta"), f"{s['duration']:.3g}", target, *theory_cells(spec), verdict_of(c)])
    for (point, engine), c in limits.items():
        spec, s = next(r for r in records if r.physics_key == point).spec, c.context["b"][0]
        rows.append([f"{spec.mass_ratio:g}", f"{spec.object.restitution_right:g}", engine, "inf",
                     _ratio(s, "_gas", spec.object.mass), "-", _value(s, "eta_gas"), "-", "-", "-",
                     *theory_cells(spec), verdict_of(c)])
    rows.sort(key=lambda row: (-float(row[0]), float(row[1]), display_rank(row[2]), -float(row[3])))
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def _ratio(s: dict, frame: str, M: float) -> str:
    """<V>/sqrt(T_r/M) of a summary in a frame ("" lab, "_gas"), "-" where it lacks them."""
    V, T = s.get("mean_V" + frame), s.get("T_r" + frame)
    return "-" if V is None or not T else f"{V / math.sqrt(T / M):+.4f}"


def ladder_section(points) -> str:
    """The ladders as one table: per point and observable, each rung's value and its step to the
    rung below (steps beyond 3 errors in bold)."""
    if not points:
        return "<p>No point was run by two rungs of the ladder.</p>"
    present = [e for e in ladder.ORDER if any(r["engine"] == e for p in points for rs in p["observables"].values()
                                               for r in rs)]
    rows = []
    for p in points:
        for obs, rungs in p["observables"].items():
            by = {r["engine"]: r for r in rungs}
            cells = [format_label(p["label"]) + (", N -> infinity" if p.get("limit") else ""), p["regime"] or "-", obs]
            for e in present:
                r = by.get(e)
                if r is None:
                    cells.append("")
                    continue
                text = f"{r['value']:.4g} ± {r['error']:.2g}"
                if r["step"] is not None:
                    step = f"{r['step']:+.3g} ± {r['step_error']:.2g}"
                    text += f"; step {step}" if r["within"] else f"; step <b>{step}</b>"
                cells.append(text)
            rows.append(cells)
    head = "".join(f"<th>{_e(h)}</th>" for h in ["point", "regime", "observable"] + present)
    body = "\n".join("<tr>" + "".join(f"<td>{c}</td>" for c in row) + "</tr>" for row in rows)
    intro = ("<p>Each rung adds one ingredient to the rung on its left: "
             + "; ".join(f"<b>{_e(e)}</b>: {_e(ladder.INGREDIENTS[e])}" for e in present)
             + ". A step is the rung's value minus the value of the rung below it that was run, with the two "
               "errors combined; bold: beyond 3 errors. <V>_gas in units of sqrt(T_r/M) of the lowest rung. "
               "The numbers: <a href='ladder.json'>ladder.json</a>.</p>")
    return intro + f"<table><tr>{head}</tr>\n{body}</table>"


#: the report's figures: file name -> (title, caption); ``regime_map_<i>.png`` per map follows
CAPTIONS = {
    "fig2_W.png": ("Fig. 2", "W(V|V') sections: theory lines, simulation symbols; left column as a "
                   "function of V' (alpha_2 = 0.9), right column as a function of V (alpha_2 = 0.3). "
                   "Every engine bins on one velocity lattice (bins centred on the multiples of h = "
                   "sqrt(T_b/M) min(0.15, 0.5 eps/(1 + eps^2)), a quarter of a collision's kick for heavy "
                   "objects), so each section is the bin centred on V = 0 (or V' = 0) for all of them; "
                   "simulation symbols pool replicas, the master line is its cell rates on the same "
                   "bins. No V_th is used."),
    "fig3_mean_V.png": ("Fig. 3", "<V>/V_th vs alpha_2 for each eps^2, V_th = sqrt(T_r/M) as in the "
                        "paper's Fig. 3 caption (the text defines V_th = sqrt(2 T_r/M), which gives values "
                        "smaller by sqrt(2)); theory lines, simulation symbols with one standard error."),
    "fig3_mean_V_text.png": ("Fig. 3 (text V_th)", "the same with V_th = sqrt(2 T_r/M), the paper's text definition."),
    "fig4_eta.png": ("Fig. 4", "eta = T_r/T_g vs alpha_2 for each eps^2; no V_th is used."),
    **{f"ladder_{obs}.png": (f"Ladder of {obs}", f"{obs} at every rung of the ladder over the Figs. 3-4 points "
                             "(ladder order left to right at each alpha_2; filled: a step beyond 3 errors)")
       for obs in ("eta_gas", "mean_V_gas")},
    "contact_layer.png": ("The contact layer", "EDMD's disks within 0.1 sigma of the right faces (restitution "
                          "alpha_2) at the Figs. 3-4 points: their density at contact over Enskog's flat-wall "
                          "value 1 + 2 phi chi (which dsmc_enskog assumes), their temperature over T_g and "
                          "the share of them leaving the face (1/2 at an elastic face; 1/(1 + alpha_2) from "
                          "slow departures alone); docs/derivations.md, 'The contact layer'"),
    "ladder_map.png": ("The ladder on the regime map", "one panel per step of the ladder at the map points: green "
                       "where the step lies within 3 errors in eta_gas, <V>_gas and the collision rate, red where "
                       "not; x = log10(tau_b/tau_dd), y = log10(tau_dr0/tau_b), the paper's regime boundaries"),
}
MAP_CAPTION = ("x = log10(tau_b/tau_dd), y = log10(tau_dr0/tau_b); lines: tau_b = tau_dd, "
               "tau_dr0 = tau_b ((ii)|(iii)), tau_dr0 = tau_dd ((i)|(ii)). Circles at the predicted "
               "ratios (T_g from the stationary gas state, T_r = T_g), crosses at the ratios the "
               "simulations measured; colour = verdict of the pair, label = worst z. "
               "No V_th other than the one inside tau_dr0 (sqrt(2 T_r/M)) is used.")


def write_files(analysis, directory) -> dict:
    """Write the report's files from ``analysis`` into ``directory``: the figures of
    :data:`CAPTIONS` (``ladder_map.png`` where maps ran), ``regime_map_<i>.png`` per map,
    ``ladder.json`` and ``points.md``. Returns file name -> path of those written."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    files = {"fig2_W.png": figures.fig2_W(analysis.records, analysis.manifests, directory / "fig2_W.png"),
             "fig3_mean_V.png": figures.fig3_mean_V(analysis, directory / "fig3_mean_V.png", v_th="caption"),
             "fig3_mean_V_text.png": figures.fig3_mean_V(analysis, directory / "fig3_mean_V_text.png", v_th="text"),
             "fig4_eta.png": figures.fig4_eta(analysis, directory / "fig4_eta.png")}
    for obs in ("eta_gas", "mean_V_gas"):
        files[f"ladder_{obs}.png"] = figures.ladder_figure(analysis.ladder, obs, directory / f"ladder_{obs}.png")
    files["contact_layer.png"] = figures.contact_layer_figure(analysis.records, directory / "contact_layer.png")
    ladder_map = figures.ladder_map_figure(analysis.ladder, directory / "ladder_map.png")
    if ladder_map is not None:
        files["ladder_map.png"] = ladder_map
    for i, m in enumerate(analysis.maps):
        files[f"regime_map_{i}.png"] = figures.regime_map_figure(m.points, m.pairs, m.comparisons,
                                                           directory / f"regime_map_{i}.png")
    files["ladder.json"] = directory / "ladder.json"
    files["ladder.json"].write_text(json.dumps(analysis.ladder, indent=1) + "\n")
    files["points.md"] = directory / "points.md"
    files["points.md"].write_text(points_markdown(analysis.records, analysis.comparisons) + "\n"
                                  + thresholds_text() + "\n")
    return files


def build_report(root, report_dir, analysis=None) -> Path:
    """Write report_dir/index.html and its files (:func:`write_files`) from every run stored
    under `root` (``analysis``: its :class:`validation.analysis.Analysis` when already made)."""
    analysis = analysis or analyse(root)
    records, errors, manifests = analysis.records, analysis.errors, analysis.manifests
    files = write_files(analysis, report_dir)

    def figure(name):
        title, caption = CAPTIONS[name]
        return _figure(title, files[name], caption)

    body = [f"<h1>granratchet validation report</h1><p>generated {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} "
            f"from <code>{_e(analysis.root.resolve())}</code>; {len(records)} finished runs, {len(errors)} failed; "
            f"engines available in this installation: {_e(', '.join(available_engines()) or 'none')}.</p>"]
    if analysis.findings:
        body.append("<h2>Findings</h2><p>Read off the ladder of descriptions (below): each rung adds one "
                    "ingredient of the physics, and its step is what that ingredient changes.</p><ul>"
                    + "".join(f"<li>{_e(f)}</li>" for f in analysis.findings) + "</ul>")
    body.append("<h2>The paper's figures</h2>" + "\n".join(
        figure(name) for name in ("fig2_W.png", "fig3_mean_V.png", "fig3_mean_V_text.png", "fig4_eta.png")))
    ladder_figs = [figure(name) for name in ("ladder_eta_gas.png", "ladder_mean_V_gas.png", "ladder_map.png",
                                             "contact_layer.png") if name in files]
    body.append("<h2>The ladder of descriptions</h2>" + "\n".join(ladder_figs) + ladder_section(analysis.ladder))
    body.append("<h2>Pass/fail per engine pair (every spec run by both engines)</h2>"
                + verdict_section(analysis.comparisons))
    body.append("<p>Every simulated point, with its theory values and verdict: <a href='points.md'>points.md</a>.</p>")
    if analysis.maps:
        body.append("<h2>Regime map</h2>")
    for i, m in enumerate(analysis.maps):
        body.append(_figure(f"Regime map {m.directory.name}", files[f"regime_map_{i}.png"], MAP_CAPTION))
        rows = map_table(m.points, m.pairs, m.comparisons)
        if rows:
            body.append(_table(list(rows[0]), [list(r.values()) for r in rows]))
        body.append("<details><summary>map comparisons, worst observable per point</summary><pre>"
                    + _e(format_table(m.comparisons)) + "</pre></details>")
    body.append(centre_of_mass_section(records))
    body.append("<h2>Provenance</h2>" + provenance_section(records, errors, manifests))
    page = (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>granratchet validation</title>"
            f"<style>{STYLE}</style></head><body>{''.join(body)}</body></html>")
    index = Path(report_dir) / "index.html"
    index.write_text(page)
    return index
