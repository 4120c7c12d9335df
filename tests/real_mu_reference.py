"""Brute-force real mu for 2 and 3 real scalar parameters (a reference, not a test module).

mu(M) = 1 / min{max_i |d_i| : det(I - M diag(d)) = 0, d real}. The determinant
is affine in each d_i, so with the other parameters fixed the last one is
``d_k = -(a + b y) / (c + e y)`` in closed form and the search is over the
remaining ones:

* ``real_mu_2``: complex M, two parameters. ``d_2(d_1)`` must be real: the real
  roots of ``Im d_2(d_1)`` are bracketed on a dense grid of
  ``d_1 = tan(theta)`` (the whole real line) and bisected to machine
  precision; real M: every ``d_1`` gives a real ``d_2``, ``max(|d_1|, |d_2|)`` is
  minimised on a dense grid with zooming.
* ``real_mu_3``: three parameters. Each parameter in turn is swept on a dense
  grid (first over the whole line, then over ``[-r, r]`` around the best
  radius found, then zoomed), and the other two are solved by the two-parameter
  procedure above (complex M) or, for real M, on a dense grid of the second.

Every returned point satisfies ``det = 0`` up to rounding, so the value is a
lower bound of mu that converges to mu as the grids are refined. This code
shares nothing with auvctl except numpy's determinant; it uses bracketing and
bisection where :mod:`auvctl.analysis.mu_real` uses the quadratic formula.
"""

import numpy as np


def _det(M, d):
    """det(I - M diag(d)) for d (..., k)."""
    return np.linalg.det(np.eye(M.shape[-1]) - M * d[..., None, :])


def _coeffs(M, fixed, x, pair):
    """(A, B, C, D) with det = A + B y + C z + D y z; ``fixed`` parameter = x (n,)."""
    k = M.shape[0]
    y_i, z_i = pair
    d = np.zeros((x.size, 4, k))
    if fixed is not None:
        d[:, :, fixed] = x[:, None]
    d[:, 1, y_i] = 1.0
    d[:, 2, z_i] = 1.0
    d[:, 3, y_i] = d[:, 3, z_i] = 1.0
    F = _det(M, d)
    A = F[:, 0]
    return A, F[:, 1] - A, F[:, 2] - A, F[:, 3] - F[:, 1] - F[:, 2] + A


def _pair_roots(A, B, C, D, ngrid=2001, bisect=60):
    """All real (y, z) with A + B y + C z + D y z = 0 (complex coefficients), by bracketing.

    Returns (y, z, i): roots and the index of their coefficient set.
    """
    th = np.linspace(-np.pi / 2, np.pi / 2, ngrid)[1:-1]

    def imz(t, i):
        y = np.tan(t)
        return (-(A[i] + B[i] * y) / (C[i] + D[i] * y)).imag

    n = A.size
    idx = np.repeat(np.arange(n), th.size).reshape(n, th.size)
    g = imz(np.broadcast_to(th, (n, th.size)), idx)
    i, j = np.nonzero(np.sign(g[:, :-1]) * np.sign(g[:, 1:]) <= 0)
    lo, hi = th[j], th[j + 1]
    glo = g[i, j]
    for _ in range(bisect):
        mid = 0.5 * (lo + hi)
        gm = imz(mid, i)
        left = np.sign(gm) == np.sign(glo)
        lo, glo, hi = np.where(left, mid, lo), np.where(left, gm, glo), np.where(left, hi, mid)
    y = np.tan(0.5 * (lo + hi))
    z = (-(A[i] + B[i] * y) / (C[i] + D[i] * y)).real
    return y, z, i


def _radius_real_pair(A, B, C, D, R, n=4001, zoom=5):
    """min over y of max(|y|, |z(y)|) for real coefficients, y in [-R, R] (per set)."""
    A, B, C, D = (np.real(v) for v in (A, B, C, D))
    best = np.full(A.size, np.inf)
    y = np.broadcast_to(np.linspace(-R, R, n), (A.size, n))
    h = np.full(A.size, 2 * R / (n - 1))
    for _ in range(zoom + 1):
        with np.errstate(all="ignore"):
            z = -(A[:, None] + B[:, None] * y) / (C[:, None] + D[:, None] * y)
        r = np.where(np.isfinite(z), np.maximum(np.abs(y), np.abs(z)), np.inf)
        k = np.argmin(r, axis=1)
        best = np.minimum(best, r[np.arange(A.size), k])
        y = y[np.arange(A.size), k][:, None] + h[:, None] * np.linspace(-1, 1, 41)[None, :]
        h = h / 20
    return best


