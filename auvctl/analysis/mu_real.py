"""Real-parameter mu lower bound from exact two-parameter solves.

For ``k`` real scalar parameters (1x1 real blocks) the destabilising set is
``S = {d in R^k : f(d) = det(I - M diag(d)) = 0}`` and
``mu(M) = 1 / min{max_i |d_i| : d in S}``. ``f`` is multi-affine in ``d``
(``d_i`` scales column ``i`` of ``M``; de Gaston & Safonov, "Exact calculation
of the multiloop stability margin", IEEE TAC 33(2), 1988, use the same
property). With all parameters but a pair ``(y, z)`` fixed at ``d_rest``,
closing the rest (determinant lemma) gives
``f = det(I - M diag(d_rest)) det(I_2 - diag(y, z) N)`` with the 2x2
``N = E^T (I - M diag(d_rest))^-1 M E``, i.e.

    f ~ 1 + beta y + gamma z + delta y z,   z = -(1 + beta y) / (gamma + delta y)

(``beta = -N_11``, ``gamma = -N_22``, ``delta = det N``), and ``z`` is real exactly
when ``Im[(1 + beta y) conj(gamma + delta y)] = 0``: a real quadratic in ``y``
whose real roots are all the real destabilising pairs, in closed form.

* ``k = 2``: the quadratic alone gives every point of ``S``: mu exactly.
* ``k = 3, 4``: the other ``k - 2`` parameters are swept along every ray
  ``d_rest = t u`` (``u in {-1, 1}^(k-2)``), for every pair, ``t`` on a wide
  (sinh-spaced) grid, then on ``[-r, r]`` around the best radius ``r`` found,
  then zoomed. For ``k = 3`` this is a one-dimensional search over all of
  ``S`` (every point of ``S`` has ``d_rest = t u``).
* ``k >= 5``: every (pair, ray) combination (at most ``_COMBOS_MAX``; beyond,
  the best point's signs and seeded random ones) is screened on a coarse
  grid and the best ``_SWEEP_TOP`` of each frequency are swept in full.
* ``k >= 4``: then two rounds of a ray sweep from the best point's signs and
  of sweeps of one parameter with the others held at the best point, the pair
  being its two smallest parameters (a coordinate search on ``S``).

Every point found lies on ``S`` up to rounding; :mod:`auvctl.analysis.mu_lower`
recomputes it as an eigenvalue problem and verifies it on the matrix. Optima
with all parameters but at most two at ``+-r`` are found exactly (up to the
grid); others only as well as the coordinate search gets.

For real ``M`` (``f`` real) the quadratic vanishes identically; that case is
exact by the vertex property (``f`` is multi-affine, so it takes its minimum
over a box at a vertex: mu is the largest real eigenvalue of ``M diag(v)``
over ``v in {-1, 1}^k``), which :mod:`auvctl.analysis.mu_power` enumerates.
"""
from __future__ import annotations

import itertools

import numpy as np

__all__ = ["real_scalar_search", "N_CANDIDATES"]

_WIDE = np.sinh(np.linspace(-8.0, 8.0, 49))     # t / rho, covers |t| <= 1490 rho
_LOCAL = 41
_ZOOM = 8
_ZOOM_POINTS = 9
_DEGENERATE = 1e-13        # relative size of the quadratic below which Im f is noise
_RAYS_ALL_MAX = 4          # k <= 4: every ray sign pattern; beyond: the best point's
N_CANDIDATES = 4           # candidates returned per frequency (at most)
_COMBOS_MAX = 64           # (pair, ray sign pattern) combinations screened (k >= 5)
_SCREEN_WIDE = np.sinh(np.linspace(-6.0, 6.0, 25))
_SCREEN_LOCAL = 17
_SWEEP_TOP = 3             # screened combinations swept in full, per frequency


