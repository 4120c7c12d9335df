"""Monte Carlo campaigns (auvctl.campaign): determinism, resumption, Dask, statistics."""

import numpy as np
import pytest
import yaml

from auvctl.campaign.executor import chunk_plan, run_chunks
from auvctl.campaign.sampling import check_parameter_name, draw
from auvctl.campaign.statistics import wilson_interval
from auvctl.pipeline import run_pipeline
from auvctl.spec import builtin_spec_path, load_study
from auvctl.stages import campaign as campaign_stage

CAMPAIGN = {
    "samples": 8, "seed": 11, "chunk_size": 3, "scenarios": ["A"], "controllers": ["smc"],
    "pass_criteria": {"steady_state_error_max": 0.05, "peak_error_max": 0.12},
    "parameters": [
        {"name": "hull.Muw", "distribution": "uniform", "low": 0.7, "high": 1.3},
        {"name": "fins.lift_slope", "distribution": "truncated_normal", "mean": 1.0, "std": 0.1,
         "low": 0.8, "high": 1.2},
        {"name": "body.zg", "distribution": "uniform", "low": 0.8, "high": 1.2},
        {"name": "current.speed", "distribution": "uniform", "low": 0.0, "high": 0.5, "mode": "absolute"},
        {"name": "current.direction_deg", "distribution": "uniform", "low": 0, "high": 360, "mode": "absolute"},
        {"name": "initial.phi", "distribution": "normal", "mean": 0.0, "std": 0.01, "mode": "absolute"},
    ]}


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("camp")
    (d / "nps_auv2.yaml").write_text(builtin_spec_path("nps_auv2").read_text())
    data = yaml.safe_load(builtin_spec_path("study").read_text())
    data["simulate"] = {"controllers": ["smc"], "scenarios": [{
        "name": "A", "duration": 6.0, "noise_power": 1e-6,
        "references": {"psi": {"kind": "ramp", "start": 1.0, "rate": 0.1, "amplitude": 0.05}}}]}
    data["campaign"] = CAMPAIGN
    (d / "study.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    run_pipeline(load_study(d / "study.yaml"), d / "out", only=["linearize", "design smc"])
    return d


def test_sampling_is_deterministic_and_valid():
    a = draw(CAMPAIGN["parameters"], 11, 5)
    assert a == draw(CAMPAIGN["parameters"], 11, 5)
    assert a != draw(CAMPAIGN["parameters"], 11, 6)
    for i in range(200):
        v = draw(CAMPAIGN["parameters"], 3, i)
        assert 0.8 <= v["fins.lift_slope"] <= 1.2 and 0.7 <= v["hull.Muw"] <= 1.3
    assert check_parameter_name("hull.Muw", ["Muw"], []) is None
    assert "hull coefficient" in check_parameter_name("hull.Mxx", ["Muw"], [])


def test_wilson_interval_closed_form():
    # Wilson (1927) score interval, z = 1.96: 8/10 -> [0.4902, 0.9433] (e.g. Newcombe 1998, Table I)
    lo, hi = wilson_interval(8, 10)
    assert lo == pytest.approx(0.4902, abs=1e-4) and hi == pytest.approx(0.9433, abs=1e-4)
    assert wilson_interval(0, 50)[0] == 0.0 and wilson_interval(50, 50)[1] == 1.0


def test_local_runs_equal_whatever_the_worker_count_and_resume(run_dir):
    study = load_study(run_dir / "study.yaml")
    job, _, _ = campaign_stage.build_job(study, run_dir / "out")
    one = run_chunks(job, 8, 3, run_dir / "c1", workers=1)
    two = run_chunks(job, 8, 3, run_dir / "c2", workers=2)
    key = lambda res: sorted(((int(r["indices"][0]), r) for r in res), key=lambda t: t[0])
    for (_, a), (_, b) in zip(key(one), key(two)):
        assert np.array_equal(a["indices"], b["indices"])
        assert np.array_equal(a["metrics"], b["metrics"]) and np.array_equal(a["values"], b["values"])
    # resume: delete one chunk, the rerun recomputes only it and gets the same numbers
    files = sorted((run_dir / "c1").glob("chunk_*.npz"))
    assert len(files) == len(chunk_plan(8, 3)) == 3
    files[1].unlink()
    log = []
    again = run_chunks(job, 8, 3, run_dir / "c1", workers=1, progress=log.append)
    assert any("resuming, 5 samples already done" in m for m in log)
    for (_, a), (_, b) in zip(key(one), key(again)):
        assert np.array_equal(a["metrics"], b["metrics"])


def test_dask_local_cluster_equals_local_run(run_dir):
    from dask.distributed import Client, LocalCluster
    study = load_study(run_dir / "study.yaml")
    job, _, _ = campaign_stage.build_job(study, run_dir / "out")
    local = run_chunks(job, 8, 3, run_dir / "d_local", workers=1)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        remote = run_chunks(job, 8, 3, run_dir / "d_dask", scheduler=client)
    cat = lambda res, k: np.concatenate([r[k] for r in sorted(res, key=lambda r: int(r["indices"][0]))])
    assert np.array_equal(cat(local, "metrics"), cat(remote, "metrics"))
    assert np.array_equal(cat(local, "values"), cat(remote, "values"))


def test_campaign_stage_artifact(run_dir):
    path = campaign_stage.run(load_study(run_dir / "study.yaml"), run_dir / "out", workers=1)
    s = yaml.safe_load(path.read_text())["summary"]
    r = s["results"]["A"]["smc"]
    assert s["samples"] == 8 and r["samples"] == 8
    lo, hi = r["success_rate_ci95"]
    assert lo <= r["success_rate"] <= hi
    assert set(r["sensitivity_spearman_iae"]) == {p["name"] for p in CAMPAIGN["parameters"]}
    assert len(r["worst"]) == 5
    z = np.load(path.with_suffix(".npz"))
    assert z["metrics"].shape == (8, 1, 1, len(z["metric_names"]))


def test_worst_case_series_reproduce_the_recorded_metrics(run_dir):
    # the stage re-simulates each worst sample: its IAE must equal the one in the table
    from auvctl.simulation.metrics import tracking_metrics
    path = campaign_stage.run(load_study(run_dir / "study.yaml"), run_dir / "out", workers=1)
    s = yaml.safe_load(path.read_text())["summary"]
    z = np.load(path.with_suffix(".npz"))
    worst = s["results"]["A"]["smc"]["worst"][0]
    assert int(z["worst.A.smc.sample"]) == worst["sample"]
    e = z["worst.A.smc.x"][:, 3:6] - z["worst.A.smc.references"]
    dt = z["worst.A.smc.t"][1] - z["worst.A.smc.t"][0]
    assert np.sum(np.abs(e[:-1])) * dt == pytest.approx(worst["iae_sum"], rel=1e-9)


# --- bad input, Dask security, worker lifetime (issue 11) ---------------------------------------


def test_non_loopback_scheduler_without_tls_is_refused(run_dir):
    # refused before any connection is attempted (10.255.255.1 is not routed here)
    from click.testing import CliRunner
    from auvctl.campaign.executor import connect_scheduler, is_loopback_address
    from auvctl.cli import main
    from auvctl.errors import AuvctlError
    assert is_loopback_address("tcp://127.0.0.1:8786") and is_loopback_address("tcp://localhost:8786")
    assert is_loopback_address("tcp://[::1]:8786") and is_loopback_address("inproc://10.0.0.1/1/2")
    assert not is_loopback_address("tcp://10.255.255.1:8786") and not is_loopback_address("tcp://8.8.8.8:8786")
    with pytest.raises(AuvctlError, match=r"refusing the Dask scheduler tcp://10.255.255.1:8786: it is not on this "
                                          r"machine and the connection is not encrypted or authenticated"):
        connect_scheduler("tcp://10.255.255.1:8786")
    res = CliRunner().invoke(main, ["campaign", str(run_dir / "study.yaml"), "-o", str(run_dir / "out"),
                                    "--scheduler", "tcp://10.255.255.1:8786"])
    assert res.exit_code == 1 and "--insecure-scheduler" in res.output and "Traceback" not in res.output
    res = CliRunner().invoke(main, ["campaign", str(run_dir / "study.yaml"), "--insecure-scheduler"])
    assert res.exit_code == 2 and "apply to --scheduler only" in res.output


def test_security_from_a_dask_config_file(tmp_path):
    # distributed's own configuration layout; explicit files override the file's entries
    from distributed import Security
    from auvctl.campaign.executor import security_from
    pem = Security.temporary()
    for name, text in (("ca.pem", pem.tls_ca_file), ("cert.pem", pem.tls_client_cert), ("key.pem", pem.tls_client_key)):
        (tmp_path / name).write_text(text)
    (tmp_path / "dask.yaml").write_text(yaml.safe_dump({"distributed": {"comm": {"tls": {
        "ca-file": str(tmp_path / "ca.pem"), "client": {"cert": str(tmp_path / "cert.pem"),
                                                       "key": str(tmp_path / "key.pem")}}}}}))
    sec = security_from(config_file=tmp_path / "dask.yaml")
    assert sec.require_encryption and sec.tls_ca_file == str(tmp_path / "ca.pem")
    assert sec.tls_client_cert == str(tmp_path / "cert.pem") and sec.tls_client_key == str(tmp_path / "key.pem")
    assert security_from() is None


def test_campaign_over_tls_on_a_local_cluster(run_dir, tmp_path):
    # mutual TLS (Security.temporary: one self-signed CA for scheduler, workers and client) through the real
    # CLI; the numbers equal the local run's (same seeds), the connection is tls://
    from click.testing import CliRunner
    from dask.distributed import LocalCluster
    from distributed import Security
    from auvctl.cli import main
    sec = Security.temporary()
    for name, text in (("ca.pem", sec.tls_ca_file), ("cert.pem", sec.tls_client_cert),
                       ("key.pem", sec.tls_client_key)):
        (tmp_path / name).write_text(text)
    study = load_study(run_dir / "study.yaml")
    job, _, _ = campaign_stage.build_job(study, run_dir / "out")
    local = run_chunks(job, 4, 3, run_dir / "tls_local", workers=1)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None,
                      protocol="tls", security=sec) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tls://")
        res = CliRunner().invoke(main, ["campaign", str(run_dir / "study.yaml"), "-o", str(run_dir / "out"),
                                        "-n", "4", "--scheduler", address, "--tls-ca-file", str(tmp_path / "ca.pem"),
                                        "--tls-cert", str(tmp_path / "cert.pem"), "--tls-key",
                                        str(tmp_path / "key.pem")])
    assert res.exit_code == 0, res.output
    z = np.load(run_dir / "out" / "campaign.npz")
    cat = np.concatenate([r["metrics"] for r in sorted(local, key=lambda r: int(r["indices"][0]))])
    assert np.array_equal(z["metrics"][:4], cat)


