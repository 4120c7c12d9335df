"""Tracking and actuator metrics (auvctl.simulation.metrics) and the linear prediction of a loop.

Expected values come from closed forms (the rate-limited first-order servo of
auvctl.simulation.closed_loop written out here again, sinusoids, hand-counted
sign changes) and from an independent implementation: python-control's ZOH
discretisation and forced_response of the same sampled linear loop.
"""

import math

import control
import numpy as np
import pytest
import yaml

from auvctl.artifacts import read_artifact
from auvctl.linearize import reduce
from auvctl.pipeline import run_pipeline
from auvctl.simulation.controllers import LtiController
from auvctl.simulation.metrics import (LIMIT_TOLERANCE, at_angle_limit, campaign_metrics, channel_summary, fin_metrics,
                                       nonlinearity, overshoot_pct, reversals_per_s, run_metrics,
                                       saturation_rows, tracking_metrics)
from auvctl.simulation.runner import (ATTITUDE_STATES, SimulationResult, SimulationSettings, attitude_model,
                                      linear_prediction, simulate)
from auvctl.simulation.scenario import Scenario, noise_samples, study_manoeuvre
from auvctl.spec import builtin_spec_path, load_study
from auvctl.stages import simulate as simulate_stage
from auvctl.vehicle.model import STATE_NAMES

DT = 0.01


@pytest.fixture(scope="module")
def linear(study, nps, nps_jacobians):
    A, B = nps_jacobians
    return reduce(A, B, STATE_NAMES, nps.input_names, list(ATTITUDE_STATES), study.spec["linearize"]["inputs"],
                  ["phi", "theta", "psi"])


def _servo(t, c, tau, rate):
    """Closed form of delta' = clip((c - delta) / tau, -rate, rate), delta(0) = 0, c >= 0."""
    knee = rate * tau
    if c <= knee:
        return c * (1.0 - np.exp(-t / tau))
    t1 = (c - knee) / rate
    return np.where(t <= t1, rate * t, c - knee * np.exp(-(np.asarray(t) - t1) / tau))


def _static(D):
    """An LTI controller u = D e with no states."""
    nf = D.shape[0]
    return LtiController.from_continuous(np.zeros((0, 0)), np.zeros((0, 3)), np.zeros((nf, 0)), D, DT)


# --- definitions on synthetic runs -------------------------------------------------------------------


def test_overshoot_closed_form():
    # e = y - r for a response reaching 1.2 after a unit ramp ending at t = 1: 20 % overshoot
    t = np.linspace(0.0, 3.0, 301)
    r = np.minimum(t, 1.0)
    y = np.where(t < 1.0, t, 1.0 + 0.2 * np.sin(np.pi * (t - 1.0) / 2.0) * (t < 3.0))
    assert overshoot_pct(t, y - r, 1.0, 1.0) == pytest.approx(20.0, rel=1e-3)
    assert overshoot_pct(t, 0.9 * r - r, 1.0, 1.0) == 0.0  # never beyond the reference
    assert overshoot_pct(t, -(y - r), 1.0, -1.0) == pytest.approx(20.0, rel=1e-3)  # sign of the command
    assert math.isnan(overshoot_pct(t, y - r, 5.0, 1.0))  # the run ends before the command
    assert math.isnan(overshoot_pct(t, y - r, 1.0, 0.0))


def _synthetic(t, attitude, refs, fins, commands=None, limits=(25.0, 40.0)):
    n = len(t)
    nf = fins.shape[1]
    x = np.zeros((n, 12))
    x[:, 3:6] = attitude
    cmd = np.zeros((n - 1, nf)) if commands is None else commands
    return SimulationResult("c", "s", t, x, fins, cmd, np.zeros((n - 1, 3)), refs, np.zeros((n, 1)), "completed",
                            n - 1, np.radians(np.full(nf, limits[0])), np.radians(np.full(nf, limits[1])),
                            tuple(f"f{j}" for j in range(nf)))


