"""The notes' times follow ``--clock`` like every other time of the text and the report.

A note that names a time (the clock-jump note, a grid's longest stretch, a clipped flight event,
the events' window note, the what-if's pilot window and task) keeps the time as data
(:class:`parsers.TimedText`); the text output and the report show it through :class:`Clock`, and
the JSON keeps its text on t = 0 whatever the clock.

The expected numbers are the logs' own: a CSV whose time column starts at 500 s (so the log's
clock is the column, t = 0 its first row) and jumps by 1e6 s at its middle row; the sample tlog,
whose boot clock is 10 s at its first ATTITUDE; the real DataFlash logs log171.bin (11.459 s) and
test.BIN; and a CSV of bursts whose span no grid can hold (the refusal). The companion assertions
(no t = 0 time left in the log-clock text) fail on the code before this change, which formatted
these notes with bare seconds from t = 0: seven of these tests fail there, the JSON ones pass on
both.
"""

from __future__ import annotations

import contextlib
import html as html_lib
import io
import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from parsers import Diagnostic, TimeMark, timed
from pio_inspect.clock import Clock
from pio_inspect.events.model import FlightEvent

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "sample_logs"
REAL = ROOT.parent / "shared" / "real_logs"
ORIGIN_S = 500.0
JUMP_S = 1e6


# ----------------------------------------------------------------------------- the type


def test_plain_text_is_the_old_t0_format() -> None:
    tt = timed(
        "at ", TimeMark(59.98), ", kept ", TimeMark(60.0, 120.0), "; fit ", TimeMark(29.4, 78.6, 0)
    )
    assert str(tt) == f"at {59.98:.1f} s, kept {60.0:.1f}-{120.0:.1f} s; fit {29.4:.0f}-{78.6:.0f} s"
    assert Clock().text(tt) == str(tt)  # a log without a clock of its own


def test_clock_renders_each_mark_on_its_clock() -> None:
    tt = timed(
        "at ", TimeMark(59.98), ", kept ", TimeMark(60.0, 120.0), "; fit ", TimeMark(29.4, 78.6, 0)
    )
    log = Clock(10.0, "boot clock", "log")
    assert log.text(tt) == "at 70.0 s, kept 70.0-130.0 s; fit 39-89 s"
    rec = Clock(10.0, "boot clock")
    assert (
        rec.text(tt)
        == "at 60.0 s (log 70.0 s), kept 60.0-120.0 s (log 70.0-130.0 s); fit 29-79 s (log 39-89 s)"
    )
    assert log.text("no time here") == "no time here"


def test_nested_timed_texts_flatten() -> None:
    inner = timed("from ", TimeMark(1.0))
    outer = timed("flight events: ", inner, ".")
    assert outer.pieces == ("flight events: ", "from ", TimeMark(1.0), ".")
    assert Clock(2.0, "", "log").text(outer) == "flight events: from 3.0 s."


def test_diagnostic_message_is_its_timed_text_on_t0() -> None:
    tt = timed("the window ", TimeMark(3.0, 4.0), " is empty.")
    d = Diagnostic(kind="note", timed=tt, damage=False)
    assert d.message == "the window 3.0-4.0 s is empty."
    assert d.to_dict() == {"kind": "note", "message": d.message, "count": 1, "damage": False}
    assert Diagnostic(kind="note", message=d.message, timed=tt, damage=False) == d
    with pytest.raises(ValueError, match="t = 0"):
        Diagnostic(kind="note", message="the window 13.0-14.0 s is empty.", timed=tt)


def test_flight_event_text_is_its_timed_text_on_t0() -> None:
    tt = timed("spans ", TimeMark(1.0, 2.0))
    e = FlightEvent("log_ends_in_flight", 1.0, 2.0, "fail", "spans 1.0-2.0 s", timed=tt)
    assert e.sentence is tt
    assert e.to_dict()["text"] == "spans 1.0-2.0 s"
    with pytest.raises(ValueError, match="t = 0"):
        FlightEvent("log_ends_in_flight", 1.0, 2.0, "fail", "spans 11.0-12.0 s", timed=tt)
    plain = FlightEvent("log_ends_in_flight", 1.0, 2.0, "fail", "no time")
    assert plain.sentence == "no time"


