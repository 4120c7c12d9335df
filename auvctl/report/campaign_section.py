"""Report chapter from the ``campaign`` artifact (Monte Carlo robustness, ``auvctl campaign``).

What the campaign sampled (the uncertainty set, :mod:`auvctl.campaign.sampling`),
what a run must meet to pass (:mod:`auvctl.campaign.worker`), where and how fast
it ran; then per scenario and controller the success rate with its 95 % Wilson
score interval (Wilson 1927), the percentiles of the metrics, the distribution of
the summed IAE (histograms, from ``campaign.npz``), the Spearman rank correlation
of every sampled parameter with the IAE (:mod:`auvctl.campaign.statistics`), the
worst samples and the time responses of the worst one (re-simulated by the stage).

Two reading rules are stated in the chapter and computed here:

- two success rates differ when their 95 % intervals do not overlap (a
  conservative test: overlapping intervals may still hide a difference);
- a Spearman coefficient with |rho| < 1.96 / sqrt(N - 1) is within the 95 % range
  of a parameter with no influence (large-sample null distribution of rho, whose
  variance is 1 / (N - 1); Kendall & Stuart, *The Advanced Theory of Statistics*,
  vol. 2, ch. 31).
"""

from __future__ import annotations

import math

import numpy as np

from .. import contract
from ..campaign.statistics import compare_success_rates
from ..campaign_records import CampaignSummary, SuccessComparison
from ..records import read_record
from ..simulation.scenario import CHANNELS
from . import figures
from .analysis_section import controller_label, fval
from .section import RunData, Section
from ..simulation.scenario import measurement_floor

__all__ = ["SECTION", "campaign_context", "parameter_meaning", "parameter_unit", "mode_text", "bounds_text", "pct",
           "ci_text", "significance_threshold", "most_influential", "METRICS", "KIND_MEANING"]

#: (key in the percentiles, heading, unit, scale, format) of the percentile table
METRICS = (("iae_sum", "IAE, sum over phi, theta, psi", "rad s", 1.0, ".4g"),
           ("peak_error_max", "peak error, largest channel", "rad", 1.0, ".4g"),
           ("steady_state_error_max", "steady-state error, largest channel", "rad", 1.0, ".3g"),
           ("fin_saturated_fraction", "time with a fin at its angle limit", "%", 100.0, ".3g"))

#: what each kind of parameter name means (sampling.py, worker.py), shown for the kinds present
KIND_MEANING = {
    "hull": "hull.<coefficient>: a hydrodynamic coefficient of the hull (after the fins' share was removed), "
            "multiplied by the sampled factor (relative) or offset by the sampled value in SI units (absolute).",
    "fins": "fins.<attribute>: the fin area, lift slope or drag factor of every fin at once, by the same factor "
            "(relative) or offset (absolute).",
    "fin": "fin.<name>.<attribute>: the same for one fin only.",
    "body": "body.<key>: a mass property (weight, buoyancy, inertia, centre of gravity); the model is rebuilt, "
            "the controllers keep their nominal design and the nominal trim inputs, so the vehicle starts "
            "slightly out of trim.",
    "current": "current.speed [m/s] and current.direction_deg [deg from north]: a horizontal current fixed in "
               "the earth frame, used as sampled whatever the mode (it replaces the scenario's current when "
               "its speed is not zero).",
    "initial": "initial.<state>: an offset added to the trim state at t = 0 (rad, m/s, rad/s), whatever the mode.",
}
_ATTR = {"area": "area", "lift_slope": "lift slope", "drag_factor": "drag factor"}
_ATTR_UNIT = {"area": "m²", "lift_slope": "1/rad", "drag_factor": "-"}
_BODY = {"weight": ("weight", "N"), "buoyancy": ("buoyancy", "N"), "Ixx": ("roll inertia Ixx", "kg m²"),
         "Iyy": ("pitch inertia Iyy", "kg m²"), "Izz": ("yaw inertia Izz", "kg m²"),
         "zg": ("vertical position of the centre of gravity zg", "m"),
         "xg": ("axial position of the centre of gravity xg", "m")}
_STATE_UNIT = {"phi": "rad", "theta": "rad", "psi": "rad", "u": "m/s", "v": "m/s", "w": "m/s",
               "p": "rad/s", "q": "rad/s", "r": "rad/s"}
