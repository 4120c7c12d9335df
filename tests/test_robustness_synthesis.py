"""The robustness stage with robustness.synthesis and the RP mu (auvctl.stages.robustness_synthesis).

A copy of the small_run fixture's run folder (the default study, a short mu design) with a
robustness section: hull.Nr and hull.Nv at +/-30 %, 5 frequencies, the mu controller, case A,
and a mixed-mu synthesis over the ranges (two D-K iterations, 12 design frequencies).

References: the library called here on an LFT built from the study (study_lft, its own trim)
with the controller read back from the artifact's arrays; the closed-loop eigenvalues assembled
by hand; the sub-structure relation RP mu >= RS mu (closed form: setting the performance block
to zero leaves the robust stability problem); a direct nonlinear simulation is the stage's own
(test_robustness.py covers that path for the other controllers).
"""

import shutil

import control
import numpy as np
import pytest
import yaml

from auvctl.analysis.parametric import parse_parameters, study_lft
from auvctl.analysis.robust_margin import robust_stability_margin
from auvctl.artifacts import read_artifact
from auvctl.pipeline import run_stage, stage, why_stale
from auvctl.records import read_record
from auvctl.spec import load_study
from auvctl.stages import robustness as rob_stage
from auvctl.stages.robustness_synthesis import MIXED
from auvctl.vehicle.model import build_model

CRITERIA = {"steady_state_error_max": 0.05, "peak_error_max": 0.12}
SECTION = {"parameters": [{"name": "hull.Nr", "relative": 0.3}, {"name": "hull.Nv", "relative": 0.3}],
           "frequency": {"points": 5}, "controllers": ["mu"], "worst_case_gain": [],
           "nonlinear": {"scenarios": ["A"], "pass_criteria": CRITERIA},
           "synthesis": {"range_scale": 1.0, "max_iterations": 2, "d_order": 2, "frequency": {"points": 12}}}


@pytest.fixture(autouse=True, scope="module")
def _single_threaded_blas():
    from threadpoolctl import threadpool_limits
    with threadpool_limits(limits=1):
        yield


