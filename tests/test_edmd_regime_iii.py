"""Regime (iii) (tau_dd < tau_b < tau_dr0): EDMD against DSMC and the exact master equation."""

import math
from concurrent.futures import ProcessPoolExecutor

from granratchet_md.engines import get_engine
from granratchet_md.spec import load_spec


def test_regime_iii_agrees_with_dsmc_and_master():
    """Elastic gas with a bath, triangle with alpha_2 = 0.5, eps^2 = 0.1: DSMC meets ``master``
    (the exact Markov limit) in <V> and eta, EDMD meets it in eta, and EDMD's <V> departs from it
    by its known amount.

    Resolution: EDMD's eta to < 5/3 % (a 5 % defect fails by 3 standard errors) and <V> to
    < 7 %; DSMC (run ~10x longer, it is ~100x cheaper) resolves both to < 5/3 %, so DSMC = master
    is checked at the 5 % level. EDMD runs as two independent seeds of 1.5e5 side by side (their
    mean and its error: the precision of one run of 3e5 at half the wall time), DSMC beside them.

    EDMD is not molecular chaos: long runs (9e5 time units, seeds 3 and 5) put it off the Markov
    limit by (+2.5 +- 0.7) % in eta and (-11 +- 3) % in <V> (with the round-robin kicks alone);
    with the near-object kicks this test's runs give <V> (-14 +- 3.5) % off. Asserted for <V>:
    EDMD's departure from master agrees with the long runs' -11 % within 3 combined errors.
    The object-disk collision rate is *not* compared: EDMD's is ~16% higher (excluded area
    and recollisions at phi = 0.02). The near-object kicks run every 1e-3 tau_b within 3 sigma
    (the default's, every 3.1e-4 tau_b within 5 sigma, make the test 1.5x longer; every
    assertion holds at the default too, checked when the default changed).
    """
    spec = load_spec({
        "gas": {"n_disks": 500, "packing_fraction": 0.02, "restitution": 1.0},
        "bath": {"relaxation_time": 20.0},
        "object": {"shape": "triangle", "side": 5.0, "mass_ratio": 0.1,
                   "restitution_left": 1.0, "restitution_right": 0.5},
        "run": {"duration": 1.5e5, "equilibration": 100.0, "sample_interval": 1.0, "seed": 3},
        "edmd": {"near_interval": 1e-3 * 20.0, "near_margin": 3.0}})
    with ProcessPoolExecutor(2) as pool:
        runs = [pool.submit(_summary, "edmd", spec.replace("run.seed", seed)) for seed in (3, 4)]
        dsmc = pool.submit(_summary, "dsmc", spec.replace("run.duration", 1.8e6)).result()
        runs = [r.result() for r in runs]
    edmd = {"regime": runs[0]["regime"]}
    for key in ("mean_V", "eta"):
        edmd[key] = 0.5 * (runs[0][key] + runs[1][key])
        edmd[key + "_err"] = 0.5 * math.hypot(runs[0][key + "_err"], runs[1][key + "_err"])
    assert edmd["regime"] == "iii"
    master = get_engine("master")(spec).summary
    assert edmd["mean_V"] > 3 * edmd["mean_V_err"]          # the ratchet effect is resolved
    # the standard errors: a 5 % defect (EDMD's <V>: 20 %) fails by more than 3 of them
    assert 3 * edmd["eta_err"] < 0.05 * master["eta"], edmd["eta_err"]
    assert 3 * edmd["mean_V_err"] < 0.20 * master["mean_V"], edmd["mean_V_err"]
    for key in ("mean_V", "eta"):
        assert 3 * dsmc[key + "_err"] < 0.05 * master[key], (key, dsmc[key + "_err"])
        assert abs(dsmc[key] - master[key]) < 3 * dsmc[key + "_err"], (key, dsmc[key], master[key])
    err = edmd["eta_err"]
    assert abs(edmd["eta"] - master["eta"]) < 3 * err, (edmd["eta"], err, master["eta"])
    assert abs(edmd["eta"] - dsmc["eta"]) < 3 * math.hypot(err, dsmc["eta_err"]), (edmd["eta"], dsmc["eta"])
    departure = edmd["mean_V"] / master["mean_V"] - 1.0
    departure_err = edmd["mean_V_err"] / master["mean_V"]
    assert abs(departure - (-0.11)) < 3 * math.hypot(departure_err, 0.03), (departure, departure_err)


def _summary(engine, spec):
    return get_engine(engine)(spec, progress=False).summary
