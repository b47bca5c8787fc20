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
  warned of again);
- it is **large**: its last half-cycle's attitude amplitude reaches
  :attr:`EarlyRule.amplitude_factor` times the detector's half-cycle threshold, a factor that a
  longer run, stronger evidence, lowers by :attr:`EarlyRule.amplitude_factor_step` per qualifying
  half-cycle beyond :attr:`EarlyRule.half_cycles` (never below the threshold itself);
- the pilot is in the loop (:attr:`EarlyRule.stick_growth_min`, pilot-vehicle coupling): the
  stick's oscillation holds or grows with the attitude's (the largest stick peak after the run's
  first half-cycle reaches that first one's), where a wobble the pilot is already damping out
  shows a fading stick;
- optionally (:attr:`EarlyRule.novelty_factor`) it is **new**: that amplitude reaches a multiple
  of the band-passed attitude's mean amplitude over the :attr:`EarlyRule.baseline_s` before the
  run (an onset, not more of the same activity).

With :attr:`EarlyRule.at_peak`, the newest half-cycle counts before it has closed: a half-cycle's
amplitude is known at its peak, a quarter cycle before its closing zero crossing. Once the
band-passed stick has turned in the half-cycle still open (its largest magnitude since the last
zero crossing lies behind the newest sample, at least half the previous half-cycle's length
over the detector's ``max_period_ratio`` after the crossing, and the newest sample is at least
half the previous half-cycle's length after it), that half-cycle is measured on the part seen
with the previous half-cycle's length, and goes through the same half-cycle tests as a closed
one. Its attitude amplitude is the largest magnitude of the band-passed attitude seen in it, not
the mean of the analytic signal's magnitude as for a closed half-cycle, which falls off at the
window's newest edge; the zero-phase filter shrinks that edge too, so just after the peak it
reads low (about half the oscillation's size) and reaches the closed half-cycles' reading by
about 0.85 of the half-cycle (docs/watch.md). The growth,
amplitude and novelty conditions read it as the run's last half-cycle, and (with
:attr:`EarlyRule.open_at_least_previous`, the default) as at least as large as the closed
half-cycle before it, so that the edge's shrinking does not veto a growing oscillation. A run
needs at least two closed half-cycles besides the open one.

With :attr:`EarlyRule.weak_half_cycles`, a run may bridge half-cycles that fail the half-cycle
tests (:func:`early_runs`): each between two qualifying ones, of a length consistent with both,
and each costing one more qualifying half-cycle (4 of 5 with one), because a reading at a
threshold in one window need not mean that the oscillation stopped.

The run then goes through the offline episode screens (:func:`pio_inspect.detect.build_episodes`:
the least number of cycles, a stick that oscillates at the run's frequency above its noise), so
what is warned of is measured as an offline episode is. Every threshold except the rule's own
(:class:`EarlyRule`) is read from the detector's :class:`~pio_inspect.detect.DetectConfig`; nothing is copied.

An early onset is provisional: :class:`~.live.LiveDetector` confirms it when the offline rules
find an episode overlapping it, and retracts it (``pio_end`` with ``confirmed: false``) when they
have not by the time the episode would be closed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from ..detect import (
    DetectConfig,
    Detection,
    Episode,
    Features,
    HalfCycles,
    build_episodes,
    rover_detect,
)
from ..detect.features import FloatArray, circular_mean_deg
from ..detect.rover import rover_half_cycle_pass

__all__ = [
    "EarlyRule",
    "EarlyRun",
    "baseline_amplitude_rad",
    "early_episodes",
    "early_runs",
    "run_size",
    "with_open_half_cycle",
]


@dataclass(frozen=True)
class EarlyRule:
    """The early-warning rule's own settings (all others are the detector's).

    The defaults (3 half-cycles, the third counted at its peak and read at least as the one
    before it, growth 1, amplitude x3, the stick holding or growing, no amplitude step, no weak
    half-cycle, no novelty condition) were chosen on the tuning set
    (``benchmarks/screen_watch_early.py``; docs/watch.md, "How the rule was chosen"). The
    tuning set's later choice of an amplitude step of 0.25 with one weak half-cycle was not
    adopted: it warned a calm held-out session (docs/watch.md, "Latency and consistency").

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
    at_peak
        Count the newest, still open half-cycle once the band-passed stick has peaked in it
        (module docstring). [-]
    novelty_factor
        The run's last half-cycle attitude amplitude must reach this multiple of the band-passed
        attitude's mean instantaneous amplitude over the ``baseline_s`` before the run's start
        (0: no such condition; a run whose baseline the window does not hold is not new). [-]
    baseline_s
        Length of that baseline, ending at the run's start. [s]
    open_at_least_previous
        For the growth and amplitude conditions, an open half-cycle (``at_peak``) reads at least
        as large as the closed one before it: the zero-phase filter shrinks the newest
        half-cycle at the window's edge (module docstring), so its own reading would veto a
        growing oscillation. [-]
    stick_growth_min
        Pilot-vehicle coupling: the largest stick peak of the run's half-cycles after its first
        must reach this multiple of the first's (the stick's oscillation holds or grows with
        the attitude's; a wobble the pilot is already damping out is not an onset; 0: no such
        condition). [-]
    amplitude_factor_step
        A longer run is stronger evidence: each half-cycle of the run beyond ``half_cycles``
        lowers the amplitude factor by this much, down to 1 (the detector's own half-cycle
        threshold; 0: the same factor for every run). [-]
    weak_half_cycles
        A run may hold up to this many half-cycles that fail the half-cycle tests (one window's
        reading at a threshold need not break an oscillation), each between two qualifying
        ones, of a length consistent with both, and each costing one more qualifying
        half-cycle: with one, 4 of 5 half-cycles must qualify (0: every one must). [-]
    """

    half_cycles: int = 3
    growth_min: float = 1.0
    recent_half_cycles: float = 2.0
    amplitude_factor: float = 3.0
    lag_margin_deg: float = 0.0
    at_peak: bool = True
    novelty_factor: float = 0.0
    baseline_s: float = 15.0
    open_at_least_previous: bool = True
    stick_growth_min: float = 1.0
    amplitude_factor_step: float = 0.0
    weak_half_cycles: int = 0

    def amplitude_factor_for(self, half_cycles: int) -> float:
        """The amplitude factor a run of ``half_cycles`` half-cycles must reach
        (:attr:`amplitude_factor` lowered by :attr:`amplitude_factor_step` per half-cycle beyond
        :attr:`half_cycles`, never below 1 nor above :attr:`amplitude_factor`). [-]"""
        extra = max(half_cycles - self.half_cycles, 0)
        lowered = self.amplitude_factor - self.amplitude_factor_step * extra
        return min(self.amplitude_factor, max(lowered, 1.0))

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
        if not (self.novelty_factor >= 0 and math.isfinite(self.novelty_factor)):
            raise ValueError(f"novelty_factor must be >= 0, got {self.novelty_factor!r}")
        if not (self.baseline_s > 0 and math.isfinite(self.baseline_s)):
            raise ValueError(f"baseline_s must be a positive number, got {self.baseline_s!r}")
        if not (self.stick_growth_min >= 0 and math.isfinite(self.stick_growth_min)):
            raise ValueError(f"stick_growth_min must be >= 0, got {self.stick_growth_min!r}")
        if self.weak_half_cycles < 0:
            raise ValueError(f"weak_half_cycles must be >= 0, got {self.weak_half_cycles!r}")
        if not (self.amplitude_factor_step >= 0 and math.isfinite(self.amplitude_factor_step)):
            raise ValueError(f"amplitude_factor_step must be >= 0, got {self.amplitude_factor_step!r}")


def with_open_half_cycle(features: Features, config: DetectConfig) -> Features:
    """The features with the newest, still open half-cycle appended once the band-passed stick
    has peaked in it (see the module docstring); unchanged when it has not.

    Parameters
    ----------
    features
        A window's features (the newest sample last).
    config
        The detector's thresholds (``rover.max_period_ratio`` bounds where the peak may lie).
    """
    hc = features.half_cycles
    if hc.count == 0:
        return features
    t = features.time_s
    crossing = float(hc.end_s[-1])
    length = float(hc.end_s[-1] - hc.start_s[-1])
    first = int(np.searchsorted(t, crossing, side="right"))
    x = np.abs(features.stick_bp[first:])
    if x.size < 3 or not length > 0:
        return features
    k = int(np.argmax(x))
    since_peak = float(t[-1] - t[first + k])
    into = float(t[first + k]) - crossing
    if not (
        since_peak > 0
        and into >= 0.5 * length / config.rover.max_period_ratio
        and float(t[-1]) - crossing >= 0.5 * length
    ):
        return features
    seg = slice(first, None)
    lag = circular_mean_deg(features.lag_deg[seg])
    target = math.nan
    if features.target_amplitude_rad is not None:
        target = float(np.mean(features.target_amplitude_rad[seg]))

    def more(a: FloatArray, v: float) -> FloatArray:
        return np.append(a, v)

    grown = HalfCycles(
        start_s=more(hc.start_s, crossing),
        end_s=more(hc.end_s, crossing + length),
        frequency_rad_s=more(hc.frequency_rad_s, math.pi / length),
        stick_peak_rad=more(hc.stick_peak_rad, float(x[k])),
        response_amplitude_rad=more(
            hc.response_amplitude_rad, float(np.max(np.abs(features.response_bp[seg])))
        ),
        lag_deg=more(hc.lag_deg, lag),
        target_amplitude_rad=more(hc.target_amplitude_rad, target),
    )
    return replace(features, half_cycles=grown)


def baseline_amplitude_rad(features: Features, start_s: float, length_s: float) -> float:
    """Mean instantaneous amplitude of the band-passed attitude over ``length_s`` before
    ``start_s``; NaN when the window does not hold all of it (a run that began with the window
    has no baseline to be new against). [rad]"""
    t = features.time_s
    if start_s - length_s < float(t[0]):
        return math.nan
    sel = (t >= start_s - length_s) & (t < start_s)
    if not np.any(sel):
        return math.nan
    return float(np.mean(features.response_amplitude_rad[sel]))


def run_size(
    rule: EarlyRule,
    amplitude_rad: FloatArray,
    stick_peak_rad: FloatArray,
    open_last: bool,
    config: DetectConfig,
    weak: int = 0,
) -> float | None:
    """The rule's size conditions on a run's half-cycles: growth, amplitude and the stick's
    coupling (module docstring). The run's last half-cycle's attitude amplitude as the rule reads
    it (an open one, with ``open_at_least_previous``, at least the one before it) when they hold,
    None when one fails.

    Parameters
    ----------
    rule
        The early rule.
    amplitude_rad, stick_peak_rad
        The run's half-cycles' attitude amplitudes and stick peaks, oldest first. [rad]
    open_last
        Whether the last half-cycle is the still-open one.
    config
        The detector's thresholds (the half-cycle attitude threshold).
    weak
        How many of the run's half-cycles fail the half-cycle tests (they do not count
        towards :meth:`EarlyRule.amplitude_factor_for`). [-]
    """
    last = float(amplitude_rad[-1])
    if rule.open_at_least_previous and open_last:
        last = max(last, float(amplitude_rad[-2]))  # the open one, shrunk by the filter's edge
    if not last >= rule.growth_min * amplitude_rad[0]:
        return None
    factor = rule.amplitude_factor_for(int(amplitude_rad.size) - weak)
    if not last >= factor * config.rover.response_amplitude_min_rad:
        return None
    if rule.stick_growth_min > 0 and not np.max(stick_peak_rad[1:]) >= (
        rule.stick_growth_min * stick_peak_rad[0]
    ):
        return None
    return last


@dataclass(frozen=True)
class EarlyRun:
    """One candidate run of the early rule, before the rule's size conditions.

    Attributes
    ----------
    detection
        The run as a half-cycle detection (its bounds and median frequency).
    inside
        Indices of its half-cycles in the features' half-cycles (the open one appended). [-]
    qualifying
        Which of them pass the half-cycle tests (all but :attr:`EarlyRule.weak_half_cycles` at
        most).
    open_last
        Whether its last half-cycle is the still-open one.
    """

    detection: Detection
    inside: npt.NDArray[np.intp]
    qualifying: npt.NDArray[np.bool_]
    open_last: bool

    @property
    def weak(self) -> int:
        """How many of its half-cycles fail the half-cycle tests. [-]"""
        return int(np.count_nonzero(~self.qualifying))


def _bridged(
    features: Features, config: DetectConfig, rule: EarlyRule, ok: npt.NDArray[np.bool_]
) -> list[Detection]:
    """Runs of consistent half-cycles that qualify (``ok``, the half-cycle tests' verdicts)
    but for up to ``rule.weak_half_cycles``, each weak one between two qualifying ones and of a
    length consistent with both; a run inside a longer one is not listed."""
    hc = features.half_cycles
    ratio = config.rover.max_period_ratio
    length = hc.end_s - hc.start_s
    one = replace(config, rover=replace(config.rover, min_half_cycles=1))
    segs = []
    for det in rover_detect(features, one):
        k = int(np.searchsorted(hc.start_s, det.start_s - 1e-9))
        j = int(np.searchsorted(hc.end_s, det.end_s + 1e-9)) - 1
        segs.append((k, j))

    def fits(a: int, b: int) -> bool:
        return bool(max(length[a], length[b]) <= ratio * min(length[a], length[b]))

    out: list[Detection] = []
    last_end = -1
    for i, (k, j) in enumerate(segs):
        weak, end, n = 0, j, i
        while (
            weak < rule.weak_half_cycles
            and n + 1 < len(segs)
            and segs[n + 1][0] == end + 2
            and not ok[end + 1]
            and fits(end, end + 1)
            and fits(end + 1, end + 2)
        ):
            weak += 1
            n += 1
            end = segs[n][1]
        if end <= last_end:
            continue  # inside the previous run
        last_end = end
        if (end - k + 1) - weak < rule.half_cycles + weak:
            continue
        out.append(
            Detection(
                start_s=float(hc.start_s[k]),
                end_s=float(hc.end_s[end]),
                frequency_rad_s=float(np.median(hc.frequency_rad_s[k : end + 1])),
                detector="rover",
            )
        )
    return out


def early_runs(
    features: Features, config: DetectConfig, rule: EarlyRule, closed: int, now_s: float
) -> list[EarlyRun]:
    """The early rule's candidate runs in a window's features (the open half-cycle already
    appended, :func:`with_open_half_cycle`): consecutive consistent half-cycles passing the
    half-cycle tests (but for :attr:`EarlyRule.weak_half_cycles`), at least
    :attr:`EarlyRule.half_cycles` of them, current, with at least two closed ones; before the
    rule's size conditions (:func:`run_size`).

    Parameters
    ----------
    features
        The window's features with the open half-cycle appended where it counts.
    config
        The detector's thresholds.
    rule
        The early rule.
    closed
        The number of closed half-cycles (those before the appended one). [-]
    now_s
        The newest sample's time. [s]
    """
    hc = features.half_cycles
    if rule.weak_half_cycles > 0:
        ok = rover_half_cycle_pass(features, config)
        found = _bridged(features, config, rule, ok)
    else:
        short = replace(config, rover=replace(config.rover, min_half_cycles=rule.half_cycles))
        found = rover_detect(features, short)
        ok = None
    out = []
    for det in found:
        inside = np.flatnonzero((hc.start_s >= det.start_s - 1e-9) & (hc.end_s <= det.end_s + 1e-9))
        if inside.size < rule.half_cycles:
            continue
        half = math.pi / det.frequency_rad_s
        if det.end_s < now_s - rule.recent_half_cycles * half:
            continue
        if np.count_nonzero(inside < closed) < 2:
            continue  # at least two closed half-cycles: the open one is measured on its part seen
        qualifying = np.ones(inside.size, dtype=bool) if ok is None else ok[inside]
        out.append(EarlyRun(det, inside, qualifying, bool(inside[-1] >= closed)))
    return out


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
    closed = features.half_cycles.count
    if rule.at_peak:
        features = with_open_half_cycle(features, config)
    hc = features.half_cycles
    kept = []
    gap = config.merge_gap_s
    for run in early_runs(features, config, rule, closed, now_s):
        det, inside = run.detection, run.inside
        if any(det.start_s <= b + gap and det.end_s >= a - gap for a, b in known_s):
            continue
        amp = hc.response_amplitude_rad[inside]
        stick = hc.stick_peak_rad[inside]
        last = run_size(rule, amp, stick, run.open_last, config, run.weak)
        if last is None:
            continue
        if rule.novelty_factor > 0:
            base = baseline_amplitude_rad(features, det.start_s, rule.baseline_s)
            if not last >= rule.novelty_factor * base:
                continue
        lag = hc.lag_deg[inside[run.qualifying]]  # a weak one may be weak in its lag
        lo = config.rover.phase_lag_min_deg + rule.lag_margin_deg
        hi = config.rover.phase_lag_max_deg - rule.lag_margin_deg
        if not bool(np.all((lag >= lo) & (lag <= hi))):
            continue
        kept.append(det)
    if not kept:
        return ()
    return build_episodes(kept, features, config).episodes
