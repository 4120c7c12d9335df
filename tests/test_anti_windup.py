"""Model recovery anti-windup (auvctl.design.anti_windup) and its use in the simulator.

Expected values: the closed-form property of model recovery anti-windup (Zaccarian &
Teel 2011, ch. 5): by linearity the plant state is the unconstrained loop's plus the
copy's, x = x_lin + x_aw, so the controller state is *exactly* the unconstrained
loop's and y - y_lin = Cp x_aw, which decays through Ap + Bp K_aw; the unconstrained
loop's overshoot is computed by python-control (step_info of the same discrete loop).
The simulator checks compare against the plain controller (bit-identical trajectories
when nothing saturates) and against the unconstrained linear loop.
"""

from dataclasses import replace

import control
import numpy as np
import pytest

from auvctl.design.anti_windup import ARTIFACT_KEYS, design_anti_windup, model_recovery
from auvctl.errors import DesignError, SimulationError
from auvctl.linearize import reduce
from auvctl.simulation.controllers import LtiController
from auvctl.simulation.runner import ATTITUDE_STATES, SimulationSettings, anti_windup_band, simulate
from auvctl.simulation.scenario import Scenario, study_manoeuvre
from auvctl.vehicle.model import STATE_NAMES

DT = 0.01


# --- scalar plant with a saturating integrator (numpy loop, independent of the simulator) -----------


def _scalar_loops(kp=1.0, ki=0.25, umax=0.2, n=3000, weight=1.0):
    """Integrator plant y' = u, PI controller u = kp e + ki int e, |u| <= umax, unit step at t = 0."""
    G = control.ss(0.0, 1.0, 1.0, 0.0)
    K = control.ss(0.0, 1.0, ki, kp)
    aw = model_recovery(K, G, DT, weight=weight)
    plain = design_anti_windup("none", K, G, DT)
    Ap, Bp = 1.0, DT  # exact ZOH of the integrator
    out = {}
    for name, ctrl, sat in (("linear", plain, np.inf), ("plain", plain, umax), ("mraw", aw, umax)):
        x = np.zeros(ctrl.Ak.shape[0]); yp = 0.0
        ys, xs = [], []
        for _ in range(n):
            e = np.array([1.0 - yp])
            u = ctrl.Ck @ x + ctrl.Dk @ e
            us = np.clip(u, -sat, sat)
            xs.append(x.copy()); ys.append(yp)
            x = ctrl.Ak @ x + ctrl.Bk @ e + ctrl.L @ (us - u)
            yp = Ap * yp + Bp * us[0]
        out[name] = (np.array(ys), np.array(xs))
    return aw, out


def test_model_recovery_scalar_integrator_closed_form():
    aw, r = _scalar_loops()
    y_lin, x_lin = r["linear"]
    y_pl, _ = r["plain"]
    y_aw, x_aw = r["mraw"]
    # the controller state is the unconstrained loop's, exactly (x = x_lin + x_aw, the controller sees y_lin)
    np.testing.assert_allclose(x_aw[:, :1], x_lin, rtol=0, atol=1e-12)
    # y - y_lin = Cp x_aw (Cp = 1), the copy's state
    np.testing.assert_allclose(y_aw - y_lin, x_aw[:, 1], rtol=0, atol=1e-12)
    assert aw.copy_spectral_radius < 1 and abs(y_aw[-1] - y_lin[-1]) < 1e-6
    # overshoot: python-control's step_info of the unconstrained discrete loop is the reference
    Kd = control.c2d(control.ss(0.0, 1.0, 0.25, 1.0), DT)
    Gd = control.c2d(control.ss(0.0, 1.0, 1.0, 0.0), DT)
    os_lin = control.step_info(control.feedback(Gd * Kd, 1), T=np.arange(3000) * DT)["Overshoot"]
    os_of = lambda y: 100.0 * (y.max() - 1.0)
    assert os_of(y_lin) == pytest.approx(os_lin, abs=0.05)
    # windup: the plain saturated loop overshoots far more; with model recovery the copy only lags the
    # output (u > umax drives x_aw negative), so the overshoot cannot exceed the unconstrained loop's
    assert os_of(y_pl) > 3 * os_lin
    assert os_of(y_aw) <= os_lin + 1e-9


def test_design_errors():
    G = control.ss(0.0, 1.0, 1.0, 0.0)
    K = control.ss(0.0, 1.0, 0.25, 1.0)
    with pytest.raises(DesignError, match="weight"):
        model_recovery(K, G, DT, weight=0.0)
    with pytest.raises(DesignError, match="sample time"):
        model_recovery(K, G, -1.0)
    with pytest.raises(DesignError, match="strictly proper"):
        model_recovery(K, control.ss(0.0, 1.0, 1.0, 1.0), DT)
    with pytest.raises(DesignError, match="loop"):
        model_recovery(control.ss(0.0, [[1.0, 1.0]], 1.0, [[0.0, 0.0]]), G, DT)
    with pytest.raises(DesignError, match="one of none, model_recovery"):
        design_anti_windup("hanus", K, G, DT)
    with pytest.raises(DesignError, match="limits"):
        model_recovery(K, G, DT, limits="rate")


def test_band_closed_form():
    # linear servo while |dc - delta| <= rate tau; ideal rate limiter: rate dt
    np.testing.assert_allclose(anti_windup_band([1.0, 2.0], 0.05, 0.01), [0.05, 0.1])
    np.testing.assert_allclose(anti_windup_band([1.0], 0.0, 0.01), [0.01])


