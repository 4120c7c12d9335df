"""Benchmark of the mu upper bound: auvctl vs SLICOT AB13MD (looped) vs dkpy.

Same frequency response data for every tool: seeded random stable systems
(a 4x4 case and a 10x9 non-square case, 150 frequencies; the D-K case of the
study, M 6x11 with an 8x3 uncertainty block and a 3x3 performance block, 200
frequencies; and a mixed real/complex 20x20 case with 6 real scalars and three
complex full blocks 4x4, 5x5, 5x5, 300 frequencies). AB13MD needs square blocks:
non-square full blocks are zero-padded to square ones (the same mu and the same D
bound, the D scaling of a full block being a scalar); it takes real scalars as
they are. dkpy (``SsvLmiBisection``, cvxpy + Clarabel, ``n_jobs=1``: one process)
is used if importable, on an evenly spread subset of the frequencies; auvctl is
timed again on that same subset for its column.

Every tool runs ``--repeat`` times per case, interleaved (auvctl, AB13MD, dkpy,
auvctl, ...); the minimum CPU time (``time.process_time``) and wall time are
printed with the load average. BLAS is single-threaded for every tool.

Run:  python benchmarks/bench_mu.py [--repeat 3] [--dkpy-freqs 150] [--no-dkpy]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy loads BLAS: every tool
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import numpy as np  # noqa: E402
import slycot  # noqa: E402

from auvctl.analysis.mu import BlockStructure, mu_upper_bound  # noqa: E402


def random_stable_response(seed, n_states, n_out, n_in, omega):
    """Frequency response (nf, n_out, n_in) of a seeded random stable system.

    A = -diag(u) + S (S skew-symmetric) has Hermitian part -diag(u) < 0, hence
    is stable; B, C, D are Gaussian.
    """
    rng = np.random.default_rng(seed)
    u = rng.uniform(0.05, 20.0, n_states)
    S = rng.standard_normal((n_states, n_states)) * 3.0
    A = -np.diag(u) + (S - S.T) / 2
    B = rng.standard_normal((n_states, n_in))
    C = rng.standard_normal((n_out, n_states))
    D = 0.3 * rng.standard_normal((n_out, n_in))
    s = 1j * omega[:, None, None]
    X = np.linalg.solve(s * np.eye(n_states) - A, np.broadcast_to(B, (omega.size,) + B.shape))
    return C @ X + D


def padded_for_ab13md(M, bs: BlockStructure):
    """Zero-pad non-square full blocks to square; returns (Mp, nblock, itype)."""
    sizes = [max(b.rows, b.cols) for b in bs.blocks]
    n = sum(sizes)
    Mp = np.zeros((M.shape[0], n, n), complex)
    rows, cols, off = [], [], 0
    for b, sz in zip(bs.blocks, sizes):
        rows += list(range(off, off + b.cols))
        cols += list(range(off, off + b.rows))
        off += sz
    Mp[:, np.ix_(rows, cols)[0], np.ix_(rows, cols)[1]] = M
    itype = [1 if b.is_real else 2 for b in bs.blocks]
    return Mp, np.array(sizes), np.array(itype)


def _timed(fn):
    c, t = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.process_time() - c, time.perf_counter() - t


def _dkpy_ssv(M, bs):
    import dkpy
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return np.asarray(dkpy.SsvLmiBisection(n_jobs=1).compute_ssv(
            np.moveaxis(M, 0, -1), bs.to_matlab())[0], dtype=float)


def run_case(name, M, desc, repeat, dkpy_freqs, use_dkpy):
    """Interleaved repetitions of every tool on the same data; minimum CPU and wall."""
    bs = BlockStructure.coerce(desc)
    mu_upper_bound(M[:2], bs)                          # warm-up (imports, caches)
    Mp, nblock, itype = padded_for_ab13md(M, bs)
    idx = np.unique(np.linspace(0, M.shape[0] - 1, min(dkpy_freqs, M.shape[0])).astype(int))
    tools = {
        "auvctl": lambda: mu_upper_bound(M, bs).upper,
        "ab13md": lambda: np.array([slycot.ab13md(Mp[k], nblock, itype)[0]
                                    for k in range(M.shape[0])]),
    }
    row = {"case": name, "nf": M.shape[0]}
    if use_dkpy:
        try:
            import dkpy  # noqa: F401
        except ImportError:
            row["dkpy"] = "not installed"
        else:
            tools["auvctl_sub"] = lambda: mu_upper_bound(M[idx], bs).upper
            tools["dkpy"] = lambda: _dkpy_ssv(M[idx], bs)
            row["dkpy_nf"] = idx.size
    best = {k: [np.inf, np.inf] for k in tools}
    peaks = {}
    for _ in range(repeat):
        for key, fn in list(tools.items()):
            try:
                out, cpu, wall = _timed(fn)
            except Exception as exc:  # a peer that cannot do the case says so
                row[key] = f"failed: {type(exc).__name__}: {str(exc)[:80]}"
                del tools[key]
                continue
            best[key] = [min(best[key][0], cpu), min(best[key][1], wall)]
            peaks[key] = out
    row["load"] = os.getloadavg()[0]
    for key in tools:
        row[f"cpu_{key}"], row[f"wall_{key}"] = best[key]
        row[f"peak_{key}"] = float(np.max(peaks[key]))
    if "ab13md" in tools:
        row["max_rel_vs_ab13md"] = float(np.max((peaks["auvctl"] - peaks["ab13md"]) / peaks["ab13md"]))
    return row


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="interleaved runs per tool (minimum reported)")
    ap.add_argument("--dkpy-freqs", type=int, default=150,
                    help="frequencies given to dkpy (evenly spread subset)")
    ap.add_argument("--no-dkpy", action="store_true")
    args = ap.parse_args()
    print(f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')} "
          f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')}; {args.repeat} interleaved runs per "
          f"tool; auvctl mu_upper_bound(tol=1e-7); SLICOT AB13MD per frequency; dkpy "
          f"SsvLmiBisection(n_jobs=1) on <= {args.dkpy_freqs} frequencies; load average at start "
          f"{os.getloadavg()[0]:.2f}")
    om150 = np.logspace(-2, 2, 150)
    om200 = np.logspace(-2, 2, 200)
    om300 = np.logspace(-2, 2, 300)
    cases = [
        ("4x4 [1 1;1 1;2 2]", random_stable_response(1, 8, 4, 4, om150), [[1, 1], [1, 1], [2, 2]]),
        ("4x4 4 scalars", random_stable_response(1, 8, 4, 4, om150), [[1, 1]] * 4),
        ("10x9 [4 5;2 2;3 3]", random_stable_response(2, 12, 10, 9, om150),
         [[4, 5], [2, 2], [3, 3]]),
        ("D-K 6x11 [8 3;3 3]", random_stable_response(3, 14, 6, 11, om200), [[8, 3], [3, 3]]),
        ("20x20 6 real + [4 4;5 5;5 5]", random_stable_response(4, 16, 20, 20, om300),
         [[-1, 0]] * 6 + [[4, 4], [5, 5], [5, 5]]),
    ]
    rows = []
    for name, M, desc in cases:
        # dkpy: not on the scalar-only case, nor on the 20x20 one (minutes per run)
        use_dk = (not args.no_dkpy) and not name.startswith(("4x4 4", "20x20"))
        rows.append(run_case(name, M, desc, args.repeat, args.dkpy_freqs, use_dk))
    print(f"{'case':30s} {'nf':>4s} {'auvctl CPU':>10s} {'ab13md CPU':>10s} {'ratio':>6s} "
          f"{'auvctl wall':>11s} {'ab13md wall':>11s} {'peak auvctl':>12s} {'peak ab13md':>12s} "
          f"{'rel diff':>9s} {'load':>5s}")
    for r in rows:
        if "cpu_ab13md" not in r:
            print(f"{r['case']:30s} AB13MD {r.get('ab13md')}")
            continue
        print(f"{r['case']:30s} {r['nf']:4d} {r['cpu_auvctl']:10.4f} {r['cpu_ab13md']:10.4f} "
              f"{r['cpu_ab13md'] / r['cpu_auvctl']:6.1f} {r['wall_auvctl']:11.4f} {r['wall_ab13md']:11.4f} "
              f"{r['peak_auvctl']:12.6f} {r['peak_ab13md']:12.6f} {r['max_rel_vs_ab13md']:9.1e} "
              f"{r['load']:5.2f}")
    print()
    print(f"{'case':30s} {'nf':>4s} {'auvctl CPU':>10s} {'dkpy CPU':>10s} {'ratio':>6s} "
          f"{'peak auvctl':>12s} {'peak dkpy':>12s} {'rel diff':>9s}")
    for r in rows:
        if "cpu_dkpy" in r:
            print(f"{r['case']:30s} {r['dkpy_nf']:4d} {r['cpu_auvctl_sub']:10.4f} {r['cpu_dkpy']:10.2f} "
                  f"{r['cpu_dkpy'] / r['cpu_auvctl_sub']:6.0f} {r['peak_auvctl_sub']:12.6f} "
                  f"{r['peak_dkpy']:12.6f} {(r['peak_auvctl_sub'] / r['peak_dkpy'] - 1):9.1e}")
        elif "dkpy" in r:
            print(f"{r['case']:30s} dkpy {r['dkpy']}")
    print("\nrel diff > 0: auvctl's upper bound is higher; all values are upper bounds. "
          "ratio: the peer's CPU time / auvctl's.")


if __name__ == "__main__":
    main()
