"""The contact layer (EDMD, ``[edmd] contact_layer``): which disks it holds, against pymunk's
nearest points as an independent oracle, and its state in an elastic equilibrium against the
contact theorem (density), the faces' collision rate (density) and equipartition (temperature,
normal velocity)."""

import math

import numpy as np
import pymunk
import pytest

from granratchet_md.edmd.cells import cell_insert
from granratchet_md.edmd.layer import layer_sums
from granratchet_md.edmd.stepper import Stepper as EdmdStepper
from granratchet_md.edmd import layout as L
from granratchet_md.engines import get_engine
from granratchet_md.geometry import Body
from granratchet_md.layer import bulk_density
from granratchet_md.records import LAYER_COLUMN, LAYER_FIELDS, LAYER_SAMPLE_DTYPE, LAYER_SIDES
from granratchet_md.spec import load_spec

from .test_edmd_object import wall_contact
from .test_geometry import IRREGULAR

SHAPES = {
    "triangle": {"shape": "triangle", "side": 6.0},
    "rounded-piston": {"shape": "piston", "side": 5.0, "vertex_radius": 0.3},
    "irregular": {"shape": "polygon", "vertices": IRREGULAR, "vertex_radius": 0.25},
}


def _pymunk_shape(body):
    b = pymunk.Body(body_type=pymunk.Body.STATIC)
    verts = [tuple(v) for v in body.vertices]
    shape = (pymunk.Segment(b, verts[0], verts[1], body.r_e) if body.n_vertices == 2
             else pymunk.Poly(b, verts, radius=body.r_e))
    shape.cache_bb()
    return shape


def _rebuild_cells(s, positions):
    """The cell lists of disks at ``positions`` (N, 2) in [0, L)."""
    s.head[:] = -1
    for i, (x, y) in enumerate(positions):
        cx = min(int(x / s.par[L.WX]), s.ipar[L.NCX] - 1)
        cy = min(int(y / s.par[L.WY]), s.ipar[L.NCY] - 1)
        s.Q[i, L.CX], s.Q[i, L.CY] = cx, cy
        cell_insert(s.head, s.Q, i, cx + s.ipar[L.NCX] * cy)


@pytest.mark.parametrize("name", list(SHAPES))
def test_layer_holds_the_disks_over_the_flat_faces(name):
    """Disks scattered around the object (which straddles the periodic boundary), the cell lists
    rebuilt for them: the kernel's layer counts and sums equal those of pymunk's nearest points, a disk belonging to the layer
    of a side when its distance to the contact surface is in [0, 2h) and the surface's normal
    there is a face normal (not a vertex arc) of that side."""
    h = 0.4
    box = 60.0
    spec = load_spec({"gas": {"n_disks": 50, "box": [box, box]}, "object": {**SHAPES[name], "mass_ratio": 1.0},
                      "edmd": {"contact_layer": h}, "run": {"duration": 10.0, "equilibration": 0.0}})
    body = Body.from_spec(spec)
    stepper = EdmdStepper(spec, object_position=(0.5, box - 1.0))
    s = stepper.state
    rng = np.random.default_rng(11)
    xmin, xmax, ymin, ymax = body.contact_extent
    n = s.P.shape[0]
    t, V = 3.0, 0.7
    s.O[L.OT], s.O[L.OV] = 1.0, V              # the object moves: its x at t is OX + 2 V
    ox, oy = s.O[L.OX] + V * (t - 1.0), s.O[L.OY]
    shape = _pymunk_shape(body)
    expected, got = np.zeros(2 * len(LAYER_FIELDS)), np.zeros(2 * len(LAYER_FIELDS))
    samples = np.zeros((1, len(LAYER_SAMPLE_DTYPE.names)))
    for _ in range(40):
        rel = rng.uniform([xmin - 1.0, ymin - 1.0], [xmax + 1.0, ymax + 1.0], size=(n, 2))
        v = rng.normal(size=(n, 2))
        clock = rng.uniform(0.0, t, size=n)
        s.P[:, L.VX], s.P[:, L.VY], s.P[:, L.T] = v[:, 0], v[:, 1], clock
        # stored positions at each disk's own clock, wrapped into the box as the kernel keeps them
        s.P[:, L.X] = np.mod(ox + rel[:, 0] - v[:, 0] * (t - clock), box)
        s.P[:, L.Y] = np.mod(oy + rel[:, 1] - v[:, 1] * (t - clock), box)
        _rebuild_cells(s, np.mod([ox, oy] + rel, box))      # each disk in its cell at t, as the events keep it
        layer_sums(s, t, samples, 0)
        got += samples[0, LAYER_COLUMN:]
        for p, (vx, vy) in zip(rel, v):
            q = shape.point_query(tuple(p))
            nx, ny = q.gradient
            face = np.flatnonzero(np.hypot(body.normals[:, 0] - nx, body.normals[:, 1] - ny) < 1e-9)
            if not (0.0 <= q.distance < 2 * h) or len(face) == 0:
                continue
            base = (0 if nx < 0 else 1) * len(LAYER_FIELDS)
            if q.distance >= h:
                expected[base + 1] += 1
                continue
            vn = (vx - V) * nx + vy * ny
            expected[base: base + len(LAYER_FIELDS)] += [1, 0, vx, vy, vx * vx + vy * vy, vn, vn > 0]
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9)
    assert expected[0] > 20 and expected[len(LAYER_FIELDS)] > 20     # both sides were met


