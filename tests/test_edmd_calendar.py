"""The EDMD event calendar (indexed 4-ary heap): exact minimum under EDMD-like updates, ties."""

import numpy as np
import pytest

from granratchet_md.edmd.calendar import heap_build, heap_update
from granratchet_md.edmd.layout import SHIFT


def check_heap(hkey, hid, hpos, keys):
    """Heap order, positions consistent, every entry once with its key; hkey[0] the minimum."""
    m = len(keys)
    assert sorted(hid.tolist()) == list(range(m))
    assert (hpos[hid] == np.arange(m)).all()
    assert (hkey == keys[hid]).all()
    parents = (np.arange(1, m) - 1) >> 2
    assert (hkey[parents] <= hkey[1:]).all()
    assert hkey[0] == keys.min()


def hold_sequence(m, steps, seed, tie_grid=None):
    """Pop the minimum and reschedule it (sometimes to inf or to now), and move one more entry
    anywhere later, checked against a brute-force argmin; returns the popped (time, id) list.

    ``tie_grid`` puts every key on a grid, so that many keys tie.
    """
    rng = np.random.default_rng(seed)
    keys = rng.exponential(1.0, m)
    keys[rng.integers(m)] = np.inf
    if tie_grid:
        keys = np.round(keys / tie_grid) * tie_grid
    hkey, hid, hpos = np.empty(m), np.empty(m, dtype=np.int32), np.empty(m, dtype=np.int32)
    heap_build(hkey, hid, hpos, keys)
    check_heap(hkey, hid, hpos, keys)
    popped = []
    for step in range(steps):
        t, i = hkey[0], hid[0]
        assert t == keys.min() and keys[i] == t
        popped.append((float(t), int(i)))
        for j, dt in ((i, rng.exponential(1.0)), (rng.integers(m), rng.exponential(0.5))):
            u = rng.random()
            key = np.inf if u < 0.02 else (t if u < 0.05 else t + dt)
            if tie_grid and np.isfinite(key):
                key = t + np.ceil((key - t) / tie_grid) * tie_grid
            heap_update(hkey, hid, hpos, j, key)
            keys[j] = key
        if step % 97 == 0:
            check_heap(hkey, hid, hpos, keys)
    check_heap(hkey, hid, hpos, keys)
    return popped


@pytest.mark.parametrize("m", [1, 2, 5, 6, 21, 300])
def test_exact_minimum_under_random_updates(m):
    times = [t for t, _ in hold_sequence(m, 3000, seed=m)]
    assert times == sorted(times)


def test_ties_deterministic():
    a = hold_sequence(200, 2000, seed=3, tie_grid=0.25)
    assert a == hold_sequence(200, 2000, seed=3, tie_grid=0.25)
    times = [t for t, _ in a]
    assert len(set(times)) < len(times) / 2, "the grid must produce many ties"


def test_clock_shift_keeps_heap():
    """The engine's clock shift subtracts SHIFT from every key in place: order and minimum stay."""
    rng = np.random.default_rng(0)
    m = 100
    keys = 2 * SHIFT + rng.exponential(1.0, m)
    hkey, hid, hpos = np.empty(m), np.empty(m, dtype=np.int32), np.empty(m, dtype=np.int32)
    heap_build(hkey, hid, hpos, keys)
    for step in range(2000):
        if step == 1000:
            hkey -= SHIFT
            keys -= SHIFT
        t, i = hkey[0], hid[0]
        assert t == keys.min()
        keys[i] = t + rng.exponential(1.0)
        heap_update(hkey, hid, hpos, i, keys[i])
    check_heap(hkey, hid, hpos, keys)
