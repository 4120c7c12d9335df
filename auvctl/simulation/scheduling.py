"""Controllers scheduled over speed, built from local designs (issue 16, part 2).

The rule (output blending of local loops that all see the applied input):

- Every local controller (one per design point: an :class:`~auvctl.simulation.controllers.SmcController`
  or :class:`~auvctl.simulation.controllers.LtiController`, each in deviation coordinates of its own trim
  ``x_trim``, ``fin_trim``) runs at every sample, in parallel, on the same measured attitude:
  y_i = attitude - attitude_trim_i, r_i = reference - attitude_trim_i.
- Their absolute fin commands are blended with piecewise-linear ("hat") weights in the measured surge
  speed u: delta_c = sum_i w_i(u) (fin_trim_i + u_i), w_i(u_i) = 1 at design point i, linear between
  neighbouring design speeds, sum_i w_i = 1, clamped outside the range (the nearest end point has
  weight 1). The blended command is clipped to the fins' angle limits (as :mod:`.closed_loop` does).
- Each local controller's state is then advanced with the *applied* command (the blended, clipped
  one), as if it had issued it: an SMC's Kalman estimator predicts with Bd (delta_c - fin_trim_i),
  its integrators hold when a fin is at its angle limit; an LTI controller with anti-windup gain L
  gets L (u_sat - u_i) with u_sat the command the fins can follow and u_i its own output (the
  conditioning of :mod:`auvctl.design.anti_windup`). So every local estimator and anti-windup sees
  the true plant input: an inactive local loop does not drift away from the plant it would control,
  and switching weight onto it produces no bump from a stale state. Blending the outputs of local
  controllers is one of the interpolation forms surveyed by Rugh & Shamma, "Research on gain
  scheduling", Automatica 36 (2000); feeding every local controller the applied input is the
  conditioning idea of anti-windup (Hanus, Kinnaert & Henrotte, Automatica 23, 1987) applied to the
  blend. For an SMC it keeps each design's own surface and gains (nothing of the sliding surface is
  interpolated, which would not keep its reduced dynamics).
- At a design point (u equal to a design speed) the weights are exactly 1 and 0, so the scheduled
  controller issues exactly the commands of the local controller alone (tested against the compiled
  closed loop of :mod:`.closed_loop`, a second implementation of the same laws).

A fixed-point controller is the same object with one design point (weight 1 at every speed).

An LTI controller without anti-windup (``L`` None) runs open loop on its error when inactive, as
output blending does; its state is bounded while the error is, since the designs are stable.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import SimulationError
from .controllers import LtiController, SmcController

__all__ = ["LocalDesign", "ScheduledController", "schedule_weights"]


@dataclass(frozen=True, eq=False)
class LocalDesign:
    """One design point of a schedule.

    Attributes
    ----------
    name : str  point name (``u1p5``)
    speed : float  [m/s] design surge speed (the trim's u)
    x_trim : (12,) trim state [m, rad, m/s, rad/s]
    fin_trim : (n_fins,) trim fin angles [rad]
    tau_trim : (6,) trim generalised forces [N, N m]
    controller : SmcController or LtiController (deviation coordinates of this trim)
    """

    name: str
    speed: float
    x_trim: np.ndarray
    fin_trim: np.ndarray
    tau_trim: np.ndarray
    controller: object


def schedule_weights(speeds, speed: float) -> np.ndarray:
    """Piecewise-linear interpolation weights of ``speed`` over the sorted design ``speeds``.

    w_i >= 0, sum w_i = 1; w_i = 1 exactly at speeds[i]; between speeds[k] and speeds[k+1]
    only those two are nonzero, linear in ``speed``; clamped outside [speeds[0], speeds[-1]].

    Examples
    --------
    >>> schedule_weights([1.5, 3.0], 2.0).round(4).tolist()
    [0.6667, 0.3333]
    """
    s = np.asarray(speeds, float)
    w = np.zeros(s.size)
    if s.size == 1 or speed <= s[0]:
        w[0] = 1.0
        return w
    if speed >= s[-1]:
        w[-1] = 1.0
        return w
    k = int(np.searchsorted(s, speed, side="right")) - 1
    if speed == s[k]:
        w[k] = 1.0
        return w
    a = (s[k + 1] - speed) / (s[k + 1] - s[k])
    w[k], w[k + 1] = a, 1.0 - a
    return w


class _LocalLoop:
    """The run-time state of one local controller (the laws of :mod:`.closed_loop`, per sample)."""

    def __init__(self, design: LocalDesign, max_angle, aw_band):
        self.design = design
        c = design.controller
        self.c = c
        self.fin_trim = np.asarray(design.fin_trim, float)
        self.att_trim = np.asarray(design.x_trim, float)[3:6]
        self.max_angle = max_angle
        self.aw_band = aw_band
        self.smc = isinstance(c, SmcController)
        self.nf = self.fin_trim.size
        self.reset()

    def reset(self):
        self.xc = np.zeros(self.c.n_states)

    def output(self, attitude, reference, ref_rates):
        """Absolute fin command of this local controller (before blending and clipping)."""
        y = attitude - self.att_trim
        r = reference - self.att_trim
        c = self.c
        if self.smc:
            nx = c.Ad.shape[0]
            ni = c.n_integrators
            xf = self.xc[:nx] + c.M @ (y - c.C @ self.xc[:nx])
            x_ref = np.zeros(nx)
            x_ref[:3] = r
            if ref_rates is not None:
                x_ref[6:9] = ref_rates
            e = np.concatenate([self.xc[nx:nx + ni], xf - x_ref])
            yv = c.G @ e
            nf = self.nf
            nm = math.sqrt(float(yv[2 * nf:] @ yv[2 * nf:]))
            self._kappa = 1.0 if nm <= c.delta else c.delta / nm
            den = nm + c.delta
            u = yv[:nf] + (c.rho / den * yv[nf:2 * nf] if den > 0.0 else 0.0)
            if c.F_ff.shape[0] == nf:
                u = u + c.F_ff @ x_ref
            self._xf, self._y, self._r = xf, y, r
        else:
            e3 = r - y
            u = c.Ck @ self.xc + c.Dk @ e3
            self._e3 = e3
        self._u = u + self.fin_trim
        return self._u

    def update(self, applied, fins):
        """Advance the state with the applied (blended, clipped) absolute command."""
        c = self.c
        if self.smc:
            nx = c.Ad.shape[0]
            ni = c.n_integrators
            xp = c.Ad @ self._xf + c.Bd @ (applied - self.fin_trim)
            xi = self.xc[nx:nx + ni].copy()
            if ni and not np.any(np.abs(applied) >= self.max_angle):
                xi += self._kappa * c.dt * (self._r[:ni] - self._y[:ni])
            self.xc = np.concatenate([xp, xi])
            return
        xn = c.Ak @ self.xc + c.Bk @ self._e3
        L = c.Lk
        if L.shape[1] == self.nf:
            sat = np.clip(applied, fins - self.aw_band, fins + self.aw_band)
            dsat = sat - self._u
            if np.any(dsat != 0.0):
                xn = xn + L @ dsat
        self.xc = xn


class ScheduledController:
    """A controller scheduled over the surge speed from local designs (rule: module docstring).

    Parameters
    ----------
    points : sequence of LocalDesign, at distinct speeds (sorted here)
    max_angle : (n_fins,) [rad] fin angle limits (the command is clipped to them)
    max_rate : (n_fins,) [rad/s] fin rate limits (anti-windup band of LTI controllers that use it)
    actuator_time_constant : float [s] fin servo time constant (anti-windup band)
    reference_rates : bool  put the attitude reference rates into p, q, r of an SMC's reference state
    name : str
    """

    def __init__(self, points, max_angle, max_rate, actuator_time_constant: float,
                 reference_rates: bool = False, name: str = "scheduled"):
        from .runner import anti_windup_band
        pts = sorted(points, key=lambda p: p.speed)
        if not pts:
            raise SimulationError("a scheduled controller needs at least one design point, got none")
        speeds = [float(p.speed) for p in pts]
        if any(b <= a for a, b in zip(speeds, speeds[1:])):
            raise SimulationError(f"design points need distinct speeds, got {speeds} m/s")
        dts = {float(p.controller.dt) for p in pts}
        if len(dts) != 1:
            raise SimulationError(f"the local controllers of a schedule need one sample time, got "
                                  f"{sorted(dts)} s")
        kinds = {type(p.controller).__name__ for p in pts}
        if len(kinds) != 1:
            raise SimulationError(f"a schedule blends controllers of one kind, got {sorted(kinds)}")
        self.points = tuple(pts)
        self.speeds = np.array(speeds)
        self.dt = dts.pop()
        self.name = name
        self.reference_rates = bool(reference_rates)
        self.max_angle = np.asarray(max_angle, float)
        loops = []
        for p in pts:
            c = p.controller
            rate = max_rate if isinstance(c, LtiController) and c.aw_rate_limit else np.full(len(max_angle), np.inf)
            loops.append(_LocalLoop(p, self.max_angle, anti_windup_band(rate, actuator_time_constant, self.dt)))
        self.loops = loops

    def reset(self):
        for lp in self.loops:
            lp.reset()

    def weights(self, speed: float) -> np.ndarray:
        """The blending weights at ``speed`` [m/s] (:func:`schedule_weights`)."""
        return schedule_weights(self.speeds, speed)

    def trim(self, speed: float):
        """(fin trim [rad], tau trim [N, N m]) blended at ``speed`` with the same weights."""
        w = self.weights(speed)
        fins = sum(wi * np.asarray(p.fin_trim, float) for wi, p in zip(w, self.points))
        tau = sum(wi * np.asarray(p.tau_trim, float) for wi, p in zip(w, self.points))
        return fins, tau

    def step(self, attitude, reference, speed: float, fins, reference_rates=None):
        """One controller sample: the applied fin command [rad] (absolute, clipped to the angle limits).

        ``attitude``: measured (phi, theta, psi) [rad]; ``reference``: commanded attitude [rad]
        (absolute); ``speed``: measured surge speed [m/s] (schedules the weights); ``fins``: the
        fins' current angles [rad] (anti-windup band); ``reference_rates``: (p, q, r) of the
        reference [rad/s] for an SMC with ``reference_rates`` (ignored otherwise).
        """
        w = self.weights(speed)
        rr = np.asarray(reference_rates, float) if (self.reference_rates and reference_rates is not None) else None
        att, ref = np.asarray(attitude, float), np.asarray(reference, float)
        cmd = np.zeros(self.max_angle.size)
        for wi, lp in zip(w, self.loops):
            u = lp.output(att, ref, rr)
            if wi != 0.0:
                cmd = cmd + wi * u
        cmd = np.clip(cmd, -self.max_angle, self.max_angle)
        f = np.asarray(fins, float)
        for lp in self.loops:
            lp.update(cmd, f)
        self.last_weights = w
        return cmd
