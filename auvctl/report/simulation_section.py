"""Report chapter from the ``simulate`` artifact (method.md section 5).

Per case: the attitude of every controller against the reference (one panel
per channel, the controllers on the same axes, as the study plots them), the
same against the linear prediction (the controller on the linear model without
fin limits), the tracking metrics per channel and controller, the linear
prediction beside the nonlinear run (overshoot, IAE, peak error, and the fin
angle and rate the linear loop needs), the fin angles and rates with their
limits and the fin usage, over all fins and per fin. Every number is read from
the artifact (definitions in :mod:`auvctl.simulation.metrics`; the fin rates
drawn are :func:`auvctl.simulation.metrics.fin_rates` of the stored angles).
Then the working-range search: each probed amplitude with its verdict and the
range found. For a case
with static output uncertainty y_m = (I + Delta_o) y the chapter states the
steady-state error any controller that zeroes the *measured* error must leave,
(I + Delta_o)^-1 r - r, so that error is not mistaken for a controller defect.
"""

from __future__ import annotations

import math

import numpy as np

from .. import contract
from ..records import read_record
from ..result_records import SimulateRecord
from ..simulation.metrics import fin_rates
from ..simulation.metrics_record import RunMetrics
from ..simulation.scenario import CHANNELS, final_reference, measurement_floor
from . import figures
from .analysis_section import controller_label, fval
from .section import RunData, Section

__all__ = ["SECTION", "simulation_context", "final_reference", "measurement_floor", "scenario_params",
           "tiny", "METRIC_COLUMNS"]

#: (key, heading, unit, format) of the tracking-metric columns
METRIC_COLUMNS = (("iae", "IAE", "rad s", ".4g"), ("ise", "ISE", "rad² s", ".3g"),
                  ("peak_error", "peak error", "rad", ".4g"), ("steady_state_error", "steady-state error", "rad", ".3g"),
                  ("cross_coupling_peak", "cross-coupling peak", "rad", ".3g"),
                  ("settling_time", "settling time", "s", ".3g"))
#: (heading, unit) of the linear-prediction columns (values from ``nonlinearity`` and ``linear.fins``)
LINEAR_COLUMNS = (("overshoot max, linear", "%"), ("overshoot max, nonlinear", "%"),
                  ("IAE sum, linear", "rad s"), ("IAE sum, nonlinear", "rad s"),
                  ("peak error, linear", "rad"), ("peak error, nonlinear", "rad"),
                  ("fin angle needed (linear peak)", "deg"), ("fin rate needed (linear peak)", "deg/s"),
                  ("linear demand at/over the angle limit", "% of time"),
                  ("linear demand at/over the rate limit", "% of time"))
#: numbers below this [rad] print as "< 1e-9" (round-off, not a measured error)
TINY = 1e-9


def tiny(value, spec=".3g") -> str:
    """A metric for a table cell: 'n/a' for NaN, '< 1e-9' below round-off, else formatted."""
    v = fval(value)
    if not math.isfinite(v):
        return "n/a"
    if abs(v) < TINY:
        return f"< {TINY:g}"
    return format(v, spec)


def scenario_params(art) -> dict:
    """The recorded scenario parameters by name (from the artifact's provenance)."""
    sim = art.provenance["parameters"]["simulate"]
    return {sc["name"]: sc for sc in sim["scenarios"]}


def _ref_text(refs: dict) -> str:
    parts = []
    for ch in reversed(CHANNELS):  # the study's order: yaw, pitch, roll
        r = refs.get(ch)
        if not r:
            continue
        if r["kind"] == "ramp":
            parts.append(f"{ch}: ramp at {fval(r['start']):g} s, {fval(r['rate']):g} rad/s to {fval(r['amplitude']):g} rad")
        elif r["kind"] == "step":
            parts.append(f"{ch}: step of {fval(r['value']):g} rad at {fval(r['time']):g} s")
        else:
            parts.append(f"{ch}: table of {len(r['times'])} points")
    return "; ".join(parts)


def _pct(value) -> float:
    return 100.0 * fval(value)


