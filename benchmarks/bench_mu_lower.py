"""Benchmark of the mu lower bound on real parameter structures: old vs new search.

Sets of seeded random matrices (one stack per set, evaluated as a frequency
stack): k = 2, 3, 4, 5 real scalar parameters (MATLAB blocks ``[-1 0]`` x k),
with complex Gaussian M (a frequency-response value) and with real Gaussian
M. For each case:

* upper: auvctl's D,G upper bound (``mu_upper_bound``);
* old:   ``mu_lower_bound(..., real_search=False)``, the power iteration with
         the Young-Doyle real-eigenvalue search alone (the method before the
         exact two-parameter solves; verified with the new certificate);
* new:   ``mu_lower_bound`` (default);
* brute: the true real mu where it is known: complex M, k = 2 and 3, by the
         brute-force sweeps of ``tests/real_mu_reference.py``; real M by the
         vertex property (exact for real M and real scalars).

Printed per set: mean and min of lower/upper (cases with upper > 0) and of
lower/brute (cases with brute > 0), the number of cases below 0.8 of brute,
and the time per case of each lower bound.

Run:  python benchmarks/bench_mu_lower.py [--n 60] [--seed 2024] [--no-brute3]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from real_mu_reference import real_mu_2, real_mu_3, real_mu_vertex  # noqa: E402

from auvctl.analysis.mu import mu_lower_bound, mu_upper_bound  # noqa: E402


def _ratio(a, b):
    m = b > 0
    return a[m] / b[m] if m.any() else np.array([np.nan])


def run_set(k, kind, n, rng, brute3):
    desc = [[-1, 0]] * k
    M = rng.standard_normal((n, k, k)) + (1j * rng.standard_normal((n, k, k))
                                         if kind == "complex" else 0.0)
    ub = mu_upper_bound(M, desc)
    t0 = time.perf_counter()
    old = mu_lower_bound(M, desc, upper=ub, real_search=False)
    t1 = time.perf_counter()
    new = mu_lower_bound(M, desc, upper=ub)
    t2 = time.perf_counter()
    brute, tb = None, 0.0
    if kind == "real":
        brute = np.array([real_mu_vertex(m.real) for m in M])
    elif k == 2 or (k == 3 and brute3):
        tb = time.perf_counter()
        fn = real_mu_2 if k == 2 else (lambda m: real_mu_3(m, n_local=1000, ngrid=1001))
        brute = np.array([fn(m) for m in M])
        tb = (time.perf_counter() - tb) / n
    row = {"set": f"k={k} {kind} M", "n": n,
           "t_old_ms": 1e3 * (t1 - t0) / n, "t_new_ms": 1e3 * (t2 - t1) / n, "t_brute_ms": 1e3 * tb}
    for name, lb in (("old", old), ("new", new)):
        ru = _ratio(lb.lower, ub.upper)
        row[f"{name}_lu_mean"], row[f"{name}_lu_min"] = ru.mean(), ru.min()
        if brute is not None:
            rb = _ratio(lb.lower, brute)
            row[f"{name}_lb_mean"], row[f"{name}_lb_min"] = rb.mean(), rb.min()
            row[f"{name}_below_0.8"] = int(np.sum(rb < 0.8))
        assert np.all(lb.lower <= ub.upper * (1 + 1e-9))
    if brute is not None:
        row["brute_over_upper_mean"] = _ratio(brute, ub.upper).mean()
        row["lower_above_brute"] = int(np.sum(new.lower > brute * (1 + 1e-6)))
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=60, help="cases per set")
    ap.add_argument("--seed", type=int, default=2024)
    ap.add_argument("--no-brute3", action="store_true", help="skip the k = 3 brute force (slow)")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    rows = [run_set(k, kind, args.n, rng, not args.no_brute3)
            for k in (2, 3, 4, 5) for kind in ("complex", "real")]
    f = lambda v: "-" if v is None else (f"{v:.4f}" if isinstance(v, float) else str(v))  # noqa: E731
    print(f"seed {args.seed}, {args.n} cases per set; ratios of the mu lower bound")
    print("| set | old l/u mean (min) | new l/u mean (min) | old l/brute mean (min) | "
          "new l/brute mean (min) | < 0.8 old/new | brute/upper | ms/case old, new, brute |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        g = r.get
        lb_old = f"{f(g('old_lb_mean'))} ({f(g('old_lb_min'))})" if "old_lb_mean" in r else "-"
        lb_new = f"{f(g('new_lb_mean'))} ({f(g('new_lb_min'))})" if "new_lb_mean" in r else "-"
        below = f"{g('old_below_0.8')}/{g('new_below_0.8')}" if "old_below_0.8" in r else "-"
        print(f"| {r['set']} | {f(r['old_lu_mean'])} ({f(r['old_lu_min'])}) | "
              f"{f(r['new_lu_mean'])} ({f(r['new_lu_min'])}) | {lb_old} | {lb_new} | {below} | "
              f"{f(g('brute_over_upper_mean'))} | {r['t_old_ms']:.1f}, {r['t_new_ms']:.1f}, "
              f"{r['t_brute_ms']:.0f} |")
        if r.get("lower_above_brute"):
            print(f"  note: {r['lower_above_brute']} cases with new lower > brute force "
                  "(the brute-force grid missed a point)")


if __name__ == "__main__":
    main()
