"""The CLI boundary and the shared record behave as documented."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from parsers import EmptyLogError, LogNotFoundError, Signal, UnsupportedFormatError, detect_format
from pio_inspect.cli import main


def test_missing_file_is_one_line_exit_1(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", "/no/such/file.tlog"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith("pio-inspect: error: /no/such/file.tlog: no such file")


def test_directory_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", str(tmp_path)]) == 1
    assert "is a directory" in capsys.readouterr().err


def test_usage_error_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info"]) == 2
    assert main(["no-such-command"]) == 2


def test_empty_and_noise_files(tmp_path: Path) -> None:
    empty = tmp_path / "empty.tlog"
    empty.write_bytes(b"")
    with pytest.raises(EmptyLogError):
        detect_format(empty)
    noise = tmp_path / "noise.bin"
    noise.write_bytes(np.random.default_rng(1).integers(0, 256, 5000, dtype=np.uint8).tobytes())
    with pytest.raises(UnsupportedFormatError, match="matches no supported format"):
        detect_format(noise)
    with pytest.raises(LogNotFoundError):
        detect_format(tmp_path / "absent.bin")


def test_signal_rate_and_shape_check() -> None:
    t = np.arange(0, 10, 0.02)
    s = Signal("pitch", t, np.zeros_like(t), "rad", "ATTITUDE.pitch")
    assert s.rate_hz == pytest.approx(50.0)
    with pytest.raises(ValueError, match="one length"):
        Signal("pitch", t, np.zeros(3), "rad", "x")


def test_csv_recognised_after_blank_lines_and_with_tabs(tmp_path: Path) -> None:
    p = tmp_path / "flight.dat"
    p.write_text("\n\n time_s,\tpitch_deg\n0,1\n0.02,1.1\n", encoding="utf-8")
    assert detect_format(p) == "csv"


def test_unwritable_json_is_one_line_naming_the_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = Path(__file__).resolve().parents[1] / "sample_logs" / "calm_flight.csv"
    dest = tmp_path / "no" / "such" / "dir" / "out.json"
    assert main(["info", str(log), "--json", str(dest)]) == 1
    err = capsys.readouterr().err
    # checked before the work (pio_inspect/commands/_output.py): one line naming the file and the folder
    assert err == (
        f"pio-inspect: error: {dest}: cannot write the JSON (--json): the folder {dest.parent} "
        "does not exist; create it or choose another path.\n"
    )
