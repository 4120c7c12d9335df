"""Benchmark: the cost of closed_loop's grouped arguments (five NamedTuples unpacked in Python) against
calling the compiled loop (auvctl.simulation.closed_loop.compiled_loop) with its flat arguments.

The run is bench_simulate.py's (25 s, SMC + Kalman estimator at 100 Hz, RK4 x 2 sub-steps); the flat
arguments are captured from one call of the simulator, the two forms then run interleaved and the
minimum and median CPU time (``time.process_time``) of each are printed with the load average.

Run: python3 benchmarks/bench_closed_loop_args.py [repeats, default 40]
"""

import os
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numpy as np  # noqa: E402

import bench_simulate as b  # noqa: E402
from auvctl.simulation import closed_loop as cl  # noqa: E402


def main(repeats: int) -> None:
    model, tp, ctrl = b.setup()
    sc = b.Scenario("A", 25.0, b.study_manoeuvre(0.1))
    run = b.run_auvctl(model, tp, ctrl, sc, 2)
    captured, real = {}, cl.compiled_loop

    def spy(*a):
        captured["args"] = a
        return real(*a)
    cl.compiled_loop = spy
    try:
        run()  # compiles (or loads numba's cache) and captures the flat arguments
    finally:
        cl.compiled_loop = real
    flat = captured["args"]
    groups = (cl.LoopPlant(*flat[0:7], flat[34], flat[35]), cl.LoopFins(*flat[7:12]),
              cl.LoopController(*flat[12:27]), cl.LoopInputs(*flat[27:34]), cl.LoopOutputs(*flat[36:41]))
    assert cl.closed_loop(*groups) == real(*flat)
    grouped, direct = [], []
    for _ in range(repeats):
        c = time.process_time()
        cl.closed_loop(*groups)
        grouped.append(time.process_time() - c)
        c = time.process_time()
        real(*flat)
        direct.append(time.process_time() - c)
    print(f"grouped (closed_loop): min {min(grouped) * 1e3:.3f} ms, median {np.median(grouped) * 1e3:.3f} ms; "
          f"flat (compiled_loop): min {min(direct) * 1e3:.3f} ms, median {np.median(direct) * 1e3:.3f} ms; "
          f"load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 40)