def test_table_overshoot_follows_the_commanded_direction():
    # psi table from 0.2 down to 0 between t = 1 and 2; the response dips to -0.02 after t = 2:
    # an overshoot of 0.02 / |0 - 0.2| = 10 % (the old metric took +1 as the direction and max|values|
    # as the amplitude, and reported 0 for this descending command)
    t = np.arange(0, 4.0 + 1e-9, DT)
    ref = np.interp(t, [1.0, 2.0], [0.2, 0.0])
    psi = ref - 0.02 * np.sin(np.pi * np.clip(t - 2.0, 0.0, 1.0)) * (t >= 2.0)
    refs = np.zeros((len(t), 3))
    refs[:, 2] = ref
    att = np.zeros((len(t), 3))
    att[:, 2] = psi
    sc = Scenario("s", 4.0, {"psi": {"kind": "table", "times": [1.0, 2.0], "values": [0.2, 0.0]}})
    m = tracking_metrics(_synthetic(t, att, refs, np.zeros((len(t), 2))), sc)
    assert m["psi"]["overshoot_pct"] == pytest.approx(10.0, rel=1e-6)


def test_fin_metrics_of_a_sinusoid_and_a_chattering_command():
    # fin 0: a sin(w t) over whole periods: RMS a / sqrt(2); the mean rate over a sample
    # (d(t + dt) - d(t)) / dt = (2 a / dt) sin(w dt / 2) cos(w (t + dt / 2)), largest at the sample
    # midpoint nearest a zero crossing, t + dt/2 = dt/2: a sin(w dt) / dt.
    # fin 1: commands alternating +/- 1 deg each sample: every pair of consecutive increments
    # (2 deg, both > 0.1 deg) reverses: N - 2 reversals over the duration.
    t = np.arange(0, 10.0 + 1e-9, DT)
    a, w = np.radians(10.0), 2 * np.pi / 2.0
    fins = np.zeros((len(t), 2))
    fins[:, 0] = a * np.sin(w * t)
    cmd = np.zeros((len(t) - 1, 2))
    cmd[:, 1] = np.radians(1.0) * (-1.0) ** np.arange(len(t) - 1)
    cmd[:, 0] = fins[:-1, 0]  # near its extremes the sine's increments are below 0.1 deg: no reversal
    f = fin_metrics(_synthetic(t, np.zeros((len(t), 3)), np.zeros((len(t), 3)), fins, cmd))
    p0, p1 = f["per_fin"]
    assert p0["name"] == "f0" and p1["name"] == "f1"
    assert p0["rms_deg"] == pytest.approx(10.0 / math.sqrt(2), rel=1e-3)
    assert p0["peak_deg"] == pytest.approx(10.0, rel=1e-4)
    assert p0["peak_rate_deg_s"] == pytest.approx(np.degrees(a * math.sin(w * DT) / DT), rel=1e-12)
    assert p0["rms_rate_deg_s"] == pytest.approx(np.degrees(a * w) / math.sqrt(2), rel=1e-3)
    assert p0["reversals_per_s"] == 0.0  # increments of the sine are below 0.1 deg per sample
    n = len(t) - 1
    assert p1["reversals_per_s"] == pytest.approx((n - 2) / 10.0)
    assert f["max_reversals_per_s"] == p1["reversals_per_s"]
    assert f["chattering_reversals_per_s"] == pytest.approx(0.5 * p1["reversals_per_s"])
    # 10 deg never reaches 99 % of 25 deg; the peak mean rate 31.4 deg/s stays below 99 % of 40 deg/s
    assert f["angle_limit_fraction"] == 0.0 and f["rate_limit_fraction"] == 0.0
    assert f["limit_tolerance"] == LIMIT_TOLERANCE and f["limits_enforced"]
    # the reversal count skips increments at or below the threshold
    assert reversals_per_s(np.radians([[0.0], [0.05], [0.0], [0.05]]), 1.0)[0] == 0.0


def test_angle_limit_tolerance_is_relative():
    # 1 % of a 25 deg limit: 24.75 deg counts, 24.7 deg does not
    lim = np.radians([25.0])
    assert at_angle_limit(np.radians([[24.75], [24.7], [-25.0]]), lim)[:, 0].tolist() == [True, False, True]


# --- occupancy of a real run, against the servo's closed form -----------------------------------------


