"""Object geometry: F(theta) closedness, perimeters, quadrature, the DSMC impact flux and its
sampling, and signed distances and widths against pymunk as an independent oracle."""

import math

import numpy as np
import pymunk
import pytest

from granratchet_md import rng
from granratchet_md.geometry import Body, impact_flux, sample_impact
from granratchet_md.spec import Spec

from .conftest import small_dict

IRREGULAR = [[0.0, 0.0], [4.0, -1.0], [6.5, 1.5], [5.0, 4.0], [1.0, 3.5]]


def make_body(shape, vertex_radius=0.0, diameter=1.0, alpha=(1.0, 0.5), **keys):
    over = {"object.shape": shape, "object.vertex_radius": vertex_radius, "gas.diameter": diameter,
            "object.restitution_left": alpha[0], "object.restitution_right": alpha[1]}
    if shape == "polygon":
        over.update({"object.side": None, "object.vertices": IRREGULAR})
    for k, v in keys.items():
        over[f"object.{k}"] = v
    return Body.from_spec(Spec.from_dict(small_dict(**over)))


BODIES = {
    "triangle": lambda: make_body("triangle"),
    "rounded-triangle": lambda: make_body("triangle", vertex_radius=0.3),
    "isosceles": lambda: make_body("isosceles", apex_angle=30.0),
    "piston": lambda: make_body("piston"),
    "rounded-piston": lambda: make_body("piston", vertex_radius=0.2, diameter=0.8),
    "irregular": lambda: make_body("polygon", vertex_radius=0.25, alpha=(0.7, 0.2)),
}


@pytest.fixture(params=list(BODIES))
def body(request):
    return BODIES[request.param]()


def test_F_is_a_closed_probability_measure(body):
    theta, w, _ = body.quadrature(32)
    assert w.sum() == pytest.approx(1.0, abs=1e-14)
    normal = np.column_stack([np.sin(theta), -np.cos(theta)])
    assert np.abs(w @ normal).max() < 1e-14  # integral of F times the outward normal vanishes


def test_face_angles_match_the_normals(body):
    n = np.column_stack([np.sin(body.face_theta), -np.cos(body.face_theta)])
    assert np.allclose(n, body.normals, atol=1e-14)
    assert np.allclose(np.hypot(*body.normals.T), 1.0)


def test_perimeters_against_closed_forms():
    L, r_e = 5.0, 0.5
    assert make_body("triangle").perimeter == pytest.approx(3 * L + 2 * math.pi * r_e)  # paper: 3L + pi(sigma+sigma_v)
    assert make_body("triangle", vertex_radius=0.3).perimeter == pytest.approx(3 * L + math.pi * (1.0 + 0.6))
    assert make_body("piston").perimeter == pytest.approx(2 * L + 2 * math.pi * r_e)
    base, half_apex = L, math.radians(15.0)
    leg = 0.5 * base / math.sin(half_apex)
    assert make_body("isosceles", apex_angle=30.0).perimeter == pytest.approx(base + 2 * leg + 2 * math.pi * r_e)
    p = np.array(IRREGULAR + [IRREGULAR[0]])
    assert make_body("polygon", vertex_radius=0.25).perimeter == pytest.approx(
        np.hypot(*np.diff(p, axis=0).T).sum() + 2 * math.pi * 0.75)


def test_triangle_faces_are_real_faces_not_lumped():
    b = make_body("triangle")
    assert sorted(np.round(np.degrees(b.face_theta), 9)) == [30.0, 150.0, 270.0]
    assert np.allclose(b.face_weight, 5.0 / b.perimeter)
    assert b.alpha(np.radians([30.0, 150.0, 270.0])).tolist() == [0.5, 0.5, 1.0]
    assert b.arc_density == pytest.approx(0.5 / b.perimeter)


def test_quadrature_is_exact_for_smooth_integrands_and_splits_alpha(body):
    # int F(theta) (1 + alpha) sin^2(theta) dtheta, computed piece by piece in closed form
    exact = np.sum(body.face_weight * (1 + body.face_alpha) * np.sin(body.face_theta) ** 2)
    # arcs: density r_e/C~, alpha_2 on [0, pi], alpha_1 on [pi, 2 pi]; int sin^2 = pi/2 on each half
    exact += body.arc_density * math.pi / 2 * ((1 + body.alpha_right) + (1 + body.alpha_left))
    assert body.integrate(lambda t, a: (1 + a) * np.sin(t) ** 2, n=16) == pytest.approx(exact, rel=1e-13)


DIRECTIONS = np.linspace(0.0, 2.0 * math.pi, 37)[:-1] + 0.1   # relative velocities w, |w| = 1.7


def _flux_by_quadrature(body, wx, wy):
    """C~ int F(theta) max(0, -w.k_perp) dtheta by the body's quadrature (eq. "trate")."""
    return body.perimeter * body.integrate(lambda t, a: np.maximum(0.0, -(wx * np.sin(t) - wy * np.cos(t))),
                                           n=512)


