"""Gain schedule over speed: the spec section, the schedule stage (points, seeding, the design grid), the chapter.

Expected values come from: the schema's stated rules (messages name the key path, what
was expected and what was received); the study's own design stages run at the study's
operating point in another folder (a point at the study's speed is the same design
problem, so the same arrays); each point's own analyze stage (analyze.yaml, made by the
analysis stage in the point's folder, while the grid is computed by the schedule stage);
and python-control's ``feedback`` of the plant and controller state-space objects built
directly from the NPZ arrays (a second closed-loop construction beside the grid's).
"""

import math

import control
import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from auvctl.api import load_run
from auvctl.artifacts import read_artifact
from auvctl.cli import main
from auvctl.errors import SpecError
from auvctl.overrides import operating_point_override
from auvctl.pipeline import run_pipeline, stage, why_stale
from auvctl.report import schedule_section
from auvctl.report.render import environment, render_chapter
from auvctl.report.section import RunData
from auvctl.schedule import point_name, schedule_points
from auvctl.spec import point_studies
from auvctl.spec import builtin_spec_path, load_study
from auvctl.stages import schedule as schedule_stage

FAST_MU = {"frequency": {"min": 1e-3, "max": 1e3, "points": 30}, "max_iterations": 1, "patience": 1,
           "verification_points": 40, "analysis_frequency": {"min": 1e-4, "max": 1e4, "points": 60}}
STUDY_STAGES = ["linearize", "design smc", "design mu", "design lqr", "analyze"]
DESIGNS = ("design_smc", "design_mu", "design_lqr")


def _study_doc(schedule):
    data = yaml.safe_load(builtin_spec_path("study").read_text())
    data["vehicle"] = "nps_auv2"
    data["design_mu"] = FAST_MU
    data.pop("campaign")
    data.pop("variants")
    data["simulate"]["range_search"] = None
    data["schedule"] = schedule
    return data


def _write(path, data):
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _errors(tmp_path, schedule):
    path = _write(tmp_path / "study.yaml", _study_doc(schedule))
    with pytest.raises(SpecError) as exc:
        load_study(path)
    return path, [str(e) for e in getattr(exc.value, "errors", [exc.value])]


# --- the spec section and the point names ---------------------------------------------------

def test_point_names_and_override():
    # the naming rule of the interface: 'u', the speed, 'p' for the decimal point, at least one decimal
    assert [point_name(v) for v in (1.5, 2.0, 2.5, 3.0, 1.25, 12)] == ["u1p5", "u2p0", "u2p5", "u3p0", "u1p25",
                                                                        "u12p0"]
    with pytest.raises(ValueError, match="speed must be a number > 0, got -1"):
        point_name(-1)
    # the override replaces the speed and the pitch (attitude[1]) only
    assert operating_point_override({"speed": 3.0, "attitude": [0.1, 0.0, 0.2], "current": [0, 0, 0]}, 2.0, 0.05) \
        == {"operating_point": {"speed": 2.0, "attitude": [0.1, 0.05, 0.2]}}


def test_schedule_points_default_pitch_is_the_study_s(tmp_path):
    data = _study_doc({"speeds": [1.5, 3.0]})
    data["operating_point"]["attitude"] = [0.0, 0.02, 0.0]
    pts = schedule_points(load_study(_write(tmp_path / "s.yaml", data)).spec)
    assert [(p.name, p.speed, p.pitch) for p in pts] == [("u1p5", 1.5, 0.02), ("u3p0", 3.0, 0.02)]
    data["schedule"]["pitch"] = [0.01, -0.01]
    pts = schedule_points(load_study(_write(tmp_path / "s.yaml", data)).spec)
    assert [p.pitch for p in pts] == [0.01, -0.01]


