"""Controller order reduction with a mu guarantee (auvctl.design.reduction).

The controller is the H-infinity controller of the study's S/KS problem on the default
vehicle's attitude model (one K step of the mu design, 20 states). Expected values come
from closed forms of balanced reduction (the H-infinity error bound 2 sum of the discarded
Hankel singular values, Zhou, Doyle & Glover 1996, theorem 7.9, which holds for
truncation and for the singular perturbation approximation, Liu & Anderson 1989; the
singular perturbation approximation keeps the DC gain exactly) checked with
python-control's frequency response, and from an independent recomputation of the loop
(numpy eigenvalues of feedback(G K) and of the generalized loop, mu of the reduced loop).
"""

import control
import numpy as np
import pytest

from auvctl.analysis.mu import mu_frequency_response
from auvctl.design.hinf import hinf_synthesis
from auvctl.design.reduction import reduce_controller
from auvctl.errors import DesignError
from auvctl.linearize import reduce
from auvctl.simulation.runner import ATTITUDE_STATES
from auvctl.stages import design_mu as mu_stage
from auvctl.vehicle.model import STATE_NAMES

W = np.logspace(-3, 3, 200)


@pytest.fixture(scope="module")
def problem(study, nps, nps_jacobians):
    A, B = nps_jacobians
    lin = reduce(A, B, STATE_NAMES, nps.input_names, list(ATTITUDE_STATES), study.spec["linearize"]["inputs"],
                 ["phi", "theta", "psi"])
    G = control.ss(lin.A, lin.B, lin.C, lin.D)
    bS, bM = mu_stage.bounds_from_spec(study)
    P_syn = mu_stage.generalized_plant(G, bS, bM, 1e-4)
    P_true = mu_stage.generalized_plant(G, bS, bM, None)
    K = hinf_synthesis(P_syn.system, P_syn.ny, P_syn.nu).controller
    K = control.ss(K.A, K.B, K.C, K.D)
    return G, P_true, K


@pytest.fixture(scope="module")
def reduced(problem):
    # the singular perturbation method, whose DC-gain property the closed-form test checks
    G, P, K = problem
    return reduce_controller(P, K, P.blocks, W, G=G, tolerance=0.02, method="matchdc")


def test_default_truncation_keeps_a_strictly_proper_controller_strictly_proper(problem):
    # balanced truncation keeps D (ZDG sec. 7.2: Kr = (A11, B1, C1, D)); the H-infinity controller here has
    # D = 0, so the reduced one rolls off like the full one above the design grid (matchdc's feedthrough
    # raised the default study's mu upper bound to 4.09 at 1e4 rad/s)
    G, P, K = problem
    red = reduce_controller(P, K, P.blocks, W, G=G, tolerance=0.02)
    assert red.method == "truncate" and red.reduced
    np.testing.assert_allclose(red.controller.D, K.D, atol=1e-12)


def _max_re(A):
    return float(np.max(np.linalg.eigvals(A).real))


def test_reduced_loop_is_stable_and_keeps_mu(problem, reduced):
    G, P, K = problem
    r = reduced
    assert r.reduced and r.order < r.full_order == K.nstates == 20
    Kr = r.controller
    # independent stability check: the loop on the true plant (yaw integrator at 0) and the weighted loop
    assert _max_re(control.feedback(G * Kr, np.eye(3)).A) < 0
    assert _max_re(P.closed_loop(Kr).A) < 0
    # mu upper and lower bound of the reduced loop recomputed from the returned controller
    N = P.closed_loop(Kr)
    mu = mu_frequency_response(control.ss(N.A, N.B, N.C, N.D), W, P.blocks, refine=True)
    assert mu.peak_upper == pytest.approx(r.mu_upper_peak, rel=1e-9)
    assert mu.peak_upper <= 1.02 * r.full_mu_upper_peak
    assert mu.peak_lower <= mu.peak_upper * (1 + 1e-9)
    assert r.mu_lower_peak == pytest.approx(mu.peak_lower, rel=1e-6)
    Nf = P.closed_loop(K)
    full = mu_frequency_response(control.ss(Nf.A, Nf.B, Nf.C, Nf.D), W, P.blocks, refine=True)
    assert full.peak_upper == pytest.approx(r.full_mu_upper_peak, rel=1e-9)


