"""Stage ``compare``: the SMC-vs-mu comparison and the study's conclusions, as an artifact.

Reads ``design_smc`` and ``design_mu`` (required) and ``analyze`` and ``simulate``
(when present), calls :func:`auvctl.comparison.compare` and writes
``compare.yaml``: the rule (stated in words, with its band), every compared row
with the rule's inputs and outcome, each conclusion with its verdict, rule,
evidence and one-sentence headline, the per-case fin-limit summary, and the
numbers the verdicts were computed from (``inputs``). The report only formats it.
"""

from __future__ import annotations

from pathlib import Path

from .. import contract
from ..artifacts import make_provenance, read_artifact, write_artifact
from ..comparison import EQUAL_BAND, compare
from ..errors import ArtifactError
from ..spec import Study
from . import analyze as analyze_stage
from . import design_mu as mu_stage
from . import design_smc as smc_stage
from . import simulate as simulate_stage

__all__ = ["KIND", "MANIFEST", "run"]

KIND = contract.COMPARE.kind
MANIFEST = contract.COMPARE.manifest


def run(study: Study, out_dir: Path, command: str = "auvctl compare", progress=None) -> Path:
    say = progress or (lambda msg: None)
    out_dir = Path(out_dir)
    manifests, parents = {}, []
    for name, stage, required in ((smc_stage.MANIFEST, smc_stage, True), (mu_stage.MANIFEST, mu_stage, True),
                                  (analyze_stage.MANIFEST, analyze_stage, False),
                                  (simulate_stage.MANIFEST, simulate_stage, False)):
        path = out_dir / name
        if not path.exists():
            if required:
                raise ArtifactError(f"{path}: no such artifact; the comparison needs both designs (run "
                                    f"'auvctl design smc' and 'auvctl design mu', or 'auvctl run')")
            continue
        manifests[name] = read_artifact(path, kind=stage.KIND).manifest
        parents.append(path)
    result = compare(manifests[smc_stage.MANIFEST], manifests[mu_stage.MANIFEST],
                     manifests.get(analyze_stage.MANIFEST), manifests.get(simulate_stage.MANIFEST), EQUAL_BAND)
    prov = make_provenance(KIND, command, study, {"equal_band": EQUAL_BAND}, parents=parents)
    path = write_artifact(out_dir / MANIFEST, prov, result.to_dict())
    say(f"wrote {path}")
    return path
