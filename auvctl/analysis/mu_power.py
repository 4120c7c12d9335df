"""Power iterations for the mu lower bound (helpers of :mod:`auvctl.analysis.mu_lower`).

mu(M) = max over structured Q with ||Q|| <= 1 of rho(M Q) for complex
structures (Doyle 1982; Packard & Doyle, Automatica 29(1) 1993)
and of the largest real eigenvalue modulus rho_R(M Q) for mixed ones (Young &
Doyle, "Computation of mu with real and complex uncertainties", CDC 1990;
IEEE TAC 42(1) 1997). Any such Q with eigenvalue lambda gives the perturbation
``Delta = Q / lambda`` with ``det(I - M Delta) = 0`` and
``||Delta|| = ||Q|| / |lambda|``; :mod:`auvctl.analysis.mu_lower` recomputes
lambda as an eigenvalue of ``M Q`` and verifies every such perturbation.

Complex blocks: the power iteration of Packard, Fan & Doyle (1988) in the form
of Packard & Doyle (1993): ``a = M b``, ``w = M^H z``, with
``b = Q a``, ``z = Q^H w`` and Q aligned per block (full block:
``Q_i = w_i a_i^H / (|w_i| |a_i|)``; repeated scalar: ``q_i = a_i^H w_i /
|a_i^H w_i|``), from several starts (dominant singular vector, the upper
bound's scaled singular vectors, seeded random vectors). Real blocks
(Young-Doyle conditions ``b_i = q_i a_i``, ``z_i = q_i w_i``, ``q_i in
[-1, 1]``): the complexified iteration is followed by a Newton/ascent
iteration that makes the eigenvalue real (rotating the complex blocks' phase
or moving the ``q_i``) and increases its modulus along the realness manifold.
"""

from __future__ import annotations

import numpy as np

from auvctl.analysis.blocks import Block, BlockStructure

__all__ = ["power_search", "starts"]

_EPS = 1e-300
_VERTEX_MAX = 8      # pure real structures: enumerate q vertices up to this many


def power_search(bs, Mn, starts, iterations):
    """Best ``(value, Q, lambda)`` of each start, arrays over ``nf * len(starts)``.

    ``Mn`` (nf, no, ni) is the (balanced, normalised) matrix, ``starts`` a
    list of (nf, 1, ni) start vectors ``b``; row ``f * R + j`` is start ``j``
    of frequency ``f``. ``value = |lambda| / ||Q||`` with lambda an
    (approximate) eigenvalue of ``M Q``, real for structures with real blocks.
    """
    nf, no, ni = Mn.shape
    cbs = BlockStructure(tuple(Block("complex_repeated", b.rows, b.cols) if b.is_real else b
                               for b in bs.blocks))
    R = len(starts)
    Mr = np.repeat(Mn, R, axis=0)                       # (nf*R, no, ni)
    b = np.concatenate(starts, axis=1).reshape(nf * R, ni)
    w = b.copy()
    Q = None
    for _ in range(iterations):
        a = _unit(np.einsum("fij,fj->fi", Mr, b))
        Q = _align(cbs, a, w)
        z = np.einsum("fji,fj->fi", np.conj(Q), w)           # Q^H w
        w = _unit(np.einsum("fji,fj->fi", np.conj(Mr), z))   # M^H z
        Q = _align(cbs, a, w)
        b = np.einsum("fij,fj->fi", Q, a)
    if bs.has_real:
        return _mixed(bs, Mr, Q, R)
    best = np.zeros(nf * R)
    bestQ = np.zeros((nf * R, ni, no), complex)
    bestlam = np.ones(nf * R, complex)
    lam, a, zH = _triplet(Mr @ Q)
    for it in range(6):   # polish with the eigen-triplet of M Q (exact, then RQI)
        if it:
            lam, a, zH = _track(Mr @ Q, lam, a, zH)
        val = np.abs(lam) / np.maximum(_qnorm(bs, Q), _EPS)
        take = val > best
        best, bestQ, bestlam = (np.where(take, val, best),
                                np.where(take[:, None, None], Q, bestQ),
                                np.where(take, lam, bestlam))
        w = _unit(np.einsum("fji,fj->fi", np.conj(Mr), np.conj(zH)))
        Q = _align(cbs, _unit(a), w)
    return best, bestQ, bestlam


