"""Tests of the open-loop unstable variant: the NPS AUV II with an axisymmetric,
ideal-fluid hull (specs/nps_auv2_symmetric.yaml) and its study.

Expected values come from the 90 degree rotation about body x (the mirror rule is
derived here from the rotation matrix, not from a hand-written table), from closed
forms of the sway-yaw and heave-pitch sub-blocks (fin lift, Munk moment, rigid-body
and restoring terms written out by hand), and from a central finite-difference
Jacobian of the nonlinear rhs (independent of the complex-step Jacobian of
auvctl.linearize). See docs/vehicle-model.md, "The axisymmetric ideal-fluid variant".
"""

import copy
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from auvctl.cli import main
from auvctl.linearize import jacobians, reduce, trim
from auvctl.spec import builtin_spec_path, load_study, load_vehicle
from auvctl.vehicle.fins import fin_forces
from auvctl.vehicle.hydrodynamics import (
    EQUATIONS, VELOCITIES, HullPolynomial, added_mass_coriolis, crossflow_drag, parse_term,
)
from auvctl.vehicle.model import STATE_NAMES, accelerations, build_model, rhs

SPECS = Path(__file__).resolve().parent.parent / "specs"
KEEP = ["phi", "theta", "psi", "u", "v", "w", "p", "q", "r"]
RHO, L, U0 = 1025.0, 5.3, 3.0  # specs/nps_auv2*.yaml and the study's speed

# The rotation about body x by +90 degrees (y -> z, z -> -y), on (u v w) and (p q r).
R3 = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
T6 = np.block([[R3, np.zeros((3, 3))], [np.zeros((3, 3)), R3]])


def _image(i):
    """Index and sign of the image of component i under T6 (T6 e_i = sign e_j)."""
    j = int(np.flatnonzero(T6[:, i])[0])
    return j, float(T6[j, i])


def _key(term):
    """(row, acceleration or sorted (factor, abs) pairs): one key per monomial."""
    if term.acceleration is not None:
        return term.row, ("dot", term.acceleration)
    return term.row, tuple(sorted(zip(term.factors, term.absolute)))


def _mirror(term):
    """Key and sign of a term's image: the product of the signs of its equation and of
    its factors (an |x| factor carries no sign)."""
    row, sign = _image(term.row)
    if term.acceleration is not None:
        j, s = _image(term.acceleration)
        return (row, ("dot", j)), sign * s
    factors = []
    for f, absolute in zip(term.factors, term.absolute):
        j, s = _image(f)
        factors.append((j, absolute))
        sign *= 1.0 if absolute else s
    return (row, tuple(sorted(factors))), sign


def _table(spec):
    conv = spec["hydrodynamics"]["convention"]
    return {_key(parse_term(n, conv)): (n, v) for n, v in spec["hydrodynamics"]["coefficients"].items()}


def _name(key):
    """A coefficient name (healey1993) for a key."""
    row, body = key
    if body[0] == "dot":
        return EQUATIONS[row] + VELOCITIES[body[1]] + "dot"
    return EQUATIONS[row] + "".join(f"|{VELOCITIES[f]}|" if a else VELOCITIES[f] for f, a in body)


@pytest.fixture(scope="module")
def study():
    return load_study("symmetric_study")


@pytest.fixture(scope="module")
def model(study):
    return build_model(study.vehicle)


@pytest.fixture(scope="module")
def trimmed(study, model):
    return trim(model, study.spec["operating_point"])


def _reduced_A(model, op):
    tp = trim(model, op)
    A, B = jacobians(model, tp.x, tp.u)
    return reduce(A, B, STATE_NAMES, model.input_names, KEEP, model.input_names[:8], KEEP[:3]).A


def _poles(model, op):
    return np.linalg.eigvals(_reduced_A(model, op))


# ----------------------------------------------------------------------------------
# the spec, by name


