"""Missions on the full 12-state vehicle: outer loops around the attitude controllers (issue 16).

A mission (:class:`Mission`) is a speed schedule, a depth target (or a depth profile), horizontal
waypoints and a constant earth-fixed current. At every controller sample (sample time ``dt`` of
the controller, zero-order hold):

1. the outer loops of :mod:`auvctl.simulation.guidance` compute the references: heading from
   waypoint LOS guidance, pitch from the depth autopilot (both rate limited), roll 0, and the
   surge force from the speed controller (trim feed-forward + PI);
2. the attitude controller (a :class:`~auvctl.simulation.scheduling.ScheduledController`, one
   design point for a fixed-point design) turns the measured attitude and the references into fin
   commands, clipped to the angle limits;
3. the plant advances one sample: ``n_sub`` RK4 sub-steps of the compiled 12-state model
   (:func:`auvctl.vehicle.compiled.vehicle_rhs`) with the fins following their commands through the
   rate-limited first-order servo of :mod:`auvctl.simulation.closed_loop` (its exact solution
   :func:`~auvctl.simulation.closed_loop.fin_angle`), the earth-fixed current turned into the body
   frame at every sub-step as :mod:`.closed_loop` does.

The sample loop is Python (the outer loops and the blending of several local controllers are
cheap); the plant sample (:func:`plant_sample`) is compiled. :mod:`.closed_loop` is untouched.

The linear plant (``plant='linear'``, for tests of the outer loops): the attitude model
x' = A (x - x_trim) + B (delta - delta_trim) on [phi theta psi u v w p q r] of one trim, with the
position propagated by the exact kinematics eta' = J(eta) nu from those states (Fossen 1994 eq.
2.18); no current, no surge force input (the speed stays near the trim's).

Measurements are the true attitude and surge speed (no noise in a mission). The run stops
(status 'diverged') when an attitude angle phi or theta leaves +/-80 deg, the speed leaves the
commanded speed by more than ``speed_bound``, or a value is not finite.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import SimulationError
from ..vehicle.compiled import njit, vehicle_rhs
from .closed_loop import STATUS, _earth_current_in_body, fin_angle
from .guidance import DepthAutopilot, LineOfSight, SpeedController, rate_limit, speed_profile, wrap_angle

__all__ = ["Mission", "MissionResult", "plant_sample", "simulate_mission", "depth_reference"]


@dataclass(frozen=True)
class Mission:
    """A mission (units: m, s, rad, m/s, N).

    Attributes
    ----------
    duration : float [s]
    waypoints : ((north, east), ...) [m]
    start_position : (north, east, down) [m]; start_heading [rad]
    depth : float [m] target depth (z, positive down) from t = 0, or ``depth_profile``
    depth_profile : ((times [s]), (depths [m])) piecewise linear, held after the last point, or None
    speed_start, speed_target [m/s]; speed_ramp_start [s]; speed_ramp_time [s] (0: a step)
    current : (3,) [m/s] constant current in the earth frame (north, east, down)
    lookahead, acceptance_radius [m]; turn_radius [m]: the heading reference turns at most at u / turn_radius
    los_integral_gain [-]: sigma of integral LOS (0: plain LOS; :mod:`auvctl.simulation.guidance`)
    depth_kp [rad/m], depth_ki [rad/(m s)], max_pitch [rad], max_pitch_rate [rad/s]
    speed_kp [N s/m], speed_ki [N/m], max_surge_force [N]
    speed_bound [m/s] |u - u_d| beyond which the run is diverged
    stop_at_last_waypoint : the run ends (status 'completed') when the last waypoint is reached; else it
        flies on along the last leg until ``duration``
    """

    duration: float
    waypoints: tuple
    depth: float = 0.0
    depth_profile: tuple | None = None
    start_position: tuple = (0.0, 0.0, 0.0)
    start_heading: float = 0.0
    speed_start: float = 3.0
    speed_target: float = 3.0
    speed_ramp_start: float = 0.0
    speed_ramp_time: float = 0.0
    current: tuple = (0.0, 0.0, 0.0)
    lookahead: float = 20.0
    acceptance_radius: float = 20.0
    turn_radius: float = 20.0
    los_integral_gain: float = 0.0
    depth_kp: float = 0.05
    depth_ki: float = 0.0
    max_pitch: float = 0.3
    max_pitch_rate: float = 0.1
    speed_kp: float = 2000.0
    speed_ki: float = 240.0
    max_surge_force: float = 2000.0
    speed_bound: float = 2.0
    stop_at_last_waypoint: bool = True
    name: str = "mission"

    def speed(self, t: float):
        return speed_profile(t, self.speed_start, self.speed_target, self.speed_ramp_start, self.speed_ramp_time)

    @property
    def speeds(self) -> tuple:
        return (min(self.speed_start, self.speed_target), max(self.speed_start, self.speed_target))


def depth_reference(mission: Mission, t: float) -> float:
    """Commanded depth z_d [m] at ``t`` [s]."""
    if mission.depth_profile is None:
        return float(mission.depth)
    times, values = mission.depth_profile
    return float(np.interp(t, times, values))


@dataclass(frozen=True, eq=False)
class MissionResult:
    """Time series of one mission (controller samples), physical units.

    t (N+1,) [s]; x (N+1, 12) state; fins (N+1, nf) actual angles [rad]; commands (N, nf) [rad];
    references (N+1, 3) attitude references [rad]; heading_los (N+1,) the LOS heading before rate
    limiting [rad]; depth_reference (N+1,) [m]; speed_reference (N+1,) [m/s]; surge_force (N,) [N];
    cross_track (N+1,) [m] on the active leg; leg (N+1,) active leg index; weights (N, n_points)
    schedule weights; waypoint_times (n_waypoints,) [s] (NaN: not reached); status; samples.
    Fin limits (max_angle, max_rate, fin_names, fin_limits) as in
    :class:`~auvctl.simulation.runner.SimulationResult` (for :func:`~.metrics.fin_metrics`).
    """

    controller: str
    mission: Mission
    t: np.ndarray
    x: np.ndarray
    fins: np.ndarray
    commands: np.ndarray
    references: np.ndarray
    heading_los: np.ndarray
    depth_reference: np.ndarray
    speed_reference: np.ndarray
    surge_force: np.ndarray
    cross_track: np.ndarray
    leg: np.ndarray
    weights: np.ndarray
    waypoint_times: np.ndarray
    status: str
    samples: int
    max_angle: np.ndarray
    max_rate: np.ndarray
    fin_names: tuple = ()
    fin_limits: bool = True
    plant: str = "nonlinear"

    @property
    def diverged(self) -> bool:
        return self.status != "completed"


@njit
def _linear_rhs(x, fins, A, B, x_trim, fin_trim, out):
    """Linear attitude model on x[3:12] (deviation from x_trim) and exact kinematics for x[0:3]."""
    n = A.shape[0]
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += A[i, j] * (x[3 + j] - x_trim[3 + j])
        for j in range(B.shape[1]):
            acc += B[i, j] * (fins[j] - fin_trim[j])
        out[3 + i] = acc
    cph, sph = math.cos(x[3]), math.sin(x[3])
    cth, sth = math.cos(x[4]), math.sin(x[4])
    cps, sps = math.cos(x[5]), math.sin(x[5])
    u, v, w = x[6], x[7], x[8]
    out[0] = cps * cth * u + (-sps * cph + cps * sth * sph) * v + (sps * sph + cps * cph * sth) * w
    out[1] = sps * cth * u + (cps * cph + sph * sth * sps) * v + (-cps * sph + sth * sps * cph) * w
    out[2] = -sth * u + cth * sph * v + cth * cph * w


@njit
def _rhs(x, fins, tau, v_ned, P, linear, A, B, x_trim, fin_trim, out):
    if linear:
        _linear_rhs(x, fins, A, B, x_trim, fin_trim, out)
        return
    cur = np.empty(3)
    cdot = np.empty(3)
    zero = np.zeros(3)
    _earth_current_in_body(x, v_ned, zero, cur, cdot)
    vehicle_rhs(x, fins, tau, cur, cdot, P, out)


@njit
def plant_sample(x, fins, cmd, tau, v_ned, P, linear, A, B, x_trim, fin_trim, max_rate, act_tau, dt, n_sub):
    """Advance the plant one controller sample in place (x (12,), fins (nf,)); return 0, or 1 when
    the state is not finite or phi, theta leave +/-80 deg (the run diverged).

    RK4 with ``n_sub`` sub-steps; each fin follows ``cmd`` (already clipped to the angle limit) by
    :func:`~auvctl.simulation.closed_loop.fin_angle`; ``v_ned``: the constant earth-frame current.
    """
    nf = fins.shape[0]
    h = dt / n_sub
    k1 = np.empty(12); k2 = np.empty(12); k3 = np.empty(12); k4 = np.empty(12)
    xs = np.empty(12)
    f_mid = np.empty(nf); f_end = np.empty(nf)
    for s in range(n_sub):
        for i in range(nf):
            f_mid[i] = fin_angle(fins[i], cmd[i], 0.5 * h, act_tau, max_rate[i])
            f_end[i] = fin_angle(fins[i], cmd[i], h, act_tau, max_rate[i])
        _rhs(x, fins, tau, v_ned, P, linear, A, B, x_trim, fin_trim, k1)
        for i in range(12):
            xs[i] = x[i] + 0.5 * h * k1[i]
        _rhs(xs, f_mid, tau, v_ned, P, linear, A, B, x_trim, fin_trim, k2)
        for i in range(12):
            xs[i] = x[i] + 0.5 * h * k2[i]
        _rhs(xs, f_mid, tau, v_ned, P, linear, A, B, x_trim, fin_trim, k3)
        for i in range(12):
            xs[i] = x[i] + h * k3[i]
        _rhs(xs, f_end, tau, v_ned, P, linear, A, B, x_trim, fin_trim, k4)
        for i in range(12):
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        for i in range(nf):
            fins[i] = f_end[i]
        for i in range(12):
            if not math.isfinite(x[i]):
                return 1
        if abs(x[3]) > 1.396 or abs(x[4]) > 1.396:
            return 1
    return 0


def simulate_mission(model, controller, mission: Mission, feedforward, *, packed=None, substeps: int = 2,
                     actuator_time_constant: float = 0.05, plant: str = "nonlinear", linear=None,
                     name: str | None = None) -> MissionResult:
    """Fly ``mission`` with ``controller`` (a :class:`~auvctl.simulation.scheduling.ScheduledController`).

    ``feedforward``: (speeds [m/s], trim surge force X [N]) of the speed controller (e.g. from
    :func:`auvctl.linearize.trim` at a few speeds). ``plant='linear'`` needs ``linear=(A, B, x_trim,
    fin_trim)``: the attitude model and its trim (module docstring). The controller is reset first.
    """
    from ..vehicle.compiled import pack
    if plant not in ("nonlinear", "linear"):
        raise SimulationError(f"plant must be 'nonlinear' or 'linear', got {plant!r}")
    n = model.n_fins
    dt = float(controller.dt)
    if not (mission.duration >= dt):
        raise SimulationError(f"mission duration {mission.duration:g} s is shorter than the sample time {dt:g} s")
    if len(mission.waypoints) < 1:
        raise SimulationError("a mission needs at least one waypoint")
    N = int(round(mission.duration / dt))
    P = packed if packed is not None else pack(model)
    if plant == "linear":
        if linear is None:
            raise SimulationError("plant 'linear' needs linear=(A, B, x_trim, fin_trim)")
        A, B, xl, fl = (np.ascontiguousarray(m, float) for m in linear)
        is_linear = True
    else:
        A, B, xl, fl = np.zeros((9, 9)), np.zeros((9, n)), np.zeros(12), np.zeros(n)
        is_linear = False
    max_angle = np.ascontiguousarray(model.fins.max_angle, float)
    max_rate = np.ascontiguousarray(model.fins.max_rate, float)
    v_ned = np.ascontiguousarray(mission.current, float) if not is_linear else np.zeros(3)
    los = LineOfSight(mission.start_position[:2], mission.waypoints, mission.lookahead, mission.acceptance_radius,
                      mission.los_integral_gain)
    depth = DepthAutopilot(mission.depth_kp, mission.depth_ki, mission.max_pitch)
    u0 = mission.speed(0.0)[0]
    speed = SpeedController(mission.speed_kp, mission.speed_ki, mission.max_surge_force, feedforward)
    controller.reset()
    x = np.zeros(12)
    x[0:3] = mission.start_position
    x[5] = mission.start_heading
    x[6] = u0 if not is_linear else xl[6]
    fins = np.ascontiguousarray(controller.trim(x[6])[0], float)
    X = np.zeros((N + 1, 12)); FIN = np.zeros((N + 1, n)); CMD = np.zeros((N, n))
    REF = np.zeros((N + 1, 3)); LOS = np.zeros(N + 1); ZD = np.zeros(N + 1); UD = np.zeros(N + 1)
    XF = np.zeros(N); ECT = np.zeros(N + 1); LEG = np.zeros(N + 1, dtype=np.int64)
    W = np.zeros((N, len(controller.points)))
    wp_times = np.full(los.n_waypoints, np.nan)
    ref = np.array([0.0, x[4], x[5]])
    X[0], FIN[0] = x, fins
    status, done = 0, N
    for k in range(N):
        t = k * dt
        psi_d, e, reached = los.update(x[0], x[1], dt)
        if reached >= 0 and math.isnan(wp_times[reached]):
            wp_times[reached] = t
            if mission.stop_at_last_waypoint and reached == los.n_waypoints - 1:
                done = k
                break
        z_d = depth_reference(mission, t)
        theta_d = depth.update(x[2], z_d, dt)
        prev = ref.copy()
        ref[2] = rate_limit(ref[2], ref[2] + wrap_angle(psi_d - ref[2]), max(x[6], 0.0) / mission.turn_radius, dt)
        ref[1] = rate_limit(ref[1], theta_d, mission.max_pitch_rate, dt)
        ref[0] = 0.0
        u_d, _ = mission.speed(t)
        REF[k], LOS[k], ZD[k], UD[k], ECT[k], LEG[k] = ref, psi_d, z_d, u_d, e, los.state.leg
        force = speed.update(x[6], u_d, dt)
        tau = np.array(controller.trim(x[6])[1], float)
        tau[0] = force
        XF[k] = force
        cmd = controller.step(x[3:6], ref, x[6], fins, (ref - prev) / dt)
        W[k] = controller.last_weights
        CMD[k] = cmd
        try:
            bad = plant_sample(x, fins, np.ascontiguousarray(cmd), tau, v_ned, P, is_linear, A, B, xl, fl, max_rate,
                               float(actuator_time_constant), dt, int(substeps))
        except (ValueError, ZeroDivisionError):  # the compiled model near pitch +/-90 deg
            bad = 1
        if not bad and not is_linear and abs(x[6] - u_d) > mission.speed_bound:
            bad = 1
        X[k + 1], FIN[k + 1] = x, fins
        if bad:
            status, done = 1, k + 1
            break
    # the last sample's references and path errors (for plots and metrics)
    t_end = done * dt
    if los.state.done:
        _, e = los.errors(x[0], x[1], los.state.leg)
        psi_d = LOS[done - 1] if done else x[5]
    else:
        psi_d, e, reached = los.update(x[0], x[1])
        if reached >= 0 and math.isnan(wp_times[reached]):
            wp_times[reached] = t_end
    REF[done], LOS[done], ZD[done], UD[done], ECT[done], LEG[done] = (
        ref, psi_d, depth_reference(mission, t_end), mission.speed(t_end)[0], e, los.state.leg)
    s = slice(0, done + 1)
    return MissionResult(name or controller.name, mission, np.arange(done + 1) * dt, X[s], FIN[s], CMD[:done],
                         REF[s], LOS[s], ZD[s], UD[s], XF[:done], ECT[s], LEG[s], W[:done], wp_times,
                         STATUS[status], done, model.fins.max_angle.copy(), model.fins.max_rate.copy(),
                         tuple(model.fins.names), True, plant)
