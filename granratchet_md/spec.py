"""The input schema shared by every engine (DESIGN.md, "Input schema (contract)").

A spec is one TOML file (or the same nested dict) with the tables ``[gas]``, ``[bath]``,
``[object]`` (optional: gas only), ``[run]``, ``[edmd]`` and ``[dsmc]``. :func:`load_spec`
validates it completely before anything runs and resolves the exclusive alternatives to one
canonical form:

* ``gas.box = [Lx, Ly]`` or ``gas.packing_fraction`` (a square box with
  ``phi = N pi sigma^2 / (4 A)``; the object's area is not subtracted) -> ``box``;
* ``object.mass`` or ``object.mass_ratio`` (``eps^2 = m / M``) -> ``mass``;
* ``bath.relaxation_time = "inf"`` (or TOML ``inf``) switches the bath off.

Every rejection raises :class:`SpecError` naming the dotted field. Units are reduced
(m = sigma = T_b = 1 by default) but every quantity is a field.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import tomllib
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import tomli_w

from .fields import (SpecError, apex, auto_or_non_negative, chaos_control, optional_true, auto_or_positive, auto_or_positive_or_inf, boolean, box_pair,
                     majorant_bound, non_negative, optional_positive, positive, positive_int, positive_or_inf, restitution,
                     schema_field, seed_int, shape_name, suggest, vertex_list)
from .presets import preset_description, preset_names, preset_text

__all__ = ["Spec", "SpecError", "load_spec", "preset_description", "preset_names", "preset_text"]

#: Hard disks stop being a fluid near this packing fraction (liquid-hexatic transition,
#: phi ~ 0.70): the engines' initial placement and the kinetic theory both need a fluid.
MAX_PACKING_FRACTION = 0.70


# --------------------------------------------------------------------------- sections
@dataclass(frozen=True)
class GasSpec:
    """``[gas]``: N hard disks in a periodic box."""

    n_disks: int = schema_field(positive_int, doc="N, number of disks")
    box: tuple[float, float] = schema_field(box_pair, doc="periodic box [Lx, Ly] (or packing_fraction)")
    diameter: float = schema_field(positive, 1.0, "sigma")
    mass: float = schema_field(positive, 1.0, "m")
    restitution: float = schema_field(restitution, 1.0, "alpha_dd, disk-disk restitution")

    @property
    def area(self) -> float:
        """A = Lx Ly."""
        return self.box[0] * self.box[1]

    @property
    def number_density(self) -> float:
        """n = N / A (paper section 2)."""
        return self.n_disks / self.area

    @property
    def packing_fraction(self) -> float:
        """phi = N pi sigma^2 / (4 A)."""
        return self.n_disks * math.pi * self.diameter ** 2 / (4.0 * self.area)


@dataclass(frozen=True)
class BathSpec:
    """``[bath]``: Langevin bath of the disks (eq. "bath")."""

    temperature: float = schema_field(positive, 1.0, "T_b")
    relaxation_time: float = schema_field(positive_or_inf, math.inf, 'tau_b = 1/Gamma; "inf" = no bath')

    @property
    def enabled(self) -> bool:
        """True when the bath acts (finite tau_b)."""
        return math.isfinite(self.relaxation_time)

    @property
    def gamma(self) -> float:
        """Gamma = 1/tau_b (0 when the bath is off)."""
        return 1.0 / self.relaxation_time if self.enabled else 0.0


@dataclass(frozen=True)
class ObjectSpec:
    """``[object]``: the rigid convex body sliding along x."""

    shape: str = schema_field(shape_name, doc="triangle | isosceles | piston | polygon")
    mass: float = schema_field(positive, doc="M (or mass_ratio = eps^2 = m/M)")
    side: float | None = schema_field(positive, None, "L: side of the triangle, base of the isosceles, piston length")
    apex_angle: float | None = schema_field(apex, None, "isosceles: full apex angle 2 theta_0 in degrees")
    vertices: tuple | None = schema_field(vertex_list, None, "polygon: convex vertices [[x, y], ...]")
    vertex_radius: float = schema_field(non_negative, 0.0, "sigma_v / 2, rounding of the vertices")
    restitution_left: float = schema_field(restitution, 1.0, "alpha_1, faces with n_x < 0")
    restitution_right: float = schema_field(restitution, 1.0, "alpha_2, faces with n_x >= 0")


@dataclass(frozen=True)
class RunSpec:
    """``[run]``: what to measure."""

    duration: float = schema_field(positive, 1.0e4, "measured time after equilibration")
    equilibration: float = schema_field(non_negative, 1.0e3, "discarded time before measuring")
    sample_interval: float = schema_field(positive, 1.0, "time between samples of the gas")
    seed: int = schema_field(seed_int, 1, "seed of all random streams")
    target_error: float | None = schema_field(optional_positive, None, "stop at the first chunk where the errors "
                                              "of <V>/sqrt(T_r/M) and eta are below this; duration is then "
                                              "the maximum", optional=True)
    collision_cut: float = schema_field(non_negative, 0.05, "collision_rate and recollision_fraction count the "
                                        "object collisions approaching faster than this, in units of "
                                        "sqrt(T_b/m) (the _all keys count every one)")


@dataclass(frozen=True)
class EdmdSpec:
    """``[edmd]``: knobs of the event-driven engine (owned by granratchet_md.edmd)."""

    bath_interval: float | None = schema_field(auto_or_positive, None, 'time between OU bath kicks ("auto")')
    near_interval: float | None = schema_field(auto_or_positive_or_inf, None, 'time between OU kicks of the disks '
                                               'near the object ("auto"; "inf": none besides bath_interval)')
    near_margin: float | None = schema_field(auto_or_positive, None, 'how far beyond the object the near-object '
                                             'kicks reach, in units of sigma ("auto")')
    tc: float | None = schema_field(auto_or_non_negative, None, 'TC-model time t_c of the collapse guard ("auto")')
    cell_size: float | None = schema_field(auto_or_positive, None, 'cell side ("auto": from the density)')
    check_overlap: bool = schema_field(boolean, False, "exact overlap check after every chunk")
    frame_interval: float | None = schema_field(auto_or_positive, None, 'time between H5MD position frames ("auto" = none)')
    molecular_chaos: str | None = schema_field(chaos_control, None, 'control experiment: "swap" = after each '
                                               'object collision the hit disk exchanges its velocity with a '
                                               'far disk leaving along the contact normal (flux-weighted)',
                                               optional=True)
    swap_distance: float | None = schema_field(optional_positive, None, 'partners of the swap control lie '
                                               'farther than this from the object\'s reference point '
                                               '(length; default: the object\'s reach plus two mean free '
                                               'paths, at most 0.4 of the shorter box side)', optional=True)
    contact_layer: float = schema_field(non_negative, 0.1, 'thickness h of the contact layer over the object\'s '
                                        'flat faces whose density, temperature and normal velocity the '
                                        'summary reports, in units of sigma (0: none)')


@dataclass(frozen=True)
class DsmcSpec:
    """``[dsmc]``: knobs of the DSMC engine (owned by the dsmc package).

    By default (``bath_step = "auto"``) time is exact (uniformisation with a lazy exact OU
    bath): no time step. ``bath_step = h`` instead kicks every disk with the exact OU(h) at (k + 1/2) h (Strang
    splitting, O(h^2) bias, faster; see docs/dsmc.md for the convergence study).
    ``majorant_factor`` k sets the candidate bounds g_max = k sqrt(2 T_g/m) and
    w_max = k sqrt(T_g/m) + |u - V| (a Maxwellian exceeds them with probability exp(-k^2/2)).
    """

    enskog: bool = schema_field(boolean, False, "scale collision rates by Enskog contact values")
    majorant_factor: float = schema_field(majorant_bound, 5.0,
                                "k of the majorants (>= 3; violations are counted)")
    bath_step: float | None = schema_field(auto_or_positive, None,
                                 '"auto" = exact lazy OU bath; a number = Strang splitting step h')
    test_objects: int = schema_field(positive_int, 1, "K: 1 = the object acting on the gas; K >= 2 = K test "
                                     "objects that do not act back (the N -> infinity limit of one object)")
    gas_at_rest: bool | None = schema_field(optional_true, None, "control experiment for test objects: the gas "
                                            "starts at zero total momentum and the bath's noise is projected "
                                            "onto zero total momentum (split bath; bath_step \"auto\" = "
                                            "tau_dd(T_b)/2)", optional=True)


_SECTIONS = {"gas": GasSpec, "bath": BathSpec, "object": ObjectSpec, "run": RunSpec,
             "edmd": EdmdSpec, "dsmc": DsmcSpec}
#: exclusive alternatives: (section, canonical key, alternative key)
_EXCLUSIVE = [("gas", "box", "packing_fraction"), ("object", "mass", "mass_ratio")]
#: which optional object keys each shape takes
_SHAPE_KEYS = {"triangle": {"side"}, "isosceles": {"side", "apex_angle"}, "piston": {"side"},
               "polygon": {"vertices"}}


#: retired keys: (section, key) -> (the value that meant "off", what replaced it); files written
#: before they retired (stored sweeps) load with that value, any other is refused
_RETIRED = {("edmd", "decorrelate"): (False, 'the move-away control is retired; edmd.molecular_chaos = "swap" '
                                             "is the molecular-chaos control")}


def _build_section(name: str, cls, raw: dict) -> Any:
    if not isinstance(raw, dict):
        raise SpecError(name, f"must be a table, got {raw!r}")
    raw = dict(raw)
    for (sec, key), (off, message) in _RETIRED.items():
        if sec == name and key in raw:
            if raw.pop(key) is not off:
                raise SpecError(f"{name}.{key}", message)
    alternatives = {alt for sec, _, alt in _EXCLUSIVE if sec == name}
    valid = {f.name for f in fields(cls)} | alternatives
    for key in raw:
        if key not in valid:
            raise SpecError(f"{name}.{key}", "unknown key" + suggest(key, valid))
    for sec, canon, alt in _EXCLUSIVE:
        if sec != name:
            continue
        if canon in raw and alt in raw:
            raise SpecError(f"{name}.{canon}", f"give either {name}.{canon} or {name}.{alt}, not both")
        if canon not in raw and alt not in raw:
            raise SpecError(f"{name}.{canon}", f"missing: give {name}.{canon} or {name}.{alt}")
    if name == "gas" and "packing_fraction" in raw:
        phi = positive("gas.packing_fraction", raw.pop("packing_fraction"))
        if phi >= MAX_PACKING_FRACTION:
            raise SpecError("gas.packing_fraction",
                            f"{phi} is not reachable by a hard-disk fluid (must be < {MAX_PACKING_FRACTION})")
        n = positive_int("gas.n_disks", raw.get("n_disks"))
        sigma = positive("gas.diameter", raw.get("diameter", 1.0))
        side = math.sqrt(n * math.pi * sigma ** 2 / (4.0 * phi))
        raw["box"] = [side, side]
    if name == "object":
        if "mass_ratio" in raw:
            raw["_mass_ratio"] = positive("object.mass_ratio", raw.pop("mass_ratio"))
            raw["mass"] = 1.0  # placeholder; resolved with the gas mass in Spec.from_dict
        shape = shape_name("object.shape", raw.get("shape"))
        for key in ("side", "apex_angle", "vertices"):
            if key in raw and key not in _SHAPE_KEYS[shape]:
                raise SpecError(f"object.{key}", f"does not apply to shape {shape!r}")
        for key in _SHAPE_KEYS[shape]:
            if key not in raw:
                raise SpecError(f"object.{key}", f"required for shape {shape!r}")
    values = {}
    for f in fields(cls):
        if f.name in raw:
            values[f.name] = f.metadata["check"](f"{name}.{f.name}", raw[f.name])
        elif f.default is dataclasses.MISSING:
            raise SpecError(f"{name}.{f.name}", "missing required field")
    if "_mass_ratio" in raw:
        values["_mass_ratio"] = raw["_mass_ratio"]
    return values


@dataclass(frozen=True)
class Spec:
    """A validated, resolved spec: ``gas``, ``bath``, ``object`` (or None), ``run``, ``edmd``, ``dsmc``."""

    gas: GasSpec
    bath: BathSpec
    object: ObjectSpec | None
    run: RunSpec
    edmd: EdmdSpec
    dsmc: DsmcSpec

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_dict(cls, data: dict) -> "Spec":
        """Validate a nested dict (the TOML tables) and resolve it to canonical form."""
        if not isinstance(data, dict):
            raise SpecError("spec", f"must be a table of sections, got {type(data).__name__}")
        for key in data:
            if key not in _SECTIONS:
                raise SpecError(key, "unknown section" + suggest(key, _SECTIONS))
        if "gas" not in data:
            raise SpecError("gas", "missing required section [gas]")
        parts = {}
        for name, section_cls in _SECTIONS.items():
            if name == "object" and data.get("object") is None:
                parts[name] = None
                continue
            values = _build_section(name, section_cls, data.get(name, {}))
            if name == "object" and "_mass_ratio" in values:
                values["mass"] = parts["gas"].mass / values.pop("_mass_ratio")
            parts[name] = section_cls(**values)
        spec = cls(**parts)
        spec._check_consistency()
        return spec

    @classmethod
    def from_toml(cls, text: str, *, source: str = "spec") -> "Spec":
        """Validate TOML text; ``source`` names it in error messages."""
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise SpecError(source, f"not valid TOML: {exc}") from None
        return cls.from_dict(data)

    def _check_consistency(self) -> None:
        from .geometry import Body, BodyError  # geometry depends on nothing here; imported lazily

        gas = self.gas
        free_area = gas.area
        if self.object is not None:
            if self.object.shape == "polygon" and len(self.object.vertices) < 3:
                raise SpecError("object.vertices", f"a polygon needs at least 3 vertices, got "
                                f"{len(self.object.vertices)} (a flat body is shape = \"piston\")")
            try:
                body = Body.from_object(self.object, gas.diameter)
            except BodyError as exc:
                key = "vertices" if self.object.shape == "polygon" else "shape"
                raise SpecError(f"object.{key}", f"no convex body has this outline: {exc}") from None
            xmin, xmax, ymin, ymax = body.contact_extent
            for axis, extent, length in (("x", xmax - xmin, gas.box[0]), ("y", ymax - ymin, gas.box[1])):
                if extent >= length:
                    raise SpecError("object", f"the object with the disk radius spans {extent:.6g} along {axis}, "
                                    f"which does not fit in the box ({length:.6g})")
            free_area -= body.excluded_area
        phi_free = gas.n_disks * math.pi * gas.diameter ** 2 / 4.0 / free_area if free_area > 0 else math.inf
        if phi_free >= MAX_PACKING_FRACTION:
            raise SpecError("gas.n_disks", f"{gas.n_disks} disks of diameter {gas.diameter} fill "
                            f"{phi_free:.3g} of the free area; must be < {MAX_PACKING_FRACTION}")
        if self.dsmc.test_objects > 1 and self.object is None:
            raise SpecError("dsmc.test_objects", "test objects need an [object]")
        if self.dsmc.gas_at_rest and self.dsmc.test_objects < 2:
            raise SpecError("dsmc.gas_at_rest", "a gas held at rest needs test objects (dsmc.test_objects >= 2): "
                            "an object acting on the gas moves it")
        if self.edmd.molecular_chaos and self.object is None:
            raise SpecError("edmd.molecular_chaos", "the swap control needs an [object]")
        if self.run.sample_interval > self.run.duration:
            raise SpecError("run.sample_interval", f"{self.run.sample_interval} exceeds run.duration {self.run.duration}")

    # ------------------------------------------------------------------ derived quantities
    @property
    def mass_ratio(self) -> float | None:
        """eps^2 = m / M (None without object)."""
        return None if self.object is None else self.gas.mass / self.object.mass

    # ------------------------------------------------------------------ canonical form
    def to_dict(self) -> dict:
        """Canonical nested dict (resolved alternatives, "inf"/"auto" as strings); loads back equal."""
        out = {}
        for name in _SECTIONS:
            part = getattr(self, name)
            if part is None:
                continue
            table = {}
            for f in fields(part):
                value = getattr(part, f.name)
                if value is None and (f.metadata["optional"] or
                                      (name == "object" and f.name in ("side", "apex_angle", "vertices"))):
                    continue
                if value is None:
                    value = "auto"
                elif isinstance(value, float) and math.isinf(value):
                    value = "inf"
                elif isinstance(value, tuple):
                    value = [list(v) if isinstance(v, tuple) else v for v in value]
                table[f.name] = value
            out[name] = table
        return out

    def to_toml(self) -> str:
        """The canonical form as TOML text (written by tomli-w; loads back equal)."""
        return tomli_w.dumps(self.to_dict())

    @property
    def spec_hash(self) -> str:
        """sha256 of the canonical form (floats to 12 significant digits): equal for equivalent inputs."""
        text = json.dumps(_normalise(self.to_dict()), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    def replace(self, changes: str | dict, value: Any = None) -> "Spec":
        """New validated spec with dotted fields changed: ``spec.replace("object.restitution_right", 0.5)``
        or ``spec.replace({"gas.n_disks": 4000, "object.mass_ratio": 0.1})``.

        Works on the canonical form: setting one of two exclusive alternatives (``box`` /
        ``packing_fraction``, ``mass`` / ``mass_ratio``) drops the other; ``"object"`` = None
        removes the object.
        """
        if isinstance(changes, str):
            changes = {changes: value}
        data = self.to_dict()
        for key, val in changes.items():
            if key == "object" and val is None:
                data.pop("object", None)
                continue
            section, _, name = key.partition(".")
            if section not in _SECTIONS or not name:
                raise SpecError(key, "must be a dotted field name like 'object.restitution_right'"
                                + suggest(section, _SECTIONS))
            table = data.setdefault(section, {})
            for sec, canon, alt in _EXCLUSIVE:
                if sec == section and name in (canon, alt):
                    table.pop(alt if name == canon else canon, None)
            table[name] = val
        return Spec.from_dict(data)


def _normalise(obj):
    if isinstance(obj, dict):
        return {k: _normalise(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_normalise(v) for v in obj]
    if isinstance(obj, float):
        return float(f"{obj:.12g}")
    return obj


# --------------------------------------------------------------------------- loading
def load_spec(source: "str | Path | dict | Spec") -> Spec:
    """A validated :class:`Spec` from a preset name, a TOML path, a dict, or a Spec."""
    if isinstance(source, Spec):
        return source
    if isinstance(source, dict):
        return Spec.from_dict(source)
    path = Path(source)
    if path.suffix == ".toml" or path.exists():
        try:
            text = path.read_text()
        except OSError as exc:
            raise SpecError(str(source), f"cannot read spec file: {exc.strerror}") from None
        return Spec.from_toml(text, source=str(source))
    return Spec.from_toml(preset_text(str(source)), source=f"preset {source}")
