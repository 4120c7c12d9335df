"""Report chapter comparing the two designs, and the study's conclusions checked against the numbers.

method.md section 5 lists the study's conclusions, "which auvctl must let a user
test rather than assume". This chapter gathers the numbers of the other
chapters into one plain dict (:func:`comparison_data`) and derives every
verdict from it with stated rules (:func:`conclusions`), so a different run
folder, or an edited dict, gives different verdicts; no verdict text is
written in advance. Verdicts: ``holds``, ``partly holds``, ``does not hold``,
``not tested here``.

Rules. "Better" means smaller by more than :data:`REL` (5 %) of the larger
value (or larger, for margins and ranges); closer values are called equal.
The working ranges differ only when one controller passed an amplitude at or
above one where the other failed (otherwise the bisection brackets overlap).
The cases are recognised by content: A = the nominal case (no noise, no output
uncertainty, no current, no hull perturbation) with the smallest amplitude,
B = the nominal case with the largest, C = the first case with noise or output
uncertainty.
"""

from __future__ import annotations

import math

import numpy as np
from markupsafe import Markup

from ..stages import analyze as analyze_stage
from ..stages import design_mu as mu_stage
from ..stages import design_smc as smc_stage
from ..stages import simulate as simulate_stage
from .analysis_section import controller_label, fval
from .mu_section import mu_span
from .section import RunData, Section
from .simulation_section import final_reference, measurement_floor, scenario_params

__all__ = ["SECTION", "comparison_context", "comparison_data", "conclusions", "better", "case_roles", "REL",
           "VERDICTS"]

#: relative difference below which two numbers count as equal
REL = 0.05
VERDICTS = ("holds", "partly holds", "does not hold", "not tested here")
#: defaults of the pass criteria when the run has no range search
_TOLERANCE, _SATURATION = 0.1, 0.2
_FAILED_STOP = ("failed", "unstable", "time limit")


def better(smc, mu, higher_is_better: bool = False) -> str | None:
    """'smc' or 'mu' (the better one), 'equal' (within REL of the larger magnitude), None if a value is missing."""
    a, b = fval(smc), fval(mu)
    if math.isnan(a) or math.isnan(b):
        return None
    if higher_is_better:
        a, b = -a, -b
    if a == b:
        return "equal"
    if math.isinf(a) or math.isinf(b) or abs(a - b) > REL * max(abs(a), abs(b)):
        return "smc" if a < b else "mu"
    return "equal"


def _nominal(p: dict) -> bool:
    D = np.asarray(p.get("output_uncertainty") or np.zeros((3, 3)), float)
    return (fval(p.get("noise_power", 0.0)) == 0.0 and not np.any(D) and not p.get("perturbations")
            and not any(abs(fval(v)) > 0 for v in p.get("current") or []))


def case_roles(params: dict) -> dict:
    """{'A': name or None, 'B': ..., 'C': ...} from the scenarios' content (module docstring)."""
    nominal = [(float(np.max(np.abs(final_reference(p["references"])))), n) for n, p in params.items() if _nominal(p)]
    nominal.sort()
    roles = {"A": nominal[0][1] if nominal else None, "B": None, "C": None}
    if len(nominal) > 1 and nominal[-1][0] > nominal[0][0] * (1 + 1e-9):
        roles["B"] = nominal[-1][1]
    for n, p in params.items():
        D = np.asarray(p.get("output_uncertainty") or np.zeros((3, 3)), float)
        if fval(p.get("noise_power", 0.0)) > 0 or np.any(D):
            roles["C"] = n
            break
    return roles


def _case_numbers(name, results, params, z) -> dict:
    amp = float(np.max(np.abs(final_reference(params["references"]))))
    floor = measurement_floor(params)
    out = {"amplitude": amp, "floor": None if floor is None else [float(v) for v in floor], "results": {}}
    for c, r in results.items():
        ch = r["channels"]
        over = {k: fval(m["overshoot_pct"]) for k, m in ch.items()}
        out["results"][c] = {
            "status": r["status"],
            "iae_sum": sum(fval(m["iae"]) for m in ch.values()),
            "peak_max": max(fval(m["peak_error"]) for m in ch.values()),
            "coupling_max": max((fval(m["cross_coupling_peak"]) for m in ch.values()
                                 if math.isfinite(fval(m["cross_coupling_peak"]))), default=math.nan),
            "sse": [fval(ch[k]["steady_state_error"]) for k in ("phi", "theta", "psi")],
            "settling_max": max(fval(m["settling_time"]) for m in ch.values()),
            "overshoot_max": max((v for v in over.values() if math.isfinite(v)), default=math.nan),
            "fin_rate_rms": fval(r["fins"]["rate_rms_deg_s"]), "chatter": fval(r["fins"]["chattering_reversals_per_s"]),
            "saturated": fval(r["fins"]["angle_limit_fraction"]), "fin_rms": fval(r["fins"]["rms_deg"]),
        }
    return out


