"""D-K iteration (mu synthesis) for a generalized plant.

Implements the mu synthesis of ``docs/method.md`` section 4 as in Zhou, Doyle &
Glover, *Robust and Optimal Control* (1996), chapter 11 (structured singular
value and the D-K iteration overview), Packard & Doyle (Automatica 1993) and
Skogestad & Postlethwaite, *Multivariable Feedback Control*, 2nd ed., section 8.12:

1. **K step** -- H-infinity synthesis (:func:`auvctl.design.hinf.hinf_synthesis`,
   SLICOT SB10AD) for the D-scaled plant ``D_l(s) P D_r(s)^-1``, where
   ``D_l = diag(d_1 I_{cols_1}, ..., I_{cols_N}, I_ny)`` acts on ``z`` and
   ``D_r = diag(d_1 I_{rows_1}, ..., I_{rows_N}, I_nu)`` on ``w`` (they commute
   with ``Delta``; the performance block, the last one, keeps ``d_N = 1``).
   The first K step uses ``D = I``.
2. **D step** -- mu upper bound of the closed loop ``N = F_l(P, K)`` on the
   frequency grid (:func:`auvctl.analysis.mu.mu_upper_bound`), whose optimal
   scalar scalings ``d_i(w)`` are fitted by stable, minimum-phase, biproper
   ``d_i(s)`` (:func:`auvctl.design.dscale_fit.fit_magnitude`), weighted towards
   the frequencies where mu is large.
3. Repeat while the peak of the mu upper bound decreases by more than ``tol``
   (relative), at most ``max_iter`` iterations. The **best** controller (lowest
   mu peak) is kept, not the last.

Plain D-K iteration converges slowly when mu is flat over a wide band (the
distillation example of S&P: the published mu-Tools run has 1.0189 after three
K steps and 0.9977 after eleven, the book's MATLAB file 1.1798, 1.0275, 1.0207
and 0.9975 after nine, against 0.974 reachable with Lundstrom's D scales; plain
D-K here: 1.1804, 1.0350, 1.0301, then about -0.4 % per iteration, 1.0110 after
eleven). When the plain step (D
target ``d_k``) lowers the peak by less than ``line_search_below`` (relative,
default 0.5 %), the iteration also tries D targets along the last change of the
optimal scalings, ``d_k (d_k / d_{k-1})^beta`` for the other ``beta`` in
``d_extrapolation`` (default ``(0, 3, 8)``), and keeps the candidate whose closed
loop has the lowest mu upper-bound peak (a line search; every candidate is a
complete, verified K and D step). ``d_extrapolation=(0.0,)`` gives plain D-K
iteration. The iteration stops when the best peak has not fallen by more than
``tol`` (default 0.2 %) for ``patience`` (default 1) iterations: "stop when the
gains flatten".

Defaults (measured, ``benchmarks/bench_dk.py``): fourth-order D fits, at most 10
iterations. On S&P's distillation column (61 frequencies) they reach a verified
mu upper bound of 0.9887 in 21 K steps; on Mackenroth's aircraft (2004, sec.
14.1; 100 frequencies) 0.9765 in 10 K steps.

Final verification, on the returned controller: closed loop stable; mu upper
*and* lower bounds of ``F_l(P, K)`` recomputed on a dense grid with peak
refinement (:func:`auvctl.analysis.mu.mu_frequency_response`). Optional
controller order reduction by balanced truncation (:func:`control.balred`) is
verified the same way.

Every mu value reported is labelled as an upper or a lower bound.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import control
import numpy as np

from auvctl import freqresp
from auvctl.design.dscale_fit import DEFAULT_TOL, MAX_ORDER, fit_magnitude
from auvctl.design.generalized_plant import GeneralizedPlant
from auvctl.design.hinf import GAMMA_MARGIN, hinf_synthesis
from auvctl.errors import AuvctlError, DesignError, SynthesisError

__all__ = [
    "DEFAULT_EXTRAPOLATION",
    "DEFAULT_LINE_SEARCH_BELOW",
    "DkIterationRecord",
    "DkStep",
    "DScaleIteration",
    "DkResult",
    "dk_iteration",
    "frequency_response",
]


#: Exponents ``beta`` of the D-scale extrapolation tried in each iteration (a line
#: search; ``(0.0,)`` is plain D-K iteration). See :func:`dk_iteration`.
DEFAULT_EXTRAPOLATION = (0.0, 3.0, 8.0)
#: The extrapolated candidates are evaluated only when the first one lowers the mu
#: peak by less than this fraction (see :func:`dk_iteration`).
DEFAULT_LINE_SEARCH_BELOW = 5e-3

# ----------------------------------------------------------------------------
# results
# ----------------------------------------------------------------------------
@dataclass(frozen=True)
class DkIterationRecord:
    """One D-K iteration (one K step and the D step on its closed loop).

    Attributes
    ----------
    iteration : int
        0-based; iteration 0 uses ``D = I``.
    gamma : float
        H-infinity norm of the D-scaled closed loop achieved by the K step.
    mu_upper_peak : float
        Peak over the design grid of the mu **upper bound** of ``F_l(P, K)``.
    mu_upper_peak_frequency : float
        Frequency (rad/s) of that peak.
    d_orders : tuple of int
        Orders of the D fits used by this K step (zeros for iteration 0).
    controller_order : int
        States of the controller of this iteration.
    elapsed_s : float
        Wall time since the start of :func:`dk_iteration`.
    d_extrapolation : float
        Exponent ``beta`` of the D scales this K step used (0: the optimal D of
        the previous loop; see :func:`dk_iteration`).
    k_steps : int
        K steps evaluated in this iteration (one, or one per extrapolation
        candidate when the line search ran).
    """

    iteration: int
    gamma: float
    mu_upper_peak: float
    mu_upper_peak_frequency: float
    d_orders: tuple
    controller_order: int
    elapsed_s: float
    d_extrapolation: float = 0.0
    k_steps: int = 1


@dataclass(frozen=True)
class DkStep:
    """A step finished within a D-K iteration (``step_progress`` of :func:`dk_iteration`).

    Attributes
    ----------
    iteration : int
        The iteration it belongs to (0-based).
    step : str
        ``"fit"`` (rational D fits of the previous loop's D scales), ``"K"`` (H-infinity
        K step on the scaled plant) or ``"D"`` (mu upper bound and D scales of the new loop).
    value : float
        fit: the largest relative fit error; K: the achieved gamma; D: the mu upper-bound peak.
    elapsed_s : float
        Wall time since the start of :func:`dk_iteration`.
    candidate : int
        Which candidate of the iteration's line search (0: the first; 1, 2, ...: D extrapolated further).
    extrapolation : float
        The candidate's extrapolation exponent beta (0: the previous loop's D scales themselves).
    """

    iteration: int
    step: str
    value: float
    elapsed_s: float
    candidate: int = 0
    extrapolation: float = 0.0


@dataclass(frozen=True)
class DScaleIteration:
    """D scales of one iteration's closed loop and their rational fits.

    Attributes
    ----------
    iteration : int
        The iteration whose K step used these fits (>= 1).
    omega : numpy.ndarray
        Design grid (rad/s).
    d_samples : numpy.ndarray
        ``(nf, n_blocks - 1)`` optimal scalings of the mu upper bound of the
        previous iteration's loop (last block normalised to 1, not listed).
    d_target : numpy.ndarray
        What was fitted: ``d_samples`` extrapolated with exponent ``beta``.
    d_fitted : numpy.ndarray
        ``(nf, n_blocks - 1)`` magnitudes ``|d_i(j omega)|`` of the fits.
    orders, errors : tuple
        Fit order and weighted RMS log-magnitude error per block.
    fits : tuple of DScaleFit
        The fits (with their state-space models).
    beta : float
        Extrapolation exponent.
    """

    iteration: int
    omega: np.ndarray
    d_samples: np.ndarray
    d_target: np.ndarray
    d_fitted: np.ndarray
    orders: tuple
    errors: tuple
    fits: tuple
    beta: float


@dataclass(frozen=True)
class DkResult:
    """Result of :func:`dk_iteration`.

    Attributes
    ----------
    controller : control.StateSpace
        The best controller (lowest mu upper-bound peak), reduced if requested;
        ``u = K y``, named signals.
    best_iteration : int
        Iteration that produced it.
    iterations : tuple of DkIterationRecord
    d_fits : tuple of DScaleIteration
    omega : numpy.ndarray
        Final verification grid (dense, with the refined peak frequency).
    mu_upper, mu_lower : numpy.ndarray
        Mu upper and lower bounds of ``F_l(P, K)`` on ``omega``.
    mu_upper_peak, mu_lower_peak : float
        Their peaks (upper: refined around the peak).
    mu_upper_peak_frequency : float
    closed_loop_max_real_pole : float
        Largest real part of the closed-loop poles (< 0).
    full_order : int
        Controller order before any reduction.
    reduced : bool
        True when ``controller`` is a balanced truncation of the best controller.
    full_order_mu_upper_peak : float
        Final-grid mu upper-bound peak of the unreduced controller.
    stop_reason : str
    blocks : numpy.ndarray
        MATLAB-style block structure used.
    """

    controller: control.StateSpace
    best_iteration: int
    iterations: tuple
    d_fits: tuple
    omega: np.ndarray
    mu_upper: np.ndarray
    mu_lower: np.ndarray
    mu_upper_peak: float
    mu_lower_peak: float
    mu_upper_peak_frequency: float
    closed_loop_max_real_pole: float
    full_order: int
    reduced: bool
    full_order_mu_upper_peak: float
    stop_reason: str
    blocks: np.ndarray

    @property
    def controller_order(self) -> int:
        """States of the returned controller."""
        return int(self.controller.nstates)

    def to_arrays(self) -> dict:
        """Plain numpy arrays (for ``numpy.savez`` / report tables and plots)."""
        it = self.iterations
        out = {
            "omega": self.omega,
            "mu_upper": self.mu_upper,
            "mu_lower": self.mu_lower,
            "iteration": np.array([r.iteration for r in it], dtype=int),
            "gamma": np.array([r.gamma for r in it]),
            "iteration_mu_upper_peak": np.array([r.mu_upper_peak for r in it]),
            "iteration_controller_order": np.array([r.controller_order for r in it], dtype=int),
            "iteration_elapsed_s": np.array([r.elapsed_s for r in it]),
            "iteration_d_orders": np.array([r.d_orders for r in it], dtype=int).reshape(len(it), -1),
            "iteration_d_extrapolation": np.array([r.d_extrapolation for r in it]),
            "controller_A": self.controller.A, "controller_B": self.controller.B,
            "controller_C": self.controller.C, "controller_D": self.controller.D,
            "blocks": self.blocks,
        }
        for d in self.d_fits:
            out[f"d_omega_{d.iteration}"] = d.omega
            out[f"d_samples_{d.iteration}"] = d.d_samples
            out[f"d_target_{d.iteration}"] = d.d_target
            out[f"d_fitted_{d.iteration}"] = d.d_fitted
        return out

    def summary(self) -> str:
        """Human-readable table of the iterations and the final verification."""
        lines = ["D-K iteration (mu upper bound per iteration on the design grid)",
                 f"{'iter':>4} {'gamma':>10} {'mu_upper_peak':>14} {'at rad/s':>10} "
                 f"{'D orders':>12} {'beta':>5} {'K order':>8} {'time s':>8}"]
        for r in self.iterations:
            mark = " *" if r.iteration == self.best_iteration else ""
            lines.append(f"{r.iteration:>4} {r.gamma:>10.5f} {r.mu_upper_peak:>14.5f} "
                         f"{r.mu_upper_peak_frequency:>10.4g} {str(list(r.d_orders)):>12} "
                         f"{r.d_extrapolation:>5.1f} {r.controller_order:>8d} "
                         f"{r.elapsed_s:>8.2f}{mark}")
        lines.append(f"stop: {self.stop_reason}; best iteration {self.best_iteration} (*)")
        red = (f", reduced from {self.full_order} (full-order mu upper peak "
               f"{self.full_order_mu_upper_peak:.5f})" if self.reduced else "")
        lines.append(f"final controller order {self.controller_order}{red}")
        lines.append(f"final verification on {self.omega.size} frequencies: mu upper bound "
                     f"peak {self.mu_upper_peak:.5f} at {self.mu_upper_peak_frequency:.4g} "
                     f"rad/s, mu lower bound peak {self.mu_lower_peak:.5f}; closed-loop "
                     f"max Re(pole) {self.closed_loop_max_real_pole:.3g}")
        return "\n".join(lines)


# ----------------------------------------------------------------------------
# numerics
# ----------------------------------------------------------------------------
def frequency_response(sys, omega) -> np.ndarray:
    """``C (j w I - A)^-1 B + D`` for all ``w``, shape ``(nf, p, m)`` (:func:`auvctl.freqresp.response`:
    the complex Schur form and back substitution, backward stable)."""
    return freqresp.response(sys, omega)


def _mu_api():
    """The mu analysis API (a function so tests can substitute it)."""
    from auvctl.analysis import mu
    return mu


def _block_structure(blocks, nz, nw):
    api = _mu_api()
    try:
        bs = api.BlockStructure.coerce(blocks)
    except (ValueError, TypeError) as exc:
        raise DesignError(f"blocks must be a block structure or MATLAB N x 2 array: {exc}") from exc
    if tuple(bs.m_shape) != (nz, nw):
        raise DesignError(f"blocks must describe an {nz}x{nw} closed loop (nz x nw), "
                          f"got a structure for {bs.m_shape[0]}x{bs.m_shape[1]} "
                          f"({bs.to_matlab().tolist()})")
    for i, b in enumerate(bs.blocks):
        if b.is_real:
            raise DesignError(f"block {i} is real: D-K iteration here uses D scalings only "
                              "(complex blocks); model it as a complex scalar")
        if not b.scalar_scaling:
            raise DesignError(f"block {i} is a repeated scalar of size {b.rows}: its D "
                              "scaling is a matrix, not supported by the scalar D fits")
    return bs


def _scaled_plant(P, bs, fits, nu, ny):
    """``diag(D_l, I_ny) P diag(D_r^-1, I_nu)`` with ``d_N = 1``."""
    left, right = [], []
    for b, fit in zip(bs.blocks[:-1], fits):
        left += [fit.system] * b.cols
        right += [fit.inverse] * b.rows
    last = bs.blocks[-1]
    left.append(control.ss([], [], [], np.eye(last.cols + ny)))
    right.append(control.ss([], [], [], np.eye(last.rows + nu)))
    DL = control.append(*left) if len(left) > 1 else left[0]
    DR = control.append(*right) if len(right) > 1 else right[0]
    S = DL * P * DR
    return control.ss(S.A, S.B, S.C, S.D)


def _closed_loop_response(P, K, nu, ny, omega):
    cl = P.lft(K, nu=nu, ny=ny)
    max_re = float(np.max(np.linalg.eigvals(cl.A).real)) if cl.nstates else -np.inf
    return cl, frequency_response(cl, omega), max_re


def _check_omega(omega, name="omega", min_points=8):
    return freqresp.check_omega(omega, name, min_points=min_points, positive=True, error=DesignError)


def _fit_weights(upper, power):
    """Fit weights ``max(mu / peak, 1e-2)^power`` (mu upper bound on the grid)."""
    peak = float(np.max(upper))
    if power == 0 or peak <= 0:
        return np.ones_like(upper)
    return np.maximum(upper / peak, 1e-2) ** power


# ----------------------------------------------------------------------------
# D-K iteration
# ----------------------------------------------------------------------------
def dk_iteration(P, blocks=None, omega=None, *, nmeas=None, ncon=None, max_iter=10,
                 d_order=4, d_max_order=MAX_ORDER, d_tol=DEFAULT_TOL, tol=2e-3,
                 patience=1, fit_weight_power=2.0, progress=None, step_progress=None, reduce_order=None,
                 final_omega=None, time_limit=None, gamma_margin=GAMMA_MARGIN,
                 d_extrapolation=DEFAULT_EXTRAPOLATION,
                 line_search_below=DEFAULT_LINE_SEARCH_BELOW, on_iterate=None) -> DkResult:
    """D-K iteration (mu synthesis) for ``P`` with the given block structure.

    Parameters
    ----------
    P : GeneralizedPlant or control.StateSpace
        The plant; a bare StateSpace needs ``nmeas``, ``ncon`` and ``blocks``.
    blocks : BlockStructure or MATLAB N x 2 array, optional
        Block structure of ``F_l(P, K)`` (default ``P.blocks``); the last block
        (performance) keeps ``d = 1``. Complex full blocks and complex scalars.
    omega : array_like
        Design frequency grid (rad/s), >= 8 points, increasing.
    nmeas, ncon : int, optional
        Measurements and controls (default from ``P``).
    max_iter : int
        Maximum number of iterations (>= 1), default 10; iteration 0 is the K
        step with ``D = I``, later ones evaluate one candidate K step, or
        ``len(d_extrapolation)`` when the line search runs.
    d_order : int or 'auto'
        Order of every D fit (0..4, default 4), or the lowest order with fit
        error <= ``d_tol`` ('auto': about 2.7x slower on the distillation column).
    d_max_order, d_tol : int, float
        Highest order tried and tolerance for ``'auto'``.
    tol : float
        Relative decrease of the mu upper-bound peak that counts as progress
        (default 2e-3).
    patience : int
        Stop after this many consecutive iterations without progress (default 1).
    fit_weight_power : float
        D fits weight frequency ``w`` by ``(mu_upper(w) / peak)^power``
        (floor 1e-2 before the power); 0 for uniform weights.
    progress : callable, optional
        Called with each :class:`DkIterationRecord` as soon as it is known.
    step_progress : callable, optional
        Called with a :class:`DkStep` after each step within an iteration (D fits,
        K step, D step), for progress reports during a long iteration.
    reduce_order : int, optional
        Reduce the best controller to this order by balanced truncation and
        verify the reduced loop.
    final_omega : array_like, optional
        Verification grid (default: 4x denser than ``omega`` over the same range,
        at least 200 points).
    time_limit : float, optional
        Seconds after which no new iteration starts.
    gamma_margin : float, optional
        K steps build the central controller at ``(1 + gamma_margin)`` times the
        optimal gamma (see :mod:`auvctl.design.hinf`).
    d_extrapolation : sequence of float, optional
        Extrapolation exponents tried per iteration (line search, see the
        module docstring); ``(0.0,)`` for plain D-K iteration. The first one is
        always evaluated.
    line_search_below : float, optional
        The other candidates are evaluated only when the first lowers the mu
        peak by less than this fraction of it (default 5e-3; ``0``: only when it
        does not lower it, ``inf``: always).
    on_iterate : callable, optional
        Called with ``(record, K)`` for every iteration's controller (before any
        reduction), e.g. to select among the iterates by another criterion
        (:mod:`auvctl.design.mixed_mu` selects by the mixed-mu upper bound).

    Returns
    -------
    DkResult

    Raises
    ------
    DesignError
        Invalid dimensions or parameters (checked before any synthesis).
    SynthesisError
        First K step infeasible, final closed loop unstable, or the mu
        computation not finite.
    """
    t0 = time.perf_counter()
    Pss, nmeas, ncon, blocks, names = _plant_and_signals(P, nmeas, ncon, blocks)
    nw, nz = Pss.ninputs - ncon, Pss.noutputs - nmeas
    if nw < 1 or nz < 1:
        raise DesignError(f"P ({Pss.noutputs}x{Pss.ninputs}) leaves no exogenous signals "
                          f"with nmeas={nmeas}, ncon={ncon}")
    bs = _block_structure(blocks, nz, nw)
    if omega is None:
        raise DesignError("omega (design frequency grid, rad/s) is required")
    w = _check_omega(omega)
    d_extrapolation = _check_parameters(max_iter, d_order, tol, patience, reduce_order, time_limit, progress,
                                        step_progress, d_extrapolation, line_search_below)
    if on_iterate is not None and not callable(on_iterate):
        raise DesignError("on_iterate must be callable")
    wf = (np.geomspace(w[0], w[-1], max(4 * w.size, 200)) if final_omega is None
          else _check_omega(final_omega, "final_omega"))
    api = _mu_api()
    n_fit = bs.n_blocks - 1

    records, dfits = [], []
    best = None  # (peak, iteration, K)
    stale = 0
    stop = f"reached max_iter={max_iter}"
    def on_step(it, step, value, candidate=0, beta=0.0):
        if step_progress is not None:
            step_progress(DkStep(it, step, float(value), time.perf_counter() - t0, candidate, float(beta)))

    # iteration 0: D = I
    cur = _k_and_d_step(Pss, Pss, bs, w, nmeas, ncon, gamma_margin, None, api, on_step=lambda *a: on_step(0, *a))
    cur_fits, d_prev = None, None
    for it in range(max_iter):
        if it > 0:
            new, errors = _d_step(it, cur, d_prev, cur_fits, Pss, bs, w, nmeas, ncon, api, on_step,
                                  d_extrapolation=d_extrapolation, line_search_below=line_search_below,
                                  fit_weight_power=fit_weight_power, d_order=d_order, d_tol=d_tol,
                                  d_max_order=d_max_order, gamma_margin=gamma_margin)
            if new is None:
                stop = f"K step failed at iteration {it}: " + "; ".join(errors)
                break
            d_cur = cur["d"]
            dfits.append(DScaleIteration(
                it, w.copy(), d_cur.copy(), new["target"].copy(),
                np.column_stack([f.fitted_magnitude for f in new["fits"]]),
                tuple(f.order for f in new["fits"]), tuple(f.error for f in new["fits"]),
                new["fits"], float(new["beta"])))
            d_prev, cur, cur_fits = d_cur, new, new["fits"]
        rec = DkIterationRecord(
            it, cur["gamma"], cur["peak"], float(w[cur["k"]]),
            tuple(f.order for f in cur_fits) if cur_fits else (0,) * n_fit,
            int(cur["K"].nstates), time.perf_counter() - t0,
            float(cur.get("beta", 0.0)), int(cur.get("k_steps", 1)))
        records.append(rec)
        if progress is not None:
            progress(rec)
        if on_iterate is not None:
            on_iterate(rec, cur["K"])
        improved = best is None or rec.mu_upper_peak < best[0] * (1.0 - tol)
        if best is None or rec.mu_upper_peak < best[0]:
            best = (rec.mu_upper_peak, it, cur["K"])
        stale = 0 if improved else stale + 1
        if stale >= patience:
            stop = (f"mu upper-bound peak did not decrease by more than tol={tol:g} "
                    f"for {patience} iteration(s)")
            break
        if n_fit == 0:
            stop = "single block: the K step alone is optimal (no D scaling)"
            break
        if time_limit is not None and time.perf_counter() - t0 > time_limit:
            stop = f"time limit {time_limit:g} s reached"
            break
        if not (np.all(np.isfinite(cur["d"])) and np.all(cur["d"] > 0)):
            raise SynthesisError(f"D scalings of iteration {it} are not finite and positive")

    _, best_it, K_full = best
    K_final, check, full_check, reduced = _verified_controller(Pss, K_full, ncon, nmeas, bs, wf, api, reduce_order)
    if names is not None:
        K_final = control.ss(K_final.A, K_final.B, K_final.C, K_final.D,
                             inputs=names[0], outputs=names[1], name="K_mu")
    return DkResult(
        controller=K_final, best_iteration=best_it, iterations=tuple(records),
        d_fits=tuple(dfits), omega=check["omega"], mu_upper=check["upper"],
        mu_lower=check["lower"], mu_upper_peak=check["upper_peak"],
        mu_lower_peak=check["lower_peak"], mu_upper_peak_frequency=check["peak_freq"],
        closed_loop_max_real_pole=check["max_re"], full_order=int(K_full.nstates),
        reduced=reduced, full_order_mu_upper_peak=full_check["upper_peak"],
        stop_reason=stop, blocks=bs.to_matlab())


# ----------------------------------------------------------------------------
# the steps of dk_iteration
# ----------------------------------------------------------------------------
def _plant_and_signals(P, nmeas, ncon, blocks):
    """(StateSpace P, nmeas, ncon, blocks, controller signal names or None) of a GeneralizedPlant or a StateSpace."""
    if isinstance(P, GeneralizedPlant):
        nmeas = P.ny if nmeas is None else nmeas
        ncon = P.nu if ncon is None else ncon
        blocks = P.blocks if blocks is None else blocks
        names = (list(P.controller_inputs), list(P.controller_outputs))
        Pss = P.system
    elif isinstance(P, control.StateSpace):
        Pss = P
        if nmeas is None or ncon is None or blocks is None:
            raise DesignError("a bare StateSpace P needs nmeas, ncon and blocks")
        names = None
    else:
        raise DesignError(f"P must be a GeneralizedPlant or control.StateSpace, got "
                          f"{type(P).__name__}")
    for v, nm in ((nmeas, "nmeas"), (ncon, "ncon")):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise DesignError(f"{nm} must be an integer >= 1, got {v!r}")
    return Pss, nmeas, ncon, blocks, names


def _check_parameters(max_iter, d_order, tol, patience, reduce_order, time_limit, progress, step_progress,
                      d_extrapolation, line_search_below) -> tuple[float, ...]:
    """Check dk_iteration's scalar parameters (before any synthesis); the extrapolation exponents as a tuple."""
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) \
            or not 1 <= max_iter <= 100:
        raise DesignError(f"max_iter must be an integer in 1..100, got {max_iter!r}")
    if not (d_order == "auto" or (isinstance(d_order, (int, np.integer))
                                  and not isinstance(d_order, bool)
                                  and 0 <= d_order <= MAX_ORDER)):
        raise DesignError(f"d_order must be an integer in 0..{MAX_ORDER} or 'auto', "
                          f"got {d_order!r}")
    if not (np.isfinite(tol) and tol >= 0):
        raise DesignError(f"tol must be >= 0, got {tol}")
    if isinstance(patience, bool) or not isinstance(patience, (int, np.integer)) or patience < 1:
        raise DesignError(f"patience must be an integer >= 1, got {patience!r}")
    if reduce_order is not None and (isinstance(reduce_order, bool)
                                     or not isinstance(reduce_order, (int, np.integer))
                                     or reduce_order < 1):
        raise DesignError(f"reduce_order must be an integer >= 1, got {reduce_order!r}")
    if time_limit is not None and not (np.isfinite(time_limit) and time_limit > 0):
        raise DesignError(f"time_limit must be > 0 seconds, got {time_limit}")
    if progress is not None and not callable(progress):
        raise DesignError("progress must be callable")
    if step_progress is not None and not callable(step_progress):
        raise DesignError("step_progress must be callable")
    try:
        d_extrapolation = tuple(float(b) for b in d_extrapolation)
    except (TypeError, ValueError) as exc:
        raise DesignError(f"d_extrapolation must be a sequence of numbers, got "
                          f"{d_extrapolation!r}") from exc
    if not d_extrapolation or not all(np.isfinite(b) and 0 <= b <= 10 for b in d_extrapolation):
        raise DesignError(f"d_extrapolation must be a non-empty sequence of numbers in "
                          f"[0, 10], got {d_extrapolation!r}")
    if isinstance(line_search_below, bool) or not isinstance(line_search_below, (int, float)) \
            or not line_search_below >= 0:
        raise DesignError(f"line_search_below must be a number >= 0, got {line_search_below!r}")
    return d_extrapolation


