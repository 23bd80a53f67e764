"""The bath (eq. "bath") by exact Ornstein-Uhlenbeck kicks: equipartition and interval convergence."""

import math

from granratchet_md.edmd import run
from granratchet_md.spec import load_spec
from tests.fitting import bias_exponent
from tests.test_edmd_object import equilibrium_rate


def test_elastic_with_bath_has_no_drift_and_equipartition():
    """Everything elastic, bath on: <V> = 0 and eta = T_r / T_g = 1 within 3 standard errors,
    the errors small enough that a 5 % defect of eta (or <V> = 5 % of the object's thermal
    speed sqrt(T/M)) fails by 3 of them (36000 time units, ~5 s)."""
    spec = load_spec({
        "gas": {"n_disks": 300, "packing_fraction": 0.05, "restitution": 1.0},
        "bath": {"relaxation_time": 50.0},
        "object": {"shape": "triangle", "side": 6.0, "mass_ratio": 0.5,
                   "restitution_left": 1.0, "restitution_right": 1.0},
        "run": {"duration": 36000.0, "equilibration": 100.0, "sample_interval": 2.0, "seed": 21}})
    s = run(spec, progress=False).summary
    V_scale = math.sqrt(s["T_g"] / spec.object.mass)
    assert abs(s["mean_V"]) < 3 * s["mean_V_err"], (s["mean_V"], s["mean_V_err"])
    assert abs(s["eta"] - 1.0) < 3 * s["eta_err"], (s["eta"], s["eta_err"])
    assert abs(s["T_g"] - 1.0) < 3 * s["T_g_err"], (s["T_g"], s["T_g_err"])
    assert 3 * s["eta_err"] < 0.05 and 3 * s["mean_V_err"] < 0.05 * V_scale, (s["eta_err"], s["mean_V_err"])
    assert 3 * s["T_g_err"] < 0.01          # the bath temperature itself to 1 %
    # the object is hit at the equilibrium rate: contact density x flux (tests/test_edmd_object.py),
    # here at phi = 0.05 (curvature corrections at the vertex arcs allowed: 3 %)
    predicted = equilibrium_rate(spec, s["T_g"], s["T_r"])
    assert abs(s["collision_rate"] / predicted - 1.0) < 0.03, (s["collision_rate"], predicted)
    assert s["collision_rate_err"] < 0.01 * s["collision_rate"]


def _gas_T_g(fraction, tau_b=50.0, seed=4, duration=1.2e5):
    edmd = {} if fraction is None else {"bath_interval": fraction * tau_b}
    spec = load_spec({
        "gas": {"n_disks": 500, "packing_fraction": 0.05, "restitution": 0.8},
        "bath": {"relaxation_time": tau_b},
        "run": {"duration": duration, "equilibration": 250.0, "sample_interval": 5.0, "seed": seed},
        "edmd": edmd})
    res = run(spec, progress=False)
    return res.summary["T_g"], res.summary["T_g_err"], res.diagnostics["knobs"]["bath_interval"] / tau_b


STEPS = (0.1, 0.15, 0.2)


