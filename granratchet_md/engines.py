"""Engines by name. Each is a module function

    run(spec, *, seed=None, progress=None, checkpoint=None) -> RunResult

imported lazily, so a missing engine is reported as "not available yet" instead of failing the
import of everything else.
"""

from __future__ import annotations

import importlib

#: engine name -> "module:function" (DESIGN.md engine names)
ENGINES = {
    "edmd": "granratchet_md.edmd:run",
    "dsmc": "dsmc:run",
    "moments": "theory.moments:run_moments",
    "gc": "theory.moments:run_gc",
    "master": "theory.master:run",
}
#: engines that sample a stochastic process (have statistical errors)
SIMULATION_ENGINES = ("edmd", "dsmc")


class EngineNotAvailable(LookupError):
    """The engine name is unknown, or the engine is not built yet."""


def get_engine(name: str):
    """The ``run`` function of engine ``name``."""
    if name not in ENGINES:
        raise EngineNotAvailable(f"unknown engine {name!r}; engines: {', '.join(ENGINES)}")
    module_name, _, func_name = ENGINES[name].partition(":")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name and (module_name == exc.name or module_name.startswith(exc.name + ".")):
            raise EngineNotAvailable(f"engine {name!r} is not available yet") from None
        raise
    func = getattr(module, func_name, None)
    if func is None:
        raise EngineNotAvailable(f"engine {name!r} is not available yet")
    return func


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
