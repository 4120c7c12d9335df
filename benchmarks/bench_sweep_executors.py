"""Benchmark: the compute time of the same sweep points on a local worker and on Dask workers.

The points are the first ``--points`` mu points of a sweep spec (default
``examples/09_design_sweep/lhs_200.yaml``), each run by the sweep's own task function
(:func:`auvctl.stages.sweep._point_task`, which calls ``run_point``) on a fresh copy of a
finished run folder's study artifacts (``--run-dir``, the study's linearize .. compare;
no point folder), one point at a time on one worker, so the time is each point's own
computation (``seconds`` of its result) and not scheduling. Executors, in this order,
``--repeat`` times interleaved:

- ``local``: a one-process ``ProcessPoolExecutor`` with the local workers' initialiser
  (``auvctl.campaign.worker.worker_init``), as ``auvctl sweep -j N`` runs points;
- ``dask default``: a one-worker ``LocalCluster`` (processes, one thread) with Dask's default
  worker environment (``distributed.nanny.pre-spawn-environ``: OMP/MKL/OpenBLAS threads 1 and
  ``MALLOC_TRIM_THRESHOLD_`` 65536);
- ``dask without MALLOC_TRIM_THRESHOLD_``: the same cluster with that one variable left out
  (glibc keeps its dynamic mmap threshold);
- ``dask without it, profiler off``: also ``distributed.worker.profile.enabled: false``.

Prints per executor the per-point seconds, their sum and the ratio to ``local``.

Run: python3 benchmarks/bench_sweep_executors.py --run-dir runs/example9_lhs200 [--points 5] [--repeat 1]
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

SPEC = Path(__file__).resolve().parents[1] / "examples" / "09_design_sweep" / "lhs_200.yaml"


def _fresh(run_dir: Path, root: Path, name: str) -> Path:
    d = root / name
    shutil.rmtree(d, ignore_errors=True)
    shutil.copytree(run_dir, d, ignore=shutil.ignore_patterns("sweep", "sweep.yaml", "sweep.npz", "report*"))
    return d.resolve()


def _local(study, tasks, folder):
    from auvctl.campaign.worker import worker_init
    from auvctl.stages.sweep import _point_task
    with ProcessPoolExecutor(1, initializer=worker_init, initargs=(os.getpid(),)) as pool:
        return [pool.submit(_point_task, (study, folder, "bench", False), t).result()["seconds"] for t in tasks]


def _dask(study, tasks, folder, trim: bool, profile: bool):
    import dask
    from dask.distributed import Client, LocalCluster

    from auvctl.stages.sweep import _point_task
    env = dict(dask.config.get("distributed.nanny.pre-spawn-environ"))
    if not trim:
        env.pop("MALLOC_TRIM_THRESHOLD_", None)
    with dask.config.set({"distributed.nanny.pre-spawn-environ": env, "distributed.worker.profile.enabled": profile}), \
            LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        return [client.submit(_point_task, (study, folder, "bench", False), t, pure=False).result()["seconds"]
                for t in tasks]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--spec", default=str(SPEC))
    ap.add_argument("--run-dir", required=True, help="a finished run folder of the spec (its study artifacts)")
    ap.add_argument("--points", type=int, default=5)
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args(argv)
    from auvctl.spec import load_study, sweep_integer_keys
    from auvctl.sweep.points import point_overrides, sweep_points

    study = load_study(args.spec)
    sweep = study.spec["sweep"]
    points = [p for p in sweep_points(sweep, sweep_integer_keys(study.spec)) if p.controller == "mu"][:args.points]
    tasks = [(p.id, point_overrides(study.spec, p, sweep["range_search"])) for p in points]
    executors = {
        "local": lambda d: _local(study, tasks, d),
        "dask default": lambda d: _dask(study, tasks, d, trim=True, profile=True),
        "dask without MALLOC_TRIM_THRESHOLD_": lambda d: _dask(study, tasks, d, trim=False, profile=True),
        "dask without it, profiler off": lambda d: _dask(study, tasks, d, trim=False, profile=False),
    }
    print(f"spec {args.spec}; {len(tasks)} mu points ({', '.join(p.id for p in points)}), one at a time on one "
          f"worker (one thread); {args.repeat} repetition(s), executors interleaved; load average "
          f"{os.getloadavg()[0]:.2f}")
    totals = {k: [] for k in executors}
    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(args.repeat):
            for name, fn in executors.items():
                seconds = fn(_fresh(Path(args.run_dir), Path(tmp), f"{name.replace(' ', '_')}_{rep}"))
                totals[name].append(sum(seconds))
                print(f"  {name:36s} per point {', '.join(f'{s:.2f}' for s in seconds)} s; sum {sum(seconds):.2f} s",
                      flush=True)
    ref = min(totals["local"])
    print("best of the repetitions (sum over the points) and the ratio to the local worker:")
    for name, t in totals.items():
        print(f"  {name:36s} {min(t):7.2f} s  {min(t) / ref:5.2f}x")
    print(f"load average at the end {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
