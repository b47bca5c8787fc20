"""All flight events of one record, most serious first (see docs/events.md)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from parsers import LogRecord, TimedText, TimeMark, timed

from ..identify.saturation import SaturationReport
from .departure import (
    RateEnvelope,
    divergence_departures,
    merge_departures,
    rate_departures,
    rate_envelope,
)
from .ending import log_ends_in_flight
from .model import EVENT_KINDS, EventKind, EventsConfig, FlightEvent
from .runs import gaps
from .saturation import motor_clipping, motors_clipping_between, rate_output_pinned, surface_rate_limit
from .state import flying_mask, motor_limits, motor_signals
from .tracking import AttitudeLoop, attitude_loop, loss_of_control, tracking_events

if TYPE_CHECKING:
    from ..detect import Episode

__all__ = ["FlightEvents", "angle_limit", "find_flight_events"]


@dataclass(frozen=True)
class FlightEvents:
    """The events of one record and what the search could not examine.

    Attributes
    ----------
    events
        In order of :data:`~pio_inspect.events.model.EVENT_KINDS`, then time.
    notes
        Signals the log lacks, defaults used, damage left out (a :class:`~parsers.TimedText`
        where a note names times).
    angle_max_rad
        The attitude limit used. [rad]
    angle_max_source
        ``"ANGLE_MAX"`` (or the parameter used), or the default's name.
    rate_envelope
        The body-rate envelope used (None when the log has no body rates).
    not_examined
        ``(kind, what the log lacks)`` of each kind of :data:`~pio_inspect.events.model.EVENT_KINDS`
        that no check could examine on this log (``"no attitude"``), in that order: a kind
        listed here was not looked for, so its absence from ``events`` says nothing.
    """

    events: tuple[FlightEvent, ...]
    notes: tuple[str | TimedText, ...]
    angle_max_rad: float
    angle_max_source: str
    rate_envelope: RateEnvelope | None = None
    not_examined: tuple[tuple[EventKind, str], ...] = ()

    def of_kind(self, kind: str) -> tuple[FlightEvent, ...]:
        return tuple(e for e in self.events if e.kind == kind)

    @property
    def loss_of_control(self) -> FlightEvent | None:
        loc = self.of_kind("loss_of_control")
        return loc[0] if loc else None

    def within(self, start_s: float | None, end_s: float | None) -> FlightEvents:
        """The events inside an analysis window: those wholly outside left out, those across an
        edge clipped to it (their evidence keeps the whole span as ``clipped_from_s``), with a
        note saying how many. The events are found on the whole log first, so a clipped event's
        thresholds and its start (for a loss of control, the moment control was lost) are those
        of the whole flight.

        Parameters
        ----------
        start_s, end_s
            The window; None for the log's own start or end. [s]
        """
        if start_s is None and end_s is None:
            return self
        lo = -math.inf if start_s is None else start_s
        hi = math.inf if end_s is None else end_s
        kept: list[FlightEvent] = []
        left_out = clipped = 0
        for e in self.events:
            if e.end_s < lo or e.start_s > hi:
                left_out += 1
                continue
            if e.start_s < lo or e.end_s > hi:
                clipped += 1
                ev = dict(e.evidence)
                ev["clipped_from_s"] = [round(e.start_s, 3), round(e.end_s, 3)]
                text = timed(
                    e.sentence,
                    " (clipped to the analysis window; the whole event spans ",
                    TimeMark(e.start_s, e.end_s),
                    ")",
                )
                e = replace(
                    e,
                    start_s=max(e.start_s, lo),
                    end_s=min(e.end_s, hi),
                    text=str(text),
                    evidence=ev,
                    timed=text,
                )
            kept.append(e)
        notes = list(self.notes)
        if left_out or clipped:
            a = "the start" if start_s is None else TimeMark(lo)
            b = "the end" if end_s is None else TimeMark(hi)
            notes.append(
                timed(
                    f"{left_out} flight event(s) outside the analysis window ",
                    a,
                    " to ",
                    b,
                    f" left out, {clipped} clipped to it (--start/--end; without them the events "
                    "cover the whole log).",
                )
            )
        return replace(self, events=tuple(kept), notes=tuple(notes))


def angle_limit(record: LogRecord, config: EventsConfig) -> tuple[float, str]:
    """The vehicle's attitude limit: ArduPilot ANGLE_MAX (centidegrees), PX4 MPC_TILTMAX_AIR
    (degrees), else the stated default. [rad]"""
    p = record.parameters
    v = p.get("ANGLE_MAX")
    if v is not None and math.isfinite(v) and 0 < v <= 9000:
        return math.radians(v / 100.0), f"ANGLE_MAX {v:g} cdeg"
    v = p.get("MPC_TILTMAX_AIR")
    if v is not None and math.isfinite(v) and 0 < v <= 90:
        return math.radians(v), f"MPC_TILTMAX_AIR {v:g} deg"
    d = math.degrees(config.angle_max_default_rad)
    return config.angle_max_default_rad, f"default {d:g} deg (the log has no ANGLE_MAX)"


def find_flight_events(
    record: LogRecord,
    *,
    config: EventsConfig | None = None,
    surface: SaturationReport | None = None,
    episodes: Sequence[Episode] | None = None,
    axis: str = "pitch",
) -> FlightEvents:
    """Loss of control, control saturation, attitude tracking and a log that ends in flight.

    Parameters
    ----------
    record
        The log (its damaged samples were already left out by the reader, and counted there; a
        gap they leave longer than ``config.max_gap_s`` ends any stretch at it).
    config
        Thresholds; the documented defaults when None.
    surface
        The rate-saturation analysis of the axis's control surface, where one was made.
    episodes
        The PIO detector's episodes on ``axis`` (``"pitch"`` or ``"roll"``), for a departure
        the detector can no longer follow; None when no detection was run (that trigger is then
        not examined, and a note says so).

    Returns
    -------
    FlightEvents
        Never raises on a record that lacks signals: notes say what was not examined.
    """
    cfg = config or EventsConfig()
    notes: list[str] = []
    angle_max, angle_src = angle_limit(record, cfg)
    if angle_src.startswith("default"):
        notes.append(f"attitude limit: {angle_src}.")
    motors = motor_signals(record)
    limits = motor_limits(record, motors)
    if not motors:
        notes.append("control saturation: the log has no motor outputs; motor clipping not examined.")
    pitch = record.signals.get("pitch")
    flying_t = pitch.time_s if pitch is not None else (motors[0].time_s if motors else np.zeros(0))
    flying = flying_mask(record, flying_t, cfg, motors, limits, notes)
    known = [n for n in ("armed", "landed") if n in record.signals] + (["motors"] if motors else [])
    events: list[FlightEvent] = []
    departures: list[FlightEvent] = []
    loop = attitude_loop(record, notes)
    if loop is not None:
        broken = gaps(loop.time_s, cfg.max_gap_s)
        n_gaps = int(np.count_nonzero(broken))
        if n_gaps:
            notes.append(
                f"{n_gaps} gap(s) longer than {cfg.max_gap_s:g} s in the attitude (missing or "
                "damaged samples the reader left out): no event spans them."
            )
        departures += loss_of_control(loop, flying, broken, cfg, angle_max, angle_src)
        if loop.desired_kind == "target":
            notes.append(
                "attitude tracking: not examined, the log has a tracking task's target but no "
                "autopilot's desired attitude (a pilot's tracking error is the PIO analysis's "
                "business, not an autopilot's failure)."
            )
        for e in tracking_events(loop, flying, broken, cfg) if loop.desired_kind == "desired" else []:
            clipping = motors_clipping_between(motors, limits, cfg, e.start_s, e.end_s)
            if clipping:
                ev = dict(e.evidence)
                ev["motors_clipping"] = clipping
                e = FlightEvent(e.kind, e.start_s, e.end_s, e.severity, e.text, ev)
            events.append(e)
    envelope: RateEnvelope | None = None
    has_rates = any(n in record.signals for n in ("pitch_rate", "roll_rate"))
    if has_rates and record.format in ("rosbag1", "rosbag2", "mcap") and "armed" not in record.signals:
        notes.append(
            "loss of control: rates beyond the vehicle's envelope not examined, the ROS log has no "
            "armed state (a sensor's recording, not necessarily a flight)."
        )
    elif has_rates:
        envelope = rate_envelope(record, cfg)
        if envelope.default:
            notes.append(f"rate envelope: {envelope.source}.")
        departures += rate_departures(record, flying_t, flying, cfg, envelope)
    else:
        notes.append(
            "loss of control: the log has no body rates; rates beyond the vehicle's envelope not "
            "examined."
        )
    if episodes is None:
        notes.append(
            "loss of control: no PIO detection was given, so a departure the detector can no "
            "longer follow was not examined."
        )
    else:
        departures += divergence_departures(record, episodes, axis, flying_t, flying, cfg, angle_max)
    events += merge_departures(departures)
    events += motor_clipping(motors, limits, flying_t, flying, cfg)
    events += rate_output_pinned(record, flying_t, flying, cfg)
    events += surface_rate_limit(surface, flying_t, flying, cfg)
    end = log_ends_in_flight(record, flying_t, flying, cfg, known)
    if end is not None:
        events.append(end)
    order = {k: i for i, k in enumerate(EVENT_KINDS)}
    events.sort(key=lambda e: (order[e.kind], e.start_s))
    unexamined = _not_examined(
        record, loop, envelope is not None, episodes, axis, bool(motors), surface, known
    )
    return FlightEvents(tuple(events), tuple(notes), angle_max, angle_src, envelope, unexamined)


def _not_examined(
    record: LogRecord,
    loop: AttitudeLoop | None,
    rates_examined: bool,
    episodes: Sequence[Episode] | None,
    axis: str,
    has_motors: bool,
    surface: SaturationReport | None,
    known: Sequence[str],
) -> tuple[tuple[EventKind, str], ...]:
    """The kinds no check could look for, each with what the log lacks (the checks that ran
    decide it: :func:`find_flight_events`)."""
    attitude = record.signals.get("pitch")
    no_attitude = "no attitude" if attitude is None or attitude.samples < 2 else "no desired attitude"
    out: list[tuple[EventKind, str]] = []
    divergence = episodes is not None and axis in record.signals
    if loop is None and not rates_examined and not divergence:
        out.append(("loss_of_control", f"{no_attitude}, no body rates, no PIO detection"))
    if loop is None:
        out.append(("attitude_tracking", no_attitude))
    elif loop.desired_kind != "desired":
        out.append(("attitude_tracking", "a tracking target, not an autopilot's desired attitude"))
    rate_out = any(n in record.signals for n in ("pitch_rate_out", "roll_rate_out"))
    # the surface's rate-saturation analysis ran (a rate limit found or not)
    surface_judged = surface is not None
    if not has_motors and not rate_out and not surface_judged:
        out.append(("control_saturation", "no motor, rate controller or control surface signal"))
    if not known:
        out.append(("log_ends_in_flight", "no armed, landed or motor state"))
    return tuple(sorted(out, key=lambda kw: EVENT_KINDS.index(kw[0])))
