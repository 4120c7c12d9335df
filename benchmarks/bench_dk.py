"""Benchmark: D-K iteration, auvctl vs dkpy, on two published problems.

Problems:

* ``distillation``: Skogestad & Postlethwaite, *Multivariable Feedback Control*, 2nd ed.,
  section 8.12.4 (G = 1/(75 s + 1) [[87.8, -86.4], [108.2, -109.6]],
  wI = (s + 0.2)/(0.5 s + 1), wP = (s/2 + 0.05)/(s + 1e-6), diagonal input uncertainty,
  blocks [1 1; 1 1; 2 2], grid logspace(-3, 3, 61)). References: the published
  mu-Tools D-K run has 1.0189 after three K steps and 0.9977 after eleven; the book's
  MATLAB file 1.1798, 1.0275, 1.0207 and 0.9975 after nine; mu_opt = 0.974 with
  Lundstrom's D scales.
* ``aircraft``: lateral dynamics of an aircraft with uncertain actuators (Mackenroth,
  *Robust Control Systems*, Springer 2004, section 14.1, p. 430; the data as dkpy's
  ``example_mackenroth2004_p430``), blocks [2 2; 7 8] (a full 2x2 input-uncertainty
  block and the 7x8 performance block), grid 2 pi logspace(-2, 2, 100) rad/s.

Runs (rows):

* ``auvctl plain``: ``d_extrapolation=(0,)``, no early stop: N + 1 K steps and N D fits
  of order 4 -- the same work as dkpy's ``DkIterFixedOrder(n_iterations=N, fit_order=4)``
  (SLICOT H-infinity K step, LMI-bisection mu, SLICOT D fits), which also makes N + 1
  K steps and N fits. auvctl returns the best of its N + 1 controllers, dkpy the last.
* ``auvctl defaults``: ``dk_iteration`` with its default settings (printed).
* ``dkpy``: single process (``n_jobs=1``) and single-threaded BLAS, like auvctl.

Each problem runs on dkpy's realization of the plant and on auvctl's own (different
state coordinates; for the distillation column the performance signals also have
opposite signs, which the performance block absorbs: the same mu problem; the
differences of the frequency responses and of their magnitudes are printed). Every controller is verified the same way: closed-loop stability, then mu
upper and lower bounds with ``auvctl.analysis.mu.mu_frequency_response`` on a grid 4x
denser than the design grid with peak refinement. A loop that is not stable is shown
as UNSTABLE with its largest closed-loop real part, and no mu is given for it.
Every run is repeated ``--repeat`` times, interleaved (row 1, row 2, ..., row 1, ...);
the minimum CPU time (``time.process_time``) and wall time are printed with the load
average. dkpy is optional (``pip install dkpy``); without it the dkpy rows are skipped.

Run: ``python3 benchmarks/bench_dk.py [--problem distillation|aircraft|both]
[--dkpy-iterations N] [--repeat 3] [--no-dkpy]``.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy loads BLAS: both tools
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import control  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from auvctl.analysis.mu import mu_frequency_response  # noqa: E402
from auvctl.design import dk_iteration as dk_module  # noqa: E402
from auvctl.design.dk_iteration import dk_iteration  # noqa: E402
from auvctl.design.generalized_plant import input_uncertainty_plant  # noqa: E402


# ----------------------------------------------------------------------------
# problems
# ----------------------------------------------------------------------------
def distillation_auvctl():
    """S&P 8.12.4 with auvctl's input-uncertainty interconnection."""
    s = control.tf("s")
    G = control.ss(control.tf([[[87.8], [-86.4]], [[108.2], [-109.6]]],
                              [[[75, 1], [75, 1]], [[75, 1], [75, 1]]]),
                   inputs=["L", "V"], outputs=["yD", "xB"])
    wI = control.ss((s + 0.2) / (0.5 * s + 1))
    wP = control.ss((s / 2 + 0.05) / (s + 1e-6))
    gp = input_uncertainty_plant(G, control.append(wI, wI), control.append(wP, wP))
    return gp.system, gp.ny, gp.nu


