"""The paper's figures from stored runs: Fig. 2 (W(V|V') sections), Fig. 3 (<V>/V_th), Fig. 4 (eta).

Figs. 3-4 read an analysis (`validation.analysis.Analysis`: its Figs. 3-4 series, made once by
:func:`alpha_series`), Fig. 2 the stored records (`validation.store.load_runs`); all write PNG
files with the matplotlib Agg backend. Theory engines are drawn as lines, simulations as symbols with one
standard error bars. Every figure states the V_th it uses in its axis label and title.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from granratchet_md.results import TransitionRates  # noqa: E402

from granratchet_md.engines import display_rank, is_simulation  # noqa: E402

from .causes import AGREES, DIFFERS, limit_engine  # noqa: E402
from .compare import combine  # noqa: E402

#: the mass ratios of the paper's Figs. 3-4, and of Fig. 2's rows
FIG3_MASS_RATIOS = (10.0, 1.0, 0.1, 0.01)
FIG2_MASS_RATIOS = (0.01, 1.0, 10.0)
#: V_th conventions: the paper's text (eq. pdfnogauss) and its Fig. 3 caption
V_TH = {"text": (2.0, "V_th = sqrt(2 T_r/M) (paper text)"),
        "caption": (1.0, "V_th = sqrt(T_r/M) (paper Fig. 3 caption)")}
MARKERS = {"dsmc": "o", "edmd": "s"}   # Fig. 2
LINESTYLES = {"moments": "-", "gc": "--", "master": ":"}


def save_figure(fig, path, title: str, *, bottom: float = 0.0, top: float = 0.95, dpi: int = 110,
                fontsize: int = 9) -> Path:
    """Title ``fig``, lay it out between ``bottom`` and ``top`` (room for a legend, the title),
    write it to ``path`` as PNG and close it; returns the path."""
    fig.suptitle(title, fontsize=fontsize)
    fig.tight_layout(rect=(0, bottom, 1, top))
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return Path(path)


def specs_by_hash(manifests) -> dict:
    """spec_hash -> resolved spec dict, over all sweeps."""
    return {p["spec_hash"]: p["spec"] for m in manifests for p in m["points"]}


def is_figure_run(record) -> bool:
    """Whether a run is a point of the Figs. 2-4 sweeps: swept over alpha_2 at the sweep's own N
    (the runs of an N -> infinity sweep, labelled with ``gas.n_disks``, enter only their limit)."""
    return "object.restitution_right" in record.label and "gas.n_disks" not in record.label


def alpha_series(records, manifests, limits) -> dict:
    """{eps^2: {engine: [(alpha_2, summaries)]}} for the runs of sweeps over alpha_2.

    Only the Figs. 2-4 runs (:func:`is_figure_run`) are used, grouped by the mass ratio
    eps^2 = m/M of the resolved spec; each N -> infinity limit of them (``limits``:
    :func:`validation.limit.limits_from_records` of the records; those of systems swept over
    alpha_2) is one more engine, ``<engine> N->inf``.
    """
    specs = specs_by_hash(manifests)
    grouped = {}
    for lim in limits:
        if not all("object.restitution_right" in r.label for r in lim["records"]):
            continue
        spec = lim["records"][0].spec
        eps2 = float(f"{spec.mass_ratio:.6g}")
        grouped.setdefault(eps2, {}).setdefault(limit_engine(lim["engine"]), {})[
            spec.object.restitution_right] = [lim["limit"]]
    for r in records:
        if not is_figure_run(r):
            continue
        spec = specs[r.spec_hash]
        eps2 = float(f"{spec['gas']['mass'] / spec['object']['mass']:.6g}")
        alpha = spec["object"]["restitution_right"]
        grouped.setdefault(eps2, {}).setdefault(r.engine, {}).setdefault(alpha, []).append(r.summary)
    return {e: {eng: sorted(pts.items()) for eng, pts in by_engine.items()} for e, by_engine in grouped.items()}


def _ratio(summaries, engine, mass, v_th_factor, frame=""):
    """<V>/V_th with V_th = sqrt(v_th_factor T_r/M) (``frame`` "_gas": both in the gas frame);
    error from mean_V and T_r (no covariance)."""
    V = combine(summaries, "mean_V" + frame, engine)
    T = combine(summaries, "T_r" + frame, engine)
    if V is None or T is None or T.value <= 0:
        return None
    v_th = math.sqrt(v_th_factor * T.value / mass)
    value = V.value / v_th
    err = abs(value) * math.hypot(V.err / V.value if V.value else 0.0, 0.5 * T.err / T.value)
    if V.value == 0:
        err = V.err / v_th
    return value, err


def _eta(summaries, engine, _mass, frame=""):
    est = combine(summaries, "eta" + frame, engine)
    return None if est is None else (est.value, est.err)


#: what each simulation symbol shows: (engine, frame suffix, marker, filled, label)
SYMBOLS = (("dsmc", "", "o", True, "dsmc, lab frame"), ("dsmc", "_gas", "o", False, "dsmc, gas frame"),
           (limit_engine("dsmc"), "_gas", "P", True, "dsmc N -> inf (fit a + b/N), gas frame"),
           ("dsmc_test", "_gas", "D", False, "dsmc test objects (N -> inf object), gas frame"),
           ("edmd", "", "s", True, "edmd, lab frame"), ("edmd", "_gas", "s", False, "edmd, gas frame"),
           (limit_engine("edmd"), "_gas", "*", True, "edmd N -> inf (fit a + b/N), gas frame"))


def _alpha_figure(series, masses, quantity, ylabel, title, path):
    """One panel per eps^2: theory lines, simulation symbols in the lab and the gas frame."""
    eps2_all = sorted(series, reverse=True) or [None]
    cols = 2 if len(eps2_all) > 1 else 1
    rows = math.ceil(len(eps2_all) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5.4 * cols, 3.6 * rows), squeeze=False)
    handles = {}
    for ax, eps2 in zip(axes.flat, eps2_all):
        if eps2 is None:
            ax.text(0.5, 0.5, "no runs over alpha_2 found", ha="center", transform=ax.transAxes)
            continue
        mass = masses[eps2]
        for engine in sorted(series[eps2], key=display_rank):
            if is_simulation(engine):
                continue
            pts = [(a, quantity(s, engine, mass)) for a, s in series[eps2][engine]]
            pts = [(a, v) for a, v in pts if v is not None]
            if pts:
                line, = ax.plot([a for a, _ in pts], [v[0] for _, v in pts], LINESTYLES.get(engine, "-."),
                                color="k", lw=1.2, label=engine)
                handles.setdefault(engine, line)
        for k, (engine, frame, marker, filled, label) in enumerate(SYMBOLS):
            if engine not in series[eps2]:
                continue
            pts = [(a, quantity(s, engine, mass, frame)) for a, s in series[eps2][engine]]
            pts = [(a, v) for a, v in pts if v is not None]
            if not pts:
                continue
            shift = 0.01 * (k - 3)                 # side by side at each alpha_2
            colour = "tab:blue" if engine.startswith("dsmc") else "tab:red"
            bar = ax.errorbar([a + shift for a, _ in pts], [v[0] for _, v in pts], yerr=[v[1] for _, v in pts],
                              fmt=marker, color=colour, ms=5, capsize=2, mfc=colour if filled else "white",
                              label=label)
            handles.setdefault(label, bar)
        ax.axhline(0.0, color="0.8", lw=0.8)
        ax.set_title(f"eps^2 = {eps2:g}", fontsize=9)
        ax.set_xlabel("alpha_2 (restitution of the right faces)")
        ax.set_ylabel(ylabel, fontsize=8)
    for ax in list(axes.flat)[len(eps2_all):]:
        ax.set_visible(False)
    if handles:
        fig.legend(list(handles.values()), list(handles), loc="lower center", ncol=4, fontsize=7, frameon=False)
    return save_figure(fig, path, title, bottom=0.07)


def _masses(records, manifests):
    specs = specs_by_hash(manifests)
    out = {}
    for r in records:
        if is_figure_run(r):
            spec = specs[r.spec_hash]
            out[float(f"{spec['gas']['mass'] / spec['object']['mass']:.6g}")] = spec["object"]["mass"]
    return out


def fig3_mean_V(analysis, path, v_th: str = "caption") -> Path:
    """Paper Fig. 3: <V>/V_th vs alpha_2 for each eps^2 (eqs. avequations1-6 lines, simulation
    symbols), from an :class:`validation.analysis.Analysis`."""
    factor, name = V_TH[v_th]
    return _alpha_figure(analysis.series, _masses(analysis.records, analysis.manifests),
                         lambda s, e, m, frame="": _ratio(s, e, m, factor, frame), f"<V> / V_th,  {name}",
                         f"Fig. 3: mean velocity of the object\n{name}; each engine uses its own T_r", path)


def fig4_eta(analysis, path) -> Path:
    """Paper Fig. 4: eta = T_r/T_g vs alpha_2 for each eps^2 (no V_th involved), from an
    :class:`validation.analysis.Analysis`."""
    return _alpha_figure(analysis.series, _masses(analysis.records, analysis.manifests), _eta, "eta = T_r / T_g",
                         "Fig. 4: temperature ratio\n(no V_th used)", path)


def pooled_W(rates: list):
    """One W(V|V') from the replicas of a run: counts and time at V' summed when the bins agree.

    rate[i, j] = counts[i, j] / (time_at[i] * width_to[j]) (eq. "trate" estimated from the
    collision log); theory results, or replicas on different bins, give the first one.
    """
    first = rates[0]
    same = all(W.counts is not None and W.time_at is not None
               and np.array_equal(W.edges_from, first.edges_from) and np.array_equal(W.edges_to, first.edges_to)
               for W in rates)
    if len(rates) == 1 or not same:
        return first
    counts = sum(W.counts for W in rates)
    time_at = sum(W.time_at for W in rates)
    with np.errstate(divide="ignore", invalid="ignore"):
        rate = np.where(counts > 0, counts / (time_at[:, None] * np.diff(first.edges_to)[None, :]), 0.0)
    return TransitionRates(first.edges_from, first.edges_to, rate, counts, time_at)


#: simulation bins with fewer jumps than this are drawn hollow (their Poisson error is > 30 %)
SPARSE_COUNTS = 10


def _section(W, along: str, at: float = 0.0):
    """(x, rate, err, counts, fixed) of W(V|V'): along "from" (vs V' in the bin of V nearest
    ``at``) or "to" (vs V in the bin of V' nearest ``at``); ``at`` is the same for every engine."""
    centers_from = 0.5 * (W.edges_from[1:] + W.edges_from[:-1])
    centers_to = 0.5 * (W.edges_to[1:] + W.edges_to[:-1])
    if along == "from":
        j = int(np.argmin(np.abs(centers_to - at)))
        x, rate, fixed = centers_from, W.rate[:, j], centers_to[j]
        counts = None if W.counts is None else W.counts[:, j]
    else:
        i = int(np.argmin(np.abs(centers_from - at)))
        x, rate, fixed = centers_to, W.rate[i, :], centers_from[i]
        counts = None if W.counts is None else W.counts[i, :]
    if counts is None:
        return x, rate, None, None, fixed
    keep = counts > 0
    err = np.where(keep, rate / np.sqrt(np.maximum(counts, 1)), np.nan)
    return x[keep], rate[keep], err[keep], counts[keep], fixed


def fig2_W(records, manifests, path, alphas=(0.9, 0.3)) -> Path:
    """Paper Fig. 2: sections of W(V|V') (eq. tr-rate) for eps^2 = 0.01, 1, 10.

    Left column (a, c, e): alpha_2 = alphas[0], W as a function of V' at the bin nearest V = 0;
    right column (b, d, f): alpha_2 = alphas[1], W as a function of V at the bin nearest V' = 0.
    Replicas are pooled (`pooled_W`); simulation error bars are Poisson, rate/sqrt(counts).
    """
    by_key = {}
    specs = specs_by_hash(manifests)
    for r in records:
        if is_figure_run(r):
            spec = specs[r.spec_hash]
            eps2 = float(f"{spec['gas']['mass'] / spec['object']['mass']:.6g}")
            by_key.setdefault((eps2, spec["object"]["restitution_right"]), []).append(r)
    fig, axes = plt.subplots(3, 2, figsize=(8.5, 9.0), squeeze=False)
    for row, eps2_target in enumerate(FIG2_MASS_RATIOS):
        for col, (alpha_target, along) in enumerate(zip(alphas, ("from", "to"))):
            ax = axes[row, col]
            letter = "abcdef"[2 * row + col]
            candidates = [k for k in by_key if math.isclose(k[0], eps2_target, rel_tol=1e-6)]
            drawn, sim_x, shown = False, [], []   # shown: (x, top of symbol or line) for the y scale
            if candidates:
                key = min(candidates, key=lambda k: abs(k[1] - alpha_target))
                by_engine = {}
                for r in by_key[key]:
                    W = r.load_result().W
                    if W is not None:
                        by_engine.setdefault(r.engine, []).append(W)
                for engine in sorted(by_engine, key=display_rank):
                    x, rate, err, counts, fixed = _section(pooled_W(by_engine[engine]), along)
                    fixed_name = "V" if along == "from" else "V'"
                    label = f"{engine} ({fixed_name}={fixed:.3g})"
                    if not is_simulation(engine):
                        ax.plot(x, rate, LINESTYLES.get(engine, "-"), color="k", label=label)
                        shown.append((x, rate))
                    else:
                        dense = counts >= SPARSE_COUNTS
                        bar = ax.errorbar(x[dense], rate[dense], yerr=err[dense], fmt=MARKERS.get(engine, "^"), ms=3,
                                          capsize=1, label=label)
                        ax.plot(x[~dense], rate[~dense], MARKERS.get(engine, "^"), ms=3, mfc="white",
                                color=bar[0].get_color(), scaley=False)   # sparse bins: hollow, no error
                        # bar, and they do not set the scale of the panel
                        sim_x.extend(x[dense])
                        shown.append((x[dense], rate[dense] + err[dense]))
                    drawn = True
                title = f"({letter}) eps^2={key[0]:g}, alpha_2={key[1]:g}"
            else:
                title = f"({letter}) eps^2={eps2_target:g}, alpha_2={alpha_target:g}"
            if not drawn:
                ax.text(0.5, 0.5, "no W(V|V') in the runs", ha="center", transform=ax.transAxes)
            else:
                ax.legend(fontsize=6)
            if len(sim_x) > 1:  # the theory grid is wider than what the simulations visit: both
                lo, hi = min(sim_x), max(sim_x)   # axes from what is drawn inside their range
                lo, hi = lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo)
                top = max(float(np.max(y[(xs >= lo) & (xs <= hi)], initial=0.0)) for xs, y in shown)
                ax.set_xlim(lo, hi)
                ax.set_ylim(-0.03 * top, 1.08 * top)
            ax.set_title(title, fontsize=9)
            ax.set_xlabel("V'" if along == "from" else "V")
            ax.set_ylabel("W(V|V')  [1/(time x velocity)]", fontsize=8)
    return save_figure(fig, path, "Fig. 2: transition rate W(V|V') sections at the same V (or V') = 0 for every "
                       f"engine\n(velocities in units of sqrt(T_b/m); hollow: bins with < {SPARSE_COUNTS} jumps; "
                       "no V_th used)", top=1.0, dpi=100)


#: one colour per rung of the ladder (validation.ladder.RUNGS)
RUNG_COLOURS = {"master": "k", "dsmc_rest": "tab:cyan", "dsmc_test": "tab:blue", "dsmc": "tab:purple",
                "dsmc_enskog": "tab:olive", "edmd_swap": "tab:orange", "edmd": "tab:red"}
LADDER_AXES = {"eta_gas": "eta_gas = T_r_gas / T_g", "mean_V_gas": "<V>_gas / sqrt(T_r/M)",
               "collision_rate": "object collision rate (above the cut)"}


def ladder_figure(points, observable, path) -> Path:
    """The ladder of one observable (:mod:`validation.ladder`) over the Figs. 3-4 points, one
    panel per eps^2: at each alpha_2 the rungs side by side in ladder order (left to right), joined
    by a thin line, with one standard error; a filled symbol marks a step beyond 3 errors from the
    rung before it, an open one a step within them (the first rung: filled)."""
    from .ladder import RUNGS

    figure_keys = {"object.mass_ratio", "object.restitution_right"}
    by_eps = {}
    for p in points:
        if set(p["label"]) == figure_keys and not p.get("limit"):
            by_eps.setdefault(p["spec"]["mass_ratio"], []).append(p)
    eps_all = sorted(by_eps, reverse=True) or [None]
    cols = 2 if len(eps_all) > 1 else 1
    rows = math.ceil(len(eps_all) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5.4 * cols, 3.4 * rows), squeeze=False)
    handles = {}
    width = 0.012
    for ax, eps2 in zip(axes.flat, eps_all):
        if eps2 is None:
            ax.text(0.5, 0.5, "no ladder over alpha_2 found", ha="center", transform=ax.transAxes)
            continue
        for p in by_eps[eps2]:
            rungs = p["observables"][observable]
            if not rungs:
                continue
            alpha = p["spec"]["restitution_right"]
            xs = [alpha + width * (RUNGS.index(r["engine"]) - 3) for r in rungs]
            ax.plot(xs, [r["value"] for r in rungs], "-", color="0.6", lw=0.7, zorder=1)
            for x, r in zip(xs, rungs):
                colour = RUNG_COLOURS.get(r["engine"], "0.3")
                filled = r["within"] is not True
                bar = ax.errorbar([x], [r["value"]], yerr=[r["error"]], fmt="o", ms=3.5, capsize=1.5,
                                  color=colour, mfc=colour if filled else "white", zorder=2)
                handles.setdefault(r["engine"], bar)
        ax.set_title(f"eps^2 = {eps2:g}", fontsize=9)
        ax.set_xlabel("alpha_2 (restitution of the right faces)")
        ax.set_ylabel(LADDER_AXES.get(observable, observable), fontsize=8)
    for ax in list(axes.flat)[len(eps_all):]:
        ax.set_visible(False)
    if handles:
        order = [e for e in RUNGS if e in handles]
        fig.legend([handles[e] for e in order], order, loc="lower center", ncol=len(order), fontsize=7,
                   frameon=False)
    return save_figure(fig, path, f"The ladder of {observable}: each rung adds one ingredient (left to right); "
                       "filled = a step beyond 3 errors", bottom=0.06)


