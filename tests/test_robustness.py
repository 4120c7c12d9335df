"""The robustness stage (issue 15): spec section, artifact, nonlinear check, report chapter, rerun.

References: the library (auvctl.analysis.robust_margin) called directly on an LFT built
here from the study (auvctl.analysis.parametric.study_lft, its own trim) for the
stage's numbers; closed-loop eigenvalues assembled by hand from the perturbed plant
and the controller for the destabilising set; the campaign's perturbation with factors
(not the stage's offsets) and a direct simulation for the nonlinear check; closed-form
normalisation for the campaign's sample scalings.
"""

import copy
import shutil

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from auvctl.analysis.parametric import apply_parameters, parse_parameters, study_lft
from auvctl.analysis.robust_margin import CHANNELS, robust_stability_margin, worst_case_gain
from auvctl.artifacts import read_artifact
from auvctl.analysis.parameter_sets import perturbed_vehicle, sample_scalings
from auvctl.campaign.worker import CampaignJob, apply_sample, evaluate_run
from auvctl.cli import main
from auvctl.errors import SpecError
from auvctl.pipeline import run_pipeline, run_stage, stage, why_stale
from auvctl.report import robustness_section
from auvctl.simulation.runner import simulate
from auvctl.spec import ROBUST_CHANNELS, load_study
from auvctl.stages import robustness as rob_stage
from auvctl.stages.robustness import linear_controllers
from auvctl.stages.simulate import load_controllers, scenarios_from_spec, settings_from_spec
from auvctl.vehicle.model import build_model

CRITERIA = {"steady_state_error_max": 0.05, "peak_error_max": 0.12}
SECTION = {"parameters": [{"name": "hull.Muw", "relative": 0.3}, {"name": "hull.Zw", "relative": [-0.3, 0.2]}],
           "frequency": {"points": 5}, "controllers": ["smc", "mu"],
           "nonlinear": {"scenarios": ["A"], "pass_criteria": CRITERIA}}


@pytest.fixture(autouse=True, scope="module")
def _single_threaded_blas():
    # as auvctl's commands run (auvctl.threads): threaded BLAS on small matrices is slow on a busy machine
    from threadpoolctl import threadpool_limits
    with threadpool_limits(limits=1):
        yield


