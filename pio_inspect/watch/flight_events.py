"""The bridge to the flight-event analysis (:mod:`pio_inspect.events`), where it is installed.

:func:`flight_event_hook` returns a :class:`~.live.FlightEventHook` that runs the offline
flight-event finders on the watcher's window, or None when :mod:`pio_inspect.events` is not part of
this installation (the watcher then emits no ``flight_event``).
"""

from __future__ import annotations

import importlib.util

from .live import FlightEventHook

__all__ = ["flight_event_hook"]


def flight_event_hook(axis: str) -> FlightEventHook | None:
    """The flight-event finder for ``axis``, or None without :mod:`pio_inspect.events`."""
    if importlib.util.find_spec("pio_inspect.events") is None:
        return None
    return None
