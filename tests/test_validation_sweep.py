"""Sweeps: seeds independent of scheduling, Dask = local pool, a SIGKILLed Dask worker or sweep
loses nothing."""

import dataclasses
import json
import os
import signal
import socket
import subprocess
import sys
import textwrap
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from granratchet_md.spec import SpecError, load_spec
from validation.runner import run_sweep
from validation.store import load_runs
from validation.identity import physics_key
from validation.sweep import load_sweep, run_seed

REPO = Path(__file__).resolve().parents[1]
#: guards only against a hang (a dead or stuck process): the tests wait on events (files that
#: mark runs done, workers that registered), never on a deadline that machine load could reach
SAFETY_TIMEOUT = 600.0


def wait_for(condition, what, procs=()):
    """Poll ``condition()`` until true; fail at once if one of ``procs`` has exited, or after
    SAFETY_TIMEOUT (a hang)."""
    start = time.monotonic()
    while not condition():
        for p in procs:
            if p.poll() is not None:
                raise AssertionError(f"{what}: process {p.args[:2]} exited with {p.returncode} first")
        if time.monotonic() - start > SAFETY_TIMEOUT:
            raise AssertionError(f"{what}: nothing after {SAFETY_TIMEOUT} s (hung?)")
        time.sleep(0.02)


def small_sweep(engines=("dsmc", "moments"), alpha=(0.3, 0.9), mass_ratios=(1.0,), replicas=2, duration=2.0e3,
                n_disks=100):
    """Small triangle systems (phi = 0.025); dsmc is seeded, moments deterministic."""
    side = 250.0 * (n_disks / 2000) ** 0.5
    base = load_spec("triangle").replace({"gas.n_disks": n_disks, "gas.box": [side, side]})
    return load_sweep({
        "name": "t", "base": base.to_dict(),
        "set": {"run.duration": duration, "run.equilibration": 200.0, "run.sample_interval": 5.0},
        "grid": {"object.restitution_right": list(alpha), "object.mass_ratio": list(mass_ratios)},
        "engines": list(engines), "replicas": replicas, "base_seed": 2024,
    })


def numbers(out_dir):
    """(spec_hash, engine, replica) -> (seed, every observable and its error), and the errors."""
    records, errors, _ = load_runs(out_dir)
    keys = ("mean_V", "mean_V_err", "T_r", "T_r_err", "xi", "T_g", "eta", "collision_rate", "events")
    return {(r.spec_hash, r.engine, r.replica): (r.seed,) + tuple(r.summary[k] for k in keys)
            for r in records}, errors


def test_seed_depends_on_point_and_replica_only():
    s1 = run_seed(7, "abc", 0)
    assert s1 == run_seed(7, "abc", 0)
    assert len({s1, run_seed(7, "abc", 1), run_seed(7, "abd", 0), run_seed(8, "abc", 0)}) == 4
    # the same spec gets the same seed whatever its position in the grid
    a = small_sweep(alpha=(0.2, 0.4), mass_ratios=(0.1, 1.0))
    b = small_sweep(alpha=(0.4, 0.2, 0.9), mass_ratios=(1.0, 0.1))
    seeds_a = {p.key: run_seed(a.base_seed, p.key, 1) for p in a.points}
    seeds_b = {p.key: run_seed(b.base_seed, p.key, 1) for p in b.points}
    assert all(seeds_b[k] == v for k, v in seeds_a.items())


def test_sweep_file_errors_are_spec_errors(tmp_path):
    with pytest.raises(SpecError, match="unknown key"):
        load_sweep({"base": "triangle", "engines": ["moments"], "grids": {}})
    with pytest.raises(SpecError, match="object.restitution_right"):
        load_sweep({"base": "triangle", "engines": ["moments"], "grid": {"object.restitution_right": [1.5]}})
    with pytest.raises(SpecError, match="engines"):
        load_sweep({"base": "triangle", "grid": {}})
    path = tmp_path / "s.toml"
    path.write_text('base = "tri.toml"\nengines = ["moments"]\n')
    with pytest.raises(SpecError):
        load_sweep(path)


def test_sweep_file_relative_base(tmp_path):
    (tmp_path / "base.toml").write_text(load_spec("triangle").to_toml())
    (tmp_path / "s.toml").write_text(textwrap.dedent("""
        base = "base.toml"
        engines = ["moments"]
        [grid]
        "object.restitution_right" = [0.3, 0.9]
        "object.mass_ratio" = [0.01, 10.0]
    """))
    sweep = load_sweep(tmp_path / "s.toml")
    assert len(sweep.points) == 4 and len(sweep.tasks()) == 4
    assert sorted(p.spec.mass_ratio for p in sweep.points) == pytest.approx([0.01, 0.01, 10.0, 10.0])


