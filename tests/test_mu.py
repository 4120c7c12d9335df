"""Structured singular value bounds (auvctl.analysis.mu).

Sources of the expected values are given test by test: closed forms
(Packard & Doyle, "The complex structured singular value", Automatica 29(1)
1993), SLICOT AB13MD through slycot, the AB13MD
documentation example, and Skogestad & Postlethwaite, *Multivariable
Feedback Control*, 2nd ed., Table 8.1 / the book's script Fig8_15.m.
"""

import numpy as np
import pytest
import slycot
import control

from auvctl.analysis.mu import (
    BlockStructure, MuError, mu_frequency_response, mu_lower_bound, mu_upper_bound)

RNG_SEED = 20240601


def crandn(rng, *shape):
    return rng.standard_normal(shape) + 1j * rng.standard_normal(shape)


def check_perturbation(M, lb, bs, tol=1e-8):
    """det(I - M Delta) = 0 and sigma_max(Delta) = 1 / lower where lower > 0."""
    M = np.asarray(M).reshape((-1,) + bs.m_shape)
    for k in np.flatnonzero(lb.lower > 0):
        D = lb.delta[k]
        sv = np.linalg.svd(np.eye(M.shape[1]) - M[k] @ D, compute_uv=False)
        assert sv[-1] <= tol * (1 + np.linalg.norm(M[k], 2) * np.linalg.norm(D, 2))
        assert np.linalg.norm(D, 2) == pytest.approx(1 / lb.lower[k], rel=1e-9)
        assert bs.structure_error(D) <= 1e-9 * np.linalg.norm(D, 2)
        # scale-free certificate on the D-balanced matrix (tests/test_mu_lower.py)
        assert lb.residual[k] <= 1e-8 and lb.status[k] == "verified"


def lmi_residual(M, ub):
    """Largest eigenvalue of M^H Dl^2 M + j(GM - M^H G^H) - upper^2 Dr^2, relative."""
    M = np.asarray(M).reshape((-1,) + ub.D_left.shape[1:2] + ub.D_right.shape[2:])
    MH = np.conj(np.swapaxes(M, 1, 2))
    Dl2, Dr2 = ub.D_left @ ub.D_left, ub.D_right @ ub.D_right
    GM = ub.G @ M
    A = MH @ Dl2 @ M + 1j * (GM - np.conj(np.swapaxes(GM, 1, 2))) \
        - ub.upper[:, None, None] ** 2 * Dr2
    scale = ub.upper ** 2 * np.linalg.eigvalsh(Dr2)[:, -1] + 1e-300
    return np.linalg.eigvalsh(A)[:, -1] / scale


# ------------------------------------------------------------ closed forms
def test_single_full_block_is_max_singular_value():
    # Packard & Doyle 1993: Delta = C^{m x n} (one full block) -> mu = sigma_max
    rng = np.random.default_rng(RNG_SEED)
    for shape, desc in [((4, 4), [[4, 4]]), ((3, 5), [[5, 3]])]:
        M = crandn(rng, 10, *shape)
        smax = np.linalg.norm(M, 2, axis=(1, 2))
        ub, lb = mu_upper_bound(M, desc), mu_lower_bound(M, desc)
        np.testing.assert_allclose(ub.upper, smax, rtol=1e-12)
        np.testing.assert_allclose(lb.lower, smax, rtol=1e-9)
        check_perturbation(M, lb, BlockStructure.coerce(desc))


def test_repeated_complex_scalar_is_spectral_radius():
    # Packard & Doyle 1993: Delta = {delta I} -> mu = rho(M)
    rng = np.random.default_rng(RNG_SEED + 1)
    M = crandn(rng, 12, 4, 4)
    rho = np.abs(np.linalg.eigvals(M)).max(axis=1)
    ub, lb = mu_upper_bound(M, [[4, 0]]), mu_lower_bound(M, [[4, 0]])
    np.testing.assert_allclose(ub.upper, rho, rtol=1e-6)
    np.testing.assert_allclose(lb.lower, rho, rtol=1e-9)
    check_perturbation(M, lb, BlockStructure.coerce([[4, 0]]))


