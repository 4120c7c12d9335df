"""Design sweeps at scale: the search, the executors (-j N, Dask), resumption, the tuned designs' verdicts.

Expected values come from closed forms (the minimum of a quadratic under a bound lies on
the bound; the search's scalar rule as auvctl.sweep.search states it; the fronts and
fractions of a table built so that they are known), from a second run of the same sweep
on another executor (one process, two local processes, a Dask LocalCluster: the results
must be equal, field by field, apart from the run fields of auvctl.sweep.results), from
an uninterrupted run (a run resumed from a partial folder must equal it), and from a
second reading of the tuned run folder's own compare.yaml (read here directly).
"""

import shutil
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from auvctl.artifacts import read_artifact
from auvctl.cli import main
from auvctl.errors import SpecError
from auvctl.spec import builtin_spec_path, load_study
from auvctl.sweep.results import judge, run_independent
from auvctl.sweep.search import PENALTY, Evaluations, evaluation_bound, run_search, scalar_objective

FAST_MU = {"frequency": {"min": 1e-3, "max": 1e3, "points": 30}, "max_iterations": 2, "patience": 1,
           "verification_points": 60}
RAMPS = {"psi": {"kind": "ramp", "start": 1.0, "rate": 0.1, "amplitude": 0.05}}
FAST_SIM = {"controllers": ["smc", "mu"], "scenarios": [{"name": "A", "duration": 6.0, "references": RAMPS}]}
#: two of the three rho values sampled (Latin hypercube over listed values), the search may find the third
SWEEP = {"controllers": ["smc"], "method": "latin_hypercube", "samples": 2, "seed": 3,
         "parameters": [{"key": "design_smc.rho", "values": [0.1, 0.3, 1.0]}],
         "objectives": [{"metric": "case_A.iae_sum"}, {"metric": "case_A.rate_limit_fraction"}],
         "constraints": [{"metric": "case_A.angle_limit_fraction", "max": 0.0}],
         "search": {"method": "differential_evolution", "maxiter": 1, "popsize": 1, "seed": 0}}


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


# --- the search's rule and driver (pure) ------------------------------------------------------

SW = {"objectives": [{"metric": "f", "goal": "min"}, {"metric": "g", "goal": "min"}],
      "constraints": [{"metric": "x", "min": 0.5, "max": None}]}


def _judged(x):
    """A point at x of: minimise f = (x - 0.3)^2 subject to x >= 0.5 (a judged row, as judge_row makes)."""
    met = x >= 0.5
    return {"objectives": {"f": (x - 0.3) ** 2, "g": -x}, "feasible": met,
            "constraints": [{"metric": "x", "value": x, "max": None, "min": 0.5, "met": met}],
            "reasons": [] if met else [f"x = {x:.4g} < min 0.5"]}


def test_scalar_objective_rule():
    # the rule of auvctl.sweep.search, value by value: feasible -> the first objective (negated for max);
    # infeasible -> PENALTY + capped relative excess |value - bound| / max(|bound|, 1); failed -> 2 PENALTY
    assert scalar_objective(_judged(0.7), SW, False) == pytest.approx(0.16)
    maxi = {**SW, "objectives": [{"metric": "f", "goal": "max"}]}
    assert scalar_objective(_judged(0.7), maxi, False) == pytest.approx(-0.16)
    assert scalar_objective(_judged(0.4), SW, False) == pytest.approx(PENALTY + 0.1)  # excess 0.1 / max(0.5, 1)
    assert scalar_objective(_judged(-3.0), SW, False) == pytest.approx(PENALTY + 1.0)  # capped at 1
    two = {**_judged(0.4), "reasons": ["x = 0.4 < min 0.5", "case A: diverged"]}
    assert scalar_objective(two, SW, False) == pytest.approx(PENALTY + 1.1)  # + 1 per other reason
    assert scalar_objective(_judged(0.7), SW, True) == 2 * PENALTY
    assert scalar_objective(_judged(0.0), SW, False) < scalar_objective(_judged(0.7), SW, True)


