"""Tables for docs/theory.md: moments vs gc vs master, and the linear-stability map.

``python -m theory.tables`` prints both as Markdown (takes about a minute).
"""

from __future__ import annotations

import math

from granratchet_md.spec import load_spec
from granratchet_md.timescales import timescales

from .collision_integrals import CollisionModel
from .gas import stationary_temperature
from .master import solve
from .moments import MomentEquations, NoStationaryState, stability

EPS2 = (0.01, 0.1, 1.0, 10.0)
ALPHA2 = (0.3, 0.6, 0.9)


def comparison_rows(base: str = "triangle", eps2=EPS2, alpha2=ALPHA2) -> list[dict]:
    """<V>/V_th (V_th = sqrt(2 T_r/M)) and eta from the three theory engines, alpha_1 = 1."""
    rows = []
    for e2 in eps2:
        for a2 in alpha2:
            spec = load_spec(base).replace({"object.mass_ratio": e2, "object.restitution_left": 1.0,
                                            "object.restitution_right": a2})
            row = {"eps2": e2, "alpha2": a2}
            for closure in ("moments", "gc"):
                try:
                    X = MomentEquations(spec, closure).stationary()
                    row[closure] = (X[0] / math.sqrt(2 * X[1] / spec.object.mass), X[1] / X[5])
                except NoStationaryState:
                    row[closure] = None
            sol = solve(CollisionModel.from_spec(spec, n_theta=16), stationary_temperature(spec))
            row["master"] = (sol["mean_V"] / math.sqrt(2 * sol["T_r"] / spec.object.mass), sol["eta"])
            rows.append(row)
    return rows


def stability_rows(spec, eps2=EPS2, alpha2=ALPHA2, closure: str = "moments") -> list[dict]:
    """Slowest relaxation rate and stability of the fixed point over (eps^2, alpha_2)."""
    rows = []
    for e2 in eps2:
        for a2 in alpha2:
            s = spec.replace({"object.mass_ratio": e2, "object.restitution_right": a2})
            eqs = MomentEquations(s, closure)
            try:
                X = eqs.stationary()
            except NoStationaryState:
                rows.append({"eps2": e2, "alpha2": a2, "stable": None})
                continue
            st = stability(eqs.jacobian(X))
            rows.append({"eps2": e2, "alpha2": a2, "stable": st["stable"],
                         "slowest": max(st["relaxation_times"]), "fastest": min(st["relaxation_times"]),
                         "oscillatory": any(abs(i) > 1e-3 * abs(r) for r, i in
                                            zip(st["eigenvalues_real"], st["eigenvalues_imag"])),
                         "regime": timescales(s, T_g=X[5], T_r=X[1]).regime})
    return rows


def _fmt(pair):
    return "no root" if pair is None else f"{pair[0]:.4f} / {pair[1]:.4f}"


def markdown() -> str:
    out = ["| eps^2 | alpha_2 | moments <V>/V_th / eta | gc <V>/V_th / eta | master <V>/V_th / eta |",
           "|---|---|---|---|---|"]
    for r in comparison_rows():
        out.append(f"| {r['eps2']} | {r['alpha2']} | {_fmt(r['moments'])} | {_fmt(r['gc'])} | {_fmt(r['master'])} |")
    regimes = {"iii": load_spec("triangle"),
               "ii": load_spec("triangle").replace({"gas.n_disks": 80, "gas.box": [50.0, 50.0],
                                                    "bath.relaxation_time": 1.0e4})}
    for name, spec in regimes.items():
        for closure in ("moments", "gc"):
            out += ["", f"Stability ({closure}), regime ({name}) base: N = {spec.gas.n_disks}, "
                        f"box = {list(spec.gas.box)}, tau_b = {spec.bath.relaxation_time}", "",
                    "| eps^2 | alpha_2 | regime | stable | slowest relaxation time | fastest | complex pair |",
                    "|---|---|---|---|---|---|---|"]
            for r in stability_rows(spec, closure=closure):
                if r["stable"] is None:
                    out.append(f"| {r['eps2']} | {r['alpha2']} | - | no fixed point | | | |")
                    continue
                out.append(f"| {r['eps2']} | {r['alpha2']} | {r['regime']} | {r['stable']} | {r['slowest']:.4g} | "
                           f"{r['fastest']:.4g} | {r['oscillatory']} |")
    return "\n".join(out)


if __name__ == "__main__":
    print(markdown())