def _expected_occupancy(c, L, R, tau, N):
    """(angle-limit samples, rate-limit intervals) of a servo driven from 0 toward c (closed form)."""
    knee = R * tau
    t1 = (c - knee) / R
    t = np.arange(N + 1) * DT
    if c >= (1 - LIMIT_TOLERANCE) * L:
        # c - knee exp(-(t - t1)/tau) >= (1 - tol) L  <=>  t >= t1 + tau ln(knee / (c - (1 - tol) L))
        t_star = t1 + tau * math.log(knee / (c - (1 - LIMIT_TOLERANCE) * L))
        assert np.min(np.abs(t - t_star)) > 1e-5  # no sample on the threshold (rounding cannot flip it)
        n_angle = int(np.sum(t >= t_star))
    else:
        n_angle = 0
    # intervals wholly on the rate limit are at it; the straddling one and all later ones are not:
    k = int(math.floor(t1 / DT))
    d = _servo(np.array([k * DT, (k + 1) * DT]), c, tau, R)
    assert (d[1] - d[0]) / DT < (1 - LIMIT_TOLERANCE) * R  # straddling interval (0.976 R here)
    assert knee / DT * (1 - math.exp(-DT / tau)) < (1 - LIMIT_TOLERANCE) * R  # later ones (0.906 R)
    return n_angle, k


@pytest.mark.parametrize("plant", ["linear", "nonlinear"])
def test_limit_occupancy_of_a_saturating_run(nps, nps_trim, plant):
    # An LTI controller u = D e with a unit phi step at t = 0. On a zero linear plant (A = B = 0) e
    # stays 1: the commands are constant, fin 0 -> +25 deg (clipped from 2 L), fin 1 -> -25 deg,
    # fin 2 -> 12.5 deg, the others 0. On the nonlinear vehicle a gain of 100 L keeps fins 0 and 1
    # saturated (checked). The fin angles then follow the servo's closed form (_servo).
    L, R, tau = nps.fins.max_angle[0], nps.fins.max_rate[0], 0.05
    nf = nps.n_fins
    D = np.zeros((nf, 3))
    if plant == "linear":
        D[0, 0], D[1, 0], D[2, 0] = 2 * L, -2 * L, 0.5 * L
        settings, lin = SimulationSettings(plant="linear"), (np.zeros((9, 9)), np.zeros((9, nf)))
    else:
        D[0, 0], D[1, 0] = 100 * L, -100 * L
        settings, lin = SimulationSettings(), None
    sc = Scenario("sat", 2.0, {"phi": {"kind": "step", "time": 0.0, "value": 1.0}})
    res = simulate(nps, nps_trim.x, nps_trim.u, _static(D), sc, settings, linear=lin)
    assert res.status == "completed"
    N = res.samples
    assert np.all(res.commands[:, 0] == L) and np.all(res.commands[:, 1] == -L)  # saturated throughout
    f = fin_metrics(res)
    n_angle, n_rate = _expected_occupancy(L, L, R, tau, N)
    assert n_angle > 50 and n_rate > 50  # both occupancies are substantial
    for j in (0, 1):
        assert f["per_fin"][j]["angle_limit_fraction"] == pytest.approx(n_angle / (N + 1), abs=1e-12)
        assert f["per_fin"][j]["rate_limit_fraction"] == pytest.approx(n_rate / N, abs=1e-12)
        assert f["per_fin"][j]["name"] == nps.fins.names[j]
    assert f["angle_limit_fraction"] == pytest.approx(n_angle / (N + 1), abs=1e-12)
    assert f["rate_limit_fraction"] == pytest.approx(n_rate / N, abs=1e-12)
    assert f["per_fin"][0]["peak_rate_deg_s"] == pytest.approx(np.degrees(R), rel=1e-9)
    if plant == "linear":
        # fin 2 toward L/2: never at the angle limit, on the rate limit until (L/2 - R tau) / R
        n2_angle, n2_rate = _expected_occupancy(0.5 * L, L, R, tau, N)
        assert n2_angle == 0 and f["per_fin"][2]["angle_limit_fraction"] == 0.0
        assert f["per_fin"][2]["rate_limit_fraction"] == pytest.approx(n2_rate / N, abs=1e-12)
        assert f["per_fin"][3]["rate_limit_fraction"] == 0.0 and f["per_fin"][3]["peak_deg"] == 0.0


