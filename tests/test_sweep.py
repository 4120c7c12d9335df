"""Design sweeps: the spec section, the points (grid, Latin hypercube), Pareto fronts, `auvctl sweep`, its chapter.

Expected values come from the schema's stated rules (messages name the key path, what was
expected and what was received), from closed forms (grid spacing; the Latin hypercube's
one point per stratum, McKay et al. 1979), from a brute-force Pareto check written here
from the definition (Miettinen 1999, sec. 2.2: no other candidate at least as good in every
objective and better in one), from scipy.stats.spearmanr (a second implementation of the
rank correlation), from the DesignError the SMC design raises when the range-space block
Q22 of the surface weight is singular (auvctl.design.smc.surface_lqr), and from a second
reading of each point folder's own artifacts (simulate.yaml, analyze.yaml read here
directly, while the sweep reads the comparison's gathered inputs through folder_rows).
"""

import itertools
import math

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from scipy.stats import spearmanr

from auvctl.artifacts import fval, read_artifact
from auvctl.cli import main
from auvctl.errors import SpecError
from auvctl.report import sweep_section
from auvctl.report.render import environment, render_chapter
from auvctl.report.section import RunData
from auvctl.spec import builtin_spec_path, load_study
from auvctl.stages import sweep as sweep_stage
from auvctl.sweep.pareto import as_minimised, dominates, pareto_mask, spearman
from auvctl.sweep.points import sweep_points

FAST_MU = {"frequency": {"min": 1e-3, "max": 1e3, "points": 30}, "max_iterations": 2, "patience": 1,
           "verification_points": 60}
RAMPS = {"psi": {"kind": "ramp", "start": 1.0, "rate": 0.1, "amplitude": 0.05}}
FAST_SIM = {"controllers": ["smc", "mu"], "scenarios": [{"name": "A", "duration": 6.0, "references": RAMPS}]}
#: SMC: Q_diagonal[4] = 0 makes Q22 singular (a DesignError), 1 is the study's; mu: one corner
SWEEP = {"controllers": ["smc", "mu"],
         "parameters": [{"key": "design_smc.Q_diagonal[4]", "values": [0.0, 1.0]},
                        {"key": "design_smc.rho", "values": [0.1, 0.3]},
                        {"key": "design_mu.performance_bound.log10_corner_freq", "values": [-0.5]}],
         "objectives": [{"metric": "case_A.iae_sum"}, {"metric": "case_A.rate_limit_fraction"}],
         "constraints": [{"metric": "case_A.angle_limit_fraction", "max": 0.0}]}


def _study_doc(sweep):
    data = yaml.safe_load(builtin_spec_path("study").read_text())
    data["vehicle"] = "nps_auv2"
    data["design_mu"] = FAST_MU
    data["simulate"] = FAST_SIM
    for key in ("campaign", "design_lqr", "variants"):
        data.pop(key)
    data["sweep"] = sweep
    return data


def _write(path, data):
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


# --- the spec section -------------------------------------------------------------------------

