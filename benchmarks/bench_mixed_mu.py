"""Benchmark: mixed-mu synthesis with the parametric blocks vs the complex-block mu design (time, margin).

Both sides design a controller for the default study's attitude model with the study's mu weights
(additive uncertainty on M_o, performance on S_o) by D-K iteration with the same settings (iterations,
D-fit order, design grid, SLICOT SB10AD K steps):

- complex side: the study's problem (``design mu``'s generalized plant), D-K on its complex structure
  (auvctl.design.dk_iteration.dk_iteration);
- mixed side: auvctl.design.mixed_mu.mixed_mu_synthesis, the same problem with the campaign's nine
  parameter blocks over ``--range-scale`` x the ranges (D-K on the complex cover, iterates selected by
  the mixed-mu upper bound, balanced reduction checked with mixed mu).

The sides run interleaved ``--repeat`` times each (single-threaded BLAS); then, once per side, the
robust stability margin over the full ranges (auvctl.analysis.robust_margin, mixed mu upper and lower
bounds) and the mixed mu of the synthesis problem (upper and lower bounds) for both controllers.

Usage:

    python benchmarks/bench_mixed_mu.py [--range-scale 0.3] [--iterations 3] [--d-order 2] [--repeat 1]
"""

from __future__ import annotations

import argparse
import os
import time

import control
import numpy as np

from auvctl.threads import pin_threads


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--range-scale", type=float, default=0.3)
    ap.add_argument("--iterations", type=int, default=3)
    ap.add_argument("--d-order", type=int, default=2)
    ap.add_argument("--points", type=int, default=30)
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args(argv)
    threads = pin_threads()

    from auvctl.analysis.parametric import parameters_from_campaign, study_lft
    from auvctl.analysis.robust_margin import robust_stability_margin
    from auvctl.design.dk_iteration import dk_iteration
    from auvctl.design.mixed_mu import mixed_bounds, mixed_mu_synthesis, mixed_structure, parametric_plant
    from auvctl.design.weights import diagonal_weight
    from auvctl.spec import load_study
    from auvctl.stages import mu_weights
    from auvctl.vehicle.model import build_model

    study = load_study("study")
    model = build_model(study.vehicle)
    params = parameters_from_campaign(study.spec["campaign"]["parameters"], model)
    lft = study_lft(study, params)
    bS, bM = mu_weights.bounds_from_spec(study)
    ny, nu = len(lft.outputs), len(lft.inputs)
    Wp = diagonal_weight([bS.weight()] * ny, inputs="e", outputs="z")
    Wu = diagonal_weight([bM.weight()] * nu, inputs="u", outputs="z")
    A, B, C, D = lft.evaluate(np.zeros(len(params)))
    G = control.ss(A, B, C, D, inputs=list(lft.inputs), outputs=list(lft.outputs))
    shift = study.spec["design_mu"]["integrator_shift"]
    w = np.logspace(-3, 3, args.points)
    wf = np.geomspace(1e-3, 1e3, max(2 * args.points, 60))
    print(f"{len(params)} parameters, blocks {list(lft.repeats)}; range_scale {args.range_scale}; D-K: "
          f"{args.iterations} iterations, D fits of order {args.d_order}, {args.points} frequencies; threads per "
          f"library {threads}; load {os.getloadavg()[0]:.1f}")

    def complex_side():
        gp = mu_weights.generalized_plant(G, bS, bM, shift)
        r = dk_iteration(gp, omega=w, max_iter=args.iterations, d_order=args.d_order, final_omega=wf)
        return control.ss(r.controller.A, r.controller.B, r.controller.C, r.controller.D)

    def mixed_side():
        r = mixed_mu_synthesis(lft, Wp, Wu, w, range_scale=args.range_scale, shift=shift,
                               max_iter=args.iterations, d_order=args.d_order, final_omega=wf)
        return control.ss(r.controller.A, r.controller.B, r.controller.C, r.controller.D)

    times = {"complex": [], "mixed": []}
    Ks = {}
    for _ in range(args.repeat):
        for name, fn in (("complex", complex_side), ("mixed", mixed_side)):
            t = time.perf_counter()
            Ks[name] = fn()
            times[name].append(time.perf_counter() - t)
    gp = parametric_plant(lft, Wp, Wu, range_scale=args.range_scale)
    for name, K in Ks.items():
        t = time.perf_counter()
        rs = robust_stability_margin(lft, K, np.logspace(-3, 2, 12))
        trs = time.perf_counter() - t
        N = gp.closed_loop(K)
        b = mixed_bounds(N, mixed_structure(lft), wf)
        print(f"[{name}] synthesis {np.median(times[name]):.1f} s (median of {args.repeat}; load "
              f"{os.getloadavg()[0]:.1f}), order {K.nstates}; robust stability margin over the ranges: "
              f"{rs.margin_lower:.4f} (guaranteed) .. {rs.margin_upper:.4f} (destabilising set) in {trs:.1f} s; "
              f"mixed mu of the synthesis problem over {args.range_scale} x the ranges: upper {b.upper_peak:.4f} "
              f"lower {b.lower_peak:.4f}")


if __name__ == "__main__":
    main()
