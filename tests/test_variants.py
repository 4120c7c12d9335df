"""Study variants: the spec section, the variants stage (seeding, up-to-date rule), variants.yaml, the chapter.

Expected values come from the schema's stated rules (the messages name the key path,
what was expected and what was received), from the pipeline's own up-to-date rule
(auvctl.pipeline.why_stale: a copied artifact must be accepted as made in the variant's
folder), from byte comparison of the copied files, and from a second reading of the
variant's own artifacts (simulate.yaml and analyze.yaml, read here directly, while the
variants stage reads the comparison's gathered inputs in compare.yaml).
"""

import math
import re
from pathlib import Path

import pytest
import yaml
from click.testing import CliRunner

from auvctl.artifacts import fval, read_artifact
from auvctl.cli import main
from auvctl.errors import SpecError
from auvctl.overrides import deep_merge, override_paths
from auvctl.pipeline import run_pipeline, stage, why_stale
from auvctl.report import variants_section
from auvctl.report.render import environment, render_chapter
from auvctl.report.section import RunData
from auvctl.spec import builtin_spec_path, load_study
from auvctl.stages import variants as variants_stage

FAST_MU = {"frequency": {"min": 1e-3, "max": 1e3, "points": 30}, "max_iterations": 2, "patience": 1,
           "verification_points": 60}
RAMPS = {"psi": {"kind": "ramp", "start": 1.0, "rate": 0.1, "amplitude": 0.05},
         "theta": {"kind": "ramp", "start": 2.0, "rate": 0.1, "amplitude": 0.05}}
FAST_SIM = {"controllers": ["smc", "mu"], "scenarios": [{"name": "A", "duration": 6.0, "references": RAMPS}]}
#: every stage but the report (the chapter is rendered alone below)
NO_REPORT = ["linearize", "design smc", "design mu", "analyze", "simulate", "compare", "variants"]


def _study_doc(variants):
    data = yaml.safe_load(builtin_spec_path("study").read_text())
    data["vehicle"] = "nps_auv2"
    data["design_mu"] = FAST_MU
    data["simulate"] = FAST_SIM
    data.pop("campaign")
    data.pop("design_lqr")  # the baseline is not needed here (and its analysis is not free)
    data["variants"] = variants
    return data


def _write(path, data):
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _errors(tmp_path, variants):
    with pytest.raises(SpecError) as exc:
        load_study(_write(tmp_path / "study.yaml", _study_doc(variants)))
    return [str(e) for e in getattr(exc.value, "errors", [exc.value])]


# --- the spec section -------------------------------------------------------------------------

def test_deep_merge_and_override_paths():
    # mappings merge key by key, anything else (a list too) replaces: the rule of auvctl.overrides
    base = {"a": {"b": 1, "c": [1, 2], "d": {"e": 1}}, "f": 2}
    assert deep_merge(base, {"a": {"c": [3], "d": {"g": 4}}}) == {"a": {"b": 1, "c": [3], "d": {"e": 1, "g": 4}}, "f": 2}
    assert base["a"]["c"] == [1, 2]  # not modified
    assert override_paths({"x": {"y": 1, "z": {"w": None}}, "v": []}) == ["x.y", "x.z.w", "v"]