def _d_step(it, cur, d_prev, cur_fits, Pss, bs, w, nmeas, ncon, api, on_step, *, d_extrapolation,
            line_search_below, fit_weight_power, d_order, d_tol, d_max_order, gamma_margin):
    """One D step and its K step(s): fit the D scales of ``cur`` (extrapolated along the line search of the
    module docstring), synthesise K on the scaled plant; (the best candidate, []) or (None, the errors)."""
    d_cur = cur["d"]
    betas = tuple(d_extrapolation) if d_prev is not None else (0.0,)
    weights = _fit_weights(cur["upper"], fit_weight_power)
    cands, errors, evaluated = [], [], 0
    for beta in betas:
        if cands and (cur["peak"] - cands[0]["peak"]) >= line_search_below * cur["peak"]:
            break  # the first candidate made enough progress: no line search
        evaluated += 1
        target = d_cur * (d_cur / d_prev) ** beta if beta else d_cur
        fits = _fit_all(w, target, d_order, weights, d_tol, d_max_order, cur_fits)
        on_step(it, "fit", max((f.error for f in fits), default=0.0), evaluated - 1, beta)
        Pd = _scaled_plant(Pss, bs, fits, ncon, nmeas)
        try:
            res = _k_and_d_step(Pss, Pd, bs, w, nmeas, ncon, gamma_margin, 1.05 * cur["peak"], api, fits,
                                on_step=lambda step, value, it=it, k=evaluated - 1, b=beta: on_step(it, step, value,
                                                                                                    k, b))
        except (SynthesisError, DesignError) as exc:
            errors.append(f"extrapolation {beta:g}: {exc}")
            continue
        res.update(fits=fits, beta=beta, target=target)
        cands.append(res)
    if not cands:
        return None, errors
    new = min(cands, key=lambda c: c["peak"])
    new["k_steps"] = evaluated
    return new, []


