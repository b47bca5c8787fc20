"""``log_ends_in_flight``: the log stops while the vehicle is still airborne."""

from __future__ import annotations

import numpy as np

from parsers import LogRecord
from parsers.record import FloatArray

from .model import EventsConfig, FlightEvent
from .runs import BoolArray, step_at

__all__ = ["log_ends_in_flight"]


def log_ends_in_flight(
    record: LogRecord,
    flying_t: FloatArray,
    flying: BoolArray,
    config: EventsConfig,
    evidence_known: list[str],
) -> FlightEvent | None:
    """The event when the vehicle is flying through the last ``end_window_s`` of the log.

    ``evidence_known`` names the states the log held (armed, landed, motors); with none of them
    nothing says the vehicle was airborne, so no event is made.
    """
    if flying_t.size == 0 or not evidence_known:
        return None
    end = float(flying_t[-1])
    tail = flying_t >= end - config.end_window_s
    if not bool(np.all(flying[tail])):
        return None
    ev: dict[str, float | int | str | bool | list[str] | list[float] | None] = {
        "last_sample_s": round(end, 3),
        "window_s": config.end_window_s,
        "states_used": list(evidence_known),
    }
    for name in ("armed", "landed"):
        sig = record.signals.get(name)
        if sig is not None and sig.samples:
            ev[f"{name}_at_end"] = bool(step_at(sig, np.asarray([end]))[0] > 0.5)
    motors = [record.signals[k] for k in sorted(record.signals) if k.startswith("motor_")]
    if motors:
        ev["motors_at_end"] = [round(float(m.values[-1]), 1) for m in motors]
    return FlightEvent(
        "log_ends_in_flight",
        max(end - config.end_window_s, 0.0),
        end,
        "fail",
        "the log ends while the vehicle is still flying (armed, motors running, no landing)",
        ev,
    )
