"""Tests of auvctl.design.generalized_plant."""

import control
import numpy as np
import pytest

from auvctl.design.generalized_plant import (
    input_uncertainty_plant,
    mixed_sensitivity_plant,
    shift_imaginary_axis_poles,
)
from auvctl.design.weights import (
    diagonal_weight,
    study_control_sensitivity_bound,
    study_sensitivity_bound,
)
from auvctl.errors import DesignError

FREQS = [1e-2, 0.3, 1.0, 20.0, 300.0]


def _plant(seed=1):
    rng = np.random.default_rng(seed)
    M = rng.normal(size=(5, 5))  # seeded (control.rss draws from numpy's global state)
    A = M - (np.max(np.linalg.eigvals(M).real) + 1.0) * np.eye(5)  # stable, every pole left of -1
    return control.ss(A, rng.normal(size=(5, 8)), rng.normal(size=(3, 5)),
                      np.zeros((3, 8)), inputs=[f"fin{i}" for i in range(8)],
                      outputs=["phi", "theta", "psi"])


def _freq(sys, w):
    """C (jw I - A)^-1 B + D by a dense solve (python-control's evaluation loses
    ~1e-8 relative accuracy at low frequency on these interconnections)."""
    sys = control.ss(sys)
    if sys.nstates == 0:
        return sys.D.astype(complex)
    n = sys.nstates
    return sys.C @ np.linalg.solve(1j * w * np.eye(n) - sys.A, sys.B) + sys.D


def test_lft_equals_weighted_sensitivities_computed_directly():
    # Closed form (S&P 2nd ed. sec. 3.8): with u = K e, e = w - G u,
    # F_l(P, K) = [W_perf S_o; W_unc K S_o], S_o = (I + G K)^-1.
    G = _plant()
    Wp = diagonal_weight(study_sensitivity_bound(), 3)
    Wu = diagonal_weight(study_control_sensitivity_bound(), 8)
    K = control.ss(control.tf([[[2.0, 1.0] if i == j % 3 else [0.0] for j in range(3)]
                               for i in range(8)],
                              [[[1.0, 5.0] for _ in range(3)] for _ in range(8)]))
    K = control.ss(K.A, K.B, 0.02 * K.C, 0.02 * K.D)
    gp = mixed_sensitivity_plant(G, Wp, Wu, uncertainty_channel=False)
    assert (gp.nw, gp.nu, gp.nz, gp.ny) == (3, 8, 11, 3)
    N = gp.closed_loop(K)
    assert N.input_labels == list(gp.group("w"))
    assert np.max(np.linalg.eigvals(N.A).real) < 0
    for w in FREQS:
        Gj, Kj = _freq(G, w), _freq(K, w)
        S = np.linalg.inv(np.eye(3) + Gj @ Kj)
        expected = np.vstack([_freq(Wp, w) @ S, _freq(Wu, w) @ Kj @ S])
        np.testing.assert_allclose(_freq(N, w), expected, rtol=1e-9, atol=1e-12)


def test_robust_performance_plant_columns_and_blocks():
    # Additive output uncertainty enters where w does (e = w - G u - w_unc), so the
    # w_unc columns of F_l(P, K) are the negated w columns; block structure
    # [[ny, nu], [ny, ny]] (Delta_A is 3x8, Delta_P 3x3), performance last.
    G = _plant(2)
    Wp = diagonal_weight(study_sensitivity_bound(), 3)
    Wu = diagonal_weight(study_control_sensitivity_bound(), 8)
    K = control.ss([], [], [], 1e-2 * np.ones((8, 3)))
    gp = mixed_sensitivity_plant(G, Wp, Wu)
    assert (gp.nw, gp.nu, gp.nz, gp.ny) == (6, 8, 11, 3)
    np.testing.assert_array_equal(gp.blocks, [[3, 8], [3, 3]])
    assert gp.blocks[:, 1].sum() == gp.nz and gp.blocks[:, 0].sum() == gp.nw
    N = gp.closed_loop(K)
    for w in FREQS:
        Nj = _freq(N, w)
        Gj, Kj = _freq(G, w), _freq(K, w)
        S = np.linalg.inv(np.eye(3) + Gj @ Kj)
        np.testing.assert_allclose(Nj[:, :3], -Nj[:, 3:], rtol=1e-9, atol=1e-14)
        np.testing.assert_allclose(Nj[:8, 3:], _freq(Wu, w) @ Kj @ S, rtol=1e-9)
        np.testing.assert_allclose(Nj[8:, 3:], _freq(Wp, w) @ S, rtol=1e-9)
    assert gp.controller_inputs == ("e_phi", "e_theta", "e_psi")
    assert gp.controller_outputs == tuple(f"fin{i}" for i in range(8))


