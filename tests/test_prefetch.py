"""Software prefetch never changes a number: the full state with prefetch on and off is identical.

Prefetching is switched on only for large states (EDMD: from ``PREFETCH_MIN_ENTRIES`` = 8192
heap entries, i.e. N + 1; DSMC: from ``PREFETCH_MIN_DISKS`` = 8192 disks), so the small runs of
the other tests never take those code paths. Here N = 9000 with the object and the bath on: the
default stepper must have the switch on, and a copy with the switch turned off must reach a
bit-identical state (every array of ``get_state()``) after the same advances.
"""

import numpy as np
import pytest

import dsmc.layout as DL
import granratchet_md.edmd.layout as EL
from dsmc.stepper import Stepper as DsmcStepper
from granratchet_md.edmd import Stepper as EdmdStepper
from granratchet_md.edmd.kernel import PREFETCH_MIN_ENTRIES
from granratchet_md.spec import load_spec

N = 9000


def big_spec(n=N):
    return load_spec({
        "gas": {"n_disks": n, "packing_fraction": 0.1, "restitution": 0.8},
        "bath": {"relaxation_time": 5.0},
        "object": {"shape": "triangle", "side": 10.0, "mass_ratio": 0.5,
                   "restitution_left": 1.0, "restitution_right": 0.3},
        "run": {"duration": 200.0, "equilibration": 1.0, "sample_interval": 0.5, "seed": 7}})


def switch(engine, stepper):
    if engine == "edmd":
        return int(stepper.state.ipar[EL.PREFETCH])
    return float(stepper.state.par[DL.P_PREFETCH])


def turn_off(engine, stepper):
    if engine == "edmd":
        stepper.state.ipar[EL.PREFETCH] = 0
    else:
        stepper.state.par[DL.P_PREFETCH] = 0.0


# (stepper class, stop times): EDMD ~1e6 events incl. bath kicks, region updates and object
# collisions; DSMC ~1.5e6 candidates
ENGINES = {"edmd": (EdmdStepper, (5.0, 15.0, 30.0)), "dsmc": (DsmcStepper, (60.0, 130.0, 200.0))}


@pytest.mark.parametrize("engine", list(ENGINES))
def test_prefetch_on_and_off_give_bit_identical_states(engine):
    cls, stops = ENGINES[engine]
    spec = big_spec()
    on = cls(spec, 7)
    off = cls(spec, 7)
    assert switch(engine, on) == 1           # the default stepper of this size prefetches
    turn_off(engine, off)
    assert switch(engine, off) == 0
    for t in stops:
        on.advance(t)
        off.advance(t)
        a, b = on.get_state(), off.get_state()
        assert a.keys() == b.keys()
        for key in a:
            np.testing.assert_array_equal(a[key], b[key], err_msg=f"{key} at t = {t}")
    assert switch(engine, on) == 1 and switch(engine, off) == 0   # the switch is part of the state
    c = on.counters()
    assert c["object_collisions"] > 20 and c["collisions"] > 5e4
    if engine == "edmd":
        assert c["bath_kicks"] > 1e5 and c["region_updates"] > 0
    else:
        assert on.state.par[DL.P_GAMMA] > 0.0 and c["rebases"] >= 0


def test_prefetch_threshold():
    """The switch follows the state's size: EDMD counts heap entries (N + 1), DSMC disks."""
    assert PREFETCH_MIN_ENTRIES == 8192 and DL.PREFETCH_MIN_DISKS == 8192
    assert switch("edmd", EdmdStepper(big_spec(8190), 1)) == 0
    assert switch("edmd", EdmdStepper(big_spec(8191), 1)) == 1
    assert switch("dsmc", DsmcStepper(big_spec(8191), 1)) == 0
    assert switch("dsmc", DsmcStepper(big_spec(8192), 1)) == 1
