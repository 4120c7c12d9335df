"""The SMC-vs-mu comparison: one rule applied to every row, and the study's conclusions checked.

method.md section 5 lists the study's conclusions, "which auvctl must let a user
test rather than assume". :func:`compare` gathers the numbers the other stages
wrote (design, analysis, simulation summaries: plain dicts read from their
artifacts) and derives every row and verdict from them; the ``compare`` stage
stores the result, with its inputs and its rule, in ``compare.yaml`` and the
report only formats it.

The rule (:func:`better`), the same for every row: two values differ when

    |a - b| > max(band * max(|a|, |b|), resolution)

with ``band`` = :data:`EQUAL_BAND` (5 %) and ``resolution`` the measurement's own
resolution: 0 for computed quantities, and for the working range the width of
the wider of the two bisection brackets (so ranges whose brackets overlap are
always equal). The better value is the smaller one (the larger one for margins
and ranges); values that do not differ are called equal.

The cases are recognised by content: A = the nominal case (no noise, no output
uncertainty, no current, no hull perturbation) with the smallest amplitude,
B = the nominal case with the largest, C = the first case with noise or output
uncertainty. Verdicts: ``holds``, ``partly holds``, ``does not hold``,
``not tested here``; each comes with its rule, its evidence and a headline (one
sentence: who wins, by how much, and why).

The classical baseline (``lqr``: LQI state feedback with the SMC's Kalman estimator,
``design lqr``), when the analysis or the simulation has it, is a reference column:
each row shows its value (``Row.baseline``) but judges only SMC against mu, and no
verdict uses it. One sentence (``Comparison.baseline``, also the last finding) places
SMC and mu beside it by the same rule: case A tracking, the fin-bias recovery and the
working range.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from .artifacts import fval
from .errors import ArtifactError
from .result_summaries import AnalyzedControllerSummary
from .simulation.metrics import channel_summary
from .simulation.scenario import CHANNELS, final_reference, measurement_floor

__all__ = ["EQUAL_BAND", "VERDICTS", "LIMIT_OCCUPANCY_NOTABLE", "BASELINE", "Row", "Conclusion", "Comparison", "better",
           "bracket_resolution", "case_roles", "gather", "judge", "compare",
           "fval"]

#: relative difference below which two values count as equal (the study's numbers are compared at 5 %)
EQUAL_BAND = 0.05
VERDICTS = ("holds", "partly holds", "does not hold", "not tested here")
#: a fin limit occupied for more than this fraction of a run is named as a cause in the headlines
LIMIT_OCCUPANCY_NOTABLE = 0.01
#: working-range criteria when the run has no range search (the range search's own defaults)
_TOLERANCE, _SATURATION = 0.1, 0.2
_FAILED_STOP = ("failed", "unstable", "time limit")
_LABEL = {"smc": "SMC", "mu": "mu", "lqr": "the LQI baseline"}
#: the classical baseline's controller name (design lqr): a reference column, never judged
BASELINE = "lqr"


def _label(c: str | None) -> str:
    return _LABEL.get(c, str(c))


def better(smc, mu, higher_is_better: bool = False, band: float = EQUAL_BAND, resolution: float = 0.0) -> str | None:
    """'smc' or 'mu' (the better one), 'equal' (they do not differ by the rule), None if a value is missing.

    >>> better(0.177, 0.236)
    'smc'
    >>> better(0.8406, 0.8227, higher_is_better=True)
    'equal'
    """
    a, b = fval(smc), fval(mu)
    if math.isnan(a) or math.isnan(b):
        return None
    if higher_is_better:
        a, b = -a, -b
    if a == b:
        return "equal"
    if math.isinf(a) or math.isinf(b):
        return "smc" if a < b else "mu"
    if abs(a - b) > max(band * max(abs(a), abs(b)), fval(resolution) if resolution else 0.0):
        return "smc" if a < b else "mu"
    return "equal"


def bracket_resolution(ranges: dict) -> float:
    """Resolution of a working-range comparison: the width of the wider bisection bracket [rad].

    A range without an upper end (the maximum amplitude passed) or without a lower end (even the
    minimum failed) has no bracket; its width counts as 0.
    """
    widths = [fval(r["smallest_failing"]) - fval(r["largest_passing"]) for r in ranges.values()
              if r["largest_passing"] is not None and r["smallest_failing"] is not None]
    return max(widths, default=0.0)


# --- scenario content ------------------------------------------------------------------------

def _nominal(p: dict) -> bool:
    D = np.asarray(p.get("output_uncertainty") or np.zeros((3, 3)), float)
    return (fval(p.get("noise_power", 0.0)) == 0.0 and not np.any(D) and not p.get("perturbations")
            and not any(abs(fval(v)) > 0 for v in p.get("current") or []))


def case_roles(params: dict) -> dict:
    """{'A': name or None, 'B': ..., 'C': ...} from the scenarios' content (module docstring)."""
    nominal = sorted((float(np.max(np.abs(final_reference(p["references"])))), n)
                     for n, p in params.items() if _nominal(p))
    roles = {"A": nominal[0][1] if nominal else None, "B": None, "C": None}
    if len(nominal) > 1 and nominal[-1][0] > nominal[0][0] * (1 + 1e-9):
        roles["B"] = nominal[-1][1]
    for n, p in params.items():
        D = np.asarray(p.get("output_uncertainty") or np.zeros((3, 3)), float)
        if fval(p.get("noise_power", 0.0)) > 0 or np.any(D):
            roles["C"] = n
            break
    return roles


# --- gathering the numbers --------------------------------------------------------------------

