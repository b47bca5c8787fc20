"""Damaged MCAP files (bad-inputs.md, MCAP rows): the prefix or the other chunks are kept and the
damage counted, or one LogError; never a traceback, a hang or an unbounded allocation."""

from __future__ import annotations

import struct
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
import zstandard
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.writer import CompressionType
from mcap_helpers import (
    JOY_DEF,
    MAGIC,
    channel_record,
    chunk_record,
    mcap_file,
    message_record,
    samples,
    schema_record,
    top_records,
    write_synthetic,
)

from parsers import CorruptLogError, EmptyLogError, LogError, ReadOptions, _mcap_walk, read_log
from parsers.mcap_log import read_mcap

_FUZZ = settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
N = 120


@pytest.fixture(scope="module")
def plain(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    """Uncompressed chunks (so that a flipped byte is seen by the CRC only)."""
    path = tmp_path_factory.mktemp("bad") / "plain.mcap"
    write_synthetic(path, samples(N), compression=CompressionType.NONE, chunk_size=3000)
    return path.read_bytes()


@pytest.fixture(scope="module")
def zstd(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    path = tmp_path_factory.mktemp("bad") / "zstd.mcap"
    write_synthetic(path, samples(N), chunk_size=3000)
    return path.read_bytes()


def _write(tmp_path: Path, data: bytes, name: str = "bad.mcap") -> Path:
    p = tmp_path / name
    p.write_bytes(data)
    return p


def _chunks(data: bytes) -> list[tuple[int, int]]:
    return [(off, ln) for op, off, ln in top_records(data) if op == 6]


def _kinds(rec: object) -> dict[str, int]:
    out: dict[str, int] = {}
    for d in rec.diagnostics:  # type: ignore[attr-defined]
        out[d.kind] = out.get(d.kind, 0) + d.count
    return out


def test_intact_files_read_without_damage(tmp_path: Path, plain: bytes, zstd: bytes) -> None:
    for data in (plain, zstd):
        rec = read_mcap(_write(tmp_path, data), ReadOptions())
        assert rec.message_counts == {"/imu": N, "/joy": N}
        assert not rec.damaged
    assert len(_chunks(zstd)) >= 4


def test_empty_noise_and_magic_only(tmp_path: Path) -> None:
    with pytest.raises(EmptyLogError):
        read_log(_write(tmp_path, b""))
    rng = np.random.default_rng(1)
    with pytest.raises(CorruptLogError, match="no MCAP record could be read"):
        read_log(_write(tmp_path, MAGIC + rng.bytes(5000)))
    rec = read_log(_write(tmp_path, MAGIC))
    assert rec.message_counts == {}


@pytest.mark.parametrize("fraction", [0.15, 0.4, 0.63, 0.9, 0.999])
def test_truncation_keeps_everything_before_the_cut(
    tmp_path: Path, zstd: bytes, fraction: float
) -> None:
    full = read_mcap(_write(tmp_path, zstd, "full.mcap"), ReadOptions())
    cut = int(len(zstd) * fraction)
    rec = read_log(_write(tmp_path, zstd[:cut]))
    assert "truncated" in _kinds(rec) or rec.message_counts == full.message_counts
    n = rec.signals["pitch"].samples if "pitch" in rec.signals else 0
    # Everything in chunks that end before the cut is there, and the values are the originals.
    kept = sum(rec.message_counts.values())
    in_complete_chunks = _messages_in_chunks(zstd, cut)
    assert kept >= in_complete_chunks
    if n:
        np.testing.assert_array_equal(rec.signals["pitch"].values, full.signals["pitch"].values[:n])


def _messages_in_chunks(data: bytes, cut: int) -> int:
    total = 0
    d = zstandard.ZstdDecompressor()
    for off, ln in _chunks(data):
        if off + ln > cut:
            break
        (usize,) = struct.unpack_from("<Q", data, off + 9 + 16)
        (clen,) = struct.unpack_from("<I", data, off + 9 + 28)
        roff = off + 9 + 32 + clen + 8
        inner = d.decompress(data[roff : off + ln], max_output_size=usize)
        pos = 0
        while pos < len(inner):
            (rl,) = struct.unpack_from("<Q", inner, pos + 1)
            total += inner[pos] == 5
            pos += 9 + rl
    return total


def test_cut_inside_the_last_chunk_recovers_its_complete_records(tmp_path: Path, plain: bytes) -> None:
    off, ln = _chunks(plain)[-1]
    rec = read_log(_write(tmp_path, plain[: off + ln // 2]))
    before = _count_plain(plain[:off] + MAGIC)
    assert sum(rec.message_counts.values()) > before  # part of the cut chunk was recovered
    assert _kinds(rec)["truncated"] == 1


def _count_plain(data: bytes) -> int:
    total = 0
    for off, ln in _chunks_until(data):
        (clen,) = struct.unpack_from("<I", data, off + 9 + 28)
        roff = off + 9 + 32 + clen + 8
        pos, end = roff, off + ln
        while pos < end:
            (rl,) = struct.unpack_from("<Q", data, pos + 1)
            total += data[pos] == 5
            pos += 9 + rl
    return total


def _chunks_until(data: bytes) -> list[tuple[int, int]]:
    out, pos = [], len(MAGIC)
    while pos + 9 <= len(data) - len(MAGIC):
        (ln,) = struct.unpack_from("<Q", data, pos + 1)
        if data[pos] == 6:
            out.append((pos, 9 + ln))
        pos += 9 + ln
    return out


def test_garbage_run_between_chunks_is_skipped_and_counted(tmp_path: Path, zstd: bytes) -> None:
    off, _ = _chunks(zstd)[2]
    junk = np.random.default_rng(7).bytes(777).replace(b"\x05", b"\x55").replace(b"\x06", b"\x66")
    rec = read_log(_write(tmp_path, zstd[:off] + junk + zstd[off:]))
    assert rec.message_counts == {"/imu": N, "/joy": N}
    diag = next(d for d in rec.diagnostics if d.kind == "skipped-bytes")
    assert diag.count == 777
    assert diag.offset == off


def test_zeroed_chunk_loses_only_that_chunk(tmp_path: Path, zstd: bytes) -> None:
    chunks = _chunks(zstd)
    off, ln = chunks[1]
    damaged = zstd[:off] + bytes(ln) + zstd[off + ln :]
    rec = read_log(_write(tmp_path, damaged))
    kinds = _kinds(rec)
    assert kinds["skipped-bytes"] == ln
    lost = _messages_in_chunks(zstd, off + ln) - _messages_in_chunks(zstd, off)
    assert sum(rec.message_counts.values()) == 2 * N - lost


def test_crc_failure_skips_that_chunk_and_counts_it(tmp_path: Path, plain: bytes) -> None:
    off, ln = _chunks(plain)[1]
    flip = off + ln - 40  # inside a message payload of chunk 1
    damaged = bytearray(plain)
    damaged[flip] ^= 0x5A
    rec = read_log(_write(tmp_path, bytes(damaged)))
    bad = [d for d in rec.diagnostics if "CRC" in d.message]
    assert len(bad) == 1
    assert bad[0].count == 1
    assert bad[0].offset == off
    assert rec.damaged


def test_duplicated_chunk_is_removed(tmp_path: Path, zstd: bytes) -> None:
    off, ln = _chunks(zstd)[1]
    rec = read_log(_write(tmp_path, zstd[: off + ln] + zstd[off : off + ln] + zstd[off + ln :]))
    assert rec.message_counts == {"/imu": N, "/joy": N}
    assert any("duplicate" in d.message for d in rec.diagnostics)


def _joy_records(n: int) -> bytes:
    from mcap_ros2._dynamic import serialize_dynamic

    enc = serialize_dynamic("sensor_msgs/msg/Joy", JOY_DEF)["sensor_msgs/msg/Joy"]
    out = schema_record(1, "sensor_msgs/msg/Joy", "ros2msg", JOY_DEF.encode())
    out += channel_record(1, 1, "/joy", "cdr")
    for i in range(n):
        msg = {
            "header": {"stamp": {"sec": 100, "nanosec": i}, "frame_id": "j"},
            "axes": [0.5] * 5,
            "buttons": [],
        }
        out += message_record(1, 10**9 * (100 + i), enc(msg))
    return out


def test_decompression_bomb_is_refused_before_decompressing(tmp_path: Path) -> None:
    # 1) A chunk that declares 6 GB: refused from its header.
    inner = _joy_records(3)
    bomb = chunk_record(inner, declared_size=6_200_000_000)
    ok = chunk_record(_joy_records(2))
    rec = read_log(_write(tmp_path, mcap_file(bomb, ok)))
    assert sum(rec.message_counts.values()) == 2
    assert any("budget" in d.message for d in rec.diagnostics)
    # 2) A chunk that lies: declares 1 KB, inflates to 64 MB; at most the declaration is produced.
    zeros = zstandard.ZstdCompressor(level=19).compress(bytes(64 * 1024 * 1024))
    liar = chunk_record(b"\x00" * 1024, compressed=zeros, compression="zstd", crc=0)
    path = _write(tmp_path, mcap_file(liar, ok), "liar.mcap")
    assert path.stat().st_size < 100_000
    tracemalloc.start()
    rec = read_log(path)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 16 * 1024 * 1024
    assert any("other than it declares" in d.message for d in rec.diagnostics)
    assert sum(rec.message_counts.values()) == 2


def test_budget_is_per_chunk(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    inner = _joy_records(4)
    monkeypatch.setattr(_mcap_walk, "CHUNK_BUDGET_BYTES", len(inner) - 1)
    with pytest.raises(CorruptLogError, match="budget"):
        read_log(_write(tmp_path, mcap_file(chunk_record(inner))))
    rec = read_log(_write(tmp_path, mcap_file(chunk_record(inner), chunk_record(_joy_records(1)))))
    assert rec.message_counts == {"/joy": 1}
    assert any("budget" in d.message for d in rec.diagnostics)


def test_huge_declared_lengths_are_bounded(tmp_path: Path, zstd: bytes) -> None:
    off, _ = _chunks(zstd)[2]
    damaged = bytearray(zstd)
    damaged[off + 1 : off + 9] = struct.pack("<Q", 2**63 - 1)
    rec = read_log(_write(tmp_path, bytes(damaged)))
    assert 0 < sum(rec.message_counts.values()) < 2 * N
    assert rec.damaged
    # A message whose string field declares 4 GB inside a valid record.
    bad_schema = b"\x03" + struct.pack("<Q", 10) + struct.pack("<HI", 1, 0xFFFFFFFF) + b"abcd"
    rec = read_log(_write(tmp_path, mcap_file(bad_schema, _joy_records(2)), "s.mcap"))
    assert rec.message_counts == {"/joy": 2}
    assert any("fields running past" in d.message for d in rec.diagnostics)


def test_dangling_channel_and_schema_references(tmp_path: Path) -> None:
    recs = _joy_records(3)
    orphan = message_record(9, 10**11, b"\x00\x01\x00\x00")
    no_schema = channel_record(2, 77, "/ghost", "cdr") + message_record(2, 10**11, b"\x00\x01\x00\x00")
    rec = read_log(_write(tmp_path, mcap_file(recs, orphan, no_schema)))
    assert rec.message_counts == {"/joy": 3, "/ghost": 0}
    d = next(d for d in rec.diagnostics if "never defines" in d.message)
    assert d.count == 2


def test_broken_summary_and_footer_cost_nothing(tmp_path: Path, zstd: bytes) -> None:
    ops = top_records(zstd)
    data_end, length = next((off, ln) for op, off, ln in ops if op == 15)
    # The summary after DataEnd is garbage: never read, no damage (the footer and magic are whole).
    after = data_end + length
    tail = len(MAGIC) + 29  # the Footer record and the closing magic
    garbage = np.random.default_rng(3).bytes(len(zstd) - after)
    damaged = zstd[:after] + garbage[:-tail] + zstd[-tail:]
    rec = read_log(_write(tmp_path, damaged))
    assert rec.message_counts == {"/imu": N, "/joy": N}
    assert not rec.damaged
    # Garbage over the footer and the magic too: the data is all there, the lost end is damage.
    damaged = zstd[:after] + garbage
    rec = read_log(_write(tmp_path, damaged, "a.mcap"))
    assert rec.message_counts == {"/imu": N, "/joy": N}
    assert [d.kind for d in rec.diagnostics if d.damage] == ["truncated"]
    # DataEnd destroyed too: the data is all there; the garbage is counted, not trusted.
    damaged = zstd[:data_end] + np.random.default_rng(3).bytes(len(zstd) - data_end)
    rec = read_log(_write(tmp_path, damaged, "b.mcap"))
    assert rec.message_counts == {"/imu": N, "/joy": N}


def test_undecodable_payload_is_counted_per_channel(tmp_path: Path) -> None:
    recs = _joy_records(3) + message_record(1, 10**12, b"\x00\x01\x00\x00\xff")
    rec = read_mcap(_write(tmp_path, mcap_file(recs)), ReadOptions(), engine="reference")
    d = next(d for d in rec.diagnostics if "could not be decoded" in d.message)
    assert d.count == 1
    assert rec.signals["stick_pitch"].samples == 3


@_FUZZ
@given(
    start=st.integers(min_value=8, max_value=10**9),
    length=st.integers(min_value=1, max_value=600),
    fill=st.sampled_from([b"\x00", b"\xff", b"\x05", b"\x06", None]),
)
def test_fuzz_overwritten_regions_never_raise_anything_but_log_error(
    tmp_path: Path, zstd: bytes, start: int, length: int, fill: bytes | None
) -> None:
    start %= len(zstd)
    junk = np.random.default_rng(start).bytes(length) if fill is None else fill * length
    damaged = (zstd[:start] + junk + zstd[start + length :])[: len(zstd)]
    try:
        rec = read_log(_write(tmp_path, damaged))
    except LogError as exc:
        message = str(exc)
        rec = None
    if rec is None:
        assert message.startswith(str(tmp_path))
        return
    assert sum(rec.message_counts.values()) <= 2 * N + 1
    for sig in rec.signals.values():
        assert bool(np.all(np.diff(sig.time_s) >= 0))


def _summary_start(data: bytes) -> int:
    """Where the summary section begins, from the Footer record before the closing magic (MCAP
    spec: op 0x02, length 20, summary_start u64, summary_offset_start u64, summary_crc u32)."""
    footer = len(data) - len(MAGIC) - 29
    assert data[footer] == 2
    assert struct.unpack_from("<Q", data, footer + 1)[0] == 20
    (start,) = struct.unpack_from("<Q", data, footer + 9)
    assert 0 < start < footer
    return int(start)


@pytest.mark.parametrize("where", [0.0, 0.5, "footer", "magic"])
def test_a_cut_inside_the_summary_is_noted_with_its_offset(
    tmp_path: Path, zstd: bytes, where: float | str, capsys: pytest.CaptureFixture[str]
) -> None:
    """The fuzz finding: a file cut after its data section was reported clean (rc 0) although its
    footer was gone. The messages are all there; the missing end is damage, at the file's size."""
    start = _summary_start(zstd)
    if where == "footer":
        cut = len(zstd) - len(MAGIC) - 10  # inside the Footer record
    elif where == "magic":
        cut = len(zstd) - 3  # inside the closing magic
    else:
        cut = start + int(float(where) * (len(zstd) - start))
    assert start <= cut < len(zstd)
    path = _write(tmp_path, zstd[:cut])
    rec = read_log(path)
    assert rec.message_counts == {"/imu": N, "/joy": N}
    (note,) = [d for d in rec.diagnostics if d.kind == "truncated"]
    assert note.damage
    assert note.offset == cut
    assert "without its footer and closing magic" in note.message
    from pio_inspect.cli import main

    assert main(["info", str(path)]) == 3
    assert f"byte {cut}" in capsys.readouterr().err
