"""ROS 1 bags whose bz2 / lz4 chunks are damaged or cut: the intact blocks' messages come back.

What must come back is known without our walk: the bags are written with rosbags' Writer with known
roll rates (message i has rate 0.001 (i + 1) and time 1e18 + i 1e7 ns), rosbags' index of the
undamaged bag gives each message's chunk and offset in the chunk's output, and the compression
libraries themselves say how much of a stream's output precedes a place in it: ``bz2`` and the lz4
frame decoder emit a block's output only once the whole block is read, so the output of a stream
prefix is the output of the blocks wholly inside it.
"""

from __future__ import annotations

import bz2
import struct
from dataclasses import dataclass
from pathlib import Path

import lz4.frame  # type: ignore[import-untyped]
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rosbag_helpers import overwrite_and_read, write_imu_bag
from rosbags.rosbag1 import Reader

from parsers import read_log
from parsers._bag1_chunks import inflate
from parsers._bag1_walk import walk_bag1
from pio_inspect.cli import main

N = 5000
CHUNK_BYTES = 600_000
RATES = 0.001 * np.arange(1, N + 1)
KINDS = {
    "bz2": {"compression": "bz2", "bz2_level": 1},  # 100 kB blocks: several per chunk
    "lz4": {"compression": "lz4", "lz4_block_checksums": True},  # 64 KiB blocks, linked
    "lz4-independent": {"compression": "lz4", "lz4_block_checksums": True, "lz4_linked": False},
}


@dataclass(frozen=True)
class Chunk:
    """A chunk of the undamaged bag: its record offset, compressed data span, output, messages."""

    pos: int
    data_start: int
    data_len: int
    output: bytes
    #: (message index, start, end) of each message record in the chunk's output.
    messages: tuple[tuple[int, int, int], ...]


