"""auvctl export: .mat and JSON round trips, C99 code that computes what the simulator runs (issue 14)."""

import dataclasses
import json
import re
import shutil
import subprocess

import control
import numpy as np
import pytest
import scipy.io
import yaml
from click.testing import CliRunner

from auvctl.api import load_run
from auvctl.artifacts import file_sha256
from auvctl.cli import main
from auvctl.export import c_sources, controller_data, export_controller, lti_data
from auvctl.simulation.controllers import LtiController
from auvctl.simulation.runner import anti_windup_band
from auvctl.simulation.scenario import reference
from auvctl.spec import load_study

CC = shutil.which("cc") or shutil.which("gcc")
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler (cc or gcc) on PATH; .ci/run installs gcc")

#: 2 s (200 samples at 100 Hz): a yaw ramp, then pitch and roll steps that drive fins to their angle
#: limit (so the anti-windup and the SMC's conditional integration act), with measurement noise
MIXED = {"name": "mixed", "duration": 2.0, "noise_power": 1e-10, "seed": 3,
         "references": {"psi": {"kind": "ramp", "start": 0.0, "rate": 0.05, "amplitude": 0.2},
                        "theta": {"kind": "step", "time": 1.2, "value": -0.3},
                        "phi": {"kind": "step", "time": 1.6, "value": 0.2}}}


@pytest.fixture(scope="module")
def run(small_run):
    return load_run(small_run[0])


def _npz(folder, stem):
    return np.load(folder / f"{stem}.npz")


def test_mat_round_trip_and_ss_ready(run, tmp_path):
    (path,) = export_controller(run, "mu", "mat", tmp_path / "k.mat")
    m = scipy.io.loadmat(path, squeeze_me=True)
    z = _npz(run.folder, "design_mu")
    # expected: the artifact's own arrays (the simulator's controller with model recovery anti-windup)
    for key, art in (("A", "aw_Ak"), ("B", "aw_Bk"), ("C", "aw_Ck"), ("D", "aw_Dk"), ("L", "aw_L")):
        assert np.array_equal(np.atleast_2d(m[key]), z[art]), key
    assert float(m["Ts"]) == float(z["sample_time"])
    assert np.array_equal(m["continuous"]["A"].item(), z["K_A"])
    assert list(m["input_names"]) == ["e_phi", "e_theta", "e_psi"]
    assert list(m["output_names"]) == [str(s) for s in _npz(run.folder, "linearize")["inputs"]]
    assert np.array_equal(m["operating_point"]["x_trim"].item(), _npz(run.folder, "linearize")["x_trim"])
    prov = m["provenance"]
    assert prov["artifact1_sha256"].item() == file_sha256(run.folder / "design_mu.yaml")
    assert prov["spec_sha256"].item() == run.study.sha256
    # MATLAB/Octave load only variables and struct fields named as identifiers (no Octave here to try it)
    raw = scipy.io.loadmat(path, squeeze_me=False)
    names = [k for k in raw if not k.startswith("__")]
    stack = [raw[k] for k in names]
    while stack:
        v = stack.pop()
        if isinstance(v, np.ndarray) and v.dtype.names:
            names += list(v.dtype.names)
            stack += [v[0, 0][n] for n in v.dtype.names]
    assert all(re.fullmatch(r"[A-Za-z][A-Za-z0-9_]{0,62}", n) for n in names), names
    assert raw["A"].shape == z["aw_Ak"].shape and raw["Ts"].shape == (1, 1)
    # ss(A, B, C, D, Ts) is the plain sampled mu controller: with u_sat - u = 0 the model-recovery state
    # stays 0, so its frequency response equals the ZOH discretisation of K by python-control (c2d)
    Kd = control.ss(m["A"], m["B"], m["C"], m["D"], float(m["Ts"]))
    ref = control.c2d(control.ss(z["K_A"], z["K_B"], z["K_C"], z["K_D"]), float(z["sample_time"]), "zoh")
    w = np.array([0.01, 0.3, 3.0, 30.0])
    assert np.allclose(Kd(np.exp(1j * w[0] * Kd.dt)), ref(np.exp(1j * w[0] * ref.dt)), rtol=1e-8)
    for wk in w[1:]:
        assert np.allclose(Kd(np.exp(1j * wk * Kd.dt)), ref(np.exp(1j * wk * ref.dt)), rtol=1e-8, atol=1e-10)


