"""Stage ``sweep`` (``auvctl sweep``): design points run through the pipeline, judged, Pareto fronts.

Each point of the spec's ``sweep`` section (:func:`auvctl.sweep.points.sweep_points`) is a
generated study variant: its overrides (the point's values of its controller's design
keys, ``simulate.controllers`` cut to that controller, ``simulate.range_search`` off
unless ``sweep.range_search``) are deep-merged into the study spec and validated
(:func:`auvctl.spec.point_study`), then the point runs exactly as a variant of the
``variants`` stage does (:mod:`auvctl.stages.variants`): its folder ``sweep/<id>/`` is
seeded with the study's artifacts it would make identically (:func:`~auvctl.stages.derived.seed`:
``linearize``, the designs it does not change), :func:`auvctl.pipeline.run_pipeline` runs
linearize .. compare there (an up-to-date artifact is skipped, so an interrupted sweep
resumes with the points it had not finished), and its numbers are read by
:func:`auvctl.stages.variant_numbers.folder_rows`.

A point whose merged spec is refused, or whose design or runs raise (SynthesisError,
DesignError, SimulationError, TrimError, a LinAlgError), is recorded as failed with its
error (in sweep.yaml and in ``sweep/<id>/failed.yaml``, which a rerun with the same point
spec reuses instead of computing the failure again).

Points run in worker processes (``-j N``; a :class:`concurrent.futures.ProcessPoolExecutor`
whose workers exit when this process dies, :func:`auvctl.campaign.worker.worker_init`);
results do not depend on N (each point is computed alone, from its spec). The points
are judged (:func:`auvctl.sweep.results.judge`) and ``sweep.yaml`` + ``sweep.npz`` written:
every point's values, objectives, constraint status and stages, per controller the
Pareto front, the best point and the Spearman sensitivity, the study's own design judged
by the same rule; provenance parents are the study's artifacts the points seed from
(each point's compare.yaml sha256 is listed with the point).
"""

from __future__ import annotations

import math
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np
import yaml

from .. import __version__, contract
from ..artifacts import canonical_hash, file_sha256, make_provenance, to_plain, write_artifact
from ..atomic import atomic_write_bytes, run_folder_lock
from ..errors import (AuvctlError, ArtifactError, OutputError, RunFolderBusyError, SpecError)
from ..spec import Study, point_study, sweep_integer_keys
from ..sweep.points import point_overrides, study_value, sweep_points
from ..sweep.results import judge, judge_row
from .variant_numbers import folder_rows
from .derived import seed
from .variants import VARIANT_STAGES

__all__ = ["KIND", "MANIFEST", "FOLDER", "FAILED", "run", "run_point", "point_folder", "points_changed"]

KIND = contract.SWEEP.kind
MANIFEST = contract.SWEEP.manifest
#: the points' run folders are <run folder>/sweep/<point id>/
FOLDER = contract.SWEEP_FOLDER
#: a failed point's record in its folder
FAILED = "failed.yaml"


def point_folder(out_dir, pid: str) -> Path:
    return Path(out_dir) / FOLDER / pid


