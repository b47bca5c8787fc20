"""The transient criterion on the pitch-rate response to a stick step (docs/frequency-domain.md, 5).

From the step response ``q(t)`` of stick to pitch rate (actuator and vehicle delay included; the
rational part is the loop's one vehicle transfer function,
:meth:`pio_inspect.loop.vehicle.Vehicle.rate_tf`, stepped exactly by :func:`scipy.signal.step`,
and the delay is applied as an exact time shift):

* ``omega_ss``: the steady rate (the DC gain times the step); [rad/s]
* ``d_omega1 = q_max - omega_ss`` (first overshoot) and ``d_omega2 = omega_ss - q_min`` with
  ``q_min`` the first trough after the peak (second overshoot, below the steady value); [rad/s]
* ``div = d_omega2 / d_omega1``; [-]
* ``tau_0``: the effective delay, where the tangent at the steepest point meets ``q = 0``; [s]
* ``rise_s``: the time that tangent takes from 0 to ``omega_ss``. [s]

The response is normalised by the sign of the DC gain (a vehicle whose pitch rate answers a
positive stick negatively is treated as its mirror image).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal

from ..config import ModelConfig
from .levels import LevelsTable, TransientLevels, transient_levels

__all__ = ["TransientResult", "transient_criterion"]


@dataclass(frozen=True)
class TransientResult:
    """The pitch-rate step criterion.

    Attributes
    ----------
    applicable
        False where the response has no finite non-zero steady rate; ``reason`` says why.
    reason
        Why not ("" where it applies).
    step_rad
        The stick step. [rad]
    omega_ss_rad_s
        Steady pitch rate. [rad/s]
    d_omega1_rad_s, d_omega2_rad_s
        First and second overshoot. [rad/s]
    overshoot1, overshoot2
        The same as fractions of the steady rate. [-]
    div
        ``d_omega2 / d_omega1`` (None without an overshoot). [-]
    tau0_s
        Effective delay. [s]
    rise_s
        Rise along the steepest tangent. [s]
    peak_time_s
        Time of the first peak. [s]
    level
        Level against ``boundaries`` (None where not applicable or beyond Level 3).
    boundaries
        Limits used, with their source and verified flag.
    """

    applicable: bool
    reason: str
    step_rad: float
    omega_ss_rad_s: float | None
    d_omega1_rad_s: float | None
    d_omega2_rad_s: float | None
    overshoot1: float | None
    overshoot2: float | None
    div: float | None
    tau0_s: float | None
    rise_s: float | None
    peak_time_s: float | None
    level: int | None
    boundaries: TransientLevels

    def to_dict(self) -> dict[str, object]:
        """The ``hq --json`` ``transient`` object."""
        return {
            "applicable": self.applicable,
            "reason": self.reason,
            "step_deg": math.degrees(self.step_rad),
            "omega_ss_rad_s": self.omega_ss_rad_s,
            "d_omega1_rad_s": self.d_omega1_rad_s,
            "d_omega2_rad_s": self.d_omega2_rad_s,
            "overshoot1": self.overshoot1,
            "overshoot2": self.overshoot2,
            "div": self.div,
            "tau0_s": self.tau0_s,
            "rise_s": self.rise_s,
            "peak_time_s": self.peak_time_s,
            "level": self.level,
            "level_boundaries": {
                "verified": self.boundaries.verified,
                "source": self.boundaries.source,
                "note": self.boundaries.note,
                "file": self.boundaries.file or None,
            },
        }


def _not_applicable(reason: str, step: float, limits: TransientLevels) -> TransientResult:
    return TransientResult(
        applicable=False,
        reason=reason,
        step_rad=step,
        omega_ss_rad_s=None,
        d_omega1_rad_s=None,
        d_omega2_rad_s=None,
        overshoot1=None,
        overshoot2=None,
        div=None,
        tau0_s=None,
        rise_s=None,
        peak_time_s=None,
        level=None,
        boundaries=limits,
    )


def transient_criterion(
    config: ModelConfig,
    *,
    step_rad: float = 1.0,
    dt_s: float = 1e-3,
    duration_s: float | None = None,
    levels_table: LevelsTable | None = None,
) -> TransientResult:
    """The transient criterion of a configuration's vehicle.

    Parameters
    ----------
    config
        Vehicle, actuator (linear; the rate limit is not applied: this is the small-input criterion)
        and delay.
    step_rad
        Stick step. [rad]
    dt_s
        Time step of the response. [s]
    duration_s
        Length of the response; by default ten times the slowest pole's time constant
        (between 5 and 120 s). [s]
    levels_table
        Level limits (:func:`~pio_inspect.hq.levels.load_levels`); the packaged ones by default.
    """
    limits = transient_levels(levels_table)
    num, den = config.vehicle.rate_tf(config.actuator.time_constant_s)
    poles = np.roots(den) if len(den) > 1 else np.zeros(0, dtype=complex)
    if np.any(np.abs(poles) < 1e-12):
        return _not_applicable(
            "not applicable: the pitch rate has a pole at the origin (no steady rate)", step_rad, limits
        )
    gain = float(num[-1] / den[-1]) if len(num) and den[-1] != 0 else math.inf
    if gain == 0.0 or not math.isfinite(gain):
        return _not_applicable(
            "not applicable: the steady pitch rate of a stick step is zero", step_rad, limits
        )
    if duration_s is None:
        slowest = float(np.min(np.abs(poles.real))) if poles.size else 1.0
        duration_s = min(max(10.0 / max(slowest, 1e-9), 5.0), 120.0)
    delay = config.vehicle.delay_s
    t = np.arange(0.0, duration_s + delay + dt_s, dt_s)
    _, y_step = signal.step((list(num), list(den)), T=t)
    y = np.asarray(y_step, dtype=float).reshape(-1)
    q = np.interp(t - delay, t, y, left=0.0) * math.copysign(1.0, gain)
    q_ss = abs(gain)
    slope = np.gradient(q, t)
    i_ms = int(np.argmax(slope))
    s_max = float(slope[i_ms])
    tau0 = float(t[i_ms] - q[i_ms] / s_max)
    rise = q_ss / s_max
    i_pk = int(np.argmax(q))
    d1 = float(q[i_pk] - q_ss)
    d2: float | None = None
    div: float | None = None
    if d1 > 1e-9 * q_ss:
        after = q[i_pk:]
        dq = np.diff(after)
        turn = np.nonzero((dq[:-1] < 0) & (dq[1:] >= 0))[0]
        q_min = float(after[turn[0] + 1]) if turn.size else float(after.min())
        d2 = max(q_ss - q_min, 0.0)
        div = d2 / d1
    else:
        d1 = 0.0
    level = limits.level(div if div is not None else 0.0, tau0)
    return TransientResult(
        applicable=True,
        reason="",
        step_rad=step_rad,
        omega_ss_rad_s=q_ss * step_rad,
        d_omega1_rad_s=d1 * step_rad,
        d_omega2_rad_s=None if d2 is None else d2 * step_rad,
        overshoot1=d1 / q_ss,
        overshoot2=None if d2 is None else d2 / q_ss,
        div=div,
        tau0_s=tau0,
        rise_s=rise,
        peak_time_s=float(t[i_pk]) if d1 > 0 else None,
        level=level,
        boundaries=limits,
    )