def _linear_rows(ctrls, results: dict[str, RunMetrics]) -> list[dict]:
    """Per controller: the linear prediction beside the nonlinear run (from ``nonlinearity``)."""
    rows = []
    for c in ctrls:
        nl = results[c].nonlinearity
        if not nl or results[c].linear is None:
            continue
        lf = results[c].linear.fins
        rows.append({"controller": controller_label(c),
                     "status": f"{nl['status']['linear']} / {nl['status']['nonlinear']}",
                     "cells": [tiny(nl["overshoot_max_pct"]["linear"], ".3g"),
                               tiny(nl["overshoot_max_pct"]["nonlinear"], ".3g"),
                               tiny(nl["iae_sum"]["linear"], ".4g"), tiny(nl["iae_sum"]["nonlinear"], ".4g"),
                               tiny(nl["peak_error_max"]["linear"], ".4g"),
                               tiny(nl["peak_error_max"]["nonlinear"], ".4g"),
                               format(fval(nl["peak_fin_deg"]["linear"]), ".3g"),
                               format(fval(nl["peak_fin_rate_deg_s"]["linear"]), ".3g"),
                               format(_pct(lf.angle_limit_fraction), ".3g"),
                               format(_pct(lf.rate_limit_fraction), ".3g")]})
    return rows


def _case(name: str, results: dict[str, RunMetrics], params: dict, z: SimulateRecord, fins: list,
          dt: float | None) -> dict:
    ctrls = list(results)
    runs = {c: z.run(name, c) for c in ctrls}
    fin_names = [f["name"] for f in fins]
    angle_limit = max(fval(f["max_angle_deg"]) for f in fins)
    first = runs[ctrls[0]]
    t_ref, ref = first.t, first.references
    resp = figures.attitude_responses(CHANNELS, t_ref, ref,
                                      [(controller_label(c), r.t, r.attitude) for c, r in runs.items()],
                                      title=f"Case {name}: attitude against the reference")
    lin = [c for c in ctrls if runs[c].linear_x is not None]
    lin_svg = None
    if lin:
        lin_svg = figures.linear_predictions(
            CHANNELS, t_ref, ref,
            [{"label": controller_label(c), "t": runs[c].t, "attitude": runs[c].attitude,
              "t_linear": runs[c].linear_t, "attitude_linear": runs[c].linear_attitude}
             for c in lin], title=f"Case {name}: nonlinear runs and linear predictions")
    fins_svg = figures.fin_angles([(controller_label(c), r.t, np.degrees(r.fins)) for c, r in runs.items()],
                                  fin_names, angle_limit, title=f"Case {name}: fin angles")
    rate_series = []
    for c, r in runs.items():
        t = np.asarray(r.t, float)
        if t.size > 1:
            h = t[1] - t[0]
            rate_series.append((controller_label(c), t[:-1] + 0.5 * h, np.degrees(fin_rates(r.fins, h))))
    rates_svg = (figures.fin_rates(rate_series, fin_names, [fval(f["max_rate_deg_s"]) for f in fins],
                                   title=f"Case {name}: fin rates") if rate_series else None)
    rows = []
    for ch in CHANNELS:
        for c in ctrls:
            m = results[c].channels[ch]
            rows.append({"channel": ch, "controller": controller_label(c),
                         "cells": [tiny(getattr(m, k), spec) for k, _, _, spec in METRIC_COLUMNS]
                         + [tiny(m.overshoot_pct, ".3g")]})
    fin_rows, per_fin, notes = [], [], []
    for c in ctrls:
        r, f = results[c], results[c].fins
        fin_rows.append({"controller": controller_label(c), "status": r.status,
                         "simulated": r.simulated_time, "rms": f.rms_deg,
                         "peak": f.peak_deg, "angle_pct": _pct(f.angle_limit_fraction),
                         "rate_pct": _pct(f.rate_limit_fraction), "rate_rms": f.rate_rms_deg_s,
                         "rate_peak": f.peak_rate_deg_s, "chatter": f.chattering_reversals_per_s,
                         "chatter_max": f.max_reversals_per_s})
        for k, pf in enumerate(f.per_fin):
            per_fin.append({"controller": controller_label(c), "first": k == 0, "name": pf.name,
                            "angle_pct": _pct(pf.angle_limit_fraction), "rate_pct": _pct(pf.rate_limit_fraction),
                            "reversals": pf.reversals_per_s, "peak": pf.peak_deg,
                            "rms": pf.rms_deg, "rate_peak": pf.peak_rate_deg_s,
                            "rate_rms": pf.rms_rate_deg_s})
        if r.status != "completed":
            notes.append(f"{controller_label(c)} {r.status} at t = {r.simulated_time:.3g} s;"
                         f" its metrics cover the simulated part only.")
    noise = fval(params.get("noise_power", 0.0))
    D = np.asarray(params.get("output_uncertainty") or np.zeros((3, 3)), float)
    floor = measurement_floor(params)
    extras = []
    if noise > 0:
        var = f", sample variance {noise / dt:.3g} rad² at the {dt:g} s controller sample" if dt else ""
        extras.append(f"white measurement noise of power {noise:g} rad² s per output{var} (seed {params.get('seed')})")
    if np.any(D):
        extras.append("static output uncertainty y_m = (I + Delta_o) y with Delta_o = "
                      + "[" + "; ".join(" ".join(f"{v:g}" for v in row) for row in D) + "]")
    if any(abs(fval(v)) > 0 for v in params.get("current") or []):
        extras.append(f"current {params['current']} m/s ({params.get('current_frame')} frame)")
    if params.get("perturbations"):
        extras.append("hull perturbations " + ", ".join(params["perturbations"]))
    return {
        "name": name, "description": params.get("description") or "",
        "duration": fval(params.get("duration")), "references": _ref_text(params["references"]),
        "extras": extras, "response_svg": resp, "linear_svg": lin_svg, "fins_svg": fins_svg,
        "rates_svg": rates_svg, "rows": rows, "fin_rows": fin_rows, "per_fin": per_fin,
        "linear_rows": _linear_rows(ctrls, results),
        "notes": notes, "controllers": [controller_label(c) for c in ctrls],
        "floor": None if floor is None else [f"{v:.3g}" for v in floor],
    }


