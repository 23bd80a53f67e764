"""Moment equations (closures moments, gc), gas terms, stability, engines."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from granratchet_md.engines import get_engine, systematic
from granratchet_md.spec import load_spec
from granratchet_md.timescales import disk_collision_frequency, stationary_gas_temperature
from theory.coefficients import INTEGRANDS
from theory.collision_integrals import CollisionModel
from theory.gas import NoStationaryGas, gas_rates, stationary_temperature
from theory.master import solve
from theory.moments import MomentEquations, NoStationaryState, stability
from tests.test_theory_coefficients import PRINTED


def triangle(e2, a2=0.3):
    return load_spec("triangle").replace({"object.mass_ratio": e2, "object.restitution_right": a2})


@pytest.mark.parametrize("closure", ["moments", "gc"])
@pytest.mark.parametrize("e2", [0.02, 1.0, 10.0])
def test_stationary_point_is_a_root(closure, e2):
    eqs = MomentEquations(triangle(e2), closure)
    X = eqs.stationary()
    sc = eqs.scales(X[5])
    rate = eqs.collision(X)["omega_c"]
    assert np.all(np.abs(eqs.rhs(X)) / (sc * rate) < 1e-8)
    assert X[3] == pytest.approx(0.0, abs=1e-12 * sc[3])      # <v_x> = 0 at stationarity
    assert X[1] > 0 and X[5] > 0


def test_gc_matches_master_for_a_heavy_object():
    """Closure error vanishes for eps^2 -> 0 with exact integrals (gc), not for the linearised closure."""
    spec = triangle(0.01)
    gc = MomentEquations(spec, "gc").stationary()
    lin = MomentEquations(spec, "moments").stationary()
    mod = CollisionModel.from_spec(spec, n_theta=16)
    ex = solve(mod, gc[5])
    assert gc[0] == pytest.approx(ex["mean_V"], rel=2e-3)
    assert gc[1] == pytest.approx(ex["T_r"], rel=2e-3)
    assert abs(lin[0] / ex["mean_V"] - 1) > 0.02             # <V> << V_th fails here


def test_integration_relaxes_to_the_fixed_point():
    eqs = MomentEquations(triangle(1.0), "moments")
    X = eqs.stationary()
    st = stability(eqs.jacobian(X))
    assert st["stable"]
    t_end = 12 * max(t for t in st["relaxation_times"])
    T0 = stationary_temperature(eqs.spec)
    t, Y = eqs.integrate(np.array([0.0, T0, 0.0, 0.0, 0.0, T0]), t_end, n_out=5)
    sc = eqs.scales(X[5])
    assert np.all(np.abs(Y[:, -1] - X) < 1e-4 * sc)


def test_xi_equation_extra_term_changes_dynamics_not_fixed_point():
    eqs = MomentEquations(triangle(10.0), "moments")
    X = eqs.stationary()
    J = eqs.jacobian(X)
    r = eqs.collision(X)
    assert abs(r["dxi_central"]) < 1e-8 * abs(r["omega_c"]) * eqs.scales(X[5])[2]   # same fixed point
    J_paper = J.copy()
    J_paper[2] += 3.0 * X[1] / eqs.model.M * J[0]       # remove -3 (T_r/M) d<V>/dt (first order)
    J_paper[2, 1] += 3.0 / eqs.model.M * r["dV"]
    lam, lam_paper = np.sort(np.linalg.eigvals(J).real), np.sort(np.linalg.eigvals(J_paper).real)
    assert np.max(np.abs(lam - lam_paper) / np.abs(lam)) > 1e-3


def test_printed_b1_has_no_physical_stationary_state():
    spec = triangle(0.1, 0.6)
    ex = solve(CollisionModel.from_spec(spec, n_theta=16), stationary_temperature(spec))
    try:
        X = MomentEquations(spec, "moments", integrands={**INTEGRANDS, "b1": PRINTED["b1"]}).stationary()
    except NoStationaryState:
        return
    assert abs(X[1] / X[5] / ex["eta"] - 1) > 0.5


def test_no_stationary_state_without_bath():
    spec = triangle(1.0).replace("bath.relaxation_time", math.inf)
    with pytest.raises((NoStationaryState, NoStationaryGas)):
        MomentEquations(spec, "moments").stationary()


# ---------------------------------------------------------------- gas terms
def test_gas_stationary_temperature_is_the_root_of_the_cubic_balance():
    """2 Gamma (T_b - T) = (1 - a^2) n sigma sqrt(pi/m) T^(3/2): a cubic in s = sqrt(T), solved
    here by numpy's polynomial roots, independently of the engines' bracketing."""
    for a_dd in (0.9, 0.5):
        spec = triangle(1.0).replace("gas.restitution", a_dd)
        G, T_b, g = spec.bath.gamma, spec.bath.temperature, spec.gas
        c3 = (1 - a_dd ** 2) * g.number_density * g.diameter * math.sqrt(math.pi / g.mass)
        roots = np.roots([c3, 2 * G, 0.0, -2 * G * T_b])
        s = max(r.real for r in roots if abs(r.imag) < 1e-12 and r.real > 0)
        assert stationary_temperature(spec) == pytest.approx(s * s, rel=1e-12)
        assert stationary_gas_temperature(spec) == stationary_temperature(spec)


def test_bath_term_is_the_ornstein_uhlenbeck_relaxation():
    """Eq. "bath": <|v|^2> relaxes as exp(-2 Gamma t), so dT_g/dt = 2 Gamma (T_b - T_g)."""
    spec = triangle(1.0).replace({"gas.restitution": 1.0, "gas.mass": 2.0})
    G, T_b, m, T = spec.bath.gamma, spec.bath.temperature, 2.0, 0.4
    assert gas_rates(spec, T, 0.0, 0.0)[2] == pytest.approx(2 * G * (T_b - T), rel=1e-14)
    v_th2, Q = 2 * T / m, G * T_b / m                  # printed: -2 Gamma v_th^2 + 4 Q
    assert (-2 * G * v_th2 + 4 * Q) == pytest.approx(2 / m * gas_rates(spec, T, 0.0, 0.0)[2], rel=1e-14)


def test_disk_cooling_from_the_collision_integral():
    """Energy loss of 2D inelastic hard disks by quadrature over relative velocity and impact angle."""
    spec = triangle(1.0).replace({"gas.restitution": 0.7, "bath.relaxation_time": math.inf})
    m, sigma, n, a = spec.gas.mass, spec.gas.diameter, spec.gas.number_density, 0.7
    T = 0.8
    s2 = 2 * T / m                                     # variance of each relative-velocity component
    # |g| of a 2D Gaussian relative velocity is Rayleigh distributed
    g3 = quad(lambda g: g ** 3 * g / s2 * math.exp(-g * g / (2 * s2)), 0, np.inf, epsrel=1e-13)[0]
    th, wt = np.polynomial.legendre.leggauss(40)
    th, wt = th * math.pi / 2, wt * math.pi / 2        # impact angle in (-pi/2, pi/2)
    # per disk: 1/2 n sigma <int dth Theta (g cos)^3> (1 - a^2) m / 4 (each collision shared by 2)
    inner = np.sum(wt * np.cos(th) ** 3)
    loss = 0.5 * n * sigma * g3 * inner * (1 - a * a) * m / 4
    assert -gas_rates(spec, T, 0.0, 0.0)[2] == pytest.approx(loss, rel=1e-10)
    assert loss == pytest.approx(0.5 * (1 - a * a) * disk_collision_frequency(spec, T) * T, rel=1e-10)


# ---------------------------------------------------------------- engines
@pytest.mark.parametrize("name", ["moments", "gc"])
def test_engine_results(name, tmp_path):
    res = get_engine(name)(triangle(1.0))
    back = type(res).read_h5md(res.write_h5md(tmp_path / "r.h5"))
    assert back.summary["T_r"] == res.summary["T_r"]
    s = res.summary
    assert s["engine"] == name and s["mean_V_err"] is None
    # eta and <V> against the exact Markov limit (engine master) within the registry's allowance
    # for this closure (5 %: measured -1.8 % (moments) and +0.3 % (gc) for eta here)
    exact = get_engine("master")(triangle(1.0)).summary
    allowance = systematic(name)
    assert 0 < allowance <= 0.05
    assert abs(s["eta"] / exact["eta"] - 1.0) < allowance, (s["eta"], exact["eta"])
    assert abs(s["mean_V"] / exact["mean_V"] - 1.0) < allowance, (s["mean_V"], exact["mean_V"])
    assert res.diagnostics["stable"] and len(res.diagnostics["relaxation_times"]) == 6
    assert np.sum(res.p_V.density * np.diff(res.p_V.edges)) == pytest.approx(1.0, abs=1e-6)
    assert len(res.series["time"]) == len(res.series["mean_V"])
    res.to_json()


@pytest.mark.parametrize("name", ["moments", "gc", "master"])
def test_gas_only_spec(name):
    spec = load_spec("triangle").replace("object", None)
    res = get_engine(name)(spec)
    assert res.summary["T_g"] == pytest.approx(stationary_gas_temperature(spec), rel=1e-12)
    assert res.summary["mean_V"] is None and res.summary["eta"] is None


@pytest.mark.parametrize("closure", ["moments", "gc"])
def test_elastic_object_is_in_equilibrium_with_the_gas(closure):
    """alpha_1 = alpha_2 = 1: <V> = 0, T_r = T_g, xi = 0 (the guess is already the root)."""
    eqs = MomentEquations(triangle(1.0, 1.0), closure)
    X = eqs.stationary()
    sc = eqs.scales(X[5])
    assert abs(X[0]) < 1e-8 * sc[0] and abs(X[2]) < 1e-8 * sc[2]
    assert X[1] == pytest.approx(X[5], rel=1e-10)


@pytest.mark.parametrize("vertex_radius", [0.0, 1.0])
@pytest.mark.parametrize("name", ["moments", "gc", "master"])
def test_theta_quadrature_is_converged_at_16_nodes(name, vertex_radius):
    """n_theta (Gauss-Legendre nodes per vertex-arc piece, ``Body.quadrature`` via
    ``CollisionModel.from_spec``) enters every theory engine, which use 16: 16 and 48 nodes give
    results within 1e-6 (relative to each quantity's scale), while 2 nodes are ~1e-3 off (so the
    comparison is sensitive to the arcs at all). Rounded vertices (radius 1) weigh the arcs more."""
    spec = triangle(1.0).replace("object.vertex_radius", vertex_radius)
    summary = get_engine(name)(spec).summary
    if name == "master":
        T = stationary_temperature(spec)
        sol = {n: solve(CollisionModel.from_spec(spec, n_theta=n), T) for n in (2, 16, 48)}
        V_th = math.sqrt(2 * sol[48]["T_r"] / spec.object.mass)

        def gap(n):
            return max(abs(sol[n]["mean_V"] - sol[48]["mean_V"]) / V_th, abs(sol[n]["eta"] - sol[48]["eta"]),
                       abs(sol[n]["omega_c"] / sol[48]["omega_c"] - 1))

        assert summary["eta"] == sol[16]["eta"] and summary["mean_V"] == sol[16]["mean_V"]   # the engine's 16
    else:
        eqs = {n: MomentEquations(spec, name, n_theta=n) for n in (2, 16, 48)}
        X = {n: e.stationary() for n, e in eqs.items()}
        scale = eqs[48].scales(X[48][5])

        def gap(n):
            return float(np.max(np.abs(X[n] - X[48]) / scale))

        assert summary["mean_V"] == pytest.approx(X[16][0], rel=1e-12, abs=1e-14)
        assert summary["T_r"] == pytest.approx(X[16][1], rel=1e-12)
    assert gap(16) < 1e-6, gap(16)
    assert gap(2) > 1e-4, gap(2)