def _run_numbers(r: dict) -> dict:
    """The numbers of one run (a simulate summary entry) the comparison uses."""
    ch, fins = r["channels"], r.get("fins") or {}
    cs = channel_summary(r)   # the one definition of the summed IAE, the peak and the overshoot over the channels
    return {
        "status": r.get("status", "completed"),
        "iae_sum": cs["iae_sum"],
        "peak_max": cs["peak_error_max"],
        "coupling_max": max((fval(m["cross_coupling_peak"]) for m in ch.values()
                             if math.isfinite(fval(m["cross_coupling_peak"]))), default=math.nan),
        "sse": [fval(ch[k]["steady_state_error"]) if k in ch else math.nan for k in CHANNELS],
        "settling_max": max(fval(m["settling_time"]) for m in ch.values()),
        "overshoot_max": cs["overshoot_max_pct"],
        "fin_rate_rms": fval(fins.get("rate_rms_deg_s")),
        "fin_rate_peak": fval(fins.get("peak_rate_deg_s")),
        "fin_peak": fval(fins.get("peak_deg")),
        "chatter": fval(fins.get("chattering_reversals_per_s")),
        "chatter_max": fval(fins.get("max_reversals_per_s", fins.get("chattering_reversals_per_s"))),
        "angle_limit": fval(fins.get("angle_limit_fraction", fins.get("time_saturated_fraction"))),
        "rate_limit": fval(fins.get("rate_limit_fraction")),
    }


def _case_numbers(results: dict, params: dict) -> dict:
    floor = measurement_floor(params)
    out = {"amplitude": float(np.max(np.abs(final_reference(params["references"])))),
           "floor": None if floor is None else [float(v) for v in floor], "results": {}, "linear": {}}
    for c, r in results.items():
        out["results"][c] = _run_numbers(r)
        if r.get("linear"):
            out["linear"][c] = _run_numbers(r["linear"])
    return out


def _smc_knobs(cfg: dict) -> list:
    surface = (("Q_diagonal", len(cfg.get("Q_diagonal") or [])) if cfg.get("surface", "lqr") == "lqr"
               else ("sliding_poles", len(cfg.get("sliding_poles") or [])))
    est = cfg.get("estimator") or {}
    knobs = [list(surface), ["phi_lambda", 1], ["rho", 1], ["delta", 1],
             ["estimator W_diagonal", len(est.get("W_diagonal") or [])],
             ["estimator V_diagonal", len(est.get("V_diagonal") or [])]]
    integral = cfg.get("integral_action") or {}
    if integral.get("enabled"):
        knobs.append(["integral_action Q_diagonal", len(integral.get("Q_diagonal") or [])])
    return knobs


def _never_is_inf(v) -> float:
    x = fval(v)
    return math.inf if math.isnan(x) else x


def _input_side(a: dict) -> dict | None:
    side = a.get("input_side")
    if not side:
        return None
    bias = side.get("fin_bias") or {}
    errors = bias.get("error_at_s") or {}
    last = max(errors, key=fval, default=None)
    err = [fval(v) for v in errors[last]] if last is not None else [math.nan] * 3
    within = bias.get("time_within_0p01_rad_s")
    return {"bias_fins": bias.get("fins"), "bias_deg": fval(bias.get("magnitude_deg")),
            "horizon_s": fval(last), "bias_error_max": max((abs(v) for v in err), default=math.nan),
            "bias_error": err,
            # NaN in the artifact means "never within the band over the horizon": infinitely late
            "bias_time_within": _never_is_inf(max(within) if isinstance(within, list) else within),
            "slow_tail": bool(side.get("slow_tail")),
            "cancellations": len(side.get("near_cancellations") or [])}


def gather(smc: dict, mu: dict, analysis: dict | None = None, simulation: dict | None = None) -> dict:
    """Every number the comparison uses, as one plain dict.

    Parameters
    ----------
    smc, mu : dict
        Manifests (``{"provenance": ..., "summary": ...}``) of design_smc and design_mu.
    analysis, simulation : dict or None
        Manifests of analyze and simulate, when present.
    """
    smc_s, mu_s = smc["summary"], mu["summary"]
    smc_cfg = smc["provenance"]["parameters"]["design_smc"]
    data = {
        "effort": {
            "smc": {"order": int(smc_s["n_states"]) + int(smc_s.get("n_integrators") or 0),
                    "knobs": _smc_knobs(smc_cfg),
                    "estimator_states": int(smc_s["n_states"]) if "estimator" in smc_s else 0,
                    "measurements": len((smc_cfg.get("estimator") or {}).get("V_diagonal") or CHANNELS),
                    "design_time_s": smc_s.get("design_time_s")},
            "mu": {"order": int(mu_s["controller_order"]),
                   "knobs": [["performance_bound (S_o)", 4], ["control_bound (M_o)", 4]],
                   "iterations": len(mu_s["iterations"]), "best_iteration": mu_s["best_iteration"],
                   "first_peak": fval(mu_s["iterations"][0]["mu_upper_bound_peak"]) if mu_s["iterations"]
                   else math.nan,
                   "stop_reason": mu_s["stop_reason"], "design_time_s": fval(mu_s["synthesis_time_s"]),
                   "stable": bool(mu_s["verification"]["closed_loop_stable"]),
                   "rp_upper": fval(mu_s["mu_true_plant"]["mu_upper_bound_peak"]),
                   "rp_lower": fval(mu_s["mu_true_plant"]["mu_lower_bound_peak"]),
                   "s_corner": 10.0 ** fval(mu_s["weights"]["performance_bound"]["log10_corner_freq"])},
        },
        "robust": None, "input_side": None, "cases": None, "roles": {"A": None, "B": None, "C": None},
        "range": None, "range_scenario": None, "fin_limits": None,
        "criteria": {"tolerance": _TOLERANCE, "saturation_limit": _SATURATION},
    }
    if analysis is not None:
        data["robust"], data["input_side"] = {}, {}
        for c, a in analysis["summary"]["controllers"].items():
            r = AnalyzedControllerSummary.from_dict(a, f"analyze.yaml: summary.controllers.{c}")
            rp, mimo, lm = r.robust_performance, r.multivariable_disk_margin, r.loop_margins
            data["robust"][c] = {
                "stable": r.closed_loop_stable, "np": r.nominal_performance.value, "rs": r.robust_stability.value,
                "rp_upper": math.nan if rp is None else rp.mu_upper_bound_peak,
                "rp_lower": math.nan if rp is None else rp.mu_lower_bound_peak,
                "mimo_alpha_upper": mimo.alpha_guaranteed_from_mu_upper_bound,
                "mimo_alpha_lower": mimo.alpha_destabilising_from_mu_lower_bound,
                "min_disk": min(m.disk_margin for m in lm),
                "min_gm_db": min(fval(m.gain_margin_db) for m in lm),
                "min_pm": min(m.phase_margin_deg for m in lm),
                "crossover": [m.crossover_rad_s for m in lm]}
            side = _input_side(a)
            if side is not None:
                data["input_side"][c] = side
        data["input_side"] = data["input_side"] or None
        base = analysis["summary"]["controllers"].get(BASELINE)
        if base is not None:  # the baseline's design effort that the analysis records
            data["effort"][BASELINE] = {"order": int(base["order"])}
    if simulation is not None:
        params = {sc["name"]: sc for sc in simulation["provenance"]["parameters"]["simulate"]["scenarios"]}
        cases = simulation["summary"]["cases"]
        data["cases"] = {n: _case_numbers(r, params[n]) for n, r in cases.items() if r}
        fins = simulation["summary"].get("settings", {}).get("fins") or []
        if fins:  # the smallest limits of any fin [deg, deg/s]
            data["fin_limits"] = {"angle_deg": min(fval(f["max_angle_deg"]) for f in fins),
                                  "rate_deg_s": min(fval(f["max_rate_deg_s"]) for f in fins)}
        data["roles"] = case_roles({n: params[n] for n in data["cases"]})
        rs = simulation["summary"].get("range_search")
        if rs:
            data["range"] = {}
            for c, r in rs["results"].items():
                probes = r.get("probes") or []
                fail = r["smallest_failing_amplitude_rad"]
                why = next((p["reason"] for p in probes if fail is not None and fval(p["amplitude"]) == fval(fail)),
                           None)
                data["range"][c] = {
                    "largest_passing": None if r["largest_passing_amplitude_rad"] is None
                    else fval(r["largest_passing_amplitude_rad"]),
                    "smallest_failing": None if fail is None else fval(fail), "failing_reason": why}
            data["range_scenario"] = rs["scenario"]
            data["criteria"] = {"tolerance": fval(rs["criteria"]["tolerance"]),
                                "saturation_limit": fval(rs["criteria"]["saturation_limit"])}
    return data


