"""The pipeline: stages, their order, why each one runs or is skipped, and the rule
"made from this spec" that every stage command applies to the artifacts it reads.

Each stage is a pure function ``run(study, out_dir, command, progress) -> manifest``
bound to the spec sections it reads and the stages whose artifacts it reads.
Order comes from :class:`graphlib.TopologicalSorter` (no framework). ``campaign``
is a stage too (its record and checks are the same) but ``auvctl run`` does not
run it: it is a separate, longer command. ``design lqr`` (the classical baseline) is
optional: it runs only when the spec has its ``design_lqr`` section, and an artifact
of it left in the folder by an earlier spec is then neither read nor checked; so is
``variants`` (the spec's ``variants`` section), which runs linearize .. compare
again for each study variant in ``variants/<name>/`` through :func:`run_pipeline`
(:mod:`auvctl.stages.variants`), and ``schedule`` (the spec's ``schedule`` section), which
runs linearize .. analyze at each operating point of a gain schedule in ``schedule/<point>/``
(:mod:`auvctl.stages.schedule`).

Inputs record (as DVC separates the stage definition from its lock entry): a
stage's :func:`inputs_record` is the hash of each spec section it reads, of the
vehicle spec (when it uses the vehicle), the auvctl version, the sha256 of each
parent manifest present, and the options that change its result (``simulate
-c``). Every stage run through this module, by ``auvctl run`` or by a single-stage
command (:func:`run_stage`), stores it in its artifact (``provenance.pipeline``),
with the values of those spec sections and of the vehicle beside their hashes
(``spec_values``, ``vehicle_values``), so that a reason names the changed key
with its old and new value (:mod:`auvctl.keydiff`); only the hashes decide.

ONE rule, :func:`why_stale`: an artifact is up to date with a spec when it exists,
its manifest verifies (self-hash), its stored record equals the record computed
now, and it verifies completely (data files, parents, recursively). ``auvctl run``
skips a stage whose artifact is up to date and otherwise says why it runs (an
edited artifact is made again; the log names the file). A stage run alone
(:func:`run_stage`, and every stage of ``auvctl run`` before it starts) first
applies the same rule to every ancestor artifact it may read
(:func:`check_parents`): a parent made from another version of a spec section
it reads, another vehicle, another auvctl version, or from other parents is
refused, naming the stage to rerun (options such as ``simulate -c`` are not
compared there: they choose what a stage computes, not from what).

Run folder: every writer holds the folder's lock (:func:`auvctl.atomic.run_folder_lock`),
taken before any computation (so an unwritable folder, or one in use by another
auvctl, is refused at once). Interrupted runs leave no half-written artifact
(staged writes, data before manifest, see :mod:`auvctl.atomic`); the lock of a
killed run is released by the kernel and its temporaries are removed, so the next
``auvctl run`` resumes at the first stage whose artifact is missing or not up to date.
"""

from __future__ import annotations

import contextvars
import importlib
import time
from dataclasses import dataclass
from graphlib import TopologicalSorter
from pathlib import Path

from . import __version__
from .artifacts import PIPELINE_RECORD, file_sha256, load_manifest, read_artifact, to_plain, verify_manifest
from .atomic import run_folder_lock
from .errors import ArtifactError, IntegrityError, ParentMismatchError, SpecError
from .keydiff import Change, changes, summarise
from .spec import Study, canonical_hash

__all__ = ["Stage", "STAGES", "CAMPAIGN", "SWEEP", "FORCE", "stage", "stage_order", "ancestors", "inputs_record", "why_stale",
           "stale_changes", "check_parents", "run_stage", "run_pipeline", "StageOutcome"]


