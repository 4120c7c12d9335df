"""`auvctl status`, `auvctl diff`, `--json` on run/show/status/diff, `-q`, and the report after a campaign.

Two small runs of one study (a short scenario, a coarse mu grid): A as written, B with one
weight corner edited. Expected values: the key, old and new value are those of the edit the
test makes; the headline metrics are the artifacts' own summaries read back with PyYAML.
"""

import json
import math

import pytest
import yaml
from click.testing import CliRunner

from auvctl.cli import main
from auvctl.pipeline import run_pipeline
from auvctl.spec import builtin_spec_path, load_study

FAST_MU = {"frequency": {"min": 1e-3, "max": 1e3, "points": 30}, "max_iterations": 2, "patience": 1,
           "verification_points": 60,
           "performance_bound": {"log10_corner_freq": 1.29, "level_db": 3.0, "slope_db_per_decade": 20.0,
                                 "floor_db": -60.0}}
FAST_SIM = {"controllers": ["smc", "mu"], "scenarios": [{
    "name": "A", "duration": 4.0,
    "references": {"psi": {"kind": "ramp", "start": 1.0, "rate": 0.1, "amplitude": 0.05}}}]}
CAMPAIGN = {"samples": 2, "chunk_size": 1, "scenarios": ["A"], "controllers": ["smc"],
            "pass_criteria": {"steady_state_error_max": 0.05, "peak_error_max": 0.12},
            "parameters": [{"name": "hull.Nv", "distribution": "uniform", "low": 0.9, "high": 1.1}]}
PARTIAL = ["linearize", "design smc", "design mu", "simulate"]


def _run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def _write(path, corner):
    data = yaml.safe_load(builtin_spec_path("study").read_text())
    data["design_mu"] = {**FAST_MU, "performance_bound": {**FAST_MU["performance_bound"],
                                                           "log10_corner_freq": corner}}
    data["simulate"] = FAST_SIM
    data["campaign"] = CAMPAIGN
    data.pop("design_lqr")
    data.pop("variants", None)
    path.write_text(yaml.safe_dump(data, sort_keys=False))


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("status")
    (d / "nps_auv2.yaml").write_text(builtin_spec_path("nps_auv2").read_text())
    _write(d / "study.yaml", 1.29)
    # A: the whole of `auvctl run`, through the command line, its summary as JSON
    res = _run("run", d / "study.yaml", "-o", d / "a", "--json")
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout)
    # B: the edited corner, the stages the diff reads
    _write(d / "study_b.yaml", 1.0)
    run_pipeline(load_study(d / "study_b.yaml"), d / "b", only=PARTIAL)
    return d, summary


def test_run_json_summary(runs):
    d, s = runs
    assert [x["stage"] for x in s["stages"]] == ["linearize", "design smc", "design mu", "design lqr", "analyze",
                                                 "simulate", "compare", "robustness", "variants", "schedule", "mission",
                                                 "report"]
    assert all(x["ran"] for x in s["stages"] if x["stage"] not in ("design lqr", "robustness", "variants", "schedule",
                                                                     "mission"))
    mu = yaml.safe_load((d / "a" / "design_mu.yaml").read_text())["summary"]
    assert s["mu"]["mu_upper_bound_peak"] == mu["mu_true_plant"]["mu_upper_bound_peak"]
    assert s["mu"]["controller_order"] == mu["controller_order"]
    assert {(r["case"], r["controller"]) for r in s["simulation"]} == {("A", "smc"), ("A", "mu")}
    assert s["report"] == str(d / "a" / "report.html")


def test_status_up_to_date_then_key_level_reason(runs):
    d, _ = runs
    spec = d / "study.yaml"
    res = _run("status", spec, "-o", d / "a")
    assert res.exit_code == 0, res.output
    assert res.output.strip().splitlines()[-1] == f"{d / 'a'}: every stage of auvctl run is up to date"
    # edit one weight corner: design mu and analyze read it; the stages after them follow
    text = spec.read_text()
    spec.write_text(text.replace("log10_corner_freq: 1.29", "log10_corner_freq: 1.1"))
    try:
        res = _run("status", spec, "-o", d / "a")
        assert res.exit_code == 0, res.output
        lines = res.output.strip().splitlines()
        reason = ("spec section 'design_mu' changed: design_mu.performance_bound.log10_corner_freq 1.29 -> 1.1")
        assert lines[0].split() == ["linearize", "up", "to", "date"]
        assert lines[2] == f"design mu   would run: {reason}"
        assert lines[3] == "design lqr  not in the spec: no design_lqr section in the spec"
        assert lines[4] == f"analyze     would run: {reason}"
        assert lines[5] == "simulate    would run: parent artifact 'design mu' would be remade first"
        assert lines[-1] == f"{d / 'a'}: 5 of 7 stages would run (auvctl run)"
        res = _run("status", spec, "-o", d / "a", "--json")
        doc = json.loads(res.stdout)
        mu = next(x for x in doc["stages"] if x["stage"] == "design mu")
        assert mu["changes"] == [{"key": "design_mu.performance_bound.log10_corner_freq", "kind": "changed",
                                  "old": 1.29, "new": 1.1}]
        assert doc["would_run"] == ["design mu", "analyze", "simulate", "compare", "report"]
        camp = next(x for x in doc["stages"] if x["stage"] == "campaign")
        assert camp["command"] == "auvctl campaign" and camp["reason"] == "no artifact yet"
        # -q: the final line only
        res = _run("-q", "status", spec, "-o", d / "a")
        assert res.output.strip() == f"{d / 'a'}: 5 of 7 stages would run (auvctl run)"
    finally:
        spec.write_text(text)