# --- results -----------------------------------------------------------------------------------

@dataclass(frozen=True)
class Row:
    """One compared quantity: the values, the rule's inputs and its outcome."""

    group: str
    label: str
    unit: str
    smc: object
    mu: object
    higher_is_better: bool = False
    resolution: float = 0.0
    judged: bool = True
    winner: str | None = None
    #: the classical baseline's value (a reference: not judged, not part of the conclusions); None without it
    baseline: object = None


@dataclass(frozen=True)
class Conclusion:
    """A conclusion of the study with its verdict, rule, evidence and one-sentence headline.

    ``evidence`` items are strings; an item that quotes mu values is a dict
    ``{"text": "... {0} ...", "mu": [[value, "upper" | "lower"], ...]}`` so a reader can mark each
    mu number with its bound.
    """

    key: str
    claim: str
    verdict: str
    rule: str
    headline: str
    evidence: tuple


@dataclass(frozen=True)
class Comparison:
    """The whole comparison (stored by the ``compare`` stage)."""

    rule: str
    equal_band: float
    rows: tuple
    conclusions: tuple
    findings: tuple
    saturation: tuple
    inputs: dict
    #: the classical baseline placed beside SMC and mu (``controller``, ``label``, ``headline``); None without it
    baseline: dict | None = None

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict, where: str = "compare.yaml") -> "Comparison":
        """The comparison of a ``compare`` summary (:meth:`to_dict`'s form); ArtifactError naming a missing key.
        Row values (numbers, text such as ``"never"``, None) and the saturation rows, inputs and baseline are
        kept as stored."""
        rows = tuple(Row(**_fields(Row, r, f"{where}: rows[{k}]")) for k, r in enumerate(_key(d, "rows", where)))
        concl = tuple(Conclusion(**{**_fields(Conclusion, c, f"{where}: conclusions[{k}]"),
                                    "evidence": tuple(_key(c, "evidence", f"{where}: conclusions[{k}]"))})
                      for k, c in enumerate(_key(d, "conclusions", where)))
        return cls(rule=str(_key(d, "rule", where)), equal_band=fval(_key(d, "equal_band", where)), rows=rows,
                   conclusions=concl, findings=tuple(str(f) for f in _key(d, "findings", where)),
                   saturation=tuple(dict(r) for r in _key(d, "saturation", where)),
                   inputs=_key(d, "inputs", where), baseline=d.get("baseline"))


def _key(d, key: str, where: str):
    try:
        return d[key]
    except (KeyError, TypeError):
        raise ArtifactError(f"{where}: expected the key {key!r} (written by another auvctl version?); "
                            f"rerun the compare stage") from None


def _fields(cls, d: dict, where: str) -> dict:
    """{field: d[field]} of every field of the dataclass ``cls``, values as stored."""
    return {f.name: _key(d, f.name, where) for f in fields(cls)}


def _rule_text(band: float) -> str:
    return (f"two values differ when |a - b| > max({band:g} x max(|a|, |b|), resolution); resolution is 0 for "
            "computed quantities and the width of the wider bisection bracket for the working range (so "
            "overlapping brackets are equal); the better value is the smaller one (the larger one for margins "
            "and ranges); values that do not differ are equal")


def _row(group, label, unit, smc, mu, band, higher=False, judge=True, resolution=0.0, baseline=None) -> Row:
    w = better(smc, mu, higher, band, resolution) if judge else None
    clean = lambda v: v if isinstance(v, str) or v is None else (None if math.isnan(fval(v)) else fval(v))
    return Row(group, label, unit, clean(smc), clean(mu), higher, float(resolution), judge, w, clean(baseline))


def _case(data, role):
    name = data["roles"].get(role)
    if not name or not data["cases"]:
        return None, None
    case = data["cases"][name]
    if not {"smc", "mu"} <= set(case["results"]):
        return None, None
    return name, case


def _base(part: dict | None, key=None):
    """The baseline's entry of ``part`` (or its value ``key``); None when the run has no baseline."""
    b = (part or {}).get(BASELINE)
    if b is None or key is None:
        return b
    return b.get(key) if isinstance(b, dict) else None


def _cases_with_both(data: dict):
    """(name, case, SMC numbers, mu numbers, baseline numbers or {}) of cases A, B, C that ran both designs."""
    for role in ("A", "B", "C"):
        name, case = _case(data, role)
        if case is not None:
            yield name, case, case["results"]["smc"], case["results"]["mu"], _base(case["results"]) or {}