_DIST = {"uniform": "uniform", "normal": "normal", "truncated_normal": "truncated normal"}


def pct(fraction, spec: str = ".1f") -> str:
    """A fraction as a percentage without the sign (``0.975`` -> ``97.5``); 'n/a' for NaN."""
    v = fval(fraction)
    return "n/a" if not math.isfinite(v) else format(100.0 * v + 0.0, spec)


def ci_text(ci) -> str:
    """A 95 % interval of a rate as ``[94.3, 98.9] %``."""
    return f"[{pct(ci[0])}, {pct(ci[1])}] %"


def significance_threshold(n: int) -> float:
    """|rho| below which a Spearman coefficient of ``n`` samples is consistent with no influence (95 %)."""
    return 1.959963984540054 / math.sqrt(n - 1) if n > 1 else math.inf


def parameter_meaning(name: str) -> str:
    """What a parameter name addresses, in words."""
    parts = name.split(".")
    head = parts[0]
    if head == "hull":
        return f"hull coefficient {parts[1]}"
    if head == "fins":
        return f"{_ATTR.get(parts[1], parts[1])} of every fin"
    if head == "fin":
        return f"{_ATTR.get(parts[2], parts[2])} of fin {parts[1]}"
    if head == "body":
        return _BODY.get(parts[1], (parts[1], ""))[0]
    if name == "current.speed":
        return "current speed (earth frame)"
    if name == "current.direction_deg":
        return "current direction, from north"
    if head == "initial":
        return f"initial offset of {parts[1]}"
    return name


def parameter_unit(p: dict) -> str:
    """Unit of the sampled value of parameter ``p`` (a factor is '-')."""
    parts = p["name"].split(".")
    head = parts[0]
    if head == "current":
        return "m/s" if parts[1] == "speed" else "deg"
    if head == "initial":
        return _STATE_UNIT.get(parts[1], "")
    if p.get("mode", "relative") == "relative":
        return "- (factor)"
    if head in ("fins", "fin"):
        return _ATTR_UNIT.get(parts[-1], "")
    if head == "body":
        return _BODY.get(parts[1], ("", ""))[1]
    return "SI"


def mode_text(p: dict) -> str:
    """How the sampled value acts: factor, offset or value (current and initial ignore the mode)."""
    head = p["name"].split(".")[0]
    if head == "current":
        return "value"
    if head == "initial":
        return "offset of the trim state"
    return "relative (factor)" if p.get("mode", "relative") == "relative" else "absolute (offset)"


def bounds_text(p: dict) -> str:
    """The distribution's numbers: ``[low, high]``, ``mean m, std s`` or both."""
    kind = p["distribution"]
    if kind == "uniform":
        return f"[{fval(p['low']):g}, {fval(p['high']):g}]"
    text = f"mean {fval(p['mean']):g}, std {fval(p['std']):g}"
    if kind == "truncated_normal":
        text += f", truncated to [{fval(p['low']):g}, {fval(p['high']):g}]"
    return text


def most_influential(sens_by_controller: dict):
    """(parameter, rho, controller) of the largest |Spearman rho| of a scenario; None if none is defined."""
    best = None
    for ctrl, sens in sens_by_controller.items():
        for p, rho in sens.items():
            r = fval(rho)
            if math.isfinite(r) and (best is None or abs(r) > abs(best[1])):
                best = (p, r, ctrl)
    return best


def _success(s: CampaignSummary) -> tuple[list, list]:
    rows, verdicts = [], []
    for sc in s.scenarios:
        res = s.results[sc]
        for c in s.controllers:
            r = res[c]
            n = int(r.samples)
            rows.append({"scenario": sc, "controller": controller_label(c), "samples": n,
                         "passed": int(round(fval(r.success_rate) * n)), "rate": pct(r.success_rate),
                         "ci": ci_text(r.success_rate_ci95), "diverged": int(r.diverged)})
    # the verdicts are the campaign stage's (auvctl.campaign.statistics.compare_success_rates); an artifact
    # written before it stored them gets them from the same function
    comparisons = s.success_comparisons
    if comparisons is None:
        plain = {sc: {c: {"success_rate_ci95": r.success_rate_ci95} for c, r in per.items()}
                 for sc, per in s.results.items()}
        comparisons = [SuccessComparison.from_dict(x)
                       for x in compare_success_rates(plain, list(s.scenarios), list(s.controllers))]
    for cmp in comparisons:
        sc, (a, b) = cmp.scenario, cmp.controllers
        ra, rb = s.results[sc][a], s.results[sc][b]
        na, nb = controller_label(a), controller_label(b)
        head = (f"Scenario {sc}: {na} passes {pct(ra.success_rate)} % {ci_text(ra.success_rate_ci95)}, "
                f"{nb} {pct(rb.success_rate)} % {ci_text(rb.success_rate_ci95)}")
        if cmp.separated:
            verdicts.append(f"{head}: the intervals do not overlap, {controller_label(cmp.better)} passes more often.")
        else:
            verdicts.append(f"{head}: the intervals overlap, so {int(ra.samples)} samples do not "
                            f"separate the two controllers.")
    return rows, verdicts


