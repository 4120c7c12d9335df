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

from ..vehicle.compiled import pack
from ..vehicle.model import VehicleModel
from .closed_loop import STATUS, closed_loop
from .controllers import LtiController, SmcController
from .scenario import Scenario, noise_samples, reference

__all__ = ["SimulationSettings", "SimulationResult", "simulate", "perturbed_model", "attitude_model",
           "ATTITUDE_STATES", "linear_prediction"]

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


def simulate(model: VehicleModel, x_trim, u_trim, controller, scenario: Scenario,
             settings: SimulationSettings = SimulationSettings(), linear=None, noise_stream: int = 0,
             packed=None) -> SimulationResult:
    """Simulate ``scenario`` with ``controller`` (SmcController or LtiController).

    ``linear``: (A, B) of the attitude model, needed when settings.plant == 'linear'.
    ``packed``: a precomputed ``pack(model)`` of the unperturbed model (saves work in
    sweeps); the scenario's coefficient perturbations are applied here, in one place.
    """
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
                np.zeros((n, 1)), np.zeros((n, 3)))
    elif isinstance(controller, LtiController):
        args = (np.zeros((2 * n + 1, 9)), 0.0, 0.0, np.zeros((0, 9)), np.zeros((1, 1)), np.zeros((1, n)),
                np.zeros((3, 1)), np.zeros((1, 3)), c(controller.Ak), c(controller.Bk), c(controller.Ck),
                c(controller.Dk))
    else:  # pragma: no cover - typed by the callers
        raise TypeError(f"unknown controller type {type(controller).__name__}")
    if settings.fin_limits:
        max_angle, max_rate = (np.ascontiguousarray(v, float) for v in (model.fins.max_angle, model.fins.max_rate))
    else:  # fin_angle and the command clip are exact with infinite limits (first-order lag only)
        max_angle, max_rate = np.full(n, np.inf), np.full(n, np.inf)
    status, done = closed_loop(
        P, plant_linear, A_lin, B_lin, x_trim.copy(), fin_trim, tau_g, max_angle, max_rate,
        float(settings.actuator_time_constant), dt, int(settings.substeps), controller.kind, *args,
        x_ref, np.ascontiguousarray(r), noise, np.ascontiguousarray(Delta if Delta.shape == (3, 3) else e33),
        current, current_dot, earth, x_trim, float(settings.speed_bound), X, FIN, CMD, YM, XC)
    refs = np.vstack([r, r[-1:]]) + x_trim[3:6]
    return SimulationResult(controller.name, scenario.name, t[:done + 1], X[:done + 1], FIN[:done + 1],
                            CMD[:done], YM[:done], refs[:done + 1], XC[:done + 1], STATUS[int(status)],
                            int(done), model.fins.max_angle.copy(), model.fins.max_rate.copy(),
                            tuple(model.fins.names), bool(settings.fin_limits))