def _smc_knobs(cfg: dict) -> list[tuple[str, int]]:
    surface = (("Q_diagonal", len(cfg.get("Q_diagonal") or [])) if cfg.get("surface", "lqr") == "lqr"
               else ("sliding_poles", len(cfg.get("sliding_poles") or [])))
    est = cfg.get("estimator") or {}
    return [surface, ("phi_lambda", 1), ("rho", 1), ("delta", 1),
            ("estimator W_diagonal", len(est.get("W_diagonal") or [])),
            ("estimator V_diagonal", len(est.get("V_diagonal") or []))]


def comparison_data(run: RunData) -> dict:
    """Every number the comparison uses, as a plain dict (the verdicts are computed from it alone)."""
    smc, mu = run[smc_stage.MANIFEST], run[mu_stage.MANIFEST]
    smc_cfg = smc.provenance["parameters"]["design_smc"]
    mu_s = mu.summary
    effort = {
        "smc": {"order": int(smc.summary["n_states"]), "knobs": _smc_knobs(smc_cfg),
                "estimator_states": int(smc.summary["n_states"]) if "estimator" in smc.summary else 0,
                "measurements": int(np.asarray(smc.arrays["C"]).shape[0]),
                "design_time_s": smc.summary.get("design_time_s")},
        "mu": {"order": int(mu_s["controller_order"]),
               "knobs": [("performance_bound (S_o)", 4), ("control_bound (M_o)", 4)],
               "iterations": len(mu_s["iterations"]), "best_iteration": mu_s["best_iteration"],
               "first_peak": fval(mu_s["iterations"][0]["mu_upper_bound_peak"]) if mu_s["iterations"] else math.nan,
               "stop_reason": mu_s["stop_reason"], "design_time_s": fval(mu_s["synthesis_time_s"]),
               "stable": bool(mu_s["verification"]["closed_loop_stable"]),
               "rp_upper": fval(mu_s["mu_true_plant"]["mu_upper_bound_peak"]),
               "rp_lower": fval(mu_s["mu_true_plant"]["mu_lower_bound_peak"]),
               "s_corner": 10.0 ** fval(mu_s["weights"]["performance_bound"]["log10_corner_freq"])},
    }
    data = {"effort": effort, "robust": None, "cases": None, "roles": {"A": None, "B": None, "C": None},
            "range": None, "criteria": {"tolerance": _TOLERANCE, "saturation_limit": _SATURATION}}
    if analyze_stage.MANIFEST in run.artifacts:
        data["robust"] = {}
        for c, a in run[analyze_stage.MANIFEST].summary["controllers"].items():
            rp = a.get("robust_performance") or {}
            mimo = a["multivariable_disk_margin"]
            data["robust"][c] = {
                "stable": bool(a["closed_loop_stable"]), "np": fval(a["nominal_performance"]["value"]),
                "rs": fval(a["robust_stability"]["value"]),
                "rp_upper": fval(rp.get("mu_upper_bound_peak")), "rp_lower": fval(rp.get("mu_lower_bound_peak")),
                "mimo_alpha_upper": fval(mimo["alpha_guaranteed_from_mu_upper_bound"]),
                "mimo_alpha_lower": fval(mimo["alpha_destabilising_from_mu_lower_bound"]),
                "min_disk": min(fval(m["disk_margin"]) for m in a["loop_margins"]),
                "min_gm_db": min(fval(m["gain_margin_db"]) for m in a["loop_margins"]),
                "min_pm": min(fval(m["phase_margin_deg"]) for m in a["loop_margins"]),
                "crossover": [fval(m["crossover_rad_s"]) for m in a["loop_margins"]]}
    if simulate_stage.MANIFEST in run.artifacts:
        sim = run[simulate_stage.MANIFEST]
        params = scenario_params(sim)
        z = sim.arrays
        data["cases"] = {n: _case_numbers(n, r, params[n], z) for n, r in sim.summary["cases"].items() if r}
        data["roles"] = case_roles({n: params[n] for n in data["cases"]})
        rs = sim.summary.get("range_search")
        if rs:
            data["range"] = {c: {"largest_passing": None if r["largest_passing_amplitude_rad"] is None
                                 else fval(r["largest_passing_amplitude_rad"]),
                                 "smallest_failing": None if r["smallest_failing_amplitude_rad"] is None
                                 else fval(r["smallest_failing_amplitude_rad"])}
                             for c, r in rs["results"].items()}
            data["range_scenario"] = rs["scenario"]
            data["criteria"] = {"tolerance": fval(rs["criteria"]["tolerance"]),
                                "saturation_limit": fval(rs["criteria"]["saturation_limit"])}
    return data