def real_scalar_search(Mb, rho, r0=None, d0=None):
    """Destabilising real parameter vectors of ``Mb`` (nf, k, k), best first.

    Parameters
    ----------
    Mb : (nf, k, k) complex ndarray
        Balanced matrix seen by ``diag(d)``.
    rho : (nf,) ndarray
        Scale of the parameters (an estimate of ``1 / mu``, e.g. ``1 / upper``).
    r0, d0 : (nf,) and (nf, k) ndarray, optional
        Best destabilising point known so far and its ``max |d|`` (inf/NaN
        where none): the sweeps start from it.

    Returns
    -------
    (nf, C, k) ndarray
        Points of ``S`` (NaN rows where none), sorted by ``max |d|``.
    """
    nf, k, _ = Mb.shape
    rho = np.asarray(rho, float)
    F = np.arange(nf)
    best_r = np.full(nf, np.inf) if r0 is None else np.where(np.isfinite(r0), r0, np.inf)
    best_d = np.full((nf, k), np.nan) if d0 is None else np.array(d0, float)
    pool_r, pool_d = [], []

    def offer(r, d):
        nonlocal best_r, best_d
        pool_r.append(r)
        pool_d.append(d)
        take = r < best_r
        best_r = np.where(take, r, best_r)
        best_d = np.where(take[:, None], d, best_d)

    def interior(m):
        """Per frequency, the m coordinates of the best point with the smallest |d|."""
        a = np.where(np.isfinite(best_d), np.abs(best_d), np.arange(k)[None, :] * 1e-300)
        return np.argsort(a, axis=1, kind="stable")[:, :m]

    def rays(b, c, signs):
        U = np.where(np.isfinite(signs) & (signs != 0), signs, 1.0)
        U[F, b] = 0.0
        U[F, c] = 0.0
        offer(*_sweep(Mb, b, c, rho, best_r, lambda t: t[..., None] * U[:, None, :]))

    if k == 2:
        z = np.zeros(nf, dtype=int)
        r, d = _best(_solve(Mb, z, z + 1, np.zeros((nf, 1, 2)), rho))
        offer(r[:, 0], d[:, 0])
    elif k <= _RAYS_ALL_MAX:
        for b, c, U in _combos(k, nf, best_d):
            rays(b, c, U)
    else:
        # screen every (pair, sign pattern) on a coarse grid, sweep the best few
        combos = _combos(k, nf, best_d)
        scr = np.stack([_screen(Mb, b, c, U, rho, best_r) for b, c, U in combos], 1)
        top = np.argsort(scr, axis=1)[:, :_SWEEP_TOP]
        for m in range(top.shape[1]):
            pick = top[:, m]
            b = np.array([combos[i][0][f] for f, i in enumerate(pick)])
            c = np.array([combos[i][1][f] for f, i in enumerate(pick)])
            U = np.stack([combos[i][2][f] for f, i in enumerate(pick)])
            rays(b, c, U)
    if k >= 4:
        for _ in range(2):
            order = interior(k)
            b, c = order[:, 0], order[:, 1]
            rays(b, c, np.sign(best_d))
            for jj in range(2, k):
                j = order[:, jj]
                base = np.where(np.isfinite(best_d), best_d, 0.0)
                base[F, b] = 0.0
                base[F, c] = 0.0
                ok = np.all(np.isfinite(best_d), axis=1)
                if not ok.any():
                    break

                def fix(t, base=base, j=j):
                    T = np.repeat(base[:, None, :], t.shape[1], 1)
                    T[F, :, j] = t
                    return T
                r, d = _sweep(Mb, b, c, rho, best_r, fix, wide=False)
                offer(np.where(ok, r, np.inf), d)
    R = np.stack(pool_r, 1)
    D = np.stack(pool_d, 1)
    order = np.argsort(R, axis=1)[:, :N_CANDIDATES]
    R = np.take_along_axis(R, order, 1)
    D = np.take_along_axis(D, order[..., None], 1)
    return np.where(np.isfinite(R)[..., None], D, np.nan)


