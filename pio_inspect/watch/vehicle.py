"""From checked frames to the vehicle's samples: system id, clock, stick calibration, ordering.

:class:`VehicleStream` follows one vehicle, chosen as the file reader chooses it: ``system_id``
when given, else the first system that sends ATTITUDE (other systems' frames, a ground station or
a second vehicle, are counted and ignored). Its samples are laid on the *stream clock*: the
vehicle's own ``time_boot_ms`` counted from its first ATTITUDE, which is the time axis the offline
analysis of the recorded tlog uses; a vehicle clock that steps back by more than a second (a
reboot) continues the stream clock from where it was. Within each stream (attitude, stick) a
sample that is not later than the previous one (a late or duplicated frame) is dropped and
counted.

The surface command is SERVO_OUTPUT_RAW ``servoN_raw`` (port 0) of the servo whose SERVOn_FUNCTION
is the elevator (19) or the aileron (4), normalised with its SERVOn_ calibration, for the flight
events; its 32-bit microsecond clock is unwrapped against the attitude's.

For the flight events, as the tlog reader names them: the other axis's attitude and both body
rates (ATTITUDE ``pitchspeed`` / ``rollspeed`` as ``pitch_rate`` / ``roll_rate``, from the first
frame where either is not exactly zero: Betaflight sends zeros, it does not report its rates), ``pitch_desired`` / ``roll_desired`` [rad]
from ATTITUDE_TARGET's quaternion (time_boot_ms), ``motor_<n>`` [us] from SERVO_OUTPUT_RAW (port
0) of the servos whose SERVOn_FUNCTION is a motor (33-40), and ``landed`` (1 on the ground, 0 in
the air) from EXTENDED_SYS_STATE ``landed_state`` (at the newest attitude's time; an unknown
state is skipped).

A HEARTBEAT from MAV_AUTOPILOT_INVALID (a companion computer, a camera, or a replayed log whose
mode is not known) keeps the link alive but names no mode and no arming state, as the file reader
reads it.

The stick is RC_CHANNELS ``chanN_raw`` (RC_CHANNELS_RAW port 0 until an RC_CHANNELS arrives) with
``N`` from RCMAP_PITCH / RCMAP_ROLL, kept as raw PWM: the window is normalised when it is analysed,
with the RCn_MIN / TRIM / MAX / REVERSED parameters received so far (PARAM_VALUE), by
:func:`parsers.mapping.normalise_pwm`, the file reader's own rule. Until a channel's parameters
arrive, it takes the defaults :func:`parsers.mapping.ardupilot_channels` gives for the autopilot
named in the vehicle's HEARTBEAT: ArduPilot's 1100 / 1500 / 1900 us, or MAVLink's 1000 / 1500 /
2000 us for another autopilot (Betaflight, PX4).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from parsers import Event
from parsers._mavlink_dialect import dialect, message_name, mode_name
from parsers.mapping import ArduPilotChannels, ardupilot_channels, motor_channels, normalise_pwm
from parsers.px4_ulog import quaternion_to_pitch_roll
from parsers.record import FloatArray

from .frames import Frame, decode, watched_ids
from .mapped import LiveMap, MappedSource

__all__ = ["EXTRA_SOURCES", "StreamCounts", "VehicleStream", "extra_source"]

_STEP_BACK_MS = 1000.0
_RC_UNUSED = 65535
_GCS_TYPE = 6
_AUTOPILOT_INVALID = 8  # MAV_AUTOPILOT_INVALID: not a flight controller
_MODE_CHANGES_KEPT = 256
_ARMED_FLAG = 128  # MAV_MODE_FLAG_SAFETY_ARMED
_LANDED_ON_GROUND = 1  # MAV_LANDED_STATE_ON_GROUND

#: Unit and source of each extra series (:meth:`VehicleStream.take_extra`), by name prefix.
EXTRA_SOURCES: dict[str, tuple[str, str]] = {
    "pitch_desired": ("rad", "ATTITUDE_TARGET.q"),
    "roll_desired": ("rad", "ATTITUDE_TARGET.q"),
    "motor_": ("us", "SERVO_OUTPUT_RAW"),
    "landed": ("1", "EXTENDED_SYS_STATE.landed_state"),
    "roll": ("rad", "ATTITUDE.roll"),
    "pitch": ("rad", "ATTITUDE.pitch"),
    "pitch_rate": ("rad/s", "ATTITUDE.pitchspeed"),
    "roll_rate": ("rad/s", "ATTITUDE.rollspeed"),
}


def extra_source(name: str) -> tuple[str, str]:
    """Unit and source of an extra series (``motor_<n>`` by its prefix)."""
    return EXTRA_SOURCES["motor_"] if name.startswith("motor_") else EXTRA_SOURCES[name]


@dataclass
class StreamCounts:
    """Running tallies of the vehicle stream (not frozen).

    Attributes
    ----------
    messages
        Frames per message name from the vehicle.
    other_systems
        Frames from other system ids, per id.
    late_or_duplicate
        Samples dropped because they were not later than the previous one of their stream.
    clock_resets
        Times the vehicle clock stepped back by more than a second.
    """

    messages: dict[str, int] = field(default_factory=dict)
    other_systems: dict[int, int] = field(default_factory=dict)
    late_or_duplicate: int = 0
    clock_resets: int = 0


class VehicleStream:
    """One vehicle's attitude and stick samples out of a frame stream (see module docstring).

    Parameters
    ----------
    axis
        ``"pitch"`` or ``"roll"``.
    system_id
        The vehicle's system id, or None to take the first system sending ATTITUDE (or the
        mapped attitude's message).
    mapping
        A ``--map`` file's entries for the axis (:mod:`.mapped`), or None.
    """

    def __init__(
        self, axis: str = "pitch", system_id: int | None = None, mapping: LiveMap | None = None
    ) -> None:
        if axis not in ("pitch", "roll"):
            raise ValueError(f"axis must be 'pitch' or 'roll', got {axis!r}")
        self.axis = axis
        self.system_id = system_id
        self.mapping = mapping
        #: Message id -> the mapped sources read from it.
        self._mapped: dict[int, list[MappedSource]] = {}
        mav = dialect()
        for src in (
            (m for m in (mapping.stick, mapping.attitude, mapping.surface) if m) if mapping else ()
        ):
            msgid = int(getattr(mav, f"MAVLINK_MSG_ID_{src.message}"))
            self._mapped.setdefault(msgid, []).append(src)
        self._att_message = mapping.attitude.message if mapping and mapping.attitude else "ATTITUDE"
        self.counts = StreamCounts()
        self.params: dict[str, float] = {}
        self._params_by_sys: dict[int, dict[str, float]] = {}
        self.channels: ArduPilotChannels = ardupilot_channels({})
        #: The vehicle's HEARTBEAT ``autopilot`` (MAV_AUTOPILOT), None until one arrives.
        self.autopilot: int | None = None
        self._motors: dict[int, int] = {}
        self.mode: str | None = None
        self.heartbeat_count = 0
        self.origin_ms: float | None = None
        self.last_time_s = math.nan
        self._offset_s = 0.0
        self._last_att_ms = math.nan
        self._last_att_t = -math.inf
        self._last_stick_t = -math.inf
        self._have_rc_channels = False
        self._unwrap = 0.0
        self._last_att_raw = math.nan
        self._rates_sent = False
        self._ids = watched_ids()
        self.attitude: list[tuple[float, float]] = []
        self.stick_pwm: list[tuple[float, float]] = []
        self.surface_pwm: list[tuple[float, float]] = []
        self._last_surface_t = -math.inf
        self._last_servo_t = -math.inf
        #: Stick samples taken so far.
        self.stick_samples = 0
        self._target_q: list[tuple[float, tuple[float, float, float, float]]] = []
        self._last_target_t = -math.inf
        self._extra: dict[str, list[tuple[float, float]]] = {}
        self.statustext: list[tuple[float, str]] = []
        #: (stream time [s], 1.0 armed / 0.0 disarmed) at each change of HEARTBEAT's armed flag.
        self.arm_changes: list[tuple[float, float]] = []
        #: The latest mode changes (as the file reader's ``mode`` events), at most a few hundred.
        self.mode_changes: list[Event] = []
        #: Frames per "MESSAGE from system N" before the vehicle is known.
        self.pre_vehicle: dict[str, int] = {}

    def take(
        self,
    ) -> tuple[list[tuple[float, float]], list[tuple[float, float]], list[tuple[float, float]]]:
        """The (time [s], value) samples since the last call: attitude [rad], stick PWM [us] and
        the axis's surface command PWM [us] (SERVO_OUTPUT_RAW, where its servo is known)."""
        att, stick, surf = self.attitude, self.stick_pwm, self.surface_pwm
        self.attitude, self.stick_pwm, self.surface_pwm = [], [], []
        return att, stick, surf

    def take_extra(self) -> dict[str, list[tuple[float, float]]]:
        """The flight-event series since the last call, by name (see module docstring)."""
        out, self._extra = self._extra, {}
        if self._target_q:
            t = [tq[0] for tq in self._target_q]
            q = np.asarray([tq[1] for tq in self._target_q], dtype=np.float64)
            self._target_q = []
            norm = np.linalg.norm(q, axis=1)
            ok = np.isfinite(norm) & (np.abs(norm - 1.0) < 0.1)
            if ok.any():
                pitch, roll = quaternion_to_pitch_roll(q[ok])
                times = [ti for ti, k in zip(t, ok, strict=True) if k]
                out["pitch_desired"] = list(zip(times, pitch.tolist(), strict=True))
                out["roll_desired"] = list(zip(times, roll.tolist(), strict=True))
        return out

    @property
    def stick_source(self) -> str:
        """Where the stick is read (for the window's signal)."""
        if self.mapping and self.mapping.stick:
            return self.mapping.stick.source
        rc = self._channel()
        return f"RC_CHANNELS.chan{rc}_raw"

    @property
    def stick_unit(self) -> str:
        """The stick's unit after :meth:`normalise` (``"1"``, or an angle's SI unit)."""
        return self.mapping.stick.unit() if self.mapping and self.mapping.stick else "1"

    @property
    def surface_unit(self) -> str:
        """The surface command's unit after :meth:`normalise_surface`."""
        return self.mapping.surface.unit() if self.mapping and self.mapping.surface else "1"

    @property
    def surface_source(self) -> str | None:
        """Where the surface command is read, or None where it is not known."""
        if self.mapping and self.mapping.surface:
            return self.mapping.surface.source
        servo = self.surface_servo()
        return None if servo is None else f"SERVO_OUTPUT_RAW.servo{servo}_raw"

    def normalise_surface(self, pwm_us: FloatArray) -> FloatArray:
        """Surface command PWM to [-1, 1] with the servo's calibration received so far."""
        if self.mapping and self.mapping.surface:
            return self.mapping.surface.convert(pwm_us, self.channels)
        servo = self.surface_servo()
        if servo is None:
            return np.full(np.shape(pwm_us), np.nan)
        out = normalise_pwm(np.asarray(pwm_us, dtype=float), self.channels.servo_range(servo))
        out[np.asarray(pwm_us) == _RC_UNUSED] = np.nan
        return out

    def surface_servo(self) -> int | None:
        """The servo output of the axis's surface (SERVOn_FUNCTION 19 / 4), or None."""
        return self.channels.elevator_servo if self.axis == "pitch" else self.channels.aileron_servo

    def normalise(self, pwm_us: FloatArray) -> FloatArray:
        """Stick PWM to [-1, 1] with the calibration received so far (0 becomes NaN); a mapped
        stick by its map entry's rule."""
        if self.mapping and self.mapping.stick:
            return self.mapping.stick.convert(pwm_us, self.channels)
        rc = self.channels.pitch_rc if self.axis == "pitch" else self.channels.roll_rc
        out = normalise_pwm(np.asarray(pwm_us, dtype=float), self.channels.rc_range(rc))
        out[np.asarray(pwm_us) == _RC_UNUSED] = np.nan
        return out

    def _channel(self) -> int:
        return self.channels.pitch_rc if self.axis == "pitch" else self.channels.roll_rc

    def handle(self, frame: Frame) -> None:
        """Take one checked frame."""
        name = self._ids.get(frame.msgid)
        mapped = self._mapped.get(frame.msgid)
        if mapped and name is None:
            name = mapped[0].message
        if self.system_id is None and name == self._att_message:
            self.system_id = frame.sysid
            self.params = self._params_by_sys.get(frame.sysid, {})
            self._recalibrate()
        if name == "PARAM_VALUE":
            fields = decode(frame)
            if fields is not None:
                key = bytes(fields["param_id"]).split(b"\0", 1)[0].decode("ascii", "replace")
                store = self._params_by_sys.setdefault(frame.sysid, {})
                store[key] = float(fields["param_value"])
                if frame.sysid == self.system_id and (key.startswith("RC") or key.startswith("SERVO")):
                    self.params = store
                    self._recalibrate()
        if self.system_id is None:
            label = f"{name or message_name(frame.msgid)} from system {frame.sysid}"
            self.pre_vehicle[label] = self.pre_vehicle.get(label, 0) + 1
            return
        if frame.sysid != self.system_id:
            if mapped and self._addressed(frame):
                self._read_mapped(frame, mapped)  # e.g. the ground station's MANUAL_CONTROL
                return
            self.counts.other_systems[frame.sysid] = self.counts.other_systems.get(frame.sysid, 0) + 1
            return
        label = name or message_name(frame.msgid)
        self.counts.messages[label] = self.counts.messages.get(label, 0) + 1
        if mapped:
            self._read_mapped(frame, mapped)
        if name == self._att_message:
            self._attitude(frame)
        if name in ("RC_CHANNELS", "RC_CHANNELS_RAW"):
            if not (self.mapping and self.mapping.stick):
                self._rc(frame, name)
        elif name == "SERVO_OUTPUT_RAW":
            self._servo(frame)
        elif name == "HEARTBEAT":
            self._heartbeat(frame)
        elif name == "ATTITUDE_TARGET":
            self._target(frame)
        elif name == "EXTENDED_SYS_STATE":
            fields = decode(frame)
            if fields is not None and fields["landed_state"] != 0 and math.isfinite(self.last_time_s):
                landed = 1.0 if fields["landed_state"] == _LANDED_ON_GROUND else 0.0
                self._add("landed", self.last_time_s, landed)
        elif name == "STATUSTEXT":
            fields = decode(frame)
            if fields is not None:
                raw = bytes(fields["text"]).split(b"\0", 1)[0]
                self.statustext.append((self.last_time_s, raw.decode("utf-8", "replace")))
                del self.statustext[:-_MODE_CHANGES_KEPT]

    def _recalibrate(self) -> None:
        """Stick and servo calibration from the parameters and the autopilot known so far."""
        self.channels = ardupilot_channels(self.params, self.autopilot)
        self._motors = motor_channels(self.params)

    def _addressed(self, frame: Frame) -> bool:
        """A frame from another system addressed to the vehicle (``target`` / ``target_system``)."""
        fields = decode(frame)
        if fields is None:
            return False
        target = fields.get("target", fields.get("target_system"))
        return target is not None and int(target) == self.system_id

    def _read_mapped(self, frame: Frame, sources: list[MappedSource]) -> None:
        """Samples of the mapped stick and surface (the mapped attitude is :meth:`_attitude`'s)."""
        fields = decode(frame)
        if fields is None or self.origin_ms is None:
            return
        for src in sources:
            if src.canonical == self.axis:
                continue
            value = float(fields[src.field])
            if src.time_field == "time_boot_ms":
                t = self._clock(float(fields["time_boot_ms"]))
            elif src.time_field == "time_usec":
                t = self._usec_clock(float(fields["time_usec"]))
            else:
                t = self.last_time_s
            if not math.isfinite(t):
                continue
            if src.canonical.startswith("stick_"):
                if not t > self._last_stick_t:
                    self.counts.late_or_duplicate += 1
                    continue
                self._last_stick_t = t
                self.stick_pwm.append((t, value))
                self.stick_samples += 1
            else:
                if not t > self._last_surface_t:
                    self.counts.late_or_duplicate += 1
                    continue
                self._last_surface_t = t
                self.surface_pwm.append((t, value))

    def _clock(self, ms: float) -> float:
        return (ms - (self.origin_ms or 0.0)) / 1000.0 + self._offset_s

    def _attitude(self, frame: Frame) -> None:
        fields = decode(frame)
        if fields is None:
            return
        ms = float(fields["time_boot_ms"])
        if self.origin_ms is None:
            self.origin_ms = ms
        elif ms < self._last_att_ms - _STEP_BACK_MS:
            self.counts.clock_resets += 1
            self._offset_s = self._last_att_t + 0.02
            self.origin_ms = ms
            self._last_stick_t = -math.inf if self._last_stick_t < self._offset_s else self._last_stick_t
        t = self._clock(ms)
        if not t > self._last_att_t:
            self.counts.late_or_duplicate += 1
            return
        self._last_att_ms = ms
        self._last_att_t = t
        self.last_time_s = t
        src = self.mapping.attitude if self.mapping else None
        if src is None:
            other = "roll" if self.axis == "pitch" else "pitch"
            # for the flight events: both axes' attitude and body rates
            self._add(other, t, float(fields[other]))
            rates = float(fields["pitchspeed"]), float(fields["rollspeed"])
            # a sender that does not measure the body rates sends exact zeros (Betaflight):
            # no rate series until one is not
            self._rates_sent = self._rates_sent or rates != (0.0, 0.0)
            if self._rates_sent:
                self._add("pitch_rate", t, rates[0])
                self._add("roll_rate", t, rates[1])
            raw = float(fields[self.axis])
        else:
            raw = float(src.convert(np.array([float(fields[src.field])]), self.channels)[0])
        if not math.isfinite(raw):
            return
        if math.isfinite(self._last_att_raw):
            jump = raw - self._last_att_raw
            if jump > math.pi:
                self._unwrap -= 2.0 * math.pi
            elif jump < -math.pi:
                self._unwrap += 2.0 * math.pi
        self._last_att_raw = raw
        self.attitude.append((t, raw + self._unwrap))

    def _rc(self, frame: Frame, name: str) -> None:
        if name == "RC_CHANNELS":
            self._have_rc_channels = True
        elif self._have_rc_channels:
            return
        fields = decode(frame)
        if fields is None or self.origin_ms is None:
            return
        if name == "RC_CHANNELS_RAW" and fields.get("port", 0) != 0:
            return
        ch = self._channel()
        key = f"chan{ch}_raw"
        if key not in fields:
            return
        t = self._clock(float(fields["time_boot_ms"]))
        if not t > self._last_stick_t:
            self.counts.late_or_duplicate += 1
            return
        self._last_stick_t = t
        self.stick_pwm.append((t, float(fields[key])))
        self.stick_samples += 1

    def _add(self, name: str, t: float, value: float) -> None:
        series = self._extra.setdefault(name, [])
        if series and not t > series[-1][0]:
            return
        series.append((t, value))

    def _target(self, frame: Frame) -> None:
        fields = decode(frame)
        if fields is None or self.origin_ms is None:
            return
        t = self._clock(float(fields["time_boot_ms"]))
        if not t > self._last_target_t:
            self.counts.late_or_duplicate += 1
            return
        self._last_target_t = t
        self._target_q.append((t, tuple(float(x) for x in fields["q"])))  # type: ignore[arg-type]

    def _usec_clock(self, usec: float) -> float:
        """A microsecond time on the stream clock; SERVO_OUTPUT_RAW's is a 32-bit counter,
        unwrapped against the attitude's millisecond clock (a 64-bit one is unchanged). [s]"""
        wraps = (
            round((self._last_att_ms * 1000.0 - usec) / 2.0**32)
            if math.isfinite(self._last_att_ms)
            else 0
        )
        return self._clock((usec + wraps * 2.0**32) / 1000.0)

    def _servo(self, frame: Frame) -> None:
        if self.origin_ms is None or not math.isfinite(self._last_att_ms):
            return
        fields = decode(frame)
        if fields is None or fields.get("port", 0) != 0:
            return
        t = self._usec_clock(float(fields["time_usec"]))
        if not t > self._last_servo_t:
            self.counts.late_or_duplicate += 1
            return
        self._last_servo_t = t
        servo = self.surface_servo()
        mapped = self.mapping is not None and self.mapping.surface is not None
        if servo is not None and not mapped and f"servo{servo}_raw" in fields:
            self.surface_pwm.append((t, float(fields[f"servo{servo}_raw"])))
        for n, ch in self._motors.items():
            raw = fields.get(f"servo{ch}_raw")
            if raw is not None:
                value = math.nan if raw in (0, _RC_UNUSED) else float(raw)
                self._add(f"motor_{n}", t, value)

    def _heartbeat(self, frame: Frame) -> None:
        fields = decode(frame)
        if fields is None or fields["type"] == _GCS_TYPE:
            return
        self.heartbeat_count += 1
        autopilot = int(fields["autopilot"])
        if autopilot == _AUTOPILOT_INVALID:
            return  # not a flight controller's: no mode, no arming (as the file reader reads it)
        if autopilot != self.autopilot:
            self.autopilot = autopilot
            self._recalibrate()
        armed = 1.0 if int(fields["base_mode"]) & _ARMED_FLAG else 0.0
        if not self.arm_changes or self.arm_changes[-1][1] != armed:
            t_arm = self.last_time_s if math.isfinite(self.last_time_s) else 0.0
            self.arm_changes.append((t_arm, armed))
            del self.arm_changes[:-_MODE_CHANGES_KEPT]
        before = self.mode
        try:
            self.mode = mode_name(
                int(fields["type"]),
                int(fields["autopilot"]),
                int(fields["base_mode"]),
                int(fields["custom_mode"]),
            )
        except (KeyError, ValueError):
            self.mode = None
        if self.mode is not None and self.mode != before:
            t = self.last_time_s if math.isfinite(self.last_time_s) else 0.0
            self.mode_changes.append(Event(t, "mode", self.mode, "HEARTBEAT.custom_mode"))
            del self.mode_changes[:-_MODE_CHANGES_KEPT]
