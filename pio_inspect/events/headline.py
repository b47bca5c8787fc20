"""The verdict's one line, most serious first: a loss of control outranks a PIO."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

from ..clock import Clock
from ..detect import Episode
from ..detect.modes import mode_qualifier
from .departure import follow_window_s
from .find import FlightEvents
from .model import EVENT_KINDS, EventsConfig

if TYPE_CHECKING:
    from ..analysis import AnalysisResult

__all__ = ["Headline", "analysis_headline", "events_not_examined", "headline", "oscillation_name"]


@dataclass(frozen=True)
class Headline:
    """What happened, for the top of the text and the report.

    Attributes
    ----------
    level
        ``"danger"`` (control lost, or a PIO), ``"warn"`` (saturation, tracking failures, a log
        ending in flight, an oscillation in a mode where the pilot may not be in the loop, or
        something not examined) or ``"ok"``.
    text
        One sentence, times shown on ``clock``.
    """

    level: Literal["danger", "warn", "ok"]
    text: str


def oscillation_name(episode: Episode, axis: str) -> str:
    """``"PIO"``, or ``"oscillation in LOITER (an autopilot mode: not necessarily
    pilot-induced)"`` where the episode's mode puts the pilot out of the attitude loop or is not
    known to the tool (:func:`pio_inspect.detect.modes.mode_qualifier`)."""
    q = mode_qualifier(episode.mode, axis)
    return f"oscillation in {q}" if q else "PIO"


def events_not_examined(events: FlightEvents | None, missing: str = "") -> str:
    """Why no flight event could be looked for at all (``""`` when at least one kind was).

    ``events`` None: the search did not run, and ``missing`` says why (where known); else every
    kind is in :attr:`FlightEvents.not_examined`: its one reason, or "the log lacks the signals
    they need" where the kinds lack different ones (the events line lists them).
    """
    if events is None:
        return missing or "the analysis did not search for them"
    if events.events or {k for k, _ in events.not_examined} != set(EVENT_KINDS):
        return ""
    why = {w for _, w in events.not_examined}
    return f"the log has {why.pop()}" if len(why) == 1 else "the log lacks the signals they need"


def _loc_cause(episodes: Sequence[Episode], loc_start_s: float, config: EventsConfig) -> Episode | None:
    """The episode a loss of control at ``loc_start_s`` follows (it starts inside the episode, or
    within :func:`follow_window_s` after its end), or None."""
    before = [
        e
        for e in episodes
        if e.start_s < loc_start_s <= e.end_s + follow_window_s(e.frequency_rad_s, config)
    ]
    return max(before, key=lambda e: e.start_s) if before else None


def headline(
    episodes: Sequence[Episode] | None,
    events: FlightEvents | None,
    clock: Clock,
    *,
    axis: str = "pitch",
    events_missing: str = "",
    config: EventsConfig | None = None,
) -> Headline:
    """The verdict: loss of control first; a PIO it follows is named with it.

    ``"PIO at 1.35 rad/s from 102.8 s; control lost at 105.6 s"`` when the loss of control
    starts inside a PIO episode or within its follow-up (:func:`follow_window_s`); an earlier
    episode further away is named after it, separately (``"control lost at 227.6 s, not
    recovered; earlier and apart from it, ..."``), never as its cause. An episode in a mode where
    the stick does not command the attitude is an "oscillation in LOITER (an autopilot mode:
    not necessarily pilot-induced)", not a PIO (:func:`oscillation_name`). ``episodes`` None:
    the detection could not run, so the verdict says the PIO was not judged, never "no PIO".
    Where no kind of flight event could be examined (``events`` None, or every kind in its
    ``not_examined``), the verdict says "flight events not examined" and why
    (``events_missing`` where ``events`` is None), never "no flight event".

    Parameters
    ----------
    axis
        The episodes' axis (``"pitch"`` or ``"roll"``), for the mode's meaning.
    config
        The flight events' thresholds (the follow-up window); the defaults when None.
    """
    cfg = config or EventsConfig()
    judged = episodes is not None
    episodes = episodes or ()
    loc = events.loss_of_control if events is not None else None
    if loc is not None:
        lost = f"control lost at {clock.at(loc.start_s)}"
        ended = "" if loc.evidence.get("recovered") else ", not recovered"
        cause = _loc_cause(episodes, loc.start_s, cfg)
        if cause is not None:
            return Headline(
                "danger",
                f"{oscillation_name(cause, axis)} at {cause.frequency_rad_s:.2f} rad/s from "
                f"{clock.at(cause.start_s)}; {lost}{ended}",
            )
        earlier = [e for e in episodes if e.start_s < loc.start_s]
        if earlier:
            first = min(earlier, key=lambda e: e.start_s)
            gap_s = loc.start_s - first.end_s
            return Headline(
                "danger",
                f"{lost}{ended}; earlier and apart from it ({gap_s:.0f} s before), "
                f"{oscillation_name(first, axis)} at {first.frequency_rad_s:.2f} rad/s from "
                f"{clock.at(first.start_s)}",
            )
        return Headline("danger", f"{lost}{ended}")
    unexamined = events_not_examined(events, events_missing)
    tail = f"; flight events not examined: {unexamined}" if unexamined else ""
    if episodes:
        in_loop = [e for e in episodes if not mode_qualifier(e.mode, axis)]
        if in_loop:
            big = max(in_loop, key=lambda e: e.amplitude_deg)
            n = len(in_loop)
            others = len(episodes) - n
            also = (
                f"; also {others} oscillation{'s' if others != 1 else ''} in a mode where the "
                "pilot may not be in the loop"
                if others
                else ""
            )
            return Headline(
                "danger",
                f"{n} PIO episode{'s' if n != 1 else ''}; the largest {big.amplitude_deg:.1f} deg at "
                f"{big.frequency_rad_s:.2f} rad/s from {clock.at(big.start_s)}{also}{tail}",
            )
        big = max(episodes, key=lambda e: e.amplitude_deg)
        n = len(episodes)
        count = f"{n} oscillation episodes, none a PIO for certain; the largest " if n > 1 else ""
        return Headline(
            "warn",
            f"{count}{oscillation_name(big, axis)}: {big.amplitude_deg:.1f} deg at "
            f"{big.frequency_rad_s:.2f} rad/s from {clock.at(big.start_s)}{tail}",
        )
    pio = "no PIO" if judged else "PIO not judged (the detection could not run)"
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
    if unexamined:
        return Headline("warn", f"{pio}{tail}")
    if events is not None and events.not_examined:
        names = ", ".join(k.replace("_", " ") for k, _ in events.not_examined)
        return Headline(
            "warn" if not judged else "ok",
            f"{pio}; no flight event found ({names} not examined)",
        )
    if not judged:
        return Headline("warn", f"{pio}; no flight event")
    return Headline("ok", "no PIO and no flight event")


def analysis_headline(result: AnalysisResult, clock: Clock) -> Headline:
    """:func:`headline` of an analysis: the one verdict the text, the report and the JSON's
    readers share (its judged episodes, flight events, axis, and why events were not searched)."""
    missing = ""
    if result.flight_events is None and result.flight_events_not_examined:
        missing = result.flight_events_not_examined[0][1]
    return headline(
        result.judged_episodes, result.flight_events, clock, axis=result.axis, events_missing=missing
    )