def test_failures_recorded_and_others_finish(tmp_path):
    """moments fails without a bath (the inelastic gas cools forever); the other point runs."""
    base = load_spec("triangle")
    sweep = load_sweep({"name": "f", "base": base.to_dict(), "engines": ["moments"],
                        "grid": {"bath.relaxation_time": ["inf", 137.5]}})
    with ThreadPoolExecutor(max_workers=2) as threads:
        outcome = run_sweep(sweep, tmp_path, executor=threads, progress=False)
    assert len(outcome.failed) == 1 and len(outcome.executed) == 1
    found, errors = numbers(tmp_path)
    assert len(found) == 1 and len(errors) == 1
    assert "NoStationaryGas" in errors[0]["error"] and errors[0]["traceback"]
    with ThreadPoolExecutor(max_workers=1) as threads:
        again = run_sweep(sweep, tmp_path, executor=threads, progress=False)
    assert len(again.skipped) == 1 and len(again.failed) == 1  # failures are retried, successes not


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def dask_cluster(tmp_path):
    """A real `dask scheduler` and `dask worker` (2 processes) on loopback."""
    dask = Path(sys.executable).with_name("dask")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
    logs = [open(tmp_path / f"{n}.log", "w") for n in ("scheduler", "worker")]
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--dashboard-address", ":0"], stdout=logs[0], stderr=subprocess.STDOUT,
                              env=env, cwd=tmp_path)]
    procs.append(subprocess.Popen([dask, "worker", address, "--nworkers", "2", "--nthreads", "1",
                                   "--host", "127.0.0.1", "--dashboard-address", ":0"],
                                  stdout=logs[1], stderr=subprocess.STDOUT, env=env, cwd=tmp_path))
    try:
        from distributed import Client

        def scheduler_up():
            with socket.socket() as s:
                return s.connect_ex(("127.0.0.1", port)) == 0

        wait_for(scheduler_up, "dask scheduler listening", procs)
        with Client(address, timeout=SAFETY_TIMEOUT) as client:
            wait_for(lambda: len(client.scheduler_info()["workers"]) >= 2, "2 dask workers registered", procs)
        yield address
    finally:
        try:  # a clean shutdown of scheduler and workers is much faster than SIGTERM
            from distributed import Client

            with Client(address, timeout=10) as client:
                client.shutdown()
        except OSError:
            pass
        for p in reversed(procs):
            if p.poll() is None:
                p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
        for log in logs:
            log.close()


def test_dask_cluster_gives_the_same_numbers_as_local_pool(tmp_path, dask_cluster):
    sweep = small_sweep()
    local = run_sweep(sweep, tmp_path / "local", workers=2, progress=False)
    remote = run_sweep(sweep, tmp_path / "dask", scheduler=dask_cluster, progress=False)
    assert local.ok and remote.ok and len(local.executed) == len(remote.executed) == 8
    a, _ = numbers(tmp_path / "local")
    b, _ = numbers(tmp_path / "dask")
    assert len(a) == 8 and a == b
    point = sweep.points[0].key
    assert a[(point, "dsmc", 0)] != a[(point, "dsmc", 1)]  # replicas have their own seeds
    # where each run ran is recorded: the workers are on this machine (loopback), as is the pool
    for where in ("local", "dask"):
        hosts = [json.loads(p.read_text())["host"] for p in (tmp_path / where).rglob("r*.json")
                 if not p.name.endswith(".error.json")]
        assert len(hosts) == 8 and set(hosts) == {socket.gethostname()}, (where, hosts)


def finished_runs(out_dir):
    """The .json records of finished runs under out_dir (errors excluded)."""
    return [p for p in Path(out_dir).rglob("r*.json") if not p.name.endswith(".error.json")]


