"""Play a log as if it were a live link: ``--replay LOG --speed X``.

A tlog is played frame by frame from its own entries, at its own receive times divided by
``speed`` (``speed`` 0: as fast as the watcher takes them). Any other log the readers support
(DataFlash .bin, CSV, ULog, ...) is read with :func:`parsers.read_log` and written by the tlog
writer (:func:`parsers.writers.tlog.write_tlog`) as the MAVLink frames of what the watcher reads,
into a temporary file that is then played the same way:

- each message at the log's own sample times of its first signal (:data:`_GROUPS`): ATTITUDE,
  RC_CHANNELS, SERVO_OUTPUT_RAW (the surface, its position where the log has one, and the
  motors), ATTITUDE_TARGET (the desired attitude); EXTENDED_SYS_STATE with the landed state;
- ``time_boot_ms`` on the log's own clock (``LogRecord.time_origin_s``), the attitude's first
  sample also sent at the record's ``t = 0`` where it comes within one interval of it, so that
  the stream clock is the record's;
- the log's parameters (PARAM_VALUE), with an output function for a carried surface or motor the
  log does not assign and a fine calibration (:data:`_FINE_PWM`) for a channel it does not
  calibrate;
- HEARTBEAT with the vehicle's type, its ArduPilot modes (where MAVLink's table for the type names
  each as the log does) and its arming; where the mode is not known, from MAV_AUTOPILOT_INVALID,
  which names neither a mode nor an arming state (the watcher and the tlog reader read none);
- the log's texts (STATUSTEXT).

What has no message the watcher reads (a tracking target, the rate controllers' outputs, PX4's
mode names) is not sent. The frames go through the same framing, checks and decoding as a
socket's bytes.
"""

from __future__ import annotations

import math
import struct
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import numpy.typing as npt

from parsers import LogError, LogRecord, read_log
from parsers.record import MAX_MOTORS, FloatArray
from parsers.writers import FlightHistory
from parsers.writers.tlog import write_tlog

from .connection import Connection
from .errors import WatchError

__all__ = ["ReplayLink", "tlog_entries"]

_CHUNK = 1 << 20
_MAX_ENTRY = 8 + 10 + 255 + 2 + 13
#: Most bytes one read returns (the frames that are due, joined).
_BATCH_BYTES = 4096


def tlog_entries(path: Path) -> Iterator[tuple[int, bytes]]:
    """(receive time [us], frame bytes) of each tlog entry, read in chunks.

    Entries are walked by their declared lengths; where a marker is missing the walk moves on one
    byte (the frame checks downstream count whatever is damaged).
    """
    with path.open("rb") as fh:
        buf = b""
        eof = False
        pos = 0
        while True:
            if not eof and len(buf) - pos < _MAX_ENTRY + 8:
                more = fh.read(_CHUNK)
                eof = not more
                buf = buf[pos:] + more
                pos = 0
            if len(buf) - pos < 10:
                return
            marker = buf[pos + 8]
            if marker == 0xFE:
                length = 6 + buf[pos + 9] + 2
            elif marker == 0xFD and len(buf) - pos >= 11:
                length = 10 + buf[pos + 9] + 2 + (13 if buf[pos + 10] & 1 else 0)
            else:
                pos += 1
                continue
            (stamp,) = struct.unpack_from(">Q", buf, pos)
            frame = buf[pos + 8 : pos + 8 + length]
            pos += 8 + length
            yield stamp, frame


def _is_tlog(path: Path) -> bool:
    from parsers.sniff import detect_format

    try:
        return detect_format(path) == "mavlink-tlog"
    except (LogError, OSError):
        return False


