"""D and G scalings of the mu upper bound: balancing, LMI bases, assembly.

Helpers of :mod:`auvctl.analysis.mu_upper`. The scalings commute with the
block structure (Packard & Doyle, Automatica 29(1) 1993): a full
block ``Delta_i`` (``k1 x k2``) gets ``d_i I_k2`` on the rows and ``d_i I_k1`` on
the columns of ``M``; a repeated scalar block ``delta I_k`` gets a Hermitian
positive definite ``k x k`` block; real blocks also get a Hermitian ``G_i``
(Fan, Tits & Doyle, IEEE TAC 36(1) 1991). Balancing: block Osborne iteration
on the matrix of block Frobenius norms and the Perron scaling of that matrix
(Packard & Doyle 1993).
"""

from __future__ import annotations

import numpy as np

from auvctl.analysis.blocks import BlockStructure

_OSBORNE_SWEEPS = 8
_E_CLIP = 1e6


def block_norms(M, bs: BlockStructure) -> np.ndarray:
    """Frobenius norms of the blocks ``M[R_i, C_j]``, shape (nf, nb, nb)."""
    rs, cs = bs.m_row_slices, bs.m_col_slices
    a2 = np.abs(M) ** 2
    return np.sqrt(np.stack([np.stack([a2[:, r, c].sum(axis=(1, 2)) for c in cs], -1)
                             for r in rs], 1))


def scale(M, bs: BlockStructure, e) -> np.ndarray:
    """``E_l M E_r^-1`` for block scalars ``e`` (nf, nb)."""
    el = np.concatenate([np.repeat(e[:, [i]], b.cols, 1) for i, b in enumerate(bs.blocks)], 1)
    er = np.concatenate([np.repeat(e[:, [i]], b.rows, 1) for i, b in enumerate(bs.blocks)], 1)
    return M * el[:, :, None] / er[:, None, :]


def balance(M, bs: BlockStructure, d_init=None) -> np.ndarray:
    """Block scalars ``e`` (nf, nb), last = 1: best of Osborne, Perron, ``d_init``."""
    nf, nb = M.shape[0], bs.n_blocks
    if nb == 1:
        return np.ones((nf, 1))
    N = block_norms(M, bs)
    N = N / np.maximum(N.max(axis=(1, 2), keepdims=True), 1e-300)
    off = N * (1.0 - np.eye(nb))
    e = np.ones((nf, nb))
    for _ in range(_OSBORNE_SWEEPS):
        for i in range(nb):
            r = np.sum((off[:, i, :] / e) ** 2, axis=1)
            c = np.sum((off[:, :, i] * e) ** 2, axis=1)
            ok = (r > 1e-30) & (c > 1e-30)
            e[:, i] = np.where(ok, (np.where(ok, c, 1.0) / np.where(ok, r, 1.0)) ** 0.25, e[:, i])
        e = np.clip(e / e[:, -1:], 1 / _E_CLIP, _E_CLIP)
    cands = [e]
    Np = N + 1e-9
    w, vr = np.linalg.eig(Np)
    wl, vl = np.linalg.eig(np.swapaxes(Np, 1, 2))
    xr = np.abs(np.take_along_axis(vr, np.argmax(w.real, 1)[:, None, None], 2)[:, :, 0])
    yl = np.abs(np.take_along_axis(vl, np.argmax(wl.real, 1)[:, None, None], 2)[:, :, 0])
    ep = np.sqrt(np.maximum(yl, 1e-150) / np.maximum(xr, 1e-150))
    cands.append(np.clip(ep / ep[:, -1:], 1 / _E_CLIP, _E_CLIP))
    if d_init is not None:
        cands.append(np.clip(d_init / d_init[:, -1:], 1 / _E_CLIP, _E_CLIP))
    best, bval = cands[0], np.linalg.norm(scale(M, bs, cands[0]), ord=2, axis=(1, 2))
    for c in cands[1:]:
        v = np.linalg.norm(scale(M, bs, c), ord=2, axis=(1, 2))
        take = v < bval
        best = np.where(take[:, None], c, best)
        bval = np.where(take, v, bval)
    return best


