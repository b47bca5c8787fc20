"""The one entry point behind which both detectors run: :func:`detect`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .config import DetectConfig
from .episodes import Detection, Episode, EpisodeScreen, Rejection, build_episodes
from .features import BoolArray, Features, FloatArray, SampledSignal, SharedInputs, channel_features
from .rover import rover_detect
from .scalogram import Scalogram, scalogram_detect

__all__ = ["DETECTORS", "DetectionResult", "detect", "detect_on_features", "short_data_note"]

#: Detector names, in the order they run.
DETECTORS: tuple[str, ...] = ("rover", "scalogram")


@dataclass(frozen=True)
class DetectionResult:
    """What the detectors found.

    Attributes
    ----------
    supported
        False when the data cannot support detection (see ``reason``); then nothing was run.
    reason
        Why not, or a note on a reduced band ("" when the full band was analysed).
    episodes
        Merged, non-overlapping episodes in time order.
    detections
        The raw detections of each detector, before merging.
    band_rad_s
        The band analysed, both channels (the PIO band, lowered at its top for a slow log,
        raised at its bottom for a short one). [rad/s]
    source_rate_hz
        The slower input's median sample rate. [Hz]
    stick_sign
        +1, or -1 where the stick was reversed so that positive stick raises the attitude.
    rejected
        Intervals the detectors fired in that were set aside (too short for their frequency, or
        no stick oscillation), with the reason.
    features
        The shared features of the band's upper channel (None when unsupported); not part of
        :meth:`to_dict`.
    low_features
        Those of its low channel (:meth:`DetectConfig.channels`; None when there is none or the
        log cannot support it); not part of :meth:`to_dict`.
    """

    supported: bool
    reason: str = ""
    episodes: tuple[Episode, ...] = ()
    detections: tuple[Detection, ...] = ()
    band_rad_s: tuple[float, float] | None = None
    source_rate_hz: float = math.nan
    stick_sign: float = 1.0
    rejected: tuple[Rejection, ...] = ()
    features: Features | None = field(default=None, repr=False, compare=False)
    low_features: Features | None = field(default=None, repr=False, compare=False)

    @property
    def pio(self) -> bool:
        return bool(self.episodes)

    @property
    def nyquist_rad_s(self) -> float:
        """Nyquist frequency of the slower input. [rad/s]"""
        return math.pi * self.source_rate_hz

    def to_dict(self) -> dict[str, object]:
        return {
            "supported": self.supported,
            "reason": self.reason,
            "band_rad_s": None if self.band_rad_s is None else list(self.band_rad_s),
            "source_rate_hz": None if math.isnan(self.source_rate_hz) else round(self.source_rate_hz, 3),
            "nyquist_rad_s": None if math.isnan(self.source_rate_hz) else round(self.nyquist_rad_s, 3),
            "stick_sign": self.stick_sign,
            "detectors": list(DETECTORS),
            "episodes": [e.to_dict() for e in self.episodes],
            "rejected": [r.to_dict() for r in self.rejected],
        }


def short_data_note(low: Features) -> str:
    """The note a result carries when its data is too short for three cycles at the band's
    lower edge: ``low`` is the low channel's features, whose band starts higher."""
    span = float(low.time_s[-1] - low.time_s[0])
    return (
        f"the log's length ({span:.0f} s) holds three cycles only from "
        f"{low.band_rad_s[0]:.2f} rad/s; slower oscillations cannot be seen"
    )


def detect(
    stick: SampledSignal,
    response: SampledSignal,
    config: DetectConfig | None = None,
    *,
    target: SampledSignal | None = None,
    saturated_time_s: FloatArray | None = None,
    saturated: BoolArray | None = None,
    detectors: tuple[str, ...] = DETECTORS,
) -> DetectionResult:
    """Find PIO episodes in a stick and attitude pair.

    Parameters
    ----------
    stick
        Pilot input in rad-equivalent (a normalised stick times ``config.stick_full_scale_rad``).
    response
        Attitude on the same axis. [rad]
    config
        Thresholds; the calibrated defaults when None.
    target
        The tracking target on the same axis, where logged (lets the detectors tell a tracked
        task from a PIO). [rad]
    saturated_time_s, saturated
        Optional actuator rate-saturation flags, for the episodes' category.
    detectors
        A subset of :data:`DETECTORS` to run (both by default).
    """
    cfg = DetectConfig() if config is None else config
    unknown = set(detectors) - set(DETECTORS)
    if unknown:
        raise ValueError(f"unknown detectors {sorted(unknown)}; choose from {DETECTORS}")
    channels = cfg.channels()
    # what the channels share (the grid, the stick's noise and rate RMS) is computed once
    inputs = SharedInputs(stick, response, cfg, target)
    feats = channel_features(inputs, channels[0])
    rate = min(stick.rate_hz, response.rate_hz)
    if isinstance(feats, str):
        return DetectionResult(supported=False, reason=feats, source_rate_hz=rate)
    notes: list[str] = []
    if feats.band_rad_s[1] < cfg.band_rad_s[1]:
        notes.append(
            f"the log's rate ({feats.source_rate_hz:.3g} Hz, Nyquist "
            f"{math.pi * feats.source_rate_hz:.3g} rad/s) supports only "
            f"{feats.band_rad_s[0]:g}-{feats.band_rad_s[1]:.2f} rad/s of the PIO band; "
            "faster oscillations cannot be seen"
        )
    band = feats.band_rad_s
    low_feats: Features | None = None
    if len(channels) > 1:
        low = channel_features(inputs, channels[1])
        if isinstance(low, str):
            notes.append(f"oscillations below {channels[1][1]:g} rad/s were not examined: {low}")
        else:
            low_feats = low
            band = (low.band_rad_s[0], band[1])
            if low.band_rad_s[0] > channels[1][0]:
                notes.append(short_data_note(low))
    screen, found = detect_on_features(
        feats, low_feats, cfg, saturated_time_s, saturated, detectors=detectors
    )
    episodes, rejected = screen.episodes, screen.rejected
    return DetectionResult(
        supported=True,
        reason="; ".join(notes),
        episodes=episodes,
        rejected=rejected,
        detections=found,
        band_rad_s=band,
        source_rate_hz=feats.source_rate_hz,
        features=feats,
        low_features=low_feats,
    )


