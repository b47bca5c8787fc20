"""PIO episode detection: a shared feature layer, two detectors, episodes.

Use :func:`detect` with the stick (rad-equivalent) and the attitude of one axis; it runs the
half-cycle rule detector (:mod:`.rover`, ROVER style) and the time-frequency detector
(:mod:`.scalogram`) on the same features (:mod:`.features`) and merges their detections into
non-overlapping :class:`Episode` records (:mod:`.episodes`). Thresholds live in
:class:`DetectConfig` (:mod:`.config`); they are ours, calibrated on the simulated benchmark.
"""

from __future__ import annotations

from .config import DetectConfig, RoverConfig, ScalogramConfig
from .detector import DETECTORS, DetectionResult, detect, detect_on_features
from .episodes import Detection, Episode, EpisodeScreen, Rejection, build_episodes, merge_episodes
from .features import Features, HalfCycles, SampledSignal, compute_features
from .modes import stick_commands_attitude
from .record import detect_in_record, estimate_stick_sign
from .rover import rover_detect
from .scalogram import Scalogram, scalogram, scalogram_detect

__all__ = [
    "DETECTORS",
    "DetectConfig",
    "Detection",
    "DetectionResult",
    "Episode",
    "EpisodeScreen",
    "Features",
    "HalfCycles",
    "Rejection",
    "RoverConfig",
    "SampledSignal",
    "Scalogram",
    "ScalogramConfig",
    "build_episodes",
    "compute_features",
    "detect",
    "detect_in_record",
    "detect_on_features",
    "estimate_stick_sign",
    "merge_episodes",
    "rover_detect",
    "scalogram",
    "scalogram_detect",
    "stick_commands_attitude",
]
