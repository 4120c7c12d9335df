# NPS AUV II with an axisymmetric, ideal-fluid hull: an open-loop unstable variant of
# the default vehicle (docs/vehicle-model.md, "The axisymmetric ideal-fluid variant").
#
# Two modelling choices, each documented and measured; nothing is fitted to the
# reference study's poles:
#
# 1. Axisymmetric hull. The hull is a body of revolution. Its vertical-plane
#    coefficients are the images of the lateral-plane ones under a 90 degree rotation
#    about body x (y -> z, z -> -y): v -> w, w -> -v, q -> r, r -> -q for velocities,
#    Y -> Z, Z -> -Y, M -> N, N -> -M for forces and moments; a coefficient's image
#    carries the product of the signs of its equation and its factors, e.g.
#    Zwdot = Yvdot, Zqdot = -Yrdot, Mwdot = -Nvdot, Mqdot = Nrdot (full table and
#    derivation in docs/vehicle-model.md). The lateral plane is the source because its
#    data are those of a body of revolution: Yvdot = -0.055 is 0.77 rho V (Lamb's
#    prolate spheroid of the same length and volume: k2 = 0.85), whereas the published
#    Zwdot = -0.24 is 3.4 rho V, more than any body of revolution of this volume has
#    (k2 < 1). Rotation symmetry also makes every coefficient that changes sign under a
#    180 degree rotation vanish (v, w, q, r, Y, Z, M, N odd; u, p, X, K even): the
#    published Ypdot, Kvdot, Krdot, Npdot, Yp, Kv, Kr, Np, ... are left out.
#
# 2. Ideal-fluid hull lift. At first order in the cross-flow the hull is a slender
#    body of revolution in ideal fluid (Munk, NACA Report 184, 1924; Newman, Marine
#    Hydrodynamics, 1977, on slender bodies): it feels no lift, only the forces of its
#    added mass, which the explicit added-mass Coriolis term C_A(nu_r) nu_r supplies
#    (the Munk moment N = (Yvdot - Xudot) u v, M = (Xudot - Zwdot) u w, and the
#    couplings Xwq, Ywp, ...).
#    The fins (unchanged, below) carry all the lift. The published viscous lift and
#    damping of the hull (the part of Yv, Yr, Nv, Nr, ... left after the fins' and
#    C_A's shares) are left out, and so are the published non-linear terms, which the
#    explicit C_A (added-mass couplings) and the strip-theory cross-flow drag (viscous,
#    below) replace. Measured (docs/vehicle-model.md): choice 1 alone leaves the vehicle
#    stable, because the viscous residual of the published Nv (+0.034) cancels 72 % of
#    the lateral Munk moment (-0.047); choice 2 removes it. Each choice alone: stable
#    (1) / three divergent modes with the flat hull's heave added mass (2); both: one
#    divergent sway-yaw mode at +0.550 1/s.
#
# Kept from Healey & Lienard 1993: mass properties, the lateral-plane added mass, the
# axial drag, the roll damping, the fins (sized from the published control
# derivatives), the cross-flow drag profile. Units of every key: docs/spec-reference.md.
# Body frame: origin at the centre of buoyancy, x forward, y starboard, z down.
kind: vehicle
schema_version: 1
name: NPS AUV II (axisymmetric ideal-fluid hull)
description: >
  The NPS AUV II (5.3 m, 53.4 kN, centre of gravity 0.061 m below the centre of
  buoyancy, eight fins) with a body of revolution as its hull: vertical-plane added
  mass mirrored from the lateral plane, added-mass Coriolis forces explicit, no viscous
  hull lift. Open-loop unstable at 3 m/s (a divergent sway-yaw mode).

environment:
  water_density: 1025.0        # kg/m^3
  gravity: 9.81                # m/s^2
  source: "as specs/nps_auv2.yaml (auvctl assumption: sea water at 1025 kg/m^3)"

body:
  # Mass properties as the NPS AUV II (they are not the hull's: the centre of gravity
  # below the centre of buoyancy and the small products of inertia are not
  # rotation-symmetric, and need not be).
  length: 5.3                  # m
  weight: 53400.0              # N   (m = W/g = 5443 kg)
  buoyancy: 53400.0            # N   (neutral)
  center_of_gravity: [0.0, 0.0, 0.061]   # m
  center_of_buoyancy: [0.0, 0.0, 0.0]    # m
  inertia:                     # kg m^2 about the origin, Fossen's sign convention
    Ixx: 2038.0
    Iyy: 13587.0               # = Izz, as a body of revolution needs
    Izz: 13587.0
    Ixy: -13.58
    Iyz: -13.58
    Ixz: -13.58
  source: "Healey & Lienard 1993 (W, B, L, z_G, inertias), as specs/nps_auv2.yaml"

