"""The control experiment ``[edmd] decorrelate``: the disk that just hit the object is moved,
velocity kept, to a uniformly random free place outside the object's region of interest.

It removes recollisions (a disk's memory of the object); at finite density it also empties the
object's surroundings of outgoing disks, which is not neutral (docs/validation.md). The random
places come from the dynamics' stream, so a run with the control has its own trajectory.
"""

from __future__ import annotations

from numba import njit

from granratchet_md import rng
from granratchet_md.edmd.cells import cell_insert, cell_remove
from granratchet_md.edmd.layout import CX, CY, LX, LY, NCX, NCY, NEXT, SIGMA2, T, VX, VY, WX, WY, X, Y
from granratchet_md.edmd.predict import cell_index, wrap


@njit(cache=True, _nrt=False, inline="always")
def free_place(s, i, x, y, cx, cy, t):
    """Whether a disk centred at (x, y) in cell (cx, cy) at time t overlaps no disk but ``i``."""
    P, par = s.P, s.par
    ncx = s.ipar[NCX]
    ncy = s.ipar[NCY]
    for a in range(-1, 2):
        yy = cell_index(cy + a, ncy)
        for b in range(-1, 2):
            k = s.head[cell_index(cx + b, ncx) + ncx * yy]
            while k >= 0:
                if k != i:
                    dx = wrap(P[k, X] + P[k, VX] * (t - P[k, T]) - x, par[LX])
                    dy = wrap(P[k, Y] + P[k, VY] * (t - P[k, T]) - y, par[LY])
                    if dx * dx + dy * dy <= par[SIGMA2] * (1.0 + 1e-9):
                        return False
                k = s.Q[k, NEXT]
    return True


@njit(cache=True, _nrt=False)
def decorrelate(s, i, t):
    """``[edmd] decorrelate``: move disk i (velocity kept) to a uniformly random place outside
    the object's region of interest where it overlaps no disk: a control experiment that
    removes recollisions (the disk's memory of the object) and nothing else."""
    P, Q, par = s.P, s.Q, s.par
    ncx = s.ipar[NCX]
    while True:
        x = par[LX] * rng.uniform(s.rng_state)
        y = par[LY] * rng.uniform(s.rng_state)
        cx = min(int(x / par[WX]), ncx - 1)
        cy = min(int(y / par[WY]), s.ipar[NCY] - 1)
        if s.roi_flag[cx + ncx * cy] == 0 and free_place(s, i, x, y, cx, cy, t):
            break
    cell_remove(s.head, Q, i, Q[i, CX] + ncx * Q[i, CY])
    P[i, X] = x
    P[i, Y] = y
    P[i, T] = t
    Q[i, CX] = cx
    Q[i, CY] = cy
    cell_insert(s.head, Q, i, cx + ncx * cy)
