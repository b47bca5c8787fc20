"""The reference tlog engine: pymavlink's ``mavlogfile`` and its own parser, one entry at a time.

pymavlink's ``mavlogfile`` opens the path as a regular file (``mavlink_connection`` is never used: it
runs some paths as programs and opens sockets for others). Two of its habits are disabled in the
adapter below: switching the process-wide protocol through the ``MAVLINK20`` environment variable
(the MAVLink 2 parser of our dialect reads MAVLink 1 frames too) and, after bad data, scanning
forward for a timestamp on its own (which can swallow the rest of a file). Instead the walk follows
the framing rules of :mod:`parsers._tlog_scan`: each candidate entry is handed to pymavlink's parser
at a known offset, and pymavlink decides whether the frame is valid (CRC, flags) and decodes it.

This engine is slow (about 35,000 frames per second) and is kept as the reference the fast engine is
tested against.
"""

from __future__ import annotations

import contextlib
import functools
import io
import struct
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from ._mavlink_dialect import dialect, import_mavutil, spec_by_name
from ._tlog_scan import RESYNC_WINDOW_US, MessageTable, TlogScan, finish_tables
from .errors import CorruptLogError

__all__ = ["scan_pymavlink"]

_OK, _UNKNOWN, _BAD_MARKER, _BAD_FRAME, _SHORT = 0, 1, 2, 3, 4
_MIN_ENTRY = 16
# What pymavlink raises from inside its parser or message constructors on odd content.
_PYMAVLINK_ERRORS: tuple[type[BaseException], ...] = (
    struct.error,
    ValueError,
    TypeError,
    KeyError,
    IndexError,
    AttributeError,
    UnicodeDecodeError,
)


@functools.cache
def _reader_class() -> type[Any]:
    mavutil = import_mavutil()
    mav = dialect()

    class TlogFile(mavutil.mavlogfile):  # type: ignore[misc,name-defined]
        """``mavlogfile`` with our dialect, no environment switching and entries read at an offset."""

        def __init__(self, filename: str) -> None:
            super().__init__(filename, robust_parsing=True)
            self.mav = mav.MAVLink(self, srcSystem=255, srcComponent=0)
            self.mav.robust_parsing = True
            self.rx_us = 0

        def auto_mavlink_version(self, buf: bytes) -> None:
            self.first_byte = False

        def pre_message(self) -> None:
            tbuf = self.f.read(8)
            if len(tbuf) == 8:
                (self.rx_us,) = struct.unpack(">Q", tbuf)
                self._timestamp = self.rx_us * 1.0e-6

        def entry_at(self, pos: int) -> Any:
            """The message pymavlink parses from the entry at byte ``pos`` (None: the file ends)."""
            if self.f.tell() != pos:
                self.f.seek(pos)
            self.mav.buf = bytearray()
            self.mav.buf_index = 0
            self.mav.expected_length = mav.HEADER_LEN_V1 + 2
            self.mav.have_prefix_error = False
            return self.recv_msg()

    return TlogFile


def _header(buf: bytes) -> tuple[int, int, int, int]:
    """(system id, component id, sequence number, message id) from a raw frame."""
    if buf[0] == 0xFD:
        return buf[5], buf[6], buf[4], buf[7] | (buf[8] << 8) | (buf[9] << 16)
    return buf[3], buf[4], buf[2], buf[5]


class _Candidates:
    """Entry positions whose frame byte is a marker, found with ``bytes.find`` (linear overall)."""

    def __init__(self, data: bytes) -> None:
        self.data = data
        self.hit = {0xFE: -1, 0xFD: -1}

    def next(self, start: int) -> int:
        """The first entry position >= ``start`` whose frame byte is a marker (or the file size)."""
        best = len(self.data)
        for marker in (0xFE, 0xFD):
            h = self.hit[marker]
            if h != len(self.data) and h < start + 8:
                h = self.data.find(bytes([marker]), start + 8)
                h = len(self.data) if h < 0 else h
                self.hit[marker] = h
            best = min(best, h - 8 if h < len(self.data) else len(self.data))
        return best


