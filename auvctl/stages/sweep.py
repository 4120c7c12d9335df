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

Points run through the campaign's executor (:func:`auvctl.campaign.executor.run_tasks`):
``-j N`` local worker processes (a :class:`concurrent.futures.ProcessPoolExecutor` whose
workers exit when this process dies, :func:`auvctl.campaign.worker.worker_init`), or a
Dask cluster (``scheduler``: a ``distributed.Client``; its workers must see the run folder
at the same absolute path: this machine, or a shared file system). Results do not depend
on where or in which order the points ran (each point is computed alone, from its spec;
:func:`auvctl.sweep.results.run_independent` names the fields that record how it ran).
The sampled points are judged (:func:`auvctl.sweep.results.judge`: the Pareto front, the
best point, the Spearman sensitivity and the tuning effort per controller, the study's own
design judged by the same rule). With ``sweep.search``, a seeded differential evolution
per controller follows (:mod:`auvctl.sweep.search`); its points are ordinary points
(``origin: search``; a point the sample already has is not run again). With
``sweep.conclusions_at_best`` (default), the study is run once more in
``sweep/tuned-<id>/`` with each controller's tuned design (the feasible point, sampled or
searched, with the smallest scalar objective), seeded from the study and the tuned points'
folders, with the study's own simulate section, and its comparison verdicts are set beside
the study's (``conclusions_at_best``); with two tuned controllers, also once per controller
with only its design tuned (``sweep/tuned-<controller>-<id>/``), so that each changed
verdict can be traced to the method whose tuning moved it. ``sweep.yaml`` + ``sweep.npz`` hold all of it;
provenance parents are the study's artifacts the points seed from (each point's and the
tuned run's compare.yaml sha256 is listed, and checked by :func:`points_changed`).
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

import numpy as np
import yaml

from .. import __version__, contract
from ..artifacts import canonical_hash, file_sha256, make_provenance, to_plain, write_artifact
from ..atomic import atomic_write_bytes, run_folder_lock
from ..comparison import Comparison
from ..errors import (AuvctlError, ArtifactError, OutputError, RunFolderBusyError, SpecError)
from ..result_records import SweepRecord
from ..sweep_records import ControllerJudgement, SearchOutcome, StudyDesign, SweepPoint, SweepStudy, SweepSummary
from ..spec import Study, point_study, sweep_integer_keys
from ..sweep.points import (Point, parameters, point_overrides, study_value, sweep_points, unit_point,
                            value_overrides)
from ..sweep.results import judge, judge_row
from ..sweep.search import PENALTY, Evaluations, evaluation_bound, run_search, scalar_objective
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
              force: bool = False, sources=()) -> dict:
    """Run one point in ``sweep/<pid>/``; a plain dict (picklable) with its status, rows and stages.

    The folder is seeded from the study's folder, then from each ``(Study, folder)`` of
    ``sources`` (the tuned run takes the best points' designs from their folders).
    """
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
            copied = {} if force else dict.fromkeys(seed(study, out_dir, pstudy, pdir, VARIANT_STAGES), "the study")
            for src_study, src_dir in ([] if force else sources):
                where = Path(src_dir).relative_to(out_dir) if Path(src_dir).is_relative_to(out_dir) else src_dir
                copied.update(dict.fromkeys(seed(src_study, src_dir, pstudy, pdir, VARIANT_STAGES), str(where)))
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
    stages = {o.name: (f"copied from {copied[o.name]}" if o.name in copied else "ran" if o.ran else o.reason)
              for o in outcomes}
    return {**base, "status": "ok", "failed_in": None, "error": None, "rows": to_plain(rows), "stages": stages,
            "ran": any(o.ran for o in outcomes), "seconds": time.perf_counter() - t0,
            "compare_sha256": file_sha256(pdir / "compare.yaml")}


def _compare_changed(what: str, path: Path, sha256: str) -> str | None:
    """Why the ``compare.yaml`` at ``path`` (of ``what``: a point, the tuned run, ...) is no longer the one
    sweep.yaml recorded with ``sha256``, or None."""
    from ..artifacts import read_artifact
    if not path.exists():
        return f"{what}: {path} is missing"
    try:
        read_artifact(path)
    except ArtifactError as exc:
        return f"{what}: {exc}"
    if file_sha256(path) != sha256:
        return f"{what}: {path} changed since sweep.yaml was written"
    return None


