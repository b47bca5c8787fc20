"""Fixes from the new-user review of the report: legends, time axes, captions, phase branch, reasons."""

from __future__ import annotations

import html as html_lib
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from parsers import LogRecord
from pio_inspect.config import load_model_config
from pio_inspect.freq.plots import lagging_phase_deg
from pio_inspect.loop import Pilot
from pio_inspect.report import (
    ReportInput,
    render_report,
    report_input_from_result,
)
from pio_inspect.report.derive import bandwidth_chart, bode_curves, default_omega
from pio_inspect.report.from_result import replay_log_start_s
from pio_inspect.report.safety import display_text
from pio_inspect.sim import whatif
from tests.report_corpus import (
    analysis_doc,
    pilot_window,
    pio_history,
    record_from_history,
    vehicle_fit,
)

ROOT = Path(__file__).resolve().parents[1]

# log171.bin's identified vehicle (stick to pitch rate, analyse's text): a right-half-plane zero
# and a negative static gain, so stick to attitude starts near -270 deg (or +90 deg)
LOG171 = vehicle_fit((44.78, -11.97), (1.0, 5.637, 63.95), 0.373)


def _svg(page: str, chart_id: str) -> str:
    m = re.search(rf'<svg[^>]*id="{chart_id}".*?</svg>', page, re.S)
    assert m, f"no chart {chart_id}"
    return m.group(0)


def _small_record() -> LogRecord:
    return record_from_history(pio_history(duration_s=20.0, rate_hz=10.0))


# 1. the Level boundaries are told apart


def test_level_1_and_level_2_boundaries_have_distinct_styles_and_legend_entries() -> None:
    vehicle = vehicle_fit((1.0,), (1.0,), 0.1)
    page = render_report(ReportInput(record=_small_record(), vehicle_model=vehicle))
    svg = _svg(page, "bandwidth")
    # a legend entry is a short line then its text: the line's class is the series' style
    legend = {
        text: cls
        for cls, text in re.findall(
            r'<path class="ln ([^"]+)" d="M[^"]*"/><text class="legend"[^>]*>([^<]+)</text>', svg
        )
    }
    assert {"Level 1 boundary", "Level 2 boundary"} <= legend.keys()
    assert legend["Level 1 boundary"] != legend["Level 2 boundary"]
    # each style draws its boundary (a polygon: more than the legend's two points) in the plot
    for cls in (legend["Level 1 boundary"], legend["Level 2 boundary"]):
        drawn = [
            d for d in re.findall(rf'<path class="ln {cls}" d="([^"]+)"/>', svg) if d.count("L") > 2
        ]
        assert drawn, cls


# 2. the what-if replay on the log's time axis


def test_replay_start_is_the_episode_end_minus_the_replay_length() -> None:
    doc = {
        "task": "log target 29-78 s with the log's remnant",
        "episode": {"window_s": [49.2, 77.8]},
    }
    # the replay flies from its start to the episode's end
    assert replay_log_start_s(doc, 48.5) == pytest.approx(77.8 - 48.5)
    # a length that contradicts the task's span: the task's (rounded) start
    assert replay_log_start_s(doc, 20.0) == 29.0
    # a step is not a stretch of the log; a malformed document says nothing
    assert replay_log_start_s({"task": "step 1 deg"}, 10.0) is None
    assert replay_log_start_s(None, 10.0) is None


def test_whatif_chart_of_a_step_runs_from_the_replay_start() -> None:
    cfg = load_model_config(ROOT / "docs" / "examples" / "paper_uav.toml")
    res = whatif(cfg, dt_s=0.005, duration_s=10.0)
    doc = analysis_doc()
    doc["whatif"]["task"] = "step 1 deg"
    page = render_report(report_input_from_result(_small_record(), doc, whatif_result=res))
    svg = _svg(page, "whatif")
    assert "time from the replay&#39;s start [s]" in svg
    assert "not a stretch of the log" in html_lib.unescape(page)