def test_impact_flux_is_the_integral_over_F(body):
    table, width = body.impact_table, body.impact_width
    for phi in DIRECTIONS:
        wx, wy = 1.7 * math.cos(phi), 1.7 * math.sin(phi)
        assert impact_flux(table, wx, wy) * width == pytest.approx(_flux_by_quadrature(body, wx, wy), rel=1e-6)


def test_impact_width_bounds_the_flux_and_is_reached(body):
    table = body.impact_table
    phis = np.linspace(0.0, 2.0 * math.pi, 20001)
    ratio = np.array([impact_flux(table, math.cos(p), math.sin(p)) for p in phis])
    assert ratio.max() <= 1.0 + 1e-12
    assert ratio.max() > 1.0 - 1e-6


def test_impact_width_seen_by_pymunk(body):
    """Phi(w) / |w| is the width of the contact surface across w: pymunk's bounding box of the
    body turned so that w points along -y."""
    for phi in DIRECTIONS[:9]:
        shape = _pymunk_shape(body)
        shape.body.angle = -phi - math.pi / 2     # w = (cos phi, sin phi) turned onto (0, -1)
        shape.cache_bb()
        bb = shape.bb
        ours = impact_flux(body.impact_table, math.cos(phi), math.sin(phi)) * body.impact_width
        assert ours == pytest.approx(bb.right - bb.left, abs=1e-9)


def test_sample_impact_follows_F_times_the_approach(body):
    table = body.impact_table
    state = rng.seed_state(11)
    n = 100_000
    wx, wy = 1.7 * math.cos(2.0), 1.7 * math.sin(2.0)
    flux = impact_flux(table, wx, wy)
    samples = np.array([sample_impact(table, wx, wy, flux, rng.uniform(state), rng.uniform(state))
                        for _ in range(n)])
    nx, ny, alpha = samples.T
    assert np.all(-(wx * nx + wy * ny) >= -1e-12)                 # only approaching elements
    assert np.allclose(np.hypot(nx, ny), 1.0, atol=1e-12)
    assert np.array_equal(alpha, np.where(nx >= -1e-12, body.alpha_right, body.alpha_left))
    total = _flux_by_quadrature(body, wx, wy)
    # moments of the normal against the quadrature, within 4 standard errors
    for g in (lambda x, y: x, lambda x, y: y, lambda x, y: x ** 3):
        expect = body.perimeter * body.integrate(
            lambda t, a: g(np.sin(t), -np.cos(t)) * np.maximum(0.0, -(wx * np.sin(t) - wy * np.cos(t))),
            n=512) / total
        values = g(nx, ny)
        assert abs(values.mean() - expect) < 4 * values.std() / math.sqrt(n)
    # each face is hit with probability L_i max(0, -w.n_i) / Phi(w)
    for (fx, fy), length in zip(body.normals, body.edge_lengths):
        p = length * max(0.0, -(wx * fx + wy * fy)) / total
        hits = np.mean((nx == fx) & (ny == fy))
        assert abs(hits - p) < 4 * math.sqrt(p * (1 - p) / n) + 1e-12


def _pymunk_shape(body):
    b = pymunk.Body(body_type=pymunk.Body.STATIC)
    verts = [tuple(v) for v in body.vertices]
    if body.n_vertices == 2:
        shape = pymunk.Segment(b, verts[0], verts[1], body.r_e)
    else:
        shape = pymunk.Poly(b, verts, radius=body.r_e)
    shape.cache_bb()
    return shape


def test_signed_distance_agrees_with_pymunk(body):
    shape = _pymunk_shape(body)
    xmin, xmax, ymin, ymax = body.contact_extent
    pts = np.random.default_rng(5).uniform([xmin - 3, ymin - 3], [xmax + 3, ymax + 3], size=(4000, 2))
    ours = body.signed_distance(pts)
    theirs = np.array([shape.point_query(tuple(p)).distance for p in pts])
    assert np.max(np.abs(ours - theirs)) < 1e-9
    assert (ours < 0).any() and (ours > 0).any()


def test_contact_extent_and_excluded_area():
    b = make_body("piston")  # segment of length 5 with r_e = 0.5
    assert b.contact_extent == pytest.approx((-0.5, 0.5, -3.0, 3.0))
    assert b.excluded_area == pytest.approx(2 * 5 * 0.5 + math.pi * 0.25)
    t = make_body("triangle")
    assert t.excluded_area == pytest.approx(math.sqrt(3) / 4 * 25 + 15 * 0.5 + math.pi * 0.25)
    # Monte Carlo check of the excluded area with the signed distance
    xmin, xmax, ymin, ymax = t.contact_extent
    pts = np.random.default_rng(1).uniform([xmin, ymin], [xmax, ymax], size=(200_000, 2))
    frac = np.mean(t.signed_distance(pts) < 0)
    box = (xmax - xmin) * (ymax - ymin)
    assert abs(frac * box - t.excluded_area) < 4 * box * math.sqrt(frac * (1 - frac) / len(pts))