@dataclass(frozen=True)
class Stage:
    """A pipeline stage: its name, function module, spec sections, vehicle use and parents.

    ``module_name`` names the stage module in :mod:`auvctl.stages`; it is imported only
    when the stage runs, so checking what is up to date imports no numerical library
    (python-control, scipy.signal, matplotlib, numba). The stage's manifest is
    ``<module_name>.yaml`` (each stage module's ``MANIFEST``; a test checks they agree).
    """

    name: str
    module_name: str
    sections: tuple
    uses_vehicle: bool
    parents: tuple
    optional_parents: tuple = ()
    #: keyword options of ``module.run`` that change the result (recorded when given)
    options: tuple = ()
    #: ``study -> tuple`` of further spec sections the stage reads for that study, or None
    #: (design mu's actuator-aware weights read the simulate section)
    extra_sections: object = None
    #: an optional stage: it runs only when the spec has this section (None: always)
    only_with_section: str | None = None
    #: stages this one runs after when both run, without reading their artifacts (order only: not in the
    #: inputs record; the schedule's points run after the study's own comparison and variants)
    after: tuple = ()

    def sections_for(self, study) -> tuple:
        """The spec sections the stage reads for ``study``."""
        return self.sections + (tuple(self.extra_sections(study)) if self.extra_sections else ())

    def active(self, study: Study) -> bool:
        """Whether the spec asks for this stage (an optional stage needs its section)."""
        return self.only_with_section is None or study.spec.get(self.only_with_section) is not None

    @property
    def manifest(self) -> str:
        return f"{self.module_name}.yaml"

    @property
    def module(self):
        """The stage module (imported on first use)."""
        return importlib.import_module(f"auvctl.stages.{self.module_name}")

    @property
    def command(self) -> str:
        """The command that makes this stage's artifact."""
        return f"auvctl {self.name}"


def _mu_weight_sections(study: Study) -> tuple:
    """Spec sections the mu weights read besides design_mu: ``simulate`` for ``weights: actuator_aware``
    (its reference scenario sets the fin demand; auvctl.stages.mu_weights)."""
    mu = study.spec.get("design_mu") or {}
    return ("simulate",) if mu.get("weights") == "actuator_aware" else ()


def _robustness_sections(study: Study) -> tuple:
    """Spec sections the robustness stage reads besides its own and simulate: ``campaign`` when it takes
    the campaign's parameters or pass criteria, ``design_mu`` when it designs the mixed-mu controller (its
    integrator shift and sample time; auvctl.stages.robustness)."""
    rob = study.spec.get("robustness") or {}
    takes = rob.get("from_campaign") or not (rob.get("nonlinear") or {}).get("pass_criteria")
    out = ("campaign",) if takes and study.spec.get("campaign") is not None else ()
    syn = rob.get("synthesis")
    return out + (("design_mu",) if syn and syn.get("enabled") else ())


STAGES = (
    Stage("linearize", "linearize", ("operating_point", "linearize"), True, ()),
    Stage("design smc", "design_smc", ("design_smc",), False, ("linearize",)),
    Stage("design mu", "design_mu", ("design_mu",), False, ("linearize",), extra_sections=_mu_weight_sections),
    Stage("design lqr", "design_lqr", ("design_lqr",), True, ("linearize",), only_with_section="design_lqr"),
    Stage("analyze", "analyze", ("design_mu",), False, ("linearize",), ("design smc", "design mu", "design lqr"),
          extra_sections=_mu_weight_sections),
    Stage("simulate", "simulate", ("simulate",), True, ("linearize",), ("design smc", "design mu", "design lqr"),
          options=("controllers",)),
    Stage("compare", "compare", (), False, ("design smc", "design mu"), ("analyze", "simulate")),
    # the study's variants (auvctl.stages.variants): each runs linearize .. compare in variants/<name>/; the
    # stage reads every section those stages read, as merged into each variant's spec
    Stage("variants", "variants", ("variants", "operating_point", "linearize", "design_smc", "design_mu",
                                   "design_lqr", "simulate"), True, ("linearize", "design smc", "design mu", "compare"),
          ("design lqr", "analyze", "simulate"), only_with_section="variants"),
    Stage("robustness", "robustness", ("robustness", "simulate"), True, ("linearize",),
          ("design smc", "design mu", "design lqr", "simulate", "campaign"), extra_sections=_robustness_sections,
          only_with_section="robustness"),
    # the gain schedule (auvctl.stages.schedule): each operating point runs linearize .. analyze in
    # schedule/<point>/ with the operating point's speed (and pitch) replaced; it reads the sections those
    # stages read (the study's artifacts are optional parents: the points are seeded from them)
    Stage("schedule", "schedule", ("schedule", "operating_point", "linearize", "design_smc", "design_mu",
                                   "design_lqr"), True, (), ("linearize", "design smc", "design mu", "design lqr",
                                                              "analyze"),
          extra_sections=_mu_weight_sections, only_with_section="schedule", after=("compare", "variants")),
    Stage("report", "report", ("name", "description"), True, (),
          ("linearize", "design smc", "design mu", "design lqr", "analyze", "simulate", "compare", "variants",
           "campaign", "sweep", "robustness", "schedule", "mission")),
)