def test_schema_errors_all_at_once(tmp_path):
    # each message names the key path under sweep, what was expected and what was received (schema rules)
    bad = {"controllers": ["smc", "lqr"], "method": "grid", "samples": 5,
           "parameters": [{"key": "design_smc.rhoo", "values": [1.0]},
                          {"key": "design_smc.rho", "values": [-1.0, 0.2]},
                          {"key": "design_smc.Q_diagonal", "values": [1.0]},
                          {"key": "design_mu.performance_bound.log10_corner_freq", "range": [1.0, 0.5]},
                          {"key": "design_smc.delta", "range": [0.0, 1.0], "scale": "log", "points": 3},
                          {"key": "simulate.substeps", "values": [1]}],
           "objectives": [{"metric": "case_D.iae_sum"}, {"metric": "range"}],
           "constraints": [{"metric": "mu_upper_bound"}]}
    with pytest.raises(SpecError) as exc:
        load_study(_write(tmp_path / "study.yaml", _study_doc(bad)))
    found = [str(e) for e in getattr(exc.value, "errors", [exc.value])]
    path = str(tmp_path / "study.yaml")
    smc_keys = ", ".join(["allocation", "allocation_matrix", "virtual_input_names", "rank_tolerance", "surface",
                          "Q_diagonal", "sliding_poles", "phi_lambda", "rho", "delta", "feedforward", "sample_time",
                          "estimator", "integral_action", "uncertainty"])
    metric = ("a metric: case_<A|B|C>.<iae_sum|overshoot_max_pct|angle_limit_fraction|rate_limit_fraction>, "
              "mu_upper_bound, mu_lower_bound, order, range, fin_bias_settle_s")
    assert found == [
        f"{path}: sweep.parameters[0].key: expected a key path of a number in a design section (design_smc has the "
        f"keys {smc_keys}), got 'design_smc.rhoo'",
        f"{path}: sweep.parameters[1].values[0]: expected a finite number > 0 [rad], got -1.0",
        f"{path}: sweep.parameters[2].key: expected a key path of a number in a design section (design_smc.Q_diagonal "
        f"is a list: name one item, e.g. [0]), got 'design_smc.Q_diagonal'",
        f"{path}: sweep.parameters[3].key: expected a key of a controller in sweep.controllers (smc, lqr; design_mu "
        f"tunes mu), got 'design_mu.performance_bound.log10_corner_freq'",
        f"{path}: sweep.parameters[3].range[1]: expected > range[0] = 1, got 0.5",
        f"{path}: sweep.parameters[3].points: expected the number of grid values over the range (method: grid), "
        f"got nothing (key missing)",
        f"{path}: sweep.parameters[4].range[0]: expected > 0 (scale: log), got 0.0",
        f"{path}: sweep.parameters[5].key: expected a key path of a number in a design section (starting with "
        f"design_smc., design_mu., design_lqr. e.g. design_smc.rho), got 'simulate.substeps'",
        f"{path}: sweep.controllers[1]: expected a controller with a design section in the spec (add design_lqr), "
        f"got 'lqr'",
        f"{path}: sweep.samples: expected no samples with method: grid (the grid sets the points), got 5",
        f"{path}: sweep.objectives[0].metric: expected {metric}, got 'case_D.iae_sum'",
        f"{path}: sweep.objectives[1].metric: expected a metric the points compute (range needs "
        f"sweep.range_search: true and a simulate.range_search), got 'range'",
        f"{path}: sweep.constraints[0]: expected a bound: max, min or both, got neither",
        f"{path}: sweep.controllers[1]: expected a controller of simulate.controllers (its points are simulated as "
        f"the study's), got 'lqr'",
    ]


def test_grid_points_and_ids():
    # log spacing over [0.1, 1.0] with 3 points: 0.1, 10^-0.5, 1 (closed form); ids depend on the values only
    sw = {"controllers": ["smc", "mu"], "method": "grid", "seed": 0,
          "parameters": [{"key": "design_smc.rho", "values": None, "range": [0.1, 1.0], "scale": "log", "points": 3},
                         {"key": "design_smc.delta", "values": [0.01, 0.02], "range": None, "scale": "lin",
                          "points": None},
                         {"key": "design_mu.performance_bound.log10_corner_freq", "values": [1.0, 0.5], "range": None,
                          "scale": "lin", "points": None}]}
    pts = sweep_points(sw)
    assert [p.controller for p in pts] == ["smc"] * 6 + ["mu"] * 2  # 3 x 2 SMC points, then 2 mu points, no product
    assert sorted({p.values["design_smc.rho"] for p in pts[:6]}) == pytest.approx([0.1, 10 ** -0.5, 1.0], rel=1e-6)
    assert len({p.id for p in pts}) == 8
    only_smc = sweep_points({**sw, "controllers": ["smc"], "parameters": sw["parameters"][:2]})
    assert [p.id for p in only_smc] == [p.id for p in pts[:6]]  # the same values, the same folders


