"""Streaming PIO detection: the offline detector, run on a bounded sliding window as samples arrive.

Every ``hop_s`` of stream time, the last ``window_s`` of the vehicle's stick and attitude become a
small :class:`parsers.LogRecord` and go through :func:`pio_inspect.detect.detect_in_record`, the
function the offline analysis uses: the same features, the same two detectors, the same episode
rules and screens. Nothing is re-implemented, so a live episode is an offline episode of the data
received so far. Memory is bounded (the window, plus a decimated stick/attitude history of
``sign_history_s`` for the stick's sense); the work per hop is bounded by the window, so the work
per sample is constant. The band's low channel (below ``detect.low_channel_below_rad_s``)
needs more than the window holds (three cycles at 0.5 rad/s): a slow pass runs the same function
every ``slow_hop_s`` on a longer window (:meth:`LiveConfig.slow_window_s`), and its episodes in
that channel are tracked as the window's.

Tracking turns the windows' episodes into decisions:

- **onset**: an episode appears that overlaps no episode already reported: ``pio_onset`` with its
  start, frequency, amplitude and phase on the window seen so far;
- **update**: while it is still growing (its end within ``close_delay`` of the newest sample),
  ``pio_update`` at most every ``update_interval_s``;
- **a continuation**: a window's episode that overlaps an episode already ended but goes on
  beyond it (the window saw a gap that the merge rule no longer bridges, where the whole log's
  analysis may still merge the two) is a new episode, starting where the ended one ended; no
  later view moves an episode's start before the end of one reported before it;
- **end**: when its end has stayed more than ``close_delay`` behind the newest sample (long enough
  that no later detection could still merge into it: the merge gap plus the time the rule detector
  needs to declare a new run at the episode's frequency), ``pio_end`` with the episode measured on
  the data kept (or, for an episode longer than ``summary_window_s``, its latest
  part, with a note). That measurement is one more run of the offline detector on the last
  ``summary_window_s`` (bounded), so the ended episode is the one the offline analysis of the
  same data gives.

The stick's sense comes from :func:`pio_inspect.detect.estimate_stick_sign` on the decimated
history (offline it is estimated on the whole log); until it can be told, positive stick is taken
to raise the attitude.

Flight events: a :class:`FlightEventHook` gets the same window record and returns events in the
``analyse --json`` ``flight_events`` form; each is emitted once, when first seen.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np

from parsers import LogRecord, Signal
from parsers.record import FloatArray

from ..detect import (
    DetectConfig,
    Episode,
    Features,
    SampledSignal,
    detect_in_record,
    estimate_stick_sign,
)
from ..detect.detector import DetectionResult, short_data_note
from ..detect.features import BoolArray
from ..identify.saturation import SaturationReport, saturation_report
from .early import EarlyRule, early_episodes
from .events import WatchEvent
from .vehicle import VehicleStream, extra_source

__all__ = ["FlightEventHook", "LiveConfig", "LiveDetector", "LiveEpisode"]

_FLIGHT_EVENTS_KEPT = 256  # flight events remembered (for the summary and to report each once)
#: The most samples a second kept for the stick's sense (:func:`_thinned`). [Hz]
_SIGN_HISTORY_HZ = 10.0


@dataclass(frozen=True)
class LiveConfig:
    """The streaming detector's settings (the detection thresholds are ``detect``'s).

    Attributes
    ----------
    window_s
        Length of the sliding window analysed. [s]
    hop_s
        Stream time between two analyses (the scalogram's hop by default). [s]
    update_interval_s
        Shortest time between two ``pio_update`` events of one episode. [s]
    end_margin_s
        Added to the merge gap and the rule detector's declaration time in ``close_delay``. [s]
    sign_history_s
        How much decimated history the stick's sense is estimated on. [s]
    sign_every_s
        How often the stick's sense is re-estimated (until it is told, more often on a shorter
        history: :meth:`LiveDetector._update_sign`). [s]
    summary_window_s
        How much is kept for the measurement of an episode when it ends (an episode longer
        than this is measured on its latest part). [s]
    flight_events_every_s
        How often the flight-event hook runs on the data kept. [s]
    saturation_every_s
        How often the surface's rate saturation is measured on the data kept (and always when
        an episode ends, and whenever the flight-event hook runs, on the data it is given). [s]
    slow_hop_s
        Stream time between two analyses of the slow pass, the longer window
        (:meth:`slow_window_s`) whose episodes below ``detect.low_channel_below_rad_s`` are
        tracked as the others (a third of a cycle at 0.5 rad/s by default; ``math.inf``: no
        slow pass). [s]
    detect
        The offline detector's thresholds.
    early
        The early-warning rule (:mod:`.early`; ``EarlyRule(half_cycles=0)``: none, onsets on the
        offline rules only).
    """

    window_s: float = 30.0
    hop_s: float = 0.5
    update_interval_s: float = 1.0
    end_margin_s: float = 2.0
    sign_history_s: float = 300.0
    sign_every_s: float = 10.0
    summary_window_s: float = 120.0
    flight_events_every_s: float = 1.0
    saturation_every_s: float = 1.0
    slow_hop_s: float = 4.0
    detect: DetectConfig = field(default_factory=DetectConfig)
    early: EarlyRule = field(default_factory=EarlyRule)

    def slow_window_s(self) -> float:
        """The slow pass's window: three cycles at the band's lower edge plus the low channel's
        scalogram window (54 s for 0.5 rad/s), so that the window holds what the offline rules
        need to find an oscillation at that edge. No slow pass when it is not longer than
        ``window_s`` (the band's lower edge at or above the low channel's). [s]"""
        det = self.detect
        lo = det.band_rad_s[0]
        if lo >= det.low_channel_below_rad_s:
            return self.window_s
        return 3 * 2 * math.pi / lo + det.scalogram_window_s((lo, det.low_channel_below_rad_s))

    def close_delay_s(self, frequency_rad_s: float) -> float:
        """How far an episode's end must lie behind the newest sample before it is over. [s]"""
        half_cycle = math.pi / max(frequency_rad_s, self.detect.band_rad_s[0])
        return (
            self.detect.merge_gap_s + self.detect.rover.min_half_cycles * half_cycle + self.end_margin_s
        )


