"""Metrics of a mission run: the one definition of each (units in the key names).

- Cross-track error e [m]: signed distance from the active leg (:class:`~.guidance.LineOfSight`);
  ``cross_track_rms_m`` and ``cross_track_max_m`` over the whole run (the turns included), and
  ``cross_track_max_on_legs_m`` over the samples at least ``turn_window`` seconds after the last
  waypoint switch (the straight parts of the legs; NaN if there are none).
- Path deviation [m]: the distance from the vehicle to the path, the polyline start -> waypoints
  (:func:`path_distance`): unlike the cross-track error it does not jump at a waypoint switch, so its
  max measures how far a turn cuts or overshoots the corner. ``path_deviation_rms_m``,
  ``path_deviation_max_m``.
- Depth error z - z_d [m]: ``depth_capture_time_s`` is the first time the depth reaches its reference:
  the error changes sign (z crosses z_d) or comes within ``depth_band`` of 0 (NaN if never);
  ``depth_error_rms_m`` and ``depth_error_max_m`` from then on (the dive itself is the autopilot's
  transient, not an error; an overshoot beyond the target counts).
- Heading and pitch error [rad]: the attitude loop's tracking error psi - psi_ref, theta - theta_ref
  against the rate-limited references the outer loops gave it (RMS and max over the run).
- Speed error u - u_d [m/s]: RMS over the run, max after the speed ramp has ended.
- Fin usage: :func:`auvctl.simulation.metrics.fin_metrics` (angle and rate-limit occupancy within
  1 % of the limit, peak and RMS angle and rate, reversals), unchanged.
- ``waypoint_times_s``: time each waypoint was reached (acceptance circle or along-track switch),
  None if not; ``waypoints_reached``.
"""

from __future__ import annotations

import math

import numpy as np

from .metrics import fin_metrics_record
from .mission_metrics_record import EffectPair, MissionRunMetrics, ScheduleEffect

__all__ = ["mission_metrics", "mission_metrics_record", "path_distance", "schedule_effect", "HEADLINE_KEYS",
           "EFFECT_KEYS"]

#: the metrics of the report's table and of the mission chapter's headline, in order
HEADLINE_KEYS = ("cross_track_rms_m", "cross_track_max_on_legs_m", "path_deviation_max_m", "depth_capture_time_s",
                 "depth_error_rms_m", "depth_error_max_m", "heading_error_rms_rad", "heading_error_max_rad",
                 "speed_error_rms_m_s")


def _rms(a) -> float:
    a = np.asarray(a, float)
    return float(np.sqrt(np.mean(a ** 2))) if a.size else math.nan


def _max(a) -> float:
    a = np.asarray(a, float)
    return float(np.max(np.abs(a))) if a.size else math.nan


#: the metrics :func:`schedule_effect` compares (scheduled minus fixed-point)
EFFECT_KEYS = ("path_deviation_rms_m", "path_deviation_max_m", "depth_capture_time_s", "heading_error_rms_rad",
               "heading_error_max_rad", "pitch_error_max_rad", "speed_error_rms_m_s")


def schedule_effect(fixed: MissionRunMetrics, scheduled: MissionRunMetrics) -> ScheduleEffect:
    """What the schedule changes: for each of :data:`EFFECT_KEYS` and the fin-limit occupancies
    (``angle_limit_fraction``, ``rate_limit_fraction`` of the fins), the fixed-point and scheduled values
    and change = scheduled - fixed (NaN when either is), and the two runs' status."""
    def pair(a, b):
        a, b = float(a), float(b)
        return EffectPair(fixed=a, scheduled=b, change=b - a if math.isfinite(a) and math.isfinite(b) else math.nan)
    out = {k: pair(getattr(fixed, k), getattr(scheduled, k)) for k in EFFECT_KEYS}
    for k in ("angle_limit_fraction", "rate_limit_fraction"):
        out[k] = pair(getattr(fixed.fins, k), getattr(scheduled.fins, k))
    return ScheduleEffect(**out, status_fixed=fixed.status, status_scheduled=scheduled.status)


def path_distance(points, north, east) -> np.ndarray:
    """Distance [m] of each position (north, east) to the polyline through ``points`` ((n, 2) north, east)."""
    P = np.asarray(points, float).reshape(-1, 2)
    q = np.column_stack([np.asarray(north, float), np.asarray(east, float)])
    best = np.linalg.norm(q - P[0], axis=1)
    for a, b in zip(P[:-1], P[1:]):
        d = b - a
        s = np.clip(((q - a) @ d) / max(float(d @ d), 1e-300), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(q - (a + s[:, None] * d), axis=1))
    return best


def mission_metrics(result, depth_band: float = 0.1, turn_window: float = 15.0) -> dict:
    """Metrics of a :class:`~auvctl.simulation.mission.MissionResult` (module docstring); plain floats:
    :meth:`MissionRunMetrics.to_dict` of :func:`mission_metrics_record`."""
    return mission_metrics_record(result, depth_band, turn_window).to_dict()


def mission_metrics_record(result, depth_band: float = 0.1, turn_window: float = 15.0) -> MissionRunMetrics:
    """Metrics of a :class:`~auvctl.simulation.mission.MissionResult` (module docstring) as a
    :class:`~auvctl.simulation.mission_metrics_record.MissionRunMetrics`."""
    t = result.t
    m = result.mission
    e = result.cross_track
    switches = result.waypoint_times[np.isfinite(result.waypoint_times)]
    since = np.full(t.size, np.inf)
    for ts in switches:
        since = np.where(t >= ts, np.minimum(since, t - ts), since)
    on_legs = since >= turn_window
    ez = result.x[:, 2] - result.depth_reference
    inside = np.flatnonzero((np.abs(ez) <= depth_band) | (np.sign(ez) != np.sign(ez[0])))
    capture = float(t[inside[0]]) if inside.size else math.nan
    after = t >= capture if inside.size else np.zeros(t.size, bool)
    att_err = result.x[:, 3:6] - result.references
    eu = result.x[:, 6] - result.speed_reference
    dev = path_distance(np.vstack([np.asarray(m.start_position, float)[:2], np.asarray(m.waypoints, float)]),
                        result.x[:, 0], result.x[:, 1])
    ramp_end = m.speed_ramp_start + m.speed_ramp_time
    times = [None if not math.isfinite(v) else float(v) for v in result.waypoint_times]
    return MissionRunMetrics(
        status=result.status,
        simulated_time_s=float(t[-1]),
        plant=result.plant,
        cross_track_rms_m=_rms(e),
        cross_track_max_m=_max(e),
        cross_track_max_on_legs_m=_max(e[on_legs]),
        path_deviation_rms_m=_rms(dev),
        path_deviation_max_m=_max(dev),
        depth_capture_time_s=capture,
        depth_error_rms_m=_rms(ez[after]),
        depth_error_max_m=_max(ez[after]),
        heading_error_rms_rad=_rms(att_err[:, 2]),
        heading_error_max_rad=_max(att_err[:, 2]),
        pitch_error_rms_rad=_rms(att_err[:, 1]),
        pitch_error_max_rad=_max(att_err[:, 1]),
        roll_max_rad=_max(result.x[:, 3]),
        speed_error_rms_m_s=_rms(eu),
        speed_error_max_after_ramp_m_s=_max(eu[t >= ramp_end]),
        surge_force_max_n=_max(result.surge_force),
        waypoint_times_s=tuple(times),
        waypoints_reached=int(sum(v is not None for v in times)),
        depth_band_m=float(depth_band),
        turn_window_s=float(turn_window),
        fins=fin_metrics_record(result),
    )