def test_search_finds_the_bound_and_is_deterministic():
    # closed form: the constrained minimum of (x - 0.3)^2 over x >= 0.5 is at x = 0.5 (f = 0.04)
    calls = []

    def evaluate(items):
        calls.append(len(items))
        return {k: scalar_objective(_judged(k), SW, False) for k, _ in items}

    key_of = lambda u: float(f"{u[0]:.6g}")  # noqa: E731 - rounded as the sweep rounds its values
    search = {"maxiter": 40, "popsize": 5, "seed": 11, "tol": 1e-6}
    a = run_search(Evaluations(key_of, evaluate), 1, search)
    assert a.best == pytest.approx(0.5, abs=2e-3) and a.fun == pytest.approx(0.04, abs=1e-3)
    assert len(a.evaluated) <= evaluation_bound(search, 1) and a.best in a.evaluated
    assert sum(calls) == len(a.evaluated)  # a key is evaluated once
    # the same seed: the same points in the same order; evaluated in threads: the same again
    with ThreadPoolExecutor(2) as pool:
        threaded = lambda items: dict(zip([k for k, _ in items],  # noqa: E731
                                          pool.map(lambda kv: scalar_objective(_judged(kv[0]), SW, False), items)))
        b = run_search(Evaluations(key_of, threaded), 1, search)
    assert b == a
    assert run_search(Evaluations(key_of, evaluate), 1, {**search, "seed": 12}).evaluated != a.evaluated
    # resumed: a cache holding every evaluation (as the point folders do) replays the search without new work
    cache = Evaluations(key_of, evaluate)
    cache.values.update({k: scalar_objective(_judged(k), SW, False) for k in a.evaluated})
    n = len(calls)
    c = run_search(cache, 1, search)
    assert len(calls) == n and (c.best, c.fun, c.nit) == (a.best, a.fun, a.nit)


def test_judge_front_and_effort_known_by_construction():
    # points on f + g = 1 are non-dominated, each copy shifted by +0.1 in f is dominated; one point breaks the
    # constraint and one failed: front = the 3 line points, feasible 6 of 8, constraint met by 6 of 8
    pts = []
    for i, t in enumerate((0.0, 0.5, 1.0)):
        for j, shift in enumerate((0.0, 0.1)):
            pts.append({"id": f"p{i}{j}", "controller": "smc", "values": {"k": t}, "status": "ok",
                        "objectives": {"f": t + shift, "g": 1.0 - t}, "feasible": True,
                        "constraints": [{"metric": "x", "met": True}]})
    pts.append({"id": "bad", "controller": "smc", "values": {"k": 0.2}, "status": "ok",
                "objectives": {"f": -1.0, "g": -1.0}, "feasible": False, "constraints": [{"metric": "x", "met": False}]})
    pts.append({"id": "fail", "controller": "smc", "values": {"k": 0.3}, "status": "failed",
                "objectives": {"f": np.nan, "g": np.nan}, "feasible": False, "constraints": []})
    r = judge(pts, {**SW, "controllers": ["smc"]})["smc"]
    assert r["pareto"] == ["p00", "p10", "p20"] and r["best"] == "p00"
    assert (r["points"], r["failed"], r["feasible"]) == (8, 1, 6)
    assert r["feasible_fraction"] == 6 / 8 and r["constraint_met_fraction"] == {"x": 6 / 8}


def test_search_section_is_checked(tmp_path):
    # the schema's and the cross-field rule's messages: key path, expected, received
    bad = {**SWEEP, "search": {"method": "nelder_mead", "maxiter": 0, "controllers": ["mu"]}}
    with pytest.raises(SpecError) as exc:
        load_study(_write(tmp_path / "study.yaml", _study_doc(bad)))
    found = [str(e) for e in getattr(exc.value, "errors", [exc.value])]
    path = str(tmp_path / "study.yaml")
    assert f"{path}: sweep.search.method: expected one of 'differential_evolution', got 'nelder_mead'" in found
    assert any(m.startswith(f"{path}: sweep.search.maxiter: expected an integer >= 1") for m in found), found
    bad["search"] = {"method": "differential_evolution", "controllers": ["mu"]}
    with pytest.raises(SpecError) as exc:
        load_study(_write(tmp_path / "study.yaml", _study_doc(bad)))
    assert [str(e) for e in getattr(exc.value, "errors", [exc.value])] == [
        f"{path}: sweep.search.controllers[0]: expected a controller of sweep.controllers (smc), got 'mu'"]


# --- one sweep on three executors, resumed, with the tuned designs' verdicts ------------------

@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep_scale")
    spec = _write(d / "study.yaml", _study_doc(SWEEP))
    res = CliRunner().invoke(main, ["sweep", str(spec), "-o", str(d / "j1"), "-j", "1"])
    assert res.exit_code == 0, res.output
    return {"spec": spec, "dir": d, "j1": d / "j1", "output": res.output}


