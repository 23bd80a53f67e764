"""The stepper contract: what every simulation engine shares, and the few things each supplies.

A stepper owns one engine's state (a namedtuple of plain numpy arrays) and advances it with the
engine's compiled kernel. :class:`Stepper` owns, the same way for every engine:

* the seed (``run.seed`` unless given) and the body (:class:`granratchet_md.geometry.Body`);
* ``time``, the simulation time every event before which is done;
* the collision log and the gas samples (:class:`granratchet_md.records.RowBuffer`) and their
  growth when a kernel reports a full buffer;
* the checkpoint: ``get_state()`` / ``set_state()`` copy the arrays the engine declares in
  ``CHECKPOINT_ARRAYS``, the buffers and ``time``, so a restored stepper continues bit-identically;
* the measured window (:meth:`measured`): the kernels record collisions and samples from
  ``run.equilibration`` on, and the object's velocity at that time.

An engine subclass supplies its layout and its kernel:

* ``STATE_LAYOUT`` (the version of its checkpoint layout) and ``CHECKPOINT_ARRAYS``;
* ``LOG_FILL`` / ``SAMPLE_FILL``: the slots of ``state.cnt`` where its kernel keeps the rows of
  the log in use and the index of the next sample; ``SAMPLE_BASE``: the slot holding the index
  of the sample in row 0 of the sample buffer (:meth:`take_measured` drains the buffers);
* :meth:`initial_state`, :meth:`run_kernel` (one kernel call, returning a status below),
  :meth:`window_start_velocities`, :meth:`chunk_time`, :meth:`counters`, :meth:`diagnostics`;
  optionally :meth:`check` (after every advance), :meth:`nonfinite_cause`, :meth:`frame` and
  :meth:`take_time`.

Every kernel returns one of the status codes below and keeps the fill levels of the log and the
samples in ``state.cnt``; it never raises: a non-finite velocity is reported as ``NONFINITE``,
and :meth:`advance` raises the error in Python, naming its cause. A kernel stopping anywhere
leaves a state from which the next call continues the same trajectory.
"""

from __future__ import annotations

import math

import numpy as np

from .geometry import Body
from .reductions import column_means, mean
from .records import COLLISION_LOG_DTYPE, LOG_TIME, SAMPLE_DTYPE, RowBuffer

#: kernel status codes: the target time reached; the log or the samples full (the stepper grows
#: them and calls again); a non-finite velocity met (the stepper raises FloatingPointError)
REACHED, LOG_FULL, SAMPLES_FULL, NONFINITE = 0, 1, 2, 3


def resolve_seed(spec, seed) -> int:
    """The seed of every random stream of a run: ``seed``, or ``run.seed`` when None."""
    return spec.run.seed if seed is None else int(seed)


