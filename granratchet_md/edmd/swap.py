"""The molecular-chaos control ``[edmd] molecular_chaos = "swap"`` (engine variant ``edmd_swap``).

Right after each object collision the disk that was hit exchanges its velocity with a disk far
from the object (centre farther than ``par[SWAP_R2]`` ** 0.5 from the object's reference point,
minimum image), drawn among the far disks whose velocity relative to the object leaves along the
contact normal, with probability proportional to that normal speed (the flux weight of an
outgoing velocity; docs/derivations.md, "The swap control"). Positions are untouched, so the
density field and the contact density stay those of the exact dynamics; the exchange conserves
energy and momentum exactly. Both disks' memory of the object is cleared: the velocity the hit
disk now carries has never met the object. The draw takes one uniform number from the
dynamics' stream, so a run with the control has its own trajectory.
"""

from __future__ import annotations

from numba import njit

from granratchet_md import rng
from granratchet_md.edmd.layout import CNT, LASTOBJ, LX, LY, OV, OX, OY, SWAPFAIL, SWAPS, SWAP_R2, T, VX, VY, X, Y
from granratchet_md.edmd.predict import key, move, predict_all, update, wrap


@njit(cache=True, _nrt=False, inline="always")
def _outgoing_weight(s, j, t, nx, ny):
    """The flux weight of disk j as a partner at time t: its normal speed relative to the
    object along (nx, ny) if it is far from the object and leaving, else 0."""
    P, O, par = s.P, s.O, s.par
    dx = wrap(P[j, X] + P[j, VX] * (t - P[j, T]) - O[OX], par[LX])
    dy = wrap(P[j, Y] + P[j, VY] * (t - P[j, T]) - O[OY], par[LY])
    if dx * dx + dy * dy <= par[SWAP_R2]:
        return 0.0
    return max((P[j, VX] - O[OV]) * nx + P[j, VY] * ny, 0.0)


@njit(cache=True, _nrt=False)
def swap_velocity(s, i, t, nx, ny):
    """Exchange the velocity of disk i, which has just left the object along the normal
    (nx, ny) at time t (object at O[OX], O[OY] with velocity O[OV]), with a far disk's drawn
    with probability proportional to its outgoing normal speed (two passes over the disks:
    the total weight, then the draw). With no far disk leaving, nothing is exchanged and
    ``cnt[SWAPFAIL]`` counts it. Disk i's events are predicted by the caller."""
    P, R, cnt = s.P, s.R, s.cnt
    n = P.shape[0]
    total = 0.0
    for j in range(n):
        if j != i:
            total += _outgoing_weight(s, j, t, nx, ny)
    if total <= 0.0:
        cnt[SWAPFAIL] += 1
        return
    target = total * rng.uniform(s.rng_state)
    partner = -1
    acc = 0.0
    for j in range(n):
        if j != i:
            w = _outgoing_weight(s, j, t, nx, ny)
            if w > 0.0:
                partner = j
                acc += w
                if acc > target:
                    break
    move(P, partner, t)
    vx, vy = P[partner, VX], P[partner, VY]
    P[partner, VX], P[partner, VY] = P[i, VX], P[i, VY]
    P[i, VX], P[i, VY] = vx, vy
    R[i, LASTOBJ] = 0.0
    R[partner, LASTOBJ] = 0.0
    s.Q[partner, CNT] += 1
    predict_all(s, partner, t)
    update(s, partner, key(P, partner))
    cnt[SWAPS] += 1
