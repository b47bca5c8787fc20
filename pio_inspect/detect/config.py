"""Thresholds of the PIO detectors, in one frozen, documented configuration.

None of these numbers is a published value. ROVER's original thresholds (Mitchell & Hoh, 2000) could
not be retrieved, and the scalogram metric (Klyde et al., 2020) publishes no boundary; every default
below was chosen by us on the *calibration* half of our simulated benchmark
(``benchmarks/eval_detection.py``, see ``docs/detection.md``) and checked on the held-out half.

Units: attitude thresholds are in radians (the analysis is SI inside); the stick thresholds are in
radians of stick-equivalent deflection. A normalised stick (unit ``"1"``, [-1, 1]) is converted with
``stick_full_scale_rad`` (the deflection that ``1.0`` stands for) before any threshold applies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = ["DetectConfig", "RoverConfig", "ScalogramConfig"]

_DEG = math.pi / 180.0


@dataclass(frozen=True)
class RoverConfig:
    """The half-cycle rule detector (ROVER style).

    Attributes
    ----------
    stick_amplitude_min_rad
        Peak of the band-passed stick within a half-cycle must reach this. [rad]
    response_amplitude_min_rad
        Mean envelope of the band-passed attitude within the half-cycle must reach this. [rad]
    phase_lag_min_deg, phase_lag_max_deg
        The attitude must lag the stick by an angle in this range (a PIO sits near 180 deg). [deg]
    min_half_cycles
        Consecutive passing half-cycles needed before a detection is declared. [-]
    max_period_ratio
        Two neighbouring half-cycles may differ in length by at most this factor (a PIO is a
        near-sinusoid; a multi-sine tracking task is not). [-]
    """

    stick_amplitude_min_rad: float = 0.5 * _DEG
    response_amplitude_min_rad: float = 1.5 * _DEG
    phase_lag_min_deg: float = 100.0
    phase_lag_max_deg: float = 250.0
    min_half_cycles: int = 6
    max_period_ratio: float = 1.6


@dataclass(frozen=True)
class ScalogramConfig:
    """The time-frequency detector (sliding DFT of stick and attitude).

    Attributes
    ----------
    window_s
        Length of the sliding (Hann) window. [s]
    hop_s
        Step between windows. [s]
    stick_amplitude_min_rad
        Sinusoid-equivalent stick amplitude at the peak-power frequency. [rad]
    response_amplitude_min_rad
        Sinusoid-equivalent attitude amplitude at that frequency. [rad]
    phase_lag_min_deg, phase_lag_max_deg
        Range of the attitude's lag behind the stick at that frequency. [deg]
    peak_fraction_min
        The peak (within one native DFT bin, 1/window_s, either side) must hold at least this fraction of the stick's power
        in the band (a narrow-band oscillation, not a broadband task). [-]
    min_frames
        Consecutive passing windows needed for a detection. [-]
    """

    window_s: float = 8.0
    hop_s: float = 0.5
    stick_amplitude_min_rad: float = 0.4 * _DEG
    response_amplitude_min_rad: float = 2.0 * _DEG
    phase_lag_min_deg: float = 100.0
    phase_lag_max_deg: float = 250.0
    peak_fraction_min: float = 0.8
    min_frames: int = 4


@dataclass(frozen=True)
class DetectConfig:
    """Everything the detectors and the episode builder need.

    Attributes
    ----------
    band_rad_s
        The PIO band: 0.5-10 rad/s. The literature's band is roughly 1-10 rad/s
        (docs/sources.md); it is widened down to 0.5 rad/s, where large aircraft and
        rate-limited limit cycles of light aircraft oscillate, and which stays above the phugoid
        of every JSBSim aircraft measured (0.06-0.34 rad/s, docs/detection.md). [rad/s]
    low_channel_below_rad_s
        The band is examined in two channels, each with its own band-pass filter (the band's
        part widened by ``filter_margin``) and scalogram window: from this frequency up as the
        1-10 rad/s band always was, and below it (0.5-1 rad/s) in a channel of its own whose
        scalogram window is ``window_s`` times this frequency over the band's lower edge (16 s),
        so that it holds as many cycles of its lowest frequency as the 8 s window does at
        1 rad/s. One filter over 0.33-15 rad/s would ring for about 20 s at each end of a log
        and after every change, costing the faster oscillations the accuracy they have in their
        own channel (docs/detection.md, "The band"). A low-channel episode needs every detector
        that ran (the scalogram's narrow-band test has little to tell in one octave); where it
        overlaps upper-channel episodes it replaces them when they lie below this frequency or
        are shorter together, else they stand. [rad/s]
    short_log_low_rad_s
        A log too short for three cycles at the band's lower edge is analysed from the lowest
        frequency it holds three cycles of (the band's lower edge is raised, and the result says
        so); a log shorter than three cycles at this frequency (19 s), or at the band's lower edge
        where that is higher, is refused. [rad/s]
    grid_rate_hz
        Rate of the common grid the signals are resampled onto (never above the log's own). [Hz]
    min_samples_per_cycle
        The band's upper edge is lowered to ``2 pi fs / min_samples_per_cycle`` when the log is too
        slow; if that falls below the lower edge, detection is refused as unsupported. [-]
    filter_margin
        The band-pass filter reaches this factor beyond each edge of the band, so that an
        oscillation near an edge keeps its frequency and amplitude. [-]
    task_ratio_max
        Where the tracking target is logged: an oscillation whose band-passed target amplitude
        reaches this fraction of the attitude's is the task being tracked, not a PIO. [-]
    task_line_tolerance, task_line_gain_max
        Where the target is logged, an oscillation within ``task_line_tolerance`` (relative, at
        least the spectrum's resolution) of one of the target's spectral lines, whose attitude
        amplitude is at most ``task_line_gain_max`` times that line's, is the task's forced
        response (tracking), not a PIO. A PIO at a target line is still found when it grows past
        that gain (docs/detection.md, "Forced or self-excited"). [-]
    stick_full_scale_rad
        Deflection that a normalised stick value of 1.0 stands for. [rad]
    merge_gap_s
        Detections closer than this merge into one episode. [s]
    min_episode_s
        An episode shorter than this is dropped unless both detectors fired in it. [s]
    min_cycles
        An episode must last at least this many cycles of its own frequency (a PIO is sustained
        for more than about a cycle; one cycle at 1.5 rad/s is 4.2 s). The interval is the
        detectors' (for the scalogram the span of its windows' centres, shorter than the
        oscillation its 8 s windows saw): 1.5 cycles dropped real PIOs in the benchmark. [-]
    stick_oscillation_min_fraction, stick_oscillation_max_fraction, stick_noise_factor
        The unfiltered stick must oscillate at the episode's frequency, inside the episode
        (:func:`pio_inspect.detect.stick.stick_oscillation_rad`), with at least
        ``stick_noise_factor`` times its sample noise, bounded to between these two fractions of
        ``stick_full_scale_rad`` (defaults: 2% and 5% of travel, 0.2-0.5 deg at 10 deg; the floor is
        ten 1-us steps of a 1000-2000 us PWM channel, the cap is the ROVER stick threshold). [-]
    category_ii_saturated_fraction
        An episode whose actuator is rate-saturated at least this fraction of its time is
        Category II. [-]
    severity_moderate_rad, severity_severe_rad
        Attitude amplitude from which an episode is "moderate" / "severe" (below: "mild"). [rad]
    rover, scalogram
        The two detectors' own thresholds.
    """

    band_rad_s: tuple[float, float] = (0.5, 10.0)
    low_channel_below_rad_s: float = 1.0
    short_log_low_rad_s: float = 1.0
    grid_rate_hz: float = 50.0
    min_samples_per_cycle: float = 5.0
    filter_margin: float = 1.5
    task_ratio_max: float = 0.5
    task_line_tolerance: float = 0.1
    task_line_gain_max: float = 3.0
    stick_full_scale_rad: float = 10.0 * _DEG
    merge_gap_s: float = 3.0
    min_episode_s: float = 0.0
    min_cycles: float = 1.0
    stick_oscillation_min_fraction: float = 0.02
    stick_oscillation_max_fraction: float = 0.05
    stick_noise_factor: float = 2.0
    category_ii_saturated_fraction: float = 0.1
    severity_moderate_rad: float = 3.0 * _DEG
    severity_severe_rad: float = 10.0 * _DEG
    rover: RoverConfig = field(default_factory=RoverConfig)
    scalogram: ScalogramConfig = field(default_factory=ScalogramConfig)

    def __post_init__(self) -> None:
        lo, hi = self.band_rad_s
        if not 0 < lo < hi:
            raise ValueError(f"band_rad_s must be 0 < low < high, got {self.band_rad_s!r}")
        if self.grid_rate_hz <= 0:
            raise ValueError(f"grid_rate_hz must be positive, got {self.grid_rate_hz!r}")
        if not self.low_channel_below_rad_s > 0:
            raise ValueError(
                f"low_channel_below_rad_s must be positive, got {self.low_channel_below_rad_s!r}"
            )
        if not self.short_log_low_rad_s > 0:
            raise ValueError(f"short_log_low_rad_s must be positive, got {self.short_log_low_rad_s!r}")
        if self.rover.min_half_cycles < 1 or self.scalogram.min_frames < 1:
            raise ValueError("min_half_cycles and min_frames must be at least 1")

    def channels(self) -> tuple[tuple[float, float], ...]:
        """The band's channels [rad/s], the upper one first (``low_channel_below_rad_s``)."""
        lo, hi = self.band_rad_s
        split = self.low_channel_below_rad_s
        if not lo < split < hi:
            return (self.band_rad_s,)
        return ((split, hi), (lo, split))

    def scalogram_window_s(self, band_rad_s: tuple[float, float]) -> float:
        """The scalogram's window for a channel whose band is ``band_rad_s``. [s]"""
        return self.scalogram.window_s * max(1.0, self.low_channel_below_rad_s / band_rad_s[0])
