"""The weights of the mu design, from the study spec (``design_mu.weights``), shared by ``design mu`` and ``analyze``.

Two options:

- ``study`` (default): ``design_mu.performance_bound`` on S_o and ``design_mu.control_bound``
  on M_o as written (the reference study's bounds, ``docs/method.md`` section 4).
- ``actuator_aware``: the bound on M_o derived from the fins' angle and rate limits (the
  smallest over the vehicle's fins) at the amplitude and rate of the reference scenario's
  ramps, rolling off from the servo bandwidth ``1 / simulate.actuator_time_constant``
  (:mod:`auvctl.design.actuator_weights`); a fin-bias channel at the plant input
  (``W_dist = fin_bias / amplitude``, so that S_o G is penalised and the slow plant poles
  are not cancelled); the S_o bound of ``performance_bound`` with its corner chosen by the
  rule of ``corner_rule`` (:mod:`auvctl.design.corner_search`), searched between
  ``corner_min`` and the corner of ``performance_bound``.

``design mu`` records the weights it used (:meth:`DesignWeights.summary`); ``analyze``
rebuilds them from that record (:func:`weights_from_summary`) so that its robust-performance
mu is the design's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from ..design import corner_search as cs
from ..design.actuator_weights import ActuatorBound, ActuatorEnvelope, actuator_control_bound, disturbance_level
from ..design.generalized_plant import mixed_sensitivity_plant, shift_imaginary_axis_poles
from ..design.weights import AsymptoteBound, diagonal_weight
from ..errors import DesignError, SpecError
from ..simulation.scenario import CHANNELS, Scenario, reference
from ..spec import Study

__all__ = ["DesignWeights", "analysis_grid", "bounds_from_spec", "design_weights", "weights_from_summary", "generalized_plant",
           "reference_envelope", "delivered_fin_demand", "DEMAND_TIME_STEP_S"]

#: time step of the linear fin-demand simulation of the corner rule [s] (the controllers' 100 Hz)
DEMAND_TIME_STEP_S = 0.01


@dataclass(frozen=True)
class DesignWeights:
    """The bounds of one mu design and how they were chosen.

    Attributes
    ----------
    option : str  ``study`` or ``actuator_aware``
    bound_S : AsymptoteBound  bound on each output's S_o
    bound_M : AsymptoteBound or ActuatorBound  bound on each fin's row of M_o
    dist_level : float or None  plant-input disturbance weight (W_dist = dist_level I), None: no channel
    envelope : ActuatorEnvelope or None
    derivation : dict  what the actuator-aware numbers came from (empty for ``study``)
    """

    option: str
    bound_S: AsymptoteBound
    bound_M: object
    dist_level: float | None
    envelope: ActuatorEnvelope | None = None
    derivation: dict | None = None

    def summary(self, spec_cfg: dict) -> dict:
        """The manifest entry (``design_mu.yaml`` ``weights``)."""
        b = self.bound_S
        perf = {"log10_corner_freq": math.log10(b.corner_freq), "level_db": b.level_db,
                "slope_db_per_decade": b.slope_db_per_decade, "floor_db": b.floor_db}
        if self.option != "study":  # the searched corner exactly (10^log10 loses the last bit)
            perf["corner_freq_rad_s"] = b.corner_freq
        out = {"option": self.option, "performance_bound": perf,
               "control_bound": spec_cfg["control_bound"], "integrator_shift_1_s": spec_cfg["integrator_shift"]}
        if self.option == "actuator_aware":
            env = self.envelope
            out["actuator_aware"] = {
                "control_bound": self.bound_M.to_dict(),
                "envelope": {"angle_limit_rad": env.angle_limit, "rate_limit_rad_s": env.rate_limit,
                             "amplitude_rad": env.amplitude, "rate_rad_s": env.rate},
                "disturbance_weight": self.dist_level,
                **(self.derivation or {})}
        return out


def analysis_grid(cfg) -> np.ndarray:
    """The analyze stage's frequency grid [rad/s] from the ``design_mu`` section (``analysis_frequency``)."""
    a = cfg["analysis_frequency"]
    return np.logspace(np.log10(a["min"]), np.log10(a["max"]), a["points"])


