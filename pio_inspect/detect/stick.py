"""Does the stick itself oscillate at an episode's frequency? (A PIO without stick motion is not one.)

The detectors work on the band-passed stick, whose zero-phase filter rings for a few cycles on
either side of a stick movement: a held stick next to a manoeuvre can look like an oscillating one.
:func:`stick_oscillation_rad` therefore measures the *unfiltered* stick inside the episode only: a
least-squares sinusoid at the episode's frequency (with an offset and a linear trend, so that a
slow drift does not count), fitted in windows of two cycles stepped by one cycle, and returns the
median amplitude over the windows (a frequency that drifts a little over a long episode keeps
each window coherent). :func:`stick_noise_rad` estimates the stick's sample noise from its raw
samples, for the threshold (:func:`stick_threshold_rad`).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from ..order_stats import mean_1d, median_1d

FloatArray = npt.NDArray[np.float64]

__all__ = ["stick_noise_rad", "stick_oscillation_rad", "stick_threshold_rad"]

#: Length of one fit window and the step between windows, in cycles of the episode's frequency.
_WINDOW_CYCLES = 2.0
_STEP_CYCLES = 1.0


def stick_noise_rad(values: FloatArray) -> float:
    """Robust standard deviation of the stick's sample noise, from its raw samples. [rad]

    White noise of standard deviation ``s`` gives second differences of standard deviation
    ``s sqrt(6)``; a smooth pilot input sampled well above its frequency gives far smaller ones
    (``A (w dt)^2`` for a sine of amplitude ``A``), so the median absolute deviation of the second
    differences (times 1.4826, over ``sqrt(6)``) measures the noise and mostly ignores the pilot.
    A held or quantised stick gives 0. NaN with fewer than 8 finite samples. (A slow log whose
    stick oscillates near five samples a cycle throughout inflates it: hence the cap in
    :func:`stick_threshold_rad`.)
    """
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if x.size < 8:
        return math.nan
    d2 = np.diff(x, 2)
    mad = median_1d(np.abs(d2 - median_1d(d2)))
    return 1.4826 * mad / math.sqrt(6.0)


def stick_threshold_rad(
    full_scale_rad: float,
    noise_rad: float,
    min_fraction: float,
    noise_factor: float,
    max_fraction: float,
) -> float:
    """The stick oscillation an episode needs. [rad]

    ``noise_factor`` times the noise, but at least ``min_fraction`` and at most ``max_fraction``
    of the full scale (NaN noise: the floor).
    """
    floor = min_fraction * full_scale_rad
    if not math.isfinite(noise_rad):
        return floor
    return min(max(floor, noise_factor * noise_rad), max(floor, max_fraction * full_scale_rad))


def _sine_amplitude(t: FloatArray, x: FloatArray, w: float) -> float:
    tc = t - mean_1d(t)
    a = np.column_stack([np.ones_like(tc), tc, np.cos(w * tc), np.sin(w * tc)])
    coef, *_ = np.linalg.lstsq(a, x, rcond=None)
    return float(math.hypot(coef[2], coef[3]))


def stick_oscillation_rad(
    time_s: FloatArray, stick: FloatArray, start_s: float, end_s: float, frequency_rad_s: float
) -> float:
    """Amplitude of the unfiltered stick's oscillation at ``frequency_rad_s`` in [start, end]. [rad]

    Parameters
    ----------
    time_s, stick
        The stick (rad-equivalent) and its sample times. [s], [rad]
    start_s, end_s
        The episode. [s]
    frequency_rad_s
        The episode's frequency. [rad/s]

    Returns
    -------
    The median over windows of two cycles (stepped by one cycle; one window over the whole
    episode when it is shorter) of the least-squares sinusoid's amplitude, with an offset and a
    trend fitted alongside. NaN when fewer than 8 finite samples fall inside or the frequency is
    not positive.
    """
    if not (frequency_rad_s > 0 and math.isfinite(frequency_rad_s)):
        return math.nan
    ok = np.isfinite(stick) & np.isfinite(time_s) & (time_s >= start_s) & (time_s <= end_s)
    t = np.asarray(time_s[ok], dtype=float)
    x = np.asarray(stick[ok], dtype=float)
    if t.size < 8:
        return math.nan
    period = 2.0 * math.pi / frequency_rad_s
    win = _WINDOW_CYCLES * period
    span = float(t[-1] - t[0])
    if span <= win:
        return _sine_amplitude(t, x, frequency_rad_s)
    amps: list[float] = []
    a = float(t[0])
    while a + win <= float(t[-1]) + 1e-9:
        sel = (t >= a) & (t <= a + win)
        if np.count_nonzero(sel) >= 8:
            amps.append(_sine_amplitude(t[sel], x[sel], frequency_rad_s))
        a += _STEP_CYCLES * period
    if not amps:
        return _sine_amplitude(t, x, frequency_rad_s)
    return median_1d(amps)
