"""Inflate a ROS 1 bag chunk's compressed stream as far as it can be proven intact, block by block.

A damaged or cut ``bz2`` / ``lz4`` stream fails as a whole in one-shot decompression; both formats
are made of blocks, so the intact blocks are kept instead.

===========  ==================================================================================
format       how
===========  ==================================================================================
``lz4``      an LZ4 frame (magic ``04 22 4D 18``, descriptor, blocks of a uint32 size, the top bit
             meaning stored uncompressed, optional 4-byte block checksum, end mark 0, optional
             content checksum). The frame is fed to ``lz4.frame.LZ4FrameDecompressor`` one block
             at a time, so the library checks each (and its block checksum, if the frame has
             them); the output of the blocks before the first that fails is kept. Linked blocks
             (each may refer to the output before it, lz4's default) after a damaged one are not
             decoded. A frame whose content checksum fails is kept only if it has block
             checksums (otherwise the damaged block cannot be located: nothing is kept).
             Independent blocks (FLG bit 5) are decoded each on its own (the frame's header and
             the block, into a fresh decoder): a failed block is dropped and the blocks after
             it form a new piece, as for ``bz2``.
``bz2``      a bzip2 stream (``BZh`` and a level digit): blocks that each start with the 48-bit
             magic ``0x314159265359`` at any bit offset and carry their own CRC; the stream ends
             with ``0x177245385090`` and the combined CRC. As bzip2recover does, every block is
             cut out at its bit offsets and decoded on its own (wrapped into a one-block stream
             whose combined CRC is the block's CRC) by ``bz2.BZ2Decompressor``, which checks the
             CRC. A block that fails is dropped and the blocks after it are decoded: they form a
             new piece whose place in the chunk's output is unknown (the caller resynchronises).
             The last block, when no end mark follows it (the stream's end overwritten, or
             garbage where it should be), is found by feeding it to the decoder until output
             comes, then tried at each bit of that byte as a one-block stream: kept when its CRC
             checks, as lz4 keeps its complete blocks before a damaged end.
===========  ==================================================================================

Bounds: the output of one chunk is capped at ``max_bytes`` (the chunk's declared size, itself
capped by the caller's budget); each block is decompressed with ``max_length`` of what remains.
Traps: without block checksums (rosbags' writer uses none) an lz4 block whose literal bytes were
flipped decodes without error to wrong bytes, as an uncompressed chunk's would: that damage is not
seen here.
"""

from __future__ import annotations

import bz2
import struct
from dataclasses import dataclass

import lz4.frame  # type: ignore[import-untyped]
import numpy as np

__all__ = ["Inflated", "inflate"]

LZ4_MAGIC = b"\x04\x22\x4d\x18"
BZ2_BLOCK_MAGIC = 0x314159265359
BZ2_END_MAGIC = 0x177245385090
_BLOCK_BYTES = BZ2_BLOCK_MAGIC.to_bytes(6, "big")
_END_BYTES = BZ2_END_MAGIC.to_bytes(6, "big")
#: Bits of a bzip2 block before its Huffman data: the magic and the block CRC.
_BZ2_BLOCK_HEAD_BITS = 48 + 32


@dataclass(frozen=True)
class Inflated:
    """What came out of a chunk's compressed stream intact.

    Attributes
    ----------
    pieces
        Runs of intact output in stream order. The first starts the chunk's output when
        ``from_start``; a later piece follows a dropped block, at an unknown output offset.
    from_start
        The first piece is the start of the chunk's output.
    complete
        The whole stream decoded and checked; ``pieces`` is then the chunk's whole output.
    bad_blocks
        Compressed blocks that failed their check (or could not be located).
    cut
        The stream ends inside a block (the chunk was cut).
    detail
        What failed, for a message (empty when complete).
    """

    pieces: tuple[bytes, ...]
    from_start: bool
    complete: bool
    bad_blocks: int = 0
    cut: bool = False
    detail: str = ""

    @property
    def intact_bytes(self) -> int:
        """Bytes of intact output. [bytes]"""
        return sum(len(p) for p in self.pieces)


