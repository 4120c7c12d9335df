"""The report stage: rendered from real run folders made by the linearize and design smc stages.

Expected values come from the artifacts themselves (the linearize and design smc
summaries, formatted as the CLI prints them), from auvctl.reference_study (the
study's published figures) and from the rules of the report (self-contained,
autoescaped, StrictUndefined, verified inputs, atomic output).
"""

import base64
import dataclasses
import hashlib
import os
import re
import shutil
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET
from html.parser import HTMLParser
from pathlib import Path

import jinja2
import numpy as np
import pytest
import yaml

from auvctl import reference_study
from auvctl.artifacts import read_artifact
from auvctl.errors import ArtifactError, StaleArtifactError
from auvctl.report import PIPELINE, SECTIONS, required_artifacts
from auvctl.report import figures
from auvctl.report.render import environment
from auvctl.report.section import pole_text, poles_text, sorted_poles
from auvctl.spec import builtin_spec_path, load_study
from auvctl.stages import design_smc, linearize, report

ROOT = Path(__file__).resolve().parent.parent
SVG_NS = "{http://www.w3.org/2000/svg}"
DATA_SVG = "data:image/svg+xml;base64,"


@pytest.fixture(scope="module")
def study():
    return load_study("study")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory, study):
    d = tmp_path_factory.mktemp("report_run")
    linearize.run(study, d)
    design_smc.run(study, d)
    report.run(study, d)
    return d


@pytest.fixture(scope="module")
def html(run_dir):
    return (run_dir / report.HTML).read_text(encoding="utf-8")


