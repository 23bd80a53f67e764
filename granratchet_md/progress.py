"""Progress of a long loop, reported on stderr: a bar on a terminal, log lines elsewhere.

On a terminal at least ``MIN_COLUMNS`` wide the report is a tqdm bar. Anywhere else (stderr
redirected to a file or a pipe, a batch job, a terminal too narrow for a bar) it is one line
every ``LOG_EVERY`` wall seconds, and a last one at the end of a report that printed any:

    edmd: t = 1.2e+04 / 2.2e+04 (55%), 3.1e+05 coll/s, 0:00:42 elapsed, ETA 0:00:34

``enabled=False`` reports nothing (sweep workers, ``--quiet``).
"""

from __future__ import annotations

import datetime
import os
import sys
import time

#: seconds between two log lines
LOG_EVERY = 10.0
#: narrower terminals get log lines instead of a bar
MIN_COLUMNS = 40


def _columns(stream) -> int:
    try:
        return os.get_terminal_size(stream.fileno()).columns
    except (AttributeError, OSError, ValueError):
        return 0


def use_bar(stream) -> bool:
    """Whether ``stream`` is a terminal wide enough for a bar."""
    try:
        tty = stream.isatty()
    except (AttributeError, ValueError):
        return False
    return bool(tty) and _columns(stream) >= MIN_COLUMNS


def _clock(seconds: float) -> str:
    return str(datetime.timedelta(seconds=round(max(seconds, 0.0))))


class Progress:
    """Reports ``done`` out of ``total`` (simulation time, points, ...) with a free-text status.

    ``update(done, status)`` sets the absolute position; ``close()`` ends the report.
    """

    def __init__(self, total: float, *, initial: float = 0.0, label: str = "", unit: str = "t",
                 enabled: bool | None = None, stream=None):
        self.total, self.label, self.unit = float(total), label, unit
        self.stream = sys.stderr if stream is None else stream
        self.done = self.start = float(initial)
        self.status = ""
        self.wall0 = self.last_log = time.perf_counter()
        self.bar = None
        self.log = enabled is not False and not use_bar(self.stream)
        if enabled is not False and not self.log:
            from tqdm import tqdm

            fmt = "{l_bar}{bar}| " + ("t={n:.4g}/{total:.4g} " if unit == "t" else "{n:g}/{total:g} ") \
                + "[{elapsed}<{remaining}{postfix}]"
            self.bar = tqdm(total=self.total, initial=self.done, desc=label, unit=unit, file=self.stream,
                            dynamic_ncols=True, bar_format=fmt)

    def update(self, done: float, status: str = "") -> None:
        """Move to ``done`` with ``status`` (e.g. "3.1e+05 coll/s")."""
        step, self.done, self.status = done - self.done, float(done), status
        if self.bar is not None:
            self.bar.set_postfix_str(status, refresh=False)
            self.bar.update(step)
        elif self.log and time.perf_counter() - self.last_log >= LOG_EVERY:
            self._line()

    def write(self, message: str) -> None:
        """A message that does not break the bar."""
        if self.bar is not None:
            self.bar.write(message, file=self.stream)
        else:
            print(message, file=self.stream, flush=True)

    def _line(self) -> None:
        now = time.perf_counter()
        self.last_log = now
        elapsed = now - self.wall0
        fraction = self.done / self.total if self.total > 0 else 1.0
        rate = (self.done - self.start) / elapsed if elapsed > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else float("nan")
        where = (f"t = {self.done:.4g} / {self.total:.4g}" if self.unit == "t"
                 else f"{self.done:g} / {self.total:g} {self.unit}s")
        parts = [f"{where} ({fraction:.0%})"] + ([self.status] if self.status else [])
        parts.append(f"{_clock(elapsed)} elapsed")
        if self.done < self.total:
            parts.append(f"ETA {_clock(eta)}" if eta == eta else "ETA ?")
        print(f"{self.label}: " + ", ".join(parts), file=self.stream, flush=True)

    def close(self) -> None:
        """End the report (a log report that lasted ``LOG_EVERY`` ends with a last line)."""
        if self.bar is not None:
            self.bar.close()
        elif self.log and time.perf_counter() - self.wall0 >= LOG_EVERY:
            self._line()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