# --- verdicts --------------------------------------------------------------------------------

def _combine(parts: list[bool | None]) -> str:
    tested = [p for p in parts if p is not None]
    if not tested:
        return "not tested here"
    if all(tested):
        return "holds"
    if not any(tested):
        return "does not hold"
    return "partly holds"


def _case(data, role):
    name = data["roles"].get(role)
    if not name or not data["cases"]:
        return None, None
    case = data["cases"][name]
    if not {"smc", "mu"} <= set(case["results"]):
        return None, None
    return name, case


def _ratio(a, b):
    a, b = fval(a), fval(b)
    return a / b if b else math.nan


def _fmt_pair(label, smc, mu, unit, spec=".4g"):
    return f"{label}: SMC {format(fval(smc), spec)} {unit}, mu {format(fval(mu), spec)} {unit}"


_RULE_A = ("holds when mu is better in both the sum of IAE and the largest cross-coupling peak of case A; "
           "partly when in one of them")


def _rule_c(crit):
    return ("a controller keeps tracking when its run completes, no fin is at its limit for "
            f"{100 * crit['saturation_limit']:g} % of the time or more, and its steady-state error exceeds "
            f"the sensor-set floor by at most {crit['tolerance']:g} x the amplitude (the working-range "
            "criteria); holds when both do")


def _conclusion_a(data):
    name, case = _case(data, "A")
    claim = "Near the operating point the mu controller decouples the channels and tracks better than SMC."
    if case is None:
        return {"key": "a", "claim": claim, "verdict": "not tested here", "rule": _RULE_A,
                "evidence": ["no nominal small-amplitude case (A) with both controllers in this run"]}
    s, m = case["results"]["smc"], case["results"]["mu"]
    amp = case["amplitude"]
    completed = s["status"] == "completed" and m["status"] == "completed"
    track = better(s["iae_sum"], m["iae_sum"])
    coup = better(s["coupling_max"], m["coupling_max"])
    peak = better(s["peak_max"], m["peak_max"])
    ev = [f"case {name} ({amp:g} rad): " + _fmt_pair("sum of IAE over phi, theta, psi", s["iae_sum"], m["iae_sum"], "rad s")
          + f" (mu / SMC = {_ratio(m['iae_sum'], s['iae_sum']):.2f}): " + _who(track, "tracks better"),
          _fmt_pair("largest cross-coupling peak", s["coupling_max"], m["coupling_max"], "rad", ".3g")
          + f" ({100 * s['coupling_max'] / amp:.2g} % and {100 * m['coupling_max'] / amp:.2g} % of the amplitude): "
          + _who(coup, "decouples better"),
          _fmt_pair("worst peak error (not used in the verdict)", s["peak_max"], m["peak_max"], "rad") + ": "
          + _who(peak, "has the smaller peak error")]
    if not completed:
        ev.append("a run did not complete: " + ", ".join(f"{controller_label(c)} {r['status']}"
                                                         for c, r in case["results"].items()))
    parts = [completed and track == "mu", completed and coup == "mu"]
    return {"key": "a", "claim": claim, "verdict": _combine(parts), "evidence": ev, "rule": _RULE_A}