# ----------------------------------------------------------------------------- a clock jump


def _page_text(page: str) -> str:
    page = re.sub(r"<(script|style)[^>]*>.*?</\1>", " ", page, flags=re.S)
    page = re.sub(r"</?(td|th|tr|li|p|div|h\d|table|ul|text|title|summary)\b[^>]*>", " ", page)
    return html_lib.unescape(re.sub(r"<[^>]+>", "", page))


def _report_notes(page: str) -> list[str]:
    m = re.search(r"<summary>analysis notes \(\d+\)</summary><ul>(.*?)</ul>", page, re.S)
    assert m, "the report has no notes"
    return [html_lib.unescape(n).strip() for n in re.findall(r"<li>(.*?)</li>", m.group(1), re.S)]


def _analyse(tmp: Path, *args: str) -> dict[str, Any]:
    """``analyse ARGS --json --report`` in this process: the text, the JSON (bytes and parsed), the page."""
    from pio_inspect.cli import main

    js, html = tmp / "r.json", tmp / "r.html"
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(io.StringIO()):
        rc = main(["analyse", *args, "--json", str(js), "--report", str(html)])
    assert rc in (0, 1, 3)
    return {
        "text": buf.getvalue(),
        "json_bytes": js.read_bytes(),
        "json": json.loads(js.read_text(encoding="utf-8")),
        "page": html.read_text(encoding="utf-8"),
    }


@pytest.fixture(scope="module")
def jumped_csv(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, int]:
    """``pio_flight.csv`` on a clock that starts at 500 s and jumps by 1e6 s at its middle row."""
    rows = pd.read_csv(SAMPLES / "pio_flight.csv")
    half = len(rows) // 2
    rows["time_s"] += ORIGIN_S
    rows.loc[half:, "time_s"] += JUMP_S
    path = tmp_path_factory.mktemp("jump") / "jump.csv"
    rows.to_csv(path, index=False)
    return path, half


@pytest.fixture(scope="module")
def jump_runs(
    jumped_csv: tuple[Path, int], tmp_path_factory: pytest.TempPathFactory
) -> dict[str, dict[str, Any]]:
    return {
        c: _analyse(tmp_path_factory.mktemp(c), str(jumped_csv[0]), "--no-whatif", "--clock", c)
        for c in ("record", "log")
    }


def _spans(events: list[dict[str, Any]]) -> list[tuple[float, float]]:
    return [
        (float(e["evidence"]["clipped_from_s"][0]), float(e["evidence"]["clipped_from_s"][1]))
        for e in events
    ]


def _jump_times(jumped_csv: tuple[Path, int]) -> tuple[float, float, float]:
    """(the last time before the jump, the kept stretch's start and end), from t = 0. [s]"""
    rows = pd.read_csv(jumped_csv[0])
    t = rows["time_s"].to_numpy() - float(rows["time_s"].iloc[0])
    half = jumped_csv[1]
    return float(t[half - 1]), float(t[half]), float(t[-1])


def _jump_note(lines: list[str]) -> str:
    found = [n for n in lines if "the log's clock jumps by 1e+06 s" in n]
    assert len(found) == 1, lines
    return found[0]


