"""Mu synthesis with the real parametric blocks (mixed mu), verified with mixed-mu bounds.

The problem (issue 15, item 5). The plant is the exact LFT of the attitude model in the
uncertain parameters (:class:`auvctl.analysis.parametric.ParametricLFT`,
``F_u(P_par, Delta_par)``, ``Delta_par = blkdiag(delta_i I_{r_i})`` real, ``|delta_i| <= 1``
spans the ranges), and the study's mu problem is kept around it: additive uncertainty
``W_unc M_o`` (complex full ``ny x nu``) and performance ``W_perf S_o`` (complex full
``ny x ny``), the same weights as ``design mu`` (:mod:`auvctl.stages.mu_weights`). The
generalized plant (:func:`parametric_plant`)::

    inputs  [w_par (sum r_i); w_unc (ny); w (ny); u (nu)]
    outputs [z_par (sum r_i); z_unc (nu); z_perf (ny); y (ny)]
    x' = A x + B_par w_par + B u,   z_par = k (C_par x + D_pp w_par + D_pu u)
    e  = w - C x - w_unc,   z_unc = W_unc u,   z_perf = W_perf e,   y = e

with ``k`` the ``range_scale``: ``mu < 1`` of ``F_l(P, K)`` for the structure
``[Delta_par (real); Delta_A; Delta_P]`` means robust performance for every parameter set
in ``k`` times the ranges together with every ``||Delta_A|| <= 1`` (Zhou, Doyle & Glover
1996, theorem 11.9, the main loop theorem; real blocks: Fan, Tits & Doyle, IEEE TAC 36(1)
1991). Each ``delta_i I_{r_i}`` has the ``r_i x r_i`` block of ``M`` it sees.

Synthesis: a documented alternative to D,G-K iteration (Young, "Controller design with
real parametric uncertainty", Int. J. Control 65(3), 1996). D-K iteration
(:func:`auvctl.design.dk_iteration.dk_iteration`, scalar D fits, SB10AD K steps) runs on the
**complex cover** of the structure: every real repeated block ``delta_i I_{r_i}`` is
replaced by a full complex ``r_i x r_i`` block, a larger set of perturbations, so the
cover's mu upper bound bounds the mixed mu from above (conservative, never optimistic).
Every D-K iterate's controller is then verified with the **mixed**-mu upper bound (D,G
scalings, the real blocks as real) and the one with the lowest mixed upper-bound peak is
kept (:func:`mixed_mu_synthesis`): G scalings enter the selection, not the K step; its
balanced reduction is accepted on the mixed bound too (:func:`_reduce`). The
result carries both bounds of the final loop (mixed upper, verified lower), its
closed-loop stability on the true plant (the yaw integrator not shifted) and the mu
peaks of the cover. What is guaranteed: robust performance over ``k`` x the ranges when
the mixed upper-bound peak is below 1, robust stability over ``k / peak`` x the ranges
(the parametric blocks are a sub-structure); the robust stability margin of
:func:`auvctl.analysis.robust_margin.robust_stability_margin`, computed by the caller, is
usually larger (no performance, no additive block).

The H-infinity assumptions need the yaw integrator moved off the imaginary axis for the
K steps (``shift``, as ``design mu`` does); the verification uses the true plant.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import control
import numpy as np

from auvctl.analysis.blocks import Block, BlockStructure
from auvctl.design.dk_iteration import dk_iteration, frequency_response
from auvctl.design.generalized_plant import GeneralizedPlant, shift_imaginary_axis_poles
from auvctl.errors import DesignError, SynthesisError

__all__ = ["parametric_plant", "MixedMuBounds", "mixed_bounds", "MixedMuDesign", "mixed_mu_synthesis",
           "mixed_structure", "cover_structure"]


def _scaled_lft_system(lft, k):
    """``P_par`` with the z_par rows multiplied by ``k`` (the ranges scaled by k)."""
    A, B, C, D = (np.asarray(m, float).copy() for m in (lft.P.A, lft.P.B, lft.P.C, lft.P.D))
    C[:lft.n_w] *= k
    D[:lft.n_w] *= k
    return A, B, C, D


def parametric_plant(lft, W_perf, W_unc, *, range_scale: float = 1.0, shift: float | None = None) -> GeneralizedPlant:
    """The generalized plant of the module docstring (named signals, python-control interconnect).

    Parameters
    ----------
    lft : ParametricLFT
    W_perf : control.StateSpace  ``ny x ny`` performance weight (``1 / bound on S_o``)
    W_unc : control.StateSpace  ``nu x nu`` uncertainty weight (``1 / bound on M_o``)
    range_scale : float  ``k`` (> 0): the parametric channels cover ``k`` x the ranges
    shift : float, optional  move the plant's imaginary-axis poles to ``-shift`` (synthesis only)

    Returns
    -------
    GeneralizedPlant
        ``blocks`` is the complex cover (MATLAB rows ``[r_i, r_i]``, ``[ny, nu]``, ``[ny, ny]``);
        :func:`mixed_structure` gives the mixed one.
    """
    if not (isinstance(range_scale, (int, float)) and np.isfinite(range_scale) and range_scale > 0):
        raise DesignError(f"range_scale must be a number > 0, got {range_scale!r}")
    nw, ny, nu = lft.n_w, len(lft.outputs), len(lft.inputs)
    for W, n, nm in ((W_perf, ny, "W_perf"), (W_unc, nu, "W_unc")):
        W = control.ss(W)
        if W.ninputs != n or W.noutputs != n:
            raise DesignError(f"{nm} must be {n}x{n}, got {W.noutputs}x{W.ninputs}")
    A, B, C, D = _scaled_lft_system(lft, float(range_scale))
    if shift:
        G = shift_imaginary_axis_poles(control.ss(A, B, C, D), shift)
        A = np.asarray(G.A, float)
    wp = [f"wp[{i}]" for i in range(nw)]
    Ppar = control.ss(A, B, C, D, inputs=wp + [f"u[{j}]" for j in range(nu)],
                      outputs=[f"zp[{i}]" for i in range(nw)] + [f"yp[{k}]" for k in range(ny)], name="P_par")
    Wp = control.ss(W_perf)
    Wp = control.ss(Wp.A, Wp.B, Wp.C, Wp.D, inputs=[f"e[{k}]" for k in range(ny)],
                    outputs=[f"zs[{k}]" for k in range(ny)], name="W_perf")
    Wu = control.ss(W_unc)
    Wu = control.ss(Wu.A, Wu.B, Wu.C, Wu.D, inputs=[f"u[{j}]" for j in range(nu)],
                    outputs=[f"zu[{j}]" for j in range(nu)], name="W_unc")
    sum_e = control.summing_junction(inputs=["w", "-yp", "-wu"], output="e", dimension=ny, name="sum_e")
    vec = lambda p, n: [f"{p}[{i}]" for i in range(n)]
    names_par = [lab[2:-1] for lab in lft.P.input_labels[:nw]]     # "w[hull_Muw_0]" -> "hull_Muw_0"
    u_names = list(lft.inputs)
    y_names = [f"e_{o}" for o in lft.outputs]
    groups_in = (("w_par", tuple(f"w_par[{s}]" for s in names_par)),
                 ("w_unc", tuple(f"w_unc[{k}]" for k in range(ny))),
                 ("w", tuple(f"w_{o}" for o in lft.outputs)), ("u", tuple(u_names)))
    groups_out = (("z_par", tuple(f"z_par[{s}]" for s in names_par)),
                  ("z_unc", tuple(f"z_unc_{u}" for u in u_names)),
                  ("z_perf", tuple(f"z_perf_{o}" for o in lft.outputs)), ("y", tuple(y_names)))
    inputs = [lab for _, labs in groups_in for lab in labs]
    outputs = [lab for _, labs in groups_out for lab in labs]
    try:
        P = control.interconnect([Ppar, Wp, Wu, sum_e], inplist=vec("wp", nw) + vec("wu", ny) + vec("w", ny)
                                 + vec("u", nu), outlist=vec("zp", nw) + vec("zu", nu) + vec("zs", ny) + vec("e", ny),
                                 inputs=inputs, outputs=outputs, name="P_mixed", check_unused=True)
    except (ValueError, TypeError) as exc:
        raise DesignError(f"parametric generalized plant interconnection failed: {exc}") from exc
    P = control.ss(P.A, P.B, P.C, P.D, inputs=inputs, outputs=outputs, name="P_mixed")
    blocks = np.array([[r, r] for r in lft.repeats] + [[ny, nu], [ny, ny]], dtype=int)
    block_names = tuple(f"parameter {p.name} (real x{r}, covered by complex full)"
                        for p, r in zip(lft.parameters, lft.repeats)) + ("additive_uncertainty", "performance")
    return GeneralizedPlant(P, groups_in, groups_out, nw + 2 * ny, nu, nw + nu + ny, ny, blocks, block_names,
                            tuple(y_names), tuple(u_names))


def mixed_structure(lft) -> BlockStructure:
    """``[delta_i I_{r_i} (real); Delta_A (ny x nu, complex); Delta_P (ny x ny, complex)]``."""
    ny, nu = len(lft.outputs), len(lft.inputs)
    return BlockStructure(tuple(Block.real_scalar(r) for r in lft.repeats) + (Block.full(ny, nu), Block.full(ny, ny)))


def cover_structure(lft) -> BlockStructure:
    """The complex cover of :func:`mixed_structure`: each real ``delta_i I_{r_i}`` as a full complex block."""
    ny, nu = len(lft.outputs), len(lft.inputs)
    return BlockStructure(tuple(Block.full(r) for r in lft.repeats) + (Block.full(ny, nu), Block.full(ny, ny)))


@dataclass(frozen=True)
class MixedMuBounds:
    """Mixed-mu upper and lower bounds of a loop over frequency (real parametric blocks as real).

    Fields
    ------
    omega : (nf,) ndarray  [rad/s], the grid with the refined peaks (w = 0 and w = inf are separate)
    upper, lower : (nf,) ndarray  mixed-mu upper bound (D,G scalings) and verified lower bound
    upper_peak, lower_peak : float  over ``omega``, w = 0 and w = inf
    upper_peak_omega, lower_peak_omega : float  [rad/s] (0.0 or inf for the real matrices)
    at_zero, at_infinity : tuple (upper, lower)  on the real matrices ``M(0)`` and ``M(inf) = D``
    """

    omega: np.ndarray
    upper: np.ndarray
    lower: np.ndarray
    upper_peak: float
    lower_peak: float
    upper_peak_omega: float
    lower_peak_omega: float
    at_zero: tuple
    at_infinity: tuple


def mixed_bounds(N, blocks, omega, *, refine: bool = True, seed: int = 0) -> MixedMuBounds:
    """Mixed-mu bounds of the stable loop ``N`` (StateSpace seen by Delta) on ``omega``, at w = 0 and w = inf.

    Real mu is discontinuous where ``M`` is real (w = 0 and w = inf for a real rational M):
    the bounds there are computed on the real matrices ``M(0)`` and ``M(inf)`` themselves, not
    approached along the grid (as :func:`auvctl.analysis.robust_margin.robust_stability_margin` does).
    """
    from auvctl.analysis.mu import mu_frequency_response
    from auvctl.analysis.mu_lower import mu_lower_bound
    from auvctl.analysis.mu_upper import mu_upper_bound

    N = control.ss(N.A, N.B, N.C, N.D)
    resp = mu_frequency_response(N, np.asarray(omega, float), blocks, refine=refine, seed=seed)
    D0 = np.asarray(N.D, float) - np.asarray(N.C, float) @ np.linalg.solve(np.asarray(N.A, float),
                                                                          np.asarray(N.B, float))
    ends = np.stack([D0, np.asarray(N.D, float)]).astype(complex)
    ub_e = mu_upper_bound(ends, blocks)
    lb_e = mu_lower_bound(ends, blocks, upper=ub_e, seed=seed)
    up, lo = np.asarray(resp.upper, float), np.asarray(resp.lower, float)
    ups, los = np.concatenate([up, ub_e.upper]), np.concatenate([lo, lb_e.lower])
    if not (np.all(np.isfinite(ups)) and np.all(np.isfinite(los))):
        raise SynthesisError("the mixed-mu bounds are not finite")
    ws = np.concatenate([np.asarray(resp.omega, float), [0.0, np.inf]])
    ku, kl = int(np.argmax(ups)), int(np.argmax(los))
    up_peak, up_w = float(ups[ku]), float(ws[ku])
    lo_peak, lo_w = float(los[kl]), float(ws[kl])
    if lo_peak > up_peak * (1 + 1e-9):
        raise SynthesisError(f"the mixed-mu lower bound {lo_peak:.6g} exceeds the upper bound {up_peak:.6g} "
                             "(unreliable bounds)")
    return MixedMuBounds(np.asarray(resp.omega, float), up, lo, up_peak, lo_peak, up_w, lo_w,
                         (float(ub_e.upper[0]), float(lb_e.lower[0])), (float(ub_e.upper[1]), float(lb_e.lower[1])))


@dataclass(frozen=True)
class MixedMuDesign:
    """Result of :func:`mixed_mu_synthesis`.

    Fields
    ------
    controller : control.StateSpace  ``u = K e``, ``e = r - y`` (named signals), reduced if reduction ran
    full_order, order : int  before and after reduction
    range_scale : float  ``k``: the problem covers ``k`` x the parameter ranges
    iterations : tuple of DkIterationRecord  the D-K iteration on the complex cover
    iterate_mixed_upper_peak : (n_it,) ndarray  mixed-mu upper-bound peak of each iterate (design grid, w = 0 and w = inf)
    selected_iteration : int  the iterate kept (lowest mixed upper-bound peak)
    cover_upper_peak : float  complex-cover mu upper-bound peak of the kept controller (dense grid)
    bounds : MixedMuBounds  mixed-mu bounds of the final loop (true plant, dense grid)
    closed_loop_max_real_pole : float  of the final loop on the true plant (< 0)
    reduction : dict  what the order reduction did
    stop_reason : str  of the D-K iteration
    elapsed_s : float
    """

    controller: control.StateSpace
    full_order: int
    order: int
    range_scale: float
    iterations: tuple
    iterate_mixed_upper_peak: np.ndarray
    selected_iteration: int
    cover_upper_peak: float
    bounds: MixedMuBounds
    closed_loop_max_real_pole: float
    reduction: dict
    stop_reason: str
    elapsed_s: float


def _loop(gp, K, G):
    """(``F_l(P, K)`` as a StateSpace, max real pole of it and of the nominal feedback(G K, I))."""
    from auvctl.design.reduction import loop_check
    return loop_check(gp, K, G)


def _grid_mixed_peak(N, bs, omega):
    """Mixed-mu upper-bound peak on the grid, at w = 0 and w = inf (no refinement, no lower bound)."""
    from auvctl.analysis.mu_upper import mu_upper_bound
    Mw = frequency_response(N, omega)
    D0 = np.asarray(N.D, float) - np.asarray(N.C, float) @ np.linalg.solve(np.asarray(N.A, float),
                                                                          np.asarray(N.B, float))
    ends = np.stack([D0, np.asarray(N.D, float)]).astype(complex)
    ub = mu_upper_bound(np.concatenate([Mw, ends]), bs, tol=1e-4)
    return float(np.max(ub.upper))

#: orders tried above the complex-cover reduction's before the full order is kept
REDUCTION_EXTRA_ORDERS = 6


def _reduce(gp, K_full, G, cover, mixed, w, full_peak, tol, say):
    """Balanced reduction checked with mixed mu: ``(controller, summary)``.

    The complex-cover search (:func:`auvctl.design.reduction.reduce_controller`, fast: complex
    blocks only) gives the smallest order ``r_c`` whose cover peak on ``w`` stays within ``tol``;
    orders ``r_c, r_c + 1, ...`` (at most :data:`REDUCTION_EXTRA_ORDERS` more) are then accepted
    when their loop is stable and the mixed upper-bound peak on ``w`` and at w = 0 stays within
    ``tol`` of the full controller's ``full_peak``; else the full order is kept.
    """
    from auvctl.design.reduction import reduce_controller

    red = reduce_controller(gp, K_full, cover, w, G=G, tolerance=tol)
    n = int(K_full.nstates)
    out = {"full_order": n, "tolerance": float(tol), "cover_order": int(red.order),
           "full_order_mixed_mu_upper_peak_design_grid": full_peak,
           "rule": "smallest order from the complex-cover reduction's on whose loop is stable and keeps the mixed "
                   "mu upper-bound peak (design grid, w = 0 and w = inf) within the tolerance of the full controller's"}
    for r in range(int(red.order), min(int(red.order) + REDUCTION_EXTRA_ORDERS, n - 1) + 1):
        try:
            Kr = control.balred(K_full, r, method="truncate")
        except (ValueError, ArithmeticError, np.linalg.LinAlgError):
            continue
        Kr = control.ss(Kr.A, Kr.B, Kr.C, Kr.D)
        N, max_re = _loop(gp, Kr, G)
        if not max_re < 0:
            continue
        peak = _grid_mixed_peak(N, mixed, w)
        say(f"mixed-mu synthesis: reduction to order {Kr.nstates}: mixed mu upper bound peak {peak:.4g} "
            f"(full order {full_peak:.4g})")
        if peak <= (1 + tol) * full_peak:
            out.update(reduced=True, order=int(Kr.nstates), mixed_mu_upper_peak_design_grid=peak,
                       reason=f"order {Kr.nstates} keeps the mixed mu upper-bound peak within {tol:.3g} "
                              f"({peak:.6g} vs {full_peak:.6g})")
            return Kr, out
    out.update(reduced=False, order=n, reason=f"no order from {red.order} to {red.order + REDUCTION_EXTRA_ORDERS} "
                                              f"keeps the mixed mu upper-bound peak within {tol:.3g}: full order kept")
    return K_full, out


def mixed_mu_synthesis(lft, W_perf, W_unc, omega, *, range_scale: float = 1.0, shift: float = 1e-4,
                       max_iter: int = 4, d_order: int = 2, final_omega=None, reduce: bool = True,
                       reduction_tolerance: float = 0.02, progress=None) -> MixedMuDesign:
    """Mu synthesis with the parametric blocks (see the module docstring).

    Parameters
    ----------
    lft : ParametricLFT
    W_perf, W_unc : control.StateSpace  ``ny x ny`` and ``nu x nu`` weights (as ``design mu``'s)
    omega : array_like  design grid [rad/s] of the D-K iteration (>= 8 points)
    range_scale : float  ``k`` > 0: the parametric channels cover ``k`` x the ranges
    shift : float  [1/s] the plant's imaginary-axis poles are moved to ``-shift`` for the K steps
    max_iter, d_order : int  of the D-K iteration (:func:`auvctl.design.dk_iteration.dk_iteration`)
    final_omega : array_like, optional  verification grid (default 4x denser than ``omega``, >= 120 points)
    reduce : bool  balanced reduction of the kept controller, checked with mixed mu (:func:`_reduce`)
    progress : callable, optional  called with a text line per step

    Raises
    ------
    DesignError
        Bad parameters (before any synthesis).
    SynthesisError
        No iterate stabilises the true plant, or the final bounds are not finite or inconsistent.
    """
    from auvctl.analysis.mu import mu_frequency_response

    say = progress or (lambda msg: None)
    t0 = time.perf_counter()
    if not (isinstance(shift, (int, float)) and np.isfinite(shift) and shift > 0):
        raise DesignError(f"shift must be a number > 0 (1/s), got {shift!r}")
    if not (isinstance(reduction_tolerance, (int, float)) and reduction_tolerance >= 0):
        raise DesignError(f"reduction_tolerance must be >= 0, got {reduction_tolerance!r}")
    gp_syn = parametric_plant(lft, W_perf, W_unc, range_scale=range_scale, shift=shift)
    gp_true = parametric_plant(lft, W_perf, W_unc, range_scale=range_scale)
    A0, B0, C0, D0 = lft.evaluate(np.zeros(len(lft.parameters)))
    G = control.ss(A0, B0, C0, D0)
    mixed, cover = mixed_structure(lft), cover_structure(lft)
    w = np.asarray(omega, float)
    wf = np.geomspace(w[0], w[-1], max(4 * w.size, 120)) if final_omega is None else np.asarray(final_omega, float)
    iterates = []

    def keep(rec, K):
        iterates.append((rec, control.ss(K.A, K.B, K.C, K.D)))
        say(f"mixed-mu synthesis: D-K iteration {rec.iteration}: complex-cover mu upper bound peak "
            f"{rec.mu_upper_peak:.4g}, controller order {rec.controller_order} ({time.perf_counter() - t0:.1f} s)")

    dk = dk_iteration(gp_syn, omega=w, max_iter=max_iter, d_order=d_order, final_omega=wf, on_iterate=keep)
    peaks = []
    for rec, K in iterates:
        N, max_re = _loop(gp_true, K, G)
        peaks.append(_grid_mixed_peak(N, mixed, w) if max_re < 0 else np.inf)
        say(f"mixed-mu synthesis: iterate {rec.iteration}: mixed mu upper bound peak {peaks[-1]:.4g} "
            f"(true plant, design grid, w = 0 and w = inf)")
    peaks = np.array(peaks)
    if not np.isfinite(peaks).any():
        raise SynthesisError("no D-K iterate stabilises the true plant (the yaw integrator not shifted)")
    sel = int(np.argmin(peaks))
    K_full = iterates[sel][1]
    K, red_summary = K_full, {"reduced": False, "order": int(K_full.nstates), "full_order": int(K_full.nstates),
                              "reason": "reduction off"}
    if reduce and K_full.nstates > 1:
        K, red_summary = _reduce(gp_true, K_full, G, cover, mixed, w, float(peaks[sel]), reduction_tolerance, say)
    N, max_re = _loop(gp_true, K, G)
    if not max_re < 0:
        raise SynthesisError(f"the mixed-mu design does not stabilise the true plant (max Re(pole) {max_re:.3g})")
    bounds = mixed_bounds(N, mixed, wf)
    cover_peak = float(mu_frequency_response(N, wf, cover, refine=True, compute_lower=False).peak_upper)
    K = control.ss(K.A, K.B, K.C, K.D, inputs=list(gp_true.controller_inputs),
                   outputs=list(gp_true.controller_outputs), name="K_mu_mixed")
    say(f"mixed-mu synthesis: final mixed mu upper bound peak {bounds.upper_peak:.4g}, lower bound peak "
        f"{bounds.lower_peak:.4g}, order {K.nstates} ({time.perf_counter() - t0:.1f} s)")
    return MixedMuDesign(controller=K, full_order=int(K_full.nstates), order=int(K.nstates),
                         range_scale=float(range_scale), iterations=tuple(r for r, _ in iterates),
                         iterate_mixed_upper_peak=peaks, selected_iteration=int(iterates[sel][0].iteration),
                         cover_upper_peak=cover_peak, bounds=bounds, closed_loop_max_real_pole=float(max_re),
                         reduction=red_summary, stop_reason=dk.stop_reason, elapsed_s=time.perf_counter() - t0)
