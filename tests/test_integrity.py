"""No trusted edit, no lost data: hashes over every artifact, the parent check, the lock, OS errors.

Expected values come from the definitions (sha256 of the files' bytes by hashlib; the
manifest self-hash as sha256 of the canonical JSON of the manifest read back without
its key, recomputed here with json + hashlib), from the artifacts themselves (a refused
edit must leave the numbers the stage computed), and from the rules of auvctl.atomic
(nothing half-written, no temporary left, the lock taken before any computation).
"""

import errno
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from auvctl import atomic
from auvctl.artifacts import MANIFEST_HASH_KEY, read_artifact, write_artifact, make_provenance
from auvctl.cli import main
from auvctl.errors import IntegrityError, OutputError
from auvctl.pipeline import CAMPAIGN, check_parents, run_pipeline, run_stage, stage, why_stale
from auvctl.spec import builtin_spec_path, load_study

FAST_MU = {"frequency": {"min": 1e-3, "max": 1e3, "points": 30}, "max_iterations": 2, "patience": 1,
           "verification_points": 60}
FAST_SIM = {"controllers": ["smc", "mu"], "scenarios": [{
    "name": "A", "duration": 6.0, "noise_power": 1e-6,
    "references": {"psi": {"kind": "ramp", "start": 1.0, "rate": 0.1, "amplitude": 0.05}}}]}
CAMPAIGN_SPEC = {
    "samples": 4, "seed": 11, "chunk_size": 2, "scenarios": ["A"], "controllers": ["smc"],
    "pass_criteria": {"steady_state_error_max": 0.05, "peak_error_max": 0.12},
    "parameters": [{"name": "hull.Muw", "distribution": "uniform", "low": 0.7, "high": 1.3},
                   {"name": "current.speed", "distribution": "uniform", "low": 0.0, "high": 0.3,
                    "mode": "absolute"}]}
NO_REPORT = ["linearize", "design smc", "design mu", "analyze", "simulate"]
SMALL = ["linearize", "design smc", "report"]


def _write_spec(path: Path, edit=None):
    data = yaml.safe_load(builtin_spec_path("study").read_text())
    data["design_mu"] = FAST_MU
    data["simulate"] = FAST_SIM
    data["campaign"] = CAMPAIGN_SPEC
    if edit:
        edit(data)
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def spec_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("integrity")
    (d / "nps_auv2.yaml").write_text(builtin_spec_path("nps_auv2").read_text())
    _write_spec(d / "study.yaml")
    study = load_study(d / "study.yaml")
    run_pipeline(study, d / "run", only=NO_REPORT)
    # a small folder with a report (linearize, design smc, report: a quick page to render)
    (d / "small").mkdir()
    for name in ("linearize", "design_smc"):
        for ext in (".yaml", ".npz"):
            shutil.copy(d / "run" / (name + ext), d / "small" / (name + ext))
    run_pipeline(study, d / "small", only=SMALL)
    return d


@pytest.fixture()
def run(spec_dir, tmp_path):
    """A private copy of the module's run folder (every stage but report up to date with study.yaml)."""
    return Path(shutil.copytree(spec_dir / "run", tmp_path / "run"))


@pytest.fixture()
def small(spec_dir, tmp_path):
    """A private copy of the module's small run folder (linearize, design smc, report)."""
    return Path(shutil.copytree(spec_dir / "small", tmp_path / "small"))


