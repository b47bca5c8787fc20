"""A clock that jumps and stays, or timestamps at random: memory bounded by the samples (issue 17).

The fuzz campaign's reproducers are rebuilt here from ``sample_logs/``: every sample after the
middle of ``pio_flight.csv`` or ``pio_flight.bin`` shifted by +1e6 s, and every timestamp drawn at
random. ``analyse`` runs in a child process whose address space is capped at 1.5 GB: before the fix
the jumped CSV asked for a 50 M-point grid (5 GB resident before it was killed) and the random
timestamps for 138 TiB. The cap cannot pass by luck: the unjumped log runs in it, the old code fails
in it, and the numbers checked afterwards come from the unjumped log's own analysis.
"""

from __future__ import annotations

import json
import os
import random
import resource
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from parsers import LogRecord, Signal
from pio_inspect.analysis import AnalyseOptions, analyse_record
from pio_inspect.continuity import CLOCK_STEP_S, GRID_POINTS_PER_SAMPLE
from pio_inspect.errors import AnalysisError

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "sample_logs"
JUMP_S = 1e6
LIMIT_BYTES = 1536 * 2**20


def _cap_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (LIMIT_BYTES, LIMIT_BYTES))


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, "-m", "pio_inspect.cli", *args],
        capture_output=True,
        text=True,
        env=env,
        preexec_fn=_cap_memory,
        timeout=600,
        check=False,
    )


def _clean_stderr(stderr: str) -> None:
    for bad in ("Traceback", "internal error", "Warning:", "MemoryError"):
        assert bad not in stderr, stderr


def _jumped_csv(path: Path) -> int:
    rows = pd.read_csv(SAMPLES / "pio_flight.csv")
    half = len(rows) // 2
    rows.loc[half:, "time_s"] += JUMP_S
    rows.to_csv(path, index=False)
    return half


def _random_csv(path: Path) -> None:
    rows = pd.read_csv(SAMPLES / "pio_flight.csv")
    rows["time_s"] = np.random.default_rng(1).uniform(0.0, 1e9, len(rows))
    rows.to_csv(path, index=False)


def _bin_records(data: bytes) -> list[tuple[int, str]]:
    """(offset, columns) of every record of a DataFlash log, by a plain walk over its FMT table."""
    lengths = {0x80: (89, "Type,Length,Name,Format,Columns")}
    i = data.find(b"\xa3\x95\x80")
    while i >= 0:
        lengths[data[i + 3]] = (data[i + 4], data[i + 25 : i + 89].rstrip(b"\0").decode())
        i = data.find(b"\xa3\x95\x80", i + 1)
    out, pos = [], 0
    while pos + 3 <= len(data):
        assert data[pos : pos + 2] == b"\xa3\x95", pos
        length, cols = lengths[data[pos + 2]]
        out.append((pos, cols))
        pos += length
    return out


def _mutated_bin(path: Path, stamp: object) -> None:
    """``pio_flight.bin`` with each TimeUS (a uint64 after the 3-byte header) replaced by ``stamp``."""
    data = bytearray((SAMPLES / "pio_flight.bin").read_bytes())
    half = len(data) // 2
    for pos, cols in _bin_records(bytes(data)):
        if cols.startswith("TimeUS"):
            (us,) = struct.unpack_from("<Q", data, pos + 3)
            new = stamp(pos, us, half)  # type: ignore[operator]
            struct.pack_into("<Q", data, pos + 3, new)
    path.write_bytes(bytes(data))


def _episodes(doc: dict[str, object]) -> list[dict[str, float]]:
    return doc["episodes"]  # type: ignore[return-value]


@pytest.fixture(scope="module")
def reference() -> dict[str, object]:
    """The unjumped log's second half, analysed in the same capped process (the control case)."""
    p = _run("analyse", str(SAMPLES / "pio_flight.csv"), "--start", "60", "--json", "-")
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)  # type: ignore[no-any-return]