def _percentiles(s: CampaignSummary) -> list:
    rows = []
    for key, title, unit, scale, spec in METRICS:
        first = True
        for sc in s.scenarios:
            for c in s.controllers:
                q = s.results[sc][c].percentiles[key]
                rows.append({"metric": title, "unit": unit, "scenario": sc, "controller": controller_label(c),
                             "group": first, "cells": [format(scale * fval(q[p]) + 0.0, spec)
                                                       if math.isfinite(fval(q[p])) else "n/a"
                                                       for p in ("p5", "p50", "p95")]})
                first = False
    return rows


def _sensitivity(s: CampaignSummary, names: list, threshold: float) -> dict:
    cols = [(sc, c) for sc in s.scenarios for c in s.controllers]
    rows = []
    for p in names:
        cells, strongest = [], 0.0
        for sc, c in cols:
            r = fval(s.results[sc][c].sensitivity_spearman_iae.get(p))
            ok = math.isfinite(r)
            strongest = max(strongest, abs(r) if ok else 0.0)
            cells.append({"text": f"{r:+.2f}" if ok else "n/a", "significant": ok and abs(r) >= threshold,
                          "value": r})
        rows.append({"name": p, "meaning": parameter_meaning(p), "cells": cells, "strongest": strongest})
    rows.sort(key=lambda row: -row["strongest"])
    for k in range(len(cols)):  # the largest |rho| of each column
        vals = [abs(row["cells"][k]["value"]) if math.isfinite(row["cells"][k]["value"]) else -1.0 for row in rows]
        if vals and max(vals) >= 0:
            rows[int(np.argmax(vals))]["cells"][k]["largest"] = True
    for row in rows:
        for cell in row["cells"]:
            cell.setdefault("largest", False)
    return {"columns": [{"scenario": sc, "controller": controller_label(c)} for sc, c in cols], "rows": rows}


def _worst(s: CampaignSummary, names: list) -> list:
    groups = []
    for sc in s.scenarios:
        for c in s.controllers:
            rows = [{"sample": int(w.sample), "passed": bool(w.passed), "diverged": bool(w.diverged),
                     "iae": fval(w.iae_sum), "peak": fval(w.peak_error_max),
                     "values": [fval(w.values[p]) for p in names]} for w in s.results[sc][c].worst]
            groups.append({"scenario": sc, "controller": controller_label(c), "rows": rows})
    return groups


def _scenario(name: str, spec: dict) -> dict:
    """Name, description and the steady-state error any controller must leave (static output uncertainty)."""
    floor = measurement_floor({"references": spec.get("references") or {}, **spec}) if spec else None
    return {"name": name, "description": spec.get("description") or "",
            "floor": None if floor is None else [f"{v:.3g}" for v in floor],
            "floor_max": None if floor is None else float(np.max(floor))}


