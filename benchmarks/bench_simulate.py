"""Benchmark: one closed-loop run (25 s, SMC + Kalman estimator at 100 Hz) on the
nonlinear NPS AUV II, by auvctl's simulator and by two peers, in one run.

Peers (the same sampled loop, the same equations: the nonlinear plant
``auvctl.vehicle.model.rhs`` with the eight fin servos
delta' = clip((command - delta) / tau, -rate, rate), servo time constant 0.05 s, rate
limit 40 deg/s, angle limit 25 deg; the same sampled controller between samples):

* python-control ``input_output_response`` over each 10 ms sample with the fin
  commands held (the plant and the servos as states of a ``control.nlsys``, RK45):
  the way a sampled-data loop is simulated with python-control, whose
  ``interconnect`` does not mix continuous and discrete systems. It is one solver
  call per sample (2500 calls), and most of its time is python-control's fixed
  cost per call, which the script measures on a one-state system and prints.
* the whole run in one call of a plain NumPy loop: the same fixed-step scheme as
  auvctl (classical RK4, the same sub-steps, the servo's exact solution within a
  sub-step) calling the pure-Python ``rhs``: it separates what compiled code gains
  (auvctl's loop runs under numba) from what the solver choice gains.

Every side runs ``--repeat`` times, interleaved (auvctl, peer 1, peer 2, auvctl,
...); the minimum CPU time (``time.process_time``) and wall time of each are
printed with the load average (the machine is shared). auvctl's first call
(numba compilation) is timed separately and excluded. BLAS is single-threaded
(``OPENBLAS_NUM_THREADS=1``) for every side.

Run: python3 benchmarks/bench_simulate.py [--substeps N] [--peer-rtol 1e-8] [--repeat 3]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy loads BLAS
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import time  # noqa: E402

import control  # noqa: E402
import numpy as np  # noqa: E402

from auvctl.design.estimator import kalman_discrete  # noqa: E402
from auvctl.design.smc import design_smc  # noqa: E402
from auvctl.linearize import jacobians, reduce, trim  # noqa: E402
from auvctl.simulation.closed_loop import fin_angle  # noqa: E402
from auvctl.simulation.controllers import SmcController  # noqa: E402
from auvctl.simulation.runner import SimulationSettings, simulate  # noqa: E402
from auvctl.simulation.scenario import Scenario, reference, study_manoeuvre  # noqa: E402
from auvctl.spec import load_study  # noqa: E402
from auvctl.vehicle.compiled import HAVE_NUMBA, pack  # noqa: E402
from auvctl.vehicle.model import STATE_NAMES, build_model, rhs  # noqa: E402


TAU = 0.05  # s, fin servo time constant (the default of the study spec)


def setup():
    study = load_study("study")
    model = build_model(study.vehicle)
    tp = trim(model, study.spec["operating_point"])
    A, B = jacobians(model, tp.x, tp.u)
    lin = reduce(A, B, STATE_NAMES, model.input_names, ["phi", "theta", "psi", "u", "v", "w", "p", "q", "r"],
                 study.spec["linearize"]["inputs"], ["phi", "theta", "psi"])
    cfg = study.spec["design_smc"]
    d = design_smc(lin.A, lin.B, allocation="svd", rho=cfg["rho"], delta=cfg["delta"],
                   phi_lambda=cfg["phi_lambda"])
    est = kalman_discrete(lin.A, lin.B, lin.C, 0.01, W=np.diag(cfg["estimator"]["W_diagonal"]),
                          V=np.diag(cfg["estimator"]["V_diagonal"]))
    ctrl = SmcController(d.law.G, d.rho, d.delta, np.zeros((0, 9)), est.Ad, est.Bd, est.C, est.M, 0.01)
    return model, tp, ctrl


def _timed(fn):
    """(result, CPU seconds, wall seconds) of one call."""
    c, t = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.process_time() - c, time.perf_counter() - t


def _controller_step(ctrl, xp, y, r_k, u_trim_fins, lim):
    """The sampled SMC + current-form Kalman step of auvctl's loop (deviation coordinates)."""
    n = u_trim_fins.size
    xf = xp + ctrl.M @ (y - ctrl.C @ xp)
    e = xf - np.concatenate([r_k, np.zeros(6)])
    yv = ctrl.G @ e
    cmd = yv[:n] + ctrl.rho * yv[n:2 * n] / (np.linalg.norm(yv[2 * n:]) + ctrl.delta)
    cmd = np.clip(cmd + u_trim_fins, -lim, lim)
    return cmd, ctrl.Ad @ xf + ctrl.Bd @ (cmd - u_trim_fins)


