"""A compiled twin of :func:`auvctl.vehicle.model.rhs` for long simulations.

The reference right-hand side (``model.rhs``) is written for clarity and for
complex-step differentiation. Simulation sweeps call the dynamics millions of
times, so this module repeats the same equations in scalar form and compiles
them with numba (``@njit``). Without numba (or with ``AUVCTL_PURE_PYTHON=1``)
the same functions run as plain Python: slower, identical results.
``tests/test_compiled.py`` checks the twin against the reference to 1e-12.

The model is packed into a flat tuple of arrays (:func:`pack`), because numba
functions take arrays, not dataclasses.

numba's on-disk cache of a caller (``auvctl.simulation.closed_loop``, which inlines
:func:`vehicle_rhs_into`) is keyed on the caller's source file only, so a cached loop would
keep an old right-hand side after this file alone changed. The cache folder is therefore
one per version of the compiled sources: ``<cache>/auvctl/numba/<hash>``, the hash of every
auvctl module with compiled functions (:data:`COMPILED_SOURCES`); an edit of any of them,
or an upgrade, compiles afresh.
"""

from __future__ import annotations

import hashlib
import math
import os

import numpy as np

from .model import VehicleModel

__all__ = ["HAVE_NUMBA", "COMPILED_SOURCES", "njit", "pack", "vehicle_rhs", "vehicle_rhs_into", "RHS_WORK_SIZE", "PackedModel",
           "compilation_pending"]

# numba's on-disk cache goes to the user's cache folder, not into the installed package
# (a cache written into site-packages survives 'pip uninstall' and then shadows a later
# editable install as a namespace package).
#: the auvctl modules with compiled functions (relative to the package): their sources key the cache folder
COMPILED_SOURCES = ("vehicle/compiled.py", "simulation/closed_loop.py", "simulation/mission.py")


def _sources_key() -> str:
    """A short hash of the compiled modules' sources (a missing file counts as empty)."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    h = hashlib.sha256()
    for rel in COMPILED_SOURCES:
        h.update(rel.encode())
        try:
            with open(os.path.join(root, rel), "rb") as f:
                h.update(f.read())
        except OSError:
            pass
    return h.hexdigest()[:16]


os.environ.setdefault("NUMBA_CACHE_DIR", os.path.join(
    os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "auvctl", "numba",
    _sources_key()))

try:  # numba is optional at run time; the pure-Python path is the same code
    if os.environ.get("AUVCTL_PURE_PYTHON"):
        raise ImportError
    from numba import njit as _numba_njit

    HAVE_NUMBA = True

    def njit(fn=None, *, inline: str = "never"):
        """numba's njit with auvctl's options (on-disk cache, no fastmath, no GIL); ``inline='always'``
        inlines the function into its callers at numba's IR level (for small hot helpers)."""
        if fn is None:
            return lambda f: _numba_njit(cache=True, fastmath=False, nogil=True, inline=inline)(f)
        return _numba_njit(cache=True, fastmath=False, nogil=True, inline=inline)(fn)

except ImportError:  # pragma: no cover - exercised with AUVCTL_PURE_PYTHON=1
    HAVE_NUMBA = False

    def njit(fn=None, *, inline: str = "never"):
        def plain(f):
            f.py_func = f
            return f
        return plain if fn is None else plain(fn)


def compilation_pending(*functions) -> bool:
    """Whether calling these compiled functions compiles them first: numba is in use, and a function
    has neither machine code in this process nor an entry in numba's on-disk cache for its current
    source (``NUMBA_CACHE_DIR``). That is the one-time cost a caller may announce; False when unsure."""
    if not HAVE_NUMBA:
        return False
    for fn in functions:
        if getattr(fn, "signatures", None):
            continue
        try:
            if not fn._cache._cache_file._load_index():  # numba internals: {} when absent or stale
                return True
        except Exception:  # noqa: BLE001 - another numba version: say nothing rather than guess
            return False
    return False


def pack(model: VehicleModel):
    """Flat tuple of float64/int64 arrays describing the model (see :func:`vehicle_rhs`)."""
    f = np.float64
    scal = np.array([
        model.mass, model.weight, model.buoyancy, model.rho,
        1.0 if model.explicit_added_mass_coriolis else 0.0,
        0.0 if model.crossflow is None else model.crossflow[3],
        0.0 if model.crossflow is None else 1.0,
    ], dtype=f)
    if model.crossflow is None:
        cf = np.zeros((3, 1))
    else:
        cf = np.vstack([model.crossflow[0], model.crossflow[1], model.crossflow[2]]).astype(f)
    # the hull polynomial as a sparse list: one entry per nonzero (row, monomial) coefficient
    C = model.hull.coefficients
    rows, cols = np.nonzero(C)
    hull_idx = np.vstack([model.hull.first[cols], model.hull.second[cols],
                          model.hull.abs_first[cols].astype(np.int64),
                          model.hull.abs_second[cols].astype(np.int64), rows]).astype(np.int64)
    hull_val = C[rows, cols].astype(f)
    fins = np.vstack([model.fins.position.T, model.fins.normal.T, model.fins.area,
                      model.fins.lift_slope, model.fins.drag_factor]).astype(f)  # (9, nf)
    return (scal, np.ascontiguousarray(model.M_inv, f), np.ascontiguousarray(model.M_A, f),
            np.ascontiguousarray(model.r_g, f), np.ascontiguousarray(model.r_b, f),
            np.ascontiguousarray(model.inertia, f), np.ascontiguousarray(hull_val),
            np.ascontiguousarray(hull_idx), np.ascontiguousarray(fins), np.ascontiguousarray(cf))


