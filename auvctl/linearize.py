"""Trim, linearisation, reduction to the attitude model, modal and frequency data.

method.md section 2. The Jacobians are computed by complex-step
differentiation (Squire & Trapp 1998; Martins, Sturdza & Alonso 2003): for an
analytic f, df/dx_j = Im f(x + i h e_j) / h with no subtractive cancellation,
so h = 1e-30 gives derivatives to machine precision. The rhs is written to be
complex-safe (see ``auvctl.vehicle``); tests check the Jacobians against
central finite differences and closed forms.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass

import numpy as np

from .errors import ModelError, TrimError
from .freqresp import ss_response
from .vehicle.model import STATE_NAMES, VehicleModel, rhs

__all__ = [
    "TrimPoint",
    "OPERATING_POINT_DEFAULTS",
    "complete_operating_point",
    "trim",
    "jacobians",
    "LinearModel",
    "reduce",
    "ModalData",
    "modal_analysis",
    "FrequencyData",
    "frequency_analysis",
    "frequency_response",
    "dropped_coupling",
    "published_derivative_check",
]

_COMPLEX_STEP = 1e-30


@dataclass(frozen=True)
class TrimPoint:
    """A trimmed operating point.

    Attributes
    ----------
    x : ndarray (12,)  state
    u : ndarray (n_fins + 12,)  input (fins, tau, current, current derivative)
    residual : ndarray (6,)  nu' at the trim [m/s^2, rad/s^2]
    free : tuple of str  input names that were solved for
    iterations : int
    """

    x: np.ndarray
    u: np.ndarray
    residual: np.ndarray
    free: tuple
    iterations: int

    @property
    def residual_norm(self) -> float:
        return float(np.max(np.abs(self.residual)))


def _complex_step_jacobian(fun, z0):
    z0 = np.asarray(z0, dtype=float)
    f0 = np.real(fun(z0.astype(complex)))
    J = np.empty((f0.size, z0.size))
    for j in range(z0.size):
        z = z0.astype(complex)
        z[j] += 1j * _COMPLEX_STEP
        J[:, j] = np.imag(fun(z)) / _COMPLEX_STEP
    return J


#: Defaults of an operating point's optional keys (the same as the study spec's
#: ``operating_point``; ``speed`` [m/s] has none): attitude [rad] (phi, theta, psi),
#: current [m/s] (uc, vc, wc, body frame), fixed fin angles [rad] by fin name, the
#: tau components and fins solved for, and the largest |nu'| accepted [m/s^2, rad/s^2].
OPERATING_POINT_DEFAULTS = {"attitude": (0.0, 0.0, 0.0), "current": (0.0, 0.0, 0.0), "fins": {},
                            "free_tau": ("X",), "free_fins": (), "trim_tolerance": 1e-9}


def _op_error(key, expected, got) -> ModelError:
    return ModelError(f"operating point: {key}: expected {expected}, got {got!r}")


def _finite(value) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool) \
        and math.isfinite(value)


def _vector3(key, value):
    try:
        v = [float(c) if _finite(c) else None for c in value]
    except TypeError:
        v = None
    if v is None or len(v) != 3 or None in v:
        raise _op_error(key, "3 finite numbers", value)
    return tuple(v)


def complete_operating_point(model: VehicleModel, op: dict) -> dict:
    """A complete, checked operating point from a partial one (:data:`OPERATING_POINT_DEFAULTS`).

    ``op`` needs ``speed`` [m/s]; every other key is optional. Raises
    :class:`~auvctl.errors.ModelError` naming a wrong key (with the closest valid
    one), a wrong value, or a fin the model does not have.
    """
    if not isinstance(op, dict):
        raise _op_error("(mapping)", "a mapping with at least 'speed'", type(op).__name__)
    known = ("speed", *OPERATING_POINT_DEFAULTS)
    for key in op:
        if key not in known:
            close = difflib.get_close_matches(str(key), known, n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise ModelError(f"operating point: unknown key {key!r}{hint}; the keys are {', '.join(known)}")
    if "speed" not in op:
        raise _op_error("speed", "the surge speed [m/s] (required)", None)
    out = {**OPERATING_POINT_DEFAULTS, **op}
    if not (_finite(out["speed"]) and out["speed"] > 0):
        raise _op_error("speed", "a finite number > 0 [m/s]", out["speed"])
    out["speed"] = float(out["speed"])
    out["attitude"] = _vector3("attitude", out["attitude"])
    out["current"] = _vector3("current", out["current"])
    fins = tuple(model.fins.names)
    if not isinstance(out["fins"], dict):
        raise _op_error("fins", "a mapping of fin name to angle [rad]", out["fins"])
    for name, value in out["fins"].items():
        if name not in fins:
            raise _op_error(f"fins.{name}", "a fin of the model: " + ", ".join(fins), name)
        if not _finite(value):
            raise _op_error(f"fins.{name}", "a finite angle [rad]", value)
    if isinstance(out["free_tau"], str) or not all(c in tuple("XYZKMN") for c in out["free_tau"]):
        raise _op_error("free_tau", "a list of X, Y, Z, K, M, N", out["free_tau"])
    if isinstance(out["free_fins"], str) or not all(f in fins for f in out["free_fins"]):
        raise _op_error("free_fins", "a list of fins of the model: " + ", ".join(fins), out["free_fins"])
    if not (_finite(out["trim_tolerance"]) and out["trim_tolerance"] > 0):
        raise _op_error("trim_tolerance", "a finite number > 0", out["trim_tolerance"])
    return out



def trim(model: VehicleModel, operating_point: dict, max_iter: int = 30) -> TrimPoint:
    """Solve for the free inputs so that the body accelerations vanish.

    The state is fixed by the operating point (eta = (0, 0, 0, attitude),
    nu = (speed, 0, ...)); the free inputs (components of tau and fins named in
    ``free_tau`` and ``free_fins``) are found by Gauss-Newton with exact
    (complex-step) Jacobians, minimising |nu'|. ``operating_point`` may be partial:
    only ``speed`` is required, the other keys default to
    :data:`OPERATING_POINT_DEFAULTS` (``trim(model, {"speed": 3.0})``).

    Raises
    ------
    ModelError
        A wrong key or value in ``operating_point`` (the key is named).
    TrimError
        If the residual stays above ``operating_point['trim_tolerance']``, with
        the remaining accelerations named.
    """
    operating_point = complete_operating_point(model, operating_point)
    x = np.zeros(12)
    x[3:6] = operating_point["attitude"]
    x[6] = operating_point["speed"]
    u = np.zeros(len(model.input_names))
    n = model.n_fins
    fin_index = {name: i for i, name in enumerate(model.fins.names)}
    for name, value in operating_point["fins"].items():
        u[fin_index[name]] = value
    u[n + 6:n + 9] = operating_point["current"]
    free_idx = [n + "XYZKMN".index(c) for c in operating_point["free_tau"]]
    free_idx += [fin_index[f] for f in operating_point["free_fins"]]
    free_names = tuple(model.input_names[i] for i in free_idx)
    tol = operating_point["trim_tolerance"]

    def residual(z):
        uu = u.astype(z.dtype)
        uu[free_idx] = z
        return rhs(0.0, x.astype(z.dtype), uu, model)[6:]

    z = u[free_idx].copy()
    it = 0
    res = np.real(residual(z.astype(complex)))
    while it < max_iter and np.max(np.abs(res)) > 0.01 * tol and free_idx:
        J = _complex_step_jacobian(residual, z)
        step, *_ = np.linalg.lstsq(J, -res, rcond=None)
        z = z + step
        it += 1
        new = np.real(residual(z.astype(complex)))
        if np.max(np.abs(new)) >= np.max(np.abs(res)) and it > 3:
            res = new
            break
        res = new
    u[free_idx] = z
    if np.max(np.abs(res)) > tol:
        worst = int(np.argmax(np.abs(res)))
        raise TrimError(
            f"no trim found at the operating point: |{STATE_NAMES[6 + worst]}'| = "
            f"{abs(res[worst]):.3g} remains (tolerance {tol:g}); free inputs: "
            f"{', '.join(free_names) or 'none'}. Free more inputs (operating_point.free_tau, "
            f"operating_point.free_fins) or change the operating point."
        )
    return TrimPoint(x=x, u=u, residual=res, free=free_names, iterations=it)


def jacobians(model: VehicleModel, x0, u0):
    """A = df/dx (12x12), B = df/du (12 x n_u) at (x0, u0), by complex step."""
    x0 = np.asarray(x0, float)
    u0 = np.asarray(u0, float)
    A = _complex_step_jacobian(lambda x: rhs(0.0, x, u0.astype(complex), model), x0)
    B = _complex_step_jacobian(lambda u: rhs(0.0, x0.astype(complex), u, model), u0)
    return A, B


@dataclass(frozen=True)
class LinearModel:
    """A named linear state-space model x' = A x + B u, y = C x + D u (deviations).

    Load one from an NPZ artifact with :func:`auvctl.artifacts.load_linear_model`
    or as ``control.ss(A, B, C, D, states=..., inputs=..., outputs=...)``.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: tuple
    inputs: tuple
    outputs: tuple

    def to_control(self):
        import control
        return control.ss(self.A, self.B, self.C, self.D, states=list(self.states),
                          inputs=list(self.inputs), outputs=list(self.outputs))


