"""The public Python API: a run folder as an object (issue 14).

    import auvctl
    run = auvctl.load_run("runs/nps_auv2_3ms")
    G = run.plant()              # python-control StateSpace: 9 states, 8 fins -> phi, theta, psi (named)
    K = run.controller("mu")     # the mu controller as designed (continuous), named signals
    sim = run.simulate("A", "mu")  # case A on the nonlinear vehicle: time series and metrics
    mu = run.mu("mu")            # robust performance: mu upper and lower bound over frequency

Everything is read from the run folder's artifacts, each verified on read
(:func:`auvctl.artifacts.read_artifact`: manifest self-hash, data files, parents); a
missing one is an :class:`~auvctl.errors.ArtifactError` that names the command
that makes it. The computations are the library's, the same the stages call:
the simulator's controllers (:func:`auvctl.stages.simulate.load_controllers`),
:func:`auvctl.simulation.runner.simulate` and
:func:`auvctl.simulation.metrics.run_metrics`, the robust-performance mu of
``analyze`` (generalized plant of the mu design's weights,
:func:`auvctl.analysis.mu.mu_frequency_response`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import control
import numpy as np

from .artifacts import Artifact, canonical_hash, read_artifact
from .records import LinearizeRecord, SmcDesignRecord, read_record
from .errors import ArtifactError, ParentMismatchError, SynthesisError
from .pipeline import CAMPAIGN, STAGES, stage
from .spec import Study, check_scenario, load_study
from .simulation.controllers import LtiController, SmcController
from .simulation.metrics import run_metrics
from .simulation.runner import (SimulationResult, SimulationSettings, attitude_model, linear_prediction,
                                simulate as run_simulation)
from .simulation.scenario import Scenario

__all__ = ["CONTROLLERS", "Run", "load_run", "OperatingPoint", "SlidingModeController", "Simulation",
           "LoopMu"]

#: controller names of a run folder, with the stage that designs each
CONTROLLERS = {"mu": "design mu", "smc": "design smc", "lqr": "design lqr"}

#: the analysis grid of ``analyze`` [rad/s]: 400 points from 1e-4 to 1e4
DEFAULT_OMEGA = (1e-4, 1e4, 400)


def _missing(name: str, folder: Path) -> ArtifactError:
    st = stage(name)
    return ArtifactError(f"{folder}: no {st.manifest}: run `{st.command}` first")


@dataclass(frozen=True)
class OperatingPoint:
    """The trim of ``linearize``: the full state and input vectors with their names.

    x [m, rad, m/s, rad/s] over ``state_names`` (x y z phi theta psi u v w p q r);
    u over ``input_names`` (fins [rad], tau [N, N m], current [m/s] and its
    derivative [m/s^2]).
    """

    x: np.ndarray
    u: np.ndarray
    state_names: tuple
    input_names: tuple

    def state(self, name: str) -> float:
        return float(self.x[self.state_names.index(name)])

    def input(self, name: str) -> float:
        return float(self.u[self.input_names.index(name)])


@dataclass(frozen=True, eq=False)
class SlidingModeController:
    """The sliding mode controller of ``design smc``: law and Kalman estimator (method.md 3).

    Law (deviation coordinates, e = [x_I; x_hat - x_ref]): v = G e, u_fins =
    v[:m] + rho v[m:2m] / (||v[2m:]|| + delta) (+ F_ff x_ref), the unit vector law with
    boundary layer ``delta``; ``m`` fins. Estimator: the current-form discrete Kalman
    filter x_filt = x_pred + M (y_m - C x_pred), x_pred+ = Ad x_filt + Bd u, sample time
    ``dt`` [s]. ``sampled`` is the object the simulator runs
    (:class:`auvctl.simulation.controllers.SmcController`); ``surface`` holds the
    design's S, L, N, M (regular form, method.md 3) and ``T_alloc`` the fin allocation.
    """

    sampled: SmcController
    surface: dict
    states: tuple
    outputs: tuple
    fins: tuple
    _arrays: SmcDesignRecord | None = field(repr=False, default=None)

    @property
    def G(self) -> np.ndarray:
        return self.sampled.G

    @property
    def rho(self) -> float:
        return self.sampled.rho

    @property
    def delta(self) -> float:
        return self.sampled.delta

    @property
    def n_integrators(self) -> int:
        return self.sampled.n_integrators

    @property
    def estimator(self) -> dict:
        """The discrete estimator: Ad, Bd, C, M and dt [s]."""
        c = self.sampled
        return {"Ad": c.Ad, "Bd": c.Bd, "C": c.C, "M": c.M, "dt": c.dt}

    def linearized(self) -> control.StateSpace:
        """The small-signal LTI equivalent u = K(s) e of ``analyze`` (inside the boundary layer,
        continuous Kalman estimator; :func:`auvctl.analysis.controller_analysis.smc_equivalent_controller`)."""
        from .analysis.controller_analysis import smc_equivalent_controller
        K = smc_equivalent_controller(self._arrays)
        return control.ss(K.A, K.B, K.C, K.D, inputs=[f"e_{o}" for o in self.outputs], outputs=list(self.fins),
                          name="K_smc")


@dataclass(frozen=True, eq=False)
class Simulation:
    """One simulated scenario: the simulator's time series (``result``) and their metrics.

    ``result``: :class:`auvctl.simulation.runner.SimulationResult` (t [s], x (N+1, 12),
    fins and commands [rad], measurements [rad], references [rad], controller state);
    ``metrics``: :func:`auvctl.simulation.metrics.run_metrics` (the simulate stage's).
    """

    scenario: Scenario
    controller: str
    settings: SimulationSettings
    result: SimulationResult
    metrics: dict

    @property
    def status(self) -> str:
        return self.result.status


@dataclass(frozen=True, eq=False)
class LoopMu:
    """Robust performance mu of one controller's loop over frequency (``analyze``'s definition).

    The loop F_l(P, K) of the generalized plant P of the mu design's weights (additive
    uncertainty on M_o = K S_o, performance on S_o) against its block structure; every
    value is a bound: ``mu_upper_bound`` (D-scaling) and ``mu_lower_bound`` (verified
    destabilising perturbation) at ``omega_rad_s``. sup mu < 1 (the upper bound's peak)
    certifies robust performance.
    """

    controller: str
    omega_rad_s: np.ndarray
    mu_upper_bound: np.ndarray
    mu_lower_bound: np.ndarray
    mu_upper_bound_peak: float
    mu_lower_bound_peak: float
    peak_frequency_rad_s: float
    blocks: list
    weights: str
    response: object = field(repr=False, default=None)

    @property
    def robust_performance_achieved(self) -> bool:
        return bool(self.mu_upper_bound_peak < 1.0)


class Run:
    """A run folder (``auvctl run`` output) as Python objects; see the module docstring.

    Use :func:`load_run`. Artifacts are read (and verified) when first needed.
    """

    def __init__(self, folder, spec=None, *, allow_external_vehicle: bool = False):
        folder = Path(folder)
        if not folder.is_dir():
            raise ArtifactError(f"{folder}: not a run folder (no such folder)")
        self.folder = folder
        self._spec = spec
        self._allow_external = allow_external_vehicle
        self._study = None
        self._cache: dict = {}
        self.artifact("linearize")  # a run folder has at least the linear model

    def __repr__(self) -> str:
        return f"Run({str(self.folder)!r})"

    # --- artifacts ----------------------------------------------------------------------------------

    def artifact(self, name: str) -> Artifact:
        """The verified artifact of stage ``name`` (``'linearize'``, ``'design mu'``, ...)."""
        if name not in self._cache:
            st = stage(name)
            path = self.folder / st.manifest
            if not path.exists():
                raise _missing(name, self.folder)
            self._cache[name] = read_artifact(path, kind=st.module.KIND)
        return self._cache[name]

    def has(self, name: str) -> bool:
        """Whether the folder has the artifact of stage ``name`` (not verified)."""
        return (self.folder / stage(name).manifest).exists()

    @property
    def artifacts(self) -> dict:
        """Every artifact of the folder by stage name, each verified."""
        return {st.name: self.artifact(st.name) for st in (*STAGES, CAMPAIGN) if self.has(st.name)}

    # --- the study ----------------------------------------------------------------------------------

    @property
    def study(self) -> Study:
        """The study the run was made from (the spec path recorded by ``linearize``, or ``spec``).

        In a variant's folder (``variants/<name>/``) or a schedule point's (``schedule/<point>/``)
        it is that variant's or point's study (the study with its overrides merged in), when its
        hash is the one ``linearize`` recorded.

        Its vehicle must be the one ``linearize`` used (the vehicle hash recorded in its
        provenance), else :class:`~auvctl.errors.ParentMismatchError`.
        """
        if self._study is None:
            lin = self.artifact("linearize")
            rec = lin.provenance.get("spec") or {}
            path = self._spec if self._spec is not None else rec.get("path")
            if path is None:
                raise ArtifactError(f"{lin.path}: records no spec path; pass spec= to load_run")
            if self._spec is None and not Path(path).exists():
                raise ArtifactError(f"{lin.path}: the study spec it was made from, {path}, does not exist "
                                    f"(moved, or a relative path from another folder): pass spec= to load_run")
            study = load_study(path, allow_external_vehicle=self._allow_external)
            if rec.get("sha256") not in (None, study.sha256):  # a variant's or a schedule point's folder
                study = _derived_study(study, self.folder, rec["sha256"]) or study
            if rec.get("vehicle_sha256") not in (None, canonical_hash(study.vehicle)):
                raise ParentMismatchError(f"{lin.path}: made from another vehicle spec than the one of "
                                          f"{study.path} ({study.vehicle_path}); rerun `auvctl linearize`")
            self._study = study
        return self._study

    # --- plant --------------------------------------------------------------------------------------

    def operating_point(self) -> OperatingPoint:
        """The trimmed operating point of ``linearize``."""
        z = self._linearize()
        return OperatingPoint(np.array(z.x_trim, float), np.array(z.u_trim, float), z.full_states, z.full_inputs)

    def plant(self, full: bool = False) -> control.StateSpace:
        """The linear model of ``linearize`` as a python-control StateSpace with named signals.

        ``full=False``: the attitude model (states [phi theta psi u v w p q r], the fins
        as inputs [rad], outputs phi, theta, psi [rad]). ``full=True``: the 12-state
        Jacobian model (all 20 inputs: fins, tau, current and its derivative), with the
        full state as output (C = I, D = 0). Deviations from the trim.
        """
        z = self._linearize()
        if not full:
            from .analysis.controller_analysis import attitude_plant
            return attitude_plant(z)
        states = list(z.full_states)
        A, B = np.asarray(z.A_full, float), np.asarray(z.B_full, float)
        return control.ss(A, B, np.eye(len(states)), np.zeros((len(states), B.shape[1])),
                          inputs=list(z.full_inputs), outputs=states, states=states, name="G_full")

    def _linearize(self) -> LinearizeRecord:
        """The typed record of the ``linearize`` artifact (:class:`auvctl.records.LinearizeRecord`)."""
        return read_record(self.artifact("linearize"))

    # --- controllers --------------------------------------------------------------------------------

    def _check_name(self, name) -> str:
        if name not in CONTROLLERS:
            raise ArtifactError(f"controller: expected one of {', '.join(CONTROLLERS)}, got {name!r}")
        if not self.has(CONTROLLERS[name]):
            raise _missing(CONTROLLERS[name], self.folder)
        return name

    def sampled_controller(self, name: str):
        """The controller object the simulator runs (``LtiController`` or ``SmcController``),
        loaded as the ``simulate`` stage loads it."""
        from .stages.simulate import load_controllers
        self._check_name(name)
        (ctrl,), _ = load_controllers(self.folder, [name])
        return ctrl

    def _signal_names(self):
        z = self._linearize()
        return [f"e_{o}" for o in z.outputs], list(z.inputs)

    def controller(self, name: str, discrete: bool = False):
        """A designed controller.

        ``'mu'`` and ``'lqr'``: a python-control StateSpace u = K e (e = r - y_m [rad], u the
        fin deflections [rad]) with named inputs and outputs. ``discrete=False``: as
        designed in continuous time (mu: the synthesised, reduced controller; lqr: the LQI
        controller with its continuous Kalman estimator). ``discrete=True``: the sampled
        controller the simulator runs (sample time ``dt``): with an anti-windup gain L its
        last inputs ``aw_<fin>`` take u_sat - u (x+ = A x + B e + L (u_sat - u)).

        ``'smc'``: a :class:`SlidingModeController` (law, estimator, ``.linearized()``).
        """
        self._check_name(name)
        inputs, fins = self._signal_names()
        if name == "smc":
            r = read_record(self.artifact("design smc"))
            return SlidingModeController(
                self.sampled_controller("smc"), {"S": r.S, "L": r.L, "N": r.N, "M": r.M, "P2": r.P2, "Phi": r.Phi,
                                                 "T_alloc": r.T_alloc},
                r.states, tuple(o[2:] for o in inputs), tuple(fins), r)
        if discrete:
            c = self.sampled_controller(name)
            L = c.Lk
            B = np.hstack([c.Bk, L]) if L.shape[1] else c.Bk
            D = np.hstack([c.Dk, np.zeros((c.Dk.shape[0], L.shape[1]))]) if L.shape[1] else c.Dk
            aw = [f"aw_{f}" for f in fins] if L.shape[1] else []
            return control.ss(c.Ak, B, c.Ck, D, c.dt, inputs=inputs + aw, outputs=fins, name=f"K_{name}_sampled")
        if name == "mu":
            r = read_record(self.artifact("design mu"))
            return control.ss(r.K_A, r.K_B, r.K_C, r.K_D, inputs=list(r.K_inputs), outputs=list(r.K_outputs),
                              name="K_mu")
        r = read_record(self.artifact("design lqr"))
        return control.ss(r.Kc_A, r.Kc_B, r.Kc_C, r.Kc_D, inputs=inputs, outputs=fins, name="K_lqr")

    def continuous_controller(self, name: str) -> control.StateSpace:
        """The continuous LTI controller of ``name`` (``smc``: its small-signal equivalent)."""
        K = self.controller(name)
        return K.linearized() if isinstance(K, SlidingModeController) else K

    # --- simulation ---------------------------------------------------------------------------------

    def scenario(self, scenario) -> Scenario:
        """A scenario: a name of the study's ``simulate.scenarios``, a mapping of that form
        (validated, defaults filled in), or a :class:`~auvctl.simulation.scenario.Scenario`."""
        from .stages.simulate import scenarios_from_spec
        if isinstance(scenario, Scenario):
            return scenario
        if isinstance(scenario, str):
            sim = self.study.spec.get("simulate")
            names = [sc["name"] for sc in (sim or {}).get("scenarios") or []]
            if scenario not in names:
                raise ArtifactError(f"{self.study.path}: simulate.scenarios has no scenario {scenario!r} "
                                    f"(it has {', '.join(names) or 'none'}); or pass a mapping")
            return scenarios_from_spec({"scenarios": [sim["scenarios"][names.index(scenario)]]})[0]
        return scenarios_from_spec({"scenarios": [check_scenario(self.study, scenario)]})[0]

    def settings(self) -> SimulationSettings:
        """The simulator settings of the study's ``simulate`` section (defaults without one)."""
        from .stages.simulate import settings_from_spec
        sim = self.study.spec.get("simulate")
        return settings_from_spec(sim) if sim is not None else SimulationSettings()

    def simulate(self, scenario, controller, *, linear: bool = False, noise_stream: int = 0) -> Simulation:
        """Simulate ``scenario`` with ``controller`` as the ``simulate`` stage does.

        ``scenario``: see :meth:`scenario`. ``controller``: ``'smc'``, ``'mu'``, ``'lqr'``,
        or a simulator controller object (``LtiController``/``SmcController``).
        ``linear=True``: the linear prediction (linear attitude model, no fin limits).
        """
        sc = self.scenario(scenario)
        ctrl = controller if isinstance(controller, (LtiController, SmcController)) \
            else self.sampled_controller(controller)
        from .vehicle.model import build_model
        model = build_model(self.study.vehicle)
        z = self._linearize()
        settings = self.settings()
        lin = None
        if linear:
            settings = linear_prediction(settings)
            lin = attitude_model(z.A_full, z.B_full, z.full_states, z.full_inputs,
                                 model.input_names[:model.n_fins])
        res = run_simulation(model, z.x_trim, z.u_trim, ctrl, sc, settings, linear=lin,
                             noise_stream=noise_stream)
        sim = self.study.spec.get("simulate") or {}
        metrics = run_metrics(res, sc, sim.get("settling_band", 0.05), sim.get("final_window", 2.0))
        return Simulation(sc, ctrl.name, settings, res, metrics)

    # --- robustness ---------------------------------------------------------------------------------

    def mu(self, controller: str, omega=None) -> LoopMu:
        """Robust performance mu (upper and lower bound) of ``controller``'s loop, as ``analyze``.

        ``omega`` [rad/s]: the frequency grid (default: analyze's, 400 points from 1e-4 to
        1e4 rad/s; peaks are refined). The weights are those the mu design recorded, or
        the spec's when the run has no mu design.
        """
        from .analysis.controller_analysis import robust_performance_mu
        from .analysis.loops import closed_loop_poles
        from .stages import mu_weights
        G = self.plant()
        K = self.continuous_controller(controller)
        if self.has("design mu"):
            dw, source = mu_weights.weights_from_summary(self.artifact("design mu").summary["weights"]), "design mu"
        else:
            dw, source = mu_weights.design_weights(self.study, G), "spec"
        P = mu_weights.generalized_plant(G, dw.bound_S, dw.bound_M, None, dw.dist_level)
        poles = closed_loop_poles(G, K)
        if not np.max(poles.real) < 0:
            raise SynthesisError(f"controller {controller!r}: the loop on the linear plant is unstable "
                                 f"(max Re(pole) = {np.max(poles.real):.3g}); mu is not defined for it")
        omega = np.logspace(np.log10(DEFAULT_OMEGA[0]), np.log10(DEFAULT_OMEGA[1]), DEFAULT_OMEGA[2]) \
            if omega is None else np.asarray(omega, float)
        r = robust_performance_mu(P, K, omega)
        return LoopMu(controller, r.omega, r.upper, r.lower, float(r.peak_upper), float(r.peak_lower),
                      float(r.peak_upper_omega), P.blocks.tolist(), f"{dw.option} ({source})", r)


def _derived_study(study: Study, folder: Path, sha256: str) -> Study | None:
    """The variant or schedule point of ``study`` whose folder is ``folder`` and whose hash is ``sha256``."""
    from . import contract
    kind, name = folder.resolve().parent.name, folder.resolve().name
    found = None
    if kind == contract.VARIANTS_FOLDER:
        found = study.variants.get(name)
    elif kind == contract.SCHEDULE_FOLDER and study.spec.get("schedule") is not None:
        from .spec import point_studies
        found = next((s for p, s in point_studies(study) if p.name == name), None)
    return found if found is not None and found.sha256 == sha256 else None


def load_run(folder, spec=None, *, allow_external_vehicle: bool = False) -> Run:
    """The run folder ``folder`` (made by ``auvctl run`` or the stage commands) as a :class:`Run`.

    ``spec``: the study spec (path or built-in name) when the one recorded by
    ``linearize`` has moved. Raises ArtifactError when the folder has no (valid)
    ``linearize`` artifact.
    """
    return Run(folder, spec, allow_external_vehicle=allow_external_vehicle)