def _write_spec(folder, small_study, section):
    data = yaml.safe_load(small_study.read_text())
    data["robustness"] = section
    (folder / "study.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    return folder / "study.yaml"


@pytest.fixture(scope="module")
def syn_run(small_run, tmp_path_factory):
    out, spec = small_run
    d = tmp_path_factory.mktemp("robustness_synthesis")
    shutil.copy(spec.parent / "nps_auv2.yaml", d / "nps_auv2.yaml")
    shutil.copytree(out, d / "out")
    study = load_study(_write_spec(d, spec, SECTION))
    run_stage("robustness", study, d / "out")
    return d / "out", study, read_artifact(d / "out" / rob_stage.MANIFEST, kind=rob_stage.KIND)


def _closed_loop_A(lft, K, delta):
    A, B, C, _ = lft.evaluate(delta)
    Ak, Bk, Ck, Dk = (np.asarray(m, float) for m in (K.A, K.B, K.C, K.D))
    return np.block([[A - B @ Dk @ C, B @ Ck], [-Bk @ C, Ak]])


def test_mixed_design_in_the_artifact(syn_run):
    out, study, art = syn_run
    s, z = art.summary, art.arrays
    syn = s["synthesis"]
    assert list(s["controllers"]) == ["mu", MIXED]
    K = control.ss(z[f"{MIXED}.K_A"], z[f"{MIXED}.K_B"], z[f"{MIXED}.K_C"], z[f"{MIXED}.K_D"])
    assert syn["order"] == K.nstates == s["controllers"][MIXED]["order"]
    # the margin recomputed on an LFT built here from the study (own trim), the controller read back
    lft = study_lft(study, parse_parameters(SECTION["parameters"], build_model(study.vehicle)))
    r = robust_stability_margin(lft, K, np.logspace(-3, 2, 5))
    m = s["controllers"][MIXED]["margin"]
    assert m["lower"] == pytest.approx(r.margin_lower, rel=1e-6)
    # closed loop stable at the nominal and at the guaranteed box's vertices (hand-assembled eigenvalues)
    k = 0.999 * m["lower"]
    for d in ([0, 0], [k, k], [k, -k], [-k, k], [-k, -k]):
        assert np.linalg.eigvals(_closed_loop_A(lft, K, np.array(d, float))).real.max() < 0
    # the mixed design beats the short complex-block design on its own problem and on the margin
    mm, cd = syn["mixed_mu"], syn["complex_design_on_same_problem"]
    assert mm["mu_lower_bound_peak"] <= mm["mu_upper_bound_peak"] * (1 + 1e-9)
    assert cd["mu_lower_bound_peak"] <= cd["mu_upper_bound_peak"] * (1 + 1e-9)
    assert mm["mu_upper_bound_peak"] < cd["mu_lower_bound_peak"]
    assert m["lower"] > s["controllers"]["mu"]["margin"]["upper"]
    # every iterate's mixed bound listed; the kept one is the lowest
    peaks = [it["mixed_mu_upper_bound_peak"] for it in syn["iterations"]]
    assert peaks[syn["selected_iteration"]] == min(peaks)
    # simulated with the design mu artifact's anti-windup (scheme, limits, weight, sample time) on the 9-state
    # plant: a copy of the plant beside the mixed controller's own states (design_mu.yaml read here)
    aw, mu_aw = syn["anti_windup"], read_artifact(out / "design_mu.yaml").summary["anti_windup"]
    assert {k: aw[k] for k in ("scheme", "limits", "weight", "sample_time_s")} == \
        {k: mu_aw[k] for k in ("scheme", "limits", "weight", "sample_time_s")}
    assert aw["scheme"] == "model_recovery" and aw["controller_states"] == K.nstates
    assert aw["copy_states"] == mu_aw["copy_states"] == 9 and aw["copy_spectral_radius"] < 1
    assert aw["scheme"] in syn["simulated_as"]
    # nonlinear check of the mixed design in case A, as for the other controllers
    rows = {row["set"]: row for row in s["controllers"][MIXED]["nonlinear"]}
    assert "A" in rows["nominal"]["cases"] and rows["nominal"]["linear_stable"]


def test_robust_performance_entries(syn_run):
    _, _, art = syn_run
    for name, c in art.summary["controllers"].items():
        rp = c["robust_performance"]
        assert rp["upper_label"].startswith("mu upper bound") and rp["lower_label"].startswith("mu lower bound")
        assert rp["lower_peak"] <= rp["upper_peak"] * (1 + 1e-9)
        # RP mu >= RS mu of the same ranges (sub-structure): >= 1 / (the destabilising set's scaling)
        assert rp["upper_peak"] >= 1.0 / c["margin"]["upper"] * (1 - 1e-6)
        assert rp["achieved"] == (rp["upper_peak"] < 1.0)
        rpz = read_record(art).robust_performance[name]
        om, up = rpz.omega, rpz.mu_upper
        assert om.shape == up.shape and np.max(up) <= rp["upper_peak"] * (1 + 1e-12)


def test_report_and_rerun(syn_run, tmp_path):
    out, study, art = syn_run
    run_stage("report", study, out)
    html = (out / "report.html").read_text()
    assert "Mixed-mu synthesis with the parametric blocks" in html
    assert "Robust performance over the ranges" in html
    rp = art.summary["controllers"][MIXED]["robust_performance"]
    assert f'<td class="n rp-upper">{format(rp["upper_peak"], ".4g")} [' in html
    # the synthesis settings are part of the section: an edit reruns the stage, named
    import copy
    section = copy.deepcopy(SECTION)
    section["synthesis"]["range_scale"] = 0.5
    shutil.copy(study.vehicle_path, tmp_path / "nps_auv2.yaml")
    edited = load_study(_write_spec(tmp_path, study.path, section))
    assert why_stale(stage("robustness"), edited, out) == ("spec section 'robustness' changed: "
                                                           "robustness.synthesis.range_scale 1 -> 0.5")


def test_cli_summary_lines(syn_run, capsys):
    # the lines `auvctl robustness` prints, from the artifact's numbers (each labelled as a bound)
    from auvctl.cli import _print_robustness_summary
    _, _, art = syn_run
    _print_robustness_summary(art.summary)
    text = capsys.readouterr().out
    mm = art.summary["synthesis"]["mixed_mu"]
    assert (f"mixed-mu design over 1 x the ranges: order {art.summary['synthesis']['order']}, mixed mu "
            f"{mm['mu_upper_bound_peak']:.4g} (upper bound) .. {mm['mu_lower_bound_peak']:.4g} (lower bound)") in text
    rp = art.summary["controllers"][MIXED]["robust_performance"]
    assert (f"  robust performance over the ranges: mu {rp['upper_peak']:.4g} (upper bound) .. "
            f"{rp['lower_peak']:.4g} (lower bound)") in text


def test_summary_with_synthesis_round_trips_through_its_record(syn_run):
    # Expected: the stage's own manifest as yaml.safe_load reads it (the second reader): with the mixed-mu design
    # the summary read into RobustnessSummary and written back (non-finite numbers as to_plain's strings) is the
    # same mapping, keys in the same order; the design's entry stays a mapping (robustness_records' docstring)
    import yaml

    from auvctl.artifacts import to_plain
    from auvctl.robustness_records import RobustnessSummary
    out, _, _ = syn_run
    s = yaml.safe_load((out / rob_stage.MANIFEST).read_text())["summary"]
    rec = RobustnessSummary.from_dict(s)
    assert MIXED in rec.controllers and rec.synthesis["mixed_mu"] == s["synthesis"]["mixed_mu"]
    back = to_plain(rec.to_dict())
    assert back == s and list(back) == list(s) and list(back["controllers"]) == list(s["controllers"])
    assert all(list(back["controllers"][n]["margin"]) == list(c["margin"]) for n, c in s["controllers"].items())
