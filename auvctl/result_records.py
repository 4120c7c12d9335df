"""Typed records of the result artifacts' NPZ data: analyze, simulate, campaign, robustness.

Each artifact holds one group of arrays per controller (analyze), per case and controller
(simulate) or per worst sample of a (scenario, controller) pair (campaign); each group is a
record of its own, stored under a key prefix (:func:`auvctl.record_base.prefixed`):

- ``analyze.npz``: ``omega``, ``bound_S``, ``bound_KS`` and ``<controller>.<field>`` of a
  :class:`AnalyzedControllerRecord` (``mu.sigma_S``);
- ``simulate.npz``: ``<case>.<controller>.<field>`` of a :class:`SimulationRunRecord`
  (``step.smc.t``, ``step.smc.linear.x``);
- ``campaign.npz``: the sample table (``metrics``, ``values``, ...) and
  ``worst.<scenario>.<controller>.<field>`` of a :class:`WorstSampleRecord`;
- ``sweep.npz``: one row per sweep point (:class:`SweepRecord`);
- ``robustness.npz``: per controller ``<controller>.<field>`` (:class:`RobustMarginRecord`),
  ``<controller>.<channel>.<field>`` (:class:`WorstGainRecord`) and
  ``<controller>.<set>.<case>.<field>`` (:class:`ParameterSetRunRecord`), ``<controller>.rp.<field>``
  (robust performance, :class:`RobustMarginRecord`), and with a mixed-mu synthesis ``mu_mixed.K_A`` ..
  (:class:`MixedControllerRecord`), ``synthesis.<field>`` and ``synthesis.complex.<field>``.

Case names may contain dots (:data:`auvctl.spec.SLUG_PATTERN`), controller names do not
(``smc``, ``mu``, ``lqr``), so a group's prefix splits at its last dot. The key strings are
written here and nowhere else (the writers are the stages, the readers the report, the
comparison, the API). Imports numpy and auvctl's errors only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from . import contract
from .errors import ArtifactError
from .record_base import _INT, _NAMES, NpzRecord, _f, from_prefixed, group_names, prefixed

__all__ = ["AnalyzedControllerRecord", "AnalyzeRecord", "SimulationRunRecord", "SimulateRecord",
           "WorstSampleRecord", "CampaignRecord", "RobustMarginRecord", "WorstGainRecord", "ParameterSetRunRecord",
           "RobustnessRecord", "MixedControllerRecord", "SweepRecord", "MIXED_NAME", "SYNTHESIS_GROUP"]


# --- analyze --------------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False, kw_only=True)
class AnalyzedControllerRecord(NpzRecord):
    """One controller's arrays in an ``analyze`` artifact (NPZ keys ``<controller>.<field>``).

    Frequencies are those of :attr:`AnalyzeRecord.omega`; singular values in the loop's units
    (rad/rad for S_o and T_o, rad of fin per rad for K S_o); responses in rad against s.
    """

    poles: np.ndarray = _f("1/s (complex)", "closed-loop poles on the linear attitude model")
    sigma_S: np.ndarray = _f("1", "largest and smallest singular value of S_o, one row per frequency (n, 2)")
    sigma_T: np.ndarray = _f("1", "largest and smallest singular value of T_o (n, 2)")
    sigma_KS: np.ndarray = _f("rad of fin per rad", "largest and smallest singular value of K S_o (n, 2)")
    sigma_Si: np.ndarray = _f("1", "largest and smallest singular value of the input sensitivity S_i (n, 2)")
    sigma_SoG: np.ndarray = _f("rad per rad of fin", "largest and smallest singular value of S_o G (n, 2)")
    # the input-side step responses (absent when the closed loop is unstable)
    bias_t: np.ndarray | None = _f("s", "time of the response to the constant fin bias", optional=True)
    bias_y: np.ndarray | None = _f("rad", "attitude error after the fin bias, one column per output", optional=True)
    current_t: np.ndarray | None = _f("s", "time of the response to the steady current", optional=True)
    current_y: np.ndarray | None = _f("rad", "attitude error after the current, one column per output", optional=True)
    # robust performance mu (absent when the closed loop is unstable)
    rp_omega: np.ndarray | None = _f("rad/s", "grid of the robust-performance mu (refined)", optional=True)
    rp_upper: np.ndarray | None = _f("1", "robust-performance mu upper bound", optional=True)
    rp_lower: np.ndarray | None = _f("1", "robust-performance mu lower bound", optional=True)


@dataclass(frozen=True, eq=False, kw_only=True)
class AnalyzeRecord(NpzRecord):
    """The arrays of an ``analyze`` artifact (:mod:`auvctl.stages.analyze`)."""

    ARTIFACT: ClassVar = contract.ANALYZE

    omega: np.ndarray = _f("rad/s", "analysis frequency grid (design_mu.analysis_frequency)")
    bound_S: np.ndarray = _f("1", "|bound on S_o| on the grid (the mu design's performance bound)")
    bound_KS: np.ndarray = _f("rad of fin per rad", "|bound on K S_o| on the grid (the mu design's control bound)")
    #: {controller name: its arrays}, in the order the stage analysed them
    controllers: dict = field(default_factory=dict)

    def to_npz(self) -> dict:
        out = super().to_npz()
        for name, c in self.controllers.items():
            out.update(prefixed(f"{name}.", c))
        return out

    @classmethod
    def _extra_from_npz(cls, arrays, keys, path=None) -> dict:
        order = list(getattr(arrays, "files", None) or arrays.keys())
        return {"controllers": {name: from_prefixed(AnalyzedControllerRecord, arrays, keys, f"{name}.", path)
                                for name in group_names(order, "poles")}}


# --- simulate -------------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False, kw_only=True)
class SimulationRunRecord(NpzRecord):
    """One case of one controller in a ``simulate`` artifact (NPZ keys ``<case>.<controller>.<field>``):
    the nonlinear run (:class:`auvctl.simulation.runner.SimulationResult`) and its linear prediction.

    States in the vehicle model's units (eta = [x y z phi theta psi] in m and rad, nu = [u v w p q
    r] in m/s and rad/s, :mod:`auvctl.vehicle.model`); fin angles in rad; time in s.
    """

    t: np.ndarray = _f("s", "time of the samples")
    x: np.ndarray = _f("m, rad, m/s, rad/s", "full vehicle state at each sample (n, 12)")
    fins: np.ndarray = _f("rad", "fin angles at each sample (n, n_fins)")
    commands: np.ndarray = _f("rad", "fin commands of the controller (n, n_fins)")
    measurements: np.ndarray = _f("rad", "attitude measurements the controller received (n, 3)")
    references: np.ndarray = _f("rad", "attitude references [phi, theta, psi] (n, 3)")
    controller_state: np.ndarray = _f("controller units", "controller state at each sample")
    linear_t: np.ndarray | None = _f("s", "time of the linear prediction", optional=True, key="linear.t")
    linear_x: np.ndarray | None = _f("m, rad, m/s, rad/s", "state of the linear prediction (deviation + trim, n, 12)",
                                     optional=True, key="linear.x")
    linear_fins: np.ndarray | None = _f("rad", "fin angles of the linear prediction", optional=True,
                                        key="linear.fins")

    @classmethod
    def of(cls, result, linear=None) -> "SimulationRunRecord":
        """The record of a :class:`~auvctl.simulation.runner.SimulationResult` and its linear prediction."""
        return cls(t=result.t, x=result.x, fins=result.fins, commands=result.commands,
                   measurements=result.measurements, references=result.references,
                   controller_state=result.controller_state,
                   linear_t=None if linear is None else linear.t, linear_x=None if linear is None else linear.x,
                   linear_fins=None if linear is None else linear.fins)

    @property
    def attitude(self) -> np.ndarray:
        """[phi, theta, psi] of the nonlinear run [rad] (columns 3:6 of x)."""
        return np.asarray(self.x)[:, 3:6]

    @property
    def linear_attitude(self) -> np.ndarray | None:
        """[phi, theta, psi] of the linear prediction [rad], or None."""
        return None if self.linear_x is None else np.asarray(self.linear_x)[:, 3:6]


def _split_case(prefix: str, path) -> tuple[str, str]:
    if "." not in prefix:
        raise ArtifactError(f"{path}: array group {prefix!r} is not '<case>.<controller>'")
    case, ctrl = prefix.rsplit(".", 1)
    return case, ctrl


@dataclass(frozen=True, eq=False, kw_only=True)
class SimulateRecord(NpzRecord):
    """The arrays of a ``simulate`` artifact (:mod:`auvctl.stages.simulate`): {case: {controller: run}}."""

    ARTIFACT: ClassVar = contract.SIMULATE

    cases: dict = field(default_factory=dict)

    def to_npz(self) -> dict:
        out = super().to_npz()
        for case, runs in self.cases.items():
            for ctrl, r in runs.items():
                out.update(prefixed(f"{case}.{ctrl}.", r))
        return out

    @classmethod
    def _extra_from_npz(cls, arrays, keys, path=None) -> dict:
        order = list(getattr(arrays, "files", None) or arrays.keys())
        cases: dict = {}
        for prefix in group_names(order, "references"):
            case, ctrl = _split_case(prefix, path)
            cases.setdefault(case, {})[ctrl] = from_prefixed(SimulationRunRecord, arrays, keys, prefix + ".", path)
        return {"cases": cases}

    def run(self, case: str, controller: str) -> SimulationRunRecord:
        """The run of ``controller`` in ``case``; ArtifactError naming both if the artifact has none."""
        try:
            return self.cases[case][controller]
        except KeyError:
            raise ArtifactError(f"{contract.SIMULATE.npz}: no time series of case {case!r}, controller "
                                f"{controller!r}") from None


# --- campaign -------------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False, kw_only=True)
class WorstSampleRecord(NpzRecord):
    """The re-simulated worst sample of one (scenario, controller) of a campaign
    (NPZ keys ``worst.<scenario>.<controller>.<field>``)."""

    sample: int = _f("1", "index of the sample", _INT)
    t: np.ndarray = _f("s", "time")
    x: np.ndarray = _f("m, rad, m/s, rad/s", "full vehicle state (n, 12)")
    references: np.ndarray = _f("rad", "attitude references (n, 3)")
    fins: np.ndarray = _f("rad", "fin angles (n, n_fins)")

    @property
    def attitude(self) -> np.ndarray:
        """[phi, theta, psi] [rad] (columns 3:6 of x)."""
        return np.asarray(self.x)[:, 3:6]


_WORST = "worst."


@dataclass(frozen=True, eq=False, kw_only=True)
class CampaignRecord(NpzRecord):
    """The arrays of a ``campaign`` artifact (:mod:`auvctl.stages.campaign`): one row per sample."""

    ARTIFACT: ClassVar = contract.CAMPAIGN

    indices: np.ndarray = _f("1", "sample indices (n_samples,)")
    metrics: np.ndarray = _f("metric units", "metrics (n_samples, n_scenarios, n_controllers, n_metrics)")
    values: np.ndarray = _f("parameter units", "sampled parameter values (n_samples, n_parameters)")
    metric_names: tuple = _f("-", "names of the metrics (last axis of metrics)", _NAMES)
    parameter_names: tuple = _f("-", "names of the parameters (columns of values)", _NAMES)
    scenarios: tuple = _f("-", "scenario names (axis 1 of metrics)", _NAMES)
    controllers: tuple = _f("-", "controller names (axis 2 of metrics)", _NAMES)
    #: {scenario: {controller: worst sample}}
    worst: dict = field(default_factory=dict)

    def to_npz(self) -> dict:
        out = super().to_npz()
        for sc, runs in self.worst.items():
            for ctrl, w in runs.items():
                out.update(prefixed(f"{_WORST}{sc}.{ctrl}.", w))
        return out

    @classmethod
    def _extra_from_npz(cls, arrays, keys, path=None) -> dict:
        order = [k for k in (getattr(arrays, "files", None) or arrays.keys()) if k.startswith(_WORST)]
        worst: dict = {}
        for prefix in group_names(order, "sample"):
            sc, ctrl = _split_case(prefix[len(_WORST):], path)
            worst.setdefault(sc, {})[ctrl] = from_prefixed(WorstSampleRecord, arrays, keys, prefix + ".", path)
        return {"worst": worst}

    def column(self, scenario: str, controller: str, metric: str) -> np.ndarray:
        """The metric ``metric`` of every sample for ``scenario`` and ``controller`` (n_samples,)."""
        return np.asarray(self.metrics, float)[:, self.scenarios.index(scenario), self.controllers.index(controller),
                                               self.metric_names.index(metric)]

    def parameter(self, name: str) -> np.ndarray:
        """The sampled values of the parameter ``name`` (n_samples,)."""
        return np.asarray(self.values, float)[:, self.parameter_names.index(name)]


# --- sweep ----------------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False, kw_only=True)
class SweepRecord(NpzRecord):
    """The arrays of a ``sweep`` artifact (:mod:`auvctl.stages.sweep`): one row per point of ``sweep.yaml``'s
    ``points`` (same order); the columns of ``parameter_values`` are the provenance's ``parameter_keys``, those
    of ``objective_values`` its ``objective_names``."""

    ARTIFACT: ClassVar = contract.SWEEP

    parameter_values: np.ndarray = _f("parameter units", "the point's setting of each swept key (NaN: not set)")
    objective_values: np.ndarray = _f("objective units", "the point's value of each objective (NaN: failed)")
    feasible: np.ndarray = _f("-", "the point meets every constraint (bool)")
    failed: np.ndarray = _f("-", "the point's pipeline or numbers failed (bool)")
    on_pareto_front: np.ndarray = _f("-", "the point is on its controller's Pareto front (bool)")
    from_search: np.ndarray = _f("-", "the point was proposed by the search, not the initial design (bool)")
    controller_index: np.ndarray = _f("1", "index of the point's controller in sweep.controllers")


# --- robustness -----------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False, kw_only=True)
class RobustMarginRecord(NpzRecord):
    """One controller's robust stability mu over the parameter ranges (NPZ keys ``<controller>.<field>``)."""

    omega: np.ndarray = _f("rad/s", "frequency grid of the mixed (real parameter) mu")
    mu_upper: np.ndarray = _f("1", "mixed mu upper bound of the normalised parameter block")
    mu_lower: np.ndarray = _f("1", "mixed mu lower bound")


