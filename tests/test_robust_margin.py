"""Robust stability margin and worst-case gain over real parameter ranges.

References: a brute-force search of the parameter box (dense directions on the cube's
surface, eigenvalues of the closed loop assembled here by hand from the LFT's perturbed
(A, B) and the controller, scan and bisection along each direction), and, for the gain,
the peak singular value of S_o evaluated on a dense grid of parameter sets.
"""

import control
import numpy as np
import pytest

from auvctl.analysis.parametric import parse_parameters, study_lft
from auvctl.analysis.robust_margin import closed_loop, robust_stability_margin, worst_case_gain
from auvctl.errors import DesignError
from auvctl.spec import load_study
from auvctl.vehicle.model import build_model


@pytest.fixture(autouse=True, scope="module")
def _single_threaded_blas():
    # as auvctl's commands run (auvctl.threads): threaded BLAS on small matrices is slow on a busy machine
    from threadpoolctl import threadpool_limits
    with threadpool_limits(limits=1):
        yield


def _lqg(A, B, C):
    """Observer-based LQG controller u = K(s) (r - y) from python-control's lqr and lqe."""
    n = A.shape[0]
    Kx, _, _ = control.lqr(A, B, 100 * C.T @ C + np.eye(n), np.eye(B.shape[1]))
    L, _, _ = control.lqe(A, np.eye(n), C, 10 * np.eye(n), 0.1 * np.eye(C.shape[0]))
    return control.ss(A - B @ Kx - L @ C, -L, -Kx, np.zeros((B.shape[1], C.shape[0])))


@pytest.fixture(scope="module")
def case():
    # three hull coefficients with wide ranges (+/-90 %): the margin is near 1
    study = load_study("study")
    model = build_model(study.vehicle)
    params = parse_parameters([{"name": "hull.Muw", "relative": 0.9}, {"name": "hull.Zw", "relative": 0.9},
                               {"name": "hull.Muq", "relative": [-0.9, 0.6]}], model)
    lft = study_lft(study, params)
    A, B, C, _ = lft.evaluate(np.zeros(3))
    return lft, _lqg(A, B, C)


def _closed_loop_A(lft, K, delta):
    """Closed-loop state matrix assembled by hand: x' = A x + B u, u = Ck xk, xk' = Ak xk - Bk C x."""
    A, B, C, _ = lft.evaluate(delta)
    Ak, Bk, Ck = (np.asarray(m, float) for m in (K.A, K.B, K.C))
    return np.block([[A, B @ Ck], [-Bk @ C, Ak]])


def _stable(lft, K, delta):
    return np.linalg.eigvals(_closed_loop_A(lft, K, delta)).real.max() < 0


def _brute_force_margin(lft, K, faces=9, t_max=3.0):
    """min over directions on the unit cube's surface of the first unstable scaling."""
    g = np.linspace(-1, 1, faces)
    dirs = []
    for axis in range(3):
        for s in (-1.0, 1.0):
            for a in g:
                for b in g:
                    d = np.empty(3)
                    d[axis] = s
                    d[[i for i in range(3) if i != axis]] = (a, b)
                    dirs.append(d)
    best = np.inf
    ts = np.linspace(0, t_max, 121)[1:]
    for d in dirs:
        cand = ts[ts < best]
        if cand.size == 0:
            continue
        As = np.stack([_closed_loop_A(lft, K, t * d) for t in cand])
        un = np.flatnonzero(np.linalg.eigvals(As).real.max(axis=1) >= 0)
        if un.size == 0:
            continue
        hi = cand[un[0]]
        lo = hi - ts[0]
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if not _stable(lft, K, mid * d) else (mid, hi)
        best = min(best, hi)
    return best


def test_margin_bounds_bracket_brute_force(case):
    lft, K = case
    r = robust_stability_margin(lft, K)
    bf = _brute_force_margin(lft, K)
    # the guarantee cannot exceed an actual destabilising point found by brute force
    assert r.margin_lower <= bf * (1 + 1e-6)
    # the verified destabilising point is no worse than the brute force's (up to its direction grid)
    assert r.margin_upper <= bf * (1 + 1e-6)
    assert r.margin_lower <= r.margin_upper * (1 + 1e-9)
    # three scalar parameters: the exact real search makes the bounds tight
    assert (r.margin_upper - r.margin_lower) / r.margin_upper < 1e-3
    assert np.isclose(np.abs(r.destabilising_delta).max(), r.margin_upper)


