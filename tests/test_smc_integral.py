"""Integral action of the sliding mode controller (auvctl.design.smc_integral, the simulator's
integrators, the small-signal equivalent of analyze)."""

import control
import numpy as np
import pytest

from auvctl.analysis.input_side import fin_group
from auvctl.design.estimator import kalman_continuous, kalman_discrete
from auvctl.design.smc import design_smc
from auvctl.design.smc_integral import (
    augmented_observer_loop,
    design_smc_integral,
    integral_augmentation,
    integral_weight,
    sampled_observer_loop,
)
from auvctl.errors import DesignError
from auvctl.linearize import reduce
from auvctl.simulation.controllers import SmcController
from auvctl.simulation.runner import SimulationSettings, simulate
from auvctl.simulation.scenario import Scenario, measurement_floor, study_manoeuvre
from auvctl.stages.analyze import smc_equivalent_controller
from auvctl.vehicle.compiled import pack
from auvctl.vehicle.model import STATE_NAMES

ATT = ["phi", "theta", "psi", "u", "v", "w", "p", "q", "r"]
Q_STUDY = np.diag([100.0] * 3 + [1.0] * 6)
W_STUDY, V_STUDY = np.diag([100.0] * 3 + [10.0] * 6), 0.1 * np.eye(3)
#: the study's law (specs/study.yaml) and the example's integrator weight q_I = q omega_I^2,
#: omega_I = phi_lambda / 10 = 0.2 1/s
LAW = dict(allocation="svd", rho=0.3, delta=0.01, phi_lambda=2.0)
Q_I = [4.0, 4.0, 4.0]
DT = 0.01


def _lhp(p):
    return np.sort_complex(np.asarray(p, complex))


# --------------------------------------------------------------- closed forms and references


def test_scalar_chain_integral_pole_is_the_closed_form():
    # y' = u, x_I' = -y: the surface LQR is the scalar problem x_I' = -v (v = y the virtual
    # input) with weights q_I and q, whose closed-loop pole is -sqrt(q_I / q) (scalar LQR
    # closed form); with q_I = q omega^2 (integral_weight) it is exactly -omega.
    q, omega = 7.0, 0.3
    d = design_smc_integral([[0.0]], [[1.0]], [[1.0]], Q_integral=integral_weight([q], omega), Q=[[q]])
    assert d.n_integrators == 1
    assert d.sliding_poles.real == pytest.approx([-omega], rel=1e-9)
    # E&S sec. 3.6.3: eig(A_a + B_a L) = sliding poles u eig(Phi), Phi = -omega (default factor 1)
    assert _lhp(d.closed_loop_poles) == pytest.approx(_lhp([-omega, -omega]), abs=1e-9)


def test_double_integrator_against_control_lqr_and_chang_letov():
    # y'' = u with x = [y, v]: the sliding motion is the chain x_I' = -y, y' = v (v virtual)
    # with weights (q_I, q_y) and q_v. Reference 1: control.lqr on that chain, written by
    # hand. Reference 2: the symmetric root locus q_v s^4 - q_y s^2 + q_I = 0 (Chang-Letov).
    q_i, q_y, q_v = 4.0, 100.0, 1.0
    A, B, C = np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]])
    d = design_smc_integral(A, B, C, Q_integral=[q_i], Q=np.diag([q_y, q_v]))
    Ac, Bc = np.array([[0.0, -1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]])
    K, _, _ = control.lqr(Ac, Bc, np.diag([q_i, q_y]), [[q_v]])
    want = np.linalg.eigvals(Ac - Bc @ K)
    assert _lhp(d.sliding_poles) == pytest.approx(_lhp(want), rel=1e-8)
    roots = np.roots([q_v, 0.0, -q_y, 0.0, q_i])
    assert _lhp(d.sliding_poles) == pytest.approx(_lhp(roots[roots.real < 0]), rel=1e-8)
    # the tuning rule: q_I = q omega^2 puts the integral pole near -omega when q_I << q^2
    assert np.max(d.sliding_poles.real) == pytest.approx(-np.sqrt(q_i / q_y), rel=0.01)


