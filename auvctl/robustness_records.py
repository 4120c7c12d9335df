"""Typed records of the ``robustness`` summary (``robustness.yaml``, :mod:`auvctl.stages.robustness`).

The summary is a :class:`RobustnessSummary` written with :meth:`~RobustnessSummary.to_dict` (keys = field
names, in field order: the bytes the stage wrote before the records) and read with
:meth:`~RobustnessSummary.from_dict`, which names a missing key. One :class:`ControllerRobustness` per
analysed controller: its robust stability margin (:class:`StabilityMargin`, both bounds with their labels),
robust performance (:class:`RobustPerformanceBounds`), worst-case gains (:class:`WorstCaseGain` per channel),
the nonlinear runs of the parameter sets (:class:`ParameterSetRow`) and the campaign's rates beside the margin
(:class:`CampaignBeside`). Every mu number is labelled upper or lower bound by its field name or its label.

Parts that stay mappings (documented at their field): a parameter set's rows (``name``, ``delta``, ``value``,
``nominal``, ``unit``: the report's ``set_text`` iterates them), the mu values at w = 0 and w = inf
(``upper_bound``, ``lower_bound``), a nonlinear run's cases (the metrics of
:func:`auvctl.analysis.parameter_sets.run_parameter_set` plus ``status``), the campaign's per-scenario rows,
the LFT's sizes, the frequency grid, the nonlinear check's settings and the mixed-mu design's entry
(``synthesis``: :func:`auvctl.stages.robustness_synthesis.design_mixed`). Non-finite numbers are stored as
strings (:func:`auvctl.artifacts.to_plain`) and read back as floats; None stays None. Imports nothing of
auvctl but the summary records' base
(:mod:`auvctl.summary_base`).
"""

from __future__ import annotations

from dataclasses import dataclass

from .summary_base import (_bool, _int, _mapping, _mappings, _pair, _plain, _rec, _rec_map, _Record, _recs, _str,
                           _str_list)

__all__ = ["ParameterRange", "StabilityMargin", "RobustPerformanceBounds", "WorstCaseGain", "ParameterSetRow",
           "CampaignBeside", "ControllerRobustness", "RobustnessSummary"]


class _RRecord(_Record):
    _STAGE = "robustness"




def _floats(v, where=None):
    return None if v is None else [float(x) for x in v]



@dataclass(frozen=True)
class ParameterRange(_RRecord):
    """An uncertain parameter: name, nominal, low and high value (in ``unit``), its LFT block size."""

    name: str
    nominal: float
    low: float
    high: float
    unit: str
    block_size: int


_pair(ParameterRange, name=_plain(_str), unit=_plain(_str), block_size=_plain(_int))


@dataclass(frozen=True)
class StabilityMargin(_RRecord):
    """The robust stability margin of one controller (scalings of the ranges; ``definition`` says what it is)."""

    lower: float                                    # guaranteed (mixed mu upper bound), labelled lower_label
    lower_label: str
    guaranteed: bool                                # False: the frequency grid may have missed the peak
    upper: float | None                             # at a destabilising set found (None: none found)
    upper_label: str
    definition: str
    robustly_stable_over_ranges: bool
    destabilising_set_within_ranges: bool
    mu_upper_bound_peak: float
    mu_upper_bound_peak_frequency_rad_s: float
    mu_lower_bound_peak: float
    mu_lower_bound_peak_frequency_rad_s: float
    mu_at_zero_frequency: dict                      # {"upper_bound", "lower_bound"}
    mu_at_infinite_frequency: dict                  # {"upper_bound", "lower_bound"}
    crossing_frequency_rad_s: float | None
    crossing_rule: str
    destabilising_source: str | None
    destabilising_set: list | None                  # rows {name, delta, value, nominal, unit}
    nominal_closed_loop_max_real_pole: float
    frequencies_evaluated: int


_pair(StabilityMargin, lower_label=_plain(_str), guaranteed=_plain(_bool), upper_label=_plain(_str),
      definition=_plain(_str), robustly_stable_over_ranges=_plain(_bool),
      destabilising_set_within_ranges=_plain(_bool), mu_at_zero_frequency=_plain(_mapping),
      mu_at_infinite_frequency=_plain(_mapping), crossing_rule=_plain(_str), destabilising_source=_plain(_str),
      destabilising_set=_plain(_mappings), frequencies_evaluated=_plain(_int))


