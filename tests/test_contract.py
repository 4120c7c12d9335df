"""The artifact contract (auvctl/contract.py): names agree with the stages and the pipeline.

Expected values: the pipeline's own table (auvctl.pipeline.STAGES: a stage's manifest is
``<module_name>.yaml``) and the stage modules' MANIFEST/KIND, which must be the contract's.
"""

import importlib

import pytest

from auvctl import contract
from auvctl.pipeline import CAMPAIGN, STAGES


@pytest.mark.parametrize("st", [*STAGES, CAMPAIGN], ids=lambda s: s.name)
def test_every_stage_writes_the_contract_artifact(st):
    name = next(a for a in contract.ARTIFACTS if a.stage == st.name)
    assert name.manifest == f"{st.module_name}.yaml"
    module = importlib.import_module(f"auvctl.stages.{st.module_name}")
    assert (module.MANIFEST, module.KIND) == name.requires


def test_names_are_unique_and_looked_up():
    assert len({a.manifest for a in contract.ARTIFACTS}) == len({a.kind for a in contract.ARTIFACTS}) \
        == len(contract.ARTIFACTS)
    assert contract.by_manifest("design_mu.yaml") is contract.DESIGN_MU
    assert contract.DESIGN_MU.npz == "design_mu.npz"
    with pytest.raises(KeyError, match="no stage writes a manifest called 'nope.yaml'"):
        contract.by_manifest("nope.yaml")


def test_report_sections_require_contract_artifacts():
    from auvctl.report import required_artifacts
    known = {a.manifest: a.kind for a in contract.ARTIFACTS}
    for manifest, kind in required_artifacts().items():
        assert known[manifest] == kind