# --- in the simulator ----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def loop(study, nps, nps_jacobians):
    """A PI attitude controller for the linear attitude model (as tests/test_metrics.py) and its plant."""
    A, B = nps_jacobians
    lin = reduce(A, B, STATE_NAMES, nps.input_names, list(ATTITUDE_STATES), study.spec["linearize"]["inputs"],
                 ["phi", "theta", "psi"])
    G = control.ss(lin.A, lin.B, lin.C, lin.D)
    Kp = 0.5 * np.linalg.pinv(lin.C @ np.linalg.pinv(lin.A - 2 * np.eye(9)) @ lin.B)
    K = control.ss(np.zeros((3, 3)), np.eye(3), -0.2 * Kp, -Kp)
    return G, K, lin


def _controller(aw):
    return LtiController(aw.Ak, aw.Bk, aw.Ck, aw.Dk, DT, name="pi", L=aw.L, anti_windup=aw.scheme,
                         aw_rate_limit=aw.limits == "angle_and_rate")


def test_no_op_when_nothing_saturates(nps, nps_trim, loop):
    # small ramps on the nonlinear vehicle: the fins never reach the angle limit or the rate band,
    # so the anti-windup loop must give bit-identical trajectories to the plain controller
    G, K, _ = loop
    plain = LtiController.from_continuous(K.A, K.B, K.C, K.D, DT, name="pi")
    mraw = _controller(model_recovery(K, G, DT, limits="angle_and_rate"))
    settings = SimulationSettings()
    for amp, same in ((0.002, True), (0.3, False)):
        sc = Scenario("aw", 25.0, study_manoeuvre(amp))
        a = simulate(nps, nps_trim.x, nps_trim.u, plain, sc, settings)
        b = simulate(nps, nps_trim.x, nps_trim.u, mraw, sc, settings)
        assert a.status == b.status == "completed"
        equal = all(np.array_equal(getattr(a, k), getattr(b, k)) for k in ("x", "fins", "commands", "measurements"))
        assert equal is same, amp
        if same:  # the copy's states stayed exactly 0; the controller's are the plain ones
            assert not np.any(b.controller_state[:, 3:])
            np.testing.assert_array_equal(b.controller_state[:, :3], a.controller_state)
        else:  # the large case really saturates (the check above is not vacuous)
            assert np.any(np.abs(b.commands - nps_trim.u[:8]) >= nps.fins.max_angle * (1 - 1e-12))


def test_recovers_the_unconstrained_loop_in_the_simulator(nps, nps_trim, loop):
    # Linear attitude plant, ideal actuator without rate limit, angle limit only: with model recovery the
    # controller state follows the unconstrained loop's (closed form above). The residual comes from the
    # simulator's RK4 first stage seeing the previous sample's fin angle (the copy is the exact ZOH model).
    G, K, lin = loop
    model = replace(nps, fins=replace(nps.fins, max_rate=np.full(nps.n_fins, np.inf)))
    settings = SimulationSettings(actuator_time_constant=0.0, plant="linear")
    sc = Scenario("big", 30.0, study_manoeuvre(0.4))
    plain = LtiController.from_continuous(K.A, K.B, K.C, K.D, DT, name="pi")
    mraw = _controller(model_recovery(K, G, DT, limits="angle"))
    lin_ab = (lin.A, lin.B)
    free = simulate(model, nps_trim.x, nps_trim.u, plain, sc, replace(settings, fin_limits=False), linear=lin_ab)
    wound = simulate(model, nps_trim.x, nps_trim.u, plain, sc, settings, linear=lin_ab)
    rec = simulate(model, nps_trim.x, nps_trim.u, mraw, sc, settings, linear=lin_ab)
    assert free.status == wound.status == rec.status == "completed"
    sat = np.any(np.abs(wound.commands - nps_trim.u[:8]) >= nps.fins.max_angle * (1 - 1e-12), axis=1)
    assert sat.mean() > 0.01  # the angle limit is really reached
    scale = np.abs(free.controller_state).max()
    err_rec = np.abs(rec.controller_state[:, :3] - free.controller_state).max() / scale
    err_plain = np.abs(wound.controller_state - free.controller_state).max() / scale
    # measured: 1.4e-6 (model recovery) against 1.5e-3 (plain, wound up)
    assert err_rec < 1e-4 and err_plain > 100 * err_rec


def test_from_artifact_round_trip(loop):
    G, K, _ = loop
    aw = model_recovery(K, G, DT, weight=2.0, limits="angle_and_rate")
    z = {"K_A": K.A, "K_B": K.B, "K_C": K.C, "K_D": K.D, "sample_time": np.array(DT), **aw.to_arrays()}
    assert set(aw.to_arrays()) == set(ARTIFACT_KEYS)
    c = LtiController.from_artifact(z)
    assert c.anti_windup == "model_recovery" and c.aw_rate_limit and c.n_states == 3 + 9
    np.testing.assert_array_equal(c.L, aw.L)
    z["aw_scheme"] = np.array("none")
    c0 = LtiController.from_artifact(z)
    assert c0.L is None and c0.n_states == 3 and c0.Lk.shape == (3, 0)


def test_bad_gain_shape_is_refused(nps, nps_trim, loop):
    G, K, _ = loop
    aw = model_recovery(K, G, DT)
    bad = LtiController(aw.Ak, aw.Bk, aw.Ck, aw.Dk, DT, L=aw.L[:, :3])
    with pytest.raises(SimulationError, match="anti-windup gain"):
        simulate(nps, nps_trim.x, nps_trim.u, bad, Scenario("s", 1.0, study_manoeuvre(0.1)))
