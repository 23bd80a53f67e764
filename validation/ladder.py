"""The ladder of descriptions: each rung adds one ingredient of the physics to the one below, so
the deviation between the Markov limit and the exact dynamics splits into measured steps.

:data:`RUNGS`, in order (docs/validation.md, "The ladder"):

* ``master``: the Markov limit (a Maxwellian gas at rest at the theory's T_g, N -> infinity);
* ``dsmc_rest``: test objects in a DSMC gas whose bath noise has zero total momentum (the gas's
  own velocity distribution and T_g);
* ``dsmc_test``: test objects in the free gas (the finite gas's centre-of-mass noise);
* ``dsmc``: one object acting on a finite gas (its feedback);
* ``dsmc_enskog``: DSMC at the contact density (Enskog factors);
* ``edmd_swap``: the exact gas's spatial dynamics, with molecular chaos at the object;
* ``edmd``: the exact dynamics (the object's correlations with the disks that hit it).

For every point run by at least two rungs and every observable of :data:`OBSERVABLES`, each
present rung gets its value and error, and its step to the rung below it that is present:
``step = value - value_below``, ``step_error = sqrt(err^2 + err_below^2)``, ``within`` when
``|step| <= 3 step_error``. The steps add up to the last rung's value minus the first's.
``mean_V_gas`` is in units of one ``sqrt(T_r/M)`` per point (the lowest rung's T_r_gas), so its
steps add up too. Errors are the runs' statistical ones; a theory's value has none (its step to
the rung above carries that rung's error only). Each point also gives, per rung present, the
measured size of the rung's ingredient (:data:`CONTEXT`, :func:`validation.causes.measure`).
"""

from __future__ import annotations

import math

from granratchet_md.engines import is_simulation
from granratchet_md.spec import SpecError
from validation.causes import limit_engine, measure
from validation.compare import combine
from validation.regimes import predict

RUNGS = ("master", "dsmc_rest", "dsmc_test", "dsmc", "dsmc_enskog", "edmd_swap", "edmd")
#: the ladder of a system's N -> infinity limits (validation.limit, fitted a + b/N): the rungs
#: without finite-N noise of the gas's centre of mass, then the fitted limits
LIMIT_RUNGS = ("master", "dsmc_rest", limit_engine("dsmc"), limit_engine("edmd"))
#: every rung in one order (the ranks of figures and findings)
ORDER = RUNGS + tuple(e for e in LIMIT_RUNGS if e not in RUNGS)
#: what each rung adds to the one below
INGREDIENTS = {
    "master": "the Markov limit: a Maxwellian gas at rest at the theory's T_g, N -> infinity",
    "dsmc_rest": "the gas's own velocity distribution and temperature (test objects, gas at rest)",
    "dsmc_test": "the finite gas's centre-of-mass noise",
    "dsmc": "the object's feedback on a finite gas",
    "dsmc_enskog": "the contact density (Enskog factors)",
    "edmd_swap": "the exact gas's spatial dynamics, with molecular chaos at the object",
    "edmd": "the object's correlations with the disks that hit it",
    limit_engine("dsmc"): "the object's feedback on the gas, finite N removed (DSMC at several N, a + b/N)",
    limit_engine("edmd"): "the contact density, the exact gas's dynamics and the object's correlations with the "
                   "disks that hit it, finite N removed (EDMD at several N, a + b/N)",
}
#: the measured quantities (:func:`validation.causes.measure`) that size each rung's ingredient:
#: |kurtosis/3 - 1| of the gas, M/(N m) (the centre-of-mass noise and the feedback of a finite
#: gas scale with it), chi_wall - 1 at contact (Enskog), and for EDMD the rung's own
#: recollision fraction and its contact layer per side (contact density over Enskog's, layer
#: temperature over T_g, the share of the layer's disks leaving the face over 1/2, each minus 1)
LAYER_CONTEXT = ("contact density left", "contact density right", "layer temperature left",
                 "layer temperature right", "leaving share left", "leaving share right")
CONTEXT = {"dsmc_rest": ("gas shape",), "dsmc_test": ("finite N",), "dsmc": ("finite N",),
           "dsmc_enskog": ("density",), "edmd_swap": ("recollisions",) + LAYER_CONTEXT,
           "edmd": ("recollisions",) + LAYER_CONTEXT}
#: where a rung's ingredient is absent by construction, so that its step must vanish: (what
#: makes it absent, the test on the point's spec). A step beyond 3 errors there is
#: "unexplained": no rung accounts for it (a bug, or an ingredient the ladder does not name).
ABSENT = {
    "dsmc_rest": ("an elastic gas, Maxwellian at T_b as the master equation's",
                  lambda spec: spec.gas.restitution == 1.0),
    "dsmc_test": ("no bath: the gas's centre of mass does not move", lambda spec: not spec.bath.enabled),
}
#: the observables of a ladder; mean_V_gas in units of sqrt(T_r/M)
OBSERVABLES = ("eta_gas", "mean_V_gas", "collision_rate")
#: a step is within its errors when |step| <= WITHIN step_error
WITHIN = 3.0