def _with_mission(stages: tuple) -> tuple:
    """``stages`` and the mission stage (auvctl.stages.mission), which reads the designs and, when the pipeline
    has the gain schedule's stage ``schedule``, its schedule.yaml (so it runs after it and again when it changes)."""
    schedule = ("schedule",) if any(s.name == "schedule" for s in stages) else ()
    return stages + (Stage("mission", "mission", ("mission", "operating_point", "simulate"), True, ("linearize",),
                           ("design smc", "design mu", "design lqr", *schedule), only_with_section="mission"),)


STAGES = _with_mission(STAGES)
#: the Monte Carlo campaign: a stage with the same record and checks, not run by ``auvctl run``
CAMPAIGN = Stage("campaign", "campaign", ("campaign", "simulate"), True, ("linearize",), ("design smc", "design mu"))
#: the design sweep (auvctl.stages.sweep): like campaign, a separate command (``auvctl sweep``); its points run
#: linearize .. compare in sweep/<id>/ with the sections as merged into each point's spec
SWEEP = Stage("sweep", "sweep", ("sweep", "operating_point", "linearize", "design_smc", "design_mu", "design_lqr",
                                 "simulate"), True, ("linearize", "design smc", "design mu", "compare"),
              ("design lqr", "analyze", "simulate"), only_with_section="sweep")
_BY_NAME = {s.name: s for s in (*STAGES, CAMPAIGN, SWEEP)}
#: True while :func:`run_pipeline` runs with ``force`` (the variants stage passes it on to its variants' pipelines)
FORCE: contextvars.ContextVar = contextvars.ContextVar("auvctl_force", default=False)


def stage(name: str) -> Stage:
    """The stage called ``name`` ("linearize", "design smc", ..., "campaign")."""
    try:
        return _BY_NAME[name]
    except KeyError:
        raise ValueError(f"no stage {name!r}; the stages are {', '.join(_BY_NAME)}") from None


def stage_order(stages=STAGES) -> list[Stage]:
    names = {s.name for s in stages}
    ts = TopologicalSorter({s.name: (set(s.parents) | set(s.optional_parents) | set(s.after)) & names
                            for s in stages})
    order = list(ts.static_order())
    return [_BY_NAME[n] for n in order]


def ancestors(st: Stage) -> list[Stage]:
    """Every stage whose artifact ``st`` may read, directly or through its parents, parents first."""
    found, todo = set(), list(st.parents + st.optional_parents)
    while todo:
        name = todo.pop()
        if name not in found:
            found.add(name)
            todo.extend(_BY_NAME[name].parents + _BY_NAME[name].optional_parents)
    return stage_order([_BY_NAME[n] for n in found])


def _required(st: Stage) -> set:
    """Stages whose artifact ``st`` cannot run without (required parents, transitively)."""
    found, todo = set(), list(st.parents)
    while todo:
        name = todo.pop()
        if name not in found:
            found.add(name)
            todo.extend(_BY_NAME[name].parents)
    return found


def _parents_present(stage: Stage, out_dir: Path, study: Study) -> dict:
    out = {}
    for name in stage.parents + stage.optional_parents:
        path = out_dir / _BY_NAME[name].manifest
        if path.exists() and _BY_NAME[name].active(study):
            out[name] = file_sha256(path)
    return out


def inputs_record(stage: Stage, study: Study, out_dir: Path, options: dict | None = None) -> dict:
    """What the stage's result depends on, each part hashed separately.

    ``options``: keyword options given to the stage; those in ``stage.options``
    that are not None are recorded.
    """
    out_dir = Path(out_dir)
    sections = stage.sections_for(study)
    rec = {"stage": stage.name, "auvctl": __version__,
           "spec_sections": {s: canonical_hash(study.spec.get(s)) for s in sections},
           "parents": _parents_present(stage, out_dir, study),
           # the values themselves, so that a rerun reason can name the key and its old value
           "spec_values": {s: to_plain(study.spec.get(s)) for s in sections}}
    if stage.uses_vehicle:
        rec["vehicle"] = canonical_hash(study.vehicle)
        rec["vehicle_values"] = to_plain(study.vehicle)
    chosen = {k: v for k, v in (options or {}).items() if k in stage.options and v is not None}
    if chosen:
        rec["options"] = to_plain(chosen)
    return rec


