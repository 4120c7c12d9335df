"""Benchmark: robust stability margin over real parameter ranges vs Monte Carlo sampling.

Guaranteed side: auvctl.analysis.robust_margin on the exact LFT of the default study's
attitude model in its campaign parameters (7 hull coefficients, all fins' lift slope,
zg: 9 real parameters, 7 scalar blocks and two repeated ones). Sampling side, given the
same wall time: parameter sets drawn uniformly in c x the ranges (c = 1.5 x the
guaranteed side's margin upper bound, so that destabilising sets exist in the box),
the linear closed loop checked by its eigenvalues; it reports the smallest scaling
max |delta| of a destabilising sample (an upper bound on the margin, like the mu
lower bound's) and nothing below it.

Usage (after `auvctl run -o DIR` of the default study):

    python benchmarks/bench_robust_margin.py --run-dir DIR [--controllers mu smc lqr] [--no-wcgain]
"""

from __future__ import annotations

import argparse
import os
import time

import control
import numpy as np

from auvctl.threads import pin_threads


def controllers(run_dir):
    from auvctl.artifacts import read_artifact
    from auvctl.stages.analyze import smc_equivalent_controller

    out = {}
    z = read_artifact(os.path.join(run_dir, "design_mu.yaml")).arrays
    out["mu"] = control.ss(z["K_A"], z["K_B"], z["K_C"], z["K_D"])
    out["smc"] = smc_equivalent_controller(read_artifact(os.path.join(run_dir, "design_smc.yaml")).arrays)
    p = os.path.join(run_dir, "design_lqr.yaml")
    if os.path.exists(p):
        z = read_artifact(p).arrays
        out["lqr"] = control.ss(z["Kc_A"], z["Kc_B"], z["Kc_C"], z["Kc_D"])
    return out


def monte_carlo(lft, K, c, seconds, seed=0, batch=256):
    """Uniform samples in c x the ranges for ``seconds``: (n samples, smallest unstable scaling, its delta)."""
    from auvctl.analysis.robust_margin import _abscissa, _loop_matrices, closed_loop

    cl = closed_loop(lft, K, "S_o")
    nw, n = lft.n_w, len(lft.parameters)
    reps = np.array(lft.repeats)
    rng = np.random.default_rng(seed)
    t0, count, best, bd = time.perf_counter(), 0, np.inf, None
    while time.perf_counter() - t0 < seconds:
        d = rng.uniform(-c, c, (batch, n))
        a = _abscissa(_loop_matrices(cl, nw, d, reps))
        count += batch
        un = np.flatnonzero(a > 0)
        if un.size:
            r = np.abs(d[un]).max(1)
            k = int(np.argmin(r))
            if r[k] < best:
                best, bd = float(r[k]), d[un[k]]
    return count, best, bd


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run-dir", required=True)
    ap.add_argument("--controllers", nargs="*", default=["mu", "smc", "lqr"])
    ap.add_argument("--no-wcgain", action="store_true")
    args = ap.parse_args(argv)
    threads = pin_threads()

    from auvctl.analysis.parametric import parameters_from_campaign, study_lft
    from auvctl.analysis.robust_margin import robust_stability_margin, worst_case_gain
    from auvctl.spec import load_study
    from auvctl.vehicle.model import build_model

    study = load_study("study")
    model = build_model(study.vehicle)
    params = parameters_from_campaign(study.spec["campaign"]["parameters"], model)
    t = time.perf_counter()
    lft = study_lft(study, params)
    print(f"LFT: {len(params)} parameters, blocks {list(lft.repeats)} (n_w = {lft.n_w}), built in "
          f"{time.perf_counter() - t:.2f} s; threads per library: {threads}; load {os.getloadavg()[0]:.1f}")
    for p in params:
        print(f"  {p.name:18s} nominal {p.nominal:12.6g}  range [{p.low:.6g}, {p.high:.6g}] {p.unit}")
    print("guaranteed side: mu upper bound (D,G scalings, tol 1e-4) and verified lower bound on 41 "
          "frequencies 1e-3..1e2 rad/s, 2 zoom levels on the peak, w = 0 and w = inf, the crossing "
          "frequency; destabilising direction from the lower bound and the 512 vertex directions, "
          "eigenvalue bisection")
    Ks = controllers(args.run_dir)
    for name in args.controllers:
        K = Ks[name]
        t = time.perf_counter()
        r = robust_stability_margin(lft, K)
        tm = time.perf_counter() - t
        gap = (r.margin_upper - r.margin_lower) / r.margin_upper
        print(f"\n[{name}] order {K.nstates}: margin lower bound {r.margin_lower:.4f} (mu upper bound peak "
              f"{r.mu_upper_peak:.4f} at {r.mu_upper_peak_omega:.4g} rad/s), upper bound {r.margin_upper:.4f} "
              f"(source: {r.destabilising_source}; mu lower bound peak {r.mu_lower_peak:.4f} at "
              f"{r.mu_lower_peak_omega:.4g} rad/s); relative gap {gap:.2e}; time {tm:.1f} s")
        print(f"  mu at w = 0: upper {r.mu_at_zero[0]:.4f} lower {r.mu_at_zero[1]:.4f}; at w = inf: upper "
              f"{r.mu_at_infinity[0]:.3g} lower {r.mu_at_infinity[1]:.3g}")
        print("  destabilising set (delta, value): " + ", ".join(
            f"{p.name} {d:+.3f} ({r.destabilising_values[p.name]:.5g})" for p, d in zip(params, r.destabilising_delta)))
        c = 1.5 * r.margin_upper
        cnt, best, _ = monte_carlo(lft, K, c, tm)
        print(f"  Monte Carlo (uniform in {c:.3f} x ranges, {tm:.1f} s, same eigenvalue check): {cnt} samples, "
              f"smallest destabilising scaling {best:.4f} (vs verified {r.margin_upper:.4f}); guarantees nothing "
              f"below it")
        if not args.no_wcgain:
            t = time.perf_counter()
            g = worst_case_gain(lft, K, "S_o", margin=r, scale=1.0)
            print(f"  worst-case S_o gain over the ranges: lower {g.gain_lower:.4f} at {g.gain_lower_omega:.4g} rad/s, "
                  f"upper {g.gain_upper:.4f} at {g.gain_upper_omega:.4g} rad/s (nominal {g.nominal_gain:.4f}); "
                  f"time {time.perf_counter() - t:.1f} s")
            print("  worst set: " + ", ".join(f"{p.name} {d:+.2f}" for p, d in zip(params, g.worst_delta)))


if __name__ == "__main__":
    main()