def _rows(data: dict, band: float) -> list[Row]:
    rows = []
    g = "Tracking on the nonlinear vehicle"
    for name, case, s, m, b in _cases_with_both(data):
        tag = f"case {name} ({case['amplitude']:g} rad)"
        rows += [_row(g, f"{tag}: sum of IAE over the channels", "rad s", s["iae_sum"], m["iae_sum"], band,
                      baseline=b.get("iae_sum")),
                 _row(g, f"{tag}: worst peak error", "rad", s["peak_max"], m["peak_max"], band,
                      baseline=b.get("peak_max")),
                 _row(g, f"{tag}: largest cross-coupling peak", "rad", s["coupling_max"], m["coupling_max"], band,
                      baseline=b.get("coupling_max")),
                 _row(g, f"{tag}: largest overshoot", "%", s["overshoot_max"], m["overshoot_max"], band,
                      baseline=b.get("overshoot_max"))]
        lin = case["linear"]
        if {"smc", "mu"} <= set(lin):
            bl = _base(lin) or {}
            rows += [_row(g, f"{tag}: sum of IAE, linear plant without fin limits", "rad s",
                          lin["smc"]["iae_sum"], lin["mu"]["iae_sum"], band, baseline=bl.get("iae_sum")),
                     _row(g, f"{tag}: largest overshoot, linear plant without fin limits", "%",
                          lin["smc"]["overshoot_max"], lin["mu"]["overshoot_max"], band,
                          baseline=bl.get("overshoot_max"))]
    g = "Fin usage on the nonlinear vehicle"
    pct = lambda v: None if v is None else 100 * v
    for name, case, s, m, b in _cases_with_both(data):
        tag = f"case {name}"
        rows += [_row(g, f"{tag}: time with a fin at its angle limit", "%", 100 * s["angle_limit"],
                      100 * m["angle_limit"], band, baseline=pct(b.get("angle_limit"))),
                 _row(g, f"{tag}: time with a fin at its rate limit", "%", 100 * s["rate_limit"],
                      100 * m["rate_limit"], band, baseline=pct(b.get("rate_limit"))),
                 _row(g, f"{tag}: fin rate RMS", "deg/s", s["fin_rate_rms"], m["fin_rate_rms"], band,
                      baseline=b.get("fin_rate_rms")),
                 _row(g, f"{tag}: chattering (reversals of the fin command)", "1/s", s["chatter"], m["chatter"], band,
                      baseline=b.get("chatter"))]
    rng = data["range"]
    if rng and {"smc", "mu"} <= set(rng):
        g = "Working range"
        s, m = rng["smc"], rng["mu"]
        b = _base(rng) or {}
        res = bracket_resolution({"smc": s, "mu": m})
        rows += [_row(g, "largest passing ramp amplitude", "rad", s["largest_passing"], m["largest_passing"], band,
                      higher=True, resolution=res, baseline=b.get("largest_passing")),
                 _row(g, "smallest failing ramp amplitude", "rad", s["smallest_failing"], m["smallest_failing"], band,
                      judge=False, baseline=b.get("smallest_failing"))]
    rob = data["robust"]
    if rob and {"smc", "mu"} <= set(rob):
        g = "Robustness (linear model; SMC as its small-signal equivalent)"
        s, m = rob["smc"], rob["mu"]
        b = _base(rob) or {}
        rows += [
            _row(g, "nominal performance sup sigma_max(W_perf S_o) (< 1: met)", "-", s["np"], m["np"], band,
                 baseline=b.get("np")),
            _row(g, "robust stability sup sigma_max(W_unc K S_o) = mu, single full block (mu upper bound = mu "
                    "lower bound)", "-", s["rs"], m["rs"], band, baseline=b.get("rs")),
            _row(g, "robust performance: mu upper bound peak", "-", s["rp_upper"], m["rp_upper"], band,
                 baseline=b.get("rp_upper")),
            _row(g, "robust performance: mu lower bound peak", "-", s["rp_lower"], m["rp_lower"], band,
                 baseline=b.get("rp_lower")),
            _row(g, "multivariable disk margin guaranteed (1 / mu upper bound)", "-", s["mimo_alpha_upper"],
                 m["mimo_alpha_upper"], band, higher=True, baseline=b.get("mimo_alpha_upper")),
            _row(g, "multivariable disk margin destabilising (1 / mu lower bound)", "-", s["mimo_alpha_lower"],
                 m["mimo_alpha_lower"], band, higher=True, baseline=b.get("mimo_alpha_lower")),
            _row(g, "smallest loop-at-a-time disk margin", "-", s["min_disk"], m["min_disk"], band, higher=True,
                 baseline=b.get("min_disk")),
            _row(g, "smallest loop-at-a-time gain margin", "dB", s["min_gm_db"], m["min_gm_db"], band, higher=True,
                 baseline=b.get("min_gm_db")),
            _row(g, "smallest loop-at-a-time phase margin", "deg", s["min_pm"], m["min_pm"], band, higher=True,
                 baseline=b.get("min_pm"))]
    side = data["input_side"]
    if side and {"smc", "mu"} <= set(side):
        g = "Input disturbance (linear model)"
        s, m = side["smc"], side["mu"]
        b = _base(side)
        rows += [_row(g, f"largest attitude error {s['horizon_s']:g} s after a constant {s['bias_deg']:g} deg "
                         f"fin bias ({', '.join(s['bias_fins'] or [])})", "rad", s["bias_error_max"],
                      m["bias_error_max"], band, baseline=None if b is None else b["bias_error_max"]),
                 _row(g, "time until every attitude error stays within 0.01 rad (inf: never within the horizon)",
                      "s", s["bias_time_within"], m["bias_time_within"], band,
                      baseline=None if b is None else b["bias_time_within"]),
                 _row(g, "slow closed-loop tail visible from the fins (flagged)", "", "yes" if s["slow_tail"] else "no",
                      "yes" if m["slow_tail"] else "no", band, judge=False,
                      baseline=None if b is None else ("yes" if b["slow_tail"] else "no"))]
    g = "Design effort"
    s, m = data["effort"]["smc"], data["effort"]["mu"]
    b = data["effort"].get(BASELINE)
    rows += [
        _row(g, "controller order (SMC: estimator states of the law and its integrators)", "states", float(s["order"]),
             float(m["order"]), band, baseline=None if b is None else float(b["order"])),
        _row(g, "design / synthesis time", "s", s["design_time_s"] if s["design_time_s"] is not None
             else "not recorded", m["design_time_s"], band, judge=False),
        _row(g, "tuning knobs: groups", "-", float(len(s["knobs"])), float(len(m["knobs"])), band),
        _row(g, "tuning knobs: numbers to choose", "-", float(sum(n for _, n in s["knobs"])),
             float(sum(n for _, n in m["knobs"])), band),
        _row(g, "needs a state estimator", "", "yes" if s["estimator_states"] else "no", "no (output feedback)", band,
             judge=False, baseline=None if b is None else "yes (the SMC's Kalman estimator)")]
    return rows


