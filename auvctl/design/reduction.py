"""Controller order reduction with a mu guarantee: the smallest balanced reduction that keeps mu.

Method: balanced reduction of the controller by SLICOT through python-control
(:func:`control.balred`): ``'matchdc'`` is the singular perturbation
approximation of a balanced realisation (SLICOT AB09ND; Liu & Anderson, Int. J.
Control 50(4) 1989), which keeps the DC gain exactly and so the loop's
behaviour at low frequency, where the plant's yaw integrator makes the loop
gain large; ``'truncate'`` is balanced truncation (AB09AD / AB09MD; Moore,
IEEE TAC 26(1) 1981), exact at infinite frequency. Modes of the controller
slower than ``keep_below`` [rad/s] (and any unstable mode) form the "unstable"
part of AB09ND/AB09MD (``alpha = -keep_below``) and are kept unreduced, so a
near-integrator of the controller is never truncated. See Zhou, Doyle & Glover,
*Robust and Optimal Control* (1996), chapter 7, and Skogestad & Postlethwaite,
2nd ed., chapter 11 (controller reduction, its closed-loop check).

Search: orders 1, 2, ... below the full order; for each, the reduced loop on
the true plant must be stable and its mu upper bound on the grid within
``(1 + tolerance)`` of the full controller's; the first that passes is
re-verified on the same grid with peak refinement, upper *and* lower bound
(:func:`auvctl.analysis.mu.mu_frequency_response`); if the refined upper
bound breaks the tolerance the search goes on. The full controller is kept
when no order below it (or below ``max_order + 1``) passes.
"""

from __future__ import annotations

import warnings

from dataclasses import dataclass

import control
import numpy as np

from auvctl.analysis.mu import mu_frequency_response
from auvctl.errors import DesignError, SynthesisError

__all__ = ["METHODS", "ReductionCandidate", "ReductionResult", "reduce_controller", "loop_check"]

METHODS = ("matchdc", "truncate")


@dataclass(frozen=True)
class ReductionCandidate:
    """One order tried: requested and obtained order, stability, mu upper bound on the grid."""

    requested_order: int
    order: int
    stable: bool
    max_real_pole: float
    mu_upper_peak_grid: float
    passed: bool


@dataclass(frozen=True, eq=False)
class ReductionResult:
    """Outcome of :func:`reduce_controller`.

    Attributes
    ----------
    controller : control.StateSpace
        The reduced controller (the full one when ``reduced`` is False).
    order, full_order : int
    reduced : bool
    reason : str
        Why this order (or why no reduction).
    method : str
    tolerance : float
        Allowed relative increase of the mu upper-bound peak.
    full_mu_upper_peak, full_mu_lower_peak : float
        Refined mu bounds of the full controller's loop.
    mu_upper_peak, mu_lower_peak, mu_upper_peak_frequency : float
        Refined mu bounds of the returned controller's loop.
    omega, mu_upper, mu_lower : ndarray
        Refined mu bounds over frequency of the returned controller's loop.
    closed_loop_max_real_pole : float
        Of the returned controller's generalized loop.
    hankel_singular_values : ndarray
        Of the controller's stable part (empty when it has none).
    candidates : tuple of ReductionCandidate
    """

    controller: control.StateSpace
    order: int
    full_order: int
    reduced: bool
    reason: str
    method: str
    tolerance: float
    full_mu_upper_peak: float
    full_mu_lower_peak: float
    mu_upper_peak: float
    mu_lower_peak: float
    mu_upper_peak_frequency: float
    omega: np.ndarray
    mu_upper: np.ndarray
    mu_lower: np.ndarray
    closed_loop_max_real_pole: float
    hankel_singular_values: np.ndarray
    candidates: tuple

    def summary(self) -> dict:
        return {"method": self.method, "mu_tolerance": self.tolerance, "full_order": self.full_order,
                "order": self.order, "reduced": self.reduced, "reason": self.reason,
                "full_mu_upper_bound_peak": self.full_mu_upper_peak,
                "full_mu_lower_bound_peak": self.full_mu_lower_peak,
                "mu_upper_bound_peak": self.mu_upper_peak, "mu_lower_bound_peak": self.mu_lower_peak,
                "mu_upper_bound_ratio": self.mu_upper_peak / self.full_mu_upper_peak,
                "peak_frequency_rad_s": self.mu_upper_peak_frequency,
                "closed_loop_max_real_pole": self.closed_loop_max_real_pole,
                "candidates": [{"requested_order": c.requested_order, "order": c.order, "stable": c.stable,
                                "max_real_pole": c.max_real_pole,
                                "mu_upper_bound_peak_grid": c.mu_upper_peak_grid, "passed": c.passed}
                               for c in self.candidates]}


def loop_check(P, K, G=None):
    """Max real pole of the generalized loop ``F_l(P, K)`` and, with ``G``, of feedback(G K, I).

    Returns (closed loop as a plain StateSpace, the larger of the two maxima).
    """
    N = P.closed_loop(K)
    max_re = float(np.max(np.linalg.eigvals(N.A).real)) if N.nstates else -np.inf
    if G is not None:
        cl = control.feedback(G * K, np.eye(G.noutputs))
        if cl.nstates:
            max_re = max(max_re, float(np.max(np.linalg.eigvals(cl.A).real)))
    return control.ss(N.A, N.B, N.C, N.D), max_re


