"""Shared fixtures: the default study, its vehicle model and trim (built once per session)."""

import pytest

from auvctl.linearize import jacobians, trim
from auvctl.spec import load_study
from auvctl.vehicle.model import build_model


@pytest.fixture(scope="session")
def study():
    return load_study("study")


@pytest.fixture(scope="session")
def nps(study):
    return build_model(study.vehicle)


@pytest.fixture(scope="session")
def nps_trim(study, nps):
    return trim(nps, study.spec["operating_point"])


@pytest.fixture(scope="session")
def nps_jacobians(nps, nps_trim):
    return jacobians(nps, nps_trim.x, nps_trim.u)


@pytest.fixture(scope="session")
def small_run(tmp_path_factory):
    """A run folder of the default study with a short mu design (one D-K iteration): linearize,
    design smc, design mu, design lqr (no analyze, simulate: the API computes what it needs).
    Returns (folder, study path). Used by test_api.py and test_export.py."""
    import yaml

    from auvctl.pipeline import run_pipeline
    from auvctl.spec import builtin_spec_path
    d = tmp_path_factory.mktemp("small_run")
    (d / "nps_auv2.yaml").write_text(builtin_spec_path("nps_auv2").read_text())
    data = yaml.safe_load(builtin_spec_path("study").read_text())
    data["design_mu"] = {"frequency": {"min": 1e-3, "max": 1e3, "points": 30}, "max_iterations": 1,
                         "verification_points": 40}
    data.pop("campaign", None)
    data.pop("variants", None)  # the default study's fin_aware variant would double the run
    data["simulate"]["range_search"] = None
    (d / "study.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    out = d / "out"
    run_pipeline(load_study(d / "study.yaml"), out, only=["linearize", "design smc", "design mu", "design lqr"])
    return out, d / "study.yaml"
