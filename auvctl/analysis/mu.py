"""Structured singular value (mu) analysis over frequency.

Public API of the mu toolkit: block structures (:mod:`auvctl.analysis.blocks`),
the D,G-scaling upper bound (:mod:`auvctl.analysis.mu_upper`), the verified
lower bound (:mod:`auvctl.analysis.mu_lower`: power iterations of
:mod:`auvctl.analysis.mu_power`, exact real-parameter solves of
:mod:`auvctl.analysis.mu_real`, a scale-free singularity certificate) and,
here, their evaluation over a frequency grid with refinement of the peak.

Method: docs/method.md section 4 (mu analysis of ``T_zw`` against a block
structure; robust performance with a full complex performance block);
Skogestad & Postlethwaite, *Multivariable Feedback Control*, 2nd ed.,
chapter 8 (mu, its bounds, frequency-by-frequency evaluation);
Packard & Doyle, Automatica 29(1) 1993 (bounds). ``sup_w mu(T_zw(jw)) < 1``
certifies robustness against every admissible ``Delta`` with ``||Delta|| <= 1``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from auvctl.analysis.blocks import Block, BlockStructure, MuError
from auvctl.freqresp import StateSpaceResponse, check_omega
from auvctl.analysis.mu_lower import ORDER_RTOL, MuLowerBound, mu_lower_bound
from auvctl.analysis.mu_upper import MuUpperBound, mu_upper_bound

__all__ = [
    "Block", "BlockStructure", "MuError",
    "MuUpperBound", "MuLowerBound", "MuResponse",
    "mu_upper_bound", "mu_lower_bound", "mu_frequency_response", "ORDER_RTOL",
]

_ZOOM_LEVELS = 4
_ZOOM_POINTS = 9


@dataclass(frozen=True)
class MuResponse:
    """mu bounds over frequency (grid plus the points added by refinement).

    Fields
    ------
    omega : (nf,) ndarray
        Frequencies [rad/s], sorted, including refinement points.
    upper, lower : (nf,) ndarray
        mu upper bound and verified lower bound at each frequency (the lower
        bound is never clipped: ``lower <= upper (1 + ORDER_RTOL)`` because a
        candidate above the upper bound is rejected, see ``lower_bound.status``).
    gap : (nf,) ndarray
        Relative gap ``(upper - lower) / upper`` (0 where ``upper`` is 0; down
        to ``-ORDER_RTOL`` where the bounds agree to rounding).
    peak_upper, peak_upper_omega : float
        Largest upper bound and its frequency.
    peak_lower, peak_lower_omega : float
        Largest lower bound and its frequency.
    peak_delta : (n_in, n_out) ndarray
        Destabilising perturbation at ``peak_lower_omega``:
        ``sigma_max = 1 / peak_lower``, ``det(I - M(j w) peak_delta) = 0``.
    on_grid : (nf,) bool ndarray
        True for the frequencies of the requested grid.
    n_refined : int
        Number of frequencies added by peak refinement.
    upper_bound : MuUpperBound
        Upper bound details (D scalings per frequency) on ``omega``.
    lower_bound : MuLowerBound or None
        Lower bound details (perturbations) on ``omega``; None if not computed.
    blocks : BlockStructure
    """

    omega: np.ndarray
    upper: np.ndarray
    lower: np.ndarray
    gap: np.ndarray
    peak_upper: float
    peak_upper_omega: float
    peak_lower: float
    peak_lower_omega: float
    peak_delta: np.ndarray
    on_grid: np.ndarray
    n_refined: int
    upper_bound: MuUpperBound
    lower_bound: MuLowerBound | None
    blocks: BlockStructure


def mu_frequency_response(sys_or_frd, omega=None, blocks=None, refine: bool = True, *,
                          compute_lower: bool = True, tol: float = 1e-7,
                          seed: int = 0) -> MuResponse:
    """mu upper and lower bounds of a system's frequency response.

    Parameters
    ----------
    sys_or_frd : control.StateSpace, control.TransferFunction,
                 control.FrequencyResponseData, or array_like (nf, n_out, n_in)
        The closed loop seen by ``Delta`` (``M`` in the ``M``-``Delta`` loop).
        An array is a precomputed response at ``omega``.
    omega : array_like (nf,), optional
        Frequencies [rad/s] (> 0). Required for arrays; for an FRD the data
        frequencies are used by default; for models a log grid around the
        poles (200 points) is used by default.
    blocks : BlockStructure, sequence of Block, or MATLAB N x 2 description
    refine : bool
        Refine the peaks of the upper bound by local zooming (models and
        smooth FRDs only; ignored for arrays). Refined points are added to
        the returned grid.
    compute_lower : bool
        Compute the lower bound (and the peak perturbation).
    tol : float
        Tolerance of the upper bound (see :func:`mu_upper_bound`).
    seed : int
        Seed of the lower bound's random starts.

    Returns
    -------
    MuResponse
        Fields ``omega``, ``upper``, ``lower``, ``gap``, ``peak_upper``,
        ``peak_upper_omega``, ``peak_lower``, ``peak_lower_omega``,
        ``peak_delta``, ``on_grid``, ``n_refined``, ``upper_bound``,
        ``lower_bound``, ``blocks``.

    Raises
    ------
    MuError
        On a missing or invalid block structure, frequency grid or system.
    """
    if blocks is None:
        raise MuError("blocks must be given (BlockStructure or N x 2 description), got None")
    bs = BlockStructure.coerce(blocks)
    evaluate, omega, poles = _evaluator(sys_or_frd, omega)
    M = bs.validate(evaluate(omega), name="frequency response")
    ub = mu_upper_bound(M, bs, tol=tol)
    on_grid = np.ones(omega.size, dtype=bool)
    n_ref = 0
    if refine and evaluate.refinable:
        omega, M, ub, on_grid = _refine(evaluate, omega, M, ub, bs, tol, poles)
        n_ref = int(np.count_nonzero(~on_grid))
    upper = ub.upper
    if compute_lower:
        # candidates above the upper bound are rejected inside (status recorded),
        # so lower <= upper * (1 + ORDER_RTOL) holds without clipping
        lb = mu_lower_bound(M, bs, upper=ub, seed=seed)
        lower = lb.lower
    else:
        lb, lower = None, np.zeros_like(upper)
    gap = np.where(upper > 0, (upper - lower) / np.where(upper > 0, upper, 1.0), 0.0)
    ku, kl = int(np.argmax(upper)), int(np.argmax(lower))
    pdelta = lb.delta[kl] if lb is not None else np.zeros(bs.delta_shape, complex)
    return MuResponse(
        omega=omega, upper=upper, lower=lower, gap=gap,
        peak_upper=float(upper[ku]), peak_upper_omega=float(omega[ku]),
        peak_lower=float(lower[kl]), peak_lower_omega=float(omega[kl]),
        peak_delta=pdelta, on_grid=on_grid, n_refined=n_ref, upper_bound=ub,
        lower_bound=lb, blocks=bs)


# --------------------------------------------------------------- evaluation
class _Eval:
    def __init__(self, fn, refinable):
        self.fn, self.refinable = fn, refinable

    def __call__(self, w):
        return self.fn(np.asarray(w, dtype=float))


def _check_omega(omega, name="omega"):
    return check_omega(omega, name, error=MuError)


def _evaluator(sys, omega):
    """(evaluator, omega, poles) for a model, an FRD or an array."""
    import control

    if isinstance(sys, control.FrequencyResponseData):
        data = np.moveaxis(np.asarray(sys.frdata), -1, 0)
        smooth = getattr(sys, "ifunc", None) is not None
        if omega is None:
            w = _check_omega(sys.omega, "FRD omega")
            return _Eval(lambda x: data if (x.shape == w.shape and np.array_equal(x, w))
                         else _frd_eval(sys, x), smooth), w, None
        return _Eval(lambda x: _frd_eval(sys, x), smooth), _check_omega(omega), None
    if isinstance(sys, control.TransferFunction):
        sys = control.ss(sys)
    if isinstance(sys, control.StateSpace):
        A, B, C, D = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
        dt = sys.dt
        dt = 0.0 if dt in (None, 0) else (1.0 if dt is True else float(dt))
        poles = np.linalg.eigvals(A) if A.size else np.zeros(0)
        if omega is None:
            omega = _default_grid(poles, dt)
        w = _check_omega(omega)
        if dt > 0 and np.any(w > np.pi / dt):
            raise MuError(f"omega must be <= the Nyquist frequency pi/dt = {np.pi / dt:g} "
                          f"rad/s for a discrete-time system, got max {w.max():g}")
        return _Eval(_ss_evaluator(A, B, C, D, dt), True), w, (poles, dt)
    if omega is None:
        raise MuError("omega must be given with a precomputed response array, got None")
    w = _check_omega(omega)
    try:
        arr = np.asarray(sys, dtype=complex)
    except (TypeError, ValueError) as exc:
        raise MuError("sys_or_frd must be a control system, an FRD or a complex array "
                      f"(nf, n_out, n_in), got {type(sys).__name__}") from exc
    if arr.ndim != 3 or arr.shape[0] != w.size:
        raise MuError(f"response array must be (nf, n_out, n_in) with nf = len(omega) = "
                      f"{w.size}, got shape {arr.shape}")
    return _Eval(lambda x: arr, False), w, None


def _frd_eval(sys, w):
    try:
        return np.moveaxis(np.asarray(sys.eval(w, squeeze=False)), -1, 0)
    except Exception as exc:  # control raises ValueError outside the data
        raise MuError(f"cannot evaluate the FRD at the requested frequencies: {exc}") from exc


def _ss_evaluator(A, B, C, D, dt):
    """``C (sI - A)^-1 B + D`` at ``s = jw`` (or ``exp(jw dt)``), batched (:class:`auvctl.freqresp.StateSpaceResponse`,
    its Schur form computed once for every evaluation, the refinement's included)."""
    resp = StateSpaceResponse.of(A, B, C, D, dt)

    def evaluate(w):
        try:
            return resp(w)
        except np.linalg.LinAlgError as exc:
            raise MuError("the system has a pole on the evaluated frequency grid (sI - A is "
                          "singular); choose omega away from its imaginary-axis poles") from exc
    return evaluate


def _default_grid(poles, dt):
    mags = np.abs(poles[np.abs(poles) > 1e-9]) if dt == 0 else np.abs(np.log(
        poles[np.abs(poles) > 1e-12].astype(complex))) / dt
    lo = np.floor(np.log10(mags.min())) - 1 if mags.size else -2.0
    hi = np.ceil(np.log10(mags.max())) + 1 if mags.size else 2.0
    w = np.logspace(lo, hi, 200)
    return w[w <= np.pi / dt] if dt > 0 else w


# --------------------------------------------------------------- refinement
def _refine(evaluate, omega, M, ub, bs, tol, poles, n_peaks=3):
    """Zoom on the largest local maxima of the upper bound (log frequency)."""
    order = np.argsort(omega)
    omega, M = omega[order], M[order]
    ub = _take(ub, order)
    grid = np.ones(omega.size, dtype=bool)
    w_all, M_all, ub_all, g_all = omega, M, ub, grid
    if omega.size < 2:
        return w_all, M_all, ub_all, g_all
    lw = np.log(np.maximum(omega, 1e-300))
    u = ub.upper
    loc = [k for k in range(omega.size)
           if (k == 0 or u[k] >= u[k - 1]) and (k == omega.size - 1 or u[k] >= u[k + 1])]
    loc = sorted(loc, key=lambda k: -u[k])[:n_peaks]
    brackets = [(lw[max(k - 1, 0)], lw[min(k + 1, omega.size - 1)]) for k in loc]
    # lightly damped poles inside the grid: a resonance narrower than the grid
    if poles is not None:
        p, dt = poles
        if p.size:
            s = np.log(p.astype(complex)) / dt if dt > 0 else p
            wn, zeta = np.abs(s), -s.real / np.maximum(np.abs(s), 1e-300)
            for wk, zk in zip(wn, zeta):
                if 0 < zk < 0.3 and omega[0] < wk < omega[-1]:
                    h = max(zk, 1e-4)
                    brackets.append((np.log(wk) - 2 * h, np.log(wk) + 2 * h))
    for _ in range(_ZOOM_LEVELS):
        if not brackets:
            break
        pts = [np.linspace(a, b, _ZOOM_POINTS + 2)[1:-1] for a, b in brackets]
        wn = np.unique(np.exp(np.concatenate(pts)))
        wn = wn[(wn > 0) & ~np.isin(wn, w_all)]
        if wn.size == 0:
            break
        Mn = bs.validate(evaluate(wn), name="frequency response")
        d0 = None
        if bs.all_scalar_scalings:
            near = np.clip(np.searchsorted(w_all, wn), 1, w_all.size - 1)
            left = np.abs(np.log(wn) - np.log(np.maximum(w_all[near - 1], 1e-300)))
            near = np.where(left < np.abs(np.log(w_all[near]) - np.log(wn)), near - 1, near)
            d0 = ub_all.d_scalars[near]
        un = mu_upper_bound(Mn, bs, tol=tol, d_init=d0)
        w_all = np.concatenate([w_all, wn])
        M_all = np.concatenate([M_all, Mn])
        ub_all = _cat(ub_all, un)
        g_all = np.concatenate([g_all, np.zeros(wn.size, dtype=bool)])
        o = np.argsort(w_all)
        w_all, M_all, ub_all, g_all = w_all[o], M_all[o], _take(ub_all, o), g_all[o]
        # new brackets around the best point of each zoom window
        new = []
        for (a, b), pp in zip(brackets, pts):
            lp = np.concatenate([[a], pp, [b]])
            vals = np.interp(lp, np.log(np.maximum(w_all, 1e-300)), ub_all.upper)
            k = int(np.argmax(vals))
            new.append((lp[max(k - 1, 0)], lp[min(k + 1, lp.size - 1)]))
        brackets = sorted(set(new))
    return w_all, M_all, ub_all, g_all


def _take(ub: MuUpperBound, idx) -> MuUpperBound:
    return MuUpperBound(**{f: (getattr(ub, f)[idx] if f != "blocks" else ub.blocks)
                           for f in ub.__dataclass_fields__})


def _cat(a: MuUpperBound, b: MuUpperBound) -> MuUpperBound:
    return MuUpperBound(**{f: (np.concatenate([getattr(a, f), getattr(b, f)])
                               if f != "blocks" else a.blocks)
                           for f in a.__dataclass_fields__})
