"""Spec files: loading, validation, canonical hashing.

Two kinds of YAML spec (``yaml.safe_load`` only):

- a **vehicle spec** (``kind: vehicle``): mass properties, hull coefficients,
  the fins; every number with its unit in the schema and a source in the file;
- a **study spec** (``kind: study``): which vehicle (a path relative to the
  study file, or the name of a built-in spec), the operating point and the
  settings of each pipeline stage.

Validation happens once, when the spec is loaded; afterwards stages work on
plain, checked dictionaries. Built-in specs ship inside the package
(``auvctl.specs``) and are addressed by name, e.g. ``study`` or ``nps_auv2``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from . import limits
from . import schema as s
from .artifacts import canonical_hash
from .errors import SpecError
from .package_data import data_folder
from .yaml_file import MAX_SPEC_BYTES, MAX_YAML_DEPTH, MAX_YAML_NODES, read_yaml  # noqa: F401
from .overrides import (DERIVED_DROPPED, STUDY_ROW, VARIANT_SECTIONS, operating_point_override, variant_document,
                        variant_error)
from .schedule import MAX_POINTS as SCHEDULE_MAX_POINTS, check_schedule, schedule_points
from .vehicle.hydrodynamics import parse_term

__all__ = [
    "VEHICLE_SCHEMA",
    "STUDY_SCHEMA",
    "Study",
    "load_study",
    "load_vehicle",
    "read_yaml",
    "canonical_hash",
    "builtin_spec_path",
    "builtin_spec_folder",
    "resolve_vehicle",
    "check_campaign_samples",
    "DEFAULT_STUDY",
    "DEFAULTED_SECTIONS",
    "SLUG_PATTERN",
    "SAMPLE_TIME_RANGE",
    "MAX_TIME_S",
    "MAX_CAMPAIGN_SAMPLES",
    "MAX_ROBUST_PARAMETERS",
    "ROBUST_CHANNELS",
    "ROBUST_FREQUENCY",
    "MAX_SPEC_BYTES",
    "MAX_YAML_DEPTH",
    "MAX_YAML_NODES",
    "SLUG_RULE",
    "MAX_VARIANTS",
    "point_study",
    "point_studies",
]

DEFAULT_STUDY = "study"

_SOURCE = s.Text(doc="where the numbers of this section come from (paper, table, or 'auvctl assumption: why')")

#: rule for names that become file or folder names (the study name is the default output folder)
SLUG_PATTERN = r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}"
SLUG_RULE = ("1 to 64 characters: letters, digits, '_', '-', '.', starting with a letter or digit "
             "(no '/', no '..', not absolute)")
_NAME_PATTERN = r"[A-Za-z][A-Za-z0-9_]{0,31}"
_NAME_RULE = "1 to 32 characters: letters, digits, '_', starting with a letter"

_PI = 3.1416  # rad, just above pi: attitude and reference angles stay within +/- this

_INERTIA = s.Record({
    "Ixx": s.positive("kg m^2", "moment of inertia about body x through the origin", maximum=1e9),
    "Iyy": s.positive("kg m^2", "moment of inertia about body y", maximum=1e9),
    "Izz": s.positive("kg m^2", "moment of inertia about body z", maximum=1e9),
    "Ixy": s.Optional(s.Number("kg m^2", "product of inertia (Fossen sign convention)", minimum=-1e9,
                               maximum=1e9), 0.0),
    "Iyz": s.Optional(s.Number("kg m^2", "product of inertia", minimum=-1e9, maximum=1e9), 0.0),
    "Ixz": s.Optional(s.Number("kg m^2", "product of inertia", minimum=-1e9, maximum=1e9), 0.0),
})

_FIN = s.Record({
    "name": s.Text(doc="fin name, e.g. stern_port; signals are called delta_<name>", max_length=32,
                   pattern=_NAME_PATTERN, rule=_NAME_RULE),
    "position": s.Vector(3, "m", "centre of pressure in the body frame (x fwd, y stbd, z down)",
                         minimum=-100.0, maximum=100.0),
    "normal": s.Vector(3, "-", "lift direction for a positive deflection (normalised)", minimum=-1.0,
                       maximum=1.0),
    "area": s.positive("m^2", "planform area", maximum=100.0),
    "lift_slope": s.positive("1/rad", "lift-curve slope dC_L/d(alpha)", maximum=20.0),
    "drag_factor": s.non_negative("1/rad^2", "induced-drag factor k, C_D = k alpha^2", maximum=100.0),
    "max_angle_deg": s.Number("deg", "deflection limit |delta| <= max", minimum=0.0,
                              exclusive_minimum=True, maximum=90.0),
    "max_rate_deg_s": s.positive("deg/s", "deflection rate limit", maximum=10000.0),
})

_CROSSFLOW = s.Record({
    "drag_coefficient": s.positive("-", "cross-flow drag coefficient of the hull section", maximum=10.0),
    "stations": s.Vector(None, "m", "hull stations along body x (increasing)", minimum=-100.0, maximum=100.0),
    "diameters": s.Vector(None, "m", "hull diameter at each station", minimum=0.0, maximum=100.0),
    "source": _SOURCE,
})


VEHICLE_SCHEMA = s.Record({
    "kind": s.Choice(("vehicle",), doc="spec kind"),
    "schema_version": s.Choice((1,), doc="vehicle spec schema version"),
    "name": s.Text(doc="vehicle name", max_length=200),
    "description": s.Optional(s.Text(doc="free text"), ""),
    "environment": s.Record({
        "water_density": s.Number("kg/m^3", "water density rho", minimum=500.0, maximum=2000.0),
        "gravity": s.positive("m/s^2", "gravitational acceleration g", maximum=100.0),
        "source": _SOURCE,
    }),
    "body": s.Record({
        "length": s.positive("m", "reference length L of the coefficients", maximum=1000.0),
        "weight": s.positive("N", "weight W = m g", maximum=1e10),
        "buoyancy": s.positive("N", "buoyancy B", maximum=1e10),
        "center_of_gravity": s.Vector(3, "m", "r_G in the body frame", minimum=-100.0, maximum=100.0),
        "center_of_buoyancy": s.Vector(3, "m", "r_B in the body frame", minimum=-100.0, maximum=100.0),
        "inertia": _INERTIA,
        "source": _SOURCE,
    }),
    "hydrodynamics": s.Record({
        "convention": s.Choice(("healey1993", "dimensional"),
                               doc="healey1993: non-dimensional with (rho/2) L^k; dimensional: SI"),
        "added_mass_coriolis": s.Choice(("in_derivatives", "explicit"),
                                        doc="whether C_A(nu_r) is inside the published derivatives or added explicitly"),
        "fins_included_in_derivatives": s.Boolean(
            doc="true if the published hull derivatives describe the whole vehicle, fins included "
                "(their share is then subtracted)"),
        "derivatives_speed": s.positive("m/s", "speed at which the fins' share is evaluated", maximum=100.0),
        "coefficients": s.MapOf(s.Number("see convention", "hydrodynamic coefficient"),
                                doc="hull coefficients by name"),
        "crossflow_drag": s.Optional(_CROSSFLOW, None),
        "source": _SOURCE,
    }),
    "fins": s.ListOf(_FIN, min_length=1, max_length=64, doc="the individual fins"),
    "fins_source": _SOURCE,
    "published_control_derivatives": s.Optional(s.ListOf(s.Record({
        "name": s.Text(doc="what the published derivative describes, e.g. 'stern planes delta_s'",
                       max_length=200),
        "fins": s.MapOf(s.Number("-", "weight of this fin in the paired deflection", minimum=-10.0,
                                 maximum=10.0)),
        "derivatives": s.MapOf(s.Number("see convention", "published derivative")),
        "source": _SOURCE,
    }), max_length=64), []),
})


_STATE = s.Choice(("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r"))

_OPERATING_POINT = s.Record({
    "speed": s.positive("m/s", "surge speed u of the straight-and-level operating point", maximum=50.0),
    "attitude": s.Optional(s.Vector(3, "rad", "phi, theta, psi at the operating point", minimum=-_PI,
                                    maximum=_PI), [0.0, 0.0, 0.0]),
    "current": s.Optional(s.Vector(3, "m/s", "water current (uc, vc, wc) in the body frame", minimum=-10.0,
                                   maximum=10.0), [0.0, 0.0, 0.0]),
    "fins": s.Optional(s.MapOf(s.Number("rad", "fixed fin deflection", minimum=-1.5708, maximum=1.5708),
                               doc="fixed deflection of fins by name (the others at 0 unless free)"), {}),
    "free_tau": s.Optional(s.ListOf(s.Choice(("X", "Y", "Z", "K", "M", "N")), unique=True, max_length=6,
                                    doc="generalised forces the trim solves for"), ["X"]),
    "free_fins": s.Optional(s.ListOf(s.Text(max_length=32), unique=True, max_length=64,
                                     doc="fins whose deflection the trim solves for"), []),
    "trim_tolerance": s.Optional(s.positive("mixed (m/s^2, rad/s^2)", "max |nu'| accepted at trim",
                                            maximum=1.0), 1e-9),
})

_LINEARIZE = s.Record({
    "states": s.Optional(s.ListOf(_STATE, min_length=1, max_length=12, unique=True,
                                  doc="states of the reduced linear model"),
                         ["phi", "theta", "psi", "u", "v", "w", "p", "q", "r"]),
    "inputs": s.Optional(s.ListOf(s.Text(max_length=40), min_length=1, max_length=70, unique=True,
                                  doc="inputs of the linear model (delta_<fin>, tau_X..tau_N); null: every fin"),
                         None),
    "outputs": s.Optional(s.ListOf(_STATE, min_length=1, max_length=12, unique=True,
                                   doc="measured outputs (the controlled attitude)"),
                          ["phi", "theta", "psi"]),
    "frequency": s.Optional(s.Record({
        "min": s.positive("rad/s", "lowest frequency of the grid", maximum=1e6),
        "max": s.positive("rad/s", "highest frequency", maximum=1e6),
        "points": s.Integer(minimum=10, maximum=100000, doc="number of log-spaced points"),
    }), {"min": 1e-3, "max": 1e2, "points": 300}),
    "slow_modes": s.Optional(s.Integer(minimum=0, maximum=12, doc="how many slowest stable modes to detail"), 3),
})

#: controller sample times [s]: from 0.1 ms (10 kHz) to 1 s
SAMPLE_TIME_RANGE = (1e-4, 1.0)


def _sample_time(doc):
    return s.Number("s", doc, minimum=SAMPLE_TIME_RANGE[0], maximum=SAMPLE_TIME_RANGE[1])



#: the Kalman estimator of design_smc and design_lqr (one definition: the same estimator, the same defaults)
_ESTIMATOR = s.Optional(s.Record({
    "W_diagonal": s.Optional(s.Vector(None, "mixed", "process-noise intensity diag (state order)",
                                      minimum=0.0, maximum=1e12),
                             [100.0, 100.0, 100.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0]),
    "V_diagonal": s.Optional(s.Vector(None, "rad^2 s", "measurement-noise intensity diag (output order)",
                                      minimum=0.0, exclusive_minimum=True, maximum=1e12),
                             [0.1, 0.1, 0.1]),
    "noise_discretisation": s.Optional(s.Choice(("van_loan", "euler"), doc="discretisation of the process "
                                                "noise: exact (Van Loan) or Euler (G W G' dt)"), "van_loan"),
}), {"W_diagonal": [100.0, 100.0, 100.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0],
     "V_diagonal": [0.1, 0.1, 0.1], "noise_discretisation": "van_loan"})

_DESIGN_SMC = s.Record({
    "allocation": s.Optional(s.Choice(("svd", "fins", "matrix"),
                                      doc="fin allocation: svd (minimum-norm over the range of B), fins "
                                          "(none: B must have full column rank), matrix (allocation_matrix)"),
                             "svd"),
    "allocation_matrix": s.Optional(s.Matrix(doc="fins x virtual inputs, u_fins = T v", minimum=-1e6,
                                             maximum=1e6), None),
    "virtual_input_names": s.Optional(s.ListOf(s.Text(max_length=40), unique=True, max_length=70,
                                               doc="names of the columns of allocation_matrix"), None),
    "rank_tolerance": s.Optional(s.positive("-", "relative singular-value tolerance for rank(B)", maximum=0.5),
                                 1e-6),
    "surface": s.Optional(s.Choice(("lqr", "poles"), doc="quadratic minimisation or pole placement"), "lqr"),
    "Q_diagonal": s.Optional(s.Vector(None, "mixed", "diag of the surface weight Q (state order of the "
                                                    "linear model)", minimum=0.0, maximum=1e12),
                             [100.0, 100.0, 100.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]),
    "sliding_poles": s.Optional(s.Vector(None, "1/s", "real sliding poles for surface: poles", minimum=-1e4,
                                         maximum=1e4), None),
    "phi_lambda": s.Optional(s.positive("1/s", "range-space dynamics Phi = -phi_lambda I (default: the "
                                               "largest |Re| of the sliding poles)", maximum=1e4), None),
    "rho": s.Optional(s.positive("rad", "unit vector gain (2-norm of the switched virtual input)",
                                 maximum=100.0), 0.1),
    "delta": s.Optional(s.non_negative("-", "boundary-layer smoothing of ||M e||", maximum=100.0), 0.01),
    "feedforward": s.Optional(s.Boolean(doc="add the reference feed-forward -pinv(B_v) A x_ref"), False),
    "sample_time": s.Optional(_sample_time("controller and estimator sample time"), 0.01),
    "estimator": _ESTIMATOR,
    "integral_action": s.Optional(s.Record({
        "enabled": s.Optional(s.Boolean(doc="append integrators x_I' = r - y_m of the measured outputs to the "
                                            "state the surface and the law are designed on"), False),
        "Q_diagonal": s.Optional(s.Vector(None, "1/s^2 (per (rad s)^2, beside Q_diagonal per rad^2)",
                                          "surface weight of each output's integrator (output order); "
                                          "q_I = q omega_I^2 puts the integral poles near -omega_I",
                                          minimum=0.0, exclusive_minimum=True, maximum=1e12),
                                 [4.0, 4.0, 4.0]),
    }), {"enabled": False, "Q_diagonal": [4.0, 4.0, 4.0]}),
    "uncertainty": s.Optional(s.Record({
        "k_u": s.Optional(s.non_negative("-", "relative fin-effectiveness error bound ||D|| (< 1)",
                                         maximum=0.999), 0.0),
        "alpha": s.Optional(s.non_negative("-", "matched state-proportional error bound", maximum=1e6), 0.0),
        "beta": s.Optional(s.non_negative("rad", "matched bounded disturbance", maximum=100.0), 0.0),
    }), {"k_u": 0.2, "alpha": 0.0, "beta": 0.0}),
})

_DESIGN_LQR = s.Record({
    # Bryson's rule (auvctl.design.lqr): Q_ii = 1 / (largest accepted value)^2, R_jj = 1 / (fin_fraction x
    # the fin's angle limit)^2; the defaults are auvctl assumptions (issue 12: the classical baseline)
    "bryson": s.Optional(s.Record({
        "attitude": s.Optional(s.positive("rad", "largest accepted phi, theta, psi deviation", maximum=_PI), 0.02),
        "velocity": s.Optional(s.positive("m/s", "largest accepted u, v, w deviation", maximum=50.0), 1.0),
        "rate": s.Optional(s.positive("rad/s", "largest accepted p, q, r", maximum=10.0), 0.1),
        "integral": s.Optional(s.Vector(None, "rad s", "largest accepted integral of each attitude error, one "
                                                      "per linearize.outputs", minimum=0.0, exclusive_minimum=True,
                                        maximum=1e4, max_length=12), [0.05, 0.5, 0.5]),
        "fin_fraction": s.Optional(s.positive("-", "largest accepted fin deflection as a fraction of each fin's "
                                                   "angle limit (vehicle max_angle_deg)", maximum=1.0), 0.5),
    }), {"attitude": 0.02, "velocity": 1.0, "rate": 0.1, "integral": [0.05, 0.5, 0.5], "fin_fraction": 0.5}),
    "anti_windup_time": s.Optional(s.non_negative("s", "back-calculation time constant of the integrators "
                                                       "against the fin angle limit (0: none; else >= sample_time)",
                                                  maximum=1e4), 10.0),
    "sample_time": s.Optional(_sample_time("controller and estimator sample time"), 0.01),
    "estimator": _ESTIMATOR,  # the same Kalman estimator as design_smc (same defaults)
})

_BOUND = s.Record({
    "log10_corner_freq": s.Number("log10(rad/s)", "corner frequency of the straight-line bound",
                                  minimum=-6.0, maximum=6.0),
    "level_db": s.Number("dB", "flat level (above the corner if rising, below it if falling)",
                         minimum=-300.0, maximum=300.0),
    "slope_db_per_decade": s.Number("dB/decade", "+20 n rising up to the corner, -20 n falling above it",
                                    minimum=-160.0, maximum=160.0),
    "floor_db": s.Number("dB", "where the sloped part levels off (keeps the weight proper and stable)",
                         minimum=-300.0, maximum=300.0),
})

#: design_mu.actuator_aware: the bound on M_o from the fins (auvctl.design.actuator_weights), the S_o
#: corner as high as the fins allow (auvctl.design.corner_search), a fin-bias channel at the plant input
_ACTUATOR_AWARE = s.Record({
    "reference_scenario": s.Optional(s.Text(doc="simulate scenario whose ramps (largest amplitude and rate "
                                                "over its channels) set the bound; default: the first",
                                            max_length=64, pattern=SLUG_PATTERN, rule=SLUG_RULE), None),
    "angle_margin": s.Optional(s.positive("-", "fraction of the fin angle limit the M_o bound allows",
                                          maximum=1.0), 1.0),
    "rate_margin": s.Optional(s.positive("-", "fraction of the fin rate limit the M_o bound allows",
                                         maximum=1.0), 1.0),
    "rolloff_factor": s.Optional(s.positive("-", "M_o bound rolls off from rolloff_factor / "
                                                 "simulate.actuator_time_constant", maximum=100.0), 1.0),
    "rolloff_order": s.Optional(s.Integer(minimum=1, maximum=4, doc="-20 dB/decade steps of the roll-off"), 1),
    "floor_db": s.Optional(s.Number("dB", "level where the M_o roll-off levels off", minimum=-200.0,
                                    maximum=100.0), -20.0),
    "fin_bias_deg": s.Optional(s.non_negative("deg", "fin bias the plant-input disturbance channel is sized "
                                                     "for (weight fin_bias / reference amplitude); 0: no channel",
                                              maximum=90.0), 1.0),
    "corner_rule": s.Optional(s.Choice(("fin_demand", "gamma"), doc="fin_demand: largest S_o corner whose "
                                       "H-infinity loop keeps the linear fin peaks within demand_margin of the "
                                       "limits; gamma: largest with the S/KS/SoG gamma <= 1"), "fin_demand"),
    "demand_margin": s.Optional(s.positive("-", "fraction of the fin limits the fin_demand rule allows (the "
                                                "angle limit, and the rate limit unless rate_demand_margin is set)",
                                           maximum=1.0), 0.9),
    "rate_demand_margin": s.Optional(s.positive("-", "fraction of the fin rate limit the fin_demand rule allows the "
                                                     "linear loop (above 1: the demand at the ramps' corners may "
                                                     "exceed the rate limit for a few samples); default: "
                                                     "demand_margin", maximum=2.0), None),
    "corner_min": s.Optional(s.positive("rad/s", "lower end of the corner search", maximum=1e4), 0.01),
    "corner_tolerance": s.Optional(s.positive("-", "relative width at which the corner bisection stops",
                                              maximum=1.0), 0.02),
})

_DESIGN_MU = s.Record({
    "weights": s.Optional(s.Choice(("study", "actuator_aware"), doc="study: performance_bound and "
                                   "control_bound as given; actuator_aware: see design_mu.actuator_aware "
                                   "(the S_o corner of performance_bound is the search's upper end)"), "study"),
    "actuator_aware": s.Optional(_ACTUATOR_AWARE, {
        "reference_scenario": None, "angle_margin": 1.0, "rate_margin": 1.0, "rolloff_factor": 1.0,
        "rolloff_order": 1, "floor_db": -20.0, "fin_bias_deg": 1.0, "corner_rule": "fin_demand",
        "demand_margin": 0.9, "rate_demand_margin": None, "corner_min": 0.01, "corner_tolerance": 0.02}),
    "performance_bound": s.Optional(_BOUND, {"log10_corner_freq": 1.29, "level_db": 3.0,
                                             "slope_db_per_decade": 20.0, "floor_db": -60.0}),
    "control_bound": s.Optional(_BOUND, {"log10_corner_freq": 1.3, "level_db": 50.0,
                                         "slope_db_per_decade": -20.0, "floor_db": -20.0}),
    "integrator_shift": s.Optional(s.positive("1/s", "poles on the imaginary axis (yaw integrator) are moved "
                                                     "to -shift for synthesis only", maximum=1.0), 1e-4),
    "frequency": s.Optional(s.Record({
        "min": s.positive("rad/s", "lowest design frequency", maximum=1e6),
        "max": s.positive("rad/s", "highest design frequency", maximum=1e6),
        "points": s.Integer(minimum=8, maximum=5000, doc="log-spaced design points"),
    }), {"min": 1e-3, "max": 1e3, "points": 80}),
    "verification_points": s.Optional(s.Integer(minimum=20, maximum=20000,
                                                doc="dense grid of the final mu check"), 320),
    # the analyze stage reads design_mu (its weights) and this grid; design mu's final mu checks span
    # at least [min, max] of it, so the analysis never sees a mu peak outside what the design verified
    "analysis_frequency": s.Optional(s.Record({
        "min": s.positive("rad/s", "lowest frequency of the analyze stage (and of design mu's final checks)",
                          maximum=1e6),
        "max": s.positive("rad/s", "highest frequency of the analyze stage (and of design mu's final checks)",
                          maximum=1e6),
        "points": s.Integer(minimum=20, maximum=20000, doc="log-spaced points of the analyze stage"),
    }), {"min": 1e-4, "max": 1e4, "points": 400}),
    "max_iterations": s.Optional(s.Integer(minimum=1, maximum=50, doc="K steps at most"), 10),
    "d_order": s.Optional(s.Choice(("auto", 0, 1, 2, 3, 4), doc="order of the D-scale fits"), "auto"),
    "d_max_order": s.Optional(s.Integer(minimum=0, maximum=4, doc="highest D fit order tried by auto"), 4),
    "tolerance": s.Optional(s.non_negative("-", "relative mu-peak decrease that counts as progress",
                                           maximum=1.0), 2e-3),
    # stop after the first iteration that gains less than 0.2 % (measured, docs/benchmarks.md: the study's
    # mu upper bound 2.5501 as before in 3.3 s of synthesis instead of 6-7 s)
    "patience": s.Optional(s.Integer(minimum=1, maximum=20, doc="iterations without progress before stop"), 1),
    "reduce_order": s.Optional(s.Integer(minimum=1, maximum=500, doc="balanced truncation of the controller "
                                                                    "to this fixed order (re-verified); when "
                                                                    "set, reduction is not searched"), None),
    "reduction": s.Optional(s.Record({
        "enabled": s.Optional(s.Boolean(doc="search the smallest controller order that keeps the mu upper "
                                            "bound (auvctl.design.reduction)"), True),
        "method": s.Optional(s.Choice(("matchdc", "truncate"),
                                      doc="balanced singular perturbation (keeps the DC gain) or balanced "
                                          "truncation (the default: it keeps a strictly proper controller "
                                          "strictly proper; matchdc's feedthrough raised the default study's "
                                          "mu upper bound to 4.09 at 1e4 rad/s, above the design grid)"),
                           "truncate"),
        "mu_tolerance": s.Optional(s.non_negative("-", "allowed relative increase of the mu upper-bound peak "
                                                       "over the full controller's", maximum=1.0), 0.02),
        "keep_below": s.Optional(s.non_negative("rad/s", "controller modes slower than this are kept "
                                                         "unreduced", maximum=1e3), 1e-3),
    }), {"enabled": True, "method": "truncate", "mu_tolerance": 0.02, "keep_below": 1e-3}),
    "anti_windup": s.Optional(s.Choice(("none", "model_recovery"),
                                       doc="anti-windup of the controller in simulation (model_recovery: "
                                           "Zaccarian & Teel 2011, auvctl.design.anti_windup)"),
                              "model_recovery"),
    "anti_windup_limits": s.Optional(s.Choice(("angle", "angle_and_rate"),
                                              doc="fin limits that define the command the fins follow (u_sat): "
                                                  "the angle limit, or also the rate band around the fin angle"),
                                     "angle"),
    "anti_windup_weight": s.Optional(s.positive("-", "attitude weight of the plant copy's LQR gain (rad^2 of "
                                                     "fin per rad^2 of attitude)", maximum=1e6), 1.0),
    "sample_time": s.Optional(_sample_time("sample time of the discretised controller in simulation"), 0.01),
})

#: longest simulated time or latest reference time [s]
MAX_TIME_S = 1e6

_REFERENCE = s.Record({
    "kind": s.Choice(("ramp", "step", "table"), doc="reference shape"),
    "start": s.Optional(s.non_negative("s", "ramp start time", maximum=MAX_TIME_S), None),
    "rate": s.Optional(s.positive("rad/s", "ramp rate", maximum=10.0), None),
    "amplitude": s.Optional(s.Number("rad", "ramp end value (relative to trim)", minimum=-_PI, maximum=_PI),
                            None),
    "time": s.Optional(s.non_negative("s", "step time", maximum=MAX_TIME_S), None),
    "value": s.Optional(s.Number("rad", "step value", minimum=-_PI, maximum=_PI), None),
    "times": s.Optional(s.Vector(None, "s", "table times (increasing)", minimum=0.0, maximum=MAX_TIME_S), None),
    "values": s.Optional(s.Vector(None, "rad", "table values", minimum=-_PI, maximum=_PI), None),
})

_PERTURBATION = s.Record({
    "scale": s.Optional(s.Number("-", "factor on the (fins-removed) hull coefficient", minimum=-1000.0,
                                 maximum=1000.0), 1.0),
    "offset": s.Optional(s.Number("SI", "added to the dimensional hull coefficient"), 0.0),
})

_SCENARIO = s.Record({
    "name": s.Text(doc="scenario name", max_length=64, pattern=SLUG_PATTERN, rule=SLUG_RULE),
    "description": s.Optional(s.Text(), ""),
    "duration": s.positive("s", "simulated time", maximum=MAX_TIME_S),
    "references": s.MapOf(_REFERENCE, doc="per channel phi, theta, psi", max_items=3),
    "noise_power": s.Optional(s.non_negative("rad^2 s", "PSD of white noise on each measured angle "
                                                        "(variance = power / sample time)", maximum=1.0), 0.0),
    "seed": s.Optional(s.Integer(minimum=0, maximum=2**63 - 1, doc="noise seed"), 0),
    "output_uncertainty": s.Optional(s.Matrix(doc="Delta_o in y_m = (I + Delta_o) y (3x3)", minimum=-10.0,
                                              maximum=10.0),
                                     [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]),
    "current": s.Optional(s.Vector(3, "m/s", "constant water current", minimum=-10.0, maximum=10.0),
                          [0.0, 0.0, 0.0]),
    "current_frame": s.Optional(s.Choice(("body", "earth"), doc="frame of the current vector"), "body"),
    "perturbations": s.Optional(s.MapOf(_PERTURBATION, doc="hull coefficient perturbations by name"), {}),
})

_SIMULATE = s.Record({
    "controllers": s.Optional(s.ListOf(s.Choice(("smc", "mu", "lqr")), min_length=1, max_length=3, unique=True,
                                       doc="controllers to simulate"), ["smc", "mu"]),
    "substeps": s.Optional(s.Integer(minimum=1, maximum=1000, doc="RK4 sub-steps per controller sample"), 2),
    "actuator_time_constant": s.Optional(s.non_negative("s", "fin servo time constant (0: ideal "
                                                              "rate-limited servo)", maximum=10.0), 0.05),
    "speed_bound": s.Optional(s.positive("m/s", "|u - u_trim| beyond which a run is diverged", maximum=100.0),
                              2.0),
    "reference_rates": s.Optional(s.Boolean(doc="SMC reference state carries the commanded rates"), False),
    "settling_band": s.Optional(s.positive("-", "settling band as a fraction of the amplitude", maximum=1.0),
                                0.05),
    "final_window": s.Optional(s.positive("s", "window of the steady-state error", maximum=MAX_TIME_S), 2.0),
    "scenarios": s.ListOf(_SCENARIO, min_length=1, max_length=100, doc="cases to simulate"),
    "range_search": s.Optional(s.Record({
        "scenario": s.Text(doc="name of the scenario whose ramps are scaled", max_length=64),
        "amplitude_min": s.positive("rad", "smallest amplitude tried", maximum=_PI),
        "amplitude_max": s.positive("rad", "largest amplitude tried", maximum=_PI),
        "iterations": s.Optional(s.Integer(minimum=0, maximum=30, doc="bisection steps"), 6),
        "tolerance": s.Optional(s.positive("-", "final error / amplitude accepted", maximum=10.0), 0.1),
        "saturation_limit": s.Optional(s.Number("-", "max fraction of the final window with a fin "
                                                     "at its limit", minimum=0.0, maximum=1.0), 0.2),
        "settle_time": s.Optional(s.positive("s", "time after the last ramp ends", maximum=MAX_TIME_S), 10.0),
        "final_window": s.Optional(s.positive("s", "window of the final error", maximum=MAX_TIME_S), 3.0),
    }), None),
})

_UNCERTAIN = s.Record({
    "name": s.Text(doc="hull.<coef>, fins.<attr>, fin.<name>.<attr>, body.<key>, current.<key>, initial.<state>",
                   max_length=100),
    "distribution": s.Choice(("uniform", "normal", "truncated_normal"), doc="sampling distribution"),
    "mode": s.Optional(s.Choice(("relative", "absolute"), doc="relative: factor on the nominal value; "
                                                              "absolute: offset (or value, for current)"),
                       "relative"),
    "low": s.Optional(s.Number("as the parameter", "lower bound (uniform, truncated_normal)"), None),
    "high": s.Optional(s.Number("as the parameter", "upper bound (uniform, truncated_normal)"), None),
    "mean": s.Optional(s.Number("as the parameter", "mean (normal, truncated_normal)"), None),
    "std": s.Optional(s.positive("as the parameter", "standard deviation (normal, truncated_normal)",
                                 maximum=1e12), None),
})

#: most Monte Carlo samples of a campaign (the spec's and the command line's -n)
MAX_CAMPAIGN_SAMPLES = 10_000_000

#: what a run must meet to pass (the campaign's and the robustness stage's nonlinear check)
_PASS_CRITERIA = s.Record({
    "steady_state_error_max": s.positive("rad", "largest accepted steady-state error, every channel",
                                         maximum=100.0),
    "peak_error_max": s.positive("rad", "largest accepted peak tracking error, every channel",
                                 maximum=100.0),
})

_CAMPAIGN = s.Record({
    "samples": s.Integer(minimum=1, maximum=MAX_CAMPAIGN_SAMPLES, doc="number of Monte Carlo samples"),
    "seed": s.Optional(s.Integer(minimum=0, maximum=2**63 - 1,
                                 doc="campaign seed (each sample's streams derive from it)"), 0),
    "chunk_size": s.Optional(s.Integer(minimum=1, maximum=100000, doc="samples per task"), 25),
    "scenarios": s.ListOf(s.Text(max_length=64), min_length=1, max_length=100, unique=True,
                          doc="names of simulate.scenarios to run"),
    "controllers": s.Optional(s.ListOf(s.Choice(("smc", "mu")), min_length=1, max_length=2, unique=True,
                                       doc="controllers of the campaign"), ["smc", "mu"]),
    "pass_criteria": _PASS_CRITERIA,
    "parameters": s.ListOf(_UNCERTAIN, min_length=1, max_length=200, unique=False, doc="uncertain parameters"),
})

#: most real parameters of a robustness section (the mixed-mu bounds grow with the blocks; the vertex
#: search of auvctl.analysis.robust_margin covers up to 12)
MAX_ROBUST_PARAMETERS = 16
#: closed-loop channels of a worst-case gain (auvctl.analysis.robust_margin.CHANNELS; a test checks they agree)
ROBUST_CHANNELS = ("S_o", "T_o", "KS_o")
#: default frequency grid of the robustness stage [rad/s]: 12 log-spaced points over 1e-3..1e2 (the peak
#: of the mu upper bound is refined and w = 0, w = inf and the crossing frequency are added by the analysis);
#: about 1 s per point and controller with 9 parameters, so the default study's three controllers take minutes
ROBUST_FREQUENCY = {"min": 1e-3, "max": 1e2, "points": 12}

_ROBUST_PARAMETER = s.Record({
    "name": s.Text(doc="hull.<coefficient> (a velocity term, or an added-mass term <E><v>dot), fins.<area|"
                       "lift_slope|drag_factor>, fin.<name>.<attribute> or body.<weight|buoyancy|Ixx|Iyy|Izz|zg|xg>",
                   max_length=100),
    "relative": s.Optional(s.AnyOf((s.positive("-", maximum=1.0), s.Vector(2, "-", minimum=-10.0, maximum=10.0)),
                                   doc="range as fractions of the nominal: r (nominal x (1 -/+ r), 0 < r < 1) or "
                                       "[lo, hi] with lo < 0 < hi"), None),
    "absolute": s.Optional(s.Vector(2, "SI (the parameter's unit)", "range [low, high] of the value itself, "
                                    "low < nominal < high"), None),
})

#: defaults of robustness.synthesis (auvctl.design.mixed_mu): the parameter ranges scaled by range_scale, a
#: D-K iteration on the complex cover, the iterate with the lowest mixed-mu upper bound kept
ROBUST_SYNTHESIS_FREQUENCY = {"min": 1e-3, "max": 1e3, "points": 30}
_ROBUST_SYNTHESIS = s.Record({
    "enabled": s.Optional(s.Boolean(doc="design the mixed-mu controller (mu_mixed) and analyse it beside the others"),
                          True),
    "range_scale": s.Optional(s.positive("-", "the parametric channels of the synthesis cover range_scale x the "
                                              "ranges (below 1 when the full ranges make robust performance "
                                              "infeasible)", maximum=10.0), 0.3),
    "max_iterations": s.Optional(s.Integer(minimum=1, maximum=20, doc="D-K iterations (K steps) at most"), 4),
    "d_order": s.Optional(s.Choice((0, 1, 2, 3, 4), doc="order of the D-scale fits (each block of the complex "
                                                        "cover)"), 2),
    "frequency": s.Optional(s.Record({
        "min": s.Optional(s.positive("rad/s", "lowest frequency of the design grid", maximum=1e4),
                          ROBUST_SYNTHESIS_FREQUENCY["min"]),
        "max": s.Optional(s.positive("rad/s", "highest frequency of the design grid", maximum=1e6),
                          ROBUST_SYNTHESIS_FREQUENCY["max"]),
        "points": s.Optional(s.Integer(minimum=8, maximum=200, doc="log-spaced points of the D-K design grid"),
                             ROBUST_SYNTHESIS_FREQUENCY["points"]),
    }), dict(ROBUST_SYNTHESIS_FREQUENCY)),
    "reduction": s.Optional(s.Boolean(doc="balanced reduction of the kept controller (smallest order within 2 % of "
                                          "its complex-cover mu upper bound, its mixed bound re-checked)"), True),
})

_ROBUSTNESS = s.Record({
    "parameters": s.Optional(s.ListOf(_ROBUST_PARAMETER, min_length=1, max_length=MAX_ROBUST_PARAMETERS,
                                      doc="uncertain real parameters with their ranges (campaign vocabulary)"),
                             None),
    "from_campaign": s.Optional(s.Boolean(doc="take the hull, fin and body parameters with bounded ranges "
                                              "(low, high) of the campaign section instead of parameters"), False),
    "frequency": s.Optional(s.Record({
        "min": s.Optional(s.positive("rad/s", "lowest frequency of the grid", maximum=1e4), ROBUST_FREQUENCY["min"]),
        "max": s.Optional(s.positive("rad/s", "highest frequency of the grid", maximum=1e4), ROBUST_FREQUENCY["max"]),
        "points": s.Optional(s.Integer(minimum=2, maximum=200, doc="log-spaced points (w = 0, w = inf and refinements "
                                                                   "are added); about 1 s each per controller with 9 "
                                                                   "parameters: the default keeps the stage at minutes"),
                             ROBUST_FREQUENCY["points"]),
    }), dict(ROBUST_FREQUENCY)),
    "controllers": s.Optional(s.ListOf(s.Choice(("smc", "mu", "lqr")), min_length=1, max_length=3, unique=True,
                                       doc="controllers analysed (null: every designed one)"), None),
    "worst_case_gain": s.Optional(s.ListOf(s.Choice(ROBUST_CHANNELS), max_length=3, unique=True,
                                           doc="closed-loop channels whose worst-case gain is bounded"), ["S_o"]),
    "nonlinear": s.Optional(s.Record({
        "scenarios": s.Optional(s.ListOf(s.Text(max_length=64), max_length=10, unique=True,
                                         doc="simulate.scenarios in which the worst cases run ([]: none)"),
                                ["A", "C"]),
        # null: the campaign section's pass_criteria
        "pass_criteria": s.Optional(_PASS_CRITERIA, None),
    }), {"scenarios": ["A", "C"], "pass_criteria": None}),
    # null: no mixed-mu synthesis
    "synthesis": s.Optional(_ROBUST_SYNTHESIS, None),
})

#: study sections that are filled with their defaults when absent (the other optional sections
#: are then not run)
DEFAULTED_SECTIONS = ("linearize", "design_smc", "design_mu")

#: most variants of a study (each runs the pipeline from linearize to compare once more)
MAX_VARIANTS = 8


def _variant_name(name: str) -> str | None:
    """Why ``name`` cannot name a variant (it becomes the folder variants/<name>), or None."""
    if not re.fullmatch(SLUG_PATTERN, name):
        return f"a variant name of {SLUG_RULE}"
    if name == STUDY_ROW:
        return f"a variant name other than {STUDY_ROW!r} (the name of the study's own rows beside its variants)"
    return None


_SECTION_NODES = {"design_smc": _DESIGN_SMC, "design_mu": _DESIGN_MU, "design_lqr": _DESIGN_LQR,
                  "simulate": _SIMULATE}

#: variants.<name>: overrides deep-merged into the study spec (auvctl.overrides), run by the variants stage
_VARIANT = s.Record({
    "description": s.Optional(s.Text(doc="what the variant changes and why", max_length=500), ""),
    "overrides": s.Record({
        section: s.Optional(s.Partial(_SECTION_NODES[section],
                                      doc=f"keys of {section} to override, deep-merged into the study's "
                                          f"{section} (mappings key by key; a list or any other value replaces "
                                          f"the study's; null restores the default)"), None)
        for section in VARIANT_SECTIONS}),
})

#: sweep.parameters[i]: one number of a design section and the values it takes (auvctl.sweep.points)
_SWEEP_PARAMETER = s.Record({
    "key": s.Text(doc="key path of a number of design_smc, design_mu or design_lqr (e.g. design_smc.rho, "
                      "design_mu.performance_bound.log10_corner_freq, design_smc.Q_diagonal[2]; an integer or "
                      "numeric choice such as design_mu.d_order takes values only)", max_length=200),
    "values": s.Optional(s.Vector(None, "as the key", "the values to try (grid; latin_hypercube picks among "
                                                      "them)", max_length=1000), None),
    "range": s.Optional(s.Vector(2, "as the key", "[low, high] of the values to try"), None),
    "scale": s.Optional(s.Choice(("lin", "log"), doc="spacing over range: lin or log"), "lin"),
    "points": s.Optional(s.Integer(minimum=2, maximum=1000, doc="values over range (method: grid)"), None),
})

#: sweep.objectives[i] / sweep.constraints[i]: a metric of auvctl.sweep.metrics
_SWEEP_OBJECTIVE = s.Record({
    "metric": s.Text(doc="case_<A|B|C>.<iae_sum|overshoot_max_pct|angle_limit_fraction|rate_limit_fraction>, "
                         "mu_upper_bound, mu_lower_bound, order, range, fin_bias_settle_s", max_length=64),
    "goal": s.Optional(s.Choice(("min", "max"), doc="minimise or maximise"), "min"),
})
_SWEEP_CONSTRAINT = s.Record({
    "metric": _SWEEP_OBJECTIVE.fields["metric"],
    "max": s.Optional(s.Number("as the metric", "largest accepted value"), None),
    "min": s.Optional(s.Number("as the metric", "smallest accepted value"), None),
})

#: sweep.search: differential evolution over each controller's parameters (auvctl.sweep.search)
_SWEEP_SEARCH = s.Record({
    "method": s.Choice(("differential_evolution",), doc="scipy.optimize.differential_evolution (seeded, "
                                                        "deferred updating, no polish)"),
    "maxiter": s.Optional(s.Integer(minimum=1, maximum=1000, doc="generations after the initial population"), 5),
    "popsize": s.Optional(s.Integer(minimum=1, maximum=100, doc="population per parameter (at least 5 members "
                                                                 "in all, scipy's rule)"), 5),
    "seed": s.Optional(s.Integer(minimum=0, maximum=2**63 - 1, doc="seed of the search"), 0),
    "tol": s.Optional(s.Number("-", "relative spread of the population's objective that stops the search",
                               minimum=0.0, maximum=1.0), 0.01),
    "controllers": s.Optional(s.ListOf(s.Choice(("smc", "mu", "lqr")), min_length=1, max_length=3, unique=True,
                                       doc="the controllers searched (default: every one of sweep.controllers)"),
                              None),
})

#: sweep: design points run as study variants in <run folder>/sweep/<id>/ (auvctl sweep)
_SWEEP = s.Record({
    "method": s.Optional(s.Choice(("grid", "latin_hypercube"), doc="every combination of the values, or a "
                                  "Latin hypercube sample (scipy.stats.qmc)"), "grid"),
    "samples": s.Optional(s.Integer(minimum=1, maximum=5000, doc="points per controller (latin_hypercube)"),
                          None),
    "seed": s.Optional(s.Integer(minimum=0, maximum=2**63 - 1, doc="seed of the Latin hypercube"), 0),
    "controllers": s.ListOf(s.Choice(("smc", "mu", "lqr")), min_length=1, max_length=3, unique=True,
                            doc="controllers judged; a parameter tunes the controller of its section "
                                "(design_smc: smc, design_mu: mu, design_lqr: lqr)"),
    "parameters": s.ListOf(_SWEEP_PARAMETER, min_length=1, max_length=20, doc="the design parameters swept"),
    "objectives": s.ListOf(_SWEEP_OBJECTIVE, min_length=1, max_length=6, doc="the Pareto objectives; the "
                                                                             "first picks the best design"),
    "constraints": s.Optional(s.ListOf(_SWEEP_CONSTRAINT, max_length=20, doc="bounds a feasible point meets"),
                              []),
    "range_search": s.Optional(s.Boolean(doc="run simulate.range_search at every point (costly; needed by the "
                                             "metric range)"), False),
    "search": s.Optional(_SWEEP_SEARCH, None),
    "conclusions_at_best": s.Optional(s.Boolean(doc="run the study once more with each controller's best design "
                                                    "(sampled or searched) and its comparison verdicts beside the "
                                                    "hand-tuned ones, in sweep/tuned-<id>/; with two or more tuned "
                                                    "controllers also once per controller with only its design "
                                                    "tuned, in sweep/tuned-<controller>-<id>/"), True),
})

#: schedule: operating points of a gain schedule, each run in <run folder>/schedule/<point>/ (auvctl.schedule)
_SCHEDULE = s.Record({
    "speeds": s.Vector(None, "m/s", "surge speeds of the operating points, strictly increasing (each point: the "
                                    "operating point with this speed; named u1p5, u2p0, ...)",
                       minimum=0.0, exclusive_minimum=True, maximum=50.0, max_length=SCHEDULE_MAX_POINTS),
    "pitch": s.Optional(s.Vector(None, "rad", "trim pitch attitude (operating_point.attitude[1]) at each point, one "
                                              "per speed (null: the study's); a nonzero pitch needs free inputs "
                                              "that hold it (operating_point.free_tau or free_fins)",
                                 minimum=-_PI / 2, maximum=_PI / 2,
                                 max_length=SCHEDULE_MAX_POINTS), None),
})

#: longest mission [s] (100 Hz controllers: 360 000 samples, about 100 MB of time series per run)
MAX_MISSION_S = 3600.0

#: mission: outer loops around the attitude controllers on the nonlinear vehicle (auvctl.simulation.mission)
_MISSION = s.Record({
    "description": s.Optional(s.Text(), ""),
    "controllers": s.Optional(s.ListOf(s.Choice(("smc", "mu", "lqr")), min_length=1, max_length=3, unique=True,
                                       doc="attitude controllers flown: each fixed-point (the study's design) "
                                           "and, when the run folder has schedule.yaml, scheduled"),
                              ["smc", "mu"]),
    "scheduled": s.Optional(s.Boolean(doc="also fly the scheduled controllers of schedule.yaml when the run "
                                          "folder has one"), True),
    "duration": s.positive("s", "longest simulated time (the mission ends earlier at its last waypoint, "
                                "see end)", maximum=MAX_MISSION_S),
    "end": s.Optional(s.Choice(("last_waypoint", "duration"), doc="end the run when the last waypoint is reached, "
                               "or fly on along the last leg until duration"), "last_waypoint"),
    "start": s.Optional(s.Record({
        "position": s.Optional(s.Vector(3, "m", "start position north, east, down (NED)", minimum=-1e5,
                                        maximum=1e5), [0.0, 0.0, 0.0]),
        "heading": s.Optional(s.Number("rad", "start heading psi", minimum=-_PI, maximum=_PI), 0.0),
    }), {"position": [0.0, 0.0, 0.0], "heading": 0.0}),
    "waypoints": s.ListOf(s.Vector(2, "m", "waypoint north, east (NED)", minimum=-1e5, maximum=1e5),
                          min_length=1, max_length=100, doc="horizontal waypoints, flown in order from the start"),
    "depth": s.Optional(s.Number("m", "target depth z (positive down) from t = 0", minimum=-1e4, maximum=1e4), 0.0),
    "depth_profile": s.Optional(s.Record({
        "times": s.Vector(None, "s", "times (increasing)", minimum=0.0, maximum=MAX_MISSION_S, max_length=100),
        "values": s.Vector(None, "m", "depths z (positive down)", minimum=-1e4, maximum=1e4, max_length=100),
    }, doc="piecewise-linear depth reference (instead of depth), held after the last point"), None),
    "speed": s.Record({
        "start": s.positive("m/s", "surge speed at t = 0", maximum=20.0),
        "target": s.positive("m/s", "surge speed after the ramp", maximum=20.0),
        "ramp_start": s.Optional(s.non_negative("s", "time the speed ramp starts", maximum=MAX_MISSION_S), 0.0),
        "ramp_time": s.Optional(s.non_negative("s", "duration of the linear ramp (0: a step)",
                                               maximum=MAX_MISSION_S), 0.0),
    }, doc="speed schedule: start, then a linear ramp to target"),
    "current": s.Optional(s.Vector(3, "m/s", "constant current in the earth frame (north, east, down)",
                                   minimum=-10.0, maximum=10.0), [0.0, 0.0, 0.0]),
    "guidance": s.Optional(s.Record({
        "lookahead": s.Optional(s.positive("m", "LOS lookahead distance Delta", maximum=1e4), 20.0),
        "acceptance_radius": s.Optional(s.positive("m", "circle of acceptance of a waypoint", maximum=1e4), 20.0),
        "turn_radius": s.Optional(s.positive("m", "smallest turn radius R: the heading reference turns at most at "
                                                  "u / R", maximum=1e4), 20.0),
        "integral_gain": s.Optional(s.non_negative("-", "integral LOS gain sigma: psi_d = pi_p - atan((e + sigma "
                                                        "e_int) / Delta), removes the cross-track offset a current "
                                                        "leaves (Borhaug et al. 2008); 0: plain LOS", maximum=10.0),
                                    0.0),
    }), {"lookahead": 20.0, "acceptance_radius": 20.0, "turn_radius": 20.0, "integral_gain": 0.0}),
    "depth_autopilot": s.Optional(s.Record({
        "kp": s.Optional(s.non_negative("rad/m", "pitch command per metre of depth error", maximum=10.0), 0.05),
        "ki": s.Optional(s.non_negative("rad/(m s)", "integral gain (0: none; the NPS AUV II, neutrally buoyant, "
                                                     "trims at zero pitch at every speed)", maximum=10.0), 0.0),
        "max_pitch": s.Optional(s.positive("rad", "largest pitch command", maximum=1.2), 0.3),
        "max_pitch_rate": s.Optional(s.positive("rad/s", "rate limit of the pitch reference", maximum=10.0), 0.1),
    }), {"kp": 0.05, "ki": 0.0, "max_pitch": 0.3, "max_pitch_rate": 0.1}),
    "speed_controller": s.Optional(s.Record({
        "kp": s.Optional(s.non_negative("N s/m", "surge force per m/s of speed error", maximum=1e7), 2000.0),
        "ki": s.Optional(s.non_negative("N/m", "integral gain", maximum=1e7), 240.0),
        "max_force": s.Optional(s.positive("N", "largest surge force (propulsion limit)", maximum=1e7), 2000.0),
    }), {"kp": 2000.0, "ki": 240.0, "max_force": 2000.0}),
    "speed_bound": s.Optional(s.positive("m/s", "|u - u_d| beyond which a run is diverged", maximum=100.0), 2.0),
    "metrics": s.Optional(s.Record({
        "depth_band": s.Optional(s.positive("m", "depth reached when z crosses z_d or |z - z_d| is within this",
                                            maximum=1e3), 0.1),
        "turn_window": s.Optional(s.non_negative("s", "time after a waypoint switch left out of "
                                                      "cross_track_max_on_legs", maximum=MAX_MISSION_S), 15.0),
    }), {"depth_band": 0.1, "turn_window": 15.0}),
})

STUDY_SCHEMA = s.Record({
    "kind": s.Choice(("study",), doc="spec kind"),
    "schema_version": s.Choice((1,), doc="study spec schema version"),
    "name": s.Text(doc="study name (the default output folder is runs/<name>)", max_length=64,
                   pattern=SLUG_PATTERN, rule=SLUG_RULE),
    "description": s.Optional(s.Text(), ""),
    "vehicle": s.Text(doc="vehicle spec: path relative to this file (inside its folder), or a built-in name",
                      max_length=1000),
    "operating_point": _OPERATING_POINT,
    "linearize": s.Optional(_LINEARIZE, None),
    "design_smc": s.Optional(_DESIGN_SMC, None),
    "design_mu": s.Optional(_DESIGN_MU, None),
    "design_lqr": s.Optional(_DESIGN_LQR, None),
    "simulate": s.Optional(_SIMULATE, None),
    "campaign": s.Optional(_CAMPAIGN, None),
    "variants": s.Optional(s.MapOf(_VARIANT, key_check=_variant_name, max_items=MAX_VARIANTS, key_name="name",
                                   doc="study variants by name: each runs linearize .. compare again in "
                                       "<run folder>/variants/<name>/ with its overrides merged in"), None),
    "sweep": s.Optional(_SWEEP, None),
    "robustness": s.Optional(_ROBUSTNESS, None),
    "schedule": s.Optional(_SCHEDULE, None),
    "mission": s.Optional(_MISSION, None),
})


# ----------------------------------------------------------------------------------
# Reading spec files: auvctl.yaml_file (bounded, safe YAML reading; read_yaml and the limits re-exported here).


def _specs_folder() -> Path | None:
    """The folder of the built-in specs of the auvctl that is running (wheel, clone or
    editable install: :func:`auvctl.package_data.data_folder`)."""
    return data_folder("specs")


def builtin_spec_path(name: str) -> Path | None:
    """Path of a built-in spec (``study``, ``nps_auv2``, ...) or None."""
    stem = name[:-5] if name.endswith(".yaml") else name
    if "/" in stem or "\\" in stem or stem in ("", ".", ".."):
        return None
    folder = _specs_folder()
    ref = None if folder is None else folder / (stem + ".yaml")
    return ref if ref is not None and ref.is_file() else None


def builtin_spec_folder() -> Path:
    """The folder of the built-in specs (resolved)."""
    folder = _specs_folder()
    if folder is None:  # a broken installation: no specs shipped
        raise SpecError("auvctl.specs", "(package data)", "the built-in specs shipped with auvctl",
                        "no specs folder in the installed package (reinstall auvctl)")
    return folder.resolve()


def _resolve(name_or_path: str) -> Path:
    """A spec given on the command line: an existing path, else a built-in name."""
    p = Path(name_or_path)
    if p.exists() or p.is_symlink():
        return p
    builtin = builtin_spec_path(name_or_path)
    return builtin if builtin is not None else p


def resolve_vehicle(name: str, study_path: Path, allow_external: bool = False) -> Path:
    """The vehicle spec a study names: a file relative to the study, or a built-in name.

    Symbolic links are resolved; the target must lie inside the study's folder or
    the built-in specs' folder unless ``allow_external`` (the command line's
    ``--allow-external-vehicle``). Returns the resolved path.
    """
    study_path = Path(study_path)
    base = study_path.parent
    p = Path(name)
    candidate = p if p.is_absolute() else base / p
    if candidate.exists() or candidate.is_symlink():
        target = candidate.resolve()
        roots = (base.resolve(), builtin_spec_folder())
        if not allow_external and not any(target.is_relative_to(r) for r in roots):
            via = f", which resolves to {target}" if target != candidate.absolute() else ""
            raise SpecError(study_path, "vehicle",
                            f"a vehicle spec inside the study's folder ({base.resolve()}) or a built-in "
                            f"spec (pass --allow-external-vehicle to use a file elsewhere)",
                            f"{s._show(name)}{via}")
        return target
    builtin = builtin_spec_path(name)
    if builtin is not None:
        return builtin.resolve()
    raise SpecError(study_path, "vehicle", "a vehicle spec file or built-in name", s._show(name),
                    detail="not found")


# ----------------------------------------------------------------------------------
# Cross-field checks: everything a stage would refuse that the spec alone decides.
# Each appends SpecErrors to ``errors`` (all are reported at once).


def _velocity_terms(vehicle: dict) -> list[str]:
    """Hull coefficients that are velocity terms (the ones perturbations and campaigns address)."""
    conv = vehicle["hydrodynamics"]["convention"]
    out = []
    for name in vehicle["hydrodynamics"]["coefficients"]:
        term = parse_term(name, conv)
        if not isinstance(term, str) and term.acceleration is None:
            out.append(name)
    return out


def _check_vehicle_semantics(spec: dict, path, errors: list):
    E = lambda *a: errors.append(SpecError(path, *a))
    conv = spec["hydrodynamics"]["convention"]
    for name in spec["hydrodynamics"]["coefficients"]:
        problem = parse_term(name, conv)
        if isinstance(problem, str):
            E(f"hydrodynamics.coefficients.{name}", problem, s._show(name))
    names = [f["name"] for f in spec["fins"]]
    for i, fin in enumerate(spec["fins"]):
        if names.index(fin["name"]) != i:
            E(f"fins[{i}].name", "a fin name not used before", s._show(fin["name"]))
        if sum(c * c for c in fin["normal"]) < 1e-12:
            E(f"fins[{i}].normal", "a non-zero vector", fin["normal"])
    cf = spec["hydrodynamics"]["crossflow_drag"]
    if cf is not None:
        st, d = cf["stations"], cf["diameters"]
        if len(st) < 2 or len(st) != len(d):
            E("hydrodynamics.crossflow_drag.diameters", f"as many diameters as stations ({len(st)}, at least 2)",
              f"{len(d)}")
        if any(b <= a for a, b in zip(st, st[1:])):
            E("hydrodynamics.crossflow_drag.stations", "increasing stations", st)
    for i, pcd in enumerate(spec["published_control_derivatives"]):
        for fin in pcd["fins"]:
            if fin not in names:
                E(f"published_control_derivatives[{i}].fins.{fin}", "one of the fins: " + ", ".join(names),
                  s._show(fin))
        for key in pcd["derivatives"]:
            if key not in "XYZKMN" or len(key) != 1:
                E(f"published_control_derivatives[{i}].derivatives.{key}", "one of X Y Z K M N", s._show(key))


_REF_KEYS = {"ramp": ("start", "rate", "amplitude"), "step": ("time", "value"), "table": ("times", "values")}


def _check_operating_point(spec: dict, vehicle: dict, path, errors: list):
    E = lambda *a: errors.append(SpecError(path, *a))
    fins = [f["name"] for f in vehicle["fins"]]
    op = spec["operating_point"]
    for key in ("fins", "free_fins"):
        for name in op[key]:
            if name not in fins:
                E(f"operating_point.{key}", "fin names of the vehicle: " + ", ".join(fins), s._show(name))


def _check_linearize(spec: dict, vehicle: dict, path, errors: list):
    E = lambda *a: errors.append(SpecError(path, *a))
    fins = [f["name"] for f in vehicle["fins"]]
    lin = spec["linearize"]
    allowed_inputs = [f"delta_{n}" for n in fins] + ["tau_X", "tau_Y", "tau_Z", "tau_K", "tau_M", "tau_N"]
    if lin["inputs"] is None:
        lin["inputs"] = [f"delta_{n}" for n in fins]
    for i, name in enumerate(lin["inputs"]):
        if name not in allowed_inputs:
            E(f"linearize.inputs[{i}]", "one of " + ", ".join(allowed_inputs), s._show(name))
    for i, name in enumerate(lin["outputs"]):
        if name not in lin["states"]:
            E(f"linearize.outputs[{i}]", "one of linearize.states: " + ", ".join(lin["states"]), s._show(name))
    if lin["frequency"]["max"] <= lin["frequency"]["min"]:
        E("linearize.frequency.max", f"> linearize.frequency.min = {lin['frequency']['min']}",
          lin["frequency"]["max"])


def _check_design_smc(spec: dict, vehicle: dict, path, errors: list):
    """What ``design smc`` would refuse: sizes against the linear model's states, outputs, inputs."""
    E = lambda *a: errors.append(SpecError(path, *a))
    lin, smc = spec["linearize"], spec["design_smc"]
    inputs = lin["inputs"] or [f"delta_{f['name']}" for f in vehicle["fins"]]
    n, p, m = len(lin["states"]), len(lin["outputs"]), len(inputs)
    for key, values, want, what in (
            ("design_smc.Q_diagonal", smc["Q_diagonal"], n, "one per state of linearize.states"),
            ("design_smc.estimator.W_diagonal", smc["estimator"]["W_diagonal"], n,
             "one per state of linearize.states"),
            ("design_smc.estimator.V_diagonal", smc["estimator"]["V_diagonal"], p,
             "one per output of linearize.outputs"),
            ("design_smc.integral_action.Q_diagonal", smc["integral_action"]["Q_diagonal"], p,
             "one integrator per output of linearize.outputs")):
        if values is not None and len(values) != want:
            E(key, f"{want} values ({what}: {', '.join(lin['states'] if want == n else lin['outputs'])})",
              f"{len(values)} values")
    if smc["allocation"] == "matrix":
        T = smc["allocation_matrix"]
        if T is None:
            E("design_smc.allocation_matrix", "a fins x virtual-inputs matrix (allocation: matrix)",
              "nothing (key missing)")
        else:
            if len(T) != m:
                E("design_smc.allocation_matrix", f"{m} rows (one per input of linearize.inputs)", f"{len(T)} rows")
            names = smc["virtual_input_names"]
            if names is not None and len(names) != len(T[0]):
                E("design_smc.virtual_input_names", f"{len(T[0])} names (one per column of allocation_matrix)",
                  f"{len(names)} names")
    if smc["surface"] == "poles":
        poles = smc["sliding_poles"]
        if not poles:
            E("design_smc.sliding_poles", "real sliding poles (surface: poles)", "nothing (key missing)")
        elif any(v >= 0 for v in poles):
            E("design_smc.sliding_poles", "negative real poles (a stable sliding motion)", poles)