@pytest.mark.slow
def test_csv_clock_jump_is_split_not_resampled(tmp_path: Path, reference: dict[str, object]) -> None:
    log = tmp_path / "jump.csv"
    half = _jumped_csv(log)
    report = tmp_path / "jump.html"
    p = _run("analyse", str(log), "--json", "-", "--report", str(report))
    _clean_stderr(p.stderr)
    assert p.returncode == 0, p.stderr
    assert report.stat().st_size < 5 * 2**20  # the report's charts too are bounded by the samples
    doc = json.loads(p.stdout)
    # the later stretch is the longer one (3001 samples against 3000) and is the one analysed
    assert doc["window_s"][0] == pytest.approx(half * 0.02 + JUMP_S)
    notes = [d["message"] for d in doc["diagnostics"]]
    assert any("jumps by 1e+06 s at 60.0 s" in n for n in notes), notes
    # the same flight as the unjumped log from 60 s: the same episodes, shifted by the jump
    got, want = _episodes(doc), _episodes(reference)
    assert len(got) == len(want) >= 1
    for g, w in zip(got, want, strict=True):
        assert g["start_s"] - JUMP_S == pytest.approx(w["start_s"], abs=0.05)
        assert g["frequency_rad_s"] == pytest.approx(w["frequency_rad_s"], rel=1e-3)


@pytest.mark.slow
def test_bin_clock_jump_is_split_and_quiet(tmp_path: Path) -> None:
    log = tmp_path / "jump.bin"
    _mutated_bin(log, lambda pos, us, half: us + int(JUMP_S * 1e6) if pos > half else us)
    p = _run("analyse", str(log))
    _clean_stderr(p.stderr)
    assert p.returncode in (0, 3), p.stderr
    assert "jumps by 1e+06 s" in p.stdout
    assert "PIO       2 episode(s)" in p.stdout  # the sample's two episodes lie in its second half


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_random_timestamps_end_in_one_line(tmp_path: Path, seed: int) -> None:
    log = tmp_path / f"random{seed}.bin"
    rng = random.Random(seed)
    _mutated_bin(log, lambda pos, us, half: rng.getrandbits(64))
    p = _run("analyse", str(log))
    _clean_stderr(p.stderr)  # also: no RuntimeWarning (overflow) from the reader
    assert p.returncode in (1, 2, 3), p.stderr
    if p.returncode in (1, 2):
        assert p.stderr.count("pio-inspect: error:") == 1


@pytest.mark.slow
def test_random_csv_timestamps(tmp_path: Path) -> None:
    log = tmp_path / "random.csv"
    _random_csv(log)
    p = _run("analyse", str(log))
    _clean_stderr(p.stderr)
    assert p.returncode == 3, p.stderr
    assert "no stretch is continuous, so nothing is analysed" in p.stdout


def _burst_record(bursts: int, gap_s: float) -> LogRecord:
    """Pairs of samples 0.02 s apart, every ``gap_s``: no step over the clock-step limit."""
    t = (np.arange(bursts)[:, None] * gap_s + np.array([0.0, 0.02])[None, :]).ravel()
    stick = Signal("stick_pitch", t, np.sin(t), "1", "test")
    pitch = Signal("pitch", t, 0.01 * np.cos(t), "rad", "test")
    return LogRecord(
        "bursts.csv", "csv", {"stick_pitch": stick, "pitch": pitch}, duration_s=float(t[-1])
    )


def test_span_no_grid_can_hold_is_refused() -> None:
    # 40,000 samples over 1.2e6 s: a 50 Hz grid needs 59 M points, ~1,500 per sample
    gap = CLOCK_STEP_S - 1.0
    rec = _burst_record(20_000, gap)
    assert 50.0 * rec.duration_s / 40_000 > GRID_POINTS_PER_SAMPLE
    with pytest.raises(
        AnalysisError, match=r"bursts.csv: 40000 samples spread over .* clock looks damaged"
    ):
        analyse_record(rec, AnalyseOptions(whatif=False))


def test_sparse_but_honest_log_is_not_refused() -> None:
    # the same bursts 2 s apart: a slow log (100 points per sample), analysed, not refused
    rec = _burst_record(200, 2.0)
    result = analyse_record(rec, AnalyseOptions(whatif=False))
    assert result.window_s == (0.0, rec.duration_s)


def test_stretch_intersection_matches_the_brute_force() -> None:
    """The linear sweep (random timestamps give thousands of stretches per stream) against every
    pair compared."""
    from pio_inspect.identify.grid import _intersect

    rng = np.random.default_rng(0)

    def pieces() -> list[tuple[float, float]]:
        x = np.sort(rng.uniform(0.0, 100.0, 2 * int(rng.integers(1, 15))))
        return [(float(x[i]), float(x[i + 1])) for i in range(0, x.size, 2)]

    for _ in range(2000):
        a, b = pieces(), pieces()
        brute = [(max(s0, s1), min(e0, e1)) for s0, e0 in a for s1, e1 in b if min(e0, e1) > max(s0, s1)]
        assert _intersect(a, b) == brute
