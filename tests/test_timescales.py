"""Time scales and regimes (paper section 3), and the stationary gas temperature balance."""

import math

import pytest

from granratchet_md.spec import Spec
from granratchet_md.timescales import (disk_collision_frequency, regime, stationary_gas_temperature,
                                       timescales)

from .conftest import small_dict


def test_definitions():
    spec = Spec.from_dict(small_dict())
    ts = timescales(spec, T_g=0.8, T_r=0.6)
    n = 100 / 3600.0
    assert ts.tau_dd == pytest.approx(1 / (math.sqrt(2 * math.pi) * n * math.sqrt(1.6)))
    assert 1 / ts.tau_dd == pytest.approx(disk_collision_frequency(spec, 0.8))  # = 2 n sigma sqrt(pi T/m)
    C = 15 + math.pi
    assert ts.tau_rd0 == pytest.approx(1 / (n * C * math.sqrt(2 * 0.6 / 10.0)))
    assert ts.tau_dr0 == pytest.approx(100 * ts.tau_rd0)
    assert ts.tau_b == 50.0


@pytest.mark.parametrize("tau_dd,tau_b,tau_dr0,expected", [
    (1.0, 10.0, 0.5, "i"), (1.0, 10.0, 5.0, "ii"), (1.0, 10.0, 50.0, "iii"), (10.0, 1.0, 50.0, "bath"),
    (1.0, 10.0, None, None)])
def test_regimes(tau_dd, tau_b, tau_dr0, expected):
    assert regime(tau_dd, tau_b, tau_dr0) == expected


def test_stationary_temperature_balances_heating_and_cooling():
    spec = Spec.from_dict(small_dict())
    T = stationary_gas_temperature(spec)
    heating = 2 * spec.bath.gamma * (1.0 - T)
    cooling = 0.5 * (1 - 0.9 ** 2) * disk_collision_frequency(spec, T) * T
    assert 0 < T < 1 and heating == pytest.approx(cooling, rel=1e-10)
    assert stationary_gas_temperature(spec.replace("gas.restitution", 1.0)) == 1.0
    assert stationary_gas_temperature(spec.replace("bath.relaxation_time", "inf")) is None
