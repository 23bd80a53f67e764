"""The chunked run loop of the simulations, and what happens between its chunks.

:func:`drive` advances a stepper (:mod:`granratchet_md.stepper`) to ``t_end`` in chunks of
``chunk_time`` of simulation time, ending on multiples of it, and does, in this order:

1. inside a chunk, for every *timed writer* (one with a ``period``, e.g. :class:`FrameWriter`)
   due before the chunk's end: advance to its time, let it write (a stop never changes the
   trajectory, so writers never change the numbers);
2. advance to the end of the chunk (capped at ``t_end``) and let the window statistics take
   what was recorded (:class:`granratchet_md.observables.WindowStatistics`: the stepper's
   buffers are drained); a stepper that asks for it (:meth:`Stepper.take_time`) is advanced
   in steps inside the chunk, the window taking after each (:func:`take_targets`): the
   trajectory and the statistics are the same for any steps;
3. ask the stop rule ``until(stepper) -> (done, note)`` (a target error reached);
4. let every *chunk writer* (no ``period``, e.g. :class:`ProgressWriter`) write, with the note;
5. write the checkpoint (:class:`Checkpoint`) when its wall-clock interval has passed or
   Ctrl-C was pressed;
6. stop on Ctrl-C, on the stop rule, or at ``t_end``.

At the end every writer closes and the checkpoint is written once more. A first Ctrl-C
finishes the current chunk, writes the checkpoint and returns with ``interrupted=True`` (the
caller then builds a partial result); a second one aborts at once. A checkpoint is exact (the
stepper's declared arrays with the RNG state, its buffers, its time, the window statistics and
the state of every writer that keeps one), written to a temporary name and renamed, so a killed process leaves
either the previous or the new checkpoint, never a torn one; if it exists when :func:`drive`
starts, the run resumes from it bit-identically.
"""

from __future__ import annotations

import json
import math
import signal
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .files import atomic_path
from .progress import Progress

_META = "__meta__"


@dataclass
class DriveOutcome:
    """How a :func:`drive` call ended."""

    interrupted: bool
    wall_seconds: float
    resumed: bool
    stopped: bool = False    #: ended early by ``until`` (a target error reached)


def save_checkpoint(path, state: dict, meta: dict) -> None:
    """Write ``state`` (dict of arrays) and ``meta`` (JSON-able dict) atomically to ``path``."""
    arrays = {k: np.asarray(v) for k, v in state.items()}
    arrays[_META] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        np.savez(f, **arrays)