class FlightEventHook(Protocol):
    """Finds flight events (loss of control, control saturation) in the data kept of the stream.

    Called every ``flight_events_every_s`` with the record of the data kept (the last
    ``summary_window_s``), the newest stream time, the surface's rate-saturation analysis on
    that data (None without a surface command) and the confirmed PIO episodes so far (for a
    departure the detector can no longer follow); returns events as ``{"kind", "start_s",
    "end_s", "severity", "text", "evidence"}`` (the ``analyse --json`` ``flight_events`` form),
    times on the stream clock.
    """

    def __call__(
        self,
        window: LogRecord,
        now_s: float,
        surface: SaturationReport | None = None,
        episodes: Sequence[Episode] = (),
    ) -> Sequence[Mapping[str, object]]: ...


@dataclass
class LiveEpisode:
    """An episode as the watcher tracks it (mutable while it lasts).

    Attributes
    ----------
    number
        1, 2, ... in order of onset.
    start_s
        The earliest start any window gave it. [s]
    detected_at_s
        Stream time of the onset decision. [s]
    latest
        The episode as last measured.
    end_s
        The latest end any window gave it. [s]
    ended_at_s
        Stream time of the end decision (NaN while open). [s]
    truncated
        True when the episode outgrew the data kept (its measurement covers its latest part).
    onset_start_s
        The start reported at the onset, when the final measurement moved it (else NaN). [s]
    floor_s
        For a continuation, the end of the episode it continues: its start never goes earlier.
        [s]
    confirmed
        False for an early onset (:mod:`.early`) the offline rules have not found yet; an
        episode that ends unconfirmed was retracted.
    confirmed_at_s
        Stream time at which the offline rules confirmed it (its onset time when they made
        it). [s]
    """

    number: int
    start_s: float
    detected_at_s: float
    latest: Episode
    end_s: float
    ended_at_s: float = math.nan
    truncated: bool = False
    last_update_s: float = -math.inf
    onset_start_s: float = math.nan
    floor_s: float = -math.inf
    confirmed: bool = True
    confirmed_at_s: float = math.nan

    @property
    def open(self) -> bool:
        return math.isnan(self.ended_at_s)

    @property
    def retracted(self) -> bool:
        """An early onset that ended without the offline rules confirming it."""
        return not self.open and not self.confirmed

    def to_dict(self) -> dict[str, object]:
        out = self.latest.to_dict()
        out.update(
            {
                "episode": self.number,
                "start_s": round(self.start_s, 2),
                "end_s": round(self.end_s, 2),
                "onset_detected_at_s": round(self.detected_at_s, 2),
                "latency_s": round(self.detected_at_s - self.start_s, 2),
                "onset_start_s": None
                if math.isnan(self.onset_start_s)
                else round(self.onset_start_s, 2),
                "confirmed": self.confirmed,
                "confirmed_at_s": None
                if math.isnan(self.confirmed_at_s)
                else round(self.confirmed_at_s, 2),
            }
        )
        if self.truncated:
            out["notes"] = [*self.latest.notes, "longer than the data kept: measured on its latest part"]
        return out


def _frozen(a: FloatArray) -> FloatArray:
    """A read-only view of ``a`` (a ring's samples handed out without a copy)."""
    v = a.view()
    v.flags.writeable = False
    return v


def _thinned(
    samples: list[tuple[float, float]], last_bin: float
) -> tuple[list[tuple[float, float]], float]:
    """The first sample in each bin of stream time ``1 / _SIGN_HISTORY_HZ`` long after bin
    ``last_bin``, and the newest bin kept. A 50 Hz stream on a regular clock keeps every 5th
    sample; a stream slower than 10 Hz keeps every sample (thinned by count, a 4 Hz telemetry
    link kept 0.8 Hz, and the stick's sense needed 20 s of it)."""
    kept = []
    for t, v in samples:
        b = math.floor(t * _SIGN_HISTORY_HZ + 1e-6)  # (a time on a 0.1 s step may read 0.0999..)
        if b > last_bin:
            kept.append((t, v))
            last_bin = b
    return kept, last_bin


