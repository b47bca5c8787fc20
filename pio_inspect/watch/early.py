"""The early-warning rule: a provisional onset on fewer half-cycles than the offline rules need.

The offline half-cycle detector declares a PIO after ``config.rover.min_half_cycles`` consecutive
qualifying half-cycles (three cycles at the defaults) and the time-frequency detector after
``min_frames`` 8 s windows, so a warning made on the offline rules alone comes about three cycles
after the episode's start. The early rule warns on the same half-cycle tests
(:func:`pio_inspect.detect.rover.rover_half_cycle_pass`: frequency in the detector's band, stick
peak, attitude amplitude, attitude lag near 180 deg, the task screens) over a shorter run of
:attr:`EarlyRule.half_cycles` consecutive, consistent half-cycles, and asks two more things of it,
because a short run is weaker evidence:

- the oscillation **grows** or holds: the attitude amplitude of the run's last half-cycle is at
  least :attr:`EarlyRule.growth_min` times its first's (a decaying wobble after a step is not an
  onset);
- the run is **current**: it ends within :attr:`EarlyRule.recent_half_cycles` of its own
  half-cycle lengths of the newest sample (an old run that the full rules did not confirm is not
  warned of again).

The run then goes through the offline episode screens (:func:`pio_inspect.detect.build_episodes`:
the least number of cycles, a stick that oscillates at the run's frequency above its noise), so
what is warned of is measured as an offline episode is. Every threshold except the three above is
read from the detector's :class:`~pio_inspect.detect.DetectConfig`; nothing is copied.

An early onset is provisional: :class:`~.live.LiveDetector` confirms it when the offline rules
find an episode overlapping it, and retracts it (``pio_end`` with ``confirmed: false``) when they
have not by the time the episode would be closed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from ..detect import DetectConfig, Episode, Features, build_episodes, rover_detect

__all__ = ["EarlyRule", "early_episodes"]


@dataclass(frozen=True)
class EarlyRule:
    """The early-warning rule's own three settings (all others are the detector's).

    Attributes
    ----------
    half_cycles
        Consecutive qualifying half-cycles that make a provisional onset (0: no early rule). [-]
    growth_min
        Least ratio of the run's last half-cycle attitude amplitude to its first's. [-]
    recent_half_cycles
        The run must end within this many of its median half-cycle lengths of the newest
        sample. [-]
    amplitude_factor
        The run's last half-cycle attitude amplitude must reach this multiple of the detector's
        half-cycle attitude threshold (``rover.response_amplitude_min_rad``). [-]
    lag_margin_deg
        Every half-cycle of the run must lag inside the detector's lag range
        (``rover.phase_lag_min_deg`` .. ``phase_lag_max_deg``) narrowed by this at both ends,
        closer to 180 deg. [deg]
    """

    half_cycles: int = 3
    growth_min: float = 1.0
    recent_half_cycles: float = 2.0
    amplitude_factor: float = 1.5
    lag_margin_deg: float = 0.0

    def __post_init__(self) -> None:
        if self.half_cycles < 0:
            raise ValueError(f"half_cycles must be >= 0, got {self.half_cycles!r}")
        if not (self.growth_min > 0 and math.isfinite(self.growth_min)):
            raise ValueError(f"growth_min must be a positive number, got {self.growth_min!r}")
        if not (self.amplitude_factor > 0 and math.isfinite(self.amplitude_factor)):
            raise ValueError(
                f"amplitude_factor must be a positive number, got {self.amplitude_factor!r}"
            )
        if not (0 <= self.lag_margin_deg < 90):
            raise ValueError(f"lag_margin_deg must be in [0, 90), got {self.lag_margin_deg!r}")
        if not self.recent_half_cycles > 0:
            raise ValueError(f"recent_half_cycles must be positive, got {self.recent_half_cycles!r}")


def early_episodes(
    features: Features,
    config: DetectConfig,
    rule: EarlyRule,
    now_s: float,
    known_s: Sequence[tuple[float, float]] = (),
) -> tuple[Episode, ...]:
    """Provisional episodes of the early rule in one window's features (see module docstring).

    Parameters
    ----------
    features
        The window's features, as the offline detector computed them.
    config
        The detector's thresholds (the half-cycle tests, the band, the episode screens).
    rule
        The early rule's own settings.
    now_s
        The newest sample's time. [s]
    known_s
        Intervals already reported (each widened by the merge gap): a run overlapping one is not
        a new onset and is not measured. [s]
    """
    if rule.half_cycles < 1 or rule.half_cycles >= config.rover.min_half_cycles:
        return ()
    short = replace(config, rover=replace(config.rover, min_half_cycles=rule.half_cycles))
    hc = features.half_cycles
    kept = []
    for det in rover_detect(features, short):
        inside = np.flatnonzero((hc.start_s >= det.start_s - 1e-9) & (hc.end_s <= det.end_s + 1e-9))
        if inside.size < rule.half_cycles:
            continue
        half = math.pi / det.frequency_rad_s
        if det.end_s < now_s - rule.recent_half_cycles * half:
            continue
        gap = config.merge_gap_s
        if any(det.start_s <= b + gap and det.end_s >= a - gap for a, b in known_s):
            continue
        amp = hc.response_amplitude_rad[inside]
        if not amp[-1] >= rule.growth_min * amp[0]:
            continue
        if not amp[-1] >= rule.amplitude_factor * config.rover.response_amplitude_min_rad:
            continue
        lag = hc.lag_deg[inside]
        lo = config.rover.phase_lag_min_deg + rule.lag_margin_deg
        hi = config.rover.phase_lag_max_deg - rule.lag_margin_deg
        if not bool(np.all((lag >= lo) & (lag <= hi))):
            continue
        kept.append(det)
    if not kept:
        return ()
    return build_episodes(kept, features, config).episodes