def _verified_controller(Pss, K_full, ncon, nmeas, bs, wf, api, reduce_order):
    """(returned controller, its check, the full-order check, reduced?): the best controller verified on the
    final grid, and reduced by balanced truncation to ``reduce_order`` (then verified again) when asked."""
    full_check = _verify(Pss, K_full, ncon, nmeas, bs, wf, api)
    if reduce_order is None or reduce_order >= K_full.nstates:
        return K_full, full_check, full_check, False
    try:
        K_red = control.balred(K_full, reduce_order)
    except (ValueError, AuvctlError, ArithmeticError) as exc:
        raise SynthesisError(f"balanced truncation to order {reduce_order} failed: "
                             f"{exc}") from exc
    K_red = control.ss(K_red.A, K_red.B, K_red.C, K_red.D)
    try:
        check = _verify(Pss, K_red, ncon, nmeas, bs, wf, api)
    except SynthesisError as exc:
        raise SynthesisError(f"controller reduced to order {reduce_order} fails "
                             f"verification ({exc}); use a higher reduce_order") from exc
    return K_red, check, full_check, True


def _fit_all(w, target, order, weights, tol, max_order, warm):
    """Fit every block's D target; blocks with identical targets share one fit
    (e.g. the symmetric independent input uncertainties of the distillation
    example)."""
    fits = []
    for i in range(target.shape[1]):
        same = [j for j in range(i) if np.allclose(target[:, j], target[:, i],
                                                   rtol=1e-9, atol=0.0)]
        if same:
            fits.append(fits[same[0]])
            continue
        fits.append(fit_magnitude(w, target[:, i], order, weights=weights, tol=tol,
                                  max_order=max_order,
                                  warm_start=None if warm is None else warm[i]))
    return tuple(fits)