def test_dask_worker_sigkilled_midway_the_sweep_completes_every_run_once(tmp_path, dask_cluster):
    """One of the two dask workers is killed (SIGKILL) while it runs a task, after a first run
    is stored: the scheduler reruns its tasks elsewhere (the nanny restarts it), the sweep
    completes with every run stored exactly once, and the numbers equal a serial run's."""
    from distributed import Client

    sweep = small_sweep(engines=("dsmc",), alpha=(0.2, 0.4, 0.6, 0.8), replicas=2, duration=4.0e4)
    out = tmp_path / "dask"
    with ThreadPoolExecutor(max_workers=1) as driver, Client(dask_cluster, timeout=SAFETY_TIMEOUT) as client:
        before = client.run(os.getpid)                    # worker address -> pid

        def executing():   # worker address -> the keys of the tasks it is running now
            return client.run(lambda dask_worker: [str(ts.key) for ts in dask_worker.state.executing])

        seen = {}

        def busy_worker():   # one snapshot: a worker that is running a task, and its tasks
            snapshot = executing()
            seen["victim"] = next((w for w, keys in snapshot.items() if keys), None)
            seen["running"] = snapshot.get(seen["victim"], [])
            return seen["victim"]

        part = driver.submit(run_sweep, sweep, out, scheduler=dask_cluster, progress=False)
        wait_for(lambda: part.done() or (finished_runs(out) and busy_worker()), "a run stored, another running")
        assert not part.done(), "the sweep ended before the kill"
        # kill the worker of that snapshot at once (reading it again could find its task just done)
        victim, running = seen["victim"], seen["running"]  # the worker is executing a task ...
        os.kill(before[victim], signal.SIGKILL)           # ... when it is killed
        assert running, "the victim was not executing a task"
        outcome = part.result(timeout=SAFETY_TIMEOUT)
        assert before[victim] not in client.run(os.getpid).values()   # that process is gone
    assert outcome.ok and len(outcome.executed) == 8 and not outcome.skipped
    assert len(finished_runs(out)) == 8 and not list(out.rglob("r*.error.json"))
    found, errors = numbers(out)
    assert len(found) == 8 and not errors
    with ThreadPoolExecutor(max_workers=1) as serial:
        run_sweep(sweep, tmp_path / "serial", executor=serial, progress=False)
    assert numbers(tmp_path / "serial")[0] == found


def test_sigkill_midway_then_rerun_loses_and_repeats_nothing(tmp_path):
    sweep_def = tmp_path / "sweep.toml"
    base = load_spec("triangle").replace({"gas.n_disks": 200, "gas.box": [79.06, 79.06]})
    (tmp_path / "base.toml").write_text(base.to_toml())
    sweep_def.write_text(textwrap.dedent("""
        name = "killed"
        base = "base.toml"
        engines = ["dsmc"]
        replicas = 2
        base_seed = 99
        [set]
        "run.duration" = 1.0e5
        "run.equilibration" = 1.0e3
        "run.sample_interval" = 5.0
        [grid]
        "object.restitution_right" = [0.2, 0.4, 0.6, 0.8]
        "object.mass_ratio" = [0.1]
    """))
    script = ("import sys; from validation.sweep import load_sweep; from validation.runner import run_sweep; "
              "run_sweep(load_sweep(sys.argv[1]), sys.argv[2], workers=2, progress=False)")
    killed = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-c", script, str(sweep_def), str(killed)], start_new_session=True)
    # kill as soon as 3 runs are done (each takes seconds, so the others are still running)
    wait_for(lambda: len(finished_runs(killed)) >= 3, "3 sweep runs done", [proc])
    os.killpg(proc.pid, signal.SIGKILL)  # the sweep process and its pool workers
    proc.wait()
    assert not list(killed.rglob("r*.error.json"))
    done = finished_runs(killed)
    # a run is finished when its .json (written after the .h5) exists
    finished = {p: (p.stat().st_ino, p.stat().st_mtime_ns) for j in done for p in (j, j.with_suffix(".h5"))}
    n_done = len(done)
    assert 3 <= n_done < 8, "the kill must land midway"

    sweep = load_sweep(sweep_def)
    rerun = run_sweep(sweep, killed, workers=2, progress=False)
    with ThreadPoolExecutor(max_workers=1) as serial:  # any Executor: seeds do not depend on it
        clean = run_sweep(sweep, tmp_path / "clean", executor=serial, progress=False)
    assert rerun.ok and clean.ok
    assert len(rerun.skipped) == n_done and len(rerun.executed) == 8 - n_done
    for path, stamp in finished.items():  # nothing that finished was rewritten
        assert (path.stat().st_ino, path.stat().st_mtime_ns) == stamp
    a, _ = numbers(killed)
    b, _ = numbers(tmp_path / "clean")
    assert len(a) == 8 and a == b
    for record in load_runs(killed)[0]:  # every stored H5MD file is complete and readable
        assert record.load_result().summary["mean_V"] == record.summary["mean_V"]


