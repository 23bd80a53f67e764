"""Regimes: predicted time scales before a run, and specs built to hit target ratios."""

import math

import pytest

from granratchet_md.spec import SpecError, load_spec
from granratchet_md.timescales import stationary_gas_temperature
from validation.regimes import predict, ratios, spec_for_ratios, spec_with_tau_b_over_tau_dd


def test_prediction_matches_paper_definitions():
    spec = load_spec("triangle")
    ts = predict(spec, T_g=0.8, T_r=0.6)
    n = spec.gas.number_density
    assert ts.tau_dd == pytest.approx(1.0 / (math.sqrt(2 * math.pi) * n * math.sqrt(2 * 0.8)))
    c_tilde = 3 * spec.object.side + math.pi * (1.0 + 2 * spec.object.vertex_radius)  # paper: 3L + pi(sigma+sigma_v)
    tau_rd0 = 1.0 / (n * c_tilde * math.sqrt(2 * 0.6 / spec.object.mass))
    assert ts.tau_dr0 == pytest.approx(spec.gas.n_disks * tau_rd0)
    assert ts.tau_b == spec.bath.relaxation_time


def test_predicted_gas_temperature_is_between_cooling_and_bath():
    spec = load_spec("triangle")
    T_g = predict(spec).T_g
    assert 0.0 < T_g < spec.bath.temperature
    elastic = spec.replace("gas.restitution", 1.0)
    assert predict(elastic).T_g == pytest.approx(elastic.bath.temperature)


@pytest.mark.parametrize("keep", ["packing_fraction", "box", "tau_b"])
@pytest.mark.parametrize("r_bd, r_rb", [(137.5, 3.0), (20.0, 0.3), (5.0, 0.5)])
def test_inverse_hits_the_targets(keep, r_bd, r_rb):
    base = load_spec("triangle").replace({"object.mass_ratio": 1.0})
    spec = spec_for_ratios(base, tau_b_over_tau_dd=r_bd, tau_dr0_over_tau_b=r_rb, keep=keep)
    got = ratios(predict(spec))
    n = spec.gas.n_disks
    assert got["tau_b_over_tau_dd"] == pytest.approx(r_bd, rel=1e-8)
    # N is an integer: the product tau_dr0/tau_dd ~ N is met to 1/(2N)
    assert got["tau_dr0_over_tau_b"] == pytest.approx(r_rb, rel=0.5 / n + 1e-8)
    if keep == "packing_fraction":
        assert spec.gas.packing_fraction == pytest.approx(base.gas.packing_fraction)
    elif keep == "box":
        assert spec.gas.box == base.gas.box
    else:
        assert spec.bath.relaxation_time == base.bath.relaxation_time
    assert predict(spec).regime == ("iii" if r_rb > 1 else "ii" if r_bd * r_rb > 1 else "i")


def test_any_two_ratios_and_regime_i():
    base = load_spec("triangle").replace({"object.mass_ratio": 10.0, "object.side": 2.0})
    a = spec_for_ratios(base, tau_b_over_tau_dd=50.0, tau_dd_over_tau_dr0=4.0, keep="box")
    got = ratios(predict(a))
    assert predict(a).regime == "i"
    assert got["tau_dd_over_tau_dr0"] == pytest.approx(4.0, rel=0.5 / a.gas.n_disks)
    with pytest.raises(SpecError, match="exactly two"):
        spec_for_ratios(base, tau_b_over_tau_dd=50.0)
    with pytest.raises(SpecError):
        spec_for_ratios(base.replace("object", None), tau_b_over_tau_dd=5.0, tau_dr0_over_tau_b=2.0)


def test_unreachable_target_is_a_spec_error():
    base = load_spec("triangle")
    with pytest.raises(SpecError):  # N -> huge at fixed box: the disks do not fit
        spec_for_ratios(base, tau_b_over_tau_dd=1e3, tau_dr0_over_tau_b=1e3, keep="box")


def test_gas_temperature_is_the_theory_stationary_state():
    spec = load_spec("triangle")
    # the theory's balance and the foundation's dilute balance are the same equation
    assert predict(spec).T_g == pytest.approx(stationary_gas_temperature(spec), rel=1e-10)
    with pytest.raises(SpecError, match="bath"):
        predict(spec.replace("bath.relaxation_time", "inf"))


@pytest.mark.parametrize("preset", ["triangle", "gas"])
def test_tau_b_over_tau_dd_alone(preset):
    base = load_spec(preset)
    spec = spec_with_tau_b_over_tau_dd(base, 137.5)
    ts = predict(spec)
    assert ts.tau_b / ts.tau_dd == pytest.approx(137.5, rel=1e-10)
    assert spec.gas == base.gas