def run_auvctl(model, tp, ctrl, scenario, substeps):
    settings = SimulationSettings(substeps=substeps, actuator_time_constant=TAU)
    packed = pack(model)
    return lambda: simulate(model, tp.x, tp.u, ctrl, scenario, settings, packed=packed)


def run_python_control(model, tp, ctrl, scenario, rtol):
    n = model.n_fins
    u_rest = tp.u[n:]
    rate = model.fins.max_rate

    def updfcn(t, z, cmd, params):
        x, d = z[:12], z[12:]
        xdot = rhs(t, x, np.concatenate([d, u_rest]), model)
        ddot = np.clip((cmd - d) / TAU, -rate, rate)
        return np.concatenate([xdot, ddot])

    plant = control.nlsys(updfcn, None, inputs=n, states=12 + n, outputs=12 + n, name="auv")
    dt = ctrl.dt
    N = int(round(scenario.duration / dt))
    r, _ = reference(scenario, np.arange(N) * dt)
    lim = model.fins.max_angle

    def go():
        z = np.concatenate([tp.x, tp.u[:n]])
        xp = np.zeros(ctrl.n_states)
        X = [z[:12].copy()]
        for k in range(N):
            cmd, xp = _controller_step(ctrl, xp, z[3:6] - tp.x[3:6], r[k], tp.u[:n], lim)
            resp = control.input_output_response(
                plant, T=[0.0, dt], U=np.column_stack([cmd, cmd]), X0=z, solve_ivp_method="RK45",
                solve_ivp_kwargs={"rtol": rtol, "atol": rtol * 1e-2})
            z = resp.states[:, -1]
            X.append(z[:12].copy())
        return np.array(X)
    return go, N


def python_control_call_overhead(dt, calls=200):
    """Seconds per ``input_output_response`` call on a one-state system over one sample."""
    sys1 = control.nlsys(lambda t, x, u, p: -x + u, None, inputs=1, states=1, outputs=1)
    U = np.zeros((1, 2))
    best = np.inf
    for _ in range(3):
        c = time.process_time()
        for _ in range(calls):
            control.input_output_response(sys1, T=[0.0, dt], U=U, X0=[0.0], solve_ivp_method="RK45")
        best = min(best, (time.process_time() - c) / calls)
    return best


