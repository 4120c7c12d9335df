"""Tests of auvctl.design.dk_iteration (D-K iteration / mu synthesis).

Benchmark: Skogestad & Postlethwaite, *Multivariable Feedback Control*, 2nd ed.,
section 8.12.4 (distillation column, DK-iteration), with the book's numbers as
printed in its own MATLAB file for that section (Sec8_124.m, companion files of
the book): wP = 0.5 (10 s + 1)/(10 s + 1e-5), wI = (s + 0.2)/(0.5 s + 1), grid
logspace(-3, 3, 61), blocks [1 1; 1 1; 2 2]; manual DK-iteration with 4th-order D
fits gives mu = 1.1798, 1.0275, 1.0207 (the book stops there: "K3"), and, iterated
further, 0.9975 after nine iterations (the published mu-Tools run: 1.0189 after three
K steps, 0.9977 after eleven); Lundstrom's hand-tuned third-order D scales give
mu_opt = 0.9740 ("about 0.974" in the book's text). mu < 1 is robust performance.
"""

import control
import numpy as np
import pytest

from auvctl.design.dk_iteration import (
    DEFAULT_LINE_SEARCH_BELOW,
    DkIterationRecord,
    dk_iteration,
    frequency_response,
)
from auvctl.design.generalized_plant import input_uncertainty_plant, mixed_sensitivity_plant
from auvctl.design.weights import (
    diagonal_weight,
    study_control_sensitivity_bound,
    study_sensitivity_bound,
)
from auvctl.errors import DesignError

MU_OPT = 0.9740  # Lundstrom's D scales, S&P sec. 8.12.4 (see module docstring)
MARGIN = 0.02    # accepted: within 2 % of mu_opt (the book's own DK: +2.4 % at K3)


def distillation():
    s = control.tf("s")
    G = control.ss(control.tf([[[87.8], [-86.4]], [[108.2], [-109.6]]],
                              [[[75, 1], [75, 1]], [[75, 1], [75, 1]]]),
                   inputs=["L", "V"], outputs=["yD", "xB"])
    wI = control.ss((s + 0.2) / (0.5 * s + 1))
    wP = control.ss((s / 2 + 0.05) / (s + 1e-6))
    return input_uncertainty_plant(G, control.append(wI, wI), control.append(wP, wP))


@pytest.fixture(scope="module")
def dk_result():
    # the library's defaults on the book's grid (D order 4, line search when the plain
    # step stalls, stop when the gains flatten)
    records = []
    res = dk_iteration(distillation(), omega=np.logspace(-3, 3, 61), progress=records.append)
    return res, records


def test_distillation_reaches_published_mu(dk_result):
    res, _ = dk_result
    # S&P first K step (D = I): mu = 1.1798 (book's MATLAB file); ours builds the
    # central controller 0.1 % above the optimal gamma.
    assert res.iterations[0].mu_upper_peak == pytest.approx(1.1798, rel=2e-3)
    # final mu upper bound (dense grid with peak refinement): robust performance
    # (mu < 1), within MARGIN of mu_opt, better than the book's plain DK after three
    # (1.0207; mu-Tools 1.0189) and nine (0.9975) steps
    assert res.mu_upper_peak < 1.0
    assert res.mu_upper_peak <= MU_OPT * (1 + MARGIN)
    assert res.mu_upper_peak < 0.9975
    # mu_opt is the best value known for this problem: a much smaller upper bound
    # would mean a broken bound, not a better controller
    assert res.mu_upper_peak >= MU_OPT * (1 - MARGIN)


def test_final_bounds_consistent_and_loop_stable(dk_result):
    res, _ = dk_result
    assert np.all(res.mu_lower <= res.mu_upper * (1 + 1e-9))
    assert res.mu_lower_peak <= res.mu_upper_peak
    assert res.mu_lower_peak >= 0.9 * res.mu_upper_peak  # bounds nearly tight here
    assert res.closed_loop_max_real_pole < 0
    # recomputed independently from the returned controller
    P = distillation()
    N = P.closed_loop(res.controller)
    assert np.max(np.linalg.eigvals(N.A).real) < 0
    from auvctl.analysis.mu import mu_upper_bound
    mu = mu_upper_bound(frequency_response(N, res.omega), res.blocks).upper
    assert np.max(mu) == pytest.approx(res.mu_upper_peak, rel=1e-6)


