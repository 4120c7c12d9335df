"""A derived study run in a subfolder of the study's run folder: seeded with the study's artifacts, then piped.

A derived study is the study with some sections changed: a variant (``variants/<name>/``,
:mod:`auvctl.stages.variants`), a sweep point (``sweep/<id>/``, :mod:`auvctl.stages.sweep`),
an operating point of a gain schedule (``schedule/<point>/``, :mod:`auvctl.stages.schedule`).
Each runs some of the pipeline's stages in its own folder in the same way:

1. :func:`seed` copies into that folder, byte for byte with its data files, each artifact
   of the study that the derived study would make identically: the inputs record
   :func:`auvctl.pipeline.inputs_record` computes for the derived study in its folder
   (spec-section hashes, vehicle, parent hashes, auvctl version) equals the one stored in
   the study's artifact, the study's artifact is up to date itself, and after the copy
   :func:`auvctl.pipeline.why_stale` finds the copy up to date in the derived folder (else
   the copy is removed again). Stages in pipeline order, so a copied parent lets its
   children match;
2. :func:`run_derived` then runs the stages with :func:`auvctl.pipeline.run_pipeline` there
   (the same code and up-to-date rule: a rerun with nothing changed skips every stage),
   holding the folder's lock, the log lines prefixed with the derived study's name, and
   says per stage what happened (copied from the study, ran, or why it was skipped).
   With :data:`auvctl.pipeline.FORCE` set (``auvctl run --force``) nothing is seeded and
   every stage runs.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..artifacts import load_manifest
from ..atomic import run_folder_lock, write_files
from ..spec import Study

__all__ = ["DerivedRun", "copy_artifact", "seed", "run_derived", "COPIED"]

#: what a stage's entry says when its artifact was copied from the study
COPIED = "copied from the study"


def copy_artifact(src_manifest: Path, dst_folder: Path) -> list[Path]:
    """Copy an artifact (data files, then its manifest) byte for byte; the paths written."""
    doc = load_manifest(src_manifest)
    writes = [(dst_folder / name, (src_manifest.parent / name).read_bytes()) for name in (doc.get("files") or {})]
    writes.append((dst_folder / src_manifest.name, src_manifest.read_bytes()))
    write_files(writes)
    return [p for p, _ in writes]


def seed(study: Study, out_dir, derived: Study, ddir, stages, say=None) -> list[str]:
    """Copy into ``ddir`` each artifact of ``out_dir`` among ``stages`` that ``derived`` would make identically.

    Stages in the order given (pipeline order). A stage is copied only when the derived
    study's own artifact is not up to date, the study's is up to date
    (:func:`auvctl.pipeline.why_stale`), and the inputs record stored in it equals
    :func:`auvctl.pipeline.inputs_record` for ``derived`` in ``ddir``; a copy that
    :func:`~auvctl.pipeline.why_stale` then does not find up to date is removed.
    Returns the names of the stages copied.
    """
    from ..pipeline import inputs_record, stage, why_stale
    say = say or (lambda msg: None)
    out_dir, ddir = Path(out_dir), Path(ddir)
    copied = []
    for name in stages:
        st = stage(name)
        src = out_dir / st.manifest
        if not (st.active(derived) and st.active(study) and src.exists()):
            continue
        if why_stale(st, derived, ddir) is None or why_stale(st, study, out_dir) is not None:
            continue
        if load_manifest(src)["provenance"].get("pipeline") != inputs_record(st, derived, ddir):
            continue
        written = copy_artifact(src, ddir)
        reason = why_stale(st, derived, ddir)
        if reason is not None:  # never leave a copy the pipeline would not accept
            for p in written:
                p.unlink(missing_ok=True)
            say(f"{name}: the study's artifact was not usable in this folder ({reason}); not copied")
            continue
        copied.append(name)
        say(f"{name}: copied from the study's run folder (the same inputs record: spec sections, vehicle, parents)")
    return copied


@dataclass(frozen=True)
class DerivedRun:
    """What :func:`run_derived` did in a derived folder.

    Attributes
    ----------
    outcomes : list of auvctl.pipeline.StageOutcome
        Per stage run or skipped, in pipeline order.
    copied : tuple of str
        The stages whose artifact was copied from the study (:func:`seed`).
    stages : dict
        Stage name -> :data:`COPIED`, ``"ran"``, or the reason it was skipped.
    """

    outcomes: list
    copied: tuple
    stages: dict


def run_derived(study: Study, out_dir, derived: Study, ddir, stages, *, command: str, label: str,
                progress=None) -> DerivedRun:
    """Seed ``ddir`` from ``out_dir`` (unless forced) and run ``stages`` of ``derived`` there.

    ``label`` prefixes every log line (``[label] ...``; the stages' progress ``[label]   ...``).
    """
    from ..pipeline import FORCE, run_pipeline
    say = progress or (lambda msg: None)
    force = FORCE.get()
    prefix = lambda msg: say(f"[{label}] {msg}")
    with run_folder_lock(ddir):  # the derived folder is locked while it is seeded and run (re-entrant)
        copied = [] if force else seed(study, out_dir, derived, ddir, stages, prefix)
        outcomes = run_pipeline(derived, ddir, force=force, only=stages, command=command, log=prefix,
                                progress=lambda msg: say(f"[{label}]   {msg}"))
    done = {o.name: (COPIED if o.name in copied else "ran" if o.ran else o.reason) for o in outcomes}
    return DerivedRun(outcomes, tuple(copied), done)