@dataclass(frozen=True)
class RobustPerformanceBounds(_RRecord):
    """Robust performance over ``scale`` x the ranges: mixed mu upper and lower bound peaks and where [rad/s]."""

    scale: float
    upper_peak: float
    upper_label: str
    upper_peak_frequency_rad_s: float
    lower_peak: float
    lower_label: str
    lower_peak_frequency_rad_s: float
    at_zero_frequency: dict                         # {"upper_bound", "lower_bound"}
    at_infinite_frequency: dict
    nominal_weighted_S_o_peak: float
    achieved: bool                                  # the upper bound's peak is below 1
    structure: str
    rule: str


_pair(RobustPerformanceBounds, upper_label=_plain(_str), lower_label=_plain(_str),
      at_zero_frequency=_plain(_mapping), at_infinite_frequency=_plain(_mapping), achieved=_plain(_bool),
      structure=_plain(_str), rule=_plain(_str))


@dataclass(frozen=True)
class WorstCaseGain(_RRecord):
    """The worst-case peak gain of one channel over ``scale`` x the ranges: guaranteed (upper) and found (lower)."""

    scale: float
    over_ranges: bool
    gain_upper: float
    gain_upper_label: str
    gain_upper_frequency_rad_s: float
    gain_lower: float
    gain_lower_label: str
    gain_lower_frequency_rad_s: float
    nominal_gain: float
    worst_set: list                                 # rows {name, delta, value, nominal, unit}


_pair(WorstCaseGain, over_ranges=_plain(_bool), gain_upper_label=_plain(_str), gain_lower_label=_plain(_str),
      worst_set=_plain(_mappings))


@dataclass(frozen=True)
class ParameterSetRow(_RRecord):
    """A parameter set (normalised ``delta``, physical ``values``), its linear loop and its nonlinear runs."""

    set: str
    label: str
    scaling: float
    delta: list
    values: list
    linear_max_real_pole: float | None
    linear_stable: bool
    linear_rightmost_pole_imag: float | None
    cases: dict                                     # {scenario: metrics + status (+ simulate_stage)}


_pair(ParameterSetRow, set=_plain(_str), label=_plain(_str), delta=_plain(_floats), values=_plain(_floats),
      linear_stable=_plain(_bool), cases=_plain(_mapping))


@dataclass(frozen=True)
class CampaignBeside(_RRecord):
    """The campaign's success rates of one controller beside its guaranteed margin."""

    samples: int
    scenarios: dict                                 # {scenario: rates, counts inside the guaranteed box}
    scaling_rule: str | None
    other_campaign_parameters: list


_pair(CampaignBeside, samples=_plain(_int), scenarios=_plain(_mapping), scaling_rule=_plain(_str),
      other_campaign_parameters=_plain(_str_list))


@dataclass(frozen=True)
class ControllerRobustness(_RRecord):
    """One analysed controller."""

    order: int
    margin: StabilityMargin
    robust_performance: RobustPerformanceBounds
    worst_case_gain: dict                           # {channel: WorstCaseGain}
    nonlinear: tuple                                # ParameterSetRow, the nominal set's first
    campaign: CampaignBeside | None                 # None: no campaign artifact (or not this controller)


_pair(ControllerRobustness, order=_plain(_int), margin=_rec(StabilityMargin),
      robust_performance=_rec(RobustPerformanceBounds), worst_case_gain=_rec_map(WorstCaseGain),
      nonlinear=_recs(ParameterSetRow), campaign=_rec(CampaignBeside))


@dataclass(frozen=True)
class RobustnessSummary(_RRecord):
    """The summary of a ``robustness`` artifact."""

    parameters: tuple                               # ParameterRange
    parameter_source: str
    normalisation: str
    lft: dict                                       # uncertainty_channels, block_sizes, residuals
    frequency_grid_rad_s: dict                      # min, max, points
    bound_labels: dict
    worst_case_gain_scale_rule: str
    nonlinear_check: dict                           # scenarios, pass_criteria (+ source), perturbation, sets
    performance_weight_source: str
    robust_performance_rule: str
    synthesis: dict | None                          # the mixed-mu design (None: not designed)
    controllers: dict                               # {name: ControllerRobustness}


_pair(RobustnessSummary, parameters=_recs(ParameterRange), parameter_source=_plain(_str),
      normalisation=_plain(_str), lft=_plain(_mapping), frequency_grid_rad_s=_plain(_mapping),
      bound_labels=_plain(_mapping), worst_case_gain_scale_rule=_plain(_str), nonlinear_check=_plain(_mapping),
      performance_weight_source=_plain(_str), robust_performance_rule=_plain(_str), synthesis=_plain(_mapping),
      controllers=_rec_map(ControllerRobustness))
