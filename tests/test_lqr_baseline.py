"""The classical baseline: LQI state feedback + Kalman estimator (auvctl.design.lqr, stage design lqr)."""

import dataclasses

import control
import numpy as np
import pytest
import scipy.linalg
import yaml
from click.testing import CliRunner

from auvctl import pipeline
from auvctl.cli import main
from auvctl.design.estimator import kalman_continuous, kalman_discrete
from auvctl.design.lqr import (bryson_weights, design_lqi, lqi_augment, lqi_controller, lqi_controller_discrete)
from auvctl.errors import DesignError, SimulationError, SpecError
from auvctl.simulation.controllers import LtiController
from auvctl.simulation.runner import SimulationSettings, simulate
from auvctl.simulation.scenario import Scenario, reference
from auvctl.spec import builtin_spec_path, load_study
from auvctl.stages.simulate import load_controllers


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("lqr")
    for name in ("study", "nps_auv2"):
        (d / f"{name}.yaml").write_text(builtin_spec_path(name).read_text())
    out = str(d / "out")
    res = CliRunner().invoke(main, ["linearize", str(d / "study.yaml"), "-o", out])
    assert res.exit_code == 0, res.output
    res = CliRunner().invoke(main, ["design", "lqr", str(d / "study.yaml"), "-o", out])
    assert res.exit_code == 0, res.output
    return d


@pytest.fixture(scope="module")
def arrays(run_dir):
    with np.load(run_dir / "out" / "design_lqr.npz") as z:
        return {k: z[k] for k in z.files}


def _plant(z):
    A, B, C = z["A"], z["B"], z["C"]
    return A, B, C, control.ss(A, B, C, np.zeros((C.shape[0], B.shape[1])))


def _match(a, b):
    """Largest distance between two pole sets matched as multisets (greedy nearest)."""
    rest, worst = list(b), 0.0
    for p in sorted(a, key=lambda c: (c.real, c.imag)):
        d = np.abs(np.asarray(rest) - p)
        worst = max(worst, float(d.min()))
        rest.pop(int(np.argmin(d)))
    return worst


def test_stage_writes_bryson_weights_and_verifies(run_dir, arrays):
    doc = yaml.safe_load((run_dir / "out" / "design_lqr.yaml").read_text())
    s = doc["summary"]
    assert doc["provenance"]["kind"] == "lqr_design"
    assert doc["provenance"]["parents"][0]["kind"] == "linear_model"
    assert all(v is True for k, v in s["verification"].items() if isinstance(v, bool))
    assert s["controller_order"] == 9 + 3  # estimator states + one integrator per attitude error
    # Bryson's rule with the study's numbers: 1 / 0.02^2 on the angles, 1 / 1^2 on u v w,
    # 1 / 0.1^2 on p q r, 1 / [0.05, 0.5, 0.5]^2 on the integrals, 1 / (0.5 x 25 deg)^2 per fin
    q = [1 / 0.02 ** 2] * 3 + [1.0] * 3 + [1 / 0.1 ** 2] * 3 + [1 / 0.05 ** 2, 1 / 0.5 ** 2, 1 / 0.5 ** 2]
    assert np.allclose(np.diag(arrays["Q"]), q)
    assert np.allclose(np.diag(arrays["R"]), 1.0 / np.radians(12.5) ** 2)
    assert np.count_nonzero(arrays["Q"] - np.diag(np.diag(arrays["Q"]))) == 0
    # the same estimator as the SMC: W/V = 100/0.1 on the measured angles gives three poles
    # at -sqrt(1000) (scalar Kalman-Bucy closed form for y = x, x' = w)
    est = sorted(p["re"] for p in s["estimator"]["continuous_poles"])
    assert est[:3] == pytest.approx([-np.sqrt(1000.0)] * 3, rel=2e-3)


