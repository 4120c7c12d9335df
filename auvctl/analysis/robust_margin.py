"""Robust stability margin and worst-case gain over real parameter ranges (mixed mu).

The plant is a :class:`auvctl.analysis.parametric.ParametricLFT` (``F_u(P, Delta)``,
``Delta = blkdiag(delta_i I_{r_i})``, ``|delta_i| <= 1`` spans the ranges), the
controller a continuous-time python-control StateSpace ``u = K (r - y)``: the forms
``auvctl analyze`` uses (the mu and LQI controllers, and the SMC's small-signal
equivalent, are continuous-time there). A discrete controller is refused: the
sampled loop with a zero-order hold of ``F_u(P, Delta)`` is not an LFT in ``Delta``.

Robust stability margin, in the sense of MATLAB's ``robstab``: the largest ``k`` such
that the loop is stable for every parameter set in ``k`` times the ranges,
``k_m = 1 / sup_w mu_Delta(M(jw))`` with ``M`` the closed loop seen by ``Delta``
(Zhou, Doyle & Glover 1996, theorem 11.8; Skogestad & Postlethwaite 2005, section
8.5). Bounds:

- ``margin_lower = 1 / max upper bound of mu`` (D,G scalings): stable for every
  ``k < margin_lower``, guaranteed at the evaluated frequencies (the grid, the
  refined peaks and explicitly ``w = 0`` and ``w = inf``);
- ``margin_upper``: a parameter set at that scaling that makes the loop unstable,
  verified by the closed-loop eigenvalues: the mu lower bound's perturbation at its
  peak frequency gives a direction, along which the first unstable scaling is found
  by eigenvalue bisection; for up to 12 parameters the vertex directions
  ``{-1, 1}^n`` are searched the same way, and the smaller scaling is reported with
  its source.

Real mu is discontinuous in the data only where ``M`` is real, which for a real
rational ``M`` happens at ``w = 0`` and ``w = inf``; both are evaluated on their own
real matrices (``M(0)``: a real closed-loop eigenvalue through 0,
``det(I - M(0) Delta) = 0``; ``M(inf)``: the mass matrix singular, a pole through
infinity) instead of being approached along the grid. Every destabilising point is
confirmed on the eigenvalues, so a frequency spike missed by the grid can only make
``margin_lower`` optimistic, and the eigenvalue checks of the tests and benchmark
measure it.

Worst-case gain of a closed-loop channel (``wcgain``): ``max over Delta in k x ranges
of ||T_Delta||_inf``. Per frequency, ``gamma`` is an upper bound when
``mu([k M11, k M12; M21 / gamma, M22 / gamma]) < 1`` for the structure
``[Delta, Delta_perf]`` with a full complex performance block (main loop theorem,
the skewed-mu problem; Zhou, Doyle & Glover 1996, theorem 11.9), found by bisection
on the mu upper bound. Lower bound: the largest peak gain of the channel over
frequency at actual parameter sets in the range (the mu lower bound's
perturbations, the nominal, the vertices), each with the loop checked stable.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import control
import numpy as np

from auvctl.analysis.blocks import Block, BlockStructure, MuError
from auvctl.analysis.mu_lower import mu_lower_bound
from auvctl.analysis.mu_upper import mu_upper_bound
from auvctl.errors import DesignError
from auvctl.freqresp import ss_response

__all__ = ["CHANNELS", "closed_loop", "RobustStabilityMargin", "robust_stability_margin",
           "WorstCaseGain", "worst_case_gain", "closed_loop_matrix", "loop_poles", "VERTEX_MAX"]

CHANNELS = ("S_o", "T_o", "KS_o")
VERTEX_MAX = 12            # vertex directions searched up to this many parameters
_RAY_POINTS = 64
_BISECT = 200           # bisection steps at most (each direction stops at its relative tolerance)


def _check_controller(K, lft):
    if not isinstance(K, control.StateSpace):
        raise DesignError(f"the controller must be a python-control StateSpace, got {type(K).__name__}")
    if K.dt not in (None, 0):
        raise DesignError(f"the controller must be continuous-time (dt = 0), got dt = {K.dt}: pass the "
                          "continuous form that auvctl analyze uses (the SMC's small-signal equivalent, the "
                          "mu controller, the LQI's Kc_*)")
    ny, nu = len(lft.outputs), len(lft.inputs)
    if K.ninputs != ny or K.noutputs != nu:
        raise DesignError(f"the controller must map {ny} outputs to {nu} inputs, got {K.ninputs} -> {K.noutputs}")


def closed_loop(lft, K, channel: str = "S_o") -> control.StateSpace:
    """Closed loop ``[w; v] -> [z; e]`` of the LFT plant with ``u = K (r - y)``.

    ``channel`` selects ``v -> e`` at ``Delta = 0``: ``S_o`` (v an output disturbance,
    e = y + v), ``T_o`` (v the reference, e = y) or ``KS_o`` (v the reference, e = u).
    """
    if channel not in CHANNELS:
        raise DesignError(f"channel must be one of {', '.join(CHANNELS)}, got {channel!r}")
    _check_controller(K, lft)
    P = lft.P
    nw, p, m = lft.n_w, len(lft.outputs), len(lft.inputs)
    A, B, C, D = (np.asarray(x, float) for x in (P.A, P.B, P.C, P.D))
    Bw, Bu, Cz, Cy = B[:, :nw], B[:, nw:], C[:nw], C[nw:]
    Dzw, Dzu = D[:nw, :nw], D[:nw, nw:]
    n = A.shape[0]
    Z = np.zeros
    Fv = -np.eye(p) if channel != "S_o" else np.eye(p)
    if channel == "S_o":
        Ce, Dev, Deu = Cy, np.eye(p), Z((p, m))
    elif channel == "T_o":
        Ce, Dev, Deu = Cy, Z((p, p)), Z((p, m))
    else:
        Ce, Dev, Deu = Z((m, n)), Z((m, p)), np.eye(m)
    pe = Ce.shape[0]
    Pa = control.ss(A, np.hstack([Bw, Z((n, p)), Bu]), np.vstack([Cz, Ce, Cy]),
                    np.block([[Dzw, Z((nw, p)), Dzu], [Z((pe, nw)), Dev, Deu], [Z((p, nw)), Fv, Z((p, m))]]))
    return Pa.lft(-K, nu=m, ny=p)


def _split(cl, nw):
    A, B, C, D = (np.asarray(x, float) for x in (cl.A, cl.B, cl.C, cl.D))
    return A, B[:, :nw], C[:nw], D[:nw, :nw]


def _loop_matrices(cl, nw, deltas, repeats):
    """Closed-loop state matrices at normalised deltas (G, n): (G, nx, nx); NaN where ill-posed."""
    A, Bw, Cz, Dzw = _split(cl, nw)
    Dl = np.zeros((deltas.shape[0], nw, nw))
    idx = np.arange(nw)
    Dl[:, idx, idx] = np.repeat(deltas, repeats, axis=1)
    with np.errstate(all="ignore"):
        try:
            X = np.linalg.solve(np.eye(nw) - Dl @ Dzw, Dl)
        except np.linalg.LinAlgError:
            X = np.stack([_safe_solve(np.eye(nw) - d @ Dzw, d) for d in Dl])
    return A + Bw @ X @ Cz


def _safe_solve(a, b):
    try:
        return np.linalg.solve(a, b)
    except np.linalg.LinAlgError:
        return np.full_like(b, np.nan)


def _abscissa(As):
    """Largest real part of the eigenvalues (inf where the matrix is not finite)."""
    ok = np.all(np.isfinite(As), axis=(1, 2))
    out = np.full(As.shape[0], np.inf)
    if ok.any():
        out[ok] = np.linalg.eigvals(As[ok]).real.max(axis=1)
    return out


def loop_poles(lft, K, deltas) -> np.ndarray:
    """Closed-loop poles ``(G, nx)`` of ``F_u(P, Delta)`` with ``u = K (r - y)`` at normalised
    parameter sets ``deltas`` ``(G, n)`` (NaN where the loop is ill-posed); the eigenvalue
    check that verifies a destabilising set."""
    cl = closed_loop(lft, K, "S_o")
    d = np.atleast_2d(np.asarray(deltas, float))
    As = _loop_matrices(cl, lft.n_w, d, np.array(lft.repeats))
    out = np.full(As.shape[:2], np.nan, complex)
    ok = np.all(np.isfinite(As), axis=(1, 2))
    if ok.any():
        out[ok] = np.linalg.eigvals(As[ok])
    return out


def _first_unstable(cl, nw, repeats, dirs, t_max, tol=1e-9):
    """Per direction (G, n), the smallest t in (0, t_max] with an unstable loop (inf if none).

    Returns (t_unstable, t_stable): a bracket, the loop unstable at t_unstable and stable
    at t_stable (on the grid of ``_RAY_POINTS`` points and bisection between).
    """
    G = dirs.shape[0]
    ts = np.linspace(0, t_max, _RAY_POINTS + 1)[1:]
    alpha = np.stack([_abscissa(_loop_matrices(cl, nw, t * dirs, repeats)) for t in ts], 1)
    bad = alpha > 0
    first = np.where(bad.any(1), bad.argmax(1), -1)
    hi = np.where(first >= 0, ts[np.maximum(first, 0)], np.inf)
    lo = np.where(first > 0, ts[np.maximum(first - 1, 0)], 0.0)
    act = np.flatnonzero(np.isfinite(hi))
    for _ in range(_BISECT):
        if act.size == 0:
            break
        mid = 0.5 * (lo[act] + hi[act])
        un = _abscissa(_loop_matrices(cl, nw, mid[:, None] * dirs[act], repeats)) > 0
        hi[act] = np.where(un, mid, hi[act])
        lo[act] = np.where(un, lo[act], mid)
        act = act[(hi[act] - lo[act]) > tol * hi[act]]
    return hi, lo


@dataclass(frozen=True)
class RobustStabilityMargin:
    """Robust stability margin over the parameter ranges (scaling ``k`` of all ranges).

    Fields
    ------
    margin_lower : float
        Guaranteed: stable for every parameter set in ``k`` x ranges, ``k < margin_lower``
        (``1 / mu_upper_peak``; inf if the upper bound is 0).
    margin_upper : float
        A parameter set at this scaling destabilises the loop (eigenvalue-verified).
    grid_missed_peak : bool
        ``margin_lower > margin_upper``: the destabilising set crosses at a frequency where the
        evaluated upper bound is below ``1 / margin_upper``, so the grid missed a peak of mu and
        ``margin_lower`` guarantees nothing (real mu of purely real structures peaks in spikes).
    mu_upper_peak, mu_upper_peak_omega : float
        Largest mu upper bound and its frequency [rad/s] (inf for w = inf).
    mu_lower_peak, mu_lower_peak_omega : float
        Largest verified mu lower bound and its frequency.
    destabilising_delta : (n,) ndarray
        Normalised parameters of the destabilising set, ``max |delta| = margin_upper``.
    destabilising_values : dict
        The same set as physical values (``ParametricLFT.values``).
    destabilising_source : str
        ``"mu lower bound"`` or ``"vertex search"``.
    stable_delta : (n,) ndarray
        The same direction at the last stable scaling of the bisection.
    omega, mu_upper, mu_lower : (nf,) ndarray
        Grid (with refinement points) and the bounds on it.
    mu_at_zero, mu_at_infinity : tuple (upper, lower)
        The bounds on the real matrices ``M(0)`` and ``M(inf)``.
    nominal_poles : ndarray
        Poles of the nominal closed loop.
    """

    margin_lower: float
    margin_upper: float
    grid_missed_peak: bool
    mu_upper_peak: float
    mu_upper_peak_omega: float
    mu_lower_peak: float
    mu_lower_peak_omega: float
    destabilising_delta: np.ndarray
    destabilising_values: dict
    destabilising_source: str
    stable_delta: np.ndarray
    omega: np.ndarray
    mu_upper: np.ndarray
    mu_lower: np.ndarray
    mu_at_zero: tuple
    mu_at_infinity: tuple
    nominal_poles: np.ndarray


def closed_loop_matrix(cl, omega):
    """Frequency response ``(nf, ny, nu)`` of a StateSpace; ``omega = inf`` gives ``D``."""
    return ss_response(cl.A, cl.B, cl.C, cl.D, omega)   # continuous time: omega = inf gives D


def _deltas_of(blocks, D):
    """Normalised parameters (n,) of a structured perturbation matrix (repeated real scalars)."""
    out, k = [], 0
    for b in blocks.blocks:
        out.append(float(np.real(np.trace(D[k:k + b.rows, k:k + b.rows])) / b.rows))
        k += b.rows
    return np.array(out)


def robust_stability_margin(lft, K, omega=None, *, vertex_search: bool | None = None,
                            tol: float = 1e-4, zoom: int = 2, seed: int = 0) -> RobustStabilityMargin:
    """Robust stability margin of ``F_u(P, Delta)`` with ``u = K (r - y)`` (see the module docstring).

    Parameters
    ----------
    lft : ParametricLFT
    K : control.StateSpace (continuous time)
    omega : array_like, optional
        Frequency grid [rad/s] (> 0); default 41 points over 1e-3..1e2 rad/s. The peak
        of the upper bound is zoomed ``zoom`` times (5 points between its neighbours);
        ``w = 0`` and ``w = inf`` are always added.
    vertex_search : bool, optional
        Search the vertex directions as well (default: up to VERTEX_MAX parameters).
    tol : float
        Tolerance of the mu upper bound (the bound is certified either way).
    seed : int
        Seed of the mu lower bound.

    Raises
    ------
    DesignError
        If the controller is not a continuous StateSpace of the right size or the
        nominal loop is unstable (the margin is then 0).
    """
    cl = closed_loop(lft, K, "S_o")
    poles = np.linalg.eigvals(np.asarray(cl.A, float))
    if poles.size and poles.real.max() >= 0:
        raise DesignError(f"the nominal closed loop is unstable (pole {poles[np.argmax(poles.real)]:.4g}): "
                          "the robust stability margin is 0")
    nw, bs, n = lft.n_w, lft.blocks, len(lft.parameters)
    Mss = control.ss(*_split(cl, nw))
    w = np.logspace(-3, 2, 41) if omega is None else np.asarray(omega, float)
    if w.size == 0 or not np.all(np.isfinite(w) & (w > 0)):
        raise MuError(f"omega must hold finite frequencies > 0 rad/s, got {w[:5]}")

    def bounds(wv):
        Mw = closed_loop_matrix(Mss, wv)
        ub = mu_upper_bound(Mw, bs, tol=tol)
        lb = mu_lower_bound(Mw, bs, upper=ub, seed=seed)
        return ub.upper, lb.lower, lb.delta

    up, low, dels = bounds(w)
    for _ in range(zoom):          # zoom on the peak of the upper bound (log frequency)
        k = int(np.argmax(up))
        a, b = w[max(k - 1, 0)], w[min(k + 1, w.size - 1)]
        wn = np.geomspace(a, b, 7)[1:-1]
        wn = wn[~np.isin(wn, w)]
        if wn.size == 0:
            break
        un, ln, dn = bounds(wn)
        w, up, low, dels = (np.concatenate([w, wn]), np.concatenate([up, un]), np.concatenate([low, ln]),
                            np.concatenate([dels, dn]))
        o = np.argsort(w)
        w, up, low, dels = w[o], up[o], low[o], dels[o]
    ends = closed_loop_matrix(Mss, [0.0, np.inf]).real.astype(complex)   # real matrices at 0 and inf
    ub_e = mu_upper_bound(ends, bs, tol=tol)
    lb_e = mu_lower_bound(ends, bs, upper=ub_e, seed=seed)
    ups = np.concatenate([up, ub_e.upper])
    lows = np.concatenate([low, lb_e.lower])
    ws = np.concatenate([w, [0.0, np.inf]])
    deltas = np.concatenate([dels, lb_e.delta])
    ku, kl = int(np.argmax(ups)), int(np.argmax(lows))
    mu_up, mu_lo = float(ups[ku]), float(lows[kl])
    margin_lower = 1.0 / mu_up if mu_up > 0 else np.inf
    # directions: the lower bound's perturbations at the best frequencies, then the vertices
    cand = []
    for k in np.argsort(-lows)[:3]:
        if lows[k] > 0:
            d = _deltas_of(bs, deltas[k])
            cand.append(d / np.abs(d).max())
    src = ["mu lower bound"] * len(cand)
    if vertex_search is None:
        vertex_search = n <= VERTEX_MAX
    if vertex_search:
        V = np.array(list(itertools.product((-1.0, 1.0), repeat=n)))
        cand += list(V)
        src += ["vertex search"] * len(V)
    t_max = (1.0 / mu_lo if mu_lo > 0 else 10.0 * margin_lower if np.isfinite(margin_lower) else 10.0) * 1.05
    best = (np.inf, None, None, "none found")
    if cand:
        dirs = np.array(cand)
        hi, lo = _first_unstable(Mss, nw, np.array(lft.repeats), dirs, t_max)
        j = int(np.argmin(hi))
        if np.isfinite(hi[j]):
            best = (float(hi[j]), dirs[j] * hi[j], dirs[j] * lo[j], src[j])
    t, dd, ds, source = best
    if dd is None:
        dd = ds = np.full(n, np.nan)
    else:
        # the crossing frequency of the destabilising point: the grid may have missed a
        # narrow peak there, and mu(M(j w_c)) >= 1 / t holds at it; add it to the sweep
        lam = np.linalg.eigvals(_loop_matrices(Mss, nw, dd[None], np.array(lft.repeats))[0])
        wc = abs(lam[np.argmax(lam.real)].imag)
        if wc > 0 and np.isfinite(wc):
            wn = wc * np.array([1 - 1e-3, 1 - 1e-6, 1.0, 1 + 1e-6, 1 + 1e-3])
            un, ln, dn = bounds(wn)
            w, up, low = np.concatenate([w, wn]), np.concatenate([up, un]), np.concatenate([low, ln])
            o = np.argsort(w)
            w, up, low = w[o], up[o], low[o]
            ups = np.concatenate([ups, un])
            lows = np.concatenate([lows, ln])
            ws = np.concatenate([ws, wn])
            ku, kl = int(np.argmax(ups)), int(np.argmax(lows))
            mu_up, mu_lo = float(ups[ku]), float(lows[kl])
            margin_lower = 1.0 / mu_up if mu_up > 0 else np.inf
    # the destabilising set proves mu >= 1 / t at its crossing frequency; an upper bound below that means
    # the grid (and the refinement at the crossing) missed the peak: the grid's margin is then no guarantee
    grid_missed_peak = bool(np.isfinite(t) and margin_lower > t * (1.0 + 1e-6))
    return RobustStabilityMargin(
        margin_lower=margin_lower, margin_upper=t, grid_missed_peak=grid_missed_peak, mu_upper_peak=mu_up, mu_upper_peak_omega=float(ws[ku]),
        mu_lower_peak=mu_lo, mu_lower_peak_omega=float(ws[kl]), destabilising_delta=dd,
        destabilising_values=lft.values(dd) if np.all(np.isfinite(dd)) else {},
        destabilising_source=source, stable_delta=ds, omega=w, mu_upper=up,
        mu_lower=low, mu_at_zero=(float(ub_e.upper[0]), float(lb_e.lower[0])),
        mu_at_infinity=(float(ub_e.upper[1]), float(lb_e.lower[1])), nominal_poles=np.sort_complex(poles))


@dataclass(frozen=True)
class WorstCaseGain:
    """Worst-case peak gain of a closed-loop channel over ``scale`` x the parameter ranges.

    Fields
    ------
    channel : str
    scale : float
    gain_upper : float
        Guaranteed: ``||T_Delta||_inf <= gain_upper`` on the grid for every parameter set
        (inf when robust stability over the scaled ranges is not guaranteed).
    gain_upper_omega : float
    gain_lower : float
        Peak gain of the channel at ``worst_delta`` (an actual parameter set, loop stable).
    gain_lower_omega : float
    worst_delta : (n,) ndarray  normalised, ``max |delta| <= scale``
    worst_values : dict  physical values
    nominal_gain : float  peak gain at the nominal parameters
    omega, upper : (nf,) ndarray  per-frequency upper bound of the worst gain
    """

    channel: str
    scale: float
    gain_upper: float
    gain_upper_omega: float
    gain_lower: float
    gain_lower_omega: float
    worst_delta: np.ndarray
    worst_values: dict
    nominal_gain: float
    omega: np.ndarray
    upper: np.ndarray


def _fu(Mw, nw, Dl):
    """``F_u`` of frequency stacks ``(nf, nw + pe, nw + pv)`` at one Delta ``(nw, nw)``."""
    M11, M12, M21, M22 = Mw[:, :nw, :nw], Mw[:, :nw, nw:], Mw[:, nw:, :nw], Mw[:, nw:, nw:]
    X = np.linalg.solve(np.eye(nw) - M11 @ Dl, M12)
    return M22 + M21 @ Dl @ X


def worst_case_gain(lft, K, channel: str = "S_o", omega=None, *, scale: float = 1.0,
                    margin: RobustStabilityMargin | None = None, rtol: float = 1e-3, tol: float = 1e-4,
                    vertex_search: bool | None = None, seed: int = 0) -> WorstCaseGain:
    """Worst-case gain of ``channel`` over ``scale`` x the ranges (see the module docstring).

    ``omega`` defaults to 31 points log-spaced over 1e-3..1e2 rad/s; the peak of the
    upper bound is refined by two zoom levels (the bound holds on the evaluated
    frequencies; ``rtol`` is the relative bracket of gamma per frequency, ``tol`` the
    mu upper bound's tolerance). ``margin`` (from
    :func:`robust_stability_margin`) avoids recomputing robust stability.
    """
    if not (scale > 0):
        raise DesignError(f"scale must be > 0, got {scale!r}")
    cl = closed_loop(lft, K, channel)
    nw, n = lft.n_w, len(lft.parameters)
    reps = np.array(lft.repeats)
    if margin is None:
        margin = robust_stability_margin(lft, K, vertex_search=False, seed=seed)
    w = np.logspace(-3, 2, 31) if omega is None else np.asarray(omega, float)
    pv = cl.ninputs - nw
    pe = cl.noutputs - nw
    bs = BlockStructure(lft.blocks.blocks + (Block.full(pv, pe),))

    def mu_of(Mw, gam):
        N = Mw.copy()
        N[:, nw:, :] /= gam[:, None, None]
        return mu_upper_bound(N, bs, tol=tol).upper

    def upper_at(wv):
        """Per frequency the smallest gamma (to rtol) with mu_upper(N_gamma) < 1 (Illinois method)."""
        Mw = closed_loop_matrix(cl, wv)
        Mw[:, :nw, :] *= scale
        nom = np.linalg.norm(Mw[:, nw:, nw:], ord=2, axis=(1, 2))
        if margin.margin_lower <= scale:
            return np.full(wv.size, np.inf), nom
        # f(log gamma) = log mu_upper(N_gamma): decreasing; bracket [lo (f >= 0), hi (f < 0)]
        lo = np.maximum(nom, 1e-12)
        flo = np.log(np.maximum(mu_of(Mw, lo), 1e-300))
        hi = lo.copy()
        fhi = flo.copy()
        hi[flo < 0], fhi[flo < 0] = lo[flo < 0], flo[flo < 0]    # nominal already certified
        need = np.flatnonzero(fhi >= 0)
        step = 2.0
        for _ in range(20):
            if need.size == 0:
                break
            hi[need] = lo[need] * step
            fhi[need] = np.log(np.maximum(mu_of(Mw[need], hi[need]), 1e-300))
            ok = fhi[need] < 0
            lo[need[~ok]], flo[need[~ok]] = hi[need[~ok]], fhi[need[~ok]]
            need = need[~ok]
            step *= 2.0
        hi[need] = np.inf
        act = np.flatnonzero(np.isfinite(hi) & (hi > lo * (1 + rtol)))
        side = np.zeros(wv.size, int)
        for _ in range(60):
            if act.size == 0:
                break
            a, b = np.log(lo[act]), np.log(hi[act])
            fa, fb = flo[act], fhi[act]
            x = np.where(fa > fb, b - fb * (b - a) / np.where(fa > fb, fb - fa, -1.0), 0.5 * (a + b))
            # keep the new point inside the bracket, away from its ends
            x = np.clip(x, a + 0.02 * (b - a), b - 0.02 * (b - a))
            g = np.exp(x)
            fx = np.log(np.maximum(mu_of(Mw[act], g), 1e-300))
            below = fx < 0
            hi[act[below]], fhi[act[below]] = g[below], fx[below]
            lo[act[~below]], flo[act[~below]] = g[~below], fx[~below]
            # Illinois: halve the stale end's value when the same end moves twice
            stale_lo = below & (side[act] == 1)
            stale_hi = ~below & (side[act] == -1)
            flo[act[stale_lo]] *= 0.5
            fhi[act[stale_hi]] *= 0.5
            side[act] = np.where(below, 1, -1)
            act = act[hi[act] > lo[act] * (1 + rtol)]
        return hi, nom

    up, nom = upper_at(w)
    for _ in range(2):      # zoom on the peak
        k = int(np.argmax(np.where(np.isfinite(up), up, -1.0) if np.isfinite(up).any() else nom))
        a, b = w[max(k - 1, 0)], w[min(k + 1, w.size - 1)]
        wn = np.geomspace(a, b, 9)[1:-1]
        un, nn = upper_at(wn)
        w, up, nom = (np.concatenate([w, wn]), np.concatenate([up, un]), np.concatenate([nom, nn]))
        o = np.argsort(w)
        w, up, nom = w[o], up[o], nom[o]
    ku = int(np.argmax(up))
    # lower bound: actual parameter sets in the range, loop stable, peak gain over the grid
    cands = [np.zeros(n)]
    if np.isfinite(up).any():
        for k in np.argsort(-np.where(np.isfinite(up), up, 0))[:3]:
            Mk = closed_loop_matrix(cl, w[k:k + 1])
            Mk[:, :nw, :] *= scale
            Mk[:, nw:, :] /= up[k] * (1 - 2 * rtol)
            lb = mu_lower_bound(Mk, bs, seed=seed)
            if lb.lower[0] > 0:
                d = _deltas_of(lft.blocks, lb.delta[0][:nw, :nw])
                cands.append(scale * np.clip(d / max(np.abs(d).max(), 1.0), -1, 1))
    if vertex_search is None:
        vertex_search = n <= 10
    if vertex_search:
        cands += [scale * np.array(v) for v in itertools.product((-1.0, 1.0), repeat=n)]
    if np.all(np.isfinite(margin.destabilising_delta)) and margin.margin_upper > 0:
        # close to the stability boundary inside the range: large gains live there
        f = min(scale / margin.margin_upper, 1.0) * (1 - 1e-3)
        cands.append(margin.destabilising_delta * f)
    C = np.array(cands)
    alpha = _abscissa(_loop_matrices(cl, nw, C, reps))
    wf = np.unique(np.concatenate([w, np.geomspace(w.min(), w.max(), 200)]))
    Mw = closed_loop_matrix(cl, wf)
    best = (-1.0, 0.0, np.zeros(n))
    for d, a in zip(C, alpha):
        if not a < 0:
            continue
        Dl = np.diag(np.repeat(d, reps))
        g = np.linalg.norm(_fu(Mw, nw, Dl), ord=2, axis=(1, 2))
        k = int(np.argmax(g))
        if g[k] > best[0]:
            best = (float(g[k]), float(wf[k]), d)
    gl, wl, dl = best
    if gl >= 0 and not np.any(w == wl):
        # the lower bound's frequency may lie between the upper bound's: cover it too
        un, nn = upper_at(np.array([wl]))
        w, up, nom = np.concatenate([w, un * 0 + wl]), np.concatenate([up, un]), np.concatenate([nom, nn])
        o = np.argsort(w)
        w, up, nom = w[o], up[o], nom[o]
        ku = int(np.argmax(up))
    return WorstCaseGain(channel=channel, scale=float(scale), gain_upper=float(up[ku]),
                         gain_upper_omega=float(w[ku]), gain_lower=gl, gain_lower_omega=wl,
                         worst_delta=dl, worst_values=lft.values(dl), nominal_gain=float(nom.max()),
                         omega=w, upper=up)
