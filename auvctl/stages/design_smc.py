"""Stage ``design smc``: unit vector sliding mode controller + Kalman estimator (method.md 3).

Reads the linear model of ``linearize``; writes ``design_smc.yaml`` (summary,
provenance) and ``design_smc.npz`` (every matrix of the design, the discrete
estimator, and the stacked law gain ``G`` the simulator calls).

With ``design_smc.integral_action.enabled`` the surface and the law are designed on
the plant with one integrator of ``r - y_m`` per measured output
(:func:`auvctl.design.smc_integral.design_smc_integral`); every law array is then
in the augmented coordinates ``[x_I; x]`` and ``law_n_integrators`` says how many
leading columns are integrators. The verification covers the augmented loop: the
linear part ``eig(A_a + B_a L_a)``, the observer loop of plant, estimator and
integrators, and the sampled small-signal loop the simulator runs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import contract
from ..records import LinearizeRecord, SmcDesignRecord, read_record
from ..artifacts import make_provenance, read_artifact, write_artifact
from ..design.estimator import kalman_continuous, kalman_discrete, match_poles, separation_check
from ..design.smc import MatchedUncertainty, design_smc, reaching_analysis
from ..design.smc_integral import augmented_observer_loop, design_smc_integral, sampled_observer_loop
from ..errors import DesignError, SpecError, SynthesisError
from ..spec import Study
from . import linearize as linearize_stage

__all__ = ["KIND", "MANIFEST", "run", "smc_keys"]

KIND = contract.DESIGN_SMC.kind
MANIFEST = contract.DESIGN_SMC.manifest

#: spec key of each design_smc() parameter, for error messages
smc_keys = {
    "Q": "design_smc.Q_diagonal", "rho": "design_smc.rho", "delta": "design_smc.delta",
    "Phi": "design_smc.phi_lambda", "phi_lambda": "design_smc.phi_lambda",
    "poles": "design_smc.sliding_poles", "allocation": "design_smc.allocation_matrix",
    "tol": "design_smc.rank_tolerance", "names": "design_smc.virtual_input_names",
    "W": "design_smc.estimator.W_diagonal", "V": "design_smc.estimator.V_diagonal",
    "k_u": "design_smc.uncertainty.k_u", "alpha": "design_smc.uncertainty.alpha",
    "beta": "design_smc.uncertainty.beta",
    "Q_integral": "design_smc.integral_action.Q_diagonal", "integral": "design_smc.integral_action",
}


def _check_length(study, key, values, n, what):
    if values is not None and len(values) != n:
        raise SpecError(study.path, key, f"{n} values ({what})", f"{len(values)} values")


def _poles(p):
    return [{"re": float(np.real(z)), "im": float(np.imag(z))} for z in np.asarray(p)]


def _integral_summary(cfg, design, states, outputs) -> dict:
    ni = design.n_integrators
    out = {"enabled": bool(ni), "n_integrators": int(ni)}
    if ni:
        out.update({
            "integrated_outputs": outputs,
            "Q_diagonal": [float(q) for q in cfg["Q_diagonal"]],
            "augmented_states": [f"int_{o}" for o in outputs] + states,
            "integrator": "x_I' = r - y_m (measured error); law on [x_I; x_hat - x_ref]",
            "discretisation": "forward Euler at the sample time",
            "anti_windup": "conditional integration: x_I holds on every sample where a fin command "
                           "is at its angle limit; outside the boundary layer it integrates at the rate "
                           "min(1, delta/||M e||)",
            "integral_poles_rule": "q_I = q omega_I^2 puts the integral poles near -omega_I",
        })
    return out


def run(study: Study, out_dir: Path, command: str = "auvctl design smc", progress=None) -> Path:
    say = progress or (lambda msg: None)
    cfg = study.spec["design_smc"]
    parent = Path(out_dir) / linearize_stage.MANIFEST
    lin = read_artifact(parent, kind=linearize_stage.KIND)
    lr: LinearizeRecord = read_record(lin)
    A, B, C = lr.A, lr.B, lr.C
    n, m = B.shape
    p = C.shape[0]
    states = list(lr.states)
    _check_length(study, "design_smc.Q_diagonal", cfg["Q_diagonal"], n, "one per state: " + " ".join(states))
    _check_length(study, "design_smc.estimator.W_diagonal", cfg["estimator"]["W_diagonal"], n,
                  "one per state")
    _check_length(study, "design_smc.estimator.V_diagonal", cfg["estimator"]["V_diagonal"], p,
                  "one per measured output")
    integral = cfg["integral_action"]
    if integral["enabled"]:
        _check_length(study, "design_smc.integral_action.Q_diagonal", integral["Q_diagonal"], p,
                      "one integrator per measured output")
    if cfg["allocation"] == "matrix":
        if cfg["allocation_matrix"] is None:
            raise SpecError(study.path, "design_smc.allocation_matrix",
                            "a fins x virtual-inputs matrix (allocation: matrix)", "nothing")
        allocation = np.array(cfg["allocation_matrix"])
        if allocation.shape[0] != m:
            raise SpecError(study.path, "design_smc.allocation_matrix", f"{m} rows (one per fin)",
                            f"{allocation.shape[0]} rows")
    else:
        allocation = "svd" if cfg["allocation"] == "svd" else None

    say("sliding surface and unit vector law")
    import time
    t0 = time.perf_counter()
    try:
        common = dict(allocation=allocation, input_names=cfg["virtual_input_names"], surface=cfg["surface"],
                      poles=cfg["sliding_poles"], phi_lambda=cfg["phi_lambda"], rho=cfg["rho"],
                      delta=cfg["delta"], feedforward=cfg["feedforward"], tol=cfg["rank_tolerance"],
                      keys=smc_keys)
        if integral["enabled"]:
            design = design_smc_integral(A, B, C, Q_integral=integral["Q_diagonal"],
                                         Q=np.diag(cfg["Q_diagonal"]), **common)
        else:
            design = design_smc(A, B, Q=np.diag(cfg["Q_diagonal"]), **common)
        unc = MatchedUncertainty(**cfg["uncertainty"])
        reach = reaching_analysis(design, unc, keys=smc_keys)
        W = np.diag(cfg["estimator"]["W_diagonal"])
        V = np.diag(cfg["estimator"]["V_diagonal"])
        say("Kalman estimator (continuous and discrete)")
        est = kalman_continuous(A, B, C, W=W, V=V, keys=smc_keys)
        dt = cfg["sample_time"]
        est_d = kalman_discrete(A, B, C, dt, W=W, V=V, noise=cfg["estimator"]["noise_discretisation"],
                                keys=smc_keys)
    except DesignError as exc:
        raise DesignError(f"{study.path}: {exc}") from exc

    design_time = time.perf_counter() - t0
    # verify: the linear part, the estimators and the observer-based loop are stable; with
    # integral action the linear part is the augmented loop eig(A_a + B_a L_a) and the
    # observer loop holds plant, estimator and integrators (x_I' = -y, the measured output)
    ni = design.n_integrators
    K_aug = design.law.linear_gain()
    K_fins, K_int = K_aug[:, ni:], K_aug[:, :ni]
    if ni:
        big = augmented_observer_loop(A, B, C, K_fins, K_int, est.L)
        sep = match_poles(np.linalg.eigvals(big), design.closed_loop_poles, est.poles)
    else:
        sep = separation_check(A, B, K_fins, C, est.L)
    # the sampled loop the simulator runs, with the small-signal gain of the law inside the
    # boundary layer (L + rho/delta N), the discrete estimator and the Euler integrators
    K_small = design.T_alloc @ (design.L + (design.rho / design.delta) * design.N) if design.delta > 0 \
        else K_aug
    sampled = np.linalg.eigvals(sampled_observer_loop(est_d.Ad, est_d.Bd, C, est_d.M, K_small[:, ni:],
                                                      K_small[:, :ni], dt))
    checks = {
        "linear_part_stable": bool(np.all(np.real(design.closed_loop_poles) < 0)),
        "estimator_stable": bool(np.all(np.real(est.poles) < 0)),
        "discrete_estimator_stable": bool(np.all(np.abs(est_d.poles) < 1)),
        "observer_loop_stable": bool(np.all(np.real(sep.observer_loop_poles) < 0)),
        "separation_mismatch": float(sep.max_mismatch),
        "sampled_small_signal_loop_stable": bool(np.all(np.abs(sampled) < 1)),
    }
    failed = [k for k, v in checks.items() if v is False]
    if failed:
        raise SynthesisError(f"{study.path}: the sliding mode design failed verification: "
                             f"{', '.join(failed)} (closed-loop poles {design.closed_loop_poles})")

    summary = {
        **design.summary(),
        "states": states,
        "integral_action": _integral_summary(integral, design, states, list(lr.outputs)),
        "reaching": {
            "uncertainty": cfg["uncertainty"],
            "rho_bound": {"slope_c": reach.c, "offset_d": reach.d,
                          "definition": "rho_required(e) <= c ||e|| + d"},
            "region_radius": reach.ball_radius,
            "region_definition": "sliding (reaching condition) guaranteed for ||e|| < (rho - d) / c",
            "boundary_layer_s_bound": reach.s_bound(0.0),
        },
        "estimator": {
            "continuous_poles": _poles(est.poles),
            "discrete_poles_as_continuous": _poles(est_d.poles_continuous),
            "sample_time_s": dt,
            "noise_discretisation": cfg["estimator"]["noise_discretisation"],
        },
        "observer_loop_poles": _poles(sep.observer_loop_poles),
        "sampled_loop_max_abs_eigenvalue": float(np.max(np.abs(sampled))),
        "verification": checks,
        "design_time_s": design_time,
    }
    record = SmcDesignRecord(
        T_alloc=design.T_alloc, B_v=design.B_v, Tr=design.Tr, B2=design.B2, S=design.S, S_regular=design.S_regular,
        K_surface=design.K_surface, L=design.L, M=design.M, N=design.N, P2=design.P2, Phi=design.Phi,
        sliding_poles=design.sliding_poles, closed_loop_poles=design.closed_loop_poles, F_ff=design.F_ff,
        singular_values_B=design.singular_values_B, rho=design.rho, delta=design.delta,
        n_integrators=design.n_integrators, Q=design.Q,
        law_G=design.law.G, law_rho=design.rho, law_delta=design.delta,
        # the feed-forward acts on x_ref of the plant states (its integrator columns are zero)
        law_F=design.law.F_fins[:, ni:] if design.law.F_fins is not None else np.zeros((m, n)),
        law_n_integrators=ni, K_fins=K_fins, K_integral=K_int,
        est_L=est.L, est_P=est.P, est_poles=est.poles,
        estd_Ad=est_d.Ad, estd_Bd=est_d.Bd, estd_C=est_d.C, estd_L=est_d.L, estd_M=est_d.M, estd_dt=dt,
        estd_poles=est_d.poles, A=A, B=B, C=C, states=tuple(states))
    arrays = record.to_npz()
    prov = make_provenance(KIND, command, study, {"design_smc": cfg}, parents=[parent])
    path = write_artifact(Path(out_dir) / MANIFEST, prov, summary, arrays)
    say(f"wrote {path}")
    return path
