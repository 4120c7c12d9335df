"""Report chapter "Design sweep", from the ``sweep`` artifact (nothing is computed here).

Every number comes from ``sweep.yaml``, written by ``auvctl sweep``
(:mod:`auvctl.stages.sweep`): the points' objectives and feasibility, each controller's
Pareto front and best point (:mod:`auvctl.sweep.results`), the study's design judged by
the same rule, the Spearman sensitivities. This module formats them and draws the Pareto
scatter of the first two objectives (:mod:`auvctl.report.sweep_figure`).
"""

from __future__ import annotations

import math

from ..artifacts import fval
from .. import contract
from ..sweep.metrics import UNITS
from .section import RunData, Section
from .sweep_figure import pareto_scatter

__all__ = ["SECTION", "sweep_context"]

SECTION_TITLE = "Design sweep"
LABELS = {"smc": "SMC", "mu": "mu", "lqr": "LQI baseline"}


def _num(v, spec=".4g") -> str:
    x = fval(v)
    return "n/a" if not math.isfinite(x) else format(x + 0.0, spec)


def _metric_label(name: str) -> str:
    unit = UNITS.get(name, "-")
    if name.startswith("mu_"):  # every mu number names its bound
        name = name.replace("mu_upper_bound", "mu upper bound").replace("mu_lower_bound", "mu lower bound")
    return f"{name} [{unit}]" if unit not in ("-", "") else name


def _design_row(label, p, names, keys) -> dict:
    return {"label": label, "values": [_num(p["values"].get(k)) for k in keys],
            "objectives": [_num(p["objectives"].get(n)) for n in names],
            "feasible": bool(p["feasible"]), "reasons": "; ".join(p.get("reasons") or [])}


def sweep_context(run: RunData) -> dict:
    s = run[contract.SWEEP.manifest].summary
    names = [o["metric"] for o in s["objectives"]]
    goals = {o["metric"]: o["goal"] for o in s["objectives"]}
    by_id = {p["id"]: p for p in s["points"]}
    controllers, panels = [], []
    for c, r in s["controllers"].items():
        mine = [p for p in s["points"] if p["controller"] == c]
        study = s["study"]["designs"].get(c)
        keys = r["parameters"]
        rows = [_design_row("the study's design", study, names, keys)] if study else []
        if r["best"]:
            rows.append(_design_row(f"best ({r['best']})", by_id[r["best"]], names, keys))
        front = [by_id[i] for i in r["pareto"]]
        rows += [_design_row(f"Pareto front ({p['id']})", p, names, keys) for p in front if p["id"] != r["best"]]
        failed = [{"id": p["id"], "values": ", ".join(f"{k} = {_num(v)}" for k, v in p["values"].items()),
                   "error": p["error"]} for p in mine if p["status"] != "ok"]
        sens = [{"objective": n, "values": [_num(r["sensitivity_spearman"][n].get(k), ".2f") for k in keys]}
                for n in names]
        controllers.append({"name": c, "label": LABELS.get(c, c), "params": keys, "rows": rows, "failed": failed,
                            "points": r["points"], "n_failed": r["failed"], "feasible": r["feasible"],
                            "fraction": _num(100.0 * fval(r["feasible_fraction"]), ".3g"), "sensitivity": sens})
        panels.append({"title": LABELS.get(c, c), "feasible": [p for p in mine if p["feasible"]],
                       "infeasible": [p for p in mine if not p["feasible"] and p["status"] == "ok"],
                       "front": front, "best": by_id.get(r["best"]), "study": study})
    svg = pareto_scatter(panels, names[:2], [_metric_label(n) for n in names[:2]]) if len(names) >= 2 else None
    constraints = [f"{c['metric']}" + (f" >= {c['min']:g}" if c["min"] is not None else "")
                   + (f" <= {c['max']:g}" if c["max"] is not None else "") for c in s["constraints"]]
    total = len(s["points"])
    line = {"text": (f"A design sweep of {total} points: " + "; ".join(
        f"{x['label']}: {x['feasible']} of {x['points']} feasible" for x in controllers) + "."),
        "href": "#sweep", "chapter": SECTION_TITLE}
    return {"controllers": controllers, "objectives": [f"{goals[n]} {_metric_label(n)}" for n in names],
            "names": [_metric_label(n) for n in names], "constraints": constraints, "method": s["method"],
            "seed": s.get("seed"), "svg": svg, "definitions": s.get("definitions") or {},
            "first_screen_lines": [line], "key_numbers": [("design sweep points", str(total))]}


SECTION = Section(key="sweep", title=SECTION_TITLE, stage="sweep",
                  requires=((contract.SWEEP.manifest, contract.SWEEP.kind),),
                  template="section_sweep.j2", context=sweep_context, spec_section="sweep")
