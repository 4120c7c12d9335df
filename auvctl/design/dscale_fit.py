"""Stable, minimum-phase rational fits of D-scale magnitudes (pure maths).

The D step of the D-K iteration (``docs/method.md`` section 4; Zhou, Doyle & Glover,
*Robust and Optimal Control*, chapter 11 (D-K iteration overview); Packard &
Doyle 1993) yields, per frequency ``w_k``, a positive scaling ``d(w_k)`` for each
full block. The next K step needs a transfer function ``d(s)`` with
``|d(j w_k)| ~ d(w_k)`` such that both ``d`` and ``1/d`` are stable and proper:
``d`` must be **stable, minimum phase and biproper**. Only the magnitude matters
(a unitary factor commutes with the full blocks), so the fit is a magnitude fit.

Method: nonlinear least squares on the log-magnitude,

    minimise  sum_k  v_k (ln|d(j w_k)| - ln d_k)^2

over a parametrisation in which every admissible ``d`` of the chosen order ``n``
is reachable and no inadmissible one is: ``d(s) = g * prod N_i(s) / prod D_i(s)``
with ``n // 2`` second-order sections ``s^2/w^2 + 2 z s/w + 1`` (``w > 0``,
``z > 0``: any stable quadratic, complex or real roots) and, for odd ``n``, one
first-order section ``s/a + 1`` (``a > 0``) in numerator and denominator. The
parameters are ``ln g``, ``ln w``, ``ln z``, ``ln a``, so positivity -- hence
stability and minimum phase -- holds by construction; bounds keep the corner
frequencies within a decade of the data grid and the damping in
``[ZETA_MIN, ZETA_MAX]`` (imposed by the smooth map ``mid + half * tanh(u)``). The
problem is solved with :func:`scipy.optimize.least_squares` (MINPACK
Levenberg-Marquardt, analytic Jacobian) from several starts: a vector fit of
``|d|^2`` as a rational function of ``w^2`` with its spectral factor (Gustavsen &
Semlyen 1999 pole relocation), the best fit of order ``n - 1`` with one more
pole-zero pair at trial frequencies (greedy growth), a previous fit (warm start)
and log-spaced cold starts; the best wins.

The fit error is the weighted RMS of ``ln(|d_fit| / d)`` (about the relative
magnitude error). ``order='auto'`` picks the lowest order (0..``max_order``) whose
error is at most ``tol``, else the order with the smallest error.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
import scipy.optimize

from auvctl.errors import DesignError
from auvctl.freqresp import check_omega

__all__ = [
    "MAX_ORDER",
    "ZETA_MIN",
    "ZETA_MAX",
    "DEFAULT_TOL",
    "DScaleFit",
    "fit_magnitude",
]

MAX_ORDER = 4
ZETA_MIN = 0.05
ZETA_MAX = 100.0
#: Default auto-order tolerance on the weighted RMS log-magnitude error (~3 %).
DEFAULT_TOL = 0.03
_EXTEND = 10.0  # corner frequencies may lie a decade outside the data grid
#: MINPACK's relative tolerances on the cost decrease and the step (``ftol``, ``xtol``):
#: the fit error is reported to 3 digits and 1e-8 still recovers exact rational data to
#: 1e-8 (tests); the former 1e-12 spent half of the fit time on the last digits.
_LM_TOL = 1e-8


@dataclass(frozen=True)
class DScaleFit:
    """A stable, minimum-phase, biproper fit ``d(s)`` of D-scale magnitudes.

    Attributes
    ----------
    order : int
        Number of poles (= number of zeros).
    gain : float
        DC gain ``d(0)`` (> 0).
    zeros, poles : numpy.ndarray
        Complex, all with negative real part.
    system : control.StateSpace
        ``d(s)``, cascade of first/second-order sections.
    inverse : control.StateSpace
        ``1 / d(s)``.
    omega, magnitude : numpy.ndarray
        The data (rad/s, > 0) that was fitted.
    fitted_magnitude : numpy.ndarray
        ``|d(j omega)|``.
    weights : numpy.ndarray
        Fit weights (normalised to mean 1).
    error : float
        Weighted RMS of ``ln(fitted / data)``.
    max_error : float
        Largest ``|ln(fitted / data)|``.
    parameters : numpy.ndarray
        The fitted parameter vector (``ln g``, section ``ln w``/``ln z``/``ln a``).
    """

    order: int
    gain: float
    zeros: np.ndarray
    poles: np.ndarray
    system: control.StateSpace
    inverse: control.StateSpace
    omega: np.ndarray
    magnitude: np.ndarray
    fitted_magnitude: np.ndarray
    weights: np.ndarray
    error: float
    max_error: float

    parameters: np.ndarray

    def magnitude_at(self, omega):
        """``|d(j omega)|`` from the factored form."""
        return np.exp(_model(_Layout(self.order), self.parameters,
                             np.asarray(omega, dtype=float)))


class _Layout:
    """Parameter vector layout for order n: [ln g, num quads, den quads, num a, den a]."""

    def __init__(self, n):
        self.n = n
        self.nq = n // 2
        self.nr = n % 2
        self.size = 1 + 4 * self.nq + 2 * self.nr

    def split(self, th):
        nq, nr = self.nq, self.nr
        i = 1
        zq = th[i:i + 2 * nq].reshape(nq, 2); i += 2 * nq
        pq = th[i:i + 2 * nq].reshape(nq, 2); i += 2 * nq
        zr = th[i:i + nr]; i += nr
        pr = th[i:i + nr]
        return th[0], zq, pq, zr, pr

    def join(self, lg, zq, pq, zr, pr):
        return np.concatenate([[lg], np.ravel(zq), np.ravel(pq), np.ravel(zr), np.ravel(pr)])


def _quad(w, lw, lz):
    """ln|q(jw)| for q(s) = s^2/wn^2 + 2 z s/wn + 1 and its derivatives (ln wn, ln z).

    ``lw``, ``lz`` may be arrays of shape ``(k, 1)`` (k sections at once)."""
    x2 = (w * np.exp(-lw)) ** 2
    z2 = np.exp(2 * lz)
    R = (1 - x2) ** 2 + 4 * z2 * x2
    val = 0.5 * np.log(R)
    d_lw = (2 * x2 * (1 - x2) - 4 * z2 * x2) / R
    d_lz = 4 * z2 * x2 / R
    return val, d_lw, d_lz


def _real(w, la):
    """ln|s/a + 1| at s = jw and its derivative with respect to ln a."""
    x2 = (w * np.exp(-la)) ** 2
    R = 1 + x2
    return 0.5 * np.log(R), -x2 / R


def _model(lay, th, w, jac=False):
    """ln|d(j w)| (and its Jacobian in the parameters), all sections at once."""
    nq, nr = lay.nq, lay.nr
    val = np.full(w.shape, th[0], dtype=float)
    J = np.empty((w.size, lay.size)) if jac else None
    if jac:
        J[:, 0] = 1.0
    if nq:
        sec = th[1:1 + 4 * nq].reshape(2 * nq, 2)           # rows: num quads, den quads
        sign = np.repeat([1.0, -1.0], nq)[:, None]
        v, a, b = _quad(w[None, :], sec[:, :1], sec[:, 1:])
        val += np.sum(sign * v, axis=0)
        if jac:
            J[:, 1:1 + 4 * nq:2] = (sign * a).T
            J[:, 2:2 + 4 * nq:2] = (sign * b).T
    if nr:
        i = 1 + 4 * nq
        sec = th[i:i + 2 * nr][:, None]                       # rows: num reals, den reals
        sign = np.repeat([1.0, -1.0], nr)[:, None]
        v, a = _real(w[None, :], sec)
        val += np.sum(sign * v, axis=0)
        if jac:
            J[:, i:i + 2 * nr] = (sign * a).T
    return (val, J) if jac else val


def _bounds(lay, wmin, wmax):
    lo_w, hi_w = np.log(wmin / _EXTEND), np.log(wmax * _EXTEND)
    lo_z, hi_z = np.log(ZETA_MIN), np.log(ZETA_MAX)
    lo = [-np.inf] + [lo_w, lo_z] * (2 * lay.nq) + [lo_w] * (2 * lay.nr)
    hi = [np.inf] + [hi_w, hi_z] * (2 * lay.nq) + [hi_w] * (2 * lay.nr)
    return np.array(lo), np.array(hi)


def _roots(lay, th):
    lg, zq, pq, zr, pr = lay.split(th)

    def quad_roots(lw, lz):
        wn, z = np.exp(lw), np.exp(lz)
        return np.roots([1.0, 2 * z * wn, wn * wn]).astype(complex)

    zeros = [r for lw, lz in zq for r in quad_roots(lw, lz)] + [-np.exp(a) for a in zr]
    poles = [r for lw, lz in pq for r in quad_roots(lw, lz)] + [-np.exp(a) for a in pr]
    return float(np.exp(lg)), np.array(zeros, complex), np.array(poles, complex)


def _sections_ss(lay, th, invert=False):
    """State-space cascade of the sections of d (or 1/d)."""
    lg, zq, pq, zr, pr = lay.split(th)
    if invert:
        lg, zq, pq, zr, pr = -lg, pq, zq, pr, zr
    sys = control.ss([], [], [], [[np.exp(lg)]])
    for (lwz, lzz), (lwp, lzp) in zip(zq, pq):
        wz, zz, wp, zp = np.exp(lwz), np.exp(lzz), np.exp(lwp), np.exp(lzp)
        sec = control.tf([1 / wz**2, 2 * zz / wz, 1.0], [1 / wp**2, 2 * zp / wp, 1.0])
        sys = control.ss(sec) * sys
    for az, ap in zip(zr, pr):
        sec = control.tf([1 / np.exp(az), 1.0], [1 / np.exp(ap), 1.0])
        sys = control.ss(sec) * sys
    return control.ss(sys.A, sys.B, sys.C, sys.D)


def _check_data(omega, magnitude, weights):
    w = np.asarray(omega, dtype=float).ravel()
    m = np.asarray(magnitude, dtype=float).ravel()
    if w.size < 2 or w.shape != m.shape:
        raise DesignError(f"omega and magnitude must be 1-D of equal length >= 2, got "
                          f"{np.shape(omega)} and {np.shape(magnitude)}")
    check_omega(w, min_points=2, positive=True, error=DesignError)
    if not (np.all(np.isfinite(m)) and np.all(m > 0)):
        raise DesignError(f"magnitude must be finite and > 0, got min {np.min(m)}")
    if weights is None:
        v = np.ones_like(w)
    else:
        v = np.asarray(weights, dtype=float).ravel()
        if v.shape != w.shape or not np.all(np.isfinite(v)) or np.any(v < 0) or not np.any(v > 0):
            raise DesignError("weights must be finite, >= 0, not all zero, one per frequency")
    return w, m, v / np.mean(v)


def _solve(lay, th0, w, target, sv, lo, hi):
    """Levenberg-Marquardt (MINPACK) on the bounded parameters mapped through
    ``th = mid + half * tanh(u)`` (the gain is unbounded: ``th_0 = u_0``)."""
    free = ~np.isfinite(lo)
    lo_f, hi_f = np.where(free, 0.0, lo), np.where(free, 0.0, hi)
    mid = np.where(free, 0.0, 0.5 * (lo_f + hi_f))
    half = np.where(free, 1.0, 0.5 * (hi_f - lo_f))
    t0 = np.clip((th0 - mid) / half, -1 + 1e-9, 1 - 1e-9)
    u0 = np.where(free, th0, np.arctanh(t0))

    def to_th(u):
        return np.where(free, u, mid + half * np.tanh(u))

    cache = {}

    def evaluate(u):
        """Residual and Jacobian at ``u`` in one pass (MINPACK asks for the Jacobian
        at the point whose residual it has just evaluated)."""
        if cache.get("u") is None or not np.array_equal(cache["u"], u):
            val, J = _model(lay, to_th(u), w, jac=True)
            dth = np.where(free, 1.0, half * (1.0 - np.tanh(u) ** 2))
            cache.update(u=u.copy(), r=sv * (val - target), J=sv[:, None] * J * dth[None, :])
        return cache

    try:
        x, _, _, _, ier = scipy.optimize.leastsq(
            lambda u: evaluate(u)["r"], u0, Dfun=lambda u: evaluate(u)["J"], full_output=True,
            ftol=_LM_TOL, xtol=_LM_TOL, gtol=0.0, maxfev=100 * (lay.size + 1))
    except (ValueError, TypeError, np.linalg.LinAlgError):
        return None
    if ier not in (1, 2, 3, 4, 5) or not np.all(np.isfinite(x)):
        return None
    r = evaluate(x)["r"]
    return to_th(x), 0.5 * float(r @ r)


def _theta_from_roots(lay, lg, zeros, poles):
    """Parameter vector from root lists (LHP), partitioned into the sections."""

    def part(roots):
        roots = np.asarray(roots, dtype=complex)
        roots = -np.abs(roots.real) + 1j * roots.imag  # reflect into the LHP
        tol = 1e-9 * np.maximum(1.0, np.abs(roots))
        real = sorted((-r.real for r in roots[np.abs(roots.imag) <= tol]))
        cplx = [r for r in roots[roots.imag > tol]]
        first = []
        if lay.nr:
            if real:
                first = [np.log(max(real.pop(len(real) // 2), 1e-300))]
            else:  # cannot happen for a conjugate-closed odd set; be safe
                r = cplx.pop()
                first = [np.log(abs(r))]
                real.append(abs(r))
        quads = [[np.log(abs(r)), np.log(max(-r.real / abs(r), ZETA_MIN))] for r in cplx]
        for a1, a2 in zip(real[0::2], real[1::2]):
            wn = np.sqrt(a1 * a2)
            quads.append([np.log(wn), np.log((a1 + a2) / (2 * wn))])
        return np.array(quads, dtype=float).reshape(-1, 2), first

    zq, zr = part(zeros)
    pq, pr = part(poles)
    if zq.shape[0] != lay.nq or pq.shape[0] != lay.nq or len(zr) != lay.nr or len(pr) != lay.nr:
        return None
    return lay.join(lg, zq, pq, zr, pr)


def _vf_start(lay, w, m, v, iters=10):
    """Initial guess by vector fitting |d|^2 as a rational function of x = w^2.

    ``f(x) = |d(j w)|^2`` is rational in ``x`` of degree ``(n, n)``; its poles and
    zeros ``x_k`` give the roots ``s = -sqrt(-x_k)`` of ``d`` (spectral factor).
    Poles are relocated by the usual sigma-function iteration (Gustavsen &
    Semlyen 1999), relative (1/f) weighting.
    """
    n = lay.n
    x, f = w * w, m * m
    sw = np.sqrt(v) / f
    q = -np.logspace(np.log10(x[0]), np.log10(x[-1]), n + 2)[1:-1].astype(complex)
    try:
        for _ in range(iters):
            Phi = 1.0 / (x[:, None] - q[None, :])
            M = np.hstack([Phi, np.ones((x.size, 1)), -f[:, None] * Phi]) * sw[:, None]
            sol = np.linalg.lstsq(M, f * sw, rcond=None)[0]
            c = sol[n + 1:]
            q = np.linalg.eigvals(np.diag(q) - np.outer(np.ones(n), c))
            q = np.where(q.real > 0, -q.real + 1j * q.imag, q)  # keep off the data axis
        Phi = 1.0 / (x[:, None] - q[None, :])
        M = np.hstack([Phi, np.ones((x.size, 1))]) * sw[:, None]
        sol = np.linalg.lstsq(M, f * sw, rcond=None)[0]
        b, c0 = sol[:n], sol[n]
        if abs(c0) < 1e-300:
            return None
        zx = np.linalg.eigvals(np.diag(q) - np.outer(b / c0, np.ones(n)))
    except np.linalg.LinAlgError:
        return None
    zeros = -np.sqrt(-zx.astype(complex))
    poles = -np.sqrt(-q.astype(complex))
    return _theta_from_roots(lay, 0.0, zeros, poles)


def _starts(lay, prev, w, m, v):
    """Initial parameter vectors for order lay.n: vector fitting, greedy growth
    from the order n-1 solution, and log-spaced cold starts."""
    n = lay.n
    out = []
    th = _vf_start(lay, w, m, v)
    if th is not None and np.all(np.isfinite(th)):
        out.append(th)
    lw0, lw1 = np.log(w[0]), np.log(w[-1])
    step = np.log(3.0)
    if prev is not None:
        pg, pz, pp = _roots(_Layout(n - 1), prev)
        for c in np.linspace(lw0, lw1, 6)[1:-1]:
            for sgn in (1.0, -1.0):
                z_new, p_new = -np.exp(c - sgn * step), -np.exp(c + sgn * step)
                th = _theta_from_roots(lay, 0.0, np.append(pz, z_new), np.append(pp, p_new))
                if th is not None:
                    out.append(th)
    for shift in (-0.5, 0.5):
        locs = np.linspace(lw0, lw1, n + 2)[1:-1]
        th = _theta_from_roots(lay, 0.0, -np.exp(locs + shift * step),
                               -np.exp(locs - shift * step))
        if th is not None:
            out.append(th)
    return out


def _fit_order(n, w, m, v, prev, warm=None):
    lay = _Layout(n)
    target = np.log(m)
    sv = np.sqrt(v)
    if n == 0:
        th = np.array([np.sum(v * target) / np.sum(v)])
        return th, 0.5 * float(np.sum(v * (th[0] - target) ** 2))
    lo, hi = _bounds(lay, w[0], w[-1])
    best = None
    starts = _starts(lay, prev, w, m, v)
    if warm is not None:
        starts = [np.asarray(warm, dtype=float)] + starts
    for th0 in starts:
        # re-centre the gain for this start
        th0 = th0.copy()
        th0[0] += float(np.sum(v * (target - _model(lay, th0, w))) / np.sum(v))
        sol = _solve(lay, th0, w, target, sv, lo, hi)
        if sol is not None and (best is None or sol[1] < best[1]):
            best = sol
            if 2.0 * sol[1] <= 1e-20 * np.sum(v):  # exact (rational data): done
                break
    if best is None:
        raise DesignError(f"D-scale fit of order {n} failed from every start")
    return best


def _make_fit(n, th, w, m, v):
    lay = _Layout(n)
    fitted = np.exp(_model(lay, th, w))
    r = np.log(fitted / m)
    # report the DC gain d(0) = g (sections are normalised to 1 at DC)
    gain, zeros, poles = _roots(lay, th)
    return DScaleFit(n, gain, zeros, poles, _sections_ss(lay, th),
                     _sections_ss(lay, th, invert=True), w, m, fitted, v,
                     float(np.sqrt(np.sum(v * r * r) / np.sum(v))), float(np.max(np.abs(r))),
                     th.copy())


def fit_magnitude(omega, magnitude, order="auto", *, weights=None, tol=DEFAULT_TOL,
                  max_order=MAX_ORDER, warm_start=None) -> DScaleFit:
    """Fit a stable, minimum-phase, biproper ``d(s)`` to magnitude samples.

    Parameters
    ----------
    omega : array_like
        Frequencies (rad/s), > 0, strictly increasing.
    magnitude : array_like
        Samples ``d(omega) > 0``.
    order : int or 'auto'
        Order 0..4, or the lowest order whose error is below ``tol``.
    weights : array_like, optional
        Non-negative weight per frequency (e.g. the mu upper bound, to fit best
        near the mu peak); uniform by default.
    tol : float
        Auto-order tolerance on the weighted RMS of ``ln(fit/data)``.
    max_order : int
        Highest order tried by ``'auto'`` (<= 4).
    warm_start : DScaleFit or sequence of DScaleFit, optional
        Previous fits (e.g. of the last D-K iteration); one of the same order is
        tried first, and for a fixed ``order`` the greedy growth through the lower
        orders is then skipped (vector fitting and cold starts remain).

    Returns
    -------
    DScaleFit

    Raises
    ------
    DesignError
        Bad data, order out of range, too few frequencies for the order.
    """
    w, m, v = _check_data(omega, magnitude, weights)
    if isinstance(max_order, bool) or not isinstance(max_order, (int, np.integer)) \
            or not 0 <= max_order <= MAX_ORDER:
        raise DesignError(f"max_order must be an integer in 0..{MAX_ORDER}, got {max_order!r}")
    if order == "auto":
        orders = range(0, int(max_order) + 1)
    elif isinstance(order, (int, np.integer)) and not isinstance(order, bool) \
            and 0 <= order <= MAX_ORDER:
        orders = range(0, int(order) + 1)
    else:
        raise DesignError(f"order must be an integer in 0..{MAX_ORDER} or 'auto', got {order!r}")
    if not (np.isfinite(tol) and tol > 0):
        raise DesignError(f"tol must be > 0, got {tol}")
    top = orders[-1]
    if w.size < _Layout(top).size + 1:
        raise DesignError(f"order {top} needs at least {_Layout(top).size + 1} frequencies, "
                          f"got {w.size}")
    warm = {}
    if warm_start is not None:
        for f in ([warm_start] if isinstance(warm_start, DScaleFit) else list(warm_start)):
            if isinstance(f, DScaleFit):
                warm[f.order] = f.parameters
    if order != "auto" and top in warm:
        orders = range(top, top + 1)
    prev, best = None, None
    for n in orders:
        th, _ = _fit_order(n, w, m, v, prev, warm.get(n))
        prev = th
        if order != "auto" and n < top:
            continue
        fit = _make_fit(n, th, w, m, v)
        if order != "auto":
            return fit
        if best is None or fit.error < best.error:
            best = fit
        if fit.error <= tol:
            return fit
    return best