def test_latin_hypercube_is_deterministic_and_stratified():
    sw = {"controllers": ["smc"], "method": "latin_hypercube", "samples": 8, "seed": 7,
          "parameters": [{"key": "design_smc.rho", "values": None, "range": [0.1, 0.9], "scale": "lin",
                          "points": None},
                         {"key": "design_smc.phi_lambda", "values": None, "range": [1.0, 16.0], "scale": "log",
                          "points": None}]}
    a, b = sweep_points(sw), sweep_points(sw)
    assert [p.values for p in a] == [p.values for p in b] and len(a) == 8
    assert [p.values for p in sweep_points({**sw, "seed": 8})] != [p.values for p in a]
    # one point in each of the 8 equal strata of each unit coordinate (lin: (v - lo) / (hi - lo); log: log ratio)
    u_rho = sorted(int((p.values["design_smc.rho"] - 0.1) / 0.8 * 8) for p in a)
    u_phi = sorted(int(math.log(p.values["design_smc.phi_lambda"]) / math.log(16.0) * 8) for p in a)
    assert u_rho == list(range(8)) and u_phi == list(range(8))


# --- Pareto and sensitivity -------------------------------------------------------------------

def _brute_front(f, ok):
    return [i for i in range(len(f)) if ok[i] and not any(ok[k] and k != i and dominates(f[k], f[i])
                                                          for k in range(len(f)))]


def test_pareto_mask_against_brute_force():
    rng = np.random.default_rng(3)
    for trial in range(30):
        f = rng.integers(0, 4, size=(12, rng.integers(1, 4))).astype(float)  # small integers: many ties
        ok = rng.random(12) > 0.2
        assert list(np.flatnonzero(pareto_mask(f, ok))) == _brute_front(f, ok), trial


def test_pareto_known_by_construction():
    # the points on x + y = 1 are non-dominated; each point shifted by +0.1 in x is dominated by its original;
    # a NaN objective never takes part; goal max negates (y to maximise: the front of (x, -y))
    t = np.linspace(0.0, 1.0, 5)
    front = np.column_stack([t, 1.0 - t])
    f = np.vstack([front, front + [0.1, 0.0], [[np.nan, 0.0]]])
    assert list(np.flatnonzero(pareto_mask(f))) == [0, 1, 2, 3, 4]
    g = as_minimised(np.column_stack([t, t]), ["min", "max"])  # y = x to maximise: every point is a trade-off
    assert pareto_mask(g).all()
    assert list(np.flatnonzero(pareto_mask(as_minimised(np.column_stack([t, t]), ["min", "min"])))) == [0]


def test_spearman_against_scipy():
    rng = np.random.default_rng(5)
    x, y = rng.random(20), rng.random(20)
    y[:5] = y[5]  # ties
    assert spearman(x, y) == pytest.approx(spearmanr(x, y).statistic, rel=1e-12)
    x[3] = np.nan  # the pairs where both are finite
    ok = np.isfinite(x)
    assert spearman(x, y) == pytest.approx(spearmanr(x[ok], y[ok]).statistic, rel=1e-12)
    assert math.isnan(spearman([1.0, 1.0, 1.0], [1.0, 2.0, 3.0]))


def test_point_whose_spec_is_refused_is_recorded(tmp_path):
    # rho must be > 0 (the design_smc schema): the point fails before any folder is made, with the error
    study = load_study(_write(tmp_path / "study.yaml", _study_doc(SWEEP)))
    res = sweep_stage.run_point(study, tmp_path / "run", "smc-x", {"design_smc": {"rho": -1.0}})
    assert res["status"] == "failed" and res["failed_in"] == "spec"
    assert res["error"].startswith("SpecError") and "design_smc.rho: expected a finite number > 0 [rad]" in res["error"]
    assert not (tmp_path / "run").exists()


# --- auvctl sweep -----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def run(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep")
    spec = _write(d / "study.yaml", _study_doc(SWEEP))
    res = CliRunner().invoke(main, ["sweep", str(spec), "-o", str(d / "run"), "-j", "1"])
    assert res.exit_code == 0, res.output
    return {"spec": spec, "out": d / "run", "output": res.output}


def _points(out):
    return {p["id"]: p for p in read_artifact(out / "sweep.yaml").summary["points"]}


