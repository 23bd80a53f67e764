"""Comparison of two engines on the same spec: differences in standard errors and relatively.

Verdict rule (stated once, used by the table, the regime map and the report):

* For each observable present in both engines, ``d = a - b`` and
  ``sigma = sqrt(err_a^2 + err_b^2 + sys_a^2 + sys_b^2)``, where ``err`` is the engine's
  statistical standard error (correlated-sample estimate of the engine; combined over
  replicas) and ``sys`` is a systematic allowance, ``engines.systematic(engine) * scale``
  (the allowances live in the engine registry, :mod:`granratchet_md.engines`).
* Theory engines (`moments`, `gc`, `master`) have no statistical error (err = 0); their
  approximation is covered only by the allowance: 5 % of the observable's scale for the
  closed moment equations (`moments`, `gc`: Gram-Charlier truncation, molecular chaos), 2 % for
  the exact master equation (`master`: numerical quadrature; exact only in the Markov
  regime (iii), which is what the regime map tests). Simulation engines have no allowance.
* Like with like: the object's observables are compared in the gas frame (``mean_V_gas``,
  ``T_r_gas``, ``eta_gas``: the object's velocity relative to the disks' mean velocity u(t);
  theory engines report them equal to their lab values, their gas being at rest), with the lab
  ``xi``, ``T_g`` and the collision rate (runs stored without the gas-frame keys fall back to
  the lab ones).
* ``scale`` is the natural size of the observable, so that quantities that vanish by symmetry
  are not judged relatively: ``sqrt(T_r/M)`` for ``mean_V`` (the Fig. 3 caption's V_th),
  ``(T_r/M)^(3/2)`` for ``xi`` and ``|value|`` for ``T_r``, ``T_g``, ``eta`` and the collision
  rates. The relative difference reported is ``d / scale``.
* Each pair of engines tests one assumption (:data:`validation.causes.PAIRS`); each point
  gives the measured sizes of what can break it (:attr:`Comparison.causes`) as context.
* An observable passes when ``|d| <= Z_MAX * sigma`` with ``Z_MAX = 3``; a pair passes when
  every compared observable passes (with six observables a true agreement fails by chance
  with probability ~1.6 %).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from itertools import combinations

from granratchet_md.engines import display_rank, is_simulation, systematic

from .causes import AGREES, DIFFERS, PAIRS, assumption, measured_causes

#: Observables compared, in table order (keys of the RunResult summary; errors under "<key>_err").
OBSERVABLES = ("mean_V_gas", "T_r_gas", "xi", "T_g", "eta_gas", "collision_rate")
#: the lab key a gas-frame key falls back to in runs stored without it
LAB_FALLBACK = {"mean_V_gas": "mean_V", "T_r_gas": "T_r", "eta_gas": "eta"}
#: Pass threshold in combined standard deviations.
Z_MAX = 3.0


@dataclass(frozen=True)
class Estimate:
    """An engine's value of one observable: mean over replicas and its standard error."""

    value: float
    err: float
    replicas: int


@dataclass(frozen=True)
class Row:
    """One observable of one comparison."""

    observable: str
    a: Estimate
    b: Estimate
    difference: float  # a - b
    sigma: float  # combined statistical + systematic standard deviation
    z: float  # difference / sigma
    relative: float  # difference / scale
    passed: bool


@dataclass(frozen=True)
class Comparison:
    """Engines `engine_a` and `engine_b` on one system (`point`: its physics key; `label`)."""

    point: str
    label: dict
    engine_a: str
    engine_b: str
    rows: tuple = field(default_factory=tuple)
    context: dict = field(default_factory=dict, compare=False)   #: summaries and spec numbers (causes)

    @property
    def passed(self) -> bool:
        return bool(self.rows) and all(r.passed for r in self.rows)

    @property
    def worst(self) -> Row | None:
        """The row with the largest |z| (the deviation named in the report)."""
        return max(self.rows, key=lambda r: abs(r.z), default=None)

    @property
    def pair(self) -> str:
        return f"{self.engine_a} vs {self.engine_b}"

    @property
    def verdict(self) -> str:
        """"agrees" when the comparison passes, else "differs" (:mod:`validation.causes`)."""
        return AGREES if self.passed else DIFFERS

    @cached_property
    def causes(self) -> list:
        """The (name, size) of the pair's measured causes at the point, largest first: context,
        not a verdict (:func:`validation.causes.measured_causes`, computed once)."""
        return measured_causes(self.engine_a, self.engine_b, self.context)


def combine(summaries: list, key: str, engine: str) -> Estimate | None:
    """Mean over replicas of summary[key], with the error of that mean.

    Replicas are independent: err = sqrt(sum err_i^2) / n from each run's own error (the
    correlated-sample estimate); theory engines get err = 0. None if any replica lacks it.
    """
    if key in LAB_FALLBACK and any(s.get(key) is None for s in summaries):
        key = LAB_FALLBACK[key]
    values = [s.get(key) for s in summaries]
    if not values or any(v is None or not math.isfinite(v) for v in values):
        return None
    n = len(values)
    if not is_simulation(engine):
        err = 0.0
    else:
        errs = [s.get(f"{key}_err") for s in summaries]
        if any(e is None or not math.isfinite(e) for e in errs):
            return None
        err = math.sqrt(sum(e * e for e in errs)) / n
    return Estimate(value=sum(values) / n, err=err, replicas=n)


