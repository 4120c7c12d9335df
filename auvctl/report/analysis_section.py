"""Report chapter from the ``analyze`` artifact (method.md section 4, applied to both controllers).

For the small-signal equivalent of the sliding mode controller and for the mu
controller: closed-loop poles, the singular values of S_o, T_o and K S_o
against the study's bounds, nominal performance, robust stability and robust
performance (mu upper and lower bound), loop-at-a-time classical and disk
margins, and the multivariable disk margin from the mu upper bound
(guaranteed) and the mu lower bound (destabilising); the input side (S_i, S_o G, the
responses to a constant fin bias and a steady current, and the closed-loop poles left on
plant poles or slow, with the thresholds of auvctl.analysis.input_side). Disk margins follow
Seiler, Packard & Gahinet, "An introduction to disk margins", IEEE Control
Systems 40(5), 2020: a balanced disk margin alpha guarantees simultaneous gain
variations in [(2 - alpha)/(2 + alpha), (2 + alpha)/(2 - alpha)] or phase
variations of +/- 2 atan(alpha / 2).
"""

from __future__ import annotations

import math

import numpy as np

from .. import contract
from ..artifacts import fval
from ..records import LinearizeRecord, read_record
from ..result_records import AnalyzeRecord
from ..result_summaries import AnalyzedControllerSummary
from markupsafe import Markup

from . import figures
from .mu_section import mu_span
from .section import RunData, Section, as_complex, pole_text, poles_text, sorted_poles

__all__ = ["SECTION", "analysis_context", "CONTROLLER_LABEL", "controller_label", "disk_ranges", "fval",
           "edge_note"]

#: How each controller is named in the report.
CONTROLLER_LABEL = {"smc": "SMC", "mu": "mu", "lqr": "LQI baseline", "mu_mixed": "mixed-mu design"}
_ANALYSIS_LABEL = {"smc": "SMC (small-signal equivalent)", "mu": "mu controller", "lqr": "LQI baseline"}
#: slowest closed-loop poles listed per controller
_SLOWEST = 6


def controller_label(name: str, analysis: bool = False) -> str:
    """Display name of a controller (``smc`` -> SMC)."""
    return (_ANALYSIS_LABEL if analysis else CONTROLLER_LABEL).get(name, name)


def disk_ranges(alpha: float) -> dict:
    """Gain range (factors, and dB) and phase margin [deg] guaranteed by a balanced disk margin alpha."""
    a = fval(alpha)
    if not math.isfinite(a):
        return {"low": 0.0, "high": math.inf, "low_db": -math.inf, "high_db": math.inf, "phase_deg": 90.0}
    phase = math.degrees(2.0 * math.atan(a / 2.0))
    if a >= 2.0:
        return {"low": 0.0, "high": math.inf, "low_db": -math.inf, "high_db": math.inf, "phase_deg": phase}
    lo, hi = (2.0 - a) / (2.0 + a), (2.0 + a) / (2.0 - a)
    return {"low": lo, "high": hi, "low_db": 20 * math.log10(lo), "high_db": 20 * math.log10(hi),
            "phase_deg": phase}


def edge_note(w: float, grid) -> str:
    """A warning when a peak sits at an end of the analysed frequency grid (the supremum may lie beyond)."""
    lo, hi = float(grid[0]), float(grid[-1])
    if math.isclose(w, lo, rel_tol=1e-6):
        return f" The peak is at the lowest frequency analysed ({lo:g} rad/s); the supremum may lie below it."
    if math.isclose(w, hi, rel_tol=1e-6):
        return f" The peak is at the highest frequency analysed ({hi:g} rad/s); the supremum may lie above it."
    return ""


def _np_text(value: float, w: float, grid) -> str:
    if value < 1.0:
        return (f"Nominal performance: S_o stays inside its bound at every frequency "
                f"(sup sigma_max(W_perf S_o) = {value:.4g} < 1, closest at {w:.3g} rad/s).")
    return (f"Nominal performance: S_o exceeds its bound by a factor {value:.4g} at {w:.3g} rad/s "
            f"(sup sigma_max(W_perf S_o) = {value:.4g}, not below 1)." + edge_note(w, grid))