def _hsv(K, alpha):
    A = np.asarray(K.A)
    if not A.size:
        return np.zeros(0)
    stable = np.linalg.eigvals(A).real < alpha
    if not np.all(stable):
        return np.zeros(0)  # the decomposition is SLICOT's business; reported only for stable K
    # SLICOT AB09AD (square-root balancing from the Cholesky factors of the Gramians): every HSV, in decreasing
    # order, >= 0. control.hsvd takes square roots of the eigenvalues of Wc Wo, which round-off can make
    # slightly negative for a non-minimal K: NaN HSVs (measured on a 6-state K with 3 uncontrollable modes).
    from slycot import ab09ad
    from slycot.exceptions import SlycotResultWarning
    Bk, Ck = np.asarray(K.B, float), np.asarray(K.C, float)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SlycotResultWarning)  # "order set to the minimal realization's": expected
        *_, hsv = ab09ad("C", "B", "N", A.shape[0], Bk.shape[1], Ck.shape[0], A.copy(), Bk.copy(), Ck.copy(),
                         nr=A.shape[0])
    return np.asarray(hsv, float)


def reduce_controller(P, K, blocks, omega, *, G=None, tolerance=0.02, method="truncate", max_order=None,
                      keep_below=0.0) -> ReductionResult:
    """Smallest-order balanced reduction of ``K`` whose loop keeps the mu upper bound within ``tolerance``.

    Parameters
    ----------
    P : GeneralizedPlant
        The true plant's interconnection (``P.closed_loop(K)`` is seen by Delta).
    K : control.StateSpace
        Full-order controller.
    blocks : BlockStructure or MATLAB N x 2 array
    omega : array_like
        Frequency grid [rad/s] of the check (the dense verification grid).
    G : control.StateSpace, optional
        The plant; the loop feedback(G K, I) must be stable too.
    tolerance : float
        Allowed relative increase of the mu upper-bound peak (0.02: 2 %), >= 0.
    method : 'matchdc' or 'truncate'
    max_order : int, optional
        Highest reduced order tried (default: full order - 1).
    keep_below : float
        [rad/s] controller modes with real part above ``-keep_below`` are kept unreduced.

    Raises
    ------
    DesignError
        Bad parameters.
    SynthesisError
        The full controller's loop is unstable or its mu bounds are not finite.
    """
    if method not in METHODS:
        raise DesignError(f"reduction method must be one of {', '.join(METHODS)}, got {method!r}")
    if not (np.isfinite(tolerance) and tolerance >= 0):
        raise DesignError(f"reduction tolerance must be >= 0, got {tolerance!r}")
    if not (np.isfinite(keep_below) and keep_below >= 0):
        raise DesignError(f"keep_below must be >= 0 rad/s, got {keep_below!r}")
    K = control.ss(K.A, K.B, K.C, K.D)
    n = K.nstates
    top = n - 1 if max_order is None else min(int(max_order), n - 1)
    w = np.asarray(omega, float)
    N, max_re = loop_check(P, K, G)
    if not max_re < 0:
        raise SynthesisError(f"the full controller's loop is unstable (max Re(pole) = {max_re:.3g})")
    full = mu_frequency_response(N, w, blocks, refine=True)
    full_grid = float(np.max(full.upper[full.on_grid]))
    if not (np.isfinite(full.peak_upper) and np.isfinite(full.peak_lower)):
        raise SynthesisError("mu bounds of the full controller's loop are not finite")
    target = (1.0 + tolerance) * full.peak_upper
    alpha = -float(keep_below)
    cands, seen = [], set()
    chosen = None
    for r in range(1, top + 1):
        try:
            Kr = control.balred(K, r, method=method, alpha=alpha)
        except (ValueError, ArithmeticError, np.linalg.LinAlgError):  # SLICOT errors are ValueError
            cands.append(ReductionCandidate(r, -1, False, float("nan"), float("nan"), False))
            continue
        Kr = control.ss(Kr.A, Kr.B, Kr.C, Kr.D)
        if Kr.nstates in seen or Kr.nstates >= n:
            continue
        seen.add(Kr.nstates)
        Nr, mr = loop_check(P, Kr, G)
        if not mr < 0:
            cands.append(ReductionCandidate(r, Kr.nstates, False, mr, float("inf"), False))
            continue
        quick = mu_frequency_response(Nr, w, blocks, refine=False, compute_lower=False)
        peak = float(quick.peak_upper)
        # compare like with like: grid peak against the full loop's grid peak
        ok = peak <= (1.0 + tolerance) * full_grid
        if ok:
            fine = mu_frequency_response(Nr, w, blocks, refine=True)
            ok = bool(fine.peak_upper <= target and np.isfinite(fine.peak_lower))
        cands.append(ReductionCandidate(r, Kr.nstates, True, mr, peak, ok))
        if ok:
            chosen = (Kr, fine, mr)
            break
    if chosen is None:
        reason = (f"no order <= {top} keeps the mu upper-bound peak within {tolerance:.3g} of the full "
                  f"controller's {full.peak_upper:.6g} with a stable loop: full order kept")
        Kf, resp, mr, reduced = K, full, max_re, False
    else:
        Kf, resp, mr = chosen
        reduced = True
        reason = (f"smallest order whose loop is stable and keeps the mu upper-bound peak within "
                  f"{tolerance:.3g} of the full controller's ({resp.peak_upper:.6g} vs {full.peak_upper:.6g})")
    return ReductionResult(
        controller=Kf, order=int(Kf.nstates), full_order=n, reduced=reduced, reason=reason, method=method,
        tolerance=float(tolerance), full_mu_upper_peak=float(full.peak_upper),
        full_mu_lower_peak=float(full.peak_lower), mu_upper_peak=float(resp.peak_upper),
        mu_lower_peak=float(resp.peak_lower), mu_upper_peak_frequency=float(resp.peak_upper_omega),
        omega=np.asarray(resp.omega), mu_upper=np.asarray(resp.upper), mu_lower=np.asarray(resp.lower),
        closed_loop_max_real_pole=float(mr), hankel_singular_values=_hsv(K, alpha), candidates=tuple(cands))