def test_whatif_chart_of_the_sample_is_on_the_log_time_axis(tmp_path: Path) -> None:
    from pio_inspect.cli import main

    out, js = tmp_path / "r.html", tmp_path / "r.json"
    sample = str(ROOT / "sample_logs" / "pio_flight.csv")
    # a window starting after the replay's lead-in would begin: the replay starts at the window
    args = ["analyse", sample, "--start", "40", "--end", "90", "--report", str(out), "--json", str(js)]
    assert main(args) in (0, 3)
    doc = json.loads(js.read_text(encoding="utf-8"))
    task = doc["whatif"]["task"]
    span = re.search(r"(\d+)-(\d+) s", task)
    assert span
    a_task, b_task = float(span.group(1)), float(span.group(2))
    worst = max(doc["episodes"], key=lambda e: e["amplitude_deg"])
    page = out.read_text(encoding="utf-8")
    svg = _svg(page, "whatif")
    # on the time histories' axis, with their label (this CSV has no clock of its own: t from 0)
    assert ">time [s]</text>" in svg
    assert ">time [s]</text>" in _svg(page, "th-stick")
    ticks = [
        float(t)
        for t in re.findall(
            r'<text class="tick" x="[^"]+" y="[^"]+" text-anchor="middle">([-\d.]+)</text>', svg
        )
    ]
    assert ticks
    assert min(ticks) >= a_task - 5.0
    assert max(ticks) <= b_task + 5.0
    # the caption's span: the task's (to the second), ending where the replayed episode ends
    caption = html_lib.unescape(page)
    m = re.search(r"the replay covers ([\d.]+)-([\d.]+) s of the log", caption)
    assert m
    a, b = float(m.group(1)), float(m.group(2))
    assert abs(a - a_task) <= 0.5 + 0.05
    assert abs(b - b_task) <= 0.5 + 0.05
    assert b == pytest.approx(min(worst["end_s"], doc["window_s"][1]), abs=0.1)


# 3. captions cut at word boundaries


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.text(alphabet="abcdefgh", min_size=1, max_size=9), min_size=1, max_size=30),
    st.integers(min_value=20, max_value=80),
)
def test_a_capped_text_ends_at_a_word_boundary(words: list[str], limit: int) -> None:
    text = " ".join(words)
    out = display_text(text, limit)
    assert len(out) <= limit
    if len(text) <= limit:
        assert out == text
        return
    assert out.endswith("…")
    kept = out[:-1]
    assert text.startswith(kept)
    # a whole word was kept unless one word fills more than half of the cap
    longest = max(len(w) for w in words)
    if longest < limit // 2:
        assert text[len(kept)] == " "


# 4. the Bode phase on the bandwidth criterion's branch


def _raw_phase_deg(w: float) -> float:
    # each term continuous in w > 0: atan2 of the zero in (90, 180), of the poles in (0, 180)
    num = math.atan2(44.78 * w, -11.97)
    den = math.atan2(5.637 * w, 63.95 - w * w)
    return math.degrees(num - den - 0.373 * w) - 90.0


def _closed_form_phase_deg(w: float) -> float:
    """arg of (44.78 jw - 11.97) / (63.95 - w^2 + 5.637 jw) e^(-0.373 jw) / (jw), continuous,
    on the branch where it lies in (-360, 0] at 0.01 rad/s."""
    anchor = _raw_phase_deg(0.01)
    return _raw_phase_deg(w) - 360.0 * math.ceil(anchor / 360.0)


def test_vehicle_phase_is_drawn_on_the_branch_of_the_bandwidth_text() -> None:
    chart = bandwidth_chart(LOG171)
    assert not chart.applicable
    m = re.search(r"already (-?[\d.]+) deg at 0.01 rad/s", chart.reason)
    assert m
    text_deg = float(m.group(1))
    assert text_deg == pytest.approx(_closed_form_phase_deg(0.01), abs=0.05)
    from pio_inspect.report.derive import vehicle_attitude_response

    def fn(w: np.ndarray) -> np.ndarray:
        return vehicle_attitude_response(LOG171, w)

    # the same branch at the text's frequency, and on the report's grid from 0.1 rad/s
    at = lagging_phase_deg(fn, np.array([0.01, 0.02, 0.05]))
    assert at[0] == pytest.approx(text_deg, abs=0.05)
    curves = {c.label: c for c in bode_curves(None, LOG171, default_omega())}
    v = curves["vehicle (stick to attitude)"]
    assert v.phase_deg is not None
    for i in (0, 100, 300):
        assert v.phase_deg[i] == pytest.approx(_closed_form_phase_deg(float(v.omega_rad_s[i])), abs=0.05)
    # the chart's first point sits at that phase (y axis -540..90 deg over 160 px from y = 40)
    page = render_report(ReportInput(record=_small_record(), vehicle_model=LOG171))
    svg = _svg(page, "bode-phase")
    line = max(re.findall(r'<path class="ln s0" d="([^"]+)"', svg), key=len)  # not the legend's
    first_y = float(line[1:].split("L", 1)[0].split()[1])
    expected_y = 40.0 + (90.0 - _closed_form_phase_deg(0.1)) / 630.0 * 160.0
    assert first_y == pytest.approx(expected_y, abs=0.15)


