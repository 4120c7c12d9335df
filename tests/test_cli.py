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
                            f"attitude, current, fins, free_tau, free_fins, trim_tolerance) (unknown key: did you mean 'speed'?)")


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
    # the problem text is PyYAML's: libyaml's loader (used when present) words it differently
    import yaml
    (spec_dir / "study.yaml").write_text("kind: study\noperating_point: [speed: 3\n")
    problem = ("did not find expected ',' or ']'" if hasattr(yaml, "CSafeLoader")
               else "expected ',' or ']', but got '<stream end>'")
    _assert_fails(spec_dir, f"{spec_dir / 'study.yaml'}: line 3, column 1: expected well-formed YAML, got a syntax "
                            f"error: {problem}")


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


# --- bad input: paths, bounds, every error at once (issue 11) ------------------------------------


def _check(spec_dir, *extra):
    # `check` puts FILE:LINE in front of each error that has a line (tests/test_cli_check.py tests the
    # lines); these tests are about the messages, so the line numbers are taken out
    import re
    from types import SimpleNamespace
    res = _run(["check", spec_dir / "study.yaml", *extra])
    return SimpleNamespace(exit_code=res.exit_code, output=re.sub(r"(\.yaml):\d+: ", r"\1: ", res.output))


@pytest.mark.parametrize("name", ["../../escaped", "/tmp/abs", "..", ".hidden", "a/b", "x" * 65])
def test_study_name_must_be_a_slug(spec_dir, name):
    # the name is the default output folder runs/<name>: a path must not escape runs/
    _edit(spec_dir / "study.yaml", lambda d: d.__setitem__("name", name))
    res = _check(spec_dir)
    assert res.exit_code == 1 and "Traceback" not in res.output
    assert f"{spec_dir / 'study.yaml'}: name: expected a text string of 1 to 64 characters" in res.output


def test_default_output_folder_stays_in_runs(spec_dir, tmp_path, monkeypatch):
    # runs/<name> may itself be a symbolic link out of runs/: the resolved folder is checked
    monkeypatch.chdir(tmp_path)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (tmp_path / "runs").mkdir()
    (tmp_path / "runs" / "nps_auv2_3ms").symlink_to(elsewhere)
    res = _run(["linearize", spec_dir / "study.yaml"])
    assert res.exit_code == 1 and "Traceback" not in res.output
    assert res.output.startswith(f"Error: {spec_dir / 'study.yaml'}: name: expected a study name whose output "
                                 f"folder stays inside {(tmp_path / 'runs').resolve()}")
    assert list(elsewhere.iterdir()) == []


def test_vehicle_outside_the_study_folder_is_refused_and_not_echoed(spec_dir, tmp_path_factory):
    other = tmp_path_factory.mktemp("other")
    secret = other / "secret.txt"  # a one-line file parses as a YAML text
    secret.write_text("root:x:0:0:SECRET-TOKEN-4711:/root:/bin/bash\n")
    link = spec_dir / "vehicle_link.yaml"
    link.symlink_to(secret)
    for target in (str(secret), "vehicle_link.yaml", "../" + other.name + "/secret.txt"):
        _edit(spec_dir / "study.yaml", lambda d: d.__setitem__("vehicle", target))
        res = _check(spec_dir)
        assert res.exit_code == 1 and "SECRET-TOKEN" not in res.output and "Traceback" not in res.output
        assert f"{spec_dir / 'study.yaml'}: vehicle: expected a vehicle spec inside the study's folder" in res.output
    # with the explicit option the file is read, and still not echoed (the document is a text, not a mapping)
    res = _check(spec_dir, "--allow-external-vehicle")
    assert res.exit_code == 1 and "SECRET-TOKEN" not in res.output
    assert res.output.strip() == (f"Error: {secret}: (document): expected a YAML mapping at the top level, got a text "
                                  f"string ({len(secret.read_text().strip())} characters)")


def test_external_vehicle_with_the_option(spec_dir, tmp_path_factory):
    outside = tmp_path_factory.mktemp("outside")
    (spec_dir / "nps_auv2.yaml").rename(outside / "nps_auv2.yaml")
    _edit(spec_dir / "study.yaml", lambda d: d.__setitem__("vehicle", str(outside / "nps_auv2.yaml")))
    assert _check(spec_dir).exit_code == 1
    res = _check(spec_dir, "--allow-external-vehicle")
    assert res.exit_code == 0, res.output
    assert f"from {outside / 'nps_auv2.yaml'}" in res.output


def test_devices_fifos_and_large_files_are_not_read(spec_dir):
    import os
    os.mkfifo(spec_dir / "fifo.yaml")
    big = spec_dir / "big.yaml"
    big.write_text("kind: vehicle\n" + "# padding\n" * 110_000)  # 1.1 MB > the 1 MiB cap
    cases = {"/dev/zero": "expected a regular file, got a character device",
             "fifo.yaml": "expected a regular file, got a fifo (named pipe)",
             "big.yaml": f"expected a spec file of at most 1048576 bytes (1 MiB), got {big.stat().st_size} bytes"}
    for vehicle, message in cases.items():
        _edit(spec_dir / "study.yaml", lambda d: d.__setitem__("vehicle", vehicle))
        res = _check(spec_dir, "--allow-external-vehicle")  # returns at once: nothing is read
        assert res.exit_code == 1 and message in res.output, res.output


