"""`auvctl check`: every error with FILE:LINE, did-you-mean, the degrees hint, plausibility warnings, --strict, -q.

Expected line numbers come from the text of the file itself (the line on which the key is
written, found by searching the text), not from the YAML parser the command uses.
"""

from pathlib import Path

import pytest
from click.testing import CliRunner

from auvctl.cli import main
from auvctl.spec import builtin_spec_path
from auvctl.spec_check import key_lines, line_of


@pytest.fixture()
def spec_dir(tmp_path):
    for name in ("study", "nps_auv2"):
        (tmp_path / f"{name}.yaml").write_text(builtin_spec_path(name).read_text())
    return tmp_path


def _replace(path: Path, old: str, new: str) -> int:
    """Replace the one line containing ``old``; return its 1-based line number."""
    lines = path.read_text().splitlines()
    hits = [i for i, line in enumerate(lines) if old in line]
    assert len(hits) == 1, (old, hits)
    lines[hits[0]] = lines[hits[0]].replace(old, new)
    path.write_text("\n".join(lines) + "\n")
    return hits[0] + 1


def _run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def test_every_error_with_its_line_and_did_you_mean(spec_dir):
    f = spec_dir / "study.yaml"
    typo = _replace(f, "  speed: 3.0", "  sped: 3.0")
    attitude = _replace(f, "attitude: [0.0, 0.0, 0.0]", "attitude: [0.0, 10.0, 0.0]")
    rho = _replace(f, "  rho: 0.3", "  rhoo: 0.3")
    op = _replace(f, "operating_point:", "operating_point:")  # the parent of the missing key
    res = _run("check", f)
    assert res.exit_code == 1 and "Traceback" not in res.output
    assert res.output.strip().splitlines() == [
        "Error: 4 errors in the spec:",
        f"  {f}:{typo}: operating_point.sped: expected no such key (allowed: speed, attitude, current, fins, "
        f"free_tau, free_fins, trim_tolerance) (unknown key: did you mean 'speed'?)",
        # a missing key is reported on the line of its parent
        f"  {f}:{op}: operating_point.speed: expected a finite number > 0 and <= 50 [m/s], got nothing (key missing)",
        # 10 rad is out of range; as degrees it would be plausible
        f"  {f}:{attitude}: operating_point.attitude[1]: expected a finite number <= 3.1416 [rad], got 10.0 "
        f"(degrees meant? the unit is rad)",
        f"  {f}:{rho}: design_smc.rhoo: expected no such key (allowed: allocation, allocation_matrix, "
        f"virtual_input_names, rank_tolerance, surface, Q_diagonal, sliding_poles, phi_lambda, rho, delta, "
        f"feedforward, sample_time, estimator, integral_action, uncertainty) (unknown key: did you mean 'rho'?)"]


def test_an_unknown_key_far_from_every_allowed_one_has_no_suggestion(spec_dir):
    f = spec_dir / "study.yaml"
    line = _replace(f, "  speed: 3.0", "  speed: 3.0\n  zzzzzz: 1")
    res = _run("check", f)
    assert res.exit_code == 1
    assert res.output.strip() == (f"Error: {f}:{line + 1}: operating_point.zzzzzz: expected no such key (allowed: "
                                  f"speed, attitude, current, fins, free_tau, free_fins, trim_tolerance) "
                                  f"(unknown key: typo?)")


def test_vehicle_errors_carry_the_vehicle_file_line(spec_dir):
    v = spec_dir / "nps_auv2.yaml"
    line = _replace(v, "Ixx: 2038.0", "Ixx: -1.0")
    res = _run("check", spec_dir / "study.yaml")
    assert res.exit_code == 1
    assert res.output.strip() == (f"Error: {v}:{line}: body.inertia.Ixx: expected a finite number > 0 [kg m^2], "
                                  f"got -1.0")


def test_cross_field_errors_are_located_too(spec_dir):
    # a cross-field check of load_study (what design smc would refuse later) names its key, and check its line
    f = spec_dir / "study.yaml"
    text = f.read_text().splitlines()
    first = next(i for i, t in enumerate(text) if "V_diagonal: [0.1, 0.1, 0.1]" in t)
    text[first] = text[first].replace("[0.1, 0.1, 0.1]", "[0.1, 0.1]")
    f.write_text("\n".join(text) + "\n")
    res = _run("check", f)
    assert res.exit_code == 1
    assert res.output.strip() == (f"Error: {f}:{first + 1}: design_smc.estimator.V_diagonal: expected 3 values (one "
                                  f"per output of linearize.outputs: phi, theta, psi), got 2 values")