def test_transmission_zero_at_the_origin_is_refused():
    # y = velocity of x' = [[0, 1], [0, -1]] x + [0, 1] u: rank [[A, B], [C, 0]] = 2 < n + p = 3
    # (by hand: the first column is zero), so the integral of y cannot be stabilised.
    A, B, C = np.array([[0.0, 1.0], [0.0, -1.0]]), np.array([[0.0], [1.0]]), np.array([[0.0, 1.0]])
    with pytest.raises(DesignError, match="transmission zero at s = 0"):
        integral_augmentation(A, B, C, keys={"integral": "design_smc.integral_action"})
    with pytest.raises(DesignError, match="design_smc.delta must be > 0 with integral action"):
        design_smc_integral(np.array([[0.0]]), [[1.0]], [[1.0]], Q_integral=[1.0], Q=[[1.0]], delta=0.0,
                            keys={"delta": "design_smc.delta"})
    with pytest.raises(DesignError, match="Q_integral must have 1 values"):
        design_smc_integral(np.array([[0.0]]), [[1.0]], [[1.0]], Q_integral=[1.0, 2.0], Q=[[1.0]])


# ------------------------------------------------------------------------- the vehicle


@pytest.fixture(scope="module")
def linear(study, nps, nps_jacobians):
    A, B = nps_jacobians
    return reduce(A, B, STATE_NAMES, nps.input_names, ATT, study.spec["linearize"]["inputs"],
                  ["phi", "theta", "psi"])


@pytest.fixture(scope="module")
def designs(linear):
    plain = design_smc(linear.A, linear.B, Q=Q_STUDY, **LAW)
    integ = design_smc_integral(linear.A, linear.B, linear.C, Q_integral=Q_I, Q=Q_STUDY, **LAW)
    return plain, integ


def _arrays(d, linear, est):
    """What the design_smc stage stores and smc_equivalent_controller reads."""
    return {"A": linear.A, "B": linear.B, "C": linear.C, "delta": d.delta, "rho": d.rho, "T_alloc": d.T_alloc,
            "L": d.L, "N": d.N, "est_L": est.L, "n_integrators": d.n_integrators}


def _small_signal_gain(d):
    return d.T_alloc @ (d.L + (d.rho / d.delta) * d.N)


def test_vehicle_integral_poles_follow_the_rule(designs):
    # q_I = 4 = 100 * 0.2^2 on attitude weights 100: three sliding poles at -0.2 (rule of
    # integral_weight, the scalar closed form above), the plain design's poles kept
    # (-10 x 3 within 0.3 %, the plant's -0.0552 unchanged: it is not controllable from the fins)
    plain, integ = designs
    p = np.sort(integ.sliding_poles.real)
    assert len(p) == 12 - 5
    assert p[-4:-1] == pytest.approx([-0.2] * 3, rel=1e-3)
    assert p[:3] == pytest.approx([-10.0] * 3, rel=3e-3)
    assert p[-1] == pytest.approx(np.max(plain.sliding_poles.real), rel=1e-6)
    assert integ.S.shape == (5, 12) and integ.law.G.shape == (21, 12)


def test_feedforward_acts_on_the_plant_states_only(linear):
    # F = -pinv(B_a) A_a on [0; x_ref]: pinv([0; B_v]) = [0, pinv(B_v)] (B_a has zero integrator
    # rows), so its plant columns are the plain design's -pinv(B_v) A and its integrator columns
    # zero; the design_smc stage stores these plant columns as law_F
    plain = design_smc(linear.A, linear.B, Q=Q_STUDY, feedforward=True, **LAW)
    integ = design_smc_integral(linear.A, linear.B, linear.C, Q_integral=Q_I, Q=Q_STUDY, feedforward=True, **LAW)
    # compared in fin coordinates (T_alloc F): the SVD may pick other signs for the virtual inputs
    Fp, Fi = plain.law.F_fins, integ.law.F_fins
    assert np.allclose(Fi[:, 3:], Fp, atol=1e-10 * np.abs(Fp).max())
    assert np.abs(Fi[:, :3]).max() < 1e-12