def test_results_from_workers_are_validated(run_dir, monkeypatch):
    # a worker (here: threads of an in-process cluster running a patched run_chunk) that returns
    # something else than the chunk's arrays is refused before its result is used or saved
    from dask.distributed import Client, LocalCluster
    from auvctl.campaign import executor
    from auvctl.campaign.executor import check_chunk_result
    from auvctl.errors import SimulationError
    study = load_study(run_dir / "study.yaml")
    job, _, _ = campaign_stage.build_job(study, run_dir / "out")
    good = executor.run_chunk(job, [0, 1])
    assert check_chunk_result(good, [0, 1], job) is good
    bad = [("a list", []), ("wrong indices", {**good, "indices": np.array([5, 6])}),
           ("wrong shape", {**good, "metrics": good["metrics"][:, :, :, :3]}),
           ("nan in a run that did not diverge", {**good, "metrics": np.where(good["metrics"] >= 0, np.nan, 0.0)}),
           ("inf parameter", {**good, "values": good["values"] * np.inf}),
           ("extra key", {**good, "code": np.array("import os")})]
    for what, res in bad:
        with pytest.raises(SimulationError, match="campaign chunk 0..1: the worker returned"):
            check_chunk_result(res, [0, 1], job)
    diverged = {**good, "metrics": good["metrics"].copy()}
    diverged["metrics"][0, 0, 0, 1] = 1.0  # diverged: its metrics may be NaN
    diverged["metrics"][0, 0, 0, 2:] = np.nan
    check_chunk_result(diverged, [0, 1], job)
    monkeypatch.setattr(executor, "run_chunk", lambda job, idx: {"indices": np.array(idx), "pwned": 1})
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        with pytest.raises(SimulationError, match="instead of the keys indices, metrics, values"):
            run_chunks(job, 2, 2, run_dir / "d_bad", scheduler=client)
    assert list((run_dir / "d_bad").glob("chunk_*")) == []


