"""Object geometry: F(theta) closedness, perimeters, quadrature, sampling, and signed
distances against pymunk as an independent oracle."""

import math

import numpy as np
import pymunk
import pytest

from granratchet_md import rng
from granratchet_md.geometry import Body, sample_surface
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


def test_sampling_follows_F(body):
    table = body.surface_table
    state = rng.seed_state(11)
    n = 200_000
    samples = np.array([sample_surface(table, rng.uniform(state), rng.uniform(state)) for _ in range(n)])
    theta, alpha = samples[:, 0], samples[:, 1]
    assert np.array_equal(alpha, body.alpha(theta))
    # moments of sin/cos against the quadrature, within 4 standard errors
    for g in (np.sin, np.cos, lambda t: np.sin(t) ** 3):
        expect = body.integrate(lambda t, a: g(t))
        values = g(theta)
        assert abs(values.mean() - expect) < 4 * values.std() / math.sqrt(n)
    # each face atom is hit with probability L_i / C~
    for t, w in zip(body.face_theta, body.face_weight):
        hits = np.mean(theta == t)
        assert abs(hits - w) < 4 * math.sqrt(w * (1 - w) / n)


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
