"""One watch session: read the link, check and decode frames, detect, decide, record, report.

:class:`WatchSession` ties the parts together and owns the link-level decisions (``link`` events):

- ``listening``: the link is open (before any byte);
- ``vehicle``: the vehicle's system id is known (its first ATTITUDE), with the stream clock's
  origin on the vehicle clock (``time_origin_s``);
- ``missing``: after ``heartbeat_timeout_s`` without ATTITUDE (or without a stick message), what
  is missing and what did arrive; repeated every ``missing_repeat_s`` while it lasts; the
  session keeps waiting;
- ``heartbeat_timeout`` / ``heartbeat``: the vehicle's HEARTBEAT stopped / came back;
- ``lost`` / ``recovered``: no byte for ``link_timeout_s`` / bytes again (with the silence);
- ``ended``: the replay is over, or the TCP peer closed the connection (the session ends);
- ``damaged``: garbage, bad checksums, unknown ids or truncated frames since the last report
  (at most one such event every ``damage_every_s``).

On a ``udpout`` link the session sends a ground station's HEARTBEAT (system 255) once a second,
as ground stations do, so that the other end learns where to send; it sends nothing on the others
(except the ``notify`` warnings).

Timeouts are measured on the wall clock (the link's silence) for a live link, and on the log's
own receive times for a replay (:attr:`~.replay.ReplayLink.log_clock`), so that a gap in a
replayed log is a link loss at any ``--speed``; decisions are on the stream clock.
Library code: nothing is printed; events go to the ``on_event`` callback.
"""

from __future__ import annotations

import math
import struct
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import BinaryIO

from parsers._mavlink_dialect import dialect

from .connection import Link
from .events import WatchEvent
from .frames import FrameSplitter, watched_ids
from .live import FlightEventHook, LiveConfig, LiveDetector
from .mapped import LiveMap
from .vehicle import VehicleStream

__all__ = ["WatchOptions", "WatchSession"]

_GCS_SYSTEM, _GCS_COMPONENT = 255, 190
_READ_TIMEOUT_S = 0.1
_EVENTS_KEPT = 1000


@dataclass(frozen=True)
class WatchOptions:
    """How a session watches.

    Attributes
    ----------
    axis
        ``"pitch"`` or ``"roll"``.
    system_id
        The vehicle's MAVLink system id (None: the first system sending ATTITUDE).
    idle_exit_s
        End the session after this much silence (None: never, until stopped). [s]
    link_timeout_s
        Silence after which the link is reported lost. [s]
    heartbeat_timeout_s
        Time without the vehicle's HEARTBEAT (or, from the start, without ATTITUDE) before it is
        reported. [s]
    missing_repeat_s
        How often a ``missing`` report repeats while it lasts. [s]
    damage_every_s
        Shortest time between two ``damaged`` reports. [s]
    notify
        Send a MAVLink STATUSTEXT warning back over the link at each PIO onset.
    live
        The streaming detector's settings.
    mapping
        The ``--map`` file's entries for the axis (:mod:`.mapped`), or None.
    """

    axis: str = "pitch"
    system_id: int | None = None
    idle_exit_s: float | None = None
    link_timeout_s: float = 2.0
    heartbeat_timeout_s: float = 5.0
    missing_repeat_s: float = 30.0
    damage_every_s: float = 5.0
    notify: bool = False
    live: LiveConfig = field(default_factory=LiveConfig)
    mapping: LiveMap | None = None


