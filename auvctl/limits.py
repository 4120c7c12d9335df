"""Resource limits, checked from the spec alone before anything is allocated.

A spec can ask for more than a machine has (``duration: 1e9`` would allocate about
745 GiB of time series). :func:`check_budget` estimates the memory and the CPU time of
the ``simulate`` stage and of a campaign and refuses a spec beyond the limits below,
naming the key that contributes most. The estimates are upper bounds in practice:

- one closed-loop run of ``N = ceil(duration / sample_time)`` controller samples
  allocates ``8 (N + 1) (46 + 2 n_fins + n_c)`` bytes (float64 inputs, outputs and
  references of :func:`auvctl.simulation.runner.simulate`), ``n_c`` the controller's
  states: the linear model's states for smc, ``design_mu.reduce_order`` for mu, else
  :data:`MU_ORDER_ESTIMATE`, the linear model's states and outputs for lqr;
- the ``simulate`` stage keeps every run's series until it writes the artifact, which
  copies them once: twice the sum over the runs; range-search probes are not kept
  (the largest one counts once);
- CPU time: ``N x substeps x RK4_SUBSTEP_S`` per run;
- a campaign keeps its per-sample metrics three times (chunk results, their
  concatenation, the filtered copy): ``3 x 8 x samples x (scenarios x controllers x
  7 + parameters + 1)`` bytes, plus one run at a time; CPU time ``samples x`` the runs
  of a sample.
"""

from __future__ import annotations

import math

from .errors import SpecError

__all__ = ["MAX_SIMULATION_MEMORY_BYTES", "MAX_SIMULATION_TIME_S", "MAX_CAMPAIGN_MEMORY_BYTES",
           "MAX_CAMPAIGN_CPU_TIME_S", "RK4_SUBSTEP_S", "MU_ORDER_ESTIMATE", "run_memory_bytes",
           "check_budget", "check_campaign_samples"]

#: estimated peak memory of the simulate stage's time series (2 GiB)
MAX_SIMULATION_MEMORY_BYTES = 2 * 2**30
#: estimated CPU time of the simulate stage (4 hours)
MAX_SIMULATION_TIME_S = 4 * 3600.0
#: estimated memory of a campaign's results (2 GiB)
MAX_CAMPAIGN_MEMORY_BYTES = 2 * 2**30
#: estimated CPU time of a campaign, summed over the workers (30 days)
MAX_CAMPAIGN_CPU_TIME_S = 30 * 86400.0
#: CPU time of one RK4 sub-step of the compiled closed loop [s]: 5.2 us (smc) and 5.9 us
#: (mu, 42 states) measured for the reference study's case A on the 2-core development machine
RK4_SUBSTEP_S = 6e-6
#: controller order assumed for mu when design_mu.reduce_order is not set (the reference
#: study's D-K controller has 42 states)
MU_ORDER_ESTIMATE = 100
_METRICS = 7  # auvctl.campaign.worker.METRIC_NAMES


def _gib(b):
    return f"{b / 2**30:.3g} GiB"


def _hours(t):
    return f"{t / 3600:.3g} h" if t < 86400 * 2 else f"{t / 86400:.3g} days"


def _steps(duration, dt):
    return math.ceil(duration / dt - 1e-9)


def run_memory_bytes(steps: int, n_fins: int, n_controller_states: int) -> int:
    """Bytes one closed-loop run of ``steps`` controller samples allocates (see the module)."""
    return 8 * (steps + 1) * (46 + 2 * n_fins + n_controller_states)


def _controllers(spec):
    n = len(spec["linearize"]["states"])
    mu = spec["design_mu"]["reduce_order"] or MU_ORDER_ESTIMATE
    out = {"smc": (spec["design_smc"]["sample_time"], n), "mu": (spec["design_mu"]["sample_time"], mu)}
    if spec.get("design_lqr") is not None:  # the LQI baseline: estimator states and one integrator per output
        out["lqr"] = (spec["design_lqr"]["sample_time"], n + len(spec["linearize"]["outputs"]))
    return out