def _rung_value(summaries, key, engine, v_scale):
    est = combine(summaries, key, engine)
    if est is None:
        return None
    if key == "mean_V_gas":
        return est.value / v_scale, est.err / v_scale
    return est.value, est.err


def rank(engine: str) -> int:
    """The place of a rung in :data:`ORDER`."""
    return ORDER.index(engine)


def _v_scale(by_engine, mass, order=RUNGS):
    """sqrt(T_r_gas / M) of the lowest rung present (theory engines report T_r_gas = T_r)."""
    for engine in order:
        if engine in by_engine:
            est = combine(by_engine[engine], "T_r_gas", engine)
            if est is not None and est.value > 0:
                return math.sqrt(est.value / mass)
    return math.nan


def absent_at(spec) -> dict:
    """The rungs whose ingredient is absent at ``spec`` (:data:`ABSENT`): engine -> why."""
    return {engine: why for engine, (why, test) in ABSENT.items() if test(spec)}


def rungs_of(by_engine: dict, key: str, v_scale: float, absent=(), order=RUNGS) -> list:
    """The ladder of one observable: a list of rung objects (``engine``, ``ingredient``,
    ``value``, ``error``, ``below`` (the rung the step is taken from), ``step``, ``step_error``,
    ``within``, ``unexplained``) over the rungs present. ``absent``: the rungs whose ingredient
    is absent at the point (:func:`absent_at`); a step beyond 3 errors onto one of them, with no
    rung skipped, is unexplained (None for the first rung). ``order``: the rungs, lowest first
    (:data:`RUNGS`, or :data:`LIMIT_RUNGS` for a system's limits)."""
    out, below = [], None
    for engine in order:
        if engine not in by_engine:
            continue
        got = _rung_value(by_engine[engine], key, engine, v_scale)
        if got is None:
            continue
        value, error = got
        if not (math.isfinite(value) and math.isfinite(error)):
            continue
        rung = {"engine": engine, "ingredient": INGREDIENTS[engine], "value": value,
                "error": error if is_simulation(engine) else 0.0,
                "below": None, "step": None, "step_error": None, "within": None, "unexplained": None}
        if below is not None:
            step = value - below["value"]
            step_error = math.hypot(rung["error"], below["error"])
            within = bool(abs(step) <= WITHIN * step_error) if step_error > 0 else step == 0.0
            adjacent = order.index(engine) == order.index(below["engine"]) + 1
            rung.update(below=below["engine"], step=step, step_error=step_error, within=within,
                        unexplained=not within and adjacent and engine in absent)
        out.append(rung)
        below = rung
    return out


def context_of(by_engine: dict, spec) -> dict:
    """Per rung present with a :data:`CONTEXT` quantity: ``{engine: {name: size}}`` (size None
    where its runs do not report it), measured on that rung's runs alone."""
    numbers = {"M": spec.object.mass, "m": spec.gas.mass, "N": spec.gas.n_disks, "phi": spec.gas.packing_fraction,
               "tau_b": spec.bath.relaxation_time if spec.bath.enabled else math.inf}
    return {engine: {name: measure(name, {"a": by_engine[engine], "b": [], **numbers}) for name in CONTEXT[engine]}
            for engine in RUNGS if engine in CONTEXT and engine in by_engine}


def _regime(spec) -> str | None:
    """The predicted regime (None where no stationary gas is predicted, e.g. without a bath)."""
    try:
        return predict(spec).regime
    except SpecError:
        return None


def ladders(records, limits=()) -> list:
    """Every point's ladders (a list of JSON-able dicts): ``point`` (physics key), ``label``,
    ``regime`` ("i", "ii" or "iii", predicted), ``absent`` (:func:`absent_at`), ``spec`` (mass_ratio, restitution_right,
    n_disks, packing_fraction, tau_b), ``limit`` (False), ``observables``: key -> :func:`rungs_of`, and
    ``context`` (:func:`context_of`). Points with fewer than two rungs are left out.

    Then, for every system with N -> infinity limits (``limits``:
    :func:`validation.limit.limits_from_records` of ``records``), its ladder over
    :data:`LIMIT_RUNGS` at the limit's largest N (``limit`` True, ``point`` the physics key plus
    " N->inf", ``spec.n_disks`` None): master and dsmc_rest as run there, the fitted limits with
    their fit errors."""
    points = {}
    for r in records:
        if r.spec.object is None or r.engine not in RUNGS:
            continue
        entry = points.setdefault(r.physics_key, {"label": r.label, "spec": r.spec, "engines": {}})
        entry["engines"].setdefault(r.engine, []).append(r.summary)
    systems = {}
    for lim in limits:
        ref = lim["records"][0]
        system = systems.setdefault(ref.physics_key, {"label": ref.label, "spec": ref.spec, "engines": {}})
        system["engines"].update({e: s for e, s in points.get(ref.physics_key, {}).get("engines", {}).items()
                                  if e in LIMIT_RUNGS})
        system["engines"][limit_engine(lim["engine"])] = [lim["limit"]]
    out = [_point(key, entry, RUNGS) for key, entry in points.items() if len(entry["engines"]) >= 2]
    out.sort(key=lambda p: (-p["spec"]["mass_ratio"], p["spec"]["restitution_right"], p["spec"]["n_disks"]))
    limit_points = [_point(key, entry, LIMIT_RUNGS) for key, entry in systems.items() if len(entry["engines"]) >= 2]
    limit_points.sort(key=lambda p: (-p["spec"]["mass_ratio"], p["spec"]["restitution_right"]))
    return out + limit_points