def test_campaign_metrics_equal_run_metrics(nps, nps_trim):
    # second implementation: run_metrics (the report's metrics); the campaign's subset must be the
    # same floats, exactly, on a run that saturates fins and tracks a noisy step with a current
    nf = nps.n_fins
    D = np.zeros((nf, 3))
    D[0, 0], D[1, 0], D[2, 1] = 3.0, -3.0, 1.5
    sc = Scenario("sat", 3.0, {"phi": {"kind": "step", "time": 0.5, "value": 0.4},
                               "theta": {"kind": "ramp", "start": 1.0, "rate": 0.1, "amplitude": 0.05}},
                  noise_power=1e-6, seed=3, current=(0.2, 0.1, 0.0), current_frame="earth")
    res = simulate(nps, nps_trim.x, nps_trim.u, _static(D), sc)
    assert res.status == "completed"
    for window in (2.0, 0.5):
        full, lean = run_metrics(res, sc, 0.05, window), campaign_metrics(res, window)
        for ch, m in full["channels"].items():
            for key in ("iae", "peak_error", "steady_state_error"):
                assert lean[key][ch] == m[key], (ch, key)
        assert lean["angle_limit_fraction"] == full["fins"]["angle_limit_fraction"] > 0.0
        assert lean["rate_rms_deg_s"] == full["fins"]["rate_rms_deg_s"] > 0.0


def test_range_search_uses_the_same_occupancy(nps, nps_trim):
    # The range search's saturation verdict: the share of the last settle_time seconds with any fin
    # within 1 % of its angle limit. Fin 0 driven to +25 deg from t ~ 0 (gain 100 L on a 1 rad phi
    # command, saturated throughout) is within 1 % of the limit from t1 + tau ln(R tau / (0.01 L)) =
    # 0.68 s (closed form, _expected_occupancy), so the final second [1, 2] s is 100 % saturated; the
    # old exact test (|delta| >= L - 1e-9) saw it only from t1 + tau ln(R tau / 1e-9) = 1.45 s, 55 %.
    from auvctl.simulation.range_search import evaluate_amplitude
    L, R, tau = nps.fins.max_angle[0], nps.fins.max_rate[0], 0.05
    D = np.zeros((nps.n_fins, 3))
    D[0, 0] = 100 * L
    sc = Scenario("sat", 2.0, {"phi": {"kind": "ramp", "start": 0.0, "rate": 100.0, "amplitude": 1.0}})
    cfg = {"settle_time": 1.0, "final_window": 0.5, "tolerance": 100.0, "saturation_limit": 0.9}
    ok, why, res = evaluate_amplitude(nps, nps_trim.x, nps_trim.u, _static(D), sc, 1.0, SimulationSettings(), cfg)
    assert np.all(res.commands[1:, 0] == L) and res.t[-1] == pytest.approx(2.0)
    knee = R * tau
    assert (L - knee) / R + tau * math.log(knee / (LIMIT_TOLERANCE * L)) < 1.0
    assert not ok and why == "fins saturated 100% of the final 1 s"


# --- the linear prediction -------------------------------------------------------------------------


