"""Whether the vehicle was flying, and the limits of its motor outputs.

Flying means armed, not landed, and (where motor outputs are logged) a motor running above its
idle. Each part the log does not hold is taken as true and said in a note, so an unknown state
never hides an event, and a known one (disarmed, on the ground) always removes it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from parsers import LogRecord, Signal
from parsers.record import MAX_MOTORS, FloatArray

from .model import EventsConfig
from .runs import BoolArray, at_times, step_at

__all__ = ["AUTOPILOT_FORMATS", "MotorLimits", "flying_mask", "motor_limits", "motor_signals"]

#: Formats written by (or from) an autopilot that records its arming: without an armed state in
#: such a log nothing says the vehicle flew. CSV and ROS/MCAP logs (simulators, ground tests)
#: are taken as armed throughout.
AUTOPILOT_FORMATS = ("ardupilot-bin", "mavlink-tlog", "ulog")


@dataclass(frozen=True)
class MotorLimits:
    """The output range the motors can use in flight.

    Attributes
    ----------
    low, high
        Lower and upper limit of a motor output in flight, in the outputs' unit (us or 1).
    off
        The output of a stopped motor (the configured minimum, below any idle floor).
    unit
        ``"us"`` (PWM) or ``"1"`` (normalised 0 to 1).
    source
        Where the limits come from (parameter names, or "observed").
    """

    low: float
    high: float
    unit: str
    source: str
    off: float = 0.0

    @property
    def span(self) -> float:
        return max(self.high - self.low, 1e-9)


def motor_signals(record: LogRecord) -> list[Signal]:
    """The record's ``motor_<n>`` signals in motor order."""
    return [
        record.signals[f"motor_{n}"] for n in range(1, MAX_MOTORS + 1) if f"motor_{n}" in record.signals
    ]


def _param(params: dict[str, float], *names: str) -> tuple[float, str] | None:
    for n in names:
        v = params.get(n)
        if v is not None and np.isfinite(v) and v > 0:
            return float(v), n
    return None


def motor_limits(record: LogRecord, motors: list[Signal]) -> MotorLimits | None:
    """The motors' in-flight output range: configured where the log says, else observed.

    PWM: ``MOT_PWM_MIN/MAX`` (ArduCopter 3.4 on; a QuadPlane's ``Q_M_PWM_MIN/MAX`` or
    ``Q_THR_MIN/MAX_PWM``), else the throttle channel's ``RCn_MIN/MAX``
    (``RCMAP_THROTTLE``, default 3: what earlier firmware drove the motors with), else PX4's
    ``PWM_MAIN_MIN/MAX``; the lower limit in flight is raised by the mixer's idle floor
    (``MOT_SPIN_MIN`` / ``Q_M_SPIN_MIN`` as a fraction, or a Copter's ``THR_MIN`` in per mille
    before 3.4) and the upper one lowered by ``MOT_THST_MAX`` / ``MOT_SPIN_MAX`` / ``Q_M_SPIN_MAX``.
    Without any of them
    the observed range of the outputs. Normalised outputs use 0 to 1.
    """
    if not motors:
        return None
    unit = motors[0].unit
    if unit == "1":
        return MotorLimits(0.0, 1.0, "1", "normalised outputs (0 to 1)", 0.0)
    p = record.parameters
    thr = int(p.get("RCMAP_THROTTLE", 3))
    lo = _param(
        p, "MOT_PWM_MIN", "Q_M_PWM_MIN", "Q_THR_MIN_PWM", f"RC{thr}_MIN", "PWM_MAIN_MIN", "PWM_MIN"
    )
    hi = _param(
        p, "MOT_PWM_MAX", "Q_M_PWM_MAX", "Q_THR_MAX_PWM", f"RC{thr}_MAX", "PWM_MAIN_MAX", "PWM_MAX"
    )
    values = np.concatenate([m.values[np.isfinite(m.values) & (m.values > 0)] for m in motors])
    if lo is None or hi is None or hi[0] <= lo[0]:
        if values.size == 0:
            return None
        lo_v, hi_v = float(values.min()), float(values.max())
        return MotorLimits(lo_v, hi_v, unit, "observed range of the outputs", lo_v)
    low, high = lo[0], hi[0]
    source = f"{lo[1]} {low:g} us to {hi[1]} {high:g} us"
    spin = _param(p, "MOT_SPIN_MIN", "Q_M_SPIN_MIN")
    thr_min = _param(p, "THR_MIN")
    if spin is not None and spin[0] < 1.0:
        low += spin[0] * (high - low)
        source += f", idle floor {spin[1]} {spin[0]:g}"
    elif (
        thr_min is not None
        and "MOT_PWM_MIN" not in source
        and "Copter" in record.vehicle
        and thr_min[0] < 1000
    ):
        low += thr_min[0] / 1000.0 * (high - low)
        source += f", idle floor THR_MIN {thr_min[0]:g}/1000"
    thst = _param(p, "MOT_THST_MAX", "MOT_SPIN_MAX", "Q_M_SPIN_MAX")
    if thst is not None and thst[0] < 1.0:
        high = lo[0] + thst[0] * (high - lo[0])
        source += f", top {thst[1]} {thst[0]:g}"
    return MotorLimits(low, high, unit, source, lo[0])


def flying_mask(
    record: LogRecord,
    time_s: FloatArray,
    config: EventsConfig,
    motors: list[Signal],
    limits: MotorLimits | None,
    notes: list[str],
) -> BoolArray:
    """True where the vehicle is flying at each of ``time_s`` (see the module docstring)."""
    mask: BoolArray = np.ones(time_s.size, dtype=bool)
    armed = record.signals.get("armed")
    if armed is not None and armed.samples:
        mask &= step_at(armed, time_s) > 0.5
    elif record.format in AUTOPILOT_FORMATS:
        notes.append(
            "the log has no armed state although its autopilot records arming: the vehicle is not "
            "taken as flying, so no tracking or saturation event is made."
        )
        mask[:] = False
    else:
        notes.append("the log has no armed state; every sample is taken as armed (a simulator's log).")
    landed = record.signals.get("landed")
    if landed is not None and landed.samples:
        mask &= step_at(landed, time_s) < 0.5
    if motors and limits is not None:
        running: BoolArray = np.zeros(time_s.size, dtype=bool)
        floor = limits.off + config.motors_running_fraction * (limits.high - limits.off)
        for m in motors:
            v = at_times(m, time_s)
            running |= np.nan_to_num(v, nan=-np.inf) > floor
        mask &= running
    elif not motors:
        notes.append("the log has no motor outputs; motors are taken as running.")
    return mask
