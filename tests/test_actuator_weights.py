"""Tests of the actuator-aware mu weights (auvctl.design.actuator_weights, corner_search, stages.mu_weights)."""

import math

import control
import numpy as np
import pytest

from auvctl.design.actuator_weights import (
    ActuatorBound,
    ActuatorEnvelope,
    actuator_control_bound,
    disturbance_level,
)
from auvctl.design.corner_search import fin_demand, search_corner, subproblem_gammas
from auvctl.design.generalized_plant import mixed_sensitivity_plant
from auvctl.design.weights import AsymptoteBound, diagonal_weight
from auvctl.errors import DesignError

NPS_FINS = ActuatorEnvelope(math.radians(25.0), math.radians(40.0), 0.1, 0.1)  # specs/nps_auv2.yaml, case A


def mag(tf, w):
    return np.abs(np.squeeze(control.ss(tf)(1j * np.atleast_1d(w))))


def derivation(w, dmax, rmax, A, R, ma=1.0, mr=1.0):
    """The bound of the module docstring written out directly: the largest sinusoid a(w) = min(A, R/w)
    that obeys |r| <= A and |r'| <= R, and |M_o| a(w) <= m_a dmax, w |M_o| a(w) <= m_r rmax."""
    a = np.minimum(A, R / w)
    return np.minimum(ma * dmax / a, mr * rmax / (w * a))


@pytest.mark.parametrize("env", [NPS_FINS, ActuatorEnvelope(0.3, 0.2, 0.05, 0.4),   # L_a < L_r and L_a > L_r
                                 ActuatorEnvelope(0.4, 0.5, 0.3, 0.1)])
def test_closed_form_matches_the_derivation(env):
    b = actuator_control_bound(env, servo_time_constant=0.01, angle_margin=0.8, rate_margin=0.9)
    w = np.logspace(-4, 4, 161)
    np.testing.assert_allclose(b.closed_form(w), derivation(w, env.angle_limit, env.rate_limit, env.amplitude,
                                                            env.rate, 0.8, 0.9), rtol=1e-12)
    # levels and corners by hand: L_a = m_a dmax / A, L_r = m_r rmax / R, w_0 = R / A, w_x = w_0 L_r / L_a
    assert b.angle_level == pytest.approx(0.8 * env.angle_limit / env.amplitude, rel=1e-12)
    assert b.rate_level == pytest.approx(0.9 * env.rate_limit / env.rate, rel=1e-12)
    assert b.reference_corner == pytest.approx(env.rate / env.amplitude, rel=1e-12)
    assert b.transition_corner == pytest.approx(b.reference_corner * b.rate_level / b.angle_level, rel=1e-12)


def test_nps_numbers_and_rational_bound_follows_its_asymptotes():
    # 25 deg / 0.1 rad = 4.3633, 40 deg/s / 0.1 rad/s = 6.9813; w_0 = 1, w_x = 1.6 rad/s; roll-off 1/0.05 s
    b = actuator_control_bound(NPS_FINS, servo_time_constant=0.05)
    assert (b.angle_level, b.rate_level) == pytest.approx((math.radians(25) / 0.1, math.radians(40) / 0.1))
    assert (b.reference_corner, b.transition_corner, b.rolloff_freq) == pytest.approx((1.0, 1.6, 20.0))
    # floor: L_r (w_r / w_h) = 10^(-20/20)
    assert b.rate_level * b.rolloff_freq / b.floor_freq == pytest.approx(0.1)
    w = np.logspace(-4, 6, 401)
    err_db = 20 * np.log10(mag(b.bound(), w) / b.asymptote(w))
    # first-order corners: the rational function departs from its asymptotes by at most 3.01 dB
    # (at an isolated corner; w_0 and w_x are 0.2 decades apart and partly compensate)
    assert np.max(np.abs(err_db)) <= 3.02
    assert abs(err_db[0]) < 1e-3 and abs(err_db[-1]) < 1e-2      # exact far from the corners
    # the weight is the inverse bound and is stable, minimum phase, biproper
    W = control.ss(b.weight())
    assert np.all(np.linalg.eigvals(W.A).real < 0) and abs(W.D[0, 0]) == pytest.approx(10.0)
    np.testing.assert_allclose(mag(b.weight(), w) * mag(b.bound(), w), 1.0, rtol=1e-9)


