"""``pio-inspect analyse LOG --report PATH.html`` end to end, in-process through ``main``."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from parsers.writers.csv import write_csv
from pio_inspect.cli import main
from tests.report_corpus import PAYLOADS, RAW_FORBIDDEN, pio_history

SAMPLES = Path(__file__).resolve().parents[1] / "sample_logs"


def test_analyse_writes_a_report_for_the_sample_log(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = SAMPLES / "pio_flight.csv"
    if not log.exists():
        pytest.skip("sample_logs/pio_flight.csv is not there yet")
    out = tmp_path / "report.html"
    status = main(["analyse", str(log), "--report", str(out), "--json", str(tmp_path / "a.json")])
    assert status in (0, 3)
    html = out.read_text(encoding="utf-8")
    assert html.startswith("<!DOCTYPE html>")
    assert re.search(r'<p class="verdict [a-z]+" id="verdict">', html)
    assert "pio_flight.csv" in html
    # the pilot model of the JSON document is the one in the report
    doc = json.loads((tmp_path / "a.json").read_text(encoding="utf-8"))
    assert doc["pilot_model"] is not None
    pm = doc["pilot_model"]
    # with its one-sigma and its unit, as the text gives it
    assert f'<td class="n">{pm["kp"]:.3g} ± {pm["std"]["kp"]:.2g} /rad</td>' in html
    # the what-if card: a table of the correctors (from the typed result), the recommendation
    table = html.split('id="whatif-table"', 1)[1].split("</table>", 1)[0]
    for c in doc["whatif"]["compensators"]:
        assert f"{c['name']}: " in table
    assert f"Recommended: {doc['whatif']['best'] or 'none'}." in html
    captured = capsys.readouterr()
    assert "Kp" in captured.out
    assert f"pio-inspect: report written to {out}" in captured.err


def test_hostile_file_name_and_header_through_the_cli(tmp_path: Path) -> None:
    folder = tmp_path / PAYLOADS["comment"]
    folder.mkdir()
    log = folder / (PAYLOADS["attr-break-img"] + ".csv")
    write_csv(log, pio_history(duration_s=20.0, rate_hz=20.0))
    lines = log.read_text(encoding="utf-8").splitlines()
    lines[0] += "," + PAYLOADS["svg-onload"]
    log.write_text("\n".join([lines[0], *[ln + ",0" for ln in lines[1:]]]) + "\n", encoding="utf-8")
    out = tmp_path / "r.html"
    assert main(["analyse", str(log), "--report", str(out)]) in (0, 3)
    html = out.read_text(encoding="utf-8")
    for bad in RAW_FORBIDDEN:
        assert bad not in html


def test_unwritable_report_path_is_one_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / "f.csv"
    write_csv(log, pio_history(duration_s=20.0, rate_hz=20.0))
    target = tmp_path / "no-such-dir" / "r.html"
    assert main(["analyse", str(log), "--report", str(target)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert err[0].startswith("pio-inspect: error: ")
    assert "cannot write the report" in err[0]
    assert str(target) in err[0]


def test_damaged_log_gets_the_data_quality_banner(tmp_path: Path) -> None:
    log = SAMPLES / "pio_flight.tlog"
    if not log.exists():
        pytest.skip("sample_logs/pio_flight.tlog is not there yet")
    data = bytearray(log.read_bytes())
    cut = len(data) * 2 // 3
    data[cut // 2 : cut // 2 + 400] = bytes(range(256)) + bytes(144)  # a garbage run
    damaged = tmp_path / "damaged.tlog"
    damaged.write_bytes(bytes(data[: cut + 7]))  # and a cut inside a frame
    out = tmp_path / "r.html"
    assert main(["analyse", str(damaged), "--report", str(out)]) == 3
    page = out.read_text(encoding="utf-8")
    assert 'id="data-quality"' in page
    banner = page[
        page.index('id="data-quality"') : page.index("</div>", page.index('id="data-quality"'))
    ]
    assert "first at byte" in banner


def test_a_skipped_what_if_says_it_was_skipped(tmp_path: Path) -> None:
    out = tmp_path / "r.html"
    sample = SAMPLES / "calm_flight.csv"
    assert main(["analyse", str(sample), "--no-whatif", "--report", str(out)]) == 0
    html = out.read_text(encoding="utf-8")
    assert "what-if: not run (not requested" in html
    assert "could not produce the what-if" not in html