def _fresh(runs, name):
    """A run folder with the study's own artifacts of j1 (the study's stages are not what is compared)."""
    dst = runs["dir"] / name
    shutil.copytree(runs["j1"], dst, ignore=shutil.ignore_patterns("sweep", "sweep.yaml", "sweep.npz"))
    return dst


def test_summary_with_search_and_tuned_run_round_trips_through_its_record(runs):
    # Expected: the stage's own manifest as yaml.safe_load reads it (the second reader): with a search and the tuned
    # designs' run the summary read into SweepSummary and written back (non-finite numbers as to_plain's strings)
    # is the same mapping, keys in the same order; the tuned run stays a mapping (sweep_records' docstring)
    import yaml

    from auvctl.artifacts import to_plain
    from auvctl.sweep_records import SweepSummary
    s = yaml.safe_load((runs["j1"] / "sweep.yaml").read_text())["summary"]
    rec = SweepSummary.from_dict(s)
    assert [p.origin for p in rec.points].count("search") == 1 and rec.search["smc"].distinct_points == 3
    assert rec.conclusions_at_best["status"] == "ok"
    back = to_plain(rec.to_dict())
    assert back == s and list(back) == list(s) and list(back["search"]["smc"]) == list(s["search"]["smc"])


def test_search_and_tuned_run(runs):
    s = read_artifact(runs["j1"] / "sweep.yaml").summary
    sampled = [p for p in s["points"] if p["origin"] == "sample"]
    searched = [p for p in s["points"] if p["origin"] == "search"]
    assert len(sampled) == 2 and len(searched) == 1  # the search found the value the sample left out
    assert {p["values"]["design_smc.rho"] for p in s["points"]} == {0.1, 0.3, 1.0}
    sr = s["search"]["smc"]
    assert sr["distinct_points"] == 3 and sr["new_points"] == 1 and set(sr["evaluated"]) == {p["id"] for p in s["points"]}
    feasible = [p for p in s["points"] if p["feasible"]]
    assert feasible, "the test needs a feasible SMC point"
    best = min(feasible, key=lambda p: p["objectives"]["case_A.iae_sum"])  # the rule: the first objective
    t = s["conclusions_at_best"]
    assert t["status"] == "ok" and t["designs"]["smc"]["from"] == best["id"]
    # the tuned folder: its SMC design made from the best point's rho, its mu the study's, its verdicts read here
    folder = runs["j1"] / t["folder"]
    design = read_artifact(folder / "design_smc.yaml").provenance["parameters"]["design_smc"]
    assert design["rho"] == best["values"]["design_smc.rho"]
    assert t["stages"]["design mu"] == "copied from the study"
    # the best point's SMC design is taken from its folder (or the study's, when it has the study's rho)
    study_rho = load_study(runs["spec"]).spec["design_smc"]["rho"]
    assert t["stages"]["design smc"] == ("copied from the study" if design["rho"] == study_rho
                                         else f"copied from sweep/{best['id']}")
    tuned = read_artifact(folder / "compare.yaml").summary["conclusions"]
    hand = read_artifact(runs["j1"] / "compare.yaml").summary["conclusions"]
    assert [(v["key"], v["hand_tuned"], v["tuned"], v["changed"]) for v in t["verdicts"]] == [
        (a["key"], b["verdict"], a["verdict"], a["verdict"] != b["verdict"]) for a, b in zip(tuned, hand)]
    sim = read_artifact(folder / "simulate.yaml").summary["cases"]["A"]["smc"]
    assert t["numbers"]["smc"]["tuned"]["cases"]["A"]["iae_sum"] == pytest.approx(
        sum(ch["iae"] for ch in sim["channels"].values()), rel=1e-12)
    e = s["tuning_effort"]["smc"]
    assert e["sampled"] == 2 and e["feasible_fraction"] == sum(p["feasible"] for p in sampled) / 2
    assert "conclusions at each method's best" in runs["output"]