def test_truncated_chunk_file_is_recomputed(run_dir):
    study = load_study(run_dir / "study.yaml")
    job, _, _ = campaign_stage.build_job(study, run_dir / "out")
    first = run_chunks(job, 6, 3, run_dir / "trunc", workers=1)
    f = sorted((run_dir / "trunc").glob("chunk_*.npz"))[0]
    f.write_bytes(f.read_bytes()[:100])  # truncated: np.load raised BadZipFile
    log = []
    again = run_chunks(job, 6, 3, run_dir / "trunc", workers=1, progress=log.append)
    assert any(f"chunk {f} refused: unreadable (BadZipFile" in m and "computing it again" in m for m in log), log
    key = lambda res: np.concatenate([r["metrics"] for r in sorted(res, key=lambda r: int(r["indices"][0]))])
    assert np.array_equal(key(first), key(again))


def _children(pid):
    """Processes whose parent is ``pid`` (from /proc), excluding zombies."""
    from pathlib import Path
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != "Z":
            out.append(int(stat.parent.name))
    return out


def _alive(pid):
    from pathlib import Path
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.skipif(not __import__("sys").platform.startswith("linux"), reason="reads /proc")
def test_workers_exit_when_the_campaign_process_is_killed(run_dir, tmp_path):
    # kill -9 the campaign process while its 2 pool workers are busy: they must be gone within 5 s
    # (before the fix they ran on for minutes, reparented to init)
    import os
    import signal
    import subprocess
    import sys
    import time
    script = (
        "from pathlib import Path\n"
        "from auvctl.campaign.executor import run_chunks\n"
        "from auvctl.spec import load_study\n"
        "from auvctl.stages import campaign as stage\n"
        f"study = load_study({str(run_dir / 'study.yaml')!r})\n"
        f"job, _, _ = stage.build_job(study, Path({str(run_dir / 'out')!r}))\n"
        f"run_chunks(job, 5000, 1, Path({str(tmp_path / 'chunks')!r}), workers=2)\n")
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    parent = subprocess.Popen([sys.executable, "-c", script], env=env, stderr=subprocess.DEVNULL)
    workers = []
    try:
        deadline = time.time() + 120
        while len(_children(parent.pid)) < 2 or not list((tmp_path / "chunks").glob("chunk_*")):
            assert parent.poll() is None and time.time() < deadline, "the campaign did not start its workers"
            time.sleep(0.2)
        workers = _children(parent.pid)
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait()
        t0 = time.time()
        while any(_alive(w) for w in workers) and time.time() - t0 < 5:
            time.sleep(0.1)
        assert not any(_alive(w) for w in workers), f"workers still running 5 s after the parent died: {workers}"
    finally:
        if parent.poll() is None:
            parent.kill()
        for w in workers + _children(parent.pid):
            if _alive(w):
                os.kill(w, signal.SIGKILL)


def test_success_rates_compared_by_their_intervals():
    # Expected by hand from the rule (a passes more often than b when a's lower end lies above b's upper end):
    # A: smc [0.8, 0.95] above mu [0.1, 0.3] -> smc; B: [0.4, 0.7] and [0.5, 0.9] overlap -> not separated
    from auvctl.campaign.statistics import compare_success_rates
    res = {"A": {"smc": {"success_rate_ci95": [0.8, 0.95]}, "mu": {"success_rate_ci95": [0.1, 0.3]}},
           "B": {"smc": {"success_rate_ci95": [0.4, 0.7]}, "mu": {"success_rate_ci95": ["0.5", 0.9]}}}
    assert compare_success_rates(res, ["A", "B"], ["mu", "smc"]) == [
        {"scenario": "A", "controllers": ["mu", "smc"], "separated": True, "better": "smc"},
        {"scenario": "B", "controllers": ["mu", "smc"], "separated": False, "better": None}]
