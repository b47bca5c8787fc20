"""Every time the report prints is on one clock: t from the first sample, the log's clock beside it.

The convention is the one of the text output and the episodes table: ``49.2-77.8 s (log
59.2-87.8 s)``, or the log's clock alone with ``--clock log``. The expected strings are computed
here from the JSON document of the same run (its times are from t = 0, its ``time_origin_s`` the
log's clock at t = 0), not from the report's code.
"""

from __future__ import annotations

import html as html_lib
import json
import re
from pathlib import Path
from typing import Any

import pytest

from pio_inspect.report import render_report, report_input_from_result
from tests.report_corpus import analysis_doc, pio_history, record_from_history

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_logs" / "pio_flight.tlog"

#: "49.2 s (log 59.2 s)" or "49.2-77.8 s (log 59.2-87.8 s)"
_WITH_LOG = re.compile(r"([\d.]+)(?:-([\d.]+))? s \(log ([\d.]+)(?:-([\d.]+))? s\)")


def _run(tmp_path: Path, *extra: str) -> tuple[str, dict[str, Any]]:
    from pio_inspect.cli import main

    out, js = tmp_path / "r.html", tmp_path / "r.json"
    assert main(["analyse", str(SAMPLE), "--report", str(out), "--json", str(js), *extra]) in (0, 3)
    return out.read_text(encoding="utf-8"), json.loads(js.read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def record_clock(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, dict[str, Any]]:
    return _run(tmp_path_factory.mktemp("record"))


@pytest.fixture(scope="module")
def log_clock(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, dict[str, Any]]:
    return _run(tmp_path_factory.mktemp("log"), "--clock", "log")


def _text(page: str) -> str:
    """The page's text as a reader sees it (tags, scripts and the stylesheet left out)."""
    page = re.sub(r"<(script|style)[^>]*>.*?</\1>", " ", page, flags=re.S)
    # a cell, a line or a chart's text ends a word; inline markup (a span) does not
    page = re.sub(r"</?(td|th|tr|li|p|div|h\d|table|ul|text|title|summary)\b[^>]*>", " ", page)
    return html_lib.unescape(re.sub(r"<[^>]+>", "", page))


def _element(page: str, pattern: str) -> str:
    m = re.search(pattern, page, re.S)
    assert m, pattern
    return m.group(0)


def _svg(page: str, chart_id: str) -> str:
    return _element(page, rf'<svg[^>]*id="{chart_id}".*?</svg>')


def _x_label(svg: str) -> str:
    labels = re.findall(r'<text class="alabel"[^>]*text-anchor="end">([^<]*)</text>', svg)
    assert len(labels) == 1, labels
    return html_lib.unescape(labels[0])


def _ticks(svg: str) -> list[float]:
    return [
        float(t)
        for t in re.findall(
            r'<text class="tick" x="[^"]+" y="[^"]+" text-anchor="middle">([-\d.]+)<', svg
        )
    ]


def _task_parts(task: str) -> tuple[str, float, float, str]:
    m = re.search(r"(\d+)-(\d+) s", task)
    assert m, task
    return task[: m.start()], float(m.group(1)), float(m.group(2)), task[m.end() :]


def _every_log_time_is_t_plus_origin(text: str, origin_s: float) -> int:
    """Check every "t s (log T s)" of the text: T = t + origin to the printed digits; the count."""
    found = 0
    for m in _WITH_LOG.finditer(text):
        a, b, la, lb = m.groups()
        pairs = [(a, la)] + ([(b, lb)] if b is not None else [])
        assert (b is None) == (lb is None), m.group(0)
        for t, log in pairs:
            digits = len(t.split(".")[1]) if "." in t else 0
            assert float(log) == pytest.approx(float(t) + origin_s, abs=1.01 * 10.0**-digits), m.group(0)
        found += 1
    return found


def test_every_time_in_the_report_carries_the_log_clock_as_the_episodes_do(
    record_clock: tuple[str, dict[str, Any]],
) -> None:
    page, doc = record_clock
    o = doc["time_origin_s"]
    assert o == pytest.approx(10.0)  # the sample's boot clock starts 10 s before its first sample
    text = _text(page)
    # the episodes: t from 0, the log's clock beside it
    table = _text(_element(page, r'<table id="episodes">.*?</table>'))
    for e in doc["episodes"]:
        a, b = e["start_s"], e["end_s"]
        assert f"{a:.1f}-{b:.1f} s (log {a + o:.1f}-{b + o:.1f} s)" in table
    # the what-if card's task names its stretch the same way (to the second, as the task does)
    head, a, b, tail = _task_parts(doc["whatif"]["task"])
    card = _text(_element(page, r'<div class="card[^"]*" id="finding-whatif">.*?</p>'))
    assert f"(task: {head}{a:.0f}-{b:.0f} s (log {a + o:.0f}-{b + o:.0f} s){tail})" in card
    # the replay chart's caption: from the replay's start (the JSON's log_start_s, from t = 0)
    caption = _text(_element(page, r'<svg[^>]*id="whatif".*?</svg><p class="hint">.*?</p>'))
    m = re.search(
        r"the replay covers ([\d.]+)-([\d.]+) s \(log ([\d.]+)-([\d.]+) s\) of the log", caption
    )
    assert m, caption
    assert float(m.group(1)) == pytest.approx(doc["whatif"]["log_start_s"], abs=0.051)
    # the pilot model's fit window
    w = doc["pilot_model"]["window_s"]
    assert f"{w[0]:.1f}-{w[1]:.1f} s (log {w[0] + o:.1f}-{w[1] + o:.1f} s)" in text
    # every "(log ...)" in the page is t + the origin; there are at least the episodes, the task,
    # the caption, the fit window, the flight events and the log's events
    counted = _every_log_time_is_t_plus_origin(text, o)
    assert counted >= len(doc["episodes"]) + 3 + len(doc["flight_events"])
    # no time elsewhere called the log's without being on the log's clock
    assert "log time" not in text


def test_every_chart_against_time_says_which_clock_its_axis_is_on(
    record_clock: tuple[str, dict[str, Any]],
) -> None:
    page, doc = record_clock
    label = "time from t = 0 [s] (log clock = t + 10.000 s)"
    for chart in ("th-stick", "th-att", "th-rate", "th-surf", "pilot-fit", "whatif"):
        assert _x_label(_svg(page, chart)) == label, chart
    assert _x_label(_svg(page, "pilot-windows")) == (
        "time from t = 0 [s], window centres (log clock = t + 10.000 s)"
    )
    # the what-if chart is on the time histories' axis: t from 0 over the replayed stretch
    _, a, b, _ = _task_parts(doc["whatif"]["task"])
    ticks = _ticks(_svg(page, "whatif"))
    assert ticks
    assert min(ticks) >= a - 5.0
    assert max(ticks) <= b + 5.0


def test_on_the_log_clock_every_time_and_axis_is_the_log_clock(
    log_clock: tuple[str, dict[str, Any]], record_clock: tuple[str, dict[str, Any]]
) -> None:
    page, doc = log_clock
    o = doc["time_origin_s"]
    text = _text(page)
    assert "(log " not in text
    table = _text(_element(page, r'<table id="episodes">.*?</table>'))
    for e in doc["episodes"]:
        assert f"{e['start_s'] + o:.1f}-{e['end_s'] + o:.1f} s" in table
    head, a, b, tail = _task_parts(doc["whatif"]["task"])
    card = _text(_element(page, r'<div class="card[^"]*" id="finding-whatif">.*?</p>'))
    assert f"(task: {head}{a + o:.0f}-{b + o:.0f} s{tail})" in card
    for chart in ("th-stick", "pilot-fit", "whatif"):
        assert _x_label(_svg(page, chart)) == "time on the log's clock [s]", chart
    ticks = _ticks(_svg(page, "whatif"))
    assert ticks
    assert min(ticks) >= a + o - 5.0
    assert max(ticks) <= b + o + 5.0
    window_ticks = _ticks(_svg(page, "pilot-windows"))
    assert min(window_ticks) >= o
    # the zoom buttons' episodes are on the charts' (shifted) axis
    data = json.loads(_element(page, r'(?<=id="pio-report-data">).*?(?=</script>)'))
    assert data["episodes"] == [
        pytest.approx([e["start_s"] + o, e["end_s"] + o], abs=0.01) for e in doc["episodes"]
    ]
    assert data["log_offset_s"] is None
    # the same analysis: the document does not depend on how the report shows times
    assert doc == record_clock[1]


def test_a_fractional_log_clock_without_the_replay_runs_still_follows_the_convention() -> None:
    rec = record_from_history(pio_history(rate_hz=20.0))
    doc = analysis_doc(time_origin_s=1234.56, time_origin_clock="boot clock (TimeUS)")
    doc["whatif"] = dict(doc["whatif"], task="log target 50-86 s with the log's remnant")
    page = render_report(report_input_from_result(rec, doc))
    text = _text(page)
    assert "(task: log target 50-86 s (log 1285-1321 s) with the log's remnant)" in text
    assert "55.0-86.0 s (log 1289.6-1320.6 s)" in text  # the episode
    assert _every_log_time_is_t_plus_origin(text, 1234.56) >= 3
    data = json.loads(_element(page, r'(?<=id="pio-report-data">).*?(?=</script>)'))
    assert data["log_offset_s"] == pytest.approx(1234.56)
