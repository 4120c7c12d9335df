"""Typed records of the ``schedule`` summary (``schedule.yaml``, :mod:`auvctl.stages.schedule`).

``schedule.yaml`` holds no arrays: its summary is a :class:`ScheduleSummary` written with
:meth:`~ScheduleSummary.to_dict` (keys = field names, in field order: the bytes the stage wrote before the
records) and read with :meth:`~ScheduleSummary.from_dict`, which names a missing key. Its parts: the points
(:class:`SchedulePointRecord`, what a reader of a point loads), per controller the design grid
(:class:`ControllerGrid` of :class:`GridEntry`: controller of point i on the plant of point j), the study
point's designs at every point (:class:`FixedDesign`) and the least-margin transfer (:class:`WorstTransfer`).
Every mu number is labelled upper or lower bound by its field name; what each number is: the stage's
``DEFINITIONS`` (stored in the summary). Non-finite numbers are stored as strings (``"nan"``,
:func:`auvctl.artifacts.to_plain`) and read back as floats; None (YAML null) stays None.
Imports nothing of auvctl but the errors and :mod:`auvctl.result_summaries`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from .errors import ArtifactError
from .summary_base import _bool, _get, _list, _pair, _plain, _rec, _rec_map, _Record, _recs, _str, _strs
from .result_summaries import MultivariableDiskMargin, RobustPerformance

__all__ = ["SchedulePointRecord", "GridMu", "GridLoopMargin", "MinLoopMargins", "GridEntry", "ControllerGrid",
           "FixedPlantRow", "FixedControllerDesign", "FixedDesign", "WorstTransfer", "ScheduleTiming",
           "ScheduleSummary", "point_records"]


@dataclass(frozen=True)
class SchedulePointRecord(_Record):
    """One schedule point: its name, trim speed [m/s] and pitch [rad], run folder (relative to the run folder),
    how each of its stages went, its seconds, and its manifests (None: not made)."""

    name: str
    speed: float
    pitch: float
    folder: str
    stages: dict | None = None       # {stage: "ran" | "copied from the study" | ...}
    seconds: float | None = None     # s of wall clock for the point's pipeline
    linearize: str | None = None
    design_smc: str | None = None
    design_mu: str | None = None
    design_lqr: str | None = None
    analyze: str | None = None

    _MAY_LACK = frozenset({"stages", "seconds", "linearize", "design_smc", "design_mu", "design_lqr", "analyze"})


_pair(SchedulePointRecord, name=_plain(_str), folder=_plain(_str), stages=_plain(lambda v, w: dict(v)),
      linearize=_plain(_str), design_smc=_plain(_str), design_mu=_plain(_str), design_lqr=_plain(_str),
      analyze=_plain(_str))


@dataclass(frozen=True)
class GridMu(_Record):
    """Robust stability mu of a grid loop: upper and lower bound (the same number: exact for its one full block)."""

    mu_upper_bound_peak: float
    mu_lower_bound_peak: float
    peak_frequency_rad_s: float


@dataclass(frozen=True)
class GridLoopMargin(_Record):
    """Loop-at-a-time margins at one output of a grid loop."""

    output: str
    gain_margin_db: float | None     # dB, None when the gain margin factor is not finite and positive
    phase_margin_deg: float          # deg
    crossover_rad_s: float           # rad/s
    disk_margin: float               # balanced disk margin alpha


_pair(GridLoopMargin, output=_plain(_str))


@dataclass(frozen=True)
class MinLoopMargins(_Record):
    """The smallest loop-at-a-time margins over the outputs."""

    gain_margin_db: float | None     # dB, None when no output has a finite one
    phase_margin_deg: float          # deg
    disk_margin: float


def _summary_rec(cls):
    """(read, write) of a result_summaries record (its from_dict takes a plain ``where``)."""
    return (lambda v, where: None if v is None else cls.from_dict(v, where), lambda r: r.to_dict())


@dataclass(frozen=True)
class GridEntry(_Record):
    """One loop of the design grid: the controller of point i with the plant of point j. An unstable loop
    keeps only its poles (the other fields None)."""

    closed_loop_stable: bool
    closed_loop_max_real_pole: float                 # 1/s
    nominal_performance: float | None                # sup sigma_max(W_perf S_o)
    robust_stability: GridMu | None
    robust_performance: RobustPerformance | None     # mu upper and lower bound peaks
    loop_margins: tuple[GridLoopMargin, ...] | None
    min_loop_margins: MinLoopMargins | None
    multivariable_disk_margin: MultivariableDiskMargin | None

    @classmethod
    def unstable(cls, max_real_pole: float) -> "GridEntry":
        """The entry of an unstable loop."""
        return cls(closed_loop_stable=False, closed_loop_max_real_pole=max_real_pole, nominal_performance=None,
                   robust_stability=None, robust_performance=None, loop_margins=None, min_loop_margins=None,
                   multivariable_disk_margin=None)


_pair(GridEntry, closed_loop_stable=_plain(_bool), robust_stability=_rec(GridMu),
      robust_performance=_summary_rec(RobustPerformance),
      loop_margins=(lambda v, where: None if v is None else _recs(GridLoopMargin)[0](v, where), _recs(GridLoopMargin)[1]),
      min_loop_margins=_rec(MinLoopMargins), multivariable_disk_margin=_summary_rec(MultivariableDiskMargin))


@dataclass(frozen=True)
class ControllerGrid(_Record):
    """One controller's design grid: its order at each point and ``entries[i][j]`` (design i, plant j)."""

    orders: tuple[int, ...]
    entries: tuple[tuple[GridEntry, ...], ...]

    def entry(self, i: int, j: int) -> GridEntry:
        return self.entries[i][j]


