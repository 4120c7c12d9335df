"""The public Python API (auvctl.load_run, load_study from a clone, trim at a partial operating point; issue 14)."""

import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import control
import numpy as np
import pytest
import yaml

import auvctl
from auvctl.api import load_run
from auvctl.errors import ArtifactError, IntegrityError, ModelError
from auvctl.schema import SpecErrors

ROOT = Path(__file__).parent.parent


@pytest.fixture(scope="module")
def run(small_run):
    return load_run(small_run[0])


def _readme_example() -> str:
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## Python API"):]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_readme_example_runs(small_run):
    # the README's five lines, on a run folder of the default study (only the folder differs)
    code = _readme_example()
    assert len([line for line in code.splitlines() if line.strip()]) == 6  # import + five lines
    assert '"runs/nps_auv2_3ms"' in code
    ns = {}
    exec(code.replace('"runs/nps_auv2_3ms"', repr(str(small_run[0]))), ns)  # noqa: S102 - our README
    G, K, sim, mu = ns["G"], ns["K"], ns["sim"], ns["mu"]
    assert isinstance(G, control.StateSpace) and G.input_labels[0] == "delta_bow_top"
    assert K.input_labels == ["e_phi", "e_theta", "e_psi"] and K.output_labels == G.input_labels
    assert sim.status == "completed" and sim.scenario.name == "A" and "psi" in sim.metrics["channels"]
    assert mu.mu_lower_bound_peak <= mu.mu_upper_bound_peak * (1 + 1e-9)


