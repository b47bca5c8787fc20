"""The bridge to the flight-event analysis (:mod:`pio_inspect.events`), where it is installed.

:func:`flight_event_hook` returns a :class:`~.live.FlightEventHook` that runs the offline finder
(``pio_inspect.events.find_flight_events``) on the data the watcher keeps, with the live
rate-saturation report and the confirmed PIO episodes, and keeps the kinds that make sense live
(:data:`LIVE_KINDS`: the data kept always "ends in flight"), or None when :mod:`pio_inspect.events`
is not part of this installation (the watcher then emits no ``flight_event``).
"""

from __future__ import annotations

import importlib
import importlib.util
from collections.abc import Mapping, Sequence

from parsers import LogRecord

from ..detect import Episode
from ..identify.saturation import SaturationReport
from .live import FlightEventHook

__all__ = ["LIVE_KINDS", "flight_event_hook"]

#: The flight-event kinds the watcher reports.
LIVE_KINDS: tuple[str, ...] = ("loss_of_control", "control_saturation", "attitude_tracking")


def flight_event_hook(axis: str) -> FlightEventHook | None:
    """The flight-event finder for ``axis``, or None without :mod:`pio_inspect.events`."""
    if importlib.util.find_spec("pio_inspect.events") is None:
        return None
    events = importlib.import_module("pio_inspect.events")
    find = getattr(events, "find_flight_events", None)
    if find is None:
        return None

    def hook(
        window: LogRecord,
        now_s: float,
        surface: SaturationReport | None = None,
        episodes: Sequence[Episode] = (),
    ) -> Sequence[Mapping[str, object]]:
        found = find(window, surface=surface, episodes=list(episodes), axis=axis)
        return [e.to_dict() for e in found.events if e.kind in LIVE_KINDS]

    return hook