def test_builtin_names_resolve_to_the_variant():
    # Expected: auvctl.spec resolves built-in names from the file stems in specs/.
    assert builtin_spec_path("symmetric_study") == SPECS / "symmetric_study.yaml"
    assert builtin_spec_path("nps_auv2_symmetric") == SPECS / "nps_auv2_symmetric.yaml"
    st = load_study("symmetric_study")
    assert st.vehicle_path.name == "nps_auv2_symmetric.yaml"
    assert st.vehicle["name"] == "NPS AUV II (axisymmetric ideal-fluid hull)"


def test_study_has_the_designs_and_cases_of_the_default_study(study):
    # Expected: specs/study.yaml section by section (only the vehicle, the name and the
    # campaign's hull parameters differ, the campaign because this hull has no Muw, Nv, ...).
    default = load_study("study")
    for section in ("operating_point", "linearize", "design_smc", "design_mu", "design_lqr", "simulate"):
        assert study.spec[section] == default.spec[section], section
    assert study.spec["campaign"]["scenarios"] == default.spec["campaign"]["scenarios"]


def test_mass_properties_and_fins_are_those_of_the_nps_auv2(study):
    # Expected: specs/nps_auv2.yaml (the variant changes the hull only).
    nps, _ = load_vehicle("nps_auv2")
    for section in ("fins", "published_control_derivatives"):
        assert study.vehicle[section] == nps[section], section
    for section in ("environment", "body"):
        assert {k: v for k, v in study.vehicle[section].items() if k != "source"} == \
            {k: v for k, v in nps[section].items() if k != "source"}, section
    cf, cf0 = study.vehicle["hydrodynamics"]["crossflow_drag"], nps["hydrodynamics"]["crossflow_drag"]
    assert {k: v for k, v in cf.items() if k != "source"} == {k: v for k, v in cf0.items() if k != "source"}


# ----------------------------------------------------------------------------------
# axisymmetry of the hull


def test_mirror_relations_hold_in_the_hull_table(study, model):
    # Expected: every coefficient's image under the 90 degree rotation is in the table
    # with the coefficient's value times the sign (e.g. Zwdot = Yvdot, Zqdot = -Yrdot,
    # Mwdot = -Nvdot, Mqdot = Nrdot); an invariant term (Xu|u|, Kp, Xudot, Kpdot) is its
    # own image with sign +1, and a term that is odd under the 180 degree rotation
    # (its image's image is minus itself), which no body of revolution has, is absent.
    table = _table(study.vehicle)
    conv = study.vehicle["hydrodynamics"]["convention"]
    pairs = 0
    for key, (name, value) in table.items():
        image, sign = _mirror(parse_term(name, conv))
        assert image in table, f"{name}: image {_name(image)} missing"
        assert table[image][1] == pytest.approx(sign * value, rel=1e-12), (name, table[image][0])
        twice, sign2 = _mirror(parse_term(table[image][0], conv))
        assert twice == key and sign * sign2 == 1.0, f"{name} is odd under 180 degrees"
        pairs += image != key
    assert pairs == 8  # four added-mass pairs, counted from both sides
    # the added-mass matrix of the built model is rotation-invariant: T M_A T' = M_A ...
    np.testing.assert_allclose(T6 @ model.M_A @ T6.T, model.M_A, rtol=0, atol=1e-9 * np.abs(model.M_A).max())
    # ... and so is the hull table after the fins' and C_A's shares are subtracted
    for poly in (model.hull, model.hull_published):
        assert set(poly.names) == {"Xu|u|", "Kp"}  # both invariant, each in its own row
        assert np.count_nonzero(poly.coefficients) == 2
    # the published NPS AUV II added mass is not (Zwdot = -0.24 against Yvdot = -0.055)
    nps = build_model(load_vehicle("nps_auv2")[0])
    assert np.abs(T6 @ nps.M_A @ T6.T - nps.M_A).max() > 0.5 * np.abs(nps.M_A).max()


