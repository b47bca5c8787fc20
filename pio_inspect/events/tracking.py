"""Desired against achieved attitude: ``attitude_tracking`` and ``loss_of_control``.

The error is the larger of the pitch and roll errors, each folded into +-180 deg (an attitude
that passes +-180 deg of roll is not 350 deg away from a desired one just across it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from parsers import LogRecord
from parsers.record import FloatArray

from .model import EventsConfig, FlightEvent
from .runs import BoolArray, at_times, departures, run_end, runs, wrap

__all__ = ["AttitudeLoop", "attitude_loop", "loss_of_control", "tracking_events"]


@dataclass(frozen=True)
class AttitudeLoop:
    """Achieved and desired attitude on the achieved attitude's sample times.

    Attributes
    ----------
    time_s
        Sample times. [s]
    pitch, roll, pitch_des, roll_des
        Achieved and desired attitude (NaN where a sample is missing). [rad]
    error
        The larger wrapped error of the two axes (NaN where unknown). [rad]
    series
        The log fields used, for the evidence.
    desired_kind
        ``"desired"`` (the autopilot's setpoint) or ``"target"`` (a tracking task's target).
    """

    time_s: FloatArray
    pitch: FloatArray
    roll: FloatArray
    pitch_des: FloatArray
    roll_des: FloatArray
    error: FloatArray
    series: list[str]
    desired_kind: str


def attitude_loop(record: LogRecord, notes: list[str]) -> AttitudeLoop | None:
    """The achieved and desired attitude, or None (with a note) when the log lacks them."""
    pitch = record.signals.get("pitch")
    if pitch is None or pitch.samples < 2:
        notes.append("attitude tracking and loss of control: not examined, the log has no attitude.")
        return None
    kind = "desired"
    pd = record.signals.get("pitch_desired")
    rd = record.signals.get("roll_desired")
    if pd is None:
        pd, rd, kind = record.signals.get("pitch_target"), record.signals.get("roll_target"), "target"
    if pd is None:
        notes.append(
            "attitude tracking and loss of control: not examined, the log has no desired attitude "
            "(ArduPilot ATT.DesPitch, MAVLink ATTITUDE_TARGET, PX4 vehicle_attitude_setpoint) and "
            "no tracking target; a large attitude alone cannot tell a manoeuvre from a departure."
        )
        return None
    t = pitch.time_s
    p = pitch.values
    p_des = at_times(pd, t, angle=True)
    roll = record.signals.get("roll")
    r = at_times(roll, t, angle=True) if roll is not None else np.full(t.size, np.nan)
    r_des = at_times(rd, t, angle=True) if rd is not None else np.full(t.size, np.nan)
    e_p = np.abs(wrap(p - p_des))
    e_r = np.abs(wrap(r - r_des))
    both = np.vstack([e_p, e_r])
    with np.errstate(invalid="ignore"):
        err = np.where(
            np.isnan(e_p) & np.isnan(e_r), np.nan, np.nanmax(np.nan_to_num(both, nan=-1.0), axis=0)
        )
    series = [pitch.source, pd.source]
    if roll is not None and rd is not None:
        series += [roll.source, rd.source]
    return AttitudeLoop(t, p, r, p_des, r_des, err, list(dict.fromkeys(series)), kind)


def _deg(x: float) -> float:
    return round(math.degrees(x), 2)


def _peak(
    loop: AttitudeLoop, a: int, b: int
) -> tuple[int, dict[str, float | int | str | bool | list[str] | list[float] | None]]:
    seg = np.nan_to_num(loop.error[a : b + 1], nan=-1.0)
    k = a + int(np.argmax(seg))
    return k, {
        "max_error_deg": _deg(float(loop.error[k])),
        "at_s": round(float(loop.time_s[k]), 3),
        "pitch_deg": _deg(float(loop.pitch[k])),
        "pitch_desired_deg": _deg(float(loop.pitch_des[k])),
        "roll_deg": _deg(float(loop.roll[k])),
        "roll_desired_deg": _deg(float(loop.roll_des[k])),
    }


def tracking_events(
    loop: AttitudeLoop, flying: BoolArray, broken: BoolArray, config: EventsConfig
) -> list[FlightEvent]:
    """Stretches where the error stays beyond the warning threshold for the minimum time.

    As dronekit-la: a stretch opens when the error exceeds 5 deg, closes when it falls below, and
    counts when it lasts at least 0.25 s; it fails when its peak exceeds 10 deg.
    """
    beyond = np.nan_to_num(loop.error, nan=0.0) > config.tracking_warn_rad
    out: list[FlightEvent] = []
    t = loop.time_s
    for a, b in runs(beyond & flying, broken):
        # the stretch ends at the first sample back inside the threshold (dronekit-la's T_stop)
        end = run_end(t, b, broken)
        if end - float(t[a]) < config.tracking_min_s or _frozen(loop, a, b):
            continue
        k, ev = _peak(loop, a, b)
        fail = float(loop.error[k]) > config.tracking_fail_rad
        limit = config.tracking_fail_rad if fail else config.tracking_warn_rad
        ev.update(
            {
                "threshold_deg": _deg(limit),
                "threshold_duration_s": config.tracking_min_s,
                "compared_with": loop.desired_kind,
                "series": loop.series,
            }
        )
        out.append(
            FlightEvent(
                "attitude_tracking",
                float(t[a]),
                end,
                "fail" if fail else "warn",
                f"{loop.desired_kind} attitude not achieved: up to {ev['max_error_deg']:.1f} deg off "
                f"for {end - float(t[a]):.2f} s (threshold {_deg(limit):g} deg for "
                f"{config.tracking_min_s:g} s)",
                ev,
            )
        )
    return out


def loss_of_control(
    loop: AttitudeLoop,
    flying: BoolArray,
    broken: BoolArray,
    config: EventsConfig,
    angle_max_rad: float,
    angle_max_source: str,
) -> list[FlightEvent]:
    """Each departure of the achieved attitude from the commanded one (a vehicle may recover).

    A departure is a stretch of at least ``departure_min_s`` (flying, motors running) in which the
    error stays beyond ``departure_rad``, or the achieved pitch or roll is beyond the attitude limit
    plus a margin while its command stays inside the limit. The event starts where the error last
    rose through the warning threshold before the departure (the moment control was lost) and
    ends where the error settles back below the warning threshold for a second, else at the end.
    """
    t = loop.time_s
    err = np.nan_to_num(loop.error, nan=0.0)
    far = err > config.departure_rad
    beyond_limit = np.zeros(t.size, dtype=bool)
    past = angle_max_rad + config.beyond_limit_margin_rad
    for ach, des in ((loop.pitch, loop.pitch_des), (loop.roll, loop.roll_des)):
        with np.errstate(invalid="ignore"):
            beyond_limit |= (np.abs(ach) > past) & (np.abs(des) <= angle_max_rad)
    trigger = (far | beyond_limit) & flying
    out: list[FlightEvent] = []
    warn = err > config.tracking_warn_rad
    for dep in departures(t, trigger, warn, ~warn, broken, config.departure_min_s):
        a, b, start, settle = dep.first, dep.last, dep.start, dep.settle
        end = float(t[settle]) if settle is not None else float(t[-1])
        seg = slice(a, b + 1)
        _, ev = _peak(loop, a, b)
        why = "error beyond " + f"{_deg(config.departure_rad):g} deg"
        if beyond_limit[seg].any() and not far[seg].any():
            why = f"attitude beyond the {_deg(angle_max_rad):g} deg limit while commanded inside it"
        ev.update(
            {
                "departure_threshold_deg": _deg(config.departure_rad),
                "departure_min_s": config.departure_min_s,
                "angle_max_deg": _deg(angle_max_rad),
                "angle_max_source": angle_max_source,
                "beyond_limit_margin_deg": _deg(config.beyond_limit_margin_rad),
                "max_abs_pitch_deg": _deg(float(np.nanmax(np.abs(loop.pitch[start:])))),
                "max_abs_roll_deg": _deg(float(np.nanmax(np.abs(np.nan_to_num(loop.roll[start:]))))),
                "recovered": settle is not None,
                "compared_with": loop.desired_kind,
                "series": loop.series,
            }
        )
        out.append(
            FlightEvent(
                "loss_of_control",
                float(t[start]),
                end,
                "fail",
                f"control lost: the achieved attitude left the {loop.desired_kind} one ({why} for "
                f"{dep.run_s:.1f} s; up to {ev['max_error_deg']:.0f} deg off, pitch reached "
                f"{ev['max_abs_pitch_deg']:.0f} deg and roll {ev['max_abs_roll_deg']:.0f} deg)"
                + ("" if settle is not None else "; not recovered before the log ends"),
                ev,
            )
        )
    return out


#: An achieved attitude that moves less than this over a stretch (and a second either side) is
#: frozen: a stale estimate or a vehicle held on the ground, not one failing to follow. [rad]
FROZEN_RAD = math.radians(0.2)


def _frozen(loop: AttitudeLoop, a: int, b: int) -> bool:
    t = loop.time_s
    lo = int(np.searchsorted(t, t[a] - 1.0))
    hi = int(np.searchsorted(t, t[b] + 1.0, side="right"))
    for v in (loop.pitch[lo:hi], loop.roll[lo:hi]):
        v = v[np.isfinite(v)]
        if v.size and float(np.ptp(v)) > FROZEN_RAD:
            return False
    return True
