"""Report chapters of design mu, analyze, simulate and the SMC/mu comparison, from a real (fast) run folder.

Expected values come from the artifacts themselves (their summaries, formatted as the
chapters print them), from closed forms (the floors of the asymptote bounds, the gain and
phase ranges of a balanced disk margin, the steady-state error left by a static output
uncertainty), and from the verdict rules of auvctl.comparison (a modified set of numbers
must change the verdict the chapter prints). The whole page is also opened in
headless Chromium with the probe of tests/test_report_browser.py.
"""

import copy
import html as html_module
import json
import math
import re
import shutil
from html.parser import HTMLParser

import numpy as np
import pytest
import yaml
from markupsafe import escape

from auvctl import comparison
from auvctl.artifacts import Artifact, read_artifact
from auvctl.pipeline import run_pipeline
from auvctl.report import SECTIONS
from auvctl.report.render import CONTENT_SECURITY_POLICY, environment, render_chapter
from auvctl.report.section import RunData
from auvctl.spec import builtin_spec_path, load_study
from auvctl.stages import analyze, compare, design_mu, design_smc, linearize, report, simulate

RAMPS = {"psi": {"kind": "ramp", "start": 1.0, "rate": 0.1, "amplitude": 0.1},
         "theta": {"kind": "ramp", "start": 2.5, "rate": 0.1, "amplitude": 0.1},
         "phi": {"kind": "ramp", "start": 4.0, "rate": 0.1, "amplitude": 0.1}}
ANTI = [[0.0, 0.0, 0.5], [0.0, 0.5, 0.0], [0.5, 0.0, 0.0]]
FAST_MU = {"frequency": {"min": 1e-3, "max": 1e3, "points": 30}, "max_iterations": 2, "patience": 1,
           "verification_points": 60}
FAST_SIM = {"controllers": ["smc", "mu"], "scenarios": [
    {"name": "A", "description": "simple tracking", "duration": 8.0, "references": RAMPS},
    {"name": "C", "description": "noise and output uncertainty", "duration": 8.0, "references": RAMPS,
     "noise_power": 1e-6, "seed": 1, "output_uncertainty": ANTI}],
    "range_search": {"scenario": "A", "amplitude_min": 0.05, "amplitude_max": 0.8, "iterations": 2,
                     "settle_time": 3.0, "final_window": 1.0}}
