"""Typed records of the ``analyze`` summary (``analyze.yaml``): what each controller's analysis stores.

``summary.controllers.<controller>`` of an ``analyze`` artifact is an :class:`AnalyzedControllerSummary`
written with :meth:`~AnalyzedControllerSummary.to_dict` (keys = field names, in field order) and read
back with :meth:`~AnalyzedControllerSummary.from_dict`, which names a missing key. The numbers are those
of :class:`auvctl.analysis.controller_analysis.ControllerAnalysis`; the input-side part
(``input_side``) stays a mapping (its keys: :mod:`auvctl.stages.analyze`). Non-finite numbers are stored
as strings (``"inf"``, :func:`auvctl.artifacts.to_plain`) and read back as floats. Every mu number is
labelled upper or lower bound by its field name. Imports nothing of auvctl but the errors.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from .summary_base import _get as _get_key, _nan_num

__all__ = ["LoopPeaks", "NominalPerformance", "RobustStability", "RobustPerformance", "LoopMarginSummary",
           "MultivariableDiskMargin", "AnalyzedControllerSummary"]


def _num(v) -> float:
    return _nan_num(v)


def _get(d, key: str, where: str):
    return _get_key(d, key, where, "analyze")


class _Summary:
    """to_dict / from_dict of a flat dataclass whose fields are floats unless ``_OTHER`` converts them."""

    _OTHER: dict = {}

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    @classmethod
    def from_dict(cls, d: dict, where: str):
        return cls(**{f.name: cls._OTHER.get(f.name, _num)(_get(d, f.name, where)) for f in dataclasses.fields(cls)})


@dataclass(frozen=True)
class LoopPeaks(_Summary):
    """Peaks over the grid of the largest singular value of S_o, T_o and K S_o."""

    sigma_max_S: float
    sigma_max_T: float
    sigma_max_KS: float


@dataclass(frozen=True)
class NominalPerformance(_Summary):
    """sup sigma_max(W_perf S_o) and where [rad/s] (< 1: S_o inside its bound)."""

    value: float
    peak_frequency_rad_s: float
    definition: str

    _OTHER = {"definition": str}


@dataclass(frozen=True)
class RobustStability(_Summary):
    """sup sigma_max(W_unc K S_o) = mu of the full additive uncertainty block [ny, nu] (exact for one full block)."""

    value: float
    peak_frequency_rad_s: float
    uncertainty_block: list
    definition: str

    _OTHER = {"definition": str, "uncertainty_block": lambda v: [int(x) for x in v]}


@dataclass(frozen=True)
class RobustPerformance(_Summary):
    """Peaks of the robust-performance mu of F_l(P, K): upper and lower bound; achieved = upper bound < 1."""

    mu_upper_bound_peak: float
    mu_lower_bound_peak: float
    peak_frequency_rad_s: float
    achieved: bool

    _OTHER = {"achieved": bool}


def _optional_num(v):
    return None if v is None else _num(v)


@dataclass(frozen=True)
class LoopMarginSummary(_Summary):
    """Margins of one output loop broken with the others closed (:class:`auvctl.analysis.loops.LoopMargin`)."""

    output: str
    gain_margin: float              # factor (inf: none)
    gain_margin_db: float | None    # None when the factor is not finite and positive
    phase_margin_deg: float
    crossover_rad_s: float
    disk_margin: float              # balanced disk margin alpha
    disk_gain_range: list           # [low, high] factors
    disk_phase_margin_deg: float

    _OTHER = {"output": str, "gain_margin_db": _optional_num, "disk_gain_range": lambda v: [_num(x) for x in v]}


@dataclass(frozen=True)
class MultivariableDiskMargin(_Summary):
    """Simultaneous balanced disk margin from mu(S_o - T_o): guaranteed (mu upper bound), destabilising (lower)."""

    alpha_guaranteed_from_mu_upper_bound: float
    alpha_destabilising_from_mu_lower_bound: float
    mu_upper_bound_peak: float
    mu_lower_bound_peak: float


@dataclass(frozen=True)
class AnalyzedControllerSummary:
    """One controller's entry of the ``analyze`` summary."""

    order: int
    closed_loop_stable: bool
    closed_loop_max_real_pole: float   # 1/s
    peaks: LoopPeaks
    nominal_performance: NominalPerformance
    robust_stability: RobustStability
    robust_performance: RobustPerformance | None   # None: the closed loop is unstable
    loop_margins: tuple[LoopMarginSummary, ...]
    multivariable_disk_margin: MultivariableDiskMargin
    input_side: dict | None = None

    def to_dict(self) -> dict:
        d = {"order": self.order, "closed_loop_stable": self.closed_loop_stable,
             "closed_loop_max_real_pole": self.closed_loop_max_real_pole, "peaks": self.peaks.to_dict(),
             "nominal_performance": self.nominal_performance.to_dict(),
             "robust_stability": self.robust_stability.to_dict(),
             "robust_performance": None if self.robust_performance is None else self.robust_performance.to_dict(),
             "loop_margins": [m.to_dict() for m in self.loop_margins],
             "multivariable_disk_margin": self.multivariable_disk_margin.to_dict()}
        if self.input_side is not None:
            d["input_side"] = self.input_side
        return d

    @classmethod
    def from_dict(cls, d: dict, where: str = "controller") -> "AnalyzedControllerSummary":
        rp = _get(d, "robust_performance", where)
        return cls(
            order=int(_get(d, "order", where)), closed_loop_stable=bool(_get(d, "closed_loop_stable", where)),
            closed_loop_max_real_pole=_num(_get(d, "closed_loop_max_real_pole", where)),
            peaks=LoopPeaks.from_dict(_get(d, "peaks", where), f"{where}.peaks"),
            nominal_performance=NominalPerformance.from_dict(_get(d, "nominal_performance", where),
                                                             f"{where}.nominal_performance"),
            robust_stability=RobustStability.from_dict(_get(d, "robust_stability", where), f"{where}.robust_stability"),
            robust_performance=None if rp is None else RobustPerformance.from_dict(rp, f"{where}.robust_performance"),
            loop_margins=tuple(LoopMarginSummary.from_dict(m, f"{where}.loop_margins[{k}]")
                               for k, m in enumerate(_get(d, "loop_margins", where))),
            multivariable_disk_margin=MultivariableDiskMargin.from_dict(_get(d, "multivariable_disk_margin", where),
                                                                        f"{where}.multivariable_disk_margin"),
            input_side=d.get("input_side"))