#: the mixed-mu controller's name in a robustness artifact (auvctl.stages.robustness_synthesis.MIXED)
MIXED_NAME = "mu_mixed"
#: the prefix of the mixed-mu synthesis problem's bounds in a robustness artifact
SYNTHESIS_GROUP = "synthesis"


@dataclass(frozen=True, eq=False, kw_only=True)
class MixedControllerRecord(NpzRecord):
    """The mixed-mu controller u = K(s) e of a robustness artifact (NPZ keys ``mu_mixed.<field>``), continuous."""

    K_A: np.ndarray = _f("1/s", "state matrix")
    K_B: np.ndarray = _f("1/s per rad", "input matrix (attitude error [rad])")
    K_C: np.ndarray = _f("rad of fin", "output matrix (fin angles [rad])")
    K_D: np.ndarray = _f("rad of fin per rad", "feed-through")


@dataclass(frozen=True, eq=False, kw_only=True)
class WorstGainRecord(NpzRecord):
    """One controller's worst-case gain of one channel (NPZ keys ``<controller>.<channel>.<field>``)."""

    omega: np.ndarray = _f("rad/s", "frequency grid")
    gain_upper: np.ndarray = _f("channel units", "guaranteed bound on the gain over the scaled ranges (mu upper bound)")


@dataclass(frozen=True, eq=False, kw_only=True)
class ParameterSetRunRecord(NpzRecord):
    """One controller's nonlinear run at one parameter set in one case
    (NPZ keys ``<controller>.<set>.<case>.<field>``)."""

    t: np.ndarray = _f("s", "time")
    x: np.ndarray = _f("m, rad, m/s, rad/s", "full vehicle state (n, 12)")
    references: np.ndarray = _f("rad", "attitude references (n, 3)")


