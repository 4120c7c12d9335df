"""The working range of a controller: the largest ramp amplitude it tracks.

For an amplitude A the scenario's ramps are set to A and the duration is
extended so the last ramp ends ``settle_time`` seconds before the end. The run
passes when it (1) does not diverge, (2) ends with a steady-state error (mean
|e| over the final window) below ``tolerance`` x A in every channel, and (3)
does not keep the fins saturated: the fraction of the last ``settle_time``
seconds with any fin at its angle limit (the occupancy test of
:func:`auvctl.simulation.metrics.at_angle_limit`, within 1 % of the limit) is
below ``saturation_limit``. Bisection
between ``amplitude_min`` and ``amplitude_max`` assumes that a controller
that fails at A fails at every larger amplitude (each probe is recorded, so a
non-monotone result is visible).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .metrics import at_angle_limit, tracking_metrics
from .runner import simulate

__all__ = ["RangeResult", "working_range", "evaluate_amplitude"]


@dataclass(frozen=True)
class RangeResult:
    """largest_passing: the largest amplitude that passed (None if even the minimum failed);
    smallest_failing: the smallest that failed (None if the maximum passed);
    probes: list of dicts (amplitude, passed, reason)."""

    controller: str
    largest_passing: float | None
    smallest_failing: float | None
    probes: list


def evaluate_amplitude(model, x_trim, u_trim, controller, scenario, amplitude, settings, cfg, packed=None):
    sc = scenario.with_amplitude(amplitude)
    last_end = 0.0
    for ref in sc.references.values():
        if ref["kind"] == "ramp":
            last_end = max(last_end, ref["start"] + abs(ref["amplitude"]) / abs(ref["rate"]))
    sc = replace(sc, duration=max(scenario.duration, last_end + cfg["settle_time"]))
    res = simulate(model, x_trim, u_trim, controller, sc, settings, packed=packed)
    if res.diverged:
        return False, "diverged", res
    m = tracking_metrics(res, sc, final_window=cfg["final_window"])
    worst = max(m[ch]["steady_state_error"] for ch in m)
    if worst > cfg["tolerance"] * amplitude:
        return False, f"final error {worst:.3g} rad > {cfg['tolerance']:g} x amplitude", res
    tail = res.t >= res.t[-1] - cfg["settle_time"]
    sat = float(np.mean(np.any(at_angle_limit(res.fins[tail], res.max_angle), axis=1)))
    if sat > cfg["saturation_limit"]:
        return False, f"fins saturated {sat:.0%} of the final {cfg['settle_time']:g} s", res
    return True, "tracks", res


def working_range(model, x_trim, u_trim, controller, scenario, settings, cfg, progress=None,
                  packed=None) -> RangeResult:
    say = progress or (lambda msg: None)
    lo, hi = cfg["amplitude_min"], cfg["amplitude_max"]
    probes = []

    def probe(a):
        ok, why, _ = evaluate_amplitude(model, x_trim, u_trim, controller, scenario, a, settings, cfg, packed)
        probes.append({"amplitude": float(a), "passed": bool(ok), "reason": why})
        say(f"range {controller.name}: amplitude {a:.4g} rad -> {'pass' if ok else 'fail'} ({why})")
        return ok

    if not probe(lo):
        return RangeResult(controller.name, None, lo, probes)
    if probe(hi):
        return RangeResult(controller.name, hi, None, probes)
    for _ in range(cfg["iterations"]):
        mid = 0.5 * (lo + hi)
        if probe(mid):
            lo = mid
        else:
            hi = mid
    return RangeResult(controller.name, lo, hi, probes)
