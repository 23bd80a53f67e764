"""EDMD engine: exact event-driven dynamics of hard disks and a polygonal object.

Modules: ``layout`` (the state container and its columns), ``collision`` (contact times and
rules), ``calendar`` (event heap), ``cells`` (cell lists and the object's region), ``predict``
(a disk's next events), ``kernel`` (the numba event loop), ``placement`` (initial positions),
``stepper`` (the state advanced in chunks), ``engine`` (:func:`run`).
"""

from granratchet_md.edmd.engine import run
from granratchet_md.edmd.stepper import Stepper

__all__ = ["Stepper", "run"]
