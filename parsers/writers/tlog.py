"""Write a MAVLink telemetry log (``.tlog``) of a known flight, with pymavlink's own encoders.

The vehicle (``system_id``) sends ATTITUDE on every sample of the history, RC_CHANNELS and
SERVO_OUTPUT_RAW on every ``rc_every``-th, HEARTBEAT at 1 Hz (type and autopilot from the history,
mode from ``history.modes``, armed flag from ``history.arming``), a PARAM_VALUE burst at the start
and STATUSTEXT at ``history.texts``. Where the history has them, ATTITUDE_TARGET carries
``pitch_desired`` / ``roll_desired`` on every sample, SERVO_OUTPUT_RAW the ``motor_<n>`` outputs on
the channels whose SERVOn_FUNCTION is that motor, and EXTENDED_SYS_STATE ``landed`` on every
``rc_every``-th sample (a NaN sample is not sent). A ground station (``gcs_id``)
sends its own HEARTBEAT and, with ``manual_control=True``, MANUAL_CONTROL addressed to the vehicle.
Stick and servo values become PWM through the inverse of :func:`parsers.mapping.normalise_pwm` with
the parameters written (so the reader recovers them to within one microsecond of PWM).

The helpers at the end make damaged copies for tests (truncation, bit flips, garbage, duplicates,
corrupted receive timestamps); they work on bytes.
"""

from __future__ import annotations

import struct
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._mavlink_dialect import dialect, spec_by_name
from ..mapping import PwmRange, ardupilot_channels, motor_channels
from . import FlightHistory

__all__ = [
    "DEFAULT_PARAMETERS",
    "corrupt_timestamp",
    "duplicate_entries",
    "entry_offsets",
    "flip_bit",
    "insert_bytes",
    "pwm_from_normalised",
    "write_tlog",
]

#: Parameters written unless the history gives its own: sticks on RC 2 / 1, elevator on servo 2,
#: aileron on servo 1, all calibrated 1100 / 1500 / 1900 us.
DEFAULT_PARAMETERS: dict[str, float] = {
    "RCMAP_PITCH": 2.0,
    "RCMAP_ROLL": 1.0,
    **{f"RC{n}_{k}": v for n in (1, 2) for k, v in (("MIN", 1100.0), ("TRIM", 1500.0), ("MAX", 1900.0))},
    **{
        f"SERVO{n}_{k}": v
        for n in (1, 2)
        for k, v in (("MIN", 1100.0), ("TRIM", 1500.0), ("MAX", 1900.0))
    },
    "SERVO1_FUNCTION": 4.0,
    "SERVO2_FUNCTION": 19.0,
}
_REBOOT_CLOCK_S = 2.0  # vehicle clock just after a simulated reboot [s]
_GCS, _INVALID = 6, 8
_CUSTOM_MODE_ENABLED, _ARMED = 1, 128
_ON_GROUND, _IN_AIR = 1, 2  # MAV_LANDED_STATE


def pwm_from_normalised(x: np.ndarray[Any, Any], cal: PwmRange) -> np.ndarray[Any, Any]:
    """Inverse of :func:`parsers.mapping.normalise_pwm`: [-1, 1] to whole microseconds; NaN to 0."""
    v = np.asarray(x, dtype=np.float64)
    if cal.reversed:
        v = -v
    pwm = np.where(
        v >= 0,
        cal.trim_us + v * (cal.max_us - cal.trim_us),
        cal.trim_us + v * (cal.trim_us - cal.min_us),
    )
    return np.where(np.isfinite(pwm), np.rint(pwm), 0.0).astype(np.int64)


class _Link:
    """One MAVLink sender (system, component) with its own sequence numbers."""

    def __init__(self, system: int, component: int, mavlink2: bool) -> None:
        self.mav = dialect().MAVLink(None, srcSystem=system, srcComponent=component)
        self.v1 = not mavlink2

    def pack(self, msg: Any) -> bytes:
        buf = bytes(msg.pack(self.mav, force_mavlink1=self.v1))
        self.mav.seq = (self.mav.seq + 1) % 256
        return buf