def inflate(data: bytes, compression: str, max_bytes: int) -> Inflated:
    """The intact output of ``data`` compressed with ``compression`` (``none``, ``bz2``, ``lz4``).

    An unknown compression gives no piece (``bad_blocks`` 1).
    """
    if compression == "none":
        return Inflated((data,), True, True)
    if compression == "lz4":
        return _lz4(data, max_bytes)
    if compression == "bz2":
        return _bz2(data, max_bytes)
    return Inflated((), False, False, 1, detail=f"unknown compression {compression[:20]!r}")


@dataclass(frozen=True)
class _Lz4Frame:
    """Where an LZ4 frame's descriptor ends and each complete block ends, and its flags."""

    head_end: int
    ends: tuple[int, ...]
    cut: bool
    block_checksums: bool
    independent: bool


def _lz4_blocks(data: bytes) -> _Lz4Frame | None:
    """The frame's block layout (FLG bit 5 independent blocks, 4 block checksums, 3 content size,
    0 dictionary id), or None without a frame header."""
    if len(data) < 7 or not data.startswith(LZ4_MAGIC):
        return None
    flg = data[4]
    block_sum = bool(flg & 0x10)
    pos = 6 + (8 if flg & 0x08 else 0) + (4 if flg & 0x01 else 0) + 1
    if pos > len(data):
        return None
    head = pos
    ends: list[int] = []
    cut = True
    while pos + 4 <= len(data):
        (word,) = struct.unpack_from("<I", data, pos)
        if word == 0:
            cut = False
            break
        nxt = pos + 4 + (word & 0x7FFFFFFF) + (4 if block_sum else 0)
        if nxt > len(data):
            break
        ends.append(nxt)
        pos = nxt
    return _Lz4Frame(head, tuple(ends), cut, block_sum, bool(flg & 0x20))


_LZ4_CUT = "an lz4 block runs past the end of the stream (cut, or its size is damaged)"


def _lz4(data: bytes, max_bytes: int) -> Inflated:
    frame = _lz4_blocks(data)
    if frame is None:
        return Inflated((), False, False, 1, detail="the lz4 frame header is damaged")
    if frame.independent:
        return _lz4_independent(data, frame, max_bytes)
    dec = lz4.frame.LZ4FrameDecompressor()
    out: list[bytes] = []
    got = 0
    start = 0
    for end in frame.ends:
        try:
            piece = dec.decompress(data[start:end], max_length=max(max_bytes - got, 1))
        except RuntimeError as exc:
            return Inflated(
                (b"".join(out),), True, False, 1, detail=f"an lz4 block fails to decode ({exc})"
            )
        if not dec.needs_input or got + len(piece) > max_bytes:
            return Inflated(
                (b"".join(out),), True, False, 1, detail="the lz4 blocks exceed the declared size"
            )
        out.append(bytes(piece))
        got += len(piece)
        start = end
    prefix = b"".join(out)
    if frame.cut:
        return Inflated((prefix,), True, False, 0, cut=True, detail=_LZ4_CUT)
    try:
        dec.decompress(data[start:], max_length=1)  # end mark and content checksum
    except RuntimeError as exc:
        return _lz4_end_failed(prefix, frame, exc)
    if not dec.eof:
        return Inflated((prefix,), True, False, 0, cut=True, detail="the lz4 frame is cut")
    return Inflated((prefix,), True, True)


def _lz4_end_failed(prefix: bytes, frame: _Lz4Frame, exc: RuntimeError) -> Inflated:
    """Every block decoded but the frame's end check failed: the blocks are kept only if each
    was checked by its own checksum."""
    keep = (prefix,) if frame.block_checksums else (b"",)
    detail = f"the lz4 frame fails its end check, content size or checksum ({exc})"
    return Inflated(keep, True, False, 1, detail=detail)