def test_physics_key_ignores_run_and_engine_knobs_only():
    spec = load_spec("triangle")
    same = spec.replace({"run.duration": 5.0e5, "run.seed": 9, "dsmc.enskog": True})
    assert same.spec_hash != spec.spec_hash and physics_key(same) == physics_key(spec)
    assert physics_key(spec.replace("gas.restitution", 0.8)) != physics_key(spec)
    assert physics_key(spec.replace("object.restitution_right", 0.6)) != physics_key(spec)


def test_reruns_with_other_engines_or_points_keep_earlier_runs(tmp_path):
    with ThreadPoolExecutor(max_workers=2) as threads:
        run_sweep(small_sweep(engines=("moments",), alpha=(0.3,), replicas=1), tmp_path, executor=threads,
                  progress=False)
        run_sweep(small_sweep(engines=("master",), alpha=(0.9,), replicas=1), tmp_path, executor=threads,
                  progress=False)
    found, _ = numbers(tmp_path)
    assert sorted(engine for _, engine, _ in found) == ["master", "moments"]
    with pytest.raises(SpecError, match="base_seed"):
        run_sweep(dataclasses.replace(small_sweep(engines=("moments",)), base_seed=1), tmp_path, progress=False)


def test_an_interrupted_run_is_recorded_as_a_failure(tmp_path, monkeypatch):
    """A run whose engine returns a partial (interrupted) result is not stored as a result: the
    worker turns ``diagnostics["interrupted"]`` into an error record, and a rerun retries it."""
    from granratchet_md import simulation
    from granratchet_md.driver import DriveOutcome
    from validation.runner import execute_run

    sweep = small_sweep(engines=("dsmc",), alpha=(0.3,), replicas=1)
    spec = sweep.points[0].spec

    def stopped_drive(stepper, t_end, window, **kwargs):   # Ctrl-C in the measured window
        stepper.advance(0.5 * (spec.run.equilibration + t_end))
        window.take(stepper)
        return DriveOutcome(interrupted=True, wall_seconds=0.1, resumed=False)

    monkeypatch.setattr(simulation, "drive", stopped_drive)
    out = execute_run(spec, "dsmc", 5)
    assert out["status"] == "error" and "result" not in out
    assert out["error"].startswith("KeyboardInterrupt") and "interrupted" in out["error"]
    with ThreadPoolExecutor(max_workers=1) as threads:
        outcome = run_sweep(sweep, tmp_path, executor=threads, progress=False, warm=False)
    assert len(outcome.failed) == 1 and not outcome.executed
    found, errors = numbers(tmp_path)
    assert not found and len(errors) == 1 and "interrupted" in errors[0]["error"]
    monkeypatch.undo()                               # no interrupt this time: the rerun retries it
    with ThreadPoolExecutor(max_workers=1) as threads:
        again = run_sweep(sweep, tmp_path, executor=threads, progress=False, warm=False)
    assert len(again.executed) == 1 and again.ok
    found, errors = numbers(tmp_path)
    assert len(found) == 1 and not errors


#: opens the gate of :func:`gated_engine`
RELEASE = threading.Event()
STARTED = threading.Event()


def gated_engine(spec, seed, progress):
    """An engine that says it has started (STARTED), runs until RELEASE is set, then fails."""
    STARTED.set()
    RELEASE.wait(SAFETY_TIMEOUT)
    raise RuntimeError("released")


def test_a_stop_event_ends_the_sweep_and_cancels_what_has_not_started(tmp_path):
    """``stop`` (what ``validate`` sets on Ctrl-C for the sweeps running in its threads) ends
    run_sweep with KeyboardInterrupt while a run is still going (set once the first run has
    started, and before it ends): the running run's outcome is not stored and the point that had
    not started never runs."""
    sweep = small_sweep(engines=("tests.test_validation_sweep:gated_engine",), replicas=1)
    stop = threading.Event()
    try:
        with ThreadPoolExecutor(max_workers=1) as runs, ThreadPoolExecutor(max_workers=1) as driver:
            part = driver.submit(run_sweep, sweep, tmp_path, executor=runs, progress=False, warm=False, stop=stop)
            assert STARTED.wait(SAFETY_TIMEOUT)     # a run is in progress (it ends only on RELEASE)
            stop.set()
            with pytest.raises(KeyboardInterrupt):
                part.result(timeout=SAFETY_TIMEOUT)
            RELEASE.set()
    finally:
        RELEASE.set()
    found, errors = numbers(tmp_path)
    assert not found and not errors
