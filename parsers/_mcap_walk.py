"""A bounded, resynchronising walk over the records of an MCAP file.

The walk never trusts a declared length: every record must fit in the bytes that remain, every chunk
declares its ``uncompressed_size`` and is refused above :data:`CHUNK_BUDGET_BYTES` before anything is
decompressed, and the decompressor is asked for at most that many bytes (a chunk whose output differs
from its declaration is dropped). The summary section and the indexes are never used: the data
section is read linearly up to DataEnd, so a broken summary or index costs nothing.

Damage and what the walk does:

==========================  =====================================================================
damage                      handling
==========================  =====================================================================
garbage or zeroed bytes     scan forward to the next offset where two records chain (or the
                            file ends exactly after one); the skipped bytes are counted
a cut (truncation)          everything before the cut is kept, including the complete records
                            of a cut chunk that can be decompressed so far
chunk CRC mismatch          the chunk is skipped and counted
decompression bomb          a chunk declaring more than the budget is skipped; so is a chunk
                            whose output exceeds its declaration
duplicated chunks           a chunk whose header and CRC repeat an earlier one is skipped
a cut in the summary        the data section is whole (read to DataEnd); the missing footer and
                            closing magic are noted as a truncation at the file's size
==========================  =====================================================================

Messages are handed to the caller one chunk at a time (:class:`MessageBatch`), so memory is bounded
by the chunk size, not the file.
"""

from __future__ import annotations

import io
import mmap
import struct
import sys
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import lz4.frame  # type: ignore[import-untyped]
import numpy as np
import numpy.typing as npt
import zstandard

from .errors import CorruptLogError, EmptyLogError, LogNotFoundError
from .record import Diagnostic

__all__ = [
    "CHUNK_BUDGET_BYTES",
    "MAGIC",
    "TOTAL_BUDGET_RATIO",
    "ChannelInfo",
    "MessageBatch",
    "SchemaInfo",
    "WalkResult",
    "gather_bytes",
    "gather_u32",
    "gather_u64",
    "walk_mcap",
]

MAGIC = b"\x89MCAP0\r\n"
#: A chunk declaring a larger uncompressed size is refused before decompression. [bytes]
CHUNK_BUDGET_BYTES = 256 * 1024 * 1024
#: All chunks together may not decompress to more than this multiple of the file size (plus 1 GiB).
TOTAL_BUDGET_RATIO = 200

OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 1, 2, 3, 4, 5, 6
OP_DATA_END = 0x0F
_MESSAGE_HEAD = 22  # channel u16, sequence u32, log_time u64, publish_time u64
_SCAN_BATCH = 65536
_OP_LEN = struct.Struct("<BQ")
#: Records the walk scans in Python before it loads the numba kernels (:mod:`parsers._mcap_kernels`).
#: numba's one-off cost (about 1.2 s of CPU in a fresh process) is worth about 5 million records
#: of the Python scan, so a file of up to this many records never pays it and a larger one pays
#: at most this many records of the slower scan (about 0.4 s) before the kernels take over.
PY_SCAN_RECORDS = 2_000_000

U8Array = npt.NDArray[np.uint8]
I64Array = npt.NDArray[np.int64]
U64Array = npt.NDArray[np.uint64]


@dataclass(frozen=True)
class SchemaInfo:
    """An MCAP Schema record."""

    id: int
    name: str
    encoding: str
    data: bytes


@dataclass(frozen=True)
class ChannelInfo:
    """An MCAP Channel record."""

    id: int
    schema_id: int
    topic: str
    message_encoding: str


@dataclass(frozen=True)
class MessageBatch:
    """Message records found in one chunk (or one run of top-level records), in file order.

    Attributes
    ----------
    buf
        The bytes the offsets point into (a decompressed chunk or the file).
    channel_id
        Channel of each message.
    log_time_ns, publish_time_ns
        The container's times of each message. [ns]
    data_offset, data_length
        Where each message's payload lies in ``buf``. [bytes]
    file_offset
        Byte offset in the file of the chunk (or first record) the batch comes from.
    """

    buf: U8Array
    channel_id: npt.NDArray[np.uint16]
    log_time_ns: U64Array
    publish_time_ns: U64Array
    data_offset: I64Array
    data_length: I64Array
    file_offset: int

    def payload(self, i: int) -> bytes:
        start = int(self.data_offset[i])
        return self.buf[start : start + int(self.data_length[i])].tobytes()


@dataclass
class WalkResult:
    """What the walk found besides the messages (mutable while walking, then read by the caller)."""

    schemas: dict[int, SchemaInfo] = field(default_factory=dict)
    channels: dict[int, ChannelInfo] = field(default_factory=dict)
    diagnostics: list[Diagnostic] = field(default_factory=list)
    library: str = ""
    profile: str = ""
    messages: int = 0
    chunks: int = 0


