"""Stage ``robustness``: robust stability margin and worst-case gains over real parameter ranges,
and the worst cases confirmed on the nonlinear vehicle (issue 15).

Runs when the spec has a ``robustness`` section. Reads ``linearize`` (trim and the
attitude model's names), the design artifacts of the analysed controllers
(``robustness.controllers``, default every designed one), and, when they exist, the
``simulate`` and ``campaign`` artifacts (the campaign's Monte Carlo success rates are
placed beside the linear results). For each controller, in the continuous forms
``auvctl analyze`` uses (the SMC's small-signal equivalent, the mu controller, the LQI):

- the robust stability margin over the parameter ranges (robstab's sense,
  :func:`auvctl.analysis.robust_margin.robust_stability_margin`): its lower bound
  ``1 / peak of the mu upper bound``, labelled :data:`LOWER_LABEL`, and its upper
  bound, a parameter set that destabilises the linear loop (eigenvalue-verified),
  labelled :data:`UPPER_LABEL`; the mu bounds over frequency, the crossing frequency
  (``|Im|`` of the closed-loop pole that crosses at the destabilising set);
- the worst-case gain of each channel of ``robustness.worst_case_gain``
  (:func:`auvctl.analysis.robust_margin.worst_case_gain`) over the ranges when the
  guaranteed margin exceeds 1, else over :data:`WCG_SCALE_FRACTION` times the
  guaranteed margin (over the full ranges the gain is then not bounded: the ranges may
  hold a destabilising set), with its bounds and the worst parameter set;
- the nonlinear check: the nominal vehicle, the destabilising set (at the margin upper
  bound, and its direction at the range edge, ``max |delta| = 1``, when the margin
  exceeds 1) and each worst-gain set, simulated in ``robustness.nonlinear.scenarios``
  with the simulate stage's controllers and settings, perturbed and judged like a
  campaign sample (:mod:`auvctl.analysis.parameter_sets`; the pass criteria of
  ``robustness.nonlinear.pass_criteria``, else of the campaign section).

- the robust-performance mu over the ranges (parametric blocks and a full complex
  performance block on ``W_perf S_o``, the mu design's weight; upper and lower bounds over
  frequency, :mod:`auvctl.analysis.robust_performance`);
- with ``robustness.synthesis``: the mixed-mu controller ``mu_mixed``
  (:mod:`auvctl.design.mixed_mu` through :mod:`auvctl.stages.robustness_synthesis`),
  designed over ``range_scale`` x the ranges with the mu design's weights, its mixed-mu
  bounds beside the complex-block mu design's on the same problem (``summary.synthesis``),
  then analysed and simulated like the other controllers.

Writes ``robustness.yaml`` (every number above, every mu number labelled as a bound)
and ``robustness.npz`` (``<controller>.omega|mu_upper|mu_lower``, the worst-case gain's
per-frequency upper bound ``<controller>.<channel>.omega|gain_upper``, the RP bounds
``<controller>.rp.omega|mu_upper|mu_lower``, the time series of the nonlinear runs
``<controller>.<set>.<scenario>.t|x|references``; with a synthesis ``mu_mixed.K_A..K_D`` and
``synthesis[.complex].omega|mu_upper|mu_lower``).
"""

from __future__ import annotations

import time
from pathlib import Path

import control
import numpy as np

from ..analysis.parametric import parameters_from_campaign, parametric_lft, parse_parameters
from ..analysis.robust_margin import loop_poles, robust_stability_margin, worst_case_gain
from .. import contract
from ..artifacts import make_provenance, read_artifact, write_artifact
from ..analysis.parameter_sets import run_parameter_set, sample_scalings
from ..errors import ArtifactError, ModelError, SpecError
from ..records import read_record
from ..robustness_records import (CampaignBeside, ControllerRobustness, ParameterRange, ParameterSetRow,
                                 RobustPerformanceBounds, RobustnessSummary, StabilityMargin, WorstCaseGain)
from ..result_records import (CampaignRecord, ParameterSetRunRecord, RobustMarginRecord, RobustnessRecord,
                              WorstGainRecord)
