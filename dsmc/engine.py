"""Engine ``dsmc``: Direct Simulation Monte Carlo of the gas and the object (molecular chaos)."""

from __future__ import annotations

from granratchet_md import simulation

from .stepper import Stepper


def run(spec, *, seed: int | None = None, progress=None, checkpoint=None, keep_logs: bool = False):
    """Run the DSMC engine on ``spec`` (Spec, preset name, TOML path or dict) -> RunResult.

    The summary, P(V) and W(V|V') come exactly from the object collision log (V is piecewise
    constant) and the gas samples. The order of things, the seed, ``progress`` and
    ``checkpoint``, ``keep_logs``: :func:`granratchet_md.simulation.run`.
    """
    return simulation.run("dsmc", Stepper, spec, seed=seed, progress=progress, checkpoint=checkpoint,
                          keep_logs=keep_logs)
