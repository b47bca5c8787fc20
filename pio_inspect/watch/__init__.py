"""Live PIO warning from a MAVLink link: ``pio-inspect watch``.

The parts, each with one job: :mod:`.connection` (connection strings, sockets, serial ports),
:mod:`.replay` (a log played as a link), :mod:`.frames` (framing, checksums, decoding),
:mod:`.vehicle` (the vehicle's samples on the stream clock), :mod:`.early` (the early-warning rule), :mod:`.live` (the offline detector on a
sliding window, and the onset / update / end decisions), :mod:`.events` (what is reported),
:mod:`.session` (the loop and the link events), :mod:`.view` (the terminal view). See docs/watch.md.
"""

from __future__ import annotations

from .connection import Connection, Link, open_link, parse_connection
from .early import EarlyRule, early_episodes
from .errors import WatchError
from .events import EVENT_KINDS, WatchEvent
from .frames import Frame, FrameCounts, FrameSplitter, decode, x25
from .live import FlightEventHook, LiveConfig, LiveDetector, LiveEpisode
from .replay import ReplayLink, tlog_entries
from .session import WatchOptions, WatchSession
from .vehicle import StreamCounts, VehicleStream

__all__ = [
    "EVENT_KINDS",
    "Connection",
    "EarlyRule",
    "FlightEventHook",
    "Frame",
    "FrameCounts",
    "FrameSplitter",
    "Link",
    "LiveConfig",
    "LiveDetector",
    "LiveEpisode",
    "ReplayLink",
    "StreamCounts",
    "VehicleStream",
    "WatchError",
    "WatchEvent",
    "WatchOptions",
    "WatchSession",
    "decode",
    "early_episodes",
    "open_link",
    "parse_connection",
    "tlog_entries",
    "x25",
]