def _who(result, what):
    if result is None:
        return "not comparable"
    if result == "equal":
        return f"neither {what} (within {100 * REL:g} %)"
    return f"{controller_label(result)} {what}"


def range_comparison(rng: dict | None) -> str | None:
    """'smc', 'mu' (that one's working range is wider), 'equal' (brackets overlap) or None."""
    if not rng or not {"smc", "mu"} <= set(rng):
        return None
    s, m = rng["smc"], rng["mu"]

    def wider(a, b):  # a passed an amplitude at or above one where b failed
        return a["largest_passing"] is not None and b["smallest_failing"] is not None and \
            a["largest_passing"] >= b["smallest_failing"]
    if wider(s, m):
        return "smc"
    if wider(m, s):
        return "mu"
    return "equal"


def _conclusion_b(data):
    claim = "Once the nonlinearity matters SMC keeps tracking where mu degrades: SMC has the wider working range."
    ev, parts = [], []
    rc = range_comparison(data["range"])
    if rc is None:
        ev.append("no working-range search with both controllers in this run")
        parts.append(None)
    else:
        s, m = data["range"]["smc"], data["range"]["mu"]
        lp = lambda r: "none" if r["largest_passing"] is None else f"{r['largest_passing']:.4g} rad"
        sf = lambda r: "none found" if r["smallest_failing"] is None else f"{r['smallest_failing']:.4g} rad"
        rel = ""
        if s["largest_passing"] and m["largest_passing"]:
            rel = f"; SMC / mu = {s['largest_passing'] / m['largest_passing']:.3f}"
        ev.append(f"working range on case {data.get('range_scenario')}: SMC tracks {lp(s)} (fails at {sf(s)}), "
                  f"mu tracks {lp(m)} (fails at {sf(m)}){rel}: "
                  + {"smc": "SMC's range is wider", "mu": "mu's range is wider",
                     "equal": "not distinguishable at the search's resolution (the brackets overlap)"}[rc])
        parts.append(rc == "smc")
    name, case = _case(data, "B")
    if case is None:
        ev.append("no large-amplitude nominal case (B) with both controllers in this run")
        parts.append(None)
    else:
        s, m = case["results"]["smc"], case["results"]["mu"]
        res = better(s["iae_sum"], m["iae_sum"])
        if s["status"] != "completed" or m["status"] != "completed":
            res = "mu" if s["status"] != "completed" and m["status"] == "completed" else \
                ("smc" if m["status"] != "completed" and s["status"] == "completed" else res)
        ev.append(f"case {name} ({case['amplitude']:g} rad): "
                  + _fmt_pair("sum of IAE", s["iae_sum"], m["iae_sum"], "rad s")
                  + f" (mu / SMC = {_ratio(m['iae_sum'], s['iae_sum']):.2f}): " + _who(res, "tracks better"))
        a_name, a = _case(data, "A")
        if a is not None:
            ev.append(f"growth of the sum of IAE from case {a_name} to case {name}: SMC x"
                      f"{_ratio(s['iae_sum'], a['results']['smc']['iae_sum']):.2f}, mu x"
                      f"{_ratio(m['iae_sum'], a['results']['mu']['iae_sum']):.2f} (for a "
                      f"{case['amplitude'] / a['amplitude']:.3g} times larger amplitude)")
        parts.append(res == "smc")
    return {"key": "b", "claim": claim, "verdict": _combine(parts), "evidence": ev,
            "rule": "holds when SMC's working range is wider (it passed an amplitude where mu failed) and SMC "
                    "tracks better in case B; partly when one of the two"}


def _keeps_tracking(r, amp, floor, crit) -> tuple[bool, str]:
    floor = floor or [0.0, 0.0, 0.0]
    excess = max(e - f for e, f in zip(r["sse"], floor))
    ok = (r["status"] == "completed" and r["saturated"] < crit["saturation_limit"]
          and excess <= crit["tolerance"] * amp)
    where = (f"at most {excess:.3g} rad above the sensor-set floor" if excess > 0
             else "nowhere above the sensor-set floor")
    return ok, (f"{r['status']}, fins at a limit {100 * r['saturated']:.3g} % of the time, steady-state error "
                f"{where} (limit {crit['tolerance']:g} x {amp:g} rad)")