def scan_pymavlink(
    path: str | Path,
    wanted: Iterable[str],
    progress: Callable[[int, int], None] | None = None,
) -> TlogScan:
    """Walk the tlog at ``path`` with pymavlink and decode the ``wanted`` message types.

    Raises
    ------
    OSError
        The file cannot be read.
    CorruptLogError
        pymavlink failed on a frame whose CRC is valid (names the byte offset).
    """
    p = Path(path)
    data = p.read_bytes()
    size = len(data)
    specs = {name: spec for name in wanted if (spec := spec_by_name(name)) is not None}
    rows: dict[str, list[tuple[Any, ...]]] = {name: [] for name in specs}
    counts: dict[tuple[str, int], int] = {}
    unknown: dict[int, int] = {}
    first_unknown: int | None = None
    valid = bad = skipped = 0
    first_bad: int | None = None
    first_skip: int | None = None
    truncated: int | None = None
    in_sync = True
    last_ts: int | None = None
    skip_start = 0
    skip_short = False
    chatter = io.StringIO()
    reader = _reader_class()(str(p))
    candidates = _Candidates(data)
    try:
        with contextlib.redirect_stdout(chatter):
            pos = 0
            attempts = 0
            while True:
                if pos + _MIN_ENTRY > size:
                    if in_sync:
                        if pos < size:
                            truncated = pos
                    elif skip_short:
                        truncated = skip_start
                    else:
                        skipped += size - skip_start
                        first_skip = skip_start if first_skip is None else first_skip
                    break
                attempts += 1
                if progress is not None and attempts % 2000 == 0:
                    progress(pos, size)
                try:
                    msg = reader.entry_at(pos)
                except _PYMAVLINK_ERRORS as exc:
                    raise CorruptLogError(
                        p, f"pymavlink could not decode the frame ({exc}).", offset=pos
                    ) from exc
                rx = reader.rx_us
                if msg is None:
                    code, length = _SHORT, 0
                elif msg.get_type() == "BAD_DATA":
                    code = _BAD_MARKER if msg.reason == "Bad prefix" else _BAD_FRAME
                    length = 0
                elif msg.get_msgId() < 0:
                    code, length = _UNKNOWN, 8 + len(msg.get_msgbuf())
                else:
                    code, length = _OK, 8 + len(msg.get_msgbuf())
                ok = False
                if code == _OK:
                    ok = in_sync or last_ts is None or abs(rx - last_ts) <= RESYNC_WINDOW_US
                elif code == _UNKNOWN and in_sync:
                    nxt = pos + length
                    ok = nxt == size or (nxt + 9 <= size and data[nxt + 8] in (0xFE, 0xFD))
                if not ok:
                    if in_sync:
                        if code == _BAD_FRAME:
                            bad += 1
                            first_bad = pos if first_bad is None else first_bad
                        in_sync = False
                        skip_start = pos
                        skip_short = code == _SHORT
                    pos = candidates.next(pos + 1)
                    continue
                if not in_sync:
                    skipped += pos - skip_start
                    first_skip = skip_start if first_skip is None else first_skip
                    in_sync = True
                raw = bytes(msg.get_msgbuf())
                sysid, compid, seq, msgid = _header(raw)
                name = msg.get_type()
                counts[(name, sysid)] = counts.get((name, sysid), 0) + 1
                if code == _UNKNOWN:
                    unknown[msgid] = unknown.get(msgid, 0) + 1
                    first_unknown = pos if first_unknown is None else first_unknown
                else:
                    valid += 1
                    last_ts = rx
                    if name in specs:
                        values = tuple(
                            getattr(msg, f"_{f}_raw", getattr(msg, f)) for f in specs[name].decoded
                        )
                        rows[name].append((rx, pos, sysid, compid, seq, msg.get_crc(), *values))
                pos += length
    finally:
        reader.close()
    if progress is not None:
        progress(size, size)
    tables: dict[str, MessageTable] = {}
    for name, spec in specs.items():
        cols = list(zip(*rows[name], strict=True)) if rows[name] else [()] * (6 + len(spec.decoded))
        tables[name] = MessageTable(
            name,
            np.array(cols[0], dtype=np.uint64),
            np.array(cols[1], dtype=np.int64),
            np.array(cols[2], dtype=np.uint8),
            np.array(cols[3], dtype=np.uint8),
            np.array(cols[4], dtype=np.uint8),
            np.array(cols[5], dtype=np.uint16),
            {f: _column(cols[6 + i], spec.dtype[f]) for i, f in enumerate(spec.decoded)},
        )
    tables, counts, dups, first_dup = finish_tables(tables, counts)
    text = chatter.getvalue()
    return TlogScan(
        size=size,
        tables=tables,
        type_counts=counts,
        valid_frames=valid,
        bad_frames=bad,
        first_bad_offset=first_bad,
        skipped_bytes=skipped,
        first_skip_offset=first_skip,
        truncated_offset=truncated,
        unknown_counts=unknown,
        first_unknown_offset=first_unknown,
        duplicates=dups,
        first_duplicate_offset=first_dup,
        chatter_lines=text.count("\n") + (1 if text and not text.endswith("\n") else 0),
    )


def _column(values: Sequence[Any], dtype: np.dtype[Any]) -> npt.NDArray[Any]:
    """One table column: ``(n,)`` of a scalar field, ``(n, length)`` of an array field."""
    if dtype.subdtype is not None:
        base, shape = dtype.subdtype
        return np.asarray(values, dtype=base).reshape(-1, *shape)
    return np.array(values, dtype=dtype)
