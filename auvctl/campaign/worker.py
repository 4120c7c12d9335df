"""One chunk of campaign samples: perturbed plant, every scenario and controller, metrics.

The worker receives a plain, picklable description of the campaign (:class:`CampaignJob`)
and returns plain arrays, so the same function runs in a local process pool and on a
Dask cluster. The nominal model is built once per process and cached. A local pool
worker started with :func:`worker_init` exits when the campaign process dies.
"""

from __future__ import annotations

import math
import os
import sys
import threading
import time
from dataclasses import dataclass, replace

import numpy as np

from ..artifacts import canonical_hash
from ..simulation.metrics import campaign_metrics
from ..simulation.runner import SimulationSettings, perturbed_model, simulate
from ..simulation.scenario import CHANNELS
from ..vehicle.compiled import pack
from ..vehicle.model import STATE_NAMES, build_model, with_mass_properties
from .sampling import draw, noise_seed

__all__ = ["CampaignJob", "run_chunk", "simulate_sample", "METRIC_NAMES", "worker_init", "parent_gone",
           "apply_sample", "perturb", "evaluate_run"]

#: metrics recorded per (scenario, controller, sample)
METRIC_NAMES = ("passed", "diverged", "iae_sum", "peak_error_max", "steady_state_error_max",
                "fin_saturated_fraction", "fin_rate_rms_deg_s")


@dataclass(frozen=True)
class CampaignJob:
    """Everything a worker needs (plain python / numpy data only)."""

    vehicle: dict
    x_trim: np.ndarray
    u_trim: np.ndarray
    controllers: tuple          # SmcController / LtiController (frozen dataclasses of arrays)
    scenarios: tuple            # Scenario
    settings: SimulationSettings
    parameters: tuple           # validated parameter dicts
    seed: int
    criteria: dict
    settling_band: float
    final_window: float


_MODEL_CACHE: dict = {}


def _nominal(vehicle):
    key = canonical_hash(vehicle)
    if key not in _MODEL_CACHE:
        _MODEL_CACHE.clear()
        _MODEL_CACHE[key] = build_model(vehicle)
    return _MODEL_CACHE[key]


def apply_sample(job: CampaignJob, values: dict):
    """(model, x0, current (earth)) for one sample: the vehicle perturbed by ``values``.

    ``values`` by parameter name, in the mode of ``job.parameters`` (relative: a factor
    on the nominal, absolute: an offset); see :func:`perturb`.
    """
    return perturb(job.vehicle, job.x_trim, {p["name"]: p["mode"] for p in job.parameters}, values)


def perturb(vehicle: dict, x_trim, modes: dict, values: dict):
    """(model, x0, current (earth)): the vehicle spec ``vehicle`` perturbed by ``values``.

    ``values`` by parameter name (the campaign's vocabulary), ``modes`` by the same names
    ("relative": a factor on the nominal, "absolute": an offset); x0 is ``x_trim`` plus
    the ``initial.*`` offsets. The campaign's samples and the robustness stage's worst-case
    parameter sets (:mod:`auvctl.analysis.parameter_sets`) are perturbed by this one function.
    """
    body = {k[5:]: v for k, v in values.items() if k.startswith("body.")}
    model = _nominal(vehicle)
    if body:
        def scaled(nominal, key):
            v = body[key]
            return nominal * v if modes[f"body.{key}"] == "relative" else nominal + v
        kw = {}
        if "weight" in body:
            kw["weight"] = scaled(model.weight, "weight")
        if "buoyancy" in body:
            kw["buoyancy"] = scaled(model.buoyancy, "buoyancy")
        if "zg" in body or "xg" in body:
            rg = model.r_g.copy()
            if "xg" in body:
                rg[0] = scaled(rg[0], "xg")
            if "zg" in body:
                rg[2] = scaled(rg[2], "zg")
            kw["r_g"] = rg
        if any(k in body for k in ("Ixx", "Iyy", "Izz")):
            I_o = model.inertia.copy()
            for i, key in enumerate(("Ixx", "Iyy", "Izz")):
                if key in body:
                    I_o[i, i] = scaled(I_o[i, i], key)
            kw["inertia"] = I_o
        model = with_mass_properties(model, **kw)
    # fins
    fins = model.fins
    changed = False
    arrays = {k: getattr(fins, k).copy() for k in ("area", "lift_slope", "drag_factor")}
    names = list(fins.names)
    for name, v in values.items():
        parts = name.split(".")
        if parts[0] == "fins":
            idx = slice(None)
            attr = parts[1]
        elif parts[0] == "fin":
            idx = names.index(parts[1])
            attr = parts[2]
        else:
            continue
        arrays[attr][idx] = arrays[attr][idx] * v if modes[name] == "relative" else arrays[attr][idx] + v
        changed = True
    if changed:
        model = replace(model, fins=replace(fins, **arrays))
    hull = {}
    for name, v in values.items():
        if name.startswith("hull."):
            hull[name[5:]] = {"scale": v} if modes[name] == "relative" else {"offset": v}
    model = perturbed_model(model, hull)
    x0 = np.array(x_trim, float)
    for name, v in values.items():
        if name.startswith("initial."):
            x0[STATE_NAMES.index(name[8:])] += v
    speed = values.get("current.speed", 0.0)
    direction = math.radians(values.get("current.direction_deg", 0.0))
    current = (speed * math.cos(direction), speed * math.sin(direction), 0.0)
    return model, x0, current