def _write_spec(folder, small_study, section):
    data = yaml.safe_load(small_study.read_text())
    data["robustness"] = section
    (folder / "study.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    return folder / "study.yaml"


@pytest.fixture(scope="module")
def rob_run(small_run, tmp_path_factory):
    """A copy of small_run (linearize and the designs) with a robustness section (2 hull terms,
    5 frequencies, smc and mu, case A), the stage run once. Returns (out dir, study)."""
    out, spec = small_run
    d = tmp_path_factory.mktemp("robustness")
    shutil.copy(spec.parent / "nps_auv2.yaml", d / "nps_auv2.yaml")
    shutil.copytree(out, d / "out")
    study = load_study(_write_spec(d, spec, SECTION))
    run_stage("robustness", study, d / "out")
    return d / "out", study


def test_spec_errors_all_at_once(small_run, tmp_path):
    # every problem of the section in one error, each naming its key path (expected values: the
    # vehicle's nominal zg = 0.061 m and the schema's stated ranges)
    _, spec = small_run
    shutil.copy(spec.parent / "nps_auv2.yaml", tmp_path / "nps_auv2.yaml")
    bad = {"parameters": [{"name": "hull.Foo", "relative": 0.3}, {"name": "hull.Zw", "relative": [0.1, 0.2]},
                          {"name": "body.zg", "absolute": [1.0, 2.0]}, {"name": "hull.Muw", "relative": 1.5},
                          {"name": "hull.Nv"}],
           "frequency": {"min": 10.0, "max": 1.0}, "worst_case_gain": ["S_i"], "nonlinear": {"scenarios": ["Z"]},
           "controllers": ["lqr"], "frequncy": 1}
    with pytest.raises(SpecError) as exc:
        load_study(_write_spec(tmp_path, spec, bad))
    keys = [e.key for e in exc.value.errors]
    assert keys == ["robustness.frequncy", "robustness.parameters[3].relative", "robustness.worst_case_gain[0]",
                    "robustness.parameters[0].name", "robustness.parameters[1].relative",
                    "robustness.parameters[2].absolute", "robustness.parameters[4].relative",
                    "robustness.frequency.max", "robustness.nonlinear.scenarios[0]",
                    "robustness.nonlinear.pass_criteria"], keys
    text = str(exc.value)
    assert "did you mean 'frequency'?" in text
    assert "expected [low, high] with low < nominal = 0.061 < high, got [1.0, 2.0]" in text
    assert "expected exactly one of relative or absolute, got neither" in text
    assert "expected a scenario name of simulate.scenarios: A, B, C, got 'Z'" in text
    # one source of parameters; from_campaign needs a campaign section (small_run has none)
    with pytest.raises(SpecError, match=r"robustness.from_campaign: expected a campaign section"):
        load_study(_write_spec(tmp_path, spec, {"from_campaign": True, "nonlinear": {"scenarios": []}}))
    with pytest.raises(SpecError, match=r"robustness.parameters: expected a list of uncertain parameters"):
        load_study(_write_spec(tmp_path, spec, {"nonlinear": {"scenarios": []}}))
    with pytest.raises(SpecError, match=r"robustness.nonlinear.pass_criteria: expected pass criteria"):
        load_study(_write_spec(tmp_path, spec, {"parameters": SECTION["parameters"]}))


def test_channels_and_artifact_names_agree():
    # the spec's channel names are the library's; the report reads the stage's manifest and kind
    assert ROBUST_CHANNELS == CHANNELS
    assert (robustness_section.MANIFEST, robustness_section.KIND) == (rob_stage.MANIFEST, rob_stage.KIND)
    assert stage("robustness").manifest == rob_stage.MANIFEST


def _closed_loop_A(lft, K, delta):
    """Closed-loop state matrix by hand: x' = A x + B u, u = Ck xk - Dk y, xk' = Ak xk - Bk y, y = C x."""
    A, B, C, _ = lft.evaluate(delta)
    Ak, Bk, Ck, Dk = (np.asarray(m, float) for m in (K.A, K.B, K.C, K.D))
    return np.block([[A - B @ Dk @ C, B @ Ck], [-Bk @ C, Ak]])


def test_artifact_numbers_equal_the_library(rob_run):
    # reference: robust_stability_margin / worst_case_gain called here on an LFT built from the study
    # (study_lft trims again) with the same controllers and grid; the destabilising set checked on
    # hand-assembled closed-loop eigenvalues
    out, study = rob_run
    art = read_artifact(out / rob_stage.MANIFEST, kind=rob_stage.KIND)
    model = build_model(study.vehicle)
    lft = study_lft(study, parse_parameters(SECTION["parameters"], model))
    Ks, _ = linear_controllers(out, ["smc", "mu"])
    omega = np.logspace(-3, 2, 5)
    assert list(art.summary["controllers"]) == ["smc", "mu"]
    for name, K in Ks.items():
        c = art.summary["controllers"][name]
        r = robust_stability_margin(lft, K, omega)
        m = c["margin"]
        assert m["lower"] == pytest.approx(r.margin_lower, rel=1e-9)
        assert m["upper"] == pytest.approx(r.margin_upper, rel=1e-9)
        assert m["lower_label"] == "guaranteed (from mu upper bound)"
        assert m["upper_label"] == "destabilising set found (upper bound on the margin)"
        assert m["lower"] <= m["upper"] * (1 + 1e-9)
        np.testing.assert_allclose(art.arrays[f"{name}.mu_upper"], r.mu_upper, rtol=1e-9)
        d = np.array([row["delta"] for row in m["destabilising_set"]])
        assert np.abs(d).max() == pytest.approx(m["upper"], rel=1e-12)
        assert np.linalg.eigvals(_closed_loop_A(lft, K, d)).real.max() > 0
        assert np.linalg.eigvals(_closed_loop_A(lft, K, 0.999 * d)).real.max() < 0
        for row, p in zip(m["destabilising_set"], lft.parameters):
            assert row["value"] == pytest.approx(p.value(row["delta"]), rel=1e-12) and row["nominal"] == p.nominal
        scale = 1.0 if r.margin_lower > 1 else rob_stage.WCG_SCALE_FRACTION * r.margin_lower
        g = worst_case_gain(lft, K, "S_o", omega, scale=scale, margin=r)
        wg = c["worst_case_gain"]["S_o"]
        assert wg["scale"] == pytest.approx(scale, rel=1e-12)
        assert wg["gain_upper"] == pytest.approx(g.gain_upper, rel=1e-9)
        assert wg["gain_lower"] == pytest.approx(g.gain_lower, rel=1e-9)
        assert wg["gain_lower"] <= wg["gain_upper"] * (1 + 1e-9)
    assert art.provenance["pipeline"]["stage"] == "robustness"


def test_nonlinear_check_is_the_campaign_simulation(rob_run):
    # reference: the campaign's perturbation with relative factors (the stage passes offsets),
    # simulate() and the campaign's verdict, called here for the SMC's destabilising set
    out, study = rob_run
    art = read_artifact(out / rob_stage.MANIFEST)
    c = art.summary["controllers"]["smc"]
    rows = {r["set"]: r for r in c["nonlinear"]}
    assert set(rows) == {"nominal", "destabilising", "destabilising_at_range", "worst_gain_S_o"}
    assert rows["destabilising"]["linear_stable"] is False and rows["destabilising_at_range"]["linear_stable"]
    lin = read_artifact(out / "linearize.yaml").arrays
    params = parse_parameters(SECTION["parameters"], build_model(study.vehicle))
    values = rows["destabilising"]["values"]
    job = CampaignJob(vehicle=study.vehicle, x_trim=lin["x_trim"], u_trim=lin["u_trim"], controllers=(),
                      scenarios=(), settings=None, parameters=tuple({"name": p.name, "mode": "relative"} for p in params),
                      seed=0, criteria={}, settling_band=0.0, final_window=0.0)
    model, x0, _ = apply_sample(job, {p.name: v / p.nominal for p, v in zip(params, values)})
    sim = study.spec["simulate"]
    sc = next(s for s in scenarios_from_spec(sim) if s.name == "A")
    ctrl = load_controllers(out, ["smc"])[0][0]
    res = simulate(model, x0, lin["u_trim"], ctrl, sc, settings_from_spec(sim))
    ref = evaluate_run(res, sc, CRITERIA, sim["settling_band"], sim["final_window"])
    got = rows["destabilising"]["cases"]["A"]
    assert got["passed"] == bool(ref[0] > 0.5)
    assert got["iae_sum"] == pytest.approx(ref[2], rel=1e-6)
    np.testing.assert_allclose(art.arrays["smc.destabilising.A.t"], res.t)
    # the nominal row is the unperturbed vehicle: every factor 1
    assert rows["nominal"]["values"] == [p.nominal for p in params]


def test_perturbed_vehicle_matches_the_lft_perturbation(study):
    # second implementation: auvctl.analysis.parametric.apply_parameters (which the LFT is exact for)
    # against the campaign's perturbation used by the nonlinear check (hull, fins, mass, added mass)
    model = build_model(study.vehicle)
    params = parse_parameters([{"name": "hull.Muq", "relative": 0.3}, {"name": "fins.lift_slope", "relative": 0.2},
                               {"name": "body.zg", "relative": 0.2}, {"name": "body.Iyy", "relative": 0.1},
                               {"name": "hull.Mqdot", "relative": 0.3}], model)
    values = [p.value(d) for p, d in zip(params, (0.7, -0.4, 0.9, -1.0, 0.5))]
    got, _ = perturbed_vehicle(study.vehicle, np.zeros(12), params, values)
    ref = apply_parameters(model, params, values)
    for attr in ("M", "M_A", "M_inv", "r_g", "inertia"):
        np.testing.assert_allclose(getattr(got, attr), getattr(ref, attr), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(got.hull.coefficients, ref.hull.coefficients, rtol=1e-12)
    np.testing.assert_allclose(got.fins.lift_slope, ref.fins.lift_slope, rtol=1e-12)
    assert got.weight == ref.weight


def test_sample_scalings_closed_form(study):
    # +/-30 % ranges: factor 1.3 is delta 1, 0.85 is -0.5; an unsampled parameter counts as nominal;
    # an absolute offset of -0.0061 m on zg (nominal 0.061, +/-20 %) is delta -0.5
    model = build_model(study.vehicle)
    params = parse_parameters([{"name": "hull.Muw", "relative": 0.3}, {"name": "hull.Zw", "relative": 0.3},
                               {"name": "body.zg", "relative": 0.2}], model)
    camp = [{"name": "hull.Muw", "mode": "relative"}, {"name": "current.speed", "mode": "absolute"},
            {"name": "body.zg", "mode": "absolute"}]
    values = np.array([[1.3, 0.2, 0.0], [0.85, 0.4, -0.0061], [1.0, 0.0, 0.0]])
    got = sample_scalings(params, camp, ["hull.Muw", "current.speed", "body.zg"], values)
    np.testing.assert_allclose(got, [1.0, 0.5, 0.0], atol=1e-12)
    fins = parse_parameters([{"name": "fins.area", "relative": 0.3}], model)
    assert sample_scalings(fins, [{"name": "fins.area", "mode": "absolute"}], ["fins.area"], values[:, :1]) is None


def test_report_chapter_renders(rob_run):
    # the chapter formats the artifact's numbers: its margins appear in the page as the table prints them
    out, study = rob_run
    run_stage("report", study, out)
    html = (out / "report.html").read_text()
    art = read_artifact(out / rob_stage.MANIFEST)
    assert "Robustness to real parameter uncertainty" in html
    for name in ("smc", "mu"):
        m = art.summary["controllers"][name]["margin"]
        assert f'<td class="n margin-lower">{format(m["lower"], ".4g")}</td>' in html
        assert f'<td class="n margin-upper">{format(m["upper"], ".4g")}</td>' in html
    assert "guaranteed (from mu upper bound)" in html
    assert "robustness" in read_artifact(out / "report.yaml").summary["sections"]


def test_rerun_skips_and_names_the_changed_key(rob_run, tmp_path):
    # provenance rule of auvctl.pipeline: unchanged inputs skip; an edited key reruns, named
    out, study = rob_run
    outcome = run_pipeline(study, out, only=["robustness"])[0]
    assert (outcome.ran, outcome.reason) == (False, "up to date")
    section = copy.deepcopy(SECTION)
    section["frequency"]["points"] = 6
    shutil.copy(study.vehicle_path, tmp_path / "nps_auv2.yaml")
    edited = load_study(_write_spec(tmp_path, study.path, section))
    assert why_stale(stage("robustness"), edited, out) == ("spec section 'robustness' changed: "
                                                           "robustness.frequency.points 5 -> 6")


def test_cli_refuses_a_spec_without_the_section(small_run):
    out, spec = small_run
    res = CliRunner().invoke(main, ["robustness", str(spec), "-o", str(out)])
    assert res.exit_code != 0
    assert "robustness: expected a robustness section" in res.output, res.output


def test_campaign_placed_beside_the_margin(study):
    # counts from a stub campaign artifact of 4 samples (values chosen so that the scalings are,
    # in closed form, 1.0, 0.5, 0.2, 0.9 for +/-30 % on Muw): with a guaranteed margin of 0.6,
    # samples 2 and 3 lie inside the box; sample 2 failed, so the smallest failing scaling is 0.5
    from types import SimpleNamespace

    from auvctl.stages.robustness import _campaign_summary
    params = parse_parameters([{"name": "hull.Muw", "relative": 0.3}], build_model(study.vehicle))
    metrics = np.zeros((4, 1, 1, 7))
    metrics[:, 0, 0, 0] = [1, 0, 1, 1]        # passed
    art = SimpleNamespace(
        summary={"parameters": [{"name": "hull.Muw", "mode": "relative"}, {"name": "current.speed", "mode": "absolute"}],
                 "results": {"A": {"smc": {"samples": 4, "success_rate": 0.75, "success_rate_ci95": [0.3, 0.95]}}}},
        arrays={"indices": np.arange(4), "controllers": np.array(["smc"]), "scenarios": np.array(["A"]),
                "parameter_names": np.array(["hull.Muw", "current.speed"]),
                "metric_names": np.array(["passed", "diverged", "iae_sum", "peak_error_max", "steady_state_error_max",
                                          "fin_saturated_fraction", "fin_rate_rms_deg_s"]),
                "values": np.array([[1.3, 0.1], [0.85, 0.2], [1.06, 0.0], [0.73, 0.4]]), "metrics": metrics})
    got = _campaign_summary(art, "smc", params, 0.6, ["A"]).to_dict()
    row = got["scenarios"]["A"]
    assert (row["samples_inside_guaranteed_box"], row["passed_inside_guaranteed_box"]) == (2, 1)
    assert row["smallest_failing_scaling"] == pytest.approx(0.5) and row["largest_sample_scaling"] == pytest.approx(1.0)
    assert row["success_rate"] == 0.75 and got["other_campaign_parameters"] == ["current.speed"]
    assert _campaign_summary(art, "mu", params, 0.6, ["A"]) is None


def test_record_round_trip_through_the_artifact(rob_run, tmp_path):
    # Expected: the artifact's own NPZ file as numpy.load reads it (the second reader): RobustnessRecord read from it
    # and written back gives the same keys and bit-identical arrays; its groups are the spec's controllers,
    # channels and parameter sets (SECTION: smc and mu, case A)
    from auvctl.artifacts import read_artifact, write_artifact
    from auvctl.records import read_record
    from auvctl.result_records import RobustnessRecord
    out, _ = rob_run
    art = read_artifact(out / rob_stage.MANIFEST, kind=rob_stage.KIND)
    rec = read_record(art)
    assert type(rec) is RobustnessRecord
    with np.load(out / "robustness.npz") as z:
        raw = {k: z[k] for k in z.files if k != "_provenance"}
    arrays = rec.to_npz()
    assert set(arrays) == set(raw)
    for k, v in raw.items():
        assert arrays[k].dtype.kind == v.dtype.kind and np.array_equal(arrays[k], v), k
    assert set(rec.margins) == set(art.summary["controllers"])
    for name, c in art.summary["controllers"].items():
        assert set(rec.gains.get(name, {})) == set(c["worst_case_gain"])
        assert set(rec.runs[name]) == {r["set"] for r in c["nonlinear"]}
    path = write_artifact(tmp_path / rob_stage.MANIFEST, art.provenance | {"parents": []}, art.summary, arrays)
    assert read_record(read_artifact(path, kind=rob_stage.KIND)) == rec


def test_summary_round_trips_through_its_record(rob_run):
    # Expected: the stage's own manifest as yaml.safe_load reads it (the second reader): the summary read into
    # RobustnessSummary and written back (non-finite numbers as to_plain's strings) is the same mapping with the
    # keys in the same order, so every key the stage writes is a field of a record, and no more; its controllers
    # and channels are the spec's (SECTION: smc and mu, case A); a missing key is named with its path
    from auvctl.artifacts import to_plain
    from auvctl.errors import ArtifactError
    from auvctl.robustness_records import RobustnessSummary
    out, _ = rob_run
    s = yaml.safe_load((out / rob_stage.MANIFEST).read_text())["summary"]
    rec = RobustnessSummary.from_dict(s)
    assert list(rec.controllers) == ["smc", "mu"] and [p.name for p in rec.parameters] == ["hull.Muw", "hull.Zw"]
    assert rec.controllers["smc"].nonlinear[0].set == "nominal" and "A" in rec.controllers["smc"].nonlinear[0].cases
    assert rec.controllers["mu"].margin.lower_label == s["controllers"]["mu"]["margin"]["lower_label"]
    back = to_plain(rec.to_dict())
    assert back == s and list(back) == list(s)
    for name, c in s["controllers"].items():
        b = back["controllers"][name]
        assert list(b) == list(c) and list(b["margin"]) == list(c["margin"])
        assert list(b["robust_performance"]) == list(c["robust_performance"])
        assert all(list(b["worst_case_gain"][ch]) == list(g) for ch, g in c["worst_case_gain"].items())
        assert all(list(x) == list(y) for x, y in zip(b["nonlinear"], c["nonlinear"]))
    margin = {k: v for k, v in s["controllers"]["smc"]["margin"].items() if k != "upper_label"}
    bad = {**s, "controllers": {"smc": {**s["controllers"]["smc"], "margin": margin}}}
    with pytest.raises(ArtifactError, match=r"^robustness.yaml.controllers.smc.margin: expected the key "
                                            r"'upper_label'.*robustness stage"):
        RobustnessSummary.from_dict(bad)


def test_single_real_parameter_margin_is_not_above_its_destabilising_set(rob_run):
    # regression (found 2026-12-20): hull.Kp alone, one real scalar, so real mu peaks in a spike of zero
    # width at the crossing frequency. The bisection along a ray started from t_max = 1 / (mu lower bound
    # ~1e-15) stopped 1e-3 short of the crossing after 50 halvings, the refinement then sampled mu beside
    # the spike and the "guaranteed" margin came out at 10.7 above the destabilising set at 8.65. Reference:
    # the closed-loop eigenvalues by hand (_closed_loop_A): unstable just above margin_upper, stable just
    # below, and the guarantee (1 / mu upper bound) never above it.
    out, study = rob_run
    model = build_model(study.vehicle)
    lft = study_lft(study, parse_parameters([{"name": "hull.Kp", "relative": 0.3}], model))
    Ks, _ = linear_controllers(out, ["smc"])
    r = robust_stability_margin(lft, Ks["smc"], np.logspace(-3, 2, 12))
    assert np.isfinite(r.margin_upper)
    assert not r.grid_missed_peak
    assert r.margin_lower <= r.margin_upper * (1 + 1e-9)
    d = r.destabilising_delta / r.margin_upper
    assert np.linalg.eigvals(_closed_loop_A(lft, Ks["smc"], d * r.margin_upper * (1 + 1e-6))).real.max() > 0
    assert np.linalg.eigvals(_closed_loop_A(lft, Ks["smc"], d * r.margin_upper * (1 - 1e-6))).real.max() < 0
