"""The command line, driven for real through click's CliRunner (exit codes, exact messages)."""

from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from auvctl.cli import main
from auvctl.spec import builtin_spec_path


def _all_commands(group, prefix=()):
    for name, cmd in group.commands.items():
        yield prefix + (name,), cmd
        if hasattr(cmd, "commands"):
            yield from _all_commands(cmd, prefix + (name,))


def test_every_command_has_help():
    runner = CliRunner()
    for path, cmd in _all_commands(main):
        for flag in ("-h", "--help"):
            res = runner.invoke(main, list(path) + [flag])
            assert res.exit_code == 0, (path, res.output)
            assert "Usage:" in res.output and (cmd.help or "").split("\n")[0][:20] in res.output


def test_version():
    from auvctl import __version__
    res = CliRunner().invoke(main, ["--version"])
    assert res.exit_code == 0 and res.output.strip() == f"auvctl, version {__version__}"


@pytest.fixture()
def spec_dir(tmp_path):
    """Copies of the built-in study and vehicle specs, to be broken one way at a time."""
    for name in ("study", "nps_auv2"):
        (tmp_path / f"{name}.yaml").write_text(builtin_spec_path(name).read_text())
    return tmp_path


def _edit(path: Path, fn):
    data = yaml.safe_load(path.read_text())
    fn(data)
    path.write_text(yaml.safe_dump(data, sort_keys=False))


def _run(args):
    return CliRunner().invoke(main, [str(a) for a in args])


def _assert_fails(spec_dir, message):
    out = spec_dir / "out"
    res = _run(["linearize", spec_dir / "study.yaml", "-o", out])
    assert res.exit_code == 1, res.output
    assert res.output.strip() == f"Error: {message}"
    assert "Traceback" not in res.output
    assert not out.exists()  # nothing written


def test_linearize_writes_artifacts(spec_dir):
    out = spec_dir / "out"
    res = _run(["linearize", spec_dir / "study.yaml", "-o", out])
    assert res.exit_code == 0, res.output
    assert "trim tau_X = 498.83" in res.output
    z = np.load(out / "linearize.npz")
    import control
    sys = control.ss(z["A"], z["B"], z["C"], z["D"], states=list(z["states"]),
                     inputs=list(z["inputs"]), outputs=list(z["outputs"]))
    assert sys.nstates == 9 and sys.ninputs == 8 and sys.output_labels == ["phi", "theta", "psi"]
    doc = yaml.safe_load((out / "linearize.yaml").read_text())
    prov = doc["provenance"]
    assert prov["kind"] == "linear_model" and prov["schema_version"] == 1
    assert set(prov["libraries"]) >= {"numpy", "scipy", "control", "slycot"}
    assert len(prov["spec"]["sha256"]) == 64 and prov["command"].startswith("auvctl linearize")
    assert [p.name for p in out.iterdir() if p.name.startswith(".")] == []  # no temp files left


def test_wrong_type(spec_dir):
    _edit(spec_dir / "nps_auv2.yaml", lambda d: d["body"].__setitem__("length", "long"))
    _assert_fails(spec_dir, f"{spec_dir / 'nps_auv2.yaml'}: body.length: expected a finite number > 0 and <= 1000 [m], got 'long'")


def test_missing_key(spec_dir):
    _edit(spec_dir / "study.yaml", lambda d: d["operating_point"].pop("speed"))
    _assert_fails(spec_dir, f"{spec_dir / 'study.yaml'}: operating_point.speed: expected a finite number > 0 and "
                            f"<= 50 [m/s], got nothing (key missing)")


def test_unknown_key(spec_dir):
    _edit(spec_dir / "study.yaml", lambda d: d["operating_point"].__setitem__("sped", 3.0))
    _assert_fails(spec_dir, f"{spec_dir / 'study.yaml'}: operating_point.sped: expected no such key (allowed: speed, "
                            f"attitude, current, fins, free_tau, free_fins, trim_tolerance) (unknown key: typo?)")


def test_negative_mass(spec_dir):
    _edit(spec_dir / "nps_auv2.yaml", lambda d: d["body"].__setitem__("weight", -53400.0))
    _assert_fails(spec_dir, f"{spec_dir / 'nps_auv2.yaml'}: body.weight: expected a finite number > 0 [N], got -53400.0")


def test_fin_key_path(spec_dir):
    _edit(spec_dir / "nps_auv2.yaml", lambda d: d["fins"][3].__setitem__("area", 0))
    _assert_fails(spec_dir, f"{spec_dir / 'nps_auv2.yaml'}: fins[3].area: expected a finite number > 0 [m^2], got 0")


