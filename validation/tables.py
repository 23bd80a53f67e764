"""Markdown tables of the analysis (:class:`validation.analysis.Analysis`): per engine pair, per
comparison and per regime-map point, each with the verdict rule under it."""

from __future__ import annotations

from granratchet_md.engines import ENGINES, is_simulation, systematic

from .causes import AGREES, format_causes
from .compare import Z_MAX, Estimate, format_label, pair_summary


def estimate_text(estimate: Estimate, engine: str) -> str:
    """``value ± err``; a theory value shows its systematic allowance instead of a zero error."""
    if is_simulation(engine):
        return f"{estimate.value:.4g} ± {estimate.err:.2g}"
    return f"{estimate.value:.4g} (allowance {systematic(engine):.0%})"



def format_pair_summary(comparisons) -> str:
    """Markdown table: per engine pair, the assumption, the points that agree and differ, the
    worst deviation."""
    lines = ["| pair | tests | agrees | differs | worst observable | at point | a | b | z | relative |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for p in pair_summary(comparisons):
        head = f"| {p.pair} | {p.assumption} | {p.agrees} | {p.differs} "
        w, c = p.worst_row, p.worst
        if w is None:
            lines.append(head + "| - | | | | | |")
            continue
        lines.append(head + f"| {w.observable} | {format_label(c.label)} | {estimate_text(w.a, c.engine_a)} "
                     f"| {estimate_text(w.b, c.engine_b)} | {w.z:+.2f} | {w.relative:+.2%} |")
    return "\n".join(lines + ["", thresholds_text()])



def format_table(comparisons) -> str:
    """Markdown table: one line per comparison with its verdict, worst observable and the
    measured sizes of its pair's causes."""
    lines = ["| pair | point | verdict | worst observable | a | b | z | relative | causes' sizes there |",
             "|---|---|---|---|---|---|---|---|---|"]
    for c in comparisons:
        w = c.worst
        if w is None:
            lines.append(f"| {c.pair} | {format_label(c.label)} | no common observable | | | | | | |")
            continue
        lines.append(
            f"| {c.pair} | {format_label(c.label)} | {c.verdict} | {w.observable} "
            f"| {estimate_text(w.a, c.engine_a)} | {estimate_text(w.b, c.engine_b)} | {w.z:+.2f} "
            f"| {w.relative:+.2%} | {format_causes(c.causes)} |")
    lines.append("")
    lines.append(thresholds_text())
    return "\n".join(lines)



def thresholds_text() -> str:
    """The verdict rule in one paragraph (printed under every table)."""
    allowances = ", ".join(f"{e.name} {e.systematic:.0%}" for e in ENGINES.values() if e.systematic)
    return (f"Pass: |a - b| <= {Z_MAX:g} sigma for every observable, sigma^2 = err_a^2 + err_b^2 + "
            f"sys_a^2 + sys_b^2; theory engines have err = 0 and a systematic allowance of "
            f"({allowances}) of the observable's scale (sqrt(T_r/M) for mean_V, (T_r/M)^1.5 for xi, "
            f"|value| otherwise); simulations have none. Relative = (a - b) / scale. Beside each "
            f"point, the measured sizes of what can break the pair's assumption (validation.causes): "
            f"context, not a verdict; the ladder's steps say which ingredient makes a deviation.")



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
            text = f"{c.verdict} ({c.worst.observable} z={c.worst.z:+.1f}, {c.worst.relative:+.1%})"
            row[f"{a} vs {b}"] = text if c.verdict == AGREES else f"{text}; {format_causes(c.causes, 2)}"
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
