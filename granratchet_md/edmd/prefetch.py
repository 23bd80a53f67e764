"""Software prefetch for the event loop (``granratchet_md.prefetch``): overlap memory latency at large N.

Above the L2 size (N >~ 1.4e4 disks) almost every row an event touches is a cache miss, and
an event waits on two chains of them: its disk's rows, then the cell heads, then the
neighbours (data), and the heap's levels in a sift (calendar). The loop prefetches the rows of
the *next* event's disk and its cell heads while the current event runs (the heap's
second-smallest entry is the next event ~99% of the time), and the heap prefetches the
grandchildren of each node it passes. Measured in docs/edmd.md: either alone gains nothing,
both together ~20-30% at N = 1e5 (the event costs the longer of the two chains). A bath kick
also prefetches the next kick's disk, known exactly from the round-robin schedule (+7-8% for
a bath gas of 1e5 disks). A prefetch never faults and never changes a value, so it cannot
change a trajectory.
"""

from __future__ import annotations

from numba import njit

from granratchet_md.edmd.layout import CX, CY, NCX
from granratchet_md.prefetch import prefetch_row

#: below this many calendar entries the state sits in the L2 cache and prefetching only costs
#: instructions (docs/edmd.md: the state is ~140 bytes per disk, L2 2 MB)
PREFETCH_MIN_ENTRIES = 8192


@njit(cache=True, _nrt=False, inline="always")
def prefetch_next_event(P, Q, R, head, hkey, hid, ipar):
    """Prefetch the rows and the 3 x 3 cell heads of the disk of the heap's second-smallest key.

    Nothing below ``PREFETCH_MIN_ENTRIES`` calendar entries (the state is in the cache)."""
    if hkey.shape[0] < PREFETCH_MIN_ENTRIES:
        return
    a = 1 if hkey[1] <= hkey[2] else 2
    b = 3 if hkey[3] <= hkey[4] else 4
    j = hid[a] if hkey[a] <= hkey[b] else hid[b]
    if j >= P.shape[0]:   # the object's region update
        return
    prefetch_disk(P, Q, R, head, j, ipar)


@njit(cache=True, _nrt=False, inline="always")
def prefetch_disk(P, Q, R, head, j, ipar):
    """Prefetch the rows of disk j and its 3 x 3 cell heads (reads its cell from ``Q``)."""
    prefetch_row(P, j)
    prefetch_row(Q, j)
    prefetch_row(R, j)
    ncx = ipar[NCX]
    c = Q[j, CX] + ncx * Q[j, CY]
    for row in (c - ncx, c, c + ncx):   # rows of the neighbourhood (a periodic wrap just misses)
        prefetch_row(head, row - 1)
        prefetch_row(head, row + 1)
