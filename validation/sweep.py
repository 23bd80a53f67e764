"""Parameter sweeps: a base spec, a grid over dotted spec fields, engines and replicas.

A sweep runs through any `concurrent.futures.Executor` (a local spawn process pool, or a Dask
cluster through `Client(address).get_executor(pure=False)`), always on the same code path:
the parent submits one task per (point, engine, replica), writes every result the moment it
arrives, and skips on a rerun every run that is already on disk.

Seeds never depend on scheduling: the seed of a run is drawn from
``numpy.random.SeedSequence(base_seed, spawn_key=(point_word, replica))`` where ``point_word``
is derived from the point's spec hash, so the same spec and replica always get the same seed,
whatever the worker count, the order of completion, or the position of the point in the grid.

Layout of an output directory::

    DIR/sweep.json                                  the sweep: definition, points, versions
    DIR/runs/<spec_hash>/<engine>/r<k>.h5           the RunResult (H5MD), written first
    DIR/runs/<spec_hash>/<engine>/r<k>.json         summary + seed + timing; marks the run done
    DIR/runs/<spec_hash>/<engine>/r<k>.error.json   a failed run (retried by a rerun)
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import hashlib
import importlib
import itertools
import json
import multiprocessing
import os
import platform
import socket
import subprocess
import sys
import time
import tomllib
import traceback
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from granratchet_md.files import write_text
from granratchet_md.progress import Progress
from granratchet_md.spec import Spec, SpecError, load_spec

SWEEP_KEYS = ("name", "base", "set", "grid", "engines", "replicas", "base_seed")


@dataclass(frozen=True)
class Point:
    """One spec of a sweep; `label` holds the swept field values that define it."""

    label: dict
    spec: Spec

    @property
    def key(self) -> str:
        return self.spec.spec_hash


@dataclass(frozen=True)
class Sweep:
    """A list of points, each run by every engine `replicas` times, seeded from `base_seed`."""

    name: str
    points: tuple
    engines: tuple
    replicas: int = 1
    base_seed: int = 0
    definition: dict = field(default_factory=dict)

    def tasks(self):
        """All (point, engine, replica) triples, in a fixed order."""
        return [(p, e, r) for p in self.points for e in self.engines for r in range(self.replicas)]


@dataclass
class SweepOutcome:
    """What one call of `run_sweep` did: runs executed, skipped (already on disk), failed."""

    out_dir: Path
    executed: list = field(default_factory=list)
    skipped: list = field(default_factory=list)
    failed: list = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.failed


def run_seed(base_seed: int, spec_hash: str, replica: int) -> int:
    """Seed of one run: SeedSequence(base_seed) indexed by (point, replica); a 63-bit int."""
    point_word = int.from_bytes(hashlib.sha256(spec_hash.encode()).digest()[:4], "little")
    sequence = np.random.SeedSequence(int(base_seed), spawn_key=(point_word, int(replica)))
    return int(sequence.generate_state(1, np.uint64)[0] >> np.uint64(1))


def _require(table: dict, key: str, kind, where: str):
    if key not in table:
        raise SpecError(f"{where}.{key}", "missing")
    value = table[key]
    if not isinstance(value, kind) or isinstance(value, bool) and kind is not bool:
        raise SpecError(f"{where}.{key}", f"has the wrong type ({type(value).__name__})")
    return value


def apply_overrides(spec: Spec, overrides: dict) -> Spec:
    """Spec with the dotted fields of `overrides` replaced together (validated once, by Spec.replace)."""
    if not isinstance(overrides, dict):
        raise SpecError("set", f"must be a table of dotted field = value, got {overrides!r}")
    return spec.replace(dict(overrides)) if overrides else spec


def grid_points(base: Spec, grid: dict) -> list:
    """Cartesian product of `grid` (dotted field -> list of values) applied to `base`."""
    names = list(grid)
    points = []
    for values in itertools.product(*(grid[n] for n in names)):
        label = dict(zip(names, values))
        points.append(Point(label=label, spec=apply_overrides(base, label)))
    return points


def load_base(base, base_dir: Path | None = None) -> Spec:
    """Base spec of a sweep: a preset name, a TOML path (relative to the sweep file) or a table."""
    if isinstance(base, str) and base_dir is not None and base.endswith(".toml"):
        path = Path(base)
        base = str(path if path.is_absolute() else base_dir / path)
    return load_spec(base)


def read_definition(source, kind: str) -> tuple[dict, Path | None, str]:
    """``(definition, base_dir, where)`` of a sweep or map given as a TOML path or a dict.

    ``base_dir`` (the file's folder, None for a dict) resolves relative spec paths; ``where``
    names the source in error messages.
    """
    if not isinstance(source, (str, Path)):
        return dict(source), None, kind
    path = Path(source)
    if not path.is_file():
        raise SpecError(str(path), f"{kind} file not found")
    try:
        definition = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(str(path), f"not valid TOML: {exc}") from None
    return definition, path.parent, str(path)


def load_sweep(source, *, engines=None) -> Sweep:
    """Sweep from a TOML path or a dict with keys name, base, set, grid, engines, replicas, base_seed.

    `base` is a preset name, a spec TOML path or an inline spec table; `set` holds dotted
    overrides applied to every point; `grid` maps dotted fields to lists of values.
    `engines` (if given) replaces the file's engine list.
    """
    definition, base_dir, where = read_definition(source, "sweep")
    unknown = sorted(set(definition) - set(SWEEP_KEYS))
    if unknown:
        raise SpecError(where, f"unknown key(s) {unknown}; allowed: {list(SWEEP_KEYS)}")
    if "base" not in definition:
        raise SpecError(f"{where}.base", "missing")
    base = apply_overrides(load_base(definition["base"], base_dir), definition.get("set", {}))
    grid = definition.get("grid", {})
    if not isinstance(grid, dict):
        raise SpecError(f"{where}.grid", "must be a table of field = [values]")
    for name, values in grid.items():
        if not isinstance(values, list) or not values:
            raise SpecError(f"{where}.grid.{name}", "must be a non-empty list of values")
    engine_list = list(engines) if engines else _require(definition, "engines", list, where)
    if not engine_list or not all(isinstance(e, str) for e in engine_list):
        raise SpecError(f"{where}.engines", "must be a non-empty list of engine names")
    replicas = definition.get("replicas", 1)
    if not isinstance(replicas, int) or isinstance(replicas, bool) or replicas < 1:
        raise SpecError(f"{where}.replicas", "must be a positive integer")
    base_seed = definition.get("base_seed", 0)
    if not isinstance(base_seed, int) or isinstance(base_seed, bool) or base_seed < 0:
        raise SpecError(f"{where}.base_seed", "must be a non-negative integer")
    return Sweep(
        name=str(definition.get("name", Path(where).stem)),
        points=tuple(grid_points(base, grid)),
        engines=tuple(engine_list),
        replicas=replicas,
        base_seed=base_seed,
        definition=definition,
    )


def physics_key(spec: Spec) -> str:
    """Hash of the physics of a spec: its spec_hash with [run], [edmd], [dsmc] at their defaults.

    Runs of different length, seed or engine knobs on the same system share it, so they are
    compared with each other.
    """
    data = {k: v for k, v in spec.to_dict().items() if k not in ("run", "edmd", "dsmc")}
    return load_spec(data).spec_hash


def resolve_engine(name: str):
    """Run function of an engine: a name of granratchet_md.engines, or 'module:function'."""
    if ":" in name:
        module, _, function = name.partition(":")
        return getattr(importlib.import_module(module), function)
    from granratchet_md.engines import get_engine

    return get_engine(name)


def execute_run(spec: Spec, engine: str, seed: int):
    """Worker task: run one engine on one spec; never raises (errors come back as text)."""
    start = time.perf_counter()
    try:
        result = resolve_engine(engine)(spec, seed=seed, progress=False)
        if result.diagnostics.get("interrupted"):
            raise KeyboardInterrupt("the run was interrupted: its partial result is not stored")
    except (Exception, KeyboardInterrupt) as exc:  # recorded: one failing point does not stop the others
        return {
            "status": "error",
            "error": f"{type(exc).__name__}: {exc}",
            "traceback": traceback.format_exc(),
            "host": socket.gethostname(),
            "wall_seconds": time.perf_counter() - start,
        }
    return {
        "status": "ok",
        "result": result,
        "host": socket.gethostname(),
        "wall_seconds": time.perf_counter() - start,
    }


def run_dir(out_dir: Path, spec_hash: str, engine: str) -> Path:
    """Directory holding the replicas of one (point, engine); engine names made path-safe."""
    return Path(out_dir) / "runs" / spec_hash / engine.replace(":", "_").replace("/", "_")


def write_json(path: Path, data) -> None:
    """``data`` as indented JSON, written atomically."""
    write_text(path, json.dumps(data, indent=1, default=_jsonable))


def _jsonable(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def versions() -> dict:
    """Versions of the interpreter and the packages that produce the numbers."""
    import granratchet_md
    import numba
    import scipy

    source = Path(granratchet_md.__file__).resolve().parents[1]
    commit = None
    if (source / ".git").exists():  # a source checkout (an installed wheel has no commit)
        commit = subprocess.run(["git", "-C", str(source), "describe", "--always", "--dirty"],
                                capture_output=True, text=True, timeout=10).stdout.strip() or None
    return {
        "granratchet": granratchet_md.__version__,
        "git": commit,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "numba": numba.__version__,
        "platform": platform.platform(),
    }


def write_manifest(sweep: Sweep, out_dir: Path) -> None:
    """DIR/sweep.json: the definition, each point's label and resolved spec, and versions.

    A directory that already holds a sweep keeps it: points and engines are merged (so runs
    of an earlier call stay visible to `load_runs`), earlier definitions are kept; a different
    base_seed is refused, since stored runs would not match their seeds.
    """
    path = Path(out_dir) / "sweep.json"
    points = {p.key: {"spec_hash": p.key, "label": p.label, "spec": p.spec.to_dict()} for p in sweep.points}
    engines, replicas, earlier = list(sweep.engines), sweep.replicas, []
    if path.is_file():
        old = json.loads(path.read_text())
        if old["base_seed"] != sweep.base_seed:
            raise SpecError("base_seed", f"{out_dir} holds runs with base_seed {old['base_seed']}, not "
                            f"{sweep.base_seed}: use another output directory")
        points = {p["spec_hash"]: p for p in old["points"]} | points
        engines = list(dict.fromkeys(old["engines"] + engines))
        replicas = max(old["replicas"], replicas)
        earlier = old.get("earlier_definitions", [])
        if old["definition"] != sweep.definition:
            earlier.append(old["definition"])
    manifest = {
        "name": sweep.name,
        "definition": sweep.definition,
        "earlier_definitions": earlier,
        "engines": engines,
        "replicas": replicas,
        "base_seed": sweep.base_seed,
        "points": list(points.values()),
        "versions": versions(),
    }
    write_json(path, manifest)


def _record_paths(out_dir: Path, point: Point, engine: str, replica: int):
    directory = run_dir(out_dir, point.key, engine)
    return directory / f"r{replica}.json", directory / f"r{replica}.h5", directory / f"r{replica}.error.json"


def _store(out_dir: Path, point: Point, engine: str, replica: int, seed: int, outcome: dict) -> bool:
    """Write one finished task (result or error) atomically; True if it succeeded."""
    done, h5, error = _record_paths(out_dir, point, engine, replica)
    done.parent.mkdir(parents=True, exist_ok=True)
    record = {
        "engine": engine,
        "spec_hash": point.key,
        "replica": replica,
        "seed": seed,
        "label": point.label,
        "host": outcome["host"],
        "wall_seconds": outcome["wall_seconds"],
        "finished_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    if outcome["status"] == "ok":
        result = outcome["result"]
        result.write_h5md(h5)
        record["summary"] = json.loads(result.to_json())
        write_json(done, record)
        error.unlink(missing_ok=True)
        return True
    record["error"] = outcome["error"]
    record["traceback"] = outcome["traceback"]
    write_json(error, record)
    return False


def _warm(pending: list) -> None:
    """Compile (and cache) every pending engine's numba kernels in the parent on a short run."""
    for engine in dict.fromkeys(e for _, e, _ in pending):
        point = next(p for p, e, _ in pending if e == engine)
        try:
            short = apply_overrides(point.spec, {"run.duration": 10 * point.spec.run.sample_interval,
                                                 "run.equilibration": 0.0})
            resolve_engine(engine)(short, seed=0, progress=False)
        except Exception as exc:  # the real runs record the error; warming is an optimisation
            print(f"warm-up of engine {engine!r} failed ({type(exc).__name__}: {exc})", file=sys.stderr)


@contextlib.contextmanager
def open_executor(workers: int | None = None, scheduler: str | None = None):
    """A local spawn process pool with `workers` processes, or the executor of a Dask cluster."""
    if scheduler is not None:
        try:
            from distributed import Client
        except ImportError:
            raise SpecError("--scheduler", "needs dask.distributed: pip install 'granratchet[dask]'") from None
        with Client(scheduler) as client:
            yield client.get_executor(pure=False)
        return
    context = multiprocessing.get_context("spawn")
    with cf.ProcessPoolExecutor(max_workers=workers or os.cpu_count(), mp_context=context) as pool:
        yield pool


def run_sweep(
    sweep: Sweep,
    out_dir,
    *,
    executor: cf.Executor | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool | None = None,
    warm: bool = True,
) -> SweepOutcome:
    """Run every (point, engine, replica) of `sweep` not yet on disk under `out_dir`.

    `executor`: any concurrent.futures.Executor; otherwise one is opened by `open_executor`
    (local spawn pool of `workers`, or Dask at `scheduler`). Results are written as they
    complete; failures are recorded and the others go on. `progress`: points done
    (granratchet_md.progress.Progress; False: silent).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_manifest(sweep, out_dir)
    outcome = SweepOutcome(out_dir=out_dir)
    pending = []
    for task in sweep.tasks():
        if _record_paths(out_dir, *task)[0].is_file():
            outcome.skipped.append(task)
        else:
            pending.append(task)
    left = {}
    for point, _, _ in pending:
        left[point.key] = left.get(point.key, 0) + 1
    bar = Progress(len(sweep.points), initial=len(sweep.points) - len(left), label=sweep.name,
                   unit="point", enabled=progress)
    with bar:
        if not pending:
            return outcome
        if warm:
            _warm(pending)
        with contextlib.ExitStack() as stack:
            if executor is None:
                executor = stack.enter_context(open_executor(workers, scheduler))
            futures = {}
            for point, engine, replica in pending:
                seed = run_seed(sweep.base_seed, point.key, replica)
                future = executor.submit(execute_run, point.spec, engine, seed)
                futures[future] = (point, engine, replica, seed)
            try:
                _collect(sweep, futures, out_dir, outcome, left, bar)
            except KeyboardInterrupt:  # finished runs are on disk; drop what has not started
                for future in futures:
                    future.cancel()
                raise
    return outcome


def _collect(sweep: Sweep, futures: dict, out_dir: Path, outcome: SweepOutcome, left: dict, bar) -> None:
    """Store every task's result as it completes; count a point on the bar when all its runs are done."""
    for future in cf.as_completed(futures):
        point, engine, replica, seed = futures[future]
        try:
            result = future.result()
        except Exception as exc:  # the executor itself failed (e.g. a worker died)
            result = {
                "status": "error",
                "error": f"{type(exc).__name__}: {exc}",
                "traceback": traceback.format_exc(),
                "host": "",
                "wall_seconds": float("nan"),
            }
        task = (point, engine, replica)
        if _store(out_dir, point, engine, replica, seed, result):
            outcome.executed.append(task)
        else:
            outcome.failed.append(task)
            bar.write(f"{sweep.name}: {engine} failed on {point.label or point.key}: {result['error']}")
        left[point.key] -= 1
        if left[point.key] == 0:
            bar.update(bar.done + 1)


@dataclass(frozen=True)
class RunRecord:
    """One stored run: its sweep, label, engine, replica, seed, summary and timing."""

    sweep: str
    spec_hash: str
    physics_key: str
    object_mass: float | None
    label: dict
    engine: str
    replica: int
    seed: int
    summary: dict
    wall_seconds: float
    h5_path: Path

    def load_result(self):
        """The full RunResult (histograms, W, log) from its H5MD file."""
        from granratchet_md.results import RunResult

        return RunResult.read_h5md(self.h5_path)


def load_runs(out_dir) -> tuple:
    """(records, errors, manifests) of every sweep.json found under `out_dir` (recursively)."""
    records, errors, manifests = [], [], []
    seen = set()  # the same run stored by two sweeps (same spec, engine and seed) counts once
    for manifest_path in sorted(Path(out_dir).rglob("sweep.json")):
        manifest = json.loads(manifest_path.read_text())
        manifest["path"] = str(manifest_path.parent)
        manifests.append(manifest)
        base = manifest_path.parent
        for point in manifest["points"]:
            spec = load_spec(point["spec"])
            physics = physics_key(spec)
            object_mass = None if spec.object is None else spec.object.mass
            for engine in manifest["engines"]:
                for replica in range(manifest["replicas"]):
                    directory = run_dir(base, point["spec_hash"], engine)
                    done = directory / f"r{replica}.json"
                    failed = directory / f"r{replica}.error.json"
                    if done.is_file():
                        data = json.loads(done.read_text())
                        if (point["spec_hash"], engine, data["seed"]) in seen:
                            continue
                        seen.add((point["spec_hash"], engine, data["seed"]))
                        records.append(
                            RunRecord(
                                sweep=manifest["name"],
                                spec_hash=point["spec_hash"],
                                physics_key=physics,
                                object_mass=object_mass,
                                label=point["label"],
                                engine=engine,
                                replica=replica,
                                seed=data["seed"],
                                summary=data["summary"],
                                wall_seconds=data["wall_seconds"],
                                h5_path=directory / f"r{replica}.h5",
                            )
                        )
                    elif failed.is_file():
                        errors.append(json.loads(failed.read_text()) | {"sweep": manifest["name"]})
    return records, errors, manifests
