"""Regime (iii): DSMC against the exact master equation of the object (engine ``master``).

The paper's triangle (alpha_1 = 1, alpha_2 = 0.5, alpha_dd = 0.9, tau_b = 137.5) with
eps^2 = 1 so that V relaxes in a few collisions. The gas is barely touched by the object
(tau_dd < tau_b < tau_dr0), so P(V) is the stationary solution of eq. "boleq" with a Maxwellian
gas; the master equation is solved at the T_g measured by DSMC.
"""

import numpy as np
import pytest

from granratchet_md.spec import load_spec
import dsmc

master = pytest.importorskip("theory.master")
from theory.collision_integrals import CollisionModel  # noqa: E402


@pytest.fixture(scope="module")
def comparison():
    spec = (load_spec("triangle").replace("object.mass", 1.0).replace("run.duration", 1e5)
            .replace("run.equilibration", 500.0))
    result = dsmc.run(spec, progress=False)
    model = CollisionModel.from_spec(spec, n_theta=16)
    return spec, result, model, master.solve(model, result.summary["T_g"])


def test_regime_is_iii(comparison):
    assert comparison[1].summary["regime"] == "iii"


@pytest.mark.parametrize("key, exact", [("mean_V", "mean_V"), ("eta", "eta"), ("T_r", "T_r"), ("xi", "xi"),
                                        ("collision_rate", "omega_c")])
def test_moments_agree_with_master(comparison, key, exact):
    _, result, _, sol = comparison
    s = result.summary
    assert abs(s[key] - sol[exact]) < 3 * s[f"{key}_err"]


def test_measured_transition_rates_agree_with_master(comparison):
    """Jump counts V' -> V per bin pair against the master's cell-integrated rates (Poisson chi^2)."""
    _, result, model, _ = comparison
    W = result.W
    Q = master.cell_rates(model, result.summary["T_g"], W.edges_from)     # Q[to, from]
    expected = Q.T * W.time_at[:, None]
    used = expected >= 20.0
    z = (W.counts[used] - expected[used]) / np.sqrt(expected[used])
    dof = int(used.sum())
    assert dof > 200
    assert abs(np.mean(z ** 2) - 1.0) < 3.0 * np.sqrt(2.0 / dof)