hydrodynamics:
  convention: healey1993       # non-dimensional, factor (rho/2) L^k
  # C_A(nu_r) nu_r is computed from the added mass below (choice 2). Its share of the
  # listed monomials is subtracted (docs/vehicle-model.md); for Xu|u| and Kp it is 0,
  # so nothing is counted twice.
  added_mass_coriolis: explicit
  # Xu|u| and Kp below are Healey's whole-vehicle values; the fins' share is subtracted
  # (Kp: the fins give -0.0028, the hull keeps -0.0082; Xu|u|: 0, the fins have no drag
  # at zero incidence).
  fins_included_in_derivatives: true
  derivatives_speed: 3.0               # m/s, speed of the published data set
  coefficients:
    # --- kept from Healey & Lienard 1993 (invariant under the rotation) ---
    Xu|u|: -3.85e-3            # -Cd0, hull axial drag (as specs/nps_auv2.yaml)
    Kp: -1.1e-2                # roll damping (whole vehicle; hull -0.0082 after the fins' share)
    Xudot: -7.6e-3             # surge added mass (0.11 rho V; spheroid k1 = 0.087)
    Kpdot: -1.0e-3             # roll added inertia
    # --- lateral-plane added mass, Healey & Lienard 1993 (the source plane) ---
    Yvdot: -5.5e-2             # 0.77 rho V (spheroid of equal length and volume: k2 = 0.85)
    Yrdot: 1.2e-3
    Nvdot: 1.2e-3
    Nrdot: -3.4e-3
    # --- vertical-plane added mass: images of the lateral plane (90 deg about x) ---
    Zwdot: -5.5e-2             # = +Yvdot  (Y -> Z: +, v -> w: +)   [published: -2.4e-1]
    Zqdot: -1.2e-3             # = -Yrdot  (Y -> Z: +, r -> -q: -)  [published: -6.8e-3]
    Mwdot: -1.2e-3             # = -Nvdot  (N -> -M: -, v -> w: +)  [published: -6.8e-3]
    Mqdot: -3.4e-3             # = +Nrdot  (N -> -M: -, r -> -q: -) [published: -1.7e-2]
    # --- left out (each vanishes for an axisymmetric, ideal-fluid hull) ---
    # odd under a 180 deg rotation about x (zero for any body of revolution), published:
    #   Ypdot 1.2e-4, Kvdot 1.2e-4, Krdot -3.4e-5, Npdot -3.4e-5 (added mass);
    #   Yp, Kv, Kr, Np, Xpr, Xvp, Yqr, Yvq, Ywr, Yvw, Zpp, Zrr, Zvr, Zvv, Kpq, Kwp,
    #   Mpp, Mrr, Mvr, Mvv, Nqr, Nvq, Nwr, Nvw (velocity terms).
    # viscous hull lift and damping, first order in v, w, q, r (choice 2): Yv, Yr, Zw,
    #   Zq, Muw, Muq, Nv, Nr (their Munk and added-mass parts come from C_A; their fin
    #   parts from the fin model).
    # non-linear terms, replaced by C_A (added-mass couplings, e.g. Xwq = Zwdot,
    #   Ywp = -Zwdot, Kvw = Zwdot - Yvdot = 0) and the cross-flow drag (viscous):
    #   Xpp, Xqq, Xrr, Xwq, Xvr, Xvv, Xww, Ypq, Ywp, Zpr, Zvp, Kqr, Kvq, Kwr, Kvw, Mpr,
    #   Mvp, Npq, Nwp; and the mirrored pitch/heave ones they would imply.
  crossflow_drag:
    drag_coefficient: 0.6      # -, circular-section cross-flow drag
    # x [m] stations from the tail (-3.3) to the nose (+2.0); diameter [m]
    stations:  [-3.3, -2.9, -2.5, -2.1, -1.7, -0.7, 0.3, 1.0, 1.4, 1.7, 1.9, 2.0]
    diameters: [0.323, 0.564, 0.806, 1.048, 1.29, 1.29, 1.29, 1.29, 1.182, 0.921, 0.562, 0.0]
    source: >
      As specs/nps_auv2.yaml (auvctl assumption): a body of revolution, 1.29 m maximum
      diameter, elliptic 1 m nose, 1.6 m tail cone, volume 5.32 m^3 = displacement;
      Cd = 0.6. Circular sections, so the strip integral is rotation-symmetric too.
      Quadratic in the cross-flow: no effect on the linear model.
  source: >
    Healey & Lienard 1993 (Xu|u| = -Cd0, Kp, Xudot, Kpdot and the lateral added mass);
    vertical added mass mirrored from the lateral (90 deg rotation about x); everything
    else left out by the two modelling choices in the header (docs/vehicle-model.md).