def starts(Mn, restarts, seed, extra=None):
    """Start vectors b, list of (nf, 1, ni): dominant right singular vector,
    the rows of ``extra`` (nf, ni) if given, then seeded random vectors."""
    nf, no, ni = Mn.shape
    out = [np.conj(np.linalg.svd(Mn)[2][:, :1, :])]
    if extra is not None:
        out.append(np.asarray(extra, complex)[:, None, :])
    rng = np.random.default_rng(seed)
    while len(out) < restarts:
        out.append(rng.standard_normal((nf, 1, ni)) + 1j * rng.standard_normal((nf, 1, ni)))
    return out


def _unit(v):
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), _EPS)


def _unit_safe(v):
    """Unit vectors robust to overflow (RQI solves near an eigenvalue)."""
    m = np.abs(v).max(axis=-1, keepdims=True)
    m = np.where(np.isfinite(m) & (m > _EPS), m, 1.0)
    v = v / m
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), _EPS)


def _align(bs, a, w):
    """Structured Q (B, ni, no) aligning a (B, no) with w (B, ni) per block."""
    B = a.shape[0]
    no, ni = bs.m_shape
    Q = np.zeros((B, ni, no), complex)
    for blk, rs, cs in zip(bs.blocks, bs.m_row_slices, bs.m_col_slices):
        ai, wi = a[:, rs], w[:, cs]
        if blk.kind == "complex_full":
            Q[:, cs, rs] = _unit(wi)[:, :, None] * np.conj(_unit(ai))[:, None, :]
        else:
            ip = np.einsum("fi,fi->f", np.conj(ai), wi)
            q = np.where(np.abs(ip) > _EPS, ip / np.maximum(np.abs(ip), _EPS), 1.0)
            if blk.is_real:
                q = np.clip(q.real, -1.0, 1.0)
            Q[:, cs, rs] = q[:, None, None] * np.eye(blk.rows)
    return Q


def _qnorm(bs, Q):
    """||Q|| for the block-diagonal Q of this module (max over block norms)."""
    out = np.zeros(Q.shape[0])
    for blk, rs, cs in zip(bs.blocks, bs.m_row_slices, bs.m_col_slices):
        Qi = Q[:, cs, rs]
        # full blocks of Q are rank one (built by _align): spectral = Frobenius
        n = np.sqrt(np.sum(np.abs(Qi) ** 2, axis=(1, 2))) if blk.kind == "complex_full" \
            else np.abs(Qi[:, 0, 0])
        out = np.maximum(out, n)
    return out


def _triplet(MQ, target=None):
    """Eigenvalue (largest modulus, or nearest ``target``), right vector, left row."""
    MQ = np.where(np.isfinite(MQ), MQ, 0.0)
    lam, V = np.linalg.eig(MQ)
    if target is None:
        k = np.argmax(np.abs(lam), axis=1)
    else:
        k = np.argmin(np.abs(lam - target[:, None]), axis=1)
    r = np.arange(MQ.shape[0])
    try:
        Vi = np.linalg.inv(V)
    except np.linalg.LinAlgError:
        Vi = np.linalg.pinv(V)
    return lam[r, k], V[r, :, k], Vi[r, k, :]


def _track(MQ, lam, a, zH, steps: int = 2):
    """Two-sided Rayleigh quotient iteration from an eigen-triplet estimate."""
    with np.errstate(all="ignore"):
        lam, a, zH = _rqi(MQ, lam, a, zH, steps)
    ok = np.all(np.isfinite(a), axis=1) & np.all(np.isfinite(zH), axis=1) & np.isfinite(lam)
    if not ok.all():
        bad = np.flatnonzero(~ok)
        l2, a2, z2 = _triplet(MQ[bad])
        lam, a, zH = lam.copy(), a.copy(), zH.copy()
        lam[bad], a[bad], zH[bad] = l2, a2, z2
    return lam, a, zH


