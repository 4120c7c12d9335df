"""Stage ``variants``: every study variant run through the pipeline, its numbers beside the study's.

A study spec's ``variants`` section names sets of overrides of the design and
simulation sections (:mod:`auvctl.overrides`; the merged specs are validated with
the study, :attr:`auvctl.spec.Study.variants`). For each variant this stage

1. seeds its run folder ``<run folder>/variants/<name>/`` with the study's artifacts
   that the variant would make identically (:func:`auvctl.stages.derived.seed`: the
   same inputs record, the study's artifact up to date, the copy accepted in the
   variant's folder). So ``linearize``, and each design a variant does not override,
   is not computed again;
2. runs the stages ``linearize`` .. ``compare`` (not ``report``, not ``campaign``) on
   the variant's spec in that folder (:func:`auvctl.stages.derived.run_derived`, through
   :func:`auvctl.pipeline.run_pipeline`: the same code, the same up-to-date rule, a rerun
   with nothing changed skips every stage), the log lines prefixed with the variant's name;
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
from ..artifacts import file_sha256, make_provenance, write_artifact
from ..errors import SpecError
from ..overrides import STUDY_ROW
from ..simulation.metrics import LIMIT_TOLERANCE
from ..spec import Study
from ..variant_records import VariantInfo, VariantRow, VariantsSummary
from .derived import run_derived
from .variant_numbers import DESIGN_MANIFESTS, folder_rows

__all__ = ["KIND", "MANIFEST", "FOLDER", "VARIANT_STAGES", "run", "variant_folder"]

KIND = contract.VARIANTS.kind
MANIFEST = contract.VARIANTS.manifest
#: the variants' run folders are <run folder>/variants/<name>/
FOLDER = contract.VARIANTS_FOLDER
#: the stages a variant runs (in pipeline order)
VARIANT_STAGES = ("linearize", "design smc", "design mu", "design lqr", "analyze", "simulate", "compare")


def variant_folder(out_dir, name: str) -> Path:
    """The run folder of variant ``name`` of the study whose run folder is ``out_dir``."""
    return Path(out_dir) / FOLDER / name


def run(study: Study, out_dir: Path, command: str = "auvctl run", progress=None) -> Path:
    say = progress or (lambda msg: None)
    out_dir = Path(out_dir)
    if not study.spec.get("variants"):
        raise SpecError(study.path, "variants", "a variants section (the variants stage runs it)", "nothing")
    rows, used = folder_rows(out_dir)
    parents = {p.resolve(): None for p in (a.path for a in used.values())}
    study_designs = {c: file_sha256(out_dir / m) for c, (m, _) in DESIGN_MANIFESTS.items() if (out_dir / m).exists()}
    table = [{"variant": STUDY_ROW, "same_design_as_study": False, **r} for r in rows]
    variants = {}
    for name, cfg in study.spec["variants"].items():
        vstudy = study.variants[name]
        vdir = variant_folder(out_dir, name)
        stages = run_derived(study, out_dir, vstudy, vdir, VARIANT_STAGES, command=command, label=name,
                             progress=say).stages
        vrows, vused = folder_rows(vdir)
        parents.update({a.path.resolve(): None for a in vused.values()})
        for r in vrows:
            m = DESIGN_MANIFESTS[r["controller"]][0]
            same = study_designs.get(r["controller"]) == file_sha256(vdir / m)
            table.append({"variant": name, "same_design_as_study": same, **r})
        variants[name] = {"description": cfg["description"],
                          "overrides": {k: v for k, v in cfg["overrides"].items() if v is not None},
                          "folder": str(Path(FOLDER) / name), "stages": stages}
    # the gathered numbers (mappings of variant_numbers.folder_rows) through the artifact's typed records
    summary = VariantsSummary(study={"name": study.spec["name"], "folder": "."},
                              variants={n: VariantInfo.from_dict(v, f"variants.{n}") for n, v in variants.items()},
                              rows=tuple(VariantRow.from_dict(r, f"rows[{k}]") for k, r in enumerate(table)),
                              definitions=_DEFINITIONS)
    prov = make_provenance(KIND, command, study, {"variants": study.spec["variants"]}, parents=list(parents))
    path = write_artifact(out_dir / MANIFEST, prov, summary.to_dict())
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
