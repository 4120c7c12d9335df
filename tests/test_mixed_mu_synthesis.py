"""Mixed-mu synthesis with the parametric blocks and the robust-performance mu (issue 15, items 3c and 5).

The small problem: the default study's attitude model with two real parameters, hull.Nr
and hull.Nv at +/-30 % (two 1x1 real blocks), the study's mu weights. On it the
complex-block mu design (D-K on the study's additive + performance structure, two
iterations) has a near-integrator closed-loop pole that a small real change pushes
through s = 0 (robust stability margin about 0.02 of the ranges, measured).

References: brute force over the parameter box (eigenvalues of the closed loop assembled
here by hand from the LFT's perturbed (A, B) and the controller; dense directions and
bisection), the skewed-mu lower bound ``min(1 / max|delta|, sigma_max(F_u(M, delta)))`` of
every parameter set on a grid (closed form, auvctl.analysis.robust_performance), and the
LFT closed loop of auvctl.analysis.robust_margin (python-control's lft, a second
construction) for the generalized plant.
"""

import control
import numpy as np
import pytest

from auvctl.analysis.parametric import parse_parameters, study_lft
from auvctl.analysis.robust_margin import closed_loop, closed_loop_matrix, robust_stability_margin
from auvctl.analysis.robust_performance import robust_performance, rp_loop
from auvctl.design import mixed_mu
from auvctl.design.dk_iteration import dk_iteration, frequency_response
from auvctl.design.mixed_mu import mixed_mu_synthesis, parametric_plant
from auvctl.design.weights import diagonal_weight
from auvctl.errors import DesignError, SynthesisError
from auvctl.spec import load_study
from auvctl.stages import mu_weights
from auvctl.vehicle.model import build_model


@pytest.fixture(autouse=True, scope="module")
def _single_threaded_blas():
    from threadpoolctl import threadpool_limits
    with threadpool_limits(limits=1):
        yield


W_DESIGN = np.logspace(-3, 3, 16)
W_CHECK = np.logspace(-3, 3, 40)


@pytest.fixture(scope="module")
def problem():
    study = load_study("study")
    model = build_model(study.vehicle)
    params = parse_parameters([{"name": "hull.Nr", "relative": 0.3}, {"name": "hull.Nv", "relative": 0.3}], model)
    lft = study_lft(study, params)
    bS, bM = mu_weights.bounds_from_spec(study)
    Wp = diagonal_weight([bS.weight()] * 3, inputs="e", outputs="z")
    Wu = diagonal_weight([bM.weight()] * 8, inputs="u", outputs="z")
    A, B, C, D = lft.evaluate(np.zeros(2))
    G = control.ss(A, B, C, D, inputs=list(lft.inputs), outputs=list(lft.outputs))
    # the complex-block design: the study's problem (additive uncertainty + performance), D-K
    dk = dk_iteration(mu_weights.generalized_plant(G, bS, bM, 1e-4), omega=W_DESIGN, max_iter=2, d_order=2,
                      final_omega=W_CHECK)
    Kc = control.ss(dk.controller.A, dk.controller.B, dk.controller.C, dk.controller.D)
    md = mixed_mu_synthesis(lft, Wp, Wu, W_DESIGN, range_scale=1.0, max_iter=3, d_order=2, reduce=False,
                            final_omega=W_CHECK)
    Km = control.ss(md.controller.A, md.controller.B, md.controller.C, md.controller.D)
    return {"lft": lft, "Wp": Wp, "Wu": Wu, "Kc": Kc, "md": md, "Km": Km,
            "rs_c": robust_stability_margin(lft, Kc), "rs_m": robust_stability_margin(lft, Km)}


def _closed_loop_A(lft, K, delta):
    """Closed-loop state matrix by hand: x' = A x + B u, u = Ck xk + Dk (r - y), xk' = Ak xk + Bk (r - y)."""
    A, B, C, _ = lft.evaluate(delta)
    Ak, Bk, Ck, Dk = (np.asarray(m, float) for m in (K.A, K.B, K.C, K.D))
    return np.block([[A - B @ Dk @ C, B @ Ck], [-Bk @ C, Ak]])


