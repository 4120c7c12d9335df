"""The artifact contract (auvctl/contract.py): names agree with the stages and the pipeline.

Expected values: the pipeline's own table (auvctl.pipeline.STAGES: a stage's manifest is
``<module_name>.yaml``) and the stage modules' MANIFEST/KIND, which must be the contract's.
"""

import importlib

import pytest

from auvctl import contract
from auvctl.pipeline import CAMPAIGN, STAGES, SWEEP


@pytest.mark.parametrize("st", [*STAGES, CAMPAIGN, SWEEP], ids=lambda s: s.name)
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


# --- typed records of the artifacts (auvctl/records.py) ---------------------------------------
# Expected values: the artifact's own NPZ file as numpy.load reads it (the second reader): a record read
# from it and written back must give the same keys and bit-identical arrays, and reading that again the
# same record.

@pytest.mark.parametrize("name", ["LINEARIZE", "DESIGN_SMC", "DESIGN_MU", "DESIGN_LQR"])
def test_record_round_trip_through_the_artifact(small_run, tmp_path, name):
    import numpy as np

    from auvctl.artifacts import read_artifact, write_artifact
    from auvctl.records import RECORDS, read_record
    out, _ = small_run
    art_name = getattr(contract, name)
    art = read_artifact(out / art_name.manifest, kind=art_name.kind)
    rec = read_record(art)
    assert type(rec) is RECORDS[art_name]
    with np.load(out / art_name.npz) as z:
        raw = {k: z[k] for k in z.files if k != "_provenance"}
    arrays = rec.to_npz()
    assert set(arrays) == set(raw)  # every key of the artifact is a field of its record, and no more
    for k, v in raw.items():
        assert arrays[k].dtype.kind == v.dtype.kind and np.array_equal(arrays[k], v), k
    # through write_artifact/read_artifact again
    path = write_artifact(tmp_path / art_name.manifest, art.provenance | {"parents": []}, art.summary, arrays)
    assert read_record(read_artifact(path, kind=art_name.kind)) == rec


def test_record_names_a_missing_array():
    import numpy as np

    from auvctl.errors import ArtifactError
    from auvctl.records import MuControllerRecord
    z = {"K_A": np.zeros((1, 1)), "K_B": np.zeros((1, 2)), "K_C": np.zeros((2, 1)), "sample_time": np.array(0.1)}
    with pytest.raises(ArtifactError, match="x.npz: expected the arrays K_D of a MuControllerRecord"):
        MuControllerRecord.from_npz(z, "x.npz")
    z["K_D"] = np.zeros((2, 2))
    assert MuControllerRecord.from_npz(z).aw_scheme is None and not MuControllerRecord.from_npz(z).has_anti_windup


def test_linearize_record_names_a_missing_array_and_documents_units():
    # Expected: the keys the linearize stage wrote before LinearizeRecord (stages/linearize.py's arrays dict);
    # a missing one is named with the file, as for the controller records.
    import numpy as np

    from auvctl.errors import ArtifactError
    from auvctl.records import RECORDS, LinearizeRecord
    assert RECORDS[contract.LINEARIZE] is LinearizeRecord
    assert set(LinearizeRecord.units()) == {
        "A", "B", "C", "D", "states", "inputs", "outputs", "A_full", "B_full", "full_states", "full_inputs",
        "x_trim", "u_trim", "poles", "mode_shapes", "detailed_modes", "omega", "sigma", "channel_gain"}
    assert all(unit and doc for unit, doc in LinearizeRecord.units().values())
    with pytest.raises(ArtifactError, match="lin.npz: expected the arrays .*x_trim.* of a LinearizeRecord"):
        LinearizeRecord.from_npz({"A": np.zeros((1, 1))}, "lin.npz")
