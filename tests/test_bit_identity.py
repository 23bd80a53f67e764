"""Refactoring changes no number: summaries, logs, series and checkpoints against stored values.

``tests/data/bit_identity.json`` holds, for both simulation engines with and without object and
bath, every summary value (wall time aside) and a sha256 of the collision log, the gas series
and every array of the final checkpoint. It was written by this file's ``--write`` mode
(``python -m tests.test_bit_identity --write``) at the commit it records; a change that moves
any of these numbers by one bit fails here. Rewrite it only for a change that is meant to alter
trajectories, and say so in the commit.
"""

from __future__ import annotations

import hashlib
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from granratchet_md.driver import load_checkpoint
from granratchet_md.engines import get_engine
from granratchet_md.results import SUMMARY_KEYS
from granratchet_md.spec import load_spec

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
    result = get_engine(engine)(spec, progress=False, checkpoint=path)
    state, _ = load_checkpoint(path)
    summary = {k: result.summary[k] for k in SUMMARY_KEYS if k != "wall_seconds"}
    return {
        "summary": {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in summary.items()},
        "collision_log": None if result.collision_log is None else digest(result.collision_log),
        "series": {k: digest(result.series[k]) for k in SERIES},
        "checkpoint": {k: digest(v) for k, v in sorted(state.items()) if k not in SKIP_STATE},
    }


@pytest.fixture(scope="module")
def stored():
    return json.loads(DATA.read_text())


@pytest.mark.parametrize("engine", list(ENGINES))
@pytest.mark.parametrize("case", list(CASES))
def test_numbers_are_bit_identical_to_the_stored_ones(stored, case, engine, tmp_path):
    want = stored["cases"][f"{engine}/{case}"]
    got = fingerprint(case, engine, tmp_path)
    assert got["summary"] == want["summary"]
    assert got["collision_log"] == want["collision_log"]
    assert got["series"] == want["series"]
    assert got["checkpoint"] == want["checkpoint"]


def write(tmp: Path) -> None:
    commit = subprocess.run(["git", "-C", str(DATA.parent), "rev-parse", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    cases = {f"{e}/{c}": fingerprint(c, e, tmp) for e in ENGINES for c in CASES}
    DATA.parent.mkdir(exist_ok=True)
    DATA.write_text(json.dumps({"written_at_commit": commit, "cases": cases}, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    import tempfile

    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python -m tests.test_bit_identity --write")
    with tempfile.TemporaryDirectory() as tmp:
        write(Path(tmp))
    print(f"wrote {DATA}")
