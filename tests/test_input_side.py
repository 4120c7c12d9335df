"""Input-side analysis (auvctl.analysis.input_side) against identities, closed forms and python-control.

Expected values: the algebraic identities of the loop (Skogestad & Postlethwaite 2005,
section 3.2: S_i + T_i = I, K S_o = S_i K, S_o G = G S_i); the step response of a
first-order loop with a cancelled plant pole, in closed form; the final-value theorem
(DC gain (I + G(0) K(0))^-1 G(0) d); python-control's forced_response on a uniform grid of a
closed loop built independently with control.feedback; the REMUS 100 fin geometry of
specs/remus100.yaml (vertical fins stern_top and stern_bottom).
"""

import control
import numpy as np
import pytest
import yaml
from scipy.optimize import brentq

from auvctl.analysis.input_side import (
    SETTLE_BAND_RAD,
    SLOW_TIME_CONSTANT_S,
    constant_input_response,
    disturbance_loop,
    fin_group,
    input_sensitivity,
    input_side,
    log_time_grid,
    modal_step_amplitudes,
    near_cancellations,
    time_within_band,
)
from auvctl.analysis.loops import input_loop_responses, loop_responses
from auvctl.artifacts import read_artifact
from auvctl.errors import ModelError
from auvctl.linearize import jacobians, reduce, trim
from auvctl.pipeline import run_pipeline
from auvctl.report import analysis_section
from auvctl.report.render import environment, num, render_chapter
from auvctl.report.section import RunData
from auvctl.spec import load_study
from auvctl.stages import analyze, design_smc, linearize
from auvctl.vehicle.model import STATE_NAMES, build_model

W = np.logspace(-3, 3, 200)


def _static(k):
    k = np.atleast_2d(np.asarray(k, float))
    return control.ss(np.zeros((0, 0)), np.zeros((0, k.shape[1])), np.zeros((k.shape[0], 0)), k)


