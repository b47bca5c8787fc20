"""Channel mapping: which log field is which canonical signal.

Two sources, in order of precedence:

1. A ``--map`` TOML file written by the user (:func:`load_channel_map`)::

       [signals.stick_pitch]
       source = "RC_CHANNELS.chan2_raw"     # MESSAGE.field, or a CSV column
       pwm = [1100, 1500, 1900]             # min, trim, max: PWM normalised to [-1, 1]
       reversed = false
       [signals.pitch]
       source = "ATT.Pitch"
       unit = "deg"                         # deg | rad | deg/s | rad/s | 1 (airspeed: m/s | kt | ft/s)
       scale = 1.0                          # multiplies the value after the unit conversion

2. ArduPilot's own parameters (:func:`ardupilot_channels`): ``RCMAP_PITCH`` / ``RCMAP_ROLL`` pick the
   stick channels (defaults 2 and 1), ``RCn_MIN/TRIM/MAX/REVERSED`` normalise them, and
   ``SERVOn_FUNCTION`` (``RCn_FUNCTION`` on firmware before 2017) finds the elevator (19) and aileron
   (4) outputs. A stick channel without ``RCn_`` parameters is normalised with ArduPilot's defaults
   (1100 / 1500 / 1900 us), or, where the vehicle's HEARTBEAT names another autopilot (PX4,
   Betaflight's generic one), with MAVLink's own scale for RC channels (1000 us 0 %, 2000 us
   100 %, :data:`MAVLINK_STICK_PWM`).

PWM is normalised piecewise about trim: ``(pwm - trim) / (max - trim)`` above trim and
``(pwm - trim) / (trim - min)`` below, clipped to [-1, 1], negated when reversed. A PWM of 0 means
"no signal" (a receiver that lost the link or a disarmed output) and becomes NaN.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from .errors import MappingError
from .record import CANONICAL_SIGNALS, MAX_MOTORS, FloatArray

__all__ = [
    "AILERON_FUNCTION",
    "ELEVATOR_FUNCTION",
    "MAVLINK_STICK_PWM",
    "ArduPilotChannels",
    "ChannelMap",
    "PwmRange",
    "SignalMap",
    "ardupilot_channels",
    "load_channel_map",
    "motor_channels",
    "normalise_pwm",
    "unit_factor",
]

ELEVATOR_FUNCTION = 19
AILERON_FUNCTION = 4
_DEFAULT_PWM = (1100.0, 1500.0, 1900.0)
_AUTOPILOT_ARDUPILOT = 3  # MAV_AUTOPILOT_ARDUPILOTMEGA

UnitName = Literal["deg", "rad", "deg/s", "rad/s", "1", "m/s", "kt", "ft/s"]
_UNIT_FACTORS: dict[str, tuple[float, str]] = {
    "deg": (math.pi / 180.0, "rad"),
    "rad": (1.0, "rad"),
    "deg/s": (math.pi / 180.0, "rad/s"),
    "rad/s": (1.0, "rad/s"),
    "1": (1.0, "1"),
    "m/s": (1.0, "m/s"),
    "kt": (1852.0 / 3600.0, "m/s"),
    "ft/s": (0.3048, "m/s"),
}


def unit_factor(unit: str) -> tuple[float, str]:
    """Factor from ``unit`` to SI and the SI unit's name (``"deg"`` -> ``(pi/180, "rad")``)."""
    try:
        return _UNIT_FACTORS[unit]
    except KeyError:
        raise ValueError(f"unknown unit {unit!r}; expected one of {sorted(_UNIT_FACTORS)}") from None


@dataclass(frozen=True)
class PwmRange:
    """An RC or servo channel's calibration. [us]"""

    min_us: float = _DEFAULT_PWM[0]
    trim_us: float = _DEFAULT_PWM[1]
    max_us: float = _DEFAULT_PWM[2]
    reversed: bool = False


#: MAVLink's scale for an RC channel (RC_CHANNELS: 1000 us is 0 %, 2000 us 100 %), centred at
#: 1500 us: the stick's calibration where no RCn_ parameter gives one and the autopilot is not
#: ArduPilot (whose defaults are 1100 / 1500 / 1900 us).
MAVLINK_STICK_PWM = PwmRange(1000.0, 1500.0, 2000.0)


def normalise_pwm(pwm_us: FloatArray, cal: PwmRange) -> FloatArray:
    """PWM pulse widths [us] to [-1, 1] about trim; 0 (no signal) becomes NaN."""
    pwm = np.asarray(pwm_us, dtype=np.float64)
    up = max(cal.max_us - cal.trim_us, 1.0)
    down = max(cal.trim_us - cal.min_us, 1.0)
    d = pwm - cal.trim_us
    out = np.where(d >= 0, d / up, d / down)
    out = np.clip(out, -1.0, 1.0)
    if cal.reversed:
        out = -out
    out[pwm <= 0] = np.nan
    return out


