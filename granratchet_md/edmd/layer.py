"""The contact layer at a gas sample: the disks within a thin layer over the object's flat faces.

For face i (outward normal n_i, from vertex a_i, length L_i) a disk centre p at distance
``s = (p - a_i).n_i - r_e`` from the contact surface whose projection on the face lies on it,
``0 <= (p - a_i).e_i <= L_i``, lies in the rectangle of the face: for a convex polygon these
rectangles do not overlap, so the layer over the faces of one side (n_x < 0: left, n_x >= 0:
right, as :func:`collision.surface_alpha`) has the area ``h sum L_i`` exactly. The vertex arcs,
where the wall is curved, are left out (their contact density is not the flat wall's). Only the
cells meeting the object's contact extent widened by 2h are visited (cell membership is kept
exact by the crossing events, so every disk of the layer is in one of them).
"""

from __future__ import annotations

from numba import njit

from granratchet_md.edmd.cells import region_cells
from granratchet_md.edmd.layout import (EXT_XMAX, EXT_XMIN, EXT_YMAX, EXT_YMIN, HAS_OBJ, LAYER_H, LX, LY, NCX,
                                        NCY, NEXT, OV, OY, R_E, T, VX, VY, WX, WY, X, Y)
from granratchet_md.edmd.predict import object_at, wrap
from granratchet_md.geometry import FLAT_TOLERANCE
from granratchet_md.records import (LAYER_COLUMN, LAYER_FIELDS, LAYER_INNER, LAYER_LEAVING, LAYER_OUTER, LAYER_V2,
                                    LAYER_VN, LAYER_VX, LAYER_VY)

#: a centre this far inside the contact surface (round-off at a contact) counts at s = 0
CONTACT_ROUNDOFF = 1e-9
#: the visited rectangle reaches this much beyond the layer (a disk on a cell boundary)
CELL_SLACK = 1e-6


@njit(cache=True, _nrt=False)
def layer_sums(s, t, samples, row):
    """Write the contact-layer columns of sample ``row`` (``records.LAYER_SAMPLE_DTYPE``) at
    internal time t: per side, the disks in the inner (0 <= s < h) and outer (h <= s < 2 h)
    layer and, over the inner one, sum v_x, sum v_y, sum |v|^2, sum (v - V e_x).n and how many
    leave the face ((v - V e_x).n > 0); zeros
    without an object or with ``par[LAYER_H] = 0``."""
    O, par = s.O, s.par
    h = par[LAYER_H]
    for c in range(LAYER_COLUMN, LAYER_COLUMN + 2 * len(LAYER_FIELDS)):
        samples[row, c] = 0.0
    if h <= 0.0 or not s.ipar[HAS_OBJ]:
        return
    ox, oy, V = object_at(O, t), O[OY], O[OV]
    wide = 2.0 * h + CELL_SLACK
    cells = region_cells(ox + par[EXT_XMIN] - wide, ox + par[EXT_XMAX] + wide, oy + par[EXT_YMIN] - wide,
                         oy + par[EXT_YMAX] + wide, par[WX], par[WY], s.ipar[NCX], s.ipar[NCY], s.scratch)
    for a in range(cells):
        i = s.head[s.scratch[a]]
        while i >= 0:
            _add_disk(s, i, t, ox, oy, V, h, samples, row)
            i = s.Q[i, NEXT]


@njit(cache=True, _nrt=False, inline="always")
def _add_disk(s, i, t, ox, oy, V, h, samples, row):
    """Add disk i to the layer of sample ``row`` if its centre lies over a flat face within 2h."""
    P, par, verts, normals, lengths = s.P, s.par, s.verts, s.normals, s.lengths
    reach = 2.0 * h
    width = len(LAYER_FIELDS)
    dt = t - P[i, T]
    rx = wrap(P[i, X] + P[i, VX] * dt - ox, par[LX])
    ry = wrap(P[i, Y] + P[i, VY] * dt - oy, par[LY])
    for f in range(lengths.shape[0]):
        nx, ny = normals[f, 0], normals[f, 1]
        px, py = rx - verts[f, 0], ry - verts[f, 1]
        gap = px * nx + py * ny - par[R_E]
        if gap < -CONTACT_ROUNDOFF or gap >= reach:
            continue
        along = -px * ny + py * nx          # along e_f = (-n_y, n_x): the CCW edge direction
        if along < 0.0 or along > lengths[f]:
            continue
        base = LAYER_COLUMN + (0 if nx < -FLAT_TOLERANCE else width)
        if gap >= h:
            samples[row, base + LAYER_OUTER] += 1.0
            return
        vx, vy = P[i, VX], P[i, VY]
        samples[row, base + LAYER_INNER] += 1.0
        samples[row, base + LAYER_VX] += vx
        samples[row, base + LAYER_VY] += vy
        samples[row, base + LAYER_V2] += vx * vx + vy * vy
        vn = (vx - V) * nx + vy * ny
        samples[row, base + LAYER_VN] += vn
        samples[row, base + LAYER_LEAVING] += 1.0 if vn > 0.0 else 0.0
        return