def _rs_text(value: float, w: float, grid) -> str:
    if value < 1.0:
        return (f"Robust stability: stable for every additive perturbation within the M_o bound "
                f"(sup sigma_max(W_unc K S_o) = {value:.4g} < 1).")
    return (f"Robust stability: not guaranteed for the whole uncertainty set; an additive perturbation "
            f"{1 / value:.3g} times the size the M_o bound allows (at {w:.3g} rad/s) can destabilise the loop "
            f"(sup sigma_max(W_unc K S_o) = {value:.4g})." + edge_note(w, grid))


def _db(x):
    x = fval(x)
    return 20.0 * math.log10(x) if x > 0 and math.isfinite(x) else math.nan


def _controller(name: str, c: AnalyzedControllerSummary, z: AnalyzeRecord, omega) -> dict:
    poles = sorted_poles(z.controllers[name].poles)
    # nominal performance and robust stability as the analyze stage computed them
    # (auvctl.analysis.controller_analysis.weighted_peak), value and frequency
    np_value, np_w = c.nominal_performance.value, c.nominal_performance.peak_frequency_rad_s
    rs_value, rs_w = c.robust_stability.value, c.robust_stability.peak_frequency_rad_s
    rp, mimo = c.robust_performance, c.multivariable_disk_margin
    guaranteed = disk_ranges(mimo.alpha_guaranteed_from_mu_upper_bound)
    destabilising = disk_ranges(mimo.alpha_destabilising_from_mu_lower_bound)
    margins = [dict(m.to_dict(), gain_margin_db=fval(m.gain_margin_db)) for m in c.loop_margins]
    zeta = [(-p.real / abs(p)) for p in poles if abs(p) > 0]
    label = controller_label(name, analysis=True)
    grid = (float(omega[0]), float(omega[-1]))
    findings = [_np_text(np_value, np_w, grid), _rs_text(rs_value, rs_w, grid)]
    if rp is not None:
        up, lo = rp.mu_upper_bound_peak, rp.mu_lower_bound_peak
        at = f"{rp.peak_frequency_rad_s:.3g}"
        if up < 1:
            findings.append(Markup("Robust performance: mu upper bound peak {}, mu lower bound peak {} at {} rad/s: "
                                   "achieved (mu upper bound below 1).").format(mu_span(up, "upper"),
                                                                               mu_span(lo, "lower"), at))
        else:
            findings.append(Markup("Robust performance: mu upper bound peak {}, mu lower bound peak {} at {} rad/s: "
                                   "not achieved; in the worst case over the uncertainty set the bounds are violated "
                                   "by a factor between {} (mu lower bound) and {} (mu upper bound).").format(
                mu_span(up, "upper"), mu_span(lo, "lower"), at, mu_span(lo, "lower", ".3g"),
                mu_span(up, "upper", ".3g")) + edge_note(rp.peak_frequency_rad_s, grid))
    peaks = c.peaks.to_dict()
    return {
        "name": name, "label": label, "order": c.order, "findings": findings,
        "stable": c.closed_loop_stable, "max_real_pole": c.closed_loop_max_real_pole,
        "n_poles": len(poles), "slowest": poles_text(poles[:_SLOWEST]),
        "min_damping": min(zeta) if zeta else math.nan,
        "peaks": peaks,
        "peaks_db": {k: _db(v) for k, v in peaks.items()},
        "np": np_value, "np_at": np_w,
        "np_definition": c.nominal_performance.definition,
        "rs": rs_value, "rs_at": rs_w,
        "rs_definition": c.robust_stability.definition,
        "rp": None if rp is None else {"upper": rp.mu_upper_bound_peak, "lower": rp.mu_lower_bound_peak,
                                       "at": rp.peak_frequency_rad_s, "achieved": rp.achieved},
        "margins": margins,
        "mimo": {"alpha_upper": mimo.alpha_guaranteed_from_mu_upper_bound,
                 "alpha_lower": mimo.alpha_destabilising_from_mu_lower_bound,
                 "mu_upper": mimo.mu_upper_bound_peak, "mu_lower": mimo.mu_lower_bound_peak,
                 "guaranteed": guaranteed, "destabilising": destabilising},
        "min_loop_disk_margin": min((m.disk_margin for m in c.loop_margins), default=math.nan),
    }


