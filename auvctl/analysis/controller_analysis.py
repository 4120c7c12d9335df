"""The closed-loop analysis of one controller on the linear attitude model (method.md section 4).

What the ``analyze`` stage reports per controller, computed here once and returned as a frozen
:class:`ControllerAnalysis`: closed-loop poles; singular values of S_o, T_o and K S_o; nominal
performance sup sigma_max(W_perf S_o) and robust stability sup sigma_max(W_unc K S_o), with
W_perf = 1/|bound_S| and W_unc = 1/|bound_KS| (:func:`weighted_peak`; for the single full
ny x nu additive uncertainty block the second is exact mu, Skogestad & Postlethwaite,
Multivariable Feedback Control, 2nd ed. 2005, section 8.5); robust performance mu of F_l(P, K)
for the [uncertainty, performance] block structure, upper and lower bound; loop-at-a-time and
multivariable disk margins (:mod:`auvctl.analysis.loops`); the input side
(:mod:`auvctl.analysis.input_side`).

Also the controllers' LTI forms the analysis needs: the attitude plant G of a ``linearize``
record (:func:`attitude_plant`), the small-signal equivalent of the sliding mode controller
(:func:`smc_equivalent_controller`) and the current's input matrix (:func:`current_input_matrix`).
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from ..errors import ArtifactError
from ..linearize import reduce
from ..records import LinearizeRecord, SmcLinearRecord
from . import input_side as inside
from .loops import LoopMargin, closed_loop_poles, loop_margins, loop_responses, multivariable_disk_margin
from .mu import MuResponse, mu_frequency_response

__all__ = ["attitude_plant", "smc_equivalent_controller", "current_input_matrix", "CURRENT_NAMES", "WeightedPeak",
           "weighted_peak", "robust_performance_mu", "ControllerAnalysis", "analyse_controller"]

#: The current components of the linear model's full inputs, body frame [m/s].
CURRENT_NAMES = ("uc", "vc", "wc")


def attitude_plant(lin: LinearizeRecord) -> control.StateSpace:
    """The attitude model G of a ``linearize`` record, with its named signals."""
    return control.ss(lin.A, lin.B, lin.C, lin.D, **lin.plant_signals(), name="G")


def smc_equivalent_controller(z: SmcLinearRecord | dict) -> control.StateSpace:
    """Small-signal LTI equivalent of the SMC + continuous Kalman estimator (u = K(s)(r - y)).

    Inside the boundary layer the law is u = K_a [x_I; x_hat] with
    K_a = T_alloc (L + (rho/delta) N) (regulation, x_ref = 0). Without integral action
    (``n_integrators`` = 0) the controller state is z = -x_hat:
    z' = (A + B K_x - L_k C) z + L_k e, u = -K_x z. With integral action the
    integrators x_I' = r - y = e of the design join it, state [z; x_I]:
    z' = (A + B K_x - L_k C) z - B K_i x_I + L_k e, x_I' = e, u = -K_x z + K_i x_I,
    so the controller has p poles at s = 0 and the loop's S_o(0) = 0.
    """
    r = z if isinstance(z, SmcLinearRecord) else SmcLinearRecord.from_npz(z)
    A, B, C = r.A, r.B, r.C
    delta, rho = r.delta, r.rho
    gain = r.L + (rho / delta) * r.N if delta > 0 else r.L
    Ka = r.T_alloc @ gain
    ni = r.n_integrators
    Ki, Kx = Ka[:, :ni], Ka[:, ni:]
    Lk = r.est_L
    n, p = A.shape[0], C.shape[0]
    Ak = np.block([[A + B @ Kx - Lk @ C, -B @ Ki], [np.zeros((ni, n)), np.zeros((ni, ni))]])
    Bk = np.vstack([Lk, np.eye(ni, p)])
    Ck = np.hstack([-Kx, Ki])
    return control.ss(Ak, Bk, Ck, np.zeros((Kx.shape[0], p)), name="K_smc")


def current_input_matrix(lin: LinearizeRecord | dict, path="linearize.npz"):
    """Columns of the current components of the attitude model, from the stored 12-state Jacobians.

    The linearize artifact stores the full B_full (12 x (n_fins + 12)) but reduces only the fin
    columns; the current columns are reduced here the same way (``auvctl.linearize.reduce``:
    the rows of the kept states; exact because no kept state depends on a dropped one, which
    linearize records as ``dropped_state_coupling``). ``lin``: the artifact's record, or its
    arrays (read through :class:`LinearizeRecord`, which names ``path`` and a missing array).
    """
    z = lin if isinstance(lin, LinearizeRecord) else LinearizeRecord.from_npz(lin, path)
    inputs = list(z.full_inputs)
    absent = [c for c in CURRENT_NAMES if c not in inputs]
    if absent:
        raise ArtifactError(f"{path}: full_inputs: expected the current components {', '.join(CURRENT_NAMES)}, "
                            f"got {', '.join(inputs)}")
    red = reduce(z.A_full, z.B_full, list(z.full_states), inputs, list(z.states), list(CURRENT_NAMES),
                 list(z.outputs))
    return red.B


@dataclass(frozen=True)
class WeightedPeak:
    """sup over the grid of sigma_max(M(j w)) / |bound(j w)|: its value and where it is reached [rad/s]."""

    value: float
    frequency: float


def weighted_peak(omega, sigma_max, bound) -> WeightedPeak:
    """The peak of ``sigma_max / bound`` on the grid ``omega`` (the one definition of NP and RS).

    Examples
    --------
    >>> weighted_peak([1.0, 2.0, 3.0], [0.5, 2.0, 1.0], [1.0, 4.0, 0.5])
    WeightedPeak(value=2.0, frequency=3.0)
    """
    v = np.asarray(sigma_max, float) * (1.0 / np.asarray(bound, float))
    k = int(np.argmax(v))
    return WeightedPeak(float(v[k]), float(np.asarray(omega, float)[k]))


def robust_performance_mu(P, K, omega) -> MuResponse:
    """mu (upper and lower bound, peaks refined) of F_l(P, K) for P's [uncertainty, performance] block structure
    on ``omega`` [rad/s]; the loop must be stable (the caller checks)."""
    N = P.closed_loop(K)
    return mu_frequency_response(control.ss(N.A, N.B, N.C, N.D), omega, P.blocks, refine=True)


def _sv(M):
    s = np.linalg.svd(M, compute_uv=False)
    return np.column_stack([s[:, 0], s[:, -1]])


@dataclass(frozen=True)
class ControllerAnalysis:
    """The analysis of one controller K on the plant G (see the module docstring).

    Attributes
    ----------
    order : int  controller states
    poles : ndarray  closed-loop poles [1/s], sorted
    stable : bool  all poles in the open left half-plane
    sigma_S, sigma_T, sigma_KS : ndarray (nw, 2)  largest and smallest singular value per frequency
    nominal_performance : WeightedPeak  sup sigma_max(S_o) / |bound_S|
    robust_stability : WeightedPeak  sup sigma_max(K S_o) / |bound_KS|
    robust_performance : MuResponse or None  mu of F_l(P, K) (None: unstable loop)
    margins : tuple of LoopMargin  loop at a time, per output
    mimo : dict or None  :func:`auvctl.analysis.loops.multivariable_disk_margin` (None: not computed)
    input_side : InputSideResult or None  (None: not asked for)
    """

    order: int
    poles: np.ndarray
    stable: bool
    sigma_S: np.ndarray
    sigma_T: np.ndarray
    sigma_KS: np.ndarray
    nominal_performance: WeightedPeak
    robust_stability: WeightedPeak
    robust_performance: MuResponse | None
    margins: tuple[LoopMargin, ...]
    mimo: dict | None
    input_side: inside.InputSideResult | None

    @property
    def max_real_pole(self) -> float:
        return float(np.max(self.poles.real))


def analyse_controller(G, K, omega, bound_S, bound_KS, P, outputs, fin_bias=None, B_current=None, current=None, *,
                       margins_if_unstable: bool = True) -> ControllerAnalysis:
    """Analyse u = K(s)(r - y) on G over ``omega`` [rad/s].

    Parameters
    ----------
    G, K : control.StateSpace
    omega : ndarray  frequency grid [rad/s]
    bound_S, bound_KS : ndarray  |bound| of S_o and of K S_o on ``omega``
    P : generalized plant with ``closed_loop(K)`` and ``blocks`` (robust performance)
    outputs : list of str  output names (for the margins)
    fin_bias, B_current, current : the input-side disturbances (:func:`auvctl.analysis.input_side.input_side`);
        None: no input-side analysis (``input_side`` None; the gain schedule's design grid)
    margins_if_unstable : compute the margins of an unstable loop too (the analysis does, to show them; the
        gain schedule's grid does not: they mean nothing there and cost time; ``margins`` () and ``mimo`` None)
    """
    poles = closed_loop_poles(G, K)
    lr = loop_responses(G, K, omega)
    sS, sT, sKS = _sv(lr.S), _sv(lr.T), _sv(lr.KS)
    stable = bool(np.max(poles.real) < 0)
    rp = robust_performance_mu(P, K, omega) if stable else None
    return ControllerAnalysis(
        order=int(K.nstates), poles=poles, stable=stable, sigma_S=sS, sigma_T=sT, sigma_KS=sKS,
        nominal_performance=weighted_peak(omega, sS[:, 0], bound_S),
        robust_stability=weighted_peak(omega, sKS[:, 0], bound_KS),
        robust_performance=rp,
        margins=tuple(loop_margins(G, K, omega, outputs)) if stable or margins_if_unstable else (),
        mimo=multivariable_disk_margin(G, K, omega) if stable or margins_if_unstable else None,
        input_side=None if fin_bias is None else inside.input_side(G, K, omega, fin_bias, B_current,
                                                                   np.asarray(current, float)))
