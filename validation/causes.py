"""What two levels of description differ in: each engine pair tests one assumption, and each
point names the measured sizes of what can violate that assumption (its context).

:data:`PAIRS` lists, for every pair the suite compares, the assumption that separates the two
engines and the measured quantities that can break it (:data:`CAUSES`), each computed at the
point from the runs' own summaries and the spec:

* ``finite N``: M/(N m), the object's share of the momentum of a finite gas (and the scale of
  the centre-of-mass noise, docs/derivations.md);
* ``gas temperature``: |T_g / T_g(theory) - 1|, the object's feedback on the gas (and the gas's
  own departures from the dilute balance);
* ``regime``: tau_b / (tau_b + tau_dr0), the share of the gas's relaxation that goes through
  the object (regimes (i)-(ii) where it is large);
* ``gas shape``: |kurtosis / 3 - 1| of DSMC's disk velocities (an inelastic gas is not Gaussian);
* ``drift``: |<V>| / sqrt(T_r/M), the parameter of the paper's linearisation in <V>;
* ``skewness``: |xi| / (T_r/M)^(3/2), what the Gram-Charlier closure truncates;
* ``recollisions``: the share of the object's collisions whose disk hit the object last, beyond
  the other engine's share (a theory's is 0: every collision is with a fresh disk; DSMC's grows
  when the gas has few disks);
* ``density``: chi - 1 = 2 phi g(sigma), the excess of the contact density over the dilute gas.

Verdict (``Comparison.verdict``): "agrees" when the comparison passes (:mod:`validation.compare`),
"differs" when it does not; the causes' sizes (``Comparison.causes``, :func:`measured_causes`)
are reported beside it as context and judge nothing (a rule "a cause at least half the deviation explains it" compared numbers of
different kinds: docs/validation.md). Which ingredient makes which part of a deviation is
measured by the ladder's controlled steps (:mod:`validation.ladder`), and "unexplained" is a
step that its rung's mechanism cannot produce there (:data:`validation.ladder.ABSENT`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from granratchet_md.layer import wall_contact

AGREES, DIFFERS = "agrees", "differs"


def limit_engine(engine: str) -> str:
    """The name a limit N -> infinity of ``engine`` carries in figures and comparisons:
    ``edmd N->inf`` (:mod:`validation.limit`)."""
    return f"{engine} N->inf"


@dataclass(frozen=True)
class Pair:
    """Engines a and b, the assumption that separates them and the causes that can break it."""

    a: str
    b: str
    assumption: str
    causes: tuple


PAIRS = (
    Pair("moments", "gc", "the paper's linearisation of the collision integrals in <V>", ("drift",)),
    Pair("gc", "master", "the Gram-Charlier closure of P(V)", ("skewness",)),
    Pair("moments", "dsmc", "the paper's claim: the closed moment equations against molecular chaos",
         ("drift", "skewness", "finite N", "gas temperature", "regime", "gas shape")),
    Pair("master", "dsmc", "the Markov limit: a Maxwellian gas at rest at the theory's T_g, N -> infinity",
         ("finite N", "gas temperature", "regime", "gas shape", "recollisions")),
    Pair("dsmc_test", "master", "a Maxwellian gas (test objects: no feedback on the gas, no finite-N share)",
         ("gas shape", "finite N", "recollisions")),
    Pair("master", "edmd", "everything at once: the Markov limit and molecular chaos against the exact dynamics",
         ("finite N", "gas temperature", "regime", "recollisions", "density")),
    Pair("master", limit_engine("dsmc"), "the Markov limit: a Maxwellian gas at rest at the theory's T_g, finite N "
         "removed (DSMC at several N fitted as a + b/N)", ("gas temperature", "regime", "gas shape", "recollisions")),
    Pair("master", limit_engine("edmd"), "the Markov limit and molecular chaos against the exact dynamics, finite N "
         "removed (EDMD at several N fitted as a + b/N)", ("gas temperature", "regime", "recollisions", "density")),
    Pair("dsmc_enskog", "edmd", "molecular chaos, at EDMD's collision rates (Enskog factors)",
         ("recollisions", "density")),
    Pair("edmd_swap", "edmd", "molecular chaos at the object, the exact gas otherwise (each hit disk swaps "
         "velocities with a far disk)", ("recollisions",)),
    Pair("dsmc_enskog", "edmd_swap", "the exact gas's spatial dynamics against DSMC at the contact density, "
         "both with molecular chaos at the object", ("density",)),
)
PAIR_BY_ENGINES = {(p.a, p.b): p for p in PAIRS}


def _mean(summaries, key):
    values = [s.get(key) for s in summaries if s.get(key) is not None]
    return sum(values) / len(values) if values else None


def _kurtosis(summaries):
    values = [s.get("diagnostics", {}).get("checks", {}).get("final_velocity_kurtosis") for s in summaries]
    values = [v for v in values if v is not None]
    return sum(values) / len(values) if values else None


def measure(name: str, context: dict):
    """The size (a fraction) of cause ``name`` at a point, or None where it cannot be measured.
    ``contact density <side>``, ``layer temperature <side>`` and ``leaving share <side>`` are
    signed: EDMD's contact density over Enskog's flat-wall value 1 + 2 phi chi, minus 1; the
    layer's temperature over T_g, minus 1; the share of the layer's disks leaving the face over
    its equilibrium value 1/2, minus 1 (``2 f - 1``: the layer's net outflow, 0 at an elastic face
    in equilibrium; :mod:`granratchet_md.layer`).

    ``context``: the comparison's ``a``/``b`` summaries and the spec numbers ``M``, ``m``, ``N``,
    ``phi``, ``tau_b`` (:func:`validation.compare.compare_records`)."""
    a, b = context.get("a", []), context.get("b", [])
    both = a + b
    M, m, N = context.get("M"), context.get("m"), context.get("N")
    if name == "finite N":
        return None if M is None else M / (N * m)
    if name == "gas temperature":
        T_a, T_b = _mean(a, "T_g"), _mean(b, "T_g")
        return None if not T_a or not T_b else abs(T_a / T_b - 1.0)
    if name == "regime":
        tau_dr0, tau_b = _mean(both, "tau_dr0"), context.get("tau_b")
        if tau_dr0 is None or tau_b is None or not math.isfinite(tau_b):
            return None
        return tau_b / (tau_b + tau_dr0)
    if name == "gas shape":
        k = _kurtosis(both)
        return None if k is None else abs(k / 3.0 - 1.0)
    if name in ("drift", "skewness"):
        T_r, V, xi = _mean(both, "T_r"), _mean(both, "mean_V"), _mean(both, "xi")
        if M is None or not T_r or T_r <= 0:
            return None
        thermal = math.sqrt(T_r / M)
        return abs(V) / thermal if name == "drift" and V is not None else (
            abs(xi) / thermal ** 3 if name == "skewness" and xi is not None else None)
    if name == "recollisions":
        r_a, r_b = _mean(a, "recollision_fraction"), _mean(b, "recollision_fraction")
        if r_a is None and r_b is None:
            return None
        return abs((r_a or 0.0) - (r_b or 0.0))
    if name == "density":
        phi = context.get("phi")
        return None if phi is None else wall_contact(phi) - 1.0
    if name.startswith("contact density "):      # EDMD's contact layer against Enskog's flat wall
        contact, phi = _mean(a, f"contact_density_{name.split()[-1]}"), context.get("phi")
        return None if contact is None or phi is None else contact / wall_contact(phi) - 1.0
    if name.startswith("layer temperature "):
        t = _mean(a, f"layer_temperature_{name.split()[-1]}")
        return None if t is None else t - 1.0
    if name.startswith("leaving share "):
        f = _mean(a, f"layer_leaving_fraction_{name.split()[-1]}")
        return None if f is None else 2.0 * f - 1.0
    raise KeyError(name)


def measured_causes(engine_a: str, engine_b: str, context: dict) -> list:
    """The (name, size) of the measured causes of pair (a, b) at a point (:data:`PAIRS`;
    ``context`` as for :func:`measure`), largest first: context, not a verdict."""
    pair = PAIR_BY_ENGINES.get((engine_a, engine_b))
    names = pair.causes if pair is not None else ()
    causes = [(n, v) for n in names if (v := measure(n, context)) is not None]
    causes.sort(key=lambda c: -c[1])
    return causes


def format_causes(causes, limit: int = 3) -> str:
    """The largest measured causes as text: ``finite N = 0.25, gas temperature = 0.031``."""
    return ", ".join(f"{n} = {v:.2g}" for n, v in causes[:limit]) or "none measured"


def assumption(engine_a: str, engine_b: str) -> str:
    """The assumption a pair tests ("" for a pair outside :data:`PAIRS`)."""
    pair = PAIR_BY_ENGINES.get((engine_a, engine_b))
    return pair.assumption if pair is not None else ""
