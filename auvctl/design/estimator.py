"""Kalman state estimator for the sliding mode controller (pure maths).

``docs/method.md`` section 3: the unit vector law needs the full state; a Kalman
estimator supplies it from the three attitude measurements, with process noise
``W = diag(100, 100, 100, 10, 10, 10, 10, 10, 10)`` entering through the identity
(``x' = A x + B u + w``) and measurement noise ``V = 0.1 I`` (``y = C x + v``).

* Continuous form (Kalman-Bucy; e.g. Anderson & Moore, *Optimal Filtering*, 1979,
  ch. 3; Zhou, Doyle & Glover 1996, sec. 14): ``x_hat' = A x_hat + B u +
  L (y - C x_hat)``, ``L = P C' V^-1`` with ``P`` the stabilising solution of
  ``A P + P A' - P C' V^-1 C P + G W G' = 0`` (``control.lqe``).
* Discrete form at sample time ``dt``: zero-order-hold plant
  (``scipy.signal.cont2discrete``), process noise ``Wd`` by Van Loan's method
  (C. F. Van Loan, "Computing integrals involving the matrix exponential", IEEE TAC
  23(3), 1978): ``Wd = int_0^dt e^{A t} G W G' e^{A' t} dt`` exactly (``~ G W G' dt``
  for small ``dt``), because ``W`` is a power spectral density whose effect on the
  state accumulates over the sample interval; measurement noise ``Vd = V / dt``,
  because a white measurement noise of spectral density ``V`` averaged over one
  sample (an anti-alias / band-limited sampler) has variance ``V / dt`` (the same
  convention as method.md sec. 5: sample variance = power / sample time). The
  gain is the one-step predictor gain of ``control.dlqe``.
* Separation principle check: with ``u = K x_hat`` the closed loop of plant and
  estimator has exactly the poles ``eig(A + B K)`` and ``eig(A - L C)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg
import scipy.signal

from auvctl.design.regular_form import _as_abc, _as_matrix, _name
from auvctl.errors import SOLVER_ERRORS, DesignError

__all__ = [
    "DEFAULT_W_DIAG",
    "DEFAULT_V_SCALE",
    "KalmanEstimator",
    "DiscreteKalmanEstimator",
    "kalman_continuous",
    "kalman_discrete",
    "van_loan_process_noise",
    "SeparationCheck",
    "match_poles",
    "separation_check",
]

#: Study's process-noise intensity (9-state model).
DEFAULT_W_DIAG = (100.0, 100.0, 100.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0)
#: Study's measurement-noise intensity: ``V = 0.1 I``.
DEFAULT_V_SCALE = 0.1



def _covariance(value, size, param, keys, *, definite):
    M = _as_matrix(value, param, keys, rows=size, cols=size)
    scale = max(1.0, float(np.abs(M).max()))
    if np.abs(M - M.T).max() > 1e-10 * scale:
        raise DesignError(f"{_name(keys, param)} must be symmetric")
    M = 0.5 * (M + M.T)
    lmin = float(np.linalg.eigvalsh(M).min())
    if definite and lmin <= 1e-12 * scale:
        raise DesignError(
            f"{_name(keys, param)} must be positive definite, smallest eigenvalue {lmin:.6g}"
        )
    if not definite and lmin < -1e-10 * scale:
        raise DesignError(
            f"{_name(keys, param)} must be positive semidefinite, smallest eigenvalue {lmin:.6g}"
        )
    return M


def _plant(A, B, C, W, V, G, keys):
    A, B, C = _as_abc(A, B, C, keys)
    n = A.shape[0]
    p = C.shape[0]
    G = np.eye(n) if G is None else _as_matrix(G, "G", keys, rows=n)
    if W is None:
        if G.shape[1] != len(DEFAULT_W_DIAG):
            raise DesignError(
                f"{_name(keys, 'W')} must be given for {G.shape[1]} noise inputs "
                f"(the default is for the 9-state attitude model)"
            )
        W = np.diag(DEFAULT_W_DIAG)
    W = _covariance(W, G.shape[1], "W", keys, definite=False)
    V = DEFAULT_V_SCALE * np.eye(p) if V is None else V
    V = _covariance(V, p, "V", keys, definite=True)
    return A, B, C, W, V, G


@dataclass(frozen=True, eq=False)
class KalmanEstimator:
    """Continuous Kalman-Bucy estimator ``x_hat' = A x_hat + B u + L (y - C x_hat)``.

    Attributes
    ----------
    A, B, C : plant; L : (n, p) gain; P : (n, n) error covariance;
    W, V : noise intensities; G : noise input; poles : eig(A - L C).
    F : ``A - L C`` (precomputed for :meth:`derivative`).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    L: np.ndarray
    P: np.ndarray
    W: np.ndarray
    V: np.ndarray
    G: np.ndarray
    poles: np.ndarray
    F: np.ndarray

    def derivative(self, x_hat, u, y):
        """``x_hat'`` for estimate ``x_hat``, input ``u`` and measurement ``y``."""
        return self.F @ x_hat + self.B @ u + self.L @ y


