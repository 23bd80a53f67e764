"""Engine ``edmd``: exact event-driven molecular dynamics of the disks and the object."""

from __future__ import annotations

from granratchet_md import simulation
from granratchet_md.edmd.stepper import Stepper


def run(spec, *, seed: int | None = None, progress=None, checkpoint=None, keep_logs: bool = False):
    """Run the EDMD engine on ``spec`` (Spec, preset name, TOML path or dict) -> RunResult.

    Equilibrates for ``run.equilibration``, measures over ``run.duration``; object
    observables come exactly from the collision log (eqs. "rules", "trate"), gas
    observables from samples every ``run.sample_interval``. The order of things, the seed,
    ``progress`` and ``checkpoint``, ``keep_logs``: :func:`granratchet_md.simulation.run`.
    """
    return simulation.run("edmd", Stepper, spec, seed=seed, progress=progress, checkpoint=checkpoint,
                          keep_logs=keep_logs)