#: how the disturbances of the input-side analysis are named in the text
_DISTURBANCE = {"fin_bias": "fin bias", "current": "current"}


def _response_row(label: str, r: dict | None, horizons) -> dict | None:
    if r is None:
        return None
    return {"label": label, "at": [[fval(x) for x in r["error_at_s"][f"{h:g}"]] for h in horizons],
            "final": None if r["final_value_rad"] is None else [fval(x) for x in r["final_value_rad"]],
            "peak": [fval(x) for x in r["peak_abs_error_rad"]], "within": fval(r["time_within_0p01_rad_s"])}


def _flag_row(f: dict) -> dict:
    return {"pole": pole_text(as_complex(f["pole"])), "multiplicity": f["multiplicity"],
            "open_loop": pole_text(as_complex(f["open_loop_pole"])), "source": f["open_loop_source"],
            "distance": fval(f["distance_1_s"]), "relative": fval(f["relative_distance"]),
            "tau": fval(f["time_constant_s"]), "near": f["near"], "slow": f["slow"],
            "fraction_bias": fval(f["fraction"].get("fin_bias")),
            "fraction_current": fval(f["fraction"].get("current")),
            "flagged": f["flagged"]}


def _input_side_findings(label: str, side: dict, settings: dict, outputs, horizons) -> list[str]:
    """What the input-side numbers say, one sentence each (the rules are the library's, stored in the artifact)."""
    out = []
    fb = side.get("fin_bias")
    fins = ", ".join(settings["fin_bias"]["fins"])
    if fb is None:
        return [f"{label}: the closed loop is unstable; no disturbance responses."]
    at = {h: fb["error_at_s"][f"{h:g}"] for h in horizons}
    worst = int(np.argmax(np.abs(np.asarray(at[horizons[-1]], float))))
    ch = outputs[worst] if worst < len(outputs) else f"output {worst}"
    times = " and ".join(f"{fval(at[h][worst]):.3g} rad at {h:g} s" for h in horizons)
    text = (f"A constant {settings['fin_bias']['magnitude_deg']:g} deg bias on the {settings['fin_bias']['group']} "
            f"fins ({fins}) leaves a {ch} error of {times}")
    final = fb["final_value_rad"]
    if final is not None:
        text += f"; its final value (DC gain) is {fval(final[worst]):.3g} rad"
    within, band = fval(fb["time_within_0p01_rad_s"]), fval(settings["thresholds"]["settle_band_rad"])
    if within == 0.0:
        text += f", and the error never leaves the {band:g} rad band."
    elif math.isfinite(within):
        text += f", and the error stays within {band:g} rad after {within:.3g} s."
    else:
        text += (f"; the error does not stay within {band:g} rad (not within {horizons[-1]:g} s, "
                 f"or its final value lies outside).")
    out.append(text)
    slow = [f for f in side["near_cancellations"] if f["slow"]]
    if slow:
        f = max(slow, key=lambda f: fval(f["time_constant_s"]))
        share = max(fval(v) for v in f["fraction"].values())
        out.append(f"Slow tail: the closed-loop pole at {pole_text(as_complex(f['pole']))} 1/s (time constant "
                   f"{fval(f['time_constant_s']):.4g} s, nearest plant pole "
                   f"{pole_text(as_complex(f['open_loop_pole']))}) "
                   f"carries {100 * share:.3g} % of the step response to the "
                   f"{' and the '.join(_DISTURBANCE.get(v, v) for v in f['visible_in'])}; "
                   f"the output-side results (S_o, T_o, K S_o, the margins) do not show it, nor does a "
                   f"simulation much shorter than its time constant.")
    near = [f for f in side["near_cancellations"] if f["near"] and not f["slow"]]
    if near:
        out.append(f"{len(near)} closed-loop pole(s) stay on plant poles (cancelled by the controller) and are "
                   f"visible in the disturbance responses: "
                   f"{', '.join(pole_text(as_complex(f['pole'])) for f in near)} 1/s.")
    if not side["near_cancellations"]:
        out.append("No closed-loop pole is both near a plant pole or slow and visible in the disturbance responses.")
    return out


