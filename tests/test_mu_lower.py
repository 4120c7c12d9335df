"""mu lower bound: the certificate, extreme scales, and real-parameter structures.

References, test by test: SLICOT AB13MD through slycot (an independent upper
bound), the vertex property of real M with real scalar parameters and the
brute-force real mu of ``tests/real_mu_reference.py`` (bracketing/bisection
sweeps, independent of auvctl), and the product rule for block-triangular M.
Issue 11 finding 6 (a lower bound verified while I - M Delta was not singular)
and issue 13 (weak real-parameter lower bound).
"""

import numpy as np
import pytest
import slycot

from auvctl.analysis.mu import (
    ORDER_RTOL, BlockStructure, mu_frequency_response, mu_lower_bound, mu_upper_bound)
from auvctl.analysis.mu_lower import perturbation_certificate
from real_mu_reference import real_mu_2, real_mu_3, real_mu_vertex

SEED = 20241113
# issue 11 finding 6: two real scalars; the old search returned 2.594 "verified"
ISSUE_M = np.array([[1.4039065339753471, 4.1413638432553348e-06],
                    [3.3996838918243861e+05, -1.1428358266727694e-01]])
ISSUE_BAD_DELTA = np.diag([-0.00831912, 0.38550145])     # det(I - M Delta) = 1.06
STATUSES = {"verified", "zero matrix", "no destabilising perturbation found",
            "candidates failed the singularity certificate", "candidates exceeded the upper bound"}


def crandn(rng, *shape):
    return rng.standard_normal(shape) + 1j * rng.standard_normal(shape)


def balanced_residual(M, delta, ub):
    """sigma_min(I - Ms Delta) / (1 + ||Ms|| ||Delta||) with Ms = D_l M D_r^-1 (upper bound's D).

    The D scalings commute with Delta, so det(I - Ms Delta) = det(I - M Delta);
    on the balanced Ms the relative residual is meaningful at any scale of M.
    """
    M = np.asarray(M, complex).reshape((-1,) + ub.D_left.shape[1:2] + ub.D_right.shape[1:2])
    Ms = ub.D_left @ M @ np.linalg.inv(ub.D_right)
    n = Ms.shape[1]
    s = np.linalg.svd(np.eye(n) - Ms @ delta, compute_uv=False)[:, -1]
    return s / (1 + np.linalg.norm(Ms, 2, axis=(1, 2)) * np.linalg.norm(delta, 2, axis=(1, 2)))


def ab13md(M, bs):
    """SLICOT AB13MD bound per matrix (square blocks, real blocks 1x1), or None."""
    if any((b.kind == "complex_full" and b.rows != b.cols) or (b.is_real and b.rows > 1)
           for b in bs.blocks):
        return None
    nblock = np.array([b.rows for b in bs.blocks])
    itype = np.array([1 if b.is_real else 2 for b in bs.blocks])
    out = []
    for m in M:
        if not np.any(m):
            out.append(0.0)
            continue
        out.append(slycot.ab13md(np.asarray(m, complex), nblock, itype)[0])
    return np.array(out)


# ------------------------------------------------------------ issue 11 finding 6
def test_issue_matrix_gives_the_true_mu_and_rejects_the_false_perturbation():
    bs = BlockStructure.coerce([[-1, 0], [-1, 0]])
    ub = mu_upper_bound(ISSUE_M, bs)
    lb = mu_lower_bound(ISSUE_M, bs, upper=ub)
    # real M, real scalars: mu = max over vertices of the largest real eigenvalue
    # of M diag(v) (multi-affine determinant); AB13MD gives 2.0534129460
    exact = real_mu_vertex(ISSUE_M)
    assert exact == pytest.approx(2.0534129460, rel=1e-9)
    assert lb.verified[0] and lb.status[0] == "verified"
    assert lb.lower[0] == pytest.approx(exact, rel=1e-12)
    assert lb.lower[0] <= ub.upper[0] * (1 + ORDER_RTOL)
    assert balanced_residual(ISSUE_M, lb.delta, ub)[0] <= 1e-12
    assert abs(np.linalg.det(np.eye(2) - ISSUE_M @ lb.delta[0])) <= 1e-12
    # the perturbation the old check accepted is far from destabilising:
    # det(I - M Delta) = 1.06, and the certificate says so at any scale of M
    assert abs(np.linalg.det(np.eye(2) - ISSUE_M @ ISSUE_BAD_DELTA)) == pytest.approx(1.06, abs=0.01)
    for c in (1.0, 1e-200, 1e160):
        assert perturbation_certificate(c * ISSUE_M, ISSUE_BAD_DELTA / c, bs)[0] > 0.1
        assert perturbation_certificate(c * ISSUE_M, lb.delta[0] / c, bs)[0] <= 1e-12
    assert balanced_residual(ISSUE_M, ISSUE_BAD_DELTA[None], ub)[0] > 0.1


