"""Report chapter of the Monte Carlo campaign, from a real (small) run folder.

Expected values come from the campaign artifact itself (its summary and campaign.npz,
formatted as the chapter prints them), from closed forms (the Wilson score interval of
the pass counts in campaign.npz, Wilson 1927; the 95 % null range 1.96 / sqrt(N - 1) of
a Spearman coefficient) and from the rules of the report (every figure an embedded SVG
document, the chapter left out when its artifact is absent).
"""

import base64
import math
import re
import shutil
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import yaml

from auvctl.artifacts import read_artifact
from auvctl.pipeline import run_pipeline
from auvctl.report import SECTIONS, figures
from auvctl.report.campaign_section import bounds_text, most_influential, significance_threshold
from auvctl.spec import builtin_spec_path, load_study
from auvctl.stages import campaign, report

RAMPS = {"psi": {"kind": "ramp", "start": 1.0, "rate": 0.1, "amplitude": 0.1},
         "theta": {"kind": "ramp", "start": 2.5, "rate": 0.1, "amplitude": 0.1},
         "phi": {"kind": "ramp", "start": 4.0, "rate": 0.1, "amplitude": 0.1}}
FAST_MU = {"frequency": {"min": 1e-3, "max": 1e3, "points": 30}, "max_iterations": 2, "patience": 1,
           "verification_points": 60}
FAST_SIM = {"controllers": ["smc", "mu"], "scenarios": [
    {"name": "A", "description": "simple tracking", "duration": 8.0, "references": RAMPS},
    {"name": "C", "description": "noise and output uncertainty", "duration": 8.0, "references": RAMPS,
     "noise_power": 1e-6, "seed": 1, "output_uncertainty": [[0.0, 0.0, 0.5], [0.0, 0.5, 0.0], [0.5, 0.0, 0.0]]}]}