def test_schema_errors_all_at_once(tmp_path):
    # each message names the key path under variants, what was expected and what was received (schema rules)
    found = _errors(tmp_path, {
        "a/b": {"overrides": {}},
        "study": {"overrides": {}},
        "bad_section": {"overrides": {"linearize": {"slow_modes": 2}}},
        "typo": {"overrides": {"design_mu": {"wieghts": "study", "max_iterations": 0}}},
        "no_overrides": {"description": "x"},
    })
    path = str(tmp_path / "study.yaml")
    assert found == [
        f"{path}: variants.a/b: expected a variant name of 1 to 64 characters: letters, digits, '_', '-', '.', "
        f"starting with a letter or digit (no '/', no '..', not absolute), got 'a/b'",
        f"{path}: variants.study: expected a variant name other than 'study' (the name of the study's own rows "
        f"beside its variants), got 'study'",
        f"{path}: variants.bad_section.overrides.linearize: expected no such key (allowed: design_smc, design_mu, "
        f"design_lqr, simulate) (unknown key: typo?)",
        f"{path}: variants.typo.overrides.design_mu.wieghts: expected no such key (allowed: "
        + ", ".join(yaml.safe_load("[weights, actuator_aware, performance_bound, control_bound, integrator_shift, "
                                   "frequency, verification_points, analysis_frequency, max_iterations, d_order, "
                                   "d_max_order, tolerance, patience, reduce_order, reduction, anti_windup, "
                                   "anti_windup_limits, anti_windup_weight, sample_time]"))
        + ") (unknown key: did you mean 'weights'?)",
        f"{path}: variants.typo.overrides.design_mu.max_iterations: expected an integer >= 1, got 0",
        f"{path}: variants.no_overrides.overrides: expected a mapping with keys design_smc, design_mu, design_lqr, "
        f"simulate, got nothing (key missing)",
    ]


def test_merged_spec_errors_name_the_override(tmp_path):
    # the merged spec is validated as a whole: a cross-field error inside an overridden key is named at the
    # override, one elsewhere as the key path of the merged spec (auvctl.overrides.variant_error)
    found = _errors(tmp_path, {
        "lqr": {"overrides": {"simulate": {"controllers": ["smc", "mu", "lqr"]}}},
        "corner": {"overrides": {"design_mu": {"weights": "actuator_aware",
                                               "performance_bound": {"log10_corner_freq": -2.5}}}},
        "sizes": {"overrides": {"design_smc": {"integral_action": {"enabled": True, "Q_diagonal": [1.0, 2.0]}}}},
    })
    path = str(tmp_path / "study.yaml")
    assert found == [
        f"{path}: variants.lqr.overrides.simulate.controllers[2]: expected a controller with a design_lqr section "
        f"in the spec, got 'lqr'",
        f"{path}: variants.corner: design_mu.actuator_aware.corner_min: expected < the corner of "
        f"design_mu.performance_bound (0.003162 rad/s), got 0.01 (in the spec with the variant's overrides merged)",
        f"{path}: variants.sizes.overrides.design_smc.integral_action.Q_diagonal: expected 3 values (one integrator "
        f"per output of linearize.outputs: phi, theta, psi), got 2 values",
    ]
    # through the command line: exit 1, the message, no traceback
    res = CliRunner().invoke(main, ["check", str(tmp_path / "study.yaml")])
    assert res.exit_code == 1 and "variants.lqr.overrides.simulate.controllers[2]" in res.output
    assert "Traceback" not in res.output


def test_default_variant_has_the_settings_it_names():
    # specs/study.yaml's fin_aware variant: the actuator-aware mu weights and the fin-aware SMC with integral
    # action of specs/study_actuator_aware.yaml (the file it says it mirrors; tuned in docs/fin_targets.md)
    v = load_study("study").variants["fin_aware"].spec
    aa = load_study("study_actuator_aware").spec
    assert v["design_mu"]["weights"] == aa["design_mu"]["weights"] == "actuator_aware"
    assert v["design_mu"]["actuator_aware"] == aa["design_mu"]["actuator_aware"]
    assert v["design_mu"]["anti_windup"] == "model_recovery"
    assert v["design_smc"] == aa["design_smc"] and v["design_smc"]["integral_action"]["enabled"]
    # everything else is the study's
    study = load_study("study").spec
    assert {k: v[k] for k in ("linearize", "design_lqr", "simulate")} == {k: study[k] for k in
                                                                         ("linearize", "design_lqr", "simulate")}
    assert v["variants"] is None and v["campaign"] is None


# --- the stage --------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def run(tmp_path_factory):
    d = tmp_path_factory.mktemp("variants")
    spec = _write(d / "study.yaml", _study_doc({"integral": {
        "description": "SMC with integral action",
        "overrides": {"design_smc": {"integral_action": {"enabled": True}}}}}))
    log = []
    first = run_pipeline(load_study(spec), d / "run", only=NO_REPORT, log=log.append, progress=log.append)
    return {"spec": spec, "out": d / "run", "log": log, "first": first}


