"""Detections from the detectors, merged into non-overlapping PIO episodes.

A :class:`Detection` is one detector's claim that an interval holds a PIO. :func:`merge_episodes`
joins detections (of any detector) whose intervals overlap or are closer than ``merge_gap_s``, then
measures each merged interval on the shared features: frequency, attitude amplitude, phase of the
attitude relative to the stick, rate-saturated fraction, category and severity. Two checks then
set a merged interval aside (:class:`Rejection`, with the reason): it must last at least
``min_cycles`` cycles of its frequency, and the unfiltered stick must oscillate at that frequency
inside it (:mod:`.stick`; a PIO without stick motion is not pilot-induced).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..order_stats import mean_1d, median_1d, quantile_1d
from .config import DetectConfig
from .features import BoolArray, Features, FloatArray, circular_mean_deg
from .stick import stick_oscillation_rad, stick_threshold_rad

__all__ = [
    "CATEGORY_UNKNOWN",
    "TRACK_POINTS",
    "Detection",
    "Episode",
    "EpisodeScreen",
    "Rejection",
    "build_episodes",
    "category_text",
    "episode_track",
    "merge_episodes",
]

Category = Literal["I", "II"]
Severity = Literal["mild", "moderate", "severe"]

#: An episode's category where it cannot be told (the actuator's rate saturation is unknown: no
#: surface signal), written so in ``analyse``'s text and in the report alike (JSON: null).
CATEGORY_UNKNOWN = "unknown"


def category_text(category: str | None) -> str:
    """``"I"``, ``"II"`` or :data:`CATEGORY_UNKNOWN`: the one wording of an episode's category."""
    return category or CATEGORY_UNKNOWN


@dataclass(frozen=True)
class Detection:
    """One detector's claim.

    Attributes
    ----------
    start_s, end_s
        Interval. [s]
    frequency_rad_s
        The detector's estimate of the oscillation frequency. [rad/s]
    detector
        ``"rover"`` or ``"scalogram"``.
    """

    start_s: float
    end_s: float
    frequency_rad_s: float
    detector: str