def _check_design_mu(spec: dict, vehicle: dict, path, errors: list):
    """What ``design mu`` would refuse: the frequency grid and the bounds (design.weights.AsymptoteBound)."""
    E = lambda *a: errors.append(SpecError(path, *a))
    mu = spec["design_mu"]
    if mu["frequency"]["max"] <= mu["frequency"]["min"]:
        E("design_mu.frequency.max", f"> design_mu.frequency.min = {mu['frequency']['min']}", mu["frequency"]["max"])
    af = mu["analysis_frequency"]
    if af["max"] <= af["min"]:
        E("design_mu.analysis_frequency.max", f"> design_mu.analysis_frequency.min = {af['min']}", af["max"])
    for key in ("performance_bound", "control_bound"):
        b = mu[key]
        n20 = abs(b["slope_db_per_decade"]) / 20.0
        if n20 < 1 or abs(n20 - round(n20)) > 1e-9:
            E(f"design_mu.{key}.slope_db_per_decade", "a nonzero multiple of 20 dB/decade (one pole-zero pair "
              "per 20 dB)", b["slope_db_per_decade"])
        if b["floor_db"] >= b["level_db"]:
            E(f"design_mu.{key}.floor_db", f"< level_db = {b['level_db']}", b["floor_db"])


def _check_actuator_aware(spec: dict, vehicle: dict, path, errors: list):
    """design_mu.weights: actuator_aware needs the simulate scenarios (ramps), fins with limits, a corner bracket."""
    E = lambda *a: errors.append(SpecError(path, *a))
    if spec["design_mu"]["weights"] != "actuator_aware":
        return
    aa = spec["design_mu"]["actuator_aware"]
    corner = 10.0 ** spec["design_mu"]["performance_bound"]["log10_corner_freq"]
    if aa["corner_min"] >= corner:
        E("design_mu.actuator_aware.corner_min", f"< the corner of design_mu.performance_bound ({corner:.4g} rad/s)",
          aa["corner_min"])
    sim = spec.get("simulate")
    if not sim:
        E("simulate", "the scenarios whose ramps set the actuator-aware bound (design_mu.weights: actuator_aware)",
          "nothing (section missing)")
        return
    names = [sc["name"] for sc in sim["scenarios"]]
    name = aa["reference_scenario"]
    if name is not None and name not in names:
        E("design_mu.actuator_aware.reference_scenario", f"one of the scenarios {', '.join(names)}", name)
        return
    i = 0 if name is None else names.index(name)
    refs = sim["scenarios"][i]["references"]
    for ch, r in refs.items():
        if r["kind"] != "ramp":
            E(f"simulate.scenarios[{i}].references.{ch}.kind", "ramp (the actuator-aware bound is derived for "
              "ramps of a given rate)", r["kind"])
    if not any(r["kind"] == "ramp" and r.get("amplitude") for r in refs.values()):
        E(f"simulate.scenarios[{i}].references", "at least one ramp with a nonzero amplitude", s._show(refs))
    if any(f["max_angle_deg"] <= 0 for f in vehicle.get("fins") or []):
        E("(vehicle) fins[].max_angle_deg", "> 0 for every fin (the actuator-aware bound divides by it)",
          min(f["max_angle_deg"] for f in vehicle["fins"]))
    fins = [f"delta_{f['name']}" for f in vehicle["fins"]]
    for i, name in enumerate(spec["linearize"]["inputs"] or fins):  # what design mu's weights refuse later
        if name not in fins:
            E(f"linearize.inputs[{i}]", "a fin input (design_mu.weights: actuator_aware bounds each input by its "
              "fin's angle and rate limits)", s._show(name))