from ..simulation.metrics import channel_summary
from ..simulation.runner import COMPILING_MESSAGE, simulator_needs_compiling
from ..spec import Study
from ..vehicle.model import build_model
from ..analysis.controller_analysis import attitude_plant, smc_equivalent_controller
from .robustness_synthesis import MIXED, design_mixed, rp_entry, study_weights
from .simulate import load_controllers, scenarios_from_spec, settings_from_spec

__all__ = ["KIND", "MANIFEST", "SECTION", "run", "uncertain_parameters", "linear_controllers",
           "analysed_controllers", "LOWER_LABEL", "UPPER_LABEL", "WCG_SCALE_FRACTION", "CAMPAIGN_MANIFEST",
           "SET_LABELS"]

KIND = contract.ROBUSTNESS.kind
MANIFEST = contract.ROBUSTNESS.manifest
SECTION = "robustness"
CAMPAIGN_MANIFEST, CAMPAIGN_KIND = contract.CAMPAIGN.requires
SIMULATE_MANIFEST, SIMULATE_KIND = contract.SIMULATE.requires
#: the design artifacts by controller name, and the command that makes each
_DESIGNS = {"smc": (contract.DESIGN_SMC, "design smc"), "mu": (contract.DESIGN_MU, "design mu"),
            "lqr": (contract.DESIGN_LQR, "design lqr")}

#: what each bound on the robust stability margin is (stored beside the numbers)
LOWER_LABEL = "guaranteed (from mu upper bound)"
UPPER_LABEL = "destabilising set found (upper bound on the margin)"
#: the lower label when the destabilising set contradicts the grid's bound (RobustStabilityMargin.grid_missed_peak)
MISSED_PEAK_LABEL = ("NOT guaranteed: a destabilising set lies below it (the frequency grid missed a peak of mu); "
                     "refine robustness.frequency")
#: the worst-case gain is bounded over this fraction of the guaranteed margin when that is <= 1
#: (over the full ranges the loop may be unstable and the gain unbounded)
WCG_SCALE_FRACTION = 0.9
#: the parameter sets of the nonlinear check
SET_LABELS = {
    "nominal": "nominal parameters",
    "destabilising": "destabilising set at the margin upper bound",
    "destabilising_at_range": "destabilising direction at the range edge (max |delta| = 1)",
}


def uncertain_parameters(study: Study, model=None):
    """The section's parameters (``parameters`` or the campaign's, ``from_campaign``) with their ranges."""
    rob = study.spec.get(SECTION)
    if rob is None:
        raise SpecError(study.path, SECTION, "a robustness section", "nothing")
    model = build_model(study.vehicle) if model is None else model
    if rob["from_campaign"]:
        return parameters_from_campaign(study.spec["campaign"]["parameters"], model, path=str(study.path))
    return parse_parameters(rob["parameters"], model, path=str(study.path), key="robustness.parameters")


def analysed_controllers(study: Study, out_dir: Path) -> list[str]:
    """``robustness.controllers``, or every controller with a design artifact in ``out_dir``."""
    listed = study.spec[SECTION]["controllers"]
    if listed is not None:
        return list(listed)
    out = [n for n in ("smc", "mu") if (Path(out_dir) / _DESIGNS[n][0].manifest).exists()]
    if study.spec.get("design_lqr") is not None and (Path(out_dir) / contract.DESIGN_LQR.manifest).exists():
        out.append("lqr")
    return out


def linear_controllers(out_dir: Path, names) -> tuple[dict, list[Path]]:
    """The continuous controllers ``u = K(s) (r - y)`` of ``auvctl analyze`` and their artifact paths."""
    out, paths = {}, []
    for name in names:
        art_name, cmd = _DESIGNS[name]
        path = Path(out_dir) / art_name.manifest
        if not path.exists():
            raise ArtifactError(f"robustness analyses {name} but {path} does not exist: run `auvctl {cmd}` first "
                                f"(or `auvctl run`), or leave {name} out of robustness.controllers")
        r = read_record(read_artifact(path, kind=art_name.kind))
        if name == "smc":
            out[name] = smc_equivalent_controller(r)
        elif name == "mu":
            out[name] = control.ss(r.K_A, r.K_B, r.K_C, r.K_D, name="K_mu")
        else:
            out[name] = control.ss(r.Kc_A, r.Kc_B, r.Kc_C, r.Kc_D, name="K_lqr")
        paths.append(path)
    return out, paths


