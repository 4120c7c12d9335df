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
from ..sweep_records import SweepSummary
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
    """A design (a SweepPoint or the study's StudyDesign) as a table row."""
    return {"label": label, "values": [_num(p.values.get(k)) for k in keys],
            "objectives": [_num(p.objectives.get(n)) for n in names],
            "feasible": bool(p.feasible), "reasons": "; ".join(p.reasons or [])}


def sweep_context(run: RunData) -> dict:
    s = SweepSummary.from_dict(run[contract.SWEEP.manifest].summary)
    names = [o["metric"] for o in s.objectives]
    goals = {o["metric"]: o["goal"] for o in s.objectives}
    by_id = {p.id: p for p in s.points}
    controllers, panels = [], []
    tuned = s.conclusions_at_best or {}
    for c, r in s.controllers.items():
        allmine = [p for p in s.points if p.controller == c]
        mine = [p for p in allmine if (p.origin or "sample") == "sample"]
        study = s.study.designs.get(c)
        keys = r.parameters
        rows = [_design_row("the study's design", study, names, keys)] if study else []
        if r.best:
            rows.append(_design_row(f"best ({r.best})", by_id[r.best], names, keys))
        front = [by_id[i] for i in r.pareto]
        rows += [_design_row(f"Pareto front ({p.id})", p, names, keys) for p in front if p.id != r.best]
        failed = [{"id": p.id, "values": ", ".join(f"{k} = {_num(v)}" for k, v in p.values.items()),
                   "error": p.error} for p in mine if p.status != "ok"]
        sens = [{"objective": n, "values": [_num(r.sensitivity_spearman[n].get(k), ".2f") for k in keys]}
                for n in names]
        controllers.append({"name": c, "label": LABELS.get(c, c), "params": keys, "rows": rows, "failed": failed,
                            "points": r.points, "n_failed": r.failed, "feasible": r.feasible,
                            "fraction": _num(100.0 * fval(r.feasible_fraction), ".3g"), "sensitivity": sens})
        tuned_id = ((tuned.get("designs") or {}).get(c) or {}).get("from")
        panels.append({"title": LABELS.get(c, c), "feasible": [p for p in mine if p.feasible],
                       "infeasible": [p for p in mine if not p.feasible and p.status == "ok"],
                       "search": [p for p in allmine if p.origin == "search"],
                       "front": front, "best": by_id.get(r.best), "study": study, "tuned": by_id.get(tuned_id)})
    shown = names[:3]
    svg = pareto_scatter(panels, shown, [_metric_label(n) for n in shown]) if len(names) >= 2 else None
    constraints = [f"{c['metric']}" + (f" >= {c['min']:g}" if c["min"] is not None else "")
                   + (f" <= {c['max']:g}" if c["max"] is not None else "") for c in s.constraints]
    total = len(s.points)
    tc = s.conclusions_at_best or {}
    verdict_text = ""
    if tc.get("status") == "ok":
        verdict_text = (" At each method's best the verdicts " + (
            "do not change." if not tc["changed"] else "change for " + ", ".join(
                f"({v['key']})" + _moved_by(v) for v in tc["verdicts"] if v["changed"]) + "."))
    line = {"text": (f"A design sweep of {total} points: " + "; ".join(
        f"{x['label']}: {x['feasible']} of {x['points']} sampled points feasible" for x in controllers) + "."
        + verdict_text),
        "href": "#sweep", "chapter": SECTION_TITLE}
    return {"controllers": controllers, "objectives": [f"{goals[n]} {_metric_label(n)}" for n in names],
            "search": _search_rows(s, by_id, names), "effort": _effort_rows(s), "tuned": _tuned_context(s),
            "names": [_metric_label(n) for n in names], "constraints": constraints, "method": s.method,
            "seed": s.seed, "svg": svg, "definitions": s.definitions or {},
            "first_screen_lines": [line], "key_numbers": [("design sweep points", str(total))]}


def _moved_by(v: dict) -> str:
    """`` (moved by SMC's tuning alone)``: the methods whose tuning alone changes verdict ``v`` (empty without the
    one-method-at-a-time runs)."""
    alone = v.get("tuned_alone") or {}
    movers = [LABELS.get(c, c) for c, a in alone.items() if a is not None and a != v["hand_tuned"]]
    if not alone:
        return ""
    return f" (moved by {' and '.join(movers)}'s tuning alone)" if movers else " (by neither method's tuning alone)"