#: the state groups of Bryson's rule in design_lqr.bryson
LQR_STATE_GROUPS = {"attitude": ("phi", "theta", "psi"), "velocity": ("u", "v", "w"), "rate": ("p", "q", "r")}


def _check_design_lqr(spec: dict, vehicle: dict, path, errors: list):
    """What ``design lqr`` would refuse: estimator sizes, states without a Bryson group, inputs that are not fins."""
    E = lambda *a: errors.append(SpecError(path, *a))
    lin, lqr = spec["linearize"], spec["design_lqr"]
    n, p = len(lin["states"]), len(lin["outputs"])
    for key, values, want, names in (("design_lqr.estimator.W_diagonal", lqr["estimator"]["W_diagonal"], n,
                                      lin["states"]),
                                     ("design_lqr.estimator.V_diagonal", lqr["estimator"]["V_diagonal"], p,
                                      lin["outputs"]),
                                     ("design_lqr.bryson.integral", lqr["bryson"]["integral"], p, lin["outputs"])):
        if values is not None and len(values) != want:
            E(key, f"{want} values (one per {'state' if names is lin['states'] else 'output'}: {', '.join(names)})",
              f"{len(values)} values")
    Tt = lqr["anti_windup_time"]
    if Tt is not None and lqr["sample_time"] is not None and 0 < Tt < lqr["sample_time"]:
        E("design_lqr.anti_windup_time", f"0 (none) or >= design_lqr.sample_time = {lqr['sample_time']:g} s", Tt)
    grouped = [x for g in LQR_STATE_GROUPS.values() for x in g]
    for i, name in enumerate(lin["states"]):
        if name not in grouped:
            E(f"linearize.states[{i}]", "a state with a design_lqr.bryson tolerance (" + ", ".join(grouped) + ")",
              s._show(name))
    fins = [f"delta_{f['name']}" for f in vehicle["fins"]]
    for i, name in enumerate(lin["inputs"] or fins):
        if name not in fins:
            E(f"linearize.inputs[{i}]", "a fin input (design_lqr weights each input by its fin's angle limit)",
              s._show(name))


