"""The engine registry: every engine's entry point and what the rest of the suite needs to know
about it, in one table (:data:`ENGINES`).

An engine is a module function

    run(spec, *, seed=None, progress=None, checkpoint=None) -> RunResult

(simulations also take ``keep_logs``: the collision log and full series kept in the result)

imported lazily, so a missing engine is reported as "not available yet" instead of failing the
import of everything else. Each :class:`Engine` record says whether the engine simulates a
stochastic process (its numbers carry statistical errors) or solves equations, the systematic
allowance its numbers get in comparisons (a fraction of the observable's scale,
:mod:`validation.compare`), and its place in tables and plots (theory first, then simulations).
Validation, the CLI and the report read these records and nothing else.
"""

from __future__ import annotations

import functools
import importlib
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Engine:
    """One engine of the suite; a *variant* is another engine's run with spec overrides (a
    control experiment such as DSMC with test objects), reported under its own name."""

    name: str
    entry: str              #: "module:function" of its run function
    simulation: bool        #: True: samples a stochastic process (statistical errors, no allowance)
    systematic: float       #: allowance in comparisons, fraction of the observable's scale
    description: str
    overrides: dict = field(default_factory=dict)   #: dotted spec fields set before the run


#: every engine, in display order (DESIGN.md engine names)
ENGINES = {e.name: e for e in (
    Engine("moments", "theory.moments:run_moments", False, 0.05,
           "the paper's closed, linearised moment equations (avequations1-6, corrected)"),
    Engine("gc", "theory.moments:run_gc", False, 0.05,
           "the same Gram-Charlier closure with exact, non-linearised collision integrals"),
    Engine("master", "theory.master:run", False, 0.02,
           "exact stationary master equation of the object, Maxwellian gas at fixed T_g (Markov limit)"),
    Engine("dsmc", "dsmc:run", True, 0.0, "Direct Simulation Monte Carlo (molecular chaos)"),
    Engine("dsmc_test", "dsmc:run", True, 0.0,
           "DSMC with 64 test objects that do not act back on the gas (the N -> infinity object)",
           {"dsmc.test_objects": 64}),
    Engine("dsmc_rest", "dsmc:run", True, 0.0,
           "DSMC test objects in a gas held at rest (the bath's noise projected onto zero total momentum)",
           {"dsmc.test_objects": 64, "dsmc.gas_at_rest": True}),
    Engine("dsmc_enskog", "dsmc:run", True, 0.0,
           "DSMC with the collision rates scaled by Enskog contact values (EDMD's density)",
           {"dsmc.enskog": True}),
    Engine("edmd", "granratchet_md.edmd:run", True, 0.0, "exact event-driven molecular dynamics"),
    Engine("edmd_swap", "granratchet_md.edmd:run", True, 0.0,
           "EDMD with molecular chaos at the object: each hit disk swaps velocities with a far disk "
           "(a control, not physics)", {"edmd.molecular_chaos": "swap"}),
)}
#: engines that sample a stochastic process, in display order
SIMULATION_ENGINES = tuple(name for name, e in ENGINES.items() if e.simulation)
#: engines that solve equations (no statistical error)
THEORY_ENGINES = tuple(name for name, e in ENGINES.items() if not e.simulation)


class EngineNotAvailable(LookupError):
    """The engine name is unknown, or the engine is not built yet."""


def display_rank(name: str) -> tuple:
    """Sort key: registry order, unknown engines (``module:function`` plug-ins) last by name."""
    order = list(ENGINES)
    return (order.index(name) if name in ENGINES else len(order), name)


def systematic(name: str) -> float:
    """The comparison allowance of an engine (0 for unknown plug-ins)."""
    return ENGINES[name].systematic if name in ENGINES else 0.0


def is_simulation(name: str) -> bool:
    """Whether an engine's numbers carry statistical errors (unknown plug-ins: assumed so)."""
    return ENGINES[name].simulation if name in ENGINES else True


def base_engine(name: str) -> str:
    """The engine a variant runs (the registry engine with the same entry and no overrides)."""
    if name not in ENGINES or not ENGINES[name].overrides:
        return name
    return next(e.name for e in ENGINES.values() if e.entry == ENGINES[name].entry and not e.overrides)


def get_engine(name: str):
    """The ``run`` function of engine ``name``."""
    if name not in ENGINES:
        raise EngineNotAvailable(f"unknown engine {name!r}; engines: {', '.join(ENGINES)}")
    module_name, _, func_name = ENGINES[name].entry.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name and (module_name == exc.name or module_name.startswith(exc.name + ".")):
            raise EngineNotAvailable(f"engine {name!r} is not available yet") from None
        raise
    func = getattr(module, func_name, None)
    if func is None:
        raise EngineNotAvailable(f"engine {name!r} is not available yet")
    overrides = ENGINES[name].overrides
    return functools.partial(_variant, func, name, overrides) if overrides else func


def _variant(func, name: str, overrides: dict, spec, **kwargs):
    """Run ``func`` on ``spec`` with ``overrides``; the result carries the variant's name."""
    from .spec import load_spec

    result = func(load_spec(spec).replace(overrides), **kwargs)
    result.engine = result.summary["engine"] = name
    return result


def available_engines() -> list[str]:
    """Names of the engines that can run in this installation."""
    out = []
    for name in ENGINES:
        try:
            get_engine(name)
        except EngineNotAvailable:
            continue
        out.append(name)
    return out