def _random_loop(seed=1, n=5, ny=3, nu=4):
    """A stable random plant and an LQG-like stabilising controller (closed loop checked)."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    A -= (np.max(np.linalg.eigvals(A).real) + 0.5) * np.eye(n)
    G = control.ss(A, rng.normal(size=(n, nu)), rng.normal(size=(ny, n)), np.zeros((ny, nu)))
    Kx, _, _ = control.lqr(G.A, G.B, np.eye(n), np.eye(nu))
    L, _, _ = control.lqe(G.A, np.eye(n), G.C, np.eye(n), np.eye(ny))
    # u = -Kx xhat, xhat' = A xhat + B u + L (y - C xhat); with e = -y: u = K e
    K = control.ss(G.A - G.B @ Kx - L @ G.C, -L, -Kx, np.zeros((nu, ny)))
    assert np.max(control.feedback(G, K).poles().real) < 0
    return G, K


def test_input_identities_to_machine_precision():
    # S_i + T_i = I and K S_o = S_i K, S_o G = G S_i (push-through rule), same frequency grid
    G, K = _random_loop()
    lo, li = loop_responses(G, K, W), input_loop_responses(G, K, W)
    eye = np.eye(G.ninputs)[None]
    assert np.max(np.abs(li.Si + li.Ti - eye)) < 1e-12
    assert np.max(np.abs(lo.KS - li.Si @ _freq(K))) < 1e-12 * np.max(np.abs(lo.KS))
    assert np.max(np.abs(lo.S @ _freq(G) - li.SoG)) < 1e-12 * np.max(np.abs(li.SoG))


def _freq(sys):
    return np.moveaxis(control.frequency_response(sys, W).complex, -1, 0).reshape(len(W), sys.noutputs,
                                                                                 sys.ninputs)


def test_cancelled_slow_pole_closed_form_and_flag():
    # G = 1/(s + a), K = k (s + a)/s: L = k/s, so r -> y is k/(s + k) and shows no trace of -a,
    # but the closed-loop characteristic polynomial is (s + a)(s + k) and d -> y is
    # S_o G = s / ((s + a)(s + k)): a unit step in d gives y(t) = (e^{-a t} - e^{-k t}) / (k - a).
    # Each mode starts at amplitude 1/(k - a) (+ for -a, - for -k): fraction 1/2 each.
    a, k, d0 = 0.02, 2.0, 1.0
    G = control.ss([[-a]], [[1.0]], [[1.0]], [[0.0]])
    K = control.ss([[0.0]], [[1.0]], [[k * a]], [[k]])  # k + k a / s = k (s + a) / s
    cl = disturbance_loop(G, K)
    assert np.sort(cl.poles().real) == pytest.approx([-k, -a], rel=1e-12)
    r = constant_input_response(cl, [d0], horizons=(100.0, 3000.0), points_per_segment=401)

    def exact(t):
        return d0 * (np.exp(-a * t) - np.exp(-k * t)) / (k - a)

    assert np.max(np.abs(r.y[:, 0] - exact(r.t))) < 1e-12
    assert r.at_horizons[:, 0] == pytest.approx(exact(np.array([100.0, 3000.0])), rel=1e-9)
    assert r.final_value == pytest.approx([0.0], abs=1e-15)  # K has an integrator: S_o G(0) = 0
    # the tail leaves the 0.01 rad band where d0 e^{-a t}/(k - a) ~ 0.01 (solved on the closed form)
    t_band = brentq(lambda t: exact(t) - SETTLE_BAND_RAD, 10.0, 1000.0)
    assert r.time_within_band_s == pytest.approx(t_band, rel=1e-4)

    flags = near_cancellations(cl, {"bias": [d0]}, {"plant": G.poles()})
    assert len(flags) == 1
    f = flags[0]
    assert f.pole == pytest.approx(-a, rel=1e-10) and f.open_loop_pole == pytest.approx(-a)
    assert f.near and f.slow and f.flagged and f.visible_in == ("bias",)
    assert f.time_constant_s == pytest.approx(1 / a) and f.time_constant_s > SLOW_TIME_CONSTANT_S
    assert f.relative_distance < 1e-10
    assert f.amplitude["bias"] == pytest.approx([d0 / (k - a)], rel=1e-10)
    assert f.fraction["bias"] == pytest.approx(0.5, rel=1e-10)


def test_no_flag_without_cancellation():
    # G = 1/(s + 1), K = 1/s: s^2 + s + 1, poles -1/2 +/- j sqrt(3)/2, |p| = 1: the distance to
    # the plant pole -1 is 1 (relative 1), the time constant 2 s: nothing near, nothing slow.
    G = control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    K = control.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]])
    assert near_cancellations(disturbance_loop(G, K), {"bias": [1.0]}, {"plant": G.poles()}) == []
    # a slow plant pole that proportional feedback moves: G = 1/(s + 0.02), K = 2: pole -2.02
    G2 = control.ss([[-0.02]], [[1.0]], [[1.0]], [[0.0]])
    res = input_side(G2, _static(2.0), W, [1.0], np.zeros((1, 0)), np.zeros(0))
    assert res.near_cancellations == () and res.candidates == () and not res.slow_tail
    # and its bias response settles to the DC gain G(0)/(1 + K G(0)) = 50 / 101
    assert res.fin_bias.final_value == pytest.approx([50.0 / 101.0], rel=1e-12)


def test_bias_final_value_and_trajectory_against_python_control():
    # final value: (I + G(0) K(0))^-1 G(0) d (final-value theorem on S_o G); trajectory: python-control
    # forced_response of control.feedback(G, K) (u = d - K y) on a uniform grid
    G, K = _random_loop(seed=3)
    d = np.array([0.3, -0.1, 0.2, 0.05])
    r = constant_input_response(disturbance_loop(G, K), d, horizons=(2.0, 30.0))
    G0, K0 = G.dcgain(), K.dcgain()
    dc = np.linalg.solve(np.eye(3) + G0 @ K0, G0 @ d)
    assert r.final_value == pytest.approx(dc, rel=1e-10, abs=1e-14)
    ref = control.feedback(G, K)
    for i, h in enumerate((2.0, 30.0)):
        t = np.linspace(0.0, h, 2001)
        y = control.forced_response(ref, t, np.tile(d[:, None], (1, t.size))).outputs[:, -1]
        assert r.at_horizons[i] == pytest.approx(y, rel=1e-9, abs=1e-12)
    assert r.t[0] == 0.0 and np.all(np.diff(r.t) > 0) and 2.0 in r.t and r.t[-1] == 30.0


def test_modal_amplitudes_sum_to_minus_final_value_with_repeated_poles():
    # y(0) = 0 = y_inf + sum_c y_c(0) (D = 0): the cluster amplitudes add up to -y_inf, also for a
    # repeated eigenvalue (two identical decoupled lags, one cluster of 2) and a complex pair
    A = np.diag([-0.5, -0.5, -2.0])
    A = np.block([[A, np.zeros((3, 2))], [np.zeros((2, 3)), np.array([[-1.0, 3.0], [-3.0, -1.0]])]])
    rng = np.random.default_rng(7)
    sys = control.ss(A, rng.normal(size=(5, 2)), rng.normal(size=(3, 5)), np.zeros((3, 2)))
    u = np.array([1.0, -2.0])
    modes = modal_step_amplitudes(sys, {"u": u})
    assert [m.multiplicity for m in modes] == [2, 2, 1]  # -0.5 (twice), -1 +/- 3j, -2 (slowest first)
    total = sum(m.amplitude["u"] for m in modes)
    y_inf = -sys.C @ np.linalg.solve(sys.A, sys.B @ u)
    assert total == pytest.approx(-y_inf, rel=1e-12, abs=1e-14)


def test_sensitivity_peaks_of_a_scalar_loop():
    # G = 1/(s + 1), K = 3: S_i = (s + 1)/(s + 4) rises from 1/4 to 1 (peak at the top of the grid),
    # S_o G = 1/(s + 4): 1/4 at low frequency, its peak
    G = control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    r = input_sensitivity(G, _static(3.0), W)
    s = 1j * W
    assert r.sigma_Si[:, 0] == pytest.approx(np.abs((s + 1) / (s + 4)), rel=1e-12)
    assert r.SoG_peak == pytest.approx(abs(1 / (s[0] + 4)), rel=1e-12) and r.SoG_peak_omega == W[0]
    assert r.Si_peak_omega == W[-1]


def test_time_within_band_rules():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    assert time_within_band(t, [0.0, 0.005, 0.001, 0.0], 0.01) == 0.0  # never outside
    assert time_within_band(t, [0.0, 0.03, 0.01, 0.0], 0.01) == pytest.approx(2.0)  # crossing at t = 2
    assert np.isnan(time_within_band(t, [0.0, 0.0, 0.0, 0.02], 0.01))  # outside at the end
    assert np.isnan(time_within_band(t, [0.0, 0.0, 0.0, 0.0], 0.01, final_value=[0.5]))
    g = log_time_grid(3000.0, include=(100.0,))
    assert list(g) == [0.0, 0.01, 0.1, 1.0, 10.0, 100.0, 1000.0, 3000.0]


def test_time_within_band_first_order_loop():
    # A static plant G = 1 under the pure integral controller K = k_i / s: the input disturbance
    # reaches the output through S_o G = s / (s + k_i), so a constant d0 from t = 0 gives the
    # first-order decay y(t) = d0 exp(-k_i t) (closed form), which enters the band at
    # t = ln(d0 / band) / k_i: 16.094 s for d0 = 0.05 rad, band 0.01 rad, k_i = 0.1 1/s.
    d0, ki = 0.05, 0.1
    G = control.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[1.0]])
    K = control.ss([[0.0]], [[1.0]], [[ki]], [[0.0]])
    cl = disturbance_loop(G, K)
    assert cl.poles().real == pytest.approx([-ki], rel=1e-12)
    r = constant_input_response(cl, [d0], horizons=(100.0,), points_per_segment=401)
    assert np.max(np.abs(r.y[:, 0] - d0 * np.exp(-ki * r.t))) < 1e-12
    assert r.final_value == pytest.approx([0.0], abs=1e-15)
    # linear interpolation between grid points: within 1e-4 of the closed form on this grid
    assert r.time_within_band_s == pytest.approx(np.log(d0 / SETTLE_BAND_RAD) / ki, rel=1e-4)
    # a disturbance that never leaves the band: 0 s (the 1 deg fin bias of the studies' integral designs)
    r_small = constant_input_response(cl, [0.5 * SETTLE_BAND_RAD], horizons=(100.0,))
    assert r_small.time_within_band_s == 0.0


def test_fin_group_by_orientation_not_index():
    # columns are fins; rows v, w, q, r. A vertical aft fin: side force with the opposite yaw
    # acceleration; a vertical bow fin: same sign; a horizontal aft fin: heave and pitch same sign.
    B = np.array([[0.0, 0.2, 0.2, -0.01, 0.0],
                  [0.0, 0.0, 0.0, -0.15, 0.0],
                  [0.0, 0.0, 0.0, -0.27, 0.0],
                  [0.0, -0.2, 0.1, 0.0, 0.0]])
    names = ["tau_X", "delta_aft_upper", "delta_bow", "delta_aft_side", "delta_stuck"]
    g = fin_group(B, ["v", "w", "q", "r"], names)
    assert g.fins == ("delta_aft_upper",) and g.weights.tolist() == [0, 1, 0, 0, 0]
    e = fin_group(B, ["v", "w", "q", "r"], names, "elevator")
    assert e.fins == ("delta_aft_side",) and e.weights.tolist() == [0, 0, 0, -1, 0]  # sign: w' > 0
    assert fin_group(B, ["v", "w", "q", "r"], names, {"bow": 2.0}).weights.tolist() == [0, 0, 2, 0, 0]
    with pytest.raises(ModelError, match="no state r"):
        fin_group(B[:3], ["v", "w", "q"], names)
    with pytest.raises(ModelError, match="'nose' is not an input"):
        fin_group(B, ["v", "w", "q", "r"], names, {"nose": 1.0})
    with pytest.raises(ModelError, match="no fin of the linear model"):
        fin_group(np.zeros((4, 5)), ["v", "w", "q", "r"], names)


@pytest.fixture(scope="module")
def remus():
    study = load_study("remus100_study")
    model = build_model(study.vehicle)
    tp = trim(model, study.spec["operating_point"])
    A, B = jacobians(model, tp.x, tp.u)
    cfg = study.spec["linearize"]
    lin = reduce(A, B, STATE_NAMES, model.input_names, cfg["states"], cfg["inputs"], cfg["outputs"])
    cur = reduce(A, B, STATE_NAMES, model.input_names, cfg["states"], ["uc", "vc", "wc"], cfg["outputs"])
    return lin, cur


def test_remus100_four_fins_through_the_same_functions(remus):
    # REMUS 100 (specs/remus100.yaml): stern_top and stern_bottom have normal (0, 1, 0) at x = -0.638 m,
    # the rudder pair; stern_port/starboard the stern planes. A 3 x 4 plant: S_i is 4 x 4, S_o G 3 x 4.
    lin, cur = remus
    g = fin_group(lin.B, lin.states, lin.inputs, "rudder")
    assert g.fins == ("delta_stern_top", "delta_stern_bottom") and g.weights.tolist() == [1, 1, 0, 0]
    assert fin_group(lin.B, lin.states, lin.inputs, "elevator").fins == ("delta_stern_port",
                                                                          "delta_stern_starboard")
    G = lin.to_control()
    n = G.nstates
    Kx, _, _ = control.lqr(G.A, G.B, np.eye(n), np.eye(4))
    L, _, _ = control.lqe(G.A, np.eye(n), G.C, np.eye(n), 0.1 * np.eye(3))
    K = control.ss(G.A - G.B @ Kx - L @ G.C, -L, -Kx, np.zeros((4, 3)))
    bias = g.weights * np.radians(1.0)
    res = input_side(G, K, W, bias, cur.B, [0.0, 0.5, 0.0])
    assert res.stable
    assert res.sensitivity.sigma_Si.shape == (len(W), 4) and res.sensitivity.sigma_SoG.shape == (len(W), 3)
    li = input_loop_responses(G, K, W)
    assert np.max(np.abs(li.Si + li.Ti - np.eye(4)[None])) < 1e-12
    # final value against the DC formula on the closed loop built by control.feedback (u = d - K y)
    ref = control.feedback(G, K)
    assert res.fin_bias.final_value == pytest.approx(ref.dcgain() @ bias, rel=1e-8, abs=1e-14)
    # the LQG loop moves every plant pole: no cancellation, no slow tail
    assert not res.slow_tail and all(not c.near for c in res.candidates)


@pytest.fixture(scope="module")
def remus_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("remus") / "run"
    run_pipeline(load_study("remus100_study"), out, only=["linearize", "design smc", "analyze"])
    return out


def test_analyze_stage_on_remus100_writes_input_side_and_sizes(remus_run):
    # the stage on REMUS 100 (linearize, design smc, analyze): the RS block is 3 x 4 (3 attitude
    # outputs, 4 fins), the rudder pair is found by orientation, arrays have the plant's sizes
    out = remus_run
    doc = yaml.safe_load((out / analyze.MANIFEST).read_text())["summary"]
    smc = doc["controllers"]["smc"]
    assert smc["robust_stability"]["uncertainty_block"] == [3, 4]
    assert "full 3x4 additive" in smc["robust_stability"]["definition"] and "4x3 W_unc" in \
        smc["robust_stability"]["definition"]
    side = smc["input_side"]
    assert side["fin_bias"]["fins"] == ["delta_stern_top", "delta_stern_bottom"]
    assert set(side["fin_bias"]["error_at_s"]) == {"100", "3000"}
    z = np.load(out / "analyze.npz")
    assert z["smc.sigma_Si"].shape[1] == 4 and z["smc.sigma_SoG"].shape[1] == 3
    assert z["smc.bias_y"].shape == (z["smc.bias_t"].size, 3) and z["smc.current_y"].shape[1] == 3
    # the stored error at 3000 s is the last sample of the stored trajectory
    assert side["fin_bias"]["error_at_s"]["3000"] == pytest.approx(z["smc.bias_y"][-1].tolist())


def test_analysis_chapter_prints_the_input_side_numbers(remus_run):
    # the chapter formats what the artifact holds: the RS block size, the S_i / S_o G peaks, the
    # fin-bias errors at each horizon, one table row per candidate mode, and the stored thresholds
    arts = {m: read_artifact(remus_run / m) for m in (linearize.MANIFEST, design_smc.MANIFEST, analyze.MANIFEST)}
    run = RunData(load_study("remus100_study"), remus_run, arts)
    html, ctx = render_chapter(environment(), analysis_section.SECTION, run)
    s = arts[analyze.MANIFEST].summary
    side = s["controllers"]["smc"]["input_side"]
    assert "mu of the single full 3 x 4 block" in html and "3 x 8" not in html
    assert f">{side['sigma_max_Si_peak']:.4g} at " in html and f">{side['sigma_max_SoG_peak']:.4g} at " in html
    for h in ("100", "3000"):
        assert "[" + ", ".join(num(v, ".3g") for v in side["fin_bias"]["error_at_s"][h]) + "]" in html
    assert len(ctx["input_side"]["flags"]) == len(side["cancellation_candidates"])
    th = s["input_side_settings"]["thresholds"]
    assert f"time constant above {th['slow_time_constant_s']:g} s" in html
    assert "delta_stern_top, delta_stern_bottom" in html
