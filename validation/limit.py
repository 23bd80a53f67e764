"""The N -> infinity limit of a spec: runs at several N with everything else fixed, and the fit
``a + b / N`` of each observable (``granratchet limit``).

At fixed packing fraction (the box scaled with sqrt(N)), bath and object, the leading finite-N
corrections of the observables are 1/N terms (docs/derivations.md, "The N -> infinity limit"):
the object exchanges momentum with a gas of finite mass N m (its relative velocity behaves as
that of an object of reduced mass, eps^2 -> eps^2 + 1/N, and T_r_gas = M <W^2> carries the
factor 1 + M/(N m)); the bath moves the gas's centre of mass (Var u = T_b/(N m)); and the
object's share of the gas's energy balance lowers T_g by O(1/N). Each key is fitted by weighted
least squares in x = 1/N with the runs' standard errors; the intercept ``a`` and its error are
the limit, chi^2 (with N_points - 2 degrees of freedom) says whether the 1/N law describes the
runs.

``granratchet limit`` is an N sweep (:func:`limit_sweep`) run and stored like any other
(:func:`validation.runner.run_sweep`; seeds from the sweep's base seed, so each N has its own
stream) and fitted from its stored runs. The same fit serves every stored sweep
(:func:`limits_from_records`): validate's ``limit`` sweeps rerun Figs. 3-4 points at other N,
and the report compares each limit with master (:func:`limit_comparisons`,
:func:`every_comparison`).
"""

from __future__ import annotations

import contextlib
import json
import math
import tempfile
from pathlib import Path

import numpy as np

from granratchet_md.engines import is_simulation
from granratchet_md.spec import SpecError, load_spec

from .causes import limit_engine
from .compare import combine, compare, compare_records
from .identity import size_free_key
from .runner import run_sweep
from .store import load_runs, record_paths
from .sweep import Point, Sweep

#: the keys fitted (contract: at least these), then the lab-frame ones for comparison
LIMIT_KEYS = ("mean_V_gas", "T_r_gas", "eta_gas", "T_g", "collision_rate", "mean_V", "T_r", "eta")


def spec_at(spec, n_disks: int):
    """``spec`` with ``n_disks`` disks at the same packing fraction (box scaled isotropically)."""
    factor = math.sqrt(n_disks / spec.gas.n_disks)
    return spec.replace({"gas.n_disks": int(n_disks),
                         "gas.box": [spec.gas.box[0] * factor, spec.gas.box[1] * factor]})


def fit_inverse_n(n_disks, values, errors) -> dict:
    """Weighted least squares of ``value = a + b / N``: a, b, their errors and chi^2.

    Errors that are missing or zero (theory engines) give an unweighted fit with no errors."""
    x = 1.0 / np.asarray(n_disks, dtype=float)
    y = np.asarray(values, dtype=float)
    e = np.asarray([np.nan if v is None else v for v in errors], dtype=float)
    weighted = bool(np.all(np.isfinite(e)) and np.all(e > 0))
    w = 1.0 / e ** 2 if weighted else np.ones_like(y)
    design = np.column_stack([np.ones_like(x), x])
    normal = design.T @ (w[:, None] * design)
    cov = np.linalg.inv(normal)
    a, b = cov @ (design.T @ (w * y))
    resid = y - (a + b * x)
    chi2 = float(np.sum(w * resid ** 2)) if weighted else None
    a_err, b_err = (math.sqrt(cov[0, 0]), math.sqrt(cov[1, 1])) if weighted else (None, None)
    return {"a": float(a), "a_err": a_err, "b": float(b), "b_err": b_err, "chi2": chi2, "dof": len(y) - 2}