class _Tags(HTMLParser):
    """Every start tag with its attributes (the report must parse as HTML)."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.tags = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))

    handle_startendtag = handle_starttag


def _tags(text):
    p = _Tags()
    p.feed(text)
    p.close()
    return p.tags


def _copy_run(src, dst):
    shutil.copytree(src, dst)
    return dst


# --- content ---------------------------------------------------------------------------------

def test_key_numbers_are_in_the_report(run_dir, html):
    # values: the artifacts' own summaries; the trim force is formatted as the CLI prints it
    lin = read_artifact(run_dir / linearize.MANIFEST).summary
    smc = read_artifact(run_dir / design_smc.MANIFEST).summary
    tau_x = lin["trim"]["free_inputs"]["tau_X"]
    assert f"{tau_x:.2f} N" in html
    assert f"{reference_study.TRIM_SURGE_FORCE:g} N" in html  # the study's trim force beside it
    unstable = sum(p["kind"] == "unstable" for p in lin["poles"])
    assert re.search(rf"unstable open-loop poles</dt><dd>{unstable} \(reference study: 3", html)
    assert poles_text(lin["poles"]) in html  # summary box: every open-loop pole
    for p in lin["poles"]:
        assert f">{pole_text(p)}</td>" in html  # pole table
    assert poles_text(sorted_poles(smc["sliding_poles"])) in html  # slowest first
    assert poles_text(sorted_poles(smc["estimator"]["continuous_poles"])) in html
    assert f"{smc['reaching']['region_radius']:.4g}" in html
    assert f"{smc['rho']:g}" in html
    for fin in lin["vehicle"]["fins"]:
        assert f"<td>{fin}</td>" in html
    for group in lin["published_control_derivatives"]:
        for v in group["values"]:
            assert f"{v['model']:.5g}" in html


def test_reference_study_is_labelled_and_explained(html):
    # the study's numbers (auvctl.reference_study) appear beside this vehicle's, labelled as its own
    assert "reference study (its own, unpublished vehicle)" in html
    assert "0.3433 ± 0.3317j" in html and "0.7625" in html
    for name, gain in reference_study.LOW_FREQUENCY_GAIN.items():
        assert f"{name}: " in html and f"against {gain:g} in the study" in html
    assert "Why this vehicle and the reference study differ" in html
    # the NPS AUV II at 3 m/s: no unstable pole (summary), so the text must say it is stable
    assert "open-loop stable apart from the integrator at the origin" in html
    assert "The study&#39;s model has 3 unstable poles" in html


def test_explanation_follows_the_numbers(run_dir):
    # the paragraph is built from the numbers: give this vehicle the study's own poles (a
    # synthetic summary) and it must say the counts agree but the vehicles still differ
    from auvctl.report.linearize_sections import explanation
    s = yaml.safe_load(yaml.safe_dump(read_artifact(run_dir / linearize.MANIFEST).summary))
    s["poles"] = [{"re": complex(p).real, "im": complex(p).imag} for p in reference_study.POLES]
    text = " ".join(explanation(s, "X", 3.0))
    assert "This vehicle has 3 unstable poles" in text
    assert "Both models have 3 unstable poles" in text and "no check of this model" in text
    assert "open-loop stable" not in text


def test_every_stage_section_and_the_appendix(run_dir, html):
    tags = _tags(html)
    ids = [a["id"] for t, a in tags if t == "section" and "chapter" in a.get("class", "")]
    # this run folder has linearize and design smc only: the chapters whose artifacts exist
    present = {linearize.MANIFEST, design_smc.MANIFEST}
    rendered = [s.key for s in SECTIONS if {name for name, _ in s.requires} <= present]
    assert ids == rendered + ["provenance"]
    doc = read_artifact(run_dir / report.MANIFEST, kind=report.KIND)
    assert doc.summary["sections"] == rendered
    assert doc.summary["stages_present"] == ["linearize", "design smc"]
    # the default study has variants, so their stage is expected too
    assert doc.summary["stages_missing"] == ["design mu", "analyze", "simulate", "compare", "variants", "campaign"]
    # every pipeline stage has a report section now
    assert doc.summary["stages_without_section"] == []
    for stage in ("design mu", "analyze", "simulate"):
        assert f"{stage} (not in this run folder)" in html
    # appendix: every artifact used with its full hashes, command, spec hash, versions
    for name in (linearize.MANIFEST, design_smc.MANIFEST):
        art = read_artifact(run_dir / name)
        assert art.sha256 in html
        for data_file, digest in art.manifest["files"].items():
            assert digest in html
        assert art.provenance["spec"]["sha256"] in html
    assert "numpy " + np.__version__ in html and "slycot" in html


def test_report_manifest(run_dir):
    art = read_artifact(run_dir / report.MANIFEST, kind=report.KIND)
    parents = art.provenance["parents"]
    assert [p["kind"] for p in parents] == [linearize.KIND, design_smc.KIND]
    assert [p["path"] for p in parents] == [linearize.MANIFEST, design_smc.MANIFEST]
    data = (run_dir / report.HTML).read_bytes()
    assert art.summary["html_sha256"] == hashlib.sha256(data).hexdigest()
    assert art.provenance["parameters"]["renderer"]["jinja2"] == jinja2.__version__


def test_report_summary_round_trips_through_its_record(run_dir):
    # Expected: the report stage's own manifest as yaml.safe_load reads it (the second reader): the summary read
    # into ReportSummary and written back is the same mapping with the keys in the same order, so every key the
    # stage writes is a field of the record, and no more; the page's sha256 and size are those of report.html
    # (hashlib on the file); a missing key is named with the file
    import yaml

    from auvctl.errors import ArtifactError
    from auvctl.report_records import ReportSummary
    s = yaml.safe_load((run_dir / report.MANIFEST).read_text())["summary"]
    rec = ReportSummary.from_dict(s)
    data = (run_dir / rec.html).read_bytes()
    assert rec.html_sha256 == hashlib.sha256(data).hexdigest() and rec.html_bytes == len(data)
    assert rec.sections and "linearize" in rec.stages_present
    back = rec.to_dict()
    assert back == s and list(back) == list(s)
    with pytest.raises(ArtifactError, match=r"^report.yaml: expected the key 'html_bytes'.*report stage"):
        ReportSummary.from_dict({k: v for k, v in s.items() if k != "html_bytes"})


# --- self-contained page ---------------------------------------------------------------------

def _svgs(html):
    out = []
    for tag, attrs in _tags(html):
        if tag == "img":
            src = attrs.get("src", "")
            assert src.startswith(DATA_SVG), src[:60]
            assert attrs.get("alt"), "every figure has alt text"
            out.append(base64.b64decode(src[len(DATA_SVG):], validate=True).decode("utf-8"))
    return out


def test_every_figure_is_a_valid_embedded_svg(html):
    svgs = _svgs(html)
    # one figure per pole map (2), mode shapes and singular values (report design)
    assert len(svgs) == 4
    for svg in svgs:
        root = ET.fromstring(svg)
        assert root.tag == SVG_NS + "svg"
        assert float(root.get("width").rstrip("pt")) > 0 and float(root.get("height").rstrip("pt")) > 0
        assert root.findall(f".//{SVG_NS}path"), "the figure draws something"
    assert "<svg" not in html  # figures are images, never inline markup


_EXTERNAL = re.compile(r"""(?:src|href|xlink:href)\s*=\s*["']?\s*(?:https?:|//|file:|ftp:)""", re.I)


