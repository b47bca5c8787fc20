"""Detection on a :class:`parsers.LogRecord`: pick the axis's signals, convert units, run :func:`detect`.

The stick may be normalised (unit ``"1"``, converted with ``DetectConfig.stick_full_scale_rad``) or
a deflection in rad. Its sign matters (the detectors test the attitude's lag behind the stick): it
is taken from the caller (an identified vehicle model's DC gain) or estimated from the sign of the
correlation between the low-passed stick and the attitude's rate, the way a stick normally commands
the vehicle (a vote of 20 s segments, so that a diverging PIO counts by its duration, not by its
energy); where neither tells, positive stick is taken to raise the attitude and a note says so.
The attitude is unwrapped (a roll through +-180 deg is one motion, not a jump). Where the log
names its flight modes, each episode carries the mode it falls in and, where the stick does not
command the attitude there, a caveat (:mod:`.modes`).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import numpy as np
from scipy import signal as sps

from parsers import LogRecord, Signal

from .config import DetectConfig
from .detector import DetectionResult, detect
from .episodes import Episode
from .features import BoolArray, FloatArray, SampledSignal
from .modes import mode_at, mode_caveat

__all__ = ["detect_in_record", "estimate_stick_sign"]

_SIGN_RATE_HZ = 20.0
_SIGN_CORNER_RAD_S = 1.0
_SIGN_MIN_CORRELATION = 0.1
_SIGN_EDGE_S = 5.0
_SIGN_SEGMENT_S = 20.0


def _window(
    sig: Signal, start_s: float | None, end_s: float | None, unwrap: bool = False
) -> SampledSignal:
    t = sig.time_s
    if start_s is None and end_s is None:  # the whole signal (a copy, as a mask would give)
        t_kept, v = np.array(t, dtype=float), np.array(sig.values, dtype=float)
    else:
        keep = np.ones(t.size, dtype=bool)
        if start_s is not None:
            keep &= t >= start_s
        if end_s is not None:
            keep &= t <= end_s
        t_kept, v = np.asarray(t[keep], dtype=float), np.asarray(sig.values[keep], dtype=float)
    if unwrap:
        ok = np.isfinite(v)
        v[ok] = np.unwrap(v[ok])
    return SampledSignal(t_kept, v)


def estimate_stick_sign(stick: SampledSignal, attitude: SampledSignal) -> float | None:
    """+1 or -1 from a vote of segments' correlations of the low-passed stick and attitude rate.

    Both are resampled to 20 Hz and low-passed at 1 rad/s (below the PIO band, where the stick
    commands the vehicle's rate without the loop's lag). The filter's edge transients (5 s at each
    end, a quarter of a shorter log) are left out: a log that ends in the middle of a large swing
    turns that swing into a low-frequency step there, and it would outweigh all the calm flight.
    The rest is cut into equal segments of at least 20 s (one for a shorter log); each segment
    whose correlation is 0.1 or more in magnitude votes with its sign, so that a diverging
    oscillation, whose leak through the low-pass can read the wrong sense, counts by its duration
    and not by its energy. A tie, or no segment that tells, gives None.

    Parameters
    ----------
    stick, attitude
        The stick (any unit; its sign is what is read) and the attitude. [rad]

    Returns
    -------
    float or None
        +1 where positive stick raises the attitude, -1 where it lowers it, None where the log
        does not tell (shorter than 10 s, too few finite samples, no correlation, a tied vote).
    """
    if stick.time_s.size < 8 or attitude.time_s.size < 8:
        return None
    t0 = max(stick.time_s[0], attitude.time_s[0])
    t1 = min(stick.time_s[-1], attitude.time_s[-1])
    if t1 - t0 < 10.0:
        return None
    grid = np.arange(t0, t1, 1.0 / _SIGN_RATE_HZ)
    ok_s = np.isfinite(stick.values)
    ok_a = np.isfinite(attitude.values)
    if np.count_nonzero(ok_s) < 8 or np.count_nonzero(ok_a) < 8:
        return None
    x = np.interp(grid, stick.time_s[ok_s], stick.values[ok_s])
    y = np.gradient(np.unwrap(np.interp(grid, attitude.time_s[ok_a], attitude.values[ok_a])), grid)
    sos = sps.butter(2, _SIGN_CORNER_RAD_S / (2 * math.pi), fs=_SIGN_RATE_HZ, output="sos")
    edge = round(min(_SIGN_EDGE_S, 0.25 * (t1 - t0)) * _SIGN_RATE_HZ)
    xf = sps.sosfiltfilt(sos, x - x.mean())[edge : grid.size - edge]
    yf = sps.sosfiltfilt(sos, y - y.mean())[edge : grid.size - edge]
    n = max(1, int(xf.size // round(_SIGN_SEGMENT_S * _SIGN_RATE_HZ)))
    bounds = np.linspace(0, xf.size, n + 1).astype(int)
    vote = 0
    for a, b in itertools.pairwise(int(i) for i in bounds):
        xs = xf[a:b] - np.mean(xf[a:b])
        ys = yf[a:b] - np.mean(yf[a:b])
        den = float(np.std(xs) * np.std(ys))
        if den == 0.0:
            continue
        c = float(np.mean(xs * ys)) / den
        if abs(c) >= _SIGN_MIN_CORRELATION:
            vote += 1 if c > 0 else -1
    if vote == 0:
        return None
    return 1.0 if vote > 0 else -1.0


def _saturation_flags(
    intervals_s: tuple[tuple[float, float], ...], start: float, end: float
) -> tuple[FloatArray, BoolArray]:
    t = np.arange(start, end, 0.02)
    flags = np.zeros(t.size, dtype=bool)
    for a, b in intervals_s:
        flags |= (t >= a) & (t <= b)
    return t, flags


def detect_in_record(
    record: LogRecord,
    *,
    axis: str = "pitch",
    config: DetectConfig | None = None,
    start_s: float | None = None,
    end_s: float | None = None,
    saturation_intervals_s: tuple[tuple[float, float], ...] | None = None,
    stick_sign: float | None = None,
) -> DetectionResult:
    """Run the detectors on one axis of a log.

    Parameters
    ----------
    record
        The log.
    axis
        ``"pitch"`` or ``"roll"``: uses ``stick_<axis>``, ``<axis>`` and, where logged,
        ``<axis>_target``.
    config
        Thresholds; defaults when None.
    start_s, end_s
        Analysis window. [s]
    saturation_intervals_s
        Rate-saturated intervals of the actuator (from the saturation analysis), for the
        episodes' category; None when unknown.
    stick_sign
        +1 or -1 when known (positive stick raises the attitude: +1); estimated when None.
    """
    cfg = DetectConfig() if config is None else config
    stick_sig = record.signals.get(f"stick_{axis}")
    att_sig = record.signals.get(axis)
    missing = [name for name, s in ((f"stick_{axis}", stick_sig), (axis, att_sig)) if s is None]
    if stick_sig is None or att_sig is None:
        return DetectionResult(
            supported=False,
            reason=f"the log has no {' and no '.join(missing)} signal (a --map file can name it)",
        )
    stick = _window(stick_sig, start_s, end_s)
    att = _window(att_sig, start_s, end_s, unwrap=True)
    if stick_sig.unit == "1":
        stick = replace(stick, values=stick.values * cfg.stick_full_scale_rad)
    finite = stick.values[np.isfinite(stick.values)]
    if finite.size < 4:
        return DetectionResult(
            supported=False,
            reason=(
                f"{stick_sig.name} holds {finite.size} valid sample(s) of {stick.values.size} in "
                "the window (its values are missing or marked unused: no stick was recorded)"
            ),
            source_rate_hz=min(stick.rate_hz, att.rate_hz),
        )
    if float(np.ptp(finite)) < 1e-3 * cfg.stick_full_scale_rad:
        return DetectionResult(
            supported=False,
            reason=f"{stick_sig.name} never moves in the window (no pilot activity to examine)",
            source_rate_hz=min(stick.rate_hz, att.rate_hz),
        )
    note = ""
    sign = stick_sign
    if sign is None:
        sign = estimate_stick_sign(stick, att)
        if sign is None:
            sign = 1.0
            note = (
                "the stick's sense could not be told from the log; positive stick is taken to "
                "raise the attitude"
            )
    if sign < 0:
        stick = replace(stick, values=-stick.values)
    target_sig = record.signals.get(f"{axis}_target")
    target = None if target_sig is None else _window(target_sig, start_s, end_s)
    sat_t: FloatArray | None = None
    sat: BoolArray | None = None
    if saturation_intervals_s is not None and att.time_s.size:
        sat_t, sat = _saturation_flags(
            saturation_intervals_s, float(att.time_s[0]), float(att.time_s[-1])
        )
    result = detect(stick, att, cfg, target=target, saturated_time_s=sat_t, saturated=sat)
    reason = "; ".join(r for r in (result.reason, note if result.supported else "") if r)
    episodes = tuple(_with_mode(e, record, axis) for e in result.episodes)
    return replace(result, reason=reason, stick_sign=1.0 if sign > 0 else -1.0, episodes=episodes)


def _with_mode(episode: Episode, record: LogRecord, axis: str) -> Episode:
    mode = mode_at(record.events, episode.start_s, episode.end_s)
    caveat = mode_caveat(mode, axis)
    return replace(episode, mode=mode, notes=(*episode.notes, caveat) if caveat else episode.notes)
