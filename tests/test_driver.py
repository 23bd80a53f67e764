"""The chunked driver: chunking never changes a trajectory, neither do writers (timed or per
chunk), checkpoints resume bit-identically with the writers' state, Ctrl-C stops cleanly between
chunks."""

import signal
import threading

import numpy as np
import pytest
from numba import njit

from granratchet_md import rng
from granratchet_md.driver import (Checkpoint, CheckpointMismatch, FrameWriter, Writer, drive, load_checkpoint,
                                 take_targets)


@njit(cache=True)
def _walk(x, state, t_next, t_target, dt):
    """Jumps of a random walk at times t_next, t_next + dt, ... up to t_target."""
    n = 0
    while t_next[0] <= t_target:
        x[0] += rng.normal(state)
        t_next[0] += dt * (0.5 + rng.uniform(state))
        n += 1
    return n


class Walk:
    """A minimal stepper: a random walk with random jump times."""

    def __init__(self, seed, interrupt_at=None):
        self.x = np.zeros(1)
        self.t_next = np.array([0.0])
        self.state = rng.seed_state(seed)
        self.time = 0.0
        self.n = 0
        self.interrupt_at = interrupt_at

    def advance(self, t_target):
        self.n += _walk(self.x, self.state, self.t_next, t_target, 0.37)
        self.time = t_target
        if self.interrupt_at is not None and self.time >= self.interrupt_at:
            self.interrupt_at = None
            # to the main thread itself: a process-directed signal may land on another thread
            # (e.g. a BLAS worker) and reach Python only after the next chunk on a loaded machine
            signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)

    def counters(self):
        return {"events": self.n, "collisions": self.n}

    def frame(self):
        return {"disks": self.x.reshape(1, 1).copy(), "object": None}

    def get_state(self):
        return {"x": self.x.copy(), "t_next": self.t_next.copy(), "rng": self.state.copy(),
                "time": np.array(self.time), "n": np.array(self.n)}

    def set_state(self, s):
        self.x[:], self.t_next[:], self.state[:] = s["x"], s["t_next"], s["rng"]
        self.time, self.n = float(s["time"]), int(s["n"])


class Times(Writer):
    """A chunk writer that records the times it was called at."""

    def __init__(self):
        self.seen = []

    def write(self, stepper, note=""):
        self.seen.append(stepper.time)


def test_chunking_and_writers_do_not_change_the_trajectory():
    a, b = Walk(1), Walk(1)
    frames, chunks = FrameWriter(3.0), Times()
    drive(a, 50.0, chunk_time=1.0)
    drive(b, 50.0, chunk_time=7.3, writers=[frames, chunks])
    assert a.x[0] == b.x[0] and a.n == b.n and a.time == b.time == 50.0
    assert chunks.seen == [7.3 * k for k in range(1, 7)] + [50.0]       # after every chunk
    assert frames.time == [3.0 * k for k in range(17)]                 # every multiple of 3 up to 50
    c = Walk(1)
    drive(c, 3.0 * 7, chunk_time=100.0)                                # the walk at the frame's time
    assert frames.frames()["disks"][7, 0, 0] == c.x[0] and frames.frames()["object"] is None


def test_resume_from_checkpoint_is_bit_identical_with_the_writers_state(tmp_path):
    ck = tmp_path / "run.ck"
    meta = {"spec_hash": "abc", "engine": "walk", "seed": 1}
    first, frames = Walk(1), FrameWriter(4.0)
    drive(first, 20.0, chunk_time=2.0, checkpoint=Checkpoint(ck, meta), writers=[frames])
    resumed, more = Walk(99), FrameWriter(4.0)   # different seed: everything must come from the checkpoint
    out = drive(resumed, 50.0, chunk_time=2.0, checkpoint=Checkpoint(ck, meta), writers=[more])
    straight, all_frames = Walk(1), FrameWriter(4.0)
    drive(straight, 50.0, chunk_time=2.0, writers=[all_frames])
    assert out.resumed and resumed.x[0] == straight.x[0] and resumed.n == straight.n
    assert np.array_equal(resumed.state, straight.state)
    assert np.array_equal(more.frames()["disks"], all_frames.frames()["disks"]) and len(more.time) == 13
    state, saved = load_checkpoint(ck)
    assert saved == meta and float(state["time"]) == 50.0 and "frames.time" in state
    with pytest.raises(CheckpointMismatch):
        drive(Walk(1), 60.0, chunk_time=2.0, checkpoint=Checkpoint(ck, {**meta, "seed": 2}))


def test_ctrl_c_stops_between_chunks_and_the_run_can_resume(tmp_path, capsys):
    ck = tmp_path / "run.ck"
    walk = Walk(5, interrupt_at=10.0)
    before = signal.getsignal(signal.SIGINT)   # SIG_IGN in a background job, the default otherwise
    out = drive(walk, 40.0, chunk_time=1.0, checkpoint=Checkpoint(ck, {}))
    assert out.interrupted and walk.time == 10.0
    assert "interrupt" in capsys.readouterr().err
    assert signal.getsignal(signal.SIGINT) is before  # handler restored
    drive(walk2 := Walk(0), 40.0, chunk_time=1.0, checkpoint=Checkpoint(ck, {}))
    straight = Walk(5)
    drive(straight, 40.0, chunk_time=1.0)
    assert walk2.x[0] == straight.x[0]


def test_window_takes_inside_chunks_change_no_number(monkeypatch):
    """DSMC test objects taken by the window in steps inside the chunks (:func:`take_targets`,
    a step of ~50 logged collisions here) and once per chunk give bit-identical summaries, P(V),
    W and counters."""
    import dsmc.stepper
    from granratchet_md.engines import get_engine
    from granratchet_md.spec import Spec

    from .conftest import small_dict

    spec = Spec.from_dict(small_dict(**{"dsmc.test_objects": 8, "run.duration": 400.0}))
    results = []
    for rows in (50, 1e12):
        monkeypatch.setattr(dsmc.stepper, "TAKE_ROWS", rows)
        t_end = spec.run.equilibration + spec.run.duration
        targets = list(take_targets(dsmc.stepper.Stepper(spec), t_end))
        assert targets[-1] == t_end and (len(targets) > 10 if rows == 50 else len(targets) == 1)
        results.append(get_engine("dsmc")(spec, progress=False))
    stepped, whole = results
    assert {k: v for k, v in stepped.summary.items() if k != "wall_seconds"} == \
        {k: v for k, v in whole.summary.items() if k != "wall_seconds"}
    np.testing.assert_array_equal(stepped.p_V.density, whole.p_V.density)
    np.testing.assert_array_equal(stepped.W.counts, whole.W.counts)
    assert stepped.diagnostics["counters"] == whole.diagnostics["counters"]
