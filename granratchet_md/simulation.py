"""The one run path of every simulation engine (EDMD, DSMC): spec to RunResult.

An engine contributes a stepper class (the contract of :mod:`granratchet_md.stepper`); this
module does everything else, the same way for both. :func:`run` does, in this order:

1. load the spec (preset, path, dict or Spec);
2. build the stepper ``Stepper(spec, seed)``: the seed resolved (``run.seed`` unless given), the
   initial state, every random number from the seed (streams ``rng.STREAM_INIT`` and
   ``rng.STREAM_DYNAMICS``);
3. drive it to ``t_end = run.equilibration + run.duration`` in chunks of
   ``stepper.chunk_time()`` (:func:`granratchet_md.driver.drive`) with its writers: progress on
   stderr, position frames (``[edmd] frame_interval``, engines with positions), and the exact
   checkpoint (carrying :func:`checkpoint_meta`; resumed if it exists; Ctrl-C);
   and the window statistics (:class:`granratchet_md.observables.WindowStatistics`), which
   take the gas samples and collisions of the measured window after every chunk, so memory
   does not grow with the run (with ``keep_logs`` the log and series go to disk as they come)
   and the progress ETA includes the analysis;
4. the measured window is ``[t_start, t_stop]``: ``t_start = run.equilibration``, ``t_stop``
   the last gas sample reached (``t_end`` unless interrupted or stopped);
5. read the window statistics: summary values and errors, P(V), W(V|V') and, with
   ``keep_logs``, the series and the collision log;
6. assemble the :class:`RunResult`: the measurement, the run's own keys (engine, spec hash,
   events or candidates), the stepper's diagnostics and the frames;
7. warn (:class:`NotConvergedWarning`, also listed in ``diagnostics["warnings"]``) when the
   window is shorter than ``CONVERGED_RELAXATIONS`` relaxation times of the object
   (:func:`granratchet_md.timescales.object_relaxation_time`);
8. time it: ``summary["wall_seconds"]`` is steps 1-7 (seconds), ``diagnostics["seconds"]``
   splits it into ``setup`` (1-2), ``stepping`` (3, with the statistics taken between chunks)
   and ``analysis`` (4-7).

With ``[run] target_error`` (:class:`TargetError`) ``duration`` is the maximum: step 3 also asks,
after each chunk, whether the window's errors have reached the target, and stops there; the
summary's ``target_reached`` says whether they did (None without a target).
"""

from __future__ import annotations

import math
import sys
import time
import warnings

from .driver import Checkpoint, FrameWriter, ProgressWriter, RunInterrupted, drive
from .observables import WindowStatistics
from .progress import LOG_EVERY
from .results import RunResult, empty_summary
from .spec import load_spec
from .timescales import object_relaxation_time, stationary_gas_temperature, timescales

#: a measured window shorter than this many object relaxation times draws a warning (and is
#: too short for a target error to be judged): blocking with at least 16 blocks underestimates
#: the standard error of an exponentially correlated series by ~20 % at 100 correlation times,
#: and by a factor ~2 at 10 (tests/test_statistics.py)
CONVERGED_RELAXATIONS = 100.0


class NotConvergedWarning(UserWarning):
    """The measured window is too short for the object's statistics to have converged."""


#: version of the window statistics' part of a checkpoint (another one is refused): 2 = the
#: objects' moments in a block series of their own (``object_series.*``); 3 = the collision
#: counts per side of the object among the gas series (``paths.COUNTS_RIGHT``)
WINDOW_LAYOUT = 3


def checkpoint_meta(engine: str, spec, seed: int, state_layout: int, keep_logs: bool = False) -> dict:
    """What identifies a run's checkpoint: spec hash, engine, seed, the state layout, the window
    statistics' layout and whether they keep the logs."""
    return {"spec_hash": spec.spec_hash, "engine": engine, "seed": int(seed), "state_layout": int(state_layout),
            "window_layout": WINDOW_LAYOUT, "keep_logs": bool(keep_logs)}