def test_input_uncertainty_plant_distillation_structure():
    # S&P 2nd ed. sec. 8.12 (distillation): N = [[-W_I T_I, W_I K S],[ -W_P S G, W_P S]]
    # up to the sign of the uncertainty input (u_p = u + w_unc, e = w - G u_p).
    s = control.tf("s")
    G = control.ss(1 / (75 * s + 1) * control.tf([[[87.8], [-86.4]], [[108.2], [-109.6]]],
                                                 [[[1], [1]], [[1], [1]]]),
                   inputs=["L", "V"], outputs=["yD", "xB"])
    wI = control.ss((s + 0.2) / (0.5 * s + 1))
    wP = control.ss((s / 2 + 0.05) / (s + 1e-6))
    WI, WP = control.append(wI, wI), control.append(wP, wP)
    gp = input_uncertainty_plant(G, WI, WP)
    np.testing.assert_array_equal(gp.blocks, [[1, 1], [1, 1], [2, 2]])
    K = control.ss([], [], [], 0.01 * np.eye(2))
    N = gp.closed_loop(K)
    for w in FREQS:
        Gj, Kj = _freq(G, w), _freq(K, w)
        S = np.linalg.inv(np.eye(2) + Gj @ Kj)
        TI = Kj @ S @ Gj
        wi, wp = _freq(wI, w)[0, 0], _freq(wP, w)[0, 0]
        expected = np.block([[-wi * TI, wi * Kj @ S], [-wp * S @ Gj, wp * S]])
        np.testing.assert_allclose(_freq(N, w), expected, rtol=1e-9, atol=1e-12)


def test_dimension_errors():
    G = _plant()
    Wp = diagonal_weight(study_sensitivity_bound(), 3)
    with pytest.raises(DesignError, match="W_unc must be 8x8"):
        mixed_sensitivity_plant(G, Wp, Wp)
    with pytest.raises(DesignError, match="controller must be 8x3"):
        mixed_sensitivity_plant(G, Wp, diagonal_weight(study_control_sensitivity_bound(), 8)
                                ).closed_loop(control.ss([], [], [], np.ones((3, 8))))


def test_shift_imaginary_axis_poles_moves_only_those():
    # A yaw-like integrator (pole at 0) and a stable pole: only the former moves by
    # exactly -shift (ordered real Schur form keeps the other eigenvalues).
    A = np.array([[0.0, 1.0, 0.0], [0.0, -2.0, 0.0], [0.0, 0.0, 0.0]])
    G = control.ss(A, np.eye(3), np.eye(3), 0)
    Gs = shift_imaginary_axis_poles(G, 1e-3)
    ev = np.sort(np.linalg.eigvals(Gs.A).real)
    np.testing.assert_allclose(ev, [-2.0, -1e-3, -1e-3], atol=1e-12)


@pytest.mark.parametrize("uncertainty_channel", [False, True])
def test_input_disturbance_channel_equals_weighted_transfers_computed_directly(uncertainty_channel):
    # Closed form (S&P 2nd ed. sec. 3.8 with u_p = u + W_d d at the plant input): e = w - G (u + W_d d)
    # (- w_unc), u = K e, so e = S_o w - S_o G W_d d and u = K S_o w - K S_o G W_d d:
    # z_perf = W_perf e, z_unc = W_unc u; the w_unc columns stay the negated w columns.
    G = _plant(3)
    Wp = diagonal_weight(study_sensitivity_bound(), 3)
    Wu = diagonal_weight(study_control_sensitivity_bound(), 8)
    s = control.tf("s")
    Wd = control.ss(np.ones((8, 1)) * control.ss(0.3 * 2.0 / (s + 2.0)))   # one low-pass bias, all fins (8x1)
    Wd = control.ss(Wd.A, Wd.B, Wd.C, Wd.D)
    K = control.ss(control.tf([[[1.0, 2.0] if i % 3 == j else [0.0] for j in range(3)] for i in range(8)],
                              [[[1.0, 4.0] for _ in range(3)] for _ in range(8)]))
    K = control.ss(K.A, K.B, 0.05 * K.C, 0.05 * K.D)
    gp = mixed_sensitivity_plant(G, Wp, Wu, uncertainty_channel=uncertainty_channel, W_dist=Wd)
    ny, nd = 3, 1
    if uncertainty_channel:
        assert (gp.nw, gp.nu, gp.nz, gp.ny) == (2 * ny + nd, 8, 11, 3)
        np.testing.assert_array_equal(gp.blocks, [[3, 8], [3 + nd, 3]])  # performance sees [w; d]
    else:
        assert (gp.nw, gp.nu, gp.nz, gp.ny) == (ny + nd, 8, 11, 3)
        np.testing.assert_array_equal(gp.blocks, [[3 + nd, 11]])
    assert gp.group("d") == ("d[0]",)
    N = gp.closed_loop(K)
    assert np.max(np.linalg.eigvals(N.A).real) < 0
    for w in FREQS:
        Gj, Kj, Wdj = _freq(G, w), _freq(K, w), _freq(Wd, w)
        S = np.linalg.inv(np.eye(3) + Gj @ Kj)
        Wpj, Wuj = _freq(Wp, w), _freq(Wu, w)
        Nj = _freq(N, w)
        perf = np.hstack([Wpj @ S, -Wpj @ S @ Gj @ Wdj])
        unc = np.hstack([Wuj @ Kj @ S, -Wuj @ Kj @ S @ Gj @ Wdj])
        if uncertainty_channel:
            expected = np.vstack([np.hstack([-unc[:, :3], unc]), np.hstack([-perf[:, :3], perf])])
        else:
            expected = np.vstack([perf, unc])
        np.testing.assert_allclose(Nj, expected, rtol=1e-8, atol=1e-12)


def test_input_disturbance_weight_must_have_nu_outputs():
    G = _plant()
    Wp = diagonal_weight(study_sensitivity_bound(), 3)
    Wu = diagonal_weight(study_control_sensitivity_bound(), 8)
    with pytest.raises(DesignError, match=r"W_dist must be 8xk"):
        mixed_sensitivity_plant(G, Wp, Wu, W_dist=control.ss([], [], [], np.ones((3, 2))))
