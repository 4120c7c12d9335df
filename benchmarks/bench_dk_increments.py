"""Plain D-K per-iteration peaks with D fitted as increments (S&P 8.12.4 distillation column).

Compares two ways of building the D scaling of each K step, everything else as auvctl's
plain D-K (``dk_iteration(..., d_extrapolation=(0,))``: one K step per iteration, D fits
weighted by (mu / peak)^2, the D step's mu upper bound started from the fitted D):

* whole D (auvctl): the D scalings of the last D step (computed on the unscaled closed
  loop) fitted by one rational function of the given order each iteration;
* increments (the mu-Tools way, ``dksyn``): only what the new D step adds to the D already
  in the plant is fitted, target d_k / |D_{k-1}(jw)|, and multiplied in:
  D_k(s) = D_fit,k(s) D_{k-1}(s), whose order grows by the increment's order per iteration.

Prints the mu upper-bound peak on the 61-point design grid after each K step (the figure
the iteration records and the published runs report: mu-Tools 1.0189 after 3 K steps and
0.9977 after 11), the D order per block and the CPU time. Uses dk_iteration's internal
steps (``_k_and_d_step``, ``_fit_all``, ``_scaled_plant``) so that only the D update differs.

Run: python3 benchmarks/bench_dk_increments.py [K_STEPS]
"""
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from bench_dk import distillation_auvctl  # noqa: E402

from auvctl.design import dk_iteration as dk  # noqa: E402

BLOCKS = [[1, 1], [1, 1], [2, 2]]  # S&P 8.12.4: two input-uncertainty scalars, 2x2 performance


@dataclass(frozen=True)
class _Product:
    """The accumulated D of one block, increment x previous (what ``_scaled_plant`` reads)."""

    system: object
    inverse: object
    fitted_magnitude: np.ndarray
    order: int


def plain_dk(order, k_steps, increments):
    """Peaks after 1..k_steps K steps and the D order per block of each."""
    P, ny, nu = distillation_auvctl()
    w = np.logspace(-3, 3, 61)
    bs = dk._block_structure(BLOCKS, P.noutputs - ny, P.ninputs - nu)
    api = dk._mu_api()
    cur = dk._k_and_d_step(P, P, bs, w, ny, nu, dk.GAMMA_MARGIN, None, api)
    peaks, orders, fits = [cur["peak"]], [0], None
    for _ in range(1, k_steps):
        weights = dk._fit_weights(cur["upper"], 2.0)
        if increments and fits is not None:
            prev = np.column_stack([f.fitted_magnitude for f in fits])
            inc = dk._fit_all(w, cur["d"] / prev, order, weights, dk.DEFAULT_TOL, dk.MAX_ORDER, None)
            fits = tuple(_Product(i.system * f.system, f.inverse * i.inverse,
                                  i.fitted_magnitude * f.fitted_magnitude, i.order + f.order)
                         for i, f in zip(inc, fits))
        else:
            fits = dk._fit_all(w, cur["d"], order, weights, dk.DEFAULT_TOL, dk.MAX_ORDER, None)
        Pd = dk._scaled_plant(P, bs, fits, nu, ny)
        cur = dk._k_and_d_step(P, Pd, bs, w, ny, nu, dk.GAMMA_MARGIN, 1.05 * cur["peak"], api, fits)
        peaks.append(cur["peak"])
        orders.append(fits[0].order)
    return peaks, orders


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    k_steps = int(argv[0]) if argv else 11
    print(f"S&P 8.12.4, plain D-K, mu upper-bound peak on the 61-point grid after 1..{k_steps} K steps "
          f"(published mu-Tools: 1.0189 after 3, 0.9977 after 11); load {os.getloadavg()[0]:.1f}")
    for label, order, incr in (("whole D, order 4 (auvctl)", 4, False), ("increments of order 4", 4, True),
                               ("increments of order 2", 2, True), ("increments of order 1", 1, True)):
        t = time.process_time()
        peaks, orders = plain_dk(order, k_steps, incr)
        print(f"{label}: " + ", ".join(f"{p:.4f}" for p in peaks)
              + f"; D order per block {orders}; {time.process_time() - t:.1f} s CPU", flush=True)


if __name__ == "__main__":
    main()