def reduce(A, B, state_names, input_names, keep_states, keep_inputs, outputs) -> LinearModel:
    """Select states, inputs and state outputs of a full linear model.

    Dropping states is exact only when no kept state depends on a dropped one;
    the caller (``linearize`` stage) checks this and reports the coupling.
    """
    si = [list(state_names).index(s) for s in keep_states]
    ui = [list(input_names).index(u) for u in keep_inputs]
    Ar = A[np.ix_(si, si)]
    Br = B[np.ix_(si, ui)]
    C = np.zeros((len(outputs), len(si)))
    for k, name in enumerate(outputs):
        C[k, list(keep_states).index(name)] = 1.0
    D = np.zeros((len(outputs), len(ui)))
    return LinearModel(Ar, Br, C, D, tuple(keep_states), tuple(keep_inputs), tuple(outputs))


def dropped_coupling(A, state_names, keep_states) -> float:
    """max |dA(kept)/d(dropped)|: zero when the reduction is exact."""
    si = [list(state_names).index(s) for s in keep_states]
    di = [i for i in range(len(state_names)) if i not in si]
    if not di:
        return 0.0
    return float(np.max(np.abs(A[np.ix_(si, di)])))


@dataclass(frozen=True)
class ModalData:
    """Poles and mode shapes of a linear model.

    Attributes
    ----------
    poles : ndarray (n,) complex, sorted by real part (descending)
    kinds : tuple of str  'zero', 'unstable' or 'stable' per pole
    shapes : ndarray (n, n)  |eigenvector| normalised to max 1, column k for pole k
    detailed : tuple of int  indices of the zero, unstable and slowest stable modes
    controllable, observable : ndarray (n,) of bool  PBH test per pole
    """

    poles: np.ndarray
    kinds: tuple
    shapes: np.ndarray
    detailed: tuple
    controllable: np.ndarray
    observable: np.ndarray