def _lz4_independent(data: bytes, frame: _Lz4Frame, max_bytes: int) -> Inflated:
    """Independent blocks: each decoded on its own (the frame's header, then the block, into a
    fresh decoder, which checks its checksum); a failed block is dropped and the next ones read."""
    header = data[: frame.head_end]
    pieces: list[bytes] = []
    run: list[bytes] = []
    from_start = True
    bad = 0
    got = 0
    detail = ""
    start = frame.head_end
    for end in frame.ends:
        dec = lz4.frame.LZ4FrameDecompressor()
        try:
            out = bytes(dec.decompress(header + data[start:end], max_length=max(max_bytes - got, 1)))
            ok = dec.needs_input and got + len(out) <= max_bytes
        except RuntimeError as exc:
            ok = False
            detail = detail or f"an lz4 block fails to decode ({exc})"
        start = end
        if ok:
            run.append(out)
            got += len(out)
            continue
        bad += 1
        detail = detail or "the lz4 blocks exceed the declared size"
        if run:
            pieces.append(b"".join(run))
        elif not pieces:
            from_start = False
        run = []
    if run:
        pieces.append(b"".join(run))
    if frame.cut:
        return Inflated(tuple(pieces), from_start, False, bad, True, detail or _LZ4_CUT)
    if bad:
        return Inflated(tuple(pieces), from_start, False, bad, detail=detail)
    check = lz4.frame.LZ4FrameDecompressor()
    try:
        check.decompress(data, max_length=max_bytes + 1)
    except RuntimeError as exc:
        return _lz4_end_failed(b"".join(pieces), frame, exc)
    if not check.eof:
        return Inflated(tuple(pieces), True, False, 0, cut=True, detail="the lz4 frame is cut")
    return Inflated(tuple(pieces), True, True)


def _marks(data: bytes) -> list[tuple[int, bool]]:
    """Bit offsets of every bzip2 block magic (True) and end-of-stream magic (False), in order."""
    arr = np.frombuffer(data + b"\x00", dtype=np.uint8).astype(np.uint16)
    found: list[tuple[int, bool]] = []
    for shift in range(8):
        if shift:
            view = (((arr[:-1] << shift) | (arr[1:] >> (8 - shift))) & 0xFF).astype(np.uint8)
            shifted = view.tobytes()
        else:
            shifted = data
        for magic, is_block in ((_BLOCK_BYTES, True), (_END_BYTES, False)):
            at = shifted.find(magic)
            while at >= 0:
                found.append((8 * at + shift, is_block))
                at = shifted.find(magic, at + 1)
    found.sort()
    return found