def aircraft_auvctl():
    """Mackenroth (2004) section 14.1 generalized plant, interconnected here.

    w = (u_del 2, phi_ref 1, noise 4, wind 2), u = (rudder, aileron) commands;
    z = (y_del 2, z_perf 4, z_act 4), y = (phi_ref, phi, beta, p, r measured).
    """
    ss, tf = control.ss, control.tf
    A = [[-0.0869, 0, 0.039, -1], [-4.424, -1.184, 0, 0.335], [0, 1, 0, 0],
         [2.148, -0.021, 0, -0.228]]                       # states beta, p, phi, r
    B_wind = [[0.0869, 0], [4.424, 1.184], [0, -1], [-2.148, 0.021]]
    B_act = [[0.0223, 0], [0.547, 2.12], [0, 0], [-1.169, 0.065]]
    air = ss(A, np.hstack([B_wind, B_act]), np.eye(4), np.zeros((4, 4)),
             inputs=["beta_w", "p_w", "zeta", "xi"], outputs=["beta", "p", "phi", "r"])
    servo = ss([[0, 1], [-1600, -56]], [[0], [1600]], np.eye(2), np.zeros((2, 1)))
    act = control.append(servo, servo)
    act = ss(act.A, act.B, act.C, act.D, inputs=["zeta_in", "xi_in"],
             outputs=["zeta", "zeta_rate", "xi", "xi_rate"])
    w_unc = ss(tf([0.25, 0.05], [0.125, 1]))
    w_angle = ss(tf([1, 1.5], [1.5, 0.015]))
    w_rate = ss(tf([1, 1.5], [10, 20]))
    w_noise = ss(0.0005 * tf([1 / 0.02, 1], [1, 1]))
    w_ref = ss(tf([2.25], [1, 2.1, 2.25]))

    def named(sys, inputs, outputs):
        return ss(sys.A, sys.B, sys.C, sys.D, inputs=inputs, outputs=outputs)

    def gain(D):
        return ss([], [], [], np.atleast_2d(np.asarray(D, dtype=float)))

    parts = [
        air, act,
        named(control.append(w_unc, w_unc), ["zeta_c", "xi_c"], ["y_del0", "y_del1"]),
        named(w_ref, ["ref_in"], ["phi_ref"]),
        named(control.append(w_angle, w_angle, w_rate, w_rate), ["e_phi", "beta", "p", "r"],
              [f"z_p{i}" for i in range(4)]),
        named(gain(np.diag([1 / 20, 1 / 20, 1 / 60, 1 / 60])),
              ["zeta_c", "xi_c", "zeta_rate", "xi_rate"], [f"z_u{i}" for i in range(4)]),
        named(control.append(w_noise, w_noise, w_noise, w_noise),
              [f"n_in{i}" for i in range(4)], [f"n{i}" for i in range(4)]),
        named(gain(np.hstack([np.eye(4), np.eye(4)])),
              ["phi", "beta", "p", "r"] + [f"n{i}" for i in range(4)],
              ["phi_m", "beta_m", "p_m", "r_m"]),
        named(gain([[1, 0, 1, 0], [0, 1, 0, 1]]), ["zeta_c", "xi_c", "u_del0", "u_del1"],
              ["zeta_in", "xi_in"]),
        named(gain([[-1, 1]]), ["phi", "phi_ref"], ["e_phi"]),
        named(gain(np.eye(3)), ["ref_in", "beta_w_in", "p_w_in"], ["ref_meas", "beta_w", "p_w"]),
    ]
    inputs = (["u_del0", "u_del1", "ref_in"] + [f"n_in{i}" for i in range(4)]
              + ["beta_w_in", "p_w_in", "zeta_c", "xi_c"])
    outputs = (["y_del0", "y_del1"] + [f"z_p{i}" for i in range(4)] + [f"z_u{i}" for i in range(4)]
               + ["ref_meas", "phi_m", "beta_m", "p_m", "r_m"])
    P = control.interconnect(parts, inplist=inputs, outlist=outputs)
    P = control.minreal(control.ss(P.A, P.B, P.C, P.D), verbose=False)
    return control.ss(P.A, P.B, P.C, P.D), 5, 2


PROBLEMS = {
    "distillation": dict(auvctl=distillation_auvctl, dkpy="example_skogestad2006_p325",
                         omega=np.logspace(-3, 3, 61), blocks=np.array([[1, 1], [1, 1], [2, 2]]),
                         reference="S&P 8.12.4: published mu-Tools D-K 1.0189 after 3 K steps, "
                                   "0.9977 after 11; book's MATLAB file 1.0207 after 3, 0.9975 "
                                   "after 9; mu_opt 0.974 (Lundstrom's D scales)"),
    "aircraft": dict(auvctl=aircraft_auvctl, dkpy="example_mackenroth2004_p430",
                     omega=2 * np.pi * np.logspace(-2, 2, 100), blocks=np.array([[2, 2], [7, 8]]),
                     reference="Mackenroth 2004 sec. 14.1 (no published mu per iteration)"),
}


