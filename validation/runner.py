"""Running a sweep through any ``concurrent.futures.Executor``: a local spawn process pool, or a
Dask cluster through ``Client(address).get_executor(pure=False)``, always on the same code path.

The parent submits one task per (point, engine, replica), stores every result the moment it
arrives (:mod:`validation.store`), and skips on a rerun every run that is already on disk.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import importlib
import multiprocessing
import os
import socket
import sys
import threading
import time
import traceback
import warnings
from dataclasses import dataclass, field
from pathlib import Path

from granratchet_md.engines import ENGINES, get_engine, is_simulation
from granratchet_md.progress import Progress
from granratchet_md.simulation import NotConvergedWarning
from granratchet_md.spec import Spec, SpecError

from .store import record_paths, store_run, write_manifest
from .sweep import Sweep, apply_overrides, run_seed

#: seconds between looks at a sweep's ``stop`` event
STOP_POLL = 0.5


@dataclass
class SweepOutcome:
    """What one call of `run_sweep` did: runs executed, skipped (already on disk), failed."""

    out_dir: Path
    executed: list = field(default_factory=list)
    skipped: list = field(default_factory=list)
    failed: list = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.failed


def resolve_engine(name: str):
    """Run function of an engine: a name of granratchet_md.engines, or 'module:function'."""
    if ":" in name:
        module, _, function = name.partition(":")
        return getattr(importlib.import_module(module), function)
    return get_engine(name)


def execute_run(spec: Spec, engine: str, seed: int, keep_logs: bool = False):
    """Worker task: run one engine on one spec; never raises (errors come back as text).
    ``keep_logs``: a simulation keeps its collision log and full series (to be stored).

    Convergence warnings are not printed by workers: they stay in the result's
    ``diagnostics["warnings"]`` (the report lists them)."""
    start = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NotConvergedWarning)
            kwargs = {"keep_logs": True} if keep_logs and engine in ENGINES and is_simulation(engine) else {}
            result = resolve_engine(engine)(spec, seed=seed, progress=False, **kwargs)
        if result.diagnostics.get("interrupted"):
            raise KeyboardInterrupt("the run was interrupted: its partial result is not stored")
    except (Exception, KeyboardInterrupt) as exc:  # recorded: one failing point does not stop the others
        return {
            "status": "error",
            "error": f"{type(exc).__name__}: {exc}",
            "traceback": traceback.format_exc(),
            "host": socket.gethostname(),
            "wall_seconds": time.perf_counter() - start,
        }
    return {
        "status": "ok",
        "result": result,
        "host": socket.gethostname(),
        "wall_seconds": time.perf_counter() - start,
    }


def warm_up(runs) -> None:
    """Compile (and cache) the numba kernels of every engine of ``runs`` ((spec, engine) pairs)
    in the parent, on a short copy of its first spec, before work is fanned out to workers."""
    for engine in dict.fromkeys(e for _, e in runs):
        spec = next(s for s, e in runs if e == engine)
        try:
            short = apply_overrides(spec, {"run.duration": 10 * spec.run.sample_interval, "run.equilibration": 0.0})
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", NotConvergedWarning)
                resolve_engine(engine)(short, seed=0, progress=False)
        except Exception as exc:  # the real runs record the error; warming is an optimisation
            print(f"warm-up of engine {engine!r} failed ({type(exc).__name__}: {exc})", file=sys.stderr)


@contextlib.contextmanager
def open_executor(workers: int | None = None, scheduler: str | None = None):
    """A local spawn process pool with `workers` processes, or the executor of a Dask cluster."""
    if scheduler is not None:
        try:
            from distributed import Client
        except ImportError:
            raise SpecError("--scheduler", "needs dask.distributed: pip install 'granratchet[dask]'") from None
        with Client(scheduler) as client:
            yield client.get_executor(pure=False)
        return
    context = multiprocessing.get_context("spawn")
    with cf.ProcessPoolExecutor(max_workers=workers or os.cpu_count(), mp_context=context) as pool:
        yield pool


def run_sweep(
    sweep: Sweep,
    out_dir,
    *,
    executor: cf.Executor | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool | None = None,
    warm: bool = True,
    stop: threading.Event | None = None,
) -> SweepOutcome:
    """Run every (point, engine, replica) of `sweep` not yet on disk under `out_dir`.

    `executor`: any concurrent.futures.Executor; otherwise one is opened by `open_executor`
    (local spawn pool of `workers`, or Dask at `scheduler`). Results are written as they
    complete; failures are recorded and the others go on. `progress`: points done
    (granratchet_md.progress.Progress; False: silent). `stop`: set by another thread, it ends
    the sweep like Ctrl-C (within STOP_POLL seconds): what has not started is cancelled,
    KeyboardInterrupt is raised.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_manifest(sweep, out_dir)
    outcome = SweepOutcome(out_dir=out_dir)
    pending = []
    for task in sweep.tasks():
        if record_paths(out_dir, *task)[0].is_file():
            outcome.skipped.append(task)
        else:
            pending.append(task)
    left = {}
    for point, _, _ in pending:
        left[point.key] = left.get(point.key, 0) + 1
    bar = Progress(len(sweep.points), initial=len(sweep.points) - len(left), label=sweep.name,
                   unit="point", enabled=progress)
    with bar:
        if not pending:
            return outcome
        if warm:
            warm_up([(point.spec, engine) for point, engine, _ in pending])
        with contextlib.ExitStack() as stack:
            if executor is None:
                executor = stack.enter_context(open_executor(workers, scheduler))
            futures = {}
            for point, engine, replica in pending:
                seed = run_seed(sweep.base_seed, point.key, replica)
                future = executor.submit(execute_run, point.spec, engine, seed, sweep.keep_logs)
                futures[future] = (point, engine, replica, seed)
            try:
                _collect(sweep, futures, out_dir, outcome, left, bar, stop)
            except KeyboardInterrupt:  # finished runs are on disk; drop what has not started
                for future in futures:
                    future.cancel()
                raise
    return outcome


