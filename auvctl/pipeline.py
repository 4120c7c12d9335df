"""The pipeline: stages, their order, and why each one runs or is skipped.

Each stage is a pure function ``run(study, out_dir, command, progress) -> manifest``
bound to the spec sections it reads and the stages whose artifacts it reads.
Order comes from :class:`graphlib.TopologicalSorter` (no framework).

Up-to-date check (as DVC separates the stage definition from its lock entry):
a stage's *inputs record* is the hash of each spec section it reads, of the
vehicle spec (when it uses the vehicle), the auvctl version, and the sha256 of
each parent manifest. The record is stored in the artifact's provenance
(``provenance.pipeline``). A stage is skipped when its artifact exists, verifies
(data files and parents intact) and has the same record; otherwise the log says
which input changed. Editing only a scenario changes only ``simulate``'s record:
the mu synthesis is not rerun.

Interrupted runs leave no half-written artifact (atomic writes, data before
manifest); the next run resumes at the first stage whose artifact is missing.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from graphlib import TopologicalSorter
from pathlib import Path

from . import __version__
from .artifacts import PIPELINE_RECORD, file_sha256, load_manifest, read_artifact
from .errors import ArtifactError
from .spec import Study, canonical_hash
from .stages import analyze, compare, design_mu, design_smc, linearize, report, simulate

__all__ = ["Stage", "STAGES", "stage_order", "inputs_record", "why_stale", "run_pipeline", "StageOutcome"]


@dataclass(frozen=True)
class Stage:
    """A pipeline stage: its name, function module, spec sections, vehicle use and parents."""

    name: str
    module: object
    sections: tuple
    uses_vehicle: bool
    parents: tuple
    optional_parents: tuple = ()

    @property
    def manifest(self) -> str:
        return self.module.MANIFEST


STAGES = (
    Stage("linearize", linearize, ("operating_point", "linearize"), True, ()),
    Stage("design smc", design_smc, ("design_smc",), False, ("linearize",)),
    Stage("design mu", design_mu, ("design_mu",), False, ("linearize",)),
    Stage("analyze", analyze, ("design_mu",), False, ("linearize",), ("design smc", "design mu")),
    Stage("simulate", simulate, ("simulate",), True, ("linearize",), ("design smc", "design mu")),
    Stage("compare", compare, (), False, ("design smc", "design mu"), ("analyze", "simulate")),
    Stage("report", report, ("name", "description"), True, (),
          ("linearize", "design smc", "design mu", "analyze", "simulate", "compare")),
)
_BY_NAME = {s.name: s for s in STAGES}


def stage_order(stages=STAGES) -> list[Stage]:
    ts = TopologicalSorter({s.name: set(s.parents) | set(s.optional_parents) for s in stages})
    order = list(ts.static_order())
    return [_BY_NAME[n] for n in order]


def _parents_present(stage: Stage, out_dir: Path) -> dict:
    out = {}
    for name in stage.parents + stage.optional_parents:
        path = out_dir / _BY_NAME[name].manifest
        if path.exists():
            out[name] = file_sha256(path)
    return out


def inputs_record(stage: Stage, study: Study, out_dir: Path) -> dict:
    """What the stage's result depends on, each part hashed separately."""
    rec = {"stage": stage.name, "auvctl": __version__,
           "spec_sections": {s: canonical_hash(study.spec.get(s)) for s in stage.sections},
           "parents": _parents_present(stage, out_dir)}
    if stage.uses_vehicle:
        rec["vehicle"] = canonical_hash(study.vehicle)
    return rec


def why_stale(stage: Stage, study: Study, out_dir: Path) -> str | None:
    """None if the stage is up to date, else the reason it must run."""
    path = out_dir / stage.manifest
    if not path.exists():
        return "no artifact yet"
    try:
        manifest = load_manifest(path)
    except ArtifactError as exc:
        return f"artifact not usable ({exc})"
    old = manifest["provenance"].get("pipeline")
    new = inputs_record(stage, study, out_dir)
    if not old:
        return "artifact made outside the pipeline (no inputs record)"
    if old.get("auvctl") != new["auvctl"]:
        return f"auvctl version changed ({old.get('auvctl')} -> {new['auvctl']})"
    for sec, h in new["spec_sections"].items():
        if old.get("spec_sections", {}).get(sec) != h:
            return f"spec section '{sec}' changed"
    if old.get("vehicle") != new.get("vehicle"):
        return "vehicle spec changed"
    oldp, newp = old.get("parents", {}), new["parents"]
    for name in sorted(set(oldp) | set(newp)):
        if oldp.get(name) != newp.get(name):
            what = "appeared" if name not in oldp else ("disappeared" if name not in newp else "changed")
            return f"parent artifact '{name}' {what}"
    try:  # inputs unchanged: the artifact must still verify (data files, parents)
        read_artifact(path)
    except ArtifactError as exc:
        return f"artifact not usable ({exc})"
    return None


@dataclass(frozen=True)
class StageOutcome:
    name: str
    ran: bool
    reason: str
    seconds: float
    manifest: Path


def run_pipeline(study: Study, out_dir: Path, *, force=False, only=None, command="auvctl run",
                 log=None, progress=None) -> list[StageOutcome]:
    """Run the stages in dependency order, skipping those that are up to date."""
    say = log or (lambda msg: None)
    out_dir = Path(out_dir)
    order = [s for s in stage_order() if only is None or s.name in only]
    outcomes = []
    for k, stage in enumerate(order, 1):
        reason = "forced (--force)" if force else why_stale(stage, study, out_dir)
        head = f"[{k}/{len(order)}] {stage.name}"
        if reason is None:
            say(f"{head}: up to date, skipped (inputs unchanged)")
            outcomes.append(StageOutcome(stage.name, False, "up to date", 0.0, out_dir / stage.manifest))
            continue
        say(f"{head}: running ({reason})")
        token = PIPELINE_RECORD.set(inputs_record(stage, study, out_dir))
        t0 = time.perf_counter()
        try:
            path = stage.module.run(study, out_dir, command, progress)
        finally:
            PIPELINE_RECORD.reset(token)
        dt = time.perf_counter() - t0
        say(f"{head}: done in {dt:.1f} s")
        outcomes.append(StageOutcome(stage.name, True, reason, dt, path))
    return outcomes