def test_failing_points_are_recorded(run):
    pts = _points(run["out"])
    assert len(pts) == 5
    failed = [p for p in pts.values() if p["status"] != "ok"]
    assert sorted(p["values"]["design_smc.rho"] for p in failed) == [0.1, 0.3]
    for p in failed:
        assert p["values"]["design_smc.Q_diagonal[4]"] == 0.0 and p["failed_in"] == "pipeline"
        assert p["error"].startswith("DesignError") and "Q22" in p["error"]
        assert not p["feasible"] and (run["out"] / p["folder"] / sweep_stage.FAILED).exists()
    s = read_artifact(run["out"] / "sweep.yaml").summary
    assert s["controllers"]["smc"]["failed"] == 2 and s["controllers"]["mu"]["failed"] == 0
    assert "smc: 4 points, 2 failed" in run["output"]


def test_numbers_are_those_of_the_point_folders(run):
    out = run["out"]
    for p in _points(out).values():
        if p["status"] != "ok":
            continue
        sim = read_artifact(out / p["folder"] / "simulate.yaml").summary["cases"]["A"][p["controller"]]
        ana = read_artifact(out / p["folder"] / "analyze.yaml").summary["controllers"][p["controller"]]
        assert p["objectives"]["case_A.iae_sum"] == pytest.approx(sum(ch["iae"] for ch in sim["channels"].values()),
                                                                rel=1e-12)
        assert p["objectives"]["case_A.rate_limit_fraction"] == sim["fins"]["rate_limit_fraction"]
        angle = sim["fins"]["angle_limit_fraction"]
        assert p["constraints"][0]["value"] == angle and p["feasible"] == (angle <= 0.0)
        assert ana["robust_performance"]["mu_upper_bound_peak"] is not None
        design = read_artifact(out / p["folder"] / "design_smc.yaml").provenance["parameters"]["design_smc"]
        if p["controller"] == "smc":  # the point's values are what the design was made from
            assert design["rho"] == p["values"]["design_smc.rho"] and design["Q_diagonal"][4] == 1.0


def test_front_best_and_seeding(run):
    out = run["out"]
    s = read_artifact(out / "sweep.yaml").summary
    pts = _points(out)
    for c, r in s["controllers"].items():
        mine = [p for p in pts.values() if p["controller"] == c]
        f = as_minimised([[p["objectives"][o["metric"]] for o in s["objectives"]] for p in mine], ["min", "min"])
        ok = [p["feasible"] for p in mine]
        assert sorted(r["pareto"]) == sorted(mine[i]["id"] for i in _brute_front(f, ok))
        feas = [p for p in mine if p["feasible"]]
        assert r["best"] == (min(feas, key=lambda p: p["objectives"]["case_A.iae_sum"])["id"] if feas else None)
        assert r["feasible_fraction"] == pytest.approx(len(feas) / len(mine))
    # the SMC point with the study's values makes the study's design: copied, not recomputed
    same = [p for p in pts.values() if p["controller"] == "smc" and p["status"] == "ok"
            and p["values"]["design_smc.rho"] == load_study(run["spec"]).spec["design_smc"]["rho"]]
    assert len(same) == 1 and same[0]["stages"]["design smc"] == "copied from the study"
    assert all(p["stages"]["linearize"] == "copied from the study" for p in pts.values() if p["status"] == "ok")
    mu = [p for p in pts.values() if p["controller"] == "mu"][0]
    assert mu["stages"]["design smc"] == "copied from the study" and mu["stages"]["design mu"] == "ran"
    # provenance: the study's artifacts the points seed from
    parents = {p["path"] for p in read_artifact(out / "sweep.yaml").provenance["parents"]}
    assert parents == {"linearize.yaml", "design_smc.yaml", "design_mu.yaml", "analyze.yaml", "simulate.yaml",
                       "compare.yaml"}


