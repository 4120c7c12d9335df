"""Closed-loop analysis of an output-feedback loop: u = K(s) e, e = r - y, y = G(s) u.

- Output sensitivity S_o = (I + G K)^-1, complementary sensitivity T_o = G K S_o,
  control sensitivity K S_o (the study's M_o), their singular values over frequency;
- closed-loop poles of the interconnection (python-control ``feedback``);
- loop-at-a-time margins at the plant output: loop i broken with the others
  closed; classical gain and phase margins at the exact crossover frequencies of the
  loop's state-space model (:func:`crossover_frequencies`: imaginary-axis zeros of
  L(s) L(-s) - 1 and of L(s) - L(-s), each polished by root finding on L(jw), plus the
  sign changes of the sampled response), with python-control ``stability_margins``'s
  choice among several crossings; and the balanced (symmetric, sigma = 0) disk margin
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
import scipy.linalg
from scipy.optimize import brentq

from ..freqresp import ss_response
from .blocks import BlockStructure
from .mu import mu_frequency_response

__all__ = ["LoopResponses", "loop_responses", "InputLoopResponses", "input_loop_responses",
           "closed_loop_poles", "loop_margins", "disk_margin_from_sensitivity", "multivariable_disk_margin",
           "LoopMargin", "Crossovers", "crossover_frequencies", "classical_margins"]


def _response(sys, omega):
    """(nw, ny, nu) frequency response of a StateSpace (:func:`auvctl.freqresp.ss_response`)."""
    return ss_response(*control.ssdata(sys), omega)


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


@dataclass(frozen=True)
class Crossovers:
    """Crossover frequencies of a SISO loop L(s) inside a band [rad/s], sorted.

    gain: |L(jw)| = 1; phase: L(jw) real and negative (phase -180 deg mod 360),
    the frequencies python-control calls wgc and wpc.
    """

    gain: np.ndarray
    phase: np.ndarray


def _siso_response(A, B, C, D, w):
    """L(jw) of a SISO state-space model, batched over ``w`` (nw,) (:func:`auvctl.freqresp.ss_response`)."""
    return ss_response(A, B, C, D, np.atleast_1d(np.asarray(w, float)))[:, 0, 0]


def _imaginary_zeros(A, B, C, D, lo, hi, rtol=1e-6):
    """w in [lo, hi] where the SISO (A, B, C, D) has a zero s = j w (candidates, unpolished).

    The invariant zeros are the finite generalized eigenvalues of the Rosenbrock pencil
    ([[A, B], [C, D]], diag(I, 0)) (Emami-Naeini & Van Dooren, Automatica 18(4) 1982);
    those within ``rtol`` |s| of the imaginary axis are kept.
    """
    n = A.shape[0]
    if n == 0:
        return np.zeros(0)
    M = np.block([[A, B], [C, D]])
    Nm = np.zeros_like(M)
    Nm[:n, :n] = np.eye(n)
    with np.errstate(all="ignore"):
        z = scipy.linalg.eigvals(M, Nm)
    z = z[np.isfinite(z)]
    w = np.abs(z.imag)
    keep = (np.abs(z.real) <= rtol * np.abs(z)) & (w >= lo) & (w <= hi)
    return np.unique(w[keep])


def _polish(f, w0, lo, hi):
    """Root of ``f`` near ``w0`` by Brent's method on the smallest sign-changing bracket."""
    f0 = f(w0)
    if f0 == 0.0:
        return w0
    for rel in (1e-10, 1e-8, 1e-6, 1e-4, 1e-2):
        a, b = max(w0 * (1 - rel), lo), min(w0 * (1 + rel), hi)
        fa, fb = f(a), f(b)
        if fa == 0.0:
            return a
        if np.sign(fa) != np.sign(fb):
            return brentq(f, a, b, xtol=1e-14 * w0, rtol=4 * np.finfo(float).eps)
    return None


def _dedupe(w, rtol=1e-7):
    w = np.sort(np.asarray(w, float))
    if w.size == 0:
        return w
    keep = np.concatenate([[True], np.diff(w) > rtol * w[1:]])
    return w[keep]