def test_rolloff_order_slope_and_round_trip():
    b = actuator_control_bound(NPS_FINS, servo_time_constant=0.05, rolloff_order=2, floor_db=-100.0)
    w1, w2 = 1e2, 1e3  # between w_r = 20 and w_h = 20 (6.98 / 1e-5)^(1/2) = 1.67e4 rad/s
    assert b.floor_freq == pytest.approx(20 * (b.rate_level / 1e-5) ** 0.5)
    slope = 20 * np.log10(mag(b.bound(), w2) / mag(b.bound(), w1))
    # -40 dB/decade; the corners 0.7 and 1.2 decades away bend it by about 0.35 dB
    assert slope == pytest.approx(-40.0, abs=0.5)
    assert ActuatorBound.from_dict(b.to_dict()) == b


def test_bad_envelopes_and_margins_are_rejected():
    with pytest.raises(DesignError, match="amplitude"):
        ActuatorEnvelope(0.4, 0.7, 0.0, 0.1)
    with pytest.raises(DesignError, match=r"angle_margin must lie in \(0, 1\]"):
        actuator_control_bound(NPS_FINS, angle_margin=1.5)
    # a servo slower than the references: the roll-off would start below w_x
    with pytest.raises(DesignError, match="servo is too slow"):
        actuator_control_bound(NPS_FINS, servo_time_constant=2.0)
    assert disturbance_level(math.radians(1.0), 0.1) == pytest.approx(math.radians(1.0) / 0.1)


def _first_order(a, b):
    G = control.ss(control.tf([b], [1.0, -a]), inputs=["u0"], outputs=["y0"])
    one = control.ss([], [], [], [[1.0]])
    return mixed_sensitivity_plant(G, one, one, uncertainty_channel=False)


@pytest.mark.parametrize("a, b", [(1.0, 1.0), (0.5, 2.0), (2.0, 1.0)])
def test_subproblem_gammas_against_closed_forms(a, b):
    # G = b / (s - a), unit weights. KS alone: the least control effort that stabilises,
    # inf ||K S||_inf = 2 a / |b| for one unstable pole (Glover 1986, robust stabilisation for
    # additive uncertainty: 1 / (the smallest Hankel singular value of the mirrored unstable part));
    # S alone: |S(j inf)| = 1 for a strictly proper plant, reached (minimum phase): 1.
    g = subproblem_gammas(_first_order(a, b), combos=(("S",), ("KS",), ("S", "KS")))
    assert g["KS"] == pytest.approx(2 * a / b, rel=1e-3)
    assert g["S"] == pytest.approx(1.0, rel=1e-3)
    # adding a bound can only raise the optimum
    assert g["S+KS"] >= max(g["S"], g["KS"]) * (1 - 1e-4)


def test_search_corner_agrees_with_a_sweep():
    # the gamma rule on a stable SISO plant: bisection against a dense sweep of the same predicate
    G = control.ss(control.tf([1.0], [1.0, 1.0, 0.5]), inputs=["u0"], outputs=["y0"])
    Wu = control.ss(control.tf([1.0, 1.0], [1.0, 10.0]))  # bound 10 at low frequency, 1 at high

    def make(w):
        Wp = diagonal_weight(AsymptoteBound(w, 6.0, 20.0, -40.0), 1)
        return mixed_sensitivity_plant(G, Wp, Wu, uncertainty_channel=False)

    res = search_corner(make, rule="gamma", lo=0.01, hi=100.0, rel_tol=0.01)
    from auvctl.design.hinf import hinf_synthesis
    sweep = np.logspace(-2, 2, 41)
    ok = [w for w in sweep if hinf_synthesis(make(w).system, 1, 1).gamma_opt <= 1.0]
    assert ok and max(ok) <= res.corner * 1.01
    bad = [w for w in sweep if w > res.corner * 1.02]
    assert all(hinf_synthesis(make(w).system, 1, 1).gamma_opt > 1.0 for w in bad[:3])
    assert all(p.passed == (p.gamma <= 1.0) for p in res.points)


