"""The ``criteria`` lines of the ``analyse`` summary: the PIO criteria of the vehicle fit."""

from __future__ import annotations

from typing import TYPE_CHECKING

from . import _output

if TYPE_CHECKING:
    from ..analysis import AnalysisResult

__all__ = ["criteria_lines"]


def criteria_lines(result: AnalysisResult) -> list[str]:
    """Neal-Smith, Smith-Geddes and CAP of the vehicle fit, one a line, as the report's card shows
    them (:meth:`pio_inspect.hq.identified.IdentifiedCriteria.rows`), and the fit's caveat where
    it is indicative; none without a vehicle fit."""
    judged = result.pio_criteria
    if judged is None:
        return []
    safe = _output.terminal_safe
    lines = [
        f"{'criteria' if k == 0 else '':<10}{name}: {safe(text, 240)}"
        for k, (name, text) in enumerate(judged.rows())
    ]
    if judged.indicative:
        lines.append(f"          indicative only: {safe(judged.caveat, 400)}")
    else:
        lines.append("          (Level boundaries from a secondary source, not yet checked)")
    return lines