def _collect(sweep: Sweep, futures: dict, out_dir: Path, outcome: SweepOutcome, left: dict, bar,
             stop: threading.Event | None) -> None:
    """Store every task's result as it completes; count a point on the bar when all its runs are
    done; raise KeyboardInterrupt once ``stop`` is set (the results of that moment are not stored:
    runs interrupted with the sweep come back as errors)."""
    remaining = set(futures)
    while remaining:
        done, remaining = cf.wait(remaining, timeout=STOP_POLL, return_when=cf.FIRST_COMPLETED)
        if stop is not None and stop.is_set():
            raise KeyboardInterrupt("the sweep was stopped")
        for future in done:
            _store(sweep, future, futures[future], out_dir, outcome, left, bar)


def _store(sweep: Sweep, future, submitted, out_dir: Path, outcome: SweepOutcome, left: dict, bar) -> None:
    """Store one finished task (or the executor's own failure) and move the bar."""
    point, engine, replica, seed = submitted
    try:
        result = future.result()
    except Exception as exc:  # the executor itself failed (e.g. a worker died)
        result = {
            "status": "error",
            "error": f"{type(exc).__name__}: {exc}",
            "traceback": traceback.format_exc(),
            "host": "",
            "wall_seconds": float("nan"),
        }
    task = (point, engine, replica)
    if store_run(out_dir, point, engine, replica, seed, result, keep_log=sweep.keep_logs):
        outcome.executed.append(task)
    else:
        outcome.failed.append(task)
        bar.write(f"{sweep.name}: {engine} failed on {point.label or point.key}: {result['error']}")
    left[point.key] -= 1
    if left[point.key] == 0:
        bar.update(bar.done + 1)