def points_changed(out_dir) -> str | None:
    """Why the points of ``sweep.yaml`` in ``out_dir`` are no longer what it recorded, or None.

    sweep.yaml's parents are the study's artifacts; each point it lists must still have its
    ``compare.yaml`` with the recorded sha256, verifying with its parents
    (:func:`auvctl.artifacts.read_artifact`), and a failed point its ``failed.yaml``; so must the
    tuned designs' runs.
    """
    from ..artifacts import read_artifact
    out_dir = Path(out_dir)
    s = SweepSummary.from_dict(read_artifact(out_dir / MANIFEST, kind=KIND).summary)
    for p in s.points:
        folder = out_dir / p.folder
        if p.status != "ok":
            if p.failed_in == "pipeline" and not (folder / FAILED).exists():
                return f"point {p.id}: {FAILED} is missing"
            continue
        why = _compare_changed(f"point {p.id}", folder / "compare.yaml", p.compare_sha256)
        if why:
            return why
    tuned = s.conclusions_at_best or {}
    if tuned.get("status") != "ok":
        return None
    runs = [("the tuned designs' run", tuned)] + [(f"the run with only {c} tuned", a)
                                                 for c, a in (tuned.get("tuned_alone") or {}).items()
                                                 if a.get("status") == "ok"]
    for what, r in runs:
        why = _compare_changed(what, out_dir / r["folder"] / "compare.yaml", r["compare_sha256"])
        if why:
            return why
    return None


class _Progress:
    """``sweep: 5/12 points (42 %), 3 up to date, 0.21 points/s, ETA 33 s`` (the rate of the points computed).

    The ETA counts each kind of point (``kind_of(id)``: its controller) at the mean time of the points of that
    kind computed so far, divided by the parallelism observed (the computed points' seconds over the wall
    time): a sweep whose SMC points take 1 s and mu points 20 s is not promised the SMC rate for its mu points.
    A kind with points left and none computed yet is counted at the slowest kind's mean, and the ETA then says
    ``at least``.
    """

    def __init__(self, total, say, label="sweep", kinds=None):
        self.total, self.say, self.label, self.done, self.computed, self.skipped = total, say, label, 0, 0, 0
        self.left = dict(kinds or {})  # {kind: points of that kind not finished}
        self.busy = {}  # {kind: (computed points, their seconds)}
        self.t0 = time.perf_counter()

    @staticmethod
    def kind_of(pid: str) -> str:
        return pid.split("-", 1)[0]

    def _eta(self, dt) -> str:
        n = sum(k for k, _ in self.busy.values())
        work = sum(s for _, s in self.busy.values())
        if not n or dt <= 0 or work <= 0:
            return "ETA n/a"
        parallel = max(work / dt, 1.0)
        mean = {k: s / c for k, (c, s) in self.busy.items()}
        left = self.left or {"": self.total - self.done}
        unseen = [k for k, m in left.items() if m > 0 and k not in mean and k != ""]
        slowest = max(mean.values())
        seconds = sum(m * mean.get(k, slowest if k else work / n) for k, m in left.items()) / parallel
        return ("ETA at least " if unseen else "ETA ") + f"{seconds:.0f} s" + (
            f" ({', '.join(unseen)}: none timed yet)" if unseen else "")

    def update(self, res):
        self.done += 1
        self.computed += bool(res["ran"])
        self.skipped += not res["ran"]
        kind = self.kind_of(res["id"])
        if kind in self.left:
            self.left[kind] -= 1
        if res["ran"]:
            c, s = self.busy.get(kind, (0, 0.0))
            self.busy[kind] = (c + 1, s + float(res["seconds"]))
        dt = time.perf_counter() - self.t0
        rate = self.computed / dt if dt > 0 and self.computed else math.nan
        what = f"{res['id']} {res['status']}" + (f" ({res['error'][:120]})" if res["status"] != "ok" else "")
        speed = f"{rate:.2g} points/s" if math.isfinite(rate) else "none computed yet"
        self.say(f"{self.label}: {self.done}/{self.total} points ({100 * self.done / self.total:.0f} %), "
                 f"{self.skipped} up to date, {speed}, {self._eta(dt)}; {what}")


