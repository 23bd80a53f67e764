"""The chunked run loop shared by the simulation engines.

A *stepper* owns an engine's state (plain numpy arrays) and advances it with numba kernels:

* ``stepper.time``: current simulation time;
* ``stepper.advance(t_target)``: process everything up to ``t_target`` without altering the
  state at the stop, so the chunking never changes the trajectory;
* ``stepper.counters()``: dict with at least ``"events"`` and ``"collisions"``;
* ``stepper.get_state()`` / ``stepper.set_state(state)``: the exact state (including RNG
  state and the logs so far) as a dict of numpy arrays.

:func:`drive` runs, in this order, for each chunk: ``advance`` to the next multiple of
``chunk_time`` (capped at ``t_end``); report progress (:class:`granratchet_md.progress.Progress`:
simulation time, collisions/s, ETA; a bar on a terminal, a line every 10 s elsewhere); write the checkpoint if ``checkpoint_every`` wall seconds have passed; stop if Ctrl-C was
pressed. A first Ctrl-C finishes the current chunk, writes the checkpoint and returns with
``interrupted=True`` (the caller then builds a partial result); a second one aborts at once.
Checkpoints are ``.npz`` files written to a temporary name and renamed, so a killed process
leaves either the previous or the new checkpoint, never a torn one. If ``checkpoint`` exists when
:func:`drive` starts, the run resumes from it bit-identically.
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


def drive(stepper, t_end: float, *, chunk_time: float, progress=None, checkpoint=None,
          meta: dict | None = None, checkpoint_every: float = 60.0, label: str = "",
          until=None) -> DriveOutcome:
    """Advance ``stepper`` to ``t_end`` in chunks; see the module docstring for the order of things.

    ``meta`` identifies the run (spec hash, engine, seed, state layout: each engine's
    ``checkpoint_meta``); a checkpoint whose meta differs is refused with
    :class:`CheckpointMismatch`. ``until(stepper) -> (done, status)``, if given, is asked after
    every chunk: ``done`` ends the run there (``DriveOutcome.stopped``), ``status`` joins the
    progress report (a pure function of the state, so a resumed run stops where it would have).
    """
    meta = dict(meta or {})
    resumed = False
    if checkpoint is not None and Path(checkpoint).exists():
        state, saved = load_checkpoint(checkpoint)
        if saved != meta:
            raise CheckpointMismatch(f"checkpoint {checkpoint} was written for {saved}, not {meta}")
        stepper.set_state(state)
        resumed = True
    stop = threading.Event()
    previous = None

    def on_sigint(signum, frame):
        if stop.is_set():
            raise KeyboardInterrupt
        stop.set()
        print("\ninterrupt: finishing the current chunk (Ctrl-C again to abort)", file=sys.stderr)

    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGINT, on_sigint)
    report = Progress(t_end, initial=stepper.time, label=label, enabled=progress)
    wall0 = last_save = time.perf_counter()
    last_wall, last_coll = wall0, stepper.counters()["collisions"]
    stopped = bool(resumed and until is not None and until(stepper)[0])   # a run that had stopped
    try:
        while stepper.time < t_end and not stop.is_set() and not stopped:
            target = min(t_end, (math.floor(stepper.time / chunk_time + 1e-9) + 1) * chunk_time)
            stepper.advance(target)
            now = time.perf_counter()
            coll = stepper.counters()["collisions"]
            status = f"{(coll - last_coll) / max(now - last_wall, 1e-9):.3g} coll/s"
            if until is not None:
                stopped, extra = until(stepper)
                status = f"{status}, {extra}" if extra else status
            report.update(stepper.time, status)
            last_wall, last_coll = now, coll
            if checkpoint is not None and (now - last_save >= checkpoint_every or stop.is_set()):
                save_checkpoint(checkpoint, stepper.get_state(), meta)
                last_save = now
    finally:
        report.close()
        if previous is not None:
            signal.signal(signal.SIGINT, previous)
    if checkpoint is not None:
        save_checkpoint(checkpoint, stepper.get_state(), meta)
    return DriveOutcome(interrupted=stop.is_set(), wall_seconds=time.perf_counter() - wall0, resumed=resumed,
                        stopped=stopped)