def test_rank_one_closed_form():
    # Rank-one M = a b^H: mu = sum_i |a_i| |b_i| for scalar blocks and
    # sum_i ||a_i|| ||b_i|| for full blocks (Young, Newlin & Doyle; Packard &
    # Doyle 1993), and the D upper bound is exact.
    rng = np.random.default_rng(RNG_SEED + 2)
    a, b = crandn(rng, 8, 5), crandn(rng, 8, 5)
    M = a[:, :, None] * np.conj(b[:, None, :])
    exact = np.sum(np.abs(a * b), axis=1)
    ub, lb = mu_upper_bound(M, [[1, 1]] * 5), mu_lower_bound(M, [[1, 1]] * 5)
    np.testing.assert_allclose(ub.upper, exact, rtol=1e-6)
    np.testing.assert_allclose(lb.lower, exact, rtol=1e-6)
    # full blocks: rows (a side) 2,3 ; columns (b side) 2,3
    exact = (np.linalg.norm(a[:, :2], axis=1) * np.linalg.norm(b[:, :2], axis=1)
             + np.linalg.norm(a[:, 2:], axis=1) * np.linalg.norm(b[:, 2:], axis=1))
    ub, lb = mu_upper_bound(M, [[2, 2], [3, 3]]), mu_lower_bound(M, [[2, 2], [3, 3]])
    np.testing.assert_allclose(ub.upper, exact, rtol=1e-6)
    np.testing.assert_allclose(lb.lower, exact, rtol=1e-6)


def test_diagonal_and_triangular_matrices():
    rng = np.random.default_rng(RNG_SEED + 3)
    d = crandn(rng, 6, 4)
    # diagonal M, scalar blocks: det(I - M Delta) = prod(1 - m_i delta_i) -> mu = max |m_i|
    M = np.zeros((6, 4, 4), complex)
    M[:, range(4), range(4)] = d
    ub, lb = mu_upper_bound(M, [[1, 1]] * 4), mu_lower_bound(M, [[1, 1]] * 4)
    np.testing.assert_allclose(ub.upper, np.abs(d).max(axis=1), rtol=1e-10)
    np.testing.assert_allclose(lb.lower, np.abs(d).max(axis=1), rtol=1e-10)
    # decoupled blocks carry no information: their scalings stay at 1
    np.testing.assert_allclose(ub.d_scalars, 1.0, rtol=1e-6)
    # triangular M, scalar blocks: det(I - M Delta) = prod(1 - m_ii delta_i)
    # -> mu = max |m_ii|; the D bound only approaches it (D -> infinity)
    T = np.triu(crandn(rng, 6, 4, 4))
    exact = np.abs(np.diagonal(T, axis1=1, axis2=2)).max(axis=1)
    ub, lb = mu_upper_bound(T, [[1, 1]] * 4), mu_lower_bound(T, [[1, 1]] * 4)
    np.testing.assert_allclose(ub.upper, exact, rtol=1e-5)
    np.testing.assert_allclose(lb.lower, exact, rtol=1e-9)