def _brute_force_margin(lft, K, t_max, n_dirs=11):
    """min over directions on the square's boundary of the first unstable scaling (scan, then bisection
    along the best directions)."""
    ts = np.linspace(0, t_max, 81)[1:]
    g = np.linspace(-1, 1, n_dirs)
    dirs = np.array([d for a in g for d in ((1.0, a), (-1.0, a), (a, 1.0), (a, -1.0))])
    first = np.full(len(dirs), np.inf)
    for i, d in enumerate(dirs):
        As = np.stack([_closed_loop_A(lft, K, t * d) for t in ts])
        un = np.flatnonzero(np.linalg.eigvals(As).real.max(axis=1) >= 0)
        if un.size:
            first[i] = ts[un[0]]
    best = np.inf
    for i in np.argsort(first)[:4]:
        if not np.isfinite(first[i]):
            continue
        lo, hi = first[i] - ts[0], first[i]
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            stable = np.linalg.eigvals(_closed_loop_A(lft, K, mid * dirs[i])).real.max() < 0
            lo, hi = (mid, hi) if stable else (lo, mid)
        best = min(best, hi)
    return best


def test_mixed_design_margin_exceeds_complex_design(problem):
    # Not guaranteed by theory (D-K on the complex cover is a heuristic, the iterate kept is the one with
    # the lowest mixed upper bound): measured here, the mixed design's GUARANTEED margin (1 / mixed-mu upper
    # bound) is far above the complex design's destabilising set (about 8 vs 0.02 of the ranges).
    rs_c, rs_m = problem["rs_c"], problem["rs_m"]
    assert rs_m.margin_lower > rs_c.margin_upper
    assert rs_m.margin_lower > 1.0        # robustly stable over the ranges themselves
    # on the synthesis problem itself the mixed design's mixed-mu upper bound is below the complex design's
    # lower bound (the complex design evaluated with the same mixed structure)
    lft, Wp, Wu = problem["lft"], problem["Wp"], problem["Wu"]
    gp = parametric_plant(lft, Wp, Wu, range_scale=1.0)
    N = gp.closed_loop(problem["Kc"])
    cb = mixed_mu.mixed_bounds(N, mixed_mu.mixed_structure(lft), W_DESIGN, refine=False)
    assert problem["md"].bounds.upper_peak < cb.lower_peak


def test_margin_bounds_bracket_brute_force(problem):
    lft, Km, rs = problem["lft"], problem["Km"], problem["rs_m"]
    bf = _brute_force_margin(lft, Km, t_max=1.5 * rs.margin_upper)
    # the guarantee cannot exceed an actual destabilising point; the verified point is no worse than it.
    # Tolerance 1e-4: the crossing is a real pole through s = 0 next to the near-integrator, whose eigenvalue
    # is known to rounding (~1e-9 absolute in a 59-state loop) while it moves by ~1e-5 per unit of scaling,
    # so either eigenvalue bisection places the crossing to a few 1e-6 only (measured 2.6e-6 apart)
    assert rs.margin_lower <= bf * (1 + 1e-4)
    assert rs.margin_upper <= bf * (1 + 1e-4)
    # the same rounding: M(0) = D - C A^-1 B of the loop with its near-integrator (measured 9e-7 apart)
    assert rs.margin_lower <= rs.margin_upper * (1 + 1e-5)
    # two real scalars: the exact real search makes the bounds tight
    assert (rs.margin_upper - rs.margin_lower) / rs.margin_upper < 1e-3