def test_diff_parameters_and_headline_metrics(runs):
    d, _ = runs
    res = _run("diff", d / "a", d / "b")
    assert res.exit_code == 0, res.output
    lines = res.output.splitlines()
    # only the corner differs between the two specs (the edit of _write)
    assert lines[:2] == [f"parameters ({d / 'a'} -> {d / 'b'}):",
                         "  design_mu.performance_bound.log10_corner_freq 1.29 -> 1"]
    # B made no report: the sections only the report reads are named, not compared
    assert lines[2] == (f"  note: recorded in {d / 'a'} only (the other run has no artifact that reads them): "
                        f"name, description")
    doc = json.loads(_run("diff", d / "a", d / "b", "--json").stdout)
    assert [c["key"] for c in doc["parameters"]] == ["design_mu.performance_bound.log10_corner_freq"]
    rows = {m["name"]: m for m in doc["metrics"]}
    for run, side in (("a", "a"), ("b", "b")):
        mu = yaml.safe_load((d / run / "design_mu.yaml").read_text())["summary"]
        assert rows["design mu: mu upper bound peak (true plant)"][side] == mu["mu_true_plant"]["mu_upper_bound_peak"]
        assert rows["design mu: mu lower bound peak (true plant)"][side] == mu["mu_true_plant"]["mu_lower_bound_peak"]
        sim = yaml.safe_load((d / run / "simulate.yaml").read_text())["summary"]["cases"]["A"]["mu"]
        iae = sum(sim["channels"][c]["iae"] for c in ("phi", "theta", "psi"))
        assert rows["case A mu: IAE sum"][side] == pytest.approx(iae, rel=1e-12)
        assert rows["case A mu: fin at rate limit"][side] == pytest.approx(
            100 * sim["fins"]["rate_limit_fraction"], rel=1e-12)
    r = rows["design mu: mu upper bound peak (true plant)"]
    assert r["delta"] == pytest.approx(r["b"] - r["a"], rel=1e-12, abs=1e-15)
    # analyze ran in A only: its rows have no B value
    assert rows["analyze mu: order"]["b"] is None and rows["analyze mu: order"]["delta"] is None
    # the same run against itself: nothing differs
    res = _run("diff", d / "a", d / "a")
    assert res.output.strip().splitlines()[-1].startswith("0 parameter(s) differ; 0 of ")


def test_diff_and_show_refuse_what_is_not_a_run(runs, tmp_path):
    d, _ = runs
    res = _run("diff", d / "a", tmp_path / "nothing")
    assert res.exit_code == 1
    assert res.output.strip() == f"Error: {tmp_path / 'nothing'}: not a run folder (no such folder)"
    bare = tmp_path / "x.npz"
    import numpy as np
    np.savez(bare, K_A=np.zeros((2, 2)))
    res = _run("show", bare)
    assert res.exit_code == 0 and "K_A: float64 (2, 2)" in res.output and "nothing verified" in res.output
    (tmp_path / "y.npz").write_bytes(b"not a zip")
    res = _run("show", tmp_path / "y.npz")
    assert res.exit_code == 1 and "Traceback" not in res.output
    assert res.output.strip() == f"Error: {tmp_path / 'y.npz'}: not a readable NPZ file (numpy.load refused it)"
    # -v: the cause behind the one-line message (numpy's own error)
    res = _run("-v", "show", tmp_path / "y.npz")
    assert res.exit_code == 1 and res.output.strip().splitlines()[1].startswith("  caused by ValueError: ")


def test_show_json_of_a_folder_and_of_an_npz(runs):
    from auvctl.stages import design_mu, linearize
    d, _ = runs
    doc = json.loads(_run("show", d / "a" / "design_mu.npz", "--json").stdout)
    assert doc["kind"] == design_mu.KIND and doc["path"] == str(d / "a" / "design_mu.yaml")
    names = {a["name"]: a for a in doc["arrays"]}
    order = yaml.safe_load((d / "a" / "design_mu.yaml").read_text())["summary"]["controller_order"]
    assert names["K_A"]["shape"] == [order, order]
    doc = json.loads(_run("show", d / "a", "--json").stdout)
    assert doc["errors"] == [] and {a["kind"] for a in doc["artifacts"]} >= {linearize.KIND, design_mu.KIND}
    assert all(a["provenance_chain"][0]["path"] == a["path"] for a in doc["artifacts"])


def test_report_is_remade_after_a_campaign(runs):
    # the report reads the campaign artifact when present (its optional parents list it): after
    # `auvctl campaign`, `auvctl status` names it and `auvctl run` re-renders only the report
    d, _ = runs
    spec = d / "study.yaml"
    res = _run("campaign", spec, "-o", d / "a", "-j", "1")
    assert res.exit_code == 0, res.output
    res = _run("status", spec, "-o", d / "a")
    lines = res.output.strip().splitlines()
    assert "report      would run: parent artifact 'campaign' appeared" in lines
    assert lines[-1] == f"{d / 'a'}: 1 of 7 stages would run (auvctl run)"
    res = _run("run", spec, "-o", d / "a", "--json")
    ran = [x["stage"] for x in json.loads(res.stdout)["stages"] if x["ran"]]
    assert ran == ["report"]
    assert "campaign" in yaml.safe_load((d / "a" / "report.yaml").read_text())["summary"]["sections"]