def test_small_signal_equivalent_has_the_integrators(designs, linear):
    plain, integ = designs
    est = kalman_continuous(linear.A, linear.B, linear.C, W=W_STUDY, V=V_STUDY)
    G = control.ss(linear.A, linear.B, linear.C, 0)
    bias = fin_group(linear.B, ATT, linear.inputs, "rudder").weights * np.radians(1.0)
    dc = {}
    for name, d in (("plain", plain), ("integral", integ)):
        K = smc_equivalent_controller(_arrays(d, linear, est))
        loop = control.feedback(G, K)  # y = G (I + K G)^-1 d: plant-input disturbance to attitude
        poles = control.poles(loop)
        assert np.max(poles.real) < 0
        # separation: the loop's poles are those of the state feedback (A_a + B_a K) and of the
        # estimator (A - L C); reference: python-control's interconnection
        ni = d.n_integrators
        aug = integral_augmentation(linear.A, linear.B, linear.C) if ni else None
        Aa, Ba = (aug.A_aug, aug.B_aug) if ni else (linear.A, linear.B)
        want = np.concatenate([np.linalg.eigvals(Aa + Ba @ _small_signal_gain(d)), est.poles])
        got = np.sort_complex(poles)
        assert np.max(np.abs(np.sort_complex(want) - got)) < 1e-5
        S = control.feedback(control.ss([], [], [], np.eye(3)), G * K)  # S_o = (I + G K)^-1
        So0 = np.linalg.svd(S(1e-7j), compute_uv=False)
        dc[name] = (control.poles(K), So0, loop.dcgain() @ bias)
    # integral action: three controller poles at s = 0 and S_o(0) = 0 (internal model principle)
    k_poles, So0, bias_dc = dc["integral"]
    assert np.sum(np.abs(k_poles) < 1e-9) == 3
    assert So0.max() < 1e-5
    # the fin-bias final value is 0 (python-control's DC gain of the small-signal loop) ...
    assert np.max(np.abs(bias_dc)) < 1e-9
    # ... where the plain law keeps -2.53 mrad of heading (analyze.yaml of the default study)
    assert dc["plain"][2][2] == pytest.approx(-0.00253, rel=0.01)
    assert dc["plain"][1].max() > 0.05  # the plain S_o(0) ~ 0.06 of issue 12


def test_sampled_loop_matrix_matches_the_recursion(designs, linear):
    # Reference: the simulator's update order written as a loop (plant ZOH, current-form Kalman,
    # u = K_x x_f + K_i x_I, forward-Euler integrator of -y), against powers of the matrix.
    _, integ = designs
    est = kalman_discrete(linear.A, linear.B, linear.C, DT, W=W_STUDY, V=V_STUDY)
    K = _small_signal_gain(integ)
    Ki, Kx = K[:, :3], K[:, 3:]
    Mbig = sampled_observer_loop(est.Ad, est.Bd, linear.C, est.M, Kx, Ki, DT)
    rng = np.random.default_rng(3)
    x, xp, xi = rng.normal(size=9) * 1e-2, np.zeros(9), rng.normal(size=3) * 1e-2
    X = np.concatenate([x, xp, xi])
    for _ in range(50):
        y = linear.C @ x
        xf = xp + est.M @ (y - linear.C @ xp)
        u = Kx @ xf + Ki @ xi
        x, xp, xi = est.Ad @ x + est.Bd @ u, est.Ad @ xf + est.Bd @ u, xi - DT * y
        X = Mbig @ X
    assert np.allclose(X, np.concatenate([x, xp, xi]), rtol=1e-10, atol=1e-14)
    assert np.max(np.abs(np.linalg.eigvals(Mbig))) < 1.0
    # the continuous observer loop matrix: its poles are A_a + B_a K and A - L C (separation)
    estc = kalman_continuous(linear.A, linear.B, linear.C, W=W_STUDY, V=V_STUDY)
    big = augmented_observer_loop(linear.A, linear.B, linear.C, Kx, Ki, estc.L)
    aug = integral_augmentation(linear.A, linear.B, linear.C)
    want = np.concatenate([np.linalg.eigvals(aug.A_aug + aug.B_aug @ K), estc.poles])
    assert np.max(np.abs(np.sort_complex(want) - np.sort_complex(np.linalg.eigvals(big)))) < 1e-5


# ---------------------------------------------------------------- nonlinear simulations


@pytest.fixture(scope="module")
def controllers(designs, linear):
    est = kalman_discrete(linear.A, linear.B, linear.C, DT, W=W_STUDY, V=V_STUDY)
    out = {}
    for name, d in zip(("plain", "integral"), designs):
        out[name] = SmcController(d.law.G, d.rho, d.delta, np.zeros((0, 9)), est.Ad, est.Bd, est.C, est.M, DT,
                                  n_integrators=d.n_integrators)
    return out


@pytest.fixture(scope="module")
def packed(nps):
    return pack(nps)


def _time_within(t, err, band=0.01):
    """First time after which |err| stays within band (0 when it never leaves it)."""
    out = np.flatnonzero(np.abs(err) > band)
    return 0.0 if out.size == 0 else float(t[min(out[-1] + 1, len(t) - 1)])


