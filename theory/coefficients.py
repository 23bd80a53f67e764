"""Corrected coefficients u1-u3, a1-a4, b1-b6, c1-c8, d1-d3, e1-e6 (paper appendix, eq. "coeff").

Each coefficient is ``int F(theta) k(theta) dtheta`` with a per-element integrand
``k(sin, cos, alpha, eps^2, z)``, ``z = 1/(eta eps^2) = T_g M / (T_r m)``. The integrands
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

import numpy as np

from .collision_integrals import CollisionModel


def _b1(s, c, al, e2, z):
    A, x, D, W = 1 + al, e2 * s * s, 1 + e2 * s * s, np.sqrt(z + s * s)
    return A * x * W * (e2 * (A * z + (al - 1) * s * s) - 2) / D ** 2


def _b2_bracket(s, al, e2, z):
    A, x, D = 1 + al, e2 * s * s, 1 + e2 * s * s
    return A * x * (e2 * (3 * A * z + (3 * al - 1) * s * s) - 4) / D ** 2


def _b5_bracket(s, al, e2, z):
    A, x, D, W = 1 + al, e2 * s * s, 1 + e2 * s * s, np.sqrt(z + s * s)
    return (2 * A * x * s * ((3 * al - 1) * x * s * s + 3 * (al - 1) * x * z - 4 * s * s - 6 * z)
            / (W ** 3 * D ** 2))


def _c1(s, c, al, e2, z):
    A, x, D, s2 = 1 + al, e2 * s * s, 1 + e2 * s * s, s * s
    brace = (e2 * e2 * s2 * ((1 - al + al * al) * s2 * s2 + al * (1 + 2 * al) * s2 * z + A * A * z * z)
             + x * (3 * (1 - al) * s2 - (1 + 3 * al) * z) + 3 * s2 + z)
    return e2 * s * A * brace / D ** 3


def _c2_bracket(s, al, e2, z):
    """c2 = c5 = s * this; c6 = cos * this."""
    A, x, D, s2, W = 1 + al, e2 * s * s, 1 + e2 * s * s, s * s, np.sqrt(z + s * s)
    brace = (e2 * e2 * s2 * ((1 - al + 4 * al * al) * s2 * s2 + (2 + 7 * al + 8 * al * al) * s2 * z
                             + 4 * A * A * z * z)
             + 3 * x * ((1 - 3 * al) * s2 - (1 + 3 * al) * z) + 6 * s2 + 3 * z)
    return 2 * A * e2 * s * brace / (W * D ** 3)


def _c3(s, c, al, e2, z):
    A, x, D, s2, W = 1 + al, e2 * s * s, 1 + e2 * s * s, s * s, np.sqrt(z + s * s)
    poly = (x * x * (4 * (1 - al + al * al) * s2 * s2 + (6 - 5 * al + 8 * al * al) * s2 * z
                     + (1 - al + 4 * al * al) * z * z)
            + x * (12 * (1 - al) * s2 * s2 + (17 - 21 * al) * s2 * z + 3 * (1 - 3 * al) * z * z)
            + 12 * s2 * s2 + 19 * s2 * z + 6 * z * z)
    return -2 * A * x * poly / (W ** 3 * D ** 3)


def _c4_bracket(s, al, e2, z):
    """c4 = c7 = s * this; c8 = cos * this."""
    A, x, D = 1 + al, e2 * s * s, 1 + e2 * s * s
    return -A * x * (6 + 3 * (1 - 3 * al) * x + (1 - al + 4 * al * al) * x * x) / D ** 3


def _e2_bracket(s, al, e2, z):
    A, x, D = 1 + al, e2 * s * s, 1 + e2 * s * s
    return A * (3 * A * s * s + (3 * al - 1 - 4 * x) * z) / D ** 2


def _e5_bracket(s, al, e2, z):
    A, x, D, W = 1 + al, e2 * s * s, 1 + e2 * s * s, np.sqrt(z + s * s)
    return A * s ** 3 * (3 * A * s * s + (5 + 3 * al + 2 * x) * z) / (W ** 3 * D ** 2)


#: per-element integrands k(sin, cos, alpha, eps^2, z) of every coefficient
INTEGRANDS = {
    "u1": lambda s, c, al, e2, z: np.sqrt(z + s * s),
    "u2": lambda s, c, al, e2, z: s ** 4 / (z + s * s) ** 1.5,
    "u3": lambda s, c, al, e2, z: s ** 3 * c / (z + s * s) ** 1.5,
    "a1": lambda s, c, al, e2, z: s * (1 + al) * (z + s * s) / (1 + e2 * s * s),
    "a2": lambda s, c, al, e2, z: s * s * (1 + al) * np.sqrt(z + s * s) / (1 + e2 * s * s),
    "a3": lambda s, c, al, e2, z: s * c * (1 + al) * np.sqrt(z + s * s) / (1 + e2 * s * s),
    "a4": lambda s, c, al, e2, z: (1 + al) * s ** 4 / ((1 + e2 * s * s) * np.sqrt(z + s * s)),
    "b1": _b1,
    "b2": lambda s, c, al, e2, z: s * _b2_bracket(s, al, e2, z),
    "b3": lambda s, c, al, e2, z: c * _b2_bracket(s, al, e2, z),
    "b4": lambda s, c, al, e2, z: (1 + al) * e2 * s ** 3 * ((al - 1) * e2 * s * s - 2) / (1 + e2 * s * s) ** 2,
    "b5": lambda s, c, al, e2, z: s * _b5_bracket(s, al, e2, z),
    "b6": lambda s, c, al, e2, z: c * _b5_bracket(s, al, e2, z),
    "c1": _c1,
    "c2": lambda s, c, al, e2, z: s * _c2_bracket(s, al, e2, z),
    "c3": _c3,
    "c4": lambda s, c, al, e2, z: s * _c4_bracket(s, al, e2, z),
    "c5": lambda s, c, al, e2, z: s * _c2_bracket(s, al, e2, z),
    "c6": lambda s, c, al, e2, z: c * _c2_bracket(s, al, e2, z),
    "c7": lambda s, c, al, e2, z: s * _c4_bracket(s, al, e2, z),
    "c8": lambda s, c, al, e2, z: c * _c4_bracket(s, al, e2, z),
    "d1": lambda s, c, al, e2, z: c * (1 + al) * (z + s * s) / (1 + e2 * s * s),
    "d2": lambda s, c, al, e2, z: (1 + al) * c * c * np.sqrt(z + s * s) / (1 + e2 * s * s),
    "d3": lambda s, c, al, e2, z: (1 + al) * s ** 3 * c / ((1 + e2 * s * s) * np.sqrt(z + s * s)),
    "e1": lambda s, c, al, e2, z: ((1 + al) * np.sqrt(z + s * s)
                                   * (z * (al - 1 - 2 * e2 * s * s) + (1 + al) * s * s) / (1 + e2 * s * s) ** 2),
    "e2": lambda s, c, al, e2, z: s * _e2_bracket(s, al, e2, z),
    "e3": lambda s, c, al, e2, z: c * _e2_bracket(s, al, e2, z),
    "e4": lambda s, c, al, e2, z: (1 + al) ** 2 * s ** 3 / (1 + e2 * s * s) ** 2,
    "e5": lambda s, c, al, e2, z: s * _e5_bracket(s, al, e2, z),
    "e6": lambda s, c, al, e2, z: c * _e5_bracket(s, al, e2, z),
}

NAMES = tuple(INTEGRANDS)


def coefficients(model: CollisionModel, z: float, integrands: dict | None = None) -> dict:
    """All coefficients {name: int F k dtheta} of ``model`` (body, eps^2) at ``z``.

    ``integrands`` overrides :data:`INTEGRANDS` (used by the tests to show that the printed
    forms fail).
    """
    table = INTEGRANDS if integrands is None else integrands
    s, c, al, w = model.sin, model.cos, model.alpha, model.weight
    return {name: float(np.sum(w * k(s, c, al, model.eps2, z))) for name, k in table.items()}