def _rqi(MQ, lam, a, zH, steps):
    I = np.eye(MQ.shape[1])
    for _ in range(steps):
        lam = np.where(np.isfinite(lam), lam, 0.0)
        sig = lam + 1e-13 * np.maximum(np.abs(lam), 1e-300) * (1 + 1j)
        A = MQ - sig[:, None, None] * I
        try:
            a = _unit_safe(np.linalg.solve(A, a[..., None])[..., 0])
            z = np.linalg.solve(np.conj(np.swapaxes(A, 1, 2)), np.conj(zH)[..., None])[..., 0]
        except np.linalg.LinAlgError:
            return np.full_like(lam, np.nan), a, zH
        zH = np.conj(_unit_safe(z))
        za = np.einsum("fi,fi->f", zH, a)
        zH = zH / np.where(np.abs(za) > _EPS, za, 1.0)[:, None]
        lam = np.einsum("fi,fij,fj->f", zH, MQ, a)
    return lam, a, zH


def _mixed(bs, Mr, Q0, R, outer: int = 12, newton: int = 4):
    """Real-eigenvalue search for mixed structures; returns (value, Q, lambda).

    Alternates Newton steps that make the tracked eigenvalue of ``M Q`` real
    (minimum-norm steps in v = (phase of the complex blocks, q_real)) with a
    trust-region ascent step of ``|lambda|`` tangent to the realness manifold;
    a step that does not improve the verified value is undone and the trust
    radius halved. Every third round re-aligns the complex blocks (power step).
    """
    B = Mr.shape[0]
    real = [i for i, b in enumerate(bs.blocks) if b.is_real]
    cplx = [i for i, b in enumerate(bs.blocks) if not b.is_real]
    rs, cs = bs.m_row_slices, bs.m_col_slices
    Q = Q0.copy()
    for i in real:     # start the real q_i at the real part of the complex phase
        Q[:, cs[i], rs[i]] = np.clip(Q[:, cs[i], rs[i]].real, -1, 1)
    best = np.zeros(B)
    bestQ = Q.copy()
    bestlam = np.ones(B, complex)
    rho = np.full(B, 0.2)

    def jac(Q, a, zH):
        cols = []
        if cplx:
            Qc = np.zeros_like(Q)
            for i in cplx:
                Qc[:, cs[i], rs[i]] = Q[:, cs[i], rs[i]]
            Ma = (Mr @ (Qc @ a[..., None]))[..., 0]
            cols.append(1j * np.einsum("fi,fi->f", zH, Ma))
        zM = (zH[:, None, :] @ Mr)[:, 0, :]                # z^H M
        for i in real:
            cols.append(np.einsum("fi,fi->f", zM[:, cs[i]], a[:, rs[i]]))
        return np.stack(cols, 1)

    def apply(Q, dv):
        Q = Q.copy()
        dv = np.where(np.isfinite(dv), dv, 0.0)
        k = 0
        if cplx:
            rot = np.exp(1j * dv[:, 0])
            for i in cplx:
                Q[:, cs[i], rs[i]] *= rot[:, None, None]
            k = 1
        q = np.stack([Q[:, cs[i], rs[i]][:, 0, 0].real for i in real], 1) + dv[:, k:]
        if cplx:
            q = np.clip(q, -1.0, 1.0)
        else:   # pure real: lambda is homogeneous in q, keep max |q_i| = 1
            m = np.abs(q).max(axis=1, keepdims=True)
            q = np.where(m > 1e-12, q / np.maximum(m, _EPS), 1.0)
        for j, i in enumerate(real):
            Q[:, cs[i], rs[i]] = q[:, j, None, None] * np.eye(bs.blocks[i].rows)
        return Q

    # restart r tracks the eigenvalue of rank r (by modulus) of M Q at first
    lam0 = np.linalg.eigvals(Mr @ Q)
    order = np.argsort(-np.abs(lam0), axis=1)
    rank = np.arange(B) % R % lam0.shape[1]
    lam, a, zH = _triplet(Mr @ Q, lam0[np.arange(B), order[np.arange(B), rank]])
    for rnd in range(outer):
        if rnd % 3 == 2 and cplx:          # power step on the complex blocks
            w = _unit(np.einsum("fji,fj->fi", np.conj(Mr), np.conj(zH)))
            Qa = _align(bs, _unit(a), w)
            for i in cplx:
                Q[:, cs[i], rs[i]] = Qa[:, cs[i], rs[i]]
            lam, a, zH = _triplet(Mr @ Q)
        for _ in range(newton):             # make the eigenvalue real
            J = jac(Q, a, zH)
            Ji = J.imag
            nrm2 = np.maximum(np.sum(Ji ** 2, 1), _EPS)
            step = -(lam.imag / nrm2)[:, None] * Ji
            sn = np.linalg.norm(step, axis=1, keepdims=True)
            Q = apply(Q, step * np.minimum(1.0, 0.5 / np.maximum(sn, _EPS)))
            lam, a, zH = _track(Mr @ Q, lam, a, zH)
        realok = np.abs(lam.imag) <= 1e-10 * np.maximum(np.abs(lam), _EPS)
        val = np.where(realok, np.abs(lam.real) / np.maximum(_qnorm(bs, Q), _EPS), 0.0)
        take = val > best
        best = np.where(take, val, best)
        bestQ = np.where(take[:, None, None], Q, bestQ)
        bestlam = np.where(take, lam.real + 0j, bestlam)
        rho = np.where(take, np.minimum(rho * 1.5, 1.0), rho * 0.5)
        back = np.flatnonzero(~take & (best > 0))
        if back.size:
            Q[back] = bestQ[back]
            lam[back], a[back], zH[back] = _triplet(Mr[back] @ Q[back], bestlam[back])
        # ascent of |lambda| tangent to the realness manifold
        J = jac(Q, a, zH)
        Ji, Jr = J.imag, J.real
        nrm2 = np.maximum(np.sum(Ji ** 2, 1), _EPS)
        g = np.sign(lam.real)[:, None] * Jr
        g = g - (np.sum(g * Ji, 1) / nrm2)[:, None] * Ji
        gn = np.linalg.norm(g, axis=1, keepdims=True)
        Q = apply(Q, g / np.maximum(gn, _EPS) * rho[:, None])
        lam, a, zH = _track(Mr @ Q, lam, a, zH)
    # real eigenvalues of M Q at Q = I, at the rounded best q and, for pure
    # real structures with few parameters, at every vertex q in {-1, 1}^r
    cands = [(np.arange(B), _with_real(bs, bestQ, None)),
             (np.arange(B), _with_real(bs, bestQ, np.sign))]
    rows0 = np.arange(0, B, R)
    for i in real:                               # one real block alone: eig of M_ii
        Qv = np.zeros((rows0.size,) + Q.shape[1:], complex)
        Qv[:, cs[i], rs[i]] = np.eye(bs.blocks[i].rows)
        cands.append((rows0, Qv))
    if not cplx and len(real) <= _VERTEX_MAX:
        rows = rows0
        for bits in range(2 ** (len(real) - 1)):     # lambda(-Q) = -lambda(Q)
            sgn = [1.0] + [(-1.0) ** ((bits >> j) & 1) for j in range(len(real) - 1)]
            Qv = np.zeros((rows.size,) + Q.shape[1:], complex)
            for sj, i in zip(sgn, real):
                Qv[:, cs[i], rs[i]] = sj * np.eye(bs.blocks[i].rows)
            cands.append((rows, Qv))
    for rows, Qv in cands:
        lam_all = np.linalg.eigvals(Mr[rows] @ Qv)
        isreal = np.abs(lam_all.imag) <= 1e-11 * np.maximum(np.abs(lam_all), _EPS)
        mag = np.where(isreal, np.abs(lam_all.real), 0.0)
        k = np.argmax(mag, axis=1)
        r = np.arange(rows.size)
        val = mag[r, k] / np.maximum(_qnorm(bs, Qv), _EPS)
        take = val > best[rows]
        tr = rows[take]
        best[tr] = val[take]
        bestQ[tr] = Qv[take]
        bestlam[tr] = lam_all[r, k][take].real + 0j
    return best, bestQ, bestlam


def _with_real(bs, Q, fn):
    """Q with its real blocks set to I (fn None) or to fn(q) (e.g. sign)."""
    Q = Q.copy()
    for blk, rs, cs in zip(bs.blocks, bs.m_row_slices, bs.m_col_slices):
        if blk.is_real:
            q = np.ones(Q.shape[0]) if fn is None else fn(Q[:, cs, rs][:, 0, 0].real)
            q = np.where(q == 0, 1.0, q)
            Q[:, cs, rs] = q[:, None, None] * np.eye(blk.rows)
    return Q
