"""Controllers as the simulator sees them: arrays for the compiled loop.

- :class:`SmcController`: the unit vector law (stacked gain G, rho, delta,
  optional feed-forward) and the discrete Kalman estimator (Ad, Bd, C, M) of a
  ``design smc`` artifact.
- :class:`LtiController`: any LTI controller u = K(s) (r - y_m), e.g. the mu
  controller, discretised at the sample time with a zero-order hold on its
  input (``scipy.signal.cont2discrete``), which reproduces the continuous
  controller's response to the sampled, held error exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import cont2discrete

__all__ = ["SmcController", "LtiController"]


@dataclass(frozen=True, eq=False)
class SmcController:
    """Arrays of a sliding mode law + discrete Kalman estimator (deviation coordinates)."""

    G: np.ndarray
    rho: float
    delta: float
    F_ff: np.ndarray  # (n_fins, n) or (0, n) when there is no feed-forward
    Ad: np.ndarray
    Bd: np.ndarray
    C: np.ndarray
    M: np.ndarray
    dt: float
    name: str = "smc"
    kind: int = 0

    @classmethod
    def from_arrays(cls, z, name="smc"):
        F = np.asarray(z["law_F"], float)
        if not np.any(F):
            F = np.zeros((0, F.shape[1]))
        return cls(G=np.ascontiguousarray(z["law_G"], float), rho=float(z["law_rho"]),
                   delta=float(z["law_delta"]), F_ff=np.ascontiguousarray(F),
                   Ad=np.ascontiguousarray(z["estd_Ad"], float), Bd=np.ascontiguousarray(z["estd_Bd"], float),
                   C=np.ascontiguousarray(z["estd_C"], float), M=np.ascontiguousarray(z["estd_M"], float),
                   dt=float(z["estd_dt"]), name=name)

    @property
    def n_states(self) -> int:
        return self.Ad.shape[0]


@dataclass(frozen=True, eq=False)
class LtiController:
    """Discrete LTI controller x+ = Ak x + Bk e, u = Ck x + Dk e, e = r - y_m.

    ``Kaw`` (optional, n_states x n_fins): anti-windup, x+ += Kaw (u_applied - u) with
    u_applied the command after the fin angle limit (None: none).
    """

    Ak: np.ndarray
    Bk: np.ndarray
    Ck: np.ndarray
    Dk: np.ndarray
    dt: float
    name: str = "mu"
    kind: int = 1
    Kaw: np.ndarray | None = None

    @classmethod
    def from_continuous(cls, A, B, C, D, dt, name="mu"):
        A, B, C, D = (np.atleast_2d(np.asarray(m, float)) for m in (A, B, C, D))
        if A.size == 0:  # static gain
            n_u, n_e = D.shape
            return cls(np.zeros((0, 0)), np.zeros((0, n_e)), np.zeros((n_u, 0)), D, dt, name)
        Ad, Bd, Cd, Dd, _ = cont2discrete((A, B, C, D), dt, method="zoh")
        return cls(*(np.ascontiguousarray(m) for m in (Ad, Bd, Cd, Dd)), dt=dt, name=name)

    @property
    def n_states(self) -> int:
        return self.Ak.shape[0]

    @property
    def anti_windup(self) -> np.ndarray:
        """``Kaw`` for the compiled loop (an empty (0, n_fins) array when there is none)."""
        if self.Kaw is None:
            return np.zeros((0, self.Ck.shape[0]))
        return np.ascontiguousarray(self.Kaw, float)