def _hull_force(model, nu):
    """The hull's generalised force: table + added-mass Coriolis + cross-flow drag."""
    return (model.hull.forces(nu) - added_mass_coriolis(nu, model.M_A)
            + crossflow_drag(nu, *model.crossflow[:3], model.rho, model.crossflow[3]))


def test_hull_force_is_rotation_equivariant(model):
    # Expected: for a body of revolution the hull force obeys F(T nu) = T F(nu) for every
    # relative velocity (Fossen's C_A and the strip integral over circular sections are
    # frame-covariant; Xu|u| and Kp are invariant). The default vehicle's hull is not.
    rng = np.random.default_rng(7)
    for _ in range(20):
        nu = rng.normal(size=6) * np.array([3.0, 0.5, 0.5, 0.3, 0.3, 0.3])
        nu[0] = abs(nu[0]) + 1.0
        F = _hull_force(model, nu)
        np.testing.assert_allclose(_hull_force(model, T6 @ nu), T6 @ F, rtol=1e-12, atol=1e-9 * np.abs(F).max())
    nps = build_model(load_vehicle("nps_auv2")[0])
    nu = np.array([3.0, 0.2, 0.1, 0.05, 0.04, 0.03])
    F = nps.hull.forces(nu) + crossflow_drag(nu, *nps.crossflow[:3], nps.rho, nps.crossflow[3])
    G = nps.hull.forces(T6 @ nu) + crossflow_drag(T6 @ nu, *nps.crossflow[:3], nps.rho, nps.crossflow[3])
    assert np.abs(G - T6 @ F).max() > 0.1 * np.abs(F[1:]).max()


def _force_jacobian(fun, nu0):
    """d fun / d nu at nu0 by complex step (6 x 6)."""
    J = np.empty((6, 6))
    for j in range(6):
        x = nu0.astype(complex)
        x[j] += 1e-30j
        J[:, j] = np.imag(fun(x)) / 1e-30
    return J


def test_vertical_block_is_the_mirrored_lateral_block_apart_from_fins_and_restoring(model, trimmed):
    # Expected (axisymmetry): with S = diag(1, -1), the heave/pitch blocks on (w, q) equal
    # S (sway/yaw block on (v, r)) S, both for the mass matrix M = M_RB + M_A and for the
    # force Jacobian d(M nu')/d nu without the fins. That Jacobian holds the hull (C_A,
    # including the Munk moments N_v = (Yvdot - Xudot) u, M_w = (Xudot - Zwdot) u, which
    # mirror each other because Zwdot = Yvdot) and the rigid-body Coriolis terms (Y: -m u r,
    # Z: +m u q). Two things break the symmetry, and only these: the fins (stern planes
    # 2.7 times the rudders' area) and the restoring moment (on theta, not on nu).
    x0, u0 = trimmed.x, trimmed.u
    delta, tau, cur, cur_dot = model.split_input(u0)

    def total(nu):
        return model.M @ accelerations(model, x0[:6], nu, delta, tau, cur, cur_dot)

    def fins(nu):
        return fin_forces(nu, delta, model.fins, model.rho)

    nu0 = x0[6:]
    J, Jf = _force_jacobian(total, nu0), _force_jacobian(fins, nu0)
    lat, ver = np.ix_([1, 5], [1, 5]), np.ix_([2, 4], [2, 4])
    S = np.diag([1.0, -1.0])
    np.testing.assert_allclose(model.M[ver], S @ model.M[lat] @ S, rtol=1e-12)
    rest = J - Jf
    np.testing.assert_allclose(rest[ver], S @ rest[lat] @ S, rtol=1e-10, atol=1e-9 * np.abs(rest).max())
    # the fins are what differs (so the statement above is not vacuous)
    assert np.abs(Jf[ver] - S @ Jf[lat] @ S).max() > 0.5 * np.abs(Jf[lat]).max()
    # and the restoring moment acts in pitch only: d(M nu')/d theta = -W z_G, d/d psi = 0
    x = x0.astype(complex)
    x[4] += 1e-30j
    dM = np.imag(model.M @ accelerations(model, x[:6], x[6:], delta, tau, cur, cur_dot)) / 1e-30
    assert dM[4] == pytest.approx(-model.weight * model.r_g[2], rel=1e-12)


