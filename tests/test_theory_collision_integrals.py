"""Collision integrals: fast closed-form rates against the literal quadrature of eq. "rules"."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from granratchet_md.spec import load_spec
from theory.collision_integrals import CollisionModel, half_moments, moment_rate, post_collision, rates


def _specs():
    tri = load_spec("triangle").replace({"object.mass_ratio": 2.0, "object.vertex_radius": 1.0,
                                         "object.restitution_left": 0.9})
    pis = load_spec("piston").replace({"object.mass_ratio": 0.3, "object.vertex_radius": 0.5})
    d = load_spec("triangle").to_dict()
    d["object"] = {"shape": "polygon", "vertices": [[0, 0], [4, -2], [6, 1], [1, 4]], "vertex_radius": 0.3,
                   "mass_ratio": 8.0, "restitution_left": 0.7, "restitution_right": 0.2}
    return {"triangle": tri, "piston": pis, "polygon": load_spec(d)}


SPECS = _specs()


def test_half_moments_against_quad():
    for mu, sigma in [(0.3, 0.7), (-1.2, 0.5), (2.0, 1.3)]:
        H = half_moments(np.array(mu), sigma, 3)
        for k in range(4):
            ref = quad(lambda g: -g * g ** k * math.exp(-0.5 * ((g - mu) / sigma) ** 2) / (sigma * math.sqrt(2 * math.pi)),
                       -np.inf, 0.0, epsabs=1e-14, epsrel=1e-12)[0]
            assert H[k] == pytest.approx(ref, rel=1e-10, abs=1e-14)


def test_collision_rule_conserves_x_momentum_and_tangential_velocity():
    rng = np.random.default_rng(3)
    V, vx, vy, th, al = rng.normal(size=5), rng.normal(size=5), rng.normal(size=5), rng.uniform(0, 6.3, 5), rng.uniform(0, 1, 5)
    e2 = 0.4
    V1, vx1, vy1 = post_collision(V, vx, vy, np.sin(th), np.cos(th), al, e2)
    np.testing.assert_allclose(V1 / e2 + vx1, V / e2 + vx, atol=1e-12)          # M V + m v_x, m = 1
    np.testing.assert_allclose(vx1 * np.cos(th) + vy1 * np.sin(th), vx * np.cos(th) + vy * np.sin(th), atol=1e-12)
    n = np.stack([np.sin(th), -np.cos(th)])
    rel0 = (V - vx) * n[0] - vy * n[1]
    rel1 = (V1 - vx1) * n[0] - vy1 * n[1]
    np.testing.assert_allclose(rel1, -al * rel0, atol=1e-12)


@pytest.mark.parametrize("name", sorted(SPECS))
def test_fast_rates_equal_literal_quadrature(name):
    mod = CollisionModel.from_spec(SPECS[name], n_theta=12)
    M, N, m = mod.M, mod.n_disks, mod.m
    st = (0.3 * math.sqrt(0.7 / M), 0.7, 0.05 * (0.7 / M) ** 1.5, 0.02, -0.03, 0.63)
    r = rates(mod, st, n_V=32)
    mV, ux, uy = st[0], st[3], st[4]
    checks = {"dV": lambda V, vx, vy: V, "dT_r": lambda V, vx, vy: M * (V - mV) ** 2,
              "dxi_central": lambda V, vx, vy: (V - mV) ** 3, "dvx": lambda V, vx, vy: vx / N,
              "dvy": lambda V, vx, vy: vy / N,
              "dT_g": lambda V, vx, vy: 0.5 * m * ((vx - ux) ** 2 + (vy - uy) ** 2) / N}
    for key, f in checks.items():
        assert r[key] == pytest.approx(moment_rate(mod, st, f, n_V=32), rel=1e-8, abs=1e-14), key


def test_energy_balance_elastic_collisions():
    """alpha = 1: the kinetic energy lost by the object is gained by the gas."""
    spec = load_spec("triangle").replace({"object.restitution_right": 1.0, "object.mass_ratio": 3.0})
    mod = CollisionModel.from_spec(spec)
    r = rates(mod, (0.1, 0.9, 0.02, 0.05, 0.01, 0.6))
    M, N, m = mod.M, mod.n_disks, mod.m
    d_object = 0.5 * r["dT_r"] + M * 0.1 * r["dV"]            # d/dt M<V^2>/2
    d_gas = N * (r["dT_g"] + m * (0.05 * r["dvx"] + 0.01 * r["dvy"]))   # d/dt N m <v^2>/2
    assert d_object + d_gas == pytest.approx(0.0, abs=1e-12 * abs(d_object))


def test_collision_frequency_at_rest():
    """omega_c for a Gaussian object and a gas at rest: n C~ sum F sqrt(T_g/m + sin^2 T_r/M)/sqrt(2 pi)."""
    mod = CollisionModel.from_spec(SPECS["polygon"])
    T_r, T_g = 0.4, 0.9
    ref = mod.density * mod.perimeter * np.sum(mod.weight * np.sqrt(T_g / mod.m + mod.sin ** 2 * T_r / mod.M)) / math.sqrt(2 * math.pi)
    assert rates(mod, (0, T_r, 0, 0, 0, T_g), n_V=80)["omega_c"] == pytest.approx(ref, rel=1e-11)