def test_search_corner_separate_rate_margin():
    # fin_demand rule with a demand that is known in closed form: angle ratio w/10, rate ratio w/5 of
    # the corner w tried (a stand-in FinDemand). The largest passing corner is then
    # min(m_angle * 10, m_rate * 5): 4.5 rad/s with one margin of 0.9 (the rate binds), 6 rad/s with
    # the rate margin 1.2 (still the rate), 9 rad/s with the rate margin 2 (now the angle binds).
    from auvctl.design.corner_search import FinDemand
    G = control.ss(control.tf([1.0], [1.0, 1.0, 0.5]), inputs=["u0"], outputs=["y0"])
    Wu = control.ss(control.tf([1.0, 1.0], [1.0, 10.0]))
    tried = []

    def make(w):
        tried.append(w)
        return mixed_sensitivity_plant(G, diagonal_weight(AsymptoteBound(w, 6.0, 20.0, -40.0), 1), Wu,
                                       uncertainty_channel=False)

    def demand(K):
        w = tried[-1]
        return FinDemand(0.0, 0.0, w / 10.0, w / 5.0, np.zeros(1))

    for rate_margin, expected in ((None, 4.5), (1.2, 6.0), (2.0, 9.0)):
        res = search_corner(make, rule="fin_demand", lo=0.1, hi=100.0, rel_tol=0.005, demand=demand,
                            demand_margin=0.9, rate_demand_margin=rate_margin)
        assert res.corner == pytest.approx(expected, rel=0.006) and res.corner <= expected
        assert all(p.passed == (p.angle_ratio <= 0.9 and p.rate_ratio <= (rate_margin or 0.9))
                   for p in res.points)
    with pytest.raises(DesignError, match="rate_demand_margin must be a finite number > 0, got -1"):
        search_corner(make, rule="fin_demand", lo=0.1, hi=100.0, demand=demand, rate_demand_margin=-1.0)


def test_fin_demand_of_a_static_gain_on_a_first_order_plant():
    # G = 1/(s+1), K = k, no servo: fin u = k (r - y); for a step of size A the peak fin is k A at t = 0+
    # and, for a ramp r = R t (t <= T), the fin rate at 0+ is k R (closed loop y' = -(1+k) y + k r).
    G = control.ss(control.tf([1.0], [1.0, 1.0]))
    K = control.ss([], [], [], [[3.0]])
    t = np.arange(0.0, 5.0, 1e-3)
    r = np.clip(0.2 * t, 0, 0.1)[None, :]
    d = fin_demand(G, K, r, t, angle_limits=[1.0], rate_limits=[1.0])
    # u(t) = k (r - y) with y in closed form (_y); u' = k (r' - y') peaks at 0+: k R
    assert d.peak_rate == pytest.approx(3.0 * 0.2, rel=2e-2)
    assert d.peak_angle == pytest.approx(np.max(np.abs(3.0 * (r[0] - _y(t)))), rel=1e-6)
    assert d.angle_ratio == d.peak_angle and d.rate_ratio == d.peak_rate   # limits of 1
    np.testing.assert_allclose(d.iae, [np.trapezoid(np.abs(_y(t) - r[0]), t)], rtol=1e-6)


def _y(t, k=3.0, R=0.2, T=0.5):
    """Closed form of y for G = 1/(s+1), K = k, r = R min(t, T) (superposition of two ramps)."""
    a = 1.0 + k

    def ramp(tt):
        tt = np.maximum(tt, 0.0)
        return k * R / a * (tt - (1 - np.exp(-a * tt)) / a)
    return ramp(t) - ramp(t - T)