def convergence_warnings(spec, summary: dict) -> list:
    """Why the object statistics of a summary may not have converged (empty list: no reason)."""
    if spec.object is None or not summary.get("tau_rd0") or not summary.get("duration"):
        return []
    tau = object_relaxation_time(spec, tau_rd0=summary["tau_rd0"], eta=summary.get("eta") or 1.0)
    covered = summary["duration"] / tau
    if covered >= CONVERGED_RELAXATIONS:
        return []
    return [f"object statistics not converged: the measured window {summary['duration']:.4g} covers "
            f"{covered:.3g} relaxation times of the object ({tau:.4g}, from tau_rd0 = "
            f"{summary['tau_rd0']:.4g} and tau_b = {spec.bath.relaxation_time:.4g}); run.duration >= "
            f"{CONVERGED_RELAXATIONS * tau:.2g} is advised"]


def target_errors(spec, summary: dict) -> list:
    """The errors ``[run] target_error`` is judged on: of <V> in units of sqrt(T_r/M) and the
    relative error of eta (gas-frame keys), or of T_g for a gas without object (None if missing)."""
    if spec.object is None:
        T_g, err = summary.get("T_g"), summary.get("T_g_err")
        return [err / T_g if T_g and err is not None else None]
    T_r, eta = summary.get("T_r_gas"), summary.get("eta_gas")
    V_err, eta_err = summary.get("mean_V_gas_err"), summary.get("eta_gas_err")
    return [V_err / math.sqrt(T_r / spec.object.mass) if T_r and T_r > 0 and V_err is not None else None,
            eta_err / abs(eta) if eta and eta_err is not None else None]


class TargetError:
    """The stop rule of ``[run] target_error`` (the ``until`` of :func:`granratchet_md.driver.drive`).

    The errors are checked only once the window covers ``CONVERGED_RELAXATIONS`` predicted
    relaxation times of the object (10 tau_dd for a gas): before that the blocking estimate of a
    correlated error is not sound (too few blocks beyond the correlation time), and a run would
    stop on an underestimated error. After that they are checked whenever the window has grown
    by ``GROWTH`` (so the cost of the checks stays a few percent of the run), at the chunk
    boundaries only: the rule is a function of the state, and a resumed run stops where the
    uninterrupted one would.
    """

    GROWTH = 1.1

    def __init__(self, spec, chunk_time: float, window=None):
        """``chunk_time``: the engine's; chunks are cut to at most one check step, (GROWTH - 1)
        times the minimum window, so the run stops within one step of the target; ``window``:
        the run's :class:`WindowStatistics`, whose errors are judged."""
        self.spec, self.window = spec, window
        self.target = spec.run.target_error
        self.minimum = CONVERGED_RELAXATIONS * predicted_relaxation_time(spec)
        self.chunk_time = min(chunk_time, (self.GROWTH - 1.0) * self.minimum)

    def _due(self, window: float) -> bool:
        """Whether the chunk ending at this window length crosses a check point
        ``minimum * GROWTH^k``."""
        if window < self.minimum:
            return False
        before = window - self.chunk_time
        if before < self.minimum:
            return True
        return math.floor(math.log(window / self.minimum, self.GROWTH)) > math.floor(
            math.log(before / self.minimum, self.GROWTH))

    def reached(self, summary: dict) -> bool:
        """Whether a window's summary meets the target (and is long enough to be judged)."""
        errors = target_errors(self.spec, summary)
        return (summary["duration"] >= self.minimum and all(e is not None and math.isfinite(e) for e in errors)
                and max(errors) <= self.target)

    def __call__(self, stepper):
        window = stepper.time - self.spec.run.equilibration
        if not self._due(window):
            return False, f"target {self.target:g} (checked from t = {self.spec.run.equilibration + self.minimum:.4g})"
        measurement = self.window.measurement()
        if measurement is None:
            return False, ""
        errors = [e for e in target_errors(self.spec, measurement.summary) if e is not None]
        worst = max(errors) if errors else math.inf
        return self.reached(measurement.summary), f"error {worst:.3g} / target {self.target:g}"