def test_best_controller_is_kept_and_progress_reported(dk_result):
    res, records = dk_result
    peaks = [r.mu_upper_peak for r in res.iterations]
    assert res.best_iteration == int(np.argmin(peaks))
    assert res.iterations[res.best_iteration].controller_order == res.controller_order
    # the final (dense-grid) peak is that of the best design-grid iteration
    assert res.mu_upper_peak == pytest.approx(min(peaks), rel=1e-2)
    assert len(records) == len(res.iterations)
    assert all(isinstance(r, DkIterationRecord) for r in records)
    assert [r.iteration for r in records] == list(range(len(records)))
    assert all(b.elapsed_s >= a.elapsed_s for a, b in zip(records, records[1:]))
    assert records[0].d_orders == (0, 0) and records[1].d_orders == (4, 4)
    # one D-fit record per iteration after the first, samples and fits on the grid
    assert len(res.d_fits) == len(res.iterations) - 1
    d = res.d_fits[0]
    assert d.d_samples.shape == d.d_fitted.shape == (61, 2)
    assert all(e < 0.3 for e in d.errors)


def test_stop_rule_and_line_search_follow_their_definitions(dk_result):
    # patience=1, tol=2e-3 (defaults): every iteration but the last lowered the best
    # peak by more than tol; the last did not (or max_iter was reached)
    res, _ = dk_result
    peaks = [r.mu_upper_peak for r in res.iterations]
    best = np.minimum.accumulate(peaks)
    for i in range(1, len(peaks) - 1):
        assert peaks[i] < best[i - 1] * (1 - 2e-3)
    if "tol" in res.stop_reason:
        assert peaks[-1] >= best[-2] * (1 - 2e-3)
    # one K step where the plain candidate gained at least line_search_below, the
    # line search (3 K steps) otherwise; iteration 1 has no previous D to extrapolate
    assert res.iterations[1].k_steps == 1
    for prev, r in zip(res.iterations[1:], res.iterations[2:]):
        assert r.k_steps in (1, 3)
        if r.k_steps == 1:
            assert r.d_extrapolation == 0.0
            assert prev.mu_upper_peak - r.mu_upper_peak >= DEFAULT_LINE_SEARCH_BELOW * prev.mu_upper_peak
    assert any(r.k_steps == 3 for r in res.iterations)  # the plain step stalls here


def test_plain_dk_is_the_first_candidate_only():
    # d_extrapolation=(0,): one K step per iteration; the first K step (D = I) is the
    # H-infinity optimum at 1.001 gamma_opt, mu 1.1798 in the book's MATLAB file
    res = dk_iteration(distillation(), omega=np.logspace(-3, 3, 61), max_iter=3,
                       d_extrapolation=(0.0,), tol=0.0, patience=3)
    assert [r.k_steps for r in res.iterations] == [1, 1, 1]
    assert all(r.d_extrapolation == 0.0 for r in res.iterations)
    assert res.iterations[0].mu_upper_peak == pytest.approx(1.1798, rel=2e-3)
    # plain D-K decreases; after three K steps it is near the published values
    # (mu-Tools 1.0189, the book's MATLAB file 1.0207; here 1.0301: plain D-K with these
    # D fits is slower, see the module docstring of dk_iteration)
    peaks = [r.mu_upper_peak for r in res.iterations]
    assert peaks[0] > peaks[1] > peaks[2]
    assert peaks[2] == pytest.approx(1.0207, abs=0.015)


def test_to_arrays_and_summary(dk_result):
    res, _ = dk_result
    a = res.to_arrays()
    n = len(res.iterations)
    assert a["iteration_mu_upper_peak"].shape == (n,)
    assert a["mu_upper"].shape == a["mu_lower"].shape == a["omega"].shape
    assert a["controller_A"].shape == (res.controller_order,) * 2
    assert "d_samples_1" in a and "d_fitted_1" in a
    text = res.summary()
    assert "mu upper bound" in text and "mu lower bound" in text
    assert f"{res.mu_upper_peak:.5f}" in text


def test_controller_reduction_is_verified():
    # balanced truncation of the best controller; the reduced loop is re-verified
    res = dk_iteration(distillation(), omega=np.logspace(-3, 3, 41), max_iter=2,
                       d_order=3, reduce_order=12)
    assert res.reduced and res.controller_order == 12 and res.full_order == 18
    assert res.closed_loop_max_real_pole < 0
    # truncating 6 of 18 states moves the mu peak only a little here
    assert res.mu_upper_peak == pytest.approx(res.full_order_mu_upper_peak, rel=0.05)