def test_no_limit_linear_loop_matches_python_control(nps, nps_trim, linear):
    # Reference: the same sampled loop built and simulated with python-control. Plant and servo
    # z = [x (9); delta (nf)], x' = A x + B delta, delta' = (cmd - delta) / tau, discretised exactly
    # (control.c2d, zoh); controller K(s) = Kp + Ki / s discretised by control.c2d (zoh); measurement
    # y_m = (I + Delta_o) C x + noise; e = r - y_m. forced_response on (r, noise).
    nf, tau = nps.n_fins, 0.05
    A, B, C = linear.A, linear.B, linear.C
    Kp = 0.5 * np.linalg.pinv(C @ np.linalg.pinv(A - 2 * np.eye(9)) @ B)
    Ki = 0.2 * Kp
    K = control.ss(np.zeros((3, 3)), np.eye(3), -Ki, -Kp)  # u = K e (sign as in test_simulation)
    ctrl = LtiController.from_continuous(K.A, K.B, K.C, K.D, DT, name="pi")
    Delta = np.array([[0, 0, 0.5], [0, 0.5, 0], [0.5, 0, 0]])
    sc = Scenario("lin", 20.0, study_manoeuvre(0.1), noise_power=1e-6, seed=4,
                  output_uncertainty=tuple(map(tuple, Delta)))
    settings = linear_prediction(SimulationSettings(actuator_time_constant=tau))
    res = simulate(nps, nps_trim.x, nps_trim.u, ctrl, sc, settings, linear=(A, B))
    assert res.status == "completed" and not res.fin_limits
    Ac = np.block([[A, B], [np.zeros((nf, 9)), -np.eye(nf) / tau]])
    Bc = np.vstack([np.zeros((9, nf)), np.eye(nf) / tau])
    Gd = control.c2d(control.ss(Ac, Bc, np.eye(9 + nf), 0), DT, "zoh")
    Kd = control.c2d(K, DT, "zoh")
    M = np.hstack([(np.eye(3) + Delta) @ C, np.zeros((3, nf))])
    nz, nk = 9 + nf, 3
    # closed loop, inputs (r, n): u = Ck xc + Dk (r - M z - n)
    Acl = np.block([[Gd.A - Gd.B @ Kd.D @ M, Gd.B @ Kd.C], [-Kd.B @ M, Kd.A]])
    Bcl = np.block([[Gd.B @ Kd.D, -Gd.B @ Kd.D], [Kd.B, -Kd.B]])
    cl = control.ss(Acl, Bcl, np.eye(nz + nk), 0, DT)
    assert np.max(np.abs(np.linalg.eigvals(Acl))) < 1.0  # the reference loop is stable
    N = res.samples
    t = np.arange(N) * DT
    r = np.stack([np.minimum(0.1 * np.maximum(t - s, 0.0), 0.1) for s in (15.0, 10.0, 5.0)], axis=1)
    U = np.hstack([r, noise_samples(sc, N, DT)]).T
    out = control.forced_response(cl, T=t, U=U, X0=np.zeros(nz + nk)).states
    att = res.attitude[:N] - nps_trim.x[3:6]
    ref_att = out[:3].T
    assert np.max(np.abs(ref_att)) > 0.09  # the manoeuvre happened
    # RK4 (2 sub-steps) on the exact servo trajectory against the exact discretisation
    assert np.max(np.abs(att - ref_att)) < 1e-9
    assert np.max(np.abs(res.fins[:N] - nps_trim.u[:nf] - out[9:nz].T)) < 1e-8


def test_attitude_model_selects_the_reduced_model(nps, nps_jacobians, linear):
    # the linear plant of the prediction is the design model of linearize (same states and fins)
    A, B = attitude_model(*nps_jacobians, STATE_NAMES, nps.input_names, nps.input_names[:nps.n_fins])
    assert np.array_equal(A, linear.A) and np.array_equal(B, linear.B)
    with pytest.raises(KeyError, match="lacks"):
        attitude_model(*nps_jacobians, STATE_NAMES, nps.input_names, ["delta_missing"])


