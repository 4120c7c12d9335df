"""Stage ``design lqr``: the classical baseline, LQI state feedback + Kalman estimator (auvctl.design.lqr).

Reads the linear model of ``linearize`` and the fins' angle limits of the vehicle
spec; writes ``design_lqr.yaml`` (Bryson weights with units, poles, verification)
and ``design_lqr.npz``: the gain ``K`` (``Kx``, ``Ki``), the Riccati solution, the
continuous estimator and controller ``Kc_A..Kc_D`` (u = K(s) e, loadable as
``control.ss``), the discrete estimator ``estd_*`` and the sampled controller
``Kd_A, Kd_B, Kd_C, Kd_D`` with its anti-windup gain ``Kd_Kaw`` and ``sample_time``
(what the simulator runs).

The stage is optional: ``auvctl run`` runs it only when the spec has a
``design_lqr`` section.
"""

from __future__ import annotations

import time
from pathlib import Path

import control
import numpy as np

from .. import contract
from ..records import LinearizeRecord, LqrDesignRecord, read_record
from ..artifacts import make_provenance, read_artifact, write_artifact
from ..design.estimator import kalman_continuous, kalman_discrete
from ..design.lqr import (bryson_weights, closed_loop_poles, design_lqi, lqi_controller,
                          lqi_controller_discrete)
from ..errors import DesignError, SpecError, SynthesisError
from ..spec import LQR_STATE_GROUPS, Study
from . import linearize as linearize_stage

__all__ = ["KIND", "MANIFEST", "SECTION", "run", "lqr_keys", "weights_from_spec"]

KIND = contract.DESIGN_LQR.kind
MANIFEST = contract.DESIGN_LQR.manifest
#: the spec section the stage reads; without it the pipeline does not run the stage
SECTION = "design_lqr"

#: spec key of each parameter of the design functions, for error messages
lqr_keys = {
    "max_state": "design_lqr.bryson", "max_input": "design_lqr.bryson.fin_fraction",
    "Q": "design_lqr.bryson", "R": "design_lqr.bryson.fin_fraction", "C": "linearize.outputs",
    "W": "design_lqr.estimator.W_diagonal", "V": "design_lqr.estimator.V_diagonal",
    "dt": "design_lqr.sample_time", "tracking_time": "design_lqr.anti_windup_time",
}
_UNITS = {"attitude": "rad", "velocity": "m/s", "rate": "rad/s"}


def _poles(p):
    return [{"re": float(np.real(z)), "im": float(np.imag(z))} for z in np.asarray(p)]


def weights_from_spec(study: Study, states, outputs, inputs):
    """Bryson maxima (with names and units) of ``[states; integrals of outputs]`` and of the fin inputs.

    Returns ``(max_state, max_input, table)``; ``table`` lists each weighted signal with its
    largest accepted value, unit and weight, for the summary. Errors name the key.
    """
    cfg = study.spec[SECTION]["bryson"]
    group = {s: g for g, names in LQR_STATE_GROUPS.items() for s in names}
    max_state, table = [], []
    for i, s in enumerate(states):
        if s not in group:
            raise SpecError(study.path, f"linearize.states[{i}]", "a state with a design_lqr.bryson tolerance ("
                            + ", ".join(group) + ")", repr(s))
        max_state.append(cfg[group[s]])
        table.append({"signal": s, "max": cfg[group[s]], "unit": _UNITS[group[s]], "key": f"bryson.{group[s]}"})
    if len(cfg["integral"]) != len(outputs):
        raise SpecError(study.path, "design_lqr.bryson.integral", f"{len(outputs)} values (one per output: "
                        + ", ".join(outputs) + ")", f"{len(cfg['integral'])} values")
    for k, y in enumerate(outputs):
        max_state.append(cfg["integral"][k])
        table.append({"signal": f"int({y} error)", "max": cfg["integral"][k], "unit": "rad s",
                      "key": f"bryson.integral[{k}]"})
    limits = {f"delta_{f['name']}": f["max_angle_deg"] for f in study.vehicle["fins"]}
    max_input = []
    for j, u in enumerate(inputs):
        if u not in limits:
            raise SpecError(study.path, f"linearize.inputs[{j}]", "a fin input (design_lqr weights each input "
                            "by its fin's angle limit)", repr(u))
        umax = cfg["fin_fraction"] * np.radians(limits[u])
        max_input.append(umax)
        table.append({"signal": u, "max": float(umax), "unit": "rad", "key": "bryson.fin_fraction x max_angle_deg"})
    for row in table:
        row["weight"] = float(1.0 / row["max"] ** 2)
    return np.array(max_state), np.array(max_input), table


