"""Regime (iii): DSMC against the exact master equation of the object (engine ``master``).

The paper's triangle (alpha_1 = 1, alpha_2 = 0.5, alpha_dd = 0.9, tau_b = 137.5) with
eps^2 = 1 so that V relaxes in a few collisions. The gas is barely touched by the object
(tau_dd < tau_b < tau_dr0), so P(V) is the stationary solution of eq. "boleq" with a Maxwellian
gas; the master equation is solved at the T_g measured by DSMC.

The run (1.5e6 time units, ~600k object collisions, ~15 s) resolves every moment but xi to
better than 1/3 of 5 %, so a 5 % defect fails by more than 3 standard errors; xi (a small third
moment) is resolved to ~2.5 % (a 10 % defect fails).
"""

import numpy as np
import pytest

import dsmc
from granratchet_md.spec import load_spec
from theory import master
from theory.collision_integrals import CollisionModel


@pytest.fixture(scope="module")
def comparison():
    spec = (load_spec("triangle").replace("object.mass", 1.0).replace("run.duration", 1.5e6)
            .replace("run.equilibration", 500.0).replace("run.sample_interval", 5.0))
    result = dsmc.run(spec, progress=False)
    model = CollisionModel.from_spec(spec, n_theta=16)
    return spec, result, model, master.solve(model, result.summary["T_g"])


def test_regime_is_iii(comparison):
    assert comparison[1].summary["regime"] == "iii"


@pytest.mark.parametrize("key, exact", [("mean_V", "mean_V"), ("eta", "eta"), ("T_r", "T_r"), ("xi", "xi"),
                                        ("collision_rate", "omega_c")])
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
    of the integral of W(V|V') (eq. "trate", ``theory.master.transition_rate``) over bin j."""
    x, w = np.polynomial.legendre.leggauss(n_points)
    lo, hi = edges[:-1], edges[1:]
    nodes = 0.5 * (lo + hi)[:, None] + 0.5 * (hi - lo)[:, None] * x[None, :]   # (bins, points)
    weights = 0.5 * (hi - lo)[:, None] * w[None, :]
    V = nodes.reshape(-1)
    out = np.zeros((len(lo), len(lo)))
    for a in range(n_points):                          # V' nodes, averaged over the from-bin
        Vp = nodes[:, a]
        rate = master.transition_rate(model, T_g, V[None, :], Vp[:, None])   # (from, to nodes)
        out += 0.5 * w[a] * (rate.reshape(len(lo), len(lo), n_points) * weights[None, :, :]).sum(axis=2)
    return out * time_at[:, None]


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
