"""Closed-loop simulation on the nonlinear vehicle (auvctl.simulation)."""

from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from auvctl.design.estimator import kalman_discrete
from auvctl.design.smc import design_smc
from auvctl.linearize import reduce
from auvctl.simulation.closed_loop import fin_angle
from auvctl.simulation.controllers import LtiController, SmcController
from auvctl.simulation.metrics import fin_metrics, tracking_metrics
from auvctl.simulation.runner import SimulationResult, SimulationSettings, simulate
from auvctl.simulation.scenario import Scenario, noise_samples, reference, study_manoeuvre
from auvctl.vehicle.model import STATE_NAMES, rhs

ATT = ["phi", "theta", "psi", "u", "v", "w", "p", "q", "r"]


@pytest.fixture(scope="module")
def linear(study, nps, nps_jacobians):
    A, B = nps_jacobians
    return reduce(A, B, STATE_NAMES, nps.input_names, ATT, study.spec["linearize"]["inputs"],
                  ["phi", "theta", "psi"])


@pytest.fixture(scope="module")
def smc(linear):
    d = design_smc(linear.A, linear.B, allocation="svd", rho=0.3, delta=0.01, phi_lambda=2.0)
    est = kalman_discrete(linear.A, linear.B, linear.C, 0.01, W=np.diag([100.0] * 3 + [10.0] * 6),
                          V=0.1 * np.eye(3))
    return SmcController(d.law.G, 0.3, 0.01, np.zeros((0, 9)), est.Ad, est.Bd, est.C, est.M, 0.01)


def _lqr_like_lti(linear, gain=1.0):
    """A static output-feedback attitude controller u = K e (for LTI-path tests)."""
    K = gain * np.linalg.pinv(linear.C @ np.linalg.pinv(linear.A - 2 * np.eye(9)) @ linear.B)
    return LtiController.from_continuous(np.zeros((0, 0)), np.zeros((0, 3)), np.zeros((8, 0)), -K, 0.01)


def test_zero_control_at_trim_stays_at_trim(nps, nps_trim):
    zero = LtiController.from_continuous(np.zeros((0, 0)), np.zeros((0, 3)), np.zeros((8, 0)),
                                         np.zeros((8, 3)), 0.01)
    res = simulate(nps, nps_trim.x, nps_trim.u, zero, Scenario("trim", 25.0, {}))
    assert res.status == "completed"
    drift = res.x - nps_trim.x
    drift[:, 0] -= 3.0 * res.t  # x advances at 3 m/s
    assert np.max(np.abs(drift)) < 1e-10
    assert np.max(np.abs(res.fins)) == 0.0


def test_linear_consistency_small_amplitude(nps, nps_trim, linear, smc):
    # At 1 mrad the nonlinear and the linear plant must agree: the difference is
    # second order in the amplitude (tolerance 2 % of the amplitude, measured ~0.3 %).
    amp = 1e-3
    sc = Scenario("small", 25.0, study_manoeuvre(amplitude=amp, rate=1e-3))
    for ctrl in (smc, _lqr_like_lti(linear, 0.5)):
        nl = simulate(nps, nps_trim.x, nps_trim.u, ctrl, sc)
        li = simulate(nps, nps_trim.x, nps_trim.u, ctrl, sc, SimulationSettings(plant="linear"),
                      linear=(linear.A, linear.B))
        assert nl.status == li.status == "completed"
        diff = np.max(np.abs(nl.attitude - li.attitude))
        assert diff < 0.02 * amp, (ctrl.name, diff)
        assert np.max(np.abs(nl.attitude)) > 0.5 * amp  # the manoeuvre happened


def test_limits_are_honoured(nps, nps_trim, smc):
    res = simulate(nps, nps_trim.x, nps_trim.u, smc, Scenario("B", 25.0, study_manoeuvre(0.3)))
    lim = nps.fins.max_angle
    assert np.all(np.abs(res.fins) <= lim + 1e-12)
    assert np.all(np.abs(res.commands) <= lim + 1e-12)
    rate = np.abs(np.diff(res.fins, axis=0)) / 0.01
    assert np.all(rate <= nps.fins.max_rate * (1 + 1e-9))
    assert np.max(rate) > 0.5 * nps.fins.max_rate[0]  # the limit was actually approached


def test_fin_servo_closed_form():
    # fin_angle is the exact solution of delta' = clip((dc - delta)/tau, -rate, rate):
    # compare with a tight numerical integration of that ODE.
    for d0, dc, tau, rate in [(0.0, 0.4, 0.05, 0.7), (0.1, -0.3, 0.2, 0.5), (0.0, 0.01, 0.05, 0.7)]:
        sol = solve_ivp(lambda t, d: [np.clip((dc - d[0]) / tau, -rate, rate)], (0, 1.5), [d0],
                        rtol=1e-11, atol=1e-13, dense_output=True, max_step=1e-3)
        for t in (0.01, 0.1, 0.3, 0.7, 1.5):
            assert fin_angle.py_func(d0, dc, t, tau, rate) == pytest.approx(sol.sol(t)[0], abs=1e-8)
    # ideal rate-limited servo
    assert fin_angle.py_func(0.0, 0.3, 0.1, 0.0, 0.7) == pytest.approx(0.07)
    assert fin_angle.py_func(0.0, 0.3, 1.0, 0.0, 0.7) == pytest.approx(0.3)