#: The signals a replay carries, by the MAVLink message that carries them: each message is sent at
#: the samples of its first signal the log has, its others interpolated onto those times.
_GROUPS: dict[str, tuple[str, ...]] = {
    "ATTITUDE": ("pitch", "roll", "pitch_rate", "roll_rate"),
    "RC_CHANNELS": ("stick_pitch", "stick_roll"),
    "SERVO_OUTPUT_RAW": (
        "elevator_cmd",
        "aileron_cmd",
        *(f"motor_{n}" for n in range(1, MAX_MOTORS + 1)),
    ),
    "ATTITUDE_TARGET": ("pitch_desired", "roll_desired"),
}
#: A surface's position, which the servo output carries where the log has it: the offline
#: rate-saturation check reads the position before the command, and MAVLink has no message for it.
_POSITION = {"elevator_cmd": "elevator", "aileron_cmd": "aileron"}
#: The surface command's SERVOn_FUNCTION (elevator 19, aileron 4) and the output it takes when
#: the log's parameters name none.
_SURFACE_FUNCTION = {"elevator_cmd": (19.0, 2), "aileron_cmd": (4.0, 1)}
_MOTOR_FUNCTION_0 = 32
#: The calibration (MIN, TRIM, MAX) [us] written for a channel the log does not calibrate (its
#: signal normalised, a CSV's): MAVLink's whole microseconds then step by 1/32000 of full scale,
#: not the 1/400 of a usual 1100-1900 us channel, which would quantise a slow surface's rate.
_FINE_PWM = (1000.0, 33000.0, 65000.0)
#: MAV_TYPE by the word of an ArduPilot firmware string, and of a Copter's ``Frame:`` message.
_ARDUPILOT_TYPES = {"Plane": 1, "Rover": 10, "Sub": 12, "Tracker": 5, "Blimp": 7}
_COPTER_FRAMES = {
    "QUAD": 2, "HEXA": 13, "Y6": 13, "OCTA": 14, "OCTAQUAD": 14, "TRI": 15, "HELI": 4,
    "DODECAHEXA": 29, "DECA": 35, "COAX": 3,
}  # fmt: skip
_QUADROTOR, _GENERIC, _ARDUPILOT, _INVALID = 2, 0, 3, 8


def _frame(record: LogRecord) -> str:
    """A Copter log's ``Frame: QUAD`` message's frame (``"QUAD"``), or ""."""
    for e in record.events:
        if e.kind == "text" and e.text.startswith("Frame:"):
            return e.text.split(":", 1)[1].strip()
    return ""


def _vehicle_type(record: LogRecord) -> int | None:
    """The MAV_TYPE of an ArduPilot log's vehicle (its firmware string), or None.

    A Copter whose frame the log does not name is sent as a quadrotor (every Copter type shares
    one mode table; the type only names the frame).
    """
    name = record.vehicle
    if not name.startswith(("Ardu", "APM:")):
        return None
    if "Copter" in name or "Heli" in name:
        words = _frame(record).split()
        frame = words[0].upper() if words else ("HELI" if "Heli" in name else "")
        return _COPTER_FRAMES.get(frame, _QUADROTOR)
    return next((v for k, v in _ARDUPILOT_TYPES.items() if k in name), None)


def _modes(record: LogRecord, mav_type: int | None, t0: float) -> tuple[tuple[float, int], ...]:
    """The log's mode changes as HEARTBEAT custom modes, or () where they cannot be carried.

    An ArduPilot mode event reads ``"LOITER (5)"``; it is carried where its number names the same
    mode in MAVLink's table for the vehicle's type (every event, or none: a partly known mode
    history would name a wrong mode in between).
    """
    from parsers._mavlink_dialect import mode_name

    from ..detect.modes import mode_name as event_mode

    events = [e for e in record.events if e.kind == "mode"]
    if mav_type is None or not events:
        return ()
    out: list[tuple[float, int]] = []
    for e in events:
        words = e.text.split()
        number = words[-1].strip("()") if len(words) >= 2 else ""
        if not number.isdigit():
            return ()
        named = mode_name(mav_type, _ARDUPILOT, 1, int(number))
        if named.upper() != event_mode(e.text):
            return ()
        out.append((max(e.time_s - t0, 0.0), int(number)))
    return tuple(out)


def _arming(record: LogRecord, t0: float) -> tuple[tuple[float, bool], ...]:
    """The ``armed`` step signal as (time [s], armed) changes."""
    armed = record.signals.get("armed")
    if armed is None or armed.samples == 0:
        return ()
    out: list[tuple[float, bool]] = []
    for t, v in zip(armed.time_s.tolist(), armed.values.tolist(), strict=True):
        state = bool(v > 0.5)
        if math.isfinite(t) and math.isfinite(v) and (not out or out[-1][1] != state):
            out.append((max(t - t0, 0.0), state))
    return tuple(out)


def _parameters(record: LogRecord, signals: dict[str, FloatArray]) -> dict[str, float]:
    """The log's parameters, with what the watcher needs to read the carried signals back: each
    carried surface's and motor's output function where the log names none, and a fine
    calibration (:data:`_FINE_PWM`) for a stick or surface channel the log does not calibrate."""
    from parsers.mapping import ardupilot_channels, motor_channels

    params = dict(record.parameters)
    ch = ardupilot_channels(params)
    taken = {*motor_channels(params).values()}
    for name, (function, output) in _SURFACE_FUNCTION.items():
        servo = ch.elevator_servo if name == "elevator_cmd" else ch.aileron_servo
        if name in signals and servo is None:
            params[f"SERVO{output}_FUNCTION"] = function
            taken.add(output)
    known = motor_channels(params)
    for n, out_ch in motor_channels(params, _frame(record)).items():
        if f"motor_{n}" in signals and n not in known and out_ch not in taken:
            params[f"SERVO{out_ch}_FUNCTION"] = float(_MOTOR_FUNCTION_0 + n)
    ch = ardupilot_channels(params)
    used = [f"RC{ch.pitch_rc}", f"RC{ch.roll_rc}"]
    used += [f"SERVO{n}" for n in (ch.elevator_servo, ch.aileron_servo) if n is not None]
    for prefix in used:
        alt = prefix.replace("SERVO", "RC")  # RCn_ before 2017 calibrated the outputs too
        if not any(all(f"{p}_{k}" in params for k in ("MIN", "TRIM", "MAX")) for p in (prefix, alt)):
            params.update(
                {f"{prefix}_{k}": v for k, v in zip(("MIN", "TRIM", "MAX"), _FINE_PWM, strict=True)}
            )
    return params