def load_checkpoint(path) -> tuple[dict, dict]:
    """``(state, meta)`` from a checkpoint written by :func:`save_checkpoint`."""
    with np.load(path, allow_pickle=False) as data:
        state = {k: data[k].copy() for k in data.files if k != _META}
        meta = json.loads(bytes(data[_META]).decode())
    return state, meta


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C came before the measured window held anything to report (the checkpoint, if
    one was asked for, is saved, so the run can be resumed)."""


class CheckpointMismatch(ValueError):
    """The checkpoint belongs to another spec, engine, seed or state layout."""


# ---------------------------------------------------------------------------------- writers
class Writer:
    """Something the loop does between chunks; it reads the stepper and never changes it.

    ``period`` None: :meth:`write` after every chunk; a number: at every multiple of it in
    simulation time (from 0). ``name`` prefixes the entries of :meth:`get_state` in a checkpoint.
    """

    period: float | None = None
    name: str = "writer"

    def start(self, stepper) -> None:
        """The loop starts (after a resume, at the checkpoint's time)."""

    def write(self, stepper, note: str = "") -> None:
        """Record or report the stepper's state now (``note``: the stop rule's status)."""

    def close(self, stepper) -> None:
        """The run is over (or interrupted)."""

    def get_state(self) -> dict:
        """Arrays a checkpoint must keep for a resumed run to write what this one would have."""
        return {}

    def set_state(self, state: dict) -> None:
        """Restore :meth:`get_state`."""


class ProgressWriter(Writer):
    """Progress on stderr after every chunk: simulation time, disk-disk collisions per wall
    second, the stop rule's note, ETA (:class:`granratchet_md.progress.Progress`)."""

    name = "progress"

    def __init__(self, label: str, t_end: float, enabled=None):
        self.label, self.t_end, self.enabled = label, t_end, enabled
        self.report = None

    def start(self, stepper) -> None:
        self.last_wall, self.last_coll = time.perf_counter(), stepper.counters()["collisions"]
        self.report = Progress(self.t_end, initial=stepper.time, label=self.label, enabled=self.enabled)

    def write(self, stepper, note: str = "") -> None:
        now, coll = time.perf_counter(), stepper.counters()["collisions"]
        status = f"{(coll - self.last_coll) / max(now - self.last_wall, 1e-9):.3g} coll/s"
        self.report.update(stepper.time, f"{status}, {note}" if note else status)
        self.last_wall, self.last_coll = now, coll

    def close(self, stepper) -> None:
        if self.report is not None:
            self.report.close()


class FrameWriter(Writer):
    """Position frames (``stepper.frame()``) at every multiple of ``period`` up to the end."""

    name = "frames"

    def __init__(self, period: float):
        self.period = float(period)
        self.time, self.disks, self.object = [], [], []

    def write(self, stepper, note: str = "") -> None:
        frame = stepper.frame()
        self.time.append(stepper.time)
        self.disks.append(frame["disks"])
        self.object.append(frame["object"])

    def frames(self) -> dict | None:
        """``RunResult.frames``: time, disks (k, N, 2), object (k, 2) or None; None without any."""
        if not self.time:
            return None
        has_object = self.object[0] is not None
        return {"time": np.array(self.time), "disks": np.array(self.disks),
                "object": np.array(self.object, dtype=float) if has_object else None}

    def get_state(self) -> dict:
        f = self.frames()
        if f is None:
            return {"time": np.zeros(0)}
        return {"time": f["time"], "disks": f["disks"], **({"object": f["object"]} if f["object"] is not None else {})}

    def set_state(self, state: dict) -> None:
        self.time = list(state["time"])
        self.disks = list(state.get("disks", []))
        self.object = [tuple(p) for p in state["object"]] if "object" in state else [None] * len(self.time)

    def next_time(self) -> float:
        """The time of the next frame: the first multiple of ``period`` not yet written."""
        return len(self.time) * self.period


class Checkpoint:
    """An exact checkpoint file: the stepper's state (:meth:`Stepper.get_state`) and the writers'
    states (entries ``<writer name>.<key>``), with ``meta`` identifying the run (spec hash,
    engine, seed, state layout); written at most every ``every`` wall seconds by :func:`drive`."""

    def __init__(self, path, meta: dict, every: float = 60.0):
        self.path, self.meta, self.every = Path(path), dict(meta), float(every)
        self.last_save = time.perf_counter()

    def resume(self, stepper, writers) -> bool:
        """Restore the stepper and the writers from the file if it exists (True), refusing one
        written for another run (:class:`CheckpointMismatch`)."""
        if not self.path.exists():
            return False
        state, saved = load_checkpoint(self.path)
        if saved != self.meta:
            raise CheckpointMismatch(f"checkpoint {self.path} was written for {saved}, not {self.meta}")
        for w in writers:
            prefix = f"{w.name}."
            w.set_state({k[len(prefix):]: state.pop(k) for k in list(state) if k.startswith(prefix)})
        stepper.set_state(state)
        return True

    def save(self, stepper, writers) -> None:
        state = stepper.get_state()
        for w in writers:
            state.update({f"{w.name}.{k}": v for k, v in w.get_state().items()})
        save_checkpoint(self.path, state, self.meta)
        self.last_save = time.perf_counter()

    def due(self) -> bool:
        return time.perf_counter() - self.last_save >= self.every


# ---------------------------------------------------------------------------------- the loop
def drive(stepper, t_end: float, *, chunk_time: float, writers=(), checkpoint: Checkpoint | None = None,
          until=None, window=None) -> DriveOutcome:
    """Advance ``stepper`` to ``t_end`` in chunks; the order of things: the module docstring.

    ``window``: the :class:`granratchet_md.observables.WindowStatistics` that takes the
    recorded samples and collisions after every chunk (None: they stay in the stepper's buffers);
    ``writers``: :class:`Writer` objects (timed ones are due at multiples of their ``period``);
    ``checkpoint``: a :class:`Checkpoint` (resumed from if its file exists); ``until(stepper) ->
    (done, note)``, if given, is asked after every chunk: ``done`` ends the run there
    (``DriveOutcome.stopped``), ``note`` joins the progress report (a pure function of the
    state at a chunk's end, so a resumed run stops where it would have).
    """
    writers = list(writers)
    timed = [w for w in writers if w.period is not None]
    chunked = [w for w in writers if w.period is None]
    kept = writers + ([window] if window is not None else [])    # what a checkpoint holds
    resumed = checkpoint is not None and checkpoint.resume(stepper, kept)
    for w in writers:
        w.start(stepper)
    stop = threading.Event()
    previous = None

    def on_sigint(signum, frame):
        if stop.is_set():
            raise KeyboardInterrupt
        stop.set()
        print("\ninterrupt: finishing the current chunk (Ctrl-C again to abort)", file=sys.stderr)

    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGINT, on_sigint)
    wall0 = time.perf_counter()
    stopped = bool(resumed and until is not None and until(stepper)[0])   # a run that had stopped
    try:
        while stepper.time < t_end and not stop.is_set() and not stopped:
            target = min(t_end, (math.floor(stepper.time / chunk_time + 1e-9) + 1) * chunk_time)
            _write_timed(stepper, timed, target)
            if window is None:
                stepper.advance(target)
            else:
                for t in take_targets(stepper, target):
                    stepper.advance(t)
                    window.take(stepper)
            note = ""
            if until is not None:
                stopped, note = until(stepper)
            for w in chunked:
                w.write(stepper, note)
            if checkpoint is not None and (checkpoint.due() or stop.is_set()):
                checkpoint.save(stepper, kept)
        if stepper.time >= t_end:
            _write_timed(stepper, timed, t_end, inclusive=True)
            if window is not None:
                window.take(stepper)
    finally:
        for w in writers:
            w.close(stepper)
        if previous is not None:
            signal.signal(signal.SIGINT, previous)
    if checkpoint is not None:
        checkpoint.save(stepper, kept)
    return DriveOutcome(interrupted=stop.is_set(), wall_seconds=time.perf_counter() - wall0, resumed=resumed,
                        stopped=stopped)


def take_targets(stepper, target: float):
    """The times up to ``target`` (the last one) at which the window statistics take the
    recorded rows: steps of ``stepper.take_time()`` from now (none inside when it is inf)."""
    step = stepper.take_time()
    t = stepper.time + step
    while t < target:
        yield t
        t += step
    yield target


def _write_timed(stepper, timed, target: float, inclusive: bool = False) -> None:
    """Advance to every timed writer's times before ``target`` (at or before, ``inclusive``), in
    time order, and let it write there."""
    while timed:
        w = min(timed, key=lambda w: w.next_time())
        t = w.next_time()
        if t > target or (t == target and not inclusive):
            return
        stepper.advance(t)
        w.write(stepper)
