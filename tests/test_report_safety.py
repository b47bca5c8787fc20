"""The report's safety rules (bad-inputs.md, "The HTML report"), checked on the finished HTML.

Each hostile string of ``report_corpus.PAYLOADS`` is placed in every field a log string can reach:
file name, vehicle, signal names and sources, units, parameter names, event texts and sources,
diagnostics, CSV headers (through the real CSV reader), episode fields and analysis notes.
"""

from __future__ import annotations

import base64
import hashlib
import json
import re
from importlib import resources
from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from parsers import read_log
from parsers.writers.csv import write_csv
from pio_inspect.report import render_report, report_input_from_result
from pio_inspect.report.safety import display_text, script_json
from tests.report_corpus import (
    PAYLOADS,
    analysis_doc,
    check_safe_html,
    hostile_doc,
    hostile_record,
    parse_html,
    pio_history,
)


def _sha256(text: str) -> str:
    return "'sha256-" + base64.b64encode(hashlib.sha256(text.encode()).digest()).decode() + "'"


def _csp(html: str) -> str:
    metas = [
        a
        for t, a in parse_html(html).tags
        if t == "meta" and a.get("http-equiv") == "Content-Security-Policy"
    ]
    assert len(metas) == 1
    return str(metas[0]["content"])


def test_hostile_record_and_document_are_rendered_inert() -> None:
    record = hostile_record()
    html = render_report(report_input_from_result(record, hostile_doc()))
    check_safe_html(html)
    # the strings are still shown (escaped), so a user can see what the log said
    assert "&lt;script&gt;" in html
    assert "\\u202egolf" in html  # bidi override made visible
    assert "a\\u2028b\\u2029c" in html


def test_the_typed_result_path_renders_hostile_strings_inert() -> None:
    """``analyse --report``'s path (the typed result, no JSON): payloads in the record, in the
    analysis's diagnostics, in an episode's fields and in a set-aside interval's reason."""
    from dataclasses import replace

    from parsers import Diagnostic
    from pio_inspect.analysis import AnalyseOptions, analyse_record
    from pio_inspect.detect import DetectionResult
    from pio_inspect.detect.episodes import Episode, Rejection
    from pio_inspect.report import report_input_from_analysis

    record = hostile_record()
    result = analyse_record(record, AnalyseOptions(whatif=False, sliding_window_s=0))
    payloads = tuple(PAYLOADS.values())
    episode = Episode(
        start_s=10.0,
        end_s=20.0,
        frequency_rad_s=2.5,
        amplitude_deg=4.0,
        phase_deg=float("nan"),
        rate_saturated_fraction=0.5,
        category="II",
        severity=PAYLOADS["script"],  # type: ignore[arg-type]
        detectors=payloads,
        mode=PAYLOADS["comment"],
        notes=payloads,
    )
    detection = DetectionResult(
        supported=True,
        reason=PAYLOADS["script"],
        episodes=(episode,),
        rejected=(Rejection(25.0, 30.0, 1.0, PAYLOADS["close-script-img"]),),
    )
    result = replace(
        result,
        detection=detection,
        diagnostics=result.diagnostics + tuple(Diagnostic("note", p, damage=False) for p in payloads),
    )
    html = render_report(report_input_from_analysis(record, result))
    check_safe_html(html)
    assert "&lt;script&gt;" in html
    assert "a\\u2028b\\u2029c" in html


def test_csp_hashes_come_from_the_emitted_assets_not_the_page() -> None:
    html = render_report(report_input_from_result(hostile_record(), hostile_doc()))
    csp = _csp(html)
    assert "'unsafe-inline'" not in csp
    assert "'unsafe-eval'" not in csp
    assert "default-src 'none'" in csp
    base = resources.files("pio_inspect.report") / "templates"
    js = (base / "report.js").read_text(encoding="utf-8")
    css = (base / "report.css").read_text(encoding="utf-8")
    script_src = re.search(r"script-src ([^;]*);", csp)
    style_src = re.search(r"style-src ([^;]*);", csp)
    assert script_src
    assert style_src
    assert script_src.group(1).split() == [_sha256(js)]
    assert style_src.group(1).split() == [_sha256(css)]
    # and the page's executable script and its style are byte for byte those assets
    blocks = parse_html(html).blocks
    assert [b[2] for b in blocks if b[0] == "script" and not b[1].get("type")] == [js]
    assert [b[2] for b in blocks if b[0] == "style"] == [css]
    # a payload's script text (had it got through) would not be allowed
    assert _sha256(f"{PAYLOADS['script'][8:-9]}") not in csp


def test_csv_header_file_name_and_cells_from_the_real_reader(tmp_path: Path) -> None:
    history = pio_history(duration_s=20.0, rate_hz=10.0)
    # payloads without '/' may be file names; the others go into directory names
    name = PAYLOADS["attr-break-img"] + PAYLOADS["svg-onload"] + PAYLOADS["bidi"] + ".csv"
    folder = tmp_path / "<!--" / "<script>x<"
    folder.mkdir(parents=True)
    path = folder / name
    write_csv(path, history)
    lines = path.read_text(encoding="utf-8").splitlines()
    hostile_col = PAYLOADS["attr-break-img"].replace(",", ";")
    lines[0] += f",{hostile_col}"
    lines[1:] = [ln + ",1" for ln in lines[1:]]
    for row, cell in ((3, PAYLOADS["svg-onload"]), (4, PAYLOADS["line-separator"] + PAYLOADS["bidi"])):
        fields = lines[row].split(",")
        fields[1] = cell  # the stick column
        lines[row] = ",".join(fields)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    record = read_log(path)
    assert any("<svg onload" in d.message for d in record.diagnostics)  # the cell is reported
    html = render_report(report_input_from_result(record, analysis_doc()))
    check_safe_html(html)
    assert str(path) not in html


@settings(max_examples=60, deadline=None)
@given(st.text(max_size=300))
def test_script_json_round_trips_and_never_closes_the_element(s: str) -> None:
    text = script_json({"s": s, "x": [1.0, float("nan")]})
    assert json.loads(text) == {"s": s, "x": [1.0, None]}
    assert text.isascii()
    for bad in ("<", ">", "&", "'"):
        assert bad not in text


@settings(max_examples=60, deadline=None)
@given(st.text(max_size=400), st.integers(min_value=1, max_value=200))
def test_display_text_is_capped_and_has_no_invisible_characters(s: str, limit: int) -> None:
    out = display_text(s, limit)
    assert len(out) <= limit
    assert not any(
        ch in out for ch in "\u2028\u2029\u202a\u202b\u202c\u202d\u202e\u2066\u2067\u2068\u2069\x00\x1b"
    )


def test_nan_data_does_not_reach_the_page() -> None:
    record = hostile_record()
    html = render_report(report_input_from_result(record, analysis_doc()))
    d_attrs = re.findall(r' d="([^"]*)"', html)
    assert d_attrs
    assert all(re.fullmatch(r"[ML0-9. \-]*", d) for d in d_attrs)
    assert np.isnan(record.signals["pitch"].values).any()