def test_synthesis_checks_its_result(problem):
    md = problem["md"]
    # the final loop on the true plant (integrator not shifted) is stable: recomputed here from the
    # hand-assembled closed loop at the nominal parameters
    assert np.linalg.eigvals(_closed_loop_A(problem["lft"], problem["Km"], np.zeros(2))).real.max() < 0
    assert md.closed_loop_max_real_pole < 0
    b = md.bounds
    assert np.all(b.lower <= b.upper * (1 + 1e-9))
    assert b.lower_peak <= b.upper_peak * (1 + 1e-9)
    # the kept iterate has the lowest mixed upper bound among the iterates (the selection rule)
    assert md.iterate_mixed_upper_peak[md.selected_iteration] == md.iterate_mixed_upper_peak.min()
    # the complex cover bounds the mixed mu from above (a larger perturbation set)
    assert md.cover_upper_peak >= b.upper_peak * (1 - 1e-6)
    # robust stability over range_scale / peak x the ranges is implied by the RP bound (sub-structure)
    assert problem["rs_m"].margin_lower >= md.range_scale / b.upper_peak * (1 - 1e-6)


def test_parametric_plant_matches_lft_closed_loop(problem):
    # F_l(P, K) from parametric_plant against auvctl.analysis.robust_margin.closed_loop (python-control's
    # lft of a separately built interconnection): w_par -> z_par equal with the channel scaled by k;
    # w -> z_perf equals W_perf S_o, and robust_margin's e = y + v is the plant's -e for v = -w
    lft, Wp, Wu, K = problem["lft"], problem["Wp"], problem["Wu"], problem["Km"]
    k, nw = 0.7, lft.n_w
    gp = parametric_plant(lft, Wp, Wu, range_scale=k)
    N = gp.closed_loop(K)
    cl = closed_loop(lft, K, "S_o")
    w = np.array([1e-2, 0.3, 5.0])
    Nw = frequency_response(N, w)
    Cw = closed_loop_matrix(cl, w)
    # tolerance, relative to each frequency's largest entry: the loop's closed-loop pole at -3e-5 1/s
    # amplifies the rounding of either construction at low frequency (measured 5e-7 at 0.01 rad/s; an LQG
    # controller without such a pole agrees to 1e-14)
    def close(a, b):
        return np.all(np.abs(a - b).max(axis=(1, 2)) <= 1e-5 * np.abs(b).max(axis=(1, 2)))

    assert close(Nw[:, :nw, :nw], k * Cw[:, :nw, :nw])
    Wpw = frequency_response(control.ss(Wp), w)
    zi, wi = nw + 8, nw + 3
    assert close(Nw[:, zi:zi + 3, wi:wi + 3], Wpw @ Cw[:, nw:, nw:])
    assert gp.blocks.tolist() == [[1, 1], [1, 1], [3, 8], [3, 3]]


def test_rp_bounds_bracket_parameter_grid(problem):
    # skewed-mu lower bound of every parameter set delta on a grid (module docstring of
    # auvctl.analysis.robust_performance): mu(M(jw)) >= min(1 / max|delta|, sigma_max(F_u(M(jw), delta)))
    lft, Wp = problem["lft"], problem["Wp"]
    for K in (problem["Km"], problem["Kc"]):
        rp = robust_performance(lft, K, Wp, np.logspace(-3, 2, 11))
        M = rp_loop(lft, K, Wp)
        nw = lft.n_w
        ks = np.argsort(-rp.mu_upper)[:3]            # the three frequencies with the largest upper bound
        Mw = closed_loop_matrix(M, rp.omega[ks])
        g = np.linspace(-4, 4, 161)
        d = np.array([(a, b) for a in g for b in g])                     # (n, 2), two 1x1 blocks
        Dl = np.zeros((d.shape[0], 1, nw, nw))
        Dl[:, 0, 0, 0], Dl[:, 0, 1, 1] = d[:, 0], d[:, 1]
        X = np.linalg.solve(np.eye(nw) - Mw[None, :, :nw, :nw] @ Dl, np.broadcast_to(
            Mw[None, :, :nw, nw:], (d.shape[0],) + Mw[:, :nw, nw:].shape))
        F = Mw[None, :, nw:, nw:] + Mw[None, :, nw:, :nw] @ Dl @ X       # F_u(M(jw), delta): (n, nf, 3, 3)
        cap = 1.0 / np.maximum(np.abs(d).max(axis=1), 1e-12)
        best = np.minimum(cap[:, None], np.linalg.norm(F, ord=2, axis=(2, 3))).max(axis=0)
        # the upper bound lies above every such value; the verified lower bound is within the grid's
        # resolution of the best one (two real scalars: the bounds are tight)
        assert np.all(best <= rp.mu_upper[ks] * (1 + 1e-6))
        assert np.all(rp.mu_lower[ks] <= rp.mu_upper[ks] * (1 + 1e-9))
        assert np.all(best >= rp.mu_lower[ks] * (1 - 0.05))
    # RP implies RS (the parametric blocks alone are a sub-structure): RP mu >= RS mu, i.e. >= 1 / margin
    rp_c = robust_performance(lft, problem["Kc"], Wp, np.logspace(-3, 2, 11))
    assert rp_c.upper_peak >= 1.0 / problem["rs_c"].margin_upper * (1 - 1e-6)


