"""The fast tlog engine: a compiled frame walker and structured-dtype decoding, in fixed-size chunks.

The walker (numba, cached) follows the framing rules of :mod:`parsers._tlog_scan`: it locates entries,
checks each frame's X.25 CRC with pymavlink's own ``crc_extra`` table and resynchronises after damage.
Only the wanted message ids are then decoded: their payloads are gathered into a zero-padded byte
matrix (MAVLink 2 truncates trailing zero bytes of a payload; MAVLink 1 frames lack the extension
fields) and viewed through the dialect's packed structured dtype. The file is read in chunks of
:data:`CHUNK_BYTES`, so memory stays bounded whatever its size.

The pymavlink engine (:mod:`parsers._mavlink_ref`) is the reference this module is tested against.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numba
import numpy as np
import numpy.typing as npt

from ._mavlink_dialect import crc_extra_table, message_name, spec_by_id, spec_by_name
from ._tlog_scan import MAX_ENTRY, RESYNC_WINDOW_US, MessageTable, TlogScan, finish_tables

__all__ = ["CHUNK_BYTES", "scan_fast", "x25_crc"]

#: Bytes read per chunk.
CHUNK_BYTES = 8 * 1024 * 1024
# The walker stops this far before the end of a chunk that is not the last one.
_MARGIN = MAX_ENTRY + 9
_MIN_ENTRY = 16  # timestamp 8 + MAVLink 1 frame with an empty payload 8

# Walker result codes per entry.
_OK, _UNKNOWN, _BAD_MARKER, _BAD_FRAME, _SHORT = 0, 1, 2, 3, 4

# State vector indices (int64), carried from chunk to chunk.
_S_IN_SYNC, _S_HAVE_LAST, _S_LAST_TS = 0, 1, 2
_S_VALID, _S_BAD, _S_FIRST_BAD, _S_SKIPPED, _S_FIRST_SKIP = 3, 4, 5, 6, 7
_S_SKIP_START, _S_SKIP_SHORT, _S_TRUNC = 8, 9, 10
_S_LEN = 11


def _crc_tables() -> npt.NDArray[np.int64]:
    """Slicing-by-4 tables of the reflected CRC-16/CCITT (polynomial 0x8408), MAVLink's X.25 CRC.

    Row 0 is the usual byte table; row k is the effect of a byte followed by k zero bytes, so four
    bytes are folded in with four independent lookups instead of a chain of four.
    """
    tables = np.zeros((4, 256), dtype=np.int64)
    for i in range(256):
        crc = i
        for _ in range(8):
            crc = (crc >> 1) ^ 0x8408 if crc & 1 else crc >> 1
        tables[0, i] = crc
    for k in range(1, 4):
        for i in range(256):
            prev = int(tables[k - 1, i])
            tables[k, i] = (prev >> 8) ^ int(tables[0, prev & 0xFF])
    return tables


_CRC_TABLE = _crc_tables()


@numba.njit(cache=True, nogil=True)
def _x25(
    buf: npt.NDArray[np.uint8], start: int, end: int, extra: int, crc_table: npt.NDArray[np.int64]
) -> int:
    crc = 0xFFFF
    i = start
    while i + 4 <= end:
        crc = (
            crc_table[3, (crc ^ int(buf[i])) & 0xFF]
            ^ crc_table[2, ((crc >> 8) ^ int(buf[i + 1])) & 0xFF]
            ^ crc_table[1, int(buf[i + 2])]
            ^ crc_table[0, int(buf[i + 3])]
        )
        i += 4
    while i < end:
        crc = (crc >> 8) ^ crc_table[0, (crc ^ int(buf[i])) & 0xFF]
        i += 1
    if extra >= 0:
        crc = (crc >> 8) ^ crc_table[0, (crc ^ extra) & 0xFF]
    return int(crc)


def x25_crc(data: bytes, extra: int = -1) -> int:
    """X.25 CRC of ``data`` (then ``extra`` when >= 0), as the compiled walker computes it."""
    return int(_x25(np.frombuffer(data, dtype=np.uint8), 0, len(data), extra, _CRC_TABLE))


@numba.njit(cache=True, nogil=True)
def _check(
    buf: npt.NDArray[np.uint8],
    n: int,
    pos: int,
    table: npt.NDArray[np.int16],
    crc_table: npt.NDArray[np.int64],
) -> tuple[int, int]:
    """Classify the entry at ``pos``: (code, entry length)."""
    marker = buf[pos + 8]
    if marker == 0xFE:
        hdr = 6
        plen = int(buf[pos + 9])
        length = 8 + hdr + plen + 2
        msgid = int(buf[pos + 13])
        flags = 0
    elif marker == 0xFD:
        if pos + 18 > n:
            return _SHORT, 0
        hdr = 10
        plen = int(buf[pos + 9])
        flags = int(buf[pos + 10])
        length = 8 + hdr + plen + 2
        if flags & 1:
            length += 13
        msgid = int(buf[pos + 15]) | (int(buf[pos + 16]) << 8) | (int(buf[pos + 17]) << 16)
    else:
        return _BAD_MARKER, 0
    if pos + length > n:
        return _SHORT, length
    if flags & 0xFE:
        return _BAD_FRAME, length
    extra = -1
    if msgid < table.size:
        extra = int(table[msgid])
    if extra < 0:
        return _UNKNOWN, length
    end = pos + 8 + hdr + plen
    crc = _x25(buf, pos + 9, end, extra, crc_table)
    if crc != (int(buf[end]) | (int(buf[end + 1]) << 8)):
        return _BAD_FRAME, length
    return _OK, length


@numba.njit(cache=True, nogil=True)
def _read_ts(buf: npt.NDArray[np.uint8], pos: int) -> int:
    ts = 0
    for i in range(8):
        ts = (ts << 8) | int(buf[pos + i])
    return ts


@numba.njit(cache=True, nogil=True)
def _walk(
    buf: npt.NDArray[np.uint8],
    base: int,
    final: bool,
    table: npt.NDArray[np.int16],
    crc_table: npt.NDArray[np.int64],
    state: npt.NDArray[np.int64],
    e_off: npt.NDArray[np.int64],
    e_ts: npt.NDArray[np.uint64],
    e_kind: npt.NDArray[np.uint8],
    e_head: npt.NDArray[np.int64],
) -> tuple[int, int]:
    """Walk ``buf`` (file bytes from ``base``); return (entries found, where the next chunk resumes).

    ``e_head`` rows get (message id, system, component, sequence, CRC, payload offset in ``buf``,
    payload length) of each entry kept.
    """
    n = buf.size
    count = 0
    pos = 0
    window = np.uint64(RESYNC_WINDOW_US)
    # The state lives in locals inside the loop and is written back once at the end.
    in_sync = state[_S_IN_SYNC] == 1
    have_last = state[_S_HAVE_LAST] == 1
    last = np.uint64(state[_S_LAST_TS])
    valid = state[_S_VALID]
    bad = state[_S_BAD]
    first_bad = state[_S_FIRST_BAD]
    skipped = state[_S_SKIPPED]
    first_skip = state[_S_FIRST_SKIP]
    skip_start = state[_S_SKIP_START]
    skip_short = state[_S_SKIP_SHORT] == 1
    trunc = state[_S_TRUNC]
    while True:
        if not final and pos + _MARGIN > n:
            break
        if pos + _MIN_ENTRY > n:
            if in_sync:
                if pos < n:
                    trunc = base + pos
            elif skip_short:
                trunc = skip_start
            else:
                skipped += base + n - skip_start
                if first_skip < 0:
                    first_skip = skip_start
            pos = n
            break
        code, length = _check(buf, n, pos, table, crc_table)
        ok = False
        if code == _OK:
            if in_sync or not have_last:
                ok = True
            else:
                ts = np.uint64(_read_ts(buf, pos))
                if ts >= last:
                    ok = bool(ts - last <= window)
                else:
                    ok = bool(last - ts <= window)
        elif code == _UNKNOWN and in_sync:
            nxt = pos + length
            at_end = nxt == n and final
            chained = nxt + 9 <= n and (buf[nxt + 8] == 0xFE or buf[nxt + 8] == 0xFD)
            ok = at_end or chained
        if ok:
            if not in_sync:
                skipped += base + pos - skip_start
                if first_skip < 0:
                    first_skip = skip_start
                in_sync = True
            ts = np.uint64(_read_ts(buf, pos))
            e_off[count] = base + pos
            e_ts[count] = ts
            e_kind[count] = code
            if buf[pos + 8] == 0xFE:
                hdr = 6
                e_head[count, 0] = buf[pos + 13]
                e_head[count, 1] = buf[pos + 11]
                e_head[count, 2] = buf[pos + 12]
                e_head[count, 3] = buf[pos + 10]
            else:
                hdr = 10
                e_head[count, 0] = (
                    int(buf[pos + 15]) | (int(buf[pos + 16]) << 8) | (int(buf[pos + 17]) << 16)
                )
                e_head[count, 1] = buf[pos + 13]
                e_head[count, 2] = buf[pos + 14]
                e_head[count, 3] = buf[pos + 12]
            plen = int(buf[pos + 9])
            crc_at = pos + 8 + hdr + plen
            e_head[count, 4] = int(buf[crc_at]) | (int(buf[crc_at + 1]) << 8)
            e_head[count, 5] = pos + 8 + hdr
            e_head[count, 6] = plen
            count += 1
            if code == _OK:
                valid += 1
                have_last = True
                last = ts
            pos += length
        else:
            if in_sync:
                if code == _BAD_FRAME:
                    bad += 1
                    if first_bad < 0:
                        first_bad = base + pos
                in_sync = False
                skip_start = base + pos
                skip_short = code == _SHORT
            pos += 1
    state[_S_IN_SYNC] = 1 if in_sync else 0
    state[_S_HAVE_LAST] = 1 if have_last else 0
    state[_S_LAST_TS] = np.int64(last)
    state[_S_VALID] = valid
    state[_S_BAD] = bad
    state[_S_FIRST_BAD] = first_bad
    state[_S_SKIPPED] = skipped
    state[_S_FIRST_SKIP] = first_skip
    state[_S_SKIP_START] = skip_start
    state[_S_SKIP_SHORT] = 1 if skip_short else 0
    state[_S_TRUNC] = trunc
    return count, pos


@numba.njit(cache=True, nogil=True)
def _gather(
    buf: npt.NDArray[np.uint8],
    pay: npt.NDArray[np.int64],
    plen: npt.NDArray[np.int64],
    size: int,
) -> npt.NDArray[np.uint8]:
    """Payloads into a zero-padded (rows, size) matrix, as pymavlink pads short payloads."""
    out = np.zeros((pay.size, size), dtype=np.uint8)
    for r in range(pay.size):
        m = min(int(plen[r]), size)
        start = pay[r]
        for c in range(m):
            out[r, c] = buf[start + c]
    return out


_HEAD_COLS = 7


class _Collector:
    """Decoded rows of the wanted types, chunk by chunk."""

    def __init__(self, wanted: Iterable[str]) -> None:
        self.ids: dict[int, str] = {}
        for name in wanted:
            spec = spec_by_name(name)
            if spec is not None:
                self.ids[spec.msgid] = name
        self.parts: dict[str, list[dict[str, npt.NDArray[Any]]]] = {n: [] for n in self.ids.values()}
        self.counts: dict[tuple[int, int], int] = {}  # unknown ids: (msgid, sysid) -> frames
        known_ids = np.flatnonzero(crc_extra_table() >= 0)
        self.known_ids = known_ids
        self.dense_index = np.zeros(crc_extra_table().size, dtype=np.int64)
        self.dense_index[known_ids] = np.arange(known_ids.size)
        self.dense_counts = np.zeros((known_ids.size, 256), dtype=np.int64)
        self.unknown: dict[int, int] = {}
        self.first_unknown: int | None = None

    def add(
        self,
        buf: npt.NDArray[np.uint8],
        e_off: npt.NDArray[np.int64],
        e_ts: npt.NDArray[np.uint64],
        e_kind: npt.NDArray[np.uint8],
        e_head: npt.NDArray[np.int64],
    ) -> None:
        if e_off.size == 0:
            return
        msgid = e_head[:, 0]
        sysid = e_head[:, 1]
        unknown = e_kind == _UNKNOWN
        known = np.where(unknown, -1, msgid)
        dense = self.dense_index[np.where(unknown, 0, msgid)]
        self.dense_counts += np.bincount(
            (dense * 256 + sysid)[~unknown], minlength=self.dense_counts.size
        ).reshape(self.dense_counts.shape)
        if unknown.any():
            keys, cnt = np.unique(msgid[unknown] * 256 + sysid[unknown], return_counts=True)
            for k, c in zip(keys.tolist(), cnt.tolist(), strict=True):
                self.counts[(k >> 8, k & 0xFF)] = self.counts.get((k >> 8, k & 0xFF), 0) + c
            ids, cnt = np.unique(msgid[unknown], return_counts=True)
            for k, c in zip(ids.tolist(), cnt.tolist(), strict=True):
                self.unknown[k] = self.unknown.get(k, 0) + c
            if self.first_unknown is None:
                self.first_unknown = int(e_off[unknown][0])
        for mid, name in self.ids.items():
            rows = np.flatnonzero(known == mid)
            if rows.size == 0:
                continue
            spec = spec_by_id(mid)
            assert spec is not None
            head = e_head[rows]
            matrix = _gather(
                buf, np.ascontiguousarray(head[:, 5]), np.ascontiguousarray(head[:, 6]), spec.size
            )
            rec = matrix.view(spec.dtype).reshape(-1)
            part: dict[str, npt.NDArray[Any]] = {
                "__rx": e_ts[rows],
                "__off": e_off[rows],
                "__sys": head[:, 1].astype(np.uint8),
                "__comp": head[:, 2].astype(np.uint8),
                "__seq": head[:, 3].astype(np.uint8),
                "__crc": head[:, 4].astype(np.uint16),
            }
            for f in spec.decoded:
                part[f] = rec[f].copy()
            self.parts[name].append(part)

    def tables(self) -> dict[str, MessageTable]:
        out: dict[str, MessageTable] = {}
        for mid, name in self.ids.items():
            parts = self.parts[name]
            spec = spec_by_id(mid)
            assert spec is not None
            if parts:
                # Concatenate field by field, freeing the chunk parts as they are used.
                cat = {}
                for k in list(parts[0]):
                    cat[k] = np.concatenate([p.pop(k) for p in parts])
                parts.clear()
            else:
                cat = {
                    "__rx": np.zeros(0, np.uint64),
                    "__off": np.zeros(0, np.int64),
                    "__sys": np.zeros(0, np.uint8),
                    "__comp": np.zeros(0, np.uint8),
                    "__seq": np.zeros(0, np.uint8),
                    "__crc": np.zeros(0, np.uint16),
                }
                cat.update({f: _empty(spec.dtype[f]) for f in spec.decoded})
            out[name] = MessageTable(
                name,
                cat.pop("__rx"),
                cat.pop("__off"),
                cat.pop("__sys"),
                cat.pop("__comp"),
                cat.pop("__seq"),
                cat.pop("__crc"),
                cat,
            )
        return out


def scan_fast(
    path: str | Path,
    wanted: Iterable[str],
    progress: Callable[[int, int], None] | None = None,
    chunk_bytes: int = CHUNK_BYTES,
) -> TlogScan:
    """Walk the tlog at ``path`` and decode the ``wanted`` message types (see module docstring).

    Raises
    ------
    OSError
        The file cannot be read (the caller turns it into a :class:`parsers.LogError`).
    """
    chunk_bytes = max(int(chunk_bytes), 4 * _MARGIN)
    table = crc_extra_table()
    state = np.zeros(_S_LEN, dtype=np.int64)
    state[_S_IN_SYNC] = 1
    state[_S_FIRST_BAD] = -1
    state[_S_FIRST_SKIP] = -1
    state[_S_TRUNC] = -1
    collector = _Collector(wanted)
    p = Path(path)
    size = p.stat().st_size
    with p.open("rb") as fh:
        carry = b""
        base = 0
        done = 0
        while True:
            data = fh.read(chunk_bytes)
            done += len(data)
            final = len(data) < chunk_bytes or done >= size
            buf = np.frombuffer(carry + data, dtype=np.uint8)
            cap = buf.size // _MIN_ENTRY + 1
            e_off = np.empty(cap, np.int64)
            e_ts = np.empty(cap, np.uint64)
            e_kind = np.empty(cap, np.uint8)
            e_head = np.empty((cap, _HEAD_COLS), np.int64)
            count, resume = _walk(
                buf, base, final, table, _CRC_TABLE, state, e_off, e_ts, e_kind, e_head
            )
            collector.add(buf, e_off[:count], e_ts[:count], e_kind[:count], e_head[:count])
            if progress is not None:
                progress(min(done, size), size)
            if final:
                break
            carry = buf[resume:].tobytes()
            base += resume
    counts = {(message_name(mid), sysid): c for (mid, sysid), c in collector.counts.items()}
    for d, sysid in zip(*np.nonzero(collector.dense_counts), strict=True):
        name = message_name(int(collector.known_ids[d]))
        counts[(name, int(sysid))] = int(collector.dense_counts[d, sysid])
    tables, counts, dups, first_dup = finish_tables(collector.tables(), counts)
    return TlogScan(
        size=size,
        tables=tables,
        type_counts=counts,
        valid_frames=int(state[_S_VALID]),
        bad_frames=int(state[_S_BAD]),
        first_bad_offset=int(state[_S_FIRST_BAD]) if state[_S_FIRST_BAD] >= 0 else None,
        skipped_bytes=int(state[_S_SKIPPED]),
        first_skip_offset=int(state[_S_FIRST_SKIP]) if state[_S_FIRST_SKIP] >= 0 else None,
        truncated_offset=int(state[_S_TRUNC]) if state[_S_TRUNC] >= 0 else None,
        unknown_counts=dict(collector.unknown),
        first_unknown_offset=collector.first_unknown,
        duplicates=dups,
        first_duplicate_offset=first_dup,
    )


def _empty(dtype: np.dtype[Any]) -> npt.NDArray[Any]:
    """A column of no rows: ``(0,)`` for a scalar field, ``(0, n)`` for an array field."""
    if dtype.subdtype is not None:
        base, shape = dtype.subdtype
        return np.zeros((0, *shape), base)
    return np.zeros(0, dtype)
