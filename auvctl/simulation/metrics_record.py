"""Typed records of one run's metrics, as the ``simulate`` stage stores them in ``simulate.yaml``.

``summary.cases.<case>.<controller>`` of a ``simulate`` artifact is a :class:`RunMetrics` written
with :meth:`RunMetrics.to_dict` (keys = field names, in field order); readers (the report, the
comparison) read it back with :meth:`RunMetrics.from_dict`, which names the missing key. The
definitions and units of the metrics are those of :mod:`auvctl.simulation.metrics`, which builds
these records. Non-finite numbers are stored as strings (``"nan"``, :func:`auvctl.artifacts.to_plain`)
and read back as floats.

Imports nothing of auvctl but the errors.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from ..summary_base import _get as _get_key, _nan_num

__all__ = ["ChannelMetrics", "FinUsage", "FinMetrics", "RunMetrics"]


def _num(v) -> float:
    return _nan_num(v)


def _get(d, key: str, where: str):
    return _get_key(d, key, where, "simulate")


def _floats(cls, d: dict, where: str, **other) -> dict:
    """{field: float(d[field])} for every field of ``cls`` not in ``other``; ``other`` as given."""
    return {f.name: other[f.name] if f.name in other else _num(_get(d, f.name, where))
            for f in dataclasses.fields(cls)}


@dataclass(frozen=True)
class ChannelMetrics:
    """Tracking metrics of one channel (phi, theta or psi); errors in rad, times in s, NaN where undefined."""

    iae: float                  # rad s
    ise: float                  # rad^2 s
    peak_error: float           # rad
    steady_state_error: float   # rad, mean |e| over the final window
    cross_coupling_peak: float  # rad, max |e| before the channel's own command
    settling_time: float        # s
    overshoot_pct: float        # %

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict, where: str = "channel") -> "ChannelMetrics":
        return cls(**_floats(cls, d, where))


@dataclass(frozen=True)
class FinUsage:
    """Actuator metrics of one fin."""

    name: str
    angle_limit_fraction: float  # of the samples
    rate_limit_fraction: float   # of the sample intervals
    reversals_per_s: float       # 1/s
    peak_deg: float              # deg
    rms_deg: float               # deg
    peak_rate_deg_s: float       # deg/s
    rms_rate_deg_s: float        # deg/s

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict, where: str = "fin") -> "FinUsage":
        return cls(**_floats(cls, d, where, name=str(_get(d, "name", where))))


@dataclass(frozen=True)
class FinMetrics:
    """Actuator metrics over all fins (any fin at its limit; means and peaks) and per fin."""

    angle_limit_fraction: float
    rate_limit_fraction: float
    rms_deg: float
    peak_deg: float
    rate_rms_deg_s: float
    peak_rate_deg_s: float
    chattering_reversals_per_s: float  # mean over the fins, 1/s
    max_reversals_per_s: float         # worst fin, 1/s
    limit_tolerance: float             # relative tolerance of "at the limit"
    limits_enforced: bool
    per_fin: tuple[FinUsage, ...]

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        d["per_fin"] = [p.to_dict() for p in self.per_fin]
        return d

    @classmethod
    def from_dict(cls, d: dict, where: str = "fins") -> "FinMetrics":
        per = tuple(FinUsage.from_dict(p, f"{where}.per_fin[{k}]") for k, p in enumerate(_get(d, "per_fin", where)))
        return cls(**_floats(cls, d, where, limits_enforced=bool(_get(d, "limits_enforced", where)), per_fin=per))


@dataclass(frozen=True)
class RunMetrics:
    """All metrics of one run (:func:`auvctl.simulation.metrics.run_metrics`), and what the simulate stage
    adds: its wall time, its linear prediction's metrics and the comparison of the two
    (:func:`auvctl.simulation.metrics.nonlinearity`, ``{quantity: {"linear": v, "nonlinear": v}}``)."""

    status: str                      # completed or diverged
    simulated_time: float            # s
    channels: dict                   # {channel: ChannelMetrics}
    fins: FinMetrics
    wall_time_s: float | None = None
    linear: "RunMetrics | None" = None
    nonlinearity: dict | None = None

    def to_dict(self) -> dict:
        d = {"status": self.status, "simulated_time": self.simulated_time,
             "channels": {ch: m.to_dict() for ch, m in self.channels.items()}, "fins": self.fins.to_dict()}
        if self.wall_time_s is not None:
            d["wall_time_s"] = self.wall_time_s
        if self.linear is not None:
            d["linear"] = self.linear.to_dict()
        if self.nonlinearity is not None:
            d["nonlinearity"] = self.nonlinearity
        return d

    @classmethod
    def from_dict(cls, d: dict, where: str = "run") -> "RunMetrics":
        chans = _get(d, "channels", where)
        lin = d.get("linear")
        return cls(status=str(_get(d, "status", where)), simulated_time=_num(_get(d, "simulated_time", where)),
                   channels={ch: ChannelMetrics.from_dict(m, f"{where}.channels.{ch}") for ch, m in chans.items()},
                   fins=FinMetrics.from_dict(_get(d, "fins", where), f"{where}.fins"),
                   wall_time_s=None if d.get("wall_time_s") is None else _num(d["wall_time_s"]),
                   linear=None if lin is None else cls.from_dict(lin, f"{where}.linear"),
                   nonlinearity=d.get("nonlinearity"))
