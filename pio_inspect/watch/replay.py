"""Play a log as if it were a live link: ``--replay LOG --speed X``.

A tlog is played frame by frame from its own entries, at its own receive times divided by
``speed`` (``speed`` 0: as fast as the watcher takes them). Any other log the readers support
(DataFlash .bin, CSV, ULog, ...) is read with :func:`parsers.read_log`, its canonical signals laid
on the attitude's time grid and written as MAVLink frames by the tlog writer
(:func:`parsers.writers.tlog.write_tlog`, ATTITUDE on every sample, RC_CHANNELS on every one), into a
temporary file that is then played the same way. The frames go through the same framing, checks
and decoding as a socket's bytes.
"""

from __future__ import annotations

import math
import struct
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from parsers import LogError, read_log
from parsers.record import FloatArray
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


def _as_tlog(path: Path, workdir: Path) -> Path:
    """Any supported log, its attitude and stick written as a tlog (see module docstring)."""
    record = read_log(path)
    names = ("pitch", "roll", "pitch_rate", "roll_rate", "stick_pitch", "stick_roll")
    base = record.signals.get("pitch") or record.signals.get("roll")
    if base is None:
        raise WatchError(f"{path}: the log has no pitch or roll attitude to replay.")
    t = base.time_s[np.isfinite(base.time_s)]
    if t.size < 2:
        raise WatchError(f"{path}: fewer than two attitude samples; nothing to replay.")
    dt = float(np.median(np.diff(t)))
    grid = np.arange(float(t[0]), float(t[-1]) + 0.5 * dt, dt)
    signals: dict[str, FloatArray] = {}
    for name in names:
        sig = record.signals.get(name)
        if sig is None:
            continue
        ok = np.isfinite(sig.values) & np.isfinite(sig.time_s)
        if np.count_nonzero(ok) < 2:
            continue
        values = np.interp(grid, sig.time_s[ok], sig.values[ok])
        if name.startswith("stick") and sig.unit != "1":
            from ..detect import DetectConfig

            values = np.clip(values / DetectConfig().stick_full_scale_rad, -1.0, 1.0)
        signals[name] = values
    out = workdir / "replay.tlog"
    write_tlog(out, FlightHistory(grid - grid[0], signals), rc_every=1, gcs_id=None)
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
        source = self.path
        if not _is_tlog(self.path):
            self._tmp = tempfile.TemporaryDirectory(prefix="pio-inspect-replay-")
            try:
                source = _as_tlog(self.path, Path(self._tmp.name))
            except LogError as exc:
                raise WatchError(str(exc)) from exc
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
