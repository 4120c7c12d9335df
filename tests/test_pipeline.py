"""The pipeline: order, incremental runs (why each stage ran or was skipped), design mu and analyze."""

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from auvctl.cli import main
from auvctl.pipeline import run_pipeline, stage_order, why_stale
from auvctl.spec import builtin_spec_path, load_study

FAST_MU = {"frequency": {"min": 1e-3, "max": 1e3, "points": 30}, "max_iterations": 2, "patience": 1,
           "verification_points": 60}
FAST_SIM = {"controllers": ["smc", "mu"], "scenarios": [{
    "name": "A", "duration": 8.0,
    "references": {"psi": {"kind": "ramp", "start": 1.0, "rate": 0.1, "amplitude": 0.05}}}]}


@pytest.fixture(scope="module")
def spec_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("pipe")
    (d / "nps_auv2.yaml").write_text(builtin_spec_path("nps_auv2").read_text())
    data = yaml.safe_load(builtin_spec_path("study").read_text())
    data["design_mu"] = FAST_MU
    data["simulate"] = FAST_SIM
    data.pop("campaign", None)  # it names scenarios of the full study
    data.pop("variants", None)  # the variants stage has its own tests (tests/test_variants.py)
    (d / "study.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    return d


def test_stage_order_respects_dependencies():
    names = [s.name for s in stage_order()]
    assert names.index("linearize") < names.index("design smc") < names.index("simulate")
    assert names.index("design mu") < names.index("analyze") < names.index("report")
    # the comparison draws on the designs, the analysis and the simulations, and the report on it
    assert max(names.index(n) for n in ("design smc", "design mu", "analyze", "simulate")) < names.index("compare") \
        < names.index("report")


def _edit(path, fn):
    data = yaml.safe_load(path.read_text())
    fn(data)
    path.write_text(yaml.safe_dump(data, sort_keys=False))


def test_incremental_runs(spec_dir):
    out = spec_dir / "out"
    stages = ["linearize", "design smc", "design mu", "analyze", "simulate"]
    log = []
    first = run_pipeline(load_study(spec_dir / "study.yaml"), out, only=stages, log=log.append)
    assert all(o.ran for o in first) and all(o.reason == "no artifact yet" for o in first)
    # nothing changed: everything is skipped
    log.clear()
    second = run_pipeline(load_study(spec_dir / "study.yaml"), out, only=stages, log=log.append)
    assert not any(o.ran for o in second)
    assert all("up to date, skipped" in line for line in log)
    # edit only a scenario: only simulate reruns, the mu synthesis does not
    _edit(spec_dir / "study.yaml", lambda d: d["simulate"]["scenarios"][0].__setitem__("duration", 9.0))
    third = run_pipeline(load_study(spec_dir / "study.yaml"), out, only=stages)
    ran = {o.name: o.reason for o in third if o.ran}
    # the reason names the key with its old and new value (the edit above: duration 8.0 -> 9.0)
    assert ran == {"simulate": "spec section 'simulate' changed: simulate.scenarios[0].duration 8 -> 9"}
    # edit the SMC design: design smc, analyze and simulate rerun (their parent changed)
    _edit(spec_dir / "study.yaml", lambda d: d["design_smc"].__setitem__("rho", 0.25))
    fourth = run_pipeline(load_study(spec_dir / "study.yaml"), out, only=stages)
    ran = {o.name: o.reason for o in fourth if o.ran}
    assert ran == {"design smc": "spec section 'design_smc' changed: design_smc.rho 0.3 -> 0.25",
                   "analyze": "parent artifact 'design smc' changed",
                   "simulate": "parent artifact 'design smc' changed"}
    # the vehicle changes: everything that uses it reruns, starting at linearize
    study = load_study(spec_dir / "study.yaml")
    _edit(spec_dir / "nps_auv2.yaml", lambda d: d["body"]["inertia"].__setitem__("Ixx", 2100.0))
    changed = load_study(spec_dir / "study.yaml")
    assert why_stale(stage_order()[0], changed, out) == "vehicle spec changed: (vehicle) body.inertia.Ixx 2038 -> 2100"
    _edit(spec_dir / "nps_auv2.yaml", lambda d: d["body"]["inertia"].__setitem__("Ixx", 2038.0))
    assert why_stale(stage_order()[0], load_study(spec_dir / "study.yaml"), out) is None


def test_design_mu_and_analyze_artifacts(spec_dir):
    out = spec_dir / "out"
    run_pipeline(load_study(spec_dir / "study.yaml"), out, only=["linearize", "design mu", "design smc", "analyze"])
    mu = yaml.safe_load((out / "design_mu.yaml").read_text())["summary"]
    # every mu number is labelled upper or lower bound, lower <= upper
    m = mu["mu_true_plant"]
    assert m["mu_lower_bound_peak"] <= m["mu_upper_bound_peak"] * (1 + 1e-9)
    # two full complex blocks (2S + F <= 3): mu equals its D upper bound (Packard & Doyle 1993)
    assert m["mu_lower_bound_peak"] == pytest.approx(m["mu_upper_bound_peak"], rel=1e-3)
    assert mu["verification"]["closed_loop_stable"]
    peaks = [it["mu_upper_bound_peak"] for it in mu["iterations"]]
    assert peaks[mu["best_iteration"]] == min(peaks)  # the best controller is kept, not the last
    z = np.load(out / "design_mu.npz")
    import control
    K = control.ss(z["K_A"], z["K_B"], z["K_C"], z["K_D"])
    assert K.ninputs == 3 and K.noutputs == 8
    an = yaml.safe_load((out / "analyze.yaml").read_text())["summary"]
    for name in ("smc", "mu"):
        c = an["controllers"][name]
        assert c["closed_loop_stable"]
        rp = c["robust_performance"]
        assert rp["mu_lower_bound_peak"] <= rp["mu_upper_bound_peak"] * (1 + 1e-9)
        md = c["multivariable_disk_margin"]
        # the simultaneous margin cannot exceed the worst loop-at-a-time margin
        assert md["alpha_guaranteed_from_mu_upper_bound"] <= min(x["disk_margin"] for x in c["loop_margins"]) * (1 + 1e-6)
    # analyze's RP mu for the mu controller is the design's verified mu (same loop, same blocks)
    assert an["controllers"]["mu"]["robust_performance"]["mu_upper_bound_peak"] == pytest.approx(
        m["mu_upper_bound_peak"], rel=2e-2)


def test_run_command_reports_why(spec_dir):
    res = CliRunner().invoke(main, ["run", str(spec_dir / "study.yaml"), "-o", str(spec_dir / "out2")])
    assert res.exit_code == 0, res.output
    assert "[1/12] linearize: running (no artifact yet)" in res.output
    assert "[8/12] robustness: not asked for (no robustness section in the spec), skipped" in res.output
    assert "[9/12] variants: not asked for (no variants section in the spec), skipped" in res.output
    assert "[10/12] schedule: not asked for (no schedule section in the spec), skipped" in res.output
    assert "[11/12] mission: not asked for (no mission section in the spec), skipped" in res.output
    res = CliRunner().invoke(main, ["run", str(spec_dir / "study.yaml"), "-o", str(spec_dir / "out2")])
    assert res.exit_code == 0, res.output
    assert res.output.count("up to date, skipped") == 8
    assert "report:" in res.output


def test_pipeline_import_is_light():
    # issue 13: deciding what is up to date must not pay for the numerical libraries; a fresh
    # interpreter's sys.modules after `import auvctl.pipeline` is the reference
    import subprocess
    import sys
    code = ("import sys, auvctl.pipeline; heavy = [m for m in ('control', 'matplotlib', 'numba', 'scipy.signal') "
            "if m in sys.modules]; print(','.join(heavy))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == ""


def test_stage_manifests_match_their_modules():
    # Stage.manifest is derived from the module name; every stage module's own MANIFEST must agree
    from auvctl.pipeline import CAMPAIGN, STAGES, SWEEP
    for st in (*STAGES, CAMPAIGN, SWEEP):
        assert st.module.MANIFEST == st.manifest, st.name