_pair(ControllerGrid, orders=(lambda v, w: tuple(int(x) for x in v), _list),
      entries=(lambda v, where: tuple(_recs(GridEntry)[0](row, f"{where}[{i}]") for i, row in enumerate(v)),
               lambda rows: [[e.to_dict() for e in row] for row in rows]))


@dataclass(frozen=True)
class FixedPlantRow(_Record):
    """The study point's design and the plant point's own design on the plant of one point (NaN or None: the
    loop is unstable)."""

    plant_point: str
    stable: bool
    max_real_pole: float                          # 1/s
    min_disk_margin: float | None
    own_min_disk_margin: float | None
    mimo_disk_margin_guaranteed: float | None     # from the mu upper bound
    own_mimo_disk_margin_guaranteed: float | None
    rp_mu_upper_bound: float
    rp_mu_lower_bound: float
    own_rp_mu_upper_bound: float
    own_rp_mu_lower_bound: float


_pair(FixedPlantRow, plant_point=_plain(_str), stable=_plain(_bool))


@dataclass(frozen=True)
class FixedControllerDesign(_Record):
    """One controller designed at the study point, at every plant point."""

    unstable_at: tuple[str, ...]
    smallest_disk_margin_at: str | None
    plants: tuple[FixedPlantRow, ...]


_pair(FixedControllerDesign, unstable_at=(_strs, _list), smallest_disk_margin_at=_plain(_str),
      plants=_recs(FixedPlantRow))


@dataclass(frozen=True)
class FixedDesign(_Record):
    """The study point's designs (a single-point design) at every plant point, per controller."""

    design_point: str
    controllers: dict   # {controller: FixedControllerDesign}


_pair(FixedDesign, design_point=_plain(_str), controllers=_rec_map(FixedControllerDesign))


@dataclass(frozen=True)
class WorstTransfer(_Record):
    """A controller's off-diagonal grid loop with the least margin (an unstable loop first)."""

    design_point: str
    plant_point: str
    stable: bool
    max_real_pole: float                 # 1/s
    min_disk_margin: float | None        # None: unstable
    min_phase_margin_deg: float | None   # deg, None: unstable


_pair(WorstTransfer, design_point=_plain(_str), plant_point=_plain(_str), stable=_plain(_bool))


@dataclass(frozen=True)
class ScheduleTiming(_Record):
    """Wall-clock seconds of the points and the grid, the grid's CPU seconds, the whole stage."""

    points: float
    grid: float
    grid_cpu: float
    stage: float


@dataclass(frozen=True)
class ScheduleSummary(_Record):
    """The summary of a ``schedule`` artifact."""

    points: tuple[SchedulePointRecord, ...]
    design_points: tuple[str, ...]     # names of the points the grid's rows were designed at
    plant_points: tuple[str, ...]      # names of the points of the grid's columns' plants
    study_point: str | None            # the point at the study's operating point
    weights: tuple[str, ...]           # per plant point, the option of its analysis's mu weights
    grid: dict                         # {controller: ControllerGrid}
    fixed_design: FixedDesign | None   # None without a study point
    worst_transfer: dict               # {controller: WorstTransfer} (empty for one point)
    timing_s: ScheduleTiming
    definitions: dict                  # {name: what it is} (text)

    def point(self, name: str) -> SchedulePointRecord:
        for p in self.points:
            if p.name == name:
                return p
        raise ArtifactError(f"schedule.yaml: no point {name!r} (points: {', '.join(p.name for p in self.points)})")


_pair(ScheduleSummary, points=_recs(SchedulePointRecord), design_points=(_strs, _list), plant_points=(_strs, _list),
      study_point=_plain(_str), weights=(_strs, _list), grid=_rec_map(ControllerGrid), fixed_design=_rec(FixedDesign),
      worst_transfer=_rec_map(WorstTransfer), timing_s=_rec(ScheduleTiming),
      definitions=_plain(lambda v, w: {str(k): str(x) for k, x in v.items()}))


def point_records(summary: dict, where: str = "schedule.yaml") -> tuple[SchedulePointRecord, ...]:
    """The points of a schedule summary alone (what the mission stage needs: name, speed, pitch, folder)."""
    return _recs(SchedulePointRecord)[0](_get(summary, "points", where) or [], f"{where}: points")
