"""Missions: the scheduled controller, the outer loops, LOS guidance, the mission spec and stage.

Expected values, per test:
- schedule weights: the closed form of piecewise-linear interpolation (hat functions);
- scheduled == local: the compiled closed loop of auvctl.simulation.closed_loop (a second
  implementation of the same sliding mode and LTI laws, in numba), replayed sample by sample;
- outer loops and LOS: the equilibrium of the loops (depth z = z_d, heading = path angle, cross-track
  error 0 with no current), reached to stated tolerances;
- spec errors: the key path of the offending value.
"""

from dataclasses import replace

import numpy as np
import pytest
import yaml

from auvctl import contract
from auvctl.errors import SpecError
from auvctl.simulation.guidance import LineOfSight, wrap_angle
from auvctl.simulation.mission import Mission, simulate_mission
from auvctl.simulation.mission_metrics import mission_metrics
from auvctl.simulation.runner import SimulationSettings, attitude_model, simulate
from auvctl.simulation.scenario import Scenario
from auvctl.simulation.scheduling import ScheduledController, schedule_weights


def _study_doc(speed=3.0):
    from auvctl.spec import builtin_spec_path
    doc = yaml.safe_load(builtin_spec_path("study").read_text())
    for k in ("campaign", "variants"):
        doc.pop(k, None)
    doc["simulate"]["range_search"] = None
    doc["operating_point"]["speed"] = speed
    return doc


