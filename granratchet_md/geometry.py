"""The object's body: the one place every engine gets the geometry from.

A convex polygon (a segment for the flat piston) with vertices rounded by ``sigma_v / 2``,
seen by disk centres of diameter ``sigma`` as the Minkowski sum with a disk: the *contact
surface* made of the edges offset by ``r_e = (sigma + sigma_v) / 2`` along their outward normals
and arcs of radius ``r_e`` around the vertices.

Conventions (paper, section 2): a surface element has tangent ``k_par = (cos th, sin th)`` and
outward normal ``k_perp = n = (sin th, -cos th)``, so ``th = atan2(n_x, -n_y) mod 2 pi``;
``alpha(th) = alpha_2`` (``restitution_right``) where ``sin th >= 0`` (``n_x >= 0``) and
``alpha_1`` (``restitution_left``) elsewhere.

The shape function F(theta) (paper eq. "surf", generalised) is the probability measure with
``C~ F(theta) dtheta`` = length of contact surface whose tangent angle lies in
``[theta, theta + dtheta]``: an atom of weight ``L_i / C~`` at each flat face and the uniform
density ``r_e / C~`` contributed by the vertex arcs, which for a convex body cover every
direction exactly once. ``C~ = sum_i L_i + 2 pi r_e``. The printed eq. "surf" lumps the two
right faces of the triangle into ``2 delta(theta - pi/6)``; here they are atoms at ``pi/6`` and
``5 pi/6``.

Vertices are stored counter-clockwise relative to the object's reference point: the polygon's
area centroid (the midpoint for a segment).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

TWO_PI = 2.0 * math.pi
#: |n_x| below this counts as n_x = 0 (horizontal face): it takes ``alpha_2`` like the paper's
#: closed interval 0 <= theta <= pi.
FLAT_TOLERANCE = 1e-12


def polygon_vertices(shape: str, *, side: float | None = None, apex_angle: float | None = None,
                     vertices=None) -> np.ndarray:
    """Raw polygon (not rounded, not yet centred) for a shape name, as an (n, 2) array.

    ``triangle``: equilateral of side ``side`` with a vertical face on the left and the apex
    pointing +x (paper Fig. 1). ``isosceles``: vertical base of length ``side`` on the left,
    apex angle ``apex_angle`` degrees (= 2 theta_0 of eq. "isosc") pointing +x. ``piston``: a
    vertical segment of length ``side`` (faces with normals -x and +x). ``polygon``: the given
    vertices.
    """
    if shape == "triangle":
        half = 0.5 * side
        a = side / (2.0 * math.sqrt(3.0))
        return np.array([[-a, -half], [2.0 * a, 0.0], [-a, half]])
    if shape == "isosceles":
        half = 0.5 * side
        theta0 = 0.5 * math.radians(apex_angle)
        height = half / math.tan(theta0)
        return np.array([[0.0, -half], [height, 0.0], [0.0, half]])
    if shape == "piston":
        return np.array([[0.0, -0.5 * side], [0.0, 0.5 * side]])
    if shape == "polygon":
        return np.asarray(vertices, dtype=float).reshape(-1, 2)
    raise ValueError(f"unknown shape {shape!r}")


class BodyError(ValueError):
    """An outline that no rigid convex body has (the message says why)."""


def _cross(o, a, b) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def _segments_meet(a, b, c, d, eps: float) -> bool:
    """Whether the closed segments ab and cd share a point (``eps``: tolerance on the areas)."""
    o1, o2, o3, o4 = _cross(a, b, c), _cross(a, b, d), _cross(c, d, a), _cross(c, d, b)
    if ((o1 > eps and o2 < -eps) or (o1 < -eps and o2 > eps)) and \
            ((o3 > eps and o4 < -eps) or (o3 < -eps and o4 > eps)):
        return True
    for p, q, r, o in ((a, b, c, o1), (a, b, d, o2), (c, d, a, o3), (c, d, b, o4)):
        if abs(o) <= eps and min(p[0], q[0]) - 1e-12 <= r[0] <= max(p[0], q[0]) + 1e-12 \
                and min(p[1], q[1]) - 1e-12 <= r[1] <= max(p[1], q[1]) + 1e-12:
            return True
    return False


def outline(points, *, tol: float = 1e-12) -> np.ndarray:
    """The outline of a body as CCW vertices: a segment (two distinct points) or a simple convex
    polygon of positive area, given in either orientation.

    Vertices lying on a straight edge are dropped. Raises :class:`BodyError` naming the defect:
    fewer than two points, two vertices that coincide, all vertices on one line (zero area),
    edges that cross (a self-intersecting outline, e.g. a bow-tie), or a reflex vertex.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    n = len(pts)
    if n < 2:
        raise BodyError("needs at least 2 vertices (a segment) or 3 (a polygon)")
    scale = max(float(np.max(np.abs(pts))), 1.0)
    for i in range(n):
        for j in range(i + 1, n):
            if math.hypot(*(pts[i] - pts[j])) <= tol * scale:
                raise BodyError(f"vertices {i} and {j} coincide at {tuple(pts[i].tolist())}")
    if n == 2:
        return pts
    eps = tol * scale * scale
    far = pts[int(np.argmax(np.hypot(*(pts - pts[0]).T)))]
    if all(abs(_cross(pts[0], far, p)) <= eps for p in pts):
        raise BodyError("the vertices lie on one line: the polygon has zero area "
                        "(a flat body is shape = \"piston\")")
    for i in range(n):
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue   # adjacent through the closing edge
            if _segments_meet(pts[i], pts[(i + 1) % n], pts[j], pts[(j + 1) % n], eps):
                raise BodyError(f"edges {i}-{(i + 1) % n} and {j}-{(j + 1) % n} cross: "
                                "the outline intersects itself")
    x, y = pts[:, 0], pts[:, 1]
    area2 = float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))   # != 0: simple, not flat
    if area2 < 0:
        pts = pts[::-1]
    turn = np.array([_cross(pts[i - 1], pts[i], pts[(i + 1) % n]) for i in range(n)])
    back = np.array([np.dot(pts[i] - pts[i - 1], pts[(i + 1) % n] - pts[i]) for i in range(n)])
    lengths = np.hypot(*(pts - np.roll(pts, 1, axis=0)).T) * np.hypot(*(np.roll(pts, -1, axis=0) - pts).T)
    flat = np.abs(turn) <= tol * lengths
    for i in range(n):
        if turn[i] < -tol * lengths[i] or (flat[i] and back[i] < 0.0):
            k = i if area2 > 0 else n - 1 - i
            raise BodyError(f"not convex at vertex {k} {tuple(np.asarray(points, float).reshape(-1, 2)[k].tolist())}")
    return pts[~flat]


