"""Run one scenario with one controller on the nonlinear (or linear) vehicle.

The linear plant (``SimulationSettings.plant = 'linear'``) is the attitude model
x' = A x + B (delta - delta_trim) on the states :data:`ATTITUDE_STATES` with the
fins as inputs (:func:`attitude_model` selects it from the full Jacobians); it
ignores currents and hull perturbations. ``fin_limits = False`` removes the fin
angle and rate limits (infinite limits: the servo is then the plain first-order
lag of time constant ``actuator_time_constant``), which with the linear plant
gives the linear prediction of a loop.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import SimulationError
from ..vehicle.compiled import pack
from ..vehicle.model import VehicleModel
from .closed_loop import STATUS, LoopController, LoopFins, LoopInputs, LoopOutputs, LoopPlant, closed_loop, compiled_loop
from .controllers import LtiController, SmcController
from .scenario import Scenario, noise_samples, reference

__all__ = ["SimulationSettings", "SimulationResult", "simulate", "perturbed_model", "attitude_model",
           "ATTITUDE_STATES", "linear_prediction", "check_simulation_inputs", "anti_windup_band",
           "simulator_needs_compiling", "COMPILING_MESSAGE"]

#: what a stage says before the first simulation when the simulator is not compiled yet
#: (measured: 18 s of CPU time, 57 s of wall time at load 12 on 2 cores; numba then caches it on disk)
COMPILING_MESSAGE = ("compiling the simulator (once: about 15 s of CPU time, longer on a busy machine; cached "
                     "for later runs)...")


def simulator_needs_compiling() -> bool:
    """Whether the next simulation compiles the simulator first (see :func:`auvctl.vehicle.compiled.compilation_pending`)."""
    from ..vehicle.compiled import compilation_pending
    return compilation_pending(compiled_loop)


#: states of the linear plant, in the simulator's order (indices 3..11 of the 12-state vector)
ATTITUDE_STATES = ("phi", "theta", "psi", "u", "v", "w", "p", "q", "r")


@dataclass(frozen=True)
class SimulationSettings:
    """Integration and actuator settings.

    Attributes
    ----------
    substeps : int  RK4 sub-steps per controller sample
    actuator_time_constant : float  [s] fin servo time constant (0: ideal rate-limited servo)
    speed_bound : float  [m/s] |u - u_trim| beyond which a run is declared diverged
    reference_rates : bool  put the commanded angle rates into p, q, r of the SMC reference state
    plant : 'nonlinear' or 'linear'
    fin_limits : bool  enforce the fins' angle and rate limits (False: infinite limits)
    """

    substeps: int = 2
    actuator_time_constant: float = 0.05
    speed_bound: float = 2.0
    reference_rates: bool = False
    plant: str = "nonlinear"
    fin_limits: bool = True


def linear_prediction(settings: SimulationSettings) -> SimulationSettings:
    """The same settings on the linear plant without fin limits (servo time constant, sub-steps kept)."""
    return replace(settings, plant="linear", fin_limits=False)


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Time series of one run (controller samples), in physical units.

    Attributes
    ----------
    t : (N+1,) [s]; x : (N+1, 12) state; fins : (N+1, nf) actual angles [rad];
    commands : (N, nf) commanded angles [rad]; measurements : (N, 3) y_m [rad];
    references : (N+1, 3) attitude references [rad] (absolute);
    controller_state : (N+1, nc); status : 'completed' | 'diverged'; samples : int done;
    max_angle, max_rate : (nf,) the vehicle's fin limits [rad, rad/s] (recorded even when
    the run did not enforce them); fin_names : (nf,) str; fin_limits : whether the run
    enforced the limits.
    """

    controller: str
    scenario: str
    t: np.ndarray
    x: np.ndarray
    fins: np.ndarray
    commands: np.ndarray
    measurements: np.ndarray
    references: np.ndarray
    controller_state: np.ndarray
    status: str
    samples: int
    max_angle: np.ndarray
    max_rate: np.ndarray
    fin_names: tuple = ()
    fin_limits: bool = True

    @property
    def diverged(self) -> bool:
        return self.status != "completed"

    @property
    def attitude(self):
        return self.x[:, 3:6]