def input_side_context(s: dict, z: AnalyzeRecord) -> dict | None:
    """The input-side part of the chapter (None for an artifact written before it existed)."""
    settings = s.get("input_side_settings")
    ctrls = [(name, c) for name, c in s["controllers"].items() if "input_side" in c]
    if settings is None or not ctrls:
        return None
    horizons = [float(h) for h in settings["horizons_s"]]
    outputs = list(settings["outputs"])
    omega = np.asarray(z.omega, float)
    rows, responses, flags, findings = [], [], [], []
    for name, c in ctrls:
        side, label = c["input_side"], controller_label(name, analysis=True)
        grid = (float(omega[0]), float(omega[-1]))
        rows.append({"label": label, "si": fval(side["sigma_max_Si_peak"]),
                     "si_at": fval(side["sigma_max_Si_peak_frequency_rad_s"]),
                     "sog": fval(side["sigma_max_SoG_peak"]),
                     "sog_at": fval(side["sigma_max_SoG_peak_frequency_rad_s"]),
                     "sog_dc": None if side["dc_sigma_SoG"] is None else fval(side["dc_sigma_SoG"][0]),
                     "note": " ".join(dict.fromkeys(
                         edge_note(fval(side[k]), grid).strip() for k in
                         ("sigma_max_Si_peak_frequency_rad_s", "sigma_max_SoG_peak_frequency_rad_s")))})
        for key, what in (("fin_bias", "fin bias"), ("current", "current")):
            r = _response_row(f"{label}, {what}", side.get(key), horizons)
            if r is not None:
                responses.append(r)
        flags += [dict(_flag_row(f), label=label) for f in side["cancellation_candidates"]]
        findings.append({"label": label, "text": _input_side_findings(label, side, settings, outputs, horizons)})
    si_svg = figures.input_sensitivities(omega, [(controller_label(n, analysis=True),
                                                  {"Si": z.controllers[n].sigma_Si, "SoG": z.controllers[n].sigma_SoG})
                                                 for n, _ in ctrls])
    band = fval(settings["thresholds"]["settle_band_rad"])
    fb = settings["fin_bias"]
    bias_series = [(controller_label(n, analysis=True), z.controllers[n].bias_t, z.controllers[n].bias_y)
                   for n, _ in ctrls if z.controllers[n].bias_t is not None]
    cur_series = [(controller_label(n, analysis=True), z.controllers[n].current_t, z.controllers[n].current_y)
                  for n, _ in ctrls if z.controllers[n].current_t is not None]
    cur = settings["current"]
    cur_text = ", ".join(f"{k} = {fval(v):g}" for k, v in zip(cur["components"], cur["value_m_s"]))
    bias_svg = figures.disturbance_responses(
        outputs, bias_series, band=band,
        title=f"Attitude error after a constant {fb['magnitude_deg']:g} deg bias on the {fb['group']} fins") \
        if bias_series else None
    cur_svg = figures.disturbance_responses(
        outputs, cur_series, band=band, title=f"Attitude error after a steady current ({cur_text} m/s, body frame)") \
        if cur_series else None
    return {"settings": settings, "horizons": horizons, "rows": rows, "responses": responses, "flags": flags,
            "findings": findings, "si_svg": si_svg, "bias_svg": bias_svg, "current_svg": cur_svg,
            "current_text": cur_text, "thresholds": {k: fval(v) for k, v in settings["thresholds"].items()}}


def _linearize_record(run: RunData) -> LinearizeRecord:
    """The typed record of the run's ``linearize`` artifact (its NPZ data, no string keys)."""
    art = run[contract.LINEARIZE.manifest]
    return LinearizeRecord.from_npz(art.arrays, art.path.with_suffix(".npz"))


