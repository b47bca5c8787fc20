"""Small tlogs of a known flight and record comparisons, shared by the ``test_tlog_*`` modules."""

from __future__ import annotations

import itertools
import struct
from pathlib import Path
from typing import Any

import numpy as np
from flight_helpers import flight_signals

from parsers import LogRecord
from parsers._mavlink_dialect import dialect
from parsers._tlog_scan import TlogScan
from parsers.writers import FlightHistory
from parsers.writers.tlog import entry_offsets, write_tlog

REAL_TLOG = Path(__file__).resolve().parents[1].parent / "shared" / "real_logs" / "mavlink-tlog"
SAMPLE_LOGS = Path(__file__).resolve().parents[1] / "sample_logs"
START_UNIX_S = 1_700_000_000.0


def history(duration_s: float = 8.0, rate_hz: float = 25.0) -> FlightHistory:
    """The known flight (:func:`flight_helpers.flight_signals`) with a start time, texts, modes."""
    t, sig = flight_signals(duration_s, rate_hz)
    return FlightHistory(
        t,
        sig,
        start_time_unix_s=START_UNIX_S,
        texts=((1.0, "Ready to fly"), (5.0, "PIO ahead \u00e9")),
        modes=((0.0, 0), (3.0, 5)),
    )


def write(path: Path, hist: FlightHistory | None = None, **kwargs: Any) -> Path:
    """Write ``hist`` (default :func:`history`) to ``path`` and return the path."""
    write_tlog(path, hist if hist is not None else history(), **kwargs)
    return path


def msgid_at(data: bytes, off: int) -> int:
    """Message id of the entry at ``off``."""
    if data[off + 8] == 0xFE:
        return data[off + 13]
    return data[off + 15] | (data[off + 16] << 8) | (data[off + 17] << 16)


def drop_messages(data: bytes, msgids: set[int]) -> bytes:
    """An undamaged tlog without the entries of the given message ids."""
    offs = [*entry_offsets(data), len(data)]
    return b"".join(data[a:b] for a, b in itertools.pairwise(offs) if msgid_at(data, a) not in msgids)


def entry(rx_us: int, msg: Any, system: int = 1, mavlink2: bool = True) -> bytes:
    """One tlog entry (timestamp + frame) of a pymavlink message."""
    mav = dialect().MAVLink(None, srcSystem=system, srcComponent=1)
    return struct.pack(">Q", rx_us) + bytes(msg.pack(mav, force_mavlink1=not mavlink2))


def assert_same_record(a: LogRecord, b: LogRecord) -> None:
    """Two records are equal value for value (signals bit for bit, NaN equal to NaN)."""
    assert a.signals.keys() == b.signals.keys()
    for name, sa in a.signals.items():
        sb = b.signals[name]
        assert (sa.unit, sa.source) == (sb.unit, sb.source)
        np.testing.assert_array_equal(sa.time_s, sb.time_s)
        np.testing.assert_array_equal(sa.values, sb.values)
    assert a.events == b.events
    assert a.parameters == b.parameters
    assert a.diagnostics == b.diagnostics
    assert a.segments == b.segments
    assert a.message_counts == b.message_counts
    assert (a.duration_s, a.start_time_unix_s, a.vehicle) == (
        b.duration_s,
        b.start_time_unix_s,
        b.vehicle,
    )


_SCALARS = (
    "size",
    "type_counts",
    "valid_frames",
    "bad_frames",
    "first_bad_offset",
    "skipped_bytes",
    "first_skip_offset",
    "truncated_offset",
    "unknown_counts",
    "first_unknown_offset",
    "duplicates",
    "first_duplicate_offset",
)


def assert_same_scan(a: TlogScan, b: TlogScan) -> None:
    """Two scans are the same: damage ledger, counts, and every decoded value bit for bit."""
    for name in _SCALARS:
        assert getattr(a, name) == getattr(b, name), name
    assert a.tables.keys() == b.tables.keys()
    for name, ta in a.tables.items():
        tb = b.tables[name]
        for col in ("rx_us", "offset", "sysid", "compid", "seq", "crc"):
            np.testing.assert_array_equal(getattr(ta, col), getattr(tb, col), err_msg=f"{name}.{col}")
        assert ta.fields.keys() == tb.fields.keys()
        for fld, va in ta.fields.items():
            vb = tb.fields[fld]
            assert va.dtype == vb.dtype, f"{name}.{fld}"
            # Bit-identical: compare the raw bytes of the values (NaN payloads included).
            assert va.tobytes() == vb.tobytes(), f"{name}.{fld}"