def test_no_layer_without_thickness():
    spec = load_spec({"gas": {"n_disks": 300, "box": [60.0, 60.0]},
                      "object": {"shape": "triangle", "side": 6.0, "mass_ratio": 1.0},
                      "edmd": {"contact_layer": 0.0}, "run": {"duration": 50.0, "equilibration": 0.0}})
    s = get_engine("edmd")(spec, progress=False).summary
    assert s["layer_thickness"] is None and s["contact_density_left"] is None


@pytest.fixture(scope="module")
def elastic_piston():
    """An elastic piston (faces of 20 sigma, eps^2 = 1) in an elastic hard-disk gas at packing
    fraction 0.2 (N = 917 in a box of 60), no bath: an equilibrium; the default layer (h = 0.1)."""
    box = 60.0
    spec = load_spec({"gas": {"n_disks": 917, "box": [box, box], "restitution": 1.0},
                      "bath": {"relaxation_time": "inf"},
                      "object": {"shape": "piston", "side": 20.0, "mass_ratio": 1.0,
                                 "restitution_left": 1.0, "restitution_right": 1.0},
                      "run": {"duration": 1.0e4, "equilibration": 100.0, "sample_interval": 0.1, "seed": 3}})
    result = get_engine("edmd")(spec, progress=False, keep_logs=True)
    return spec, result.summary, result.collision_log


@pytest.mark.parametrize("side", LAYER_SIDES)
def test_elastic_equilibrium_layer(elastic_piston, side):
    """Both faces of the piston: the contact density (extrapolated from the two layers) is the
    contact theorem's 1 + 2 phi chi (phi of the bulk density, Henderson's chi; 1.575), the layer's
    temperature is T_g, its mean normal velocity 0 and half its disks leave the face, each within 3
    standard errors; the
    contact density's error below 0.02 (a thirtieth of the excess over the bulk). Measured here:
    1.540 +- 0.014 and 1.553 +- 0.015; the piston's faces sit 0.7-1 % below the infinite wall's
    value in longer runs too, by the layer and by the collision rate alike (docs/derivations.md)."""
    spec, s, _ = elastic_piston
    phi = bulk_density(spec, Body.from_spec(spec)) * math.pi * spec.gas.diameter ** 2 / 4
    contact, err = s[f"contact_density_{side}"], s[f"contact_density_{side}_err"]
    assert err < 0.02, err
    assert abs(contact - wall_contact(phi)) < 3 * err, (contact, err, wall_contact(phi))
    assert abs(s[f"layer_temperature_{side}"] - 1.0) < 3 * s[f"layer_temperature_{side}_err"]
    assert abs(s[f"layer_normal_velocity_{side}"]) < 3 * s[f"layer_normal_velocity_{side}_err"]
    assert abs(s[f"layer_leaving_fraction_{side}"] - 0.5) < 3 * s[f"layer_leaving_fraction_{side}_err"]
    # the layer's mean density lies below the contact value: the density falls off the wall
    assert s[f"layer_density_{side}"] < contact


