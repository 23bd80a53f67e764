"""Cell lists of the periodic box: grid choice, doubly linked cell lists, the object's region.

A disk belongs to one cell ``(cx, cy)`` of a grid of ``ncx x ncy`` cells of side
``(w_x, w_y) = (Lx / ncx, Ly / ncy) >= sigma``; membership is logical (kept by cell-crossing
events), so round-off never moves a disk between cells. Collisions are only possible between
disks of neighbouring cells.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from granratchet_md.edmd.layout import NEXT, PREV
from granratchet_md.spec import SpecError

#: default cell side in units of the mean interparticle distance n^(-1/2), from the benchmark
#: scan in docs/edmd.md (best between 0.5 and 0.7 at phi = 0.01, 0.05, 0.1; no bath)
CELL_SIDE_FACTOR = 0.55
#: the kick-rate rule is measured up to a rescan ratio ~9 (docs/edmd.md); beyond it the side
#: stays at half the no-bath side (at most ~13 cells per disk, so memory stays bounded)
RESCAN_RATIO_MAX = 8.0


def cell_grid(box, sigma: float, number_density: float, cell_size: float | None,
              rescan_ratio: float = 1.0):
    """Grid ``(ncx, ncy)`` for a box: cell side ``cell_size`` or the density-dependent default.

    Default side ``max(sigma, CELL_SIDE_FACTOR / sqrt(n) / r^(1/3))`` with
    ``r = min(rescan_ratio, RESCAN_RATIO_MAX)``, where ``rescan_ratio`` is the rate of full 3 x 3
    re-predictions per disk over its collision rate (``1 + tau_dd / dt`` with bath kicks every
    dt): crossings cost ~1/side and full scans ~side^2, so the best side shrinks as r^(-1/3)
    (benchmark scan in docs/edmd.md).
    Cells are never below sigma and there are at least 3 per direction (so the 3 x 3
    neighbourhood has no duplicates).
    """
    shrink = min(rescan_ratio, RESCAN_RATIO_MAX) ** (1.0 / 3.0)
    side = cell_size if cell_size is not None else \
        max(sigma, CELL_SIDE_FACTOR / math.sqrt(number_density) / shrink)
    if side < sigma:
        raise SpecError("edmd.cell_size", f"{side} is below the disk diameter {sigma}")
    ncx = int(math.floor(box[0] / side))
    ncy = int(math.floor(box[1] / side))
    if ncx < 3 or ncy < 3:
        raise SpecError("edmd.cell_size" if cell_size is not None else "gas.box",
                        f"box {tuple(box)} too small for cells of side {side}: EDMD needs >= 3 cells per direction")
    return ncx, ncy


def morton_order(positions, box, side: float):
    """Permutation putting disks in Z-order of the cells of side ``side`` (memory locality).

    Disks close in space end up close in memory, which keeps the cell scans of large systems
    in cache (applied once, to the initial placement).
    """
    ix = np.floor(positions[:, 0] / side).astype(np.uint64)
    iy = np.floor(positions[:, 1] / side).astype(np.uint64)
    code = np.zeros(len(positions), dtype=np.uint64)
    for bit in range(32):
        b = np.uint64(bit)
        code |= ((ix >> b) & np.uint64(1)) << np.uint64(2 * bit)
        code |= ((iy >> b) & np.uint64(1)) << np.uint64(2 * bit + 1)
    return np.argsort(code, kind="stable")


@njit(cache=True, _nrt=False)
def cell_insert(head, Q, i, c):
    """Put disk ``i`` at the front of cell ``c``'s list (links in ``Q[:, NEXT/PREV]``)."""
    k = head[c]
    Q[i, NEXT] = k
    Q[i, PREV] = -1
    if k >= 0:
        Q[k, PREV] = i
    head[c] = i


@njit(cache=True, _nrt=False)
def cell_remove(head, Q, i, c):
    """Unlink disk ``i`` from cell ``c``'s list."""
    a = Q[i, PREV]
    b = Q[i, NEXT]
    if a >= 0:
        Q[a, NEXT] = b
    else:
        head[c] = b
    if b >= 0:
        Q[b, PREV] = a


@njit(cache=True, _nrt=False)
def region_cells(xlo, xhi, ylo, yhi, wx, wy, ncx, ncy, out):
    """Cells (flat index ``cx + ncx * cy``) meeting the periodic rectangle; returns the count.

    ``out`` must hold ``ncx * ncy`` entries; each cell is listed once.
    """
    ix0 = int(math.floor(xlo / wx))
    ix1 = int(math.floor(xhi / wx))
    iy0 = int(math.floor(ylo / wy))
    iy1 = int(math.floor(yhi / wy))
    nx = min(ix1 - ix0 + 1, ncx)
    ny = min(iy1 - iy0 + 1, ncy)
    n = 0
    for a in range(ny):
        cy = (iy0 + a) % ncy
        for b in range(nx):
            cx = (ix0 + b) % ncx
            out[n] = cx + ncx * cy
            n += 1
    return n