def test_real_scalar_closed_forms():
    # 1x1 M = m, real delta: det(1 - m delta) = 0 needs delta = 1/m real, so
    # mu = |m| if m is real and 0 otherwise (Packard & Doyle 1993).
    M = np.array([[[2.5]], [[-0.7]], [[1.0 + 0.5j]], [[0.3j]]])
    ub, lb = mu_upper_bound(M, [[-1, 0]]), mu_lower_bound(M, [[-1, 0]])
    np.testing.assert_allclose(ub.upper, [2.5, 0.7, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(lb.lower, [2.5, 0.7, 0.0, 0.0], atol=1e-12)
    # repeated real scalar delta I: mu = largest |real eigenvalue| of M
    rng = np.random.default_rng(RNG_SEED + 4)
    R = rng.standard_normal((10, 3, 3)) + 0j
    ev = np.linalg.eigvals(R)
    rho_r = np.where(np.abs(ev.imag) < 1e-12, np.abs(ev.real), 0).max(axis=1)
    lb = mu_lower_bound(R, [[-3, 0]])
    ub = mu_upper_bound(R, [[-3, 0]])
    np.testing.assert_allclose(lb.lower, rho_r, rtol=1e-9)
    assert np.all(ub.upper >= lb.lower * (1 - 1e-9))


# ------------------------------------------------------------ against SLICOT
AB13MD_CASES = [
    # (MATLAB description, slycot nblock, slycot itype)  itype 2 complex, 1 real
    ([[1, 1]] * 4, [1, 1, 1, 1], [2, 2, 2, 2]),
    ([[2, 2], [1, 1], [3, 3]], [2, 1, 3], [2, 2, 2]),
    ([[-1, 0], [1, 1], [-1, 0], [2, 2]], [1, 1, 1, 2], [1, 2, 1, 2]),
]


@pytest.mark.parametrize("desc, nblock, itype", AB13MD_CASES)
def test_upper_bound_against_slicot_ab13md(desc, nblock, itype):
    # Both are valid upper bounds of the same (Fan-Tits-Doyle) D,G bound; we
    # require auvctl's to be within 1e-4 of AB13MD or lower, and check our own
    # certificate (the LMI) and the lower bound <= upper ordering.
    rng = np.random.default_rng(RNG_SEED + 5)
    n = sum(nblock)
    M = crandn(rng, 25, n, n)
    ub = mu_upper_bound(M, desc)
    ab = np.array([slycot.ab13md(M[k], np.array(nblock), np.array(itype))[0]
                   for k in range(M.shape[0])])
    assert np.all(ub.upper <= ab * (1 + 1e-4))
    # not trivially lower either: AB13MD solves the same problem to ~1e-5 here
    assert np.all(ub.upper >= ab * (1 - 1e-2))
    assert np.all(lmi_residual(M, ub) <= 1e-7)
    lb = mu_lower_bound(M, desc, upper=ub)
    assert np.all(lb.lower <= ub.upper * (1 + 1e-9))


def test_nonsquare_full_blocks_against_padded_ab13md():
    # A k1 x k2 full block is equivalent to a square max(k1,k2) block with M
    # padded by zero rows/columns (the D scaling is a scalar): compare with
    # AB13MD on the padded matrix. Structure [[4 2], [3 3]]: M is 5 x 7.
    rng = np.random.default_rng(RNG_SEED + 6)
    M = crandn(rng, 15, 5, 7)
    ub = mu_upper_bound(M, [[4, 2], [3, 3]])
    Mp = np.zeros((15, 7, 7), complex)
    Mp[:, [0, 1, 4, 5, 6], :] = M           # block 1 rows 0..1 -> 0..3 (2 zero rows)
    ab = np.array([slycot.ab13md(Mp[k], np.array([4, 3]), np.array([2, 2]))[0]
                   for k in range(15)])
    np.testing.assert_allclose(ub.upper, ab, rtol=1e-4)
    # scalings reproduce the bound: sigma_max(D_l M D_r^-1) = upper
    s = np.linalg.norm(ub.D_left @ M @ np.linalg.inv(ub.D_right), 2, axis=(1, 2))
    np.testing.assert_allclose(s, ub.upper, rtol=1e-9)
    assert ub.d_scalars.shape == (15, 2)
    np.testing.assert_allclose(ub.d_scalars[:, -1], 1.0)
    np.testing.assert_allclose(ub.D_left[:, 0, 0], ub.d_scalars[:, 0], rtol=1e-12)
    np.testing.assert_allclose(ub.D_right[:, 3, 3], ub.d_scalars[:, 0], rtol=1e-12)


def test_slicot_ab13md_documentation_example():
    # SLICOT AB13MD documentation example (mixed: blocks 1,1,2,1,1 with types
    # real, real, complex, complex, complex): published bound 0.4174753408D+02.
    rows = [[-1 + 6j, 2 - 3j, 3 + 8j, 3 + 8j, -5 - 9j, -6 + 2j],
            [4 + 2j, -2 + 5j, -6 - 7j, -4 + 11j, 8 - 7j, 12 - 1j],
            [5 - 4j, -4 - 8j, 1 - 3j, -6 + 14j, 2 - 5j, 4 + 16j]]
    Z = np.array(rows * 2)
    desc = [[-1, 0], [-1, 0], [2, 2], [1, 1], [1, 1]]
    ub = mu_upper_bound(Z, desc)
    assert ub.upper[0] == pytest.approx(41.74753408, rel=1e-7)
    lb = mu_lower_bound(Z, desc, upper=ub)
    assert 0.99 * ub.upper[0] <= lb.lower[0] <= ub.upper[0]
    check_perturbation(Z, lb, BlockStructure.coerce(desc))


# ------------------------------------------------------------ equality cases
@pytest.mark.parametrize("desc, shape", [
    ([[1, 1]] * 3, (3, 3)),                 # F = 3
    ([[2, 2], [1, 1], [3, 3]], (6, 6)),     # F = 3
    ([[2, 0], [2, 2]], (4, 4)),             # S = 1, F = 1
    ([[8, 3], [3, 3]], (6, 11)),            # F = 2, non-square (D-K case)
])
def test_mu_equals_d_bound_when_2S_plus_F_at_most_3(desc, shape):
    # Packard & Doyle 1993: for complex structures with 2S + F <= 3
    # mu equals its D upper bound, so the verified lower bound must reach it.
    rng = np.random.default_rng(RNG_SEED + 7)
    M = crandn(rng, 20, *shape)
    ub = mu_upper_bound(M, desc)
    lb = mu_lower_bound(M, desc, upper=ub)
    assert np.all(lb.lower >= ub.upper * (1 - 1e-3))
    assert np.all(lb.lower <= ub.upper * (1 + 1e-9))
    check_perturbation(M, lb, BlockStructure.coerce(desc))


# ------------------------------------------------------------ ordering / checks
@pytest.mark.parametrize("desc, shape", [
    ([[1, 1]] * 4, (4, 4)),
    ([[1, 1]] * 6, (6, 6)),
    ([[2, 0], [1, 1], [2, 3]], (6, 5)),
    ([[-1, 0], [1, 1], [-1, 0], [2, 2]], (5, 5)),
    ([[-2, 0], [2, 2]], (4, 4)),
    ([[-1, 0], [-1, 0], [-1, 0]], (3, 3)),
])
def test_lower_never_exceeds_upper_and_perturbation_is_verified(desc, shape):
    # mu lower bound <= mu <= upper bound by definition; the perturbation
    # is checked on its own: structure, norm 1/lower, det(I - M Delta) = 0.
    rng = np.random.default_rng(RNG_SEED + 8)
    bs = BlockStructure.coerce(desc)
    M = crandn(rng, 30, *shape)
    ub = mu_upper_bound(M, bs)
    lb = mu_lower_bound(M, bs, upper=ub)
    assert np.all(lb.lower <= ub.upper * (1 + 1e-9))
    assert np.all(lb.verified == (lb.lower > 0))
    check_perturbation(M, lb, bs)
    assert np.all(lmi_residual(M, ub) <= 1e-7)


def test_dimension_errors_are_clear():
    with pytest.raises(MuError, match=r"must be 6x11 .*got 11x6"):
        mu_upper_bound(np.zeros((11, 6)), [[8, 3], [3, 3]])
    with pytest.raises(MuError, match=r"must be 6x11"):
        mu_lower_bound(np.zeros((4, 6, 6)), [[8, 3], [3, 3]])
    with pytest.raises(MuError, match="row 1"):
        mu_upper_bound(np.zeros((2, 2)), [[1, 1], [0, 0]])
    with pytest.raises(MuError, match="nf = len"):
        mu_frequency_response(np.zeros((5, 2, 2)), np.logspace(0, 1, 4), [[1, 1], [1, 1]])
    with pytest.raises(MuError, match="omega must be given"):
        mu_frequency_response(np.zeros((5, 2, 2)), None, [[1, 1], [1, 1]])
    with pytest.raises(ValueError):        # MuError is a ValueError
        mu_upper_bound(np.zeros((3, 3)), [[2, 2]])


# ------------------------------------------------------------ published example
def _distillation_N(omega):
    """N = [[-wI Ti, -wI K S], [wP S G, wP S]] of S&P Table 8.1 at s = j omega.

    G = G0 / (75 s + 1), K = 0.7 (75 s + 1) / (s + 1e-5) G0^-1 (inverse-based),
    wI = (s + 0.2) / (0.5 s + 1), wP = 0.5 (10 s + 1) / (10 s + 1e-5).
    """
    G0 = np.array([[87.8, -86.4], [108.2, -109.6]])
    s = 1j * np.asarray(omega)[:, None, None]
    G = G0 / (75 * s + 1)
    K = 0.7 * (75 * s + 1) / (s + 1e-5) * np.linalg.inv(G0)
    wI = (s + 0.2) / (0.5 * s + 1)
    wP = 0.5 * (10 * s + 1) / (10 * s + 1e-5)
    I = np.eye(2)
    S = np.linalg.inv(I + G @ K)
    Ti = K @ G @ np.linalg.inv(I + K @ G)
    top = np.concatenate([-wI * Ti, -wI * K @ S], axis=2)
    bot = np.concatenate([wP * S @ G, wP * S], axis=2)
    return np.concatenate([top, bot], axis=1)


def test_skogestad_postlethwaite_distillation_mu():
    # Skogestad & Postlethwaite, Multivariable Feedback Control (2nd ed.),
    # Table 8.1 / script Fig8_15.m, on omega = logspace(-3, 3, 61):
    # mu_RP peak 5.7726 (blk [1 1; 1 1; 2 2]), mu_RS peak 0.5242, NP 0.500.
    omega = np.logspace(-3, 3, 61)
    N = _distillation_N(omega)
    rp = mu_frequency_response(N, omega, [[1, 1], [1, 1], [2, 2]], refine=False)
    assert rp.peak_upper == pytest.approx(5.7726, abs=1e-4)
    assert rp.peak_lower == pytest.approx(5.7726, abs=1e-4)   # 2S + F = 3: exact
    rs = mu_frequency_response(N[:, :2, :2], omega, [[1, 1], [1, 1]], refine=False)
    assert rs.peak_upper == pytest.approx(0.5242, abs=1e-4)
    npf = mu_frequency_response(N[:, 2:, 2:], omega, [[2, 2]], refine=False)
    assert npf.peak_upper == pytest.approx(0.500, abs=1e-3)
    kl = int(np.argmax(rp.lower))
    M = N[list(omega).index(rp.peak_lower_omega)]
    assert np.linalg.svd(np.eye(4) - M @ rp.peak_delta, compute_uv=False)[-1] < 1e-9
    assert np.linalg.norm(rp.peak_delta, 2) == pytest.approx(1 / rp.peak_lower, rel=1e-9)
    assert kl == list(omega).index(rp.peak_lower_omega)


# ------------------------------------------------------------ frequency response
def _resonant_system(zeta=2e-3, wn=3.3):
    """M(s) = r(s) diag(1, 0.4) + 1/(s+1) C with r = wn^2 / (s^2 + 2 zeta wn s + wn^2)."""
    r = control.ss(control.tf([wn ** 2], [1, 2 * zeta * wn, wn ** 2]))
    C = np.array([[0.0, 0.05], [0.05, 0.0]])
    ident = control.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)), np.diag([1, 0.4]))
    return control.ss(r * ident + control.ss(control.tf([1], [1, 1])) * C)