def _search_rows(s, by_id, names) -> list[dict]:
    rows = []
    for c, sr in (s.search or {}).items():
        best = by_id.get(sr.best) if sr.best else None
        rows.append({"label": LABELS.get(c, c), "points": sr.distinct_points, "new": sr.new_points,
                     "feasible": sr.feasible, "failed": sr.failed, "generations": sr.generations,
                     "message": sr.message, "best": sr.best or "none feasible",
                     "best_at": sr.best_found_at_evaluation if best else "-",
                     "values": ", ".join(f"{k} = {_num(v)}" for k, v in best.values.items()) if best else "",
                     "objectives": [_num(best.objectives.get(n)) for n in names] if best else []})
    return rows


def _effort_rows(s) -> list[dict]:
    rows = []
    for c, e in (s.tuning_effort or {}).items():
        rows.append({"label": LABELS.get(c, c), "sampled": e["sampled"], "feasible": e["feasible"],
                     "fraction": _num(100.0 * fval(e["feasible_fraction"]), ".3g"),
                     "constraints": [(m, _num(100.0 * fval(v), ".3g")) for m, v in e["constraint_met_fraction"].items()],
                     "search": (f"{e['search_points']} points ({e['search_new_points']} not sampled), best found at "
                                f"point {e['search_best_found_at_evaluation']}" if "search_points" in e else "no search")})
    return rows


_CASE_FIELDS = (("iae_sum", "IAE sum [rad s]", ".4g"), ("overshoot_max_pct", "overshoot max [%]", ".3g"),
                ("angle_limit_fraction", "at angle limit [-]", ".3g"), ("rate_limit_fraction", "at rate limit [-]",
                                                                       ".3g"))


def _numbers_rows(numbers: dict) -> list[dict]:
    """Per controller and metric: the hand-tuned value beside the tuned one (case A/B/C, range, mu bounds)."""
    rows = []
    for c, pair in numbers.items():
        hand, tuned = pair.get("hand_tuned") or {}, pair.get("tuned") or {}
        for role in ("A", "B", "C"):
            h, t = (hand.get("cases") or {}).get(role), (tuned.get("cases") or {}).get(role)
            if h is None and t is None:
                continue
            for key, label, spec in _CASE_FIELDS:
                rows.append({"controller": LABELS.get(c, c), "metric": f"case {role}: {label}",
                             "hand": _num((h or {}).get(key), spec), "tuned": _num((t or {}).get(key), spec)})
            if (h or {}).get("status") != "completed" or (t or {}).get("status") != "completed":
                rows.append({"controller": LABELS.get(c, c), "metric": f"case {role}: status",
                             "hand": (h or {}).get("status", "n/a"), "tuned": (t or {}).get("status", "n/a")})
        hr, tr = hand.get("range") or {}, tuned.get("range") or {}
        if hr or tr:
            rows.append({"controller": LABELS.get(c, c), "metric": "working range, largest passing [rad]",
                         "hand": _num(hr.get("largest_passing_rad"), ".3g"),
                         "tuned": _num(tr.get("largest_passing_rad"), ".3g")})
        for key, label in (("mu_upper_bound", "robust performance mu upper bound"),
                           ("mu_lower_bound", "robust performance mu lower bound")):
            rows.append({"controller": LABELS.get(c, c), "metric": label, "hand": _num(hand.get(key)),
                         "tuned": _num(tuned.get(key))})
    return rows


def _tuned_context(s) -> dict | None:
    t = s.conclusions_at_best
    if not t:
        return None
    study = s.study.designs
    params = []
    for c, d in (t.get("designs") or {}).items():
        keys = s.controllers[c].parameters if c in s.controllers else []
        for k in keys:
            params.append({"controller": LABELS.get(c, c), "key": k, "hand": _num(study[c].values.get(k)),
                           "tuned": _num((d.get("values") or {}).get(k)) if d.get("from") else "(the study's)",
                           "origin": f"{d['origin']} point {d['from']}" if d.get("from") else d.get("origin", "")})
    return {"status": t["status"], "why": t.get("error") or t.get("reason"), "folder": t.get("folder"),
            "params": params, "numbers": _numbers_rows(t.get("numbers") or {}),
            "verdicts": t.get("verdicts") or [], "changed": t.get("changed") or [],
            "alone": [{"controller": c, "label": LABELS.get(c, c), "status": a.get("status"), "folder": a.get("folder")}
                      for c, a in (t.get("tuned_alone") or {}).items()]}


SECTION = Section(key="sweep", title=SECTION_TITLE, stage="sweep",
                  requires=((contract.SWEEP.manifest, contract.SWEEP.kind),),
                  template="section_sweep.j2", context=sweep_context, spec_section="sweep")