def limit_sweep(spec, engine: str, n_disks, base_seed: int | None = None) -> Sweep:
    """The N sweep of ``spec``: one point per N of ``n_disks`` (label ``gas.n_disks``,
    :func:`spec_at`), run once by ``engine``, seeded from ``base_seed`` (None: ``run.seed``) as
    every sweep is (:func:`validation.sweep.run_seed`)."""
    spec = load_spec(spec)
    n_disks = sorted(int(n) for n in n_disks)
    if len(n_disks) < 2 or len(set(n_disks)) != len(n_disks) or n_disks[0] < 2:
        raise SpecError("--n-disks", f"needs at least two different disk numbers >= 2, got {n_disks}")
    base_seed = spec.run.seed if base_seed is None else int(base_seed)
    points = tuple(Point(label={"gas.n_disks": n}, spec=spec_at(spec, n)) for n in n_disks)
    return Sweep(name="limit", points=points, engines=(engine,), base_seed=base_seed,
                 definition={"limit": {"engine": engine, "n_disks": n_disks}, "base": spec.to_dict()})


def limit(spec, engine: str, n_disks, *, out_dir=None, base_seed=None, workers=None, scheduler=None,
          progress=None) -> dict:
    """Run ``engine`` on ``spec`` at each of ``n_disks`` (:func:`limit_sweep`) and fit every key of
    LIMIT_KEYS from the stored runs.

    ``out_dir``: where the runs are stored (a rerun skips those already there; None: a temporary
    directory, removed after the fit). Returns the JSON object of ``granratchet limit``:
    ``engine``, ``n_disks``, ``runs`` (the summaries), ``limit`` (``{key: a, key_err: error}``),
    ``slope`` (b and its error), ``chi2`` and ``dof``.
    """
    sweep = limit_sweep(spec, engine, n_disks, base_seed)
    with contextlib.ExitStack() as stack:
        where = Path(out_dir) if out_dir is not None else Path(
            stack.enter_context(tempfile.TemporaryDirectory(prefix="granratchet-limit-")))
        outcome = run_sweep(sweep, where, workers=workers, scheduler=scheduler, progress=progress)
        for point, _, replica in outcome.failed:
            error = json.loads(record_paths(where, point, engine, replica)[2].read_text())["error"]
            raise RuntimeError(f"{engine} at N = {point.label['gas.n_disks']} failed: {error}")
        records, _, _ = load_runs(where)
    by_point = {r.spec_hash: r.summary for r in records if r.engine == engine}
    runs = [by_point[p.key] for p in sweep.points]
    n_disks = [p.spec.gas.n_disks for p in sweep.points]
    return {"engine": engine, "n_disks": n_disks, "runs": runs, **fit_runs(n_disks, runs)}


def fit_runs(n_disks, runs) -> dict:
    """The fit ``a + b / N`` of every key of LIMIT_KEYS present in all ``runs`` (summaries at
    ``n_disks``): ``limit`` (``{key: a, key_err: error}``), ``slope`` (b), ``chi2``, ``dof``."""
    out = {"limit": {}, "slope": {}, "chi2": {}, "dof": {}}
    for key in LIMIT_KEYS:
        values = [r.get(key) for r in runs]
        if any(v is None for v in values):
            continue
        fit = fit_inverse_n(n_disks, values, [r.get(f"{key}_err") for r in runs])
        out["limit"][key], out["limit"][f"{key}_err"] = fit["a"], fit["a_err"]
        out["slope"][key], out["slope"][f"{key}_err"] = fit["b"], fit["b_err"]
        out["chi2"][key], out["dof"][key] = fit["chi2"], fit["dof"]
    return out