def test_smallest_order_is_chosen(reduced):
    # every order tried before the chosen one failed the bound (or the stability) check
    assert reduced.candidates[-1].passed and reduced.candidates[-1].order == reduced.order
    assert all(not c.passed for c in reduced.candidates[:-1])
    assert [c.order for c in reduced.candidates] == list(range(1, reduced.order + 1))


def test_error_bound_and_dc_gain_match_closed_form(problem, reduced):
    # ||K - Kr||_inf <= 2 sum of the discarded Hankel singular values (ZDG theorem 7.9 / Liu & Anderson);
    # python-control's frequency response on a dense grid gives a lower estimate of the norm
    _, _, K = problem
    Kr = reduced.controller
    hsv = np.sort(np.real(control.hsvd(K)))[::-1]
    bound = 2.0 * hsv[reduced.order:].sum()
    w = np.logspace(-5, 4, 2000)
    err = control.frequency_response(K - Kr, w)
    peak = max(np.linalg.norm(err.frdata[:, :, k], 2) for k in range(w.size))
    assert 0 < peak <= bound * (1 + 1e-6)
    # the singular perturbation approximation keeps the DC gain (closed form: Kr(0) = K(0))
    np.testing.assert_allclose(control.dcgain(Kr), control.dcgain(K), rtol=1e-6, atol=1e-9 * np.abs(
        control.dcgain(K)).max())
    # the reported HSVs (SLICOT AB09AD, square-root method) against python-control's (eigenvalues of Wc Wo): the
    # product squares the HSVs, so its absolute error is about eps sigma_1^2 / sigma_i; compared where it resolves
    # them (sigma_i > 1e-5 sigma_1) to 1e-6; below, where it cannot (measured: a pair 2.0e-6, 2.0e-6 against
    # SLICOT's 3.4e-6, 8.3e-7), both are only checked to be within 1e-6 sigma_1 of each other
    big = hsv > 1e-5 * hsv[0]
    np.testing.assert_allclose(reduced.hankel_singular_values[big], hsv[big], rtol=1e-6)
    np.testing.assert_allclose(reduced.hankel_singular_values[~big], hsv[~big], rtol=0, atol=1e-6 * hsv[0])


def test_reduction_stops_where_the_bound_would_be_violated(problem, reduced):
    G, P, K = problem
    below = next(c for c in reduced.candidates if c.order == reduced.order - 1)
    # the order just below breaks the 2 % tolerance: with a looser tolerance that covers it, it is chosen
    ratio = below.mu_upper_peak_grid / reduced.full_mu_upper_peak
    assert 1.02 < ratio < 1.5
    looser = reduce_controller(P, K, P.blocks, W, G=G, tolerance=ratio - 1 + 0.01, method="matchdc")
    assert looser.order <= below.order and looser.mu_upper_peak <= (ratio + 0.01) * looser.full_mu_upper_peak
    # no order up to the one below passes the 2 % tolerance: the search stops and keeps the full controller
    capped = reduce_controller(P, K, P.blocks, W, G=G, tolerance=0.02, max_order=reduced.order - 1)
    assert not capped.reduced and capped.order == K.nstates and "full order kept" in capped.reason
    assert capped.mu_upper_peak == pytest.approx(capped.full_mu_upper_peak)


def test_truncation_is_independent_method(problem):
    # balanced truncation (AB09AD) also satisfies the bound and is exact at infinite frequency (D kept)
    G, P, K = problem
    r = reduce_controller(P, K, P.blocks, W, G=G, tolerance=0.05, method="truncate")
    assert r.reduced and r.mu_upper_peak <= 1.05 * r.full_mu_upper_peak
    np.testing.assert_array_equal(np.asarray(r.controller.D), np.asarray(K.D))


def test_bad_parameters(problem):
    G, P, K = problem
    with pytest.raises(DesignError, match="method"):
        reduce_controller(P, K, P.blocks, W, method="hankel")
    with pytest.raises(DesignError, match="tolerance"):
        reduce_controller(P, K, P.blocks, W, tolerance=-0.1)
    with pytest.raises(DesignError, match="keep_below"):
        reduce_controller(P, K, P.blocks, W, keep_below=float("nan"))