def test_destabilising_set_at_the_margin(case):
    lft, K = case
    r = robust_stability_margin(lft, K)
    d = r.destabilising_delta / np.abs(r.destabilising_delta).max()
    k = r.margin_upper
    # just beyond the margin the loop is unstable, just below it stable, and stable all along
    # the direction below it (eigenvalues of the hand-assembled closed loop)
    assert not _stable(lft, K, d * k * (1 + 1e-3))
    assert _stable(lft, K, d * k * (1 - 1e-3))
    assert all(_stable(lft, K, d * t) for t in np.linspace(0, k * (1 - 1e-3), 60))
    # the physical values are the bilinear map of delta (closed form)
    for p, di in zip(lft.parameters, r.destabilising_delta):
        assert np.isclose(r.destabilising_values[p.name], p.value(di))


def test_worst_case_gain_brackets_grid_search(case):
    lft, K = case
    r = robust_stability_margin(lft, K)
    scale = 0.8 * r.margin_lower
    g = worst_case_gain(lft, K, "S_o", margin=r, scale=scale)
    assert g.nominal_gain <= g.gain_lower <= g.gain_upper * (1 + 1e-9)
    # grid search over the scaled box, S_o = (I + G K)^-1 at each set, same frequencies
    w = g.omega
    Kw = control.frequency_response(K, w).complex          # (nu, ny, nf)
    best = 0.0
    for a in np.linspace(-1, 1, 7):
        for b in np.linspace(-1, 1, 7):
            for c in np.linspace(-1, 1, 7):
                A, B, C, D = lft.evaluate(scale * np.array([a, b, c]))
                Gw = control.frequency_response(control.ss(A, B, C, D), w).complex
                L = np.einsum("ijf,jkf->fik", Gw, Kw)
                S = np.linalg.inv(np.eye(3) + L)
                best = max(best, np.linalg.norm(S, ord=2, axis=(1, 2)).max())
    assert best <= g.gain_upper * (1 + 1e-9)
    # the lower bound is an actual parameter set: its gain is reproduced, and it is near the grid's best
    A, B, C, D = lft.evaluate(g.worst_delta)
    Gw = control.frequency_response(control.ss(A, B, C, D), np.array([g.gain_lower_omega])).complex
    S = np.linalg.inv(np.eye(3) + np.einsum("ijf,jkf->fik", Gw, control.frequency_response(
        K, np.array([g.gain_lower_omega])).complex))
    assert np.isclose(np.linalg.norm(S[0], 2), g.gain_lower, rtol=1e-8)
    assert g.gain_lower >= 0.98 * best
    assert np.abs(g.worst_delta).max() <= scale * (1 + 1e-12)


def test_repeated_block_margin_is_verified():
    # all fins' lift slope is a repeated real scalar (rank 5 in the fin-force Jacobian)
    study = load_study("study")
    model = build_model(study.vehicle)
    params = parse_parameters([{"name": "fins.lift_slope", "relative": 0.9},
                               {"name": "hull.Muw", "relative": 0.9}], model)
    lft = study_lft(study, params)
    assert lft.repeats[0] > 1 and lft.repeats[1] == 1
    A, B, C, _ = lft.evaluate(np.zeros(2))
    K = _lqg(A, B, C)
    r = robust_stability_margin(lft, K, omega=np.logspace(-1.5, 1, 6), zoom=1)
    assert r.margin_lower <= r.margin_upper * (1 + 1e-9)
    d = r.destabilising_delta
    assert not _stable(lft, K, d * (1 + 1e-3)) and _stable(lft, K, d * (1 - 1e-3))


def test_controller_checks(case):
    lft, K = case
    with pytest.raises(DesignError, match="continuous-time"):
        robust_stability_margin(lft, control.c2d(K, 0.01))
    with pytest.raises(DesignError, match="must map 3 outputs to 8 inputs"):
        robust_stability_margin(lft, control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]]))
    zero = control.ss(np.zeros((0, 0)), np.zeros((0, 3)), np.zeros((8, 0)), np.zeros((8, 3)))
    sym = load_study("symmetric_study")
    unstable = study_lft(sym, parse_parameters([{"name": "hull.Kp", "relative": 0.3}], build_model(sym.vehicle)))
    with pytest.raises(DesignError, match="nominal closed loop is unstable"):
        robust_stability_margin(unstable, zero)       # the symmetric vehicle is open-loop unstable
    with pytest.raises(DesignError, match="channel must be one of"):
        closed_loop(lft, K, "S_i")
