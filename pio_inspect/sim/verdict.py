"""The ``pio`` verdict of a simulated run and its summary numbers (defined in docs/simulation.md).

Definition
----------
The tracking error ``e = target - pitch`` is passed through a Butterworth band-pass over the PIO
band (default 1-10 rad/s, order 2 per edge, causal, :func:`scipy.signal.sosfilt`) and through
notches at the task's own sine frequencies (their tracking error is forced by the task, not an
oscillation of the loop). Two windows
of equal length ``m = final_fraction * n`` are taken at the end of the run: A just before the
final window B. Then

- ``amplitude_deg``: ``sqrt(2)`` times the RMS of the band-passed error in B (the amplitude of a
  sinusoid with that RMS), in degrees;
- ``growth_ratio``: RMS in B over RMS in A (> 1 growing, about 1 sustained, < 1 decaying);
- ``frequency_rad_s``: ``pi (c - 1) / (t_last - t_first)`` from the ``c`` zero crossings of the
  band-passed error in B (NaN with fewer than 3 crossings);
- ``rate_saturated_fraction``: the fraction of the run's steps on which the actuator's output rate
  was at its limit (``rate_saturated_fraction_final``: the same over B);
- ``pio``: ``amplitude_deg >= amplitude_threshold_deg`` and ``growth_ratio >= growth_threshold``
  (a sustained or growing oscillation in B), or the run diverged.

The kernel computes the statistics inline (:mod:`.kernel`); :func:`verdict_reference` computes
them from a stored error history with scipy, as the reference the tests compare against.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.signal

from parsers.record import FloatArray

from . import kernel as _k

__all__ = [
    "AMPLITUDE_FLOOR_DEG",
    "PIOVerdict",
    "VerdictOptions",
    "amplitude_text",
    "band_pass_sos",
    "verdict_from_stats",
    "verdict_reference",
    "verdict_windows",
]

#: An oscillation amplitude below this is the simulation's round-off (a replay that settled gives
#: 1e-13 deg), not an oscillation: it is written "none" with this floor. [deg]
AMPLITUDE_FLOOR_DEG = 1e-3


def amplitude_text(amplitude_deg: float) -> str:
    """``"0.812 deg"``, or ``"none (under 0.001 deg)"`` below :data:`AMPLITUDE_FLOOR_DEG`."""
    if amplitude_deg < AMPLITUDE_FLOOR_DEG:
        return f"none (under {AMPLITUDE_FLOOR_DEG:g} deg)"
    return f"{amplitude_deg:.3g} deg"


_RAD2DEG = 180.0 / math.pi


@dataclass(frozen=True)
class VerdictOptions:
    """How the ``pio`` verdict is decided (docs/simulation.md).

    Attributes
    ----------
    band_rad_s
        The PIO band of the band-pass. [rad/s]
    final_fraction
        Length of each of the two final windows as a fraction of the run (0 < f <= 0.5). [-]
    amplitude_threshold_deg
        Smallest final-window amplitude called a PIO. [deg]
    growth_threshold
        Smallest final/previous RMS ratio called sustained. [-]
    notch_rad_s
        Frequencies removed from the error by notch filters before the verdict: a tracking task's
        own sine frequencies, whose tracking error is forced, not an oscillation of the loop
        (:func:`~pio_inspect.sim.simulate` adds those of a configured sum-of-sines task). [rad/s]
    notch_q
        Quality factor of each notch (its -3 dB width is frequency / Q). [-]
    """

    band_rad_s: tuple[float, float] = (1.0, 10.0)
    final_fraction: float = 1.0 / 3.0
    amplitude_threshold_deg: float = 1.0
    growth_threshold: float = 0.8
    notch_rad_s: tuple[float, ...] = ()
    notch_q: float = 2.0

    def __post_init__(self) -> None:
        lo, hi = self.band_rad_s
        if not (0 < lo < hi):
            raise ValueError(f"VerdictOptions.band_rad_s must be 0 < low < high, got {self.band_rad_s}")
        if not (0 < self.final_fraction <= 0.5):
            raise ValueError(
                f"VerdictOptions.final_fraction must be in (0, 0.5], got {self.final_fraction}"
            )
        if not (self.amplitude_threshold_deg >= 0 and self.growth_threshold >= 0):
            raise ValueError("VerdictOptions thresholds must be >= 0")
        if not all(math.isfinite(w) and w > 0 for w in self.notch_rad_s) or not self.notch_q > 0:
            raise ValueError(
                f"VerdictOptions.notch_rad_s must be > 0 and notch_q > 0, got "
                f"{self.notch_rad_s} and {self.notch_q}"
            )


@dataclass(frozen=True)
class PIOVerdict:
    """Whether a run ends in a PIO, and the numbers behind the call (docs/simulation.md).

    Attributes
    ----------
    pio
        A sustained or growing band-passed tracking-error oscillation above the threshold in the
        final window (or a diverged run).
    amplitude_deg
        ``sqrt(2)`` x RMS of the band-passed error in the final window. [deg]
    growth_ratio
        RMS in the final window over RMS in the window before it. [-]
    rate_saturated_fraction
        Fraction of the run's steps with the actuator rate at its limit. [-]
    frequency_rad_s
        Oscillation frequency in the final window from zero crossings (NaN if too few). [rad/s]
    rate_saturated_fraction_final
        The same fraction over the final window only. [-]
    diverged
        The error exceeded 1000 rad and the run was stopped.
    """

    pio: bool
    amplitude_deg: float
    growth_ratio: float
    rate_saturated_fraction: float
    frequency_rad_s: float
    rate_saturated_fraction_final: float = 0.0
    diverged: bool = False

    def to_dict(self) -> dict[str, float | bool | None]:
        """The ``whatif --json`` fields (NaN and infinities become null when written)."""
        return {
            "pio": self.pio,
            "amplitude_deg": self.amplitude_deg,
            "growth_ratio": self.growth_ratio,
            "rate_saturated_fraction": self.rate_saturated_fraction,
            "rate_saturated_fraction_final": self.rate_saturated_fraction_final,
            "frequency_rad_s": self.frequency_rad_s,
            "diverged": self.diverged,
        }


def band_pass_sos(dt_s: float, options: VerdictOptions) -> FloatArray:
    """Second-order sections of the verdict's filter: a Butterworth band-pass (order 2 per
    edge) followed by one notch (:func:`scipy.signal.iirnotch`) per ``options.notch_rad_s``
    frequency inside the band's octave neighbourhood. (A fresh copy of a cached design.)"""
    return _band_pass_sos(dt_s, options).copy()