def scale(observable: str, estimates: dict, object_mass: float | None) -> float:
    """Natural size of an observable (see the module docstring); `estimates`: key -> Estimate."""
    if observable in ("mean_V", "mean_V_gas", "xi"):
        T_r = estimates.get("T_r_gas", estimates.get("T_r"))
        if T_r is None or object_mass is None or T_r.value <= 0:
            return math.nan
        thermal = math.sqrt(T_r.value / object_mass)
        return thermal ** 3 if observable == "xi" else thermal
    value = estimates[observable].value
    return abs(value)


def compare(summaries_a: list, summaries_b: list, engine_a: str, engine_b: str, *,
            point: str = "", label: dict | None = None, object_mass: float | None = None,
            observables=OBSERVABLES, context: dict | None = None) -> Comparison:
    """Compare two engines on one spec from their replica summaries (module docstring rule)."""
    est_a = {k: e for k in observables if (e := combine(summaries_a, k, engine_a)) is not None}
    est_b = {k: e for k in observables if (e := combine(summaries_b, k, engine_b)) is not None}
    # the scale is taken from the simulation side when there is one (it has the measured T_r)
    reference = est_a if is_simulation(engine_a) and not is_simulation(engine_b) else est_b
    rows = []
    for key in observables:
        if key not in est_a or key not in est_b:
            continue
        a, b = est_a[key], est_b[key]
        size = scale(key, reference, object_mass)
        if not math.isfinite(size):
            continue
        difference = a.value - b.value
        sys_a = systematic(engine_a) * size
        sys_b = systematic(engine_b) * size
        sigma = math.sqrt(a.err ** 2 + b.err ** 2 + sys_a ** 2 + sys_b ** 2)
        if sigma > 0:
            z = difference / sigma
        else:
            z = 0.0 if difference == 0 else math.copysign(math.inf, difference)
        relative = difference / size if size > 0 else (0.0 if difference == 0 else math.inf)
        rows.append(Row(key, a, b, difference, sigma, z, relative, abs(z) <= Z_MAX))
    return Comparison(point=point, label=dict(label or {}), engine_a=engine_a,
                      engine_b=engine_b, rows=tuple(rows),
                      context={**(context or {}), "a": summaries_a, "b": summaries_b})


def engine_pairs(engines) -> list:
    """All pairs of the given engines, each in registry order (unknown engines last)."""
    ordered = sorted(dict.fromkeys(engines), key=display_rank)
    return list(combinations(ordered, 2))


def default_pairs(engines) -> list:
    """The pairs of :data:`validation.causes.PAIRS` whose two engines are both among ``engines``."""
    present = set(engines)
    return [(p.a, p.b) for p in PAIRS if p.a in present and p.b in present]


def compare_records(records, pairs=None) -> list:
    """Comparisons for every system run by both engines of each pair.

    `records`: validation.store.RunRecord objects, grouped by their physics key (runs of any
    length or seed on the same system are compared); `pairs`: list of (engine_a, engine_b)
    (default: the pairs of validation.causes.PAIRS among the engines present).
    """
    by_point = {}
    labels, specs = {}, {}
    for record in records:
        by_point.setdefault(record.physics_key, {}).setdefault(record.engine, []).append(record.summary)
        labels.setdefault(record.physics_key, record.label)
        specs[record.physics_key] = record.spec
    if pairs is None:
        pairs = default_pairs({r.engine for r in records})
    comparisons = []
    for point, engines in by_point.items():
        spec = specs[point]
        context = {"M": None if spec.object is None else spec.object.mass, "m": spec.gas.mass,
                   "N": spec.gas.n_disks, "phi": spec.gas.packing_fraction, "tau_b": spec.bath.relaxation_time}
        for engine_a, engine_b in pairs:
            if engine_a in engines and engine_b in engines:
                comparisons.append(compare(
                    engines[engine_a], engines[engine_b], engine_a, engine_b, point=point,
                    label=labels[point], object_mass=context["M"], context=context))
    return comparisons


def format_label(label: dict) -> str:
    """A point's swept values as short text: ``restitution_right=0.3, mass_ratio=0.01``."""
    return ", ".join(f"{k.split('.')[-1]}={v:.4g}" if isinstance(v, float) else f"{k.split('.')[-1]}={v}"
                     for k, v in label.items()) or "-"


@dataclass(frozen=True)
class PairSummary:
    """One engine pair over all its points: how many agree and the worst deviation."""

    pair: str
    assumption: str
    points: int
    agrees: int
    worst: Comparison | None       #: the comparison with the largest |z|
    worst_row: Row | None

    @property
    def differs(self) -> int:
        """The points where the pair differs."""
        return self.points - self.agrees

    @property
    def status(self) -> str:
        """"pass" (every point agrees) or "fail"."""
        return "pass" if self.agrees == self.points else "fail"


def pair_summary(comparisons) -> list:
    """Per engine pair (in the order met): a :class:`PairSummary`."""
    groups = {}
    for c in comparisons:
        groups.setdefault(c.pair, []).append(c)
    out = []
    for pair, group in groups.items():
        verdicts = [c.verdict for c in group]
        with_rows = [c for c in group if c.rows]
        worst = max(with_rows, key=lambda c: abs(c.worst.z), default=None)
        out.append(PairSummary(pair, assumption(group[0].engine_a, group[0].engine_b), len(group),
                               verdicts.count(AGREES), worst, worst.worst if worst is not None else None))
    return out