def test_fin_bias_is_integrated_away_on_the_nonlinear_vehicle(nps, nps_trim, linear, controllers, packed):
    # analyze's fin bias: 1 deg on each rudder fin, from t = 0 (the trim's fin angles shifted:
    # the controller and its estimator do not know it). Requirement (issue 12): heading error
    # back within 0.01 rad within 60 s. Expected final value 0 (internal model principle); the
    # residual at 60 s is the decay of the slow modes, required below 10 % of the plain law's
    # constant error (-3.5 mrad on the nonlinear vehicle, -2.53 mrad in the linear analysis).
    group = fin_group(linear.B, ATT, linear.inputs, "rudder")
    u = nps_trim.u.copy()
    u[:nps.n_fins] += group.weights * np.radians(1.0)
    hold = Scenario("fin_bias", 60.0, {})
    err = {}
    for name, c in controllers.items():
        res = simulate(nps, nps_trim.x, u, c, hold, packed=packed)
        assert res.status == "completed"
        err[name] = (res.t, res.attitude - res.references)
    t, e = err["integral"]
    assert _time_within(t, e[:, 2]) <= 60.0
    plain_final = abs(err["plain"][1][-1, 2])
    assert plain_final > 2e-3
    assert np.max(np.abs(e[-1])) < 0.1 * plain_final


def test_current_and_sensor_floor_on_the_nonlinear_vehicle(nps, nps_trim, controllers, packed):
    c = controllers["integral"]
    # 0.5 m/s beam current (analyze's current, scenario key current): error back within
    # 0.01 rad within 60 s and to zero (internal model principle; tolerance 1e-4 rad, the
    # measured residual is ~1e-6)
    res = simulate(nps, nps_trim.x, nps_trim.u, c, Scenario("current", 60.0, {}, current=(0.0, 0.5, 0.0)),
                   packed=packed)
    e = res.attitude - res.references
    assert res.status == "completed" and np.max(np.abs(e)) > 1e-3  # the current did disturb
    assert max(_time_within(res.t, e[:, i]) for i in range(3)) <= 60.0
    assert np.max(np.abs(e[-1])) < 1e-4
    # case C's output uncertainty y_m = (I + Delta_o) y without noise: the integrators zero the
    # MEASURED error, so the true attitude settles at (I + Delta_o)^-1 r, 0.0333 rad short per
    # channel (the sensor floor, closed form; measurement_floor)
    D = ((0.0, 0.0, 0.5), (0.0, 0.5, 0.0), (0.5, 0.0, 0.0))
    refs = study_manoeuvre(0.1)
    res = simulate(nps, nps_trim.x, nps_trim.u, c, Scenario("C_quiet", 60.0, refs, output_uncertainty=D),
                   packed=packed)
    r = np.full(3, 0.1)
    y_true = res.attitude[-1] - nps_trim.x[3:6]
    assert y_true == pytest.approx(np.linalg.solve(np.eye(3) + np.asarray(D), r), abs=5e-4)
    assert np.abs(res.attitude[-1] - res.references[-1]) == pytest.approx(
        measurement_floor({"references": refs, "output_uncertainty": D}), abs=5e-4)
    assert res.measurements[-1] == pytest.approx(r, abs=5e-4)


def test_anti_windup_rule_is_what_the_simulator_does(nps, nps_trim, controllers, packed):
    # Reference: the documented rule recomputed in numpy from the stored signals:
    # x_I+ - x_I = 0 when a fin command is at its angle limit, else
    # min(1, delta/||M e||) dt (r - y_m), e = [x_I; x_filt - x_ref]. 0.6 rad ramps saturate fins.
    c = controllers["integral"]
    res = simulate(nps, nps_trim.x, nps_trim.u, c, Scenario("big", 25.0, study_manoeuvre(0.6)), packed=packed)
    assert res.status == "completed"
    XC, Y, CMD = res.controller_state, res.measurements, res.commands
    r = res.references[:-1] - nps_trim.x[3:6]
    xp, xi = XC[:-1, :9], XC[:-1, 9:]
    xf = xp + (Y - xp @ c.C.T) @ c.M.T
    x_ref = np.zeros((len(Y), 9))
    x_ref[:, :3] = r
    Me = np.linalg.norm(np.hstack([xi, xf - x_ref]) @ c.G[16:].T, axis=1)
    kappa = np.minimum(1.0, c.delta / np.maximum(Me, 1e-300))
    at_limit = np.any(np.abs(CMD) >= nps.fins.max_angle, axis=1)
    want = np.where(at_limit[:, None], 0.0, kappa[:, None] * DT * (r - Y))
    assert np.allclose(np.diff(XC[:, 9:], axis=0), want, rtol=1e-9, atol=1e-15)
    assert at_limit.sum() > 10 and np.sum(kappa < 0.5) > 10  # both parts of the rule were exercised