def test_sweep_lower_bound_is_not_clipped_and_its_peak_perturbation_destabilises():
    # the issue matrix as a one-frequency response: the sweep used to clip the
    # false 2.594 to the upper bound (gap 0, a non-destabilising peak_delta)
    bs = BlockStructure.coerce([[-1, 0], [-1, 0]])
    rng = np.random.default_rng(SEED)
    M = np.concatenate([ISSUE_M[None], rng.standard_normal((5, 2, 2))])
    res = mu_frequency_response(M, np.arange(1.0, 7.0), bs, refine=False)
    assert np.all(res.lower <= res.upper * (1 + ORDER_RTOL))
    assert np.all(res.gap >= -ORDER_RTOL)
    exact = np.array([real_mu_vertex(m) for m in M])      # real M: vertex property
    np.testing.assert_allclose(res.lower, exact, rtol=1e-12)
    k = int(np.argmax(res.lower))
    assert res.peak_lower == res.lower[k]
    D = res.peak_delta
    assert np.linalg.norm(D, 2) == pytest.approx(1 / res.peak_lower, rel=1e-12)
    sub = mu_upper_bound(M[k], bs)
    assert balanced_residual(M[k], D[None], sub)[0] <= 1e-12


def test_rejection_above_an_upper_bound_is_recorded():
    # an upper bound below mu (here half of it, deliberately wrong) must not
    # produce a clipped lower bound: every candidate is rejected, with the reason
    rng = np.random.default_rng(SEED + 1)
    M = crandn(rng, 4, 3, 3)
    ub = mu_upper_bound(M, [[1, 1]] * 3)
    lb = mu_lower_bound(M, [[1, 1]] * 3, upper=0.5 * ub.upper)
    assert not lb.verified.any()
    np.testing.assert_array_equal(lb.lower, 0.0)
    assert set(lb.status) == {"candidates exceeded the upper bound"}
    assert np.all(lb.n_rejected >= 1)
    good = mu_lower_bound(M, [[1, 1]] * 3, upper=ub)
    assert good.verified.all() and set(good.status) == {"verified"}


# ------------------------------------------------------------ extreme scales
@pytest.mark.parametrize("desc", [[[1, 1]] * 3, [[2, 2], [1, 1]], [[-1, 0], [-1, 0]],
                                  [[-1, 0], [1, 1], [-1, 0]]])
