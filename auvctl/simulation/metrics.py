"""Tracking and actuator metrics of a simulation: the one definition of every metric.

Tracking (errors e = true attitude - reference, rad; times in s):

- IAE = int |e| dt, ISE = int e^2 dt, peak = max |e|;
- steady-state error: mean |e| over the last ``final_window`` seconds;
- cross-coupling peak of a channel: max |e| before its own command starts
  (the response to the channels commanded earlier); NaN if commanded at t = 0;
- overshoot (:func:`overshoot_pct`): the largest excursion beyond the final
  commanded value after the command ends, in the direction of the commanded
  change, as a percentage of |amplitude| (0 if none). The amplitude is the ramp
  amplitude, the step value, or for a table the final minus the first value;
- settling time: from the end of the channel's ramp (or step) to the last time
  |e| exceeds ``settling_band`` x |amplitude|; NaN if it never settles, 0 if always within.

Fins (per fin and over all fins; angles delta_k are the *actual* fin angles at
the controller samples t_k):

- fin rate: the mean rate over a controller sample, (delta_{k+1} - delta_k) / dt,
  from the sampled actual angles (:func:`fin_rates`); it is at most the servo's
  rate limit, and equals it only over a sample spent wholly on the rate limit;
- at the angle limit: |delta_k| >= (1 - tol) max_angle; at the rate limit:
  |rate_k| >= (1 - tol) max_rate, with the relative tolerance
  tol = :data:`LIMIT_TOLERANCE` = 1 % of the limit (a first-order servo only
  approaches its limit, so an exact comparison would never count it). The
  occupancy is the fraction of samples (angles) or sample intervals (rates) at
  the limit; "any fin" counts a sample when at least one fin is at its limit.
  For a run without fin limits (the linear prediction) the same test counts
  the time the loop *demands* the vehicle's limit or more;
- reversals per second (chattering): sign changes between consecutive
  commanded fin increments that are both larger than 0.1 deg, per fin, divided
  by the simulated time;
- peak and RMS of the angle [deg] and of the rate [deg/s].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .metrics_record import ChannelMetrics, FinMetrics, FinUsage, RunMetrics
from .scenario import CHANNELS

__all__ = ["LIMIT_TOLERANCE", "CHATTER_THRESHOLD", "overshoot_pct", "fin_rates", "at_angle_limit",
           "at_rate_limit", "reversals_per_s", "tracking_metrics", "fin_metrics", "run_metrics", "run_metrics_record",
           "campaign_metrics", "channel_summary", "nonlinearity", "SaturationRow", "saturation_rows"]

#: relative tolerance of the limit-occupancy tests: "at the limit" = within 1 % of the limit
LIMIT_TOLERANCE = 0.01
#: commanded fin increments at or below this [rad] (0.1 deg) do not count as a reversal
CHATTER_THRESHOLD = math.radians(0.1)


def _command_window(ref: dict):
    """(start, end, signed amplitude for the overshoot, scale for the settling band) of a command, or None."""
    if ref is None:
        return None
    if ref["kind"] == "ramp":
        amp = float(ref["amplitude"])
        return ref["start"], ref["start"] + abs(amp) / abs(ref["rate"]), amp, abs(amp)
    if ref["kind"] == "step":
        return ref["time"], ref["time"], float(ref["value"]), abs(float(ref["value"]))
    times, values = ref["times"], np.asarray(ref["values"], float)
    return times[0], times[-1], float(values[-1] - values[0]), float(np.max(np.abs(values)))


def overshoot_pct(t, error, end: float, amplitude: float) -> float:
    """Overshoot [%]: largest excursion beyond the final commanded value after the command ends.

    Parameters
    ----------
    t : array (n,)  [s]
    error : array (n,)  e = true attitude - reference [rad]; after the command
        ends the reference is the final commanded value, so e is the excursion.
    end : float  [s] time the command ends (end of the ramp, the step time, the last table point).
    amplitude : float  [rad] signed commanded change; its sign gives the direction of "beyond".

    Returns
    -------
    float
        max(0, max over t >= end of sign(amplitude) e) / |amplitude| x 100; NaN
        when the amplitude is 0 or the run ends before the command does.

    Examples
    --------
    >>> t = np.array([0.0, 1.0, 2.0, 3.0])
    >>> overshoot_pct(t, np.array([-1.0, 0.0, 0.2, 0.05]), 1.0, 1.0)
    20.0
    """
    t, e = np.asarray(t, float), np.asarray(error, float)
    after = t >= end
    if amplitude == 0 or not np.any(after):
        return math.nan
    return float(max(0.0, float(np.max(np.sign(amplitude) * e[after]))) / abs(amplitude) * 100.0)


def tracking_metrics(result, scenario, settling_band=0.05, final_window=2.0):
    """Per channel (phi, theta, psi): iae, ise, peak_error, steady_state_error,
    cross_coupling_peak, settling_time, overshoot_pct (plain floats, NaN where undefined)."""
    return {ch: m.to_dict() for ch, m in _tracking(result, scenario, settling_band, final_window).items()}


def _tracking(result, scenario, settling_band, final_window) -> dict[str, ChannelMetrics]:
    t = result.t
    dt = t[1] - t[0] if len(t) > 1 else 1.0
    e = result.attitude - result.references
    out = {}
    final = t >= t[-1] - final_window
    for i, ch in enumerate(CHANNELS):
        ei = e[:, i]
        win = _command_window(scenario.references.get(ch))
        coupling = settling = overshoot = math.nan
        if win is not None:
            start, end, signed, scale = win
            before = t < start
            if start > 0 and np.any(before):
                coupling = float(np.max(np.abs(ei[before])))
            overshoot = overshoot_pct(t, ei, end, signed)
            after = t >= end
            if np.any(after) and scale > 0:
                outside = np.abs(ei[after]) > settling_band * scale
                if not np.any(outside):
                    settling = 0.0
                elif not outside[-1]:
                    last = np.flatnonzero(outside)[-1]
                    settling = float(t[after][last + 1] - end)
        out[ch] = ChannelMetrics(
            iae=float(np.sum(np.abs(ei[:-1])) * dt), ise=float(np.sum(ei[:-1] ** 2) * dt),
            peak_error=float(np.max(np.abs(ei))), steady_state_error=float(np.mean(np.abs(ei[final]))),
            cross_coupling_peak=coupling, settling_time=settling, overshoot_pct=overshoot)
    return out


def fin_rates(fins, dt: float) -> np.ndarray:
    """Mean fin rate over each controller sample [rad/s]: (delta_{k+1} - delta_k) / dt, shape (n-1, n_fins)."""
    return np.diff(np.asarray(fins, float), axis=0) / dt


def at_angle_limit(fins, max_angle, tolerance: float = LIMIT_TOLERANCE) -> np.ndarray:
    """Boolean (n, n_fins): |delta_k| >= (1 - tolerance) max_angle, per fin."""
    return np.abs(np.asarray(fins, float)) >= (1.0 - tolerance) * np.asarray(max_angle, float)


def at_rate_limit(fins, dt: float, max_rate, tolerance: float = LIMIT_TOLERANCE) -> np.ndarray:
    """Boolean (n-1, n_fins): the mean rate over sample k is within ``tolerance`` of the rate limit."""
    return np.abs(fin_rates(fins, dt)) >= (1.0 - tolerance) * np.asarray(max_rate, float)


def reversals_per_s(commands, duration: float) -> np.ndarray:
    """Reversals of the commanded motion per fin [1/s]: sign changes between consecutive
    command increments that are both larger than :data:`CHATTER_THRESHOLD`, / ``duration``."""
    c = np.asarray(commands, float)
    dc = np.diff(c, axis=0)
    if dc.shape[0] < 2:
        return np.zeros(c.shape[1])
    s = np.sign(dc) * (np.abs(dc) > CHATTER_THRESHOLD)
    return np.sum(s[1:] * s[:-1] < 0, axis=0).astype(float) / duration


def _fraction(mask) -> float:
    return float(np.mean(mask)) if mask.size else 0.0


def fin_metrics(result, tolerance: float = LIMIT_TOLERANCE) -> dict:
    """Actuator metrics of one run (definitions in the module docstring).

    Returns a dict: over all fins ``angle_limit_fraction`` and ``rate_limit_fraction``
    (any fin at its limit), ``rms_deg``, ``peak_deg``, ``rate_rms_deg_s``, ``peak_rate_deg_s``,
    ``chattering_reversals_per_s`` (mean over the fins), ``max_reversals_per_s`` (worst fin),
    ``limit_tolerance``, ``limits_enforced``; and ``per_fin``, one dict per fin (name,
    angle_limit_fraction, rate_limit_fraction, reversals_per_s, peak_deg, rms_deg,
    peak_rate_deg_s, rms_rate_deg_s).
    """
    return _fins(result, tolerance).to_dict()


def fin_metrics_record(result, tolerance: float = LIMIT_TOLERANCE) -> FinMetrics:
    """:func:`fin_metrics` as a :class:`~auvctl.simulation.metrics_record.FinMetrics` record."""
    return _fins(result, tolerance)


def _fins(result, tolerance: float = LIMIT_TOLERANCE) -> FinMetrics:
    fins = np.asarray(result.fins, float)
    t = result.t
    nf = fins.shape[1]
    dt = t[1] - t[0] if len(t) > 1 else 1.0
    names = tuple(getattr(result, "fin_names", ()) or ()) or tuple(f"fin {j + 1}" for j in range(nf))
    angle = at_angle_limit(fins, result.max_angle, tolerance)
    rate = fin_rates(fins, dt)
    on_rate = at_rate_limit(fins, dt, result.max_rate, tolerance)
    rev = reversals_per_s(np.asarray(result.commands, float).reshape(-1, nf), max(t[-1] - t[0], dt))
    rate_deg = np.degrees(rate)
    per_fin = []
    for j in range(nf):
        per_fin.append(FinUsage(
            name=str(names[j]),
            angle_limit_fraction=_fraction(angle[:, j]),
            rate_limit_fraction=_fraction(on_rate[:, j]),
            reversals_per_s=float(rev[j]),
            peak_deg=float(np.degrees(np.max(np.abs(fins[:, j])))),
            rms_deg=float(np.degrees(np.sqrt(np.mean(fins[:, j] ** 2)))),
            peak_rate_deg_s=float(np.max(np.abs(rate_deg[:, j]))) if rate.size else 0.0,
            rms_rate_deg_s=float(np.sqrt(np.mean(rate_deg[:, j] ** 2))) if rate.size else 0.0,
        ))
    return FinMetrics(
        angle_limit_fraction=_fraction(np.any(angle, axis=1)),
        rate_limit_fraction=_fraction(np.any(on_rate, axis=1)),
        rms_deg=float(np.degrees(np.sqrt(np.mean(fins ** 2)))),
        peak_deg=float(np.degrees(np.max(np.abs(fins)))),
        rate_rms_deg_s=float(np.sqrt(np.mean(rate_deg ** 2))) if rate.size else 0.0,
        peak_rate_deg_s=float(np.max(np.abs(rate_deg))) if rate.size else 0.0,
        chattering_reversals_per_s=float(np.mean(rev)) if nf else 0.0,
        max_reversals_per_s=float(np.max(rev)) if nf else 0.0,
        limit_tolerance=float(tolerance),
        limits_enforced=bool(getattr(result, "fin_limits", True)),
        per_fin=tuple(per_fin),
    )


def run_metrics(result, scenario, settling_band=0.05, final_window=2.0):
    """All metrics of one run (plain floats, NaN where undefined): :meth:`RunMetrics.to_dict` of
    :func:`run_metrics_record`."""
    return run_metrics_record(result, scenario, settling_band, final_window).to_dict()


def run_metrics_record(result, scenario, settling_band=0.05, final_window=2.0) -> RunMetrics:
    """All metrics of one run as a :class:`~auvctl.simulation.metrics_record.RunMetrics`."""
    return RunMetrics(status=result.status, simulated_time=float(result.t[-1]),
                      channels=_tracking(result, scenario, settling_band, final_window), fins=_fins(result))


def campaign_metrics(result, final_window=2.0, tolerance: float = LIMIT_TOLERANCE) -> dict:
    """The few metrics a campaign keeps, by the same expressions as :func:`run_metrics` (equal floats):
    per channel ``iae``, ``peak_error``, ``steady_state_error`` (dicts by channel), and over the
    fins ``angle_limit_fraction`` and ``rate_rms_deg_s``. Skips what a campaign does not keep
    (settling, overshoot, per-fin rows, reversals): a tenth of :func:`run_metrics`' time."""
    t = result.t
    dt = t[1] - t[0] if len(t) > 1 else 1.0
    e = result.attitude - result.references
    final = t >= t[-1] - final_window
    iae, peak, ss = {}, {}, {}
    for i, ch in enumerate(CHANNELS):
        ei = e[:, i]
        iae[ch] = float(np.sum(np.abs(ei[:-1])) * dt)
        peak[ch] = float(np.max(np.abs(ei)))
        ss[ch] = float(np.mean(np.abs(ei[final])))
    fins = np.asarray(result.fins, float)
    rate = fin_rates(fins, dt)
    rate_deg = np.degrees(rate)
    return {"iae": iae, "peak_error": peak, "steady_state_error": ss,
            "angle_limit_fraction": _fraction(np.any(at_angle_limit(fins, result.max_angle, tolerance), axis=1)),
            "rate_rms_deg_s": float(np.sqrt(np.mean(rate_deg ** 2))) if rate.size else 0.0}


