"""Analytic limits of the object's stationary state (paper section 3), tested against ``master``.

* :func:`flat_face_eta`: a body whose faces all have normals along x (a flat piston without
  rounding) and one restitution alpha: eta = T_r/T_g = (1 + alpha) / (2 + eps^2 (1 - alpha)),
  exact for every eps^2 with a Gaussian P(V) (the 1D inelastic Rayleigh piston).
* :func:`heavy_eta`: eta -> (1 + alpha)/2 for eps^2 -> 0, any shape, uniform alpha
  (b1 = 0 at leading order).
* :func:`heavy_mean_velocity` / :func:`isosceles_mean_velocity` (eq. "isosc"): uniform alpha,
  eps^2 -> 0: <V> = -(eta - 1)/4 sqrt(2 pi T_g/m) eps^2 int F sin^3 / int F sin^2, which for
  a sharp isosceles triangle of half apex angle theta_0 is
  -(1 - eta)/4 sqrt(2 pi T_g/m) eps^2 (1 - sin theta_0).
* :func:`piston_mean_velocity`: flat piston with alpha_1 (left face) and alpha_2 (right face):
  <V> = -sqrt(2 pi T_g/m) (alpha_2 - alpha_1) / (4 (2 + alpha_1 + alpha_2)) (printed, first
  order in alpha_2 - alpha_1), optionally times the printed [1 + eps^2 (eta - 1)] or the
  linear theory's sqrt(1 + eta eps^2) (a1/a2 of a flat piston);
* :func:`piston_heavy_drift`: the exact eps^2 -> 0 drift of the flat piston, the speed at
  which the momentum fluxes on the two faces balance,
  (1 + alpha_2) f(V) = (1 + alpha_1) f(-V), f(V) = <(V - v_x)^2 Theta(V - v_x)>; the printed
  formula is its linearisation in V / sqrt(T_g/m).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from .collision_integrals import CollisionModel


def flat_face_eta(alpha: float, eps2: float) -> float:
    """eta of a flat face (normals along x) with restitution alpha, any mass ratio eps^2."""
    return (1.0 + alpha) / (2.0 + eps2 * (1.0 - alpha))


def heavy_eta(alpha: float) -> float:
    """eta for eps^2 -> 0 with a uniform restitution alpha (any convex body)."""
    return 0.5 * (1.0 + alpha)


def heavy_mean_velocity(model: CollisionModel, T_g: float, eta: float) -> float:
    """<V> for eps^2 -> 0, uniform alpha (first line of eq. "isosc" with V_th eliminated)."""
    s = model.sin
    ratio = float(np.sum(model.weight * s ** 3) / np.sum(model.weight * s ** 2))
    return -(eta - 1.0) / 4.0 * math.sqrt(2.0 * math.pi * T_g / model.m) * model.eps2 * ratio


def isosceles_mean_velocity(T_g: float, m: float, eps2: float, eta: float, theta0: float) -> float:
    """Eq. "isosc" (second line): sharp isosceles triangle, half apex angle theta0 (rad)."""
    return -(1.0 - eta) / 4.0 * math.sqrt(2.0 * math.pi * T_g / m) * eps2 * (1.0 - math.sin(theta0))


def piston_mean_velocity(T_g: float, m: float, alpha_1: float, alpha_2: float, *, eps2: float = 0.0,
                         eta: float = 1.0, correction: str | None = None) -> float:
    """Printed drift of a flat piston (alpha_1 left face, alpha_2 right face).

    ``correction``: None (eps^2 -> 0), ``"printed"`` (times 1 + eps^2 (eta - 1)) or
    ``"linear"`` (times sqrt(1 + eta eps^2), the a1/a2 ratio of the linearised closure).
    """
    v = -math.sqrt(2.0 * math.pi * T_g / m) * (alpha_2 - alpha_1) / (4.0 * (2.0 + alpha_1 + alpha_2))
    factor = {None: 1.0, "printed": 1.0 + eps2 * (eta - 1.0), "linear": math.sqrt(1.0 + eta * eps2)}
    return v * factor[correction]


def piston_heavy_drift(T_g: float, m: float, alpha_1: float, alpha_2: float) -> float:
    """Exact eps^2 -> 0 drift of a flat piston: root of the momentum-flux balance."""
    sigma = math.sqrt(T_g / m)

    def flux(V):                       # <(V - v)^2 Theta(V - v)>, v ~ N(0, sigma^2)
        t = V / sigma
        return (V * V + sigma * sigma) * 0.5 * math.erfc(-t / math.sqrt(2.0)) \
            + V * sigma * math.exp(-0.5 * t * t) / math.sqrt(2.0 * math.pi)

    if alpha_1 == alpha_2:
        return 0.0
    return brentq(lambda V: (1.0 + alpha_2) * flux(V) - (1.0 + alpha_1) * flux(-V), -5 * sigma, 5 * sigma,
                  xtol=1e-15 * sigma)
