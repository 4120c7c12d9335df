"""Integral action for the unit vector sliding mode controller (augmented error integrators).

The plain design of :mod:`auvctl.design.smc` leaves a steady-state error under a
constant disturbance: the boundary layer (``delta > 0``) turns the switched part
into a finite gain, so a matched disturbance ``d`` (a fin bias) leaves
``||P2 s|| ~ delta d/(rho - d)``, and an unmatched one (a current) or a model error
changes the sliding motion itself, with an offset unless the plant happens to hold an
integrator for it. Integral action removes them by the internal model principle
(Francis & Wonham 1976): one integrator per measured output inside a stable loop
forces the measured error to zero for every constant disturbance and reference.

**Choice: augmented integrators in the surface** (Edwards & Spurgeon 1998, ch. 4,
tracking with integral action; the same construction as LQ servo design). The
integrals of the attitude error ``x_I' = r - y = -C e`` (``e = x - x_ref``,
``C x_ref = r``) are appended to the plant state, ``x_a = [x_I; e]``::

    x_a' = A_a x_a + B_a u,   A_a = [[0, -C], [0, A]],   B_a = [[0], [B]],

and the whole design (regular form, quadratic-minimisation surface with the weight
``diag(Q_I, Q)``, unit vector law, reaching analysis) is that of
:func:`auvctl.design.smc.design_smc` on ``(A_a, B_a)``: the integrators have no
input, so they lie in the null-space coordinates ``z1`` of the regular form and the
sliding motion contains them. ``(A_a, B_a)`` is stabilisable iff ``(A, B)`` is and
``rank [[A, B], [C, 0]] = n + p`` (no transmission zero at ``s = 0``). Proof by the
PBH test: for ``lambda != 0`` the rank of ``[A_a - lambda I, B_a]`` is
``p + rank [A - lambda I, B]``; at ``lambda = 0`` it is ``rank [[-C, 0], [A, B]]``.
:func:`integral_augmentation` checks it.

The alternative, an *integral sliding surface* ``s = S x - S x(0) - int S (A x + B u_0)``
(Utkin & Shi 1996, "Integral sliding mode in systems operating under uncertainty
conditions", Proc. 35th IEEE CDC), puts the state on the surface from ``t = 0``
(no reaching phase) and makes the motion that of a nominal law ``u_0``; it gives
no integral of the *output* error, so an unmatched constant disturbance (the beam
current) or an output-side error still leaves an offset. The augmented
integrators act on the measured error itself, which is what the steady-state
requirements ask for, hence the choice.

**Tuning rule** for the integrator weights: with an attitude weight ``q`` and unit
weight on the virtual input, the scalar chain ``x_I' = -y, y' = v`` has the LQR
closed loop ``s^4 - q s^2 + q_I = 0`` (Chang-Letov symmetric root locus), whose
stable roots are ``-sqrt(q)`` and ``-sqrt(q_I/q)`` when ``q_I << q^2``: the weight
``q_I = q omega_I^2`` puts the integral poles near ``-omega_I``
(:func:`integral_weight` and its test).

Anti-windup (in the simulator, :mod:`auvctl.simulation.closed_loop`): the
integrators hold on a sample where a fin command is at its angle limit, and outside
the boundary layer they integrate at the reduced rate ``min(1, delta/||M e||)``, the
factor by which the switched part's gain has fallen there; inside the layer, where the
small-signal analysis holds, at the full rate. This needs ``delta > 0``.

What the integrator integrates in the simulator is the *measured* error
``r - y_m`` (not ``r - C x_hat``, which the estimator's bias under a disturbance
would leave non-zero); with an output error ``y_m = (I + Delta_o) y`` the true
attitude then settles at ``(I + Delta_o)^-1 r`` (the sensor floor, which no feedback
from ``y_m`` can remove).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from auvctl.design.regular_form import DEFAULT_RANK_TOL, _as_abc, _name
from auvctl.design.smc import DEFAULT_DELTA, SmcDesign, check_weight, design_smc
from auvctl.errors import DesignError

__all__ = [
    "IntegralAugmentation",
    "integral_augmentation",
    "integral_weight",
    "design_smc_integral",
    "augmented_observer_loop",
    "sampled_observer_loop",
]


@dataclass(frozen=True)
class IntegralAugmentation:
    """The plant with one integrator of ``r - y`` per output, ``x_a = [x_I; x]``.

    Attributes
    ----------
    A_aug : (p + n, p + n) ``[[0, -C], [0, A]]``
    B_aug : (p + n, m) ``[[0], [B]]``
    C : (p, n) the integrated outputs
    n_integrators : int, ``p``
    rosenbrock_rank : int, ``rank [[A, B], [C, 0]]`` (``= n + p`` required)
    """

    A_aug: np.ndarray
    B_aug: np.ndarray
    C: np.ndarray
    n_integrators: int
    rosenbrock_rank: int


def integral_augmentation(A, B, C, *, tol=DEFAULT_RANK_TOL, keys=None) -> IntegralAugmentation:
    """Append ``x_I' = r - y`` (``y = C x``) to ``x' = A x + B u``.

    Raises
    ------
    DesignError
        Shapes inconsistent, or ``[[A, B], [C, 0]]`` rank deficient: some constant
        output cannot be held at steady state (a transmission zero at ``s = 0``), so
        an integrator on it cannot be stabilised.
    """
    A, B, C = _as_abc(A, B, C, keys)
    n = A.shape[0]
    p, m = C.shape[0], B.shape[1]
    R = np.block([[A, B], [C, np.zeros((p, m))]])
    sv = np.linalg.svd(R, compute_uv=False)
    rank = int(np.sum(sv > tol * max(sv.max(), 1e-300)))
    if rank < n + p:
        raise DesignError(
            f"{_name(keys, 'integral')}: integral action on the {p} outputs needs "
            f"rank [[A, B], [C, 0]] = n + p = {n + p}, got {rank} (singular values "
            f"{np.array2string(sv, precision=4, separator=', ')}): the plant has a "
            f"transmission zero at s = 0, some constant output cannot be held"
        )
    A_a = np.block([[np.zeros((p, p)), -C], [np.zeros((n, p)), A]])
    B_a = np.vstack([np.zeros((p, m)), B])
    for a in (A_a, B_a, C):
        a.setflags(write=False)
    return IntegralAugmentation(A_aug=A_a, B_aug=B_a, C=C, n_integrators=p, rosenbrock_rank=rank)


def integral_weight(q_outputs, omega_i):
    """Integrator weights ``q_I = q omega_I^2`` that put the integral poles near ``-omega_I``.

    Parameters
    ----------
    q_outputs : array_like (p,)
        Surface weights of the integrated outputs (e.g. the attitude entries of ``Q``).
    omega_i : float > 0 [1/s]

    Returns
    -------
    ndarray (p,)
    """
    q = np.asarray(q_outputs, dtype=float)
    if not (math.isfinite(omega_i) and omega_i > 0):
        raise DesignError(f"omega_i must be > 0 and finite [1/s], got {omega_i!r}")
    return q * float(omega_i) ** 2


def design_smc_integral(A, B, C, *, Q_integral, Q, tol=DEFAULT_RANK_TOL, keys=None,
                        **kwargs) -> SmcDesign:
    """Unit vector SMC with integral action on the outputs ``y = C x``.

    The design of :func:`auvctl.design.smc.design_smc` on the augmented plant of
    :func:`integral_augmentation` with the surface weight ``diag(Q_integral, Q)``.
    Every array of the result is in the augmented coordinates ``[x_I; x]``
    (``S``, ``L``, ``M``, ``N``: ``k x (p + n)``); ``n_integrators = p``.
    The law acts on ``[x_I; x_hat - x_ref]``, ``x_I`` the integral of ``r - y_m``.

    Parameters
    ----------
    A, B, C : plant (``n x n``, ``n x m_u`` fins, ``p x n``)
    Q_integral : array_like (p,) or (p, p)
        Weight on the integrator states (diagonal when 1-D); see :func:`integral_weight`.
    Q : array_like (n, n)
        The plant-state weight of the plain design.
    **kwargs : passed to ``design_smc`` (allocation, rho, delta, phi_lambda, ...).
        ``feedforward`` keeps its meaning: ``F = -pinv(B_a) A_a`` acts on
        ``[0; x_ref]`` and equals ``[0, -pinv(B_v) A]``.
    """
    delta = kwargs.get("delta", DEFAULT_DELTA)
    if isinstance(delta, (int, float)) and not isinstance(delta, bool) and delta == 0:
        raise DesignError(f"{_name(keys, 'delta')} must be > 0 with integral action: the integration "
                          f"rate min(1, delta/||M e||) needs a boundary layer, got 0")
    aug = integral_augmentation(A, B, C, tol=tol, keys=keys)
    p = aug.n_integrators
    n = aug.A_aug.shape[0] - p
    qi = np.asarray(Q_integral, dtype=float)
    if qi.ndim == 1:
        if qi.size != p:
            raise DesignError(f"{_name(keys, 'Q_integral')} must have {p} values (one per output), "
                              f"got {qi.size}")
        if not np.all(np.isfinite(qi)) or np.any(qi <= 0):
            raise DesignError(f"{_name(keys, 'Q_integral')} must be > 0 and finite (an unweighted "
                              f"integrator is not driven to zero), got {qi.tolist()}")
        qi = np.diag(qi)
    qi = check_weight(qi, p, {"Q": _name(keys, "Q_integral")})
    if float(np.linalg.eigvalsh(qi).min()) <= 0:
        raise DesignError(f"{_name(keys, 'Q_integral')} must be positive definite")
    Qx = check_weight(Q, n, keys)
    Qa = np.block([[qi, np.zeros((p, n))], [np.zeros((n, p)), Qx]])
    try:
        d = design_smc(aug.A_aug, aug.B_aug, Q=Qa, tol=tol, keys=keys, **kwargs)
    except DesignError as exc:
        raise DesignError(f"integral action (augmented plant, {p} integrators): {exc}") from exc
    return replace(d, n_integrators=p)


def augmented_observer_loop(A, B, C, K_x, K_i, L_k):
    """Continuous loop of plant, Kalman estimator and integrators (``r = 0``).

    ``x' = A x + B u``, ``x_hat' = A x_hat + B u + L_k (C x - C x_hat)``,
    ``x_I' = -C x`` (the measured output), ``u = K_x x_hat + K_i x_I``. State
    ``[x; x_hat; x_I]``. By separation its eigenvalues are ``eig(A_a + B_a K_a)``
    and ``eig(A - L_k C)``. ``K_i`` with no columns: the plain loop ``[x; x_hat]``.
    """
    A, B, C, K_x, K_i, L_k = (np.asarray(M, dtype=float) for M in (A, B, C, K_x, K_i, L_k))
    n, p = A.shape[0], K_i.shape[1]
    Z = np.zeros
    big = np.block([[A, B @ K_x], [L_k @ C, A + B @ K_x - L_k @ C]])
    if p == 0:
        return big
    return np.block([
        [big, np.vstack([B @ K_i, B @ K_i])],
        [-C[:p], Z((p, n)), Z((p, p))]])


def sampled_observer_loop(Ad, Bd, C, M, K_x, K_i, dt):
    """The sampled loop the simulator runs (``r = 0``, no limits), as one matrix.

    Plant ``x+ = Ad x + Bd u`` (zero-order hold), current-form Kalman
    ``x_f = x_p + M (C x - C x_p)``, ``x_p+ = Ad x_f + Bd u``, forward-Euler
    integrator ``x_I+ = x_I - dt C x``, ``u = K_x x_f + K_i x_I``.
    State ``[x; x_p; x_I]``; stable iff all ``|eig| < 1``. ``K_i`` with no columns:
    the plain loop ``[x; x_p]``.
    """
    Ad, Bd, C, M, K_x, K_i = (np.asarray(X, dtype=float) for X in (Ad, Bd, C, M, K_x, K_i))
    n, p = Ad.shape[0], K_i.shape[1]
    # x_f = M C x + (I - M C) x_p
    Fx, Fp = M @ C, np.eye(n) - M @ C
    Ux, Up = K_x @ Fx, K_x @ Fp  # u in terms of x and x_p (plus K_i x_I)
    big = np.block([[Ad + Bd @ Ux, Bd @ Up], [Ad @ Fx + Bd @ Ux, Ad @ Fp + Bd @ Up]])
    if p == 0:
        return big
    return np.block([
        [big, np.vstack([Bd @ K_i, Bd @ K_i])],
        [-dt * C[:p], np.zeros((p, n)), np.eye(p)]])

