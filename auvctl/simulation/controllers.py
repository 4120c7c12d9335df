"""Controllers as the simulator sees them: arrays for the compiled loop.

- :class:`SmcController`: the unit vector law (stacked gain G, rho, delta,
  optional feed-forward) and the discrete Kalman estimator (Ad, Bd, C, M) of a
  ``design smc`` artifact; with integral action (``n_integrators > 0``) ``G`` acts
  on ``[x_I; x_hat - x_ref]`` and the controller state is ``[x_pred; x_I]``
  (:mod:`auvctl.simulation.closed_loop`).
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
    """Arrays of a sliding mode law + discrete Kalman estimator (deviation coordinates).

    ``n_integrators``: integrators of the measured attitude error ``r - y_m`` (0: the
    plain law; otherwise ``G`` has ``n_integrators`` leading columns for them).
    """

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
    n_integrators: int = 0

    @classmethod
    def from_arrays(cls, z, name="smc"):
        F = np.asarray(z["law_F"], float)
        if not np.any(F):
            F = np.zeros((0, F.shape[1]))
        ni = int(z["law_n_integrators"]) if "law_n_integrators" in z else 0
        return cls(G=np.ascontiguousarray(z["law_G"], float), rho=float(z["law_rho"]),
                   delta=float(z["law_delta"]), F_ff=np.ascontiguousarray(F),
                   Ad=np.ascontiguousarray(z["estd_Ad"], float), Bd=np.ascontiguousarray(z["estd_Bd"], float),
                   C=np.ascontiguousarray(z["estd_C"], float), M=np.ascontiguousarray(z["estd_M"], float),
                   dt=float(z["estd_dt"]), name=name, n_integrators=ni)

    @property
    def n_states(self) -> int:
        """Estimator states plus integrators (the simulator's controller state)."""
        return self.Ad.shape[0] + self.n_integrators


@dataclass(frozen=True, eq=False)
class LtiController:
    """Discrete LTI controller x+ = Ak x + Bk e, u = Ck x + Dk e, e = r - y_m."""

    Ak: np.ndarray
    Bk: np.ndarray
    Ck: np.ndarray
    Dk: np.ndarray
    dt: float
    name: str = "mu"
    kind: int = 1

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