def test_deep_nesting_is_an_error_not_a_recursion_error(spec_dir):
    (spec_dir / "study.yaml").write_text("kind: study\nx: " + "[" * 5000 + "]" * 5000 + "\n")
    res = _check(spec_dir)
    assert res.exit_code == 1
    assert res.output.strip() == (f"Error: {spec_dir / 'study.yaml'}: (document): expected YAML collections nested "
                                  f"at most 32 deep, got deeper nesting")


@pytest.mark.parametrize("edit, message", [
    (lambda d: d.__setitem__("design_mu", {"d_order": True}),
     "design_mu.d_order: expected one of 'auto', 0, 1, 2, 3, 4, got True (boolean)"),
    (lambda d: d.__setitem__("schema_version", True), "schema_version: expected one of 1, got True (boolean)"),
    (lambda d: d["design_smc"].__setitem__("sample_time", 1e-9),
     "design_smc.sample_time: expected a finite number >= 0.0001 [s], got 1e-09"),
    (lambda d: d["simulate"]["scenarios"][0]["references"]["psi"].__setitem__("start", 1e300),
     "simulate.scenarios[0].references.psi.start: expected a finite number <= 1e+06 [s], got 1e+300"),
    (lambda d: d["simulate"]["scenarios"][0].__setitem__("duration", 1e9),
     "simulate.scenarios[0].duration: expected a finite number <= 1e+06 [s], got 1000000000.0"),
])
def test_bounds_and_types(spec_dir, edit, message):
    _edit(spec_dir / "study.yaml", edit)
    res = _check(spec_dir)
    assert res.exit_code == 1 and res.output.strip() == f"Error: {spec_dir / 'study.yaml'}: {message}"


def test_fin_position_is_bounded(spec_dir):
    _edit(spec_dir / "nps_auv2.yaml", lambda d: d["fins"][0]["position"].__setitem__(0, 1e300))
    res = _check(spec_dir)
    assert res.exit_code == 1
    assert res.output.strip() == (f"Error: {spec_dir / 'nps_auv2.yaml'}: fins[0].position[0]: expected a finite "
                                  f"number <= 100 [m], got 1e+300")


def test_memory_estimate_is_checked_before_allocation(spec_dir):
    # 1e5 s at the smallest sample time 1e-4 s = 1e9 samples: 8 (N+1)(46 + 2*8 + 9) bytes = 529 GiB for smc
    # alone (auvctl.limits.run_memory_bytes), far above the 2 GiB limit; nothing is allocated
    def edit(d):
        d["simulate"]["scenarios"][0]["duration"] = 1e5
        d["design_smc"]["sample_time"] = 1e-4
    _edit(spec_dir / "study.yaml", edit)
    res = _check(spec_dir)
    assert res.exit_code == 1
    lines = res.output.strip().splitlines()
    assert lines[0] == "Error: 2 errors in the spec:"  # the simulate stage, and the campaign of the same runs
    assert lines[1].startswith(f"  {spec_dir / 'study.yaml'}: simulate.scenarios[0].duration: expected a simulate "
                               f"stage of at most 2 GiB estimated memory and 4 h estimated CPU time")
    assert lines[2].startswith(f"  {spec_dir / 'study.yaml'}: campaign.samples: expected a campaign of at most "
                               f"2 GiB estimated memory and 30 days estimated CPU time")
    from auvctl.limits import run_memory_bytes
    assert run_memory_bytes(10**9, 8, 9) / 2**30 == pytest.approx(529.0, rel=1e-3)


def test_campaign_samples_on_the_command_line_are_bounded(spec_dir):
    # the spec caps campaign.samples at 10 000 000: -n has the same cap, checked before any work
    res = _run(["campaign", spec_dir / "study.yaml", "-n", "1000000000", "-o", spec_dir / "out"])
    assert res.exit_code == 1
    assert res.output.strip() == (f"Error: {spec_dir / 'study.yaml'}: --samples: expected an integer >= 1 and "
                                  f"<= 10000000, got 1000000000")
    assert not (spec_dir / "out").exists()