@dataclass(frozen=True)
class SignalMap:
    """How one canonical signal is read: ``source`` is ``MESSAGE.field`` (or a CSV column)."""

    source: str
    unit: str = "1"
    scale: float = 1.0
    pwm: PwmRange | None = None


@dataclass(frozen=True)
class ChannelMap:
    """A user's mapping of log fields to canonical signals (overrides any default)."""

    signals: dict[str, SignalMap] = field(default_factory=dict)
    path: str = ""

    @property
    def angles_given(self) -> frozenset[str]:
        """Canonical signals the map gives in an angle unit (``rad`` or ``deg``): the user's word."""
        return frozenset(n for n, sm in self.signals.items() if sm.unit in ("rad", "deg"))


_SIGNAL_KEYS = {"source", "unit", "scale", "pwm", "reversed"}


def load_channel_map(path: str | Path) -> ChannelMap:
    """Read a ``--map`` TOML file; unknown tables or keys are errors, never ignored."""
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError as exc:
        raise MappingError(p, "the mapping file does not exist.") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise MappingError(p, f"the mapping file cannot be read ({exc}).") from exc
    except tomllib.TOMLDecodeError as exc:
        raise MappingError(p, f"the mapping file is not valid TOML: {exc}.") from exc
    unknown = set(data) - {"signals"}
    if unknown:
        raise MappingError(p, f"unknown table(s) {sorted(unknown)}; only [signals.NAME] is allowed.")
    signals: dict[str, SignalMap] = {}
    for name, spec in dict(data.get("signals", {})).items():
        where = f"[signals.{name}]"
        if name not in CANONICAL_SIGNALS:
            raise MappingError(
                p,
                f"{where}: {name!r} is not a canonical signal; use one of {sorted(CANONICAL_SIGNALS)}.",
            )
        if not isinstance(spec, dict):
            raise MappingError(p, f"{where} must be a table with at least 'source'.")
        bad = set(spec) - _SIGNAL_KEYS
        if bad:
            raise MappingError(
                p, f"{where}: unknown key(s) {sorted(bad)}; allowed: {sorted(_SIGNAL_KEYS)}."
            )
        source = spec.get("source")
        if not isinstance(source, str) or not source:
            raise MappingError(p, f"{where}: 'source' must be a non-empty string such as 'ATT.Pitch'.")
        unit = spec.get("unit", "1")
        if not isinstance(unit, str) or unit not in _UNIT_FACTORS:
            raise MappingError(p, f"{where}: unit {unit!r} is not one of {sorted(_UNIT_FACTORS)}.")
        scale = spec.get("scale", 1.0)
        if isinstance(scale, bool) or not isinstance(scale, int | float) or not math.isfinite(scale):
            raise MappingError(p, f"{where}: 'scale' must be a finite number, got {scale!r}.")
        pwm: PwmRange | None = None
        if "pwm" in spec or "reversed" in spec:
            raw = spec.get("pwm", list(_DEFAULT_PWM))
            if (
                not isinstance(raw, list)
                or len(raw) != 3
                or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in raw)
                or not raw[0] < raw[1] < raw[2]
            ):
                raise MappingError(
                    p,
                    f"{where}: 'pwm' must be [min, trim, max] with min < trim < max, got {raw!r}.",
                )
            rev = spec.get("reversed", False)
            if not isinstance(rev, bool):
                raise MappingError(p, f"{where}: 'reversed' must be true or false, got {rev!r}.")
            pwm = PwmRange(float(raw[0]), float(raw[1]), float(raw[2]), rev)
        signals[name] = SignalMap(source=source, unit=unit, scale=float(scale), pwm=pwm)
    return ChannelMap(signals=signals, path=str(p))


@dataclass(frozen=True)
class ArduPilotChannels:
    """Stick and surface channels of an ArduPilot vehicle, from its parameters.

    Attributes
    ----------
    pitch_rc, roll_rc
        1-based RC input channels of the pitch and roll sticks.
    elevator_servo, aileron_servo
        1-based servo outputs driving the elevator and aileron, or None (copters, unknown).
    rc
        Calibration per RC input channel.
    servo
        Calibration per servo output.
    notes
        What was assumed for lack of parameters.
    rc_default
        Calibration of an RC channel without parameters: ArduPilot's defaults, or MAVLink's
        scale (:data:`MAVLINK_STICK_PWM`) for another autopilot.
    """

    pitch_rc: int = 2
    roll_rc: int = 1
    elevator_servo: int | None = None
    aileron_servo: int | None = None
    rc: dict[int, PwmRange] = field(default_factory=dict)
    servo: dict[int, PwmRange] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    rc_default: PwmRange = field(default_factory=PwmRange)

    def rc_range(self, channel: int) -> PwmRange:
        """The calibration of RC input ``channel`` (:attr:`rc_default` without parameters)."""
        return self.rc.get(channel, self.rc_default)

    def servo_range(self, channel: int) -> PwmRange:
        return self.servo.get(channel, PwmRange())


