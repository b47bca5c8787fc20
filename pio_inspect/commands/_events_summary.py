"""The verdict and the flight events of the ``analyse`` summary (most serious first)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from . import _output

if TYPE_CHECKING:
    from ..analysis import AnalysisResult
    from ..clock import Clock

__all__ = ["verdict_lines"]

#: The kinds, most serious first (:data:`pio_inspect.events.EVENT_KINDS`, kept here so that this
#: module imports nothing heavy at its top).
_KINDS = ("loss_of_control", "control_saturation", "attitude_tracking", "log_ends_in_flight")
#: Events of one kind listed one a line at most; the rest are counted.
_MAX_LISTED = 8


def verdict_lines(result: AnalysisResult, clock: Clock) -> list[str]:
    """``verdict`` (one sentence) and ``events`` (one line each, the kind's most serious first)."""
    from ..events.headline import analysis_headline

    safe = _output.terminal_safe
    fe = result.flight_events
    unexamined = result.flight_events_not_examined
    missing = unexamined[0][1] if fe is None and unexamined else ""
    head = analysis_headline(result, clock)
    lines = [f"verdict   {safe(head.text, 300)}"]
    skipped = {k for k, _ in unexamined}
    looked = [k.replace("_", " ") for k in _KINDS if k not in skipped]
    why = "; ".join(f"{k.replace('_', ' ')} ({w})" for k, w in unexamined)
    if fe is None or not fe.events:
        if not looked and fe is None:
            lines.append(f"events    not examined: {safe(missing, 300)}")
        elif not looked:
            lines.append(f"events    not examined: {safe(why, 400)}")
        elif unexamined:
            lines.append(f"events    none found ({', '.join(looked)}); not examined: {safe(why, 400)}")
        else:
            lines.append(f"events    none ({', '.join(looked)})")
        return lines
    assert fe is not None
    first = True
    for kind in _KINDS:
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
    if unexamined:
        lines.append(f"          not examined: {safe(why, 400)}")
    return lines
