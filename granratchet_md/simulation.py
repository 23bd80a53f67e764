"""The one run path of every simulation engine (EDMD, DSMC): spec to RunResult.

An engine contributes a *stepper* class; this module does everything else, the same way for
both. :func:`run` does, in this order:

1. load the spec (preset, path, dict or Spec) and resolve the seed (``run.seed`` unless given);
2. build the stepper ``Stepper(spec, seed)``: the initial state, every random number from the
   seed (streams ``rng.STREAM_INIT`` and ``rng.STREAM_DYNAMICS``);
3. drive it to ``t_end = run.equilibration + run.duration`` in chunks of
   ``stepper.chunk_time()`` (:func:`granratchet_md.driver.drive`: progress, checkpoints that
   carry :func:`checkpoint_meta`, resume, Ctrl-C);
4. cut the measured window ``[t_start, t_stop]``: ``t_start = run.equilibration``, ``t_stop``
   the last gas sample reached (``t_end`` unless interrupted);
5. compute the result from the window's collision log and gas samples
   (:func:`granratchet_md.observables.simulation_result`), with the stepper's diagnostics;
6. warn (:class:`NotConvergedWarning`, also listed in ``diagnostics["warnings"]``) when the
   window is shorter than ``CONVERGED_RELAXATIONS`` relaxation times of the object
   (:func:`granratchet_md.timescales.object_relaxation_time`).

A stepper exposes its state, its measured window and its diagnostics, nothing else:

* ``STATE_LAYOUT``: version of its checkpoint layout (a checkpoint of another is refused);
* ``time``, ``advance(t)``, ``counters()``, ``get_state()``, ``set_state(state)``: the driver's
  protocol (``counters()["collisions"]`` counts disk-disk collisions in every engine);
* ``chunk_time()``: simulation time of a chunk (about a second of work);
* ``measured()``: ``(log, samples, V_start)`` from ``t_start`` on: the object's collisions
  (``records.COLLISION_LOG_DTYPE``), the gas samples (``records.SAMPLE_DTYPE``, at
  ``t_start + k run.sample_interval``) and V at ``t_start``;
* ``diagnostics()``: a JSON-able dict of engine facts (counters, knobs, checks); it must not
  change the state;
* ``frames()``: position frames (``RunResult.frames``) or None.
"""

from __future__ import annotations

import warnings

from .driver import RunInterrupted, drive
from .observables import simulation_result
from .spec import load_spec
from .timescales import object_relaxation_time

#: a measured window shorter than this many object relaxation times draws a warning
CONVERGED_RELAXATIONS = 10.0


class NotConvergedWarning(UserWarning):
    """The measured window is too short for the object's statistics to have converged."""


def checkpoint_meta(engine: str, spec, seed: int, state_layout: int) -> dict:
    """What identifies a run's checkpoint: spec hash, engine, seed and state layout."""
    return {"spec_hash": spec.spec_hash, "engine": engine, "seed": int(seed), "state_layout": int(state_layout)}


def convergence_warnings(spec, summary: dict) -> list:
    """Why the object statistics of a summary may not have converged (empty list: no reason)."""
    if spec.object is None or not summary.get("tau_rd0") or not summary.get("duration"):
        return []
    tau = object_relaxation_time(spec, tau_rd0=summary["tau_rd0"], tau_dr0=summary["tau_dr0"],
                                 eta=summary.get("eta") or 1.0)
    covered = summary["duration"] / tau
    if covered >= CONVERGED_RELAXATIONS:
        return []
    return [f"object statistics not converged: the measured window {summary['duration']:.4g} covers "
            f"{covered:.3g} relaxation times of the object ({tau:.4g}, from tau_rd0 = "
            f"{summary['tau_rd0']:.4g}, tau_dr0 = {summary['tau_dr0']:.4g}); run.duration >= "
            f"{CONVERGED_RELAXATIONS * tau:.2g} is advised"]


def run(engine: str, stepper_class, spec, *, seed: int | None = None, progress=None, checkpoint=None):
    """Run the simulation ``engine`` with ``stepper_class`` on ``spec`` -> RunResult (module docstring).

    ``progress``: None or True (report on stderr), False (silent); ``checkpoint``: a path,
    resumed if it exists and rewritten between chunks. An interrupted run (Ctrl-C) returns the
    partial window; :class:`driver.RunInterrupted` if that holds fewer than two samples.
    """
    spec = load_spec(spec)
    seed = spec.run.seed if seed is None else int(seed)
    stepper = stepper_class(spec, seed)
    t_start = spec.run.equilibration
    t_end = t_start + spec.run.duration
    outcome = drive(stepper, t_end, chunk_time=stepper.chunk_time(), progress=progress, checkpoint=checkpoint,
                    meta=checkpoint_meta(engine, spec, seed, stepper.STATE_LAYOUT), label=engine)
    t_stop = min(stepper.time, t_end)
    if t_stop <= t_start:
        raise RunInterrupted(f"interrupted at t = {t_stop:.6g}, before the measurement started (t = {t_start:.6g})")
    log, samples, V_start = stepper.measured()
    samples = samples[samples["time"] <= t_stop]
    if len(samples) < 2:
        if outcome.interrupted:
            raise RunInterrupted(f"interrupted at t = {t_stop:.6g}, before the measured window had two samples")
        raise RuntimeError(f"{engine} run stopped before the measured window had two samples")
    t_stop = float(samples["time"][-1])   # an interrupted run ends at its last sample
    log = log[log["time"] <= t_stop]
    diagnostics = {**stepper.diagnostics(), "interrupted": outcome.interrupted, "resumed": outcome.resumed}
    result = simulation_result(spec, engine=engine, seed=seed, log=log, samples=samples, t_start=t_start,
                               t_end=t_stop, V_start=V_start, events=stepper.counters()["events"],
                               wall_seconds=outcome.wall_seconds, diagnostics=diagnostics,
                               frames=stepper.frames())
    messages = convergence_warnings(spec, result.summary)
    result.diagnostics["warnings"] = messages
    for message in messages:
        warnings.warn(message, NotConvergedWarning, stacklevel=3)
    return result