def campaign_context(run: RunData) -> dict:
    art = run[contract.CAMPAIGN.manifest]
    s, z = CampaignSummary.from_dict(art.summary), read_record(art)
    sim = run.study.spec.get("simulate") or {}
    params = list(s.parameters)
    names = [p["name"] for p in params]
    scen, ctrls = list(s.scenarios), list(s.controllers)
    n = int(s.samples)
    threshold = significance_threshold(n)
    spec_scen = {sc["name"]: sc for sc in sim.get("scenarios") or []}
    noisy = [sc["name"] for sc in sim.get("scenarios") or [] if sc["name"] in scen and fval(sc.get("noise_power", 0)) > 0]

    hist = figures.sample_histograms(
        [(f"Scenario {sc}", [(controller_label(c), z.column(sc, c, "iae_sum"))
                             for c in ctrls]) for sc in scen],
        xlabel="IAE summed over phi, theta, psi [rad s]", title=f"Distribution of the IAE over {n} samples")

    panels, influence = [], []
    for sc in scen:
        best = most_influential({c: s.results[sc][c].sensitivity_spearman_iae for c in ctrls})
        if best is None:
            continue
        p, rho, c_best = best
        par = params[names.index(p)]
        influence.append({"scenario": sc, "parameter": p, "meaning": parameter_meaning(p), "rho": f"{rho:+.2f}",
                          "controller": controller_label(c_best)})
        panels.append({"title": f"Scenario {sc}: IAE against {p} (largest |rho| = {abs(rho):.2f}, {controller_label(c_best)})",
                       "xlabel": f"{p}: {parameter_meaning(p)}"
                                 + (", factor on the nominal [-]" if parameter_unit(par).startswith("-")
                                    else f" [{parameter_unit(par)}]"),
                       "series": [{"label": controller_label(c),
                                   "x": z.parameter(p), "y": z.column(sc, c, "iae_sum"),
                                   "passed": z.column(sc, c, "passed") > 0.5}
                                  for c in ctrls]})
    scatter = figures.parameter_scatter(panels, ylabel="IAE sum [rad s]",
                                        title="IAE against the most influential parameter") if panels else None

    worst_figs = []
    for sc in scen:
        cols, text = [], []
        for c in ctrls:
            ws = z.worst.get(sc, {}).get(c)
            if ws is None:
                continue
            w = s.results[sc][c].worst[0]
            verdict = "diverged" if w.diverged else "passed" if w.passed else "failed"
            cols.append({"title": f"{controller_label(c)}: sample {ws.sample} ({verdict})",
                         "t": ws.t, "attitude": np.asarray(ws.attitude, float), "reference": ws.references})
            text.append(f"{controller_label(c)} sample {ws.sample} ({verdict}, IAE "
                        f"{fval(w.iae_sum):.4g} rad s)")
        if cols:
            worst_figs.append({"scenario": sc, "runs": "; ".join(text), "svg": figures.worst_case_responses(
                CHANNELS, cols, title=f"Scenario {sc}: worst sample of each controller")})

    success, verdicts = _success(s)
    worst = _worst(s, names)
    key_numbers = [(f"campaign {r['scenario']}, {r['controller']}: success",
                    f"{r['rate']} % {r['ci']} (95 % Wilson), {r['samples']} samples") for r in success]
    crit = s.pass_criteria
    return {
        "samples": n, "seed": int(s.seed), "executed_on": s.executed_on, "wall_time_s": fval(s.wall_time_s),
        "simulations": int(s.simulations),
        "throughput": fval(s.throughput_simulations_per_minute),
        "throughput_note": s.note_throughput or "",
        "scenarios": [_scenario(sc, spec_scen.get(sc, {})) for sc in scen],
        "controllers": [controller_label(c) for c in ctrls],
        "noisy": noisy,
        "parameters": [{"name": p["name"], "meaning": parameter_meaning(p["name"]),
                        "distribution": _DIST.get(p["distribution"], p["distribution"]), "bounds": bounds_text(p),
                        "unit": parameter_unit(p), "mode": mode_text(p)} for p in params],
        "kinds": [KIND_MEANING[k] for k in KIND_MEANING if any(nm.split(".")[0] == k for nm in names)],
        "criteria": {"steady_state_error_max": fval(crit["steady_state_error_max"]),
                     "peak_error_max": fval(crit["peak_error_max"])},
        "final_window": fval(sim.get("final_window", math.nan)),
        "speed_bound": fval(sim.get("speed_bound", math.nan)),
        "success": success, "verdicts": verdicts,
        "percentiles": _percentiles(s),
        "histogram_svg": hist, "scatter_svg": scatter, "influence": influence,
        "sensitivity": _sensitivity(s, names, threshold), "threshold": threshold,
        "worst": worst, "worst_count": max((len(g["rows"]) for g in worst), default=0),
        "parameter_names": names, "worst_figures": worst_figs,
        "key_numbers": key_numbers,
    }


SECTION = Section(key="campaign", title="Monte Carlo campaign", stage="campaign",
                  requires=(contract.CAMPAIGN.requires,),
                  template="section_campaign.j2", context=campaign_context)