class WatchSession:
    """A watch session over one link (see module docstring).

    Parameters
    ----------
    link
        The open link (a socket, serial port or replay).
    options
        Timeouts, axis, system id, notification.
    on_event
        Called with every event, in order.
    record
        A binary file to write the received frames to as a tlog (8-byte big-endian microsecond
        receive time, then the frame), or None.
    flight_events
        Optional flight-event hook for the detector.
    on_tick
        Called after every read (a view's refresh).
    """

    def __init__(
        self,
        link: Link,
        options: WatchOptions | None = None,
        on_event: Callable[[WatchEvent], None] | None = None,
        record: BinaryIO | None = None,
        flight_events: FlightEventHook | None = None,
        on_tick: Callable[[], None] | None = None,
    ) -> None:
        self.link = link
        self.on_tick = on_tick
        self.options = WatchOptions() if options is None else options
        self.on_event = on_event or (lambda _e: None)
        self.record = record
        self.splitter = FrameSplitter()
        self.stream = VehicleStream(self.options.axis, self.options.system_id, self.options.mapping)
        self.detector = LiveDetector(self.stream, self.options.live, flight_events)
        #: The latest events (at most :data:`_EVENTS_KEPT`; all of them went to ``on_event``).
        self.events: deque[WatchEvent] = deque(maxlen=_EVENTS_KEPT)
        self.link_state = "listening"
        self.recorded_frames = 0
        self._ids = watched_ids()
        self._hb_id = next(k for k, v in self._ids.items() if v == "HEARTBEAT")
        self._start = time.monotonic()
        #: Timeouts on the log's receive times (a replay) instead of the wall clock.
        self._log_clock = bool(getattr(link, "log_clock", False))
        self._t0 = math.nan if self._log_clock else self._start
        self._last_rx = self._t0
        self._last_hb = math.nan
        self._hb_lost = False
        self._missing_at = -math.inf
        self._damage_seen = 0
        self._damage_at = -math.inf
        self._vehicle_announced = False
        self._gcs_hb_at = -math.inf
        mav = dialect().MAVLink(None, srcSystem=_GCS_SYSTEM, srcComponent=_GCS_COMPONENT)
        # MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID: how a ground station tells a udpout peer where it is
        self._gcs_heartbeat: bytes = mav.heartbeat_encode(6, 8, 0, 0, 4).pack(mav)

    # -- events --------------------------------------------------------------------------------
    def _emit(self, event: WatchEvent) -> None:
        self.events.append(event)
        self.on_event(event)
        if event.event == "pio_onset" and self.options.notify:
            self._notify(event)

    def _link(self, state: str, text: str, **extra: object) -> None:
        self.link_state = state if state in ("listening", "up", "lost") else self.link_state
        data: dict[str, object] = {
            "state": state,
            "text": text,
            "wall_s": time.monotonic() - self._start,
        }
        data.update(extra)
        self._emit(WatchEvent("link", self.stream.last_time_s, data))

    def _notify(self, event: WatchEvent) -> None:
        mav = dialect().MAVLink(None, srcSystem=_GCS_SYSTEM, srcComponent=_GCS_COMPONENT)
        freq = event.data.get("frequency_rad_s")
        text = f"PIO warning {freq:.1f} rad/s" if isinstance(freq, float) else "PIO warning"
        msg = mav.statustext_encode(4, text.encode("ascii")[:50])  # 4: MAV_SEVERITY_WARNING
        self.link.write(msg.pack(mav))

    # -- the loop ------------------------------------------------------------------------------
    def run(self, stop: threading.Event | None = None) -> WatchEvent:
        """Watch until the link ends (a replay, a closed TCP connection), ``idle_exit_s`` of silence,
        ``stop`` or Ctrl-C; close the open episodes and return the summary (also emitted)."""
        text = getattr(self.link, "listening_text", None) or f"listening on {self.link.connection}"
        self._link("listening", text)
        try:
            self._loop(stop)
        except KeyboardInterrupt:
            self._link("ended", "interrupted (Ctrl-C)")
        finally:
            for event in self.detector.finish():
                self._emit(event)
        summary = WatchEvent("summary", self.stream.last_time_s, self.summary())
        self._emit(summary)
        return summary

    def _loop(self, stop: threading.Event | None) -> None:
        while stop is None or not stop.is_set():
            data = self.link.read(_READ_TIMEOUT_S)
            now = time.monotonic()
            if self.link.connection.kind == "udpout" and now - self._gcs_hb_at >= 1.0:
                self._gcs_hb_at = now
                self.link.write(self._gcs_heartbeat)
            if self._log_clock:
                now = self._replay_clock(data)
            if data:
                self._receive(data, now)
            elif getattr(self.link, "finished", False):
                ended = (
                    "the replay is over"
                    if self.link.connection.host == "replay"
                    else "the other end closed the connection"
                )
                self._link("ended", ended)
                return
            if self.on_tick is not None:
                self.on_tick()
            if self._timeouts(now):
                self._link("ended", f"no data for {self.options.idle_exit_s:g} s (--idle-exit)")
                return

    def _replay_clock(self, data: bytes) -> float:
        """The log's receive time the replay has reached (its last frame's). [s]"""
        stamps: list[int] = list(getattr(self.link, "last_stamps", ()))
        if not data or not stamps:
            return self._last_rx
        if math.isnan(self._t0):
            self._t0 = self._last_rx = stamps[0] / 1e6
        return stamps[-1] / 1e6

    def _back(self, now: float) -> None:
        """Bytes at ``now`` (wall, or the log's receive time in a replay): a lost link recovers."""
        if self.link_state == "lost":
            self._link(
                "recovered",
                f"bytes again after {now - self._last_rx:.1f} s of silence",
                silence_s=now - self._last_rx,
            )
        self.link_state = "up"
        self._last_rx = now

    def _receive(self, data: bytes, now: float) -> None:
        if not self._log_clock:
            self._back(now)
        frames = self.splitter.feed(data, datagram=self.link.datagram)
        stamps: list[int] = list(getattr(self.link, "last_stamps", ()))
        if len(stamps) != len(frames):
            stamps = (
                [stamps[-1]] * len(frames)
                if self._log_clock and stamps
                else [round(time.time() * 1e6)] * len(frames)
            )
        stream, detector = self.stream, self.detector
        opt = self.options
        quiet_s = min(opt.link_timeout_s, opt.heartbeat_timeout_s)
        for frame, stamp in zip(frames, stamps, strict=True):
            if self._log_clock:
                # a replay: the silence before each frame on the log's own receive times
                t = stamp / 1e6
                if t - self._last_rx > quiet_s or t - self._last_hb > opt.heartbeat_timeout_s:
                    self._timeouts(t)
                self._back(t)
            if self.record is not None:
                self.record.write(struct.pack(">Q", stamp) + frame.raw)
                self.recorded_frames += 1
            stream.handle(frame)
            if frame.msgid == self._hb_id and frame.sysid == stream.system_id:
                if self._hb_lost:
                    self._hb_lost = False
                    self._link("heartbeat", "the vehicle's HEARTBEAT is back")
                self._last_hb = stamp / 1e6 if self._log_clock else now
            if not self._vehicle_announced and stream.origin_ms is not None:
                self._announce(now)
            if detector.due(stream.last_time_s):
                self._analyse()
        self._analyse()
        damaged = sum(self.splitter.counts.skipped().values()) + self.splitter.counts.unknown_id
        if damaged > self._damage_seen and now - self._damage_at >= self.options.damage_every_s:
            c = self.splitter.counts
            self._link(
                "damaged",
                f"skipped {c.garbage_bytes} garbage bytes, {c.bad_checksum} bad checksums, "
                f"{c.unknown_id} unknown message ids, {c.truncated} truncated frames so far",
                **c.to_dict(),
            )
            self._damage_seen = damaged
            self._damage_at = now

    def _announce(self, now: float) -> None:
        self._vehicle_announced = True
        self._last_hb = now if math.isnan(self._last_hb) else self._last_hb
        assert self.stream.origin_ms is not None
        self._link(
            "vehicle",
            f"vehicle is system {self.stream.system_id} (sending ATTITUDE)",
            system_id=self.stream.system_id,
            time_origin_s=self.stream.origin_ms / 1000.0,
        )

    def _analyse(self) -> None:
        att, stick, surface = self.stream.take()
        extra = self.stream.take_extra()
        if att or stick or surface or extra:
            self.detector.push(att, stick, surface, extra)
        for event in self.detector.step():
            self._emit(event)

    def _timeouts(self, now: float) -> bool:
        opt = self.options
        silence = now - self._last_rx
        if self.link_state == "up" and silence > opt.link_timeout_s:
            self._link("lost", f"no data for {silence:.1f} s", silence_s=silence)
        if (
            self._vehicle_announced
            and not self._hb_lost
            and not math.isnan(self._last_hb)
            and now - self._last_hb > opt.heartbeat_timeout_s
        ):
            self._hb_lost = True
            self._link(
                "heartbeat_timeout",
                f"no HEARTBEAT from system {self.stream.system_id} for {now - self._last_hb:.1f} s",
            )
        waited = now - self._t0
        if waited > opt.heartbeat_timeout_s and now - self._missing_at >= opt.missing_repeat_s:
            missing = self._missing()
            if missing:
                self._missing_at = now
                self._link("missing", f"{missing}; still waiting", waited_s=waited)
        return opt.idle_exit_s is not None and silence > opt.idle_exit_s

    def _not_judged_reason(self) -> str:
        """Why no window could be analysed: what the stream lacks, or the detector's reason."""
        return self._missing() or self.detector.reason or "no window could be analysed"

    def _missing(self) -> str:
        seen = self.stream.counts.messages
        others = self.stream.counts.other_systems
        if self.stream.origin_ms is None:
            got = (
                ", ".join(f"{k} x{v}" for k, v in sorted(self.splitter_types().items()))
                or "no MAVLink frame"
            )
            who = f" from system {self.options.system_id}" if self.options.system_id is not None else ""
            return f"no ATTITUDE{who} yet (received: {got})"
        mapped = self.stream.mapping.stick if self.stream.mapping else None
        if mapped is not None and not self.stream.stick_samples:
            return (
                f"no {mapped.source} for system {self.stream.system_id} (the --map stick): the "
                "stick is missing, no PIO can be detected"
            )
        if mapped is None and not seen.get("RC_CHANNELS") and not seen.get("RC_CHANNELS_RAW"):
            extra = f"; frames from other systems {sorted(others)}" if others else ""
            return (
                f"no RC_CHANNELS or RC_CHANNELS_RAW from system {self.stream.system_id}: the stick is "
                f"missing, no PIO can be detected{extra}"
            )
        return ""

    def splitter_types(self) -> dict[str, int]:
        """Frames per message name and system (before the vehicle is known)."""
        out = {f"frames from system {k}": v for k, v in self.stream.counts.other_systems.items()}
        out.update(self.stream.pre_vehicle)
        out.update(
            {
                f"{k} from system {self.stream.system_id}": v
                for k, v in self.stream.counts.messages.items()
            }
        )
        return out

    def summary(self) -> dict[str, object]:
        """The ``summary`` event's fields."""
        eps = [e.to_dict() for e in self.detector.episodes if e.confirmed]
        retracted = [e.number for e in self.detector.episodes if not e.confirmed]
        sc = self.stream.counts
        return {
            "pio": bool(eps),
            "judged": self.detector.judged,
            "not_judged_reason": None if self.detector.judged else self._not_judged_reason(),
            "episodes": eps,
            "retracted_warnings": retracted,
            "flight_events": list(self.detector.flight_events_seen.values()),
            "duration_s": self.stream.last_time_s if self.stream.origin_ms is not None else 0.0,
            "wall_s": time.monotonic() - self._start,
            "system_id": self.stream.system_id,
            "time_origin_s": None if self.stream.origin_ms is None else self.stream.origin_ms / 1000.0,
            "axis": self.options.axis,
            "stick_sign": self.detector.stick_sign,
            "analyses": self.detector.analyses,
            "frames": self.splitter.counts.to_dict(),
            "messages": dict(sc.messages),
            "before_vehicle": dict(self.stream.pre_vehicle),
            "other_systems": {str(k): v for k, v in sc.other_systems.items()},
            "late_or_duplicate": sc.late_or_duplicate,
            "clock_resets": sc.clock_resets,
            "recorded_frames": self.recorded_frames,
            "rate_saturation": None
            if self.detector.saturation is None
            else self.detector.saturation.to_dict(),
        }
