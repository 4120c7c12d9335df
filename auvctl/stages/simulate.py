"""Stage ``simulate``: every scenario with every controller on the nonlinear vehicle (method.md 5).

Reads ``linearize`` (trim, linear model) and the design artifacts of the
controllers listed in ``simulate.controllers``; writes ``simulate.yaml``
(metrics per scenario, controller and channel; the range search) and
``simulate.npz`` (time series, keys ``<scenario>.<controller>.<signal>``:
:class:`auvctl.result_records.SimulateRecord`).

Every case also runs as its linear prediction: the same controller, noise and
output uncertainty on the linear attitude model of ``linearize`` with no fin
limits (same servo time constant). Its metrics are stored under
``cases.<case>.<controller>.linear`` (same keys as the nonlinear run), the
comparison under ``cases.<case>.<controller>.nonlinearity``
(:func:`auvctl.simulation.metrics.nonlinearity`), its time series as
``<case>.<controller>.linear.t|x|fins``.
"""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from .. import contract
from ..records import read_record
from ..result_records import SimulateRecord, SimulationRunRecord
from ..artifacts import make_provenance, read_artifact, write_artifact
from ..errors import ArtifactError, SpecError
from ..simulation.controllers import LtiController, SmcController
from ..simulation.metrics import LIMIT_TOLERANCE, nonlinearity, run_metrics_record
from ..simulation.range_search import working_range
from ..simulation.runner import SimulationSettings, attitude_model, linear_prediction, simulate
from ..simulation.runner import COMPILING_MESSAGE, simulator_needs_compiling
from ..simulation.scenario import Scenario
from ..spec import Study
from ..vehicle.compiled import pack
from ..vehicle.model import build_model
from . import linearize as linearize_stage

__all__ = ["KIND", "MANIFEST", "run", "load_controllers", "scenarios_from_spec", "settings_from_spec"]

KIND = contract.SIMULATE.kind
MANIFEST = contract.SIMULATE.manifest
# the design stages' artifact names (auvctl.contract), so that simulate and campaign import no design
# module (they import python-control, scipy.signal and matplotlib)
MU_MANIFEST, MU_KIND = contract.DESIGN_MU.requires
SMC_MANIFEST, SMC_KIND = contract.DESIGN_SMC.requires
LQR_MANIFEST, LQR_KIND = contract.DESIGN_LQR.requires
LQR_SECTION = "design_lqr"


def scenarios_from_spec(sim: dict) -> list[Scenario]:
    out = []
    for sc in sim["scenarios"]:
        refs = {ch: {k: v for k, v in r.items() if v is not None} for ch, r in sc["references"].items()}
        out.append(Scenario(
            name=sc["name"], duration=sc["duration"], references=refs, noise_power=sc["noise_power"],
            seed=sc["seed"], output_uncertainty=tuple(tuple(r) for r in sc["output_uncertainty"]),
            current=tuple(sc["current"]), current_frame=sc["current_frame"],
            perturbations=sc["perturbations"]))
    return out


def settings_from_spec(sim: dict) -> SimulationSettings:
    return SimulationSettings(substeps=sim["substeps"], actuator_time_constant=sim["actuator_time_constant"],
                              speed_bound=sim["speed_bound"], reference_rates=sim["reference_rates"])


def load_controllers(out_dir: Path, names) -> tuple[list, list[Path]]:
    """The requested controllers and their (verified) artifact paths."""
    controllers, parents = [], []
    for name in names:
        if name == "smc":
            path = Path(out_dir) / SMC_MANIFEST
            controllers.append(SmcController.from_record(read_record(read_artifact(path, kind=SMC_KIND)), name="smc"))
        elif name == "lqr":  # the LQI baseline: already sampled (discrete Kalman filter + integrators)
            path = Path(out_dir) / LQR_MANIFEST
            if not path.exists():
                raise ArtifactError(f"simulate.controllers lists lqr but {path} does not exist: run "
                                    f"'auvctl design lqr' first, or remove lqr from simulate.controllers")
            controllers.append(LtiController.from_lqr_record(read_record(read_artifact(path, kind=LQR_KIND))))
        else:
            path = Path(out_dir) / MU_MANIFEST
            if not path.exists():
                raise ArtifactError(f"simulate.controllers lists mu but {path} does not exist: run "
                                    f"'auvctl design mu' first, or remove mu from simulate.controllers")
            controllers.append(LtiController.from_record(read_record(read_artifact(path, kind=MU_KIND)), name="mu"))
        parents.append(path)
    return controllers, parents