def _point_task(shared, item) -> dict:
    """One point on a worker (local process or Dask): ``shared`` = (study, run folder, command, force)."""
    study, out_dir, command, force = shared
    pid, overrides = item
    return run_point(study, out_dir, pid, overrides, command, force)


def _run_all(study, out_dir, tasks, workers, scheduler, command, force, bar) -> dict:
    """Run the points ``tasks`` ([(id, overrides)]) through :func:`auvctl.campaign.executor.run_tasks`."""
    from ..campaign.executor import run_tasks
    results = {}
    shared = (study, Path(out_dir).resolve(), command, force)
    for i, res in run_tasks(_point_task, shared, tasks, workers=workers, scheduler=scheduler):
        results[tasks[i][0]] = res
        bar.update(res)
    return results


def _table_row(point: Point, res: dict, sweep: dict, origin: str) -> dict:
    """A point's entry of sweep.yaml: its values, run status and the judged numbers (one rule)."""
    row = next((r for r in res.get("rows") or [] if r["controller"] == point.controller), None)
    error = res["error"] if res["status"] != "ok" else (None if row is not None else "no row for the controller")
    judged = judge_row(row if res["status"] == "ok" else None, sweep, error)
    return {"id": point.id, "controller": point.controller, "values": point.values, "origin": origin,
            "status": res["status"], "failed_in": res["failed_in"], "error": res["error"], "folder": res["folder"],
            **judged, "stages": res["stages"], "compare_sha256": res.get("compare_sha256"),
            "seconds": res["seconds"], "ran": bool(res["ran"])}


def _search(study, out_dir, sweep, known: dict, workers, scheduler, command, force, say) -> tuple[dict, list]:
    """Differential evolution per controller (:mod:`auvctl.sweep.search`); (summary by controller, new rows).

    ``known``: the rows already judged, by id (the sampled points): a searched point with the
    same values is that point, not run again.
    """
    search = sweep["search"]
    params = parameters(sweep, sweep_integer_keys(study.spec))
    sampled = set(known)
    out, new_rows = {}, []
    for c in search.get("controllers") or sweep["controllers"]:
        mine = [p for p in params if p.controller == c]
        if not mine:
            continue
        seen: dict = {}
        generation = [0]

        def key_of(u, mine=mine, c=c, seen=seen):
            pt = unit_point(mine, c, u)
            seen.setdefault(pt.id, pt)
            return pt.id

        def evaluate(items, seen=seen, c=c, generation=generation):
            generation[0] += 1
            todo = [(pid, point_overrides(study.spec, seen[pid], sweep["range_search"]))
                    for pid, _ in items if pid not in known]
            bar = _Progress(len(todo), say, f"search {c}, generation {generation[0] - 1}") if todo else None
            results = _run_all(study, out_dir, todo, workers, scheduler, command, force, bar) if todo else {}
            for pid, _ in items:
                if pid not in known:
                    known[pid] = _table_row(seen[pid], results[pid], sweep, "search")
                    new_rows.append(known[pid])
            return {pid: scalar_objective(known[pid], sweep, known[pid]["status"] != "ok") for pid, _ in items}

        bound = evaluation_bound(search, len(mine))
        say(f"search {c}: differential evolution over {len(mine)} parameters, at most {bound} evaluations "
            f"(maxiter {search['maxiter']}, popsize {search['popsize']}, seed {search['seed']})")
        res = run_search(Evaluations(key_of, evaluate), len(mine), search)
        best = known[res.best]
        out[c] = {"method": search["method"], "best": res.best if best["feasible"] else None,
                  "best_scalar": res.fun, "best_found_at_evaluation": res.best_at, "generations": res.nit,
                  "objective_calls": res.nfev, "evaluated": list(res.evaluated),
                  "distinct_points": len(res.evaluated), "new_points": sum(k not in sampled for k in res.evaluated),
                  "message": res.message,
                  "feasible": sum(bool(known[k]["feasible"]) for k in res.evaluated),
                  "failed": sum(known[k]["status"] != "ok" for k in res.evaluated),
                  "parameters": [p.key for p in mine]}
        say(f"search {c}: {res.message.rstrip('.')}; {len(res.evaluated)} distinct points, best {res.best} "
            f"(scalar {res.fun:.4g}" + ("" if best["feasible"] else ", infeasible") + ")")
    return out, new_rows


