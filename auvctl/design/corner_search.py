"""The performance corner of the actuator-aware mu design, and what limits it (pure maths).

With the control-sensitivity bound fixed by the fins
(:mod:`auvctl.design.actuator_weights`), the S_o bound keeps the study's shape
(level, slope, floor) and its corner ``w_S`` is chosen **as high as the fins allow**,
by bisection on ``log w_S`` with the library's own H-infinity synthesis
(:func:`auvctl.design.hinf.hinf_synthesis`) on the stacked plant
``[W_perf S_o, W_perf S_o G W_d; W_unc M_o, W_unc T_i W_d]`` (no uncertainty channel,
D = I; one synthesis per step). Two rules (``rule``):

* ``"gamma"``: the largest ``w_S`` whose optimal gamma is <= 1: one controller meets
  every bound at once, in the frequency domain.
* ``"fin_demand"``: the largest ``w_S`` whose H-infinity controller, on the linear
  loop with the fin servo ``1 / (tau s + 1)`` and the scenario's references, keeps every
  fin's peak angle within ``demand_margin`` and peak rate within ``rate_demand_margin``
  times its limits (exact ``forced_response`` of the continuous loop). This reads the fin
  limits in time, where they act; the gamma rule reads them through the sinusoidal worst
  case, which is conservative for ramps. A rate margin above 1 lets the linear loop ask
  for more than the rate limit at the ramps' corners, where the demand peaks for a few
  samples: the servo then runs at its limit briefly (measured on the default vehicle,
  case A: 1.2 gives 1.0 to 1.6 % of the time rate-limited), whereas the angle limit
  stays a hard bound (``demand_margin`` <= 1 keeps the fins off it).

Both predicates are assumed monotone in ``w_S`` (a faster S_o bound asks more of the
fins); the search records every point it evaluated so that the assumption can be
checked. :func:`subproblem_gammas` gives the optimal gamma of each bound alone and in
pairs (the other weights scaled by ``EPS_WEIGHT``), which says which bound conflicts
when mu < 1 is out of reach.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import control
import numpy as np

from auvctl.design.generalized_plant import GeneralizedPlant
from auvctl.design.hinf import hinf_synthesis
from auvctl.errors import AuvctlError, DesignError

__all__ = [
    "EPS_WEIGHT",
    "DEFAULT_DEMAND_MARGIN",
    "FinDemand",
    "fin_demand",
    "CornerPoint",
    "CornerSearch",
    "search_corner",
    "scaled_plant",
    "subproblem_gammas",
]

#: Scale of a weight "switched off" in a sub-problem (it keeps D12 full column rank).
EPS_WEIGHT = 1e-3
#: Fraction of the fin angle and rate limits the fin_demand rule lets the linear loop use:
#: 0.9 leaves 10 % for what the linear loop does not see (the nonlinear vehicle, the
#: 100 Hz sampled controller, channels overlapping).
DEFAULT_DEMAND_MARGIN = 0.9


@dataclass(frozen=True)
class FinDemand:
    """Fin demand of a linear loop for a set of references.

    Attributes
    ----------
    peak_angle, peak_rate : float
        Largest |fin angle| [rad] and |fin rate| [rad/s] over the fins and time.
    angle_ratio, rate_ratio : float
        ``peak / limit`` (the largest over the fins).
    iae : numpy.ndarray
        Integral of |attitude error| per output [rad s] (the linear prediction).
    """

    peak_angle: float
    peak_rate: float
    angle_ratio: float
    rate_ratio: float
    iae: np.ndarray


def fin_demand(G, K, references: np.ndarray, t: np.ndarray, *, servo_time_constant=0.0,
               angle_limits, rate_limits) -> FinDemand:
    """Peak fin angle and rate of the loop ``u = K (r - y)`` with a first-order fin servo.

    Parameters
    ----------
    G : control.StateSpace
        Plant, ``ny`` outputs by ``nu`` fins (strictly proper).
    K : control.StateSpace
        Controller, ``nu x ny``.
    references : ndarray (ny, nt)
        Reference of every output on ``t`` [rad].
    t : ndarray (nt,)
        Uniform time grid [s].
    servo_time_constant : float
        ``tau`` [s] of ``delta' = (u - delta) / tau``; 0: ideal servo (``delta = u``).
    angle_limits, rate_limits : array_like (nu,)
        Fin limits [rad, rad/s].
    """
    G, K = control.ss(G), control.ss(K)
    nG, nK, nu, ny = G.nstates, K.nstates, G.ninputs, G.noutputs
    if np.any(G.D):
        raise DesignError("fin_demand needs a strictly proper plant (D = 0)")
    tau = float(servo_time_constant)
    Kc, Kd = np.atleast_2d(K.C), np.atleast_2d(K.D)
    if tau > 0:  # states [x_G, delta, x_K]
        A = np.block([[G.A, G.B, np.zeros((nG, nK))],
                      [-Kd @ G.C / tau, -np.eye(nu) / tau, Kc / tau],
                      [-K.B @ G.C, np.zeros((nK, nu)), K.A]])
        B = np.vstack([np.zeros((nG, ny)), Kd / tau, K.B])
        C = np.vstack([np.hstack([G.C, np.zeros((ny, nu + nK))]),
                       np.hstack([np.zeros((nu, nG)), np.eye(nu), np.zeros((nu, nK))])])
        D = np.zeros((ny + nu, ny))
    else:  # states [x_G, x_K], delta = u = Kc x_K + Kd (r - C x_G)
        A = np.block([[G.A - G.B @ Kd @ G.C, G.B @ Kc], [-K.B @ G.C, K.A]])
        B = np.vstack([G.B @ Kd, K.B])
        C = np.vstack([np.hstack([G.C, np.zeros((ny, nK))]), np.hstack([-Kd @ G.C, Kc])])
        D = np.vstack([np.zeros((ny, ny)), Kd])
    if np.max(np.linalg.eigvals(A).real) >= 0:
        raise DesignError("fin_demand: the loop is unstable")
    out = control.forced_response(control.ss(A, B, C, D), t, references).outputs
    y, fins = out[:ny], out[ny:]
    dt = float(t[1] - t[0])
    rates = np.diff(fins, axis=1) / dt
    ang = np.max(np.abs(fins), axis=1)
    rat = np.max(np.abs(rates), axis=1)
    return FinDemand(float(ang.max()), float(rat.max()), float(np.max(ang / np.asarray(angle_limits))),
                     float(np.max(rat / np.asarray(rate_limits))),
                     np.trapezoid(np.abs(y - references), t, axis=1))


@dataclass(frozen=True)
class CornerPoint:
    """One evaluated corner: ``gamma`` of the stacked problem, its fin demand, the verdict."""

    corner: float
    gamma: float
    angle_ratio: float
    rate_ratio: float
    passed: bool


@dataclass(frozen=True)
class CornerSearch:
    """Result of :func:`search_corner`.

    Attributes
    ----------
    corner : float
        Chosen ``w_S`` [rad/s] (the largest passing corner found).
    rule : str
    points : tuple of CornerPoint
        Every evaluated corner, in evaluation order.
    at_upper_limit : bool
        The upper end of the bracket passed (the fins do not limit within it).
    """

    corner: float
    rule: str
    points: tuple
    at_upper_limit: bool


def search_corner(make_plant: Callable[[float], GeneralizedPlant], *, rule: str, lo: float, hi: float,
                  rel_tol: float = 0.02, demand: Callable | None = None,
                  demand_margin: float = DEFAULT_DEMAND_MARGIN, rate_demand_margin: float | None = None,
                  max_steps: int = 40) -> CornerSearch:
    """Bisection on ``log w_S`` for the largest corner the rule accepts.

    Parameters
    ----------
    make_plant : callable
        ``w_S -> GeneralizedPlant`` of the stacked problem (no uncertainty channel).
    rule : ``"gamma"`` or ``"fin_demand"``
    lo, hi : float
        Bracket [rad/s]; ``lo`` must pass.
    rel_tol : float
        Stop when ``hi / lo <= 1 + rel_tol``.
    demand : callable, optional
        ``K -> FinDemand`` (needed by ``"fin_demand"``).
    demand_margin : float
        Allowed fraction of the angle limits for ``"fin_demand"`` (and of the rate limits
        when ``rate_demand_margin`` is None).
    rate_demand_margin : float, optional
        Allowed fraction of the rate limits for ``"fin_demand"`` (default: ``demand_margin``).
    """
    if rule not in ("gamma", "fin_demand"):
        raise DesignError(f"corner rule must be 'gamma' or 'fin_demand', got {rule!r}")
    if rule == "fin_demand" and demand is None:
        raise DesignError("the fin_demand rule needs a demand function")
    if not (0 < lo < hi) or not math.isfinite(hi):
        raise DesignError(f"corner bracket must satisfy 0 < lo < hi, got lo={lo!r}, hi={hi!r}")
    rate_margin = demand_margin if rate_demand_margin is None else rate_demand_margin
    for name, m in (("demand_margin", demand_margin), ("rate_demand_margin", rate_margin)):
        if not (isinstance(m, (int, float)) and math.isfinite(m) and m > 0):
            raise DesignError(f"{name} must be a finite number > 0, got {m!r}")
    points = []

    def evaluate(w):
        P = make_plant(w)
        try:
            res = hinf_synthesis(P.system, P.ny, P.nu)
        except AuvctlError as exc:
            raise DesignError(f"corner search: synthesis failed at w_S = {w:.4g} rad/s: {exc}") from exc
        if rule == "gamma":
            p = CornerPoint(w, res.gamma_opt, math.nan, math.nan, bool(res.gamma_opt <= 1.0))
        else:
            try:
                d = demand(res.controller)
                ok = d.angle_ratio <= demand_margin and d.rate_ratio <= rate_margin
                p = CornerPoint(w, res.gamma_opt, d.angle_ratio, d.rate_ratio, bool(ok))
            except DesignError:  # an unstable loop with the servo does not pass
                p = CornerPoint(w, res.gamma_opt, math.inf, math.inf, False)
        points.append(p)
        return p.passed

    if evaluate(hi):
        return CornerSearch(hi, rule, tuple(points), True)
    if not evaluate(lo):
        p = points[-1]
        raise DesignError(f"corner search ({rule}): even w_S = {lo:.4g} rad/s fails (gamma {p.gamma:.4g}, "
                          f"fin angle {p.angle_ratio:.3g} and rate {p.rate_ratio:.3g} of the limits)")
    a, b = math.log(lo), math.log(hi)
    for _ in range(max_steps):
        if b - a <= math.log1p(rel_tol):
            break
        m = 0.5 * (a + b)
        if evaluate(math.exp(m)):
            a = m
        else:
            b = m
    return CornerSearch(math.exp(a), rule, tuple(points), False)


def scaled_plant(P: GeneralizedPlant, inputs: Mapping[str, float] = {},
                 outputs: Mapping[str, float] = {}) -> GeneralizedPlant:
    """``P`` with input groups (columns of B, D) and output groups (rows of C, D) scaled."""
    sysP = P.system
    B, C, D = np.array(sysP.B, float), np.array(sysP.C, float), np.array(sysP.D, float)

    def index(groups, labels, name):
        for g, labs in groups:
            if g == name:
                return [labels.index(lab) for lab in labs]
        return []

    for g, k in inputs.items():
        cols = index(P.input_groups, list(sysP.input_labels), g)
        B[:, cols] *= k
        D[:, cols] *= k
    for g, k in outputs.items():
        rows = index(P.output_groups, list(sysP.output_labels), g)
        C[rows, :] *= k
        D[rows, :] *= k
    sys = control.ss(sysP.A, B, C, D, inputs=sysP.input_labels, outputs=sysP.output_labels, name=sysP.name)
    return dataclasses.replace(P, system=sys)


def subproblem_gammas(P: GeneralizedPlant,
                      combos: Sequence[Sequence[str]] = (("S",), ("KS",), ("SoG",), ("S", "KS"),
                                                         ("S", "SoG"), ("S", "KS", "SoG"))) -> dict:
    """Optimal H-infinity gamma of the stacked problem with only some bounds active.

    ``P`` is the stacked plant (no uncertainty channel) with inputs ``w`` (reference),
    ``d`` (plant-input disturbance, optional) and outputs ``z_perf``, ``z_unc``. Its
    closed loop is ``[p a W_perf S_o, p c W_perf S_o G W_d; q a W_unc M_o, q c W_unc T_i W_d]``
    with the scales ``a`` (on ``w``), ``c`` (on ``d``), ``p`` (on ``z_perf``) and ``q``
    (on ``z_unc``): a bound is active when its row and column are scaled by 1, the others
    by :data:`EPS_WEIGHT` (``c = 0`` when ``SoG`` is off). "S": ``W_perf S_o``; "KS":
    ``W_unc M_o``; "SoG": ``W_perf S_o G W_d``. A single bound above 1 cannot be met
    alone; a pair above 1 whose singles are below 1 conflict. Returns ``{"S+KS": gamma, ...}``.
    """
    out = {}
    has_d = any(g == "d" for g, _ in P.input_groups)
    for combo in combos:
        if "SoG" in combo and not has_d:
            continue
        on = set(combo)
        a = 1.0 if on & {"S", "KS"} else EPS_WEIGHT
        p = 1.0 if on & {"S", "SoG"} else EPS_WEIGHT
        q = 1.0 if "KS" in on else EPS_WEIGHT
        ins = {"w": a, "d": 1.0 if "SoG" in on else 0.0}
        Ps = scaled_plant(P, ins, {"z_perf": p, "z_unc": q})
        try:
            out["+".join(combo)] = float(hinf_synthesis(Ps.system, Ps.ny, Ps.nu).gamma_opt)
        except AuvctlError as exc:
            raise DesignError(f"sub-problem {'+'.join(combo)}: synthesis failed: {exc}") from exc
    return out