# --- verdicts ----------------------------------------------------------------------------------

def _combine(parts: list) -> str:
    tested = [p for p in parts if p is not None]
    if not tested:
        return "not tested here"
    if all(tested):
        return "holds"
    if not any(tested):
        return "does not hold"
    return "partly holds"


def _pct(a, b) -> str:
    """How much larger the larger of a and b is, in % of the smaller."""
    a, b = fval(a), fval(b)
    lo, hi = min(abs(a), abs(b)), max(abs(a), abs(b))
    return "n/a" if lo == 0 or not math.isfinite(hi) else f"{100 * (hi - lo) / lo:.0f} %"


def _who(result, what, band) -> str:
    if result is None:
        return "not comparable"
    if result == "equal":
        return f"neither {what} (by the rule: within {100 * band:g} %)"
    return f"{_label(result)} {what}"


def _fmt_pair(label, smc, mu, unit, spec=".4g"):
    return f"{label}: SMC {format(fval(smc), spec)} {unit}, mu {format(fval(mu), spec)} {unit}"


def _limits_text(case, limits=None) -> str | None:
    """'a fin at its rate limit SMC 10 %, mu 27 % of the time' when a limit is notably occupied, and what the
    linear loops would need of the fins when that exceeds the limits; else None."""
    s, m = case["results"]["smc"], case["results"]["mu"]
    parts = []
    for key, what in (("rate_limit", "rate"), ("angle_limit", "angle")):
        a, b = fval(s[key]), fval(m[key])
        if max(a, b) > LIMIT_OCCUPANCY_NOTABLE:
            parts.append(f"a fin at its {what} limit SMC {100 * a:.0f} %, mu {100 * b:.0f} % of the time")
    lin = case["linear"]
    if limits and {"smc", "mu"} <= set(lin):
        need = {c: (lin[c]["fin_peak"], lin[c]["fin_rate_peak"]) for c in ("smc", "mu")}
        over = [c for c, (a, r) in need.items() if a > limits["angle_deg"] or r > limits["rate_deg_s"]]
        if over:
            parts.append("without limits the loops would need " + ", ".join(
                f"{_label(c)} {need[c][0]:.0f} deg and {need[c][1]:.0f} deg/s" for c in ("smc", "mu"))
                + f" of fin (limits {limits['angle_deg']:g} deg, {limits['rate_deg_s']:g} deg/s)")
    return "; ".join(parts) or None


def _linear_why(case, key, band) -> str | None:
    """What the linear prediction says about a nonlinear difference (None without a linear run)."""
    lin = case["linear"]
    if not {"smc", "mu"} <= set(lin):
        return None
    nl = better(case["results"]["smc"][key], case["results"]["mu"][key], band=band)
    li = better(lin["smc"][key], lin["mu"][key], band=band)
    pair = f"SMC {lin['smc'][key]:.3g}, mu {lin['mu'][key]:.3g}"
    if li == nl:
        return f"the linear loops without fin limits rank them the same way ({pair})"
    return (f"the linear loops without fin limits rank them {'as equal' if li == 'equal' else 'the other way'} "
            f"({pair}): the fin limits decide")


def _conclusion_a(data, band):
    name, case = _case(data, "A")
    claim = "Near the operating point the mu controller decouples the channels and tracks better than SMC."
    rule = ("holds when mu is better, by the rule, in both the sum of IAE and the largest cross-coupling peak of "
            "case A; partly when in one of them")
    if case is None:
        return Conclusion("a", claim, "not tested here", rule, "(a) not tested here: no nominal small-amplitude "
                          "case with both controllers.", ("no nominal small-amplitude case (A) with both controllers",))
    s, m = case["results"]["smc"], case["results"]["mu"]
    amp = case["amplitude"]
    completed = s["status"] == "completed" and m["status"] == "completed"
    track = better(s["iae_sum"], m["iae_sum"], band=band)
    coup = better(s["coupling_max"], m["coupling_max"], band=band)
    ev = [f"case {name} ({amp:g} rad): " + _fmt_pair("sum of IAE over phi, theta, psi", s["iae_sum"], m["iae_sum"],
                                                     "rad s") + ": " + _who(track, "tracks better", band),
          _fmt_pair("largest cross-coupling peak", s["coupling_max"], m["coupling_max"], "rad", ".3g")
          + f" ({100 * s['coupling_max'] / amp:.2g} % and {100 * m['coupling_max'] / amp:.2g} % of the amplitude): "
          + _who(coup, "decouples better", band),
          _fmt_pair("largest overshoot", s["overshoot_max"], m["overshoot_max"], "%", ".3g")]
    why = [t for t in (_limits_text(case, data['fin_limits']), _linear_why(case, "iae_sum", band)) if t]
    ev += why
    if not completed:
        ev.append("a run did not complete: " + ", ".join(f"{_label(c)} {r['status']}"
                                                         for c, r in case["results"].items()))
    verdict = _combine([completed and track == "mu", completed and coup == "mu"])
    who = ("neither tracks better" if track == "equal" else f"{_label(track)} tracks better") if track else \
        "not comparable"
    head = (f"(a) {verdict}: in case {name} {who} (sum of IAE SMC {s['iae_sum']:.3g}, mu {m['iae_sum']:.3g} rad s, "
            f"{_pct(s['iae_sum'], m['iae_sum'])} apart) and "
            + ("neither decouples better" if coup == "equal" else f"{_label(coup)} decouples better")
            + (f"; {'; '.join(why)}" if why else "") + ".")
    return Conclusion("a", claim, verdict, rule, head, tuple(ev))


