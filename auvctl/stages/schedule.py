"""Stage ``schedule``: the designs at each operating point of a gain schedule, and each design at every point.

The study's ``schedule`` section lists operating points (speeds, optionally trim pitch
attitudes; :mod:`auvctl.schedule`). For each point this stage

1. builds the point's study: the study with ``operating_point.speed`` and
   ``operating_point.attitude[1]`` replaced (:func:`auvctl.overrides.operating_point_override`,
   merged and validated by :func:`auvctl.spec.point_study`);
2. runs linearize, design smc, design mu, design lqr (when the spec has it) and analyze for
   it in ``<run folder>/schedule/<point>/`` (:func:`auvctl.stages.derived.run_derived`: seeded
   with the study's artifacts it would make identically, so the point at the study's own
   operating point copies the study's, then :func:`auvctl.pipeline.run_pipeline`; each point
   is a full run folder with provenance, and a rerun with nothing changed skips every stage).
   The points do not simulate: the nonlinear cases and the range search cost more than the
   designs (the mission simulator of the scheduled controller is another stage's);

then it judges the controller designed at point i on the plant linearised at point j, for
every controller and every pair (i, j) (the *design grid*), with the analysis's own function
(:func:`auvctl.analysis.controller_analysis.analyse_controller`, the weights of plant j's analysis:
its mu design's recorded weights, :func:`auvctl.stages.analyze.loop_weights`), so the grid's
diagonal is each point's analysis. Each controller is taken as the analysis takes it
(:func:`auvctl.stages.analyze.folder_controllers`: the SMC through its small-signal equivalent,
the mu controller as synthesised, the continuous LQI with its estimator); the loop is the
linear deviation loop about plant j's trim, the controller's own trim not transferred.

``schedule.yaml`` (a :class:`auvctl.schedule_records.ScheduleSummary`) holds the points (name, speed, pitch, folder, manifests: what a reader of a
point loads) and per controller the grid's entries (closed-loop stability, largest real part of
the closed-loop poles, loop-at-a-time classical and disk margins, the multivariable disk margin,
robust stability and robust performance mu with upper and lower bounds); its provenance parents
are every point's manifests.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

from .. import contract
from ..analysis.controller_analysis import analyse_controller, attitude_plant
from ..artifacts import fval, make_provenance, read_artifact, write_artifact
from ..analysis.blocks import MuError
from ..errors import DesignError, ModelError, SpecError, SynthesisError, TrimError
from ..records import read_record
from ..result_summaries import AnalyzedControllerSummary
from ..schedule_records import (ControllerGrid, FixedDesign, FixedPlantRow, FixedControllerDesign, GridEntry, GridLoopMargin,
                                GridMu, MinLoopMargins, SchedulePointRecord, ScheduleSummary, ScheduleTiming,
                                WorstTransfer)
from ..schedule import SchedulePoint
from ..spec import Study, point_studies
from . import analyze as analyze_stage
from . import mu_weights
from . import linearize as linearize_stage
from .derived import run_derived
from .variant_numbers import CONTROLLERS, DESIGN_MANIFESTS

__all__ = ["KIND", "MANIFEST", "FOLDER", "SCHEDULE_STAGES", "run", "point_folder", "grid_entry",
           "fixed_design", "worst_transfer", "mu_cell", "DEFINITIONS"]

KIND = contract.SCHEDULE.kind
MANIFEST = contract.SCHEDULE.manifest
#: the points' run folders are <run folder>/schedule/<point name>/
FOLDER = contract.SCHEDULE_FOLDER
#: the stages a point runs (in pipeline order); no simulate (see the module docstring)
SCHEDULE_STAGES = ("linearize", "design smc", "design mu", "design lqr", "analyze")


def point_folder(out_dir, name: str) -> Path:
    """The run folder of schedule point ``name`` of the study whose run folder is ``out_dir``."""
    return Path(out_dir) / FOLDER / name


def grid_entry(summary: AnalyzedControllerSummary) -> GridEntry:
    """A grid cell from the analysis record of its stable loop (:func:`auvctl.stages.analyze.controller_summary`;
    an unstable loop's cell is :meth:`GridEntry.unstable`, its poles only: its margins and mu mean nothing).

    The same numbers, without the definitions (in :data:`DEFINITIONS`), plus the smallest
    loop-at-a-time margins over the outputs and robust stability's mu as both bounds (exact for
    one full block).
    """
    if not summary.closed_loop_stable:
        return GridEntry.unstable(summary.closed_loop_max_real_pole)
    rs = summary.robust_stability
    margins = summary.loop_margins
    gm = [m.gain_margin_db for m in margins if m.gain_margin_db is not None]
    return GridEntry(
        closed_loop_stable=True, closed_loop_max_real_pole=summary.closed_loop_max_real_pole,
        nominal_performance=summary.nominal_performance.value,
        robust_stability=GridMu(mu_upper_bound_peak=rs.value, mu_lower_bound_peak=rs.value,
                                peak_frequency_rad_s=rs.peak_frequency_rad_s),
        robust_performance=summary.robust_performance,
        loop_margins=tuple(GridLoopMargin(output=m.output, gain_margin_db=m.gain_margin_db,
                                          phase_margin_deg=m.phase_margin_deg, crossover_rad_s=m.crossover_rad_s,
                                          disk_margin=m.disk_margin) for m in margins),
        min_loop_margins=MinLoopMargins(gain_margin_db=min(gm) if gm else None,
                                        phase_margin_deg=min(m.phase_margin_deg for m in margins),
                                        disk_margin=min(m.disk_margin for m in margins)),
        multivariable_disk_margin=summary.multivariable_disk_margin)


def _point_record(p: SchedulePoint, pdir: Path, out_dir: Path, stages: dict, seconds: float) -> SchedulePointRecord:
    def made(art):
        return art.manifest if (pdir / art.manifest).exists() else None
    return SchedulePointRecord(name=p.name, speed=p.speed, pitch=p.pitch, folder=str(pdir.relative_to(out_dir)),
                               stages=stages, seconds=seconds, linearize=made(contract.LINEARIZE),
                               design_smc=made(contract.DESIGN_SMC), design_mu=made(contract.DESIGN_MU),
                               design_lqr=made(contract.DESIGN_LQR), analyze=made(contract.ANALYZE))


def run(study: Study, out_dir: Path, command: str = "auvctl run", progress=None) -> Path:
    say = progress or (lambda msg: None)
    out_dir = Path(out_dir)
    if study.spec.get("schedule") is None:
        raise SpecError(study.path, "schedule", "a schedule section (the schedule stage runs it)", "nothing")
    t_stage = time.perf_counter()
    points, parents, plants, loops, outputs = [], [], [], [], []
    for p, pstudy in point_studies(study):
        t0 = time.perf_counter()
        pdir = point_folder(out_dir, p.name)
        try:
            done = run_derived(study, out_dir, pstudy, pdir, SCHEDULE_STAGES, command=command, label=p.name,
                               progress=say)
        except (TrimError, DesignError, SynthesisError, ModelError, MuError) as exc:
            # the point's own stages raise with the study's path: say which point failed, keep the type
            raise type(exc)(f"schedule point {p.name} ({p.speed:g} m/s, folder {pdir}): {exc}") from exc
        points.append(_point_record(p, pdir, out_dir, done.stages, time.perf_counter() - t0))
        lin_path = pdir / linearize_stage.MANIFEST
        lr = read_record(read_artifact(lin_path, kind=linearize_stage.KIND))
        G = attitude_plant(lr)
        outputs.append(list(lr.outputs))
        controllers, design_paths, mu_art = analyze_stage.folder_controllers(pstudy, pdir)
        parents += [lin_path, *design_paths, pdir / analyze_stage.MANIFEST]
        plants.append(G)
        loops.append((controllers, mu_art, pstudy))
    omega = mu_weights.analysis_grid(study.spec["design_mu"])   # design_mu.analysis_frequency [rad/s], every point's
    t_grid, cpu_grid = time.perf_counter(), time.process_time()
    weights = [analyze_stage.loop_weights(pstudy, G, mu_art, omega, say)
               for G, (_, mu_art, pstudy) in zip(plants, loops)]
    names = [p.name for p in points]
    grid = {}
    for c in CONTROLLERS:
        if not all(c in ctrls for ctrls, _, _ in loops):
            continue
        say(f"design grid of {c}: {len(names)} x {len(names)} loops")
        rows = []
        for ctrls, _, _ in loops:
            K = ctrls[c]
            row = []
            for G, lw, names_j in zip(plants, weights, outputs):
                a = analyse_controller(G, K, omega, lw.bound_S, lw.bound_KS, lw.P, names_j, margins_if_unstable=False)
                row.append(grid_entry(analyze_stage.controller_summary(a, G.noutputs, G.ninputs)) if a.stable
                           else GridEntry.unstable(a.max_real_pole))
            rows.append(tuple(row))
        grid[c] = ControllerGrid(orders=tuple(int(ctrls[c].nstates) for ctrls, _, _ in loops), entries=tuple(rows))
    seconds_grid, cpu_grid = time.perf_counter() - t_grid, time.process_time() - cpu_grid
    study_point = _study_point(study, points)
    summary = ScheduleSummary(
        points=tuple(points), design_points=tuple(names), plant_points=tuple(names), study_point=study_point,
        weights=tuple(lw.weights.option for lw in weights), grid=grid,
        fixed_design=fixed_design(grid, names, study_point), worst_transfer=worst_transfer(grid, names),
        timing_s=ScheduleTiming(points=sum(p.seconds for p in points), grid=seconds_grid, grid_cpu=cpu_grid,
                                stage=time.perf_counter() - t_stage),
        definitions=DEFINITIONS)
    prov = make_provenance(KIND, command, study, {"schedule": study.spec["schedule"],
                                                  "stages": list(SCHEDULE_STAGES),
                                                  "omega": [float(omega[0]), float(omega[-1]), len(omega)]},
                           parents=[q for q in parents if q.exists()])
    path = write_artifact(out_dir / MANIFEST, prov, summary.to_dict())
    say(f"wrote {path} (points {summary.timing_s.points:.1f} s, grid {seconds_grid:.1f} s wall, "
        f"{cpu_grid:.1f} s CPU)")
    return path


def _study_point(study: Study, points: list) -> str | None:
    """The point at the study's own operating point (same speed and pitch), or None."""
    op = study.spec["operating_point"]
    for p in points:
        if p.speed == float(op["speed"]) and p.pitch == float(op["attitude"][1]):
            return p.name
    return None


