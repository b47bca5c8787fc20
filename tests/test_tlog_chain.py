"""The numpy walk of clean tlog stretches gives what the compiled walker gives, damage included.

``scan_fast(walker="auto")`` (the default: numpy along the length chain, the compiled walker from
the first entry the chain cannot keep) is compared with ``walker="compiled"`` (the compiled walker
throughout, the engine of before, itself held equal to pymavlink in test_tlog_engines.py): the
damage ledger, the per-type counts and every decoded value must be identical, on the shipped
sample, on real tlogs, and on damaged mutants (cut, garbage inserted, bits flipped, chunked walks
whose chunk edges fall anywhere). A clean tlog is read without importing numba at all.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pymavlink.generator.mavcrc import x25crc
from tlog_helpers import REAL_TLOG, SAMPLE_LOGS, assert_same_scan, history, write

from parsers._mavlink_fast import _CRC_TABLE, scan_fast
from parsers._tlog_assemble import DEFAULT_MESSAGES
from parsers._tlog_chain import CrcTerms
from parsers._tlog_scan import TlogScan
from parsers.writers.tlog import entry_offsets, flip_bit, insert_bytes

ROOT = Path(__file__).resolve().parents[1]
SAMPLE_TLOG = SAMPLE_LOGS / "pio_flight.tlog"


def _both(path: Path, chunk_bytes: int | None = None) -> tuple[TlogScan, TlogScan]:
    kw = {} if chunk_bytes is None else {"chunk_bytes": chunk_bytes}
    auto = scan_fast(path, DEFAULT_MESSAGES, **kw)  # type: ignore[arg-type]
    compiled = scan_fast(path, DEFAULT_MESSAGES, walker="compiled", **kw)  # type: ignore[arg-type]
    return auto, compiled


def assert_walkers_agree(path: Path, chunk_bytes: int | None = None) -> TlogScan:
    auto, compiled = _both(path, chunk_bytes)
    assert_same_scan(auto, compiled)
    return auto


@settings(max_examples=80, deadline=None)
@given(st.binary(min_size=0, max_size=300))
def test_crc_terms_are_pymavlinks_x25(data: bytes) -> None:
    """The CRC as a sum of per-byte terms (and of byte-pair terms) is pymavlink's X.25 CRC."""
    terms = CrcTerms(_CRC_TABLE[0])
    n = len(data)
    crc = terms.init[n]
    for i, b in enumerate(data):
        crc ^= int(terms.byte_terms[n - 1 - i, b])
    assert crc == x25crc(data).crc
    if n % 2 == 0:
        pairs = np.frombuffer(data, dtype="<u2")
        crc2 = terms.init[n]
        for j, w in enumerate(pairs.tolist()):
            crc2 ^= int(terms.pair(n // 2 - 1 - j)[w])
        assert crc2 == crc


def test_sample_tlog_is_walked_alike() -> None:
    if not SAMPLE_TLOG.is_file():
        pytest.skip("sample_logs/pio_flight.tlog is absent")
    scan = assert_walkers_agree(SAMPLE_TLOG)
    assert scan.valid_frames > 1000
    assert scan.bad_frames == 0
    assert scan.skipped_bytes == 0
    assert scan.truncated_offset is None
    for chunk in (1200, 4099, 65_536):  # chunk edges anywhere: the carry and the margin
        assert_same_scan(scan_fast(SAMPLE_TLOG, DEFAULT_MESSAGES, chunk_bytes=chunk), scan)


def _real_tlogs() -> list[Path]:
    return sorted(REAL_TLOG.glob("*.tlog")) if REAL_TLOG.is_dir() else []


@pytest.mark.real_logs
@pytest.mark.parametrize("name", [p.name for p in _real_tlogs()] or ["absent"])
def test_real_tlogs_are_walked_alike(name: str) -> None:
    if not REAL_TLOG.is_dir():
        pytest.skip("../shared/real_logs is absent")
    path = REAL_TLOG / name
    assert_walkers_agree(path)
    assert_walkers_agree(path, chunk_bytes=5000)


@pytest.fixture(scope="module")
def mav1_and_2(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    folder = tmp_path_factory.mktemp("chain")
    v2 = write(folder / "v2.tlog", history(duration_s=4.0), reboots_s=(2.5,), manual_control=True)
    v1 = write(folder / "v1.tlog", history(duration_s=4.0), mavlink2=False)
    return v1, v2


def test_written_logs_are_walked_alike(mav1_and_2: tuple[Path, Path]) -> None:
    for path in mav1_and_2:
        scan = assert_walkers_agree(path)
        assert scan.valid_frames > 100
        assert_walkers_agree(path, chunk_bytes=1500)


def test_clean_logs_never_need_the_compiled_walker(
    mav1_and_2: tuple[Path, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    """MAVLink 1 and 2, any chunking: the numpy walk keeps every entry of a clean log itself."""
    import parsers._mavlink_kernels as kernels

    def refuse(*args: object) -> None:
        raise AssertionError("the compiled walker was called on a clean log")

    monkeypatch.setattr(kernels, "walk", refuse)
    paths = [*mav1_and_2, *([SAMPLE_TLOG] if SAMPLE_TLOG.is_file() else [])]
    for path in paths:
        for chunk in (None, 1500, 65_536):
            kw = {} if chunk is None else {"chunk_bytes": chunk}
            scan = scan_fast(path, DEFAULT_MESSAGES, **kw)  # type: ignore[arg-type]
            assert scan.valid_frames > 100
            assert scan.skipped_bytes == 0


def test_a_large_file_is_walked_by_the_compiled_walker(
    mav1_and_2: tuple[Path, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    """From COMPILED_FROM_BYTES on, numba's one-off cost pays off: the compiled walker walks it all."""
    import parsers._mavlink_fast as fast
    import parsers._mavlink_kernels as kernels

    path = mav1_and_2[1]
    calls: list[int] = []
    real_walk = kernels.walk

    def spy(*args: object) -> object:
        calls.append(1)
        return real_walk(*args)

    monkeypatch.setattr(kernels, "walk", spy)
    before = scan_fast(path, DEFAULT_MESSAGES)
    assert not calls
    monkeypatch.setattr(fast, "COMPILED_FROM_BYTES", path.stat().st_size)
    assert_same_scan(scan_fast(path, DEFAULT_MESSAGES), before)
    assert calls


def test_known_damage_gives_the_recovery_counts_of_the_compiled_walker(
    mav1_and_2: tuple[Path, Path], tmp_path: Path
) -> None:
    """One mutant of each kind; the counts are those the compiled walker (and pymavlink) report."""
    _, v2 = mav1_and_2
    data = v2.read_bytes()
    offs = entry_offsets(data)
    mutants = {
        "cut": data[: offs[len(offs) // 2] + 11],
        "garbage": insert_bytes(data, offs[len(offs) // 3], bytes(range(256)) * 2),
        "flip": flip_bit(data, offs[len(offs) // 4] + 12, 3),
        "zeros": insert_bytes(data, offs[len(offs) // 5], b"\x00" * 700),
        "markers": insert_bytes(data, offs[len(offs) // 2], b"\xfe" * 50)[:-7],
    }
    for kind, blob in mutants.items():
        path = tmp_path / f"{kind}.tlog"
        path.write_bytes(blob)
        scan = assert_walkers_agree(path)
        assert_walkers_agree(path, chunk_bytes=2000)
        damaged = scan.bad_frames + scan.skipped_bytes + (scan.truncated_offset is not None)
        assert damaged > 0, kind


_SETTINGS = settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


@_SETTINGS
@given(cut=st.floats(0.0, 1.0), chunk=st.sampled_from([None, 1300, 7000]))
def test_any_truncation(
    mav1_and_2: tuple[Path, Path], tmp_path: Path, cut: float, chunk: int | None
) -> None:
    data = mav1_and_2[1].read_bytes()
    path = tmp_path / "cut.tlog"
    path.write_bytes(data[: int(cut * len(data))])
    assert_walkers_agree(path, chunk)


@_SETTINGS
@given(where=st.floats(0.0, 1.0), bit=st.integers(0, 7), v1=st.booleans())
def test_any_bit_flip(
    mav1_and_2: tuple[Path, Path], tmp_path: Path, where: float, bit: int, v1: bool
) -> None:
    data = mav1_and_2[0 if v1 else 1].read_bytes()
    path = tmp_path / "flip.tlog"
    path.write_bytes(flip_bit(data, min(int(where * len(data)), len(data) - 1), bit))
    assert_walkers_agree(path)


@_SETTINGS
@given(
    where=st.floats(0.0, 1.0),
    junk=st.binary(min_size=1, max_size=400),
    chunk=st.sampled_from([None, 1300]),
)
def test_any_garbage_run(
    mav1_and_2: tuple[Path, Path], tmp_path: Path, where: float, junk: bytes, chunk: int | None
) -> None:
    data = mav1_and_2[1].read_bytes()
    offs = entry_offsets(data)
    path = tmp_path / "junk.tlog"
    path.write_bytes(insert_bytes(data, offs[int(where * (len(offs) - 1))], junk))
    assert_walkers_agree(path, chunk)


def _numba_loaded_after_info(path: Path) -> bool:
    code = (
        "import contextlib, io, sys\nfrom pio_inspect.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        f"    main(['info', {str(path)!r}])\n"
        "import json\nprint(json.dumps('numba' in sys.modules))"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 0, r.stderr
    loaded: bool = json.loads(r.stdout.strip().splitlines()[-1])
    return loaded


def test_info_on_a_clean_tlog_does_not_import_numba(
    mav1_and_2: tuple[Path, Path], tmp_path: Path
) -> None:
    """numba loads only where damage needs the compiled walker."""
    clean = SAMPLE_TLOG if SAMPLE_TLOG.is_file() else mav1_and_2[1]
    assert not _numba_loaded_after_info(clean)
    data = mav1_and_2[1].read_bytes()
    damaged = tmp_path / "damaged.tlog"
    damaged.write_bytes(insert_bytes(data, len(data) // 2, b"\x00" * 300))
    assert _numba_loaded_after_info(damaged)