def _write_study(folder, doc):
    from auvctl.spec import builtin_spec_path
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "nps_auv2.yaml").write_text(builtin_spec_path("nps_auv2").read_text())
    (folder / "study.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    return folder / "study.yaml"


SHORT_MISSION = {"duration": 20.0, "controllers": ["smc", "lqr"], "waypoints": [[200.0, 0.0]], "depth": 2.0,
                 "speed": {"start": 2.0, "target": 3.0, "ramp_start": 2.0, "ramp_time": 10.0},
                 "current": [0.0, 0.2, 0.0]}


@pytest.fixture(scope="module")
def two_speeds(tmp_path_factory):
    """A run folder of the default study at 3 m/s (linearize, design smc, design lqr) with a point folder
    at 2 m/s in schedule/u2p0 and a schedule.yaml listing both (the form of contract.SCHEDULE)."""
    from auvctl.artifacts import PIPELINE_RECORD, make_provenance, write_artifact
    from auvctl.pipeline import inputs_record, run_pipeline, stage
    from auvctl.spec import load_study
    root = tmp_path_factory.mktemp("mission")
    doc = _study_doc(3.0)
    doc["mission"] = SHORT_MISSION
    # the schedule section makes the mission stage read schedule.yaml (mission.schedule_asked); the
    # schedule.yaml below stands in for the schedule stage's (which would also design mu at each point)
    doc["schedule"] = {"speeds": [2.0, 3.0]}
    run = root / "run"
    study = load_study(_write_study(root, doc))
    stages = ["linearize", "design smc", "design lqr"]
    run_pipeline(study, run, only=stages)
    point = run / "schedule" / "u2p0"
    run_pipeline(load_study(_write_study(point, _study_doc(2.0))), point, only=stages)
    parents = [f / m for f in (run, point) for m in ("linearize.yaml", "design_smc.yaml", "design_lqr.yaml")]
    # written with the inputs record the pipeline gives the schedule stage, so the mission stage accepts it as
    # the schedule stage's own (auvctl.pipeline refuses a parent made outside the pipeline)
    token = PIPELINE_RECORD.set(inputs_record(stage("schedule"), study, run))
    try:
        prov = make_provenance(contract.SCHEDULE.kind, "test", study, {"schedule": {"speeds": [2.0, 3.0]}}, parents)
        write_artifact(run / contract.SCHEDULE.manifest, prov, {"points": [
            {"name": "u2p0", "speed": 2.0, "pitch": 0.0, "folder": "schedule/u2p0"},
            {"name": "u3p0", "speed": 3.0, "pitch": 0.0, "folder": "."}]})
    finally:
        PIPELINE_RECORD.reset(token)
    return study, run, point


def test_schedule_weights_are_hat_functions():
    # closed form: w_k = (s_{k+1} - u) / (s_{k+1} - s_k) between s_k and s_{k+1}, 1 at a design point
    s = [1.5, 2.0, 3.0]
    assert schedule_weights(s, 2.0).tolist() == [0.0, 1.0, 0.0]
    assert schedule_weights(s, 1.5).tolist() == [1.0, 0.0, 0.0]
    assert schedule_weights(s, 3.0).tolist() == [0.0, 0.0, 1.0]
    np.testing.assert_allclose(schedule_weights(s, 2.25), [0.0, 0.75, 0.25], rtol=0, atol=1e-15)
    np.testing.assert_allclose(schedule_weights(s, 1.6), [0.8, 0.2, 0.0], rtol=0, atol=1e-15)
    assert schedule_weights(s, 0.5).tolist() == [1.0, 0.0, 0.0]  # clamped below
    assert schedule_weights(s, 9.0).tolist() == [0.0, 0.0, 1.0]  # and above
    for u in np.linspace(1.0, 3.5, 26):
        w = schedule_weights(s, u)
        assert w.min() >= 0 and abs(w.sum() - 1) < 1e-15


def _locals(study, run, point, controller):
    from auvctl.stages.mission import local_design
    from auvctl.vehicle.model import build_model
    model = build_model(study.vehicle)
    a, _ = local_design(point, "u2p0", controller, model.n_fins)
    b, _ = local_design(run, "u3p0", controller, model.n_fins)
    return model, [a, b]


@pytest.mark.parametrize("controller", ["smc", "lqr", "lqr_rate_band"])
def test_scheduled_equals_local_at_each_design_point(two_speeds, controller):
    """At a design speed the scheduled controller issues the local controller's commands, sample by sample
    (the compiled closed loop's, on the point's linear model, with fin limits, clipping and anti-windup)."""
    from auvctl.records import read_record
    from auvctl.artifacts import read_artifact
    study, run, point = two_speeds
    model, designs = _locals(study, run, point, "lqr" if controller.startswith("lqr") else controller)
    if controller == "lqr_rate_band":  # the anti-windup band of the fin rate limit (as mu's model recovery uses)
        designs = [replace(d, controller=replace(d.controller, aw_rate_limit=True)) for d in designs]
    settings = SimulationSettings(plant="linear")
    # ramps fast and large enough to clip fins (exercises the angle clip, integrator hold and anti-windup)
    sc = Scenario("replay", 6.0, {"psi": {"kind": "ramp", "start": 0.5, "rate": 1.0, "amplitude": 0.5},
                                  "theta": {"kind": "ramp", "start": 1.0, "rate": 1.0, "amplitude": -0.4},
                                  "phi": {"kind": "ramp", "start": 1.5, "rate": 1.0, "amplitude": 0.3}})
    sched = ScheduledController(designs, model.fins.max_angle, model.fins.max_rate, settings.actuator_time_constant)
    for j, d in enumerate(designs):
        folder = point if j == 0 else run
        lr = read_record(read_artifact(folder / "linearize.yaml"))
        A, B = attitude_model(lr.A_full, lr.B_full, lr.full_states, lr.full_inputs, model.input_names[:model.n_fins])
        u_trim = np.concatenate([d.fin_trim, d.tau_trim, np.zeros(6)])
        res = simulate(model, d.x_trim, u_trim, d.controller, sc, settings, linear=(A, B))
        assert res.status == "completed"
        assert np.max(np.abs(res.commands)) >= model.fins.max_angle[0] - 1e-12  # the fins did clip
        sched.reset()
        cmds = np.array([sched.step(res.x[k, 3:6], res.references[k], d.speed, res.fins[k])
                         for k in range(res.samples)])
        assert sched.last_weights[j] == 1.0
        np.testing.assert_allclose(cmds, res.commands, rtol=0, atol=1e-10)


def test_scheduled_blends_between_points(two_speeds):
    # closed form: at u = 2.5 m/s the first command (zero states, same error) is the mean of the local ones
    study, run, point = two_speeds
    model, designs = _locals(study, run, point, "smc")
    sched = ScheduledController(designs, model.fins.max_angle, model.fins.max_rate, 0.05)
    att, ref = np.zeros(3), np.array([0.0, 1e-4, -2e-4])  # small: inside the boundary layer, no fin clips
    alone = []
    for d in designs:
        one = ScheduledController([d], model.fins.max_angle, model.fins.max_rate, 0.05)
        alone.append(one.step(att, ref, 99.0, d.fin_trim))
    mid = sched.step(att, ref, 2.5, designs[0].fin_trim)
    assert np.max(np.abs(mid)) < model.fins.max_angle[0]
    np.testing.assert_allclose(mid, 0.5 * (alone[0] + alone[1]), rtol=0, atol=1e-14)


def test_los_geometry_closed_form():
    # closed form: the leg from (0, 0) to (0, 100) (due east) has path angle pi/2; a point 5 m north of it has
    # cross-track error -5 m (e = -(x - x0) sin(pi/2) + (y - y0) cos(pi/2)) and psi_d = pi/2 + atan(5 / Delta)
    los = LineOfSight((0.0, 0.0), [(0.0, 100.0), (50.0, 100.0)], lookahead=20.0, acceptance_radius=5.0)
    psi_d, e, reached = los.update(5.0, 30.0)
    assert e == pytest.approx(-5.0) and reached == -1
    assert psi_d == pytest.approx(np.pi / 2 + np.arctan(5.0 / 20.0))
    _, _, reached = los.update(0.0, 97.0)  # inside the circle of acceptance of the first waypoint
    assert reached == 0 and los.state.leg == 1
    assert wrap_angle(3 * np.pi / 2) == pytest.approx(-np.pi / 2)


@pytest.fixture(scope="module")
def fixed_smc(two_speeds):
    from auvctl.stages.mission import feedforward_table, local_design
    from auvctl.vehicle.model import build_model
    study, run, _ = two_speeds
    model = build_model(study.vehicle)
    d, _ = local_design(run, "study", "smc", model.n_fins)
    ctrl = ScheduledController([d], model.fins.max_angle, model.fins.max_rate, 0.05, name="smc")
    return model, d, ctrl, feedforward_table(model, study.spec["operating_point"], (2.0, 3.0))


def test_outer_loops_hold_depth_and_heading_on_the_linear_model(two_speeds, fixed_smc):
    """A 90 degree turn onto an eastward leg and a 5 m dive on the linear model (no current): depth and heading
    settle at the references. Tolerance: |z - z_d| <= 0.05 m (1 % of the dive) and |psi - pi/2| <= 0.01 rad and
    cross-track error <= 0.1 m over the last 20 s of 120 s (the loops' equilibrium is exactly z_d, pi/2, 0)."""
    from auvctl.records import read_record
    from auvctl.artifacts import read_artifact
    study, run, _ = two_speeds
    model, d, ctrl, ff = fixed_smc
    lr = read_record(read_artifact(run / "linearize.yaml"))
    A, B = attitude_model(lr.A_full, lr.B_full, lr.full_states, lr.full_inputs, model.input_names[:model.n_fins])
    mission = Mission(duration=120.0, waypoints=((0.0, 2000.0),), depth=5.0, speed_start=3.0, speed_target=3.0)
    res = simulate_mission(model, ctrl, mission, ff, plant="linear", linear=(A, B, d.x_trim, d.fin_trim))
    assert res.status == "completed"
    last = res.t >= res.t[-1] - 20.0
    assert np.max(np.abs(res.x[last, 2] - 5.0)) <= 0.05
    assert np.max(np.abs(res.x[last, 5] - np.pi / 2)) <= 0.01
    assert np.max(np.abs(res.cross_track[last])) <= 0.1
    # and the loops did act: the vehicle turned by 90 degrees and dived from the surface
    assert res.x[0, 5] == 0.0 and res.x[0, 2] == 0.0


def test_los_converges_to_the_line_without_current(fixed_smc):
    """Nonlinear vehicle, no current, start 15 m beside the second leg: the cross-track error falls below 0.1 m
    (the LOS law's equilibrium is e = 0 without current) and the waypoint is reached."""
    model, d, ctrl, ff = fixed_smc
    mission = Mission(duration=120.0, waypoints=((20.0, 0.0), (2000.0, 0.0)), start_position=(0.0, 15.0, 0.0),
                      speed_start=3.0, speed_target=3.0)
    res = simulate_mission(model, ctrl, mission, ff)
    assert res.status == "completed"
    m = mission_metrics(res)
    assert m["waypoint_times_s"][0] is not None and m["waypoint_times_s"][1] is None
    last = res.t >= res.t[-1] - 20.0
    assert np.max(np.abs(res.cross_track[last])) < 0.1
    assert np.max(np.abs(res.cross_track)) > 5.0  # it did start off the line


def test_mission_stage_flies_fixed_and_scheduled(two_speeds):
    from auvctl.artifacts import read_artifact
    from auvctl.pipeline import run_stage, why_stale, stage
    study, run, point = two_speeds
    path = run_stage("mission", study, run)
    art = read_artifact(path, kind=contract.MISSION.kind)
    runs = art.summary["runs"]
    assert set(runs) == {"smc", "smc_scheduled", "lqr", "lqr_scheduled"}
    for label, m in runs.items():
        assert m["status"] == "completed", label
        assert m["scheduled"] == label.endswith("_scheduled")
    assert [p["name"] for p in runs["smc_scheduled"]["design_points"]] == ["u2p0", "u3p0"]
    # the mission starts at 2 m/s: the scheduled controller starts on the 2 m/s design, ends on the 3 m/s one
    w = art.arrays["smc_scheduled.weights"]
    assert w[0].tolist() == [1.0, 0.0] and w[-1, 1] > 0.9
    assert art.arrays["smc.weights"].shape[1] == 1
    parents = {p["path"].rsplit("/", 1)[-1] for p in art.provenance["parents"]}
    assert {"schedule.yaml", "design_smc.yaml", "design_lqr.yaml", "linearize.yaml"} <= parents
    assert why_stale(stage("mission"), study, run) is None


def test_bad_mission_spec_names_the_key(tmp_path):
    from auvctl.spec import load_study
    doc = _study_doc()
    doc.pop("design_lqr")
    doc["simulate"]["controllers"] = ["smc", "mu"]
    doc["mission"] = {**SHORT_MISSION, "waypoints": [[100.0, 0.0], [5.0]], "controllers": ["smc", "lqr"]}
    with pytest.raises(SpecError) as exc:
        load_study(_write_study(tmp_path / "a", doc))
    assert "mission.waypoints[1]: expected a list of 2 finite numbers" in str(exc.value)
    doc["mission"] = {**SHORT_MISSION, "controllers": ["smc", "lqr"],
                      "depth_profile": {"times": [0.0, 10.0, 5.0], "values": [0.0, 5.0, 5.0]}}
    with pytest.raises(SpecError) as exc:
        load_study(_write_study(tmp_path / "b", doc))
    text = str(exc.value)
    assert "mission.controllers[1]: expected a controller with a design_lqr section" in text
    assert "mission.depth_profile.times: expected increasing times" in text
    doc["mission"] = {**SHORT_MISSION, "controllers": ["smc"], "guidance": {"lookahead": -1.0}}
    with pytest.raises(SpecError, match=r"mission\.guidance\.lookahead: expected a finite number > 0 \[m\]"):
        load_study(_write_study(tmp_path / "c", doc))


def test_mission_chapter_renders_the_artifact(two_speeds):
    """The report chapter shows each run of mission.yaml with its numbers, the plan view and the profiles
    (expected values: the artifact's own summary, formatted as the chapter formats them)."""
    from auvctl.artifacts import read_artifact
    from auvctl.pipeline import run_stage
    from auvctl.report import SECTIONS
    from auvctl.report.mission_section import SECTION, run_label
    from auvctl.report.render import environment, render_chapter
    from auvctl.report.section import RunData
    from markupsafe import escape
    study, run, _ = two_speeds
    if not (run / contract.MISSION.manifest).exists():
        run_stage("mission", study, run)
    assert SECTION in SECTIONS
    art = read_artifact(run / contract.MISSION.manifest, kind=contract.MISSION.kind)
    html, ctx = render_chapter(environment(), SECTION, RunData(study, run, {contract.MISSION.manifest: art}))
    from auvctl.simulation.mission_metrics_record import MissionRunMetrics
    for label, m in art.summary["runs"].items():
        assert str(escape(run_label(label, MissionRunMetrics.from_dict(m, label)))) in html  # autoescaped
        assert format(float(m["cross_track_rms_m"]), ".3g") in html
        assert format(float(m["path_deviation_rms_m"]), ".3g") in html
    assert html.count("<img") == 2  # plan view and profiles
    assert "What the schedule changes" in html and len(ctx["effects"]) == 2
    assert "scheduled (2 points, 2 .. 3 m/s)" in ctx["first_screen_lines"][0]["text"]


def test_los_offset_in_a_cross_current_matches_the_closed_form(fixed_smc):
    """Nonlinear vehicle at 3 m/s on a northward leg, 0.2 m/s current towards the east: plain LOS settles where
    its heading atan(-e / Delta) is the crab angle that cancels the current, sin(psi) = -v_c / U, so
    e = Delta v_c / sqrt(U^2 - v_c^2) = 1.34 m (Delta = 20 m, U = 3 m/s through the water); within 10 %
    (the hull's small drift angle in the turn-free steady state and U's split between ground and water)."""
    model, d, ctrl, ff = fixed_smc
    mission = Mission(duration=90.0, waypoints=((5000.0, 0.0),), speed_start=3.0, speed_target=3.0,
                      current=(0.0, 0.2, 0.0), lookahead=20.0)
    res = simulate_mission(model, ctrl, mission, ff)
    assert res.status == "completed"
    expected = 20.0 * 0.2 / np.sqrt(3.0 ** 2 - 0.2 ** 2)
    last = res.t >= res.t[-1] - 10.0
    assert np.mean(res.cross_track[last]) == pytest.approx(expected, rel=0.1)
    assert np.ptp(res.cross_track[last]) < 0.05  # settled


def test_integral_los_law_matches_its_definition():
    # closed form (Borhaug et al. 2008; auvctl.simulation.guidance): psi_d = pi_p - atan((e + sigma e_int) / Delta),
    # e_int += dt Delta e / (Delta^2 + (e + sigma e_int)^2); reset to 0 when the next leg becomes active
    los = LineOfSight((0.0, 0.0), [(0.0, 100.0), (50.0, 100.0)], lookahead=20.0, acceptance_radius=5.0,
                      integral_gain=0.5)
    psi_d, e, _ = los.update(5.0, 30.0, 0.1)  # due east leg, 5 m north of it: e = -5 m
    assert e == pytest.approx(-5.0, abs=1e-12) and psi_d == pytest.approx(np.pi / 2 + np.arctan(5.0 / 20.0), abs=1e-12)
    assert los.state.integral == pytest.approx(0.1 * 20.0 * -5.0 / (400.0 + 25.0), rel=1e-12)
    i1 = los.state.integral
    psi_d, e, _ = los.update(5.0, 30.0, 0.1)
    assert psi_d == pytest.approx(np.pi / 2 - np.arctan((-5.0 + 0.5 * i1) / 20.0), abs=1e-12)
    los.update(0.0, 98.0, 0.1)  # inside the circle of acceptance: the second leg (due north) is active, e = -2 m
    assert los.state.leg == 1 and los.state.integral == pytest.approx(0.1 * 20.0 * -2.0 / (400.0 + 4.0), rel=1e-12)
    plain = LineOfSight((0.0, 0.0), [(0.0, 100.0)], lookahead=20.0, acceptance_radius=5.0)
    assert plain.update(5.0, 30.0, 0.1)[0] == pytest.approx(np.pi / 2 + np.arctan(5.0 / 20.0), abs=1e-12)
    assert plain.state.integral == 0.0


def test_integral_los_removes_the_offset_in_a_cross_current(fixed_smc):
    """The mission of the plain-LOS test above with integral LOS (sigma = 0.5): it settles on the path (equilibrium
    e = 0, Borhaug et al. 2008) with the heading at the crab angle, so -Delta tan(psi_d) = sigma e_int equals the
    plain LOS offset's closed form, Delta v_c / sqrt(U^2 - v_c^2) = 1.34 m, within 10 % (as that test); the
    cross-track error over the last 10 s is below 0.05 m (plain LOS: 1.34 m)."""
    model, d, ctrl, ff = fixed_smc
    mission = Mission(duration=150.0, waypoints=((5000.0, 0.0),), speed_start=3.0, speed_target=3.0,
                      current=(0.0, 0.2, 0.0), lookahead=20.0, los_integral_gain=0.5)
    res = simulate_mission(model, ctrl, mission, ff)
    assert res.status == "completed"
    last = res.t >= res.t[-1] - 10.0
    assert np.max(np.abs(res.cross_track[last])) < 0.05
    crab = 20.0 * 0.2 / np.sqrt(3.0 ** 2 - 0.2 ** 2)
    assert np.mean(-20.0 * np.tan(res.heading_los[last])) == pytest.approx(crab, rel=0.1)


def test_schedule_effect_is_the_difference_of_the_runs(two_speeds):
    # expected: the two runs' own metrics in mission.yaml, subtracted
    from auvctl.artifacts import read_artifact
    from auvctl.pipeline import run_stage
    study, run, _ = two_speeds
    if not (run / contract.MISSION.manifest).exists():
        run_stage("mission", study, run)
    s = read_artifact(run / contract.MISSION.manifest).summary
    assert set(s["schedule_effect"]) == {"smc", "lqr"}
    e = s["schedule_effect"]["smc"]
    fixed, sched = s["runs"]["smc"], s["runs"]["smc_scheduled"]
    assert e["heading_error_rms_rad"]["change"] == pytest.approx(sched["heading_error_rms_rad"]
                                                                 - fixed["heading_error_rms_rad"], abs=1e-15)
    assert e["rate_limit_fraction"]["scheduled"] == sched["fins"]["rate_limit_fraction"]


def test_mission_artifact_round_trips_through_its_record(two_speeds, tmp_path):
    # Expected: the mission stage's own NPZ file as numpy.load reads it (the second reader): the record read from
    # it gives the same keys (every key the stage writes is a field of MissionRecord, and no more) and
    # bit-identical arrays; written and read again through write_artifact/read_artifact, the same record
    from auvctl.artifacts import read_artifact, write_artifact
    from auvctl.errors import ArtifactError
    from auvctl.mission_records import MissionRecord
    from auvctl.pipeline import run_stage
    from auvctl.records import read_record
    study, run, _ = two_speeds
    if not (run / contract.MISSION.manifest).exists():
        run_stage("mission", study, run)
    art = read_artifact(run / contract.MISSION.manifest, kind=contract.MISSION.kind)
    rec = read_record(art)
    assert type(rec) is MissionRecord and list(rec.runs) == list(art.summary["runs"])
    with np.load(run / contract.MISSION.npz) as z:
        raw = {k: z[k] for k in z.files if k != "_provenance"}
    arrays = rec.to_npz()
    assert list(arrays) == list(raw)  # same keys in the same order (the file's bytes unchanged)
    for k, v in raw.items():
        assert arrays[k].dtype == v.dtype and np.array_equal(arrays[k], v), k
    path = write_artifact(tmp_path / contract.MISSION.manifest, art.provenance | {"parents": []}, art.summary, arrays)
    assert read_record(read_artifact(path, kind=contract.MISSION.kind)) == rec
    r = rec.run("smc_scheduled")
    assert r.x.shape == (r.t.size, 12) and r.weights.shape[1] == 2
    with pytest.raises(ArtifactError, match="no time series of the run 'mu'"):
        rec.run("mu")
    with pytest.raises(ArtifactError, match=r"expected the arrays weights.*\(key prefix 'smc.'\)"):
        MissionRecord.from_npz({k: v for k, v in raw.items() if k != "smc.weights"}, "mission.npz")


def test_mission_summary_round_trips_through_its_record(two_speeds):
    # Expected: the mission stage's own manifest as yaml.safe_load reads it (the second reader): the summary read
    # into MissionSummary and written back (non-finite numbers as to_plain's strings) is the same mapping, keys in
    # the same order, so every key the stage writes is a field of a record, and no more
    from auvctl.artifacts import read_artifact, to_plain
    from auvctl.errors import ArtifactError
    from auvctl.pipeline import run_stage
    from auvctl.simulation.mission_metrics_record import MissionRunMetrics, MissionSummary
    study, run, _ = two_speeds
    if not (run / contract.MISSION.manifest).exists():
        run_stage("mission", study, run)
    s = yaml.safe_load((run / contract.MISSION.manifest).read_text())["summary"]
    assert s == read_artifact(run / contract.MISSION.manifest).summary
    rec = MissionSummary.from_dict(s)
    assert list(rec.runs) == ["smc", "smc_scheduled", "lqr", "lqr_scheduled"] and set(rec.schedule_effect) == {"smc", "lqr"}
    assert [p.name for p in rec.runs["lqr_scheduled"].design_points] == ["u2p0", "u3p0"]
    assert rec.runs["smc"].stored_every_samples >= 1 and len(rec.runs["smc"].fins.per_fin) >= 4
    back = to_plain(rec.to_dict())
    assert back == s and list(back) == list(s) and list(back["runs"]["smc"]) == list(s["runs"]["smc"])
    bad = dict(s["runs"]["smc"])
    bad.pop("heading_error_rms_rad")
    with pytest.raises(ArtifactError, match=r"runs.smc: expected the key 'heading_error_rms_rad'"):
        MissionRunMetrics.from_dict(bad, "runs.smc")
