"""Run a sweep on a Dask LocalCluster and check it against a finished run on local workers.

    python examples/09_design_sweep/same_on_dask.py examples/09_design_sweep/lhs_200.yaml \
        --reference runs/lhs200_j2 -o runs/lhs200_dask [--workers 2]

Starts a ``dask.distributed.LocalCluster`` of ``--workers`` worker processes with one thread
each (Dask sets OMP/MKL/OpenBLAS to one thread in the processes it spawns; with
``--without-malloc-trim`` the ``MALLOC_TRIM_THRESHOLD_`` it also sets there is left out, an
experiment: ``benchmarks/bench_sweep_executors.py``), runs
``auvctl sweep SPEC -o OUT --scheduler <its address>`` as a separate process (the same command
a user types), then compares OUT/sweep.yaml with REFERENCE/sweep.yaml field by field after
removing the fields that record how and when a run ran
(:func:`auvctl.sweep.results.run_independent`: seconds, stages, ran, wall time, points
computed, workers, executed_on, compare_sha256). Prints the first differences, if any;
exit code 0 when the two are equal, 1 when they differ, 2 when a run failed.
Needs ``pip install '.[cluster]'``.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path


def _differences(a, b, path="summary", out=None, limit=20):
    out = [] if out is None else out
    if len(out) >= limit:
        return out
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b), key=str):
            if k not in a or k not in b:
                out.append(f"{path}.{k}: only in {'the reference' if k in a else 'the Dask run'}")
            else:
                _differences(a[k], b[k], f"{path}.{k}", out, limit)
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b)):
            _differences(x, y, f"{path}[{i}]", out, limit)
    elif a != b:
        out.append(f"{path}: reference {a!r}, Dask run {b!r}")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("spec")
    ap.add_argument("--reference", required=True, help="run folder of the same sweep on local workers")
    ap.add_argument("-o", "--output", required=True, help="run folder for the Dask run")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--without-malloc-trim", action="store_true",
                    help="leave MALLOC_TRIM_THRESHOLD_ out of Dask's default worker environment")
    args = ap.parse_args(argv)
    import dask
    from dask.distributed import LocalCluster

    from auvctl.artifacts import read_artifact
    from auvctl.sweep.results import run_independent

    ref = read_artifact(Path(args.reference) / "sweep.yaml").summary
    environ = dict(dask.config.get("distributed.nanny.pre-spawn-environ"))
    if args.without_malloc_trim:
        environ.pop("MALLOC_TRIM_THRESHOLD_", None)
    with dask.config.set({"distributed.nanny.pre-spawn-environ": environ}), \
            LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                         dashboard_address=None) as cluster:
        print(f"Dask LocalCluster at {cluster.scheduler_address}: {args.workers} worker processes x 1 thread; "
              f"worker environment {environ}", flush=True)
        t0 = time.perf_counter()
        rc = subprocess.call(["auvctl", "sweep", args.spec, "-o", args.output,
                              "--scheduler", cluster.scheduler_address])
        wall = time.perf_counter() - t0
    if rc != 0:
        print(f"auvctl sweep on Dask exited with {rc} after {wall:.0f} s", file=sys.stderr)
        return 2
    mine = read_artifact(Path(args.output) / "sweep.yaml").summary
    print(f"auvctl sweep on Dask: {wall:.0f} s wall; executed_on: {mine['executed_on']}; "
          f"points computed: {mine['points_computed']} of {len(mine['points'])}; reference executed_on: "
          f"{ref['executed_on']}, {ref['points_computed']} of {len(ref['points'])} computed in its last run")
    diff = _differences(run_independent(ref), run_independent(mine))
    if diff:
        print("sweep.yaml differs from the reference (run-independent fields):")
        for d in diff:
            print("  " + d)
        return 1
    print(f"sweep.yaml equals the reference in every run-independent field ({len(mine['points'])} points, "
          f"the search, the tuned runs and their verdicts)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
