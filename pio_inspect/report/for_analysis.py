"""The report of one ``analyse`` run: what the ``--report PATH.html`` option calls."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from parsers import LogRecord

from .. import __version__
from ..clock import Clock
from ..errors import PioInspectError
from ..events.headline import analysis_headline
from .from_analysis import report_input_from_analysis
from .render import render_report

__all__ = ["write_analysis_report"]


def write_analysis_report(
    record: LogRecord, result: Any, path: str | os.PathLike[str], *, clock: Clock | None = None
) -> Path:
    """Render the report of ``result`` (an :class:`~pio_inspect.analysis.AnalysisResult`) to ``path``.

    The report is built from the typed result itself (:func:`.from_analysis.report_input_from_analysis`:
    its fits, episodes, what-if with the simulator's runs for the replay plot, flight events), not
    from its JSON document.

    Raises
    ------
    PioInspectError
        The file cannot be written (the message names it).
    """
    shown = clock or Clock(result.time_origin_s, result.time_origin_clock)
    head = analysis_headline(result, shown)
    html = render_report(
        report_input_from_analysis(record, result, tool_version=__version__, clock=shown, headline=head)
    )
    out = Path(path)
    try:
        out.write_text(html, encoding="utf-8")
    except OSError as exc:
        raise PioInspectError(
            f"{out}: cannot write the report ({exc.strerror or exc}); choose a writable path."
        ) from exc
    return out
