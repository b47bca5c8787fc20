"""Writers that make logs from a known flight history: for the sample logs, tests and benchmarks.

A writer takes a :class:`FlightHistory` (canonical signals on one time grid, in SI) and writes a log
that the matching reader turns back into the same signals, so tests know the truth independently.
Each format's writer lives in its own module (``tlog``, ``dataflash``, ``csv``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..record import FloatArray

__all__ = ["FlightHistory"]


@dataclass(frozen=True)
class FlightHistory:
    """Canonical signals of one flight on a common time grid.

    Attributes
    ----------
    time_s
        Sample times from the start, uniformly spaced. [s]
    signals
        Canonical name -> values, each the length of ``time_s``: ``pitch``/``roll`` [rad],
        ``pitch_rate``/``roll_rate`` [rad/s], ``stick_pitch``/``stick_roll``, ``elevator_cmd``,
        ``elevator`` [normalised, -1..1], ``pitch_target`` [rad]; for the tlog writer also
        ``pitch_desired`` / ``roll_desired`` [rad] (ATTITUDE_TARGET), ``motor_<n>`` [us] (the
        motor's SERVO_OUTPUT_RAW output) and ``landed`` [1: on the ground, 0: in the air]
        (EXTENDED_SYS_STATE). Absent names are not written; NaN samples of the autopilot's series
        are not sent.
    start_time_unix_s
        Absolute time of the first sample (tlog timestamps). [s]
    parameters
        Parameters to write (PARAM_VALUE / PARM), e.g. ``RCMAP_PITCH``, ``SERVO2_FUNCTION``.
    texts
        (time [s], text) status messages to write (STATUSTEXT / MSG).
    modes
        (time [s], mode number) mode changes (HEARTBEAT custom_mode / MODE).
    vehicle_type
        The tlog HEARTBEAT's ``type`` (MAV_TYPE; 1: fixed wing).
    autopilot
        The tlog HEARTBEAT's ``autopilot`` (MAV_AUTOPILOT; 3: ArduPilot). 8 (MAV_AUTOPILOT_INVALID)
        is a HEARTBEAT that names neither a mode nor an arming state (both unknown).
    arming
        (time [s], armed) arming changes for the tlog HEARTBEAT's armed flag; empty: armed
        throughout.
    """

    time_s: FloatArray
    signals: dict[str, FloatArray]
    start_time_unix_s: float = 1_700_000_000.0
    parameters: dict[str, float] = field(default_factory=dict)
    texts: tuple[tuple[float, str], ...] = ()
    modes: tuple[tuple[float, int], ...] = ()
    vehicle_type: int = 1
    autopilot: int = 3
    arming: tuple[tuple[float, bool], ...] = ()

    def __post_init__(self) -> None:
        n = self.time_s.size
        for name, v in self.signals.items():
            if np.shape(v) != (n,):
                raise ValueError(f"signal {name!r} has shape {np.shape(v)}, expected ({n},)")