def perturbed_model(model: VehicleModel, perturbations: dict) -> VehicleModel:
    """Scale and/or offset named hull coefficients (dimensional values of the model's hull table).

    ``{"Muw": {"scale": 1.2}, "Zw": {"offset": -100.0}}``; unknown names raise KeyError
    (the spec layer validates names first).
    """
    if not perturbations:
        return model
    C = model.hull.coefficients.copy()
    names = list(model.hull.names)
    for name, p in perturbations.items():
        k = names.index(name)
        C[:, k] = C[:, k] * p.get("scale", 1.0) + np.where(C[:, k] != 0, p.get("offset", 0.0), 0.0)
    return replace(model, hull=model.hull.with_coefficients(C))


def attitude_model(A_full, B_full, state_names, input_names, fin_inputs):
    """(A, B) of the linear plant: rows/columns of :data:`ATTITUDE_STATES` and the fin columns.

    From the full Jacobians of ``linearize`` (names in ``state_names``,
    ``input_names``); ``fin_inputs`` are the fins' input names in the model's fin
    order (``model.input_names[:model.n_fins]``). The positions x, y, z are
    dropped as in method.md 2.
    """
    states, inputs = [str(s) for s in state_names], [str(u) for u in input_names]
    missing = [n for n in ATTITUDE_STATES if n not in states] + [u for u in fin_inputs if u not in inputs]
    if missing:
        raise KeyError(f"the linear model lacks {missing}; it has states {states} and inputs {inputs}")
    si = [states.index(s) for s in ATTITUDE_STATES]
    ui = [inputs.index(f) for f in fin_inputs]
    A_full, B_full = np.asarray(A_full, float), np.asarray(B_full, float)
    return A_full[np.ix_(si, si)], B_full[np.ix_(si, ui)]


def anti_windup_band(max_rate, tau, dt) -> np.ndarray:
    """Half-width [rad] of the command band the fins follow unsaturated, around their angle.

    A rate-limited first-order servo delta' = clip((dc - delta) / tau, +/-rate) is the
    linear servo delta' = (u_eff - delta) / tau driven by u_eff = delta + clip(dc - delta,
    +/-rate tau): it is linear while |dc - delta| <= rate tau. For the ideal rate limiter
    (tau = 0) the band is rate dt, the step it completes within one sample.
    """
    rate = np.asarray(max_rate, float)
    return np.ascontiguousarray(rate * (float(tau) if tau > 0 else float(dt)))


def _shape(name, a, want, errors):
    a = np.asarray(a)
    ok = a.ndim == len(want) and all(w is None or s == w for s, w in zip(a.shape, want))
    if not ok:
        shown = "x".join("any" if w is None else str(w) for w in want)
        errors.append(f"{name} must be {shown}, got {'x'.join(map(str, a.shape)) or 'a scalar'}")
    elif a.size and not np.all(np.isfinite(a)):
        errors.append(f"{name} must be finite")