def _centroid(vertices: np.ndarray) -> np.ndarray:
    if len(vertices) == 2:
        return vertices.mean(axis=0)
    x, y = vertices[:, 0], vertices[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    c = x * yn - xn * y
    area = 0.5 * np.sum(c)
    return np.array([np.sum((x + xn) * c), np.sum((y + yn) * c)]) / (6.0 * area)


@dataclass(frozen=True, eq=False)
class Body:
    """A rounded convex body as seen by disk centres (all lengths in units of sigma).

    Attributes are plain numpy arrays so numba kernels can take them directly.
    """

    vertices: np.ndarray          #: (n, 2) CCW polygon vertices, relative to the reference point
    r_e: float                    #: contact radius (sigma + sigma_v) / 2
    alpha_left: float             #: alpha_1, restitution where n_x < 0
    alpha_right: float            #: alpha_2, restitution where n_x >= 0
    normals: np.ndarray = field(init=False)       #: (n, 2) outward normal of edge i -> i+1
    edge_lengths: np.ndarray = field(init=False)  #: (n,) L_i
    face_theta: np.ndarray = field(init=False)    #: (n,) theta of each flat face
    face_weight: np.ndarray = field(init=False)   #: (n,) atom weight L_i / C~ of F(theta)
    face_alpha: np.ndarray = field(init=False)    #: (n,) restitution of each face
    arc_start: np.ndarray = field(init=False)     #: (n,) theta where the arc of vertex i starts
    arc_span: np.ndarray = field(init=False)      #: (n,) angle swept by the arc of vertex i
    perimeter: float = field(init=False)          #: C~, length of the contact surface

    def __post_init__(self):
        v = np.ascontiguousarray(self.vertices, dtype=float)
        d = np.roll(v, -1, axis=0) - v
        lengths = np.hypot(d[:, 0], d[:, 1])
        normals = np.column_stack([d[:, 1], -d[:, 0]]) / lengths[:, None]
        theta = np.mod(np.arctan2(normals[:, 0], -normals[:, 1]), TWO_PI)
        perimeter = float(lengths.sum() + TWO_PI * self.r_e)
        arc_start = np.roll(theta, 1)  # arc at vertex i: from the normal of edge i-1 to edge i
        arc_span = np.mod(theta - arc_start, TWO_PI)
        if len(v) == 2:
            arc_span[:] = math.pi
        face_alpha = np.where(normals[:, 0] >= -FLAT_TOLERANCE, self.alpha_right, self.alpha_left)
        for name, value in [("vertices", v), ("normals", normals), ("edge_lengths", lengths),
                            ("face_theta", theta), ("face_weight", lengths / perimeter),
                            ("face_alpha", face_alpha), ("arc_start", arc_start),
                            ("arc_span", arc_span), ("perimeter", perimeter)]:
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
            object.__setattr__(self, name, value)

    # ----------------------------------------------------------------- construction
    @classmethod
    def from_object(cls, obj, disk_diameter: float) -> "Body":
        """Body of an ``ObjectSpec`` (see ``granratchet_md.spec``) for disks of ``disk_diameter``.

        Raises :class:`BodyError` for an outline no body has (:func:`outline`)."""
        raw = polygon_vertices(obj.shape, side=obj.side, apex_angle=obj.apex_angle,
                               vertices=obj.vertices)
        verts = outline(raw)
        verts = verts - _centroid(verts)
        return cls(verts, 0.5 * disk_diameter + obj.vertex_radius,
                   float(obj.restitution_left), float(obj.restitution_right))

    @classmethod
    def from_spec(cls, spec) -> "Body | None":
        """Body of ``spec.object`` (None for a gas-only spec)."""
        if spec.object is None:
            return None
        return cls.from_object(spec.object, spec.gas.diameter)

    # ----------------------------------------------------------------- shape function F
    @property
    def n_vertices(self) -> int:
        """Number of polygon vertices (2 for a piston)."""
        return len(self.vertices)

    @property
    def arc_density(self) -> float:
        """Uniform density r_e / C~ of F(theta) from the vertex arcs (1/rad)."""
        return self.r_e / self.perimeter

    @property
    def polygon_area(self) -> float:
        """Area of the (unrounded) polygon, 0 for a segment."""
        x, y = self.vertices[:, 0], self.vertices[:, 1]
        return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))

    @property
    def excluded_area(self) -> float:
        """Area that disk centres cannot enter (Steiner: A_poly + P_poly r_e + pi r_e^2)."""
        # a segment has area 0 and its two faces make its perimeter 2 L
        return self.polygon_area + float(self.edge_lengths.sum()) * self.r_e + math.pi * self.r_e ** 2

    @property
    def contact_extent(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) of the contact surface in the object frame."""
        lo = self.vertices.min(axis=0) - self.r_e
        hi = self.vertices.max(axis=0) + self.r_e
        return float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])

    def alpha(self, theta):
        """Restitution alpha(theta) of the surface element with tangent angle theta."""
        s = np.sin(np.asarray(theta, dtype=float))
        return np.where(s >= -FLAT_TOLERANCE, self.alpha_right, self.alpha_left)

    def quadrature(self, n: int = 64) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Nodes and weights for integrals against F: ``sum(w * g(theta)) = int F g dtheta``.

        Atoms (flat faces) are exact; each vertex arc is split where alpha jumps (theta = k pi)
        and integrated by ``n``-point Gauss-Legendre on every piece. Returns
        ``(theta, weight, alpha)``; ``weight.sum() == 1``.
        """
        x, w = np.polynomial.legendre.leggauss(n)
        thetas, weights, alphas = [self.face_theta], [self.face_weight], [self.face_alpha]
        for start, span in zip(self.arc_start, self.arc_span):
            if span <= 0.0:
                continue
            cuts = [start]
            k = math.floor(start / math.pi) + 1
            while k * math.pi < start + span:
                cuts.append(k * math.pi)
                k += 1
            cuts.append(start + span)
            for a, b in zip(cuts[:-1], cuts[1:]):
                if b - a <= 0.0:
                    continue
                nodes = 0.5 * (b - a) * x + 0.5 * (a + b)
                thetas.append(np.mod(nodes, TWO_PI))
                weights.append(0.5 * (b - a) * w * self.arc_density)
                alphas.append(np.full(n, self.alpha(0.5 * (a + b)).item()))
        return np.concatenate(thetas), np.concatenate(weights), np.concatenate(alphas)

    def integrate(self, g, n: int = 64) -> float:
        """``int_0^{2 pi} F(theta) g(theta, alpha(theta)) dtheta`` for a vectorised ``g``."""
        theta, weight, alpha = self.quadrature(n)
        return float(np.sum(weight * g(theta, alpha)))

    # ----------------------------------------------------------------- distances
    def signed_distance(self, points) -> np.ndarray:
        """Signed distance (units of sigma) from disk centres to the contact surface.

        ``points``: (k, 2) positions in the object frame. Negative inside (overlap).
        """
        p = np.atleast_2d(np.asarray(points, dtype=float))
        a = self.vertices[None, :, :]
        d = (np.roll(self.vertices, -1, axis=0) - self.vertices)[None, :, :]
        rel = p[:, None, :] - a
        t = np.clip(np.sum(rel * d, axis=2) / np.sum(d * d, axis=2), 0.0, 1.0)
        nearest = rel - t[:, :, None] * d
        dist = np.min(np.hypot(nearest[:, :, 0], nearest[:, :, 1]), axis=1)
        if self.n_vertices > 2:
            inside = np.all(np.sum(rel * self.normals[None, :, :], axis=2) <= 0.0, axis=1)
            dist = np.where(inside, -dist, dist)
        return dist - self.r_e

    # ----------------------------------------------------------------- impacts (DSMC)
    @property
    def impact_width(self) -> float:
        """The largest width of the contact surface (units of sigma): the polygon's diameter
        (its largest vertex distance) plus ``2 r_e``. A disk with relative velocity w meets the
        surface at the rate (per unit density) ``Phi(w) = |w| width(w)``, the width seen across
        w, so ``Phi(w) <= |w| impact_width``: the DSMC object majorant."""
        d = self.vertices[:, None, :] - self.vertices[None, :, :]
        return float(np.max(np.hypot(d[..., 0], d[..., 1])) + 2.0 * self.r_e)

    @property
    def impact_table(self) -> np.ndarray:
        """Flat float64 table for :func:`impact_flux` and :func:`sample_impact`.

        Layout: ``[n, 2 r_e / W, alpha_left, alpha_right, nx[n], ny[n], L[n] / W, alpha[n]]``
        with ``W`` = :attr:`impact_width`, so fluxes come out in units of speed.
        """
        w = self.impact_width
        return np.concatenate([[self.n_vertices, 2.0 * self.r_e / w, self.alpha_left, self.alpha_right],
                               self.normals[:, 0], self.normals[:, 1], self.edge_lengths / w,
                               self.face_alpha])