def _combos(k, nf, best_d):
    """(b, c, U) per pair and ray sign pattern (all of them up to _COMBOS_MAX)."""
    pairs = list(itertools.combinations(range(k), 2))
    n_pat = 2 ** (k - 3)
    per = n_pat if len(pairs) * n_pat <= _COMBOS_MAX else max(1, _COMBOS_MAX // len(pairs))
    rng = np.random.default_rng(0)
    out = []
    for b, c in pairs:
        rest = [j for j in range(k) if j not in (b, c)]
        if per == n_pat:
            pats = [np.array((1.0,) + s) for s in itertools.product((1.0, -1.0), repeat=k - 3)]
            pats = [np.broadcast_to(p, (nf, k - 2)) for p in pats]
        else:      # the best point's signs and seeded random patterns
            sb = np.sign(best_d[:, rest])
            pats = [np.where(np.isfinite(sb) & (sb != 0), sb, 1.0)]
            pats += [np.broadcast_to(rng.choice((-1.0, 1.0), k - 2), (nf, k - 2))
                     for _ in range(per - 1)]
        for p in pats:
            U = np.zeros((nf, k))
            U[:, rest] = p
            out.append((np.full(nf, b), np.full(nf, c), U))
    return out


def _screen(Mb, b, c, U, rho, r_best):
    """Coarse best radius of the ray family ``d_rest = t U`` (a wide and a local grid)."""
    lim = np.where(np.isfinite(r_best), r_best, rho)
    t = np.concatenate([rho[:, None] * _SCREEN_WIDE[None, :],
                        lim[:, None] * np.linspace(-1, 1, _SCREEN_LOCAL)[None, :]], 1)
    r, _ = _best(_solve(Mb, b, c, t[..., None] * U[:, None, :], rho))
    return r.min(axis=1)


def _sweep(Mb, b, c, rho, r_best, rest_of, wide=True):
    """Best point of a one-parameter family ``d_rest = rest_of(t)``: grids and zoom."""
    nf = Mb.shape[0]
    F = np.arange(nf)
    r_all, d_all = np.full(nf, np.inf), np.full((nf, Mb.shape[1]), np.nan)

    def run(t):
        r, d = _best(_solve(Mb, b, c, rest_of(t), rho))
        k = np.argmin(r, axis=1)
        return r[F, k], d[F, k], k

    if wide:
        rr, dd, _ = run(rho[:, None] * _WIDE[None, :])
        take = rr < r_all
        r_all, d_all = np.where(take, rr, r_all), np.where(take[:, None], dd, d_all)
    lim = np.minimum(r_best, r_all)
    lim = np.where(np.isfinite(lim), lim, 0.0)
    t = lim[:, None] * np.linspace(-1.0, 1.0, _LOCAL)[None, :]
    h = 2 * lim / (_LOCAL - 1)
    for _ in range(_ZOOM + 1):
        rr, dd, k = run(t)
        take = rr < r_all
        r_all = np.where(take, rr, r_all)
        d_all = np.where(take[:, None], dd, d_all)
        t = t[F, k][:, None] + h[:, None] * np.linspace(-1, 1, _ZOOM_POINTS)[None, :]
        h = h / ((_ZOOM_POINTS - 1) / 2)
    return r_all, d_all


def _solve(Mb, b, c, Drest, rho):
    """Real destabilising pairs ``(d_b, d_c)`` for each rest vector: (nf, G, 2, k).

    ``Drest`` (nf, G, k) holds the other parameters (zeros at ``b``, ``c``).
    Closing them, ``det(I - M diag(d)) = det(A0) det(I_2 - diag(d_b, d_c) N)``
    with ``A0 = I - M diag(d_rest)`` and the 2x2 ``N = E^T A0^-1 M E``
    (``E = [e_b e_c]``, the determinant lemma), so ``alpha = 1``,
    ``beta = -N_11``, ``gamma = -N_22``, ``delta = det N`` (times powers of ``rho``).
    """
    nf, k, _ = Mb.shape
    F = np.arange(nf)
    G = Drest.shape[1]
    A0 = np.eye(k) - Mb[:, None] * Drest[..., None, :]
    ME = np.stack([Mb[F, :, b], Mb[F, :, c]], -1)                 # (nf, k, 2)
    rhs = np.broadcast_to(ME[:, None], (nf, G, k, 2))
    with np.errstate(all="ignore"):
        try:
            X = np.linalg.solve(A0, rhs)
        except np.linalg.LinAlgError:          # an exactly singular A0: nudge it
            X = np.linalg.solve(A0 + 1e-13 * np.eye(k), rhs)
        N = np.stack([X[F, :, b], X[F, :, c]], -2)                # (nf, G, 2, 2)
        rh = rho[:, None]
        al = np.ones(N.shape[:2], complex)
        be = -rh * N[..., 0, 0]
        ga = -rh * N[..., 1, 1]
        de = rh ** 2 * (N[..., 0, 0] * N[..., 1, 1] - N[..., 0, 1] * N[..., 1, 0])
        y = _quadratic_roots(al, be, ga, de)                     # (nf, G, 2), units rho
        z = (-(al[..., None] + be[..., None] * y) / (ga[..., None] + de[..., None] * y)).real
    out = np.repeat(Drest[:, :, None, :], 2, axis=2)             # (nf, G, 2, k)
    out[F, :, :, b] = y * rh[..., None]
    out[F, :, :, c] = z * rh[..., None]
    return out


def _quadratic_roots(al, be, ga, de):
    """Real roots y of Im[(al + be y) conj(ga + de y)] = 0 (NaN where none)."""
    c2 = np.imag(be * np.conj(de))
    c1 = np.imag(al * np.conj(de) + be * np.conj(ga))
    c0 = np.imag(al * np.conj(ga))
    size = (np.abs(al) + np.abs(be) + np.abs(ga) + np.abs(de)) ** 2
    deg = ~(np.maximum(np.maximum(np.abs(c2), np.abs(c1)), np.abs(c0)) > _DEGENERATE * size)
    disc = c1 * c1 - 4 * c2 * c0
    sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
    q = -0.5 * (c1 + np.where(c1 >= 0, 1.0, -1.0) * sq)          # stable form
    lin = np.abs(c2) <= 1e-14 * np.maximum(np.abs(c1), 1e-300)
    y1 = np.where(lin, -c0 / np.where(c1 != 0, c1, np.nan), q / np.where(c2 != 0, c2, np.nan))
    y2 = np.where(lin, np.nan, c0 / np.where(q != 0, q, np.nan))
    y = np.stack([y1, y2], -1)
    return np.where(deg[..., None], np.nan, y)


def _best(d):
    """``max |d|`` and the better of the two roots: (nf, G) radius, (nf, G, k) point."""
    r = np.max(np.abs(d), axis=-1)
    r = np.where(np.isfinite(r), r, np.inf)
    j = np.argmin(r, axis=-1)
    rr = np.take_along_axis(r, j[..., None], -1)[..., 0]
    dd = np.take_along_axis(d, j[..., None, None], -2)[..., 0, :]
    return rr, dd