def test_warnings_do_not_fail_unless_strict(spec_dir):
    f = spec_dir / "study.yaml"
    att = _replace(f, "attitude: [0.0, 0.0, 0.0]", "attitude: [0.0, 0.0, 3]")  # 3 rad: 172 deg, degrees meant?
    res = _run("check", f)
    assert res.exit_code == 0, res.output
    lines = res.output.strip().splitlines()
    assert lines[0] == (f"warning: {f}:{att}: operating_point.attitude[2]: 3 rad = 172 deg: degrees meant? the unit "
                        f"is rad")
    assert lines[-1].endswith("; 1 warning(s)")
    res = _run("check", "--strict", f)
    assert res.exit_code == 1
    assert res.output.strip().splitlines()[-1] == f"Error: {f}: 1 warning(s), and --strict fails on warnings"
    # -q: only the final line
    res = _run("-q", "check", f)
    assert res.exit_code == 0 and len(res.output.strip().splitlines()) == 1
    assert res.output.startswith(f"{f}: valid study 'nps_auv2_3ms'")


def test_ramp_ending_after_the_scenario_and_a_fin_limit_in_radians_warn(spec_dir):
    f, v = spec_dir / "study.yaml", spec_dir / "nps_auv2.yaml"
    # case A: the roll ramp starts at 15 s and lasts 0.1 / 0.1 = 1 s, so it ends at 16 s: a 15.5 s case misses it
    text = f.read_text().replace("duration: 25\n", "duration: 15.5\n", 1)
    f.write_text(text)
    fin = _replace(v, "name: bow_top,", "name: bow_top,")  # the line of the flow mapping fins[0]
    lines = v.read_text().splitlines()
    lines[fin - 1] = lines[fin - 1].replace("max_angle_deg: 25.0", "max_angle_deg: 0.436")  # 25 deg written in rad
    v.write_text("\n".join(lines) + "\n")
    res = _run("check", f)
    assert res.exit_code == 0, res.output
    phi = next(i for i, t in enumerate(f.read_text().splitlines()) if "phi:   {kind: ramp, start: 15.0" in t) + 1
    out = res.output.strip().splitlines()
    assert (f"warning: {f}:{phi}: simulate.scenarios[0].references.phi: the ramp ends at 16 s, at or after the end "
            f"of the scenario (simulate.scenarios[0].duration = 15.5 s): the response to it is not seen") in out
    assert any(x.startswith(f"warning: {v}:{fin}: fins[0].max_angle_deg: 0.436 deg is a very small fin limit: "
                            f"radians meant?") for x in out), out


def test_the_built_in_specs_and_examples_have_no_warning():
    # no false alarms on the studies the project ships
    paths = [builtin_spec_path(n) for n in ("study", "symmetric_study", "study_actuator_aware", "remus100_study")]
    paths += sorted(Path(__file__).resolve().parents[1].glob("examples/*/study.yaml"))
    for p in paths:
        res = _run("check", p)
        assert res.exit_code == 0 and "warning" not in res.output, (p, res.output)


def test_key_lines_of_flow_and_block_yaml():
    # lines counted by hand in the text below
    text = "a:\n  b: 1\n  c: [1, 2,\n      3]\nd:\n  - x: 1\n  - x: 2\n    y: {z: 5}\n"
    lines = key_lines(text)
    assert lines["a"] == 1 and lines["a.b"] == 2 and lines["a.c"] == 3 and lines["a.c[2]"] == 4
    assert lines["d[1]"] == 7 and lines["d[1].y.z"] == 8
    assert line_of(lines, "d[1].missing") == 7  # a missing key: its parent's line
    assert line_of(lines, "(file)") is None and key_lines("a: [") == {}


def test_actuator_aware_weights_need_fin_inputs(spec_dir):
    # design mu's actuator-aware weights refuse an input without fin limits (stages/mu_weights.py
    # _fin_limits); check reports it up front
    f = spec_dir / "study.yaml"
    text = f.read_text()
    f.write_text(text.replace("  # inputs default to the eight fins", "  inputs: [delta_stern_port, tau_K]")
                 .replace("\ndesign_lqr:\n", "\ndesign_mu:\n  weights: actuator_aware\ndesign_lqr:\n", 1))
    line = next(i for i, t in enumerate(f.read_text().splitlines()) if "inputs: [delta_stern_port, tau_K]" in t) + 1
    res = _run("check", f)
    assert res.exit_code == 1
    assert (f"{f}:{line}: linearize.inputs[1]: expected a fin input (design_mu.weights: actuator_aware bounds each "
            f"input by its fin's angle and rate limits), got 'tau_K'") in res.output


def test_quiet_and_verbose_exclude_each_other():
    res = _run("-q", "-v", "check")
    assert res.exit_code == 2 and "-q/--quiet and -v/--verbose exclude each other" in res.output
