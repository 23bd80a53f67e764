"""What the simulations record while they run: the object's collision log and the gas samples.

Both are rows of float64 columns that a numba kernel appends to a :class:`RowBuffer`; their
column names and types are the two dtypes below, and the structured views of
:meth:`RowBuffer.records` are what the observables (:mod:`granratchet_md.observables`) read.
"""

from __future__ import annotations

import numpy as np
from numpy.lib.recfunctions import unstructured_to_structured

#: one row per object-disk collision: time, the object's velocity before and after, the
#: contact normal (outward from the object), the disk's index, u = the disks' mean x-velocity
#: just before the collision, the object's index (test objects; 0 for one object), whether
#: the disk's previous collision was with this object (1) or not (0: with a disk, or none), and
#: the approach speed -(v - V e_x).n > 0 of the disk towards the surface just before it
COLLISION_LOG_DTYPE = np.dtype([("time", "f8"), ("V_before", "f8"), ("V_after", "f8"),
                                ("normal_x", "f8"), ("normal_y", "f8"), ("disk", "i8"), ("u", "f8"),
                                ("object", "i8"), ("recollision", "i8"), ("approach_speed", "f8")])
#: the columns of a log row, as kernels write them
(LOG_TIME, LOG_V_BEFORE, LOG_V_AFTER, LOG_NX, LOG_NY, LOG_DISK, LOG_U, LOG_OBJECT,
 LOG_RECOLLISION, LOG_APPROACH) = range(10)
#: gas sample at one time: velocity sums over disks, the cumulative disk-disk collision count,
#: and the variance of sum_vx given the engine's state (DSMC's sums are conditional expectations
#: given its lazily updated bath: the noise not yet drawn; 0 in EDMD, which knows every velocity)
SAMPLE_DTYPE = np.dtype([("time", "f8"), ("sum_vx", "f8"), ("sum_vy", "f8"), ("sum_v2", "f8"),
                         ("n_dd", "i8"), ("var_vx", "f8")])


class RowBuffer:
    """Rows that a kernel fills: ``array`` (capacity x columns, float64) and ``n`` rows in use.

    A kernel writes rows ``n, n+1, ...`` and reports when ``array`` is full; :meth:`grow` doubles
    the capacity, keeping the rows, so the kernel can go on where it stopped.
    """

    def __init__(self, dtype: np.dtype, capacity: int = 1024):
        self.dtype = np.dtype(dtype)
        self.array = np.zeros((capacity, len(self.dtype.names)))
        self.n = 0

    def grow(self) -> None:
        """Double the capacity."""
        bigger = np.zeros((2 * len(self.array), self.array.shape[1]))
        bigger[: self.n] = self.array[: self.n]
        self.array = bigger

    def raw(self) -> np.ndarray:
        """A copy of the rows in use (the buffer's part of an exact checkpoint)."""
        return self.array[: self.n].copy()

    def restore(self, rows) -> None:
        """Set the rows in use to ``rows`` (from :meth:`raw`)."""
        rows = np.asarray(rows, dtype=float).reshape(-1, self.array.shape[1])
        self.array = np.zeros((max(len(self.array), 2 * len(rows)), rows.shape[1]))
        self.array[: len(rows)] = rows
        self.n = len(rows)

    def records(self) -> np.ndarray:
        """The rows in use as a structured array of ``dtype`` (a copy)."""
        return unstructured_to_structured(self.array[: self.n], self.dtype, copy=True)

    def take(self, n: int) -> np.ndarray:
        """Remove the first ``n`` rows in use and return them as :meth:`records` would; the
        rest move to the front (the kernel then appends after them)."""
        rows = unstructured_to_structured(self.array[:n], self.dtype, copy=True)
        rest = self.n - n
        self.array[:rest] = self.array[n: self.n].copy()
        self.n = rest
        return rows