def _conclusion_b(data, band):
    claim = "Once the nonlinearity matters SMC keeps tracking where mu degrades: SMC has the wider working range."
    rule = ("holds when SMC's working range is wider by the rule (the bracket width is the resolution) and SMC "
            "tracks better in case B; partly when one of the two")
    ev, parts, heads = [], [], []
    rng = data["range"]
    if not rng or not {"smc", "mu"} <= set(rng):
        ev.append("no working-range search with both controllers in this run")
        parts.append(None)
    else:
        s, m = rng["smc"], rng["mu"]
        res = bracket_resolution({"smc": s, "mu": m})
        rc = better(s["largest_passing"], m["largest_passing"], True, band, res)
        lp = lambda r: "none" if r["largest_passing"] is None else f"{r['largest_passing']:.4g} rad"
        sf = lambda r: "none found" if r["smallest_failing"] is None else f"{r['smallest_failing']:.4g} rad"
        ev.append(f"working range on case {data['range_scenario']}: SMC tracks {lp(s)} (fails at {sf(s)}), mu tracks "
                  f"{lp(m)} (fails at {sf(m)}); search resolution {res:.3g} rad: "
                  + {"smc": "SMC's range is wider", "mu": "mu's range is wider", None: "not comparable",
                     "equal": "equal by the rule"}[rc])
        reasons = {c: r["failing_reason"] for c, r in (("smc", s), ("mu", m)) if r["failing_reason"]}
        for c, why in reasons.items():
            ev.append(f"{_label(c)} fails at {sf(rng[c])}: {why}")
        both_fins = len(reasons) == 2 and all("saturated" in w for w in reasons.values())
        parts.append(None if rc is None else rc == "smc")
        if rc == "equal":
            h = (f"the working ranges are equal (SMC {lp(s)}, mu {lp(m)}: {_pct(s['largest_passing'], m['largest_passing'])}"
                 f" apart, within the {100 * band:g} % band and the search resolution of {res:.3g} rad)")
        elif rc is None:
            h = "the working ranges cannot be compared"
        else:
            h = (f"{_label(rc)}'s working range is wider (SMC {lp(s)}, mu {lp(m)}, "
                 f"{_pct(s['largest_passing'], m['largest_passing'])} apart)")
        if both_fins:
            h += "; both fail with the fins saturated, so the range measures the fins' authority, not the controllers"
        heads.append(h)
    name, case = _case(data, "B")
    if case is None:
        ev.append("no large-amplitude nominal case (B) with both controllers in this run")
        parts.append(None)
    else:
        s, m = case["results"]["smc"], case["results"]["mu"]
        res = better(s["iae_sum"], m["iae_sum"], band=band)
        if s["status"] != "completed" or m["status"] != "completed":
            res = "mu" if s["status"] != "completed" and m["status"] == "completed" else \
                ("smc" if m["status"] != "completed" and s["status"] == "completed" else res)
        ev.append(f"case {name} ({case['amplitude']:g} rad): " + _fmt_pair("sum of IAE", s["iae_sum"], m["iae_sum"],
                                                                           "rad s") + ": " + _who(res, "tracks better",
                                                                                                  band))
        lim = _limits_text(case, data['fin_limits'])
        if lim:
            ev.append(f"case {name}: {lim}")
        parts.append(res == "smc")
        heads.append(f"in case {name} " + ("neither tracks better" if res == "equal" else
                                           f"{_label(res)} tracks better")
                     + f" (sum of IAE SMC {s['iae_sum']:.3g}, mu {m['iae_sum']:.3g} rad s)" + (f"; {lim}" if lim else ""))
    verdict = _combine(parts)
    head = f"(b) {verdict}: " + ("; ".join(heads) if heads else "no range search or case B in this run") + "."
    return Conclusion("b", claim, verdict, rule, head, tuple(ev))


def _keeps_tracking(r, amp, floor, crit) -> tuple[bool, str]:
    floor = floor or [0.0, 0.0, 0.0]
    excess = max(e - f for e, f in zip(r["sse"], floor))
    ok = (r["status"] == "completed" and not (r["angle_limit"] >= crit["saturation_limit"])
          and excess <= crit["tolerance"] * amp)
    where = (f"at most {excess:.3g} rad above the sensor-set floor" if excess > 0
             else "nowhere above the sensor-set floor")
    return ok, (f"{r['status']}, a fin at its angle limit {100 * r['angle_limit']:.3g} % of the time, steady-state "
                f"error {where} (limit {crit['tolerance']:g} x {amp:g} rad)")


def _conclusion_c(data, band):
    claim = ("Under measurement noise and output uncertainty (case C) both controllers keep tracking; "
             "which one degrades less is shown beside the verdict.")
    crit = data["criteria"]
    rule = ("a controller keeps tracking when its run completes, no fin is at its angle limit for "
            f"{100 * crit['saturation_limit']:g} % of the time or more, and its steady-state error exceeds the "
            f"sensor-set floor by at most {crit['tolerance']:g} x the amplitude (the working-range criteria); holds "
            "when both do")
    name, case = _case(data, "C")
    if case is None:
        return Conclusion("c", claim, "not tested here", rule, "(c) not tested here: no case with noise or output "
                          "uncertainty.", ("no case with noise or output uncertainty (C) with both controllers",))
    amp = case["amplitude"]
    ev, parts, kept = [], [], {}
    for c in ("smc", "mu"):
        ok, text = _keeps_tracking(case["results"][c], amp, case["floor"], crit)
        parts.append(ok)
        kept[c] = ok
        ev.append(f"{_label(c)}: {'keeps tracking' if ok else 'does not keep tracking'} ({text})")
    if case["floor"]:
        ev.append("the output uncertainty alone leaves a steady-state error of ["
                  + ", ".join(f"{v:.3g}" for v in case["floor"])
                  + "] rad (phi, theta, psi) for any controller that zeroes the measured error")
    s, m = case["results"]["smc"], case["results"]["mu"]
    res = better(s["iae_sum"], m["iae_sum"], band=band)
    ev.append(f"case {name}: " + _fmt_pair("sum of IAE", s["iae_sum"], m["iae_sum"], "rad s") + ": "
              + _who(res, "tracks better", band))
    lim = _limits_text(case, data['fin_limits'])
    if lim:
        ev.append(f"case {name}: {lim}")
    ev.append(f"chattering: SMC {s['chatter']:.3g}, mu {m['chatter']:.3g} reversals of the fin command per second")
    verdict = _combine(parts)
    who = " and ".join(_label(c) for c, ok in kept.items() if ok)
    head = (f"(c) {verdict}: in case {name} " + (f"{who} keep{'s' if len(who.split(' and ')) == 1 else ''} tracking"
                                                 if who else "neither keeps tracking")
            + "; " + ("neither tracks better" if res == "equal" else f"{_label(res)} tracks better")
            + f" (sum of IAE SMC {s['iae_sum']:.3g}, mu {m['iae_sum']:.3g} rad s)" + (f"; {lim}" if lim else "") + ".")
    return Conclusion("c", claim, verdict, rule, head, tuple(ev))


