"""Benchmark: the compute time of the same sweep points on a local worker and on Dask workers.

The points are the first ``--points`` mu points of a sweep spec (default
``examples/09_design_sweep/lhs_200.yaml``), each run by the sweep's own task function
(:func:`auvctl.stages.sweep._point_task`, which calls ``run_point``) on a fresh copy of a
finished run folder's study artifacts (``--run-dir``, the study's linearize .. compare;
no point folder), on ``--workers`` workers at once as ``auvctl sweep`` runs them (default 2:
both cores busy), and the time is each point's own computation (``seconds`` of its result),
not scheduling. Each worker first runs one more mu point, untimed (its imports, numba's
cache, the first design), then the timed points are submitted together. Executors, in this
order, ``--repeat`` times interleaved:

- ``local``: a ``ProcessPoolExecutor`` with the local workers' initialiser
  (``auvctl.campaign.worker.worker_init``), threads pinned as every auvctl command pins them
  (:func:`auvctl.threads.pin_threads`: one BLAS/OpenMP thread), as ``auvctl sweep -j N`` runs points;
- ``dask default``: a ``LocalCluster`` of worker processes (one thread each) with Dask's default
  worker environment (``distributed.nanny.pre-spawn-environ``: OMP/MKL/OpenBLAS threads 1 and
  ``MALLOC_TRIM_THRESHOLD_`` 65536);
- ``dask without MALLOC_TRIM_THRESHOLD_``: the same cluster with that one variable left out
  (glibc keeps its dynamic mmap threshold);
- ``dask without it, profiler off``: also ``distributed.worker.profile.enabled: false``.

Prints per executor the per-point seconds, their sum and the ratio to ``local``.

Run: python3 benchmarks/bench_sweep_executors.py --run-dir runs/example9_lhs200 [--points 8] [--repeat 3] [--workers 2]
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


def _local(study, warm, tasks, folder, workers):
    from auvctl.campaign.worker import worker_init
    from auvctl.stages.sweep import _point_task
    shared = (study, folder, "bench", False)
    with ProcessPoolExecutor(workers, initializer=worker_init, initargs=(os.getpid(),)) as pool:
        for f in [pool.submit(_point_task, shared, t) for t in warm]:
            f.result()
        return [f.result()["seconds"] for f in [pool.submit(_point_task, shared, t) for t in tasks]]


def _dask(study, warm, tasks, folder, workers, trim: bool, profile: bool):
    import dask
    from dask.distributed import Client, LocalCluster

    from auvctl.stages.sweep import _point_task
    env = dict(dask.config.get("distributed.nanny.pre-spawn-environ"))
    if not trim:
        env.pop("MALLOC_TRIM_THRESHOLD_", None)
    shared = (study, folder, "bench", False)
    with dask.config.set({"distributed.nanny.pre-spawn-environ": env, "distributed.worker.profile.enabled": profile}), \
            LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        addresses = list(client.scheduler_info()["workers"])
        for f in [client.submit(_point_task, shared, t, pure=False, workers=[a]) for t, a in zip(warm, addresses)]:
            f.result()
        return [f.result()["seconds"] for f in [client.submit(_point_task, shared, t, pure=False) for t in tasks]]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--spec", default=str(SPEC))
    ap.add_argument("--run-dir", required=True, help="a finished run folder of the spec (its study artifacts)")
    ap.add_argument("--points", type=int, default=5)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    from auvctl.threads import pin_threads
    pin_threads()  # as every auvctl command does (one BLAS/OpenMP thread per process, inherited by the workers)
    from auvctl.spec import load_study, sweep_integer_keys
    from auvctl.sweep.points import point_overrides, sweep_points

    study = load_study(args.spec)
    sweep = study.spec["sweep"]
    mu = [p for p in sweep_points(sweep, sweep_integer_keys(study.spec)) if p.controller == "mu"]
    points = mu[:args.points]
    task = lambda p: (p.id, point_overrides(study.spec, p, sweep["range_search"]))  # noqa: E731
    # one untimed warm-up point per worker, then the timed ones (run_point's ``seconds`` of each)
    warm = [task(p) for p in mu[args.points:args.points + args.workers]]
    tasks = [task(p) for p in points]
    w = args.workers
    executors = {
        "local": lambda d: _local(study, warm, tasks, d, w),
        "dask default": lambda d: _dask(study, warm, tasks, d, w, trim=True, profile=True),
        "dask without MALLOC_TRIM_THRESHOLD_": lambda d: _dask(study, warm, tasks, d, w, trim=False, profile=True),
        "dask without it, profiler off": lambda d: _dask(study, warm, tasks, d, w, trim=False, profile=False),
    }
    print(f"spec {args.spec}; {len(points)} timed mu points ({', '.join(p.id for p in points)}), on {w} worker(s) at once "
          f"(one thread each); {args.repeat} repetition(s), executors interleaved; load average "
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
