"""Flight events: what happened to the vehicle, beside the PIO analysis (docs/events.md).

``loss_of_control`` (the achieved attitude leaves the commanded one far beyond any manoeuvre),
``control_saturation`` (motors clipping, the rate controller's output pinned, a surface at its
rate limit), ``attitude_tracking`` (the desired attitude not achieved, dronekit-la's 5/10 deg
for 0.25 s) and ``log_ends_in_flight``. Disarmed and on-ground stretches never count.
Entry point: :func:`find_flight_events`.
"""

from __future__ import annotations

from .find import FlightEvents, angle_limit, find_flight_events
from .model import EVENT_KINDS, EventKind, EventsConfig, FlightEvent

__all__ = [
    "EVENT_KINDS",
    "EventKind",
    "EventsConfig",
    "FlightEvent",
    "FlightEvents",
    "angle_limit",
    "find_flight_events",
]
