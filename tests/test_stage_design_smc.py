"""Stage design smc on the default study (CLI end to end, verification, spec errors)."""

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from auvctl.cli import main
from auvctl.spec import builtin_spec_path


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("smc")
    for name in ("study", "nps_auv2"):
        (d / f"{name}.yaml").write_text(builtin_spec_path(name).read_text())
    res = CliRunner().invoke(main, ["linearize", str(d / "study.yaml"), "-o", str(d / "out")])
    assert res.exit_code == 0, res.output
    return d


def test_design_smc_stage(run_dir):
    res = CliRunner().invoke(main, ["design", "smc", str(run_dir / "study.yaml"), "-o", str(run_dir / "out")])
    assert res.exit_code == 0, res.output
    doc = yaml.safe_load((run_dir / "out" / "design_smc.yaml").read_text())
    s = doc["summary"]
    assert doc["provenance"]["parents"][0]["kind"] == "linear_model"
    assert all(v is True for k, v in s["verification"].items() if k != "separation_mismatch")
    # quadratic minimisation with Q = diag(100 x3, 1 x6): the attitude weight over the
    # unit weight of the virtual inputs puts three sliding poles near -sqrt(100) = -10
    # (scalar LQR closed form sqrt(q11/q22) for an integrator chain x1' = x2).
    sliding = sorted(p[0] for p in s["sliding_poles"])
    assert len(sliding) == 9 - 5  # 9 states minus rank(B) = 5 virtual inputs
    assert sliding[0] == pytest.approx(-10.0, abs=0.1)
    # Kalman estimator: W/V = 100/0.1 on the measured angles gives three poles at
    # -sqrt(1000) = -31.6 (scalar Kalman-Bucy closed form for y = x, x' = w)
    est = sorted(p["re"] for p in s["estimator"]["continuous_poles"])
    assert est[:3] == pytest.approx([-np.sqrt(1000.0)] * 3, rel=2e-3)
    z = np.load(run_dir / "out" / "design_smc.npz")
    # the law gain reproduces u = T L e + rho T N e / (||M e|| + delta) for a random error
    e = np.random.default_rng(1).normal(size=9) * 1e-2
    G, T = z["law_G"], z["T_alloc"]
    m = T.shape[0]
    y = G @ e
    u = y[:m] + z["rho"] * y[m:2 * m] / (np.linalg.norm(y[2 * m:]) + z["delta"])
    u_ref = T @ (z["L"] @ e) + z["rho"] * T @ (z["N"] @ e) / (np.linalg.norm(z["M"] @ e) + z["delta"])
    assert np.allclose(u, u_ref)


def _edit_and_run(run_dir, fn):
    data = yaml.safe_load((run_dir / "study.yaml").read_text())
    data.setdefault("design_smc", {})
    fn(data["design_smc"])
    bad = run_dir / "bad.yaml"
    bad.write_text(yaml.safe_dump(data))
    return CliRunner().invoke(main, ["design", "smc", str(bad), "-o", str(run_dir / "out")])


def test_bad_rho_names_the_key(run_dir):
    res = _edit_and_run(run_dir, lambda d: d.__setitem__("rho", -1.0))
    assert res.exit_code == 1
    assert res.output.strip() == (f"Error: {run_dir / 'bad.yaml'}: design_smc.rho: expected a finite number > 0 "
                                  f"[rad], got -1.0")


def test_wrong_Q_length(run_dir):
    res = _edit_and_run(run_dir, lambda d: d.__setitem__("Q_diagonal", [1.0, 2.0]))
    assert res.exit_code == 1
    assert res.output.strip().startswith(f"Error: {run_dir / 'bad.yaml'}: design_smc.Q_diagonal: expected 9 values")


def test_negative_Q_is_refused(run_dir):
    res = _edit_and_run(run_dir, lambda d: d.__setitem__("Q_diagonal", [100, 100, 100, 1, 1, 1, 1, 1, -1]))
    assert res.exit_code == 1 and "design_smc.Q_diagonal" in res.output and "Traceback" not in res.output


def test_rank_deficient_without_allocation(run_dir):
    res = _edit_and_run(run_dir, lambda d: d.__setitem__("allocation", "fins"))
    assert res.exit_code == 1
    assert "rank" in res.output and "design_smc.allocation" in res.output


def test_integral_action_stage(run_dir):
    # design_smc.integral_action on the default study: the augmented design (3 integrators of
    # the attitude error) passes the stage's verification, augmented loop included
    def enable(d):
        d["integral_action"] = {"enabled": True, "Q_diagonal": [4.0, 4.0, 4.0]}
    res = _edit_and_run(run_dir, enable)
    assert res.exit_code == 0, res.output
    s = yaml.safe_load((run_dir / "out" / "design_smc.yaml").read_text())["summary"]
    assert all(v is True for k, v in s["verification"].items() if k != "separation_mismatch")
    assert s["verification"]["separation_mismatch"] < 1e-5
    assert s["n_states"] == 9  # the plant's (the estimator's) states; the law adds the integrators
    assert s["n_integrators"] == 3 and s["integral_action"]["augmented_states"][:3] == [
        "int_phi", "int_theta", "int_psi"]
    # 12 augmented states minus 5 virtual inputs; q_I = 100 * 0.2^2 puts three at -0.2 (the
    # rule of auvctl.design.smc_integral.integral_weight, scalar LQR closed form -sqrt(q_I/q))
    sliding = sorted(p[0] for p in s["sliding_poles"])
    assert len(sliding) == 7
    assert sliding[3:6] == pytest.approx([-0.2] * 3, rel=1e-3)
    z = np.load(run_dir / "out" / "design_smc.npz")
    assert int(z["law_n_integrators"]) == 3 and z["law_G"].shape == (8 + 8 + 5, 12)
    assert z["law_F"].shape == (8, 9) and z["K_integral"].shape == (8, 3)
    # the sampled loop (discrete estimator, Euler integrators, small-signal law) is stable
    assert s["sampled_loop_max_abs_eigenvalue"] < 1.0


def test_integral_action_errors_name_the_key(run_dir):
    res = _edit_and_run(run_dir, lambda d: d.__setitem__("integral_action", {"enabled": True,
                                                                             "Q_diagonal": [1.0, 2.0]}))
    assert res.exit_code == 1
    assert res.output.strip().startswith(f"Error: {run_dir / 'bad.yaml'}: design_smc.integral_action.Q_diagonal: "
                                         f"expected 3 values (one integrator per output of linearize.outputs")

    def no_layer(d):
        d["integral_action"] = {"enabled": True}
        d["delta"] = 0.0
    res = _edit_and_run(run_dir, no_layer)
    assert res.exit_code == 1
    assert "design_smc.delta must be > 0 with integral action" in res.output and "Traceback" not in res.output


def test_spec_reference_is_current():
    # docs/spec-reference.md is generated from the schemas: regenerate it when they change
    from pathlib import Path
    doc = (Path(__file__).parent.parent / "docs" / "spec-reference.md").read_text()
    res = CliRunner().invoke(main, ["spec-reference"])
    assert res.exit_code == 0
    assert res.output in doc
