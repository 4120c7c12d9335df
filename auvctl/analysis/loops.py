"""Closed-loop analysis of an output-feedback loop: u = K(s) e, e = r - y, y = G(s) u.

- Output sensitivity S_o = (I + G K)^-1, complementary sensitivity T_o = G K S_o,
  control sensitivity K S_o (the study's M_o), their singular values over frequency;
- closed-loop poles of the interconnection (python-control ``feedback``);
- loop-at-a-time margins at the plant output: loop i broken with the others
  closed; classical gain and phase margins (python-control ``stability_margins`` on
  the loop's frequency response over a dense grid, interpolated)
  and the balanced (symmetric, sigma = 0) disk margin
  alpha_i = 2 / ||S_i - T_i||_inf of that SISO loop (Seiler, Packard & Gahinet,
  "An introduction to disk margins", IEEE Control Systems 2020), with the gain
  and phase variations it guarantees: gain in [(2 - a)/(2 + a), (2 + a)/(2 - a)],
  phase +/- 2 atan(a / 2);
- input-side responses (loop broken at the plant input): input sensitivity
  S_i = (I + K G)^-1, complementary input sensitivity T_i = K G S_i and S_o G = G S_i,
  the transfer from a disturbance added to the plant input (the fins) to the plant
  output (Skogestad & Postlethwaite, Multivariable Feedback Control, 2nd ed. 2005,
  section 3.2: S_o G = G S_i, K S_o = S_i K);
- the multivariable (simultaneous, all output channels) balanced disk margin
  alpha = 2 / sup_w mu(S_o - T_o) with a diagonal complex block structure,
  reported from the mu upper bound (a guaranteed lower bound on the margin) and
  the mu lower bound (an upper bound on it).
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from .blocks import BlockStructure
from .mu import mu_frequency_response

__all__ = ["LoopResponses", "loop_responses", "InputLoopResponses", "input_loop_responses",
           "closed_loop_poles", "loop_margins", "disk_margin_from_sensitivity", "multivariable_disk_margin",
           "LoopMargin"]


def _response(sys, omega):
    """(nw, ny, nu) frequency response of a StateSpace."""
    A, B, C, D = (np.asarray(m, float) for m in control.ssdata(sys))
    n = A.shape[0]
    if n == 0:
        return np.broadcast_to(D, (len(omega),) + D.shape).astype(complex)
    jw = 1j * np.asarray(omega)[:, None, None]
    X = np.linalg.solve(jw * np.eye(n)[None] - A[None], np.broadcast_to(B, (len(omega),) + B.shape))
    return C[None] @ X + D[None]


@dataclass(frozen=True)
class LoopResponses:
    """Frequency responses of the loop (arrays (nw, ., .)) and their singular values."""

    omega: np.ndarray
    S: np.ndarray
    T: np.ndarray
    KS: np.ndarray
    L: np.ndarray

    @staticmethod
    def sigma(M):
        return np.linalg.svd(M, compute_uv=False)


def loop_responses(G, K, omega) -> LoopResponses:
    Gw = _response(G, omega)
    Kw = _response(K, omega)
    L = Gw @ Kw
    eye = np.eye(L.shape[1])[None]
    S = np.linalg.inv(eye + L)
    T = L @ S
    KS = Kw @ S
    return LoopResponses(np.asarray(omega), S, T, KS, L)


@dataclass(frozen=True)
class InputLoopResponses:
    """Frequency responses of the loop broken at the plant input (arrays (nw, ., .)).

    Attributes
    ----------
    omega : ndarray (nw,)  [rad/s]
    Si : ndarray (nw, nu, nu)  input sensitivity (I + K G)^-1
    Ti : ndarray (nw, nu, nu)  complementary input sensitivity K G (I + K G)^-1
    SoG : ndarray (nw, ny, nu)  S_o G = G S_i, plant-input disturbance to plant output
    Li : ndarray (nw, nu, nu)  input loop transfer K G
    """

    omega: np.ndarray
    Si: np.ndarray
    Ti: np.ndarray
    SoG: np.ndarray
    Li: np.ndarray


def input_loop_responses(G, K, omega) -> InputLoopResponses:
    """S_i, T_i and S_o G of the loop u = K e, e = r - y, y = G u over ``omega``.

    Evaluated with the same batched state-space solve as :func:`loop_responses`.

    Examples
    --------
    >>> import control, numpy as np
    >>> G = control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    >>> K = control.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[3.0]])
    >>> r = input_loop_responses(G, K, [0.0])
    >>> float(r.Si[0, 0, 0].real), float(r.SoG[0, 0, 0].real)  # 1/(1 + 3), 1/(1 + 3)
    (0.25, 0.25)
    """
    Gw = _response(G, omega)
    Kw = _response(K, omega)
    Li = Kw @ Gw
    eye = np.eye(Li.shape[1])[None]
    Si = np.linalg.inv(eye + Li)
    return InputLoopResponses(np.asarray(omega), Si, Li @ Si, Gw @ Si, Li)


def closed_loop_poles(G, K):
    """Poles of the loop u = K e, e = r - y (negative feedback of G K)."""
    cl = control.feedback(G * K, np.eye(G.noutputs))
    return np.sort_complex(cl.poles())


@dataclass(frozen=True)
class LoopMargin:
    """Margins of one output loop, broken with the other loops closed.

    gain_margin: factor (inf if none), gain_margin_frequency [rad/s], phase_margin [deg],
    phase_margin_frequency [rad/s], disk_margin alpha, disk_gain_range (low, high)
    factors, disk_phase_margin [deg].
    """

    output: str
    gain_margin: float
    gain_margin_frequency: float
    phase_margin: float
    phase_margin_frequency: float
    disk_margin: float
    disk_gain_range: tuple
    disk_phase_margin: float


def disk_margin_from_sensitivity(S, T):
    """Balanced disk margin 2 / max |S - T| of a SISO loop from sampled S, T."""
    peak = float(np.max(np.abs(np.asarray(S) - np.asarray(T))))
    return 2.0 / peak if peak > 0 else np.inf


def _disk_ranges(alpha):
    if not np.isfinite(alpha):
        return (0.0, np.inf), 90.0
    if alpha >= 2.0:
        return (0.0, np.inf), float(np.degrees(2 * np.arctan(alpha / 2)))
    return ((2 - alpha) / (2 + alpha), (2 + alpha) / (2 - alpha)), float(np.degrees(2 * np.arctan(alpha / 2)))


def loop_margins(G, K, omega, output_names=None) -> list[LoopMargin]:
    """Loop-at-a-time margins at the plant outputs."""
    ny = G.noutputs
    names = output_names or [f"y{i}" for i in range(ny)]
    out = []
    for i in range(ny):
        # loop i broken at the output: L_i(s) from the broken signal back to itself, with
        # the other loops closed: y = G K e; close every channel except i.
        Lfull = G * K
        others = [j for j in range(ny) if j != i]
        if others:
            # feedback on the other channels only
            Fb = np.zeros((ny, ny))
            for j in others:
                Fb[j, j] = 1.0
            closed = control.feedback(Lfull, Fb)
            Li = closed[i, i]
        else:
            Li = Lfull
        Lw = _response(Li, omega)[:, 0, 0]
        # margins from the frequency response on a dense grid: the polynomial method of
        # stability_margins overflows for high-order loops (42-state mu controllers)
        dense = np.geomspace(omega[0], omega[-1], max(4000, 10 * len(omega)))
        frd = control.frd(_response(Li, dense)[:, 0, 0], dense)
        gm, pm, _, wg, wp, _ = control.stability_margins(frd)
        S = 1.0 / (1.0 + Lw)
        T = Lw * S
        alpha = disk_margin_from_sensitivity(S, T)
        gr, pdm = _disk_ranges(alpha)
        out.append(LoopMargin(names[i], float(gm), float(wg), float(pm), float(wp), float(alpha), gr, pdm))
    return out


def multivariable_disk_margin(G, K, omega):
    """Simultaneous balanced disk margin at all outputs from mu(S_o - T_o) (diagonal complex blocks).

    Returns dict with alpha_guaranteed (from the mu upper bound: the loop tolerates
    every simultaneous disk perturbation smaller than this), alpha_lower_bound_mu
    (from the mu lower bound: a destabilising perturbation of this size exists),
    and the mu response.
    """
    ny = G.noutputs
    lr = loop_responses(G, K, omega)
    M = 0.5 * (lr.S - lr.T)
    bs = BlockStructure.from_matlab([[1, 1]] * ny)
    resp = mu_frequency_response(M, omega, bs, refine=False)
    return {
        "alpha_guaranteed": 1.0 / resp.peak_upper if resp.peak_upper > 0 else np.inf,
        "alpha_destabilising": 1.0 / resp.peak_lower if resp.peak_lower > 0 else np.inf,
        "mu_upper_peak": resp.peak_upper, "mu_lower_peak": resp.peak_lower,
        "peak_frequency": resp.peak_upper_omega,
    }