class Stepper:
    """One engine's state and its kernel, driven in chunks (module docstring: the contract)."""

    #: version of the engine's checkpoint layout (a checkpoint of another one is refused)
    STATE_LAYOUT: int = 0
    #: the fields of the state a checkpoint holds (the rest is constant for a spec and seed)
    CHECKPOINT_ARRAYS: tuple = ()
    #: slots of ``state.cnt``: the log's rows in use, the next sample, the sample in row 0
    LOG_FILL: int = 0
    SAMPLE_FILL: int = 0
    SAMPLE_BASE: int = 0
    #: the columns of the engine's gas samples (SAMPLE_DTYPE's first, in its order)
    SAMPLE_DTYPE = SAMPLE_DTYPE
    #: initial capacities of the log and the sample buffers (rows; they grow by doubling)
    LOG_ROWS = 1024
    SAMPLE_ROWS = 1024
    #: whether :meth:`frame` gives positions (position frames, ``[edmd] frame_interval``)
    HAS_POSITIONS = False

    def __init__(self, spec, seed: int | None = None):
        """``seed``: of every random stream (None: ``run.seed``)."""
        self.spec = spec
        self.seed = resolve_seed(spec, seed)
        self.body = Body.from_spec(spec)
        self.state = self.initial_state()
        self.log = RowBuffer(COLLISION_LOG_DTYPE, self.LOG_ROWS)
        self.samples = RowBuffer(self.SAMPLE_DTYPE, self.SAMPLE_ROWS)
        self.time = 0.0

    # ------------------------------------------------------------------ supplied by the engine
    def initial_state(self):
        """The engine's state at t = 0 for ``self.spec`` and ``self.seed``."""
        raise NotImplementedError

    def run_kernel(self, t_target: float) -> int:
        """One call of the engine's kernel towards ``t_target``: returns a status code."""
        raise NotImplementedError

    def window_start_velocities(self) -> np.ndarray:
        """The velocity of every object at the start of the measured window (as recorded)."""
        raise NotImplementedError

    def chunk_time(self) -> float:
        """Simulation time of one chunk of the driver (short enough for progress, Ctrl-C and
        checkpoints to come often, long enough for their cost not to matter)."""
        raise NotImplementedError

    def take_time(self) -> float:
        """Simulation time over which the window statistics should take the recorded rows
        inside a chunk (:func:`granratchet_md.driver.take_targets`), so that the kernel writes
        its log into a buffer that stays in cache; ``inf`` (the default): once per chunk."""
        return math.inf

    def counters(self) -> dict:
        """Event counts (int); ``collisions`` counts disk-disk collisions in every engine."""
        raise NotImplementedError

    def diagnostics(self) -> dict:
        """JSON-able engine facts: ``{"counters": counters(), ...}``; never changes the state."""
        raise NotImplementedError

    def check(self) -> None:
        """Checks after every :meth:`advance` (raise on a broken invariant); none by default."""

    def nonfinite_cause(self) -> str:
        """What is not finite, for the error a ``NONFINITE`` status raises."""
        return f"{type(self).__module__}: a non-finite velocity at t = {self.time}"

    def frame(self) -> dict | None:
        """Positions now, ``{"disks": (N, 2), "object": (X, Y) or None}``; None for engines
        without positions."""
        return None

    # ------------------------------------------------------------------ shared
    def velocity_kurtosis(self) -> float | None:
        """<u^4> / <u^2>^2 of the disks' velocity components about their means, now (3 for a
        Maxwellian; dimensionless); None where it is not defined (no spread: one disk)."""
        u = self.velocities()
        u = u - column_means(u)
        u2 = u * u
        second = mean(u2)
        return mean(u2 * u2) / second ** 2 if second > 0.0 else None

    def advance(self, t_target: float) -> None:
        """Run every event before simulation time ``t_target``; the state at the stop is left as
        it is, so the chunking never changes the trajectory.

        Calls the kernel until it reports ``REACHED``, growing a full buffer in between; a
        ``NONFINITE`` status raises FloatingPointError naming the cause. Then :meth:`check`.
        """
        t_target = float(t_target)
        cnt = self.state.cnt
        while True:
            status = self.run_kernel(t_target)
            self.log.n = int(cnt[self.LOG_FILL])
            self.samples.n = int(cnt[self.SAMPLE_FILL] - cnt[self.SAMPLE_BASE])
            if status == REACHED:
                break
            if status == LOG_FULL:
                self.log.grow()
            elif status == SAMPLES_FULL:
                self.samples.grow()
            elif status == NONFINITE:
                raise FloatingPointError(self.nonfinite_cause())
            else:
                raise RuntimeError(f"{type(self).__module__}: unknown kernel status {status}")
        self.time = max(self.time, t_target)
        self.check()

    def get_state(self) -> dict:
        """Exact copy of the state: the declared arrays (with the RNG state), log, samples, time."""
        state = {name: getattr(self.state, name).copy() for name in self.CHECKPOINT_ARRAYS}
        state.update(log=self.log.raw(), samples=self.samples.raw(), time=np.array(self.time))
        return state

    def set_state(self, state: dict) -> None:
        """Restore a state from :meth:`get_state` of a stepper of the same spec and seed."""
        for name in self.CHECKPOINT_ARRAYS:
            target = getattr(self.state, name)
            if state[name].shape != target.shape:
                raise ValueError(f"checkpoint array {name!r} has shape {state[name].shape}, "
                                 f"this run's has {target.shape}")
            target[...] = state[name]
        self.log.restore(state["log"])
        self.samples.restore(state["samples"])
        self.time = float(state["time"])

    def take_measured(self, consume) -> None:
        """Hand what was recorded since the last call to ``consume(rows, samples)``, then remove
        it from the buffers (so their memory does not grow with the run): every gas sample
        (``SAMPLE_DTYPE`` records), and the collisions before the last of them as the kernel's
        rows (:func:`records.log_rows`; a view of the buffer, valid during the call only); the
        later collisions stay, as they belong to the interval after it (a collision at a
        sample's time comes after the sample)."""
        cnt = self.state.cnt
        samples = self.samples.take(self.samples.n)
        cnt[self.SAMPLE_BASE] += len(samples)
        n_rows = 0
        if len(samples):
            n_rows = int(np.searchsorted(self.log.array[: self.log.n, LOG_TIME], samples["time"][-1], side="left"))
        consume(self.log.array[:n_rows], samples)
        self.log.drop(n_rows)
        cnt[self.LOG_FILL] = self.log.n

    def measured(self):
        """``(log, samples, V_start)`` in the buffers (the measured window so far, unless
        :meth:`take_measured` drained them): the object collisions
        (``COLLISION_LOG_DTYPE``), the gas samples (:attr:`SAMPLE_DTYPE`, at ``t_start + k dt``) and
        every object's V at ``t_start = run.equilibration``."""
        return self.log.records(), self.samples.records(), self.window_start_velocities()
