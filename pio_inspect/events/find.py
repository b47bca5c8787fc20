"""All flight events of one record, most serious first (see docs/events.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from parsers import LogRecord

from ..identify.saturation import SaturationReport
from .ending import log_ends_in_flight
from .model import EVENT_KINDS, EventsConfig, FlightEvent
from .runs import gaps
from .saturation import motor_clipping, motors_clipping_between, rate_output_pinned, surface_rate_limit
from .state import flying_mask, motor_limits, motor_signals
from .tracking import attitude_loop, loss_of_control, tracking_events

__all__ = ["FlightEvents", "angle_limit", "find_flight_events"]


@dataclass(frozen=True)
class FlightEvents:
    """The events of one record and what the search could not examine.

    Attributes
    ----------
    events
        In order of :data:`~pio_inspect.events.model.EVENT_KINDS`, then time.
    notes
        Signals the log lacks, defaults used, damage left out.
    angle_max_rad
        The attitude limit used. [rad]
    angle_max_source
        ``"ANGLE_MAX"`` (or the parameter used), or the default's name.
    """

    events: tuple[FlightEvent, ...]
    notes: tuple[str, ...]
    angle_max_rad: float
    angle_max_source: str

    def of_kind(self, kind: str) -> tuple[FlightEvent, ...]:
        return tuple(e for e in self.events if e.kind == kind)

    @property
    def loss_of_control(self) -> FlightEvent | None:
        loc = self.of_kind("loss_of_control")
        return loc[0] if loc else None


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
    loop = attitude_loop(record, notes)
    if loop is not None:
        broken = gaps(loop.time_s, cfg.max_gap_s)
        n_gaps = int(np.count_nonzero(broken))
        if n_gaps:
            notes.append(
                f"{n_gaps} gap(s) longer than {cfg.max_gap_s:g} s in the attitude (missing or "
                "damaged samples the reader left out): no event spans them."
            )
        events += loss_of_control(loop, flying, broken, cfg, angle_max, angle_src)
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
    events += motor_clipping(motors, limits, flying_t, flying, cfg)
    events += rate_output_pinned(record, flying_t, flying, cfg)
    events += surface_rate_limit(surface, flying_t, flying, cfg)
    end = log_ends_in_flight(record, flying_t, flying, cfg, known)
    if end is not None:
        events.append(end)
    order = {k: i for i, k in enumerate(EVENT_KINDS)}
    events.sort(key=lambda e: (order[e.kind], e.start_s))
    return FlightEvents(tuple(events), tuple(notes), angle_max, angle_src)