@pytest.mark.parametrize("side, normal_x", [("left", -1.0), ("right", 1.0)])
def test_contact_density_is_the_faces_collision_flux(elastic_piston, side, normal_x):
    """Two independent measures of the contact density on a face: the layer's, and the rate of
    the collisions on that face (normal exactly +-e_x; the vertex arcs left out) over the flux
    of an equilibrium, n L sqrt((T_g/m + T_r/M) / (2 pi)) (docs/derivations.md). They agree
    within 3 standard errors (the rate's from 20 blocks of the window)."""
    spec, s, log = elastic_piston
    body = Body.from_spec(spec)
    length = body.edge_lengths[0]
    flux = math.sqrt((s["T_g"] / spec.gas.mass + s["T_r"] / spec.object.mass) / (2 * math.pi))
    scale = bulk_density(spec, body) * length * flux
    times = log["time"][np.abs(log["normal_x"] - normal_x) < 1e-12]
    edges = np.linspace(spec.run.equilibration, spec.run.equilibration + s["duration"], 21)
    rates = np.histogram(times, edges)[0] / np.diff(edges) / scale
    from_flux, flux_err = len(times) / s["duration"] / scale, np.std(rates, ddof=1) / math.sqrt(len(rates))
    contact, err = s[f"contact_density_{side}"], s[f"contact_density_{side}_err"]
    assert abs(contact - from_flux) < 3 * math.hypot(err, flux_err), (contact, err, from_flux, flux_err)


@pytest.mark.parametrize("side, right", [("left", False), ("right", True)])
def test_the_collision_rate_per_side_counts_the_log_and_is_even_in_equilibrium(elastic_piston, side, right):
    """`collision_rate_<side>` (the window statistics' interval counts) is the kept log's count of
    the collisions above the cut on that side (normal n_x >= 0 for the right) over the window,
    the two sides add up to `collision_rate`, and in the elastic equilibrium the two faces of the
    piston are hit alike (within 3 combined standard errors), as are their recollision fractions."""
    spec, s, log = elastic_piston
    on_side = (log["normal_x"] >= 0.0) == right
    above = log["approach_speed"] > s["collision_cut"]
    assert s[f"collision_rate_{side}"] == pytest.approx((on_side & above).sum() / s["duration"], rel=1e-12)
    again = (on_side & above & (log["recollision"] == 1)).sum() / (on_side & above).sum()
    assert s[f"recollision_fraction_{side}"] == pytest.approx(again, rel=1e-12)
    assert s["collision_rate_left"] + s["collision_rate_right"] == pytest.approx(s["collision_rate"], rel=1e-12)
    for key in ("collision_rate", "recollision_fraction"):
        diff = s[f"{key}_left"] - s[f"{key}_right"]
        assert abs(diff) < 3 * math.hypot(s[f"{key}_left_err"], s[f"{key}_right_err"]), (key, diff)


def test_the_layer_thickness_moves_no_object_observable():
    """The layer only observes: with h = 0.1 (the default), its half and none, an inelastic
    triangle's run gives the same object and gas summary, value for value (the layer's own
    convergence in h is measured in docs/derivations.md, "The contact layer")."""
    base = load_spec({"gas": {"n_disks": 300, "box": [60.0, 60.0]}, "bath": {"relaxation_time": 40.0},
                      "object": {"shape": "triangle", "side": 6.0, "mass_ratio": 1.0, "restitution_right": 0.3},
                      "run": {"duration": 400.0, "equilibration": 50.0, "sample_interval": 2.0, "seed": 4}})
    keys = ("mean_V", "mean_V_err", "eta", "eta_err", "eta_gas", "collision_rate", "recollision_fraction",
            "T_g", "T_g_err", "events")
    runs = {h: get_engine("edmd")(base.replace("edmd.contact_layer", h), progress=False).summary
            for h in (0.1, 0.05, 0.0)}
    for h in (0.05, 0.0):
        assert {k: runs[h][k] for k in keys} == {k: runs[0.1][k] for k in keys}, h
    assert runs[0.1]["contact_density_right"] is not None and runs[0.0]["contact_density_right"] is None
