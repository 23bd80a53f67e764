"""DSMC gas alone: Boltzmann collision rate, bath/cooling balance, Haff's law, Maxwellian;
the exact bath at round-off decay and a non-finite state."""

import math
import subprocess
import sys

import numpy as np
import pytest
from scipy.optimize import brentq

from granratchet_md import rng
from granratchet_md.spec import load_spec
from granratchet_md.statistics import block_average, jackknife
from granratchet_md.timescales import disk_collision_frequency
from dsmc.bath import ou
from dsmc.stepper import Stepper


def henderson_contact(phi):
    """Henderson's contact value of the 2D hard-disk pair correlation, g(sigma) (written out here,
    not taken from the engine, so the Enskog check is independent of it)."""
    return (1.0 - 7.0 * phi / 16.0) / (1.0 - phi) ** 2


def gas_spec(alpha, tau_b, *, n=2000, phi=0.05, duration=3000.0, equilibration=200.0, dt=1.0,
             enskog=False, seed=3):
    return load_spec({"gas": {"n_disks": n, "packing_fraction": phi, "restitution": alpha},
                      "bath": {"relaxation_time": tau_b}, "dsmc": {"enskog": enskog},
                      "run": {"duration": duration, "equilibration": equilibration,
                              "sample_interval": dt, "seed": seed}})


def run_gas(spec):
    stepper = Stepper(spec, spec.run.seed)
    stepper.advance(spec.run.equilibration + spec.run.duration)
    return stepper, stepper.measured()[1]


def omega(spec, T, chi=1.0):
    """Collision frequency of one disk among the N - 1 others: 2 (N-1)/A sigma sqrt(pi T/m) chi
    (T may be an array)."""
    n = spec.gas.n_disks
    return disk_collision_frequency(spec, spec.bath.temperature, chi) * np.sqrt(T / spec.bath.temperature) * (n - 1) / n


def gas_temperature(spec, samples):
    n, m = spec.gas.n_disks, spec.gas.mass
    s = samples[1:]
    return jackknife(lambda a, b, c: 0.5 * m * (c - a * a - b * b),
                     s["sum_vx"] / n, s["sum_vy"] / n, s["sum_v2"] / n)


@pytest.mark.parametrize("alpha, phi, enskog", [(1.0, 0.05, False), (0.9, 0.05, False), (0.9, 0.2, True)])
def test_disk_collision_rate_is_boltzmann_at_measured_T(alpha, phi, enskog):
    spec = gas_spec(alpha, 137.5, phi=phi, enskog=enskog)
    stepper, samples = run_gas(spec)
    n = spec.gas.n_disks
    m = spec.gas.mass
    T_k = 0.5 * m * (samples["sum_v2"] / n - (samples["sum_vx"] ** 2 + samples["sum_vy"] ** 2) / n ** 2)
    rate_k = 2.0 * np.diff(samples["n_dd"]) / (n * np.diff(samples["time"]))
    chi = henderson_contact(phi) if enskog else 1.0
    # per interval: measured rate over the Boltzmann value at the interval's T_g (the slow
    # fluctuations of T_g cancel in the ratio)
    ratio, ratio_err = block_average(rate_k / omega(spec, 0.5 * (T_k[1:] + T_k[:-1]), chi))
    assert ratio_err < 0.01 / 3          # the 1% check resolves the statistics
    assert abs(ratio - 1.0) < 0.01
    assert stepper.counters()["disk_violations"] < 1e-4 * stepper.counters()["disk_candidates"]


@pytest.mark.parametrize("alpha", [0.9, 0.7])
def test_stationary_temperature_balances_bath_and_cooling(alpha):
    """2 Gamma (T_b - T) = (1 - alpha^2) omega(T) T / 2 (Maxwellian closure of avequations6)."""
    spec = gas_spec(alpha, 137.5, duration=6000.0)
    _, samples = run_gas(spec)
    T, T_err = gas_temperature(spec, samples)
    gamma = spec.bath.gamma
    T_theory = brentq(lambda x: 2 * gamma * (1.0 - x) - 0.5 * (1 - alpha ** 2) * omega(spec, x) * x, 1e-6, 1.0)
    assert T_err / T < 0.01 / 3
    assert abs(T / T_theory - 1.0) < 0.01