@pytest.fixture(scope="module")
def variant(tmp_path_factory):
    """The study_actuator_aware weights and a short D-K design on the default vehicle's linear model."""
    from auvctl.design.dk_iteration import dk_iteration
    from auvctl.artifacts import read_artifact
    from auvctl.spec import load_study
    from auvctl.stages import design_mu, linearize, mu_weights

    study = load_study("study_actuator_aware")
    out = tmp_path_factory.mktemp("aa")
    G = design_mu.plant_from_artifact(read_artifact(linearize.run(study, out), kind=linearize.KIND))
    dw = mu_weights.design_weights(study, G)
    P = mu_weights.generalized_plant(G, dw.bound_S, dw.bound_M, study.spec["design_mu"]["integrator_shift"],
                                     dw.dist_level)
    res = dk_iteration(P, omega=np.logspace(-3, 3, 30), max_iter=2, d_extrapolation=(0.0,),
                       final_omega=np.logspace(-3, 3, 60))
    return study, G, dw, res.controller


def test_variant_weights_are_the_derived_ones(variant):
    study, G, dw, _ = variant
    assert dw.option == "actuator_aware"
    assert dw.bound_M.angle_level == pytest.approx(math.radians(25) / 0.1)   # specs/nps_auv2.yaml fins, case A
    assert dw.bound_M.rolloff_freq == pytest.approx(1 / 0.05)               # simulate.actuator_time_constant
    assert dw.dist_level == pytest.approx(math.radians(0.5) / 0.1)          # fin_bias_deg 0.5, case A amplitude
    d = dw.derivation
    # the margins of specs/study_actuator_aware.yaml: 0.9 of the angle limit, 1.2 of the rate limit
    assert d["margins"]["demand"] == 0.9 and d["margins"]["rate_demand"] == 1.2
    assert d["corner_rule"] == "fin_demand" and d["corner_fin_demand"]["fin_rate_ratio"] <= 1.2
    assert d["corner_fin_demand"]["fin_angle_ratio"] <= 0.9
    # the chosen corner passed, the next evaluated one above it failed (bisection bracket)
    above = [p for p in d["corner_points"] if p["corner_rad_s"] > d["corner_rad_s"]]
    assert above and not any(p["passed"] for p in above)
    assert dw.bound_S.corner_freq == pytest.approx(d["corner_rad_s"])
    # the manifest record rebuilds the same weights (what analyze uses)
    from auvctl.stages import mu_weights
    back = mu_weights.weights_from_summary(dw.summary(study.spec["design_mu"]))
    assert back.bound_M == dw.bound_M and back.bound_S == dw.bound_S and back.dist_level == dw.dist_level


def test_variant_design_rejects_a_constant_fin_bias(variant):
    _, G, _, K = variant
    from auvctl.analysis.input_side import fin_group
    from auvctl.stages.analyze import FIN_BIAS_DEG, FIN_BIAS_GROUP
    B = control.ss(G).B
    grp = fin_group(B, ["phi", "theta", "psi", "u", "v", "w", "p", "q", "r"], list(G.input_labels), FIN_BIAS_GROUP)
    bias = grp.weights * math.radians(FIN_BIAS_DEG)
    # y = S_o G d: the plant with the controller in negative feedback, input at the plant input
    loop = control.feedback(G, K)
    assert np.max(loop.poles().real) < 0
    t = np.linspace(0.0, 200.0, 4001)
    y = control.forced_response(loop, t, np.tile(bias[:, None], (1, t.size))).outputs
    late = t >= 60.0
    assert np.max(np.abs(y[:, late])) <= 0.01          # every attitude error within 0.01 rad after 60 s
    # the final value against the DC gain of the loop (independent of the time integration)
    dc = control.dcgain(loop) @ bias
    assert np.max(np.abs(dc)) <= 1e-3                   # integral action: S_o(0) is at the -60 dB floor
    np.testing.assert_allclose(y[:, -1], dc, atol=2e-4)