def predicted_relaxation_time(spec) -> float:
    """The object's relaxation time predicted from the spec (T_g from the dilute balance, T_r =
    T_g); tau_dd for a gas without object."""
    T_g = stationary_gas_temperature(spec) or spec.bath.temperature
    ts = timescales(spec, T_g=T_g)
    if spec.object is None:
        return ts.tau_dd
    return object_relaxation_time(spec, tau_rd0=ts.tau_rd0)


def run(engine: str, stepper_class, spec, *, seed: int | None = None, progress=None, checkpoint=None,
        keep_logs: bool = False):
    """Run the simulation ``engine`` with ``stepper_class`` on ``spec`` -> RunResult (module docstring).

    ``seed``: of every random stream (None: ``run.seed``); ``progress``: None or True (report on
    stderr), False (silent); ``checkpoint``: a path, resumed if it exists and rewritten between
    chunks; ``keep_logs``: keep the collision log and the full series in the result (written to
    a temporary file as the run goes, in ``TMPDIR``, and handed back memory-mapped; memory does
    not grow with the window either way). An interrupted run (Ctrl-C) returns the partial
    window; :class:`driver.RunInterrupted` if that holds fewer than two samples.
    """
    wall0 = time.perf_counter()
    spec = load_spec(spec)
    stepper = stepper_class(spec, seed)
    t_start = spec.run.equilibration
    t_end = t_start + spec.run.duration
    window = WindowStatistics(spec, keep_logs=keep_logs)
    chunk_time, target = stepper.chunk_time(), None
    if spec.run.target_error:
        target = TargetError(spec, chunk_time, window)
        chunk_time = target.chunk_time     # chunks no longer than a check step
    frames = FrameWriter(spec.edmd.frame_interval) if stepper.HAS_POSITIONS and spec.edmd.frame_interval else None
    writers = [ProgressWriter(engine, t_end, enabled=progress)] + ([frames] if frames else [])
    saver = None if checkpoint is None else Checkpoint(
        checkpoint, checkpoint_meta(engine, spec, stepper.seed, stepper.STATE_LAYOUT, keep_logs))
    wall1 = time.perf_counter()
    outcome = drive(stepper, t_end, chunk_time=chunk_time, writers=writers, checkpoint=saver, until=target,
                    window=window)
    t_stop = min(stepper.time, t_end)
    if t_stop <= t_start:
        raise RunInterrupted(f"interrupted at t = {t_stop:.6g}, before the measurement started (t = {t_start:.6g})")
    wall_analysis = time.perf_counter()
    measurement = window.measurement()
    if measurement is None:
        if outcome.interrupted:
            raise RunInterrupted(f"interrupted at t = {t_stop:.6g}, before the measured window had two samples")
        raise RuntimeError(f"{engine} run stopped before the measured window had two samples")
    summary = {**empty_summary(engine, spec), **measurement.summary}
    counters = stepper.counters()
    summary.update(events=counters.get("events"), candidates=counters.get("candidates"))
    if target is not None:
        summary["target_reached"] = target.reached(summary)
    diagnostics = {**stepper.diagnostics(), "interrupted": outcome.interrupted, "resumed": outcome.resumed,
                   "mean_vx_variance": measurement.mean_vx_variance}
    if spec.object is not None:
        diagnostics["objects"] = window.objects
    diagnostics["warnings"] = messages = convergence_warnings(spec, summary)
    for message in messages:
        warnings.warn(message, NotConvergedWarning, stacklevel=3)
    wall2 = time.perf_counter()
    summary["wall_seconds"] = wall2 - wall0
    analysis = wall2 - wall_analysis
    diagnostics["seconds"] = {"setup": wall1 - wall0, "stepping": wall_analysis - wall1, "analysis": analysis}
    if progress is not False and wall2 - wall0 >= LOG_EVERY:
        print(f"{engine}: {wall2 - wall0:.1f} s in all, {analysis:.1f} s of it in the final analysis",
              file=sys.stderr)
    return RunResult(engine=engine, spec=spec, seed=stepper.seed, summary=summary, series=measurement.series,
                     collision_log=measurement.collision_log, p_V=measurement.p_V,
                     W=measurement.W, diagnostics=diagnostics, frames=frames.frames() if frames else None)
