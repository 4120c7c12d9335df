"""Report chapter from the ``robustness`` artifact (real parametric uncertainty, issue 15).

Formats what the stage computed (:mod:`auvctl.stages.robustness`): the parameters and
their ranges, per controller the robust stability margin with its two bounds (each
with the label the artifact stores), the crossing frequency and the destabilising
parameter set, the worst-case gains with their bounds and worst set, the nonlinear
runs of those sets with the campaign's verdict, and the campaign's Monte Carlo
success rates beside the guaranteed margin when a campaign was run. The figure shows
the mixed-mu upper and lower bounds of the robust stability problem over frequency
(:func:`auvctl.report.figures.robust_stability_mu`), a second one those of the robust
performance problem (parametric blocks and the study's performance weight), and, when
the stage designed it, the mixed-mu controller's D-K iterations and bounds beside the
complex-block mu design's on the same problem. Nothing is computed here.
"""

from __future__ import annotations

import math

from .. import contract
from ..artifacts import fval
from ..records import read_record
from ..robustness_records import RobustnessSummary
from . import figures
from .analysis_section import controller_label
from .section import RunData, Section

__all__ = ["SECTION", "robustness_context", "MANIFEST", "KIND", "set_text"]

#: the artifact this chapter formats (auvctl.contract)
MANIFEST, KIND = contract.ROBUSTNESS.requires


def _g(v, spec=".4g") -> str:
    x = fval(v)
    if math.isnan(x):
        return "n/a"
    return "inf" if math.isinf(x) else format(x + 0.0, spec)


def set_text(rows) -> str:
    """A parameter set as ``hull.Muw +1.00 (1.02e+04)``, one entry per parameter."""
    if not rows:
        return "none found"
    return "; ".join(f"{r['name']} {fval(r['delta']):+.3g} ({_g(r['value'], '.4g')})" for r in rows)


def _verdict(case) -> str | None:
    return None if case is None else ("pass" if case["passed"] else "FAIL")


