"""Controllers as the simulator sees them: arrays for the compiled loop.

- :class:`SmcController`: the unit vector law (stacked gain G, rho, delta,
  optional feed-forward) and the discrete Kalman estimator (Ad, Bd, C, M) of a
  ``design smc`` artifact; with integral action (``n_integrators > 0``) ``G`` acts
  on ``[x_I; x_hat - x_ref]`` and the controller state is ``[x_pred; x_I]``
  (:mod:`auvctl.simulation.closed_loop`).
- :class:`LtiController`: any LTI controller u = K(s) (r - y_m), e.g. the mu
  controller, discretised at the sample time with a zero-order hold on its
  input (``scipy.signal.cont2discrete``), which reproduces the continuous
  controller's response to the sampled, held error exactly. Optional linear
  anti-windup: ``L`` (x+ = Ak x + Bk e + L (u_sat - u), see
  :mod:`auvctl.simulation.closed_loop`); :meth:`LtiController.from_artifact`
  loads a ``design mu`` artifact with the anti-windup it designed
  (:mod:`auvctl.design.anti_windup`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..records import LqrDesignRecord, MuControllerRecord, SmcLawRecord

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
    def from_record(cls, r: SmcLawRecord, name="smc"):
        """The controller of a ``design smc`` artifact's record."""
        F = np.asarray(r.law_F, float)
        if not np.any(F):
            F = np.zeros((0, F.shape[1]))
        c = lambda m: np.ascontiguousarray(m, float)
        return cls(G=c(r.law_G), rho=r.law_rho, delta=r.law_delta, F_ff=c(F), Ad=c(r.estd_Ad), Bd=c(r.estd_Bd),
                   C=c(r.estd_C), M=c(r.estd_M), dt=r.estd_dt, name=name, n_integrators=r.law_n_integrators)

    @classmethod
    def from_arrays(cls, z, name="smc"):
        """The controller of a ``design smc`` artifact's arrays (:class:`~auvctl.records.SmcLawRecord`)."""
        return cls.from_record(SmcLawRecord.from_npz(z), name=name)

    @property
    def n_states(self) -> int:
        """Estimator states plus integrators (the simulator's controller state)."""
        return self.Ad.shape[0] + self.n_integrators


@dataclass(frozen=True, eq=False)
class LtiController:
    """Discrete LTI controller x+ = Ak x + Bk e + L (u_sat - u), u = Ck x + Dk e, e = r - y_m.

    ``L``: (n_states, n_fins) anti-windup gain, or None (plain controller).
    ``anti_windup``: the scheme's name (``'none'`` for the plain controller).
    ``aw_rate_limit``: u_sat is clipped to the rate band as well as to the angle limit.
    """

    Ak: np.ndarray
    Bk: np.ndarray
    Ck: np.ndarray
    Dk: np.ndarray
    dt: float
    name: str = "mu"
    kind: int = 1
    L: np.ndarray = field(default=None)
    anti_windup: str = "none"
    aw_rate_limit: bool = False

    @classmethod
    def from_continuous(cls, A, B, C, D, dt, name="mu"):
        A, B, C, D = (np.atleast_2d(np.asarray(m, float)) for m in (A, B, C, D))
        if A.size == 0:  # static gain
            n_u, n_e = D.shape
            return cls(np.zeros((0, 0)), np.zeros((0, n_e)), np.zeros((n_u, 0)), D, dt, name)
        from scipy.signal import cont2discrete  # here: scipy.signal costs ~0.3 s to import

        Ad, Bd, Cd, Dd, _ = cont2discrete((A, B, C, D), dt, method="zoh")
        return cls(*(np.ascontiguousarray(m) for m in (Ad, Bd, Cd, Dd)), dt=dt, name=name)

    @classmethod
    def from_record(cls, r: MuControllerRecord, name="mu"):
        """The controller of a ``design mu`` artifact's record, with its anti-windup.

        Without anti-windup (``aw_scheme`` absent or ``'none'``): ``K_A``..``K_D`` discretised
        (zero-order hold) at ``sample_time``; with one, the discrete controller ``aw_Ak``..
        ``aw_Dk`` with gain ``aw_L`` (designed at ``sample_time``) and the fin limits
        ``aw_limits`` (``'angle'`` or ``'angle_and_rate'``).
        """
        if not r.has_anti_windup:
            return cls.from_continuous(r.K_A, r.K_B, r.K_C, r.K_D, r.sample_time, name=name)
        m = [np.ascontiguousarray(np.atleast_2d(np.asarray(k, float))) for k in (r.aw_Ak, r.aw_Bk, r.aw_Ck, r.aw_Dk, r.aw_L)]
        return cls(*m[:4], dt=r.sample_time, name=name, L=m[4], anti_windup=r.aw_scheme,
                   aw_rate_limit=r.aw_limits == "angle_and_rate")

    @classmethod
    def from_artifact(cls, z, name="mu"):
        """The controller of a ``design mu`` artifact's arrays ``z`` (:class:`~auvctl.records.MuControllerRecord`)."""
        return cls.from_record(MuControllerRecord.from_npz(z), name=name)

    @classmethod
    def from_lqr_record(cls, r: LqrDesignRecord, name="lqr"):
        """The sampled LQI baseline of a ``design lqr`` artifact (discrete Kalman filter + integrators),
        with its conditioning anti-windup on the angle-clipped command (``design_lqr.anti_windup``)."""
        c = lambda m: np.ascontiguousarray(m, float)
        return cls(c(r.Kd_A), c(r.Kd_B), c(r.Kd_C), c(r.Kd_D), dt=r.sample_time, name=name, L=c(r.Kd_Kaw),
                   anti_windup="conditioning")

    @property
    def n_states(self) -> int:
        return self.Ak.shape[0]

    @property
    def Lk(self) -> np.ndarray:
        """The anti-windup gain for the compiled loop ((n_states, 0) when there is none)."""
        if self.L is None:
            return np.zeros((self.n_states, 0))
        return np.ascontiguousarray(self.L, float)
