"""The artifact contract (auvctl/contract.py): names agree with the stages and the pipeline.

Expected values: the pipeline's own table (auvctl.pipeline.STAGES: a stage's manifest is
``<module_name>.yaml``) and the stage modules' MANIFEST/KIND, which must be the contract's.
"""

import importlib

import pytest

from auvctl import contract
from auvctl.pipeline import CAMPAIGN, STAGES, SWEEP


@pytest.mark.parametrize("st", [*STAGES, CAMPAIGN, SWEEP], ids=lambda s: s.name)
def test_every_stage_writes_the_contract_artifact(st):
    name = next(a for a in contract.ARTIFACTS if a.stage == st.name)
    assert name.manifest == f"{st.module_name}.yaml"
    module = importlib.import_module(f"auvctl.stages.{st.module_name}")
    assert (module.MANIFEST, module.KIND) == name.requires


def test_names_are_unique_and_looked_up():
    assert len({a.manifest for a in contract.ARTIFACTS}) == len({a.kind for a in contract.ARTIFACTS}) \
        == len(contract.ARTIFACTS)
    assert contract.by_manifest("design_mu.yaml") is contract.DESIGN_MU
    assert contract.DESIGN_MU.npz == "design_mu.npz"
    with pytest.raises(KeyError, match="no stage writes a manifest called 'nope.yaml'"):
        contract.by_manifest("nope.yaml")


def test_report_sections_require_contract_artifacts():
    from auvctl.report import required_artifacts
    known = {a.manifest: a.kind for a in contract.ARTIFACTS}
    for manifest, kind in required_artifacts().items():
        assert known[manifest] == kind


# --- typed records of the artifacts (auvctl/records.py) ---------------------------------------
# Expected values: the artifact's own NPZ file as numpy.load reads it (the second reader): a record read
# from it and written back must give the same keys and bit-identical arrays, and reading that again the
# same record.