def run(study: Study, out_dir: Path, command: str = "auvctl simulate", progress=None,
        controllers=None) -> Path:
    say = progress or (lambda msg: None)
    sim = study.spec["simulate"]
    if sim is None:
        raise SpecError(study.path, "simulate", "a simulate section with scenarios", "nothing")
    lin_path = Path(out_dir) / linearize_stage.MANIFEST
    lin = read_artifact(lin_path, kind=linearize_stage.KIND)
    names = controllers or sim["controllers"]
    if "lqr" in names and study.spec.get(LQR_SECTION) is None:  # never a baseline of another spec
        raise SpecError(study.path, LQR_SECTION, "a design_lqr section (simulate -c lqr runs the LQI "
                        "baseline it designs)", "nothing")
    ctrls, parents = load_controllers(out_dir, names)
    model = build_model(study.vehicle)
    lr = read_record(lin)
    x_trim, u_trim = lr.x_trim, lr.u_trim
    settings = settings_from_spec(sim)
    scenarios = scenarios_from_spec(sim)
    try:
        linear = attitude_model(lr.A_full, lr.B_full, lr.full_states, lr.full_inputs,
                                model.input_names[:model.n_fins])
    except KeyError as exc:
        raise ArtifactError(f"{lin_path}: cannot build the linear attitude model for the linear "
                            f"prediction: {exc.args[0]}") from exc
    lin_settings = linear_prediction(settings)
    fins = model.fins
    summary = {"settings": {"substeps": settings.substeps,
                            "actuator_time_constant_s": settings.actuator_time_constant,
                            "speed_bound_m_s": settings.speed_bound,
                            "sample_times_s": {c.name: c.dt for c in ctrls},
                            "fin_limit_tolerance": LIMIT_TOLERANCE,
                            "fins": [{"name": str(nm), "max_angle_deg": float(np.degrees(a)),
                                      "max_rate_deg_s": float(np.degrees(r))}
                                     for nm, a, r in zip(fins.names, fins.max_angle, fins.max_rate)],
                            "linear_prediction": {"plant": "linear attitude model of linearize",
                                                  "fin_limits": False,
                                                  "actuator_time_constant_s": lin_settings.actuator_time_constant}},
               "cases": {}, "range_search": None}
    runs = {}
    packed = pack(model)
    if simulator_needs_compiling():
        say(COMPILING_MESSAGE)
    for sc in scenarios:
        summary["cases"][sc.name] = {}
        for c in ctrls:
            t0 = time.perf_counter()
            res = simulate(model, x_trim, u_trim, c, sc, settings, packed=packed)
            wall = time.perf_counter() - t0
            m = replace(run_metrics_record(res, sc, sim["settling_band"], sim["final_window"]), wall_time_s=wall)
            t0 = time.perf_counter()
            lres = simulate(model, x_trim, u_trim, c, sc, lin_settings, linear=linear, packed=packed)
            lm = replace(run_metrics_record(lres, sc, sim["settling_band"], sim["final_window"]),
                         wall_time_s=time.perf_counter() - t0)
            m = replace(m, linear=lm, nonlinearity=nonlinearity(m.to_dict(), lm.to_dict()))
            summary["cases"][sc.name][c.name] = m.to_dict()
            say(f"case {sc.name}, {c.name}: {res.status} ({res.t[-1]:.1f} s simulated in {wall:.2f} s;"
                f" linear prediction {lres.status})")
            runs.setdefault(sc.name, {})[c.name] = SimulationRunRecord.of(res, lres)
    rs = sim["range_search"]
    if rs is not None:
        base = next(sc for sc in scenarios if sc.name == rs["scenario"])
        summary["range_search"] = {"scenario": rs["scenario"], "criteria": rs, "results": {}}
        for c in ctrls:
            rr = working_range(model, x_trim, u_trim, c, base, settings, rs, say, packed)
            summary["range_search"]["results"][c.name] = {
                "largest_passing_amplitude_rad": rr.largest_passing,
                "smallest_failing_amplitude_rad": rr.smallest_failing, "probes": rr.probes}
    prov = make_provenance(KIND, command, study, {"simulate": sim}, parents=[lin_path, *parents])
    path = write_artifact(Path(out_dir) / MANIFEST, prov, summary, SimulateRecord(cases=runs).to_npz())
    say(f"wrote {path}")
    return path
