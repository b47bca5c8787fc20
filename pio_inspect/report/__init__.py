"""The HTML report: one self-contained, safe HTML file from one analysis result.

``pio-inspect analyse LOG --report PATH.html`` calls :func:`write_analysis_report`. Otherwise use
:func:`render_report` (or :func:`write_report`) on a :class:`ReportInput`; build that input from a
log record and its typed analysis result with :func:`report_input_from_analysis`, from a saved
``analyse --json`` document with :func:`report_input_from_result`, or fill it directly. Sections whose data is missing say "not available: <reason>".

Safety (docs/report.md, "Safety"): Jinja2 with autoescape on, every attribute quoted, log
strings length-capped with control and bidi characters made visible, data for the page's script
only through escaped JSON, no log string in ``href``/``src``, and a Content-Security-Policy whose
``sha256`` hashes are computed from the script and stylesheet the generator emits.
"""

from __future__ import annotations

from .for_analysis import write_analysis_report
from .from_analysis import replay_from_whatif, report_input_from_analysis
from .from_result import replay_log_start_s, report_input_from_result
from .model import (
    BandwidthChart,
    Curve,
    EpisodeRow,
    FrequencyCurve,
    PilotFit,
    RateSaturationSummary,
    ReportInput,
    Section,
    WhatIfReplay,
    WhatIfSummary,
)
from .render import render_report, write_report

__all__ = [
    "BandwidthChart",
    "Curve",
    "EpisodeRow",
    "FrequencyCurve",
    "PilotFit",
    "RateSaturationSummary",
    "ReportInput",
    "Section",
    "WhatIfReplay",
    "WhatIfSummary",
    "render_report",
    "replay_from_whatif",
    "replay_log_start_s",
    "report_input_from_analysis",
    "report_input_from_result",
    "write_analysis_report",
    "write_report",
]