def _cal(params: dict[str, float], prefix: str) -> PwmRange | None:
    keys = (f"{prefix}_MIN", f"{prefix}_TRIM", f"{prefix}_MAX")
    if not all(k in params for k in keys):
        return None
    lo, trim, hi = (float(params[k]) for k in keys)
    if not lo < hi or not lo <= trim <= hi:
        return None
    if trim in (lo, hi):
        # A throttle-like channel trimmed at one end: normalise about the middle instead.
        trim = 0.5 * (lo + hi)
    rev_key = f"{prefix}_REVERSED" if f"{prefix}_REVERSED" in params else f"{prefix}_REV"
    rev = params.get(rev_key, 0.0)
    # Old firmware: RCn_REV = -1 means reversed; newer: RCn_REVERSED = 1.
    reversed_ = rev == 1.0 if rev_key.endswith("REVERSED") else rev == -1.0
    return PwmRange(lo, trim, hi, reversed_)


def ardupilot_channels(params: dict[str, float], autopilot: int | None = None) -> ArduPilotChannels:
    """Work out stick and surface channels from ArduPilot parameters (see module docstring).

    Parameters
    ----------
    params
        The parameters received (name -> value).
    autopilot
        The vehicle's HEARTBEAT ``autopilot`` (MAV_AUTOPILOT), or None where it is not known: an
        autopilot other than ArduPilot (3) gets MAVLink's RC scale for channels without ``RCn_``
        parameters, ArduPilot or an unknown one ArduPilot's defaults.
    """
    notes: list[str] = []
    rc_default = PwmRange()
    if autopilot is not None and autopilot != _AUTOPILOT_ARDUPILOT:
        rc_default = MAVLINK_STICK_PWM

    def rcmap(key: str, default: int) -> int:
        v = params.get(key)
        if v is None or not 1 <= v <= 16:
            notes.append(f"{key} not in the log; assumed RC channel {default}.")
            return default
        return int(v)

    pitch_rc = rcmap("RCMAP_PITCH", 2)
    roll_rc = rcmap("RCMAP_ROLL", 1)
    rc: dict[int, PwmRange] = {}
    servo: dict[int, PwmRange] = {}
    elevator: int | None = None
    aileron: int | None = None
    for n in range(1, 17):
        c = _cal(params, f"RC{n}")
        if c is not None:
            rc[n] = c
        s = _cal(params, f"SERVO{n}")
        if s is not None:
            servo[n] = s
        elif c is not None:
            servo[n] = c  # firmware before 2017 calibrated outputs with the RCn_ parameters
        fn = params.get(f"SERVO{n}_FUNCTION", params.get(f"RC{n}_FUNCTION"))
        if fn == ELEVATOR_FUNCTION and elevator is None:
            elevator = n
        if fn == AILERON_FUNCTION and aileron is None:
            aileron = n
    return ArduPilotChannels(
        pitch_rc=pitch_rc,
        roll_rc=roll_rc,
        elevator_servo=elevator,
        aileron_servo=aileron,
        rc=rc,
        servo=servo,
        notes=tuple(notes),
        rc_default=rc_default,
    )


#: SERVOn_FUNCTION of motor 1 minus one: motor n is function 32 + n (33 ... 40).
MOTOR_FUNCTION_0 = 32
#: Motors of a Copter frame named in its ``Frame: ...`` message (firmware before SERVOn_FUNCTION).
FRAME_MOTORS = {"QUAD": 4, "HEXA": 6, "Y6": 6, "OCTA": 8, "OCTA_QUAD": 8, "TRI": 3}


def motor_channels(params: dict[str, float], frame: str = "") -> dict[int, int]:
    """Motor number -> output channel (1-based) of an ArduPilot vehicle.

    ``SERVOn_FUNCTION`` (``RCn_FUNCTION`` before 2017) 33 ... 40 where the log has it; else, for a
    Copter whose ``Frame: QUAD`` message is given as ``frame``, motor n on output n (what that
    firmware did); else none.
    """
    out: dict[int, int] = {}
    for key, value in params.items():
        for prefix in ("SERVO", "RC"):
            if key.startswith(prefix) and key.endswith("_FUNCTION"):
                ch = key[len(prefix) : -len("_FUNCTION")]
                motor = int(value) - MOTOR_FUNCTION_0
                if ch.isdigit() and 1 <= motor <= MAX_MOTORS:
                    out.setdefault(motor, int(ch))
    if out:
        return dict(sorted(out.items()))
    words = frame.split()
    n = FRAME_MOTORS.get(words[0].upper(), 0) if words else 0
    return {m: m for m in range(1, n + 1)}
