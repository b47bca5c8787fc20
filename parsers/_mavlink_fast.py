"""The fast tlog engine: a frame walk and structured-dtype decoding, in fixed-size chunks.

The walk follows the framing rules of :mod:`parsers._tlog_scan`: it locates entries, checks each
frame's X.25 CRC with pymavlink's own ``crc_extra`` table and resynchronises after damage. Clean
stretches are walked in numpy (:mod:`parsers._tlog_chain`); from the first entry that walk would not
keep, the compiled walker (numba, cached: :mod:`parsers._mavlink_kernels`, imported only then) takes
over until the walk is in sync again. Files larger than :data:`COMPILED_FROM_BYTES`, where the
compiled walk's speed outweighs numba's one-off cost, are walked by the compiled walker throughout.
Only the wanted message ids are then decoded: their payloads are gathered into a zero-padded byte
matrix (MAVLink 2 truncates trailing zero bytes of a payload; MAVLink 1 frames lack the extension
fields) and viewed through the dialect's packed structured dtype. The file is read in chunks of
:data:`CHUNK_BYTES`, so memory stays bounded whatever its size.

The pymavlink engine (:mod:`parsers._mavlink_ref`) is the reference this module is tested against.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
from numpy.lib.stride_tricks import sliding_window_view

from ._mavlink_dialect import crc_extra_table, message_name, spec_by_id, spec_by_name
from ._tlog_chain import CrcTerms, walk_clean
from ._tlog_scan import MAX_ENTRY, MessageTable, TlogScan, finish_tables

__all__ = ["CHUNK_BYTES", "COMPILED_FROM_BYTES", "Walker", "scan_fast", "x25_crc"]

#: How clean stretches are walked (see :func:`scan_fast`).
Walker = Literal["auto", "compiled"]

#: Bytes read per chunk.
CHUNK_BYTES = 2 * 1024 * 1024
#: From this file size on, ``walker="auto"`` uses the compiled walker throughout: it walks an hour
#: of telemetry (about 36 MB) in about 0.3 s of CPU less than the numpy walk, and numba's import
#: and cache loading cost about 1 s once, so it pays off from about three hours. [bytes]
COMPILED_FROM_BYTES = 128 * 1024 * 1024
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


def x25_crc(data: bytes, extra: int = -1) -> int:
    """X.25 CRC of ``data`` (then ``extra`` when >= 0), as the compiled walker computes it."""
    from ._mavlink_kernels import x25

    return int(x25(np.frombuffer(data, dtype=np.uint8), 0, len(data), extra, _CRC_TABLE))


def _gather(
    buf: npt.NDArray[np.uint8],
    pay: npt.NDArray[np.int64],
    plen: npt.NDArray[np.int64],
    size: int,
) -> npt.NDArray[np.uint8]:
    """Payloads into a zero-padded (rows, size) matrix, as pymavlink pads short payloads."""
    if (int(pay.max()) if pay.size else 0) + size > buf.size:  # a payload near the end of the file
        buf = np.concatenate((buf, np.zeros(size, dtype=np.uint8)))
    out = sliding_window_view(buf, size)[pay]
    short = np.flatnonzero(plen < size)
    if short.size:
        out[short] *= np.arange(size)[None, :] < plen[short, None]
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


def _walk_chunk(
    buf: npt.NDArray[np.uint8],
    base: int,
    final: bool,
    table: npt.NDArray[np.int16],
    state: npt.NDArray[np.int64],
    walker: Walker,
) -> tuple[
    npt.NDArray[np.int64],
    npt.NDArray[np.uint64],
    npt.NDArray[np.uint8],
    npt.NDArray[np.int64],
    int,
]:
    """The entries of one chunk and where the next chunk resumes (a chunk offset).

    While in sync, the numpy walk follows the chain of clean entries; the compiled walker continues
    from the first entry it would not keep (or walks the whole chunk when out of sync).
    """
    parts: list[tuple[Any, ...]] = []
    start = 0
    if walker == "auto" and state[_S_IN_SYNC] == 1:
        chain = walk_clean(buf, 0, base, final, _MARGIN, table, _crc_terms())
        parts.append((chain.offset, chain.rx_us, chain.kind, chain.head))
        valid = int(np.count_nonzero(chain.kind == _OK))
        if valid:
            state[_S_VALID] += valid
            state[_S_HAVE_LAST] = 1
            state[_S_LAST_TS] = np.int64(chain.rx_us[chain.kind == _OK][-1])
        if chain.truncated:
            state[_S_TRUNC] = base + chain.stop
        if not chain.handover:
            return (*_concat(parts), chain.stop)
        start = chain.stop
    from ._mavlink_kernels import walk

    rest = buf[start:]
    cap = rest.size // _MIN_ENTRY + 1
    e_off = np.empty(cap, np.int64)
    e_ts = np.empty(cap, np.uint64)
    e_kind = np.empty(cap, np.uint8)
    e_head = np.empty((cap, _HEAD_COLS), np.int64)
    count, resume = walk(
        rest, base + start, final, table, _CRC_TABLE, state, e_off, e_ts, e_kind, e_head
    )
    e_head[:count, 5] += start  # payload offsets in ``buf``, not in ``rest``
    parts.append((e_off[:count], e_ts[:count], e_kind[:count], e_head[:count]))
    return (*_concat(parts), start + resume)


def _concat(
    parts: list[tuple[Any, ...]],
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.uint64], npt.NDArray[np.uint8], npt.NDArray[np.int64]]:
    if len(parts) == 1:
        return parts[0]
    return tuple(np.concatenate(cols) for cols in zip(*parts, strict=True))  # type: ignore[return-value]


@functools.cache
def _crc_terms() -> CrcTerms:
    return CrcTerms(_CRC_TABLE[0])


def scan_fast(
    path: str | Path,
    wanted: Iterable[str],
    progress: Callable[[int, int], None] | None = None,
    chunk_bytes: int = CHUNK_BYTES,
    walker: Walker = "auto",
) -> TlogScan:
    """Walk the tlog at ``path`` and decode the ``wanted`` message types (see module docstring).

    ``walker="auto"`` walks clean stretches in numpy (:mod:`parsers._tlog_chain`) and hands damaged
    ones to the compiled walker (files from :data:`COMPILED_FROM_BYTES` on: the compiled walker
    throughout); ``"compiled"`` uses the compiled walker throughout (the reference, slower to
    start). Both give the same scan.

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
    if size >= COMPILED_FROM_BYTES:
        walker = "compiled"
    with p.open("rb") as fh:
        carry = b""
        base = 0
        done = 0
        while True:
            data = fh.read(chunk_bytes)
            done += len(data)
            final = len(data) < chunk_bytes or done >= size
            buf = np.frombuffer(carry + data, dtype=np.uint8)
            e_off, e_ts, e_kind, e_head, resume = _walk_chunk(buf, base, final, table, state, walker)
            collector.add(buf, e_off, e_ts, e_kind, e_head)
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
