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


#: Measures the live page after its own script ran: the episodes table's and the first zoom
#: button's horizontal extent against the page's (a heading spans the text column), then clicks
#: that button and reads the zoom line. Only in a copy of the page without its CSP.
_MEASURE = """<script>(function () {
  var box = function (el) { var r = el.getBoundingClientRect(); return [r.left, r.right]; };
  var btn = document.querySelector("button.zoom-ep");
  var out = { table: box(document.getElementById("episodes")), page: box(document.querySelector("h2")),
              button: box(btn) };
  btn.click();
  out.state = document.getElementById("zoom-state").textContent;
  document.documentElement.setAttribute("data-layout", JSON.stringify(out));
})();</script>"""


def _measured(page: Path, profile: Path, width: int) -> dict[str, object]:
    import html as html_lib
    import json

    text = re.sub(r'<meta http-equiv="Content-Security-Policy"[^>]*>', "", page.read_text("utf-8"))
    probe = page.with_name(f"probe-{width}.html")
    probe.write_text(text.replace("</body>", _MEASURE + "</body>"), encoding="utf-8")
    res = _run(probe, profile, "--hide-scrollbars", f"--window-size={width},1600", "--dump-dom")
    assert res.returncode == 0, res.stderr[-2000:]
    m = re.search(r'data-layout="([^"]*)"', res.stdout)
    assert m, "the probe did not run"
    out: dict[str, object] = json.loads(html_lib.unescape(m.group(1)))
    return out


@pytest.mark.parametrize("width", [1300, 900])
def test_the_episodes_table_fits_the_page_and_its_zoom_still_works(width: int, tmp_path: Path) -> None:
    record = record_from_history(pio_history(), file="sample_logs/pio_flight.csv")
    doc = analysis_doc(time_origin_s=1234.5, time_origin_clock="boot clock (TimeUS)")
    # the widest row the report writes: a long detectors list and a long mode (both capped)
    ep = dict(
        doc["episodes"][0],
        detectors=["rover", "scalogram", "hilbert_envelope", "phase_margin", "rate_limit"],
        mode="FLY_BY_WIRE_A_AUTOTUNE_X",
    )
    doc["episodes"] = [ep, dict(ep, start_s=ep["end_s"] + 5.0, end_s=ep["end_s"] + 12.0)]
    page = write_report(report_input_from_result(record, doc), tmp_path / "r.html")
    got = _measured(page, tmp_path / "profile", width)
    table, text, button = got["table"], got["page"], got["button"]
    assert isinstance(table, list)
    assert isinstance(text, list)
    assert isinstance(button, list)
    # within the margins of every other section (a pixel for rounding)
    assert table[0] >= text[0] - 1, (table, text)
    assert table[1] <= text[1] + 1, (table, text)
    assert button[1] > button[0], button  # shown: the page's script ran
    assert button[1] <= text[1] + 1, (button, text)
    # the zoom: the first episode with a quarter of its length either side (at least 2 s),
    # on t from the first sample with the log's clock beside it
    a, b = ep["start_s"], ep["end_s"]
    pad = max(0.25 * (b - a), 2.0)
    lo, hi = max(0.0, a - pad), min(record.duration_s, b + pad)
    o = 1234.5
    m = re.fullmatch(
        r"showing ([\d.]+) s to ([\d.]+) s \(log ([\d.]+) s to ([\d.]+) s\)", str(got["state"])
    )
    assert m, got["state"]
    shown = [float(v) for v in m.groups()]
    assert shown == pytest.approx([lo, hi, lo + o, hi + o], abs=0.051)