def _herm_basis(k):
    """Real-coefficient basis of k x k Hermitian matrices (diagonal first)."""
    out = []
    for p in range(k):
        E = np.zeros((k, k), complex)
        E[p, p] = 1
        out.append(E)
    for p in range(k):
        for q in range(p + 1, k):
            E = np.zeros((k, k), complex)
            E[p, q] = E[q, p] = 1
            out.append(E)
            E = np.zeros((k, k), complex)
            E[p, q], E[q, p] = 1j, -1j
            out.append(E)
    return out


class Param:
    """Affine parametrisation ``x -> (P blocks, G blocks)`` of the LMI (*).

    ``P_i`` (the squared D block) uses the Hermitian basis of its size (one
    element for scalar scalings). The LMI is homogeneous in ``(P, G)``; the
    slice ``tr B(x) = n_in`` (``B = P`` on the columns of ``M``) is used, so the
    first element of the last block is eliminated and directions the problem
    does not depend on stay at ``D = I``. Real blocks add G coefficients.
    """

    def __init__(self, bs: BlockStructure):
        self.bs = bs
        self.complex_only = not bs.has_real
        self.ni = ni = bs.m_shape[1]
        cs = bs.m_col_slices
        d_elems, g_elems = [], []          # (block, k x k basis matrix)
        for i, b in enumerate(bs.blocks):
            for E in _herm_basis(1 if b.scalar_scaling else b.rows):
                d_elems.append((i, E))
            if b.is_real:
                for E in _herm_basis(b.rows):
                    g_elems.append((i, E))
        self.d_elems, self.g_elems = d_elems, g_elems
        nd, ng = len(d_elems), len(g_elems)
        fixed = next(j for j, (i, _) in enumerate(d_elems) if i == bs.n_blocks - 1)
        free = [j for j in range(nd) if j != fixed]
        self.fixed, self.n_d, self.n_vars = fixed, len(free), len(free) + ng
        p = self.n_vars

        def right(j):
            i, E = d_elems[j]
            out = np.zeros((ni, ni), complex)
            out[cs[i], cs[i]] = np.eye(bs.blocks[i].rows) if bs.blocks[i].scalar_scaling else E
            return out

        tr = np.array([np.trace(right(j)).real for j in range(nd)])
        # coefficients of the D elements: coef = k0 + K x
        K = np.zeros((nd, p))
        K[free, np.arange(len(free))] = 1.0
        K[fixed, :len(free)] = -tr[free] / tr[fixed]
        k0 = np.zeros(nd)
        k0[fixed] = ni / tr[fixed]
        self.K, self.k0 = K, k0
        self.x0 = np.array([1.0 if np.count_nonzero(d_elems[j][1]) == 1 and
                            d_elems[j][1].real.trace() == 1 else 0.0 for j in free] + [0.0] * ng)
        R = np.array([right(j) for j in range(nd)])
        self.B0 = np.tensordot(k0, R, 1)
        self.Bi = np.concatenate([np.tensordot(K[:, :len(free)].T, R, 1),
                                  np.zeros((ng, ni, ni), complex)]).reshape(p, ni, ni)
        # per block: P_i(x) = P0_i + sum_j x_j Pb_i[j]
        self.P0, self.Pb = [], []
        for i, b in enumerate(bs.blocks):
            k = 1 if b.scalar_scaling else b.rows
            js = [j for j in range(nd) if d_elems[j][0] == i]
            Es = np.array([d_elems[j][1] for j in js])
            self.P0.append(np.tensordot(k0[js], Es, 1).reshape(k, k))
            self.Pb.append(np.tensordot(K[js].T, Es, 1).reshape(p, k, k))
        self.rep = [i for i, b in enumerate(bs.blocks) if not b.scalar_scaling]
        self.scal = [i for i, b in enumerate(bs.blocks) if b.scalar_scaling]
        # scalar blocks: c_i = sc0_i + x . scK_i, and the block of each M column
        self.sc0 = np.array([self.P0[i][0, 0].real for i in self.scal])
        self.scK = np.array([self.Pb[i][:, 0, 0].real
                             for i in self.scal]).reshape(len(self.scal), p)
        colblk = np.full(ni, -1, dtype=int)
        for a, i in enumerate(self.scal):
            colblk[cs[i]] = a
        self.colblk = colblk
        # complex: D > 0 follows from the LMI; mixed: log-det barrier on D
        self.reg_d = 0.0 if self.complex_only else 1.0
        self.reg_g = 1e-4
        self.gnorm = np.array([np.vdot(E, E).real for _, E in g_elems])

    def lmi_a(self, Mb):
        """``A0`` (nf, ni, ni) and ``Ai`` (nf, p, ni, ni) of ``A(x) = A0 + sum x_i A_i``."""
        rs, cs = self.bs.m_row_slices, self.bs.m_col_slices
        nf, ni = Mb.shape[0], self.ni
        ad = []
        for i, E in self.d_elems:
            Mr = Mb[:, rs[i], :]
            MrH = np.conj(np.swapaxes(Mr, 1, 2))
            ad.append(MrH @ Mr if self.bs.blocks[i].scalar_scaling else MrH @ (E @ Mr))
        ad = np.stack(ad, 1)
        A0 = np.einsum("e,feab->fab", self.k0, ad)
        Ad = np.einsum("ep,feab->fpab", self.K[:, :self.n_d], ad)
        ag = []
        for i, E in self.g_elems:
            GM = np.zeros((nf, ni, ni), complex)
            GM[:, cs[i], :] = E @ Mb[:, rs[i], :]
            ag.append(1j * (GM - np.conj(np.swapaxes(GM, 1, 2))))
        Ai = np.concatenate([Ad, np.stack(ag, 1)], 1) if ag else Ad
        return A0, Ai

    def pblocks(self, x):
        """List over blocks of P_i, each (nf, s_i, s_i) (s_i = 1 for scalar scalings)."""
        return [P0[None] + np.einsum("fp,pab->fab", x, Pb) for P0, Pb in zip(self.P0, self.Pb)]

    def gblocks(self, x):
        """Dict block -> G_i (nf, k, k) for real blocks."""
        y = x[:, self.n_d:]
        out = {}
        for j, (i, E) in enumerate(self.g_elems):
            out[i] = out.get(i, 0) + y[:, j, None, None] * E
        return out

    def lam_max(self, x, A0, Ai):
        """Largest generalised eigenvalue of ``(A(x), B(x))``; NaN if B is not PD."""
        nf = x.shape[0]
        A = A0 + np.einsum("fp,fpab->fab", x, Ai)
        csc = self.sc0 + x @ self.scK.T                     # (nf, n_scalar_blocks)
        okp = np.all(csc > 0, axis=1)
        sv = np.ones((nf, self.ni))
        sel = self.colblk >= 0
        sv[:, sel] = 1.0 / np.sqrt(np.abs(csc[:, self.colblk[sel]]))
        if not self.rep:
            S = sv[:, :, None] * A * sv[:, None, :]
        else:
            s = np.zeros((nf, self.ni, self.ni), complex)
            s[:, np.arange(self.ni), np.arange(self.ni)] = sv
            for i in self.rep:
                P = self.P0[i][None] + np.einsum("fp,pab->fab", x, self.Pb[i])
                w, V = np.linalg.eigh(P)
                okp &= w.min(axis=1) > 0
                cs = self.bs.m_col_slices[i]
                s[:, cs, cs] = (V / np.sqrt(np.abs(w))[:, None, :]) @ np.conj(np.swapaxes(V, 1, 2))
            S = s @ A @ s
        lam = np.linalg.eigvalsh(S)[:, -1]
        return np.where(okp, lam, np.nan)

    def reg_derivs(self, x):
        """Gradient/Hessian of ``-reg_d sum log det P_i + reg_g |G|_F^2 / 2``."""
        nf, p = x.shape
        g, H = np.zeros((nf, p)), np.zeros((nf, p, p))
        if self.reg_d:
            w = self.reg_d
            if self.scal:
                c = self.sc0 + x @ self.scK.T
                g -= w * (1.0 / c) @ self.scK
                H += w * np.einsum("fa,ap,aq->fpq", 1.0 / c ** 2, self.scK, self.scK)
            for i in self.rep:
                P = self.P0[i][None] + np.einsum("fp,pab->fab", x, self.Pb[i])
                U = np.linalg.inv(P)[:, None] @ self.Pb[i][None]
                g -= w * np.trace(U, axis1=2, axis2=3).real
                Uf = U.reshape(U.shape[0], U.shape[1], -1)      # tr(U_i U_j), batched BLAS product
                H += w * (Uf @ np.swapaxes(U, 2, 3).reshape(Uf.shape).swapaxes(1, 2)).real
        if self.g_elems:
            k0 = self.n_d
            g[:, k0:] += self.reg_g * self.gnorm * x[:, k0:]
            H[:, np.arange(k0, p), np.arange(k0, p)] += self.reg_g * self.gnorm
        return g, H


