"""Closed-loop simulation of a sampled controller on the nonlinear vehicle.

Time base: the controller runs at sample time ``dt`` (zero-order hold); between
samples the plant is integrated with ``n_sub`` classical RK4 sub-steps.

- Fins: commanded angles are saturated at the angle limit and held; each fin
  follows its command as a first-order servo with time constant ``tau`` and
  a rate limit (``tau = 0``: an ideal rate-limited servo). Within a sub-step the
  fin angle is the *exact* solution of that servo (:func:`fin_angle`), so RK4
  sees a smooth input and the rate and angle limits hold exactly. Infinite
  limits (``max_angle = max_rate = inf``) leave the first-order servo alone.
- Measurements at each sample: ``y_m = (I + Delta_o) (attitude - trim) + noise``.
- Controllers (``kind``): 0 = sliding mode law with the current-form discrete
  Kalman estimator (x_filt = x_pred + M (y - C x_pred); u = law(x_filt, x_ref);
  x_pred+ = Ad x_filt + Bd u), 1 = discrete LTI controller on e = r - y_m,
  optionally with linear anti-windup (:mod:`auvctl.design.anti_windup`):
  x+ = Ak x + Bk e + Lk (u_sat - u), u_sat the command the fins can follow
  within the sample (see below); ``Lk`` with no columns: the plain controller.
- The command the fins can follow (kind 1 with anti-windup): the commanded angle
  clipped to the angle limit and to ``delta +/- aw_band`` around the current fin
  angle. A rate-limited first-order servo delta' = clip((dc - delta) / tau, +/-rate)
  is exactly the linear servo delta' = (u_eff - delta) / tau driven by
  u_eff = delta + clip(dc - delta, +/- rate tau), so ``aw_band = rate * tau``
  (``rate * dt`` for the ideal rate limiter tau = 0: what it reaches in one
  sample); ``aw_band = inf`` leaves the angle limit alone in u_sat. u_sat - u
  is computed as (clipped - unclipped) command, exactly 0 when nothing
  saturates, so the scheme is then an exact no-op.
- Kind 0 with integral action (``G`` has ``n_i = G.shape[1] - Ad.shape[0] > 0``
  more columns than the estimator has states): the controller state is
  [x_pred, x_I], the law acts on [x_I, x_filt - x_ref], and the integrators of
  the measured error advance by forward Euler,
  x_I+ = x_I + kappa dt (r - y_m), kappa = min(1, delta / ||M e||), and hold on a
  sample where a fin command is at its angle limit. Anti-windup by conditional
  integration (Astrom & Murray, Feedback Systems, 2008, sec. 10.4) in two parts:
  at the angle limit the fins cannot act on an integrator, so it must not grow;
  outside the boundary layer (||M e|| > delta) the unit vector's switched part is
  at its bound rho, a saturation of the virtual input, and the integration slows by
  the factor its gain rho/(||M e|| + delta) has lost, so the tracking lag of a ramp
  (||M e|| up to 50 delta in the study's case A) is barely integrated and not returned
  as overshoot. kappa never reaches 0, so a constant disturbance that itself holds
  ||M e|| above delta (the estimator's bias under a fin bias does) is still
  integrated away, only more slowly. Inside the layer kappa = 1: the integrators
  are those of the small-signal analysis of ``analyze``.
- Plant (``plant_linear``): 0 = the nonlinear model, 1 = the linear model
  x' = A x + B (delta - delta_trim) on the 9 attitude-model states (for the
  linear-consistency checks).
- Divergence: the run stops with status 1 when an attitude angle leaves +/-80
  deg, the speed deviation exceeds the bound, or a value is not finite.

The loop is compiled with numba when available (``auvctl.vehicle.compiled``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..vehicle.compiled import RHS_WORK_SIZE, njit, vehicle_rhs_into

__all__ = ["fin_angle", "closed_loop", "LoopPlant", "LoopFins", "LoopController", "LoopInputs", "LoopOutputs", "compiled_loop", "STATUS"]

STATUS = {0: "completed", 1: "diverged"}


@njit
def fin_angle(d0, dc, t, tau, rate):
    """Angle at time t of a rate-limited first-order servo from d0 toward dc.

    delta' = clip((dc - delta) / tau, -rate, rate); tau = 0 is the ideal rate limiter.
    rate = inf (no rate limit) gives the plain first-order lag dc - (dc - d0) exp(-t / tau)
    (the knee rate * tau is infinite), or for tau = 0 as well an ideal actuator (dc for t > 0).
    """
    e0 = dc - d0
    s = 1.0 if e0 >= 0.0 else -1.0
    a = abs(e0)
    if tau <= 0.0:
        return d0 + s * min(rate * t, a)
    knee = rate * tau  # below this error the servo is linear
    if a > knee:
        t1 = (a - knee) / rate
        if t <= t1:
            return d0 + s * rate * t
        return dc - s * knee * math.exp(-(t - t1) / tau)
    return dc - e0 * math.exp(-t / tau)


@njit(inline="always")
def _fin_angle_decay(d0, dc, t, tau, rate, decay):
    """:func:`fin_angle` with ``decay = exp(-t / tau)`` given (the same for every fin and sub-step):
    the same operations, so the same result, without one exp() per call in the linear range."""
    e0 = dc - d0
    s = 1.0 if e0 >= 0.0 else -1.0
    a = abs(e0)
    if tau <= 0.0:
        return d0 + s * min(rate * t, a)
    knee = rate * tau
    if a > knee:
        t1 = (a - knee) / rate
        if t <= t1:
            return d0 + s * rate * t
        return dc - s * knee * math.exp(-(t - t1) / tau)
    return dc - e0 * decay


@njit(inline="always")
def _matvec_into(A, x, y):
    """y = A @ x by loops (cheaper than a BLAS call for these small sizes; no allocation)."""
    n, m = A.shape
    for i in range(n):
        acc = 0.0
        for j in range(m):
            acc += A[i, j] * x[j]
        y[i] = acc


@njit(inline="always")
def _matvec2_into(A, x, B, z, y):
    """y = A @ x + B @ z, each product summed on its own and then added (as ``A @ x + B @ z``)."""
    for i in range(A.shape[0]):
        acc = 0.0
        for j in range(A.shape[1]):
            acc += A[i, j] * x[j]
        acc2 = 0.0
        for j in range(B.shape[1]):
            acc2 += B[i, j] * z[j]
        y[i] = acc + acc2


@njit(inline="always")
def _earth_current_in_body(x, v_ned, v_ned_dot, cur, cdot):
    """Body-frame current R(Theta)' v_ned and its derivative R' v_ned' - omega x (R' v_ned)."""
    cph, sph = math.cos(x[3]), math.sin(x[3])
    cth, sth = math.cos(x[4]), math.sin(x[4])
    cps, sps = math.cos(x[5]), math.sin(x[5])
    # the columns of R (Fossen 1994 eq. 2.18): cur[i] = R[:, i] . v_ned
    r00, r10, r20 = cps * cth, sps * cth, -sth
    r01, r11, r21 = -sps * cph + cps * sth * sph, cps * cph + sph * sth * sps, cth * sph
    r02, r12, r22 = sps * sph + cps * cph * sth, -cps * sph + sth * sps * cph, cth * cph
    a, b, c = v_ned[0], v_ned[1], v_ned[2]
    cur[0] = r00 * a + r10 * b + r20 * c
    cur[1] = r01 * a + r11 * b + r21 * c
    cur[2] = r02 * a + r12 * b + r22 * c
    a, b, c = v_ned_dot[0], v_ned_dot[1], v_ned_dot[2]
    cdot[0] = r00 * a + r10 * b + r20 * c
    cdot[1] = r01 * a + r11 * b + r21 * c
    cdot[2] = r02 * a + r12 * b + r22 * c
    p, q, r = x[9], x[10], x[11]
    c0, c1, c2 = cur[0], cur[1], cur[2]
    cdot[0] -= q * c2 - r * c1
    cdot[1] -= r * c0 - p * c2
    cdot[2] -= p * c1 - q * c0


@njit(inline="always")
def _plant_rhs(x, fins, tau_g, cur, cur_dot, P, plant_linear, A_lin, B_lin, x_trim, fin_trim, out, wk):
    """x' of the plant into ``out``; ``wk`` a work array of at least max(RHS_WORK_SIZE, 9) entries."""
    if plant_linear == 0:
        vehicle_rhs_into(x, fins, tau_g, cur, cur_dot, P, out, wk)
        return
    # linear model on the attitude-model states [phi theta psi u v w p q r]
    n = A_lin.shape[0]
    for i in range(n):
        wk[i] = x[3 + i] - x_trim[3 + i]
    for k in range(12):
        out[k] = 0.0
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += A_lin[i, j] * wk[j]
        for j in range(B_lin.shape[1]):
            acc += B_lin[i, j] * (fins[j] - fin_trim[j])
        out[3 + i] = acc
    out[0] = x[6]  # position kept for plotting only (not used)


