"""Upper bound of the structured singular value (D and D,G scalings).

For ``M`` (``n_out x n_in``) and a block structure, the bound is the smallest
``beta`` for which scalings ``D_l, D_r > 0`` (commuting with ``Delta``) and, for
real blocks, ``G`` exist with

    M^H D_l^2 M + j (G M - M^H G^H) - beta^2 D_r^2  <=  0                  (*)

(complex structures: ``G = 0`` and ``beta = min sigma_max(D_l M D_r^-1)``;
Doyle 1982; Packard & Doyle, Automatica 29(1) 1993; mixed real / complex:
Fan, Tits & Doyle, IEEE TAC 36(1) 1991, the bound SLICOT AB13MD computes).
(*) is a generalised eigenvalue problem (GEVP) in the affine variables
``(D^2, G)``; it is quasi-convex and solved here, for all frequencies at once,
by the method of centres (Boyd & El Ghaoui, "Method of centers for minimizing
generalized eigenvalues", Linear Algebra Appl. 188, 1993; Boyd et al.,
*Linear Matrix Inequalities in System and Control Theory*, SIAM 1994,
chapter 2) with damped Newton centring, started from block Osborne or Perron
balancing (Packard & Doyle 1993). Every reported bound is recomputed from the
final scalings on the original ``M``, so it is a certified upper bound up to
rounding.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from auvctl.analysis.blocks import BlockStructure, MuError
from auvctl.analysis import mu_scaling as sc

__all__ = ["MuUpperBound", "mu_upper_bound", "pow2_scale"]


@dataclass(frozen=True)
class MuUpperBound:
    """Upper bound of mu over a frequency stack (``nf`` = 1 for one matrix).

    Fields
    ------
    upper : (nf,) ndarray
        The mu upper bound ``beta`` at each frequency.
    d_scalars : (nf, n_blocks) ndarray
        Positive scalar scaling ``d_i`` of every block whose D scaling is a
        scalar (full blocks, 1x1 scalars), normalised so that the last block
        has ``d = 1`` (``upper = sigma_max(D_left M D_right^-1)`` for complex
        structures). NaN for repeated scalar blocks of size ``k > 1``, whose
        scaling is a ``k x k`` matrix (see ``D_left``/``D_right``).
    D_left : (nf, n_out, n_out) ndarray
        Left scaling (block diagonal, Hermitian positive definite).
    D_right : (nf, n_in, n_in) ndarray
        Right scaling; same blocks as ``D_left`` (``d_i I_cols`` on the left,
        ``d_i I_rows`` on the right for full blocks).
    G : (nf, n_in, n_out) ndarray
        G scaling of real blocks (zero for complex structures), such that
        ``M^H D_left^2 M + 1j (G M - M^H G^H) - upper^2 D_right^2 <= 0``.
    iterations : (nf,) int ndarray
        Method-of-centres iterations used.
    converged : (nf,) bool ndarray
        Relative GEVP gap below ``tol`` (the bound is valid either way).
    blocks : BlockStructure
    """

    upper: np.ndarray
    d_scalars: np.ndarray
    D_left: np.ndarray
    D_right: np.ndarray
    G: np.ndarray
    iterations: np.ndarray
    converged: np.ndarray
    blocks: BlockStructure


def mu_upper_bound(M, blocks, *, tol: float = 1e-7, max_iter: int = 300,
                   d_init=None) -> MuUpperBound:
    """Upper bound of the structured singular value of ``M``.

    Parameters
    ----------
    M : array_like, (n_out, n_in) or (nf, n_out, n_in), complex
        One matrix or a frequency response stack.
    blocks : BlockStructure, sequence of Block, or MATLAB N x 2 description
        ``Delta_i`` is ``k1 x k2`` and ``M`` must be ``sum(k2) x sum(k1)``.
    tol : float
        Relative tolerance on the squared bound (GEVP gap of the centre).
    max_iter : int
        Maximum method-of-centres iterations per frequency.
    d_init : array_like (nf, n_blocks), optional
        Scalar block scalings to try as start (e.g. the neighbour's optimum);
        used where they beat the balancing start.

    Returns
    -------
    MuUpperBound
        Fields ``upper``, ``d_scalars``, ``D_left``, ``D_right``, ``G``,
        ``iterations``, ``converged``, ``blocks``.

    Raises
    ------
    MuError
        If ``M`` does not match the block structure or is not finite.
    """
    bs = BlockStructure.coerce(blocks)
    Mf = bs.validate(M)
    if not (tol > 0):
        raise MuError(f"tol must be > 0, got {tol!r}")
    if not (isinstance(max_iter, (int, np.integer)) and max_iter >= 1):
        raise MuError(f"max_iter must be an integer >= 1, got {max_iter!r}")
    nf = Mf.shape[0]
    if d_init is not None:
        d_init = np.asarray(d_init, dtype=float)
        if d_init.shape != (nf, bs.n_blocks) or not np.all(d_init > 0):
            raise MuError(f"d_init must be positive with shape {(nf, bs.n_blocks)}, "
                          f"got shape {d_init.shape}")
    # Extreme scales: mu(c M) = c mu(M); solve for c M with c a power of two
    # (exact) that brings the largest entry to [1, 2), unscale at the end.
    c = pow2_scale(Mf)
    Mc = Mf * c[:, None, None]
    # Complex structures: mu(M) = mu(M^H) for Delta^H; solve on the smaller side.
    flip = (not bs.has_real) and Mf.shape[1] < Mf.shape[2]
    Mw = np.conj(np.swapaxes(Mc, 1, 2)) if flip else Mc
    bw = bs.transposed() if flip else bs
    if d_init is not None and flip:
        d_init = 1.0 / d_init

    # Balancing start: M_b = E_l M E_r^-1 / s with block-scalar E.
    e = sc.balance(Mw, bw, d_init)
    Mb = sc.scale(Mw, bw, e)
    s = np.linalg.norm(Mb, ord=2, axis=(1, 2))
    zero = ~(np.abs(Mf).max(axis=(1, 2)) > 0)          # M = 0: mu = 0 exactly
    Mb = Mb / np.where(zero, 1.0, s)[:, None, None]

    par = sc.Param(bw)
    pblocks, gblocks, iters, conv = _centres(Mb, bw, par, tol, max_iter, ~zero)
    # Back to the coordinates of Mw: Q = E^2 P, Gamma = s E^2 G (block scalars).
    for i in range(bw.n_blocks):
        pblocks[i] = pblocks[i] * (e[:, i] ** 2)[:, None, None]
    for i, g in gblocks.items():
        gblocks[i] = g * (s * e[:, i] ** 2)[:, None, None]
    if flip:
        pblocks = [np.linalg.inv(p) for p in pblocks]
    scale = pblocks[-1][:, 0, 0].real.copy()
    pblocks = [p / scale[:, None, None] for p in pblocks]
    gblocks = {i: g / scale[:, None, None] for i, g in gblocks.items()}

    Dl2, Dr2 = sc.assemble_d(bs, pblocks)
    Gm = sc.assemble_g(bs, gblocks, nf)
    upper = sc.certified_bound(Mc, Dl2, Dr2, Gm, bs.has_real) / c
    upper[zero] = 0.0
    Gm = Gm / c[:, None, None]          # the G of M (the LMI is homogeneous of degree 2)
    d_scalars = np.full((nf, bs.n_blocks), np.nan)
    for i, b in enumerate(bs.blocks):
        if b.scalar_scaling:
            d_scalars[:, i] = np.sqrt(pblocks[i][:, 0, 0].real)
    Dl, Dr = sc.assemble_d(bs, pblocks, 0.5)
    return MuUpperBound(
        upper=upper, d_scalars=d_scalars, D_left=Dl, D_right=Dr, G=Gm,
        iterations=iters, converged=conv, blocks=bs)


def pow2_scale(M) -> np.ndarray:
    """Powers of two ``c`` (nf,) with ``max |c M[k]|`` in [1, 2) (1 where ``M[k] = 0``).

    Subnormal matrices (largest entry below 2^-1022) are brought to [2^-52, 2).

    Multiplying by a power of two is exact, so ``mu(M) = mu(c M) / c`` holds in
    floating point; it keeps ``M^H M`` and the LMI of (*) clear of overflow
    and underflow for matrices from about 1e-300 to 1e300.
    """
    amax = np.abs(M).max(axis=(1, 2))
    pos = amax > 0
    e = np.zeros(amax.shape)
    e[pos] = np.floor(np.log2(amax[pos]))
    return np.ldexp(1.0, np.clip(-e, -1022, 1022).astype(int))   # subnormals: [2^-52, 2)


# --------------------------------------------------------------------------
# Method of centres for  min lambda  s.t.  lambda B(x) - A(x) > 0, with a
# log-det barrier on the D blocks and a pull towards D = I, G = 0 (which only
# selects the point in directions the problem does not depend on).
# --------------------------------------------------------------------------
_THETA = 0.15        # lambda <- lambda_max + THETA * (lambda - lambda_max)
_CENTRED = 0.2       # Newton decrement accepted as "centred"
_NEWTON_MAX = 6      # Newton steps per centring


def _centres(Mb, bs, par, tol, max_iter, active0):
    nf = Mb.shape[0]
    A0, Ai = par.lmi_a(Mb)                 # (nf, ni, ni), (nf, p, ni, ni)
    B0, Bi = par.B0, par.Bi                # (ni, ni), (p, ni, ni)
    p = par.n_vars
    x = np.tile(par.x0, (nf, 1))
    iters = np.zeros(nf, dtype=int)
    conv = np.ones(nf, dtype=bool)
    if p == 0:
        return par.pblocks(x), par.gblocks(x), iters, conv
    lam_cur = par.lam_max(x, A0, Ai)
    best_x, best = x.copy(), lam_cur.copy()
    act = np.flatnonzero(active0 & (lam_cur > 0))
    conv[act] = False
    # working arrays hold the active frequencies only (compacted when some finish)
    A0, Ai, xa = A0[act], Ai[act], x[act]
    la = lam_cur[act] + 0.1 * np.abs(lam_cur[act]) + 1e-12
    x_prev, la_prev = xa.copy(), np.full(act.size, np.nan)
    # The predictor cuts the Newton steps about 3x with real blocks (D and G scalings);
    # on complex structures it saves less than the extra eigenvalue evaluation costs
    # and is not used (those results stay as before, to rounding).
    predict = not par.complex_only
    for _ in range(max_iter):
        if act.size == 0:
            break
        iters[act] += 1
        Fi = la[:, None, None, None] * Bi[None] - Ai
        F0 = la[:, None, None] * B0[None] - A0
        work = np.arange(act.size)
        failed = np.zeros(act.size, dtype=bool)
        for k in range(_NEWTON_MAX):
            sub = k > 0 and work.size < act.size
            g, H = _lmi_derivs(F0[work] if sub else F0, Fi[work] if sub else Fi, xa[work])
            gr, Hr = par.reg_derivs(xa[work])
            dx, dec = _newton(g + gr, H + Hr)
            bad = ~np.isfinite(dec)
            failed[work[bad]] = True
            dec = np.where(bad, 0.0, dec)
            dx = np.where(bad[:, None], 0.0, dx)
            t = np.where(dec > 0.25, 1.0 / (1.0 + dec), 1.0)
            xa[work] += t[:, None] * dx
            work = work[dec > _CENTRED]
            if work.size == 0:
                break
        lc = par.lam_max(xa, A0, Ai)
        ok = np.isfinite(lc) & ~failed
        better = ok & (lc < best[act])
        best[act[better]] = lc[better]
        best_x[act[better]] = xa[better]
        gap = la - lc
        done = ~ok | (lc <= 0) | (gap <= tol * np.abs(lc))
        conv[act[done & ok]] = True
        la_new = np.where(ok, lc + _THETA * np.maximum(gap, 0.0), la)
        if predict:
            # Secant predictor along the central path x*(lambda): extrapolate the last two
            # centres to the new lambda; kept only where it is strictly inside the LMI
            # (so the damped Newton steps start feasible), else the centre itself.
            den = la - la_prev
            r = np.where(np.isfinite(den) & (den < 0) & ok,
                         (la_new - la) / np.where(den < 0, den, -1.0), 0.0)
            xp = xa + r[:, None] * (xa - x_prev)
            lp = par.lam_max(xp, A0, Ai)
            take = (r > 0) & np.isfinite(lp) & (lp < la_new - 0.05 * (la_new - lc))
            x_prev, la_prev = xa.copy(), la
            xa = np.where(take[:, None], xp, xa)
        la = la_new
        keep = ~done
        if not keep.all():
            act, A0, Ai, xa, la = act[keep], A0[keep], Ai[keep], xa[keep], la[keep]
            if predict:
                x_prev, la_prev = x_prev[keep], la_prev[keep]
    return par.pblocks(best_x), par.gblocks(best_x), iters, conv


def _lmi_derivs(F0, Fi, x):
    """Gradient and Hessian of -log det(F0 + sum x_i F_i), batched."""
    nf, p, n = Fi.shape[0], Fi.shape[1], Fi.shape[2]
    F = F0 + (x[:, None, :] @ Fi.reshape(nf, p, n * n)).reshape(nf, n, n)
    Finv = np.linalg.inv(F)
    U = Finv[:, None] @ Fi
    g = -np.trace(U, axis1=2, axis2=3).real
    # H_ij = Re tr(U_i U_j) = sum_ab U_i[a, b] U_j[b, a]: one batched matrix product
    Ut = np.swapaxes(U, 2, 3).reshape(nf, p, n * n)
    H = (U.reshape(nf, p, n * n) @ np.swapaxes(Ut, 1, 2)).real
    return g, H


def _newton(g, H):
    """Jacobi-scaled Newton step and decrement, batched (NaN decrement: breakdown)."""
    dg = np.diagonal(H, axis1=1, axis2=2)
    bad = ~np.all(np.isfinite(dg) & (dg > 0), axis=1) | ~np.all(np.isfinite(g), axis=1)
    d = np.sqrt(np.where(bad[:, None], 1.0, np.maximum(dg, 1e-300)))
    Hs = np.where(bad[:, None, None], np.eye(H.shape[1]), H / (d[:, :, None] * d[:, None, :]))
    Hs = Hs + 1e-13 * np.eye(H.shape[1])
    rhs = np.where(bad[:, None], 0.0, g / d)
    try:
        y = np.linalg.solve(Hs, -rhs[..., None])[..., 0]
    except np.linalg.LinAlgError:
        y = np.full_like(g, np.nan)
    dx = y / d
    dec2 = -np.einsum("fi,fi->f", np.where(bad[:, None], 0.0, g), dx)
    dec = np.sqrt(np.where((dec2 >= 0) & ~bad, dec2, np.nan))
    return dx, dec
