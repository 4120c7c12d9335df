"""Real parametric uncertainty as an exact linear fractional transformation (LFT).

Uncertain parameters are named in the campaign's vocabulary
(:mod:`auvctl.campaign.sampling`): ``hull.<coefficient>`` (a velocity term of the
model's hull table, after the fins' share was removed, as the campaign perturbs it;
or an added-mass term ``<E><v>dot``, which enters the mass matrix),
``fins.<area|lift_slope|drag_factor>`` (all fins, as a factor of each fin's
nominal), ``fin.<name>.<attribute>`` (one fin) and
``body.<weight|buoyancy|Ixx|Iyy|Izz|zg|xg>`` (mass properties).

Structure used (Fossen 1994, eq. 2.170; the model of :mod:`auvctl.vehicle.model`).
The linearised attitude model is the descriptor system

    E(p) x' = N(p) [x; u],   E = blkdiag(I (kept Euler angles), M(p)),

where ``M`` is the rigid-body plus added mass and ``N`` the Jacobian of the
generalised forces (and of the kinematics) at the operating point. Every
parameter of the vocabulary enters ``E`` and ``N`` affinely: the hull, fin and
restoring forces are linear in their coefficients, ``M_RB`` and ``C_RB`` in
the mass, ``m r_g`` and the inertia, ``M_A`` in the added-mass coefficients.
So ``E(p) = E_0 + sum (p_i - p_i0) E_i'`` and ``N`` likewise, with ``E_i'``,
``N_i'`` taken from two exact (complex-step) linearisations of the perturbed
vehicle at the ends of the range; the affinity is verified at the nominal and,
pairwise, for interactions (``fins.area`` with ``fins.lift_slope``, or
``body.weight`` with ``body.zg``, are bilinear and refused with both names).

Rational dependence through ``M^-1`` is exact in the LFT: with
``xi = [x; u; x']`` and the rank factorisation ``[N_i', -E_i'] g_i = L_i R_i``
(SVD, ``r_i`` = rank = the repetition of the real scalar ``delta_i``),

    E_0 x' = N_0 [x; u] + sum L_i w_i,   z_i = R_i xi,   w_i = delta_i z_i

reproduces ``E(p) x' = N(p) [x; u]`` exactly (Zhou, Doyle & Glover, *Robust and
Optimal Control*, 1996, section 10.2: LFT of a rational matrix function).
Each parameter's range ``[lo, hi]`` around its nominal ``p0`` is normalised to
``|delta_i| <= 1`` by the bilinear map ``p - p0 = g delta / (1 + c delta)``
(``c = 0`` for a symmetric range), which keeps ``delta = 0`` at the nominal
vehicle and adds ``-c_i I`` to the uncertainty feedthrough.

The linearisation is taken at the nominal operating point and the nominal trim
inputs (as the campaign keeps them): for the default studies only surge force
``tau_X`` is trimmed, and ``A``, ``B`` do not depend on ``tau``, so a re-trimmed
perturbed vehicle has the same linear model (the tests check this).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from auvctl.analysis.blocks import Block, BlockStructure
from auvctl.campaign.sampling import BODY_KEYS, FIN_KEYS
from auvctl.errors import ModelError, SpecError
from auvctl.schema import collect, raise_collected
from auvctl.linearize import jacobians
from auvctl.vehicle.hydrodynamics import EQUATIONS, VELOCITIES
from auvctl.vehicle.model import STATE_NAMES, VehicleModel, with_mass_properties

__all__ = ["UncertainParameter", "ParametricLFT", "parse_parameters", "parameters_from_campaign",
           "apply_parameters", "parametric_lft", "study_lft", "upper_lft", "AFFINE_RTOL", "RANK_RTOL"]

#: Relative tolerance of the affinity checks (the linearisations are exact to rounding).
AFFINE_RTOL = 1e-9
#: Singular values below RANK_RTOL * (largest) of a parameter's contribution are rounding.
RANK_RTOL = 1e-10

_UNITS = {"weight": "N", "buoyancy": "N", "Ixx": "kg m^2", "Iyy": "kg m^2", "Izz": "kg m^2",
          "zg": "m", "xg": "m"}


@dataclass(frozen=True)
class UncertainParameter:
    """One real uncertain parameter and its range (physical values).

    Fields
    ------
    name : str
        Campaign vocabulary (``hull.Mq``, ``fins.lift_slope``, ``body.zg``...).
    nominal : float
        Value of the nominal vehicle: the dimensional hull coefficient of the model's
        table, the dimensional added-mass coefficient ``-M_A[row, col]``, a factor 1.0
        for ``fins.<attr>``, the mass property or the fin's attribute.
    low, high : float
        The range, ``low < nominal < high``.
    unit : str
    """

    name: str
    nominal: float
    low: float
    high: float
    unit: str

    @property
    def bilinear(self) -> tuple[float, float]:
        """``(g, c)`` of ``p - nominal = g delta / (1 + c delta)``: delta = -1, 0, 1 give low, nominal, high."""
        a, b = self.high - self.nominal, self.nominal - self.low
        return 2.0 * a * b / (a + b), (b - a) / (a + b)

    def value(self, delta):
        """Physical value(s) at normalised ``delta`` (|delta| <= 1 spans the range)."""
        g, c = self.bilinear
        d = np.asarray(delta, float)
        return self.nominal + g * d / (1.0 + c * d)

    def delta(self, value):
        """Normalised delta of a physical value (inverse of :meth:`value`)."""
        g, c = self.bilinear
        e = np.asarray(value, float) - self.nominal
        return e / (g - c * e)


def _nominal(model: VehicleModel, name: str, where: str, path: str):
    """(nominal value, unit) of a parameter of ``model``, or SpecError."""
    parts = name.split(".")
    head = parts[0]
    if head == "hull" and len(parts) == 2:
        coef = parts[1]
        names = list(model.hull.names)
        if coef in names:
            col = model.hull.coefficients[:, names.index(coef)]
            row = int(np.flatnonzero(col)[0]) if np.any(col) else None
            if row is None:
                raise SpecError(path, f"{where}.name", "a hull coefficient with a nonzero value in the model "
                                "(after the fins' share was removed)", f"{name} = 0")
            return float(col[row]), "SI (N or N m per monomial unit)"
        if coef.endswith("dot") and len(coef) == 5 and coef[0] in EQUATIONS and coef[1] in VELOCITIES:
            i, j = EQUATIONS.index(coef[0]), VELOCITIES.index(coef[1])
            return float(-model.M_A[i, j]), "SI (kg, kg m or kg m^2)"
        raise SpecError(path, f"{where}.name", "a hull coefficient of the vehicle: " + ", ".join(names)
                        + " or an added-mass term <E><v>dot", name)
    if head == "fins" and len(parts) == 2 and parts[1] in FIN_KEYS:
        return 1.0, "factor of each fin's nominal"
    if head == "fin" and len(parts) == 3 and parts[1] in model.fins.names and parts[2] in FIN_KEYS:
        arr = getattr(model.fins, parts[2])
        return float(arr[list(model.fins.names).index(parts[1])]), {"area": "m^2", "lift_slope": "1/rad",
                                                                    "drag_factor": "1/rad^2"}[parts[2]]
    if head == "body" and len(parts) == 2 and parts[1] in BODY_KEYS:
        key = parts[1]
        v = {"weight": model.weight, "buoyancy": model.buoyancy, "Ixx": model.inertia[0, 0],
             "Iyy": model.inertia[1, 1], "Izz": model.inertia[2, 2], "zg": model.r_g[2],
             "xg": model.r_g[0]}[key]
        return float(v), _UNITS[key]
    raise SpecError(path, f"{where}.name", "one of hull.<coef>, fins.<" + "|".join(FIN_KEYS)
                    + ">, fin.<name>.<attr>, body.<" + "|".join(BODY_KEYS) + "> (names of this vehicle)",
                    repr(name))


def _number(x, path, key):
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not np.isfinite(x):
        raise SpecError(path, key, "a finite number", repr(x))
    return float(x)


def parse_parameters(entries, model: VehicleModel, *, path: str = "<uncertainty>",
                     key: str = "uncertainty.parameters") -> tuple[UncertainParameter, ...]:
    """Validate a list of uncertain parameters against the vehicle.

    Each entry is a mapping with ``name`` and exactly one range:

    - ``relative: r`` (the nominal times ``1 -/+ r``, ``0 < r < 1``) or
      ``relative: [lo, hi]`` (fractions of the nominal, ``lo < 0 < hi``, e.g.
      ``[-0.2, 0.3]``);
    - ``absolute: [low, high]``: bounds on the value itself, in the parameter's SI
      unit (``low < nominal < high``).

    Raises
    ------
    SpecError
        Naming ``path``, the key path (``uncertainty.parameters[2].relative``), what
        was expected and what was received; every entry's problem at once
        (:class:`auvctl.schema.SpecErrors`).
    """
    if not isinstance(entries, (list, tuple)) or not entries:
        raise SpecError(path, key, "a non-empty list of uncertain parameters", repr(entries))
    out, errors, seen = [], [], set()
    for i, e in enumerate(entries):
        p = collect(errors, _parse_one, e, f"{key}[{i}]", model, path, seen)
        if p is not None:
            out.append(p)
    raise_collected(errors)
    return tuple(out)


def _parse_one(e, where, model, path, seen) -> UncertainParameter:
    """One entry of :func:`parse_parameters` (``seen``: names listed before, updated)."""
    if not isinstance(e, dict):
        raise SpecError(path, where, "a mapping with name and relative or absolute", repr(e))
    unknown = sorted(set(e) - {"name", "relative", "absolute"})
    if unknown:
        raise SpecError(path, f"{where}.{unknown[0]}", "one of the keys name, relative, absolute", repr(unknown[0]))
    name = e.get("name")
    if not isinstance(name, str):
        raise SpecError(path, f"{where}.name", "a parameter name (text)", repr(name))
    if name in seen:
        raise SpecError(path, f"{where}.name", "a parameter not listed before", repr(name))
    seen.add(name)
    nominal, unit = _nominal(model, name, where, path)
    # the schema of a study's robustness section fills the absent key with None
    has_r, has_a = e.get("relative") is not None, e.get("absolute") is not None
    if has_r == has_a:
        # named at the range key, so that a range the schema refused (None here) is not reported twice
        raise SpecError(path, f"{where}.absolute" if has_r else f"{where}.relative",
                        "exactly one of relative or absolute", "both" if has_r else "neither")
    if has_r:
        r = e["relative"]
        if isinstance(r, (list, tuple)):
            if len(r) != 2:
                raise SpecError(path, f"{where}.relative", "[lo, hi] (two fractions)", repr(r))
            lo, hi = (_number(v, path, f"{where}.relative[{k}]") for k, v in enumerate(r))
            if not (lo < 0 < hi):
                raise SpecError(path, f"{where}.relative", "[lo, hi] with lo < 0 < hi", repr(list(r)))
        else:
            rr = _number(r, path, f"{where}.relative")
            if not (0 < rr < 1):
                raise SpecError(path, f"{where}.relative", "a fraction 0 < r < 1 (0.3 for +/-30 %)", repr(r))
            lo, hi = -rr, rr
        if nominal == 0:
            raise SpecError(path, f"{where}.relative", "a nonzero nominal for a relative range "
                            "(use absolute bounds)", f"{name} = 0")
        ends = sorted((nominal * (1 + lo), nominal * (1 + hi)))
    else:
        a = e["absolute"]
        if not isinstance(a, (list, tuple)) or len(a) != 2:
            raise SpecError(path, f"{where}.absolute", f"[low, high] in {unit}", repr(a))
        ends = [_number(v, path, f"{where}.absolute[{k}]") for k, v in enumerate(a)]
        if not (ends[0] < nominal < ends[1]):
            raise SpecError(path, f"{where}.absolute", f"[low, high] with low < nominal = {nominal:.6g} < high",
                            repr(list(a)))
    return UncertainParameter(name, nominal, float(ends[0]), float(ends[1]), unit)


def parameters_from_campaign(campaign_parameters, model: VehicleModel, *, path="<study>"):
    """The campaign's hull/fin/body parameters with bounded ranges as LFT parameters.

    A campaign parameter with ``low``/``high`` (uniform or truncated normal) becomes the
    range ``[low, high]``: factors of the nominal in ``relative`` mode, offsets in SI
    units in ``absolute`` mode (the campaign's meaning). Currents, initial states and
    unbounded (normal) parameters are skipped: they are not real parametric
    uncertainty of the linear model.
    """
    entries = []
    for p in campaign_parameters:
        if p["name"].split(".")[0] not in ("hull", "fins", "fin", "body"):
            continue
        if p.get("low") is None or p.get("high") is None:
            continue
        if p.get("mode", "relative") == "relative":
            entries.append({"name": p["name"], "relative": [p["low"] - 1.0, p["high"] - 1.0]})
        else:
            nom, _ = _nominal(model, p["name"], "campaign.parameters", path)
            entries.append({"name": p["name"], "absolute": [nom + p["low"], nom + p["high"]]})
    return parse_parameters(entries, model, path=path, key="campaign.parameters")


def apply_parameters(model: VehicleModel, params, values) -> VehicleModel:
    """The vehicle with each parameter at its physical value (the nominal elsewhere).

    Hull velocity terms replace the entry of the model's hull table (the campaign's
    ``perturbed_model``); added-mass terms replace ``M_A[row, col] = -value`` (the hull
    table, whose added-mass Coriolis share was taken at the nominal ``M_A``, is kept);
    fins and mass properties as the campaign applies them.
    """
    body, C, M_A = {}, None, None
    arrays = None
    names = list(model.fins.names)
    for p, v in zip(params, values):
        v = float(v)
        head, *rest = p.name.split(".")
        if head == "hull":
            hn = list(model.hull.names)
            if rest[0] in hn:
                C = model.hull.coefficients.copy() if C is None else C
                col = C[:, hn.index(rest[0])]
                col[np.flatnonzero(col)[0] if np.any(col) else 0] = v
            else:
                M_A = model.M_A.copy() if M_A is None else M_A
                M_A[EQUATIONS.index(rest[0][0]), VELOCITIES.index(rest[0][1])] = -v
        elif head in ("fins", "fin"):
            arrays = {k: getattr(model.fins, k).copy() for k in FIN_KEYS} if arrays is None else arrays
            if head == "fins":
                arrays[rest[0]] = getattr(model.fins, rest[0]) * v
            else:
                arrays[rest[1]][names.index(rest[0])] = v
        else:
            body[rest[0]] = v
    m = model
    if C is not None:
        m = replace(m, hull=m.hull.with_coefficients(C))
    if arrays is not None:
        m = replace(m, fins=replace(m.fins, **arrays))
    if M_A is not None:
        M = m.M_RB + M_A
        m = replace(m, M_A=M_A, M=M, M_inv=np.linalg.inv(M))
    if body:
        kw = {}
        if "weight" in body:
            kw["weight"] = body["weight"]
        if "buoyancy" in body:
            kw["buoyancy"] = body["buoyancy"]
        if "zg" in body or "xg" in body:
            rg = m.r_g.copy()
            rg[2] = body.get("zg", rg[2])
            rg[0] = body.get("xg", rg[0])
            kw["r_g"] = rg
        if any(k in body for k in ("Ixx", "Iyy", "Izz")):
            I_o = m.inertia.copy()
            for i, k in enumerate(("Ixx", "Iyy", "Izz")):
                I_o[i, i] = body.get(k, I_o[i, i])
            kw["inertia"] = I_o
        m = with_mass_properties(m, **kw)      # M = M_RB + m.M_A (the perturbed M_A, if any)
    return m


@dataclass(frozen=True)
class ParametricLFT:
    """The linear attitude model as an upper LFT in normalised real parameters.

    Fields
    ------
    P : control.StateSpace
        Inputs ``[w (sum repeats); u]``, outputs ``[z (sum repeats); y]``; states the
        attitude model's. ``F_u(P, Delta)`` with ``Delta = blkdiag(delta_i I_{r_i})``
        is the linear model of the vehicle with every parameter at
        ``parameters[i].value(delta_i)``; ``Delta = 0`` the nominal.
    blocks : BlockStructure
        One ``real_repeated`` block per parameter, ``|delta_i| <= 1`` spans its range.
    parameters : tuple of UncertainParameter
    repeats : tuple of int
        ``r_i``: rank of parameter i's contribution (the size of its block).
    n_w : int
        Number of uncertainty channels (``sum repeats``).
    states, inputs, outputs : tuple of str
        Names of the attitude model's states, plant inputs (fins) and outputs.
    affine_residual : float
        Largest relative deviation from affinity found by the checks (<= AFFINE_RTOL).
    """

    P: "control.StateSpace"
    blocks: BlockStructure
    parameters: tuple
    repeats: tuple
    n_w: int
    states: tuple
    inputs: tuple
    outputs: tuple
    affine_residual: float

    def values(self, delta) -> dict:
        """Physical value of every parameter at normalised ``delta`` (n,)."""
        d = np.asarray(delta, float).ravel()
        return {p.name: float(p.value(di)) for p, di in zip(self.parameters, d)}

    def delta_matrix(self, delta) -> np.ndarray:
        """``Delta = blkdiag(delta_i I_{r_i})`` (n_w x n_w)."""
        d = np.asarray(delta, float).ravel()
        return np.diag(np.repeat(d, self.repeats))

    def evaluate(self, delta):
        """``(A, B, C, D)`` of ``F_u(P, Delta(delta))``: the perturbed linear model."""
        return upper_lft(self.P, self.n_w, self.delta_matrix(delta))


def upper_lft(P, n_w, Delta):
    """``(A, B, C, D)`` of ``F_u(P, Delta)`` (w = Delta z on the first n_w inputs/outputs)."""
    A, B, C, D = (np.asarray(m, float) for m in (P.A, P.B, P.C, P.D))
    Bw, Bu, Cz, Cy = B[:, :n_w], B[:, n_w:], C[:n_w], C[n_w:]
    Dzw, Dzu, Dyw, Dyu = D[:n_w, :n_w], D[:n_w, n_w:], D[n_w:, :n_w], D[n_w:, n_w:]
    X = np.linalg.solve(np.eye(n_w) - Delta @ Dzw, Delta)       # (I - Delta Dzw)^-1 Delta
    return (A + Bw @ X @ Cz, Bu + Bw @ X @ Dzu, Cy + Dyw @ X @ Cz, Dyu + Dyw @ X @ Dzu)


def _descriptor(model, x0, u0, si, ui, nu_pos):
    """(E, N) of E x' = N [x; u] on the kept states ``si`` and inputs ``ui``."""
    Af, Bf = jacobians(replace(model, M_inv=np.eye(6)), x0, u0)   # force Jacobian in the nu rows
    N = np.hstack([Af[np.ix_(si, si)], Bf[np.ix_(si, ui)]])
    dropped = [k for k in range(12) if k not in si]
    if dropped and np.any(Af[np.ix_(si, dropped)] != 0):
        raise ModelError("the kept states depend on a dropped state for a perturbed vehicle; "
                         "the reduced model is not exact")
    E = np.eye(len(si))
    E[np.ix_(nu_pos, nu_pos)] = model.M
    return E, N


