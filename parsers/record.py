"""The typed record every reader produces: canonical time series, events, parameters, damage.

Conventions
-----------
- Time is float64 seconds from the log's first sample (``LogRecord.start_time_unix_s`` keeps the
  absolute start where the log has one, ``LogRecord.time_origin_s`` the log's own clock, e.g. the
  vehicle's boot clock, at ``t = 0``). Readers keep the format's integer clock internally and
  convert once.
- Values are SI: rad, rad/s; stick and servo channels normalised to [-1, 1] have unit ``"1"``.
- Every signal names its provenance (``"ATTITUDE.pitch"``, ``"RCIN.C2"``) so a user can check it.
- Damage is never silent: each repair or skip is a :class:`Diagnostic` with a count and, where it
  applies, the byte offset or line of its first occurrence.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt

__all__ = [
    "CANONICAL_SIGNALS",
    "FORMATS",
    "MAX_MOTORS",
    "Diagnostic",
    "Event",
    "FloatArray",
    "LogFormat",
    "LogRecord",
    "Segment",
    "Signal",
]

FloatArray = npt.NDArray[np.float64]

LogFormat = Literal["mavlink-tlog", "ardupilot-bin", "csv", "mcap", "rosbag1", "rosbag2", "ulog"]
FORMATS: tuple[LogFormat, ...] = (
    "mavlink-tlog",
    "ardupilot-bin",
    "csv",
    "mcap",
    "rosbag1",
    "rosbag2",
    "ulog",
)

#: Motor outputs kept as canonical ``motor_1`` ... ``motor_<MAX_MOTORS>``.
MAX_MOTORS = 8

#: Canonical signal names and their SI unit ("1" is a normalised stick or servo value in [-1, 1];
#: stick and surface signals may instead be "rad" where the source gives a deflection angle).
CANONICAL_SIGNALS: dict[str, str] = {
    "stick_pitch": "1",
    "stick_roll": "1",
    "pitch": "rad",
    "roll": "rad",
    "pitch_rate": "rad/s",
    "roll_rate": "rad/s",
    "pitch_target": "rad",
    "roll_target": "rad",
    "elevator_cmd": "1",
    "aileron_cmd": "1",
    "elevator": "1",
    "aileron": "1",
    # The autopilot's own loop (flight events, pio_inspect.events): what it asked for, what it did.
    "pitch_desired": "rad",
    "roll_desired": "rad",
    "pitch_rate_out": "1",
    "roll_rate_out": "1",
    "armed": "1",
    "landed": "1",
    **{f"motor_{n}": "us" for n in range(1, MAX_MOTORS + 1)},
}

DiagnosticKind = Literal[
    "bad-frames",  # frames or records that failed a checksum or could not be decoded
    "skipped-bytes",  # bytes between valid frames (garbage, zeroed regions)
    "truncated",  # the file ends inside a frame or record
    "duplicates",  # repeated frames or rows removed
    "time-anomaly",  # outlier or non-monotonic timestamps, dropped or split into segments
    "bad-cells",  # CSV cells that could not be parsed as numbers
    "bad-format-def",  # DataFlash FMT records rejected
    "unknown-messages",  # message ids the dialect does not know
    "no-signal",  # a canonical signal the analysis wants is absent
    "library-chatter",  # lines a library printed, captured and counted
    "note",  # information, not damage
]


@dataclass(frozen=True)
class Diagnostic:
    """One entry of a log's damage ledger.

    Attributes
    ----------
    kind
        What happened (see ``DiagnosticKind``).
    message
        A sentence for the user.
    count
        How many frames, bytes, rows or cells it concerns.
    offset
        Byte offset of the first occurrence, where it applies.
    line
        1-based line of the first occurrence (CSV), where it applies.
    damage
        True when the input was damaged (the CLI then exits with status 3); False for notes.
    """

    kind: DiagnosticKind
    message: str
    count: int = 1
    offset: int | None = None
    line: int | None = None
    damage: bool = True

    def to_dict(self) -> dict[str, object]:
        out: dict[str, object] = {"kind": self.kind, "message": self.message, "count": self.count}
        if self.offset is not None:
            out["offset"] = self.offset
        if self.line is not None:
            out["line"] = self.line
        out["damage"] = self.damage
        return out


@dataclass(frozen=True)
class Signal:
    """One canonical time series.

    Attributes
    ----------
    name
        Canonical name (a key of ``CANONICAL_SIGNALS``) or, for extra streams, ``"raw:<source>"``.
    time_s
        Sample times, seconds from the log's start, non-decreasing. [s]
    values
        Sample values in ``unit``.
    unit
        ``"rad"``, ``"rad/s"`` or ``"1"`` (normalised).
    source
        Provenance: message or topic and field, e.g. ``"RC_CHANNELS.chan2_raw"``.
    """

    name: str
    time_s: FloatArray
    values: FloatArray
    unit: str
    source: str

    def __post_init__(self) -> None:
        if self.time_s.shape != self.values.shape or self.time_s.ndim != 1:
            raise ValueError(
                f"signal {self.name!r}: time and values must be 1-D of one length, "
                f"got {self.time_s.shape} and {self.values.shape}"
            )

    @property
    def samples(self) -> int:
        return int(self.time_s.size)

    @property
    def rate_hz(self) -> float:
        """Median sample rate. [Hz] (0.0 with fewer than two samples)."""
        if self.time_s.size < 2:
            return 0.0
        dt = np.diff(self.time_s)
        dt = dt[dt > 0]
        if dt.size == 0:
            return 0.0
        return float(1.0 / np.median(dt))


@dataclass(frozen=True)
class Event:
    """A discrete event: a mode change, a STATUSTEXT, a reboot.

    Attributes
    ----------
    time_s
        When, seconds from the log's start. [s]
    kind
        ``"mode"``, ``"text"``, ``"reboot"``, ``"arm"`` or ``"other"``.
    text
        The event as the log gives it (untrusted: escape before display).
    source
        Provenance, e.g. ``"HEARTBEAT.custom_mode"``.
    """

    time_s: float
    kind: str
    text: str
    source: str


@dataclass(frozen=True)
class Segment:
    """A stretch of the log on one continuous vehicle clock (a reboot or clock step starts a new one).

    Attributes
    ----------
    start_s, end_s
        Bounds on the record's time axis. [s]
    reason
        Why this segment starts (``"start"``, ``"reboot"``, ``"clock-step"``).
    """

    start_s: float
    end_s: float
    reason: str = "start"


@dataclass(frozen=True)
class LogRecord:
    """Everything pio-inspect uses from one log.

    Attributes
    ----------
    file
        The path as given.
    format
        One of ``FORMATS``.
    signals
        Canonical signals by name (only those the log has).
    events
        Mode changes, texts and reboots in time order.
    parameters
        Vehicle parameters by name (ArduPilot PARAM_VALUE / PARM), as floats.
    diagnostics
        The damage ledger and notes.
    duration_s
        From the first to the last sample of any signal. [s]
    start_time_unix_s
        Absolute time of ``t = 0`` where the log has it (tlog receive clock, GPS), else None.
    time_origin_s
        The log's own clock at ``t = 0`` (the vehicle's boot clock for DataFlash, tlog and ULog,
        the recorder's log time for MCAP and ROS bags, the time column's first value for CSV),
        so a time ``t`` reads ``t + time_origin_s`` on the log's clock; None when unknown. [s]
    time_origin_clock
        What that clock is, for the user (``"boot clock (TimeMS)"``); "" when unknown.
    segments
        Continuous-clock segments; one when the log never rebooted.
    vehicle
        A short description (``"ArduPlane, system 1"``), or "" when unknown.
    message_counts
        Messages kept per message type or topic, for ``info``.
    """

    file: str
    format: LogFormat
    signals: dict[str, Signal]
    events: tuple[Event, ...] = ()
    parameters: dict[str, float] = field(default_factory=dict)
    diagnostics: tuple[Diagnostic, ...] = ()
    duration_s: float = 0.0
    start_time_unix_s: float | None = None
    segments: tuple[Segment, ...] = ()
    vehicle: str = ""
    message_counts: dict[str, int] = field(default_factory=dict)
    time_origin_s: float | None = None
    time_origin_clock: str = ""

    @property
    def damaged(self) -> bool:
        """True when any diagnostic records damage to the input."""
        return any(d.damage for d in self.diagnostics)

    def signal(self, name: str) -> Signal | None:
        return self.signals.get(name)

    def to_dict(self) -> dict[str, object]:
        """The ``info --json`` document of interfaces.md (values are not included)."""
        return {
            "file": self.file,
            "format": self.format,
            "duration_s": round(self.duration_s, 3),
            "start_time_unix_s": self.start_time_unix_s,
            "time_origin_s": self.time_origin_s,
            "time_origin_clock": self.time_origin_clock,
            "vehicle": self.vehicle,
            "signals": {
                name: {
                    "samples": s.samples,
                    "rate_hz": round(s.rate_hz, 2),
                    "unit": s.unit,
                    "source": s.source,
                }
                for name, s in self.signals.items()
            },
            "segments": [
                {"start_s": round(g.start_s, 3), "end_s": round(g.end_s, 3), "reason": g.reason}
                for g in self.segments
            ],
            "events": [
                {"time_s": round(e.time_s, 3), "kind": e.kind, "text": e.text, "source": e.source}
                for e in self.events
            ],
            "parameters": len(self.parameters),
            "message_counts": dict(self.message_counts),
            "diagnostics": [d.to_dict() for d in self.diagnostics],
            "damaged": self.damaged,
        }