def _cli(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def _dot_files(folder: Path):
    return sorted(p.name for p in folder.rglob(".*"))


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _dead_pid() -> int:
    p = subprocess.Popen(["true"])
    p.wait()
    return p.pid


# --- finding 1: a manifest's own content is hashed --------------------------------------------

def test_manifest_self_hash_is_the_canonical_json_of_the_rest(run, small):
    # definition (auvctl.artifacts docstring), recomputed with json + hashlib
    for path in (run / "linearize.yaml", run / "design_mu.yaml", run / "simulate.yaml", small / "report.yaml"):
        doc = yaml.safe_load(path.read_text())
        recorded = doc.pop(MANIFEST_HASH_KEY)
        text = json.dumps(doc, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
        assert recorded == hashlib.sha256(text.encode("ascii")).hexdigest()


def test_edited_summary_is_refused_and_the_pipeline_makes_it_again(spec_dir, run):
    path = run / "design_mu.yaml"
    truth = yaml.safe_load(path.read_text())["summary"]
    # robust performance is mu upper bound < 1 (method.md 4); the fast design does not reach it
    assert truth["robust_performance_achieved"] is (truth["mu_true_plant"]["mu_upper_bound_peak"] < 1.0) is False
    path.write_text(path.read_text().replace("robust_performance_achieved: false",
                                             "robust_performance_achieved: true"))
    res = _cli("show", path)
    assert res.exit_code == 1 and "Traceback" not in res.output
    assert res.output.startswith(f"Error: {path}: its content was edited after it was written (manifest_sha256 ")
    # a child stage run alone refuses it, naming the stage to rerun
    res = _cli("analyze", spec_dir / "study.yaml", "-o", run)
    assert res.exit_code == 1
    assert res.output.strip().endswith("auvctl analyze refused it: rerun `auvctl design mu` first (or `auvctl run`)")
    # the pipeline does not skip it as up to date: it makes it again, and the log says why
    outcomes = {o.name: o for o in run_pipeline(load_study(spec_dir / "study.yaml"), run, only=NO_REPORT[:3])}
    assert outcomes["design mu"].ran and outcomes["design mu"].reason.startswith(
        f"artifact not usable ({path}: its content was edited after it was written")
    assert not outcomes["linearize"].ran and not outcomes["design smc"].ran
    again = read_artifact(path).summary
    assert again["robust_performance_achieved"] is False
    assert again["mu_true_plant"]["mu_upper_bound_peak"] == pytest.approx(truth["mu_true_plant"]["mu_upper_bound_peak"])


def test_edited_linearize_manifest_is_refused(spec_dir, run):
    path = run / "linearize.yaml"
    doc = yaml.safe_load(path.read_text())
    doc["summary"]["trim"]["free_inputs"]["tau_X"] = 416.0
    path.write_text(yaml.safe_dump(doc, sort_keys=False))  # keeps the old manifest_sha256
    with pytest.raises(IntegrityError, match="linearize.yaml: its content was edited"):
        read_artifact(path)
    assert why_stale(stage("linearize"), load_study(spec_dir / "study.yaml"), run).startswith(
        f"artifact not usable ({path}: its content was edited")
    res = _cli("design", "smc", spec_dir / "study.yaml", "-o", run)
    assert res.exit_code == 1 and "rerun `auvctl linearize` first" in res.output
    # a removed self-hash is refused too (it could otherwise hide any edit)
    doc.pop(MANIFEST_HASH_KEY)
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    with pytest.raises(IntegrityError, match="has no manifest_sha256"):
        read_artifact(path)


# --- finding 3: report.html is covered ---------------------------------------------------------

def test_report_page_is_hashed_and_an_edited_page_is_rendered_again(spec_dir, small):
    run = small
    html, manifest = run / "report.html", run / "report.yaml"
    assert read_artifact(manifest).manifest["files"] == {"report.html": _sha256(html)}
    before = html.read_bytes()
    html.write_bytes(before.replace(b"</body>", b"<p>all controllers pass</p></body>"))
    res = _cli("show", manifest)
    assert res.exit_code == 1
    assert res.output.strip() == (f"Error: {manifest}: its data file {html} changed after it was written "
                                  f"(sha256 differs); rerun the stage")
    outcomes = {o.name: o for o in run_pipeline(load_study(spec_dir / "study.yaml"), run, only=SMALL)}
    assert [n for n, o in outcomes.items() if o.ran] == ["report"]
    assert f"{html} changed after it was written" in outcomes["report"].reason
    assert b"all controllers pass" not in html.read_bytes()
    assert read_artifact(manifest).manifest["files"]["report.html"] == _sha256(html)


def test_kill_between_page_and_manifest_is_repaired_by_the_next_run(spec_dir, small, tmp_path):
    # a real SIGKILL at the worst moment: report.html of spec B renamed into place, report.yaml
    # of spec B not yet; the next run (spec A) must notice and render spec A's page again
    spec_b = _write_spec(tmp_path / "study.yaml", lambda d: d.__setitem__("description", "version B"))
    shutil.copy(spec_dir / "nps_auv2.yaml", tmp_path / "nps_auv2.yaml")
    script = textwrap.dedent(f"""
        import os, signal
        from auvctl import atomic
        from auvctl.pipeline import run_pipeline
        from auvctl.spec import load_study
        replace = os.replace
        def killing_replace(src, dst):
            if str(dst).endswith("report.yaml"):
                os.kill(os.getpid(), signal.SIGKILL)
            replace(src, dst)
        atomic.os.replace = killing_replace
        run_pipeline(load_study({str(spec_b)!r}), {str(small)!r}, only={SMALL!r})
    """)
    run = small
    old_manifest = (run / "report.yaml").read_bytes()
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300,
                          env={**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"})
    assert proc.returncode == -signal.SIGKILL, proc.stderr[-2000:]
    assert (run / "report.yaml").read_bytes() == old_manifest  # the old manifest ...
    assert "version B" in (run / "report.html").read_text()  # ... next to the new page
    leftovers = _dot_files(run)
    assert ".lock" in leftovers and any(n.startswith(".report.yaml.") and n.endswith(".tmp") for n in leftovers)
    with pytest.raises(IntegrityError, match="report.html changed after it was written"):
        read_artifact(run / "report.yaml")
    # the next run resumes: it takes the dead run's lock, removes its temporary, renders the page again
    outcomes = {o.name: o for o in run_pipeline(load_study(spec_dir / "study.yaml"), run, only=SMALL)}
    assert [n for n, o in outcomes.items() if o.ran] == ["report"]
    assert "version B" not in (run / "report.html").read_text()
    assert read_artifact(run / "report.yaml").manifest["files"]["report.html"] == _sha256(run / "report.html")
    assert _dot_files(run) == []


# --- finding 2: campaign chunks are covered --------------------------------------------------

def test_campaign_chunks_are_hashed_and_an_edited_chunk_is_computed_again(spec_dir, run):
    study = load_study(spec_dir / "study.yaml")
    path = run_stage("campaign", study, run, workers=1)
    art = read_artifact(path)
    chunks = {k: v for k, v in art.manifest["files"].items() if k.startswith("campaign/")}
    assert len(chunks) == 2  # 4 samples in chunks of 2
    for name, digest in chunks.items():
        assert digest == _sha256(run / name)
    rate = art.summary["results"]["A"]["smc"]["success_rate"]
    metrics = art.arrays["metrics"]
    # edit one chunk: every sample of it now fails (its own _sha256 left as it was)
    chunk = run / sorted(chunks)[0]
    with np.load(chunk) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["metrics"][..., 0] = 0.0  # "passed"
    np.savez(chunk, **arrays)
    res = _cli("show", path)
    assert res.exit_code == 1 and res.output.strip() == (
        f"Error: {path}: its data file {chunk} changed after it was written (sha256 differs); rerun the stage")
    # resuming the campaign refuses the chunk, says so, and computes it again: same numbers as before
    log = []
    path = run_stage("campaign", study, run, progress=log.append, workers=1)
    assert any(f"chunk {chunk} refused: edited or damaged after it was written" in m for m in log)
    assert any("resuming, 2 samples already done" in m for m in log)
    again = read_artifact(path)
    assert again.summary["results"]["A"]["smc"]["success_rate"] == rate
    assert np.array_equal(again.arrays["metrics"], metrics)
    # a valid chunk copied from another campaign's folder is refused too (the hash binds the folder)
    from auvctl.campaign.executor import read_chunk
    other = run / "campaign" / "0123456789abcdef"
    other.mkdir()
    shutil.copy(chunk, other / chunk.name)
    assert read_chunk(chunk, [0, 1])[1] is None
    assert read_chunk(other / chunk.name, [0, 1])[1] == "edited or damaged after it was written (its sha256 differs)"


# --- finding 4: a stage run alone checks that its parents were made from this spec --------------

def test_parents_of_another_operating_point_are_refused(spec_dir, tmp_path):
    out = tmp_path / "out"
    shutil.copy(spec_dir / "nps_auv2.yaml", tmp_path / "nps_auv2.yaml")
    slow = _write_spec(tmp_path / "slow.yaml", lambda d: d["operating_point"].__setitem__("speed", 2.5))
    assert _cli("linearize", slow, "-o", out).exit_code == 0
    res = _cli("design", "smc", spec_dir / "study.yaml", "-o", out)
    assert res.exit_code == 1
    assert res.output.strip() == (
        f"Error: {out / 'linearize.yaml'}: not made from {spec_dir / 'study.yaml'} (spec section "
        f"'operating_point' changed: operating_point.speed 2.5 -> 3), so design smc cannot use it; rerun "
        f"`auvctl linearize` first (or `auvctl run`)")
    assert not (out / "design_smc.yaml").exists()
    # with the spec it was made from, it is accepted; the artifact records its inputs, so
    # `auvctl run` with that spec would skip both stages
    assert _cli("design", "smc", slow, "-o", out).exit_code == 0
    for name in ("linearize", "design smc"):
        assert why_stale(stage(name), load_study(slow), out) is None


def test_a_changed_vehicle_is_not_simulated_around_the_old_trim(spec_dir, run, tmp_path):
    (tmp_path / "nps_auv2.yaml").write_text((spec_dir / "nps_auv2.yaml").read_text())
    vehicle = yaml.safe_load((tmp_path / "nps_auv2.yaml").read_text())
    vehicle["body"]["inertia"]["Ixx"] = 2100.0
    (tmp_path / "nps_auv2.yaml").write_text(yaml.safe_dump(vehicle, sort_keys=False))
    spec = _write_spec(tmp_path / "study.yaml")
    res = _cli("simulate", spec, "-o", run, "-c", "smc")
    assert res.exit_code == 1
    assert res.output.strip() == (
        f"Error: {run / 'linearize.yaml'}: not made from {spec} (vehicle spec changed: (vehicle) "
        f"body.inertia.Ixx 2038 -> 2100), so simulate cannot use it; rerun `auvctl linearize` first (or "
        f"`auvctl run`)")


def test_parents_of_another_auvctl_version_are_refused(spec_dir, run, monkeypatch):
    import auvctl.pipeline
    monkeypatch.setattr(auvctl.pipeline, "__version__", "99.0")
    res = _cli("report", spec_dir / "study.yaml", "-o", run)
    assert res.exit_code == 1 and "auvctl version changed" in res.output
    assert "rerun `auvctl linearize` first" in res.output


def test_simulate_with_a_controller_subset_is_not_the_pipelines_simulate(spec_dir, run):
    study = load_study(spec_dir / "study.yaml")
    assert _cli("simulate", spec_dir / "study.yaml", "-o", run, "-c", "smc").exit_code == 0
    assert why_stale(stage("simulate"), study, run) == "options changed ({'controllers': ['smc']} -> none)"
    # but it is made from this spec: the report may use it (the check `auvctl report` applies)
    check_parents(stage("report"), study, run)


def test_campaign_is_a_checked_stage(spec_dir, run, tmp_path):
    # campaign reads the simulate section: a campaign of an older scenario is refused by the report
    assert CAMPAIGN.sections == ("campaign", "simulate")
    run_stage("campaign", load_study(spec_dir / "study.yaml"), run, workers=1)
    shutil.copy(spec_dir / "nps_auv2.yaml", tmp_path / "nps_auv2.yaml")
    longer = _write_spec(tmp_path / "study.yaml", lambda d: d["simulate"]["scenarios"][0].__setitem__("duration", 7.0))
    run_pipeline(load_study(longer), run, only=["simulate"])
    res = _cli("report", longer, "-o", run)
    assert res.exit_code == 1
    assert res.output.strip() == (
        f"Error: {run / 'campaign.yaml'}: not made from {longer} (spec section 'simulate' changed: "
        f"simulate.scenarios[0].duration 6 -> 7), so report cannot use it; rerun `auvctl campaign` first (or "
        f"remove campaign.yaml)")


# --- finding 7: one writer per run folder ------------------------------------------------------

def test_second_writer_is_refused_and_a_dead_holder_is_harmless(spec_dir, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time\nfrom auvctl.atomic import run_folder_lock\n"
         f"with run_folder_lock({str(out)!r}):\n    print('locked', flush=True)\n    time.sleep(120)\n"],
        stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        res = _cli("linearize", spec_dir / "study.yaml", "-o", out)
        assert res.exit_code == 1
        assert res.output.strip() == (f"Error: {out}: folder in use by pid {holder.pid} (another auvctl command "
                                      f"is writing there); wait until it has finished, or write to another "
                                      f"folder (-o)")
        assert not (out / "linearize.yaml").exists()
    finally:
        holder.kill()  # SIGKILL: the lock file stays, the kernel releases the lock
        holder.wait()
    assert (out / ".lock").exists()
    res = _cli("linearize", spec_dir / "study.yaml", "-o", out)
    assert res.exit_code == 0, res.output
    assert _dot_files(out) == []


def test_lock_is_reentrant_and_removed(tmp_path):
    with atomic.run_folder_lock(tmp_path):
        with atomic.run_folder_lock(tmp_path):
            assert (tmp_path / ".lock").read_text().strip() == str(os.getpid())
        assert (tmp_path / ".lock").exists()
    assert not (tmp_path / ".lock").exists()


# --- finding 12: OS errors -------------------------------------------------------------------

def test_disk_full_while_writing_the_manifest_leaves_nothing(spec_dir, tmp_path, monkeypatch):
    # ENOSPC from fsync of the manifest's temporary, after the NPZ was staged for real
    out = tmp_path / "out"
    fsync = os.fsync

    def full_disk(fd):
        if os.readlink(f"/proc/self/fd/{fd}").rsplit("/", 1)[-1].startswith(".linearize.yaml."):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        fsync(fd)

    monkeypatch.setattr(os, "fsync", full_disk)
    res = _cli("linearize", spec_dir / "study.yaml", "-o", out)
    assert res.exit_code == 1 and "Traceback" not in res.output
    assert res.output.splitlines()[-1] == (f"Error: {out / 'linearize.yaml'}: cannot write (No space left on "
                                           f"device); nothing was written")
    assert not out.exists()  # no NPZ without a manifest, no temporary, not even the empty folder


def test_failed_write_keeps_the_previous_artifact(spec_dir, run, monkeypatch):
    before = {p.name: p.read_bytes() for p in run.iterdir()}
    real = atomic._stage

    def stage_or_fail(path, data):
        if path.name == "linearize.yaml":
            raise OSError(errno.EDQUOT, os.strerror(errno.EDQUOT))
        return real(path, data)

    monkeypatch.setattr(atomic, "_stage", stage_or_fail)
    with pytest.raises(OutputError, match="linearize.yaml: cannot write \\(Disk quota exceeded\\)"):
        run_pipeline(load_study(spec_dir / "study.yaml"), run, force=True, only=["linearize"])
    assert {p.name: p.read_bytes() for p in run.iterdir()} == before


def test_unwritable_output_folder_is_refused_before_computing(spec_dir, tmp_path, monkeypatch):
    import auvctl.stages.linearize as lin

    def no_trim(*args, **kwargs):
        raise AssertionError("the stage computed before its output folder was checked")

    monkeypatch.setattr(lin, "trim", no_trim)
    # a path through a regular file cannot be a folder (fails for root too)
    (tmp_path / "file").write_text("")
    res = _cli("linearize", spec_dir / "study.yaml", "-o", tmp_path / "file" / "out")
    assert res.exit_code == 1 and res.output.strip() == (
        f"Error: {tmp_path / 'file' / 'out'}: cannot create the output folder (Not a directory); "
        f"nothing was computed")
    # a folder that refuses new files (read-only, no permission: EACCES from open)
    ro = tmp_path / "ro"
    ro.mkdir()
    real_open = os.open

    def read_only(path, flags, *args, **kwargs):
        if str(path).startswith(str(ro)) and flags & os.O_CREAT:
            raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(path))
        return real_open(path, flags, *args, **kwargs)

    monkeypatch.setattr(os, "open", read_only)
    res = _cli("design", "mu", spec_dir / "study.yaml", "-o", ro)
    assert res.exit_code == 1 and res.output.strip() == (
        f"Error: {ro}: cannot write in the output folder (Permission denied); nothing was computed")


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write in a read-only folder")
def test_read_only_folder_is_refused(spec_dir, tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir(mode=0o555)
    res = _cli("linearize", spec_dir / "study.yaml", "-o", ro)
    assert res.exit_code == 1 and "cannot write in the output folder (Permission denied)" in res.output


def test_stale_temporaries_are_removed_live_ones_kept(spec_dir, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    dead = out / f".linearize.npz.{_dead_pid()}.abcd1234.tmp"
    untagged = out / ".linearize.yaml.k2j4h5g6.tmp"  # written by an auvctl before pids were in the name
    sleeper = subprocess.Popen(["sleep", "60"])
    try:
        live = out / f".linearize.npz.{sleeper.pid}.zzzz9999.tmp"
        for p in (dead, untagged, live):
            p.write_bytes(b"partial")
        assert _cli("linearize", spec_dir / "study.yaml", "-o", out).exit_code == 0
        assert not dead.exists() and not untagged.exists() and live.exists()
    finally:
        sleeper.kill()
        sleeper.wait()
    assert atomic.remove_stale_temporaries(out) == [live]


def test_write_files_is_all_or_nothing(tmp_path, monkeypatch):
    a, b = tmp_path / "a.npz", tmp_path / "a.yaml"
    a.write_bytes(b"old data")
    b.write_bytes(b"old manifest")
    real = os.replace
    calls = []

    def second_rename_fails(src, dst):
        calls.append(dst)
        if len(calls) == 2:
            raise OSError(errno.EIO, os.strerror(errno.EIO))
        real(src, dst)

    monkeypatch.setattr(os, "replace", second_rename_fails)
    with pytest.raises(OutputError, match="a.yaml: cannot write \\(Input/output error\\)"):
        atomic.write_files([(a, b"new data"), (b, b"new manifest")])
    # the new data no manifest describes is removed; the old manifest then refuses a missing file
    assert not a.exists() and b.read_bytes() == b"old manifest"
    assert _dot_files(tmp_path) == []


def test_write_artifact_records_kept_and_written_files(tmp_path):
    kept = tmp_path / "cache" / "part.bin"
    kept.parent.mkdir()
    kept.write_bytes(b"\x00\x01")
    path = write_artifact(tmp_path / "x.yaml", make_provenance("test", "test", None, {}), {"v": 1},
                          {"a": np.arange(3)}, files={"x.html": b"<p>"}, keep=[kept])
    files = read_artifact(path).manifest["files"]
    assert files == {"x.npz": _sha256(tmp_path / "x.npz"), "x.html": hashlib.sha256(b"<p>").hexdigest(),
                     "cache/part.bin": hashlib.sha256(b"\x00\x01").hexdigest()}
    assert list(read_artifact(path).arrays) == ["a"]
    kept.write_bytes(b"\x00\x02")
    with pytest.raises(IntegrityError, match="part.bin changed after it was written"):
        read_artifact(path)


def test_a_stage_refuses_a_malformed_parent_manifest_in_one_line(tmp_path):
    # issue 11 finding 13: `parents: hello` in a manifest made a stage raise TypeError (a traceback);
    # now reading it names the file and the field (auvctl.artifacts.manifest_problem)
    from click.testing import CliRunner

    from auvctl.cli import main
    out = tmp_path / "out"
    assert CliRunner().invoke(main, ["linearize", "-o", str(out)]).exit_code == 0
    manifest = out / "linearize.yaml"
    manifest.write_text(manifest.read_text().replace("  parents: []", "  parents: hello"))
    res = CliRunner().invoke(main, ["design", "smc", "-o", str(out)])
    assert res.exit_code == 1 and "Traceback" not in res.output
    assert "linearize.yaml: malformed artifact manifest: provenance.parents" in res.output, res.output
