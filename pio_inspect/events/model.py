"""The flight event and the thresholds that find them (see docs/events.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from parsers.timed_text import TimedText

__all__ = ["EVENT_KINDS", "EventKind", "EventsConfig", "FlightEvent", "Severity"]

EventKind = Literal["loss_of_control", "control_saturation", "attitude_tracking", "log_ends_in_flight"]
#: Most serious first: the order the verdict and the report list them in.
EVENT_KINDS: tuple[EventKind, ...] = (
    "loss_of_control",
    "control_saturation",
    "attitude_tracking",
    "log_ends_in_flight",
)
Severity = Literal["warn", "fail"]

Evidence = dict[str, float | int | str | bool | list[str] | list[float] | None]


@dataclass(frozen=True)
class FlightEvent:
    """One stretch of a flight a user should know about, with the evidence to check it.

    Attributes
    ----------
    kind
        One of :data:`EVENT_KINDS`.
    start_s, end_s
        On the record's time axis (seconds from t = 0). [s]
    severity
        ``"warn"`` or ``"fail"``.
    text
        One sentence for the user.
    evidence
        The numbers behind it (degrees and microseconds at this edge, named so), the signals
        used (``"series"``) and the thresholds applied.
    timed
        ``text`` with its times as data, where it names times (``text`` is then its sentence on
        t = 0); the text output and the report show it on the chosen clock. Not in the JSON.
    """

    kind: EventKind
    start_s: float
    end_s: float
    severity: Severity
    text: str
    evidence: Evidence = field(default_factory=dict)
    timed: TimedText | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        if self.timed is not None and self.text != str(self.timed):
            raise ValueError("a flight event's text must be its timed text on t = 0")

    @property
    def sentence(self) -> str | TimedText:
        """The text as a note for :meth:`pio_inspect.clock.Clock.text` (timed where it can be)."""
        return self.timed if self.timed is not None else self.text

    def to_dict(self) -> dict[str, object]:
        return {
            "kind": self.kind,
            "start_s": round(self.start_s, 3),
            "end_s": round(self.end_s, 3),
            "severity": self.severity,
            "text": self.text,
            "evidence": dict(self.evidence),
        }


@dataclass(frozen=True)
class EventsConfig:
    """Thresholds of the flight events (the defaults are the documented ones).

    Attributes
    ----------
    tracking_warn_rad, tracking_fail_rad
        Desired-minus-achieved attitude (the larger of pitch and roll) that makes an
        ``attitude_tracking`` warning or failure: 5 and 10 deg, dronekit-la's. [rad]
    tracking_min_s
        Shortest stretch beyond the warning threshold that counts (dronekit-la's 0.25 s). [s]
    departure_rad
        Tracking error of a loss of control (twice the failure threshold). [rad]
    departure_min_s
        How long the error must stay beyond ``departure_rad`` (a fast reversal of the command
        that the vehicle follows late is shorter). [s]
    angle_max_default_rad
        The attitude limit when the log has no ANGLE_MAX (ArduCopter's default, 30 deg). [rad]
    beyond_limit_margin_rad
        How far past the attitude limit the achieved attitude must go, with the command inside
        the limit, to be a loss of control (a vehicle overshoots a commanded limit by a few
        degrees in normal flying). [rad]
    rate_envelope_factor
        How many times the vehicle's rate envelope (the fastest body rate its controller would
        command, :func:`pio_inspect.events.departure.rate_envelope`) a pitch or roll rate must
        reach to be a loss of control: half as fast again, beyond a controller's overshoot. [-]
    rate_min_s
        How long the rate must stay beyond that (a landing's impact spike is shorter). [s]
    rate_envelope_default_rad_s
        The envelope when the log has no rate parameter (ArduCopter's ``ACRO_RP_RATE`` default,
        360 deg/s). [rad/s]
    divergence_follow_cycles, divergence_follow_min_s
        How long after an episode's end a departure still belongs to it: this many of its cycles,
        at least this long. [-], [s]
    motor_clip_fraction
        A motor within this share of its output range from the lower or upper limit clips. [-]
    rate_out_pinned
        A rate controller output at or beyond this fraction of its limit is pinned. [-]
    saturation_min_s
        Shortest stretch of clipping or pinned output that counts. [s]
    motors_running_fraction
        A motor more than this share of its range above a stopped motor's output is running
        (ArduCopter's armed idle spin, about 5 %, is not). [-]
    max_gap_s
        A gap between samples longer than this is missing data: no event bridges it. [s]
    end_window_s
        The stretch at the end of the log that decides ``log_ends_in_flight``. [s]
    """

    tracking_warn_rad: float = math.radians(5.0)
    tracking_fail_rad: float = math.radians(10.0)
    tracking_min_s: float = 0.25
    departure_rad: float = math.radians(20.0)
    departure_min_s: float = 0.5
    angle_max_default_rad: float = math.radians(30.0)
    beyond_limit_margin_rad: float = math.radians(15.0)
    rate_envelope_factor: float = 1.5
    rate_min_s: float = 0.25
    rate_envelope_default_rad_s: float = math.radians(360.0)
    divergence_follow_cycles: float = 2.0
    divergence_follow_min_s: float = 5.0
    motor_clip_fraction: float = 0.01
    rate_out_pinned: float = 0.99
    saturation_min_s: float = 0.25
    motors_running_fraction: float = 0.1
    max_gap_s: float = 0.5
    end_window_s: float = 1.0