def test_extreme_scales(desc):
    # mu(c M) = c mu(M). Powers of two are exact: identical results. Decimal
    # factors round the entries: the upper bound agrees to 1e-8, the lower bound
    # to 1e-6 for complex and real-parameter structures; the mixed real/complex
    # search is a local ascent whose accept/reject steps react to rounding, so
    # there only validity is required. Before: 1e-200 gave upper 0 < lower,
    # 1e160 raised LinAlgError.
    bs = BlockStructure.coerce(desc)
    rng = np.random.default_rng(SEED + 2)
    M = crandn(rng, 6, *bs.m_shape)
    ub = mu_upper_bound(M, bs)
    lb, lbu = mu_lower_bound(M, bs), mu_lower_bound(M, bs, upper=ub)
    assert np.count_nonzero(lb.lower) >= 3
    for p in (-664, 531, 1000, -1000):
        c = 2.0 ** p
        u, l = mu_upper_bound(c * M, bs), mu_lower_bound(c * M, bs)
        np.testing.assert_array_equal(u.upper, c * ub.upper)
        np.testing.assert_array_equal(l.lower, c * lb.lower)
    for c in (1e-200, 1e160, 1e-300, 1e300):
        u = mu_upper_bound(c * M, bs)
        l = mu_lower_bound(c * M, bs, upper=u)
        np.testing.assert_allclose(u.upper / c, ub.upper, rtol=1e-8)
        mixed = bs.has_real and not all(b.is_real for b in bs.blocks)
        if not mixed:
            np.testing.assert_allclose(l.lower / c, lbu.lower, rtol=1e-6)
        assert np.all(l.lower <= u.upper * (1 + ORDER_RTOL))
        v = l.verified
        assert np.all(balanced_residual(c * M[v], l.delta[v], _take(u, v)) <= 1e-8)


def test_zero_matrix_has_mu_zero_exactly():
    bs = BlockStructure.coerce([[-1, 0], [1, 1], [2, 2]])
    rng = np.random.default_rng(SEED + 3)
    M = crandn(rng, 3, 4, 4)
    M[1] = 0.0
    ub = mu_upper_bound(M, bs)
    lb = mu_lower_bound(M, bs, upper=ub)
    assert ub.upper[1] == 0.0 and lb.lower[1] == 0.0      # mu(0) = 0 (definition)
    assert lb.status[1] == "zero matrix" and not lb.verified[1]
    assert np.all(lb.delta[1] == 0)
    assert lb.verified[[0, 2]].all()


# ------------------------------------------------------------ property test
PROPERTY_STRUCTURES = [
    [[1, 1]] * 3, [[2, 2], [1, 1]], [[2, 0], [1, 1], [2, 3]], [[3, 3]],
    [[-1, 0]] * 2, [[-1, 0]] * 3, [[-1, 0]] * 4, [[-2, 0], [-1, 0]],
    [[-1, 0], [1, 1], [-1, 0], [2, 2]], [[-2, 0], [2, 2]], [[-1, 0], [-1, 0], [1, 1]],
]


@pytest.mark.parametrize("desc", PROPERTY_STRUCTURES)
def test_property_verified_means_singular_and_below_upper_bounds(desc):
    # For random complex, real, badly scaled (D-similarity with factors
    # e^{+-8}) and issue-like (one huge entry) matrices: whenever verified,
    # Delta has the structure and norm 1/lower, det(I - M Delta) = 0 to a
    # scale-free tolerance (balanced with the upper bound's D, independent of
    # the lower bound's own balancing), and lower <= auvctl's upper bound and
    # <= SLICOT AB13MD (an independent upper bound).
    bs = BlockStructure.coerce(desc)
    rng = np.random.default_rng(SEED + 4 + len(str(desc)))
    n_out, n_in = bs.m_shape
    nf = 24
    cases = [crandn(rng, nf, n_out, n_in), rng.standard_normal((nf, n_out, n_in)) + 0j]
    s_out = np.exp(rng.uniform(-8, 8, (nf, n_out)))
    sc = crandn(rng, nf, n_out, n_in)
    if n_out == n_in:
        cases.append(sc * s_out[:, :, None] / s_out[:, None, :])
        issue = rng.standard_normal((nf, n_out, n_in)) + 0j
        issue[:, -1, 0] *= 1e5
        issue[:, 0, -1] *= 1e-5
        cases.append(issue)
    for M in cases:
        ub = mu_upper_bound(M, bs)
        lb = mu_lower_bound(M, bs, upper=ub)
        assert set(lb.status) <= STATUSES
        np.testing.assert_array_equal(lb.verified, lb.lower > 0)
        v = lb.verified
        if not v.any():
            continue
        D = lb.delta[v]
        dn = np.linalg.norm(D, 2, axis=(1, 2))
        np.testing.assert_allclose(dn, 1 / lb.lower[v], rtol=1e-12)
        assert np.all(bs.structure_error(D) <= 1e-12 * dn)
        assert np.all(balanced_residual(M[v], D, _take(ub, v)) <= 1e-8)
        assert np.all(lb.residual[v] <= 1e-8)
        assert np.all(lb.lower <= ub.upper * (1 + ORDER_RTOL))
        ab = ab13md(M, bs)
        if ab is not None:
            assert np.all(lb.lower <= ab * (1 + 1e-6))
        # without the upper bound (no rejection, other balancing): same guarantees
        lb0 = mu_lower_bound(M, bs)
        v0 = lb0.verified
        assert np.all(balanced_residual(M[v0], lb0.delta[v0], _take(ub, v0)) <= 1e-8)
        assert np.all(lb0.lower <= ub.upper * (1 + ORDER_RTOL))


