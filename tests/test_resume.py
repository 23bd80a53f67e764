"""Resuming a run mid-way (both simulations): from a checkpoint written part-way, and after a
real Ctrl-C (SIGINT) into a real ``granratchet run`` process. A resumed run must give the
bit-identical summary and collision log of an uninterrupted run; a checkpoint of another state
layout is refused."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

import dsmc
from granratchet_md import edmd
from granratchet_md.driver import CheckpointMismatch, load_checkpoint, save_checkpoint
from granratchet_md.results import SUMMARY_KEYS, RunResult
from granratchet_md.simulation import checkpoint_meta
from granratchet_md.spec import load_spec

REPO = Path(__file__).resolve().parents[1]
ENGINES = {"edmd": (edmd.run, edmd.Stepper), "dsmc": (dsmc.run, dsmc.Stepper)}
#: numbers that must agree bit for bit (the wall time is the only summary key that may differ)
SAME = [k for k in SUMMARY_KEYS if k != "wall_seconds"]


def object_bath_spec(engine, **overrides):
    d = {"gas": {"n_disks": 300, "packing_fraction": 0.05, "restitution": 0.9},
         "bath": {"relaxation_time": 30.0},
         "object": {"shape": "triangle", "side": 5.0, "mass_ratio": 0.2,
                    "restitution_left": 1.0, "restitution_right": 0.4},
         "run": {"duration": 300.0 if engine == "edmd" else 3000.0, "equilibration": 40.0,
                 "sample_interval": 1.0, "seed": 17}}
    spec = load_spec(d)
    return spec.replace(overrides) if overrides else spec


def assert_same_run(a: RunResult, b: RunResult):
    for key in SAME:
        assert a.summary[key] == b.summary[key], key
    np.testing.assert_array_equal(a.collision_log, b.collision_log)
    for key in ("time", "T_g"):
        np.testing.assert_array_equal(a.series[key], b.series[key], err_msg=key)


# ------------------------------------------------------------------ checkpoint written mid-run
@pytest.mark.parametrize("where", ["equilibration", "window"])
@pytest.mark.parametrize("engine", list(ENGINES))
def test_run_resumes_mid_run_from_a_checkpoint(engine, where, tmp_path):
    """A stepper advanced part-way (inside the equilibration or the measured window, off any
    chunk boundary) writes a checkpoint; ``run(..., checkpoint=path)`` picks it up and gives the
    uninterrupted run's numbers bit for bit."""
    run, Stepper = ENGINES[engine]
    spec = object_bath_spec(engine)
    full = run(spec, progress=False, keep_logs=True)
    t_eq = spec.run.equilibration
    t_stop = 0.53 * t_eq if where == "equilibration" else t_eq + 0.61 * spec.run.duration
    part = Stepper(spec, spec.run.seed)
    part.advance(t_stop)
    assert part.counters()["object_collisions"] > 0
    path = tmp_path / f"{engine}.ckpt.npz"
    save_checkpoint(path, part.get_state(), checkpoint_meta(engine, spec, spec.run.seed, Stepper.STATE_LAYOUT,
                                                                 keep_logs=True))
    resumed = run(spec, progress=False, checkpoint=path, keep_logs=True)
    assert resumed.diagnostics["resumed"] and not full.diagnostics["resumed"]
    assert_same_run(resumed, full)
    assert len(full.collision_log) > 100
    state, _ = load_checkpoint(path)                    # the final checkpoint is the full run's end
    assert float(state["time"] if engine == "edmd" else state["sc"][0]) == spec.run.equilibration + spec.run.duration


def test_dsmc_checkpoint_of_another_state_layout_is_refused(tmp_path):
    """As for EDMD (tests/test_edmd_engine.py): a checkpoint whose state layout differs is refused,
    so one written by another layout is never misread."""
    spec = object_bath_spec("dsmc", **{"run.duration": 300.0})
    path = tmp_path / "dsmc.npz"
    dsmc.run(spec, progress=False, checkpoint=path)
    state, meta = load_checkpoint(path)
    assert meta == checkpoint_meta("dsmc", spec, spec.run.seed, dsmc.Stepper.STATE_LAYOUT)
    save_checkpoint(path, state, dict(meta, state_layout=dsmc.Stepper.STATE_LAYOUT - 1))
    with pytest.raises(CheckpointMismatch, match="state_layout"):
        dsmc.run(spec, progress=False, checkpoint=path)
    save_checkpoint(path, state, dict(meta, seed=meta["seed"] + 1))   # and another seed
    with pytest.raises(CheckpointMismatch, match="seed"):
        dsmc.run(spec, progress=False, checkpoint=path)


# ------------------------------------------------------------------ a real Ctrl-C
#: chunks of the CLI runs: the interrupt lands in the first, leaving the rest to resume
CLI_CHUNKS = {"edmd": 6, "dsmc": 6}
#: only guards against a hung process; the test waits on events, not on this clock
SAFETY_TIMEOUT = 300.0
#: the child: the real ``granratchet run`` command, with one more chunk writer that, after the
#: first chunk, says so on stderr and waits until the parent has delivered Ctrl-C (so the signal
#: lands at a known place whatever the machine's speed)
PAUSING_CLI = """
import sys, time
from pathlib import Path
import granratchet_md.simulation as simulation
from granratchet_md.cli import main
from granratchet_md.driver import Writer

class PauseAfterTheFirstChunk(Writer):
    chunks = 0
    def write(self, stepper, note=""):
        self.chunks += 1
        if self.chunks == 1:
            print(f"PAUSED at t={stepper.time!r}", file=sys.stderr, flush=True)
            while not Path(sys.argv[1]).exists():
                time.sleep(0.01)

drive = simulation.drive
simulation.drive = lambda *a, writers=(), **k: drive(*a, writers=[*writers, PauseAfterTheFirstChunk()], **k)
sys.exit(main(sys.argv[2:]))
"""