def test_bath_interval_convergence():
    """Driven inelastic gas (alpha_dd = 0.8): T_g(dt) approaches its dt -> 0 limit as dt^2.

    The kicks are exact for the velocity between collisions; the bias comes from collisions
    inside an interval (docs/edmd.md: ~0.1 (T_b - T_g) dt^2 / (tau_b tau_dd)). Checked: the
    ordering T_g(0.2 tau_b) < T_g(0.15 tau_b) < T_g(0.1 tau_b) < T_g(default), the exponent p of
    bias ~ dt^p fitted to the three steps (generalised least squares, the default run as the
    common reference) is 2 within 3 standard errors and excludes 1 by more than 3, and the dt^2
    law puts the default's bias at most 0.1 % of T_g (the rule of edmd.stepper.bath_epsilon).

    The steps are small on purpose: at dt = 0.2-0.4 tau_b the bias is no longer a pure power
    (measured with 1.2e5-long runs: local exponent 1.67 +- 0.04 between 0.2 and 0.4, 2.12 +- 0.16
    over 0.1-0.2). Runs: 1.2e5 time units per step (~6 s each), the default 6e4 (~8 s), on two
    processes.
    """
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(2) as pool:
        default = pool.submit(_gas_T_g, None, duration=6e4)
        steps = {f: pool.submit(_gas_T_g, f) for f in STEPS}
        runs = {f: future.result() for f, future in steps.items()}
        t0, e0, f0 = default.result()
    assert f0 < 0.05
    bias = {f: (t0 - t, math.hypot(e, e0)) for f, (t, e, _) in runs.items()}
    b20, s20 = bias[0.2]
    assert b20 > 6 * s20, (b20, s20)
    for a, b in zip(STEPS[:-1], STEPS[1:]):      # monotonic, each step resolved from the next
        assert bias[b][0] > bias[a][0] + 3 * math.hypot(runs[a][1], runs[b][1]), (a, b, bias)
    p, p_err, c = bias_exponent(STEPS, [runs[f][0] for f in STEPS], [runs[f][1] for f in STEPS], t0, e0)
    print(f"EDMD bath interval: bias ~ dt^p, p = {p:.3f} +- {p_err:.3f}")
    assert abs(p - 2.0) < 3 * p_err, (p, p_err)
    assert abs(p - 1.0) > 3 * p_err, (p, p_err)
    c2 = b20 / 0.2 ** 2                 # the bias rule of the default interval: at most 0.1 % of T_g
    assert c2 * f0 ** 2 < 1e-3 * t0, (c2 * f0 ** 2, t0)
    assert c * f0 ** p < 1e-3 * t0, (c * f0 ** p, t0)


def _run(spec):
    return run(spec, progress=False).summary


def _halving(near_interval, duration=5.0e4):
    """The object's observables at the given kicks and with both kick intervals halved, on the
    system of the independent check (benchmarks/edmd_bath_convergence.py, case heavy_0.3:
    N = 200 elastic disks, box 60, tau_b = 100, the paper's triangle, eps^2 = 0.1, alpha_2 = 0.3),
    the two runs side by side on two processes."""
    from concurrent.futures import ProcessPoolExecutor

    from benchmarks.edmd_bath_convergence import case_spec
    from granratchet_md.edmd.stepper import edmd_parameters

    spec = case_spec("heavy_0.3", duration, seed=1).replace("edmd.near_interval", near_interval)
    knobs = edmd_parameters(spec)
    half = spec.replace({"edmd.bath_interval": 0.5 * knobs["bath_interval"], "run.seed": 2,
                         "edmd.near_interval": 0.5 * knobs["near_interval"] if knobs["near_interval"] else "inf"})
    with ProcessPoolExecutor(2) as pool:
        return tuple(pool.map(_run, (spec, half)))


OBJECT_KEYS = ("eta_gas", "mean_V_gas", "T_r_gas", "collision_rate", "recollision_fraction")


def test_halving_the_default_kick_intervals_moves_no_object_observable():
    """At the default kicks (round-robin interval from the T_g bias rule, 2.85 here; near-object
    kicks of half the collision cut, every 3.1e-4 tau_b, within 5 sigma of the object), halving
    both intervals moves every object observable by less than 3 combined standard errors
    (independent seeds, 5e4 time units each: about 0.5 % on the collision rate, 2 % on the
    recollision fraction; longer runs of benchmarks/edmd_bath_convergence.py resolve what halving
    moves: docs/edmd.md)."""
    default, half = _halving(None)
    for key in OBJECT_KEYS:
        err = math.hypot(default[f"{key}_err"], half[f"{key}_err"])
        assert abs(default[key] - half[key]) < 3 * err, (key, default[key], half[key], err)


def test_the_round_robin_kicks_alone_are_not_converged_for_the_object():
    """The control: without the near-object kicks (the former default), the same halving moves
    the object's recollision fraction beyond 3 combined standard errors (here by 15 %), so the
    test above fails on the former default (on T_g alone its interval is converged:
    test_bath_interval_convergence)."""
    default, half = _halving("inf")
    err = math.hypot(default["recollision_fraction_err"], half["recollision_fraction_err"])
    assert half["recollision_fraction"] - default["recollision_fraction"] > 3 * err, \
        (default["recollision_fraction"], half["recollision_fraction"], err)