def _samples(record: LogRecord, name: str) -> tuple[FloatArray, FloatArray] | None:
    """A signal's finite samples (time [s], value), in the unit the watcher reads; None if absent."""
    sig = record.signals.get(name)
    if sig is None:
        return None
    ok = np.isfinite(sig.time_s)
    ts, vs = sig.time_s[ok], sig.values[ok]
    if np.count_nonzero(np.isfinite(vs)) < 2:
        return None
    if sig.unit != "1" and name.endswith("_cmd"):
        return None  # a surface deflection angle has no servo output to carry it
    if sig.unit != "1" and name.startswith("stick"):
        from ..detect import DetectConfig

        vs = np.clip(vs / DetectConfig().stick_full_scale_rad, -1.0, 1.0)
    return ts, vs


def _on(times: FloatArray, ts: FloatArray, vs: FloatArray) -> FloatArray:
    """``vs`` (NaN: a sample without a value) at ``times``: itself where ``times`` are its own,
    else its finite samples interpolated; NaN beyond one of its intervals outside its span."""
    if np.array_equal(times, ts):
        return vs
    ok = np.isfinite(vs)
    ts, vs = ts[ok], vs[ok]
    values = np.interp(times, ts, vs)
    grace = float(np.median(np.diff(ts)))
    values[(times < ts[0] - grace) | (times > ts[-1] + grace)] = np.nan
    return values


def _history(
    record: LogRecord, path: Path
) -> tuple[FlightHistory, float, dict[str, npt.NDArray[np.bool_]]]:
    """The record as a flight history whose signals keep their own sample times (NaN between), and
    the log clock at its start [s].

    The time axis is the union of the sample times of each message's first signal
    (:data:`_GROUPS`). Where the attitude starts within one of its intervals after the record's
    ``t = 0``, its first sample is also sent at ``t = 0`` (so that the stream clock, which starts at
    the first ATTITUDE, is the record's); else the history starts at the attitude's first sample.
    """
    attitude = _samples(record, "pitch") or _samples(record, "roll")
    if attitude is None:
        raise WatchError(f"{path}: the log has fewer than two pitch or roll samples to replay.")
    groups: list[tuple[str, FloatArray, dict[str, FloatArray]]] = []
    for message, names in _GROUPS.items():
        present = {
            n: got
            for n in names
            if (got := _samples(record, _POSITION.get(n, n)) or _samples(record, n)) is not None
        }
        if not present:
            continue
        times = next(iter(present.values()))[0]
        values = {n: _on(times, ts, vs) for n, (ts, vs) in present.items()}
        if message == "ATTITUDE":
            first, dt = float(times[0]), float(np.median(np.diff(times)))
            if 0.0 < first < dt:
                times = np.concatenate([[0.0], times])
                values = {n: np.concatenate([v[:1], v]) for n, v in values.items()}
        groups.append((message, times, values))
    t0 = float(groups[0][1][0])
    grid = np.unique(np.concatenate([g[1] for g in groups]))
    grid = grid[grid >= t0]
    signals: dict[str, FloatArray] = {}
    sent_at: dict[str, npt.NDArray[np.bool_]] = {}
    for message, times, values in groups:
        keep = times >= t0
        at = np.searchsorted(grid, times[keep])
        sent_at[message] = np.zeros(grid.size, dtype=bool)
        sent_at[message][at] = True
        for name, v in values.items():
            col = np.full(grid.size, np.nan)
            col[at] = v[keep]
            signals[name] = col
    landed = record.signals.get("landed")
    if landed is not None and landed.samples:
        k = np.searchsorted(landed.time_s, grid, side="right") - 1
        signals["landed"] = np.where(k >= 0, landed.values[np.clip(k, 0, None)], np.nan)
        sent_at["EXTENDED_SYS_STATE"] = sent_at["ATTITUDE"] & np.isfinite(signals["landed"])
    mav_type = _vehicle_type(record)
    modes = _modes(record, mav_type, t0)
    known = bool(modes)
    origin = record.time_origin_s
    history = FlightHistory(
        grid - t0,
        signals,
        start_time_unix_s=(record.start_time_unix_s or 1_700_000_000.0) + t0,
        parameters=_parameters(record, signals),
        texts=tuple((max(e.time_s - t0, 0.0), e.text) for e in record.events if e.kind == "text"),
        modes=modes,
        vehicle_type=mav_type if known and mav_type is not None else _GENERIC,
        autopilot=_ARDUPILOT if known else _INVALID,
        arming=_arming(record, t0) if known else (),
    )
    return history, (0.0 if origin is None else origin) + t0, sent_at