def evaluate_run(res, sc, criteria, settling_band, final_window):
    """The campaign's metrics of one run, in the order of METRIC_NAMES; ``passed`` is the
    campaign's criterion: not diverged, and the largest steady-state and peak tracking
    errors over the channels within ``criteria`` (``campaign.pass_criteria``). ``sc`` and
    ``settling_band`` are not used by the metrics kept (kept in the signature for the callers)."""
    m = campaign_metrics(res, final_window)  # run_metrics' values, without what is not kept here
    iae = sum(m["iae"][c] for c in CHANNELS)
    peak = max(m["peak_error"][c] for c in CHANNELS)
    ss = max(m["steady_state_error"][c] for c in CHANNELS)
    diverged = res.diverged
    passed = (not diverged and ss <= criteria["steady_state_error_max"]
              and peak <= criteria["peak_error_max"])
    return (float(passed), float(diverged), iae, peak, ss, m["angle_limit_fraction"], m["rate_rms_deg_s"])


_apply, _evaluate = apply_sample, evaluate_run   # earlier private names (tests import _apply)

_PARENT = {"pid": None}


def parent_gone() -> bool:
    """True in a pool worker whose parent (the campaign process) has died."""
    return _PARENT["pid"] is not None and os.getppid() != _PARENT["pid"]


def worker_init(parent_pid: int | None = None):
    """Pool initializer: this worker exits when the process that started it dies.

    ``parent_pid``: the campaign process; a forked worker whose parent is already
    another process (the campaign died while it started) exits at once.
    """
    import multiprocessing
    forked = multiprocessing.get_start_method(allow_none=True) in (None, "fork")
    _PARENT["pid"] = parent_pid if (forked and parent_pid is not None) else os.getppid()
    if sys.platform.startswith("linux"):
        try:
            import ctypes
            import signal
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover - no prctl: the watchdog remains
            pass
    if parent_gone():  # the parent died before prctl took effect
        os._exit(1)

    def watch():
        while True:
            time.sleep(0.5)
            if parent_gone():
                os._exit(1)
    threading.Thread(target=watch, name="auvctl-parent-watchdog", daemon=True).start()


def run_chunk(job: CampaignJob, indices) -> dict:
    """Simulate samples ``indices``; return arrays (n_samples, n_scenarios, n_controllers, n_metrics)."""
    indices = list(indices)
    ns, nc = len(job.scenarios), len(job.controllers)
    out = np.zeros((len(indices), ns, nc, len(METRIC_NAMES)))
    values = np.zeros((len(indices), len(job.parameters)))
    for k, idx in enumerate(indices):
        if parent_gone():  # the campaign was killed: do not finish its work
            os._exit(1)
        sample = draw(list(job.parameters), job.seed, idx)
        values[k] = [sample[p["name"]] for p in job.parameters]
        model, x0, current = apply_sample(job, sample)
        packed = pack(model)  # shared by the scenarios (the runner applies their perturbations)
        nseed = noise_seed(job.seed, idx)
        for i, base in enumerate(job.scenarios):
            sc = replace(base, seed=nseed, current=current if any(current) else base.current,
                         current_frame="earth" if any(current) else base.current_frame)
            for j, ctrl in enumerate(job.controllers):
                res = simulate(model, x0, job.u_trim, ctrl, sc, job.settings, packed=packed)
                out[k, i, j] = evaluate_run(res, sc, job.criteria, job.settling_band, job.final_window)
    return {"indices": np.array(indices), "metrics": out, "values": values}


def simulate_sample(job: CampaignJob, index: int, scenario: int, controller: int):
    """The full time series of one sample (to show a worst case): a SimulationResult."""
    sample = draw(list(job.parameters), job.seed, index)
    model, x0, current = apply_sample(job, sample)
    base = job.scenarios[scenario]
    sc = replace(base, seed=noise_seed(job.seed, index), current=current if any(current) else base.current,
                 current_frame="earth" if any(current) else base.current_frame)
    return simulate(model, x0, job.u_trim, job.controllers[controller], sc, job.settings)
