"""Collision-time solver against pymunk's swept-circle query, and the collision rules."""

import math

import numpy as np
import pymunk
import pytest

from granratchet_md.edmd.collision import (contact_normal, disk_disk_time, object_impulse,
                                           object_time)
from granratchet_md.geometry import Body

N_TRAJ = 10_000
BODIES = {
    "triangle": Body(np.array([[-10 / (2 * math.sqrt(3)), -5.0], [10 / math.sqrt(3), 0.0],
                               [-10 / (2 * math.sqrt(3)), 5.0]]), 0.5, 1.0, 0.5),
    "piston": Body(np.array([[0.0, -4.0], [0.0, 4.0]]), 0.5, 1.0, 0.5),
    "irregular": Body(np.array([[-3.1, -2.0], [2.5, -3.3], [4.2, 0.7], [1.1, 3.9], [-2.6, 2.2]]),
                      0.85, 0.7, 0.3),
}


def pymunk_shape(body: Body):
    """Pymunk shape of the unrounded polygon at the origin (the query radius adds r_e).

    The piston is a 2-vertex ``Poly``: pymunk's ``Segment.segment_query`` misses the end caps
    for some rays that reach a cap before the segment's face line (checked by hand: ray from
    (0.067, 5.396) along (0.184, -1.690) against (0, +-4) enters the cap circle at t = 0.547,
    ``Segment`` reports the face at t = 2.357, a 2-vertex ``Poly`` reports 0.547).
    """
    pb = pymunk.Body(body_type=pymunk.Body.STATIC)
    shape = pymunk.Poly(pb, [tuple(v) for v in body.vertices], radius=0.0)
    shape.cache_bb()
    return shape


@pytest.mark.parametrize("name", list(BODIES))
def test_object_time_matches_pymunk(name):
    body = BODIES[name]
    shape = pymunk_shape(body)
    rng = np.random.default_rng(12345)
    xmin, xmax, ymin, ymax = body.contact_extent
    horizon = 40.0
    hits = 0
    n_done = 0
    while n_done < N_TRAJ:
        r = rng.uniform([xmin - 6, ymin - 6], [xmax + 6, ymax + 6])
        if body.signed_distance(r[None, :])[0] <= 1e-6:
            continue
        # half the trajectories aimed at a random point of the body, half random
        if n_done % 2 == 0:
            target = rng.uniform([xmin, ymin], [xmax, ymax])
            u = (target - r) / np.linalg.norm(target - r) * rng.uniform(0.2, 3.0)
        else:
            u = rng.normal(size=2)
        dt, nx, ny = object_time(r[0], r[1], u[0], u[1], body.vertices, body.normals,
                                 body.edge_lengths, body.r_e)
        end = r + u * horizon
        info = shape.segment_query(tuple(r), tuple(end), body.r_e)
        n_done += 1
        if info is None or info.shape is None:
            assert dt == math.inf or dt > horizon * (1 - 1e-12)
            continue
        hits += 1
        t_ref = info.alpha * horizon
        assert abs(dt - t_ref) <= 1e-9 * max(1.0, t_ref), (r, u, dt, t_ref)
        assert abs(nx - info.normal.x) <= 1e-9 and abs(ny - info.normal.y) <= 1e-9
        # the contact point lies on the contact surface and the normal matches the geometry
        p = r + u * dt
        assert abs(body.signed_distance(p[None, :])[0]) <= 1e-9
        cn = contact_normal(p[0], p[1], body.vertices)
        assert abs(cn[0] - nx) <= 1e-7 and abs(cn[1] - ny) <= 1e-7
    assert hits > N_TRAJ // 3


def test_object_marginal_overlap_collides_now_and_receding_never():
    body = BODIES["triangle"]
    # centre just inside the left face (normal -x), moving in: collide at once
    x_face = body.vertices[0, 0] - body.r_e
    dt, nx, ny = object_time(x_face + 1e-12, 0.0, 1.0, 0.0, body.vertices, body.normals,
                             body.edge_lengths, body.r_e)
    assert dt == 0.0 and nx == pytest.approx(-1.0)
    # same place moving away: no event (never in the past)
    dt, _, _ = object_time(x_face + 1e-12, 0.0, -1.0, 0.0, body.vertices, body.normals,
                           body.edge_lengths, body.r_e)
    assert dt == math.inf


def test_disk_disk_time():
    # head-on: gap 2 closing at speed 2 -> t = 1 (sigma = 1)
    assert disk_disk_time(3.0, 0.0, -2.0, 0.0, 1.0) == pytest.approx(1.0, rel=1e-15)
    assert disk_disk_time(3.0, 0.0, 2.0, 0.0, 1.0) == math.inf       # receding
    assert disk_disk_time(0.0, 3.0, -1.0, 0.0, 1.0) == math.inf      # miss
    assert disk_disk_time(1.0 - 1e-13, 0.0, -1.0, 0.0, 1.0) == 0.0   # overlap, approaching
    # random pairs: contact distance exactly sigma at the predicted time
    rng = np.random.default_rng(3)
    for _ in range(2000):
        dr = rng.uniform(-5, 5, 2)
        if dr @ dr <= 1.0:
            continue
        dv = rng.normal(size=2)
        t = disk_disk_time(dr[0], dr[1], dv[0], dv[1], 1.0)
        if t < math.inf:
            assert np.linalg.norm(dr + dv * t) == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("alpha", [1.0, 0.5, 0.0])
def test_object_rules_conserve_x_momentum_and_restitute(alpha):
    """Eq. "rules": x-momentum, tangential velocity, and -alpha on the normal relative velocity."""
    rng = np.random.default_rng(7)
    m, M = 1.0, 3.7
    eps2 = m / M
    for _ in range(200):
        th = rng.uniform(0, 2 * math.pi)
        n = np.array([math.sin(th), -math.cos(th)])
        v = rng.normal(size=2)
        V = rng.normal()
        u = v - np.array([V, 0.0])
        g = object_impulse(u[0], u[1], n[0], n[1], alpha, eps2)
        v2 = v - g * n
        V2 = V + eps2 * g * n[0]
        assert m * v2[0] + M * V2 == pytest.approx(m * v[0] + M * V, abs=1e-13)
        k_par = np.array([math.cos(th), math.sin(th)])
        assert v2 @ k_par == pytest.approx(v @ k_par, abs=1e-13)
        assert (np.array([V2, 0]) - v2) @ n == pytest.approx(-alpha * (np.array([V, 0]) - v) @ n, abs=1e-13)
        # paper's closed form of eq. "rules"
        s, c = math.sin(th), math.cos(th)
        w = (v[0] - V) * s - v[1] * c
        assert V2 == pytest.approx(V + (1 + alpha) * eps2 * s / (1 + eps2 * s * s) * w, abs=1e-13)
        assert v2[1] == pytest.approx(v[1] + (1 + alpha) * c / (1 + eps2 * s * s) * w, abs=1e-13)