def _as_tlog(record: LogRecord, path: Path, workdir: Path) -> Path:
    """A non-tlog log written as a tlog of what the watcher reads (see module docstring)."""
    history, boot_s, sent_at = _history(record, path)
    out = workdir / "replay.tlog"
    write_tlog(
        out,
        history,
        rc_every=1,
        gcs_id=None,
        boot_time_s=boot_s,
        default_parameters=False,
        exact_heartbeats=True,
        sent_at=sent_at,
    )
    return out


class ReplayLink:
    """A log played as a link (see module docstring); ``read`` returns the frames that are due.

    Parameters
    ----------
    path
        The log.
    speed
        Real-time factor (10: ten times faster than the log); 0 plays as fast as possible.
    """

    datagram = True
    #: The session measures timeouts on the log's receive times (``last_stamps``), not the wall.
    log_clock = True

    def __init__(self, path: str | Path, speed: float = 1.0) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise WatchError(
                f"{self.path}: does not exist or is not a regular file; give a log to replay."
            )
        if not (speed >= 0 and math.isfinite(speed)):
            raise WatchError(
                f"--speed must be 0 (as fast as possible) or a positive factor, got {speed}."
            )
        self.speed = speed
        self.connection = Connection("udpin", host="replay", port=0)
        pace = "as fast as possible" if speed == 0 else f"at {speed:g}x real time"
        #: What the session says where a link says "listening on ...".
        self.listening_text = f"replaying {self.path.name} {pace}"
        self._tmp: tempfile.TemporaryDirectory[str] | None = None
        #: The replayed log's vehicle as its reader names it ("" for a tlog, whose frames say it).
        self.vehicle = ""
        source = self.path
        if not _is_tlog(self.path):
            self._tmp = tempfile.TemporaryDirectory(prefix="pio-inspect-replay-")
            try:
                record = read_log(self.path)
                source = _as_tlog(record, self.path, Path(self._tmp.name))
            except LogError as exc:
                self.close()
                raise WatchError(str(exc)) from exc
            except WatchError:
                self.close()
                raise
            self.vehicle = record.vehicle
        self._entries = tlog_entries(source)
        self._t0_us: int | None = None
        self._wall0 = 0.0
        self.finished = False
        self.last_stamp_us = 0
        self._pending: tuple[int, bytes] | None = None
        #: The receive time of each frame of the last read (the log's own). [us]
        self.last_stamps: list[int] = []

    def __str__(self) -> str:
        return f"replay of {self.path}"

    def read(self, timeout_s: float) -> bytes:
        """The frames whose time has come, after waiting for the first of them.

        At most :data:`_BATCH_BYTES` at once; b"" and ``finished`` at the end of the log.
        ``last_stamps`` holds each frame's receive time (the log's), for a recording.
        """
        out: list[bytes] = []
        size = 0
        if self._pending is not None:
            stamp, frame = self._pending
            self._pending = None
        else:
            try:
                stamp, frame = next(self._entries)
            except StopIteration:
                self.finished = True
                return b""
        if self._t0_us is None:
            self._t0_us = stamp
            self._wall0 = time.monotonic()
        if self.speed > 0:
            while (wait := self._due(stamp) - time.monotonic()) > 0:
                time.sleep(min(wait, 0.5))
        self.last_stamps = []
        while True:
            out.append(frame)
            size += len(frame)
            self.last_stamp_us = stamp
            self.last_stamps.append(stamp)
            if size >= _BATCH_BYTES:
                break
            try:
                stamp, frame = next(self._entries)
            except StopIteration:
                break
            if self.speed > 0 and self._due(stamp) > time.monotonic():
                self._pending = (stamp, frame)
                break
        return b"".join(out)

    def _due(self, stamp_us: int) -> float:
        assert self._t0_us is not None
        return self._wall0 + (stamp_us - self._t0_us) / 1e6 / self.speed

    def write(self, data: bytes) -> None:
        """A replay has no one to send to."""

    def close(self) -> None:
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None
