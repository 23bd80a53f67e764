"""`granratchet validate`: the embedded sweeps (Figs. 2-4), the regime map and the report.

Presets:

* ``quick``: small systems and short runs, every figure drawn, a few minutes on 2 cores with
  all engines; its error bars are wide (it checks the machinery and gross disagreements).
* ``paper``: the paper's systems (N = 2000, the equilateral triangle of side 10 at packing
  fraction 0.025, alpha_dd = 0.9, tau_b/tau_dd = 137.5), every simulation stopping at its target
  error (DSMC and its test objects 2 %, EDMD and the map 5 %) once its window covers 100 object
  relaxation times; docs/reproduction/README.md gives its wall time on 2 cores.

Both run the theory engines on a fine alpha_2 grid (the lines of Figs. 3-4), the simulation
engines on a coarse one (the symbols; a subset of the fine grid, so every symbol has a theory
value at the same spec to be compared with), and regime maps (``maps``) with every engine: the
quick preset one (a light object), the paper preset two (the light object, eps^2 = 10, and
eps^2 = 1).
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import math
import threading
from pathlib import Path

from granratchet_md.engines import ENGINES, base_engine, is_simulation
from granratchet_md.spec import load_spec

from .figures import FIG3_MASS_RATIOS
from .limit import spec_at
from .regime_map import load_map, run_map
from .regimes import spec_with_tau_b_over_tau_dd
from .analysis import analyse
from .report import build_report
from .runner import open_executor, run_sweep, warm_up
from .sweep import Point, apply_overrides, load_sweep

_THEORY_ALPHAS = [round(0.1 * k, 1) for k in range(0, 11)]
_ENGINES = list(ENGINES)

def _paper_map(name: str, mass_ratio: float, tau_dd_over_tau_dr0: list, seed: int) -> dict:
    """A regime map of the paper preset: the paper's triangle (side 10) at eps^2 = ``mass_ratio``,
    alpha_2 = 0.5, over log10(tau_b/tau_dd) = 0.25 ... 2.25 and the given log10(tau_dd/tau_dr0)
    (N = 10 ... 1050 at eps^2 = 10 and 8 ... 834 at eps^2 = 1: regimes (i), (ii), (iii)), every
    rung of the ladder (EDMD and its swap control on 20 <= N <= 500); the duration 5e5 covers
    100 relaxation times (tau_b) at the largest tau_b, 4.8e3."""
    return {
        "name": name,
        "base": "triangle",
        "set": {"object.mass_ratio": mass_ratio, "object.restitution_right": 0.5, "run.duration": 5.0e5,
                "run.equilibration": 5.0e3, "run.sample_interval": 5.0, "run.target_error": 0.05},
        "keep": "packing_fraction",
        "axes": {"log10_tau_b_over_tau_dd": [0.25, 0.65, 1.05, 1.45, 1.85, 2.25],
                 "log10_tau_dd_over_tau_dr0": tau_dd_over_tau_dr0},
        "engines": ["moments", "gc", "master", "dsmc_rest", "dsmc_test", "dsmc", "dsmc_enskog", "edmd_swap", "edmd"],
        "disk_range": {"edmd": [20, 500], "edmd_swap": [20, 500]},
        "replicas": 1,
        "base_seed": seed,
    }


PRESETS = {
    "quick": {
        "engines": _ENGINES,
        "base": "triangle",
        "set": {"gas.n_disks": 400, "gas.box": [111.8, 111.8], "run.duration": 1.0e5,
                "run.equilibration": 1.0e4, "run.sample_interval": 5.0},
        # DSMC samples every 50 (2e4 intervals: errors unchanged, files small), EDMD every 5
        # (the 64 test objects of dsmc_test and dsmc_rest for a quarter of that: the same cost
        # and errors as 16 over the whole)
        "sim_run": {"dsmc": {"run.duration": 1.0e6, "run.sample_interval": 50.0}, "dsmc_test": {"run.duration": 2.5e5},
                    "dsmc_rest": {"run.duration": 2.5e5},
                    "edmd": {"run.duration": 1.0e5}},
        "tau_b_over_tau_dd": 137.5,
        "theory_alphas": _THEORY_ALPHAS,
        "sim_alphas": [0.3, 0.6, 0.9],
        "mass_ratios": list(FIG3_MASS_RATIOS),
        "replicas": 1,
        # the heavy object's N -> infinity limit: EDMD at N = 100, 200 besides the sweep's 400
        "limit": {"engines": ["edmd"], "mass_ratios": [0.01], "n_disks": [100, 200]},
        "maps": [{
            "name": "regime_map",
            "base": "triangle",
            "set": {"object.side": 3.0, "object.mass_ratio": 10.0, "object.restitution_right": 0.5,
                    "run.duration": 2.0e4, "run.equilibration": 2.0e3, "run.sample_interval": 5.0},
            "keep": "packing_fraction",
            # N from 4 to ~400: a light object with few disks reaches regime (i)
            "axes": {"log10_tau_b_over_tau_dd": [0.25, 0.65, 1.05, 1.45, 1.85, 2.25],
                     "log10_tau_dd_over_tau_dr0": [0.6, 0.2, -0.2, -0.6, -1.0, -1.4]},
            "engines": ["moments", "gc", "master", "dsmc", "dsmc_test", "dsmc_enskog", "edmd"],
            "disk_range": {"edmd": [20, 160]},
            "replicas": 1,
            "base_seed": 11,
        }],
    },
    "paper": {
        # the paper's systems; every simulation stops at its target error (gas-frame <V> in units
        # of sqrt(T_r/M) and eta), duration being the maximum: DSMC (N = 2000, the paper's) at
        # 2 %, its 64 test objects (the N -> infinity object, the Boltzmann-level reference) at
        # 0.5 %, EDMD at 5 %
        "engines": ["moments", "gc", "master", "dsmc", "dsmc_test", "edmd"],
        "base": "triangle",
        "set": {"run.duration": 2.0e7, "run.equilibration": 2.0e4, "run.sample_interval": 20.0,
                "run.target_error": 0.02},
        "sim_run": {"dsmc_test": {"run.target_error": 0.005},
                    "edmd": {"run.duration": 2.0e6, "run.sample_interval": 5.0, "run.target_error": 0.05}},
        "tau_b_over_tau_dd": 137.5,
        "theory_alphas": _THEORY_ALPHAS,
        "sim_alphas": [0.1, 0.3, 0.5, 0.7, 0.9, 1.0],
        "mass_ratios": list(FIG3_MASS_RATIOS),
        "replicas": 1,
        # finite N matters for heavy objects (M/(N m) = 0.05 and 0.005 at N = 2000): EDMD's
        # limit from N = 500, 1000 and the sweep's 2000 (DSMC's is its test objects)
        "limit": {"engines": ["edmd"], "mass_ratios": [0.1, 0.01], "n_disks": [500, 1000]},
        # two maps, so that an assumption that fails for the light object has a boundary
        "maps": [_paper_map("regime_map", 10.0, [0.6, 0.2, -0.2, -0.6, -1.0, -1.4], 11),
                 _paper_map("regime_map_eps2_1", 1.0, [0.2, -0.2, -0.6, -1.0, -1.4, -1.8], 12)],
    },
}


def sim_run(preset: dict, engine: str) -> dict:
    """The [run] overrides of a simulation engine in a preset: its base engine's ``sim_run``
    entry, updated by the variant's own (e.g. ``dsmc_test`` takes ``dsmc``'s, then its own)."""
    table = preset.get("sim_run", {})
    return {**table.get(base_engine(engine), {}), **table.get(engine, {})}


def fig_sweeps(preset: dict, engines) -> list:
    """The Figs. 2-4 sweeps of a preset: theory engines on the fine alpha_2 grid, each simulation
    engine on the coarse one with its own run length (``sim_run``: engine -> [run] overrides)."""
    base = apply_overrides(load_spec(preset["base"]), preset["set"])
    base = spec_with_tau_b_over_tau_dd(base, preset["tau_b_over_tau_dd"])
    grid = {"object.mass_ratio": preset["mass_ratios"]}
    sweeps = []
    theory = [e for e in engines if not is_simulation(e)]
    if theory:
        sweeps.append(load_sweep({"name": "fig_theory", "base": base.to_dict(), "engines": theory,
                                  "base_seed": 2012,
                                  "grid": dict(grid, **{"object.restitution_right": preset["theory_alphas"]})}))
    for engine in (e for e in engines if is_simulation(e)):
        sweeps.append(load_sweep({"name": f"fig_{engine}", "base": base.to_dict(), "engines": [engine],
                                  "set": sim_run(preset, engine),
                                  "replicas": preset["replicas"], "base_seed": 2012,
                                  "grid": dict(grid, **{"object.restitution_right": preset["sim_alphas"]})}))
    return sweeps


def limit_sweeps(preset: dict, sweeps) -> list:
    """The N -> infinity sweeps of a preset (``limit``: engines, mass_ratios, n_disks): each
    point of an engine's Figs. 3-4 sweep at those mass ratios again at every N of ``n_disks``
    (packing fraction, bath and everything else fixed; :func:`validation.limit.spec_at`), so
    :func:`validation.limit.limits_from_records` fits a + b/N with the sweep's own point."""
    spec = preset.get("limit")
    if not spec:
        return []
    out = []
    for sweep in sweeps:
        engine = sweep.engines[0]
        if engine not in spec["engines"]:
            continue
        points = tuple(Point(label={**p.label, "gas.n_disks": n}, spec=spec_at(p.spec, n))
                       for p in sweep.points if any(math.isclose(p.spec.mass_ratio, e, rel_tol=1e-9)
                                                    for e in spec["mass_ratios"])
                       for n in spec["n_disks"])
        if points:
            out.append(dataclasses.replace(sweep, name=f"limit_{engine}", points=points,
                                           definition={**sweep.definition, "limit": spec}))
    return out


