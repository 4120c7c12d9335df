"""LQI state feedback with a Kalman estimator: the classical baseline (pure maths).

The baseline an AUV engineer knows: linear-quadratic state feedback on the attitude
model with integral action on the attitude error (LQI), fed by the same Kalman
estimator as the sliding mode controller (:mod:`auvctl.design.estimator`).

* Integral action (LQI; e.g. Franklin, Powell & Emami-Naeini, *Feedback Control of
  Dynamic Systems*, sec. 7.10; Skogestad & Postlethwaite, *Multivariable Feedback
  Control*, 2005, sec. 9.2.2): the plant ``x' = A x + B u``, ``y = C x`` is augmented
  with the integrals of the output error ``xi' = r - y``::

      Aa = [[A, 0], [-C, 0]],   Ba = [[B], [0]],   u = -K [x; xi] = -Kx x - Ki xi

  and ``K`` minimises ``int (z' Q z + u' R u) dt``, ``z = [x; xi]`` (``control.lqr``).
  (Aa, Ba) is stabilisable only if every output can be integrated: ``rank [[A, B],
  [C, 0]] = n + p`` (no transmission zero at s = 0, at least as many inputs as
  outputs) and (A, B) stabilisable.
* Weights by Bryson's rule (Bryson & Ho, *Applied Optimal Control*, 1975, sec. 5.4;
  Franklin et al. sec. 7.6): ``Q_ii = 1 / z_i,max^2`` and ``R_jj = 1 / u_j,max^2``,
  the largest accepted value of each state, integral and input (:func:`bryson_weights`).
* Output feedback: the state is estimated (continuous Kalman-Bucy gain ``L``), the
  controller acts on the error ``e = r - y`` only (one degree of freedom, like the mu
  controller), i.e. the estimator is fed with ``-e`` and estimates the state deviation
  that the error corresponds to (:func:`lqi_controller`)::

      x_hat' = (A - B Kx - L C) x_hat - B Ki xi - L e,   xi' = e,   u = -Kx x_hat - Ki xi

  With ``u = K(s) e`` the closed loop has exactly the poles ``eig(Aa - Ba K)`` and
  ``eig(A - L C)`` (separation principle), and the integrators make the DC gain from a
  constant input disturbance to ``y`` zero (internal model principle).
* Sampled form (:func:`lqi_controller_discrete`), for the simulator's discrete LTI
  controller on ``e[k]``: the continuous gain ``K`` on the filtered estimate of the
  discrete Kalman filter in current form (``kalman_discrete``: ZOH plant, measurement
  ``y[k]`` used at once, as the SMC's estimator), and the integrators as the exact
  integral of the sampled-and-held error, ``xi[k+1] = xi[k] + dt e[k]``. The loop
  equals the continuous design's up to the sampling (checked in the tests).
* Anti-windup (Astrom & Wittenmark, *Computer-Controlled Systems*, 3rd ed. 1997,
  sec. 9.4; Astrom & Murray, *Feedback Systems*, 2008, sec. 10.4): the controller state
  is corrected by ``Kaw (u_applied - u)``, where ``u_applied`` is the command after the
  fin angle limit. The estimator rows ``Bd`` make the estimator predict with the command
  the fins were given (observer form); the integrator rows ``-(dt / T_t) pinv(Ki)`` are
  back-calculation with tracking time constant ``T_t`` (the multivariable form of the
  PI rule ``xi' = e + (u_applied - u) / (k_i T_t)``, least squares over the fins).
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from auvctl.design.regular_form import _as_abc, _as_matrix, _name
from auvctl.errors import SOLVER_ERRORS, DesignError, SynthesisError

__all__ = ["BrysonWeights", "bryson_weights", "lqi_augment", "LqiDesign", "design_lqi", "lqi_controller",
           "DiscreteLqiController", "lqi_controller_discrete", "closed_loop_poles"]



def _freeze(obj):
    for v in obj.__dict__.values():
        if isinstance(v, np.ndarray):
            v.setflags(write=False)
    return obj


@dataclass(frozen=True, eq=False)
class BrysonWeights:
    """Diagonal LQ weights from the largest accepted values (Bryson's rule).

    Attributes
    ----------
    Q : (q, q) ``diag(1 / max_state^2)``; R : (m, m) ``diag(1 / max_input^2)``;
    max_state : (q,), max_input : (m,) the accepted maxima (units of each signal).
    """

    Q: np.ndarray
    R: np.ndarray
    max_state: np.ndarray
    max_input: np.ndarray


def bryson_weights(max_state, max_input, keys=None) -> BrysonWeights:
    """``Q = diag(1 / max_state^2)``, ``R = diag(1 / max_input^2)`` (Bryson & Ho 1975, sec. 5.4).

    Parameters
    ----------
    max_state : (q,) largest accepted value of each (augmented) state, > 0.
    max_input : (m,) largest accepted value of each input, > 0.
    keys : mapping, optional, parameter name -> spec key for messages.

    Examples
    --------
    >>> w = bryson_weights([0.1, 2.0], [0.5])
    >>> w.Q.diagonal().tolist(), w.R.diagonal().tolist()
    ([100.0, 0.25], [4.0])
    """
    out = []
    for param, v in (("max_state", max_state), ("max_input", max_input)):
        a = np.asarray(v, dtype=float).ravel()
        if a.size == 0 or not np.all(np.isfinite(a)) or np.any(a <= 0):
            raise DesignError(f"{_name(keys, param)} must be finite numbers > 0, got {np.asarray(v).tolist()}")
        out.append(a)
    xs, us = out
    return _freeze(BrysonWeights(Q=np.diag(1.0 / xs ** 2), R=np.diag(1.0 / us ** 2), max_state=xs, max_input=us))


def lqi_augment(A, B, C):
    """``(Aa, Ba)`` of the plant with the output-error integrators ``xi' = r - y`` (r = 0)."""
    A, B, C = (np.asarray(M, dtype=float) for M in (A, B, C))
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    Aa = np.block([[A, np.zeros((n, p))], [-C, np.zeros((p, p))]])
    Ba = np.vstack([B, np.zeros((p, m))])
    return Aa, Ba


@dataclass(frozen=True, eq=False)
class LqiDesign:
    """An LQI state-feedback design ``u = -Kx x - Ki xi``.

    Attributes
    ----------
    A, B, C : plant; Aa, Ba : augmented plant (:func:`lqi_augment`); Q, R : weights;
    K : (m, n + p) gain of ``control.lqr``; Kx : (m, n); Ki : (m, p);
    S : (n + p, n + p) stabilising Riccati solution; poles : ``eig(Aa - Ba K)``.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    Aa: np.ndarray
    Ba: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    K: np.ndarray
    Kx: np.ndarray
    Ki: np.ndarray
    S: np.ndarray
    poles: np.ndarray

    @property
    def n_states(self) -> int:
        return self.A.shape[0]


def _uncontrollable(Aa, Ba, tol=1e-9):
    """Eigenvalues with Re >= 0 of Aa that (Aa, Ba) cannot move (PBH test)."""
    q = Aa.shape[0]
    scale = max(1.0, np.abs(Aa).max(), np.abs(Ba).max())
    bad = []
    for lam in np.linalg.eigvals(Aa):
        if lam.real < -1e-9 * scale:
            continue
        s = np.linalg.svd(np.hstack([Aa - lam * np.eye(q), Ba]), compute_uv=False)
        if s[-1] <= tol * scale * q:
            bad.append(complex(lam))
    return bad


def design_lqi(A, B, C, Q, R, *, keys=None) -> LqiDesign:
    """LQI gain on the augmented plant by ``control.lqr``; verified.

    Parameters
    ----------
    A : (n, n); B : (n, m); C : (p, n)
    Q : (n + p, n + p) symmetric positive semidefinite weight on ``[x; xi]``.
    R : (m, m) symmetric positive definite weight on ``u``.
    keys : mapping, optional, parameter name -> spec key for messages.

    Raises
    ------
    DesignError
        Bad shapes or weights; an output that cannot be integrated (rank test); an
        unstabilisable mode.
    SynthesisError
        The returned loop is not stable or the Riccati residual is not small.
    """
    A, B, C = _as_abc(A, B, C, keys)
    n = A.shape[0]
    m, p = B.shape[1], C.shape[0]
    Q = _as_matrix(Q, "Q", keys, rows=n + p, cols=n + p)
    R = _as_matrix(R, "R", keys, rows=m, cols=m)
    for M, param, definite in ((Q, "Q", False), (R, "R", True)):
        scale = max(1.0, float(np.abs(M).max()))
        if np.abs(M - M.T).max() > 1e-10 * scale:
            raise DesignError(f"{_name(keys, param)} must be symmetric")
        lmin = float(np.linalg.eigvalsh(0.5 * (M + M.T)).min())
        if (definite and lmin <= 1e-12 * scale) or (not definite and lmin < -1e-10 * scale):
            raise DesignError(f"{_name(keys, param)} must be positive {'definite' if definite else 'semidefinite'}, "
                              f"smallest eigenvalue {lmin:.6g}")
    rosen = np.block([[A, B], [C, np.zeros((p, m))]])
    rank = int(np.linalg.matrix_rank(rosen))
    if rank < n + p:
        raise DesignError(
            f"the {p} outputs cannot all be integrated: rank [[A, B], [C, 0]] = {rank} < n + p = {n + p} "
            f"(a transmission zero at s = 0, or fewer independent inputs than outputs); "
            f"check {_name(keys, 'C')}")
    Aa, Ba = lqi_augment(A, B, C)
    bad = _uncontrollable(Aa, Ba)
    if bad:
        raise DesignError(f"the augmented plant is not stabilisable: modes {bad} cannot be moved by the inputs")
    try:
        K, S, E = control.lqr(Aa, Ba, Q, R)
    except SOLVER_ERRORS as exc:
        raise DesignError(f"LQR on the augmented plant has no stabilising solution: {exc}") from exc
    K, S, E = np.asarray(K), np.asarray(S), np.asarray(E)
    # verification: the loop is stable and S solves the Riccati equation
    poles = np.linalg.eigvals(Aa - Ba @ K)
    if not np.all(poles.real < 0):
        raise SynthesisError(f"the LQI state feedback is not stable: max Re(pole) = {poles.real.max():.3g}")
    Ri = np.linalg.inv(R)
    res = Aa.T @ S + S @ Aa - S @ Ba @ Ri @ Ba.T @ S + Q
    scale = max(1.0, float(np.abs(S).max()) * max(1.0, float(np.abs(Aa).max())))
    if np.abs(res).max() > 1e-6 * scale:
        raise SynthesisError(f"the LQI Riccati solution has residual {np.abs(res).max():.3g} (relative to {scale:.3g})")
    return _freeze(LqiDesign(A=A, B=B, C=C, Aa=Aa, Ba=Ba, Q=Q, R=R, K=K, Kx=K[:, :n].copy(), Ki=K[:, n:].copy(),
                             S=0.5 * (S + S.T), poles=poles))


def lqi_controller(design: LqiDesign, L) -> control.StateSpace:
    """The continuous output-feedback LQI controller ``u = K(s) e``, ``e = r - y`` (module docstring).

    States ``[x_hat; xi]``; ``L`` is the (n, p) Kalman gain (``kalman_continuous(...).L``).
    """
    A, B, C, Kx, Ki = design.A, design.B, design.C, design.Kx, design.Ki
    n, p = design.n_states, C.shape[0]
    L = _as_matrix(L, "L", None, rows=n, cols=p)
    Ak = np.block([[A - B @ Kx - L @ C, -B @ Ki], [np.zeros((p, n)), np.zeros((p, p))]])
    Bk = np.vstack([-L, np.eye(p)])
    Ck = np.hstack([-Kx, -Ki])
    return control.ss(Ak, Bk, Ck, np.zeros((B.shape[1], p)), name="K_lqi")


@dataclass(frozen=True, eq=False)
class DiscreteLqiController:
    """Sampled LQI controller ``z[k+1] = Ak z + Bk e``, ``u = Ck z + Dk e``, ``z = [x_pred; xi]``.

    ``Kaw`` (nz, m): anti-windup, ``z[k+1] += Kaw (u_applied[k] - u[k])`` (module docstring).
    """

    Ak: np.ndarray
    Bk: np.ndarray
    Ck: np.ndarray
    Dk: np.ndarray
    Kaw: np.ndarray
    dt: float

    @property
    def n_states(self) -> int:
        return self.Ak.shape[0]


def lqi_controller_discrete(design: LqiDesign, estimator, tracking_time: float = 0.0,
                            keys=None) -> DiscreteLqiController:
    """The sampled LQI controller on ``e[k] = r[k] - y_m[k]`` (one discrete state-space system).

    Parameters
    ----------
    design : LqiDesign
    estimator : DiscreteKalmanEstimator of the same plant (``kalman_discrete``): ``Ad, Bd, C, M, dt``.
    tracking_time : float, the integrators' back-calculation time constant ``T_t`` [s],
        ``>= dt``; 0: the integrators are not corrected (the estimator still is).

    Notes
    -----
    With the filtered estimate ``x_f = (I - M C) x_p - M e`` (the measurement of the error
    state is ``-e``), ``u = -Kx x_f - Ki xi``, ``x_p+ = Ad x_f + Bd u``, ``xi+ = xi + dt e``::

        Ak = [[(Ad - Bd Kx)(I - M C), -Bd Ki], [0, I]],   Bk = [[(Bd Kx - Ad) M], [dt I]]
        Ck = [-Kx (I - M C), -Ki],                        Dk = Kx M
    """
    Ad, Bd, C, M, dt = (np.asarray(estimator.Ad), np.asarray(estimator.Bd), np.asarray(estimator.C),
                        np.asarray(estimator.M), float(estimator.dt))
    Tt = float(tracking_time)
    if not (np.isfinite(Tt) and (Tt == 0.0 or Tt >= dt)):
        raise DesignError(f"{_name(keys, 'tracking_time')} must be 0 (no correction) or >= the sample time "
                          f"{dt:g} s, got {tracking_time!r}")
    g = dt / Tt if Tt > 0 else 0.0
    n, p = design.n_states, design.C.shape[0]
    if Ad.shape != (n, n) or Bd.shape != design.B.shape or C.shape != design.C.shape or M.shape != (n, p):
        raise DesignError(f"the discrete estimator (Ad {Ad.shape}, Bd {Bd.shape}, C {C.shape}, M {M.shape}) does "
                          f"not fit the design (n = {n}, m = {design.B.shape[1]}, p = {p})")
    Kx, Ki = design.Kx, design.Ki
    F = np.eye(n) - M @ C
    Ak = np.block([[(Ad - Bd @ Kx) @ F, -Bd @ Ki], [np.zeros((p, n)), np.eye(p)]])
    Bk = np.vstack([(Bd @ Kx - Ad) @ M, dt * np.eye(p)])
    Ck = np.hstack([-Kx @ F, -Ki])
    Dk = Kx @ M
    Kaw = np.vstack([Bd, -g * np.linalg.pinv(Ki)])
    return _freeze(DiscreteLqiController(*(np.ascontiguousarray(X) for X in (Ak, Bk, Ck, Dk, Kaw)), dt=dt))


def closed_loop_poles(G: control.StateSpace, K: control.StateSpace) -> np.ndarray:
    """Poles of the negative-feedback loop of plant ``G`` and controller ``K`` (u = K (r - y))."""
    return np.asarray(control.feedback(G * K, np.eye(G.noutputs)).poles())