def _k_and_d_step(P, Pd, bs, w, nmeas, ncon, gamma_margin, hint, api, fits=None, on_step=None):
    """K step on the scaled plant Pd, D step (mu upper bound) on F_l(P, K); the mu
    bound starts from the fitted D the K step used, where that beats its own start.
    ``on_step(step, value)`` is told when each step is done."""
    say = on_step or (lambda step, value: None)
    hres = hinf_synthesis(Pd, nmeas, ncon, gamma_margin=gamma_margin, gamma_hint=hint)
    K = hres.controller
    say("K", hres.gamma)
    _, Nw, max_re = _closed_loop_response(P, K, ncon, nmeas, w)
    if not max_re < 0:
        raise SynthesisError(f"closed loop is unstable (max Re(pole) = {max_re:.3g})")
    d_init = None
    if fits is not None:
        d_init = np.column_stack([f.fitted_magnitude for f in fits] + [np.ones(w.size)])
    mub = api.mu_upper_bound(Nw, bs, d_init=d_init)
    upper = np.asarray(mub.upper, dtype=float)
    if not np.all(np.isfinite(upper)):
        raise SynthesisError("mu upper bound is not finite on the grid")
    k = int(np.argmax(upper))
    say("D", upper[k])
    return {"K": K, "gamma": hres.gamma, "upper": upper, "peak": float(upper[k]), "k": k,
            "d": np.asarray(mub.d_scalars, dtype=float)[:, :bs.n_blocks - 1]}