def _choose_tuned(table: list[dict], sweep: dict) -> dict:
    """Per controller the feasible point (sampled or searched) with the smallest scalar objective, or None."""
    first = sweep["objectives"][0]
    sign = -1.0 if first["goal"] == "max" else 1.0  # the search's scalar of a feasible point
    chosen = {}
    for c in sweep["controllers"]:
        cands = [p for p in table if p["controller"] == c and p["feasible"]]
        chosen[c] = min(cands, key=lambda p: sign * p["objectives"][first["metric"]]) if cands else None  # first of equals
    return chosen


def _row_numbers(row: dict | None) -> dict | None:
    if row is None:
        return None
    return {"cases": row.get("cases") or {}, "range": row.get("range"), "mu_upper_bound": row.get("mu_upper_bound"),
            "mu_lower_bound": row.get("mu_lower_bound"), "fin_bias": row.get("fin_bias")}


def _conclusions(folder: Path) -> list[dict]:
    from ..artifacts import read_artifact
    art = read_artifact(Path(folder) / contract.COMPARE.manifest)
    return [{"key": c.key, "claim": c.claim, "verdict": c.verdict, "headline": c.headline}
            for c in Comparison.from_dict(art.summary, str(art.path)).conclusions]


def _source(study, out_dir, sweep, p) -> list:
    """[(the point's Study, its folder)] of a chosen point ``p`` (a row of the table), to seed a run from."""
    pt = Point(p["id"], p["controller"], p["values"])
    try:
        return [(point_study(study, point_overrides(study.spec, pt, sweep["range_search"])),
                 point_folder(out_dir, p["id"]))]
    except SpecError:  # pragma: no cover - a feasible point's spec was accepted when it ran
        return []


def _study_with(study, out_dir, sweep, chosen: dict, prefix: str, command, force) -> tuple[dict, list | None]:
    """Run the study with the designs of the points ``chosen`` ({controller: row}) in ``sweep/<prefix><hash>/``;
    (run_point's result, its conclusions or None when it did not complete)."""
    values = {k: v for c in sweep["controllers"] if chosen.get(c) for k, v in chosen[c]["values"].items()}
    tid = prefix + canonical_hash({"values": values})[:10]
    sources = [s for p in chosen.values() if p is not None for s in _source(study, out_dir, sweep, p)]
    res = run_point(study, out_dir, tid, value_overrides(study.spec, values), command, force, sources=sources)
    return res, (_conclusions(point_folder(out_dir, tid)) if res["status"] == "ok" else None)