# Fins. Positive deflection gives lift along `normal` in still water. Sizing:
# lift slope a = 2 pi AR / (2 + sqrt(AR^2 + 4)) = 2.6 /rad for an aspect ratio of
# 2 (Helmbold; auvctl assumption). Areas follow from the published control
# derivatives: a pair deflected together gives 2 (rho/2) S a u^2 delta, so
#   stern planes: S = |Z_ds| L^2 / (2 a) = 0.073 * 5.3^2 / 5.2 = 0.3943 m^2
#   stern rudders: S = |Y_dr| L^2 / (2 a) = 0.027 * 5.3^2 / 5.2 = 0.1459 m^2
#   bow planes (Z_db/2 per plane): S = |Z_db/2| L^2 / a = 0.1404 m^2
# Longitudinal positions from the moment-to-force ratios:
#   stern planes x = -L M_ds / Z_ds = -2.977 m, rudders x = L N_dr / Y_dr = -2.552 m,
#   bow planes x = -L M_db/2 / Z_db/2 = +1.427 m.
# Drag factors from the published quadratic drag derivatives:
#   k = |X_dd| L^2 / (2 S) per fin of a pair: stern planes (X_dsds = -0.010) 0.356,
#   rudders (X_drdr = -0.010) 0.963, bow planes (X_dbdb/2 = -0.004 per plane) 0.800.
# Bow rudders (top/bottom): not in the published data; auvctl assumption: the bow
# planes' geometry rotated by 90 degrees.
# Spanwise centre of pressure (roll arm): local hull radius (profile above) plus
# 45 % of the span sqrt(AR S): stern planes 0.259 + 0.40 = 0.66 m, stern rudders
# 0.387 + 0.24 = 0.63 m, bow fins 0.583 + 0.24 = 0.82 m (auvctl assumption).
# Limits: 25 deg and 40 deg/s (auvctl assumption within the typical 20-25 deg and
# tens of deg/s, method.md 6; Healey & Lienard do not state them).
fins:
  - {name: bow_top,        position: [1.427, 0.0, -0.82],  normal: [0, 1, 0],  area: 0.1404, lift_slope: 2.6, drag_factor: 0.800, max_angle_deg: 25.0, max_rate_deg_s: 40.0}
  - {name: bow_bottom,     position: [1.427, 0.0, 0.82],   normal: [0, 1, 0],  area: 0.1404, lift_slope: 2.6, drag_factor: 0.800, max_angle_deg: 25.0, max_rate_deg_s: 40.0}
  - {name: bow_port,       position: [1.427, -0.82, 0.0],  normal: [0, 0, -1], area: 0.1404, lift_slope: 2.6, drag_factor: 0.800, max_angle_deg: 25.0, max_rate_deg_s: 40.0}
  - {name: bow_starboard,  position: [1.427, 0.82, 0.0],   normal: [0, 0, -1], area: 0.1404, lift_slope: 2.6, drag_factor: 0.800, max_angle_deg: 25.0, max_rate_deg_s: 40.0}
  - {name: stern_top,      position: [-2.552, 0.0, -0.63], normal: [0, 1, 0],  area: 0.1459, lift_slope: 2.6, drag_factor: 0.963, max_angle_deg: 25.0, max_rate_deg_s: 40.0}
  - {name: stern_bottom,   position: [-2.552, 0.0, 0.63],  normal: [0, 1, 0],  area: 0.1459, lift_slope: 2.6, drag_factor: 0.963, max_angle_deg: 25.0, max_rate_deg_s: 40.0}
  - {name: stern_port,     position: [-2.977, -0.66, 0.0], normal: [0, 0, -1], area: 0.3943, lift_slope: 2.6, drag_factor: 0.356, max_angle_deg: 25.0, max_rate_deg_s: 40.0}
  - {name: stern_starboard, position: [-2.977, 0.66, 0.0], normal: [0, 0, -1], area: 0.3943, lift_slope: 2.6, drag_factor: 0.356, max_angle_deg: 25.0, max_rate_deg_s: 40.0}
fins_source: >
  Geometry calibrated to the control derivatives of Healey & Lienard 1993 (see the
  comments above); lift slope, spans, bow rudders and limits are auvctl assumptions.

# The published control derivatives (non-dimensional, (rho/2) L^2 u^2 for forces,
# (rho/2) L^3 u^2 for moments), used to verify the fin model: the weighted fin
# deflection below must reproduce them (tests/test_vehicle.py, linearize report).
published_control_derivatives:
  - name: "stern planes delta_s (port and starboard together)"
    fins: {stern_port: 1.0, stern_starboard: 1.0}
    derivatives: {Z: -7.3e-2, M: -4.1e-2}
    source: "Healey & Lienard 1993: Z_ds, M_ds"
  - name: "rudder delta_r (stern top and bottom together)"
    fins: {stern_top: 1.0, stern_bottom: 1.0}
    derivatives: {Y: 2.7e-2, N: -1.3e-2}
    source: "Healey & Lienard 1993: Y_dr, N_dr"
  - name: "one bow plane (Z_db/2, M_db/2 per plane; mean of the symmetric pair so roll cancels)"
    fins: {bow_port: 0.5, bow_starboard: 0.5}
    derivatives: {Z: -1.3e-2, M: 3.5e-3}
    source: "Healey & Lienard 1993: Z_db/2, M_db/2"
