"""Benchmark: campaign throughput on this machine, local process pool and a Dask LocalCluster.

Needs a run folder with the design artifacts (``auvctl run -o DIR`` first). Prints the
closed-loop simulations per minute for 1 and N local workers and for an N-worker Dask
LocalCluster on the same samples, the parallel speed-up, and the per-sample overhead
of the campaign machinery against bare simulations of the same scenarios.

With ``--command N`` it also times the whole command, ``auvctl campaign -n N -j WORKERS``
in a fresh interpreter (on a copy of the run folder's design artifacts, no chunks kept),
and ``-n 1`` for the fixed cost (imports, artifact checks, loading the compiled
simulation from numba's cache, worker start, the worst-case re-simulations and the
artifact), ``--repeat`` times interleaved: wall time and CPU time (the command and its
workers, ``RUSAGE_CHILDREN``) with the load average. On a loaded machine the wall time
measures the other users too; the CPU time divided by the worker count is what the
command would take on idle cores.

Run: python3 benchmarks/bench_campaign.py --run-dir runs/nps_auv2_3ms [--samples 200] [--workers 2]
     [--command 1000 --repeat 3]
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from auvctl.campaign.executor import run_chunks
from auvctl.simulation.runner import simulate
from auvctl.spec import load_study
from auvctl.stages.campaign import build_job
from auvctl.vehicle.model import build_model


def rate(job, samples, chunk, folder, **kw):
    t0 = time.perf_counter()
    run_chunks(job, samples, chunk, folder, **kw)
    dt = time.perf_counter() - t0
    sims = samples * len(job.scenarios) * len(job.controllers)
    return 60.0 * sims / dt, dt


def _command_run(run_dir: Path, spec: str, samples: int, workers: int):
    """(wall s, CPU s of the command and its workers) of one ``auvctl campaign`` in a fresh
    interpreter, on a copy of the design artifacts (no chunks from earlier runs)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / run_dir.name
        shutil.copytree(run_dir, out, ignore=shutil.ignore_patterns("campaign", "campaign.*", "report*"))
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "auvctl.cli", "campaign", spec, "-n", str(samples),
                        "-j", str(workers), "-o", str(out)], check=True, capture_output=True)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def command_bench(args, per_sample_sims):
    """Whole command: -n N and -n 1 (fixed cost), interleaved, minimum of --repeat."""
    runs = {args.command: [], 1: []}
    for _ in range(args.repeat):
        for n in runs:
            runs[n].append(_command_run(Path(args.run_dir), args.spec, n, args.workers))
    load = os.getloadavg()[0]
    print(f"whole command, auvctl campaign -j {args.workers}, minimum of {args.repeat} interleaved runs, "
          f"load average {load:.2f}:")
    for n, rs in runs.items():
        wall, cpu = min(r[0] for r in rs), min(r[1] for r in rs)
        sims = n * per_sample_sims
        print(f"  -n {n:5d}: {sims:6d} simulations, wall {wall:6.2f} s ({60 * sims / wall:6.0f}/min), "
              f"CPU {cpu:6.2f} s (CPU / {args.workers} = {cpu / args.workers:6.2f} s: "
              f"{60 * sims / (cpu / args.workers):6.0f}/min); all walls {[round(r[0], 2) for r in rs]}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--run-dir", default="runs/nps_auv2_3ms")
    ap.add_argument("--spec", default="study")
    ap.add_argument("--samples", type=int, default=200)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--chunk", type=int, default=25)
    ap.add_argument("--command", type=int, default=0,
                    help="also time the whole 'auvctl campaign -n N' command (and -n 1: fixed cost)")
    ap.add_argument("--repeat", type=int, default=3, help="interleaved runs of the whole command")
    ap.add_argument("--only-command", action="store_true", help="skip the in-process measurements")
    args = ap.parse_args()
    study = load_study(args.spec)
    job, _, _ = build_job(study, Path(args.run_dir))
    per_sample_sims = len(job.scenarios) * len(job.controllers)
    if args.command:
        command_bench(args, per_sample_sims)
        if args.only_command:
            return
    model = build_model(study.vehicle)
    # bare simulations (no sampling, no metrics, no chunk files)
    for sc in job.scenarios:
        for c in job.controllers:
            simulate(model, job.x_trim, job.u_trim, c, sc, job.settings)
    times = []
    for _ in range(5):  # best of 5 rounds of 3 samples' worth of simulations
        t0 = time.perf_counter()
        for _ in range(3):
            for sc in job.scenarios:
                for c in job.controllers:
                    simulate(model, job.x_trim, job.u_trim, c, sc, job.settings)
        times.append((time.perf_counter() - t0) / 3)
    bare = min(times)
    print(f"bare: {per_sample_sims} simulations per sample in {bare * 1e3:.1f} ms "
          f"({60 * per_sample_sims / bare:.0f} simulations per minute on one core)")
    with tempfile.TemporaryDirectory() as tmp:
        r1, t1 = rate(job, args.samples, args.chunk, Path(tmp) / "w1", workers=1)
        print(f"local, 1 worker : {r1:7.0f} simulations/min ({args.samples} samples in {t1:.1f} s); "
              f"per-sample overhead {1e3 * (t1 / args.samples - bare):.1f} ms "
              f"({100 * (t1 / args.samples - bare) / bare:.0f} % of the bare simulations)")
        rn, tn = rate(job, args.samples, args.chunk, Path(tmp) / "wn", workers=args.workers)
        print(f"local, {args.workers} workers: {rn:7.0f} simulations/min ({tn:.1f} s), "
              f"speed-up {rn / r1:.2f} on {args.workers} workers")
        from dask.distributed import Client, LocalCluster
        with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                          dashboard_address=None) as cluster, Client(cluster) as client:
            run_chunks(job, args.workers, 1, Path(tmp) / "warm", scheduler=client)  # compile on the workers
            rd, td = rate(job, args.samples, args.chunk, Path(tmp) / "dask", scheduler=client)
        print(f"Dask LocalCluster, {args.workers} workers: {rd:7.0f} simulations/min ({td:.1f} s), "
              f"speed-up {rd / r1:.2f}")


if __name__ == "__main__":
    main()
