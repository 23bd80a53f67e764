"""Corrected coefficients u1-u3, a1-a4, b1-b6, c1-c8, d1-d3, e1-e6 (paper appendix, eq. "coeff").

Each coefficient is ``int F(theta) k(theta) dtheta`` with a per-element integrand
``k(q)`` of the element quantities q = :func:`nodes` (sin, cos, alpha, eps^2, z), ``z = 1/(eta eps^2) = T_g M / (T_r m)``. The integrands
below are the exact first-order Taylor coefficients of the Gram-Charlier collision integrals
(:mod:`theory.collision_integrals`) in <V> - <v_x>, <v_y> and xi (and their products with xi),
derived by integrating the half-line Gaussian moments symbolically, and they are checked
against the quadrature in ``tests/test_theory_coefficients.py``. They enter the moment
equations avequations1-6 with the prefactors and V_th powers of :mod:`theory.moments`
(which correct two powers of the printed main text). Notation: ``A = 1 + alpha``,
``x = eps^2 sin^2``, ``D = 1 + x``, ``W = sqrt(z + sin^2)``.

Where the printed appendix differs from these forms only by ``sin`` or ``cos`` (which integrate
to zero over any closed body: ``int F n = 0``) the printed form is equivalent; the genuine
errors are listed in ``docs/errata.md``.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from .collision_integrals import CollisionModel


def nodes(sin, cos, alpha, eps2: float, z: float) -> SimpleNamespace:
    """Shared per-element quantities: s, c, al, e2, z and A, s2, x, D, W (see module doc)."""
    s2 = sin * sin
    x = eps2 * s2
    return SimpleNamespace(s=sin, c=cos, al=alpha, e2=eps2, z=z, A=1.0 + alpha, s2=s2, x=x, D=1.0 + x,
                           W=np.sqrt(z + s2))


def _b1(q):
    return q.A * q.x * q.W * (q.e2 * (q.A * q.z + (q.al - 1) * q.s2) - 2) / q.D ** 2


def _b2_bracket(q):
    return q.A * q.x * (q.e2 * (3 * q.A * q.z + (3 * q.al - 1) * q.s2) - 4) / q.D ** 2


def _b5_bracket(q):
    return (2 * q.A * q.x * q.s * ((3 * q.al - 1) * q.x * q.s2 + 3 * (q.al - 1) * q.x * q.z - 4 * q.s2 - 6 * q.z)
            / (q.W ** 3 * q.D ** 2))


def _c1(q):
    al, z, s2 = q.al, q.z, q.s2
    brace = (q.e2 * q.e2 * s2 * ((1 - al + al * al) * s2 * s2 + al * (1 + 2 * al) * s2 * z + q.A ** 2 * z * z)
             + q.x * (3 * (1 - al) * s2 - (1 + 3 * al) * z) + 3 * s2 + z)
    return q.e2 * q.s * q.A * brace / q.D ** 3


def _c2_bracket(q):
    """c2 = c5 = sin * this; c6 = cos * this."""
    al, z, s2 = q.al, q.z, q.s2
    brace = (q.e2 * q.e2 * s2 * ((1 - al + 4 * al * al) * s2 * s2 + (2 + 7 * al + 8 * al * al) * s2 * z
                                 + 4 * q.A ** 2 * z * z)
             + 3 * q.x * ((1 - 3 * al) * s2 - (1 + 3 * al) * z) + 6 * s2 + 3 * z)
    return 2 * q.A * q.e2 * q.s * brace / (q.W * q.D ** 3)


def _c3(q):
    al, z, s2, x = q.al, q.z, q.s2, q.x
    poly = (x * x * (4 * (1 - al + al * al) * s2 * s2 + (6 - 5 * al + 8 * al * al) * s2 * z
                     + (1 - al + 4 * al * al) * z * z)
            + x * (12 * (1 - al) * s2 * s2 + (17 - 21 * al) * s2 * z + 3 * (1 - 3 * al) * z * z)
            + 12 * s2 * s2 + 19 * s2 * z + 6 * z * z)
    return -2 * q.A * x * poly / (q.W ** 3 * q.D ** 3)


def _c4_bracket(q):
    """c4 = c7 = sin * this; c8 = cos * this."""
    al, x = q.al, q.x
    return -q.A * x * (6 + 3 * (1 - 3 * al) * x + (1 - al + 4 * al * al) * x * x) / q.D ** 3


def _e2_bracket(q):
    return q.A * (3 * q.A * q.s2 + (3 * q.al - 1 - 4 * q.x) * q.z) / q.D ** 2


def _e5_bracket(q):
    return q.A * q.s ** 3 * (3 * q.A * q.s2 + (5 + 3 * q.al + 2 * q.x) * q.z) / (q.W ** 3 * q.D ** 2)


#: per-element integrands k(q) of every coefficient, q = :func:`nodes`
INTEGRANDS = {
    "u1": lambda q: q.W,
    "u2": lambda q: q.s2 * q.s2 / q.W ** 3,
    "u3": lambda q: q.s2 * q.s * q.c / q.W ** 3,
    "a1": lambda q: q.s * q.A * q.W ** 2 / q.D,
    "a2": lambda q: q.s2 * q.A * q.W / q.D,
    "a3": lambda q: q.s * q.c * q.A * q.W / q.D,
    "a4": lambda q: q.A * q.s2 * q.s2 / (q.D * q.W),
    "b1": _b1,
    "b2": lambda q: q.s * _b2_bracket(q),
    "b3": lambda q: q.c * _b2_bracket(q),
    "b4": lambda q: q.A * q.x * q.s * ((q.al - 1) * q.x - 2) / q.D ** 2,
    "b5": lambda q: q.s * _b5_bracket(q),
    "b6": lambda q: q.c * _b5_bracket(q),
    "c1": _c1,
    "c2": lambda q: q.s * _c2_bracket(q),
    "c3": _c3,
    "c4": lambda q: q.s * _c4_bracket(q),
    "c5": lambda q: q.s * _c2_bracket(q),
    "c6": lambda q: q.c * _c2_bracket(q),
    "c7": lambda q: q.s * _c4_bracket(q),
    "c8": lambda q: q.c * _c4_bracket(q),
    "d1": lambda q: q.c * q.A * q.W ** 2 / q.D,
    "d2": lambda q: q.A * q.c * q.c * q.W / q.D,
    "d3": lambda q: q.A * q.s2 * q.s * q.c / (q.D * q.W),
    "e1": lambda q: q.A * q.W * (q.z * (q.al - 1 - 2 * q.x) + q.A * q.s2) / q.D ** 2,
    "e2": lambda q: q.s * _e2_bracket(q),
    "e3": lambda q: q.c * _e2_bracket(q),
    "e4": lambda q: q.A ** 2 * q.s2 * q.s / q.D ** 2,
    "e5": lambda q: q.s * _e5_bracket(q),
    "e6": lambda q: q.c * _e5_bracket(q),
}

NAMES = tuple(INTEGRANDS)


def coefficients(model: CollisionModel, z: float, integrands: dict | None = None) -> dict:
    """All coefficients {name: int F k dtheta} of ``model`` (body, eps^2) at ``z``.

    ``integrands`` overrides :data:`INTEGRANDS` (used by the tests to show that the printed
    forms fail).
    """
    table = INTEGRANDS if integrands is None else integrands
    q = nodes(model.sin, model.cos, model.alpha, model.eps2, z)
    w = model.weight
    return {name: float(w @ k(q)) for name, k in table.items()}