# ----------------------------------------------------------------------------------
# the poles: closed forms of the 2x2 / 3x3 sub-blocks


def _fin_sums(model, normal_axis):
    """sum of S_i a_i, S_i a_i x_i, S_i a_i x_i^2 over the fins whose lift is along the axis."""
    f = model.fins
    sel = np.abs(f.normal[:, normal_axis]) > 0.99
    sa = f.area[sel] * f.lift_slope[sel]
    x = f.position[sel, 0]
    return sa.sum(), (sa * x).sum(), (sa * x * x).sum()


def _ideal_fluid_derivatives(model, c):
    """Whole-vehicle linear derivatives (healey1993, non-dimensional) of a hull without
    viscous lift, in closed form: fins F = -(rho/2) S a U v_n per fin (v_n = v + r x for
    the rudder-type fins, -(w - q x) for the plane-type fins), plus C_A at (U, 0, ...):
    Y = Xudot u r, N = (Yvdot - Xudot) u v + Yrdot u r, Z = -Xudot u q,
    M = (Xudot - Zwdot) u w - Zqdot u q (Fossen 1994 eq. 2.126 expanded to first order)."""
    s, sx, sxx = _fin_sums(model, 1)
    t, tx, txx = _fin_sums(model, 2)
    return {"Yv": -s / L**2, "Yr": -sx / L**3 + c["Xudot"],
            "Nv": -sx / L**3 + c["Yvdot"] - c["Xudot"], "Nr": -sxx / L**4 + c["Yrdot"],
            "Zw": -t / L**2, "Zq": tx / L**3 - c["Xudot"],
            "Mw": tx / L**3 + c["Xudot"] - c["Zwdot"], "Mq": -txx / L**4 - c["Zqdot"]}


def _sway_yaw(model, d, c):
    """Eigenvalues of M2 [v r]' = D2 [v r] (roll and surge neglected), qk = rho/2 L^k:
    M2 = [[m - Yvdot q3, -Yrdot q4], [-Nvdot q4, Izz - Nrdot q5]],
    D2 = U [[Yv q2, Yr q3 - m], [Nv q3, Nr q4]] (rigid body: Y = -m u r)."""
    q2, q3, q4, q5 = (0.5 * RHO * L**k for k in (2, 3, 4, 5))
    m, I = model.mass, model.inertia[2, 2]
    M2 = np.array([[m - c["Yvdot"] * q3, -c["Yrdot"] * q4], [-c["Nvdot"] * q4, I - c["Nrdot"] * q5]])
    D2 = U0 * np.array([[d["Yv"] * q2, d["Yr"] * q3 - m], [d["Nv"] * q3, d["Nr"] * q4]])
    return np.linalg.eigvals(np.linalg.solve(M2, D2))


def _heave_pitch(model, d, c):
    """Eigenvalues of the (w, q, theta) block (roll and surge neglected):
    M3 = [[m - Zwdot q3, -Zqdot q4, 0], [-Mwdot q4, Iyy - Mqdot q5, 0], [0, 0, 1]],
    D3 = [[U Zw q2, U (Zq q3 + m), 0], [U Mw q3, U Mq q4, -W z_G], [0, 1, 0]]
    (rigid body: Z = +m u q; restoring M = -W z_G sin(theta), Fossen 1994 eq. 2.167)."""
    q2, q3, q4, q5 = (0.5 * RHO * L**k for k in (2, 3, 4, 5))
    m, I = model.mass, model.inertia[1, 1]
    M3 = np.array([[m - c["Zwdot"] * q3, -c["Zqdot"] * q4, 0], [-c["Mwdot"] * q4, I - c["Mqdot"] * q5, 0],
                   [0, 0, 1]])
    D3 = np.array([[U0 * d["Zw"] * q2, U0 * (d["Zq"] * q3 + m), 0],
                   [U0 * d["Mw"] * q3, U0 * d["Mq"] * q4, -model.weight * model.r_g[2]],
                   [0, 1, 0]])
    return np.linalg.eigvals(np.linalg.solve(M3, D3))


