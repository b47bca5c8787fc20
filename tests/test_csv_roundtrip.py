"""write_csv -> read_log gives the history back; damaged copies give a record or a LogError, nothing else."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from parsers import LogError, LogRecord, read_log
from parsers.writers import FlightHistory
from parsers.writers.csv import COLUMN_ORDER, column_name, write_csv


def _history(n: int = 200, dt: float = 0.02) -> FlightHistory:
    """A flight with analytic signals: a 0.5 Hz stick, the attitude and rate it would give."""
    t = np.arange(n) * dt
    w = 2 * math.pi * 0.5
    return FlightHistory(
        time_s=t,
        signals={
            "stick_pitch": 0.8 * np.sin(w * t),
            "pitch": 0.2 * np.sin(w * t - 0.5),
            "pitch_rate": 0.2 * w * np.cos(w * t - 0.5),
            "pitch_target": np.where(t > 1.0, math.radians(5.0), 0.0),
            "elevator_cmd": 0.5 * np.sin(w * t),
            "elevator": 0.5 * np.sin(w * t - 0.1),
            "roll": -0.1 * np.cos(w * t),
            "roll_rate": 0.1 * w * np.sin(w * t),
        },
    )


@pytest.mark.parametrize("degrees", [True, False])
def test_roundtrip(tmp_path: Path, degrees: bool) -> None:
    hist = _history()
    path = tmp_path / "flight.csv"
    write_csv(path, hist, degrees=degrees)
    header = path.read_text(encoding="utf-8").splitlines()[0].split(",")
    assert header[0] == "time_s"
    if degrees:
        assert header[1:7] == [
            "stick_pitch",
            "pitch_deg",
            "pitch_rate_deg_s",
            "pitch_target_deg",
            "elevator_cmd",
            "elevator",
        ]
    rec = read_log(path)
    assert rec.format == "csv"
    assert not rec.diagnostics
    assert set(rec.signals) == set(hist.signals)
    for name, expected in hist.signals.items():
        sig = rec.signals[name]
        np.testing.assert_allclose(sig.time_s, hist.time_s, rtol=0, atol=1e-9)
        np.testing.assert_allclose(sig.values, expected, rtol=1e-9, atol=1e-12)
        assert sig.source == column_name(name, degrees=degrees)
    assert rec.signals["pitch"].rate_hz == pytest.approx(50.0)
    assert rec.duration_s == pytest.approx(hist.time_s[-1])


def test_writer_columns_and_nan(tmp_path: Path) -> None:
    assert column_name("roll_rate", degrees=False) == "roll_rate_rad_s"
    assert column_name("aileron_cmd") == "aileron_cmd"
    assert len(set(COLUMN_ORDER)) == 13  # the twelve stick, attitude, rate, surface signals and airspeed
    assert column_name("airspeed") == "airspeed_m_s"
    t = np.arange(4) * 0.1
    hist = FlightHistory(t, {"pitch": np.array([0.0, np.nan, 0.2, 0.3])})
    path = tmp_path / "nan.csv"
    write_csv(path, hist)
    assert path.read_text(encoding="utf-8").splitlines()[2] == "0.1,"
    rec = read_log(path)
    np.testing.assert_allclose(rec.signals["pitch"].values, [0.0, 0.2, 0.3])
    with pytest.raises(ValueError, match="non-canonical"):
        write_csv(path, FlightHistory(t, {"rpm": t}))


def _small_csv() -> bytes:
    t = np.arange(12) * 0.05
    hist = FlightHistory(
        t, {"stick_pitch": 0.5 * np.sin(3 * t), "pitch": 0.1 * np.cos(3 * t), "pitch_rate": 0.3 * t}
    )
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "s.csv"
        write_csv(p, hist)
        return p.read_bytes()


SMALL = _small_csv()
_FUZZ = settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


def _check(path: Path, data: bytes) -> None:
    path.write_bytes(data)
    try:
        rec = read_log(path)
    except LogError as exc:
        message = str(exc)
    else:
        message = ""
    if message:
        assert message.startswith(str(path))
        return
    assert isinstance(rec, LogRecord)
    for sig in rec.signals.values():
        assert np.all(np.isfinite(sig.values))
        assert np.all(np.diff(sig.time_s) >= 0)


@_FUZZ
@given(cut=st.integers(min_value=0, max_value=len(SMALL)))
def test_any_truncation_gives_a_record_or_a_log_error(tmp_path: Path, cut: int) -> None:
    _check(tmp_path / "cut.csv", SMALL[:cut])


@_FUZZ
@given(pos=st.integers(min_value=0, max_value=len(SMALL) - 1), value=st.integers(0, 255))
def test_any_flipped_byte_gives_a_record_or_a_log_error(tmp_path: Path, pos: int, value: int) -> None:
    data = bytearray(SMALL)
    data[pos] = value
    _check(tmp_path / "flip.csv", bytes(data))


def test_truncation_inside_the_last_row_keeps_the_rows_before(tmp_path: Path) -> None:
    lines = SMALL.split(b"\n")
    cut = len(b"\n".join(lines[:8])) + 5  # five bytes into the ninth line (the 8th data row)
    path = tmp_path / "cut.csv"
    path.write_bytes(SMALL[:cut])
    rec = read_log(path)
    assert rec.signals["pitch"].samples == 7
    assert any(d.kind == "bad-frames" and d.line == 9 for d in rec.diagnostics)


_CELL = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-(10**20), 10**20).map(str),
    st.sampled_from(["", "nan", "NaN", "NA", "null", " 1.5 ", '"2"', "1e400", "x", "1.2.3", "0x10"]),
    st.text(alphabet="0123456789.eE+- x", max_size=6),
)


@settings(max_examples=60, deadline=None)
@given(cells=st.lists(st.tuples(_CELL, _CELL), min_size=1, max_size=8))
def test_fast_path_matches_the_careful_path(cells: list[tuple[str, str]]) -> None:
    """Where pandas' float64 schema reads a file, it gives what the string-and-coerce path gives."""
    from parsers.csv_log import parse_columns

    text = "".join(f"{a},{b}\n" for a, b in cells)
    lines = np.arange(2, len(cells) + 2)
    args = (Path("x.csv"), text, lines, ["time_s", "pitch_deg"], [0, 1], 0)
    fast, _ = parse_columns(*args, [], fast=True)
    careful, _ = parse_columns(*args, [], fast=False)
    for i in (0, 1):
        np.testing.assert_array_equal(fast[i].values, careful[i].values)
        np.testing.assert_array_equal(fast[i].bad, careful[i].bad)
        np.testing.assert_array_equal(fast[i].missing, careful[i].missing)
