"""Typed records of the artifacts' NPZ data (linearize, design smc, design mu, design lqr; the
result artifacts analyze, simulate and campaign in :mod:`auvctl.result_records`, registered here).

Each record is a frozen dataclass (base :class:`auvctl.record_base.NpzRecord`), one field per NPZ
array, with its unit and meaning in the field's metadata; ``to_npz()`` gives the arrays a stage passes to
:func:`auvctl.artifacts.write_artifact` and ``from_npz(arrays)`` reads them back (from
:attr:`auvctl.artifacts.Artifact.arrays`), naming the file and the key of a missing array.
The NPZ key of a field is its name (or its ``key=``); the key strings are written here and nowhere else, so
the writers (the linearize and design stages) and the readers (simulation, analyze, the API, export, the
report) agree by construction. Artifact file names and kinds: :mod:`auvctl.contract`.

This module imports numpy and auvctl's errors only (the report, the simulation and the
campaign import it without python-control).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from . import contract
from .errors import ArtifactError
from .record_base import _FLOAT, _INT, _NAMES, _TEXT, NpzRecord, _f
from .mission_records import MissionRecord
from .result_records import AnalyzeRecord, CampaignRecord, RobustnessRecord, SimulateRecord, SweepRecord

__all__ = ["NpzRecord", "LinearizeRecord", "SmcLawRecord", "SmcLinearRecord", "SmcDesignRecord", "MuControllerRecord", "MuDesignRecord", "DFitRecord", "LqrDesignRecord", "AnalyzeRecord",
           "SimulateRecord", "CampaignRecord", "RobustnessRecord", "RECORDS", "read_record"]

# --- linearize ------------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False, kw_only=True)
class LinearizeRecord(NpzRecord):
    """The arrays of a ``linearize`` artifact (:mod:`auvctl.stages.linearize`): the trim, the full
    12-state Jacobians, the reduced attitude model and its modal and frequency data.

    Units: angles in rad, rates in rad/s, speeds in m/s, fin angles in rad, time in s (the
    vehicle model's state and input units, :mod:`auvctl.vehicle.model`). All models are in
    deviations from the trim.
    """

    ARTIFACT: ClassVar = contract.LINEARIZE

    # the reduced (attitude) model x' = A x + B u, y = C x + D u
    A: np.ndarray = _f("1/s", "attitude model state matrix")
    B: np.ndarray = _f("state units per rad of fin", "attitude model input matrix (fin inputs)")
    C: np.ndarray = _f("output units per state unit", "attitude model output matrix")
    D: np.ndarray = _f("output units per rad of fin", "attitude model feed-through")
    states: tuple = _f("-", "attitude model state names", _NAMES)
    inputs: tuple = _f("-", "attitude model input names (fins)", _NAMES)
    outputs: tuple = _f("-", "attitude model output names", _NAMES)
    # the full 12-state Jacobians at the trim (complex step)
    A_full: np.ndarray = _f("1/s", "full Jacobian d f / d x (12 x 12)")
    B_full: np.ndarray = _f("state units per input unit", "full Jacobian d f / d u (fins, tau, current and its derivative)")
    full_states: tuple = _f("-", "state names of the full model", _NAMES)
    full_inputs: tuple = _f("-", "input names of the full model", _NAMES)
    # the trim
    x_trim: np.ndarray = _f("state units (m, rad, m/s, rad/s)", "trimmed full state")
    u_trim: np.ndarray = _f("input units (rad, N, N m, m/s, m/s^2)", "trimmed full input")
    # modal data of the attitude model
    poles: np.ndarray = _f("rad/s (complex)", "eigenvalues of A (open-loop poles)")
    mode_shapes: np.ndarray = _f("1", "|eigenvector| normalised to max 1 per column, column k for pole k (mixed units)")
    detailed_modes: np.ndarray = _f("1", "indices of the described poles (zero, unstable and slowest stable modes)")
    # frequency data of the attitude model
    omega: np.ndarray = _f("rad/s", "frequency grid")
    sigma: np.ndarray = _f("output units per rad of fin", "singular values of G(j omega), descending, one row per frequency")
    channel_gain: np.ndarray = _f("output units per rad of fin", "2-norm of each output row |G_i(j omega)|, one row per frequency")

    def plant_signals(self) -> dict:
        """Names of the attitude model's signals as python-control keyword arguments (inputs, outputs, states)."""
        return {"inputs": list(self.inputs), "outputs": list(self.outputs), "states": list(self.states)}


# --- design smc -----------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False, kw_only=True)
class SmcLawRecord(NpzRecord):
    """The part of a ``design smc`` artifact the simulator runs: the law in fin coordinates and the
    discrete Kalman estimator (:class:`auvctl.simulation.controllers.SmcController`)."""

    law_G: np.ndarray = _f("rad of fin per unit of s", "unit-vector gain matrix in fin coordinates")
    law_rho: float = _f("virtual input units", "unit-vector gain", _FLOAT)
    law_delta: float = _f("1", "boundary-layer smoothing", _FLOAT)
    law_F: np.ndarray = _f("rad of fin per state unit", "feed-forward of x_ref on the plant states (zero: none)")
    law_n_integrators: int = _f("1", "integrator states of the law", _INT)
    estd_Ad: np.ndarray = _f("1", "discrete estimator state matrix")
    estd_Bd: np.ndarray = _f("state units per rad of fin", "discrete estimator input matrix")
    estd_C: np.ndarray = _f("output units per state unit", "measurement matrix")
    estd_M: np.ndarray = _f("state units per output unit", "discrete Kalman (filter/innovation) gain")
    estd_dt: float = _f("s", "sample time of the discrete estimator", _FLOAT)


@dataclass(frozen=True, eq=False, kw_only=True)
class SmcLinearRecord(NpzRecord):
    """The part of a ``design smc`` artifact its small-signal LTI equivalent is made of (inside the
    boundary layer, continuous estimator: :func:`auvctl.analysis.controller_analysis.smc_equivalent_controller`)."""

    A: np.ndarray = _f("1/s", "attitude model state matrix")
    B: np.ndarray = _f("state units per rad of fin", "attitude model input matrix")
    C: np.ndarray = _f("output units per state unit", "attitude model output matrix")
    T_alloc: np.ndarray = _f("1", "fin allocation: fin angles = T_alloc @ virtual inputs")
    L: np.ndarray = _f("virtual input per state unit", "linear part of the law u_L = -L x")
    N: np.ndarray = _f("1", "unit-vector direction: u_N = -rho N s / (||N s|| + delta)")
    rho: float = _f("virtual input units", "unit-vector gain (the design's)", _FLOAT)
    delta: float = _f("1", "boundary-layer smoothing of the unit vector (the design's)", _FLOAT)
    n_integrators: int = _f("1", "integrator states of the attitude error in the surface", _INT)
    est_L: np.ndarray = _f("state units per output unit", "continuous Kalman gain")


@dataclass(frozen=True, eq=False, kw_only=True)
class SmcDesignRecord(SmcLawRecord, SmcLinearRecord):
    """The arrays of a ``design smc`` artifact (:mod:`auvctl.stages.design_smc`).

    Units: states and outputs in the linear model's units (rad, rad/s, m/s), fin angles in
    rad, time in s; gains map those units (e.g. ``law_G``: rad of fin per unit of s).
    """

    ARTIFACT: ClassVar = contract.DESIGN_SMC

    # the SMC design (auvctl.design.smc.SmcDesign), in the regular form of its method
    B_v: np.ndarray = _f("model units per virtual input", "input matrix of the virtual inputs, B T_alloc")
    Tr: np.ndarray = _f("1", "orthogonal regular-form transformation of the (augmented) states")
    B2: np.ndarray = _f("model units", "nonzero block of the input matrix in regular form")
    S: np.ndarray = _f("1", "sliding surface s = S x (augmented states)")
    S_regular: np.ndarray = _f("1", "sliding surface in regular-form coordinates")
    K_surface: np.ndarray = _f("1", "surface gain of the reduced-order (quadratic minimisation) problem")
    M: np.ndarray = _f("virtual input per reference unit", "reference feed-forward of the law")
    P2: np.ndarray = _f("1", "Lyapunov matrix of the surface dynamics (range-space design)")
    Phi: np.ndarray = _f("1/s", "stable design matrix of the range-space dynamics")
    sliding_poles: np.ndarray = _f("rad/s (complex)", "poles of the reduced-order sliding motion")
    closed_loop_poles: np.ndarray = _f("rad/s (complex)", "poles of the linear part in closed loop")
    F_ff: np.ndarray = _f("virtual input per state unit", "feed-forward of the reference states")
    singular_values_B: np.ndarray = _f("model units", "singular values of B (rank check)")
    # the law in fin coordinates, as the simulator runs it (auvctl.simulation.controllers.SmcController)
    K_fins: np.ndarray = _f("rad of fin per state unit", "linear part of the law on the plant states, fins")
    K_integral: np.ndarray = _f("rad of fin per (rad s)", "linear part of the law on the integrator states")
    # the continuous Kalman estimator (auvctl.design.estimator)
    est_P: np.ndarray = _f("state units squared", "estimation error covariance (continuous)")
    est_poles: np.ndarray = _f("rad/s (complex)", "poles of the continuous estimator A - L C")
    # the discrete (sampled) estimator the simulator runs
    estd_L: np.ndarray = _f("state units per output unit", "discrete Kalman (predictor) gain")
    estd_poles: np.ndarray = _f("1 (complex, z-plane)", "eigenvalues of the discrete estimator")
    # the plant the design was made for (the attitude model of the linearize artifact)
    states: tuple = _f("-", "attitude model state names", _NAMES)
    Q: np.ndarray | None = _f("1", "state weight of the quadratic-minimisation surface (None: not that method)",
                              optional=True)


# --- design mu ------------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False, kw_only=True)
class DFitRecord(NpzRecord):
    """One D-K iteration's rational D-scale fit (NPZ keys ``dfit<k>_<field>``)."""

    omega: np.ndarray = _f("rad/s", "frequencies of the D samples")
    samples: np.ndarray = _f("1", "D-scale magnitudes from the mu upper bound (per block)")
    fitted: np.ndarray = _f("1", "magnitudes of the fitted rational D scales")
    orders: np.ndarray = _f("1", "order of each block's fit")
    errors: np.ndarray = _f("1", "fit error of each block")


@dataclass(frozen=True, eq=False, kw_only=True)
class MuControllerRecord(NpzRecord):
    """The controller of a ``design mu`` artifact as the simulator loads it
    (:meth:`auvctl.simulation.controllers.LtiController.from_record`)."""

    K_A: np.ndarray = _f("1/s", "returned (reduced) continuous controller, state matrix")
    K_B: np.ndarray = _f("controller state per error unit / s", "controller input matrix")
    K_C: np.ndarray = _f("rad of fin per controller state", "controller output matrix")
    K_D: np.ndarray = _f("rad of fin per error unit", "controller feed-through")
    sample_time: float = _f("s", "sample time the simulator discretises the controller at", _FLOAT)
    # anti-windup (auvctl.design.anti_windup.AntiWindup); absent in artifacts written without one
    aw_scheme: str | None = _f("-", "anti-windup scheme ('none', 'model_recovery')", _TEXT, optional=True)
    aw_limits: str | None = _f("-", "fin limits of the anti-windup ('angle', 'angle_and_rate')", _TEXT, optional=True)
    aw_Ak: np.ndarray | None = _f("1", "discrete controller with anti-windup, state matrix", optional=True)
    aw_Bk: np.ndarray | None = _f("controller state per error unit", "its input matrix", optional=True)
    aw_Ck: np.ndarray | None = _f("rad of fin per controller state", "its output matrix", optional=True)
    aw_Dk: np.ndarray | None = _f("rad of fin per error unit", "its feed-through", optional=True)
    aw_L: np.ndarray | None = _f("controller state per rad of fin", "anti-windup gain on (u_sat - u)", optional=True)
    aw_K: np.ndarray | None = _f("-", "the anti-windup compensator's own gain (model recovery)", optional=True)

    @property
    def has_anti_windup(self) -> bool:
        return self.aw_scheme is not None and self.aw_scheme != "none"


@dataclass(frozen=True, eq=False, kw_only=True)
class MuDesignRecord(MuControllerRecord):
    """The arrays of a ``design mu`` artifact (:mod:`auvctl.stages.design_mu`).

    Frequencies in rad/s; mu values labelled upper/lower bound; the controller maps the
    attitude errors (rad, rad/s) to fin angles (rad).
    """

    ARTIFACT: ClassVar = contract.DESIGN_MU

    K_full_A: np.ndarray = _f("1/s", "full-order D-K controller, state matrix")
    K_full_B: np.ndarray = _f("controller state per error unit / s", "full-order controller input matrix")
    K_full_C: np.ndarray = _f("rad of fin per controller state", "full-order controller output matrix")
    K_full_D: np.ndarray = _f("rad of fin per error unit", "full-order controller feed-through")
    K_inputs: tuple = _f("-", "controller input names (attitude errors)", _NAMES)
    K_outputs: tuple = _f("-", "controller output names (fin angles)", _NAMES)
    mu_omega: np.ndarray = _f("rad/s", "verification grid of the returned controller's mu")
    mu_upper: np.ndarray = _f("1", "mu upper bound of the returned controller's loop")
    mu_lower: np.ndarray = _f("1", "mu lower bound of the returned controller's loop")
    mu_synthesis_omega: np.ndarray = _f("rad/s", "D-K design grid")
    mu_synthesis_upper: np.ndarray = _f("1", "mu upper bound of the last D-K iteration")
    mu_synthesis_lower: np.ndarray = _f("1", "mu lower bound of the last D-K iteration")
    iteration_mu_upper_peak: np.ndarray = _f("1", "peak mu upper bound of each D-K iteration")
    iteration_gamma: np.ndarray = _f("1", "H-infinity gamma of each D-K iteration's K step")
    bound_omega: np.ndarray = _f("rad/s", "grid of the bounds")
    bound_S: np.ndarray = _f("rad/rad", "sensitivity bound magnitude")
    bound_M: np.ndarray = _f("rad/rad", "K S_o bound magnitude")
    d_fits: tuple = ()

    def to_npz(self) -> dict:
        out = super().to_npz()
        for k, d in enumerate(self.d_fits):
            out.update({f"dfit{k}_{name}": v for name, v in d.to_npz().items()})
        return out

    @classmethod
    def _extra_from_npz(cls, arrays, keys, path=None) -> dict:
        fits, k = [], 0
        while f"dfit{k}_omega" in keys:
            fits.append(DFitRecord.from_npz({f.name: arrays[f"dfit{k}_{f.name}"] for f in DFitRecord._npz_fields()}))
            k += 1
        return {"d_fits": tuple(fits)}


# --- design lqr -----------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False, kw_only=True)
class LqrDesignRecord(NpzRecord):
    """The arrays of a ``design lqr`` artifact (:mod:`auvctl.stages.design_lqr`): LQI state feedback
    and the Kalman estimator, continuous (``Kc_*``, analysis) and sampled (``Kd_*``, simulation)."""

    ARTIFACT: ClassVar = contract.DESIGN_LQR

    K: np.ndarray = _f("rad of fin per state unit", "LQI gain on [integrators, states]")
    Kx: np.ndarray = _f("rad of fin per state unit", "state part of K")
    Ki: np.ndarray = _f("rad of fin per (rad s)", "integrator part of K")
    S: np.ndarray = _f("1", "Riccati solution of the LQI problem")
    Q: np.ndarray = _f("1", "Bryson state weight")
    R: np.ndarray = _f("1/rad^2", "Bryson input weight")
    poles: np.ndarray = _f("rad/s (complex)", "closed-loop poles of the state feedback")
    est_L: np.ndarray = _f("state units per output unit", "continuous Kalman gain")
    est_P: np.ndarray = _f("state units squared", "estimation error covariance")
    est_poles: np.ndarray = _f("rad/s (complex)", "continuous estimator poles")
    estd_Ad: np.ndarray = _f("1", "discrete estimator state matrix")
    estd_Bd: np.ndarray = _f("state units per rad of fin", "discrete estimator input matrix")
    estd_C: np.ndarray = _f("output units per state unit", "measurement matrix")
    estd_L: np.ndarray = _f("state units per output unit", "discrete Kalman (predictor) gain")
    estd_M: np.ndarray = _f("state units per output unit", "discrete Kalman (filter) gain")
    estd_poles: np.ndarray = _f("1 (complex, z-plane)", "discrete estimator eigenvalues")
    Kc_A: np.ndarray = _f("1/s", "continuous controller (estimator + integrators), state matrix")
    Kc_B: np.ndarray = _f("controller state per error unit / s", "its input matrix")
    Kc_C: np.ndarray = _f("rad of fin per controller state", "its output matrix")
    Kc_D: np.ndarray = _f("rad of fin per error unit", "its feed-through")
    Kd_A: np.ndarray = _f("1", "sampled controller, state matrix")
    Kd_B: np.ndarray = _f("controller state per error unit", "its input matrix")
    Kd_C: np.ndarray = _f("rad of fin per controller state", "its output matrix")
    Kd_D: np.ndarray = _f("rad of fin per error unit", "its feed-through")
    Kd_Kaw: np.ndarray = _f("controller state per rad of fin", "anti-windup (conditioning) gain on (u_sat - u)")
    sample_time: float = _f("s", "sample time", _FLOAT)
    A: np.ndarray = _f("1/s", "attitude model state matrix")
    B: np.ndarray = _f("state units per rad of fin", "attitude model input matrix")
    C: np.ndarray = _f("output units per state unit", "attitude model output matrix")
    states: tuple = _f("-", "attitude model state names", _NAMES)


#: the record of each artifact with a typed record, by contract name
RECORDS = {contract.LINEARIZE: LinearizeRecord, contract.DESIGN_SMC: SmcDesignRecord, contract.DESIGN_MU: MuDesignRecord,
           contract.DESIGN_LQR: LqrDesignRecord, contract.ANALYZE: AnalyzeRecord, contract.SIMULATE: SimulateRecord,
           contract.CAMPAIGN: CampaignRecord, contract.ROBUSTNESS: RobustnessRecord, contract.MISSION: MissionRecord,
           contract.SWEEP: SweepRecord}


def read_record(artifact):
    """The typed record of a verified :class:`auvctl.artifacts.Artifact` of a kind in :data:`RECORDS`."""
    for name, cls in RECORDS.items():
        if name.kind == artifact.kind:
            return cls.from_npz(artifact.arrays, artifact.path.with_suffix(".npz"))
    raise ArtifactError(f"{artifact.path}: a '{artifact.kind}' artifact has no typed record "
                        f"(records: {', '.join(n.kind for n in RECORDS)})")
