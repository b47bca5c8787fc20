"""The compiled tlog walker (numba, cached): the byte-by-byte walk that resynchronises after damage.

It follows the framing rules of :mod:`parsers._tlog_scan` for any input, damaged included, and is the
reference the numpy walk of clean stretches (:mod:`parsers._tlog_chain`) is tested against.
:mod:`parsers._mavlink_fast` imports this module only when a chunk needs it (damage, a lost sync), so
that reading a clean tlog does not pay for numba's import and cache loading.
"""

from __future__ import annotations

import numba
import numpy as np
import numpy.typing as npt

from ._mavlink_fast import (
    _BAD_FRAME,
    _BAD_MARKER,
    _MARGIN,
    _MIN_ENTRY,
    _OK,
    _S_BAD,
    _S_FIRST_BAD,
    _S_FIRST_SKIP,
    _S_HAVE_LAST,
    _S_IN_SYNC,
    _S_LAST_TS,
    _S_SKIP_SHORT,
    _S_SKIP_START,
    _S_SKIPPED,
    _S_TRUNC,
    _S_VALID,
    _SHORT,
    _UNKNOWN,
)
from ._tlog_scan import RESYNC_WINDOW_US

__all__ = ["walk", "x25"]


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


#: The compiled walk of a chunk (see :func:`_walk`).
walk = _walk
#: The compiled X.25 CRC (see :func:`_x25`).
x25 = _x25