def _take(ub, idx):
    from auvctl.analysis.mu_upper import MuUpperBound
    return MuUpperBound(**{f: (getattr(ub, f)[idx] if f != "blocks" else ub.blocks)
                           for f in ub.__dataclass_fields__})


# ------------------------------------------------------------ issue 13: real parameters
def test_two_real_parameters_match_the_brute_force_real_mu():
    # complex M: brute force by bracketing Im d2(d1) on a dense grid
    # (tests/real_mu_reference.py); goal of issue 13: lower/brute >= 0.8 each,
    # achieved here to 1e-9. The power iteration alone (real_search=False,
    # the old method) falls short on some of these cases.
    rng = np.random.default_rng(SEED + 5)
    M = crandn(rng, 16, 2, 2)
    brute = np.array([real_mu_2(m) for m in M])
    lb = mu_lower_bound(M, [[-1, 0]] * 2)
    old = mu_lower_bound(M, [[-1, 0]] * 2, real_search=False)
    pos = brute > 0
    assert 6 <= pos.sum() < 16                      # both kinds of case occur
    np.testing.assert_allclose(lb.lower[pos], brute[pos], rtol=1e-9)
    np.testing.assert_array_equal(lb.lower[~pos], 0.0)   # no real destabilising pair
    assert np.all(lb.lower >= old.lower * (1 - 1e-12))   # new candidates add to the old
    assert np.min(old.lower[pos] / brute[pos]) < 0.8     # the case issue 13 reports


def test_three_real_parameters_match_the_brute_force_real_mu():
    # complex M, three parameters: brute-force sweeps of each parameter with
    # the other two solved by bracketing (tests/real_mu_reference.py)
    rng = np.random.default_rng(SEED + 6)
    M = crandn(rng, 5, 3, 3)
    brute = np.array([real_mu_3(m, n_wide=200, n_local=600, ngrid=801) for m in M])
    ub = mu_upper_bound(M, [[-1, 0]] * 3)
    lb = mu_lower_bound(M, [[-1, 0]] * 3, upper=ub)
    assert np.all(brute > 0)
    r = lb.lower / brute
    assert r.min() >= 0.999 and r.mean() >= 0.9999       # issue 13: >= 0.8 each
    assert r.max() <= 1 + 1e-6                           # both are lower bounds of mu
    assert np.all(lb.lower <= ub.upper * (1 + ORDER_RTOL))


@pytest.mark.parametrize("k", [2, 3])
def test_real_matrices_vertex_property_and_brute_force(k):
    # real M: mu from the vertex property; the dense-grid brute force of
    # tests/real_mu_reference.py confirms it; issue 13's goal on lower/upper
    # (mean >= 0.95) holds on these real cases.
    rng = np.random.default_rng(SEED + 7 + k)
    M = rng.standard_normal((8, k, k))
    vertex = np.array([real_mu_vertex(m) for m in M])
    fn = real_mu_2 if k == 2 else (lambda m: real_mu_3(m, n_wide=100, n_local=300, ngrid=401))
    brute = np.array([fn(m) for m in M])
    np.testing.assert_allclose(brute, vertex, rtol=1e-5)
    ub = mu_upper_bound(M, [[-1, 0]] * k)
    lb = mu_lower_bound(M, [[-1, 0]] * k, upper=ub)
    np.testing.assert_allclose(lb.lower, vertex, rtol=1e-12)
    assert np.mean(lb.lower / ub.upper) >= 0.95