@pytest.mark.slow
def test_jump_note_on_the_log_clock(
    jump_runs: dict[str, dict[str, Any]], jumped_csv: tuple[Path, int]
) -> None:
    at, a, b = _jump_times(jumped_csv)
    text = jump_runs["log"]["text"]
    note = _jump_note(text.splitlines())
    assert f"at {at + ORIGIN_S:.1f} s (" in note
    assert f"stretch, {a + ORIGIN_S:.1f}-{b + ORIGIN_S:.1f} s (--start" in note
    # companion: the old code left the note on t = 0 ("at 60.0 s", "1000060.0-1000120.0 s")
    assert f"at {at:.1f} s" not in note
    assert f"{a:.1f}-{b:.1f} s" not in note
    # the window line, on the same clock, names the same stretch
    assert f"window {a + ORIGIN_S:.1f}-{b + ORIGIN_S:.1f} s" in text
    # the report's notes too
    page_note = _jump_note(_report_notes(jump_runs["log"]["page"]))
    assert f"at {at + ORIGIN_S:.1f} s (" in page_note
    assert f"at {at:.1f} s" not in page_note
    assert f"stretch, {a + ORIGIN_S:.1f}-{b + ORIGIN_S:.1f} s" in page_note


@pytest.mark.slow
def test_jump_note_on_the_record_clock_has_the_log_beside(
    jump_runs: dict[str, dict[str, Any]], jumped_csv: tuple[Path, int]
) -> None:
    at, a, b = _jump_times(jumped_csv)
    o = ORIGIN_S
    want_at = f"at {at:.1f} s (log {at + o:.1f} s)"
    want_kept = f"stretch, {a:.1f}-{b:.1f} s (log {a + o:.1f}-{b + o:.1f} s)"
    note = _jump_note(jump_runs["record"]["text"].splitlines())
    assert want_at in note
    assert want_kept in note
    page_note = _jump_note(_report_notes(jump_runs["record"]["page"]))
    assert want_at in page_note
    assert want_kept in page_note


@pytest.mark.slow
def test_jump_json_is_on_t0_whatever_the_clock(
    jump_runs: dict[str, dict[str, Any]], jumped_csv: tuple[Path, int]
) -> None:
    at, a, b = _jump_times(jumped_csv)
    assert jump_runs["log"]["json_bytes"] == jump_runs["record"]["json_bytes"]
    doc = jump_runs["log"]["json"]
    assert doc["time_origin_s"] == pytest.approx(ORIGIN_S)
    note = _jump_note([d["message"] for d in doc["diagnostics"]])
    assert f"at {at:.1f} s (" in note
    assert f"stretch, {a:.1f}-{b:.1f} s (--start" in note
    assert "log " not in note


# ----------------------------------------------------------------------------- the sample tlog


@pytest.fixture(scope="module")
def tlog_runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict[str, Any]]:
    """``pio_flight.tlog`` (boot clock 10 s at t = 0) cut to 30-119.5 s: the log-end event is clipped."""
    log = str(SAMPLES / "pio_flight.tlog")
    return {
        c: _analyse(tmp_path_factory.mktemp(c), log, "--start", "30", "--end", "119.5", "--clock", c)
        for c in ("record", "log")
    }


def _clipped(doc: dict[str, Any]) -> dict[str, Any]:
    ends = [e for e in doc["flight_events"] if "clipped_from_s" in e["evidence"]]
    assert len(ends) == 1, doc["flight_events"]
    return ends[0]  # type: ignore[no-any-return]