def _conclusion_c(data):
    claim = ("Under measurement noise and output uncertainty (case C) both controllers keep tracking; "
             "which one degrades less is shown beside the verdict.")
    name, case = _case(data, "C")
    if case is None:
        return {"key": "c", "claim": claim, "verdict": "not tested here", "rule": _rule_c(data["criteria"]),
                "evidence": ["no case with noise or output uncertainty (C) with both controllers in this run"]}
    crit, amp = data["criteria"], case["amplitude"]
    ev, parts = [], []
    for c in ("smc", "mu"):
        ok, text = _keeps_tracking(case["results"][c], amp, case["floor"], crit)
        parts.append(ok)
        ev.append(f"{controller_label(c)}: {'keeps tracking' if ok else 'does not keep tracking'} ({text})")
    if case["floor"]:
        ev.append("the output uncertainty alone leaves a steady-state error of [" + ", ".join(f"{v:.3g}" for v in case["floor"])
                  + "] rad (phi, theta, psi) for any controller that zeroes the measured error")
    s, m = case["results"]["smc"], case["results"]["mu"]
    ev.append(f"case {name}: " + _fmt_pair("sum of IAE", s["iae_sum"], m["iae_sum"], "rad s") + ": "
              + _who(better(s["iae_sum"], m["iae_sum"]), "tracks better"))
    a_name, a = _case(data, "A")
    if a is not None:
        ev.append(f"growth of the sum of IAE from case {a_name}: SMC x{_ratio(s['iae_sum'], a['results']['smc']['iae_sum']):.3g}, "
                  f"mu x{_ratio(m['iae_sum'], a['results']['mu']['iae_sum']):.3g}")
        ev.append(f"fin activity from noise: fin rate RMS SMC {a['results']['smc']['fin_rate_rms']:.3g} -> "
                  f"{s['fin_rate_rms']:.3g} deg/s, mu {a['results']['mu']['fin_rate_rms']:.3g} -> "
                  f"{m['fin_rate_rms']:.3g} deg/s; chattering index SMC {s['chatter']:.3g}, mu {m['chatter']:.3g} "
                  f"reversals/s")
    return {"key": "c", "claim": claim, "verdict": _combine(parts), "evidence": ev, "rule": _rule_c(crit)}


def _conclusion_d(data):
    e = data["effort"]["mu"]
    failed = any(word in e["stop_reason"] for word in _FAILED_STOP)
    standard = e["stable"] and not failed
    ev1 = [f"the design is set by the two bounds (8 numbers: corner, level, slope and floor of the S_o and the "
           f"M_o bound); the D-K iteration ran {e['iterations']} iterations unattended and stopped because: "
           f"{e['stop_reason']}",
           Markup("mu upper bound peak {} with D = I, mu upper bound peak {} for the delivered controller (true "
                  "plant; mu lower bound peak {}), {} s; closed loop {}").format(
               mu_span(e["first_peak"], "upper"), mu_span(e["rp_upper"], "upper"), mu_span(e["rp_lower"], "lower"),
               f"{e['design_time_s']:.1f}", "stable" if e["stable"] else "UNSTABLE")]
    out = [{"key": "d1", "claim": "mu synthesis is a standard process driven by sensitivity shapes.",
            "verdict": "holds" if standard else "does not hold", "evidence": ev1,
            "rule": "holds when the D-K iteration ends by its own convergence test or iteration limit with a "
                    "stabilising controller (not by a failed K step, an unstable loop or a time limit)"}]
    ev2 = ["auvctl's mu design takes no time-domain specification, so how hard one is to express is not measured"]
    name, case = _case(data, "A")
    if case is not None:
        s, m = case["results"]["smc"], case["results"]["mu"]
        ev2.append(f"what the shapes gave in case {name}: largest overshoot mu {m['overshoot_max']:.3g} %, SMC "
                   f"{s['overshoot_max']:.3g} %; longest settling time mu {m['settling_max']:.3g} s, SMC "
                   f"{s['settling_max']:.3g} s")
    rob = data["robust"]
    if rob and "mu" in rob:
        cross = ", ".join(f"{w:.3g}" for w in rob["mu"]["crossover"])
        ev2.append(f"the S_o bound reaches its high-frequency level at {e['s_corner']:.3g} rad/s; the mu loops cross "
                   f"over at {cross} rad/s")
    out.append({"key": "d2", "claim": "Time-domain specifications (overshoot, settling) are hard to express in mu "
                                      "synthesis.", "verdict": "not tested here", "evidence": ev2,
                "rule": "needs a time-domain requirement to translate into weights; none is part of this study"})
    return out


