"""Stage ``analyze``: open- and closed-loop analysis of every designed controller.

For each controller on the linear attitude model G (from ``linearize``):

- the controller as an LTI system u = K(s) e, e = r - y:
  * mu: the synthesised controller;
  * lqr (when the spec has design_lqr): the continuous LQI baseline with its Kalman
    estimator and integrators (``Kc_A..Kc_D`` of ``design_lqr.npz``);
  * smc: the small-signal equivalent of the sliding mode law with its estimator.
    Inside the boundary layer (||M e|| << delta) the unit vector law is linear,
    u = T_alloc (L + (rho / delta) N) e, so with the continuous Kalman estimator
    K(s) = -K_x (sI - A - B K_x + L_k C)^-1 L_k (regulation, x_ref = 0). Outside the
    layer the switched part is bounded by rho: the analysis describes small signals.
  Both are analysed in continuous time (the 100 Hz implementation is well above the
  loop bandwidths; the simulator uses the sampled forms);
- closed-loop poles; singular values of S_o, T_o, K S_o against the study's bounds;
- nominal performance sup sigma_max(W_perf S_o), robust stability sup sigma_max(W_unc K S_o)
  (exact mu for the single full ny x nu uncertainty block), and robust performance mu of
  F_l(P, K) for the [uncertainty, performance] block structure, upper AND lower bound;
- loop-at-a-time classical and disk margins, and the multivariable disk margin;
- the input side (auvctl.analysis.input_side): S_i and S_o G, the response to a constant
  1 deg bias on the rudder pair and to a steady 0.5 m/s beam current, and closed-loop poles
  left on plant poles (cancellations) or slow, visible in those responses.

Every frequency response is sampled on ``design_mu.analysis_frequency`` (rad/s, log-spaced;
default 1e-4..1e4 rad/s, 400 points), a key of the design_mu section because design mu's
final mu checks span it (:func:`auvctl.stages.design_mu.verification_range`); the classical
margins are computed at the exact crossovers inside that band.

The stage reads the artifacts, calls :func:`auvctl.analysis.controller_analysis.analyse_controller`
per controller and writes what it returns: the arrays through
:class:`auvctl.result_records.AnalyzeRecord`, each controller's summary through
:class:`auvctl.result_summaries.AnalyzedControllerSummary`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import control
import numpy as np

from .. import contract
from ..analysis import input_side as inside
from ..analysis.controller_analysis import (CURRENT_NAMES, ControllerAnalysis, analyse_controller, attitude_plant, current_input_matrix,
                                            smc_equivalent_controller)
from ..artifacts import make_provenance, read_artifact, write_artifact
from ..errors import ModelError
from ..freqresp import magnitude
from ..records import LinearizeRecord, read_record
from ..result_records import AnalyzeRecord, AnalyzedControllerRecord
from ..result_summaries import (AnalyzedControllerSummary, LoopMarginSummary, LoopPeaks, MultivariableDiskMargin,
                                NominalPerformance, RobustPerformance, RobustStability)
from ..spec import Study
from . import mu_weights

__all__ = ["KIND", "MANIFEST", "run", "smc_equivalent_controller", "current_input_matrix", "folder_controllers",
           "loop_weights", "LoopWeights", "controller_summary",
           "FIN_BIAS_GROUP", "FIN_BIAS_DEG", "CURRENT_NAMES", "CURRENT_M_S"]

KIND = contract.ANALYZE.kind
MANIFEST = contract.ANALYZE.manifest

#: The fin bias of the input-side analysis: the rudder pair (vertical tail fins, found by
#: orientation in the linear model's B, see input_side.fin_group), each fin 1 deg: a
#: typical fin zero offset (mounting or servo calibration error).
FIN_BIAS_GROUP = "rudder"
FIN_BIAS_DEG = 1.0
#: The steady current: body-frame components and value [m/s]. A beam current (vc) of
#: 0.5 m/s, the campaign's largest current speed, from the side that excites yaw; switched
#: on at t = 0 with zero derivative input (as the simulator applies a constant current).
CURRENT_M_S = (0.0, 0.5, 0.0)   # components CURRENT_NAMES (auvctl.analysis.controller_analysis)
#: the spec section of the optional LQI baseline (auvctl.stages.design_lqr.SECTION)
LQR_SECTION = "design_lqr"


def folder_controllers(study: Study, out_dir) -> tuple[dict, list, object]:
    """The designed controllers of a run folder as LTI systems u = K(s) e, for analysis.

    Returns ``({name: control.StateSpace}, [design manifests read], the mu design artifact or None)``,
    in the order smc, mu, lqr: the SMC's small-signal equivalent (:func:`smc_equivalent_controller`),
    the mu controller as synthesised, the continuous LQI baseline with its estimator (only when
    the spec has ``design_lqr``). A design artifact absent from the folder is left out.
    """
    out_dir = Path(out_dir)
    controllers, parents, mu_art = {}, [], None
    smc_path = out_dir / contract.DESIGN_SMC.manifest
    if smc_path.exists():
        controllers["smc"] = smc_equivalent_controller(read_record(read_artifact(smc_path,
                                                                                 kind=contract.DESIGN_SMC.kind)))
        parents.append(smc_path)
    mu_path = out_dir / contract.DESIGN_MU.manifest
    if mu_path.exists():
        mu_art = read_artifact(mu_path, kind=contract.DESIGN_MU.kind)
        r = read_record(mu_art)
        controllers["mu"] = control.ss(r.K_A, r.K_B, r.K_C, r.K_D, name="K_mu")
        parents.append(mu_path)
    lqr_path = out_dir / contract.DESIGN_LQR.manifest
    if study.spec.get(LQR_SECTION) is not None and lqr_path.exists():  # the optional baseline
        r = read_record(read_artifact(lqr_path, kind=contract.DESIGN_LQR.kind))
        controllers["lqr"] = control.ss(r.Kc_A, r.Kc_B, r.Kc_C, r.Kc_D, name="K_lqr")
        parents.append(lqr_path)
    return controllers, parents, mu_art


@dataclass(frozen=True)
class LoopWeights:
    """The weights a loop is judged with: the design weights, their generalized plant on G, the bounds sampled.

    weights : auvctl.stages.mu_weights.DesignWeights; P : GeneralizedPlant on G (true plant, no shift);
    bound_S, bound_KS : (nw,) |bound of S_o| and |bound of K S_o| on the grid [rad/rad].
    """

    weights: object
    P: object
    bound_S: np.ndarray
    bound_KS: np.ndarray


def loop_weights(study: Study, G, mu_art, omega, progress=None) -> LoopWeights:
    """The analysis's weights for plant ``G``: the mu design's as it recorded them (``mu_art``, so the
    robust-performance mu is the design's), or without a mu design the weights the spec asks for."""
    dw = (mu_weights.weights_from_summary(mu_art.summary["weights"]) if mu_art is not None
          else mu_weights.design_weights(study, G, progress=progress))
    P = mu_weights.generalized_plant(G, dw.bound_S, dw.bound_M, None, dw.dist_level)
    return LoopWeights(dw, P, magnitude(dw.bound_S.bound(), omega), magnitude(dw.bound_M.bound(), omega))


def controller_summary(a: ControllerAnalysis, ny: int, nu: int, input_side: dict | None = None
                       ) -> AnalyzedControllerSummary:
    """The analysis's record of one loop (analyze.yaml ``controllers.<name>``) from its analysis ``a``
    (margins and the multivariable disk margin computed: a stable loop, or ``margins_if_unstable``)."""
    rp, mimo = a.robust_performance, a.mimo
    rs_definition = (f"sup sigma_max(W_unc K S_o) = mu for the full {ny}x{nu} additive uncertainty block "
                     f"Delta_A, which sees the {nu}x{ny} W_unc K S_o (exact for one full block; < 1: robustly "
                     "stable)")
    return AnalyzedControllerSummary(
        order=a.order, closed_loop_stable=a.stable, closed_loop_max_real_pole=a.max_real_pole,
        peaks=LoopPeaks(float(np.max(a.sigma_S[:, 0])), float(np.max(a.sigma_T[:, 0])),
                        float(np.max(a.sigma_KS[:, 0]))),
        nominal_performance=NominalPerformance(a.nominal_performance.value, a.nominal_performance.frequency,
                                               "sup sigma_max(W_perf S_o) (< 1: S_o inside its bound)"),
        robust_stability=RobustStability(a.robust_stability.value, a.robust_stability.frequency, [ny, nu],
                                         rs_definition),
        robust_performance=None if rp is None else RobustPerformance(
            rp.peak_upper, rp.peak_lower, rp.peak_upper_omega, bool(rp.peak_upper < 1.0)),
        loop_margins=tuple(LoopMarginSummary(
            m.output, m.gain_margin,
            float(20 * np.log10(m.gain_margin)) if np.isfinite(m.gain_margin) and m.gain_margin > 0 else None,
            m.phase_margin, m.phase_margin_frequency, m.disk_margin, list(m.disk_gain_range),
            m.disk_phase_margin) for m in a.margins),
        multivariable_disk_margin=MultivariableDiskMargin(
            mimo["alpha_guaranteed"], mimo["alpha_destabilising"], mimo["mu_upper_peak"], mimo["mu_lower_peak"]),
        input_side=input_side)


def _response_summary(r) -> dict | None:
    if r is None:
        return None
    return {"error_at_s": {f"{h:g}": r.at_horizons[i].tolist() for i, h in enumerate(r.horizons)},
            "final_value_rad": None if r.final_value is None else r.final_value.tolist(),
            "time_within_0p01_rad_s": r.time_within_band_s,
            "peak_abs_error_rad": np.max(np.abs(r.y), axis=0).tolist()}


def _flag_summary(c) -> dict:
    return {"pole": c.pole, "multiplicity": c.multiplicity, "open_loop_pole": c.open_loop_pole,
            "open_loop_source": c.open_loop_source, "distance_1_s": c.distance,
            "relative_distance": c.relative_distance, "time_constant_s": c.time_constant_s,
            "near": c.near, "slow": c.slow, "fraction": dict(c.fraction), "amplitude_rad": dict(c.amplitude),
            "visible_in": list(c.visible_in), "flagged": c.flagged}


def _input_side_summary(ins, group) -> dict:
    s = ins.sensitivity
    out = {
        "sigma_max_Si_peak": s.Si_peak, "sigma_max_Si_peak_frequency_rad_s": s.Si_peak_omega,
        "sigma_max_SoG_peak": s.SoG_peak, "sigma_max_SoG_peak_frequency_rad_s": s.SoG_peak_omega,
        "low_frequency": {"at_rad_s": float(s.omega[0]), "sigma_Si": s.Si_low.tolist(),
                          "sigma_SoG": s.SoG_low.tolist()},
        "dc_sigma_SoG": None if ins.dc_SoG_sigma is None else ins.dc_SoG_sigma.tolist(),
        "closed_loop_stable": ins.stable,
        "fin_bias": None, "current": None,
        "near_cancellations": [_flag_summary(c) for c in ins.near_cancellations],
        "cancellation_candidates": [_flag_summary(c) for c in ins.candidates],
        "slow_tail": ins.slow_tail,
    }
    if ins.fin_bias is not None:
        out["fin_bias"] = dict(fins=list(group.fins), magnitude_deg=FIN_BIAS_DEG, **_response_summary(ins.fin_bias))
        out["current"] = dict(components=list(CURRENT_NAMES), value_m_s=list(CURRENT_M_S),
                              **_response_summary(ins.current))
    return out


def run(study: Study, out_dir: Path, command: str = "auvctl analyze", progress=None) -> Path:
    say = progress or (lambda msg: None)
    out_dir = Path(out_dir)
    lin_path = out_dir / contract.LINEARIZE.manifest
    lin = read_artifact(lin_path, kind=contract.LINEARIZE.kind)
    lr: LinearizeRecord = read_record(lin)
    G = attitude_plant(lr)
    omega = mu_weights.analysis_grid(study.spec["design_mu"])   # design_mu.analysis_frequency [rad/s]

    controllers, design_paths, mu_art = folder_controllers(study, out_dir)
    parents = [lin_path, *design_paths]
    lw = loop_weights(study, G, mu_art, omega, say)
    dw, P, bS, bM = lw.weights, lw.P, lw.bound_S, lw.bound_KS
    mu_path = out_dir / contract.DESIGN_MU.manifest
    summary = {"open_loop": {"poles": lin.summary["poles"], "source": str(lin_path.name)},
               "frequency_grid_rad_s": [float(omega[0]), float(omega[-1]), len(omega)],
               "weights": {"option": dw.option, "source": mu_path.name if mu_art is not None else "spec",
                           "disturbance_weight": dw.dist_level},
               "controllers": {}}
    records = {}
    outputs = list(lr.outputs)
    ny, nu = G.noutputs, G.ninputs
    try:
        group = inside.fin_group(lr.B, lr.states, lr.inputs, FIN_BIAS_GROUP)
    except ModelError as exc:
        raise ModelError(f"{lin_path.with_suffix('.npz')}: {exc}") from exc
    bias = group.weights * np.radians(FIN_BIAS_DEG)
    B_current = current_input_matrix(lr, lin_path.with_suffix(".npz"))
    summary["input_side_settings"] = {
        "fin_bias": {"group": group.name, "fins": list(group.fins), "magnitude_deg": FIN_BIAS_DEG, "rule": group.rule},
        "current": {"components": list(CURRENT_NAMES), "value_m_s": list(CURRENT_M_S), "frame": "body",
                    "onset": "step at t = 0, derivative input zero (as the simulator)",
                    "input_matrix": "rows of the attitude states of linearize's B_full, current columns"},
        "horizons_s": list(inside.DEFAULT_HORIZONS_S),
        "outputs": outputs,
        "attitude_error": "attitude minus reference, the reference held at zero [rad]",
        "thresholds": dict(inside.THRESHOLDS),
        "flag_rule": ("a closed-loop pole is flagged when it lies within near_pole_relative_distance of a plant "
                      "pole (|p_cl - p_ol| / max(|p_cl|, |p_ol|)) or its time constant exceeds "
                      "slow_time_constant_s, AND its share of the step response (modal amplitude "
                      "C A^-1 P_c b over the sum over all modes) reaches visible_fraction for the fin bias or "
                      "the current"),
    }
    for name, K in controllers.items():
        say(f"analysing {name} (order {K.nstates})")
        a = analyse_controller(G, K, omega, bS, bM, P, outputs, bias, B_current, CURRENT_M_S)
        ins = a.input_side
        summary["controllers"][name] = controller_summary(a, ny, nu, _input_side_summary(ins, group)).to_dict()
        rp = a.robust_performance
        fb, cur = ins.fin_bias, ins.current
        records[name] = AnalyzedControllerRecord(
            poles=a.poles, sigma_S=a.sigma_S, sigma_T=a.sigma_T, sigma_KS=a.sigma_KS,
            sigma_Si=ins.sensitivity.sigma_Si, sigma_SoG=ins.sensitivity.sigma_SoG,
            bias_t=None if fb is None else fb.t, bias_y=None if fb is None else fb.y,
            current_t=None if fb is None else cur.t, current_y=None if fb is None else cur.y,
            rp_omega=None if rp is None else rp.omega, rp_upper=None if rp is None else rp.upper,
            rp_lower=None if rp is None else rp.lower)
    arrays = AnalyzeRecord(omega=omega, bound_S=bS, bound_KS=bM, controllers=records).to_npz()
    prov = make_provenance(KIND, command, study, {"design_mu_bounds": {
        "performance_bound": study.spec["design_mu"]["performance_bound"],
        "control_bound": study.spec["design_mu"]["control_bound"],
        "weights": study.spec["design_mu"]["weights"],
        "actuator_aware": study.spec["design_mu"]["actuator_aware"]},
        "omega": [float(omega[0]), float(omega[-1]), len(omega)],
        "input_side": {"fin_bias_group": FIN_BIAS_GROUP, "fin_bias_deg": FIN_BIAS_DEG,
                       "current_m_s": dict(zip(CURRENT_NAMES, CURRENT_M_S)),
                       "horizons_s": list(inside.DEFAULT_HORIZONS_S), "thresholds": dict(inside.THRESHOLDS)}},
        parents=parents)
    path = write_artifact(out_dir / MANIFEST, prov, summary, arrays)
    say(f"wrote {path}")
    return path
