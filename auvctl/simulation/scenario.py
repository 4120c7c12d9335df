"""Scenarios: attitude references, measurement noise, output uncertainty, currents.

References per channel (phi, theta, psi; rad, relative to the trim attitude):

- ramp: 0 until ``start``, then ``rate`` rad/s until ``amplitude`` is reached, then held
  (the study's manoeuvre: yaw at 5 s, pitch at 10 s, roll at 15 s, 0.1 rad/s);
- step: ``value`` from ``time`` on;
- table: piecewise-linear through (``times``, ``values``), held after the last point.

Noise: white noise of power spectral density ``noise_power`` (rad^2 s) per
measured output, as a band-limited white noise block: independent samples of
variance ``power / dt`` held over each controller sample. Seeded, so a run is
reproducible.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["CHANNELS", "Scenario", "reference", "noise_samples", "study_manoeuvre", "ANTI_DIAGONAL_05",
           "final_reference", "measurement_floor"]

CHANNELS = ("phi", "theta", "psi")

#: The study's static output multiplicative uncertainty (method.md 5, case C).
ANTI_DIAGONAL_05 = ((0.0, 0.0, 0.5), (0.0, 0.5, 0.0), (0.5, 0.0, 0.0))


@dataclass(frozen=True)
class Scenario:
    """One simulated case.

    Attributes
    ----------
    name : str
    duration : float  [s]
    references : dict channel -> dict(kind=ramp|step|table, ...)
    noise_power : float  [rad^2 s] power spectral density per measured output
    seed : int
    output_uncertainty : 3x3 tuple  Delta_o in y_m = (I + Delta_o) y
    current : (3,) [m/s]  constant current
    current_frame : 'body' or 'earth'
    perturbations : dict hull coefficient -> {'scale': s, 'offset': o}
    """

    name: str
    duration: float
    references: dict
    noise_power: float = 0.0
    seed: int = 0
    output_uncertainty: tuple = ((0.0,) * 3,) * 3
    current: tuple = (0.0, 0.0, 0.0)
    current_frame: str = "body"
    perturbations: dict = field(default_factory=dict)

    def with_amplitude(self, amplitude: float) -> "Scenario":
        """The same scenario with every ramp's amplitude (sign kept) set to ``amplitude``."""
        refs = {}
        for ch, r in self.references.items():
            r = dict(r)
            if r["kind"] == "ramp":
                r["amplitude"] = float(np.sign(r["amplitude"]) or 1.0) * amplitude
            refs[ch] = r
        return Scenario(self.name, self.duration, refs, self.noise_power, self.seed,
                        self.output_uncertainty, self.current, self.current_frame, self.perturbations)


def study_manoeuvre(amplitude=0.1, rate=0.1):
    """The study's ramps: yaw at 5 s, pitch at 10 s, roll at 15 s."""
    return {
        "psi": {"kind": "ramp", "start": 5.0, "rate": rate, "amplitude": amplitude},
        "theta": {"kind": "ramp", "start": 10.0, "rate": rate, "amplitude": amplitude},
        "phi": {"kind": "ramp", "start": 15.0, "rate": rate, "amplitude": amplitude},
    }


def _one(ref: dict, t: np.ndarray):
    kind = ref["kind"]
    if kind == "ramp":
        amp = abs(ref["amplitude"])
        sign = np.sign(ref["amplitude"]) or 1.0
        rate = abs(ref["rate"])
        r = np.minimum(rate * np.maximum(t - ref["start"], 0.0), amp) * sign
        rdot = np.where((t >= ref["start"]) & (rate * (t - ref["start"]) < amp), rate * sign, 0.0)
        return r, rdot
    if kind == "step":
        return np.where(t >= ref["time"], ref["value"], 0.0), np.zeros_like(t)
    if kind == "table":
        times, values = np.asarray(ref["times"], float), np.asarray(ref["values"], float)
        r = np.interp(t, times, values)
        slope = np.diff(values) / np.diff(times)
        idx = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(slope) - 1)
        rdot = np.where((t >= times[0]) & (t < times[-1]), slope[idx], 0.0)
        return r, rdot
    raise ValueError(f"unknown reference kind {kind!r}")


def reference(scenario: Scenario, t: np.ndarray):
    """(r, r_dot): arrays (len(t), 3) of the attitude references and their rates."""
    r = np.zeros((len(t), 3))
    rdot = np.zeros((len(t), 3))
    for i, ch in enumerate(CHANNELS):
        if ch in scenario.references:
            r[:, i], rdot[:, i] = _one(scenario.references[ch], t)
    return r, rdot


def noise_samples(scenario: Scenario, n: int, dt: float, stream: int = 0):
    """(n, 3) measurement noise, variance power/dt, from (seed, stream)."""
    if scenario.noise_power <= 0.0:
        return np.zeros((n, 3))
    rng = np.random.default_rng([scenario.seed, stream])
    return rng.normal(scale=np.sqrt(scenario.noise_power / dt), size=(n, 3))


def final_reference(refs: dict) -> np.ndarray:
    """Final reference value per channel (phi, theta, psi) [rad] of a scenario's references (spec form)."""
    out = np.zeros(len(CHANNELS))
    for i, ch in enumerate(CHANNELS):
        r = refs.get(ch)
        if not r:
            continue
        if r["kind"] == "ramp":
            out[i] = float(r["amplitude"])
        elif r["kind"] == "step":
            out[i] = float(r["value"])
        else:
            out[i] = float(r["values"][-1])
    return out


def measurement_floor(params: dict) -> np.ndarray | None:
    """|(I + Delta_o)^-1 r - r| per channel [rad]: the steady-state error of any loop that zeroes y_m - r.

    With y_m = (I + Delta_o) y, a controller that drives the measured attitude to r leaves the true
    attitude at (I + Delta_o)^-1 r. ``params`` is a scenario in spec form (``references``,
    ``output_uncertainty``). None if the scenario has no output uncertainty (or I + Delta_o is singular).
    """
    D = np.asarray(params.get("output_uncertainty") or np.zeros((3, 3)), float)
    if not np.any(D):
        return None
    r = final_reference(params["references"])
    try:
        y = np.linalg.solve(np.eye(3) + D, r)
    except np.linalg.LinAlgError:
        return None
    return np.abs(y - r)