def _near(poles, values, rel):
    for v in values:
        assert np.min(np.abs(poles - v)) < rel * abs(v), (v, np.sort_complex(poles))


def _central_difference_A(model, x0, u0, h=1e-6):
    """A = df/dx by central differences of the nonlinear rhs (independent of the
    complex-step Jacobian used by auvctl.linearize)."""
    A = np.empty((12, 12))
    for j in range(12):
        e = np.zeros(12)
        e[j] = h
        A[:, j] = (rhs(0.0, x0 + e, u0, model) - rhs(0.0, x0 - e, u0, model)) / (2 * h)
    return A


def test_linearisation_has_one_divergent_sway_yaw_mode(study, model, trimmed):
    # Expected: (1) the eigenvalues of a central finite-difference Jacobian of the rhs
    # (all nine, to 1e-6); (2) the closed form of the sway-yaw block with the ideal-fluid
    # derivatives (_ideal_fluid_derivatives, _sway_yaw): one real pole near +0.5504; the
    # roll coupling it neglects (z_G, products of inertia) moves it by 2e-4 relative.
    op = study.spec["operating_point"]
    A = _reduced_A(model, op)
    poles = np.linalg.eigvals(A)
    si = [STATE_NAMES.index(s) for s in KEEP]
    A_fd = _central_difference_A(model, trimmed.x, trimmed.u)[np.ix_(si, si)]
    np.testing.assert_allclose(np.sort_complex(poles), np.sort_complex(np.linalg.eigvals(A_fd)),
                               rtol=1e-6, atol=1e-7)
    unstable = poles[poles.real > 1e-9]
    assert len(unstable) == 1 and abs(unstable[0].imag) < 1e-12
    c = study.vehicle["hydrodynamics"]["coefficients"]
    lam = _sway_yaw(model, _ideal_fluid_derivatives(model, c), c)
    assert lam.real.max() == pytest.approx(unstable[0].real, rel=1e-3)
    _near(poles, lam, 2e-3)
    # the mode lives in v, psi, r (the bar chart of the linearize stage)
    w, V = np.linalg.eig(A)
    shape = np.abs(V[:, np.argmax(w.real)])
    shape /= shape.max()
    assert {KEEP[i] for i in np.flatnonzero(shape > 0.1)} == {"v", "psi", "r"}


def test_heave_pitch_block_is_stable_and_matches_its_closed_form(study, model):
    # Expected: the closed form of the (w, q, theta) block with the ideal-fluid derivatives:
    # a stable real pole and a stable pair; the larger stern planes (2.7 times the rudders'
    # area) and the restoring moment outweigh the mirrored Munk moment 0.047.
    c = study.vehicle["hydrodynamics"]["coefficients"]
    lam = _heave_pitch(model, _ideal_fluid_derivatives(model, c), c)
    assert lam.real.max() < 0
    _near(_poles(model, study.spec["operating_point"]), lam, 2e-3)


def _with_table(spec, coefficients, explicit):
    v = copy.deepcopy(spec)
    v["hydrodynamics"]["coefficients"] = coefficients
    v["hydrodynamics"]["added_mass_coriolis"] = "explicit" if explicit else "in_derivatives"
    return v


def _lateral_index(d, model):
    """Straight-line stability index Yv Nr - Nv (Yr - m') of the sway-yaw block: with
    Yv, Nr < 0 the 2x2 block is stable iff it is > 0 (det D2 > 0)."""
    m_nd = model.mass / (0.5 * RHO * L**3)
    return d["Yv"] * d["Nr"] - d["Nv"] * (d["Yr"] - m_nd)


