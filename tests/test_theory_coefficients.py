"""Every coefficient of the linearised closure against the exact collision integrals.

The exact Gram-Charlier rates (theory.collision_integrals.rates, itself checked against the
literal quadrature of eq. "rules") are differentiated at <V> = <v_x> = <v_y> = xi = 0; the
same derivatives of the linearised rates (theory.moments.linearised_rates, i.e. avequations1-6
with theory.coefficients) must agree. Each (rate, derivative) pair is fed by one coefficient,
so a wrong coefficient shows. Three bodies (rounded triangle, piston, irregular rounded
polygon, all with alpha_1 != alpha_2), four (eps^2, z) pairs and V_th = 1.7 (a wrong power of
V_th shows). The printed appendix forms are transcribed below (PRINTED) and each one the
errata list as wrong must fail; those equal to ours up to a term sin(theta) or cos(theta)
(which integrates to zero over a closed body) must pass.
"""

import math

import numpy as np
import pytest

from granratchet_md.geometry import Body
from granratchet_md.spec import load_spec
from theory.coefficients import INTEGRANDS, coefficients
from theory.collision_integrals import CollisionModel, rates
from theory.moments import MomentEquations, linearised_rates

V_TH = 1.7
PAIRS = [(0.02, 0.7), (0.3, 3.0), (2.0, 0.4), (10.0, 0.15)]
KEYS = ("omega_c", "dV", "dT_r", "dxi_central", "dvx", "dvy", "dT_g")
DERIVS = ("0", "m", "ux", "uy", "xi", "xi_m", "xi_ux", "xi_uy")


def _polygon_spec():
    d = load_spec("triangle").to_dict()
    d["object"] = {"shape": "polygon", "vertices": [[0.0, 0.0], [5.0, -1.0], [7.0, 3.0], [2.0, 5.0], [-1.5, 2.0]],
                   "vertex_radius": 0.5, "mass_ratio": 0.1, "restitution_left": 0.95, "restitution_right": 0.35}
    return load_spec(d)


BODIES = {
    "rounded_triangle": Body.from_spec(load_spec("triangle").replace(
        {"object.vertex_radius": 1.0, "object.restitution_left": 0.8, "object.restitution_right": 0.4})),
    "piston": Body.from_spec(load_spec("piston").replace("object.vertex_radius", 0.5)),
    "irregular_polygon": Body.from_spec(_polygon_spec()),
}


def model(body, e2):
    return CollisionModel.from_body(body, M=1.0 / e2, m=1.0, density=0.03, n_disks=500, n_theta=24)


def taylor(fn, mod, z):
    """Derivatives of all rates at the symmetric state, scaled to rate units."""
    T_r = mod.M * V_TH ** 2 / 2
    base = np.array([0.0, T_r, 0.0, 0.0, 0.0, z * T_r * mod.m / mod.M])
    dv, dxi = 1e-4 * V_TH, 0.05 * V_TH ** 3
    index = {"m": 0, "ux": 3, "uy": 4}

    def f(**kw):
        X = base.copy()
        for k, v in kw.items():
            X[{"m": 0, "ux": 3, "uy": 4, "xi": 2}[k]] += v
        r = fn(mod, X)
        return np.array([r[k] for k in KEYS])

    out = {"0": f(), "xi": (f(xi=dxi) - f(xi=-dxi)) / (2 * dxi) * V_TH ** 3}
    for name in index:
        out[name] = (f(**{name: dv}) - f(**{name: -dv})) / (2 * dv) * V_TH
        out["xi_" + name] = ((f(**{name: dv, "xi": dxi}) - f(**{name: -dv, "xi": dxi})
                              - f(**{name: dv, "xi": -dxi}) + f(**{name: -dv, "xi": -dxi}))
                             / (4 * dv * dxi) * V_TH ** 4)
    return np.array([out[d] for d in DERIVS]).T      # (rate, derivative)


@pytest.fixture(scope="module")
def exact():
    return {(b, e2, z): taylor(lambda m, X: rates(m, X, n_V=96), model(body, e2), z)
            for b, body in BODIES.items() for e2, z in PAIRS}


def deviation(exact_table, integrands=None):
    """Worst |linearised - exact| / (scale of that rate), over all bodies and pairs."""
    worst = 0.0
    for (b, e2, z), ex in exact_table.items():
        lin = taylor(lambda m, X: linearised_rates(m, X, integrands), model(BODIES[b], e2), z)
        scale = np.max(np.abs(ex), axis=1, keepdims=True)
        worst = max(worst, float(np.max(np.abs(lin - ex) / scale)))
    return worst


def test_every_coefficient_matches_the_quadrature(exact):
    assert deviation(exact) < 1e-6


