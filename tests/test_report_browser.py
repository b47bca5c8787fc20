"""The report in a real browser: headless Chromium opens the file from disk.

Checks: the page's own script ran (it sets ``data-report-script="ran"`` on <html> as its last act),
no injected payload ran (each would set ``data-pwned``), and the page logged nothing to the console
(a CSP violation, a script error or a blocked load would). A screenshot of the PIO report is kept
under ``tests/artefacts/`` (git-ignored). ``scripts/install_chromium.sh`` installs Chromium.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from pio_inspect.report import report_input_from_result, write_report
from tests.report_corpus import (
    analysis_doc,
    hostile_doc,
    hostile_record,
    pio_history,
    record_from_history,
)

ARTEFACTS = Path(__file__).resolve().parent / "artefacts"
FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--enable-logging=stderr",
    "--v=0",
)


def _chromium() -> str:
    if os.environ.get("PIO_INSPECT_NO_BROWSER") == "1":
        pytest.skip("PIO_INSPECT_NO_BROWSER=1: the browser test is skipped")
    for name in ("chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    pytest.skip("chromium is not installed (scripts/install_chromium.sh installs it)")


def _run(page: Path, profile: Path, *extra: str, fragment: str = "") -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [_chromium(), *FLAGS, f"--user-data-dir={profile}", *extra, page.resolve().as_uri() + fragment],
        capture_output=True,
        text=True,
        timeout=90,
        check=False,
    )


def _console(stderr: str) -> list[str]:
    return [ln for ln in stderr.splitlines() if ":CONSOLE" in ln]


@pytest.mark.parametrize("case", ["pio", "hostile"])
def test_report_runs_its_script_and_nothing_else(case: str, tmp_path: Path) -> None:
    if case == "pio":
        record = record_from_history(pio_history(), file="sample_logs/pio_flight.csv")
        doc = analysis_doc()
    else:
        record, doc = hostile_record(), hostile_doc()
    page = write_report(report_input_from_result(record, doc, tool_version="test"), tmp_path / "r.html")
    res = _run(page, tmp_path / "profile", "--dump-dom")
    assert res.returncode == 0, res.stderr[-2000:]
    dom = res.stdout
    assert re.search(r'<html[^>]*data-report-script="ran"', dom), "the report's own script did not run"
    assert "data-pwned" not in dom, "an injected payload ran"
    assert _console(res.stderr) == []
    # the zoom controls the script reveals exist in the live page
    assert 'id="zoom-reset"' in dom


def test_screenshot_of_the_pio_report(tmp_path: Path) -> None:
    record = record_from_history(pio_history(), file="sample_logs/pio_flight.csv")
    page = write_report(report_input_from_result(record, analysis_doc()), tmp_path / "report.html")
    ARTEFACTS.mkdir(exist_ok=True)
    shot = ARTEFACTS / "report_pio.png"
    shot.unlink(missing_ok=True)
    res = _run(
        page,
        tmp_path / "profile",
        "--hide-scrollbars",
        "--window-size=1100,3400",
        f"--screenshot={shot}",
    )
    assert res.returncode == 0, res.stderr[-2000:]
    assert _console(res.stderr) == []
    data = shot.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(data) > 50_000  # a blank page compresses to a few KB


def test_the_zoom_script_zooms_every_time_history(tmp_path: Path) -> None:
    record = record_from_history(pio_history(), file="sample_logs/pio_flight.csv")
    page = write_report(report_input_from_result(record, analysis_doc()), tmp_path / "r.html")
    res = _run(page, tmp_path / "profile", "--dump-dom", fragment="#t=50-90")
    assert res.returncode == 0, res.stderr[-2000:]
    dom = res.stdout
    assert "showing 50.0 s to 90.0 s" in dom
    # each of the four panels' plot group got the same x scale: (duration - 0) / (90 - 50)
    scales = re.findall(
        r'<g class="zoomable" transform="translate\(([-0-9.e]+) 0\) scale\(([0-9.e]+) 1\)"', dom
    )
    assert len(scales) == 4
    assert all(float(s) == pytest.approx(record.duration_s / 40.0) for _, s in scales)
    # new x ticks cover the window only
    ticks = re.findall(
        r'<text class="tick" x="[0-9.]+" y="[0-9.]+" text-anchor="middle">([0-9.]+)</text>', dom
    )
    assert "50" in ticks
    assert "90" in ticks
    assert "120" not in ticks