def test_variant_folder_is_seeded_not_recomputed(run):
    out, vdir = run["out"], run["out"] / "variants" / "integral"
    assert all(o.ran for o in run["first"])
    # linearize and design mu (not overridden) are byte-identical copies of the study's ...
    for name in ("linearize", "design_mu"):
        for ext in (".yaml", ".npz"):
            assert (vdir / (name + ext)).read_bytes() == (out / (name + ext)).read_bytes()
    assert "[integral] linearize: copied from the study's run folder" in "\n".join(run["log"])
    assert "[integral] [1/7] linearize: up to date, skipped (inputs unchanged)" in run["log"]
    assert "[integral] [3/7] design mu: up to date, skipped (inputs unchanged)" in run["log"]
    assert "[integral] [2/7] design smc: running (no artifact yet)" in run["log"]
    # ... which the pipeline's own rule accepts in the variant's folder; the SMC design differs
    variant = load_study(run["spec"]).variants["integral"]
    for name in variants_stage.VARIANT_STAGES:
        if stage(name).active(variant):
            assert why_stale(stage(name), variant, vdir) is None, name
    assert (vdir / "design_smc.yaml").read_bytes() != (out / "design_smc.yaml").read_bytes()
    stages = read_artifact(out / "variants.yaml").summary["variants"]["integral"]["stages"]
    assert stages == {"linearize": "copied from the study", "design smc": "ran", "design mu": "copied from the study",
                      "design lqr": "not in the spec", "analyze": "ran", "simulate": "ran", "compare": "ran"}


def test_numbers_are_those_of_the_variant_artifacts(run):
    out = run["out"]
    s = read_artifact(out / "variants.yaml").summary
    rows = {(r["variant"], r["controller"]): r for r in s["rows"]}
    assert list(rows) == [("study", "smc"), ("study", "mu"), ("integral", "smc"), ("integral", "mu")]
    assert rows[("integral", "mu")]["same_design_as_study"] and not rows[("integral", "smc")]["same_design_as_study"]
    assert rows[("integral", "smc")]["label"] == "SMC + integral action" and rows[("study", "smc")]["label"] == "SMC"
    for variant, folder in (("study", out), ("integral", out / "variants" / "integral")):
        sim = read_artifact(folder / "simulate.yaml").summary["cases"]["A"]
        ana = read_artifact(folder / "analyze.yaml").summary["controllers"]
        for c in ("smc", "mu"):
            row, m = rows[(variant, c)], sim[c]
            case = row["cases"]["A"]
            assert case["iae_sum"] == pytest.approx(sum(ch["iae"] for ch in m["channels"].values()), rel=1e-12)
            # channels without a command have no overshoot (NaN, stored as 'nan')
            assert case["overshoot_max_pct"] == max(fval(ch["overshoot_pct"]) for ch in m["channels"].values()
                                                     if math.isfinite(fval(ch["overshoot_pct"])))
            assert case["rate_limit_fraction"] == m["fins"]["rate_limit_fraction"]
            assert case["angle_limit_fraction"] == m["fins"]["angle_limit_fraction"]
            rp = ana[c]["robust_performance"]
            assert (row["mu_upper_bound"], row["mu_lower_bound"]) == (rp["mu_upper_bound_peak"],
                                                                       rp["mu_lower_bound_peak"])
            fb = ana[c]["input_side"]["fin_bias"]
            assert row["fin_bias"]["error_at_s"] == {h: v[2] for h, v in fb["error_at_s"].items()}  # psi: output 3
    # the integral action removes the fin-bias heading error the plain SMC leaves (examples/07: S_o(0) = 0)
    assert abs(rows[("integral", "smc")]["fin_bias"]["error_at_s"]["3000"]) < 1e-6 < \
        abs(rows[("study", "smc")]["fin_bias"]["error_at_s"]["3000"])
    # provenance: every variant manifest read is a parent of variants.yaml, with its sha256
    parents = {p["path"] for p in read_artifact(out / "variants.yaml").provenance["parents"]}
    assert {"variants/integral/compare.yaml", "variants/integral/analyze.yaml", "variants/integral/design_smc.yaml",
            "compare.yaml", "analyze.yaml"} <= parents


