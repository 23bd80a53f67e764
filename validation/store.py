"""What a sweep stores, and reading it back: one directory per sweep, one file pair per run.

Layout of an output directory::

    DIR/sweep.json                                  the sweep: definition, points, versions
    DIR/runs/<spec_hash>/<engine>/r<k>.h5           the RunResult (H5MD, compressed; lean: no
                                                    collision log, float32 series, unless
                                                    keep_logs), written first
    DIR/runs/<spec_hash>/<engine>/r<k>.json         summary + seed + timing; marks the run done
    DIR/runs/<spec_hash>/<engine>/r<k>.error.json   a failed run (retried by a rerun)

Every file is written atomically (:func:`granratchet_md.files.atomic_path`), by the parent
process only, so workers need no shared file system and a killed sweep loses only runs in flight.
"""

from __future__ import annotations

import json
import platform
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from granratchet_md.files import write_text
from granratchet_md.results import RunResult, jsonable
from granratchet_md.spec import Spec, SpecError, load_spec

from .identity import physics_key
from .sweep import Point, Sweep


def run_dir(out_dir: Path, spec_hash: str, engine: str) -> Path:
    """Directory holding the replicas of one (point, engine); engine names made path-safe."""
    return Path(out_dir) / "runs" / spec_hash / engine.replace(":", "_").replace("/", "_")


def write_json(path: Path, data) -> None:
    """``data`` as indented JSON, written atomically."""
    write_text(path, json.dumps(jsonable(data), indent=1))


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


def record_paths(out_dir: Path, point: Point, engine: str, replica: int):
    """(done, result, error) paths of one run: ``r<k>.json``, ``r<k>.h5``, ``r<k>.error.json``."""
    directory = run_dir(out_dir, point.key, engine)
    return directory / f"r{replica}.json", directory / f"r{replica}.h5", directory / f"r{replica}.error.json"


def store_run(out_dir: Path, point: Point, engine: str, replica: int, seed: int, outcome: dict,
              keep_log: bool = False) -> bool:
    """Write one finished task (result or error) atomically; True if it succeeded. The file is
    lean (no collision log, float32 series: RunResult.write_h5md) unless ``keep_log``."""
    done, h5, error = record_paths(out_dir, point, engine, replica)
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
        result.write_h5md(h5, lean=not keep_log)
        record["summary"] = json.loads(result.to_json())
        write_json(done, record)
        error.unlink(missing_ok=True)
        return True
    record["error"] = outcome["error"]
    record["traceback"] = outcome["traceback"]
    write_json(error, record)
    return False


@dataclass(frozen=True)
class RunRecord:
    """One stored run: its sweep, label, engine, replica, seed, summary and timing."""

    sweep: str
    spec_hash: str
    physics_key: str
    object_mass: float | None
    spec: Spec
    label: dict
    engine: str
    replica: int
    seed: int
    summary: dict
    wall_seconds: float
    h5_path: Path

    def load_result(self):
        """The full RunResult (histograms, W, log) from its H5MD file."""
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
                    done, h5, failed = (directory / f"r{replica}{ext}" for ext in (".json", ".h5", ".error.json"))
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
                                spec=spec,
                                label=point["label"],
                                engine=engine,
                                replica=replica,
                                seed=data["seed"],
                                summary=data["summary"],
                                wall_seconds=data["wall_seconds"],
                                h5_path=h5,
                            )
                        )
                    elif failed.is_file():
                        errors.append(json.loads(failed.read_text()) | {"sweep": manifest["name"]})
    return records, errors, manifests
