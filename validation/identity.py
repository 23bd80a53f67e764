"""The identity keys of a stored run, in one place.

Three keys name what a run is, each a sha256 of a canonical form of the resolved spec:

* ``spec.spec_hash`` (:attr:`granratchet_md.spec.Spec.spec_hash`): the whole spec, floats to 12
  significant digits. It names a run directory and seeds the run (:func:`validation.sweep.run_seed`).
* :func:`physics_key`: the spec with ``[run]``, ``[edmd]`` and ``[dsmc]`` at their defaults. Runs
  of different length, seed or engine knobs on the same system share it, so they are compared
  with each other (a ladder point, a regime-map point).
* :func:`size_free_key`: the physics up to the system's size (``gas.n_disks`` and ``gas.box``
  replaced by the packing fraction and the aspect ratio, to 9 digits). The runs of one
  N -> infinity limit share it.
"""

from __future__ import annotations

import hashlib
import json

from granratchet_md.spec import Spec, load_spec

#: the sections that do not change the physics of a spec
ENGINE_SECTIONS = ("run", "edmd", "dsmc")


def _physics(spec: Spec) -> dict:
    return {k: v for k, v in spec.to_dict().items() if k not in ENGINE_SECTIONS}


def physics_key(spec: Spec) -> str:
    """Hash of the physics of a spec: its spec_hash with [run], [edmd], [dsmc] at their defaults."""
    return load_spec(_physics(spec)).spec_hash


def size_free_key(spec: Spec) -> str:
    """Hash of a system up to its size: its physics with ``gas.n_disks`` and ``gas.box`` replaced
    by the packing fraction and the aspect ratio (to 9 digits), so the runs of one limit share it."""
    data = _physics(spec)
    data["gas"] = {k: v for k, v in data["gas"].items() if k not in ("n_disks", "box")}
    data["gas"]["packing_fraction"] = float(f"{spec.gas.packing_fraction:.9g}")
    data["gas"]["aspect"] = float(f"{spec.gas.box[0] / spec.gas.box[1]:.9g}")
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()
