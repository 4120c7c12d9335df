"""Metrics of a mission run: the one definition of each (units in the key names).

- Cross-track error e [m]: signed distance from the active leg (:class:`~.guidance.LineOfSight`);
  ``cross_track_rms_m`` and ``cross_track_max_m`` over the whole run (the turns included), and
  ``cross_track_max_on_legs_m`` over the samples at least ``turn_window`` seconds after the last
  waypoint switch (the straight parts of the legs; NaN if there are none).
- Depth error z - z_d [m]: ``depth_capture_time_s`` is the first time |z - z_d| <= ``depth_band``
  (NaN if never); ``depth_error_rms_m`` and ``depth_error_max_m`` from then on (the dive itself is
  the autopilot's transient, not an error).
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

from .metrics import fin_metrics

__all__ = ["mission_metrics", "HEADLINE_KEYS"]

#: the metrics of the report's table and of the mission chapter's headline, in order
HEADLINE_KEYS = ("cross_track_rms_m", "cross_track_max_m", "cross_track_max_on_legs_m", "depth_capture_time_s",
                 "depth_error_rms_m", "depth_error_max_m", "heading_error_rms_rad", "heading_error_max_rad",
                 "speed_error_rms_m_s")


def _rms(a) -> float:
    a = np.asarray(a, float)
    return float(np.sqrt(np.mean(a ** 2))) if a.size else math.nan


def _max(a) -> float:
    a = np.asarray(a, float)
    return float(np.max(np.abs(a))) if a.size else math.nan


def mission_metrics(result, depth_band: float = 0.5, turn_window: float = 15.0) -> dict:
    """Metrics of a :class:`~auvctl.simulation.mission.MissionResult` (module docstring); plain floats."""
    t = result.t
    m = result.mission
    e = result.cross_track
    switches = result.waypoint_times[np.isfinite(result.waypoint_times)]
    since = np.full(t.size, np.inf)
    for ts in switches:
        since = np.where(t >= ts, np.minimum(since, t - ts), since)
    on_legs = since >= turn_window
    ez = result.x[:, 2] - result.depth_reference
    inside = np.flatnonzero(np.abs(ez) <= depth_band)
    capture = float(t[inside[0]]) if inside.size else math.nan
    after = t >= capture if inside.size else np.zeros(t.size, bool)
    att_err = result.x[:, 3:6] - result.references
    eu = result.x[:, 6] - result.speed_reference
    ramp_end = m.speed_ramp_start + m.speed_ramp_time
    times = [None if not math.isfinite(v) else float(v) for v in result.waypoint_times]
    return {
        "status": result.status,
        "simulated_time_s": float(t[-1]),
        "plant": result.plant,
        "cross_track_rms_m": _rms(e),
        "cross_track_max_m": _max(e),
        "cross_track_max_on_legs_m": _max(e[on_legs]),
        "depth_capture_time_s": capture,
        "depth_error_rms_m": _rms(ez[after]),
        "depth_error_max_m": _max(ez[after]),
        "heading_error_rms_rad": _rms(att_err[:, 2]),
        "heading_error_max_rad": _max(att_err[:, 2]),
        "pitch_error_rms_rad": _rms(att_err[:, 1]),
        "pitch_error_max_rad": _max(att_err[:, 1]),
        "roll_max_rad": _max(result.x[:, 3]),
        "speed_error_rms_m_s": _rms(eu),
        "speed_error_max_after_ramp_m_s": _max(eu[t >= ramp_end]),
        "surge_force_max_n": _max(result.surge_force),
        "waypoint_times_s": times,
        "waypoints_reached": int(sum(v is not None for v in times)),
        "depth_band_m": float(depth_band),
        "turn_window_s": float(turn_window),
        "fins": fin_metrics(result),
    }
