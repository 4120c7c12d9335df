"""Sliding mode (unit vector) controller: switching surface, control law, reaching bound.

Pure maths of ``docs/method.md`` section 3, after
C. Edwards and S. K. Spurgeon, *Sliding Mode Control: Theory and Applications*,
Taylor & Francis 1998 (E&S), and A. S. I. Zinober (ed.), *Deterministic Control of
Uncertain Systems*, Peregrinus 1990:

* Switching surface ``s = S x`` (E&S ch. 4):

  - quadratic minimisation (Utkin & Young 1978; E&S sec. 4.2.2): minimise
    ``int x'Qx dt`` on the surface, ``Q`` given in original coordinates. With the
    regular form ``z = Tr x`` and ``Tr Q Tr' = [[Q11, Q12], [Q12', Q22]]`` this is an
    LQR problem for ``z1' = A11 z1 + A12 z2`` with ``z2`` as the virtual input,
    state weight ``Q11``, input weight ``Q22`` and cross weight ``Q12``
    (``control.lqr(A11, A12, Q11, Q22, Q12)``), giving ``z2 = -K z1``;
  - pole placement / robust eigenstructure assignment of the reduced motion
    (E&S sec. 4.2.1): ``K = control.place(A11, A12, poles)`` (Tits-Yang, which
    also picks well-conditioned eigenvectors when there are several inputs).

  Then ``S_regular = S2 [K I]`` and ``S = S_regular Tr``. **Normalisation:**
  ``S2 = SB B2^-1`` so that ``S B = SB``, default ``SB = I``: each component of
  ``s`` is then driven directly by one virtual input (``s' = S A x + v``), ``s``
  is in units of virtual input x time, and the uncertainty bound of
  :func:`reaching_analysis` is not distorted by ``||S B||``. The sliding motion
  ``z1' = (A11 - A12 S2^-1 S1) z1`` does not depend on ``S2``.

* Unit vector law (E&S sec. 3.6.3, the "unit vector" controller with range-space
  dynamics ``Phi``), with ``Lambda = S B``::

      u = L x + rho N x / (||M x|| + delta)
      L = -Lambda^-1 (S A - Phi S),  M = P2 S,  N = -Lambda^-1 P2 S,
      P2 Phi + Phi' P2 = -I.

  Nominally ``s' = Phi s - rho P2 s/(||P2 s|| + delta)``; the linear closed loop
  ``A + B L`` has the sliding poles plus ``eig(Phi)`` as eigenvalues.

* Reaching condition for matched uncertainty (E&S sec. 3.6.3), see
  :class:`MatchedUncertainty` and :func:`reaching_analysis`.

* Tracking: the law acts on ``e = x - x_ref`` (:func:`reference_state`).

Everything here acts on the *virtual* inputs ``v`` of a fin allocation
(:mod:`auvctl.design.regular_form`); the controller object maps them to fins.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control
import numpy as np
import scipy.linalg

from auvctl.design.regular_form import (
    DEFAULT_RANK_TOL,
    RegularForm,
    _as_matrix,
    _name,
    fin_allocation,
    regular_form,
)
from auvctl.errors import SOLVER_ERRORS, DesignError

__all__ = [
    "DEFAULT_Q_DIAG",
    "DEFAULT_RHO",
    "DEFAULT_DELTA",
    "DEFAULT_PHI_FACTOR",
    "SwitchingSurface",
    "check_weight",
    "surface_lqr",
    "surface_poles",
    "surface_cost_matrix",
    "sliding_motion_poles",
    "unit_vector_gains",
    "reference_state",
    "UnitVectorLaw",
    "SmcDesign",
    "design_smc",
    "MatchedUncertainty",
    "ReachingAnalysis",
    "reaching_analysis",
]

#: Study's surface weight (method.md sec. 3): attitude states weighted 100.
DEFAULT_Q_DIAG = (100.0, 100.0, 100.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0)
#: Default switching gain. With the SVD allocation ``||u_fins|| = ||v||`` and with
#: ``S B = I`` the switched part has ``||v_n|| <= rho``: 0.1 rad (5.7 deg) of
#: combined fin deflection, about a quarter of a typical 20-25 deg fin limit, which
#: leaves the linear part most of the range. Check it against
#: :func:`reaching_analysis` for the uncertainty you assume.
DEFAULT_RHO = 0.1
#: Default smoothing (boundary layer) of the unit vector, in units of ``||P2 s||``.
#: Inside the layer the switched part acts like the linear gain ``rho/delta`` = 10
#: on ``P2 s``: high enough to keep the matched-disturbance offset small
#: (``||P2 s|| <~ delta * d/(rho - d)`` for a disturbance of size ``d``), low enough
#: not to excite fin-rate limits and sampling (no chattering).
DEFAULT_DELTA = 0.01
#: Default ``Phi = -lambda I`` with ``lambda = factor * max |Re(sliding poles)|``:
#: the reaching dynamics are as fast as the fastest sliding mode and no faster, so
#: ``Phi`` does not raise the closed-loop bandwidth set by ``Q`` (fins are rate
#: limited). E&S's DC-motor example uses a factor of about 8; raise it when the
#: actuators allow.
DEFAULT_PHI_FACTOR = 1.0



def _readonly(*arrays):
    for a in arrays:
        if isinstance(a, np.ndarray):
            a.setflags(write=False)


def _hurwitz(eigs):
    return bool(np.all(np.real(eigs) < 0.0))


# --------------------------------------------------------------------------- surface


@dataclass(frozen=True)
class SwitchingSurface:
    """A linear switching surface ``s = S x``.

    Attributes
    ----------
    S : ndarray (m, n)
        In original coordinates.
    S_regular : ndarray (m, n)
        ``[S1 S2] = S2 [K I]`` in regular-form coordinates (``S = S_regular Tr``).
    K : ndarray (m, n-m)
        On the surface ``z2 = -K z1``.
    S2 : ndarray (m, m)
        Scaling, ``S2 = SB B2^-1`` (``S B = SB``).
    sliding_poles : ndarray
        ``eig(A11 - A12 K)`` (``= eig(A11 - A12 S2^-1 S1)``).
    method : str
        ``"lqr"`` or ``"poles"``.
    riccati : ndarray or None
        LQR Riccati solution ``P`` (cost ``z1(ts)' P z1(ts)``) for ``"lqr"``.
    """

    S: np.ndarray
    S_regular: np.ndarray
    K: np.ndarray
    S2: np.ndarray
    sliding_poles: np.ndarray
    method: str
    riccati: np.ndarray | None = None


def _scaling(rf, SB, keys):
    m = rf.m
    if SB is None:
        SB = np.eye(m)
    SB = _as_matrix(SB, "SB", keys, rows=m, cols=m)
    if np.linalg.matrix_rank(SB) < m:
        raise DesignError(f"{_name(keys, 'SB')} must be invertible, got {SB.tolist()}")
    return SB @ np.linalg.inv(rf.B2)


def _surface(rf, K, SB, method, keys, riccati=None):
    S2 = _scaling(rf, SB, keys)
    S_reg = S2 @ np.hstack([K, np.eye(rf.m)])
    poles = np.linalg.eigvals(rf.A11 - rf.A12 @ K)
    if not _hurwitz(poles):
        raise DesignError(
            f"sliding motion is not stable: poles {np.round(poles, 6).tolist()}"
        )
    return SwitchingSurface(
        S=S_reg @ rf.Tr, S_regular=S_reg, K=K, S2=S2, sliding_poles=poles,
        method=method, riccati=riccati,
    )


def check_weight(Q, n, keys=None):
    """Validate a symmetric positive semidefinite ``n x n`` weight (returns it)."""
    Q = _as_matrix(Q, "Q", keys, rows=n, cols=n)
    scale = max(1.0, float(np.abs(Q).max()))
    if np.abs(Q - Q.T).max() > 1e-10 * scale:
        raise DesignError(f"{_name(keys, 'Q')} must be symmetric")
    Q = 0.5 * (Q + Q.T)
    lmin = float(np.linalg.eigvalsh(Q).min())
    if lmin < -1e-10 * scale:
        raise DesignError(
            f"{_name(keys, 'Q')} must be positive semidefinite, smallest eigenvalue {lmin:.6g}"
        )
    return Q


def surface_lqr(rf: RegularForm, Q, *, SB=None, keys=None) -> SwitchingSurface:
    """Switching surface by quadratic minimisation (E&S sec. 4.2.2).

    Minimises ``int_ts^inf x'Qx dt`` along the sliding motion. In regular
    coordinates this is the LQR problem ``min int z1'Q11 z1 + 2 z1'Q12 z2 +
    z2'Q22 z2`` for ``z1' = A11 z1 + A12 z2``, solved by
    ``control.lqr(A11, A12, Q11, Q22, Q12)`` (cross term included).

    Parameters
    ----------
    rf : RegularForm
    Q : array_like (n, n)
        Weight in original coordinates; symmetric, ``Q >= 0``, and the block
        ``Q22`` of ``Tr Q Tr'`` (weight on the range-space coordinates) ``> 0``.
    SB : array_like (m, m), optional
        Desired ``S B`` (default identity), fixes ``S2 = SB B2^-1``.
    keys : mapping, optional
        Parameter name -> spec key for messages (``"Q"``, ``"SB"``).

    Returns
    -------
    SwitchingSurface
    """
    Q = check_weight(Q, rf.n, keys)
    Q11, Q12, Q22 = rf.transform_weight(Q)
    scale = max(1.0, float(np.abs(Q).max()))
    q22min = float(np.linalg.eigvalsh(Q22).min())
    if q22min <= 1e-10 * scale:
        raise DesignError(
            f"{_name(keys, 'Q')}: the block Q22 of Tr Q Tr' (weight on the {rf.m} "
            f"range-space coordinates z2 = virtual input of the surface LQR) must be "
            f"positive definite, smallest eigenvalue {q22min:.6g}"
        )
    try:
        K, P, _ = control.lqr(rf.A11, rf.A12, Q11, Q22, Q12)
    except SOLVER_ERRORS as exc:
        raise DesignError(
            f"surface LQR on (A11, A12) with {_name(keys, 'Q')} has no stabilising "
            f"solution (is (A11, A12) stabilisable and Q11 - Q12 Q22^-1 Q12' detectable "
            f"on the imaginary axis?): {exc}"
        ) from exc
    return _surface(rf, np.asarray(K), SB, "lqr", keys, riccati=np.asarray(P))


def surface_poles(rf: RegularForm, poles, *, SB=None, keys=None) -> SwitchingSurface:
    """Switching surface by placing the ``n - m`` sliding-motion poles (E&S 4.2.1).

    ``K = control.place(A11, A12, poles)`` (Tits-Yang robust assignment: with
    several inputs the remaining freedom is used to condition the eigenvectors).

    Parameters
    ----------
    rf : RegularForm
    poles : array_like (n - m,)
        Stable, complex ones in conjugate pairs, each at most ``m`` times.
    SB, keys : see :func:`surface_lqr`.
    """
    p = np.atleast_1d(np.asarray(poles, dtype=complex)).ravel()
    want = rf.n - rf.m
    if p.size != want:
        raise DesignError(
            f"{_name(keys, 'poles')} must list {want} sliding poles (n - m), got {p.size}"
        )
    if not _hurwitz(p):
        raise DesignError(
            f"{_name(keys, 'poles')} must have negative real parts, got {p.tolist()}"
        )
    arg = p.real if np.all(p.imag == 0) else p
    try:
        K = control.place(rf.A11, rf.A12, arg)
    except SOLVER_ERRORS as exc:
        raise DesignError(f"{_name(keys, 'poles')} cannot be placed on (A11, A12): {exc}") from exc
    return _surface(rf, np.asarray(K, dtype=float), SB, "poles", keys)


def surface_cost_matrix(rf: RegularForm, Q, K):
    """Cost matrix ``P_K`` of the sliding motion ``z2 = -K z1`` (any stable K).

    ``int_0^inf x'Qx dt = z1(0)' P_K z1(0)`` with ``P_K`` from the Lyapunov
    equation ``Acl' P_K + P_K Acl + [I; -K]' Tr Q Tr' [I; -K] = 0``,
    ``Acl = A11 - A12 K`` (``scipy.linalg.solve_continuous_lyapunov``).
    """
    Q11, Q12, Q22 = rf.transform_weight(Q)
    K = np.asarray(K, dtype=float)
    Qk = Q11 - Q12 @ K - K.T @ Q12.T + K.T @ Q22 @ K
    Acl = rf.A11 - rf.A12 @ K
    P = scipy.linalg.solve_continuous_lyapunov(Acl.T, -Qk)
    return 0.5 * (P + P.T)


def sliding_motion_poles(A, B, S):
    """Poles of the ideal sliding motion of ``x' = A x + B u`` on ``S x = 0``.

    Independent of any regular form: with the equivalent control the motion is
    ``x' = (I - B (S B)^-1 S) A x`` on ``null(S)``; with an orthonormal basis
    ``N`` of ``null(S)`` the poles are ``eig(N' (I - B (SB)^-1 S) A N)``.
    Matched changes (``A + B E``, ``B (I + D)``) leave them unchanged.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    S = np.asarray(S, dtype=float)
    SB = S @ B
    if np.linalg.matrix_rank(SB) < SB.shape[0]:
        raise DesignError("S B must be invertible for an equivalent control")
    Aeq = A - B @ np.linalg.solve(SB, S @ A)
    Nb = scipy.linalg.null_space(S)
    return np.linalg.eigvals(Nb.T @ Aeq @ Nb)


# ------------------------------------------------------------------------ control law


def unit_vector_gains(A, B, S, Phi, *, keys=None):
    """Gains ``L, M, N, P2`` of the unit vector law (E&S sec. 3.6.3).

    Parameters
    ----------
    A : (n, n); B : (n, m) full column rank (virtual inputs); S : (m, n)
    Phi : (m, m), Hurwitz: the range-space dynamics ``s' = Phi s`` of the linear part.

    Returns
    -------
    L, M, N, P2 : ndarray
        ``L = -(SB)^-1 (S A - Phi S)``, ``P2`` solves ``P2 Phi + Phi' P2 = -I``
        (``scipy.linalg.solve_continuous_lyapunov``), ``M = P2 S``,
        ``N = -(SB)^-1 P2 S``.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    S = np.asarray(S, dtype=float)
    m = B.shape[1]
    Phi = _as_matrix(Phi, "Phi", keys, rows=m, cols=m)
    ephi = np.linalg.eigvals(Phi)
    if not _hurwitz(ephi):
        raise DesignError(
            f"{_name(keys, 'Phi')} must be Hurwitz (all eigenvalues with negative real "
            f"part), got eigenvalues {np.round(ephi, 6).tolist()}"
        )
    Lam = S @ B
    if np.linalg.matrix_rank(Lam) < m:
        raise DesignError("S B must be invertible")
    L = -np.linalg.solve(Lam, S @ A - Phi @ S)
    P2 = scipy.linalg.solve_continuous_lyapunov(Phi.T, -np.eye(m))
    P2 = 0.5 * (P2 + P2.T)
    M = P2 @ S
    N = -np.linalg.solve(Lam, M)
    return L, M, N, P2


def reference_state(attitude, *, n=9, attitude_index=(0, 1, 2), rates=None,
                    rate_index=(6, 7, 8), out=None):
    """Reference state from attitude commands.

    Construction (documented choice): ``x_ref`` holds the commanded
    ``phi, theta, psi`` at ``attitude_index`` and zeros elsewhere (the vehicle at
    rest in attitude relative to the trim), as in the study. Optionally the
    commanded angle rates go into ``p, q, r`` (``rate_index``): at the trim
    (``eta = 0``) the linearised kinematics are ``phi' = p, theta' = q, psi' = r``,
    so during a ramp this ``x_ref`` is consistent with the kinematic rows and the
    ramp no longer appears as a rate error. Restoring moments (``A x_ref != 0``) are
    a matched constant disturbance the switched part rejects; the optional
    feed-forward of :func:`design_smc` removes its matched part exactly.

    Parameters
    ----------
    attitude : array_like (3,)
    n : int
    attitude_index, rate_index : tuple of int
    rates : array_like (3,), optional
    out : ndarray (n,), optional
        Written in place and returned (no allocation in a simulation loop).
    """
    x = np.zeros(n) if out is None else out
    if out is not None:
        x.fill(0.0)
    x[list(attitude_index)] = attitude
    if rates is not None:
        x[list(rate_index)] = rates
    return x


@dataclass(frozen=True, eq=False)
class UnitVectorLaw:
    """The controller ``u = T_alloc (v_ff + L e + rho N e/(||M e|| + delta))``.

    ``e = x_hat - x_ref``, ``v_ff = F x_ref`` (zero unless feed-forward was asked).
    All matrices are precomputed in fin coordinates and stacked in ``G`` so one
    call is one matrix-vector product plus a norm. Arrays are read-only: the
    object is immutable and safe to share.

    Attributes
    ----------
    G : ndarray (2 m_u + k, n)
        ``[T_alloc L; T_alloc N; M]``.
    F_fins : ndarray (m_u, n) or None
        ``T_alloc F`` (feed-forward on ``x_ref``).
    rho, delta : float
    n_u : int
        Number of physical inputs (fins).
    """

    G: np.ndarray
    F_fins: np.ndarray | None
    rho: float
    delta: float
    n_u: int

    def law(self, x_hat, x_ref):
        """Fin commands for state estimate ``x_hat`` and reference ``x_ref``."""
        y = self.G @ (x_hat - x_ref)
        m = self.n_u
        ym = y[2 * m:]
        den = math.sqrt(float(ym @ ym)) + self.delta
        u = y[:m]
        if den > 0.0:
            u += (self.rho / den) * y[m:2 * m]
        if self.F_fins is not None:
            u += self.F_fins @ x_ref
        return u

    __call__ = law

    def law_batch(self, X_hat, X_ref):
        """Vectorised :meth:`law` for rows of ``X_hat``, ``X_ref`` (shape (N, n))."""
        E = np.atleast_2d(X_hat) - np.atleast_2d(X_ref)
        Y = E @ self.G.T
        m = self.n_u
        den = np.linalg.norm(Y[:, 2 * m:], axis=1) + self.delta
        c = np.divide(self.rho, den, out=np.zeros_like(den), where=den > 0)
        U = Y[:, :m] + c[:, None] * Y[:, m:2 * m]
        if self.F_fins is not None:
            U += np.atleast_2d(X_ref) @ self.F_fins.T
        return U

    def linear_gain(self):
        """``T_alloc L`` (the linear part in fin coordinates)."""
        return self.G[: self.n_u].copy()


# ----------------------------------------------------------------------------- design


def _poles_list(p):
    return [[float(np.real(z)), float(np.imag(z))] for z in np.asarray(p)]


@dataclass(frozen=True, eq=False)
class SmcDesign:
    """A unit vector sliding mode design (all arrays in original state coordinates).

    Attributes
    ----------
    T_alloc : (m_u, k) fin allocation; ``B_v = B T_alloc``.
    B_v : (n, k)
    Tr : (n, n) orthogonal regular-form transform (``Tr B_v = [0; B2]``).
    B2 : (k, k)
    S : (k, n) switching matrix, ``s = S e``; ``S B_v = SB``.
    S_regular : (k, n) ``S Tr'``.
    K_surface : (k, n-k) ``z2 = -K z1`` on the surface.
    L, M, N : unit vector gains (virtual inputs: ``v = L e + rho N e/(||M e||+delta)``).
    P2, Phi : (k, k) ``P2 Phi + Phi' P2 = -I``.
    rho, delta : float
    sliding_poles : (n-k,) complex
    closed_loop_poles : (n,) complex, ``eig(A + B_v L)`` (sliding poles + eig(Phi)).
    F_ff : (k, n) feed-forward on ``x_ref`` (zeros when disabled).
    Q : (n, n) surface weight, or None for a pole-placement surface.
    surface_method, allocation_method : str
    singular_values_B : singular values of the physical B.
    rank_B : int
    cond_B2 : float
    input_names : tuple of virtual input names.
    law : UnitVectorLaw, the callable controller (fins).
    n_integrators : int
        0 for the plain design; ``p`` with integral action
        (:func:`auvctl.design.smc_integral.design_smc_integral`): the first ``p``
        coordinates of every array are then the integrators of ``r - y``.
    """

    T_alloc: np.ndarray
    B_v: np.ndarray
    Tr: np.ndarray
    B2: np.ndarray
    S: np.ndarray
    S_regular: np.ndarray
    K_surface: np.ndarray
    L: np.ndarray
    M: np.ndarray
    N: np.ndarray
    P2: np.ndarray
    Phi: np.ndarray
    rho: float
    delta: float
    sliding_poles: np.ndarray
    closed_loop_poles: np.ndarray
    F_ff: np.ndarray
    Q: np.ndarray | None
    surface_method: str
    allocation_method: str
    singular_values_B: np.ndarray
    rank_B: int
    cond_B2: float
    input_names: tuple
    law: UnitVectorLaw = field(repr=False)
    n_integrators: int = 0

    @property
    def SB(self):
        """``S B_v`` (the chosen normalisation)."""
        return self.S @ self.B_v

    def to_arrays(self):
        """Named numpy arrays (for an ``.npz`` artifact)."""
        out = {
            name: np.asarray(getattr(self, name))
            for name in ("T_alloc", "B_v", "Tr", "B2", "S", "S_regular", "K_surface",
                         "L", "M", "N", "P2", "Phi", "sliding_poles",
                         "closed_loop_poles", "F_ff", "singular_values_B")
        }
        out["rho"] = np.array(self.rho)
        out["delta"] = np.array(self.delta)
        out["n_integrators"] = np.array(self.n_integrators)
        if self.Q is not None:
            out["Q"] = np.asarray(self.Q)
        return out

    def summary(self):
        """Plain python floats / lists / strings (for YAML)."""
        return {
            "surface_method": self.surface_method,
            "allocation_method": self.allocation_method,
            # plant states (the estimator's); the law acts on n_integrators more
            "n_states": int(self.S.shape[1] - self.n_integrators),
            "n_virtual_inputs": int(self.S.shape[0]),
            "input_names": list(self.input_names),
            "rank_B": int(self.rank_B),
            "singular_values_B": [float(x) for x in self.singular_values_B],
            "cond_B2": float(self.cond_B2),
            "rho": float(self.rho),
            "delta": float(self.delta),
            "phi_eigenvalues": _poles_list(np.linalg.eigvals(self.Phi)),
            "sliding_poles": _poles_list(self.sliding_poles),
            "closed_loop_poles": _poles_list(self.closed_loop_poles),
            "feedforward": bool(np.any(self.F_ff)),
            "n_integrators": int(self.n_integrators),
        }


def _positive(value, param, keys, *, allow_zero=False):
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise DesignError(f"{_name(keys, param)} must be a number, got {value!r}") from exc
    ok = math.isfinite(v) and (v >= 0.0 if allow_zero else v > 0.0)
    if not ok:
        rel = ">= 0" if allow_zero else "> 0"
        raise DesignError(f"{_name(keys, param)} must be {rel} and finite, got {value!r}")
    return v


def design_smc(A, B, *, Q=None, allocation=None, input_names=None, surface="lqr",
               poles=None, SB=None, Phi=None, phi_lambda=None, rho=DEFAULT_RHO,
               delta=DEFAULT_DELTA, feedforward=False, tol=DEFAULT_RANK_TOL,
               keys=None) -> SmcDesign:
    """Design the unit vector sliding mode controller for ``x' = A x + B u``.

    Parameters
    ----------
    A : (n, n); B : (n, m_u) physical inputs (fins).
    Q : (n, n), optional
        Surface weight in original coordinates; default
        :data:`DEFAULT_Q_DIAG` (only for ``n = 9``).
    allocation : None, "svd" or (m_u, k) matrix
        See :func:`auvctl.design.regular_form.fin_allocation`.
    input_names : names of the virtual inputs.
    surface : "lqr" (quadratic minimisation, default) or "poles".
    poles : (n-k,) sliding poles for ``surface="poles"``.
    SB : (k, k), optional, the normalisation ``S B_v`` (default identity).
    Phi : (k, k) Hurwitz, optional; default ``-phi_lambda I``.
    phi_lambda : float > 0, optional; default
        ``DEFAULT_PHI_FACTOR * max |Re(sliding poles)|``.
    rho : float > 0 (default :data:`DEFAULT_RHO`).
    delta : float >= 0 (default :data:`DEFAULT_DELTA`).
    feedforward : bool
        Add ``v_ff = F x_ref`` with ``F = -pinv(B_v) A``: cancels the part of
        ``A x_ref`` (restoring moments at the commanded attitude) in the range of
        ``B_v``; the rest cannot be held by the fins at steady state. Default False
        (the study feeds back the error only).
    tol : relative rank tolerance for ``B``.
    keys : mapping, optional
        Parameter name -> spec key (e.g. ``{"rho": "smc.rho"}``) for messages.
        Names used: ``A, B, Q, SB, Phi, phi_lambda, rho, delta, poles, surface,
        allocation, names, tol``.

    Returns
    -------
    SmcDesign
    """
    A = _as_matrix(A, "A", keys)
    n = A.shape[0]
    if A.shape != (n, n):
        raise DesignError(f"{_name(keys, 'A')} must be square, got shape {A.shape}")
    B = _as_matrix(B, "B", keys, rows=n)
    rho = _positive(rho, "rho", keys)
    delta = _positive(delta, "delta", keys, allow_zero=True)
    alloc = fin_allocation(B, allocation, tol=tol, names=input_names, keys=keys)
    rf = regular_form(A, alloc.B_v, tol=tol, keys=keys)
    k = alloc.k

    if surface == "lqr":
        if Q is None:
            if n != len(DEFAULT_Q_DIAG):
                raise DesignError(
                    f"{_name(keys, 'Q')} must be given for n = {n} states "
                    f"(the default is for the 9-state attitude model)"
                )
            Q = np.diag(DEFAULT_Q_DIAG)
        surf = surface_lqr(rf, Q, SB=SB, keys=keys)
        Qd = check_weight(Q, n, keys)
    elif surface == "poles":
        if poles is None:
            raise DesignError(f"{_name(keys, 'poles')} must be given for surface=\"poles\"")
        surf = surface_poles(rf, poles, SB=SB, keys=keys)
        Qd = None
    else:
        raise DesignError(
            f"{_name(keys, 'surface')} must be \"lqr\" or \"poles\", got {surface!r}"
        )

    if Phi is None:
        if phi_lambda is None:
            lam = DEFAULT_PHI_FACTOR * float(np.max(np.abs(np.real(surf.sliding_poles))))
        else:
            lam = _positive(phi_lambda, "phi_lambda", keys)
        Phi = -lam * np.eye(k)
    L, M, N, P2 = unit_vector_gains(A, alloc.B_v, surf.S, Phi, keys=keys)
    Phi = np.array(Phi, dtype=float, ndmin=2)
    cl = np.linalg.eigvals(A + alloc.B_v @ L)
    F = -np.linalg.pinv(alloc.B_v) @ A if feedforward else np.zeros((k, n))

    T = alloc.T_alloc
    G = np.vstack([T @ L, T @ N, M])
    F_fins = T @ F if feedforward else None
    _readonly(G, F_fins)
    law = UnitVectorLaw(G=G, F_fins=F_fins, rho=rho, delta=delta, n_u=T.shape[0])
    design = SmcDesign(
        T_alloc=T, B_v=alloc.B_v, Tr=rf.Tr, B2=rf.B2, S=surf.S, S_regular=surf.S_regular,
        K_surface=surf.K, L=L, M=M, N=N, P2=P2, Phi=Phi, rho=rho, delta=delta,
        sliding_poles=surf.sliding_poles, closed_loop_poles=cl, F_ff=F, Q=Qd,
        surface_method=surf.method, allocation_method=alloc.method,
        singular_values_B=alloc.singular_values_B, rank_B=alloc.rank_B,
        cond_B2=rf.cond_B2, input_names=alloc.names, law=law,
    )
    _readonly(*(v for v in design.__dict__.values()))
    return design


# --------------------------------------------------------------------------- reaching


@dataclass(frozen=True)
class MatchedUncertainty:
    """Matched uncertainty set (E&S sec. 3.6.3).

    The plant is ``x' = A x + B_v (v + xi(t, x, v))`` with
    ``||xi|| <= k_u ||v|| + alpha ||x|| + beta``, ``k_u ||SB|| ||SB^-1|| < 1``.
    ``k_u`` covers fin effectiveness errors (``B -> B (I + D)`` with the SVD
    allocation gives ``xi = T' D T v``, ``||xi|| <= ||D|| ||v||``), ``alpha``
    matched model errors ``B_v E x``, ``beta`` bounded matched disturbances.
    Unmatched uncertainty is outside this set (it changes the sliding motion).
    """

    k_u: float = 0.0
    alpha: float = 0.0
    beta: float = 0.0


@dataclass(frozen=True)
class ReachingAnalysis:
    """Sufficient reaching condition of the unit vector law for a matched set.

    With ``Lambda = S B`` and ``kappa = ||Lambda|| ||Lambda^-1||``,
    ``V = s'P2 s`` gives ``V' <= -||s||^2 - 2 eta ||P2 s||`` whenever
    ``rho >= rho_required(x)``::

        rho_required(x) = (||Lambda|| (k_u ||L x|| + alpha ||x|| + beta) + eta)
                          / (1 - k_u kappa)
                        <= c ||x|| + d,

    so the reaching condition holds on the ball ``||x|| < ball_radius =
    (rho - d)/c``. With ``delta > 0`` it holds outside the layer
    ``||P2 s|| <= layer_width(r)`` for states with ``||x|| <= r``, and
    ``{s'P2 s <= w^2/lambda_min(P2)}`` is reached in finite time
    (:meth:`reaching_time`) and kept.
    Guarantees hold while the trajectory stays in the ball (not shown here).

    Attributes
    ----------
    c, d : float
        Slope and offset of the linear bound on ``rho_required``.
    ball_radius : float
        ``inf`` when ``c = 0``; ``0`` when ``rho <= d``.
    rho, delta, eta : float
    lambda_min_P2 : float
    """

    c: float
    d: float
    ball_radius: float
    rho: float
    delta: float
    eta: float
    lambda_min_P2: float
    _Lam_norm: float
    _kappa: float
    _unc: MatchedUncertainty
    _L: np.ndarray = field(repr=False)
    _P2: np.ndarray = field(repr=False)

    def rho_required(self, x):
        """Sufficient ``rho`` at state (error) ``x``."""
        x = np.asarray(x, dtype=float)
        u = self._unc
        num = self._Lam_norm * (u.k_u * np.linalg.norm(self._L @ x)
                                + u.alpha * np.linalg.norm(x) + u.beta) + self.eta
        return float(num / (1.0 - u.k_u * self._kappa))

    def layer_width(self, r=0.0):
        """Bound ``w`` on the ultimate ``||P2 s||`` for states with ``||x|| <= r``
        (``w = delta q/(1 - q)``, ``q = (c r + d)/rho``; ``inf`` if ``q >= 1``)."""
        q = (self.c * r + self.d) / self.rho
        if q >= 1.0:
            return math.inf
        return self.delta * q / (1.0 - q)

    def s_bound(self, r=0.0):
        """Ultimate bound on ``||s||``: ``w / lambda_min(P2)``."""
        return self.layer_width(r) / self.lambda_min_P2

    def reaching_time(self, s0, r=0.0):
        """Upper bound on the time to enter ``{s'P2 s <= w^2/lambda_min(P2)}``.

        Outside that set ``V' <= -||s||^2 - 2 eta ||P2 s||``, so ``W = sqrt(V)``
        obeys ``W' <= -a W - b`` with ``a = 1/(2 lambda_max(P2))``,
        ``b = eta sqrt(lambda_min(P2))``; hence the bound
        ``(1/a) ln((W0 + b/a) / (W_target + b/a))`` (finite, as ``b > 0``).
        """
        s0 = np.asarray(s0, dtype=float)
        w0 = math.sqrt(float(s0 @ self._P2 @ s0))
        lm = math.sqrt(self.lambda_min_P2)
        target = self.layer_width(r) / lm
        if w0 <= target:
            return 0.0
        a = 1.0 / (2.0 * float(np.linalg.eigvalsh(self._P2).max()))
        b = self.eta * lm
        return math.log((w0 + b / a) / (target + b / a)) / a


def reaching_analysis(design: SmcDesign, uncertainty=MatchedUncertainty(), *, eta=None,
                      keys=None) -> ReachingAnalysis:
    """Reaching condition and region for ``design`` under a matched uncertainty set.

    Parameters
    ----------
    design : SmcDesign
    uncertainty : MatchedUncertainty
    eta : float > 0, optional
        Reachability margin (``V' <= -2 eta ||P2 s||``); default ``0.1 rho``.
    """
    unc = uncertainty
    for nm in ("k_u", "alpha", "beta"):
        _positive(getattr(unc, nm), nm, keys, allow_zero=True)
    eta = 0.1 * design.rho if eta is None else _positive(eta, "eta", keys)
    Lam = design.SB
    lam_n = float(np.linalg.norm(Lam, 2))
    kappa = float(np.linalg.cond(Lam))
    den = 1.0 - unc.k_u * kappa
    if den <= 0.0:
        raise DesignError(
            f"{_name(keys, 'k_u')} must be < 1/cond(S B) = {1.0 / kappa:.6g}, got {unc.k_u}"
        )
    c = lam_n * (unc.k_u * float(np.linalg.norm(design.L, 2)) + unc.alpha) / den
    d = (lam_n * unc.beta + eta) / den
    if design.rho <= d:
        radius = 0.0
    elif c == 0.0:
        radius = math.inf
    else:
        radius = (design.rho - d) / c
    return ReachingAnalysis(
        c=c, d=d, ball_radius=radius, rho=design.rho, delta=design.delta, eta=eta,
        lambda_min_P2=float(np.linalg.eigvalsh(design.P2).min()), _Lam_norm=lam_n,
        _kappa=kappa, _unc=unc, _L=np.asarray(design.L), _P2=np.asarray(design.P2),
    )
