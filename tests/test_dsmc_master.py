"""Regime (iii): DSMC against the exact master equation of the object (engine ``master``).

The paper's triangle (alpha_1 = 1, alpha_2 = 0.5, tau_b = 137.5) with eps^2 = 1 so that V
relaxes in a few collisions, as 16 test objects in an elastic gas held at rest (``[dsmc]
gas_at_rest``): the gas is exactly Maxwellian at T_b with its centre of mass fixed, and each
object performs exactly the master equation's Markov process (eq. "boleq"), which is solved at
the T_g measured by DSMC. (With the paper's alpha_dd = 0.9 and one object acting on the gas, the
gas's own non-Gaussian shape, its centre-of-mass noise and the object's feedback move eta by
~1.5 standard errors of such a run on average, over ten seeds: the ladder's rungs above master.)

The run (3e5 time units, ~2.4M object collisions) resolves every moment but xi to better than
1/3 of 5 %, so a 5 % defect fails by more than 3 standard errors; xi (a small third moment) is
resolved to ~1.5 % (a 10 % defect fails). Both collision rates are compared: the uncut one
(``collision_rate_all``) with master's omega_c, and the one above the cut with master's rate of
the collisions whose approach speed exceeds the same cut (``solve(..., cut=)``); they differ by
0.09 % here, 1.2 of the run's standard errors (0.08 %).

The jump counts' chi^2 assumes Poisson counts. Test objects share the gas's N disks: a disk's
velocity serves about K omega_c tau_dd / N object collisions before a disk-disk collision
renews it, and the summed counts are overdispersed by about that much (0.14 at K = 64, where
mean z^2 - 1 is 0.02-0.15 over three seeds; 0.035 at K = 16, a third of the test's 3 sqrt(2/dof)).
"""

import numpy as np
import pytest

import dsmc
from granratchet_md.observables import collision_cut
from granratchet_md.spec import load_spec
from theory import master
from theory.collision_integrals import CollisionModel


@pytest.fixture(scope="module")
def comparison():
    spec = load_spec("triangle").replace({"object.mass": 1.0, "gas.restitution": 1.0, "run.duration": 3.0e5,
                                          "run.equilibration": 500.0, "run.sample_interval": 5.0,
                                          "dsmc.test_objects": 16, "dsmc.gas_at_rest": True})
    result = dsmc.run(spec, progress=False)
    model = CollisionModel.from_spec(spec, n_theta=16)
    return spec, result, model, master.solve(model, result.summary["T_g"], cut=collision_cut(spec))


def test_regime_is_iii(comparison):
    assert comparison[1].summary["regime"] == "iii"


@pytest.mark.parametrize("key, exact", [("mean_V", "mean_V"), ("eta", "eta"), ("T_r", "T_r"), ("xi", "xi"),
                                        ("collision_rate_all", "omega_c"), ("collision_rate", "omega_cut")])
def test_moments_agree_with_master(comparison, key, exact):
    """Within 3 standard errors, and the standard error small enough that a 5 % defect (10 % for
    xi) would fail."""
    _, result, _, sol = comparison
    s = result.summary
    err = s[f"{key}_err"]
    resolution = 0.10 if key == "xi" else 0.05
    assert 0 < 3 * err < resolution * abs(sol[exact]), (key, err, sol[exact])
    assert abs(s[key] - sol[exact]) < 3 * err, (key, s[key], err, sol[exact])


def expected_jumps(model, T_g, edges, time_at, n_points=6):
    """Expected jump counts from V' bin i to V bin j: time_at[i] x the average over V' in bin i
    (Gauss-Legendre) of the rate of jumps landing in bin j, eq. "trate" integrated over the bin
    in closed form (``theory.master.landing_rates``: the grazing kicks, far narrower than a
    bin, stay in it; quadrature of W(V|V') over V misses them and undercounts the diagonal by 8 %)."""
    x, w = np.polynomial.legendre.leggauss(n_points)
    lo, hi = edges[:-1], edges[1:]
    nodes = 0.5 * (lo + hi)[:, None] + 0.5 * (hi - lo)[:, None] * x[None, :]   # (bins, points)
    rates = master.landing_rates(model, T_g, nodes, edges)                      # (bins, points, bins)
    return time_at[:, None] * np.einsum("p,bpc->bc", 0.5 * w, rates)


def test_measured_transition_rates_agree_with_master(comparison):
    """Jump counts V' -> V per bin pair against eq. "trate" integrated over the bins (Poisson chi^2)."""
    _, result, model, _ = comparison
    W = result.W
    expected = expected_jumps(model, result.summary["T_g"], W.edges_from, W.time_at)
    used = expected >= 20.0
    z = (W.counts[used] - expected[used]) / np.sqrt(expected[used])
    dof = int(used.sum())
    assert dof > 200
    assert abs(np.mean(z ** 2) - 1.0) < 3.0 * np.sqrt(2.0 / dof)