BatchCallback = Callable[[MessageBatch, WalkResult], None]


def _scan_py(
    buf: U8Array, start: int, end: int, cap: int
) -> tuple[U8Array, I64Array, I64Array, int, int]:
    """:func:`parsers._mcap_kernels.scan` in Python (the same records, stop and status).

    About 0.2 us a record, against the kernel's 0.02 us plus numba's one-off cost (its import and
    first call, about 1.2 s of CPU in a fresh process here): see :data:`PY_SCAN_RECORDS`.
    """
    starts: list[int] = []
    keep = starts.append
    unpack = _OP_LEN.unpack_from
    data = buf.data
    pos, status, k = start, 0, 0
    while pos < end and k < cap:
        if pos + 9 > end:
            status = 2
            break
        op, ln = unpack(data, pos)
        if op == 0 or 0x0F < op < 0x80:
            status = 1
            break
        if ln > end - pos - 9:
            status = 2
            break
        keep(pos)
        pos += 9 + ln
        k += 1
    at = np.array(starts, dtype=np.int64)
    ops: U8Array = buf[at]
    lens = _gather_view(buf, at + 1, "<u8").astype(np.int64)
    return ops, at + 9, lens, pos, status


def _resync(buf: U8Array, start: int, end: int) -> int:
    """First offset after ``start`` where two records chain (the numba kernel; damage only)."""
    from . import _mcap_kernels

    return int(_mcap_kernels.resync(buf, start, end))


def gather_bytes(buf: U8Array, offs: I64Array, width: int) -> U8Array:
    """``width`` bytes from each offset of ``buf``, packed (view them as the wanted type).

    The numba kernel once the walk has loaded it (a large file), else numpy (the same bytes).
    """
    kernels = sys.modules.get(f"{__package__}._mcap_kernels")
    if kernels is not None:
        out: U8Array = kernels.gather_bytes(buf, offs, width)
        return out
    if offs.size == 0:
        return np.empty(0, np.uint8)
    rows = np.lib.stride_tricks.sliding_window_view(buf, width)
    packed: U8Array = rows[offs].reshape(-1)
    return packed


def _gather_view(buf: U8Array, offs: I64Array, dtype: str) -> npt.NDArray[np.generic]:
    """The ``dtype`` value at each byte offset of ``buf``: an overlapping view, one gather."""
    width = np.dtype(dtype).itemsize
    if buf.size < width:
        return np.empty(0, dtype)
    view: npt.NDArray[np.generic] = np.ndarray(
        (buf.size - width + 1,), dtype=dtype, buffer=buf, offset=0, strides=(1,)
    )
    return view[np.asarray(offs, dtype=np.int64)]


def gather_u64(buf: U8Array, offs: I64Array) -> U64Array:
    """Little-endian uint64 at each offset of ``buf``."""
    return _gather_view(buf, offs, "<u8").astype(np.uint64)


def gather_u32(buf: U8Array, offs: I64Array) -> npt.NDArray[np.uint32]:
    """Little-endian uint32 at each offset of ``buf``."""
    return _gather_view(buf, offs, "<u4").astype(np.uint32)


def _gather_u16(buf: U8Array, offs: I64Array) -> npt.NDArray[np.uint16]:
    return _gather_view(buf, offs, "<u2").astype(np.uint16)


class _Strings:
    """Bounded reader of MCAP primitive fields inside one record's content."""

    def __init__(self, data: bytes, where: int) -> None:
        self.data = data
        self.pos = 0
        self.where = where

    def take(self, n: int) -> bytes:
        if n < 0 or self.pos + n > len(self.data):
            raise ValueError(f"field of {n} bytes runs past its record")
        out = self.data[self.pos : self.pos + n]
        self.pos += n
        return out

    def u16(self) -> int:
        return int(struct.unpack("<H", self.take(2))[0])

    def u32(self) -> int:
        return int(struct.unpack("<I", self.take(4))[0])

    def u64(self) -> int:
        return int(struct.unpack("<Q", self.take(8))[0])

    def string(self) -> str:
        return self.take(self.u32()).decode("utf-8", errors="replace")


