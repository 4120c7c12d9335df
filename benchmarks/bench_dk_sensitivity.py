"""Sensitivity of D-K results to tiny changes of the D data (S&P 8.12.4 distillation column).

Runs ``dk_iteration`` on auvctl's distillation plant with the given keyword settings,
once unperturbed (seed -1) and once per seed with the D scalings of every D step
multiplied by ``1 + 1e-7 N(0, 1)`` (far below the mu upper bound's tolerance), and prints
the final mu upper bound (verified on the dense grid), the per-iteration peaks, the K
steps and the CPU time of each run.

Run: python3 benchmarks/bench_dk_sensitivity.py '{"patience": 2}' -1,1,2,3,4,5
"""
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from bench_dk import PROBLEMS, distillation_auvctl  # noqa: E402

from auvctl.design import dk_iteration as dk  # noqa: E402


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    kw = json.loads(argv[0]) if argv else {}
    seeds = [int(s) for s in (argv[1] if len(argv) > 1 else "-1,1,2,3,4,5").split(",")]
    if "d_extrapolation" in kw:
        kw["d_extrapolation"] = tuple(kw["d_extrapolation"])
    P, ny, nu = distillation_auvctl()
    spec = PROBLEMS["distillation"]
    orig = dk._k_and_d_step
    print(f"settings {kw or 'defaults'}; load average {os.getloadavg()[0]:.2f}")
    try:
        for seed in seeds:
            rng = np.random.default_rng(abs(seed))

            def perturbed(*a, seed=seed, rng=rng, **k):
                r = orig(*a, **k)
                if seed >= 0:
                    r["d"] = r["d"] * (1 + 1e-7 * rng.standard_normal(r["d"].shape))
                return r
            dk._k_and_d_step = perturbed
            c = time.process_time()
            res = dk.dk_iteration(P, spec["blocks"], spec["omega"], nmeas=ny, ncon=nu, **kw)
            print(f"seed {seed:3d}: final mu upper {res.mu_upper_peak:.4f}, CPU {time.process_time() - c:.2f} s, "
                  f"{sum(r.k_steps for r in res.iterations)} K steps, peaks "
                  f"{[round(r.mu_upper_peak, 4) for r in res.iterations]}", flush=True)
    finally:
        dk._k_and_d_step = orig


if __name__ == "__main__":
    main()