def run_numpy_rk4(model, tp, ctrl, scenario, substeps):
    """The same fixed-step loop as auvctl's (RK4, exact servo within a sub-step), in one
    call of plain Python/NumPy over the pure-Python ``rhs``."""
    n = model.n_fins
    u_rest = tp.u[n:]
    rate, lim = model.fins.max_rate, model.fins.max_angle
    servo = getattr(fin_angle, "py_func", fin_angle)  # the interpreted function, not numba's
    dt = ctrl.dt
    h = dt / substeps
    N = int(round(scenario.duration / dt))
    r, _ = reference(scenario, np.arange(N) * dt)

    def f(x, fins):
        return rhs(0.0, x, np.concatenate([fins, u_rest]), model)

    def go():
        x = tp.x.astype(float).copy()
        fins = tp.u[:n].astype(float).copy()
        xp = np.zeros(ctrl.n_states)
        X = [x.copy()]
        for k in range(N):
            cmd, xp = _controller_step(ctrl, xp, x[3:6] - tp.x[3:6], r[k], tp.u[:n], lim)
            for _ in range(substeps):
                mid = np.array([servo(fins[i], cmd[i], 0.5 * h, TAU, rate[i]) for i in range(n)])
                end = np.array([servo(fins[i], cmd[i], h, TAU, rate[i]) for i in range(n)])
                k1 = f(x, fins)
                k2 = f(x + 0.5 * h * k1, mid)
                k3 = f(x + 0.5 * h * k2, mid)
                k4 = f(x + h * k3, end)
                x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
                fins = end
            X.append(x.copy())
        return np.array(X)
    return go


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--substeps", type=int, default=2)
    ap.add_argument("--peer-rtol", type=float, default=1e-8)
    ap.add_argument("--duration", type=float, default=25.0)
    ap.add_argument("--repeat", type=int, default=3, help="interleaved runs per side (minimum reported)")
    args = ap.parse_args()
    print(f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')} "
          f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')}; repetitions per side: {args.repeat} "
          f"(interleaved, minimum reported); load average at start {os.getloadavg()[0]:.2f}")
    model, tp, ctrl = setup()
    sc = Scenario("A", args.duration, study_manoeuvre(0.1))
    au = run_auvctl(model, tp, ctrl, sc, args.substeps)
    pc, n_calls = run_python_control(model, tp, ctrl, sc, args.peer_rtol)
    npk = run_numpy_rk4(model, tp, ctrl, sc, args.substeps)
    _, first, _ = _timed(au)  # numba compilation (cached across runs when numba caches)
    names = {"auvctl": f"auvctl ({'numba' if HAVE_NUMBA else 'pure Python'}), RK4 x {args.substeps} "
                       f"sub-steps per {ctrl.dt * 1e3:g} ms sample, one call",
             "pc": f"python-control input_output_response, RK45 rtol {args.peer_rtol:g}, "
                   f"{n_calls} calls (one per sample)",
             "np": f"plain NumPy loop, the same RK4 x {args.substeps} sub-steps, one call"}
    best = {k: [np.inf, np.inf] for k in names}
    out = {}
    for _ in range(args.repeat):
        for key, fn in (("auvctl", au), ("pc", pc), ("np", npk)):
            res, cpu, wall = _timed(fn)
            out[key] = res
            best[key] = [min(best[key][0], cpu), min(best[key][1], wall)]
    load = os.getloadavg()[0]
    X_au = out["auvctl"].x
    print(f"auvctl first call (incl. numba compilation): {first:.2f} s wall")
    print(f"{'side':<86} {'CPU s':>8} {'wall s':>8} {'x real time':>11}")
    for key, label in names.items():
        cpu, wall = best[key]
        print(f"{label:<86} {cpu:>8.4f} {wall:>8.4f} {args.duration / cpu:>11.0f}")
    per_call = python_control_call_overhead(ctrl.dt)
    print(f"load average after the runs: {load:.2f}")
    print(f"CPU ratios: python-control / auvctl {best['pc'][0] / best['auvctl'][0]:.0f}x, "
          f"NumPy loop / auvctl {best['np'][0] / best['auvctl'][0]:.0f}x, "
          f"python-control / NumPy loop {best['pc'][0] / best['np'][0]:.1f}x")
    print(f"python-control's fixed cost per input_output_response call (one-state system, one sample): "
          f"{per_call * 1e3:.2f} ms CPU; x {n_calls} calls = {per_call * n_calls:.2f} s, "
          f"{100 * per_call * n_calls / best['pc'][0]:.0f} % of its run")
    for key in ("pc", "np"):
        diff = np.max(np.abs(X_au[:, 3:] - out[key][:, 3:]))
        print(f"max trajectory difference auvctl vs {key} (attitude and velocities): {diff:.2e}")


if __name__ == "__main__":
    main()
