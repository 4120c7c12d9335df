"""Typed records of the ``mission`` summary (``mission.yaml``, :mod:`auvctl.stages.mission`).

``summary.runs.<label>`` is a :class:`MissionRunMetrics` (the metrics of
:func:`auvctl.simulation.mission_metrics.mission_metrics`, definitions and units there, plus what the stage
adds: wall time, controller, design points, sample time, storage step) and
``summary.schedule_effect.<controller>`` a :class:`ScheduleEffect` (scheduled minus fixed-point,
:func:`auvctl.simulation.mission_metrics.schedule_effect`); the whole summary is a :class:`MissionSummary`.
Each is written with ``to_dict`` (keys = field names, in field order: the bytes of ``mission.yaml`` are
those the stage wrote before the records) and read back with ``from_dict``, which names a missing key.
Non-finite numbers are stored as strings (``"nan"``, :func:`auvctl.artifacts.to_plain`) and read back as
floats. Imports nothing of auvctl but the errors and :mod:`auvctl.simulation.metrics_record`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from ..summary_base import _get as _get_key, _nan_num
from .metrics_record import FinMetrics

__all__ = ["DesignPoint", "MissionRunMetrics", "EffectPair", "ScheduleEffect", "MissionSummary"]


def _num(v) -> float:
    return _nan_num(v)


def _get(d, key: str, where: str):
    return _get_key(d, key, where, "mission")


def _read(cls, d: dict, where: str, convert: dict, optional=()) -> dict:
    """{field: converted d[field]} of every field of ``cls``: ``convert[field]`` or float; an optional field
    missing or None is None."""
    out = {}
    for f in dataclasses.fields(cls):
        if f.name in optional and d.get(f.name) is None:
            out[f.name] = None
            continue
        out[f.name] = convert.get(f.name, _num)(_get(d, f.name, where))
    return out


@dataclass(frozen=True)
class DesignPoint:
    """A design point a run flew with: its name and trim speed [m/s]."""

    name: str
    speed_m_s: float

    def to_dict(self) -> dict:
        return {"name": self.name, "speed_m_s": self.speed_m_s}

    @classmethod
    def from_dict(cls, d: dict, where: str = "point") -> "DesignPoint":
        return cls(name=str(_get(d, "name", where)), speed_m_s=_num(_get(d, "speed_m_s", where)))


def _points(v, where):
    return tuple(DesignPoint.from_dict(p, f"{where}[{k}]") for k, p in enumerate(v))


_STAGE_FIELDS = ("wall_time_s", "controller", "scheduled", "design_points", "sample_time_s", "stored_every_samples")


@dataclass(frozen=True)
class MissionRunMetrics:
    """The metrics of one mission run (units in the names; NaN where undefined) and the stage's additions
    (None when the metrics were not written by the stage)."""

    status: str                          # completed or diverged
    simulated_time_s: float
    plant: str                           # nonlinear or linear
    cross_track_rms_m: float
    cross_track_max_m: float
    cross_track_max_on_legs_m: float
    path_deviation_rms_m: float
    path_deviation_max_m: float
    depth_capture_time_s: float
    depth_error_rms_m: float
    depth_error_max_m: float
    heading_error_rms_rad: float
    heading_error_max_rad: float
    pitch_error_rms_rad: float
    pitch_error_max_rad: float
    roll_max_rad: float
    speed_error_rms_m_s: float
    speed_error_max_after_ramp_m_s: float
    surge_force_max_n: float
    waypoint_times_s: tuple              # s per waypoint, None: not reached
    waypoints_reached: int
    depth_band_m: float
    turn_window_s: float
    fins: FinMetrics
    wall_time_s: float | None = None     # s of wall clock for the run
    controller: str | None = None        # smc, mu or lqr
    scheduled: bool | None = None
    design_points: tuple[DesignPoint, ...] | None = None
    sample_time_s: float | None = None   # the controller's sample time
    stored_every_samples: int | None = None  # mission.npz keeps every n-th sample

    def to_dict(self) -> dict:
        d = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name in _STAGE_FIELDS and v is None:
                continue
            if f.name == "fins":
                v = v.to_dict()
            elif f.name == "waypoint_times_s":
                v = list(v)
            elif f.name == "design_points":
                v = [p.to_dict() for p in v]
            d[f.name] = v
        return d

    @classmethod
    def from_dict(cls, d: dict, where: str = "run") -> "MissionRunMetrics":
        convert = {"status": str, "plant": str, "waypoints_reached": int, "controller": str, "scheduled": bool,
                   "stored_every_samples": int,
                   "waypoint_times_s": lambda v: tuple(None if x is None else _num(x) for x in v),
                   "fins": lambda v: FinMetrics.from_dict(v, f"{where}.fins"),
                   "design_points": lambda v: _points(v, f"{where}.design_points")}
        return cls(**_read(cls, d, where, convert, _STAGE_FIELDS))


@dataclass(frozen=True)
class EffectPair:
    """One metric of the fixed-point and the scheduled run and the change (scheduled - fixed; NaN if either is)."""

    fixed: float
    scheduled: float
    change: float

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict, where: str = "effect") -> "EffectPair":
        return cls(**_read(cls, d, where, {}))


@dataclass(frozen=True)
class ScheduleEffect:
    """What the schedule changes for one controller (units in the names; fin fractions of the time)."""

    path_deviation_rms_m: EffectPair
    path_deviation_max_m: EffectPair
    depth_capture_time_s: EffectPair
    heading_error_rms_rad: EffectPair
    heading_error_max_rad: EffectPair
    pitch_error_max_rad: EffectPair
    speed_error_rms_m_s: EffectPair
    angle_limit_fraction: EffectPair
    rate_limit_fraction: EffectPair
    status_fixed: str
    status_scheduled: str

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name).to_dict() for f in dataclasses.fields(self) if not f.name.startswith("status")}
        d["status"] = {"fixed": self.status_fixed, "scheduled": self.status_scheduled}
        return d

    @classmethod
    def from_dict(cls, d: dict, where: str = "schedule_effect") -> "ScheduleEffect":
        st = _get(d, "status", where)
        pairs = {f.name: EffectPair.from_dict(_get(d, f.name, where), f"{where}.{f.name}")
                 for f in dataclasses.fields(cls) if not f.name.startswith("status")}
        return cls(**pairs, status_fixed=str(_get(st, "fixed", f"{where}.status")),
                   status_scheduled=str(_get(st, "scheduled", f"{where}.status")))

    def metric(self, name: str) -> EffectPair:
        """The pair of the metric ``name`` (a field name)."""
        return getattr(self, name)


@dataclass(frozen=True)
class MissionSummary:
    """The summary of a ``mission`` artifact. ``mission`` (the mission as flown, units in the keys) and
    ``settings`` (substeps, actuator time constant [s], reference rates) stay mappings (keys:
    :mod:`auvctl.stages.mission`)."""

    mission: dict
    feedforward_speeds_m_s: tuple     # m/s, speeds of the surge-force feed-forward table
    feedforward_surge_force_n: tuple  # N, trim surge force at those speeds
    settings: dict
    runs: dict                        # {run label: MissionRunMetrics}, in the order flown
    notes: dict                       # {run label or "scheduled": why it was not flown}
    schedule_manifest: str | None     # schedule.yaml when the scheduled runs were flown, else None
    schedule_points: tuple[DesignPoint, ...] | None
    schedule_effect: dict             # {controller: ScheduleEffect}
    stage_time_s: float

    def to_dict(self) -> dict:
        sched = None if self.schedule_manifest is None else {
            "manifest": self.schedule_manifest, "points": [p.to_dict() for p in self.schedule_points or ()]}
        return {"mission": self.mission, "feedforward": {"speeds_m_s": list(self.feedforward_speeds_m_s),
                                                         "surge_force_n": list(self.feedforward_surge_force_n)},
                "settings": self.settings, "runs": {k: r.to_dict() for k, r in self.runs.items()},
                "notes": dict(self.notes), "schedule": sched,
                "schedule_effect": {c: e.to_dict() for c, e in self.schedule_effect.items()},
                "stage_time_s": self.stage_time_s}

    @classmethod
    def from_dict(cls, d: dict, where: str = "mission.yaml") -> "MissionSummary":
        ff = _get(d, "feedforward", where)
        sched = _get(d, "schedule", where)
        return cls(
            mission=_get(d, "mission", where),
            feedforward_speeds_m_s=tuple(_num(v) for v in _get(ff, "speeds_m_s", f"{where}: feedforward")),
            feedforward_surge_force_n=tuple(_num(v) for v in _get(ff, "surge_force_n", f"{where}: feedforward")),
            settings=_get(d, "settings", where),
            runs={k: MissionRunMetrics.from_dict(r, f"{where}: runs.{k}") for k, r in _get(d, "runs", where).items()},
            notes={str(k): str(v) for k, v in (_get(d, "notes", where) or {}).items()},
            schedule_manifest=None if sched is None else str(_get(sched, "manifest", f"{where}: schedule")),
            schedule_points=None if sched is None else _points(_get(sched, "points", f"{where}: schedule"),
                                                               f"{where}: schedule.points"),
            schedule_effect={c: ScheduleEffect.from_dict(e, f"{where}: schedule_effect.{c}")
                             for c, e in (_get(d, "schedule_effect", where) or {}).items()},
            stage_time_s=_num(_get(d, "stage_time_s", where)))
