"""``dsmc.run``: one DSMC run of a spec -> RunResult (engine name "dsmc").

The stepper (:mod:`dsmc.stepper`) is driven in chunks by :func:`granratchet_md.driver.drive`
(progress bar, Ctrl-C, atomic checkpoints, resume); the summary, P(V) and W(V|V') are computed
by :func:`granratchet_md.observables.simulation_result` from the object collision log (exact: V
is piecewise constant) and the gas samples.
"""

from __future__ import annotations

import numpy as np

from granratchet_md.driver import RunInterrupted, drive
from granratchet_md.observables import simulation_result

from .kernel import STATE_LAYOUT
from .stepper import DsmcStepper

#: candidates per chunk (about a second of work)
CANDIDATES_PER_CHUNK = 2.0e7


def chunk_time(stepper: DsmcStepper) -> float:
    """Chunk length (simulation time) holding about CANDIDATES_PER_CHUNK candidates."""
    return min(stepper.t_end, CANDIDATES_PER_CHUNK / stepper.total_rate())


def diagnostics(stepper: DsmcStepper, interrupted: bool, resumed: bool) -> dict:
    """Counters, acceptance, bound violations and the final velocity statistics."""
    c = stepper.counters()
    cand_dd, cand_obj = max(c["disk_candidates"], 1), max(c["object_candidates"], 1)
    v = stepper.velocities()          # after the run: advances every disk to the final time
    u = v - v.mean(axis=0)
    kurtosis = float(np.mean(u[:, :] ** 4) / np.mean(u ** 2) ** 2)
    scheme = ("exact: uniformisation + lazy exact Ornstein-Uhlenbeck bath" if stepper.bath_step is None
              else f"Strang splitting of the bath, step {stepper.bath_step}")
    return {**c, "time_scheme": scheme,
            "disk_acceptance": c["disk_collisions"] / cand_dd,
            "object_acceptance": c["object_collisions"] / cand_obj,
            "disk_violation_fraction": c["disk_violations"] / cand_dd,
            "object_violation_fraction": c["object_violations"] / cand_obj,
            "enskog_chi_dd": stepper.chi_dd, "enskog_chi_wall": stepper.chi_wall,
            "final_velocity_kurtosis": kurtosis, "interrupted": interrupted, "resumed": resumed}


def checkpoint_meta(spec, seed: int) -> dict:
    """What identifies a DSMC run's checkpoint: spec hash, engine, seed and state layout."""
    return {"spec_hash": spec.spec_hash, "engine": "dsmc", "seed": int(seed), "state_layout": STATE_LAYOUT}


def run(spec, *, seed=None, progress=None, checkpoint=None):
    """Run the DSMC engine on ``spec``; ``seed=None`` takes ``spec.run.seed``.

    The measured window is ``[run.equilibration, run.equilibration + run.duration]``. An
    interrupted run (Ctrl-C) returns the partial result up to the time reached.
    """
    seed = spec.run.seed if seed is None else int(seed)
    stepper = DsmcStepper(spec, seed)
    outcome = drive(stepper, stepper.t_end, chunk_time=chunk_time(stepper), progress=progress,
                    checkpoint=checkpoint, label="dsmc",
                    meta=checkpoint_meta(spec, seed))
    t_end = min(stepper.time, stepper.t_end)
    samples = stepper.samples
    if stepper.time < stepper.t_start or len(samples) < 2:
        if outcome.interrupted:
            raise RunInterrupted(f"interrupted at t = {stepper.time:.6g}, before the measured window had two samples")
        raise RuntimeError("DSMC run stopped before the measured window had two samples")
    if samples["time"][-1] < t_end:   # interrupted between samples: end the window at the last one
        t_end = float(samples["time"][-1])
    log = stepper.log
    log = log[log["time"] <= t_end]
    return simulation_result(spec, engine="dsmc", seed=seed, log=log, samples=samples,
                             t_start=stepper.t_start, t_end=t_end, V_start=stepper.V_start,
                             events=stepper.counters()["events"], wall_seconds=outcome.wall_seconds,
                             diagnostics=diagnostics(stepper, outcome.interrupted, outcome.resumed))