PackedModel = tuple


#: length of the work array of :func:`vehicle_rhs_into` (hull velocities, their magnitudes, hull sums)
RHS_WORK_SIZE = 18


@njit
def vehicle_rhs(x, delta, tau, current, current_dot, P, out):
    """x' of the 12-state model into ``out`` (same equations as ``model.rhs``).

    Raises ValueError (numba) near pitch = +/-90 degrees; the simulator treats
    that as divergence.
    """
    vehicle_rhs_into(x, delta, tau, current, current_dot, P, out, np.empty(RHS_WORK_SIZE))


@njit(inline="always")
def vehicle_rhs_into(x, delta, tau, current, current_dot, P, out, wk):
    """:func:`vehicle_rhs` with a caller-owned work array ``wk`` (length :data:`RHS_WORK_SIZE`, contents
    overwritten), for loops that call it many times: no allocation per call, inlined by numba.
    The same operations in the same order as before the work array (identical results).
    """
    scal, M_inv, M_A, r_g, r_b, I, C, hidx, fins, cf = P
    m, W, B, rho = scal[0], scal[1], scal[2], scal[3]
    explicit_ca, cd_cf, has_cf = scal[4], scal[5], scal[6]
    phi, theta, psi = x[3], x[4], x[5]
    u, v, w, p, q, r = x[6], x[7], x[8], x[9], x[10], x[11]
    cph, sph = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cps, sps = math.cos(psi), math.sin(psi)
    if abs(cth) < 1e-3:
        raise ValueError("Euler-angle kinematics are singular (pitch near +/-90 deg)")
    # kinematics, Fossen 1994 eq. 2.18 / 2.28
    out[0] = cps * cth * u + (-sps * cph + cps * sth * sph) * v + (sps * sph + cps * cph * sth) * w
    out[1] = sps * cth * u + (cps * cph + sph * sth * sps) * v + (-cps * sph + sth * sps * cph) * w
    out[2] = -sth * u + cth * sph * v + cth * cph * w
    tth = sth / cth
    out[3] = p + sph * tth * q + cph * tth * r
    out[4] = cph * q - sph * r
    out[5] = (sph * q + cph * r) / cth

    ur, vr, wr = u - current[0], v - current[1], w - current[2]
    pr, qr, rr = p, q, r
    F0 = tau[0] + M_A[0, 0] * current_dot[0] + M_A[0, 1] * current_dot[1] + M_A[0, 2] * current_dot[2]
    F1 = tau[1] + M_A[1, 0] * current_dot[0] + M_A[1, 1] * current_dot[1] + M_A[1, 2] * current_dot[2]
    F2 = tau[2] + M_A[2, 0] * current_dot[0] + M_A[2, 1] * current_dot[1] + M_A[2, 2] * current_dot[2]
    F3 = tau[3] + M_A[3, 0] * current_dot[0] + M_A[3, 1] * current_dot[1] + M_A[3, 2] * current_dot[2]
    F4 = tau[4] + M_A[4, 0] * current_dot[0] + M_A[4, 1] * current_dot[1] + M_A[4, 2] * current_dot[2]
    F5 = tau[5] + M_A[5, 0] * current_dot[0] + M_A[5, 1] * current_dot[1] + M_A[5, 2] * current_dot[2]

    # - C_RB(nu) nu  (Fossen 2011 eq. 3.60), written out
    xg, yg, zg = r_g[0], r_g[1], r_g[2]
    # m S(w) v
    F0 -= m * (q * w - r * v)
    F1 -= m * (r * u - p * w)
    F2 -= m * (p * v - q * u)
    # -m S(w) S(rg) w  ->  -m w x (rg x w)
    a0 = yg * r - zg * q; a1 = zg * p - xg * r; a2 = xg * q - yg * p   # rg x w
    F0 -= -m * (q * a2 - r * a1)
    F1 -= -m * (r * a0 - p * a2)
    F2 -= -m * (p * a1 - q * a0)
    # m S(rg) S(w) v -> m rg x (w x v)
    b0 = q * w - r * v; b1 = r * u - p * w; b2 = p * v - q * u       # w x v
    F3 -= m * (yg * b2 - zg * b1)
    F4 -= m * (zg * b0 - xg * b2)
    F5 -= m * (xg * b1 - yg * b0)
    # -S(I w) w  ->  -(I w) x w
    h0 = I[0, 0] * p + I[0, 1] * q + I[0, 2] * r
    h1 = I[1, 0] * p + I[1, 1] * q + I[1, 2] * r
    h2 = I[2, 0] * p + I[2, 1] * q + I[2, 2] * r
    F3 -= -(h1 * r - h2 * q)
    F4 -= -(h2 * p - h0 * r)
    F5 -= -(h0 * q - h1 * p)

    # hull polynomial (sparse: each entry adds value * f1 * f2 to one equation, in entry order as
    # before). wk[0:6] relative velocities, wk[6:12] their magnitudes, wk[12:18] the six sums.
    wk[0] = ur; wk[1] = vr; wk[2] = wr; wk[3] = pr; wk[4] = qr; wk[5] = rr
    for i in range(6):
        wk[6 + i] = abs(wk[i])
        wk[12 + i] = 0.0
    for k in range(C.shape[0]):
        wk[12 + hidx[4, k]] += C[k] * wk[hidx[0, k] + 6 * hidx[2, k]] * wk[hidx[1, k] + 6 * hidx[3, k]]
    F0 += wk[12]; F1 += wk[13]; F2 += wk[14]; F3 += wk[15]; F4 += wk[16]; F5 += wk[17]

    # fins
    for j in range(fins.shape[1]):
        rx, ry, rz = fins[0, j], fins[1, j], fins[2, j]
        nx, ny, nz = fins[3, j], fins[4, j], fins[5, j]
        vx = ur + (qr * rz - rr * ry)
        vy = vr + (rr * rx - pr * rz)
        vz = wr + (pr * ry - qr * rx)
        uf = vx
        vn = vx * nx + vy * ny + vz * nz
        alpha = delta[j] - math.atan2(vn, uf)
        k0 = 0.5 * rho * math.sqrt(uf * uf + vn * vn) * fins[6, j]
        lift = k0 * fins[7, j] * alpha
        drag = k0 * fins[8, j] * alpha * alpha
        fx = -lift * vn - drag * uf
        fn = lift * uf - drag * vn
        Fx = fn * nx + fx
        Fy = fn * ny
        Fz = fn * nz
        F0 += Fx; F1 += Fy; F2 += Fz
        F3 += ry * Fz - rz * Fy
        F4 += rz * Fx - rx * Fz
        F5 += rx * Fy - ry * Fx

    # restoring forces, Fossen 1994 eq. 2.167 (minus g)
    xb, yb, zb = r_b[0], r_b[1], r_b[2]
    F0 -= (W - B) * sth
    F1 -= -(W - B) * cth * sph
    F2 -= -(W - B) * cth * cph
    F3 -= -(yg * W - yb * B) * cth * cph + (zg * W - zb * B) * cth * sph
    F4 -= (zg * W - zb * B) * sth + (xg * W - xb * B) * cth * cph
    F5 -= -(xg * W - xb * B) * cth * sph - (yg * W - yb * B) * sth

    if explicit_ca != 0.0:
        a = wk[12:18]  # the hull sums are added above: reuse their slots
        for i in range(6):
            a[i] = (M_A[i, 0] * ur + M_A[i, 1] * vr + M_A[i, 2] * wr
                    + M_A[i, 3] * pr + M_A[i, 4] * qr + M_A[i, 5] * rr)
        # C_A nu_r = [w x a1 ; v x a1 + w x a2]
        F0 -= qr * a[2] - rr * a[1]
        F1 -= rr * a[0] - pr * a[2]
        F2 -= pr * a[1] - qr * a[0]
        F3 -= (vr * a[2] - wr * a[1]) + (qr * a[5] - rr * a[4])
        F4 -= (wr * a[0] - ur * a[2]) + (rr * a[3] - pr * a[5])
        F5 -= (ur * a[1] - vr * a[0]) + (pr * a[4] - qr * a[3])

    if has_cf != 0.0:
        Y = 0.0; Z = 0.0; Mm = 0.0; N = 0.0
        for k in range(cf.shape[1]):
            xs = cf[0, k]
            cy = vr + xs * rr
            cz = wr - xs * qr
            kk = -0.5 * rho * cd_cf * cf[1, k] * cf[2, k] * math.sqrt(cy * cy + cz * cz)
            Y += kk * cy
            Z += kk * cz
            Mm -= xs * kk * cz
            N += xs * kk * cy
        F1 += Y; F2 += Z; F4 += Mm; F5 += N

    for i in range(6):
        out[6 + i] = (M_inv[i, 0] * F0 + M_inv[i, 1] * F1 + M_inv[i, 2] * F2
                      + M_inv[i, 3] * F3 + M_inv[i, 4] * F4 + M_inv[i, 5] * F5)
