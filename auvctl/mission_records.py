"""Typed record of the ``mission`` artifact's NPZ data (``mission.npz``, :mod:`auvctl.stages.mission`).

``mission.npz`` holds ``waypoints`` and ``start`` (the mission's geometry) and per run label (``smc``,
``mu_scheduled``, ...) the time series ``<label>.<field>`` of a :class:`MissionSeriesRecord`: every
``stored_every_samples``-th controller sample of the run (:mod:`auvctl.simulation.mission`). Run labels
have no dots. The key strings are written here and nowhere else. Imports numpy, auvctl's contract, errors and record base only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from . import contract
from .errors import ArtifactError
from .record_base import NpzRecord, _f, from_prefixed, group_names, prefixed

__all__ = ["MissionSeriesRecord", "MissionRecord"]


@dataclass(frozen=True, eq=False, kw_only=True)
class MissionSeriesRecord(NpzRecord):
    """The stored time series of one mission run (NPZ keys ``<label>.<field>``).

    States in the vehicle model's units (eta = [x y z phi theta psi] in m and rad, nu = [u v w p q r]
    in m/s and rad/s, :mod:`auvctl.vehicle.model`); fin angles in rad; time in s.
    """

    t: np.ndarray = _f("s", "time of the stored samples")
    x: np.ndarray = _f("m, rad, m/s, rad/s", "full vehicle state (n, 12)")
    fins: np.ndarray = _f("rad", "fin angles (n, n_fins)")
    commands: np.ndarray = _f("rad", "fin commands of the attitude controller (n, n_fins)")
    references: np.ndarray = _f("rad", "attitude references [phi, theta, psi] from the outer loops (n, 3)")
    heading_los: np.ndarray = _f("rad", "heading the line-of-sight guidance asked for")
    depth_reference: np.ndarray = _f("m", "depth reference z_d (down positive)")
    speed_reference: np.ndarray = _f("m/s", "surge speed reference u_d")
    surge_force: np.ndarray = _f("N", "surge force of the speed controller (feed-forward + PI)")
    cross_track: np.ndarray = _f("m", "signed cross-track error from the active leg")
    weights: np.ndarray = _f("1", "weights of the design points (n, n_points; one column when fixed-point)")

    @classmethod
    def of(cls, result, step: int = 1) -> "MissionSeriesRecord":
        """Every ``step``-th sample of a :class:`auvctl.simulation.mission.MissionResult`."""
        s = slice(None, None, step)
        return cls(**{name: getattr(result, name)[s] for name in cls.npz_keys()})


@dataclass(frozen=True, eq=False, kw_only=True)
class MissionRecord(NpzRecord):
    """The arrays of a ``mission`` artifact: the geometry and {run label: its time series}, in run order."""

    ARTIFACT: ClassVar = contract.MISSION

    waypoints: np.ndarray = _f("m", "waypoints [north, east] (n_waypoints, 2)")
    start: np.ndarray = _f("m", "start position [north, east, down]")
    #: {run label: its stored time series}, in the order the stage flew them
    runs: dict = field(default_factory=dict)

    def to_npz(self) -> dict:
        out = super().to_npz()
        for label, r in self.runs.items():
            out.update(prefixed(f"{label}.", r))
        return out

    @classmethod
    def _extra_from_npz(cls, arrays, keys, path=None) -> dict:
        order = list(getattr(arrays, "files", None) or arrays.keys())
        return {"runs": {label: from_prefixed(MissionSeriesRecord, arrays, keys, f"{label}.", path)
                         for label in group_names(order, "t")}}

    def run(self, label: str) -> MissionSeriesRecord:
        """The time series of the run ``label``; ArtifactError naming it if the artifact has none."""
        try:
            return self.runs[label]
        except KeyError:
            raise ArtifactError(f"{contract.MISSION.npz}: no time series of the run {label!r} "
                                f"(runs: {', '.join(self.runs) or 'none'})") from None
