"""Progress reports: a bar on a terminal, log lines elsewhere, nothing blank on a zero-width terminal."""

import fcntl
import io
import os
import pty
import select
import struct
import termios

import pytest

from granratchet_md import progress
from granratchet_md.progress import Progress, use_bar


def terminal(columns: int):
    """A pseudo-terminal whose slave end reports ``columns`` columns, as a text stream."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, columns, 0, 0))
    return master, os.fdopen(slave, "w")


@pytest.mark.parametrize("columns, bar", [(0, False), (20, False), (120, True)])
def test_a_bar_only_on_a_terminal_wide_enough(columns, bar):
    master, stream = terminal(columns)
    try:
        assert use_bar(stream) is bar
    finally:
        stream.close()
        os.close(master)
    assert use_bar(io.StringIO()) is False


def test_without_a_terminal_progress_is_logged_as_lines(monkeypatch):
    monkeypatch.setattr(progress, "LOG_EVERY", 0.0)
    out = io.StringIO()
    report = Progress(100.0, label="edmd", stream=out)
    for t in (25.0, 50.0, 100.0):
        report.update(t, "1.2e+05 coll/s")
    report.close()
    lines = out.getvalue().splitlines()
    assert len(lines) == 4 and all(line.startswith("edmd: t = ") for line in lines)
    assert "25 / 100 (25%)" in lines[0] and "1.2e+05 coll/s" in lines[0] and "ETA" in lines[0]
    assert "(100%)" in lines[-1] and "ETA" not in lines[-1]


def test_a_zero_width_terminal_gets_no_blank_lines(monkeypatch):
    monkeypatch.setattr(progress, "LOG_EVERY", 0.0)
    master, stream = terminal(0)
    try:
        report = Progress(10.0, label="dsmc", stream=stream)
        for t in range(1, 11):
            report.update(float(t), "x")
        report.close()
        stream.flush()
        text = ""
        while select.select([master], [], [], 0.5)[0]:   # a pty hands out what it has, in pieces
            text += os.read(master, 65536).decode()
            if text.count("\n") >= 11:
                break
    finally:
        stream.close()
        os.close(master)
    lines = text.replace("\r", "").split("\n")
    assert lines[-1] == "" and all(line.strip() for line in lines[:-1]), text
    assert len(lines) - 1 == 11


def test_disabled_progress_prints_nothing(monkeypatch):
    monkeypatch.setattr(progress, "LOG_EVERY", 0.0)
    out = io.StringIO()
    with Progress(5.0, label="x", stream=out, enabled=False) as report:
        report.update(5.0)
    assert out.getvalue() == ""


def test_a_real_run_logs_simulated_time_rate_and_eta_when_stderr_is_not_a_terminal(monkeypatch, capsys):
    """The driver reports through Progress: with stderr captured (not a terminal) a run prints
    log lines with the simulated time, the collision rate and the ETA."""
    import dsmc

    monkeypatch.setattr(progress, "LOG_EVERY", 0.0)
    dsmc.run({"gas": {"n_disks": 200, "packing_fraction": 0.05}, "bath": {"relaxation_time": 20.0},
              "run": {"duration": 200.0, "equilibration": 10.0}}, progress=None)
    lines = [line for line in capsys.readouterr().err.splitlines() if line.startswith("dsmc: t = ")]
    assert lines and "coll/s" in lines[0] and "/ 210" in lines[0]