def _verify(P, K, ncon, nmeas, bs, wf, api):
    """Stability and mu upper/lower bounds of F_l(P, K) on the dense grid."""
    cl = P.lft(K, nu=ncon, ny=nmeas)
    max_re = float(np.max(np.linalg.eigvals(cl.A).real)) if cl.nstates else -np.inf
    if not max_re < 0:
        raise SynthesisError(f"final closed loop is unstable: max Re(pole) = {max_re:.3g}")
    cl = control.ss(cl.A, cl.B, cl.C, cl.D)
    resp = api.mu_frequency_response(cl, wf, bs, refine=True)
    om = np.asarray(resp.omega, dtype=float)
    up = np.asarray(resp.upper, dtype=float)
    lo = np.asarray(resp.lower, dtype=float)
    if not (np.all(np.isfinite(up)) and np.all(np.isfinite(lo))):
        raise SynthesisError("final mu bounds are not finite")
    if np.any(lo > up * (1 + 1e-9)):
        raise SynthesisError("final mu lower bound exceeds the upper bound (unreliable bounds)")
    return {"omega": om, "upper": up, "lower": lo, "upper_peak": float(resp.peak_upper),
            "lower_peak": float(resp.peak_lower), "peak_freq": float(resp.peak_upper_omega),
            "max_re": max_re}