def _rs_block(s: dict, run: RunData) -> str:
    """'3 x 8': the uncertainty block's size as the artifact records it (or from the linear model's sizes)."""
    for c in s["controllers"].values():
        block = c["robust_stability"].get("uncertainty_block")
        if block:
            return f"{block[0]} x {block[1]}"
    if contract.LINEARIZE.manifest in run.artifacts:
        lin = _linearize_record(run)
        B, C = lin.B, lin.C
        return f"{C.shape[0]} x {B.shape[1]}"
    return "ny x nu"


def smc_equivalent_text(run: RunData) -> list[str]:
    """How the SMC small-signal equivalent is built, with the design's rho and delta when available."""
    out = ["The sliding mode law is nonlinear, so the linear tools of this chapter need a linear stand-in. "
           "Inside the boundary layer, where ||M e|| is small compared with delta, the smoothed unit vector "
           "term rho N e / (||M e|| + delta) is close to (rho / delta) N e, and the law is linear: "
           "u = T_alloc (L + (rho / delta) N) e. With the continuous Kalman estimator supplying the state "
           "from the three attitude measurements this is an LTI output-feedback controller K(s) "
           "(regulation, reference state zero), analysed in continuous time like the mu controller."]
    if contract.DESIGN_SMC.manifest in run.artifacts:
        s = run[contract.DESIGN_SMC.manifest].summary
        rho, delta = fval(s["rho"]), fval(s["delta"])
        out.append(f"Here rho = {rho:g} rad and delta = {delta:g}, so the switched part acts as a gain "
                   f"rho / delta = {rho / delta:.4g} on N e while ||M e|| stays well below {delta:g}; the "
                   f"equivalent has the {s['n_states']} estimator states"
                   + (f" and {s['n_integrators']} integrators" if s.get("n_integrators") else "")
                   + ". Outside the layer the switched part "
                   f"saturates at a fin-vector norm of rho: the linear results describe small signals only, "
                   f"and larger manoeuvres are judged by the simulation chapter.")
    return out


def analysis_context(run: RunData) -> dict:
    art = run[contract.ANALYZE.manifest]
    s, z = art.summary, read_record(art)
    omega = np.asarray(z.omega, float)
    bS, bKS = np.asarray(z.bound_S, float), np.asarray(z.bound_KS, float)
    ctrls = [_controller(name, AnalyzedControllerSummary.from_dict(c, f"{art.path}: summary.controllers.{name}"),
                         z, omega) for name, c in s["controllers"].items()]
    open_loop = [complex(p["re"], p["im"]) for p in s["open_loop"]["poles"]]
    if contract.LINEARIZE.manifest in run.artifacts:
        open_loop = list(np.asarray(_linearize_record(run).poles, complex))
    pole_svg = figures.pole_map([("open loop", open_loop)]
                                + [(f"closed loop, {c['label']}", z.controllers[c["name"]].poles) for c in ctrls],
                                title="Closed-loop poles of the linear attitude model", symlog=True)
    sv_svg = figures.loop_gains(omega, [(c["label"], {"S": z.controllers[c["name"]].sigma_S,
                                                      "T": z.controllers[c["name"]].sigma_T,
                                                      "KS": z.controllers[c["name"]].sigma_KS}) for c in ctrls], bS, bKS)
    rp_curves = [{"label": c["label"], "omega": r.rp_omega, "upper": r.rp_upper, "lower": r.rp_lower}
                 for c in ctrls if (r := z.controllers[c["name"]]).rp_omega is not None]
    rp_svg = figures.mu_bounds(rp_curves, title="Robust performance mu (study's bounds) per controller") \
        if rp_curves else None
    grid = s["frequency_grid_rad_s"]
    return {
        "controllers": ctrls, "rs_block": _rs_block(s, run), "input_side": input_side_context(s, z),
        "smc_text": smc_equivalent_text(run) if any(c["name"] == "smc" for c in ctrls) else [],
        "pole_svg": pole_svg, "sv_svg": sv_svg, "rp_svg": rp_svg,
        "grid": grid, "slowest_count": _SLOWEST,
    }


SECTION = Section(key="analysis", title="Closed-loop analysis", stage="analyze",
                  requires=(contract.ANALYZE.requires,),
                  template="section_analyze.j2", context=analysis_context)
