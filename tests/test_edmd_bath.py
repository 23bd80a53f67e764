"""The bath (eq. "bath") by exact Ornstein-Uhlenbeck kicks: equipartition and interval convergence."""

import numpy as np

from granratchet_md.edmd import run
from granratchet_md.spec import load_spec


def test_elastic_with_bath_has_no_drift_and_equipartition():
    """Everything elastic, bath on: <V> = 0 and eta = T_r / T_g = 1 within 3 standard errors."""
    spec = load_spec({
        "gas": {"n_disks": 300, "packing_fraction": 0.05, "restitution": 1.0},
        "bath": {"relaxation_time": 50.0},
        "object": {"shape": "triangle", "side": 6.0, "mass_ratio": 0.5,
                   "restitution_left": 1.0, "restitution_right": 1.0},
        "run": {"duration": 8000.0, "equilibration": 100.0, "sample_interval": 2.0, "seed": 21}})
    s = run(spec, progress=False).summary
    assert abs(s["mean_V"]) < 3 * s["mean_V_err"], (s["mean_V"], s["mean_V_err"])
    assert abs(s["eta"] - 1.0) < 3 * s["eta_err"], (s["eta"], s["eta_err"])
    assert abs(s["T_g"] - 1.0) < 3 * s["T_g_err"], (s["T_g"], s["T_g_err"])
    assert s["eta_err"] < 0.1 and s["collision_rate"] > 0


def _gas_T_g(fraction, tau_b=50.0, seed=4):
    edmd = {} if fraction is None else {"bath_interval": fraction * tau_b}
    spec = load_spec({
        "gas": {"n_disks": 500, "packing_fraction": 0.05, "restitution": 0.8},
        "bath": {"relaxation_time": tau_b},
        "run": {"duration": 12000.0, "equilibration": 250.0, "sample_interval": 5.0, "seed": seed},
        "edmd": edmd})
    res = run(spec, progress=False)
    return res.summary["T_g"], res.summary["T_g_err"], res.diagnostics["bath_interval"] / tau_b


def test_bath_interval_convergence():
    """Driven inelastic gas (alpha_dd = 0.8): T_g(dt) approaches its dt -> 0 limit as dt^2.

    The kicks are exact for the velocity between collisions; the bias comes from collisions
    inside an interval (docs/edmd.md: ~0.1 (T_b - T_g) dt^2 / (tau_b tau_dd)). Checked: the
    ordering T_g(0.4 tau_b) < T_g(0.2 tau_b) < T_g(default), a bias ratio near 4 for a halved dt,
    and that the dt^2 law puts the default's bias below half a standard error.
    """
    (t40, e40, _), (t20, e20, _), (t0, e0, f0) = (_gas_T_g(f) for f in (0.4, 0.2, None))
    assert f0 < 0.05
    b40, b20 = t0 - t40, t0 - t20
    assert b20 > 6 * np.hypot(e20, e0), (t20, t0, e20, e0)
    assert b40 > b20 + 6 * np.hypot(e40, e20), (t40, t20)
    ratio = b40 / b20
    assert 2.5 < ratio < 6.0, ratio           # 4 for a dt^2 bias
    c = b20 / 0.2 ** 2
    assert c * f0 ** 2 < 0.5 * e0, (c * f0 ** 2, e0)