def _key_detail(old_values, new_values, prefix: str, found: list | None) -> str:
    """``: key old -> new; ...`` for a changed spec section or vehicle (empty when the old
    values are not recorded: an artifact of an older auvctl); the changes go to ``found``."""
    if old_values is _NOT_RECORDED:
        return ""
    if prefix == VEHICLE_PREFIX:  # vehicle keys read "(vehicle) body.inertia.Ixx"
        diff = [Change(f"{prefix} {c.key}", c.old, c.new) for c in changes(old_values, new_values)]
    else:
        diff = changes(old_values, new_values, prefix)
    if found is not None:
        found += diff
    return f": {summarise(diff)}" if diff else ""


_NOT_RECORDED = object()
#: how a reason names the keys of the vehicle spec
VEHICLE_PREFIX = "(vehicle)"


def _staleness(stage: Stage, study: Study, out_dir: Path, options=None, compare_options=True, found=None):
    """(reason or None, the verification error behind the reason or None).

    ``found``: a list that receives the key-level changes (:class:`auvctl.keydiff.Change`)
    behind a changed spec section or vehicle.
    """
    path = Path(out_dir) / stage.manifest
    if not path.exists():
        return "no artifact yet", None
    try:
        manifest = load_manifest(path)
        verify_manifest(path, manifest)
    except ArtifactError as exc:
        return f"artifact not usable ({exc})", exc
    old = manifest["provenance"].get("pipeline")
    new = inputs_record(stage, study, out_dir, options)
    if not old:
        return "artifact made outside the pipeline (no inputs record)", None
    if old.get("auvctl") != new["auvctl"]:
        return f"auvctl version changed ({old.get('auvctl')} -> {new['auvctl']})", None
    for sec, h in new["spec_sections"].items():
        if old.get("spec_sections", {}).get(sec) != h:
            was = (old.get("spec_values") or {}).get(sec, _NOT_RECORDED)
            detail = _key_detail(was, new["spec_values"][sec], sec, found)
            return f"spec section '{sec}' changed{detail}", None
    if old.get("vehicle") != new.get("vehicle"):
        detail = _key_detail(old.get("vehicle_values", _NOT_RECORDED), new.get("vehicle_values"), VEHICLE_PREFIX, found)
        return f"vehicle spec changed{detail}", None
    oldp, newp = old.get("parents", {}), new["parents"]
    for name in sorted(set(oldp) | set(newp)):
        if oldp.get(name) != newp.get(name):
            what = "appeared" if name not in oldp else ("disappeared" if name not in newp else "changed")
            return f"parent artifact '{name}' {what}", None
    if compare_options and old.get("options") != new.get("options"):
        return f"options changed ({old.get('options') or 'none'} -> {new.get('options') or 'none'})", None
    try:  # inputs unchanged: the artifact must still verify (data files, parents)
        read_artifact(path)
    except ArtifactError as exc:
        return f"artifact not usable ({exc})", exc
    return None, None


def why_stale(stage: Stage, study: Study, out_dir: Path, options: dict | None = None) -> str | None:
    """None if the stage's artifact is up to date with ``study``, else the reason it must run.

    A changed spec section or vehicle is named down to the keys, with old and new value
    (``spec section 'design_mu' changed: design_mu.performance_bound.log10_corner_freq 1.29 -> 1``;
    at most three keys, then ``and N more``).
    """
    return _staleness(stage, study, out_dir, options)[0]


def stale_changes(stage: Stage, study: Study, out_dir: Path, options: dict | None = None):
    """(:func:`why_stale`'s reason, every key-level change behind it as :class:`auvctl.keydiff.Change`)."""
    found = []
    reason = _staleness(stage, study, out_dir, options, found=found)[0]
    return reason, found