def _bits(data: bytes, start: int, end: int) -> int:
    """The bits ``[start, end)`` of ``data`` (most significant first) as an integer."""
    first = start // 8
    chunk = data[first : (end + 7) // 8]
    value = int.from_bytes(chunk, "big") >> (8 * len(chunk) - (end - 8 * first))
    return value & ((1 << (end - start)) - 1)


def _one_block_stream(data: bytes, start: int, end: int) -> bytes:
    """A bzip2 stream of the single block at bits ``[start, end)`` (its CRC as the combined CRC)."""
    nbits = end - start
    block = _bits(data, start, end)
    crc = (block >> (nbits - _BZ2_BLOCK_HEAD_BITS)) & 0xFFFFFFFF
    value = (((block << 48) | BZ2_END_MAGIC) << 32) | crc
    total = nbits + 80
    pad = -total % 8
    return b"BZh9" + (value << pad).to_bytes((total + pad) // 8, "big")


def _bz2(data: bytes, max_bytes: int) -> Inflated:
    # the blocks are found by their magic, so a damaged stream header costs only the first block's
    # place: without it, nothing is known to start the chunk's output
    marks = _marks(data)
    pieces: list[bytes] = []
    run: list[bytes] = []
    from_start = bool(marks) and marks[0] == (32, True)
    bad = 0 if from_start else 1
    details = [] if from_start else ["the first bz2 block cannot be located"]
    if data[:3] != b"BZh":
        details.append("the bz2 stream header is damaged")
    got = 0
    cut = False
    for i, (start, is_block) in enumerate(marks):
        if not is_block:
            continue
        if i + 1 == len(marks):
            # no mark follows: the stream ends inside this block (cut), or the block is whole and
            # the stream's end mark was overwritten (garbage after the last block)
            out, cut = _bz2_open_block(data, start, max_bytes - got)
            if out is None:
                if not cut:
                    bad += 1
                    details.append(f"the bz2 block at bit {start} fails its CRC or cannot be decoded")
                break
            details.append("the bz2 stream's end mark is missing or damaged (after its last block)")
            run.append(out)
            got += len(out)
            break
        out = _bz2_block(data, start, marks[i + 1][0], max_bytes - got)
        if out is None:
            bad += 1
            details.append(f"the bz2 block at bit {start} fails its CRC or cannot be decoded")
            if run:
                pieces.append(b"".join(run))
            elif not pieces:
                from_start = False
            run = []
            continue
        run.append(out)
        got += len(out)
    if run:
        pieces.append(b"".join(run))
    if cut:
        details.append("the bz2 stream is cut inside a block")
    return Inflated(tuple(pieces), from_start, not details, bad, cut, "; ".join(details[:1]))


#: Bytes fed to the decoder at once while looking for where an open-ended block stops.
_OPEN_STEP_BYTES = 1 << 16


def _bz2_open_block(data: bytes, start: int, room: int) -> tuple[bytes | None, bool]:
    """The output of the block starting at bit ``start`` that no mark follows, or None; and
    whether the data ends inside the block (cut: the decoder wanted more, and never failed).

    Its end is not known: the block is fed to the decoder (as a stream of its own, from ``start``
    to the end of ``data``) in steps, then a byte at a time within the step where output first
    comes or the decoder fails. The decoder emits output once it has read the block's last bit,
    so that byte holds the block's end; each of its bit positions (and the byte's before) is then
    tried as the end of a one-block stream, whose decoding checks the block's CRC
    (:func:`_bz2_block`). None when the block is cut (the data ends inside it), damaged, or its
    output exceeds ``room``.
    """
    nbits = 8 * len(data) - start
    if nbits <= _BZ2_BLOCK_HEAD_BITS:
        return None, True
    pad = -nbits % 8
    stream = b"BZh9" + (_bits(data, start, 8 * len(data)) << pad).to_bytes((nbits + pad) // 8, "big")
    step_at = _first_output(stream, range(0, len(stream), _OPEN_STEP_BYTES), _OPEN_STEP_BYTES, b"")
    if step_at < 0:
        return None, True
    last = min(step_at + _OPEN_STEP_BYTES, len(stream))
    byte_at = _first_output(stream, range(step_at, last), 1, stream[:step_at])
    if byte_at < 0:
        return None, False
    for end_bit in range(8 * byte_at + 8, 8 * byte_at - 8, -1):
        end = start + end_bit - 32  # stream bits after "BZh9" are the data's bits from ``start``
        if end <= start + _BZ2_BLOCK_HEAD_BITS or end > 8 * len(data):
            continue
        out = _bz2_block(data, start, end, room)
        if out is not None:
            return out, False
    return None, False


def _first_output(stream: bytes, starts: range, step: int, before: bytes) -> int:
    """The first of ``starts`` whose feed of ``step`` bytes gives output or fails, or -1."""
    dec = bz2.BZ2Decompressor()
    try:
        if before and dec.decompress(before):
            return -1  # output before the step: not the case this is called for
    except (OSError, EOFError, ValueError):
        return -1
    for at in starts:
        try:
            if dec.decompress(stream[at : at + step]):
                return at
        except (OSError, EOFError, ValueError):
            return at
    return -1


def _bz2_block(data: bytes, start: int, end: int, room: int) -> bytes | None:
    """The output of the block at bits ``[start, end)``, or None if it fails or exceeds ``room``."""
    if end - start <= _BZ2_BLOCK_HEAD_BITS:
        return None
    dec = bz2.BZ2Decompressor()
    try:
        out = dec.decompress(_one_block_stream(data, start, end), max_length=max(room, 0) + 1)
    except (OSError, EOFError, ValueError):
        return None
    return out if dec.eof and len(out) <= room else None