def _filler(name: str, boot_ms: int) -> Any:
    """A message of type ``name`` with non-zero filler values (so MAVLink 2 does not truncate it)."""
    cls = dialect().mavlink_map[spec_by_name(name).msgid]  # type: ignore[union-attr]
    args: list[Any] = []
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))
    for fname, ftype in zip(cls.fieldnames, cls.fieldtypes, strict=True):
        n = lengths[fname]
        if ftype == "char":
            args.append(b"x" * max(n, 1))
        elif fname == "time_boot_ms":
            args.append(boot_ms & 0xFFFFFFFF)
        elif fname == "time_usec":
            args.append(boot_ms * 1000)
        else:
            one: Any = 0.5 if ftype in ("float", "double") else 1
            args.append([one] * n if n else one)
    return cls(*args)


def write_tlog(
    path: str | Path,
    history: FlightHistory,
    *,
    mavlink2: bool = True,
    system_id: int = 1,
    component_id: int = 1,
    gcs_id: int | None = 255,
    rc_every: int = 2,
    boot_time_s: float = 10.0,
    reboots_s: Sequence[float] = (),
    manual_control: bool = False,
    rc_channels: bool = True,
    telemetry: Mapping[str, float] | None = None,
    default_parameters: bool = True,
    exact_heartbeats: bool = False,
    sent_at: Mapping[str, np.ndarray[Any, Any]] | None = None,
) -> None:
    """Write ``history`` as a tlog (see module docstring).

    Parameters
    ----------
    path
        Output file.
    history
        The flight: signals on a uniform grid, parameters, texts, modes.
    mavlink2
        MAVLink 2 frames (else MAVLink 1).
    system_id, component_id
        The vehicle's MAVLink address.
    gcs_id
        System id of a ground station whose traffic is interleaved, or None for none.
    rc_every
        RC_CHANNELS, SERVO_OUTPUT_RAW (and MANUAL_CONTROL) on every n-th sample.
    boot_time_s
        The vehicle clock at the first sample; above 4294.967 s SERVO_OUTPUT_RAW's 32-bit
        ``time_usec`` wraps during the flight. [s]
    reboots_s
        History times at which the vehicle reboots (its clock restarts near 2 s). [s]
    manual_control
        Also send MANUAL_CONTROL (x, y = stick * 1000) from the ground station.
    rc_channels
        Send RC_CHANNELS (False: a log whose only stick source is MANUAL_CONTROL).
    telemetry
        Extra message types and their rates, filled with placeholder values. [Hz]
    default_parameters
        Write :data:`DEFAULT_PARAMETERS` under the history's own parameters.
    exact_heartbeats
        Also send a HEARTBEAT at each mode and arming change (not only on the whole second), and
        before the first of ``history.modes`` send it from MAV_AUTOPILOT_INVALID, naming no mode
        (a log whose mode is not known from its start).
    sent_at
        Where given, the samples at which each of ATTITUDE, RC_CHANNELS, SERVO_OUTPUT_RAW,
        ATTITUDE_TARGET and EXTENDED_SYS_STATE is sent (a boolean mask over ``history.time_s``
        per message name; a message not named is not sent), instead of the fixed pattern;
        ``rc_every`` and ``manual_control`` are then not used. For a history whose signals keep
        their own sample times on a common, non-uniform grid (a replayed log).
    """
    mav = dialect()
    t = np.asarray(history.time_s, dtype=np.float64)
    params = {**(DEFAULT_PARAMETERS if default_parameters else {}), **history.parameters}
    ch = ardupilot_channels(params)
    reboots = sorted(float(r) for r in reboots_s)

    def clock_s(when: float) -> float:
        past = [r for r in reboots if r <= when]
        return _REBOOT_CLOCK_S + when - past[-1] if past else boot_time_s + when

    vehicle = _Link(system_id, component_id, mavlink2)
    gcs = _Link(gcs_id, 190, mavlink2) if gcs_id is not None else None
    out: list[tuple[float, int, bytes]] = []

    def emit(when: float, link: _Link, msg: Any) -> None:
        out.append((when, len(out), link.pack(msg)))

    sig = history.signals
    zeros = np.zeros_like(t)
    rc_pwm = {
        ch.pitch_rc: pwm_from_normalised(sig.get("stick_pitch", zeros), ch.rc_range(ch.pitch_rc)),
        ch.roll_rc: pwm_from_normalised(sig.get("stick_roll", zeros), ch.rc_range(ch.roll_rc)),
    }
    servo_pwm: dict[int, np.ndarray[Any, Any]] = {}
    if ch.elevator_servo is not None and "elevator_cmd" in sig:
        servo_pwm[ch.elevator_servo] = pwm_from_normalised(
            sig["elevator_cmd"], ch.servo_range(ch.elevator_servo)
        )
    if ch.aileron_servo is not None and "aileron_cmd" in sig:
        servo_pwm[ch.aileron_servo] = pwm_from_normalised(
            sig["aileron_cmd"], ch.servo_range(ch.aileron_servo)
        )
    for n, out_ch in motor_channels(params).items():
        motor = sig.get(f"motor_{n}")
        if motor is not None:
            servo_pwm[out_ch] = np.where(np.isfinite(motor), np.rint(motor), 0.0).astype(np.int64)
    target_q: np.ndarray[Any, Any] | None = None
    if "pitch_desired" in sig or "roll_desired" in sig:
        from scipy.spatial.transform import Rotation

        euler = np.column_stack([zeros, sig.get("pitch_desired", zeros), sig.get("roll_desired", zeros)])
        ok = np.isfinite(euler).all(axis=1)
        target_q = np.full((t.size, 4), np.nan)
        if ok.any():
            target_q[ok] = Rotation.from_euler("ZYX", euler[ok]).as_quat(scalar_first=True)
    landed = sig.get("landed")
    names = sorted(params)
    for index, name in enumerate(names):
        emit(
            -1e-3,
            vehicle,
            mav.MAVLink_param_value_message(name.encode()[:16], params[name], 9, len(names), index),
        )
    if sent_at is not None:
        never = np.zeros(t.size, dtype=bool)
        att_at, rc_at, servo_at, state_at = (
            np.asarray(sent_at.get(m, never), dtype=bool)
            for m in ("ATTITUDE", "RC_CHANNELS", "SERVO_OUTPUT_RAW", "EXTENDED_SYS_STATE")
        )
        target_at = np.asarray(sent_at.get("ATTITUDE_TARGET", never), dtype=bool)
    else:
        att_at = np.ones(t.size, dtype=bool)
        rc_at = servo_at = np.arange(t.size) % rc_every == 0
        state_at = rc_at & (np.isfinite(landed) if landed is not None else False)
        target_at = np.ones(t.size, dtype=bool)
    for i, when in enumerate(t.tolist()):
        boot = clock_s(when)
        boot_ms = round(boot * 1000.0)
        if att_at[i]:
            emit(
                when,
                vehicle,
                mav.MAVLink_attitude_message(
                    boot_ms,
                    float(sig.get("roll", zeros)[i]),
                    float(sig.get("pitch", zeros)[i]),
                    0.0,
                    float(sig.get("roll_rate", zeros)[i]),
                    float(sig.get("pitch_rate", zeros)[i]),
                    0.0,
                ),
            )
        if target_q is not None and target_at[i] and np.isfinite(target_q[i]).all():
            emit(
                when,
                vehicle,
                mav.MAVLink_attitude_target_message(
                    boot_ms, 7, target_q[i].tolist(), 0.0, 0.0, 0.0, 0.0
                ),
            )
        if state_at[i] and landed is not None:
            state = _ON_GROUND if landed[i] > 0.5 else _IN_AIR
            emit(when, vehicle, mav.MAVLink_extended_sys_state_message(0, state))
        if rc_at[i] and rc_channels:
            chans = [int(rc_pwm[n][i]) if n in rc_pwm else 1500 for n in range(1, 19)]
            emit(when, vehicle, mav.MAVLink_rc_channels_message(boot_ms, 16, *chans, 255))
        if servo_at[i]:
            servos = [int(servo_pwm[n][i]) if n in servo_pwm else 1500 for n in range(1, 17)]
            usec = round(boot * 1e6) & 0xFFFFFFFF
            emit(when, vehicle, mav.MAVLink_servo_output_raw_message(usec, 0, *servos))
        if rc_at[i] and sent_at is None and manual_control and gcs is not None:
            x = int(np.rint(-float(sig.get("stick_pitch", zeros)[i]) * 1000.0))  # x: forward = +
            y = int(np.rint(float(sig.get("stick_roll", zeros)[i]) * 1000.0))
            emit(when, gcs, mav.MAVLink_manual_control_message(system_id, x, y, 500, 0, 0))
    duration = float(t[-1]) if t.size else 0.0
    modes = sorted(history.modes)
    arming = sorted(history.arming)
    beats = [float(k) for k in range(int(duration) + 1)]
    if exact_heartbeats:
        changes = {float(tm) for tm, _ in (*modes, *arming) if 0.0 <= tm <= duration}
        beats = sorted(set(beats) | changes)
    for when in beats:
        mode = [m for (tm, m) in modes if tm <= when]
        armed = [a for (tm, a) in arming if tm <= when] or [a for (_, a) in arming[:1]] or [True]
        autopilot = history.autopilot
        if autopilot == _INVALID or (exact_heartbeats and modes and not mode):
            base, custom, autopilot = 0, 0, _INVALID  # names no mode and no arming
        else:
            base = _CUSTOM_MODE_ENABLED | (_ARMED if armed[-1] else 0)
            custom = mode[-1] if mode else 0
        emit(
            when,
            vehicle,
            mav.MAVLink_heartbeat_message(history.vehicle_type, autopilot, base, custom, 4, 3),
        )
        if gcs is not None and when == int(when):
            emit(when + 0.5, gcs, mav.MAVLink_heartbeat_message(_GCS, _INVALID, 0, 0, 4, 3))
    for when, text in history.texts:
        emit(float(when), vehicle, mav.MAVLink_statustext_message(6, text.encode("utf-8")[:50]))
    for name, rate_hz in (telemetry or {}).items():
        for when in np.arange(0.0, duration, 1.0 / rate_hz).tolist():
            emit(when, vehicle, _filler(name, int(clock_s(when) * 1000.0)))
    out.sort(key=lambda item: (item[0], item[1]))
    start_us = round(history.start_time_unix_s * 1e6)
    with Path(path).open("wb") as fh:
        for when, _, frame in out:
            fh.write(struct.pack(">Q", start_us + round(when * 1e6)) + frame)