def test_json_full_precision(run, tmp_path):
    (path,) = export_controller(run, "lqr", "json", tmp_path / "lqr.json")
    d = json.loads(path.read_text())
    z = _npz(run.folder, "design_lqr")
    # expected: the sampled LQI controller and its conditioning gain, bit for bit (repr floats round-trip)
    for key, art in (("A", "Kd_A"), ("B", "Kd_B"), ("C", "Kd_C"), ("D", "Kd_D"), ("L", "Kd_Kaw"),
                     ("continuous", "Kc_A")):
        got = np.array(d[key]["A"] if key == "continuous" else d[key])
        assert np.array_equal(got, z[art]), key
    assert d["Ts"] == float(z["sample_time"]) and d["anti_windup"] == "conditioning"
    # the lqr conditions on the angle-clipped command only: an infinite band, written as a string
    assert d["aw_band"] == ["inf"] * 8
    assert d["provenance"]["spec"]["sha256"] == run.study.sha256
    (spath,) = export_controller(run, "smc", "json", tmp_path)
    s = json.loads(spath.read_text())
    zs = _npz(run.folder, "design_smc")
    assert spath.name == "nps_auv2_3ms_smc.json"
    assert np.array_equal(np.array(s["law"]["G"]), zs["law_G"]) and s["law"]["rho"] == float(zs["law_rho"])
    assert np.array_equal(np.array(s["estimator"]["M"]), zs["estd_M"])
    assert s["Ts"] == 0.0 and np.array(s["A"]).shape[0] == 9  # the continuous small-signal equivalent