NEW = ("design-mu", "analysis", "simulation", "comparison")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("sections")
    data = yaml.safe_load(builtin_spec_path("study").read_text())
    data["design_mu"] = FAST_MU
    data["simulate"] = FAST_SIM
    data.pop("campaign", None)  # it names scenarios of the full study
    # a cheap variant (only its simulate and compare run; tests/test_variants.py tests the stage): the page
    # then has every chapter but the campaign's
    data["variants"] = {"short_window": {"description": "a shorter steady-state window",
                                         "overrides": {"simulate": {"final_window": 1.5}}}}
    (d / "study.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    out = d / "run"
    run_pipeline(load_study(d / "study.yaml"), out)
    return out


@pytest.fixture(scope="module")
def study(run_dir):
    return load_study(run_dir.parent / "study.yaml")


@pytest.fixture(scope="module")
def html(run_dir):
    return (run_dir / report.HTML).read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def chapters(html):
    """Chapter HTML by section id."""
    return dict(re.findall(r'<section id="([a-z0-9-]+)" class="chapter[^"]*">(.*?)</section>', html, re.S))


def _summary(run_dir, manifest):
    return read_artifact(run_dir / manifest).summary


def _run_data(run_dir, study):
    arts = {m: read_artifact(run_dir / m) for m in (linearize.MANIFEST, design_smc.MANIFEST, design_mu.MANIFEST,
                                                     analyze.MANIFEST, simulate.MANIFEST, compare.MANIFEST)}
    return RunData(study, run_dir, arts)


# --- a small DOM, to find each printed mu number and the labels around it ----------------------

class _Node:
    def __init__(self, tag, attrs, parent):
        self.tag, self.attrs, self.parent, self.children = tag, attrs, parent, []

    def text(self):
        return "".join(c if isinstance(c, str) else c.text() for c in self.children)

    def classes(self):
        return (self.attrs.get("class") or "").split()

    def walk(self):
        for c in self.children:
            if not isinstance(c, str):
                yield c
                yield from c.walk()

    def ancestor(self, *tags):
        p = self.parent
        while p is not None and p.tag not in tags:
            p = p.parent
        return p


class _Dom(HTMLParser):
    VOID = {"img", "meta", "br", "link", "input", "hr"}

    def __init__(self, text):
        super().__init__(convert_charrefs=True)
        self.root = self.cur = _Node("root", {}, None)
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        node = _Node(tag, dict(attrs), self.cur)
        self.cur.children.append(node)
        if tag not in self.VOID:
            self.cur = node

    def handle_endtag(self, tag):
        n = self.cur
        while n is not None and n.tag != tag:
            n = n.parent
        if n is not None and n.parent is not None:
            self.cur = n.parent

    def handle_data(self, data):
        self.cur.children.append(data)


def _cells(tr):
    return [c for c in tr.children if not isinstance(c, str) and c.tag in ("td", "th")]


def _offset(box, target):
    """Character offset of ``target``'s text within ``box.text()``."""
    pos = 0
    for c in box.children:
        if c is target:
            return pos
        if isinstance(c, str):
            pos += len(c)
            continue
        if any(n is target for n in c.walk()):
            return pos + _offset(c, target)
        pos += len(c.text())
    raise ValueError("target is not inside box")


def _label_context(node):
    """Text that labels a number: its row and column headers (table cell) or the words around it (prose)."""
    if node.tag == "td":
        tr = node.parent
        cells = _cells(tr)
        parts = [c.text() for c in cells if c.tag == "th"] + [cells[0].text()]
        table = node.ancestor("table")
        head = next((n for n in table.walk() if n.tag == "thead"), None)
        if head is not None:
            row = next(n for n in head.walk() if n.tag == "tr")
            parts.append(_cells(row)[cells.index(node)].text())
        return " ".join(parts)
    box = node.ancestor("p", "li", "dd", "td", "figcaption")
    full, own = box.text(), node.text()
    pos = _offset(box, node)
    before = full[max(0, pos - 160):pos]
    if box.tag == "dd":  # the summary box: the label is the dt before it
        dl = box.parent
        items = [c for c in dl.children if not isinstance(c, str)]
        before = items[items.index(box) - 1].text() + " " + before
    return before + " " + full[pos + len(own):pos + len(own) + 60]


# --- tests ----------------------------------------------------------------------------------

def test_chapters_present_in_order(html, run_dir):
    # every registered section renders from a run folder of the whole pipeline (no campaign:
    # and sweep are separate commands; no robustness, no schedule, no mission: optional stages this spec does not ask
    # for, their chapters are tested in test_robustness.py, test_schedule.py and test_mission.py), in the pipeline's
    # order: the comparison follows the chapters it draws on
    ids = re.findall(r'<section id="([a-z0-9-]+)" class="chapter', html)
    assert ids == [s.key for s in SECTIONS if s.key not in ("campaign", "robustness", "sweep", "schedule", "mission")] \
        + ["provenance"]
    assert [i for i in ids if i in NEW] == list(NEW)
    assert ids.index("comparison") == ids.index("simulation") + 1
    doc = read_artifact(run_dir / report.MANIFEST)
    assert doc.summary["stages_missing"] == ["campaign"] and "simulate" in doc.summary["stages_present"]


def test_mu_chapter(run_dir, chapters):
    s = _summary(run_dir, design_mu.MANIFEST)
    text = chapters["design-mu"]
    true = s["mu_true_plant"]
    assert f'<td class="mu-upper">{true["mu_upper_bound_peak"]:.4g} at ' in text
    assert f'<td class="mu-lower">{true["mu_lower_bound_peak"]:.4g}</td>' in text
    for r in s["iterations"]:  # D-K table: gamma, mu upper bound peak, orders
        assert f">{r['gamma']:.6g}</td>" in text and f">{r['mu_upper_bound_peak']:.6g}</td>" in text
    best = re.search(r'<tr class="best"><td>(\d+) <b>\(best\)</b>', text)
    assert best and int(best.group(1)) == s["best_iteration"] and text.count("(best)") == 1
    assert f"<td>{s['controller_order']} (" in text and f"{s['synthesis_time_s']:.1f} s" in text
    assert str(escape(s["stop_reason"])) in text
    assert "3 x 8" in text and "8 x 3 transfer" in text  # Delta 3x8 additive on G sees the 8x3 M_o
    # floors: w_l = w_c (floor/level)^(1/n) for the rising S_o bound, w_h = w_c (level/floor)^(1/n) falling M_o
    w_l = 10 ** 1.29 * 10 ** ((-60.0 - 3.0) / 20)
    w_h = 10 ** 1.3 * 10 ** ((50.0 + 20.0) / 20)
    assert f">{w_l:.3g}</td>" in text and f">{w_h:.3g}</td>" in text
    achieved = true["mu_upper_bound_peak"] < 1
    assert s["robust_performance_achieved"] is achieved
    assert ("Robust performance is achieved" in text) is achieved
    assert ("violated by a factor of up to" in text) is (not achieved)
    assert ("D-scale samples of each iteration" in text) is ("dfit0_omega" in read_artifact(
        run_dir / design_mu.MANIFEST).arrays)


def test_analysis_chapter(run_dir, chapters, study):
    s = _summary(run_dir, analyze.MANIFEST)
    smc = _summary(run_dir, design_smc.MANIFEST)
    text = chapters["analysis"]
    for name, c in s["controllers"].items():
        assert f">{c['nominal_performance']['value']:.4g} at " in text
        assert f">{c['robust_stability']['value']:.4g} at " in text
        rp = c["robust_performance"]
        assert f'<td class="n mu-upper">{rp["mu_upper_bound_peak"]:.4g} at ' in text
        assert f'<td class="n mu-lower">{rp["mu_lower_bound_peak"]:.4g}</td>' in text
        for m in c["loop_margins"]:
            assert f">{m['disk_margin']:.4g}</td>" in text and f">{m['phase_margin_deg']:.3g}</td>" in text
        a = c["multivariable_disk_margin"]["alpha_guaranteed_from_mu_upper_bound"]
        # balanced disk margin alpha < 2: gain in [(2-a)/(2+a), (2+a)/(2-a)], phase +/- 2 atan(a/2)
        assert a < 2
        assert f"[{(2 - a) / (2 + a):.3g}, {(2 + a) / (2 - a):.3g}]" in text
        assert f"&plusmn;{math.degrees(2 * math.atan(a / 2)):.3g} deg" in text
    assert f"rho / delta = {smc['rho'] / smc['delta']:.4g}" in text  # the boundary-layer gain of the equivalent


def test_simulation_chapter(run_dir, chapters):
    s = _summary(run_dir, simulate.MANIFEST)
    text = chapters["simulation"]
    for case, res in s["cases"].items():
        assert f"Case {case}: phi, theta and psi of each controller" in text
        for ctrl, r in res.items():
            for ch, m in r["channels"].items():
                assert f'<td class="n">{m["iae"]:.4g}</td>' in text
                assert f'<td class="n">{m["peak_error"]:.4g}</td>' in text
            assert f'<td class="n">{r["fins"]["rms_deg"]:.3g}</td>' in text
            # overshoot, occupancy and the linear prediction are the artifact's numbers
            for m in r["channels"].values():
                if math.isfinite(m["overshoot_pct"]) and m["overshoot_pct"] > 1e-9:
                    assert f'<td class="n">{m["overshoot_pct"]:.3g}</td>' in text
            assert f'<td class="n">{100 * r["fins"]["angle_limit_fraction"]:.3g}</td>' in text
            assert f'<td class="n">{100 * r["fins"]["rate_limit_fraction"]:.3g}</td>' in text
            for pf in r["fins"]["per_fin"]:
                assert f'<td>{pf["name"]}</td><td class="n">{100 * pf["angle_limit_fraction"]:.3g}</td>' in text
            nl = r["nonlinearity"]
            assert f'<td class="n">{nl["iae_sum"]["linear"]:.4g}</td><td class="n">{nl["iae_sum"]["nonlinear"]:.4g}</td>' in text
            assert f'<td class="n">{nl["peak_fin_rate_deg_s"]["linear"]:.3g}</td>' in text
        assert f"Case {case}: the fin rates of each controller over time" in text
        assert f"Case {case}: attitude of each controller on the nonlinear vehicle and its linear prediction" in text
    for ctrl, r in s["range_search"]["results"].items():
        if r["largest_passing_amplitude_rad"] is not None:
            assert f">{r['largest_passing_amplitude_rad']:.4g}</td>" in text
        for p in r["probes"]:
            assert f">{p['amplitude']:.4g}</td>" in text
    # case C: y_m = (I + D) y with the anti-diagonal 0.5 D and r = 0.1 in every channel:
    # (I + D)^-1 r - r = r / 1.5 - r in every channel (each row of I + D sums to 1.5)
    floor = abs(0.1 / 1.5 - 0.1)
    assert f"steady-state error of [{floor:.3g}, {floor:.3g}, {floor:.3g}] rad" in text
    assert "IAE [rad s]" in text and "fin rate RMS [deg/s]" in text and "overshoot [%]" in text
    assert f"within {100 * s['settings']['fin_limit_tolerance']:g} % of the rate limit" in text
    assert "time with a fin at its angle limit [%]" in text and "time with a fin at its rate limit [%]" in text


def test_every_mu_number_is_labelled(html, run_dir):
    dom = _Dom(html).root
    marked = [n for n in dom.walk() if {"mu-upper", "mu-lower"} & set(n.classes())]
    assert marked
    for n in marked:
        label = "upper bound" if "mu-upper" in n.classes() else "lower bound"
        context = _label_context(n).lower()
        assert label in context, (n.text(), context[-300:])
    printed = {n.text().split(" at ")[0].strip() for n in marked}
    mu = _summary(run_dir, design_mu.MANIFEST)
    expected = {f"{mu['mu_true_plant']['mu_upper_bound_peak']:.4g}", f"{mu['mu_true_plant']['mu_lower_bound_peak']:.4g}"}
    for c in _summary(run_dir, analyze.MANIFEST)["controllers"].values():
        mimo = c["multivariable_disk_margin"]
        expected |= {f"{c['robust_performance']['mu_upper_bound_peak']:.4g}",
                     f"{c['robust_performance']['mu_lower_bound_peak']:.4g}",
                     f"{mimo['mu_upper_bound_peak']:.4g}", f"{mimo['mu_lower_bound_peak']:.4g}"}
    assert expected <= printed
    visible = html_module.unescape(re.sub(r"<[^>]+>", " ", re.sub(r'src="[^"]*"', "", html)))
    # no bare "mu = 2.5" anywhere; "mu = 1" is the robust-performance limit, not a computed number
    # ("SMC / mu = 1.02" is a ratio of working ranges)
    bare = re.findall(r"(?<!/ )\bmu (?:peak )?(?:=|is) ?([0-9][0-9.e+-]*)", visible)
    assert all(b.rstrip(".") == "1" for b in bare), bare


def _verdict(found, key):
    return next(c["verdict"] for c in found if c["key"] == key)


def _manifests(run_dir):
    return [read_artifact(run_dir / m).manifest for m in (design_smc.MANIFEST, design_mu.MANIFEST, analyze.MANIFEST,
                                                          simulate.MANIFEST)]


def test_verdicts_follow_the_numbers(run_dir, study):
    data = comparison.gather(*_manifests(run_dir))
    found = [c.__dict__ for c in comparison.judge(data).conclusions]
    # the stored artifact holds the same verdicts
    stored = _summary(run_dir, compare.MANIFEST)["conclusions"]
    assert [c["verdict"] for c in stored] == [c["verdict"] for c in found]
    # (a) from the rule, recomputed here from the simulate summary: mu better by > 5 % in both
    # the sum of IAE and the largest cross-coupling peak of case A -> holds; in one -> partly
    a = _summary(run_dir, simulate.MANIFEST)["cases"]["A"]
    iae = {c: sum(m["iae"] for m in r["channels"].values()) for c, r in a.items()}
    coup = {c: max(float(m["cross_coupling_peak"]) for m in r["channels"].values()) for c, r in a.items()}
    wins = [iae["mu"] < 0.95 * iae["smc"], coup["mu"] < 0.95 * coup["smc"]]
    assert _verdict(found, "a") == ("holds" if all(wins) else "partly holds" if any(wins) else "does not hold")
    assert _verdict(found, "d2") == "not tested here" and _verdict(found, "f") == "not tested here"


def _with_range(run_dir, wider):
    """compare.yaml's manifest with the verdicts recomputed for a forced working range."""
    data = comparison.gather(*_manifests(run_dir))
    big = {"largest_passing": 0.9, "smallest_failing": 1.0, "failing_reason": None}
    small = {"largest_passing": 0.3, "smallest_failing": 0.35, "failing_reason": None}
    data["range"] = {"smc": big, "mu": small} if wider == "smc" else {"smc": small, "mu": big}
    doc = copy.deepcopy(read_artifact(run_dir / compare.MANIFEST).manifest)
    doc["summary"] = comparison.judge(data).to_dict()
    return Artifact(run_dir / compare.MANIFEST, doc)


def test_rendered_verdict_follows_the_data(run_dir, study):
    # the chapter prints what compare.yaml holds: force SMC's range wider, then mu's
    section = next(s for s in SECTIONS if s.key == "comparison")
    env = environment()
    out = {}
    for wider in ("smc", "mu"):
        arts = dict(_run_data(run_dir, study).artifacts)
        arts[compare.MANIFEST] = _with_range(run_dir, wider)
        html, ctx = render_chapter(env, section, RunData(study, run_dir, arts))
        out[wider] = re.search(r'id="conclusion-b">.*?Verdict: <span class="verdict [a-z-]+">([a-z ]+)</span>',
                               html, re.S).group(1)
        assert ("SMC&#39;s range is wider" in html) is (wider == "smc")
        assert ctx["first_screen"]["headlines"][1].startswith("(b) ")
    assert out["mu"] == "does not hold" and out["smc"] in ("holds", "partly holds")


def test_sections_degrade_to_what_exists(run_dir, study, tmp_path):
    # without analyze and simulate artifacts: the comparison still renders (both designs exist),
    # says what is missing, and the verdicts that need simulation are "not tested here"
    d = tmp_path / "partial"
    shutil.copytree(run_dir, d)
    for name in ("analyze", "simulate"):
        for ext in (".yaml", ".npz"):
            (d / f"{name}{ext}").unlink()
    (d / "variants.yaml").unlink()  # made from the compare.yaml rerun here: stale, the report would refuse it
    compare.run(study, d)
    report.run(study, d)
    page = (d / report.HTML).read_text(encoding="utf-8")
    ids = re.findall(r'<section id="([a-z0-9-]+)" class="chapter', page)
    assert "comparison" in ids and "design-mu" in ids and "analysis" not in ids and "simulation" not in ids
    assert "Not in this run folder: closed-loop analysis, nonlinear simulation" in page
    chapter = re.search(r'<section id="comparison".*?</section>', page, re.S).group(0)
    for key in ("a", "b", "c"):
        assert re.search(rf'id="conclusion-{key}">.*?Verdict: <span class="verdict [a-z-]+">not tested here<',
                         chapter, re.S)
    assert "analyze (not in this run folder)" in page and "simulate (not in this run folder)" in page


def test_report_in_the_browser(run_dir, html, tmp_path):
    # the checks of tests/test_report_browser.py on the full page: every image decodes, no error,
    # no policy violation, the stylesheet applies, nothing on the console
    from test_report_browser import PROBE, _chromium, _run

    browser = _chromium()
    meta = f'<meta http-equiv="Content-Security-Policy" content="{CONTENT_SECURITY_POLICY}">'.replace("'", "&#39;")
    assert html.count(meta) == 1 and "<script" not in html
    probe_meta = meta.replace("default-src &#39;none&#39;;",
                              "default-src &#39;none&#39;; script-src &#39;unsafe-inline&#39;;")
    probe = run_dir / "probe.html"
    probe.write_text(html.replace(meta, probe_meta + "\n" + PROBE), encoding="utf-8")
    res = _run(browser, tmp_path / "profile", "--dump-dom", probe.as_uri())
    assert res.returncode == 0, res.stderr[-3000:]
    m = re.search(r"<title>PROBE:(.*?)</title>", res.stdout, re.S)
    assert m, res.stdout[:500] + res.stderr[-2000:]
    verdict = json.loads(html_module.unescape(m.group(1)))
    assert verdict["images"] == html.count("<img ") > 4  # the new chapters add figures
    assert verdict["broken"] == [] and verdict["errors"] == [] and verdict["violations"] == []
    assert verdict["css_rules"] > 10
    assert [line for line in res.stderr.splitlines() if ":CONSOLE" in line] == []


def test_compare_summary_round_trips_through_its_record(run_dir):
    # Expected: the compare stage's own manifest as yaml.safe_load reads it (the second reader): the summary read into
    # auvctl.comparison.Comparison and written back is the same mapping with the keys in the same order, so every
    # key the stage writes is a field of the record (Comparison, Row, Conclusion), and no more
    from auvctl.artifacts import to_plain
    from auvctl.comparison import Comparison, Conclusion, Row
    from auvctl.errors import ArtifactError
    s = yaml.safe_load((run_dir / compare.MANIFEST).read_text())["summary"]
    rec = Comparison.from_dict(s)
    assert rec.rows and all(isinstance(r, Row) for r in rec.rows)
    assert [c.key for c in rec.conclusions][:3] == ["a", "b", "c"] and all(isinstance(c, Conclusion) for c in rec.conclusions)
    back = to_plain(rec.to_dict())
    assert back == s and list(back) == list(s) and list(back["rows"][0]) == list(s["rows"][0])
    with pytest.raises(ArtifactError, match=r"rows\[0\]: expected the key 'winner'"):
        Comparison.from_dict({**s, "rows": [{k: v for k, v in s["rows"][0].items() if k != "winner"}]}, "compare.yaml")


def test_variants_summary_round_trips_through_its_record(run_dir):
    # Expected: the variants stage's own manifest as yaml.safe_load reads it (the second reader): the summary read
    # into VariantsSummary and written back (non-finite numbers as to_plain's strings) is the same mapping with the
    # keys in the same order, so every key the stage writes is a field of a record, and no more
    from auvctl.artifacts import to_plain
    from auvctl.errors import ArtifactError
    from auvctl.variant_records import VariantsSummary
    s = yaml.safe_load((run_dir / "variants.yaml").read_text())["summary"]
    rec = VariantsSummary.from_dict(s)
    assert rec.rows[0].variant == "study" and set(rec.variants) == {"short_window"}
    assert any(r.cases.get("A") is not None for r in rec.rows)
    back = to_plain(rec.to_dict())
    assert back == s and list(back) == list(s) and list(back["rows"][0]) == list(s["rows"][0])
    with pytest.raises(ArtifactError, match=r"^variants.yaml.rows\[0\].cases.A: expected the key 'status'.*variants stage"):
        row = s["rows"][0]
        VariantsSummary.from_dict({**s, "rows": [{**row, "cases": {"A": {"scenario": "x"}}}]})
