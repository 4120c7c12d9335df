"""Report chapter "Mission", from the ``mission`` artifact (nothing is computed here).

Every number comes from ``mission.yaml`` and the time series from ``mission.npz`` (through its record,
:class:`auvctl.mission_records.MissionRecord`), written by the
``mission`` stage (:mod:`auvctl.stages.mission`; metrics defined in
:mod:`auvctl.simulation.mission_metrics`). This module orders the runs (each controller
fixed-point, then scheduled), formats the metrics table and draws the plan view and the depth,
speed and cross-track profiles (:mod:`auvctl.report.mission_figure`).
"""

from __future__ import annotations

import math

from .. import contract
from ..artifacts import fval
from ..records import read_record
from ..simulation.mission_metrics_record import MissionRunMetrics, MissionSummary, ScheduleEffect
from .analysis_section import controller_label
from .mission_figure import mission_profiles, plan_view
from .section import RunData, Section

__all__ = ["SECTION", "mission_context", "run_label"]

SECTION_TITLE = "Mission"


def _num(v, spec=".3g") -> str:
    x = fval(v)
    return "n/a" if not math.isfinite(x) else format(x + 0.0, spec)


def run_label(label: str, m: MissionRunMetrics) -> str:
    """``SMC, fixed-point (study, 3 m/s)`` or ``mu, scheduled (4 points, 1.5 .. 3 m/s)``."""
    pts = m.design_points or ()
    name = controller_label(m.controller or label)
    if m.scheduled:
        sp = [p.speed_m_s for p in pts]
        return f"{name}, scheduled ({len(pts)} points, {min(sp):g} .. {max(sp):g} m/s)"
    speed = f", {pts[0].speed_m_s:g} m/s" if pts else ""
    return f"{name}, fixed-point (the study's design{speed})"


def _row(label: str, m: MissionRunMetrics, n_wp: int) -> dict:
    f = m.fins
    times = ["not reached" if v is None else _num(v, ".1f") for v in m.waypoint_times_s]
    return {"label": run_label(label, m), "status": m.status,
            "xt_rms": _num(m.cross_track_rms_m), "xt_max": _num(m.cross_track_max_m),
            "dev_rms": _num(m.path_deviation_rms_m),
            "xt_legs": _num(m.cross_track_max_on_legs_m), "dev_max": _num(m.path_deviation_max_m),
            "capture": _num(m.depth_capture_time_s, ".1f"), "z_rms": _num(m.depth_error_rms_m),
            "z_max": _num(m.depth_error_max_m), "psi_rms": _num(m.heading_error_rms_rad),
            "psi_max": _num(m.heading_error_max_rad), "u_rms": _num(m.speed_error_rms_m_s),
            "angle": _num(100 * f.angle_limit_fraction, ".2g"),
            "rate": _num(100 * f.rate_limit_fraction, ".2g"), "fin_rms": _num(f.rms_deg),
            "times": times + ["n/a"] * (n_wp - len(times)), "wall": _num(m.wall_time_s, ".3g")}


#: rows of the table "what the schedule changes": (field of ScheduleEffect, label, format, scale)
EFFECT_ROWS = (("path_deviation_rms_m", "path deviation RMS [m]", ".3g", 1.0),
               ("path_deviation_max_m", "path deviation max [m]", ".3g", 1.0),
               ("depth_capture_time_s", "depth reached at [s]", ".3g", 1.0),
               ("heading_error_rms_rad", "heading error RMS [rad]", ".3g", 1.0),
               ("heading_error_max_rad", "heading error max [rad]", ".3g", 1.0),
               ("pitch_error_max_rad", "pitch error max [rad]", ".3g", 1.0),
               ("speed_error_rms_m_s", "speed error RMS [m/s]", ".3g", 1.0),
               ("angle_limit_fraction", "a fin at its angle limit [% of time]", ".2g", 100.0),
               ("rate_limit_fraction", "a fin at its rate limit [% of time]", ".2g", 100.0))


def _effect(eff: ScheduleEffect) -> list[dict]:
    """The rows of one controller's schedule effect (numbers from mission.yaml, scaled to the row's unit)."""
    out = []
    for key, label, spec, scale in EFFECT_ROWS:
        e = eff.metric(key)
        ch = e.change
        out.append({"label": label, "fixed": _num(scale * e.fixed, spec),
                    "scheduled": _num(scale * e.scheduled, spec),
                    "change": "n/a" if not math.isfinite(ch) else format(scale * ch + 0.0, "+" + spec)})
    return out


def mission_context(run: RunData) -> dict:
    art = run[contract.MISSION.manifest]
    # the summary and the time series through the artifact's typed records
    s, z = MissionSummary.from_dict(art.summary, str(art.path)), read_record(art)
    ms = s.mission
    n_wp = len(ms["waypoints_m"])
    labels = list(s.runs)
    rows = [_row(k, s.runs[k], n_wp) for k in labels]
    plan, profiles = [], []
    for k in labels:
        r = z.run(k)
        x = r.x
        name = run_label(k, s.runs[k])
        plan.append({"label": name, "north": x[:, 0], "east": x[:, 1]})
        profiles.append({"label": name, "t": r.t, "depth": x[:, 2], "speed": x[:, 6], "cross_track": r.cross_track})
    svg_plan = svg_profiles = None
    if labels:
        first = z.run(labels[0])
        svg_plan = plan_view(z.waypoints, z.start, plan)
        svg_profiles = mission_profiles(profiles, first.t, first.depth_reference, first.speed_reference)
    sp = ms["speed_m_s"]
    first_run = next(iter(s.runs.values()), None)
    line = {"text": _first_screen_text(s), "href": "#mission", "chapter": SECTION_TITLE}
    effects = [{"controller": controller_label(c), "rows": _effect(e)} for c, e in s.schedule_effect.items()]
    schedule = None if s.schedule_manifest is None else {
        "manifest": s.schedule_manifest, "points": [{"name": p.name, "speed_m_s": p.speed_m_s}
                                                    for p in s.schedule_points or ()]}
    return {"rows": rows, "effects": effects, "n_waypoints": n_wp, "mission": ms, "speed": sp, "notes": s.notes,
            "feedforward": {"speeds_m_s": list(s.feedforward_speeds_m_s),
                            "surge_force_n": list(s.feedforward_surge_force_n)},
            "plan": svg_plan, "profiles": svg_profiles, "schedule": schedule, "first_screen_lines": [line],
            "turn_window": None if first_run is None else first_run.turn_window_s,
            "depth_band": None if first_run is None else first_run.depth_band_m,
            "key_numbers": [("mission runs", ", ".join(labels) or "none")]}


def _first_screen_text(s: MissionSummary) -> str:
    """One sentence: each run's path deviation RMS, heading error RMS and time with a fin at its rate limit."""
    parts = []
    for k, m in s.runs.items():
        status = "" if m.status == "completed" else f" ({m.status})"
        parts.append(f"{run_label(k, m)}: {_num(m.path_deviation_rms_m)} m, {_num(m.heading_error_rms_rad, '.2g')}"
                     f" rad, {_num(100 * m.fins.rate_limit_fraction, '.2g')} %{status}")
    if not parts:
        return "The mission was flown by no controller."
    return ("Mission (speed change, dive, waypoints, current): path deviation RMS, heading error RMS and time with a "
            "fin at its rate limit: " + "; ".join(parts) + ".")


SECTION = Section(key="mission", title=SECTION_TITLE, stage="mission", requires=(contract.MISSION.requires,),
                  template="section_mission.j2", context=mission_context, spec_section="mission")
