"""Fin allocation and the regular form of a linear plant (pure maths).

Implements the first step of the sliding mode design of ``docs/method.md`` section 3:

* **Fin allocation.** The 8 fins of the vehicle act on only about 5 independent
  directions (sway force + yaw moment and heave force + pitch moment from bow and
  stern, roll moment from differential deflection), so the plant input matrix ``B``
  is rank deficient and the regular form, which needs ``B`` of full column rank,
  does not exist for it. A fin allocation ``T_alloc`` (``m x k``, ``k = rank B``)
  defines ``k`` virtual inputs ``v`` with ``u_fins = T_alloc v`` and
  ``B_v = B T_alloc`` of full column rank. :func:`fin_allocation` builds it from
  the singular value decomposition of ``B`` (minimum-norm distribution) or checks a
  user-given matrix (e.g. named virtual inputs rudder / elevator / aileron).

* **Regular form.** Edwards & Spurgeon (1998), *Sliding Mode Control: Theory and
  Applications*, section 3.5 (and Zinober (ed.) 1990, ch. 1-2): an orthogonal
  ``T_r`` from the QR decomposition of ``B`` gives ``T_r B = [0; B2]`` with ``B2``
  (``m x m``) invertible, so ``z = T_r x`` obeys::

      z1' = A11 z1 + A12 z2
      z2' = A21 z1 + A22 z2 + B2 u

  The sliding motion lives in ``z1`` and is independent of ``A21, A22, B2``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from auvctl.errors import DesignError

__all__ = [
    "DEFAULT_RANK_TOL",
    "FinAllocation",
    "RegularForm",
    "numerical_rank",
    "fin_allocation",
    "regular_form",
]

#: Default relative tolerance for the numerical rank of ``B``: a singular value
#: ``sigma_i`` counts when ``sigma_i > tol * sigma_max``. 1e-6 sits well above
#: rounding (~1e-16) and the noise of a finite-difference linearisation (~1e-8 for
#: central differences), and well below any physically meaningful fin-effect ratio.
#: Fins that act *nearly* identically (ratios 1e-6 .. 1e-2) pass the rank test but
#: give an ill-conditioned ``B2``: :attr:`RegularForm.cond_B2` reports it.
DEFAULT_RANK_TOL = 1e-6


def _name(keys, param):
    """Spec key for ``param`` (``keys`` maps parameter names to spec key paths)."""
    if keys and param in keys:
        return keys[param]
    return param


def _as_matrix(value, param, keys, *, rows=None, cols=None):
    try:
        arr = np.array(value, dtype=float, ndmin=2)
    except (TypeError, ValueError) as exc:
        raise DesignError(
            f"{_name(keys, param)} must be a real matrix, got {value!r}"
        ) from exc
    if arr.ndim != 2:
        raise DesignError(
            f"{_name(keys, param)} must be a 2-D matrix, got shape {arr.shape}"
        )
    if (rows is not None and arr.shape[0] != rows) or (
        cols is not None and arr.shape[1] != cols
    ):
        want = f"({rows if rows is not None else '*'}, {cols if cols is not None else '*'})"
        raise DesignError(
            f"{_name(keys, param)} must have shape {want}, got {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise DesignError(f"{_name(keys, param)} must be finite, got non-finite entries")
    return arr


def _as_abc(A, B, C, keys):
    """(A, B, C) as checked float matrices: A square n x n, B with n rows, C with n columns."""
    A = _as_matrix(A, "A", keys)
    n = A.shape[0]
    if A.shape != (n, n):
        raise DesignError(f"{_name(keys, 'A')} must be square, got shape {A.shape}")
    return A, _as_matrix(B, "B", keys, rows=n), _as_matrix(C, "C", keys, cols=n)


def _fmt(values):
    """Singular values on one line for error messages."""
    return np.array2string(np.asarray(values), precision=4, separator=", ",
                           max_line_width=10**6)


def numerical_rank(singular_values, tol=DEFAULT_RANK_TOL):
    """Number of singular values above ``tol * max(singular_values)``.

    Parameters
    ----------
    singular_values : array_like
        Singular values, any order.
    tol : float
        Relative tolerance (see :data:`DEFAULT_RANK_TOL`).

    Returns
    -------
    int
    """
    sv = np.asarray(singular_values, dtype=float)
    if sv.size == 0 or sv.max() == 0.0:
        return 0
    return int(np.sum(sv > tol * sv.max()))


@dataclass(frozen=True)
class FinAllocation:
    """A map from ``k`` virtual inputs to the ``m`` physical inputs.

    Attributes
    ----------
    T_alloc : ndarray, shape (m, k)
        ``u_fins = T_alloc @ v``.
    B_v : ndarray, shape (n, k)
        ``B @ T_alloc``, of full column rank.
    method : str
        ``"identity"`` (B already full column rank), ``"svd"`` or ``"user"``.
    singular_values_B : ndarray
        Singular values of the physical ``B`` (descending).
    rank_B : int
        Numerical rank of ``B`` at ``tol``.
    tol : float
        Relative rank tolerance used.
    names : tuple of str
        Names of the virtual inputs (``v1..vk`` unless given).
    """

    T_alloc: np.ndarray
    B_v: np.ndarray
    method: str
    singular_values_B: np.ndarray
    rank_B: int
    tol: float
    names: tuple

    @property
    def k(self):
        """Number of virtual inputs."""
        return self.T_alloc.shape[1]


def fin_allocation(B, allocation=None, *, tol=DEFAULT_RANK_TOL, names=None, keys=None):
    """Build or check the fin allocation ``T_alloc`` for input matrix ``B``.

    Parameters
    ----------
    B : array_like, shape (n, m)
        Physical input matrix (e.g. 8 fin columns).
    allocation : None, "svd" or array_like (m, k)
        * ``None``: use the physical inputs (``T_alloc = I``); ``B`` must have full
          column rank, otherwise a :class:`DesignError` lists its singular values.
        * ``"svd"``: ``B = U diag(sigma) V'``; ``k`` = numerical rank at ``tol``;
          ``T_alloc = V[:, :k]`` (right singular vectors of the nonzero singular
          values). Then ``B_v = U_k diag(sigma_k)`` and, for any generalised force
          ``B_v v`` the fins can produce, ``T_alloc v`` is the minimum 2-norm fin
          vector producing it (``pinv(B) B_v = V_k``); ``||u_fins|| = ||v||``.
        * a matrix: a user allocation (e.g. columns rudder / elevator / aileron);
          ``B @ allocation`` must have full column rank.
    tol : float
        Relative rank tolerance (default :data:`DEFAULT_RANK_TOL`).
    names : sequence of str, optional
        Names of the virtual inputs.
    keys : mapping, optional
        Parameter name -> spec key, used in error messages (``"allocation"``,
        ``"tol"``).

    Returns
    -------
    FinAllocation

    Raises
    ------
    DesignError
        Rank-deficient ``B`` without allocation, rank-deficient ``B @ allocation``,
        wrong shapes, bad tolerance.
    """
    B = _as_matrix(B, "B", keys)
    n, m = B.shape
    if not (isinstance(tol, (int, float)) and 0.0 < float(tol) < 1.0):
        raise DesignError(f"{_name(keys, 'tol')} must be in (0, 1), got {tol!r}")
    sv = scipy.linalg.svd(B, compute_uv=False)
    rank_B = numerical_rank(sv, tol)
    sv_txt = _fmt(sv)
    if rank_B == 0:
        raise DesignError(f"B has no input direction above tol={tol} (singular values {sv_txt})")

    if allocation is None:
        if rank_B < m:
            raise DesignError(
                f"B ({n}x{m}) is rank deficient: numerical rank {rank_B} < {m} inputs at "
                f"relative tolerance {tol} (singular values {sv_txt}); give "
                f"{_name(keys, 'allocation')} (\"svd\" or an {m}xk matrix)"
            )
        T = np.eye(m)
        method = "identity"
    elif isinstance(allocation, str):
        if allocation.lower() != "svd":
            raise DesignError(
                f"{_name(keys, 'allocation')} must be \"svd\", None or an {m}xk matrix, "
                f"got {allocation!r}"
            )
        _, _, vh = scipy.linalg.svd(B)
        T = vh[:rank_B].T.copy()
        method = "svd"
    else:
        T = _as_matrix(allocation, "allocation", keys, rows=m)
        if T.shape[1] > rank_B:
            raise DesignError(
                f"{_name(keys, 'allocation')} has {T.shape[1]} columns but B has only "
                f"rank {rank_B} (singular values {sv_txt}): at most {rank_B} virtual inputs"
            )
        svv = scipy.linalg.svd(B @ T, compute_uv=False)
        if numerical_rank(svv, tol) < T.shape[1] or svv.min() <= tol * sv.max():
            raise DesignError(
                f"B @ {_name(keys, 'allocation')} must have full column rank "
                f"{T.shape[1]}, singular values {_fmt(svv)}"
            )
        method = "user"

    k = T.shape[1]
    if names is None:
        names = tuple(f"v{i + 1}" for i in range(k))
    else:
        names = tuple(str(x) for x in names)
        if len(names) != k:
            raise DesignError(
                f"{_name(keys, 'names')} must name {k} virtual inputs, got {len(names)}"
            )
    return FinAllocation(
        T_alloc=T,
        B_v=B @ T,
        method=method,
        singular_values_B=sv,
        rank_B=rank_B,
        tol=float(tol),
        names=names,
    )


@dataclass(frozen=True)
class RegularForm:
    """Regular form ``z = Tr x`` of ``(A, B)`` (Edwards & Spurgeon 1998, sec. 3.5).

    Attributes
    ----------
    Tr : ndarray, shape (n, n)
        Orthogonal; ``Tr @ B = [0; B2]``.
    A11, A12, A21, A22 : ndarray
        Blocks of ``Tr A Tr'`` (``A11`` is ``(n-m) x (n-m)``).
    B2 : ndarray, shape (m, m)
        Invertible (upper triangular, from the QR factor).
    cond_B2 : float
        2-norm condition number of ``B2`` (= that of ``B``).
    singular_values_B : ndarray
        Singular values of ``B``, descending.
    """

    Tr: np.ndarray
    A11: np.ndarray
    A12: np.ndarray
    A21: np.ndarray
    A22: np.ndarray
    B2: np.ndarray
    cond_B2: float
    singular_values_B: np.ndarray

    @property
    def n(self):
        """State dimension."""
        return self.Tr.shape[0]

    @property
    def m(self):
        """Input dimension (of the full-rank ``B`` used)."""
        return self.B2.shape[0]

    @property
    def A_regular(self):
        """``Tr A Tr'`` as one matrix."""
        return np.block([[self.A11, self.A12], [self.A21, self.A22]])

    @property
    def B_regular(self):
        """``Tr B = [0; B2]``."""
        return np.vstack([np.zeros((self.n - self.m, self.m)), self.B2])

    def transform_weight(self, Q):
        """Blocks ``(Q11, Q12, Q22)`` of ``Tr Q Tr'`` for a weight ``Q`` in original
        coordinates (``x'Qx = z'(Tr Q Tr')z`` since ``x = Tr' z``)."""
        Qr = self.Tr @ np.asarray(Q, dtype=float) @ self.Tr.T
        Qr = 0.5 * (Qr + Qr.T)
        p = self.n - self.m
        return Qr[:p, :p], Qr[:p, p:], Qr[p:, p:]