def dkpy_plant(name):
    import dkpy
    eg = getattr(dkpy, name)()
    return control.ss(eg["P"]), int(eg["n_y"]), int(eg["n_u"])


def response_difference(Pa, Pb, omega):
    """(max |Pa - Pb|, max ||Pa| - |Pb||) / max |Pb| over the grid: the same transfer
    function, or the same up to signs of signals (which a full performance block and
    the uncertainty blocks absorb: the same mu problem)?"""
    ra = dk_module.frequency_response(Pa, omega)
    rb = dk_module.frequency_response(Pb, omega)
    scale = np.max(np.abs(rb))
    return (float(np.max(np.abs(ra - rb)) / scale),
            float(np.max(np.abs(np.abs(ra) - np.abs(rb))) / scale))


# ----------------------------------------------------------------------------
# runs
# ----------------------------------------------------------------------------
def verify(P, ny, nu, K, blocks, omega):
    """(stable, max Re, mu upper peak, mu lower peak, K order) on the verification grid."""
    K = control.ss(K)
    N = P.lft(K, nu=nu, ny=ny)
    max_re = float(np.max(np.linalg.eigvals(N.A).real))
    if not max_re < 0:
        return False, max_re, np.nan, np.nan, int(K.nstates)
    wf = np.geomspace(omega[0], omega[-1], max(4 * omega.size, 200))
    r = mu_frequency_response(control.ss(N.A, N.B, N.C, N.D), wf, blocks, refine=True)
    return True, max_re, float(r.peak_upper), float(r.peak_lower), int(K.nstates)


def auvctl_plain(P, ny, nu, blocks, omega, n_fits):
    res = dk_iteration(P, blocks, omega, nmeas=ny, ncon=nu, d_order=4, max_iter=n_fits + 1,
                       d_extrapolation=(0.0,), tol=0.0, patience=n_fits + 1)
    ksteps = sum(r.k_steps for r in res.iterations)
    return res.controller, f"{ksteps} K steps, {len(res.d_fits)} D fits"


def auvctl_defaults(P, ny, nu, blocks, omega):
    res = dk_iteration(P, blocks, omega, nmeas=ny, ncon=nu)
    ksteps = sum(r.k_steps for r in res.iterations)
    return res.controller, (f"{ksteps} K steps, {len(res.iterations) - 1} iterations with D fits; "
                            f"stop: {res.stop_reason}")


