"""Exact master equation: flat-face eta, equilibrium for elastic bodies, W against the integrals."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from granratchet_md.engines import get_engine
from granratchet_md.geometry import Body
from granratchet_md.observables import velocity_lattice
from granratchet_md.results import SUMMARY_KEYS
from granratchet_md.spec import load_spec
from theory.collision_integrals import CollisionModel, rates
from theory.limits import flat_face_eta
from theory.master import cell_rates, escape_rate, landing_rates, solve, stationary_cells, transition_rate

T_G = 0.7


def flat(alpha, e2):
    body = Body(np.array([[0.0, -5.0], [0.0, 5.0]]), 0.0, alpha, alpha)    # r_e = 0: faces only
    return CollisionModel.from_body(body, M=1.0 / e2, m=1.0, density=0.03, n_disks=500)


@pytest.mark.parametrize("alpha,e2", [(0.5, 0.02), (0.3, 1.0), (0.8, 10.0), (0.0, 0.3)])
def test_flat_face_eta_exact(alpha, e2):
    sol = solve(flat(alpha, e2), T_G, tol=1e-7)
    assert sol["converged"]
    assert sol["eta"] == pytest.approx(flat_face_eta(alpha, e2), abs=1e-6)
    std = math.sqrt(sol["T_r"] * e2)
    assert abs(sol["mean_V"]) < 1e-10 * std and abs(sol["xi"]) < 1e-10 * std ** 3


def test_flat_face_distribution_is_gaussian():
    """P(V) converges to the Gaussian of temperature eta T_g (deviation falls as h^2)."""
    alpha, e2 = 0.4, 2.0
    mod = flat(alpha, e2)
    std = math.sqrt(flat_face_eta(alpha, e2) * T_G / mod.M)
    dev = []
    for n in (100, 200, 400):
        edges = np.linspace(-10 * std, 10 * std, n + 1)
        p, _ = stationary_cells(mod, T_G, edges)
        c = 0.5 * (edges[1:] + edges[:-1])
        gauss = np.exp(-0.5 * (c / std) ** 2) / (std * math.sqrt(2 * math.pi))
        dev.append(np.max(np.abs(p / np.diff(edges) - gauss)) / gauss.max())
        x = c / std
        assert abs(np.sum(p * x ** 4) / np.sum(p * x ** 2) ** 2 - 3.0) < 20 * dev[-1]
    assert dev[-1] < 1e-4
    assert 3.5 < dev[0] / dev[1] < 4.5 and 3.5 < dev[1] / dev[2] < 4.5


@pytest.mark.parametrize("shape", ["triangle", "polygon"])
def test_elastic_body_reaches_equilibrium(shape):
    """alpha = 1 everywhere: P(V) is the Maxwellian at T_r = T_g, no drift (detailed balance)."""
    if shape == "triangle":
        spec = load_spec("triangle").replace({"object.restitution_right": 1.0, "object.mass_ratio": 3.0})
    else:
        d = load_spec("triangle").to_dict()
        d["object"] = {"shape": "polygon", "vertices": [[0, 0], [4, -2], [6, 1], [1, 4]], "vertex_radius": 0.3,
                       "mass_ratio": 0.5, "restitution_left": 1.0, "restitution_right": 1.0}
        spec = load_spec(d)
    sol = solve(CollisionModel.from_spec(spec, n_theta=12), T_G, tol=1e-6)
    assert sol["eta"] == pytest.approx(1.0, abs=1e-5)
    assert abs(sol["mean_V"]) < 1e-6 * math.sqrt(T_G * spec.mass_ratio)


def test_transition_rate_against_collision_integrals():
    """int W(V|V') dV = omega(V') and int (V - V') W dV = d<V>/dt of an object sharp at V'."""
    spec = load_spec("triangle").replace({"object.mass_ratio": 1.0, "object.vertex_radius": 0.5})
    mod = CollisionModel.from_spec(spec, n_theta=12)
    for Vp in (-0.4, 0.3):
        total = quad(lambda V: transition_rate(mod, T_G, V, Vp), -8, 8, points=[Vp], limit=400, epsrel=1e-10)[0]
        drift = quad(lambda V: (V - Vp) * transition_rate(mod, T_G, V, Vp), -8, 8, points=[Vp], limit=400,
                     epsrel=1e-10)[0]
        assert total == pytest.approx(escape_rate(mod, T_G, np.array([Vp]))[0], rel=1e-8)
        sharp = rates(mod, (Vp, 1e-16 * mod.M, 0.0, 0.0, 0.0, T_G), n_V=4)
        assert total == pytest.approx(sharp["omega_c"], rel=1e-7)
        assert drift == pytest.approx(sharp["dV"], rel=1e-6)


def test_landing_rates_are_transition_rate_integrated_over_each_cell():
    """landing_rates (closed form) against quad of transition_rate over cells near and far from
    V', and summed over cells covering every jump, against escape_rate."""
    spec = load_spec("triangle").replace({"object.mass_ratio": 1.0, "object.vertex_radius": 0.5})
    mod = CollisionModel.from_spec(spec, n_theta=12)
    edges = np.array([-8.0, -1.0, -0.35, 0.25, 0.32, 1.2, 8.0])
    for Vp in (-0.4, 0.3):
        got = landing_rates(mod, T_G, np.array([Vp]), edges)[0]
        want = [quad(lambda V: transition_rate(mod, T_G, V, Vp), lo, hi, points=[Vp] if lo < Vp < hi else None,
                     limit=400, epsrel=1e-11)[0] for lo, hi in zip(edges[:-1], edges[1:])]
        np.testing.assert_allclose(got, want, rtol=1e-7, atol=1e-14)
        assert got.sum() == pytest.approx(escape_rate(mod, T_G, np.array([Vp]))[0], rel=1e-10)


@pytest.mark.parametrize("cut", [0.0, 0.05, 0.4])
def test_escape_rate_above_a_cut(cut):
    """escape_rate(cut) against quad over the approach speed -g > cut of each node's
    (-g) phi(g; -V sin, T_g/m); at V = 0 every node keeps exp(-cut^2 m / 2 T_g) of its rate."""
    spec = load_spec("triangle").replace({"object.mass_ratio": 1.0, "object.vertex_radius": 0.5})
    mod = CollisionModel.from_spec(spec, n_theta=12)
    sigma = math.sqrt(T_G / mod.m)
    for V in (-0.7, 0.0, 0.45):
        want = sum(w * quad(lambda g: -g * math.exp(-0.5 * ((g + V * s) / sigma) ** 2) / (sigma * math.sqrt(2 * math.pi)),
                            -np.inf, -cut, epsabs=0.0, epsrel=1e-12)[0] for s, w in zip(mod.sin, mod.weight))
        assert escape_rate(mod, T_G, np.array([V]), cut)[0] == pytest.approx(mod.density * mod.perimeter * want, rel=1e-9)
    ratio = escape_rate(mod, T_G, np.array([0.0]), cut)[0] / escape_rate(mod, T_G, np.array([0.0]))[0]
    assert ratio == pytest.approx(math.exp(-0.5 * cut ** 2 / sigma ** 2), rel=1e-12)


def test_grid_rates_conserve_and_keep_the_drift_exact():
    spec = load_spec("triangle").replace({"object.mass_ratio": 0.05})
    mod = CollisionModel.from_spec(spec, n_theta=12)
    edges = np.linspace(-2.4, 2.4, 481)       # 0.01-wide cells: wider than the kicks near sin = 0
    c = 0.5 * (edges[1:] + edges[:-1])
    Q = cell_rates(mod, T_G, edges).toarray()
    inner = slice(200, 280)                   # |V'| < 0.4: no kick reaches the grid's ends
    np.testing.assert_allclose(Q.sum(axis=0)[inner], escape_rate(mod, T_G, c[inner]), rtol=1e-10)
    drift = ((c[:, None] - c[None, :]) * Q).sum(axis=0)[inner]
    exact = [rates(mod, (v, 1e-16 * mod.M, 0, 0, 0, T_G), n_V=4)["dV"] for v in c[inner]]
    np.testing.assert_allclose(drift, exact, rtol=1e-8, atol=1e-12 * np.max(np.abs(exact)))


def test_tolerance_is_met():
    """Default accuracy (2e-5 target) against a much finer solution: <V>/V_th and eta to 1e-4."""
    spec = load_spec("triangle").replace({"object.mass_ratio": 1.0, "object.restitution_right": 0.3})
    mod = CollisionModel.from_spec(spec, n_theta=16)
    coarse, fine = solve(mod, T_G), solve(mod, T_G, tol=1e-6)
    V_th = math.sqrt(2 * fine["T_r"] / mod.M)
    assert abs(coarse["mean_V"] - fine["mean_V"]) / V_th < 1e-4
    assert abs(coarse["eta"] - fine["eta"]) < 1e-4
    assert abs(coarse["eta"] - fine["eta"]) < 5 * coarse["eta_err"] + 1e-7


def test_engine_master_result(tmp_path):
    spec = load_spec("triangle").replace({"object.mass_ratio": 1.0})
    res = get_engine("master")(spec)
    back = type(res).read_h5md(res.write_h5md(tmp_path / "master.h5"))
    np.testing.assert_array_equal(back.W.rate, res.W.rate)
    assert set(SUMMARY_KEYS) <= set(res.summary)
    # eta from the stationary P(V) itself (M Var(V) / T_g, uniform within each cell) agrees with
    # the summary to the cell discretisation (0.4 % here), and with the gc closure within its 5 %
    e, density = res.p_V.edges, res.p_V.density
    w, c = np.diff(e), 0.5 * (e[1:] + e[:-1])
    p = density * w
    mean = np.sum(p * c)
    var = np.sum(p * (c - mean) ** 2) + np.sum(p * w ** 2) / 12
    assert abs(mean - res.summary["mean_V"]) < 0.01 * res.summary["mean_V"]
    assert abs(spec.object.mass * var / res.summary["T_g"] / res.summary["eta"] - 1.0) < 0.01
    gc = get_engine("gc")(spec).summary
    assert abs(gc["eta"] / res.summary["eta"] - 1.0) < 0.05
    assert res.summary["mean_V_err"] is None and res.summary["regime"] is not None
    assert np.sum(res.p_V.density * np.diff(res.p_V.edges)) == pytest.approx(1.0, rel=1e-12)
    # W on the simulations' velocity lattice (bins centred on multiples of h, one on V = 0): rows
    # V', columns V (per unit V); sum over V' of P(V') x (the integral of W over V) is omega_c
    W, edges = res.W, res.p_V.edges
    k = W.edges_from / velocity_lattice(spec) - 0.5
    assert np.allclose(k, np.round(k), atol=1e-9) and np.array_equal(W.edges_from, W.edges_to)
    assert W.rate.shape == (len(W.edges_from) - 1,) * 2 and W.edges_from[0] < 0.0 < W.edges_from[-1]
    mass = np.concatenate([[0.0], np.cumsum(res.p_V.density * np.diff(edges))])
    P = np.diff(np.interp(W.edges_from, edges, mass))
    escape = (W.rate * np.diff(W.edges_to)[None, :]).sum(axis=1)
    assert np.sum(P * escape) == pytest.approx(res.summary["collision_rate"], rel=0.01)
    res.to_json()


def test_triangle_rate_equals_printed_tr_rate_gm1_gm2():
    """For the equilateral triangle W(V|V') equals eqs. tr-rate, gm1, gm2 (with kappa = sin/a)."""
    spec = load_spec("triangle").replace({"object.mass_ratio": 2.0, "object.vertex_radius": 0.5,
                                         "object.restitution_left": 0.8, "object.restitution_right": 0.4})
    mod = CollisionModel.from_spec(spec, n_theta=384)     # grazing elements: W near V = V' is sharp in theta
    body = Body.from_spec(spec)
    e2, m, L, C, r_e = spec.mass_ratio, 1.0, spec.object.side, body.perimeter, body.r_e

    def lam(theta, alpha, V, Vp):
        s2 = np.sin(theta) ** 2
        kappa = (1 + e2 * s2) / ((1 + alpha) * e2)
        return kappa ** 2 / s2 * np.exp(-m * s2 / (2 * T_G) * (kappa / s2 * (V - Vp) + Vp) ** 2)

    x, w = np.polynomial.legendre.leggauss(800)
    th, w = 0.5 * math.pi * (x + 1), 0.5 * math.pi * w
    for V, Vp in [(0.1, 0.9), (0.7, -0.2), (-1.1, 0.3), (0.4, 0.35)]:
        g_minus = 2 * L / C * lam(math.pi / 6, 0.4, V, Vp) + r_e / C * np.sum(w * lam(th, 0.4, V, Vp))
        g_plus = L / C * lam(math.pi / 2, 0.8, V, Vp) + r_e / C * np.sum(w * lam(th, 0.8, V, Vp))
        printed = spec.gas.number_density * C * math.sqrt(m / (2 * math.pi * T_G)) * (
            (Vp - V) * (Vp > V) * g_minus + (V - Vp) * (V > Vp) * g_plus)
        assert transition_rate(mod, T_G, V, Vp) == pytest.approx(printed, rel=1e-6)


@pytest.mark.parametrize("engine", ["moments", "gc", "master"])
def test_cli_json(engine, capsys):
    import json

    from granratchet_md.cli import main

    assert main(["run", "piston", "--engine", engine, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["engine"] == engine and set(SUMMARY_KEYS) <= set(out)
    assert out["mean_V_err"] is None and out["eta"] > 0


def test_cli_reports_missing_stationary_state(tmp_path, capsys):
    from granratchet_md.cli import main

    d = load_spec("triangle").to_dict()
    d["bath"]["relaxation_time"] = "inf"
    path = tmp_path / "nobath.toml"
    path.write_text(load_spec(d).to_toml())
    assert main(["run", str(path), "--engine", "moments", "--json"]) == 2
    assert "no stationary" in capsys.readouterr().err