def test_study_structure_additive_block_smoke():
    # the study's plant shape: 3 outputs, 8 fins, blocks [[3, 8], [3, 3]]
    rng = np.random.default_rng(7)
    A = -np.diag([0.5, 1.0, 2.0, 0.3])
    G = control.ss(A, rng.normal(size=(4, 8)), rng.normal(size=(3, 4)), np.zeros((3, 8)),
                   inputs=[f"fin{i}" for i in range(8)], outputs=["phi", "theta", "psi"])
    gp = mixed_sensitivity_plant(G, diagonal_weight(study_sensitivity_bound(), 3),
                                 diagonal_weight(study_control_sensitivity_bound(), 8))
    res = dk_iteration(gp, omega=np.logspace(-2, 3, 30), max_iter=2, d_order=1,
                       d_extrapolation=(0.0,))
    K = res.controller
    assert (K.noutputs, K.ninputs) == (8, 3)
    assert K.input_labels == ["e_phi", "e_theta", "e_psi"]
    assert res.iterations[1].d_orders == (1,)
    assert res.closed_loop_max_real_pole < 0
    assert res.mu_upper_peak <= res.iterations[0].mu_upper_peak * (1 + 1e-2)


def test_dimensions_and_parameters_checked_up_front():
    gp = distillation()
    w = np.logspace(-3, 3, 20)
    with pytest.raises(DesignError, match="blocks must describe an 4x4"):
        dk_iteration(gp, blocks=[[1, 1], [2, 2]], omega=w)
    with pytest.raises(DesignError, match="omega"):
        dk_iteration(gp, omega=w[::-1])
    with pytest.raises(DesignError, match="d_order"):
        dk_iteration(gp, omega=w, d_order=7)
    with pytest.raises(DesignError, match="real"):
        dk_iteration(gp, blocks=[[-1, 0], [1, 1], [2, 2]], omega=w)
    with pytest.raises(DesignError, match="nmeas, ncon and blocks"):
        dk_iteration(gp.system, omega=w)
    with pytest.raises(DesignError, match="max_iter"):
        dk_iteration(gp, omega=w, max_iter=0)
    with pytest.raises(DesignError, match="line_search_below"):
        dk_iteration(gp, omega=w, line_search_below=-0.1)


def test_steps_within_an_iteration_are_reported():
    # step_progress: K and D steps of iteration 0, then fit, K, D of each later one; the K step's value
    # is the iteration record's gamma and the D step's its mu upper-bound peak (the same numbers, one
    # source: plain D-K without line search evaluates one candidate per iteration)
    steps, records = [], []
    dk_iteration(distillation(), omega=np.logspace(-3, 3, 31), max_iter=2, d_order=2,
                 d_extrapolation=(0.0,), progress=records.append, step_progress=steps.append)
    assert [(s.iteration, s.step) for s in steps] == [(0, "K"), (0, "D"), (1, "fit"), (1, "K"), (1, "D")]
    for rec in records:
        mine = {s.step: s.value for s in steps if s.iteration == rec.iteration}
        assert mine["K"] == pytest.approx(rec.gamma, rel=1e-12)
        assert mine["D"] == pytest.approx(rec.mu_upper_peak, rel=1e-12)
    assert all(b.elapsed_s >= a.elapsed_s for a, b in zip(steps, steps[1:]))
    with pytest.raises(DesignError, match="step_progress must be callable"):
        dk_iteration(distillation(), omega=np.logspace(-3, 3, 31), step_progress=3)


def test_line_search_candidates_are_reported_as_such():
    # Expected from the line search's definition (module docstring): iteration 1 has no previous D, so one
    # candidate (beta 0); from iteration 2 on, with line_search_below so large that no candidate is enough, every
    # exponent of d_extrapolation is tried in order; the iteration keeps the candidate with the lowest D-step peak
    steps, records = [], []
    dk_iteration(distillation(), omega=np.logspace(-3, 3, 31), max_iter=3, d_order=2, patience=5,
                 d_extrapolation=(0.0, 3.0), line_search_below=10.0, progress=records.append,
                 step_progress=steps.append)
    it1 = [(s.candidate, s.extrapolation) for s in steps if s.iteration == 1 and s.step == "K"]
    it2 = [(s.candidate, s.extrapolation) for s in steps if s.iteration == 2 and s.step == "K"]
    assert it1 == [(0, 0.0)] and it2 == [(0, 0.0), (1, 3.0)]
    rec = next(r for r in records if r.iteration == 2)
    peaks = {s.extrapolation: s.value for s in steps if s.iteration == 2 and s.step == "D"}
    assert rec.k_steps == 2 and rec.mu_upper_peak == pytest.approx(min(peaks.values()), rel=1e-12)
    assert peaks[rec.d_extrapolation] == pytest.approx(rec.mu_upper_peak, rel=1e-12)