def validate(preset, out_dir, *, engines=None, workers=None, scheduler=None, progress=None,
             keep_logs: bool = False) -> tuple:
    """Run a preset's sweeps and maps under out_dir, analyse them once and write out_dir/report;
    (index, outcomes, :class:`validation.analysis.Analysis`).

    `preset`: a name of PRESETS or a dict of the same form. `engines`: the engines of the
    Figs. 2-4 sweeps, and the only ones the maps run (None: the preset's ``engines`` for the
    sweeps, each map its own list).
    """
    preset = PRESETS[preset] if isinstance(preset, str) else preset
    maps = [dict(m, engines=[e for e in m["engines"] if engines is None or e in engines]) for m in preset["maps"]]
    engines = list(engines or preset["engines"])
    out_dir = Path(out_dir)
    sweeps = fig_sweeps(preset, engines)
    sweeps = [dataclasses.replace(sweep, keep_logs=keep_logs) for sweep in sweeps + limit_sweeps(preset, sweeps)]
    # one pool (or Dask client) for everything; the sweeps and the map submit their runs side by
    # side (a thread each in this process), so a long run of one never leaves a worker idle
    with open_executor(workers, scheduler) as executor, cf.ThreadPoolExecutor(len(sweeps) + len(maps)) as threads:
        # compile every engine once, before the threads submit
        warm_up([(sweep.points[0].spec, e) for sweep in sweeps for e in sweep.engines]
                + [(sweeps[0].points[0].spec, e) for m in maps for e in m["engines"]] if sweeps else [])
        options = {"executor": executor, "progress": progress, "warm": False, "stop": threading.Event()}
        parts = [threads.submit(run_sweep, sweep, out_dir / sweep.name, **options) for sweep in sweeps]
        parts += [threads.submit(run_map, *load_map(m), out_dir / m["name"], keep_logs=keep_logs, **options)
                  for m in maps]
        try:
            outcomes = [part.result() for part in parts]
        except KeyboardInterrupt:   # Ctrl-C reaches this thread only: stop the sweeps' threads too
            options["stop"].set()
            raise
    analysis = analyse(out_dir)
    return build_report(out_dir, out_dir / "report", analysis), outcomes, analysis
