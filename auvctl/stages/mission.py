"""Stage ``mission``: the spec's mission flown by each controller, fixed-point and scheduled (issue 16).

Reads ``linearize`` (the study's trim) and the design artifacts of ``mission.controllers``: each is
flown *fixed-point* (the study's own design, one design point). When the run folder has
``schedule.yaml`` (:data:`auvctl.contract.SCHEDULE`, written by the ``schedule`` stage) and
``mission.scheduled`` is true (and the spec has a ``schedule`` section when the pipeline has that stage:
:func:`schedule_asked`), each controller is flown *scheduled* as well: the local designs of
the schedule's points (``points[].name``, ``speed``, ``folder``; each folder a run folder with its
own ``linearize`` and design artifacts) blended over the measured speed
(:mod:`auvctl.simulation.scheduling`). A point folder without a design of a controller leaves that
controller's scheduled run out, with the reason in ``mission.yaml``.

Writes ``mission.yaml`` (per run label ``smc``, ``mu``, ``lqr``, ``smc_scheduled``, ...: the
metrics of :func:`auvctl.simulation.mission_metrics.mission_metrics`, the wall time; the mission as
flown, the surge-force feed-forward table, the schedule's points; ``schedule_effect``: per
controller, scheduled minus fixed-point, :func:`auvctl.simulation.mission_metrics.schedule_effect`) and ``mission.npz`` (a :class:`auvctl.mission_records.MissionRecord`: time series
``<label>.<signal>``, every ``stored_every_samples``-th controller sample (at most
:data:`MAX_STORED_SAMPLES` per run), plus ``waypoints`` and ``start``),
with provenance parents: linearize, the designs, schedule.yaml and each point's linearize and
design artifacts.

Surge-force feed-forward: the trim surge force X(u) of the study's operating point with its speed
replaced, at :data:`FEEDFORWARD_POINTS` speeds spanning the mission's (:func:`auvctl.linearize.trim`),
interpolated linearly; the same table for every controller.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from .. import contract
from ..artifacts import make_provenance, read_artifact, write_artifact
from ..errors import ArtifactError, SpecError
from ..linearize import trim
from ..mission_records import MissionRecord, MissionSeriesRecord
from ..records import read_record
from ..schedule_records import point_records
from ..simulation.mission import Mission, plant_sample, simulate_mission
from ..simulation.mission_metrics import mission_metrics_record, schedule_effect
from ..simulation.mission_metrics_record import DesignPoint, MissionSummary
from ..simulation.runner import COMPILING_MESSAGE, SimulationSettings
from ..simulation.scheduling import LocalDesign, ScheduledController
from ..spec import Study
from ..vehicle.compiled import compilation_pending, pack
from ..vehicle.model import build_model
from .simulate import load_controllers, settings_from_spec

__all__ = ["KIND", "MANIFEST", "run", "mission_from_spec", "feedforward_table", "local_design", "schedule_asked",
           "FEEDFORWARD_POINTS"]

KIND = contract.MISSION.kind
MANIFEST = contract.MISSION.manifest
#: speeds of the surge-force feed-forward table (trims), evenly spread over the mission's speeds
FEEDFORWARD_POINTS = 6
#: most samples kept per time series in mission.npz (the metrics use every sample)
MAX_STORED_SAMPLES = 4000
_DESIGNS = {"smc": contract.DESIGN_SMC, "mu": contract.DESIGN_MU, "lqr": contract.DESIGN_LQR}


def mission_from_spec(m: dict) -> Mission:
    """The :class:`~auvctl.simulation.mission.Mission` of a validated ``mission`` section."""
    prof = m["depth_profile"]
    g, d, v = m["guidance"], m["depth_autopilot"], m["speed_controller"]
    return Mission(
        duration=m["duration"], waypoints=tuple(tuple(w) for w in m["waypoints"]), depth=m["depth"],
        depth_profile=None if prof is None else (tuple(prof["times"]), tuple(prof["values"])),
        start_position=tuple(m["start"]["position"]), start_heading=m["start"]["heading"],
        speed_start=m["speed"]["start"], speed_target=m["speed"]["target"],
        speed_ramp_start=m["speed"]["ramp_start"], speed_ramp_time=m["speed"]["ramp_time"],
        current=tuple(m["current"]), lookahead=g["lookahead"], acceptance_radius=g["acceptance_radius"],
        turn_radius=g["turn_radius"], los_integral_gain=g["integral_gain"], depth_kp=d["kp"], depth_ki=d["ki"],
        max_pitch=d["max_pitch"],
        max_pitch_rate=d["max_pitch_rate"], speed_kp=v["kp"], speed_ki=v["ki"], max_surge_force=v["max_force"],
        speed_bound=m["speed_bound"], stop_at_last_waypoint=m["end"] == "last_waypoint")


def feedforward_table(model, operating_point: dict, speeds, points: int = FEEDFORWARD_POINTS):
    """(speeds [m/s], trim surge force X [N]) at ``points`` speeds over [min(speeds), max(speeds)]."""
    lo, hi = float(min(speeds)), float(max(speeds))
    grid = np.linspace(lo, hi, points) if hi > lo else np.array([lo])
    n = model.n_fins
    X = [float(trim(model, {**operating_point, "speed": float(s)}).u[n]) for s in grid]
    return grid, np.array(X)


def local_design(folder: Path, name: str, controller: str, n_fins: int):
    """(LocalDesign of ``controller`` in run folder ``folder``, [its artifact paths])."""
    lin_path = Path(folder) / contract.LINEARIZE.manifest
    lr = read_record(read_artifact(lin_path, kind=contract.LINEARIZE.kind))
    (ctrl,), paths = load_controllers(folder, [controller])
    x, u = np.asarray(lr.x_trim, float), np.asarray(lr.u_trim, float)
    return LocalDesign(name, float(x[6]), x, u[:n_fins], u[n_fins:n_fins + 6], ctrl), [lin_path, *paths]


def _schedule_points(out_dir: Path, controller: str, n_fins: int):
    """(local designs, artifact paths, None) of the schedule, or ([], [], reason) when it lacks the controller."""
    sched = read_artifact(Path(out_dir) / contract.SCHEDULE.manifest, kind=contract.SCHEDULE.kind)
    points = point_records(sched.summary, str(sched.path))
    designs, paths = [], []
    for p in points:
        folder = Path(out_dir) / p.folder
        if not (folder / _DESIGNS[controller].manifest).exists():
            return [], [], f"point {p.name} ({folder}) has no {_DESIGNS[controller].manifest}"
        d, ps = local_design(folder, p.name, controller, n_fins)
        if abs(d.speed - p.speed) > 1e-9:
            raise ArtifactError(f"{sched.path}: point {p.name} has speed {p.speed} m/s but its linearize "
                                f"artifact is trimmed at {d.speed} m/s")
        designs.append(d)
        paths += ps
    if not designs:
        return [], [], f"{sched.path} lists no points"
    return designs, paths, None


def schedule_asked(study: Study) -> bool:
    """Whether the study's schedule.yaml may be read: the pipeline's ``schedule`` stage is active for the study
    (its spec has the section), or the pipeline has no such stage (schedule.yaml made outside the pipeline).
    An artifact an optional stage left from an earlier spec is not read (auvctl.pipeline)."""
    from ..pipeline import STAGES
    st = next((s for s in STAGES if s.name == "schedule"), None)
    return st is None or st.active(study)


def run(study: Study, out_dir: Path, command: str = "auvctl mission", progress=None) -> Path:
    say = progress or (lambda msg: None)
    t_stage = time.perf_counter()
    m = study.spec.get("mission")
    if m is None:
        raise SpecError(study.path, "mission", "a mission section", "nothing")
    out_dir = Path(out_dir)
    lin_path = out_dir / contract.LINEARIZE.manifest
    lr = read_record(read_artifact(lin_path, kind=contract.LINEARIZE.kind))
    model = build_model(study.vehicle)
    n = model.n_fins
    sim = study.spec.get("simulate")
    settings = settings_from_spec(sim) if sim is not None else SimulationSettings()
    mission = mission_from_spec(m)
    ff = feedforward_table(model, study.spec["operating_point"], mission.speeds)
    packed = pack(model)
    parents = [lin_path]
    runs = []  # (label, controller name, local designs)
    notes = {}
    sched_path = out_dir / contract.SCHEDULE.manifest
    use_schedule = m["scheduled"] and sched_path.exists() and schedule_asked(study)
    for c in m["controllers"]:
        if not (out_dir / _DESIGNS[c].manifest).exists():
            raise ArtifactError(f"mission.controllers lists {c} but {out_dir / _DESIGNS[c].manifest} does not exist: "
                                f"run `auvctl {_DESIGNS[c].stage}` first, or remove {c} from mission.controllers")
        d, ps = local_design(out_dir, "study", c, n)
        parents += ps[1:]
        runs.append((c, c, [d]))
        if use_schedule:
            designs, ps, why = _schedule_points(out_dir, c, n)
            if why:
                notes[f"{c}_scheduled"] = f"not flown: {why}"
            else:
                runs.append((f"{c}_scheduled", c, designs))
                parents += [p for p in ps if p not in parents]
    if use_schedule:
        parents.append(sched_path)
    elif m["scheduled"]:
        notes["scheduled"] = (f"not flown: the run folder has no {contract.SCHEDULE.manifest}" if not sched_path.exists()
                              else "not flown: the spec has no schedule section (schedule.yaml is from another spec)")
    if compilation_pending(plant_sample):
        say(COMPILING_MESSAGE)
    schedule_points = None
    if use_schedule:
        schedule_points = tuple(DesignPoint(d.name, d.speed) for d in next((r[2] for r in runs if len(r[2]) > 1), []))
    series, run_metrics = {}, {}  # {run label: MissionSeriesRecord}, {run label: MissionRunMetrics}
    for label, cname, designs in runs:
        ctrl = ScheduledController(designs, model.fins.max_angle, model.fins.max_rate,
                                   settings.actuator_time_constant, settings.reference_rates, name=label)
        t0 = time.perf_counter()
        res = simulate_mission(model, ctrl, mission, ff, packed=packed, substeps=settings.substeps,
                               actuator_time_constant=settings.actuator_time_constant, name=label)
        wall = time.perf_counter() - t0
        step = max(1, -(-res.samples // MAX_STORED_SAMPLES))  # every step-th sample is stored
        met = dataclasses.replace(
            mission_metrics_record(res, m["metrics"]["depth_band"], m["metrics"]["turn_window"]), wall_time_s=wall,
            controller=cname, scheduled=len(designs) > 1 or label.endswith("_scheduled"),
            design_points=tuple(DesignPoint(d.name, d.speed) for d in designs), sample_time_s=ctrl.dt,
            stored_every_samples=step)
        run_metrics[label] = met
        say(f"mission, {label}: {res.status} ({res.t[-1]:.0f} s simulated in {wall:.1f} s; cross-track RMS "
            f"{met.cross_track_rms_m:.2f} m, waypoints reached {met.waypoints_reached}/{len(mission.waypoints)})")
        series[label] = MissionSeriesRecord.of(res, step)
    summary = MissionSummary(
        mission=_mission_record(mission, m), feedforward_speeds_m_s=tuple(ff[0].tolist()),
        feedforward_surge_force_n=tuple(ff[1].tolist()),
        settings={"substeps": settings.substeps, "actuator_time_constant_s": settings.actuator_time_constant,
                  "reference_rates": settings.reference_rates},
        runs=run_metrics, notes=notes, schedule_manifest=contract.SCHEDULE.manifest if use_schedule else None,
        schedule_points=schedule_points,
        schedule_effect={c: schedule_effect(run_metrics[c], run_metrics[f"{c}_scheduled"])
                         for c in m["controllers"] if f"{c}_scheduled" in run_metrics},
        stage_time_s=time.perf_counter() - t_stage)
    prov = make_provenance(KIND, command, study, {"mission": m}, parents=parents)
    record = MissionRecord(waypoints=np.asarray(mission.waypoints, float),
                           start=np.asarray(mission.start_position, float), runs=series)
    path = write_artifact(out_dir / MANIFEST, prov, summary.to_dict(), record.to_npz())
    say(f"wrote {path}")
    return path


def _mission_record(mission: Mission, m: dict) -> dict:
    """The mission as flown (units in the keys)."""
    return {"duration_s": mission.duration, "end": m["end"], "waypoints_m": [list(w) for w in mission.waypoints],
            "start_position_m": list(mission.start_position), "start_heading_rad": mission.start_heading,
            "depth_m": mission.depth, "depth_profile": m["depth_profile"],
            "speed_m_s": {"start": mission.speed_start, "target": mission.speed_target,
                          "ramp_start_s": mission.speed_ramp_start, "ramp_time_s": mission.speed_ramp_time},
            "current_earth_m_s": list(mission.current), "guidance": m["guidance"],
            "depth_autopilot": m["depth_autopilot"], "speed_controller": m["speed_controller"],
            "description": m["description"]}
