"""Report chapter from the ``design smc`` artifact (method.md section 3).

Sliding poles, the range-space dynamics Phi, rho and delta, the closed-loop
poles of the linear part with state feedback and with the Kalman estimator in
the loop, the estimator poles, the reaching-condition numbers and the checks
the stage verified.
"""

from __future__ import annotations

from .. import contract
from . import figures
from .section import RunData, Section, poles_text, sorted_poles

__all__ = ["SECTION", "smc_context"]

_SMC = contract.DESIGN_SMC.manifest

_SURFACE = {"lqr": "quadratic minimisation (LQR on the reduced-order system)", "poles": "pole placement"}

_CHECK_TEXT = {
    "linear_part_stable": "linear part of the law (state feedback) is stable",
    "estimator_stable": "continuous Kalman estimator is stable",
    "discrete_estimator_stable": "discrete Kalman estimator is stable (|z| < 1)",
    "observer_loop_stable": "loop with the estimator in it (observer-based feedback) is stable",
    "separation_mismatch": "separation principle: largest distance between the observer-loop poles "
                           "and the union of controller and estimator poles",
}


def smc_context(run: RunData) -> dict:
    art = run[_SMC]
    s = art.summary
    cfg = art.provenance["parameters"]["design_smc"]
    cl = sorted_poles(s["closed_loop_poles"])
    obs = sorted_poles(s["observer_loop_poles"])
    sliding = sorted_poles(s["sliding_poles"])
    est = sorted_poles(s["estimator"]["continuous_poles"])
    est_d = sorted_poles(s["estimator"]["discrete_poles_as_continuous"])
    svg = figures.pole_map(
        [("closed loop, state feedback (linear part)", cl),
         ("closed loop with the Kalman estimator", obs),
         ("sliding poles (reduced motion on s = 0)", sliding),
         ("Kalman estimator poles (continuous)", est)],
        title="Sliding mode design: closed-loop, sliding and estimator poles", symlog=True)
    checks = []
    for key, value in s["verification"].items():
        if isinstance(value, bool):
            checks.append({"key": key, "text": _CHECK_TEXT.get(key, key), "value": "pass" if value else "FAIL",
                           "ok": value})
        else:
            checks.append({"key": key, "text": _CHECK_TEXT.get(key, key), "value": f"{value:.3g}", "ok": None})
    reach = s["reaching"]
    return {
        "surface_method": _SURFACE.get(s["surface_method"], s["surface_method"]), "allocation_method": s["allocation_method"],
        "n_states": s["n_states"], "n_virtual_inputs": s["n_virtual_inputs"],
        "input_names": s["input_names"], "rank_B": s["rank_B"], "cond_B2": s["cond_B2"],
        "states": s["states"],
        "Q_diagonal": cfg.get("Q_diagonal"),
        "W_diagonal": cfg["estimator"]["W_diagonal"], "V_diagonal": cfg["estimator"]["V_diagonal"],
        "rho": s["rho"], "delta": s["delta"],
        "phi_eigenvalues": poles_text(sorted_poles(s["phi_eigenvalues"])),
        "sliding_poles": poles_text(sliding),
        "closed_loop_poles": poles_text(cl),
        "observer_loop_poles": poles_text(obs),
        "estimator_poles": poles_text(est),
        "estimator_discrete_poles": poles_text(est_d),
        "sample_time": s["estimator"]["sample_time_s"],
        "noise_discretisation": s["estimator"]["noise_discretisation"],
        "uncertainty": reach["uncertainty"],
        "rho_c": reach["rho_bound"]["slope_c"], "rho_d": reach["rho_bound"]["offset_d"],
        "rho_definition": reach["rho_bound"]["definition"],
        "region_radius": reach["region_radius"], "region_definition": reach["region_definition"],
        "s_bound": reach["boundary_layer_s_bound"],
        "feedforward": s["feedforward"],
        "integral": s.get("integral_action") if (s.get("integral_action") or {}).get("enabled") else None,
        "pole_svg": svg,
        "checks": checks,
        "all_passed": all(c["ok"] is not False for c in checks),
        "key_numbers": [
            ("sliding poles", poles_text(sliding)),
            ("estimator poles", poles_text(est)),
            ("sliding region (rho = " + f"{s['rho']:g})", f"||e|| < {reach['region_radius']:.4g}"),
        ],
    }


SECTION = Section(key="design-smc", title="Sliding mode design", stage="design smc",
                  requires=(contract.DESIGN_SMC.requires,),
                  template="section_design_smc.j2", context=smc_context)