def test_bad_schedule_names_the_key_path(tmp_path):
    # the rules of auvctl.schedule.check_schedule, every error at once
    path, errs = _errors(tmp_path, {"speeds": [3.0, 2.5, 2.5], "pitch": [0.0, 0.0]})
    assert f"{path}: schedule.speeds[1]: expected a speed > schedule.speeds[0] = 3 m/s (the speeds strictly " \
           "increasing), got 2.5" in errs
    assert f"{path}: schedule.speeds[2]: expected a speed > schedule.speeds[1] = 2.5 m/s (the speeds strictly " \
           "increasing), got 2.5" in errs
    assert f"{path}: schedule.pitch: expected a list of 3 numbers (rad, one per schedule.speeds), got 2 numbers" \
        in errs
    _, errs = _errors(tmp_path, {"speeds": [2.0]})
    assert any("schedule.speeds: expected at least 2 speeds" in e and e.endswith("got 1 speed") for e in errs)
    _, errs = _errors(tmp_path, {"speeds": [2.0, -1.0]})
    assert any(e.startswith(f"{path}: schedule.speeds[1]: expected a finite number > 0") for e in errs)
    _, errs = _errors(tmp_path, {"speeds": [2.0, 3.0], "pitch": [0.0, 2.0]})
    assert any(e.startswith(f"{path}: schedule.pitch[1]: expected a finite number <= 1.5708 [rad], got 2") for e in errs)
    _, errs = _errors(tmp_path, {"speeds": [2.0, 2.0000000001]})  # one point name for both
    assert any("schedule.speeds[1]: expected a speed whose point name differs" in e for e in errs)


def test_cli_check_reports_the_schedule_error_without_traceback(tmp_path):
    path = _write(tmp_path / "study.yaml", _study_doc({"speeds": [2.0, 1.5]}))
    res = CliRunner().invoke(main, ["check", str(path)])
    assert res.exit_code != 0 and "Traceback" not in res.output
    assert "schedule.speeds[1]: expected a speed > schedule.speeds[0] = 2 m/s (the speeds strictly increasing), " \
           "got 1.5" in res.output


# --- the stage --------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """The study (3 m/s) and its schedule over 2.5 and 3 m/s, in one run folder."""
    d = tmp_path_factory.mktemp("schedule")
    spec = _write(d / "study.yaml", _study_doc({"speeds": [2.5, 3.0]}))
    study = load_study(spec)
    out = d / "out"
    outcomes = run_pipeline(study, out, only=STUDY_STAGES + ["schedule"])
    return {"spec": spec, "study": study, "out": out, "outcomes": {o.name: o for o in outcomes}, "dir": d}


def test_points_are_run_folders_and_the_study_point_is_copied(run):
    out = run["out"]
    s = read_artifact(out / "schedule.yaml").summary
    assert [(p["name"], p["speed"], p["pitch"], p["folder"]) for p in s["points"]] == [
        ("u2p5", 2.5, 0.0, "schedule/u2p5"), ("u3p0", 3.0, 0.0, "schedule/u3p0")]
    assert s["study_point"] == "u3p0"
    # the manifests s3b's mission stage loads, each verifying with its provenance
    for p in s["points"]:
        for key in ("linearize", "design_smc", "design_mu", "design_lqr", "analyze"):
            read_artifact(out / p["folder"] / p[key])
    # the point at the study's operating point made nothing again: every stage copied, byte for byte
    assert set(s["points"][1]["stages"].values()) == {"copied from the study"}
    assert set(s["points"][0]["stages"].values()) == {"ran"}
    for m in ("design_mu.npz", "design_smc.npz", "linearize.npz"):
        assert (out / "schedule/u3p0" / m).read_bytes() == (out / m).read_bytes()
    # the 2.5 m/s point is a different plant (the trim surge force falls with u^2)
    lin = [read_artifact(out / p["folder"] / "linearize.yaml").summary["trim"]["free_inputs"]["tau_X"]
           for p in s["points"]]
    assert lin[0] < lin[1]
    # provenance: every point's manifests are parents (relative to the run folder); up to date afterwards
    parents = {str(p["path"]) for p in read_artifact(out / "schedule.yaml").provenance["parents"]}
    assert parents == {f"{p['folder']}/{p[key]}" for p in s["points"]
                       for key in ("linearize", "design_smc", "design_mu", "design_lqr", "analyze")}
    assert why_stale(stage("schedule"), run["study"], out) is None
    # a point's folder loads as a run whose study is the point's (how the mission stage reads a point)
    r = load_run(out / "schedule/u2p5")
    assert r.study.spec["operating_point"]["speed"] == 2.5 and r.study.spec.get("schedule") is None
    np.testing.assert_array_equal(r.controller("mu").A, np.load(out / "schedule/u2p5/design_mu.npz")["K_A"])