def _check_simulate(spec: dict, vehicle: dict, path, errors: list):
    """Scenarios against the vehicle and the controllers' sample times; the range search."""
    E = lambda *a: errors.append(SpecError(path, *a))
    sim = spec["simulate"]
    hull = _velocity_terms(vehicle)
    names = [sc["name"] for sc in sim["scenarios"]]
    for i, c in enumerate(sim["controllers"]):
        if spec.get(f"design_{c}") is None:  # design_smc and design_mu always have their defaults
            E(f"simulate.controllers[{i}]", f"a controller with a design_{c} section in the spec", s._show(c))
    dts = {c: spec[f"design_{c}"]["sample_time"] for c in sim["controllers"] if spec.get(f"design_{c}") is not None}
    for i, sc in enumerate(sim["scenarios"]):
        where = f"simulate.scenarios[{i}]"
        if names.index(sc["name"]) != i:
            E(f"{where}.name", "a scenario name not used before", s._show(sc["name"]))
        for c, dt in dts.items():
            if dt is not None and sc["duration"] < dt:  # None: the sample time failed its schema check
                E(f"{where}.duration", f">= design_{c}.sample_time = {dt:g} s (at least one controller sample)",
                  sc["duration"])
        for ch, ref in sc["references"].items():
            if ch not in ("phi", "theta", "psi"):
                E(f"{where}.references.{ch}", "one of phi, theta, psi", s._show(ch))
                continue
            missing = [k for k in _REF_KEYS[ref["kind"]] if ref[k] is None]
            for key in missing:
                E(f"{where}.references.{ch}.{key}", f"a value (required by kind: {ref['kind']})",
                  "nothing (key missing)")
            if missing:
                continue
            if ref["kind"] == "ramp" and ref["start"] + abs(ref["amplitude"]) / ref["rate"] > MAX_TIME_S:
                E(f"{where}.references.{ch}.rate", f"a ramp that ends by {MAX_TIME_S:g} s "
                  f"(start + |amplitude| / rate)", ref["rate"])
            if ref["kind"] == "table":
                tt, vv = ref["times"], ref["values"]
                if len(tt) < 2 or len(tt) != len(vv) or any(b <= a for a, b in zip(tt, tt[1:])):
                    E(f"{where}.references.{ch}.times", "at least 2 increasing times, as many as values", tt)
        du = sc["output_uncertainty"]
        if len(du) != 3 or len(du[0]) != 3:
            E(f"{where}.output_uncertainty", "a 3x3 matrix", f"{len(du)}x{len(du[0])}")
        for name in sc["perturbations"]:
            if name not in hull:
                E(f"{where}.perturbations.{name}", "a hull velocity-term coefficient of the vehicle spec (not an "
                  "added-mass term)", s._show(name))
    rs = sim["range_search"]
    if rs is not None:
        if rs["scenario"] not in names:
            E("simulate.range_search.scenario", "one of " + ", ".join(names), s._show(rs["scenario"]))
        if rs["amplitude_max"] <= rs["amplitude_min"]:
            E("simulate.range_search.amplitude_max", f"> amplitude_min = {rs['amplitude_min']}", rs["amplitude_max"])


