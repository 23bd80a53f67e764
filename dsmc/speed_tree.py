"""The objects' speed majorants: a Fenwick tree of integer speed quanta (one compiled module).

An object candidate of DSMC picks object k with probability proportional to its own majorant
``w_k = c0 + q m_k`` of the disks' speed relative to it, where ``c0 = k_maj sqrt(T_est/m) + |u|``
is common to all objects and ``m_k = floor(|V_k| / q) + 1 > |V_k| / q`` counts the object's
speed in quanta q (:mod:`dsmc.kernel`). The integers m_k sit in a Fenwick (binary indexed)
tree, so drawing an object by its share of ``sum m_k`` and updating one m_k after a collision
both cost O(log K), and the sums are exact: the tree is a function of the velocities V alone,
rebuilt identically at the start of every kernel call (no round-off carried, no checkpoint).
"""

from __future__ import annotations

import numpy as np
from numba import njit


#: at most this many quanta per object (a speed of 2^50 quanta is a broken run; the cap keeps
#: the integer conversion defined, and such a run's candidates show as bound violations)
MAX_QUANTA = float(2 ** 50)


@njit(cache=True, _nrt=False, inline="always")
def quanta(V, inv_q):
    """``m = floor(|V| / q) + 1``: the speed |V| in quanta q (a power of two, so that the product
    with ``inv_q = 1 / q`` is the exact quotient), rounded up (m q > |V|)."""
    return np.int64(min(abs(V) * inv_q, MAX_QUANTA)) + 1


@njit(cache=True, _nrt=False)
def build(tree, Vs, inv_q):
    """Fill ``tree`` (K + 1,) with the Fenwick tree of the quanta of ``Vs`` (K,) (``inv_q = 1 / q``);
    returns their sum."""
    K = Vs.shape[0]
    tree[0] = 0
    for i in range(1, K + 1):
        tree[i] = quanta(Vs[i - 1], inv_q)
    total = 0
    for i in range(1, K + 1):
        total += quanta(Vs[i - 1], inv_q)
        parent = i + (i & -i)
        if parent <= K:
            tree[parent] += tree[i]
    return total


@njit(cache=True, _nrt=False, inline="always")
def add(tree, k, delta):
    """Add ``delta`` to the quanta of object k (0-based)."""
    K = tree.shape[0] - 1
    i = k + 1
    while i <= K:
        tree[i] += delta
        i += i & -i


@njit(cache=True, _nrt=False, inline="always")
def find(tree, r, top):
    """The object k (0-based) whose quanta hold the integer ``r``, ``0 <= r < sum m``: the
    smallest k with ``m_0 + ... + m_k > r``. ``top``: the largest power of two <= K."""
    K = tree.shape[0] - 1
    pos = 0
    step = top
    while step > 0:     # without data-dependent branches: a descent's turns are coin flips
        nxt = pos + step
        below = tree[min(nxt, K)]
        take = nxt <= K and below <= r
        pos = nxt if take else pos
        r = r - below if take else r
        step >>= 1
    return pos


def top_power(K: int) -> int:
    """The largest power of two <= K (K >= 1): the first step of :func:`find`."""
    return 1 << (int(K).bit_length() - 1)
