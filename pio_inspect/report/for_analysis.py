"""The report of one ``analyse`` run: what the ``--report PATH.html`` option calls."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from parsers import LogRecord

from .. import __version__
from ..clock import Clock
from ..errors import PioInspectError
from ..events.headline import headline
from ..whatif.result import WhatIfResult
from .from_result import report_input_from_result
from .render import render_report

__all__ = ["write_analysis_report"]


def write_analysis_report(
    record: LogRecord, result: Any, path: str | os.PathLike[str], *, clock: Clock | None = None
) -> Path:
    """Render the report of ``result`` (an :class:`~pio_inspect.analysis.AnalysisResult`) to ``path``.

    The report reads the result's ``to_dict()`` document (docs/json.md names) and, where the
    result carries them, the simulator's what-if runs (``result.whatif.result``, a
    :class:`~pio_inspect.whatif.result.WhatIfResult`) for the replay plot.

    Raises
    ------
    PioInspectError
        The file cannot be written (the message names it).
    """
    prediction = getattr(result, "whatif", None)
    runs = next(
        (v for v in (prediction, getattr(prediction, "result", None)) if isinstance(v, WhatIfResult)),
        None,
    )
    doc = result.to_dict()
    shown = clock or Clock(result.time_origin_s, result.time_origin_clock)
    head = headline(result.episodes, result.flight_events, shown)
    html = render_report(
        report_input_from_result(
            record,
            doc,
            tool_version=__version__,
            whatif_result=runs,
            whatif_prediction=prediction,
            clock=shown,
            headline=head,
        )
    )
    out = Path(path)
    try:
        out.write_text(html, encoding="utf-8")
    except OSError as exc:
        raise PioInspectError(
            f"{out}: cannot write the report ({exc.strerror or exc}); choose a writable path."
        ) from exc
    return out