def test_integration_accuracy_against_solve_ivp(nps, nps_trim, smc):
    # Reference: the same sampled loop in Python, each 10 ms interval integrated by
    # scipy's DOP853 at rtol 1e-11 with the exact fin trajectory. RK4 with 4 sub-steps
    # of 2.5 ms must agree to 1e-8 rad over 4 s of an aggressive manoeuvre.
    sc = Scenario("acc", 4.0, {"psi": {"kind": "ramp", "start": 0.5, "rate": 0.2, "amplitude": 0.2},
                               "theta": {"kind": "ramp", "start": 1.0, "rate": 0.2, "amplitude": 0.1}})
    res = simulate(nps, nps_trim.x, nps_trim.u, smc, sc, SimulationSettings(substeps=4))
    n = nps.n_fins
    dt, N = 0.01, 400
    t = np.arange(N) * dt
    r, _ = reference(sc, t)
    x = nps_trim.x.copy()
    fins = nps_trim.u[:n].copy()
    xp = np.zeros(9)
    taus, rates, lim = 0.05, nps.fins.max_rate, nps.fins.max_angle
    for k in range(N):
        y = x[3:6] - nps_trim.x[3:6]
        xf = xp + smc.M @ (y - smc.C @ xp)
        e = xf - np.concatenate([r[k], np.zeros(6)])
        yv = smc.G @ e
        cmd = np.clip(yv[:n] + smc.rho * yv[n:2 * n] / (np.linalg.norm(yv[2 * n:]) + smc.delta), -lim, lim)
        xp = smc.Ad @ xf + smc.Bd @ cmd
        f0 = fins.copy()

        def f(tt, xx):
            d = np.array([fin_angle.py_func(f0[i], cmd[i], tt, taus, rates[i]) for i in range(n)])
            return rhs(0, xx, np.concatenate([d, nps_trim.u[n:]]), nps)
        x = solve_ivp(f, (0, dt), x, method="DOP853", rtol=1e-11, atol=1e-12).y[:, -1]
        fins = np.array([fin_angle.py_func(f0[i], cmd[i], dt, taus, rates[i]) for i in range(n)])
        assert np.allclose(res.commands[k], cmd, atol=1e-9)
    assert np.max(np.abs(res.x[-1, 3:] - x[3:])) < 1e-8


def test_seeded_noise_is_reproducible():
    sc = Scenario("C", 1.0, {}, noise_power=1e-6, seed=3)
    a, b = noise_samples(sc, 100, 0.01), noise_samples(sc, 100, 0.01)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, noise_samples(replace(sc, seed=4), 100, 0.01))
    # band-limited white noise: variance = power / sample time = 1e-4 (std 0.01)
    big = noise_samples(sc, 200000, 0.01)
    assert np.std(big) == pytest.approx(0.01, rel=0.01)


def test_diverging_run_is_stopped_and_reported(nps, nps_trim, linear):
    unstable = _lqr_like_lti(linear, gain=-50.0)  # positive feedback
    res = simulate(nps, nps_trim.x, nps_trim.u, unstable,
                   Scenario("div", 60.0, study_manoeuvre(0.1)))
    assert res.status == "diverged"
    assert res.samples < 6000 and len(res.t) == res.samples + 1


def test_earth_current_is_rotated_into_the_body_frame(nps, nps_trim):
    # An earth-fixed current enters as R(Theta)' v_ned. Heading east (psi = 90 deg), a
    # northward current of 0.5 m/s is a body current of (0, -0.5, 0): over one sample
    # (before the attitude moves appreciably) both runs agree, up to the rotation term
    # -omega x nu_c of the earth current's body-frame derivative (~1e-6 here).
    zero = LtiController.from_continuous(np.zeros((0, 0)), np.zeros((0, 3)), np.zeros((8, 0)),
                                         np.zeros((8, 3)), 0.01)
    x0 = nps_trim.x.copy()
    x0[5] = np.pi / 2
    body = simulate(nps, x0, nps_trim.u, zero, Scenario("c", 0.01, {}, current=(0.0, -0.5, 0.0)))
    earth = simulate(nps, x0, nps_trim.u, zero,
                     Scenario("c", 0.01, {}, current=(0.5, 0.0, 0.0), current_frame="earth"))
    assert np.allclose(body.x[1], earth.x[1], rtol=0, atol=1e-5)
    assert abs(body.x[1, 7]) > 1e-6  # the cross current pushed the vehicle sideways


def test_metrics_closed_forms():
    # Synthetic run: error in psi is 0.1 for 1 s then 0; IAE = 0.1 * 1, ISE = 0.01 * 1.
    t = np.arange(0, 10.0 + 1e-9, 0.01)
    x = np.zeros((len(t), 12))
    refs = np.zeros((len(t), 3))
    x[(t >= 2.0) & (t < 3.0), 5] = 0.1
    fins = np.zeros((len(t), 8))
    fins[:, 0] = np.radians(25.0) * (t >= 9.0)
    res = SimulationResult("c", "s", t, x, fins, np.zeros((len(t) - 1, 8)), np.zeros((len(t) - 1, 3)), refs,
                           np.zeros((len(t), 1)), "completed", len(t) - 1, np.radians(np.full(8, 25.0)),
                           np.radians(np.full(8, 40.0)))
    sc = Scenario("s", 10.0, {"psi": {"kind": "step", "time": 1.0, "value": 0.0}})
    m = tracking_metrics(res, sc)
    assert m["psi"]["iae"] == pytest.approx(0.1, rel=1e-9)
    assert m["psi"]["ise"] == pytest.approx(0.01, rel=1e-9)
    assert m["psi"]["peak_error"] == pytest.approx(0.1)
    f = fin_metrics(res)
    assert f["angle_limit_fraction"] == pytest.approx(101 / 1001)  # fin 0 at the limit from t = 9 s
    assert f["peak_deg"] == pytest.approx(25.0)
