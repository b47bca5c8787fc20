"""`info` on the real .bin logs reports what ../shared/real_logs/SOURCES.md lists."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from parsers import read_log
from parsers._dataflash_fast import decode_fast
from pio_inspect.cli import main
from tests.dataflash_helpers import REAL_BIN

pytestmark = pytest.mark.real_logs

LOG171 = REAL_BIN / "log171.bin"
TEST_BIN = REAL_BIN / "test.BIN"


def _need(path: Path) -> Path:
    if not path.is_file():
        pytest.skip(f"{path} is absent (../shared/real_logs is not beside the checkout)")
    return path


def _info_json(path: Path, tmp_path: Path) -> dict[str, object]:
    out = tmp_path / "info.json"
    status = main(["info", str(path), "--json", str(out)])
    doc = json.loads(out.read_text(encoding="utf-8"))
    doc["_status"] = status
    return doc


def test_log171_counts_and_span(tmp_path: Path) -> None:
    doc = _info_json(_need(LOG171), tmp_path)
    counts = doc["message_counts"]
    assert isinstance(counts, dict)
    # SOURCES.md: RCOU 11,916, IMU/IMU2/IMU3 11,916 each; ATT, RATE, RCIN 2,383; PARM 491; MODE 3; MSG 4.
    for name, n in {"RCOU": 11916, "IMU": 11916, "IMU2": 11916, "IMU3": 11916, "ATT": 2383,
                    "RATE": 2383, "RCIN": 2383, "CTUN": 2383, "GPS": 1199, "PARM": 491,
                    "MODE": 3, "ERR": 2, "EV": 5, "MSG": 4}.items():  # fmt: skip
        assert counts[name] == n, name
    assert doc["parameters"] == 491
    assert doc["format"] == "ardupilot-bin"
    signals = doc["signals"]
    assert isinstance(signals, dict)
    assert signals["pitch"]["samples"] == 2383
    assert signals["pitch"]["source"] == "ATT.Pitch"
    assert signals["stick_pitch"]["samples"] == 2383
    assert signals["pitch_rate"]["source"] == "RATE.P"
    # ATT runs from 11.5 s to 254.0 s on the TimeMS clock, RCOU (the motors) to 254.061 s: the
    # record spans 242.6 s from the first ATT/RATE/RCIN/RCOU record at 11.459 s.
    assert doc["duration_s"] == pytest.approx(254.061 - 11.459, abs=1e-6)
    assert doc["time_origin_s"] == pytest.approx(11.459, abs=1e-9)
    assert doc["time_origin_clock"] == "boot clock (TimeMS)"
    att = decode_fast(LOG171, ["ATT"]).messages["ATT"].time_raw()
    assert att is not None
    assert (round(att[0] / 1000, 1), round(att[-1] / 1000, 1)) == (11.5, 254.0)
    assert doc["vehicle"] == "APM:Copter V3.3-dev (ae3192b8)"


def test_log171_modes_and_manual_input() -> None:
    rec = read_log(_need(LOG171))
    modes = [(e.time_s, e.text) for e in rec.events if e.kind == "mode"]
    # SOURCES.md: LOITER (5) at 11.5 s and 74.6 s, then ACRO (1) at 217.2 s.
    assert [m[1] for m in modes] == ["LOITER (5)", "LOITER (5)", "ACRO (1)"]
    t0 = modes[0][0] - 11.5
    assert [m[0] - t0 for m in modes] == pytest.approx([11.5, 74.6, 217.2], abs=0.06)
    # RCIN C2 (pitch) reaches 1995 us, above the default trim-to-max of RC2.
    rcin = decode_fast(LOG171, ["RCIN"]).messages["RCIN"]
    assert rcin.column("C2").max() == 1995
    c2 = rcin.column("C2")
    assert np.nanstd(c2[c2 > 0]) == pytest.approx(157, abs=1.0)
    assert np.nanmax(rec.signals["stick_pitch"].values) > 0.9
    # RC loss: RCIN falls to 0, which becomes NaN ("no signal").
    assert np.isnan(rec.signals["stick_pitch"].values).any()
    # ATT Roll spans -181 deg to +179 deg while the vehicle tumbles: kept, not flagged.
    roll = rec.signals["roll"].values
    assert math.degrees(roll.min()) == pytest.approx(-181, abs=0.6)
    assert math.degrees(roll.max()) == pytest.approx(179, abs=0.6)
    assert not rec.damaged


def test_test_bin_truncated_plane(tmp_path: Path) -> None:
    doc = _info_json(_need(TEST_BIN), tmp_path)
    counts = doc["message_counts"]
    assert isinstance(counts, dict)
    # SOURCES.md: PARM 809, FMT 132, IMU/IMU2 45, ATT 24, PIDR/PIDP/PIDY/PIDS 24, RCIN 23, RCOU 23, AETR 23.
    for name, n in {"PARM": 809, "FMT": 132, "IMU": 45, "IMU2": 45, "ATT": 24, "PIDR": 24,
                    "PIDP": 24, "PIDY": 24, "PIDS": 24, "RCIN": 23, "RCOU": 23, "AETR": 23,
                    "CTUN": 23, "NKF1": 24}.items():  # fmt: skip
        assert counts[name] == n, name
    assert doc["vehicle"] == "ArduPlane V3.8.2-dev (8178ab40)"
    kinds = {d["kind"] for d in doc["diagnostics"]}  # type: ignore[union-attr, index]
    assert "truncated" in kinds
    assert doc["_status"] == 3  # damaged (cut at 64 KiB) but usable
    signals = doc["signals"]
    assert isinstance(signals, dict)
    # about 1.1 s of data; the old PID layout's fields are raw streams
    assert doc["duration_s"] == pytest.approx(1.0, abs=0.15)
    assert "raw:PIDP.Des" in signals
    assert "raw:PIDP.AFF" in signals
    # RC is essentially constant (C1 1514-1515)
    rcin = decode_fast(TEST_BIN, ["RCIN"]).messages["RCIN"].column("C1")
    assert (rcin.min(), rcin.max()) == (1514, 1515)
