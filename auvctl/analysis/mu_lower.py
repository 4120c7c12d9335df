"""Lower bound of the structured singular value with a verified perturbation.

Every value returned is ``1 / ||Delta||`` for a structured ``Delta`` that makes
``I - M Delta`` singular, checked on the perturbation itself:

1. Scale-free problem. ``M`` is multiplied by a power of two and D-balanced,
   ``M_b = c E_l M E_r^-1`` with block scalars ``E`` (Osborne / Perron
   balancing, or the upper bound's scalings) rounded to powers of two, so
   ``M_b`` is an exact similarity of ``c M``; ``E`` commutes with ``Delta``, hence
   ``det(I - M_b Delta_b) = det(I - M (c Delta_b))`` (Packard & Doyle,
   Automatica 29(1) 1993, for the invariance of mu under these scalings).
   ``M = 0`` gives mu = 0 exactly.
2. Candidates ``(Q, lambda)`` with structured ``||Q|| = 1``: the power iterations
   of :mod:`auvctl.analysis.mu_power` (complex: Packard, Fan & Doyle 1988;
   mixed: Young & Doyle 1990/1997) and, for real scalar parameters, the exact
   two-parameter solves of :mod:`auvctl.analysis.mu_real`. For complex structures
   with an upper bound, the seeded random starts run only at the frequencies where
   the deterministic starts leave the gap above ``CLOSED_RTOL`` (:func:`_staged`).
3. Exact perturbation. ``lambda`` is recomputed as an eigenvalue of ``M_b Q``
   (the real one nearest the candidate's, for structures with real blocks),
   and ``Delta_b = Q / lambda``.
4. Certificate. With ``x`` the right singular vector of
   ``sigma_min(I - M_b Delta_b)``, the rank-one
   ``E = r (Delta_b x)^H / ||Delta_b x||^2`` (``r = (I - M_b Delta_b) x``) makes
   ``I - (M_b + E) Delta_b`` exactly singular; the check is
   ``eps = sigma_min / (||M_b|| ||Delta_b x||) <= tol``: ``Delta`` destabilises a
   matrix within relative distance ``eps`` of the balanced ``M_b``. ``eps`` does
   not depend on the scale of ``M`` and cannot be small for a ``Delta`` that
   leaves ``I - M_b Delta_b`` well conditioned (``eps >= sigma_min / (1 +
   sigma_min)``). With an upper bound given, a candidate above it (beyond
   rounding) is rejected. Candidates are tried best first; the status says
   why the better ones failed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from auvctl.analysis import mu_scaling as sc
from auvctl.analysis.blocks import BlockStructure, MuError
from auvctl.analysis.mu_power import power_search, starts as power_starts
from auvctl.analysis.mu_real import N_CANDIDATES, real_scalar_search
from auvctl.analysis.mu_upper import pow2_scale

__all__ = ["MuLowerBound", "mu_lower_bound", "perturbation_certificate", "ORDER_RTOL"]

ORDER_RTOL = 1e-9     # lower may exceed upper by this relative rounding, no more
#: complex structures: a frequency whose verified lower bound from the deterministic starts is
#: within this of the upper bound gets no random starts (see :func:`_staged`)
CLOSED_RTOL = 1e-7
_REAL_IMAG = 1e-8     # |Im lambda| / |lambda| accepted as a real eigenvalue (rounded off)

STATUS_VERIFIED = "verified"
STATUS_ZERO = "zero matrix"
STATUS_NONE = "no destabilising perturbation found"
STATUS_NOT_SINGULAR = "candidates failed the singularity certificate"
STATUS_ABOVE_UPPER = "candidates exceeded the upper bound"


@dataclass(frozen=True)
class MuLowerBound:
    """Verified lower bound of mu over a frequency stack (``nf`` = 1 for one matrix).

    Fields
    ------
    lower : (nf,) ndarray
        The mu lower bound; 0 where no destabilising perturbation was verified
        (and where ``M = 0``, for which mu = 0 exactly).
    delta : (nf, n_in, n_out) ndarray
        Structured perturbation with ``sigma_max(delta) = 1 / lower`` and
        ``det(I - M delta) = 0`` (zeros where ``lower`` is 0).
    residual : (nf,) ndarray
        Certificate ``eps``: ``delta`` makes ``I - M' delta`` singular for an
        ``M'`` within relative distance ``eps`` of the D-balanced ``M``
        (``<= tol`` where verified, NaN where ``lower`` is 0).
    verified : (nf,) bool ndarray
        ``delta`` passed the checks (structure, certificate, ``lower <= upper``
        when an upper bound was given); equal to ``lower > 0``.
    status : (nf,) ndarray of str
        ``"verified"``, ``"zero matrix"``, ``"no destabilising perturbation
        found"``, or why no candidate passed (``"candidates failed the
        singularity certificate"``, ``"candidates exceeded the upper bound"``).
    n_rejected : (nf,) int ndarray
        Candidates better than the returned one that failed the checks.
    blocks : BlockStructure
    """

    lower: np.ndarray
    delta: np.ndarray
    residual: np.ndarray
    verified: np.ndarray
    status: np.ndarray
    n_rejected: np.ndarray
    blocks: BlockStructure


def mu_lower_bound(M, blocks, *, restarts: int = 6, iterations: int = 40,
                   seed: int = 0, upper=None, tol: float = 1e-8,
                   real_search: bool = True) -> MuLowerBound:
    """Lower bound of the structured singular value of ``M``.

    Parameters
    ----------
    M : array_like, (n_out, n_in) or (nf, n_out, n_in), complex
    blocks : BlockStructure, sequence of Block, or MATLAB N x 2 description
    restarts : int
        Number of power-iteration starts per frequency (deterministic, from ``seed``).
    iterations : int
        Power iterations per start.
    seed : int
        Seed of the random starts.
    upper : MuUpperBound or array_like (nf,), optional
        Candidates above its bound (relative rounding ``ORDER_RTOL``) are
        rejected; a MuUpperBound's scalings also balance ``M`` and supply one
        start.
    tol : float
        Largest accepted certificate ``eps`` (relative backward error of the
        singularity of ``I - M delta`` on the balanced matrix).
    real_search : bool
        Structures of real scalar parameters only (1x1 real blocks): add the
        exact two-parameter solves of :mod:`auvctl.analysis.mu_real` to the
        power iteration (False: the power iteration alone, for comparison).

    Returns
    -------
    MuLowerBound
        Fields ``lower``, ``delta``, ``residual``, ``verified``, ``status``,
        ``n_rejected``, ``blocks``.

    Raises
    ------
    MuError
        On a matrix that does not match the block structure, is not finite,
        or on invalid options.
    """
    bs = BlockStructure.coerce(blocks)
    Mf = bs.validate(M)
    if not (isinstance(restarts, (int, np.integer)) and restarts >= 1):
        raise MuError(f"restarts must be an integer >= 1, got {restarts!r}")
    if not (isinstance(iterations, (int, np.integer)) and iterations >= 1):
        raise MuError(f"iterations must be an integer >= 1, got {iterations!r}")
    if not (tol > 0):
        raise MuError(f"tol must be > 0, got {tol!r}")
    nf, no, ni = Mf.shape
    up = _upper_values(upper, nf)
    zero = ~(np.abs(Mf).max(axis=(1, 2)) > 0)
    Mb, c, e = _balanced(Mf, bs, upper)
    # candidates (nf, C, ni, no) structured Q with ||Q|| = 1 and eigenvalue guesses
    st, n_first = _start_vectors(bs, Mb, restarts, seed, upper, e)
    if not bs.has_real and np.all(np.isfinite(up)) and len(st) > n_first:
        return _staged(bs, Mb, c, st, n_first, iterations, up, tol, zero)
    Qs, lams = _power_candidates(bs, Mb, st, iterations)
    if real_search and ni >= 2 and all(b.is_real and b.rows == 1 for b in bs.blocks):
        lams = _exact(bs, Mb, Qs, lams)[0]          # exact real eigenvalues: valid starts
        Qr, lr = _real_candidates(Mb, Qs, lams, up * c)
        Qs, lams = np.concatenate([Qs, Qr], 1), np.concatenate([lams, lr], 1)
    lower, delta, resid, status, nrej = _select(bs, Mb, c, Qs, lams, up, tol)
    status[zero] = STATUS_ZERO
    return MuLowerBound(lower=lower, delta=delta, residual=resid, verified=lower > 0,
                        status=status, n_rejected=nrej, blocks=bs)


def _staged(bs, Mb, c, st, k, iterations, up, tol, zero) -> MuLowerBound:
    """Complex structures with an upper bound: the deterministic starts first, the random ones
    only where the verified bound stays more than ``CLOSED_RTOL`` below the upper bound.

    Each frequency's power iterations are independent of the others and the random starts are
    drawn for every frequency as before, so a frequency that gets them has the same candidates
    as with all starts at once; a frequency that does not has a verified lower bound within
    ``CLOSED_RTOL`` of the upper bound, which more starts could raise by at most that much.
    """
    Qs, lams = _power_candidates(bs, Mb, st[:k], iterations)
    lower, delta, resid, status, nrej = _select(bs, Mb, c, Qs, lams, up, tol)
    rows = np.flatnonzero(~(lower >= up * (1 - CLOSED_RTOL)))
    if rows.size:
        Q2, l2 = _power_candidates(bs, Mb[rows], [v[rows] for v in st[k:]], iterations)
        Qs, lams = np.concatenate([Qs[rows], Q2], 1), np.concatenate([lams[rows], l2], 1)
        sel = _select(bs, Mb[rows], c[rows], Qs, lams, up[rows], tol)
        for full, part in zip((lower, delta, resid, status, nrej), sel):
            full[rows] = part
    status = np.asarray(status).astype(str)
    status[zero] = STATUS_ZERO
    return MuLowerBound(lower=lower, delta=delta, residual=resid, verified=lower > 0,
                        status=status, n_rejected=nrej, blocks=bs)


def perturbation_certificate(M, delta, blocks, upper=None) -> np.ndarray:
    """Certificate ``eps`` (nf,) that ``delta`` destabilises ``M`` (step 4 above).

    ``delta`` makes ``I - M' delta`` singular for an ``M'`` within relative
    distance ``eps`` of the D-balanced ``M`` (power-of-two scalings, so the
    value does not depend on the scale of ``M``); ``mu_lower_bound`` accepts
    ``eps <= tol``. ``delta`` (``(n_in, n_out)`` or ``(nf, n_in, n_out)``) must
    have the block structure (not checked here).
    """
    bs = BlockStructure.coerce(blocks)
    Mf = bs.validate(M)
    D = np.asarray(delta, complex).reshape((-1,) + bs.delta_shape)
    if D.shape[0] != Mf.shape[0]:
        raise MuError(f"delta must hold {Mf.shape[0]} perturbations, got {D.shape[0]}")
    Mb, c, _ = _balanced(Mf, bs, upper)
    Db = D / c[:, None, None]
    return _certificate(Mb, Db, np.linalg.norm(Mb, ord=2, axis=(1, 2)))


# ------------------------------------------------------------------ set-up
def _upper_values(upper, nf):
    if upper is None:
        return np.full(nf, np.nan)
    u = np.asarray(getattr(upper, "upper", upper), float).reshape(-1)
    if u.shape != (nf,):
        raise MuError(f"upper must hold {nf} bounds (one per frequency), got {u.size}")
    return u


def _balanced(Mf, bs, upper):
    """(M_b, c, e): ``M_b = c E_l M E_r^-1``, c and e powers of two (exact)."""
    c0 = pow2_scale(Mf)
    M1 = Mf * c0[:, None, None]
    d0 = getattr(upper, "d_scalars", None)
    if d0 is not None and (np.shape(d0) != (Mf.shape[0], bs.n_blocks)
                           or not np.all(np.isfinite(d0) & (np.asarray(d0) > 0))):
        d0 = None
    e = sc.balance(M1, bs, d0)
    e = e * sc.balance(sc.scale(M1, bs, e), bs)          # a second pass: ratios to 1e12
    e = np.ldexp(1.0, np.round(np.log2(e)).astype(int))
    M2 = sc.scale(M1, bs, e)
    c1 = pow2_scale(M2)
    return M2 * c1[:, None, None], c0 * c1, e


def _start_vectors(bs, Mb, restarts, seed, upper, e):
    """(starts, k): start vectors of the power iteration (list of (nf, 1, ni)), the k deterministic
    ones first (the dominant singular vector and, with an upper bound's scalings, its scaled
    singular vector), then the seeded random ones."""
    nf = Mb.shape[0]
    extra = None
    Dl, Dr = getattr(upper, "D_left", None), getattr(upper, "D_right", None)
    if Dl is not None and np.shape(Dr)[:1] == (nf,) and np.shape(Dl)[:1] == (nf,):
        # right singular vector of D_l M D_r^-1, mapped to the coordinates of M_b
        er = np.concatenate([np.repeat(e[:, [i]], b.rows, 1) for i, b in enumerate(bs.blocks)], 1)
        el = np.concatenate([np.repeat(e[:, [i]], b.cols, 1) for i, b in enumerate(bs.blocks)], 1)
        M = Mb / el[:, :, None] * er[:, None, :]          # c M
        try:
            Ms = Dl @ M @ np.linalg.inv(Dr)
            v = np.conj(np.linalg.svd(Ms)[2][:, 0, :])
            extra = er * np.linalg.solve(Dr, v[..., None])[..., 0]
        except np.linalg.LinAlgError:
            extra = None
        if extra is not None and not np.all(np.isfinite(extra)):
            extra = None
    return power_starts(Mb, restarts, seed, extra), 1 + (extra is not None)


def _power_candidates(bs, Mb, st, iterations):
    """Power-iteration candidates (Q, lambda) per frequency and start, Q with ||Q|| = 1."""
    nf = Mb.shape[0]
    R = len(st)
    val, Q, lam = power_search(bs, Mb, st, iterations)
    qn = np.linalg.norm(Q, ord=2, axis=(1, 2))
    ok = (val > 0) & (qn > 0) & np.isfinite(val)
    qs = np.where(ok, qn, 1.0)
    Q = np.where(ok[:, None, None], Q / qs[:, None, None], 0.0)
    lam = np.where(ok, lam / qs, np.nan)
    return Q.reshape((nf, R) + Q.shape[1:]), lam.reshape(nf, R)


def _real_candidates(Mb, Qs, lams, up_b):
    """Exact real-parameter search, started from the best power-iteration point.

    Real ``M_b`` (where the quadratic of :mod:`auvctl.analysis.mu_real` vanishes)
    is skipped: the vertex enumeration of the power phase is exact there.
    """
    nf, k = Mb.shape[0], Mb.shape[1]
    Q = np.zeros((nf, N_CANDIDATES, k, k), complex)
    lam = np.full((nf, N_CANDIDATES), np.nan)
    rows = np.flatnonzero(np.any(Mb.imag != 0, axis=(1, 2)))
    if rows.size == 0:
        return Q, lam
    Mb, Qs, lams, up_b = Mb[rows], Qs[rows], lams[rows], up_b[rows]
    nf = rows.size
    val = np.where(np.isfinite(lams), np.abs(lams), 0.0)
    j = np.argmax(val, axis=1)
    v = val[np.arange(nf), j]
    q = np.diagonal(Qs[np.arange(nf), j], axis1=1, axis2=2).real
    with np.errstate(all="ignore"):
        d0 = np.where((v > 0)[:, None], q / np.where(v > 0, lams[np.arange(nf), j].real, 1.0)[:, None], np.nan)
        r0 = np.where(v > 0, 1.0 / np.where(v > 0, v, 1.0), np.inf)
    rho = np.where(np.isfinite(up_b) & (up_b > 0), 1.0 / np.where(up_b > 0, up_b, 1.0),
                   np.where(np.isfinite(r0), r0, 1.0))
    D = real_scalar_search(Mb, rho, r0, d0)                      # (nf, C, k)
    C = D.shape[1]
    r = np.max(np.abs(D), axis=2)
    ok = np.isfinite(r) & (r > 0)
    rs = np.where(ok, r, 1.0)
    idx = np.arange(k)
    Qn = np.zeros(D.shape + (k,), complex)
    Qn[..., idx, idx] = np.where(ok[..., None], D / rs[..., None], 0.0)
    Q[rows, :C] = Qn
    lam[rows, :C] = np.where(ok, 1.0 / rs, np.nan)
    return Q, lam


# ------------------------------------------------------------ verification
def _select(bs, Mb, c, Qs, lams, up, tol):
    """Best verified candidate per frequency (see the module docstring)."""
    nf, C = lams.shape
    no, ni = Mb.shape[1], Mb.shape[2]
    lam, D = _exact(bs, Mb, Qs, lams)                       # (nf, C), (nf, C, ni, no)
    val = np.where(np.isfinite(lam), np.abs(lam), 0.0)      # ||Q|| = 1: value 1 / ||Delta_b||
    order = np.argsort(-val, axis=1)
    lower, resid = np.zeros(nf), np.full(nf, np.nan)
    delta = np.zeros((nf, ni, no), complex)
    status = np.full(nf, STATUS_NONE, dtype=object)
    nrej = np.zeros(nf, dtype=int)
    mn = np.linalg.norm(Mb, ord=2, axis=(1, 2))
    todo = np.arange(nf)
    for j in range(C):
        idx = order[todo, j]
        v = val[todo, idx]
        todo = todo[v > 0]
        if todo.size == 0:
            break
        idx = order[todo, j]
        Db = D[todo, idx]
        dn = np.linalg.norm(Db, ord=2, axis=(1, 2))
        eps = _certificate(Mb[todo], Db, mn[todo])
        low = 1.0 / (dn * c[todo])
        struct = bs.structure_error(Db) <= 1e-12 * dn
        sing = struct & (eps <= tol) & np.isfinite(low) & (low > 0)
        order_ok = ~(low > up[todo] * (1 + ORDER_RTOL))      # NaN upper: no comparison
        good = sing & order_ok
        fin = todo[good]
        lower[fin], resid[fin] = low[good], eps[good]
        delta[fin] = Db[good] * c[fin, None, None]
        status[fin] = STATUS_VERIFIED
        bad = ~good
        first = bad & (nrej[todo] == 0)
        status[todo[first & ~sing]] = STATUS_NOT_SINGULAR
        status[todo[first & sing & ~order_ok]] = STATUS_ABOVE_UPPER
        nrej[todo[bad]] += 1
        todo = todo[bad]
    return lower, delta, resid, status.astype(str), nrej


def _exact(bs, Mb, Qs, lams):
    """Eigenvalue of ``M_b Q`` nearest each guess (real for real blocks) and ``Q / lambda``."""
    nf, C = lams.shape
    ok = np.isfinite(lams)
    Q = np.where(ok[..., None, None], Qs, 0.0)
    with np.errstate(all="ignore"):
        ev = np.linalg.eigvals(Mb[:, None] @ Q)                    # (nf, C, no)
    ev = np.where(np.isfinite(ev), ev, np.nan)
    g = np.where(ok, lams, 0.0)
    if bs.has_real:
        real = np.abs(ev.imag) <= _REAL_IMAG * np.abs(ev)
        ev = np.where(real, ev.real + 0j, np.nan)
    dist = np.abs(ev - g[..., None])
    dist = np.where(np.isfinite(dist), dist, np.inf)
    k = np.argmin(dist, axis=2)
    lam = np.take_along_axis(ev, k[..., None], 2)[..., 0]
    lam = np.where(ok & np.isfinite(lam) & (np.abs(lam) > 0), lam, np.nan)
    with np.errstate(all="ignore"):
        D = Q / np.where(np.isfinite(lam), lam, 1.0)[..., None, None]
    return lam, np.where(np.isfinite(lam)[..., None, None], D, 0.0)


def _certificate(Mb, D, mn):
    """``sigma_min(I - M_b D) / (||M_b|| ||D x||)`` (x: its right singular vector)."""
    no = Mb.shape[1]
    with np.errstate(all="ignore"):
        _, s, Vh = np.linalg.svd(np.eye(no) - Mb @ D)
        x = np.conj(Vh[:, -1, :])
        dx = np.linalg.norm(np.einsum("fij,fj->fi", D, x), axis=1)
        eps = s[:, -1] / (mn * dx)
    return np.where(np.isfinite(eps), eps, np.inf)