@lru_cache(maxsize=128)
def _band_pass_sos(dt_s: float, options: VerdictOptions) -> FloatArray:
    fs = 1.0 / dt_s
    lo, hi = (w / (2 * math.pi) for w in options.band_rad_s)
    hi = min(hi, 0.45 * fs)
    sections = [scipy.signal.butter(2, [lo, hi], btype="bandpass", fs=fs, output="sos")]
    for w in sorted(set(options.notch_rad_s)):
        f0 = w / (2 * math.pi)
        if lo / 2 <= f0 <= min(2 * hi, 0.45 * fs):
            b, a = scipy.signal.iirnotch(f0, options.notch_q, fs=fs)
            sections.append(scipy.signal.tf2sos(b, a))
    sos: FloatArray = np.ascontiguousarray(np.vstack(sections), dtype=float)
    return sos


def verdict_windows(n: int, options: VerdictOptions) -> tuple[int, int]:
    """Start indices ``(i_a, i_b)`` of windows A = [i_a, i_b) and B = [i_b, n)."""
    m = max(1, round(options.final_fraction * n))
    return max(0, n - 2 * m), n - m


def verdict_from_stats(
    stats: FloatArray, n: int, dt_s: float, i_a: int, i_b: int, options: VerdictOptions
) -> PIOVerdict:
    """Turn the kernel's statistics (``kernel.S_*`` layout) into a :class:`PIOVerdict`."""
    diverged = bool(stats[_k.S_DIVERGED])
    sat_frac = float(stats[_k.S_SAT]) / max(1, n - 1)
    sat_final = float(stats[_k.S_SATB]) / max(1, n - i_b)
    if diverged:
        inf = math.inf
        return PIOVerdict(True, inf, inf, sat_frac, math.nan, sat_final, True)
    ss_a, ss_b = float(stats[_k.S_SSA]), float(stats[_k.S_SSB])
    rms_b = math.sqrt(ss_b / max(1, n - i_b))
    rms_a = math.sqrt(ss_a / max(1, i_b - i_a))
    amplitude = math.sqrt(2.0) * rms_b * _RAD2DEG
    if rms_b == 0.0:
        growth = 0.0
    elif rms_a == 0.0:
        growth = math.inf
    else:
        growth = rms_b / rms_a
    c = int(stats[_k.S_NCROSS])
    if c >= 3 and stats[_k.S_LAST] > stats[_k.S_FIRST]:
        freq = math.pi * (c - 1) / ((stats[_k.S_LAST] - stats[_k.S_FIRST]) * dt_s)
    else:
        freq = math.nan
    pio = amplitude >= options.amplitude_threshold_deg and growth >= options.growth_threshold
    return PIOVerdict(bool(pio), amplitude, growth, sat_frac, float(freq), sat_final, False)


def verdict_reference(
    error_rad: FloatArray,
    rate_saturated: np.ndarray,
    dt_s: float,
    options: VerdictOptions | None = None,
) -> PIOVerdict:
    """The verdict computed from stored histories with :func:`scipy.signal.sosfilt` (reference)."""
    opts = options or VerdictOptions()
    n = error_rad.size
    i_a, i_b = verdict_windows(n, opts)
    bp = scipy.signal.sosfilt(band_pass_sos(dt_s, opts), error_rad)
    sat = np.asarray(rate_saturated, dtype=float)
    b = bp[i_b:]
    # a crossing at k: the sign changes from k-1 to k (zero counts as both sides), k > i_b
    prev, cur = b[:-1], b[1:]
    cross = np.flatnonzero(((cur > 0) & (prev <= 0)) | ((cur < 0) & (prev >= 0))) + 1 + i_b
    stats = np.zeros(_k.S_LEN)
    stats[_k.S_SSA] = float(np.sum(bp[i_a:i_b] ** 2))
    stats[_k.S_SSB] = float(np.sum(b**2))
    stats[_k.S_NCROSS] = cross.size
    stats[_k.S_FIRST] = cross[0] if cross.size else -1
    stats[_k.S_LAST] = cross[-1] if cross.size else -1
    stats[_k.S_SAT] = float(np.sum(sat))
    stats[_k.S_SATB] = float(np.sum(sat[i_b:]))
    return verdict_from_stats(stats, n, dt_s, i_a, i_b, opts)
