"""The fast tlog engine gives what pymavlink's parser gives, value for value, damaged input included."""

from __future__ import annotations

import contextlib
import struct
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pymavlink.generator.mavcrc import x25crc
from tlog_helpers import (
    REAL_TLOG,
    SAMPLE_LOGS,
    assert_same_record,
    assert_same_scan,
    history,
    write,
)

from parsers import LogError, ReadOptions, read_log
from parsers._mavlink_fast import scan_fast, x25_crc
from parsers._mavlink_ref import scan_pymavlink
from parsers._tlog_assemble import DEFAULT_MESSAGES, assemble
from parsers._tlog_scan import TlogScan
from parsers.mavlink_tlog import read_tlog
from parsers.writers.tlog import entry_offsets, flip_bit, insert_bytes


def both(path: Path) -> tuple[TlogScan, TlogScan]:
    return scan_fast(path, DEFAULT_MESSAGES), scan_pymavlink(path, DEFAULT_MESSAGES)


def assert_engines_agree(path: Path) -> None:
    """Same scan from both engines, and the same record from each scan."""
    fast, ref = both(path)
    assert_same_scan(fast, ref)
    try:
        rec_fast = assemble(path, fast, {}, "", None)
    except LogError as exc:
        with pytest.raises(type(exc)):
            assemble(path, ref, {}, "", None)
        return
    assert_same_record(rec_fast, assemble(path, ref, {}, "", None))


@settings(max_examples=60, deadline=None)
@given(st.binary(min_size=0, max_size=300), st.integers(-1, 255))
def test_crc_is_pymavlinks_x25(data: bytes, extra: int) -> None:
    ref = x25crc(data)
    if extra >= 0:
        ref.accumulate(bytes([extra]))
    assert x25_crc(data, extra) == ref.crc


@pytest.fixture(scope="module")
def sample(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("tlog") / "sample.tlog"
    return write(path, history(duration_s=4.0), reboots_s=(2.5,), manual_control=True)


@pytest.fixture(scope="module")
def sample_v1(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("tlog") / "sample_v1.tlog"
    return write(path, history(duration_s=4.0), mavlink2=False)


def test_engines_agree_on_written_logs(sample: Path, sample_v1: Path) -> None:
    for path in (sample, sample_v1):
        assert scan_fast(path, DEFAULT_MESSAGES).valid_frames > 100
        assert_same_record(
            read_tlog(path, ReadOptions()), read_tlog(path, ReadOptions(), engine="pymavlink")
        )
        assert_engines_agree(path)


def test_chunked_walk_equals_one_pass(sample: Path, tmp_path: Path) -> None:
    data = sample.read_bytes()
    damaged = tmp_path / "d.tlog"
    damaged.write_bytes(
        insert_bytes(flip_bit(data, len(data) // 3, 5), len(data) // 2, b"\x00" * 700)[:-9]
    )
    for path in (sample, damaged):
        whole = scan_fast(path, DEFAULT_MESSAGES)
        for chunk in (1200, 4099):
            assert_same_scan(scan_fast(path, DEFAULT_MESSAGES, chunk_bytes=chunk), whole)


def _real_tlogs() -> list[Path]:
    return sorted(REAL_TLOG.glob("*")) if REAL_TLOG.is_dir() else []


@pytest.mark.real_logs
@pytest.mark.parametrize("name", [p.name for p in _real_tlogs()] or ["absent"])
def test_engines_agree_on_real_logs(name: str) -> None:
    if not REAL_TLOG.is_dir():
        pytest.skip("../shared/real_logs is absent")
    assert_engines_agree(REAL_TLOG / name)


def test_engines_agree_on_sample_logs() -> None:
    logs = sorted(SAMPLE_LOGS.glob("*.tlog")) if SAMPLE_LOGS.is_dir() else []
    if not logs:
        pytest.skip("no sample_logs/*.tlog yet")
    for path in logs:
        assert_engines_agree(path)


def _check_damaged(path: Path) -> None:
    assert_engines_agree(path)
    with contextlib.suppress(LogError):
        read_log(path)  # through the sniffer: a record or our own error, nothing else


_SETTINGS = settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


@_SETTINGS
@given(cut=st.floats(0.0, 1.0))
def test_any_truncation(sample: Path, tmp_path: Path, cut: float) -> None:
    data = sample.read_bytes()
    path = tmp_path / "cut.tlog"
    path.write_bytes(data[: int(cut * len(data))])
    if path.stat().st_size == 0:
        with pytest.raises(LogError):
            read_log(path)
        return
    _check_damaged(path)


@_SETTINGS
@given(where=st.floats(0.0, 1.0), bit=st.integers(0, 7))
def test_any_bit_flip(sample_v1: Path, tmp_path: Path, where: float, bit: int) -> None:
    data = sample_v1.read_bytes()
    path = tmp_path / "flip.tlog"
    path.write_bytes(flip_bit(data, min(int(where * len(data)), len(data) - 1), bit))
    _check_damaged(path)


@_SETTINGS
@given(where=st.floats(0.0, 1.0), junk=st.binary(min_size=1, max_size=400))
def test_any_garbage_run(sample: Path, tmp_path: Path, where: float, junk: bytes) -> None:
    data = sample.read_bytes()
    offs = entry_offsets(data)
    path = tmp_path / "junk.tlog"
    path.write_bytes(insert_bytes(data, offs[int(where * (len(offs) - 1))], junk))
    _check_damaged(path)


def test_nothing_printed_on_stdout(
    sample: Path, tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    data = sample.read_bytes()
    path = tmp_path / "damaged.tlog"
    path.write_bytes(insert_bytes(data, len(data) // 2, b"\xfe" * 50)[:-7])
    for engine in ("fast", "pymavlink"):
        rec = read_tlog(path, ReadOptions(), engine=engine)  # type: ignore[arg-type]
        assert rec.damaged
    assert capfd.readouterr().out == ""


def test_signed_and_zero_truncated_frames(tmp_path: Path) -> None:
    from parsers._mavlink_dialect import dialect

    mav = dialect()
    link = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    link.signing.secret_key = bytes(range(32))
    link.signing.sign_outgoing = True
    link.signing.link_id = 3
    out = b""
    for k in range(20):
        # yaw and yawspeed are the last fields on the wire: zero, so MAVLink 2 truncates them.
        msg = mav.MAVLink_attitude_message(1000 + 20 * k, 0.01 * k, -0.02 * k, 0.0, 0.1, 0.2, 0.0)
        frame = bytes(msg.pack(link))
        link.seq = (link.seq + 1) % 256
        assert frame[2] & 1  # signed
        assert frame[1] < 28  # payload shorter than ATTITUDE's 28 bytes
        out += struct.pack(">Q", 1_700_000_000_000_000 + 20_000 * k) + frame
    path = tmp_path / "signed.tlog"
    path.write_bytes(out)
    assert_engines_agree(path)
    rec = read_log(path)
    assert not rec.damaged
    np.testing.assert_array_equal(
        rec.signals["roll"].values, np.float32(0.01 * np.arange(20)).astype(np.float64)
    )
    np.testing.assert_array_equal(
        rec.signals["pitch_rate"].values, np.full(20, np.float32(0.2), dtype=np.float64)
    )