def cli_spec(engine, tmp_path):
    """A spec file whose run takes CLI_CHUNKS chunks (a weak bath: few kick events per chunk)."""
    _, Stepper = ENGINES[engine]
    spec = object_bath_spec(engine, **{"bath.relaxation_time": 500.0, "run.equilibration": 10.0,
                                       "run.sample_interval": 10.0})
    chunk = Stepper(spec.replace("run.duration", 1e9), spec.run.seed).chunk_time()   # DSMC: capped at t_end
    dt = spec.run.sample_interval            # a whole number of samples: the window ends at t_end
    spec = spec.replace("run.duration", dt * round(CLI_CHUNKS[engine] * chunk / dt))
    path = tmp_path / f"{engine}.toml"
    path.write_text(spec.to_toml())
    return path, load_spec(path), chunk


def cli_command(spec_path, engine, checkpoint, out):
    return ["-m", "granratchet_md.cli", "run", str(spec_path), "--engine", engine, "--json",
            "--checkpoint", str(checkpoint), "--out", str(out)]


def cli_env():
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))


def run_and_interrupt(args, go: Path):
    """Start the pausing CLI with ``args``, wait until it has finished its first chunk, send
    SIGINT, wait until its handler has answered, let it go on; collect (status, stdout, stderr,
    the time of the pause)."""
    proc = subprocess.Popen([sys.executable, "-c", PAUSING_CLI, str(go), *args[2:]], stdin=subprocess.DEVNULL,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=cli_env(), cwd=REPO)
    stdout = []
    reader = threading.Thread(target=lambda: stdout.append(proc.stdout.read()), daemon=True)
    reader.start()
    err, paused = [], None
    try:
        for line in iter(proc.stderr.readline, b""):
            err.append(line)
            if line.startswith(b"PAUSED at t="):
                paused = float(line.split(b"=")[1])
                proc.send_signal(signal.SIGINT)
            elif line.startswith(b"interrupt: finishing the current chunk"):
                go.touch()
        status = proc.wait(timeout=SAFETY_TIMEOUT)
        reader.join(timeout=SAFETY_TIMEOUT)
    finally:
        if proc.poll() is None:
            proc.kill()
    text = b"".join(err).decode(errors="replace")
    assert paused is not None, f"the run never paused after its first chunk: {text[-2000:]}"
    return status, stdout[0].decode(), text, paused


@pytest.mark.parametrize("engine", list(ENGINES))
def test_sigint_into_a_real_run_then_rerun_resumes_bit_identically(engine, tmp_path):
    spec_path, spec, chunk = cli_spec(engine, tmp_path)
    t_end = spec.run.equilibration + spec.run.duration
    ck, out = tmp_path / "run.ckpt.npz", tmp_path / "run.h5"
    cmd = cli_command(spec_path, engine, ck, out)
    status, stdout, stderr, paused = run_and_interrupt(cmd, tmp_path / "go")

    # Ctrl-C: the chunk is finished, the partial result printed (one JSON object) and written
    assert status == 130, stderr[-2000:]
    assert "interrupt: finishing the current chunk" in stderr
    partial = json.loads(stdout)                       # exactly one JSON object on stdout
    assert partial["diagnostics"]["interrupted"] is True and partial["diagnostics"]["resumed"] is False
    assert ck.exists() and out.exists()
    state, meta = load_checkpoint(ck)
    assert meta == checkpoint_meta(engine, spec, spec.run.seed, ENGINES[engine][1].STATE_LAYOUT, keep_logs=True)
    t_ck = float(state["time"])
    # stopped at the end of the first chunk, where it paused, far from the end of the run
    assert t_ck == paused == chunk < t_end - chunk / 2
    assert spec.run.equilibration < partial["duration"] + spec.run.equilibration <= t_ck

    # the same command again: resumes and finishes
    again = subprocess.run([sys.executable, *cmd], stdin=subprocess.DEVNULL, capture_output=True, text=True,
                           env=cli_env(), cwd=REPO, timeout=SAFETY_TIMEOUT)
    assert again.returncode == 0, again.stderr[-2000:]
    resumed = json.loads(again.stdout)
    assert resumed["diagnostics"]["resumed"] is True and resumed["diagnostics"]["interrupted"] is False

    # an uninterrupted run from scratch (in this process)
    scratch = ENGINES[engine][0](spec, progress=False, keep_logs=True)
    reference = json.loads(scratch.to_json())
    assert resumed["duration"] == spec.run.duration
    for key in SAME:
        assert resumed[key] == reference[key], key
    assert resumed["seed"] == reference["seed"]
    work = "events" if engine == "edmd" else "candidates"
    assert partial[work] < reference[work]
    stored = RunResult.read_h5md(out)
    np.testing.assert_array_equal(stored.collision_log, scratch.collision_log)
    assert len(scratch.collision_log) > 1000
