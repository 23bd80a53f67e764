"""Regime (iii) (tau_dd < tau_b < tau_dr0): EDMD against DSMC and the exact master equation."""

import math


from granratchet_md.engines import get_engine
from granratchet_md.spec import load_spec


def test_regime_iii_agrees_with_dsmc_and_master():
    """Elastic gas with a bath, triangle with alpha_2 = 0.5, eps^2 = 0.1: <V> and eta agree
    within 3 standard errors with ``master`` (exact Markov limit) and ``dsmc``.

    The object-disk collision rate is *not* compared: EDMD's is ~15% higher (excluded area
    and recollisions at phi = 0.02), which rescales time but not the stationary P(V) here.
    """
    spec = load_spec({
        "gas": {"n_disks": 500, "packing_fraction": 0.02, "restitution": 1.0},
        "bath": {"relaxation_time": 20.0},
        "object": {"shape": "triangle", "side": 5.0, "mass_ratio": 0.1,
                   "restitution_left": 1.0, "restitution_right": 0.5},
        "run": {"duration": 20000.0, "equilibration": 100.0, "sample_interval": 1.0, "seed": 3}})
    edmd = get_engine("edmd")(spec, progress=False).summary
    assert edmd["regime"] == "iii"
    master = get_engine("master")(spec).summary
    dsmc = get_engine("dsmc")(spec, progress=False).summary
    assert edmd["mean_V"] > 3 * edmd["mean_V_err"]          # the ratchet effect is resolved
    for key in ("mean_V", "eta"):
        err = edmd[key + "_err"]
        assert abs(edmd[key] - master[key]) < 3 * err, (key, edmd[key], err, master[key])
        comb = math.hypot(err, dsmc[key + "_err"])
        assert abs(edmd[key] - dsmc[key]) < 3 * comb, (key, edmd[key], dsmc[key], comb)