def test_no_external_resource_and_no_script(html):
    for tag, attrs in _tags(html):
        assert tag not in ("script", "link", "iframe", "object", "embed", "base"), tag
        for name in ("src", "href"):
            value = attrs.get(name)
            if value is not None:
                assert value.startswith(("data:", "#")), (tag, name, value[:60])
    assert not _EXTERNAL.search(html)
    assert "@import" not in html and not re.search(r"url\(\s*['\"]?(?!data:)", html)
    assert '<meta http-equiv="Content-Security-Policy" content="default-src &#39;none&#39;' in html
    for svg in _svgs(html):  # namespace URIs are identifiers, never fetched; links would be
        assert not _EXTERNAL.search(svg)
        assert "<image" not in svg


# --- templating rules ------------------------------------------------------------------------

def test_autoescape_and_subset_of_stages(tmp_path):
    # a study whose description is markup: it must appear escaped; only linearize has run, so the
    # design smc chapter is left out (no placeholder) and the summary says it is missing
    for name in ("study", "nps_auv2"):
        shutil.copy(builtin_spec_path(name), tmp_path / f"{name}.yaml")
    data = yaml.safe_load((tmp_path / "study.yaml").read_text())
    evil = '<script>alert("x")</script> & <b>bold</b>'
    data["description"] = evil
    (tmp_path / "study.yaml").write_text(yaml.safe_dump(data))
    study = load_study(tmp_path / "study.yaml")
    out = tmp_path / "out"
    linearize.run(study, out)
    manifest = report.run(study, out)
    html = (out / report.HTML).read_text(encoding="utf-8")
    assert "<script" not in html and "<b>bold" not in html
    assert "&lt;script&gt;alert(&#34;x&#34;)&lt;/script&gt; &amp; &lt;b&gt;bold&lt;/b&gt;" in html
    ids = [a["id"] for t, a in _tags(html) if t == "section" and "chapter" in a.get("class", "")]
    assert ids == ["vehicle", "open-loop", "provenance"]
    assert "Sliding mode design" not in html
    assert "design smc (not in this run folder)" in html
    art = read_artifact(manifest)
    assert [p["kind"] for p in art.provenance["parents"]] == [linearize.KIND]
    assert art.summary["stages_missing"] == ["design smc", "design mu", "analyze", "simulate", "compare", "variants",
                                             "campaign"]


def test_environment_is_strict_and_escapes():
    env = environment()
    assert env.undefined is jinja2.StrictUndefined
    with pytest.raises(jinja2.UndefinedError):
        env.from_string("{{ missing }}").render()
    assert env.from_string("{{ x }}").render(x="<i>") == "&lt;i&gt;"
    # every section template names variables its context must supply
    for section in SECTIONS:
        with pytest.raises(jinja2.UndefinedError):
            env.get_template(section.template).render()


def test_missing_context_variable_stops_the_stage(run_dir, tmp_path, monkeypatch):
    # a context function that forgets a variable its template uses makes the stage fail
    # (StrictUndefined), and the report already on disk is left as it was
    d = _copy_run(run_dir, tmp_path / "run")
    before = (d / report.HTML).read_bytes()
    smc = next(s for s in SECTIONS if s.key == "design-smc")

    def forgetful(run):
        ctx = smc.context(run)
        del ctx["region_radius"]
        return ctx

    patched = tuple(dataclasses.replace(s, context=forgetful) if s is smc else s for s in SECTIONS)
    monkeypatch.setattr(report, "SECTIONS", patched)
    with pytest.raises(jinja2.UndefinedError, match="region_radius"):
        report.run(load_study("study"), d)
    assert (d / report.HTML).read_bytes() == before


