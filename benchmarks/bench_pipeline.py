"""Pipeline timings: thread pinning under load, a rerun with nothing changed, a cold run.

Run: ``python3 benchmarks/bench_pipeline.py [--repeat 3] [--out DIR]``. Every figure is the
minimum wall time of ``--repeat`` interleaved repetitions of the real CLI (subprocesses), with
the load average printed beside it, because wall time is what a user waits for.

- ``design mu``: auvctl's default (AUVCTL_THREADS=1, single-threaded BLAS) against the
  libraries' own thread defaults (AUVCTL_THREADS=0) on the same run folder: the same work.
- rerun: ``auvctl run`` when every stage is up to date (goal: under 1 s).
- cold run: ``auvctl run --force`` on a folder whose numba cache is warm (goal: under 10 s).
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time


_STAGE_TIMES = {}   # stage -> wall times [s] of the cold runs, from the CLI's "[k/n] stage: done in X s"


def _timed(args, env=None, stages=False) -> float:
    e = {**os.environ, **(env or {})}
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-m", "auvctl", *args], env=e, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if res.returncode != 0:
        raise SystemExit(f"auvctl {' '.join(args)} failed:\n{res.stderr[-2000:]}")
    if stages:
        for name, t in re.findall(r"\] ([a-z ]+): done in ([0-9.]+) s", res.stdout + res.stderr):
            _STAGE_TIMES.setdefault(name, []).append(float(t))
    return dt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", default=None, help="run folder (default: a temporary one)")
    a = ap.parse_args()
    out = a.out or tempfile.mkdtemp(prefix="auvctl-bench-")
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.pop(var, None)  # let AUVCTL_THREADS decide on both sides
    print(f"run folder {out}; {os.cpu_count()} cores; repetitions {a.repeat} (interleaved), minimum wall time")
    _timed(["run", "-o", out])  # warm: artifacts and numba cache
    rows = {"design mu, AUVCTL_THREADS=1 (default)": [], "design mu, AUVCTL_THREADS=0 (library threads)": [],
            "run, nothing changed": [], "run --force (cold, warm compile cache)": []}
    loads = []
    for _ in range(a.repeat):
        loads.append(os.getloadavg()[0])
        rows["design mu, AUVCTL_THREADS=1 (default)"].append(_timed(["design", "mu", "-o", out], {"AUVCTL_THREADS": "1"}))
        rows["design mu, AUVCTL_THREADS=0 (library threads)"].append(
            _timed(["design", "mu", "-o", out], {"AUVCTL_THREADS": "0"}))
        _timed(["run", "-o", out])  # bring the folder up to date again
        rows["run, nothing changed"].append(_timed(["run", "-o", out]))
        rows["run --force (cold, warm compile cache)"].append(_timed(["run", "--force", "-o", out], stages=True))
    print(f"load average (1 min) during the runs: {min(loads):.2f}..{max(loads):.2f}")
    w = max(map(len, rows))
    for name, ts in rows.items():
        print(f"{name:<{w}}  min {min(ts):6.2f} s  (all: {', '.join(f'{t:.2f}' for t in ts)})")
    for name, ts in _STAGE_TIMES.items():
        print(f"  cold run, stage {name:<12} min {min(ts):6.2f} s  (all: {', '.join(f'{t:.2f}' for t in ts)})")
    single, multi = min(rows["design mu, AUVCTL_THREADS=1 (default)"]), min(
        rows["design mu, AUVCTL_THREADS=0 (library threads)"])
    print(f"design mu: library threads / single thread = {multi / single:.2f}")


if __name__ == "__main__":
    main()