def _min_disk(entry: GridEntry) -> float | None:
    m = entry.min_loop_margins
    return None if m is None else m.disk_margin


def _mimo(entry: GridEntry) -> float | None:
    m = entry.multivariable_disk_margin
    return None if m is None else m.alpha_guaranteed_from_mu_upper_bound


def fixed_design(grid: dict, names: list, design_point: str | None) -> FixedDesign | None:
    """How the designs of one point (the study's) fare at every point, beside each point's own design.

    Per controller (``grid``: {controller: ControllerGrid}): ``unstable_at`` (the plant points where the
    fixed design's loop is unstable), ``smallest_disk_margin_at`` (the plant point of its smallest
    loop-at-a-time disk margin among the stable loops), and per plant point the fixed design's and the
    point's own design's smallest loop-at-a-time disk margin, guaranteed multivariable disk margin (from
    the mu upper bound) and robust-performance mu upper and lower bounds. None without a design point.
    """
    if design_point is None:
        return None
    i = names.index(design_point)
    controllers = {}
    for c, g in grid.items():
        per = []
        for j, plant in enumerate(names):
            fixed, own = g.entry(i, j), g.entry(j, j)
            (fu, fl), (ou, ol) = mu_cell(fixed), mu_cell(own)
            per.append(FixedPlantRow(plant_point=plant, stable=fixed.closed_loop_stable,
                                     max_real_pole=fixed.closed_loop_max_real_pole,
                                     min_disk_margin=_min_disk(fixed), own_min_disk_margin=_min_disk(own),
                                     mimo_disk_margin_guaranteed=_mimo(fixed),
                                     own_mimo_disk_margin_guaranteed=_mimo(own), rp_mu_upper_bound=fu,
                                     rp_mu_lower_bound=fl, own_rp_mu_upper_bound=ou, own_rp_mu_lower_bound=ol))
        stable = [r for r in per if r.stable]
        controllers[c] = FixedControllerDesign(
            unstable_at=tuple(r.plant_point for r in per if not r.stable),
            smallest_disk_margin_at=min(stable, key=lambda r: r.min_disk_margin).plant_point if stable else None,
            plants=tuple(per))
    return FixedDesign(design_point=design_point, controllers=controllers)