def test_a_pilot_lead_keeps_its_positive_phase() -> None:
    pilot = Pilot(kp=1.0, tl_s=1.0, ti_s=0.01, tau_s=0.05)
    curves = {c.label: c for c in bode_curves(pilot, LOG171, default_omega())}
    p = curves["pilot Wp"]
    assert p.phase_deg is None  # drawn unwrapped from its lowest frequency
    w0 = float(p.omega_rad_s[0])
    lead = math.degrees(math.atan(w0 * 1.0) - math.atan(w0 * 0.01) - w0 * 0.05)
    assert math.degrees(float(np.angle(p.response[0]))) == pytest.approx(lead, abs=1e-6)
    assert lead > 0
    loop = curves["open loop L"]
    assert loop.phase_deg is not None
    assert loop.phase_deg[0] == pytest.approx(_closed_form_phase_deg(w0) + lead, abs=0.05)


# 5. a missing part's reason is the refusal, not the first note


def test_pilot_card_gives_the_refusal_not_the_first_note() -> None:
    refusal = (
        "pilot model: no fit, the model explains only 17% of the stick's variance (VAF): the pilot "
        "was not tracking in the compensatory sense here."
    )
    notes = [
        "pilot model: 468 samples with non-finite values or non-increasing times were left out "
        "before resampling.",
        "pilot model: the log has no target; fitted as regulation about a slowly varying "
        "reference (the attitude low-passed at 0.6 rad/s), lower confidence.",
        refusal,
        "what-if: not run, the log gave no pilot model to replay.",
    ]
    doc = analysis_doc(pilot_model=None, diagnostics=[{"kind": "note", "message": n} for n in notes])
    inp = report_input_from_result(_small_record(), doc)
    assert inp.reason("pilot_model") == refusal
    page = html_lib.unescape(render_report(inp))
    card = re.search(r"<h3>Pilot model</h3>.*?</p>", page, re.S)
    assert card
    assert "17%" in card.group(0)
    assert "468 samples" not in card.group(0)
    # without a refusing note, the first note about the part is the reason
    doc = analysis_doc(pilot_model=None, diagnostics=[{"kind": "note", "message": n} for n in notes[:2]])
    assert report_input_from_result(_small_record(), doc).reason("pilot_model") == notes[0]


# 6. the window-Kp caption reads the data, not a fixed story


def test_window_kp_caption_is_conditional_and_says_what_the_windows_show() -> None:
    doc = analysis_doc()
    ep = doc["episodes"][0]
    mid = 0.5 * (ep["start_s"] + ep["end_s"])
    falling = (
        pilot_window(0.0, 20.0, 2.0, "low"),
        pilot_window(mid - 10.0, mid + 10.0, 0.5, "low"),
        pilot_window(100.0, 120.0, 2.2, "low"),
    )
    from dataclasses import replace

    record = record_from_history(pio_history(duration_s=120.0, rate_hz=10.0))
    inp = replace(report_input_from_result(record, doc), pilot_windows=falling)
    page = html_lib.unescape(render_report(inp))
    assert "(rising into an episode: the pilot tightened the loop)" not in page
    assert "would mean the pilot tightened the loop" in page
    assert "median Kp of 0.5, lower than the 2.1 of the others" in page
    assert "indicative only" in page