def contact_layer_figure(records, path) -> Path:
    """EDMD's contact layer over the right faces (alpha_2) at the Figs. 3-4 points, against
    alpha_2, one line per eps^2 (the simulation engines that report it: edmd, edmd_swap):
    left, the contact density over Enskog's flat-wall value 1 + 2 phi chi (log scale; 1 =
    molecular chaos at Enskog's density); middle, the layer's temperature over T_g; right, the
    share of the layer's disks leaving the face, against 1/(1 + alpha_2), what slow departures
    from a fixed face without returns alone would give (docs/derivations.md, "What the layer is
    made of"). One standard error; replicas averaged (:func:`validation.compare.combine`)."""
    from granratchet_md.layer import wall_contact

    runs = {}
    for r in records:
        if is_figure_run(r) and r.summary.get("contact_density_right") is not None:
            key = (r.engine, float(f"{r.spec.mass_ratio:.6g}"))
            runs.setdefault(key, {}).setdefault(r.spec.object.restitution_right, []).append(r)
    fig, (left, right, leaving) = plt.subplots(1, 3, figsize=(14.4, 3.8))
    colours = plt.get_cmap("viridis")
    eps_all = sorted({eps2 for _, eps2 in runs}, reverse=True)
    for (engine, eps2), by_alpha in sorted(runs.items(), key=lambda kv: (kv[0][0], -kv[0][1])):
        colour = colours(eps_all.index(eps2) / max(len(eps_all) - 1, 1))
        alphas = sorted(by_alpha)
        wall = [wall_contact(by_alpha[a][0].spec.gas.packing_fraction) for a in alphas]
        for ax, key, scale in ((left, "contact_density_right", wall), (right, "layer_temperature_right", None),
                               (leaving, "layer_leaving_fraction_right", None)):
            est = [combine([r.summary for r in by_alpha[a]], key, engine) for a in alphas]
            if any(e is None for e in est):          # a run from before the layer counted its leaving disks
                continue
            ys = [e.value / (scale[i] if scale else 1.0) for i, e in enumerate(est)]
            es = [e.err / (scale[i] if scale else 1.0) for i, e in enumerate(est)]
            ax.errorbar(alphas, ys, yerr=es, fmt="-o" if engine == "edmd" else "--s", ms=4, capsize=2,
                        color=colour, mfc=colour if engine == "edmd" else "white",
                        label=f"{engine}, eps^2 = {eps2:g}")
    if not runs:
        left.text(0.5, 0.5, "no run reports the contact layer", ha="center", transform=left.transAxes)
    left.set_yscale("log")
    left.axhline(1.0, color="0.6", lw=0.8)
    right.axhline(1.0, color="0.6", lw=0.8)
    alphas = np.linspace(0.05, 1.0, 50)
    leaving.plot(alphas, 1.0 / (1.0 + alphas), color="0.5", lw=1.0, ls=":", label="1/(1 + alpha_2)")
    leaving.axhline(0.5, color="0.6", lw=0.8)
    left.set_ylabel("contact density / Enskog's flat-wall value", fontsize=8)
    right.set_ylabel("layer temperature / T_g", fontsize=8)
    leaving.set_ylabel("share of the layer's disks leaving the face", fontsize=8)
    leaving.legend(fontsize=7, frameon=False)
    for ax in (left, right, leaving):
        ax.set_xlabel("alpha_2 (restitution of the right faces)")
    if runs:
        left.legend(fontsize=7, frameon=False)
    return save_figure(fig, path, "The contact layer over the right faces (EDMD, [edmd] contact_layer): dense and "
                       "cold where the face is inelastic", top=0.94)