def test_workers_and_dask_give_identical_results(runs):
    from dask.distributed import LocalCluster
    ref = run_independent(read_artifact(runs["j1"] / "sweep.yaml").summary)
    j2 = _fresh(runs, "j2")
    res = CliRunner().invoke(main, ["sweep", str(runs["spec"]), "-o", str(j2), "-j", "2"])
    assert res.exit_code == 0, res.output
    assert run_independent(read_artifact(j2 / "sweep.yaml").summary) == ref
    dask = _fresh(runs, "dask")
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        res = CliRunner().invoke(main, ["sweep", str(runs["spec"]), "-o", str(dask),
                                        "--scheduler", cluster.scheduler_address])
    assert res.exit_code == 0, res.output
    s = read_artifact(dask / "sweep.yaml").summary
    assert s["executed_on"] == "a Dask cluster" and all(p["ran"] for p in s["points"])
    assert run_independent(s) == ref


def test_resume_from_a_partial_folder(runs):
    # as if killed while a point ran: its simulate and compare missing, a temp file and the lock file left behind
    ref = run_independent(read_artifact(runs["j1"] / "sweep.yaml").summary)
    part = runs["dir"] / "partial"
    shutil.copytree(runs["j1"], part)
    (part / "sweep.yaml").unlink()
    pid = next(p["id"] for p in read_artifact(runs["j1"] / "sweep.yaml").summary["points"] if p["status"] == "ok")
    for name in ("simulate.yaml", "simulate.npz", "compare.yaml"):
        (part / "sweep" / pid / name).unlink(missing_ok=True)
    (part / "sweep" / pid / ".simulate.npz.12345.abcdef.tmp").write_bytes(b"half")
    (part / "sweep" / pid / ".lock").write_text("")
    stamps = {f: f.stat().st_mtime_ns for f in (part / "sweep").rglob("design_smc.yaml")}
    res = CliRunner().invoke(main, ["sweep", str(runs["spec"]), "-o", str(part), "-j", "1"])
    assert res.exit_code == 0, res.output
    s = read_artifact(part / "sweep.yaml").summary
    assert run_independent(s) == ref
    ran = {p["id"] for p in s["points"] if p["ran"]}
    assert ran == {pid}  # only the interrupted point computed again, from its simulation on
    assert next(p for p in s["points"] if p["id"] == pid)["stages"]["design smc"] in ("up to date",
                                                                                     "copied from the study")
    assert {f: f.stat().st_mtime_ns for f in (part / "sweep").rglob("design_smc.yaml")} == stamps


def test_chapter_shows_the_tuned_designs_and_the_effort(runs):
    # the chapter formats sweep.yaml (read here too): the tuned rho beside the study's, each verdict pair, the effort
    from auvctl.report import sweep_section
    from auvctl.report.render import environment, render_chapter
    from auvctl.report.section import RunData
    art = read_artifact(runs["j1"] / "sweep.yaml")
    html, ctx = render_chapter(environment(), sweep_section.SECTION,
                               RunData(load_study(runs["spec"]), runs["j1"], {"sweep.yaml": art}))
    s = art.summary
    t = s["conclusions_at_best"]
    rho = t["designs"]["smc"]["values"]["design_smc.rho"]
    assert (f'<td><code>design_smc.rho</code></td><td class="n">0.3</td><td class="n">{rho:.4g}</td>' in html)
    for v in t["verdicts"]:
        assert f"<td>({v['key']}) {v['claim']}</td><td>{v['hand_tuned']}</td><td>{v['tuned']}<br>" in html
    e = s["tuning_effort"]["smc"]
    assert f'<td>SMC</td><td class="n">2</td><td class="n">{e["feasible"]}</td>' in html
    assert html.count('<img src="data:image/svg+xml;base64,') == 1
    assert "verdicts" in ctx["first_screen_lines"][0]["text"]


# --- two tuned methods: the study with one tuned design at a time ------------------------------

#: one grid point per method, so each method's tuned design is that point
SWEEP_TWO = {"controllers": ["smc", "mu"], "method": "grid",
             "parameters": [{"key": "design_smc.rho", "values": [1.0]},
                            {"key": "design_mu.performance_bound.log10_corner_freq", "values": [0.5]}],
             "objectives": [{"metric": "case_A.iae_sum"}]}