def limits_from_records(records) -> list:
    """The N -> infinity limit of every system that an N sweep (points labelled ``gas.n_disks``,
    as validate's ``limit`` sweeps) ran at other N, with one engine, over all its stored N.

    Systems merely met at several N (a regime map's column at fixed tau_b/tau_dd spans regimes
    (i)-(iii), where a + b/N does not hold) are not fitted. ``records``:
    :class:`validation.store.RunRecord` objects (replicas at one N are averaged
    first, :func:`validation.compare.combine`). Returns one dict per (system, engine) with the
    keys of :func:`fit_runs` plus ``engine``, ``n_disks``, ``runs`` (the combined summaries per
    N) and ``records`` (those at the largest N: their spec and label stand for the system)."""
    groups = {}
    for r in records:
        if r.spec.object is None or not is_simulation(r.engine):
            continue
        by_n = groups.setdefault((size_free_key(r.spec), r.engine), {})
        by_n.setdefault(r.spec.gas.n_disks, []).append(r)
    out = []
    for (_, engine), by_n in groups.items():
        swept = any("gas.n_disks" in r.label for runs in by_n.values() for r in runs)
        if len(by_n) < 2 or not swept:
            continue
        n_disks = sorted(by_n)
        runs = [_combined(by_n[n], engine) for n in n_disks]
        out.append({"engine": engine, "n_disks": n_disks, "runs": runs, "records": by_n[n_disks[-1]],
                    **fit_runs(n_disks, runs)})
    return out


#: the observables a limit is compared on (the fitted ones)
LIMIT_OBSERVABLES = ("mean_V_gas", "T_r_gas", "eta_gas", "T_g", "collision_rate")


def limit_comparisons(records, theory: str = "master", limits=None) -> list:
    """Each limit of :func:`limits_from_records` (``limits``: those already fitted from
    ``records``) against ``theory`` on the same system (the
    theory's run at the limit's largest N; the theory does not depend on N): a
    :class:`validation.compare.Comparison` of engines ``theory`` and ``limit_engine(engine)``
    on LIMIT_OBSERVABLES, its context at N = infinity (no finite-N cause)."""
    by_point = {}
    for r in records:
        if r.engine == theory:
            by_point.setdefault(r.physics_key, []).append(r.summary)
    out = []
    for lim in limits_from_records(records) if limits is None else limits:
        ref = lim["records"][0]
        if ref.physics_key not in by_point:
            continue
        extra = {k: ref.summary.get(k) for k in ("tau_dr0", "recollision_fraction")}
        spec = ref.spec
        context = {"M": spec.object.mass, "m": spec.gas.mass, "N": math.inf,
                   "phi": spec.gas.packing_fraction, "tau_b": spec.bath.relaxation_time}
        out.append(compare(by_point[ref.physics_key], [{**lim["limit"], **extra}], theory,
                           limit_engine(lim["engine"]), point=ref.physics_key, label=ref.label,
                           object_mass=spec.object.mass, observables=LIMIT_OBSERVABLES, context=context))
    return out


def every_comparison(records, limits=None) -> list:
    """The report's comparisons of stored runs: every engine pair of
    :func:`validation.compare.compare_records`, then every limit against master (``limits``:
    :func:`limits_from_records` of ``records`` when already fitted)."""
    return compare_records(records) + limit_comparisons(records, limits=limits)


def _combined(records, engine) -> dict:
    """One summary of the replicas of a run: every LIMIT_KEYS value and error combined."""
    summaries = [r.summary for r in records]
    out = {}
    for key in LIMIT_KEYS:
        est = combine(summaries, key, engine)
        if est is not None:
            out[key], out[f"{key}_err"] = est.value, est.err
    return out


def format_limit(result: dict) -> str:
    """A readable table of a limit: the runs' values and the extrapolation."""
    head = ["key"] + [f"N = {n}" for n in result["n_disks"]] + ["N -> inf", "slope b", "chi2/dof"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for key in LIMIT_KEYS:
        if key not in result["limit"]:
            continue
        cells = [key]
        for r in result["runs"]:
            err = r.get(f"{key}_err")
            cells.append(f"{r[key]:.5g}" + (f" ± {err:.2g}" if err else ""))
        a, a_err = result["limit"][key], result["limit"][f"{key}_err"]
        b, b_err = result["slope"][key], result["slope"][f"{key}_err"]
        cells.append(f"{a:.5g}" + (f" ± {a_err:.2g}" if a_err else ""))
        cells.append(f"{b:.4g}" + (f" ± {b_err:.2g}" if b_err else ""))
        chi2 = result["chi2"][key]
        cells.append("-" if chi2 is None else f"{chi2:.3g}/{result['dof'][key]}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
