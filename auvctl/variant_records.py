"""Typed records of the ``variants`` summary (``variants.yaml``, :mod:`auvctl.stages.variants`).

The summary is a :class:`VariantsSummary` written with :meth:`~VariantsSummary.to_dict` (keys = field
names, in field order) and read with :meth:`~VariantsSummary.from_dict`, which names a missing key. One
:class:`VariantRow` per (run folder, controller): the numbers :func:`auvctl.stages.variant_numbers.folder_rows`
gathers (what each is: the stage's definitions, stored in the summary). The controller-specific design
description (``design``: label parts, order, the design's settings) stays a mapping (keys:
:mod:`auvctl.stages.variant_numbers`). Every mu number is labelled upper or lower bound by its field name.
Non-finite numbers are stored as strings (:func:`auvctl.artifacts.to_plain`) and read back as floats; None
stays None. Imports nothing of auvctl but the summary records' base
(:mod:`auvctl.summary_base`).
"""

from __future__ import annotations

from dataclasses import dataclass

from .summary_base import _bool, _num, _pair, _plain, _rec, _rec_map, _Record, _recs, _str

__all__ = ["CaseNumbers", "RangeNumbers", "FinBiasNumbers", "VariantRow", "VariantInfo", "VariantsSummary"]


class _VRecord(_Record):
    _STAGE = "variants"


@dataclass(frozen=True)
class CaseNumbers(_VRecord):
    """One comparison case (role A, B or C) of a row: its scenario, run status, sum of the channels' IAE
    [rad s], largest overshoot [%], fraction of the run with a fin at its angle or rate limit."""

    scenario: str
    status: str
    iae_sum: float
    overshoot_max_pct: float
    angle_limit_fraction: float
    rate_limit_fraction: float


_pair(CaseNumbers, scenario=_plain(_str), status=_plain(_str))


@dataclass(frozen=True)
class RangeNumbers(_VRecord):
    """The working range of the range search [rad]: largest amplitude that passed, smallest that failed, the
    bracket between them (None where the search found none)."""

    scenario: str | None
    largest_passing_rad: float | None
    smallest_failing_rad: float | None
    bracket_rad: float | None
    failing_reason: str | None


_pair(RangeNumbers, scenario=_plain(_str), failing_reason=_plain(_str))


@dataclass(frozen=True)
class FinBiasNumbers(_VRecord):
    """The analysis's constant fin-bias response: the fins and magnitude [deg], the channel shown (psi), its
    error [rad] at each horizon [s] ({horizon text: error}), the time [s] after which every attitude error stays
    within 0.01 rad (NaN: never over the horizon)."""

    fins: tuple
    magnitude_deg: float
    channel: str
    error_at_s: dict
    time_within_0p01_rad_s: float


def _floats_by_key(v, where=None):
    return {str(k): _num(x) for k, x in v.items()}


_pair(FinBiasNumbers, fins=(lambda v, w: tuple(v), list), channel=_plain(_str), error_at_s=_plain(_floats_by_key))


@dataclass(frozen=True)
class VariantRow(_VRecord):
    """One controller of one run folder (the study's: ``variant`` = ``study``)."""

    variant: str
    same_design_as_study: bool          # the row's design artifact is the study's
    controller: str                     # smc, mu or lqr
    label: str
    design: dict                        # the design's description (keys: auvctl.stages.variant_numbers)
    analysis_weights: str | None        # the option of the mu weights of the row's analysis
    mu_upper_bound: float | None        # robust-performance mu upper bound (None: no analysis)
    mu_lower_bound: float | None        # robust-performance mu lower bound
    fin_bias: FinBiasNumbers | None
    cases: dict                         # {role: CaseNumbers}
    range: RangeNumbers | None


_pair(VariantRow, variant=_plain(_str), same_design_as_study=_plain(_bool), controller=_plain(_str),
      label=_plain(_str), design=_plain(lambda v, w: dict(v)), analysis_weights=_plain(_str),
      fin_bias=_rec(FinBiasNumbers), cases=_rec_map(CaseNumbers), range=_rec(RangeNumbers))


@dataclass(frozen=True)
class VariantInfo(_VRecord):
    """A variant: its description, the spec overrides it applies, its run folder, how each stage went."""

    description: str
    overrides: dict
    folder: str
    stages: dict


_pair(VariantInfo, description=_plain(_str), overrides=_plain(lambda v, w: dict(v)), folder=_plain(_str),
      stages=_plain(lambda v, w: dict(v)))


@dataclass(frozen=True)
class VariantsSummary(_VRecord):
    """The summary of a ``variants`` artifact."""

    study: dict          # {"name": the study's name, "folder": "."}
    variants: dict       # {name: VariantInfo}
    rows: tuple          # VariantRow, the study's first
    definitions: dict    # {name: what it is}


_pair(VariantsSummary, study=_plain(lambda v, w: dict(v)), variants=_rec_map(VariantInfo), rows=_recs(VariantRow),
      definitions=_plain(lambda v, w: {str(k): str(x) for k, x in v.items()}))