def entry_offsets(data: bytes) -> list[int]:
    """Offsets of the entries of an undamaged tlog (walked by declared lengths)."""
    offsets: list[int] = []
    pos = 0
    while pos + 10 <= len(data):
        offsets.append(pos)
        marker, plen = data[pos + 8], data[pos + 9]
        if marker == 0xFE:
            pos += 8 + 6 + plen + 2
        else:
            pos += 8 + 10 + plen + 2 + (13 if data[pos + 10] & 1 else 0)
    return offsets


def flip_bit(data: bytes, offset: int, bit: int = 0) -> bytes:
    """``data`` with one bit flipped."""
    out = bytearray(data)
    out[offset] ^= 1 << bit
    return bytes(out)


def insert_bytes(data: bytes, offset: int, junk: bytes) -> bytes:
    """``data`` with ``junk`` inserted at ``offset`` (a garbage run or a zeroed region)."""
    return data[:offset] + junk + data[offset:]


def duplicate_entries(data: bytes, first: int, count: int) -> bytes:
    """``data`` with entries ``first .. first + count - 1`` repeated right after themselves."""
    offs = [*entry_offsets(data), len(data)]
    a, b = offs[first], offs[min(first + count, len(offs) - 1)]
    return data[:b] + data[a:b] + data[b:]


def corrupt_timestamp(data: bytes, entry: int, byte: int, value: int) -> bytes:
    """``data`` with byte ``byte`` (0 = most significant) of entry ``entry``'s timestamp set."""
    out = bytearray(data)
    out[entry_offsets(data)[entry] + byte] = value
    return bytes(out)
