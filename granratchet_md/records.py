"""What the simulations record while they run: the object's collision log and the gas samples.

Both are rows of float64 columns that a numba kernel appends to a :class:`RowBuffer`; their
column names and types are the two dtypes below. The observables
(:mod:`granratchet_md.observables`) read the log's rows as the kernel wrote them (no copy: an
interval of 1024 test objects logs ~400 collisions) and the samples as structured records
(:meth:`RowBuffer.take`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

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
#: the sides of the contact layer: the flat faces with outward normal n_x < 0 and n_x >= 0
LAYER_SIDES = ("left", "right")
#: per side, the sums over the disks of the contact layer at a sample (EDMD, which knows every
#: position): the disks whose centre lies in the rectangle of thickness h over a flat face
#: (``inner``: 0 <= s < h from the contact surface; ``outer``: h <= s < 2 h), and over the inner
#: ones their velocity sums, their relative normal velocity (v - V e_x).n (outward > 0) and the
#: number of them leaving the face ((v - V e_x).n > 0)
LAYER_FIELDS = ("inner", "outer", "vx", "vy", "v2", "vn", "leaving")
#: EDMD's gas sample: SAMPLE_DTYPE's columns, then ``layer_<side>_<field>`` (float64)
LAYER_SAMPLE_DTYPE = np.dtype(SAMPLE_DTYPE.descr + [(f"layer_{side}_{field}", "f8") for side in LAYER_SIDES
                                                    for field in LAYER_FIELDS])
#: the first layer column of a LAYER_SAMPLE_DTYPE row; side k's field f is column
#: ``LAYER_COLUMN + k * len(LAYER_FIELDS) + f``
LAYER_COLUMN = len(SAMPLE_DTYPE.names)
(LAYER_INNER, LAYER_OUTER, LAYER_VX, LAYER_VY, LAYER_V2, LAYER_VN, LAYER_LEAVING) = range(len(LAYER_FIELDS))


def gas_samples(samples) -> np.ndarray:
    """The SAMPLE_DTYPE columns of gas samples of any sample dtype that holds them (``samples``
    itself when it is of SAMPLE_DTYPE already, else a copy)."""
    samples = np.asarray(samples)
    if samples.dtype == SAMPLE_DTYPE:
        return samples
    out = np.empty(samples.shape, SAMPLE_DTYPE)
    for name in SAMPLE_DTYPE.names:
        out[name] = samples[name]
    return out


@njit(cache=True, _nrt=False)
def _fill_records(rows, out_f, out_i, is_int):
    """Copy ``rows`` (n, columns) into the float64 and int64 views ``out_f``, ``out_i`` of one
    structured array: column c goes to ``out_i`` (truncated to an integer) where ``is_int[c]``."""
    for r in range(rows.shape[0]):
        for c in range(rows.shape[1]):
            if is_int[c]:
                out_i[r, c] = np.int64(rows[r, c])
            else:
                out_f[r, c] = rows[r, c]


def as_records(rows, dtype: np.dtype) -> np.ndarray:
    """Float64 rows (n, columns) as a new structured array of ``dtype`` (fields of 8 bytes,
    float64 or int64, in column order): what ``numpy.lib.recfunctions.unstructured_to_structured``
    gives, in one compiled pass."""
    dtype = np.dtype(dtype)
    rows = np.ascontiguousarray(rows, dtype=np.float64).reshape(-1, len(dtype.names))
    if any(dtype[name].itemsize != 8 or dtype[name].kind not in "fi" for name in dtype.names):
        raise TypeError(f"as_records needs float64 and int64 fields, got {dtype}")
    out = np.empty(len(rows), dtype)
    columns = rows.shape[1]
    is_int = np.array([dtype[name].kind == "i" for name in dtype.names])
    _fill_records(rows, out.view(np.float64).reshape(-1, columns), out.view(np.int64).reshape(-1, columns), is_int)
    return out


def log_rows(log) -> np.ndarray:
    """A collision log as the float64 rows (n, columns) kernels write (:data:`COLLISION_LOG_DTYPE`'s
    columns ``LOG_*``, integers as floats): ``log`` itself when it is such rows already, else a
    copy of the structured array's fields (the inverse of :func:`as_records`)."""
    log = np.asarray(log)
    columns = len(COLLISION_LOG_DTYPE.names)
    if log.dtype.names is None:
        return np.ascontiguousarray(log, dtype=np.float64).reshape(-1, columns)
    rows = np.empty((len(log), columns))
    for c, name in enumerate(COLLISION_LOG_DTYPE.names):
        rows[:, c] = log[name]
    return rows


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
        return as_records(self.array[: self.n], self.dtype)

    def take(self, n: int) -> np.ndarray:
        """Remove the first ``n`` rows in use and return them as :meth:`records` would."""
        rows = as_records(self.array[:n], self.dtype)
        self.drop(n)
        return rows

    def drop(self, n: int) -> None:
        """Remove the first ``n`` rows in use; the rest move to the front (the kernel then
        appends after them)."""
        rest = self.n - n
        self.array[:rest] = self.array[n: self.n].copy()
        self.n = rest