class LoopPlant(NamedTuple):
    """The plant of :func:`closed_loop`: the vehicle (or its linear model) at its trim."""

    P: np.ndarray            # packed vehicle parameters (auvctl.vehicle.compiled.pack)
    plant_linear: int        # 0: the nonlinear model, 1: the linear model A_lin, B_lin
    A_lin: np.ndarray        # (9, 9) linear attitude model [1/s] (plant_linear = 1)
    B_lin: np.ndarray        # (9, nf) its fin input matrix
    x0: np.ndarray           # (12,) initial state (m, rad, m/s, rad/s)
    fin_trim: np.ndarray     # (nf,) fin angles at trim [rad]
    tau_g: np.ndarray        # generalised forces at trim other than the fins (N, N m)
    x_trim: np.ndarray       # (12,) trim state
    speed_bound: float       # [m/s] surge deviation at which the run counts as diverged


class LoopFins(NamedTuple):
    """The fin servos of :func:`closed_loop`."""

    max_angle: np.ndarray    # (nf,) [rad] (inf: no limit)
    max_rate: np.ndarray     # (nf,) [rad/s] (inf: no limit)
    act_tau: float           # servo time constant [s] (0: ideal rate limiter)
    dt: float                # controller sample time [s]
    n_sub: int               # RK4 sub-steps per sample


