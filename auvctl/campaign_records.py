"""Typed records of the ``campaign`` summary (``campaign.yaml``, :mod:`auvctl.stages.campaign`).

The summary is a :class:`CampaignSummary` written with :meth:`~CampaignSummary.to_dict` (keys = field names,
in field order: the bytes the stage wrote before the records) and read with :meth:`~CampaignSummary.from_dict`,
which names a missing key. Per (scenario, controller) one :class:`CampaignResult` (the statistics of
:func:`auvctl.campaign.statistics.summarise`: success rate with its 95 % Wilson interval, worst samples as
:class:`WorstSample`), per scenario and pair of controllers one :class:`SuccessComparison`
(:func:`auvctl.campaign.statistics.compare_success_rates`).

Parts that stay mappings (documented at their field): the spec's parameter entries and pass criteria (as the
spec section gives them, :mod:`auvctl.spec`), the percentiles ({metric: {"p5", "p50", "p95"}}: the report
iterates them), the Spearman sensitivities ({parameter: rho}) and a worst sample's parameter values
({parameter: value}). ``success_comparisons`` may be missing (an artifact written before the stage stored
them: read as None, the report computes them with the same function). Non-finite numbers are stored as strings
(:func:`auvctl.artifacts.to_plain`) and read back as floats; None stays None. Imports nothing of auvctl but the
summary records' base (:mod:`auvctl.summary_base`).
"""

from __future__ import annotations

from dataclasses import dataclass

from .summary_base import (_bool, _int, _mapping, _mappings, _num, _pair, _plain, _Record, _recs, _str, _str_list)

__all__ = ["WorstSample", "CampaignResult", "SuccessComparison", "CampaignSummary"]


class _CRecord(_Record):
    _STAGE = "campaign"




def _floats(v, where=None):
    return None if v is None else [_num(x) for x in v]



@dataclass(frozen=True)
class WorstSample(_CRecord):
    """One of the worst samples (failed first, then largest IAE): its index, verdict, summed IAE [rad s], largest
    peak error [rad] and parameter values ({parameter: value})."""

    sample: int
    passed: bool
    diverged: bool
    iae_sum: float
    peak_error_max: float
    values: dict


_pair(WorstSample, sample=_plain(_int), passed=_plain(_bool), diverged=_plain(_bool), values=_plain(_mapping))


@dataclass(frozen=True)
class CampaignResult(_CRecord):
    """The statistics of one (scenario, controller) over the samples."""

    samples: int
    success_rate: float                 # fraction of the samples that passed (NaN: no sample)
    success_rate_ci95: list             # [low, high], 95 % Wilson interval
    diverged: int
    percentiles: dict                   # {metric: {"p5", "p50", "p95"}}
    worst: tuple                        # WorstSample
    sensitivity_spearman_iae: dict      # {parameter: Spearman rho of the parameter and the IAE}


_pair(CampaignResult, samples=_plain(_int), success_rate_ci95=_plain(_floats), diverged=_plain(_int),
      percentiles=_plain(_mapping), worst=_recs(WorstSample), sensitivity_spearman_iae=_plain(_mapping))


@dataclass(frozen=True)
class SuccessComparison(_CRecord):
    """Whether the 95 % intervals of two controllers in a scenario separate them, and which passes more often."""

    scenario: str
    controllers: list                   # [a, b]
    separated: bool
    better: str | None


_pair(SuccessComparison, scenario=_plain(_str), controllers=_plain(_str_list), separated=_plain(_bool),
      better=_plain(_str))


def _read_results(v, where):
    return {str(sc): {str(c): CampaignResult.from_dict(r, f"{where}.{sc}.{c}") for c, r in (per or {}).items()}
            for sc, per in (v or {}).items()}


def _write_results(m):
    return {sc: {c: r.to_dict() for c, r in per.items()} for sc, per in m.items()}


@dataclass(frozen=True)
class CampaignSummary(_CRecord):
    """The summary of a ``campaign`` artifact."""

    samples: int
    scenarios: list
    controllers: list
    parameters: list                    # the spec's campaign.parameters entries
    pass_criteria: dict                 # the spec's campaign.pass_criteria
    seed: int
    executed_on: str
    wall_time_s: float
    simulations: int
    throughput_simulations_per_minute: float | None
    note_throughput: str
    results: dict                       # {scenario: {controller: CampaignResult}}
    success_comparisons: tuple | None   # SuccessComparison (None: not stored, see the module docstring)

    _MAY_LACK = frozenset({"success_comparisons"})


_pair(CampaignSummary, samples=_plain(_int), scenarios=_plain(_str_list), controllers=_plain(_str_list),
      parameters=_plain(_mappings), pass_criteria=_plain(_mapping), seed=_plain(_int), executed_on=_plain(_str),
      simulations=_plain(_int), note_throughput=_plain(_str), results=(_read_results, _write_results),
      success_comparisons=_recs(SuccessComparison))
