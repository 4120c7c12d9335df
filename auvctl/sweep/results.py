"""Judging sweep points: objectives, constraints, feasibility, Pareto front, best point, sensitivity.

One rule for every point (and for the study's own design, judged beside them): a point
is **feasible** when its design and runs succeeded, every case its metrics read
completed (the comparison's status ``completed``: not diverged), every objective is a
finite number and every constraint holds (``min <= value <= max``). Per controller the
**Pareto front** is the set of feasible points no other feasible point dominates
(:func:`auvctl.sweep.pareto.pareto_mask`, objectives to maximise negated); the **best**
point is the feasible point with the best first objective (ties: the earlier point);
the **sensitivity** of an objective to a parameter is Spearman's rank correlation over
the controller's points whose design succeeded and whose objective is finite (NaN: too
few points or a constant column). The **tuning effort** of a controller is the fraction of
its sampled points that are feasible (``feasible_fraction``; a failed design counts as not
feasible), and per constraint the fraction of its points meeting it
(``constraint_met_fraction``): how much of the sampled design space meets the requirements.
"""

from __future__ import annotations

import math

import numpy as np

from .metrics import metric_case, metric_value
from .pareto import as_minimised, pareto_mask, spearman

__all__ = ["judge_row", "judge", "RUN_FIELDS", "run_independent"]


def judge_row(row: dict | None, sweep: dict, error: str | None = None) -> dict:
    """Objectives, constraint status and feasibility of one controller's row (None: the design failed)."""
    objectives = {o["metric"]: math.nan for o in sweep["objectives"]}
    if row is None:
        return {"objectives": objectives, "constraints": [], "feasible": False,
                "reasons": [error or "no numbers (the design or a run failed)"]}
    reasons = []
    used = [o["metric"] for o in sweep["objectives"]] + [c["metric"] for c in sweep["constraints"]]
    for role in dict.fromkeys(metric_case(m) for m in used if metric_case(m)):
        case = (row.get("cases") or {}).get(role)
        if case is not None and case.get("status") != "completed":
            reasons.append(f"case {role}: {case.get('status')}")
    for o in sweep["objectives"]:
        value, why = metric_value(row, o["metric"])
        objectives[o["metric"]] = value
        if why:
            reasons.append(why)
    constraints = []
    for c in sweep["constraints"]:
        value, why = metric_value(row, c["metric"])
        ok = why is None and (c["max"] is None or value <= c["max"]) and (c["min"] is None or value >= c["min"])
        constraints.append({"metric": c["metric"], "value": value, "max": c["max"], "min": c["min"], "met": ok})
        if why:
            reasons.append(why)
        elif not ok:
            bound = f"> max {c['max']:g}" if c["max"] is not None and value > c["max"] else f"< min {c['min']:g}"
            reasons.append(f"{c['metric']} = {value:.4g} {bound}")
    return {"objectives": objectives, "constraints": constraints, "feasible": not reasons,
            "reasons": list(dict.fromkeys(reasons))}


def judge(points: list[dict], sweep: dict) -> dict:
    """Per controller of ``sweep.controllers``: the front, the best point, the counts, the sensitivity.

    ``points``: dicts with ``id``, ``controller``, ``values`` ({key: value}), ``status``
    (``ok`` or ``failed``) and the judged fields of :func:`judge_row` (``objectives``,
    ``feasible``), in sweep order.
    """
    goals = [o["goal"] for o in sweep["objectives"]]
    names = [o["metric"] for o in sweep["objectives"]]
    out = {}
    for c in sweep["controllers"]:
        mine = [p for p in points if p["controller"] == c]
        keys = list(dict.fromkeys(k for p in mine for k in p["values"]))
        f = as_minimised([[p["objectives"][n] for n in names] for p in mine], goals) if mine else np.zeros((0, len(names)))
        feasible = np.array([bool(p["feasible"]) for p in mine], bool)
        front = pareto_mask(f, feasible) if mine else np.zeros(0, bool)
        order = np.lexsort(f[front].T[::-1]) if front.any() else []
        front_ids = [mine[i]["id"] for i in np.flatnonzero(front)[order]]
        best = None
        if feasible.any():
            cand = np.flatnonzero(feasible)
            best = mine[int(cand[np.argmin(f[cand, 0])])]["id"]  # argmin: the first of equal values
        ok = [p for p in mine if p["status"] == "ok"]
        sens = {n: {k: spearman([p["values"].get(k, math.nan) for p in ok], [p["objectives"][n] for p in ok])
                    for k in keys} for n in names}
        met = {m["metric"]: (sum(any(x["metric"] == m["metric"] and x["met"] for x in p["constraints"]) for p in mine)
                             / len(mine) if mine else math.nan) for m in sweep["constraints"]}
        out[c] = {"points": len(mine), "failed": sum(p["status"] != "ok" for p in mine),
                  "feasible": int(feasible.sum()),
                  "feasible_fraction": float(feasible.mean()) if mine else math.nan,
                  "constraint_met_fraction": met,
                  "pareto": front_ids, "best": best, "parameters": keys, "sensitivity_spearman": sens}
    return out


#: fields of sweep.yaml that say how and when it ran, not what it found (a compare.yaml sha256 covers its
#: provenance: command line, time)
RUN_FIELDS = ("seconds", "stages", "ran", "wall_time_s", "points_computed", "workers", "executed_on", "compare_sha256")


def run_independent(summary):
    """``summary`` (sweep.yaml) without :data:`RUN_FIELDS` at any depth: what must not depend on the
    number of workers, the executor or an interruption (compare two runs with ``==``)."""
    if isinstance(summary, dict):
        return {k: run_independent(v) for k, v in summary.items() if k not in RUN_FIELDS}
    if isinstance(summary, list):
        return [run_independent(v) for v in summary]
    return summary