class LoopController(NamedTuple):
    """The sampled controller of :func:`closed_loop` (module docstring: kind 0 SMC + estimator, kind 1 LTI)."""

    kind: int
    G: np.ndarray            # kind 0: unit-vector law gains (zeros for kind 1)
    rho: float
    dls: float               # boundary-layer delta
    F_ff: np.ndarray         # reference feed-forward ((0, 9): none)
    Ad: np.ndarray           # kind 0: discrete estimator
    Bd: np.ndarray
    Cm: np.ndarray
    Mk: np.ndarray
    Ak: np.ndarray           # kind 1: discrete LTI controller
    Bk: np.ndarray
    Ck: np.ndarray
    Dk: np.ndarray
    Lk: np.ndarray           # (nc, nf) anti-windup gain, (nc, 0): none
    aw_band: np.ndarray      # (nf,) [rad]


class LoopInputs(NamedTuple):
    """The scenario's signals at the N samples of :func:`closed_loop`."""

    x_ref: np.ndarray        # (N, 9) reference states
    att_ref: np.ndarray      # (N, 3) attitude references [rad]
    noise: np.ndarray        # (N, 3) measurement noise [rad]
    Delta: np.ndarray        # (3, 3) static output uncertainty
    current: np.ndarray      # (N, 3) current [m/s] (body frame, or earth frame with current_earth)
    current_dot: np.ndarray  # (N, 3) its derivative [m/s^2]
    current_earth: bool


class LoopOutputs(NamedTuple):
    """The arrays :func:`closed_loop` fills (N samples)."""

    X: np.ndarray            # (N+1, 12) states
    FIN: np.ndarray          # (N+1, nf) fin angles [rad]
    CMD: np.ndarray          # (N, nf) fin commands [rad]
    YM: np.ndarray           # (N, 3) measurements [rad]
    XC: np.ndarray           # (N+1, nc) controller states (XC[0]: the initial one)