def _pbh_rank_ok(M, tol_rel=1e-9):
    s = np.linalg.svd(M, compute_uv=False)
    return s[-1] > tol_rel * max(s[0], 1.0) if s.size else True


def modal_analysis(lin: LinearModel, slow_modes: int = 3, zero_tol: float = 1e-8) -> ModalData:
    """Eigen-decomposition with mode classification and PBH tests.

    Mode shapes mix units (rad, m/s, rad/s): they show in which states a mode
    lives for this choice of units, as in the reference study's bar charts.
    """
    lam, V = np.linalg.eig(lin.A)
    order = np.lexsort((np.abs(lam.imag), -lam.real))
    lam, V = lam[order], V[:, order]
    scale = max(1.0, np.max(np.abs(lam)))
    kinds = []
    for l in lam:
        if abs(l) < zero_tol * scale:
            kinds.append("zero")
        elif l.real > zero_tol * scale:
            kinds.append("unstable")
        else:
            kinds.append("stable")
    shapes = np.abs(V)
    shapes = shapes / np.max(shapes, axis=0, keepdims=True)
    n = lin.A.shape[0]
    detailed = [k for k, kind in enumerate(kinds) if kind != "stable"]
    stable = [k for k, kind in enumerate(kinds) if kind == "stable"]
    stable.sort(key=lambda k: abs(lam[k]))
    picked = []
    for k in stable:  # count a complex pair once
        if len(picked) >= slow_modes:
            break
        if any(abs(lam[k] - np.conj(lam[j])) < 1e-9 * scale for j in picked):
            continue
        picked.append(k)
    detailed += picked
    ctrb = np.array([_pbh_rank_ok(np.hstack([l * np.eye(n) - lin.A, lin.B])) for l in lam])
    obsv = np.array([_pbh_rank_ok(np.vstack([l * np.eye(n) - lin.A, lin.C])) for l in lam])
    return ModalData(lam, tuple(kinds), shapes, tuple(detailed), ctrb, obsv)


