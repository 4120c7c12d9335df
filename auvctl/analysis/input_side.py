"""Input-side analysis of an output-feedback loop: disturbances at the plant input, slow tails, cancellations.

The loop is u = K(s) e + d, e = r - y (r = 0 here), with the plant

    x' = A x + B u + B_w w,   y = C x + D u,

d a disturbance added to the plant input (a fin bias) and w an exogenous input
(the water current). The output-side transfers S_o, T_o, K S_o do not show
everything: a slow stable plant pole that the controller cancels with a zero
is absent from r -> y and from r -> u, but stays in the closed loop and in the
transfer from a plant-input disturbance, S_o G = G S_i (Skogestad & Postlethwaite,
Multivariable Feedback Control, 2nd ed. 2005, section 4.7, internal stability;
Astrom & Murray, Feedback Systems, 2008, section 11.1, the "gang of four": a
load disturbance acts through P S, where cancelled process poles remain).

This module gives

- :func:`input_sensitivity`: singular values of S_i = (I + K G)^-1 and of S_o G
  over frequency, their peaks and low-frequency values
  (from :func:`auvctl.analysis.loops.input_loop_responses`);
- :func:`fin_group`: a fin group (rudder pair, stern planes) found from the fin
  names and the orientation of each fin's column of B, never from input indices;
- :func:`disturbance_loop` and :func:`constant_input_response`: the closed loop
  from (d, w) to y and its response to a constant input on a log-spaced time
  grid (python-control ``forced_response``, exact for a constant input), the
  attitude error at given horizons, the final value (DC gain) and the time after
  which the error stays inside a band;
- :func:`near_cancellations`: closed-loop poles that sit on an open-loop pole or
  are slow, AND are visible in a disturbance-to-output transfer, with the mode's
  share of the step response computed from spectral projectors (ordered Schur
  form and a Sylvester equation, Golub & Van Loan, Matrix Computations, 4th ed.
  2013, section 7.6.3, block diagonalisation), robust to the near-repeated poles
  that a cancellation produces;
- :func:`input_side`: all of it for one controller.

"Attitude error" is the attitude minus its reference, with the reference held at
zero: the deviation y that a disturbance causes.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import control
import numpy as np
import scipy.linalg as sla

from ..errors import ModelError
from .loops import input_loop_responses

__all__ = [
    "NEAR_POLE_REL_DISTANCE", "SLOW_TIME_CONSTANT_S", "VISIBLE_FRACTION", "SETTLE_BAND_RAD",
    "CLUSTER_REL_TOL", "DEFAULT_HORIZONS_S", "THRESHOLDS",
    "SensitivityResult", "input_sensitivity",
    "FinGroup", "fin_group",
    "disturbance_loop", "log_time_grid", "ConstantInputResponse", "constant_input_response",
    "time_within_band", "ModalAmplitude", "modal_step_amplitudes",
    "CancellationFlag", "near_cancellations",
    "InputSideResult", "input_side",
]

#: A closed-loop pole within 1 % (of its magnitude) of a plant pole has not been moved by
#: the feedback: the controller cancels it (a zero on it, which leaves it there to rounding,
#: 1e-11 relative in the default study) or nearly so. 1 % is far inside the
#: hydrodynamic-coefficient uncertainty (the campaign varies them by +/- 30 %), so the pole
#: is where the plant puts it, not where the design does; a pole the loop moved by a few
#: per cent (3.4 % for the SMC's -1.14 1/s against the plant's -1.10 1/s) is not caught.
NEAR_POLE_REL_DISTANCE = 0.01
#: A stable mode with a time constant above 20 s has not decayed to 1/e by the end of the
#: study's manoeuvre (ramps from 5 s to 20 s, 25 s scenarios): the simulation chapter
#: cannot see it, while a constant disturbance drives it to its full amplitude.
SLOW_TIME_CONSTANT_S = 20.0
#: A mode is visible in a disturbance transfer when its step-response amplitude is at
#: least 1 % of the sum of the amplitudes of all modes: below that it is lost among them.
VISIBLE_FRACTION = 0.01
#: Settling band of the attitude error [rad] (0.57 deg), for the time after which
#: the error stays within it.
SETTLE_BAND_RAD = 0.01
#: Closed-loop eigenvalues closer than this (relative) are one cluster: a cancellation
#: gives near-repeated poles whose individual eigenvectors are ill-conditioned.
CLUSTER_REL_TOL = 1e-3
#: Time horizons [s] at which the disturbance responses are reported: one beyond the
#: manoeuvre, one long enough for tails of slow modes.
DEFAULT_HORIZONS_S = (100.0, 3000.0)
#: Every threshold with its value, for the artifact and the report.
THRESHOLDS = {"near_pole_relative_distance": NEAR_POLE_REL_DISTANCE,
              "slow_time_constant_s": SLOW_TIME_CONSTANT_S,
              "visible_fraction": VISIBLE_FRACTION,
              "settle_band_rad": SETTLE_BAND_RAD,
              "cluster_relative_tolerance": CLUSTER_REL_TOL}


# ---------------------------------------------------------------------------------------
# frequency domain

@dataclass(frozen=True)
class SensitivityResult:
    """Singular values of S_i and S_o G over frequency.

    Attributes
    ----------
    omega : ndarray (nw,)  [rad/s]
    sigma_Si : ndarray (nw, nu)  singular values of S_i = (I + K G)^-1, descending
    sigma_SoG : ndarray (nw, min(ny, nu))  singular values of S_o G, descending
    Si_peak, SoG_peak : float  sup over the grid of sigma_max
    Si_peak_omega, SoG_peak_omega : float  [rad/s] where the peaks are
    Si_low, SoG_low : ndarray  singular values at the lowest grid frequency omega[0]
    """

    omega: np.ndarray
    sigma_Si: np.ndarray
    sigma_SoG: np.ndarray
    Si_peak: float
    Si_peak_omega: float
    SoG_peak: float
    SoG_peak_omega: float
    Si_low: np.ndarray
    SoG_low: np.ndarray


def input_sensitivity(G, K, omega) -> SensitivityResult:
    """Singular values, peaks and low-frequency values of S_i and S_o G.

    Parameters
    ----------
    G, K : control.StateSpace  plant (ny x nu) and controller (nu x ny), u = K (r - y)
    omega : array_like  frequency grid [rad/s], increasing

    Examples
    --------
    >>> import control, numpy as np
    >>> G = control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    >>> K = control.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[3.0]])
    >>> r = input_sensitivity(G, K, [1e-3, 1e3])
    >>> round(float(r.SoG_low[0]), 6)  # G(0) / (1 + K G(0)) = 1/4
    0.25
    """
    omega = np.asarray(omega, float)
    lr = input_loop_responses(G, K, omega)
    sSi = np.linalg.svd(lr.Si, compute_uv=False)
    sSoG = np.linalg.svd(lr.SoG, compute_uv=False)
    i, j = int(np.argmax(sSi[:, 0])), int(np.argmax(sSoG[:, 0]))
    return SensitivityResult(omega, sSi, sSoG, float(sSi[i, 0]), float(omega[i]), float(sSoG[j, 0]),
                             float(omega[j]), sSi[0].copy(), sSoG[0].copy())


# ---------------------------------------------------------------------------------------
# fin groups

@dataclass(frozen=True)
class FinGroup:
    """Fins deflected together as one disturbance direction.

    Attributes
    ----------
    name : str
    fins : tuple of str  input names of the fins in the group
    weights : ndarray (n_inputs,)  deflection of each plant input per unit group deflection
    rule : str  how the fins were found
    """

    name: str
    fins: tuple
    weights: np.ndarray
    rule: str


_GROUP_RULES = {
    "rudder": ("vertical tail fins: |v'| > |w'| and |r'| > |q'| per unit deflection (side force), the yaw "
               "acceleration opposite to the sway acceleration (the fin is aft); deflected together in the "
               "sense that pushes the vehicle to starboard (v' > 0)"),
    "elevator": ("horizontal tail fins (stern planes): |w'| > |v'| and |q'| > |r'| per unit deflection, the "
                 "pitch acceleration of the same sign as the heave acceleration (the fin is aft); deflected "
                 "together in the sense that pushes the vehicle down (w' > 0)"),
}


def fin_group(B, states: Sequence[str], inputs: Sequence[str], group="rudder") -> FinGroup:
    """The plant-input direction of a fin group of the linear model.

    Parameters
    ----------
    B : ndarray (n, n_inputs)  input matrix of the linear model
    states : sequence of str  state names (must contain v, w, q, r for a named group)
    inputs : sequence of str  input names; fins are the inputs named ``delta_<fin>``
    group : str or mapping
        ``"rudder"`` (vertical tail fins together), ``"elevator"`` (horizontal tail fins
        together), or an explicit mapping {fin name: weight} (with or without ``delta_``).

    Raises
    ------
    ModelError
        When a state the rule needs is missing, a fin of an explicit group is unknown, or
        no fin satisfies the rule.

    Examples
    --------
    >>> import numpy as np
    >>> B = np.array([[0.2, 0.0], [0.0, -0.1], [0.0, -0.2], [-0.2, 0.0]])  # rows v, w, q, r
    >>> fin_group(B, ["v", "w", "q", "r"], ["delta_top", "delta_port"]).fins
    ('delta_top',)
    """
    B = np.asarray(B, float)
    inputs = [str(u) for u in inputs]
    states = [str(s) for s in states]
    if isinstance(group, Mapping):
        weights = np.zeros(len(inputs))
        for fin, w in group.items():
            key = fin if fin in inputs else f"delta_{fin}"
            if key not in inputs:
                raise ModelError(f"fin group: fin {fin!r} is not an input of the linear model "
                                 f"(inputs: {', '.join(inputs)})")
            weights[inputs.index(key)] = float(w)
        fins = tuple(inputs[i] for i in np.flatnonzero(weights))
        return FinGroup("custom", fins, weights, "explicit fin weights")
    if group not in _GROUP_RULES:
        raise ModelError(f"fin group: expected one of {sorted(_GROUP_RULES)} or a mapping of fin weights, "
                         f"got {group!r}")
    missing = [s for s in ("v", "w", "q", "r") if s not in states]
    if missing:
        raise ModelError(f"fin group {group!r}: the linear model has no state {', '.join(missing)} "
                         f"(states: {', '.join(states)})")
    v, w, q, r = (B[states.index(s)] for s in ("v", "w", "q", "r"))
    weights = np.zeros(len(inputs))
    for j, name in enumerate(inputs):
        if not name.startswith("delta_"):
            continue
        if group == "rudder" and abs(v[j]) > abs(w[j]) and abs(r[j]) > abs(q[j]) and v[j] * r[j] < 0:
            weights[j] = np.sign(v[j])
        if group == "elevator" and abs(w[j]) > abs(v[j]) and abs(q[j]) > abs(r[j]) and w[j] * q[j] > 0:
            weights[j] = np.sign(w[j])
    if not np.any(weights):
        raise ModelError(f"fin group {group!r}: no fin of the linear model satisfies the rule "
                         f"({_GROUP_RULES[group]}); fins: "
                         f"{', '.join(u for u in inputs if u.startswith('delta_')) or 'none'}")
    fins = tuple(inputs[i] for i in np.flatnonzero(weights))
    return FinGroup(group, fins, weights, _GROUP_RULES[group])


# ---------------------------------------------------------------------------------------
# time domain

def disturbance_loop(G, K, B_w=None, D_w=None) -> control.StateSpace:
    """Closed loop from (d, w) to y: u = K(-y) + d, x' = A x + B u + B_w w, y = C x + D u + D_w w.

    Inputs are the nu plant-input disturbances d followed by the columns of ``B_w``;
    states are the plant's followed by the controller's (python-control ``feedback``).
    """
    A, B, C, D = (np.asarray(m, float) for m in control.ssdata(G))
    nu, ny = B.shape[1], C.shape[0]
    B_w = np.zeros((A.shape[0], 0)) if B_w is None else np.asarray(B_w, float).reshape(A.shape[0], -1)
    nw = B_w.shape[1]
    D_w = np.zeros((ny, nw)) if D_w is None else np.asarray(D_w, float).reshape(ny, nw)
    plant = control.ss(A, np.hstack([B, B_w]), C, np.hstack([D, D_w]))
    Ak, Bk, Ck, Dk = (np.asarray(m, float) for m in control.ssdata(K))
    # the controller drives only the plant inputs: [u; w] = [d; w] - [K; 0] y
    Kfb = control.ss(Ak, Bk, np.vstack([Ck, np.zeros((nw, Ak.shape[0]))]), np.vstack([Dk, np.zeros((nw, ny))]))
    return control.feedback(plant, Kfb)


def log_time_grid(t_end: float, t_first: float = 1e-2, points_per_segment: int = 61,
                  include: Sequence[float] = ()) -> np.ndarray:
    """A time grid from 0 to ``t_end`` that is uniform on [0, t_first] and on each decade after it.

    The segment ends are 0, t_first, 10 t_first, ..., the times in ``include`` and t_end,
    so those times are grid points; ``forced_response`` needs equal spacing, which holds
    inside each segment. Returns the segment ends; :func:`constant_input_response`
    fills each segment with ``points_per_segment`` points.
    """
    if not t_end > t_first > 0:
        raise ValueError(f"log_time_grid: expected t_end > t_first > 0, got t_end={t_end}, t_first={t_first}")
    ends = [0.0] + list(t_first * 10.0 ** np.arange(0, np.floor(np.log10(t_end / t_first)) + 1))
    ends += [float(t) for t in include if 0 < t < t_end] + [float(t_end)]
    ends = np.unique(np.round(ends, 12))
    return ends[ends <= t_end]


@dataclass(frozen=True)
class ConstantInputResponse:
    """Response of a closed loop to a constant input switched on at t = 0 (zero initial state).

    Attributes
    ----------
    t : ndarray (N,)  [s], log-spaced segments
    y : ndarray (N, ny)  output (attitude error [rad])
    input : ndarray (n_in,)  the constant input
    horizons : tuple of float  [s]
    at_horizons : ndarray (len(horizons), ny)  y at each horizon
    final_value : ndarray (ny,) or None  DC gain times the input (None when the loop is unstable)
    time_within_band_s : float  time after which max_i |y_i| stays within ``band`` (NaN if never
        within the grid, or if the final value is outside the band)
    band : float
    """

    t: np.ndarray
    y: np.ndarray
    input: np.ndarray
    horizons: tuple
    at_horizons: np.ndarray
    final_value: np.ndarray | None
    time_within_band_s: float
    band: float


def time_within_band(t, y, band: float, final_value=None) -> float:
    """Time after which max_i |y_i(t)| stays at or below ``band`` on the grid (0 if always; NaN if never).

    The crossing is interpolated linearly between the last grid point outside the band
    and the next. NaN when the last grid point is outside, or ``final_value`` is.
    """
    t = np.asarray(t, float)
    e = np.max(np.abs(np.asarray(y, float).reshape(len(t), -1)), axis=1)
    if final_value is not None and np.max(np.abs(final_value)) > band:
        return float("nan")
    outside = np.flatnonzero(e > band)
    if outside.size == 0:
        return 0.0
    k = int(outside[-1])
    if k == len(t) - 1:
        return float("nan")
    frac = (e[k] - band) / (e[k] - e[k + 1])
    return float(t[k] + frac * (t[k + 1] - t[k]))


def constant_input_response(sys, u, horizons: Sequence[float] = DEFAULT_HORIZONS_S, *, t_end=None,
                            t_first: float = 1e-2, points_per_segment: int = 61,
                            band: float = SETTLE_BAND_RAD) -> ConstantInputResponse:
    """Response of a continuous LTI system to the constant input ``u`` from a zero state.

    Simulated segment by segment with python-control ``forced_response`` (exact for a
    constant input: the matrix exponential of the system augmented by the input), each
    segment starting from the last state of the previous one.

    Parameters
    ----------
    sys : control.StateSpace  continuous time
    u : array_like (ninputs,)
    horizons : times [s] at which y is reported (grid points)
    t_end : float, optional  end of the grid (default: the largest horizon)
    band : float  settling band for :func:`time_within_band`
    """
    u = np.asarray(u, float).ravel()
    if u.size != sys.ninputs:
        raise ValueError(f"constant_input_response: expected {sys.ninputs} inputs, got {u.size}")
    horizons = tuple(float(h) for h in horizons)
    t_end = float(t_end if t_end is not None else max(horizons))
    ends = log_time_grid(t_end, t_first, points_per_segment, horizons)
    A, B, C, D = (np.asarray(m, float) for m in control.ssdata(sys))
    x = np.zeros(A.shape[0])
    ts, ys = [0.0], [D @ u]
    for a, b in zip(ends[:-1], ends[1:]):
        T = np.linspace(a, b, points_per_segment)
        r = control.forced_response(sys, T, np.tile(u[:, None], (1, T.size)), X0=x, return_x=True,
                                    squeeze=False)
        x = np.asarray(r.states)[:, -1]
        ts.extend(T[1:])
        ys.extend(np.asarray(r.outputs).reshape(C.shape[0], -1)[:, 1:].T)
    t, y = np.asarray(ts), np.asarray(ys)
    at = np.array([y[int(np.argmin(np.abs(t - h)))] for h in horizons])
    stable = A.shape[0] == 0 or bool(np.max(np.linalg.eigvals(A).real) < 0)
    final = (D - C @ np.linalg.solve(A, B)) @ u if stable and A.shape[0] else (D @ u if stable else None)
    return ConstantInputResponse(t, y, u, horizons, at, final, time_within_band(t, y, band, final), band)


# ---------------------------------------------------------------------------------------
# modes of the closed loop

@dataclass(frozen=True)
class ModalAmplitude:
    """One cluster of closed-loop eigenvalues (a conjugate pair and near-repeated ones together).

    Attributes
    ----------
    pole : complex  representative eigenvalue (imaginary part >= 0)
    multiplicity : int  eigenvalues in the cluster, its conjugates included
    amplitude : dict str -> ndarray (ny,)  y_c(0) = C A^-1 P_c b for each named input b: the
        mode's part of the step response is y_c(0) e^{A t} restricted to the cluster
        (for one simple pole: C v w^T b / lambda, the residue over the pole); inf for a
        cluster at the origin that the input reaches
    """

    pole: complex
    multiplicity: int
    amplitude: dict


def _clusters(lam, rel_tol):
    scale = max(1.0, float(np.max(np.abs(lam)))) if lam.size else 1.0
    used = np.zeros(lam.size, bool)
    out = []
    for i in np.lexsort((np.abs(lam), np.abs(lam.real))):  # slowest (smallest |Re|) first
        if used[i]:
            continue
        c = complex(lam[i].real, abs(lam[i].imag))
        tol = rel_tol * max(abs(c), 1e-12 * scale)
        members = (np.abs(lam - c) <= tol) | (np.abs(lam - np.conj(c)) <= tol)
        members |= np.arange(lam.size) == i
        used |= members
        out.append((c, tol))
    return out


def modal_step_amplitudes(sys, inputs: Mapping[str, np.ndarray], rel_tol: float = CLUSTER_REL_TOL):
    """Step-response amplitude of each eigenvalue cluster of ``sys`` for each named input vector.

    For a cluster with spectral projector P_c (ordered complex Schur form A = Q T Q^H with the
    cluster first, T11 Y - Y T22 = -T12, P_c = Q [I -Y; 0 0] Q^H), the step response of
    x' = A x + B u, y = C x + D u to a constant u is
    y(t) = y_inf + sum_c C A^-1 P_c e^{A t} B u, so the cluster starts at amplitude
    C A^-1 P_c B u and decays with its eigenvalues. Returns a list of :class:`ModalAmplitude`,
    slowest first.
    """
    A, B, C, _ = (np.asarray(m, float) for m in control.ssdata(sys))
    n = A.shape[0]
    lam = np.linalg.eigvals(A)
    scale = max(1.0, float(np.max(np.abs(lam)))) if n else 1.0
    out = []
    for c, tol in _clusters(lam, rel_tol):
        T, Q, k = sla.schur(A.astype(complex), output="complex",
                            sort=lambda z, c=c, tol=tol: bool(abs(z - c) <= tol or abs(z - np.conj(c)) <= tol))
        T11, T12, T22 = T[:k, :k], T[:k, k:], T[k:, k:]
        Y = sla.solve_sylvester(T11, -T22, -T12) if k < n else np.zeros((k, 0))
        Q1 = Q[:, :k]
        amp = {}
        for name, u in inputs.items():
            z = Q.conj().T @ (B @ np.asarray(u, float))
            p = z[:k] - Y @ z[k:]  # cluster coordinates of P_c b
            if abs(c) <= 1e-12 * scale:
                reach = np.abs(C @ Q1 @ p)
                amp[name] = np.where(reach > 1e-12 * max(1.0, np.max(np.abs(C))) * max(1e-300, np.linalg.norm(z)),
                                     np.inf, 0.0)
            else:
                amp[name] = np.real(C @ Q1 @ np.linalg.solve(T11, p))
        out.append(ModalAmplitude(c, int(k), amp))
    return out


@dataclass(frozen=True)
class CancellationFlag:
    """A closed-loop mode that the feedback left on an open-loop pole, or a slow one.

    Attributes
    ----------
    pole : complex  closed-loop eigenvalue (cluster representative, Im >= 0)
    multiplicity : int
    open_loop_pole : complex  nearest open-loop pole (plant or controller)
    open_loop_source : str  'plant' or 'controller'
    distance : float  |pole - open_loop_pole| [1/s]
    relative_distance : float  distance / max(|pole|, |open_loop_pole|)
    time_constant_s : float  1 / |Re pole| (inf for Re pole >= 0)
    near : bool  relative_distance <= the near threshold
    slow : bool  time_constant_s > the slow threshold
    fraction : dict str -> float  the mode's share of the step amplitude per named input
    amplitude : dict str -> list of float  the mode's step amplitude y_c(0) per input
    visible_in : tuple of str  inputs whose fraction reaches the visibility threshold
    """

    pole: complex
    multiplicity: int
    open_loop_pole: complex
    open_loop_source: str
    distance: float
    relative_distance: float
    time_constant_s: float
    near: bool
    slow: bool
    fraction: dict = field(default_factory=dict)
    amplitude: dict = field(default_factory=dict)
    visible_in: tuple = ()

    @property
    def flagged(self) -> bool:
        """(near or slow) and visible in at least one named transfer."""
        return (self.near or self.slow) and bool(self.visible_in)


def near_cancellations(sys, inputs: Mapping[str, np.ndarray], open_loop_poles: Mapping[str, Sequence[complex]], *,
                       near_rel: float = NEAR_POLE_REL_DISTANCE, slow_s: float = SLOW_TIME_CONSTANT_S,
                       visible: float = VISIBLE_FRACTION, rel_tol: float = CLUSTER_REL_TOL):
    """Closed-loop modes that are near an open-loop pole or slow, with their visibility per input.

    Parameters
    ----------
    sys : control.StateSpace  closed loop from the disturbance inputs to the output
    inputs : mapping name -> input vector of ``sys`` (e.g. the fin bias, the current)
    open_loop_poles : mapping source -> poles (e.g. {"plant": G.poles(), "controller": K.poles()})

    Returns
    -------
    list of CancellationFlag
        Every candidate (near or slow), slowest first; :attr:`CancellationFlag.flagged` says
        which are also visible. The visibility fraction of a mode for an input is
        max_i |y_c,i(0)| over the sum of that over all modes (inf amplitudes count as fraction 1).
    """
    modes = modal_step_amplitudes(sys, inputs, rel_tol)
    ol = [(complex(p), src) for src, ps in open_loop_poles.items() for p in np.atleast_1d(ps)]
    size = {name: np.array([float(np.max(np.abs(m.amplitude[name]))) if m.amplitude[name].size else 0.0
                            for m in modes]) for name in inputs}
    out = []
    for k, m in enumerate(modes):
        if ol:
            dist = [min(abs(m.pole - p), abs(m.pole - np.conj(p))) for p, _ in ol]
            j = int(np.argmin(dist))
            p_ol, src, d = ol[j][0], ol[j][1], float(dist[j])
            p_ol = complex(p_ol.real, abs(p_ol.imag))
            denom = max(abs(m.pole), abs(p_ol))
            rel = d / denom if denom > 0 else 0.0
        else:
            p_ol, src, d, rel = complex("nan"), "", float("inf"), float("inf")
        tau = 1.0 / abs(m.pole.real) if m.pole.real < 0 else float("inf")
        near, slow = rel <= near_rel, tau > slow_s
        if not (near or slow):
            continue
        frac = {}
        for name, s in size.items():
            if np.isinf(s[k]):
                frac[name] = 1.0
            else:
                total = float(np.sum(s[np.isfinite(s)]))
                frac[name] = float(s[k] / total) if total > 0 and not np.any(np.isinf(s)) else 0.0
        vis = tuple(name for name, f in frac.items() if f >= visible)
        out.append(CancellationFlag(m.pole, m.multiplicity, p_ol, src, d, float(rel), float(tau), bool(near),
                                    bool(slow), frac, {n: [float(a) for a in m.amplitude[n]] for n in inputs}, vis))
    return out


# ---------------------------------------------------------------------------------------
# everything for one controller

@dataclass(frozen=True)
class InputSideResult:
    """Input-side analysis of one loop.

    Attributes
    ----------
    sensitivity : SensitivityResult
    fin_bias, current : ConstantInputResponse or None  (None when the loop is unstable)
    candidates : tuple of CancellationFlag  modes near a plant pole or slow, visible or not
    near_cancellations : tuple of CancellationFlag  the candidates visible in the fin-bias or
        current transfer
    slow_tail : bool  a flagged mode has a time constant above the slow threshold
    stable : bool
    dc_SoG_sigma : ndarray or None  singular values of S_o G(0) (the closed loop's DC gain from
        the plant input to the output; None when unstable): the frequency grid's lowest
        point may lie above a slow closed-loop pole
    """

    sensitivity: SensitivityResult
    fin_bias: ConstantInputResponse | None
    current: ConstantInputResponse | None
    candidates: tuple
    near_cancellations: tuple
    slow_tail: bool
    stable: bool
    dc_SoG_sigma: np.ndarray | None = None


def input_side(G, K, omega, fin_bias, B_current, current, horizons: Sequence[float] = DEFAULT_HORIZONS_S
               ) -> InputSideResult:
    """S_i and S_o G, the constant fin-bias and current responses, and the near-cancellation flags.

    Parameters
    ----------
    G, K : control.StateSpace  plant and controller, u = K (r - y)
    omega : frequency grid [rad/s]
    fin_bias : ndarray (nu,)  constant plant-input disturbance [rad] (e.g. FinGroup.weights * angle)
    B_current : ndarray (n, nc)  input matrix of the current on the plant's states
    current : ndarray (nc,)  constant current [m/s]
    horizons : report times [s]
    """
    sens = input_sensitivity(G, K, omega)
    cl = disturbance_loop(G, K, B_current)
    nu = G.ninputs
    u_bias = np.concatenate([np.asarray(fin_bias, float), np.zeros(np.shape(B_current)[1])])
    u_cur = np.concatenate([np.zeros(nu), np.asarray(current, float)])
    stable = bool(np.max(cl.poles().real) < 0) if cl.nstates else True
    bias_r = constant_input_response(cl, u_bias, horizons) if stable else None
    cur_r = constant_input_response(cl, u_cur, horizons) if stable else None
    # cancellations are of plant poles: a closed-loop pole on a controller pole is the
    # controller's own mode (an observer's, a D-scale's), not a plant mode left uncontrolled
    cands = tuple(near_cancellations(cl, {"fin_bias": u_bias, "current": u_cur}, {"plant": G.poles()}))
    flags = tuple(c for c in cands if c.flagged)
    dc = None
    if stable:
        A, B, C, D = (np.asarray(m, float) for m in control.ssdata(cl))
        dc = np.linalg.svd((D - C @ np.linalg.solve(A, B))[:, :nu], compute_uv=False)
    return InputSideResult(sens, bias_r, cur_r, cands, flags, any(c.slow for c in flags), stable, dc)