def detect_on_features(
    features: Features,
    low_features: Features | None,
    config: DetectConfig,
    saturated_time_s: FloatArray | None = None,
    saturated: BoolArray | None = None,
    *,
    detectors: tuple[str, ...] = DETECTORS,
    scalograms: tuple[Scalogram | None, Scalogram | None] = (None, None),
) -> tuple[EpisodeScreen, tuple[Detection, ...]]:
    """The detectors and the episode builder on features already computed: the band's upper
    channel and, where there is one, its low channel (:meth:`DetectConfig.channels`), combined
    as :func:`detect` does. ``scalograms`` may give each channel's metrics (computed with the
    same window and hop) to re-threshold without recomputing.

    Returns
    -------
    The episodes and set-aside intervals, and every raw detection in time order.
    """
    found = _run(features, config, detectors, scalograms[0])
    screen = build_episodes(found, features, config, saturated_time_s, saturated)
    episodes, rejected = list(screen.episodes), list(screen.rejected)
    if low_features is not None:
        low_found = _run(low_features, config, detectors, scalograms[1])
        low = build_episodes(low_found, low_features, config, saturated_time_s, saturated)
        # in a channel one octave wide the scalogram's narrow-band test has little to tell, so a
        # low-channel episode needs every detector that ran (the half-cycle detector's regular
        # period confirms the scalogram's peak)
        need = set(detectors)
        kept = tuple(e for e in low.episodes if need <= set(e.detectors))
        alone = tuple(
            Rejection(
                e.start_s,
                e.end_s,
                e.frequency_rad_s,
                f"below {features.band_rad_s[0]:g} rad/s only the {' and '.join(e.detectors)} "
                "detector found it; an oscillation that slow needs both",
            )
            for e in low.episodes
            if not need <= set(e.detectors)
        )
        episodes, rejected = _combine(
            episodes, rejected, kept, low.rejected + alone, features.band_rad_s[0], config
        )
        found += low_found
    episodes.sort(key=lambda e: e.start_s)
    rejected.sort(key=lambda r: r.start_s)
    return (
        EpisodeScreen(tuple(episodes), tuple(rejected)),
        tuple(sorted(found, key=lambda d: d.start_s)),
    )


def _combine(
    upper: list[Episode],
    upper_rejected: list[Rejection],
    low: tuple[Episode, ...],
    low_rejected: tuple[Rejection, ...],
    split_rad_s: float,
    cfg: DetectConfig,
) -> tuple[list[Episode], list[Rejection]]:
    """The two channels' episodes as one list. Where a low-channel episode overlaps (within
    ``merge_gap_s``) upper-channel ones, it replaces them when each lies below the upper
    channel's edge (the slow oscillation seen through the edge of that channel's filter) or
    when it lasts longer than they do together (a slow limit cycle whose faster onset the upper
    channel saw); otherwise the upper channel's stand."""

    def near(a: Episode | Rejection, b: Episode | Rejection) -> bool:
        return a.start_s <= b.end_s + cfg.merge_gap_s and b.start_s <= a.end_s + cfg.merge_gap_s

    episodes = list(upper)
    rejected = list(upper_rejected)
    added: list[Episode] = []
    for e in low:
        hit = [u for u in episodes if near(u, e)]
        slow = all(u.frequency_rad_s < split_rad_s for u in hit)
        if slow or e.end_s - e.start_s > sum(u.end_s - u.start_s for u in hit):
            episodes = [u for u in episodes if u not in hit] + [e]
            added.append(e)
    rejected += [r for r in low_rejected if not any(near(u, r) for u in episodes)]
    rejected = [r for r in rejected if not any(near(r, e) for e in added)]
    return episodes, rejected


def _run(
    feats: Features, cfg: DetectConfig, detectors: tuple[str, ...], metrics: Scalogram | None
) -> list[Detection]:
    found: list[Detection] = []
    if "rover" in detectors:
        found += rover_detect(feats, cfg)
    if "scalogram" in detectors:
        found += scalogram_detect(feats, cfg, metrics)
    return found