_DIST_KEYS = {"uniform": ("low", "high"), "normal": ("mean", "std"),
              "truncated_normal": ("mean", "std", "low", "high")}


def _check_campaign(spec: dict, vehicle: dict, path, errors: list):
    from .campaign.sampling import check_parameter_name
    E = lambda *a: errors.append(SpecError(path, *a))
    camp = spec["campaign"]
    sim = spec.get("simulate")
    names = [sc["name"] for sc in sim["scenarios"]] if sim else []
    for i, name in enumerate(camp["scenarios"]):
        if name not in names:
            E(f"campaign.scenarios[{i}]", "a scenario name of simulate.scenarios: "
              + (", ".join(names) or "(none: add a simulate section)"), s._show(name))
    hull = _velocity_terms(vehicle)
    fins = [f["name"] for f in vehicle["fins"]]
    seen = set()
    for i, p in enumerate(camp["parameters"]):
        where = f"campaign.parameters[{i}]"
        problem = check_parameter_name(p["name"], hull, fins)
        if problem:
            E(f"{where}.name", problem, s._show(p["name"]))
        if p["name"] in seen:
            E(f"{where}.name", "a parameter not listed before", s._show(p["name"]))
        seen.add(p["name"])
        for key in _DIST_KEYS[p["distribution"]]:
            if p[key] is None:
                E(f"{where}.{key}", f"a value (required by distribution: {p['distribution']})", "nothing (key missing)")
        if p["low"] is not None and p["high"] is not None and p["high"] <= p["low"]:
            E(f"{where}.high", f"> low = {p['low']}", p["high"])


