"""The robustness stage's robust-performance mu and mixed-mu synthesis (issue 15, items 3c and 5).

Helpers of :mod:`auvctl.stages.robustness`:

- :func:`study_weights`: the performance weight ``W_perf`` (``1 / bound on S_o``) and the
  additive-uncertainty weight ``W_unc`` (``1 / bound on M_o``) of the study's mu design,
  rebuilt from the ``design mu`` artifact's record of them when it exists (so the numbers
  are the design's, actuator-aware corner included), else from the spec's bounds;
- :func:`rp_entry`: the robust-performance mu of one controller over the ranges
  (:func:`auvctl.analysis.robust_performance.robust_performance`, scale 1), bounds labelled;
- :func:`design_mixed`: the mixed-mu controller ``mu_mixed``
  (:func:`auvctl.design.mixed_mu.mixed_mu_synthesis`) over ``robustness.synthesis.range_scale``
  x the ranges, and the complex-block ``design mu`` controller's mixed-mu bounds on the same
  problem beside it. The simulator runs the mixed design sampled with a zero-order hold at
  ``design_mu.sample_time`` with the anti-windup of ``design_mu`` (``anti_windup``,
  ``anti_windup_weight``, ``anti_windup_limits``: :func:`auvctl.design.anti_windup.design_anti_windup`
  on the nominal plant), so that the two mu designs meet the fin limits the same way.

A fin-bias channel of actuator-aware weights (``W_dist``) is not part of the mixed problem.
"""

from __future__ import annotations

from pathlib import Path

import control
import numpy as np

from .. import contract
from ..analysis.blocks import MuError
from ..analysis.robust_performance import RULE as RP_RULE, robust_performance
from ..artifacts import read_artifact
from ..design.anti_windup import design_anti_windup
from ..design.mixed_mu import mixed_bounds, mixed_mu_synthesis, mixed_structure, parametric_plant
from ..design.reduction import loop_check
from ..design.weights import diagonal_weight
from ..errors import DesignError, SynthesisError
from ..simulation.controllers import LtiController
from ..result_records import MIXED_NAME, MixedControllerRecord, RobustMarginRecord
from .mu_weights import bounds_from_spec, weights_from_summary

__all__ = ["MIXED", "study_weights", "rp_entry", "design_mixed", "RP_UPPER_LABEL", "RP_LOWER_LABEL"]

#: the name of the mixed-mu controller in the robustness artifact
MIXED = MIXED_NAME
RP_UPPER_LABEL = "mu upper bound (D,G scalings): guaranteed"
RP_LOWER_LABEL = "mu lower bound (verified perturbation)"


def study_weights(study, out_dir: Path, ny: int, nu: int):
    """``(W_perf, W_unc, source, parent paths)`` of the study's mu design (see the module docstring)."""
    path = Path(out_dir) / contract.DESIGN_MU.manifest
    if path.exists():
        art = read_artifact(path, kind=contract.DESIGN_MU.kind)
        dw = weights_from_summary(art.summary["weights"])
        bS, bM, src, parents = dw.bound_S, dw.bound_M, f"{path.name} (weights the mu design used)", [path]
    else:
        bS, bM = bounds_from_spec(study)
        src, parents = "design_mu.performance_bound and design_mu.control_bound", []
    Wp = diagonal_weight([bS.weight()] * ny, inputs="e", outputs="z_perf")
    Wu = diagonal_weight([bM.weight()] * nu, inputs="u", outputs="z_unc")
    return Wp, Wu, src, parents


def rp_entry(lft, K, W_perf, omega) -> tuple[dict, RobustMarginRecord]:
    """The robust-performance entry of one controller (scale 1: the ranges) and its mu curves."""
    r = robust_performance(lft, K, W_perf, omega, scale=1.0)
    entry = {"scale": r.scale, "upper_peak": r.upper_peak, "upper_label": RP_UPPER_LABEL,
             "upper_peak_frequency_rad_s": r.upper_peak_omega, "lower_peak": r.lower_peak,
             "lower_label": RP_LOWER_LABEL, "lower_peak_frequency_rad_s": r.lower_peak_omega,
             "at_zero_frequency": {"upper_bound": r.at_zero[0], "lower_bound": r.at_zero[1]},
             "at_infinite_frequency": {"upper_bound": r.at_infinity[0], "lower_bound": r.at_infinity[1]},
             "nominal_weighted_S_o_peak": r.nominal_peak, "achieved": bool(r.upper_peak < 1.0),
             "structure": "parametric blocks (real, repeated) + full complex performance block on W_perf S_o",
             "rule": RP_RULE}
    return entry, RobustMarginRecord(omega=r.omega, mu_upper=r.mu_upper, mu_lower=r.mu_lower)


def _bounds_entry(b) -> dict:
    return {"mu_upper_bound_peak": b.upper_peak, "mu_upper_bound_peak_frequency_rad_s": b.upper_peak_omega,
            "mu_lower_bound_peak": b.lower_peak, "mu_lower_bound_peak_frequency_rad_s": b.lower_peak_omega,
            "at_zero_frequency": {"upper_bound": b.at_zero[0], "lower_bound": b.at_zero[1]},
            "at_infinite_frequency": {"upper_bound": b.at_infinity[0], "lower_bound": b.at_infinity[1]}}