def test_the_point_at_the_study_speed_is_the_study_design(run):
    # the study's point computed afresh (not copied) in another folder gives the study's arrays
    study = run["study"]
    (point, pstudy), = [(p, s) for p, s in point_studies(study) if p.name == "u3p0"]
    fresh = run["dir"] / "fresh_u3p0"
    run_pipeline(pstudy, fresh, only=["linearize", "design smc", "design mu", "design lqr"])
    for name in DESIGNS:
        a, b = np.load(run["out"] / f"{name}.npz"), np.load(fresh / f"{name}.npz")
        keys = [k for k in a.files if k != "_provenance"]
        assert keys == [k for k in b.files if k != "_provenance"]
        for k in keys:
            if a[k].dtype.kind in "fc":
                np.testing.assert_allclose(b[k], a[k], rtol=1e-9, atol=1e-12, err_msg=f"{name}.npz: {k}")
            else:
                assert np.array_equal(a[k], b[k]), f"{name}.npz: {k}"


def test_grid_diagonal_is_each_point_s_analysis(run):
    from auvctl.artifacts import to_plain
    from auvctl.result_summaries import AnalyzedControllerSummary
    out = run["out"]
    s = read_artifact(out / "schedule.yaml").summary
    for k, p in enumerate(s["points"]):
        an = read_artifact(out / p["folder"] / "analyze.yaml").summary["controllers"]
        for c, g in s["grid"].items():
            # the cell is the point's analysis record (read as the stage reads its own) through grid_entry
            cell = schedule_stage.grid_entry(AnalyzedControllerSummary.from_dict(an[c], c))
            assert g["entries"][k][k] == to_plain(cell.to_dict()), (p["name"], c)
            assert g["orders"][k] == an[c]["order"]
    assert sorted(s["grid"]) == ["lqr", "mu", "smc"]
    # the fixed-design rows read the study point's row of the grid, the own-design columns the diagonal
    f = s["fixed_design"]["controllers"]["mu"]["plants"][0]
    assert f["rp_mu_upper_bound"] == s["grid"]["mu"]["entries"][1][0]["robust_performance"]["mu_upper_bound_peak"]
    assert f["own_rp_mu_upper_bound"] == s["grid"]["mu"]["entries"][0][0]["robust_performance"]["mu_upper_bound_peak"]
    # the least-margin transfer: the smallest disk margin off the diagonal (every loop here is stable)
    names = s["design_points"]
    for c, w in s["worst_transfer"].items():
        cells = [(s["grid"][c]["entries"][i][j], i, j) for i in range(len(names)) for j in range(len(names)) if i != j]
        assert all(e["closed_loop_stable"] for e, _, _ in cells)
        _, i, j = min(cells, key=lambda x: x[0]["min_loop_margins"]["disk_margin"])
        assert (w["design_point"], w["plant_point"]) == (names[i], names[j])


def _ss(z, prefix):
    return control.ss(*(z[f"{prefix}{m}"] for m in "ABCD"))


def test_off_diagonal_closed_loop_matches_python_control_feedback(run):
    out = run["out"]
    s = read_artifact(out / "schedule.yaml").summary
    for i, j in ((1, 0), (0, 1)):  # the 3 m/s design on the 2.5 m/s plant and back
        pi, pj = s["points"][i], s["points"][j]
        lin = np.load(out / pj["folder"] / "linearize.npz")
        G = _ss(lin, "")
        for c, prefix in (("mu", "K_"), ("lqr", "Kc_")):
            K = _ss(np.load(out / pi["folder"] / f"design_{c}.npz"), prefix)
            poles = control.feedback(G, K).poles()  # y = G u, u = -K y: the loop u = K (r - y)
            e = s["grid"][c]["entries"][i][j]
            assert math.isclose(e["closed_loop_max_real_pole"], float(np.max(poles.real)), rel_tol=1e-6,
                                abs_tol=1e-9), (c, i, j)
            assert e["closed_loop_stable"] == bool(np.max(poles.real) < 0)
            rp = e["robust_performance"]
            assert rp["mu_lower_bound_peak"] <= rp["mu_upper_bound_peak"] * (1 + 1e-6)


