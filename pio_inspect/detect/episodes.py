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

from .config import DetectConfig
from .features import BoolArray, Features, FloatArray, circular_mean_deg
from .stick import stick_oscillation_rad, stick_threshold_rad

__all__ = [
    "CATEGORY_UNKNOWN",
    "Detection",
    "Episode",
    "EpisodeScreen",
    "Rejection",
    "build_episodes",
    "category_text",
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
        Oscillation frequency (median over the half-cycles inside). [rad/s]
    amplitude_deg
        Attitude oscillation amplitude: the 90th percentile of the band-passed attitude's
        instantaneous amplitude inside. [deg]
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

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s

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
        }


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
            freq = float(np.median(hc.frequency_rad_s[hsel]))
        else:
            freq = float(np.median([d.frequency_rad_s for d in group]))
        stick_osc = stick_oscillation_rad(t, features.stick, start, end, freq)
        why = _screen(start, end, freq, stick_osc, need, config)
        if why:
            rejected.append(Rejection(start, end, freq, why))
            continue
        amp = float(np.percentile(features.response_amplitude_rad[inside], 90))
        stick_amp = float(np.percentile(features.stick_amplitude_rad[inside], 90))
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
                frequency_rad_s=freq,
                amplitude_deg=math.degrees(amp),
                phase_deg=-lag,
                rate_saturated_fraction=frac,
                category=category,
                severity=_severity(amp, config),
                detectors=names,
                stick_amplitude_deg=math.degrees(stick_amp),
                stick_rate_rms_deg_s=math.degrees(float(np.mean(features.stick_rate_rms_rad_s[inside]))),
                stick_oscillation_deg=math.degrees(stick_osc),
            )
        )
    return EpisodeScreen(tuple(episodes), tuple(rejected))