def test_resume_skips_and_workers_agree(run):
    spec, out = run["spec"], run["out"]
    before = _points(out)
    res = CliRunner().invoke(main, ["sweep", str(spec), "-o", str(out)])
    assert res.exit_code == 0 and "sweep: up to date, skipped" in res.output
    # sweep.yaml removed: every point is found up to date (ok points) or its failure record reused
    stamps = {f: f.stat().st_mtime_ns for f in (out / "sweep").rglob("*.yaml")}
    (out / "sweep.yaml").unlink()
    res = CliRunner().invoke(main, ["sweep", str(spec), "-o", str(out), "-j", "2"])
    assert res.exit_code == 0, res.output
    assert {f: f.stat().st_mtime_ns for f in (out / "sweep").rglob("*.yaml")} == stamps
    again = _points(out)
    for pid, p in again.items():
        assert (p["objectives"], p["feasible"], p["error"]) == (before[pid]["objectives"], before[pid]["feasible"],
                                                               before[pid]["error"])
        if p["status"] == "ok":
            assert set(p["stages"].values()) <= {"up to date", "not in the spec"}
    # one point's folder removed: recomputed in a worker process (-j 2), with the same numbers
    pid = next(i for i, p in before.items() if p["status"] == "ok" and p["controller"] == "smc")
    import shutil
    shutil.rmtree(out / "sweep" / pid)
    res = CliRunner().invoke(main, ["sweep", str(spec), "-o", str(out), "-j", "2"])
    assert res.exit_code == 0 and "point " + pid in res.output, res.output
    third = _points(out)
    assert third[pid]["stages"]["simulate"] == "ran"
    assert third[pid]["objectives"] == before[pid]["objectives"]


def test_chapter_formats_sweep_yaml(run):
    study = load_study(run["spec"])
    art = read_artifact(run["out"] / "sweep.yaml")
    html, ctx = render_chapter(environment(), sweep_section.SECTION, RunData(study, run["out"], {"sweep.yaml": art}))
    s = art.summary
    assert [c["name"] for c in ctx["controllers"]] == ["smc", "mu"]
    assert html.count('<img src="data:image/svg+xml;base64,') == 1
    smc = s["controllers"]["smc"]
    assert f"SMC: {smc['feasible']} of 4 points feasible" in html and "2 failed" in html
    assert "DesignError" in html  # the failed points with their error
    study_iae = s["study"]["designs"]["smc"]["objectives"]["case_A.iae_sum"]
    assert f'<td class="n">{fval(study_iae):.4g}</td>' in html
    assert ctx["first_screen_lines"][0]["href"] == "#sweep"


def test_sweep_needs_a_sweep_section(tmp_path):
    # through the command line: exit 1, the message naming the key, no traceback (auvctl.cli.domain_errors)
    data = _study_doc(SWEEP)
    data.pop("sweep")
    spec = _write(tmp_path / "study.yaml", data)
    res = CliRunner().invoke(main, ["sweep", str(spec), "-o", str(tmp_path / "run")])
    assert res.exit_code == 1 and "Traceback" not in res.output
    assert f"{spec}: sweep: expected a sweep section (auvctl sweep runs it), got nothing" in res.output
    assert not (tmp_path / "run").exists()  # refused before anything ran


def test_latin_hypercube_over_listed_values():
    # a listed parameter: the floor(u n)-th of its n values, so only listed values, each stratum once
    sw = {"controllers": ["mu"], "method": "latin_hypercube", "samples": 6, "seed": 1,
          "parameters": [{"key": "design_mu.d_order", "values": [0, 1, 2], "range": None, "scale": "lin",
                          "points": None}]}
    vals = sorted(p.values["design_mu.d_order"] for p in sweep_points(sw))
    assert vals == [0, 1, 2]  # 6 strata, two per value: duplicate points kept once (the same id, the same folder)


