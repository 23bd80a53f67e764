"""Analytic limits against the exact master equation as eps^2 -> 0."""

import math

import numpy as np
import pytest

from granratchet_md.geometry import Body, outline, polygon_vertices
from theory.collision_integrals import CollisionModel
from theory.limits import (heavy_eta, heavy_mean_velocity, isosceles_mean_velocity, piston_heavy_drift,
                           piston_mean_velocity)
from theory.master import solve

T_G = 0.7


def _model(body, e2):
    return CollisionModel.from_body(body, M=1.0 / e2, m=1.0, density=0.03, n_disks=500)


def _isosceles(alpha, apex_deg=40.0):
    v = outline(polygon_vertices("isosceles", side=10.0, apex_angle=apex_deg))
    return Body(v - v.mean(axis=0), 0.0, alpha, alpha)         # sharp (r_e = 0), as in eq. "isosc"


def test_isosceles_heavy_limit():
    """eq. "isosc": relative error of <V> and of eta = (1+alpha)/2 vanish like eps^2."""
    errors = []
    for e2 in (0.03, 0.003):
        mod = _model(_isosceles(0.6), e2)
        sol = solve(mod, T_G, tol=1e-6)
        formula = isosceles_mean_velocity(T_G, 1.0, e2, sol["eta"], math.radians(20.0))
        assert heavy_mean_velocity(mod, T_G, sol["eta"]) == pytest.approx(formula, rel=1e-12)
        errors.append((abs(sol["mean_V"] / formula - 1), abs(sol["eta"] / heavy_eta(0.6) - 1)))
    (v1, t1), (v2, t2) = errors
    assert v2 < 3e-3 and t2 < 1e-3
    assert 7 < v1 / v2 < 13 and 7 < t1 / t2 < 13          # O(eps^2)


def test_piston_heavy_limit():
    """Flat piston, alpha_1 = 0.9, alpha_2 = 0.4: master -> the flux-balance drift like eps^2."""
    body = Body(np.array([[0.0, -5.0], [0.0, 5.0]]), 0.0, 0.9, 0.4)
    exact = piston_heavy_drift(T_G, 1.0, 0.9, 0.4)
    errs = [abs(solve(_model(body, e2), T_G, tol=1e-7)["mean_V"] / exact - 1) for e2 in (0.01, 0.001)]
    assert errs[1] < 1e-3 and 7 < errs[0] / errs[1] < 13
    # the printed formula is the first order in (alpha_2 - alpha_1): off by ~ (V/sqrt(T_g/m))^2
    assert abs(piston_mean_velocity(T_G, 1.0, 0.9, 0.4) / exact - 1) < 0.02
    small = piston_heavy_drift(T_G, 1.0, 0.9, 0.85)
    assert piston_mean_velocity(T_G, 1.0, 0.9, 0.85) == pytest.approx(small, rel=1e-4)


def test_piston_first_correction_in_eps2():
    """d<V>/d eps^2 of the master equation has the sign of the linear theory's sqrt(1 + eta eps^2)
    and not that of the printed [1 + eps^2 (eta - 1)] (eta < 1)."""
    body = Body(np.array([[0.0, -5.0], [0.0, 5.0]]), 0.0, 0.9, 0.85)
    sols = {e2: solve(_model(body, e2), T_G, tol=1e-7) for e2 in (0.05, 0.1)}
    slope = (sols[0.1]["mean_V"] - sols[0.05]["mean_V"]) / 0.05 / piston_heavy_drift(T_G, 1.0, 0.9, 0.85)
    eta = sols[0.1]["eta"]
    assert slope > 0 and eta - 1 < 0
    assert slope == pytest.approx(eta / 2, rel=0.15)      # sqrt(1 + eta eps^2) ~ 1 + eta eps^2 / 2
