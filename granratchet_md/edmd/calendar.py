"""The event calendar: an indexed binary min-heap, one entry per particle.

Keys (event times) live in the heap itself (``hkey[pos]``) next to the particle id
(``hid[pos]``); ``hpos[id]`` is the position of a particle's entry. Every particle always has
exactly one entry (its earliest pending event, ``inf`` if none), so the heap never grows or
shrinks: an event is handled at the top and the particle's new key is set with
:func:`heap_update`. Every key change is followed at once by its sift (updating two keys before
sifting either corrupts the heap).
"""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def _sift_up(hkey, hid, hpos, p, key, i):
    while p > 0:
        parent = (p - 1) >> 1
        if hkey[parent] <= key:
            break
        hkey[p] = hkey[parent]
        hid[p] = hid[parent]
        hpos[hid[p]] = p
        p = parent
    hkey[p] = key
    hid[p] = i
    hpos[i] = p


@njit(cache=True)
def _sift_down(hkey, hid, hpos, p, key, i):
    n = hkey.shape[0]
    while True:
        c = 2 * p + 1
        if c >= n:
            break
        if c + 1 < n and hkey[c + 1] < hkey[c]:
            c += 1
        if hkey[c] >= key:
            break
        hkey[p] = hkey[c]
        hid[p] = hid[c]
        hpos[hid[p]] = p
        p = c
    hkey[p] = key
    hid[p] = i
    hpos[i] = p


@njit(cache=True)
def heap_update(hkey, hid, hpos, i, key):
    """Set the key of particle ``i`` to ``key`` and restore the heap order."""
    p = hpos[i]
    if key < hkey[p]:
        _sift_up(hkey, hid, hpos, p, key, i)
    else:
        _sift_down(hkey, hid, hpos, p, key, i)


@njit(cache=True)
def heap_build(hkey, hid, hpos, keys):
    """Fill the heap with ``keys[i]`` for particles ``0..n-1`` by successive insertion."""
    n = keys.shape[0]
    for i in range(n):
        _sift_up(hkey, hid, hpos, i, keys[i], i)