def _check_robustness(spec: dict, vehicle: dict, path, errors: list):
    """The robustness section against the vehicle, the campaign, simulate and design_lqr sections."""
    from .analysis.parametric import parameters_from_campaign, parse_parameters
    from .vehicle.model import build_model
    E = lambda *a: errors.append(SpecError(path, *a))
    rob, camp, sim = spec["robustness"], spec.get("campaign"), spec.get("simulate")
    if rob["from_campaign"] and rob["parameters"] is not None:
        E("robustness.from_campaign", "false when robustness.parameters is given (one source of parameters)",
          "true")
    elif rob["from_campaign"] and camp is None:
        E("robustness.from_campaign", "a campaign section to take the parameters from", "true (no campaign section)")
    elif rob["parameters"] is None and not rob["from_campaign"]:
        E("robustness.parameters", "a list of uncertain parameters (or robustness.from_campaign: true)",
          "nothing (key missing)")
    model = build_model(vehicle)
    if rob["parameters"] is not None:
        s.collect(errors, lambda: parse_parameters(rob["parameters"], model, path=path, key="robustness.parameters"))
    elif rob["from_campaign"] and camp is not None:
        params = s.collect(errors, lambda: parameters_from_campaign(camp["parameters"], model, path=path))
        if params is not None and not params:
            E("robustness.from_campaign", "a campaign with hull, fin or body parameters with low and high",
              "none in campaign.parameters")
    f = rob["frequency"]
    if f["max"] <= f["min"]:
        E("robustness.frequency.max", f"> robustness.frequency.min = {f['min']:g} rad/s", f["max"])
    syn = rob["synthesis"]
    if syn is not None and syn["frequency"]["max"] <= syn["frequency"]["min"]:
        E("robustness.synthesis.frequency.max",
          f"> robustness.synthesis.frequency.min = {syn['frequency']['min']:g} rad/s", syn["frequency"]["max"])
    for i, name in enumerate(rob["controllers"] or ()):
        if name == "lqr" and spec.get("design_lqr") is None:
            E(f"robustness.controllers[{i}]", "smc or mu (lqr needs a design_lqr section)", s._show(name))
    nl = rob["nonlinear"]
    names = [sc["name"] for sc in sim["scenarios"]] if sim else []
    for i, name in enumerate(nl["scenarios"]):
        if name not in names:
            E(f"robustness.nonlinear.scenarios[{i}]", "a scenario name of simulate.scenarios: "
              + (", ".join(names) or "(none: add a simulate section)"), s._show(name))
    if nl["scenarios"] and nl["pass_criteria"] is None and camp is None:
        E("robustness.nonlinear.pass_criteria", "pass criteria (or a campaign section, whose pass_criteria "
          "are then used)", "nothing")


