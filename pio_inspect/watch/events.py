"""The watcher's events: what it decided, when (on the stream clock), with what evidence.

Every event is one JSON object a line in ``--json`` output::

    {"event": "pio_onset" | "pio_update" | "pio_end" | "flight_event" | "link" | "summary",
     "detected_at_s": <stream time of the decision [s]>, ...}

``detected_at_s`` and every ``*_s`` time in an event are on the stream clock (the vehicle's clock
counted from its first ATTITUDE: the time axis of the offline analysis of the recorded tlog).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

__all__ = ["EVENT_KINDS", "WatchEvent"]

EventKind = Literal["pio_onset", "pio_update", "pio_end", "flight_event", "link", "summary"]
#: The event kinds, in the order a session usually shows them.
EVENT_KINDS: tuple[EventKind, ...] = (
    "link",
    "pio_onset",
    "pio_update",
    "pio_end",
    "flight_event",
    "summary",
)


def _clean(value: object) -> object:
    if isinstance(value, float):
        return None if not math.isfinite(value) else round(value, 4)
    if isinstance(value, Mapping):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    return value


@dataclass(frozen=True)
class WatchEvent:
    """One decision of the watcher.

    Attributes
    ----------
    event
        The kind (:data:`EVENT_KINDS`).
    detected_at_s
        Stream time at which the decision was made; NaN before the first ATTITUDE. [s]
    data
        The kind's fields (see docs/watch.md), JSON-ready values (NaN becomes null).
    """

    event: EventKind
    detected_at_s: float
    data: Mapping[str, object] = field(default_factory=dict)

    def to_dict(self) -> dict[str, object]:
        out: dict[str, object] = {"event": self.event, "detected_at_s": _clean(self.detected_at_s)}
        out.update({str(k): _clean(v) for k, v in self.data.items()})
        return out