def real_mu_2(M):
    """Brute-force real mu of a 2x2 M with two real scalar parameters."""
    M = np.asarray(M, complex)
    A, B, C, D = _coeffs(M, None, np.zeros(1), (0, 1))
    if np.max(np.abs(M.imag)) == 0:
        r = _radius_real_pair(A, B, C, D, R=1e3 / max(np.abs(M).max(), 1e-300))[0]
        return 1.0 / r if np.isfinite(r) else 0.0
    y, z, _ = _pair_roots(A, B, C, D, ngrid=20001)
    if y.size == 0:
        return 0.0
    return 1.0 / np.min(np.maximum(np.abs(y), np.abs(z)))


def _phi3(M, x, sweep, pair, R, ngrid):
    """min max|d| over the solutions with d[sweep] = x, per x."""
    A, B, C, D = _coeffs(M, sweep, x, pair)
    if np.max(np.abs(M.imag)) == 0:
        return np.maximum(_radius_real_pair(A, B, C, D, R, n=ngrid, zoom=3), np.abs(x))
    y, z, i = _pair_roots(A, B, C, D, ngrid=ngrid)
    r = np.maximum(np.maximum(np.abs(x[i]), np.abs(y)), np.abs(z))
    phi = np.full(x.size, np.inf)
    np.minimum.at(phi, i, r)
    return phi


def real_mu_3(M, n_wide=400, n_local=2000, zoom=5, ngrid=2001):
    """Brute-force real mu of a 3x3 M with three real scalar parameters.

    ``n_wide``, ``n_local``: grid of the swept parameter (whole line, then
    ``[-r, r]``); ``zoom`` levels of 41 points around the three best;
    ``ngrid``: inner grid of the two-parameter solve.
    """
    M = np.asarray(M, complex)
    best = np.inf
    R = 1e3 / max(np.abs(M).max(), 1e-300)
    for sweep, pair in ((0, (1, 2)), (1, (0, 2)), (2, (0, 1))):
        x = np.tan(np.linspace(-np.pi / 2, np.pi / 2, n_wide)[1:-1])
        x = x[np.abs(x) <= R]
        r1 = min(best, np.min(_phi3(M, x, sweep, pair, R, ngrid)))
        if not np.isfinite(r1):
            continue
        x = np.linspace(-r1, r1, n_local)
        phi = _phi3(M, x, sweep, pair, r1, ngrid)
        for k0 in np.argsort(phi)[:3]:           # zoom on the three best grid points
            xc, h, r = x[k0], x[1] - x[0], phi[k0]
            for _ in range(zoom):
                xx = np.linspace(xc - h, xc + h, 41)
                p = _phi3(M, xx, sweep, pair, r1, ngrid)
                kk = int(np.argmin(p))
                r, xc, h = min(r, p[kk]), xx[kk], h / 20
            best = min(best, r)
    return 1.0 / best if np.isfinite(best) else 0.0


def real_mu_vertex(M):
    """Real M, real scalars: max over v in {-1, 1}^k of the largest real eigenvalue of M diag(v).

    f(d) = det(I - M diag(d)) is real and multi-affine, so on the box
    [-r, r]^k its minimum is at a vertex: the smallest destabilising box is
    reached first at a vertex r v, where 1 / r is a real eigenvalue of M diag(v).
    """
    M = np.asarray(M, float)
    k = M.shape[0]
    best = 0.0
    for bits in range(2 ** k):
        v = np.array([(-1.0) ** ((bits >> j) & 1) for j in range(k)])
        lam = np.linalg.eigvals(M * v[None, :])
        real = lam[np.abs(lam.imag) <= 1e-12 * np.maximum(1.0, np.abs(lam))].real
        if real.size:
            best = max(best, real.max())
    return best