def bounds_from_spec(study: Study):
    """(performance bound on S_o, control bound on M_o) as AsymptoteBound, errors naming the key."""
    cfg = study.spec["design_mu"]
    out = []
    for key in ("performance_bound", "control_bound"):
        b = cfg[key]
        try:
            out.append(AsymptoteBound(10.0 ** b["log10_corner_freq"], b["level_db"],
                                      b["slope_db_per_decade"], b["floor_db"]))
        except DesignError as exc:
            raise DesignError(f"{study.path}: design_mu.{key}: {exc}") from exc
    return tuple(out)


def generalized_plant(G, bound_S, bound_M, shift=None, dist_level=None, *, uncertainty_channel=True):
    """The robust-performance plant (additive uncertainty on M_o, performance on S_o[, S_o G W_dist])."""
    Gs = shift_imaginary_axis_poles(G, shift) if shift else G
    Wp = diagonal_weight([bound_S.weight()] * G.noutputs, inputs="e", outputs="z_perf")
    Wu = diagonal_weight([bound_M.weight()] * G.ninputs, inputs="u", outputs="z_unc")
    Wd = None if not dist_level else control.ss([], [], [], dist_level * np.eye(G.ninputs))
    return mixed_sensitivity_plant(Gs, Wp, Wu, uncertainty_channel=uncertainty_channel, W_dist=Wd)


def _scenario(study: Study, name):
    sim = study.spec.get("simulate")
    key = "design_mu.actuator_aware.reference_scenario"
    if not sim or not sim.get("scenarios"):
        raise SpecError(study.path, "simulate.scenarios", "the scenarios whose references set the actuator-aware "
                        "bound (design_mu.weights: actuator_aware)", "nothing")
    scs = sim["scenarios"]
    if name is None:
        return scs[0]
    for sc in scs:
        if sc["name"] == name:
            return sc
    raise SpecError(study.path, key, f"one of the scenarios {', '.join(s['name'] for s in scs)}", name)


def reference_envelope(study: Study, sc: dict) -> tuple[float, float]:
    """(largest |amplitude| [rad], largest ramp rate [rad/s]) over the scenario's references (ramps only)."""
    amps, rates = [], []
    for ch, r in sc["references"].items():
        if r["kind"] != "ramp":
            raise SpecError(study.path, f"simulate.scenarios[{sc['name']}].references.{ch}.kind",
                            "ramp (the actuator-aware bound is derived for ramps of a given rate)", r["kind"])
        amps.append(abs(r["amplitude"]))
        rates.append(r["rate"])
    if not amps or max(amps) <= 0:
        raise SpecError(study.path, f"simulate.scenarios[{sc['name']}].references",
                        "at least one ramp with a nonzero amplitude", sc["references"])
    return max(amps), max(rates)


def _fin_limits(study: Study, G):
    """Angle [rad] and rate [rad/s] limit of each input of G (``delta_<fin>``), from the vehicle spec."""
    fins = {f"delta_{f['name']}": f for f in study.vehicle["fins"]}
    missing = [u for u in G.input_labels if u not in fins]
    if missing:
        raise SpecError(study.vehicle_path, "fins", f"a fin for every input of the linear model ({', '.join(missing)})",
                        ", ".join(f["name"] for f in study.vehicle["fins"]))
    ang = np.radians([fins[u]["max_angle_deg"] for u in G.input_labels])
    rate = np.radians([fins[u]["max_rate_deg_s"] for u in G.input_labels])
    if np.any(ang <= 0):
        raise SpecError(study.vehicle_path, "fins[].max_angle_deg", "> 0 for the actuator-aware bound",
                        float(np.degrees(ang.min())))
    return ang, rate


