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
                                 body.edge_lengths, body.r_e, 1e-12)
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
                             body.edge_lengths, body.r_e, 1e-12)
    assert dt == 0.0 and nx == pytest.approx(-1.0)
    # same place moving away: no event (never in the past)
    dt, _, _ = object_time(x_face + 1e-12, 0.0, -1.0, 0.0, body.vertices, body.normals,
                           body.edge_lengths, body.r_e, 1e-12)
    assert dt == math.inf


def test_disk_disk_time():
    # head-on: gap 2 closing at speed 2 -> t = 1 (sigma = 1)
    assert disk_disk_time(3.0, 0.0, -2.0, 0.0, 1.0, 1e-12) == pytest.approx(1.0, rel=1e-15)
    assert disk_disk_time(3.0, 0.0, 2.0, 0.0, 1.0, 1e-12) == math.inf       # receding
    assert disk_disk_time(0.0, 3.0, -1.0, 0.0, 1.0, 1e-12) == math.inf      # miss
    assert disk_disk_time(1.0 - 1e-13, 0.0, -1.0, 0.0, 1.0, 1e-12) == 0.0   # overlap, approaching
    # random pairs: contact distance exactly sigma at the predicted time, reached before the
    # closest approach (the first contact); a predicted miss is checked independently: the
    # minimum distance of the straight-line paths over t >= 0 exceeds sigma
    rng = np.random.default_rng(3)
    hits = misses = 0
    for _ in range(2000):
        dr = rng.uniform(-5, 5, 2)
        if dr @ dr <= 1.0:
            continue
        dv = rng.normal(size=2)
        t = disk_disk_time(dr[0], dr[1], dv[0], dv[1], 1.0, 1e-12)
        t_closest = max(0.0, -float(dr @ dv) / float(dv @ dv))     # argmin over t >= 0 of |dr + dv t|
        d_min = np.linalg.norm(dr + dv * t_closest)
        if t < math.inf:
            hits += 1
            assert np.linalg.norm(dr + dv * t) == pytest.approx(1.0, abs=1e-12)
            assert 0.0 <= t <= t_closest and d_min < 1.0
        else:
            misses += 1
            assert d_min > 1.0 - 1e-12, (dr, dv, d_min)
            # and densely along the path: never closer than sigma
            ts = np.linspace(0.0, 2 * t_closest + 10.0, 2001)
            assert np.min(np.hypot(dr[0] + dv[0] * ts, dr[1] + dv[1] * ts)) > 1.0 - 1e-12
    assert hits > 150 and misses > 1000, (hits, misses)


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


def _head_on_pair(tc, alpha=0.5, box=20.0):
    """Two disks on a line in a periodic box: disk 0 at x = 5 moving at +1 hits disk 1 at rest at
    x = 7 (t = 1); disk 1, now faster, wraps round the box and hits disk 0 again from behind
    (relative speed alpha, gap box - 2 sigma: t = 1 + (box - 2) / alpha)."""
    from granratchet_md.edmd import Stepper
    from granratchet_md.edmd import layout as L
    from granratchet_md.edmd.kernel import initialise
    from granratchet_md.spec import load_spec

    spec = load_spec({"gas": {"n_disks": 2, "box": [box, box], "restitution": alpha},
                      "bath": {"relaxation_time": "inf"}, "edmd": {"tc": tc, "cell_size": 2.0},
                      "run": {"duration": 100.0, "equilibration": 0.0, "sample_interval": 1.0}})
    stepper = Stepper(spec, 1)
    P = stepper.state.P
    P[:, :] = 0.0
    P[0, [L.X, L.Y, L.VX, L.VY]] = 5.0, 10.0, 1.0, 0.0
    P[1, [L.X, L.Y, L.VX, L.VY]] = 7.0, 10.0, 0.0, 0.0
    stepper.state.R[:, L.TLAST] = -np.inf
    initialise(stepper.state, 0.0)
    return stepper


def _kinetic(stepper):
    v = stepper.velocities()
    return 0.5 * float(np.sum(v * v))


@pytest.mark.parametrize("tc, second_elastic", [(50.0, True), (20.0, False)])
def test_tc_guard_makes_a_close_second_collision_elastic(tc, second_elastic):
    """TC guard (Luding & McNamara): a collision within t_c of a disk's previous one is elastic.

    The pair collides at t = 1 (inelastic: no earlier collision) and again at t = 37, 36 after
    the first: with t_c = 50 the second conserves kinetic energy (the velocities are exchanged),
    with t_c = 20 it loses (1 - alpha^2) m g^2 / 4 like the first."""
    alpha = 0.5
    stepper = _head_on_pair(tc, alpha)
    e0 = _kinetic(stepper)
    stepper.advance(2.0)                                   # after the first collision
    assert stepper.counters()["collisions"] == 1
    v = stepper.velocities()[:, 0]
    assert v == pytest.approx([(1 - alpha) / 2, (1 + alpha) / 2], abs=1e-14)
    e1 = _kinetic(stepper)
    assert e0 - e1 == pytest.approx((1 - alpha ** 2) / 4 * 1.0 ** 2, rel=1e-12)   # (1 - a^2) m g^2 / 4, g = 1
    t2 = 1.0 + (20.0 - 2.0) / alpha
    stepper.advance(t2 - 0.5)
    assert stepper.counters()["collisions"] == 1
    stepper.advance(t2 + 0.5)
    c = stepper.counters()
    assert c["collisions"] == 2
    e2 = _kinetic(stepper)
    v = stepper.velocities()[:, 0]
    if second_elastic:
        assert c["tc_activations"] == 1
        assert abs(e2 - e1) <= 1e-14 * e1                  # kinetic energy conserved
        assert v == pytest.approx([(1 + alpha) / 2, (1 - alpha) / 2], abs=1e-14)   # exchanged
    else:
        assert c["tc_activations"] == 0
        g = alpha                                          # relative speed before the second
        assert e1 - e2 == pytest.approx((1 - alpha ** 2) / 4 * g ** 2, rel=1e-12)
        assert v[0] - v[1] == pytest.approx(alpha * g, abs=1e-14)
    assert sum(v) == pytest.approx(1.0, abs=1e-14)          # momentum
    assert stepper.energy_ledger()["disk_collisions"] == pytest.approx(e2 - e0, abs=1e-13)