@dataclass(frozen=True, eq=False)
class DiscreteKalmanEstimator:
    """Discrete Kalman filter at sample time ``dt`` (ZOH plant).

    One-step predictor form (as ``control.dlqe``)::

        x_hat[k+1] = Ad x_hat[k] + Bd u[k] + L (y[k] - C x_hat[k])

    Equivalent filtered form: ``x_filt = correct(x_pred, y)`` (uses ``y[k]`` at
    once, ``M = P C' (C P C' + Vd)^-1``, ``L = Ad M``), then
    ``x_pred_next = predict(x_filt, u)``.

    Attributes
    ----------
    Ad, Bd, C : discrete plant; dt : float; L : predictor gain; M : innovation gain;
    P : prior (predicted) error covariance; Wd, Vd : discrete covariances;
    poles : eig(Ad - L C) (z-plane); F : ``Ad - L C``.
    """

    Ad: np.ndarray
    Bd: np.ndarray
    C: np.ndarray
    dt: float
    L: np.ndarray
    M: np.ndarray
    P: np.ndarray
    Wd: np.ndarray
    Vd: np.ndarray
    poles: np.ndarray
    F: np.ndarray

    def update(self, x_hat, u, y):
        """Predictor step: ``Ad x_hat + Bd u + L (y - C x_hat)``."""
        return self.F @ x_hat + self.Bd @ u + self.L @ y

    def correct(self, x_pred, y):
        """Measurement update ``x_pred + M (y - C x_pred)``."""
        return x_pred + self.M @ (y - self.C @ x_pred)

    def predict(self, x_filt, u):
        """Time update ``Ad x_filt + Bd u``."""
        return self.Ad @ x_filt + self.Bd @ u

    @property
    def poles_continuous(self):
        """``log(z) / dt`` of the estimator poles (for comparison with continuous)."""
        return np.log(self.poles.astype(complex)) / self.dt


def _freeze(obj):
    for v in obj.__dict__.values():
        if isinstance(v, np.ndarray):
            v.setflags(write=False)
    return obj


def kalman_continuous(A, B, C, *, W=None, V=None, G=None, keys=None) -> KalmanEstimator:
    """Continuous Kalman estimator (``control.lqe``).

    Parameters
    ----------
    A : (n, n); B : (n, m); C : (p, n)
    W : (q, q) process-noise intensity, default :data:`DEFAULT_W_DIAG` (``n = 9``).
    V : (p, p) measurement-noise intensity, default ``0.1 I``.
    G : (n, q) noise input, default identity.
    keys : mapping, optional, parameter name -> spec key for messages.
    """
    A, B, C, W, V, G = _plant(A, B, C, W, V, G, keys)
    try:
        L, P, E = control.lqe(A, G, C, W, V)
    except SOLVER_ERRORS as exc:
        raise DesignError(
            f"Kalman estimator has no stabilising solution (is (A, C) detectable and "
            f"(A, G W^1/2) free of uncontrollable imaginary-axis modes?): {exc}"
        ) from exc
    L = np.asarray(L)
    P = np.asarray(P)
    return _freeze(KalmanEstimator(A=A, B=B, C=C, L=L, P=0.5 * (P + P.T), W=W, V=V, G=G,
                                   poles=np.asarray(E), F=A - L @ C))


def van_loan_process_noise(A, Wc, dt):
    """``int_0^dt expm(A t) Wc expm(A' t) dt`` by Van Loan's block exponential.

    ``expm([[-A, Wc], [0, A']] dt) = [[., F12], [0, F22]]`` gives
    ``Ad = F22'`` and the integral ``Ad F12``.
    """
    n = A.shape[0]
    blk = np.zeros((2 * n, 2 * n))
    blk[:n, :n] = -A
    blk[:n, n:] = Wc
    blk[n:, n:] = A.T
    E = scipy.linalg.expm(blk * dt)
    Ad = E[n:, n:].T
    Wd = Ad @ E[:n, n:]
    return 0.5 * (Wd + Wd.T)


