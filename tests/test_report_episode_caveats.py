"""The report shows each episode's flight mode and caveats, and the intervals set aside, escaped."""

from __future__ import annotations

import html as html_lib

from pio_inspect.report import render_report, report_input_from_result
from tests.report_corpus import analysis_doc, pio_history, record_from_history

PAYLOAD = "<script>alert(1)</script>"


def _doc() -> dict[str, object]:
    doc = analysis_doc()
    episodes = doc["episodes"]
    assert isinstance(episodes, list)
    episodes[0] = dict(
        episodes[0], mode="LOITER", notes=[f"in LOITER the stick commands a velocity {PAYLOAD}"]
    )
    doc["detection"] = dict(
        doc.get("detection") or {},
        supported=True,
        rejected=[
            {
                "start_s": 95.27,
                "end_s": 97.77,
                "frequency_rad_s": 1.521,
                "reason": f"stick still {PAYLOAD}",
            }
        ],
    )
    return doc


def test_caveat_mode_and_set_aside_are_shown_and_escaped() -> None:
    rec = record_from_history(pio_history(rate_hz=20.0))
    page = render_report(report_input_from_result(rec, _doc()))
    assert PAYLOAD not in page
    text = html_lib.unescape(page)
    assert ">LOITER</td>" in page  # the mode column
    assert f"Episode 1 (LOITER): in LOITER the stick commands a velocity {PAYLOAD}" in text
    assert f"95.3-97.8 s at 1.52 rad/s: stick still {PAYLOAD}" in text  # times as the clock writes them
    # in LOITER the stick does not command the attitude: the verdict names an oscillation in
    # LOITER with the mode's caveat in short, not a PIO
    verdict = text[text.index('id="verdict">') :].split("</p>", 1)[0]
    assert (
        "Oscillation in LOITER (an autopilot mode: not necessarily pilot-induced): 1 episode" in verdict
    )
    assert "Pilot-induced oscillation" not in verdict
    assert "see its caveat below" in verdict


def test_without_caveats_nothing_extra_is_shown() -> None:
    rec = record_from_history(pio_history(rate_hz=20.0))
    page = render_report(report_input_from_result(rec, analysis_doc()))
    assert 'id="episode-caveats"' not in page
    assert 'id="set-aside"' not in page
    assert "with a caveat below" not in page