def _runs(spec, vehicle, names, ctrl_names):
    """(key, memory, time) of each run of the listed scenarios and controllers."""
    sim = spec["simulate"]
    nf = len(vehicle["fins"])
    ctrl = _controllers(spec)
    out = []
    for i, sc in enumerate(sim["scenarios"]):
        if sc["name"] not in names:
            continue
        for c in ctrl_names:
            dt, nc = ctrl[c]
            n = _steps(sc["duration"], dt)
            out.append((f"simulate.scenarios[{i}].duration", f"{sc['duration']:g} s / design_{c}.sample_time "
                        f"{dt:g} s = {n} samples", run_memory_bytes(n, nf, nc), n * sim["substeps"] * RK4_SUBSTEP_S))
    return out


def _range_probes(spec, vehicle):
    sim, rs = spec["simulate"], spec["simulate"]["range_search"]
    if rs is None:
        return []
    nf = len(vehicle["fins"])
    ctrl = _controllers(spec)
    out = []
    for i, sc in enumerate(sim["scenarios"]):
        if sc["name"] != rs["scenario"]:
            continue
        end = max([r["start"] + rs["amplitude_max"] / r["rate"] for r in sc["references"].values()
                   if r["kind"] == "ramp" and r["start"] is not None and r["rate"]] or [0.0])
        duration = max(sc["duration"], end + rs["settle_time"])
        for c in sim["controllers"]:
            dt, nc = ctrl[c]
            n = _steps(duration, dt)
            probes = rs["iterations"] + 2
            out.append((f"simulate.range_search.settle_time", f"range search on scenario {sc['name']}: "
                        f"{probes} runs of {duration:g} s / design_{c}.sample_time {dt:g} s = {n} samples",
                        run_memory_bytes(n, nf, nc), probes * n * sim["substeps"] * RK4_SUBSTEP_S))
    return out


def check_budget(spec: dict, vehicle: dict, path, errors: list) -> None:
    """Append a SpecError to ``errors`` for each limit the spec's simulate stage or campaign exceeds."""
    if spec.get("simulate") is None:
        return
    sim = spec["simulate"]
    runs = _runs(spec, vehicle, [sc["name"] for sc in sim["scenarios"]], sim["controllers"])
    probes = _range_probes(spec, vehicle)
    memory = 2 * sum(r[2] for r in runs) + max([p[2] for p in probes] or [0])
    cpu = sum(r[3] for r in runs) + sum(p[3] for p in probes)
    if memory > MAX_SIMULATION_MEMORY_BYTES or cpu > MAX_SIMULATION_TIME_S:
        worst = max(runs + probes, key=lambda r: r[2] if memory > MAX_SIMULATION_MEMORY_BYTES else r[3])
        errors.append(SpecError(
            path, worst[0], f"a simulate stage of at most {_gib(MAX_SIMULATION_MEMORY_BYTES)} estimated memory "
            f"and {_hours(MAX_SIMULATION_TIME_S)} estimated CPU time (auvctl.limits)",
            f"{_gib(memory)} and {_hours(cpu)}", detail=f"largest part: {worst[1]}"))
    if spec.get("campaign") is not None:
        check_campaign_samples(spec, vehicle, path, spec["campaign"]["samples"], "campaign.samples", errors)


def check_campaign_samples(spec: dict, vehicle: dict, path, samples: int, key: str, errors: list) -> None:
    """Append a SpecError if a campaign of ``samples`` samples exceeds the campaign limits."""
    camp = spec["campaign"]
    names = [sc["name"] for sc in spec["simulate"]["scenarios"]] if spec.get("simulate") else []
    runs = _runs(spec, vehicle, camp["scenarios"], camp["controllers"]) if names else []
    per_sample = len(camp["scenarios"]) * len(camp["controllers"]) * _METRICS + len(camp["parameters"]) + 1
    memory = 3 * 8 * samples * per_sample + max([r[2] for r in runs] or [0])
    cpu = samples * sum(r[3] for r in runs)
    if memory > MAX_CAMPAIGN_MEMORY_BYTES or cpu > MAX_CAMPAIGN_CPU_TIME_S:
        errors.append(SpecError(
            path, key, f"a campaign of at most {_gib(MAX_CAMPAIGN_MEMORY_BYTES)} estimated memory and "
            f"{_hours(MAX_CAMPAIGN_CPU_TIME_S)} estimated CPU time (auvctl.limits)",
            f"{samples} samples: {_gib(memory)} and {_hours(cpu)}"))