def _point(key, entry, order) -> dict:
    """One point's ladders over the rungs ``order`` (:func:`ladders`)."""
    spec, limit = entry["spec"], order is LIMIT_RUNGS
    v_scale = _v_scale(entry["engines"], spec.object.mass, order)
    absent = absent_at(spec)
    return {"point": f"{key} N->inf" if limit else key, "label": entry["label"], "regime": _regime(spec),
            "absent": absent, "limit": limit,
            "spec": {"mass_ratio": spec.mass_ratio, "restitution_right": spec.object.restitution_right,
                     "n_disks": None if limit else spec.gas.n_disks, "packing_fraction": spec.gas.packing_fraction,
                     "tau_b": spec.bath.relaxation_time if spec.bath.enabled else None},
            "observables": {obs: rungs_of(entry["engines"], obs, v_scale, absent, order) for obs in OBSERVABLES},
            "context": context_of(entry["engines"], spec)}


def findings(points, observables=("eta_gas", "mean_V_gas")) -> list:
    """Sentences read off the ladders: per step (a rung and the rung below it that ran) and
    observable, at how many points it lies beyond 3 errors, and its largest there (the point
    named, with the measured sizes of the step's ingredients there: the point's ``context``). A
    step over skipped rungs carries their ingredients too, and says so."""
    out = []
    for obs in observables:
        steps = {}
        for p in points:
            for r in p["observables"][obs]:
                if r["step"] is not None:
                    steps.setdefault((bool(p.get("limit")), r["below"], r["engine"]), []).append((p, r))
        for (limit, below, engine), found in sorted(steps.items(), key=lambda kv: (kv[0][0], rank(kv[0][2]),
                                                                                 rank(kv[0][1]))):
            order = LIMIT_RUNGS if limit else RUNGS
            skipped = order[order.index(below) + 1:order.index(engine)]
            adds = "; ".join(INGREDIENTS[e] for e in skipped + (engine,))
            head = f"{'N -> infinity: ' if limit else ''}{below} -> {engine} (adds {adds})"
            beyond = [(p, r) for p, r in found if not r["within"]]
            if not beyond:
                out.append(f"{head}: the step in {obs} is within 3 errors at all {len(found)} points.")
                continue
            p, r = max(beyond, key=lambda pr: abs(pr[1]["step"]))
            where = ", ".join(f"{k.split('.')[-1]} = {v:g}" for k, v in p["label"].items())
            sizes = [f"{name} {size:.3g}" for e in skipped + (engine,)
                     for name, size in p.get("context", {}).get(e, {}).items() if size is not None]
            measured = f"; there {', '.join(sizes)}" if sizes else ""
            out.append(f"{head}: the step in {obs} lies beyond 3 errors at {len(beyond)} of {len(found)} "
                       f"points, the largest {r['step']:+.3g} +- {r['step_error']:.2g} ({where}{measured}).")
    out.append(unexplained_sentence(points, observables))
    return out


def unexplained_sentence(points, observables=OBSERVABLES) -> str:
    """What no rung accounts for: the steps beyond 3 errors onto a rung whose ingredient is absent
    at the point (:data:`ABSENT`), with their numbers, or that there are none (and where the
    test could apply)."""
    found, testable = [], 0
    for p in points:
        for obs in observables:
            for r in p["observables"][obs]:
                if r["engine"] in p.get("absent", {}) and r["step"] is not None:
                    testable += 1
                if r["unexplained"]:
                    where = ", ".join(f"{k.split('.')[-1]} = {v:g}" for k, v in p["label"].items())
                    found.append(f"{r['below']} -> {r['engine']} in {obs} {r['step']:+.3g} +- "
                                 f"{r['step_error']:.2g} at {where} ({p['absent'][r['engine']]})")
    if found:
        return f"Unexplained (a step where its rung's ingredient is absent): {'; '.join(found)}."
    if testable:
        return (f"Unexplained: none (of {testable} steps onto a rung whose ingredient is absent at the point, "
                f"none lies beyond 3 errors).")
    return ("Unexplained: none can be named here: no point has a rung whose ingredient is absent by "
            "construction (an elastic gas for dsmc_rest, no bath for dsmc_test), where a step would have "
            "to vanish; every other step is the measured size of its rung's ingredient.")