def test_integer_and_choice_settings(tmp_path):
    # design_mu.d_order is a choice of 'auto', 0..4 and rolloff_order an integer 1..4 (the design_mu schema): a sweep
    # lists them as numbers, checked as the key checks them, and the points carry integers
    sw = {**SWEEP, "controllers": ["mu"],
          "parameters": [{"key": "design_mu.d_order", "values": [0, 2, 5]},
                         {"key": "design_mu.actuator_aware.rolloff_order", "range": [1, 3], "points": 3}]}
    with pytest.raises(SpecError) as exc:
        load_study(_write(tmp_path / "study.yaml", _study_doc(sw)))
    path = str(tmp_path / "study.yaml")
    assert [str(e) for e in exc.value.errors] == [
        f"{path}: sweep.parameters[0].values[2]: expected one of 'auto', 0, 1, 2, 3, 4, got 5",
        f"{path}: sweep.parameters[1].range: expected values (a list: design_mu.actuator_aware.rolloff_order is an "
        f"integer setting), got a range"]
    sw["parameters"] = [{"key": "design_mu.d_order", "values": [0, 2]}]
    study = load_study(_write(tmp_path / "study.yaml", _study_doc(sw)))
    from auvctl.spec import sweep_integer_keys
    pts = sweep_points(study.spec["sweep"], sweep_integer_keys(study.spec))
    assert [p.values["design_mu.d_order"] for p in pts] == [0, 2]
    assert all(type(p.values["design_mu.d_order"]) is int for p in pts)


def test_sweep_arrays_round_trip_through_their_record(run, tmp_path):
    # Expected: the sweep stage's own NPZ file as numpy.load reads it (the second reader): the record read from it
    # gives the same keys in the same order (every key the stage writes is a field of SweepRecord, and no more) and
    # identical arrays; written and read again through write_artifact/read_artifact, the same record; one row per
    # point of sweep.yaml
    import numpy as np

    from auvctl import contract
    from auvctl.artifacts import write_artifact
    from auvctl.records import read_record
    from auvctl.result_records import SweepRecord
    art = read_artifact(run["out"] / contract.SWEEP.manifest, kind=contract.SWEEP.kind)
    rec = read_record(art)
    assert type(rec) is SweepRecord
    with np.load(run["out"] / contract.SWEEP.npz) as z:
        raw = {k: z[k] for k in z.files if k != "_provenance"}
    arrays = rec.to_npz()
    assert list(arrays) == list(raw)
    for k, v in raw.items():
        assert arrays[k].dtype == v.dtype and np.array_equal(arrays[k], v, equal_nan=v.dtype.kind == "f"), k
    path = write_artifact(tmp_path / contract.SWEEP.manifest, art.provenance | {"parents": []}, art.summary, arrays)
    assert read_record(read_artifact(path, kind=contract.SWEEP.kind)) == rec
    points = art.summary["points"]
    assert rec.failed.tolist() == [p["status"] != "ok" for p in points]
    assert rec.parameter_values.shape == (len(points), len(art.provenance["parameters"]["parameter_keys"]))


def test_sweep_summary_round_trips_through_its_record(run):
    # Expected: the sweep stage's own manifest as yaml.safe_load reads it (the second reader): the summary read into
    # SweepSummary and written back (non-finite numbers as to_plain's strings) is the same mapping with the keys in
    # the same order, so every key the stage writes is a field of a record, and no more; its points are the
    # fixture's (SWEEP: 4 SMC points, 2 failing, and 1 mu point); a missing key is named with its path
    from auvctl.artifacts import to_plain
    from auvctl.errors import ArtifactError
    from auvctl.sweep_records import SweepSummary
    s = yaml.safe_load((run["out"] / "sweep.yaml").read_text())["summary"]
    rec = SweepSummary.from_dict(s)
    assert [p.controller for p in rec.points].count("smc") == 4 and len(rec.points) == 5
    assert sum(p.status != "ok" for p in rec.points) == 2 and rec.controllers["smc"].failed == 2
    assert set(rec.study.designs) == {"smc", "mu"} and rec.search == {}
    back = to_plain(rec.to_dict())
    assert back == s and list(back) == list(s)
    assert all(list(b) == list(p) for b, p in zip(back["points"], s["points"]))
    assert list(back["controllers"]["smc"]) == list(s["controllers"]["smc"])
    assert list(back["study"]["designs"]["smc"]) == list(s["study"]["designs"]["smc"])
    point = {k: v for k, v in s["points"][1].items() if k != "compare_sha256"}
    with pytest.raises(ArtifactError, match=r"^sweep.yaml.points\[1\]: expected the key 'compare_sha256'.*sweep stage"):
        SweepSummary.from_dict({**s, "points": [s["points"][0], point]})