def crossover_frequencies(L, lo, hi, omega=None, tol=1e-8) -> Crossovers:
    """Exact gain and phase crossover frequencies of a SISO state-space loop in [lo, hi] rad/s.

    Candidates: (i) the imaginary-axis zeros of L(s) L(-s) - 1 (|L(jw)|^2 = 1) and of
    L(s) - L(-s) (= 2j Im L(jw) on the axis), from the generalized eigenvalues of their
    Rosenbrock pencils; (ii) the sign changes of log|L| and Im L between the points of
    ``omega`` (a safeguard for ill-conditioned zeros). Each candidate is polished by
    Brent's method on the exact L(jw) (a batched solve of the state-space model, no
    interpolation) and kept when the residual (| |L| - 1 |, resp. |Im L| / |L|) is below
    ``tol``; phase crossovers keep only Re L(jw) < 0.

    Parameters
    ----------
    L : control.StateSpace (SISO)
    lo, hi : float
        Band searched [rad/s], 0 < lo < hi.
    omega : array_like, optional
        Sampled frequencies [rad/s] inside the band for the sign-change safeguard.
    tol : float
        Residual accepted at a crossover.

    Examples
    --------
    >>> import control
    >>> L = control.ss(control.tf([2.0], [1.0, 3.0, 2.0, 0.0]))   # 2 / (s (s + 1) (s + 2))
    >>> c = crossover_frequencies(L, 1e-3, 1e3)
    >>> round(float(c.phase[0]) ** 2, 12)   # Im L(jw) = 0 at w^2 = 2
    2.0
    """
    A, B, C, D = (np.asarray(m, float) for m in control.ssdata(L))
    if B.shape[1] != 1 or C.shape[0] != 1:
        raise ValueError(f"crossover_frequencies needs a SISO loop, got {C.shape[0]} x {B.shape[1]}")
    n = A.shape[0]
    resp = lambda w: _siso_response(A, B, C, D, w)  # noqa: E731
    # L(-s) = (-A, B, -C, D). Phi = L(s) L(-s) - 1: the series L(-s) -> L(s) minus 1
    Ap = np.block([[A, -B @ C], [np.zeros((n, n)), -A]])
    Bp = np.vstack([B * D[0, 0], B])
    Cp = np.hstack([C, -D[0, 0] * C])
    Dp = D * D - 1.0
    # Psi = L(s) - L(-s)
    Aq = np.block([[A, np.zeros((n, n))], [np.zeros((n, n)), -A]])
    Bq, Cq, Dq = np.vstack([B, B]), np.hstack([C, C]), np.zeros((1, 1))

    def fg(w):
        return float(np.log(np.abs(resp(w)[0])))

    def fp(w):
        v = resp(w)[0]
        return float(v.imag / max(abs(v), 1e-300))

    out = []
    for f, zeros, kind in ((fg, _imaginary_zeros(Ap, Bp, Cp, Dp, lo, hi), "gain"),
                           (fp, _imaginary_zeros(Aq, Bq, Cq, Dq, lo, hi), "phase")):
        found = []
        for w0 in zeros:
            w = _polish(f, float(w0), lo, hi)
            if w is not None:
                found.append(w)
        if omega is not None:
            ws = np.asarray(omega, float)
            ws = ws[(ws >= lo) & (ws <= hi)]
            if ws.size > 1:
                Lw = resp(ws)
                g = np.log(np.abs(Lw)) if kind == "gain" else Lw.imag
                for k in np.flatnonzero(np.sign(g[:-1]) * np.sign(g[1:]) < 0):
                    found.append(brentq(f, ws[k], ws[k + 1], xtol=1e-14 * ws[k], rtol=4 * np.finfo(float).eps))
        w = _dedupe(found)
        if w.size:
            Lw = resp(w)
            res = np.abs(np.abs(Lw) - 1.0) if kind == "gain" else np.abs(Lw.imag) / np.maximum(np.abs(Lw), 1e-300)
            keep = res <= tol
            if kind == "phase":
                keep &= Lw.real < 0
            w = w[keep]
        out.append(w)
    return Crossovers(gain=out[0], phase=out[1])


def classical_margins(L, lo, hi, omega=None):
    """(gm, pm [deg], wpc, wgc [rad/s]) of a SISO loop from its exact crossovers in [lo, hi].

    As python-control ``stability_margins``: gm = 1 / |L(j wpc)| at the phase crossover whose
    |log gm| is smallest, pm = angle(L(j wgc)) mod 360 - 180 at the gain crossover whose |pm|
    is smallest; inf (and frequency nan) when there is no such crossover in the band.
    """
    A, B, C, D = (np.asarray(m, float) for m in control.ssdata(L))
    c = crossover_frequencies(L, lo, hi, omega)
    gm, wpc, pm, wgc = np.inf, np.nan, np.inf, np.nan
    if c.phase.size:
        with np.errstate(divide="ignore"):
            g = 1.0 / np.abs(_siso_response(A, B, C, D, c.phase))
        if not np.all(np.isinf(g)):
            k = int(np.argmin(np.abs(np.log(g))))
            gm, wpc = float(g[k]), float(c.phase[k])
    if c.gain.size:
        p = np.remainder(np.angle(_siso_response(A, B, C, D, c.gain), deg=True), 360.0) - 180.0
        k = int(np.argmin(np.abs(p)))
        pm, wgc = float(p[k]), float(c.gain[k])
    return gm, pm, wpc, wgc


def loop_margins(G, K, omega, output_names=None) -> list[LoopMargin]:
    """Loop-at-a-time margins at the plant outputs.

    Classical margins at the exact crossovers inside [omega[0], omega[-1]]
    (:func:`classical_margins`); the disk margin from ``omega``'s samples.
    """
    ny = G.noutputs
    names = output_names or [f"y{i}" for i in range(ny)]
    omega = np.asarray(omega, float)
    out = []
    Lfull = G * K
    for i in range(ny):
        # loop i broken at the output: L_i(s) from the broken signal back to itself, with
        # the other loops closed: y = G K e; close every channel except i.
        others = [j for j in range(ny) if j != i]
        if others:
            Fb = np.zeros((ny, ny))
            for j in others:
                Fb[j, j] = 1.0
            Li = control.feedback(Lfull, Fb)[i, i]
        else:
            Li = Lfull
        Lw = _response(Li, omega)[:, 0, 0]
        gm, pm, wg, wp = classical_margins(Li, float(omega[0]), float(omega[-1]), omega)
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