@pytest.fixture(scope="module")
def result_run(small_run, tmp_path_factory):
    """small_run's folder (copied) with the result stages run on it: analyze, simulate and a 2-sample campaign,
    all three controllers, and a case whose name has a dot (the key prefix splits at the controller's dot)."""
    import shutil

    import yaml

    from auvctl.spec import load_study
    from auvctl.stages import analyze, campaign, simulate
    src, study_path = small_run
    d = tmp_path_factory.mktemp("result_run")
    shutil.copy(study_path.parent / "nps_auv2.yaml", d / "nps_auv2.yaml")
    data = yaml.safe_load(study_path.read_text())
    data["simulate"] = {"controllers": ["smc", "mu", "lqr"], "scenarios": [{
        "name": "ramp.short", "duration": 2.0, "references": {"psi": {"kind": "ramp", "start": 0.5, "rate": 0.1,
                                                                      "amplitude": 0.05}}}]}
    data["campaign"] = {"samples": 2, "chunk_size": 2, "scenarios": ["ramp.short"], "controllers": ["smc", "mu"],
                        "pass_criteria": {"steady_state_error_max": 0.05, "peak_error_max": 0.12},
                        "parameters": [{"name": "hull.Nv", "distribution": "uniform", "low": 0.9, "high": 1.1}]}
    (d / "study.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    study = load_study(d / "study.yaml")
    out = d / "out"
    shutil.copytree(src, out)
    analyze.run(study, out)
    simulate.run(study, out)
    campaign.run(study, out, workers=1)
    return out


_DESIGN = ["LINEARIZE", "DESIGN_SMC", "DESIGN_MU", "DESIGN_LQR"]
_RESULTS = ["ANALYZE", "SIMULATE", "CAMPAIGN"]


def test_every_npz_artifact_has_a_record():
    # Expected: every stage that passes arrays to write_artifact (grep 'write_artifact(' in auvctl/stages);
    # robustness's round trip is in tests/test_robustness.py (its fixture runs the stage), mission's in
    # tests/test_mission.py (its fixture two_speeds), sweep's in tests/test_sweep.py
    from auvctl.records import RECORDS
    assert {a.stage for a in RECORDS} == {getattr(contract, n).stage
                                          for n in _DESIGN + _RESULTS + ["ROBUSTNESS", "MISSION", "SWEEP"]}


@pytest.mark.parametrize("name", _DESIGN + _RESULTS)
def test_record_round_trip_through_the_artifact(request, tmp_path, name):
    import numpy as np

    from auvctl.artifacts import read_artifact, write_artifact
    from auvctl.records import RECORDS, read_record
    out = request.getfixturevalue("result_run") if name in _RESULTS else request.getfixturevalue("small_run")[0]
    art_name = getattr(contract, name)
    art = read_artifact(out / art_name.manifest, kind=art_name.kind)
    rec = read_record(art)
    assert type(rec) is RECORDS[art_name]
    with np.load(out / art_name.npz) as z:
        raw = {k: z[k] for k in z.files if k != "_provenance"}
    arrays = rec.to_npz()
    assert set(arrays) == set(raw)  # every key of the artifact is a field of its record, and no more
    for k, v in raw.items():
        assert arrays[k].dtype.kind == v.dtype.kind and np.array_equal(arrays[k], v), k
    # through write_artifact/read_artifact again
    path = write_artifact(tmp_path / art_name.manifest, art.provenance | {"parents": []}, art.summary, arrays)
    assert read_record(read_artifact(path, kind=art_name.kind)) == rec


# the YAML summaries with a typed record (issue 14) and the test that walks a real artifact through it
SUMMARY_RECORDS = {
    "analyze": ("auvctl.result_summaries", "AnalyzedControllerSummary", "tests/test_contract.py"),
    "simulate": ("auvctl.simulation.metrics_record", "RunMetrics", "tests/test_contract.py"),
    "mission": ("auvctl.simulation.mission_metrics_record", "MissionSummary", "tests/test_mission.py"),
    "schedule": ("auvctl.schedule_records", "ScheduleSummary", "tests/test_schedule.py"),
    "compare": ("auvctl.comparison", "Comparison", "tests/test_report_sections.py"),
    "variants": ("auvctl.variant_records", "VariantsSummary", "tests/test_report_sections.py"),
    "robustness": ("auvctl.robustness_records", "RobustnessSummary", "tests/test_robustness.py"),
    "campaign": ("auvctl.campaign_records", "CampaignSummary", "tests/test_contract.py"),
    "sweep": ("auvctl.sweep_records", "SweepSummary", "tests/test_sweep.py"),
    "report": ("auvctl.report_records", "ReportSummary", "tests/test_report.py"),
}
#: the YAML summaries still read as plain mappings (none left: issue 14's last gap closed)
SUMMARIES_WITHOUT_RECORD: set = set()


def test_yaml_summaries_with_records():
    # Expected: the list above against auvctl.contract's artifacts (every artifact past the design stages is in
    # exactly one of the two sets), the named classes (each has from_dict and to_dict) and their test files (each
    # reads its record)
    import importlib
    design = {getattr(contract, n).stage for n in _DESIGN}
    assert set(SUMMARY_RECORDS) | SUMMARIES_WITHOUT_RECORD == {a.stage for a in contract.ARTIFACTS} - design
    assert not set(SUMMARY_RECORDS) & SUMMARIES_WITHOUT_RECORD
    from pathlib import Path
    root = Path(__file__).resolve().parent.parent
    for stage_name, (module, cls, test_file) in SUMMARY_RECORDS.items():
        rec = getattr(importlib.import_module(module), cls)
        assert callable(getattr(rec, "from_dict")) and callable(getattr(rec, "to_dict", None)), stage_name
        assert f"{cls}.from_dict" in (root / test_file).read_text(), (stage_name, test_file)


def test_record_names_a_missing_array():
    import numpy as np

    from auvctl.errors import ArtifactError
    from auvctl.records import MuControllerRecord
    z = {"K_A": np.zeros((1, 1)), "K_B": np.zeros((1, 2)), "K_C": np.zeros((2, 1)), "sample_time": np.array(0.1)}
    with pytest.raises(ArtifactError, match="x.npz: expected the arrays K_D of a MuControllerRecord"):
        MuControllerRecord.from_npz(z, "x.npz")
    z["K_D"] = np.zeros((2, 2))
    assert MuControllerRecord.from_npz(z).aw_scheme is None and not MuControllerRecord.from_npz(z).has_anti_windup


def test_linearize_record_names_a_missing_array_and_documents_units():
    # Expected: the keys the linearize stage wrote before LinearizeRecord (stages/linearize.py's arrays dict);
    # a missing one is named with the file, as for the controller records.
    import numpy as np

    from auvctl.errors import ArtifactError
    from auvctl.records import RECORDS, LinearizeRecord
    assert RECORDS[contract.LINEARIZE] is LinearizeRecord
    assert set(LinearizeRecord.units()) == {
        "A", "B", "C", "D", "states", "inputs", "outputs", "A_full", "B_full", "full_states", "full_inputs",
        "x_trim", "u_trim", "poles", "mode_shapes", "detailed_modes", "omega", "sigma", "channel_gain"}
    assert all(unit and doc for unit, doc in LinearizeRecord.units().values())
    with pytest.raises(ArtifactError, match="lin.npz: expected the arrays .*x_trim.* of a LinearizeRecord"):
        LinearizeRecord.from_npz({"A": np.zeros((1, 1))}, "lin.npz")


def test_result_records_group_by_controller_and_case(result_run):
    # Expected: the controllers and cases the stages were asked for (the result_run fixture's spec); the case
    # name "ramp.short" contains a dot, the controller names do not
    from auvctl.artifacts import read_artifact
    from auvctl.records import read_record
    ana = read_record(read_artifact(result_run / contract.ANALYZE.manifest))
    assert list(ana.controllers) == list(read_artifact(result_run / contract.ANALYZE.manifest).summary["controllers"])
    assert set(ana.controllers) == {"smc", "mu", "lqr"}
    for c in ana.controllers.values():
        assert c.sigma_S.shape == (ana.omega.size, 2)
    sim = read_record(read_artifact(result_run / contract.SIMULATE.manifest))
    assert list(sim.cases) == ["ramp.short"] and set(sim.cases["ramp.short"]) == {"smc", "mu", "lqr"}
    run = sim.run("ramp.short", "mu")
    assert run.x.shape == (run.t.size, 12) and run.linear_x is not None and run.attitude.shape == (run.t.size, 3)
    camp = read_record(read_artifact(result_run / contract.CAMPAIGN.manifest))
    assert camp.scenarios == ("ramp.short",) and camp.controllers == ("smc", "mu")
    assert set(camp.worst["ramp.short"]) == {"smc", "mu"} and camp.column("ramp.short", "mu", "passed").shape == (2,)


def test_result_record_names_a_missing_array_and_its_group():
    # Expected: the message pattern of NpzRecord.from_npz (the file, the key) plus the group's key prefix
    import numpy as np

    from auvctl.errors import ArtifactError
    from auvctl.result_records import AnalyzeRecord, SimulateRecord
    z = {"omega": np.ones(3), "bound_S": np.ones(3), "bound_KS": np.ones(3), "mu.poles": np.zeros(2)}
    with pytest.raises(ArtifactError, match=r"analyze.npz: expected the arrays sigma_S.* \(key prefix 'mu.'\)"):
        AnalyzeRecord.from_npz(z, "analyze.npz")
    with pytest.raises(ArtifactError, match=r"no time series of case 'A', controller 'smc'"):
        SimulateRecord().run("A", "smc")


def test_simulate_summary_metrics_round_trip_through_run_metrics(result_run):
    # Expected: the simulate stage's own manifest as yaml.safe_load reads it (the second reader): every run's
    # metrics read into RunMetrics and written back (non-finite numbers as the strings to_plain stores) give the
    # same mapping, so every key the stage writes is a field of the record, and no more
    from auvctl.artifacts import read_artifact, to_plain
    from auvctl.simulation.metrics_record import RunMetrics
    s = read_artifact(result_run / contract.SIMULATE.manifest).summary
    runs = [(case, ctrl, m) for case, per in s["cases"].items() for ctrl, m in per.items()]
    assert len(runs) == 3
    for case, ctrl, m in runs:
        rec = RunMetrics.from_dict(m, f"cases.{case}.{ctrl}")
        assert rec.linear is not None and rec.nonlinearity is not None and set(rec.channels) == {"phi", "theta", "psi"}
        assert to_plain(rec.to_dict()) == m


def test_campaign_summary_round_trips_through_its_record(result_run):
    # Expected: the campaign stage's own manifest as yaml.safe_load reads it (the second reader): the summary read
    # into CampaignSummary and written back (non-finite numbers as to_plain's strings) is the same mapping with the
    # keys in the same order, so every key the stage writes is a field of a record, and no more; its results and
    # comparisons are the fixture's (2 samples, case ramp.short, smc and mu: one pair compared)
    import yaml

    from auvctl.artifacts import to_plain
    from auvctl.campaign_records import CampaignSummary
    from auvctl.errors import ArtifactError
    s = yaml.safe_load((result_run / contract.CAMPAIGN.manifest).read_text())["summary"]
    rec = CampaignSummary.from_dict(s)
    assert rec.samples == 2 and list(rec.results["ramp.short"]) == ["smc", "mu"]
    assert [c.controllers for c in rec.success_comparisons] == [["smc", "mu"]]
    assert rec.results["ramp.short"]["mu"].worst[0].sample in (0, 1)
    back = to_plain(rec.to_dict())
    assert back == s and list(back) == list(s)
    r, b = s["results"]["ramp.short"]["smc"], back["results"]["ramp.short"]["smc"]
    assert list(b) == list(r) and list(b["worst"][0]) == list(r["worst"][0])
    assert list(back["success_comparisons"][0]) == list(s["success_comparisons"][0])
    # an artifact written before the stage stored the comparisons reads as None (the report recomputes them)
    assert CampaignSummary.from_dict({k: v for k, v in s.items() if k != "success_comparisons"}).success_comparisons \
        is None
    worst = {k: v for k, v in r["worst"][0].items() if k != "diverged"}
    bad = {**s, "results": {"ramp.short": {"smc": {**r, "worst": [worst]}}}}
    with pytest.raises(ArtifactError, match=r"^campaign.yaml.results.ramp.short.smc.worst\[0\]: expected the key "
                                            r"'diverged'.*campaign stage"):
        CampaignSummary.from_dict(bad)


def test_run_metrics_names_a_missing_key():
    # Expected: the message pattern of the records (where, the key, rerun the stage)
    from auvctl.errors import ArtifactError
    from auvctl.simulation.metrics_record import RunMetrics
    with pytest.raises(ArtifactError, match=r"cases.A.smc.channels.psi: expected the key 'ise'"):
        RunMetrics.from_dict({"status": "completed", "simulated_time": 1.0, "channels": {"psi": {"iae": 0.1}},
                              "fins": {}}, "cases.A.smc")


def test_analyze_summary_round_trips_through_its_record(result_run):
    # Expected: the analyze stage's own manifest as yaml.safe_load reads it: every controller's entry read into
    # AnalyzedControllerSummary and written back (non-finite numbers as to_plain's strings) is the same mapping
    from auvctl.artifacts import read_artifact, to_plain
    from auvctl.result_summaries import AnalyzedControllerSummary
    s = read_artifact(result_run / contract.ANALYZE.manifest).summary
    assert set(s["controllers"]) == {"smc", "mu", "lqr"}
    for name, c in s["controllers"].items():
        rec = AnalyzedControllerSummary.from_dict(c, name)
        assert len(rec.loop_margins) == 3 and rec.input_side is not None
        assert to_plain(rec.to_dict()) == c
    with pytest.raises(Exception, match=r"mu.peaks: expected the key 'sigma_max_T'"):
        AnalyzedControllerSummary.from_dict(dict(s["controllers"]["mu"], peaks={"sigma_max_S": 1.0}), "mu")