def parametric_lft(model: VehicleModel, x0, u0, params, *, states, inputs, outputs) -> ParametricLFT:
    """Exact LFT of the linearised model in the uncertain parameters.

    Parameters
    ----------
    model : VehicleModel
        The nominal vehicle.
    x0, u0 : array_like (12,), (n_fins + 12,)
        The nominal operating point and trim inputs (``auvctl.linearize.trim``).
    params : sequence of UncertainParameter
    states, inputs, outputs : sequence of str
        The attitude model's states (must contain all of u v w p q r), inputs (fin
        input names ``delta_<fin>``) and outputs (state names), as in the linearize
        section of a study.

    Returns
    -------
    ParametricLFT

    Raises
    ------
    ModelError
        If a parameter's (or a pair's) effect on the linear model is not affine in the
        parameters, or the LFT does not reproduce the direct evaluation.
    """
    import control  # here, not at import: the spec check parses parameters without python-control

    params = tuple(params)
    states, inputs, outputs = tuple(states), tuple(inputs), tuple(outputs)
    if any(v not in states for v in VELOCITIES):
        raise ModelError(f"the attitude model must keep all body velocities u v w p q r, got states {states}")
    si = [STATE_NAMES.index(s) for s in states]
    ui = [list(model.input_names).index(u) for u in inputs]
    nu_pos = [states.index(v) for v in VELOCITIES]
    n, m = len(si), len(ui)
    x0, u0 = np.asarray(x0, float), np.asarray(u0, float)
    nominal = np.array([p.nominal for p in params])

    def at(values):
        return _descriptor(apply_parameters(model, params, values), x0, u0, si, ui, nu_pos)

    E0, N0 = at(nominal)
    scale = max(np.abs(E0).max(), np.abs(N0).max())
    slopes, resid = [], 0.0
    for i, p in enumerate(params):
        hi, lo = nominal.copy(), nominal.copy()
        hi[i], lo[i] = p.high, p.low
        Eh, Nh = at(hi)
        El, Nl = at(lo)
        sE, sN = (Eh - El) / (p.high - p.low), (Nh - Nl) / (p.high - p.low)
        # affine: the nominal lies on the line through the two ends
        r = max(np.abs(Eh - E0 - (p.high - p.nominal) * sE).max(),
                np.abs(Nh - N0 - (p.high - p.nominal) * sN).max()) / scale
        if r > AFFINE_RTOL:
            raise ModelError(f"the linear model is not affine in {p.name} (relative deviation {r:.2e} "
                             f"at its nominal); it cannot be written as an exact LFT here")
        resid = max(resid, r)
        slopes.append((sE, sN))
    # interactions: E(p_i, p_j) must be E0 + the two changes (else bilinear, e.g. area x lift slope)
    for i in range(len(params)):
        for j in range(i + 1, len(params)):
            v = nominal.copy()
            v[i], v[j] = params[i].high, params[j].high
            Eij, Nij = at(v)
            di, dj = params[i].high - nominal[i], params[j].high - nominal[j]
            r = max(np.abs(Eij - E0 - di * slopes[i][0] - dj * slopes[j][0]).max(),
                    np.abs(Nij - N0 - di * slopes[i][1] - dj * slopes[j][1]).max()) / scale
            if r > AFFINE_RTOL:
                raise ModelError(f"{params[i].name} and {params[j].name} interact (the linear model is not "
                                 f"affine in the pair, relative deviation {r:.2e}): use one of them")
            resid = max(resid, r)
    # rank factors of each parameter's contribution g [N', -E'] = L R
    Ls, Rs, reps, cs = [], [], [], []
    for p, (sE, sN) in zip(params, slopes):
        g, c = p.bilinear
        Gi = g * np.hstack([sN, -sE])                  # acts on [x; u; x']
        U, s, Vt = np.linalg.svd(Gi, full_matrices=False)
        r = int(np.sum(s > RANK_RTOL * max(s[0], 1e-300))) if s.size else 0
        if r == 0:
            raise ModelError(f"{p.name} does not change the linear model (its contribution is zero)")
        sq = np.sqrt(s[:r])
        Ls.append(U[:, :r] * sq)
        Rs.append(sq[:, None] * Vt[:r])
        reps.append(r)
        cs.append(np.full(r, c))
    L, R = np.hstack(Ls), np.vstack(Rs)
    nw = L.shape[1]
    A0 = np.linalg.solve(E0, N0[:, :n])
    B0 = np.linalg.solve(E0, N0[:, n:])
    Bw = np.linalg.solve(E0, L)
    Rx, Ru, Rd = R[:, :n], R[:, n:n + m], R[:, n + m:]
    Cz = Rx + Rd @ A0
    Dzu = Ru + Rd @ B0
    Dzw = Rd @ Bw - np.diag(np.concatenate(cs))
    Cy = np.zeros((len(outputs), n))
    for k, o in enumerate(outputs):
        if o not in states:
            raise ModelError(f"output {o!r} is not a kept state ({', '.join(states)})")
        Cy[k, states.index(o)] = 1.0
    names_w = [f"{p.name.replace('.', '_')}_{k}" for p, r in zip(params, reps) for k in range(r)]
    P = control.ss(A0, np.hstack([Bw, B0]), np.vstack([Cz, Cy]),
                   np.block([[Dzw, Dzu], [np.zeros((len(outputs), nw)), np.zeros((len(outputs), m))]]),
                   states=list(states), inputs=[f"w[{s}]" for s in names_w] + list(inputs),
                   outputs=[f"z[{s}]" for s in names_w] + list(outputs), name="P_parametric")
    blocks = BlockStructure(tuple(Block.real_scalar(r) for r in reps))
    lft = ParametricLFT(P=P, blocks=blocks, parameters=params, repeats=tuple(reps), n_w=nw,
                        states=states, inputs=inputs, outputs=outputs, affine_residual=float(resid))
    # self-check at a seeded interior point: F_u(P, Delta) = E(p)^-1 N(p)
    d = np.random.default_rng(0).uniform(-0.9, 0.9, len(params))
    E1, N1 = at(np.array([p.value(di) for p, di in zip(params, d)]))
    A1, B1, _, _ = lft.evaluate(d)
    ref = np.linalg.solve(E1, N1)
    err = max(np.abs(A1 - ref[:, :n]).max(), np.abs(B1 - ref[:, n:]).max()) / max(np.abs(ref).max(), 1e-300)
    if not err <= 1e-9:
        raise ModelError(f"the LFT does not reproduce the perturbed linear model (relative error {err:.2e})")
    return lft


def study_lft(study, params) -> ParametricLFT:
    """The LFT of a study's attitude model (its vehicle, operating point and linearize section)."""
    from auvctl.linearize import trim
    from auvctl.vehicle.model import build_model

    model = build_model(study.vehicle)
    tp = trim(model, study.spec["operating_point"])
    cfg = study.spec["linearize"]
    return parametric_lft(model, tp.x, tp.u, params, states=cfg["states"], inputs=cfg["inputs"],
                          outputs=cfg["outputs"])