def test_chapter_formats_schedule_yaml(run):
    art = read_artifact(run["out"] / "schedule.yaml")
    html, ctx = render_chapter(environment(), schedule_section.SECTION,
                               RunData(run["study"], run["out"], {"schedule.yaml": art}))
    s = art.summary
    for k, p in enumerate(s["points"]):  # each point's own mu numbers in a cell marked with its bound
        rp = s["grid"]["mu"]["entries"][k][k]["robust_performance"]
        assert f'<td class="n mu-upper">{rp["mu_upper_bound_peak"]:.4g}</td>' in html
        assert f'<td class="n mu-lower">{rp["mu_lower_bound_peak"]:.4g}</td>' in html
    assert "<th>robust performance, mu upper bound</th>" in html and "<th>robust performance, mu lower bound</th>" in html
    assert "<svg" not in html and "data:image/svg+xml" in html  # the heat map, inline
    line = ctx["first_screen_lines"][0]["text"]
    assert line.startswith("Gain schedule over 2.5, 3 m/s: the designs of u3p0 (the study's) on the plant of u2p5:")


def test_schedule_command_prints_each_point_and_the_least_margin(run):
    # the command reruns the stage alone (the points are up to date: only the grid is computed again)
    res = CliRunner().invoke(main, ["schedule", str(run["spec"]), "-o", str(run["out"])])
    assert res.exit_code == 0, res.output
    s = read_artifact(run["out"] / "schedule.yaml").summary
    e = s["grid"]["mu"]["entries"][0][0]
    rp = e["robust_performance"]
    assert any(line.startswith("u2p5    mu ") and f"{rp['mu_upper_bound_peak']:.4g}" in line
               and line.rstrip().endswith(f"{rp['mu_lower_bound_peak']:.4g}") for line in res.output.splitlines())
    w = s["worst_transfer"]["mu"]
    assert f"least margin away from its point, mu: designed at {w['design_point']}, on {w['plant_point']}: " \
           f"disk margin {w['min_disk_margin']:.3g}" in res.output
    assert "[u2p5] [1/5] linearize: up to date, skipped (inputs unchanged)" in res.output


def test_schedule_summary_round_trips_through_its_record(run):
    # Expected: the schedule stage's own manifest as yaml.safe_load reads it (the second reader): the summary read
    # into ScheduleSummary and written back (non-finite numbers as to_plain's strings) is the same mapping with the
    # keys in the same order, so every key the stage writes is a field of a record, and no more
    import yaml

    from auvctl.artifacts import to_plain
    from auvctl.errors import ArtifactError
    from auvctl.schedule_records import ScheduleSummary, point_records
    s = yaml.safe_load((run["out"] / "schedule.yaml").read_text())["summary"]
    rec = ScheduleSummary.from_dict(s)
    assert [p.name for p in rec.points] == ["u2p5", "u3p0"] and rec.study_point == "u3p0"
    assert set(rec.grid) == {"smc", "mu", "lqr"} and rec.fixed_design.design_point == "u3p0"
    assert rec.grid["mu"].entry(0, 1).robust_performance.mu_upper_bound_peak > 0
    back = to_plain(rec.to_dict())
    assert back == s and list(back) == list(s)
    assert list(back["grid"]["mu"]["entries"][0][0]) == list(s["grid"]["mu"]["entries"][0][0])
    assert point_records(s) == rec.points
    bad = {**s, "grid": {"mu": {"orders": [1, 1], "entries": [[{"closed_loop_stable": True}]]}}}
    with pytest.raises(ArtifactError, match=r"grid.mu.entries\[0\]\[0\].*expected the key 'closed_loop_max_real_pole'"):
        ScheduleSummary.from_dict(bad, "schedule.yaml")


def test_a_point_whose_design_fails_is_named_in_the_error(tmp_path, monkeypatch):
    # Expected (the stage's rule): a point's failing stage stops the schedule with the same error type, and the
    # message names the point, its speed and its folder before the stage's own message
    from auvctl.errors import DesignError
    study = load_study(_write(tmp_path / "study.yaml", _study_doc({"speeds": [2.0, 3.0]})))

    def failing(study, out_dir, pstudy, pdir, stages, *, command, label, progress):
        raise DesignError(f"{study.path}: design_mu: no stabilising controller (as a failed D-K iteration says)")
    monkeypatch.setattr(schedule_stage, "run_derived", failing)
    with pytest.raises(DesignError) as exc:
        schedule_stage.run(study, tmp_path / "run")
    assert str(exc.value).startswith(f"schedule point u2p0 (2 m/s, folder {tmp_path / 'run' / 'schedule' / 'u2p0'}): ")
    assert str(exc.value).endswith("design_mu: no stabilising controller (as a failed D-K iteration says)")