def design_mixed(study, lft, W_perf, W_unc, complex_K, G, say) -> tuple:
    """Design ``mu_mixed``: ``(continuous K, simulator controller, summary entry, arrays)``.

    ``complex_K``: the ``design mu`` controller (continuous), or None; its mixed-mu bounds on the
    same problem are placed beside the design's. ``G``: the nominal attitude plant (outputs x fins),
    for the anti-windup of ``design_mu.anti_windup``.

    Raises
    ------
    DesignError
        Naming ``robustness.synthesis`` (bad setting, or the synthesis failed its own checks).
    """
    syn = study.spec["robustness"]["synthesis"]
    mu_cfg = study.spec["design_mu"]
    f = syn["frequency"]
    w = np.logspace(np.log10(f["min"]), np.log10(f["max"]), f["points"])
    wf = np.geomspace(f["min"], f["max"], max(2 * f["points"], 60))      # the verification grid
    say(f"robustness: mixed-mu synthesis over {syn['range_scale']:g} x the ranges (D-K on the complex cover, "
        f"at most {syn['max_iterations']} iterations, D fits of order {syn['d_order']}, {f['points']} frequencies)")
    try:
        md = mixed_mu_synthesis(lft, W_perf, W_unc, w, range_scale=syn["range_scale"],
                                shift=mu_cfg["integrator_shift"], max_iter=syn["max_iterations"],
                                d_order=syn["d_order"], final_omega=wf, reduce=syn["reduction"], progress=say)
    except (DesignError, SynthesisError, MuError) as exc:
        raise type(exc)(f"{study.path}: robustness.synthesis: {exc}") from exc
    K = md.controller
    Kc = control.ss(K.A, K.B, K.C, K.D)
    b = md.bounds
    entry = {
        "method": "D-K iteration on the complex cover of the parametric blocks (each real delta_i I_r as a full "
                  "complex r x r block), every iterate verified with the mixed-mu upper bound (real blocks, D,G "
                  "scalings) and the lowest kept (auvctl.design.mixed_mu)",
        "range_scale": md.range_scale,
        "structure": "parametric blocks x range_scale (real), additive uncertainty on M_o (complex ny x nu), "
                     "performance on S_o (complex ny x ny); the weights of the mu design",
        "iterations": [{"iteration": r.iteration, "gamma": r.gamma,
                        "cover_mu_upper_bound_peak": r.mu_upper_peak,
                        "mixed_mu_upper_bound_peak": float(p), "controller_order": r.controller_order}
                       for r, p in zip(md.iterations, md.iterate_mixed_upper_peak)],
        "selected_iteration": md.selected_iteration, "stop_reason": md.stop_reason,
        "order": md.order, "full_order": md.full_order, "reduction": md.reduction,
        "mixed_mu": _bounds_entry(b),
        "cover_mu_upper_bound_peak": md.cover_upper_peak,
        "robust_performance_achieved": bool(b.upper_peak < 1.0),
        "guarantee": (f"robust performance over {md.range_scale:g} x the ranges (and every ||Delta_A|| <= 1) if the "
                      f"mixed upper-bound peak is below 1; robust stability over range_scale / peak = "
                      f"{md.range_scale / b.upper_peak:.4g} x the ranges in any case"),
        "closed_loop_max_real_pole": md.closed_loop_max_real_pole,
        "synthesis_time_s": md.elapsed_s,
        "sample_time_s": mu_cfg["sample_time"],
        "simulated_as": None,
        "complex_design_on_same_problem": None,
    }
    # the arrays, as fields of auvctl.result_records.RobustnessRecord
    arrays = {"mixed_controller": MixedControllerRecord(K_A=np.asarray(K.A), K_B=np.asarray(K.B),
                                                        K_C=np.asarray(K.C), K_D=np.asarray(K.D)),
              "synthesis": RobustMarginRecord(omega=b.omega, mu_upper=b.upper, mu_lower=b.lower)}
    if complex_K is not None:
        gp = parametric_plant(lft, W_perf, W_unc, range_scale=md.range_scale)
        N, max_re = loop_check(gp, complex_K)
        if max_re < 0:
            cb = mixed_bounds(N, mixed_structure(lft), wf)
            entry["complex_design_on_same_problem"] = {**_bounds_entry(cb), "order": int(complex_K.nstates)}
            arrays["synthesis_complex"] = RobustMarginRecord(omega=cb.omega, mu_upper=cb.upper, mu_lower=cb.lower)
            say(f"robustness: the mu design on the same problem: mixed mu upper bound peak {cb.upper_peak:.4g}, "
                f"lower {cb.lower_peak:.4g} (the mixed design: {b.upper_peak:.4g} .. {b.lower_peak:.4g})")
    try:
        aw = design_anti_windup(mu_cfg["anti_windup"], Kc, G, mu_cfg["sample_time"], mu_cfg["anti_windup_weight"],
                                mu_cfg["anti_windup_limits"])
    except DesignError as exc:
        raise DesignError(f"{study.path}: robustness.synthesis: the anti-windup of design_mu.anti_windup for "
                          f"{MIXED}: {exc}") from exc
    entry["simulated_as"] = (f"zero-order hold at {mu_cfg['sample_time']:g} s, anti-windup {aw.scheme}"
                             + (f" ({aw.limits} limits, weight {aw.weight:g}; design_mu.anti_windup)"
                                if aw.scheme != "none" else " (design_mu.anti_windup)"))
    entry["anti_windup"] = aw.summary()
    sim = LtiController(aw.Ak, aw.Bk, aw.Ck, aw.Dk, dt=aw.dt, name=MIXED, L=aw.L, anti_windup=aw.scheme,
                        aw_rate_limit=aw.limits == "angle_and_rate")
    return Kc, sim, entry, arrays
