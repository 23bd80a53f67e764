"""EDMD engine: exact event-driven dynamics of hard disks and a polygonal object.

Modules: ``collision`` (contact times and rules), ``calendar`` (event heap), ``cells`` (cell
lists and the object's region), ``loop`` (the numba event loop), ``placement`` (initial
state), ``engine`` (the Stepper and :func:`run`).
"""

from granratchet_md.edmd.engine import Stepper, run

__all__ = ["Stepper", "run"]