def _nanmax(values) -> float:
    finite = [float(v) for v in values if math.isfinite(float(v))]
    return max(finite) if finite else math.nan


def channel_summary(metrics: dict) -> dict:
    """Over the channels of a :func:`run_metrics` dict: ``iae_sum``, ``peak_error_max`` and
    ``overshoot_max_pct`` (the largest finite overshoot, NaN if none is defined)."""
    ch = metrics["channels"]
    return {"iae_sum": float(sum(float(ch[c]["iae"]) for c in CHANNELS)),
            "peak_error_max": float(max(float(ch[c]["peak_error"]) for c in CHANNELS)),
            "overshoot_max_pct": _nanmax(ch[c]["overshoot_pct"] for c in CHANNELS)}


def nonlinearity(nonlinear: dict, linear: dict) -> dict:
    """The linear prediction beside the nonlinear run, from two :func:`run_metrics` dicts.

    Returns ``{quantity: {"linear": value, "nonlinear": value}}`` for ``iae_sum`` [rad s],
    ``peak_error_max`` [rad], ``overshoot_max_pct`` [%] (see :func:`channel_summary`),
    ``peak_fin_deg`` and ``peak_fin_rate_deg_s`` (over all fins; what the linear loop
    requires of the fins), and ``status``.
    """
    out = {}
    sl, sn = channel_summary(linear), channel_summary(nonlinear)
    for k in ("iae_sum", "peak_error_max", "overshoot_max_pct"):
        out[k] = {"linear": sl[k], "nonlinear": sn[k]}
    out["peak_fin_deg"] = {"linear": linear["fins"]["peak_deg"], "nonlinear": nonlinear["fins"]["peak_deg"]}
    out["peak_fin_rate_deg_s"] = {"linear": linear["fins"]["peak_rate_deg_s"],
                                  "nonlinear": nonlinear["fins"]["peak_rate_deg_s"]}
    out["status"] = {"linear": linear["status"], "nonlinear": nonlinear["status"]}
    return out


@dataclass(frozen=True)
class SaturationRow:
    """Actuator saturation of one (case, controller) run on the nonlinear vehicle.

    angle_limit_pct, rate_limit_pct : time [%] with any fin at its angle / rate limit
    max_reversals_per_s : chattering of the worst fin [1/s]
    """

    case: str
    controller: str
    status: str
    angle_limit_pct: float
    rate_limit_pct: float
    max_reversals_per_s: float


def saturation_rows(summary: dict) -> list[SaturationRow]:
    """One :class:`SaturationRow` per case and controller of a ``simulate`` summary, in its order."""
    rows = []
    for case, per in summary["cases"].items():
        for ctrl, m in per.items():
            f = m["fins"]
            rows.append(SaturationRow(str(case), str(ctrl), str(m["status"]),
                                      100.0 * float(f["angle_limit_fraction"]),
                                      100.0 * float(f["rate_limit_fraction"]),
                                      float(f["max_reversals_per_s"])))
    return rows