def _conclusion_e(data):
    s, m = data["effort"]["smc"], data["effort"]["mu"]
    observer = s["estimator_states"] > s["measurements"] if s["estimator_states"] else False
    n_s, n_m = sum(n for _, n in s["knobs"]), sum(n for _, n in m["knobs"])
    more = len(s["knobs"]) > len(m["knobs"]) and n_s > n_m
    ev = [f"SMC: the law uses all {s['order']} states and {s['measurements']} are measured, so a Kalman estimator "
          f"with {s['estimator_states']} states supplies them" if s["estimator_states"]
          else "SMC: no estimator recorded in the design",
          f"design knobs: SMC {len(s['knobs'])} groups, {n_s} numbers (" + ", ".join(f"{k} {n}" for k, n in s["knobs"])
          + f"); mu {len(m['knobs'])} groups, {n_m} numbers (" + ", ".join(f"{k} {n}" for k, n in m["knobs"])
          + "), besides the D-K iteration's numerical settings",
          f"simpler and numerically gentler (not judged): controller order SMC equivalent {s['order']}, mu "
          f"{m['order']}; mu synthesis {m['design_time_s']:.1f} s, SMC design time "
          + ("not recorded in its artifact" if s["design_time_s"] is None else f"{fval(s['design_time_s']):.2g} s")]
    return {"key": "e", "claim": "Sliding mode design needs an observer and has more tuning knobs.",
            "verdict": _combine([observer, more]), "evidence": ev,
            "rule": "holds when the SMC law needs more states than are measured (estimator) and has more knob "
                    "groups and more numbers to choose than the mu design"}


def conclusions(data: dict) -> list[dict]:
    """The study's conclusions (method.md section 5), each with a verdict computed from ``data``."""
    out = [_conclusion_a(data), _conclusion_b(data), _conclusion_c(data), *_conclusion_d(data), _conclusion_e(data)]
    out.append({"key": "f", "claim": "A gain schedule over several operating points is the natural extension.",
                "verdict": "not tested here", "evidence": ["this study designs at one operating point"],
                "rule": "needs designs at several operating points"})
    for c in out:
        assert c["verdict"] in VERDICTS, c
        c["css"] = "verdict-" + c["verdict"].replace(" ", "-")
    return out


# --- table -----------------------------------------------------------------------------------

def _row(label, unit, smc, mu, spec=".4g", higher=False, judge=True, cls=""):
    b = better(smc, mu, higher) if judge else None
    text = lambda v: "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else \
        (v if isinstance(v, str) else format(fval(v), spec))
    return {"label": label, "unit": unit, "smc": text(smc), "mu": text(mu), "cls": cls,
            "better": {"smc": "SMC", "mu": "mu", "equal": "equal", None: ""}[b], "winner": b}