def test_gain_equals_scipy_riccati_solution(arrays):
    # independent reference: scipy's solve_continuous_are (Hamiltonian/Schur method), K = R^-1 Ba' X
    A, B, C, _ = _plant(arrays)
    Aa, Ba = lqi_augment(A, B, C)
    X = scipy.linalg.solve_continuous_are(Aa, Ba, arrays["Q"], arrays["R"])
    K_ref = np.linalg.solve(arrays["R"], Ba.T @ X)
    assert np.allclose(arrays["K"], K_ref, rtol=1e-6, atol=1e-8 * np.abs(K_ref).max())
    assert np.allclose(arrays["S"], X, rtol=1e-6, atol=1e-8 * np.abs(X).max())
    assert np.allclose(arrays["K"], np.hstack([arrays["Kx"], arrays["Ki"]]))


def test_poles_state_feedback_and_separation(arrays):
    A, B, C, G = _plant(arrays)
    Aa, Ba = lqi_augment(A, B, C)
    # the state-feedback part: the poles the artifact records are eig(Aa - Ba K)
    assert _match(np.linalg.eigvals(Aa - Ba @ arrays["K"]), arrays["poles"]) < 1e-9
    assert np.all(arrays["poles"].real < 0)
    # separation principle: plant + K(s) on e has exactly eig(Aa - Ba K) and eig(A - L C)
    Kc = control.ss(arrays["Kc_A"], arrays["Kc_B"], arrays["Kc_C"], arrays["Kc_D"])
    loop = control.feedback(G * Kc, np.eye(3)).poles()
    union = np.concatenate([arrays["poles"], np.linalg.eigvals(A - arrays["est_L"] @ C)])
    assert len(loop) == len(union) == 9 + 12
    # the triple integrator pole (-0.04) is defective: rounding moves it by ~eps^(1/3) ~ 1e-5
    assert _match(loop, union) < 1e-4
    # ... and a wrong estimator gain moves them (the check can fail)
    Kbad = lqi_controller(design_lqi(A, B, C, arrays["Q"], arrays["R"]), 0.5 * arrays["est_L"])
    assert _match(control.feedback(G * Kbad, np.eye(3)).poles(), union) > 1e-2


def test_discrete_formulas_equal_the_estimator_steps(arrays):
    # independent implementation: the current-form Kalman steps of DiscreteKalmanEstimator, the gain
    # on the filtered estimate and the integrator xi += dt e, step by step, against Ak..Dk
    A, B, C, _ = _plant(arrays)
    design = design_lqi(A, B, C, arrays["Q"], arrays["R"])
    est_d = kalman_discrete(A, B, C, 0.01, W=np.diag([100.0] * 3 + [10.0] * 6), V=0.1 * np.eye(3))
    K = lqi_controller_discrete(design, est_d)
    rng = np.random.default_rng(3)
    z, xp, xi = np.zeros(12), np.zeros(9), np.zeros(3)
    for _ in range(50):
        e = rng.normal(size=3) * 0.01
        xf = est_d.correct(xp, -e)  # the measurement of the error state is -e
        u = -design.Kx @ xf - design.Ki @ xi
        xp, xi = est_d.predict(xf, u), xi + 0.01 * e
        u_k = K.Ck @ z + K.Dk @ e
        z = K.Ak @ z + K.Bk @ e
        assert np.allclose(u_k, u, atol=1e-12)
        assert np.allclose(z, np.concatenate([xp, xi]), atol=1e-12)
    # the stage's sampled controller is this one
    assert np.allclose(arrays["Kd_A"], K.Ak) and np.allclose(arrays["Kd_D"], K.Dk)


def _scenario(duration=25.0, refs=None):
    refs = refs or {"psi": {"kind": "ramp", "start": 5.0, "rate": 0.1, "amplitude": 0.1},
                    "theta": {"kind": "ramp", "start": 10.0, "rate": 0.1, "amplitude": 0.1},
                    "phi": {"kind": "ramp", "start": 15.0, "rate": 0.1, "amplitude": 0.1}}
    return Scenario(name="A", duration=duration, references=refs)