def test_show_prints_the_summary_and_verified_chain(run):
    res = CliRunner().invoke(main, ["show", str(run["out"] / "variants.yaml")])
    assert res.exit_code == 0, res.output
    assert re.search(r"variants\.yaml: variants \(schema 1\)", res.output)
    assert "label: SMC + integral action" in res.output and "provenance chain (all hashes verified):" in res.output
    assert "variants/integral/compare.yaml" in res.output


def test_chapter_formats_variants_yaml(run):
    study = load_study(run["spec"])
    art = read_artifact(run["out"] / "variants.yaml")
    html, ctx = render_chapter(environment(), variants_section.SECTION,
                               RunData(study, run["out"], {"variants.yaml": art}))
    rows = [r for r in art.summary["rows"] if not r["same_design_as_study"]]
    assert [(r["variant"], r["label"]) for r in ctx["rows"]] == [
        ("the study", "SMC"), ("the study", "mu (study bounds)"), ("integral", "SMC + integral action")]
    assert "not repeated, because the variant does not change its design: mu (study bounds) of integral" in html
    for r in rows:  # every mu number in a cell marked with its bound, under a heading naming it
        assert f'<td class="n mu-upper">{r["mu_upper_bound"]:.4g}</td>' in html
        assert f'<td class="n mu-lower">{r["mu_lower_bound"]:.4g}</td>' in html
        assert f'<td class="n">{r["cases"]["A"]["iae_sum"]:.3g}</td>' in html
    assert '<th rowspan="2">robust performance, mu upper bound</th>' in html
    assert '<th colspan="3">case A</th>' in html and "<th>sum of IAE [rad s]</th>" in html
    assert "case B" not in html  # only the cases the run has
    assert "<th>heading error at 100 s [rad]</th><th>heading error at 3000 s [rad]</th>" in html
    assert html.count("<img src=\"data:image/svg+xml;base64,") == 1
    assert ctx["first_screen_lines"][0]["href"] == "#variants"


def test_rerun_skips_and_a_changed_override_reruns_only_its_stages(run):
    spec, out = run["spec"], run["out"]
    log = []
    again = run_pipeline(load_study(spec), out, only=NO_REPORT, log=log.append, progress=log.append)
    assert not any(o.ran for o in again) and not any("[integral]" in line for line in log)
    # the variant now also overrides a simulate setting: inside it only simulate and compare run again
    data = yaml.safe_load(spec.read_text())
    data["variants"]["integral"]["overrides"]["simulate"] = {"final_window": 1.5}
    _write(spec, data)
    log.clear()
    third = run_pipeline(load_study(spec), out, only=NO_REPORT, log=log.append, progress=log.append)
    # the reason names the changed key with its old and new value (auvctl.keydiff)
    assert {o.name: o.reason for o in third if o.ran} == {
        "variants": "spec section 'variants' changed: variants.integral.overrides.simulate null -> {1 keys}"}
    stages = read_artifact(out / "variants.yaml").summary["variants"]["integral"]["stages"]
    assert stages == {"linearize": "up to date", "design smc": "up to date", "design mu": "up to date",
                      "design lqr": "not in the spec", "analyze": "up to date", "simulate": "ran", "compare": "ran"}
    assert ("[integral] [6/7] simulate: running (spec section 'simulate' changed: simulate.final_window "
            "2 -> 1.5)") in log, [line for line in log if "[integral] [6/7]" in line]
    # a variant artifact removed: variants.yaml no longer verifies, so the stage runs and remakes only that one
    (out / "variants" / "integral" / "compare.yaml").unlink()
    reason = why_stale(stage("variants"), load_study(spec), out)
    assert reason.startswith("artifact not usable") and "variants/integral/compare.yaml" in reason
    run_pipeline(load_study(spec), out, only=NO_REPORT)
    stages = read_artifact(out / "variants.yaml").summary["variants"]["integral"]["stages"]
    assert [k for k, v in stages.items() if v == "ran"] == ["compare"]
    assert math.isfinite(read_artifact(out / "variants.yaml").summary["rows"][-1]["cases"]["A"]["iae_sum"])