class _Ring:
    """Time-stamped samples, oldest dropped: amortised O(1) append, a contiguous view."""

    def __init__(self, capacity: int) -> None:
        self._t = np.empty(2 * capacity)
        self._v = np.empty(2 * capacity)
        self._a = 0
        self._b = 0

    def extend(self, samples: list[tuple[float, float]]) -> None:
        if not samples:
            return
        arr = np.asarray(samples, dtype=float)
        k = arr.shape[0]
        if self._b + k > self._t.size:
            live = self._b - self._a
            grow = max(self._t.size, 2 * (live + k))
            t, v = np.empty(grow), np.empty(grow)
            t[:live], v[:live] = self._t[self._a : self._b], self._v[self._a : self._b]
            self._t, self._v, self._a, self._b = t, v, 0, live
        self._t[self._b : self._b + k] = arr[:, 0]
        self._v[self._b : self._b + k] = arr[:, 1]
        self._b += k

    def drop_before(self, t_min: float) -> None:
        view = self._t[self._a : self._b]
        self._a += int(np.searchsorted(view, t_min, side="left"))
        if self._a == self._b:
            self._a = self._b = 0

    def compact(self, capacity: int) -> None:
        """Move the live samples to the front when the buffer is larger than needed."""
        live = self._b - self._a
        if self._a > capacity:
            self._t[:live] = self._t[self._a : self._b]
            self._v[:live] = self._v[self._a : self._b]
            self._a, self._b = 0, live

    @property
    def time_s(self) -> FloatArray:
        return self._t[self._a : self._b]

    @property
    def values(self) -> FloatArray:
        return self._v[self._a : self._b]

    def __len__(self) -> int:
        return self._b - self._a