def test_haff_law_without_bath():
    """T^(-1/2) grows linearly in t with the homogeneous-cooling rate (1 + 3 a_2 / 16) zeta_0.

    zeta_0 = (1 - alpha^2) omega(T)/2 is the Maxwellian cooling rate; a_2 is the Sonine
    coefficient of the 2D homogeneous cooling state (van Noije & Ernst 1998), -0.027 at
    alpha = 0.9, a 0.5% correction that the data resolve. Errors from 4 independent replicas.
    """
    alpha, n = 0.9, 50_000
    ratios, residuals = [], []
    a2 = 16 * (1 - alpha) * (1 - 2 * alpha ** 2) / (57 - 25 * alpha + 30 * (1 - alpha) * alpha ** 2)
    for seed in range(4):
        spec = gas_spec(alpha, "inf", n=n, duration=400.0, equilibration=0.0, dt=2.0, seed=seed)
        _, s = run_gas(spec)
        T = 0.5 * (s["sum_v2"] / n - (s["sum_vx"] ** 2 + s["sum_vy"] ** 2) / n ** 2)
        y, t = T ** -0.5, s["time"]
        late = s["n_dd"] > 5 * n              # after the relaxation to the cooling state
        slope, intercept = np.polyfit(t[late], y[late], 1)
        c0 = 0.25 * (1 - alpha ** 2) * omega(spec, 1.0)   # d T^(-1/2)/dt for a Maxwellian
        ratios.append(slope / c0)
        residuals.append(np.sqrt(np.mean((y[late] / (slope * t[late] + intercept) - 1.0) ** 2)))
        assert T[-1] < 0.05 * T[0]            # cooled by more than a factor 20
    mean, sem = np.mean(ratios), np.std(ratios, ddof=1) / 2.0
    # T(t) = T_0 / (1 + t/t_0)^2: no deviation beyond the sampling noise, ~0.5/sqrt(N) in T^(-1/2)
    assert max(residuals) < 1.0 / math.sqrt(n)
    assert abs(mean - (1 + 3 * a2 / 16)) < 3 * sem + 1e-12
    assert abs(mean - 1.0) > 3 * sem            # the Sonine correction is resolved


def test_elastic_gas_is_maxwellian_at_bath_temperature():
    """Kurtosis <u^4>/<u^2>^2 = 3 per component and T_g = T_b (errors from snapshot series)."""
    spec = gas_spec(1.0, 20.0, n=1000, duration=1e4, equilibration=0.0)
    stepper = Stepper(spec, 11)
    kurt, temp = [], []
    for k in range(1, 101):
        stepper.advance(50.0 * k)
        u = stepper.velocities()
        u = u - u.mean(axis=0)
        kurt.append(np.mean(u ** 4) / np.mean(u ** 2) ** 2)
        temp.append(0.5 * np.mean(np.sum(u * u, axis=1)))
    k_mean, k_err = block_average(np.array(kurt))
    T_mean, T_err = block_average(np.array(temp))
    assert abs(k_mean - 3.0) < 3 * k_err and k_err < 0.05
    assert abs(T_mean - 1.0 * (1 - 1 / 1000)) < 3 * T_err and T_err < 0.01


def test_results_do_not_depend_on_the_majorant():
    """The majorant is a computational device: k = 4 and k = 7 give the same T_g and rate."""
    out = []
    for k in (4.0, 7.0):
        spec = gas_spec(0.7, 137.5, duration=4000.0).replace("dsmc.majorant_factor", k)
        stepper, samples = run_gas(spec)
        n = spec.gas.n_disks
        T, T_err = gas_temperature(spec, samples)
        rate, rate_err = block_average(2.0 * np.diff(samples["n_dd"]) / (n * np.diff(samples["time"])))
        c = stepper.counters()
        out.append((T, T_err, rate, rate_err, c["collisions"] / c["disk_candidates"]))
        assert c["disk_violations"] < 1e-3 * c["disk_candidates"]
    (T4, e4, r4, re4, acc4), (T7, e7, r7, re7, acc7) = out
    assert abs(T4 - T7) < 3 * math.hypot(e4, e7)
    assert abs(r4 - r7) < 3 * math.hypot(re4, re7)
    assert acc4 / acc7 == pytest.approx(7.0 / 4.0, rel=0.02)   # acceptance = <|g|> / g_max


@pytest.mark.parametrize("a", [1.0, 1.0 + 2.0 ** -52, 1.0 + 1e-13])
def test_ou_transition_at_round_off_decay_is_the_identity(a):
    """w_i / W a little above 1 (the carried W and 1/W drift apart by round-off; a disk touched
    twice within ~1e-13 / Gamma has it): the velocity is unchanged, not NaN. An N = 2000 run of
    the paper preset (eps^2 = 0.01, alpha_2 = 0.3) met it after 1.3e8 candidates."""
    assert ou(0.3, -1.2, a, 1.0, rng.seed_state(1)) == (0.3, -1.2)


def test_a_non_finite_velocity_stops_the_kernel_with_an_error():
    """A NaN velocity makes the next candidate time NaN, which precedes no sample or chunk end:
    the kernel returns NONFINITE instead of looping for ever and the stepper raises, naming the
    disk (run in a child process, so a hang fails)."""
    code = ("import numpy as np; from tests.test_dsmc_gas import gas_spec; from dsmc.stepper import Stepper\n"
            "s = Stepper(gas_spec(0.9, 137.5, n=200), 1); s.state.gas[:, 0] = np.nan\n"
            "try:\n    s.advance(100.0)\nexcept FloatingPointError as e:\n    print('raised:', e)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("raised: DSMC: a non-finite velocity (disk 0) made the next candidate time NaN")
