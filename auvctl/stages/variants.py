"""Stage ``variants``: every study variant run through the pipeline, its numbers beside the study's.

A study spec's ``variants`` section names sets of overrides of the design and
simulation sections (:mod:`auvctl.overrides`; the merged specs are validated with
the study, :attr:`auvctl.spec.Study.variants`). For each variant this stage

1. seeds its run folder ``<run folder>/variants/<name>/`` with the study's artifacts
   that the variant would make identically (:func:`seed`): an artifact of the study
   is copied, byte for byte with its data files, when the inputs record the
   pipeline computes for the variant (spec-section hashes, vehicle, parent
   hashes, auvctl version) equals the one stored in it, the study's artifact is up
   to date itself, and after the copy :func:`auvctl.pipeline.why_stale` finds the
   copy up to date in the variant's folder (else the copy is removed again). So
   ``linearize``, and each design a variant does not override, is not computed
   again;
2. runs the stages ``linearize`` .. ``compare`` (not ``report``, not ``campaign``) on
   the variant's spec in that folder with :func:`auvctl.pipeline.run_pipeline`: the
   same code, the same up-to-date rule (a rerun with nothing changed skips every
   stage), the log lines prefixed with the variant's name;
3. reads the headline numbers of the study's folder and of each variant's folder
   (:func:`auvctl.stages.variant_numbers.folder_rows`) and writes ``variants.yaml``:
   per variant its description, overrides, folder and what each stage did, one row
   per (variant, controller), the study's rows first, and as provenance parents
   every manifest read (so a variant artifact changed or removed later makes
   ``variants.yaml`` stale, and ``auvctl run`` makes it again).

A row of a variant whose design artifact is a seeded copy of the study's (the same
controller, e.g. the LQI baseline when the variant does not override design_lqr) is
marked ``same_design_as_study``. ``auvctl run --force`` reruns every stage of every
variant too (:data:`auvctl.pipeline.FORCE`), without seeding.
"""

from __future__ import annotations

from pathlib import Path

from .. import contract
from ..artifacts import file_sha256, load_manifest, make_provenance, write_artifact
from ..atomic import run_folder_lock, write_files
from ..errors import SpecError
from ..overrides import STUDY_ROW
from ..simulation.metrics import LIMIT_TOLERANCE
from ..spec import Study
from .variant_numbers import DESIGN_MANIFESTS, folder_rows

__all__ = ["KIND", "MANIFEST", "FOLDER", "VARIANT_STAGES", "run", "seed", "variant_folder"]

KIND = contract.VARIANTS.kind
MANIFEST = contract.VARIANTS.manifest
#: the variants' run folders are <run folder>/variants/<name>/
FOLDER = contract.VARIANTS_FOLDER
#: the stages a variant runs (in pipeline order)
VARIANT_STAGES = ("linearize", "design smc", "design mu", "design lqr", "analyze", "simulate", "compare")


def variant_folder(out_dir, name: str) -> Path:
    """The run folder of variant ``name`` of the study whose run folder is ``out_dir``."""
    return Path(out_dir) / FOLDER / name


def _copy_artifact(src_manifest: Path, dst_folder: Path) -> list[Path]:
    """Copy an artifact (data files, then its manifest) byte for byte; the paths written."""
    doc = load_manifest(src_manifest)
    writes = [(dst_folder / name, (src_manifest.parent / name).read_bytes()) for name in (doc.get("files") or {})]
    writes.append((dst_folder / src_manifest.name, src_manifest.read_bytes()))
    write_files(writes)
    return [p for p, _ in writes]


def seed(study: Study, out_dir, variant: Study, vdir, say=None) -> list[str]:
    """Copy into ``vdir`` each artifact of ``out_dir`` that ``variant`` would make identically.

    Stages in pipeline order, so a copied parent lets its children match. A stage is
    copied only when the variant's own artifact is not up to date, the study's is up
    to date (:func:`auvctl.pipeline.why_stale`), and the inputs record stored in it
    equals :func:`auvctl.pipeline.inputs_record` for the variant in ``vdir``; a copy
    that :func:`~auvctl.pipeline.why_stale` then does not find up to date is removed.
    Returns the names of the stages copied.
    """
    from ..pipeline import inputs_record, stage, why_stale
    say = say or (lambda msg: None)
    out_dir, vdir = Path(out_dir), Path(vdir)
    copied = []
    for name in VARIANT_STAGES:
        st = stage(name)
        src = out_dir / st.manifest
        if not (st.active(variant) and st.active(study) and src.exists()):
            continue
        if why_stale(st, variant, vdir) is None or why_stale(st, study, out_dir) is not None:
            continue
        if load_manifest(src)["provenance"].get("pipeline") != inputs_record(st, variant, vdir):
            continue
        written = _copy_artifact(src, vdir)
        reason = why_stale(st, variant, vdir)
        if reason is not None:  # never leave a copy the pipeline would not accept
            for p in written:
                p.unlink(missing_ok=True)
            say(f"{name}: the study's artifact was not usable in the variant's folder ({reason}); not copied")
            continue
        copied.append(name)
        say(f"{name}: copied from the study's run folder (the same inputs record: spec sections, vehicle, parents)")
    return copied


