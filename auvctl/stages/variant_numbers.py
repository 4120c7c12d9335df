"""The headline numbers of one run folder, read from its artifacts (for the ``variants`` stage).

:func:`folder_rows` reads, through :func:`auvctl.artifacts.read_artifact` (every hash
verified), the designs, the analysis, the simulations and the comparison of a run
folder, and returns one row per controller with the numbers the report's chapter
"Variants beside the study" shows. Nothing is computed here that another stage does
not already store: the per-case sums and maxima are the comparison's inputs
(``compare.yaml``, :func:`auvctl.comparison.gather`), the mu bounds the analysis's
robust performance (``analyze.yaml``) and the design's check on the true plant
(``design_mu.yaml``), the fin-bias response the analysis's input side.
"""

from __future__ import annotations

import math
from pathlib import Path

from ..artifacts import fval, read_artifact
from ..errors import ArtifactError
from . import analyze as analyze_stage
from . import compare as compare_stage
from . import design_lqr as lqr_stage
from . import design_mu as mu_stage
from . import design_smc as smc_stage

__all__ = ["folder_rows", "CONTROLLERS", "DESIGN_MANIFESTS"]

#: the controllers, in the table's order
CONTROLLERS = ("smc", "mu", "lqr")
#: each controller's design artifact (manifest, kind)
DESIGN_MANIFESTS = {"smc": (smc_stage.MANIFEST, smc_stage.KIND), "mu": (mu_stage.MANIFEST, mu_stage.KIND),
                    "lqr": (lqr_stage.MANIFEST, lqr_stage.KIND)}


def _read(folder: Path, manifest: str, kind: str, used: dict):
    path = folder / manifest
    if not path.exists():
        return None
    art = read_artifact(path, kind=kind)
    used[manifest] = art
    return art


def _vec(values) -> list:
    return [fval(v) for v in values or []]


def _smc_design(art) -> dict:
    s = art.summary
    ia = s.get("integral_action") or {}
    cfg = art.provenance["parameters"]["design_smc"]
    enabled = bool(ia.get("enabled"))
    q = _vec((cfg.get("integral_action") or {}).get("Q_diagonal")) if enabled else []
    # the tuning that sets the loop's gains: a row whose SMC differs in it says so
    est = cfg.get("estimator") or {}
    tuning = (f"Q = [{', '.join(format(v, 'g') for v in _vec(cfg.get('Q_diagonal')))}], "
              f"phi_lambda {cfg.get('phi_lambda', 'default')} 1/s, rho {cfg.get('rho')} rad, "
              f"estimator V = [{', '.join(format(v, 'g') for v in _vec(est.get('V_diagonal')))}]"
              + (", reference feed-forward" if cfg.get("feedforward") else ""))
    integral = f"integral action, Q_I = [{', '.join(format(v, 'g') for v in q)}]" if enabled else "no integral action"
    return {"label": "SMC + integral action" if enabled else "SMC",
            "order": int(s["n_states"]) + int(s.get("n_integrators") or 0),
            "integral_action": enabled, "integral_Q_diagonal": q,
            "note": ((f"integrators of the measured attitude error in the surface, Q_I = "
                      f"[{', '.join(format(v, 'g') for v in q)}]" if enabled else "no integral action")
                     + f"; {tuning}"),
            "short": integral}


def _mu_design(art, s_corner) -> dict:
    s = art.summary
    w = s["weights"]
    aa = w.get("actuator_aware")
    aw = (s.get("anti_windup") or {}).get("scheme", "none")
    base = {"order": int(s["controller_order"]), "full_order": int(s["full_order"]), "weights": w["option"],
            "s_corner_rad_s": fval(s_corner), "anti_windup": aw,
            "design_mu_upper_bound": fval(s["mu_true_plant"]["mu_upper_bound_peak"]),
            "design_mu_lower_bound": fval(s["mu_true_plant"]["mu_lower_bound_peak"])}
    if aa:
        cb = aa["control_bound"]
        base.update(label="mu (actuator-aware weights)", m_bound={
            "angle_level_db": fval(cb["angle_level_db"]), "rate_level_db": fval(cb["rate_level_db"]),
            "rolloff_rad_s": fval(cb["rolloff_freq_rad_s"])},
            corner_rule=aa.get("corner_rule"), fin_bias_channel_deg=math.degrees(fval(aa.get("fin_bias_rad"))))
        base["note"] = (f"actuator-aware weights: S_o corner {base['s_corner_rad_s']:.3g} rad/s ({aa.get('corner_rule')} "
                        f"rule), M_o bound from the fins ({base['m_bound']['angle_level_db']:.3g} dB from the angle "
                        f"limit, {base['m_bound']['rate_level_db']:.3g} dB from the rate limit, roll-off from "
                        f"{base['m_bound']['rolloff_rad_s']:.3g} rad/s), fin-bias channel "
                        f"{base['fin_bias_channel_deg']:.3g} deg; anti-windup {aw}; order {base['order']} of "
                        f"{base['full_order']}")
        base["short"] = (f"actuator-aware: S_o corner {base['s_corner_rad_s']:.3g} rad/s, M_o from the fin limits, "
                         f"{base['fin_bias_channel_deg']:.3g} deg fin-bias channel; anti-windup {aw}")
    else:
        cb = w["control_bound"]
        base.update(label="mu (study bounds)", m_bound={"level_db": fval(cb["level_db"]),
                                                        "corner_rad_s": 10.0 ** fval(cb["log10_corner_freq"])})
        base["note"] = (f"the study's bounds: S_o corner {base['s_corner_rad_s']:.3g} rad/s, M_o bound "
                        f"{base['m_bound']['level_db']:.3g} dB; anti-windup {aw}; order {base['order']} of "
                        f"{base['full_order']}")
        base["short"] = (f"study's bounds: S_o corner {base['s_corner_rad_s']:.3g} rad/s, M_o "
                         f"{base['m_bound']['level_db']:.3g} dB; anti-windup {aw}")
    return base