@pytest.fixture(scope="module")
def stage_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("simstage")
    data = yaml.safe_load(builtin_spec_path("study").read_text())
    data["simulate"] = {"controllers": ["smc"], "scenarios": [
        {"name": "A", "duration": 8.0, "references": {
            "psi": {"kind": "ramp", "start": 1.0, "rate": 0.1, "amplitude": 0.1},
            "theta": {"kind": "ramp", "start": 2.5, "rate": 0.1, "amplitude": 0.1},
            "phi": {"kind": "ramp", "start": 4.0, "rate": 0.1, "amplitude": 0.1}}},
        {"name": "C", "duration": 4.0, "noise_power": 1e-6, "seed": 1,
         "output_uncertainty": [[0, 0, 0.5], [0, 0.5, 0], [0.5, 0, 0]],
         "references": {"psi": {"kind": "ramp", "start": 1.0, "rate": 0.1, "amplitude": 0.1}}}]}
    data.pop("campaign", None)
    (d / "nps_auv2.yaml").write_text(builtin_spec_path("nps_auv2").read_text())
    (d / "study.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    study = load_study(d / "study.yaml")
    run_pipeline(study, d / "out", only=["linearize", "design smc", "simulate"])
    return study, d / "out"


def test_stage_writes_the_linear_rows(stage_run, nps, nps_trim):
    study, out = stage_run
    art = read_artifact(out / simulate_stage.MANIFEST, kind=simulate_stage.KIND)
    s, z = art.summary, art.arrays
    assert s["settings"]["fin_limit_tolerance"] == LIMIT_TOLERANCE
    assert [f["name"] for f in s["settings"]["fins"]] == list(nps.fins.names)
    for case in ("A", "C"):
        m = s["cases"][case]["smc"]
        lin = m["linear"]
        assert set(lin) >= {"status", "simulated_time", "channels", "fins"}
        assert set(lin["fins"]) == set(m["fins"])
        assert not lin["fins"]["limits_enforced"] and m["fins"]["limits_enforced"]
        assert [p["name"] for p in lin["fins"]["per_fin"]] == list(nps.fins.names)
        # nonlinearity is the channel summary of each run, side by side
        nl = m["nonlinearity"]
        for k, v in channel_summary(lin).items():
            assert nl[k]["linear"] == pytest.approx(v, nan_ok=True)
        for k, v in channel_summary(m).items():
            assert nl[k]["nonlinear"] == pytest.approx(v, nan_ok=True)
        assert nl["peak_fin_rate_deg_s"]["linear"] == lin["fins"]["peak_rate_deg_s"]
        for sig in ("t", "x", "fins"):
            assert z[f"{case}.smc.linear.{sig}"].shape[0] == z[f"{case}.smc.t"].shape[0]
        # the stored linear run is the linear prediction of the spec's controller and scenario,
        # rerun here through the library (the stage must not, e.g., drop noise or the uncertainty)
        sc = next(x for x in simulate_stage.scenarios_from_spec(study.spec["simulate"]) if x.name == case)
        ctrls, _ = simulate_stage.load_controllers(out, ["smc"])
        lz = read_artifact(out / "linearize.yaml").arrays
        again = simulate(nps, lz["x_trim"], lz["u_trim"], ctrls[0], sc,
                         linear_prediction(simulate_stage.settings_from_spec(study.spec["simulate"])),
                         linear=(lz["A"], lz["B"]))
        assert np.array_equal(again.x, z[f"{case}.smc.linear.x"])
        assert run_metrics(again, sc)["channels"]["psi"]["iae"] == pytest.approx(lin["channels"]["psi"]["iae"])
    # the saturation rows of the summary
    rows = saturation_rows(s)
    assert [(r.case, r.controller) for r in rows] == [("A", "smc"), ("C", "smc")]
    for r in rows:
        f = s["cases"][r.case][r.controller]["fins"]
        assert r.angle_limit_pct == 100 * f["angle_limit_fraction"]
        assert r.rate_limit_pct == 100 * f["rate_limit_fraction"]
        assert r.max_reversals_per_s == max(p["reversals_per_s"] for p in f["per_fin"])


def test_nonlinearity_takes_the_largest_defined_overshoot():
    def run(ovs, iae):
        ch = {c: {"iae": iae, "peak_error": 0.1 * iae, "overshoot_pct": o} for c, o in zip(("phi", "theta", "psi"), ovs)}
        return {"status": "completed", "channels": ch, "fins": {"peak_deg": 1.0, "peak_rate_deg_s": 2.0}}
    n = nonlinearity(run([5.0, math.nan, 48.0], 1.0), run([math.nan, 3.5, 0.0], 0.5))
    assert n["overshoot_max_pct"] == {"linear": 3.5, "nonlinear": 48.0}
    assert n["iae_sum"] == {"linear": 1.5, "nonlinear": 3.0}
    assert math.isnan(channel_summary(run([math.nan] * 3, 1.0))["overshoot_max_pct"])