def run(study: Study, out_dir: Path, command: str = "auvctl run", progress=None) -> Path:
    from ..pipeline import FORCE, run_pipeline
    say = progress or (lambda msg: None)
    out_dir = Path(out_dir)
    if not study.spec.get("variants"):
        raise SpecError(study.path, "variants", "a variants section (the variants stage runs it)", "nothing")
    force = FORCE.get()
    rows, used = folder_rows(out_dir)
    parents = {p.resolve(): None for p in (a.path for a in used.values())}
    study_designs = {c: file_sha256(out_dir / m) for c, (m, _) in DESIGN_MANIFESTS.items() if (out_dir / m).exists()}
    table = [{"variant": STUDY_ROW, "same_design_as_study": False, **r} for r in rows]
    variants = {}
    for name, cfg in study.spec["variants"].items():
        vstudy = study.variants[name]
        vdir = variant_folder(out_dir, name)
        prefix = lambda msg, name=name: say(f"[{name}] {msg}")
        with run_folder_lock(vdir):  # the variant's folder is locked while it is seeded and run (re-entrant)
            copied = [] if force else seed(study, out_dir, vstudy, vdir, prefix)
            outcomes = run_pipeline(vstudy, vdir, force=force, only=VARIANT_STAGES, command=command,
                                    log=prefix, progress=lambda msg, name=name: say(f"[{name}]   {msg}"))
        stages = {o.name: ("copied from the study" if o.name in copied else "ran" if o.ran else o.reason)
                  for o in outcomes}
        vrows, vused = folder_rows(vdir)
        parents.update({a.path.resolve(): None for a in vused.values()})
        for r in vrows:
            m = DESIGN_MANIFESTS[r["controller"]][0]
            same = study_designs.get(r["controller"]) == file_sha256(vdir / m)
            table.append({"variant": name, "same_design_as_study": same, **r})
        variants[name] = {"description": cfg["description"],
                          "overrides": {k: v for k, v in cfg["overrides"].items() if v is not None},
                          "folder": str(Path(FOLDER) / name), "stages": stages}
    summary = {"study": {"name": study.spec["name"], "folder": "."}, "variants": variants, "rows": table,
               "definitions": _DEFINITIONS}
    prov = make_provenance(KIND, command, study, {"variants": study.spec["variants"]}, parents=list(parents))
    path = write_artifact(out_dir / MANIFEST, prov, summary)
    say(f"wrote {path}")
    return path


#: what each number of a row is (the report's column headings say the same)
_DEFINITIONS = {
    "mu_upper_bound": "robust-performance mu upper bound of the loop (analyze), with the weights of the row's own "
                      "run folder (analysis_weights): the study's bounds or the actuator-aware ones",
    "mu_lower_bound": "robust-performance mu lower bound, as mu_upper_bound",
    "cases": "per case role A, B, C of the comparison: iae_sum = sum over the channels of the IAE [rad s], "
             "overshoot_max_pct = largest overshoot of the channels [%], angle_limit_fraction and "
             f"rate_limit_fraction = fraction of the run with a fin within {100 * LIMIT_TOLERANCE:g} % of its angle or "
             f"rate limit (auvctl.simulation.metrics)",
    "range": "working range of the range search [rad]: largest amplitude that passed, smallest that failed, "
             "and the bracket between them (the search's resolution)",
    "fin_bias": "constant fin bias of the analysis (linear loop): heading (psi) error at each horizon [rad], and "
                "the time after which every attitude error stays within 0.01 rad (NaN: never over the horizon)",
    "same_design_as_study": "the row's design artifact is the study's (copied: the variant does not change it)",
}