def check_simulation_inputs(model: VehicleModel, x_trim, u_trim, controller, scenario: Scenario,
                            settings: SimulationSettings, linear=None) -> None:
    """Check sizes and sample time before the compiled loop, which does not check them.

    The controller must command every fin of the model (an LTI controller: ``Ck``
    and ``Dk`` with one row per fin, ``Bk`` and ``Dk`` with one column per attitude
    error; an SMC law: ``G`` with more than ``2 n_fins`` rows on the 9 attitude-model
    states and its 0 to 3 integrators of the attitude error, a 9-state estimator on 3
    measurements); the sample time must be finite,
    > 0 and at most the scenario's duration. Raises SimulationError listing every
    mismatch.
    """
    n = model.n_fins
    name = getattr(controller, "name", type(controller).__name__)
    errors = []
    dt = getattr(controller, "dt", None)
    if isinstance(dt, bool) or not isinstance(dt, (int, float, np.floating)) or not np.isfinite(dt) or dt <= 0:
        errors.append(f"sample time dt must be a finite number > 0 [s], got {dt!r}")
    elif not scenario.duration >= dt:
        errors.append(f"sample time dt = {dt:g} s must not exceed the scenario duration {scenario.duration:g} s")
    _shape("x_trim", x_trim, (12,), errors)
    if np.asarray(u_trim).ndim != 1 or np.asarray(u_trim).shape[0] < n + 6:
        errors.append(f"u_trim must hold the {n} fins and 6 generalised forces, got shape {np.shape(u_trim)}")
    _shape("scenario output_uncertainty", scenario.output_uncertainty, (3, 3), errors)
    if isinstance(controller, LtiController):
        nc = np.asarray(controller.Ak).shape[0] if np.asarray(controller.Ak).ndim == 2 else -1
        _shape("Ak", controller.Ak, (nc, nc), errors)
        _shape("Bk", controller.Bk, (nc, 3), errors)
        _shape(f"Ck (one row per fin of the model: {n})", controller.Ck, (n, nc), errors)
        _shape(f"Dk (one row per fin of the model: {n}, one column per attitude error: 3)", controller.Dk,
               (n, 3), errors)
        if controller.L is not None:
            _shape(f"L (anti-windup gain: one row per controller state, one column per fin: {n})", controller.L,
                   (nc, n), errors)
    elif isinstance(controller, SmcController):
        G = np.asarray(controller.G)
        ni = controller.n_integrators
        if isinstance(ni, bool) or not isinstance(ni, (int, np.integer)) or not 0 <= ni <= 3:
            errors.append(f"n_integrators must be an integer from 0 to 3 (one per attitude error), got {ni!r}")
            ni = 0
        _shape(f"G (the law's stacked gain on {ni} integrators and the 9 attitude-model states)", G,
               (None, 9 + ni), errors)
        if G.ndim == 2 and G.shape[0] <= 2 * n:
            errors.append(f"G must have more than 2 x {n} rows (linear part and N for each fin of the model, "
                          f"then M), got {G.shape[0]}")
        _shape("Ad", controller.Ad, (9, 9), errors)
        _shape(f"Bd (one column per fin of the model: {n})", controller.Bd, (9, n), errors)
        _shape("C", controller.C, (3, 9), errors)
        _shape("M", controller.M, (9, 3), errors)
        F = np.asarray(controller.F_ff)
        if not (F.ndim == 2 and F.shape[1] == 9 and F.shape[0] in (0, n)):
            errors.append(f"F_ff must be {n}x9 or 0x9, got {'x'.join(map(str, F.shape))}")
    else:
        errors.append(f"an SmcController or LtiController, got {type(controller).__name__}")
    if settings.plant == "linear":
        if linear is None:
            errors.append("settings.plant 'linear' needs linear=(A, B)")
        else:
            _shape("linear A", linear[0], (9, 9), errors)
            _shape(f"linear B (one column per fin: {n})", linear[1], (9, n), errors)
    if errors:
        raise SimulationError(f"controller {name!r} does not fit the model ({n} fins): " + "; ".join(errors))