def worst_transfer(grid: dict, names: list) -> dict:
    """Per controller the off-diagonal cell (a design used at another point) with the least margin.

    An unstable loop is the worst (the one with the largest real closed-loop pole among several);
    else the smallest loop-at-a-time disk margin. ``{controller: WorstTransfer}`` (empty for one point).
    """
    out = {}
    for c, g in grid.items():
        cells = [(i, j, g.entry(i, j)) for i in range(len(names)) for j in range(len(names)) if i != j]
        if not cells:
            continue

        def badness(cell):
            e = cell[2]
            if not e.closed_loop_stable:
                return (0, -e.closed_loop_max_real_pole)
            return (1, e.min_loop_margins.disk_margin)

        i, j, e = min(cells, key=badness)
        m = e.min_loop_margins
        out[c] = WorstTransfer(design_point=names[i], plant_point=names[j], stable=e.closed_loop_stable,
                               max_real_pole=e.closed_loop_max_real_pole,
                               min_disk_margin=None if m is None else m.disk_margin,
                               min_phase_margin_deg=None if m is None else m.phase_margin_deg)
    return out


def mu_cell(entry: GridEntry, key: str = "robust_performance") -> tuple[float, float]:
    """(mu upper bound, mu lower bound) of a grid entry's ``robust_performance`` or ``robust_stability``
    (NaN for an unstable loop)."""
    m = getattr(entry, key)
    return (math.nan, math.nan) if m is None else (fval(m.mu_upper_bound_peak), fval(m.mu_lower_bound_peak))