@dataclass(frozen=True)
class FrequencyData:
    """Singular values of G(jw) = C (jwI - A)^-1 B + D over a frequency grid.

    Attributes
    ----------
    omega : ndarray (nw,)  [rad/s]
    sigma : ndarray (nw, min(ny, nu))  singular values, descending
    channel_gain : ndarray (nw, ny)  2-norm of each output row |G_i(jw)|
    low_frequency_slope_db_per_decade : ndarray (ny,)  slope of each channel over the lowest decade
    low_frequency_gain : ndarray (ny,)  channel gain at the lowest grid frequency
    bandwidth : ndarray (ny,)  [rad/s] per channel: -3 dB below the low-frequency gain for a
        flat channel, the 0 dB crossover for an integrating one (NaN if outside the grid)
    integrating : ndarray (ny,) of bool  channel with a -20 dB/decade low-frequency slope
    dc_sigma : ndarray or None  singular values of G(0) when A is invertible
    """

    omega: np.ndarray
    sigma: np.ndarray
    channel_gain: np.ndarray
    low_frequency_slope_db_per_decade: np.ndarray
    low_frequency_gain: np.ndarray
    bandwidth: np.ndarray
    integrating: np.ndarray
    dc_sigma: np.ndarray | None


def frequency_response(lin: LinearModel, omega):
    """G(jw) stacked (nw, ny, nu) (:func:`auvctl.freqresp.ss_response`)."""
    return ss_response(lin.A, lin.B, lin.C, lin.D, omega)


def _crossing(omega, gain, level):
    """First frequency where gain falls below level (log-log interpolation), else NaN."""
    below = np.flatnonzero(gain < level)
    if below.size == 0 or below[0] == 0:
        return float("nan")
    k = below[0]
    g0, g1 = np.log10(gain[k - 1]), np.log10(gain[k])
    w0, w1 = np.log10(omega[k - 1]), np.log10(omega[k])
    t = (np.log10(level) - g0) / (g1 - g0)
    return float(10 ** (w0 + t * (w1 - w0)))


def frequency_analysis(lin: LinearModel, omega) -> FrequencyData:
    omega = np.asarray(omega, float)
    G = frequency_response(lin, omega)
    sigma = np.linalg.svd(G, compute_uv=False)
    chan = np.linalg.norm(G, axis=2)
    # slope over the first decade of the grid
    k1 = int(np.searchsorted(omega, omega[0] * 10.0))
    k1 = min(max(k1, 1), len(omega) - 1)
    slope = 20 * (np.log10(chan[k1]) - np.log10(chan[0])) / np.log10(omega[k1] / omega[0])
    integrating = slope < -10.0
    bw = np.array([
        _crossing(omega, chan[:, i], 1.0) if integrating[i]
        else _crossing(omega, chan[:, i], chan[0, i] / np.sqrt(2.0))
        for i in range(chan.shape[1])
    ])
    dc = None
    if np.linalg.matrix_rank(lin.A) == lin.A.shape[0]:
        G0 = lin.D - lin.C @ np.linalg.solve(lin.A, lin.B)
        dc = np.linalg.svd(G0, compute_uv=False)
    return FrequencyData(omega, sigma, chan, slope, chan[0], bw, integrating, dc)


def published_derivative_check(model: VehicleModel, speed: float, published: list):
    """Reproduce the published control derivatives from the fin model.

    For each entry (a weighted fin deflection), the generalised force per unit
    deflection at nu = (speed, 0, ...) is divided by (rho/2) L^2 u^2 (forces) or
    (rho/2) L^3 u^2 (moments) in the healey1993 convention, by u^2 in the
    dimensional one. Returns a list of
    dicts with the published and the model value per derivative.
    """
    from .vehicle.fins import fin_forces

    nu = np.zeros(6, dtype=complex)
    nu[0] = speed
    out = []
    names = list(model.fins.names)
    for entry in published:
        weights = np.zeros(model.n_fins)
        for fin, w in entry["fins"].items():
            weights[names.index(fin)] = w
        F = np.imag(fin_forces(nu, 1j * _COMPLEX_STEP * weights, model.fins, model.rho)) / _COMPLEX_STEP
        rows = []
        for key, value in entry["derivatives"].items():
            i = "XYZKMN".index(key)
            if model.convention == "dimensional":
                scale = speed**2  # SI derivative per u^2 delta, e.g. Prestero's Y_uu_dr
            else:
                scale = 0.5 * model.rho * model.length ** (2 + (1 if i >= 3 else 0)) * speed**2
            rows.append({"derivative": key, "published": value, "model": float(F[i] / scale)})
        out.append({"name": entry["name"], "values": rows})
    return out