def test_momentum_balance_and_galilean_structure(exact):
    for (b, e2, z), ex in exact.items():
        r = dict(zip(KEYS, ex))
        # d<v_x>/dt = -d<V>/dt / (N eps^2) collision by collision
        np.testing.assert_allclose(r["dvx"], -r["dV"] / (500 * e2), rtol=1e-9,
                                   atol=1e-9 * np.max(np.abs(r["dvx"])))
        # rates depend on <V> - <v_x> only (the paper's c2 = c5, c4 = c7)
        i, j = DERIVS.index("m"), DERIVS.index("ux")
        np.testing.assert_allclose(ex[:, i], -ex[:, j], rtol=1e-6, atol=1e-9 * np.max(np.abs(ex)))


# ---------------------------------------------------------------- printed appendix forms
def _P(s, c, a, e2, z):
    return 1 + a, e2 * s * s, 1 + e2 * s * s, np.sqrt(z + s * s)


def _pb2(s, c, a, e2, z):
    A, x, D, W = _P(s, c, a, e2, z)
    return (3 * A ** 2 * z * e2 ** 2 * s ** 2 + (1 - (2 + 3 * a) * x) * (1 - a * x)) / D ** 2


def _pc2(s, c, a, e2, z):
    A, x, D, W = _P(s, c, a, e2, z)
    return s * s / (D ** 3 * W ** 3) * (
        8 * z ** 3 * e2 ** 3 * s * s * A ** 3 + 6 * z * z * e2 * (A - A * (1 + 3 * a) * x + A * (2 + 5 * a + 4 * a * a) * x * x)
        + z * ((1 + 2 * a) * x - 1) ** 3 + 2 * s * s * (1 - a * x) * ((3 + 4 * a) * x - 1) - D ** 3 * (3 * z + 2 * s * s))


def _pc3(s, c, a, e2, z):
    A, x, D, W = _P(s, c, a, e2, z)
    return 1 / (D ** 3 * W ** 5) * (
        2 * z ** 3 * (1 - a * x) ** 2 * (1 - (3 + 4 * a) * x)
        + z * z * s * s * (15 - 5 * (1 + 10 * a) * x + 5 * (1 + 4 * a - 12 * a * a) * x ** 2 + (1 - 2 * a - 12 * a * a - 24 * a ** 3) * x ** 3)
        + 2 * z * s ** 4 * (10 - (1 + 31 * a) * x + (1 + 4 * a - 33 * a * a) * x ** 2 - a * (1 + 3 * a + 12 * a * a) * x ** 3)
        + 8 * s ** 6 * (1 - a * x) ** 3 - D ** 3 * (2 * z ** 3 + 15 * z * z * s * s + 20 * z * s ** 4 + 8 * s ** 6))


def _pc5(s, c, a, e2, z):
    """Printed c5 / c6 bracket (its unbalanced parenthesis read as in c6)."""
    A, x, D, W = _P(s, c, a, e2, z)
    return e2 * s / (D ** 3 * W ** 3) * (
        8 * z ** 3 * A ** 3 * s * s + 6 * z * z * A * (1 - (1 + 3 * a) * x + (2 + 5 * a + 4 * a * a) * x * x)
        + 6 * z * A * s * s * (3 - 6 * a * x + (1 + 2 * a + 4 * a * a) * x * x)
        + 2 * s ** 4 * (6 * A + 3 * A * (1 - 3 * a) * x + (1 + 3 * a * a + 4 * a ** 3)))


def _pc7(s, c, a, e2, z):
    A, x, D, W = _P(s, c, a, e2, z)
    return (1 - 3 * (1 + 2 * a) * x + 3 * a * (2 + 3 * a) * x * x - a * a * (3 + 4 * a) * x ** 3) / D ** 3


def _pe2(s, c, a, e2, z):
    A, x, D, W = _P(s, c, a, e2, z)
    return (3 * A ** 2 * s * s + z * (2 * D ** 2 + A * (3 * a - 1 - 4 * x))) / D ** 2


