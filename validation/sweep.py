"""A sweep: a base spec, a grid over dotted spec fields, engines and replicas.

A sweep file (TOML, or the same dict)::

    name = "fig3"
    base = "triangle"            # preset name | spec TOML path (relative to this file) | inline table
    engines = ["moments", "dsmc"]
    replicas = 2
    base_seed = 2012
    keep_logs = false            # store runs in full: collision log, float64 series (off: lean)
    [set]                        # dotted overrides applied to every point
    "run.duration" = 2.0e4
    [grid]                       # cartesian product of dotted fields
    "object.restitution_right" = [0.3, 0.6, 0.9]

Seeds never depend on scheduling: the seed of a run is drawn from
``numpy.random.SeedSequence(base_seed, spawn_key=(point_word, replica))`` where ``point_word``
is derived from the point's spec hash, so the same spec and replica always get the same seed,
whatever the worker count, the order of completion, or the position of the point in the grid.
Running a sweep is :mod:`validation.runner`; what it stores is :mod:`validation.store`.
"""

from __future__ import annotations

import hashlib
import itertools
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from granratchet_md.spec import Spec, SpecError, load_spec

SWEEP_KEYS = ("name", "base", "set", "grid", "engines", "replicas", "base_seed", "keep_logs")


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
    keep_logs: bool = False          #: store runs in full (collision log, float64 series)

    def tasks(self):
        """All (point, engine, replica) triples, in a fixed order."""
        return [(p, e, r) for p in self.points for e in self.engines for r in range(self.replicas)]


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
        keep_logs=bool(definition.get("keep_logs", False)),
    )