def _tuned(study, out_dir, sweep, table, study_rows, command, force, say) -> dict:
    """The study run again with each controller's best design, and its verdicts beside the study's.

    With two or more tuned controllers, the study is also run with one tuned design at a time (the others
    hand-tuned), in ``sweep/tuned-<controller>-<id>/``: its verdicts (``verdicts[].tuned_alone``) tell which
    method's tuning moves a verdict.
    """
    chosen = _choose_tuned(table, sweep)
    designs = {c: ({"from": p["id"], "origin": p["origin"], "values": p["values"], "objectives": p["objectives"]}
                   if p else {"from": None, "origin": "the study's design (no feasible point)"})
               for c, p in chosen.items()}
    if not any(chosen.values()):
        return {"status": "not run", "reason": "no controller has a feasible point", "designs": designs}
    names = ", ".join(f"{c}: {p['id']}" for c, p in chosen.items() if p)
    say(f"sweep: the study with the tuned designs ({names})")
    res, after = _study_with(study, out_dir, sweep, chosen, "tuned-", command, force)
    out = {"id": res["id"], "folder": res["folder"], "status": res["status"], "error": res["error"],
           "designs": designs, "stages": res["stages"], "seconds": res["seconds"]}
    if res["status"] != "ok":
        return out
    say(f"sweep: the tuned designs' run in {res['folder']}/ done in {res['seconds']:.1f} s")
    rows = {r["controller"]: r for r in res["rows"]}
    hand = {r["controller"]: r for r in study_rows}
    out["numbers"] = {c: {"hand_tuned": _row_numbers(to_plain(hand.get(c))), "tuned": _row_numbers(rows.get(c))}
                      for c in sweep["controllers"]}
    alone, alone_verdicts = {}, {}
    tuned_controllers = [c for c in sweep["controllers"] if chosen[c]]
    if len(tuned_controllers) >= 2:
        for c in tuned_controllers:
            say(f"sweep: the study with only {c} tuned ({chosen[c]['id']}), the others hand-tuned")
            r, concl = _study_with(study, out_dir, sweep, {c: chosen[c]}, f"tuned-{c}-", command, force)
            alone[c] = {"id": r["id"], "folder": r["folder"], "status": r["status"], "error": r["error"],
                        "seconds": r["seconds"], "compare_sha256": r.get("compare_sha256")}
            alone_verdicts[c] = {v["key"]: v["verdict"] for v in concl or ()}
    before = {c["key"]: c for c in _conclusions(out_dir)}
    out["verdicts"] = [{"key": a["key"], "claim": a["claim"],
                        "hand_tuned": before[a["key"]]["verdict"] if a["key"] in before else None,
                        "tuned": a["verdict"],
                        "changed": a["key"] in before and before[a["key"]]["verdict"] != a["verdict"],
                        "headline_hand_tuned": before.get(a["key"], {}).get("headline"), "headline_tuned": a["headline"],
                        **({"tuned_alone": {c: v.get(a["key"]) for c, v in alone_verdicts.items()}}
                           if alone_verdicts else {})}
                       for a in after]
    out["changed"] = [v["key"] for v in out["verdicts"] if v["changed"]]
    if alone:
        out["tuned_alone"] = alone
    out["compare_sha256"] = res["compare_sha256"]
    return out


def run(study: Study, out_dir: Path, command: str = "auvctl sweep", progress=None, workers=None,
        scheduler=None) -> Path:
    """Run every point of ``study``'s sweep (``workers`` local processes, or the Dask cluster
    ``scheduler``), the search, the tuned designs' run; judge them, write sweep.yaml; its path."""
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
    where = ("a Dask cluster" if scheduler is not None else
             f"{min(workers or os.cpu_count() or 1, max(len(tasks), 1))} local worker(s)")
    say(f"sweep: {len(points)} points ({counts}) on {where}")
    t0 = time.perf_counter()
    kinds = {c: sum(p.controller == c for p in points) for c in sweep["controllers"]}
    results = _run_all(study, out_dir, tasks, workers, scheduler, command, force, _Progress(len(tasks), say,
                                                                                           kinds=kinds))
    table = [_table_row(p, results[p.id], sweep, "sample") for p in points]
    controllers = judge(table, sweep)  # the sampled points only: the tuning effort is measured on the sample
    search, searched = {}, []
    if sweep.get("search"):
        search, searched = _search(study, out_dir, sweep, {r["id"]: r for r in table}, workers, scheduler, command,
                                   force, say)
    table += searched
    tuned = (_tuned(study, out_dir, sweep, table, study_rows, command, force, say) if sweep["conclusions_at_best"]
             else {"status": "not run", "reason": "sweep.conclusions_at_best is false"})
    wall = time.perf_counter() - t0
    study_points = {}
    for c in sweep["controllers"]:
        row = next((r for r in study_rows if r["controller"] == c), None)
        study_points[c] = {"values": {k: study_value(study.spec, k) for k in controllers[c]["parameters"]},
                           **judge_row(row, sweep, None if row else f"no {c} row in the study's folder")}
    effort = {c: {"sampled": r["points"], "feasible": r["feasible"], "feasible_fraction": r["feasible_fraction"],
                  "constraint_met_fraction": r["constraint_met_fraction"],
                  **({"search_points": search[c]["distinct_points"], "search_new_points": search[c]["new_points"],
                      "search_feasible": search[c]["feasible"],
                      "search_best_found_at_evaluation": search[c]["best_found_at_evaluation"]} if c in search else {})}
              for c, r in controllers.items()}
    where_s = MANIFEST
    summary = SweepSummary(
        study=SweepStudy(name=study.spec["name"], folder=".",
                         designs={c: StudyDesign.from_dict(d, f"{where_s}.study.designs.{c}")
                                  for c, d in study_points.items()}),
        method=sweep["method"], seed=sweep["seed"] if sweep["method"] == "latin_hypercube" else None,
        objectives=sweep["objectives"], constraints=sweep["constraints"],
        controllers={c: ControllerJudgement.from_dict(r, f"{where_s}.controllers.{c}") for c, r in controllers.items()},
        search={c: SearchOutcome.from_dict(r, f"{where_s}.search.{c}") for c, r in search.items()},
        tuning_effort=effort, conclusions_at_best=tuned,
        points=tuple(SweepPoint.from_dict(r, f"{where_s}.points[{k}]") for k, r in enumerate(table)),
        wall_time_s=wall, points_computed=sum(r["ran"] for r in table),
        workers=workers, executed_on=where, definitions=_DEFINITIONS).to_dict()
    names = [o["metric"] for o in sweep["objectives"]]
    keys = [p["key"] for p in sweep["parameters"]]
    record = SweepRecord(
        parameter_values=np.array([[pt["values"].get(k, math.nan) for k in keys] for pt in table], float),
        objective_values=np.array([[pt["objectives"][n] for n in names] for pt in table], float),
        feasible=np.array([pt["feasible"] for pt in table], bool),
        failed=np.array([pt["status"] != "ok" for pt in table], bool),
        on_pareto_front=np.array([pt["id"] in controllers[pt["controller"]]["pareto"] for pt in table], bool),
        from_search=np.array([pt["origin"] == "search" for pt in table], bool),
        controller_index=np.array([sweep["controllers"].index(pt["controller"]) for pt in table], int))
    # parents: the study's artifacts the points seed from and its numbers are read from (linearize .. compare)
    parents = {a.path.resolve(): None for a in used.values()}
    for name in VARIANT_STAGES:
        st = stage(name)
        if st.active(study) and (out_dir / st.manifest).exists():
            parents[(out_dir / st.manifest).resolve()] = None
    prov = make_provenance(KIND, command, study, {"sweep": sweep, "parameter_keys": keys, "objective_names": names},
                           parents=list(parents))
    path = write_artifact(out_dir / MANIFEST, prov, to_plain(summary), record.to_npz())
    say(f"wrote {path}")
    return path


