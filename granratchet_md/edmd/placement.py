"""Initial state: disks by random sequential placement outside the object, Maxwellian velocities."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from granratchet_md import rng

#: relative gap (units of sigma) kept between placed disks and from the object's surface
GAP = 1e-9


@njit(cache=True)
def _uniform_points(state, k, Lx, Ly):
    out = np.empty((k, 2))
    for a in range(k):
        out[a, 0] = Lx * rng.uniform(state)
        out[a, 1] = Ly * rng.uniform(state)
    return out


@njit(cache=True)
def _accept(points, pos, n_placed, grid_head, grid_next, g, ncx, ncy, Lx, Ly, d2min):
    """Random sequential addition of candidate ``points`` (in order) until ``pos`` is full."""
    n = pos.shape[0]
    wx = Lx / ncx
    wy = Ly / ncy
    for a in range(points.shape[0]):
        if n_placed == n:
            break
        x = points[a, 0]
        y = points[a, 1]
        cx = min(int(x / wx), ncx - 1)
        cy = min(int(y / wy), ncy - 1)
        ok = True
        for dy in range(-g, g + 1):
            yy = (cy + dy) % ncy
            for dx in range(-g, g + 1):
                k = grid_head[(cx + dx) % ncx + ncx * yy]
                while k >= 0:
                    ex = pos[k, 0] - x
                    ey = pos[k, 1] - y
                    ex -= Lx * round(ex / Lx)
                    ey -= Ly * round(ey / Ly)
                    if ex * ex + ey * ey < d2min:
                        ok = False
                        break
                    k = grid_next[k]
                if not ok:
                    break
            if not ok:
                break
        if ok:
            pos[n_placed, 0] = x
            pos[n_placed, 1] = y
            c = cx + ncx * cy
            grid_next[n_placed] = grid_head[c]
            grid_head[c] = n_placed
            n_placed += 1
    return n_placed


def place_disks(n: int, box, sigma: float, state: np.ndarray, outside=None,
                max_batches: int = 1000) -> np.ndarray:
    """(n, 2) non-overlapping disk centres in the periodic box, by random sequential addition.

    ``outside(points) -> bool mask``: where a centre may go (e.g. outside the object's contact
    surface). Raises ValueError when the packing is too dense for random placement.
    """
    Lx, Ly = float(box[0]), float(box[1])
    side = sigma * (1.0 + GAP)
    ncx, ncy = max(int(Lx // side), 1), max(int(Ly // side), 1)
    g = 1 if ncx >= 3 and ncy >= 3 else max(ncx, ncy)
    grid_head = np.full(ncx * ncy, -1, dtype=np.int64)
    grid_next = np.full(n, -1, dtype=np.int64)
    pos = np.empty((n, 2))
    placed = 0
    for _ in range(max_batches):
        points = _uniform_points(state, 2 * n, Lx, Ly)
        if outside is not None:
            points = np.ascontiguousarray(points[outside(points)])
        placed = _accept(points, pos, placed, grid_head, grid_next, g, ncx, ncy, Lx, Ly,
                         side * side)
        if placed == n:
            return pos
    raise ValueError(f"could not place {n} disks without overlap in box {box} "
                     f"(packing fraction too high for random sequential addition)")


@njit(cache=True)
def maxwellian(state, n, scale):
    """(n, 2) velocities with independent normal components of standard deviation ``scale``."""
    out = np.empty((n, 2))
    for i in range(n):
        z1, z2 = rng.normal_pair(state)
        out[i, 0] = scale * z1
        out[i, 1] = scale * z2
    return out


def object_mask(body, centre, box):
    """``outside(points)`` for :func:`place_disks`: centres beyond the contact surface (+ gap)."""
    Lx, Ly = box

    def outside(points):
        rel = points - np.asarray(centre)
        rel[:, 0] -= Lx * np.round(rel[:, 0] / Lx)
        rel[:, 1] -= Ly * np.round(rel[:, 1] / Ly)
        return body.signed_distance(rel) > GAP * max(1.0, body.r_e)

    return outside


def maxwell_scale(temperature: float, mass: float) -> float:
    """Standard deviation sqrt(T/m) of one velocity component."""
    return math.sqrt(temperature / mass)