def test_sampled_controller_reproduces_the_continuous_loop(run_dir, arrays, nps):
    """Case A on the linear plant: compiled loop with the sampled controller vs python-control's continuous loop."""
    from auvctl.artifacts import read_artifact
    lin = read_artifact(run_dir / "out" / "linearize.yaml").arrays
    A, B, C, G = _plant(arrays)
    sc = _scenario()
    Kc = control.ss(arrays["Kc_A"], arrays["Kc_B"], arrays["Kc_C"], arrays["Kc_D"])
    T = control.feedback(G * Kc, np.eye(3))
    settings = SimulationSettings(substeps=2, actuator_time_constant=0.0, plant="linear", fin_limits=False)
    design = design_lqi(A, B, C, arrays["Q"], arrays["R"])
    err = {}
    for dt in (0.01, 0.005):
        est_d = kalman_discrete(A, B, C, dt, W=np.diag([100.0] * 3 + [10.0] * 6), V=0.1 * np.eye(3))
        K = lqi_controller_discrete(design, est_d, 10.0)
        ctrl = LtiController(K.Ak, K.Bk, K.Ck, K.Dk, dt=dt, name="lqr", L=K.Kaw)
        res = simulate(nps, lin["x_trim"], lin["u_trim"], ctrl, sc, settings, linear=(A, B))
        r, _ = reference(sc, res.t)
        y_c = np.asarray(control.forced_response(T, res.t, r.T).outputs)
        y_d = (res.x[:, 3:6] - lin["x_trim"][3:6]).T
        err[dt] = float(np.abs(y_d - y_c).max())
    # measured 3.4e-4 rad at 10 ms (0.34 % of the 0.1 rad amplitude): the sampling only
    assert err[0.01] < 1e-3
    # ... and it is the sampling: halving dt about halves the difference (first order in dt)
    assert 0.3 < err[0.005] / err[0.01] < 0.7


def test_constant_fin_bias_is_rejected(arrays):
    # internal model principle: with an integrator on every attitude error, the DC gain from a
    # constant input disturbance to the attitude is zero (closed form: S_o(0) G(0) = 0)
    A, B, C, G = _plant(arrays)
    Kc = control.ss(arrays["Kc_A"], arrays["Kc_B"], arrays["Kc_C"], arrays["Kc_D"])
    dc = np.asarray(control.feedback(G, Kc).dcgain())
    assert np.abs(dc).max() < 1e-9
    bias = np.zeros(8)
    bias[[4, 5]] = np.radians(1.0)  # the stern rudder pair, 1 deg each
    y = np.asarray(control.forced_response(control.feedback(G, Kc), np.linspace(0, 600, 3001),
                                           np.tile(bias[:, None], 3001)).outputs)
    assert np.abs(y[:, -1]).max() < 1e-6 < np.abs(y).max()
    # without the integrators (state feedback on the estimate only) the bias stays: DC gain nonzero
    n = A.shape[0]
    K0 = control.ss(arrays["Kc_A"][:n, :n], arrays["Kc_B"][:n], arrays["Kc_C"][:, :n], arrays["Kc_D"])
    assert np.all(control.feedback(G, K0).poles().real < 0)
    assert np.abs(np.asarray(control.feedback(G, K0).dcgain())).max() > 1e-3


def test_anti_windup_term_in_the_loop(run_dir, arrays, nps):
    """x_c+ = Ak x_c + Bk e + L (u_applied - u) with L = Kaw, recomputed from the recorded signals of a clipped run."""
    from auvctl.artifacts import read_artifact
    lin = read_artifact(run_dir / "out" / "linearize.yaml").arrays
    (ctrl,), _ = load_controllers(run_dir / "out", ["lqr"])
    assert ctrl.L is not None and ctrl.L.shape == (12, 8)
    sc = _scenario(6.0, {"psi": {"kind": "step", "time": 1.0, "value": 0.5}})
    settings = SimulationSettings(substeps=2, plant="linear", fin_limits=True)
    res = simulate(nps, lin["x_trim"], lin["u_trim"], ctrl, sc, settings, linear=(arrays["A"], arrays["B"]))
    fin_trim = lin["u_trim"][:8]
    e = res.references[:-1] - lin["x_trim"][3:6] - res.measurements
    u = res.controller_state[:-1] @ ctrl.Ck.T + e @ ctrl.Dk.T
    applied = res.commands - fin_trim
    clipped = np.abs(applied - u).max(axis=1) > 1e-9
    assert clipped.sum() > 5  # the step drives fins to their angle limit
    nxt = res.controller_state[:-1] @ ctrl.Ak.T + e @ ctrl.Bk.T + (applied - u) @ ctrl.L.T
    assert np.allclose(res.controller_state[1:], nxt, atol=1e-10)
    # without Kaw the loop is the plain LTI controller, as before
    plain = simulate(nps, lin["x_trim"], lin["u_trim"], dataclasses.replace(ctrl, L=None), sc, settings,
                     linear=(arrays["A"], arrays["B"]))
    e0 = plain.references[:-1] - lin["x_trim"][3:6] - plain.measurements
    assert np.allclose(plain.controller_state[1:], plain.controller_state[:-1] @ ctrl.Ak.T + e0 @ ctrl.Bk.T,
                       atol=1e-10)
    with pytest.raises(SimulationError, match="anti-windup gain"):
        simulate(nps, lin["x_trim"], lin["u_trim"], dataclasses.replace(ctrl, L=np.zeros((3, 8))), sc, settings,
                 linear=(arrays["A"], arrays["B"]))