def check_parents(stage: Stage, study: Study, out_dir: Path) -> None:
    """Refuse to run ``stage`` on artifacts that were not made from ``study``.

    Every ancestor artifact present (and every required one) must be up to date
    with ``study`` by :func:`why_stale`, options aside; the first one, in pipeline
    order, that is not is named with the command to rerun.

    Raises
    ------
    ArtifactError
        A required parent is missing.
    IntegrityError
        An ancestor's manifest, data file or parent hash does not verify.
    ParentMismatchError
        An ancestor was made from another version of the spec, vehicle, auvctl or parents.
    """
    out_dir = Path(out_dir)
    required = _required(stage)
    for anc in ancestors(stage):
        path = out_dir / anc.manifest
        if not anc.active(study):  # an optional stage the spec does not ask for: its artifact is not read
            continue
        if not path.exists():
            if anc.name in required:
                raise ArtifactError(f"{path}: no such artifact, and {stage.name} needs it: run "
                                    f"`{anc.command}` first (or `auvctl run`)")
            continue
        reason, exc = _staleness(anc, study, out_dir, compare_options=False)
        if reason is None:
            continue
        alternative = "`auvctl run`" if anc in STAGES else f"remove {anc.manifest}"
        if exc is not None:
            cls = IntegrityError if isinstance(exc, IntegrityError) else ArtifactError
            raise cls(f"{exc}. {stage.command} refused it: rerun `{anc.command}` first "
                      f"(or {alternative})") from exc
        raise ParentMismatchError(
            f"{path}: not made from {study.path} ({reason}), so {stage.name} cannot use it; rerun "
            f"`{anc.command}` first (or {alternative})")


def _run(stage: Stage, study: Study, out_dir: Path, command: str, progress, options: dict) -> Path:
    token = PIPELINE_RECORD.set(inputs_record(stage, study, out_dir, options))
    try:
        return stage.module.run(study, out_dir, command, progress, **options)
    finally:
        PIPELINE_RECORD.reset(token)


def run_stage(name: str, study: Study, out_dir, command: str | None = None, progress=None, **options) -> Path:
    """Run one stage alone (a single-stage command); return its manifest path.

    Locks the run folder, refuses ancestors not made from ``study``
    (:func:`check_parents`), then runs the stage with the inputs record stored in
    its artifact, so that ``auvctl run`` later skips it when nothing changed.
    ``options`` go to the stage's ``run`` (``controllers`` for simulate; ``workers``,
    ``scheduler``, ``samples`` for campaign).
    """
    st = stage(name)
    out_dir = Path(out_dir)
    if not st.active(study):
        raise SpecError(study.path, st.only_with_section, f"a {st.only_with_section} section (`{st.command}` "
                        f"designs from it)", "nothing")
    with run_folder_lock(out_dir):
        check_parents(st, study, out_dir)
        return _run(st, study, out_dir, command or st.command, progress, options)


@dataclass(frozen=True)
class StageOutcome:
    name: str
    ran: bool
    reason: str
    seconds: float
    manifest: Path


def run_pipeline(study: Study, out_dir: Path, *, force=False, only=None, command="auvctl run",
                 log=None, progress=None) -> list[StageOutcome]:
    """Run the stages in dependency order, skipping those that are up to date.

    With ``force`` every stage runs (and :data:`FORCE` is set while they do, so the
    variants stage forces its variants' pipelines too).
    """
    say = log or (lambda msg: None)
    out_dir = Path(out_dir)
    order = [s for s in stage_order() if only is None or s.name in only]
    outcomes = []
    token = FORCE.set(bool(force))
    try:
        with run_folder_lock(out_dir):
            for k, st in enumerate(order, 1):
                head = f"[{k}/{len(order)}] {st.name}"
                if not st.active(study):
                    say(f"{head}: not asked for (no {st.only_with_section} section in the spec), skipped")
                    outcomes.append(StageOutcome(st.name, False, "not in the spec", 0.0, out_dir / st.manifest))
                    continue
                reason = "forced (--force)" if force else why_stale(st, study, out_dir)
                if reason is None:
                    say(f"{head}: up to date, skipped (inputs unchanged)")
                    outcomes.append(StageOutcome(st.name, False, "up to date", 0.0, out_dir / st.manifest))
                    continue
                say(f"{head}: running ({reason})")
                check_parents(st, study, out_dir)
                t0 = time.perf_counter()
                path = _run(st, study, out_dir, command, progress, {})
                dt = time.perf_counter() - t0
                say(f"{head}: done in {dt:.1f} s")
                outcomes.append(StageOutcome(st.name, True, reason, dt, path))
    finally:
        FORCE.reset(token)
    return outcomes