def test_stability_index_changes_sign_with_the_ideal_fluid_hull(study, model):
    # Expected (closed form): published lateral derivatives (Healey & Lienard 1993)
    # 0.0016 - 0.0003 = +0.00129 (stable); ideal-fluid lateral derivatives
    # 0.00037 - 0.00302 = -0.00265: the Munk moment outweighs the fins, a divergent mode.
    pub = load_vehicle("nps_auv2")[0]["hydrodynamics"]["coefficients"]
    assert _lateral_index(pub, model) == pytest.approx(0.00129, abs=1e-5)
    c = study.vehicle["hydrodynamics"]["coefficients"]
    assert _lateral_index(_ideal_fluid_derivatives(model, c), model) == pytest.approx(-0.00265, abs=1e-5)


def _mirrored_published(nps):
    """The first candidate: the published table with every Z and M coefficient replaced
    by the image of its Y or N counterpart (X and K rows as published)."""
    pub = nps["hydrodynamics"]["coefficients"]
    table = _table(nps)
    mirrored = {n: v for n, v in pub.items() if n[0] not in "ZM"}
    for n, v in pub.items():
        if n[0] in "YN":
            key, sign = _mirror(parse_term(n, "healey1993"))
            mirrored[table.get(key, (_name(key),))[0]] = sign * v
    return mirrored


def test_axisymmetric_hull_alone_leaves_the_vehicle_stable(model):
    # Expected: the first candidate (_mirrored_published: Zw = Yv, Muw = -Nv, Zq = -Yr,
    # Muq = Nr, Zwdot = Yvdot, Zvp = -Ywp, ...) is stable with or without explicit C_A:
    # the lateral plane is (index +0.00129, test above), mirroring carries the same
    # derivatives to the vertical plane, and the restoring moment adds to them there. Its
    # heave-pitch poles match the closed form with the mirrored published derivatives.
    nps, _ = load_vehicle("nps_auv2")
    op = load_study("study").spec["operating_point"]
    mirrored = _mirrored_published(nps)
    assert mirrored["Zw"] == -0.1 and mirrored["Muw"] == 7.4e-3 and mirrored["Zq"] == -0.03
    assert mirrored["Muq"] == -0.016 and mirrored["Zwdot"] == -0.055 and mirrored["Zvp"] == -0.23
    for explicit in (False, True):
        vehicle = build_model(_with_table(nps, mirrored, explicit))
        poles = _poles(vehicle, op)
        assert poles.real.max() < 1e-9
        lam = _heave_pitch(vehicle, mirrored | {"Mw": mirrored["Muw"], "Mq": mirrored["Muq"]}, mirrored)
        assert lam.real.max() < 0
        _near(poles, lam, 2e-2)