@dataclass(frozen=True)
class Episode:
    """A PIO episode.

    Attributes
    ----------
    start_s, end_s
        Bounds. [s]
    frequency_rad_s
        Oscillation frequency at the episode's peak: that of the cycles around the largest
        cycle of the ``track`` (the median over the half-cycles inside where there is no track).
        [rad/s]
    amplitude_deg
        Attitude oscillation amplitude at the same moment: the largest cycle's amplitude of the
        ``track`` (the 90th percentile of the band-passed attitude's instantaneous amplitude
        inside where there is no track). [deg]
    phase_deg
        Phase of the attitude relative to the stick (negative: lag; near -180 in a PIO). [deg]
    rate_saturated_fraction
        Fraction of the episode's time the actuator was rate-saturated; NaN when unknown. [-]
    category
        ``"II"`` when that fraction reaches the configured threshold, ``"I"`` when it does not,
        None when the saturation is unknown.
    severity
        ``"mild"``, ``"moderate"`` or ``"severe"`` by attitude amplitude (our thresholds, see
        :class:`DetectConfig`).
    detectors
        Which detectors fired inside, sorted.
    stick_amplitude_deg
        Stick-equivalent oscillation amplitude (90th percentile, as for the attitude). [deg]
    stick_rate_rms_deg_s
        Mean stick-rate RMS (aggression) inside. [deg/s]
    stick_oscillation_deg
        Amplitude of the unfiltered stick's oscillation at ``frequency_rad_s`` inside
        (:func:`.stick.stick_oscillation_rad`). [deg]
    mode
        The flight mode the episode falls in, where the log names modes (else None).
    notes
        Caveats, e.g. a mode in which the stick does not command the attitude.
    onset_frequency_rad_s
        Frequency of the episode's first cycle (NaN without a track). [rad/s]
    track
        The episode's evolution: at most :data:`TRACK_POINTS` ``(time_s, amplitude_deg,
        frequency_rad_s)`` points, one per cycle of the stick or per group of cycles. A
        Category II PIO's frequency falls as its amplitude grows. [s, deg, rad/s]
    median_frequency_rad_s
        Median over the half-cycles inside (what the screening used). [rad/s]
    amplitude_p90_deg
        The 90th percentile of the band-passed attitude's instantaneous amplitude over the whole
        episode. [deg]

    ``overall_amplitude_deg`` and ``overall_frequency_rad_s`` are the whole episode's measures
    (the what-if compares its replay, measured over the episode, with them).
    """

    start_s: float
    end_s: float
    frequency_rad_s: float
    amplitude_deg: float
    phase_deg: float
    rate_saturated_fraction: float
    category: Category | None
    severity: Severity
    detectors: tuple[str, ...]
    stick_amplitude_deg: float = math.nan
    stick_rate_rms_deg_s: float = math.nan
    stick_oscillation_deg: float = math.nan
    mode: str | None = None
    notes: tuple[str, ...] = ()
    onset_frequency_rad_s: float = math.nan
    track: tuple[tuple[float, float, float], ...] = ()
    median_frequency_rad_s: float = math.nan
    amplitude_p90_deg: float = math.nan

    @property
    def overall_amplitude_deg(self) -> float:
        """The whole episode's amplitude (90th percentile), else the peak's. [deg]"""
        return self.amplitude_p90_deg if math.isfinite(self.amplitude_p90_deg) else self.amplitude_deg

    @property
    def overall_frequency_rad_s(self) -> float:
        """The whole episode's frequency (median over its half-cycles), else the peak's. [rad/s]"""
        w = self.median_frequency_rad_s
        return w if math.isfinite(w) and w > 0 else self.frequency_rad_s

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s

    @property
    def frequency_drift(self) -> float | None:
        """Peak frequency over onset frequency minus one (negative: it fell); None without a track."""
        if not (math.isfinite(self.onset_frequency_rad_s) and self.onset_frequency_rad_s > 0):
            return None
        return self.frequency_rad_s / self.onset_frequency_rad_s - 1.0

    def to_dict(self) -> dict[str, object]:
        """The episode as in ``analyse --json`` (docs/json.md)."""
        sat = self.rate_saturated_fraction
        return {
            "start_s": round(self.start_s, 2),
            "end_s": round(self.end_s, 2),
            "frequency_rad_s": round(self.frequency_rad_s, 3),
            "amplitude_deg": round(self.amplitude_deg, 3),
            "phase_deg": round(self.phase_deg, 1),
            "rate_saturated_fraction": None if math.isnan(sat) else round(sat, 3),
            "category": self.category,
            "severity": self.severity,
            "detectors": list(self.detectors),
            "stick_amplitude_deg": round(self.stick_amplitude_deg, 3),
            "stick_rate_rms_deg_s": round(self.stick_rate_rms_deg_s, 2),
            "stick_oscillation_deg": round(self.stick_oscillation_deg, 3),
            "mode": self.mode,
            "notes": list(self.notes),
            "onset_frequency_rad_s": None
            if not math.isfinite(self.onset_frequency_rad_s)
            else round(self.onset_frequency_rad_s, 3),
            "median_frequency_rad_s": None
            if not math.isfinite(self.median_frequency_rad_s)
            else round(self.median_frequency_rad_s, 3),
            "amplitude_p90_deg": None
            if not math.isfinite(self.amplitude_p90_deg)
            else round(self.amplitude_p90_deg, 3),
            "track": [
                {"time_s": round(t, 2), "amplitude_deg": round(a, 3), "frequency_rad_s": round(w, 3)}
                for t, a, w in self.track
            ],
        }


#: Points of an episode's track at most (cycles are grouped evenly beyond it).
TRACK_POINTS = 12