def _set_rows(lft, delta):
    """The parameter set as rows: name, normalised delta, physical value, nominal, unit."""
    d = np.asarray(delta, float)
    return [{"name": p.name, "delta": float(di), "value": float(p.value(di)), "nominal": p.nominal, "unit": p.unit}
            for p, di in zip(lft.parameters, d)]


def _physical(lft, delta) -> bool:
    """Whether every parameter has a finite value at ``delta`` on its side of the bilinear map's pole."""
    for p, di in zip(lft.parameters, np.asarray(delta, float)):
        g, c = p.bilinear
        if not np.isfinite(di) or 1.0 + c * di <= 0:
            return False
    return True


def _poles_summary(lft, K, delta) -> dict:
    lam = loop_poles(lft, K, np.asarray(delta, float)[None])[0]
    if not np.all(np.isfinite(lam)):
        return {"linear_max_real_pole": None, "linear_stable": False, "linear_rightmost_pole_imag": None}
    k = int(np.argmax(lam.real))
    return {"linear_max_real_pole": float(lam[k].real), "linear_stable": bool(lam[k].real < 0),
            "linear_rightmost_pole_imag": float(abs(lam[k].imag))}


def _margin_summary(lft, K, r) -> StabilityMargin:
    dd = r.destabilising_delta
    found = bool(np.all(np.isfinite(dd)))
    crossing = _poles_summary(lft, K, dd)["linear_rightmost_pole_imag"] if found else None
    return StabilityMargin(
        lower=r.margin_lower, lower_label=LOWER_LABEL if not r.grid_missed_peak else MISSED_PEAK_LABEL,
        guaranteed=not r.grid_missed_peak,
        upper=r.margin_upper if found else None, upper_label=UPPER_LABEL,
        definition="largest scaling k of every range (about the nominal) for which the linear loop is stable "
                   "for every parameter set in k x the ranges (MATLAB robstab's stability margin)",
        robustly_stable_over_ranges=bool(r.margin_lower > 1.0 and not r.grid_missed_peak),
        destabilising_set_within_ranges=bool(found and r.margin_upper <= 1.0),
        mu_upper_bound_peak=r.mu_upper_peak, mu_upper_bound_peak_frequency_rad_s=r.mu_upper_peak_omega,
        mu_lower_bound_peak=r.mu_lower_peak, mu_lower_bound_peak_frequency_rad_s=r.mu_lower_peak_omega,
        mu_at_zero_frequency={"upper_bound": r.mu_at_zero[0], "lower_bound": r.mu_at_zero[1]},
        mu_at_infinite_frequency={"upper_bound": r.mu_at_infinity[0], "lower_bound": r.mu_at_infinity[1]},
        crossing_frequency_rad_s=crossing,
        crossing_rule="|Im| of the closed-loop pole with the largest real part at the destabilising set "
                      "(0: a real pole crosses through s = 0)",
        destabilising_source=r.destabilising_source,
        destabilising_set=_set_rows(lft, dd) if found else None,
        nominal_closed_loop_max_real_pole=float(np.max(r.nominal_poles.real)),
        frequencies_evaluated=int(r.omega.size) + 2,
    )


def _campaign_summary(camp_art, name, params, margin_lower, scenarios) -> CampaignBeside | None:
    """The campaign's success rates of controller ``name`` beside the guaranteed margin, or None."""
    s, z = camp_art.summary, CampaignRecord.from_npz(camp_art.arrays, contract.CAMPAIGN.npz)
    if name not in z.controllers:
        return None
    scal = sample_scalings(params, s["parameters"], z.parameter_names, z.values)
    out = {}
    for sc in z.scenarios:
        res = s["results"][sc][name]
        row = {"samples": res["samples"], "success_rate": res["success_rate"],
               "success_rate_ci95": res["success_rate_ci95"], "in_nonlinear_check": sc in scenarios}
        if scal is not None:
            passed = z.column(sc, name, "passed") > 0.5
            inside = scal < margin_lower
            row.update({"samples_inside_guaranteed_box": int(inside.sum()),
                        "passed_inside_guaranteed_box": int(passed[inside].sum()),
                        "smallest_failing_scaling": float(scal[~passed].min()) if (~passed).any() else None,
                        "largest_sample_scaling": float(scal.max()) if scal.size else None})
        out[sc] = row
    return CampaignBeside(
        samples=int(z.values.shape[0]), scenarios=out,
        scaling_rule=None if scal is None else
        "A sample's scaling is max |delta_i| of its values of these parameters in the normalised ranges "
        "(a parameter the campaign does not sample counts as nominal); inside the guaranteed box the linear "
        "loop is stable for certain, the campaign's other uncertainty (currents, noise) aside",
        other_campaign_parameters=[p["name"] for p in s["parameters"] if p["name"] not in {q.name for q in params}])