# --- the design mu stage: reduction on by default, the simulator runs the reduced controller -----------


def test_design_mu_stage_reduces_and_simulator_uses_it(tmp_path):
    import yaml

    from auvctl.pipeline import run_pipeline
    from auvctl.simulation.controllers import LtiController
    from auvctl.spec import builtin_spec_path, load_study
    from auvctl.stages import simulate as simulate_stage

    (tmp_path / "nps_auv2.yaml").write_text(builtin_spec_path("nps_auv2").read_text())
    data = yaml.safe_load(builtin_spec_path("study").read_text())
    data["design_mu"] = {"frequency": {"min": 1e-3, "max": 1e3, "points": 30}, "max_iterations": 2,
                         "patience": 1, "verification_points": 60}
    data["simulate"] = {"controllers": ["mu"], "scenarios": [{
        "name": "A", "duration": 6.0, "references": {"psi": {"kind": "ramp", "start": 1.0, "rate": 0.1,
                                                             "amplitude": 0.05}}}]}
    data.pop("campaign", None)
    (tmp_path / "study.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    out = tmp_path / "out"
    run_pipeline(load_study(tmp_path / "study.yaml"), out, only=["linearize", "design mu", "simulate"])
    s = yaml.safe_load((out / "design_mu.yaml").read_text())["summary"]
    red = s["reduction"]
    assert red["reduced"] and red["order"] == s["controller_order"] < red["full_order"] == s["full_order"]
    assert red["mu_upper_bound_peak"] <= 1.02 * red["full_mu_upper_bound_peak"]
    assert red["mu_lower_bound_peak"] <= red["mu_upper_bound_peak"] * (1 + 1e-9)
    # the stage's own verification of the reduced controller on the true plant is the reduction's number
    assert s["mu_true_plant"]["mu_upper_bound_peak"] == pytest.approx(red["mu_upper_bound_peak"], rel=1e-9)
    assert s["anti_windup"]["scheme"] == "model_recovery" and s["anti_windup"]["limits"] == "angle"
    z = np.load(out / "design_mu.npz")
    assert z["K_A"].shape == (red["order"],) * 2 and z["K_full_A"].shape == (red["full_order"],) * 2
    c = LtiController.from_artifact(z)
    assert c.anti_windup == "model_recovery" and c.n_states == red["order"] + 9  # controller + plant copy
    ctrls, _ = simulate_stage.load_controllers(out, ["mu"])
    assert ctrls[0].n_states == c.n_states
    sim = np.load(out / "simulate.npz")
    assert sim["A.mu.controller_state"].shape[1] == red["order"] + 9


def test_hankel_singular_values_of_a_non_minimal_controller_are_finite():
    # Expected: a 6-state K = T diag(...) T^-1 with 3 uncontrollable modes has the HSVs of its 3-state minimal
    # part and three zeros (closed form: an uncontrollable mode has zero Hankel singular value); the 3 nonzero ones
    # from python-control's hsvd of the diagonal realization (Gramians by Lyapunov: a second implementation).
    # control.hsvd of the similar realization gives NaN there (square roots of round-off negatives).
    from auvctl.design.reduction import _hsv
    rng = np.random.default_rng(2)
    T = rng.normal(size=(6, 6))
    A0 = np.diag(-rng.uniform(0.1, 50, 6))
    B0 = np.vstack([rng.normal(size=(3, 2)), np.zeros((3, 2))])
    C0 = rng.normal(size=(2, 6))
    K = control.ss(T @ A0 @ np.linalg.inv(T), T @ B0, C0 @ np.linalg.inv(T), np.zeros((2, 2)))
    hsv = _hsv(K, 0.0)
    ref = np.sort(control.hsvd(control.ss(A0[:3, :3], B0[:3], C0[:, :3], np.zeros((2, 2)))))[::-1]
    assert hsv.shape == (6,) and np.all(np.isfinite(hsv)) and np.all(np.diff(hsv) <= 0)
    np.testing.assert_allclose(hsv[:3], ref, rtol=1e-8)
    assert np.all(hsv[3:] <= 1e-12 * hsv[0])