class LiveDetector:
    """Streaming detection on one vehicle stream (see module docstring).

    Parameters
    ----------
    stream
        The vehicle's samples and calibration.
    config
        Window, hop and the detector's thresholds.
    flight_events
        Optional hook for flight events.
    """

    def __init__(
        self,
        stream: VehicleStream,
        config: LiveConfig | None = None,
        flight_events: FlightEventHook | None = None,
    ) -> None:
        self.stream = stream
        self.config = LiveConfig() if config is None else config
        self.flight_events = flight_events
        self._keep_s = max(
            self.config.window_s, self.config.summary_window_s, self.config.slow_window_s()
        )
        self._next_slow_s = -math.inf
        #: The newest main window's slowing run (:meth:`_slowing_run`): start, end [s], its newest
        #: half-cycle's frequency [rad/s] and the stream time it was seen at [s].
        self._slowing: tuple[float, float, float, float] | None = None
        cap = int(self._keep_s * 200) + 16
        self._att = _Ring(cap)
        self._stick = _Ring(cap)
        self._surface = _Ring(cap)
        self._extra: dict[str, _Ring] = {}
        self._cap = cap
        #: The surface's rate saturation on the data kept (None: no surface command yet).
        self.saturation: SaturationReport | None = None
        self._next_saturation_s = -math.inf
        self._hist_att = _Ring(int(self.config.sign_history_s * _SIGN_HISTORY_HZ) + 16)
        self._hist_stick = _Ring(int(self.config.sign_history_s * _SIGN_HISTORY_HZ) + 16)
        #: The newest bin of stream time (1 / _SIGN_HISTORY_HZ long) each history holds a sample of.
        self._hist_att_bin = -math.inf
        self._hist_stick_bin = -math.inf
        self._next_step_s = math.nan
        self._next_sign_s = math.nan
        self._next_flight_s = -math.inf
        self.stick_sign: float | None = None
        self.episodes: list[LiveEpisode] = []
        #: Each flight event reported, as last seen (its end follows the newest window's view).
        self.flight_events_seen: dict[tuple[str, float], dict[str, object]] = {}
        self.analyses = 0
        self.slow_analyses = 0
        self.now_s = math.nan
        self.state = "waiting"
        self.reason = ""
        #: Whether a window has been analysed at all (False: no verdict on a PIO, not "no PIO").
        self.judged = False
        self.last_result_episodes: tuple[Episode, ...] = ()

    # -- samples ---------------------------------------------------------------------------
    def push(
        self,
        attitude: list[tuple[float, float]],
        stick_pwm: list[tuple[float, float]],
        surface_pwm: list[tuple[float, float]] | None = None,
        extra: Mapping[str, list[tuple[float, float]]] | None = None,
    ) -> None:
        """Add the samples the stream decoded (times on the stream clock)."""
        for name, samples in (extra or {}).items():
            self._extra.setdefault(name, _Ring(self._cap)).extend(samples)
        self._att.extend(attitude)
        self._stick.extend(stick_pwm)
        self._surface.extend(surface_pwm or [])
        # at most 10 Hz kept for the stick's sense, on the stream clock: a slower stream (a
        # 2-5 Hz telemetry link) keeps every sample
        kept, self._hist_att_bin = _thinned(attitude, self._hist_att_bin)
        self._hist_att.extend(kept)
        kept, self._hist_stick_bin = _thinned(stick_pwm, self._hist_stick_bin)
        self._hist_stick.extend(kept)
        if attitude:
            self.now_s = attitude[-1][0]

    def window_record(self, start_s: float = -math.inf, extras: bool = True) -> LogRecord:
        """The samples from ``start_s`` on as a log record (stick normalised, attitude in rad);
        ``extras=False`` leaves out the flight-event series (the detector does not read them).

        The raw series are read-only views of the rings, valid until the next :meth:`push` or
        :meth:`step` (the detector and the hooks read them within the step; keep a copy to hold
        one longer)."""
        axis = self.stream.axis
        ta, va = self._att.time_s, self._att.values
        ts, vs = self._stick.time_s, self._stick.values
        a = int(np.searchsorted(ta, start_s))
        b = int(np.searchsorted(ts, start_s))
        signals = {
            axis: Signal(axis, _frozen(ta[a:]), _frozen(va[a:]), "rad", f"ATTITUDE.{axis}"),
            f"stick_{axis}": Signal(
                f"stick_{axis}",
                _frozen(ts[b:]),
                self.stream.normalise(vs[b:]),
                self.stream.stick_unit,
                self.stream.stick_source,
            ),
        }
        surface_source = self.stream.surface_source
        if len(self._surface) >= 8 and surface_source is not None:
            tu, vu = self._surface.time_s, self._surface.values
            c = int(np.searchsorted(tu, start_s))
            name = "elevator_cmd" if axis == "pitch" else "aileron_cmd"
            signals[name] = Signal(
                name,
                _frozen(tu[c:]),
                self.stream.normalise_surface(vu[c:]),
                self.stream.surface_unit,
                surface_source,
            )
        for name, ring in self._extra.items() if extras else ():
            if len(ring) < 2:
                continue
            d = int(np.searchsorted(ring.time_s, start_s))
            unit, source = extra_source(name)
            signals[name] = Signal(
                name, _frozen(ring.time_s[d:]), _frozen(ring.values[d:]), unit, source
            )
        arms = self.stream.arm_changes
        if arms and ta.size:
            t0 = float(ta[a]) if a < ta.size else float(ta[-1])
            before = [v for t, v in arms if t <= t0]
            pts = [(t0, before[-1] if before else arms[0][1])] + [(t, v) for t, v in arms if t > t0]
            signals["armed"] = Signal(
                "armed",
                np.array([p[0] for p in pts]),
                np.array([p[1] for p in pts]),
                "1",
                "HEARTBEAT.base_mode",
            )
        return LogRecord(
            file="<stream>",
            format="mavlink-tlog",
            signals=signals,
            events=tuple(self.stream.mode_changes),
            parameters=dict(self.stream.params),
        )

    def _update_sign(self, now: float) -> None:
        """Estimate the stick's sense on the history every ``sign_every_s``; until it is told,
        sooner, as often as the history's length allows at the same work per second (every
        ``sign_every_s`` times the history's share of ``sign_history_s``, at least ``hop_s``:
        every hop while it holds 15 s, so that the sense is known as soon as the flight tells
        it, not up to ``sign_every_s`` later)."""
        if not (now >= self._next_sign_s) and not math.isnan(self._next_sign_s):
            return
        cfg = self.config
        self._next_sign_s = now + cfg.sign_every_s
        self._estimate_sign()
        if self.stick_sign is None:
            held = now - float(self._hist_att.time_s[0]) if len(self._hist_att) else 0.0
            share = min(max(held, 0.0) / cfg.sign_history_s, 1.0)
            self._next_sign_s = now + max(cfg.hop_s, cfg.sign_every_s * share) - 1e-9

    def _estimate_sign(self) -> None:
        """The stick's sense on the history, where it tells (else the sense found before)."""
        if len(self._hist_att) < 16 or len(self._hist_stick) < 16:
            return
        full = self.config.detect.stick_full_scale_rad if self.stream.stick_unit == "1" else 1.0
        stick = SampledSignal(
            self._hist_stick.time_s.copy(), self.stream.normalise(self._hist_stick.values) * full
        )
        att = SampledSignal(self._hist_att.time_s.copy(), self._hist_att.values.copy())
        sign = estimate_stick_sign(stick, att)
        if sign is not None:
            self.stick_sign = sign

    # -- decisions ---------------------------------------------------------------------------
    def due(self, time_s: float) -> bool:
        """True when stream time ``time_s`` has reached the next analysis."""
        return bool(time_s >= self._next_step_s) or (
            math.isnan(self._next_step_s) and math.isfinite(time_s)
        )

    def step(self, force: bool = False) -> list[WatchEvent]:
        """Analyse the window when a hop of stream time has passed (or ``force``); the decisions."""
        now = self.now_s
        if math.isnan(now):
            return []
        if math.isnan(self._next_step_s):
            self._next_step_s = math.floor(now / self.config.hop_s) * self.config.hop_s
        if now < self._next_step_s and not force:
            return []
        self._next_step_s = (math.floor(now / self.config.hop_s) + 1) * self.config.hop_s
        lo = now - self.config.window_s
        keep = now - self._keep_s
        for ring in (self._att, self._stick, self._surface, *self._extra.values()):
            ring.drop_before(keep)
            ring.compact(int(self._keep_s * 200))
        hist_lo = now - self.config.sign_history_s
        self._hist_att.drop_before(hist_lo)
        self._hist_stick.drop_before(hist_lo)
        self._hist_att.compact(int(self.config.sign_history_s * _SIGN_HISTORY_HZ))
        self._hist_stick.compact(int(self.config.sign_history_s * _SIGN_HISTORY_HZ))
        self._update_sign(now)
        if len(self._att) < 4 or len(self._stick) < 4:
            self.state = "waiting"
            self.reason = "waiting for ATTITUDE and RC_CHANNELS samples"
            return self._close(now, ())
        kept: LogRecord | None = None
        flight_due = self.flight_events is not None and now >= self._next_flight_s
        if now >= self._next_saturation_s or flight_due:
            # the flight-event finder always gets the check made on the data it is given
            self._next_saturation_s = now + self.config.saturation_every_s
            kept = self.window_record()
            self.saturation = self._measure_saturation(kept)
        window = self.window_record(lo, extras=False)
        result = detect_in_record(
            window,
            axis=self.stream.axis,
            config=self.config.detect,
            stick_sign=1.0 if self.stick_sign is None else self.stick_sign,
            saturation_intervals_s=self._saturation_intervals(),
        )
        self.analyses += 1
        events: list[WatchEvent] = []
        if not result.supported:
            self.state = "waiting"
            self.reason = result.reason
            self.last_result_episodes = ()
            events += self._close(now, ())
        else:
            self.judged = True
            self.reason = self._window_reason(now, result)
            self.last_result_episodes = result.episodes
            events += self._track(now, lo, result.episodes)
            if result.features is not None:
                events += self._early(now, result.features)
            events += self._slow(now, result.low_features)
            self.state = "pio" if any(e.open for e in self.episodes) else "calm"
        if flight_due and kept is not None:
            self._next_flight_s = now + self.config.flight_events_every_s
            events += self._flight_events(kept, now)
        return events

    def _window_reason(self, now: float, result: DetectionResult) -> str:
        """The main window's notes as the live view states them: the offline detector says of
        a 30 s window that slower oscillations cannot be seen, but the slow pass
        (:meth:`_slow`) watches them on its longer window once the stream holds it."""
        low = result.low_features
        if low is None or not result.reason:
            return result.reason
        short = short_data_note(low)
        span = self.config.slow_window_s()
        if short not in result.reason or span <= self.config.window_s:
            return result.reason
        held = now - float(self._att.time_s[0]) if self._att.time_s.size else 0.0
        live = (
            f"oscillations below {low.band_rad_s[0]:.2f} rad/s are watched on a {span:.0f} s window,"
            f" down to {self.config.detect.band_rad_s[0]:.2f} rad/s"
            + ("" if held >= span else f" (full in {span - held:.0f} s)")
        )
        return result.reason.replace(short, live)

    def _slow(self, now: float, low: Features | None) -> list[WatchEvent]:
        """The slow pass: every ``slow_hop_s``, the offline detector on the longer window
        (``slow_window_s``); its episodes below the low channel's edge are tracked as the main
        window's are (the main window is too short to hold three of their cycles).

        It runs only while the main window's own low channel (``low``, its features) holds a
        run a slow episode could grow from (:meth:`_slow_candidate`), and while nothing says
        otherwise (no low channel there)."""
        cfg = self.config
        span = cfg.slow_window_s()
        if span <= cfg.window_s or not math.isfinite(cfg.slow_hop_s):
            self._slowing = None
        else:
            run = None if low is None else self._slowing_run(now, low)
            seen = self._slowing
            if run is not None and seen is not None and run[0] <= seen[1]:
                run = (min(run[0], seen[0]), *run[1:])  # the same run, part of it out of the window
            self._slowing = run
        if span <= cfg.window_s or now < self._next_slow_s:
            return []
        if low is not None and not self._slow_candidate(low):
            return []
        self._next_slow_s = now + cfg.slow_hop_s
        if not self._att.time_s.size or now - float(self._att.time_s[0]) < cfg.window_s:
            return []  # no more data than the main window has: nothing it has not seen
        result = detect_in_record(
            self.window_record(now - span, extras=False),
            axis=self.stream.axis,
            config=cfg.detect,
            stick_sign=1.0 if self.stick_sign is None else self.stick_sign,
            saturation_intervals_s=self._saturation_intervals(),
        )
        self.slow_analyses += 1
        split = cfg.detect.low_channel_below_rad_s
        slow = tuple(e for e in result.episodes if e.frequency_rad_s < split)
        return self._track(now, now - span, slow) if result.supported and slow else []

    def _slow_candidate(self, low: Features) -> bool:
        """Whether the main window's low channel holds consecutive half-cycles below the
        channel's edge, each with at least half the half-cycle detector's stick and attitude
        thresholds, as many as the window holds at the band's lower edge (4 of the 6 a run
        needs, at 0.5 rad/s in 30 s): a low-channel episode needs that detector's run, whose
        newest part the main window sees too (the half leaves room for its filter, which
        starts a little higher)."""
        det = self.config.detect
        need = min(
            det.rover.min_half_cycles,
            max(1, math.floor(self.config.window_s * det.band_rad_s[0] / math.pi)),
        )
        hc = low.half_cycles
        ok = (hc.frequency_rad_s < det.low_channel_below_rad_s) & self._slow_strong(low)
        run = 0
        for passed in ok.tolist():
            run = run + 1 if passed else 0
            if run >= need:
                return True
        return False

    def _slow_strong(self, low: Features) -> BoolArray:
        """Which of the low channel's half-cycles have at least half the half-cycle detector's
        stick and attitude thresholds (the slow pass's gate, :meth:`_slow_candidate`)."""
        rover = self.config.detect.rover
        hc = low.half_cycles
        strong: BoolArray = (hc.stick_peak_rad >= 0.5 * rover.stick_amplitude_min_rad) & (
            hc.response_amplitude_rad >= 0.5 * rover.response_amplitude_min_rad
        )
        return strong

    def _slowing_run(self, now: float, low: Features) -> tuple[float, float, float, float] | None:
        """The main window's newest run of consecutive low-channel half-cycles as strong as the
        slow pass's gate asks (:meth:`_slow_strong`), when it is still going on (its newest
        half-cycle ended within one cycle of its own frequency of ``now``) and that newest
        half-cycle is below the channel's edge: an oscillation slowing into the low channel,
        which the slow pass may yet find. Its start and end [s], the newest half-cycle's
        frequency [rad/s] and ``now`` [s]; None without one. (:meth:`_slow` keeps a run's
        earliest start while it goes on, as the window slides past it.)

        The window's newest half-cycle is not judged while it is still at the window's edge
        (:meth:`_at_edge`): there the zero-phase filter and the analytic signal shrink its
        amplitude (a 1.6 deg oscillation's newest half-cycle read 0.66-1.26 deg, the ones before
        it 1.5-1.6 deg), so one weak reading there would end the run for one analysis, and a
        hold with it. Where it fails the gate, the run is the one ending before it; it counts
        against the run once the window holds one of its own lengths after it."""
        hc = low.half_cycles
        strong = self._slow_strong(low)
        if strong.size and not strong[-1] and self._at_edge(now, low, strong.size - 1):
            strong = strong[:-1]
        if not strong.size or not strong[-1]:
            return None
        last = strong.size - 1
        freq = float(hc.frequency_rad_s[last])
        if (
            freq >= self.config.detect.low_channel_below_rad_s
            or hc.end_s[last] < now - 2 * math.pi / freq
        ):
            return None
        first = last
        while first > 0 and strong[first - 1]:
            first -= 1
        return float(hc.start_s[first]), float(hc.end_s[last]), freq, now

    @staticmethod
    def _at_edge(now: float, low: Features, i: int) -> bool:
        """Whether half-cycle ``i`` of ``low`` lies within one of its own lengths of the window's
        newest sample ``now`` [s], where the band-pass filter's and the analytic signal's edge
        still shrink its amplitude."""
        hc = low.half_cycles
        return bool(now - hc.end_s[i] < hc.end_s[i] - hc.start_s[i])

    def _held(self, tr: LiveEpisode, now: float) -> bool:
        """Whether ``tr``'s end (or retraction) waits for the slow pass: the newest main window
        (no older than one and a half hops) holds a slowing run (:meth:`_slowing_run`) that
        reaches back to within the merge gap of ``tr``'s end, so that a slow-pass episode may
        still take ``tr`` over (offline, a longer low-channel episode replaces the upper-channel
        ones it overlaps), and the slow pass has not yet had the time it needs: the close delay
        at the band's lower edge after ``tr``'s end (it holds three cycles there by then)."""
        run = self._slowing
        cfg = self.config
        if run is None or now - run[3] > 1.5 * cfg.hop_s:
            return False
        if run[0] > tr.end_s + cfg.detect.merge_gap_s:
            return False
        return now - tr.end_s <= cfg.close_delay_s(cfg.detect.band_rad_s[0])

    def _measure_saturation(self, kept: LogRecord) -> SaturationReport | None:
        """The surface command's rate saturation on the data kept, as the offline check makes it."""
        name = "elevator_cmd" if self.stream.axis == "pitch" else "aileron_cmd"
        surface = kept.signals.get(name)
        if surface is None or surface.time_s.size < 16:
            return None
        return saturation_report(surface)

    def _saturation_intervals(self) -> tuple[tuple[float, float], ...] | None:
        return None if self.saturation is None else self.saturation.intervals_s

    def _flight_events(self, window: LogRecord, now: float) -> list[WatchEvent]:
        out: list[WatchEvent] = []
        assert self.flight_events is not None
        episodes = [tr.latest for tr in self.episodes if tr.confirmed]
        for fe in self.flight_events(window, now, self.saturation, episodes):
            start = fe.get("start_s")
            key = (
                str(fe.get("kind")),
                round(float(start), 1) if isinstance(start, (int, float)) else math.nan,
            )
            seen = self.flight_events_seen.get(key) or self._seen_flight_event(fe)
            if seen is not None:
                # the same event, seen again: its latest extent, from its earliest start (a
                # stretch leaving the data kept starts at the edge of what is kept, later each time)
                first = seen.get("start_s")
                seen.update(fe)
                if isinstance(first, (int, float)) and isinstance(start, (int, float)):
                    seen["start_s"] = min(first, start)
                continue
            self.flight_events_seen[key] = dict(fe)
            while len(self.flight_events_seen) > _FLIGHT_EVENTS_KEPT:  # bounded: the oldest go
                del self.flight_events_seen[next(iter(self.flight_events_seen))]
            out.append(WatchEvent("flight_event", now, dict(fe)))
        return out

    def _seen_flight_event(self, fe: Mapping[str, object]) -> dict[str, object] | None:
        """The event already reported that ``fe`` is a later view of: the same kind and source,
        overlapping it in time (its start moved as the limit was refined or the data kept slid
        past it)."""

        def source(e: Mapping[str, object]) -> object:
            ev = e.get("evidence")
            return ev.get("source") if isinstance(ev, Mapping) else None

        def span(e: Mapping[str, object]) -> tuple[float, float]:
            a, b = e.get("start_s"), e.get("end_s")
            ok = isinstance(a, (int, float)) and isinstance(b, (int, float))
            return (float(a), float(b)) if ok else (math.nan, math.nan)  # type: ignore[arg-type]

        a, b = span(fe)
        for seen in reversed(self.flight_events_seen.values()):
            sa, sb = span(seen)
            if seen.get("kind") == fe.get("kind") and source(seen) == source(fe) and a <= sb and b >= sa:
                return seen
        return None

    def _near(self, ep: Episode, gap_s: float, retracted: bool) -> list[LiveEpisode]:
        """The reported episodes within ``gap_s`` [s] of ``ep`` (the retracted ones too if asked).
        A held episode (:meth:`_held`) reaches to the end of the slowing run holding it: the
        oscillation goes on there, so a view of it is this episode's, not a new one."""
        return [
            tr
            for tr in self.episodes
            if (retracted or not tr.retracted)
            and ep.start_s <= self._reach_s(tr, ep.frequency_rad_s) + gap_s
            and ep.end_s >= tr.start_s - gap_s
        ]

    def _reach_s(self, tr: LiveEpisode, frequency_rad_s: float) -> float:
        """Where ``tr``'s oscillation is known to go on to [s], for a view of it at
        ``frequency_rad_s`` [rad/s]: its end, or, while it is open and held (:meth:`_held`), the
        end of the slowing run that holds it. The run is the low channel's: it tells of an
        oscillation inside that channel's filter (up to ``low_channel_below_rad_s`` times
        ``filter_margin``, 1.5 rad/s), so it reaches only a view there (the slow oscillation, or
        its faster view through the upper channel's edge), not a faster PIO after the held one."""
        run = self._slowing
        det = self.config.detect
        inside = frequency_rad_s <= det.low_channel_below_rad_s * det.filter_margin
        if run is not None and inside and tr.open and self._held(tr, self.now_s):
            return max(tr.end_s, run[1])
        return tr.end_s

    def _early(self, now: float, features: Features) -> list[WatchEvent]:
        """Provisional onsets of the early rule; an open one's end follows its run."""
        events: list[WatchEvent] = []
        gap = self.config.detect.merge_gap_s
        # reported episodes, except the open early ones (whose runs the rule still follows)
        known = [(tr.start_s, tr.end_s) for tr in self.episodes if tr.confirmed or not tr.open]
        for ep in early_episodes(features, self.config.detect, self.config.early, now, known):
            near = self._near(ep, gap, retracted=True)
            if near:
                for tr in near:
                    if tr.open and not tr.confirmed:
                        tr.end_s = max(tr.end_s, ep.end_s)
                continue
            tr = LiveEpisode(
                len(self.episodes) + 1,
                ep.start_s,
                now,
                ep,
                ep.end_s,
                last_update_s=now,
                confirmed=False,
            )
            self.episodes.append(tr)
            events.append(WatchEvent("pio_onset", now, self._fields(tr)))
        return events

    def _track(self, now: float, window_start: float, found: tuple[Episode, ...]) -> list[WatchEvent]:
        cfg = self.config
        gap = cfg.detect.merge_gap_s
        events: list[WatchEvent] = []
        matched: set[int] = set()
        for ep in found:
            near = self._near(ep, gap, retracted=False)
            owner = next((tr for tr in near if tr.open), near[0] if near else None)
            floor = -math.inf
            if owner is not None and not owner.open:
                last_end = max(tr.end_s for tr in near)
                if ep.end_s <= last_end + gap:
                    continue  # an episode already over, still inside the window
                # it goes on after an episode already ended (the window saw a gap the merge rule
                # no longer bridges): a new episode, from the end of the one reported
                floor = last_end
                ep = replace(ep, start_s=max(ep.start_s, floor))
                owner = None
            if owner is None:
                tr = LiveEpisode(
                    len(self.episodes) + 1,
                    ep.start_s,
                    now,
                    ep,
                    ep.end_s,
                    last_update_s=now,
                    floor_s=floor,
                    confirmed_at_s=now,
                )
                self.episodes.append(tr)
                matched.add(tr.number)
                events.append(WatchEvent("pio_onset", now, self._fields(tr)))
                continue
            if owner.number in matched:
                continue  # a second piece of one the window has split
            matched.add(owner.number)
            owner.latest = replace(ep, start_s=max(min(ep.start_s, owner.start_s), self._floor(owner)))
            # the newest window's view of the end: an end the window's edge had stretched retracts
            owner.end_s = ep.end_s
            if not owner.confirmed:
                # an early onset the offline rules now find: confirmed, said at once
                owner.confirmed = True
                owner.confirmed_at_s = now
                owner.last_update_s = now
                events.append(WatchEvent("pio_update", now, self._fields(owner)))
                continue
            if (
                now - owner.last_update_s >= cfg.update_interval_s
                and owner.end_s >= now - cfg.close_delay_s(owner.latest.frequency_rad_s)
            ):
                owner.last_update_s = now
                events.append(WatchEvent("pio_update", now, self._fields(owner)))
        return events + self._close(now, tuple(matched))

    def _floor(self, tr: LiveEpisode) -> float:
        """The earliest start ``tr`` may be given [s]: its own floor (a continuation's) and the
        end of every episode reported before it (not retracted), so that a later view of the
        oscillation never makes it overlap one already reported: it is the same oscillation,
        and the earlier episode holds its first part."""
        ends = [o.end_s for o in self.episodes if o.number < tr.number and not o.retracted]
        return max([tr.floor_s, *ends])

    def _close(self, now: float, matched: tuple[int, ...] | set[int]) -> list[WatchEvent]:
        events: list[WatchEvent] = []
        for tr in self.episodes:
            if not tr.open:
                continue
            delay = self.config.close_delay_s(tr.latest.frequency_rad_s)
            # an early warning the offline rules had the time to confirm and did not: retracted
            unconfirmed = not tr.confirmed and now > tr.detected_at_s + delay
            if not (unconfirmed or tr.end_s < now - delay) or self._held(tr, now):
                continue  # still going on (or going on slower: the slow pass may take it over)
            if tr.confirmed:
                later = self._measure(tr)
                if tr.end_s >= now - self.config.close_delay_s(tr.latest.frequency_rad_s):
                    # measured on all the data kept, it goes on (the offline rules bridge a gap
                    # the window saw): not over yet, and a later episode in it is its own
                    continue
                tr.ended_at_s = now
                events.append(self._end_measured(tr, now, measured=True))
                events += self._split_off(now, tr, later)
            else:
                tr.ended_at_s = now
                events.append(WatchEvent("pio_end", now, self._retraction(tr)))
        return events

    def _retraction(self, tr: LiveEpisode, why: str = "") -> dict[str, object]:
        d = self._fields(tr)
        d["end_s"] = tr.end_s
        d["notes"] = [
            why
            or "retracted: an early warning the offline rules did not confirm (the oscillation "
            "did not go on for the half-cycles they need)"
        ]
        return d

    def _measure(self, tr: LiveEpisode) -> tuple[Episode, ...]:
        """Measure an ended episode on all the data kept (one more offline run, bounded): it
        becomes the first offline episode overlapping it. The later ones it overlapped too (its
        live view, held across the gap between them, covered them) are returned."""
        if len(self._att) < 4 or len(self._stick) < 4:
            return ()
        kept = self.window_record()
        self.saturation = self._measure_saturation(kept)
        result = detect_in_record(
            kept,
            axis=self.stream.axis,
            config=self.config.detect,
            stick_sign=1.0 if self.stick_sign is None else self.stick_sign,
            saturation_intervals_s=self._saturation_intervals(),
        )
        kept_from = float(self._att.time_s[0])
        found = [e for e in result.episodes if e.start_s <= tr.end_s and e.end_s >= tr.start_s]
        if not found:
            return ()
        ep = found[0]
        start = max(ep.start_s, self._floor(tr))
        if math.isnan(tr.onset_start_s):  # measured once more after a measurement that found
            tr.onset_start_s = tr.start_s  # it going on: the onset's start stays
        tr.latest = replace(ep, start_s=start)
        tr.start_s = start
        tr.end_s = ep.end_s
        tr.truncated = ep.start_s <= kept_from + 0.5 * self.config.hop_s
        return tuple(found[1:])

    def _split_off(self, now: float, tr: LiveEpisode, later: Sequence[Episode]) -> list[WatchEvent]:
        """The offline episodes after ended ``tr``'s own that its live view covered too (it was
        held across the gap between them): each one not reported yet is an episode of its own,
        warned now (``pio_onset``), from its offline start but never before ``tr``'s end, and
        tracked and ended as any other."""
        events: list[WatchEvent] = []
        for ep in later:
            if any(
                o is not tr and not o.retracted and ep.start_s <= o.end_s and ep.end_s >= o.start_s
                for o in self.episodes
            ):
                continue  # another episode already holds it
            start = max(ep.start_s, tr.end_s)
            new = LiveEpisode(
                len(self.episodes) + 1,
                start,
                now,
                replace(ep, start_s=start),
                ep.end_s,
                last_update_s=now,
                floor_s=tr.end_s,
                confirmed_at_s=now,
            )
            self.episodes.append(new)
            events.append(WatchEvent("pio_onset", now, self._fields(new)))
        return events

    def finish(self) -> list[WatchEvent]:
        """End of the stream: a last analysis of the newest samples, then close the open episodes."""
        events: list[WatchEvent] = self.step(force=True) if self.analyses else []
        now = self.now_s
        for tr in self.episodes:
            if tr.open and not tr.confirmed:
                tr.ended_at_s = now
                why = "retracted: an early warning not confirmed when the stream ended"
                events.append(WatchEvent("pio_end", now, self._retraction(tr, why)))
            elif tr.open:
                tr.ended_at_s = now
                event = self._end_measured(tr, now)
                if tr.confirmed:
                    d = dict(event.data)
                    d["notes"] = [*list(d.get("notes") or []), "still open when the stream ended"]  # type: ignore[call-overload]
                    event = WatchEvent("pio_end", now, d)
                events.append(event)
        return events

    def _end_measured(self, tr: LiveEpisode, now: float, measured: bool = False) -> WatchEvent:
        """The ``pio_end`` of a confirmed episode, measured on all the data kept (``measured``:
        it just was). Where that measurement leaves it nothing of its own (an earlier episode,
        measured the same way, now holds the whole oscillation: its start would be that one's
        end), it is not a second episode: its warning is retracted, saying which episode holds
        it."""
        if not measured:
            self._measure(tr)
        if tr.end_s > tr.start_s:
            return WatchEvent("pio_end", now, tr.to_dict())
        holder = max(
            (o.number for o in self.episodes if o.number < tr.number and not o.retracted),
            default=None,
        )
        tr.confirmed = False
        why = f"retracted: the same oscillation as episode {holder}, which holds all of it"
        return WatchEvent("pio_end", now, self._retraction(tr, why))

    @staticmethod
    def _fields(tr: LiveEpisode) -> dict[str, object]:
        ep = tr.latest
        return {
            "episode": tr.number,
            "start_s": tr.start_s,
            "latency_s": tr.detected_at_s - tr.start_s,
            "duration_s": tr.end_s - tr.start_s,
            "frequency_rad_s": ep.frequency_rad_s,
            "amplitude_deg": ep.amplitude_deg,
            "phase_deg": ep.phase_deg,
            "severity": ep.severity,
            "detectors": list(ep.detectors),
            "rate_saturated_fraction": None
            if math.isnan(ep.rate_saturated_fraction)
            else round(ep.rate_saturated_fraction, 3),
            "confirmed": tr.confirmed,
            "confirmed_at_s": None if math.isnan(tr.confirmed_at_s) else tr.confirmed_at_s,
            "rule": "offline" if tr.confirmed and tr.confirmed_at_s <= tr.detected_at_s else "early",
        }
