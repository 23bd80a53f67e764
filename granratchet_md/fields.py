"""The fields of the input schema: one check per kind of value, and the error every check raises.

A check is ``check(dotted_name, value) -> value``: it returns the value in canonical form or
raises :class:`SpecError` naming the dotted field. :func:`schema_field` attaches a check, a
default and a line of documentation to a dataclass field of a spec section (:mod:`.spec`).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import numbers
from dataclasses import field

#: object shapes the schema knows
SHAPES = ("triangle", "isosceles", "piston", "polygon")


class SpecError(ValueError):
    """Invalid input; ``field`` is the dotted name of the offending field (or the file)."""

    def __init__(self, field_name: str, message: str):
        self.field = field_name
        self.message = message
        super().__init__(f"{field_name}: {message}")


# --------------------------------------------------------------------------- field checks
def suggest(key: str, valid) -> str:
    """" (did you mean 'x'?)" for the valid name nearest to ``key``, or ""."""
    close = difflib.get_close_matches(key, list(valid), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _is_number(x) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, bool)


def _real(name, x, *, lo=None, lo_open=False, hi=None, allow_inf=False) -> float:
    if isinstance(x, str) and allow_inf and x.strip().lower() in ("inf", "+inf", "infinity"):
        return math.inf
    if not _is_number(x):
        raise SpecError(name, f"must be a number, got {x!r}")
    x = float(x)
    if math.isnan(x) or (math.isinf(x) and not (allow_inf and x > 0)):
        raise SpecError(name, f"must be a finite number, got {x!r}")
    if lo is not None and (x < lo or (lo_open and x == lo)):
        what = "positive" if (lo == 0 and lo_open) else f">= {lo}" if not lo_open else f"> {lo}"
        raise SpecError(name, f"must be {what}, got {x!r}")
    if hi is not None and x > hi:
        raise SpecError(name, f"must be <= {hi}, got {x!r}")
    return x


def positive(name, x):
    """A finite number > 0."""
    return _real(name, x, lo=0.0, lo_open=True)


def non_negative(name, x):
    """A finite number >= 0."""
    return _real(name, x, lo=0.0)


def positive_or_inf(name, x):
    """A number > 0, or "inf" / inf."""
    return _real(name, x, lo=0.0, lo_open=True, allow_inf=True)


def restitution(name, x):
    """A coefficient of restitution in [0, 1]."""
    return _real(name, x, lo=0.0, hi=1.0)


def positive_int(name, x):
    """An integer > 0 (not a float, not a bool)."""
    if isinstance(x, bool) or not isinstance(x, numbers.Integral):
        raise SpecError(name, f"must be an integer, got {x!r}")
    if x <= 0:
        raise SpecError(name, f"must be a positive integer, got {x!r}")
    return int(x)


def seed_int(name, x):
    """An integer >= 0."""
    if isinstance(x, bool) or not isinstance(x, numbers.Integral) or x < 0:
        raise SpecError(name, f"must be a non-negative integer, got {x!r}")
    return int(x)


def boolean(name, x):
    """true or false."""
    if not isinstance(x, bool):
        raise SpecError(name, f"must be true or false, got {x!r}")
    return x


def auto_or_positive(name, x):
    """``"auto"`` (stored as None: the engine derives it) or a positive number."""
    if x is None or (isinstance(x, str) and x == "auto"):
        return None
    return positive(name, x)


def auto_or_positive_or_inf(name, x):
    """``"auto"`` (stored as None: the engine derives it), a positive number, or ``"inf"`` (off)."""
    if x is None or (isinstance(x, str) and x == "auto"):
        return None
    return positive_or_inf(name, x)


def auto_or_non_negative(name, x):
    """``"auto"`` (stored as None) or a number >= 0."""
    if x is None or (isinstance(x, str) and x == "auto"):
        return None
    return non_negative(name, x)


def chaos_control(name, x):
    """``"none"`` (stored as None: off) or ``"swap"``."""
    if x is None or x == "none":
        return None
    if x != "swap":
        raise SpecError(name, f'must be "none" or "swap", got {x!r}')
    return x


def shape_name(name, x):
    """One of SHAPES."""
    if x not in SHAPES:
        raise SpecError(name, f"must be one of {', '.join(SHAPES)}, got {x!r}")
    return x


def box_pair(name, x):
    """A pair [Lx, Ly] of positive lengths."""
    if not isinstance(x, (list, tuple)) or len(x) != 2:
        raise SpecError(name, f"must be a pair [Lx, Ly], got {x!r}")
    return (positive(f"{name}[0]", x[0]), positive(f"{name}[1]", x[1]))


def vertex_list(name, x):
    """A list of [x, y] pairs of finite numbers."""
    if not isinstance(x, (list, tuple)) or not all(isinstance(p, (list, tuple)) and len(p) == 2 for p in x):
        raise SpecError(name, f"must be a list of [x, y] pairs, got {x!r}")
    return tuple((_real(f"{name}[{i}][0]", p[0]), _real(f"{name}[{i}][1]", p[1])) for i, p in enumerate(x))


def apex(name, x):
    """An angle in degrees in (0, 180)."""
    x = _real(name, x, lo=0.0, lo_open=True)
    if x >= 180.0:
        raise SpecError(name, f"must be an angle in degrees in (0, 180), got {x!r}")
    return x


def schema_field(check, default=dataclasses.MISSING, doc="", *, optional: bool = False):
    """A schema field: ``check(dotted_name, value) -> value``; no default means required.

    ``optional``: unset (None) means absent, and the canonical form leaves it out (so adding such
    a field changes no spec hash)."""
    return field(default=default, metadata={"check": check, "doc": doc, "optional": optional})


def optional_true(name, x):
    """An optional switch: true, or false / unset (stored as None: absent from the canonical form)."""
    return True if boolean(name, False if x is None else x) else None


def optional_positive(name, x):
    """An optional positive number (None: not given)."""
    return None if x is None else positive(name, x)


def majorant_bound(name, x):
    """DSMC majorant factor: a number >= 3."""
    return _real(name, x, lo=3.0)