def run_dkpy(P, ny, nu, blocks, omega, n_iter):
    import dkpy
    dk = dkpy.DkIterFixedOrder(
        controller_synthesis=dkpy.HinfSynSlicot(),
        structured_singular_value=dkpy.SsvLmiBisection(n_jobs=1),
        d_scale_fit=dkpy.DScaleFitSlicot(),
        n_iterations=n_iter,
        fit_order=4,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        K, _, mu, _, _ = dk.synthesize(P, ny, nu, omega, blocks)
    return K, f"{n_iter + 1} K steps, {n_iter} D fits; dkpy's own mu {float(mu):.4f}"


def default_settings():
    import inspect
    sig = inspect.signature(dk_iteration)
    keys = ("max_iter", "d_order", "d_extrapolation", "line_search_below", "tol", "patience",
            "fit_weight_power", "gamma_margin")
    return ", ".join(f"{k}={sig.parameters[k].default!r}" for k in keys if k in sig.parameters)


def bench(problem, n_iter, repeat, use_dkpy):
    spec = PROBLEMS[problem]
    omega, blocks = spec["omega"], spec["blocks"]
    ours = spec["auvctl"]()
    plants = [("auvctl's P", ours)]
    have_dkpy = False
    if use_dkpy:
        try:
            theirs = dkpy_plant(spec["dkpy"])
            have_dkpy = True
        except ImportError:
            print("dkpy: not installed (pip install dkpy): dkpy rows skipped")
    print(f"== {problem}: {omega.size} frequencies {omega[0]:.3g}..{omega[-1]:.3g} rad/s, blocks "
          f"{blocks.tolist()}; verification on {max(4 * omega.size, 200)} points + refinement")
    if have_dkpy:
        plants = [("dkpy's P", theirs)] + plants
        diff, mag = response_difference(ours[0], theirs[0], omega)
        print(f"  dkpy's and auvctl's P: {theirs[0].nstates} and {ours[0].nstates} states; relative "
              f"difference of the frequency responses {diff:.1e}, of their magnitudes {mag:.1e}"
              + (" (signals of opposite sign: the same mu problem)" if diff > 1e-6 > mag else ""))
    rows = []
    for pname, P in plants:
        rows.append((f"auvctl plain D-K, D order 4 [{pname}]",
                     lambda P=P: auvctl_plain(*P, blocks, omega, n_iter), P))
    rows.append((f"auvctl defaults [{plants[0][0]}]",
                 lambda P=plants[0][1]: auvctl_defaults(*P, blocks, omega), plants[0][1]))
    if have_dkpy:
        for pname, P in plants:
            rows.append((f"dkpy DkIterFixedOrder n_iterations={n_iter}, order 4 [{pname}]",
                         lambda P=P: run_dkpy(*P, blocks, omega, n_iter), P))
    best = {name: [np.inf, np.inf] for name, _, _ in rows}
    last = {}
    for _ in range(repeat):
        for name, fn, P in rows:
            c, t = time.process_time(), time.perf_counter()
            try:
                K, work = fn()
            except Exception as exc:  # report a failure of either tool, do not hide it
                last[name] = (None, f"failed: {type(exc).__name__}: {exc}", P)
                continue
            cpu, wall = time.process_time() - c, time.perf_counter() - t
            best[name] = [min(best[name][0], cpu), min(best[name][1], wall)]
            last[name] = (K, work, P)
    load = os.getloadavg()[0]
    print(f"{'run':<58} {'mu upper':>9} {'mu lower':>9} {'K ord':>6} {'CPU s':>8} {'wall s':>8}  work")
    results = {}
    for name, _, _ in rows:
        K, work, P = last[name]
        if K is None:
            print(f"{name:<58} {work}")
            continue
        ok, max_re, up, lo, order = verify(*P, K, blocks, omega)
        cpu, wall = best[name]
        mu = f"{up:>9.4f} {lo:>9.4f}" if ok else f"{'UNSTABLE':>9} {'':>9}"
        flag = "" if ok else f"  UNSTABLE closed loop: max Re(pole) = {max_re:+.4g}"
        print(f"{name:<58} {mu} {order:>6d} {cpu:>8.2f} {wall:>8.2f}  {work}{flag}")
        results[name] = (ok, up, cpu)
    print(f"  load average {load:.2f}; CPU and wall: minimum of {repeat} interleaved runs")
    print(f"  reference: {spec['reference']}")
    a = results.get(f"auvctl plain D-K, D order 4 [{plants[0][0]}]")
    d = results.get(f"dkpy DkIterFixedOrder n_iterations={n_iter}, order 4 [{plants[0][0]}]")
    if a and d and a[0] and d[0]:
        print(f"  same work ({n_iter + 1} K steps, {n_iter} D fits of order 4, dkpy's P): mu upper "
              f"auvctl {a[1]:.4f} vs dkpy {d[1]:.4f}; CPU auvctl {a[2]:.2f} s vs dkpy {d[2]:.2f} s "
              f"({d[2] / a[2]:.1f}x)")
    return results


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problem", choices=("distillation", "aircraft", "both"), default="both")
    ap.add_argument("--dkpy-iterations", type=int, default=3,
                    help="dkpy's n_iterations N (N + 1 K steps, N D fits); auvctl plain does the same")
    ap.add_argument("--repeat", type=int, default=3, help="interleaved runs per row (minimum reported)")
    ap.add_argument("--no-dkpy", action="store_true")
    args = ap.parse_args(argv)
    print(f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')} "
          f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')}; load average at start "
          f"{os.getloadavg()[0]:.2f}")
    print(f"auvctl defaults: {default_settings()}")
    print(f"auvctl plain: d_order=4, d_extrapolation=(0.0,), max_iter={args.dkpy_iterations + 1}, "
          f"tol=0, patience={args.dkpy_iterations + 1} (no early stop)")
    if not args.no_dkpy:
        print(f"dkpy: DkIterFixedOrder(HinfSynSlicot(), SsvLmiBisection(n_jobs=1), DScaleFitSlicot(), "
              f"n_iterations={args.dkpy_iterations}, fit_order=4)")
    problems = ("distillation", "aircraft") if args.problem == "both" else (args.problem,)
    for p in problems:
        bench(p, args.dkpy_iterations, args.repeat, not args.no_dkpy)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
