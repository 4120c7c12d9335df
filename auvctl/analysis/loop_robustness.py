"""The robustness numbers of one loop: plant G, controller K, the study's weights.

One function, :func:`loop_robustness`, for every place that judges a loop the same way:
the ``analyze`` stage (each controller on the plant it was designed on) and the gain
schedule's grid (the controller designed at one operating point on the plant of another,
:mod:`auvctl.stages.schedule`), so the grid's diagonal is the analysis by construction.
For u = K(s) e, e = r - y, y = G(s) u:

- closed-loop poles (:func:`auvctl.analysis.loops.closed_loop_poles`), stability;
- singular values of S_o, T_o and K S_o over ``omega`` (:func:`~auvctl.analysis.loops.loop_responses`);
- nominal performance sup sigma_max(W_perf S_o) and robust stability sup sigma_max(W_unc K S_o),
  with W = 1 / |bound| sampled on ``omega``; the latter is mu exactly (one full complex
  ny x nu additive uncertainty block: mu of a full block is the largest singular value,
  Packard & Doyle, "The complex structured singular value", Automatica 1993, section 3),
  so its upper and lower bounds coincide;
- robust performance: mu upper and lower bounds of F_l(P, K) for P's block structure
  (:func:`auvctl.analysis.mu.mu_frequency_response` with peak refinement), only for a
  stable loop (mu analysis presumes nominal stability);
- loop-at-a-time classical and disk margins and the multivariable disk margin
  (:func:`~auvctl.analysis.loops.loop_margins`, :func:`~auvctl.analysis.loops.multivariable_disk_margin`).
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from .loops import LoopMargin, closed_loop_poles, loop_margins, loop_responses, multivariable_disk_margin
from .mu import MuResponse, mu_frequency_response

__all__ = ["LoopRobustness", "loop_robustness"]


@dataclass(frozen=True)
class LoopRobustness:
    """The numbers of one loop (see the module docstring).

    Attributes
    ----------
    poles : ndarray  closed-loop poles [1/s], sorted
    stable : bool  every pole in the open left half plane
    max_real_pole : float  [1/s]
    sigma_S, sigma_T, sigma_KS : (nw, 2) ndarray  largest and smallest singular value over omega
    nominal_performance, nominal_performance_frequency : float  sup sigma_max(W_perf S_o), where [rad/s]
    robust_stability, robust_stability_frequency : float  sup sigma_max(W_unc K S_o) (exact mu), where [rad/s]
    robust_performance : MuResponse or None  mu bounds of F_l(P, K) (None: the loop is unstable)
    margins : list of LoopMargin or None  per output (None: unstable and ``margins_if_unstable`` off)
    multivariable : dict or None  :func:`~auvctl.analysis.loops.multivariable_disk_margin` (None: as margins)
    """

    poles: np.ndarray
    stable: bool
    max_real_pole: float
    sigma_S: np.ndarray
    sigma_T: np.ndarray
    sigma_KS: np.ndarray
    nominal_performance: float
    nominal_performance_frequency: float
    robust_stability: float
    robust_stability_frequency: float
    robust_performance: MuResponse | None
    margins: list[LoopMargin] | None
    multivariable: dict | None


def _sv(M):
    s = np.linalg.svd(M, compute_uv=False)
    return np.column_stack([s[:, 0], s[:, -1]])


def loop_robustness(G, K, P, omega, bound_S, bound_KS, outputs=None, *,
                    margins_if_unstable: bool = True) -> LoopRobustness:
    """Every robustness number of the loop (G, K) with the generalized plant ``P`` of the weights.

    Parameters
    ----------
    G, K : control.StateSpace  plant (fins -> attitude) and controller (attitude error -> fins)
    P : auvctl.design.generalized_plant.GeneralizedPlant  built on ``G`` with the weights (its
        ``closed_loop(K)`` and ``blocks`` give the robust-performance problem)
    omega : (nw,) array  frequency grid [rad/s]
    bound_S, bound_KS : (nw,) array  |bound| of S_o and of K S_o on ``omega`` [rad/rad] (weights = 1 / bound)
    outputs : names of the outputs (margins' labels)
    margins_if_unstable : compute the margins of an unstable loop too (the analysis does, to show them;
        the schedule's grid does not: they mean nothing there and cost time)
    """
    omega = np.asarray(omega, float)
    poles = closed_loop_poles(G, K)
    lr = loop_responses(G, K, omega)
    sS, sT, sKS = _sv(lr.S), _sv(lr.T), _sv(lr.KS)
    wp = sS[:, 0] * (1.0 / np.asarray(bound_S, float))
    wu = sKS[:, 0] * (1.0 / np.asarray(bound_KS, float))
    stable = bool(np.max(poles.real) < 0)
    rp = None
    if stable:
        N = P.closed_loop(K)
        rp = mu_frequency_response(control.ss(N.A, N.B, N.C, N.D), omega, P.blocks, refine=True)
    margins = mimo = None
    if stable or margins_if_unstable:
        margins = loop_margins(G, K, omega, outputs)
        mimo = multivariable_disk_margin(G, K, omega)
    return LoopRobustness(poles=poles, stable=stable, max_real_pole=float(np.max(poles.real)),
                          sigma_S=sS, sigma_T=sT, sigma_KS=sKS,
                          nominal_performance=float(np.max(wp)),
                          nominal_performance_frequency=float(omega[np.argmax(wp)]),
                          robust_stability=float(np.max(wu)), robust_stability_frequency=float(omega[np.argmax(wu)]),
                          robust_performance=rp, margins=margins, multivariable=mimo)
