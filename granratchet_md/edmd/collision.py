"""Collision times and collision rules: disk-disk and disk-object (the contact surface).

All functions are ``@njit`` kernels on scalars and the plain arrays of
:class:`granratchet_md.geometry.Body` (``vertices``, ``normals``, ``edge_lengths``, ``r_e``).

Contact surface (what a disk centre sees): the polygon's edges offset by ``r_e`` along their
outward normals, joined by arcs of radius ``r_e`` around the vertices. It is the Minkowski sum
of the polygon with a disk of radius ``r_e``, i.e. the union of the offset-edge strips and the
full vertex circles, so the first contact of a ray from outside is the earliest of (a) the
crossings of the offset edge lines inside their segments (linear) and (b) the entries into
the vertex circles (quadratic); no angular range check is needed.

Round-off policy: only approaching contacts are predicted; quadratics use the
cancellation-free root ``c / (-b + sqrt(b^2 - a c))``; a pair that round-off left marginally
overlapping while approaching collides at once (time 0); a returned time is never negative.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from granratchet_md.geometry import FLAT_TOLERANCE

INF = np.inf
#: relative depth (units of r_e) below an offset edge that still counts as marginal contact
MARGINAL = 1e-9


@njit(cache=True, _nrt=False)
def disk_disk_time(dx, dy, dvx, dvy, sigma2):
    """Time until two disks touch (inf if never), from relative position and velocity.

    ``dx, dy`` = r_j - r_i, ``dvx, dvy`` = v_j - v_i, ``sigma2`` = sigma^2. Approaching pairs
    only (b = dr.dv < 0); overlapping approaching pairs return 0.
    """
    b = dx * dvx + dy * dvy
    if b >= 0.0:
        return INF
    c = dx * dx + dy * dy - sigma2
    if c <= 0.0:
        return 0.0
    a = dvx * dvx + dvy * dvy
    det = b * b - a * c
    if det < 0.0:
        return INF
    return c / (-b + math.sqrt(det))


@njit(cache=True, _nrt=False)
def object_time(rx, ry, ux, uy, vertices, normals, lengths, r_e):
    """First contact of a disk centre with the contact surface, in the object frame.

    ``(rx, ry)``: disk centre relative to the object's reference point; ``(ux, uy)``: disk
    velocity relative to the object (v - V e_x). Returns ``(dt, n_x, n_y)``: the time to
    contact (inf if none; 0 for an approaching disk found marginally overlapping) and the
    outward unit normal of the surface at the contact point.
    """
    best = INF
    bnx = 0.0
    bny = 0.0
    nv = vertices.shape[0]
    tol = MARGINAL * r_e
    r2 = r_e * r_e
    for i in range(nv):
        ax = vertices[i, 0]
        ay = vertices[i, 1]
        # offset edge i (vertex i -> i+1): linear in time
        nx = normals[i, 0]
        ny = normals[i, 1]
        un = ux * nx + uy * ny
        if un < 0.0:
            d = (rx - ax) * nx + (ry - ay) * ny - r_e
            if d >= -tol:
                dt = d / (-un) if d > 0.0 else 0.0
                if dt < best:
                    # position along the edge at contact: tangent = (-ny, nx) (CCW direction)
                    s = (rx + ux * dt - ax) * (-ny) + (ry + uy * dt - ay) * nx
                    if 0.0 <= s <= lengths[i]:
                        best = dt
                        bnx = nx
                        bny = ny
        # vertex circle i: quadratic
        qx = rx - ax
        qy = ry - ay
        b = qx * ux + qy * uy
        if b < 0.0:
            c = qx * qx + qy * qy - r2
            if c <= 0.0:
                dt = 0.0
            else:
                a = ux * ux + uy * uy
                det = b * b - a * c
                if det < 0.0:
                    continue
                dt = c / (-b + math.sqrt(det))
            if dt < best:
                px = qx + ux * dt
                py = qy + uy * dt
                norm = math.sqrt(px * px + py * py)
                best = dt
                bnx = px / norm
                bny = py / norm
    return best, bnx, bny


@njit(cache=True, _nrt=False)
def contact_normal(rx, ry, vertices):
    """Outward unit normal of the contact surface nearest to a disk centre ``(rx, ry)``.

    The direction from the nearest point of the (unrounded) polygon to the centre; used at a
    disk-object collision, where the centre lies on the contact surface.
    """
    nv = vertices.shape[0]
    best = INF
    bx = 0.0
    by = 0.0
    for i in range(nv):
        ax = vertices[i, 0]
        ay = vertices[i, 1]
        j = i + 1 if i + 1 < nv else 0
        ex = vertices[j, 0] - ax
        ey = vertices[j, 1] - ay
        qx = rx - ax
        qy = ry - ay
        s = (qx * ex + qy * ey) / (ex * ex + ey * ey)
        s = min(max(s, 0.0), 1.0)
        px = qx - s * ex
        py = qy - s * ey
        d2 = px * px + py * py
        if d2 < best:
            best = d2
            bx = px
            by = py
    norm = math.sqrt(best)
    return bx / norm, by / norm


@njit(cache=True, _nrt=False)
def surface_alpha(nx, alpha_left, alpha_right):
    """alpha(theta) from the outward normal: alpha_2 where n_x >= 0 (sin theta >= 0), else alpha_1."""
    return alpha_right if nx >= -FLAT_TOLERANCE else alpha_left


@njit(cache=True, _nrt=False)
def object_impulse(ux, uy, nx, ny, alpha, eps2):
    """Eq. "rules": scalar ``g`` with v -> v - g n and V -> V + eps^2 g n_x.

    ``(ux, uy)`` = v' - V' e_x, ``n`` the outward normal (= k_perp = (sin th, -cos th)),
    ``eps2`` = m/M. ``g = (1 + alpha) (u.n) / (1 + eps^2 n_x^2)``; negative when approaching.
    """
    return (1.0 + alpha) * (ux * nx + uy * ny) / (1.0 + eps2 * nx * nx)
