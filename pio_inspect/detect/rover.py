"""A rule detector in the style of ROVER (Mitchell & Hoh; HAVE ROVER flight tests).

Half-cycle by half-cycle of the band-passed stick, four tests at once: the half-cycle's frequency is
in the PIO band; the stick's peak reaches a threshold; the attitude's amplitude reaches a threshold;
the attitude lags the stick by an angle near 180 deg. Where the tracking target is logged, a fifth
test rejects half-cycles whose oscillation the target itself carries (the task, not a PIO), and a
sixth those at one of the target's own spectral lines whose response stays within a tracking gain of
that line (the task's forced response, :class:`.features.TargetLines`). A detection is declared over a run of at least
``min_half_cycles`` consecutive passing half-cycles whose lengths stay consistent (neighbours differ
by at most ``max_period_ratio``). The thresholds are ours (see :mod:`.config`).
"""

from __future__ import annotations

from ..order_stats import median_1d
from .config import DetectConfig
from .episodes import Detection
from .features import BoolArray, Features

__all__ = ["rover_detect", "rover_half_cycle_pass"]


def rover_half_cycle_pass(features: Features, config: DetectConfig) -> BoolArray:
    """Which half-cycles pass all four ROVER tests (before the consecutive-run rule)."""
    hc = features.half_cycles
    rc = config.rover
    lo, hi = features.band_rad_s
    ok: BoolArray = (
        (hc.frequency_rad_s >= lo)
        & (hc.frequency_rad_s <= hi)
        & (hc.stick_peak_rad >= rc.stick_amplitude_min_rad)
        & (hc.response_amplitude_rad >= rc.response_amplitude_min_rad)
        & (hc.lag_deg >= rc.phase_lag_min_deg)
        & (hc.lag_deg <= rc.phase_lag_max_deg)
        & ~(hc.target_amplitude_rad >= config.task_ratio_max * hc.response_amplitude_rad)
    )
    if features.target_lines is not None:
        ok &= ~features.target_lines.forced(hc.frequency_rad_s, hc.response_amplitude_rad, config)
    return ok


def rover_detect(features: Features, config: DetectConfig) -> list[Detection]:
    """Runs of consecutive passing, consistent half-cycles, as detections."""
    hc = features.half_cycles
    ok = rover_half_cycle_pass(features, config)
    need = config.rover.min_half_cycles
    ratio = config.rover.max_period_ratio
    length = hc.end_s - hc.start_s
    out: list[Detection] = []
    k = 0
    n = hc.count
    while k < n:
        if not ok[k]:
            k += 1
            continue
        j = k
        while (
            j + 1 < n
            and ok[j + 1]
            and max(length[j], length[j + 1]) <= ratio * min(length[j], length[j + 1])
        ):
            j += 1
        if j - k + 1 >= need:
            out.append(
                Detection(
                    start_s=float(hc.start_s[k]),
                    end_s=float(hc.end_s[j]),
                    frequency_rad_s=median_1d(hc.frequency_rad_s[k : j + 1]),
                    detector="rover",
                )
            )
        k = j + 1
    return out
