"""Gain schedule over operating points: the points of a study's ``schedule`` section and their names.

The reference study designs at one operating point (3 m/s) and names a gain schedule over
operating points as the natural extension (docs/method.md, section 5). A study's optional
``schedule`` section lists the surge speeds of the points (m/s, strictly increasing) and,
optionally, a trim pitch attitude per point (rad; default: the study's
``operating_point.attitude[1]``). Each point is the study with its operating point's
``speed`` and ``attitude[1]`` replaced (:func:`auvctl.overrides.operating_point_override`);
the stage ``schedule`` (:mod:`auvctl.stages.schedule`) runs linearize and the designs at
each point in ``<run folder>/schedule/<name>/``.

A point is named after its speed (:func:`point_name`): ``u`` then the speed in m/s with
``p`` for the decimal point, at least one decimal (``1.5 -> u1p5``, ``2 -> u2p0``,
``1.25 -> u1p25``), so the folder names sort and read as speeds. The pitch does not enter
the name: two points of one schedule have distinct speeds.

This module imports nothing numerical: the spec checks use it.
"""

from __future__ import annotations

from dataclasses import dataclass

from .errors import SpecError

__all__ = ["SchedulePoint", "point_name", "schedule_points", "check_schedule", "own_designs",
           "MAX_POINTS", "MIN_POINTS", "NAME_DECIMALS"]

#: most points of a schedule (each runs linearize and three designs; the grid grows as the square)
MAX_POINTS = 8
#: fewest points (one point is the study itself: no schedule)
MIN_POINTS = 2
#: decimals of the speed kept in a point's name (speeds closer than 1e-6 m/s share a name: refused)
NAME_DECIMALS = 6


@dataclass(frozen=True)
class SchedulePoint:
    """One operating point of a schedule.

    Attributes
    ----------
    name : str
        :func:`point_name` of the speed (the point's folder under ``schedule/``).
    speed : float
        Surge speed u [m/s].
    pitch : float
        Trim pitch attitude theta [rad] (``operating_point.attitude[1]`` of the point).
    """

    name: str
    speed: float
    pitch: float


def point_name(speed: float) -> str:
    """The name of the point at ``speed`` [m/s]: ``u`` + the speed with ``p`` for the decimal point.

    At least one decimal, at most :data:`NAME_DECIMALS`, trailing zeros dropped.

    >>> [point_name(v) for v in (1.5, 2.0, 2, 1.25, 10.0)]
    ['u1p5', 'u2p0', 'u2p0', 'u1p25', 'u10p0']
    """
    if isinstance(speed, bool) or not isinstance(speed, (int, float)) or not speed > 0 or speed != speed:
        raise ValueError(f"speed must be a number > 0, got {speed!r}")
    whole, frac = f"{float(speed):.{NAME_DECIMALS}f}".split(".")
    frac = frac.rstrip("0") or "0"
    return f"u{whole}p{frac}"


def schedule_points(spec: dict) -> list[SchedulePoint]:
    """The points of a validated study spec's ``schedule`` section, in increasing speed ([] without one)."""
    sch = spec.get("schedule")
    if sch is None:
        return []
    study_pitch = float(spec["operating_point"]["attitude"][1])
    pitch = sch.get("pitch") or [study_pitch] * len(sch["speeds"])
    return [SchedulePoint(point_name(v), float(v), float(p)) for v, p in zip(sch["speeds"], pitch)]


def check_schedule(spec: dict, path, errors: list) -> None:
    """Append a SpecError for each rule of the ``schedule`` section the spec breaks.

    Between :data:`MIN_POINTS` and :data:`MAX_POINTS` speeds, strictly increasing, with
    distinct names; ``pitch``, when given, one value per speed.
    """
    sch = spec["schedule"]
    speeds = sch["speeds"]
    E = lambda *a: errors.append(SpecError(path, *a))
    if len(speeds) < MIN_POINTS:
        E("schedule.speeds", f"at least {MIN_POINTS} speeds (m/s; one point is the study itself)",
          f"{len(speeds)} speed{'s' if len(speeds) != 1 else ''}")
    for i in range(1, len(speeds)):
        if not speeds[i] > speeds[i - 1]:
            E(f"schedule.speeds[{i}]", f"a speed > schedule.speeds[{i - 1}] = {speeds[i - 1]:g} m/s "
              "(the speeds strictly increasing)", f"{speeds[i]:g}")
        elif point_name(speeds[i]) == point_name(speeds[i - 1]):
            E(f"schedule.speeds[{i}]", f"a speed whose point name differs from schedule.speeds[{i - 1}]'s "
              f"({point_name(speeds[i - 1])}: speeds {10.0 ** -NAME_DECIMALS:g} m/s apart or more)", f"{speeds[i]!r}")
    pitch = sch.get("pitch")
    if pitch is not None and len(pitch) != len(speeds):
        E("schedule.pitch", f"a list of {len(speeds)} numbers (rad, one per schedule.speeds)",
          f"{len(pitch)} number{'s' if len(pitch) != 1 else ''}")


def own_designs(summary):
    """Each point's own design in a schedule summary (a :class:`auvctl.schedule_records.ScheduleSummary`; the
    grid's diagonal), point by point.

    Yields ``(k, point, controller, entry)``: the point's index and record, the controller name and its
    :class:`~auvctl.schedule_records.GridEntry` at (k, k) (whose parts are None for an unstable loop).
    """
    for k, p in enumerate(summary.points):
        for c, g in summary.grid.items():
            yield k, p, c, g.entry(k, k)