def block_power(P, power):
    """Hermitian matrix power of a batch of small PD blocks (nf, k, k)."""
    if P.shape[1] == 1:
        return np.abs(P.real) ** power + 0j
    w, V = np.linalg.eigh(P)
    return (V * np.abs(w)[:, None, :] ** power) @ np.conj(np.swapaxes(V, 1, 2))


def assemble_d(bs: BlockStructure, pblocks, power=1.0):
    """Left (nf, no, no) and right (nf, ni, ni) block-diagonal ``P^power``."""
    nf = pblocks[0].shape[0]
    no, ni = bs.m_shape
    Dl = np.zeros((nf, no, no), complex)
    Dr = np.zeros((nf, ni, ni), complex)
    for P, b, rs, cs in zip(pblocks, bs.blocks, bs.m_row_slices, bs.m_col_slices):
        Q = block_power(P, power)
        if b.scalar_scaling:
            Dl[:, rs, rs] = Q[:, 0, 0, None, None] * np.eye(b.cols)
            Dr[:, cs, cs] = Q[:, 0, 0, None, None] * np.eye(b.rows)
        else:
            Dl[:, rs, rs] = Q
            Dr[:, cs, cs] = Q
    return Dl, Dr


def assemble_g(bs: BlockStructure, gblocks, nf):
    """G (nf, ni, no) with ``G_i`` at (columns, rows) of real block ``i``."""
    no, ni = bs.m_shape
    G = np.zeros((nf, ni, no), complex)
    for i, Gi in gblocks.items():
        G[:, bs.m_col_slices[i], bs.m_row_slices[i]] = Gi
    return G


def certified_bound(M, Dl2, Dr2, G, has_real):
    """``sqrt(max(0, lambda_max(M^H Dl2 M + j(GM - M^H G^H), Dr2)))`` per frequency."""
    MH = np.conj(np.swapaxes(M, 1, 2))
    A = MH @ Dl2 @ M
    if has_real:
        GM = G @ M
        A = A + 1j * (GM - np.conj(np.swapaxes(GM, 1, 2)))
    Li = np.linalg.inv(np.linalg.cholesky(Dr2))
    lam = np.linalg.eigvalsh(Li @ A @ np.conj(np.swapaxes(Li, 1, 2)))[:, -1]
    return np.sqrt(np.maximum(lam, 0.0))