def _conclusion_d(data, band):
    e = data["effort"]["mu"]
    failed = any(word in e["stop_reason"] for word in _FAILED_STOP)
    standard = e["stable"] and not failed
    ev1 = (f"the design is set by the two bounds (8 numbers: corner, level, slope and floor of the S_o and the M_o "
           f"bound); the D-K iteration ran {e['iterations']} iterations unattended and stopped because: "
           f"{e['stop_reason']}",
           {"text": "mu upper bound peak {0} with D = I, mu upper bound peak {1} for the delivered controller (true "
                    "plant; mu lower bound peak {2}), " + f"{e['design_time_s']:.1f} s; closed loop "
                    + ("stable" if e["stable"] else "UNSTABLE"),
            "mu": [[e["first_peak"], "upper"], [e["rp_upper"], "upper"], [e["rp_lower"], "lower"]]})
    verdict1 = "holds" if standard else "does not hold"
    out = [Conclusion("d1", "mu synthesis is a standard process driven by sensitivity shapes.", verdict1,
                      "holds when the D-K iteration ends by its own convergence test or iteration limit with a "
                      "stabilising controller (not by a failed K step, an unstable loop or a time limit)",
                      f"(d1) {verdict1}: the D-K iteration ran {e['iterations']} iterations unattended "
                      f"({e['stop_reason']}) and delivered a {'stable' if e['stable'] else 'UNSTABLE'} loop of order "
                      f"{e['order']}.", ev1)]
    ev2 = ["auvctl's mu design takes no time-domain specification, so how hard one is to express is not measured"]
    name, case = _case(data, "A")
    if case is not None:
        s, m = case["results"]["smc"], case["results"]["mu"]
        ev2.append(f"what the shapes gave in case {name}: largest overshoot mu {m['overshoot_max']:.3g} %, SMC "
                   f"{s['overshoot_max']:.3g} %; longest settling time mu {m['settling_max']:.3g} s, SMC "
                   f"{s['settling_max']:.3g} s")
        if "mu" in case["linear"]:
            ev2.append(f"the mu loop's largest overshoot on the linear plant without fin limits: "
                       f"{case['linear']['mu']['overshoot_max']:.3g} % (the nonlinear vehicle: "
                       f"{m['overshoot_max']:.3g} %)")
    rob = data["robust"]
    if rob and "mu" in rob:
        cross = ", ".join(f"{w:.3g}" for w in rob["mu"]["crossover"])
        ev2.append(f"the S_o bound reaches its high-frequency level at {e['s_corner']:.3g} rad/s; the mu loops cross "
                   f"over at {cross} rad/s")
    out.append(Conclusion("d2", "Time-domain specifications (overshoot, settling) are hard to express in mu "
                                "synthesis.", "not tested here",
                          "needs a time-domain requirement to translate into weights; none is part of this study",
                          "(d2) not tested here: no time-domain requirement is part of this study.", tuple(ev2)))
    return out


def _conclusion_e(data, band):
    s, m = data["effort"]["smc"], data["effort"]["mu"]
    observer = s["estimator_states"] > s["measurements"] if s["estimator_states"] else False
    n_s, n_m = sum(n for _, n in s["knobs"]), sum(n for _, n in m["knobs"])
    more = len(s["knobs"]) > len(m["knobs"]) and n_s > n_m
    ev = (f"SMC: the law uses all {s['order']} states and {s['measurements']} are measured, so a Kalman estimator "
          f"with {s['estimator_states']} states supplies them" if s["estimator_states"]
          else "SMC: no estimator recorded in the design",
          f"design knobs: SMC {len(s['knobs'])} groups, {n_s} numbers (" + ", ".join(f"{k} {n}" for k, n in s["knobs"])
          + f"); mu {len(m['knobs'])} groups, {n_m} numbers (" + ", ".join(f"{k} {n}" for k, n in m["knobs"])
          + "), besides the D-K iteration's numerical settings",
          f"simpler and numerically gentler (not judged): controller order SMC equivalent {s['order']}, mu "
          f"{m['order']}; mu synthesis {m['design_time_s']:.1f} s, SMC design time "
          + ("not recorded in its artifact" if s["design_time_s"] is None else f"{fval(s['design_time_s']):.2g} s"))
    verdict = _combine([observer, more])
    return Conclusion("e", "Sliding mode design needs an observer and has more tuning knobs.", verdict,
                      "holds when the SMC law needs more states than are measured (estimator) and has more knob "
                      "groups and more numbers to choose than the mu design",
                      f"(e) {verdict}: SMC needs a {s['estimator_states']}-state estimator for {s['measurements']} "
                      f"measurements and has {n_s} numbers to choose in {len(s['knobs'])} groups, mu {n_m} in "
                      f"{len(m['knobs'])}.", ev)


def _findings(data, band) -> list[str]:
    """Sentences on what the study's conclusions do not cover but the comparison measured."""
    out = []
    side = data["input_side"]
    if side and {"smc", "mu"} <= set(side):
        s, m = side["smc"], side["mu"]
        res = better(s["bias_error_max"], m["bias_error_max"], band=band)
        tails = [_label(c) for c in ("smc", "mu") if side[c]["slow_tail"]]
        out.append(f"Input disturbance: {s['horizon_s']:g} s after a constant {s['bias_deg']:g} deg fin bias the "
                   f"largest attitude error is SMC {s['bias_error_max']:.3g} rad, mu {m['bias_error_max']:.3g} rad ("
                   + ("equal by the rule" if res == "equal" else f"{_label(res)} rejects it better") + ")"
                   + (f"; a slow closed-loop tail (near-cancelled plant pole) is flagged for {' and '.join(tails)}"
                      if tails else "; no slow closed-loop tail is flagged") + ".")
    return out


