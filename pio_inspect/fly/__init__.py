"""Tracking sessions flown by the pilot model in a JSBSim aircraft (independent 6-DOF physics).

Entry points: :func:`fly` (one session from a :class:`SessionSpec`), :func:`open_aircraft` (load
and trim), :func:`list_aircraft`. ``jsbsim`` is an optional dependency
(``pip install 'pio-inspect[jsbsim]'``); without it these raise :class:`JSBSimMissingError`.
See docs/fly.md.
"""

from __future__ import annotations

from .engine import FlightCondition, OpenAircraft, SurfaceScale, list_aircraft, open_aircraft
from .errors import FlyError, JSBSimMissingError, TrimFailedError, UnknownAircraftError
from .session import FlownSession, SessionSpec, Stop, fly, fly_open

__all__ = [
    "FlightCondition",
    "FlownSession",
    "FlyError",
    "JSBSimMissingError",
    "OpenAircraft",
    "SessionSpec",
    "Stop",
    "SurfaceScale",
    "TrimFailedError",
    "UnknownAircraftError",
    "fly",
    "fly_open",
    "list_aircraft",
    "open_aircraft",
]