def closed_loop(plant: LoopPlant, fins: LoopFins, controller: LoopController, inputs: LoopInputs,
                outputs: LoopOutputs) -> tuple[int, int]:
    """Run the loop; fill ``outputs``; return (status, samples done) (:data:`STATUS`).

    The arguments are unpacked here, in Python, into the compiled loop's flat argument list
    (:func:`compiled_loop`): numba then sees the same 41 arrays and scalars as before the grouping,
    so the grouping costs one tuple unpacking per run (benchmarks/bench_simulate.py: no measurable
    change).
    """
    p, f, c, u, o = plant, fins, controller, inputs, outputs
    return compiled_loop(p.P, p.plant_linear, p.A_lin, p.B_lin, p.x0, p.fin_trim, p.tau_g, f.max_angle, f.max_rate,
                        f.act_tau, f.dt, f.n_sub, *c, u.x_ref, u.att_ref, u.noise, u.Delta, u.current, u.current_dot,
                        u.current_earth, p.x_trim, p.speed_bound, *o)


@njit
def compiled_loop(P, plant_linear, A_lin, B_lin, x0, fin_trim, tau_g, max_angle, max_rate, act_tau,
                 dt, n_sub, kind, G, rho, dls, F_ff, Ad, Bd, Cm, Mk, Ak, Bk, Ck, Dk, Lk, aw_band,
                 x_ref, att_ref, noise, Delta, current, current_dot, current_earth, x_trim, speed_bound,
                 X, FIN, CMD, YM, XC):
    """The compiled loop of :func:`closed_loop`; fill the output arrays; return (status, samples done).

    Shapes: N samples; X (N+1, 12), FIN (N+1, nf), CMD (N, nf), YM (N, 3),
    XC (N+1, nc) controller state (estimate for kind 0); x_ref (N, 9),
    att_ref (N, 3), noise (N, 3), current/current_dot (N, 3); Lk (nc, nf)
    anti-windup gain of kind 1 or (nc, 0) for none, aw_band (nf,) [rad].
    """
    N = CMD.shape[0]
    nf = fin_trim.shape[0]
    h = dt / n_sub
    x = x0.copy()
    fins = fin_trim.copy()
    xc = XC[0].copy()
    X[0] = x
    FIN[0] = fins
    # every work array is allocated once, here (none inside the loop)
    kst = np.empty((4, 12))  # the RK4 stage derivatives k1..k4
    xs = np.empty(12)
    wk = np.empty(max(RHS_WORK_SIZE, A_lin.shape[0]))
    f_mid = np.empty(nf); f_end = np.empty(nf)
    y = np.empty(3)
    cmd = np.empty(nf)
    nc = xc.shape[0]
    nx = Ad.shape[0]  # kind 0: estimator states
    ni = G.shape[1] - nx if kind == 0 else 0  # kind 0: integrators of r - y_m (0: the plain law)
    kappa = 1.0
    u = np.zeros(nf)
    dsat = np.empty(nf)
    xf = np.empty(nc)
    xc_next = np.empty(nc)
    innov = np.empty(3)
    e = np.empty(ni + nx if kind == 0 else 0)
    yv = np.empty(G.shape[0] if kind == 0 else 0)
    ff = np.empty(nf)
    du = np.empty(nf)
    xp = np.empty(nx)
    e3 = np.empty(3)
    awv = np.empty(nc)
    cur = np.empty(3); cdot = np.empty(3)
    anti_windup = kind == 1 and Lk.shape[1] == nf
    # the linear range of the servo decays by the same factor in every sub-step (fin_angle's exp)
    decay_mid = math.exp(-(0.5 * h) / act_tau) if act_tau > 0.0 else 0.0
    decay_end = math.exp(-h / act_tau) if act_tau > 0.0 else 0.0
    for k in range(N):
        # measurement
        for i in range(3):
            acc = 0.0
            for j in range(3):
                acc += ((1.0 if i == j else 0.0) + Delta[i, j]) * (x[3 + j] - x_trim[3 + j])
            y[i] = acc + noise[k, i]
        YM[k] = y
        # controller
        for i in range(nc):
            xf[i] = xc[i]
            xc_next[i] = xc[i]
        if kind == 0:
            # current-form Kalman: filtered estimate from the prediction xc[:nx]
            for i in range(3):
                acc = y[i]
                for j in range(nx):
                    acc -= Cm[i, j] * xc[j]
                innov[i] = acc
            for i in range(nx):
                for j in range(3):
                    xf[i] += Mk[i, j] * innov[j]
            for i in range(ni):
                e[i] = xc[nx + i]
            for i in range(nx):
                e[ni + i] = xf[i] - x_ref[k, i]
            _matvec_into(G, e, yv)
            nm = 0.0
            for i in range(2 * nf, yv.shape[0]):
                nm += yv[i] * yv[i]
            kappa = 1.0 if math.sqrt(nm) <= dls else dls / math.sqrt(nm)  # integration rate
            den = math.sqrt(nm) + dls
            for i in range(nf):
                c = yv[i]
                if den > 0.0:
                    c += rho / den * yv[nf + i]
                cmd[i] = c + fin_trim[i]
            if F_ff.shape[0] == nf:
                _matvec_into(F_ff, x_ref[k], ff)
                for i in range(nf):
                    cmd[i] += ff[i]
        else:
            for i in range(3):
                e3[i] = att_ref[k, i] - y[i]
            _matvec2_into(Ck, xc, Dk, e3, u)
            _matvec2_into(Ak, xc, Bk, e3, xc_next)
            for i in range(nf):
                cmd[i] = u[i] + fin_trim[i]
        for i in range(nf):
            if cmd[i] > max_angle[i]:
                cmd[i] = max_angle[i]
            elif cmd[i] < -max_angle[i]:
                cmd[i] = -max_angle[i]
        CMD[k] = cmd
        if anti_windup:
            # u_sat - u = (command the fins can follow) - (unclipped command), exactly 0 unclipped
            active = False
            for i in range(nf):
                c = cmd[i]
                if c > fins[i] + aw_band[i]:
                    c = fins[i] + aw_band[i]
                elif c < fins[i] - aw_band[i]:
                    c = fins[i] - aw_band[i]
                dsat[i] = c - (u[i] + fin_trim[i])
                if dsat[i] != 0.0:
                    active = True
            if active:
                _matvec_into(Lk, dsat, awv)
                for i in range(nc):
                    xc_next[i] += awv[i]
        if kind == 0:
            for i in range(nf):
                du[i] = cmd[i] - fin_trim[i]
            _matvec2_into(Ad, xf, Bd, du, xp)
            for i in range(nx):
                xc[i] = xp[i]
            clipped = False  # a command at its angle limit (clipped above)
            for i in range(nf):
                if abs(cmd[i]) >= max_angle[i]:
                    clipped = True
            if not clipped:
                for i in range(ni):
                    xc[nx + i] += kappa * dt * (att_ref[k, i] - y[i])
        else:
            for i in range(nc):
                xc[i] = xc_next[i]
        XC[k + 1] = xc
        for i in range(3):
            cur[i] = current[k, i]
            cdot[i] = current_dot[k, i]
        # plant: n_sub RK4 steps with the exact servo trajectory of each fin
        for s in range(n_sub):
            if current_earth:
                _earth_current_in_body(x, current[k], current_dot[k], cur, cdot)
            for i in range(nf):
                f_mid[i] = _fin_angle_decay(fins[i], cmd[i], 0.5 * h, act_tau, max_rate[i], decay_mid)
                f_end[i] = _fin_angle_decay(fins[i], cmd[i], h, act_tau, max_rate[i], decay_end)
            # the four RK4 stages as one loop: one inlined copy of the right-hand side (compile time)
            for st in range(4):
                if st == 0:
                    _plant_rhs(x, fins, tau_g, cur, cdot, P, plant_linear, A_lin, B_lin, x_trim, fin_trim,
                               kst[0], wk)
                else:
                    c = h if st == 3 else 0.5 * h
                    for i in range(12):
                        xs[i] = x[i] + c * kst[st - 1, i]
                    _plant_rhs(xs, f_end if st == 3 else f_mid, tau_g, cur, cdot, P, plant_linear, A_lin,
                               B_lin, x_trim, fin_trim, kst[st], wk)
            for i in range(12):
                x[i] += h / 6.0 * (kst[0, i] + 2.0 * kst[1, i] + 2.0 * kst[2, i] + kst[3, i])
            for i in range(nf):
                fins[i] = f_end[i]
            ok = True
            for i in range(12):
                if not math.isfinite(x[i]):
                    ok = False
            if abs(x[3]) > 1.396 or abs(x[4]) > 1.396 or abs(x[6] - x_trim[6]) > speed_bound:
                ok = False
            if not ok:
                X[k + 1] = x
                FIN[k + 1] = fins
                return 1, k + 1
        X[k + 1] = x
        FIN[k + 1] = fins
    return 0, N
