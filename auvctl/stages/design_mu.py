"""Stage ``design mu``: weights, generalized plant, D-K iteration (method.md 4).

Reads the linear model of ``linearize``; writes ``design_mu.yaml`` (iteration
table, final mu upper and lower bounds, controller order, verification) and
``design_mu.npz`` (the controller K_A, K_B, K_C, K_D, loadable as
``control.ss``; mu bounds over frequency; D-scale samples and fits).

The plant's imaginary-axis poles (the yaw integrator) violate the H-infinity
assumptions; they are moved to ``-integrator_shift`` for synthesis only. The
verification (stability, mu bounds) is done on the true plant.

Controller order reduction (``design_mu.reduction``, on by default; skipped when
the fixed ``reduce_order`` is set): the smallest balanced reduction whose loop on
the true plant is stable and keeps the mu upper-bound peak within
``mu_tolerance`` of the full controller's (:func:`auvctl.design.reduction.reduce_controller`).
``K_A``..``K_D`` hold the controller every later stage uses (the reduced one),
``K_full_A``..``K_full_D`` the full-order one; ``summary.reduction`` states both
orders and both mu peaks. The anti-windup the simulator runs
(``design_mu.anti_windup``, :mod:`auvctl.design.anti_windup`) is designed here for
that controller at ``sample_time`` and stored as the arrays
:data:`auvctl.design.anti_windup.ARTIFACT_KEYS` (``summary.anti_windup``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import control
import numpy as np

from .. import contract
from ..records import DFitRecord, LinearizeRecord, MuDesignRecord, read_record
from ..analysis.blocks import MuError
from ..analysis.controller_analysis import attitude_plant
from ..analysis.mu import mu_frequency_response
from ..artifacts import make_provenance, read_artifact, write_artifact
from ..design.anti_windup import design_anti_windup
from ..design.dk_iteration import dk_iteration
from ..design.reduction import reduce_controller
from ..errors import DesignError, SpecError, SynthesisError
from ..freqresp import magnitude
from ..spec import Study
from . import linearize as linearize_stage
from . import mu_weights
from .mu_weights import analysis_grid, bounds_from_spec, generalized_plant  # noqa: F401  (the stage's API)

__all__ = ["KIND", "MANIFEST", "run", "bounds_from_spec", "plant_from_artifact", "generalized_plant", "analysis_grid",
           "verification_range"]

KIND = contract.DESIGN_MU.kind
MANIFEST = contract.DESIGN_MU.manifest


def verification_range(cfg) -> tuple[float, float]:
    """[rad/s] spanned by design mu's final mu checks: the design grid and the analyze grid."""
    f, a = cfg["frequency"], cfg["analysis_frequency"]
    return min(f["min"], a["min"]), max(f["max"], a["max"])


def plant_from_artifact(lin) -> control.StateSpace:
    """The attitude model G of a ``linearize`` artifact (or its :class:`LinearizeRecord`), named signals
    (:func:`auvctl.analysis.controller_analysis.attitude_plant`)."""
    return attitude_plant(lin if isinstance(lin, LinearizeRecord) else read_record(lin))


@dataclass(frozen=True)
class _Bounds:
    omega: np.ndarray  # rad/s
    S: np.ndarray  # |bound of S_o|, rad/rad
    M: np.ndarray  # |bound of K S_o|, rad/rad


def _bound_arrays(dw, omega) -> _Bounds:
    """The bounds the design used, over the verification grid (magnitudes, rad/rad)."""
    return _Bounds(omega, magnitude(dw.bound_S.bound(), omega), magnitude(dw.bound_M.bound(), omega))