def comparison_rows(data: dict) -> list[dict]:
    groups = []
    if data["cases"]:
        rows = []
        for role in ("A", "B", "C"):
            name, case = _case(data, role)
            if case is None:
                continue
            s, m = case["results"]["smc"], case["results"]["mu"]
            tag = f"case {name} ({case['amplitude']:g} rad)"
            rows += [_row(f"{tag}: sum of IAE over the channels", "rad s", s["iae_sum"], m["iae_sum"]),
                     _row(f"{tag}: worst peak error", "rad", s["peak_max"], m["peak_max"]),
                     _row(f"{tag}: largest cross-coupling peak", "rad", s["coupling_max"], m["coupling_max"], ".3g"),
                     _row(f"{tag}: largest overshoot", "%", s["overshoot_max"], m["overshoot_max"], ".3g"),
                     _row(f"{tag}: fin rate RMS", "deg/s", s["fin_rate_rms"], m["fin_rate_rms"], ".3g")]
        groups.append({"title": "Tracking on the nonlinear vehicle", "rows": rows})
    if data["range"] and {"smc", "mu"} <= set(data["range"]):
        s, m = data["range"]["smc"], data["range"]["mu"]
        rc = range_comparison(data["range"])
        lp = _row("largest passing ramp amplitude", "rad", s["largest_passing"], m["largest_passing"], judge=False)
        lp["better"], lp["winner"] = {"smc": "SMC", "mu": "mu", "equal": "equal"}[rc], rc
        groups.append({"title": "Working range", "rows": [
            lp, _row("smallest failing ramp amplitude", "rad", s["smallest_failing"], m["smallest_failing"],
                     judge=False)]})
    if data["robust"] and {"smc", "mu"} <= set(data["robust"]):
        s, m = data["robust"]["smc"], data["robust"]["mu"]
        groups.append({"title": "Robustness (linear model; SMC as its small-signal equivalent)", "rows": [
            _row("nominal performance sup sigma_max(W_perf S_o) (< 1: met)", "-", s["np"], m["np"]),
            _row("robust stability sup sigma_max(W_unc K S_o) = mu, single full block (mu upper bound = mu lower "
                 "bound)", "-", s["rs"], m["rs"]),
            _row("robust performance: mu upper bound peak", "-", s["rp_upper"], m["rp_upper"], cls="mu-upper"),
            _row("robust performance: mu lower bound peak", "-", s["rp_lower"], m["rp_lower"], cls="mu-lower"),
            _row("multivariable disk margin guaranteed (1 / mu upper bound)", "-", s["mimo_alpha_upper"],
                 m["mimo_alpha_upper"], higher=True),
            _row("multivariable disk margin destabilising (1 / mu lower bound)", "-", s["mimo_alpha_lower"],
                 m["mimo_alpha_lower"], higher=True),
            _row("smallest loop-at-a-time disk margin", "-", s["min_disk"], m["min_disk"], higher=True),
            _row("smallest loop-at-a-time gain margin", "dB", s["min_gm_db"], m["min_gm_db"], ".3g", higher=True),
            _row("smallest loop-at-a-time phase margin", "deg", s["min_pm"], m["min_pm"], ".3g", higher=True)]})
    s, m = data["effort"]["smc"], data["effort"]["mu"]
    groups.append({"title": "Design effort", "rows": [
        _row("controller order (SMC: estimator states of the law)", "states", float(s["order"]), float(m["order"]), "g"),
        _row("design / synthesis time", "s", s["design_time_s"] if s["design_time_s"] is not None else "not recorded",
             m["design_time_s"], ".3g", judge=False),
        _row("tuning knobs: groups", "-", float(len(s["knobs"])), float(len(m["knobs"])), "g"),
        _row("tuning knobs: numbers to choose", "-", float(sum(n for _, n in s["knobs"])),
             float(sum(n for _, n in m["knobs"])), "g"),
        _row("needs a state estimator", "", "yes" if s["estimator_states"] else "no", "no (output feedback)",
             judge=False)]})
    return groups


def comparison_context(run: RunData) -> dict:
    data = comparison_data(run)
    found = conclusions(data)
    missing = [name for name, manifest in (("closed-loop analysis", analyze_stage.MANIFEST),
                                           ("nonlinear simulation", simulate_stage.MANIFEST))
               if manifest not in run.artifacts]
    key = []
    name, case = _case(data, "A")
    if case is not None:
        key.append((f"tracking, case {name} (sum of IAE)",
                    f"SMC {case['results']['smc']['iae_sum']:.4g} rad s, mu {case['results']['mu']['iae_sum']:.4g} rad s"))
    if data["range"] and {"smc", "mu"} <= set(data["range"]):
        fmt = lambda r: "none" if r["largest_passing"] is None else f"{r['largest_passing']:.4g} rad"
        key.append(("working range (largest passing ramp)",
                    f"SMC {fmt(data['range']['smc'])}, mu {fmt(data['range']['mu'])}"))
    key.append(("study's conclusions", "; ".join(f"({c['key']}) {c['verdict']}" for c in found)))
    return {"groups": comparison_rows(data), "conclusions": found, "missing": missing, "rel": REL,
            "key_numbers": key}


SECTION = Section(key="comparison", title="SMC and mu compared", stage="design mu",
                  requires=((smc_stage.MANIFEST, smc_stage.KIND), (mu_stage.MANIFEST, mu_stage.KIND)),
                  template="section_comparison.j2", context=comparison_context)