def episode_track(
    hc_start_s: FloatArray,
    hc_end_s: FloatArray,
    hc_amplitude_rad: FloatArray,
    start_s: float,
    end_s: float,
) -> tuple[tuple[float, float, float], ...]:
    """``(time_s, amplitude_deg, frequency_rad_s)`` per cycle (two half-cycles) inside an episode.

    A cycle's frequency is 2 pi over its length, its amplitude the mean of its half-cycles'
    response amplitudes; more than :data:`TRACK_POINTS` cycles are grouped evenly (mean time and
    amplitude, frequency from the group's total length).
    """
    mid = 0.5 * (hc_start_s + hc_end_s)
    sel = np.flatnonzero((mid >= start_s) & (mid <= end_s) & np.isfinite(hc_amplitude_rad))
    n_cycles = sel.size // 2
    if n_cycles < 1:
        return ()
    a0 = hc_start_s[sel[0 : 2 * n_cycles : 2]]
    b1 = hc_end_s[sel[1 : 2 * n_cycles : 2]]
    amp = 0.5 * (
        hc_amplitude_rad[sel[0 : 2 * n_cycles : 2]] + hc_amplitude_rad[sel[1 : 2 * n_cycles : 2]]
    )
    groups = np.array_split(np.arange(n_cycles), min(n_cycles, TRACK_POINTS))
    out: list[tuple[float, float, float]] = []
    for g in groups:
        length = float(b1[g[-1]] - a0[g[0]])
        if length <= 0:
            continue
        t = float(0.5 * (a0[g[0]] + b1[g[-1]]))
        out.append((t, math.degrees(mean_1d(amp[g])), 2.0 * math.pi * g.size / length))
    return tuple(out)


@dataclass(frozen=True)
class Rejection:
    """A merged interval the detectors fired in that is not reported as an episode.

    Attributes
    ----------
    start_s, end_s
        Interval. [s]
    frequency_rad_s
        Its frequency. [rad/s]
    reason
        Why it was set aside (one sentence).
    """

    start_s: float
    end_s: float
    frequency_rad_s: float
    reason: str

    def to_dict(self) -> dict[str, object]:
        return {
            "start_s": round(self.start_s, 2),
            "end_s": round(self.end_s, 2),
            "frequency_rad_s": round(self.frequency_rad_s, 3),
            "reason": self.reason,
        }


@dataclass(frozen=True)
class EpisodeScreen:
    """Episodes kept and intervals set aside by :func:`build_episodes`."""

    episodes: tuple[Episode, ...]
    rejected: tuple[Rejection, ...]


def _groups(detections: list[Detection], gap_s: float) -> list[list[Detection]]:
    out: list[list[Detection]] = []
    end = -math.inf
    for d in sorted(detections, key=lambda d: (d.start_s, d.end_s)):
        if out and d.start_s <= end + gap_s:
            out[-1].append(d)
            end = max(end, d.end_s)
        else:
            out.append([d])
            end = d.end_s
    return out


def _severity(amplitude_rad: float, config: DetectConfig) -> Severity:
    if amplitude_rad >= config.severity_severe_rad:
        return "severe"
    if amplitude_rad >= config.severity_moderate_rad:
        return "moderate"
    return "mild"


def merge_episodes(
    detections: list[Detection],
    features: Features,
    config: DetectConfig,
    saturated_time_s: FloatArray | None = None,
    saturated: BoolArray | None = None,
) -> tuple[Episode, ...]:
    """The episodes of :func:`build_episodes` (the intervals set aside dropped)."""
    return build_episodes(detections, features, config, saturated_time_s, saturated).episodes


def _screen(
    start: float, end: float, freq: float, stick_osc: float, need: float, config: DetectConfig
) -> str:
    """Why a merged interval is not an episode ("" when it is one)."""
    if not stick_osc >= need:
        return (
            f"the stick does not oscillate at {freq:.2f} rad/s inside it "
            f"({math.degrees(stick_osc):.2f} deg against the {math.degrees(need):.2f} deg needed): "
            "without stick motion the oscillation is not pilot-induced"
        )
    cycles = (end - start) * freq / (2.0 * math.pi)
    if not cycles >= config.min_cycles:
        return (
            f"it lasts {end - start:.1f} s, {cycles:.2f} cycles at {freq:.2f} rad/s; a PIO is "
            f"sustained for at least {config.min_cycles:g} cycle{'' if config.min_cycles == 1 else 's'}"
        )
    return ""