@pytest.mark.slow
def test_tlog_notes_on_the_log_clock(tlog_runs: dict[str, dict[str, Any]]) -> None:
    doc = tlog_runs["log"]["json"]
    o = float(doc["time_origin_s"])
    assert o == pytest.approx(10.0, abs=0.01)
    text = tlog_runs["log"]["text"]
    # the clipped event's whole span, on the log's clock (the JSON keeps it from t = 0)
    a, b = _clipped(doc)["evidence"]["clipped_from_s"]
    assert f"the whole event spans {a + o:.1f}-{b + o:.1f} s)" in text
    assert f"the whole event spans {a:.1f}-" not in text  # companion: the old text
    # the events' window note
    assert f"outside the analysis window {30 + o:.1f} s to {119.5 + o:.1f} s left out" in text
    # the pilot fit's window and the what-if's pilot window and task
    p0, p1 = doc["pilot_model"]["window_s"]
    fit = next(ln for ln in text.splitlines() if " confidence (" in ln)
    assert fit.endswith(f"; {p0 + o:.1f}-{p1 + o:.1f} s")
    w0, w1 = doc["whatif"]["pilot_window_s"]
    start = float(doc["whatif"]["log_start_s"])
    line = next(ln for ln in text.splitlines() if ln.startswith("what-if   "))
    assert f"replayed pilot ({w0 + o:.0f}-{w1 + o:.0f} s) and" in line
    assert f"reference {start + o:.0f}-" in line
    assert f"reference {start:.0f}-" not in line
    # the report's event table and notes
    page = _page_text(tlog_runs["log"]["page"])
    assert f"the whole event spans {a + o:.1f}-{b + o:.1f} s)" in page
    notes = _report_notes(tlog_runs["log"]["page"])
    assert any(f"window {30 + o:.1f} s to {119.5 + o:.1f} s left out" in n for n in notes), notes


@pytest.mark.slow
def test_tlog_notes_on_the_record_clock(tlog_runs: dict[str, dict[str, Any]]) -> None:
    doc = tlog_runs["record"]["json"]
    o = float(doc["time_origin_s"])
    text = tlog_runs["record"]["text"]
    a, b = _clipped(doc)["evidence"]["clipped_from_s"]
    assert f"the whole event spans {a:.1f}-{b:.1f} s (log {a + o:.1f}-{b + o:.1f} s))" in text
    assert f"window 30.0 s (log {30 + o:.1f} s) to 119.5 s (log {119.5 + o:.1f} s) left out" in text
    p0, p1 = doc["pilot_model"]["window_s"]
    fit = next(ln for ln in text.splitlines() if " confidence (" in ln)
    assert fit.endswith(f"; {p0:.1f}-{p1:.1f} s (log {p0 + o:.1f}-{p1 + o:.1f} s)")
    w0, w1 = doc["whatif"]["pilot_window_s"]
    line = next(ln for ln in text.splitlines() if ln.startswith("what-if   "))
    assert f"replayed pilot ({w0:.0f}-{w1:.0f} s (log {w0 + o:.0f}-{w1 + o:.0f} s)) and" in line
    notes = _report_notes(tlog_runs["record"]["page"])
    assert any(f"window 30.0 s (log {30 + o:.1f} s) to 119.5 s" in n for n in notes), notes


@pytest.mark.slow
def test_tlog_json_is_on_t0_whatever_the_clock(tlog_runs: dict[str, dict[str, Any]]) -> None:
    assert tlog_runs["log"]["json_bytes"] == tlog_runs["record"]["json_bytes"]
    doc = tlog_runs["log"]["json"]
    a, b = _clipped(doc)["evidence"]["clipped_from_s"]
    assert _clipped(doc)["text"].endswith(f"the whole event spans {a:.1f}-{b:.1f} s)")
    messages = [d["message"] for d in doc["diagnostics"]]
    assert any("analysis window 30.0 s to 119.5 s left out" in m for m in messages), messages


# ----------------------------------------------------------------------------- a real log


@pytest.mark.skipif(not (REAL / "ardupilot-bin" / "test.BIN").exists(), reason="real logs absent")
def test_real_bin_grid_note_on_the_log_clock(tmp_path: Path) -> None:
    """ArduPilot's test.BIN: the fits refuse, naming the longest common stretch of the signals."""
    run = _analyse(tmp_path, str(REAL / "ardupilot-bin" / "test.BIN"), "--clock", "log")
    o = float(run["json"]["time_origin_s"])
    assert o > 1.0  # the boot clock is well away from t = 0
    pattern = re.compile(r"longest common stretch without gaps is [\d.]+ s \(([\d.]+)-([\d.]+) s\)")
    plain = [pattern.search(d["message"]) for d in run["json"]["diagnostics"]]
    spans = [(float(m.group(1)), float(m.group(2))) for m in plain if m]
    assert spans, run["json"]["diagnostics"]
    for a, b in spans:
        assert f"({a + o:.1f}-{b + o:.1f} s)" in run["text"]
        assert any(f"({a + o:.1f}-{b + o:.1f} s)" in n for n in _report_notes(run["page"]))
    assert not any(f"({a:.1f}-{b:.1f} s)" in run["text"] for a, b in spans)  # companion