def test_non_finite_number(spec_dir):
    text = (spec_dir / "nps_auv2.yaml").read_text().replace("water_density: 1025.0", "water_density: .nan")
    (spec_dir / "nps_auv2.yaml").write_text(text)
    _assert_fails(spec_dir, f"{spec_dir / 'nps_auv2.yaml'}: environment.water_density: expected a finite number "
                            f">= 500 and <= 2000 [kg/m^3], got nan")


def test_malformed_yaml(spec_dir):
    (spec_dir / "study.yaml").write_text("kind: study\noperating_point: [speed: 3\n")
    _assert_fails(spec_dir, f"{spec_dir / 'study.yaml'}: line 3, column 1: expected well-formed YAML, got a syntax "
                            f"error: expected ',' or ']', but got '<stream end>'")


def test_unknown_coefficient_name(spec_dir):
    _edit(spec_dir / "nps_auv2.yaml", lambda d: d["hydrodynamics"]["coefficients"].__setitem__("Zds", -0.073))
    _assert_fails(spec_dir, f"{spec_dir / 'nps_auv2.yaml'}: hydrodynamics.coefficients.Zds: expected a velocity term "
                            f"made of factors u v w p q r or |v| (control-surface terms are not hull terms: the "
                            f"fins section models them), got 'Zds'")


def test_missing_spec_file(tmp_path):
    res = _run(["linearize", tmp_path / "nope.yaml", "-o", tmp_path / "out"])
    assert res.exit_code == 1
    assert res.output.strip() == f"Error: {tmp_path / 'nope.yaml'}: (file): expected an existing YAML file, got no such file"


def test_tampered_data_and_parent_are_detected(spec_dir):
    from auvctl.artifacts import make_provenance, read_artifact, write_artifact
    from auvctl.errors import StaleArtifactError
    out = spec_dir / "out"
    assert _run(["linearize", spec_dir / "study.yaml", "-o", out]).exit_code == 0
    parent = out / "linearize.yaml"
    child = write_artifact(out / "child.yaml", make_provenance("test_child", "test", None, {}, [parent]),
                           {"x": 1})
    read_artifact(child)  # fine while nothing changed
    res = _run(["show", child])
    assert res.exit_code == 0 and "linear_model: " in res.output and "test_child" in res.output
    # tamper with the parent's manifest
    parent.write_text(parent.read_text().replace("residual_max", "residual_max ") + "\n")
    with pytest.raises(StaleArtifactError, match="its parent .*linearize.yaml \\(linear_model\\) changed"):
        read_artifact(child)
    res = _run(["show", child])
    assert res.exit_code == 1 and "changed after child.yaml was written" in res.output
    # tamper with a data file
    assert _run(["linearize", spec_dir / "study.yaml", "-o", out]).exit_code == 0
    npz = out / "linearize.npz"
    npz.write_bytes(npz.read_bytes() + b"x")
    res = _run(["show", parent])
    assert res.exit_code == 1
    assert res.output.strip() == (f"Error: {parent}: its data file {npz} changed after it was written "
                                  f"(sha256 differs); rerun the stage")


def test_check_command(spec_dir):
    res = _run(["check", spec_dir / "study.yaml"])
    assert res.exit_code == 0 and "valid study 'nps_auv2_3ms'" in res.output


def test_ci_runs_exactly_the_readme_test_command():
    root = Path(__file__).parent.parent
    readme = (root / "README.md").read_text()
    ci = [line for line in (root / ".ci" / "run").read_text().splitlines()
          if line and not line.startswith("#") and not line.startswith(("set ", "cd "))]
    assert len(ci) == 1
    assert "    " + ci[0] in readme.splitlines()
    assert "python3 -m pytest" in ci[0]


def test_every_example_spec_is_valid():
    # examples/ must stay runnable: each spec validates (with its built-in vehicle)
    from auvctl.spec import load_study
    root = Path(__file__).parent.parent / "examples"
    specs = sorted(root.glob("*/study.yaml"))
    assert len(specs) >= 3
    for spec in specs:
        study = load_study(spec)
        assert (spec.parent / "README.md").exists()
        assert study.spec["simulate"] is not None


def test_every_subpackage_ships():
    # pyproject lists the packages explicitly (templates/ and specs/ are mapped in):
    # a new subpackage that is not listed is missing from an installed copy
    import tomllib
    root = Path(__file__).parent.parent
    listed = set(tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {"auvctl"} | {"auvctl." + p.parent.name for p in (root / "auvctl").glob("*/__init__.py")}
    assert found <= listed, found - listed