def _error_text(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"


def run_point(study: Study, out_dir, pid: str, overrides: dict, command: str = "auvctl sweep",
              force: bool = False) -> dict:
    """Run one point in ``sweep/<pid>/``; a plain dict (picklable) with its status, rows and stages."""
    from ..pipeline import run_pipeline
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    pdir = point_folder(out_dir, pid)
    base = {"id": pid, "folder": str(Path(FOLDER) / pid)}
    try:
        pstudy = point_study(study, overrides)
    except SpecError as exc:
        return {**base, "status": "failed", "failed_in": "spec", "error": _error_text(exc), "stages": {},
                "ran": False, "seconds": time.perf_counter() - t0}
    key = canonical_hash({"spec": pstudy.spec, "vehicle": pstudy.vehicle, "auvctl": __version__})
    fail_path = pdir / FAILED
    if not force and fail_path.exists():
        try:
            rec = yaml.safe_load(fail_path.read_text())
        except (OSError, yaml.YAMLError):
            rec = None
        if isinstance(rec, dict) and rec.get("inputs") == key and isinstance(rec.get("error"), str):
            return {**base, "status": "failed", "failed_in": "pipeline", "error": rec["error"], "stages": {},
                    "ran": False, "seconds": time.perf_counter() - t0}
    try:
        with run_folder_lock(pdir):
            copied = [] if force else seed(study, out_dir, pstudy, pdir, VARIANT_STAGES)
            outcomes = run_pipeline(pstudy, pdir, force=force, only=VARIANT_STAGES, command=command)
            rows, used = folder_rows(pdir)
            fail_path.unlink(missing_ok=True)
    except (ArtifactError, OutputError, RunFolderBusyError):
        raise
    except (AuvctlError, ArithmeticError, np.linalg.LinAlgError, ValueError) as exc:
        text = _error_text(exc)
        with run_folder_lock(pdir):
            atomic_write_bytes(fail_path, yaml.safe_dump({"inputs": key, "error": text}, sort_keys=True).encode())
        return {**base, "status": "failed", "failed_in": "pipeline", "error": text, "stages": {}, "ran": True,
                "seconds": time.perf_counter() - t0}
    stages = {o.name: ("copied from the study" if o.name in copied else "ran" if o.ran else o.reason)
              for o in outcomes}
    return {**base, "status": "ok", "failed_in": None, "error": None, "rows": to_plain(rows), "stages": stages,
            "ran": any(o.ran for o in outcomes), "seconds": time.perf_counter() - t0,
            "compare_sha256": file_sha256(pdir / "compare.yaml")}


def points_changed(out_dir) -> str | None:
    """Why the points of ``sweep.yaml`` in ``out_dir`` are no longer what it recorded, or None.

    sweep.yaml's parents are the study's artifacts; each point it lists must still have its
    ``compare.yaml`` with the recorded sha256, verifying with its parents
    (:func:`auvctl.artifacts.read_artifact`), and a failed point its ``failed.yaml``.
    """
    from ..artifacts import read_artifact
    out_dir = Path(out_dir)
    for p in read_artifact(out_dir / MANIFEST, kind=KIND).summary["points"]:
        folder = out_dir / p["folder"]
        if p["status"] != "ok":
            if p["failed_in"] == "pipeline" and not (folder / FAILED).exists():
                return f"point {p['id']}: {FAILED} is missing"
            continue
        path = folder / "compare.yaml"
        if not path.exists():
            return f"point {p['id']}: {path} is missing"
        try:
            read_artifact(path)
        except ArtifactError as exc:
            return f"point {p['id']}: {exc}"
        if file_sha256(path) != p["compare_sha256"]:
            return f"point {p['id']}: {path} changed since sweep.yaml was written"
    return None


class _Progress:
    """``sweep: 5/12 points (42 %), 3 up to date, 0.21 points/s, ETA 33 s`` (the rate of the points computed)."""

    def __init__(self, total, say):
        self.total, self.say, self.done, self.computed, self.skipped = total, say, 0, 0, 0
        self.t0 = time.perf_counter()

    def update(self, res):
        self.done += 1
        self.computed += bool(res["ran"])
        self.skipped += not res["ran"]
        dt = time.perf_counter() - self.t0
        rate = self.computed / dt if dt > 0 and self.computed else math.nan
        left = self.total - self.done
        eta = f"ETA {left / rate:.0f} s" if math.isfinite(rate) and rate > 0 else "ETA n/a"
        what = f"{res['id']} {res['status']}" + (f" ({res['error'][:120]})" if res["status"] != "ok" else "")
        speed = f"{rate:.2g} points/s" if math.isfinite(rate) else "none computed yet"
        self.say(f"sweep: {self.done}/{self.total} points ({100 * self.done / self.total:.0f} %), "
                 f"{self.skipped} up to date, {speed}, {eta}; {what}")


def _run_all(study, out_dir, tasks, workers, command, force, say) -> dict:
    bar = _Progress(len(tasks), say)
    results = {}
    n = min(workers or os.cpu_count() or 1, max(len(tasks), 1))
    if n == 1:
        for pid, ov in tasks:
            res = run_point(study, out_dir, pid, ov, command, force)
            results[pid] = res
            bar.update(res)
        return results
    from ..campaign.worker import worker_init
    with ProcessPoolExecutor(max_workers=n, initializer=worker_init, initargs=(os.getpid(),)) as pool:
        futures = {pool.submit(run_point, study, out_dir, pid, ov, command, force): pid for pid, ov in tasks}
        try:
            for fut in as_completed(futures):
                res = fut.result()
                results[futures[fut]] = res
                bar.update(res)
        except BaseException:  # an error that is not a point's failure: start no further point
            pool.shutdown(wait=False, cancel_futures=True)
            raise
    return results


def run(study: Study, out_dir: Path, command: str = "auvctl sweep", progress=None, workers=None) -> Path:
    """Run every point of ``study``'s sweep (``workers`` processes), judge them, write sweep.yaml; its path."""
    from ..pipeline import FORCE, stage
    say = progress or (lambda msg: None)
    out_dir = Path(out_dir)
    sweep = study.spec.get("sweep")
    if not sweep:
        raise SpecError(study.path, "sweep", "a sweep section (the sweep stage runs it)", "nothing")
    force = FORCE.get()
    points = sweep_points(sweep, sweep_integer_keys(study.spec))
    study_rows, used = folder_rows(out_dir)
    tasks = [(p.id, point_overrides(study.spec, p, sweep["range_search"])) for p in points]
    counts = ", ".join(f"{c}: {sum(p.controller == c for p in points)}" for c in sweep["controllers"])
    say(f"sweep: {len(points)} points ({counts})")
    t0 = time.perf_counter()
    results = _run_all(study, out_dir, tasks, workers, command, force, say)
    wall = time.perf_counter() - t0
    table = []
    for p in points:
        res = results[p.id]
        row = next((r for r in res.get("rows") or [] if r["controller"] == p.controller), None)
        error = res["error"] if res["status"] != "ok" else (None if row is not None else "no row for the controller")
        judged = judge_row(row if res["status"] == "ok" else None, sweep, error)
        table.append({"id": p.id, "controller": p.controller, "values": p.values, "status": res["status"],
                      "failed_in": res["failed_in"], "error": res["error"], "folder": res["folder"], **judged,
                      "stages": res["stages"], "compare_sha256": res.get("compare_sha256"),
                      "seconds": res["seconds"]})
    controllers = judge(table, sweep)
    study_points = {}
    for c in sweep["controllers"]:
        row = next((r for r in study_rows if r["controller"] == c), None)
        study_points[c] = {"values": {k: study_value(study.spec, k) for k in controllers[c]["parameters"]},
                           **judge_row(row, sweep, None if row else f"no {c} row in the study's folder")}
    summary = {"study": {"name": study.spec["name"], "folder": ".", "designs": study_points},
               "method": sweep["method"], "seed": sweep["seed"] if sweep["method"] == "latin_hypercube" else None,
               "objectives": sweep["objectives"], "constraints": sweep["constraints"],
               "controllers": controllers, "points": table,
               "wall_time_s": wall, "points_computed": sum(bool(r["ran"]) for r in results.values()),
               "workers": workers, "definitions": _DEFINITIONS}
    names = [o["metric"] for o in sweep["objectives"]]
    keys = [p["key"] for p in sweep["parameters"]]
    arrays = {"parameter_values": np.array([[pt["values"].get(k, math.nan) for k in keys] for pt in table], float),
              "objective_values": np.array([[pt["objectives"][n] for n in names] for pt in table], float),
              "feasible": np.array([pt["feasible"] for pt in table], bool),
              "failed": np.array([pt["status"] != "ok" for pt in table], bool),
              "on_pareto_front": np.array([pt["id"] in controllers[pt["controller"]]["pareto"] for pt in table], bool),
              "controller_index": np.array([sweep["controllers"].index(pt["controller"]) for pt in table], int)}
    # parents: the study's artifacts the points seed from and its numbers are read from (linearize .. compare)
    parents = {a.path.resolve(): None for a in used.values()}
    for name in VARIANT_STAGES:
        st = stage(name)
        if st.active(study) and (out_dir / st.manifest).exists():
            parents[(out_dir / st.manifest).resolve()] = None
    prov = make_provenance(KIND, command, study, {"sweep": sweep, "parameter_keys": keys, "objective_names": names},
                           parents=list(parents))
    path = write_artifact(out_dir / MANIFEST, prov, to_plain(summary), arrays)
    say(f"wrote {path}")
    return path


_DEFINITIONS = {
    "feasible": "the point's design and runs succeeded, every case its metrics read completed, every objective is "
                "finite and every constraint holds (auvctl.sweep.results)",
    "pareto": "the feasible points of the controller that no other feasible point dominates (every objective at "
              "least as good, one better), ordered by the objectives",
    "best": "the feasible point with the best first objective",
    "sensitivity_spearman": "Spearman rank correlation of each objective with each parameter over the controller's "
                            "points that did not fail (NaN: fewer than 3 or a constant column)",
    "study": "the study's own design (its run folder), judged by the same rule",
    "metrics": "as the chapter 'Variants beside the study' (auvctl.stages.variant_numbers): case_<role>.iae_sum "
               "[rad s], overshoot_max_pct [%], angle/rate_limit_fraction [-]; mu bounds of the analysis",
}