def test_templates_resolve_through_the_package_resources():
    from importlib import resources
    env = environment()
    names = env.loader.list_templates()
    for section in SECTIONS:
        assert section.template in names
    assert {"report.html.j2", "report.css", "provenance.j2", "_macros.j2"} <= set(names)
    assert env.get_template("report.css").render() == resources.files("auvctl.templates").joinpath(
        "report.css").read_text(encoding="utf-8")
    with pytest.raises(jinja2.TemplateNotFound):
        env.get_template("../auvctl/__init__.py")


# --- verified inputs, atomic output ----------------------------------------------------------

def test_tampered_data_file_is_refused(run_dir, tmp_path, study):
    d = _copy_run(run_dir, tmp_path / "run")
    before = (d / report.HTML).read_bytes()
    npz = (d / linearize.MANIFEST).with_suffix(".npz")
    raw = bytearray(npz.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    npz.write_bytes(bytes(raw))
    with pytest.raises(StaleArtifactError, match="linearize.npz"):
        report.run(study, d)
    assert (d / report.HTML).read_bytes() == before


def test_edited_parent_manifest_is_refused(run_dir, tmp_path, study):
    # design_smc.yaml records the sha256 of linearize.yaml: editing a number in it is detected
    d = _copy_run(run_dir, tmp_path / "run")
    path = d / linearize.MANIFEST
    doc = yaml.safe_load(path.read_text())
    doc["summary"]["trim"]["free_inputs"]["tau_X"] = 416.0
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    with pytest.raises(StaleArtifactError, match="linearize.yaml"):
        report.run(study, d)


def test_artifacts_of_another_spec_are_refused(run_dir, tmp_path):
    # the fins table comes from the spec: a spec that changed after the stages ran is refused
    d = _copy_run(run_dir, tmp_path / "run")
    for name in ("study", "nps_auv2"):
        shutil.copy(builtin_spec_path(name), tmp_path / f"{name}.yaml")
    data = yaml.safe_load((tmp_path / "nps_auv2.yaml").read_text())
    data["fins"][0]["area"] *= 2.0
    (tmp_path / "nps_auv2.yaml").write_text(yaml.safe_dump(data))
    with pytest.raises(StaleArtifactError, match="made from a different vehicle spec"):
        report.run(load_study(tmp_path / "study.yaml"), d)


def test_empty_folder_is_an_error(tmp_path, study):
    with pytest.raises(ArtifactError, match="no artifact to report") as info:
        report.run(study, tmp_path)
    assert not isinstance(info.value, StaleArtifactError)
    assert not (tmp_path / report.HTML).exists()


def test_report_is_written_atomically(run_dir, tmp_path, study, monkeypatch):
    d = _copy_run(run_dir, tmp_path / "run")
    report.run(study, d)
    expected = {"linearize.yaml", "linearize.npz", "design_smc.yaml", "design_smc.npz",
                report.HTML, report.MANIFEST}
    assert {p.name for p in d.iterdir()} == expected  # no temporary file left behind
    before = (d / report.HTML).read_bytes()

    def no_rename(src, dst):
        raise OSError("disk full (simulated)")

    # an interrupted write leaves the previous report intact and no temporary file
    monkeypatch.setattr(os, "replace", no_rename)
    with pytest.raises(OSError, match="simulated"):
        report.run(study, d)
    monkeypatch.undo()
    assert (d / report.HTML).read_bytes() == before
    assert {p.name for p in d.iterdir()} == expected


# --- building blocks -------------------------------------------------------------------------

def test_pole_text():
    # a conjugate pair is written once; real poles as plain numbers; -0.0 prints as 0
    assert poles_text([complex(-1, 2), complex(-1, -2), -3.0, -0.0]) == "-1 ± 2j, -3, 0"
    assert poles_text([complex(-2, 4e-15), complex(-2, -4e-15)]) == "-2, -2"  # round-off is real
    assert [pole_text(p) for p in sorted_poles([-3, complex(-1, -2), complex(-1, 2)])] == ["-1+2j", "-1-2j", "-3"]
    assert pole_text({"re": 0.5, "im": -0.25}) == "0.5-0.25j"
    assert pole_text([1.0, 0.0]) == "1"


def test_number_filter():
    # table cells: a negative number that rounds to zero loses its sign; None reads n/a
    from auvctl.report.render import num, vec
    assert num(-0.004, ".1f") == "0.0" and num(-0.04, ".1f") == "0.0"
    assert num(-0.06, ".1f") == "-0.1" and num(-1e-20) == "-1e-20" and num(None) == "n/a"
    assert num(True) == "yes" and vec([1, -0.0, 2.5]) == "[1, 0, 2.5]"


def test_figures_are_pure_svg():
    # same data, same SVG (fixed id salt, no date); labelled axes with units
    poles = [complex(-1, 1), complex(-1, -1), 0.5]
    a = figures.pole_map([("model", poles)], title="t")
    assert a == figures.pole_map([("model", poles)], title="t")
    assert ET.fromstring(a).tag == SVG_NS + "svg"
    with pytest.raises(ValueError, match="shapes must be"):
        figures.mode_shapes(np.ones((3, 2)), ["a", "b"], ["m1", "m2"])


def test_registry_is_consistent():
    keys = [s.key for s in SECTIONS]
    assert len(keys) == len(set(keys)) and all(re.fullmatch(r"[a-z0-9-]+", k) for k in keys)
    from auvctl.stages import (analyze, campaign, compare, design_mu, mission, robustness, schedule, simulate, sweep,
                               variants)
    assert required_artifacts() == {linearize.MANIFEST: linearize.KIND, design_smc.MANIFEST: design_smc.KIND,
                                    design_mu.MANIFEST: design_mu.KIND, analyze.MANIFEST: analyze.KIND,
                                    simulate.MANIFEST: simulate.KIND, compare.MANIFEST: compare.KIND,
                                    variants.MANIFEST: variants.KIND, campaign.MANIFEST: campaign.KIND,
                                    sweep.MANIFEST: sweep.KIND, robustness.MANIFEST: robustness.KIND,
                                    schedule.MANIFEST: schedule.KIND, mission.MANIFEST: mission.KIND}
    assert all(s.stage in PIPELINE for s in SECTIONS)


# --- installed copy --------------------------------------------------------------------------

def test_installed_wheel_finds_its_templates(tmp_path):
    # build a wheel from a snapshot of the sources, install it in a fresh venv (no system
    # site-packages, so the editable checkout is invisible) and render a report there: the
    # templates must come from the installed package through importlib.resources
    src = tmp_path / "src"
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")
    for name in ("auvctl", "templates", "specs"):
        shutil.copytree(ROOT / name, src / name, ignore=ignore)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    wheels = tmp_path / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(wheels), str(src)],
                   check=True, capture_output=True, timeout=300)
    (wheel,) = wheels.glob("auvctl-*.whl")
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=120)
    py = venv / "bin" / "python"
    res = subprocess.run([str(py), "-m", "pip", "install", "-q", str(wheel)], capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    out = tmp_path / "run"
    script = textwrap.dedent(f"""
        import importlib.resources, auvctl
        from auvctl.spec import load_study
        from auvctl.stages import design_smc, linearize, report
        study = load_study("study")
        for stage in (linearize, design_smc, report):
            stage.run(study, {str(out)!r})
        print(auvctl.__file__)
        print(importlib.resources.files("auvctl.templates"))
    """)
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    res = subprocess.run([str(py), "-I", "-c", script], capture_output=True, text=True, cwd=tmp_path,
                         env=env, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    module_file, templates_dir = res.stdout.split()
    assert module_file.startswith(str(venv)) and templates_dir.startswith(str(venv))
    html = (out / report.HTML).read_text(encoding="utf-8")
    assert html.count('<img src="data:image/svg+xml;base64,') == 4
    assert "font-variant-numeric" in html  # the stylesheet came through the resource loader