def _nominal_check(sim_art, scenario, name, metrics) -> dict | None:
    """The nominal run against the simulate stage's run of the same case (the same simulation code:
    the summed IAE must agree to rounding), or None if the simulate artifact lacks the case."""
    case = (sim_art.summary.get("cases") or {}).get(scenario, {}).get(name)
    if case is None:
        return None
    iae = channel_summary(case)["iae_sum"]   # the one definition of the summed IAE
    return {"iae_sum": iae, "agrees": bool(abs(iae - metrics["iae_sum"]) <= 1e-9 * max(abs(iae), 1e-12))}


def run(study: Study, out_dir: Path, command: str = "auvctl robustness", progress=None) -> Path:
    say = progress or (lambda msg: None)
    out_dir = Path(out_dir)
    rob = study.spec.get(SECTION)
    if rob is None:
        raise SpecError(study.path, SECTION, "a robustness section", "nothing")
    lin_path = out_dir / contract.LINEARIZE.manifest
    lin = read_artifact(lin_path, kind=contract.LINEARIZE.kind)
    la = read_record(lin)
    model = build_model(study.vehicle)
    params = uncertain_parameters(study, model)
    lft = parametric_lft(model, la.x_trim, la.u_trim, params, states=list(la.states),
                         inputs=list(la.inputs), outputs=list(la.outputs))
    A0, B0, _, _ = lft.evaluate(np.zeros(len(params)))
    err = max(np.abs(A0 - la.A).max(), np.abs(B0 - la.B).max()) / max(np.abs(la.A).max(), 1.0)
    if not err <= 1e-8:
        raise ModelError(f"{lin_path.with_suffix('.npz')}: the parametric model at the nominal parameters differs "
                         f"from the linearize stage's A, B (relative {err:.2e}); rerun `auvctl linearize`")
    names = analysed_controllers(study, out_dir)
    if not names:
        raise ArtifactError(f"{out_dir}: no design artifact to analyse: run `auvctl design smc` or `auvctl design mu` "
                            "first (or `auvctl run`)")
    Ks, parents = linear_controllers(out_dir, names)
    W_perf, W_unc, weights_source, w_parents = study_weights(study, out_dir, len(lft.outputs), len(lft.inputs))
    parents += [p for p in w_parents if p not in parents]
    f = rob["frequency"]
    omega = np.logspace(np.log10(f["min"]), np.log10(f["max"]), f["points"])
    say(f"robustness: {len(params)} real parameters (blocks {list(lft.repeats)}), {len(names)} controller(s), "
        f"{omega.size} frequencies {f['min']:g}..{f['max']:g} rad/s (+ w = 0, w = inf, refinements)")
    # nonlinear check: the simulate stage's controllers, scenarios and settings; the campaign's criteria
    nl = rob["nonlinear"]
    sim = study.spec.get("simulate")
    scenarios = [sc for sc in scenarios_from_spec(sim) if sc.name in nl["scenarios"]] if sim and nl["scenarios"] else []
    criteria = nl["pass_criteria"] or (study.spec.get("campaign") or {}).get("pass_criteria")
    sim_ctrls = dict(zip(names, load_controllers(out_dir, names)[0])) if scenarios else {}
    syn = rob["synthesis"]
    synthesis, syn_arrays = None, {}
    if syn is not None and syn["enabled"]:
        Kc = Ks.get("mu")
        if Kc is None and (out_dir / contract.DESIGN_MU.manifest).exists():
            Kc = linear_controllers(out_dir, ["mu"])[0]["mu"]
        Ks[MIXED], sim_mixed, synthesis, syn_arrays = design_mixed(study, lft, W_perf, W_unc, Kc, attitude_plant(la),
                                                                   say)
        sim_ctrls[MIXED] = sim_mixed
        names = [*names, MIXED]
    settings = settings_from_spec(sim) if scenarios else None
    camp_path = out_dir / CAMPAIGN_MANIFEST
    camp_art = read_artifact(camp_path, kind=CAMPAIGN_KIND) if study.spec.get("campaign") is not None \
        and camp_path.exists() else None
    sim_path = out_dir / SIMULATE_MANIFEST
    sim_art = read_artifact(sim_path, kind=SIMULATE_KIND) if sim and sim_path.exists() else None
    if sim_art is not None:
        parents.append(sim_path)
    if camp_art is not None:
        parents.append(camp_path)
    if scenarios and simulator_needs_compiling():
        say(COMPILING_MESSAGE)
    parameters = [ParameterRange(name=p.name, nominal=p.nominal, low=p.low, high=p.high, unit=p.unit,
                                 block_size=r) for p, r in zip(params, lft.repeats)]
    controllers = {}
    margins, gains, runs, rps = {}, {}, {}, {}
    for name in names:
        K = Ks[name]
        t0 = time.perf_counter()
        say(f"robustness {name} (order {K.nstates}): robust stability margin ...")
        r = robust_stability_margin(lft, K, omega)
        entry = {"order": int(K.nstates), "margin": _margin_summary(lft, K, r)}
        m = entry["margin"].to_dict()
        say(f"robustness {name}: margin {LOWER_LABEL} {r.margin_lower:.4g}, {UPPER_LABEL} "
            f"{r.margin_upper:.4g} (crossing at {m['crossing_frequency_rad_s'] if m['crossing_frequency_rad_s'] is None else format(m['crossing_frequency_rad_s'], '.3g')} rad/s) "
            f"in {time.perf_counter() - t0:.1f} s")
        margins[name] = RobustMarginRecord(omega=r.omega, mu_upper=r.mu_upper, mu_lower=r.mu_lower)
        t0 = time.perf_counter()
        rp, rps[name] = rp_entry(lft, K, W_perf, omega)
        entry["robust_performance"] = RobustPerformanceBounds.from_dict(rp, f"{name}.robust_performance")
        say(f"robustness {name}: robust performance over the ranges: mu upper bound peak {rp['upper_peak']:.4g}, "
            f"lower bound peak {rp['lower_peak']:.4g} in {time.perf_counter() - t0:.1f} s")
        sets = {"nominal": np.zeros(len(params))}
        if np.all(np.isfinite(r.destabilising_delta)):
            dd = r.destabilising_delta
            if _physical(lft, dd):
                sets["destabilising"] = dd
            if r.margin_upper > 1.0:
                sets["destabilising_at_range"] = dd / np.abs(dd).max()
        entry["worst_case_gain"] = {}
        scale = 1.0 if r.margin_lower > 1.0 else WCG_SCALE_FRACTION * r.margin_lower
        for ch in rob["worst_case_gain"]:
            t0 = time.perf_counter()
            say(f"robustness {name}: worst-case gain of {ch} over {scale:.4g} x the ranges ...")
            g = worst_case_gain(lft, K, ch, omega, scale=scale, margin=r)
            entry["worst_case_gain"][ch] = WorstCaseGain(
                scale=g.scale, over_ranges=bool(g.scale >= 1.0),
                gain_upper=g.gain_upper, gain_upper_label="guaranteed: no parameter set in scale x the ranges "
                                                          "gives a larger peak gain (mu upper bound)",
                gain_upper_frequency_rad_s=g.gain_upper_omega,
                gain_lower=g.gain_lower, gain_lower_label="peak gain at the worst parameter set found "
                                                          "(loop stable there)",
                gain_lower_frequency_rad_s=g.gain_lower_omega, nominal_gain=g.nominal_gain,
                worst_set=_set_rows(lft, g.worst_delta))
            gains.setdefault(name, {})[ch] = WorstGainRecord(omega=g.omega, gain_upper=g.upper)
            sets[f"worst_gain_{ch}"] = g.worst_delta
            say(f"robustness {name}: worst-case {ch} gain {g.gain_lower:.4g} (found) .. {g.gain_upper:.4g} "
                f"(guaranteed) in {time.perf_counter() - t0:.1f} s")
        entry["nonlinear"] = []
        for key, delta in sets.items():
            row = {"set": key, "label": SET_LABELS.get(key, f"worst-case {key[len('worst_gain_'):]} gain set"),
                   "scaling": float(np.abs(delta).max()), "delta": [float(x) for x in delta],
                   "values": [float(p.value(d)) for p, d in zip(params, delta)], **_poles_summary(lft, K, delta),
                   "cases": {}}
            for sc in scenarios:
                t0 = time.perf_counter()
                sr = run_parameter_set(study.vehicle, la.x_trim, la.u_trim, sim_ctrls[name], sc, settings,
                                       params, row["values"], criteria=criteria,
                                       settling_band=sim["settling_band"], final_window=sim["final_window"])
                row["cases"][sc.name] = {**sr.metrics, "status": sr.result.status}
                if key == "nominal" and sim_art is not None:
                    row["cases"][sc.name]["simulate_stage"] = _nominal_check(sim_art, sc.name, name, sr.metrics)
                runs.setdefault(name, {}).setdefault(key, {})[sc.name] = ParameterSetRunRecord(
                    t=sr.result.t, x=sr.result.x, references=sr.result.references)
                say(f"robustness {name}: {key} set in case {sc.name}: {'passes' if sr.passed else 'FAILS'} "
                    f"({sr.result.status}; {time.perf_counter() - t0:.1f} s)")
            entry["nonlinear"].append(ParameterSetRow(**row))
        entry["campaign"] = (_campaign_summary(camp_art, name, params, r.margin_lower, [s.name for s in scenarios])
                             if camp_art is not None else None)
        controllers[name] = ControllerRobustness(**entry)
    summary = RobustnessSummary(
        parameters=parameters,
        parameter_source="campaign.parameters" if rob["from_campaign"] else "robustness.parameters",
        normalisation="delta = -1, 0, 1 at low, nominal, high (p - nominal = g delta / (1 + c delta)); "
                      "a scaling k of the ranges is max |delta_i| <= k",
        lft={"uncertainty_channels": lft.n_w, "block_sizes": list(lft.repeats),
             "affine_residual": lft.affine_residual, "nominal_model_mismatch": float(err)},
        frequency_grid_rad_s={"min": f["min"], "max": f["max"], "points": f["points"]},
        bound_labels={"margin_lower": LOWER_LABEL, "margin_upper": UPPER_LABEL},
        worst_case_gain_scale_rule=f"1 (the ranges) when the guaranteed margin exceeds 1, else "
                                   f"{WCG_SCALE_FRACTION:g} x the guaranteed margin",
        nonlinear_check={"scenarios": [sc.name for sc in scenarios], "pass_criteria": criteria,
                         "pass_criteria_source": "robustness.nonlinear.pass_criteria" if nl["pass_criteria"]
                         else "campaign.pass_criteria",
                         "perturbation": "the campaign's (auvctl.campaign.worker.perturb); nominal trim "
                                         "inputs, the controllers' nominal design",
                         "sets": dict(SET_LABELS)},
        performance_weight_source=weights_source,
        robust_performance_rule="mixed mu of [w_par; v] -> [z_par; W_perf e] (the ranges, scale 1): parametric "
                                "blocks (real) and a full complex performance block (auvctl.analysis."
                                "robust_performance); every number labelled upper or lower bound",
        synthesis=synthesis, controllers=controllers).to_dict()
    prov = make_provenance(KIND, command, study, {
        "robustness": rob, "parameters": summary["parameters"], "omega_rad_s": [f["min"], f["max"], f["points"]],
        "worst_case_gain_scale_fraction": WCG_SCALE_FRACTION}, parents=[lin_path, *parents])
    arrays = RobustnessRecord(margins=margins, gains=gains, runs=runs, robust_performance=rps, **syn_arrays).to_npz()
    path = write_artifact(out_dir / MANIFEST, prov, summary, arrays)
    say(f"wrote {path}")
    return path