_PRINTED_SCALAR = {
    "b1": lambda s, c, a, e2, z: (1 + a) * e2 ** 2 * s * s / (1 + e2 * s * s) ** 2 * np.sqrt(z + s * s)
    * (z * (1 + a) + s * s * (a - 1) - 2),
    "b2": lambda s, c, a, e2, z: s * _pb2(s, c, a, e2, z),
    "b3": lambda s, c, a, e2, z: c * _pb2(s, c, a, e2, z),
    "b4": lambda s, c, a, e2, z: s * (1 - a * e2 * s * s) ** 2 / (1 + e2 * s * s) ** 2,
    "c1": lambda s, c, a, e2, z: s / (1 + e2 * s * s) ** 3 * (
        (1 + a) ** 3 * z * z * e2 ** 3 * s * s + (1 + a) * z * e2 * (1 - (1 + 2 * a) * e2 * s * s) * (1 - a * e2 * s * s)
        - (1 - a * e2 * s * s) ** 3),
    "c2": _pc2,
    "c3": _pc3,
    "c4": lambda s, c, a, e2, z: s * (1 - a * e2 * s * s) ** 2 * (1 - (3 + 4 * a) * e2 * s * s) / (1 + e2 * s * s) ** 3,
    "c5": lambda s, c, a, e2, z: s * _pc5(s, c, a, e2, z),
    "c6": lambda s, c, a, e2, z: c * _pc5(s, c, a, e2, z),
    "c7": lambda s, c, a, e2, z: s * _pc7(s, c, a, e2, z),
    "c8": lambda s, c, a, e2, z: c * _pc7(s, c, a, e2, z),
    "e1": lambda s, c, a, e2, z: (1 + a) / (1 + e2 * s * s) * np.sqrt(z + s * s)
    * (z * (a - 1 - 2 * e2 * s * s) + (1 + a) * s * s),
    "e2": lambda s, c, a, e2, z: s * _pe2(s, c, a, e2, z),
    "e3": lambda s, c, a, e2, z: c * _pe2(s, c, a, e2, z),
}
#: the printed forms as integrands of the element quantities q (theory.coefficients.nodes)
PRINTED = {name: (lambda f: lambda q: f(q.s, q.c, q.al, q.e2, q.z))(f) for name, f in _PRINTED_SCALAR.items()}
#: printed forms that are wrong (docs/errata.md); the others differ by sin or cos only
WRONG = ("b1", "c2", "c3", "c5", "c6", "e1")


@pytest.mark.parametrize("name", sorted(PRINTED))
def test_printed_form(exact, name):
    dev = deviation(exact, {**INTEGRANDS, name: PRINTED[name]})
    if name in WRONG:
        assert dev > 1e-2, f"printed {name} unexpectedly agrees with the quadrature"
    else:
        assert dev < 1e-6, f"printed {name} should be equivalent (differs by sin/cos only)"


def test_printed_b1_is_right_only_at_unit_mass_ratio():
    body = BODIES["rounded_triangle"]
    for e2 in (0.3, 1.0, 3.0):
        mod = model(body, e2)
        ours = coefficients(mod, 0.8)["b1"]
        printed = coefficients(mod, 0.8, {"b1": PRINTED["b1"]})["b1"]
        assert (abs(printed - ours) < 1e-12 * abs(ours)) == (e2 == 1.0)


def test_main_text_vth_powers_of_b4_and_e4(exact):
    """dT_r/dt has b4 xi / V_th and dT_g/dt has e4 xi / (2 V_th) (printed: b4 xi, e4 xi / 2)."""
    for (b, e2, z), ex in exact.items():
        mod = model(BODIES[b], e2)
        k = coefficients(mod, z)
        inv_tau = mod.density * mod.perimeter * V_TH
        d_xi = dict(zip(KEYS, ex[:, DERIVS.index("xi")] / V_TH ** 3))
        np.testing.assert_allclose(d_xi["dT_r"], 0.5 * mod.M * inv_tau * k["b4"] / V_TH, rtol=1e-8)
        np.testing.assert_allclose(d_xi["dT_g"], 0.5 * mod.m * inv_tau / mod.n_disks * k["e4"] / (2 * V_TH), rtol=1e-8)
        assert abs(d_xi["dT_r"] / (0.5 * mod.M * inv_tau * k["b4"]) - 1) > 0.3       # printed power fails


@pytest.mark.parametrize("e2", [0.1, 10.0])
def test_stationary_mean_velocity_formula(e2):
    """<V> = -V_th [sqrt(pi) a1 / (4 a2) + xi a4 / (3 V_th^3 a2)] (printed: 3 xi a4 / V_th^3)."""
    spec = load_spec("triangle").replace({"object.mass_ratio": e2, "object.restitution_right": 0.3})
    eqs = MomentEquations(spec, "moments")
    X = eqs.stationary()
    V_th = math.sqrt(2 * X[1] / eqs.model.M)
    k = coefficients(eqs.model, X[5] * eqs.model.M / (X[1] * eqs.model.m))
    ours = -V_th * (math.sqrt(math.pi) * k["a1"] / (4 * k["a2"]) + X[2] * k["a4"] / (3 * V_th ** 3 * k["a2"]))
    printed = -V_th * (math.sqrt(math.pi) * k["a1"] / (4 * k["a2"]) + 3 * X[2] * k["a4"] / (V_th ** 3 * k["a2"]))
    assert X[0] == pytest.approx(ours, rel=1e-8)
    assert abs(printed / X[0] - 1) > 1e-3