class _Walker:
    def __init__(self, path: Path, size: int, on_batch: BatchCallback) -> None:
        self.path = path
        self.size = size
        self.on_batch = on_batch
        self.result = WalkResult()
        self.skipped_bytes = 0
        self.skipped_first: int | None = None
        self.bad_chunks: dict[str, list[int]] = {}
        self.seen_chunks: set[tuple[int, int, int, int, int]] = set()
        self.decompressed = 0
        self.total_budget = size * TOTAL_BUDGET_RATIO + (1 << 30)
        self.bad_records = 0
        self.bad_record_first: int | None = None
        self.py_records_left = PY_SCAN_RECORDS

    def _scan(self, buf: U8Array, start: int, end: int) -> tuple[U8Array, I64Array, I64Array, int, int]:
        if self.py_records_left > 0:
            found = _scan_py(buf, start, end, min(_SCAN_BATCH, self.py_records_left))
            self.py_records_left -= int(found[0].size)
            return found
        from . import _mcap_kernels

        ops, offs, lens, stop, status = _mcap_kernels.scan(buf, start, end, _SCAN_BATCH)
        return ops, offs, lens, int(stop), int(status)

    # -- damage ledger -------------------------------------------------------------------------
    def _skip(self, offset: int, n: int) -> None:
        self.skipped_bytes += n
        if self.skipped_first is None:
            self.skipped_first = offset

    def _bad_chunk(self, why: str, offset: int) -> None:
        self.bad_chunks.setdefault(why, []).append(offset)

    def _bad_record(self, offset: int) -> None:
        self.bad_records += 1
        if self.bad_record_first is None:
            self.bad_record_first = offset

    def finish(self) -> WalkResult:
        d = self.result.diagnostics
        if self.skipped_bytes:
            d.append(
                Diagnostic(
                    "skipped-bytes",
                    f"{self.skipped_bytes} bytes that are not MCAP records (garbage or zeroed "
                    "regions) were skipped; the walk resynchronised after them.",
                    count=self.skipped_bytes,
                    offset=self.skipped_first,
                )
            )
        for why, offsets in self.bad_chunks.items():
            d.append(
                Diagnostic(
                    "bad-frames",
                    f"{len(offsets)} chunk(s) skipped: {why}.",
                    count=len(offsets),
                    offset=offsets[0],
                )
            )
        if self.bad_records:
            d.append(
                Diagnostic(
                    "bad-frames",
                    f"{self.bad_records} record(s) with fields running past their own length "
                    "were skipped.",
                    count=self.bad_records,
                    offset=self.bad_record_first,
                )
            )
        return self.result

    # -- records -------------------------------------------------------------------------------
    def walk(self, buf: U8Array, start: int, end: int, file_base: int | None) -> None:
        """Walk records of ``buf[start:end]``; ``file_base`` is None inside a chunk."""
        pos = start
        while pos < end:
            ops, offs, lens, stop, status = self._scan(buf, pos, end)
            # The data section ends at DataEnd (or Footer): the summary after it is never needed.
            footer = np.flatnonzero((ops == OP_FOOTER) | (ops == OP_DATA_END))
            if footer.size:
                cut = int(footer[0])
                ops, offs, lens = ops[: cut + 1], offs[: cut + 1], lens[: cut + 1]
                stop, status = end, 0
            self._records(buf, ops, offs, lens, file_base)
            if footer.size:
                if file_base is not None:
                    self._check_end(buf)
                return
            pos = int(stop)
            if status == 0:
                continue
            where = pos if file_base is None else file_base + pos
            cut = status == 2 and file_base is not None and buf[pos] == OP_CHUNK
            if cut and self._cut_chunk(buf, pos, end):
                self._truncated(where)
                return
            nxt = int(_resync(buf, pos, end))
            if nxt < 0:
                if status == 2 and buf[pos] in (OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK):
                    self._truncated(where)
                else:
                    self._skip(where, end - pos)
                return
            self._skip(where, nxt - pos)
            pos = nxt

    def _check_end(self, buf: U8Array) -> None:
        """After DataEnd: the file must end with the Footer record (op 2, length 20) and the magic.

        The summary between them is never read, but a file cut inside it has lost its end: that
        is noted as damage (with the file's size as the offset), the data section being whole.
        """
        size = self.size
        footer_at = size - len(MAGIC) - (1 + 8 + 20)
        whole = (
            footer_at >= len(MAGIC)
            and bytes(buf[size - len(MAGIC) : size]) == MAGIC
            and int(buf[footer_at]) == OP_FOOTER
            and int.from_bytes(bytes(buf[footer_at + 1 : footer_at + 9]), "little") == 20
        )
        if whole:
            return
        self.result.diagnostics.append(
            Diagnostic(
                "truncated",
                f"the file ends at byte {size} without its footer and closing magic (it was cut "
                "after the data section, in the summary, which this reader does not need); every "
                "message of the data section was read.",
                count=1,
                offset=size,
            )
        )

    def _truncated(self, where: int) -> None:
        if any(d.kind == "truncated" for d in self.result.diagnostics):
            return
        self.result.diagnostics.append(
            Diagnostic(
                "truncated",
                f"the file ends inside a record at byte {where} (it was cut); everything "
                "before the cut was kept.",
                count=1,
                offset=where,
            )
        )

    def _records(
        self, buf: U8Array, ops: U8Array, offs: I64Array, lens: I64Array, file_base: int | None
    ) -> None:
        base = 0 if file_base is None else file_base
        is_msg = ops == OP_MESSAGE
        short = is_msg & (lens < _MESSAGE_HEAD)
        for j in np.flatnonzero(short):
            self._bad_record(base + int(offs[j]) - 9)
        is_msg &= ~short
        other = np.flatnonzero(~is_msg & (ops != OP_MESSAGE))
        if other.size == 0:
            self._messages(buf, offs[is_msg], lens[is_msg], base + int(offs[0]) if offs.size else 0)
            return
        # Keep file order between schema/channel records and the messages that follow them.
        prev = 0
        for i_ in other:
            i = int(i_)
            sel = np.flatnonzero(is_msg[prev:i]) + prev
            if sel.size:
                self._messages(buf, offs[sel], lens[sel], base + int(offs[sel[0]]))
            self._other(buf, int(ops[i]), int(offs[i]), int(lens[i]), file_base)
            prev = i + 1
        sel = np.flatnonzero(is_msg[prev:]) + prev
        if sel.size:
            self._messages(buf, offs[sel], lens[sel], base + int(offs[sel[0]]))

    def _messages(self, buf: U8Array, offs: I64Array, lens: I64Array, file_offset: int) -> None:
        if offs.size == 0:
            return
        batch = MessageBatch(
            buf=buf,
            channel_id=_gather_u16(buf, offs),
            log_time_ns=gather_u64(buf, offs + 6),
            publish_time_ns=gather_u64(buf, offs + 14),
            data_offset=offs + _MESSAGE_HEAD,
            data_length=lens - _MESSAGE_HEAD,
            file_offset=file_offset,
        )
        self.result.messages += int(offs.size)
        self.on_batch(batch, self.result)

    def _other(self, buf: U8Array, op: int, off: int, ln: int, file_base: int | None) -> None:
        where = (file_base or 0) + off - 9
        if op == OP_CHUNK and file_base is not None:
            self._chunk(buf, off, ln, where)
            return
        if op not in (OP_HEADER, OP_SCHEMA, OP_CHANNEL):
            return
        r = _Strings(buf[off : off + ln].tobytes(), where)
        try:
            if op == OP_HEADER:
                self.result.profile = r.string()
                self.result.library = r.string()
            elif op == OP_SCHEMA:
                sid = r.u16()
                name = r.string()
                enc = r.string()
                data = r.take(r.u32())
                if sid != 0:
                    self.result.schemas.setdefault(sid, SchemaInfo(sid, name, enc, data))
            else:
                cid = r.u16()
                sid = r.u16()
                topic = r.string()
                enc = r.string()
                self.result.channels.setdefault(cid, ChannelInfo(cid, sid, topic, enc))
        except ValueError:
            self._bad_record(where)

    # -- chunks --------------------------------------------------------------------------------
    def _chunk_header(self, buf: U8Array, off: int, avail: int) -> tuple[int, int, str, int, int]:
        """(uncompressed_size, crc, compression, records offset, declared records length)."""
        head = buf[off : off + min(avail, 64)].tobytes()
        r = _Strings(head, off)
        r.take(16)  # message_start_time, message_end_time
        usize = r.u64()
        crc = r.u32()
        compression = r.string()
        rlen = r.u64()
        return usize, crc, compression, off + r.pos, rlen

    def _chunk(self, buf: U8Array, off: int, ln: int, where: int) -> None:
        self.result.chunks += 1
        try:
            usize, crc, compression, roff, rlen = self._chunk_header(buf, off, ln)
        except ValueError:
            self._bad_chunk("the chunk header is malformed", where)
            return
        if roff + rlen > off + ln:
            self._bad_chunk("the chunk declares more record bytes than it holds", where)
            return
        key = (
            usize,
            crc,
            rlen,
            int(buf[off : off + 8].view("<u8")[0]),
            zlib.crc32(buf[roff : roff + min(rlen, 4096)].tobytes()),
        )
        if crc != 0 and key in self.seen_chunks:
            self._bad_chunk("the chunk repeats an earlier one (a duplicate)", where)
            return
        self.seen_chunks.add(key)
        data = self._decompress(buf[roff : roff + rlen].tobytes(), usize, compression, where)
        if data is None:
            return
        if crc != 0 and zlib.crc32(data) != crc:
            self._bad_chunk("the uncompressed data fails its CRC", where)
            return
        inner = np.frombuffer(data, dtype=np.uint8)
        self._inner(inner, where)

    def _budget_ok(self, usize: int, where: int) -> bool:
        if usize > CHUNK_BUDGET_BYTES:
            self._bad_chunk(
                f"the chunk declares an uncompressed size above the budget of "
                f"{CHUNK_BUDGET_BYTES} bytes (a decompression bomb or a corrupt size)",
                where,
            )
            return False
        if self.decompressed + usize > self.total_budget:
            self._bad_chunk(
                "the chunks together decompress to more than "
                f"{TOTAL_BUDGET_RATIO} times the file size (a decompression bomb)",
                where,
            )
            return False
        return True

    def _decompress(self, raw: bytes, usize: int, compression: str, where: int) -> bytes | None:
        if not self._budget_ok(usize, where):
            return None
        try:
            if compression == "":
                data = raw
            elif compression == "zstd":
                with zstandard.ZstdDecompressor().stream_reader(io.BytesIO(raw)) as rd:
                    data = rd.read(usize + 1)
            elif compression == "lz4":
                data = lz4.frame.LZ4FrameDecompressor().decompress(raw, max_length=usize + 1)
            else:
                self._bad_chunk(f"unknown compression {compression[:20]!r}", where)
                return None
        except (zstandard.ZstdError, RuntimeError, OSError) as exc:
            self._bad_chunk(f"the compressed data is corrupt ({type(exc).__name__})", where)
            return None
        self.decompressed += len(data)
        if len(data) != usize:
            self._bad_chunk("the chunk decompresses to a size other than it declares", where)
            return None
        return data

    def _cut_chunk(self, buf: U8Array, pos: int, end: int) -> bool:
        """Recover the complete records of a chunk cut by the end of the file; True if it was one."""
        off = pos + 9
        try:
            usize, _crc, compression, roff, _rlen = self._chunk_header(buf, off, end - off)
        except ValueError:
            return False
        if roff >= end or not self._budget_ok(usize, pos):
            return False
        raw = buf[roff:end].tobytes()
        try:
            if compression == "":
                data = raw[:usize]
            elif compression == "zstd":
                data = zstandard.ZstdDecompressor().decompressobj().decompress(raw)[:usize]
            elif compression == "lz4":
                data = lz4.frame.LZ4FrameDecompressor().decompress(raw, max_length=usize)
            else:
                return False
        except (zstandard.ZstdError, RuntimeError, OSError):
            return False
        self.result.chunks += 1
        self.decompressed += len(data)
        self._inner(np.frombuffer(data, dtype=np.uint8), pos, cut=True)
        return True

    def _inner(self, inner: U8Array, where: int, *, cut: bool = False) -> None:
        pos, end = 0, inner.size
        while pos < end:
            ops, offs, lens, stop, status = self._scan(inner, pos, end)
            self._records(inner, ops, offs, lens, None)
            pos = int(stop)
            if status == 0:
                continue
            if cut:
                return
            nxt = int(_resync(inner, pos, end))
            if nxt < 0:
                self._skip(where, end - pos)
                return
            self._skip(where, nxt - pos)
            pos = nxt


def walk_mcap(path: str | Path, on_batch: BatchCallback) -> WalkResult:
    """Walk an MCAP file, calling ``on_batch`` for each run of messages, and return what it found.

    Raises
    ------
    LogNotFoundError
        The file cannot be opened.
    EmptyLogError
        The file is empty.
    CorruptLogError
        The file does not start with the MCAP magic.
    """
    p = Path(path)
    try:
        fh = p.open("rb")
    except OSError as exc:
        raise LogNotFoundError(p, f"cannot be read ({exc.strerror or exc}).") from exc
    with fh:
        size = p.stat().st_size
        if size == 0:
            raise EmptyLogError(p, "the file is empty (0 bytes).")
        head = fh.read(len(MAGIC))
        if head != MAGIC:
            raise CorruptLogError(
                p, f"the file does not start with the MCAP magic (found {head.hex(' ')}).", offset=0
            )
        walker = _Walker(p, size, on_batch)
        with mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as mm:
            buf = np.frombuffer(mm, dtype=np.uint8)
            try:
                end = size - len(MAGIC) if size >= 16 and mm[size - len(MAGIC) :] == MAGIC else size
                walker.walk(buf, len(MAGIC), end, 0)
            finally:
                del buf
        return walker.finish()
