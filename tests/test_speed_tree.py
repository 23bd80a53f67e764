"""The Fenwick tree of the DSMC objects' speed quanta (dsmc.speed_tree): exact against numpy."""

import numpy as np
import pytest

from dsmc import speed_tree as T


@pytest.mark.parametrize("K", [1, 2, 3, 7, 64, 1000])
def test_find_draws_each_object_by_its_quanta_after_updates(K):
    rng = np.random.default_rng(K)
    q = 2.0 ** -10                             # a power of two: |V| / q = |V| * (1 / q) exactly
    inv_q = 1.0 / q
    V = rng.normal(size=K)
    tree = np.zeros(K + 1, dtype=np.int64)
    total = T.build(tree, V, inv_q)
    for _ in range(200):                       # updates as the kernel makes them
        k = int(rng.integers(K))
        new = rng.normal() * 3.0
        delta = T.quanta(new, inv_q) - T.quanta(V[k], inv_q)
        T.add(tree, k, delta)
        total += delta
        V[k] = new
    m = np.floor(np.abs(V) / q).astype(np.int64) + 1
    assert np.all(m * q > np.abs(V))           # each object's quanta bound its speed
    assert total == m.sum()
    fresh = np.zeros_like(tree)
    assert T.build(fresh, V, inv_q) == total and np.array_equal(fresh, tree)   # a function of V alone
    edges = np.cumsum(m)
    top = T.top_power(K)
    for r in np.unique(np.concatenate([rng.integers(total, size=300), edges - 1, edges[:-1], [0]])):
        assert T.find(tree, int(r), top) == int(np.searchsorted(edges, r, side="right"))


def test_top_power():
    assert [T.top_power(k) for k in (1, 2, 3, 4, 5, 1023, 1024, 1025)] == [1, 2, 2, 4, 4, 512, 1024, 1024]


@pytest.mark.parametrize("temperature", [1.0, 0.3, 7.0])
def test_the_stepper_s_speed_quantum_is_a_power_of_two(temperature):
    from dsmc.layout import P_QUANTUM
    from dsmc.stepper import SPEED_QUANTUM, Stepper
    from granratchet_md.spec import load_spec

    spec = load_spec("triangle").replace({"dsmc.test_objects": 4, "bath.temperature": temperature})
    q = Stepper(spec).state.par[P_QUANTUM]
    assert np.frexp(q)[0] == 0.5                          # so the kernel's products are exact quotients
    assert 0.5 * SPEED_QUANTUM * temperature ** 0.5 < q <= SPEED_QUANTUM * temperature ** 0.5