@njit(cache=True, _nrt=False, inline="always")
def impact_flux(table, wx, wy):
    """``Phi(w) / W`` (units of speed): the rate at which a disk with velocity ``w = v - V x``
    relative to the body meets its contact surface, per unit density and per unit of the
    largest width ``W`` (:attr:`Body.impact_width`); ``C~ int F(theta) max(0, -w.k_perp) dtheta``
    (eq. "trate") = ``sum_i L_i max(0, -w.n_i) + 2 r_e |w|`` (the arcs cover every direction
    once), at most ``|w|``. ``table`` is :attr:`Body.impact_table`."""
    n = int(table[0])
    flux = table[1] * math.sqrt(wx * wx + wy * wy)
    for i in range(n):
        flux += table[4 + 2 * n + i] * max(-(wx * table[4 + i] + wy * table[4 + n + i]), 0.0)   # no branch
    return flux


@njit(cache=True, _nrt=False)
def sample_impact(table, wx, wy, flux, u1, u2):
    """The contact normal of a disk with relative velocity w that meets the surface, drawn with
    density ``F(theta) max(0, -w.k_perp)`` (eq. "trate") from two uniforms in [0, 1); ``flux``
    is :func:`impact_flux` of w. On an arc the normal is ``-w / |w|`` turned by phi with
    ``sin(phi)`` uniform in [-1, 1] (density cos phi). Call it only for ``flux > 0``.
    Returns ``(n_x, n_y, alpha)``."""
    n = int(table[0])
    s = math.sqrt(wx * wx + wy * wy)
    pick = u1 * flux - table[1] * s
    if pick < 0.0:
        sin_p = 2.0 * u2 - 1.0
        cos_p = math.sqrt(1.0 - sin_p * sin_p)
        ax, ay = -wx / s, -wy / s
        nx, ny = cos_p * ax - sin_p * ay, sin_p * ax + cos_p * ay
        return nx, ny, table[3] if nx >= -FLAT_TOLERANCE else table[2]
    chosen = 0          # the faces whose flux, summed in order, stays <= pick: the face after them
    last = 0            # the last face the disk approaches (pick beyond the sum by round-off)
    cum = 0.0
    for i in range(n):  # without a branch on the random data: the choice is a count
        approach = -(wx * table[4 + i] + wy * table[4 + n + i])
        cum += table[4 + 2 * n + i] * max(approach, 0.0)
        chosen += cum <= pick
        last = i if approach > 0.0 else last
    face = min(chosen, last)
    return table[4 + face], table[4 + n + face], table[4 + 3 * n + face]
