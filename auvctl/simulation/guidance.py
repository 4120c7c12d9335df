"""Outer loops of a mission: waypoint LOS guidance, depth and speed autopilots, reference limiting.

Sources (facts and formulas, no code): T. I. Fossen, Handbook of Marine Craft Hydrodynamics and
Motion Control, 2nd ed., Wiley 2021 (below "Fossen 2021"):

- Lookahead-based LOS steering for straight-line paths between waypoints (ch. 12, path following
  for straight-line paths):
  path-tangential angle pi_p = atan2(y_k - y_{k-1}, x_k - x_{k-1}), cross-track error
  e = -(x - x_{k-1}) sin pi_p + (y - y_{k-1}) cos pi_p, desired course
  chi_d = pi_p + atan(-e / Delta) with lookahead distance Delta > 0 [m]. auvctl steers the heading with
  it (psi_d = chi_d; in a cross current the vehicle then keeps a cross-track offset
  e = -Delta tan(beta_c), beta_c the crab angle the current needs).
- Integral LOS (Borhaug, Pavlov & Pettersen, "Integral LOS control for path following of
  underactuated marine surface vessels in the presence of constant ocean currents", IEEE CDC 2008;
  Fossen 2021 ch. 12, ILOS), with ``integral_gain`` sigma > 0:
  psi_d = pi_p - atan((e + sigma e_int) / Delta), e_int' = Delta e / (Delta^2 + (e + sigma e_int)^2),
  e_int [m] reset to 0 when a leg becomes active. In a constant current it settles at e = 0 with
  sigma e_int = Delta tan(crab); sigma = 0 is plain LOS. Waypoint switching on a circle of acceptance (ch. 12, waypoints): the next
  waypoint becomes active when the vehicle is within ``acceptance_radius`` of the active one, or
  (a guard against missing the circle) when its along-track distance exceeds the leg's length.
- Depth autopilot by successive loop closure (ch. 15, PID autopilots: pitch as the virtual control
  of the depth loop): theta_d = sat(k_p (z - z_d) + k_i int (z - z_d) dt, +/- theta_max); NED: z grows with
  depth and z' = -u sin(theta) + ..., so a vehicle above its depth (z < z_d) gets a nose-down
  (negative) pitch command. Conditional integration (the integral holds while the command is
  saturated) against windup.
- Speed: surge force X = X_trim(u_d) + k_p (u_d - u) + k_i int (u_d - u) dt, saturated at
  +/- X_max; X_trim(u) is the trim surge force at speed u (feed-forward, from the trims the mission
  computes), the PI corrects the acceleration phases and model error. Conditional integration.
- The attitude references are rate limited (heading: u / ``turn_radius``, u the measured surge speed,
  so the commanded turn radius does not shrink at low speed, where the fins have u^2 less authority;
  pitch: ``max_pitch_rate``), the rate limit of a reference model (Fossen 2021 ch. 12, reference models): the attitude controllers were designed for small, slow reference changes (the study's
  0.1 rad/s ramps), not for the 90 degree heading step of a waypoint switch.

Heading references are continuous (unwrapped): the limiter moves from its last value toward the
nearest equivalent of psi_d (wrap to (-pi, pi] of the difference), so a square mission's heading
reference runs through 2 pi as the vehicle's heading does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["wrap_angle", "LineOfSight", "LosState", "DepthAutopilot", "SpeedController", "rate_limit",
           "speed_profile"]


def wrap_angle(a: float) -> float:
    """``a`` [rad] mapped to (-pi, pi]."""
    w = math.fmod(a + math.pi, 2.0 * math.pi)
    if w <= 0.0:
        w += 2.0 * math.pi
    return w - math.pi


def rate_limit(previous: float, target: float, max_rate: float, dt: float) -> float:
    """``target`` reached from ``previous`` at most ``max_rate`` [1/s] x ``dt`` [s] per sample."""
    step = max_rate * dt
    return previous + min(max(target - previous, -step), step)


def speed_profile(t, start: float, target: float, ramp_start: float, ramp_time: float):
    """Commanded speed [m/s] and its rate [m/s^2] at time ``t`` [s]: ``start`` until ``ramp_start``,
    then linear to ``target`` over ``ramp_time`` (0: a step), then held."""
    if ramp_time <= 0.0:
        return (target if t >= ramp_start else start), 0.0
    a = (t - ramp_start) / ramp_time
    if a <= 0.0:
        return start, 0.0
    if a >= 1.0:
        return target, 0.0
    return start + a * (target - start), (target - start) / ramp_time


@dataclass
class LosState:
    """Guidance state: the active leg (from waypoint ``leg`` - 1, or the start, to waypoint ``leg``) and the
    integral LOS state ``integral`` [m] (0 for plain LOS)."""

    leg: int = 0
    done: bool = False
    integral: float = 0.0


class LineOfSight:
    """Lookahead-based LOS steering through horizontal waypoints (Fossen 2021 ch. 12), with the integral
    action of integral LOS when ``integral_gain`` > 0 (module docstring).

    Parameters
    ----------
    start : (2,) [m] north, east of the first leg's origin (the vehicle's start)
    waypoints : (n, 2) [m] north, east
    lookahead : float [m] Delta
    acceptance_radius : float [m]
    integral_gain : float [-] sigma of integral LOS (0: plain LOS)
    """

    def __init__(self, start, waypoints, lookahead: float, acceptance_radius: float, integral_gain: float = 0.0):
        self.points = np.vstack([np.asarray(start, float)[:2], np.asarray(waypoints, float)[:, :2]])
        self.lookahead = float(lookahead)
        self.radius = float(acceptance_radius)
        self.integral_gain = float(integral_gain)
        self.state = LosState()

    @property
    def n_waypoints(self) -> int:
        return self.points.shape[0] - 1

    def leg_geometry(self, leg: int):
        """(origin (2,), path angle [rad], length [m]) of leg ``leg`` (toward waypoint ``leg``)."""
        p0, p1 = self.points[leg], self.points[leg + 1]
        d = p1 - p0
        return p0, math.atan2(d[1], d[0]), math.hypot(d[0], d[1])

    def errors(self, north: float, east: float, leg: int):
        """(along-track, cross-track) [m] of the position on leg ``leg``."""
        p0, ang, _ = self.leg_geometry(leg)
        dx, dy = north - p0[0], east - p0[1]
        return dx * math.cos(ang) + dy * math.sin(ang), -dx * math.sin(ang) + dy * math.cos(ang)

    def update(self, north: float, east: float, dt: float = 0.0):
        """Advance the waypoint switching; return (psi_d [rad], cross-track error [m], reached: index of a
        waypoint reached at this call or -1). After the last waypoint the last leg is followed on. ``dt`` [s]:
        the time to the next call, over which the integral LOS state advances (forward Euler; 0: it holds)."""
        st = self.state
        reached = -1
        if not st.done:
            target = self.points[st.leg + 1]
            along, _ = self.errors(north, east, st.leg)
            length = self.leg_geometry(st.leg)[2]
            if math.hypot(north - target[0], east - target[1]) <= self.radius or along >= length:
                reached = st.leg
                if st.leg + 1 < self.n_waypoints:
                    st.leg += 1
                    st.integral = 0.0
                else:
                    st.done = True
        _, ang, _ = self.leg_geometry(st.leg)
        _, e = self.errors(north, east, st.leg)
        d = self.lookahead
        shifted = e + self.integral_gain * st.integral
        if self.integral_gain > 0.0:
            st.integral += dt * d * e / (d * d + shifted * shifted)
        return ang - math.atan(shifted / d), e, reached


class DepthAutopilot:
    """theta_d = sat(kp (z - z_d) + ki int (z - z_d), +/- max_pitch) (module docstring).

    kp [rad/m], ki [rad/(m s)], max_pitch [rad]."""

    def __init__(self, kp: float, ki: float, max_pitch: float):
        self.kp, self.ki, self.max_pitch = float(kp), float(ki), float(max_pitch)
        self.integral = 0.0

    def update(self, z: float, z_d: float, dt: float) -> float:
        e = z - z_d
        raw = self.kp * e + self.ki * self.integral
        out = min(max(raw, -self.max_pitch), self.max_pitch)
        if out == raw or (raw > out and e < 0.0) or (raw < out and e > 0.0):
            self.integral += e * dt  # conditional integration: only while it does not deepen the saturation
        return out


class SpeedController:
    """X = X_trim(u_d) + kp (u_d - u) + ki int (u_d - u), saturated at +/- max_force (module docstring).

    kp [N s/m], ki [N/m], max_force [N]; ``feedforward``: (speeds [m/s], trim X [N]) interpolated
    linearly (clamped at the ends)."""

    def __init__(self, kp: float, ki: float, max_force: float, feedforward):
        self.kp, self.ki, self.max_force = float(kp), float(ki), float(max_force)
        self.ff_speed = np.asarray(feedforward[0], float)
        self.ff_force = np.asarray(feedforward[1], float)
        self.integral = 0.0

    def feedforward(self, u_d: float) -> float:
        return float(np.interp(u_d, self.ff_speed, self.ff_force))

    def update(self, u: float, u_d: float, dt: float) -> float:
        e = u_d - u
        raw = self.feedforward(u_d) + self.kp * e + self.ki * self.integral
        out = min(max(raw, -self.max_force), self.max_force)
        if out == raw or (raw > out and e < 0.0) or (raw < out and e > 0.0):
            self.integral += e * dt
        return out