#: what the numbers of schedule.yaml are
DEFINITIONS = {
    "grid": "grid.<controller>.entries[i][j]: the controller designed at point i (design_points[i]) in the loop "
            "with the plant linearised at point j (plant_points[j]), u = K_i(s) (r - y), y = G_j(s) u, about "
            "plant j's trim; the diagonal is each point's own analysis (analyze.yaml of its folder)",
    "closed_loop_max_real_pole": "largest real part of the closed-loop poles [1/s] (< 0: stable)",
    "nominal_performance": "sup sigma_max(W_perf S_o) with plant j's analysis weights (< 1: S_o inside its bound)",
    "robust_stability": "sup sigma_max(W_unc K S_o): mu of the full additive uncertainty block, exact, so its upper "
                        "and lower bound are the same number (< 1: robustly stable)",
    "robust_performance": "robust-performance mu of F_l(P_j, K_i) for the [uncertainty, performance] blocks with plant "
                          "j's analysis weights: mu_upper_bound_peak and mu_lower_bound_peak over the analysis grid "
                          "(< 1 for the upper bound: robust performance achieved)",
    "loop_margins": "loop-at-a-time margins at each output (the other loops closed): classical gain margin [dB], "
                    "phase margin [deg] at its crossover [rad/s], balanced disk margin alpha; min_loop_margins: the "
                    "smallest over the outputs",
    "multivariable_disk_margin": "simultaneous balanced disk margin at all outputs: alpha guaranteed from the mu "
                                 "upper bound, alpha destabilising from the mu lower bound",
    "unstable": "an unstable loop (closed_loop_stable false) has no margins and no mu: null",
    "weights": "per plant point, the option of the mu weights its analysis uses (the design's recorded weights)",
    "timing_s": "wall-clock seconds of the points (their pipelines) and of the grid, the grid's CPU seconds "
                "(this process), the whole stage",
    "worst_transfer": "per controller the design used at another point with the least margin: an unstable loop "
                      "first, else the smallest loop-at-a-time disk margin",
    "study_point": "the point at the study's own operating point (its artifacts are copies of the study's)",
    "fixed_design": "the study point's designs (a single-point design) at every plant point beside each point's "
                    "own design: smallest loop-at-a-time disk margin, guaranteed multivariable disk margin, "
                    "robust-performance mu bounds (NaN: unstable loop)",
}
