"""DSMC engine (Direct Simulation Monte Carlo with molecular chaos): ``run(spec, ...)``.

See :mod:`dsmc.kernel` for the algorithm (exact time: uniformisation with majorants that
follow the gas temperature, lazy exact Ornstein-Uhlenbeck bath).
"""

from .engine import run

__all__ = ["run"]