def build_episodes(
    detections: list[Detection],
    features: Features,
    config: DetectConfig,
    saturated_time_s: FloatArray | None = None,
    saturated: BoolArray | None = None,
) -> EpisodeScreen:
    """Merge detections into episodes (sorted, never overlapping) and measure each one.

    Parameters
    ----------
    detections
        From any detectors.
    features
        The shared features the detections were made on.
    config
        ``merge_gap_s``, ``min_episode_s``, the category and severity thresholds.
    saturated_time_s, saturated
        Optional rate-saturation flags of the actuator (their own time base); without them the
        category is None and the saturated fraction NaN.

    Returns
    -------
    EpisodeScreen
        The episodes, and the merged intervals set aside: shorter than ``min_cycles`` cycles of
        their frequency, or with a stick that does not oscillate at it (below
        :func:`.stick.stick_threshold_rad` of the features' stick noise).
    """
    t = features.time_s
    hc = features.half_cycles
    need = stick_threshold_rad(
        config.stick_full_scale_rad,
        features.stick_noise_rad,
        config.stick_oscillation_min_fraction,
        config.stick_noise_factor,
        config.stick_oscillation_max_fraction,
    )
    episodes: list[Episode] = []
    rejected: list[Rejection] = []
    for group in _groups(detections, config.merge_gap_s):
        start = max(min(d.start_s for d in group), float(t[0]))
        end = min(max(d.end_s for d in group), float(t[-1]))
        inside = (t >= start) & (t <= end)
        if not np.any(inside):
            continue
        names = tuple(sorted({d.detector for d in group}))
        if end - start < config.min_episode_s and len(names) < 2:
            continue
        mid = 0.5 * (hc.start_s + hc.end_s)
        hsel = (mid >= start) & (mid <= end)
        if np.any(hsel):
            freq = median_1d(hc.frequency_rad_s[hsel])
        else:
            freq = median_1d([d.frequency_rad_s for d in group])
        stick_osc = stick_oscillation_rad(t, features.stick, start, end, freq)
        why = _screen(start, end, freq, stick_osc, need, config)
        if why:
            rejected.append(Rejection(start, end, freq, why))
            continue
        amp = quantile_1d(features.response_amplitude_rad[inside], 90 / 100)
        amp_p90 = amp
        track = episode_track(hc.start_s, hc.end_s, hc.response_amplitude_rad, start, end)
        onset = math.nan
        peak_freq = freq
        if len(track) >= 2:
            # the band-pass rings for about a period of its lower edge at the log's ends: the
            # peak is taken among the cycles beyond that where there are any
            settle = 2.0 * math.pi / features.filter_band_rad_s[0]
            steady = [float(t[0]) + settle <= tp <= float(t[-1]) - settle for tp, _, _ in track]
            cand = [
                a if ok or not any(steady) else -math.inf
                for (_, a, _), ok in zip(track, steady, strict=True)
            ]
            k = int(np.argmax(cand))
            amp = math.radians(track[k][1])
            near = [w for _, _, w in track[max(k - 1, 0) : k + 2]]
            peak_freq = median_1d(near)
            onset = track[0][2]
        stick_amp = quantile_1d(features.stick_amplitude_rad[inside], 90 / 100)
        lag = circular_mean_deg(features.lag_deg[inside], weights=features.stick_amplitude_rad[inside])
        frac = math.nan
        category: Category | None = None
        if saturated_time_s is not None and saturated is not None and saturated.size:
            ssel = (saturated_time_s >= start) & (saturated_time_s <= end)
            if np.any(ssel):
                frac = float(np.mean(saturated[ssel]))
                category = "II" if frac >= config.category_ii_saturated_fraction else "I"
        episodes.append(
            Episode(
                start_s=start,
                end_s=end,
                frequency_rad_s=peak_freq,
                amplitude_deg=math.degrees(amp),
                phase_deg=-lag,
                rate_saturated_fraction=frac,
                category=category,
                severity=_severity(amp, config),
                detectors=names,
                stick_amplitude_deg=math.degrees(stick_amp),
                stick_rate_rms_deg_s=math.degrees(mean_1d(features.stick_rate_rms_rad_s[inside])),
                stick_oscillation_deg=math.degrees(stick_osc),
                onset_frequency_rad_s=onset,
                track=track,
                median_frequency_rad_s=freq,
                amplitude_p90_deg=math.degrees(amp_p90),
            )
        )
    return EpisodeScreen(tuple(episodes), tuple(rejected))