def _range(rs: dict) -> dict:
    out = []
    for c, r in rs["results"].items():
        lp, sf = r["largest_passing_amplitude_rad"], r["smallest_failing_amplitude_rad"]
        lp, sf = (None if v is None else fval(v) for v in (lp, sf))
        probes = [{"n": k + 1, "amplitude": fval(p["amplitude"]), "deg": math.degrees(fval(p["amplitude"])),
                   "passed": bool(p["passed"]), "reason": p["reason"]} for k, p in enumerate(r["probes"])]
        if lp is None:
            found = f"fails already at the smallest amplitude probed, {sf:.4g} rad"
        elif sf is None:
            found = f"tracks up to the largest amplitude probed, {lp:.4g} rad (the range may be wider)"
        else:
            found = (f"tracks {lp:.4g} rad ({math.degrees(lp):.3g} deg), fails at {sf:.4g} rad "
                     f"(bracket width {sf - lp:.2g} rad)")
        out.append({"controller": controller_label(c), "name": c, "largest_passing": lp, "smallest_failing": sf,
                    "found": found, "probes": probes})
    svg = figures.range_probes([{"label": r["controller"], "probes": [(p["amplitude"], p["passed"]) for p in r["probes"]],
                                 "largest_passing": r["largest_passing"], "smallest_failing": r["smallest_failing"]}
                                for r in out], title=f"Working-range search on case {rs['scenario']}")
    return {"scenario": rs["scenario"], "criteria": rs["criteria"], "controllers": out, "svg": svg}


def simulation_context(run: RunData) -> dict:
    art = run[contract.SIMULATE.manifest]
    s, z = art.summary, read_record(art)
    params = scenario_params(art)
    fins = s["settings"]["fins"]
    dts = [fval(v) for v in (s["settings"].get("sample_times_s") or {}).values()]
    dt = min(dts) if dts else None
    where = f"{art.path}: summary.cases"
    cases = [_case(name, {c: RunMetrics.from_dict(m, f"{where}.{name}.{c}") for c, m in results.items()},
                   params.get(name, {"references": {}}), z, fins, dt)
             for name, results in s["cases"].items() if results]
    st = s["settings"]
    return {
        "cases": cases, "columns": [{"title": h, "unit": u} for _, h, u, _ in METRIC_COLUMNS]
        + [{"title": "overshoot", "unit": "%"}],
        "settings": st, "sample_times": st.get("sample_times_s") or {},
        "range": _range(s["range_search"]) if s.get("range_search") else None,
        "fin_limit": max(fval(f["max_angle_deg"]) for f in fins),
        "fin_rate_limit": max(fval(f["max_rate_deg_s"]) for f in fins), "n_fins": len(fins),
        "fin_names": [f["name"] for f in fins],
        "limit_tolerance_pct": 100.0 * fval(st["fin_limit_tolerance"]),
        "linear_columns": LINEAR_COLUMNS,
        "settling_band": art.provenance["parameters"]["simulate"].get("settling_band"),
        "final_window": art.provenance["parameters"]["simulate"].get("final_window"),
        "tiny": TINY,
    }


SECTION = Section(key="simulation", title="Nonlinear simulation", stage="simulate",
                  requires=(contract.SIMULATE.requires,),
                  template="section_simulate.j2", context=simulation_context)