def run(study: Study, out_dir: Path, command: str = "auvctl design mu", progress=None) -> Path:
    say = progress or (lambda msg: None)
    cfg = study.spec["design_mu"]
    parent = Path(out_dir) / linearize_stage.MANIFEST
    lin = read_artifact(parent, kind=linearize_stage.KIND)
    G = plant_from_artifact(lin)
    f = cfg["frequency"]
    if f["max"] <= f["min"]:
        raise SpecError(study.path, "design_mu.frequency.max", f"> design_mu.frequency.min = {f['min']}", f["max"])
    omega = np.logspace(np.log10(f["min"]), np.log10(f["max"]), f["points"])
    # the final checks (reduction and the true-plant mu) cover at least the analysis grid: a reduced
    # controller's mu peak can sit outside the design grid (measured: 3.24 at high frequency vs 2.60 on it)
    lo, hi = verification_range(cfg)
    wf = np.logspace(np.log10(lo), np.log10(hi), cfg["verification_points"])
    dw = mu_weights.design_weights(study, G, progress=say)
    P_syn = generalized_plant(G, dw.bound_S, dw.bound_M, cfg["integrator_shift"], dw.dist_level)
    P_true = generalized_plant(G, dw.bound_S, dw.bound_M, None, dw.dist_level)
    say(f"generalized plant: {P_syn.system.nstates} states, blocks {P_syn.blocks.tolist()} "
        f"(uncertainty {P_syn.blocks[0].tolist()}, performance {P_syn.blocks[-1].tolist()})")

    def report(rec):
        say(f"D-K iteration {rec.iteration}: gamma = {rec.gamma:.4g}, mu upper bound peak = "
            f"{rec.mu_upper_peak:.4g} at {rec.mu_upper_peak_frequency:.3g} rad/s, D orders {rec.d_orders}, "
            f"controller order {rec.controller_order} ({rec.elapsed_s:.1f} s)")

    steps = {"fit": "D fits done (largest relative fit error {:.3g})", "K": "K step done (gamma {:.4g})",
             "D": "D step done (mu upper bound peak {:.4g})"}

    def step(ev):
        which = (f", line search candidate {ev.candidate + 1} (D extrapolated, exponent {ev.extrapolation:g})"
                 if ev.candidate else "")
        say(f"D-K iteration {ev.iteration}{which}: {steps[ev.step].format(ev.value)} ({ev.elapsed_s:.1f} s)")

    t0 = time.perf_counter()
    try:
        res = dk_iteration(P_syn, omega=omega, max_iter=cfg["max_iterations"], d_order=cfg["d_order"],
                           d_max_order=cfg["d_max_order"], tol=cfg["tolerance"], patience=cfg["patience"],
                           reduce_order=cfg["reduce_order"], final_omega=wf, progress=report,
                           step_progress=step)
    except (DesignError, MuError) as exc:
        raise DesignError(f"{study.path}: design_mu: {exc}") from exc
    K_dk = res.controller
    red_cfg = cfg["reduction"]
    red = None
    if cfg["reduce_order"] is None and red_cfg["enabled"]:
        say(f"order reduction ({red_cfg['method']}): smallest order within {red_cfg['mu_tolerance']:.3g} "
            f"of the full controller's mu upper bound")
        try:
            red = reduce_controller(P_true, K_dk, res.blocks, wf, G=G, tolerance=red_cfg["mu_tolerance"],
                                    method=red_cfg["method"], keep_below=red_cfg["keep_below"])
        except (DesignError, MuError) as exc:
            raise DesignError(f"{study.path}: design_mu.reduction: {exc}") from exc
        say(f"order reduction: {red.reason}; order {red.order} of {red.full_order}")
        K = control.ss(red.controller.A, red.controller.B, red.controller.C, red.controller.D,
                       inputs=list(P_syn.controller_inputs), outputs=list(P_syn.controller_outputs), name="K_mu")
    else:
        K = K_dk
    # verification on the true plant (integrator not shifted): stability and mu bounds
    N = P_true.closed_loop(K)
    max_re = float(np.max(np.real(np.linalg.eigvals(N.A)))) if N.nstates else -np.inf
    cl_true = control.feedback(G * K, np.eye(G.noutputs))
    cl_max_re = float(np.max(np.real(cl_true.poles())))
    if not cl_max_re < 0:
        raise SynthesisError(f"{study.path}: the mu controller does not stabilise the true plant "
                             f"(closed-loop max Re(pole) = {cl_max_re:.3g})")
    mu_true = mu_frequency_response(control.ss(N.A, N.B, N.C, N.D), wf, res.blocks, refine=True)
    try:
        aw = design_anti_windup(cfg["anti_windup"], K, G, cfg["sample_time"], cfg["anti_windup_weight"],
                                cfg["anti_windup_limits"])
    except DesignError as exc:
        raise DesignError(f"{study.path}: design_mu.anti_windup: {exc}") from exc
    synth_time = time.perf_counter() - t0
    say(f"final: mu upper bound peak {mu_true.peak_upper:.4g}, lower bound peak {mu_true.peak_lower:.4g} "
        f"(true plant), controller order {K.nstates}, {synth_time:.1f} s")

    summary = {
        "weights": dw.summary(cfg),
        "blocks": {"structure": res.blocks.tolist(), "names": ["uncertainty (additive, on M_o)",
                                                               "performance (on S_o)" if dw.dist_level is None
                                                               else "performance (on S_o and S_o G W_dist)"]},
        "iterations": [{"iteration": r.iteration, "gamma": r.gamma, "mu_upper_bound_peak": r.mu_upper_peak,
                        "peak_frequency_rad_s": r.mu_upper_peak_frequency, "d_orders": list(r.d_orders),
                        "controller_order": r.controller_order, "elapsed_s": r.elapsed_s}
                       for r in res.iterations],
        "best_iteration": res.best_iteration,
        "stop_reason": res.stop_reason,
        "controller_order": int(K.nstates),
        "full_order": res.full_order,
        "reduced": bool(res.reduced or (red is not None and red.reduced)),
        "reduction": (red.summary() if red is not None else
                      {"method": "balanced truncation to reduce_order" if cfg["reduce_order"] else None,
                       "reduced": bool(res.reduced), "order": int(K.nstates), "full_order": res.full_order,
                       "reason": ("design_mu.reduce_order is set" if cfg["reduce_order"]
                                  else "design_mu.reduction.enabled is false")}),
        "anti_windup": aw.summary(),
        "synthesis_time_s": synth_time,
        "mu_synthesis_plant": {"mu_upper_bound_peak": res.mu_upper_peak,
                               "mu_lower_bound_peak": res.mu_lower_peak,
                               "peak_frequency_rad_s": res.mu_upper_peak_frequency},
        "mu_true_plant": {"mu_upper_bound_peak": mu_true.peak_upper, "mu_lower_bound_peak": mu_true.peak_lower,
                          "peak_frequency_rad_s": mu_true.peak_upper_omega,
                          "gap_at_peak": float((mu_true.peak_upper - mu_true.peak_lower) / mu_true.peak_upper)},
        "robust_performance_achieved": bool(mu_true.peak_upper < 1.0),
        "fin_demand": mu_weights.delivered_fin_demand(study, G, K),
        "verification": {"closed_loop_max_real_pole": cl_max_re, "closed_loop_stable": True,
                         "generalized_loop_stable": bool(max_re < 0),
                         "generalized_loop_max_real_pole": max_re},
        "sample_time_s": cfg["sample_time"],
    }
    bounds = _bound_arrays(dw, wf)
    arrays = MuDesignRecord(
        K_A=K.A, K_B=K.B, K_C=K.C, K_D=K.D, sample_time=cfg["sample_time"],
        K_full_A=K_dk.A, K_full_B=K_dk.B, K_full_C=K_dk.C, K_full_D=K_dk.D,
        aw_scheme=aw.scheme, aw_limits=aw.limits, aw_Ak=aw.Ak, aw_Bk=aw.Bk, aw_Ck=aw.Ck, aw_Dk=aw.Dk, aw_L=aw.L,
        aw_K=aw.K_aw,
        K_inputs=tuple(P_syn.controller_inputs), K_outputs=tuple(P_syn.controller_outputs),
        mu_omega=mu_true.omega, mu_upper=mu_true.upper, mu_lower=mu_true.lower,
        mu_synthesis_omega=res.omega, mu_synthesis_upper=res.mu_upper, mu_synthesis_lower=res.mu_lower,
        iteration_mu_upper_peak=np.array([r.mu_upper_peak for r in res.iterations]),
        iteration_gamma=np.array([r.gamma for r in res.iterations]),
        bound_omega=bounds.omega, bound_S=bounds.S, bound_M=bounds.M,
        d_fits=tuple(DFitRecord(omega=d.omega, samples=d.d_samples, fitted=d.d_fitted, orders=np.array(d.orders),
                                errors=np.array(d.errors)) for d in res.d_fits)).to_npz()
    prov = make_provenance(KIND, command, study, {"design_mu": cfg}, parents=[parent])
    path = write_artifact(Path(out_dir) / MANIFEST, prov, summary, arrays)
    say(f"wrote {path}")
    return path