LABEL = {"smc": "SMC", "mu": "mu"}
SVG_NS = "{http://www.w3.org/2000/svg}"
DATA_SVG = "data:image/svg+xml;base64,"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("campaign_report")
    shutil.copy(builtin_spec_path("nps_auv2"), d / "nps_auv2.yaml")
    data = yaml.safe_load(builtin_spec_path("study").read_text())
    data["vehicle"] = "nps_auv2.yaml"
    data["design_mu"] = FAST_MU
    data["simulate"] = FAST_SIM
    data["campaign"]["samples"] = 12
    data["campaign"]["chunk_size"] = 4
    data.pop("variants", None)  # not this file's subject (tests/test_variants.py)
    (d / "study.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    study = load_study(d / "study.yaml")
    out = d / "run"
    run_pipeline(study, out)
    campaign.run(study, out, workers=1)
    report.run(study, out)
    return out


@pytest.fixture(scope="module")
def study(run_dir):
    return load_study(run_dir.parent / "study.yaml")


@pytest.fixture(scope="module")
def art(run_dir):
    return read_artifact(run_dir / campaign.MANIFEST, kind=campaign.KIND)


@pytest.fixture(scope="module")
def html(run_dir):
    return (run_dir / report.HTML).read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def chapter(html):
    m = re.search(r'<section id="campaign" class="chapter">(.*?)</section>', html, re.S)
    assert m, "no campaign chapter in the report"
    return m.group(1)


def _svgs(text):
    return [base64.b64decode(src[len(DATA_SVG):]).decode("utf-8")
            for src in re.findall(r'<img src="([^"]*)"', text)]


def test_chapter_renders_after_the_simulation(run_dir, html, chapter):
    # registry order (auvctl.report.SECTIONS) and the report's own record of what it rendered
    ids = re.findall(r'<section id="([a-z0-9-]+)" class="chapter', html)
    # this spec has no variants, sweep, robustness, schedule or mission section (optional stages; the robustness
    # chapter is tested in test_robustness.py, the schedule's in test_schedule.py, the mission's in test_mission.py)
    assert ids == [s.key for s in SECTIONS if s.key not in ("variants", "robustness", "sweep", "schedule", "mission")] \
        + ["provenance"]
    assert ids.index("campaign") == ids.index("comparison") + 1 == ids.index("simulation") + 2
    doc = read_artifact(run_dir / report.MANIFEST, kind=report.KIND)
    assert "campaign" in doc.summary["sections"] and doc.summary["stages_missing"] == []
    assert "Monte Carlo campaign" in chapter
    # the provenance appendix lists the campaign artifact
    assert campaign.MANIFEST in html.split('id="provenance"')[1]


def test_success_rates_and_wilson_intervals(art, chapter, html):
    s, z = art.summary, art.arrays
    k_pass = [str(v) for v in z["metric_names"]].index("passed")
    for i, sc in enumerate(s["scenarios"]):
        for j, c in enumerate(s["controllers"]):
            r = s["results"][sc][c]
            rate, (lo, hi) = r["success_rate"], r["success_rate_ci95"]
            # the artifact's numbers, formatted as the chapter prints them
            cells = (f'<td>{sc}</td><td>{LABEL[c]}</td><td class="n">{round(rate * r["samples"])} / {r["samples"]}'
                     f'</td><td class="n success-rate">{100 * rate:.1f} %</td>'
                     f'<td class="n success-ci">[{100 * lo:.1f}, {100 * hi:.1f}] %</td>'
                     f'<td class="n">{r["diverged"]}</td>')
            assert cells in chapter
            # and the same interval from the pass counts in campaign.npz (Wilson score, closed form)
            n = z["metrics"].shape[0]
            k = int(np.sum(z["metrics"][:, i, j, k_pass] > 0.5))
            zq = 1.959963984540054
            p = k / n
            centre = (p + zq**2 / (2 * n)) / (1 + zq**2 / n)
            half = zq * math.sqrt(p * (1 - p) / n + zq**2 / (4 * n * n)) / (1 + zq**2 / n)
            assert f"[{100 * max(0.0, centre - half):.1f}, {100 * min(1.0, centre + half):.1f}] %" in cells
            # the summary box carries the same numbers
            assert f"campaign {sc}, {LABEL[c]}: success</dt><dd>{100 * rate:.1f} % [" in html


def test_setup_is_stated(art, study, chapter):
    # values: the artifact summary and the study spec (pass criteria, seed, sample count, where it ran)
    s = art.summary
    assert f"{s['samples']} samples" in chapter and f"({s['simulations']} simulations)" in chapter
    assert f"<td>{s['seed']}: sample k draws" in chapter
    assert f"<td>{s['executed_on']}</td>" in chapter
    assert f"{s['throughput_simulations_per_minute']:.4g} simulations per minute" in chapter
    crit = s["pass_criteria"]
    assert f"at most {crit['steady_state_error_max']:g} rad" in chapter
    assert f"at most {crit['peak_error_max']:g} rad" in chapter
    assert f"last {study.spec['simulate']['final_window']:g} s" in chapter
    for p in s["parameters"]:
        row = re.search(rf"<tr><td><code>{re.escape(p['name'])}</code></td>.*?</tr>", chapter)
        assert row, p["name"]
        assert bounds_text(p) in row.group(0)
    # the study's uncertainty set uses hull, fins, body and current names: each kind is explained
    for kind in ("hull.&lt;coefficient&gt;", "fins.&lt;attribute&gt;", "body.&lt;key&gt;", "current.speed [m/s]"):
        assert kind in chapter
    assert "initial.&lt;state&gt;" not in chapter  # no such parameter in this set


def test_every_figure_is_an_embedded_svg_with_units(art, chapter):
    s = art.summary
    srcs = re.findall(r'<img src="([^"]*)"', chapter)
    has_scatter = any(most_influential(s["results"][sc]) for sc in s["scenarios"])
    # histograms, the scatter (when some rho is defined), one worst-case figure per scenario
    assert len(srcs) == 1 + int(has_scatter) + len(s["scenarios"])
    assert all(src.startswith(DATA_SVG) for src in srcs)
    svgs = _svgs(chapter)
    for svg in svgs:
        assert ET.fromstring(svg).tag == SVG_NS + "svg"
    # text is drawn as paths; matplotlib keeps each string as a comment: the axis labels and units
    assert "IAE summed over phi, theta, psi [rad s]" in svgs[0] and "samples [-]" in svgs[0]
    assert "IAE sum [rad s]" in svgs[1]
    for svg in svgs[-len(s["scenarios"]):]:
        assert "time [s]" in svg and "phi [rad]" in svg and "psi [rad]" in svg


def test_scatter_uses_the_most_influential_parameter(art, chapter):
    # largest |Spearman rho| over the controllers of each scenario, read from the artifact
    s = art.summary
    svg = _svgs(chapter)[1]
    for sc in s["scenarios"]:
        rhos = [(abs(r), p) for c in s["controllers"]
                for p, r in s["results"][sc][c]["sensitivity_spearman_iae"].items() if r is not None]
        if rhos:
            best = max(rhos)
            assert f"Scenario {sc}: IAE against {best[1]} (largest |rho| = {best[0]:.2f}" in svg


def test_sensitivity_table_sorted_by_rho(art, chapter):
    s = art.summary
    n = s["samples"]
    # null range of Spearman's rho: variance 1 / (N - 1) (Kendall & Stuart), 95 % two-sided
    assert significance_threshold(n) == pytest.approx(1.959963984540054 / math.sqrt(n - 1))
    assert f"= {1.959963984540054 / math.sqrt(n - 1):.2f} are greyed" in chapter
    table = chapter.split("<h3>Sensitivity</h3>")[1].split("</table>")[0]
    names = re.findall(r"<tr><td><code>([^<]+)</code>", table)
    cols = [(sc, c) for sc in s["scenarios"] for c in s["controllers"]]

    def strongest(p):
        vals = [s["results"][sc][c]["sensitivity_spearman_iae"][p] for sc, c in cols]
        return max(abs(v) for v in vals if v is not None) if any(v is not None for v in vals) else 0.0

    assert sorted(names) == sorted(p["name"] for p in s["parameters"])
    assert [strongest(p) for p in names] == sorted((strongest(p) for p in names), reverse=True)
    first = names[0]
    row = re.search(rf"<tr><td><code>{re.escape(first)}</code>.*?</tr>", table).group(0)
    for sc, c in cols:
        r = s["results"][sc][c]["sensitivity_spearman_iae"][first]
        assert (f"{r:+.2f}" if r is not None else "n/a") in row


def test_worst_samples_and_their_time_responses(art, chapter):
    s, z = art.summary, art.arrays
    table = chapter.split("<h3>Worst samples</h3>")[1].split("</table>")[0]
    groups = re.split(r'<tr class="group"><th colspan="\d+">', table)[1:]
    assert len(groups) == len(s["scenarios"]) * len(s["controllers"])
    svgs = _svgs(chapter)[-len(s["scenarios"]):]
    for g, (sc, c) in zip(groups, [(sc, c) for sc in s["scenarios"] for c in s["controllers"]]):
        assert g.startswith(f"Scenario {sc}, {LABEL[c]}</th>")
        worst = s["results"][sc][c]["worst"]
        assert re.findall(r'<tr><td class="n">(\d+)</td>', g) == [str(w["sample"]) for w in worst]
        w = worst[0]
        assert f'<td class="n">{w["iae_sum"]:.4g}</td><td class="n">{w["peak_error_max"]:.4g}</td>' in g
        for p in s["parameters"]:
            assert f'<td class="n">{w["values"][p["name"]]:.3g}</td>' in g
        # the time series of the worst sample (worst.<scenario>.<controller>.sample) is the one drawn
        assert int(z[f"worst.{sc}.{c}.sample"]) == w["sample"]
        svg = svgs[s["scenarios"].index(sc)]
        assert f"{LABEL[c]}: sample {w['sample']} (" in svg


def test_chapter_absent_without_campaign_artifact(run_dir, study, tmp_path):
    d = tmp_path / "run"
    shutil.copytree(run_dir, d)
    (d / campaign.MANIFEST).unlink()
    (d / campaign.MANIFEST).with_suffix(".npz").unlink()
    manifest = report.run(study, d)
    html = (d / report.HTML).read_text(encoding="utf-8")
    assert 'id="campaign"' not in html and "Monte Carlo campaign" not in html
    assert "campaign (not in this run folder)" in html
    doc = read_artifact(manifest, kind=report.KIND)
    assert "campaign" not in doc.summary["sections"] and doc.summary["stages_missing"] == ["campaign"]


def test_figures_are_pure_and_count_non_finite_values():
    # same data, same SVG (fixed hash salt, no date); a non-finite sample is counted, not drawn
    panels = [("Scenario A", [("SMC", [0.1, 0.2, 0.25, np.nan]), ("mu", [0.15, 0.3, 0.35, 0.4])])]
    a = figures.sample_histograms(panels, xlabel="IAE [rad s]", title="t")
    assert a == figures.sample_histograms(panels, xlabel="IAE [rad s]", title="t")
    assert "SMC (3 samples, 1 not finite, not drawn)" in a and "mu (4 samples)" in a
    # values spanning more than two decades get a log axis, and the label says so
    wide = figures.sample_histograms([("B", [("SMC", [1e-3, 1.0, 10.0])])], xlabel="IAE [rad s]", title="t")
    assert "IAE [rad s] (log scale)" in wide and "(log scale)" not in a


def test_measurement_floor_of_scenario_c(chapter):
    # closed form: Delta_o anti-diagonal 0.5 and equal 0.1 rad references: (I + Delta_o) v = 1.5 v, so
    # the true attitude settles at 0.1 / 1.5 and the error is 0.1 - 0.1 / 1.5 in every channel
    e = 0.1 - 0.1 / 1.5
    assert "Scenario C measures y_m = (I + Delta_o) y" in chapter
    assert f"[{e:.3g}, {e:.3g}, {e:.3g}] rad (phi, theta, psi)" in chapter
    assert "Scenario A measures" not in chapter  # no output uncertainty in A