def _edit(run_dir, fn, name="bad.yaml"):
    data = yaml.safe_load((run_dir / "study.yaml").read_text())
    fn(data)
    bad = run_dir / name
    bad.write_text(yaml.safe_dump(data))
    return bad


@pytest.mark.parametrize("edit, key", [
    (lambda d: d["design_lqr"]["bryson"].__setitem__("attitude", -1.0), "design_lqr.bryson.attitude"),
    (lambda d: d["design_lqr"]["bryson"].__setitem__("atitude", 0.1), "design_lqr.bryson.atitude"),
    (lambda d: d["design_lqr"]["bryson"].__setitem__("integral", [0.1, 0.1]), "design_lqr.bryson.integral"),
    (lambda d: d["design_lqr"].__setitem__("anti_windup_time", 0.001), "design_lqr.anti_windup_time"),
    (lambda d: d["design_lqr"]["estimator"].__setitem__("V_diagonal", [0.1]), "design_lqr.estimator.V_diagonal"),
    (lambda d: d.pop("design_lqr"), "simulate.controllers[2]"),
])
def test_bad_key_is_refused_naming_it(run_dir, edit, key):
    bad = _edit(run_dir, edit)
    res = CliRunner().invoke(main, ["design", "lqr", str(bad), "-o", str(run_dir / "out")])
    assert res.exit_code == 1
    assert f"{bad}: {key}: expected" in res.output


def test_stage_is_optional(run_dir):
    bad = _edit(run_dir, lambda d: (d.pop("design_lqr"), d["simulate"].__setitem__("controllers", ["smc", "mu"])),
                "no_lqr.yaml")
    study = load_study(bad)
    st = pipeline.stage("design lqr")
    assert not st.active(study) and st.active(load_study(run_dir / "study.yaml"))
    with pytest.raises(SpecError, match="design_lqr: expected a design_lqr section"):
        pipeline.run_stage("design lqr", study, run_dir / "out")
    # an artifact of it left in the folder is not a parent of analyze for a spec without the section
    assert (run_dir / "out" / "design_lqr.yaml").exists()
    assert "design lqr" not in pipeline.inputs_record(pipeline.stage("analyze"), study, run_dir / "out")["parents"]
    assert "design lqr" in pipeline.inputs_record(pipeline.stage("analyze"), load_study(run_dir / "study.yaml"),
                                                  run_dir / "out")["parents"]


def test_library_errors_name_the_parameter():
    # a plant whose output cannot be integrated: y = x of an integrator x' = 0 u (no input authority)
    A, B, C = np.zeros((1, 1)), np.zeros((1, 1)), np.ones((1, 1))
    with pytest.raises(DesignError, match="cannot all be integrated"):
        design_lqi(A, B, C, np.eye(2), np.eye(1))
    with pytest.raises(DesignError, match="design_lqr.bryson"):
        bryson_weights([0.1, 0.0], [1.0], keys={"max_state": "design_lqr.bryson"})
    # closed form: x' = u, y = x, so xi' = -x; Q = I, R = 1. The 2x2 Riccati equation by hand:
    # p12^2 = 1, p11^2 = 1 - 2 p12, p22 = -p11 p12; the loop s^2 + p11 s - p12 is stable only for
    # p12 = -1, so K = [p11, p12] = [sqrt(3), -1] and the poles are the roots of s^2 + sqrt(3) s + 1
    d = design_lqi(np.zeros((1, 1)), np.ones((1, 1)), np.ones((1, 1)), np.eye(2), np.eye(1))
    assert d.K == pytest.approx(np.array([[np.sqrt(3.0), -1.0]]), abs=1e-9)
    assert _match(d.poles, np.roots([1.0, np.sqrt(3.0), 1.0])) < 1e-9


