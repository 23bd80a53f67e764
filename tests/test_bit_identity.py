"""Refactoring changes no number: summaries, logs, series and checkpoints against stored values.

``tests/data/bit_identity.json`` holds, for both simulation engines with and without object and
bath, every summary value (wall time aside) and a sha256 of the collision log, the gas series
and every array of the final checkpoint. It was written by this file's ``--write`` mode
(``python -m tests.test_bit_identity --write``) at the commit it records, with the numpy
version and the SIMD extensions numpy dispatched on that machine; a change that moves any of
these numbers by one bit fails here, and the message names both environments. Rewrite it only
for a change that is meant to alter trajectories or summaries, and say so in the commit.

The numbers must not depend on the CPU: the same fingerprints are computed again in a child
process with every SIMD extension of numpy switched off (``NPY_DISABLE_CPU_FEATURES``), and
they must equal the stored ones too (summaries add in a fixed order: ``reductions``).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from granratchet_md.driver import load_checkpoint
from granratchet_md.engines import get_engine
from granratchet_md.results import SUMMARY_KEYS
from granratchet_md.spec import load_spec

ROOT = Path(__file__).parent.parent
DATA = Path(__file__).parent / "data" / "bit_identity.json"
#: series of the result that refactoring must keep (V is derived differently by design)
SERIES = ("time", "T_g", "mean_vx", "mean_vy")
#: checkpoint entries that are bookkeeping of the driver, not state
SKIP_STATE = ()

BASE = {
    "gas": {"n_disks": 300, "restitution": 0.9, "box": [70.0, 70.0]},
    "bath": {"relaxation_time": 40.0},
    "object": {"shape": "triangle", "side": 4.0, "mass_ratio": 0.5, "restitution_right": 0.4},
    "run": {"duration": 400.0, "equilibration": 50.0, "sample_interval": 2.0, "seed": 5},
}
CASES = {
    "object_bath": {},
    "object_no_bath": {"bath.relaxation_time": "inf", "gas.restitution": 1.0},
    "gas_bath": {"object": None},
    "gas_no_bath": {"object": None, "bath.relaxation_time": "inf", "gas.restitution": 1.0},
}
ENGINES = {"edmd": {}, "dsmc": {"run.duration": 4000.0}}


def case_spec(case: str, engine: str):
    spec = load_spec(BASE)
    return spec.replace({**CASES[case], **ENGINES[engine]})


def digest(array) -> str:
    a = np.ascontiguousarray(array)
    h = hashlib.sha256(str((a.dtype.descr, a.shape)).encode())
    h.update(a.tobytes())
    return h.hexdigest()


def fingerprint(case: str, engine: str, tmp: Path) -> dict:
    spec = case_spec(case, engine)
    path = tmp / f"{engine}-{case}.npz"
    result = get_engine(engine)(spec, progress=False, checkpoint=path, keep_logs=True)
    state, _ = load_checkpoint(path)
    summary = {k: result.summary[k] for k in SUMMARY_KEYS if k != "wall_seconds"}
    return {
        "summary": {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in summary.items()},
        "collision_log": None if result.collision_log is None else digest(result.collision_log),
        "series": {k: digest(result.series[k]) for k in SERIES},
        "checkpoint": {k: digest(v) for k, v in sorted(state.items()) if k not in SKIP_STATE},
    }


def simd_features() -> list:
    """The SIMD extensions beyond its baseline that numpy dispatches to on this CPU now."""
    try:
        from numpy._core import _multiarray_umath as umath
    except ImportError:      # numpy < 2
        from numpy.core import _multiarray_umath as umath
    return [f for f in umath.__cpu_dispatch__ if umath.__cpu_features__.get(f)]


def environment() -> dict:
    """What the numbers were computed with: numpy's version and the SIMD extensions it used."""
    return {"numpy": np.__version__, "simd": simd_features()}


def check(stored: dict, key: str, got: dict, env: dict) -> None:
    """Assert that the fingerprint ``got`` of case ``key`` equals the stored one, naming both
    environments (numpy version, SIMD extensions) when it does not."""
    want = stored["cases"][key]
    where = f"stored with {stored.get('environment')}, computed with {env}"
    moved = {k: (got["summary"][k], v) for k, v in want["summary"].items() if got["summary"].get(k) != v}
    assert not moved, f"{key}: summary values (now, stored) {moved}; {where}"
    for part in ("collision_log", "series", "checkpoint"):
        assert got[part] == want[part], f"{key}: the {part} hashes differ; {where}"


def fingerprints(tmp: Path) -> dict:
    return {f"{e}/{c}": fingerprint(c, e, tmp) for e in ENGINES for c in CASES}


@pytest.fixture(scope="module")
def stored():
    return json.loads(DATA.read_text())


@pytest.mark.parametrize("engine", list(ENGINES))
@pytest.mark.parametrize("case", list(CASES))
def test_numbers_are_bit_identical_to_the_stored_ones(stored, case, engine, tmp_path):
    check(stored, f"{engine}/{case}", fingerprint(case, engine, tmp_path), environment())


def test_numbers_are_the_same_with_numpys_simd_switched_off(stored, tmp_path):
    features = simd_features()
    if not features:
        pytest.skip("numpy dispatches no SIMD extension on this CPU: the other test already runs without")
    out = tmp_path / "fingerprints.json"
    env = {**os.environ, "NPY_DISABLE_CPU_FEATURES": " ".join(features)}
    child = subprocess.run([sys.executable, "-W", "ignore", "-m", "tests.test_bit_identity", "--fingerprints",
                            str(out)], cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert child.returncode == 0, child.stderr[-2000:]
    got = json.loads(out.read_text())
    assert got["environment"]["simd"] == [], f"the child still used {got['environment']['simd']}"
    for key in stored["cases"]:
        check(stored, key, got["cases"][key], got["environment"])


def write(tmp: Path) -> None:
    commit = subprocess.run(["git", "-C", str(DATA.parent), "rev-parse", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    DATA.parent.mkdir(exist_ok=True)
    DATA.write_text(json.dumps({"written_at_commit": commit, "environment": environment(),
                                "cases": fingerprints(tmp)}, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    import tempfile

    usage = "usage: python -m tests.test_bit_identity --write | --fingerprints OUT.json"
    with tempfile.TemporaryDirectory() as tmp:
        if sys.argv[1:] == ["--write"]:
            write(Path(tmp))
            print(f"wrote {DATA}")
        elif len(sys.argv) == 3 and sys.argv[1] == "--fingerprints":
            Path(sys.argv[2]).write_text(json.dumps({"environment": environment(), "cases": fingerprints(Path(tmp))}))
        else:
            sys.exit(usage)