def regular_form(A, B, *, tol=DEFAULT_RANK_TOL, keys=None):
    """Regular form of ``(A, B)`` by an orthogonal transform from the QR of ``B``.

    ``B = Q R`` (``scipy.linalg.qr``, full mode) with ``R = [R1; 0]``; the rows of
    ``Q'`` are reordered so the last ``m`` span ``range(B)``:
    ``Tr = [Q[:, m:]'; Q[:, :m]']``, hence ``Tr B = [0; R1]`` and ``B2 = R1``.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
        Must have full column rank (use :func:`fin_allocation` first for the fins).
    tol : float
        Relative rank tolerance (default :data:`DEFAULT_RANK_TOL`).
    keys : mapping, optional
        Parameter name -> spec key for error messages.

    Returns
    -------
    RegularForm

    Raises
    ------
    DesignError
        Shapes inconsistent, ``m >= n``, or ``B`` rank deficient (message lists the
        singular values and points to the fin allocation).
    """
    A = _as_matrix(A, "A", keys)
    n = A.shape[0]
    if A.shape != (n, n):
        raise DesignError(f"{_name(keys, 'A')} must be square, got shape {A.shape}")
    B = _as_matrix(B, "B", keys, rows=n)
    m = B.shape[1]
    if m >= n:
        raise DesignError(
            f"{_name(keys, 'B')} must have fewer columns than states for a sliding "
            f"surface, got {m} inputs for {n} states"
        )
    sv = scipy.linalg.svd(B, compute_uv=False)
    if numerical_rank(sv, tol) < m:
        raise DesignError(
            f"B ({n}x{m}) is rank deficient at relative tolerance {tol} (singular values "
            f"{_fmt(sv)}): the regular form needs "
            f"full column rank; use a fin allocation (allocation=\"svd\" or a matrix)"
        )
    Qf, _ = scipy.linalg.qr(B, mode="full")
    Tr = np.vstack([Qf[:, m:].T, Qf[:, :m].T])
    Ar = Tr @ A @ Tr.T
    Br = Tr @ B
    p = n - m
    B2 = Br[p:, :].copy()
    return RegularForm(
        Tr=Tr,
        A11=Ar[:p, :p].copy(),
        A12=Ar[:p, p:].copy(),
        A21=Ar[p:, :p].copy(),
        A22=Ar[p:, p:].copy(),
        B2=B2,
        cond_B2=float(np.linalg.cond(B2)),
        singular_values_B=sv,
    )
