"""Rows that go to disk as a run proceeds: the kept collision log and series (``keep_logs``).

A :class:`Spill` appends rows of one numpy dtype to a file in the temporary directory
(``TMPDIR`` chooses the disk) and hands them back as a read-only memory map, so a run that keeps
its logs holds in memory only what the statistics need, whatever its duration. The file's name
is removed as soon as it is created: nothing is left behind when the process ends, however it
ends, and a map handed out stays valid after the spill is closed (POSIX keeps an unlinked
file's data while it is open or mapped).
"""

from __future__ import annotations

import os
import tempfile

import numpy as np


class Spill:
    """An append-only file of rows of ``dtype``; ``rows()`` maps the rows written so far."""

    def __init__(self, dtype, prefix: str = "rows"):
        self.dtype, self.prefix = np.dtype(dtype), prefix
        self._open()

    def _open(self) -> None:
        fd, path = tempfile.mkstemp(prefix=f"granratchet-{self.prefix}-", suffix=".bin")
        os.unlink(path)
        self._file = os.fdopen(fd, "w+b")
        self.count = 0

    def append(self, rows) -> None:
        """Write ``rows`` (converted to the spill's dtype) after the rows already there."""
        rows = np.ascontiguousarray(rows, dtype=self.dtype)
        if rows.size:
            self._file.write(rows.view(np.uint8))
            self.count += rows.size

    def reset(self, rows=()) -> None:
        """Drop every row (into a new file: maps handed out keep theirs), then append ``rows``
        (a checkpoint's)."""
        self._file.close()
        self._open()
        self.append(np.asarray(rows, dtype=self.dtype))

    def rows(self) -> np.ndarray:
        """The rows written so far, read-only, mapped from the file (no copy in memory)."""
        if self.count == 0:
            return np.zeros(0, self.dtype)
        self._file.flush()
        return np.memmap(self._file, dtype=self.dtype, mode="r", shape=(self.count,))

    def close(self) -> None:
        """Close the file (maps handed out stay readable; the data go with the last of them)."""
        self._file.close()

    def __del__(self):
        if hasattr(self, "_file"):
            self._file.close()
