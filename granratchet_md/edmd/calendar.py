"""The event calendar: an indexed 4-ary min-heap, one entry per particle.

Keys (event times) live in the heap itself (``hkey[pos]``) next to the particle id
(``hid[pos]``); ``hpos[id]`` is the position of a particle's entry. Every particle always has
exactly one entry (its earliest pending event, ``inf`` if none), so the heap never grows or
shrinks: an event is handled at the top and the particle's new key is set with
:func:`heap_update`. Every key change is followed at once by its sift (updating two keys before
sifting either corrupts the heap). Children of position ``p`` are ``4p+1 .. 4p+4``: half the
depth of a binary heap with the four keys in one cache line (what it gains: docs/edmd.md).
With ``prefetch`` set (the kernel sets it for heaps of at least ``kernel.PREFETCH_MIN_ENTRIES``)
a sift-down prefetches the grandchildren of every node it passes (at large N the heap's lower
levels are cache misses). Kernels are compiled with
``_nrt=False``: they take arrays but never allocate, so the runtime's atomic reference counting
of every array argument is left out (its cost: docs/edmd.md).
"""

from __future__ import annotations

from numba import njit

from granratchet_md.prefetch import prefetch_row


@njit(cache=True, _nrt=False, inline="always")
def _sift_up(hkey, hid, hpos, p, key, i):
    while p > 0:
        parent = (p - 1) >> 2
        if hkey[parent] <= key:
            break
        hkey[p] = hkey[parent]
        hid[p] = hid[parent]
        hpos[hid[p]] = p
        p = parent
    hkey[p] = key
    hid[p] = i
    hpos[i] = p


@njit(cache=True, _nrt=False, inline="always")
def _sift_down(hkey, hid, hpos, p, key, i, prefetch):
    n = hkey.shape[0]
    while True:
        c = 4 * p + 1
        if prefetch:   # the 16 grandchildren (2-3 lines) while the children compare
            g = 16 * p + 5
            prefetch_row(hkey, g)
            prefetch_row(hkey, g + 8)
            prefetch_row(hkey, g + 15)
        if c + 3 < n:  # full node: branch-free minimum of the four children
            k0 = hkey[c]
            k1 = hkey[c + 1]
            k2 = hkey[c + 2]
            k3 = hkey[c + 3]
            a = c if k0 <= k1 else c + 1
            b = c + 2 if k2 <= k3 else c + 3
            ka = min(k0, k1)
            kb = min(k2, k3)
            m = a if ka <= kb else b
            mk = min(ka, kb)
        elif c < n:
            m = c
            mk = hkey[c]
            for q in range(c + 1, n):
                if hkey[q] < mk:
                    mk = hkey[q]
                    m = q
        else:
            break
        if mk >= key:
            break
        hkey[p] = mk
        hid[p] = hid[m]
        hpos[hid[p]] = p
        p = m
    hkey[p] = key
    hid[p] = i
    hpos[i] = p


@njit(cache=True, _nrt=False)
def heap_update(hkey, hid, hpos, i, key, prefetch=False):
    """Set the key of particle ``i`` to ``key`` and restore the heap order (``prefetch``: see
    the module docstring; it never changes the order)."""
    p = hpos[i]
    if key < hkey[p]:
        _sift_up(hkey, hid, hpos, p, key, i)
    else:
        _sift_down(hkey, hid, hpos, p, key, i, prefetch)


@njit(cache=True, _nrt=False)
def heap_build(hkey, hid, hpos, keys):
    """Fill the heap with ``keys[i]`` for particles ``0..n-1`` by successive insertion."""
    n = keys.shape[0]
    for i in range(n):
        _sift_up(hkey, hid, hpos, i, keys[i], i)
