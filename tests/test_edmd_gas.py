"""The hard-disk gas of the EDMD engine: Enskog collision rate with Henderson's g(sigma)."""


import numpy as np
import pytest

from granratchet_md.edmd import Stepper
from granratchet_md.spec import load_spec
from granratchet_md.timescales import disk_collision_frequency


def henderson_contact(phi):
    """Henderson's contact value of the 2D hard-disk pair correlation, g(sigma)."""
    return (1.0 - 7.0 * phi / 16.0) / (1.0 - phi) ** 2


@pytest.mark.parametrize("phi", [0.05, 0.1])
def test_collision_rate_is_enskog(phi):
    """Per-disk rate 2 n_dd / (N t) = 2 n sigma sqrt(pi T/m) g(sigma) within 1% (no object, no bath).

    T is the exactly conserved peculiar temperature m <|v - <v>|^2> / 2; ~2e6 collisions after
    an equilibration of ~3e5 (the random placement starts with g(r) = 1), counting noise ~0.1%.
    """
    n_disks = 1000
    spec = load_spec({"gas": {"n_disks": n_disks, "packing_fraction": phi, "restitution": 1.0},
                      "bath": {"relaxation_time": "inf"}, "run": {"seed": 5}})
    stepper = Stepper(spec)
    v = stepper.velocities()
    T = 0.5 * spec.gas.mass * np.mean(np.sum((v - v.mean(axis=0)) ** 2, axis=1))
    omega = disk_collision_frequency(spec, T, henderson_contact(phi))
    t_eq = 3e5 / (0.5 * n_disks * omega)
    stepper.advance(t_eq)
    n0 = stepper.counters()["collisions"]
    t_run = 2e6 / (0.5 * n_disks * omega)
    stepper.advance(t_eq + t_run)
    measured = 2.0 * (stepper.counters()["collisions"] - n0) / (n_disks * t_run)
    print(f"phi={phi}: measured/Enskog - 1 = {measured / omega - 1.0:+.4f}")
    assert measured == pytest.approx(omega, rel=0.01), (measured / omega - 1.0)
