"""DSMC engine (Direct Simulation Monte Carlo with molecular chaos): ``run(spec, ...)``.

Modules: ``layout`` (the state container and its slots), ``kernel`` (the numba candidate loop:
exact time by uniformisation with majorants that follow the gas temperature, lazy exact
Ornstein-Uhlenbeck bath), ``stepper`` (the state advanced in chunks), ``engine`` (:func:`run`).
"""

from .engine import run
from .stepper import Stepper

__all__ = ["Stepper", "run"]