_DEFINITIONS = {
    "feasible": "the point's design and runs succeeded, every case its metrics read completed, every objective is "
                "finite and every constraint holds (auvctl.sweep.results)",
    "pareto": "the feasible sampled points of the controller that no other feasible sampled point dominates (every "
              "objective at least as good, one better), ordered by the objectives",
    "best": "the feasible sampled point with the best first objective",
    "sensitivity_spearman": "Spearman rank correlation of each objective with each parameter over the controller's "
                            "sampled points that did not fail (NaN: fewer than 3 or a constant column)",
    "study": "the study's own design (its run folder), judged by the same rule",
    "metrics": "as the chapter 'Variants beside the study' (auvctl.stages.variant_numbers): case_<role>.iae_sum "
               "[rad s], overshoot_max_pct [%], angle/rate_limit_fraction [-]; mu bounds of the analysis",
    "search": "scipy.optimize.differential_evolution over the unit cube of the controller's parameters (mapped as "
              "the Latin hypercube maps), seeded, deferred updating, no polish; it minimises the scalar objective: "
              f"a feasible point's first objective (negated for goal max), an infeasible one {PENALTY:g} + the "
              "capped relative excess of each violated constraint + 1 per other reason, a failed design "
              f"{2 * PENALTY:g} (auvctl.sweep.search)",
    "tuned": "per controller the feasible point, sampled or searched, with the smallest scalar objective (the best "
             "rule with the searched points included); the study is run again with every controller's tuned design "
             "(its own simulate section, range search included) and its comparison (auvctl.comparison: the same "
             "rule for every row) is set beside the study's; with two or more tuned controllers the study is also run with one "
             "tuned design at a time, the others hand-tuned (tuned_alone: which method's tuning moves a verdict)",
    "tuning_effort": "the fraction of a controller's sampled points that are feasible, and per constraint the "
                     "fraction meeting it: how much of the sampled design space meets the requirements",
}