def test_bad_input_and_failed_synthesis(problem, monkeypatch):
    lft, Wp, Wu = problem["lft"], problem["Wp"], problem["Wu"]
    with pytest.raises(DesignError, match="range_scale must be a number > 0, got -1"):
        parametric_plant(lft, Wp, Wu, range_scale=-1.0)
    with pytest.raises(DesignError, match="W_perf must be 3x3, got 8x8"):
        parametric_plant(lft, Wu, Wu)
    with pytest.raises(DesignError, match="shift must be a number > 0"):
        mixed_mu_synthesis(lft, Wp, Wu, W_DESIGN, shift=0.0)

    # a D-K iteration whose only iterate has an unstable mode (pole at +1 1/s, a closed-loop pole of any
    # loop since it drives nothing): the synthesis refuses it with a typed error
    def fake_dk(P, omega, on_iterate, **kw):
        from auvctl.design.dk_iteration import DkIterationRecord
        K = control.ss([[1.0]], np.ones((1, 3)), np.zeros((8, 1)), np.zeros((8, 3)))
        on_iterate(DkIterationRecord(0, 1.0, 1.0, 1.0, (), 0, 0.0), K)
        return None

    monkeypatch.setattr(mixed_mu, "dk_iteration", fake_dk)
    with pytest.raises(SynthesisError, match="no D-K iterate stabilises the true plant"):
        mixed_mu_synthesis(lft, Wp, Wu, W_DESIGN)


def test_reduction_checked_with_mixed_mu(problem):
    # the reduction rule (auvctl.design.mixed_mu._reduce) on the fixture's full-order design: the reduced
    # loop is stable (eigenvalues of the hand-assembled loop) and its mixed-mu upper bound, recomputed with
    # mu_frequency_response (another code path than the rule's grid evaluation), stays within the tolerance
    lft, Wp, Wu, K = problem["lft"], problem["Wp"], problem["Wu"], problem["Km"]
    gp = parametric_plant(lft, Wp, Wu, range_scale=1.0)
    A, B, C, D = lft.evaluate(np.zeros(2))
    G = control.ss(A, B, C, D)
    full = problem["md"].iterate_mixed_upper_peak[problem["md"].selected_iteration]
    Kr, summary = mixed_mu._reduce(gp, K, G, mixed_mu.cover_structure(lft), mixed_mu.mixed_structure(lft),
                                   W_DESIGN, float(full), 0.02, lambda m: None)
    assert summary["reduced"] and Kr.nstates == summary["order"] < K.nstates
    assert np.linalg.eigvals(_closed_loop_A(lft, Kr, np.zeros(2))).real.max() < 0
    b = mixed_mu.mixed_bounds(gp.closed_loop(Kr), mixed_mu.mixed_structure(lft), W_DESIGN, refine=False)
    assert b.upper_peak <= 1.02 * full * (1 + 1e-6)