def robustness_context(run: RunData) -> dict:
    art = run[MANIFEST]
    s, z = RobustnessSummary.from_dict(art.summary), read_record(art)
    curves, controllers, key_numbers, rp_curves = [], [], [], []
    scenarios = s.nonlinear_check["scenarios"]
    for name, c in s.controllers.items():
        m = c.margin
        label = controller_label(name)
        mu = z.margins[name]
        curves.append({"label": label, "omega": mu.omega, "upper": mu.mu_upper, "lower": mu.mu_lower,
                       "at_zero": (fval(m.mu_at_zero_frequency["upper_bound"]),
                                   fval(m.mu_at_zero_frequency["lower_bound"]))})
        gains = [{"channel": ch, "scale": _g(g.scale, ".3g"), "over_ranges": g.over_ranges,
                  "lower": _g(g.gain_lower), "lower_at": _g(g.gain_lower_frequency_rad_s, ".3g"),
                  "upper": _g(g.gain_upper), "upper_at": _g(g.gain_upper_frequency_rad_s, ".3g"),
                  "nominal": _g(g.nominal_gain), "worst_set": set_text(g.worst_set)}
                 for ch, g in c.worst_case_gain.items()]
        runs = [{"label": r.label, "scaling": _g(r.scaling, ".3g"), "linear_stable": r.linear_stable,
                 "linear_pole": _g(r.linear_max_real_pole, ".3g"),
                 "cases": [_verdict(r.cases.get(sc)) for sc in scenarios],
                 "details": [r.cases.get(sc) for sc in scenarios]} for r in c.nonlinear]
        camp = c.campaign
        camp_rows = []
        if camp:
            for sc, row in camp.scenarios.items():
                ci = row["success_rate_ci95"]
                camp_rows.append({"scenario": sc, "samples": row["samples"],
                                  "rate": _g(100 * fval(row["success_rate"]), ".3g"),
                                  "ci": f"[{_g(100 * fval(ci[0]), '.3g')}, {_g(100 * fval(ci[1]), '.3g')}]",
                                  "inside": row.get("samples_inside_guaranteed_box"),
                                  "inside_passed": row.get("passed_inside_guaranteed_box"),
                                  "smallest_failing": _g(row.get("smallest_failing_scaling"), ".3g"),
                                  "largest": _g(row.get("largest_sample_scaling"), ".3g")})
        controllers.append({
            "name": name, "label": label, "order": c.order,
            "lower": _g(m.lower), "lower_label": m.lower_label, "upper": _g(m.upper),
            "upper_label": m.upper_label, "stable_over_ranges": m.robustly_stable_over_ranges,
            "within_ranges": m.destabilising_set_within_ranges,
            "crossing": _g(m.crossing_frequency_rad_s, ".3g"), "source": m.destabilising_source,
            "mu_up_peak": _g(m.mu_upper_bound_peak), "mu_up_at": _g(m.mu_upper_bound_peak_frequency_rad_s, ".3g"),
            "mu_lo_peak": _g(m.mu_lower_bound_peak), "mu_lo_at": _g(m.mu_lower_bound_peak_frequency_rad_s, ".3g"),
            "set": m.destabilising_set or [], "set_text": set_text(m.destabilising_set),
            "nominal_pole": _g(m.nominal_closed_loop_max_real_pole, ".3g"),
            "gains": gains, "runs": runs, "campaign": camp_rows,
            "campaign_rule": camp.scaling_rule if camp else None,
            "campaign_other": (camp.other_campaign_parameters if camp else None) or []})
        rp = c.robust_performance
        if rp is not None:
            rpz = z.robust_performance[name]
            rp_curves.append({"label": label, "omega": rpz.omega, "upper": rpz.mu_upper, "lower": rpz.mu_lower,
                              "at_zero": (fval(rp.at_zero_frequency["upper_bound"]),
                                          fval(rp.at_zero_frequency["lower_bound"]))})
        controllers[-1]["rp"] = None if rp is None else {
            "upper": _g(rp.upper_peak), "upper_at": _g(rp.upper_peak_frequency_rad_s, ".3g"),
            "lower": _g(rp.lower_peak), "lower_at": _g(rp.lower_peak_frequency_rad_s, ".3g"),
            "nominal": _g(rp.nominal_weighted_S_o_peak), "achieved": rp.achieved,
            "upper_label": rp.upper_label, "lower_label": rp.lower_label}
        key_numbers.append((f"robust stability margin, {label}",
                            f"{_g(m.lower, '.3g')} (guaranteed) .. {_g(m.upper, '.3g')} (destabilising set)"))
    fig = figures.robust_stability_mu(curves, title="robust stability over the parameter ranges: mixed mu bounds")
    rp_fig = (figures.robust_stability_mu(rp_curves, title="robust performance over the parameter ranges: mixed mu "
                                          "bounds", limit_label="mu = 1 (robust performance at the ranges)")
              if rp_curves else None)
    syn = _synthesis_context(s.synthesis)
    if syn is not None:
        key_numbers.append(("mixed-mu design (order " + str(syn["order"]) + ")",
                            f"mixed mu {syn['upper']} (upper) .. {syn['lower']} (lower) over "
                            f"{syn['range_scale']} x the ranges"))
    nl = s.nonlinear_check
    return {
        "parameters": [{**p.to_dict(), "nominal": _g(p.nominal, ".6g"), "low": _g(p.low, ".6g"),
                        "high": _g(p.high, ".6g")} for p in s.parameters],
        "parameter_source": s.parameter_source, "normalisation": s.normalisation,
        "lft": s.lft, "grid": s.frequency_grid_rad_s, "scale_rule": s.worst_case_gain_scale_rule,
        "scenarios": scenarios, "criteria": nl["pass_criteria"], "criteria_source": nl["pass_criteria_source"],
        "perturbation": nl["perturbation"], "controllers": controllers, "figure": fig,
        "key_numbers": key_numbers, "rp_figure": rp_fig, "rp_rule": s.robust_performance_rule,
        "weights_source": s.performance_weight_source, "synthesis": syn,
    }


def _synthesis_context(syn) -> dict | None:
    """The mixed-mu design's rows (the artifact's ``synthesis`` entry), or None."""
    if not syn:
        return None
    m, c = syn["mixed_mu"], syn.get("complex_design_on_same_problem")
    return {"range_scale": _g(syn["range_scale"], ".3g"), "order": syn["order"], "full_order": syn["full_order"],
            "method": syn["method"], "structure": syn["structure"], "guarantee": syn["guarantee"],
            "upper": _g(m["mu_upper_bound_peak"]), "upper_at": _g(m["mu_upper_bound_peak_frequency_rad_s"], ".3g"),
            "lower": _g(m["mu_lower_bound_peak"]), "lower_at": _g(m["mu_lower_bound_peak_frequency_rad_s"], ".3g"),
            "cover": _g(syn["cover_mu_upper_bound_peak"]), "time": _g(syn["synthesis_time_s"], ".3g"),
            "simulated_as": syn["simulated_as"], "selected": syn["selected_iteration"],
            "iterations": [{"iteration": r["iteration"], "cover": _g(r["cover_mu_upper_bound_peak"]),
                            "mixed": _g(r["mixed_mu_upper_bound_peak"]), "order": r["controller_order"]}
                           for r in syn["iterations"]],
            "complex": None if c is None else {"upper": _g(c["mu_upper_bound_peak"]),
                                               "lower": _g(c["mu_lower_bound_peak"]), "order": c["order"]}}


SECTION = Section(key="robustness", title="Robustness to real parameter uncertainty", stage="robustness",
                  requires=((MANIFEST, KIND),), template="section_robustness.j2", context=robustness_context,
                  spec_section="robustness")