def _comparison_data(base_iae):
    """A hand-made gather() result with SMC, mu and the baseline in case A and the range search."""
    from auvctl.comparison import _run_numbers  # the one conversion gather() uses

    def run(iae):
        ch = {c: {"iae": iae / 3, "peak_error": 0.05, "cross_coupling_peak": 0.002, "steady_state_error": 0.001,
                  "settling_time": 3.0, "overshoot_pct": 5.0} for c in ("phi", "theta", "psi")}
        return _run_numbers({"status": "completed", "channels": ch,
                             "fins": {"angle_limit_fraction": 0.0, "rate_limit_fraction": 0.0, "rate_rms_deg_s": 5.0,
                                      "chattering_reversals_per_s": 0.0}})
    results = {"smc": run(0.18), "mu": run(0.24)}
    if base_iae is not None:
        results["lqr"] = run(base_iae)
    effort = {"smc": {"order": 9, "knobs": [["Q_diagonal", 9]], "estimator_states": 9, "measurements": 3,
                      "design_time_s": 0.1},
              "mu": {"order": 40, "knobs": [["performance_bound (S_o)", 4]], "iterations": 4, "best_iteration": 2,
                     "first_peak": 3.0, "stop_reason": "converged", "design_time_s": 5.0, "stable": True,
                     "rp_upper": 2.5, "rp_lower": 2.49, "s_corner": 19.5}}
    rng = {"smc": {"largest_passing": 0.84, "smallest_failing": 0.86, "failing_reason": None},
           "mu": {"largest_passing": 0.82, "smallest_failing": 0.84, "failing_reason": None}}
    if base_iae is not None:
        rng["lqr"] = {"largest_passing": 0.60, "smallest_failing": 0.62, "failing_reason": None}
    return {"effort": effort, "robust": None, "input_side": None,
            "cases": {"A": {"amplitude": 0.1, "floor": None, "results": results, "linear": {}}},
            "roles": {"A": "A", "B": None, "C": None}, "range": rng, "range_scenario": "A", "fin_limits": None,
            "criteria": {"tolerance": 0.1, "saturation_limit": 0.2}}


def test_comparison_shows_the_baseline_without_judging_it():
    from auvctl.comparison import judge
    plain, with_base = judge(_comparison_data(None)), judge(_comparison_data(0.21))
    # the rows and verdicts of SMC vs mu do not change when the baseline is there
    assert [(r.label, r.smc, r.mu, r.winner) for r in plain.rows] == \
           [(r.label, r.smc, r.mu, r.winner) for r in with_base.rows]
    assert [c.verdict for c in plain.conclusions] == [c.verdict for c in with_base.conclusions]
    assert plain.baseline is None and all(r.baseline is None for r in plain.rows)
    iae = next(r for r in with_base.rows if "sum of IAE" in r.label)
    assert iae.baseline == pytest.approx(0.21) and iae.winner == "smc"
    head = with_base.baseline["headline"]
    assert head == with_base.findings[-1] and "not part of the study's conclusions" in head
    # 0.21 lies between SMC's 0.18 and mu's 0.24 by the 5 % rule; 0.30 is behind both
    assert "between SMC (0.18) and mu (0.24)" in head
    assert "behind SMC (0.18) and mu (0.24)" in judge(_comparison_data(0.30)).baseline["headline"]
    # 0.185 is within 5 % of SMC's 0.18: level with it
    assert "level with SMC (0.18), ahead of mu (0.24)" in judge(_comparison_data(0.185)).baseline["headline"]
    # working range 0.60 rad: behind both, beyond the bisection brackets (0.02 rad)
    assert "behind SMC's 0.84, behind mu's 0.82" in head