def _compile(files: dict, folder, prefix):
    for name, text in files.items():
        (folder / name).write_text(text)
    exe = folder / prefix
    res = subprocess.run([CC, "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-O2", "-o", str(exe),
                          str(folder / f"{prefix}.c"), str(folder / f"{prefix}_main.c"), "-lm"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    return exe


def _run_c(exe, lines, folder):
    inp = folder / "input.txt"
    inp.write_text("\n".join(" ".join(repr(float(v)) for v in row) for row in lines) + "\n")
    res = subprocess.run([str(exe), str(inp)], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    return np.array([[float(v) for v in line.split()] for line in res.stdout.splitlines()])


def _inputs(run, sim, ctrl):
    """The recorded input sequence of the simulated loop, as the harness reads it."""
    res = sim.result
    n = res.commands.shape[0]
    r, rdot = reference(sim.scenario, res.t[:n])
    if hasattr(ctrl, "Ak"):  # LTI: r, y_m, the fin angles at the sample
        return np.hstack([r, res.measurements, res.fins[:n]])
    x_ref = np.zeros((n, 9))
    x_ref[:, :3] = r
    if sim.settings.reference_rates:
        x_ref[:, 6:9] = rdot
    return np.hstack([x_ref, res.measurements])


def _check_against_simulator(run, ctrl, data, tmp_path, prefix):
    sim = run.simulate(MIXED, ctrl)
    res = sim.result
    assert res.commands.shape[0] == 200 and sim.status == "completed"
    # the sequence reaches the angle limits on some samples and not on others (every path of the code runs)
    clipped = np.any(np.abs(res.commands) >= res.max_angle, axis=1)
    assert 0.1 < np.mean(clipped) < 0.9
    exe = _compile(c_sources(data, prefix), tmp_path, prefix)
    out = _run_c(exe, _inputs(run, sim, ctrl), tmp_path)
    # expected: the commands the simulator's compiled loop (auvctl.simulation.closed_loop) computed
    assert out.shape == res.commands.shape
    assert np.max(np.abs(out - res.commands)) <= 1e-9
    return exe


@needs_cc
@pytest.mark.parametrize("name", ["mu", "lqr", "smc"])
def test_c_code_computes_what_the_simulator_runs(run, tmp_path, name):
    exe = _check_against_simulator(run, run.sampled_controller(name), controller_data(run, name), tmp_path,
                                   f"auvctl_{name}")
    # a partial sample at the end of the input is an error of the harness, not a silent sample
    res = subprocess.run([str(exe)], input="0.1 0.2\n", capture_output=True, text=True, timeout=60)
    assert res.returncode == 2 and "incomplete sample" in res.stderr and res.stdout == ""


@needs_cc
@pytest.mark.parametrize("variant", ["angle_and_rate", "none"])
def test_c_code_of_the_other_anti_windup_settings(run, tmp_path, variant):
    # design_mu.anti_windup_limits: angle_and_rate clips u_sat to a finite band around the fin angle;
    # design_mu.anti_windup: none runs the plain sampled controller (no L)
    mu = run.sampled_controller("mu")
    if variant == "none":
        z = np.load(run.folder / "design_mu.npz")
        ctrl = LtiController.from_continuous(z["K_A"], z["K_B"], z["K_C"], z["K_D"], mu.dt)
        assert ctrl.L is None
    else:
        ctrl = dataclasses.replace(mu, aw_rate_limit=True)
    base = controller_data(run, "mu")
    rate = base["fins"]["max_rate"] if ctrl.aw_rate_limit else np.full(8, np.inf)
    band = anti_windup_band(rate, run.settings().actuator_time_constant, ctrl.dt)
    assert np.all(np.isfinite(band)) == (variant == "angle_and_rate")
    data = {**base, **lti_data(ctrl, base["fins"]["trim"], base["fins"]["max_angle"], band,
                               input_names=base["input_names"], output_names=base["output_names"])}
    _check_against_simulator(run, ctrl, data, tmp_path, f"auvctl_mu_{variant}")


@needs_cc
def test_c_code_of_the_smc_with_integral_action_and_feedforward(small_run, tmp_path):
    # a second design smc in a copy of the linear model's artifact: integrators, feed-forward, reference rates
    folder, spec = small_run
    data = yaml.safe_load(spec.read_text())
    data["design_smc"]["integral_action"] = {"enabled": True}
    data["design_smc"]["feedforward"] = True
    data["simulate"]["reference_rates"] = True
    spec2 = spec.parent / "study_integral.yaml"
    spec2.write_text(yaml.safe_dump(data, sort_keys=False))
    out = tmp_path / "run"
    out.mkdir()
    for f in ("linearize.yaml", "linearize.npz"):
        shutil.copy(folder / f, out / f)
    from auvctl.stages import design_smc
    design_smc.run(load_study(spec2), out)
    run2 = load_run(out, spec2)
    ctrl = run2.sampled_controller("smc")
    assert ctrl.n_integrators == 3 and ctrl.F_ff.shape[0] == 8
    _check_against_simulator(run2, ctrl, controller_data(run2, "smc"), tmp_path, "auvctl_smc_int")


def test_cli_export_and_its_errors(small_run, tmp_path):
    folder = small_run[0]
    res = CliRunner().invoke(main, ["export", str(folder), "--controller", "mu", "--to", "c",
                                    "--out", str(tmp_path / "c")])
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in (tmp_path / "c").iterdir()) == ["auvctl_mu.c", "auvctl_mu.h", "auvctl_mu_main.c"]
    # unknown controller: click's message, exit 2, no traceback
    res = CliRunner().invoke(main, ["export", str(folder), "-c", "pid", "--to", "mat"])
    assert res.exit_code == 2 and "'pid' is not one of 'mu', 'smc', 'lqr'" in res.output
    # a run folder without the design: the message names the command that makes it
    partial = tmp_path / "partial"
    partial.mkdir()
    for f in ("linearize.yaml", "linearize.npz"):
        shutil.copy(folder / f, partial / f)
    res = CliRunner().invoke(main, ["export", str(partial), "-c", "mu", "--to", "json", "--out",
                                    str(tmp_path / "x.json")])
    assert res.exit_code == 1 and "no design_mu.yaml: run `auvctl design mu` first" in res.output
    assert "Traceback" not in res.output and not (tmp_path / "x.json").exists()
    # an unwritable path (its folder is a file): one line, nothing written, no temporary left
    blocker = tmp_path / "file"
    blocker.write_text("keep")
    res = CliRunner().invoke(main, ["export", str(folder), "-c", "smc", "--to", "mat", "--out",
                                    str(blocker / "k.mat")])
    assert res.exit_code == 1 and "is a file, not a folder; nothing was written" in res.output
    assert blocker.read_text() == "keep" and sorted(p.name for p in tmp_path.iterdir()) == ["c", "file", "partial"]
    # an edited artifact is refused (read_artifact verifies every file read)
    tampered = tmp_path / "tampered"
    shutil.copytree(folder, tampered)
    z = dict(np.load(tampered / "design_lqr.npz"))
    z["Kd_A"] = z["Kd_A"] * 1.01
    np.savez(tampered / "design_lqr.npz", **z)
    res = CliRunner().invoke(main, ["export", str(tampered), "-c", "lqr", "--to", "json", "--out",
                                    str(tmp_path / "y.json")])
    assert res.exit_code == 1 and "design_lqr.npz changed after it was written" in res.output
