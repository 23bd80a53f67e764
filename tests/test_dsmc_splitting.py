"""The optional Strang-split bath (``[dsmc] bath_step = h``) converges to the exact lazy bath as h^2.

Driven inelastic gas (alpha_dd = 0.7, the strongest cooling of the tests, tau_dd(T_g) = 7.9):
the stationary T_g with kicks every h against the exact-time engine. The bias is measured,
not assumed: it must be significant at large h, fall by ~4 when h halves, follow h^p with a
fitted p = 2 (p = 1 excluded), and vanish within the errors at h = tau_dd(T_b) / 2.
Runs of 1.2e5 time units (~0.03 % errors on T_g), ~10 s in all.
"""

import math

import numpy as np

from tests.fitting import bias_exponent
from tests.test_dsmc_gas import gas_spec, gas_temperature, run_gas
from dsmc.stepper import Stepper


def stationary_T(h):
    spec = gas_spec(0.7, 137.5, duration=1.2e5).replace("dsmc.bath_step", h)
    stepper, samples = run_gas(spec)
    if h != "auto":
        kicks = int((spec.run.equilibration + spec.run.duration) / h + 0.5)   # of the whole gas
        assert stepper.counters()["bath_kicks"] == spec.gas.n_disks * kicks      # of single disks
    return gas_temperature(spec, samples)


def test_split_bath_converges_as_h_squared():
    T0, e0 = stationary_T("auto")
    bias, runs = {}, {}
    for h in (28.0, 20.0, 14.0, 10.0, 7.0, 2.2):
        T, e = stationary_T(h)
        runs[h] = (T, e)
        bias[h] = (T / T0 - 1.0, math.hypot(e / T, e0 / T0))
    b20, s20 = bias[20.0]
    b10, s10 = bias[10.0]
    assert b20 < -5 * s20 and b10 < -3 * s10          # the splitting bias is resolved ...
    ratio = b20 / b10
    ratio_err = abs(ratio) * math.hypot(s20 / b20, s10 / b10)
    assert abs(ratio - 4.0) < 3 * ratio_err            # ... and second order in h
    b_small, s_small = bias[2.2]
    assert abs(b_small) < 3 * s_small                  # gone at h = tau_dd(T_b) / 2
    # the order from all steps with a resolved bias (common reference: correlated biases)
    steps = [h for h in runs if h >= 7.0]
    assert all(bias[h][0] < -3 * bias[h][1] for h in steps)
    p, p_err, _ = bias_exponent(steps, [runs[h][0] for h in steps], [runs[h][1] for h in steps], T0, e0)
    print(f"split bath: bias ~ h^p, p = {p:.3f} +- {p_err:.3f}")
    assert abs(p - 2.0) < 3 * p_err, (p, p_err)
    assert abs(p - 1.0) > 3 * p_err, (p, p_err)


def test_split_bath_chunking_and_restart_are_exact():
    spec = gas_spec(0.9, 137.5, n=500, duration=300.0, equilibration=10.0).replace("dsmc.bath_step", 1.3)
    one = Stepper(spec, 4)
    one.advance(250.0)
    many = Stepper(spec, 4)
    for t in np.linspace(0.0, 250.0, 41)[1:]:
        many.advance(t)
    other = Stepper(spec, 4)
    other.set_state(many.get_state())
    for key, value in one.get_state().items():
        np.testing.assert_array_equal(value, other.get_state()[key], err_msg=key)
    assert one.counters()["bath_kicks"] == spec.gas.n_disks * int(250.0 / 1.3 + 0.5)
