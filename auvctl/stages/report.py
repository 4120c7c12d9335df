"""Stage ``report``: one self-contained HTML page from the artifacts of a run folder.

Reads every artifact a report section needs that exists in the run folder,
verifying each (data-file hashes and parents, recursively) with
:func:`auvctl.artifacts.read_artifact`, and checks that each was made from the
study given (same vehicle); renders the chapters whose artifacts are all
present (``auvctl.report.SECTIONS``; the chapter of an optional stage, ``variants``,
only when the spec asks for that stage), their figures drawn in worker processes
(:mod:`auvctl.report.figure_pool`); writes ``report.html`` and its manifest
``report.yaml`` (parents: the artifacts used) as one artifact.

The page is a data file of the artifact: its sha256 is in ``report.yaml``'s
``files`` (and, as before, in ``summary.html_sha256``), so ``auvctl show
report.yaml`` and the pipeline's up-to-date check verify it, and an edited page
is refused (``auvctl run`` renders it again). Both files are staged before
either is renamed into place, the page first: a kill between the two renames
leaves a page that the old ``report.yaml`` does not describe, which the same
check refuses, so the next ``auvctl run`` renders the report again.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
from pathlib import Path

from .. import contract
from .. import __version__
from ..artifacts import make_provenance, provenance_chain, read_artifact, write_artifact
from ..errors import ArtifactError, StaleArtifactError
from ..report_records import ReportSummary
from ..report import PIPELINE, SECTIONS, RunData, required_artifacts
from ..report.figure_pool import parallel_figures
from ..report.render import render_page, stage_status
from ..spec import Study

__all__ = ["KIND", "MANIFEST", "HTML", "run", "provenance_rows", "renderer_versions"]

KIND = contract.REPORT.kind
MANIFEST = contract.REPORT.manifest
HTML = contract.REPORT_HTML


def renderer_versions() -> dict:
    import jinja2
    import matplotlib
    return {"jinja2": jinja2.__version__, "matplotlib": matplotlib.__version__}


def _check_spec(study: Study, art) -> None:
    """The artifact was made from this study's vehicle (the report shows the vehicle from the spec).

    Other spec sections are not compared: the pipeline reruns exactly the stages whose
    sections changed, so a run folder legitimately mixes artifacts made from different
    versions of unrelated sections (e.g. only simulate rerun after a scenario edit).
    """
    from ..spec import canonical_hash
    spec = art.provenance.get("spec") or {}
    recorded = spec.get("vehicle_sha256")
    current = canonical_hash(study.vehicle)
    if recorded is None:
        recorded, current = spec.get("sha256"), study.sha256
    if recorded != current:
        raise StaleArtifactError(
            f"{art.path}: made from a different vehicle spec (sha256 {str(recorded)[:12]}... recorded, "
            f"{current[:12]}... for {study.vehicle_path}); rerun the stages (auvctl run)")


def provenance_rows(paths, out_dir: Path) -> list[dict]:
    """Appendix rows: each artifact used and its ancestors, once, depth first.

    Every row's manifest has been verified by ``read_artifact`` (recursively)
    before this is called; ``sha256`` is the manifest's current hash.
    """
    rows, seen = [], set()
    for path in paths:
        for node in provenance_chain(path):
            p = Path(node["path"]).resolve()
            if p in seen:
                continue
            seen.add(p)
            art = read_artifact(p)
            prov = art.provenance
            try:
                shown = str(p.relative_to(Path(out_dir).resolve()))
            except ValueError:
                shown = str(p)
            rows.append({
                "path": shown, "kind": node["kind"], "sha256": node["sha256"], "depth": node["depth"],
                "created": prov.get("created"), "command": prov.get("command"),
                "spec": prov.get("spec") or {}, "tool": prov.get("tool") or {},
                "libraries": prov.get("libraries") or {},
                "parents": prov.get("parents") or [],
                "files": art.manifest.get("files") or {},
            })
    return rows


def run(study: Study, out_dir: Path, command: str = "auvctl report", progress=None) -> Path:
    """Render the report of ``out_dir``; return the path of its manifest (report.yaml).

    Raises
    ------
    ArtifactError
        No artifact of any report section exists in ``out_dir``.
    StaleArtifactError
        An artifact (or a parent) changed after it was written, or was made
        from another version of the study spec.
    """
    say = progress or (lambda msg: None)
    out_dir = Path(out_dir)
    asked = [s for s in SECTIONS if s.asked(study)]  # an optional stage's chapter only if the spec asks for it
    needed = required_artifacts(asked)
    artifacts = {}
    for manifest, kind in needed.items():
        path = out_dir / manifest
        if path.exists():
            art = read_artifact(path, kind=kind)
            _check_spec(study, art)
            art.arrays  # load the data files now, right after their hashes were checked
            artifacts[manifest] = art
    if not artifacts:
        raise ArtifactError(f"{out_dir}: no artifact to report (looked for {', '.join(needed)}); "
                            f"run `auvctl linearize` (or `auvctl run`) first")
    sections = [s for s in asked if all(m in artifacts for m, _ in s.requires)]
    used_names = {m for s in sections for m, _ in s.requires}
    used = [artifacts[m] for m in needed if m in used_names]
    say("sections: " + ", ".join(s.key for s in sections))
    created = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    renderer = renderer_versions()
    registered = [s.stage for s in asked]
    pipeline = [p for p in PIPELINE if p in registered or p not in {s.stage for s in SECTIONS}]
    with parallel_figures() as pool:  # the figures draw in worker processes while the chapters assemble
        html = render_page(RunData(study, out_dir, artifacts), sections, pipeline=pipeline, registered=registered,
                           created=created, version=__version__,
                           provenance=provenance_rows([a.path for a in used], out_dir), renderer=renderer)
        if pool is not None:
            html = pool.resolve(html)
            say(f"{pool.count} figures drawn in {pool.processes} worker processes")
    data = html.encode("utf-8")
    html_path = out_dir / HTML
    status = {row["name"]: row["status"] for row in stage_status(pipeline, registered, [s.stage for s in sections])}
    summary = ReportSummary(
        html=HTML,
        html_sha256=hashlib.sha256(data).hexdigest(),
        html_bytes=len(data),
        sections=[s.key for s in sections],
        stages_present=[n for n, v in status.items() if v == "present"],
        stages_missing=[n for n, v in status.items() if v == "missing"],
        stages_without_section=[n for n, v in status.items() if v == "no section"],
    ).to_dict()
    prov = make_provenance(KIND, command, study, {"sections": summary["sections"], "renderer": renderer},
                           parents=[a.path for a in used])
    path = write_artifact(out_dir / MANIFEST, prov, summary, files={HTML: data})
    say(f"wrote {html_path}")
    return path
