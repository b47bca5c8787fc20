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

import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal, overload

import numpy as np
import numpy.typing as npt

from .timed_text import TimedText

if TYPE_CHECKING:
    import pandas as pd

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
    "column_name",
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
    # The airspeed (true where the log gives it, else indicated): the criteria's nz needs it.
    "airspeed": "m/s",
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


#: Column-name suffix of each unit in :meth:`LogRecord.to_pandas`.
_UNIT_SUFFIX: dict[str, str] = {"rad": "rad", "rad/s": "rad_s", "1": "norm", "": ""}


def column_name(name: str, unit: str) -> str:
    """A signal's DataFrame column: its name and unit, ``pitch_rad``, ``pitch_rate_rad_s``.

    A normalised stick or surface (unit ``"1"``, values in [-1, 1]) ends in ``_norm``; a raw
    stream of unknown unit (``""``) keeps its name (``raw:PIDP.Tar``); another unit is appended
    with ``/`` as ``_`` (``raw:VFR_HUD.airspeed_m_s``).
    """
    suffix = _UNIT_SUFFIX.get(unit)
    if suffix is None:
        suffix = re.sub(r"[^0-9A-Za-z]+", "_", unit).strip("_")
    return f"{name}_{suffix}" if suffix else name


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
    timed
        The message with its times as data, where it names times (``message`` is then its text
        on t = 0 and may be left empty to be filled from it); the text output and the report show
        it on the chosen clock. Not part of the JSON.
    """

    kind: DiagnosticKind
    message: str = ""
    count: int = 1
    offset: int | None = None
    line: int | None = None
    damage: bool = True
    timed: TimedText | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        if self.timed is None:
            return
        plain = str(self.timed)
        if not self.message:
            object.__setattr__(self, "message", plain)
        elif self.message != plain:
            raise ValueError("a Diagnostic's message must be its timed text on t = 0")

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

    def rate_groups(self, names: Iterable[str] | None = None) -> dict[str, tuple[Signal, ...]]:
        """The signals grouped by their sample times (one group per message or stream).

        Signals share a group when their time arrays are equal. A group is named after its
        messages' common source prefix (``"ATTITUDE"`` for ``ATTITUDE.pitch`` and
        ``ATTITUDE.pitchspeed``), else after its rate (``"50 Hz"``); repeated names get ``" #2"``.

        Parameters
        ----------
        names
            The signals to include (canonical or ``raw:`` names); None for all.

        Raises
        ------
        KeyError
            A name is not a signal of the record.
        """
        chosen = list(self.signals) if names is None else list(names)
        missing = [n for n in chosen if n not in self.signals]
        if missing:
            raise KeyError(f"{self.file}: no signal {', '.join(map(repr, missing))} in the record")
        groups: list[list[Signal]] = []
        for name in chosen:
            sig = self.signals[name]
            for members in groups:
                if np.array_equal(members[0].time_s, sig.time_s):
                    members.append(sig)
                    break
            else:
                groups.append([sig])
        out: dict[str, tuple[Signal, ...]] = {}
        for members in groups:
            prefixes = {m.source.split(".", 1)[0] for m in members if "." in m.source}
            if len(prefixes) == 1 and all("." in m.source for m in members):
                label = prefixes.pop()
            else:
                label = f"{members[0].rate_hz:.3g} Hz"
            key, k = label, 1
            while key in out:
                k += 1
                key = f"{label} #{k}"
            out[key] = tuple(members)
        return out

    @overload
    def to_pandas(
        self,
        rate_hz: None = None,
        *,
        signals: Iterable[str] | None = None,
        max_gap_s: float | None = None,
    ) -> dict[str, pd.DataFrame]: ...

    @overload
    def to_pandas(
        self,
        rate_hz: float,
        *,
        signals: Iterable[str] | None = None,
        max_gap_s: float | None = None,
    ) -> pd.DataFrame: ...

    def to_pandas(
        self,
        rate_hz: float | None = None,
        *,
        signals: Iterable[str] | None = None,
        max_gap_s: float | None = None,
    ) -> dict[str, pd.DataFrame] | pd.DataFrame:
        """The signals as pandas DataFrames, indexed by ``time_s`` with units in the column names.

        Column names are :func:`column_name` (``pitch_rad``, ``pitch_rate_rad_s``,
        ``stick_pitch_norm``); ``df.attrs["units"]`` and ``df.attrs["sources"]`` map each column to
        its unit and provenance. The values are the record's own arrays (SI: rad, rad/s).

        Parameters
        ----------
        rate_hz
            None (the default) for one DataFrame per rate group (:meth:`rate_groups`), the samples
            as logged. A rate for one DataFrame on a uniform grid from the first to the last sample
            at that rate, each signal linearly interpolated. [Hz]
        signals
            The signals to include (canonical or ``raw:`` names); None for all.
        max_gap_s
            With ``rate_hz``: grid points between two samples of a signal further apart than this
            are NaN (a resampled column never bridges a gap in its signal), as are points outside
            the signal's span. None for three times the signal's median sample interval. [s]

        Returns
        -------
        dict of str to DataFrame, or DataFrame
            The groups by name, or the resampled frame.

        Raises
        ------
        ValueError
            ``rate_hz`` or ``max_gap_s`` is not a positive number, or the grid would hold more
            than ten times the record's samples (a clock jump makes the span huge: give a lower
            rate or pick the signals of one stretch).
        KeyError
            A name of ``signals`` is not a signal of the record.
        """
        import pandas as pd

        groups = self.rate_groups(signals)

        def frame(
            index: FloatArray, columns: dict[str, FloatArray], sigs: Iterable[Signal]
        ) -> pd.DataFrame:
            df = pd.DataFrame(columns, index=pd.Index(index, name="time_s"))
            members = list(sigs)
            df.attrs["units"] = {column_name(m.name, m.unit): m.unit for m in members}
            df.attrs["sources"] = {column_name(m.name, m.unit): m.source for m in members}
            return df

        if rate_hz is None:
            return {
                key: frame(
                    members[0].time_s,
                    {column_name(m.name, m.unit): m.values for m in members},
                    members,
                )
                for key, members in groups.items()
            }
        if not (np.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"rate_hz must be a positive number of Hz, got {rate_hz}")
        if max_gap_s is not None and not (np.isfinite(max_gap_s) and max_gap_s > 0):
            raise ValueError(f"max_gap_s must be a positive number of seconds, got {max_gap_s}")
        sigs = [m for members in groups.values() for m in members if m.samples]
        if not sigs:
            return frame(np.zeros(0), {}, ())
        t0 = min(float(m.time_s[0]) for m in sigs)
        t1 = max(float(m.time_s[-1]) for m in sigs)
        rows = int(np.floor((t1 - t0) * rate_hz + 1e-9)) + 1
        limit = max(10 * sum(m.samples for m in sigs), 1_000_000)
        if rows > limit:
            raise ValueError(
                f"{self.file}: {t1 - t0:.6g} s at {rate_hz:g} Hz is {rows} rows, more than ten times "
                "the record's samples; give a lower rate_hz or the signals of one stretch"
            )
        grid: FloatArray = t0 + np.arange(rows, dtype=np.float64) / rate_hz
        columns: dict[str, FloatArray] = {}
        for m in sigs:
            columns[column_name(m.name, m.unit)] = _resample(m, grid, max_gap_s)
        return frame(grid, columns, sigs)

    def to_dict(self) -> dict[str, object]:
        """The ``info --json`` document (docs/json.md; values are not included)."""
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


def _resample(sig: Signal, grid: FloatArray, max_gap_s: float | None) -> FloatArray:
    """``sig`` interpolated linearly onto ``grid``; NaN outside its span and inside its gaps."""
    t, v = sig.time_s, sig.values
    out: FloatArray = np.full(grid.shape, np.nan)
    if t.size == 0:
        return out
    if t.size == 1:
        out[grid == t[0]] = v[0]
        return out
    dt = np.diff(t)
    if max_gap_s is None:
        positive = dt[dt > 0]
        max_gap_s = 3.0 * float(np.median(positive)) if positive.size else np.inf
    inside = (grid >= t[0]) & (grid <= t[-1])
    out[inside] = np.interp(grid[inside], t, v)
    # the sample interval each grid point falls in; NaN where that interval is a gap
    after = np.clip(np.searchsorted(t, grid, side="right"), 1, t.size - 1)
    gap = (t[after] - t[after - 1]) > max_gap_s
    out[gap & inside & (grid != t[after - 1])] = np.nan
    return out
