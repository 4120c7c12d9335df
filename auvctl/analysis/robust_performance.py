"""Robust performance over real parameter ranges: mixed mu with a performance block (issue 15, 3c).

The loop is :func:`auvctl.analysis.robust_margin.closed_loop` of a
:class:`auvctl.analysis.parametric.ParametricLFT` with ``u = K (r - y)``, channel ``S_o``
(``v`` an output disturbance, ``e = y + v``), and the study's performance weight on it::

    M = [[k M11, k M12], [W_perf M21, W_perf M22]],   [w_par; v] -> [z_par; W_perf e]

with ``k`` the ``scale`` of the ranges. The structure is the parametric blocks
``delta_i I_{r_i}`` (real) and one full complex performance block ``Delta_P`` (``ny x ny``).
Main loop theorem (Zhou, Doyle & Glover 1996, theorem 11.9; Skogestad & Postlethwaite
2005, section 8.10): ``sup_w mu(M(jw)) < 1`` if and only if the loop is stable and
``||W_perf S_o||_inf < 1`` for every parameter set in ``k`` x the ranges. The bound is a
number per frequency:

- ``mu_upper`` (D,G scalings, :func:`auvctl.analysis.mu_upper.mu_upper_bound`): at ``w``,
  ``beta = mu_upper`` guarantees ``sigma_max(W_perf S_o(jw)) < beta`` for every parameter
  set with ``max |delta_i| < k / beta`` (the skewed form of the theorem);
- ``mu_lower`` (:func:`auvctl.analysis.mu_lower.mu_lower_bound`, a verified perturbation).

Scaling used by the brute-force check of the tests: a parameter set ``delta`` (normalised,
``k = 1``) and the gain ``g = sigma_max(F_u(M(jw), delta))`` give a structured
perturbation ``blkdiag(delta I, Delta_P)`` with ``||Delta_P|| = 1 / g`` (rank one, along
the singular vectors) that makes ``I - M Delta`` singular, of norm ``max(max|delta|, 1/g)``.
So ``mu(M(jw)) >= min(1 / max|delta|, g)`` for every such set: the worst-case weighted gain
over a parameter grid inside the ranges, capped at ``1 / max|delta|``, is a lower bound of
the RP mu, and the mixed upper bound must lie above it.

``w = 0`` and ``w = inf`` are evaluated on their real matrices (real mu is discontinuous
there), as the robust stability margin does.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from auvctl.analysis.blocks import Block, BlockStructure, MuError
from auvctl.analysis.mu_lower import mu_lower_bound
from auvctl.analysis.mu_upper import mu_upper_bound
from auvctl.analysis.robust_margin import closed_loop, closed_loop_matrix
from auvctl.errors import DesignError

__all__ = ["RobustPerformance", "robust_performance", "rp_loop", "rp_structure", "RULE"]

#: what an RP mu upper bound guarantees (stored beside the numbers)
RULE = ("mu upper bound beta at w: sigma_max(W_perf S_o(jw)) < beta for every parameter set with max |delta| < "
        "scale / beta; peak < 1: robust performance (and stability) over scale x the ranges")


@dataclass(frozen=True)
class RobustPerformance:
    """Mixed-mu bounds of the robust-performance problem over frequency.

    Fields
    ------
    scale : float  ``k``: the parametric blocks cover ``k`` x the ranges
    omega : (nf,) ndarray  [rad/s] the grid with the refined peak (w = 0 and inf separate)
    mu_upper, mu_lower : (nf,) ndarray  upper bound (D,G scalings) and verified lower bound
    upper_peak, lower_peak : float  over the grid, w = 0 and w = inf
    upper_peak_omega, lower_peak_omega : float  [rad/s] (0.0 or inf for the real matrices)
    at_zero, at_infinity : tuple (upper, lower)
    nominal_peak : float  ``max_w sigma_max(W_perf S_o(jw))`` at the nominal parameters, on the grid
    """

    scale: float
    omega: np.ndarray
    mu_upper: np.ndarray
    mu_lower: np.ndarray
    upper_peak: float
    lower_peak: float
    upper_peak_omega: float
    lower_peak_omega: float
    at_zero: tuple
    at_infinity: tuple
    nominal_peak: float


def rp_structure(lft) -> BlockStructure:
    """The parametric blocks (real) and a full complex ``ny x ny`` performance block."""
    ny = len(lft.outputs)
    return BlockStructure(lft.blocks.blocks + (Block.full(ny, ny),))


def rp_loop(lft, K, W_perf, scale: float = 1.0) -> control.StateSpace:
    """``[w_par; v] -> [k z_par; W_perf e]`` (see the module docstring)."""
    if not (isinstance(scale, (int, float)) and np.isfinite(scale) and scale > 0):
        raise DesignError(f"scale must be a number > 0, got {scale!r}")
    ny, nw = len(lft.outputs), lft.n_w
    W = control.ss(W_perf)
    if W.ninputs != ny or W.noutputs != ny:
        raise DesignError(f"W_perf must be {ny}x{ny}, got {W.noutputs}x{W.ninputs}")
    cl = closed_loop(lft, K, "S_o")
    left = control.append(control.ss([], [], [], scale * np.eye(nw)), W)
    out = left * cl
    return control.ss(out.A, out.B, out.C, out.D)


def robust_performance(lft, K, W_perf, omega=None, *, scale: float = 1.0, zoom: int = 2, tol: float = 1e-4,
                       seed: int = 0) -> RobustPerformance:
    """Mixed-mu upper and lower bounds of the RP problem (module docstring) over frequency.

    Parameters
    ----------
    lft : ParametricLFT
    K : control.StateSpace  continuous controller ``u = K (r - y)``
    W_perf : control.StateSpace  ``ny x ny`` performance weight (``1 / bound on S_o``)
    omega : array_like, optional  [rad/s] (> 0); default 31 points over 1e-3..1e2; the peak of the
        upper bound is zoomed ``zoom`` times (5 points between its neighbours)
    scale : float  the ranges scaled by ``k``
    tol : float  tolerance of the upper bound (certified either way)

    Raises
    ------
    DesignError
        Bad controller or scale, or the nominal loop unstable (RP is then not defined).
    """
    M = rp_loop(lft, K, W_perf, scale)
    poles = np.linalg.eigvals(np.asarray(M.A, float))
    if poles.size and poles.real.max() >= 0:
        raise DesignError(f"the nominal closed loop is unstable (pole {poles[np.argmax(poles.real)]:.4g}): "
                          "robust performance is not defined")
    bs = rp_structure(lft)
    w = np.logspace(-3, 2, 31) if omega is None else np.asarray(omega, float)
    if w.size == 0 or not np.all(np.isfinite(w) & (w > 0)):
        raise MuError(f"omega must hold finite frequencies > 0 rad/s, got {w[:5]}")

    def lower(Mw, ub):
        # the power iteration of a candidate can overflow on badly scaled data (the weight's low-frequency
        # gain); such a candidate fails the singularity certificate and is dropped, so the warning says nothing
        with np.errstate(over="ignore", invalid="ignore"):
            return mu_lower_bound(Mw, bs, upper=ub, seed=seed)

    def bounds(wv):
        Mw = closed_loop_matrix(M, wv)
        ub = mu_upper_bound(Mw, bs, tol=tol)
        return ub.upper, lower(Mw, ub).lower

    w = np.unique(w)
    up, low = bounds(w)
    for _ in range(zoom):
        k = int(np.argmax(up))
        wn = np.geomspace(w[max(k - 1, 0)], w[min(k + 1, w.size - 1)], 7)[1:-1]
        wn = wn[~np.isin(wn, w)]
        if wn.size == 0:
            break
        un, ln = bounds(wn)
        w, up, low = np.concatenate([w, wn]), np.concatenate([up, un]), np.concatenate([low, ln])
        o = np.argsort(w)
        w, up, low = w[o], up[o], low[o]
    ends = closed_loop_matrix(M, [0.0, np.inf]).real.astype(complex)
    ub_e = mu_upper_bound(ends, bs, tol=tol)
    lb_e = lower(ends, ub_e)
    ups, lows = np.concatenate([up, ub_e.upper]), np.concatenate([low, lb_e.lower])
    ws = np.concatenate([w, [0.0, np.inf]])
    if not (np.all(np.isfinite(ups)) and np.all(np.isfinite(lows))):
        raise MuError("the robust-performance mu bounds are not finite")
    ku, kl = int(np.argmax(ups)), int(np.argmax(lows))
    nw = lft.n_w
    nom = float(np.linalg.norm(closed_loop_matrix(M, w)[:, nw:, nw:], ord=2, axis=(1, 2)).max())
    return RobustPerformance(scale=float(scale), omega=w, mu_upper=up, mu_lower=low, upper_peak=float(ups[ku]),
                             lower_peak=float(lows[kl]), upper_peak_omega=float(ws[ku]),
                             lower_peak_omega=float(ws[kl]), at_zero=(float(ub_e.upper[0]), float(lb_e.lower[0])),
                             at_infinity=(float(ub_e.upper[1]), float(lb_e.lower[1])), nominal_peak=nom)