def _layout(path: Path, compression: str) -> list[Chunk]:
    data = path.read_bytes()
    with Reader(path) as reader:
        entries = sorted(e for es in reader.indexes.values() for e in es)
        positions = [c.pos for c in reader.chunk_infos]
    out = []
    for pos in positions:
        (hlen,) = struct.unpack_from("<I", data, pos)
        (dlen,) = struct.unpack_from("<I", data, pos + 4 + hlen)
        start = pos + 8 + hlen
        raw = data[start : start + dlen]
        output = bz2.decompress(raw) if compression == "bz2" else lz4.frame.decompress(raw)
        msgs = []
        for e in entries:
            if e.chunk_pos != pos:
                continue
            (mh,) = struct.unpack_from("<I", output, e.offset)
            (md,) = struct.unpack_from("<I", output, e.offset + 4 + mh)
            msgs.append(((e.time - 10**18) // 10**7, e.offset, e.offset + 8 + mh + md))
        out.append(Chunk(pos, start, dlen, output, tuple(msgs)))
    return out


@pytest.fixture(scope="module")
def bags(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Path, list[Chunk]]]:
    folder = tmp_path_factory.mktemp("bags")
    out = {}
    for name, kw in KINDS.items():
        path = folder / f"{name}.bag"
        write_imu_bag(path, RATES, chunk_bytes=CHUNK_BYTES, **kw)  # type: ignore[arg-type]
        chunks = _layout(path, str(kw["compression"]))
        assert len(chunks) >= 3
        out[name] = (path, chunks)
    return out


def _prefix_output(compression: str, stream: bytes) -> int:
    """Bytes the library outputs from a prefix of a compressed stream (its complete blocks), asked
    for more until it has nothing left (it may hold back output it already decoded)."""
    dec = bz2.BZ2Decompressor() if compression == "bz2" else lz4.frame.LZ4FrameDecompressor()
    got = len(dec.decompress(stream))
    while not dec.eof and (more := len(dec.decompress(b""))):
        got += more
    return got


def _lz4_block_starts(stream: bytes) -> list[int]:
    """Offsets of the block headers of an LZ4 frame (frame format spec: FLG bit 3 content size,
    bit 0 dictionary id, bit 4 block checksums)."""
    flg = stream[4]
    pos = 7 + (8 if flg & 0x08 else 0) + (4 if flg & 0x01 else 0)
    starts = []
    while True:
        (word,) = struct.unpack_from("<I", stream, pos)
        if word == 0:
            return starts
        starts.append(pos)
        pos += 4 + (word & 0x7FFFFFFF) + (4 if flg & 0x10 else 0)


def _damaged_block_end(compression: str, stream: bytes, flip: int, before: int) -> int:
    """The output offset where the blocks after the one holding byte ``flip`` begin (undamaged
    stream): the smallest stream prefix whose output passes ``before`` ends that block."""
    lo, hi = flip, len(stream)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if _prefix_output(compression, stream[:mid]) > before:
            hi = mid
        else:
            lo = mid
    return _prefix_output(compression, stream[:hi])


def _flip(data: bytes, at: int) -> bytes:
    return data[:at] + bytes([data[at] ^ 0x55]) + data[at + 1 :]


def _roll_rates(path: Path) -> np.ndarray:
    return read_log(path).signals["roll_rate"].values


@pytest.mark.parametrize("kind", ["bz2", "lz4"])
def test_undamaged_compressed_bags_walk_like_rosbags(
    bags: dict[str, tuple[Path, list[Chunk]]], kind: str
) -> None:
    path, _ = bags[kind]
    walked: list[tuple[int, bytes]] = []
    walk = walk_bag1(path, lambda conn, t_ns, raw: walked.append((t_ns, raw)))
    with Reader(path) as reader:
        reference = [(t, bytes(raw)) for _c, t, raw in reader.messages()]
    assert walked == reference
    assert walk.diagnostics == []


@pytest.mark.parametrize(
    ("kind", "fraction"), [("bz2", 0.3), ("bz2", 0.85), ("lz4", 0.5), ("lz4-independent", 0.5)]
)
def test_a_flipped_byte_in_a_chunk_loses_only_its_damaged_block(
    tmp_path: Path, bags: dict[str, tuple[Path, list[Chunk]]], kind: str, fraction: float
) -> None:
    path, chunks = bags[kind]
    k = 1
    chunk = chunks[k]
    data = path.read_bytes()
    stream = data[chunk.data_start : chunk.data_start + chunk.data_len]
    comp = str(KINDS[kind]["compression"])
    if comp == "lz4":  # the middle byte of the middle block's compressed data
        starts = _lz4_block_starts(stream)
        j = len(starts) // 2
        (word,) = struct.unpack_from("<I", stream, starts[j])
        flip = starts[j] + 4 + (word & 0x7FFFFFFF) // 2
    else:
        flip = int(fraction * chunk.data_len)
    before = _prefix_output(comp, stream[:flip])
    # linked lz4 blocks refer to the output before them: nothing after the damaged one is decoded
    after = len(chunk.output) if kind == "lz4" else _damaged_block_end(comp, stream, flip, before)
    damaged = tmp_path / "damaged.bag"
    damaged.write_bytes(_flip(data, chunk.data_start + flip))

    rec = read_log(damaged)
    kept_in_k = [i for i, s, e in chunk.messages if e <= before or s >= after]
    expected = sorted([i for c in chunks if c is not chunk for i, _s, _e in c.messages] + kept_in_k)
    np.testing.assert_array_equal(rec.signals["roll_rate"].values, RATES[expected])
    assert 0 < len(kept_in_k) < len(chunk.messages)
    note = next(d for d in rec.diagnostics if d.kind == "bad-frames" and d.offset == chunk.pos)
    assert note.count == len(chunk.messages) - len(kept_in_k)
    assert f"{note.count} of its {len(chunk.messages)} messages" in note.message
    assert sum(rec.message_counts.values()) == len(expected)


@pytest.mark.parametrize("kind", ["bz2", "lz4"])
def test_a_cut_inside_the_last_compressed_chunk_keeps_its_complete_blocks(
    tmp_path: Path, bags: dict[str, tuple[Path, list[Chunk]]], kind: str
) -> None:
    path, chunks = bags[kind]
    last = chunks[-1]
    data = path.read_bytes()
    cut_in = int(0.8 * last.data_len)
    before = _prefix_output(kind, data[last.data_start : last.data_start + cut_in])
    cut = tmp_path / "cut.bag"
    cut.write_bytes(data[: last.data_start + cut_in])

    rec = read_log(cut)
    kept_in_last = [i for i, _s, e in last.messages if e <= before]
    expected = [i for c in chunks[:-1] for i, _s, _e in c.messages] + kept_in_last
    assert kept_in_last  # the cut chunk gives its first blocks' messages
    np.testing.assert_array_equal(rec.signals["roll_rate"].values, RATES[sorted(expected)])
    cuts = [d for d in rec.diagnostics if d.kind == "truncated" and d.offset == last.pos]
    assert len(cuts) == 1
    assert cuts[0].count == len(last.output) - max(e for i, _s, e in last.messages if i in kept_in_last)


def test_a_bz2_chunk_whose_only_block_is_damaged_is_counted_and_the_others_read(
    tmp_path: Path,
) -> None:
    path = tmp_path / "big_blocks.bag"
    write_imu_bag(path, RATES[:1500], compression="bz2", chunk_bytes=100_000)  # level 9: 1 block
    chunks = _layout(path, "bz2")
    chunk = chunks[1]
    damaged = tmp_path / "damaged.bag"
    damaged.write_bytes(_flip(path.read_bytes(), chunk.data_start + chunk.data_len // 2))
    rec = read_log(damaged)
    expected = sorted(i for c in chunks if c is not chunk for i, _s, _e in c.messages)
    np.testing.assert_array_equal(rec.signals["roll_rate"].values, RATES[expected])
    note = next(d for d in rec.diagnostics if d.offset == chunk.pos)
    assert note.kind == "bad-frames"
    assert note.count == len(chunk.messages)


@pytest.mark.parametrize("kind", ["bz2", "lz4"])
def test_info_on_a_damaged_compressed_bag_exits_3_naming_the_file_and_the_chunk(
    tmp_path: Path,
    bags: dict[str, tuple[Path, list[Chunk]]],
    kind: str,
    capsys: pytest.CaptureFixture[str],
) -> None:
    path, chunks = bags[kind]
    chunk = chunks[1]
    data = path.read_bytes()
    stream = data[chunk.data_start : chunk.data_start + chunk.data_len]
    if kind == "lz4":
        starts = _lz4_block_starts(stream)
        flip = starts[len(starts) // 2] + 10
    else:
        flip = chunk.data_len // 2
    damaged = tmp_path / f"damaged_{kind}.bag"
    damaged.write_bytes(_flip(data, chunk.data_start + flip))
    assert main(["info", str(damaged)]) == 3
    err = capsys.readouterr().err
    assert str(damaged) in err
    assert f"byte {chunk.pos}" in err
    assert "Traceback" not in err


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    kind=st.sampled_from(["bz2", "lz4"]),
    where=st.floats(min_value=0.0, max_value=1.0),
    length=st.integers(min_value=1, max_value=6000),
    fill=st.sampled_from([b"\x00", b"\xff", None]),
)
def test_any_overwritten_region_gives_only_exact_values_or_our_error(
    tmp_path: Path,
    bags: dict[str, tuple[Path, list[Chunk]]],
    kind: str,
    where: float,
    length: int,
    fill: bytes | None,
) -> None:
    """bz2 blocks carry a CRC and these lz4 blocks a checksum: whatever is overwritten, every
    value read is one that was written, in order, or the file is refused with our error."""
    path, _ = bags[kind]
    data = path.read_bytes()
    start = int(where * (len(data) - 1))
    rec = overwrite_and_read(tmp_path, "any.bag", data, start, length, fill)
    if rec is None:
        return
    got = rec.signals["roll_rate"].values if "roll_rate" in rec.signals else np.array([])
    assert np.isin(got, RATES).all()
    assert bool(np.all(np.diff(got) > 0))


def test_a_bz2_stream_whose_header_is_damaged_keeps_every_block() -> None:
    """The blocks are found by their magic, not through the stream header."""
    rng = np.random.default_rng(2)
    raw = b"".join(struct.pack("<I", i) + rng.bytes(40) + bytes(200) for i in range(3000))
    stream = bz2.compress(raw, 1)
    got = inflate(b"XXXX" + stream[4:], "bz2", len(raw))
    assert b"".join(got.pieces) == bz2.decompress(stream) == raw
    assert not got.complete
    assert got.bad_blocks == 0
    assert "header" in got.detail


#: A bzip2 stream ends with a 48-bit end magic, the 32-bit combined CRC and at most 7 bits of
#: padding: its last 10 bytes (80 bits) hold nothing of the last block (bzip2's format).
_BZ2_TRAILER_BYTES = 10


@pytest.mark.parametrize(
    ("kind", "level"), [("bz2", 9), ("bz2", 1), ("lz4", None)], ids=["bz2-1-block", "bz2", "lz4"]
)
def test_garbage_over_a_chunks_stream_end_keeps_every_block(
    tmp_path: Path, kind: str, level: int | None, capsys: pytest.CaptureFixture[str]
) -> None:
    """The fuzz finding: garbage where a bz2 chunk's stream ends lost the whole chunk ("a linear
    walk found no message record") while lz4 kept its complete blocks; both keep them now."""
    path = tmp_path / "one_chunk.bag"
    n = 3000
    kw = {"bz2_level": level} if level is not None else {}
    write_imu_bag(path, RATES[:n], compression=kind, chunk_bytes=10**7, **kw)  # type: ignore[arg-type]
    (chunk,) = _layout(path, kind)
    data = path.read_bytes()
    end = chunk.data_start + chunk.data_len
    trailer = _BZ2_TRAILER_BYTES if kind == "bz2" else 4  # lz4: the end mark (no content checksum)
    junk = np.random.default_rng(7).bytes(trailer)
    damaged = tmp_path / "garbage_end.bag"
    damaged.write_bytes(data[: end - trailer] + junk + data[end:])

    rec = read_log(damaged)
    np.testing.assert_array_equal(rec.signals["roll_rate"].values, RATES[:n])
    note = next(d for d in rec.diagnostics if d.offset == chunk.pos)
    assert note.kind == "bad-frames"
    assert note.damage
    assert f"{n} message(s) read" in note.message
    if kind == "bz2":
        assert "end mark is missing or damaged" in note.message
    assert main(["info", str(damaged)]) == 3


def test_garbage_into_the_last_bz2_block_drops_only_that_block(tmp_path: Path) -> None:
    path = tmp_path / "blocks.bag"
    write_imu_bag(path, RATES[:3000], compression="bz2", bz2_level=1, chunk_bytes=10**7)
    (chunk,) = _layout(path, "bz2")
    data = path.read_bytes()
    stream = data[chunk.data_start : chunk.data_start + chunk.data_len]
    cut_at = chunk.data_len - 40  # 30 bytes into the last block: it fails its CRC
    before = _prefix_output("bz2", stream[:cut_at])  # the output of the blocks before it
    end = chunk.data_start + chunk.data_len
    damaged = tmp_path / "garbage_last_block.bag"
    damaged.write_bytes(data[: end - 40] + bytes(40) + data[end:])
    rec = read_log(damaged)
    kept = [i for i, _s, e in chunk.messages if e <= before]
    assert 0 < len(kept) < len(chunk.messages)
    np.testing.assert_array_equal(rec.signals["roll_rate"].values, RATES[kept])