def test_public_names_are_lazy():
    assert {"load_run", "load_study", "trim", "build_model", "export_controller"} <= set(dir(auvctl))
    # `import auvctl` alone loads none of the numerical libraries (a fresh interpreter is the reference)
    code = ("import sys, auvctl; print(','.join(m for m in ('numpy', 'control', 'matplotlib', 'numba') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "", out.stderr
    with pytest.raises(AttributeError, match="no attribute 'load_runs'"):
        auvctl.load_runs  # noqa: B018


def test_plant_has_the_artifacts_matrices_and_names(run):
    z = np.load(run.folder / "linearize.npz")
    G = run.plant()
    # expected: linearize.npz itself (the README's old one-liner dropped the names)
    for m in "ABCD":
        assert np.array_equal(getattr(G, m), z[m])
    assert G.state_labels == [str(s) for s in z["states"]] == ["phi", "theta", "psi", "u", "v", "w", "p", "q", "r"]
    assert G.output_labels == ["phi", "theta", "psi"] and len(G.input_labels) == 8
    F = run.plant(full=True)
    assert F.nstates == 12 and F.ninputs == 20 and np.array_equal(F.A, z["A_full"])
    assert F.state_labels[:3] == ["x", "y", "z"] and F.input_labels[-1] == "wc_dot"
    op = run.operating_point()
    assert op.state("u") == 3.0 and op.input("tau_X") == pytest.approx(float(z["u_trim"][8]), rel=0)


def test_controllers(run):
    z = np.load(run.folder / "design_mu.npz")
    K = run.controller("mu")
    assert np.array_equal(K.A, z["K_A"]) and K.dt == 0
    Kd = run.controller("mu", discrete=True)
    # the sampled controller the simulator runs: model recovery anti-windup, 8 extra inputs u_sat - u
    assert Kd.dt == float(z["sample_time"]) and Kd.ninputs == 3 + 8 and Kd.input_labels[3].startswith("aw_")
    assert np.array_equal(Kd.A, z["aw_Ak"]) and np.array_equal(Kd.B[:, 3:], z["aw_L"])
    lqr = run.controller("lqr")
    zl = np.load(run.folder / "design_lqr.npz")
    assert np.array_equal(lqr.A, zl["Kc_A"]) and lqr.output_labels == K.output_labels
    smc = run.controller("smc")
    zs = np.load(run.folder / "design_smc.npz")
    assert np.array_equal(smc.G, zs["law_G"]) and smc.rho == float(zs["law_rho"])
    assert np.array_equal(smc.estimator["M"], zs["estd_M"]) and smc.estimator["dt"] == float(zs["estd_dt"])
    # the small-signal equivalent of analyze stabilises the linear plant (design smc verified its linear part)
    Ks = smc.linearized()
    cl = control.feedback(run.plant() * Ks, np.eye(3))
    assert np.max(cl.poles().real) < 0 and Ks.input_labels == ["e_phi", "e_theta", "e_psi"]
    with pytest.raises(ArtifactError, match="expected one of mu, smc, lqr, got 'pid'"):
        run.controller("pid")


def test_simulate_is_the_simulate_stage(small_run, tmp_path):
    # expected: the time series the simulate stage writes for the same scenario (one short scenario)
    folder, spec = small_run
    data = yaml.safe_load(spec.read_text())
    data["simulate"]["scenarios"] = [{"name": "short", "duration": 3.0, "noise_power": 1e-8, "seed": 2,
                                      "references": {"psi": {"kind": "ramp", "start": 0.5, "rate": 0.1,
                                                             "amplitude": 0.1}}}]
    data["simulate"]["controllers"] = ["mu", "smc"]
    spec2 = spec.parent / "study_short.yaml"
    spec2.write_text(yaml.safe_dump(data, sort_keys=False))
    out = tmp_path / "run"
    shutil.copytree(folder, out)
    from auvctl.spec import load_study
    from auvctl.stages import simulate
    simulate.run(load_study(spec2), out)
    r = load_run(out, spec2)
    z = np.load(out / "simulate.npz")
    for name in ("mu", "smc"):
        sim = r.simulate("short", name)
        for sig in ("t", "x", "fins", "commands", "measurements"):
            assert np.array_equal(getattr(sim.result, sig), z[f"short.{name}.{sig}"]), (name, sig)
        stage = yaml.safe_load((out / "simulate.yaml").read_text())["summary"]["cases"]["short"][name]
        assert sim.metrics["channels"]["psi"]["iae"] == pytest.approx(stage["channels"]["psi"]["iae"], rel=1e-12)
        lin = r.simulate("short", name, linear=True)
        assert np.array_equal(lin.result.x, z[f"short.{name}.linear.x"])
    # a scenario given as a mapping is validated like the spec (the key named, every error at once)
    with pytest.raises(SpecErrors, match=r"scenario\.references\.psi\.rate: expected a value"):
        r.simulate({"name": "bad", "duration": 1.0, "references": {"psi": {"kind": "ramp", "start": 0.0}}}, "mu")
    with pytest.raises(ArtifactError, match="has no scenario 'Z'"):
        r.simulate("Z", "mu")


def test_mu_is_the_design_verification(run):
    z = np.load(run.folder / "design_mu.npz")
    summary = run.artifact("design mu").summary["mu_true_plant"]
    m = run.mu("mu", omega=z["mu_omega"])
    # expected: design mu's own verification of the same loop and blocks on the same grid (then refined)
    assert m.mu_upper_bound_peak == pytest.approx(summary["mu_upper_bound_peak"], rel=1e-6)
    assert m.mu_lower_bound_peak == pytest.approx(summary["mu_lower_bound_peak"], rel=1e-6)
    assert np.all(m.mu_lower_bound <= m.mu_upper_bound * (1 + 1e-9))
    assert m.robust_performance_achieved == (summary["mu_upper_bound_peak"] < 1)


def test_artifacts_are_verified_and_missing_ones_named(small_run, tmp_path):
    folder = small_run[0]
    r = load_run(folder)
    assert set(r.artifacts) == {"linearize", "design smc", "design mu", "design lqr"}
    with pytest.raises(ArtifactError, match=r"no linearize.yaml: run `auvctl linearize` first"):
        load_run(tmp_path)
    partial = tmp_path / "partial"
    partial.mkdir()
    for f in ("linearize.yaml", "linearize.npz", "design_smc.yaml", "design_smc.npz"):
        shutil.copy(folder / f, partial / f)
    p = load_run(partial)
    with pytest.raises(ArtifactError, match=r"no design_mu.yaml: run `auvctl design mu` first"):
        p.controller("mu")
    with pytest.raises(ArtifactError, match=r"no analyze.yaml: run `auvctl analyze` first"):
        p.artifact("analyze")
    # edited data are refused on read
    z = dict(np.load(partial / "design_smc.npz"))
    z["law_G"] = z["law_G"] * 1.001
    np.savez(partial / "design_smc.npz", **z)
    with pytest.raises(IntegrityError, match="design_smc.npz changed after it was written"):
        load_run(partial).controller("smc")


def test_trim_accepts_a_partial_operating_point(study, nps):
    from auvctl.linearize import OPERATING_POINT_DEFAULTS
    from auvctl.spec import _OPERATING_POINT
    from auvctl import schema
    # the defaults are the spec's (the study schema fills in the same values)
    filled = schema.validate(_OPERATING_POINT, {"speed": 3.0}, "x", "operating_point")
    assert {k: filled[k] for k in OPERATING_POINT_DEFAULTS} == {
        k: list(v) if isinstance(v, tuple) else v for k, v in OPERATING_POINT_DEFAULTS.items()}
    # expected: the trim of the default study's full operating point (speed 3 m/s, all else default)
    a = auvctl.trim(nps, {"speed": 3.0})
    b = auvctl.trim(nps, study.spec["operating_point"])
    assert np.array_equal(a.u, b.u) and a.free == ("tau_X",)
    with pytest.raises(ModelError, match=r"unknown key 'sped' \(did you mean 'speed'\?\)"):
        auvctl.trim(nps, {"sped": 3.0})
    with pytest.raises(ModelError, match=r"fins.rudder: expected a fin of the model"):
        auvctl.trim(nps, {"speed": 3.0, "fins": {"rudder": 0.1}})
    with pytest.raises(ModelError, match=r"speed: expected a finite number > 0"):
        auvctl.trim(nps, {"speed": float("nan")})


# --- built-in specs from a clone and from a wheel -----------------------------------------------------

#: run in a fresh interpreter: drop the editable-install finder (this clone, or another tree, may be
#: installed in editable mode), import auvctl from the folder given, load built-in specs by name
_CLONE = """
import sys
sys.meta_path[:] = [f for f in sys.meta_path if "__editable__" not in getattr(f, "__module__", "")
                    and "__editable__" not in repr(f)]
sys.path_hooks[:] = [h for h in sys.path_hooks if "__editable__" not in getattr(h, "__module__", "")]
sys.path.insert(0, sys.argv[1])
import auvctl
print(auvctl.__file__)
for name in ("study", "study_actuator_aware", "remus100_study"):
    print(auvctl.load_study(name).path)
from auvctl.report.render import environment
env = environment(); env.get_template("report.html.j2"); print(env.loader._root())
"""


@pytest.mark.parametrize("cwd", ["clone", "elsewhere"])
def test_load_study_from_a_clone(tmp_path, cwd):
    # issue 14: from the clone, load_study('study') raised ModuleNotFoundError (auvctl.specs exists only
    # in a wheel); the clone's own specs/ must be found, whatever else is installed
    out = subprocess.run([sys.executable, "-c", _CLONE, str(ROOT)], capture_output=True, text=True,
                         timeout=120, cwd=ROOT if cwd == "clone" else tmp_path)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert Path(lines[0]).resolve() == (ROOT / "auvctl" / "__init__.py").resolve()
    assert [Path(p).resolve() for p in lines[1:4]] == [(ROOT / "specs" / f"{n}.yaml").resolve() for n in (
        "study", "study_actuator_aware", "remus100_study")]
    # the report's templates the same way (the clone's templates/, not another tree's)
    assert Path(lines[4]).resolve() == (ROOT / "templates").resolve()


def test_the_specs_ship_in_the_wheel():
    # a wheel maps specs/ into the package auvctl.specs with every YAML file as package data
    # (building a wheel in a fresh venv is too slow for a test; this is what setuptools reads)
    tool = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert "auvctl.specs" in tool["packages"] and tool["package-dir"]["auvctl.specs"] == "specs"
    patterns = tool["package-data"]["auvctl.specs"]
    assert all(any(Path(f).match(p) for p in patterns) for f in (ROOT / "specs").glob("*.yaml"))
    assert (ROOT / "specs" / "__init__.py").is_file()