def simulate(model: VehicleModel, x_trim, u_trim, controller, scenario: Scenario,
             settings: SimulationSettings = SimulationSettings(), linear=None, noise_stream: int = 0,
             packed=None) -> SimulationResult:
    """Simulate ``scenario`` with ``controller`` (SmcController or LtiController).

    Sizes and the sample time are checked first (:func:`check_simulation_inputs`).

    ``linear``: (A, B) of the attitude model, needed when settings.plant == 'linear'.
    ``packed``: a precomputed ``pack(model)`` of the unperturbed model (saves work in
    sweeps); the scenario's coefficient perturbations are applied here, in one place.
    """
    check_simulation_inputs(model, x_trim, u_trim, controller, scenario, settings, linear)
    dt = controller.dt
    N = int(round(scenario.duration / dt))
    t = np.arange(N + 1) * dt
    n = model.n_fins
    if scenario.perturbations:
        P = pack(perturbed_model(model, scenario.perturbations))
    else:
        P = packed if packed is not None else pack(model)
    r, rdot = reference(scenario, t[:-1])
    x_ref = np.zeros((N, 9))
    x_ref[:, :3] = r
    if settings.reference_rates:
        x_ref[:, 6:9] = rdot
    noise = noise_samples(scenario, N, dt, noise_stream)
    Delta = np.asarray(scenario.output_uncertainty, float)
    current = np.tile(np.asarray(scenario.current, float), (N, 1))
    current_dot = np.zeros((N, 3))
    earth = scenario.current_frame == "earth"
    x_trim = np.asarray(x_trim, float)
    fin_trim = np.ascontiguousarray(u_trim[:n], float)
    tau_g = np.ascontiguousarray(u_trim[n:n + 6], float)
    X = np.zeros((N + 1, 12)); FIN = np.zeros((N + 1, n)); CMD = np.zeros((N, n)); YM = np.zeros((N, 3))
    XC = np.zeros((N + 1, controller.n_states))
    if settings.plant == "linear":
        A_lin, B_lin = (np.ascontiguousarray(m, float) for m in linear)
        plant_linear = 1
    else:
        A_lin, B_lin = np.zeros((9, 9)), np.zeros((9, n))
        plant_linear = 0
    e33 = np.zeros((3, 3))
    c = np.ascontiguousarray
    if isinstance(controller, SmcController):
        args = (c(controller.G), controller.rho, controller.delta, c(controller.F_ff), c(controller.Ad),
                c(controller.Bd), c(controller.C), c(controller.M), np.zeros((1, 1)), np.zeros((1, 3)),
                np.zeros((n, 1)), np.zeros((n, 3)), np.zeros((1, 0)), np.zeros(n))
    elif isinstance(controller, LtiController):
        args = (np.zeros((2 * n + 1, 9)), 0.0, 0.0, np.zeros((0, 9)), np.zeros((1, 1)), np.zeros((1, n)),
                np.zeros((3, 1)), np.zeros((1, 3)), c(controller.Ak), c(controller.Bk), c(controller.Ck),
                c(controller.Dk), controller.Lk,
                anti_windup_band(model.fins.max_rate if settings.fin_limits and controller.aw_rate_limit
                                 else np.full(n, np.inf), settings.actuator_time_constant, dt))
    else:  # pragma: no cover - typed by the callers
        raise TypeError(f"unknown controller type {type(controller).__name__}")
    if settings.fin_limits:
        max_angle, max_rate = (np.ascontiguousarray(v, float) for v in (model.fins.max_angle, model.fins.max_rate))
    else:  # fin_angle and the command clip are exact with infinite limits (first-order lag only)
        max_angle, max_rate = np.full(n, np.inf), np.full(n, np.inf)
    status, done = closed_loop(
        LoopPlant(P, plant_linear, A_lin, B_lin, x_trim.copy(), fin_trim, tau_g, x_trim, float(settings.speed_bound)),
        LoopFins(max_angle, max_rate, float(settings.actuator_time_constant), dt, int(settings.substeps)),
        LoopController(controller.kind, *args),
        LoopInputs(x_ref, np.ascontiguousarray(r), noise,
                   np.ascontiguousarray(Delta if Delta.shape == (3, 3) else e33), current, current_dot, earth),
        LoopOutputs(X, FIN, CMD, YM, XC))
    refs = np.vstack([r, r[-1:]]) + x_trim[3:6]
    return SimulationResult(controller.name, scenario.name, t[:done + 1], X[:done + 1], FIN[:done + 1],
                            CMD[:done], YM[:done], refs[:done + 1], XC[:done + 1], STATUS[int(status)],
                            int(done), model.fins.max_angle.copy(), model.fins.max_rate.copy(),
                            tuple(model.fins.names), bool(settings.fin_limits))
