"""Regime (iii) (tau_dd < tau_b < tau_dr0): EDMD against DSMC and the exact master equation."""

import math


from granratchet_md.engines import get_engine
from granratchet_md.spec import load_spec


def test_regime_iii_agrees_with_dsmc_and_master():
    """Elastic gas with a bath, triangle with alpha_2 = 0.5, eps^2 = 0.1: <V> and eta agree
    within 3 standard errors with ``master`` (exact Markov limit) and ``dsmc``.

    Resolution: EDMD's eta to < 5/3 % (a 5 % defect fails by 3 standard errors) and <V> to
    < 7 % (a 5 % defect of <V> would need ~2e6 time units, ~4 min of EDMD); DSMC (run ~10x longer,
    it is ~100x cheaper) resolves both to < 5/3 %, so DSMC = master is checked at the 5 % level.
    EDMD costs ~17 s, DSMC ~10 s.

    The object-disk collision rate is *not* compared: EDMD's is ~16% higher (excluded area
    and recollisions at phi = 0.02), which rescales time but not the stationary P(V) here.
    EDMD is not molecular chaos: long runs (9e5 time units, seeds 3 and 5) put it off the Markov
    limit by (+2.5 +- 0.7) % in eta and (-11 +- 3) % in <V>, inside the 3-standard-error bands
    of this run length (~5 % and ~20 %) but resolved by longer runs (see the report of
    tests/test_edmd_object.py for the same effect, larger, on the flat piston).
    """
    spec = load_spec({
        "gas": {"n_disks": 500, "packing_fraction": 0.02, "restitution": 1.0},
        "bath": {"relaxation_time": 20.0},
        "object": {"shape": "triangle", "side": 5.0, "mass_ratio": 0.1,
                   "restitution_left": 1.0, "restitution_right": 0.5},
        "run": {"duration": 1.7e5, "equilibration": 100.0, "sample_interval": 1.0, "seed": 3}})
    edmd = get_engine("edmd")(spec, progress=False).summary
    assert edmd["regime"] == "iii"
    master = get_engine("master")(spec).summary
    dsmc = get_engine("dsmc")(spec.replace("run.duration", 1.8e6), progress=False).summary
    assert edmd["mean_V"] > 3 * edmd["mean_V_err"]          # the ratchet effect is resolved
    # the standard errors: a 5 % defect (EDMD's <V>: 20 %) fails by more than 3 of them
    assert 3 * edmd["eta_err"] < 0.05 * master["eta"], edmd["eta_err"]
    assert 3 * edmd["mean_V_err"] < 0.20 * master["mean_V"], edmd["mean_V_err"]
    for key in ("mean_V", "eta"):
        assert 3 * dsmc[key + "_err"] < 0.05 * master[key], (key, dsmc[key + "_err"])
        assert abs(dsmc[key] - master[key]) < 3 * dsmc[key + "_err"], (key, dsmc[key], master[key])
    for key in ("mean_V", "eta"):
        err = edmd[key + "_err"]
        assert abs(edmd[key] - master[key]) < 3 * err, (key, edmd[key], err, master[key])
        comb = math.hypot(err, dsmc[key + "_err"])
        assert abs(edmd[key] - dsmc[key]) < 3 * comb, (key, edmd[key], dsmc[key], comb)