@pytest.mark.parametrize("sizes", [(2, 2), (2, 3)])
def test_block_triangular_real_parameters(sizes):
    # M = [[M1, X], [0, M2]] (then permuted): det(I - M Delta) =
    # det(I - M1 D1) det(I - M2 D2), so mu = max(mu(M1), mu(M2)) for any
    # coupling X; mu(M_i) from the brute force (4 and 5 parameters in all).
    rng = np.random.default_rng(SEED + 8 + sum(sizes))
    a, b = sizes
    k = a + b
    out, ref = [], []
    for _ in range(4):
        M1, M2 = crandn(rng, a, a), crandn(rng, b, b)
        mus = [real_mu_2(M1) if a == 2 else real_mu_3(M1, n_local=600, ngrid=801),
               real_mu_2(M2) if b == 2 else real_mu_3(M2, n_local=600, ngrid=801)]
        M = np.zeros((k, k), complex)
        M[:a, :a], M[a:, a:], M[:a, a:] = M1, M2, crandn(rng, a, b)
        p = rng.permutation(k)
        out.append(M[np.ix_(p, p)])
        ref.append(max(mus))
    M, ref = np.array(out), np.array(ref)
    ub = mu_upper_bound(M, [[-1, 0]] * k)
    lb = mu_lower_bound(M, [[-1, 0]] * k, upper=ub)
    assert np.all(ref > 0)
    np.testing.assert_allclose(lb.lower, ref, rtol=1e-6)


@pytest.mark.parametrize("desc", [[[2, 0], [1, 1], [2, 2]], [[3, 8], [3, 3]]])
def test_staged_random_starts_change_nothing_beyond_the_closed_gap(desc, monkeypatch):
    # Complex structures with an upper bound run the deterministic starts first and the
    # random ones only where the gap stays open (mu_lower._staged). Reference: the same
    # search with every start at every frequency (CLOSED_RTOL = -1 closes no frequency: the
    # computation before staging). Where the staged search stops early its bound is within
    # CLOSED_RTOL of the upper bound; elsewhere the two agree (same starts, same candidates,
    # up to the rounding of batched LAPACK calls on another batch size). Half of the matrices
    # are rank one (the gap closes there), half random (a repeated complex scalar leaves some open).
    import auvctl.analysis.mu_lower as ml
    rtol = ml.CLOSED_RTOL
    rng = np.random.default_rng(SEED + 7)
    bs = BlockStructure.from_matlab(desc)
    no, ni = bs.m_shape
    M = crandn(rng, 60, no, ni)
    M[:30] = crandn(rng, 30, no, 1) @ crandn(rng, 30, 1, ni)
    ub = mu_upper_bound(M, bs)
    staged = mu_lower_bound(M, bs, upper=ub)
    monkeypatch.setattr(ml, "CLOSED_RTOL", -1.0)
    full = mu_lower_bound(M, bs, upper=ub)
    closed = staged.lower >= ub.upper * (1 - rtol)
    assert np.all(staged.lower[closed] >= full.lower[closed] * (1 - rtol))
    np.testing.assert_allclose(staged.lower[~closed], full.lower[~closed], rtol=1e-9)
    assert np.all(staged.lower <= ub.upper * (1 + ORDER_RTOL))
    assert np.all(perturbation_certificate(M, staged.delta, bs, ub)[staged.verified] <= 1e-8)
    assert np.count_nonzero(closed) >= 30
    if desc[0] == [2, 0]:
        assert np.count_nonzero(~closed) > 0   # both paths are exercised
