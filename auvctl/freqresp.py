"""Frequency responses of state-space models and frequency grids: the one evaluator of
G(s) = C (sI - A)^-1 B + D and the one check of a frequency grid.

The evaluator reduces A to its complex Schur form A = Z T Z^H once
(``scipy.linalg.schur``), then solves the triangular (s I - T) X = Z^H B by back
substitution for all frequencies at once: G(s) = (C Z) X + D. That is backward stable
(the triangular variant of Laub's Hessenberg method, A. J. Laub, "Efficient multivariable
frequency response computations", IEEE TAC 26(2), 1981) and costs O(n^3) once plus O(n^2 m) per frequency, against O(n^3) per frequency for a
batched LU solve; python-control's evaluation lost ~1e-8 relative accuracy at low frequency on
interconnected plants (the D-K iteration's tests). Continuous time: s = j omega (omega = inf
gives D); discrete time with sample time dt: s = exp(j omega dt). A pole on the grid (s I - T
singular) raises ``numpy.linalg.LinAlgError``, as a batched solve would.

Used by the linear model's frequency data (:mod:`auvctl.linearize`), the loop analysis
(:mod:`auvctl.analysis.loops`), mu analysis (:mod:`auvctl.analysis.mu`), the robust margin
(:mod:`auvctl.analysis.robust_margin`) and the D-K iteration (:mod:`auvctl.design.dk_iteration`).
Imports numpy, scipy and auvctl's errors only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

__all__ = ["StateSpaceResponse", "ss_response", "response", "magnitude", "check_omega"]


@dataclass(frozen=True)
class StateSpaceResponse:
    """The Schur form of a state-space model, ready to evaluate at any frequency (see the module docstring).

    Attributes
    ----------
    T : (n, n) complex upper triangular Schur factor of A
    Bt, Ct : Z^H B (n, m) and C Z (p, n)
    D : (p, m) complex feed-through
    dt : float  sample time [s]; 0 for continuous time
    """

    T: np.ndarray
    Bt: np.ndarray
    Ct: np.ndarray
    D: np.ndarray
    dt: float = 0.0

    @classmethod
    def of(cls, A, B, C, D, dt: float = 0.0) -> "StateSpaceResponse":
        A, B, C = (np.asarray(m, dtype=float) for m in (A, B, C))
        D = np.asarray(D, dtype=complex)
        if A.shape[0] == 0:
            return cls(np.zeros((0, 0), complex), np.zeros((0, D.shape[1]), complex),
                       np.zeros((D.shape[0], 0), complex), D, float(dt))
        T, Z = scipy.linalg.schur(A.astype(complex), output="complex")
        return cls(T, Z.conj().T @ B, C @ Z, D, float(dt))

    def __call__(self, omega) -> np.ndarray:
        """G at the frequencies ``omega`` [rad/s], shape (nf, p, m)."""
        w = np.asarray(omega, dtype=float).ravel()
        out = np.empty((w.size,) + self.D.shape, dtype=complex)
        fin = np.isfinite(w) if self.dt == 0 else np.ones(w.size, bool)
        out[~fin] = self.D                      # continuous time, omega = inf
        n = self.T.shape[0]
        if n == 0 or not fin.any():
            out[fin] = self.D
            return out
        wf = w[fin]
        s = np.exp(1j * wf * self.dt) if self.dt > 0 else 1j * wf
        diag = s[:, None] - np.diag(self.T)[None, :]
        if np.any(diag == 0):
            raise np.linalg.LinAlgError("sI - A is singular at a frequency of the grid (a pole on it)")
        m = self.Bt.shape[1]
        X = np.empty((wf.size, n, m), dtype=complex)
        for i in range(n - 1, -1, -1):         # back substitution of (sI - T) X = Bt, all frequencies at once
            rhs = np.broadcast_to(self.Bt[i], (wf.size, m))
            if i < n - 1:
                rhs = rhs + np.einsum("j,fjm->fm", self.T[i, i + 1:], X[:, i + 1:, :])
            X[:, i, :] = rhs / diag[:, i:i + 1]
        out[fin] = np.einsum("pn,fnm->fpm", self.Ct, X) + self.D
        return out


def ss_response(A, B, C, D, omega, dt: float = 0.0) -> np.ndarray:
    """``C (sI - A)^-1 B + D`` at ``s = j omega`` (or ``exp(j omega dt)``), shape (nf, p, m)."""
    return StateSpaceResponse.of(A, B, C, D, dt)(omega)


def _dt(sys) -> float:
    dt = getattr(sys, "dt", 0)
    return 0.0 if dt in (None, 0) else (1.0 if dt is True else float(dt))


def response(sys, omega) -> np.ndarray:
    """The frequency response (nf, p, m) of a python-control system (StateSpace or TransferFunction)."""
    import control

    sys = control.ss(sys)
    return ss_response(sys.A, sys.B, sys.C, sys.D, omega, _dt(sys))


def magnitude(sys, omega) -> np.ndarray:
    """|G(j omega)| (nf,) of a SISO python-control system (a weight's or a bound's magnitude)."""
    return np.abs(response(sys, omega)).ravel()


def check_omega(omega, name: str = "omega", *, min_points: int = 1, positive: bool = False,
                error: type[Exception] = ValueError) -> np.ndarray:
    """A frequency grid [rad/s] checked by the one rule: a 1-D array of at least ``min_points``
    finite frequencies, >= 0 (> 0 with ``positive``, for a log-frequency fit), strictly increasing.

    Raises
    ------
    error
        (a typed error of the caller: ``MuError``, ``DesignError``) naming ``name``, what was
        expected and what was received.
    """
    try:
        w = np.asarray(omega, dtype=float)
    except (TypeError, ValueError) as exc:
        raise error(f"{name} must be an array of frequencies [rad/s], got {omega!r}") from exc
    lower = "> 0" if positive else ">= 0"
    if w.ndim != 1 or w.size < min_points:
        raise error(f"{name} must be a 1-D grid of at least {min_points} frequencies [rad/s], got shape {w.shape}")
    if not (np.all(np.isfinite(w)) and np.all(w > 0 if positive else w >= 0) and np.all(np.diff(w) > 0)):
        raise error(f"{name} must be finite, {lower} and strictly increasing (rad/s), got "
                    f"{np.array2string(w[:5], precision=4)}{' ...' if w.size > 5 else ''}")
    return w