def run(study: Study, out_dir: Path, command: str = "auvctl design lqr", progress=None) -> Path:
    say = progress or (lambda msg: None)
    cfg = study.spec.get(SECTION)
    if cfg is None:
        raise SpecError(study.path, SECTION, "a design_lqr section (the LQI baseline's weights)", "nothing")
    parent = Path(out_dir) / linearize_stage.MANIFEST
    lin = read_artifact(parent, kind=linearize_stage.KIND)
    lr: LinearizeRecord = read_record(lin)
    A, B, C = lr.A, lr.B, lr.C
    n, m = B.shape
    p = C.shape[0]
    states, outputs, inputs = list(lr.states), list(lr.outputs), list(lr.inputs)
    est_cfg = cfg["estimator"]
    for key, values, want in (("design_lqr.estimator.W_diagonal", est_cfg["W_diagonal"], n),
                              ("design_lqr.estimator.V_diagonal", est_cfg["V_diagonal"], p)):
        if len(values) != want:
            raise SpecError(study.path, key, f"{want} values (one per {'state' if want == n else 'output'})",
                            f"{len(values)} values")
    max_state, max_input, table = weights_from_spec(study, states, outputs, inputs)
    dt = cfg["sample_time"]

    say("LQI gain (control.lqr on the plant with output-error integrators, Bryson weights)")
    t0 = time.perf_counter()
    try:
        w = bryson_weights(max_state, max_input, keys=lqr_keys)
        design = design_lqi(A, B, C, w.Q, w.R, keys=lqr_keys)
        W, V = np.diag(est_cfg["W_diagonal"]), np.diag(est_cfg["V_diagonal"])
        say("Kalman estimator (continuous and discrete, as design smc)")
        est = kalman_continuous(A, B, C, W=W, V=V, keys=lqr_keys)
        est_d = kalman_discrete(A, B, C, dt, W=W, V=V, noise=est_cfg["noise_discretisation"], keys=lqr_keys)
        Kc = lqi_controller(design, est.L)
        Kd = lqi_controller_discrete(design, est_d, cfg["anti_windup_time"], keys=lqr_keys)
    except (DesignError, SynthesisError) as exc:
        raise type(exc)(f"{study.path}: design_lqr: {exc}") from exc
    design_time = time.perf_counter() - t0

    # verification: continuous loop with the estimator (and the separation principle), the sampled
    # loop on the ZOH plant, and the internal model (zero DC gain from an input disturbance to y)
    G = control.ss(A, B, C, np.zeros((p, m)))
    loop = closed_loop_poles(G, Kc)
    union = np.concatenate([design.poles, est.poles])
    mismatch = max(float(np.min(np.abs(union - z))) for z in loop)
    Gd = control.ss(est_d.Ad, est_d.Bd, C, np.zeros((p, m)))
    big = np.block([[Gd.A - Gd.B @ Kd.Dk @ C, Gd.B @ Kd.Ck], [-Kd.Bk @ C, Kd.Ak]])
    zpoles = np.linalg.eigvals(big)
    Sd = control.feedback(G, Kc)  # input disturbance -> y
    dc = np.asarray(Sd.dcgain()).reshape(p, m)
    checks = {
        "state_feedback_stable": bool(np.all(design.poles.real < 0)),
        "estimator_stable": bool(np.all(est.poles.real < 0)),
        "discrete_estimator_stable": bool(np.all(np.abs(est_d.poles) < 1)),
        "observer_loop_stable": bool(np.all(loop.real < 0)),
        "sampled_loop_stable": bool(np.all(np.abs(zpoles) < 1)),
        "separation_mismatch": mismatch,
        "input_disturbance_dc_gain_max": float(np.abs(dc).max()),
    }
    failed = [k for k, v in checks.items() if v is False]
    if failed:
        raise SynthesisError(f"{study.path}: the LQI design failed verification: {', '.join(failed)} "
                             f"(loop poles with the estimator {np.sort_complex(loop)})")
    summary = {
        "weights": {"rule": "Bryson: Q_ii = 1 / max_i^2 on [states; integrals of the attitude errors], "
                            "R_jj = 1 / (fin_fraction x angle limit_j)^2",
                    "bryson": cfg["bryson"], "table": table},
        "states": states, "outputs": outputs, "inputs": inputs,
        "n_states": n, "controller_order": int(Kd.n_states),
        "state_feedback_poles": _poles(design.poles),
        "estimator": {"continuous_poles": _poles(est.poles),
                      "discrete_poles_as_continuous": _poles(est_d.poles_continuous),
                      "W_diagonal": est_cfg["W_diagonal"], "V_diagonal": est_cfg["V_diagonal"],
                      "noise_discretisation": est_cfg["noise_discretisation"]},
        "observer_loop_poles": _poles(loop),
        "sampled_loop_spectral_radius": float(np.max(np.abs(zpoles))),
        "gain_norms": {"Kx": float(np.linalg.norm(design.Kx, 2)), "Ki": float(np.linalg.norm(design.Ki, 2))},
        "discretisation": ("continuous LQI gain on the filtered estimate of the discrete Kalman filter (current "
                           "form, ZOH plant); integrators xi[k+1] = xi[k] + dt e[k] (exact for the held error)"),
        "anti_windup": {"kind": "state += Kaw (angle-clipped - computed fin command): estimator rows Bd (the "
                                "estimator predicts with the applied command), integrator rows -(dt / T_t) pinv(Ki) "
                                "(back-calculation)",
                        "tracking_time_s": cfg["anti_windup_time"]},
        "sample_time_s": dt,
        "verification": checks,
        "design_time_s": design_time,
    }
    arrays = LqrDesignRecord(
        K=design.K, Kx=design.Kx, Ki=design.Ki, S=design.S, Q=design.Q, R=design.R, poles=design.poles,
        est_L=est.L, est_P=est.P, est_poles=est.poles, estd_Ad=est_d.Ad, estd_Bd=est_d.Bd, estd_C=est_d.C,
        estd_L=est_d.L, estd_M=est_d.M, estd_poles=est_d.poles, Kc_A=Kc.A, Kc_B=Kc.B, Kc_C=Kc.C, Kc_D=Kc.D,
        Kd_A=Kd.Ak, Kd_B=Kd.Bk, Kd_C=Kd.Ck, Kd_D=Kd.Dk, Kd_Kaw=Kd.Kaw, sample_time=dt, A=A, B=B, C=C,
        states=tuple(states)).to_npz()
    prov = make_provenance(KIND, command, study, {SECTION: cfg, "fin_max_angle_deg": {
        f"delta_{f['name']}": f["max_angle_deg"] for f in study.vehicle["fins"]}}, parents=[parent])
    path = write_artifact(Path(out_dir) / MANIFEST, prov, summary, arrays)
    say(f"wrote {path}")
    return path
