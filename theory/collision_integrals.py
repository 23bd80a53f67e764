"""Object-disk collision integrals by direct quadrature (paper eqs. "rules", "trate", "coll").

The object's velocity V has the Gram-Charlier pdf of eq. "pdfnogauss" (mean <V>, temperature
T_r = M <(V-<V>)^2>, third central moment xi) and the disks a drifting Maxwellian
phi(v) = m/(2 pi T_g) exp(-m |v - u|^2 / (2 T_g)), u = (<v_x>, <v_y>). A surface element of
tangent angle theta (outward normal n = (sin th, -cos th)) is met at the rate
n C~ F(theta) dtheta (-g) Theta(-g) per unit relative-velocity measure, where
g = (v - V e_x) . n < 0 is the normal relative velocity, and the collision changes the
velocities by eq. "rules".

Two evaluations, both without linearisation:

* :func:`moment_rate` integrates ``f(after) - f(before)`` for *any* function ``f(V, v_x, v_y)``
  over V (Gauss-Hermite with the Gram-Charlier weight), the normal relative velocity
  (Gauss-Legendre on the colliding half-line) and the tangential one (Gauss-Hermite), using the
  collision rule literally (:func:`post_collision`). It is the reference.
* :func:`rates` gives the six moment rates and omega_c fast: the post-collision change of every
  moment is a polynomial in g, whose half-line Gaussian integrals are closed forms
  (:func:`half_moments`); only V is integrated numerically.

State vectors follow ``STATE`` = (mean_V, T_r, xi, mean_vx, mean_vy, T_g). Units: those of the
inputs (reduced: m = sigma = T_b = 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import erfc

from granratchet_md.geometry import Body

#: order of the moment state vector used across the theory package
STATE = ("mean_V", "T_r", "xi", "mean_vx", "mean_vy", "T_g")


@dataclass(frozen=True)
class CollisionModel:
    """Everything the collision integrals need: F(theta) nodes, masses, density.

    ``sin, cos, weight, alpha``: quadrature of F(theta) (``sum(weight) == 1``) from
    :meth:`granratchet_md.geometry.Body.quadrature`; ``perimeter`` = C~; ``M``, ``m`` masses;
    ``density`` = n = N/A; ``n_disks`` = N.
    """

    sin: np.ndarray
    cos: np.ndarray
    weight: np.ndarray
    alpha: np.ndarray
    perimeter: float
    M: float
    m: float
    density: float
    n_disks: int

    @classmethod
    def from_body(cls, body: Body, *, M: float, m: float, density: float, n_disks: int,
                  n_theta: int = 24) -> "CollisionModel":
        """Model for a :class:`Body` (``n_theta`` Gauss-Legendre nodes per arc piece)."""
        theta, weight, alpha = body.quadrature(n_theta)
        keep = weight > 0.0                      # r_e = 0: arcs carry no weight
        theta, weight, alpha = theta[keep], weight[keep], alpha[keep]
        return cls(np.sin(theta), np.cos(theta), weight, alpha, float(body.perimeter),
                   float(M), float(m), float(density), int(n_disks))

    @classmethod
    def from_spec(cls, spec, *, n_theta: int = 24) -> "CollisionModel":
        """Model of ``spec`` (which must have an object)."""
        body = Body.from_spec(spec)
        if body is None:
            raise ValueError("the spec has no [object]: no object-disk collisions")
        return cls.from_body(body, M=spec.object.mass, m=spec.gas.mass,
                             density=spec.gas.number_density, n_disks=spec.gas.n_disks,
                             n_theta=n_theta)

    @property
    def eps2(self) -> float:
        """Mass ratio eps^2 = m / M."""
        return self.m / self.M

    @property
    def object_kick(self) -> np.ndarray:
        """a(theta) = (1 + alpha) eps^2 sin / (1 + eps^2 sin^2): Delta V = a g (eq. "rules")."""
        e2 = self.eps2
        return (1.0 + self.alpha) * e2 * self.sin / (1.0 + e2 * self.sin ** 2)

    @property
    def disk_kick(self) -> np.ndarray:
        """b(theta) = (1 + alpha) / (1 + eps^2 sin^2): Delta v = -b g n (eq. "rules")."""
        return (1.0 + self.alpha) / (1.0 + self.eps2 * self.sin ** 2)


def post_collision(V, vx, vy, sin, cos, alpha, eps2):
    """Post-collisional (V, v_x, v_y) from pre-collisional ones, eq. "rules" as printed."""
    delta = (vx - V) * sin - vy * cos
    k = (1.0 + alpha) * delta / (1.0 + eps2 * sin ** 2)
    return V + eps2 * sin * k, vx - sin * k, vy + cos * k


def gram_charlier_nodes(mean_V: float, T_r: float, xi: float, M: float, n: int = 40):
    """Nodes and signed weights for E[h(V)] under eq. "pdfnogauss" (sum of weights = 1).

    P(V) = G(V) [1 + xi He_3(x) / (6 s^3)], x = (V - <V>)/s, s^2 = T_r/M (Gauss-Hermite, exact
    for polynomials of degree < 2n - 3).
    """
    x, w = np.polynomial.hermite_e.hermegauss(n)
    s = math.sqrt(T_r / M)
    w = w / math.sqrt(2.0 * math.pi) * (1.0 + xi * (x ** 3 - 3.0 * x) / (6.0 * s ** 3))
    return mean_V + s * x, w


def half_moments(mu, sigma: float, kmax: int):
    """E[(-g) Theta(-g) g^k] for g ~ N(mu, sigma^2), k = 0..kmax; shape ``mu.shape + (kmax+1,)``.

    Closed forms from I_j = E[g^j Theta(-g)]: I_0 = Phi(-mu/sigma),
    I_1 = mu I_0 - sigma^2 pdf(0), I_j = mu I_{j-1} + (j-1) sigma^2 I_{j-2}; the result is -I_{k+1}.
    """
    mu = np.asarray(mu, dtype=float)
    t = mu / sigma
    I = [0.5 * erfc(t / math.sqrt(2.0))]
    pdf0 = np.exp(-0.5 * t * t) / (sigma * math.sqrt(2.0 * math.pi))
    I.append(mu * I[0] - sigma ** 2 * pdf0)
    for j in range(2, kmax + 2):
        I.append(mu * I[j - 1] + (j - 1) * sigma ** 2 * I[j - 2])
    return -np.stack(I[1:kmax + 2], axis=-1)


def _unpack(state):
    mean_V, T_r, xi, ux, uy, T_g = (float(v) for v in state)
    if T_r <= 0.0 or T_g <= 0.0:
        raise ValueError(f"temperatures must be positive (T_r={T_r}, T_g={T_g})")
    return mean_V, T_r, xi, ux, uy, T_g


def rates(model: CollisionModel, state, *, n_V: int = 40) -> dict:
    """Exact (Gram-Charlier, non-linearised) collision rates at ``state`` (order ``STATE``).

    Returns a dict (units per time): ``omega_c`` (eq. "coll"); object ``dV`` = d<V>/dt,
    ``dT_r`` = dT_r/dt, ``dxi_central`` = int (V-<V>)^3 dP/dt dV (the paper's c-terms; the true
    d xi/dt adds -3 (T_r/M) d<V>/dt); per-disk gas rates ``dvx``, ``dvy``, ``dT_g`` (already
    divided by N).
    """
    mean_V, T_r, xi, ux, uy, T_g = _unpack(state)
    V, wV = gram_charlier_nodes(mean_V, T_r, xi, model.M, n_V)
    s, c = model.sin[:, None], model.cos[:, None]
    Vc = (V - mean_V)[None, :]
    mu = (ux - V[None, :]) * s - uy * c                      # mean normal relative velocity
    H = half_moments(mu, math.sqrt(T_g / model.m), 3)
    H0, H1, H2, H3 = H[..., 0], H[..., 1], H[..., 2], H[..., 3]
    a = model.object_kick[:, None]
    b = model.disk_kick[:, None]
    w = (model.density * model.perimeter) * model.weight[:, None] * wV[None, :]
    N = model.n_disks

    def total(x):
        return float(np.sum(w * x))

    return {
        "omega_c": total(H0),
        "dV": total(a * H1),
        "dT_r": model.M * total(2.0 * Vc * a * H1 + a * a * H2),
        "dxi_central": total(3.0 * Vc ** 2 * a * H1 + 3.0 * Vc * a * a * H2 + a ** 3 * H3),
        "dvx": total(-b * s * H1) / N,
        "dvy": total(b * c * H1) / N,
        "dT_g": 0.5 * model.m * total(-2.0 * b * (H2 - mu * H1) + b * b * H2) / N,
    }


def moment_rate(model: CollisionModel, state, f, *, n_V: int = 32, n_g: int = 48,
                n_h: int = 6) -> float:
    """Total rate of change of sum f over collisions: int P phi (-g) Theta(-g) [f(after) - f(before)].

    ``f(V, v_x, v_y)`` is any vectorised function. For a moment of P(V) this is
    d<f>/dt; for a disk moment divide by N to get the per-disk rate d<f(v)>/dt. Direct
    quadrature of eqs. "rules" + "trate": Gram-Charlier Gauss-Hermite in V (``n_V``), Gauss-
    Legendre over the colliding half-line g < 0 (``n_g``, truncated 10 standard deviations
    out), Gauss-Hermite in the tangential relative velocity (``n_h``).
    """
    mean_V, T_r, xi, ux, uy, T_g = _unpack(state)
    sigma = math.sqrt(T_g / model.m)
    V, wV = gram_charlier_nodes(mean_V, T_r, xi, model.M, n_V)
    xg, wg = np.polynomial.legendre.leggauss(n_g)
    xh, wh = np.polynomial.hermite_e.hermegauss(n_h)
    wh = wh / math.sqrt(2.0 * math.pi)
    s = model.sin[:, None, None, None]
    c = model.cos[:, None, None, None]
    al = model.alpha[:, None, None, None]
    Vn = V[None, :, None, None]
    mu = (ux - Vn) * s - uy * c                      # <g | V>
    nu = (ux - Vn) * c + uy * s                      # <h | V>, h = (v - V e_x) . k_par
    t_hi = -mu / sigma                               # g < 0  <=>  standardised t < t_hi
    t_lo = np.minimum(t_hi, 0.0) - 10.0
    half = 0.5 * (t_hi - t_lo)
    t = t_lo + half * (xg[None, None, :, None] + 1.0)
    g = mu + sigma * t
    h = nu + sigma * xh[None, None, None, :]
    vx = Vn + g * s + h * c
    vy = -g * c + h * s
    V1, vx1, vy1 = post_collision(Vn, vx, vy, s, c, al, model.eps2)
    integrand = (-g) * (f(V1, vx1, vy1) - f(Vn + 0.0 * vx, vx, vy))
    pdf_t = np.exp(-0.5 * t * t) / math.sqrt(2.0 * math.pi)
    weights = (model.weight[:, None, None, None] * wV[None, :, None, None]
               * (half * wg[None, None, :, None]) * pdf_t * wh[None, None, None, :])
    return float(model.density * model.perimeter * np.sum(weights * integrand))