def _check_mission(spec: dict, vehicle: dict, path, errors: list):
    """Mission controllers against the design sections, the depth profile, the legs, the duration."""
    E = lambda *a: errors.append(SpecError(path, *a))
    m = spec["mission"]
    for i, c in enumerate(m["controllers"]):
        if spec.get(f"design_{c}") is None:
            E(f"mission.controllers[{i}]", f"a controller with a design_{c} section in the spec", s._show(c))
    dts = {c: spec[f"design_{c}"]["sample_time"] for c in m["controllers"] if spec.get(f"design_{c}") is not None}
    for c, dt in dts.items():
        if dt is not None and m["duration"] < dt:
            E("mission.duration", f">= design_{c}.sample_time = {dt:g} s (at least one controller sample)",
              m["duration"])
    prof = m["depth_profile"]
    if prof is not None:
        tt, vv = prof["times"], prof["values"]
        if len(tt) < 1 or len(tt) != len(vv) or any(b <= a for a, b in zip(tt, tt[1:])):
            E("mission.depth_profile.times", "increasing times, as many as values", tt)
    prev = m["start"]["position"][:2]
    for i, wp in enumerate(m["waypoints"]):
        if wp[0] == prev[0] and wp[1] == prev[1]:
            E(f"mission.waypoints[{i}]", "a waypoint other than the one before (or the start): a leg of length > 0",
              wp)
        prev = wp


def _check_sweep(spec: dict, vehicle: dict, path, errors: list):
    from .sweep.checks import check_sweep
    check_sweep(spec, _SECTION_NODES, path, errors)


def _check_schedule(spec: dict, vehicle: dict, path, errors: list):
    check_schedule(spec, path, errors)


def sweep_integer_keys(spec: dict) -> tuple:
    """The keys of ``spec['sweep']``'s parameters that are integer settings."""
    from .sweep.checks import integer_keys
    return integer_keys(spec["sweep"], _SECTION_NODES)


