"""The report of ``analyse`` is built from the typed result; a saved JSON document gives the same report.

The typed path (:func:`report_input_from_analysis`) and the adapter of a saved document
(:func:`report_input_from_result`, reading the ``--json`` text back) must agree on everything the
report says: the fits are the analysis's own objects on one side and read back from JSON on the
other, so any field the adapter dropped or misread shows here.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

import pio_inspect
from pio_inspect.jsondoc import json_text
from pio_inspect.report import render_report, report_input_from_analysis, report_input_from_result

ROOT = Path(__file__).resolve().parents[1]


def _text(html: str) -> str:
    """The page's words (tags and the charts' coordinates left out)."""
    body = re.sub(r"<svg.*?</svg>|<script.*?</script>|<style.*?</style>", "", html, flags=re.S)
    return re.sub(r"\s+", " ", re.sub(r"<[^>]+>", " ", body))


@pytest.mark.slow
def test_the_typed_report_and_the_saved_documents_report_agree() -> None:
    record = pio_inspect.read_log(ROOT / "sample_logs" / "pio_flight.csv")
    result = pio_inspect.analyse(record)
    typed = report_input_from_analysis(record, result)
    assert typed.pilot_model is result.pilot_model  # the analysis's own fit, not a copy
    assert typed.vehicle_model is result.vehicle_model
    assert result.whatif is not None
    doc = json.loads(json_text(result.to_dict()))
    saved = report_input_from_result(record, doc, whatif_result=result.whatif.result)
    assert typed.missing == saved.missing
    assert typed.notes == saved.notes
    assert typed.kp_unit == saved.kp_unit == "1/rad"
    assert typed.kp_deg_per_deg == pytest.approx(saved.kp_deg_per_deg, rel=1e-12)
    assert saved.pilot_model is not None
    assert saved.vehicle_model is not None
    assert typed.pilot_model is not None
    assert saved.pilot_model.params == typed.pilot_model.params
    assert saved.vehicle_model.vehicle == result.vehicle_model.vehicle  # type: ignore[union-attr]
    assert saved.whatif is not None
    assert typed.whatif is not None
    assert [r.name for r in saved.whatif.correctors] == [r.name for r in typed.whatif.correctors]
    assert saved.whatif.best == typed.whatif.best == result.whatif.result.best  # type: ignore[union-attr]
    assert [(e.start_s, e.end_s) for e in saved.episodes or ()] == [
        (round(e.start_s, 2), round(e.end_s, 2)) for e in typed.episodes or ()
    ]
    assert _text(render_report(typed)) == _text(render_report(saved))
