"""The verdict's one line, most serious first: a loss of control outranks a PIO."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

from ..clock import Clock
from ..detect import Episode
from .find import FlightEvents

__all__ = ["Headline", "headline"]


@dataclass(frozen=True)
class Headline:
    """What happened, for the top of the text and the report.

    Attributes
    ----------
    level
        ``"danger"`` (control lost, or a PIO), ``"warn"`` (saturation, tracking failures, a log
        ending in flight) or ``"ok"``.
    text
        One sentence, times shown on ``clock``.
    """

    level: Literal["danger", "warn", "ok"]
    text: str


def headline(episodes: Sequence[Episode] | None, events: FlightEvents | None, clock: Clock) -> Headline:
    """The verdict: loss of control first; a PIO before it is named with it.

    ``"PIO at 1.35 rad/s from 102.8 s; control lost at 227.6 s"`` when a PIO episode starts
    before the loss of control, ``"control lost at ..."`` alone otherwise (a PIO after it is
    part of the departure, not a cause shown here). ``episodes`` None: the detection could not
    run (no stick, too short a log), so the verdict says the PIO was not judged, never "no PIO".
    """
    judged = episodes is not None
    episodes = episodes or ()
    loc = events.loss_of_control if events is not None else None
    first = min(episodes, key=lambda e: e.start_s) if episodes else None
    if loc is not None:
        lost = f"control lost at {clock.at(loc.start_s)}"
        ended = "" if loc.evidence.get("recovered") else ", not recovered"
        if first is not None and first.start_s < loc.start_s:
            return Headline(
                "danger",
                f"PIO at {first.frequency_rad_s:.2f} rad/s from {clock.at(first.start_s)}; {lost}{ended}",
            )
        return Headline("danger", f"{lost}{ended}")
    if episodes:
        big = max(episodes, key=lambda e: e.amplitude_deg)
        n = len(episodes)
        return Headline(
            "danger",
            f"{n} PIO episode{'s' if n != 1 else ''}; the largest {big.amplitude_deg:.1f} deg at "
            f"{big.frequency_rad_s:.2f} rad/s from {clock.at(big.start_s)}",
        )
    if events is not None and events.events:
        kinds = {e.kind for e in events.events}
        parts = []
        if "log_ends_in_flight" in kinds:
            parts.append("the log ends in flight")
        if "control_saturation" in kinds:
            parts.append(f"{len(events.of_kind('control_saturation'))} control saturation stretch(es)")
        fails = [e for e in events.of_kind("attitude_tracking") if e.severity == "fail"]
        if fails:
            parts.append(f"{len(fails)} attitude tracking failure(s)")
        if parts:
            return Headline("warn", ("no PIO; " if judged else "PIO not judged; ") + ", ".join(parts))
    if not judged:
        return Headline("warn", "PIO not judged (the detection could not run); no flight event")
    return Headline("ok", "no PIO and no flight event")
