"""Actuator-aware bound on the control sensitivity ``M_o = K S_o`` (pure maths).

The study's bound on ``M_o`` (+50 dB up to 20 rad/s, ``docs/method.md`` section 4) is
an uncertainty weight; it says nothing about the fins. This module derives the bound
from the fins' angle and rate limits and from the references the loop must follow,
and shapes it as a stable, minimum-phase, biproper rational function.

Derivation
----------
With ``u = K e``, ``e = S_o r`` the fin command is ``u = M_o r``. The references of a
scenario are ramps of rate ``R`` [rad/s] up to an amplitude ``A`` [rad] (steps are the
limit ``R -> inf``): every reference obeys ``|r| <= A`` and ``|r'| <= R``. A sinusoid
``a sin(w t)`` obeys both when ``a <= a(w) = min(A, R / w)``; at that amplitude the fin
(one row of ``M_o``) moves by ``|M_o(jw)| a(w)`` [rad] at a rate ``w |M_o(jw)| a(w)``
[rad/s]. Keeping both inside the fin's limits ``delta_max`` [rad] and ``rate_max``
[rad/s], each with a margin factor (``angle_margin``, ``rate_margin``)::

    |M_o(jw)| <= b(w) = min( m_a delta_max / a(w),  m_r rate_max / (w a(w)) )

With the angle level ``L_a = m_a delta_max / A`` [rad/rad], the rate level
``L_r = m_r rate_max / R`` [rad/rad] and the reference corner ``w_0 = R / A`` [rad/s]
this is, in closed form (:meth:`ActuatorBound.closed_form`)::

    w <= w_0:  b = min(L_a, L_r w_0 / w)      (a step of size A needs |M_o| A of fin angle)
    w >= w_0:  b = min(L_a w / w_0, L_r)      (a ramp of rate R needs |M_o| R of fin rate)

so ``b`` is flat at ``L_a`` at low frequency, flat at ``L_r`` at high frequency, and
changes between them at ``+-20 dB/decade`` between ``w_0`` and ``w_x = w_0 L_r / L_a``
(rising when ``L_a < L_r``, falling otherwise). Its straight-line asymptotes are
exactly those of the first-order lead/lag ``L_a (1 + s / w_0) / (1 + s / w_x)``.

The derivation holds for references; above the fin servo's bandwidth (``1 / tau``,
``tau`` the servo time constant) the fin does not follow the command and a command
there only spends rate and adds noise, so the bound rolls off at
``-20 n`` dB/decade from ``w_r = rolloff_factor / tau`` down to a floor
``floor_db`` (which keeps the weight ``1 / b`` proper, with the nonzero feedthrough the
H-infinity plant needs; ``w_h = w_r (L_r / floor)^(1/n)``)::

    b(s) = L_a (1 + s/w_0) / (1 + s/w_x) * ((1 + s/w_h) / (1 + s/w_r))^n

At the NPS AUV II's fins (25 deg, 40 deg/s) and case A (0.1 rad at 0.1 rad/s), with
unit margins: ``L_a = 4.36`` (12.8 dB), ``L_r = 6.98`` (16.9 dB), ``w_0 = 1 rad/s``,
``w_x = 1.6 rad/s``; with the 0.05 s servo the roll-off starts at 20 rad/s.

The bound is a frequency-domain reading of a time-domain limit: a ramp's content is
spread over frequency, so a loop whose ``|M_o|`` touches ``b`` at one frequency uses
less than the limit in time (see :mod:`auvctl.design.corner_search` for the rule that
checks the fins in time on the linear loop).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from auvctl.errors import DesignError

__all__ = [
    "DEFAULT_ANGLE_MARGIN",
    "DEFAULT_RATE_MARGIN",
    "DEFAULT_ROLLOFF_FACTOR",
    "DEFAULT_ROLLOFF_ORDER",
    "DEFAULT_CONTROL_FLOOR_DB",
    "DEFAULT_ROLLOFF_FREQ",
    "ActuatorEnvelope",
    "ActuatorBound",
    "actuator_control_bound",
    "disturbance_level",
]

#: Fraction of the fin angle limit the bound allows (1: the whole limit). The
#: sinusoidal worst case of the derivation is already conservative for ramps.
DEFAULT_ANGLE_MARGIN = 1.0
#: Fraction of the fin rate limit the bound allows.
DEFAULT_RATE_MARGIN = 1.0
#: Roll-off corner as a multiple of the fin servo bandwidth 1 / tau [-].
DEFAULT_ROLLOFF_FACTOR = 1.0
#: Pole-zero pairs of the roll-off (-20 dB/decade each).
DEFAULT_ROLLOFF_ORDER = 1
#: Level [dB] where the roll-off levels off (as the study's M_o floor, -20 dB).
DEFAULT_CONTROL_FLOOR_DB = -20.0
#: Roll-off corner [rad/s] when the servo is ideal (tau = 0): the 100 Hz controller's
#: Nyquist frequency pi / 0.01 s would do; 100 rad/s keeps it a decade below it.
DEFAULT_ROLLOFF_FREQ = 100.0


def _positive(value, name):
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise DesignError(f"{name} must be a number > 0, got {value!r}") from exc
    if not math.isfinite(v) or v <= 0.0:
        raise DesignError(f"{name} must be a finite number > 0, got {value!r}")
    return v


@dataclass(frozen=True)
class ActuatorEnvelope:
    """Fin limits and the reference class the bound is derived for.

    Attributes
    ----------
    angle_limit : float
        Fin angle limit ``delta_max`` [rad] (the smallest over the fins).
    rate_limit : float
        Fin rate limit ``rate_max`` [rad/s] (the smallest over the fins).
    amplitude : float
        Largest reference amplitude ``A`` [rad].
    rate : float
        Largest reference rate ``R`` [rad/s] (a ramp's slope).
    """

    angle_limit: float
    rate_limit: float
    amplitude: float
    rate: float

    def __post_init__(self):
        for name in ("angle_limit", "rate_limit", "amplitude", "rate"):
            _positive(getattr(self, name), name)


@dataclass(frozen=True)
class ActuatorBound:
    """The actuator-aware bound ``b(s)`` on each fin's row of ``M_o`` (see the module docstring).

    Attributes
    ----------
    angle_level : float
        ``L_a = m_a delta_max / A`` [rad of fin per rad of reference].
    rate_level : float
        ``L_r = m_r rate_max / R`` [rad/rad].
    reference_corner : float
        ``w_0 = R / A`` [rad/s].
    transition_corner : float
        ``w_x = w_0 L_r / L_a`` [rad/s].
    rolloff_freq : float
        ``w_r`` [rad/s], where the roll-off starts.
    rolloff_order : int
        ``n``, pole-zero pairs of the roll-off.
    floor_db : float
        Level [dB] where the roll-off ends (must lie below ``L_r``).
    """

    angle_level: float
    rate_level: float
    reference_corner: float
    transition_corner: float
    rolloff_freq: float
    rolloff_order: int
    floor_db: float

    def __post_init__(self):
        for name in ("angle_level", "rate_level", "reference_corner", "transition_corner", "rolloff_freq"):
            _positive(getattr(self, name), name)
        n = self.rolloff_order
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= 4:
            raise DesignError(f"rolloff_order must be an integer in 1..4, got {n!r}")
        if not math.isfinite(self.floor_db) or self.floor_db >= 20 * math.log10(self.rate_level):
            raise DesignError(f"floor_db must be below the rate level {20 * math.log10(self.rate_level):.3g} dB, "
                              f"got {self.floor_db!r}")
        if self.rolloff_freq <= max(self.reference_corner, self.transition_corner):
            raise DesignError(f"the roll-off corner ({self.rolloff_freq:.3g} rad/s) must lie above the reference "
                              f"corners w_0 = {self.reference_corner:.3g} and w_x = {self.transition_corner:.3g} "
                              "rad/s: the fin servo is too slow for the references")

    @property
    def floor_freq(self) -> float:
        """``w_h`` [rad/s], where the roll-off meets the floor."""
        floor = 10.0 ** (self.floor_db / 20.0)
        return self.rolloff_freq * (self.rate_level / floor) ** (1.0 / self.rolloff_order)

    def closed_form(self, omega):
        """The derived bound ``b(w)`` (no roll-off) from the min() of the derivation [rad/rad]."""
        w = np.asarray(omega, dtype=float)
        w0 = self.reference_corner
        A_over = 1.0 / np.minimum(1.0, w0 / w)          # A / a(w)
        # b = min(L_a A / a(w), L_r R / (w a(w))) with R / (w a(w)) = (w0 / w) A / a(w)
        return np.minimum(self.angle_level * A_over, self.rate_level * (w0 / w) * A_over)

    def asymptote(self, omega):
        """Straight-line asymptote of :meth:`bound`: the closed form times the roll-off's asymptote."""
        w = np.asarray(omega, dtype=float)
        n, wr, wh = self.rolloff_order, self.rolloff_freq, self.floor_freq
        roll = np.clip((wr / w) ** n, (wr / wh) ** n, 1.0)
        return self.closed_form(w) * roll

    def bound(self) -> control.TransferFunction:
        """``b(s)`` as a stable, minimum-phase, biproper transfer function."""
        s = control.tf("s")
        w0, wx, wr, wh, n = (self.reference_corner, self.transition_corner, self.rolloff_freq,
                             self.floor_freq, self.rolloff_order)
        b = self.angle_level * (1 + s / w0) / (1 + s / wx)
        for _ in range(n):
            b = b * (1 + s / wh) / (1 + s / wr)
        return control.tf(b.num[0][0], b.den[0][0])

    def weight(self) -> control.TransferFunction:
        """The weight ``1 / b(s)`` of the ``z_unc`` channel."""
        b = self.bound()
        return control.tf(b.den[0][0], b.num[0][0])

    def to_dict(self) -> dict:
        """Plain numbers (for a manifest); :meth:`from_dict` inverts it."""
        return {"angle_level": self.angle_level, "rate_level": self.rate_level,
                "reference_corner_rad_s": self.reference_corner,
                "transition_corner_rad_s": self.transition_corner,
                "rolloff_freq_rad_s": self.rolloff_freq, "rolloff_order": int(self.rolloff_order),
                "floor_db": self.floor_db, "floor_freq_rad_s": self.floor_freq,
                "angle_level_db": 20 * math.log10(self.angle_level),
                "rate_level_db": 20 * math.log10(self.rate_level)}

    @classmethod
    def from_dict(cls, d) -> "ActuatorBound":
        return cls(float(d["angle_level"]), float(d["rate_level"]), float(d["reference_corner_rad_s"]),
                   float(d["transition_corner_rad_s"]), float(d["rolloff_freq_rad_s"]),
                   int(d["rolloff_order"]), float(d["floor_db"]))


def actuator_control_bound(envelope: ActuatorEnvelope, *, servo_time_constant=0.0,
                           angle_margin=DEFAULT_ANGLE_MARGIN, rate_margin=DEFAULT_RATE_MARGIN,
                           rolloff_factor=DEFAULT_ROLLOFF_FACTOR, rolloff_order=DEFAULT_ROLLOFF_ORDER,
                           floor_db=DEFAULT_CONTROL_FLOOR_DB) -> ActuatorBound:
    """The bound on ``M_o`` from the fin limits and the reference class (module docstring).

    Parameters
    ----------
    envelope : ActuatorEnvelope
        Fin limits [rad, rad/s] and reference amplitude and rate [rad, rad/s].
    servo_time_constant : float
        Fin servo time constant ``tau`` [s]; the roll-off starts at
        ``rolloff_factor / tau`` (at :data:`DEFAULT_ROLLOFF_FREQ` when ``tau = 0``).
    angle_margin, rate_margin : float
        Fractions (0, 1] of the angle and rate limits the bound allows.
    rolloff_factor : float
        Roll-off corner over the servo bandwidth.
    rolloff_order : int
        Pole-zero pairs of the roll-off.
    floor_db : float
        Where the roll-off levels off [dB].

    Returns
    -------
    ActuatorBound

    Examples
    --------
    >>> import math
    >>> env = ActuatorEnvelope(math.radians(25), math.radians(40), 0.1, 0.1)
    >>> b = actuator_control_bound(env, servo_time_constant=0.05)
    >>> round(b.angle_level, 3), round(b.rate_level, 3), b.reference_corner, round(b.rolloff_freq, 6)
    (4.363, 6.981, 1.0, 20.0)
    """
    for name, m in (("angle_margin", angle_margin), ("rate_margin", rate_margin)):
        if not (isinstance(m, (int, float)) and 0.0 < float(m) <= 1.0):
            raise DesignError(f"{name} must lie in (0, 1], got {m!r}")
    tau = float(servo_time_constant)
    if not math.isfinite(tau) or tau < 0:
        raise DesignError(f"servo_time_constant must be >= 0 s, got {servo_time_constant!r}")
    factor = _positive(rolloff_factor, "rolloff_factor")
    La = angle_margin * envelope.angle_limit / envelope.amplitude
    Lr = rate_margin * envelope.rate_limit / envelope.rate
    w0 = envelope.rate / envelope.amplitude
    wr = factor / tau if tau > 0 else DEFAULT_ROLLOFF_FREQ
    return ActuatorBound(La, Lr, w0, w0 * Lr / La, wr, int(rolloff_order), float(floor_db))


def disturbance_level(fin_bias, amplitude) -> float:
    """Weight of the plant-input disturbance channel, ``d_0 / A`` [-].

    The performance weight normalises the error to a reference of amplitude ``A``
    (``w = 1`` is a reference of size ``A``); a fin bias of ``d_0`` rad in the same
    units is ``d_0 / A``, so ``|W_perf S_o G| d_0 / A <= 1`` asks the bias to leave no
    more error, relative to its size, than the reference may.
    """
    return _positive(fin_bias, "fin_bias") / _positive(amplitude, "amplitude")