def test_peak_refinement_finds_narrow_resonance():
    # Peak of |r(jw)| for the 2nd-order resonance: 1 / (2 zeta sqrt(1 - zeta^2))
    # at w = wn sqrt(1 - 2 zeta^2) (closed form). A 40-point grid misses it;
    # refinement must recover mu's peak, compared with a dense grid.
    zeta, wn = 2e-3, 3.3
    sysm = _resonant_system(zeta, wn)
    omega = np.logspace(-1, 2, 40)
    coarse = mu_frequency_response(sysm, omega, [[1, 1], [1, 1]], refine=False)
    res = mu_frequency_response(sysm, omega, [[1, 1], [1, 1]], refine=True)
    peak_r = 1 / (2 * zeta * np.sqrt(1 - zeta ** 2))
    assert coarse.peak_upper < 0.5 * peak_r             # the grid alone misses the peak
    assert res.peak_upper_omega == pytest.approx(wn * np.sqrt(1 - 2 * zeta ** 2), rel=1e-3)
    dense_w = np.linspace(3.28, 3.32, 4001)
    dense = mu_frequency_response(sysm, dense_w, [[1, 1], [1, 1]], refine=False,
                                  compute_lower=False)
    assert res.peak_upper == pytest.approx(dense.peak_upper, rel=1e-4)
    assert res.peak_upper >= dense.peak_upper * (1 - 1e-4)
    # grid bookkeeping: sorted, contains the requested grid, labelled
    assert np.all(np.diff(res.omega) > 0)
    np.testing.assert_array_equal(res.omega[res.on_grid], omega)
    assert res.n_refined == np.count_nonzero(~res.on_grid) > 0
    assert np.all(res.lower <= res.upper * (1 + 1e-9))
    np.testing.assert_allclose(res.gap, (res.upper - res.lower) / res.upper)
    assert res.upper_bound.d_scalars.shape == (res.omega.size, 2)


def test_model_transfer_function_and_array_inputs_agree():
    # the same closed loop given as StateSpace, TransferFunction and array
    sysm = _resonant_system(0.05, 2.0)
    omega = np.logspace(-1, 1, 30)
    M = np.moveaxis(sysm(1j * omega, squeeze=False), -1, 0)
    a = mu_frequency_response(sysm, omega, [[1, 1], [1, 1]], refine=False)
    b = mu_frequency_response(control.tf(sysm), omega, [[1, 1], [1, 1]], refine=False)
    c = mu_frequency_response(M, omega, [[1, 1], [1, 1]], refine=True)   # arrays: no refinement
    np.testing.assert_allclose(a.upper, c.upper, rtol=1e-7)
    np.testing.assert_allclose(b.upper, c.upper, rtol=1e-6)
    assert c.n_refined == 0
    fr = control.frd(sysm, omega)
    d = mu_frequency_response(fr, None, [[1, 1], [1, 1]], refine=False)
    np.testing.assert_allclose(d.upper, c.upper, rtol=1e-7)