def test_each_method_tuned_alone(tmp_path):
    # Expected: for each method the run folder with only its design tuned holds the tuned point's design for that
    # method and the study's own design artifact (byte copy) for the other; its verdicts, read here from that
    # folder's compare.yaml, are the ones sweep.yaml sets beside the hand-tuned and both-tuned verdicts
    spec = _write(tmp_path / "study.yaml", _study_doc(SWEEP_TWO))
    out = tmp_path / "run"
    res = CliRunner().invoke(main, ["sweep", str(spec), "-o", str(out), "-j", "1"])
    assert res.exit_code == 0, res.output
    t = read_artifact(out / "sweep.yaml").summary["conclusions_at_best"]
    assert t["status"] == "ok" and set(t["tuned_alone"]) == {"smc", "mu"}
    other = {"smc": "design_mu", "mu": "design_smc"}
    own = {"smc": ("design_smc", "rho", 1.0), "mu": ("design_mu", "performance_bound", None)}
    for c, a in t["tuned_alone"].items():
        assert a["status"] == "ok"
        folder = out / a["folder"]
        assert (folder / f"{other[c]}.yaml").read_bytes() == (out / f"{other[c]}.yaml").read_bytes()
        stage, key, value = own[c]
        params = read_artifact(folder / f"{stage}.yaml").provenance["parameters"][stage]
        if c == "smc":
            assert params[key] == value
        else:
            assert params[key]["log10_corner_freq"] == 0.5
        verdicts = {v["key"]: v["verdict"] for v in read_artifact(folder / "compare.yaml").summary["conclusions"]}
        assert {v["key"]: v["tuned_alone"][c] for v in t["verdicts"]} == verdicts
    assert "only smc tuned:" in res.output and "only mu tuned:" in res.output
    # the chapter shows one column per method tuned alone
    from auvctl.report import sweep_section
    from auvctl.report.render import environment, render_chapter
    from auvctl.report.section import RunData
    art = read_artifact(out / "sweep.yaml")
    html, ctx = render_chapter(environment(), sweep_section.SECTION, RunData(load_study(spec), out, {"sweep.yaml": art}))
    assert "<th>only SMC tuned</th><th>only mu tuned</th>" in html
    # the first screen names, for each changed verdict, the methods whose tuning alone changes it (read here)
    line = ctx["first_screen_lines"][0]["text"]
    for v in t["verdicts"]:
        if v["changed"]:
            movers = [{"smc": "SMC", "mu": "mu"}[c] for c, a in v["tuned_alone"].items() if a != v["hand_tuned"]]
            assert f"({v['key']}) (moved by {' and '.join(movers)}'s tuning alone)" in line if movers else \
                f"({v['key']}) (by neither method's tuning alone)" in line
    # a second sweep with nothing changed computes none of these runs again
    stamps = {a["folder"]: (out / a["folder"] / "compare.yaml").stat().st_mtime_ns for a in t["tuned_alone"].values()}
    res = CliRunner().invoke(main, ["sweep", str(spec), "-o", str(out), "-j", "1"])
    assert res.exit_code == 0, res.output
    assert {f: (out / f / "compare.yaml").stat().st_mtime_ns for f in stamps} == stamps
    again = read_artifact(out / "sweep.yaml").summary["conclusions_at_best"]
    assert run_independent(again) == run_independent(t)


def test_progress_eta_counts_each_kind_of_point_at_its_own_mean(monkeypatch):
    # Expected (hand-worked): ETA = sum over kinds of (points left x that kind's mean seconds) / parallelism, with
    # parallelism = computed seconds / wall time; a kind not timed yet counts at the slowest kind's mean, "at least"
    from auvctl.stages import sweep as stage
    clock = {"t": 0.0}
    monkeypatch.setattr(stage.time, "perf_counter", lambda: clock["t"])
    lines = []
    bar = stage._Progress(6, lines.append, kinds={"smc": 4, "mu": 2})
    clock["t"] = 1.0  # two SMC points of 1 s each, run side by side: parallelism 2
    bar.update({"id": "smc-a", "ran": True, "seconds": 1.0, "status": "ok"})
    bar.update({"id": "smc-b", "ran": True, "seconds": 1.0, "status": "ok"})
    assert "ETA at least 2 s (mu: none timed yet)" in lines[-1]  # (2 x 1 + 2 x 1) / 2
    clock["t"] = 6.0  # a mu point of 10 s: work 12 s in 6 s, parallelism 2; left 2 SMC at 1 s, 1 mu at 10 s
    bar.update({"id": "mu-a", "ran": True, "seconds": 10.0, "status": "ok"})
    assert lines[-1].startswith("sweep: 3/6 points (50 %), 0 up to date, 0.5 points/s, ETA 6 s;")
    bar.update({"id": "mu-b", "ran": False, "seconds": 0.5, "status": "ok"})  # up to date: not a timing
    assert "1 up to date" in lines[-1] and "ETA 1 s;" in lines[-1]  # 2 SMC points left at 1 s, parallelism 2