def kalman_discrete(A, B, C, dt, *, W=None, V=None, G=None, noise="van_loan",
                    keys=None) -> DiscreteKalmanEstimator:
    """Discrete Kalman filter for the ZOH discretisation at ``dt`` (``control.dlqe``).

    Parameters
    ----------
    A, B, C, W, V, G : as :func:`kalman_continuous` (continuous intensities).
    dt : float > 0, sample time [s].
    noise : "van_loan" (exact ``Wd``, default) or "euler" (``Wd = G W G' dt``).
    Measurement noise is ``Vd = V / dt`` in both cases.
    """
    A, B, C, W, V, G = _plant(A, B, C, W, V, G, keys)
    try:
        dt = float(dt)
    except (TypeError, ValueError) as exc:
        raise DesignError(f"{_name(keys, 'dt')} must be a number, got {dt!r}") from exc
    if not (np.isfinite(dt) and dt > 0.0):
        raise DesignError(f"{_name(keys, 'dt')} must be > 0, got {dt!r}")
    n, p = A.shape[0], C.shape[0]
    Ad, Bd, *_ = scipy.signal.cont2discrete(
        (A, B, C, np.zeros((p, B.shape[1]))), dt, method="zoh")
    Wc = G @ W @ G.T
    if noise == "van_loan":
        Wd = van_loan_process_noise(A, Wc, dt)
    elif noise == "euler":
        Wd = Wc * dt
    else:
        raise DesignError(f"{_name(keys, 'noise')} must be \"van_loan\" or \"euler\", got {noise!r}")
    Vd = V / dt
    try:
        Lp, P, E = control.dlqe(Ad, np.eye(n), C, Wd, Vd)
    except SOLVER_ERRORS as exc:
        raise DesignError(f"discrete Kalman filter at dt={dt} has no stabilising solution: {exc}") from exc
    P = 0.5 * (np.asarray(P) + np.asarray(P).T)
    Mg = P @ C.T @ np.linalg.inv(C @ P @ C.T + Vd)
    Lp = np.asarray(Lp)
    return _freeze(DiscreteKalmanEstimator(
        Ad=np.asarray(Ad), Bd=np.asarray(Bd), C=C, dt=dt, L=Lp, M=Mg, P=P, Wd=Wd, Vd=Vd,
        poles=np.asarray(E), F=np.asarray(Ad) - Lp @ C))


@dataclass(frozen=True)
class SeparationCheck:
    """Closed-loop poles of ``u = K x_hat`` with and without the estimator.

    Attributes
    ----------
    state_feedback_poles : eig(A + B K)
    estimator_poles : eig(A - L C)
    observer_loop_poles : eigenvalues of the 2n-state plant + estimator loop
    max_mismatch : float
        Largest distance from an observer-loop pole to the union of the other two
        (zero up to rounding by the separation principle).
    """

    state_feedback_poles: np.ndarray
    estimator_poles: np.ndarray
    observer_loop_poles: np.ndarray
    max_mismatch: float


def separation_check(A, B, K, C, L) -> SeparationCheck:
    """Poles of ``x' = A x + B K x_hat``, ``x_hat' = A x_hat + B K x_hat + L C (x - x_hat)``.

    Works for discrete time too (pass ``Ad, Bd`` and the predictor gain).
    """
    A, B, K, C, L = (np.asarray(M, dtype=float) for M in (A, B, K, C, L))
    big = np.block([[A, B @ K], [L @ C, A + B @ K - L @ C]])
    p_sf = np.linalg.eigvals(A + B @ K)
    p_est = np.linalg.eigvals(A - L @ C)
    p_all = np.linalg.eigvals(big)
    return match_poles(p_all, p_sf, p_est)


def match_poles(p_all, p_sf, p_est) -> SeparationCheck:
    """The separation check of a loop's poles ``p_all`` against eig(state feedback) u eig(estimator).

    The two sets are matched as multisets (greedy nearest, in sorted order), so repeated poles are
    compared fairly; the result's mismatch is the largest distance of a matched pair.
    """
    remaining = list(np.concatenate([p_sf, p_est]))
    worst = 0.0
    for z in sorted(p_all, key=lambda c: (c.real, c.imag)):
        d = [abs(z - w) for w in remaining]
        i = int(np.argmin(d))
        worst = max(worst, d[i])
        remaining.pop(i)
    return SeparationCheck(np.asarray(p_sf), np.asarray(p_est), np.asarray(p_all), float(worst))