@pytest.mark.slow
@pytest.mark.skipif(not (REAL / "ardupilot-bin" / "log171.bin").exists(), reason="real logs absent")
def test_real_bin_clipped_events_on_the_log_clock(tmp_path: Path) -> None:
    """log171.bin (boot clock 11.459 s at t = 0) cut to 100-230 s: three events clipped."""
    log = str(REAL / "ardupilot-bin" / "log171.bin")
    run = _analyse(tmp_path, log, "--start", "100", "--end", "230", "--no-whatif", "--clock", "log")
    doc = run["json"]
    o = float(doc["time_origin_s"])
    assert o == pytest.approx(11.459, abs=1e-3)
    clipped = [e for e in doc["flight_events"] if "clipped_from_s" in e["evidence"]]
    assert len(clipped) == 3
    page = _page_text(run["page"])
    on_log = {f"the whole event spans {a + o:.1f}-{b + o:.1f} s)" for a, b in _spans(clipped)}
    on_t0 = {f"the whole event spans {a:.1f}-{b:.1f} s)" for a, b in _spans(clipped)}
    for e in clipped:  # the JSON keeps t = 0
        assert any(e["text"].endswith(w) for w in on_t0)
    # every clipped event the text lists in full (a long text is cut to the line's width, the
    # summary lists eight a kind) ends with its whole span on the log's clock, beside its own span
    # on that clock (the old line mixed the two: "239.1-241.5 s ... spans 227.7-231.5 s")
    listed = [ln for ln in run["text"].splitlines() if "the whole event spans" in ln]
    assert listed
    for ln in listed:
        assert any(ln.endswith(w) for w in on_log), ln
    assert any(w in page for w in on_log)  # the report's table cuts a text at 300 characters
    assert not any(w in run["text"] or w in page for w in on_t0)
    assert f"outside the analysis window {100 + o:.1f} s to {230 + o:.1f} s left out" in run["text"]


# ----------------------------------------------------------------------------- a refusal


def test_damaged_clock_refusal_names_its_stretch_on_the_clock(tmp_path: Path) -> None:
    """A span no grid can hold is refused (status 1); the one error line names it on the clock."""
    from pio_inspect.cli import main
    from pio_inspect.continuity import CLOCK_STEP_S

    # pairs of rows 0.02 s apart, every 59 s: no step over the clock-step limit, a 1.2e6 s span
    t = (np.arange(20_000)[:, None] * (CLOCK_STEP_S - 1.0) + np.array([0.0, 0.02])[None, :]).ravel()
    pd.DataFrame(
        {"time_s": t + ORIGIN_S, "stick_pitch": np.sin(t), "pitch_deg": 0.5 * np.cos(t)}
    ).to_csv(tmp_path / "bursts.csv", index=False)
    end = float(t[-1])
    lines = {}
    for choice in ("record", "log"):
        err = io.StringIO()
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
            rc = main(["analyse", str(tmp_path / "bursts.csv"), "--no-whatif", "--clock", choice])
        assert rc == 1
        (lines[choice],) = [ln for ln in err.getvalue().splitlines() if "error" in ln]
        assert "clock looks damaged" in lines[choice]
    o = ORIGIN_S
    assert f"({o:.1f}-{end + o:.1f} s) would need a grid" in lines["log"]
    assert f"(0.0-{end:.1f} s (log {o:.1f}-{end + o:.1f} s)) would need" in lines["record"]
    assert f"(0.0-{end:.1f} s)" not in lines["log"]  # companion: the old refusal was on t = 0