def test_axisymmetric_hull_without_its_fins_mirrored_is_stable_too():
    # Expected: the same candidate done at the level of the hull alone (the published
    # derivatives minus the fins' and C_A's shares, auvctl.vehicle.model), each plane
    # then getting its own fins: the vertical plane gets the larger stern planes, so it is
    # more stable than the lateral one; the lateral plane is as published (index > 0).
    nps, _ = load_vehicle("nps_auv2")
    op = load_study("study").spec["operating_point"]
    base = build_model(_with_table(nps, dict(nps["hydrodynamics"]["coefficients"]), True))
    res = base.hull  # viscous residual of every published monomial
    cols = {}
    for k, name in enumerate(res.names):
        term = parse_term(name, "healey1993")
        if EQUATIONS[term.row] in "ZM":
            continue
        cols[_key(term)] = res.coefficients[:, k]
        if EQUATIONS[term.row] in "YN":
            key, sign = _mirror(term)
            col = np.zeros(6)
            col[key[0]] = sign * res.coefficients[term.row, k]
            cols[key] = col
    keys = list(cols)
    poly = HullPolynomial(
        tuple(_name(k) for k in keys), np.array([cols[k] for k in keys]).T,
        np.array([k[1][0][0] for k in keys]), np.array([k[1][1][0] for k in keys]),
        np.array([k[1][0][1] for k in keys]), np.array([k[1][1][1] for k in keys]))
    # added mass: the lateral (and invariant) entries and their images
    M_A = np.zeros((6, 6))
    source = (0, 1, 3, 5)
    for i in source:
        for j in source:
            (ii, si), (jj, sj) = _image(i), _image(j)
            M_A[i, j] = base.M_A[i, j]
            M_A[ii, jj] = si * sj * base.M_A[i, j]
    # (the published entries odd under 180 degrees, Ypdot, Kvdot, Krdot, Npdot, are carried
    # over and mirrored too, so this M_A is mirrored but not rotation-invariant)
    assert M_A[2, 2] == base.M_A[1, 1] and M_A[4, 4] == base.M_A[5, 5] and M_A[2, 4] == -base.M_A[1, 5]
    M = base.M_RB + M_A
    sym = replace(base, hull=poly, M_A=M_A, M=M, M_inv=np.linalg.inv(M))
    poles = _poles(sym, op)
    assert poles.real.max() < 1e-9
    # the lateral plane is the published one: the default vehicle's modes that do not
    # move theta, w or q (sway, yaw, roll) are poles of this vehicle too
    A0 = _reduced_A(build_model(nps), op)
    w0, V0 = np.linalg.eig(A0)
    shapes = np.abs(V0) / np.abs(V0).max(axis=0)
    lateral = [w0[k] for k in range(9) if shapes[[1, 5, 7], k].max() < 1e-2 and abs(w0[k]) > 1e-9]
    assert len(lateral) >= 3
    _near(poles, lateral, 1e-3)


def test_ideal_fluid_hull_alone_gives_three_divergent_modes(study, model):
    # Expected: the ideal-fluid choice without axisymmetry (the variant's hull with the
    # published NPS AUV II added mass, Zwdot = -0.24) diverges in both planes: the sway-yaw
    # pole of the variant (same lateral added mass) and the two real heave-pitch poles of
    # the closed form with the published vertical added mass (Munk moment
    # Xudot - Zwdot = 0.232 against the fins' -0.034).
    pub = load_vehicle("nps_auv2")[0]["hydrodynamics"]["coefficients"]
    table = {n: v for n, v in study.vehicle["hydrodynamics"]["coefficients"].items() if not n.endswith("dot")}
    table.update({n: v for n, v in pub.items() if n.endswith("dot")})
    poles = _poles(build_model(_with_table(study.vehicle, table, True)), study.spec["operating_point"])
    unstable = np.sort(poles[poles.real > 1e-9].real)
    d = _ideal_fluid_derivatives(model, pub)
    expected = np.sort(np.concatenate([_sway_yaw(model, d, pub), _heave_pitch(model, d, pub)]).real)
    expected = expected[expected > 0]
    assert len(unstable) == 3
    np.testing.assert_allclose(unstable, expected, rtol=2e-3)


def test_cli_linearize_symmetric_study(tmp_path):
    # Expected: the built-in name runs through the CLI; the manifest carries the trim
    # force of the default vehicle (same drag, closed form Cd0 (rho/2) L^2 U^2 = 498.83 N)
    # and one unstable, controllable and observable pole (value: the tests above).
    from auvctl.artifacts import read_artifact

    out = tmp_path / "sym"
    result = CliRunner().invoke(main, ["linearize", "symmetric_study", "-o", str(out)])
    assert result.exit_code == 0, result.output
    summary = read_artifact(out / "linearize.yaml").summary
    assert summary["trim"]["free_inputs"]["tau_X"] == pytest.approx(3.85e-3 * 0.5 * RHO * L**2 * U0**2, rel=1e-12)
    unstable = [p for p in summary["poles"] if p["kind"] == "unstable"]
    assert len(unstable) == 1 and unstable[0]["re"] == pytest.approx(0.5503, abs=1e-4)
    assert unstable[0]["controllable"] and unstable[0]["observable"]
