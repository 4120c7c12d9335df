"""Linear anti-windup for a sampled LTI controller: model recovery (MRAW).

Scheme ``model_recovery`` (Zaccarian & Teel, *Modern Anti-windup Synthesis*,
Princeton 2011, chapter 5, "model recovery anti-windup"; Teel & Kapoor, ECC 1997;
the framework of Kothare, Campo, Morari & Nett, Automatica 30(12) 1994, where
Hanus' conditioning and the observer form are other choices of the same
compensator). A copy of the plant the controller was designed for,

    x_aw+ = Ap x_aw + Bp (K_aw x_aw + (u_sat - u)),    y_aw = Cp x_aw,

is driven by what the actuator did not deliver, ``u_sat - u``. The controller
sees the measurement with the copy's output removed, e = r - (y_m - y_aw), and
commands u = y_c + K_aw x_aw (y_c its own output). By linearity the plant state
is the one of the *unconstrained* linear loop plus x_aw, so the controller
evolves exactly as in the linear loop it was designed for (no windup), and x_aw
returns to 0 through the stable ``Ap + Bp K_aw`` once the fins are no longer
limited. ``K_aw`` is the discrete LQR gain of the copy with the cost
``sum(w |Cp x_aw|^2 + |v|^2)`` (``w``: ``weight``, attitude [rad] against fin
[rad]; plus ``1e-6 |x_aw|^2`` so that every mode is weighted), which also
stabilises the yaw integrator and any unstable mode of the copy.

With nothing saturated ``u_sat - u`` is exactly 0, x_aw stays exactly 0 and the
loop is the plain controller's (:mod:`auvctl.simulation.closed_loop`).

Which limits define u_sat (``limits``): ``'angle'`` (the angle limit) or
``'angle_and_rate'`` (also the rate band of
:func:`auvctl.simulation.runner.anti_windup_band`). The copy has no servo (it is
the plant the controller was designed for), so with ``'angle_and_rate'`` it
takes the rate-limited servo's effective command for the fin angle; measured
on the default study (13-state mu controller, weight 1), ``'angle'`` gives the
lower IAE in cases A, B and C and the lower overshoot in case C, ``'angle_and_rate'``
the lower rate-limit occupancy (9 % against 17 % of case A) and, on the open-loop
unstable specs/symmetric_study.yaml, the lower case-A yaw overshoot (19 % against
33 %; none: 213 %).

Why not the alternatives (measured on the default study): Hanus, Kinnaert & Henrotte (Automatica
23(6) 1987) condition the controller with ``L = Bk Dk^-1``, which needs an
invertible direct feedthrough; the mu controller is strictly proper (Dk = 0).
The observer form ``L`` (Astrom & Rundqwist, ACC 1989) chosen by a Riccati
equation left the case-A yaw overshoot at 43-56 % (none: 48 %) because the
controller's slow modes are barely observable from its output.

The whole compensator is returned as one discrete controller for the simulator:
state [x_c; x_aw], x+ = A x + B e + L (u_sat - u), u = C x + D e.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg
from scipy.signal import cont2discrete

from auvctl.errors import DesignError

__all__ = ["SCHEMES", "LIMITS", "ARTIFACT_KEYS", "AntiWindup", "design_anti_windup", "model_recovery"]

#: anti-windup schemes of ``design_mu.anti_windup``
SCHEMES = ("none", "model_recovery")
#: which fin limits define u_sat (``design_mu.anti_windup_limits``)
LIMITS = ("angle", "angle_and_rate")
#: arrays a ``design mu`` artifact holds for the simulator (see :meth:`AntiWindup.to_arrays`)
ARTIFACT_KEYS = ("aw_scheme", "aw_limits", "aw_Ak", "aw_Bk", "aw_Ck", "aw_Dk", "aw_L", "aw_K")
#: regularisation of the copy's state weight (every mode weighted)
STATE_WEIGHT_FLOOR = 1e-6


@dataclass(frozen=True, eq=False)
class AntiWindup:
    """A discrete controller with its anti-windup, ready for the simulator.

    Attributes
    ----------
    scheme : str
        ``'none'`` or ``'model_recovery'``.
    Ak, Bk, Ck, Dk : ndarray
        x+ = Ak x + Bk e + L (u_sat - u), u = Ck x + Dk e on the state [x_c; x_aw].
    L : ndarray (n, n_u)
        Anti-windup gain (zero rows for the controller's own states).
    K_aw : ndarray (n_u, n_aw)
        Stabilising gain of the plant copy (empty for ``'none'``).
    dt : float
        Sample time [s].
    controller_states, copy_states : int
    copy_spectral_radius : float
        max |eig(Ap + Bp K_aw)| (< 1; 0 for ``'none'``).
    weight : float
        LQR attitude weight ``w`` (nan for ``'none'``).
    limits : str
        ``'angle'``: u_sat is the command clipped to the angle limit; ``'angle_and_rate'``:
        also to the rate band around the current fin angle (see
        :func:`auvctl.simulation.runner.anti_windup_band`).
    """

    scheme: str
    Ak: np.ndarray
    Bk: np.ndarray
    Ck: np.ndarray
    Dk: np.ndarray
    L: np.ndarray
    K_aw: np.ndarray
    dt: float
    controller_states: int
    copy_states: int
    copy_spectral_radius: float
    weight: float
    limits: str = "angle"

    def to_arrays(self) -> dict:
        """The artifact arrays :data:`ARTIFACT_KEYS`."""
        return {"aw_scheme": np.array(self.scheme), "aw_limits": np.array(self.limits), "aw_Ak": self.Ak, "aw_Bk": self.Bk, "aw_Ck": self.Ck,
                "aw_Dk": self.Dk, "aw_L": self.L, "aw_K": self.K_aw}

    def summary(self) -> dict:
        return {"scheme": self.scheme, "limits": self.limits, "sample_time_s": self.dt, "controller_states": self.controller_states,
                "copy_states": self.copy_states, "copy_spectral_radius": self.copy_spectral_radius,
                "weight": None if np.isnan(self.weight) else self.weight,
                "reference": ("Zaccarian & Teel 2011, ch. 5 (model recovery anti-windup); Kothare et al. 1994"
                              if self.scheme == "model_recovery" else None)}


def _discrete(sys, dt):
    A, B, C, D = (np.atleast_2d(np.asarray(m, float)) for m in (sys.A, sys.B, sys.C, sys.D))
    if A.size == 0:
        return np.zeros((0, 0)), np.zeros((0, B.shape[1])), np.zeros((D.shape[0], 0)), D
    Ad, Bd, Cd, Dd, _ = cont2discrete((A, B, C, D), dt, method="zoh")
    return Ad, Bd, Cd, Dd


def model_recovery(K, G, dt, weight=1.0, limits="angle") -> AntiWindup:
    """Model recovery anti-windup of controller ``K`` for plant ``G`` at sample time ``dt``.

    Parameters
    ----------
    K : control.StateSpace
        Continuous controller u = K e (e = r - y), ``n_u x n_y``.
    G : control.StateSpace
        Continuous plant the controller was designed for, ``n_y x n_u``, strictly proper.
    dt : float
        Sample time [s]; both are discretised with a zero-order hold.
    weight : float
        Attitude weight ``w`` of the copy's LQR cost (> 0).
    limits : 'angle' or 'angle_and_rate'
        Which fin limits define u_sat in simulation.

    Raises
    ------
    DesignError
        Sizes that do not fit, D of G nonzero, a bad dt or weight, or a copy that
        the LQR gain cannot stabilise.
    """
    if not (isinstance(dt, (int, float, np.floating)) and np.isfinite(dt) and dt > 0):
        raise DesignError(f"anti-windup sample time must be > 0 s, got {dt!r}")
    if not (isinstance(weight, (int, float, np.floating)) and np.isfinite(weight) and weight > 0):
        raise DesignError(f"anti-windup weight must be a finite number > 0, got {weight!r}")
    if limits not in LIMITS:
        raise DesignError(f"anti-windup limits must be one of {', '.join(LIMITS)}, got {limits!r}")
    K, G = control.ss(K), control.ss(G)
    if G.ninputs != K.noutputs or G.noutputs != K.ninputs:
        raise DesignError(f"controller ({K.noutputs}x{K.ninputs}) and plant ({G.noutputs}x{G.ninputs}) "
                          f"do not form a loop")
    if np.any(np.asarray(G.D) != 0):
        raise DesignError("model recovery anti-windup needs a strictly proper plant (D = 0)")
    Ad, Bd, Cd, Dd = _discrete(K, dt)
    Ap, Bp, Cp, _ = _discrete(G, dt)
    n_aw, n_u = Bp.shape
    Q = weight * Cp.T @ Cp + STATE_WEIGHT_FLOOR * np.eye(n_aw)
    R = np.eye(n_u)
    try:
        X = scipy.linalg.solve_discrete_are(Ap, Bp, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(f"anti-windup: no stabilising LQR gain for the plant copy ({exc})") from exc
    K_aw = -np.linalg.solve(R + Bp.T @ X @ Bp, Bp.T @ X @ Ap)
    rho = float(np.max(np.abs(np.linalg.eigvals(Ap + Bp @ K_aw)))) if n_aw else 0.0
    if not rho < 1.0:
        raise DesignError(f"anti-windup: the plant copy is not stabilised (spectral radius {rho:.6g})")
    nk = Ad.shape[0]
    A = np.block([[Ad, Bd @ Cp], [np.zeros((n_aw, nk)), Ap + Bp @ K_aw]])
    B = np.vstack([Bd, np.zeros((n_aw, Bd.shape[1]))])
    C = np.hstack([Cd, Dd @ Cp + K_aw])
    L = np.vstack([np.zeros((nk, n_u)), Bp])
    c = np.ascontiguousarray
    return AntiWindup("model_recovery", c(A), c(B), c(C), c(Dd), c(L), c(K_aw), float(dt), nk, n_aw, rho,
                      float(weight), limits)


def design_anti_windup(scheme, K, G, dt, weight=1.0, limits="angle") -> AntiWindup:
    """The anti-windup ``scheme`` (:data:`SCHEMES`) of ``K`` for ``G``; ``'none'``: the plain controller."""
    if scheme == "model_recovery":
        return model_recovery(K, G, dt, weight, limits)
    if scheme == "none":
        Ad, Bd, Cd, Dd = _discrete(control.ss(K), dt)
        c = np.ascontiguousarray
        return AntiWindup("none", c(Ad), c(Bd), c(Cd), c(Dd), np.zeros((Ad.shape[0], Cd.shape[0])),
                          np.zeros((Cd.shape[0], 0)), float(dt), Ad.shape[0], 0, 0.0, float("nan"), limits)
    raise DesignError(f"anti-windup scheme must be one of {', '.join(SCHEMES)}, got {scheme!r}")