def _beside(smc, mu, base, band, higher=False, spec=".3g") -> str:
    """Where the baseline's value lies beside SMC's and mu's by the rule: 'between SMC (x) and mu (y)',
    'behind SMC (x) and mu (y)', 'ahead of SMC (x), level with mu (y)', ..."""
    word = {"smc": "behind", "mu": "ahead of", "equal": "level with", None: "not comparable with"}
    place = {c: better(v, base, higher, band) for c, v in (("smc", smc), ("mu", mu))}
    val = {"smc": fval(smc), "mu": fval(mu)}
    shown = lambda c: f"{_LABEL[c]} ({format(val[c], spec)})"
    if {place["smc"], place["mu"]} == {"smc", "mu"}:
        return f"between {shown('smc')} and {shown('mu')}"
    if place["smc"] == place["mu"]:
        return f"{word[place['smc']]} {shown('smc')} and {shown('mu')}"
    return f"{word[place['smc']]} {shown('smc')}, {word[place['mu']]} {shown('mu')}"


def _baseline_headline(data, band) -> str | None:
    """One sentence that places SMC and mu beside the classical baseline (None when the run has none).

    The baseline is a reference: its values are placed by the same rule (:func:`better`) but no
    row or verdict is judged against it.
    """
    parts = []
    name, case = _case(data, "A")
    if case is not None and BASELINE in case["results"]:
        s, m, b = (case["results"][c] for c in ("smc", "mu", BASELINE))
        parts.append(f"in case {name} it tracks with a sum of IAE of {b['iae_sum']:.3g} rad s, "
                     + _beside(s["iae_sum"], m["iae_sum"], b["iae_sum"], band)
                     + f", with a fin at its angle limit {100 * b['angle_limit']:.0f} % and at its rate limit "
                       f"{100 * b['rate_limit']:.0f} % of the time and a largest overshoot of {b['overshoot_max']:.3g} %")
    side = data["input_side"]
    if side and {"smc", "mu", BASELINE} <= set(side):
        t = {c: side[c]["bias_time_within"] for c in ("smc", "mu", BASELINE)}
        txt = lambda v: "never" if math.isinf(v) else ("at once (0 s)" if v == 0 else f"after {v:.3g} s")
        parts.append(f"after a constant {side[BASELINE]['bias_deg']:g} deg fin bias every attitude error is back "
                     f"within 0.01 rad {txt(t[BASELINE])} (SMC {txt(t['smc'])}, mu {txt(t['mu'])})")
    rng = data["range"]
    if rng and {"smc", "mu", BASELINE} <= set(rng) and rng[BASELINE]["largest_passing"] is not None:
        res = bracket_resolution(rng)
        r = {c: rng[c]["largest_passing"] for c in ("smc", "mu", BASELINE)}
        word = {"smc": "behind", "mu": "ahead of", "equal": "level with", None: "not comparable with"}
        place = {c: better(r[c], r[BASELINE], True, band, res) for c in ("smc", "mu")}
        parts.append(f"its working range is {r[BASELINE]:.3g} rad ("
                     + ", ".join(f"{word[place[c]]} {_label(c)}'s {'none' if r[c] is None else format(r[c], '.3g')}"
                                 for c in ("smc", "mu")) + f"; search resolution {res:.3g} rad)")
    if not parts:
        return None
    return ("Classical baseline (LQI state feedback with the SMC's Kalman estimator; a reference, not part of the "
            "study's conclusions): " + "; ".join(parts) + ".")


def _saturation(data) -> list[dict]:
    rows = []
    for name, case in (data["cases"] or {}).items():
        lin = case["linear"]
        for c, r in case["results"].items():
            rows.append({"case": name, "controller": c, "status": r["status"],
                         "angle_limit_pct": 100 * r["angle_limit"], "rate_limit_pct": 100 * r["rate_limit"],
                         "chattering_per_s": r["chatter_max"], "overshoot_max_pct": r["overshoot_max"],
                         "linear_overshoot_max_pct": lin[c]["overshoot_max"] if c in lin else None,
                         "linear_peak_fin_deg": lin[c]["fin_peak"] if c in lin else None,
                         "linear_peak_fin_rate_deg_s": lin[c]["fin_rate_peak"] if c in lin else None})
    return rows


def compare(smc: dict, mu: dict, analysis: dict | None = None, simulation: dict | None = None,
            band: float = EQUAL_BAND) -> Comparison:
    """The comparison of the SMC and mu designs of a run (see the module docstring for the rule)."""
    return judge(gather(smc, mu, analysis, simulation), band)


def judge(data: dict, band: float = EQUAL_BAND) -> Comparison:
    """Rows, verdicts and headlines from the numbers of :func:`gather` (edit them to see a verdict change)."""
    if not 0 <= band < 1:
        raise ValueError(f"band must be in [0, 1), got {band!r}")
    found = [_conclusion_a(data, band), _conclusion_b(data, band), _conclusion_c(data, band),
             *_conclusion_d(data, band), _conclusion_e(data, band),
             Conclusion("f", "A gain schedule over several operating points is the natural extension.",
                        "not tested here", "needs designs at several operating points",
                        "(f) not tested here: this study designs at one operating point.",
                        ("this study designs at one operating point",))]
    for c in found:
        if c.verdict not in VERDICTS:  # pragma: no cover - the rules above only produce VERDICTS
            raise AssertionError(f"unknown verdict {c.verdict!r}")
    base = _baseline_headline(data, band)
    findings = _findings(data, band) + ([base] if base else [])
    return Comparison(rule=_rule_text(band), equal_band=band, rows=tuple(_rows(data, band)),
                      conclusions=tuple(found), findings=tuple(findings),
                      saturation=tuple(_saturation(data)), inputs=data,
                      baseline=None if base is None else {"controller": BASELINE, "label": "LQI baseline",
                                                          "headline": base})
