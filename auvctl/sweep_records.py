"""Typed records of the ``sweep`` summary (``sweep.yaml``, :mod:`auvctl.stages.sweep`).

The summary is a :class:`SweepSummary` written with :meth:`~SweepSummary.to_dict` (keys = field names, in field
order: the bytes the stage wrote before the records) and read with :meth:`~SweepSummary.from_dict`, which names
a missing key. Its parts: the study's own design per controller judged by the same rule (:class:`StudyDesign`
in :class:`SweepStudy`), per controller the judgement of the sampled points (:class:`ControllerJudgement`,
:func:`auvctl.sweep.results.judge`) and the search's outcome (:class:`SearchOutcome`), and one
:class:`SweepPoint` per point, sampled or searched. What each number is: the stage's definitions (stored in the
summary, ``definitions``).

Parts that stay mappings (documented at their field): the spec's objectives and constraints entries, a point's
values ({key: value}), objectives ({metric: value}), constraint rows (metric, value, max, min, met) and stages,
the Spearman sensitivities, the tuning effort per controller (its search keys are there only when the
controller was searched) and ``conclusions_at_best`` (its keys depend on its status: not run, failed, ok; with
two or more tuned controllers it also has ``tuned_alone`` {controller: the run with only that design tuned} and
each verdict a ``tuned_alone`` {controller: verdict}; the report's template iterates its verdicts). ``search``, ``tuning_effort``, ``definitions`` and a point's
``origin`` may be missing (an artifact written before the stage stored them: read as None; the report reads a
missing origin as ``sample``). Non-finite numbers are stored as strings (:func:`auvctl.artifacts.to_plain`) and
read back as floats; None stays None. Imports nothing of auvctl but the summary records' base
(:mod:`auvctl.summary_base`).
"""

from __future__ import annotations

from dataclasses import dataclass

from .summary_base import (_bool, _int, _mapping, _mappings, _pair, _plain, _rec, _rec_map, _Record, _recs, _str,
                           _str_list)

__all__ = ["StudyDesign", "SweepStudy", "ControllerJudgement", "SearchOutcome", "SweepPoint", "SweepSummary"]


class _SRecord(_Record):
    _STAGE = "sweep"





@dataclass(frozen=True)
class StudyDesign(_SRecord):
    """The study's own design of one controller: its values of the swept keys, judged as a point is."""

    values: dict                        # {key: the study's value}
    objectives: dict                    # {metric: value} (NaN: no number)
    constraints: list                   # rows {metric, value, max, min, met}
    feasible: bool
    reasons: list                       # why it is not feasible


_pair(StudyDesign, values=_plain(_mapping), objectives=_plain(_mapping), constraints=_plain(_mappings),
      feasible=_plain(_bool), reasons=_plain(_str_list))


@dataclass(frozen=True)
class SweepStudy(_SRecord):
    """The study: its name, its run folder (``.``), its designs by controller."""

    name: str
    folder: str
    designs: dict                       # {controller: StudyDesign}


_pair(SweepStudy, name=_plain(_str), folder=_plain(_str), designs=_rec_map(StudyDesign))


@dataclass(frozen=True)
class ControllerJudgement(_SRecord):
    """One controller's sampled points: counts, feasible fraction, Pareto front and best point (ids)."""

    points: int
    failed: int
    feasible: int
    feasible_fraction: float
    constraint_met_fraction: dict       # {metric: fraction of the points meeting it}
    pareto: list                        # ids, ordered by the objectives
    best: str | None
    parameters: list                    # the swept keys
    sensitivity_spearman: dict          # {objective: {key: rho}}


_pair(ControllerJudgement, points=_plain(_int), failed=_plain(_int), feasible=_plain(_int),
      constraint_met_fraction=_plain(_mapping), pareto=_plain(_str_list), best=_plain(_str), parameters=_plain(_str_list),
      sensitivity_spearman=_plain(_mapping))


@dataclass(frozen=True)
class SearchOutcome(_SRecord):
    """The differential evolution of one controller (:mod:`auvctl.sweep.search`)."""

    method: str
    best: str | None                    # None: no feasible point
    best_scalar: float
    best_found_at_evaluation: int
    generations: int
    objective_calls: int
    evaluated: list                     # ids of the distinct points, in evaluation order
    distinct_points: int
    new_points: int                     # not among the sampled points
    message: str
    feasible: int
    failed: int
    parameters: list


_pair(SearchOutcome, method=_plain(_str), best=_plain(_str), best_found_at_evaluation=_plain(_int),
      generations=_plain(_int), objective_calls=_plain(_int), evaluated=_plain(_str_list), distinct_points=_plain(_int),
      new_points=_plain(_int), message=_plain(_str), feasible=_plain(_int), failed=_plain(_int),
      parameters=_plain(_str_list))


@dataclass(frozen=True)
class SweepPoint(_SRecord):
    """One point: its values, run status, judged numbers, run folder and the sha256 of its compare.yaml."""

    id: str
    controller: str
    values: dict                        # {key: value}
    origin: str | None                  # sample or search (None: not stored, read as sample)
    status: str                         # ok or failed
    failed_in: str | None
    error: str | None
    folder: str
    objectives: dict                    # {metric: value}
    constraints: list                   # rows {metric, value, max, min, met}
    feasible: bool
    reasons: list
    stages: dict | None                 # {stage: how it went}
    compare_sha256: str | None
    seconds: float
    ran: bool

    _MAY_LACK = frozenset({"origin"})


_pair(SweepPoint, id=_plain(_str), controller=_plain(_str), values=_plain(_mapping), origin=_plain(_str),
      status=_plain(_str), failed_in=_plain(_str), error=_plain(_str), folder=_plain(_str),
      objectives=_plain(_mapping), constraints=_plain(_mappings), feasible=_plain(_bool), reasons=_plain(_str_list),
      stages=_plain(_mapping), compare_sha256=_plain(_str), ran=_plain(_bool))


@dataclass(frozen=True)
class SweepSummary(_SRecord):
    """The summary of a ``sweep`` artifact."""

    study: SweepStudy
    method: str
    seed: int | None                    # the Latin hypercube's (None: a grid)
    objectives: list                    # the spec's sweep.objectives entries
    constraints: list                   # the spec's sweep.constraints entries
    controllers: dict                   # {controller: ControllerJudgement}
    search: dict | None                 # {controller: SearchOutcome} (empty: no search)
    tuning_effort: dict | None          # {controller: mapping, see the module docstring}
    conclusions_at_best: dict | None    # the tuned designs' run (a mapping, see the module docstring)
    points: tuple                       # SweepPoint, sampled then searched
    wall_time_s: float
    points_computed: int
    workers: int | None
    executed_on: str
    definitions: dict | None            # {name: what it is}

    _MAY_LACK = frozenset({"search", "tuning_effort", "conclusions_at_best", "definitions"})


_pair(SweepSummary, study=_rec(SweepStudy), method=_plain(_str), seed=_plain(_int), objectives=_plain(_mappings),
      constraints=_plain(_mappings), controllers=_rec_map(ControllerJudgement), search=_rec_map(SearchOutcome),
      tuning_effort=_plain(_mapping), conclusions_at_best=_plain(_mapping), points=_recs(SweepPoint),
      points_computed=_plain(_int), workers=_plain(_int), executed_on=_plain(_str), definitions=_plain(_mapping))