@dataclass(frozen=True, eq=False, kw_only=True)
class RobustnessRecord(NpzRecord):
    """The arrays of a ``robustness`` artifact (:mod:`auvctl.stages.robustness`), per controller: the robust
    stability mu, the worst-case gains {channel: record} and the parameter-set runs {set: {case: record}}.
    Controller, channel and set names have no dots; a case name may."""

    ARTIFACT: ClassVar = contract.ROBUSTNESS

    margins: dict = field(default_factory=dict)
    gains: dict = field(default_factory=dict)
    runs: dict = field(default_factory=dict)
    #: {controller: RobustMarginRecord of its robust-performance mu over the ranges} (``<controller>.rp.<field>``)
    robust_performance: dict = field(default_factory=dict)
    #: the mixed-mu synthesis (robustness.synthesis): the mixed mu of ``mu_mixed`` on the synthesis problem
    #: (``synthesis.<field>``) and, when computed, of the complex-block mu design (``synthesis.complex.<field>``)
    synthesis: RobustMarginRecord | None = None
    synthesis_complex: RobustMarginRecord | None = None
    #: the mixed-mu controller's continuous state-space matrices (``mu_mixed.K_A`` .. ``K_D``), None without one
    mixed_controller: MixedControllerRecord | None = None

    def to_npz(self) -> dict:
        out = super().to_npz()
        if self.mixed_controller is not None:
            out.update(prefixed(f"{MIXED_NAME}.", self.mixed_controller))
        if self.synthesis is not None:
            out.update(prefixed(f"{SYNTHESIS_GROUP}.", self.synthesis))
        if self.synthesis_complex is not None:
            out.update(prefixed(f"{SYNTHESIS_GROUP}.complex.", self.synthesis_complex))
        for name, m in self.margins.items():
            out.update(prefixed(f"{name}.", m))
            if name in self.robust_performance:
                out.update(prefixed(f"{name}.rp.", self.robust_performance[name]))
            for ch, g in self.gains.get(name, {}).items():
                out.update(prefixed(f"{name}.{ch}.", g))
            for key, per in self.runs.get(name, {}).items():
                for case, r in per.items():
                    out.update(prefixed(f"{name}.{key}.{case}.", r))
        return out

    @classmethod
    def _extra_from_npz(cls, arrays, keys, path=None) -> dict:
        order = list(getattr(arrays, "files", None) or arrays.keys())
        margins = {p: from_prefixed(RobustMarginRecord, arrays, keys, p + ".", path)
                   for p in group_names(order, "mu_lower") if "." not in p and p != SYNTHESIS_GROUP}
        rp = {p[:-len(".rp")]: from_prefixed(RobustMarginRecord, arrays, keys, p + ".", path)
              for p in group_names(order, "mu_lower") if p.endswith(".rp") and p.count(".") == 1}
        syn = (from_prefixed(RobustMarginRecord, arrays, keys, f"{SYNTHESIS_GROUP}.", path)
               if f"{SYNTHESIS_GROUP}.mu_lower" in keys else None)
        syn_c = (from_prefixed(RobustMarginRecord, arrays, keys, f"{SYNTHESIS_GROUP}.complex.", path)
                 if f"{SYNTHESIS_GROUP}.complex.mu_lower" in keys else None)
        mixed = (from_prefixed(MixedControllerRecord, arrays, keys, f"{MIXED_NAME}.", path)
                 if f"{MIXED_NAME}.K_A" in keys else None)
        extra = {"robust_performance": rp, "synthesis": syn, "synthesis_complex": syn_c, "mixed_controller": mixed}
        gains: dict = {}
        for p in group_names(order, "gain_upper"):
            name, ch = p.split(".", 1)
            gains.setdefault(name, {})[ch] = from_prefixed(WorstGainRecord, arrays, keys, p + ".", path)
        runs: dict = {}
        for p in group_names(order, "references"):
            parts = p.split(".", 2)
            if len(parts) != 3:
                raise ArtifactError(f"{path}: array group {p!r} is not '<controller>.<set>.<case>'")
            name, key, case = parts
            runs.setdefault(name, {}).setdefault(key, {})[case] = from_prefixed(ParameterSetRunRecord, arrays, keys,
                                                                                p + ".", path)
        return {"margins": margins, "gains": gains, "runs": runs, **extra}