def test_check_reports_every_error_at_once(spec_dir):
    # each of these passed `check` and failed later in design smc / simulate (finding 15)
    def edit(d):
        d["design_smc"]["Q_diagonal"] = [-1.0, 1, 1, 1, 1, 1]
        d["design_smc"]["sample_time"] = 1e300
        d["design_smc"]["estimator"]["V_diagonal"] = [0.1, 0.1]
        d["linearize"]["outputs"] = ["phi", "theta", "x"]
        d["simulate"]["scenarios"][0]["perturbations"] = {"Kpdot": {"scale": 2.0}}
    _edit(spec_dir / "study.yaml", edit)
    res = _check(spec_dir)
    f = spec_dir / "study.yaml"
    assert res.exit_code == 1 and "Traceback" not in res.output
    assert res.output.strip().splitlines() == [
        "Error: 6 errors in the spec:",
        f"  {f}: design_smc.Q_diagonal[0]: expected a finite number >= 0 [mixed], got -1.0",
        f"  {f}: design_smc.sample_time: expected a finite number <= 1 [s], got 1e+300",
        f"  {f}: linearize.outputs[2]: expected one of linearize.states: phi, theta, psi, u, v, w, p, q, r, got 'x'",
        f"  {f}: design_smc.Q_diagonal: expected 9 values (one per state of linearize.states: phi, theta, psi, u, "
        f"v, w, p, q, r), got 6 values",
        f"  {f}: design_smc.estimator.V_diagonal: expected 3 values (one per output of linearize.outputs: phi, "
        f"theta, x), got 2 values",
        f"  {f}: simulate.scenarios[0].perturbations.Kpdot: expected a hull velocity-term coefficient of the "
        f"vehicle spec (not an added-mass term), got 'Kpdot'"]


def test_summary_prints_non_finite_values(spec_dir, capsys):
    # a diverged run has NaN metrics; the artifact stores them as 'nan'/'inf' strings (artifacts.to_plain),
    # and the summary must print them rather than crash after the artifact is written
    from auvctl.artifacts import make_provenance, read_artifact, write_artifact
    from auvctl.cli import _print_simulation_summary
    nan, inf = float("nan"), float("inf")
    ch = {"iae": nan, "peak_error": inf, "overshoot_pct": nan}
    summary = {"cases": {"D": {"smc": {"status": "diverged", "channels": {"phi": ch, "theta": ch, "psi": ch},
                                       "fins": {"angle_limit_fraction": nan, "rate_limit_fraction": inf,
                                                "max_reversals_per_s": nan}}}},
               "range_search": {"results": {"smc": {"largest_passing_amplitude_rad": nan,
                                                    "smallest_failing_amplitude_rad": inf}}}}
    path = write_artifact(spec_dir / "simulate.yaml", make_provenance("simulation", "test", None, {}), summary)
    stored = read_artifact(path).summary
    assert stored["cases"]["D"]["smc"]["channels"]["phi"]["iae"] == "nan"  # the stored form
    _print_simulation_summary(stored)
    out = capsys.readouterr().out.splitlines()
    # columns: IAE phi, theta, psi, IAE sum, linear IAE sum (none), overshoot, linear overshoot, angle, rate lim
    assert out[1].split() == ["D", "smc", "diverged"] + ["nan"] * 4 + ["-", "nan%", "-", "nan%", "inf%"]
    assert out[3] == "working range (smc): tracks nan rad, fails at inf rad"


def test_show_a_folder_a_data_file_and_a_malformed_manifest(spec_dir):
    out = spec_dir / "out"
    assert _run(["linearize", spec_dir / "study.yaml", "-o", out]).exit_code == 0
    for target in (out, out / "linearize.npz"):
        res = _run(["show", target])
        assert res.exit_code == 0, res.output
        assert res.output.startswith(f"{out / 'linearize.yaml'}: linear_model (schema 1)")
    manifest = out / "linearize.yaml"
    text = manifest.read_text()
    manifest.write_text(text.replace("  parents: []", "  parents: hello"))
    assert "parents: hello" in manifest.read_text()
    for target in (manifest, out / "linearize.npz"):
        res = _run(["show", target])
        assert res.exit_code == 1
        assert res.output.strip() == (f"Error: {manifest}: malformed artifact manifest: provenance.parents: expected "
                                      f"a list of mappings with path and sha256 (text)")
    res = _run(["show", spec_dir])  # a folder without any manifest
    assert res.exit_code == 1 and "a folder with no artifact manifest" in res.output


def test_analysis_frequency_from_the_spec(spec_dir):
    # design_mu.analysis_frequency is the analyze stage's grid [rad/s]; its default is the grid the
    # stage used before it was a spec key (1e-4..1e4 rad/s, 400 log-spaced points), and design mu's
    # final mu checks span it together with design_mu.frequency
    from auvctl.spec import load_study
    from auvctl.stages import design_mu
    cfg = load_study(spec_dir / "study.yaml").spec["design_mu"]
    np.testing.assert_array_equal(design_mu.analysis_grid(cfg), np.logspace(-4, 4, 400))
    assert design_mu.verification_range(cfg) == (1e-4, 1e4)
    cfg = dict(cfg, analysis_frequency={"min": 1e-6, "max": 10.0, "points": 50})
    assert design_mu.verification_range(cfg) == (1e-6, cfg["frequency"]["max"])
    _edit(spec_dir / "study.yaml", lambda d: d.setdefault("design_mu", {}).__setitem__(
        "analysis_frequency", {"min": 10.0, "max": 1.0, "points": 100}))
    res = _check(spec_dir)
    assert res.exit_code == 1 and "Traceback" not in res.output
    assert (f"{spec_dir / 'study.yaml'}: design_mu.analysis_frequency.max: expected > "
            f"design_mu.analysis_frequency.min = 10.0") in res.output, res.output