def _lqr_design(art) -> dict:
    s = art.summary
    b = s["weights"]["bryson"]
    tt = (s.get("anti_windup") or {}).get("tracking_time_s")
    return {"label": "LQI baseline", "order": int(s["controller_order"]),
            "fin_fraction": fval(b["fin_fraction"]), "anti_windup_time_s": fval(tt),
            "note": (f"LQI, Bryson weights (fins to {fval(b['fin_fraction']):g} of their angle limit), the SMC's "
                     f"Kalman estimator; integrator back-calculation {fval(tt):g} s"),
            "short": f"Bryson weights, fins to {fval(b['fin_fraction']):g} of the angle limit"}


def _fin_bias(side: dict | None, outputs) -> dict | None:
    """The analysis's constant fin-bias response: heading (psi) error at each horizon, time back within 0.01 rad."""
    if not side or not side.get("fin_bias"):
        return None
    fb = side["fin_bias"]
    outputs = [str(o) for o in outputs or ("phi", "theta", "psi")]
    k = outputs.index("psi") if "psi" in outputs else len(outputs) - 1
    within = fb.get("time_within_0p01_rad_s")
    within = max(_vec(within)) if isinstance(within, list) else fval(within)
    return {"fins": list(fb.get("fins") or []), "magnitude_deg": fval(fb.get("magnitude_deg")),
            "channel": outputs[k],
            "error_at_s": {str(h): fval(v[k]) for h, v in (fb.get("error_at_s") or {}).items()},
            # NaN in the analysis: never within the band over its horizon
            "time_within_0p01_rad_s": within}


def folder_rows(folder) -> tuple[list[dict], dict]:
    """One row per controller of the run folder ``folder``, and the artifacts read ({manifest: Artifact}).

    Needs ``design_smc``, ``design_mu`` and ``compare``; ``design_lqr`` and ``analyze`` are
    read when present (a row then has None where they are missing). The cases are the
    comparison's roles A, B, C (:func:`auvctl.comparison.case_roles`, stored in compare.yaml).
    """
    folder = Path(folder)
    used: dict = {}
    cmp = _read(folder, compare_stage.MANIFEST, compare_stage.KIND, used)
    if cmp is None:
        raise ArtifactError(f"{folder / compare_stage.MANIFEST}: no such artifact; the variants stage reads the "
                            f"comparison of every run folder (run `auvctl compare`, or `auvctl run`)")
    inputs = cmp.summary["inputs"]
    designs = {c: _read(folder, m, k, used) for c, (m, k) in DESIGN_MANIFESTS.items()}
    ana = _read(folder, analyze_stage.MANIFEST, analyze_stage.KIND, used)
    analysed = (ana.summary["controllers"] if ana is not None else {})
    outputs = ((ana.summary.get("input_side_settings") or {}).get("outputs") if ana is not None else None)
    cases = inputs.get("cases") or {}
    roles = inputs.get("roles") or {}
    ranges = inputs.get("range") or {}
    rows = []
    for c in CONTROLLERS:
        if designs[c] is None:
            continue
        design = (_smc_design(designs[c]) if c == "smc" else _lqr_design(designs[c]) if c == "lqr"
                  else _mu_design(designs[c], inputs["effort"]["mu"]["s_corner"]))
        a = analysed.get(c)
        rp = (a or {}).get("robust_performance") or {}
        row = {"controller": c, "label": design.pop("label"), "design": design,
               "analysis_weights": (ana.summary.get("weights") or {}).get("option") if ana is not None else None,
               "mu_upper_bound": fval(rp.get("mu_upper_bound_peak")) if a else None,
               "mu_lower_bound": fval(rp.get("mu_lower_bound_peak")) if a else None,
               "fin_bias": _fin_bias((a or {}).get("input_side"), outputs), "cases": {}, "range": None}
        for role in ("A", "B", "C"):
            name = roles.get(role)
            r = (cases.get(name) or {}).get("results", {}).get(c) if name else None
            if r is not None:
                row["cases"][role] = {"scenario": name, "status": r["status"], "iae_sum": fval(r["iae_sum"]),
                                      "overshoot_max_pct": fval(r["overshoot_max"]),
                                      "angle_limit_fraction": fval(r["angle_limit"]),
                                      "rate_limit_fraction": fval(r["rate_limit"])}
        rr = ranges.get(c)
        if rr is not None:
            lo, hi = rr.get("largest_passing"), rr.get("smallest_failing")
            row["range"] = {"scenario": inputs.get("range_scenario"),
                            "largest_passing_rad": None if lo is None else fval(lo),
                            "smallest_failing_rad": None if hi is None else fval(hi),
                            "bracket_rad": None if lo is None or hi is None else fval(hi) - fval(lo),
                            "failing_reason": rr.get("failing_reason")}
        rows.append(row)
    return rows, used