MAP_MARKERS = {AGREES: ("o", "agrees"), DIFFERS: ("X", "differs")}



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



def regime_map_figure(points, pairs, comparisons, path) -> Path:
    """PNG: per engine pair a coloured field of the relative deviation (the worst observable's
    (a - b)/scale) with the verdict of each point as its marker, the regime boundaries and the
    measured positions; a last panel shows EDMD's recollision fraction."""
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
                marker, _ = MAP_MARKERS[c.verdict]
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
    handles = [plt.Line2D([], [], marker=m, ls="", mfc="white", mec="k", label=label) for m, label in MAP_MARKERS.values()]
    handles.append(plt.Line2D([], [], marker="+", ls="", color="k", label="position measured by a simulation"))
    fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=8, frameon=False)
    return save_figure(fig, path, "Regime map: circles (agrees) and crosses (differs) at the predicted ratios "
                       "(T_r = T_g estimate)", bottom=0.05, top=0.96, fontsize=10)



def ladder_map_figure(points, path) -> Path | None:
    """PNG: the ladder on the regime map(s), one panel per step (a rung and the rung below it
    that ran) and mass ratio (one row each, a map per mass ratio): at each map point a green
    circle where the step lies within 3 errors in every ladder observable, a red cross where it
    does not (:mod:`validation.ladder`), with the regime boundaries. None when no ladder point
    lies on a map."""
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
