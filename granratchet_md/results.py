"""What a run returns, and its files (DESIGN.md, "Results (contract)").

Every engine returns a :class:`RunResult`: the JSON summary (``SUMMARY_KEYS``, ``None`` where
not applicable), time series, the object's collision log, the time-weighted histogram P(V) and
the transition rate W(V|V'). :meth:`RunResult.write_h5md` stores it as an H5MD 1.1 file:

```
/h5md                     version [1, 1]; author, creator (name, version)
/particles/gas|object/    optional position frames (EDMD): box, position/{step, time, value}
/observables/<series>/    {step, time, value} for every time series
/observables/collision_log/{step, time, value}: value columns V_before, V_after, normal_x, normal_y,
                          disk, u, object, recollision, approach_speed (named in the value's
                          "columns" attribute)
/parameters/              spec (resolved TOML), spec_hash, engine, seed, package_version
/granratchet/             summary and diagnostics (JSON), P_V/{edges, density},
                          W/{edges_from, edges_to, rate, counts, time_at}
```
:meth:`RunResult.read_h5md` reads it back exactly.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import __version__
from .files import atomic_path
from .layer import LAYER_KEYS
from .records import COLLISION_LOG_DTYPE

#: the collision log's columns stored as the value of /observables/collision_log (time is its time)
LOG_VALUE_COLUMNS = COLLISION_LOG_DTYPE.names[1:]
#: rows of the collision log written at a time
LOG_SLAB = 1 << 20

#: keys every summary carries (contract); ``None`` where not applicable
SUMMARY_KEYS = (
    "engine", "spec_hash", "mean_V", "mean_V_err", "T_r", "T_r_err", "xi", "xi_err",
    "T_g", "T_g_err", "mean_vx", "mean_vy", "eta", "eta_err", "collision_rate",
    "collision_rate_err", "disk_collision_rate", "duration", "events", "wall_seconds",
    "tau_dd", "tau_b", "tau_rd0", "tau_dr0", "regime",
    "mean_V_gas", "mean_V_gas_err", "T_r_gas", "T_r_gas_err", "eta_gas", "eta_gas_err",
    "recollision_fraction", "target_reached", "candidates",
    "collision_rate_all", "collision_rate_all_err", "recollision_fraction_err", "recollision_fraction_all",
    "collision_cut",
    # per side of the object (records.LAYER_SIDES: contact normal n_x < 0 / n_x >= 0), simulations only
    "collision_rate_left", "collision_rate_left_err", "collision_rate_right", "collision_rate_right_err",
    "recollision_fraction_left", "recollision_fraction_left_err", "recollision_fraction_right",
    "recollision_fraction_right_err",
) + LAYER_KEYS
#: the counters of a simulation's ``diagnostics["counters"]`` and what each means; a name means
#: one thing in every engine that reports it (``SHARED_COUNTERS`` in both simulations), and
#: ``events`` / ``candidates`` are also summary keys (null for the engine without them)
COUNTERS = {
    "collisions": "disk-disk collisions since t = 0",
    "object_collisions": "object-disk collisions since t = 0 (of all K test objects)",
    "bath_kicks": "bath kicks of single disks since t = 0 (EDMD: every disk once per bath interval, "
                  "and the near-object kicks; DSMC: N per kick of its split bath, none with its exact "
                  "lazy bath)",
    "near_kicks": "EDMD: kicks of the disks near the object at its finer interval (among bath_kicks)",
    "events": "EDMD: events popped from the calendar (collisions, stale candidates, cell crossings, "
              "region updates, kicks)",
    "cell_crossings": "EDMD: cell crossings", "invalidated": "EDMD: stale disk-disk candidates popped",
    "tc_activations": "EDMD: collisions made elastic by the TC guard",
    "region_updates": "EDMD: moves of the object's region of interest",
    "clock_shifts": "EDMD: shifts of the internal clock",
    "swaps": "EDMD: velocity exchanges of the swap control ([edmd] molecular_chaos = \"swap\")",
    "swap_failures": "EDMD: object collisions after which the swap control found no far disk leaving",
    "candidates": "DSMC: candidate events of the uniformised process (disk-disk and object, accepted or not)",
    "disk_candidates": "DSMC: disk-disk candidates", "object_candidates": "DSMC: object candidates",
    "disk_violations": "DSMC: disk-disk candidates above their majorant",
    "object_violations": "DSMC: object candidates above their majorant",
    "rebases": "DSMC: rebases of the lazy bath (its sums recomputed, the OU reference moved)",
}
SHARED_COUNTERS = ("collisions", "object_collisions", "bath_kicks")
#: the keys of a simulation's diagnostics, the same in both engines
#: (``mean_vx_variance``: Var(u) of the gas's mean x-velocity over the window, velocity^2)
DIAGNOSTICS_KEYS = ("counters", "knobs", "checks", "interrupted", "resumed", "warnings", "seconds",
                    "mean_vx_variance")
#: the gas-frame keys and the lab-frame keys they equal for a gas at rest (theory engines)
GAS_FRAME_KEYS = {"mean_V_gas": "mean_V", "T_r_gas": "T_r", "eta_gas": "eta"}

@dataclass
class Histogram:
    """Time-weighted probability density P(V) on bins ``edges`` (density in 1/velocity)."""

    edges: np.ndarray
    density: np.ndarray


@dataclass
class TransitionRates:
    """W(V|V'): rate density of jumps from V' (bins ``edges_from``) to V (bins ``edges_to``).

    ``rate[i, j]`` is in 1/(time x velocity): jumps per unit time spent at V' in bin i, per
    unit V in bin j (paper eq. "trate"). Simulations also give ``counts[i, j]`` and the time
    spent in each V' bin, ``time_at[i]``; theory engines leave them ``None``.
    """

    edges_from: np.ndarray
    edges_to: np.ndarray
    rate: np.ndarray
    counts: np.ndarray | None = None
    time_at: np.ndarray | None = None


def jsonable(value):
    """``value`` with numpy arrays and scalars, tuples and paths turned into plain JSON types."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    return value


def _json_safe(value):
    """NaN and inf become None so the output is strict JSON."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_json_safe(v) for v in value]
    return value


@dataclass
class RunResult:
    """The outcome of one engine run on one spec."""

    engine: str
    spec: object                         #: the resolved granratchet_md.spec.Spec
    seed: int | None
    summary: dict
    series: dict = field(default_factory=dict)
    collision_log: np.ndarray | None = None
    p_V: Histogram | None = None
    W: TransitionRates | None = None
    diagnostics: dict = field(default_factory=dict)
    frames: dict | None = None           #: optional {"time", "disks" (k, N, 2), "object" (k, 2)}

    def __post_init__(self):
        missing = [k for k in SUMMARY_KEYS if k not in self.summary]
        if missing:
            raise ValueError(f"summary lacks the keys {missing}")

    # ------------------------------------------------------------------ JSON
    def summary_dict(self) -> dict:
        """Summary plus seed, package version and diagnostics, JSON-ready (NaN -> null)."""
        out = {k: jsonable(v) for k, v in self.summary.items()}
        out["seed"] = self.seed
        out["version"] = __version__
        out["diagnostics"] = jsonable(self.diagnostics)
        return _json_safe(out)

    def to_json(self, **kwargs) -> str:
        """The summary as one JSON object (strict JSON)."""
        return json.dumps(self.summary_dict(), allow_nan=False, **kwargs)

    # ------------------------------------------------------------------ H5MD
    def write_h5md(self, path, *, author: str = "granratchet user", lean: bool = False) -> Path:
        """Write an H5MD 1.1 file atomically (temporary name, then rename); arrays are
        gzip-compressed. ``lean``: what the report needs, for sweeps: no collision log of the
        object, series values as float32 (7 digits: far below any statistical error; the
        summary comes from the float64 values); the summary, P(V) and W are the same."""
        import h5py

        path = Path(path)
        # HDF5 1.10 object headers: a sweep's small files are ~40 % smaller than in the 1.8 format
        with atomic_path(path) as tmp, h5py.File(tmp, "w", libver=("v110", "latest")) as f:
            h5 = f.create_group("h5md")
            h5.attrs["version"] = np.array([1, 1])
            f.create_group("h5md/author").attrs["name"] = author
            creator = f.create_group("h5md/creator")
            creator.attrs["name"] = "granratchet"
            creator.attrs["version"] = __version__
            par = f.create_group("parameters")
            par.attrs["spec"] = self.spec.to_toml()
            par.attrs["spec_hash"] = self.spec.spec_hash
            par.attrs["engine"] = self.engine
            par.attrs["seed"] = -1 if self.seed is None else int(self.seed)
            par.attrs["package_version"] = __version__
            obs = f.create_group("observables")
            times, shared = self.series.get("time"), None
            for name, values in self.series.items():
                if name == "time":
                    continue
                shared = _time_series(obs, name, _series_values(values, lean), times, shared)
            if self.collision_log is not None and not lean:
                _write_collision_log(obs, self.collision_log)
            if "time" in self.series:
                if shared is None:
                    obs.create_dataset("sample_time", data=np.asarray(times, dtype=float), **_compressed(len(times)))
                else:
                    obs["sample_time"] = shared["time"]
            if self.frames is not None:
                _write_frames(f, self.frames, self.spec)
            gr = f.create_group("granratchet")
            gr.attrs["summary"] = json.dumps(jsonable(self.summary))
            gr.attrs["diagnostics"] = json.dumps(jsonable(self.diagnostics))
            if self.p_V is not None:
                g = gr.create_group("P_V")
                g["edges"], g["density"] = self.p_V.edges, self.p_V.density
            if self.W is not None:
                g = gr.create_group("W")
                for name in ("edges_from", "edges_to", "rate", "counts", "time_at"):
                    if getattr(self.W, name) is not None:
                        data = np.asarray(getattr(self.W, name))
                        g.create_dataset(name, data=data, **_compressed(data.size))
        return path

    @classmethod
    def read_h5md(cls, path) -> "RunResult":
        """Read a file written by :meth:`write_h5md`."""
        import h5py

        from .spec import Spec

        with h5py.File(path, "r") as f:
            par = f["parameters"].attrs
            spec = Spec.from_toml(_str(par["spec"]), source=str(path))
            seed = int(par["seed"])
            obs = f["observables"]
            series = {}
            if "sample_time" in obs:
                series["time"] = obs["sample_time"][()]
            for name in obs:
                if name in ("collision_log", "sample_time"):
                    continue
                value = obs[name]["value"][()]
                series[name] = value.astype(np.float64) if value.dtype == np.float32 else value
            log = None
            if "collision_log" in obs:
                value = obs["collision_log/value"][()]
                log = np.zeros(len(value), dtype=COLLISION_LOG_DTYPE)
                log["time"] = obs["collision_log/time"][()]
                columns = [_str(c) for c in obs["collision_log/value"].attrs["columns"]]
                for k, name in enumerate(columns):
                    log[name] = value[:, k]
                for name in set(LOG_VALUE_COLUMNS) - set(columns):   # a file of an older log layout
                    if log.dtype[name].kind == "f":
                        log[name] = np.nan
            gr = f["granratchet"]
            p_V = Histogram(gr["P_V/edges"][()], gr["P_V/density"][()]) if "P_V" in gr else None
            W = None
            if "W" in gr:
                g = gr["W"]
                W = TransitionRates(*(g[n][()] for n in ("edges_from", "edges_to", "rate")),
                                    counts=g["counts"][()] if "counts" in g else None,
                                    time_at=g["time_at"][()] if "time_at" in g else None)
            frames = _read_frames(f) if "particles" in f else None
            summary = json.loads(_str(gr.attrs["summary"]))
            summary.update({k: None for k in SUMMARY_KEYS if k not in summary})   # a file of an older summary
            return cls(engine=_str(par["engine"]), spec=spec, seed=None if seed < 0 else seed,
                       summary=summary, series=series,
                       collision_log=log, p_V=p_V, W=W,
                       diagnostics=json.loads(_str(gr.attrs["diagnostics"])), frames=frames)


def _str(x) -> str:
    return x.decode() if isinstance(x, bytes) else str(x)


def _series_values(values, lean: bool) -> np.ndarray:
    """A series as stored: float64 values as float32 in a lean file, anything else as it is."""
    values = np.asarray(values)
    return values.astype(np.float32) if lean and values.dtype == np.float64 else values


def _time_series(parent, name, value, times, shared=None):
    """H5MD time-dependent group ``name`` (step, time, value); its step and time are hard links
    to those of ``shared`` (an earlier group with as many samples), as H5MD allows."""
    g = parent.create_group(name)
    n = len(value)
    if times is not None and len(times) != n:
        raise ValueError(f"series {name!r} has {n} values for {len(times)} times")
    if shared is not None and len(shared["step"]) == n:
        g["step"], g["time"] = shared["step"], shared["time"]
    else:
        g.create_dataset("step", data=np.arange(n, dtype=np.int64), **_compressed(n))
        g.create_dataset("time", data=np.asarray(times, dtype=float) if times is not None else np.arange(n, dtype=float),
                         **_compressed(n))
    g.create_dataset("value", data=value, **_compressed(np.size(value)))
    return g


def _write_collision_log(parent, log) -> None:
    """/observables/collision_log (step, time, value with the columns ``LOG_VALUE_COLUMNS``),
    written in slabs of ``LOG_SLAB`` rows: a log kept on disk (memory-mapped) is never held whole
    in memory."""
    n, columns = len(log), list(LOG_VALUE_COLUMNS)
    g = parent.create_group("collision_log")
    step = g.create_dataset("step", shape=(n,), dtype=np.int64, **_compressed(n))
    time = g.create_dataset("time", shape=(n,), dtype=float, **_compressed(n))
    value = g.create_dataset("value", shape=(n, len(columns)), dtype=float, **_compressed(n * len(columns)))
    for a in range(0, n, LOG_SLAB):
        rows = np.asarray(log[a:a + LOG_SLAB])
        b = a + len(rows)
        step[a:b] = np.arange(a, b, dtype=np.int64)
        time[a:b] = rows["time"]
        value[a:b] = np.column_stack([rows[name].astype(float) for name in columns])
    value.attrs["columns"] = columns


def _compressed(size: int) -> dict:
    """h5py's built-in gzip filter (with byte shuffling) for arrays of at least 256 numbers."""
    return {"compression": "gzip", "compression_opts": 4, "shuffle": True} if size >= 256 else {}


def _write_frames(f, frames, spec):
    for name, key in (("gas", "disks"), ("object", "object")):
        if frames.get(key) is None:
            continue
        g = f.create_group(f"particles/{name}")
        box = g.create_group("box")
        box.attrs["dimension"] = 2
        box.attrs["boundary"] = ["periodic", "periodic"]
        box["edges"] = np.asarray(spec.gas.box, dtype=float)
        _time_series(g, "position", np.asarray(frames[key], dtype=float), frames["time"])


def _read_frames(f) -> dict:
    frames = {}
    for name, key in (("gas", "disks"), ("object", "object")):
        if f"particles/{name}/position" in f:
            frames[key] = f[f"particles/{name}/position/value"][()]
            frames["time"] = f[f"particles/{name}/position/time"][()]
    return frames


def empty_summary(engine: str, spec) -> dict:
    """A summary with every contract key present and ``None`` values (engines fill it)."""
    summary = dict.fromkeys(SUMMARY_KEYS)
    summary["engine"] = engine
    summary["spec_hash"] = spec.spec_hash
    return summary


def gas_at_rest(summary: dict) -> dict:
    """``summary`` with the gas-frame keys equal to their lab values (a theory's gas is at rest)."""
    for gas_key, lab_key in GAS_FRAME_KEYS.items():
        summary[gas_key] = summary[lab_key]
        summary[f"{gas_key}_err"] = summary.get(f"{lab_key}_err")
    return summary