def _demand_function(study: Study, G, sc: dict):
    """``K -> FinDemand`` of the linear loop with the servo for the scenario's references."""
    ang, rlim = _fin_limits(study, G)
    tau = study.spec["simulate"]["actuator_time_constant"]
    scen = Scenario(name=sc["name"], duration=sc["duration"],
                    references={ch: {k: v for k, v in r.items() if v is not None}
                                for ch, r in sc["references"].items()})
    t = np.arange(0.0, sc["duration"] + 0.5 * DEMAND_TIME_STEP_S, DEMAND_TIME_STEP_S)
    r_all, _ = reference(scen, t)
    order = [CHANNELS.index(lab) for lab in G.output_labels]
    refs = r_all[:, order].T

    def demand(K):
        return cs.fin_demand(G, K, refs, t, servo_time_constant=tau, angle_limits=ang, rate_limits=rlim)
    return demand


def delivered_fin_demand(study: Study, G, K) -> dict | None:
    """Linear fin demand of the delivered controller ``K`` for the reference scenario (actuator_aware only)."""
    cfg = study.spec["design_mu"]
    if cfg["weights"] != "actuator_aware":
        return None
    sc = _scenario(study, cfg["actuator_aware"]["reference_scenario"])
    d = _demand_function(study, G, sc)(K)
    return {"scenario": sc["name"], "fin_angle_ratio": d.angle_ratio, "fin_rate_ratio": d.rate_ratio,
            "peak_fin_deg": math.degrees(d.peak_angle), "peak_fin_rate_deg_s": math.degrees(d.peak_rate),
            "linear_iae_rad_s": d.iae.tolist(),
            "definition": "the delivered controller on the linear model with the fin servo, no fin limits; "
                          "ratios are peak / limit over the fins"}


