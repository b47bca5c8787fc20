"""The verdict and the flight events of the ``analyse`` summary (most serious first)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from . import _output

if TYPE_CHECKING:
    from ..analysis import AnalysisResult
    from ..clock import Clock

__all__ = ["verdict_lines"]

#: Events of one kind listed one a line at most; the rest are counted.
_MAX_LISTED = 8


def verdict_lines(result: AnalysisResult, clock: Clock) -> list[str]:
    """``verdict`` (one sentence) and ``events`` (one line each, the kind's most serious first)."""
    from ..events.headline import headline

    safe = _output.terminal_safe
    fe = result.flight_events
    head = headline(result.judged_episodes, fe, clock)
    lines = [f"verdict   {safe(head.text, 300)}"]
    if fe is None:
        return lines
    if not fe.events:
        lines.append("events    none (loss of control, control saturation, attitude tracking, log end)")
        return lines
    first = True
    for kind in ("loss_of_control", "control_saturation", "attitude_tracking", "log_ends_in_flight"):
        evs = list(fe.of_kind(kind))
        if not evs:
            continue
        fails = [e for e in evs if e.severity == "fail"]
        warns = [e for e in evs if e.severity != "fail"]
        shown = (fails + warns)[:_MAX_LISTED]
        shown.sort(key=lambda e: e.start_s)
        label = "events    " if first else "          "
        first = False
        count = f"{len(evs)}" + (f" ({len(fails)} fail, {len(warns)} warn)" if fails and warns else "")
        lines.append(f"{label}{kind.replace('_', ' ')}: {count}")
        for e in shown:
            lines.append(
                f"            {clock.span(e.start_s, e.end_s)}  {e.severity}  {safe(clock.text(e.sentence), 300)}"
            )
        if len(evs) > len(shown):
            lines.append(
                f"            ... {len(evs) - len(shown)} more (the JSON flight_events lists all)"
            )
    return lines