def point_study(study: "Study", overrides: dict) -> "Study":
    """The Study of a sweep point: ``study`` with ``overrides`` ({section: mapping}) deep-merged
    into its validated sections (:func:`auvctl.overrides.deep_merge`), without the sections
    :data:`auvctl.overrides.DERIVED_DROPPED` (variants, campaign, sweep, schedule: a point runs
    linearize .. compare only), validated as a whole like any study. A sweep point overrides design
    and simulate keys; a schedule point the operating point (:func:`auvctl.overrides.operating_point_override`).

    Raises
    ------
    SpecError
        The merged spec is not valid (a cross-field rule the point's values break).
    """
    from .overrides import deep_merge
    doc = {k: v for k, v in study.spec.items() if k not in DERIVED_DROPPED}
    for section, o in overrides.items():
        doc[section] = deep_merge(study.spec.get(section) or {}, o)
    errors = []
    spec = s.collect(errors, s.validate, STUDY_SCHEMA, doc, study.path)
    if isinstance(spec, dict):
        _complete(spec, study.vehicle, study.path, errors)
    s.raise_collected(errors)
    digest = canonical_hash({"study": spec, "vehicle": study.vehicle})
    return Study(path=study.path, spec=spec, vehicle_path=study.vehicle_path, vehicle=study.vehicle, sha256=digest)



def point_studies(study) -> list:
    """Each point of the schedule of ``study`` (an :class:`auvctl.spec.Study`) with its study, as
    ``[(SchedulePoint, Study)]``: the study with the operating point's speed and pitch replaced, validated
    (:func:`point_study`).

    Raises
    ------
    SpecError
        A point's study is not valid; the error names the point's ``schedule.speeds[i]``.
    """
    out = []
    for i, p in enumerate(schedule_points(study.spec)):
        try:
            pstudy = point_study(study, operating_point_override(study.spec["operating_point"], p.speed, p.pitch))
        except SpecError as exc:
            raise SpecError(study.path, f"schedule.speeds[{i}]", "an operating point whose study is valid",
                            f"{p.speed:g} m/s", detail=f"point {p.name}: {exc}") from exc
        out.append((p, pstudy))
    return out

def _inside(key, reported):
    """Whether ``key`` is, or lies inside, one of the ``reported`` key paths."""
    return any(key == k or key.startswith((k + ".", k + "[")) for k in reported)


def _flat(errors):
    for e in errors:
        yield from (e.errors if isinstance(e, s.SpecErrors) else [e])


def _vehicle(raw, path, errors: list):
    """The validated vehicle (partial, with None where a value failed, if it has schema errors)."""
    n = len(errors)
    spec = s.collect(errors, s.validate, VEHICLE_SCHEMA, raw, path)
    if not isinstance(spec, dict):
        return spec
    if len(errors) == n:
        _check_vehicle_semantics(spec, path, errors)
        return spec
    cross = []
    try:
        _check_vehicle_semantics(spec, path, cross)
    except (TypeError, KeyError, AttributeError, IndexError, ValueError):
        pass
    reported = [e.key for e in _flat(errors[n:])]
    errors += [e for e in cross if not _inside(e.key, reported)]
    return spec


def load_vehicle(path) -> tuple[dict, Path]:
    """Load and validate a vehicle spec; return (spec, resolved path). Every error at once."""
    path = _resolve(str(path))
    errors = []
    spec = _vehicle(read_yaml(path), path, errors)
    s.raise_collected(errors)
    return spec, path


@dataclass(frozen=True)
class Study:
    """A validated study spec with its vehicle.

    Attributes
    ----------
    path, vehicle_path : Path
    spec : dict  the validated study spec
    vehicle : dict  the validated vehicle spec
    sha256 : str  hash of the canonical content of both (study + vehicle)
    variants : dict  name -> Study of each variant (its overrides merged in, no variants of its own)
    """

    path: Path
    spec: dict
    vehicle_path: Path
    vehicle: dict
    sha256: str
    variants: dict = field(default_factory=dict)


def load_study(path=DEFAULT_STUDY, *, allow_external_vehicle: bool = False) -> Study:
    """Load and validate a study spec and the vehicle it names.

    Every problem is reported at once (one :class:`auvctl.schema.SpecErrors`): the
    schema errors of the study and of its vehicle, then the cross-field checks the
    stages would otherwise make later (sizes against ``linearize.states``/``outputs``
    /``inputs`` and the vehicle's fins, sample times against durations, names) and
    the resource limits of :mod:`auvctl.limits`.

    ``allow_external_vehicle``: accept a vehicle spec outside the study's folder and
    the built-in specs (see :func:`resolve_vehicle`).
    """
    path = _resolve(str(path))
    raw = read_yaml(path)
    errors = []
    spec = s.collect(errors, s.validate, STUDY_SCHEMA, raw, path)
    name = raw.get("vehicle")
    vehicle = vehicle_path = None
    if isinstance(name, str) and len(name) <= 1000:
        vehicle_path = s.collect(errors, resolve_vehicle, name, path, allow_external_vehicle)
        if vehicle_path is not None:
            vraw = s.collect(errors, read_yaml, vehicle_path)
            if vraw is not None:
                vehicle = _vehicle(vraw, vehicle_path, errors)
    if not isinstance(spec, dict) or not isinstance(vehicle, dict):
        s.raise_collected(errors)
    _complete(spec, vehicle, path, errors)
    variants = {}
    if not errors:  # a variant is the study with its overrides merged in: checked once the study is valid
        for name, variant in (spec.get("variants") or {}).items():
            variants[name] = _variant_study(raw, spec, name, variant["overrides"], path, vehicle, vehicle_path,
                                            errors)
    s.raise_collected(errors)
    digest = canonical_hash({"study": spec, "vehicle": vehicle})
    return Study(path=path, spec=spec, vehicle_path=vehicle_path, vehicle=vehicle, sha256=digest, variants=variants)


def _variant_study(raw: dict, study: dict, name: str, overrides: dict, path, vehicle, vehicle_path, errors: list):
    """The Study of variant ``name`` of the validated ``study`` (None if its merged spec has errors,
    which go to ``errors``)."""
    found = []
    spec = s.collect(found, s.validate, STUDY_SCHEMA, variant_document(raw, study, overrides), path)
    if isinstance(spec, dict):
        _complete(spec, vehicle, path, found)
    errors += [variant_error(name, overrides, e) for e in _flat(found)]
    if found:
        return None
    digest = canonical_hash({"study": spec, "vehicle": vehicle})
    return Study(path=path, spec=spec, vehicle_path=vehicle_path, vehicle=vehicle, sha256=digest)


def _complete(spec: dict, vehicle: dict, path, errors: list) -> None:
    """Fill the default sections and append the cross-field and budget errors of a schema-checked spec.

    ``errors`` holds the schema errors found so far (of the study and its vehicle); the
    cross-field checks of a section with schema errors are made where they can be, and
    none repeats a key already reported.
    """
    schema_errors = list(_flat(errors))
    dirty = {e.key.split(".")[0].split("[")[0] for e in schema_errors if e.path == str(path)}
    if any(e.path != str(path) for e in schema_errors):
        dirty.add("(vehicle)")
    for section in DEFAULTED_SECTIONS:
        node = STUDY_SCHEMA.fields[section].node
        if spec.get(section) is None and section not in dirty:
            spec[section] = s.validate(node, {}, path, section)
    cross = []
    for fn, needs in ((_check_operating_point, ("operating_point", "(vehicle)")),
                      (_check_linearize, ("linearize", "(vehicle)")),
                      (_check_design_smc, ("design_smc", "linearize", "(vehicle)")),
                      (_check_design_mu, ("design_mu",)),
                      (_check_actuator_aware, ("design_mu", "simulate", "(vehicle)")),
                      (_check_design_lqr, ("design_lqr", "linearize", "(vehicle)")),
                      (_check_simulate, ("simulate", "design_smc", "design_mu", "design_lqr", "(vehicle)")),
                      (_check_campaign, ("campaign", "simulate", "(vehicle)")),
                      (_check_sweep, ("sweep", "design_smc", "design_mu", "design_lqr", "simulate")),
                      (_check_robustness, ("robustness", "campaign", "simulate", "design_lqr", "(vehicle)")),
                      (_check_schedule, ("schedule", "operating_point")),
                      (_check_mission, ("mission", "design_smc", "design_mu", "design_lqr"))):
        if spec.get(needs[0]) is None:
            continue
        if not dirty.intersection(needs):
            fn(spec, vehicle, path, cross)
            continue
        # a section with schema errors holds None where a value failed: check what can be
        # checked, and drop what a failed value stops or what repeats a reported key
        try:
            fn(spec, vehicle, path, cross)
        except (TypeError, KeyError, AttributeError, IndexError, ValueError, ZeroDivisionError):
            pass
    reported = [e.key for e in schema_errors]
    errors += [e for e in _flat(cross) if not _inside(e.key, reported)]
    if not errors:
        limits.check_budget(spec, vehicle, path, errors)


def check_campaign_samples(study: Study, samples: int, key: str = "--samples") -> None:
    """Refuse a campaign of ``samples`` samples (e.g. the command line's ``-n``) beyond the limits.

    The same bounds as ``campaign.samples``: at most :data:`MAX_CAMPAIGN_SAMPLES`,
    and the estimated memory and CPU time of :mod:`auvctl.limits`.
    """
    if isinstance(samples, bool) or not isinstance(samples, int) or not 1 <= samples <= MAX_CAMPAIGN_SAMPLES:
        raise SpecError(study.path, key, f"an integer >= 1 and <= {MAX_CAMPAIGN_SAMPLES}", s._show(samples))
    if study.spec.get("campaign") is None:
        raise SpecError(study.path, "campaign", "a campaign section", "nothing")
    errors = []
    limits.check_campaign_samples(study.spec, study.vehicle, study.path, samples, key, errors)
    s.raise_collected(errors)


def check_scenario(study: Study, scenario, key: str = "scenario") -> dict:
    """One scenario in the form of a ``simulate.scenarios`` item, validated for ``study``.

    The schema of a scenario (defaults filled in) and the cross-field checks
    ``simulate`` makes (reference keys per kind, duration against the sample times,
    hull coefficient names of the vehicle). Errors are :class:`auvctl.schema.SpecErrors`
    whose keys start with ``key`` (e.g. ``scenario.references.psi.rate``).
    """
    where = "(scenario mapping)"
    errors = []
    sc = s.collect(errors, s.validate, _SCENARIO, scenario, where, key)
    s.raise_collected(errors)
    sim = dict(study.spec.get("simulate") or s.validate(_SIMULATE, {"scenarios": [sc]}, where, "simulate"))
    sim["scenarios"], sim["range_search"] = [sc], None
    cross = []
    _check_simulate({**study.spec, "simulate": sim}, study.vehicle, where, cross)
    prefix = "simulate.scenarios[0]"
    errors = [SpecError(e.path, key + e.key[len(prefix):], e.expected, e.received)
              for e in cross if e.key.startswith(prefix)]
    s.raise_collected(errors)
    return sc