def design_weights(study: Study, G, progress=None) -> DesignWeights:
    """The weights the spec asks for; for ``actuator_aware`` this runs the corner search (a few seconds)."""
    say = progress or (lambda msg: None)
    cfg = study.spec["design_mu"]
    bound_S, bound_M = bounds_from_spec(study)
    if cfg["weights"] == "study":
        return DesignWeights("study", bound_S, bound_M, None)
    aa = cfg["actuator_aware"]
    sc = _scenario(study, aa["reference_scenario"])
    amplitude, rate = reference_envelope(study, sc)
    ang, rlim = _fin_limits(study, G)
    tau = study.spec["simulate"]["actuator_time_constant"]
    env = ActuatorEnvelope(float(ang.min()), float(rlim.min()), amplitude, rate)
    try:
        bM = actuator_control_bound(env, servo_time_constant=tau, angle_margin=aa["angle_margin"],
                                    rate_margin=aa["rate_margin"], rolloff_factor=aa["rolloff_factor"],
                                    rolloff_order=aa["rolloff_order"], floor_db=aa["floor_db"])
    except DesignError as exc:
        raise DesignError(f"{study.path}: design_mu.actuator_aware: {exc}") from exc
    dist = disturbance_level(math.radians(aa["fin_bias_deg"]), amplitude) if aa["fin_bias_deg"] > 0 else None
    shift = cfg["integrator_shift"]

    def stacked(w):
        bS = AsymptoteBound(w, bound_S.level_db, bound_S.slope_db_per_decade, bound_S.floor_db)
        return generalized_plant(G, bS, bM, shift, dist, uncertainty_channel=False)

    demand = _demand_function(study, G, sc)
    lo, hi = aa["corner_min"], bound_S.corner_freq
    if lo >= hi:
        raise SpecError(study.path, "design_mu.actuator_aware.corner_min",
                        f"< the corner of design_mu.performance_bound ({hi:.4g} rad/s)", lo)
    search = cs.search_corner(stacked, rule=aa["corner_rule"], lo=lo, hi=hi, rel_tol=aa["corner_tolerance"],
                              demand=demand, demand_margin=aa["demand_margin"],
                              rate_demand_margin=aa["rate_demand_margin"])
    corner = search.corner
    bS = AsymptoteBound(corner, bound_S.level_db, bound_S.slope_db_per_decade, bound_S.floor_db)
    P_stacked = stacked(corner)
    sub = cs.subproblem_gammas(P_stacked)
    best = [p for p in search.points if p.passed and p.corner == corner]
    say(f"actuator-aware weights: M_o bound {bM.angle_level:.3g} -> {bM.rate_level:.3g} rad/rad, roll-off from "
        f"{bM.rolloff_freq:.3g} rad/s; S_o corner {corner:.4g} rad/s by the {search.rule} rule "
        f"({len(search.points)} syntheses); gammas {', '.join(f'{k} {v:.3g}' for k, v in sub.items())}")
    derivation = {
        "reference_scenario": sc["name"], "servo_time_constant_s": tau,
        "margins": {"angle": aa["angle_margin"], "rate": aa["rate_margin"], "demand": aa["demand_margin"],
                    "rate_demand": aa["demand_margin"] if aa["rate_demand_margin"] is None
                    else aa["rate_demand_margin"]},
        "fin_bias_rad": math.radians(aa["fin_bias_deg"]),
        "corner_rule": search.rule, "corner_rad_s": corner, "corner_at_upper_limit": search.at_upper_limit,
        "corner_bracket_rad_s": [lo, hi],
        "corner_points": [{"corner_rad_s": p.corner, "gamma": p.gamma, "fin_angle_ratio": p.angle_ratio,
                           "fin_rate_ratio": p.rate_ratio, "passed": p.passed} for p in search.points],
        "corner_fin_demand": None if not best else {"fin_angle_ratio": best[0].angle_ratio,
                                                    "fin_rate_ratio": best[0].rate_ratio},
        "subproblem_gammas": sub,
        "subproblem_definition": ("optimal H-infinity gamma of the stacked problem [W_perf S_o, W_perf S_o G W_dist; "
                                  "W_unc M_o, W_unc T_i W_dist] at the chosen corner with only the named bounds "
                                  f"active (the others scaled by {cs.EPS_WEIGHT:g}): S = W_perf S_o, KS = W_unc M_o, "
                                  "SoG = W_perf S_o G W_dist"),
    }
    return DesignWeights("actuator_aware", bS, bM, dist, env, derivation)


def weights_from_summary(w: dict) -> DesignWeights:
    """Rebuild the weights a ``design mu`` manifest recorded (its ``weights`` entry)."""
    p = w["performance_bound"]
    corner = float(p["corner_freq_rad_s"]) if "corner_freq_rad_s" in p else 10.0 ** float(p["log10_corner_freq"])
    bS = AsymptoteBound(corner, float(p["level_db"]),
                        float(p["slope_db_per_decade"]), float(p["floor_db"]))
    if w.get("option", "study") == "study":
        c = w["control_bound"]
        bM = AsymptoteBound(10.0 ** float(c["log10_corner_freq"]), float(c["level_db"]),
                            float(c["slope_db_per_decade"]), float(c["floor_db"]))
        return DesignWeights("study", bS, bM, None)
    aa = w["actuator_aware"]
    e = aa["envelope"]
    env = ActuatorEnvelope(e["angle_limit_rad"], e["rate_limit_rad_s"], e["amplitude_rad"], e["rate_rad_s"])
    dist = aa.get("disturbance_weight")
    rest = {k: v for k, v in aa.items() if k not in ("control_bound", "envelope", "disturbance_weight")}
    return DesignWeights("actuator_aware", bS, ActuatorBound.from_dict(aa["control_bound"]),
                         None if dist is None else float(dist), env, rest)
