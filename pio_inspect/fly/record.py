"""A flown session as a log (:class:`~parsers.writers.FlightHistory`) and as its truth document.

The log holds the canonical signals of the flown axis: the stick, the attitude, its rate and target,
the actuator command and the surface. Stick, command and surface are normalised by the aircraft's
full nose-up (right-roll) deflection (``full_scale_deg`` in the truth), positive nose up (right
roll); the surface and command are deflections from the trim surface.

The truth document (JSON-ready) says what was flown and what happened: the aircraft, condition and
trim, the pilot, remnant, schedule, task, actuator and PCD, the scaling, where the actuator was rate
saturated, the oscillation in the high-gain window and over the whole session, and why the session
stopped early when it did.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.signal

from parsers.record import FloatArray
from parsers.writers import FlightHistory

from ..sim.verdict import VerdictOptions, band_pass_sos, verdict_reference
from .session import FlownSession

__all__ = [
    "TRUTH_BAND_RAD_S",
    "Oscillation",
    "history",
    "oscillation",
    "saturated_intervals",
    "truth",
]

_DEG = 180.0 / math.pi
_KT = 1852.0 / 3600.0
_FT = 0.3048
#: The band of the truth's oscillation measures (the detector's band, docs/detection.md). [rad/s]
TRUTH_BAND_RAD_S = (0.5, 10.0)


@dataclass(frozen=True)
class Oscillation:
    """The band-passed tracking error over one window (the truth's measure of an oscillation).

    Attributes
    ----------
    window_s
        The window. [s]
    amplitude_deg
        ``sqrt(2)`` x RMS of the band-passed error (task frequencies notched out). [deg]
    frequency_rad_s
        From its zero crossings (NaN with fewer than 3). [rad/s]
    rate_saturated_fraction
        Fraction of the window's steps at the actuator rate limit. [-]
    """

    window_s: tuple[float, float]
    amplitude_deg: float
    frequency_rad_s: float
    rate_saturated_fraction: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "window_s": [round(self.window_s[0], 3), round(self.window_s[1], 3)],
            "amplitude_deg": self.amplitude_deg,
            "frequency_rad_s": None if math.isnan(self.frequency_rad_s) else self.frequency_rad_s,
            "rate_saturated_fraction": self.rate_saturated_fraction,
        }


def _options(session: FlownSession) -> VerdictOptions:
    task = session.spec.task
    notches = task.frequencies_rad_s if task.kind == "sines" else ()
    return VerdictOptions(band_rad_s=TRUTH_BAND_RAD_S, notch_rad_s=tuple(notches))


def oscillation(session: FlownSession, start_s: float, end_s: float) -> Oscillation:
    """The band-passed error of ``session`` over ``[start_s, end_s]`` (filtered from the start)."""
    dt = session.spec.dt_s
    bp = scipy.signal.sosfilt(band_pass_sos(dt, _options(session)), session.error_rad)
    t = session.time_s
    sel = (t >= start_s) & (t <= end_s)
    seg = bp[sel]
    if seg.size < 3:
        return Oscillation((start_s, end_s), math.nan, math.nan, math.nan)
    amp = math.sqrt(2.0) * float(np.sqrt(np.mean(seg**2))) * _DEG
    cross = np.flatnonzero(np.diff(np.signbit(seg)))
    freq = math.pi * (cross.size - 1) / ((cross[-1] - cross[0]) * dt) if cross.size >= 3 else math.nan
    sat = float(np.mean(session.rate_saturated[sel]))
    return Oscillation((float(t[sel][0]), float(t[sel][-1])), amp, float(freq), sat)


def high_gain_window(session: FlownSession) -> tuple[float, float] | None:
    """Where the gain schedule holds its largest factor (above 1), or None without one. [s]"""
    sched = session.spec.gain_schedule
    if sched is None or max(sched.kp_factor) <= 1.0:
        return None
    top = max(sched.kp_factor)
    times = [t for t, f in zip(sched.times_s, sched.kp_factor, strict=True) if f == top]
    end = session.time_s[-1] if times[-1] == sched.times_s[-1] else times[-1]
    return float(times[0]), float(min(end, session.time_s[-1]))


def saturated_intervals(session: FlownSession, min_gap_s: float = 1.0) -> list[list[float]]:
    """Intervals where the actuator rate was at its limit (gaps under ``min_gap_s`` merged). [s]"""
    t = session.time_s[session.rate_saturated]
    if t.size == 0:
        return []
    breaks = np.flatnonzero(np.diff(t) > min_gap_s)
    starts = np.concatenate([[t[0]], t[breaks + 1]])
    ends = np.concatenate([t[breaks], [t[-1]]])
    return [[round(float(a), 3), round(float(b), 3)] for a, b in zip(starts, ends, strict=True)]


def history(session: FlownSession) -> FlightHistory:
    """The session as canonical signals (see the module docstring)."""
    fs = session.full_scale_rad
    if session.spec.axis == "pitch":
        names = ("stick_pitch", "pitch", "pitch_rate", "pitch_target", "elevator_cmd", "elevator")
    else:
        names = ("stick_roll", "roll", "roll_rate", "roll_target", "aileron_cmd", "aileron")
    values: tuple[FloatArray, ...] = (
        session.stick,
        session.attitude_rad,
        session.rate_rad_s,
        session.target_rad,
        session.command_rad / fs,
        session.surface_rad / fs,
    )
    signals = dict(zip(names, values, strict=True))
    # JSBSim's calibrated airspeed (the criteria's nz needs an airspeed: docs/pio-criteria.md)
    signals["airspeed"] = session.airspeed_m_s
    spec = session.spec
    texts: list[tuple[float, str]] = [
        (0.0, f"pio-inspect fly {spec.aircraft} {spec.axis}, stick full scale {fs * _DEG:.1f} deg")
    ]
    window = high_gain_window(session)
    if window is not None:
        texts.append((window[0], "pilot gain high"))
    if session.stop is not None:
        texts.append((session.stop.time_s, session.stop.text[:50]))
    return FlightHistory(
        time_s=session.time_s,
        signals=signals,
        texts=tuple(texts),
    )


def truth(session: FlownSession) -> dict[str, Any]:
    """The truth document of ``session`` (JSON-ready; see the module docstring)."""
    spec = session.spec
    p = spec.pilot
    act = spec.actuator
    fs = session.full_scale_rad
    rate = act.rate_limit_rad_s
    sched = spec.gain_schedule
    task = spec.task
    window = high_gain_window(session)
    stop = session.stop
    opts = _options(session)
    verdict = verdict_reference(session.error_rad, session.rate_saturated, spec.dt_s, opts)
    return {
        "generator": "pio-inspect fly (JSBSim)",
        "aircraft": spec.aircraft,
        "axis": spec.axis,
        "condition": {
            "speed_kt": spec.condition.speed_m_s / _KT,
            "altitude_ft": spec.condition.altitude_m / _FT,
            "trimmed": session.trimmed,
            "start_attitude_deg": float(session.attitude_rad[0]) * _DEG,
            "trim_surface_deg": session.trim_surface_rad * _DEG,
        },
        "simulation_step_s": spec.dt_s,
        "log_rate_hz": 1.0 / spec.dt_s,
        "requested_duration_s": task.duration_s,
        "duration_s": float(session.time_s[-1]),
        "stopped": None
        if stop is None
        else {
            "reason": stop.reason,
            "time_s": stop.time_s,
            "attitude_deg": stop.attitude_rad * _DEG,
            "attitude_limit_deg": spec.attitude_limit_rad * _DEG,
            "text": stop.text,
        },
        "full_scale_deg": fs * _DEG,
        "full_negative_deg": session.full_negative_rad * _DEG,
        "sign": "positive stick, surface and attitude = nose up (pitch) or right roll (roll); "
        "surface and command are deflections from the trim surface",
        "actuator": {
            "time_constant_s": act.time_constant_s,
            "rate_limit_deg_s": None if rate is None else rate * _DEG,
            "rate_limit_normalised_per_s": None if rate is None else rate / fs,
            "position_limit_deg": None
            if act.position_limit_rad is None
            else act.position_limit_rad * _DEG,
        },
        "pilot": {"kp": p.kp, "tl_s": p.tl_s, "ti_s": p.ti_s, "tau_s": p.tau_s, "kp_unit": "rad/rad"},
        "kp_schedule": None
        if sched is None
        else {"times_s": list(sched.times_s), "kp": [p.kp * f for f in sched.kp_factor]},
        "remnant": None
        if spec.remnant is None
        else {
            "std_deg": spec.remnant.std_rad * _DEG,
            "bandwidth_rad_s": spec.remnant.bandwidth_rad_s,
            "seed": spec.remnant.seed,
        },
        "pcd": None
        if spec.pcd is None
        else {"t1_s": spec.pcd.t1_s, "t2_s": spec.pcd.t2_s, "k": spec.pcd.k},
        "compensator": None
        if spec.corrector is None
        else {
            "name": spec.corrector.name,
            "label": spec.corrector.label,
            "params": spec.corrector.params(),
        },
        "target": {"kind": "step", "amplitude_deg": task.amplitude_rad * _DEG}
        if task.kind == "step"
        else {
            "kind": "sines",
            "amplitudes_deg": [a * _DEG for a in task.amplitudes_rad],
            "frequencies_rad_s": list(task.frequencies_rad_s),
        },
        "stick_at_travel_fraction": float(np.mean(np.abs(session.stick) >= 1.0)),
        "rate_saturated_fraction": float(np.mean(session.rate_saturated)),
        "rate_saturated_intervals_s": saturated_intervals(session),
        "truth_band_rad_s": list(TRUTH_BAND_RAD_S),
        "high_gain": None
        if window is None
        else oscillation(session, window[0] + 0.25 * (window[1] - window[0]), window[1]).to_dict(),
        "calm": None
        if window is None or window[0] <= 20.0
        else oscillation(session, 10.0, window[0]).to_dict(),
        "verdict": verdict.to_dict(),
    }
